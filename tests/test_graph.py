"""The region graph, graph.graphml and regions.geojson (issue 4)."""

import io
import json
import math

import networkx as nx
import numpy as np
import pytest
import shapely
from scipy import ndimage
from shapely.geometry import Point, shape

from conftest import shared_path
from segmap.api import segment
from segmap.borders import border_pairs
from segmap.graph import (EDGE_ATTRIBUTES, NODE_ATTRIBUTES, graphml_bytes,
                          regions_geojson, topological_graph)
from segmap.grid import FREE, OccupancyGrid
from segmap.io import load_map
from segmap.kernels.outlines import label_outlines
from segmap.params import Params
from segmap.paths import Planner

from synthetic import box, office, walls_around, with_unknown_border

EIGHT = np.ones((3, 3), dtype=bool)


def two_buildings():
    """Two free spaces that never connect, each with rooms, and a sealed pocket."""
    cells = np.full((200, 420), FREE, dtype=np.uint8)
    walls_around(cells, 3)
    box(cells, 0, 205, 200, 215)                 # the wall between the two buildings
    box(cells, 0, 100, 120, 104)                 # a room wall with a door below it
    box(cells, 130, 290, 180, 340)               # the sealed pocket's walls (not clutter) ...
    box(cells, 150, 310, 160, 320, FREE)         # ... and its inside, too small for a region
    return OccupancyGrid(cells, 0.05, (1.0, -2.0, 0.0))


def room_with_pillar(yaw=0.0):
    """One room with a small pillar in the middle, in a rotated frame."""
    cells = np.full((160, 180), FREE, dtype=np.uint8)
    walls_around(cells, 3)
    box(cells, 65, 75, 90, 100)                  # large enough not to count as clutter
    return OccupancyGrid(cells, 0.05, (-3.0, 2.0, yaw))


def build(grid, params=None):
    segmentation = segment(grid, params or Params())
    planner = Planner.from_segmentation(segmentation)
    return segmentation, planner, topological_graph(segmentation, planner)


@pytest.fixture(scope="module")
def office_case():
    return build(with_unknown_border(office()))


@pytest.fixture(scope="module")
def buildings_case():
    return build(two_buildings())


@pytest.fixture(scope="module")
def benchmark_case():
    path = shared_path("datasets", "ipa_benchmark", "maps", "lab_ipa.png")
    return build(load_map(path, free_above=250))


CASES = ["office_case", "buildings_case", "benchmark_case"]


def touching_region_pairs(labels, passable):
    """Pairs of regions whose free cells are 8-neighbours, found by shifting the label image."""
    labels = np.where(passable, labels, 0)
    pairs = set()
    for da, db in (((slice(None), slice(None, -1)), (slice(None), slice(1, None))),
                   ((slice(None, -1), slice(None)), (slice(1, None), slice(None))),
                   ((slice(None, -1), slice(None, -1)), (slice(1, None), slice(1, None))),
                   ((slice(None, -1), slice(1, None)), (slice(1, None), slice(None, -1)))):
        a, b = labels[da], labels[db]
        hit = (a != b) & (a > 0) & (b > 0)
        pairs.update(zip(np.minimum(a[hit], b[hit]).tolist(), np.maximum(a[hit], b[hit]).tolist()))
    return pairs


@pytest.mark.parametrize("case", CASES)
def test_nodes_carry_the_region_table(case, request):
    segmentation, _, graph = request.getfixturevalue(case)
    assert sorted(graph.nodes) == [r.id for r in segmentation.regions]
    for region in segmentation.regions:
        data = graph.nodes[region.id]
        assert set(data) == {name for name, _ in NODE_ATTRIBUTES}
        assert data["id"] == region.id and data["n_cells"] == region.n_cells
        assert data["x"] == pytest.approx(region.x, abs=1e-6)
        assert data["area_m2"] == pytest.approx(region.area_m2, abs=1e-6)
        for name, kind in NODE_ATTRIBUTES:
            assert type(data[name]) is kind


