"""Stage 3: from basins on the working grid to labelled regions at the map's resolution.

A basin's working cells hold only free map cells, so its label is copied to
every map cell inside them. With ``fill`` the remaining free cells take the
label of the basin whose wave reaches it first through free space, widest space first. Basins
are then grouped into regions: small ones join the neighbour they share the
longest border with, and isolated specks are dropped.

A region most of whose free cells lie within half the narrowest passage
(``sliver_width``) of unknown space is no place either: it is made of scan
leaks, the laser rays that a window or a glass wall lets out of the building,
each a line of free cells with unknown space on both sides, which the sliver
rule leaves out one by one but not where many of them overlap. Such a region
belongs to no region (:func:`drop_scan_leaks`). Unknown space only: furniture,
scan speckle and salt noise put occupied cells near most free cells of a
finely resolved room, but not unknown ones. The shared benchmark half has no
unknown cells, so the rule never applies there; on the real deployments the
regions it drops are the fans of rays outside the building.
"""

import heapq
from dataclasses import dataclass, replace

import numpy as np

from .kernels.fill import clearance_fill, clearance_refill
from .kernels.labels import (border_saddles, count_labels, label_maxima,
                             largest_piece_of_each_label, lookup, nearest_cells, upsample_labels)

#: A region is a scan leak when more than this share of its free cells lie within half the
#: narrowest passage of unknown space: most of them, so a room or a corridor, whose free cells
#: are mostly farther than that from the space beyond its walls, never is (a 1 x 2 m closet
#: with unknown space right behind its walls has about 0.3 of them so near). None keeps every
#: region (for the ablation).
LEAK_SHARE = 0.5


@dataclass(frozen=True)
class Region:
    """One region of a segmentation.

    Attributes
    ----------
    id : int
        Label in ``labels`` (1..n).
    row, col : float
        Centre in map cells (fractional image row and column): the mode of
        the region's densest basin.
    x, y : float
        The centre in world metres.
    area_m2 : float
        Area of the map cells labelled with ``id`` (free cells, and the
        clutter and furniture given to the region).
    n_cells : int
        Number of map cells labelled with ``id``.
    max_clearance : float
        Highest D~ over the region's safe cells (0..1, unitless).
    max_clearance_m : float
        Largest distance from a cell of the region to the nearest obstacle (metres).
    basins : tuple of int
        The mean-shift basins the region is made of.
    """

    id: int
    row: float
    col: float
    x: float
    y: float
    area_m2: float
    n_cells: int
    max_clearance: float
    max_clearance_m: float
    basins: tuple

    def to_dict(self):
        return {"id": self.id, "x": self.x, "y": self.y, "row": self.row, "col": self.col,
                "area_m2": self.area_m2, "n_cells": self.n_cells,
                "max_clearance": self.max_clearance, "max_clearance_m": self.max_clearance_m,
                "basins": list(self.basins)}


def basin_image(working, basin_of_cell, passable):
    """Map-resolution basin labels (-1 for none) from the working grid's basins.

    Always a new array (also when the grids coincide): the fill writes into
    it, and the mean-shift's basins must stay as they are.
    """
    coarse = np.ascontiguousarray(basin_of_cell.reshape(working.shape), dtype=np.int32)
    height, width = working.map_shape
    return upsample_labels(coarse, int(working.factor), height, width,
                           np.ascontiguousarray(passable))


#: The fill's priority levels per cell of distance: a quarter cell tells a doorway's middle from
#: its sides, finer steps only cost buckets.
FILL_LEVELS_PER_CELL = 4


def fill_free_space(labels, passable, distance, levels_per_cell=None):
    """Label every passable cell connected to a labelled one (in place); returns the count.

    The widest space is reached first (a watershed on ``distance``, cells
    to the nearest obstacle), so labels meet at the narrowest point between
    them: in doorways rather than half-way between their safe areas.
    """
    passable = np.ascontiguousarray(passable)
    levels = FILL_LEVELS_PER_CELL if levels_per_cell is None else levels_per_cell
    return int(clearance_fill(labels, passable, distance, levels))


def refill_free_space(labels, passable, distance, cells):
    """:func:`fill_free_space` again over ``cells``, cleared (-1) after a fill (in place).

    Each cleared cell takes its label from the labelled cells around it, widest
    space first; ``cells`` (flat indices, increasing) must be the only
    unlabelled passable cells beside a label. Costs what ``cells`` do, not the map.
    """
    clearance_refill(labels, np.ascontiguousarray(passable), distance, FILL_LEVELS_PER_CELL,
                     cells)


