"""Numba kernels of the constrained, clearance-weighted mean-shift (paper Sec. 3.2-3.3).

Every kernel takes plain arrays over the working grid, flattened in raster
order (index = row * width + col). The mean-shift is discrete: a cell's shift
goes to the cell nearest the kernel centroid, so each safe cell has exactly one
successor ``next_cell[i]`` and the chains of successors are the convergence
paths. That makes the per-cell work independent (parallel, and identical
whatever the thread count) and the paths free to record.

With the Epanechnikov profile, g = -k' is constant on the unit disc, so a
shift is the weighted centroid of the samples within the bandwidth. Row-wise
prefix sums of the weights give each disc sum in O(bandwidth) instead of
O(bandwidth^2).
"""

import numpy as np
from numba import njit, prange

#: ``next_cell`` value of a cell that is not safe.
NOT_SAFE = -1
#: ``next_cell`` value of a safe cell that cannot move without crossing an
#: obstacle at any bandwidth (the paper's isolated cell, discarded).
ISOLATED = -2
#: ``root`` value of a cell whose chain is longer than ``max_iterations`` shifts.
NOT_CONVERGED = -3

# The eight unit steps, counter-clockwise from +col; index d and d +/- 1 are neighbours.
STEP_ROWS = np.array([0, -1, -1, -1, 0, 1, 1, 1], dtype=np.int64)
STEP_COLS = np.array([1, 1, 0, -1, -1, -1, 0, 1], dtype=np.int64)


@njit(cache=True, parallel=True, nogil=True)
def clearance_prefix_sums(clearance, safe):
    """Row-wise prefix sums of w and w*col, w = D~ on safe cells and 0 elsewhere.

    Both the density and the shifts read their disc sums from these, one
    subtraction per row of the disc. Shape (H, W + 1) each.
    """
    height, width = safe.shape
    pw = np.zeros((height, width + 1))
    pwc = np.zeros((height, width + 1))
    for r in prange(height):
        sw = 0.0
        swc = 0.0
        for c in range(width):
            w = clearance[r, c] if safe[r, c] else 0.0
            sw += w
            swc += w * c
            pw[r, c + 1] = sw
            pwc[r, c + 1] = swc
    return pw, pwc


@njit(cache=True, parallel=True, nogil=True)
def squared_prefix_sums(clearance, safe):
    """Row-wise prefix sums of w*col^2, for the density only (so it can go once that is done)."""
    height, width = safe.shape
    pwcc = np.zeros((height, width + 1))
    for r in prange(height):
        swcc = 0.0
        for c in range(width):
            w = clearance[r, c] if safe[r, c] else 0.0
            swcc += w * c * c
            pwcc[r, c + 1] = swcc
    return pwcc


@njit(cache=True, nogil=True)
def _disc_row(halfwidths, radius, r, c, dr, height, width):
    # Row r + dr of the disc around (r, c), clipped to the grid, as (row, first col, end col);
    # the span is empty (end <= first) where the row is off the grid.
    rr = r + dr
    if rr < 0 or rr >= height:
        return rr, 0, 0
    h = halfwidths[radius, abs(dr)]
    return rr, max(c - h, 0), min(c + h + 1, width)


@njit(cache=True, nogil=True)
def _disc_moments(pw, pwc, halfwidths, radius, r, c):
    height = pw.shape[0]
    width = pw.shape[1] - 1
    sw = 0.0
    swr = 0.0
    swc = 0.0
    for dr in range(-radius, radius + 1):
        rr, c0, c1 = _disc_row(halfwidths, radius, r, c, dr, height, width)
        if c1 <= c0:
            continue
        row_w = pw[rr, c1] - pw[rr, c0]
        sw += row_w
        swr += rr * row_w
        swc += pwc[rr, c1] - pwc[rr, c0]
    return sw, swr, swc