@pytest.mark.parametrize("case", CASES)
def test_edges_exactly_where_regions_touch(case, request):
    segmentation, _, graph = request.getfixturevalue(case)
    labels, grid = segmentation.labels, segmentation.grid
    expected = touching_region_pairs(labels, segmentation.passable)
    assert {tuple(sorted(e)) for e in graph.edges} == expected
    for a, b, data in graph.edges(data=True):
        assert set(data) == {name for name, _ in EDGE_ATTRIBUTES}
        assert data["border_cells"] >= 2
        assert data["length_m"] > 0 and data["passage_width_m"] > 0
        # The passage lies between two 8-neighbour cells, one of each region.
        row, col = grid.world_to_fractional_cell(data["passage_x"], data["passage_y"])
        cells = {(int(math.floor(row + s)), int(math.floor(col + t)))
                 for s in (0.0, 0.5, 1.0) for t in (0.0, 0.5, 1.0)}
        seen = {int(labels[r, c]) for r, c in cells
                if 0 <= r < labels.shape[0] and 0 <= c < labels.shape[1]}
        assert {a, b} <= seen


@pytest.mark.parametrize("case", CASES)
def test_graph_components_are_the_free_space_components_holding_regions(case, request):
    segmentation, _, graph = request.getfixturevalue(case)
    free_components, _ = ndimage.label(segmentation.passable, structure=EIGHT)
    labels = segmentation.labels
    # The free-space component of each region: its free cells lie in exactly
    # one (clutter labelled with the region is not free space).
    component_of = {}
    for region in segmentation.regions:
        found = np.unique(free_components[(labels == region.id) & segmentation.passable])
        assert found.size == 1 and found[0] > 0
        component_of[region.id] = int(found[0])
    graph_components = [frozenset(c) for c in nx.connected_components(graph)]
    by_free = {}
    for region_id, component in component_of.items():
        by_free.setdefault(component, set()).add(region_id)
    assert sorted(map(sorted, graph_components)) == sorted(map(sorted, by_free.values()))


def test_two_buildings_give_two_graph_components(buildings_case):
    segmentation, _, graph = buildings_case
    assert nx.number_connected_components(graph) == 2
    assert segmentation.n_regions >= 2


def test_border_pairs_pick_the_clearest_crossing():
    labels = np.array([[0, 0, 1, 1],
                       [0, 0, 1, 1],
                       [0, 0, 1, 1]])
    distance = np.array([[1.0, 1.0, 1.0, 1.0],
                         [1.0, 3.0, 2.0, 1.0],
                         [1.0, 1.0, 1.0, 1.0]])
    pairs = border_pairs(labels, distance)
    assert pairs["a"].tolist() == [0] and pairs["b"].tolist() == [1]
    assert (pairs["cell_a"][0], pairs["cell_b"][0]) == (5, 6)
    assert pairs["clearance"][0] == 2.0
    assert pairs["border_cells"][0] == 6


def test_border_pairs_break_ties_as_a_sort_by_clearance_diagonal_and_cells_would():
    # The crossing of each pair is the first of its touching cells sorted by highest clearance,
    # straight before diagonal, then by the two cells (a scan per pair stands in for the sort).
    from segmap.borders import touching_pairs

    rng = np.random.default_rng(7)
    for _ in range(200):
        height, width = rng.integers(2, 30, 2)
        labels = rng.integers(-1, rng.integers(2, 9), (height, width)).astype(np.int32)
        distance = np.round(rng.random(labels.shape) * 3, 1)  # many equal clearances
        a, b, cell_a, cell_b, diagonal = touching_pairs(labels)
        if a.size == 0:
            continue
        pairs = border_pairs(labels, distance)
        flat = distance.ravel()
        key = a * (max(a.max(), b.max()) + 1) + b
        order = np.lexsort((cell_b, cell_a, diagonal, -np.minimum(flat[cell_a], flat[cell_b]), key))
        first = order[np.r_[True, key[order][1:] != key[order][:-1]]]
        assert pairs["cell_a"].tolist() == cell_a[first].tolist()
        assert pairs["cell_b"].tolist() == cell_b[first].tolist()


