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
LABELLINGS = ("rooms", "free", "safe")


@dataclass(frozen=True)
class Params:
    """Parameters of :func:`segmap.segment`.

    Fourteen values, each a length or an area a user can set from the map
    or a switch of a stage; the shapes the stages look for (how compact a
    table is, how elongated a corridor) are fixed where they are defined,
    and the other lengths follow from these.

    Attributes
    ----------
    sigma : float
        Standard deviation of the Gaussian that turns occupancy into clearance
        D~ = 1 - (C * G), in metres (paper eq. 2). Larger values make only wide
        open areas count as highly clear. It also sets how far behind a border
        the fusion looks for the space widening: the Gaussian's own reach, about
        three sigma; and the longest obstacle that is clutter whatever its shape
        (an obstacle of at most ``clutter_area`` that fits in a box with a
        diagonal of sigma: the edge of a chair, a desk, a person).
    safe_threshold : float
        t_s in [0, 1): free cells with D~ above it are safe and take part in the
        mean-shift; the rest are reached only by the fill.
    bandwidth : float
        Radius b of the Epanechnikov kernel of the mean-shift, in metres. It
        sets how far one shift may reach and so the size of the regions.
    working_resolution : float or None
        Cell size in metres of the grid the clearance and the mean-shift run
        on; ``None`` means the map's own. A coarse cell is an obstacle if any
        map cell in it is, so walls of one pixel survive.
    weighting : {"standard", "literal"}
        ``standard``: each sample weighted by its clearance in numerator and
        denominator, distances unscaled (the reading the paper's text
        describes). ``literal``: the paper's eq. (6), clearance scaling the
        coordinates inside the kernel's argument; for reproducing the paper.
    unknown : {"occupied", "free"}
        How unknown cells count: as obstacles (the paper) or as free space.
    labelling : {"rooms", "free", "safe"}
        What ``labels.png`` labels. ``rooms``: every free cell a region reaches
        through free space, and the obstacles people count as part of a room
        (free-standing clutter, furniture against its walls, see
        :mod:`segmap.furniture`). ``free``: free cells only. ``safe``: the
        safe cells alone, as the paper labels (no fill). The regions, graph
        and paths are the same for ``rooms`` and ``free``.
    min_region_area : float
        Regions smaller than this (m^2, after the fill) are merged into the
        neighbour they share the longest border with, or dropped when they
        touch none (specks of free space in unknown canvas). It is also the
        smallest corridor the stems stage makes a region of its own.
    clutter_area : float
        Compact occupied components (8-connected) of at most this area in m^2
        are clutter: scan noise, tables, pillars (see
        :func:`segmap.clearance.obstacle_mask`); so are thin ones no longer
        than ``sigma`` together with the obstacles within ``sliver_width`` of
        them (the edge of a chair or a desk as a scanner sees it, but not the
        dashes of a wall).
        They do not shape the regions (clearance, shifts, fill order and
        fusion ignore them), since a room with a table in it is still one
        room. 0 treats every obstacle as structure.
    sliver_width : float or None
        The narrowest passage, in metres: free space narrower than about this
        is no passage for a robot or a person (a scan leaking through gaps in
        a wall into a strip outside it, rays into a solid block, a gap behind
        a cupboard). Its pieces of at least 2.5 x sliver_width^2 belong to no
        region (the fill does not enter them), so a room does not reach
        through its wall. Claimed furniture thinner than this is a slanted
        wall's stair steps, not furniture, and a room's cells within twice
        this of its doorway are left out of its outline, and obstacles closer
        together than this are judged as one when a short one could be clutter.
        With unknown cells as obstacles, a region most of whose free cells lie
        within half this of unknown space is a fan of scan rays, not a place,
        and belongs to no region either (:data:`segmap.regions.LEAK_SHARE`).
        ``None`` labels all free space that the fill reaches.
    fusion_ratio : float or None
        Fuse neighbouring regions while the widest point of their border is
        at least this fraction of the widest point near it on either side
        (see :mod:`segmap.fusion`); ``None`` fuses nothing (the paper).
    convexity_loss : float or None
        A border whose fusion score is doubtful (below
        :data:`segmap.fusion.SURE_FUSION`) fuses a room-like region (compact,
        and with no other opening as wide: a piece of a passage leads on) only
        if the fused region's solidity (its area over its convex hull's) is at
        most this much below the less convex part's: a room open to a hall
        over a wide opening scores as high as a cut across a corridor, but
        joining it bends the region. ``None`` skips the test.
    stem_ratio : float or None
        Corridors that open straight onto a much wider space have no
        clearance maximum of their own, so they join the region they open
        onto. A part of a region that an opening by a disc of this share of
        the region's widest point takes away, and that is a corridor (see
        :mod:`segmap.stems`), becomes a region of its own. ``None`` keeps
        regions as the fusion leaves them.
    furniture_max_area : float
        Largest piece of furniture (m^2, 8-connected). Against a room's walls:
        a larger obstacle inside a room's outline is a block of the building
        and stays unlabelled (``labelling: rooms`` only). Standing free (it
        touches no wall): a border that such a piece bounds is a passage
        beside furniture, not a door, and fuses from
        :data:`segmap.fusion.FURNITURE_PASSAGE` up (any labelling).
    """

    sigma: float = 0.5
    safe_threshold: float = 0.4
    bandwidth: float = 0.8
    working_resolution: float | None = 0.1
    weighting: str = "standard"
    unknown: str = "occupied"
    labelling: str = "rooms"
    min_region_area: float = 2.0
    clutter_area: float = 1.0
    sliver_width: float | None = 0.2
    fusion_ratio: float | None = 0.8
    convexity_loss: float | None = 0.05
    stem_ratio: float | None = 0.35
    furniture_max_area: float = 20.0

    def __post_init__(self):
        _check_positive(self, "sigma")
        _check_positive(self, "bandwidth")
        if self.working_resolution is not None:
            _check_positive(self, "working_resolution")
        _check_number(self, "safe_threshold")
        if not 0.0 <= self.safe_threshold < 1.0:
            raise SegmapError(f"safe_threshold must be in [0, 1), got {self.safe_threshold}")
        for name in ("min_region_area", "clutter_area"):
            _check_number(self, name)
            if getattr(self, name) < 0:
                raise SegmapError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name, choices in (("weighting", WEIGHTINGS), ("unknown", UNKNOWN_POLICIES),
                              ("labelling", LABELLINGS)):
            if getattr(self, name) not in choices:
                raise SegmapError(f"{name} must be one of {', '.join(choices)}, "
                                  f"got {getattr(self, name)!r}")
        for name in ("sliver_width", "fusion_ratio"):
            if getattr(self, name) is not None:
                _check_positive(self, name)
        if self.convexity_loss is not None:
            _check_number(self, "convexity_loss")
            if self.convexity_loss < 0:
                raise SegmapError(f"convexity_loss must be >= 0, got {self.convexity_loss}")
        if self.stem_ratio is not None:
            _check_positive(self, "stem_ratio")
            if self.stem_ratio >= 1:
                raise SegmapError(f"stem_ratio must be in (0, 1), got {self.stem_ratio}")
        _check_positive(self, "furniture_max_area")

    # -- what the stages use, derived from the parameters -----------------------
    @property
    def fill(self):
        """Whether the fill labels the free cells that are not safe."""
        return self.labelling != "safe"

    @property
    def label_obstacles(self):
        """Whether clutter and furniture inside a room carry its label."""
        return self.labelling == "rooms"

    @property
    def fusion_reach(self):
        """How far behind a border (metres) the fusion looks: the Gaussian's reach."""
        from .clearance import GAUSSIAN_TRUNCATE

        return GAUSSIAN_TRUNCATE * self.sigma

    @property
    def convex_fusion_below(self):
        """Fusion scores below this are doubtful (:data:`segmap.fusion.SURE_FUSION`)."""
        from . import fusion

        if self.convexity_loss is None or self.fusion_ratio is None:
            return None
        return fusion.SURE_FUSION

    @property
    def passage_width(self):
        """The narrowest passage (metres): ``sliver_width``, or its default when slivers are labelled."""
        return self.sliver_width if self.sliver_width is not None else 0.2

    @property
    def sliver_area(self):
        """Smallest piece (m^2) left out as a sliver: a strip 2.5 times as long as it is wide."""
        return 2.5 * self.sliver_width ** 2 if self.sliver_width is not None else 0.0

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
_FLOAT_FIELDS = {"sigma", "safe_threshold", "bandwidth", "working_resolution", "min_region_area",
                 "clutter_area", "sliver_width", "fusion_ratio", "convexity_loss", "stem_ratio",
                 "furniture_max_area"}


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


