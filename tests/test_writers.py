"""The output writers' own encodings, which replace Pillow's PNG writer and
networkx on every `segmap segment` run: PNG images, their colour tables,
graph.graphml, and the basin walks of the planner."""

import io
import subprocess
import sys

import networkx as nx
import numpy as np
import pytest
from PIL import Image

from conftest import REPO
from segmap.api import segment
from segmap.graph import (graph_from_parts, graphml_bytes, region_graph_parts, region_graphml_bytes,
                          topological_graph)
from segmap.grid import FREE, OCCUPIED, UNKNOWN
from segmap.io import load_map
from segmap.paths import Planner, shortest_walk
from segmap.writers import map_greys, png_bytes, region_colours, regions_rgb



def _decoded(data):
    with Image.open(io.BytesIO(data)) as image:
        assert image.format == "PNG"
        return image.mode, np.asarray(image)


@pytest.mark.parametrize("shape, dtype, mode", [
    ((7, 5), np.uint8, "L"),
    ((7, 5, 2), np.uint8, "LA"),
    ((7, 5, 3), np.uint8, "RGB"),
    ((7, 5, 4), np.uint8, "RGBA"),
    ((7, 5), np.uint16, "I;16"),
    ((1, 9, 3), np.uint8, "RGB"),
    ((9, 1), np.uint16, "I;16"),
])
def test_png_decodes_to_the_array(shape, dtype, mode):
    rng = np.random.default_rng(3)
    array = rng.integers(0, np.iinfo(dtype).max, size=shape, endpoint=True).astype(dtype)
    decoded_mode, pixels = _decoded(png_bytes(array))
    assert decoded_mode == mode
    assert np.array_equal(pixels, array)


def test_png_of_a_view_and_of_its_copy_are_the_same_bytes():
    rng = np.random.default_rng(4)
    array = rng.integers(0, 256, size=(40, 30, 3)).astype(np.uint8)
    view = array[::2, ::-1]
    assert png_bytes(view) == png_bytes(np.ascontiguousarray(view))
    assert np.array_equal(_decoded(png_bytes(view))[1], view)


@pytest.mark.parametrize("array", [np.zeros((3, 3), np.int32), np.zeros((3, 3), np.float64),
                                   np.zeros((3, 3, 3), np.uint16), np.zeros((3, 3, 5), np.uint8),
                                   np.zeros(4, np.uint8)])
def test_png_refuses_what_it_cannot_encode(array):
    with pytest.raises(ValueError):
        png_bytes(array)


