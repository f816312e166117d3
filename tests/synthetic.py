"""Synthetic occupancy grids for the tests: built in code, so nothing is shipped."""

import numpy as np

from segmap.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid


def box(cells, r0, c0, r1, c1, value=OCCUPIED):
    cells[r0:r1, c0:c1] = value
    return cells


def walls_around(cells, thickness=2):
    cells[:thickness, :] = OCCUPIED
    cells[-thickness:, :] = OCCUPIED
    cells[:, :thickness] = OCCUPIED
    cells[:, -thickness:] = OCCUPIED
    return cells


def office(resolution=0.05, wall=3, door=18):
    """An office floor: a corridor with four rooms above and four below, one door each.

    About 24 x 14 m at 0.05 m. Returns the grid.
    """
    height, width = 280, 480
    cells = np.full((height, width), FREE, dtype=np.uint8)
    walls_around(cells, wall)
    corridor_top, corridor_bottom = 120, 160
    box(cells, corridor_top - wall, 0, corridor_top, width)
    box(cells, corridor_bottom, 0, corridor_bottom + wall, width)
    for k in range(1, 4):
        c = k * width // 4
        box(cells, 0, c - wall // 2, corridor_top, c - wall // 2 + wall)
        box(cells, corridor_bottom, c - wall // 2, height, c - wall // 2 + wall)
    for k in range(4):
        centre = k * width // 4 + width // 8
        cells[corridor_top - wall:corridor_top, centre - door // 2:centre + door // 2] = FREE
        cells[corridor_bottom:corridor_bottom + wall, centre - door // 2:centre + door // 2] = FREE
    return OccupancyGrid(cells, resolution, (0.0, 0.0, 0.0), source="synthetic-office")


def two_rooms_thin_wall(resolution=0.05):
    """Two square rooms that only a one-pixel wall separates (no door)."""
    cells = np.full((120, 241), FREE, dtype=np.uint8)
    walls_around(cells, 2)
    cells[:, 120] = OCCUPIED
    return OccupancyGrid(cells, resolution)


def rubble(seed=3, size=300, resolution=0.05, blobs=40):
    """An unstructured area: random round obstacles of varied size, no rooms."""
    rng = np.random.default_rng(seed)
    cells = np.full((size, size), FREE, dtype=np.uint8)
    walls_around(cells, 2)
    rows, cols = np.mgrid[:size, :size]
    for _ in range(blobs):
        r, c = rng.integers(0, size, 2)
        radius = rng.integers(3, 18)
        cells[(rows - r) ** 2 + (cols - c) ** 2 <= radius ** 2] = OCCUPIED
    return OccupancyGrid(cells, resolution)


def salt(grid, fraction, seed=0):
    """``grid`` with ``fraction`` of its free cells turned occupied at random."""
    rng = np.random.default_rng(seed)
    cells = grid.cells.copy()
    free = np.flatnonzero(cells.ravel() == FREE)
    hit = rng.choice(free, size=int(round(fraction * free.size)), replace=False)
    cells.ravel()[hit] = OCCUPIED
    return OccupancyGrid(cells, grid.resolution, grid.origin)


def with_unknown_border(grid, width=20):
    cells = np.pad(grid.cells, width, constant_values=UNKNOWN)
    return OccupancyGrid(cells, grid.resolution, grid.origin)
