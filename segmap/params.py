"""Segmentation parameters: one validated dataclass, in metres.

The paper states sigma and the bandwidth in cells; segmap states every length
in metres and converts at the working resolution, so the same parameters mean
the same thing on a 0.02 m map and on a 0.1 m map. Presets live in
``configs/`` as flat YAML mappings of these field names.
"""

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path

import yaml

from .errors import SegmapError

WEIGHTINGS = ("standard", "literal")
UNKNOWN_POLICIES = ("occupied", "free")
FILL_ORDERS = ("clearance", "geodesic")


@dataclass(frozen=True)
class Params:
    """Parameters of :func:`segmap.segment`.

    Attributes
    ----------
    sigma : float
        Standard deviation of the Gaussian that turns occupancy into clearance
        D~ = 1 - (C * G), in metres (paper eq. 2). Larger values make only wide
        open areas count as highly clear.
    safe_threshold : float
        t_s in (0, 1): free cells with D~ above it are safe and take part in the
        mean-shift; the rest are reached only by the fill.
    bandwidth : float
        Radius b of the Epanechnikov kernel of the mean-shift, in metres. It
        sets how far one shift may reach and so the size of the regions.
    working_resolution : float or None
        Cell size in metres of the grid the clearance and the mean-shift run
        on; ``None`` means the map's own. A coarse cell is an obstacle if any
        map cell in it is, so walls of one pixel survive.
    epsilon : float
        A shift shorter than this (metres), at full bandwidth, means the cell
        has converged.
    max_iterations : int
        Upper bound on the number of shifts followed from any cell; a longer
        chain is cut there (and counted in the result's statistics).
    min_region_area : float
        Regions smaller than this (m^2, after the fill) are merged into the
        neighbour they share the longest border with, or dropped when they
        touch none (specks of free space in unknown canvas).
    weighting : {"standard", "literal"}
        ``standard``: each sample weighted by its clearance in numerator and
        denominator, distances unscaled (the reading the paper's text
        describes). ``literal``: the paper's eq. (6), clearance scaling the
        coordinates inside the kernel's argument; for reproducing the paper.
    fill : bool
        Label every free cell connected to a region by a geodesic wavefront
        from the regions (``True``), or only the safe cells (the paper).
    unknown : {"occupied", "free"}
        How unknown cells count: as obstacles (the paper) or as free space.
    clutter_area : float
        Occupied components (8-connected) of at most this area in m^2 are
        clutter: scan noise, furniture, pillars. They do not shape the
        regions (clearance, shifts, fill order and fusion ignore them), since
        a room with a table in it is still one room. 0 treats every obstacle
        as structure.
    clutter_elongation : float or None
        Only compact components are clutter: those whose area is at most this
        many times that of their largest inscribed disc (a round plant is
        about 1, a 2 x 1 table 2.5, a 1 m piece of wall between two doors 8 or
        more). ``None`` makes every small component clutter.
    fill_order : {"clearance", "geodesic"}
        Order in which the fill reaches the cells that are not safe:
        ``clearance`` takes the widest space first (a watershed on the
        distance to obstacles), so neighbouring regions meet at the narrowest
        point between them, a doorway; ``geodesic`` is a breadth-first
        wavefront, so they meet half-way between their safe areas.
    fusion_ratio : float or None
        Fuse neighbouring regions while the widest point of their border is
        at least this fraction of the wider region's widest point (see
        :mod:`segmap.fusion`); ``None`` fuses nothing (the paper).
    fusion_reach : float
        How far behind a border (metres) the fusion looks for the space
        widening, which is what tells a doorway from a cut across a corridor.
    convex_fusion_below : float or None
        Borders whose fusion score (as for ``fusion_ratio``) is below this are
        fused only if the fused region stays about as convex as its parts,
        when one of them is room-like: a room open to a hall over a wide
        opening scores as high as a cut across a corridor, but joining it
        bends the region. ``None`` skips the test.
    convexity_loss : float
        How much solidity (a region's area over its convex hull's, 0..1) such
        a fusion may lose against the less convex of the two parts.
    compact_elongation : float
        A region is room-like for that test when its area is less than this
        many times the square of its widest point's diameter (twice its
        largest distance to an obstacle): a square room is about 1, a 2 x 1
        room 2, a corridor piece 5 m long and 1.5 m wide 3.3.
    stem_ratio : float or None
        Corridors that open straight onto a much wider space have no
        clearance maximum of their own, so they join the region they open
        onto. A part of a region that an opening by a disc of this share of
        the region's widest point takes away, and that is large and
        elongated (below), becomes a region of its own (see
        :mod:`segmap.stems`). ``None`` keeps regions as the fusion leaves them.
    stem_min_area : float
        Smallest stem, and smallest rest of its region, in m^2.
    stem_elongation : float
        A stem's area is at least this many times the square of its widest
        point's diameter (a corridor piece 6 m long and 1.5 m wide is 4; a
        door's stub, a niche or a room's corner is about 1).
    sliver_width : float or None
        Free space narrower than about this (metres) is no passage for a robot
        or a person: a scan leaking through gaps in a wall into a strip
        outside it, rays into a solid block, a gap behind a cupboard. Such
        pieces of at least ``sliver_area`` belong to no region (the fill does
        not enter them), so a room does not reach through its wall. ``None``
        labels all free space that the fill reaches.
    sliver_area : float
        Smallest piece (m^2) left out as a sliver; smaller ones, such as the
        corners of a room that the width test also takes, stay in their region.
    label_clutter : bool
        Label clutter cells with the region around them, so a table belongs
        to its room as people count it (``labels.png`` then has labels on
        those occupied cells); ``False`` labels free cells only.
    label_furniture : bool
        Label the obstacle cells inside a room-like region's outline (desks
        and cupboards against its walls, which merge with the wall and are
        not clutter) with that region, in ``labels.png`` only; the free-space
        regions, graph and paths do not change (see :mod:`segmap.furniture`).
    outline_solidity : float
        A region has an outline only if it fills at least this share (0..1]
        of its convex hull; bent corridors and halls with wings do not.
    outline_rectangularity : float
        A region filling at least this share (0..1] of its smallest bounding
        rectangle takes the rectangle as its outline, so a desk in a corner is
        labelled whole; below it the outline is the convex hull.
    furniture_door_margin : float
        Region cells nearer than this (metres) to another region are left out
        of the outline, so a room's stub in its doorway does not stretch the
        outline across the wall beside the door.
    furniture_min_width : float
        Parts of the claimed obstacle cells narrower than about this (metres)
        stay unlabelled: the stair-step pixels of a slanted wall that an
        outline grazes.
    furniture_max_area : float
        Largest piece of furniture (m^2, 8-connected): a larger obstacle
        inside an outline is a block of the building and stays unlabelled.
    furniture_elongation : float
        Only pieces whose area is at most this many times that of their
        largest inscribed disc are furniture (a 0.6 x 2 m desk is about 4, a
        0.3 m wall 3 m long that an outline runs along about 13).
    """

    sigma: float = 0.5
    safe_threshold: float = 0.4
    bandwidth: float = 0.8
    working_resolution: float | None = 0.1
    epsilon: float = 0.001
    max_iterations: int = 500
    min_region_area: float = 2.0
    weighting: str = "standard"
    fill: bool = True
    unknown: str = "occupied"
    clutter_area: float = 1.0
    clutter_elongation: float | None = 2.0
    fill_order: str = "clearance"
    fusion_ratio: float | None = 0.8
    fusion_reach: float = 1.5
    convex_fusion_below: float | None = 0.87
    convexity_loss: float = 0.05
    compact_elongation: float = 2.0
    stem_ratio: float | None = 0.35
    stem_min_area: float = 3.0
    stem_elongation: float = 3.0
    sliver_width: float | None = 0.2
    sliver_area: float = 0.1
    label_clutter: bool = True
    label_furniture: bool = True
    outline_solidity: float = 0.75
    outline_rectangularity: float = 0.9
    furniture_door_margin: float = 0.4
    furniture_min_width: float = 0.2
    furniture_max_area: float = 20.0
    furniture_elongation: float = 8.0

    def __post_init__(self):
        _check_positive(self, "sigma")
        _check_positive(self, "bandwidth")
        _check_positive(self, "epsilon")
        if self.working_resolution is not None:
            _check_positive(self, "working_resolution")
        _check_number(self, "safe_threshold")
        if not 0.0 <= self.safe_threshold < 1.0:
            raise SegmapError(f"safe_threshold must be in [0, 1), got {self.safe_threshold}")
        _check_number(self, "min_region_area")
        _check_number(self, "clutter_area")
        for name in ("min_region_area", "clutter_area"):
            if getattr(self, name) < 0:
                raise SegmapError(f"{name} must be >= 0, got {getattr(self, name)}")
        if isinstance(self.max_iterations, bool) or not isinstance(self.max_iterations, int) \
                or self.max_iterations < 1:
            raise SegmapError(f"max_iterations must be a whole number >= 1, got {self.max_iterations!r}")
        if self.weighting not in WEIGHTINGS:
            raise SegmapError(f"weighting must be one of {', '.join(WEIGHTINGS)}, got {self.weighting!r}")
        if self.unknown not in UNKNOWN_POLICIES:
            raise SegmapError(f"unknown must be one of {', '.join(UNKNOWN_POLICIES)}, got {self.unknown!r}")
        if self.fill_order not in FILL_ORDERS:
            raise SegmapError(f"fill_order must be one of {', '.join(FILL_ORDERS)}, got {self.fill_order!r}")
        if self.fusion_ratio is not None:
            _check_positive(self, "fusion_ratio")
        if self.clutter_elongation is not None:
            _check_positive(self, "clutter_elongation")
        _check_positive(self, "fusion_reach")
        if self.convex_fusion_below is not None:
            _check_positive(self, "convex_fusion_below")
        _check_number(self, "convexity_loss")
        if self.convexity_loss < 0:
            raise SegmapError(f"convexity_loss must be >= 0, got {self.convexity_loss}")
        _check_positive(self, "compact_elongation")
        if self.stem_ratio is not None:
            _check_positive(self, "stem_ratio")
            if self.stem_ratio >= 1:
                raise SegmapError(f"stem_ratio must be in (0, 1), got {self.stem_ratio}")
        for name in ("stem_min_area", "stem_elongation"):
            _check_positive(self, name)
        if self.sliver_width is not None:
            _check_positive(self, "sliver_width")
        _check_number(self, "sliver_area")
        if self.sliver_area < 0:
            raise SegmapError(f"sliver_area must be >= 0, got {self.sliver_area}")
        for name in ("outline_solidity", "outline_rectangularity"):
            _check_positive(self, name)
            if getattr(self, name) > 1:
                raise SegmapError(f"{name} must be in (0, 1], got {getattr(self, name)}")
        for name in ("furniture_max_area", "furniture_elongation"):
            _check_positive(self, name)
        for name in ("furniture_door_margin", "furniture_min_width"):
            _check_number(self, name)
            if getattr(self, name) < 0:
                raise SegmapError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("fill", "label_clutter", "label_furniture"):
            if not isinstance(getattr(self, name), bool):
                raise SegmapError(f"{name} must be true or false, got {getattr(self, name)!r}")

    def to_dict(self):
        return dataclasses.asdict(self)

    def replace(self, **changes):
        return from_mapping({**self.to_dict(), **changes})


