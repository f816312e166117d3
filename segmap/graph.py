"""The topological graph of a segmentation, as networkx graphs, and its files.

Algorithms here are functions over graphs and label images, in networkx's
style. Two graphs are involved:

* the *basin graph* (built in :mod:`segmap.paths`): one node per mean-shift
  basin, one edge per pair of basins whose map cells are 8-neighbours. Paths
  are planned on it, because every cell converges to its own basin's mode;
* the *region graph* (:func:`topological_graph`): its quotient by the regions,
  which is what a user sees and what ``graph.graphml`` holds (written by
  networkx).

``regions.geojson`` gives each region's outline in world metres, traced from
the label image in one pass (:func:`segmap.kernels.outlines.label_outlines`).

Modules below this one: :mod:`segmap.paths` (the planner, which supplies the
region crossings and edge paths) and :mod:`segmap.borders`.
"""

import io

import numpy as np

from .kernels.outlines import label_outlines
from .jsontext import dumps_with_raw, json_bytes, placeholder, point_list_texts
from .paths import DECIMALS, Planner

#: Node attributes of the region graph, with their GraphML types.
NODE_ATTRIBUTES = (("id", int), ("x", float), ("y", float), ("area_m2", float),
                   ("max_clearance_m", float), ("n_cells", int))
#: Edge attributes of the region graph.
EDGE_ATTRIBUTES = (("border_cells", int), ("passage_x", float), ("passage_y", float),
                   ("passage_width_m", float), ("length_m", float))


# -- the region graph ---------------------------------------------------------
def topological_graph(segmentation, planner=None):
    """The region graph of a segmentation.

    Parameters
    ----------
    segmentation : Segmentation
    planner : segmap.paths.Planner, optional
        Built from ``segmentation`` when not given; it supplies the crossings
        and the edge paths.

    Returns
    -------
    networkx.Graph
        Nodes are region ids with the attributes of :data:`NODE_ATTRIBUTES`;
        one edge per pair of regions whose cells are 8-neighbours, with the
        attributes of :data:`EDGE_ATTRIBUTES`: ``border_cells`` (cells of
        either region with an 8-neighbour in the other), ``passage_x``,
        ``passage_y`` (world point between the two cells of the border's
        highest clearance), ``passage_width_m`` (the diameter of the largest
        free disc centred there, ``2 * clearance - resolution``) and
        ``length_m`` (of the path centre -> passage -> centre, see
        :meth:`segmap.paths.Planner.region_edge_path`). Graph attributes:
        ``frame_id`` and ``resolution``.
    """
    return graph_from_parts(*region_graph_parts(segmentation, planner))


def graph_from_parts(attributes, nodes, edges):
    """A networkx graph from :func:`region_graph_parts`' graph attributes, nodes and edges."""
    import networkx as nx

    graph = nx.Graph(**attributes)
    graph.add_nodes_from(nodes)
    graph.add_edges_from(edges)
    return graph


def region_graph_parts(segmentation, planner=None):
    """The region graph of :func:`topological_graph` as plain values.

    Parameters
    ----------
    segmentation : Segmentation
    planner : segmap.paths.Planner, optional
        Built from ``segmentation`` when not given.

    Returns
    -------
    attributes : dict
        The graph attributes, ``frame_id`` and ``resolution``.
    nodes : list of (int, dict)
        Region id and node attributes, in region order.
    edges : list of (int, int, dict)
        ``(a, b, edge attributes)`` with ``a < b``, sorted.
    """
    planner = planner or Planner.from_segmentation(segmentation)
    grid = segmentation.grid
    nodes = [(region.id, node_attributes(region)) for region in segmentation.regions]
    crossings = planner.region_crossings()
    paths = [planner.region_edge_path(crossing["a"], crossing["b"]) for crossing in crossings]
    edges = [(crossing["a"], crossing["b"], attributes) for crossing, attributes
             in zip(crossings, edge_attributes(crossings, paths, grid))]
    return {"frame_id": "map", "resolution": float(grid.resolution)}, nodes, edges


def node_attributes(region):
    """The region graph's node attributes of one region (plain Python values)."""
    return {"id": int(region.id), "x": round(float(region.x), DECIMALS),
            "y": round(float(region.y), DECIMALS),
            "area_m2": round(float(region.area_m2), DECIMALS),
            "max_clearance_m": round(float(region.max_clearance_m), DECIMALS),
            "n_cells": int(region.n_cells)}