def largest_pieces(labels):
    """Cells in the largest 8-connected piece of their label (labels below 1 are none).

    Ties between pieces of one label go to the piece whose first cell comes
    first in raster order.
    """
    return largest_piece_of_each_label(np.ascontiguousarray(labels, dtype=np.int32))


def keep_regions_whole(basin_labels, partition, fillable, distance):
    """Clear every piece of a region but its largest, then fill the cleared cells again (in place).

    A region is the cells of its basins, and a basin's cells need not touch
    one another at the map's resolution: a mean-shift step jumps over other
    basins' cells, and a safe working cell can hold free cells that clutter
    or a sliver cuts off. Such stray pieces of a region are given to the
    regions around them by the same fill (widest space first), which grows
    every region only from its own cells, so
    each region ends as one 8-connected piece; a cleared cell that no region
    reaches again stays unlabelled, and so do all of them when ``fillable``
    is None (safe cells only, as in the paper).

    Returns
    -------
    int
        Number of cells cleared.
    """
    roots = partition.roots()
    region = np.where(partition.dropped[roots], -1, roots).astype(np.int32)
    region = lookup(region, basin_labels, np.int32(-1))
    region += 1
    stray = (region > 0) & ~largest_pieces(region)
    del region
    cells = np.flatnonzero(stray)
    del stray
    if cells.size:
        basin_labels.flat[cells] = -1
        if fillable is not None:
            # Only the cleared cells are unlabelled beside a label: the fill's other cells are
            # all labelled, its unreached ones touch none.
            refill_free_space(basin_labels, fillable, distance, cells)
    return int(cells.size)