def _check_number(params, name):
    value = getattr(params, name)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SegmapError(f"{name} must be a finite number, got {value!r}")


def _check_positive(params, name):
    _check_number(params, name)
    if getattr(params, name) <= 0:
        raise SegmapError(f"{name} must be > 0, got {getattr(params, name)}")


_FIELD_NAMES = tuple(f.name for f in fields(Params))
_FLOAT_FIELDS = {"sigma", "safe_threshold", "bandwidth", "working_resolution", "epsilon",
                 "min_region_area", "clutter_area", "clutter_elongation", "fusion_ratio",
                 "fusion_reach", "convex_fusion_below", "convexity_loss", "compact_elongation",
                 "stem_ratio", "stem_min_area", "stem_elongation", "sliver_width", "sliver_area"}


def _coerce(name, value):
    # YAML 1.1 reads 5e-2 as a string and 1 as an int; accept both for float fields.
    if name in _FLOAT_FIELDS and value is not None and not isinstance(value, bool):
        if isinstance(value, int):
            return float(value)
        if isinstance(value, str):
            try:
                return float(value)
            except ValueError:
                return value
    return value


def from_mapping(mapping, source=None):
    """Build :class:`Params` from a mapping of field names; unknown keys are an error."""
    if not isinstance(mapping, dict):
        raise SegmapError("parameters must be a mapping of names to values", source)
    unknown = sorted(set(mapping) - set(_FIELD_NAMES))
    if unknown:
        raise SegmapError(f"unknown parameter(s): {', '.join(map(str, unknown))} "
                          f"(known: {', '.join(_FIELD_NAMES)})", source)
    values = {name: _coerce(name, value) for name, value in mapping.items()}
    try:
        return Params(**values)
    except SegmapError as error:
        raise SegmapError(error.message, source) from None


def load_config(path):
    """Read a YAML preset into a mapping of parameters (not yet validated)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SegmapError("no such file", path) from None
    except IsADirectoryError:
        raise SegmapError("is a directory, expected a YAML file", path) from None
    except (OSError, UnicodeDecodeError) as error:
        raise SegmapError(f"cannot read: {error}", path) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise SegmapError(f"not valid YAML: {str(error).splitlines()[0]}", path) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SegmapError("a config must be a mapping of parameter names to values", path)
    return data


def parse_assignment(text):
    """``key=value`` from ``--set``, the value read as YAML (so 0.5, true, null work)."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise SegmapError(f"--set expects key=value, got {text!r}")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError:
        value = raw
    return key.strip(), value


def resolve_params(config=None, assignments=(), base=None):
    """Parameters from defaults, then a config file, then ``--set`` assignments."""
    mapping = (base or Params()).to_dict()
    if config is not None:
        mapping.update(load_config(config))
        from_mapping(mapping, config)  # so an error in the file names the file
    for text in assignments:
        key, value = parse_assignment(text)
        mapping[key] = value
    return from_mapping(mapping)
