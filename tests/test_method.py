"""Properties of the seed method (issue 3) on synthetic maps built here."""

import numpy as np
import pytest
from scipy import ndimage
from scipy.optimize import linear_sum_assignment

from segmap.api import segment
from segmap.errors import SegmapError
from segmap.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from segmap.kernels.meanshift import clearance_prefix_sums, kernel_density, squared_prefix_sums
from segmap.meanshift import clearance_density
from segmap.params import Params, resolve_params

from invariants import assert_paths_converge_along_clear_segments
from synthetic import office, rubble, salt, two_rooms_thin_wall, with_unknown_border

EIGHT = np.ones((3, 3), dtype=bool)
#: The defaults, labelling free cells only, for the properties the paper states over free space.
FREE_ONLY = Params(labelling="free")


@pytest.fixture(scope="module")
def office_result():
    return segment(with_unknown_border(office()), FREE_ONLY)


def test_centres_are_local_maxima_of_the_density(office_result):
    ms, working = office_result.mean_shift, office_result.working
    density = clearance_density(working, FREE_ONLY).reshape(working.shape)
    assert np.array_equal(ms.mode_density, density.ravel()[ms.basin_mode])
    height, width = working.shape
    for mode in ms.basin_mode:
        r, c = divmod(int(mode), width)
        window = density[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2]
        safe = working.safe[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2]
        assert density[r, c] >= window[safe].max() - 1e-9


def test_every_safe_cell_converges_to_its_basin_mode_along_clear_segments(office_result):
    assert_paths_converge_along_clear_segments(office_result.mean_shift, office_result.working, 7)


def test_each_region_is_one_eight_connected_piece(office_result):
    labels = office_result.labels
    for region in office_result.regions:
        _, pieces = ndimage.label(labels == region.id, structure=EIGHT)
        assert pieces == 1


def test_regions_are_the_labels_one_to_n_and_count_their_cells():
    # Segmentation.stats() adds the regions' own counts instead of counting the labels again.
    for result in (segment(with_unknown_border(office())), segment(rubble())):
        labels = result.labels
        assert [region.id for region in result.regions] == list(range(1, result.n_regions + 1))
        assert int(labels.max()) == result.n_regions
        for region in result.regions:
            assert region.n_cells == int((labels == region.id).sum())
        assert result.stats()["labelled_cells"] == int((labels > 0).sum())


def test_no_label_on_obstacles_and_fill_reaches_every_connected_free_cell(office_result):
    grid, labels = office_result.grid, office_result.labels
    assert not np.any(labels[grid.cells != FREE])
    components, _ = ndimage.label(grid.cells == FREE, structure=EIGHT)
    holding = np.unique(components[labels > 0])
    assert np.all(labels[np.isin(components, holding) & (components > 0)] > 0)


def test_safe_only_labelling_without_fill():
    result = segment(office(), Params(labelling="safe"))
    assert np.all(result.working.safe.reshape(-1)[result.mean_shift.basin_of_cell >= 0])
    assert (result.labels > 0).sum() < (segment(office(), FREE_ONLY).labels > 0).sum()


def test_a_one_pixel_wall_keeps_two_rooms_apart():
    result = segment(two_rooms_thin_wall(), Params())
    left = np.unique(result.labels[:, :120])
    right = np.unique(result.labels[:, 121:])
    assert set(left[left > 0]).isdisjoint(right[right > 0])
    assert result.n_regions >= 2


def test_disconnected_areas_never_share_a_region():
    grid = rubble(seed=5)
    result = segment(grid, FREE_ONLY)
    components, _ = ndimage.label(grid.cells == FREE, structure=EIGHT)
    for region in result.regions:
        assert np.unique(components[result.labels == region.id]).size == 1


def test_unstructured_map_gives_regions_around_clearance_maxima():
    # Every rock is structure here, however small.
    result = segment(rubble(), Params(clutter_area=0.0))
    assert result.n_regions >= 3
    for region in result.regions:
        # the centre is a clear point of its own region
        r, c = int(round(region.row)), int(round(region.col))
        assert result.labels[r, c] == region.id
        assert result.distance_m[r, c] >= 0.5 * region.max_clearance_m


