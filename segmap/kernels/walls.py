"""Numba kernels of the wall lines: runs of wall faces along a direction, and the openings between them.

A direction ``(d_r, d_c)`` (a unit vector in (row, col)) and its normal
``(n_r, n_c) = (d_c, -d_r)`` lay a rotated raster over the map: line ``rho``
(an integer offset along the normal) and step ``t`` along the direction name
the map cell nearest to ``t * d + rho * n``. For the direction of the rows
(``d = (0, 1)``) the lines are the map's rows and the steps its columns. A
line is *thick*: it looks ``band`` cells to either side of itself, so the face
of a scanned wall that strays a cell or two is still one line.
"""

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _cell(rho, t, d_r, d_c, height, width):
    # The map cell at step t of line rho, or -1 outside the map.
    r = int(np.floor(t * d_r + rho * d_c + 0.5))
    c = int(np.floor(t * d_c - rho * d_r + 0.5))
    if r < 0 or r >= height or c < 0 or c >= width:
        return -1
    return r * width + c


@njit(cache=True)
def _hit(mask, rho, t, d_r, d_c, band):
    # Whether the thick line rho holds a True cell of mask at step t.
    height, width = mask.shape
    for j in range(-band, band + 1):
        cell = _cell(rho + j, t, d_r, d_c, height, width)
        if cell >= 0 and mask.flat[cell]:
            return True
    return False


@njit(cache=True)
def _state(obstacle, rho, t, d_r, d_c, band):
    # 1 if the thick line holds an obstacle at step t, 0 if it is free there,
    # -1 if it lies wholly outside the map.
    height, width = obstacle.shape
    inside = False
    for j in range(-band, band + 1):
        cell = _cell(rho + j, t, d_r, d_c, height, width)
        if cell >= 0:
            inside = True
            if obstacle.flat[cell]:
                return 1
    return 0 if inside else -1


@njit(cache=True)
def _line_runs(faces, rho, t0, lo, hi, d_r, d_c, band, max_gap, min_length,
               starts, stops, hits, exact, offset, write):
    # Runs of face hits along one line, between steps t0 + lo and t0 + hi - 1,
    # whose holes are at most max_gap steps and whose length is at least
    # min_length steps; returns their count.
    count = 0
    start = -1
    last = -1
    seen = 0
    centred = 0
    for k in range(lo, hi + 1):
        hit = k < hi and _hit(faces, rho, t0 + k, d_r, d_c, band)
        if not hit and k < hi:
            continue
        if start >= 0 and (k == hi or k - last - 1 > max_gap):
            if last - start + 1 >= min_length:
                if write:
                    starts[offset + count] = t0 + start
                    stops[offset + count] = t0 + last
                    hits[offset + count] = seen
                    exact[offset + count] = centred
                count += 1
            start = -1
        if k == hi:
            break
        if start < 0:
            start = k
            seen = 0
            centred = 0
        last = k
        seen += 1
        if _hit(faces, rho, t0 + k, d_r, d_c, 0):
            centred += 1
    return count


@njit(cache=True, parallel=True)
def face_runs(faces, d_r, d_c, rho0, n_rho, t0, lo, hi, band, max_gap, min_length):
    """Runs of wall-face cells along every line of one direction.

    Parameters
    ----------
    faces : ndarray of bool, shape (H, W)
        Wall-face cells facing along the direction.
    d_r, d_c : float
        The direction, a unit vector in (row, col).
    rho0, n_rho : int
        First line and number of lines covering the map.
    t0 : int
        First step covering the map.
    lo, hi : ndarray of int64, shape (n_rho,)
        Steps ``t0 + lo[i]`` to ``t0 + hi[i] - 1`` of line ``rho0 + i`` are
        looked at (where its thick line may meet a face cell; none if
        ``lo[i] >= hi[i]``), so lines far from every wall cost nothing.
    band : int
        Cells each line looks to either side of itself.
    max_gap : int
        Longest hole (steps without a face cell) inside one run.
    min_length : int
        Shortest run kept, in steps.

    Returns
    -------
    lines, starts, stops, hits, exact : ndarray of int64
        One entry per run, sorted by line then start: its line (``rho``), its
        first and last step, the number of steps whose thick line holds a
        face cell, and the number whose centre cell is one.
    """
    counts = np.zeros(n_rho, dtype=np.int64)
    empty = np.zeros(0, dtype=np.int64)
    for i in prange(n_rho):
        if lo[i] < hi[i]:
            counts[i] = _line_runs(faces, rho0 + i, t0, lo[i], hi[i], d_r, d_c, band, max_gap,
                                   min_length, empty, empty, empty, empty, 0, False)
    offsets = np.zeros(n_rho + 1, dtype=np.int64)
    for i in range(n_rho):
        offsets[i + 1] = offsets[i] + counts[i]
    total = offsets[n_rho]
    lines = np.empty(total, dtype=np.int64)
    starts = np.empty(total, dtype=np.int64)
    stops = np.empty(total, dtype=np.int64)
    hits = np.empty(total, dtype=np.int64)
    exact = np.empty(total, dtype=np.int64)
    for i in prange(n_rho):
        if lo[i] < hi[i]:
            _line_runs(faces, rho0 + i, t0, lo[i], hi[i], d_r, d_c, band, max_gap, min_length,
                       starts, stops, hits, exact, offsets[i], True)
        for k in range(offsets[i], offsets[i + 1]):
            lines[k] = rho0 + i
    return lines, starts, stops, hits, exact


@njit(cache=True, parallel=True)
def strongest_runs(lines, starts, stops, hits, exact, reach):
    """Which runs are the strongest of the runs beside them (non-maximum suppression).

    A face seen by a thick line is seen by its neighbours too, so each wall
    face gives runs on several lines next to each other; the one holding the
    most face cells is kept, of equals the one whose centre cells hold most
    (the line through the face rather than beside it). Two runs are beside
    each other when their lines are at most ``reach`` apart and they overlap
    along the direction by more than half the shorter one. Remaining ties go
    to the lower line, then the earlier start.

    Parameters
    ----------
    lines, starts, stops, hits, exact : ndarray of int64
        Runs sorted by line then start (:func:`face_runs`).
    reach : int

    Returns
    -------
    ndarray of bool
    """
    n = lines.shape[0]
    keep = np.ones(n, dtype=np.bool_)
    if n == 0:
        return keep
    first_line = lines[0]
    n_lines = lines[n - 1] - first_line + 1
    # The runs of each line, from the sort: the spatial index of the comparisons.
    first = np.zeros(n_lines + 1, dtype=np.int64)
    for k in range(n):
        first[lines[k] - first_line + 1] += 1
    for i in range(n_lines):
        first[i + 1] += first[i]
    for k in prange(n):
        line = lines[k] - first_line
        length = stops[k] - starts[k] + 1
        for other_line in range(max(line - reach, 0), min(line + reach, n_lines - 1) + 1):
            for q in range(first[other_line], first[other_line + 1]):
                if q == k or starts[q] > stops[k]:
                    continue
                overlap = min(stops[q], stops[k]) - max(starts[q], starts[k]) + 1
                shorter = min(length, stops[q] - starts[q] + 1)
                if 2 * overlap <= shorter:
                    continue
                if hits[q] != hits[k]:
                    stronger = hits[q] > hits[k]
                elif exact[q] != exact[k]:
                    stronger = exact[q] > exact[k]
                else:
                    stronger = lines[q] < lines[k] or (lines[q] == lines[k] and starts[q] < starts[k])
                if stronger:
                    keep[k] = False
                    break
            if not keep[k]:
                break
    return keep