@njit(cache=True, nogil=True)
def _literal_centroid(clearance, safe, radius, r, c):
    # Paper eq. (6): the clearance scales the coordinates inside the kernel's
    # argument; with the Epanechnikov g constant, the centroid is the plain mean
    # of the samples whose scaled distance is within the bandwidth. Samples are
    # sought within the spatial disc of the same radius (a full scan would be
    # quadratic in the map size).
    height, width = safe.shape
    dp = clearance[r, c]
    n = 0.0
    sr = 0.0
    sc = 0.0
    limit = radius * radius
    for rr in range(max(r - radius, 0), min(r + radius + 1, height)):
        for cc in range(max(c - radius, 0), min(c + radius + 1, width)):
            if not safe[rr, cc]:
                continue
            if (rr - r) * (rr - r) + (cc - c) * (cc - c) > limit:
                continue
            du = clearance[rr, cc]
            er = dp * r - du * rr
            ec = dp * c - du * cc
            if er * er + ec * ec <= limit:
                n += 1.0
                sr += rr
                sc += cc
    return n, sr, sc


@njit(cache=True, nogil=True)
def segment_is_clear(safe, r0, c0, r1, c1):
    """True if the Bresenham segment between two cells crosses only safe cells.

    A diagonal step also needs one of the two cells beside it to be safe, so a
    segment cannot slip between two obstacle cells that touch at a corner.
    """
    height, width = safe.shape
    dr = abs(r1 - r0)
    dc = abs(c1 - c0)
    step_r = 1 if r1 > r0 else -1
    step_c = 1 if c1 > c0 else -1
    err = dc - dr
    r = r0
    c = c0
    while True:
        if r < 0 or r >= height or c < 0 or c >= width or not safe[r, c]:
            return False
        if r == r1 and c == c1:
            return True
        e2 = 2 * err
        moved_r = False
        moved_c = False
        pr = r
        pc = c
        if e2 > -dr:
            err -= dr
            c += step_c
            moved_c = True
        if e2 < dc:
            err += dc
            r += step_r
            moved_r = True
        if moved_r and moved_c:
            if not (safe[pr, c] or safe[r, pc]):
                return False


@njit(cache=True, nogil=True)
def _densest_neighbour(r, c, density, safe):
    # The 8-neighbour of strictly higher density, if any (ties to the lower index).
    height, width = safe.shape
    best = r * width + c
    best_density = density[best]
    for k in range(8):
        rr = r + STEP_ROWS[k]
        cc = c + STEP_COLS[k]
        if rr < 0 or rr >= height or cc < 0 or cc >= width:
            continue
        j = rr * width + cc
        if density[j] > best_density and segment_is_clear(safe, r, c, rr, cc):
            best = j
            best_density = density[j]
    return best


@njit(cache=True, nogil=True)
def _direction_index(sr, sc):
    # Nearest of the eight unit steps to the vector (sr, sc); rows grow downwards.
    angle = np.arctan2(-sr, sc)
    d = int(np.floor(angle / (np.pi / 4.0) + 0.5)) % 8
    return d


