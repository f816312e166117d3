"""Clearance-optimal paths from the mean-shift's convergence paths (paper Sec. 3.3).

Every safe working cell's chain of mean-shift steps climbs to its basin's
mode: that chain, mapped to world coordinates, is the cell's *convergence
path*. A map cell that only the fill labelled first takes a free path,
inside its basin, to the basin's safe cells: the widest one (highest least
clearance), shortest among equals, so it keeps to the middle of a doorway
(:func:`segmap.kernels.paths.descent_field`). Together these make each
labelled cell's *ascent* to its basin's mode.

* The path of a basin edge: the ascent of the best border cell on one side
  (the touching pair of highest clearance), reversed, the step across the
  border, and the ascent of its neighbour on the other side: mode to mode
  through the passage.
* A region edge: the region centre to the border basin inside the region
  (along the region's own basins; one shortest-path tree per region gives
  all its edges), the crossing, and on to the other centre.
* A route between two free points: the start's ascent, the basin edges of
  the best walk on the basin graph (by length, or by length over clearance),
  and the goal's ascent reversed. Points in parts of the free space that do
  not connect have no route (a clean error); points that the free space
  joins but the basin graph does not (through free space no region holds)
  get the widest free path.

A path lies in one 8-connected component of free space. The mean-shift and
the fill look through clutter, so a chain can pass a working cell whose pose
lies in a pocket of free space that clutter encloses; such points are left
out of the path, and the repair below joins its neighbours.

Every path is then cleaned: repeated and collinear points are dropped, and
every segment is checked at the map's full resolution; a segment that is not
free, or that passes much closer to an obstacle than both its ends (a
mean-shift step grazing a door jamb), is replaced by the widest free path
between its ends. Routes, unless ``through_modes`` asks for the paper's
literal path, are then shortened twice: where a path climbs to a mode and
comes back down the same chain the retrace is cut where the two chains meet,
and the route is pulled taut wherever a shortcut is at least as clear as
the stretch it replaces. Neither changes the regions a route visits.
"""

import hashlib
import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .borders import ordered_pairs, summarise_borders, touching_pairs
from .clearance import known_part
from .errors import SegmapError
from .grid import FREE, OCCUPIED
from .io import image_origin
from .jsontext import dumps_with_raw, json_bytes, placeholder, point_list_texts
from .kernels.labels import components
from .kernels.paths import (DETOUR_APART, DETOUR_FOUND, DETOUR_NOT_FREE, ascent_of,
                            block_centres, chain_measures, checked_polyline, descent_field,
                            detour_cells, point_clearances, polyline_clearances,
                            pull_keeping_clearance, pulled_detour, repaired_polyline,
                            shared_tail)

COSTS = ("length", "clearance")
#: Decimals kept on every metric value of the graph and path files (micrometres).
DECIMALS = 6
ROUTING_FILE = "routing.npz"
ROUTING_FORMAT = 3
#: Cells around a segment that a repair searches first; the margin doubles
#: until the search finds a path.
REPAIR_MARGIN = 24
#: A segment whose least clearance is below this fraction of its two ends'
#: is replaced by the widest free path between them.
GRAZING_RATIO = 0.9


@dataclass(frozen=True, eq=False)
class Route:
    """A cleaned path in world metres.

    Attributes
    ----------
    poses : ndarray of float64, shape (n, 2)
        World ``(x, y)`` of each pose.
    rows, cols : ndarray of float64
        The same poses as fractional map cells.
    length_m : float
    min_clearance_m : float
        The least clearance (distance to the nearest obstacle cell) of the
        map cells the path passes through.
    regions : list of int
        Region ids in the order the path visits them.
    basins : list of int
        Basins in the order the path visits them.
    """

    poses: np.ndarray
    rows: np.ndarray
    cols: np.ndarray
    length_m: float
    min_clearance_m: float
    regions: list
    basins: list

    def to_dict(self, start=None, goal=None):
        """The route record of ``segmap path``."""
        record = {}
        if start is not None:
            record["start"] = [round(float(v), DECIMALS) for v in start]
            record["goal"] = [round(float(v), DECIMALS) for v in goal]
        record.update({"frame_id": "map", "length_m": round(self.length_m, DECIMALS),
                       "min_clearance_m": round(self.min_clearance_m, DECIMALS),
                       "regions": [int(r) for r in self.regions],
                       "poses": _rounded_poses(self.poses)})
        return record


@dataclass(frozen=True, eq=False)
class _Ascent:
    # A labelled map cell's way up to its basin's mode: free-space points first
    # (already pulled taut), then the working cells of the convergence chain.
    head_rows: np.ndarray
    head_cols: np.ndarray
    chain: np.ndarray
    # What the planner keeps it under (the map cell, or -1 - basin for a
    # mode); None when it is not kept.
    key: object = None


