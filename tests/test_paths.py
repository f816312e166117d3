"""Convergence paths, edge paths, routes, paths.json and routing.npz (issue 4)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO, shared_path
from segmap.api import segment
from segmap.errors import SegmapError
from segmap.grid import FREE, OCCUPIED, OccupancyGrid
from segmap.io import image_origin, load_map
from segmap.kernels.labels import distance_to_false
from segmap.kernels.paths import (bottleneck_clearances, drop_collinear, segment_clearance,
                                  string_pull, widest_cell_path)
from segmap.params import Params
from segmap.paths import Planner, paths_record, routing_npz_bytes
from segmap.writers import render_outputs, write_segmentation

from freespace import assert_path_free, free_at
from synthetic import box, office, walls_around, with_unknown_border


def distance_to_polyline(row, col, rows, cols):
    """Least distance from a point to the segments of a polyline."""
    start = np.stack([rows[:-1], cols[:-1]], axis=1)
    step = np.stack([np.diff(rows), np.diff(cols)], axis=1)
    length2 = np.maximum((step ** 2).sum(axis=1), 1e-18)
    t = np.clip(((np.array([row, col]) - start) * step).sum(axis=1) / length2, 0.0, 1.0)
    nearest = start + t[:, None] * step
    return float(np.hypot(nearest[:, 0] - row, nearest[:, 1] - col).min())


def world_to_rows_cols(grid, poses):
    poses = np.asarray(poses, dtype=float)
    return grid.world_to_fractional_cell(poses[:, 0], poses[:, 1])


def speckled_office(resolution=0.05):
    """The office with clutter: single pixels and small tables inside the rooms."""
    grid = with_unknown_border(office(resolution))
    cells = grid.cells.copy()
    rng = np.random.default_rng(7)
    free = np.flatnonzero(cells.ravel() == FREE)
    cells.ravel()[rng.choice(free, 300, replace=False)] = OCCUPIED
    for r, c in ((60, 80), (230, 200), (90, 380)):
        box(cells, r, c, r + 12, c + 16)
    return OccupancyGrid(cells, grid.resolution, (-5.0, 3.0, 0.3))


@pytest.fixture(scope="module")
def office_case():
    segmentation = segment(with_unknown_border(office()), Params())
    return segmentation, Planner.from_segmentation(segmentation)


@pytest.fixture(scope="module")
def speckled_case():
    segmentation = segment(speckled_office(), Params())
    return segmentation, Planner.from_segmentation(segmentation)


@pytest.fixture(scope="module")
def benchmark_case():
    path = shared_path("datasets", "ipa_benchmark", "maps", "office_e.png")
    segmentation = segment(load_map(path, free_above=250), Params())
    return segmentation, Planner.from_segmentation(segmentation)


CASES = ["office_case", "speckled_case", "benchmark_case"]


def random_free_points(segmentation, planner, count, seed):
    """World points at the centres of random cells that a region reaches."""
    rng = np.random.default_rng(seed)
    cells = rng.choice(np.flatnonzero(planner.descent_basin >= 0), count, replace=False)
    rows, cols = np.divmod(cells, segmentation.grid.shape[1])
    x, y = segmentation.grid.cell_to_world(rows, cols)
    return list(zip(x.tolist(), y.tolist()))


# -- kernels ------------------------------------------------------------------------
def test_segment_clearance_treats_obstacles_as_open_squares():
    passable = np.ones((5, 5), dtype=bool)
    passable[2, 2] = False
    distance = np.ones((5, 5))
    distance[2, 2] = 0.0
    assert segment_clearance(passable, distance, 2.0, 0.0, 2.0, 4.0) < 0      # through it
    assert segment_clearance(passable, distance, 1.5, 0.0, 1.5, 4.0) == 1.0   # along its side
    assert segment_clearance(passable, distance, 1.0, 1.0, 3.0, 3.0) < 0      # across its middle
    passable[:] = True
    passable[1, 2] = passable[2, 1] = False
    # Between two obstacles that touch at a corner: the shared corner is free.
    assert segment_clearance(passable, distance, 1.0, 1.0, 2.0, 2.0) >= 0
    assert segment_clearance(passable, distance, -0.4, 0.0, -0.6, 0.0) < 0    # leaves the map


def test_drop_collinear_keeps_turns_and_reversals():
    rows = np.array([0.0, 1.0, 2.0, 2.0, 2.0, 2.0, 1.0])
    cols = np.array([0.0, 1.0, 2.0, 2.0, 3.0, 4.0, 4.0])
    keep = drop_collinear(rows, cols)
    assert keep.tolist() == [0, 2, 5, 6]
    back = drop_collinear(np.array([0.0, 0.0, 0.0]), np.array([0.0, 3.0, 1.0]))
    assert back.tolist() == [0, 1, 2]


def test_string_pull_stays_free():
    passable = np.ones((10, 10), dtype=bool)
    passable[2:8, 5] = False
    rows = np.array([5.0, 9.0, 9.0, 5.0])
    cols = np.array([2.0, 2.0, 8.0, 8.0])
    keep = string_pull(passable, np.ones((10, 10)), rows, cols)
    assert keep[0] == 0 and keep[-1] == 3 and len(keep) <= 4
    assert_path_free(passable, rows[keep], cols[keep])


def test_bottleneck_is_the_widest_gap():
    passable = np.ones((9, 9), dtype=bool)
    passable[4, :] = False
    passable[4, 1] = True          # a gap of one cell
    passable[4, 6:8] = True        # a wider gap
    distance = np.where(passable, 1.0, 0.0)
    distance[4, 1] = 0.5
    distance[4, 6:8] = 0.8
    best = bottleneck_clearances(passable, distance, np.array([0, 0]), np.array([80, 1]))
    assert best.tolist() == [0.8, 1.0]


def _widest_then_shortest(passable, distance, sources, targets):
    """The best bottleneck and the shortest length at it, plainly: networkx over
    the cells at least as clear as each candidate bottleneck, clearest first."""
    import networkx as nx

    height, width = passable.shape
    for floor in sorted(set(distance[passable].tolist()), reverse=True):
        graph = nx.Graph()
        for r, c in zip(*np.nonzero(passable & (distance >= floor))):
            for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
                rr, cc = r + dr, c + dc
                if 0 <= rr < height and 0 <= cc < width and passable[rr, cc] \
                        and distance[rr, cc] >= floor:
                    graph.add_edge(r * width + c, rr * width + cc, weight=float(np.hypot(dr, dc)))
        graph.add_nodes_from(s for s in sources if distance.flat[s] >= floor)
        graph.add_node("in")
        graph.add_node("out")
        graph.add_edges_from(("in", s, {"weight": 0.0}) for s in sources if s in graph)
        graph.add_edges_from((t, "out", {"weight": 0.0}) for t in targets if t in graph)
        if nx.has_path(graph, "in", "out"):
            return floor, nx.dijkstra_path_length(graph, "in", "out")
    return None, None


@pytest.mark.parametrize("seed", range(8))
def test_widest_cell_path_is_the_widest_then_the_shortest(seed):
    # Blocks of free space of several widths, and salt, so bottlenecks differ.
    rng = np.random.default_rng(seed)
    passable = np.kron(rng.random((6, 7)) > 0.3, np.ones((4, 4), dtype=bool))
    passable &= rng.random(passable.shape) > 0.03
    width = passable.shape[1]
    distance = distance_to_false(passable) * 0.05
    free = np.flatnonzero(passable)
    sources, targets = rng.choice(free, 2, replace=False), rng.choice(free, 3, replace=False)
    window = np.array([0, 0, *passable.shape])
    cells = widest_cell_path(passable, distance, 0.05, sources, targets, window)
    # Told of a far finer resolution, its flood has more buckets than cells and
    # takes a heap instead: the same path.
    assert np.array_equal(widest_cell_path(passable, distance, 1e-4, sources, targets, window),
                          cells)
    floor, length = _widest_then_shortest(passable, distance, sources, targets)
    if floor is None:
        assert cells.size == 0
        return
    rows, cols = np.divmod(cells, width)
    assert cells[0] in sources and cells[-1] in targets and passable.flat[cells].all()
    assert np.all(np.maximum(np.abs(np.diff(rows)), np.abs(np.diff(cols))) == 1)
    assert distance.flat[cells].min() == floor
    assert np.hypot(np.diff(rows), np.diff(cols)).sum() == pytest.approx(length)


@pytest.mark.parametrize("seed", range(6))
def test_the_quick_search_finds_in_its_reach_what_it_finds_in_the_whole_window(seed):
    # The quick search of widest_cell_path settles at most _QUICK_STEPS cells, so
    # it is run in the part of the window it can reach (_quick_window): on open
    # maps far larger than that reach, with ends near and far apart, it must
    # find the same path (or none) as in the whole window.
    from segmap.kernels.paths import _QUICK_STEPS, _cell_search, _quick_window

    rng = np.random.default_rng(seed)
    size = 2 * _QUICK_STEPS + 120
    passable = np.kron(rng.random((size // 8, size // 8)) > 0.12, np.ones((8, 8), dtype=bool))
    passable &= rng.random(passable.shape) > 0.02
    width = passable.shape[1]
    distance = distance_to_false(passable) * 0.05
    free = np.flatnonzero(passable)
    window = np.array([0, 0, *passable.shape])
    found = reduced = 0
    for _ in range(12):
        start = rng.choice(free)
        r, c = divmod(int(start), width)
        spread = int(rng.choice([6, 40, _QUICK_STEPS + 40]))
        near = free[(np.abs(free // width - r) <= spread) & (np.abs(free % width - c) <= spread)]
        sources = np.array([start])
        targets = np.sort(rng.choice(near, min(2, near.size), replace=False))
        floor = float(rng.choice([0.0, 0.1]))
        reach = _quick_window(width, sources, targets, window)
        reduced += max(reach[2] - reach[0], 0) * max(reach[3] - reach[1], 0) < passable.size
        whole = _cell_search(passable, distance, floor, sources, targets, window, _QUICK_STEPS)
        quick = _cell_search(passable, distance, floor, sources, targets, reach, _QUICK_STEPS)
        assert np.array_equal(quick, whole)
        found += whole.size > 0
    assert found and reduced, "the test compares nothing"


def test_clean_repairs_every_step_through_a_wall_and_keeps_the_ends(office_case):
    # A room of the office and the corridor, apart by a wall with a door: polylines
    # from the room to the corridor and back, most of their steps straight through
    # the wall. Every repaired polyline is free, with the same ends, in one call
    # for all its repairs (two in a row where both steps cross the wall).
    segmentation, planner = office_case
    passable = segmentation.passable
    free = np.argwhere(passable)
    # Points on both sides of the wall between the corridor and the rooms above it.
    room = free[(free[:, 0] < 100) & (free[:, 1] > 30) & (free[:, 1] < 100)]
    corridor = free[(free[:, 0] > 125) & (free[:, 0] < 155) & (free[:, 1] > 30)
                    & (free[:, 1] < 100)]
    distance = planner.distance_m
    repaired = 0
    rng = np.random.default_rng(3)
    for _ in range(4):
        a, b, c = room[rng.integers(len(room))], corridor[rng.integers(len(corridor))], \
            room[rng.integers(len(room))]
        rows = np.array([a[0], b[0], c[0]], dtype=float) + 0.25
        cols = np.array([a[1], b[1], c[1]], dtype=float) - 0.25
        blocked = [segment_clearance(passable, distance, rows[k], cols[k], rows[k + 1],
                                     cols[k + 1]) < 0 for k in range(2)]
        fixed_r, fixed_c = planner.clean(rows, cols)
        assert (fixed_r[0], fixed_c[0]) == (rows[0], cols[0])
        assert (fixed_r[-1], fixed_c[-1]) == (rows[-1], cols[-1])
        assert_path_free(passable, fixed_r, fixed_c)
        repaired += sum(blocked)
        if any(blocked):
            assert fixed_r.size > 3, "a step through the wall was kept"
    assert repaired, "no step went through the wall: the test repairs nothing"
    # A path whose points are not free, or in parts of the free space apart, is an internal
    # error, said in one line.
    inside_wall = np.argwhere(~passable & (np.arange(passable.shape[0])[:, None] == 118))[0]
    with pytest.raises(SegmapError, match="internal: .* is not free"):
        planner.clean(np.array([room[0][0], inside_wall[0]], dtype=float),
                      np.array([room[0][1], inside_wall[1]], dtype=float))


# -- convergence and edge paths -------------------------------------------------------
@pytest.mark.parametrize("case", CASES)
def test_every_edge_path_is_free_and_runs_centre_to_centre(case, request):
    segmentation, planner = request.getfixturevalue(case)
    record = paths_record(segmentation, planner)
    grid = segmentation.grid
    assert record["frame_id"] == "map" and record["resolution"] == grid.resolution
    # The image's own origin, which the segmentation's crop of it does not move.
    assert record["origin"] == pytest.approx(list(image_origin(grid)), abs=1e-9)
    regions = {r.id: r for r in segmentation.regions}
    assert record["edges"], "the map has no edge"
    for edge in record["edges"]:
        assert set(edge) == {"from", "to", "length_m", "min_clearance_m", "poses"}
        rows, cols = world_to_rows_cols(grid, edge["poses"])
        assert_path_free(segmentation.passable, rows, cols)
        poses = np.asarray(edge["poses"])
        assert edge["length_m"] == pytest.approx(
            np.hypot(*np.diff(poses, axis=0).T).sum(), abs=1e-4)
        assert edge["min_clearance_m"] > 0
        for end, region_id in ((poses[0], edge["from"]), (poses[-1], edge["to"])):
            centre = regions[region_id]
            assert end == pytest.approx([centre.x, centre.y], abs=1e-6)


@pytest.mark.parametrize("case", CASES)
def test_convergence_paths_climb_to_their_basin_mode(case, request):
    segmentation, planner = request.getfixturevalue(case)
    grid, working = segmentation.grid, segmentation.working
    rng = np.random.default_rng(3)
    for cell in rng.choice(np.flatnonzero(planner.descent_basin >= 0), 25, replace=False):
        row, col = divmod(int(cell), grid.shape[1])
        path = planner.convergence_path(row, col)
        assert (path.rows[0], path.cols[0]) == (row, col)
        basin = int(planner.descent_basin[cell])
        assert basin == segmentation.basin_labels[row, col]
        mode_row, mode_col = working.cell_centres(segmentation.mean_shift.basin_mode[basin])
        if free_at(segmentation.passable, [mode_row], [mode_col])[0]:
            assert np.hypot(path.rows[-1] - mode_row, path.cols[-1] - mode_col) <= working.factor
        assert path.regions == [int(segmentation.labels[row, col])]
        assert_path_free(segmentation.passable, path.rows, path.cols)


# -- routes ------------------------------------------------------------------------------
@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("cost", ["length", "clearance"])
def test_routes_are_free_and_reverse_to_the_same_regions(case, cost, request):
    segmentation, planner = request.getfixturevalue(case)
    points = random_free_points(segmentation, planner, 24, seed=11)
    for start, goal in zip(points[::2], points[1::2]):
        there = planner.route(start, goal, cost=cost)
        back = planner.route(goal, start, cost=cost)
        assert back.regions == there.regions[::-1]
        for route, (a, b) in ((there, (start, goal)), (back, (goal, start))):
            assert_path_free(segmentation.passable, route.rows, route.cols)
            assert route.poses[0] == pytest.approx(a) and route.poses[-1] == pytest.approx(b)
            assert route.length_m >= np.hypot(b[0] - a[0], b[1] - a[1]) - 1e-9
            assert 0 < route.min_clearance_m <= segmentation.distance_m.max()
            row, col = segmentation.grid.world_to_cell(*a)
            assert route.regions[0] == segmentation.labels[row, col]


def test_route_through_modes_is_the_papers_path(office_case):
    segmentation, planner = office_case
    start, goal = (2.0, 2.0), (20.0, 11.0)
    cut = planner.route(start, goal)
    literal = planner.route(start, goal, through_modes=True)
    assert literal.regions == cut.regions
    assert literal.length_m >= cut.length_m
    assert_path_free(segmentation.passable, literal.rows, literal.cols)
    # The literal path passes every visited basin's mode.
    working = segmentation.working
    for basin in literal.basins:
        mode_row, mode_col = working.cell_centres(segmentation.mean_shift.basin_mode[basin])
        assert distance_to_polyline(mode_row, mode_col, literal.rows, literal.cols) < 1e-9


def test_route_from_a_fill_labelled_cell_reaches_the_safe_area_first(office_case):
    segmentation, planner = office_case
    grid = segmentation.grid
    # The fill-labelled cell farthest from the safe area (by its free path).
    length = planner.descent(planner.open_cells)[1]
    cell = int(planner.open_cells[np.argmax(np.where(np.isfinite(length), length, -1))])
    row, col = divmod(cell, grid.shape[1])
    assert segmentation.passable[row, col] and planner.descent([cell])[1][0] > 3
    start = grid.cell_to_world(row, col)
    route = planner.route(start, grid.cell_to_world(20 + 40, 20 + 300))
    assert_path_free(segmentation.passable, route.rows, route.cols)
    assert route.regions[0] == segmentation.labels[row, col]


def test_route_in_one_basin_is_short(office_case):
    segmentation, planner = office_case
    grid = segmentation.grid
    start, goal = grid.cell_to_world(40, 40), grid.cell_to_world(40, 50)
    route = planner.route(start, goal)
    assert route.length_m < 3 * np.hypot(goal[0] - start[0], goal[1] - start[1])


@pytest.mark.parametrize("point, message", [
    ((-1.0, 1.0), "outside the map"),
    ((100.0, 1.0), "outside the map"),
    ((1.0 + 0.05 * 3.5, 0.05 * 3.5), "in an obstacle"),
])
def test_bad_points_are_refused(office_case, point, message):
    segmentation, planner = office_case
    good = segmentation.grid.cell_to_world(40, 40)
    with pytest.raises(SegmapError, match=message):
        planner.route(point, good)
    with pytest.raises(SegmapError, match=message.replace("start", "goal")):
        planner.route(good, point)


def sealed_map():
    """Two buildings that never connect, and a sealed pocket too small for a region."""
    cells = np.full((200, 420), FREE, dtype=np.uint8)
    walls_around(cells, 3)
    box(cells, 0, 205, 200, 215)
    box(cells, 130, 290, 180, 340)
    box(cells, 150, 310, 160, 320, FREE)
    return OccupancyGrid(cells, 0.05)


def test_unreachable_points_are_refused():
    segmentation = segment(sealed_map(), Params())
    planner = Planner.from_segmentation(segmentation)
    grid = segmentation.grid
    left, right, pocket = (grid.cell_to_world(100, 100), grid.cell_to_world(50, 300),
                           grid.cell_to_world(155, 315))
    with pytest.raises(SegmapError, match="no region reaches"):
        planner.route(pocket, right)
    with pytest.raises(SegmapError, match="do not connect"):
        planner.route(left, right)
    assert planner.route(right, grid.cell_to_world(100, 380)).length_m > 0


def table_with_a_hole():
    """A room with a round table (clutter) whose middle the scan saw as free: a pocket
    of free space labelled with the room that no free path reaches."""
    cells = np.full((160, 200), FREE, dtype=np.uint8)
    walls_around(cells, 3)
    rows, cols = np.mgrid[:160, :200]
    cells[(rows - 80) ** 2 + (cols - 100) ** 2 <= 10 ** 2] = OCCUPIED
    cells[86:88, 104:106] = FREE
    return OccupancyGrid(cells, 0.05)


def test_a_pocket_inside_clutter_is_refused_as_not_connected():
    # The mean-shift looks through clutter, so the pocket's working cell is on
    # convergence paths and its pose lies in the pocket: the planner used to
    # stop there with "internal: no free path between (86.5, 104.5) and ...".
    segmentation = segment(table_with_a_hole(), Params())
    grid = segmentation.grid
    assert (segmentation.labels[86:88, 104:106] > 0).all()
    render_outputs(segmentation, include_timings=False)
    planner = Planner.from_segmentation(segmentation)
    for cell in ((86, 104), (87, 105)):
        with pytest.raises(SegmapError, match="parts of the free space that do not connect"):
            planner.route(grid.cell_to_world(*cell), grid.cell_to_world(20, 20))
    route = planner.route(grid.cell_to_world(75, 80), grid.cell_to_world(85, 120))
    assert_path_free(segmentation.passable, route.rows, route.cols)


def test_free_space_that_no_region_holds_still_carries_a_route():
    # Two rooms joined only by a gap narrower than sliver_width, which belongs
    # to no region: the basin graph does not join them, the free space does.
    cells = np.full((120, 241), FREE, dtype=np.uint8)
    walls_around(cells, 3)
    box(cells, 0, 90, 120, 151)
    box(cells, 58, 90, 60, 151, FREE)
    segmentation = segment(OccupancyGrid(cells, 0.05), Params())
    assert (segmentation.labels[58:60, 100:140] == 0).any()
    planner = Planner.from_segmentation(segmentation)
    grid = segmentation.grid
    start, goal = grid.cell_to_world(60, 50), grid.cell_to_world(60, 190)
    route = planner.route(start, goal)
    assert_path_free(segmentation.passable, route.rows, route.cols)
    assert route.regions == [segmentation.labels[60, 50], segmentation.labels[60, 190]]
    assert route.poses[0] == pytest.approx(start) and route.poses[-1] == pytest.approx(goal)


@pytest.mark.parametrize("make", [office, lambda resolution: speckled_office(resolution)])
def test_every_basin_border_has_an_edge_path_at_the_working_resolution(make):
    # At the working resolution the working cells are the map's cells; cells
    # the fill gave a basin have no convergence chain and must not seed the
    # descent, or their borders get no edge path and a region's basins may
    # not connect ("internal: basins i and j of region k do not connect").
    segmentation = segment(make(resolution=0.1), Params())
    assert segmentation.working.factor == 1
    planner = Planner.from_segmentation(segmentation)
    assert planner.basin_graph.number_of_edges() == planner.basin_borders["a"].size > 0
    assert np.isfinite(planner.border_length).all()
    assert len(paths_record(segmentation, planner)["edges"]) == len(planner.region_crossings())


# -- the output folder ------------------------------------------------------------------
def test_planner_from_folder_gives_the_same_routes(office_case, tmp_path):
    segmentation, planner = office_case
    write_segmentation(segmentation, tmp_path)
    again = Planner.from_folder(tmp_path, segmentation.grid)
    # routing.npz keeps each successor as a step from its cell, and the cells without one.
    assert np.array_equal(again.next_cell, planner.next_cell) and (planner.next_cell < 0).any()
    for start, goal in zip(*[iter(random_free_points(segmentation, planner, 10, seed=5))] * 2):
        a, b = planner.route(start, goal), again.route(start, goal)
        assert np.array_equal(a.poses, b.poses) and a.regions == b.regions


def test_planner_from_folder_refuses_another_map(office_case, tmp_path):
    segmentation, _ = office_case
    write_segmentation(segmentation, tmp_path)
    other = OccupancyGrid(segmentation.grid.cells[:, ::-1].copy(), segmentation.grid.resolution)
    with pytest.raises(SegmapError, match="another map"):
        Planner.from_folder(tmp_path, other)
    (tmp_path / "routing.npz").unlink()
    with pytest.raises(SegmapError, match="no routing.npz"):
        Planner.from_folder(tmp_path, segmentation.grid)
    with pytest.raises(SegmapError, match="no such folder"):
        Planner.from_folder(tmp_path / "missing", segmentation.grid)


def test_output_folder_lists_the_graph_and_path_files(office_case):
    segmentation, _ = office_case
    files = render_outputs(segmentation, include_timings=False)
    for name in ("graph.graphml", "regions.geojson", "paths.json", "routing.npz"):
        assert name in files
    assert list(files)[-1] == "segmentation.json"
    assert routing_npz_bytes(segmentation) == files["routing.npz"]
    record = json.loads(files["paths.json"])
    assert len(record["edges"]) == segmentation.n_regions - 1  # the office is a tree


DETERMINISM_SCRIPT = """
import hashlib, sys
sys.path.insert(0, {tests!r})
from synthetic import office, with_unknown_border
from segmap.api import segment
from segmap.writers import render_outputs
files = render_outputs(segment(with_unknown_border(office())), include_timings=False)
for name in ("graph.graphml", "regions.geojson", "paths.json", "routing.npz"):
    print(name, hashlib.sha256(files[name]).hexdigest())