#: Parameters of earlier versions, and what became of them.
_RETIRED = {
    "epsilon": "epsilon and max_iterations are fixed now (segmap.meanshift)",
    "max_iterations": "epsilon and max_iterations are fixed now (segmap.meanshift)",
    "fill": "fill, label_clutter and label_furniture are now labelling: rooms, free or safe",
    "label_clutter": "fill, label_clutter and label_furniture are now labelling: rooms, free or safe",
    "label_furniture": "fill, label_clutter and label_furniture are now labelling: rooms, free or safe",
    "fill_order": "the fill always takes the widest space first now",
    "fusion_reach": "fusion_reach follows from sigma now (the Gaussian's reach)",
    "convex_fusion_below": "the convexity test applies below segmap.fusion.SURE_FUSION now; "
                           "convexity_loss: null switches it off",
    "stem_min_area": "the smallest stem is min_region_area now",
    "sliver_area": "sliver_area and the furniture widths follow from sliver_width now",
    "furniture_min_width": "sliver_area and the furniture widths follow from sliver_width now",
    "furniture_door_margin": "sliver_area and the furniture widths follow from sliver_width now",
    "clutter_elongation": "the shapes the stages look for are fixed where they are defined now",
    "compact_elongation": "the shapes the stages look for are fixed where they are defined now",
    "stem_elongation": "the shapes the stages look for are fixed where they are defined now",
    "furniture_elongation": "the shapes the stages look for are fixed where they are defined now",
    "outline_solidity": "the shapes the stages look for are fixed where they are defined now",
    "outline_rectangularity": "the shapes the stages look for are fixed where they are defined now",
}


def from_mapping(mapping, source=None):
    """Build :class:`Params` from a mapping of field names; unknown keys are an error."""
    if not isinstance(mapping, dict):
        raise SegmapError("parameters must be a mapping of names to values", source)
    unknown = sorted(set(mapping) - set(_FIELD_NAMES))
    if unknown:
        hints = sorted({_RETIRED[name] for name in unknown if name in _RETIRED})
        raise SegmapError(f"unknown parameter(s): {', '.join(map(str, unknown))} "
                          + (f"({'; '.join(hints)})" if hints else
                             f"(known: {', '.join(_FIELD_NAMES)})"), source)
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