class Planner:
    """Routes and edge paths over one segmentation.

    Build it with :meth:`from_segmentation` or :meth:`from_folder`; the
    per-cell fields (descent, chain lengths, free-space components) are
    computed once, so a query only follows chains and checks the few
    segments of its own path.

    Parameters
    ----------
    grid : OccupancyGrid
    passable : ndarray of bool, shape grid.shape
    distance_m : ndarray of float64, shape grid.shape
    basin_labels : ndarray of int32, shape grid.shape
    region_of_basin : ndarray of int32, shape (n_basins,)
    representative : ndarray of int64, shape (n_regions,)
        The basin whose mode gives each region's centre (region ``k`` at ``k - 1``).
    centres : ndarray of float64, shape (n_regions, 2)
        Each region's centre, fractional map ``(row, col)``: a free cell of the
        region at (or next to) that mode, where edge paths start and end.
    factor : int
        Map cells per working cell.
    working_shape : tuple of int
    next_cell, steps, basin_of_cell, basin_mode : ndarray
        The mean-shift's successors, steps to the mode, basin per working
        cell and mode per basin (see :class:`segmap.meanshift.MeanShift`);
        any integer type.

    Attributes
    ----------
    basin_graph : networkx.Graph
        The basin graph: one node per live basin, in increasing basin order,
        one edge per pair of basins whose free cells are 8-neighbours and
        whose edge path exists. An edge holds ``index`` (into
        ``basin_borders``), ``length`` (metres of the edge path) and
        ``clearance`` (its length over its least clearance, the route cost of
        that name). Edges are added in the order of ``basin_borders``, which
        decides ties between walks.
    component : ndarray of int32, shape grid.shape
        The 8-connected component of free space of each passable cell (1, 2,
        ...), 0 elsewhere. A path lies in one component: points of a chain
        that fall into another one (a pocket of free space inside clutter,
        which the mean-shift looks through) are left out of it.
    """

    def __init__(self, grid, passable, distance_m, basin_labels, region_of_basin, representative,
                 centres, factor, working_shape, next_cell, steps, basin_of_cell, basin_mode):
        self.grid = grid
        self.passable = np.ascontiguousarray(passable, dtype=bool)
        self.distance_m = np.ascontiguousarray(distance_m, dtype=np.float64)
        self.basin_labels = np.ascontiguousarray(basin_labels, dtype=np.int32)
        self.region_of_basin = np.asarray(region_of_basin, dtype=np.int32)
        self.representative = np.asarray(representative, dtype=np.int64)
        self.centres = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
        self.factor = int(factor)
        self.working_shape = tuple(int(v) for v in working_shape)
        # The kernels take any integer type; one type (the mean-shift's own)
        # keeps them to one compilation, whether the arrays come from a
        # segmentation or from routing.npz.
        self.next_cell = np.ascontiguousarray(next_cell, dtype=np.int32)
        self.steps = np.ascontiguousarray(steps, dtype=np.int32)
        self.basin_of_cell = np.asarray(basin_of_cell, dtype=np.int32)
        self.basin_mode = np.asarray(basin_mode, dtype=np.int64)
        self._prepare()

    # -- construction -------------------------------------------------------
    @classmethod
    def from_segmentation(cls, segmentation):
        """The planner of a :class:`segmap.api.Segmentation`."""
        ms, working = segmentation.mean_shift, segmentation.working
        return cls(segmentation.grid, segmentation.passable, segmentation.distance_m,
                   segmentation.basin_labels, segmentation.region_of_basin,
                   representative_basins(segmentation), region_centres(segmentation),
                   working.factor, working.shape,
                   ms.next_cell, ms.steps, ms.basin_of_cell, ms.basin_mode)

    @classmethod
    def from_folder(cls, folder, grid):
        """The planner of a previous run's output folder, for the map it was made from.

        Parameters
        ----------
        folder : path
            ``OUT/<stem>`` holding ``segmentation.json`` and ``routing.npz``.
        grid : OccupancyGrid
            The map, loaded as it was for that run.

        Raises
        ------
        SegmapError
            When a file is missing or unreadable, or the map is not the one the
            folder was made from.
        """
        folder = Path(folder)
        record = _read_record(folder)
        arrays = _read_routing(folder / ROUTING_FILE)
        from .params import from_mapping

        params = from_mapping(record.get("params", {}), folder / "segmentation.json")
        # The run worked on the part of the map that segment() cuts out.
        grid = known_part(grid, params)
        if str(arrays["fingerprint"]) != grid_fingerprint(grid):
            raise SegmapError("was made from another map, or the map was loaded with other "
                              "options (resolution, thresholds, crop) than this one", folder)
        passable = _passable(grid, params)
        return cls(grid, passable, distance_to_obstacles_m(passable, grid.resolution),
                   arrays["basin_labels"], arrays["region_of_basin"], arrays["representative"],
                   arrays["centres"],
                   int(arrays["factor"]), tuple(arrays["working_shape"]),
                   _next_cell(arrays["next_step"], arrays["no_next"]),
                   arrays["steps"], arrays["basin_of_cell"], arrays["basin_mode"])

    def _prepare(self):
        self.alive = self.region_of_basin > 0
        self.component = components(self.passable)
        self.pose_rows, self.pose_cols = self._working_poses()
        (self.descent_basin, self.descent_slot, self.open_cells, self.descent_parent,
         self.open_root, self.open_length, self.open_lowest) = descent_field(
            self.basin_labels, self.alive, self.basin_of_cell, self.steps, self.passable,
            self.distance_m, self.factor, self.working_shape[1])
        # The basin each free cell's descent reaches: its own, but in the
        # pieces of a basin that only clutter joins to its seeds. Basins
        # border each other where these touch, so every border has an edge path.
        self.reached_basin = self.descent_basin.reshape(self.grid.shape)
        self.basin_graph = self._basin_graph()
        self._crossings = None
        self._edge_paths = {}
        self._ascents = {}
        self._crossing_cells = {}
        self._visits = {}
        self._trees = {}
        self._inside = None

    def _working_of(self, cells):
        # The working cell of each flat map cell.
        rows, cols = np.divmod(np.asarray(cells, dtype=np.int64), self.grid.shape[1])
        return (rows // self.factor) * self.working_shape[1] + cols // self.factor

    def _working_poses(self):
        # A working cell's pose is its centre. Where that point is not free
        # (clutter the mean-shift looks through), the clearest free cell of
        # the block stands in for it; a block without one has no pose (NaN)
        # and paths skip it, the repair taking them around the obstacle.
        pose_rows, pose_cols, blocked = block_centres(self.passable, self.distance_m, self.steps,
                                                      self.factor, self.working_shape[1])
        if blocked.size:
            best = self._clearest_map_cell_of(blocked)
            found = best >= 0
            pose_rows[blocked[found]], pose_cols[blocked[found]] = np.divmod(best[found],
                                                                             self.grid.shape[1])
            pose_rows[blocked[~found]] = np.nan
            pose_cols[blocked[~found]] = np.nan
        return pose_rows, pose_cols

    def _clearest_map_cell_of(self, working_cells):
        height, width = self.grid.shape
        rows, cols = np.divmod(working_cells, self.working_shape[1])
        offsets = np.arange(self.factor)
        cand_r = (rows * self.factor)[:, None, None] + offsets[None, :, None]
        cand_c = (cols * self.factor)[:, None, None] + offsets[None, None, :]
        cand_r, cand_c = np.broadcast_arrays(cand_r, cand_c)
        inside = (cand_r < height) & (cand_c < width)
        flat = np.where(inside, cand_r * width + np.minimum(cand_c, width - 1), 0)
        score = np.where(inside & self.passable.ravel()[flat], self.distance_m.ravel()[flat], -1.0)
        score = score.reshape(len(working_cells), -1)
        pick = np.argmax(score, axis=1)
        best = flat.reshape(len(working_cells), -1)[np.arange(len(working_cells)), pick]
        return np.where(score.max(axis=1) > 0, best, -1)

    # -- the basin graph ---------------------------------------------------------
    def descent(self, cells):
        """The descent of map cells (flat indices) to their basin's seeds.

        Returns
        -------
        root : ndarray of int64
            The seed each descent ends at (the cell itself on a seed), -1
            where the cell has none.
        length : ndarray of float64
            Its length in map cells (0 on a seed, ``inf`` where none).
        lowest : ndarray of float64
            Its least clearance in metres (-1 where none).
        """
        cells = np.asarray(cells, dtype=np.int64)
        slot = self.descent_slot[cells]
        at_seed = (self.descent_basin[cells] >= 0) & (slot < 0)
        open_slot = np.maximum(slot, 0)
        is_open = slot >= 0
        root = np.where(at_seed, cells, np.where(is_open, self.open_root[open_slot], -1))
        length = np.where(at_seed, 0.0, np.where(is_open, self.open_length[open_slot], np.inf))
        lowest = np.where(at_seed, self.distance_m.ravel()[cells],
                          np.where(is_open, self.open_lowest[open_slot], -1.0))
        return root, length, lowest

    def _ascent_measures(self, cells):
        # Length (map cells) and least clearance of the ascents of map cells,
        # without building them: the descent plus the root seed's chain.
        roots, descent_length, descent_lowest = self.descent(cells)
        reached = roots >= 0
        roots = np.where(reached, roots, 0)
        width = self.grid.shape[1]
        working = self._working_of(roots)
        root_r, root_c = np.divmod(roots, width)
        hop = np.hypot(self.pose_rows[working] - root_r, self.pose_cols[working] - root_c)
        hop = np.where(np.isnan(hop), 0.0, hop)
        length = np.where(reached, descent_length + hop + self.chain_length[working], np.inf)
        lowest = np.minimum(descent_lowest, self.chain_lowest[working])
        return length, lowest

    def _basin_graph(self):
        import networkx as nx

        resolution = self.grid.resolution
        graph = nx.Graph()
        graph.add_nodes_from(np.flatnonzero(self.alive).tolist())
        # Only free cells can be crossed: clutter labelled with a region is not.
        self._touching = touching_pairs(self.reached_basin)
        borders = summarise_borders(self._touching, self.distance_m)
        self.basin_borders = borders
        self.border_length = np.full(borders["a"].shape, np.inf)
        self._edges = []
        if borders["a"].size == 0:
            return graph
        # The convergence paths of the borders' seeds are measured, and only those.
        roots = self.descent(np.concatenate([borders["cell_a"], borders["cell_b"]]))[0]
        self.chain_length, self.chain_lowest = chain_measures(
            self.next_cell, self.steps, self.pose_rows, self.pose_cols, self.passable,
            self.distance_m, self.working_shape[1], float(self.factor),
            np.unique(self._working_of(roots[roots >= 0])))
        len_a, low_a = self._ascent_measures(borders["cell_a"])
        len_b, low_b = self._ascent_measures(borders["cell_b"])
        width = self.grid.shape[1]
        ra, ca = np.divmod(borders["cell_a"], width)
        rb, cb = np.divmod(borders["cell_b"], width)
        length_m = (len_a + np.hypot(ra - rb, ca - cb) + len_b) * resolution
        lowest = np.minimum(np.minimum(low_a, low_b), borders["clearance"])
        cost = length_m / np.maximum(lowest, resolution)
        usable = np.flatnonzero(np.isfinite(length_m))
        self.border_length = length_m
        self._edges = [(a, b, {"index": k, "length": length, "clearance": clearance})
                       for a, b, k, length, clearance in zip(
                           borders["a"][usable].tolist(), borders["b"][usable].tolist(),
                           usable.tolist(), length_m[usable].tolist(), cost[usable].tolist())]
        graph.add_edges_from(self._edges)
        return graph

    # -- building paths ----------------------------------------------------------
    def _ascent(self, cell, keep=True):
        """The ascent of labelled map cell ``cell`` (flat index).

        Ascents of border crossings recur in many paths and are kept (``keep``);
        those of a route's own start and goal are not, so a planner answering
        many queries does not grow.
        """
        ascent = self._ascents.get(cell)
        if ascent is not None:
            return ascent
        head_r, head_c, chain = ascent_of(
            self.descent_slot, self.descent_parent, self.next_cell, self.steps, self.pose_rows,
            self.pose_cols, self.passable, self.distance_m, self.factor, self.working_shape[1],
            int(cell))
        ascent = _Ascent(head_r, head_c, chain, cell if keep else None)
        if keep:
            self._ascents[cell] = ascent
        return ascent

    def _mode_ascent(self, basin):
        key = -1 - int(basin)
        ascent = self._ascents.get(key)
        if ascent is None:
            chain = np.array([self.basin_mode[basin]], dtype=np.int64)
            ascent = self._ascents[key] = _Ascent(np.zeros(0), np.zeros(0), chain, key)
        return ascent

    def _visit(self, entry, leave, through_modes):
        # Up ``entry`` to where it meets ``leave``, then down ``leave``. The
        # visits between kept ascents are kept too: the edge paths of a region
        # share the walk from its centre.
        key = None if entry.key is None or leave.key is None else \
            (entry.key, leave.key, through_modes)
        found = self._visits.get(key)
        if found is not None:
            return found
        meet_in, meet_out = entry.chain.shape[0] - 1, leave.chain.shape[0] - 1
        if not through_modes:
            shared = shared_tail(entry.chain, leave.chain)
            if shared:
                meet_in, meet_out = entry.chain.shape[0] - shared, leave.chain.shape[0] - shared
        up = entry.chain[:meet_in + 1]
        down = leave.chain[:meet_out][::-1]
        rows = np.concatenate([entry.head_rows, self.pose_rows[up], self.pose_rows[down],
                               leave.head_rows[::-1]])
        cols = np.concatenate([entry.head_cols, self.pose_cols[up], self.pose_cols[down],
                               leave.head_cols[::-1]])
        if key is not None:
            self._visits[key] = rows, cols
        return rows, cols

    def _raw_path(self, basins, entry, leave, through_modes):
        # Poses of a walk through ``basins`` (consecutive ones adjacent),
        # entering the first by ``entry`` and leaving the last by ``leave``.
        pieces_r, pieces_c = [], []
        for k, basin in enumerate(basins):
            if k > 0:
                entry = self._ascent(self._crossing_cell(basins[k - 1], basin)[1])
            out = leave if k == len(basins) - 1 else \
                self._ascent(self._crossing_cell(basin, basins[k + 1])[0])
            rows, cols = self._visit(entry, out, through_modes)
            pieces_r.append(rows)
            pieces_c.append(cols)
        return np.concatenate(pieces_r), np.concatenate(pieces_c)

    def _crossing_cell(self, basin, other):
        # (cell in ``basin``, cell in ``other``) of the best border crossing.
        cells = self._crossing_cells.get((basin, other))
        if cells is None:
            k = self.basin_graph[basin][other]["index"]
            a, ca, cb = self.basin_borders["a"][k], self.basin_borders["cell_a"][k], \
                self.basin_borders["cell_b"][k]
            cells = (int(ca), int(cb)) if a == basin else (int(cb), int(ca))
            self._crossing_cells[basin, other] = cells
        return cells

    def _finish(self, rows, cols, basins, component, taut=False, regions=None):
        # Only the points in the path's component of free space are kept:
        # NaN poses (no free cell in the block) and poses in a pocket of free
        # space that clutter encloses cannot be reached from the rest.
        rows, cols, clearance = self._cleaned(rows, cols, component)
        if taut and rows.shape[0] > 2:
            keep = pull_keeping_clearance(self.passable, self.distance_m, rows, cols)
            rows, cols = rows[keep], cols[keep]
            clearance = None
        if clearance is None:
            clearance = polyline_clearances(self.passable, self.distance_m, rows, cols)
        if rows.shape[0] == 1:
            clearance = point_clearances(self.passable, self.distance_m, rows, cols)
        length = float(np.hypot(np.diff(rows), np.diff(cols)).sum()) * self.grid.resolution
        x, y = self.grid.cell_to_world(rows, cols)
        if regions is None:
            regions = _without_repeats(self.region_of_basin[np.asarray(basins, dtype=np.int64)]
                                       .tolist())
        return Route(poses=np.stack([x, y], axis=1), rows=rows, cols=cols, length_m=length,
                     min_clearance_m=float(clearance.min()) if clearance.size else 0.0,
                     regions=regions, basins=[int(b) for b in basins])

    def clean(self, rows, cols):
        """Drop repeated and collinear points; replace segments that are not free,
        or that pass much closer to an obstacle than both of their ends.

        A mean-shift step is a straight line through safe working cells, and a
        cell can be safe (its smoothed clearance high) a few cells from a thin
        wall, so a step can graze a door jamb. Such a segment, and any segment
        that is not free at full resolution, is replaced by the widest free
        path between its ends (highest least clearance, then shortest),
        pulled taut without lowering its clearance.

        Parameters
        ----------
        rows, cols : ndarray of float64
            A polyline in fractional map cells whose points are all free and
            in one component of free space.

        Returns
        -------
        rows, cols : ndarray of float64
            A polyline with the same ends whose every segment is free at full
            resolution.
        """
        return self._cleaned(rows, cols)[:2]

    def _cleaned(self, rows, cols, component=-1):
        # clean() of the points in ``component`` (all points when < 0), and
        # the clearance of each segment when no segment was repaired (else None).
        rows, cols, clearance, to_fix = checked_polyline(
            self.component, component, self.passable, self.distance_m,
            np.ascontiguousarray(rows, dtype=np.float64),
            np.ascontiguousarray(cols, dtype=np.float64), GRAZING_RATIO)
        if to_fix.size == 0:
            return rows, cols, clearance if rows.shape[0] >= 2 else None
        # The repairs in one call: on a real map a path may need dozens.
        fixed_r, fixed_c, status, at = repaired_polyline(
            self.passable, self.distance_m, self.component, self.grid.resolution, rows, cols,
            clearance, to_fix, REPAIR_MARGIN)
        if status != DETOUR_FOUND:
            raise _detour_error(status, rows[at], cols[at], rows[at + 1], cols[at + 1])
        return fixed_r, fixed_c, None

    def _widest_cells(self, r0, c0, r1, c1):
        # The cells of the widest free path between two free points of one
        # component (:func:`segmap.kernels.paths.detour_cells`).
        cells, status = detour_cells(self.passable, self.distance_m, self.component,
                                     self.grid.resolution, float(r0), float(c0), float(r1),
                                     float(c1), REPAIR_MARGIN)
        if status != DETOUR_FOUND:
            raise _detour_error(status, r0, c0, r1, c1)
        return cells

    def _component_of_cell(self, cell):
        return int(self.component.ravel()[cell])

    # -- public queries ------------------------------------------------------------
    def convergence_path(self, row, col):
        """The ascent of map cell ``(row, col)`` to its basin's mode, as a Route."""
        cell = self._labelled_cell(row, col, "cell")
        ascent = self._ascent(cell)
        basin = int(self.descent_basin[cell])
        rows, cols = self._visit(ascent, self._mode_ascent(basin), through_modes=True)
        return self._finish(rows, cols, [basin], self._component_of_cell(cell))

    def basin_route(self, source, target, cost="length"):
        """Basins from ``source`` to ``target`` along the cheapest walk of the basin graph.

        The search always runs from the lower basin index and the answer is
        reversed when needed, so a route and its reverse take the same basins.
        It is :func:`networkx.dijkstra_path`'s walk, ties included.

        Returns
        -------
        list of int or None
            None when no walk joins the two basins.
        """
        import networkx as nx

        if cost not in COSTS:
            raise SegmapError(f"cost must be one of {', '.join(COSTS)}, got {cost!r}")
        low, high = sorted((int(source), int(target)))
        try:
            walk = nx.dijkstra_path(self.basin_graph, low, high, weight=cost)
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            return None
        return walk if low == source else walk[::-1]

    def route(self, start, goal, cost="clearance", through_modes=False):
        """A route between two world points.

        Parameters
        ----------
        start, goal : tuple of float
            World ``(x, y)`` in metres.
        cost : {"length", "clearance"}
            What the route minimises over the basin graph: the length of the
            edge paths, or their length divided by their least clearance (so
            narrow passages cost more).
        through_modes : bool
            Keep the climb to each basin's mode and back as the paper draws
            it, instead of cutting it where the two chains meet.

        Returns
        -------
        Route
            Where the two points lie in one piece of free space but no walk of
            the basin graph joins their basins (the free space between them
            belongs to no region: a passage narrower than ``sliver_width``),
            the route is the widest free path between them.

        Raises
        ------
        SegmapError
            When a point is outside the map, in an obstacle or unknown space,
            in free space no region reaches, or the two are not connected.
        """
        if cost not in COSTS:
            raise SegmapError(f"cost must be one of {', '.join(COSTS)}, got {cost!r}")
        start_cell = self._query_cell(start, "start")
        goal_cell = self._query_cell(goal, "goal")
        component = self._component_of_cell(start_cell)
        if component != self._component_of_cell(goal_cell):
            raise SegmapError(f"no route from start ({_xy(start)}) to goal ({_xy(goal)}): "
                              "they lie in parts of the free space that do not connect")
        start_r, start_c = self.grid.world_to_fractional_cell(*start)
        goal_r, goal_c = self.grid.world_to_fractional_cell(*goal)
        source, target = int(self.descent_basin[start_cell]), int(self.descent_basin[goal_cell])
        basins = self.basin_route(source, target, cost)
        if basins is None:
            return self._free_route(start_r, start_c, goal_r, goal_c, component)
        rows, cols = self._raw_path(basins, self._ascent(start_cell, keep=False),
                                    self._ascent(goal_cell, keep=False), through_modes)
        rows = np.concatenate([[start_r], rows, [goal_r]])
        cols = np.concatenate([[start_c], cols, [goal_c]])
        return self._finish(rows, cols, basins, component, taut=not through_modes)

    def _free_route(self, r0, c0, r1, c1, component):
        # The widest free path, for two points the basin graph does not join;
        # the regions and basins are those of the cells it passes.
        cells = self._widest_cells(r0, c0, r1, c1)
        rows, cols = pulled_detour(self.passable, self.distance_m, float(r0), float(c0),
                                   float(r1), float(c1), cells)
        labels = self.descent_basin[cells]
        basins = _without_repeats(labels[labels >= 0].tolist())
        regions = _without_repeats(self.region_of_basin[np.asarray(basins, dtype=np.int64)]
                                   .tolist())
        return self._finish(rows, cols, basins, component, regions=regions)

    def region_crossings(self):
        """For each pair of touching regions, the basin crossing of highest clearance.

        Regions touch where their free cells are 8-neighbours (clutter the
        segmentation labels with a region cannot be crossed); a free cell
        counts for the region of the basin its descent reaches (its own but in
        a piece of a basin that only clutter joins to the rest).

        Returns
        -------
        list of dict
            ``a < b`` (region ids), ``basin_a``, ``basin_b``, ``cell_a``,
            ``cell_b`` (flat map cells of the crossing), ``clearance`` and
            ``border_cells`` (cells of either region touching the other),
            sorted by ``(a, b)``.
        """
        if self._crossings is None:
            self._crossings = self._find_region_crossings()
            self._crossing_of = {(c["a"], c["b"]): c for c in self._crossings}
        return self._crossings

    def _find_region_crossings(self):
        # One sort over the basin borders: of each pair of regions, the usable
        # basin border of highest clearance, ties to the lowest border index.
        # Cells of two regions touch where cells of two of their basins do.
        a, b, cell_a, cell_b, diagonal = self._touching
        region_a = self.region_of_basin[a].astype(np.int64) - 1
        region_b = self.region_of_basin[b].astype(np.int64) - 1
        across = (region_a != region_b) & (region_a >= 0) & (region_b >= 0)
        regions = summarise_borders(ordered_pairs(region_a[across], region_b[across],
                                                  cell_a[across], cell_b[across],
                                                  diagonal[across]), self.distance_m)
        borders = self.basin_borders
        ra = self.region_of_basin[borders["a"]].astype(np.int64)
        rb = self.region_of_basin[borders["b"]].astype(np.int64)
        between = np.flatnonzero((ra != rb) & np.isfinite(self.border_length))
        if between.size == 0:
            return []
        low, high = np.minimum(ra, rb)[between], np.maximum(ra, rb)[between]
        base = int(high.max()) + 1
        key = low * base + high
        order = np.lexsort((between, -borders["clearance"][between], key))
        first = order[np.r_[True, key[order][1:] != key[order][:-1]]]
        best = between[first]
        region_keys = (regions["a"] + 1) * base + (regions["b"] + 1)
        where = np.searchsorted(region_keys, key[first])
        flip = ra[best] != low[first]
        crossings = []
        for k, index, swap, a, b, at in zip(best.tolist(), best.tolist(), flip.tolist(),
                                            low[first].tolist(), high[first].tolist(),
                                            where.tolist()):
            pick = ("b", "a") if swap else ("a", "b")
            crossings.append({
                "a": a, "b": b,
                "basin_a": int(borders[pick[0]][k]), "basin_b": int(borders[pick[1]][k]),
                "cell_a": int(borders["cell_" + pick[0]][k]),
                "cell_b": int(borders["cell_" + pick[1]][k]),
                "clearance": float(borders["clearance"][k]),
                "border_cells": int(regions["border_cells"][at])})
        return crossings

    def region_edge_path(self, region_a, region_b, through_modes=False):
        """The path of a region edge: centre of ``region_a`` -> passage -> centre of ``region_b``.

        Inside each region the path follows the region's own basins (shortest
        by length) from the centre's basin to the basin of the crossing; all
        edges of a region come from one search from its centre's basin. A
        centre inside clutter (which the mean-shift looks through) is not
        free: the path then ends at the last free point of its chain.
        """
        key = (int(region_a), int(region_b), bool(through_modes))
        if key not in self._edge_paths:
            self._edge_paths[key] = self._region_edge_path(*key)
        return self._edge_paths[key]

    def _region_edge_path(self, region_a, region_b, through_modes):
        pair = tuple(sorted((region_a, region_b)))
        self.region_crossings()
        crossing = self._crossing_of.get(pair)
        if crossing is None:
            raise SegmapError(f"regions {region_a} and {region_b} do not touch")
        if crossing["a"] != region_a:
            crossing = {**crossing, "basin_a": crossing["basin_b"], "basin_b": crossing["basin_a"],
                        "cell_a": crossing["cell_b"], "cell_b": crossing["cell_a"]}
        inside_a = self._walk_from_centre(region_a, crossing["basin_a"])
        inside_b = self._walk_from_centre(region_b, crossing["basin_b"])[::-1]
        basins = inside_a + inside_b
        rows, cols = self._raw_path(basins, self._mode_ascent(basins[0]),
                                    self._mode_ascent(basins[-1]), through_modes)
        (row_a, col_a), (row_b, col_b) = self.centres[region_a - 1], self.centres[region_b - 1]
        rows = np.concatenate([[row_a], rows, [row_b]])
        cols = np.concatenate([[col_a], cols, [col_b]])
        return self._finish(rows, cols, basins, self._component_of_cell(crossing["cell_a"]))

    def _walk_from_centre(self, region, target):
        # Basins from the region's representative to ``target``: one shortest
        # path tree per region over its own basins, kept for all its edges.
        # Where the basin graph does not join them (the centre lies in a piece
        # of free space apart from the passage, which clutter labelled with
        # the region encloses), the walk is the passage's basin alone, and the
        # path keeps only its points in the passage's piece of free space.
        source = int(self.representative[region - 1])
        for inside in (True, False):
            pred = self._tree(region, source, inside)
            if target in pred:
                walk = [target]
                while walk[-1] != source:
                    walk.append(pred[walk[-1]][0])
                return walk[::-1]
        return [target]

    def _tree(self, region, source, inside):
        # networkx's predecessors of a single-source Dijkstra: the first
        # predecessor of each node is the one networkx.dijkstra_path takes.
        # ``inside`` searches the graph of the edges within regions, in which
        # the source's component lies in its region; the whole basin graph is
        # searched only for a region whose basins touch through clutter.
        import networkx as nx

        key = (region, inside)
        if key not in self._trees:
            graph = self._inside_graph() if inside else self.basin_graph
            self._trees[key] = nx.dijkstra_predecessor_and_distance(graph, source,
                                                                    weight="length")[0]
        return self._trees[key]

    def _inside_graph(self):
        import networkx as nx

        if self._inside is None:
            # The same edges in the same order as the basin graph, so ties
            # between walks go the same way.
            region = self.region_of_basin
            self._inside = nx.Graph()
            self._inside.add_nodes_from(self.basin_graph)
            self._inside.add_edges_from(edge for edge in self._edges
                                        if region[edge[0]] == region[edge[1]])
        return self._inside

    # -- query checks ----------------------------------------------------------------
    def _query_cell(self, point, name):
        x, y = (float(v) for v in point)
        row, col = self.grid.world_to_cell(x, y)
        row, col = int(row), int(col)
        inside = bool(self.grid.contains(row, col))
        if not inside:
            # A crop keeps every known cell: beyond it but inside the image is unknown space.
            row0, col0 = self.grid.offset
            height, width = self.grid.full_shape
            if not (0 <= row + row0 < height and 0 <= col + col0 < width):
                raise SegmapError(f"{name} ({_xy(point)}) is outside the map")
        if not inside or not self.passable[row, col]:
            raise SegmapError(f"{name} ({_xy(point)}) is in an obstacle or in unknown space")
        cell = row * self.grid.shape[1] + col
        if self.descent_basin[cell] < 0:
            raise SegmapError(f"{name} ({_xy(point)}) is in free space that no region reaches")
        return cell

    def _labelled_cell(self, row, col, name):
        row, col = int(row), int(col)
        if not bool(self.grid.contains(row, col)) or not self.passable[row, col] \
                or self.descent_basin[row * self.grid.shape[1] + col] < 0:
            raise SegmapError(f"{name} ({row}, {col}) is not in free space that a region reaches")
        return row * self.grid.shape[1] + col


def _xy(point):
    return ", ".join(f"{float(v):g}" for v in point)


def _detour_error(status, r0, c0, r1, c1):
    # The error of a repair that found no path (an internal invariant failed).
    if status == DETOUR_NOT_FREE:
        return SegmapError(f"internal: a path point ({r0}, {c0}) or ({r1}, {c1}) is not free")
    if status == DETOUR_APART:
        return SegmapError(f"internal: ({r0}, {c0}) and ({r1}, {c1}) lie in parts of the "
                           "free space that do not connect")
    return SegmapError(f"internal: no free path between ({r0}, {c0}) and ({r1}, {c1})")


def _without_repeats(values):
    out = []
    for value in values:
        if not out or out[-1] != value:
            out.append(value)
    return out


def _rounded_poses(poses):
    return np.round(np.asarray(poses, dtype=np.float64).reshape(-1, 2), DECIMALS).tolist()


def region_centres(segmentation):
    """Each region's centre as fractional map ``(row, col)``, region ``k`` at ``k - 1``."""
    return np.array([[r.row, r.col] for r in segmentation.regions], dtype=np.float64).reshape(-1, 2)


def representative_basins(segmentation):
    """The basin whose mode is each region's centre (the region's densest basin)."""
    ms, working = segmentation.mean_shift, segmentation.working
    regions = segmentation.regions
    if not regions:
        return np.zeros(0, dtype=np.int64)
    # All regions at once (a map may have hundreds): each region's basins in their
    # order, the nearest mode first and, among equally near ones, the first listed.
    counts = np.array([len(region.basins) for region in regions], dtype=np.int64)
    basins = np.concatenate([np.asarray(region.basins, dtype=np.int64) for region in regions])
    owner = np.repeat(np.arange(len(regions)), counts)
    centres = region_centres(segmentation)
    rows, cols = working.cell_centres(ms.basin_mode[basins])
    distance = np.hypot(rows - centres[owner, 0], cols - centres[owner, 1])
    order = np.lexsort((np.arange(basins.size), distance, owner))
    return basins[order[np.r_[0, np.cumsum(counts)[:-1]]]]


# -- paths.json ------------------------------------------------------------------------
def paths_record(segmentation, planner=None):
    """The content of ``paths.json``: every region edge's path in world metres."""
    planner = planner or Planner.from_segmentation(segmentation)
    edges = [_edge_record(crossing, path, _rounded_poses(path.poses))
             for crossing, path in _edge_paths(planner)]
    return _paths_file(segmentation.grid, edges)


def _edge_paths(planner):
    return [(crossing, planner.region_edge_path(crossing["a"], crossing["b"]))
            for crossing in planner.region_crossings()]


def _edge_record(crossing, path, poses):
    return {"from": crossing["a"], "to": crossing["b"],
            "length_m": round(path.length_m, DECIMALS),
            "min_clearance_m": round(path.min_clearance_m, DECIMALS), "poses": poses}


def _paths_file(grid, edges):
    # The map's own origin (of the uncropped image), as segmentation.json has it.
    return {"frame_id": "map", "resolution": grid.resolution,
            "origin": [round(float(v), 9) for v in image_origin(grid)], "edges": edges}


def paths_json_bytes(segmentation, planner=None):
    """``paths.json`` as UTF-8 bytes: ``json.dumps`` of :func:`paths_record`, the poses' text
    written by :mod:`segmap.jsontext`."""
    planner = planner or Planner.from_segmentation(segmentation)
    paths = _edge_paths(planner)
    poses = [np.asarray(path.poses, dtype=np.float64).reshape(-1, 2) for _, path in paths]
    starts = np.zeros(len(poses) + 1, dtype=np.int64)
    np.cumsum([p.shape[0] for p in poses], out=starts[1:])
    texts = point_list_texts(np.concatenate(poses) if poses else np.zeros((0, 2)), starts,
                             DECIMALS)
    if texts is None:  # a pose beyond what the kernel spells: json writes every one
        return json_bytes(paths_record(segmentation, planner))
    edges = [_edge_record(crossing, path, placeholder(k))
             for k, (crossing, path) in enumerate(paths)]
    return dumps_with_raw(_paths_file(segmentation.grid, edges), texts)


# -- routing.npz: what `segmap path --segmentation` needs ------------------------------
def grid_fingerprint(grid):
    """A digest of the cells, resolution, origin and crop window of a grid."""
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(grid.cells, dtype=np.uint8).tobytes())
    digest.update(json.dumps([list(grid.shape), float(grid.resolution),
                              [float(v) for v in grid.origin],
                              None if grid.window is None else [int(v) for v in grid.window]]
                             ).encode())
    return digest.hexdigest()