@pytest.mark.parametrize("case", ["office_case", "benchmark_case"])
def test_graphml_reads_back_unchanged(case, request):
    _, _, graph = request.getfixturevalue(case)
    data = graphml_bytes(graph)
    back = nx.read_graphml(io.BytesIO(data), node_type=int)
    # The reader adds empty defaults of its own to the graph's attributes.
    assert {k: v for k, v in back.graph.items()
            if k not in ("node_default", "edge_default")} == graph.graph
    assert list(back.nodes) == list(graph.nodes)
    assert nx.utils.edges_equal(back.edges, graph.edges)
    for node, attributes in graph.nodes(data=True):
        assert back.nodes[node] == attributes
        assert all(type(back.nodes[node][k]) is type(v) for k, v in attributes.items())
    for u, v, attributes in graph.edges(data=True):
        assert back.edges[u, v] == attributes
    # Without node_type only the keys change (GraphML ids are strings).
    plain = nx.read_graphml(io.BytesIO(data))
    assert {int(n): d for n, d in plain.nodes(data=True)} == dict(graph.nodes(data=True))
    text = data.decode()
    assert 'attr.name="n_cells" attr.type="long"' in text
    assert 'attr.name="passage_width_m" attr.type="double"' in text


@pytest.mark.parametrize("case", CASES)
def test_geojson_polygons_are_valid_and_hold_the_region_area(case, request):
    segmentation, _, _ = request.getfixturevalue(case)
    collection = json.loads(json.dumps(regions_geojson(segmentation)))
    assert collection["type"] == "FeatureCollection"
    features = {f["id"]: f for f in collection["features"]}
    assert sorted(features) == [r.id for r in segmentation.regions]
    for region in segmentation.regions:
        feature = features[region.id]
        geometry = shape(feature["geometry"])
        assert geometry.is_valid
        assert geometry.area == pytest.approx(region.area_m2, rel=1e-9, abs=1e-6)
        assert feature["properties"]["n_cells"] == region.n_cells
        for polygon in getattr(geometry, "geoms", [geometry]):
            assert polygon.exterior.is_ccw
            assert all(not ring.is_ccw for ring in polygon.interiors)


@pytest.mark.parametrize("yaw", [0.0, 0.7])
def test_geojson_has_holes_and_follows_the_map_frame(yaw):
    # Without furniture labelling, which would give the pillar to the room.
    segmentation = segment(room_with_pillar(yaw), Params(labelling="free"))
    grid = segmentation.grid
    geometries = {f["id"]: shape(f["geometry"]) for f in regions_geojson(segmentation)["features"]}
    union = shapely.union_all(list(geometries.values()))
    assert union.area == pytest.approx((segmentation.labels > 0).sum() * grid.resolution ** 2)
    # The pillar is a hole of the free space, and every labelled cell centre
    # lies inside its own region's polygon, in the rotated world frame.
    pillar_x, pillar_y = grid.cell_to_world(77.0, 87.0)
    assert not union.contains(Point(pillar_x, pillar_y))
    assert union.geom_type == "Polygon" and len(union.interiors) == 1
    rows, cols = np.nonzero(segmentation.labels > 0)
    pick = np.linspace(0, rows.size - 1, 200).astype(int)
    xs, ys = grid.cell_to_world(rows[pick], cols[pick])
    for x, y, r, c in zip(xs, ys, rows[pick], cols[pick]):
        assert geometries[int(segmentation.labels[r, c])].contains(Point(x, y))


def _border_pairs_on_slices(labels, distance):
    """border_pairs written plainly: every 8-neighbour pair from 2-D slices, then a
    Python dict per pair (the clearest crossing, ties side-by-side first, then
    lowest cells; the set of cells of either label touching the other)."""
    height, width = labels.shape
    best, cells = {}, {}
    for diagonal, (dr, dc) in ((False, (0, 1)), (False, (1, 0)), (True, (1, 1)), (True, (1, -1))):
        for r in range(height):
            for c in range(width):
                rr, cc = r + dr, c + dc
                if not (0 <= rr < height and 0 <= cc < width):
                    continue
                la, lb = int(labels[r, c]), int(labels[rr, cc])
                if la == lb or la < 0 or lb < 0:
                    continue
                ia, ib = r * width + c, rr * width + cc
                if la > lb:
                    la, lb, ia, ib = lb, la, ib, ia
                clearance = min(distance[r, c], distance[rr, cc])
                rank = (-clearance, diagonal, ia, ib)
                if (la, lb) not in best or rank < best[(la, lb)][0]:
                    best[(la, lb)] = (rank, ia, ib, clearance)
                cells.setdefault((la, lb), set()).update((ia, ib))
    pairs = sorted(best)
    return {"a": np.array([a for a, _ in pairs], dtype=np.int64),
            "b": np.array([b for _, b in pairs], dtype=np.int64),
            "cell_a": np.array([best[p][1] for p in pairs], dtype=np.int64),
            "cell_b": np.array([best[p][2] for p in pairs], dtype=np.int64),
            "clearance": np.array([best[p][3] for p in pairs], dtype=np.float64),
            "border_cells": np.array([len(cells[p]) for p in pairs], dtype=np.int64)}


