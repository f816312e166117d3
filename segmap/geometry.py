"""Shapes of sets of cells: convex hulls and discs, which fusion, stems and furniture share.

A cell is the unit square around its centre ``(row, col)``, so the hull of a
set of cells encloses every cell whole and a single cell has area 1.
"""

from dataclasses import dataclass

import numpy as np

from .kernels.labels import (disc_dilation, disc_opening, distance_to_false, large_pieces,
                             monotone_chain, out_of_reach, row_extents)


def cell_corners(mask, offset=(0, 0)):
    """Corners of the first and last cell of each row of ``mask``.

    Their convex hull is the hull of all the cells' squares, from four points
    per row instead of four per cell.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
    offset : (int, int)
        Added to the corners' (row, col), to place a box of a larger grid.

    Returns
    -------
    ndarray of float64, shape (4 * rows, 2), or None if ``mask`` is empty
    """
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    sub = mask[rows]
    first = np.argmax(sub, axis=1) + offset[1]
    last = sub.shape[1] - 1 - np.argmax(sub[:, ::-1], axis=1) + offset[1]
    return _row_corners(rows + offset[0], first, last)


def _row_corners(rows, first, last):
    # The corners of each row's first and last cell: (4 * len(rows), 2), as cell_corners.
    n = rows.shape[0]
    out = np.empty((4 * n, 2))
    for k, (row, col) in enumerate(((-0.5, first - 0.5), (0.5, first - 0.5),
                                    (-0.5, last + 0.5), (0.5, last + 0.5))):
        out[k * n:(k + 1) * n, 0] = rows + row
        out[k * n:(k + 1) * n, 1] = col
    return out


class RowExtents:
    """Every label's first and last cell on each row, for the corners of any label's cells.

    One pass over a label image (:func:`segmap.kernels.labels.row_extents`)
    serves every label, where cutting each label's bounding box out of the
    image would cost the sum of the boxes' areas, which overlap without
    bound on a ring or a bent corridor.

    Parameters
    ----------
    labels : ndarray of int32, shape (H, W)
        Labels ``>= 0``; cells below 0 belong to none.
    """

    def __init__(self, labels):
        self.start, self.rows, self.first, self.last = row_extents(
            np.ascontiguousarray(labels, dtype=np.int32))

    def corners(self, label):
        """:func:`cell_corners` of label ``label``'s cells, or None if it has none."""
        if label < 0 or label + 1 >= self.start.shape[0]:
            return None
        span = slice(self.start[label], self.start[label + 1])
        if span.start == span.stop:
            return None
        return _row_corners(self.rows[span], self.first[span], self.last[span])


@dataclass(frozen=True, eq=False)
class Hull:
    """The convex hull of a set of 2-D points.

    Attributes
    ----------
    vertices : ndarray of int64
        Indices of its corners among the points, counter-clockwise in the
        (first, second) coordinate frame.
    volume : float
        Its area (the name scipy.spatial.ConvexHull gives it).
    equations : ndarray of float64, shape (len(vertices), 3)
        One row ``(a, b, c)`` per edge, ``(a, b)`` its outward unit normal: a
        point ``p`` is inside when ``a p0 + b p1 + c <= 0`` for every row.
    """

    vertices: np.ndarray
    volume: float
    equations: np.ndarray


def convex_hull(points):
    """The convex hull of 2-D ``points``, or ``None`` when they enclose no area.

    Andrew's monotone chain (:func:`segmap.kernels.labels.monotone_chain`):
    the corners here are cell corners, multiples of half a cell, so every
    orientation test is exact, and no segmentation imports scipy.spatial
    (about 0.15 s of each `segmap` process) for it.

    Returns
    -------
    Hull or None
    """
    if points is None or len(points) < 3:
        return None
    points = np.asarray(points, dtype=np.float64)
    order = np.lexsort((points[:, 1], points[:, 0]))
    corners = order[monotone_chain(np.ascontiguousarray(points[order, 0]),
                                   np.ascontiguousarray(points[order, 1]))]
    if corners.shape[0] < 3:
        return None
    x, y = points[corners, 0], points[corners, 1]
    next_x, next_y = np.append(x[1:], x[0]), np.append(y[1:], y[0])
    area = 0.5 * float(np.sum(x * next_y - next_x * y))
    if area <= 0:
        return None
    dx, dy = next_x - x, next_y - y
    length = np.hypot(dx, dy)
    a, b = dy / length, -dx / length
    return Hull(vertices=corners, volume=area, equations=np.c_[a, b, -(a * x + b * y)])


