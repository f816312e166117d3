"""Region fusion: joining basins that are parts of one room, hall or corridor.

The mean-shift splits elongated and large open areas into several basins (the
paper's own future work). Two neighbouring parts of one area meet across a
border about as wide as the space on either side of it, while at a doorway
the space widens right behind the border, on one side at least. Measured by
the distance to the nearest obstacle, the *saddle* of a border (its widest
point) is compared with the widest point found within the fusion reach (the
Gaussian's reach, about three sigma, :attr:`segmap.params.Params.fusion_reach`) of the
border on each side:

    score = saddle / max(width_a, width_b)

Pairs are fused, best score first, while the score is at least the fusion
ratio; a fused border keeps the larger saddle and widths of the borders it
is made of. Looking only near the border keeps the test local: a corridor
whose far end opens into a hall is judged by its own width where two of its
pieces meet, and comparing with the peaks of whole regions instead (plain
persistence) either fuses a narrow corridor into every room it opens onto
(lower peak) or never fuses the pieces of a corridor with a wide bay (higher
peak). Tried on the shared benchmark half: mean Bormann recall 91 -> 97.5 at
unchanged precision.

A wide opening (a room open to a hall over 3-4 m) scores as high as a cut
across a corridor, because the space cannot widen much within a few metres of
so wide a border. The paper's own suggestion separates them: parts of one
area fuse into a region that stays convex. So a border scoring below
``convex_below`` is fused only if the fused region's solidity (its cells over
its convex hull's area) is at most ``max_loss`` below that of the less convex
part. Corridors bend and must still fuse round their corners, so the test
applies only when one of the two parts is room-like (compact: not much longer
than it is wide). Measured on the shared benchmark half (plain maps): MAORIS
MCC mean 0.861 -> 0.880, median 0.942 -> 0.961, Bormann recall 97.5 -> 97.4,
precision 97.4 -> 97.6.

A room is entered, a corridor is passed through. A short piece of a passage
is as compact as a room, but it opens at both ends: a compact part with
another border about as wide as the one being judged (its saddle at least the
fusion ratio times this one's) leads on, and is no room to keep apart. A room
open along its whole width onto a corridor has no second opening that wide.

A doorway is an opening in a wall: its jambs are the building's walls. Where
the narrowest point of a border is bounded by a freestanding piece of
furniture instead (an obstacle of at most ``furniture_max_area`` that touches
no wall, compact or no longer than the fusion's reach: a desk, a cabinet, a
row of them; :func:`freestanding_furniture`, :func:`furniture_passages`), the
border is a passage between furniture and the rest of the room, not a door,
and it is fused from :data:`FURNITURE_PASSAGE` up, without the convexity
test: a desk that nearly cuts a room in two, or the aisles of an open-plan
office, no longer split the room. A long thin piece that touches no wall is
wall all the same (the walls of a block of rooms a corridor runs round):
the shared benchmark half's plain maps have no furniture, but 65
freestanding pieces, of which 9 are compact or short (pillars, stubs);
counted as furniture, a door whose jamb is a T of wall fused from the
furniture passage's share (office_a turned 7 degrees, at 0.725).

A corridor narrows without a doorway. A scanned corridor is seldom as even
as a drawn one (cupboards and pillars along a wall, a stretch of narrower
building), and where it narrows by a fifth or more its pieces score below the
fusion ratio. A doorway has jambs: a wall line that stops at the opening and
goes on across it (:mod:`segmap.walls`). So two parts that are each a
corridor (as elongated as a stem must be, :data:`segmap.stems.CORRIDOR`),
that stay convex when fused (the convexity test's own measure), and between
which no wall line runs near the border's saddle
(:class:`segmap.walls.WallLinesNear`) fuse from :data:`FURNITURE_PASSAGE` up,
the share from which a border that is no doorway fuses. On the shared
benchmark half every such border below the fusion ratio has a wall line
across it (without the wall test two rooms off lab_intel's ring corridor
join it: plain precision 96.4 -> 96.0, MCC 0.75 -> 0.72), so the benchmark
figures do not change; on real deployments the pieces of corridors join.

A crack is no opening. Two basins may touch through free space narrower than any passage (a
hole a scan left in a wall): such a border takes no part in the fusion
(:func:`without_cracks`).

A wall with a wide gap keeps its rooms apart. Two rooms whose wall is open
along most of its length score as one space, and their union is as convex.
But the wall's two ends stand on either side of the gap, in line with it:
where a border lies across an opening between two thin walls that end there
and run on in line with it, and the opening parts the border's two basins
(:data:`WALL_ENDS`), the border is never fused, unless furniture bounds it.
That also keeps a bay open onto a corridor along most of its front apart
from it, though the mean-shift puts their border a little inside the bay.
On the shared benchmark half the kernel puts 220 borders across such
openings, 216 of them true room boundaries; the other 4 change no region.

A row of bays ends at the line of its partitions. Bays open onto a corridor
along their whole width (cubicles, booths, offices without a front wall) have
no wall ends at their fronts, and the corridor in front of them has no
clearance maximum of its own: each bay's basin takes the stretch of corridor
in front of it. A person draws each bay's boundary on the line through the
tips of the partitions, which stand side by side, thin, parallel and ending
in line (:func:`segmap.walls.bay_fronts`: three or more in a row, part of the
building's walls, none a door's jamb). The stretch a bay's region holds
beyond its front is given basins of its own, with no shift across the front
(as a stem is), judged with the fronts as its walls (as wide as the corridor,
not the bays behind it), and a border across a front is never fused
(:data:`BAY_FRONTS`). On the shared benchmark half no front is found, plain,
furnished or turned off the grid; on the drawn floors of ``make scenes`` bays
open along 90 % and 100 % of their width come out as drawn.
"""

