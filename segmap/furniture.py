"""Furniture: obstacle cells inside a room's outline belong to that room.

People count the desk against a wall, the cupboard in a corner, as part of
the room they stand in; a map shows them as obstacles merged with the wall,
so neither the regions nor the clutter rule (:mod:`segmap.clearance`, for
free-standing pieces) reach them. This stage draws each room-like region's
outline and gives it the obstacle cells inside:

* the outline is the convex hull of the region, or its minimum-area bounding
  rectangle when the region fills most of that rectangle (a desk in a corner
  cuts the corner off a room: the hull cuts across the desk diagonally, the
  rectangle keeps the corner);
* regions that are far from convex (corridors with bends, rings, halls with
  wings) get no outline, since theirs would cover walls and other rooms;
* the cells of a region near its border with another region (the stub a room
  pushes into its doorway) are left out before the outline is drawn, or the
  hull would reach across the wall on both sides of every door;
* a cell inside two outlines is left alone, and so are claimed parts thinner
  than the narrowest passage (``sliver_width``): those are the stair-step pixels of a slanted
  wall that the outline grazes, not furniture;
* a claimed piece is furniture only if it is no larger than
  ``furniture_max_area`` and compact (:data:`FURNITURE_ELONGATION`): a long thin
  piece is a wall the outline runs along, a large one a block of the
  building (a stairwell the corridor runs round).

Only cells that no region labels and no path may use are given away, so the
free-space partition, the graph and the paths do not change; ``labels.png``
does. Measured by ``make eval`` on the shared benchmark half (furnished maps
against the plain maps' ground truth): mean Bormann recall 92.4 -> 95.1 at
precision 97.7 -> 97.5, and on the plain maps precision 97.8 -> 97.6.
"""

import numpy as np

from .clearance import remove_small_components, thinnest_radius
from .geometry import RowExtents, bounding_box, cell_corners, convex_hull, opening, within
from .kernels.labels import border_cells, count_labels, label_pieces, lookup, pieces_touching


#: A region gets an outline only if it fills at least this share of its convex hull: bent
#: corridors, rings and halls with wings do not, since theirs would cover walls and other rooms.
OUTLINE_SOLIDITY = 0.75
#: A region filling at least this share of its smallest bounding rectangle is rectangular and
#: takes the rectangle as its outline, so a desk in a corner is labelled whole.
OUTLINE_RECTANGULARITY = 0.9
#: Furniture is compact enough: its area at most this many times its largest inscribed disc's
#: (a 0.6 x 2 m desk is about 4; a 0.3 m wall 3 m long that an outline runs along, 13). The
#: fusion's freestanding furniture is compact by the same measure, or short
#: (:func:`segmap.fusion.freestanding_furniture`).
FURNITURE_ELONGATION = 8.0


