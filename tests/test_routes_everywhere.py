"""The planner, the graph and every output on any valid map (issue 13, item 4).

On every map in ../shared, on random crops of them and on random synthetic
maps: every output file is written, every edge path of paths.json is free,
and between any two region centres there is a free route where the free
space connects them and a clean one-line SegmapError where it does not.
"""

import itertools
import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import SHARED
from segmap.api import segment
from segmap.errors import SegmapError
from segmap.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from segmap.io import load_map
from segmap.params import Params
from segmap.paths import Planner
from segmap.writers import render_outputs

from freespace import assert_path_free

#: Region pairs routed per map: all of them up to this many, else a sample.
MAX_PAIRS = 40
#: Parameter sets the random maps are segmented with: the defaults, and each
#: switch that changes what the planner sees (unknown space as free, free
#: cells or safe cells only labelled, no fusion, a working grid as fine as
#: the map).
PRESETS = [Params(), Params(unknown="free"), Params(labelling="free"), Params(labelling="safe"),
           Params(fusion_ratio=None, stem_ratio=None), Params(working_resolution=None)]


def check_everything(grid, params=None, max_pairs=MAX_PAIRS, seed=0):
    """Segment ``grid``, write every output and route between region centres."""
    segmentation = segment(grid, params or Params())
    grid = segmentation.grid  # cut to its known cells: the frame of every array below
    files = render_outputs(segmentation, include_timings=False)
    passable = segmentation.passable
    planner = Planner.from_segmentation(segmentation)
    crossings = planner.region_crossings()
    assert len(json.loads(files["paths.json"])["edges"]) == len(crossings)
    for crossing in crossings:
        # The edge path itself: the file's poses are rounded to micrometres,
        # which moves a point on a cell's side off it in a rotated frame.
        path = planner.region_edge_path(crossing["a"], crossing["b"])
        assert_path_free(passable, path.rows, path.cols, samples_per_cell=4)
    regions = segmentation.regions
    pairs = list(itertools.combinations(range(len(regions)), 2))
    if len(pairs) > max_pairs:
        pick = np.random.default_rng(seed).choice(len(pairs), max_pairs, replace=False)
        pairs = [pairs[k] for k in sorted(pick)]
    width = grid.shape[1]
    for n, (i, j) in enumerate(pairs):
        a, b = regions[i], regions[j]
        start, goal = (a.x, a.y), (b.x, b.y)
        cells = [int(r) * width + int(c) for r, c in (grid.world_to_cell(*start),
                                                      grid.world_to_cell(*goal))]
        connected = planner.component.ravel()[cells[0]] == planner.component.ravel()[cells[1]]
        cost = ("clearance", "length")[n % 2]
        if not connected:
            with pytest.raises(SegmapError, match="do not connect") as error:
                planner.route(start, goal, cost=cost)
            assert "\n" not in str(error.value)
            continue
        route = planner.route(start, goal, cost=cost)
        assert_path_free(passable, route.rows, route.cols, samples_per_cell=4)
        assert route.poses[0] == pytest.approx(start) and route.poses[-1] == pytest.approx(goal)
        assert route.regions[0] == a.id and route.regions[-1] == b.id
    return segmentation