import functools
import heapq
import itertools

import numpy as np

from .clearance import remove_small_components, thinnest_radius
from .geometry import RowExtents, bounding_box, convex_hull, elongation
from .kernels.labels import (border_cells, cells_in_rings, components, count_labels,
                             label_maxima, lookup, near_border_peaks)


#: A border scoring at least this is a cut across one open space, however the regions beside
#: it are shaped; below it (and above the fusion ratio) a wide opening scores as high, and the
#: convexity test decides. 0.85 to 0.87 give the same regions on the shared benchmark half;
#: 0.88 joins one more room of lab_ipa to its hall, 0.83 splits one of furnished lab_ipa.
SURE_FUSION = 0.87
#: A region is room-like when its area is less than this many times the square of its widest
#: point's diameter (twice its largest distance to an obstacle): a square room is about 1, a
#: 2 x 1 room 2, a corridor piece 5 m long and 1.5 m wide 3.3.
ROOM_LIKE = 2.0
#: A border that is no doorway is fused when its score is at least this: one whose saddle a
#: freestanding piece of furniture bounds (the passage between the furniture and the room's
#: other side is at least this share of the room's width there; a doorway is much narrower than
#: the rooms it joins), or one where a passage narrows (:data:`NARROWINGS`).
FURNITURE_PASSAGE = 0.7
#: A compact part that has another border about as wide as the one being judged leads on: it is
#: a piece of a passage, not a room, and the convexity test does not keep it apart. False
#: judges every compact part a room (the rule before; for the ablation).
PASSAGES_LEAD_ON = True
#: A corridor that narrows is no doorway: two parts that are each a corridor (as elongated as a
#: stem must be, :data:`segmap.stems.CORRIDOR`), whose fused region stays convex, and between
#: which no wall line runs near the border's saddle fuse from :data:`FURNITURE_PASSAGE` up.
#: False keeps them to the fusion ratio (for the ablation).
NARROWINGS = True
#: An opening between two wall ends is a room boundary, however wide: a border that lies across an
#: opening between two thin walls that end there and run on in line with it, away from it, where
#: the opening parts the border's two basins (a wall with a wide gap, a bay open along most of its
#: front; :func:`segmap.kernels.walls.between_wall_ends`), is never fused. False judges it by the
#: fusion ratio (for the ablation).
WALL_ENDS = True
#: A row of bays open onto a corridor along their whole width ends at its front, the line
#: through its partitions' tips: a border across a front is never fused, and the stretch of
#: corridor a bay's basin takes in front of it is given basins of its own
#: (:func:`segmap.walls.bay_fronts`). False leaves rows of bays to the other rules (for the
#: ablation).
BAY_FRONTS = True
#: The scale of a wall's end, metres: it runs on at least this far in line with the opening,
#: with free space this near on both its sides (an interior wall is 0.1-0.3 m thick). 0.1 to 0.2
#: give the same regions on the drawn floors of ``make scenes``; from 0.26 the 0.3 m stubs of bays
#: open along 80 % of their front and a 4.5 m gap's 0.25 m ends are too short, at 0.5 a 4 m gap's
#: 0.5 m ends. 0.1 to 0.3 give the same labels on the benchmark, real and ROS maps.
WALL_END = 0.2


