"""The topological graph of a segmentation, as networkx graphs, and its files.

Algorithms here are functions over graphs and label images, in networkx's
style. Two graphs are involved:

* the *basin graph* (built in :mod:`segmap.paths`): one node per mean-shift
  basin, one edge per pair of basins whose map cells are 8-neighbours. Paths
  are planned on it, because every cell converges to its own basin's mode;
* the *region graph* (:func:`topological_graph`): its quotient by the regions,
  which is what a user sees and what ``graph.graphml`` holds.

``regions.geojson`` gives each region's outline in world metres.

networkx is imported only by :func:`topological_graph`: ``graph.graphml`` is
written from :func:`region_graph_parts` without it, since importing networkx
costs about 65 ms of every ``segmap segment`` run.
"""

import io
import json
from xml.etree.ElementTree import Element, ElementTree

import numpy as np

#: Node attributes of the region graph, with their GraphML types.
NODE_ATTRIBUTES = (("id", int), ("x", float), ("y", float), ("area_m2", float),
                   ("max_clearance_m", float), ("n_cells", int))
#: Edge attributes of the region graph.
EDGE_ATTRIBUTES = (("border_cells", int), ("passage_x", float), ("passage_y", float),
                   ("passage_width_m", float), ("length_m", float))
#: Decimals kept on the graph's metric attributes (micrometres).
DECIMALS = 6


# -- borders ------------------------------------------------------------------
def border_pairs(labels, distance):
    """The best crossing and the border size of every pair of touching labels.

    Two cells touch when they are 8-neighbours. The best crossing of a pair
    is the touching cell pair of highest clearance (the lower ``distance`` of
    its two cells); ties go to a side-by-side pair over a diagonal one, then
    to the lowest cell index, so the choice is deterministic.

    Parameters
    ----------
    labels : ndarray of int, shape (H, W)
        Labels ``>= 0``; cells below 0 belong to no label.
    distance : ndarray of float, shape (H, W)
        Clearance of each cell.

    Returns
    -------
    dict of ndarray
        One entry per touching pair, sorted by ``(a, b)``: ``a < b`` (labels),
        ``cell_a``, ``cell_b`` (flat indices of the best crossing, ``cell_a``
        labelled ``a``), ``clearance`` (of the crossing) and ``border_cells``
        (cells of either label with an 8-neighbour of the other).
    """
    # Neighbours are found on the flat image, at a fixed offset each, rather
    # than on 2-D slices: comparing contiguous 1-D views and taking indices
    # with flatnonzero is about twice as fast, and border_pairs runs twice on
    # every `segmap segment` run. The parts come in the same order as cells
    # and directions would on slices.
    height, width = labels.shape
    size = labels.size
    flat = np.ascontiguousarray(labels).ravel()
    valid = flat >= 0
    edge = np.ones(labels.shape, dtype=bool)
    edge[:, -1] = False
    valid_not_last = valid & edge.ravel()          # may step to col + 1
    edge[:, -1] = True
    edge[:, 0] = False
    valid_not_first = valid & edge.ravel()         # may step to col - 1
    parts = []
    for offset, diagonal, first_ok in ((1, False, valid_not_last), (width, False, valid),
                                       (width + 1, True, valid_not_last),
                                       (width - 1, True, valid_not_first)):
        if offset <= 0 or offset >= size:
            continue
        touching = (flat[:-offset] != flat[offset:]) & first_ok[:-offset] & valid[offset:]
        ia = np.flatnonzero(touching)
        ib = ia + offset
        la, lb = flat[ia].astype(np.int64), flat[ib].astype(np.int64)
        swap = la > lb
        parts.append((np.where(swap, lb, la), np.where(swap, la, lb),
                      np.where(swap, ib, ia), np.where(swap, ia, ib),
                      np.full(la.shape, diagonal)))
    empty = {"a": np.zeros(0, np.int64), "b": np.zeros(0, np.int64),
             "cell_a": np.zeros(0, np.int64), "cell_b": np.zeros(0, np.int64),
             "clearance": np.zeros(0), "border_cells": np.zeros(0, np.int64)}
    if not parts:
        return empty
    a, b, cell_a, cell_b, diagonal = (np.concatenate(column) for column in zip(*parts))
    if a.size == 0:
        return empty
    flat_distance = np.asarray(distance).ravel()
    clearance = np.minimum(flat_distance[cell_a], flat_distance[cell_b])
    base = int(max(a.max(), b.max())) + 1
    key = a * base + b
    order = np.lexsort((cell_b, cell_a, diagonal, -clearance, key))
    key_sorted = key[order]
    first_of_key = np.flatnonzero(np.r_[True, key_sorted[1:] != key_sorted[:-1]])
    best = order[first_of_key]
    # Border cells: distinct (pair, cell) over both sides of every touching
    # pair, counted per pair from one sort (np.unique hashes, which is slower here).
    distinct = np.sort(np.concatenate([key, key]) * size + np.concatenate([cell_a, cell_b]))
    distinct = distinct[np.r_[True, distinct[1:] != distinct[:-1]]]
    pair_of = distinct // size
    starts = np.flatnonzero(np.r_[True, pair_of[1:] != pair_of[:-1]])
    pair_keys = pair_of[starts]
    border = np.diff(np.r_[starts, pair_of.size])
    assert np.array_equal(pair_keys, key[best])
    return {"a": a[best], "b": b[best], "cell_a": cell_a[best], "cell_b": cell_b[best],
            "clearance": clearance[best], "border_cells": border.astype(np.int64)}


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
    for node, data in nodes:
        graph.add_node(node, **data)
    for a, b, data in edges:
        graph.add_edge(a, b, **data)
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
    if planner is None:
        from .paths import Planner
        planner = Planner.from_segmentation(segmentation)
    grid = segmentation.grid
    nodes = [(region.id, node_attributes(region)) for region in segmentation.regions]
    edges = []
    for crossing in planner.region_crossings():
        path = planner.region_edge_path(crossing["a"], crossing["b"])
        edges.append((crossing["a"], crossing["b"], edge_attributes(crossing, path, grid)))
    return {"frame_id": "map", "resolution": float(grid.resolution)}, nodes, edges


