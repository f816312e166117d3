"""Numba kernels over label images and masks: exact distance transform, per-label
maxima and 8-neighbour adjacency. Each is one pass (or two) over the image, where
scipy.ndimage needs several full-size temporaries."""

import numpy as np
from numba import njit, prange

_INF = 1e20


@njit(cache=True, parallel=True, nogil=True)
def distance_to_false(mask):
    """Exact Euclidean distance (cells) from every True cell to the nearest False one.

    Cells beyond the border count as False, so no distance exceeds the
    distance to the edge of the grid plus one cell.
    """
    height, width = mask.shape
    # Whole numbers of cells, exact in float32, which halves this scratch array.
    column = np.empty((height, width), dtype=np.float32)
    block = 64
    for b in prange((width + block - 1) // block):
        _column_distances(mask, column, b * block, min(b * block + block, width))
    dist = np.empty((height, width))
    for r in prange(height):
        _row_distances(column, dist, r)
    return dist


@njit(cache=True, nogil=True)
def _column_distances(mask, column, c0, c1):
    # Along the columns a binary image needs no lower envelope: the distance
    # to the nearest False cell above and below, swept row by row over the
    # columns c0 .. c1 - 1 at once, which reads the image in memory order.
    height = mask.shape[0]
    for c in range(c0, c1):
        column[0, c] = 1.0 if mask[0, c] else 0.0
    for r in range(1, height):
        for c in range(c0, c1):
            column[r, c] = column[r - 1, c] + 1.0 if mask[r, c] else 0.0
    for c in range(c0, c1):
        if column[height - 1, c] > 1.0:
            column[height - 1, c] = 1.0
    for r in range(height - 2, -1, -1):
        for c in range(c0, c1):
            if column[r + 1, c] + 1.0 < column[r, c]:
                column[r, c] = column[r + 1, c] + 1.0


@njit(cache=True, nogil=True)
def _row_distances(column, dist, r):
    # Along row r, the lower envelope of the squared column distances
    # (Felzenszwalb & Huttenlocher, 2012), with a False cell beyond each end.
    width = column.shape[1]
    empty = True
    for c in range(width):
        if column[r, c] > 0.0:
            empty = False
            break
    if empty:  # a row without a True cell (sparse masks have many)
        for c in range(width):
            dist[r, c] = 0.0
        return
    w2 = width + 2
    f = np.empty(w2)
    out = np.empty(w2)
    v = np.empty(w2, dtype=np.int64)
    z = np.empty(w2 + 1)
    f[0] = 0.0
    f[w2 - 1] = 0.0
    for c in range(width):
        g = np.float64(column[r, c])
        f[c + 1] = g * g
    _envelope_over(f, np.arange(w2), w2, 0, w2 - 1, out, v, z)
    for c in range(width):
        dist[r, c] = np.sqrt(out[c + 1])


@njit(cache=True, nogil=True)
def label_boxes(labels, wanted, n_labels):
    """The bounding box of each wanted label: first and last row and column.

    Returns
    -------
    top, left, bottom, right : ndarray of int64, shape (n_labels + 1,)
        Inclusive bounds; ``bottom`` is -1 for a label that is not wanted or
        has no cell.
    """
    height, width = labels.shape
    top = np.full(n_labels + 1, height, dtype=np.int64)
    left = np.full(n_labels + 1, width, dtype=np.int64)
    bottom = np.full(n_labels + 1, -1, dtype=np.int64)
    right = np.full(n_labels + 1, -1, dtype=np.int64)
    for r in range(height):
        for c in range(width):
            k = labels[r, c]
            if k > 0 and wanted[k]:
                top[k] = min(top[k], r)
                bottom[k] = max(bottom[k], r)
                left[k] = min(left[k], c)
                right[k] = max(right[k], c)
    return top, left, bottom, right


@njit(cache=True, nogil=True)
def group_boxes(labels, pieces, top, left, bottom, right, offsets):
    """The box of each piece's group: labels within a disc of each other, around the pieces.

    A wanted piece and every label with a cell at one of the ``offsets`` from
    one of its cells are one group, and so on through the pieces among them;
    only the pieces' cells are looked around, so the work is theirs times the
    disc.

    Parameters
    ----------
    labels : ndarray of int32, shape (H, W)
        1 .. n_labels, 0 for none.
    pieces : ndarray of bool, shape (n_labels + 1,)
    top, left, bottom, right : ndarray of int64, shape (n_labels + 1,)
        Every label's box (:func:`label_boxes`).
    offsets : ndarray of int64, shape (k, 2)

    Returns
    -------
    top, left, bottom, right : ndarray of int64, shape (n_labels + 1,)
        The box of each label's group (its own box where it is alone).
    """
    height, width = labels.shape
    n_labels = pieces.shape[0] - 1
    parent = np.arange(n_labels + 1)
    for a in range(1, n_labels + 1):
        if not pieces[a] or bottom[a] < 0:
            continue
        for r in range(top[a], bottom[a] + 1):
            for c in range(left[a], right[a] + 1):
                if labels[r, c] != a:
                    continue
                for k in range(offsets.shape[0]):
                    rr = r + offsets[k, 0]
                    cc = c + offsets[k, 1]
                    if 0 <= rr < height and 0 <= cc < width:
                        b = labels[rr, cc]
                        if b > 0 and b != a:
                            x = find_root(parent, a)
                            y = find_root(parent, b)
                            if x != y:
                                parent[max(x, y)] = min(x, y)
    g_top, g_left = top.copy(), left.copy()
    g_bottom, g_right = bottom.copy(), right.copy()
    for k in range(1, n_labels + 1):
        g = find_root(parent, k)
        if g != k and bottom[k] >= 0:
            g_top[g] = min(g_top[g], top[k])
            g_left[g] = min(g_left[g], left[k])
            g_bottom[g] = max(g_bottom[g], bottom[k])
            g_right[g] = max(g_right[g], right[k])
    for k in range(1, n_labels + 1):
        g = find_root(parent, k)
        g_top[k], g_left[k], g_bottom[k], g_right[k] = g_top[g], g_left[g], g_bottom[g], g_right[g]
    return g_top, g_left, g_bottom, g_right


@njit(cache=True, nogil=True)
def inscribed_radii(labels, wanted, n_labels, max_work):
    """The largest :func:`distance_to_false` of each wanted label's own cells (its inscribed disc).

    Each label is measured in its own bounding box, one cell wider: the
    nearest cell outside a label borders it, so the box holds it. The work
    is the boxes' area, not the image's.

    Parameters
    ----------
    labels : ndarray of int32, shape (H, W)
        1 .. n_labels, 0 for none.
    wanted : ndarray of bool, shape (n_labels + 1,)
    max_work : int
        Give up (and return an empty array) when the boxes hold more cells
        than this: many long diagonal labels, whose boxes are far larger
        than they are.

    Returns
    -------
    ndarray of float64, shape (n_labels + 1,) or (0,)
        0 for the labels not wanted.
    """
    top, left, bottom, right = label_boxes(labels, wanted, n_labels)
    return radii_in_boxes(labels, top, left, bottom, right, max_work)


@njit(cache=True, nogil=True)
def radii_in_boxes(labels, top, left, bottom, right, max_work):
    """:func:`inscribed_radii` of the labels whose boxes :func:`label_boxes` gave (``bottom < 0``:
    not measured)."""
    height, width = labels.shape
    n_labels = top.shape[0] - 1
    work = 0
    for k in range(1, n_labels + 1):
        if bottom[k] >= 0:
            work += (bottom[k] - top[k] + 3) * (right[k] - left[k] + 3)
    if work > max_work:
        return np.empty(0)
    radius = np.zeros(n_labels + 1)
    for k in range(1, n_labels + 1):
        if bottom[k] < 0:
            continue
        r0, c0 = max(top[k] - 1, 0), max(left[k] - 1, 0)
        r1, c1 = min(bottom[k] + 2, height), min(right[k] + 2, width)
        mask = np.empty((r1 - r0, c1 - c0), dtype=np.bool_)
        for r in range(r0, r1):
            for c in range(c0, c1):
                mask[r - r0, c - c0] = labels[r, c] == k
        column = np.empty(mask.shape, dtype=np.float32)
        _column_distances(mask, column, 0, c1 - c0)
        dist = np.empty(mask.shape)
        for r in range(r1 - r0):
            _row_distances(column, dist, r)
            for c in range(c1 - c0):
                if mask[r, c] and dist[r, c] > radius[k]:
                    radius[k] = dist[r, c]
    return radius


@njit(cache=True, nogil=True)
def label_maxima(values, labels, n_labels):
    """Largest value per label 1..n_labels (index 0 unused; -inf where a label is absent)."""
    best = np.full(n_labels + 1, -np.inf)
    flat_values = values.ravel()
    flat_labels = labels.ravel()
    for i in range(flat_labels.shape[0]):
        k = flat_labels[i]
        if k > 0 and flat_values[i] > best[k]:
            best[k] = flat_values[i]
    return best


# The scans below run their rows in parallel, twice: once to count each row's items, then
# to write them into the row's own stretch of the lists, so the lists come in raster order on
# any number of threads. Their neighbour offsets are constants, which numba unrolls: offsets
# computed per cell cost three to four times as much.


@njit(cache=True, nogil=True)
def _row_starts(counts):
    # counts[r + 1] holds row r's count; in place, counts[r] becomes where row r starts.
    for r in range(counts.shape[0] - 1):
        counts[r + 1] += counts[r]
    return counts


@njit(cache=True, nogil=True)
def _row_saddles(labels, distance, r, pairs, values, cells, at, write):
    # Row r's part of border_saddles, written from ``at`` if ``write``; returns its count.
    height, width = labels.shape
    n = 0
    for c in range(width):
        a = labels[r, c]
        if a < 0:
            continue
        for dr, dc in ((0, 1), (1, -1), (1, 0), (1, 1)):
            rr = r + dr
            cc = c + dc
            if rr >= height or cc < 0 or cc >= width:
                continue
            b = labels[rr, cc]
            if b < 0 or b == a:
                continue
            if write:
                pairs[at + n, 0] = min(a, b)
                pairs[at + n, 1] = max(a, b)
                values[at + n] = min(distance[r, c], distance[rr, cc])
                cells[at + n] = (r * width + c if distance[r, c] <= distance[rr, cc]
                                 else rr * width + cc)
            n += 1
    return n


@njit(cache=True, parallel=True, nogil=True)
def border_saddles(labels, distance):
    """Every pair of different labels (both >= 0) that are 8-neighbours, as rows (lo, hi),
    once per touching cell pair, with min(distance) of the two cells and which cell that is.

    Returns
    -------
    pairs : ndarray of int64, shape (n, 2)
        In raster order of their first cell.
    values : ndarray of float64, shape (n,)
    cells : ndarray of int64, shape (n,)
        The flat index of the pair's cell of the lower distance (the first on a tie).
    """
    height = labels.shape[0]
    starts = np.zeros(height + 1, dtype=np.int64)
    pairs = np.empty((0, 2), dtype=np.int64)
    values = np.empty(0)
    cells = np.empty(0, dtype=np.int64)
    for row in prange(height):
        starts[row + 1] = _row_saddles(labels, distance, np.int64(row), pairs, values, cells, 0,
                                       False)
    _row_starts(starts)
    pairs = np.empty((starts[height], 2), dtype=np.int64)
    values = np.empty(starts[height])
    cells = np.empty(starts[height], dtype=np.int64)
    for row in prange(height):
        _row_saddles(labels, distance, np.int64(row), pairs, values, cells, starts[row], True)
    return pairs, values, cells


@njit(cache=True, nogil=True)
def cells_in_rings(mask, row0, col0, width, cells, inner, outer):
    """For each map cell, whether a True cell of ``mask`` lies in its ring from ``inner`` to ``outer``.

    Only the ring is read, row by row, so a cell costs about its ring's area
    and not the disc's: given a cell's distance to the nearest obstacle as the
    inner radius, a wide hall's saddles cost what their rings do.

    Parameters
    ----------
    mask : ndarray of bool, shape (h, w)
        A box of the map whose first cell is map cell ``(row0, col0)``.
    width : int
        The map's width.
    cells : ndarray of int64
        Flat indices into the map.
    inner, outer : ndarray of float64
        Radii in cells (Euclidean, between cell centres), both ends included.
    """
    height, box_width = mask.shape
    out = np.zeros(cells.shape[0], dtype=np.bool_)
    for k in range(cells.shape[0]):
        r = cells[k] // width - row0
        c = cells[k] % width - col0
        lo = max(inner[k], 0.0)
        hi = outer[k]
        reach = int(np.floor(hi))
        for rr in range(max(r - reach, 0), min(r + reach + 1, height)):
            dy = float((rr - r) * (rr - r))
            if dy > hi * hi:
                continue
            right = int(np.floor(np.sqrt(hi * hi - dy)))
            left = int(np.ceil(np.sqrt(lo * lo - dy))) if dy < lo * lo else 0
            # Columns c - right .. c - left and c + left .. c + right (one stretch if left is 0).
            for side in range(2):
                if side == 1 and left == 0:
                    break
                c0 = c - right if side == 0 else c + left
                c1 = (c - left if left > 0 else c + right) if side == 0 else c + right
                for cc in range(max(c0, 0), min(c1, box_width - 1) + 1):
                    d = dy + (cc - c) * (cc - c)
                    if mask[rr, cc] and lo * lo <= d <= hi * hi:
                        out[k] = True
                        break
                if out[k]:
                    break
            if out[k]:
                break
    return out


@njit(cache=True, nogil=True)
def _mark_touching(labels, r, marked):
    # Marks both cells of each pair of 8-neighbours with different labels (both >= 0) whose
    # first cell in raster order is in row r: every cell that touches another label is one.
    height, width = labels.shape
    for c in range(width):
        a = labels[r, c]
        if a < 0:
            continue
        for dr, dc in ((0, 1), (1, -1), (1, 0), (1, 1)):
            rr = r + dr
            cc = c + dc
            if rr >= height or cc < 0 or cc >= width:
                continue
            b = labels[rr, cc]
            if b >= 0 and b != a:
                marked[r, c] = True
                marked[rr, cc] = True


@njit(cache=True, nogil=True)
def _row_border_cells(labels, marked, r, cells, others, at, write):
    # Row r's part of border_cells, written from ``at`` if ``write``; returns its count.
    height, width = labels.shape
    n = 0
    for c in range(width):
        if not marked[r, c]:
            continue
        if write:
            a = labels[r, c]
            other = -1
            for dr in range(-1, 2):
                for dc in range(-1, 2):
                    rr = r + dr
                    cc = c + dc
                    if rr < 0 or rr >= height or cc < 0 or cc >= width:
                        continue
                    b = labels[rr, cc]
                    if b >= 0 and b != a and (other < 0 or b < other):
                        other = b
            cells[at + n] = r * width + c
            others[at + n] = other
        n += 1
    return n


@njit(cache=True, parallel=True, nogil=True)
def border_cells(labels):
    """Cells of a label (>= 0) that touch another label: their flat index and the other label.

    A cell touching several other labels is listed once, with the smallest;
    the cells come in raster order. The cells are first marked from the
    pairs of touching cells (four neighbours per cell, not eight), and only
    the marked ones look for their smallest other label.
    """
    height, width = labels.shape
    marked = np.zeros((height, width), dtype=np.bool_)
    # A row marks itself and the row below: even rows, then odd ones, never write the same cell.
    for phase in range(2):
        for half in prange((height - phase + 1) // 2):
            _mark_touching(labels, np.int64(2 * half + phase), marked)
    starts = np.zeros(height + 1, dtype=np.int64)
    cells = np.empty(0, dtype=np.int64)
    others = np.empty(0, dtype=np.int64)
    for row in prange(height):
        starts[row + 1] = _row_border_cells(labels, marked, np.int64(row), cells, others, 0,
                                            False)
    _row_starts(starts)
    cells = np.empty(starts[height], dtype=np.int64)
    others = np.empty(starts[height], dtype=np.int64)
    for row in prange(height):
        _row_border_cells(labels, marked, np.int64(row), cells, others, starts[row], True)
    return cells, others


@njit(cache=True, nogil=True)
def _row_touching(labels, r, first, second, diagonal, at, write):
    # Row r's part of touching_cells, written from ``at`` if ``write``; returns its count.
    height, width = labels.shape
    below = r + 1 < height
    n = 0
    for c in range(width):
        a = labels[r, c]
        if a < 0:
            continue
        i = r * width + c
        # The four neighbours by cases: offsets computed from k cost half as much again.
        for k in range(4):
            if k == 0:
                ok, j, rr, cc = c + 1 < width, i + 1, r, c + 1
            elif k == 1:
                ok, j, rr, cc = below, i + width, r + 1, c
            elif k == 2:
                ok, j, rr, cc = below and c + 1 < width, i + width + 1, r + 1, c + 1
            else:
                ok, j, rr, cc = below and c > 0, i + width - 1, r + 1, c - 1
            if not ok:
                continue
            b = labels[rr, cc]
            if b < 0 or b == a:
                continue
            if write:
                first[at + n] = i
                second[at + n] = j
                diagonal[at + n] = k >= 2
            n += 1
    return n


@njit(cache=True, parallel=True, nogil=True)
def touching_cells(labels):
    """Every pair of 8-neighbour cells with different labels (both >= 0).

    Each pair is listed once, from its first cell in raster order to the
    neighbour right of it, below it, below right or below left.

    Returns
    -------
    first, second : ndarray of int64
        Flat indices of the two cells.
    diagonal : ndarray of bool
        Whether they are diagonal neighbours.
    """
    height = labels.shape[0]
    starts = np.zeros(height + 1, dtype=np.int64)
    first = np.empty(0, dtype=np.int64)
    second = np.empty(0, dtype=np.int64)
    diagonal = np.empty(0, dtype=np.bool_)
    for row in prange(height):
        starts[row + 1] = _row_touching(labels, np.int64(row), first, second, diagonal, 0, False)
    _row_starts(starts)
    first = np.empty(starts[height], dtype=np.int64)
    second = np.empty(starts[height], dtype=np.int64)
    diagonal = np.empty(starts[height], dtype=np.bool_)
    for row in prange(height):
        _row_touching(labels, np.int64(row), first, second, diagonal, starts[row], True)
    return first, second, diagonal


@njit(cache=True, nogil=True)
def best_in_groups(order, key, clearance, diagonal, first, second):
    """The best pair of each key: the index that sorting by (key, -clearance, diagonal,
    first, second, index) puts first in its key's run.

    ``order`` sorts ``key`` stably (``np.argsort(key, kind="stable")``), so one
    scan of each run finds it: what ``np.lexsort`` over the five keys gave, in
    a fraction of its time.

    Returns
    -------
    ndarray of int64
        One index per distinct key, in increasing key order.
    """
    n = order.shape[0]
    best = np.empty(n, dtype=np.int64)
    count = 0
    k = 0
    while k < n:
        pick = order[k]
        j = k + 1
        while j < n and key[order[j]] == key[pick]:
            i = order[j]
            if (clearance[i] > clearance[pick] or (clearance[i] == clearance[pick] and (
                    diagonal[i] < diagonal[pick] or (diagonal[i] == diagonal[pick] and (
                        first[i] < first[pick] or (first[i] == first[pick] and
                                                   second[i] < second[pick])))))):
                pick = i
            j += 1
        best[count] = pick
        count += 1
        k = j
    return best[:count]


@njit(cache=True, nogil=True)
def _grouped(keys, n_keys):
    # A counting sort: the indices of ``keys`` (0 .. n_keys - 1) grouped by key, in their
    # order within each group, and where each key's group starts (n_keys + 1 entries).
    start = np.zeros(n_keys + 1, dtype=np.int64)
    for k in range(keys.shape[0]):
        start[keys[k] + 1] += 1
    for key in range(n_keys):
        start[key + 1] += start[key]
    order = np.empty(keys.shape[0], dtype=np.int64)
    fill = start[:-1].copy()
    for k in range(keys.shape[0]):
        order[fill[keys[k]]] = k
        fill[keys[k]] += 1
    return start, order


#: The parts near_border_peaks deals its groups of waves into, to run in parallel.
_WAVE_PARTS = 16


@njit(cache=True, nogil=True)
def find_root(parent, i):
    """The root of ``i`` in the union-find forest ``parent``, compressing the path to it."""
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:
        parent[i], i = root, parent[i]
    return root


@njit(cache=True, nogil=True)
def _wave_groups(flat, width, height, seeds, reach):
    # The group of each seed, and their number: seeds of one label share a group when their
    # waves may meet. A wave covers at most ``reach`` cells around its seed, so two seeds whose
    # tiles of reach + 1 cells are three tiles apart (more than two reaches) never meet; seeds
    # of one label in tiles up to two apart are joined.
    tile = reach + 1
    tiles_w = (width + tile - 1) // tile
    tiles_h = (height + tile - 1) // tile
    n_tiles = tiles_w * tiles_h
    m = seeds.shape[0]
    keys = np.empty(m, dtype=np.int64)
    for k in range(m):
        i = seeds[k]
        r = i // width
        c = i - r * width
        keys[k] = flat[i] * n_tiles + (r // tile) * tiles_w + c // tile
    unique = np.unique(keys)
    parent = np.arange(unique.shape[0])
    for u in range(unique.shape[0]):
        key = unique[u]
        label = key // n_tiles
        t = key - label * n_tiles
        tr = t // tiles_w
        tc = t - tr * tiles_w
        for dr in range(-2, 3):
            for dc in range(-2, 3):
                rr = tr + dr
                cc = tc + dc
                if rr < 0 or rr >= tiles_h or cc < 0 or cc >= tiles_w or (dr == 0 and dc == 0):
                    continue
                other = label * n_tiles + rr * tiles_w + cc
                v = np.searchsorted(unique, other)
                if v < unique.shape[0] and unique[v] == other:
                    a = find_root(parent, u)
                    b = find_root(parent, v)
                    if a != b:
                        parent[max(a, b)] = min(a, b)
    group_of_unique = np.full(unique.shape[0], -1, dtype=np.int64)
    n_groups = 0
    for u in range(unique.shape[0]):
        root = find_root(parent, u)
        if group_of_unique[root] < 0:
            group_of_unique[root] = n_groups
            n_groups += 1
        group_of_unique[u] = group_of_unique[root]
    group = np.empty(m, dtype=np.int64)
    for k in range(m):
        group[k] = group_of_unique[np.searchsorted(unique, keys[k])]
    return group, n_groups


@njit(cache=True, nogil=True)
def _wave(state, distance, peaks, queue, seeds, group, seed_border, seed_side, max_steps):
    # One group's breadth-first wave for near_border_peaks, from the seeds ``group`` (indices
    # into ``seeds``, in their order), through the cells of their label not yet reached.
    height, width = distance.shape
    unreached = state[seeds[group[0]]]
    tail = 0
    for k in group:
        i = seeds[k]
        if state[i] == unreached:
            state[i] = 2 * seed_border[k] + seed_side[k]
            queue[tail] = i
            tail += 1
    head = 0
    step = 0
    while head < tail:
        level_end = tail
        while head < level_end:
            i = queue[head]
            head += 1
            r = i // width
            c = i - r * width
            tag = state[i]
            border = tag // 2
            side = tag - 2 * border
            if distance[r, c] > peaks[border, side]:
                peaks[border, side] = distance[r, c]
            if step >= max_steps:
                continue
            for dr in range(-1, 2):
                for dc in range(-1, 2):
                    rr = r + dr
                    cc = c + dc
                    if rr < 0 or rr >= height or cc < 0 or cc >= width:
                        continue
                    j = rr * width + cc
                    if state[j] != unreached:
                        continue
                    state[j] = tag
                    queue[tail] = j
                    tail += 1
        step += 1


@njit(cache=True, parallel=True, nogil=True)
def near_border_peaks(labels, distance, seeds, seed_border, seed_side, n_borders, max_steps):
    """Largest distance within ``max_steps`` cells of each border, on each of its sides.

    A breadth-first wave starts from every border cell (``seeds``, tagged with
    their border index and side) and spreads only within the seed's own
    label, each cell joining the nearest border. The result says how wide the
    space gets just behind a border: about as wide as the border itself along
    a corridor, much wider behind a doorway.

    A wave never leaves its label and goes at most ``max_steps`` cells, so
    the waves of different labels, and of seeds of one label far enough
    apart, never meet: each such group of seeds runs on its own (the groups
    in parallel, each over its own box of the map rather than a whole
    label's cells), and within a group the cells are reached in the order a
    single wave over all labels reaches them, so ties go the same way on any
    number of threads.

    Returns
    -------
    peaks : ndarray of float64, shape (n_borders, 2)
        Column ``seed_side`` of each border: 0 for the side of its lower label.
    """
    height, width = labels.shape
    n = height * width
    flat = labels.ravel()
    peaks = np.full((n_borders, 2), -np.inf)
    m = seeds.shape[0]
    if m == 0:
        return peaks
    group, n_groups = _wave_groups(flat, width, height, seeds, max_steps)
    # seeds by group, in their given order within each; each group's box, reach included
    start, by_group = _grouped(group, n_groups)
    low_r = np.full(n_groups, height, dtype=np.int64)
    high_r = np.full(n_groups, -1, dtype=np.int64)
    low_c = np.full(n_groups, width, dtype=np.int64)
    high_c = np.full(n_groups, -1, dtype=np.int64)
    for k in range(m):
        g = group[k]
        r = seeds[k] // width
        c = seeds[k] - r * width
        low_r[g] = min(low_r[g], r)
        high_r[g] = max(high_r[g], r)
        low_c[g] = min(low_c[g], c)
        high_c[g] = max(high_c[g], c)
    work = np.empty(n_groups, dtype=np.int64)
    for g in range(n_groups):
        rows = min(high_r[g] + max_steps, height - 1) - max(low_r[g] - max_steps, 0) + 1
        cols = min(high_c[g] + max_steps, width - 1) - max(low_c[g] - max_steps, 0) + 1
        work[g] = rows * cols
    # Groups whose seeds share a side of a border update that border's peak, so they run in
    # one part, one after another: in two parts at once, one could overwrite the other's larger
    # value. (A long border of a label has seeds in groups far apart.)
    owner = np.full(2 * n_borders, -1, dtype=np.int64)
    joined = np.arange(n_groups)
    for k in range(m):
        key = 2 * seed_border[k] + seed_side[k]
        if owner[key] < 0:
            owner[key] = group[k]
        else:
            a = find_root(joined, owner[key])
            b = find_root(joined, group[k])
            if a != b:
                joined[max(a, b)] = min(a, b)
    together = np.empty(n_groups, dtype=np.int64)
    joined_work = np.zeros(n_groups, dtype=np.int64)
    for g in range(n_groups):
        together[g] = find_root(joined, g)
        joined_work[together[g]] += work[g]
    # The joined groups are dealt into parts by the size of their boxes, largest first to the
    # least loaded, and the parts run in parallel: a plain split of the groups would give one
    # thread the large ones. More parts than threads, so that any number of threads shares
    # them; two where the parts' queues would take more than two cells' room per map cell
    # (many large boxes: each holds at most the map).
    for parts in (_WAVE_PARTS, 2):
        part_of = np.empty(n_groups, dtype=np.int64)
        load = np.zeros(parts, dtype=np.int64)
        for g in np.argsort(-joined_work, kind="mergesort"):
            if together[g] == g:
                p = np.argmin(load)
                part_of[g] = p
                load[p] += joined_work[g]
        room = np.zeros(parts + 1, dtype=np.int64)  # a part's queue holds its largest box
        for g in range(n_groups):
            part_of[g] = part_of[together[g]]
            room[part_of[g] + 1] = max(room[part_of[g] + 1], work[g])
        _row_starts(room)
        if room[parts] <= 2 * n:
            break
    part_start, groups_by_part = _grouped(part_of, parts)
    # One queue for all parts, made once, rather than one per group inside the parallel loop.
    queue = np.empty(room[parts], dtype=np.int32)
    # state: -2 - label for a labelled cell not yet reached, -1 for none, else 2 * border + side
    state = np.empty(n, dtype=np.int32)
    for i in prange(n):
        state[i] = -2 - flat[i] if flat[i] >= 0 else -1
    for p in prange(parts):
        for q in range(part_start[p], part_start[p + 1]):
            g = groups_by_part[q]
            _wave(state, distance, peaks, queue[room[p]:room[p + 1]], seeds,
                  by_group[start[g]:start[g + 1]], seed_border, seed_side, max_steps)
    return peaks


@njit(cache=True, parallel=True, nogil=True)
def out_of_reach(distance, radius, offsets):
    """Cells that a disc of ``radius`` inside the mask cannot cover: what an opening takes away.

    ``distance`` is :func:`distance_to_false` of the mask. A mask cell is
    covered when some cell farther than ``radius`` from the outside (a centre
    the disc fits at) lies within ``radius`` of it; ``offsets`` (k x 2, rows
    and columns) are the disc's offsets, nearest first, so a covered cell
    stops at the first centre found.
    """
    height, width = distance.shape
    out = np.zeros((height, width), dtype=np.bool_)
    for r in prange(height):
        for c in range(width):
            d = distance[r, c]
            if d <= 0.0 or d > radius:
                continue
            covered = False
            for k in range(offsets.shape[0]):
                rr = r + offsets[k, 0]
                cc = c + offsets[k, 1]
                if 0 <= rr < height and 0 <= cc < width and distance[rr, cc] > radius:
                    covered = True
                    break
            out[r, c] = not covered
    return out


@njit(cache=True, nogil=True)
def _envelope_over(f, positions, count, lo, hi, out, v, z):
    # Lower envelope of the parabolas (x - p)^2 + f[p] over ``count`` sample positions
    # (Felzenszwalb & Huttenlocher, 2012), evaluated at every integer x of lo .. hi;
    # out[x - lo] is the minimum.
    k = 0
    v[0] = positions[0]
    z[0] = -_INF
    z[1] = _INF
    for t in range(1, count):
        q = positions[t]
        s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k])
        while s <= z[k]:
            k -= 1
            s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k])
        k += 1
        v[k] = q
        z[k] = s
        z[k + 1] = _INF
    k = 0
    for x in range(lo, hi + 1):
        while z[k + 1] < x:
            k += 1
        out[x - lo] = (x - v[k]) * (x - v[k]) + f[v[k]]


