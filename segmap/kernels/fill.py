"""Numba kernel of the geodesic wavefront that labels free cells from the regions."""

import numpy as np
from numba import njit

_NEIGHBOUR_ROWS = np.array([-1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)
_NEIGHBOUR_COLS = np.array([-1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)


@njit(cache=True)
def geodesic_fill(labels, passable):
    """Grow labels through passable cells, breadth first over 8-neighbours.

    Every passable unlabelled cell connected to a labelled one gets the label
    of the nearest labelled cell in steps (ties go to the label whose wave came
    first in raster order, so the result does not depend on anything else).

    Parameters
    ----------
    labels : ndarray of int32, shape (H, W)
        -1 where unlabelled; modified in place.
    passable : ndarray of bool, shape (H, W)
        Cells the wave may enter.

    Returns
    -------
    filled : int
        Number of cells labelled by the wave.
    """
    height, width = labels.shape
    queue = np.empty(height * width, dtype=np.int64)
    head = 0
    tail = 0
    for r in range(height):
        for c in range(width):
            if labels[r, c] >= 0:
                queue[tail] = r * width + c
                tail += 1
    seeds = tail
    while head < tail:
        i = queue[head]
        head += 1
        r = i // width
        c = i - r * width
        value = labels[r, c]
        for k in range(8):
            rr = r + _NEIGHBOUR_ROWS[k]
            cc = c + _NEIGHBOUR_COLS[k]
            if rr < 0 or rr >= height or cc < 0 or cc >= width:
                continue
            if labels[rr, cc] < 0 and passable[rr, cc]:
                labels[rr, cc] = value
                queue[tail] = rr * width + cc
                tail += 1
    return tail - seeds
