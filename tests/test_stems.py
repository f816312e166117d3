"""Stems (segmap.stems): corridors that open straight onto a wider space become regions."""

from dataclasses import replace

import numpy as np

from segmap import evaluation as ev
from segmap.api import basin_labels_of, fill_sources, segment, stem_basin_labels
from segmap.clearance import build_working_grid
from segmap.grid import FREE, OCCUPIED, OccupancyGrid
from segmap.io import load_map
from segmap.kernels.labels import distance_to_false
from segmap.meanshift import rerun_within, run_mean_shift
from segmap.params import Params
from segmap.stems import narrow_stems

from conftest import shared_path
from invariants import assert_paths_converge_along_clear_segments

NO_STEMS = Params(stem_ratio=None)
HALL = (100, 100)


def hall_with_corridor(width=30, length=120):
    """A 9 x 9 m hall with a dead-end corridor ``width`` x ``length`` cells (0.05 m) off its side."""
    cells = np.full((200, 200 + length), OCCUPIED, dtype=np.uint8)
    cells[10:190, 10:190] = FREE
    cells[100 - width // 2:100 + width // 2, 190:190 + length] = FREE
    return OccupancyGrid(cells=cells, resolution=0.05, origin=(0.0, 0.0, 0.0))


def test_a_dead_end_corridor_off_a_hall_is_a_region_of_its_own():
    grid = hall_with_corridor()
    far_end = (100, 300)
    with_stems, without = segment(grid, Params()), segment(grid, NO_STEMS)
    # the corridor has no clearance maximum of its own: the mean-shift gives it to the hall
    assert without.n_regions == 1
    assert with_stems.n_regions == 2
    assert with_stems.labels[HALL] != with_stems.labels[far_end]
    corridor = with_stems.labels == with_stems.labels[far_end]
    assert np.all(corridor[85:115, 200:310])          # the corridor, whole
    assert not np.any(corridor[:, :185])              # and nothing of the hall


def test_a_map_of_one_basin_has_its_stems_too():
    # A 4.5 m corridor off the hall: the whole map shifts to the hall's maximum, one basin, and
    # the stems stage ran only on maps of several basins.
    grid = hall_with_corridor(length=90)
    assert segment(grid, NO_STEMS).mean_shift.n_basins == 1
    with_stems = segment(grid, Params())
    assert with_stems.n_regions == 2
    assert with_stems.labels[HALL] != with_stems.labels[100, 270]


def test_a_short_bay_stays_with_its_hall():
    assert segment(hall_with_corridor(length=40), Params()).n_regions == 1


def test_cells_of_a_stem_converge_within_it_along_clear_segments():
    result = segment(hall_with_corridor(), Params())
    ms = result.mean_shift
    assert ms.stats["rerun_cells"] > 0
    assert_paths_converge_along_clear_segments(ms, result.working, 5)
    assert np.all(np.diff(ms.basin_mode) > 0)  # modes stay in raster order


def test_rerun_moves_only_the_cells_and_the_paths_through_them():
    grid, params = hall_with_corridor(), Params()
    working = build_working_grid(grid, params)
    before = run_mean_shift(working, params)
    cells = np.zeros(working.shape, dtype=bool)
    cells[45:55, 100:155] = True  # the middle of the corridor's far part, in working cells
    after = rerun_within(before, working, params, cells)
    safe = np.flatnonzero(working.safe.ravel())
    through = np.array([cells.ravel()[before.convergence_path(i)].any() for i in safe])
    # the corridor's edge cells shift through its middle, so they are rerun too
    assert through.sum() > np.count_nonzero(cells & working.safe)
    mode_before = before.basin_mode[before.basin_of_cell]
    mode_after = after.basin_mode[after.basin_of_cell]
    kept = safe[~through]
    assert np.array_equal(after.next_cell[kept], before.next_cell[kept])
    assert np.array_equal(after.steps[kept], before.steps[kept])
    assert np.array_equal(mode_after[kept], mode_before[kept])
    rerun = np.zeros(working.safe.size, dtype=bool)
    rerun[safe[through]] = True
    for i in safe[through]:  # confined to the rerun cells, whatever path they had before
        assert rerun[after.convergence_path(i)].all()
    assert rerun_within(before, working, params, np.zeros_like(cells)) is before


def _rerun_corridor():
    grid, params = hall_with_corridor(), Params()
    working = build_working_grid(grid, params)
    before = run_mean_shift(working, params)
    cells = np.zeros(working.shape, dtype=bool)
    cells[45:55, 100:155] = True
    passable = grid.cells == FREE
    distance = distance_to_false(passable)
    sources = fill_sources(working, before, passable, distance, True)
    return working, before, rerun_within(before, working, params, cells), passable, distance, sources


def test_after_the_rerun_the_first_fill_gives_the_basin_labels_a_new_fill_would():
    working, before, after, passable, distance, sources = _rerun_corridor()
    covered = before.basin_of_cell >= 0
    assert np.array_equal(covered, after.basin_of_cell >= 0)
    fresh = basin_labels_of(after, fill_sources(working, after, passable, distance, True))
    reused = stem_basin_labels(working, after, sources, covered, passable, distance, True)
    assert np.array_equal(reused, fresh)
    assert not np.array_equal(reused, basin_labels_of(before, sources))  # the rerun moved cells


def test_map_cells_of_a_stem_cell_left_without_a_basin_are_filled_from_around_them():
    working, before, after, passable, distance, sources = _rerun_corridor()
    covered = before.basin_of_cell >= 0
    lost = np.flatnonzero(after.basin_of_cell >= 0)[len(np.flatnonzero(covered)) // 2]
    basin_of_cell = after.basin_of_cell.copy()
    basin_of_cell[lost] = -1
    after = replace(after, basin_of_cell=basin_of_cell)
    labels = stem_basin_labels(working, after, sources, covered, passable, distance, True)
    came_from_lost = sources == lost
    assert came_from_lost.any()
    assert np.all(labels[passable] >= 0)  # filled again, from the basins around
    assert np.array_equal(labels[~came_from_lost], basin_labels_of(after, sources)[~came_from_lost])
    unfilled = stem_basin_labels(working, after, sources, covered, passable, distance, False)
    assert np.all(unfilled[came_from_lost] == -1)


def test_a_rerun_that_gives_a_basin_to_a_cell_without_one_fills_anew():
    working, before, after, passable, distance, sources = _rerun_corridor()
    covered = before.basin_of_cell >= 0
    covered[np.flatnonzero(covered)[len(np.flatnonzero(covered)) // 2]] = False  # had none
    fresh = basin_labels_of(after, fill_sources(working, after, passable, distance, True))
    assert np.array_equal(
        stem_basin_labels(working, after, sources, covered, passable, distance, True), fresh)


def test_narrow_stems_needs_a_wide_body_a_large_part_and_an_elongated_one():
    regions = np.full((60, 120), -1, dtype=np.int64)
    regions[5:55, 5:55] = 0          # a 50 x 50 body
    regions[25:35, 55:115] = 0       # a 10 x 60 arm off it
    clearance = distance_to_false(regions >= 0)
    arm = narrow_stems(regions, clearance, ratio=0.35, min_cells=100, min_elongation=3.0)
    assert arm[30, 80] and not arm[30, 30]
    assert not narrow_stems(regions, clearance, ratio=0.35, min_cells=1000,
                            min_elongation=3.0).any()   # the arm is too small
    assert not narrow_stems(regions, clearance, ratio=0.35, min_cells=100,
                            min_elongation=10.0).any()  # or not elongated enough


def body_with_passage(connectors):
    """A 50 x 50 body, and a 10 x 110 passage below it joined to it by 10-wide ``connectors``
    (their first columns), all one region."""
    regions = np.full((75, 120), -1, dtype=np.int64)
    regions[5:55, 5:55] = 0
    regions[60:70, 5:115] = 0
    for col in connectors:
        regions[55:60, col:col + 10] = 0
    return regions, distance_to_false(regions >= 0)


def test_a_stem_opens_onto_its_body_in_at_most_two_places(monkeypatch):
    import segmap.stems

    def stems(connectors):
        regions, clearance = body_with_passage(connectors)
        return narrow_stems(regions, clearance, ratio=0.35, min_cells=100, min_elongation=3.0)

    assert segmap.stems.CORRIDOR_MOUTHS == 2
    assert stems([20])[65, 100]            # a dead end: one mouth
    assert stems([8, 42])[65, 100]         # a passage the body opens onto at both ends
    # the same passage opening onto the body in three places is a network, not a corridor
    assert not stems([8, 25, 42]).any()
    monkeypatch.setattr(segmap.stems, "CORRIDOR_MOUTHS", 3)
    assert stems([8, 25, 42])[65, 100]


def test_freiburg101_dead_end_corridors_become_regions():
    grid = load_map(shared_path("datasets", "ipa_benchmark", "maps", "Freiburg101_scan.png"),
                    resolution=0.05, free_above=250)
    truth = ev.read_ground_truth(shared_path("datasets", "ipa_benchmark", "ground_truth",
                                             "Freiburg101_scan.png"))
    scores = {name: ev.evaluate_pair(ev.segmentation_from_labels(
        segment(grid, params).labels_in_image_frame()), truth)
        for name, params in (("with", Params()), ("without", NO_STEMS))}
    # measured: MCC 0.793 -> 0.991, F1 0.842 -> 0.952, Bormann precision 0.992 -> 0.984
    assert scores["with"]["maoris_mcc"] > scores["without"]["maoris_mcc"] + 0.1
    assert scores["with"]["f1"] > scores["without"]["f1"] + 0.05
    assert scores["with"]["bormann_precision"] > 0.98
