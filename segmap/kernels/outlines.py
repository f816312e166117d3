"""Numba kernels of the region outlines: the boundaries of label images as polygon rings.

Geometry: cell ``(r, c)`` is the square between corners ``(r, c)`` and
``(r + 1, c + 1)``; corner ``(R, C)`` lies at local ``x = C``, ``y = H - R``
(the map's frame, ``y`` up). A boundary edge is a side of a labelled cell
whose neighbour across it has another label, directed so that the cell lies
on its left: outer boundaries then run counter-clockwise and boundaries of
holes clockwise.

Where two cells of one label touch only at a corner, the boundary turns
round each of them (it keeps the cells apart), so the interior of every ring
is 4-connected, as a polygon's interior must be. A ring that comes back to
such a corner is split there into loops that each pass it once, so every
ring is simple and the polygons are valid: two pieces of a region that meet
at a corner are two polygons, and a hole that meets the outer boundary at a
corner is a hole touching the shell there.
"""

import numpy as np
from numba import njit

from .labels import find_root

# Directions of a boundary edge, counter-clockwise in the map's frame:
# east (+C), north (-R), west (-C), south (+R).
_DR = np.array([0, -1, 0, 1], dtype=np.int64)
_DC = np.array([1, 0, -1, 0], dtype=np.int64)


@njit(cache=True, nogil=True)
def _owner(vertex, direction, width):
    # The cell on the left of the edge that leaves corner ``vertex`` in ``direction``.
    r = vertex // (width + 1)
    c = vertex - r * (width + 1)
    if direction == 0:
        return r - 1, c      # east: the bottom side of (r - 1, c)
    if direction == 1:
        return r - 1, c - 1  # north: the right side of (r - 1, c - 1)
    if direction == 2:
        return r, c - 1      # west: the top side of (r, c - 1)
    return r, c              # south: the left side of (r, c)


