"""Slivers: free space too narrow for a passage belongs to no region."""

import numpy as np
import pytest
from scipy import ndimage

from segmap import evaluation as ev
from segmap import regions
from segmap.api import segment
from segmap.geometry import SCANNED_RADIUS, disc_offsets, large_pieces, opening, thin_parts
from segmap.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from segmap.io import load_map
from segmap.kernels.labels import distance_to_false, free_and_near_counts, out_of_reach
from segmap.params import Params
from segmap.regions import Partition, drop_scan_leaks, merge_small_regions

from conftest import shared_path

NO_SLIVERS = Params(sliver_width=None)


def room_leaking_through_its_wall(strip=3, pinholes=(60, 140)):
    """A 9 x 9 m room (0.05 m cells) whose east wall, 3 cells thick, has one-cell holes
    into a ``strip``-cell wide free band outside it, as a scan leaking past a wall leaves."""
    cells = np.full((200, 220), OCCUPIED, dtype=np.uint8)
    cells[10:190, 10:190] = FREE
    cells[10:190, 193:193 + strip] = FREE
    for row in pinholes:
        cells[row, 190:193] = FREE
    return OccupancyGrid(cells=cells, resolution=0.05, origin=(0.0, 0.0, 0.0))


def test_a_strip_behind_a_leaky_wall_is_not_part_of_the_room():
    grid = room_leaking_through_its_wall()
    leaky, plain = segment(grid, NO_SLIVERS), segment(grid, Params())
    strip = np.zeros(grid.shape, dtype=bool)
    strip[10:190, 193:196] = True
    room = leaky.labels[100, 100]
    assert room > 0 and np.all(leaky.labels[strip] == room)  # the fill reaches through the holes
    assert np.all(plain.labels[strip] == 0)
    inside = np.zeros(grid.shape, dtype=bool)
    inside[10:190, 10:190] = True
    # the room itself, corners included, stays whole
    assert np.all(plain.labels[inside] == plain.labels[100, 100])
    assert plain.n_regions == leaky.n_regions == 1


def test_a_narrow_but_passable_corridor_is_no_sliver():
    cells = np.full((120, 300), OCCUPIED, dtype=np.uint8)
    cells[10:110, 10:110] = FREE
    cells[10:110, 190:290] = FREE
    cells[55:67, 110:190] = FREE   # 0.6 m wide, 4 m long
    grid = OccupancyGrid(cells=cells, resolution=0.05, origin=(0.0, 0.0, 0.0))
    with_slivers, without = segment(grid, Params()), segment(grid, NO_SLIVERS)
    assert np.array_equal(with_slivers.labels, without.labels)
    assert np.all(with_slivers.labels[55:67, 110:190] > 0)


def test_thin_parts_is_what_an_opening_takes_away_less_the_small_pieces():
    rng = np.random.default_rng(7)
    mask = rng.random((90, 120)) > 0.12
    mask[20:40, 10:100] = True
    distance = distance_to_false(mask)
    for radius in (1.0, 1.5, 2.0, 3.5):
        removed = mask & ~opening(mask, radius)
        assert np.array_equal(thin_parts(mask, distance, radius, 0), removed)
        big = thin_parts(mask, distance, radius, 30)
        assert np.all(removed[big])
    line = np.zeros((20, 40), dtype=bool)
    line[5:15, 5:35] = True
    line[10, 35:40] = True     # a spur, of which the disc reaches the first cell
    distance = distance_to_false(line)
    spur = thin_parts(line, distance, 2.0, 4)
    assert spur[10, 36:40].all() and np.count_nonzero(spur[8:13, 34:]) == 4
    assert not thin_parts(line, distance, 2.0, 5)[10, 36:40].any()


def test_thin_parts_of_a_large_disc_are_the_scanned_disc_s():
    # Above SCANNED_RADIUS thin_parts finds the cells out of reach by distance transforms (a
    # finely resolved map's passages are tens of cells wide); they are the scan's, map edge too.
    rng = np.random.default_rng(11)
    for trial in range(12):
        height, width = rng.integers(40, 120, 2)
        mask = np.ones((height, width), dtype=bool)
        for _ in range(rng.integers(1, 30)):
            r0, c0 = rng.integers(0, height), rng.integers(0, width)
            mask[r0:r0 + rng.integers(1, 15), c0:c0 + rng.integers(1, 15)] = False
        distance = distance_to_false(mask)
        for radius in (SCANNED_RADIUS + 0.5, 14.2, 20.0, 31.7):
            scanned = out_of_reach(distance, radius, disc_offsets(radius)) & mask
            assert np.array_equal(thin_parts(mask, distance, radius, 3), large_pieces(scanned, 3))


