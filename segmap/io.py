"""Reading occupancy maps: ROS ``map.yaml`` files and bare images, as ROS reads them.

:func:`load_map` is the entry point. It accepts

* a ROS ``map.yaml`` (suffix ``.yaml`` or ``.yml``) naming an image, with the
  fields ``image``, ``resolution``, ``origin``, ``negate``, ``occupied_thresh``,
  ``free_thresh`` (all required, as in ROS) and an optional ``mode``;
* a bare image (any other suffix), which gets map_saver's defaults: origin
  ``(0, 0, 0)``, thresholds 0.65 / 0.196, no negate, trinary, and a resolution of
  0.05 m unless one is given. Datasets such as the room-segmentation benchmark
  ship only images.

Pixels to cells
---------------
The grey value ``x`` (0..255) of a pixel is the plain mean of its colour
channels, as map_server computes it. The occupancy probability is
``p = (255 - x) / 255``, or ``x / 255`` when ``negate`` is set. In ``trinary``
mode (the default):

* ``comparison="ros1"`` (default, ROS 1 map_server and nav2 up to humble):
  occupied if ``p > occupied_thresh``, free if ``p < free_thresh``, else unknown;
* ``comparison="nav2"`` (nav2 jazzy and later): occupied if
  ``p >= occupied_thresh``, free if ``p <= free_thresh``, else unknown.

The two differ only for pixels exactly on a threshold. Grey 205, the unknown
grey of map_saver, has ``p = 0.19608``: unknown with ``free_thresh`` 0.196
under both, free with ``free_thresh`` 0.25 under both.

ROS keeps a graded value for in-between pixels in ``scale`` and ``raw`` modes;
a three-state grid cannot, so here every pixel that ROS would mark *known*
stays known and is split at the midpoint between the thresholds:

* ``scale``: occupied if ``p >= (free_thresh + occupied_thresh) / 2``, else free.
  Only transparent pixels are unknown, as in ROS.
* ``raw``: the grey value itself is the occupancy in percent. Values above 100
  are unknown (nav2's saver writes 255 there); the rest is occupied if
  ``value / 100 >= (free_thresh + occupied_thresh) / 2``, else free.
  ROS 1 applies ``negate`` before reading the value; nav2 ignores ``negate`` in
  raw mode, and so does this loader with ``comparison="nav2"``.

The ``mode`` value is case-insensitive (nav2 lower-cases it; ROS 1 would
refuse ``Trinary``).

Alpha: a pixel whose alpha is below 255 is unknown in every mode, as nav2
does. (ROS 1 averages alpha into the grey value in trinary mode instead.)
Palette images are read through their palette (ROS 1 reads the raw indices).

``free_above`` replaces all of the above with a plain grey cut for datasets
defined that way: free iff the grey value is above it, otherwise occupied
(transparent pixels still unknown). The benchmark uses ``free_above=250``.

Images
------
Netpbm files (PBM, PGM, PPM; plain and raw; 8 and 16 bit) are parsed here
rather than by Pillow, because Pillow clips 16-bit values when converting and
silently shifts the data of a file whose header ends in CR LF. Samples are
scaled to 0..255 by ``round(v * 255 / maxval)``. Other images (PNG, BMP, GIF,
TIFF, JPEG, WebP) go through Pillow; 16-bit grey PNGs are scaled the same way.

Errors
------
Every problem with the input raises :class:`~segmap.errors.SegmapError` naming
the file, never another exception. The loader writes no file.
"""

import importlib
import io
import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from .errors import SegmapError
from .grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, check_resolution

DEFAULT_RESOLUTION = 0.05
DEFAULT_ORIGIN = (0.0, 0.0, 0.0)
DEFAULT_OCCUPIED_THRESH = 0.65
DEFAULT_FREE_THRESH = 0.196
DEFAULT_MAX_CELLS = 100_000_000
DEFAULT_CROP_MARGIN = 5
MODES = ("trinary", "scale", "raw")
COMPARISONS = ("ros1", "nav2")
YAML_SUFFIXES = (".yaml", ".yml")
PILLOW_FORMATS = ("PNG", "BMP", "GIF", "TIFF", "JPEG", "WEBP")
REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")


