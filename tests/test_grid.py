"""The occupancy grid's frames: ROS conventions for cells, world points and crops.

ROS: image row 0 is the top of the map; ``origin`` is the world pose of the
outer bottom-left corner of the bottom-left pixel; yaw rotates about it.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from segmap.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid


def grid_of(height=4, width=6, resolution=0.5, origin=(0.0, 0.0, 0.0), cells=None):
    if cells is None:
        cells = np.full((height, width), FREE, dtype=np.uint8)
    return OccupancyGrid(cells=cells, resolution=resolution, origin=origin)


def test_bottom_left_cell_centre_is_half_a_cell_from_the_origin():
    grid = grid_of(origin=(10.0, -3.0, 0.0))
    x, y = grid.cell_to_world(3, 0)  # the bottom row is the last image row
    assert (x, y) == (10.25, -2.75)


def test_rows_are_flipped_row_zero_is_the_top():
    grid = grid_of(height=4, width=1, resolution=1.0)
    _, y = grid.cell_to_world(np.arange(4), np.zeros(4))
    assert y.tolist() == [3.5, 2.5, 1.5, 0.5]
    rows, cols = grid.world_to_cell([0.5, 0.5], [3.9, 0.1])
    assert rows.tolist() == [0, 3] and cols.tolist() == [0, 0]


def test_columns_grow_along_x():
    grid = grid_of(resolution=0.1, origin=(1.0, 2.0, 0.0))
    x, _ = grid.cell_to_world(0, np.arange(3))
    assert np.allclose(x, [1.05, 1.15, 1.25])


def test_yaw_rotates_about_the_origin():
    grid = grid_of(height=2, width=2, resolution=1.0, origin=(5.0, 5.0, math.pi / 2))
    # Unrotated, cell (1, 1) is at local (1.5, 0.5); a quarter turn gives (-0.5, 1.5).
    x, y = grid.cell_to_world(1, 1)
    assert np.allclose([x, y], [4.5, 6.5])
    # The origin itself is the outer corner of the bottom-left cell for any yaw.
    x, y = grid.cell_to_world(1 + 0.5, -0.5)
    assert np.allclose([x, y], [5.0, 5.0])


def test_world_to_cell_of_points_outside():
    grid = grid_of()
    rows, cols = grid.world_to_cell([-0.1, 3.1], [0.1, 2.1])
    assert not grid.contains(rows, cols).any()
    assert grid.contains(*grid.world_to_cell(0.1, 0.1))


@settings(max_examples=200, deadline=None)
@given(height=st.integers(1, 50), width=st.integers(1, 50),
       resolution=st.floats(0.01, 2.0),
       ox=st.floats(-1000, 1000), oy=st.floats(-1000, 1000), yaw=st.floats(-math.pi, math.pi),
       data=st.data())
def test_cell_world_cell_round_trip(height, width, resolution, ox, oy, yaw, data):
    grid = grid_of(height, width, resolution, (ox, oy, yaw))
    rows = np.array(data.draw(st.lists(st.integers(0, height - 1), min_size=1, max_size=20)))
    cols = np.array(data.draw(st.lists(st.integers(0, width - 1), min_size=len(rows),
                                       max_size=len(rows))))
    x, y = grid.cell_to_world(rows, cols)
    back_rows, back_cols = grid.world_to_cell(x, y)
    assert back_rows.tolist() == rows.tolist() and back_cols.tolist() == cols.tolist()
    frac_rows, frac_cols = grid.world_to_fractional_cell(x, y)
    assert np.allclose(frac_rows, rows, atol=1e-6) and np.allclose(frac_cols, cols, atol=1e-6)


def test_counts_and_known_bounds():
    cells = np.full((5, 7), UNKNOWN, dtype=np.uint8)
    cells[1:3, 2:6] = FREE
    cells[2, 3] = OCCUPIED
    grid = grid_of(cells=cells)
    assert grid.counts() == {"free": 7, "occupied": 1, "unknown": 27}
    assert grid.known_bounds() == (1, 2, 3, 6)
    assert grid_of(cells=np.full((3, 3), UNKNOWN, dtype=np.uint8)).known_bounds() is None


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0])
def test_crop_keeps_every_cell_where_it_was_in_the_world(yaw):
    cells = np.full((30, 40), UNKNOWN, dtype=np.uint8)
    cells[10:20, 5:25] = FREE
    cells[12, 7] = OCCUPIED
    grid = grid_of(cells=cells, resolution=0.05, origin=(-3.0, 4.0, yaw))
    cropped = grid.crop(margin_cells=2)
    assert cropped.shape == (14, 24) and cropped.window == (8, 3, 30, 40)
    assert cropped.origin[2] == yaw
    rows, cols = np.mgrid[:14, :24]
    x_crop, y_crop = cropped.cell_to_world(rows, cols)
    x_full, y_full = grid.cell_to_world(rows + 8, cols + 3)
    assert np.allclose(x_crop, x_full) and np.allclose(y_crop, y_full)
    assert (cropped.cells == cells[8:22, 3:27]).all()
    assert (cropped.uncrop(cropped.cells, fill=UNKNOWN) == cells).all()


def test_cropping_twice_stays_relative_to_the_original_image():
    cells = np.full((20, 20), UNKNOWN, dtype=np.uint8)
    cells[5:10, 6:12] = FREE
    grid = grid_of(cells=cells)
    twice = grid.crop(3).crop(0)
    assert twice.window == (5, 6, 20, 20) and twice.full_shape == (20, 20)
    assert twice.offset == (5, 6)
    assert np.allclose(twice.cell_to_world(0, 0), grid.cell_to_world(5, 6))
    assert (twice.uncrop(twice.cells, fill=UNKNOWN) == cells).all()


def test_crop_of_an_all_unknown_grid_is_the_grid():
    grid = grid_of(cells=np.full((3, 3), UNKNOWN, dtype=np.uint8))
    assert grid.crop(2) is grid
    assert grid.uncrop(grid.cells) is grid.cells


@pytest.mark.parametrize("resolution", [1e-4, 1e-200, 1001.0, 1e308])
def test_cells_no_map_has_are_refused_before_any_stage(resolution):
    from pathlib import Path

    from segmap.api import segment
    from segmap.errors import SegmapError
    from segmap.io import load_map

    grid = OccupancyGrid(np.zeros((20, 30), dtype=np.uint8), resolution)
    with pytest.raises(SegmapError, match="outside 0.001..1000 m a cell"):
        segment(grid)
    with pytest.raises(SegmapError, match="outside 0.001..1000 m a cell"):
        load_map(Path(__file__), resolution=resolution)


def test_the_ends_of_the_resolution_range_are_maps():
    from segmap.grid import RESOLUTION_RANGE, check_resolution

    for resolution in RESOLUTION_RANGE:
        assert check_resolution(resolution) == resolution


@pytest.mark.parametrize("resolution", [np.complex128(0.05), True, "0.05", None])
def test_a_resolution_that_is_no_real_number_is_refused(resolution):
    from segmap.errors import SegmapError
    from segmap.grid import check_resolution

    with pytest.raises(SegmapError, match="must be a finite number above 0"):
        check_resolution(resolution)