def _changed_fraction(a, b):
    mask = (a > 0) | (b > 0)
    table = np.zeros((a.max() + 1, b.max() + 1))
    np.add.at(table, (a[mask], b[mask]), 1)
    table[0, :] = 0
    table[:, 0] = 0
    rows, cols = linear_sum_assignment(-table)
    return 1.0 - table[rows, cols].sum() / mask.sum()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_salt_noise_changes_few_labels(seed):
    clean = office()
    params = Params()
    before = segment(clean, params).labels
    after = segment(salt(clean, 0.005, seed), params).labels
    assert _changed_fraction(before, after) <= 0.02


def test_unknown_counts_as_obstacle_unless_free():
    grid = with_unknown_border(office(), 10)
    cells = grid.cells.copy()
    cells[150:170, 60:200] = UNKNOWN  # an unknown patch inside a room
    grid = OccupancyGrid(cells, grid.resolution)
    as_obstacle = segment(grid, FREE_ONLY)
    as_free = segment(grid, FREE_ONLY.replace(unknown="free"))
    assert not np.any(as_obstacle.labels_in_image_frame()[cells == UNKNOWN])
    assert np.any(as_free.labels_in_image_frame()[150:170, 60:200] > 0)


def test_literal_weighting_runs_and_keeps_the_properties():
    result = segment(two_rooms_thin_wall(), Params(weighting="literal"))
    left = np.unique(result.labels[:, :120])
    right = np.unique(result.labels[:, 121:])
    assert set(left[left > 0]).isdisjoint(right[right > 0])


def test_working_resolution_equal_to_the_map_is_the_paper_grid():
    result = segment(two_rooms_thin_wall(), Params(working_resolution=None, bandwidth=0.5, sigma=0.5))
    assert result.working.factor == 1
    assert result.working.shape == (120, 241)


def test_density_kernel_matches_a_direct_sum():
    rng = np.random.default_rng(1)
    safe = rng.random((30, 40)) > 0.2
    clearance = rng.random((30, 40))
    b = 5
    fast = kernel_density(safe, clearance_prefix_sums(clearance, safe),
                          squared_prefix_sums(clearance, safe), b,
                          np.flatnonzero(safe)).reshape(safe.shape)
    rows, cols = np.mgrid[:30, :40]
    for r, c in [(0, 0), (10, 17), (29, 39), (15, 3)]:
        if not safe[r, c]:
            continue
        d2 = (rows - r) ** 2 + (cols - c) ** 2
        inside = safe & (d2 <= b * b)
        direct = (clearance * (1 - d2 / b ** 2))[inside].sum()
        assert fast[r, c] == pytest.approx(direct, rel=1e-9)


@pytest.mark.parametrize("changes, message", [
    ({"sigma": 0}, "sigma"), ({"bandwidth": -1.0}, "bandwidth"),
    ({"safe_threshold": 1.5}, "safe_threshold"), ({"weighting": "odd"}, "weighting"),
    ({"unknown": "maybe"}, "unknown"), ({"labelling": "all"}, "labelling"),
    ({"sigma": float("nan")}, "sigma"), ({"clutter_area": -1.0}, "clutter_area"),
    ({"min_region_area": -2.0}, "min_region_area"), ({"nonsense": 1}, "unknown parameter"),
    ({"fusion_ratio": 0}, "fusion_ratio"), ({"convexity_loss": -0.1}, "convexity_loss"),
    ({"stem_ratio": 1.0}, "stem_ratio"), ({"furniture_max_area": 0}, "furniture_max_area"),
    ({"sliver_width": 0}, "sliver_width"), ({"label_clutter": False}, "now labelling"),
    ({"stem_elongation": 2.0}, "fixed where they are defined"),
])
def test_invalid_parameters_are_clean_errors(changes, message):
    with pytest.raises(SegmapError, match=message):
        Params().replace(**changes)


