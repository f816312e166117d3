"""The topological graph of a segmentation, as networkx graphs, and its files.

Algorithms here are functions over graphs and label images, in networkx's
style. Two graphs are involved:

* the *basin graph* (built in :mod:`segmap.paths`): one node per mean-shift
  basin, one edge per pair of basins whose map cells are 8-neighbours. Paths
  are planned on it, because every cell converges to its own basin's mode;
* the *region graph* (:func:`topological_graph`): its quotient by the regions,
  which is what a user sees and what ``graph.graphml`` holds (written by
  networkx).

``regions.geojson`` gives each region's outline in world metres.

Modules below this one: :mod:`segmap.paths` (the planner, which supplies the
region crossings and edge paths) and :mod:`segmap.borders`.
"""

import io
import json

import numpy as np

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
    """``graph.graphml``: GraphML of a region graph, with every attribute's type declared.

    Written by networkx's GraphML writer on Python's own XML library
    (``networkx.write_graphml`` picks lxml when it is installed, which
    indents differently), so the bytes do not depend on lxml being there.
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
    """
    from networkx.readwrite.graphml import write_graphml_xml

    buffer = io.BytesIO()
    write_graphml_xml(graph, buffer, encoding="utf-8", prettyprint=True, named_key_ids=True)
    return buffer.getvalue()


def region_graphml_bytes(attributes, nodes, edges):
    """:func:`graphml_bytes` of the graph of :func:`region_graph_parts`' parts."""
    return graphml_bytes(graph_from_parts(attributes, nodes, edges))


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
