"""Stage 1: the working grid, the clearance D~ and the safe area (paper Sec. 3.1).

D~ = 1 - (C * G): C is 1 on obstacle cells, G a normalised Gaussian of
standard deviation sigma truncated where it holds 99 % of its energy, and
outside the map counts as obstacle. The paper allows a down-sampled D~; here
the coarse grid is built so that both of its failure modes are avoided:

* the coarse *obstacle* mask pools "any obstacle pixel makes the coarse cell
  an obstacle", so walls of one pixel still separate rooms;
* the coarse *clearance* is the Gaussian of the coarse *fraction* of obstacle
  pixels, not of the pooled mask, so isolated noise pixels stay as faint in
  D~ as the Gaussian makes them at full resolution.
"""

import math
from dataclasses import dataclass

import numpy as np

from .geometry import bounding_box, disc_offsets
from .grid import OCCUPIED, UNKNOWN
from .kernels.labels import (components, count_labels, distance_to_false, gaussian_smooth,
                             group_boxes, label_boxes, label_maxima, lookup, pool_blocks,
                             radii_in_boxes)

#: Clutter is compact: its area is at most this many times its largest inscribed disc's (a
#: round plant is about 1, a square table 1.3; a piece of wall between two doors, 8 or more,
#: is structure, and it is what makes them doors).
COMPACT_CLUTTER = 2.0
#: An obstacle that fits in a box whose diagonal is at most ``sigma`` (the scale of clearance),
#: with every obstacle no farther from it than the narrowest passage, is clutter whatever its
#: shape: the edge of a chair or a desk, or a person, seen by a scanner as a thin stroke a few
#: decimetres long, is too short to be a piece of wall, while the dashes of a wall scanned with
#: gaps too narrow to pass are one long obstacle. False judges such strokes by their compactness
#: alone (the rule before; for the ablation).
CLUTTER_WITHIN_SIGMA = True

#: Metres: interior walls are at least this thick. The shape tests (how compact a piece of
#: clutter or furniture is) measure a piece by its largest inscribed disc, and judge a piece
#: thinner than a wall as if it were a wall's half thickness: a speck of scan noise 5 cm across
#: is noise at any resolution, but measured in cells of 0.025 m its disc is half as wide as in
#: cells of 0.05 m, so that specks and chair legs turned from clutter into structure and split
#: furnished rooms (`make redrawn`).
THINNEST_WALL = 0.1

#: Radius, in standard deviations, of the disc holding 99 % of a 2-D Gaussian's
#: energy: 1 - exp(-r^2 / 2) = 0.99.
GAUSSIAN_TRUNCATE = math.sqrt(-2.0 * math.log(0.01))


@dataclass(frozen=True, eq=False)
class WorkingGrid:
    """The grid the mean-shift runs on.

    Attributes
    ----------
    factor : int
        Map cells per working cell along each axis.
    resolution : float
        Working cell size in metres (``factor`` times the map's).
    obstacle : ndarray of bool, shape (Hc, Wc)
        Coarse cells holding at least one obstacle pixel (or lying partly
        outside the map).
    clearance : ndarray of float64, shape (Hc, Wc)
        D~ in [0, 1]: 1 far from every obstacle.
    safe : ndarray of bool, shape (Hc, Wc)
        Obstacle-free cells with D~ above the safe threshold.
    map_shape : tuple of int
        Shape of the full-resolution grid this was built from.
    map_obstacle : ndarray of bool, shape map_shape
        The obstacles the stages see at the map's resolution: occupied cells
        without clutter, and unknown cells unless they count as free.
    outside : ndarray of bool, shape map_shape, or None
        The unknown space around the map (:func:`outside_space`).
    """

    factor: int
    resolution: float
    obstacle: np.ndarray
    clearance: np.ndarray
    safe: np.ndarray
    map_shape: tuple
    map_obstacle: np.ndarray
    outside: np.ndarray = None

    @property
    def shape(self):
        return self.safe.shape

    def cell_centres(self, flat_index):
        """Full-resolution fractional ``(row, col)`` of working cells' centres."""
        rows, cols = np.divmod(np.asarray(flat_index, dtype=np.int64), self.shape[1])
        half = (self.factor - 1) / 2.0
        return rows * self.factor + half, cols * self.factor + half


def outside_space(cells):
    """Unknown cells connected (8-neighbours) through unknown cells to the grid's edge.

    The space around a map that the robot never saw: no region may reach
    into it, whatever lies between it and the rooms.
    """
    unknown = cells == UNKNOWN
    pieces = components(unknown)
    count = int(pieces.max()) if pieces.size else 0
    if count == 0:
        return unknown
    edge = np.concatenate([pieces[0], pieces[-1], pieces[:, 0], pieces[:, -1]])
    touching = np.zeros(count + 1, dtype=bool)
    touching[edge] = True
    touching[0] = False
    return lookup(touching, pieces, False)