def edge_attributes(crossings, paths, grid):
    """The region graph's edge attributes of each crossing and its edge path, in order.

    Taken together, so the passages go to world coordinates in one step.
    """
    if not crossings:
        return []
    width = grid.shape[1]
    row_a, col_a = np.divmod(np.array([c["cell_a"] for c in crossings], dtype=np.int64), width)
    row_b, col_b = np.divmod(np.array([c["cell_b"] for c in crossings], dtype=np.int64), width)
    x, y = grid.cell_to_world((row_a + row_b) / 2.0, (col_a + col_b) / 2.0)
    clearance = np.array([c["clearance"] for c in crossings], dtype=np.float64)
    passage = np.maximum(2.0 * clearance - grid.resolution, grid.resolution)
    return [{"border_cells": int(crossing["border_cells"]),
             "passage_x": round(px, DECIMALS), "passage_y": round(py, DECIMALS),
             "passage_width_m": round(w, DECIMALS),
             "length_m": round(float(path.length_m), DECIMALS)}
            for crossing, path, px, py, w in zip(crossings, paths, x.tolist(), y.tolist(),
                                                 passage.tolist())]


def graphml_bytes(graph):
    """``graph.graphml``: GraphML of a region graph, with every attribute's type declared.

    Built by networkx's GraphML writer on Python's own XML library
    (``networkx.write_graphml`` picks lxml when it is installed, which
    indents differently), so the bytes do not depend on lxml being there.
    The document is serialised to text and encoded once: the writer's own
    ``dump`` hands every tag and attribute to a UTF-8 text wrapper one by one,
    which took half the time (office_e's 59 edges: 6.5 against 3.0 ms), for
    the same bytes. ``networkx.read_graphml(path, node_type=int)`` gives back
    an equal graph (without ``node_type`` the node keys come back as strings,
    the attributes unchanged).

    Parameters
    ----------
    graph : networkx.Graph
        A region graph, as :func:`topological_graph` returns.

    Returns
    -------
    bytes
    """
    from xml.etree.ElementTree import ElementTree

    from networkx.readwrite.graphml import GraphMLWriter

    writer = GraphMLWriter(encoding="utf-8", prettyprint=True, named_key_ids=True)
    writer.add_graph_element(graph)
    writer.indent(writer.xml)
    text = io.StringIO()
    ElementTree(writer.xml).write(text, encoding="unicode")
    # The declaration ElementTree writes for a UTF-8 document.
    return ("<?xml version='1.0' encoding='utf-8'?>\n" + text.getvalue()).encode("utf-8")


def region_graphml_bytes(attributes, nodes, edges):
    """:func:`graphml_bytes` of the graph of :func:`region_graph_parts`' parts."""
    return graphml_bytes(graph_from_parts(attributes, nodes, edges))


# -- regions.geojson ------------------------------------------------------------
def region_outlines(labels, grid):
    """Each region's outline as polygon rings in world metres, holes included.

    Cells are the squares between their corners (centre +/- half a cell); a
    region's outline is the boundary of the union of its squares, traced from
    the label image, and mapped to the world frame through the grid's
    transform (rotation by the origin's yaw included). Rings keep only the
    corners where they turn.

    Parameters
    ----------
    labels : ndarray of int, shape grid.shape
        0 = no region.
    grid : OccupancyGrid

    Returns
    -------
    dict
        Region id -> list of polygons, one per piece of the region whose
        cells are 4-connected (pieces that only touch at a corner are
        polygons of their own, as valid geometry requires), in the raster
        order of their first cell; each polygon a list of rings, the
        exterior first (counter-clockwise) and then its holes (clockwise),
        each ring an ``(n, 2)`` array of world ``(x, y)`` closed by repeating
        its first point (RFC 7946).
    """
    rings, starts, ring_label, ring_piece = _closed_rings(labels, grid)
    return _by_region(ring_label, ring_piece,
                      [rings[a:b] for a, b in zip(starts[:-1].tolist(), starts[1:].tolist())])


def _by_region(ring_label, ring_piece, rings):
    # Region id -> its polygons (one per piece, in order), each a list of its rings.
    outlines = {}
    for label, piece, ring in zip(ring_label.tolist(), ring_piece.tolist(), rings):
        outlines.setdefault(label, {}).setdefault(piece, []).append(ring)
    return {label: list(pieces.values()) for label, pieces in outlines.items()}


