"""Convex hulls of sets of cells, the shape measure that fusion and furniture share.

A cell is the unit square around its centre ``(row, col)``, so the hull of a
set of cells encloses every cell whole and a single cell has area 1.
"""

import numpy as np
from scipy.spatial import ConvexHull, QhullError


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
    r = rows.astype(float) + offset[0]
    return np.concatenate([
        np.c_[r - 0.5, first - 0.5], np.c_[r + 0.5, first - 0.5],
        np.c_[r - 0.5, last + 0.5], np.c_[r + 0.5, last + 0.5]])


def convex_hull(points):
    """The convex hull of 2-D ``points``, or ``None`` when they enclose no area.

    Returns
    -------
    scipy.spatial.ConvexHull or None
        ``hull.volume`` is the area, ``points[hull.vertices]`` the corners in
        counter-clockwise order and ``hull.equations`` the half-planes.
    """
    if points is None or len(points) < 3:
        return None
    try:
        return ConvexHull(points)
    except QhullError:  # collinear points: a line of cells has no area to enclose
        return None
