"""The research harnesses in tools/: the border recorder of tools/border_features.py (through
which tools/wall_eval.py runs every policy), the drawn floors of tools/scenes.py and the turned
benchmark of tools/turned.py. They are
run on small synthetic maps here so that a change to the stages they hook into shows."""

import importlib.util
import sys

import numpy as np
import pytest

from conftest import REPO
from segmap import fusion
from segmap.api import segment
from segmap.grid import FREE, OCCUPIED, OccupancyGrid
from segmap.params import resolve_params

import synthetic


def _tool(name):
    sys.path.insert(0, str(REPO / "tools"))
    try:
        spec = importlib.util.spec_from_file_location(name, REPO / "tools" / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(REPO / "tools"))
    return module


border_features = _tool("border_features")
wall_eval = _tool("wall_eval")
scenes = _tool("scenes")
turned = _tool("turned")
redrawn = _tool("redrawn")
PARAMS = resolve_params(REPO / "configs" / "default.yaml")


def test_the_recorded_baseline_segments_as_segment_does():
    # On a floor of rooms with doors no border is a narrowing, the one rule the baseline leaves
    # out, so the harness's baseline policy must give segment()'s own regions.
    grid = synthetic.office()
    labels, rows = border_features.run_map(grid, PARAMS, wall_eval.policy_of("baseline"))
    assert np.array_equal(labels, segment(grid, PARAMS).labels)
    assert rows, "the fusion considered no border"
    for row in rows:
        assert set(border_features.FEATURES) <= set(row)
        assert row["decision"] == row["baseline"]


def test_a_policy_that_never_fuses_keeps_every_basin_apart():
    grid = synthetic.office()
    fused, _ = border_features.run_map(grid, PARAMS, wall_eval.policy_of("baseline"))
    apart, rows = border_features.run_map(grid, PARAMS, lambda row: False)
    assert len(np.unique(apart[apart > 0])) > len(np.unique(fused[fused > 0]))
    assert all(row["decision"] == 0 for row in rows)


@pytest.mark.parametrize("scene", scenes.scenes(), ids=lambda scene: scene.name)
def test_every_free_cell_of_a_drawn_floor_is_in_one_room(scene):
    free = scene.cells == FREE
    assert np.all((scene.rooms > 0) == free)
    assert sorted(np.unique(scene.rooms[free]).tolist()) == list(range(1, scene.n_rooms + 1))


def test_a_drawn_floor_of_separate_rooms_scores_as_the_benchmark_does():
    # Two rooms through a 3 m gap in a 5 m wall: segmap keeps them apart (README's table).
    regions, recall, precision = scenes.score(scenes.wall_gap(3.0), PARAMS)
    assert regions == 2
    assert recall > 0.95 and precision > 0.95


def test_bays_open_along_most_of_their_front_keep_apart_from_the_corridor(monkeypatch):
    # Eight bays open onto a corridor along 80 % of their width: the stubs of their front wall
    # end on either side of each opening (segmap.fusion.WALL_ENDS), so nine rooms as drawn.
    floor = scenes.bays(0.8)
    regions, recall, precision = scenes.score(floor, PARAMS)
    assert regions == floor.n_rooms
    assert precision > 0.95
    # The line through the partitions' tips keeps them apart too (segmap.fusion.BAY_FRONTS);
    # without either rule they join the corridor.
    monkeypatch.setattr(fusion, "WALL_ENDS", False)
    assert scenes.score(floor, PARAMS)[0] == floor.n_rooms
    monkeypatch.setattr(fusion, "BAY_FRONTS", False)
    assert scenes.score(floor, PARAMS)[0] < floor.n_rooms


@pytest.mark.parametrize("open_share", [0.9, 1.0])
def test_bays_open_along_their_whole_front_end_at_the_line_of_their_partitions(monkeypatch,
                                                                               open_share):
    # Open along 90 % or all of their width the corridor has no clearance maximum of its own,
    # and each bay's basin takes the stretch of corridor in front of it: the line through the
    # partitions' tips is where the bays end (segmap.fusion.BAY_FRONTS), nine rooms as drawn.
    floor = scenes.bays(open_share)
    regions, recall, precision = scenes.score(floor, PARAMS)
    assert regions == floor.n_rooms
    assert recall > 0.99 and precision > 0.99
    monkeypatch.setattr(fusion, "BAY_FRONTS", False)
    regions, recall, precision = scenes.score(floor, PARAMS)
    assert regions < floor.n_rooms and precision < 0.7


@pytest.mark.parametrize("degrees", [7, 17, 30])
def test_bays_open_along_their_whole_front_end_at_their_partitions_off_the_grid(degrees):
    # Turned, the partitions' ends are staircases that few saddles lead to: each tip is found
    # from its neighbour across the front too, and beyond the fronts the fronts are walls for
    # the fusion, so the stretches of corridor join as one corridor, not with the bays.
    floor = scenes.turned(scenes.bays(1.0), degrees)
    regions, recall, precision = scenes.score(floor, PARAMS)
    assert abs(regions - floor.n_rooms) <= 1
    assert precision > 0.98 and recall > 0.9


@pytest.mark.parametrize("degrees", [7, 17])
def test_wall_ends_keep_rooms_apart_on_a_floor_turned_off_the_grid(degrees):
    # A map's walls seldom run along its rows: the 4 m gap in a 5 m wall and the bays open along
    # 80 % of their front, turned. The gap's ends are 0.5 m stubs whose staircase a strict ray
    # leaves at once (segmap.kernels.walls._run with beside), and whose axis is known to a few
    # degrees only, so the scan across the gap looks within 10 degrees of it (_CONE).
    regions, recall, precision = scenes.score(scenes.turned(scenes.wall_gap(4.0), degrees), PARAMS)
    assert regions == 2
    assert recall > 0.95 and precision > 0.95
    if degrees == 7:
        floor = scenes.turned(scenes.bays(0.8), degrees)
        regions, recall, precision = scenes.score(floor, PARAMS)
        assert regions == floor.n_rooms
        assert precision > 0.95