def test_config_and_set_compose(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text("sigma: 2.0\nbandwidth: 5e-1\n")
    params = resolve_params(config, ["bandwidth=3", "labelling=safe"])
    assert params.sigma == 2.0 and params.bandwidth == 3.0 and params.fill is False
    config.write_text("- not a mapping\n")
    with pytest.raises(SegmapError, match="mapping"):
        resolve_params(config)


def test_a_table_is_clutter_labelled_with_its_room_but_a_wall_piece_is_structure():
    grid = office()
    cells = grid.cells.copy()
    cells[40:56, 40:60] = OCCUPIED  # a 0.8 x 1 m table in the top-left room
    grid = OccupancyGrid(cells, grid.resolution)
    result = segment(grid, Params())
    room = result.labels[20, 20]
    assert room > 0 and np.all(result.labels[40:56, 40:60] == room)
    plain = segment(grid, FREE_ONLY)
    assert not np.any(plain.labels[40:56, 40:60])
    # the same regions either way: the table shapes nothing
    assert plain.n_regions == result.n_regions


def test_wall_pieces_between_doors_keep_separating_rooms():
    # Two rooms whose dividing wall is three short pieces with two doors: the
    # pieces are small but elongated, so they stay structure.
    cells = np.full((120, 241), FREE, dtype=np.uint8)
    cells[:2, :] = cells[-2:, :] = OCCUPIED
    cells[:, :2] = cells[:, -2:] = OCCUPIED
    for r0, r1 in ((2, 30), (48, 72), (90, 118)):
        cells[r0:r1, 119:122] = OCCUPIED
    result = segment(OccupancyGrid(cells, 0.05), Params())
    assert result.labels[60, 60] != result.labels[60, 180]


@pytest.mark.parametrize("seed", range(4))
def test_distance_to_false_is_the_exact_distance_with_the_edge_as_an_obstacle(seed):
    import numba
    from scipy import ndimage

    from segmap.kernels.labels import distance_to_false

    rng = np.random.default_rng(seed)
    threads = numba.get_num_threads()
    try:
        for shape in [(1, 1), (1, 70), (70, 1), (37, 130), (129, 65)]:
            mask = rng.random(shape) < rng.uniform(0.003, 0.98)  # sparse ones have empty rows
            expected = ndimage.distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1]
            for n in sorted({1, threads}):
                numba.set_num_threads(n)
                assert np.allclose(distance_to_false(mask), expected, rtol=0, atol=1e-12)
    finally:
        numba.set_num_threads(threads)


@pytest.mark.parametrize("max_cells, max_elongation, max_extent", [
    (40, 2.0, None), (400, 8.0, None), (30, None, None), (40, 2.0, 8.0), (400, 2.0, 12.0)])
def test_remove_small_components_keeps_large_and_elongated_ones(max_cells, max_elongation,
                                                                max_extent):
    from scipy import ndimage

    from segmap.clearance import remove_small_components

    rng = np.random.default_rng(5)
    mask = ndimage.binary_opening(rng.random((120, 150)) < 0.45)
    labels, count = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    kept = remove_small_components(mask, max_cells, max_elongation, max_extent)
    boxes = ndimage.find_objects(labels)
    short = 0
    for k in range(1, count + 1):
        piece = labels == k
        size = int(piece.sum())
        radius = ndimage.distance_transform_edt(np.pad(piece, 1))[1:-1, 1:-1].max()
        compact = max_elongation is None or size <= max_elongation * np.pi * max(radius, 0.5) ** 2
        rows, cols = boxes[k - 1]
        if max_extent is not None and np.hypot(rows.stop - rows.start,
                                               cols.stop - cols.start) <= max_extent:
            short += not compact
            compact = True  # too short to be a piece of wall, whatever its shape
        assert kept[piece].all() == (not (size <= max_cells and compact))
        assert kept[piece].all() or not kept[piece].any()
    assert max_extent is None or short > 0  # the case is exercised


def test_a_row_of_chair_edges_does_not_split_a_room(monkeypatch):
    # Strokes 0.4 m long and 0.1 m thick across a room, 0.35 m apart: thin, so not compact,
    # but shorter than sigma, so clutter and not a wall with doors in it.
    from segmap import clearance

    cells = np.full((120, 241), FREE, dtype=np.uint8)
    cells[:2, :] = cells[-2:, :] = OCCUPIED
    cells[:, :2] = cells[:, -2:] = OCCUPIED
    for r0 in range(6, 114, 15):
        cells[r0:r0 + 8, 119:121] = OCCUPIED
    grid = OccupancyGrid(cells, 0.05)
    result = segment(grid, Params())
    assert result.n_regions == 1 and result.labels[60, 60] == result.labels[60, 180]
    monkeypatch.setattr(clearance, "CLUTTER_WITHIN_SIGMA", False)
    assert segment(grid, Params()).n_regions == 2


