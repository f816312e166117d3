"""The public entry point: ``segment(grid, params)`` returning one :class:`Segmentation`."""

import time
from dataclasses import dataclass, field

import numpy as np

from .clearance import WorkingGrid, build_working_grid, known_part, outside_space
from .grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, check_resolution
from .kernels.labels import count_labels, distance_to_false, free_and_near_counts, lookup
from .kernels.walls import (across_fronts, between_wall_ends, borders_onto_openings,
                            cells_beyond_fronts, front_lines)
from .furniture import label_furniture
from . import furniture as furniture_shapes  # its FURNITURE_ELONGATION, read when used (sweeps)
from . import fusion
from .fusion import (ConvexityTest, freestanding_furniture, furniture_passages, fuse_by_saddle,
                     near_border_widths, without_cracks)
from .geometry import thin_parts
from .meanshift import MeanShift, rerun_within, run_mean_shift
from .params import Params
from . import stems as stem_shapes  # its CORRIDOR, read when used (the sweeps set it)
from .stems import narrow_stems
from .walls import WallLinesNear, bay_fronts
from .regions import (Partition, basin_image, build_regions, drop_scan_leaks, fill_free_space,
                      keep_regions_whole, label_adjacency, merge_small_regions, recount_cells,
                      refill_free_space)


@dataclass(eq=False)
class Segmentation:
    """Everything one segmentation produced.

    Attributes
    ----------
    grid : OccupancyGrid
        The map that was segmented: the given grid cut to its known cells
        (:func:`segmap.clearance.known_part`) where unknown cells are
        obstacles, so the arrays below have its shape; ``grid.window`` says
        where it lies in the image, and :meth:`labels_in_image_frame` puts
        the labels back.
    params : Params
    working : WorkingGrid
        Obstacles, clearance D~ and safe area on the working grid.
    mean_shift : MeanShift
        Successors (convergence paths), densities and basins on the working grid.
    labels : ndarray of int32, shape grid.shape
        0 = no region, k = region k, at the map's resolution.
    basin_labels : ndarray of int32, shape grid.shape
        The mean-shift basin of each map cell, -1 for none.
    region_of_basin : ndarray of int32, shape (n_basins,)
        Region id of each basin, 0 where the basin was dropped.
    regions : list of Region
    distance_m : ndarray of float64, shape grid.shape
        Distance of each passable map cell to the nearest obstacle, metres.
    timings : dict
        Seconds per stage.
    """

    grid: OccupancyGrid
    params: Params
    working: WorkingGrid
    mean_shift: MeanShift
    labels: np.ndarray
    basin_labels: np.ndarray
    region_of_basin: np.ndarray
    regions: list
    distance_m: np.ndarray
    timings: dict = field(default_factory=dict)

    @property
    def n_regions(self):
        return len(self.regions)

    @property
    def passable(self):
        """Map cells a path may use: free, and unknown ones when unknown counts as free."""
        return passable_cells(self.grid, self.params)

    def labels_in_image_frame(self):
        """``labels`` placed back into the original (uncropped) image."""
        return self.grid.uncrop(self.labels, fill=0)

    def stats(self):
        """Counts worth reporting alongside the regions."""
        # Every labelled cell is one region's (labels are the ids 1..n), so the regions' own
        # counts add up to it without another pass over the map.
        return {**self.mean_shift.stats, "regions": self.n_regions,
                "labelled_cells": sum(int(region.n_cells) for region in self.regions),
                "working_factor": self.working.factor,
                "working_resolution": self.working.resolution}


def passable_cells(grid, params):
    if params.unknown == "free":
        return grid.cells != OCCUPIED
    return grid.cells == FREE