@dataclass(frozen=True)
class MapYaml:
    """The fields of a ROS ``map.yaml``, checked and converted.

    Parameters
    ----------
    path : pathlib.Path
        The yaml file.
    image_ref : str
        The ``image`` value as written in the file.
    image : pathlib.Path
        ``image_ref`` resolved against the yaml's folder unless absolute.
    resolution : float
        Metres per pixel, finite and positive.
    origin : tuple of float
        ``(x, y, yaw)``, finite.
    negate : bool
        Whether black means free.
    occupied_thresh, free_thresh : float
        Thresholds on the occupancy probability, ``0 <= free < occupied <= 1``.
    mode : str
        ``"trinary"``, ``"scale"`` or ``"raw"`` (lower-cased).
    """

    path: Path
    image_ref: str
    image: Path
    resolution: float
    origin: tuple
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str = "trinary"


@dataclass(frozen=True)
class Raster:
    """A decoded image reduced to what the pixel rules need.

    Parameters
    ----------
    levels : ndarray of uint16, shape (H, W)
        Sum of the colour channels of each pixel at 8-bit depth, so the grey
        value is ``levels / channels`` exactly as map_server averages.
    channels : int
        Number of colour channels summed in ``levels`` (1 or 3).
    transparent : ndarray of bool, shape (H, W), or None
        Pixels whose alpha is below 255; ``None`` when the image has no alpha.
    description : str
        Format and depth, for reports (e.g. ``"PGM P5 8-bit"``, ``"PNG RGBA"``).
    """

    levels: np.ndarray
    channels: int
    transparent: np.ndarray | None
    description: str

    @property
    def shape(self):
        return self.levels.shape


# ---------------------------------------------------------------------------
# The entry point


def load_map(path, *, resolution=None, free_above=None, comparison="ros1", crop=False,
             crop_margin=DEFAULT_CROP_MARGIN, max_cells=DEFAULT_MAX_CELLS):
    """Load a ROS ``map.yaml`` or a bare map image as an :class:`OccupancyGrid`.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.yaml``/``.yml`` map description, or an image (PGM/PPM/PBM, PNG,
        BMP, GIF, TIFF, JPEG, WebP) read with map_saver's defaults.
    resolution : float, optional
        Metres per cell. When given it overrides a yaml's own value; a bare
        image without it gets 0.05.
    free_above : float, optional
        Grey cut (0..255) replacing mode, thresholds and negate: a pixel is free
        iff its grey value is above it, otherwise occupied. The room-segmentation
        benchmark is ``free_above=250``.
    comparison : {"ros1", "nav2"}
        How trinary thresholds compare: ``"ros1"`` strictly (``p > occupied``,
        ``p < free``; ROS 1 and nav2 up to humble), ``"nav2"`` inclusively
        (``p >= occupied``, ``p <= free``; nav2 jazzy and later). With
        ``"nav2"``, raw mode also ignores ``negate`` as nav2 does.
    crop : bool
        Cut the grid to the bounding box of its known cells plus
        ``crop_margin``; the origin is moved so every kept cell keeps its world
        position, and ``grid.window`` records where the crop sits.
    crop_margin : int
        Cells of margin kept around the known bounding box when cropping.
    max_cells : int
        Refuse images with more pixels than this, before decoding them.

    Returns
    -------
    OccupancyGrid
        Cells in image orientation with the three states kept (the unknown-cell
        policy belongs to the consumer); ``source`` is ``path`` and ``meta``
        records the image file, format, mode, thresholds, negate, comparison and
        ``free_above``.

    Raises
    ------
    SegmapError
        For any problem with the files or the parameters, naming the file.
    """
    _check_options(resolution, free_above, comparison, crop_margin, max_cells)
    comparison = comparison.lower()
    path = Path(path)
    if path.suffix.lower() in YAML_SUFFIXES:
        spec = read_map_yaml(path)
        resolution_from = "option" if resolution is not None else "yaml"
    else:
        spec = _bare_image_spec(path)
        resolution_from = "option" if resolution is not None else "default"
    raster = read_raster(spec.image, max_cells=max_cells)
    cells = classify_pixels(raster, mode=spec.mode, negate=spec.negate,
                            occupied_thresh=spec.occupied_thresh,
                            free_thresh=spec.free_thresh, comparison=comparison,
                            free_above=free_above)
    meta = {
        "yaml": str(spec.path) if spec.path is not None else None,
        "image": str(spec.image),
        "image_format": raster.description,
        "mode": spec.mode,
        "occupied_thresh": spec.occupied_thresh,
        "free_thresh": spec.free_thresh,
        "negate": spec.negate,
        "comparison": comparison,
        "free_above": None if free_above is None else float(free_above),
        "resolution_from": resolution_from,
    }
    grid = OccupancyGrid(
        cells=cells,
        resolution=float(resolution) if resolution is not None else spec.resolution,
        origin=spec.origin,
        source=str(path),
        meta=meta,
    )
    return grid.crop(int(crop_margin)) if crop else grid