def routing_npz_bytes(segmentation):
    """``routing.npz``: the arrays a planner needs that the map and parameters do not give.

    Written as a zip with fixed timestamps, so the same segmentation always
    gives the same bytes; ``numpy.load`` reads it. Integers are stored in the
    smallest type that holds them (basins and steps in 8 bits on most maps)
    and deflated at the fastest level, since writing the file is part of
    every run.
    """
    ms, working = segmentation.mean_shift, segmentation.working
    arrays = {
        "format": np.array(ROUTING_FORMAT, dtype=np.int64),
        "fingerprint": np.array(grid_fingerprint(segmentation.grid)),
        "factor": np.array(working.factor, dtype=np.int64),
        "working_shape": np.array(working.shape, dtype=np.int64),
        "basin_labels": _compact(segmentation.basin_labels),
        "region_of_basin": _compact(segmentation.region_of_basin),
        "representative": representative_basins(segmentation),
        "centres": region_centres(segmentation),
        # A successor is a step of a few working cells away: stored as that
        # step, it fits in 16 bits and deflates in a quarter of the time.
        "next_step": _compact(_next_step(ms.next_cell)),
        "no_next": _compact(np.minimum(ms.next_cell, 0)),
        "steps": _compact(ms.steps),
        "basin_of_cell": _compact(ms.basin_of_cell),
        "basin_mode": np.asarray(ms.basin_mode, dtype=np.int64),
    }
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, array in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, array, allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            archive.writestr(info, member.getvalue(), compresslevel=1)
    return buffer.getvalue()