def label_adjacency(labels, distance, with_cells=False):
    """Pairs of labels that are 8-neighbours somewhere, with how they touch.

    Parameters
    ----------
    labels : ndarray of int32
        Labels below 0 are ignored.
    distance : ndarray of float64
        Distance to the nearest obstacle, for the saddles.
    with_cells : bool
        Also return where each saddle is.

    Returns
    -------
    pairs : ndarray of int64, shape (n, 2)
        ``(a, b)`` with ``0 <= a < b``, sorted.
    counts : ndarray of int64, shape (n,)
        Touching cell pairs along each border.
    saddles : ndarray of float64, shape (n,)
        The widest point of each border: the largest min(distance) over its
        touching cell pairs.
    cells : ndarray of int64, shape (n,)
        With ``with_cells``: the saddle's cell (flat index), the narrower cell
        of the first touching pair in raster order that reaches it.
    """
    touching, values, narrower = border_saddles(np.ascontiguousarray(labels), distance)
    if touching.shape[0] == 0:
        empty = (np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0))
        return empty + (np.zeros(0, dtype=np.int64),) if with_cells else empty
    base = int(touching[:, 1].max()) + 1
    keys = touching[:, 0] * base + touching[:, 1]
    order = np.argsort(keys, kind="stable")
    keys, values = keys[order], values[order]
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    unique = keys[starts]
    counts = np.diff(np.r_[starts, keys.shape[0]])
    saddles = np.maximum.reduceat(values, starts)
    pairs = np.stack([unique // base, unique % base], axis=1)
    if not with_cells:
        return pairs, counts, saddles
    at_saddle = np.flatnonzero(values == np.repeat(saddles, counts))
    first = at_saddle[np.searchsorted(at_saddle, starts)]
    return pairs, counts, saddles, narrower[order][first]


class Partition:
    """Basins grouped into regions (union-find over basin indices)."""

    def __init__(self, n_basins):
        self.parent = np.arange(n_basins, dtype=np.int64)
        self.dropped = np.zeros(n_basins, dtype=bool)

    def find(self, basin):
        root = basin
        while self.parent[root] != root:
            root = self.parent[root]
        while self.parent[basin] != root:
            self.parent[basin], basin = root, self.parent[basin]
        return root

    def union(self, keep, other):
        keep, other = self.find(keep), self.find(other)
        if keep != other:
            self.parent[other] = keep
        return keep

    def roots(self):
        """The root of every basin (pointer jumping: O(n log n) without a Python loop)."""
        parent = self.parent
        while True:
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
        self.parent = parent.copy()
        return parent


def merge_small_regions(partition, cell_counts, pairs, counts, min_cells):
    """Merge regions below ``min_cells`` into the neighbour with the longest shared border.

    Smallest first; a small region with no neighbour is dropped, and so is a
    region with no cell at all whatever ``min_cells`` (its safe working cells
    lie over thin free space between thin obstacles, which the fill leaves
    out as slivers). Basin ``cell_counts`` and the basin adjacency
    ``pairs``/``counts`` are at map resolution.
    """
    if cell_counts.size == 0:
        return partition
    roots = partition.roots()
    size = np.bincount(roots, weights=cell_counts, minlength=roots.shape[0])
    alive = np.unique(roots)
    partition.dropped[alive[size[alive] == 0]] = True
    if min_cells <= 0:
        return partition
    border = {int(r): {} for r in np.unique(roots)}
    for a, b, n in zip(roots[pairs[:, 0]].tolist(), roots[pairs[:, 1]].tolist(), counts.tolist()):
        if a != b:
            border[a][b] = border[a].get(b, 0) + n
            border[b][a] = border[b].get(a, 0) + n
    heap = [(float(size[r]), r) for r in border if size[r] < min_cells and not partition.dropped[r]]
    heapq.heapify(heap)
    while heap:
        cells, region = heapq.heappop(heap)
        if region not in border or cells != size[region]:
            continue  # merged away, or grown since this entry was pushed
        neighbours = border.pop(region)
        if not neighbours:
            partition.dropped[region] = True
            continue
        into = min(neighbours, key=lambda r: (-neighbours[r], r))
        partition.union(into, region)
        size[into] += size[region]
        for other, n in neighbours.items():
            del border[other][region]
            if other != into:
                border[into][other] = border[into].get(other, 0) + n
                border[other][into] = border[other].get(into, 0) + n
        if size[into] < min_cells:
            heapq.heappush(heap, (float(size[into]), into))
    return partition


def drop_scan_leaks(partition, cell_counts, near_counts, share=None):
    """Drop the regions of ``partition`` (in place) most of whose cells lie near unknown space.

    Parameters
    ----------
    partition : Partition
    cell_counts, near_counts : ndarray, shape (n_basins,)
        Free cells of each basin, and those of them within half the narrowest
        passage of unknown space.
    share : float, optional
        :data:`LEAK_SHARE` by default; None drops nothing.

    Returns
    -------
    int
        Regions dropped.
    """
    share = LEAK_SHARE if share is None else share
    if share is None or cell_counts.size == 0:
        return 0
    roots = partition.roots()
    n = roots.shape[0]
    cells = np.bincount(roots, weights=cell_counts, minlength=n)
    near = np.bincount(roots, weights=near_counts, minlength=n)
    leaks = (cells > 0) & (near > share * cells) & ~partition.dropped
    leaks[roots != np.arange(n)] = False
    partition.dropped |= leaks
    return int(leaks.sum())


def build_regions(grid, working, mean_shift, basin_labels, partition, distance_m):
    """Region labels (0 = none, 1..n) and the region table from a basin partition.

    Region ids follow the raster order of the regions' centres, so they do not
    depend on how the regions were formed.
    """
    n_basins = mean_shift.n_basins
    roots = partition.roots()
    # A region needs a free cell for its centre: one made of clutter alone is none.
    free = (basin_labels >= 0) & (distance_m > 0)
    free_cells = count_labels(basin_labels, n_basins, free)
    alive = ~partition.dropped[roots] & (np.bincount(roots, weights=free_cells,
                                                     minlength=n_basins)[roots] > 0)
    # The representative basin of a region is its densest mode (the lowest index among equals).
    mode_density = mean_shift.mode_density
    basins = np.flatnonzero(alive)
    if basins.size == 0:
        return (np.zeros(basin_labels.shape, dtype=np.int32), [],
                np.zeros(n_basins, dtype=np.int32))
    order = np.lexsort((basins, -mode_density[basins], roots[basins]))
    grouped = basins[order]
    group_root = roots[grouped]
    first = np.r_[True, group_root[1:] != group_root[:-1]]
    representative = grouped[first]
    # Ids by the raster order of the representatives' modes.
    by_mode = np.argsort(mean_shift.basin_mode[representative], kind="stable")
    representative = representative[by_mode]
    n_regions = representative.shape[0]
    id_of_root = np.zeros(n_basins, dtype=np.int32)
    id_of_root[roots[representative]] = np.arange(1, n_regions + 1, dtype=np.int32)
    region_of_basin = np.append(np.where(alive, id_of_root[roots], 0), 0).astype(np.int32)
    labels = lookup(region_of_basin, basin_labels, np.int32(0))

    n_cells = count_labels(labels, n_regions + 1, np.zeros((0, 0), dtype=bool))
    max_dist = label_maxima(distance_m, labels, n_regions)[1:]
    coarse_region = lookup(region_of_basin, mean_shift.basin_of_cell.reshape(working.shape),
                           np.int32(0)).ravel()
    max_clear = label_maxima(working.clearance.ravel(), coarse_region, n_regions)[1:]
    centres = region_centre_cells(working, mean_shift.basin_mode[representative], distance_m,
                                  labels)
    members = np.split(grouped, np.flatnonzero(first)[1:])
    members = [members[k] for k in by_mode]
    regions = []
    for region_id in range(1, n_regions + 1):
        row, col = divmod(int(centres[region_id - 1]), labels.shape[1])
        x, y = grid.cell_to_world(row, col)
        regions.append(Region(
            id=region_id, row=float(row), col=float(col), x=float(x), y=float(y),
            area_m2=float(n_cells[region_id] * grid.resolution ** 2),
            n_cells=int(n_cells[region_id]),
            max_clearance=float(max_clear[region_id - 1]),
            max_clearance_m=float(max_dist[region_id - 1]),
            basins=tuple(sorted(int(b) for b in members[region_id - 1]))))
    return labels.astype(np.int32, copy=False), regions, region_of_basin[:-1]


def recount_cells(regions, labels, resolution):
    """``regions`` with ``n_cells`` and ``area_m2`` counted again from ``labels``."""
    n_cells = count_labels(labels, len(regions) + 1, np.zeros((0, 0), dtype=bool))
    return [replace(region, n_cells=int(n_cells[region.id]),
                    area_m2=float(n_cells[region.id] * resolution ** 2)) for region in regions]


def region_centre_cells(working, modes, distance_m, labels):
    """The centre of each region: its free map cell farthest from obstacles in its mode's working cell.

    Where the mode's working cell holds no free cell of the region (clutter,
    which the mean-shift looks through, covers it, or a sliver), the
    region's free cell nearest to the mode stands in, so a centre is always
    a free cell of its region. One pass over the labelled cells for all regions.

    Parameters
    ----------
    working : WorkingGrid
    modes : ndarray of int64, shape (n_regions,)
        Flat working-grid index of region ``k``'s mode at ``k - 1``.
    distance_m : ndarray of float64
        Distance of each map cell to the nearest obstacle (0 off free space).
    labels : ndarray of int32
        Region labels at the map's resolution.

    Returns
    -------
    ndarray of int64, shape (n_regions,)
        Flat map index of each region's centre.
    """
    factor, (height, width) = working.factor, labels.shape
    n = len(modes)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    mode_row, mode_col = np.divmod(np.asarray(modes, dtype=np.int64), working.shape[1])
    # Each mode's block of factor x factor map cells, in raster order (argmax keeps the first).
    offsets = np.arange(factor)
    rows = np.minimum(mode_row[:, None, None] * factor + offsets[None, :, None], height - 1)
    cols = np.minimum(mode_col[:, None, None] * factor + offsets[None, None, :], width - 1)
    rows, cols = np.broadcast_arrays(rows, cols)
    region = np.arange(1, n + 1)[:, None, None]
    score = np.where((labels[rows, cols] == region) & (distance_m[rows, cols] > 0),
                     distance_m[rows, cols], -1.0).reshape(n, -1)
    pick = np.argmax(score, axis=1)
    centre = (rows.reshape(n, -1)[np.arange(n), pick] * width
              + cols.reshape(n, -1)[np.arange(n), pick]).astype(np.int64)
    missing = score[np.arange(n), pick] <= 0
    if missing.any():
        half = (factor - 1) / 2.0
        nearest = nearest_cells(np.ascontiguousarray(labels, dtype=np.int32), distance_m > 0,
                                (mode_row * factor + half).astype(np.float64),
                                (mode_col * factor + half).astype(np.float64), missing)
        centre[missing] = nearest[missing]
    if np.any(centre < 0):
        raise ValueError(f"region {int(np.flatnonzero(centre < 0)[0]) + 1} has no free cell")
    return centre