def node_attributes(region):
    """The region graph's node attributes of one region (plain Python values)."""
    return {"id": int(region.id), "x": round(float(region.x), DECIMALS),
            "y": round(float(region.y), DECIMALS),
            "area_m2": round(float(region.area_m2), DECIMALS),
            "max_clearance_m": round(float(region.max_clearance_m), DECIMALS),
            "n_cells": int(region.n_cells)}


def edge_attributes(crossing, path, grid):
    """The region graph's edge attributes from a crossing and its edge path."""
    row_a, col_a = np.divmod(crossing["cell_a"], grid.shape[1])
    row_b, col_b = np.divmod(crossing["cell_b"], grid.shape[1])
    x, y = grid.cell_to_world((row_a + row_b) / 2.0, (col_a + col_b) / 2.0)
    width = max(2.0 * crossing["clearance"] - grid.resolution, grid.resolution)
    return {"border_cells": int(crossing["border_cells"]),
            "passage_x": round(float(x), DECIMALS), "passage_y": round(float(y), DECIMALS),
            "passage_width_m": round(float(width), DECIMALS),
            "length_m": round(float(path.length_m), DECIMALS)}


def graphml_bytes(graph):
    """GraphML of a region graph, with every attribute's type declared.

    ``networkx.read_graphml(path, node_type=int)`` gives back an equal graph
    (without ``node_type`` the node keys come back as strings, the
    attributes unchanged).

    Parameters
    ----------
    graph : networkx.Graph
        A region graph, as :func:`topological_graph` returns.

    Returns
    -------
    bytes
        The same bytes as :func:`region_graphml_bytes` of its parts.
    """
    return _graphml(graph.graph, graph.nodes(data=True), graph.edges(data=True))