def fill_sources(working, mean_shift, labelled, distance, fill):
    """The working cell each map cell takes its basin from, -1 for none.

    A map cell of a working cell with a basin takes that cell; with ``fill``,
    every ``labelled`` cell connected to one takes the cell the fill reached it
    from (widest space first, :func:`segmap.regions.fill_free_space`). The fill
    only copies labels along its wave, and the wave's course depends on which
    cells start labelled, not on their values: so these sources give the basin
    labels of any mean-shift whose basins cover the same working cells, the
    same as filling its basin image would (:func:`basin_labels_of`).

    Returns
    -------
    ndarray of int32, shape working.map_shape
    """
    source = np.arange(mean_shift.basin_of_cell.shape[0], dtype=np.int32)
    source[mean_shift.basin_of_cell < 0] = -1
    sources = basin_image(working, source, labelled)
    del source
    if fill:
        fill_free_space(sources, labelled, distance)
    return sources


def basin_labels_of(mean_shift, sources):
    """Map-resolution basin labels (-1 for none) from :func:`fill_sources`' sources."""
    return lookup(mean_shift.basin_of_cell.astype(np.int32, copy=False), sources, np.int32(-1))


def stem_basin_labels(working, mean_shift, sources, covered, labelled, distance, fill):
    """Basin labels after the stems' rerun, from the first fill's ``sources``.

    The rerun gives the stems' cells new basins: their map cells, and the cells
    the fill reached from them, follow with no new fill. A stem cell may be
    left with no basin (it cannot move within its stem): the map cells that
    came from it are filled again from around them, as if they had never
    been labelled. Where the rerun gives a basin to a working cell that had
    none (``covered``: the cells that had one), the fill is run again.
    """
    now_covered = mean_shift.basin_of_cell >= 0
    if (now_covered & ~covered).any():
        sources = fill_sources(working, mean_shift, labelled, distance, fill)
    basin_labels = basin_labels_of(mean_shift, sources)
    lost = covered & ~now_covered
    if lost.any():
        cells = np.flatnonzero(lookup(lost, sources, False))
        basin_labels.flat[cells] = -1
        if fill:
            refill_free_space(basin_labels, labelled, distance, cells)
    return basin_labels