def label_furniture(labels, claimable, resolution, *, passage, max_area, solidity=None,
                    rectangularity=None, max_elongation=None):
    """Labels with the claimable cells inside room-like regions' outlines added.

    Parameters
    ----------
    labels : ndarray of int32, shape (H, W)
        Region labels, 0 = none.
    claimable : ndarray of bool, shape (H, W)
        Cells that may be given to a region (obstacles no region labels).
    resolution : float
        Metres per cell.
    passage : float
        The narrowest passage (metres). Claimed parts narrower than about this
        are not labelled (the stair steps of a slanted wall that an outline
        grazes), and a region's cells nearer than twice this to another
        region's are left out of its outline (the stub a room pushes into its
        doorway would stretch the outline across the wall beside the door).
    max_area : float
        A claimed piece (8-connected) of more than this many m^2 is a block of
        the building, not furniture.
    solidity, rectangularity, max_elongation : float, optional
        :data:`OUTLINE_SOLIDITY`, :data:`OUTLINE_RECTANGULARITY` and
        :data:`FURNITURE_ELONGATION` by default.

    Returns
    -------
    ndarray of int32, shape (H, W)
        A new label image; ``labels`` is not modified.
    """
    solidity = OUTLINE_SOLIDITY if solidity is None else solidity
    rectangularity = OUTLINE_RECTANGULARITY if rectangularity is None else rectangularity
    max_elongation = FURNITURE_ELONGATION if max_elongation is None else max_elongation
    labels = np.asarray(labels)
    claimable = np.asarray(claimable, dtype=bool) & (labels == 0)
    if not labels.size or int(labels.max()) == 0 or not claimable.any():
        return labels.astype(np.int32, copy=True)
    sizes = count_labels(labels, int(labels.max()) + 1, np.zeros((0, 0), dtype=bool))
    # Outlines from every region's row extents at once; only a room-like region's outline
    # (convex, so its box is about its area) is then filled in. One full-size label array
    # serves the borders and the extents, and is gone before the claims are made: on a
    # large map this stage holds the peak memory.
    core_labels = labels.astype(np.int32, copy=True)
    core_labels -= 1  # -1 = none
    core_labels[near_other_region(core_labels, 2.0 * passage / resolution)] = -1
    extents = RowExtents(core_labels)
    del core_labels
    claim = np.zeros(labels.shape, dtype=np.int32)
    claims = np.zeros(labels.shape, dtype=np.uint8)
    for region in range(1, sizes.shape[0]):
        outline = outline_of_corners(extents.corners(region - 1), sizes[region],
                                     solidity, rectangularity)
        if outline is None:
            continue
        planes, (r0, r1, c0, c1) = outline
        r0, c0 = max(r0, 0), max(c0, 0)
        r1, c1 = min(r1, labels.shape[0]), min(c1, labels.shape[1])
        if r0 >= r1 or c0 >= c1:
            continue
        inside = cells_inside(planes, r0, r1, c0, c1) & claimable[r0:r1, c0:c1]
        claim[r0:r1, c0:c1][inside] = region
        claims[r0:r1, c0:c1] += inside
    taken = (claims == 1) & (claim > 0)
    taken &= opening(taken, 0.5 * passage / resolution)
    taken &= ~remove_small_components(taken, max_area / resolution ** 2, max_elongation,
                                      min_radius=thinnest_radius(resolution))
    out = labels.astype(np.int32, copy=True)
    # Only the claims' box (and the cells around it) can hold a claimed piece or what it
    # touches: on a large open map that is a small part of the map, or nothing.
    box = bounding_box(taken, 1)
    if box is None:
        return out
    taken, claim, near = taken[box], claim[box], out[box]
    near[taken] = claim[taken]
    near[taken & ~touching_their_region(near, taken)] = 0
    return out


def touching_their_region(labels, claimed):
    """Claimed cells in a piece (8-connected, one label) that touches an unclaimed cell of its label.

    A claimed piece that touches no cell of its region (another region or a
    sliver lies between) is not that region's furniture.
    """
    marked = np.where(claimed, labels, np.int32(-1)).astype(np.int32, copy=False)
    pieces, count = label_pieces(marked)
    del marked
    if count == 0:
        return claimed
    attached = pieces_touching(pieces, count, np.ascontiguousarray(labels, dtype=np.int32),
                               np.ascontiguousarray(claimed))
    return lookup(attached, pieces, False)


def near_other_region(labels, margin):
    """Cells within ``margin`` (cells) of a place where two regions touch (8-neighbours).

    ``labels``: int32 regions from 0, -1 for none.
    """
    cells, _ = border_cells(np.ascontiguousarray(labels, dtype=np.int32))
    border = np.zeros(labels.shape, dtype=bool)
    border.ravel()[cells] = True
    return within(border, margin)