def region_graphml_bytes(attributes, nodes, edges):
    """``graph.graphml`` from the parts :func:`region_graph_parts` returns.

    The document is the one ``networkx.write_graphml(graph, encoding="utf-8",
    prettyprint=True, named_key_ids=True)`` writes with Python's own XML
    writer (networkx uses lxml instead when it is installed, which indents
    differently), so the bytes depend on neither networkx nor lxml.

    Parameters
    ----------
    attributes : dict
    nodes : list of (int, dict)
    edges : list of (int, int, dict)

    Returns
    -------
    bytes
    """
    return _graphml(attributes, nodes, _in_graph_order(nodes, edges))


#: GraphML type of each Python type, as networkx declares them.
_GRAPHML_TYPES = {str: "string", int: "long", float: "double", bool: "boolean"}
_GRAPHML_ROOT = {
    "xmlns": "http://graphml.graphdrawing.org/xmlns",
    "xmlns:xsi": "http://www.w3.org/2001/XMLSchema-instance",
    "xsi:schemaLocation": "http://graphml.graphdrawing.org/xmlns "
                          "http://graphml.graphdrawing.org/xmlns/1.0/graphml.xsd",
}


def _in_graph_order(nodes, edges):
    # The order in which a networkx graph that got these nodes and then these
    # edges lists its edges: by the first end's node order, each end's
    # neighbours in the order their edges came.
    adjacency = {node: {} for node, _ in nodes}
    for a, b, data in edges:
        adjacency.setdefault(a, {})[b] = data
        adjacency.setdefault(b, {})[a] = data
    ordered, done = [], set()
    for node, neighbours in adjacency.items():
        ordered.extend((node, other, data) for other, data in neighbours.items() if other not in done)
        done.add(node)
    return ordered


def _graphml(attributes, nodes, edges):
    # Builds the tree in the order networkx's GraphMLWriter does: every
    # attribute value is first made a plain int or float (GraphML declares one
    # type per attribute), a key is inserted at the top when first used, and
    # the data elements come after the nodes and edges are placed.
    root = Element("graphml", _GRAPHML_ROOT)
    graph = Element("graph", edgedefault="undirected")
    pending = [(graph, "graph", dict(attributes))]
    for node, data in nodes:
        element = Element("node", id=str(node))
        graph.append(element)
        pending.append((element, "node", {name: kind(data[name]) for name, kind in NODE_ATTRIBUTES}))
    for a, b, data in edges:
        element = Element("edge", source=str(a), target=str(b))
        graph.append(element)
        pending.append((element, "edge", {name: kind(data[name]) for name, kind in EDGE_ATTRIBUTES}))
    keys = set()
    for element, scope, data in pending:
        for name, value in data.items():
            if type(value) not in _GRAPHML_TYPES:
                raise TypeError(f"GraphML does not support type {type(value)} as data values.")
            kind = _GRAPHML_TYPES[type(value)]
            if (name, kind, scope) not in keys:
                keys.add((name, kind, scope))
                root.insert(0, Element("key", {"id": name, "for": scope, "attr.name": name,
                                               "attr.type": kind}))
            item = Element("data", key=name)
            item.text = str(value)
            element.append(item)
    root.append(graph)
    _indent(root)
    buffer = io.BytesIO()
    ElementTree(root).write(buffer, encoding="utf-8", xml_declaration=True)
    return buffer.getvalue()


def _indent(element, level=0):
    # networkx's pretty-printer: two spaces a level, in place.
    pad = "\n" + level * "  "
    if len(element):
        if not element.text or not element.text.strip():
            element.text = pad + "  "
        if not element.tail or not element.tail.strip():
            element.tail = pad
        for child in element:
            _indent(child, level + 1)
        if not child.tail or not child.tail.strip():
            child.tail = pad
    elif level and (not element.tail or not element.tail.strip()):
        element.tail = pad