def _next_step(next_cell):
    # Each working cell's successor as an offset from it (0 where it has none).
    next_cell = np.asarray(next_cell, dtype=np.int64)
    return np.where(next_cell >= 0, next_cell - np.arange(next_cell.shape[0]), 0)


def _next_cell(next_step, no_next):
    # The inverse of _next_step, with the negative marks of the cells without a successor.
    step = np.asarray(next_step, dtype=np.int64)
    return np.where(no_next < 0, no_next, step + np.arange(step.shape[0])).astype(np.int32)


def _compact(values):
    # The smallest of int8, int16 and int32 (or int64) that holds every value:
    # deflate's time follows the bytes, and most maps have under 128 basins.
    values = np.ascontiguousarray(values)
    low = int(values.min()) if values.size else 0
    high = int(values.max()) if values.size else 0
    for kind in (np.int8, np.int16, np.int32):
        info = np.iinfo(kind)
        if info.min <= low and high <= info.max:
            return values.astype(kind, copy=False)
    return values.astype(np.int64, copy=False)


def _read_routing(path):
    if not path.is_file():
        raise SegmapError(f"no {ROUTING_FILE} here: segment the map again with this version "
                          "of segmap", path.parent)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as error:
        raise SegmapError(f"cannot read: {error}", path) from None
    if int(arrays.get("format", -1)) != ROUTING_FORMAT:
        raise SegmapError("was written by another version of segmap; segment the map again", path)
    return arrays


def _read_record(folder):
    path = folder / "segmentation.json"
    if not folder.is_dir():
        raise SegmapError("no such folder", folder)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SegmapError("no segmentation.json here: not a segmentation folder", folder) from None
    except (OSError, ValueError) as error:
        raise SegmapError(f"cannot read: {error}", path) from None


def _passable(grid, params):
    # As segmap.api.passable_cells, without importing the segmentation stages.
    if params.unknown == "free":
        return grid.cells != OCCUPIED
    return grid.cells == FREE


def distance_to_obstacles_m(passable, resolution):
    """Distance (metres) of every passable cell to the nearest other cell, the
    map's border counting as an obstacle: the segmentation's ``distance_m``,
    computed as :func:`segmap.api.segment` does."""
    from .kernels.labels import distance_to_false

    return distance_to_false(np.ascontiguousarray(passable)) * resolution
