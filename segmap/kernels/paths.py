"""Numba kernels of the path stage, at the map's full resolution.

Geometry: map cell ``(r, c)`` is the closed square ``[r - 0.5, r + 0.5] x
[c - 0.5, c + 0.5]`` in fractional (row, col) coordinates. Obstacles are the
*open* squares of the cells that are not passable, so a segment is free when
it lies in the union of the closed passable squares: it may run along a wall
or through the corner two passable cells share, which is exactly the
8-connectivity the labels, the fill and the adjacency use everywhere else.

Searches run over 8-neighbours with steps of 1 and sqrt(2) cells and break
ties by cell index, so every result is the same whatever the thread count.
The kernels that sweep the whole map release the interpreter (``nogil``), so
the images encoded on another thread while the planner is built
(:func:`segmap.writers.render_outputs`) are not held up by them.
"""

import heapq

import numpy as np
from numba import njit, prange

from .labels import _row_starts, find_root

_SQRT2 = np.sqrt(2.0)
_NEIGHBOUR_ROWS = np.array([-1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)
_NEIGHBOUR_COLS = np.array([-1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)
_NEIGHBOUR_COSTS = np.array([_SQRT2, 1.0, _SQRT2, 1.0, 1.0, _SQRT2, 1.0, _SQRT2])


# -- segments ---------------------------------------------------------------
@njit(cache=True, nogil=True)
def _axis_cells(value):
    # The one or two cell indices whose closed interval holds ``value``.
    shifted = value + 0.5
    low = np.floor(shifted)
    if shifted == low:
        return int(low) - 1, int(low)
    return int(low), int(low)


@njit(cache=True, nogil=True)
def _point_clearance(passable, distance, r, c):
    # Largest clearance among the passable cells whose closed square holds the
    # point; -1 when there is none (the point is inside an obstacle).
    height, width = passable.shape
    ra, rb = _axis_cells(r)
    ca, cb = _axis_cells(c)
    best = -1.0
    for rr in range(ra, rb + 1):
        for cc in range(ca, cb + 1):
            if 0 <= rr < height and 0 <= cc < width and passable[rr, cc]:
                if distance[rr, cc] > best:
                    best = distance[rr, cc]
    return best


@njit(cache=True, nogil=True)
def _grid_lines(a0, a1):
    # The cell boundaries (half-integers) strictly between a0 and a1 along one
    # axis: the first one and how many.
    lo = min(a0, a1)
    hi = max(a0, a1)
    first = np.floor(lo + 0.5) + 0.5
    while not first > lo:
        first += 1.0
    count = 0
    line = first
    while line < hi:
        count += 1
        line += 1.0
    return first, count


@njit(cache=True, nogil=True)
def _cut(a0, delta, first, count, k):
    # The fraction of the segment at its k-th crossing of this axis's lines,
    # crossings taken in the order the segment meets them.
    line = first + k if delta > 0.0 else first + (count - 1 - k)
    return (line - a0) / delta


@njit(cache=True, nogil=True)
def segment_clearance(passable, distance, r0, c0, r1, c1):
    """Whether a segment is free at full resolution, and its least clearance.

    The segment is cut where it crosses the grid lines; each piece lies in
    one cell (or on the line between two) and is free if a passable cell holds
    it. The clearance of a piece is the larger ``distance`` of the passable
    cells holding it. The crossings of the two axes are merged as the segment
    meets them, without a buffer: this runs for every step of every chain.

    Returns
    -------
    clearance : float
        The least clearance over the pieces, or -1.0 if a piece lies in an
        obstacle (the segment is not free).
    """
    dr = r1 - r0
    dc = c1 - c0
    if dr == 0.0 and dc == 0.0:
        return _point_clearance(passable, distance, r0, c0)
    first_r, count_r = _grid_lines(r0, r1) if dr != 0.0 else (0.0, 0)
    first_c, count_c = _grid_lines(c0, c1) if dc != 0.0 else (0.0, 0)
    lowest = np.inf
    k_r = 0
    k_c = 0
    previous = 0.0
    while True:
        t_r = _cut(r0, dr, first_r, count_r, k_r) if k_r < count_r else 2.0
        t_c = _cut(c0, dc, first_c, count_c, k_c) if k_c < count_c else 2.0
        if t_r <= t_c:
            t = t_r
            k_r += 1
        else:
            t = t_c
            k_c += 1
        last = t >= 1.0
        if last:
            t = 1.0
        if t - previous > 1e-12:
            middle = 0.5 * (previous + t)
            # Pieces parallel to an axis keep that coordinate exactly, so a
            # piece on a grid line is recognised as such.
            r = r0 if dr == 0.0 else r0 + middle * dr
            c = c0 if dc == 0.0 else c0 + middle * dc
            here = _point_clearance(passable, distance, r, c)
            if here < 0.0:
                return -1.0
            if here < lowest:
                lowest = here
        previous = t
        if last:
            return lowest


@njit(cache=True, nogil=True)
def polyline_clearances(passable, distance, rows, cols):
    """:func:`segment_clearance` of every segment of a polyline (n points, n - 1 values)."""
    n = rows.shape[0]
    out = np.empty(max(n - 1, 0))
    for k in range(n - 1):
        out[k] = segment_clearance(passable, distance, rows[k], cols[k], rows[k + 1], cols[k + 1])
    return out


@njit(cache=True, nogil=True)
def point_clearances(passable, distance, rows, cols):
    """Clearance of each point (-1 inside an obstacle), as :func:`segment_clearance` of a point."""
    out = np.empty(rows.shape[0])
    for k in range(rows.shape[0]):
        out[k] = _point_clearance(passable, distance, rows[k], cols[k])
    return out


@njit(cache=True, nogil=True)
def block_centres(passable, distance, steps, factor, working_width):
    """The centre of every working cell's block of map cells, and the blocks whose centre is blocked.

    Parameters
    ----------
    passable, distance : ndarray, shape (H, W)
    steps : ndarray of int, shape (n_working,)
        The mean-shift's steps (a cell with a chain has ``steps >= 0``).
    factor, working_width : int
        Map cells per working cell, working cells per row.

    Returns
    -------
    rows, cols : ndarray of float64, shape (n_working,)
        Fractional map ``(row, col)`` of each block's centre.
    blocked : ndarray of int64
        The working cells with a chain whose centre lies in no passable
        cell's square (:func:`point_clearances` below 0), in order.
    """
    n = steps.shape[0]
    half = (factor - 1) / 2.0
    rows = np.empty(n)
    cols = np.empty(n)
    blocked = np.empty(n, dtype=np.int64)
    count = 0
    # Row by row: a division per cell took half the time.
    for r in range(n // working_width):
        centre_r = r * factor + half
        for w in range(r * working_width, (r + 1) * working_width):
            rows[w] = centre_r
            cols[w] = (w - r * working_width) * factor + half
            if steps[w] >= 0 and _point_clearance(passable, distance, centre_r, cols[w]) < 0.0:
                blocked[count] = w
                count += 1
    return rows, cols, blocked[:count]


@njit(cache=True, nogil=True)
def string_pull(passable, distance, rows, cols):
    """Indices of the points kept when a free polyline is pulled taut.

    From each kept point the polyline is followed as long as the straight
    segment back to the kept point stays free, so the result is free where
    the input was, never longer, and keeps the first and last points.
    """
    return _pull(passable, distance, rows, cols, False)


@njit(cache=True, nogil=True)
def pull_keeping_clearance(passable, distance, rows, cols):
    """Like :func:`string_pull`, but a shortcut is taken only where its least
    clearance is at least that of the part of the polyline it replaces.

    So the pulled polyline is never closer to an obstacle than the original
    one was over the same stretch: it cuts corners in open space and keeps
    to the middle of narrow passages.
    """
    return _pull(passable, distance, rows, cols, True)


@njit(cache=True, nogil=True)
def _pull(passable, distance, rows, cols, keep_clearance):
    n = rows.shape[0]
    keep = np.empty(n, dtype=np.int64)
    if n == 0:
        return keep[:0]
    m = 0
    keep[m] = 0
    m += 1
    anchor = 0
    k = 1
    # Least clearance of the original polyline from the anchor to point k.
    replaced = segment_clearance(passable, distance, rows[0], cols[0], rows[1], cols[1]) \
        if n > 1 else 0.0
    while k < n:
        if k + 1 < n:
            step = segment_clearance(passable, distance, rows[k], cols[k], rows[k + 1], cols[k + 1])
            need = min(replaced, step) if keep_clearance else 0.0
            shortcut = segment_clearance(passable, distance, rows[anchor], cols[anchor],
                                         rows[k + 1], cols[k + 1])
            if shortcut >= 0.0 and shortcut >= need - 1e-12:
                replaced = min(replaced, step)
                k += 1
                continue
        keep[m] = k
        m += 1
        anchor = k
        if k + 1 < n:
            replaced = segment_clearance(passable, distance, rows[k], cols[k],
                                         rows[k + 1], cols[k + 1])
        k += 1
    return keep[:m]


@njit(cache=True, nogil=True)
def drop_collinear(rows, cols):
    """Indices of the points kept once repeated points and points on a straight run are dropped.

    A point is dropped when it lies on the segment between its neighbours
    (same direction on both sides); a point where the polyline turns back is
    kept, since dropping it would change the path.
    """
    n = rows.shape[0]
    keep = np.empty(n, dtype=np.int64)
    m = 0
    for k in range(n):
        if m > 0 and rows[k] == rows[keep[m - 1]] and cols[k] == cols[keep[m - 1]]:
            continue
        if m >= 2:
            a = keep[m - 2]
            b = keep[m - 1]
            ur = rows[b] - rows[a]
            uc = cols[b] - cols[a]
            vr = rows[k] - rows[b]
            vc = cols[k] - cols[b]
            cross = ur * vc - uc * vr
            scale = max(abs(ur) + abs(uc), 1.0) * max(abs(vr) + abs(vc), 1.0)
            if abs(cross) <= 1e-9 * scale and ur * vr + uc * vc > 0.0:
                keep[m - 1] = k
                continue
        keep[m] = k
        m += 1
    return keep[:m]


@njit(cache=True, nogil=True)
def checked_polyline(component, wanted, passable, distance, rows, cols, grazing_ratio):
    """A polyline's points in one component, without repeated or collinear points,
    and the segments of it that need a repair.

    One call for what every path does before its repairs (on a map with a
    few dozen region edges, the many small steps cost more than the work):
    the points whose :func:`point_components` is not ``wanted`` are dropped
    (none when ``wanted`` < 0), then :func:`drop_collinear`; each segment's
    :func:`segment_clearance` is measured, and a segment needs a repair when
    it is not free or its clearance is below ``grazing_ratio`` times the
    lower of its ends' (:func:`point_clearances`).

    Returns
    -------
    rows, cols : ndarray of float64
    clearance : ndarray of float64
        Of each segment (n - 1 values; none for fewer than two points).
    to_fix : ndarray of int64
        The segments to repair, in order.
    """
    n = rows.shape[0]
    inside = np.empty(n, dtype=np.int64)
    m = 0
    if wanted < 0:
        for k in range(n):
            inside[k] = k
        m = n
    else:
        found = point_components(component, rows, cols)
        for k in range(n):
            if found[k] == wanted:
                inside[m] = k
                m += 1
    keep = drop_collinear(rows[inside[:m]], cols[inside[:m]])
    picked = inside[:m][keep]
    out_r = rows[picked]
    out_c = cols[picked]
    count = out_r.shape[0]
    if count < 2:
        return out_r, out_c, np.empty(0), np.empty(0, dtype=np.int64)
    clearance = polyline_clearances(passable, distance, out_r, out_c)
    to_fix = np.empty(count - 1, dtype=np.int64)
    fixes = 0
    before = _point_clearance(passable, distance, out_r[0], out_c[0])
    for k in range(count - 1):
        after = _point_clearance(passable, distance, out_r[k + 1], out_c[k + 1])
        if clearance[k] < 0.0 or clearance[k] < grazing_ratio * min(before, after) - 1e-12:
            to_fix[fixes] = k
            fixes += 1
        before = after
    return out_r, out_c, clearance, to_fix[:fixes]


# -- convergence chains -------------------------------------------------------
@njit(cache=True, nogil=True)
def chain_of(next_cell, steps, start):
    """Working cells from ``start`` to its mode, following the successors."""
    count = steps[start] + 1 if steps[start] >= 0 else 1
    out = np.empty(count, dtype=np.int64)
    cell = start
    for k in range(count):
        out[k] = cell
        cell = next_cell[cell]
    return out


@njit(cache=True, nogil=True)
def chain_measures(next_cell, steps, pose_rows, pose_cols, passable, distance, safe_width, factor,
                   cells):
    """Length (map cells) and least clearance of the convergence paths of ``cells``.

    Each path is followed up to its mode, or to a cell already measured, and
    measured back down from there, so every working cell on the paths of
    ``cells`` is measured once: the work is that of the cells the paths pass,
    not of the whole working grid. Lengths run between working cell centres
    (``safe_width`` working cells a row, ``factor`` map cells each);
    clearances between poses, NaN poses skipped.

    Returns
    -------
    length, lowest : ndarray of float64, shape next_cell.shape
        Measured on the paths of ``cells``; elsewhere, and for cells without
        a basin, length ``inf`` and clearance -1.
    """
    n = next_cell.shape[0]
    length = np.full(n, np.inf)
    lowest = np.full(n, -1.0)
    done = np.zeros(n, dtype=np.bool_)
    top = 0
    for i in range(n):
        if steps[i] > top:
            top = steps[i]
    stack = np.empty(top + 2, dtype=np.int64)
    farthest = distance.max() if distance.size else 0.0
    for start in cells:
        if start < 0 or steps[start] < 0 or done[start]:
            continue
        m = 0
        cell = start
        while True:
            stack[m] = cell
            m += 1
            nxt = next_cell[cell]
            if steps[cell] == 0 or nxt < 0 or steps[nxt] != steps[cell] - 1 or done[nxt] \
                    or m == stack.shape[0]:
                break
            cell = nxt
        for k in range(m - 1, -1, -1):
            cell = stack[k]
            nxt = next_cell[cell]
            done[cell] = True
            # A cell without a pose (NaN: inside clutter) adds no clearance.
            posed = not np.isnan(pose_rows[cell])
            here = _point_clearance(passable, distance, pose_rows[cell], pose_cols[cell]) \
                if posed else np.inf
            if steps[cell] == 0 or nxt < 0 or steps[nxt] != steps[cell] - 1 or not done[nxt]:
                # A mode, or a chain the successors do not carry on (then it ends here).
                length[cell] = 0.0
                lowest[cell] = here if posed else farthest
                continue
            dr = float(nxt // safe_width - cell // safe_width)
            dc = float(nxt % safe_width - cell % safe_width)
            step = here
            if posed and not np.isnan(pose_rows[nxt]):
                step = segment_clearance(passable, distance, pose_rows[cell], pose_cols[cell],
                                         pose_rows[nxt], pose_cols[nxt])
                if step < 0.0:
                    step = here
            length[cell] = factor * np.sqrt(dr * dr + dc * dc) + length[nxt]
            lowest[cell] = min(lowest[nxt], step)
    return length, lowest


@njit(cache=True, nogil=True)
def point_components(component, rows, cols):
    """The free-space component of each point: that of the passable cells whose
    closed squares hold it, 0 for a point inside an obstacle or a NaN point.

    The cells holding one point share a corner, so they are 8-neighbours and
    all in one component.

    Parameters
    ----------
    component : ndarray of int32, shape (H, W)
        8-connected component of each passable cell (1, 2, ...), 0 elsewhere.
    rows, cols : ndarray of float64
        Fractional map cells.

    Returns
    -------
    ndarray of int32
    """
    height, width = component.shape
    out = np.zeros(rows.shape[0], dtype=np.int32)
    for k in range(rows.shape[0]):
        if np.isnan(rows[k]) or np.isnan(cols[k]):
            continue
        ra, rb = _axis_cells(rows[k])
        ca, cb = _axis_cells(cols[k])
        for rr in range(ra, rb + 1):
            for cc in range(ca, cb + 1):
                if 0 <= rr < height and 0 <= cc < width and component[rr, cc] > out[k]:
                    out[k] = component[rr, cc]
    return out


@njit(cache=True, nogil=True)
def shared_tail(a, b):
    """How many cells two convergence chains share at their ends.

    Chains of successors form trees rooted at the modes, so two chains of one
    basin share a tail from where they meet; the cells before it are apart.
    """
    n = min(a.shape[0], b.shape[0])
    k = 0
    while k < n and a[a.shape[0] - 1 - k] == b[b.shape[0] - 1 - k]:
        k += 1
    return k


# -- searches over map cells --------------------------------------------------
@njit(cache=True, nogil=True)
def _seed_row(basin_labels, passable, seed_basin, working_col, base, r, basin, slot, at, alive,
              cells, labels, write):
    # Row r of descent_field's first pass: without ``write``, each cell's
    # seed basin (-1 off the seeds) and no slot, and the row's count of open
    # cells; with it, the open cells' slots from ``at``, their cells and labels.
    width = passable.shape[1]
    n = 0
    for c in range(width):
        i = r * width + c
        b = basin_labels[r, c]
        free = passable[r, c]
        is_seed = free and b >= 0 and seed_basin[base + working_col[c]] == b
        if not write:
            basin[i] = b if is_seed else -1
            slot[i] = -1
        if free and not is_seed:
            if write:
                slot[i] = at + n
                cells[at + n] = i
                labels[at + n] = b if b >= 0 and alive[b] else -1
            n += 1
    return n


@njit(cache=True, nogil=True, parallel=True)
def descent_field(basin_labels, alive, basin_of_cell, steps, passable, distance, factor,
                  working_width):
    """Widest, then shortest, free paths from every labelled free cell to its basin's safe cells.

    A multi-source search from the seed cells that settles cells by
    decreasing bottleneck clearance (the least ``distance`` on the way), and by length among equal bottlenecks, so a
    path through a doorway keeps to its middle instead of grazing a jamb as
    the plain shortest path would. A labelled cell is entered only from a
    cell of its own label, so the path of a cell the fill labelled stays in
    its basin; an unlabelled passable cell is entered from anywhere and takes
    the basin that reaches it first.

    A basin's free cells can lie in pieces that only its clutter joins (the
    mean-shift and the fill look through clutter): a second search then
    reaches the pieces no seed of their basin reaches, from any reached
    cell, as it reaches unlabelled cells, so every labelled free cell
    connected to a seed gets a path, into the basin that reaches it.

    The seeds are the passable cells of a live basin whose working cell has a
    convergence chain (steps >= 0) in that same basin: a working cell can
    carry a basin without a chain (cells the segmentation gave a basin
    afterwards), and a cell that a region kept whole gave to another basin is
    reached by that basin's descent. Nearly every free cell is a seed (only
    a band along the walls is not) and a seed's path is itself, so paths are
    kept for the other free cells ("open" cells) alone: two arrays over the
    map, not five.

    Parameters
    ----------
    basin_labels : ndarray of int32, shape (H, W)
        Basin of each map cell, -1 for none.
    alive : ndarray of bool, shape (n_basins,)
        Basins that belong to a region.
    basin_of_cell, steps : ndarray, shape (n_working,)
        The mean-shift's basin and steps to the mode of each working cell.
    passable : ndarray of bool, shape (H, W)
    distance : ndarray of float64, shape (H, W)
        Clearance of each cell.
    factor, working_width : int
        Map cells per working cell, working cells per row.

    Returns
    -------
    basin : ndarray of int32, shape (H * W,)
        The basin each free cell's path reaches: its own on seeds, and on the
        other free cells ("open" cells) their live basin but in pieces of the
        second search; -1 where unreached and on cells that are not free.
    slot : ndarray of int32, shape (H * W,)
        Index of each open cell in the arrays below, -1 on every other cell
        (so the seeds are the cells with ``basin >= 0`` and ``slot < 0``).
    cells : ndarray of int64, shape (n_open,)
        The open cells (flat index), in raster order.
    parent : ndarray of int64, shape (n_open,)
        Next cell towards the seeds (flat index), -1 where unreached.
    root : ndarray of int64, shape (n_open,)
        The seed the path ends at, -1 where unreached.
    length : ndarray of float64, shape (n_open,)
        Path length in cells (``inf`` where unreached).
    lowest : ndarray of float64, shape (n_open,)
        Least clearance along the path (-1 where unreached).
    """
    height, width = passable.shape
    n = height * width
    flat_distance = distance.ravel()
    # A working cell's seed basin: its own where it has a chain and the basin is live.
    seed_basin = np.full(basin_of_cell.shape[0], -1, dtype=np.int64)
    for w in range(basin_of_cell.shape[0]):
        b = basin_of_cell[w]
        if b >= 0 and steps[w] >= 0 and alive[b]:
            seed_basin[w] = b
    # Rows in parallel, twice: each row's open cells counted, then numbered
    # from where the row's stretch starts, so the open cells come in raster
    # order on any number of threads.
    basin = np.empty(n, dtype=np.int32)
    slot = np.empty(n, dtype=np.int32)
    working_col = np.empty(width, dtype=np.int64)
    for c in range(width):
        working_col[c] = c // factor
    starts = np.zeros(height + 1, dtype=np.int64)
    for r in prange(height):
        starts[r + 1] = _seed_row(basin_labels, passable, seed_basin, working_col,
                                  (r // factor) * working_width, r, basin, slot, 0, alive,
                                  basin, basin, False)
    _row_starts(starts)
    n_open = starts[height]
    cells = np.empty(n_open, dtype=np.int64)
    labels = np.empty(n_open, dtype=np.int32)
    for r in prange(height):
        if starts[r + 1] > starts[r]:
            _seed_row(basin_labels, passable, seed_basin, working_col,
                      (r // factor) * working_width, r, basin, slot, starts[r], alive, cells,
                      labels, True)
    parent = np.full(n_open, -1, dtype=np.int64)
    root = np.full(n_open, -1, dtype=np.int64)
    length = np.full(n_open, np.inf)
    lowest = np.full(n_open, -1.0)
    heap = [(0.0, 0.0, np.int64(0))]
    heap.pop()
    # A seed's only step is into an open cell beside it, so the search starts
    # from the open cells beside seeds, each entered from the seed the queue
    # of seeds would have settled it from: the widest, then shortest step, and
    # among equal ones the seed that queue takes first (the clearest, then the
    # first in raster order). Any path through other open cells is at least
    # two cells long, so it never ties with such a step.
    for k in range(n_open):
        i = cells[k]
        r = i // width
        c = i - r * width
        best = -1
        for d in range(8):
            rr = r + _NEIGHBOUR_ROWS[d]
            cc = c + _NEIGHBOUR_COLS[d]
            if rr < 0 or rr >= height or cc < 0 or cc >= width:
                continue
            j = rr * width + cc
            if basin[j] < 0 or slot[j] >= 0:
                continue
            if labels[k] >= 0 and labels[k] != basin[j]:
                continue
            nb = min(flat_distance[j], flat_distance[i])
            nd = _NEIGHBOUR_COSTS[d]
            if best < 0 or nb > lowest[k] or (nb == lowest[k] and (
                    nd < length[k] or (nd == length[k] and (
                        flat_distance[j] > flat_distance[best] or (
                            flat_distance[j] == flat_distance[best] and j < best))))):
                best = j
                lowest[k] = nb
                length[k] = nd
        if best >= 0:
            parent[k] = best
            root[k] = best
            basin[i] = basin[best]
            heapq.heappush(heap, (-lowest[k], length[k], i))
    fixed = np.zeros(n_open, dtype=np.bool_)
    _descend(heap, labels, flat_distance, width, height, slot, basin, parent, root, length,
             lowest, fixed, False)
    # The second search, from the reached cells next to labelled open cells
    # still unreached; cells reached by the first keep their paths. Most maps
    # have no such cell, and then no second search.
    for k in range(n_open):
        fixed[k] = root[k] >= 0
    for k in range(n_open):
        i = cells[k]
        if fixed[k] or labels[k] < 0:
            continue
        r = i // width
        c = i - r * width
        for d in range(8):
            rr = r + _NEIGHBOUR_ROWS[d]
            cc = c + _NEIGHBOUR_COLS[d]
            if 0 <= rr < height and 0 <= cc < width:
                j = rr * width + cc
                if basin[j] >= 0 and slot[j] < 0:
                    heapq.heappush(heap, (-flat_distance[j], 0.0, j))
                elif slot[j] >= 0 and fixed[slot[j]]:
                    heapq.heappush(heap, (-lowest[slot[j]], length[slot[j]], j))
    if len(heap) > 0:
        _descend(heap, labels, flat_distance, width, height, slot, basin, parent, root,
                 length, lowest, fixed, True)
    return basin, slot, cells, parent, root, length, lowest


@njit(cache=True, nogil=True)
def _descend(heap, labels, distance, width, height, slot, basin, parent, root, length, lowest,
             fixed, any_label):
    # The search of descent_field from the cells on the heap (flat arrays;
    # ``labels`` of the open cells); ``fixed`` open cells are not entered, and
    # ``any_label`` enters labelled cells from any basin. A seed's path is
    # itself: length 0, its own clearance.
    while len(heap) > 0:
        key, d, i = heapq.heappop(heap)
        s = slot[i]
        if s >= 0:
            here_lowest, here_root = lowest[s], root[s]
            if -key < here_lowest or (-key == here_lowest and d > length[s]):
                continue
        else:
            here_lowest, here_root = distance[i], i
        here_basin = basin[i]
        r = i // width
        c = i - r * width
        for k in range(8):
            rr = r + _NEIGHBOUR_ROWS[k]
            cc = c + _NEIGHBOUR_COLS[k]
            if rr < 0 or rr >= height or cc < 0 or cc >= width:
                continue
            j = rr * width + cc
            t = slot[j]
            if t < 0 or fixed[t]:
                continue
            if not any_label and labels[t] >= 0 and labels[t] != here_basin:
                continue
            nd = d + _NEIGHBOUR_COSTS[k]
            nb = min(here_lowest, distance[j])
            if nb > lowest[t] or (nb == lowest[t] and nd < length[t]):
                length[t] = nd
                lowest[t] = nb
                parent[t] = i
                root[t] = here_root
                basin[j] = here_basin
                heapq.heappush(heap, (-nb, nd, j))


@njit(cache=True, nogil=True)
def follow_descent(slot, parent, start):
    """Flat cells from ``start`` along the descent's parents until a cell without one."""
    count = 1
    cell = start
    while slot[cell] >= 0 and parent[slot[cell]] >= 0:
        cell = parent[slot[cell]]
        count += 1
    out = np.empty(count, dtype=np.int64)
    cell = start
    for k in range(count):
        out[k] = cell
        if k + 1 < count:
            cell = parent[slot[cell]]
    return out


@njit(cache=True, nogil=True)
def ascent_of(slot, parent, next_cell, steps, pose_rows, pose_cols, passable, distance, factor,
              working_width, cell):
    """A labelled map cell's ascent: its descent to the seeds, then its convergence chain.

    Returns
    -------
    head_rows, head_cols : ndarray of float64
        The descent's cells (``cell`` first) pulled taut, without lowering
        their clearance, up to the chain's first pose (or, when that working
        cell has no pose, up to the descent's last cell); the pose itself is
        not included.
    chain : ndarray of int64
        Working cells from the descent's last cell's working cell to its mode.
    """
    width = passable.shape[1]
    cells = follow_descent(slot, parent, cell)
    last = cells[cells.shape[0] - 1]
    last_r = last // width
    chain = chain_of(next_cell, steps, (last_r // factor) * working_width
                     + (last - last_r * width) // factor)
    n = cells.shape[0]
    rows = np.empty(n + 1)
    cols = np.empty(n + 1)
    for k in range(n):
        r = cells[k] // width
        rows[k] = r
        cols[k] = cells[k] - r * width
    rows[n] = pose_rows[chain[0]]
    cols[n] = pose_cols[chain[0]]
    posed = n + 1 if not np.isnan(rows[n]) else n
    if posed <= 2:
        return rows[:n].copy(), cols[:n].copy(), chain
    keep = _pull(passable, distance, rows[:posed], cols[:posed], True)
    count = keep.shape[0] - 1 if posed == n + 1 else keep.shape[0]
    head_rows = np.empty(count)
    head_cols = np.empty(count)
    for k in range(count):
        head_rows[k] = rows[keep[k]]
        head_cols[k] = cols[keep[k]]
    return head_rows, head_cols, chain


@njit(cache=True, nogil=True)
def shortest_cell_path(passable, sources, targets, window):
    """A* over 8-neighbour passable cells from any source cell to any target cell.

    Parameters
    ----------
    passable : ndarray of bool, shape (H, W)
    sources, targets : ndarray of int64
        Flat cell indices (all passable).
    window : ndarray of int64, shape (4,)
        ``(row0, col0, row1, col1)``, end-exclusive: the search stays inside.

    Returns
    -------
    ndarray of int64
        Flat cells of a shortest path from a source to a target; empty if
        there is none inside the window.
    """
    # No clearance floor: the passable mask stands in for the distances (every
    # passable cell is >= 0), so no full-size array is made for them.
    return _cell_search(passable, passable, 0.0, sources, targets, window, -1)


@njit(cache=True, nogil=True)
def widest_cell_path(passable, distance, resolution, sources, targets, window):
    """Like :func:`shortest_cell_path`, but the path of highest bottleneck clearance
    (its least ``distance``), and the shortest of those.

    Two searches: a flood from the sources by decreasing clearance finds the
    best bottleneck, then A* finds the shortest path over the cells at least
    that clear. Only the flood visits the cells clearer than the bottleneck:
    level by level, clearest first, each level a plain fill of what it
    reaches, so each cell is settled once and waits in a bucket queue at most
    once (a heap where the buckets would outnumber the window's cells).

    ``distance`` must be a distance transform in metres (each value the
    square root of a whole number of squared cells, times ``resolution``):
    its squared cells index the buckets.
    """
    cap = _end_clearance(passable, distance, sources, targets, window)
    if cap < 0.0:
        return np.empty(0, dtype=np.int64)
    # No path is clearer than its two ends. Where one as clear as the lower
    # end runs nearly straight, A* over the cells that clear finds it in a
    # few steps, while the flood would cover every cell that clear first.
    quick = _cell_search(passable, distance, cap, sources, targets,
                         _quick_window(passable.shape[1], sources, targets, window), _QUICK_STEPS)
    if quick.shape[0] > 0:
        return quick
    floor = _best_bottleneck(passable, distance, resolution, sources, targets, window, cap)
    if floor < 0.0:
        return np.empty(0, dtype=np.int64)
    return _cell_search(passable, distance, floor, sources, targets, window, -1)


#: What :func:`detour_cells` found: a path, or why there is none.
DETOUR_FOUND, DETOUR_NOT_FREE, DETOUR_APART, DETOUR_NONE = 0, 1, 2, 3


@njit(cache=True, nogil=True)
def _cells_holding(passable, r, c):
    # The passable cells whose closed squares hold the point (one to four), row by row.
    height, width = passable.shape
    ra, rb = _axis_cells(r)
    ca, cb = _axis_cells(c)
    out = np.empty(4, dtype=np.int64)
    count = 0
    for rr in range(ra, rb + 1):
        for cc in range(ca, cb + 1):
            if 0 <= rr < height and 0 <= cc < width and passable[rr, cc]:
                out[count] = rr * width + cc
                count += 1
    return out[:count]


@njit(cache=True, nogil=True)
def detour_cells(passable, distance, component, resolution, r0, c0, r1, c1, least_margin):
    """The cells of the widest free path between two free points of one component.

    The search starts in a window around the two points (a margin of the
    larger of ``least_margin`` and the points' distance along an axis) and
    doubles its margin until it finds one, so a repair costs what its detour
    needs rather than the whole map.

    Returns
    -------
    cells : ndarray of int64
        Flat cells of the path (:func:`widest_cell_path`), empty without one.
    status : int
        DETOUR_FOUND, or why there is no path: a point is in no passable
        cell (DETOUR_NOT_FREE), the points lie in different components
        (DETOUR_APART), or no path joins them (DETOUR_NONE).
    """
    height, width = passable.shape
    sources = _cells_holding(passable, r0, c0)
    targets = _cells_holding(passable, r1, c1)
    if sources.shape[0] == 0 or targets.shape[0] == 0:
        return sources[:0], DETOUR_NOT_FREE
    flat_component = component.ravel()
    if flat_component[sources[0]] != flat_component[targets[0]]:
        return sources[:0], DETOUR_APART
    margin = max(least_margin, int(max(abs(r1 - r0), abs(c1 - c0))))
    window = np.empty(4, dtype=np.int64)
    while True:
        window[0] = int(min(r0, r1) - margin)
        window[1] = int(min(c0, c1) - margin)
        window[2] = int(max(r0, r1) + margin + 2)
        window[3] = int(max(c0, c1) + margin + 2)
        cells = widest_cell_path(passable, distance, resolution, sources, targets, window)
        if cells.shape[0] > 0:
            return cells, DETOUR_FOUND
        if window[0] <= 0 and window[1] <= 0 and window[2] >= height and window[3] >= width:
            return cells, DETOUR_NONE
        margin *= 2


@njit(cache=True, nogil=True)
def pulled_detour(passable, distance, r0, c0, r1, c1, cells):
    """The polyline from one point through the centres of ``cells`` to the other, pulled taut
    without lowering its clearance (:func:`pull_keeping_clearance`)."""
    width = passable.shape[1]
    n = cells.shape[0]
    rows = np.empty(n + 2)
    cols = np.empty(n + 2)
    rows[0], cols[0] = r0, c0
    for k in range(n):
        rows[k + 1] = cells[k] // width
        cols[k + 1] = cells[k] - (cells[k] // width) * width
    rows[n + 1], cols[n + 1] = r1, c1
    keep = _pull(passable, distance, rows, cols, True)
    return rows[keep], cols[keep]


@njit(cache=True, nogil=True)
def repaired_polyline(passable, distance, component, resolution, rows, cols, clearance, to_fix,
                      least_margin):
    """A polyline with its segments ``to_fix`` (:func:`checked_polyline`) replaced by detours.

    Each is replaced by the widest free path between its ends
    (:func:`detour_cells`, :func:`pulled_detour`); a grazing segment
    (``clearance`` >= 0, so free) is kept where its detour is no clearer.
    Repeated and collinear points are dropped from the result.

    Returns
    -------
    rows, cols : ndarray of float64
    status : int
        DETOUR_FOUND, or :func:`detour_cells`' reason for the segment ``at``
        (then ``rows`` and ``cols`` are empty).
    at : int
    """
    n = rows.shape[0]
    out_r = np.empty(n)
    out_c = np.empty(n)
    m = 0
    previous = 0  # the points before this one are copied
    for f in range(to_fix.shape[0]):
        k = to_fix[f]
        for q in range(previous, k + 1):
            out_r, out_c = _appended(out_r, out_c, m, rows[q], cols[q])
            m += 1
        previous = k + 2
        r0, c0, r1, c1 = rows[k], cols[k], rows[k + 1], cols[k + 1]
        cells, status = detour_cells(passable, distance, component, resolution, r0, c0, r1, c1,
                                     least_margin)
        if status != DETOUR_FOUND:
            return rows[:0], cols[:0], status, k
        detour_r, detour_c = pulled_detour(passable, distance, r0, c0, r1, c1, cells)
        if clearance[k] >= 0.0 and \
                polyline_clearances(passable, distance, detour_r, detour_c).min() <= clearance[k]:
            detour_r, detour_c = rows[k:k + 2], cols[k:k + 2]
        for q in range(1, detour_r.shape[0]):
            out_r, out_c = _appended(out_r, out_c, m, detour_r[q], detour_c[q])
            m += 1
    for q in range(previous, n):
        out_r, out_c = _appended(out_r, out_c, m, rows[q], cols[q])
        m += 1
    keep = drop_collinear(out_r[:m], out_c[:m])
    return out_r[:m][keep], out_c[:m][keep], DETOUR_FOUND, -1


@njit(cache=True, nogil=True)
def _appended(rows, cols, m, r, c):
    # rows[m], cols[m] = r, c, the arrays grown first when full.
    if m == rows.shape[0]:
        rows = _grown(rows)
        cols = _grown(cols)
    rows[m] = r
    cols[m] = c
    return rows, cols


#: Cells the first, quick search of :func:`widest_cell_path` may settle before the flood.
_QUICK_STEPS = 256


@njit(cache=True, nogil=True)
def _quick_window(width, sources, targets, window):
    # The part of ``window`` that the quick search can reach: a cell it settles
    # is at most _QUICK_STEPS steps from a source, so its neighbours lie within
    # one more, and a search in this window settles the same cells in the same
    # order (cells are ordered by row, then column, in any window) while it
    # sets up arrays for these cells only, not for a window the size of a
    # race track. When it splits the targets (A* aims at the nearest one) the
    # whole window is kept; when it holds none, no target is within reach.
    reach = _QUICK_STEPS + 1
    top, left = window[0], window[1]
    bottom, right = window[2], window[3]
    lo_r, hi_r, lo_c, hi_c = np.inf, -np.inf, np.inf, -np.inf
    for k in range(sources.shape[0]):
        r = sources[k] // width
        c = sources[k] - r * width
        lo_r, hi_r = min(lo_r, r), max(hi_r, r)
        lo_c, hi_c = min(lo_c, c), max(hi_c, c)
    out = np.array([max(top, int(lo_r) - reach), max(left, int(lo_c) - reach),
                    min(bottom, int(hi_r) + reach + 1), min(right, int(hi_c) + reach + 1)],
                   dtype=np.int64)
    inside = 0
    for k in range(targets.shape[0]):
        r = targets[k] // width
        c = targets[k] - r * width
        if out[0] <= r < out[2] and out[1] <= c < out[3]:
            inside += 1
    if inside == 0:
        out[2] = out[0]  # empty: no target within reach
    elif inside < targets.shape[0]:
        return window.copy()
    return out


@njit(cache=True, nogil=True)
def _end_clearance(passable, distance, sources, targets, window):
    # The lower of the clearest source and the clearest target inside the
    # window (-1 if either has none): the bound on any path's bottleneck.
    width = passable.shape[1]
    r0, c0, r1, c1 = _window_of(passable.shape, window)
    tops = np.full(2, -1.0)
    for side in range(2):
        cells = sources if side == 0 else targets
        for k in range(cells.shape[0]):
            r = cells[k] // width
            c = cells[k] - r * width
            if r0 <= r < r1 and c0 <= c < c1:
                tops[side] = max(tops[side], distance[r, c])
    return min(tops[0], tops[1])


@njit(cache=True, nogil=True)
def _window_of(shape, window):
    height, width = shape
    return max(window[0], 0), max(window[1], 0), min(window[2], height), min(window[3], width)


@njit(cache=True, nogil=True)
def _best_bottleneck(passable, distance, resolution, sources, targets, window, cap):
    # The highest least clearance of a path from a source to a target inside
    # the window, -1 if none: a flood from the sources by decreasing clearance,
    # capped at ``cap`` (no path is clearer than its ends). It goes by levels
    # (:func:`_fill_level`): the cells the sources reach through cells at least
    # ``cap`` clear, then, clearest first, each cell beside a filled one and
    # what it reaches through cells at least as clear as itself.
    width = passable.shape[1]
    r0, c0, r1, c1 = _window_of(passable.shape, window)
    n = (r1 - r0) * (c1 - c0)
    is_target = np.zeros(n, dtype=np.bool_)
    for t in range(targets.shape[0]):
        tr = targets[t] // width
        tc = targets[t] - tr * width
        if r0 <= tr < r1 and c0 <= tc < c1:
            is_target[(tr - r0) * (c1 - c0) + (tc - c0)] = True
    best = np.full(n, -1.0)
    done = np.zeros(n, dtype=np.bool_)
    seeds = np.empty(max(sources.shape[0], 1), dtype=np.int64)
    count = _seed_flood(passable, distance, sources, window, cap, best, seeds)
    # Each cell is filled once and waits in the queue at most once (at its own
    # clearance, the most it can have below the level that touched it).
    stack = np.empty(n, dtype=np.int64)
    lower = np.empty(n + count, dtype=np.int64)
    reached, count = _fill_level(passable, distance, window, cap, best, done, is_target,
                                 seeds, count, stack, lower)
    if reached:
        return cap
    scale = 1.0 / (resolution * resolution)
    top_level = int(cap * cap * scale + 0.5)
    start = np.empty(1, dtype=np.int64)
    if top_level > 4 * n + 64:
        # Ends far clearer than the window is wide (open space at a fine
        # resolution): more buckets than cells, so a heap instead.
        heap = [(-best[lower[k]], lower[k]) for k in range(count)]
        heapq.heapify(heap)
        while len(heap) > 0:
            _, i = heapq.heappop(heap)
            if done[i]:
                continue
            start[0] = i
            reached, count = _fill_level(passable, distance, window, best[i], best, done,
                                         is_target, start, 1, stack, lower)
            if reached:
                return best[i]
            for k in range(count):
                heapq.heappush(heap, (-best[lower[k]], lower[k]))
        return -1.0
    # Buckets by squared clearance in cells, as linked lists of entries.
    head = np.full(top_level + 1, -1, dtype=np.int64)
    entry_cell = np.empty(n + 1, dtype=np.int64)
    entry_next = np.empty(n + 1, dtype=np.int64)
    n_entries = 0
    level = top_level
    while True:
        for k in range(count):
            if n_entries == entry_cell.shape[0]:
                entry_cell = _grown(entry_cell)
                entry_next = _grown(entry_next)
            value = best[lower[k]]
            bucket = int(value * value * scale + 0.5)
            entry_cell[n_entries] = lower[k]
            entry_next[n_entries] = head[bucket]
            head[bucket] = n_entries
            n_entries += 1
        count = 0
        while level >= 0 and head[level] < 0:
            level -= 1
        if level < 0:
            return -1.0
        e = head[level]
        head[level] = entry_next[e]
        i = entry_cell[e]
        if done[i]:
            continue
        start[0] = i
        reached, count = _fill_level(passable, distance, window, best[i], best, done, is_target,
                                     start, 1, stack, lower)
        if reached:
            return best[i]


@njit(cache=True, nogil=True)
def _fill_level(passable, distance, window, value, best, done, is_target, starts, count, stack,
                lower):
    # One level of the flood. The cells the starts at ``value`` reach through
    # cells at least ``value`` clear all end at ``value``: the cells clearer
    # than that were filled before, so none reaches them at more, and the
    # order of settling them does not matter. A plain fill settles them (on an
    # open map nearly every cell of the window is one of them). Their other
    # neighbours go into ``lower`` at their own clearance, the most they can
    # have; so do the starts below ``value`` (the seeds below ``cap``).
    # Returns whether it reached a target, and how many cells ``lower`` holds.
    r0, c0, r1, c1 = _window_of(passable.shape, window)
    wh = r1 - r0
    ww = c1 - c0
    depth = 0
    n_lower = 0
    for k in range(count):
        i = starts[k]
        if best[i] >= value:
            if not done[i]:
                done[i] = True
                if is_target[i]:
                    return True, 0
                stack[depth] = i
                depth += 1
        else:
            lower[n_lower] = i
            n_lower += 1
    while depth > 0:
        depth -= 1
        i = stack[depth]
        lr = i // ww
        lc = i - lr * ww
        for k in range(8):
            rr = lr + _NEIGHBOUR_ROWS[k]
            cc = lc + _NEIGHBOUR_COLS[k]
            if rr < 0 or rr >= wh or cc < 0 or cc >= ww or not passable[rr + r0, cc + c0]:
                continue
            j = rr * ww + cc
            if done[j]:
                continue
            clearance = distance[rr + r0, cc + c0]
            if clearance >= value:
                best[j] = value
                done[j] = True
                if is_target[j]:
                    return True, 0
                stack[depth] = j
                depth += 1
            elif clearance > best[j]:
                best[j] = clearance
                lower[n_lower] = j
                n_lower += 1
    return False, n_lower


@njit(cache=True, nogil=True)
def _seed_flood(passable, distance, sources, window, cap, best, seeded):
    # The sources inside the window, their values (clearance up to ``cap``)
    # in ``best``; their local indices go into ``seeded``, and their count out.
    width = passable.shape[1]
    r0, c0, r1, c1 = _window_of(passable.shape, window)
    count = 0
    for k in range(sources.shape[0]):
        sr = sources[k] // width
        sc = sources[k] - sr * width
        if r0 <= sr < r1 and c0 <= sc < c1:
            local = (sr - r0) * (c1 - c0) + (sc - c0)
            value = min(distance[sr, sc], cap)
            if value > best[local]:
                best[local] = value
                seeded[count] = local
                count += 1
    return count


@njit(cache=True, nogil=True)
def _grown(values):
    out = np.empty(2 * values.shape[0], dtype=values.dtype)
    out[:values.shape[0]] = values
    return out


@njit(cache=True, nogil=True)
def _cell_search(passable, distance, floor, sources, targets, window, max_steps):
    # A* over the passable cells of the window whose ``distance`` is at least
    # ``floor``; ties by length, then by cell. Empty where none is found in
    # ``max_steps`` settled cells (unbounded below 0).
    height, width = passable.shape
    r0, c0, r1, c1 = _window_of(passable.shape, window)
    wh = r1 - r0
    ww = c1 - c0
    empty = np.empty(0, dtype=np.int64)
    if wh <= 0 or ww <= 0:
        return empty
    n = wh * ww
    cost = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    is_target = np.zeros(n, dtype=np.bool_)
    target_rows = np.empty(targets.shape[0], dtype=np.int64)
    target_cols = np.empty(targets.shape[0], dtype=np.int64)
    n_targets = 0
    for t in range(targets.shape[0]):
        tr = targets[t] // width
        tc = targets[t] - tr * width
        if r0 <= tr < r1 and c0 <= tc < c1:
            is_target[(tr - r0) * ww + (tc - c0)] = True
            target_rows[n_targets] = tr
            target_cols[n_targets] = tc
            n_targets += 1
    if n_targets == 0:
        return empty
    # Keys: (estimated length, length, cell).
    heap = [(0.0, 0.0, np.int64(0))]
    heap.pop()
    for s in range(sources.shape[0]):
        sr = sources[s] // width
        sc = sources[s] - sr * width
        if r0 <= sr < r1 and c0 <= sc < c1 and distance[sr, sc] >= floor:
            local = (sr - r0) * ww + (sc - c0)
            if cost[local] > 0.0:
                cost[local] = 0.0
                heapq.heappush(heap, (_octile_to(sr, sc, target_rows, target_cols, n_targets),
                                      0.0, np.int64(local)))
    found = -1
    steps = 0
    while len(heap) > 0 and steps != max_steps:
        _, g, i = heapq.heappop(heap)
        if done[i]:
            continue
        done[i] = True
        steps += 1
        if is_target[i]:
            found = i
            break
        lr = i // ww
        lc = i - lr * ww
        for k in range(8):
            rr = lr + _NEIGHBOUR_ROWS[k]
            cc = lc + _NEIGHBOUR_COLS[k]
            if rr < 0 or rr >= wh or cc < 0 or cc >= ww:
                continue
            if not passable[rr + r0, cc + c0] or distance[rr + r0, cc + c0] < floor:
                continue
            j = rr * ww + cc
            if done[j]:
                continue
            ng = g + _NEIGHBOUR_COSTS[k]
            if ng < cost[j]:
                cost[j] = ng
                parent[j] = i
                h = _octile_to(rr + r0, cc + c0, target_rows, target_cols, n_targets)
                heapq.heappush(heap, (ng + h, ng, np.int64(j)))
    if found < 0:
        return empty
    count = 1
    i = found
    while parent[i] >= 0:
        i = parent[i]
        count += 1
    out = np.empty(count, dtype=np.int64)
    i = found
    for k in range(count - 1, -1, -1):
        out[k] = (i // ww + r0) * width + (i % ww + c0)
        i = parent[i]
    return out


@njit(cache=True, nogil=True)
def _octile_to(r, c, target_rows, target_cols, n_targets):
    best = np.inf
    for t in range(n_targets):
        dr = abs(r - target_rows[t])
        dc = abs(c - target_cols[t])
        h = max(dr, dc) + (_SQRT2 - 1.0) * min(dr, dc)
        if h < best:
            best = h
    return best


# -- the best achievable clearance ---------------------------------------------
@njit(cache=True, nogil=True)
def bottleneck_clearances(passable, distance, starts, goals):
    """The max-min clearance over all 8-connected free paths between cell pairs.

    Cells join a union-find in decreasing clearance; a pair's bottleneck is
    the clearance of the cell whose arrival first connects it.

    Parameters
    ----------
    passable : ndarray of bool, shape (H, W)
    distance : ndarray of float64, shape (H, W)
    starts, goals : ndarray of int64
        Flat cell indices of the pairs.

    Returns
    -------
    ndarray of float64
        The bottleneck of each pair, -1 for pairs that are not connected.
    """
    height, width = passable.shape
    n = height * width
    flat_distance = distance.ravel()
    flat_passable = passable.ravel()
    cells = np.flatnonzero(flat_passable)
    order = cells[np.argsort(-flat_distance[cells], kind="mergesort")]
    parent = np.arange(n)
    joined = np.zeros(n, dtype=np.bool_)
    m = starts.shape[0]
    result = np.full(m, -1.0)
    # Queries wait on both of their cells having joined.
    pending = np.ones(m, dtype=np.bool_)
    for k in range(m):
        if not flat_passable[starts[k]] or not flat_passable[goals[k]]:
            pending[k] = False
    k = 0
    while k < order.shape[0]:
        level = flat_distance[order[k]]
        end = k
        while end < order.shape[0] and flat_distance[order[end]] == level:
            i = order[end]
            joined[i] = True
            r = i // width
            c = i - r * width
            for d in range(8):
                rr = r + _NEIGHBOUR_ROWS[d]
                cc = c + _NEIGHBOUR_COLS[d]
                if 0 <= rr < height and 0 <= cc < width:
                    j = rr * width + cc
                    if joined[j]:
                        a = find_root(parent, i)
                        b = find_root(parent, j)
                        if a != b:
                            parent[max(a, b)] = min(a, b)
            end += 1
        for q in range(m):
            if pending[q] and joined[starts[q]] and joined[goals[q]]:
                if find_root(parent, starts[q]) == find_root(parent, goals[q]):
                    result[q] = level
                    pending[q] = False
        k = end
    return result