# -- regions.geojson ------------------------------------------------------------
def region_polygons(labels, grid):
    """Each region's cells as a shapely (Multi)Polygon in world metres, holes included.

    Cells become the squares between their corners (centre +/- half a cell),
    row runs are merged, and the union is mapped to the world frame through
    the grid's transform (rotation by the origin's yaw included).

    Returns
    -------
    dict
        Region id -> Polygon or MultiPolygon, exterior rings counter-clockwise
        and holes clockwise (RFC 7946).
    """
    import shapely
    from shapely.affinity import affine_transform
    from shapely.geometry.polygon import orient

    runs = _row_runs(labels)
    if runs["label"].size == 0:
        return {}
    boxes = shapely.box(runs["start"], runs["row"], runs["stop"], runs["row"] + 1)
    ox, oy, yaw = grid.origin
    height = grid.shape[0]
    cos, sin, res = np.cos(yaw) * grid.resolution, np.sin(yaw) * grid.resolution, grid.resolution
    # Corner (row R, column C) lies at local (C * res, (height - R) * res).
    matrix = [cos, sin, sin, -cos, ox - np.sin(yaw) * height * res, oy + np.cos(yaw) * height * res]
    order = np.argsort(runs["label"], kind="mergesort")
    labels_sorted = runs["label"][order]
    bounds = np.flatnonzero(np.r_[True, labels_sorted[1:] != labels_sorted[:-1], True])
    polygons = {}
    for k in range(bounds.size - 1):
        members = order[bounds[k]:bounds[k + 1]]
        shape = shapely.union_all(boxes[members]).simplify(0.0)
        shape = affine_transform(shape, matrix)
        if shape.geom_type == "Polygon":
            shape = orient(shape, 1.0)
        else:
            shape = shapely.MultiPolygon([orient(part, 1.0) for part in shape.geoms])
        polygons[int(labels_sorted[bounds[k]])] = shape
    return polygons


def _row_runs(labels):
    # Maximal runs of one positive label along each row.
    height, width = labels.shape
    padded = np.zeros((height, width + 2), dtype=np.int64)
    padded[:, 1:-1] = labels
    change = padded[:, 1:] != padded[:, :-1]
    rows, edges = np.nonzero(change)
    # Consecutive change points on a row bound the runs between them.
    same_row = rows[1:] == rows[:-1]
    starts, stops, run_rows = edges[:-1][same_row], edges[1:][same_row], rows[:-1][same_row]
    values = labels[run_rows, starts] if starts.size else np.zeros(0, dtype=np.int64)
    positive = values > 0
    return {"row": run_rows[positive].astype(float), "start": starts[positive].astype(float),
            "stop": stops[positive].astype(float), "label": values[positive].astype(np.int64)}


def regions_geojson(segmentation):
    """``regions.geojson``: a FeatureCollection of one polygon feature per region.

    Coordinates are world metres in the map frame (``frame_id`` "map", not
    longitude and latitude); each feature's properties are its graph node's
    attributes.
    """
    polygons = region_polygons(segmentation.labels, segmentation.grid)
    features = []
    for region in segmentation.regions:
        shape = polygons.get(region.id)
        geometry = None if shape is None else _rounded_geometry(shape)
        features.append({"type": "Feature", "id": int(region.id),
                         "properties": node_attributes(region), "geometry": geometry})
    return {"type": "FeatureCollection", "frame_id": "map", "features": features}


def _rounded_geometry(shape):
    import shapely

    mapping = shapely.geometry.mapping(shape)

    def rounded(rings):
        return [[[round(float(x), DECIMALS), round(float(y), DECIMALS)] for x, y in ring]
                for ring in rings]

    if mapping["type"] == "Polygon":
        return {"type": "Polygon", "coordinates": rounded(mapping["coordinates"])}
    return {"type": "MultiPolygon",
            "coordinates": [rounded(polygon) for polygon in mapping["coordinates"]]}


def geojson_bytes(segmentation):
    """``regions.geojson`` as UTF-8 bytes."""
    return (json.dumps(regions_geojson(segmentation), allow_nan=False) + "\n").encode("utf-8")