class ConvexityTest:
    """Whether two regions may fuse across a doubtful border: the fused region must stay convex.

    Tracks which basins each region (named by its root basin) is made of, and
    measures a region's size, widest point and convex hull only when a
    doubtful border asks for them, so maps with few such borders pay little.

    Parameters
    ----------
    basin_labels : ndarray of int32, shape (H, W)
        Basin of each cell, -1 for none.
    distance : ndarray of float64, shape (H, W)
        Distance to the nearest obstacle, cells.
    n_basins : int
    below : float
        Borders scoring at least this fuse without the test.
    max_loss : float
        Largest drop of solidity allowed against the less convex part.
    compact_elongation : float, optional
        A region is room-like when its area is below this many times the
        square of its widest point's diameter (a square room is 1);
        :data:`ROOM_LIKE` by default.
    """

    def __init__(self, basin_labels, distance, n_basins, *, below, max_loss,
                 compact_elongation=None):
        self.below = below
        self.max_loss = max_loss
        self.compact_elongation = ROOM_LIKE if compact_elongation is None else compact_elongation
        labels = np.ascontiguousarray(basin_labels, dtype=np.int32)
        self._extents = RowExtents(labels)
        self._cells = count_labels(labels, n_basins, np.zeros((0, 0), dtype=bool))
        self._widest = label_maxima(np.ascontiguousarray(distance, dtype=np.float64), labels + 1,
                                    n_basins)[1:]
        self._members = {}
        self._shape = {}  # region -> (cells, widest distance, hull corners or None)

    def continues(self, a, b, min_elongation):
        """Do regions ``a`` and ``b`` (roots) look like two pieces of one corridor: each at least
        ``min_elongation`` times as long as it is wide (:func:`segmap.geometry.elongation`), and
        their fused region no less convex than the less convex of them by more than the allowed
        loss?"""
        shape_a, shape_b = self._measure(a), self._measure(b)
        if min(elongation(*shape_a[:2]), elongation(*shape_b[:2])) < min_elongation:
            return False
        return self._stays_convex(shape_a, shape_b)

    def allows(self, a, b, score, leads_on=None):
        """May regions ``a`` and ``b`` (roots) fuse across a border of ``score``?

        ``leads_on``: a function of ``a`` or ``b`` that says whether the part
        has another border about as wide as this one (:func:`fuse_by_saddle`
        knows the borders); such a part is a piece of a passage, not a room,
        however compact. Asked only of compact parts.
        """
        if score >= self.below:
            return True
        shape_a, shape_b = self._measure(a), self._measure(b)
        room_a = self._compact(shape_a) and not (leads_on is not None and leads_on(a))
        room_b = self._compact(shape_b) and not (leads_on is not None and leads_on(b))
        if not (room_a or room_b):
            return True
        return self._stays_convex(shape_a, shape_b)

    def _stays_convex(self, shape_a, shape_b):
        # The fused region's solidity at most the allowed loss below the less convex part's.
        fused = _solidity(_stack(shape_a[2], shape_b[2]), shape_a[0] + shape_b[0])
        return fused >= min(_solidity(shape_a[2], shape_a[0]),
                            _solidity(shape_b[2], shape_b[0])) - self.max_loss

    def fused(self, keep, gone):
        """Record that region ``gone`` joined ``keep``."""
        part_keep, part_gone = self._members.pop(keep, [keep]), self._members.pop(gone, [gone])
        shape_keep, shape_gone = self._shape.pop(keep, None), self._shape.pop(gone, None)
        # A measured region stays measured: its new part is measured now, so a
        # region that grows by many fusions is never measured again as a whole.
        if shape_keep is not None or shape_gone is not None:
            shape_keep = shape_keep or self._measure_basins(part_keep)
            shape_gone = shape_gone or self._measure_basins(part_gone)
            self._shape[keep] = (shape_keep[0] + shape_gone[0], max(shape_keep[1], shape_gone[1]),
                                 _hull_vertices(_stack(shape_keep[2], shape_gone[2])))
        if len(part_keep) < len(part_gone):
            part_keep, part_gone = part_gone, part_keep
        part_keep.extend(part_gone)
        self._members[keep] = part_keep

    def _compact(self, shape):
        cells, widest, _ = shape
        return elongation(cells, widest) < self.compact_elongation

    def _measure(self, region):
        if region not in self._shape:
            self._shape[region] = self._measure_basins(self._members.get(region, [region]))
        return self._shape[region]

    def _measure_basins(self, basins):
        # (cells, widest distance, hull corners or None) of a set of basins.
        basins = [b for b in basins if b < self._cells.shape[0] and self._cells[b] > 0]
        if not basins:
            return 0, 0.0, None
        cells = int(self._cells[basins].sum())
        widest = max(0.0, float(self._widest[basins].max()))
        corners = np.concatenate([self._extents.corners(b) for b in basins])
        return cells, widest, _hull_vertices(corners)