@njit(cache=True)
def _crossed(obstacle, rho, t, d_r, d_c, reach):
    # Whether obstacle cells lie reach lines to both sides of line rho at step t:
    # a wall crossing the line there, rather than one ending on it.
    height, width = obstacle.shape
    before = _cell(rho - reach, t, d_r, d_c, height, width)
    after = _cell(rho + reach, t, d_r, d_c, height, width)
    return before >= 0 and after >= 0 and obstacle.flat[before] and obstacle.flat[after]


@njit(cache=True)
def _first_stretch(obstacle, rho, t, step, t0, n_t, d_r, d_c, band, max_opening, skip):
    # From step t on (moving by step = +1 or -1), past at most skip obstacle
    # steps (the end of the wall itself), the free stretch up to the next
    # obstacle: whether there is one of at most max_opening steps that ends
    # at an obstacle inside the map, its first and its last step.
    while skip >= 0 and 0 <= t - t0 < n_t and _state(obstacle, rho, t, d_r, d_c, band) == 1:
        t += step
        skip -= 1
    first = t
    free = 0
    while 0 <= t - t0 < n_t:
        state = _state(obstacle, rho, t, d_r, d_c, band)
        if state < 0:
            return False, first, t
        if state == 1:
            return free > 0, first, t - step
        free += 1
        if free > max_opening:
            return False, first, t
        t += step
    return False, first, t


@njit(cache=True)
def line_openings(obstacle, d_r, d_c, rho0, n_rho, t0, n_t, lines, starts, stops,
                  band, side, max_opening, skip):
    """The openings of the wall lines of one direction.

    From the end of every run the line is followed forward across free
    stretches of at most ``max_opening`` steps and the obstacles between them
    that end on the line (door jambs, the ends of cubicle walls), until
    another run of the same line (within ``band`` lines) begins: each free
    stretch passed is an *opening* (kind 0) of the line. A line that instead
    runs into a wider free stretch, into a wall that crosses it (obstacle
    ``side`` lines beyond it on both sides: the line has left the room it
    bounds) or off the map has no openings there. Besides, the free stretch
    from either end of a run to the first obstacle on its line, if at most
    ``max_opening`` long, is an *extension* (kind 1): the line continued to
    the next wall, as a room's boundary is drawn from a jamb to the wall
    opposite.

    Parameters
    ----------
    obstacle : ndarray of bool, shape (H, W)
    d_r, d_c, rho0, n_rho, t0, n_t, band
        As for :func:`face_runs`.
    lines, starts, stops : ndarray of int64
        The kept runs, sorted by line then start.
    side : int
        How far beside the thick line (cells past ``band``) a crossing wall is looked for.
    max_opening : int
        Longest free stretch across which a line continues, in steps.
    skip : int
        Obstacle steps an extension may pass at a run's end before its free
        stretch (the rest of the wall's end beyond its face).

    Returns
    -------
    ndarray of int64, shape (n, 4)
        ``line, first step, last step, kind`` of each opening and extension.
    """
    # Steps of each line covered by a run, widened by band lines: where a walk
    # has reached the line's continuation.
    covered = np.zeros((n_rho, n_t), dtype=np.bool_)
    for k in range(lines.shape[0]):
        for j in range(-band, band + 1):
            i = lines[k] - rho0 + j
            if 0 <= i < n_rho:
                for t in range(starts[k], stops[k] + 1):
                    covered[i, t - t0] = True
    found = []
    stretches = np.empty((n_t, 2), dtype=np.int64)
    for k in range(lines.shape[0]):
        rho = lines[k]
        i = rho - rho0
        for step in (-1, 1):
            begin = starts[k] - 1 if step < 0 else stops[k] + 1
            ok, first, end = _first_stretch(obstacle, rho, begin, step, t0, n_t, d_r, d_c, band,
                                            max_opening, skip)
            if ok:
                found.append((rho, min(first, end), max(first, end), 1))
        t = stops[k] + 1
        # Leave the run itself first: the thick line may still see its face.
        while t - t0 < n_t and covered[i, t - t0]:
            t += 1
        n_stretches = 0
        free = 0
        reached = False
        while t - t0 < n_t:
            if covered[i, t - t0]:
                reached = True
                break
            state = _state(obstacle, rho, t, d_r, d_c, band)
            if state < 0:
                break
            if state == 0:
                free += 1
                if free > max_opening:
                    break
                if free == 1:
                    stretches[n_stretches, 0] = t
                    n_stretches += 1
                stretches[n_stretches - 1, 1] = t
            else:
                if _crossed(obstacle, rho, t, d_r, d_c, band + side):
                    break
                free = 0
            t += 1
        if reached:
            for p in range(n_stretches):
                found.append((rho, stretches[p, 0], stretches[p, 1], 0))
    result = np.empty((len(found), 4), dtype=np.int64)
    for p in range(len(found)):
        result[p, 0] = found[p][0]
        result[p, 1] = found[p][1]
        result[p, 2] = found[p][2]
        result[p, 3] = found[p][3]
    return result


@njit(cache=True)
def paint_pieces(pieces, d_r, d_c, out):
    """Set True the cells of each piece ``(line, first, last, ...)`` of one direction in ``out``."""
    height, width = out.shape
    for p in range(pieces.shape[0]):
        for t in range(pieces[p, 1], pieces[p, 2] + 1):
            cell = _cell(pieces[p, 0], t, d_r, d_c, height, width)
            if cell >= 0:
                out.flat[cell] = True


@njit(cache=True)
def piece_sides(labels, pieces, d_r, d_c, reach):
    """Cells of each label on either side of each piece, within ``reach`` lines of it.

    The window of a piece spans its steps and ``reach`` lines to either side
    (the piece's own line excluded).

    Parameters
    ----------
    labels : ndarray of int32, shape (H, W)
        Labels >= 0 are counted.
    pieces : ndarray of int64, shape (n, >= 3)
        ``line, first step, last step`` of each piece of one direction.
    d_r, d_c : float
    reach : int

    Returns
    -------
    ndarray of int64, shape (m, 3)
        ``piece, label, side`` (0 before the line, 1 beyond), one row per cell counted.
    """
    height, width = labels.shape
    total = 0
    for p in range(pieces.shape[0]):
        total += (pieces[p, 2] - pieces[p, 1] + 1) * 2 * reach
    out = np.empty((total, 3), dtype=np.int64)
    n = 0
    for p in range(pieces.shape[0]):
        for t in range(pieces[p, 1], pieces[p, 2] + 1):
            for j in range(1, reach + 1):
                for sign in (-1, 1):
                    cell = _cell(pieces[p, 0] + sign * j, t, d_r, d_c, height, width)
                    if cell >= 0 and labels.flat[cell] >= 0:
                        out[n, 0] = p
                        out[n, 1] = labels.flat[cell]
                        out[n, 2] = 0 if sign < 0 else 1
                        n += 1
    return out[:n]


