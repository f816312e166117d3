"""Stage 2: the constrained, clearance-weighted mean-shift and its modes (paper Sec. 3.2-3.3).

Each safe cell takes one discrete shift (see :mod:`segmap.kernels.meanshift`);
following the shifts from a cell gives its convergence path, ending at a mode.
Modes closer than the bandwidth that see each other are fused into the
densest. The cells that end at one standing mode form a *basin*: the paper's
region. Later stages may join basins into larger regions, but a basin is
always one piece of safe space whose cells all converge to its mode.
"""

from dataclasses import dataclass, replace

import numpy as np

from .errors import SegmapError
from .kernels.labels import components, distance_to_false
from .kernels.meanshift import (ISOLATED, NOT_CONVERGED, assign_basins, clearance_prefix_sums,
                                flat_density, flatten_plateaus, fuse_modes, kernel_density,
                                mean_shift_successors, paths_through, resolve_chains,
                                squared_prefix_sums)


@dataclass(frozen=True, eq=False)
class MeanShift:
    """The outcome of the mean-shift on a working grid.

    Attributes
    ----------
    bandwidth_cells : int
        The bandwidth b in working cells.
    next_cell : ndarray of int32, shape (Hc * Wc,)
        Successor of each working cell (flat index; itself for a mode,
        negative where there is none). Chains of successors are the
        convergence paths; a fused mode's successor is the mode it fused into.
    mode_density : ndarray of float64, shape (n_basins,)
        Kernel clearance density at each basin's mode (a region's densest
        mode is its representative). The density of every safe cell is an
        intermediate of the shifts, not kept: on a large map it would hold
        eight bytes per working cell through every later stage
        (:func:`clearance_density` computes it again).
    steps : ndarray of int32, shape (Hc * Wc,)
        Shifts from each cell to its basin's mode, -1 where it has none.
    basin_of_cell : ndarray of int32, shape (Hc * Wc,)
        Basin index of each working cell, -1 for none.
    basin_mode : ndarray of int64, shape (n_basins,)
        Flat index of each basin's mode, in raster order.
    stats : dict
        Counts worth reporting (safe cells, isolated, not converged, modes
        before and after fusion).
    """

    bandwidth_cells: int
    next_cell: np.ndarray
    mode_density: np.ndarray
    steps: np.ndarray
    basin_of_cell: np.ndarray
    basin_mode: np.ndarray
    stats: dict

    @property
    def n_basins(self):
        return int(self.basin_mode.shape[0])

    def convergence_path(self, flat_index):
        """Working-cell flat indices from ``flat_index`` to its basin's mode."""
        path = [int(flat_index)]
        if self.basin_of_cell[flat_index] < 0:
            return path
        for _ in range(int(self.steps[flat_index])):
            path.append(int(self.next_cell[path[-1]]))
        return path


#: A shift shorter than this (metres), at full bandwidth, means the cell has converged.
CONVERGED = 0.001
#: The most shifts followed from any cell: a longer chain is cut there (and counted in the
#: statistics); chains on the benchmark maps take at most about 60.
MAX_SHIFTS = 500


def bandwidth_in_cells(bandwidth, resolution):
    """The bandwidth in whole working cells, at least 1."""
    return max(1, int(round(bandwidth / resolution)))


def clearance_density(working, params):
    """Kernel clearance density of each safe cell of ``working`` (0 elsewhere), flat: the
    density the shifts of :func:`run_mean_shift` climb."""
    bandwidth = bandwidth_in_cells(params.bandwidth, working.resolution)
    clearance = np.ascontiguousarray(working.clearance, dtype=np.float64)
    safe = np.ascontiguousarray(working.safe)
    return _density(clearance, safe, clearance_prefix_sums(clearance, safe), bandwidth)[0]


def _density(clearance, safe, prefix, bandwidth):
    # The density, and where the shifts move: a cell whose disc is safe with D~ = 1 wherever
    # the kernel weighs (its rim, at the bandwidth, weighs nothing) has the highest density
    # there is: it is on a flat top, where the shifts vanish, and flatten_plateaus gives it
    # its successor instead. Also the flat tops' depth and cells, and the moving cells.
    depth = distance_to_false(safe & (clearance >= 1.0))
    on_top = depth >= bandwidth
    moving = np.flatnonzero(safe.ravel() & ~on_top.ravel())
    density = kernel_density(safe, prefix, squared_prefix_sums(clearance, safe), bandwidth, moving)
    density[on_top.ravel()] = flat_density(bandwidth)
    return density, depth, on_top, moving