def _hull_vertices(points):
    hull = convex_hull(points)
    return points if hull is None else points[hull.vertices]


def _solidity(corners, cells):
    hull = convex_hull(corners)
    return 1.0 if hull is None or hull.volume <= 0 else cells / hull.volume


def _stack(a, b):
    parts = [p for p in (a, b) if p is not None]
    return np.concatenate(parts) if parts else None


def fuse_by_saddle(partition, pairs, saddles, side_peaks, ratio, convexity=None, furniture=None,
                   furniture_ratio=FURNITURE_PASSAGE, saddle_cells=None, narrowing=None,
                   wall_ends=None):
    """Fuse regions of ``partition`` (in place) while saddle / wider side >= ``ratio``.

    Parameters
    ----------
    partition : segmap.regions.Partition
    pairs, saddles : ndarray
        Touching basin pairs and their saddles (:func:`segmap.regions.label_adjacency`).
    side_peaks : ndarray of float64, shape (len(pairs), 2)
        How wide each side of each border gets (:func:`near_border_widths`).
    ratio : float
        Fusion threshold in (0, 1]; higher fuses less.
    convexity : ConvexityTest, optional
        Refuses fusions across doubtful borders that would bend a room-like
        region (compact, and with no other border about as wide: a room is
        entered, a passage leads on); a refused pair is tried again once
        either side has grown.
    furniture : ndarray of bool, shape (len(pairs),), optional
        The borders whose saddle a freestanding piece of furniture bounds
        (:func:`furniture_passages`): fused from ``furniture_ratio`` up,
        without the convexity test. A fused border is such a border when the
        one of its parts with the larger saddle is (either, on a tie).
    furniture_ratio : float
    saddle_cells : ndarray of int64, shape (len(pairs),), optional
        Where each border's saddle is (flat index); a fused border's is that
        of the part with the larger saddle. Needed with ``narrowing``.
    narrowing : callable, optional
        ``narrowing(a, b, cell)``: whether regions ``a`` and ``b`` (roots)
        are pieces of one passage that narrows at their border's saddle
        ``cell`` (no doorway); such a pair fuses from ``furniture_ratio`` up.
    wall_ends : ndarray of bool, shape (len(pairs),), optional
        The borders across an opening between two wall ends (:data:`WALL_ENDS`): never fused,
        unless furniture bounds them. A fused border is such a border when the one of its parts
        with the larger saddle is (either, on a tie).

    Returns
    -------
    int
        Number of fusions made.

    Notes
    -----
    A fused region keeps the lower of its two parts' names (root basins), so
    names do not depend on how borders are stored. Its borders, though, live
    in whichever of the two parts' border tables is larger, and only the
    smaller table's borders move: a region that grows by thousands of
    fusions (an open hall is one basin per few square metres) never has its
    own borders copied or queued again, so the cost is O(E log^2 E) for E
    borders. A border's score changes only when borders are joined, so only
    joined and refused borders are queued again.
    """
    roots = partition.roots()
    floor = ratio if furniture is None and narrowing is None else min(ratio, furniture_ratio)
    if furniture is None:
        furniture = np.zeros(len(pairs), dtype=bool)
    if saddle_cells is None:
        saddle_cells = np.full(len(pairs), -1, dtype=np.int64)
    if wall_ends is None:
        wall_ends = np.zeros(len(pairs), dtype=bool)
    # slot -> {other slot: [saddle, width on this side, width on the other, furniture, cell,
    # between wall ends]}
    table = {}
    for (a, b), saddle, (wa, wb), passage, cell, jambs in zip(
            roots[pairs].tolist() if len(pairs) else [], saddles.tolist(), side_peaks.tolist(),
            furniture.tolist(), saddle_cells.tolist(), wall_ends.tolist()):
        if a != b:
            _join_edge(table, a, b, [saddle, wa, wb, passage, cell, jambs])
    name = {slot: slot for slot in table}  # slot -> the region's root basin
    live = {}  # (slot, slot) -> the count of the border's one valid queue entry
    count = itertools.count()

    def entry(sa, sb):
        saddle, wa, wb = table[sa][sb][:3]
        key = (sa, sb) if sa < sb else (sb, sa)
        live[key] = stamp = next(count)
        a, b = name[sa], name[sb]
        return -saddle / max(wa, wb, 1e-12), min(a, b), max(a, b), stamp, key

    heap = [entry(sa, sb) for sa in table for sb in table[sa] if sa < sb]
    heapq.heapify(heap)
    refused = {}  # slot -> slots across whose border a fusion was refused
    fused = 0
    while heap:
        negative, _, _, stamp, key = heapq.heappop(heap)
        if live.get(key) != stamp:
            continue
        score = -negative
        if score < floor:
            break
        del live[key]
        lo, hi = sorted((name[key[0]], name[key[1]]))
        if table[key[0]][key[1]][3] and score >= furniture_ratio:
            allowed = True
        elif table[key[0]][key[1]][5]:
            allowed = False
        elif score < ratio:
            allowed = (narrowing is not None and score >= furniture_ratio
                       and narrowing(lo, hi, table[key[0]][key[1]][4]))
        elif convexity is None:
            allowed = True
        else:
            leads_on = None
            if PASSAGES_LEAD_ON:
                slots = {name[key[0]]: key[0], name[key[1]]: key[1]}
                leads_on = functools.partial(_leads_on, table, slots, ratio=ratio)
            allowed = convexity.allows(lo, hi, score, leads_on)
        if not allowed:
            refused.setdefault(key[0], set()).add(key[1])
            refused.setdefault(key[1], set()).add(key[0])
            continue
        keep = partition.union(lo, hi)
        if convexity is not None:
            convexity.fused(keep, hi if keep == lo else lo)
        big, small = key if len(table[key[0]]) >= len(table[key[1]]) else key[::-1]
        name[big] = keep
        del name[small]
        del table[big][small]
        again = set()
        for other, (saddle, w_small, w_other, passage, cell, jambs) in table.pop(small).items():
            if other == big:
                continue
            del table[other][small]
            live.pop((small, other) if small < other else (other, small), None)
            _join_edge(table, big, other, [saddle, w_small, w_other, passage, cell, jambs])
            again.add(other)
        # Refused borders of either part are tried again, now that a side has grown.
        for slot in (small, big):
            for other in refused.pop(slot, ()):
                refused[other].discard(slot)
                if other != big and other != small:
                    again.add(other)
        for other in sorted(again):
            heapq.heappush(heap, entry(big, other))
        fused += 1
    return fused