@njit(cache=True)
def snap_to_pieces(labels, pieces, d_r, d_c, reach, before, after):
    """Move the border between two labels onto a wall-line piece (in place).

    In the window of each piece (its steps, ``reach`` lines to either side),
    cells of label ``after[p]`` before the line take label ``before[p]``
    and cells of ``before[p]`` beyond it take ``after[p]``; the line's own
    cells keep theirs. Pieces with ``before[p] < 0`` are skipped.

    Returns
    -------
    int
        Number of cells relabelled.
    """
    height, width = labels.shape
    moved = 0
    for p in range(pieces.shape[0]):
        a = before[p]
        b = after[p]
        if a < 0 or b < 0:
            continue
        for t in range(pieces[p, 1], pieces[p, 2] + 1):
            for j in range(1, reach + 1):
                for sign in (-1, 1):
                    cell = _cell(pieces[p, 0] + sign * j, t, d_r, d_c, height, width)
                    if cell < 0:
                        continue
                    value = labels.flat[cell]
                    if sign < 0 and value == b:
                        labels.flat[cell] = a
                        moved += 1
                    elif sign > 0 and value == a:
                        labels.flat[cell] = b
                        moved += 1
    return moved


@njit(cache=True, nogil=True)
def _obstacle_at(obstacle, r, c):
    # Beyond the map's edge counts as obstacle: nothing there is free.
    height, width = obstacle.shape
    if 0 <= r < height and 0 <= c < width:
        return obstacle[r, c]
    return True


@njit(cache=True, nogil=True)
def _on_wall(obstacle, q_r, q_c, n_r, n_c):
    # Whether the point (q_r, q_c) of a ray along a wall is on it: on an obstacle cell or on
    # the cell beside it across the ray (normal (n_r, n_c)). A wall off the grid is a
    # staircase of cells, and the ray along it passes a cell beside each step.
    return (_obstacle_at(obstacle, int(np.floor(q_r + 0.5)), int(np.floor(q_c + 0.5)))
            or _obstacle_at(obstacle, int(np.floor(q_r + n_r + 0.5)),
                            int(np.floor(q_c + n_c + 0.5)))
            or _obstacle_at(obstacle, int(np.floor(q_r - n_r + 0.5)),
                            int(np.floor(q_c - n_c + 0.5))))


@njit(cache=True, nogil=True)
def _saddle(cell, distance, width):
    # A border's saddle (flat index, -1 for none) as (found, row, col, clearance); not found
    # also where its distance knows no obstacle (a caller's distance without edges).
    if cell < 0:
        return False, 0, 0, 0.0
    r, c = cell // width, cell % width
    clearance = distance[r, c]
    return np.isfinite(clearance), r, c, clearance


@njit(cache=True, nogil=True)
def _wall_end(obstacle, p_r, p_c, u_r, u_c, length, side, start=0):
    # Whether the obstacle at (p_r, p_c) is the end of a thin wall that runs on away from the
    # opening along (u_r, u_c): an obstacle at every step up to ``length`` (or a cell beside
    # it), with free cells ``side`` to either side of it from step ``start`` on (a wall's face
    # running across the line has none; a partition's T has its stubs first; a start beyond
    # ``length`` asks only that the wall runs on).
    n_r, n_c = -u_c, u_r
    for t in range(int(np.ceil(length)) + 1):
        q_r, q_c = p_r + t * u_r, p_c + t * u_c
        if not _on_wall(obstacle, q_r, q_c, n_r, n_c):
            return False
        if t < start:
            continue
        for sign in (-1.0, 1.0):
            if _obstacle_at(obstacle, int(np.floor(q_r + sign * side * n_r + 0.5)),
                            int(np.floor(q_c + sign * side * n_c + 0.5))):
                return False
    return True


@njit(cache=True, nogil=True)
def _nearest_on_ring(obstacle, r, c, radius, samples, away_r=0.0, away_c=0.0):
    # The obstacle cell nearest to (r, c) among ``samples`` points of the ring of ``radius``
    # around it, as an offset; with (away_r, away_c), only among the points on the side of
    # the ring opposite that offset. Returns (found, d_r, d_c).
    best = 1e300
    b_r, b_c = 0.0, 0.0
    for i in range(samples):
        angle = 2.0 * np.pi * i / samples
        i_r = int(np.floor(r + radius * np.sin(angle) + 0.5))
        i_c = int(np.floor(c + radius * np.cos(angle) + 0.5))
        d_r, d_c = float(i_r - r), float(i_c - c)
        gap = d_r * d_r + d_c * d_c
        if (gap == 0 or gap >= best or (away_r != 0.0 or away_c != 0.0)
                and d_r * away_r + d_c * away_c >= 0 or not _obstacle_at(obstacle, i_r, i_c)):
            continue
        best, b_r, b_c = gap, d_r, d_c
    return best < 1e300, b_r, b_c


#: Directions tried for a wall's axis (over half a turn: 2.8 degrees apart).
_AXES = 64
#: How far a scan across an opening strays to either side per step (tan of 10 degrees): the
#: axis of a wall's end a few tenths of a metre long, off the grid, is known to a few degrees
#: only, and the test of both ends along the opening itself (:func:`_wall_end`) is what holds
#: them in line. With 3 degrees the scan passed beside the far end of a 4 m gap in a wall
#: turned 7 degrees.
_CONE = 0.18


@njit(cache=True, nogil=True)
def _run(obstacle, r, c, u_r, u_c, reach, beside=False):
    # How many steps along (u_r, u_c) from (r, c) stay on obstacle cells, up to ``reach``.
    # With ``beside`` a step may pass a cell beside the obstacle (:func:`_on_wall`), so that a
    # ray along a wall off the grid follows it rather than leaving it at its first step.
    for t in range(1, reach + 1):
        q_r, q_c = r + t * u_r, c + t * u_c
        if beside:
            on = _on_wall(obstacle, q_r, q_c, -u_c, u_r)
        else:
            on = _obstacle_at(obstacle, int(np.floor(q_r + 0.5)), int(np.floor(q_c + 0.5)))
        if not on:
            return t - 1
    return reach


