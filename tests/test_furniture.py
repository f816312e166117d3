"""Furniture against walls is labelled with its room (segmap.furniture)."""

import numpy as np
import pytest

from segmap import evaluation as ev
from segmap.api import segment
from segmap.furniture import _min_area_rectangle, cells_inside, label_furniture, region_outline
from segmap.grid import FREE, OCCUPIED, OccupancyGrid
from segmap.io import load_map
from segmap.params import Params

from conftest import shared_path
from synthetic import box, walls_around

NO_FURNITURE = Params(labelling="free")
DESK = (slice(6, 22), slice(90, 130))          # 0.8 x 2 m against room A's top wall
CORNER_DESK = (slice(90, 120), slice(6, 30))   # 1.5 x 1.2 m in room A's bottom-left corner


def furnished_rooms():
    """Two rooms over a corridor, one door each, walls 0.3 m thick; desks in room A."""
    cells = np.full((200, 300), FREE, dtype=np.uint8)
    walls_around(cells, 6)
    box(cells, 0, 150, 126, 156)
    box(cells, 120, 0, 126, 300)
    cells[120:126, 60:80] = FREE
    cells[120:126, 210:230] = FREE
    box(cells, DESK[0].start, DESK[1].start, DESK[0].stop, DESK[1].stop)
    box(cells, CORNER_DESK[0].start, CORNER_DESK[1].start, CORNER_DESK[0].stop, CORNER_DESK[1].stop)
    return OccupancyGrid(cells, 0.05)


@pytest.fixture(scope="module")
def furnished():
    grid = furnished_rooms()
    return grid, segment(grid), segment(grid, NO_FURNITURE)


def test_desks_against_walls_take_their_rooms_label(furnished):
    grid, result, _ = furnished
    room = result.labels[60, 60]
    assert room > 0
    for desk in (DESK, CORNER_DESK):
        labelled = result.labels[desk]
        # The opening that drops slivers rounds the pieces' outer corners off.
        assert np.mean(labelled == room) >= 0.95
        assert set(np.unique(labelled)) <= {0, room}


def test_walls_and_doorways_stay_unlabelled(furnished):
    grid, result, _ = furnished
    walls = grid.cells == OCCUPIED
    walls[DESK] = False
    walls[CORNER_DESK] = False
    assert not np.any(result.labels[walls])


def test_free_space_regions_and_their_table_do_not_change(furnished):
    grid, result, plain = furnished
    free = grid.cells != OCCUPIED
    assert np.array_equal(result.labels[free], plain.labels[free])
    assert not np.any(plain.labels[grid.cells == OCCUPIED])
    counted = np.bincount(result.labels.ravel(), minlength=result.n_regions + 1)
    assert [r.n_cells for r in result.regions] == counted[1:].tolist()
    assert [r.basins for r in result.regions] == [r.basins for r in plain.regions]


def test_a_block_the_corridor_runs_round_is_not_furniture():
    cells = np.full((220, 220), FREE, dtype=np.uint8)
    walls_around(cells, 4)
    box(cells, 60, 60, 160, 160)                      # 5 x 5 m: above furniture_max_area
    result = segment(OccupancyGrid(cells, 0.05))
    assert not np.any(result.labels[60:160, 60:160])


def test_a_large_table_in_a_room_is_furniture_but_not_as_clutter():
    cells = np.full((160, 200), FREE, dtype=np.uint8)
    walls_around(cells, 4)
    box(cells, 50, 60, 100, 140)                      # 2.5 x 4 m meeting table: 10 m^2
    grid = OccupancyGrid(cells, 0.05)
    room = segment(grid).labels
    # all but the corners, which the opening that drops slivers rounds off
    assert np.mean(room[50:100, 60:140] == room[20, 20]) >= 0.98
    assert not np.any(segment(grid, NO_FURNITURE).labels[50:100, 60:140])


def test_a_slanted_walls_stair_steps_are_not_claimed():
    # A room cut by a diagonal wall: its outline grazes the wall's stepped edge.
    size = 200
    cells = np.full((size, size), FREE, dtype=np.uint8)
    walls_around(cells, 4)
    rows, cols = np.mgrid[:size, :size]
    cells[rows + cols > 300] = OCCUPIED
    grid = OccupancyGrid(cells, 0.05)
    result = segment(grid)
    assert not np.any(result.labels[grid.cells == OCCUPIED])


