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
    n = height * width
    top = 0
    for r in range(height):
        for c in range(width):
            if passable[r, c]:
                level = int(distance[r, c] * levels_per_cell)
                if level > top:
                    top = level
    # One bucket per level, each a list linked through ``link``. A cell is
    # labelled exactly when it is queued (the frontier's cells already are),
    # so its label says whether it was reached; 32-bit links halve the
    # traffic of the one array as large as the map.
    head = np.full(top + 1, -1, dtype=np.int64)
    tail = np.full(top + 1, -1, dtype=np.int64)
    link = np.full(n, -1, dtype=np.int32)
    for r in range(height):
        for c in range(width):
            if labels[r, c] >= 0 and _on_frontier(labels, passable, r, c):
                i = r * width + c
                level = min(int(distance[r, c] * levels_per_cell), top)
                if tail[level] < 0:
                    head[level] = i
                else:
                    link[tail[level]] = i
                tail[level] = i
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
            j = rr * width + cc
            if labels[rr, cc] >= 0 or not passable[rr, cc]:
                continue
            labels[rr, cc] = value
            filled += 1
            level = min(int(distance[rr, cc] * levels_per_cell), current)
            if tail[level] < 0:
                head[level] = j
            else:
                link[tail[level]] = j
            tail[level] = j
    return filled