def _leads_on(table, slots, part, ratio):
    # Whether another border of region ``part`` (one of the two regions ``slots`` maps to their
    # border-table slots) is about as wide as their border: by the fusion's own measure of
    # "as wide", its saddle at least ``ratio`` times this one's.
    slot = slots[part]
    other = next(s for s in slots.values() if s != slot)
    saddle = table[slot][other][0]
    return any(values[0] >= ratio * saddle for to, values in table[slot].items() if to != other)


def _join_edge(edges, a, b, values):
    """Add border values (saddle, a-side width, b-side width, furniture passage, saddle cell,
    between wall ends) to the edge a-b, keeping the maxima, and the flags and cell of the border
    with the larger saddle (on a tie: either flag, the lower cell)."""
    edges.setdefault(a, {})
    edges.setdefault(b, {})
    old = edges[a].get(b)
    if old is not None:
        if old[0] != values[0]:
            wider = old if old[0] > values[0] else values
            passage, cell, jambs = wider[3], wider[4], wider[5]
        else:
            passage, cell, jambs = old[3] or values[3], min(old[4], values[4]), old[5] or values[5]
        values = [max(old[0], values[0]), max(old[1], values[1]), max(old[2], values[2]), passage,
                  cell, jambs]
    edges[a][b] = values
    edges[b][a] = [values[0], values[2], values[1], *values[3:]]