def image_origin(grid):
    """The world origin ``(x, y, yaw)`` of the image a grid was loaded from.

    A grid loaded with ``crop=True`` covers a window of its image and has the
    origin of that window; the outputs cover the whole image, so they carry the
    image's own origin, which this gives back from the window.
    """
    if grid.window is None:
        return grid.origin
    row0, col0, full_height, _ = grid.window
    rows_below = full_height - (row0 + grid.shape[0])
    x, y = grid._to_world(-col0 * grid.resolution, -rows_below * grid.resolution)
    return (float(x), float(y), float(grid.origin[2]))


def _check_options(resolution, free_above, comparison, crop_margin, max_cells):
    if resolution is not None:
        check_resolution(resolution)
    if free_above is not None and not (_is_real(free_above) and 0 <= free_above <= 255):
        raise SegmapError(f"free_above must be a grey value in 0..255, got {free_above!r}")
    if not isinstance(comparison, str) or comparison.lower() not in COMPARISONS:
        raise SegmapError(f"comparison must be one of {', '.join(COMPARISONS)}, got {comparison!r}")
    if not _is_integer(crop_margin) or crop_margin < 0:
        raise SegmapError(f"crop_margin must be a whole number of cells >= 0, got {crop_margin!r}")
    if not _is_integer(max_cells) or max_cells < 1:
        raise SegmapError(f"max_cells must be a whole number >= 1, got {max_cells!r}")


def _is_real(value):
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def _is_integer(value):
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _bare_image_spec(path):
    _check_is_file(path)
    return MapYaml(path=None, image_ref=str(path), image=path, resolution=DEFAULT_RESOLUTION,
                   origin=DEFAULT_ORIGIN, negate=False,
                   occupied_thresh=DEFAULT_OCCUPIED_THRESH, free_thresh=DEFAULT_FREE_THRESH)


# ---------------------------------------------------------------------------
# Files


def _check_is_file(path):
    if path.is_dir():
        raise SegmapError("is a directory, expected a map file (.yaml or an image)", path)
    if not path.exists():
        raise SegmapError("no such file", path)


def _read_bytes(path):
    _check_is_file(path)
    try:
        return path.read_bytes()
    except OSError as error:
        raise SegmapError(f"cannot read: {error.strerror or error}", path) from None


# ---------------------------------------------------------------------------
# map.yaml


class _ScalarsAsStringsLoader(yaml.SafeLoader):
    """Safe YAML loading that leaves every plain scalar a string, except null.

    ROS reads map.yaml with yaml-cpp, which converts a scalar only when the
    field is read, by the field's C++ type. PyYAML's YAML 1.1 guesses instead
    (``5e-2`` a string, ``1_0`` ten, ``yes`` true), so scalars are kept as
    text here and converted by the yaml-cpp rules below.
    """


_ScalarsAsStringsLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag == "tag:yaml.org,2002:null"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    if any(tag == "tag:yaml.org,2002:null" for tag, _ in resolvers)
}

# What std::istream >> double accepts for a whole yaml-cpp scalar (trailing
# blanks allowed, nothing before the number), plus yaml-cpp's own inf/nan.
_DOUBLE_TEXT = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?[ \t\n\r\f\v]*")
_YAML_CPP_SPECIAL = {
    ".inf": math.inf, ".Inf": math.inf, ".INF": math.inf,
    "+.inf": math.inf, "+.Inf": math.inf, "+.INF": math.inf,
    "-.inf": -math.inf, "-.Inf": -math.inf, "-.INF": -math.inf,
    ".nan": math.nan, ".NaN": math.nan, ".NAN": math.nan,
}
# std::istream >> int with the base left to the prefix (yaml-cpp unsets dec).
_INT_TEXT = re.compile(r"([+-]?)(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)[ \t\n\r\f\v]*")
# yaml-cpp's bool spellings: each word in lower, UPPER or Capitalised case.
_BOOL_WORDS = {word: value for base, value in (("y", True), ("yes", True), ("true", True),
                                                ("on", True), ("n", False), ("no", False),
                                                ("false", False), ("off", False))
               for word in (base, base.upper(), base.capitalize())}