@njit(cache=True, nogil=True)
def _axis_through(obstacle, r, c, reach, beside):
    # The middle of the directions (of _AXES) in which the obstacle runs farthest through
    # (r, c), both ways together: a wall a few cells thick holds lines tilted a little as long
    # as one along it, all of them, where it meets another wall behind its end. With
    # ``beside`` a ray may pass a cell beside a step of a staircase (:func:`_run`): from
    # the cell a step leaves sticking out of a wall off the grid a strict ray leaves the wall
    # at once in every direction (a 0.5 m stub turned 7 degrees gave an axis 40 degrees off),
    # but beside a short stub on a thick wall the tolerant rays also run on into the thick wall.
    totals = np.empty(_AXES, dtype=np.int64)
    for i in range(_AXES):
        angle = np.pi * i / _AXES
        u_r, u_c = np.sin(angle), np.cos(angle)
        totals[i] = (_run(obstacle, r, c, u_r, u_c, reach, beside)
                     + _run(obstacle, r, c, -u_r, -u_c, reach, beside))
    best = totals.max()
    # Doubled angles average directions without a seam at half a turn.
    s, k = 0.0, 0.0
    for i in range(_AXES):
        if totals[i] == best:
            s += np.sin(2.0 * np.pi * i / _AXES)
            k += np.cos(2.0 * np.pi * i / _AXES)
    angle = 0.5 * np.arctan2(s, k)
    return np.sin(angle), np.cos(angle)


@njit(cache=True, nogil=True)
def _end_along(obstacle, r, c, u_r, u_c, reach):
    # The nearer of the two places along the axis (u_r, u_c) through (r, c) where the obstacle
    # stops. Returns (found, end_r, end_c, u_r, u_c), u pointing out of the wall's end; not
    # found where it runs on both ways beyond ``reach`` (a face, not a wall's end).
    ahead = _run(obstacle, r, c, u_r, u_c, reach)
    behind = _run(obstacle, r, c, -u_r, -u_c, reach)
    if ahead > behind:
        ahead, u_r, u_c = behind, -u_r, -u_c
    if ahead >= reach:
        return False, 0.0, 0.0, 0.0, 0.0
    return True, r + ahead * u_r, c + ahead * u_c, u_r, u_c


@njit(cache=True, nogil=True)
def _wall_tips(obstacle, r, c, reach, beside):
    # The end of the wall through the obstacle cell (r, c) and the wall's axis there, two ways.
    # Seen from a cell at the edge of a wall's thickness the tied directions lean to the far
    # side; seen from the middle of the wall's end they lie evenly about its axis, unless the
    # wall meets another behind its end, whose side the rays then lean to. So: a first axis and
    # end from (r, c), then the axis and end from the middle of the wall's width at that end.
    # ``beside``: rays that may pass beside a staircase's step (:func:`_axis_through`).
    # Returns (found, first, found, second), each (tip_r, tip_c, u_r, u_c), u pointing from the
    # wall out of its end.
    u_r, u_c = _axis_through(obstacle, r, c, reach, beside)
    first = _end_along(obstacle, r, c, u_r, u_c, reach)
    if not first[0]:
        return False, (0.0, 0.0, 0.0, 0.0), False, (0.0, 0.0, 0.0, 0.0)
    _, t_r, t_c, u_r, u_c = first
    n_r, n_c = -u_c, u_r
    shift = 0.5 * (_run(obstacle, t_r, t_c, n_r, n_c, reach)
                   - _run(obstacle, t_r, t_c, -n_r, -n_c, reach))
    m_r, m_c = t_r + shift * n_r, t_c + shift * n_c
    v_r, v_c = _axis_through(obstacle, m_r, m_c, reach, beside)
    second = _end_along(obstacle, m_r, m_c, v_r, v_c, reach)
    return (True, (t_r, t_c, u_r, u_c), second[0],
            (second[1], second[2], second[3], second[4]))


@njit(cache=True, nogil=True)
def _across(obstacle, r, c, u_r, u_c, max_steps):
    # The first obstacle cell beyond (r, c) along (u_r, u_c), within a cone of _CONE on either
    # side (a wall's direction is known to a degree or two). Returns (found, q_r, q_c).
    n_r, n_c = -u_c, u_r
    for t in range(1, max_steps + 1):
        spread = int(t * _CONE)
        for k in range(spread + 1):
            for sign in (1.0, -1.0):
                q_r = int(np.floor(r + t * u_r + sign * k * n_r + 0.5))
                q_c = int(np.floor(c + t * u_c + sign * k * n_c + 0.5))
                if _obstacle_at(obstacle, q_r, q_c):
                    return True, float(q_r), float(q_c)
                if k == 0:
                    break
    return False, 0.0, 0.0


@njit(cache=True, nogil=True)
def _label_at(labels, r, c):
    height, width = labels.shape
    i_r, i_c = int(np.floor(r + 0.5)), int(np.floor(c + 0.5))
    if 0 <= i_r < height and 0 <= i_c < width:
        return labels[i_r, i_c]
    return -1


@njit(cache=True, nogil=True)
def _segment_gap(p_r, p_c, a_r, a_c, b_r, b_c):
    # Distance from the point p to the segment from a to b.
    d_r, d_c = b_r - a_r, b_c - a_c
    span = d_r * d_r + d_c * d_c
    t = 0.0 if span == 0 else min(1.0, max(0.0, ((p_r - a_r) * d_r + (p_c - a_c) * d_c) / span))
    return np.hypot(p_r - a_r - t * d_r, p_c - a_c - t * d_c)


@njit(cache=True, nogil=True)
def _opening_parts(obstacle, labels, r, c, clearance, tip, length, side, pair, opening):
    # Whether the opening from the wall's end ``tip`` (tip_r, tip_c, u_r, u_c) across to the
    # next obstacle along the wall's line lies between two wall ends in line, within the
    # saddle's (r, c) clearance of it, and parts the basins of ``pair``; if so its two ends
    # go into ``opening`` (end_r, end_c, end_r, end_c).
    t_r, t_c, u_r, u_c = tip
    found, q_r, q_c = _across(obstacle, t_r, t_c, u_r, u_c, int(np.ceil(2.5 * clearance)) + 6)
    if not found:
        return False
    d_r, d_c = q_r - t_r, q_c - t_c
    span = np.hypot(d_r, d_c)
    if span < clearance or _segment_gap(r, c, t_r, t_c, q_r, q_c) > clearance:
        return False
    d_r, d_c = d_r / span, d_c / span
    if not (_wall_end(obstacle, q_r, q_c, d_r, d_c, length, side)
            and _wall_end(obstacle, t_r, t_c, -d_r, -d_c, length, side)):
        return False
    m_r, m_c = (t_r + q_r) / 2, (t_c + q_c) / 2
    half = span / 2
    one = _label_at(labels, m_r - half * d_c, m_c + half * d_r)
    other = _label_at(labels, m_r + half * d_c, m_c - half * d_r)
    if not ((one == pair[0] and other == pair[1]) or (one == pair[1] and other == pair[0])):
        return False
    opening[0], opening[1], opening[2], opening[3] = t_r, t_c, q_r, q_c
    return True