def _closed_rings(labels, grid):
    # The rings of region_outlines in their order (by region, by piece, the
    # exterior first), closed, one after another in world (x, y): the rings,
    # their starts (one more than rings), and each ring's region and piece.
    corners, starts, ring_label, ring_piece, ring_area = label_outlines(
        np.ascontiguousarray(labels))
    if ring_label.size == 0:
        return np.zeros((0, 2)), np.zeros(1, dtype=np.int64), ring_label, ring_piece
    ox, oy, yaw = grid.origin
    height = grid.shape[0]
    cos, sin, res = np.cos(yaw) * grid.resolution, np.sin(yaw) * grid.resolution, grid.resolution
    # Corner (row R, column C) lies at local (C * res, (height - R) * res).
    rows, cols = corners[:, 0].astype(np.float64), corners[:, 1].astype(np.float64)
    x = cos * cols + sin * rows + (ox - np.sin(yaw) * height * res)
    y = sin * cols - cos * rows + (oy + np.cos(yaw) * height * res)
    # Per region, per piece (first cell), the exterior first and holes in order.
    order = np.lexsort((np.arange(ring_label.size), ring_area <= 0, ring_piece, ring_label))
    starts = np.asarray(starts, dtype=np.int64)
    sizes = starts[1:][order] - starts[:-1][order]
    # Each ring's corners and then its first corner again.
    out_starts = np.zeros(order.size + 1, dtype=np.int64)
    np.cumsum(sizes + 1, out=out_starts[1:])
    source = np.repeat(starts[:-1][order] - out_starts[:-1], sizes + 1) + np.arange(out_starts[-1])
    last = out_starts[1:] - 1
    source[last] = starts[:-1][order]
    rings = np.stack([x[source], y[source]], axis=1)
    return rings, out_starts, ring_label[order], ring_piece[order]


def region_polygons(labels, grid):
    """Each region's outline (:func:`region_outlines`) as a shapely Polygon or MultiPolygon."""
    import shapely

    shapes = {}
    for label, polygons in region_outlines(labels, grid).items():
        parts = [shapely.Polygon(rings[0], rings[1:]) for rings in polygons]
        shapes[label] = parts[0] if len(parts) == 1 else shapely.MultiPolygon(parts)
    return shapes


def regions_geojson(segmentation):
    """``regions.geojson``: a FeatureCollection of one polygon feature per region.

    Coordinates are world metres in the map frame (``frame_id`` "map", not
    longitude and latitude), rounded to :data:`DECIMALS`; each feature's
    properties are its graph node's attributes. A region in several pieces
    that touch at most at corners is a MultiPolygon.
    """
    outlines = region_outlines(segmentation.labels, segmentation.grid)
    features = []
    for region in segmentation.regions:
        polygons = outlines.get(region.id)
        geometry = None
        if polygons is not None:
            coordinates = [[np.round(ring, DECIMALS).tolist() for ring in rings]
                           for rings in polygons]
            geometry = {"type": _geometry_type(coordinates),
                        "coordinates": coordinates[0] if len(coordinates) == 1 else coordinates}
        features.append(_feature(region, geometry))
    return {"type": "FeatureCollection", "frame_id": "map", "features": features}


def _geometry_type(polygons):
    return "Polygon" if len(polygons) == 1 else "MultiPolygon"


def _feature(region, geometry):
    return {"type": "Feature", "id": int(region.id), "properties": node_attributes(region),
            "geometry": geometry}


def geojson_bytes(segmentation):
    """``regions.geojson`` as UTF-8 bytes: ``json.dumps`` of :func:`regions_geojson`.

    The coordinates' text comes from :mod:`segmap.jsontext` (the same
    characters), not from Python lists of floats, which on a large map cost
    most of the file's time.
    """
    rings, starts, ring_label, ring_piece = _closed_rings(segmentation.labels, segmentation.grid)
    texts = point_list_texts(rings, starts, DECIMALS)
    if texts is None:  # a coordinate beyond what the kernel spells: json writes every one
        return json_bytes(regions_geojson(segmentation))
    outlines = _by_region(ring_label, ring_piece, texts)
    raw, features = [], []
    for region in segmentation.regions:
        polygons = outlines.get(region.id)
        geometry = None
        if polygons is not None:
            coordinates = ["[" + ", ".join(rings) + "]" for rings in polygons]
            raw.append(coordinates[0] if len(coordinates) == 1 else
                       "[" + ", ".join(coordinates) + "]")
            geometry = {"type": _geometry_type(polygons), "coordinates": placeholder(len(raw) - 1)}
        features.append(_feature(region, geometry))
    return dumps_with_raw({"type": "FeatureCollection", "frame_id": "map", "features": features},
                          raw)