def read_map_yaml(path):
    """Read and check a ROS ``map.yaml``.

    Parameters
    ----------
    path : str or os.PathLike
        The yaml file.

    Returns
    -------
    MapYaml
        The converted fields, with the image path resolved (and checked to be
        an existing file).

    Raises
    ------
    SegmapError
        When the file is missing or unreadable, is not a YAML mapping, lacks a
        required key, or has a value ROS would not accept or that makes no
        sense (resolution <= 0, thresholds outside [0, 1] or free >= occupied,
        origin not three finite numbers, unknown mode, missing image).
    """
    path = Path(path)
    document = _parse_yaml(_read_bytes(path), path)
    missing = [key for key in REQUIRED_KEYS if key not in document]
    if missing:
        raise SegmapError(f"missing required key{'s' if len(missing) > 1 else ''} "
                          f"{', '.join(repr(key) for key in missing)}", path)
    image_ref = _image_reference(document["image"], path)
    resolution = _as_double(document["resolution"], "resolution", path)
    check_resolution(resolution, "'resolution'", path)
    occupied = _threshold(document, "occupied_thresh", path)
    free = _threshold(document, "free_thresh", path)
    if free >= occupied:
        raise SegmapError(f"'free_thresh' ({free}) must be below 'occupied_thresh' ({occupied})", path)
    origin = _origin(document["origin"], path)
    negate = _as_negate(document["negate"], path)
    mode = _mode(document.get("mode"), path)
    # The image is looked for last, so a yaml's own mistakes are reported first.
    return MapYaml(path=path, image_ref=image_ref, image=_resolve_image(image_ref, path),
                   resolution=resolution, origin=origin, negate=negate,
                   occupied_thresh=occupied, free_thresh=free, mode=mode)


def referenced_image(yaml_path):
    """The image a map yaml names, resolved as the loader resolves it, or ``None``.

    Lenient on purpose: a yaml that is broken in other ways still claims its
    image, so that the image is not segmented a second time as a bare map.
    """
    try:
        document = yaml.safe_load(Path(yaml_path).read_bytes())
    except (OSError, yaml.YAMLError, ValueError):
        return None
    image = document.get("image") if isinstance(document, dict) else None
    if not isinstance(image, str) or not image:
        return None
    image = Path(image)
    return image if image.is_absolute() else Path(yaml_path).parent / image


def map_files(path):
    """The files a map is read from: a map.yaml and the image it names (where it exists), or a
    bare image. Lenient like :func:`referenced_image`: for ordering work and for stamps, not for
    checking a map."""
    path = Path(path)
    if path.suffix.lower() in YAML_SUFFIXES:
        image = referenced_image(path)
        try:
            if image is not None and image.is_file():
                return [path, image]
        except (OSError, ValueError):  # e.g. an embedded NUL byte: the loader reports it
            pass
    return [path]


def _parse_yaml(data, path):
    try:
        document = yaml.load(data, Loader=_ScalarsAsStringsLoader)
    except yaml.YAMLError as error:
        raise SegmapError(f"not valid YAML: {_yaml_problem(error)}", path) from None
    except RecursionError:
        raise SegmapError("not valid YAML: nested too deeply", path) from None
    if document is None:
        raise SegmapError("empty file, expected a mapping of map fields", path)
    if not isinstance(document, dict):
        raise SegmapError(f"expected a mapping of map fields, got {_describe(document)}", path)
    return document


def _yaml_problem(error):
    problem = getattr(error, "problem", None) or getattr(error, "context", None) or str(error)
    mark = getattr(error, "problem_mark", None)
    where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
    return " ".join(str(problem).split()) + where


def _describe(value):
    if value is None:
        return "null"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, str):
        return f"the text {_shorten(value)!r}"
    return f"a {type(value).__name__}"


def _shorten(text, limit=40):
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _as_double(value, name, path):
    """A yaml-cpp ``as<double>()``: numeric text (or an explicitly tagged number)."""
    if isinstance(value, float):
        return value
    if isinstance(value, int) and not isinstance(value, bool):
        # An explicit !!int tag; beyond a double's range yaml-cpp fails too.
        try:
            return float(value)
        except OverflowError:
            raise SegmapError(f"'{name}' is out of range for a number", path) from None
    if isinstance(value, str):
        if value in _YAML_CPP_SPECIAL:
            return _YAML_CPP_SPECIAL[value]
        if _DOUBLE_TEXT.fullmatch(value):
            return float(value)
        raise SegmapError(f"'{name}' must be a number, got {_shorten(value)!r}", path)
    raise SegmapError(f"'{name}' must be a number, got {_describe(value)}", path)


def _threshold(document, name, path):
    value = _as_double(document[name], name, path)
    if not 0.0 <= value <= 1.0:
        raise SegmapError(f"'{name}' must be within [0, 1], got {value}", path)
    return value