@njit(cache=True, parallel=True, nogil=True)
def between_wall_ends(obstacle, distance, labels, pairs, cells, length, side):
    """Which borders lie across an opening between two wall ends in line: the jambs of an opening.

    For each border (its saddle's flat index in ``cells``, -1 for none; its two basins in
    ``pairs``, their labels in ``labels``) the obstacle nearest to the saddle is found on the
    ring just beyond its clearance (``distance``, cells), and the end of the wall it belongs
    to (:func:`_wall_tips`: the wall's axis from that obstacle, and again from the middle of
    the wall's end, since either may lean where walls meet, each with rays that stay on
    obstacle cells and with rays that may pass a staircase's steps, since a wall off the grid
    is one); from that end the opening is crossed near the wall's line to the next obstacle
    (:func:`_across`, within 10 degrees of it). The
    border lies across an opening between wall ends when both are ends of thin walls that run
    on in line with the opening, away from it (:func:`_wall_end`, ``length`` and ``side`` in
    cells), the saddle lies within its clearance of the opening, and the opening separates the
    two basins: half its width to either side of its middle lies one basin and the other. A
    border across such an opening is a room boundary, however wide (a wall with a wide gap, a
    bay open onto a corridor along most of its front); a cut across a corridor (walls' faces
    run across the line), a corner (one end), a door in the corridor's side wall beside a cut
    (the door does not separate the corridor's two pieces) are not.

    Returns
    -------
    between : ndarray of bool, shape (len(cells),)
    openings : ndarray of float64, shape (len(cells), 4)
        Where a border lies between wall ends, the ends of its opening (row, col, row, col,
        in cells); NaN elsewhere.
    """
    width = obstacle.shape[1]
    out = np.zeros(cells.shape[0], dtype=np.bool_)
    openings = np.full((cells.shape[0], 4), np.nan)
    reach = int(np.ceil(2.5 * length))
    for k in prange(cells.shape[0]):
        ok, r, c, clearance = _saddle(cells[k], distance, width)
        if not ok:
            continue  # no obstacle anywhere to end a wall (a caller's distance without edges)
        radius = clearance + 1.5
        samples = max(16, int(np.ceil(4.0 * np.pi * radius)))
        found, a_r, a_c = _nearest_on_ring(obstacle, r, c, radius, samples)
        if not found:
            continue
        # Four views of the wall's end: from the obstacle found and from the middle of the
        # wall's end, with strict rays and with rays that may pass a staircase's steps. Along
        # the grid they are often the same: each is asked once.
        tried = np.full((4, 4), np.nan)
        n_tried = 0
        for beside in (False, True):
            found, first, again, second = _wall_tips(obstacle, r + a_r, c + a_c, reach, beside)
            for view, tip in ((found, first), (found and again, second)):
                if out[k] or not view or _among(tried, n_tried, tip):
                    continue
                tried[n_tried, 0], tried[n_tried, 1] = tip[0], tip[1]
                tried[n_tried, 2], tried[n_tried, 3] = tip[2], tip[3]
                n_tried += 1
                out[k] = _opening_parts(obstacle, labels, r, c, clearance, tip, length, side,
                                        pairs[k], openings[k])
    return out, openings


@njit(cache=True, nogil=True)
def _among(tried, count, tip):
    for i in range(count):
        if (tried[i, 0] == tip[0] and tried[i, 1] == tip[1] and tried[i, 2] == tip[2]
                and tried[i, 3] == tip[3]):
            return True
    return False


@njit(cache=True, nogil=True)
def _box_around(t_r, t_c, q_r, q_c, reach, height, width):
    # The rows and columns (first and last, inclusive) of the grid within ``reach`` cells of the
    # box of the segment from (t_r, t_c) to (q_r, q_c).
    return (max(0, int(np.floor(min(t_r, q_r))) - reach),
            min(height - 1, int(np.ceil(max(t_r, q_r))) + reach),
            max(0, int(np.floor(min(t_c, q_c))) - reach),
            min(width - 1, int(np.ceil(max(t_c, q_c))) + reach))


@njit(cache=True, nogil=True)
def borders_onto_openings(labels, region, pairs, openings):
    """Move the border between two regions kept apart at an opening onto the opening (in place).

    The mean-shift puts the border between a room and the space it opens onto where the two
    basins meet, which need not be the opening between the wall ends: a corridor's basin
    reaches half a metre into a bay open along most of its front. For each opening (``pairs``
    of basins, their ``openings`` as from :func:`between_wall_ends`), the cells in the square
    on the opening (its width long, half its width to either side) that the region of the
    other side's basin holds go to this side's basin. ``region``: the region (root basin) of
    each basin, -1 for none; ``labels``: basin labels, -1 for none.

    Returns
    -------
    int
        Number of cells moved.
    """
    height, width = labels.shape
    moved = 0
    for k in range(pairs.shape[0]):
        a, b = pairs[k, 0], pairs[k, 1]
        t_r, t_c, q_r, q_c = openings[k, 0], openings[k, 1], openings[k, 2], openings[k, 3]
        span = np.hypot(q_r - t_r, q_c - t_c)
        if not span > 0 or region[a] < 0 or region[b] < 0 or region[a] == region[b]:
            continue
        d_r, d_c = (q_r - t_r) / span, (q_c - t_c) / span
        n_r, n_c = -d_c, d_r
        half = span / 2
        probe = _label_at(labels, (t_r + q_r) / 2 + half * n_r, (t_c + q_c) / 2 + half * n_c)
        if probe < 0:
            continue
        if region[probe] == region[a]:
            ahead, behind = a, b  # a's side is along +n
        elif region[probe] == region[b]:
            ahead, behind = b, a
        else:
            continue
        reach = int(np.ceil(half)) + 1  # the square's cells lie within this of its ends
        low_r, high_r, low_c, high_c = _box_around(t_r, t_c, q_r, q_c, reach, height, width)
        for i in range(low_r, high_r + 1):
            for j in range(low_c, high_c + 1):
                label = labels[i, j]
                if label < 0:
                    continue
                along = (i - t_r) * d_r + (j - t_c) * d_c
                across = (i - t_r) * n_r + (j - t_c) * n_c
                if along < 0 or along > span or abs(across) < 0.5 or abs(across) > half:
                    continue
                own = ahead if across > 0 else behind
                stray = behind if across > 0 else ahead
                if region[label] == region[stray]:
                    labels[i, j] = own
                    moved += 1
    return moved