def run_mean_shift(working, params):
    """Run the constrained mean-shift over the safe cells of ``working``."""
    bandwidth = bandwidth_in_cells(params.bandwidth, working.resolution)
    epsilon = CONVERGED / working.resolution
    clearance = np.ascontiguousarray(working.clearance, dtype=np.float64)
    safe = np.ascontiguousarray(working.safe)
    if safe.size >= 2 ** 31 - 1:
        raise SegmapError(f"the working grid of {safe.shape[0]} x {safe.shape[1]} cells is too "
                          "large; set a coarser working_resolution")
    prefix = clearance_prefix_sums(clearance, safe)
    density, depth, on_top, moving = _density(clearance, safe, prefix, bandwidth)
    flat_top_cells = int(np.count_nonzero(on_top))
    next_cell = mean_shift_successors(clearance, density, safe, prefix, bandwidth, epsilon,
                                      params.weighting == "literal", moving)
    # Full-size scratch goes as soon as it is used: the peak memory is what large maps pay.
    del prefix, moving
    hops = 0
    if flat_top_cells:
        top_label = components(on_top)
        del on_top
        hops = flatten_plateaus(next_cell, top_label, depth, bandwidth)
        del top_label
    del depth
    # A flat top's hops are not shifts: the cap on shifts stays what it was.
    root, steps = resolve_chains(next_cell, density, MAX_SHIFTS + hops)

    modes = np.flatnonzero(root == np.arange(root.shape[0]))
    parent = fuse_modes(modes, density, safe, next_cell, bandwidth)
    basin_of_cell, steps, standing = assign_basins(root, steps, modes, parent)
    stats = {
        "safe_cells": int(np.count_nonzero(safe)),
        "isolated_cells": int(np.count_nonzero(root == ISOLATED)),
        "not_converged_cells": int(np.count_nonzero(root == NOT_CONVERGED)),
        "flat_top_cells": flat_top_cells,
        "modes_before_fusion": int(modes.shape[0]),
        "basins": int(standing.shape[0]),
        "max_steps": int(steps.max()) if steps.size else 0,
        "bandwidth_cells": bandwidth,
    }
    standing = standing.astype(np.int64)
    return MeanShift(bandwidth_cells=bandwidth, next_cell=next_cell,
                     mode_density=density[standing], steps=steps, basin_of_cell=basin_of_cell,
                     basin_mode=standing, stats=stats)


def rerun_within(mean_shift, working, params, cells, reuse=False, barrier=None):
    """The mean-shift again, with ``cells`` shifting among themselves only.

    The cells of ``cells`` (and every cell whose convergence path passes
    through one of them) get new successors from a mean-shift whose density
    and straight segments are confined to them, so they converge to maxima of
    their own; every other cell keeps its path, basin and mode.

    Parameters
    ----------
    mean_shift : MeanShift
    working : WorkingGrid
    params : Params
    cells : ndarray of bool, shape working.shape
    reuse : bool
        Write into ``mean_shift``'s arrays instead of copies of them, for a
        caller that has no more use for it: on a large map the copies are
        what the peak memory is made of.
    barrier : ndarray of bool, shape working.shape, optional
        Cells that take no part in the new mean-shift, so that no shift
        crosses them: a line drawn across an opening parts the cells on
        either side into basins of their own.

    Returns
    -------
    MeanShift
        Basins renumbered so that their modes stay in raster order.
    """
    inside = _with_paths_through(mean_shift, cells.ravel() & working.safe.ravel())
    if not inside.any():
        return mean_shift
    # The confined cells alone take part, so the mean-shift runs on their bounding box only:
    # cells beyond it are not safe for it either way.
    height, width = working.shape
    safe_inside = working.safe & inside.reshape(working.shape)
    if barrier is not None:
        safe_inside &= ~barrier
    rows = np.flatnonzero(safe_inside.any(axis=1))
    cols = np.flatnonzero(safe_inside.any(axis=0))
    box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
    local = run_mean_shift(replace(working, obstacle=working.obstacle[box],
                                   clearance=working.clearance[box], safe=safe_inside[box]), params)
    box_width = cols[-1] + 1 - cols[0]

    def in_grid(flat):  # flat indices of the box -> of the grid; codes below 0 stay
        r, c = np.divmod(flat, box_width)
        return np.where(flat >= 0, (r + rows[0]) * width + c + cols[0], flat)

    box_cells = (np.arange(rows[0], rows[-1] + 1)[:, None] * width
                 + np.arange(cols[0], cols[-1] + 1)[None, :]).ravel()
    changed = inside[box_cells]
    cells_changed = box_cells[changed]
    local_mode = in_grid(local.basin_mode)
    kept = np.flatnonzero(~inside[mean_shift.basin_mode])
    modes = np.concatenate([mean_shift.basin_mode[kept], local_mode])
    order = np.argsort(modes, kind="stable")
    new_id = np.empty(modes.shape[0], dtype=np.int32)
    new_id[order] = np.arange(modes.shape[0], dtype=np.int32)
    old_to_new = np.full(mean_shift.n_basins + 1, -1, dtype=np.int32)  # index -1 -> -1
    old_to_new[kept] = new_id[:kept.shape[0]]
    local_to_new = np.append(new_id[kept.shape[0]:], np.int32(-1))
    basin_of_cell = old_to_new[mean_shift.basin_of_cell]
    basin_of_cell[cells_changed] = local_to_new[local.basin_of_cell[changed]]
    next_cell, steps = mean_shift.next_cell, mean_shift.steps
    if not reuse:
        next_cell, steps = next_cell.copy(), steps.copy()
    next_cell[cells_changed] = in_grid(local.next_cell[changed])
    steps[cells_changed] = local.steps[changed]
    mode_density = np.concatenate([mean_shift.mode_density[kept], local.mode_density])
    stats = {**mean_shift.stats, "basins": int(modes.shape[0]),
             "rerun_cells": int(np.count_nonzero(safe_inside))}
    return MeanShift(bandwidth_cells=mean_shift.bandwidth_cells, next_cell=next_cell,
                     mode_density=mode_density[order], steps=steps, basin_of_cell=basin_of_cell,
                     basin_mode=modes[order], stats=stats)


def _with_paths_through(mean_shift, cells):
    """``cells`` and every cell whose convergence path passes through one of them."""
    return paths_through(cells, mean_shift.next_cell, mean_shift.steps)
