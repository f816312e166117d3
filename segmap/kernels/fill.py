"""Numba kernel of the wavefront that labels free cells from the regions, widest space first."""

import numpy as np
from numba import njit

_NEIGHBOUR_ROWS = np.array([-1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)
_NEIGHBOUR_COLS = np.array([-1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)


@njit(cache=True, nogil=True)
def _on_frontier(labels, passable, r, c):
    # A labelled cell the waves can start from: one with an unlabelled passable neighbour.
    height, width = labels.shape
    for k in range(8):
        rr = r + _NEIGHBOUR_ROWS[k]
        cc = c + _NEIGHBOUR_COLS[k]
        if 0 <= rr < height and 0 <= cc < width and labels[rr, cc] < 0 and passable[rr, cc]:
            return True
    return False


@njit(cache=True, nogil=True)
def clearance_fill(labels, passable, distance, levels_per_cell):
    """Grow labels through passable cells, widest space first (a watershed on the distance).

    A priority flood: the frontier cell farthest from obstacles is taken next,
    and a cell reached from a lower frontier is taken at that lower level, so
    two labels meet where the free space is narrowest between them: in
    doorways rather than half-way between their safe areas.

    Parameters
    ----------
    labels : ndarray of int32, shape (H, W)
        -1 where unlabelled; modified in place.
    passable : ndarray of bool, shape (H, W)
    distance : ndarray of float64, shape (H, W)
        Distance to the nearest obstacle, in cells.
    levels_per_cell : int
        Resolution of the priority levels (distance is quantised to 1/levels_per_cell).

    Returns
    -------
    filled : int
        Number of cells labelled by the flood.
    """
    height, width = labels.shape
    top = 0
    for r in range(height):
        for c in range(width):
            if passable[r, c]:
                level = int(distance[r, c] * levels_per_cell)
                if level > top:
                    top = level
    head, tail, link = _buckets(top, height * width)
    for r in range(height):
        for c in range(width):
            if labels[r, c] >= 0 and _on_frontier(labels, passable, r, c):
                _append(head, tail, link, min(int(distance[r, c] * levels_per_cell), top),
                        r * width + c)
    return _flood(labels, passable, distance, levels_per_cell, head, tail, link, top)


@njit(cache=True, nogil=True)
def clearance_refill(labels, passable, distance, levels_per_cell, cells):
    """:func:`clearance_fill` of a few unlabelled cells, at their cost rather than the map's.

    The same labels as :func:`clearance_fill` when ``cells`` are the only
    unlabelled passable cells that a label borders (the cells a fill had
    labelled, cleared again): the flood's frontier is then their labelled
    neighbours, taken in raster order as the whole map's scan takes them,
    and it reaches no other cell.

    Parameters
    ----------
    labels, passable, distance, levels_per_cell
        As for :func:`clearance_fill`.
    cells : ndarray of int64
        Flat indices of the unlabelled cells, in increasing order.

    Returns
    -------
    filled : int
    """
    height, width = labels.shape
    frontier = np.empty(8 * cells.shape[0], dtype=np.int64)
    count = 0
    for i in cells:
        r = i // width
        c = i - r * width
        if not passable[r, c] or labels[r, c] >= 0:
            continue  # not a cell the flood can enter
        for k in range(8):
            rr = r + _NEIGHBOUR_ROWS[k]
            cc = c + _NEIGHBOUR_COLS[k]
            if 0 <= rr < height and 0 <= cc < width and labels[rr, cc] >= 0:
                frontier[count] = rr * width + cc
                count += 1
    frontier = np.unique(frontier[:count])
    top = 0
    for i in frontier:
        top = max(top, int(distance[i // width, i % width] * levels_per_cell))
    head, tail, link = _buckets(top, height * width)
    for i in frontier:
        _append(head, tail, link, int(distance[i // width, i % width] * levels_per_cell), i)
    return _flood(labels, passable, distance, levels_per_cell, head, tail, link, top)


@njit(cache=True, nogil=True)
def _buckets(top, n):
    # One bucket per level, each a list linked through ``link`` (32 bits, written only for the
    # cells queued: a flood over a few cells touches only their pages of it).
    return (np.full(top + 1, -1, dtype=np.int64), np.full(top + 1, -1, dtype=np.int64),
            np.empty(n, dtype=np.int32))


@njit(cache=True, nogil=True)
def _append(head, tail, link, level, i):
    link[i] = -1
    if tail[level] < 0:
        head[level] = i
    else:
        link[tail[level]] = i
    tail[level] = i


@njit(cache=True, nogil=True)
def _flood(labels, passable, distance, levels_per_cell, head, tail, link, top):
    # A cell is labelled exactly when it is queued (the frontier's cells already are), so its
    # label says whether it was reached.
    height, width = labels.shape
    filled = 0
    current = top
    while current >= 0:
        i = head[current]
        if i < 0:
            current -= 1
            continue
        head[current] = link[i]
        if head[current] < 0:
            tail[current] = -1
        r = i // width
        c = i - r * width
        value = labels[r, c]
        for k in range(8):
            rr = r + _NEIGHBOUR_ROWS[k]
            cc = c + _NEIGHBOUR_COLS[k]
            if rr < 0 or rr >= height or cc < 0 or cc >= width:
                continue
            if labels[rr, cc] >= 0 or not passable[rr, cc]:
                continue
            labels[rr, cc] = value
            filled += 1
            _append(head, tail, link, min(int(distance[rr, cc] * levels_per_cell), current),
                    rr * width + cc)
    return filled
