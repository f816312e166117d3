"""Wall lines: the straight walls of a map and where a wall line continues across an opening.

Buildings are bounded by straight walls that follow a few dominant
directions. Where a wall line stops at an opening and the same line goes on
on the other side (door jambs, a wall with a wide gap, the corridor's side
wall past a row of cubicles), the opening is a room boundary however wide it
is; a cut across a corridor has no such line along it. This is the cue of
ROSE^2 (Luperto et al., "Robust Structure Identification and Room
Segmentation of Cluttered Indoor Environments from Occupancy Grid Maps",
RA-L 2022), which extends the map's wall lines across it and weighs each
piece of a line by how much real wall it covers; here the lines are followed
only as far as the next piece of the same wall, so an opening is marked
only where a wall is interrupted.

The steps, each over whole arrays or in a kernel (O(cells) per direction):

1. *Wall faces*: obstacle cells beside free space, with the orientation of
   the obstacle's edge there (the structure tensor of the obstacle mask,
   smoothed over about ``roughness``, so a ragged scanned wall has one
   orientation along it).
2. *Dominant directions*: the peaks of the faces' orientation histogram.
3. *Segments*: along each direction, runs of faces of that orientation on
   one line (within ``roughness`` of it), with holes of at most ``max_gap``
   and at least ``min_length`` long; of the runs a face gives on neighbouring
   lines the strongest is kept.
4. *Openings*: from the end of each segment its line is followed across free
   stretches of at most ``max_opening`` and obstacles that end on the line,
   until another segment of the same line begins; the free cells passed are
   the line's openings. The free stretch from a segment's end to the next
   obstacle (at most ``max_opening``) is an *extension*: the line drawn on
   to the wall opposite, as a person closes off a room open on one side.

:func:`border_wall_cells` tells, for each border between two basins, how
many of its cells lie within ``line_distance`` of an opening.
:class:`LineSides` tells how cleanly a piece of a line (an opening or an
extension) puts two regions on its two sides, which does not need the
border to lie on the line (the mean-shift's borders in a wide opening are
often a metre or two off it), and keeps track as regions fuse;
:class:`WallTest` is a fusion decision built on it, for the ``convexity``
hook of :func:`segmap.fusion.fuse_by_saddle`. :func:`snap_borders` moves a
border that runs near a piece onto it.

Measured on the shared benchmark half (tools/border_features.py,
tools/wall_eval.py), none of these beats the fusion's own decision out of
sample: most wrong fusions there are across openings wider than a door that
no collinear wall bounds on both sides (a room open to a ring corridor, a
row of 5 m cubicles); refusing fusion where a line separates two regions
changes almost nothing with strict thresholds and keeps about as many right
fusions apart as wrong ones with loose ones (extensions cross corridors
wherever a partition is aligned with nothing); moving borders onto the
lines straightens them but costs MCC on other maps. They are
kept here as the measured baseline for a cue that would need to decide
where borders lie, not only whether two regions fuse.

The cue does serve the other way round: where no wall line runs between two
pieces of a passage near their border, the border is no doorway, however
much the passage narrows there. :class:`WallLinesNear` asks that of the
lines in a window around the border's saddle, for
:data:`segmap.fusion.NARROWINGS`. And where a border lies across an opening
between two ends of thin walls in line with it, the opening is a room
boundary however wide (:data:`segmap.fusion.WALL_ENDS`); that needs no
lines, only the obstacles around the saddle
(:func:`segmap.kernels.walls.between_wall_ends`), so it is asked of every
border at once.
"""

import math
from dataclasses import dataclass

import numpy as np

from .errors import SegmapError
from .kernels.labels import (border_cells, distance_to_false, gaussian_smooth_nearest,
                             sobel_nearest)
from .kernels.walls import (face_runs, first_of_groups, larger_pieces, line_openings,
                            neighbours_within, paint_pieces, partition_tips, partition_tips_at,
                            piece_sides, snap_to_pieces, strongest_runs)


