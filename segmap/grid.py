"""The occupancy grid: three cell states, resolution and the ROS world frame.

The grid keeps the map image's orientation: ``cells[0, 0]`` is the top-left
pixel of the image. ROS puts grid cell (0, 0) at the *bottom*-left pixel and
``origin`` is the world pose of that pixel's outer bottom-left corner; the
transforms here follow that convention, including the rotation by yaw about
the origin.
"""

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import SegmapError

FREE = np.uint8(0)
OCCUPIED = np.uint8(1)
UNKNOWN = np.uint8(2)

#: The range of cell sizes (metres) a map may have. Robots' maps use about 1 to 10 cm; the
#: stages measure in metres, so a cell of a micrometre (a yaml written in the wrong unit) makes
#: a person's width thousands of cells, and costs what that many cells across do on any map.
RESOLUTION_RANGE = (0.001, 1000.0)


def check_resolution(resolution, name="resolution", path=None):
    """Raise :class:`segmap.errors.SegmapError` (about ``path``, when given) unless
    ``resolution`` is a cell size in metres within :data:`RESOLUTION_RANGE`; return it as a
    float."""
    real = (not isinstance(resolution, (bool, np.bool_))
            and isinstance(resolution, (int, float, np.integer, np.floating)))
    if not (real and math.isfinite(resolution) and resolution > 0):
        raise SegmapError(f"{name} must be a finite number above 0, got {resolution!r}", path)
    low, high = RESOLUTION_RANGE
    if not low <= resolution <= high:
        raise SegmapError(f"{name} {resolution:g} m is outside {low:g}..{high:g} m a cell: no "
                          "robot's map has cells of that size (metres written in another unit?)",
                          path)
    return float(resolution)


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A map of free, occupied and unknown cells in a world frame.

    Parameters
    ----------
    cells : ndarray of uint8, shape (H, W)
        ``FREE``, ``OCCUPIED`` or ``UNKNOWN`` per cell; row 0 is the top of the map.
    resolution : float
        Cell size in metres.
    origin : tuple of float
        ``(x, y, yaw)``: world pose of the bottom-left corner of the bottom-left cell
        (metres, radians).
    source : str, optional
        Where the map came from (the yaml or image path), for messages and outputs.
    window : tuple of int, optional
        ``(row0, col0, full_height, full_width)``: where ``cells`` sits in the
        original image when the grid was cropped. ``None`` means not cropped.
    meta : dict
        Loader details worth reporting (image file, thresholds, mode, ...).
    """

    cells: np.ndarray
    resolution: float
    origin: tuple = (0.0, 0.0, 0.0)
    source: str | None = None
    window: tuple | None = None
    meta: dict = field(default_factory=dict)

    @property
    def shape(self):
        return self.cells.shape

    @property
    def free(self):
        return self.cells == FREE

    @property
    def occupied(self):
        return self.cells == OCCUPIED

    @property
    def unknown(self):
        return self.cells == UNKNOWN

    @property
    def full_shape(self):
        """Shape of the original image, before any crop."""
        return self.shape if self.window is None else tuple(self.window[2:])

    @property
    def offset(self):
        """``(row0, col0)`` of ``cells[0, 0]`` in the original image."""
        return (0, 0) if self.window is None else tuple(self.window[:2])

    def counts(self):
        """Number of free, occupied and unknown cells, as a dict."""
        tally = np.bincount(self.cells.ravel(), minlength=3)
        return {"free": int(tally[FREE]), "occupied": int(tally[OCCUPIED]),
                "unknown": int(tally[UNKNOWN])}

    def known_bounds(self):
        """``(row0, col0, row1, col1)`` (end-exclusive) of the known cells, or None."""
        known = self.cells != UNKNOWN
        rows = np.flatnonzero(known.any(axis=1))
        if rows.size == 0:
            return None
        cols = np.flatnonzero(known.any(axis=0))
        return (int(rows[0]), int(cols[0]), int(rows[-1]) + 1, int(cols[-1]) + 1)

    # -- frames ---------------------------------------------------------
    def cell_to_world(self, rows, cols):
        """World coordinates of cell centres (or of any fractional cell position).

        Parameters
        ----------
        rows, cols : array_like
            Image rows (0 = top) and columns; fractional values are allowed,
            and ``r + 0.5`` style corners work the same way.

        Returns
        -------
        x, y : ndarray
            Metres in the map's world frame.
        """
        rows = np.asarray(rows, dtype=float)
        cols = np.asarray(cols, dtype=float)
        height = self.shape[0]
        local_x = (cols + 0.5) * self.resolution
        local_y = (height - 1 - rows + 0.5) * self.resolution
        return self._to_world(local_x, local_y)

    def world_to_cell(self, x, y):
        """Image ``(row, col)`` of the cell containing world point(s) ``(x, y)``.

        Points outside the grid get indices outside ``[0, H) x [0, W)``;
        use :meth:`contains` to test.
        """
        local_x, local_y = self._to_local(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        cols = np.floor(local_x / self.resolution).astype(np.int64)
        rows = self.shape[0] - 1 - np.floor(local_y / self.resolution).astype(np.int64)
        return rows, cols

    def world_to_fractional_cell(self, x, y):
        """Fractional image ``(row, col)`` of world points; cell centres are integers."""
        local_x, local_y = self._to_local(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        cols = local_x / self.resolution - 0.5
        rows = self.shape[0] - 1 - (local_y / self.resolution - 0.5)
        return rows, cols

    def contains(self, rows, cols):
        rows = np.asarray(rows)
        cols = np.asarray(cols)
        return (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])

    def _to_world(self, local_x, local_y):
        ox, oy, yaw = self.origin
        c, s = np.cos(yaw), np.sin(yaw)
        return ox + c * local_x - s * local_y, oy + s * local_x + c * local_y

    def _to_local(self, x, y):
        ox, oy, yaw = self.origin
        c, s = np.cos(yaw), np.sin(yaw)
        dx, dy = x - ox, y - oy
        return c * dx + s * dy, -s * dx + c * dy

    # -- cropping -------------------------------------------------------
    def crop(self, margin_cells=0):
        """The grid cut to its known bounding box plus a margin, origin adjusted.

        World coordinates of every kept cell are unchanged; ``window`` records
        where the crop sits in the original image so outputs can be put back.
        A grid with no known cell is returned unchanged.
        """
        bounds = self.known_bounds()
        if bounds is None:
            return self
        height, width = self.shape
        r0, c0, r1, c1 = bounds
        return self.crop_to(max(0, r0 - margin_cells), max(0, c0 - margin_cells),
                            min(height, r1 + margin_cells), min(width, c1 + margin_cells))

    def crop_to(self, r0, c0, r1, c1):
        """The grid cut to rows ``r0:r1`` and columns ``c0:c1``, origin adjusted as by :meth:`crop`."""
        height, width = self.shape
        # The new bottom-left corner is the outer corner of cell (r1 - 1, c0).
        local_x = c0 * self.resolution
        local_y = (height - r1) * self.resolution
        new_x, new_y = self._to_world(local_x, local_y)
        base_r, base_c = self.offset
        full_h, full_w = self.full_shape
        return replace(
            self,
            cells=np.ascontiguousarray(self.cells[r0:r1, c0:c1]),
            origin=(float(new_x), float(new_y), float(self.origin[2])),
            window=(base_r + r0, base_c + c0, full_h, full_w),
        )

    def uncrop(self, array, fill=0):
        """Put an array of this grid's shape back into the original image frame."""
        if self.window is None:
            return array
        r0, c0, full_h, full_w = self.window
        out = np.full((full_h, full_w) + array.shape[2:], fill, dtype=array.dtype)
        out[r0:r0 + array.shape[0], c0:c0 + array.shape[1]] = array
        return out