@njit(cache=True, nogil=True)
def _next_of(r, c, clearance, density, safe, pw, pwc, halfwidths, bandwidth, epsilon, literal):
    height, width = safe.shape
    full_r = 0.0
    full_c = 0.0
    radius = bandwidth
    while radius >= 1:
        if literal:
            sw, swr, swc = _literal_centroid(clearance, safe, radius, r, c)
        else:
            sw, swr, swc = _disc_moments(pw, pwc, halfwidths, radius, r, c)
        mr = swr / sw
        mc = swc / sw
        sr = mr - r
        sc = mc - c
        norm = np.sqrt(sr * sr + sc * sc)
        if radius == bandwidth:
            full_r = sr
            full_c = sc
            if norm < epsilon:
                return _densest_neighbour(r, c, density, safe)
        elif norm < epsilon:
            # Converged only within a reduced disc: not a mode (that would
            # leave spurious modes along walls); step towards the full target.
            break
        tr = int(np.floor(mr + 0.5))
        tc = int(np.floor(mc + 0.5))
        if tr == r and tc == c:
            if radius == bandwidth:
                # Converged to within a cell: settle on the densest cell around,
                # so that every mode is a local maximum of the density.
                return _densest_neighbour(r, c, density, safe)
            break
        if segment_is_clear(safe, r, c, tr, tc):
            return tr * width + tc
        radius -= 1
    # Every reduced bandwidth was blocked: one step towards the full-bandwidth
    # centroid, or beside it, if any is free; otherwise the cell is isolated.
    d = _direction_index(full_r, full_c)
    for turn in (0, 1, -1):
        k = (d + turn) % 8
        tr = r + STEP_ROWS[k]
        tc = c + STEP_COLS[k]
        if segment_is_clear(safe, r, c, tr, tc):
            return tr * width + tc
    return ISOLATED


@njit(cache=True, parallel=True, nogil=True)
def mean_shift_successors(clearance, density, safe, prefix, bandwidth, epsilon, literal, cells):
    """Successor of the given working cells under one constrained mean-shift step.

    Parameters
    ----------
    clearance : ndarray of float64, shape (H, W)
        D~, the sample weights.
    density : ndarray of float64, shape (H * W,)
        Kernel density of every cell (:func:`kernel_density`), which decides
        the last step of a shift that converged to within a cell.
    safe : ndarray of bool, shape (H, W)
        The samples, and the cells a shift may cross.
    prefix : tuple of ndarray
        :func:`clearance_prefix_sums` of ``clearance`` and ``safe``.
    bandwidth : int
        Kernel radius b in cells.
    epsilon : float
        Convergence threshold in cells.
    literal : bool
        Use the paper's eq. (6) instead of the standard weighted mean-shift.
    cells : ndarray of int64
        Flat indices of the safe cells to shift (listing them, rather than
        testing every cell, keeps the two threads' shares even).

    Returns
    -------
    next_cell : ndarray of int32, shape (H * W,)
        Flat index of each listed cell's successor; itself for a mode, or
        ``ISOLATED``; ``NOT_SAFE`` for every other cell.
    """
    height, width = safe.shape
    pw, pwc = prefix
    halfwidths = _halfwidth_table(bandwidth)
    next_cell = np.full(height * width, NOT_SAFE, dtype=np.int32)
    for k in prange(cells.shape[0]):
        i = cells[k]
        r = i // width
        c = i - r * width
        if safe[r, c]:
            next_cell[i] = _next_of(r, c, clearance, density, safe, pw, pwc, halfwidths,
                                    bandwidth, epsilon, literal)
    return next_cell


@njit(cache=True, nogil=True)
def _halfwidth_table(radius):
    table = np.zeros((radius + 1, radius + 1), dtype=np.int64)
    for r in range(radius + 1):
        for dr in range(r + 1):
            table[r, dr] = int(np.floor(np.sqrt(r * r - dr * dr) + 1e-9))
    return table


@njit(cache=True, parallel=True, nogil=True)
def kernel_density(safe, prefix, squares, bandwidth, cells):
    """Clearance-weighted Epanechnikov density of the given safe cells (eq. 3 with weights).

    f(p) = sum over safe u with |u - p| <= b of D~(u) (1 - |u - p|^2 / b^2),
    unnormalised, for the flat indices ``cells``; 0 on every other cell.
    ``prefix`` and ``squares`` are :func:`clearance_prefix_sums` and
    :func:`squared_prefix_sums`.
    """
    height, width = safe.shape
    pw, pwc = prefix
    pwcc = squares
    halfwidths = _halfwidth_table(bandwidth)
    b2 = float(bandwidth * bandwidth)
    density = np.zeros(height * width)
    for k in prange(cells.shape[0]):
        i = cells[k]
        r = i // width
        c = i - r * width
        total = 0.0
        for dr in range(-bandwidth, bandwidth + 1):
            rr, c0, c1 = _disc_row(halfwidths, bandwidth, r, c, dr, height, width)
            if c1 <= c0:
                continue
            sw = pw[rr, c1] - pw[rr, c0]
            swc = pwc[rr, c1] - pwc[rr, c0]
            swcc = pwcc[rr, c1] - pwcc[rr, c0]
            spread = swcc - 2.0 * c * swc + c * c * sw
            total += sw * (1.0 - dr * dr / b2) - spread / b2
        density[i] = total
    return density