def region_outline(mask, n_cells, solidity, rectangularity):
    """The outline of one region as half-planes, or ``None`` if it is not room-like.

    :func:`outline_of_corners` of the mask's cells.

    Parameters
    ----------
    mask : ndarray of bool
        The region's cells the outline is drawn around (its box of the map).
    n_cells : int
        The region's whole size, for the solidity and rectangularity tests.

    Returns
    -------
    (planes, bounds) or None
        ``planes``: rows ``(a, b, c)``, a cell centre ``(r, c)`` being inside
        when ``a r + b c + c <= 0`` for every row; ``bounds``: the rows and
        columns ``(r0, r1, c0, c1)`` (half-open) the outline can cover, in
        ``mask``'s frame.
    """
    return outline_of_corners(cell_corners(mask), n_cells, solidity, rectangularity)


def outline_of_corners(corners, n_cells, solidity, rectangularity):
    """The outline around cells given by their corners (:func:`segmap.geometry.cell_corners`).

    See :func:`region_outline`; ``None`` also when ``corners`` is None.
    """
    hull = convex_hull(corners)
    if hull is None:
        return None
    if n_cells < solidity * hull.volume:  # volume of a 2-D hull is its area
        return None
    vertices = corners[hull.vertices]
    planes = hull.equations
    rectangle = _min_area_rectangle(vertices)
    if rectangle is not None and n_cells >= rectangularity * rectangle[0]:
        planes, vertices = rectangle[1], rectangle[2]
    low = np.floor(vertices.min(axis=0)).astype(int)
    high = np.ceil(vertices.max(axis=0)).astype(int) + 1
    return planes, (low[0], high[0], low[1], high[1])


def cells_inside(planes, r0, r1, c0, c1):
    """Cells of rows r0..r1-1, columns c0..c1-1 whose centres satisfy every half-plane."""
    rows = np.arange(r0, r1, dtype=float)
    cols = np.arange(c0, c1, dtype=float)
    a, b, c = planes[:, 0], planes[:, 1], planes[:, 2]
    # Each half-plane bounds a row's columns from one side: b * col <= -(a * row + c).
    limit = -(np.outer(rows, a) + c)  # rows x planes
    tol = 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = limit / b
    low = np.max(np.where(b < -tol, bound, -np.inf), axis=1, initial=-np.inf)
    high = np.min(np.where(b > tol, bound, np.inf), axis=1, initial=np.inf)
    flat_ok = np.all(np.where(np.abs(b) <= tol, limit >= -tol, True), axis=1)
    inside = (cols[None, :] >= low[:, None] - tol) & (cols[None, :] <= high[:, None] + tol)
    return inside & flat_ok[:, None]


def _min_area_rectangle(vertices):
    """Smallest rectangle around a convex polygon, one side on one of its edges.

    Returns ``(area, planes, corners)`` or ``None`` for a degenerate polygon.
    """
    edges = np.roll(vertices, -1, axis=0) - vertices
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    keep = lengths > 1e-12
    if not keep.any():
        return None
    along = edges[keep] / lengths[keep, None]  # unit vectors (dr, dc)
    across = np.c_[-along[:, 1], along[:, 0]]
    u = vertices @ along.T  # vertices x directions
    v = vertices @ across.T
    u0, u1, v0, v1 = u.min(axis=0), u.max(axis=0), v.min(axis=0), v.max(axis=0)
    areas = (u1 - u0) * (v1 - v0)
    best = int(np.argmin(areas))
    d, n = along[best], across[best]
    # a r + b c + c0 <= 0 for the four sides: d.p <= u1, -d.p <= -u0, n.p <= v1, -n.p <= -v0
    planes = np.array([[d[0], d[1], -u1[best]], [-d[0], -d[1], u0[best]],
                       [n[0], n[1], -v1[best]], [-n[0], -n[1], v0[best]]])
    corners = np.array([u0[best] * d + v0[best] * n, u1[best] * d + v0[best] * n,
                        u1[best] * d + v1[best] * n, u0[best] * d + v1[best] * n])
    return float(areas[best]), planes, corners