def elongation(n_cells, widest):
    """How much longer than wide a set of cells is: its area over the square of its widest diameter.

    ``widest`` is the largest distance (cells) from one of its cells to the
    nearest obstacle, so the diameter is twice it (at least one cell). A
    square is about 1, a 2 x 1 rectangle 2, a corridor ``k`` times longer
    than wide about ``k``.
    """
    return np.asarray(n_cells, dtype=float) / np.maximum(2.0 * np.asarray(widest, dtype=float), 1.0) ** 2


def opening(mask, radius):
    """Morphological opening by a disc of ``radius`` cells (a disc of 0 keeps the mask).

    A cell stays when some disc centre lies within ``radius`` of it, a centre
    being a cell farther than ``radius`` from the outside. A small disc is
    scanned around the mask's cells (:func:`segmap.kernels.labels.disc_opening`);
    a large one, whose scan would cost the disc's area per cell, is found by
    two distance transforms, to the outside and to the centres, so the cost
    stays linear in the box whatever the radius (stems open regions by a
    share of their width).
    """
    if radius <= 0 or not mask.any():
        return mask
    box = bounding_box(mask, 1)
    kept = np.zeros(mask.shape, dtype=bool)
    inside = np.ascontiguousarray(mask[box])
    if radius <= SCANNED_RADIUS:
        kept[box] = disc_opening(inside, disc_offsets(radius))
    else:
        kept[box] = inside & within(distance_to_false(inside) > radius, radius)
    return kept


#: Largest disc radius (cells) that :func:`opening` and :func:`within` scan around
#: each cell; up to here the scan (at most 441 offsets, and only around the mask's
#: cells) is cheaper than a distance transform of the whole box.
SCANNED_RADIUS = 12.0


def disc_offsets(radius):
    """(row, col) offsets of a disc of ``radius`` cells, nearest first (int64, k x 2)."""
    reach = int(np.floor(radius))
    rows, cols = np.mgrid[-reach:reach + 1, -reach:reach + 1]
    length = rows ** 2 + cols ** 2
    order = np.argsort(length, axis=None, kind="stable")
    inside = length.ravel()[order] <= radius * radius
    return np.c_[rows.ravel()[order], cols.ravel()[order]][inside].astype(np.int64)


def thin_parts(mask, distance, radius, min_cells):
    """Pieces of ``mask`` that a disc of ``radius`` cells cannot enter, of ``min_cells`` or more.

    What a morphological opening by the disc takes away, as 8-connected
    pieces; the smaller ones (a room's corners, a dent in a wall) are left out.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
    distance : ndarray of float64, shape (H, W)
        Distance (cells) of each cell of ``mask`` to the nearest cell outside it.
    radius : float
    min_cells : float

    Returns
    -------
    ndarray of bool, shape (H, W)
    """
    if radius <= SCANNED_RADIUS:
        thin = out_of_reach(distance, float(radius), disc_offsets(radius))
    else:
        # A disc this large would be scanned around every cell (a finely resolved map's
        # passage is tens of cells wide); the cells no centre is within reach of are the same.
        thin = (distance > 0) & (distance <= radius) & ~within(distance > radius, radius)
    return large_pieces(thin & mask, int(np.ceil(min_cells)))


def within(targets, radius):
    """Cells no farther than ``radius`` (cells) from a ``targets`` cell; the map's edge is none."""
    result = np.zeros(targets.shape, dtype=bool)
    box = bounding_box(targets, int(np.ceil(radius)))
    if box is None:
        return result
    if radius <= SCANNED_RADIUS:
        result[box] = disc_dilation(np.ascontiguousarray(targets[box]), disc_offsets(radius))
        return result
    pad = int(np.ceil(radius)) + 1
    away = np.pad(~targets[box], pad, constant_values=True)
    result[box] = distance_to_false(away)[pad:-pad, pad:-pad] <= radius
    return result


def bounding_box(mask, margin):
    """Slices of the rows and columns holding ``mask``'s cells, ``margin`` wider; None if empty."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return None
    return (slice(max(rows[0] - margin, 0), rows[-1] + margin + 1),
            slice(max(cols[0] - margin, 0), cols[-1] + margin + 1))