@njit(cache=True, nogil=True)
def _front_partner(obstacle, t_r, t_c, u_r, u_c, d_r, d_c, length, side, max_span):
    # From the tip (t_r, t_c) of a partition (a thin wall that ends there, pointing out along
    # (u_r, u_c)), across the free space along (d_r, d_c) to the next obstacle: whether that is a
    # wall that runs back parallel to the partition for ``length`` (the next partition, or the
    # row's side wall), and whether it ends near the line too (a partition's tip). Returns
    # (kind, q_r, q_c): kind 0 for none, 1 for a side wall, 2 for a tip.
    # Out of the partition's own width first, from a cell and a half behind its tip, where the
    # partition surely is.
    thick = int(np.ceil(2 * side))
    b_r, b_c = t_r - 1.5 * u_r, t_c - 1.5 * u_c
    s = 0
    while s <= thick and _obstacle_at(obstacle, int(np.floor(b_r + s * d_r + 0.5)),
                                      int(np.floor(b_c + s * d_c + 0.5))):
        s += 1
    if s == 0 or s > thick:
        return 0, 0.0, 0.0
    found, q_r, q_c = _across(obstacle, b_r + s * d_r, b_c + s * d_c, d_r, d_c, max_span)
    if not found:
        return 0, 0.0, 0.0
    for o in range(thick + 1):
        p_r, p_c = q_r + o * d_r, q_c + o * d_c
        if not _obstacle_at(obstacle, int(np.floor(p_r + 0.5)), int(np.floor(p_c + 0.5))):
            continue
        if _wall_end(obstacle, p_r, p_c, -u_r, -u_c, length, side, int(np.ceil(length)) + 1):
            # The front runs at right angles to the partitions, from the tip's line.
            along = (q_r - t_r) * d_r + (q_c - t_c) * d_c
            q_r, q_c = t_r + along * d_r, t_c + along * d_c
            ends = _run(obstacle, p_r, p_c, u_r, u_c, int(np.ceil(side)) + 1) <= side
            return (2 if ends else 1), q_r, q_c
    return 0, 0.0, 0.0


@njit(cache=True, nogil=True)
def _refined_axis(obstacle, t_r, t_c, u_r, u_c, length, reach):
    # A partition's axis, fitted through the middles of its width from a few cells behind its
    # tip to as far back as it runs (up to 2.5 ``length``), where it is thin (at most
    # ``reach`` across: not its T's stubs): the axis found at the tip alone is known to the
    # 2.8 degrees of _AXES, a tilt that a front several metres long shows. Returns the tip on
    # the fitted axis and the axis (t_r, t_c, u_r, u_c).
    n_r, n_c = -u_c, u_r
    count = 0
    s_a, s_b, s_aa, s_ab = 0.0, 0.0, 0.0, 0.0
    for back in range(3, int(np.ceil(2.5 * length)) + 1):
        p_r, p_c = t_r - back * u_r, t_c - back * u_c
        if not _obstacle_at(obstacle, int(np.floor(p_r + 0.5)), int(np.floor(p_c + 0.5))):
            break
        ahead = _run(obstacle, p_r, p_c, n_r, n_c, reach)
        behind = _run(obstacle, p_r, p_c, -n_r, -n_c, reach)
        if ahead + behind + 1 > reach:
            continue
        # along the first axis (a) and across it (b), from the tip
        s_a -= back
        offset = 0.5 * (ahead - behind)
        s_b += offset
        s_aa += back * back
        s_ab -= back * offset
        count += 1
    if count < 3:
        return t_r, t_c, u_r, u_c
    mean_a, mean_b = s_a / count, s_b / count
    spread = s_aa / count - mean_a * mean_a
    if spread <= 0:
        return t_r, t_c, u_r, u_c
    slope = (s_ab / count - mean_a * mean_b) / spread
    at_tip = mean_b - slope * mean_a  # the fitted middle's offset across at the tip
    size = np.hypot(1.0, slope)
    v_r, v_c = (u_r + slope * n_r) / size, (u_c + slope * n_c) / size
    return t_r + at_tip * n_r, t_c + at_tip * n_c, v_r, v_c


@njit(cache=True, nogil=True)
def _faces_an_end(obstacle, t_r, t_c, u_r, u_c, side, max_span):
    # Whether the first obstacle ahead of a wall's tip (along its axis, within max_span) is the
    # end of a wall no wider across the axis than a thin wall (2 ``side``): the other jamb of
    # an opening in the same wall.
    # Past the last cells of its own end first (the tip fitted on a staircase's axis may lie a
    # cell or two short of them).
    thick = int(np.ceil(2 * side))
    s = 0
    while s <= thick and _obstacle_at(obstacle, int(np.floor(t_r + s * u_r + 0.5)),
                                      int(np.floor(t_c + s * u_c + 0.5))):
        s += 1
    ahead, h_r, h_c = _across(obstacle, t_r + s * u_r, t_c + s * u_c, u_r, u_c, max_span)
    if not ahead:
        return False
    n_r, n_c = -u_c, u_r
    p_r, p_c = h_r + u_r, h_c + u_c
    if not _obstacle_at(obstacle, int(np.floor(p_r + 0.5)), int(np.floor(p_c + 0.5))):
        p_r, p_c = h_r, h_c
    across = (_run(obstacle, p_r, p_c, n_r, n_c, thick + 1)
              + _run(obstacle, p_r, p_c, -n_r, -n_c, thick + 1) + 1)
    return across <= thick


@njit(cache=True, nogil=True)
def _tips_at(obstacle, o_r, o_c, length, side, max_span, rows, n_found):
    # The partition tips of the wall through the obstacle point (o_r, o_c), from every view of
    # its end (:func:`_wall_tips`), into ``rows`` (:func:`partition_tips`' rows) from
    # ``n_found`` on while there is room; returns the new count.
    skip = int(np.ceil(side)) + 1
    for beside in (False, True):
        ok, first, again, second = _wall_tips(obstacle, o_r, o_c, int(np.ceil(2.5 * side)),
                                              beside)
        for view, tip in ((ok, first), (ok and again, second)):
            if not view or n_found >= rows.shape[0]:
                continue
            t_r, t_c, u_r, u_c = _refined_axis(obstacle, tip[0], tip[1], tip[2], tip[3],
                                               length, int(np.ceil(2 * side)))
            if not _wall_end(obstacle, t_r, t_c, -u_r, -u_c, length, side, skip):
                continue
            # A door's jamb: the wall goes on across the opening ahead of it, as thin as it is
            # here. A partition faces the space its bay opens onto, and across it a wall that
            # runs across its line.
            if _faces_an_end(obstacle, t_r, t_c, u_r, u_c, side, max_span):
                continue
            row = rows[n_found]
            row[0], row[1], row[2], row[3] = t_r, t_c, u_r, u_c
            n_r, n_c = -u_c, u_r
            for j, sign in ((0, -1.0), (1, 1.0)):
                kind, q_r, q_c = _front_partner(obstacle, t_r, t_c, u_r, u_c, sign * n_r,
                                                sign * n_c, length, side, max_span)
                row[4 + 3 * j], row[5 + 3 * j], row[6 + 3 * j] = kind, q_r, q_c
            n_found += 1
    return n_found