def obstacle_mask(grid, unknown="occupied", clutter_area=0.0, clutter_elongation=None,
                  outside=None, clutter_extent=None, clutter_gap=0.0):
    """Full-resolution obstacle mask: occupied cells, and unknown ones unless ``unknown='free'``.

    Clutter is left out: the 8-connected components of these cells of at most
    ``clutter_area`` m^2 that are compact, or that fit in a box whose diagonal
    is at most ``clutter_extent`` metres, whatever their shape, together with
    every obstacle at most ``clutter_gap`` metres of free space away (see
    :func:`remove_small_components`), such as furniture, noise and single
    unobserved cells inside a room. The
    unknown space around a map (:func:`outside_space`) is never clutter, even
    where a speck of it is all that touches the grid's edge (pass ``outside``
    when it is known already).
    """
    obstacles = grid.cells == OCCUPIED
    if unknown == "occupied":
        obstacles |= grid.cells == UNKNOWN
    if clutter_area > 0:
        obstacles = remove_small_components(
            obstacles, clutter_area / grid.resolution ** 2, clutter_elongation,
            None if clutter_extent is None else clutter_extent / grid.resolution,
            clutter_gap / grid.resolution, thinnest_radius(grid.resolution))
        if unknown == "occupied":
            obstacles |= outside_space(grid.cells) if outside is None else outside
    return obstacles


def structure_mask(grid, params, outside=None):
    """The obstacles the stages see for ``params``: :func:`obstacle_mask` without its clutter.

    Clutter is compact (:data:`COMPACT_CLUTTER`) or, with the obstacles no farther from it
    than the narrowest passage, shorter than ``params.sigma`` (:data:`CLUTTER_WITHIN_SIGMA`),
    and at most ``params.clutter_area``.
    """
    return obstacle_mask(grid, params.unknown, params.clutter_area, COMPACT_CLUTTER, outside,
                         params.sigma if CLUTTER_WITHIN_SIGMA else None, params.passage_width)


def thinnest_radius(resolution):
    """The smallest inscribed radius, in cells of ``resolution`` metres, that the shape tests
    judge a piece by: half the thinnest wall (:data:`THINNEST_WALL`), and at least a cell."""
    return max(1.0, THINNEST_WALL / 2 / resolution)


def remove_small_components(mask, max_cells, max_elongation=None, max_extent=None, max_gap=0.0,
                            min_radius=1.0):
    """``mask`` without its 8-connected components of at most ``max_cells`` cells.

    With ``max_elongation``, a component is removed only if it is also compact:
    its area is at most ``max_elongation`` times that of its largest inscribed
    disc, whose radius counts as at least ``min_radius`` cells
    (:func:`thinnest_radius`). A table or a plant is compact; a piece of wall between two
    doors is not, and it is what makes them doors. With ``max_extent`` (cells), one
    whose bounding box has a diagonal of at most that is removed whatever its
    shape: the edge of a chair or a desk seen by a scanner is thin, but too
    short to be a piece of wall. Unless, with ``max_gap`` (cells), it lies in
    a group of components at most that many free cells apart whose box is
    longer: the
    dashes of a wall scanned with gaps narrower than any passage are one
    wall.
    """
    if not mask.any():
        return mask
    box = bounding_box(mask, 1)
    if mask[box].size < mask.size:  # a sparse mask (furniture's claims) is worked on in its box
        kept = np.zeros_like(mask)
        kept[box] = remove_small_components(np.ascontiguousarray(mask[box]), max_cells,
                                            max_elongation, max_extent, max_gap, min_radius)
        return kept
    labels = components(np.ascontiguousarray(mask))
    count = int(labels.max()) if labels.size else 0
    if count == 0:
        return mask
    sizes = count_labels(labels, count + 1, np.zeros((0, 0), dtype=bool))
    small = sizes <= max_cells
    small[0] = False
    if max_elongation is not None:
        # Every cell is at least 1 from the outside, so a component of at most
        # max_elongation discs of the smallest radius is compact whatever its shape; only the
        # others need their inscribed disc, each measured in its own box.
        # Components do not touch, so where those boxes would hold more cells
        # than the image, one distance transform over the box holding them all
        # gives each its own.
        min_radius = max(1.0, min_radius)
        doubtful = small & (sizes > max_elongation * np.pi * min_radius ** 2)
        if doubtful.any():
            # Every label's box where short pieces are grouped with their neighbours.
            grouped = max_extent is not None and max_gap > 0
            top, left, bottom, right = label_boxes(
                labels, np.ones_like(doubtful) if grouped else doubtful, count)
            if max_extent is not None:
                short = doubtful & (np.hypot(bottom - top + 1, right - left + 1) <= max_extent)
                if grouped and short.any():
                    short &= ~_in_long_groups(labels, short, (top, left, bottom, right),
                                              max_extent, max_gap)
                doubtful &= ~short
            bottom = np.where(doubtful, bottom, -1)
        if doubtful.any():
            radius = radii_in_boxes(labels, top, left, bottom, right, labels.size)
            if radius.size == 0:
                box = bounding_box(doubtful[labels], 1)
                inside = np.ascontiguousarray(labels[box] * doubtful[labels[box]], dtype=np.int32)
                radius = label_maxima(distance_to_false(inside > 0), inside, count)
            k = np.flatnonzero(doubtful)
            small[k] = sizes[k] <= max_elongation * np.pi * np.maximum(radius[k], min_radius) ** 2
    return mask & ~lookup(small, labels, False)