@njit(cache=True, parallel=True, nogil=True)
def _within_labels(labels, seeds, edges_are_seeds, thresholds, mode):
    # distance_within_labels (mode 0: the distances) and compare_within_labels
    # (mode 1: distance > its label's threshold, mode 2: <=), which never holds
    # the full-size distances.
    height, width = labels.shape
    column = np.empty((height, width), dtype=np.float32)  # whole numbers of cells, or _INF
    edge = 0.0 if edges_are_seeds else _INF
    # Down the columns, then up, each within runs of one label; a block of columns at a
    # time, row by row, reads the image in memory order.
    block = 64
    for b in prange((width + block - 1) // block):
        c0 = b * block
        c1 = min(c0 + block, width)
        last = np.empty(c1 - c0)
        for r in range(height):
            for c in range(c0, c1):
                a = labels[r, c]
                if a < 0:
                    column[r, c] = 0.0
                    last[c - c0] = edge
                    continue
                value = last[c - c0]
                if r == 0 or labels[r - 1, c] != a:
                    value = edge
                if seeds[r, c]:
                    value = 0.0
                elif value < _INF:
                    value += 1.0
                last[c - c0] = value
                column[r, c] = value
        for r in range(height - 1, -1, -1):
            for c in range(c0, c1):
                a = labels[r, c]
                if a < 0:
                    last[c - c0] = edge
                    continue
                value = last[c - c0]
                if r == height - 1 or labels[r + 1, c] != a:
                    value = edge
                if seeds[r, c]:
                    value = 0.0
                elif value < _INF:
                    value += 1.0
                last[c - c0] = value
                if value < column[r, c]:
                    column[r, c] = value
    dist = np.empty((height, width) if mode == 0 else (0, 0))
    flags = np.zeros((height, width) if mode != 0 else (0, 0), dtype=np.bool_)
    for r in prange(height):
        f = np.empty(width + 2)
        positions = np.empty(width + 2, dtype=np.int64)
        out = np.empty(width + 2)
        v = np.empty(width + 2, dtype=np.int64)
        z = np.empty(width + 3)
        c = 0
        while c < width:
            a = labels[r, c]
            if a < 0:
                if mode == 0:
                    dist[r, c] = 0.0
                c += 1
                continue
            start = c
            while c < width and labels[r, c] == a:
                c += 1
            # the run is start .. c - 1; f is indexed by column + 1, its edges at start and c + 1
            count = 0
            if edges_are_seeds:
                f[start] = 0.0
                positions[count] = start
                count += 1
            for x in range(start, c):
                g = np.float64(column[r, x])
                if g < _INF:
                    f[x + 1] = g * g
                    positions[count] = x + 1
                    count += 1
            if edges_are_seeds:
                f[c + 1] = 0.0
                positions[count] = c + 1
                count += 1
            if count == 0:
                for x in range(start, c):
                    if mode == 0:
                        dist[r, x] = np.inf
                    else:
                        flags[r, x] = mode == 1
                continue
            _envelope_over(f, positions, count, start + 1, c, out, v, z)
            for x in range(start, c):
                d = np.sqrt(out[x - start])
                if mode == 0:
                    dist[r, x] = d
                elif mode == 1:
                    flags[r, x] = d > thresholds[a]
                else:
                    flags[r, x] = d <= thresholds[a]
    return dist, flags


def distance_within_labels(labels, seeds, edges_are_seeds):
    """Distance (cells) from every labelled cell to the nearest seed of its own label.

    Distances are measured along an L-shaped way through the cell's label: a
    straight run down (or up) its column, then along its row, both within
    runs of cells of that label. For the two uses below that is the exact
    Euclidean answer:

    * ``edges_are_seeds`` and no ``seeds``: the distance to the nearest cell
      of another label (or no label, or beyond the grid), exactly as
      :func:`distance_to_false` of each label's mask, for every label at once;
    * ``seeds`` that are the centres of discs lying inside their label (an
      opening's eroded cells): the distance to the nearest centre, exact
      wherever it is within the centre's disc, since the L-shaped way from a
      cell to a centre that covers it never leaves the disc.

    Parameters
    ----------
    labels : ndarray of int32, shape (H, W)
        Labels ``>= 0``; cells below 0 belong to none (their distance is 0).
    seeds : ndarray of bool, shape (H, W)
        Cells at distance 0.
    edges_are_seeds : bool
        Whether the cells just outside a label's runs count as seeds.

    Returns
    -------
    ndarray of float64, shape (H, W)
        ``inf`` where a label holds no seed (and its edges are none).
    """
    return _within_labels(labels, seeds, edges_are_seeds, np.zeros(1), 0)[0]


def compare_within_labels(labels, seeds, edges_are_seeds, thresholds, above):
    """Whether each labelled cell's :func:`distance_within_labels` is above its label's threshold.

    ``distance > thresholds[label]`` with ``above``, ``distance <= thresholds[label]``
    without; False off the labels. The same as comparing the distances, without
    holding them (8 bytes a cell).
    """
    return _within_labels(labels, seeds, edges_are_seeds,
                          np.ascontiguousarray(thresholds, dtype=np.float64), 1 if above else 2)[1]



@njit(cache=True, nogil=True)
def label_pieces(labels):
    """8-connected pieces of equal label: each cell's piece (1..n) and the count.

    Cells below 0 belong to no piece (0). Pieces are numbered in the raster
    order of their first cell; found as :func:`components` finds them, over
    the rows' runs of one label.
    """
    return _numbered_pieces(labels, 0)


@njit(cache=True, parallel=True, nogil=True)
def pieces_touching(pieces, n_pieces, labels, marked):
    """Which pieces (1..n_pieces, of :func:`label_pieces`) of ``marked`` cells touch an
    unmarked cell of their own label (8-neighbours); index 0 is False.
    """
    height, width = labels.shape
    touching = np.zeros(n_pieces + 1, dtype=np.bool_)
    for row in prange(height):
        r = np.int64(row)
        for c in range(width):
            piece = pieces[r, c]
            if piece != 0 and not touching[piece] and _beside_own_label(labels, marked, False,
                                                                        r, c):
                touching[piece] = True  # the same value from any thread
    return touching


@njit(cache=True, nogil=True)
def _beside_own_label(labels, mask, wanted, r, c):
    # Whether an 8-neighbour of (r, c) with its label has ``mask`` equal to ``wanted``.
    height, width = labels.shape
    own = labels[r, c]
    for dr in range(-1, 2):
        for dc in range(-1, 2):
            rr = r + dr
            cc = c + dc
            if (0 <= rr < height and 0 <= cc < width and mask[rr, cc] == wanted
                    and labels[rr, cc] == own):
                return True
    return False


@njit(cache=True, nogil=True)
def mouth_cells(pieces, asked, labels, body):
    """The piece (of :func:`label_pieces`) of every cell of an ``asked`` piece that has an
    8-neighbour in ``body`` with its own label, -1 elsewhere: where each piece opens onto its
    label's body.
    """
    height, width = labels.shape
    out = np.full((height, width), -1, dtype=np.int32)
    for r in range(height):
        for c in range(width):
            piece = pieces[r, c]
            if piece != 0 and asked[piece] and _beside_own_label(labels, body, True, r, c):
                out[r, c] = piece
    return out


@njit(cache=True, nogil=True)
def pieces_per_label(pieces, n_pieces, labels, n_labels):
    """How many pieces (1..n_pieces, of :func:`label_pieces` of ``labels``) each label
    1..n_labels has; index 0 is unused.
    """
    label_of = np.zeros(n_pieces + 1, dtype=np.int64)
    height, width = labels.shape
    for r in range(height):
        for c in range(width):
            if pieces[r, c] > 0:
                label_of[pieces[r, c]] = labels[r, c]
    counts = np.zeros(n_labels + 1, dtype=np.int64)
    for k in range(1, n_pieces + 1):
        counts[label_of[k]] += 1
    return counts


@njit(cache=True, nogil=True)
def row_extents(labels):
    """The first and last column of every label (>= 0) on every row it occupies.

    Returns
    -------
    start : ndarray of int64, shape (n_labels + 1,)
        Label ``k``'s rows are entries ``start[k]:start[k + 1]``, rows ascending.
    rows, first, last : ndarray of int64
    """
    height, width = labels.shape
    n_labels = 0
    for r in range(height):
        for c in range(width):
            if labels[r, c] + 1 > n_labels:
                n_labels = labels[r, c] + 1
    seen = np.full(n_labels, -1, dtype=np.int64)  # the last row each label was seen on
    count = np.zeros(n_labels + 1, dtype=np.int64)
    for r in range(height):
        for c in range(width):
            a = labels[r, c]
            if a >= 0 and seen[a] != r:
                seen[a] = r
                count[a + 1] += 1
    start = np.cumsum(count)
    total = start[n_labels]
    rows = np.empty(total, dtype=np.int64)
    first = np.empty(total, dtype=np.int64)
    last = np.empty(total, dtype=np.int64)
    slot = np.full(n_labels, -1, dtype=np.int64)
    fill = start[:-1].copy()
    seen[:] = -1
    for r in range(height):
        for c in range(width):
            a = labels[r, c]
            if a < 0:
                continue
            if seen[a] != r:
                seen[a] = r
                slot[a] = fill[a]
                fill[a] += 1
                rows[slot[a]] = r
                first[slot[a]] = c
            last[slot[a]] = c
    return start, rows, first, last


@njit(cache=True, nogil=True)
def nearest_cells(labels, usable, target_rows, target_cols, wanted):
    """For each wanted label (1..n), its usable cell nearest a target point (lowest index among equals).

    Parameters
    ----------
    labels : ndarray of int32, shape (H, W)
    usable : ndarray of bool, shape (H, W)
    target_rows, target_cols : ndarray of float64, shape (n,)
        Label ``k``'s target point at ``k - 1``.
    wanted : ndarray of bool, shape (n,)

    Returns
    -------
    ndarray of int64, shape (n,)
        Flat index of the cell, -1 where a wanted label has no usable cell
        (and for the labels not wanted).
    """
    height, width = labels.shape
    n = wanted.shape[0]
    best = np.full(n, -1, dtype=np.int64)
    best_d = np.full(n, np.inf)
    for r in range(height):
        for c in range(width):
            k = labels[r, c]
            if k < 1 or k > n or not wanted[k - 1] or not usable[r, c]:
                continue
            d = (r - target_rows[k - 1]) ** 2 + (c - target_cols[k - 1]) ** 2
            if d < best_d[k - 1]:
                best_d[k - 1] = d
                best[k - 1] = r * width + c
    return best


@njit(cache=True, parallel=True, nogil=True)
def pool_blocks(mask, factor):
    """Blocks of ``factor`` x ``factor`` cells: whether each holds a True cell, and the share of them.

    Cells beyond the grid (where its size is not a multiple of ``factor``)
    count as True. One pass, where numpy's reductions over a 4-D view of the
    blocks take several.

    Returns
    -------
    any : ndarray of bool, shape (ceil(H / factor), ceil(W / factor))
    fraction : ndarray of float64, same shape
    """
    height, width = mask.shape
    rows = (height + factor - 1) // factor
    cols = (width + factor - 1) // factor
    any_true = np.zeros((rows, cols), dtype=np.bool_)
    fraction = np.zeros((rows, cols))
    per_block = factor * factor
    for br in prange(rows):
        for bc in range(cols):
            count = 0
            for r in range(br * factor, br * factor + factor):
                for c in range(bc * factor, bc * factor + factor):
                    if r >= height or c >= width or mask[r, c]:
                        count += 1
            any_true[br, bc] = count > 0
            fraction[br, bc] = count / per_block
    return any_true, fraction


@njit(cache=True, nogil=True)
def disc_dilation(mask, offsets):
    """Cells within a disc (``offsets``, k x 2) of a True cell: the dilation, from the True cells.

    The cost is the True cells times the disc, so it suits a sparse mask
    (the borders between regions) and a small disc better than a distance
    transform of the whole grid does.
    """
    height, width = mask.shape
    out = np.zeros((height, width), dtype=np.bool_)
    for r in range(height):
        for c in range(width):
            if not mask[r, c]:
                continue
            for k in range(offsets.shape[0]):
                rr = r + offsets[k, 0]
                cc = c + offsets[k, 1]
                if 0 <= rr < height and 0 <= cc < width:
                    out[rr, cc] = True
    return out


@njit(cache=True, nogil=True)
def disc_opening(mask, offsets):
    """Morphological opening of ``mask`` by a disc (``offsets``, k x 2), cells beyond the grid False.

    Erosion and dilation scan the disc around the True cells only, so a
    sparse mask costs its own cells times the disc.
    """
    height, width = mask.shape
    eroded = np.zeros((height, width), dtype=np.bool_)
    for r in range(height):
        for c in range(width):
            if not mask[r, c]:
                continue
            inside = True
            for k in range(offsets.shape[0]):
                rr = r + offsets[k, 0]
                cc = c + offsets[k, 1]
                if rr < 0 or rr >= height or cc < 0 or cc >= width or not mask[rr, cc]:
                    inside = False
                    break
            eroded[r, c] = inside
    out = np.zeros((height, width), dtype=np.bool_)
    for r in range(height):
        for c in range(width):
            if not eroded[r, c]:
                continue
            for k in range(offsets.shape[0]):
                out[r + offsets[k, 0], c + offsets[k, 1]] = True
    return out


@njit(cache=True, nogil=True)
def largest_piece_of_each_label(labels):
    """Cells in the largest 8-connected piece of their label (labels above 0; ties: the first piece).

    The pieces are the rows' runs of one label joined as :func:`components`
    joins runs of a mask, each piece's size the sum of its runs: ten times
    faster than a breadth-first walk over the cells on a 16 Mpx map.
    """
    height, width = labels.shape
    row_first, start, stop, label = _runs(labels, 1)
    parent = _joined_runs(row_first, start, stop, label)
    n_runs = row_first[height]
    size = np.zeros(n_runs, dtype=np.int64)
    n_labels = 0
    for k in range(n_runs):
        size[find_root(parent, k)] += stop[k] - start[k]
        n_labels = max(n_labels, label[k])
    best = np.full(n_labels + 1, -1, dtype=np.int64)  # the label's largest piece, by its root
    best_size = np.zeros(n_labels + 1, dtype=np.int64)
    for k in range(n_runs):  # roots in raster order of their pieces' first cells: ties go first
        if parent[k] == k and size[k] > best_size[label[k]]:
            best_size[label[k]] = size[k]
            best[label[k]] = k
    keep = np.zeros((height, width), dtype=np.bool_)
    for r in range(height):
        for k in range(row_first[r], row_first[r + 1]):
            if find_root(parent, k) == best[label[k]]:
                for c in range(start[k], stop[k]):
                    keep[r, c] = True
    return keep


@njit(cache=True, parallel=True, nogil=True)
def upsample_labels(coarse, factor, height, width, keep):
    """Each coarse cell's label on its ``factor`` x ``factor`` map cells, -1 where ``keep`` is False.

    Parameters
    ----------
    coarse : ndarray of int32, shape (Hc, Wc)
    factor : int
    height, width : int
        The map's shape (at most ``factor`` times the coarse grid's).
    keep : ndarray of bool, shape (height, width)
    """
    out = np.empty((height, width), dtype=np.int32)
    for r in prange(height):
        cr = r // factor
        for c in range(width):
            out[r, c] = coarse[cr, c // factor] if keep[r, c] else -1
    return out


@njit(cache=True, nogil=True)
def large_pieces(mask, min_cells):
    """Cells of ``mask`` in 8-connected pieces of at least ``min_cells`` cells."""
    height, width = mask.shape
    n = height * width
    flat = mask.ravel()
    seen = np.zeros(n, dtype=np.bool_)
    keep = np.zeros(n, dtype=np.bool_)
    queue = np.empty(n, dtype=np.int32)
    for start in range(n):
        if not flat[start] or seen[start]:
            continue
        seen[start] = True
        queue[0] = start
        head = 0
        tail = 1
        while head < tail:
            i = queue[head]
            head += 1
            r = i // width
            c = i - r * width
            for dr in range(-1, 2):
                for dc in range(-1, 2):
                    rr = r + dr
                    cc = c + dc
                    if 0 <= rr < height and 0 <= cc < width:
                        j = rr * width + cc
                        if flat[j] and not seen[j]:
                            seen[j] = True
                            queue[tail] = j
                            tail += 1
        if tail >= min_cells:
            for k in range(tail):
                keep[queue[k]] = True
    return keep.reshape(height, width)


@njit(cache=True, nogil=True)
def _runs(labels, lowest):
    # The rows' runs of one label of at least ``lowest`` (of True cells, for a mask and 1):
    # where each row's runs start in the lists (height + 1 entries), and each run's first
    # column, end (exclusive) and label.
    height, width = labels.shape
    row_first = np.zeros(height + 1, dtype=np.int64)
    for r in range(height):
        count = 0
        previous = 0
        for c in range(width):
            a = np.int64(labels[r, c]) - lowest + 1
            if a > 0 and a != previous:
                count += 1
            previous = a if a > 0 else 0
        row_first[r + 1] = row_first[r] + count
    n_runs = row_first[height]
    start = np.empty(n_runs, dtype=np.int32)
    stop = np.empty(n_runs, dtype=np.int32)
    label = np.empty(n_runs, dtype=np.int64)
    for r in range(height):
        k = row_first[r]
        previous = 0
        for c in range(width):
            a = np.int64(labels[r, c]) - lowest + 1
            if a > 0 and a != previous:
                if previous > 0:
                    stop[k] = c
                    k += 1
                start[k] = c
                label[k] = a
            elif a <= 0 and previous > 0:
                stop[k] = c
                k += 1
            previous = a if a > 0 else 0
        if previous > 0:
            stop[k] = width
    return row_first, start, stop, label


@njit(cache=True, nogil=True)
def _joined_runs(row_first, start, stop, label):
    # A union-find over the runs: a run joins the runs of its label in the row above that it
    # touches (8-neighbours reach one column past either end). Each set's root is its first
    # run, so roots come in raster order of their first cell.
    height = row_first.shape[0] - 1
    parent = np.arange(row_first[height], dtype=np.int32)
    for r in range(1, height):
        above = row_first[r - 1]
        above_end = row_first[r]
        for k in range(row_first[r], row_first[r + 1]):
            while above < above_end and stop[above] < start[k]:
                above += 1
            other = above
            while other < above_end and start[other] <= stop[k]:
                if label[other] == label[k]:
                    a = find_root(parent, k)
                    b = find_root(parent, other)
                    if a != b:
                        parent[max(a, b)] = min(a, b)
                other += 1
    return parent


@njit(cache=True, nogil=True)
def _numbered_pieces(labels, lowest):
    # The 8-connected pieces of one label of at least ``lowest``: each cell's piece, 1, 2, ...
    # in raster order of the pieces' first cells (0 for none), and their number.
    height, width = labels.shape
    row_first, start, stop, label = _runs(labels, lowest)
    parent = _joined_runs(row_first, start, stop, label)
    n_runs = row_first[height]
    number = np.empty(n_runs, dtype=np.int32)
    count = 0
    for k in range(n_runs):
        root = find_root(parent, k)
        if root == k:
            count += 1
            number[k] = count
        else:
            number[k] = number[root]
    pieces = np.zeros((height, width), dtype=np.int32)
    for r in range(height):
        for k in range(row_first[r], row_first[r + 1]):
            value = number[k]
            for c in range(start[k], stop[k]):
                pieces[r, c] = value
    return pieces, count


@njit(cache=True, nogil=True)
def components(mask):
    """The 8-connected components of the True cells: 1, 2, ... in raster
    order of their first cell, 0 on the other cells.

    The same labels as ``scipy.ndimage.label`` with a full 3 x 3 structure.
    A union-find over the rows' runs of True cells rather than over cells
    (:func:`_joined_runs`), so the work between the two passes over the image
    is in runs, which on a map are far fewer than cells.
    Not parallel: the planner calls it on the outputs' thread while the next
    map's kernels run (:func:`segmap.pipeline.segment_maps`).
    """
    return _numbered_pieces(mask, 1)[0]


def gaussian_weights(sigma, truncate):
    """The normalised 1-D Gaussian of ``scipy.ndimage.gaussian_filter``: radius int(truncate sigma + 0.5)."""
    radius = int(truncate * float(sigma) + 0.5)
    x = np.arange(-radius, radius + 1)
    weights = np.exp(-0.5 / (float(sigma) * float(sigma)) * x ** 2)
    return weights / weights.sum()


@njit(cache=True, parallel=True, nogil=True)
def _smooth_columns(values, weights, cval):
    # Along axis 0; the symmetric filter's sum in the order scipy.ndimage's
    # correlate1d takes it (the centre, then the pairs from the outermost in). Each output
    # row adds whole input rows, where a walk down each column would read one number of
    # every cache line it loads (ten times the time on a large map).
    height, width = values.shape
    radius = (weights.shape[0] - 1) // 2
    out = np.empty((height, width))
    for r in prange(height):
        for c in range(width):
            out[r, c] = values[r, c] * weights[radius]
        for j in range(radius, 0, -1):
            weight = weights[radius - j]
            for c in range(width):
                below = values[r - j, c] if r - j >= 0 else cval
                above = values[r + j, c] if r + j < height else cval
                out[r, c] += (below + above) * weight
    return out


@njit(cache=True, parallel=True, nogil=True)
def _smooth_rows(values, weights, cval):
    # Along axis 1, in the same order of sums, one offset at a time along the row.
    height, width = values.shape
    radius = (weights.shape[0] - 1) // 2
    out = np.empty((height, width))
    for r in prange(height):
        for c in range(width):
            out[r, c] = values[r, c] * weights[radius]
        for j in range(radius, 0, -1):
            weight = weights[radius - j]
            for c in range(width):
                left = values[r, c - j] if c - j >= 0 else cval
                right = values[r, c + j] if c + j < width else cval
                out[r, c] += (left + right) * weight
    return out


def gaussian_smooth(values, sigma, truncate, cval):
    """``scipy.ndimage.gaussian_filter(values, sigma, mode="constant", cval=cval, truncate=truncate)``.

    The same weights, the same order of sums and so the same numbers, in
    two parallel kernels; it spares every segmentation the import of
    scipy.ndimage (0.35 s of each `segmap` process).
    """
    weights = gaussian_weights(sigma, truncate)
    values = np.ascontiguousarray(values, dtype=np.float64)
    return _smooth_rows(_smooth_columns(values, weights, float(cval)), weights, float(cval))


def _edge_padded(values, radius, axis):
    # The array with its first and last rows (axis 0) or columns (axis 1) repeated ``radius``
    # times: what scipy.ndimage's mode "nearest" reads beyond the edge.
    widths = [(0, 0), (0, 0)]
    widths[axis] = (radius, radius)
    return np.pad(values, widths, mode="edge")


def gaussian_smooth_nearest(values, sigma, truncate=4.0):
    """``scipy.ndimage.gaussian_filter(values, sigma, mode="nearest", truncate=truncate)`` of a
    float32 image, as float32.

    As scipy.ndimage does: each axis in turn (rows of the first pass rounded to
    float32 before the second), sums in float64 in its order, the edge values
    repeated beyond the edge.
    """
    weights = gaussian_weights(sigma, truncate)
    radius = (weights.shape[0] - 1) // 2
    values = np.asarray(values, dtype=np.float32)
    height, width = values.shape
    padded = _edge_padded(values, radius, 0).astype(np.float64)
    columns = _smooth_columns(padded, weights, 0.0)[radius:radius + height].astype(np.float32)
    padded = _edge_padded(columns, radius, 1).astype(np.float64)
    return _smooth_rows(padded, weights, 0.0)[:, radius:radius + width].astype(np.float32)


def sobel_nearest(values, axis):
    """``scipy.ndimage.sobel(values, axis, mode="nearest")`` of a float32 image, as float32: the
    difference of the two neighbours along ``axis``, then the 1-2-1 smoothing across it."""
    values = np.asarray(values, dtype=np.float32)
    if axis == 1:
        return sobel_nearest(values.T, 0).T
    padded = _edge_padded(values, 1, 0).astype(np.float64)
    difference = (padded[2:] - padded[:-2]).astype(np.float32)
    padded = _edge_padded(difference, 1, 1).astype(np.float64)
    return (padded[:, 1:-1] * 2.0 + (padded[:, :-2] + padded[:, 2:])).astype(np.float32)


@njit(cache=True, nogil=True)
def monotone_chain(xs, ys):
    """Indices of the convex hull's corners of points sorted by (x, y), counter-clockwise.

    Andrew's monotone chain; points on an edge are left out, so three or
    more collinear points give two corners (and no area).
    """
    n = xs.shape[0]
    hull = np.empty(2 * n, dtype=np.int64)
    k = 0
    for i in range(n):  # lower hull
        while k >= 2 and ((xs[hull[k - 1]] - xs[hull[k - 2]]) * (ys[i] - ys[hull[k - 2]])
                          - (ys[hull[k - 1]] - ys[hull[k - 2]]) * (xs[i] - xs[hull[k - 2]])) <= 0:
            k -= 1
        hull[k] = i
        k += 1
    lower = k + 1
    for i in range(n - 2, -1, -1):  # upper hull
        while k >= lower and ((xs[hull[k - 1]] - xs[hull[k - 2]]) * (ys[i] - ys[hull[k - 2]])
                              - (ys[hull[k - 1]] - ys[hull[k - 2]]) * (xs[i] - xs[hull[k - 2]])) <= 0:
            k -= 1
        hull[k] = i
        k += 1
    return hull[:k - 1]


@njit(cache=True, nogil=True)
def count_labels(labels, n_labels, where):
    """How many cells carry each label 0..n_labels-1 (negative labels none), among ``where``'s.

    ``np.bincount`` of a full-size label image first turns it into 8-byte
    indices, a full-size temporary; this counts in place. ``where`` of shape
    (0, 0) counts every cell.
    """
    counts = np.zeros(n_labels, dtype=np.int64)
    flat = labels.ravel()
    every = where.size == 0
    mask = where.ravel()
    for i in range(flat.shape[0]):
        k = flat[i]
        if 0 <= k < n_labels and (every or mask[i]):
            counts[k] += 1
    return counts


@njit(cache=True, nogil=True)
def free_and_near_counts(labels, n_labels, free, near, limit):
    """Per label 0..n_labels-1, its ``free`` cells and those of them with a ``near`` cell at most
    ``limit`` cells away (between cell centres, as :func:`distance_to_false` measures, which
    counts the space beyond the grid's edge as such a cell too).

    Along each row the distance to the nearest ``near`` cell (up to the limit)
    first, then, for each cell, the rows within the limit above and below:
    linear in the grid for a given limit, with two bytes per cell of scratch
    instead of a full distance image.
    """
    height, width = labels.shape
    free_counts = np.zeros(n_labels, dtype=np.int64)
    near_counts = np.zeros(n_labels, dtype=np.int64)
    reach = int(limit)
    far = reach + 1
    # Along each row: how far the nearest near cell is, capped beyond the reach.
    along = np.empty((height, width), dtype=np.int16)
    for r in range(height):
        last = -1  # beyond the edge
        for c in range(width):
            if near[r, c]:
                last = c
            along[r, c] = min(c - last, far)
        last = width
        for c in range(width - 1, -1, -1):
            if near[r, c]:
                last = c
            along[r, c] = min(along[r, c], min(last - c, far))
    limit_sq = limit * limit
    best = np.empty(width, dtype=np.int64)
    for r in range(height):
        for c in range(width):
            best[c] = far * far + far * far
        for dr in range(-reach, reach + 1):
            rr = r + dr
            if rr < -1 or rr > height:
                continue
            if rr == -1 or rr == height:  # the row beyond the edge
                for c in range(width):
                    if dr * dr < best[c]:
                        best[c] = dr * dr
                continue
            for c in range(width):
                d = along[rr, c]
                if d <= reach:
                    value = d * d + dr * dr
                    if value < best[c]:
                        best[c] = value
        for c in range(width):
            k = labels[r, c]
            if 0 <= k < n_labels and free[r, c]:
                free_counts[k] += 1
                if best[c] <= limit_sq:
                    near_counts[k] += 1
    return free_counts, near_counts


@njit(cache=True, parallel=True, nogil=True)
def lookup(table, labels, fill):
    """``table[labels]``, and ``fill`` where a label is negative, without an index temporary.

    Fancy indexing by a full-size int32 image first copies it into 8-byte
    indices; this reads it as it is.
    """
    height, width = labels.shape
    out = np.empty((height, width), dtype=table.dtype)
    for r in prange(height):
        for c in range(width):
            k = labels[r, c]
            out[r, c] = table[k] if k >= 0 else fill
    return out