@njit(cache=True, nogil=True)
def label_outlines(labels):
    """The boundary rings of every positive label, each a simple closed polyline.

    Parameters
    ----------
    labels : ndarray of int, shape (H, W)
        0 (or below) = no label.

    Returns
    -------
    corners : ndarray of int32, shape (n, 2)
        Corner ``(R, C)`` of every ring vertex, ring after ring; only the
        corners where the boundary turns, each ring listed once round (not
        closed).
    starts : ndarray of int64, shape (n_rings + 1,)
        Ring ``k`` is ``corners[starts[k]:starts[k + 1]]``.
    ring_label : ndarray of int64, shape (n_rings,)
    ring_piece : ndarray of int64, shape (n_rings,)
        The 4-connected piece of its label that the ring bounds, named by the
        flat index of the piece's first cell in raster order.
    ring_area : ndarray of float64, shape (n_rings,)
        Signed area in cells: positive for an outer boundary
        (counter-clockwise), negative for a hole.
    """
    height, width = labels.shape
    n_vertices = (height + 1) * (width + 1)
    # Pieces: union-find over 4-neighbours of equal label, the root of each
    # piece its first cell; in the same raster pass, the boundary edges, one
    # bit per direction at their start corner: east 1, north 2, west 4, south 8.
    parent = np.empty(height * width, dtype=np.int32)
    present = np.zeros(n_vertices, dtype=np.uint8)
    n_edges = 0
    for r in range(height):
        for c in range(width):
            v = labels[r, c]
            i = r * width + c
            parent[i] = i
            if v <= 0:
                continue
            # A cell joins the piece of its left or upper neighbour; only
            # where both have its label may two pieces meet.
            left = c > 0 and labels[r, c - 1] == v
            up = r > 0 and labels[r - 1, c] == v
            if left:
                parent[i] = find_root(parent, i - 1)
                if up:
                    a = parent[i]
                    b = find_root(parent, i - width)
                    if a != b:
                        parent[max(a, b)] = min(a, b)
                        parent[i] = min(a, b)
            elif up:
                parent[i] = find_root(parent, i - width)
            top = r * (width + 1) + c          # corner (r, c)
            bottom = top + width + 1           # corner (r + 1, c)
            if not up:
                present[top + 1] |= 4          # the top side, west from (r, c + 1)
                n_edges += 1
            if r == height - 1 or labels[r + 1, c] != v:
                present[bottom] |= 1           # the bottom side, east from (r + 1, c)
                n_edges += 1
            if not left:
                present[top] |= 8              # the left side, south from (r, c)
                n_edges += 1
            if c == width - 1 or labels[r, c + 1] != v:
                present[bottom + 1] |= 2       # the right side, north from (r + 1, c + 1)
                n_edges += 1
    remaining = present.copy()
    # Every ring has at least four edges and at most one corner per edge.
    most_rings = n_edges // 4 + 1
    corners = np.empty((n_edges, 2), dtype=np.int32)
    starts = np.zeros(most_rings + 1, dtype=np.int64)
    ring_label = np.empty(most_rings, dtype=np.int64)
    ring_piece = np.empty(most_rings, dtype=np.int64)
    ring_area = np.empty(most_rings, dtype=np.float64)
    n_rings = 0
    n_corners = 0
    trace = np.empty(n_edges + 1, dtype=np.int32)
    stack = np.empty(n_edges + 1, dtype=np.int32)
    seen_at = np.full(n_vertices, -1, dtype=np.int32)
    for start in range(n_vertices):
        while remaining[start] != 0:
            first = 0
            while not (remaining[start] >> first) & 1:
                first += 1
            r0, c0 = _owner(start, first, width)
            label = labels[r0, c0]
            piece = find_root(parent, r0 * width + c0)
            # Follow the boundary, turning left where it can (round the cell
            # on its left), else straight on, else right, until the start edge.
            m = 0
            vertex = start
            direction = first
            while True:
                remaining[vertex] &= np.uint8(0xFF ^ (1 << direction))
                row = vertex // (width + 1)
                nxt = (row + _DR[direction]) * (width + 1) + vertex - row * (width + 1) \
                    + _DC[direction]
                chosen = -1
                for turn in (1, 0, 3):
                    d = (direction + turn) % 4
                    if (present[nxt] >> d) & 1:
                        orow, ocol = _owner(nxt, d, width)
                        if labels[orow, ocol] == label:
                            chosen = d
                            break
                if chosen < 0:
                    break  # cannot happen: every corner has as many edges in as out
                if chosen != direction:
                    trace[m] = nxt
                    m += 1
                if nxt == start and chosen == first:
                    break
                vertex = nxt
                direction = chosen
            # Split at corners the ring passes twice: the loop between the two
            # passes is a ring of its own.
            top = 0
            for k in range(m):
                v = trace[k]
                at = seen_at[v]
                if at < 0:
                    seen_at[v] = top
                    stack[top] = v
                    top += 1
                    continue
                for q in range(at + 1, top):
                    seen_at[stack[q]] = -1
                n_corners, n_rings = _emit(stack, at, top, corners, starts, n_corners, n_rings,
                                           ring_label, ring_piece, ring_area, label, piece, width)
                top = at + 1
            for q in range(top):
                seen_at[stack[q]] = -1
            n_corners, n_rings = _emit(stack, 0, top, corners, starts, n_corners, n_rings,
                                       ring_label, ring_piece, ring_area, label, piece, width)
    return (corners[:n_corners], starts[:n_rings + 1], ring_label[:n_rings],
            ring_piece[:n_rings], ring_area[:n_rings])


@njit(cache=True, nogil=True)
def _emit(stack, lo, hi, corners, starts, n_corners, n_rings, ring_label, ring_piece,
          ring_area, label, piece, width):
    # Ring stack[lo:hi] becomes ring number n_rings.
    area = 0.0
    for k in range(lo, hi):
        v = stack[k]
        w = stack[lo + (k - lo + 1) % (hi - lo)]
        r = v // (width + 1)
        c = v - r * (width + 1)
        rr = w // (width + 1)
        cc = w - rr * (width + 1)
        # The shoelace formula in the map's frame, x = C and y = -R.
        area += float(r * cc - rr * c)
        corners[n_corners, 0] = r
        corners[n_corners, 1] = c
        n_corners += 1
    ring_label[n_rings] = label
    ring_piece[n_rings] = piece
    ring_area[n_rings] = 0.5 * area
    n_rings += 1
    starts[n_rings] = n_corners
    return n_corners, n_rings