def test_a_bent_region_gets_no_outline():
    mask = np.zeros((100, 100), dtype=bool)
    mask[:20, :] = True
    mask[:, :20] = True                               # an L: 36 % of its hull
    assert region_outline(mask, int(mask.sum()), solidity=0.75, rectangularity=0.9) is None
    square = np.ones((40, 40), dtype=bool)
    planes, (r0, r1, c0, c1) = region_outline(square, 1600, solidity=0.75, rectangularity=0.9)
    # The outline of a square is the square: its 1600 cells and no others.
    assert r0 <= 0 and c0 <= 0 and r1 >= 40 and c1 >= 40
    assert cells_inside(planes, r0, r1, c0, c1).sum() == 1600
    assert np.all(cells_inside(planes, 0, 40, 0, 40))


@pytest.mark.parametrize("angle", [0.0, 0.3, 1.1])
def test_min_area_rectangle_of_a_rotated_rectangle_is_itself(angle):
    d = np.array([np.sin(angle), np.cos(angle)])
    n = np.array([np.cos(angle), -np.sin(angle)])
    corners = np.array([0 * d + 0 * n, 30 * d, 30 * d + 12 * n, 12 * n]) + 50.5
    area, planes, found = _min_area_rectangle(corners)
    assert area == pytest.approx(360.0)
    inside = cells_inside(planes, 0, 100, 0, 100)
    assert inside.sum() == pytest.approx(360, rel=0.1)


def test_cells_inside_matches_a_direct_test_of_every_cell():
    rng = np.random.default_rng(5)
    from scipy.spatial import ConvexHull

    for _ in range(5):
        points = rng.uniform(5, 45, size=(12, 2))
        hull = ConvexHull(points)
        rows, cols = np.mgrid[0:50, 0:60]
        direct = np.all(hull.equations[:, 0, None, None] * rows + hull.equations[:, 1, None, None] * cols
                        + hull.equations[:, 2, None, None] <= 1e-9, axis=0)
        assert np.array_equal(cells_inside(hull.equations, 0, 50, 0, 60), direct)


def test_nothing_to_claim_returns_a_copy():
    labels = np.zeros((10, 10), dtype=np.int32)
    labels[2:8, 2:8] = 1
    out = label_furniture(labels, np.zeros_like(labels, dtype=bool), 0.05, passage=0.2,
                          max_area=20.0)
    assert np.array_equal(out, labels) and out is not labels


def test_furnished_benchmark_map_gains_recall_at_kept_precision():
    stem = "office_c"
    furnished_map = shared_path("datasets", "ipa_benchmark", "maps_furnished", f"{stem}.png")
    truth = ev.read_ground_truth(shared_path("datasets", "ipa_benchmark", "ground_truth", f"{stem}.png"))
    grid = load_map(furnished_map, resolution=0.05, free_above=250)
    scores = {}
    for name, params in (("with", Params()), ("without", NO_FURNITURE)):
        labels = segment(grid, params).labels_in_image_frame()
        scores[name] = ev.evaluate_pair(labels, truth)
    # Measured: recall 0.921 -> 0.971, precision 0.994 both ways.
    assert scores["with"]["bormann_recall"] >= scores["without"]["bormann_recall"] + 0.03
    assert scores["with"]["bormann_precision"] >= scores["without"]["bormann_precision"] - 0.005


def test_regions_png_shows_furniture_as_a_darker_shade_of_its_room(furnished):
    from segmap.writers import region_colours, regions_rgb

    grid, result, _ = furnished
    rgb = regions_rgb(result.labels, grid.cells)
    room = result.labels[60, 60]
    colour = region_colours(result.n_regions)[room]
    assert np.array_equal(rgb[60, 60], colour)
    assert np.array_equal(rgb[14, 110], colour // 2)        # on the desk
    assert np.array_equal(rgb[2, 2], [0, 0, 0])             # the wall stays black