def test_a_gap_of_nine_tenths_of_a_wall_keeps_its_two_rooms():
    # 4.5 m of a 5 m wall open: the wall's ends are 0.25 m stubs on the outer walls, whose rays
    # tilt the first estimate of their axis (segmap.kernels.walls._wall_tips).
    regions, recall, precision = scenes.score(scenes.wall_gap(4.5), PARAMS)
    assert regions == 2
    assert recall > 0.95 and precision > 0.95


@pytest.mark.parametrize("degrees", [7, 17, 45])
def test_a_turned_ground_truth_keeps_its_rooms_apart(degrees):
    # Two rooms apart by a one-pixel line, as the benchmark draws them: turned as an image the
    # line's diagonal steps would join them (8-connected), turned as rooms they stay two.
    from scipy import ndimage
    from segmap.evaluation import ground_truth_rooms
    gt = np.zeros((120, 200), dtype=np.uint8)
    gt[10:110, 10:190] = 255
    gt[10:110, 100] = 0
    assert ground_truth_rooms(gt).max() == 2
    as_image = ndimage.rotate(gt, degrees, order=0, mode="constant", cval=0)
    rooms = ground_truth_rooms(turned.turned_truth(gt, degrees))
    assert rooms.max() == 2
    # Each turned room keeps nearly all its pixels.
    sizes = np.bincount(rooms.ravel())[1:]
    assert sizes.min() > 0.95 * 90 * 100
    if degrees != 45:
        assert ground_truth_rooms(as_image).max() == 1


@pytest.mark.parametrize("scale", [0.25, 0.5, 2, 3])
def test_a_rescaled_map_keeps_its_walls_and_its_labels_go_back_cell_for_cell(scale):
    rng = np.random.default_rng(int(4 * scale))
    free = rng.random((31, 47)) > 0.2
    rescaled_free = redrawn.rescaled_free(free, scale)
    back = redrawn.labels_back(rescaled_free.astype(np.int32), scale, free.shape)
    assert back.shape == free.shape
    if scale < 1:
        # Split cells: the same map, cell for cell.
        assert rescaled_free.shape == (31 / scale, 47 / scale)
        assert np.array_equal(back.astype(bool), free)
    else:
        # A block is free only where all its cells are: no wall is lost, no free cell made.
        assert rescaled_free.shape == (-(-31 // scale), -(-47 // scale))
        assert not (back.astype(bool) & ~free).any()
        assert back[:scale, :scale].all() == free[:scale, :scale].all()


def test_thicker_walls_and_holed_walls_change_only_the_cells_beside_a_wall():
    from scipy import ndimage
    rng = np.random.default_rng(3)
    free = ~ndimage.binary_dilation(rng.random((60, 80)) < 0.01, iterations=2)
    thicker = redrawn.thicker_walls(free, 0.1)
    # Every cell within 0.1 m (two cells) of an obstacle is occupied now, and no other.
    assert np.array_equal(thicker, ndimage.distance_transform_edt(free) > 2)
    holed = redrawn.holed_walls(free, 0.3)
    freed = holed & ~free
    assert freed.any()
    assert np.all(ndimage.binary_dilation(free, np.ones((3, 3), dtype=bool))[freed])
    assert np.array_equal(holed, redrawn.holed_walls(free, 0.3))  # seeded


def test_a_hole_in_a_wall_is_no_opening():
    # lab_ipa's walls are a cell thick; with 3 % of the wall faces freed, holes join its corridor
    # to the rooms beside it. Through a hole no robot passes: the corridor's pieces still fuse
    # across the corridor (without the crack rule P fell from 95.5 to 89.1).
    from segmap.evaluation import evaluate_pair, read_ground_truth
    folder = redrawn.BENCHMARK / "maps"
    if not folder.is_dir():
        pytest.skip(f"no benchmark at {folder}")
    truth = read_ground_truth(redrawn.BENCHMARK / "ground_truth" / "lab_ipa.png")
    free = redrawn.read_grey(folder / "lab_ipa.png") > redrawn.FREE_ABOVE
    precision = []
    for drawn in (free, redrawn.holed_walls(free, 0.03)):
        cells = np.where(drawn, FREE, OCCUPIED).astype(np.uint8)
        labels = segment(OccupancyGrid(cells, 0.05), PARAMS).labels
        precision.append(evaluate_pair(labels, truth)["bormann_precision"])
    assert precision[1] > precision[0] - 0.005


def test_a_scan_sees_only_the_surfaces_of_obstacles():
    from scipy import ndimage
    from segmap.grid import UNKNOWN
    free = np.ones((40, 50), dtype=bool)
    free[:8] = free[:, :8] = False
    free[20:30, 20:32] = False  # a block 0.5 m deep
    cells = redrawn.surfaces_seen(free, 0.1)
    assert np.array_equal(cells == FREE, free)
    # Occupied within two cells of the free space, unknown behind.
    assert np.array_equal(cells == OCCUPIED, ~free & (ndimage.distance_transform_edt(~free) <= 2))
    assert (cells[22:28, 22:30] == UNKNOWN).all() and (cells[:5, :5] == UNKNOWN).all()