@njit(cache=True, nogil=True)
def resolve_chains(next_cell, density, max_iterations):
    """Follow every chain of successors to its end.

    A chain ends at a mode (a cell that is its own successor), at an isolated
    cell, or in a cycle; a cycle's cell of highest density becomes its mode
    (its successor is set to itself, in place). Chains longer than
    ``max_iterations`` steps are cut: their cells get ``NOT_CONVERGED``.

    Returns
    -------
    root : ndarray of int32
        Flat index of each cell's mode, or ``NOT_SAFE``, ``ISOLATED``,
        ``NOT_CONVERGED``.
    steps : ndarray of int32
        Number of shifts from each cell to its mode (-1 where there is none).
    """
    n = next_cell.shape[0]
    root = np.full(n, NOT_SAFE, dtype=np.int32)
    steps = np.full(n, -1, dtype=np.int32)
    state = np.zeros(n, dtype=np.int8)  # 0 unseen, 1 on the current chain, 2 done
    chain = np.empty(n, dtype=np.int32)
    for start in range(n):
        if next_cell[start] == NOT_SAFE or state[start] == 2:
            continue
        top = 0
        cur = start
        end_root = NOT_SAFE
        end_steps = -1
        while True:
            if state[cur] == 2:
                end_root = root[cur]
                end_steps = steps[cur]
                break
            if state[cur] == 1:
                # A cycle chain[j:top]: its densest cell becomes the mode.
                j = top - 1
                while chain[j] != cur:
                    j -= 1
                length = top - j
                best = chain[j]
                pos = j
                for k in range(j, top):
                    cell = chain[k]
                    if density[cell] > density[best] or (density[cell] == density[best] and cell < best):
                        best = cell
                        pos = k
                next_cell[best] = best
                for k in range(j, top):
                    cell = chain[k]
                    root[cell] = best
                    steps[cell] = ((pos - k) % length + length) % length
                    state[cell] = 2
                end_root = best
                end_steps = steps[chain[j]]
                top = j
                break
            nxt = next_cell[cur]
            if nxt == ISOLATED:
                root[cur] = ISOLATED
                state[cur] = 2
                end_root = ISOLATED
                end_steps = -1
                break
            if nxt == cur:
                root[cur] = cur
                steps[cur] = 0
                state[cur] = 2
                end_root = cur
                end_steps = 0
                break
            state[cur] = 1
            chain[top] = cur
            top += 1
            cur = nxt
        # Unwind the rest of the chain, last cell first.
        for k in range(top - 1, -1, -1):
            cell = chain[k]
            if end_root < 0:
                root[cell] = end_root
                steps[cell] = -1
            else:
                end_steps += 1
                if end_steps > max_iterations:
                    root[cell] = NOT_CONVERGED
                    steps[cell] = -1
                    end_root = NOT_CONVERGED
                else:
                    root[cell] = end_root
                    steps[cell] = end_steps
            state[cell] = 2
    return root, steps