"""


def test_outputs_are_identical_on_one_and_two_threads():
    script = DETERMINISM_SCRIPT.format(tests=str(REPO / "tests"))
    digests = []
    for threads in ("1", "2"):
        env = {**os.environ, "NUMBA_NUM_THREADS": threads}
        done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                              text=True, check=True, timeout=300)
        digests.append(done.stdout)
    assert digests[0] == digests[1] and digests[0].count("\n") == 4


def test_a_map_without_regions_still_writes_every_file():
    grid = OccupancyGrid(np.ones((40, 50), dtype=np.uint8), 0.05)
    files = render_outputs(segment(grid, Params()), include_timings=False)
    assert json.loads(files["paths.json"])["edges"] == []
    assert json.loads(files["regions.geojson"])["features"] == []
    planner = Planner.from_segmentation(segment(grid, Params()))
    with pytest.raises(SegmapError, match="obstacle"):
        planner.route((0.5, 0.5), (1.0, 1.0))


@pytest.mark.parametrize("changes", [{"labelling": "safe"}, {"unknown": "free"},
                                     {"working_resolution": 0.15}])
def test_routes_under_other_parameters(changes):
    segmentation = segment(with_unknown_border(office()), Params().replace(**changes))
    planner = Planner.from_segmentation(segmentation)
    points = random_free_points(segmentation, planner, 8, seed=2)
    for start, goal in zip(points[::2], points[1::2]):
        route = planner.route(start, goal)
        assert_path_free(segmentation.passable, route.rows, route.cols)
        assert planner.route(goal, start).regions == route.regions[::-1]


def test_each_region_centre_comes_from_its_nearest_mode():
    # The representative of a region is the basin whose mode lies nearest to the region's
    # centre, the first listed of equally near ones: checked region by region against the
    # vectorised choice, on a map whose regions hold many basins each.
    from segmap.paths import representative_basins

    result = segment(office(), Params())
    ms, working = result.mean_shift, result.working
    assert any(len(region.basins) > 1 for region in result.regions)
    chosen = representative_basins(result)
    for region, basin in zip(result.regions, chosen.tolist()):
        rows, cols = working.cell_centres(ms.basin_mode[np.asarray(region.basins)])
        gaps = np.hypot(rows - region.row, cols - region.col)
        assert basin in region.basins
        assert basin == region.basins[int(np.argmin(gaps))]
