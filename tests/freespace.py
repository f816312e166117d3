"""Checks that paths lie in free space, shared by the planner's tests.

Geometry as in :mod:`segmap.kernels.paths`: map cell ``(r, c)`` is the closed
square ``[r - 0.5, r + 0.5] x [c - 0.5, c + 0.5]`` and obstacles are open.
"""

import numpy as np


def free_at(passable, rows, cols):
    """Whether points lie in the closed square of some passable cell (obstacles are open)."""
    rows, cols = np.asarray(rows, dtype=float), np.asarray(cols, dtype=float)
    height, width = passable.shape
    free = np.zeros(rows.shape, dtype=bool)
    for dr in (-1e-9, 1e-9):
        for dc in (-1e-9, 1e-9):
            r = np.floor(rows + dr + 0.5).astype(int)
            c = np.floor(cols + dc + 0.5).astype(int)
            inside = (r >= 0) & (r < height) & (c >= 0) & (c < width)
            free |= inside & passable[np.clip(r, 0, height - 1), np.clip(c, 0, width - 1)]
    return free


def assert_path_free(passable, rows, cols, samples_per_cell=20):
    """Every pose free, and every segment free at points sampled densely along it."""
    rows, cols = np.asarray(rows, dtype=float), np.asarray(cols, dtype=float)
    assert free_at(passable, rows, cols).all(), "a pose is in an obstacle"
    if rows.size < 2:
        return
    length = np.hypot(np.diff(rows), np.diff(cols))
    counts = np.maximum(2, (length * samples_per_cell).astype(int) + 2)
    segment = np.repeat(np.arange(rows.size - 1), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    t = (np.arange(segment.size) - first) / (counts[segment] - 1)
    r = rows[segment] + t * (rows[segment + 1] - rows[segment])
    c = cols[segment] + t * (cols[segment + 1] - cols[segment])
    free = free_at(passable, r, c)
    assert free.all(), f"segment {segment[np.argmin(free)]} crosses an obstacle"