def group_basins(grid, params, mean_shift, basin_labels, distance, furniture=None, walls=None,
                 fronts=None, walled=None, beyond=None):
    """The basins grouped into regions: fusion by saddle, then small regions merged.

    ``furniture``: the map's freestanding furniture
    (:func:`segmap.fusion.freestanding_furniture`), for the borders that it
    bounds; None where there is none, or to treat every border alike.
    ``walls``: the map's walls (obstacles without clutter, at the map's
    resolution), for the wall lines that tell a narrowing passage from a
    doorway (:data:`segmap.fusion.NARROWINGS`) and the wall ends that make
    an opening a room boundary however wide (:data:`segmap.fusion.WALL_ENDS`);
    None judges every border by the fusion ratio.

    ``fronts``: the fronts of rows of bays (:func:`segmap.walls.bay_fronts`), found from these
    basins' borders when not given (with ``walls``); a border across one is kept like one
    between wall ends (:data:`segmap.fusion.BAY_FRONTS`). ``walled``: the distance with the
    fronts as walls, and ``beyond``: the basins (bool, one per basin) of the space the bays open
    onto; a border of one of those is judged by ``walled``: by how wide that space is, not the
    bays behind it.

    Returns
    -------
    partition : Partition
    openings : tuple of ndarray
        The borders kept apart between wall ends or across a front: their basins (n, 2) and
        openings (n, 4), for :func:`segmap.kernels.walls.borders_onto_openings`.
    fronts : ndarray of float64, shape (m, 6)
    """
    n_basins = mean_shift.n_basins
    partition = Partition(n_basins)
    fusing = params.fusion_ratio is not None and n_basins > 1
    by_furniture = furniture is not None and fusion.FURNITURE_PASSAGE is not None
    by_walls = (walls is not None and fusion.NARROWINGS and fusion.FURNITURE_PASSAGE is not None
                and params.convex_fusion_below is not None)
    by_wall_ends = walls is not None and fusion.WALL_ENDS
    by_fronts = walls is not None and fusion.BAY_FRONTS
    # The saddles' cells are for the fusion's rules only; without fusion no rule asks.
    adjacency = label_adjacency(basin_labels, distance,
                                with_cells=fusing and (by_furniture or by_walls or by_wall_ends
                                                       or by_fronts))
    pairs, counts, saddles = adjacency[:3]
    if fusing:
        widths = near_border_widths(basin_labels, distance, pairs,
                                    params.fusion_reach / grid.resolution)
        if walled is not None and len(pairs):
            # Beyond a front, the fronts are walls: a stretch of the corridor is as wide as the
            # corridor, not as the bay behind it, and its border with the bay is closed.
            past = beyond[pairs[:, 0]] | beyond[pairs[:, 1]]
            saddles = np.where(past, label_adjacency(basin_labels, walled)[2], saddles)
            widths = np.where(past[:, None], near_border_widths(
                basin_labels, walled, pairs, params.fusion_reach / grid.resolution), widths)
        convexity = None
        if params.convex_fusion_below is not None:
            convexity = ConvexityTest(basin_labels, distance, n_basins,
                                      below=params.convex_fusion_below,
                                      max_loss=params.convexity_loss)
        passages = None
        if by_furniture:
            passages = furniture_passages(adjacency[3], saddles, furniture, grid.shape[1])
        narrowing = None
        if by_walls:
            lines = WallLinesNear(walls, basin_labels, grid.resolution)

            def regions_of(basins):
                return np.array([-1 if basin < 0 else partition.find(basin)
                                 for basin in basins.tolist()])

            def narrowing(a, b, cell):
                return convexity.continues(a, b, stem_shapes.CORRIDOR) and not lines.between(
                    a, b, cell, regions_of)

        wall_ends = np.zeros(len(pairs), dtype=bool)
        openings = np.full((len(pairs), 4), np.nan)
        if by_wall_ends:
            scale = fusion.WALL_END / grid.resolution
            wall_ends, openings = between_wall_ends(walls, distance, basin_labels, pairs,
                                                    adjacency[3], scale, scale)
        if by_fronts:
            if fronts is None:
                fronts = bay_fronts(walls, distance, adjacency[3], grid.resolution,
                                    fusion.WALL_END, params.furniture_max_area)
            if len(fronts):
                across, front_openings = across_fronts(
                    basin_labels, distance, pairs, adjacency[3], fronts,
                    int(np.ceil(2 * fusion.WALL_END / grid.resolution)) + 2)
                openings = np.where((across & ~wall_ends)[:, None], front_openings, openings)
                wall_ends |= across
        fused_saddles, widths = without_cracks(saddles, widths,
                                               params.passage_width / 2 / grid.resolution)
        fuse_by_saddle(partition, pairs, fused_saddles, widths, params.fusion_ratio, convexity,
                       passages, fusion.FURNITURE_PASSAGE,
                       saddle_cells=adjacency[3] if len(adjacency) > 3 else None,
                       narrowing=narrowing, wall_ends=wall_ends)
    cell_counts = count_labels(basin_labels, n_basins, np.zeros((0, 0), dtype=bool)).astype(float)
    merge_small_regions(partition, cell_counts, pairs, counts,
                        params.min_region_area / grid.resolution ** 2)
    kept = np.zeros(len(pairs), dtype=bool)
    if fusing and (by_wall_ends or by_fronts):
        roots = partition.roots()
        kept = wall_ends & (roots[pairs[:, 0]] != roots[pairs[:, 1]])
    fronts = np.zeros((0, 6)) if fronts is None else fronts
    return partition, (pairs[kept], openings[kept] if kept.any() else np.zeros((0, 4))), fronts


def _working_fronts(fronts, factor):
    """Fronts (:func:`segmap.walls.bay_fronts`) in working cells: a map cell's centre r is at
    (r + 0.5) / factor - 0.5 of the working grid."""
    fronts = np.array(fronts, dtype=np.float64)
    fronts[:, :4] = (fronts[:, :4] + 0.5) / factor - 0.5
    return fronts