@njit(cache=True, nogil=True)
def fuse_modes(modes, density, safe, next_cell, bandwidth):
    """Fuse modes closer than the bandwidth that see each other (paper Sec. 3.2).

    Modes are visited by decreasing density; each mode still standing absorbs
    every standing mode closer than ``bandwidth`` cells with a clear segment
    between them (so a thin wall between two modes keeps them apart). An
    absorbed mode's successor becomes the absorbing one, which extends the
    convergence paths across the fusion.

    Returns
    -------
    parent : ndarray of int64
        For each entry of ``modes``, the flat index of the mode it fused into
        (itself if it stands).
    """
    height, width = safe.shape
    m = modes.shape[0]
    slot = np.full(height * width, -1, dtype=np.int32)
    for k in range(m):
        slot[modes[k]] = k
    order = np.argsort(-density[modes], kind="mergesort")
    status = np.zeros(m, dtype=np.int8)  # 0 standing, 1 kept, 2 absorbed
    parent = modes.copy()
    limit = bandwidth * bandwidth
    for idx in range(m):
        k = order[idx]
        if status[k] == 2:
            continue
        status[k] = 1
        r = modes[k] // width
        c = modes[k] - r * width
        for rr in range(max(r - bandwidth, 0), min(r + bandwidth + 1, height)):
            for cc in range(max(c - bandwidth, 0), min(c + bandwidth + 1, width)):
                q = slot[rr * width + cc]
                if q < 0 or status[q] != 0:
                    continue
                if (rr - r) * (rr - r) + (cc - c) * (cc - c) >= limit:
                    continue
                if segment_is_clear(safe, rr, cc, r, c):
                    status[q] = 2
                    parent[q] = modes[k]
                    next_cell[modes[q]] = modes[k]
    return parent


@njit(cache=True, parallel=True, nogil=True)
def assign_basins(root, steps, modes, parent):
    """Basin of every cell after the fusion of modes, and its steps to the basin's mode.

    ``modes`` are the cells that were their own mode and ``parent`` the mode
    each fused into (itself if it stands). Standing modes become basins
    0..n-1 in raster order; a cell whose mode fused into another takes one
    step more (the jump between the two modes).

    Returns
    -------
    basin_of_cell : ndarray of int32
        -1 where the cell has no basin.
    steps : ndarray of int64
    standing : ndarray of int64
        The standing modes, one per basin.
    """
    n = root.shape[0]
    m = modes.shape[0]
    basin_of_mode = np.full(m, -1, dtype=np.int32)
    count = 0
    for k in range(m):
        if parent[k] == modes[k]:
            basin_of_mode[k] = count
            count += 1
    standing = np.empty(count, dtype=np.int64)
    for k in range(m):
        if basin_of_mode[k] >= 0:
            standing[basin_of_mode[k]] = modes[k]
    slot = np.full(n, -1, dtype=np.int32)
    for k in range(m):
        slot[modes[k]] = k
    for k in range(m):
        if basin_of_mode[k] < 0:
            basin_of_mode[k] = basin_of_mode[slot[parent[k]]]
    basin_of_cell = np.full(n, -1, dtype=np.int32)
    new_steps = steps.copy()
    for i in prange(n):
        r = root[i]
        if r < 0:
            continue
        k = slot[r]
        basin_of_cell[i] = basin_of_mode[k]
        if parent[k] != modes[k]:
            new_steps[i] += 1
    return basin_of_cell, new_steps, standing


