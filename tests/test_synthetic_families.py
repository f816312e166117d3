"""tools/synthetic_families.py, the maps of the scaling benchmark: what each family draws,
that it scales by repeating structure (not by thickening it), and that segmap reads it back."""

import importlib.util

import numpy as np
import pytest
from scipy import ndimage

from conftest import REPO
from segmap.grid import FREE, OCCUPIED, UNKNOWN
from segmap.io import load_map


def _families():
    spec = importlib.util.spec_from_file_location("synthetic_families",
                                                  REPO / "tools" / "synthetic_families.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


families = _families()
NAMES = sorted(families.FAMILIES)
EIGHT = np.ones((3, 3), dtype=bool)


@pytest.mark.parametrize("name", NAMES)
def test_a_family_draws_the_same_map_for_a_seed(name):
    draw = families.FAMILIES[name]
    first = draw(500, seed=3)
    assert first.shape == (500, 500) and first.dtype == np.uint8
    assert set(np.unique(first)) <= {FREE, OCCUPIED, UNKNOWN}
    assert np.array_equal(first, draw(500, seed=3))
    assert (first == FREE).sum() > 0.02 * first.size


@pytest.mark.parametrize("name", sorted(set(NAMES) - {"open_hall"}))
def test_another_seed_draws_another_map(name):
    draw = families.FAMILIES[name]
    assert not np.array_equal(draw(1000, seed=0), draw(1000, seed=1))


@pytest.mark.parametrize("name", NAMES)
def test_a_larger_map_has_no_thicker_walls(name):
    # More rooms, a longer track, more rocks: obstacles stay as thick (the
    # 99th percentile of the depth of obstacle cells, in cells).
    small, large = (families.FAMILIES[name](side) for side in (500, 2000))
    small_depth, large_depth = (np.percentile(ndimage.distance_transform_edt(cells == OCCUPIED)
                                              [cells == OCCUPIED], 99) for cells in (small, large))
    assert large_depth <= small_depth + 1.5


def test_the_mostly_unknown_canvas_keeps_its_building_a_sixteenth_of_the_image():
    for side in (1000, 2000):
        cells = families.mostly_unknown(side)
        known = np.argwhere(cells != UNKNOWN)
        extent = known.max(axis=0) - known.min(axis=0) + 1
        assert np.all(extent == side // 4)
        assert (cells == UNKNOWN).mean() > 0.9


def test_the_room_lattice_has_more_rooms_not_larger_ones():
    counts = []
    for side in (500, 1000):
        cells = families.room_lattice(side)
        closed = cells == FREE
        # Close every door: the rooms fall apart into their own components.
        walls = ndimage.binary_closing(cells == OCCUPIED, np.ones((1, families.DOOR + 4), bool)) | \
            ndimage.binary_closing(cells == OCCUPIED, np.ones((families.DOOR + 4, 1), bool))
        _, count = ndimage.label(closed & ~walls)
        counts.append(count)
    assert counts[1] == pytest.approx(4 * counts[0], rel=0.5)
    assert counts[0] >= 9


def test_the_ring_track_is_a_closed_corridor_around_an_unknown_block():
    cells = families.ring_track(1000)
    labels, count = ndimage.label(cells == FREE, EIGHT)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    inner = [k for k in range(1, count + 1) if k not in border]
    assert len(inner) == 1  # the track: free, closed, reaching no border
    track = labels == inner[0]
    filled = ndimage.binary_fill_holes(track)
    assert (cells[filled & ~track] != FREE).all()  # what it encloses is wall or the block
    assert (cells[filled & ~track] == UNKNOWN).mean() > 0.9
    # 3 m wide: the widest inscribed disc is 1.5 m in radius, give or take a cell.
    radius = ndimage.distance_transform_edt(track).max() * families.RESOLUTION
    assert radius == pytest.approx(1.5, abs=0.1)


def test_the_noisy_scan_has_rays_outside_its_walls_and_salt_inside():
    cells = families.noisy_scan(1000)
    occupied = cells == OCCUPIED
    pieces = ndimage.label(occupied, EIGHT)[0]
    sizes = np.bincount(pieces.ravel())
    sizes[0] = 0
    rows, cols = np.nonzero(pieces == sizes.argmax())  # the walls, all joined
    building = np.zeros_like(occupied)
    building[rows.min():rows.max() + 1, cols.min():cols.max() + 1] = True
    outside_free = (cells == FREE) & ~ndimage.binary_dilation(building, iterations=20)
    assert outside_free.sum() > 500  # the rays
    assert (sizes[1:] <= 2).sum() > 500  # the salt
    ragged = ndimage.distance_transform_edt(occupied)[occupied]
    assert np.percentile(ragged, 99) >= 2 * np.percentile(ragged, 50)


def test_scattered_obstacles_are_many_and_small():
    cells = families.scattered(1000)
    obstacles = ndimage.label(cells == OCCUPIED, EIGHT)[0]
    sizes = np.bincount(obstacles.ravel())[1:]
    assert len(sizes) > 100
    assert np.median(sizes) * families.RESOLUTION ** 2 < 1.0  # m^2


@pytest.mark.parametrize("name", NAMES)
def test_a_written_map_reads_back_cell_for_cell(tmp_path, name):
    cells = families.FAMILIES[name](500)
    yaml = families.write_ros_map(cells, tmp_path, name)
    grid = load_map(yaml)
    assert grid.resolution == families.RESOLUTION
    assert np.array_equal(grid.cells, cells)