def freestanding_furniture(obstacle, resolution, max_area, outside=None, max_elongation=None,
                           max_extent=None):
    """The cells of the obstacle's freestanding furniture, in the box that holds them.

    A piece of the obstacle (8-connected) is freestanding furniture when it
    is at most ``max_area`` m^2, is not the largest piece, and reaches neither
    the map's edge nor the unknown space around the map: the building's walls
    are one piece with that space where unknown cells count as occupied, and
    border it where they count as free (pass ``outside``, the space, then).
    The largest piece is the building's walls even on a plan drawn on a free
    margin. With ``max_elongation``, a piece must also be compact (its area at
    most that many times its largest inscribed disc's) or fit in a box whose
    diagonal is at most ``max_extent`` metres (as
    :func:`segmap.clearance.remove_small_components` measures both): a long
    thin piece is a stretch of wall that meets no other wall (the walls of a
    block of rooms that a corridor runs round, a T of wall between two doors),
    while a rack or a desk that a scanner sees as thin strokes is short.

    Returns
    -------
    (mask, (row0, col0)) or None
        The furniture's cells in their bounding box, whose first cell is map
        cell ``(row0, col0)``; None where the map has no freestanding furniture
        (a race track drawn on an empty canvas), so nothing is held for it.
    """
    pieces = components(np.ascontiguousarray(obstacle))
    n = int(pieces.max()) if pieces.size else 0
    sizes = count_labels(pieces, n + 1, np.zeros((0, 0), dtype=bool))
    furniture = sizes * resolution ** 2 <= max_area
    furniture[0] = False
    furniture[pieces[0]] = furniture[pieces[-1]] = False
    furniture[pieces[:, 0]] = furniture[pieces[:, -1]] = False
    furniture[int(np.argmax(sizes[1:])) + 1 if n else 0] = False
    if outside is not None and furniture.any():
        # Pieces that an 8-neighbour of the outside space reaches.
        near = outside.copy()
        near[1:] |= outside[:-1]
        near[:-1] |= outside[1:]
        wide = near.copy()
        wide[:, 1:] |= near[:, :-1]
        wide[:, :-1] |= near[:, 1:]
        wide &= obstacle
        furniture[pieces[wide]] = False
    if not furniture.any():
        return None
    cells = lookup(furniture, pieces, False)
    del pieces
    if max_elongation is not None:
        # Every piece here is small enough; what the clutter test would keep is wall.
        cells &= ~remove_small_components(
            cells, cells.size, max_elongation, None if max_extent is None else max_extent / resolution,
            min_radius=thinnest_radius(resolution))
        if not cells.any():
            return None
    box = bounding_box(cells, 0)
    return np.ascontiguousarray(cells[box]), (box[0].start, box[1].start)