@njit(cache=True, nogil=True)
def flatten_plateaus(next_cell, top_label, centrality, bandwidth):
    """Make each flat top of the density one mode: its cells hop along a tree to its centre.

    Where D~ is 1 over a whole disc (more than about 3 sigma plus the
    bandwidth from every obstacle) the density is flat: the shifts vanish,
    every cell is a mode up to rounding, and fusing modes within one
    bandwidth leaves one mode per disc of a hall, thousands on a warehouse
    floor or a race track drawn in open space. A flat top is one maximum.
    Each component of flat-top cells gets one centre, its cell of highest
    ``centrality`` (lowest index among equals), and a breadth-first tree
    from it over the component's cells. A cell's successor is its nearest
    ancestor on a level that is a multiple of ``floor(bandwidth / sqrt(2))``:
    at most that many steps away, so within the bandwidth, where the cell's
    disc is all safe, and every cell of the straight segment there (and
    beside its diagonal steps) lies in the box between its ends, so the hop
    is a clear segment.

    Parameters
    ----------
    next_cell : ndarray of int32, shape (H * W,)
        Successors, set here for the flat-top cells.
    top_label : ndarray of int32, shape (H, W)
        Component (1..n) of each flat-top cell (8-connected), 0 elsewhere.
    centrality : ndarray of float64, shape (H, W)
        Which cell of a component is its centre (the one deepest in clear space).
    bandwidth : int

    Returns
    -------
    hops : int
        The most hops from a cell to its component's centre.
    """
    height, width = top_label.shape
    n = height * width
    labels = top_label.ravel()
    rank = centrality.ravel()
    n_components = 0
    for i in range(n):
        if labels[i] > n_components:
            n_components = labels[i]
    centre = np.full(n_components + 1, -1, dtype=np.int64)
    for i in range(n):
        k = labels[i]
        if k > 0 and (centre[k] < 0 or rank[i] > rank[centre[k]]):
            centre[k] = i
    reach = max(1, int(np.floor(bandwidth / np.sqrt(2.0))))
    # One wave from every centre; hub[i] is the cell's nearest ancestor on a hub level.
    hub = np.full(n, -1, dtype=np.int32)
    queue = np.empty(n, dtype=np.int32)
    tail = 0
    for k in range(1, n_components + 1):
        hub[centre[k]] = centre[k]
        next_cell[centre[k]] = centre[k]
        queue[tail] = centre[k]
        tail += 1
    head = 0
    level = 0
    level_end = tail
    while head < tail:
        if head == level_end:
            level += 1
            level_end = tail
        i = queue[head]
        head += 1
        # children of a cell on a hub level hop to it, the others to its hub
        target = i if level % reach == 0 else hub[i]
        r = i // width
        c = i - r * width
        for k in range(8):
            rr = r + STEP_ROWS[k]
            cc = c + STEP_COLS[k]
            if 0 <= rr < height and 0 <= cc < width:
                j = rr * width + cc
                if labels[j] > 0 and hub[j] < 0:
                    hub[j] = target
                    next_cell[j] = target
                    queue[tail] = j
                    tail += 1
    return (level + reach - 1) // reach


def flat_density(bandwidth):
    """The kernel density of a cell whose whole disc is safe with D~ = 1: the highest there is."""
    table = _halfwidth_table(bandwidth)
    total = 0.0
    for dr in range(-bandwidth, bandwidth + 1):
        half = table[bandwidth, abs(dr)]
        cols = np.arange(-half, half + 1)
        total += float(np.sum(1.0 - (dr * dr + cols * cols) / float(bandwidth * bandwidth)))
    return total


@njit(cache=True, nogil=True)
def paths_through(marked, next_cell, steps):
    """``marked`` cells and every cell whose convergence path passes through one of them.

    Cells are settled by increasing ``steps`` (a counting sort), each after
    its successor, which is one step nearer the mode: one pass whatever the
    length of the paths.
    """
    n = marked.shape[0]
    longest = 0
    for i in range(n):
        if steps[i] > longest:
            longest = steps[i]
    start = np.zeros(longest + 2, dtype=np.int64)
    for i in range(n):
        if steps[i] > 0:
            start[steps[i] + 1] += 1
    for k in range(1, longest + 2):
        start[k] += start[k - 1]
    order = np.empty(start[longest + 1], dtype=np.int32)
    fill = start.copy()
    for i in range(n):
        if steps[i] > 0:
            order[fill[steps[i]]] = i
            fill[steps[i]] += 1
    touched = marked.copy()
    for k in range(order.shape[0]):
        i = order[k]
        if touched[next_cell[i]]:
            touched[i] = True
    return touched