@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (9, 1), (2, 2), (7, 11), (24, 5), (5, 24)])
def test_border_pairs_match_a_plain_count_on_any_shape(shape):
    rng = np.random.default_rng(sum(shape))
    for trial in range(12):
        labels = rng.integers(-1, 1 + trial % 5, size=shape).astype(np.int32)
        if trial % 2:   # blocks, so that pairs have long borders
            labels = np.repeat(np.repeat(labels, 3, axis=0), 3, axis=1)[:shape[0], :shape[1]]
        distance = rng.integers(0, 3, size=labels.shape).astype(np.float64)
        found, expected = border_pairs(labels, distance), _border_pairs_on_slices(labels, distance)
        for key, values in expected.items():
            assert found[key].dtype == values.dtype and np.array_equal(found[key], values), key


def _union_of_cells(labels, label):
    """A label's cells as a shapely union of unit squares, in the (x = col, y = -row) frame."""
    rows, cols = np.nonzero(labels == label)
    return shapely.union_all(shapely.box(cols, -rows - 1.0, cols + 1.0, -rows)).simplify(0.0)


def _polygons_of_outlines(labels):
    """label -> list of shapely polygons built from label_outlines' rings (same frame)."""
    corners, starts, ring_label, ring_piece, ring_area = label_outlines(labels)
    rings = {}
    for k in range(ring_label.size):
        xy = [(float(c), -float(r)) for r, c in corners[starts[k]:starts[k + 1]]]
        rings.setdefault(int(ring_label[k]), {}).setdefault(int(ring_piece[k]), []).append(
            (ring_area[k], xy))
    polygons = {}
    for label, pieces in rings.items():
        for piece in pieces.values():
            shells = [xy for area, xy in piece if area > 0]
            assert len(shells) == 1, "one outer boundary per 4-connected piece"
            polygons.setdefault(label, []).append(
                shapely.Polygon(shells[0], [xy for area, xy in piece if area < 0]))
    return polygons


@pytest.mark.parametrize("seed", range(4))
def test_outlines_are_the_union_of_the_cells_as_valid_polygons(seed):
    # Random labels make every case: pieces touching at corners, holes touching
    # the outer boundary or each other at a corner, holes with islands.
    rng = np.random.default_rng(seed)
    for trial in range(250):
        shape = tuple(rng.integers(1, 13, size=2))
        labels = rng.integers(0, int(rng.integers(1, 5)) + 1, size=shape).astype(np.int32)
        if trial % 3 == 0:
            labels = np.repeat(np.repeat(labels, 2, axis=0), 2, axis=1)
        polygons = _polygons_of_outlines(labels)
        assert sorted(polygons) == sorted(set(labels[labels > 0].tolist()))
        for label, parts in polygons.items():
            geometry = parts[0] if len(parts) == 1 else shapely.MultiPolygon(parts)
            expected = _union_of_cells(labels, label)
            assert geometry.is_valid
            assert geometry.equals(expected) and geometry.area == expected.area
            # The same rings as the union: one polygon per 4-connected piece,
            # the same holes, only the corners where the boundary turns.
            pieces = ndimage.label(labels == label)[1]
            assert len(parts) == pieces == len(getattr(expected, "geoms", [expected]))
            assert sum(len(p.interiors) for p in parts) == sum(
                len(p.interiors) for p in getattr(expected, "geoms", [expected]))
            assert shapely.get_num_coordinates(geometry) == shapely.get_num_coordinates(expected)