def furniture_passages(saddle_cells, saddles, furniture, width):
    """Which borders a freestanding piece of furniture bounds at their saddle.

    A border's saddle cell is ``saddles`` cells from the nearest obstacle
    (:func:`segmap.regions.label_adjacency` with its cells); the border is a
    furniture passage when a cell of ``furniture`` (:func:`freestanding_furniture`)
    lies within that distance and a cell and a half of it: one of the
    obstacles the saddle lies between. ``width``: the map's.

    Returns
    -------
    ndarray of bool, shape (len(saddles),)
    """
    saddles = np.asarray(saddles, dtype=np.float64)
    if furniture is None:
        return np.zeros(saddles.shape, dtype=bool)
    mask, (row0, col0) = furniture
    # No obstacle is nearer to the saddle cell than its distance, so only the ring from
    # there to a cell and a half beyond is looked at (a cell of slack for the rounding).
    return cells_in_rings(mask, row0, col0, width, np.asarray(saddle_cells, dtype=np.int64),
                          saddles - 1.0, saddles + 1.5)


def without_cracks(saddles, side_peaks, max_saddle):
    """The borders' saddles and side widths with the cracks' left out, for :func:`fuse_by_saddle`.

    A crack is a border whose saddle is at most ``max_saddle`` (cells): free space narrower
    than the narrowest passage joins the two basins, such as a hole in a scanned wall, but no
    robot passes it and no person draws a room boundary's opening there. A crack then scores
    0, so it never fuses its two regions, and its side widths are 0, so that where the regions
    also meet across a real opening (a door beside the hole), the joined border is judged by the
    opening's own widths, not by the rooms' widths the crack reaches.
    On the shared benchmark half no figure changes; with 3 % of the wall faces freed at random
    (`make redrawn`) lab_ipa's corridor no longer joins a room through a hole (plain P 89.1 ->
    95.3, the undrawn map's 95.5).

    Returns
    -------
    saddles : ndarray of float64, shape (len(pairs),)
    side_peaks : ndarray of float64, shape (len(pairs), 2)
    """
    crack = saddles <= max_saddle
    if not crack.any():
        return saddles, side_peaks
    return np.where(crack, 0.0, saddles), np.where(crack[:, None], 0.0, side_peaks)


def near_border_widths(basin_labels, distance, pairs, reach_cells):
    """For each touching pair, the largest distance on each side within ``reach_cells`` of the border.

    Returns
    -------
    ndarray of float64, shape (len(pairs), 2)
        Column 0 for ``pairs[:, 0]``'s side, 1 for ``pairs[:, 1]``'s.
    """
    labels = np.ascontiguousarray(basin_labels)
    cells, others = border_cells(labels)
    own = labels.ravel()[cells].astype(np.int64)
    lo, hi = np.minimum(own, others), np.maximum(own, others)
    base = int(max(pairs.max(), hi.max())) + 1 if len(pairs) else 1
    pair_keys = pairs[:, 0] * base + pairs[:, 1]
    index = np.searchsorted(pair_keys, lo * base + hi)
    index = np.clip(index, 0, len(pair_keys) - 1)
    valid = pair_keys[index] == lo * base + hi
    return near_border_peaks(labels, distance, cells[valid], index[valid],
                             (own[valid] != lo[valid]).astype(np.int64), len(pairs), int(reach_cells))