@dataclass(frozen=True)
class WallParams:
    """Parameters of the wall lines, in metres and degrees.

    Attributes
    ----------
    min_length : float
        Shortest wall segment (metres): a straight piece of wall face at
        least this long is a wall; shorter ones (a door jamb's end, a chair)
        only stop a line.
    roughness : float
        How far the face of a scanned wall strays from its straight line
        (metres); also the scale over which face orientations are smoothed.
    max_gap : float
        Longest hole in a wall face (metres, scan drop-outs, a pipe) still
        counted as one segment.
    max_opening : float
        Widest free stretch (metres) across which a wall line continues: a
        door is about 1 m, a wide gap between two rooms 2-3 m.
    angle_tolerance : float
        Largest difference (degrees) between a face's orientation and a
        direction for the face to count towards that direction.
    min_direction_share : float
        Share (0..1) of all wall faces that a direction must hold, within
        ``angle_tolerance``, to be one of the map's dominant directions.
    line_distance : float
        A border cell within this distance (metres) of an opening lies on
        the wall line.
    """

    min_length: float = 0.5
    roughness: float = 0.05
    max_gap: float = 0.15
    max_opening: float = 3.0
    angle_tolerance: float = 6.0
    min_direction_share: float = 0.05
    line_distance: float = 0.2

    def __post_init__(self):
        for name in ("min_length", "max_opening", "angle_tolerance", "min_direction_share",
                     "line_distance"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise SegmapError(f"{name} must be a number > 0, got {value!r}")
        for name in ("roughness", "max_gap"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
                raise SegmapError(f"{name} must be a number >= 0, got {value!r}")
        if not self.angle_tolerance < 45:
            raise SegmapError(f"angle_tolerance must be below 45 degrees, got {self.angle_tolerance}")


@dataclass(frozen=True, eq=False)
class WallLines:
    """The wall lines of one map.

    Attributes
    ----------
    directions : ndarray of float64, shape (k,)
        Dominant wall directions in radians in [0, pi): the angle of the
        direction vector ``(d_row, d_col) = (sin a, cos a)``, so 0 runs along
        the rows and pi / 2 along the columns, strongest first.
    segments : ndarray of float64, shape (n, 4)
        ``row0, col0, row1, col1`` of each wall segment, in cells.
    segment_direction : ndarray of int64, shape (n,)
        Index into ``directions`` of each segment.
    pieces : ndarray of int64, shape (m, 5)
        ``direction, line, first, last, kind`` of each free stretch of a wall
        line: kind 0 an opening (the line goes on beyond it), kind 1 an
        extension (from a segment's end to the next obstacle). ``line`` and
        the steps ``first..last`` are in the direction's rotated raster
        (cell ``t * d + line * n`` with ``d = (sin a, cos a)``,
        ``n = (cos a, -sin a)``).
    openings : ndarray of bool, shape (H, W)
        Cells of the openings.
    extensions : ndarray of bool, shape (H, W)
        Cells of the extensions.
    """

    directions: np.ndarray
    segments: np.ndarray
    segment_direction: np.ndarray
    pieces: np.ndarray
    openings: np.ndarray
    extensions: np.ndarray


def wall_faces(obstacle, resolution, roughness=0.05):
    """Obstacle cells beside free space and the orientation of the wall there.

    Parameters
    ----------
    obstacle : ndarray of bool, shape (H, W)
    resolution : float
        Metres per cell.
    roughness : float
        Scale (metres) over which the orientation is averaged.

    Returns
    -------
    faces : ndarray of bool, shape (H, W)
        Obstacle cells with a free 4-neighbour.
    angle : ndarray of float64, shape (H, W)
        Orientation of the wall at each face cell, radians in [0, pi) as for
        :attr:`WallLines.directions` (0 elsewhere).
    coherence : ndarray of float64, shape (H, W)
        How clearly oriented the wall is there, 0 (a corner, a speck) .. 1
        (a straight edge); 0 off the faces.
    """
    obstacle = np.asarray(obstacle, dtype=bool)
    free = ~obstacle
    near_free = np.zeros_like(obstacle)
    near_free[1:] |= free[:-1]
    near_free[:-1] |= free[1:]
    near_free[:, 1:] |= free[:, :-1]
    near_free[:, :-1] |= free[:, 1:]
    faces = obstacle & near_free
    scale = max(roughness / resolution, 1.0)
    # scipy.ndimage's filters, to the bit, without its import in every segmentation.
    smooth = gaussian_smooth_nearest(obstacle.astype(np.float32), 1.0)
    g_row = sobel_nearest(smooth, 0)
    g_col = sobel_nearest(smooth, 1)
    # The structure tensor: the edge's orientation averaged over the scale,
    # which a single gradient of a stair-stepped scan would not give.
    j_cc = gaussian_smooth_nearest(g_col * g_col, scale)
    j_rr = gaussian_smooth_nearest(g_row * g_row, scale)
    j_rc = gaussian_smooth_nearest(g_row * g_col, scale)
    cc, rr, rc = j_cc[faces], j_rr[faces], j_rc[faces]
    # The gradient's angle, in the (col, row) frame of the direction vectors; the wall runs across it.
    gradient = 0.5 * np.arctan2(2.0 * rc, cc - rr)
    angle = np.zeros(obstacle.shape)
    angle[faces] = np.mod(gradient + np.pi / 2, np.pi)
    coherence = np.zeros(obstacle.shape)
    coherence[faces] = np.hypot(cc - rr, 2.0 * rc) / np.maximum(cc + rr, 1e-12)
    return faces, angle, coherence


def dominant_directions(angle, weight, *, angle_tolerance=6.0, min_share=0.05):
    """The peaks of a weighted histogram of wall orientations.

    Parameters
    ----------
    angle : ndarray of float64
        Orientations, radians in [0, pi).
    weight : ndarray of float64
        Weight of each orientation (the faces' coherence).
    angle_tolerance : float
        Degrees: a peak's share is the weight within this of it, and two
        peaks are more than twice this apart.
    min_share : float
        Smallest share of the total weight a direction holds.

    Returns
    -------
    ndarray of float64
        Directions in radians, strongest first.
    """
    weight = np.asarray(weight, dtype=np.float64)
    total = weight.sum()
    if total <= 0:
        return np.zeros(0)
    # Tenths of a degree: a wall 30 m long drifts by a cell over a tenth of a degree.
    bins = 1800
    fine = np.bincount(np.floor(np.asarray(angle) / np.pi * bins).astype(np.int64) % bins,
                       weights=weight, minlength=bins)
    half = max(int(round(angle_tolerance * 10)), 1)
    share = _circular_sum(fine, half) / total
    peaks = []
    # Bins within twice the tolerance of a peak found (round the circle) hold no other peak.
    taken = np.zeros(bins, dtype=bool)
    near = np.arange(-2 * half, 2 * half + 1)
    order = np.argsort(-share, kind="stable")
    for peak in order[:np.count_nonzero(share >= min_share)].tolist():
        if not taken[peak]:
            peaks.append(peak)
            taken[(peak + near) % bins] = True
    angle = np.asarray(angle, dtype=np.float64)
    doubled = 2.0 * angle
    cos, sin = weight * np.cos(doubled), weight * np.sin(doubled)
    # The peak itself is the densest 3 degrees near the window's peak, and the
    # direction the weighted mean orientation there: a turned wall's
    # stair-stepped faces scatter a few degrees around its orientation, and
    # a wider mean would be pulled towards the next direction.
    narrow = 15
    dense = _circular_sum(fine, narrow)
    result = []
    for peak in peaks:
        offsets = np.arange(-half, half + 1)
        best = (peak + offsets[np.argmax(dense[(peak + offsets) % bins])]) % bins
        centre = (best + 0.5) / bins * np.pi
        near = _angle_difference(angle, centre) <= narrow * np.pi / bins
        if near.any():
            centre = float(np.mod(0.5 * math.atan2(sin[near].sum(), cos[near].sum()), np.pi))
        if all(_angle_difference(centre, other) > math.radians(angle_tolerance) for other in result):
            result.append(centre)
    return np.array(result)


def _circular_sum(histogram, half):
    # Sum over a window of 2 * half + 1 bins around each bin, wrapping round.
    window = np.ones(2 * half + 1)
    return np.convolve(np.r_[histogram[-half:], histogram, histogram[:half]], window, mode="valid")


def refine_direction(rows, cols, direction, span=3.0, step=0.1):
    """The direction near ``direction`` along which the cells line up best.

    Each candidate within ``span`` degrees, every ``step`` degrees, projects
    the cells onto its normal in bins of one cell; the candidate whose
    projection is sharpest (largest sum of squared bin counts, as a Hough
    transform's peak) wins. The faces' own orientation is a degree or two off
    on stair-stepped turned walls, which over 5 m is several cells.

    Parameters
    ----------
    rows, cols : ndarray
        The cells (wall faces of about that direction).
    direction : float
        Radians.
    span, step : float
        Degrees.

    Returns
    -------
    float
        Radians in [0, pi).
    """
    if len(rows) < 2:
        return direction
    rows, cols = np.asarray(rows, dtype=np.float64), np.asarray(cols, dtype=np.float64)
    offsets = np.arange(-span, span + step / 2, step)
    # Nearest to the faces' own orientation first, so that a tie keeps it.
    offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]
    angles = direction + np.radians(offsets)
    # Many candidates at once, one row of projections each, a few million values at a time.
    block = max(1, (1 << 22) // len(rows))
    scores = []
    for start in range(0, len(angles), block):
        scores.extend(_line_sharpness(rows, cols, angles[start:start + block]))
    best, best_score = direction, -1.0
    for a, score in zip(angles.tolist(), scores):
        if score > best_score * (1.0 + 1e-9):
            best, best_score = a, score
    return float(np.mod(best, np.pi))


def _line_sharpness(rows, cols, angles):
    # For each angle, the sum of squared counts of the cells projected onto its normal in bins
    # of one cell, each cell shared between the two bins around it, so that only a line whose
    # cells all fall on one bin centre scores the most.
    rho = rows * np.cos(angles)[:, None] - cols * np.sin(angles)[:, None]
    rho -= rho.min(axis=1, keepdims=True)
    low = np.floor(rho).astype(np.int64)
    high_share = rho - low
    n_bins = int(low.max()) + 2
    index = (low + (np.arange(len(angles)) * n_bins)[:, None]).ravel()
    size = len(angles) * n_bins
    counts = (np.bincount(index, weights=(1.0 - high_share).ravel(), minlength=size)
              + np.bincount(index + 1, weights=high_share.ravel(), minlength=size))
    return (counts.reshape(len(angles), n_bins) ** 2).sum(axis=1).tolist()


def _frame(shape, direction):
    # The rotated raster of one direction: its unit vector and the ranges of
    # lines and steps that cover the map.
    d_r, d_c = math.sin(direction), math.cos(direction)
    corners = np.array([[0, 0], [0, shape[1] - 1], [shape[0] - 1, 0], [shape[0] - 1, shape[1] - 1]],
                       dtype=np.float64)
    t = corners[:, 0] * d_r + corners[:, 1] * d_c
    rho = corners[:, 0] * d_c - corners[:, 1] * d_r
    rho0, t0 = int(math.floor(rho.min())) - 1, int(math.floor(t.min())) - 1
    return d_r, d_c, rho0, int(math.ceil(rho.max())) + 2 - rho0, t0, int(math.ceil(t.max())) + 2 - t0


def _line_spans(rows, cols, d_r, d_c, rho0, n_rho, t0, band):
    # For each line of the rotated raster, the steps (from t0) where its thick
    # line can meet one of the cells: [lo, hi), empty where it meets none.
    lo = np.full(n_rho, np.iinfo(np.int64).max, dtype=np.int64)
    hi = np.zeros(n_rho, dtype=np.int64)
    if len(rows) == 0:
        return np.zeros(n_rho, dtype=np.int64), hi
    rho = np.rint(rows * d_c - cols * d_r).astype(np.int64) - rho0
    t = rows * d_r + cols * d_c - t0
    first, last = np.floor(t).astype(np.int64) - 1, np.ceil(t).astype(np.int64) + 2
    for j in range(-band - 1, band + 2):
        line = np.clip(rho + j, 0, n_rho - 1)
        np.minimum.at(lo, line, first)
        np.maximum.at(hi, line, last)
    return np.maximum(lo, 0), hi


def _angle_difference(a, b):
    difference = np.abs(np.mod(a - b, np.pi))
    return np.minimum(difference, np.pi - difference)


def wall_lines(obstacle, resolution, params=None):
    """The map's dominant directions, wall segments and the openings of their lines.

    Parameters
    ----------
    obstacle : ndarray of bool, shape (H, W)
        Obstacles at the map's resolution (walls; clutter left out, as
        :attr:`segmap.clearance.WorkingGrid.map_obstacle` has them).
    resolution : float
        Metres per cell.
    params : WallParams, optional

    Returns
    -------
    WallLines
    """
    params = params or WallParams()
    obstacle = np.ascontiguousarray(obstacle, dtype=bool)
    faces, angle, coherence = wall_faces(obstacle, resolution, params.roughness)
    directions = dominant_directions(angle[faces], coherence[faces],
                                     angle_tolerance=params.angle_tolerance,
                                     min_share=params.min_direction_share)
    band = int(round(params.roughness / resolution))
    max_gap = int(round(params.max_gap / resolution))
    min_length = max(int(round(params.min_length / resolution)), 1)
    max_opening = int(round(params.max_opening / resolution))
    side = max(int(round(params.roughness / resolution)), 1) + 1
    tolerance = math.radians(params.angle_tolerance)
    openings = np.zeros(obstacle.shape, dtype=bool)
    extensions = np.zeros(obstacle.shape, dtype=bool)
    segments, segment_direction, pieces = [], [], []
    refined = []
    face_rows, face_cols = np.nonzero(faces)
    face_angle = angle[face_rows, face_cols]
    for k, direction in enumerate(directions.tolist()):
        near = _angle_difference(face_angle, direction) <= tolerance
        direction = refine_direction(face_rows[near], face_cols[near], direction)
        refined.append(direction)
        near = _angle_difference(face_angle, direction) <= tolerance
        facing = np.zeros(obstacle.shape, dtype=bool)
        facing[face_rows[near], face_cols[near]] = True
        d_r, d_c, rho0, n_rho, t0, n_t = _frame(obstacle.shape, direction)
        lo, hi = _line_spans(face_rows[near], face_cols[near], d_r, d_c, rho0, n_rho, t0, band)
        lines, starts, stops, hits, exact = face_runs(facing, d_r, d_c, rho0, n_rho, t0, lo, hi,
                                                      band, max_gap, min_length)
        keep = strongest_runs(lines, starts, stops, hits, exact, 2 * band)
        lines, starts, stops = lines[keep], starts[keep], stops[keep]
        found = line_openings(obstacle, d_r, d_c, rho0, n_rho, t0, n_t, lines, starts, stops,
                              band, side, max_opening, max_gap + band)
        paint_pieces(found[found[:, 3] == 0], d_r, d_c, openings)
        paint_pieces(found[found[:, 3] == 1], d_r, d_c, extensions)
        pieces.append(np.c_[np.full(found.shape[0], k, dtype=np.int64), found])
        ends = np.stack([starts * d_r + lines * d_c, starts * d_c - lines * d_r,
                         stops * d_r + lines * d_c, stops * d_c - lines * d_r], axis=1)
        segments.append(ends.astype(np.float64))
        segment_direction.append(np.full(lines.shape[0], k, dtype=np.int64))
    openings &= ~obstacle
    extensions &= ~obstacle
    return WallLines(directions=np.array(refined),
                     segments=np.concatenate(segments) if segments else np.zeros((0, 4)),
                     segment_direction=(np.concatenate(segment_direction) if segment_direction
                                        else np.zeros(0, dtype=np.int64)),
                     pieces=(np.concatenate(pieces) if pieces else np.zeros((0, 5), dtype=np.int64)),
                     openings=openings, extensions=extensions)


def side_counts(labels, lines, reach_cells, kinds=(0,)):
    """Cells of each label on either side of each wall-line piece, near it.

    Parameters
    ----------
    labels : ndarray of int32, shape (H, W)
        Basin (or region) of each cell, -1 for none.
    lines : WallLines
    reach_cells : int
        How far to either side of a piece its cells are counted (cells).
    kinds : tuple of int
        Which pieces: 0 openings, 1 extensions.

    Returns
    -------
    ndarray of int64, shape (m, 4)
        ``piece, label, side, cells``, sorted, one row per piece, label and
        side (0 before the line, 1 beyond) holding cells; ``piece`` indexes
        ``lines.pieces``.
    """
    labels = np.ascontiguousarray(labels)
    rows = []
    for k, direction in enumerate(lines.directions.tolist()):
        chosen = np.flatnonzero((lines.pieces[:, 0] == k) & np.isin(lines.pieces[:, 4], kinds))
        if chosen.size == 0:
            continue
        found = piece_sides(labels, np.ascontiguousarray(lines.pieces[chosen, 1:4]),
                            math.sin(direction), math.cos(direction), int(reach_cells))
        found[:, 0] = chosen[found[:, 0]]
        rows.append(found)
    if not rows:
        return np.zeros((0, 4), dtype=np.int64)
    found = np.concatenate(rows)
    # One integer key per (piece, label, side), ordered as the triples are.
    n_labels = int(found[:, 1].max()) + 1 if found.shape[0] else 1
    keys, counts = np.unique((found[:, 0] * n_labels + found[:, 1]) * 2 + found[:, 2],
                             return_counts=True)
    pieces, rest = np.divmod(keys, 2 * n_labels)
    return np.c_[pieces, rest // 2, rest % 2, counts]


def near_openings(openings, resolution, line_distance=0.2):
    """Cells within ``line_distance`` (metres) of an opening of a wall line."""
    if not openings.any():
        return np.zeros(openings.shape, dtype=bool)
    return distance_to_false(np.ascontiguousarray(~openings)) <= line_distance / resolution


def border_wall_cells(basin_labels, pairs, on_line):
    """For each touching pair of basins, its border cells and how many of them lie on a wall line.

    Parameters
    ----------
    basin_labels : ndarray of int32, shape (H, W)
        Basin of each cell, -1 for none.
    pairs : ndarray of int64, shape (n, 2)
        Touching pairs ``(a, b)``, ``a < b``, sorted (:func:`segmap.regions.label_adjacency`).
    on_line : ndarray of bool, shape (H, W)
        Cells near an opening (:func:`near_openings`).

    Returns
    -------
    cells, on : ndarray of int64, shape (n,)
        Border cells of each pair (cells of either basin with an 8-neighbour
        in the other; a cell touching several basins counts for the lowest)
        and how many of them are ``on_line``.
    """
    labels = np.ascontiguousarray(basin_labels)
    n = pairs.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    cells, others = border_cells(labels)
    own = labels.ravel()[cells].astype(np.int64)
    lo, hi = np.minimum(own, others), np.maximum(own, others)
    base = int(max(pairs.max(), hi.max() if hi.size else 0)) + 1
    keys = pairs[:, 0] * base + pairs[:, 1]
    index = np.clip(np.searchsorted(keys, lo * base + hi), 0, n - 1)
    valid = keys[index] == lo * base + hi
    index, cells = index[valid], cells[valid]
    total = np.bincount(index, minlength=n).astype(np.int64)
    on = np.bincount(index, weights=on_line.ravel()[cells], minlength=n).astype(np.int64)
    return total, on


class LineSides:
    """Which side of each wall-line piece the cells of each region lie on, as regions fuse.

    Parameters
    ----------
    counts : ndarray of int64, shape (m, 4)
        ``piece, basin, side, cells`` (:func:`side_counts`).
    n_basins : int
    """

    def __init__(self, counts, n_basins):
        self._sides = {}
        for piece, basin, side, cells in counts.tolist():
            entry = self._sides.setdefault(basin, {}).setdefault(piece, [0, 0])
            entry[side] += cells

    def separation(self, a, b, min_share=0.1):
        """How cleanly one wall-line piece puts ``a`` on one side and ``b`` on the other.

        For each piece near both regions, the smaller of the share of ``a``'s
        cells on its side and of ``b``'s on the other, for the better
        assignment of sides; the largest over the pieces. A piece counts
        only where each region holds at least ``min_share`` of the two's
        cells near it.

        Returns
        -------
        float
            0 (no piece between them) .. 1 (a piece separates them cleanly).
        """
        sides_a, sides_b = self._sides.get(a, {}), self._sides.get(b, {})
        if len(sides_b) < len(sides_a):
            sides_a, sides_b = sides_b, sides_a
        best = 0.0
        for piece, (a0, a1) in sides_a.items():
            other = sides_b.get(piece)
            if other is None:
                continue
            b0, b1 = other
            na, nb = a0 + a1, b0 + b1
            if min(na, nb) < min_share * (na + nb):
                continue
            best = max(best, min(a0 / na, b1 / nb), min(a1 / na, b0 / nb))
        return best

    def fused(self, keep, gone):
        """Record that region ``gone`` joined ``keep``."""
        joined = self._sides.pop(gone, {})
        kept = self._sides.pop(keep, {})
        # The smaller table into the larger, so that a chain of fusions costs
        # no more than the pieces' count times its depth.
        if len(joined) > len(kept):
            kept, joined = joined, kept
        self._sides[keep] = kept
        for piece, (s0, s1) in joined.items():
            entry = kept.setdefault(piece, [0, 0])
            entry[0] += s0
            entry[1] += s1


def snap_borders(labels, lines, reach_cells, kinds=(0,), min_share=0.25):
    """Move borders between labels onto the wall-line pieces they run near (in place).

    Near a piece (within ``reach_cells`` of it, along its length) the label
    holding most of one side is that side's; the other side's is the label
    holding most of it, or, where one label holds most of both sides (the
    border lies well beyond the line), the next label of the side it holds
    least of. Where two labels are found so, each holding at least
    ``min_share`` of its side, their cells in the window swap sides so that
    their border runs along the piece: the mean-shift puts a border
    somewhere in an opening, the wall line says where.

    Parameters
    ----------
    labels : ndarray of int32, shape (H, W)
        Basin of each cell, -1 for none; modified in place.
    lines : WallLines
    reach_cells : int
    kinds : tuple of int
        Which pieces: 0 openings, 1 extensions.
    min_share : float
        Share of a side's labelled cells each of the two labels must hold there.

    Returns
    -------
    int
        Cells relabelled.
    """
    counts = side_counts(labels, lines, reach_cells, kinds)
    if counts.shape[0] == 0:
        return 0
    n_pieces = lines.pieces.shape[0]
    before = np.full(n_pieces, -1, dtype=np.int64)
    after = np.full(n_pieces, -1, dtype=np.int64)
    starts = np.flatnonzero(np.r_[True, counts[1:, 0] != counts[:-1, 0]])
    ends = np.r_[starts[1:], counts.shape[0]]
    # One decision per piece (a few per wall line, not per cell).
    for first, last in zip(starts.tolist(), ends.tolist()):
        rows = counts[first:last]
        sides = [rows[rows[:, 2] == side] for side in (0, 1)]
        if any(side.shape[0] == 0 for side in sides):
            continue
        totals = [float(side[:, 3].sum()) for side in sides]
        top = [int(side[np.argmax(side[:, 3]), 1]) for side in sides]
        pick = list(top)
        if top[0] == top[1]:
            # One label holds most of both sides: the other label is the
            # strongest rival on the side where that label is weaker.
            share = [float(side[side[:, 1] == top[0], 3].sum()) / total
                     for side, total in zip(sides, totals)]
            weak = int(np.argmin(share))
            rivals = sides[weak][sides[weak][:, 1] != top[0]]
            if rivals.shape[0] == 0:
                continue
            pick[weak] = int(rivals[np.argmax(rivals[:, 3]), 1])
        held = [float(side[side[:, 1] == label, 3].sum()) / total
                for side, label, total in zip(sides, pick, totals)]
        if min(held) >= min_share:
            before[counts[first, 0]], after[counts[first, 0]] = pick
    moved = 0
    for k, direction in enumerate(lines.directions.tolist()):
        chosen = np.flatnonzero((lines.pieces[:, 0] == k) & (before >= 0))
        if chosen.size:
            moved += snap_to_pieces(labels, np.ascontiguousarray(lines.pieces[chosen, 1:4]),
                                    math.sin(direction), math.cos(direction), int(reach_cells),
                                    before[chosen].copy(), after[chosen].copy())
    return moved


class WallTest:
    """A fusion decision that keeps apart two regions a wall line separates.

    It plugs into :func:`segmap.fusion.fuse_by_saddle` as its ``convexity``
    object (``allows(a, b, score)`` and ``fused(keep, gone)``) and wraps the
    decision that would be made without it (a
    :class:`segmap.fusion.ConvexityTest`, or none): a pair whose border
    scores below ``below`` is refused when a wall-line piece puts the two
    regions on its two sides with a separation (:meth:`LineSides.separation`)
    of at least ``min_separation``; otherwise the wrapped decision decides.

    Parameters
    ----------
    sides : LineSides
        Which side of each piece the basins lie on (:func:`side_counts`).
    min_separation : float
        0..1; 0.9 keeps apart only pairs a piece separates almost cleanly.
    below : float
        Borders scoring at least this fuse whatever the wall lines say.
    inner : object, optional
        The wrapped decision, with ``allows`` and ``fused``.
    """

    def __init__(self, sides, *, min_separation=0.9, below=0.87, inner=None):
        self.sides = sides
        self.min_separation = min_separation
        self.below = below
        self.inner = inner

    def allows(self, a, b, score, leads_on=None):
        """May regions ``a`` and ``b`` (roots) fuse across a border of ``score``?

        ``leads_on`` is passed on to the wrapped decision
        (:meth:`segmap.fusion.ConvexityTest.allows`).
        """
        if score < self.below and self.sides.separation(a, b) >= self.min_separation:
            return False
        return True if self.inner is None else self.inner.allows(a, b, score, leads_on)

    def fused(self, keep, gone):
        """Record that region ``gone`` joined ``keep``."""
        self.sides.fused(keep, gone)
        if self.inner is not None:
            self.inner.fused(keep, gone)


class WallLinesNear:
    """Whether a wall line runs between two regions near a cell of their border.

    The wall lines are found in a window around the cell (a border's saddle)
    only: as far from it as a line reaches across an opening (``max_opening``)
    plus a wall segment's shortest length and ``reach``, so a door's jambs and
    the walls they continue are inside it. A map with few such questions pays
    for a few small windows rather than for its whole area; each window's
    lines are kept for the next question about the same cell.

    Parameters
    ----------
    obstacle : ndarray of bool, shape (H, W)
        Walls at the map's resolution, clutter left out.
    basin_labels : ndarray of int32, shape (H, W)
        Basin of each cell, -1 for none.
    resolution : float
        Metres per cell.
    params : WallParams, optional
    reach : float
        How far (metres) to either side of a piece of a line (an opening or
        an extension) the regions' cells count (:func:`side_counts`).
    """

    def __init__(self, obstacle, basin_labels, resolution, params=None, reach=1.0):
        self.obstacle, self.basin_labels = obstacle, basin_labels
        self.resolution = resolution
        self.params = params or WallParams()
        self.reach_cells = int(round(reach / resolution))
        self.radius = int(math.ceil((self.params.max_opening + self.params.min_length + reach)
                                    / resolution))
        self._lines = {}

    def between(self, a, b, cell, region_of=None):
        """True where a piece of a line near ``cell`` (flat index) has cells of region ``a`` on one
        side and of region ``b`` on the other (:meth:`LineSides.separation` above 0).

        ``region_of`` maps an array of basins to their regions (the basins themselves when not
        given); it is asked only about the basins in the window, so a question costs the
        window, however many basins the two regions are made of.
        """
        row, col = divmod(int(cell), self.obstacle.shape[1])
        window = (slice(max(row - self.radius, 0), row + self.radius + 1),
                  slice(max(col - self.radius, 0), col + self.radius + 1))
        lines = self._lines.get(cell)
        if lines is None:
            lines = self._lines[cell] = wall_lines(self.obstacle[window], self.resolution,
                                                   self.params)
        if lines.pieces.shape[0] == 0:
            return False
        near = self.basin_labels[window]
        basins, index = np.unique(near, return_inverse=True)
        regions = np.asarray(basins if region_of is None else region_of(basins))
        side = np.where(regions == a, 0, np.where(regions == b, 1, -1)).astype(np.int32)
        side[basins < 0] = -1
        labels = side[index.reshape(near.shape)]
        counts = side_counts(labels, lines, self.reach_cells, kinds=(0, 1))
        return LineSides(counts, 2).separation(0, 1) > 0


#: Rounds of :func:`bay_fronts`' search along a row from the tips found from saddles: each finds
#: the tips across the fronts of the last round's, so a row found from one partition alone
#: reaches this many bays to either side (the drawn rows turned off the grid need 1 or 2).
SPREAD_ROUNDS = 64


def bay_fronts(walls, distance, saddle_cells, resolution, wall_end, furniture_area,
               params=None):
    """The fronts of rows of bays: lines through the tips of partitions that stand side by side.

    Bays (cubicles, booths, offices without a front wall) open onto a corridor along their
    whole width are walled off from each other by partitions, thin walls whose free ends stand
    in a line. A person draws each bay's boundary along that line, across the opening from one
    partition's tip to the next; the mean-shift does not, where the corridor has no clearance
    maximum of its own. The partitions are found from the borders' saddles
    (:func:`segmap.kernels.walls.partition_tips`), and from the tips across the fronts of
    those found (:func:`segmap.kernels.walls.partition_tips_at`): thin walls (free space
    within ``wall_end`` metres on both sides, as a wall's end is measured for
    :data:`segmap.fusion.WALL_ENDS`) at least a wall segment's length long
    (``params.min_length``) that face no end of a thin wall in line ahead (a door's jamb faces
    the other jamb), with the next obstacle across the front no farther than a wall line
    reaches across an opening (``params.max_opening``) and running back parallel to them, and
    part of the building's walls (a piece of the obstacle larger than ``furniture_area`` or
    reaching the map's edge, not a freestanding rack or pallet). A front is kept where its
    tip is one of a row of at least three whose tips find each other across their fronts:
    two walls that end facing each other (a door's jambs) are no row. The row's outer fronts
    reach its side walls.

    Parameters
    ----------
    walls : ndarray of bool, shape (H, W)
        The map's walls (obstacles without clutter).
    distance : ndarray of float64, shape (H, W)
        Distance of each cell to the nearest wall, cells.
    saddle_cells : ndarray of int64
        The borders' saddles (flat indices, -1 for none).
    resolution : float
    wall_end : float
        Metres.
    furniture_area : float
        The largest freestanding piece of furniture, m^2 (``Params.furniture_max_area``).
    params : WallParams, optional

    Returns
    -------
    ndarray of float64, shape (m, 6)
        Each front's two ends (row, col, row, col, in cells) and the partitions' direction out
        of their tips (towards the space the bays open onto).
    """
    params = params or WallParams()
    tips = partition_tips(np.ascontiguousarray(walls), distance,
                          np.ascontiguousarray(saddle_cells, dtype=np.int64),
                          params.min_length / resolution, wall_end / resolution,
                          int(math.ceil(params.max_opening / resolution)))
    if not len(tips):
        return np.zeros((0, 6))
    # The same tip is found from the saddles of several borders, and from several views of
    # the wall's end.
    near = 2 * wall_end / resolution + 2
    min_cos = math.cos(math.radians(10))
    tips = _distinct_tips(tips, near, min_cos)
    # A tip that no saddle led to (the partitions of a row off the grid are staircases, and few
    # saddles lead to their ends) is found from its neighbour across the front, and so on
    # along the row, from the tips each round added: a row found from one tip grows by a bay
    # at either end a round, up to SPREAD_ROUNDS bays.
    new = tips
    for _ in range(SPREAD_ROUNDS):
        across = np.concatenate([new[new[:, kind] == 2][:, [kind + 1, kind + 2, 2, 3]]
                                 for kind in (4, 7)])
        starts = neighbours_within(np.ascontiguousarray(across[:, :2]),
                                   np.ascontiguousarray(tips[:, :2]), near)[0]
        across = across[np.diff(starts) == 0]
        if not len(across):
            break
        # into the wall across, which runs back from the front
        points = np.ascontiguousarray(across[:, :2] - 1.5 * across[:, 2:4])
        more = partition_tips_at(walls, points, params.min_length / resolution,
                                 wall_end / resolution,
                                 int(math.ceil(params.max_opening / resolution)))
        grown = _distinct_tips(np.concatenate([tips, more]), near, min_cos)
        if len(grown) == len(tips):
            break
        tips, new = grown, grown[len(tips):]
    in_row = _in_rows(tips, near, min_cos)
    if in_row.any():
        # Partitions are the building's walls: a freestanding obstacle no larger than a piece
        # of furniture (a rack, a pallet's outline, a desk) is none. Asked of the rows' tips
        # only, and the rows then found again without the others.
        tips = tips[in_row]
        inside = np.clip(np.round(tips[:, :2] - 1.5 * tips[:, 2:4]).astype(np.int64), 0,
                         np.array(walls.shape) - 1)
        tips = tips[larger_pieces(np.ascontiguousarray(walls),
                                  inside[:, 0] * walls.shape[1] + inside[:, 1],
                                  int(furniture_area / resolution ** 2))]
        in_row = _in_rows(tips, near, min_cos)
    fronts = [np.column_stack([tips[in_row & (tips[:, kind] > 0)][:, :2],
                               tips[in_row & (tips[:, kind] > 0)][:, kind + 1:kind + 3],
                               tips[in_row & (tips[:, kind] > 0)][:, 2:4]])
              for kind in (4, 7)]
    return np.ascontiguousarray(np.concatenate(fronts))


def _distinct_tips(tips, near, min_cos):
    """The partitions' tips without repeats: a tip within ``near`` cells of one before it, facing
    the same way, is that one (found from another saddle or another view of the wall's end)."""
    return tips[first_of_groups(np.ascontiguousarray(tips[:, :2]),
                                np.ascontiguousarray(tips[:, 2:4]), near, min_cos)]


def _in_rows(tips, near, min_cos):
    """Which of the partitions' tips (:func:`segmap.kernels.walls.partition_tips`' rows) stand in
    a row of three or more that find each other across their fronts (within ``near`` cells,
    facing the same way). Two walls that end facing each other (a door's two jambs, seen across
    the corridor's width) are no row, nor is a wall's end with whatever stands on either side
    of it."""
    n = len(tips)
    parent = np.arange(n)

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for kind in (4, 7):
        rows = np.flatnonzero(tips[:, kind] == 2)
        starts, found = neighbours_within(np.ascontiguousarray(tips[rows][:, kind + 1:kind + 3]),
                                          np.ascontiguousarray(tips[:, :2]), near)
        for i, first, last in zip(rows.tolist(), starts[:-1].tolist(), starts[1:].tolist()):
            for j in found[first:last].tolist():
                if tips[j, 2:4] @ tips[i, 2:4] >= min_cos:
                    parent[root(j)] = root(i)
    rows = np.array([root(i) for i in range(n)], dtype=np.int64)
    return np.bincount(rows, minlength=n)[rows] >= 3 if n else np.zeros(0, dtype=bool)