def test_regions_rgb_is_colour_shade_or_map_grey_per_cell():
    rng = np.random.default_rng(5)
    labels = rng.integers(0, 6, size=(30, 40)).astype(np.int32)
    cells = rng.choice(np.array([FREE, OCCUPIED, UNKNOWN], dtype=np.uint8), size=labels.shape)
    colours = region_colours(int(labels.max()))
    expected = np.where((cells == FREE)[..., None], colours[labels], colours[labels] // 2)
    expected = np.where((labels == 0)[..., None], map_greys(cells)[..., None], expected)
    assert np.array_equal(regions_rgb(labels, cells), expected)


def test_reading_a_png_map_imports_only_the_plugins_of_the_loaders_formats(tmp_path):
    # Image.init() would import all of Pillow's plugins, a cost of every run.
    image = tmp_path / "map.png"
    Image.fromarray(np.full((8, 8), 255, dtype=np.uint8)).save(image)
    code = ("import sys; from segmap.io import load_map, PILLOW_FORMATS, _pillow_formats;"
            f"load_map({str(image)!r});"
            "assert _pillow_formats() == list(PILLOW_FORMATS), _pillow_formats();"
            "print(*sorted(m for m in sys.modules if m.endswith('ImagePlugin')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    # Pillow itself loads the PPM plugin with the common ones before opening anything.
    expected = {f"PIL.{name}ImagePlugin" for name in ("Png", "Bmp", "Gif", "Tiff", "Jpeg", "WebP", "Ppm")}
    assert set(out.stdout.split()) == expected


# -- graph.graphml without networkx -------------------------------------------------
def _networkx_graphml(graph):
    # networkx's own writer with Python's XML library (write_graphml picks
    # lxml when installed, which indents differently).
    buffer = io.BytesIO()
    nx.readwrite.graphml.write_graphml_xml(graph, buffer, encoding="utf-8", prettyprint=True,
                                           named_key_ids=True)
    return buffer.getvalue()


def _node(k):
    return {"id": k, "x": 0.5 * k, "y": -1.25, "area_m2": 3.0 + k, "max_clearance_m": 0.1, "n_cells": 7 * k}


def _edge(k):
    return {"border_cells": k, "passage_x": 1.0 / (k + 3), "passage_y": 2.0, "passage_width_m": 0.75,
            "length_m": 10.0 + k}


@pytest.mark.parametrize("nodes, pairs", [
    ([], []),
    ([1], []),
    ([1, 2, 3], [(1, 2), (2, 3), (1, 3)]),
    # unsorted nodes and edges, an edge given high end first
    ([3, 1, 4, 2], [(4, 1), (2, 3), (1, 2), (3, 4), (1, 3)]),
])
def test_region_graphml_is_what_networkx_writes(nodes, pairs):
    attributes = {"frame_id": "map", "resolution": 0.05}
    nodes = [(k, _node(k)) for k in nodes]
    edges = [(a, b, _edge(a * 10 + b)) for a, b in pairs]
    assert region_graphml_bytes(attributes, nodes, edges) == \
        _networkx_graphml(graph_from_parts(attributes, nodes, edges))


def test_segment_graphml_is_what_networkx_writes_of_the_region_graph():
    segmentation = segment(load_map(REPO / "maps" / "office.yaml"))
    planner = Planner.from_segmentation(segmentation)
    graph = topological_graph(segmentation, planner)
    data = region_graphml_bytes(*region_graph_parts(segmentation, planner))
    assert graph.number_of_edges() > 5
    assert data == _networkx_graphml(graph) == graphml_bytes(graph)


def test_region_graphml_refuses_types_graphml_lacks():
    with pytest.raises(TypeError):
        region_graphml_bytes({"frame_id": ["map"]}, [], [])


# -- basin walks without networkx ----------------------------------------------------
def _random_graph(rng, n, p):
    # Integer weights make equal-cost walks common, so tie-breaking is tested.
    adjacency = {node: {} for node in range(n)}
    for a in range(n):
        for b in range(a + 1, n):
            if rng.random() < p:
                edge = {"length": float(rng.integers(1, 4)), "clearance": float(rng.integers(0, 3))}
                adjacency[a][b] = adjacency[b][a] = edge
    return adjacency


def test_shortest_walk_is_the_walk_networkx_finds():
    rng = np.random.default_rng(6)
    checked = 0
    for trial in range(60):
        n = int(rng.integers(2, 14))
        adjacency = _random_graph(rng, n, float(rng.uniform(0.15, 0.6)))
        graph = nx.Graph()
        graph.add_nodes_from(adjacency)
        for a in adjacency:
            for b, edge in adjacency[a].items():
                if a < b:
                    graph.add_edge(a, b, **edge)
        group = {node: int(rng.integers(0, 2)) for node in adjacency}
        for source in range(n):
            for target in range(source, n):
                for weight in ("length", "clearance"):
                    try:
                        expected = nx.dijkstra_path(graph, source, target, weight=weight)
                    except nx.NetworkXNoPath:
                        expected = None
                    assert shortest_walk(adjacency, source, target, weight) == expected
                    if group[source] != group[target]:
                        continue
                    members = [node for node in adjacency if group[node] == group[source]]
                    try:
                        expected = nx.dijkstra_path(graph.subgraph(members), source, target,
                                                    weight=weight)
                    except nx.NetworkXNoPath:
                        expected = None
                    walk = shortest_walk(adjacency, source, target, weight,
                                         within=lambda node, g=group[source]: group[node] == g)
                    assert walk == expected
                    checked += 1
    assert checked > 500
