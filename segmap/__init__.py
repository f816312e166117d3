"""segmap: topological maps from occupancy grids by clearance mean-shift."""

__version__ = "0.1.0"

from .errors import SegmapError
from .grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

__all__ = ["SegmapError", "OccupancyGrid", "FREE", "OCCUPIED", "UNKNOWN"]