def test_freiburg101_regions_stop_at_the_outer_wall():
    """Outside Freiburg101's outer walls lie free strips that the scan reached through
    gaps in the walls; the ground truth has them as free space, and MAORIS's erosion makes
    zones of the wider bits, which no room of the ground truth matches."""
    name = "Freiburg101_scan.png"
    grid = load_map(shared_path("datasets", "ipa_benchmark", "maps", name),
                    resolution=0.05, free_above=250)
    truth = ev.read_ground_truth(shared_path("datasets", "ipa_benchmark", "ground_truth", name))
    scores = {key: ev.evaluate_pair(ev.segmentation_from_labels(
        segment(grid, params).labels_in_image_frame()), truth)
        for key, params in (("with", Params()), ("without", NO_SLIVERS))}
    # measured: MCC 0.762 -> 0.991 at Bormann recall 0.902 -> 0.902, precision 0.984 -> 0.984
    assert scores["with"]["maoris_mcc"] > scores["without"]["maoris_mcc"] + 0.15
    assert scores["with"]["bormann_recall"] == pytest.approx(scores["without"]["bormann_recall"],
                                                             abs=0.005)


def test_a_region_left_without_cells_is_dropped_even_with_no_minimum_area():
    # basin 1's safe cells lay over slivers, so the fill gave it no cell
    partition = Partition(3)
    pairs, counts = np.array([[0, 2]]), np.array([4])
    merge_small_regions(partition, np.array([50.0, 0.0, 20.0]), pairs, counts, 0.0)
    assert partition.dropped.tolist() == [False, True, False]
    assert len(set(partition.roots().tolist())) == 3   # nothing merged


def test_lab_c_without_a_minimum_area_keeps_only_regions_with_cells():
    grid = load_map(shared_path("datasets", "ipa_benchmark", "maps", "lab_c_scan.png"),
                    resolution=0.05, free_above=250)
    result = segment(grid, Params(min_region_area=0.0))
    assert result.n_regions > 0
    assert all(region.n_cells > 0 for region in result.regions)


@pytest.mark.parametrize("radius", [1.5, 3.0, 4.0, 4.5, 7.2, 12.0])
def test_opening_is_the_binary_opening_by_a_disc(radius):
    rng = np.random.default_rng(int(radius * 10))
    mask = ndimage.binary_opening(rng.random((140, 160)) < 0.75, iterations=2)
    reach = int(np.floor(radius))
    rows, cols = np.mgrid[-reach:reach + 1, -reach:reach + 1]
    disc = rows ** 2 + cols ** 2 <= radius ** 2
    expected = ndimage.binary_opening(mask, structure=disc)
    assert np.array_equal(opening(mask, radius), expected)


@pytest.mark.parametrize("radius", [2.0, 8.0, 12.0, 15.5])
def test_within_is_a_dilation_by_a_disc(radius):
    from segmap.geometry import within

    rng = np.random.default_rng(int(radius * 10))
    targets = rng.random((120, 150)) < 0.01
    expected = ndimage.distance_transform_edt(~targets) <= radius
    assert np.array_equal(within(targets, radius), expected)


def room_with_a_fan_of_rays(n_rays=60, half_angle=9.0, length=200):
    """A 6 x 6 m room (0.05 m cells) on an unknown canvas, with a 1 m window in its east wall
    and the laser rays a scan lets out through it: one-cell lines of free cells from the room's
    middle, overlapping near the window and apart farther out, each ending on a scanned point."""
    cells = np.full((300, 400), UNKNOWN, dtype=np.uint8)
    cells[90:210, 40:160] = FREE
    cells[87:90, 37:163] = OCCUPIED
    cells[210:213, 37:163] = OCCUPIED
    cells[87:213, 37:40] = OCCUPIED
    cells[87:213, 160:163] = OCCUPIED
    cells[140:160, 160:163] = FREE
    for angle in np.radians(np.linspace(-half_angle, half_angle, n_rays)):
        steps = np.arange(0, 60 + length, 0.5)
        rows = np.round(150 + steps * np.sin(angle)).astype(int)
        cols = np.round(100 + steps * np.cos(angle)).astype(int)
        inside = (rows >= 0) & (rows < 300) & (cols >= 163) & (cols < 400)
        cells[rows[inside], cols[inside]] = FREE
        cells[rows[inside][-1], cols[inside][-1]] = OCCUPIED
    return OccupancyGrid(cells=cells, resolution=0.05, origin=(0.0, 0.0, 0.0))