@pytest.mark.parametrize("dash, gap", [(6, 2), (8, 3), (6, 4), (9, 1)])
def test_a_wall_scanned_as_dashes_still_separates_two_rooms(dash, gap):
    # Each dash is shorter than sigma, but the gaps are no wider than the narrowest passage
    # (0.2 m): the dashes are one wall, not a row of chair edges.
    cells = np.full((120, 241), FREE, dtype=np.uint8)
    cells[:2, :] = cells[-2:, :] = OCCUPIED
    cells[:, :2] = cells[:, -2:] = OCCUPIED
    for r0 in range(2, 118, dash + gap):
        cells[r0:r0 + dash, 119:121] = OCCUPIED
    result = segment(OccupancyGrid(cells, 0.05), Params())
    assert result.labels[60, 60] != result.labels[60, 180]


def _empty_hall(size):
    cells = np.full((size, size), FREE, dtype=np.uint8)
    cells[:3], cells[-3:], cells[:, :3], cells[:, -3:] = OCCUPIED, OCCUPIED, OCCUPIED, OCCUPIED
    return OccupancyGrid(cells, 0.05, (0.0, 0.0, 0.0))


def test_a_flat_top_of_the_density_is_one_mode():
    # 30 x 30 m: D~ is 1 far from the walls, where every cell is a mode of its own.
    result = segment(_empty_hall(600), Params())
    stats = result.mean_shift.stats
    assert stats["flat_top_cells"] > 10_000
    assert stats["basins"] == 1 and result.n_regions == 1
    assert_paths_converge_along_clear_segments(result.mean_shift, result.working, every=97)


def test_flat_tops_apart_stay_apart():
    # Two halls that only a one-cell wall separates: each flat top is its own mode.
    cells = _empty_hall(400).cells
    cells[:, 200] = OCCUPIED
    result = segment(OccupancyGrid(cells, 0.05, (0.0, 0.0, 0.0)), Params(fusion_ratio=None))
    basins = result.basin_labels
    assert basins[200, 100] != basins[200, 300]
    assert result.mean_shift.n_basins <= 4  # the two flat tops, and at most a maximum by the wall
    assert result.labels[200, 100] != result.labels[200, 300]