@njit(cache=True, parallel=True, nogil=True)
def partition_tips_at(obstacle, points, length, side, max_span):
    """:func:`partition_tips` from obstacle points (m, 2: row, column) rather than saddles: the
    partitions' tips that a row's fronts reach across to, followed to their own fronts."""
    found_tips = np.full((points.shape[0], 4, 10), np.nan)
    for k in prange(points.shape[0]):
        _tips_at(obstacle, points[k, 0], points[k, 1], length, side, max_span, found_tips[k], 0)
    flat = found_tips.reshape(-1, 10)
    return flat[~np.isnan(flat[:, 0])]


@njit(cache=True, parallel=True, nogil=True)
def partition_tips(obstacle, distance, cells, length, side, max_span):
    """The tips of partitions near the borders' saddles, and what lies across the front from each.

    A row of bays (cubicles, booths, offices without a front wall) open onto a corridor is
    walled off from each other by partitions: thin walls whose ends stand in a line, the row's
    front. For each border (its saddle's flat index in ``cells``, -1 for none) the obstacles
    nearest to the saddle on the ring just beyond its clearance, on either side, are followed
    to the end of the wall they belong to (:func:`_wall_tips`, every view; the axis then fitted
    along the wall, :func:`_refined_axis`); a *partition tip* is such an end of a thin wall
    (free cells ``side`` to either side of it, past a T's stubs) that runs back from it for
    ``length`` (cells), and that does not face the end of a thin wall in line ahead of it
    within ``max_span`` (a door's jamb faces the other jamb: :func:`_faces_an_end`). From the
    tip, the front is crossed to either side, at right angles to the partition, to the next
    obstacle within ``max_span`` (:func:`_front_partner`): a wall that runs back parallel to
    it, either another partition's tip (it ends near the line) or the row's side wall (it
    runs on).

    Returns
    -------
    ndarray of float64, shape (m, 10)
        One row per tip found (repeats included): tip row and column, the partition's
        direction out of its tip (u_r, u_c), then for each side (-n, then +n, with
        n = (-u_c, u_r)) what lies across (0 none, 1 a side wall, 2 a tip) and where (row,
        column).
    """
    width = obstacle.shape[1]
    found_tips = np.full((cells.shape[0], 4, 10), np.nan)
    for k in prange(cells.shape[0]):
        ok, r, c, clearance = _saddle(cells[k], distance, width)
        if not ok:
            continue
        radius = clearance + 1.5
        samples = max(16, int(np.ceil(4.0 * np.pi * radius)))
        found, a_r, a_c = _nearest_on_ring(obstacle, r, c, radius, samples)
        if not found:
            continue
        # The opposite side of the saddle too: across a corridor, the nearest obstacle may be
        # its far wall rather than the partition's tip.
        opposite, b_r, b_c = _nearest_on_ring(obstacle, r, c, radius, samples, a_r, a_c)
        n_found = 0
        for o_r, o_c, valid in ((a_r, a_c, True), (b_r, b_c, opposite)):
            if valid:
                n_found = _tips_at(obstacle, r + o_r, c + o_c, length, side, max_span,
                                   found_tips[k], n_found)
    flat = found_tips.reshape(-1, 10)
    keep = ~np.isnan(flat[:, 0])
    return flat[keep]


@njit(cache=True, parallel=True, nogil=True)
def across_fronts(labels, distance, pairs, cells, fronts, near):
    """Which borders lie across a row's front: between a bay and the space it opens onto.

    ``fronts`` (m, 6): each front's two ends (row, col, row, col) and the partitions'
    direction out of their tips (u_r, u_c), towards the space the bays open onto. A border
    (its saddle's flat index in ``cells``, its basins in ``pairs``) lies across a front when
    its saddle is within its clearance of the front, its foot on the front lies in the front's
    middle half, and there, along the partitions' direction, the nearest basin behind the
    front (within ``near`` cells) is one of the two and the nearest beyond it the other.

    Returns
    -------
    across : ndarray of bool, shape (len(cells),)
    openings : ndarray of float64, shape (len(cells), 4)
        The front's two ends where a border lies across one; NaN elsewhere.
    """
    width = labels.shape[1]
    out = np.zeros(cells.shape[0], dtype=np.bool_)
    openings = np.full((cells.shape[0], 4), np.nan)
    for k in prange(cells.shape[0]):
        ok, r, c, clearance = _saddle(cells[k], distance, width)
        if not ok:
            continue
        for j in range(fronts.shape[0]):
            t_r, t_c, q_r, q_c, u_r, u_c = fronts[j]
            if _segment_gap(r, c, t_r, t_c, q_r, q_c) > clearance:
                continue
            d_r, d_c = q_r - t_r, q_c - t_c
            span = np.hypot(d_r, d_c)
            if span <= 0:
                continue
            # The saddle of a bay's border on its front lies well inside the front; one near a
            # tip is that of a border across the corridor, under a partition.
            along = ((r - t_r) * d_r + (c - t_c) * d_c) / span
            if along < span / 4 or along > 3 * span / 4:
                continue
            f_r, f_c = t_r + along * d_r / span, t_c + along * d_c / span
            # The basins nearest to the front on either side, at the saddle's foot on it.
            back, ahead = -1, -1
            for step in range(1, near + 1):
                if back < 0:
                    back = _label_at(labels, f_r - step * u_r, f_c - step * u_c)
                if ahead < 0:
                    ahead = _label_at(labels, f_r + step * u_r, f_c + step * u_c)
            a, b = pairs[k, 0], pairs[k, 1]
            if (back == a and ahead == b) or (back == b and ahead == a):
                out[k] = True
                openings[k, 0], openings[k, 1] = t_r, t_c
                openings[k, 2], openings[k, 3] = q_r, q_c
                break
    return out, openings


