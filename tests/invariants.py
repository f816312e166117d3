"""Checks of the method's invariants shared by several test files."""

import numpy as np

from segmap.kernels.meanshift import segment_is_clear


def assert_paths_converge_along_clear_segments(mean_shift, working, every=1):
    """Every ``every``-th labelled working cell reaches its basin's mode by clear straight shifts,
    staying in its basin all the way."""
    width = working.shape[1]
    labelled = np.flatnonzero(mean_shift.basin_of_cell >= 0)
    assert labelled.size > 0
    for cell in labelled[::every]:
        path = mean_shift.convergence_path(cell)
        assert path[-1] == mean_shift.basin_mode[mean_shift.basin_of_cell[cell]]
        for a, b in zip(path[:-1], path[1:]):
            assert segment_is_clear(working.safe, a // width, a % width, b // width, b % width)
        assert all(mean_shift.basin_of_cell[p] == mean_shift.basin_of_cell[cell] for p in path)