def _as_negate(value, path):
    """ROS 1 reads negate as an int, nav2 as an int and then as a bool."""
    number = None
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        number = value
    elif isinstance(value, str):
        match = _INT_TEXT.fullmatch(value)
        if match:
            sign, digits = match.groups()
            base = 16 if digits[:2] in ("0x", "0X") else 8 if digits.startswith("0") and len(digits) > 1 else 10
            number = int(sign + digits, base)
        elif value in _BOOL_WORDS:
            return _BOOL_WORDS[value]
    if number in (0, 1):
        return bool(number)
    shown = _shorten(value) if isinstance(value, (str, int)) else _describe(value)
    raise SegmapError(f"'negate' must be 0, 1, true or false, got {shown!r}", path)


def _origin(value, path):
    if not isinstance(value, list):
        raise SegmapError(f"'origin' must be a list [x, y, yaw], got {_describe(value)}", path)
    if len(value) != 3:
        raise SegmapError(f"'origin' must have 3 elements [x, y, yaw], got {len(value)}", path)
    origin = tuple(_as_double(item, f"origin[{index}]", path) for index, item in enumerate(value))
    if not all(math.isfinite(item) for item in origin):
        raise SegmapError(f"'origin' must be three finite numbers, got {list(origin)}", path)
    return origin


def _mode(value, path):
    # ROS 1 falls back to trinary when the tag is absent or null.
    if value is None:
        return "trinary"
    if not isinstance(value, str):
        raise SegmapError(f"'mode' must be text (trinary, scale or raw), got {_describe(value)}", path)
    if value.lower() not in MODES:
        raise SegmapError(f"unknown mode {_shorten(value)!r} (expected trinary, scale or raw)", path)
    return value.lower()


def _image_reference(value, path):
    if value is None or value == "":
        raise SegmapError("'image' is empty", path)
    if not isinstance(value, str):
        raise SegmapError(f"'image' must be a file name, got {_describe(value)}", path)
    return value


def _resolve_image(image_ref, yaml_path):
    try:
        image = Path(image_ref)
        image = image if image.is_absolute() else yaml_path.parent / image
        is_dir, exists = image.is_dir(), image.exists()
    except (OSError, ValueError) as error:  # e.g. an embedded NUL byte
        raise SegmapError(f"image {_shorten(image_ref)!r} is not a usable path: {error}",
                          yaml_path) from None
    if is_dir:
        raise SegmapError(f"image {image_ref!r} is a directory ({image})", yaml_path)
    if not exists:
        raise SegmapError(f"image {image_ref!r} not found (looked for {image})", yaml_path)
    return image


# ---------------------------------------------------------------------------
# Images


def read_raster(path, *, max_cells=DEFAULT_MAX_CELLS):
    """Decode a map image into grey levels and a transparency mask.

    Parameters
    ----------
    path : str or os.PathLike
        A Netpbm file (recognised by its magic number, whatever its name) or
        an image Pillow reads (PNG, BMP, GIF, TIFF, JPEG, WebP).
    max_cells : int
        Refuse images with more pixels than this, before decoding them.

    Returns
    -------
    Raster

    Raises
    ------
    SegmapError
        When the file is missing, unreadable, corrupt, truncated, empty
        (0 pixels), too large, or of a kind this loader does not read.
    """
    path = Path(path)
    data = _read_bytes(path)
    if re.match(rb"P[1-6]", data):
        return _read_netpbm(data, path, max_cells)
    return _read_with_pillow(data, path, max_cells)


def _check_size(width, height, path, max_cells):
    if width == 0 or height == 0:
        raise SegmapError(f"image is empty ({width} x {height} pixels)", path)
    if width * height > max_cells:
        raise SegmapError(f"image is {width} x {height} = {width * height} pixels, above the "
                          f"limit of {max_cells} cells", path)


# -- Netpbm ----------------------------------------------------------------

_WHITESPACE = b" \t\r\n\v\f"
_BLANKS_AND_COMMENTS = re.compile(rb"(?:[ \t\r\n\v\f]|#[^\r\n]*)*")
_DIGITS = re.compile(rb"[0-9]+")
_IS_BLANK = np.zeros(256, dtype=bool)
_IS_BLANK[list(_WHITESPACE)] = True
_POWERS_OF_TEN = 10 ** np.arange(7, dtype=np.int64)
_NETPBM_NAMES = {1: "PBM", 2: "PGM", 3: "PPM", 4: "PBM", 5: "PGM", 6: "PPM"}