@pytest.mark.parametrize("b", [1, 3, 8, 10])
def test_the_flat_top_density_is_that_of_a_clear_disc(b):
    from segmap.kernels.meanshift import flat_density

    safe = np.ones((2 * b + 3, 2 * b + 3), dtype=bool)
    ones = np.ones(safe.shape)
    density = kernel_density(safe, clearance_prefix_sums(ones, safe), squared_prefix_sums(ones, safe),
                             b, np.flatnonzero(safe)).reshape(safe.shape)
    assert flat_density(b) == pytest.approx(density[b + 1, b + 1], rel=1e-12)
    assert density.max() == pytest.approx(flat_density(b), rel=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_distances_within_labels_are_each_labels_own_distance_transform(seed):
    from segmap.kernels.labels import distance_to_false, distance_within_labels

    rng = np.random.default_rng(seed)
    labels = ndimage.median_filter(rng.integers(-1, 5, (60, 80)), size=7).astype(np.int32)
    inside = distance_within_labels(labels, np.zeros(labels.shape, dtype=bool), True)
    assert np.all(inside[labels < 0] == 0)
    radius = {label: rng.uniform(1.5, 6.0) for label in range(5)}
    for label in range(5):
        mask = labels == label
        if not mask.any():
            continue
        assert np.allclose(inside[mask], distance_to_false(mask)[mask])
        # an opening's dilation: the centres' distance decides wherever it is within the radius
        centres = mask & (inside > radius[label])
        reach = distance_within_labels(labels, centres, False)
        expected = ndimage.distance_transform_edt(~centres) <= radius[label] if centres.any() \
            else np.zeros(labels.shape, dtype=bool)
        assert np.array_equal((reach <= radius[label])[mask], expected[mask])


def test_label_pieces_are_the_eight_connected_pieces_of_each_label():
    from segmap.kernels.labels import label_pieces

    rng = np.random.default_rng(5)
    labels = ndimage.median_filter(rng.integers(-1, 4, (70, 90)), size=5).astype(np.int32)
    pieces, count = label_pieces(labels)
    assert np.all(pieces[labels < 0] == 0)
    total = 0
    for label in range(4):
        mask = labels == label
        _, expected = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
        assert np.unique(pieces[mask]).size == expected
        total += expected
    assert count == total


def test_the_fill_leaves_the_mean_shift_basins_alone_when_the_grids_coincide():
    result = segment(office(resolution=0.1), Params())
    assert result.working.factor == 1
    assert not np.shares_memory(result.mean_shift.basin_of_cell, result.basin_labels)
    # every working cell with a basin has a convergence path
    ms = result.mean_shift
    assert np.all(ms.steps[ms.basin_of_cell >= 0] >= 0)


def test_the_unknown_canvas_around_a_map_is_cut_away_and_changes_nothing():
    from segmap.clearance import known_part, working_factor

    building = with_unknown_border(office(), 2)
    factor = working_factor(building.resolution, Params().working_resolution)
    pad = 30 * factor  # whole working cells, so both grids are cut to the same blocks
    # The canvas's origin puts the building where it was in the world.
    canvas = OccupancyGrid(np.pad(building.cells, pad, constant_values=UNKNOWN), building.resolution,
                           (-pad * building.resolution, -pad * building.resolution, 0.0))
    cut = known_part(canvas, Params())
    # The known cells and a ring of unknown one cell wide, out to whole working cells: here
    # the building with its own border of two unknown cells.
    assert cut.shape == building.shape and cut.window[:2] == (pad, pad)
    assert known_part(canvas, Params(unknown="free")) is canvas
    small, large = segment(building, Params()), segment(canvas, Params())
    assert large.grid.shape == cut.shape
    assert np.array_equal(large.labels_in_image_frame()[pad:-pad, pad:-pad],
                          small.labels_in_image_frame())
    assert np.allclose([(r.x, r.y) for r in large.regions], [(r.x, r.y) for r in small.regions],
                       atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_refilling_cleared_cells_gives_the_whole_maps_fill(seed):
    from segmap.kernels.fill import clearance_fill, clearance_refill
    from segmap.kernels.labels import distance_to_false

    rng = np.random.default_rng(seed)
    passable = rng.random((90, 120)) < 0.8
    distance = distance_to_false(passable)
    labels = np.full(passable.shape, -1, dtype=np.int32)
    seeds = passable & (rng.random(passable.shape) < 0.01)
    labels[seeds] = rng.integers(0, 5, int(seeds.sum()))
    clearance_fill(labels, passable, distance, 4)
    # Clear some filled cells, as keeping a region in one piece does, and fill them again.
    cleared = (labels >= 0) & ~seeds & (rng.random(passable.shape) < 0.2)
    whole, part = labels.copy(), labels.copy()
    whole[cleared] = part[cleared] = -1
    filled = clearance_fill(whole, passable, distance, 4)
    assert clearance_refill(part, passable, distance, 4, np.flatnonzero(cleared)) == filled
    assert np.array_equal(part, whole)


def _specked_room():
    # A 6 x 4 m room with a field of 0.1 x 0.05 m specks, 0.15 m apart (scan noise around chair
    # legs), and a 0.1 m wall with a 1 m door across it.
    cells = np.full((80, 120), FREE, dtype=np.uint8)
    cells[:2, :] = cells[-2:, :] = OCCUPIED
    cells[:, :2] = cells[:, -2:] = OCCUPIED
    cells[2:58, 59:61] = OCCUPIED
    for r0 in range(10, 40, 3):
        for c0 in range(10, 40, 5):
            cells[r0, c0:c0 + 2] = OCCUPIED
    return cells


@pytest.mark.parametrize("split", [1, 2, 4])
def test_a_speck_is_clutter_and_a_thin_wall_structure_at_any_resolution(split):
    from segmap.clearance import structure_mask

    cells = np.repeat(np.repeat(_specked_room(), split, axis=0), split, axis=1)
    grid = OccupancyGrid(cells, 0.05 / split)
    structure = structure_mask(grid, Params())
    specks = np.zeros(cells.shape, dtype=bool)
    specks[10 * split:40 * split, 10 * split:45 * split] = True
    assert not structure[specks].any()
    assert structure[2 * split:58 * split, 59 * split:61 * split].all()
    result = segment(grid, Params())
    assert result.n_regions == 2
    assert result.labels[20 * split, 20 * split] == result.labels[60 * split, 30 * split]