def _in_long_groups(labels, pieces, boxes, max_extent, gap):
    # Which of ``pieces`` (a flag per label) lie in a group whose box has a diagonal over
    # ``max_extent``: a piece and every obstacle with at most ``gap`` free cells between them
    # are one group, and so on through the pieces among them (a chain of dashes is one wall).
    # No two cells of the map are farther apart than its diagonal, so a wider gap (a finely
    # resolved map's sliver width can be thousands of cells) groups alike with a smaller disc.
    gap = min(gap, float(np.hypot(*labels.shape)))
    top, left, bottom, right = group_boxes(labels, pieces, *boxes, disc_offsets(gap + 1.0))
    return pieces & (np.hypot(bottom - top + 1, right - left + 1) > max_extent)


def working_factor(map_resolution, working_resolution):
    """Whole number of map cells per working cell (at least 1: never up-sampled)."""
    if working_resolution is None:
        return 1
    return max(1, int(round(working_resolution / map_resolution)))


def pool(mask, factor):
    """The coarse grid of ``mask``: blocks holding any True cell, and each block's share of them.

    The padding beyond the map counts as True (outside the map is an obstacle).

    Returns
    -------
    any : ndarray of bool
    fraction : ndarray of float64
    """
    if factor == 1:
        return mask.copy(), mask.astype(np.float64)
    return pool_blocks(np.ascontiguousarray(mask), int(factor))


def clearance(obstacle_fraction, sigma_cells):
    """D~ = 1 - (C * G), outside the grid counted as obstacle (paper eq. 2).

    Parameters
    ----------
    obstacle_fraction : ndarray
        C, 1 on obstacles (fractions allowed for pooled cells).
    sigma_cells : float
        Standard deviation of G in cells.
    """
    smoothed = gaussian_smooth(obstacle_fraction, sigma_cells, GAUSSIAN_TRUNCATE, 1.0)
    # In place, rather than two more temporaries of the working grid's size.
    np.subtract(1.0, smoothed, out=smoothed)
    return np.clip(smoothed, 0.0, 1.0, out=smoothed)


def known_part(grid, params):
    """The part of ``grid`` that the segmentation works on: its known cells and what borders them.

    Where unknown cells are obstacles, the unknown space around a map's
    known cells (a mapper's canvas, often most of the image) is an obstacle
    to every stage, as the space beyond the grid's edge is: so the grid is
    cut to the bounding box of its known cells, one cell wider (the unknown
    ring that keeps the space around the map connected, see
    :func:`outside_space`) and out to whole working cells, so the working
    grid's cells are the same blocks of map cells. Every stage then sees the
    same cells, and costs what the building does rather than what the
    canvas does. (The mean-shift's sums weigh cells by their column, so they
    can round differently when the columns are counted from elsewhere; on
    the shared maps the labels are the same either way.)

    The ring is kept only where it is larger than the largest clutter: the
    obstacles that touch the outer unknown space then lie in one component
    larger than clutter, as they do in the whole grid. A grid that cannot
    be cut, or needs no cut, is returned as it is.

    Returns
    -------
    OccupancyGrid
        ``grid`` or a crop of it (:meth:`segmap.grid.OccupancyGrid.crop_to`);
        its ``window`` says where it lies in the image.
    """
    if params.unknown != "occupied":
        return grid
    bounds = grid.known_bounds()
    if bounds is None:
        return grid
    factor = working_factor(grid.resolution, params.working_resolution)
    height, width = grid.shape
    r0, c0, r1, c1 = bounds
    r0, c0 = max(0, (r0 - 1) // factor * factor), max(0, (c0 - 1) // factor * factor)
    r1, c1 = min(height, -(-(r1 + 1) // factor) * factor), min(width, -(-(c1 + 1) // factor) * factor)
    if (r1 - r0) * (c1 - c0) == height * width:
        return grid
    ring = (r1 - r0) * (c1 - c0) - (bounds[2] - bounds[0]) * (bounds[3] - bounds[1])
    if ring <= params.clutter_area / grid.resolution ** 2:
        return grid
    return grid.crop_to(r0, c0, r1, c1)


def build_working_grid(grid, params):
    """Obstacles, clearance and safe area on the working grid for ``params``."""
    factor = working_factor(grid.resolution, params.working_resolution)
    resolution = grid.resolution * factor
    outside = outside_space(grid.cells)
    obstacles = structure_mask(grid, params, outside)
    coarse_obstacle, fraction = pool(obstacles, factor)
    d_tilde = clearance(fraction, params.sigma / resolution)
    safe = ~coarse_obstacle & (d_tilde > params.safe_threshold)
    return WorkingGrid(factor=factor, resolution=resolution, obstacle=coarse_obstacle,
                       clearance=d_tilde, safe=safe, map_shape=grid.shape,
                       map_obstacle=obstacles, outside=outside)