def test_regions_made_of_rays_through_a_window_belong_to_no_region(monkeypatch):
    grid = room_with_a_fan_of_rays()
    with_rule = segment(grid, Params())
    monkeypatch.setattr(regions, "LEAK_SHARE", None)
    without = segment(grid, Params())
    labels, labels_without = with_rule.labels_in_image_frame(), without.labels_in_image_frame()
    beyond = np.zeros(grid.shape, dtype=bool)
    beyond[:, 163:] = True
    # measured: 4 regions without the rule (the room, the solid wedge at the window and two
    # regions of rays apart), 2 with it; the room is the same
    assert with_rule.n_regions < without.n_regions
    assert (labels[beyond] > 0).sum() < (labels_without[beyond] > 0).sum()
    room = ~beyond
    assert np.array_equal(labels[room] > 0, labels_without[room] > 0)
    kept = np.unique(labels[labels > 0])
    for region in kept:
        cells = labels == region
        free = cells & (grid.cells == FREE)
        near = free & (distance_to_false(np.ascontiguousarray(grid.cells != UNKNOWN)) * 0.05 <= 0.1)
        assert near.sum() <= 0.5 * free.sum()
    # Without slivers there is no narrowest passage to judge by: every region stays.
    monkeypatch.setattr(regions, "LEAK_SHARE", 0.5)
    assert segment(grid, NO_SLIVERS).n_regions >= without.n_regions


def test_drop_scan_leaks_judges_each_region_whole():
    # Basins 0 and 1 form one region, half of it near an obstacle in each basin's own way;
    # basin 2 is a region of its own that lies mostly near one.
    partition = Partition(3)
    partition.union(0, 1)
    cells = np.array([100.0, 100.0, 40.0])
    near = np.array([90.0, 5.0, 30.0])     # region {0, 1}: 95 of 200; region {2}: 30 of 40
    assert drop_scan_leaks(partition, cells, near) == 1
    assert partition.dropped.tolist() == [False, False, True]
    assert drop_scan_leaks(partition, cells, near) == 0  # a dropped region is not counted again
    kept = Partition(3)
    kept.union(0, 1)
    assert drop_scan_leaks(kept, cells, near, share=0.8) == 0


def test_a_finely_resolved_room_with_salt_noise_is_no_scan_leak():
    # A 4 x 4 m room at 0.0125 m on an unknown canvas, with 0.5 % of its free cells turned
    # occupied: near most of its free cells there is an occupied speck within 0.1 m, which is
    # why the rule counts unknown space only (measured: counted against every obstacle, the rule
    # took both rooms of iai_kitchen_2017 under such noise).
    rng = np.random.default_rng(4)
    cells = np.full((400, 400), UNKNOWN, dtype=np.uint8)
    cells[30:370, 30:370] = OCCUPIED
    cells[38:362, 38:362] = FREE
    salt = (cells == FREE) & (rng.random(cells.shape) < 0.005)
    cells[salt] = OCCUPIED
    grid = OccupancyGrid(cells=cells, resolution=0.0125, origin=(0.0, 0.0, 0.0))
    seg = segment(grid, Params())
    assert seg.n_regions >= 1
    labels = seg.labels_in_image_frame()
    assert (labels[38:362, 38:362] > 0).mean() > 0.95


@pytest.mark.parametrize("limit", [0.5, 1.0, 2.0, 2.9, 8.0])
def test_free_and_near_counts_are_the_distance_images_counts(limit):
    rng = np.random.default_rng(int(limit * 10))
    for shape in [(60, 45), (1, 30), (30, 1)]:
        labels = rng.integers(-1, 5, shape).astype(np.int32)
        free = rng.random(shape) < 0.7
        near = rng.random(shape) < 0.02
        free_counts, near_counts = free_and_near_counts(labels, 5, free, near, limit)
        # distance_to_false also counts the space beyond the grid's edge as near.
        distance = distance_to_false(np.ascontiguousarray(~near))
        kept = (labels >= 0) & free
        assert np.array_equal(free_counts, np.bincount(labels[kept], minlength=5))
        assert np.array_equal(near_counts, np.bincount(labels[kept & (distance <= limit)],
                                                       minlength=5))


def test_the_fans_of_strands_tsc_1701_belong_to_no_region(monkeypatch):
    # measured: 91 regions with the rule, 98 without; the cells it unlabels are the fans' (1.2 %
    # of the labelled cells), not a room's; 48 cells, furniture the rooms beside now claim, are
    # labelled only with it
    grid = load_map(shared_path("datasets", "real_maps", "strands_tsc_1701", "tsc_1701.yaml"))
    with_rule = segment(grid, Params())
    monkeypatch.setattr(regions, "LEAK_SHARE", None)
    without = segment(grid, Params())
    assert with_rule.n_regions < without.n_regions
    kept, before = with_rule.labels_in_image_frame() > 0, without.labels_in_image_frame() > 0
    assert (kept & ~before).sum() < 0.001 * before.sum()
    assert (before & ~kept).sum() < 0.03 * before.sum()