# -- random synthetic maps ------------------------------------------------------------
@st.composite
def occupancy_maps(draw):
    """Small maps of every kind: salt noise, boxes of all three states, walls with
    gaps, blocky random terrain; at a resolution coarser than, equal to or
    finer than the default working grid's."""
    height = draw(st.integers(8, 140))
    width = draw(st.integers(8, 140))
    kind = draw(st.sampled_from(["salt", "boxes", "walls", "terrain"]))
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    resolution = draw(st.sampled_from([0.04, 0.05, 0.1, 0.2]))
    cells = np.full((height, width), FREE, dtype=np.uint8)
    if kind == "salt":
        cells[rng.random(cells.shape) < draw(st.floats(0.0, 0.4))] = OCCUPIED
    elif kind == "boxes":
        for _ in range(draw(st.integers(1, 30))):
            r, c = rng.integers(0, height), rng.integers(0, width)
            cells[r:r + rng.integers(1, 20), c:c + rng.integers(1, 20)] = \
                rng.choice([OCCUPIED, UNKNOWN, FREE])
    elif kind == "walls":
        for _ in range(draw(st.integers(1, 8))):
            if rng.random() < 0.5:
                r = rng.integers(0, height)
                cells[r, :] = OCCUPIED
                for _ in range(rng.integers(0, 4)):
                    c = rng.integers(0, width)
                    cells[r, c:c + rng.integers(1, 25)] = FREE
            else:
                c = rng.integers(0, width)
                cells[:, c] = OCCUPIED
                for _ in range(rng.integers(0, 4)):
                    r = rng.integers(0, height)
                    cells[r:r + rng.integers(1, 25), c] = FREE
        cells[rng.random(cells.shape) < 0.03] = OCCUPIED
    else:
        block = int(rng.integers(2, 8))
        coarse = rng.random((height // block + 1, width // block + 1))
        field = np.kron(coarse, np.ones((block, block)))[:height, :width]
        cells[field < 0.3] = OCCUPIED
        cells[field > 0.9] = UNKNOWN
        cells[rng.random(cells.shape) < 0.02] = OCCUPIED
    return OccupancyGrid(cells, resolution, (draw(st.floats(-50, 50)), draw(st.floats(-50, 50)),
                                             draw(st.sampled_from([0.0, 0.5, -2.0]))))


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(grid=occupancy_maps(), params=st.sampled_from(PRESETS))
def test_random_maps_route_between_all_region_centres(grid, params):
    check_everything(grid, params, max_pairs=30)


# -- the shared maps ------------------------------------------------------------------
def _shared_maps():
    """(id, path, load options) of every map in ../shared: the benchmark's three
    variants (bare images), the ROS maps and the real maps (their yamls)."""
    found = []
    benchmark = SHARED / "datasets" / "ipa_benchmark"
    for variant in ("maps", "maps_furnished", "maps_trashbins"):
        for path in sorted((benchmark / variant).glob("*.png")):
            found.append((f"{variant}/{path.stem}", path, {"resolution": 0.05, "free_above": 250}))
    for folder in ("ros_maps", "real_maps"):
        for path in sorted((SHARED / "datasets" / folder).glob("*/*.yaml")):
            found.append((f"{folder}/{path.parent.name}/{path.stem}", path, {}))
    return found


SHARED_MAPS = _shared_maps()
ABSENT = "shared data absent: ../shared/datasets (CI always has it)"


def _load_or_skip(path, options):
    if not path.exists():
        pytest.skip(f"shared data absent: {path} (CI always has it)")
    try:
        return load_map(path, **options)
    except SegmapError as error:
        # The shared folders also hold broken maps, for the loader's tests.
        pytest.skip(f"not a valid map: {error}")


@pytest.mark.skipif(not SHARED_MAPS, reason=ABSENT)
@pytest.mark.parametrize("name, path, options", SHARED_MAPS, ids=[m[0] for m in SHARED_MAPS])
def test_every_shared_map_routes_between_region_centres(name, path, options):
    check_everything(_load_or_skip(path, options))


@pytest.mark.skipif(not SHARED_MAPS, reason=ABSENT)
@pytest.mark.parametrize("name, path, options", SHARED_MAPS, ids=[m[0] for m in SHARED_MAPS])
def test_random_crops_of_shared_maps_route_between_region_centres(name, path, options):
    grid = _load_or_skip(path, options)
    rng = np.random.default_rng(sum(map(ord, name)))
    height, width = grid.shape
    for _ in range(2):
        h = int(rng.integers(min(height, 60), min(height, 400) + 1))
        w = int(rng.integers(min(width, 60), min(width, 400) + 1))
        r, c = int(rng.integers(0, height - h + 1)), int(rng.integers(0, width - w + 1))
        crop = OccupancyGrid(grid.cells[r:r + h, c:c + w].copy(), grid.resolution, grid.origin)
        check_everything(crop, max_pairs=15, seed=r * width + c)