@njit(cache=True, nogil=True)
def cells_beyond_fronts(region, fronts, margin):
    """The cells that a bay's region holds beyond its front: the space the bay opens onto.

    Where a row of bays opens onto a corridor along their whole width, the corridor has no
    clearance maximum of its own and each bay's basin takes the stretch of corridor in front
    of it. For each front (``fronts`` as :func:`across_fronts` takes them, in the grid of
    ``region``), the bay's region is the one found deepest behind the front's middle (up to
    half its width back); its cells beyond the front line, between the lines through the
    front's ends along the partitions (``margin`` cells wider on either side, for the
    partitions' thickness) and no farther from it than its width, are returned.

    Returns
    -------
    ndarray of bool, shape region.shape
    """
    height, width = region.shape
    out = np.zeros((height, width), dtype=np.bool_)
    for j in range(fronts.shape[0]):
        t_r, t_c, q_r, q_c, u_r, u_c = fronts[j]
        d_r, d_c = q_r - t_r, q_c - t_c
        span = np.hypot(d_r, d_c)
        if span <= 0:
            continue
        d_r, d_c = d_r / span, d_c / span
        # The regions that reach deep into the bay (a quarter to half the front's width
        # behind it, at a quarter, half and three quarters along it): a region that only
        # reaches a little way in (the corridor's basin, half a metre into each bay of a row
        # open along 80 % of its front) is the corridor, and keeps its cells.
        bays = np.full(3 * (int(np.ceil(span / 4)) + 2), -1, dtype=np.int64)
        n_bays = 0
        for share in (0.25, 0.5, 0.75):
            m_r, m_c = t_r + share * span * d_r, t_c + share * span * d_c
            for step in range(int(np.ceil(span / 4)), int(np.ceil(span / 2)) + 1):
                label = _label_at(region, m_r - step * u_r, m_c - step * u_c)
                if label >= 0 and n_bays < bays.shape[0]:
                    known = False
                    for i in range(n_bays):
                        known = known or bays[i] == label
                    if not known:
                        bays[n_bays] = label
                        n_bays += 1
        if n_bays == 0:
            continue
        reach = int(np.ceil(span + margin)) + 1
        low_r, high_r, low_c, high_c = _box_around(t_r, t_c, q_r, q_c, reach, height, width)
        for i in range(low_r, high_r + 1):
            for jj in range(low_c, high_c + 1):
                label = region[i, jj]
                if label < 0:
                    continue
                inside = False
                for b in range(n_bays):
                    inside = inside or bays[b] == label
                if not inside:
                    continue
                along = (i - t_r) * d_r + (jj - t_c) * d_c
                ahead = (i - t_r) * u_r + (jj - t_c) * u_c
                if ahead > 0.5 and ahead <= span and -margin <= along <= span + margin:
                    out[i, jj] = True
    return out


@njit(cache=True, nogil=True)
def front_lines(shape, fronts, half_width):
    """The cells within ``half_width`` of a front (``fronts`` as :func:`across_fronts` takes
    them): a line no straight segment between the cells on its two sides passes.

    Returns
    -------
    ndarray of bool, shape ``shape``
    """
    height, width = shape
    out = np.zeros((height, width), dtype=np.bool_)
    reach = int(np.ceil(half_width)) + 1
    for j in range(fronts.shape[0]):
        t_r, t_c, q_r, q_c = fronts[j, 0], fronts[j, 1], fronts[j, 2], fronts[j, 3]
        low_r, high_r, low_c, high_c = _box_around(t_r, t_c, q_r, q_c, reach, height, width)
        for i in range(low_r, high_r + 1):
            for k in range(low_c, high_c + 1):
                if _segment_gap(i, k, t_r, t_c, q_r, q_c) <= half_width:
                    out[i, k] = True
    return out


@njit(cache=True, nogil=True)
def neighbours_within(points, others, near):
    """For each of ``points`` (m, 2), the rows of ``others`` (k, 2) within ``near`` of it: a grid
    of ``near``-sized buckets over ``others``, so the cost is that of the pairs found plus a
    sort, not m times k.

    Returns
    -------
    starts : ndarray of int64, shape (m + 1,)
    found : ndarray of int64
        ``found[starts[i]:starts[i + 1]]`` are point i's neighbours, in increasing order.
    """
    m, k = points.shape[0], others.shape[0]
    starts = np.zeros(m + 1, dtype=np.int64)
    if k == 0 or m == 0:
        return starts, np.zeros(0, dtype=np.int64)
    low_r, low_c = others[:, 0].min(), others[:, 1].min()
    rows = np.floor((others[:, 0] - low_r) / near).astype(np.int64)
    cols = np.floor((others[:, 1] - low_c) / near).astype(np.int64)
    span = cols.max() + 3
    keys = (rows + 1) * span + cols + 1
    order = np.argsort(keys, kind="mergesort")
    sorted_keys = keys[order]
    for write in (False, True):
        found = np.empty(starts[m] if write else 0, dtype=np.int64)
        for i in range(m):
            r = int(np.floor((points[i, 0] - low_r) / near)) + 1
            c = int(np.floor((points[i, 1] - low_c) / near)) + 1
            at = starts[i]
            if write:
                first = at
            count = 0
            for dr in range(-1, 2):
                if r + dr < 0:
                    continue
                for dc in range(-1, 2):
                    if c + dc < 0 or c + dc >= span:
                        continue
                    key = (r + dr) * span + c + dc
                    j = np.searchsorted(sorted_keys, key)
                    while j < k and sorted_keys[j] == key:
                        o = order[j]
                        if np.hypot(points[i, 0] - others[o, 0],
                                    points[i, 1] - others[o, 1]) <= near:
                            if write:
                                found[at] = o
                                at += 1
                            count += 1
                        j += 1
            if write:
                found[first:at] = np.sort(found[first:at])
            else:
                starts[i + 1] = starts[i] + count
    return starts, found


@njit(cache=True, nogil=True)
def first_of_groups(points, directions, near, min_cos):
    """The points that no earlier kept point lies within ``near`` of with a direction within the
    angle of ``min_cos`` of theirs (unit vectors): the first of each group of repeats, in order.

    Returns
    -------
    ndarray of int64
        Indices of the kept points, increasing.
    """
    n = points.shape[0]
    starts, found = neighbours_within(points, points, near)
    kept = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        repeat = False
        for q in range(starts[i], starts[i + 1]):
            j = found[q]
            if j < i and kept[j] and (directions[i, 0] * directions[j, 0]
                                      + directions[i, 1] * directions[j, 1] >= min_cos):
                repeat = True
                break
        kept[i] = not repeat
    return np.flatnonzero(kept)


@njit(cache=True, nogil=True)
def larger_pieces(obstacle, starts, max_cells):
    """Whether the 8-connected piece of obstacle at each start cell (flat indices) has more than
    ``max_cells`` cells or reaches the grid's edge: whether it is the building's, as
    :func:`segmap.fusion.freestanding_furniture` tells a wall from a freestanding piece. Each
    piece is walked only until it has: this looks at no more than ``max_cells`` + 1 of its
    cells.

    Returns
    -------
    ndarray of bool, shape (len(starts),)
    """
    height, width = obstacle.shape
    out = np.zeros(starts.shape[0], dtype=np.bool_)
    seen = np.zeros(height * width, dtype=np.bool_)
    queue = np.empty(max_cells + 9, dtype=np.int64)
    for k in range(starts.shape[0]):
        start = starts[k]
        if not obstacle.flat[start]:
            continue
        seen[start] = True
        queue[0] = start
        head, tail = 0, 1
        edge = False
        while head < tail and tail <= max_cells and not edge:
            i = queue[head]
            head += 1
            r, c = i // width, i % width
            edge = r == 0 or c == 0 or r == height - 1 or c == width - 1
            for dr in range(-1, 2):
                for dc in range(-1, 2):
                    rr, cc = r + dr, c + dc
                    if 0 <= rr < height and 0 <= cc < width:
                        j = rr * width + cc
                        if obstacle[rr, cc] and not seen[j]:
                            seen[j] = True
                            queue[tail] = j
                            tail += 1
        out[k] = edge or tail > max_cells
        for q in range(tail):
            seen[queue[q]] = False
    return out