def _read_netpbm(data, path, max_cells):
    kind = data[1] - ord("0")
    name = _NETPBM_NAMES[kind]
    bitmap = kind in (1, 4)
    width, height, maxval, end = _netpbm_header(data, path, name, 2 if bitmap else 3)
    _check_size(width, height, path, max_cells)
    if not bitmap and not 1 <= maxval <= 65535:
        raise SegmapError(f"{name} maxval must be within 1..65535, got {maxval}", path)
    channels = 3 if kind in (3, 6) else 1
    if kind == 4:
        grey = _raw_bitmap(data, _raster_start(data, end, height * ((width + 7) // 8), path, name),
                           width, height)
    elif kind == 1:
        grey = _plain_bitmap(data, end, width, height, path)
    else:
        count = width * height * channels
        if kind in (5, 6):
            wide = maxval > 255
            start = _raster_start(data, end, count * (2 if wide else 1), path, name)
            samples = np.frombuffer(data, dtype=">u2" if wide else np.uint8, count=count,
                                    offset=start)
        else:
            samples = _plain_samples(data, end, count, path, name)
        grey = _to_8bit(samples, maxval, path, name).reshape(height, width, channels)
    depth = "1-bit" if bitmap else ("16-bit" if maxval > 255 else "8-bit")
    levels = grey.astype(np.uint16).sum(axis=2, dtype=np.uint16) if grey.ndim == 3 else grey
    return Raster(levels=np.ascontiguousarray(levels, dtype=np.uint16), channels=channels,
                  transparent=None, description=f"{name} P{kind} {depth}")


def _netpbm_header(data, path, name, fields):
    """Width, height, maxval (1 for PBM) and the offset of the delimiter after them."""
    values = []
    position = 2
    for _ in range(fields):
        skipped = _BLANKS_AND_COMMENTS.match(data, position)
        number = _DIGITS.match(data, skipped.end())
        if skipped.end() == position or number is None:
            raise SegmapError(f"malformed or truncated {name} header", path)
        values.append(int(number.group()))
        position = number.end()
    if data[position:position + 1] == b"#":
        # A comment right after the last number: its line end is the delimiter.
        line_ends = [at for at in (data.find(b"\n", position), data.find(b"\r", position)) if at >= 0]
        position = min(line_ends) if line_ends else len(data)
    if position >= len(data) or data[position] not in _WHITESPACE:
        raise SegmapError(f"malformed or truncated {name} header", path)
    width, height = values[0], values[1]
    maxval = values[2] if fields == 3 else 1
    return width, height, maxval, position


def _raster_start(data, delimiter, size, path, name):
    """Offset of the binary raster, which follows one whitespace byte.

    A header ending in CR LF (a file written on Windows) has two bytes there;
    reading only the CR, as Pillow and the Netpbm rule do, would shift every
    pixel by one. The LF is taken as part of the header when the raster fits
    after it, and a one-byte-short raster is refused as ambiguous.
    """
    start = delimiter + 1
    if data[delimiter:delimiter + 2] == b"\r\n":
        if len(data) - (start + 1) >= size:
            return start + 1
        if len(data) - start >= size:
            raise SegmapError(f"{name} header ends in CR LF and the pixel data is one byte short: "
                              "cannot tell whether the LF is a pixel; save it with a single "
                              "newline after the header", path)
    if len(data) - start < size:
        raise SegmapError(f"truncated {name}: {len(data) - start} bytes of pixel data, "
                          f"expected {size}", path)
    return start


def _plain_samples(data, delimiter, count, path, name):
    """The first ``count`` decimal samples of a plain (ASCII) raster, without a Python loop."""
    text = np.frombuffer(data, dtype=np.uint8, offset=delimiter)
    is_digit = (text >= ord("0")) & (text <= ord("9"))
    starts = np.flatnonzero(is_digit & ~np.concatenate(([False], is_digit[:-1])))
    if starts.size < count:
        raise SegmapError(f"truncated {name}: {starts.size} of {count} samples", path)
    # The raster ends with the last digit of the count-th sample; what follows is ignored.
    after_last = np.flatnonzero(~is_digit[starts[count - 1]:])
    end = starts[count - 1] + (after_last[0] if after_last.size else text.size - starts[count - 1])
    text, is_digit = text[:end], is_digit[:end]
    if not (is_digit | _IS_BLANK[text]).all():
        raise SegmapError(f"{name} pixel data holds something that is not a sample value", path)
    token = (np.cumsum(is_digit & ~np.concatenate(([False], is_digit[:-1]))) - 1)[is_digit]
    digits = (text[is_digit] - ord("0")).astype(np.int64)
    lengths = np.bincount(token, minlength=count)
    if lengths.max() > 6:  # above any maxval; also keeps the sums below exact
        raise SegmapError(f"{name} sample value above 65535", path)
    first_digit = np.repeat(np.cumsum(lengths) - lengths, lengths)
    power = np.repeat(lengths, lengths) - 1 - (np.arange(digits.size) - first_digit)
    return np.bincount(token, weights=digits * _POWERS_OF_TEN[power], minlength=count).astype(np.int64)


def _to_8bit(samples, maxval, path, name):
    if maxval == 255 and samples.dtype == np.uint8:
        return samples
    if samples.max() > maxval:
        raise SegmapError(f"{name} sample value {int(samples.max())} above maxval {maxval}", path)
    if maxval == 255:
        return samples.astype(np.uint8)
    # Integer rounding of v * 255 / maxval: exact, and 65535 -> 255, never clipped.
    wide = samples.astype(np.int64)
    return ((wide * 510 + maxval) // (2 * maxval)).astype(np.uint8)


def _raw_bitmap(data, start, width, height):
    row_bytes = (width + 7) // 8
    packed = np.frombuffer(data, dtype=np.uint8, count=height * row_bytes, offset=start)
    bits = np.unpackbits(packed.reshape(height, row_bytes), axis=1)[:, :width]
    return np.where(bits == 1, 0, 255).astype(np.uint8)  # PBM: 1 is black


def _plain_bitmap(data, delimiter, width, height, path):
    raw = np.frombuffer(data, dtype=np.uint8, offset=delimiter)
    digits = raw[~_IS_BLANK[raw]]
    if digits.size < width * height:
        raise SegmapError(f"truncated PBM: {digits.size} of {width * height} pixels", path)
    digits = digits[:width * height]
    if not np.isin(digits, (ord("0"), ord("1"))).all():
        raise SegmapError("PBM pixel data holds something other than 0 and 1", path)
    return np.where(digits == ord("1"), 0, 255).astype(np.uint8).reshape(height, width)


# -- Pillow ----------------------------------------------------------------

_SIXTEEN_BIT_MODES = ("I;16", "I;16L", "I;16B", "I;16N", "I")


#: The Pillow plugin module of each format in :data:`PILLOW_FORMATS`.
_PILLOW_PLUGINS = {"PNG": "PngImagePlugin", "BMP": "BmpImagePlugin", "GIF": "GifImagePlugin",
                   "TIFF": "TiffImagePlugin", "JPEG": "JpegImagePlugin", "WEBP": "WebPImagePlugin"}


def _pillow_formats():
    """The formats of :data:`PILLOW_FORMATS` that this Pillow can open.

    Only their plugins are imported: ``Image.init()`` would import all of
    Pillow's forty-odd plugins, some 20 ms of every run, for formats the
    loader refuses anyway.

    Returns
    -------
    list of str
        Format names, in the order of :data:`PILLOW_FORMATS`.
    """
    for name in PILLOW_FORMATS:
        if name not in Image.OPEN:
            try:
                importlib.import_module(f"PIL.{_PILLOW_PLUGINS[name]}")
            except ImportError:  # a Pillow built without this format's codec
                pass
    return [name for name in PILLOW_FORMATS if name in Image.OPEN]


def _read_with_pillow(data, path, max_cells):
    try:
        with warnings.catch_warnings():
            # Pillow warns about metadata it cannot parse (EXIF, ICC) and about
            # large images; the pixels are what counts and the cell limit is
            # checked below, so its warnings would only break the one-line report.
            warnings.simplefilter("ignore")
            formats = _pillow_formats()
            with Image.open(io.BytesIO(data), formats=formats) as image:
                _check_size(*image.size, path, max_cells)
                image.load()
                return _raster_from_image(image, path)
    except SegmapError:
        raise
    except Image.DecompressionBombError as error:
        raise SegmapError(f"image too large to decode: {error}", path) from None
    except UnidentifiedImageError:
        raise SegmapError("not an image this loader reads (PGM/PPM/PBM, PNG, BMP, GIF, TIFF, "
                          "JPEG or WebP), or corrupt", path) from None
    except Exception as error:  # noqa: BLE001 - Pillow's decoders raise many types on bad data
        raise SegmapError(f"corrupt or unreadable image: {_shorten(error, 120)}", path) from None


def _raster_from_image(image, path):
    description = f"{image.format} {image.mode}"
    if image.mode in _SIXTEEN_BIT_MODES:
        return Raster(levels=_sixteen_bit_to_8bit(np.asarray(image), path), channels=1,
                      transparent=None, description=description)
    if image.mode == "F":
        raise SegmapError("floating-point images are not map images", path)
    image = _to_l_la_rgb_rgba(image)
    pixels = np.asarray(image)
    if pixels.ndim == 2:
        pixels = pixels[:, :, np.newaxis]
    has_alpha = image.mode in ("LA", "RGBA")
    colour = pixels[:, :, :-1] if has_alpha else pixels
    levels = colour.sum(axis=2, dtype=np.uint16)
    transparent = pixels[:, :, -1] < 255 if has_alpha else None
    return Raster(levels=levels, channels=colour.shape[2], transparent=transparent,
                  description=description)


def _to_l_la_rgb_rgba(image):
    """Convert any Pillow mode to L, LA, RGB or RGBA, keeping transparency.

    Palette images go through their palette: the indices are not grey values.
    """
    mode = image.mode
    transparency = "transparency" in image.info  # a tRNS colour or palette alpha
    if mode in ("LA", "RGBA") or (mode in ("L", "RGB") and not transparency):
        return image
    if mode == "1":
        return image.convert("L")
    if mode in ("L", "La"):
        return image.convert("LA")
    if mode in ("PA", "RGBa") or transparency:
        return image.convert("RGBA")
    return image.convert("RGB")


def _sixteen_bit_to_8bit(values, path):
    if values.size and (values.min() < 0 or values.max() > 65535):
        raise SegmapError("integer image with values outside 0..65535", path)
    wide = values.astype(np.int64)
    return ((wide * 510 + 65535) // (2 * 65535)).astype(np.uint16)


# ---------------------------------------------------------------------------
# Pixel rules


def classify_pixels(raster, *, mode="trinary", negate=False, occupied_thresh=DEFAULT_OCCUPIED_THRESH,
                    free_thresh=DEFAULT_FREE_THRESH, comparison="ros1", free_above=None):
    """Turn a raster into FREE / OCCUPIED / UNKNOWN cells by the map_server rules.

    Parameters
    ----------
    raster : Raster
        The decoded image.
    mode : {"trinary", "scale", "raw"}
        The yaml's mode (see the module documentation for scale and raw).
    negate : bool
        Black means free.
    occupied_thresh, free_thresh : float
        Thresholds on the occupancy probability.
    comparison : {"ros1", "nav2"}
        Strict (ROS 1) or inclusive (nav2 jazzy+) threshold comparison.
    free_above : float, optional
        Grey cut replacing mode, negate and thresholds: free iff grey > it.

    Returns
    -------
    ndarray of uint8, shape (H, W)
    """
    grey = np.arange(255 * raster.channels + 1) / raster.channels  # every possible mean
    if free_above is not None:
        table = np.where(grey > free_above, FREE, OCCUPIED).astype(np.uint8)
    else:
        table = _state_table(grey, mode, negate, occupied_thresh, free_thresh, comparison)
    # A lookup per distinct level keeps the work per pixel to one indexing pass.
    cells = table[raster.levels]
    if raster.transparent is not None:
        cells[raster.transparent] = UNKNOWN
    return cells


def _state_table(grey, mode, negate, occupied_thresh, free_thresh, comparison):
    """The cell state of each grey value, with map_server's arithmetic in float64."""
    midpoint = (free_thresh + occupied_thresh) / 2.0
    table = np.full(grey.shape, UNKNOWN, dtype=np.uint8)
    if mode == "raw":
        value = 255.0 - grey if negate and comparison == "ros1" else grey
        known = value <= 100.0
        table[known] = np.where(value[known] / 100.0 >= midpoint, OCCUPIED, FREE)
        return table
    average = 255.0 - grey if negate else grey
    probability = (255.0 - average) / 255.0
    if mode == "scale":
        return np.where(probability >= midpoint, OCCUPIED, FREE).astype(np.uint8)
    if comparison == "ros1":
        table[probability < free_thresh] = FREE
        table[probability > occupied_thresh] = OCCUPIED  # ROS 1 tests occupied first
    else:
        table[probability >= occupied_thresh] = OCCUPIED
        table[probability <= free_thresh] = FREE  # nav2: free wins when both hold
    return table


__all__ = ["load_map", "read_map_yaml", "read_raster", "classify_pixels", "MapYaml", "Raster",
           "DEFAULT_RESOLUTION", "DEFAULT_MAX_CELLS", "DEFAULT_CROP_MARGIN", "MODES", "COMPARISONS"]