def _regions_of_basins(partition):
    """Region (root basin) of each basin, -1 for a dropped one."""
    roots = partition.roots()
    return np.where(partition.dropped[roots], -1, roots).astype(np.int32)


def _coarse_regions(mean_shift, partition, shape):
    """Region (root basin) of each working cell, -1 for none or a dropped region."""
    return lookup(_regions_of_basins(partition), mean_shift.basin_of_cell.reshape(shape),
                  np.int32(-1))


def segment(grid, params=None):
    """Segment an occupancy grid into regions by clearance mean-shift.

    Parameters
    ----------
    grid : OccupancyGrid
    params : Params, optional
        Defaults to ``Params()``.

    Returns
    -------
    Segmentation

    Raises
    ------
    SegmapError
        For a grid whose cells are not a map's (:data:`segmap.grid.RESOLUTION_RANGE`).
    """
    params = params or Params()
    check_resolution(grid.resolution, "the grid's resolution")
    timings = {}
    clock = time.perf_counter()

    def lap(name):
        nonlocal clock
        now = time.perf_counter()
        timings[name] = timings.get(name, 0.0) + now - clock
        clock = now

    grid = known_part(grid, params)
    working = build_working_grid(grid, params)
    lap("clearance")
    mean_shift = run_mean_shift(working, params)
    lap("mean_shift")

    passable = passable_cells(grid, params)
    # The stages judge widths without clutter, which would otherwise put a
    # saddle beside every table and noise pixel.
    open_space = ~working.map_obstacle
    distance = distance_to_false(np.ascontiguousarray(open_space))
    # With labelling "rooms" the fill also crosses clutter (furniture, unobserved specks): its cells
    # are then labelled with their room.
    labelled = open_space | passable if params.label_obstacles else passable
    # Free space too narrow for a passage is not part of the room it leaks from; it is
    # still free space, not an obstacle, so the furniture outlines do not claim it either.
    fillable = labelled
    if params.sliver_width is not None:
        fillable = labelled & ~thin_parts(open_space, distance,
                                          params.sliver_width / 2 / grid.resolution,
                                          params.sliver_area / grid.resolution ** 2)
    sources = fill_sources(working, mean_shift, fillable, distance, params.fill)
    basin_labels = basin_labels_of(mean_shift, sources)
    lap("fill")
    furniture = None
    if params.fusion_ratio is not None and fusion.FURNITURE_PASSAGE is not None:
        # Where unknown cells are obstacle, the space around the map is part of the walls' piece.
        # Furniture is compact, or no longer than the fusion's reach (the space a border's test
        # looks at); a long thin piece is a wall that meets no other.
        furniture = freestanding_furniture(working.map_obstacle, grid.resolution,
                                           params.furniture_max_area,
                                           working.outside if params.unknown == "free" else None,
                                           furniture_shapes.FURNITURE_ELONGATION,
                                           params.fusion_reach)
    partition, openings, fronts = group_basins(grid, params, mean_shift, basin_labels, distance,
                                               furniture, working.map_obstacle)
    lap("merge")

    if (params.stem_ratio is not None or len(fronts)) and mean_shift.n_basins > 0:
        # The sources give the basin labels again in one lookup; without them the stems' scratch
        # comes on top of both images, the peak memory of a large open map.
        del basin_labels
        coarse_regions = _coarse_regions(mean_shift, partition, working.shape)
        if params.stem_ratio is not None:
            # On a working grid of the map's own cells its obstacles are the map's, whose
            # distance is at hand: a second one would add eight bytes per cell to the peak
            # memory.
            working_distance = distance if working.factor == 1 else distance_to_false(
                np.ascontiguousarray(~working.obstacle))
            stems = narrow_stems(coarse_regions, working_distance, ratio=params.stem_ratio,
                                 min_cells=params.min_region_area / working.resolution ** 2)
            del working_distance
        else:
            stems = np.zeros(working.shape, dtype=bool)
        barrier = strips = None
        if len(fronts):
            # The stretch of corridor in front of a bay that took it gets basins of its own, as
            # a stem does, and the bay keeps its own: no shift crosses the front.
            working_fronts = _working_fronts(fronts, working.factor)
            strips = cells_beyond_fronts(coarse_regions, working_fronts,
                                         fusion.WALL_END / working.resolution)
            if strips.any():
                stems |= strips
                barrier = front_lines(working.shape, working_fronts, 0.75)
        del coarse_regions
        if stems.any():
            covered = mean_shift.basin_of_cell >= 0
            mean_shift = rerun_within(mean_shift, working, params, stems, reuse=True,
                                      barrier=barrier)
            lap("stems")
            basin_labels = stem_basin_labels(working, mean_shift, sources, covered, fillable,
                                             distance, params.fill)
            del covered
            lap("fill")
            # The stretches of corridor in front of the bays are judged as pieces of one
            # corridor, the fronts as its wall.
            walled = beyond = None
            if barrier is not None:
                walled = distance_to_false(np.ascontiguousarray(
                    open_space & ~front_lines(grid.shape, fronts, 0.75)))
                beyond = strips.ravel()[mean_shift.basin_mode]
            partition, openings, _ = group_basins(grid, params, mean_shift, basin_labels,
                                                  distance, furniture, working.map_obstacle,
                                                  fronts, walled, beyond)
            del walled, beyond, strips
            lap("merge")
        else:
            basin_labels = basin_labels_of(mean_shift, sources)
            lap("stems")
    del sources, furniture

    if len(openings[0]):
        # A room kept apart at an opening ends at the opening, not where the basins met.
        borders_onto_openings(basin_labels, _regions_of_basins(partition), *openings)
    keep_regions_whole(basin_labels, partition, fillable if params.fill else None, distance)
    del fillable
    # The distance paths keep to is to every obstacle, clutter included; computed only now,
    # so the two full-size distances are never held at once.
    if np.array_equal(open_space, passable):
        distance *= grid.resolution
        distance_m = distance
    else:
        del distance
        distance_m = distance_to_false(np.ascontiguousarray(passable)) * grid.resolution
    del open_space, passable
    if params.sliver_width is not None and params.unknown == "occupied":
        # A fan's rays have unknown space on both sides, however small its pieces between them
        # (they count as clutter, not as walls); a room with furniture, scan speckle or salt
        # noise in it has occupied cells near most of its free cells too, but not unknown ones.
        unknown = grid.cells == UNKNOWN
        if unknown.any():
            free, near = free_and_near_counts(basin_labels, mean_shift.n_basins, distance_m > 0,
                                              unknown,
                                              params.sliver_width / 2 / grid.resolution)
            del unknown
            drop_scan_leaks(partition, free, near)
    labels, regions, region_of_basin = build_regions(grid, working, mean_shift, basin_labels,
                                                     partition, distance_m)
    lap("regions")
    if params.label_obstacles:
        # Furniture stands inside the building: the unknown space around the map is not claimed.
        outside = working.outside if working.outside is not None else outside_space(grid.cells)
        # In place, and without the masks it was made of: on a large map this stage holds the
        # peak memory.
        claimable = labels > 0
        claimable |= labelled
        del labelled
        claimable |= outside
        np.logical_not(claimable, out=claimable)
        labels = label_furniture(labels, claimable, grid.resolution,
                                 passage=params.passage_width,
                                 max_area=params.furniture_max_area)
        regions = recount_cells(regions, labels, grid.resolution)
        lap("furniture")
    timings["total"] = sum(timings.values())
    return Segmentation(grid=grid, params=params, working=working, mean_shift=mean_shift,
                        labels=labels, basin_labels=basin_labels,
                        region_of_basin=region_of_basin, regions=regions,
                        distance_m=distance_m, timings=timings)


