"""The map loader: image formats, pixel rules, yaml fields, real ROS maps, sample maps.

The bad-input cases, one test each, are in test_cli_info.py, run through the
command line as a user meets them.
"""

import importlib.util
import io
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from conftest import REPO, SHARED, shared_path
from segmap.errors import SegmapError
from segmap.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from segmap.io import classify_pixels, load_map, read_map_yaml, read_raster

F, O, U = int(FREE), int(OCCUPIED), int(UNKNOWN)
ROS_MAPS = SHARED / "datasets" / "ros_maps"

YAML_FIELDS = {
    "image": "m.pgm",
    "resolution": "0.05",
    "origin": "[0.0, 0.0, 0.0]",
    "negate": "0",
    "occupied_thresh": "0.65",
    "free_thresh": "0.196",
}


def pgm(pixels, maxval=255, newline=b"\n", comment=None):
    """P5 bytes of a 2-D array of samples (8 or 16 bit by maxval)."""
    pixels = np.asarray(pixels)
    height, width = pixels.shape
    header = b"P5" + newline
    if comment is not None:
        header += b"# " + comment + newline
    header += f"{width} {height}".encode() + newline + str(maxval).encode() + newline
    dtype = ">u2" if maxval > 255 else np.uint8
    return header + pixels.astype(dtype).tobytes()


def png(array, mode=None, **save_options):
    buffer = io.BytesIO()
    image = Image.fromarray(np.asarray(array)) if mode is None else Image.fromarray(np.asarray(array), mode)
    image.save(buffer, "PNG", **save_options)
    return buffer.getvalue()


def write_map(folder, image_bytes=None, image_name="m.pgm", **fields):
    """A map.yaml (fields as yaml text; None drops a key) beside an image; returns the yaml path."""
    folder = Path(folder)
    if image_bytes is None:
        image_bytes = pgm([[0, 205, 254]])
    (folder / image_name).write_bytes(image_bytes)
    values = dict(YAML_FIELDS, image=image_name)
    values.update(fields)
    text = "".join(f"{key}: {value}\n" for key, value in values.items() if value is not None)
    path = folder / "map.yaml"
    path.write_text(text)
    return path


def load_bytes(tmp_path, data, name="image.pgm", **options):
    path = tmp_path / name
    path.write_bytes(data)
    return load_map(path, **options)


# ---------------------------------------------------------------------------
# Netpbm


def test_p5_8bit_values_follow_ros_thresholds(tmp_path):
    grid = load_bytes(tmp_path, pgm([[0, 89, 90, 204, 205, 254, 255]]))
    # p = (255 - x) / 255: 89 -> 0.651 occupied, 90 -> 0.647 unknown,
    # 204 -> 0.2 unknown, 205 -> 0.19608 unknown, 254 free.
    assert grid.cells.tolist() == [[O, O, U, U, U, F, F]]
    assert grid.meta["image_format"] == "PGM P5 8-bit"


def test_p5_16bit_is_scaled_not_clipped(tmp_path):
    samples = [[0, 50 * 257, 205 * 257, 65535]]
    grid = load_bytes(tmp_path, pgm(samples, maxval=65535))
    # Pillow's convert("L") would clip all but 0 to 255 (free).
    assert grid.cells.tolist() == [[O, O, U, F]]
    assert read_raster(tmp_path / "image.pgm").levels.tolist() == [[0, 50, 205, 255]]
    assert grid.meta["image_format"] == "PGM P5 16-bit"


def test_pgm_odd_maxvals_are_rescaled_to_255(tmp_path):
    (tmp_path / "a.pgm").write_bytes(pgm([[0, 512, 1023]], maxval=1023))
    assert read_raster(tmp_path / "a.pgm").levels.tolist() == [[0, 128, 255]]
    (tmp_path / "b.pgm").write_bytes(pgm([[0, 50, 100]], maxval=100))
    assert read_raster(tmp_path / "b.pgm").levels.tolist() == [[0, 128, 255]]


def test_p2_ascii_8_and_16_bit(tmp_path):
    text = b"P2\n# written by hand\n3 2\n255\n0 205 254\n254  205\n0\n"
    grid = load_bytes(tmp_path, text)
    assert grid.cells.tolist() == [[O, U, F], [F, U, O]]
    grid = load_bytes(tmp_path, b"P2 2 1 65535 0 65535")
    assert grid.cells.tolist() == [[O, F]]


@pytest.mark.parametrize("comment", [None, b"CREATOR: GIMP PNM Filter Version 1.1"])
def test_crlf_header_is_not_shifted(tmp_path, comment):
    pixels = [[0, 205, 254], [254, 254, 0]]
    data = pgm(pixels, newline=b"\r\n", comment=comment)
    grid = load_bytes(tmp_path, data)
    assert grid.cells.tolist() == [[O, U, F], [F, F, O]]
    # The pitfall this guards against: Pillow reads the LF as the first pixel.
    shifted = np.asarray(Image.open(io.BytesIO(data)))
    assert shifted[0, 0] == 10


def test_crlf_header_one_byte_short_is_refused_as_ambiguous(tmp_path):
    data = pgm([[0, 205, 254]], newline=b"\r\n")[:-1]
    with pytest.raises(SegmapError, match="CR LF"):
        load_bytes(tmp_path, data)


def test_ppm_colour_is_averaged(tmp_path):
    # (255, 255, 0): mean 170 -> p = 0.333, unknown; a luminance weighting would give free.
    data = b"P6\n2 1\n255\n" + bytes([255, 255, 0, 0, 0, 0])
    assert load_bytes(tmp_path, data).cells.tolist() == [[U, O]]
    data = b"P3\n2 1\n255\n255 255 0  254 254 254\n"
    assert load_bytes(tmp_path, data).cells.tolist() == [[U, F]]


def test_pbm_plain_and_raw(tmp_path):
    assert load_bytes(tmp_path, b"P1\n3 2\n1 0 1\n010\n").cells.tolist() == [[O, F, O], [F, O, F]]
    raw = b"P4\n10 1\n" + bytes([0b10000000, 0b01000000])
    assert load_bytes(tmp_path, raw).cells.tolist() == [[O] + [F] * 8 + [O]]


def test_netpbm_is_recognised_by_content_not_name(tmp_path):
    grid = load_bytes(tmp_path, pgm([[0, 254]]), name="map.png")
    assert grid.cells.tolist() == [[O, F]]


# ---------------------------------------------------------------------------
# Pillow formats


def test_png_16bit(tmp_path):
    array = np.array([[0, 50 * 257, 205 * 257, 65535]], dtype=np.uint16)
    grid = load_bytes(tmp_path, png(array), name="m.png")
    assert grid.cells.tolist() == [[O, O, U, F]]


def test_png_grey_rgb_and_bmp(tmp_path):
    grey = np.array([[0, 205, 254]], dtype=np.uint8)
    assert load_bytes(tmp_path, png(grey), name="a.png").cells.tolist() == [[O, U, F]]
    rgb = np.array([[[255, 255, 0], [254, 254, 254]]], dtype=np.uint8)
    assert load_bytes(tmp_path, png(rgb), name="b.png").cells.tolist() == [[U, F]]
    buffer = io.BytesIO()
    Image.fromarray(rgb).save(buffer, "BMP")
    assert load_bytes(tmp_path, buffer.getvalue(), name="c.bmp").cells.tolist() == [[U, F]]


def test_alpha_below_255_is_unknown(tmp_path):
    la = np.array([[[254, 255], [254, 0], [254, 128], [0, 255]]], dtype=np.uint8)
    assert load_bytes(tmp_path, png(la, "LA"), name="la.png").cells.tolist() == [[F, U, U, O]]
    rgba = np.array([[[254, 254, 254, 255], [0, 0, 0, 0]]], dtype=np.uint8)
    assert load_bytes(tmp_path, png(rgba), name="rgba.png").cells.tolist() == [[F, U]]


def test_palette_image_is_read_through_its_palette(tmp_path):
    image = Image.new("P", (3, 1))
    image.putpalette([254, 254, 254, 0, 0, 0, 205, 205, 205])
    image.putdata([0, 1, 2])
    buffer = io.BytesIO()
    image.save(buffer, "PNG")
    # Index 0 is white: free, although the raw index 0 would read as black.
    assert load_bytes(tmp_path, buffer.getvalue(), name="p.png").cells.tolist() == [[F, O, U]]
    buffer = io.BytesIO()
    image.save(buffer, "PNG", transparency=1)
    assert load_bytes(tmp_path, buffer.getvalue(), name="t.png").cells.tolist() == [[F, U, U]]


def test_grey_png_with_transparent_colour(tmp_path):
    grey = np.array([[0, 100, 254]], dtype=np.uint8)
    data = png(grey, transparency=254)
    assert load_bytes(tmp_path, data, name="t.png").cells.tolist() == [[O, U, U]]


# ---------------------------------------------------------------------------
# Pixel rules


def test_205_is_unknown_at_0196_and_free_at_025(tmp_path):
    for comparison in ("ros1", "nav2"):
        strict = write_map(tmp_path, pgm([[205]]))
        assert load_map(strict, comparison=comparison).cells.tolist() == [[U]]
        loose = write_map(tmp_path, pgm([[205]]), free_thresh="0.25")
        assert load_map(loose, comparison=comparison).cells.tolist() == [[F]]


def test_ros1_is_strict_and_nav2_inclusive_at_the_thresholds(tmp_path):
    # 51 -> p = 204/255 = 0.8 exactly; 204 -> p = 51/255 = 0.2 exactly.
    path = write_map(tmp_path, pgm([[51, 204]]), occupied_thresh="0.8", free_thresh="0.2")
    assert load_map(path).cells.tolist() == [[U, U]]
    assert load_map(path, comparison="ros1").meta["comparison"] == "ros1"
    assert load_map(path, comparison="nav2").cells.tolist() == [[O, F]]
    assert load_map(path, comparison="NAV2").meta["comparison"] == "nav2"


def test_negate_swaps_black_and_white(tmp_path):
    path = write_map(tmp_path, pgm([[0, 50, 205, 255]]), negate="1")
    # p = x / 255: 0 free, 50 -> 0.196 is not < 0.196: unknown, 205 -> 0.80 occupied.
    assert load_map(path).cells.tolist() == [[F, U, O, O]]
    for spelling in ("true", "yes", "True", "0x1", "+1"):
        assert load_map(write_map(tmp_path, pgm([[0]]), negate=spelling)).cells.tolist() == [[F]]
    for spelling in ("false", "no", "0", "00"):
        assert load_map(write_map(tmp_path, pgm([[0]]), negate=spelling)).cells.tolist() == [[O]]


def test_mode_is_case_insensitive_and_may_be_quoted(tmp_path):
    for spelling in ("trinary", "Trinary", '"trinary"', "TRINARY", "~"):
        path = write_map(tmp_path, pgm([[0, 205, 254]]), mode=spelling)
        assert load_map(path).cells.tolist() == [[O, U, F]]
        assert load_map(path).meta["mode"] == "trinary"


def test_scale_mode_keeps_known_pixels_known(tmp_path):
    # Midpoint of 0.196 and 0.65 is 0.423: grey 147 has p = 0.4235, grey 148 p = 0.4196.
    pixels = [[0, 147, 148, 205, 254]]
    path = write_map(tmp_path, pgm(pixels), mode="Scale")
    assert load_map(path).cells.tolist() == [[O, O, F, F, F]]
    rgba = np.array([[[0, 0, 0, 255], [0, 0, 0, 0]]], dtype=np.uint8)
    path = write_map(tmp_path, png(rgba), image_name="m.png", mode="scale")
    assert load_map(path).cells.tolist() == [[O, U]]


def test_raw_mode_reads_grey_as_percent(tmp_path):
    pixels = [[0, 30, 43, 100, 101, 255]]
    path = write_map(tmp_path, pgm(pixels), mode="raw")
    assert load_map(path).cells.tolist() == [[F, F, O, O, U, U]]
    # ROS 1 negates before reading the value; nav2 ignores negate in raw mode.
    path = write_map(tmp_path, pgm([[255, 0]]), mode="raw", negate="1")
    assert load_map(path, comparison="ros1").cells.tolist() == [[F, U]]
    assert load_map(path, comparison="nav2").cells.tolist() == [[U, F]]


def test_free_above_is_a_plain_grey_cut(tmp_path):
    la = np.array([[[250, 255], [251, 255], [255, 0], [0, 255]]], dtype=np.uint8)
    grid = load_bytes(tmp_path, png(la, "LA"), name="bench.png", free_above=250)
    assert grid.cells.tolist() == [[O, F, U, O]]
    assert grid.meta["free_above"] == 250.0
    # It overrides a yaml's thresholds too.
    path = write_map(tmp_path, pgm([[205, 251]]))
    assert load_map(path, free_above=250).cells.tolist() == [[O, F]]


def test_classify_pixels_needs_no_python_loop_over_cells():
    raster = read_raster_from_array(np.full((1000, 1000), 205, dtype=np.uint8))
    cells = classify_pixels(raster, free_thresh=0.25)
    assert cells.shape == (1000, 1000) and (cells == FREE).all()


def read_raster_from_array(levels):
    from segmap.io import Raster

    return Raster(levels=levels.astype(np.uint16), channels=1, transparent=None, description="test")


# ---------------------------------------------------------------------------
# yaml fields


def test_yaml_fields_reach_the_grid(tmp_path):
    path = write_map(tmp_path, pgm([[0, 254]]), resolution="0.1", origin="[1.5, -2, 0.25]")
    grid = load_map(path)
    assert grid.resolution == 0.1
    assert grid.origin == (1.5, -2.0, 0.25)
    assert grid.source == str(path)
    assert grid.meta["yaml"] == str(path)
    assert Path(grid.meta["image"]) == tmp_path / "m.pgm"
    assert grid.meta["occupied_thresh"] == 0.65 and grid.meta["free_thresh"] == 0.196
    assert grid.meta["negate"] is False and grid.meta["mode"] == "trinary"
    assert grid.meta["resolution_from"] == "yaml"


@pytest.mark.parametrize("text, value", [("5e-2", 0.05), ("5E-2", 0.05), ('"0.05"', 0.05),
                                         ("0.050000", 0.05), (".05", 0.05), ("1", 1.0),
                                         ("+2.", 2.0), ("!!float 5e-2", 0.05)])
def test_resolution_accepts_what_yaml_cpp_reads_as_a_double(tmp_path, text, value):
    assert read_map_yaml(write_map(tmp_path, resolution=text)).resolution == value


@pytest.mark.parametrize("text", ["1_0", "0x10", "0.05m", "five", "[0.05]", "true", "1:30"])
def test_resolution_refuses_what_yaml_cpp_refuses(tmp_path, text):
    with pytest.raises(SegmapError, match="'resolution' must be a number") as caught:
        read_map_yaml(write_map(tmp_path, resolution=text))
    assert caught.value.path == str(tmp_path / "map.yaml")


def test_real_world_yaml_shapes(tmp_path):
    (tmp_path / "m.pgm").write_bytes(pgm([[0, 254]]))
    flow = ("{free_thresh: 0.1, image: m.pgm, latitude: 50.78, negate: 0,\n"
            "  occupied_thresh: 0.9, origin: [-110, -4.5, 0.0], resolution: 0.02}")
    crlf = "image: m.pgm\r\nresolution: 0.05\r\norigin: [0,0,0]\r\nnegate: 0\r\n" \
           "occupied_thresh: 0.65\r\nfree_thresh: 0.196"
    licence = "# a licence header\n#origin: [9, 9, 9]\n" + crlf.replace("\r\n", "  # note\n")
    for text in (flow, crlf, licence):
        (tmp_path / "map.yaml").write_text(text)
        assert load_map(tmp_path / "map.yaml").cells.tolist() == [[O, F]]


def test_image_path_may_be_absolute(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "m.pgm").write_bytes(pgm([[0]]))
    path = write_map(tmp_path, image_name="other.pgm")
    path.write_text(path.read_text().replace("other.pgm", str(tmp_path / "sub" / "m.pgm")))
    assert load_map(path).cells.tolist() == [[O]]


def test_bare_image_gets_map_saver_defaults(tmp_path):
    grid = load_bytes(tmp_path, pgm([[0, 205, 254]]))
    assert grid.resolution == 0.05 and grid.origin == (0.0, 0.0, 0.0)
    assert grid.meta["yaml"] is None and grid.meta["resolution_from"] == "default"
    grid = load_map(tmp_path / "image.pgm", resolution=0.1)
    assert grid.resolution == 0.1 and grid.meta["resolution_from"] == "option"


def test_resolution_option_overrides_the_yaml(tmp_path):
    grid = load_map(write_map(tmp_path), resolution=0.2)
    assert grid.resolution == 0.2 and grid.meta["resolution_from"] == "option"


@pytest.mark.parametrize("options", [{"resolution": 0}, {"resolution": math.nan},
                                     {"resolution": math.inf}, {"free_above": 256},
                                     {"comparison": "ros3"}, {"crop_margin": -1},
                                     {"max_cells": 0}])
def test_bad_options_raise_segmap_error(tmp_path, options):
    with pytest.raises(SegmapError):
        load_map(write_map(tmp_path), **options)


def test_loader_writes_nothing(tmp_path):
    path = write_map(tmp_path)
    before = sorted(tmp_path.iterdir())
    load_map(path, crop=True)
    with pytest.raises(SegmapError):
        load_map(write_map(tmp_path, resolution="-1"))
    assert sorted(tmp_path.iterdir()) == before


# ---------------------------------------------------------------------------
# Crop


def test_crop_cuts_to_known_cells_and_keeps_world_positions(tmp_path):
    pixels = np.full((20, 30), 205)
    pixels[5:9, 10:20] = 254
    pixels[6, 12] = 0
    path = write_map(tmp_path, pgm(pixels), origin="[1.0, 2.0, 0.3]")
    full = load_map(path)
    cropped = load_map(path, crop=True, crop_margin=2)
    assert cropped.shape == (8, 14)
    assert cropped.window == (3, 8, 20, 30)
    assert cropped.counts() == full.counts() | {"unknown": 8 * 14 - 40}
    assert cropped.cells[6 - 3, 12 - 8] == OCCUPIED
    x_full, y_full = full.cell_to_world(6, 12)
    x_crop, y_crop = cropped.cell_to_world(3, 4)
    assert np.allclose([x_full, y_full], [x_crop, y_crop])
    assert (cropped.uncrop(cropped.cells, fill=UNKNOWN) == full.cells).all()


def test_crop_margin_stops_at_the_image_edge(tmp_path):
    pixels = np.full((10, 10), 205)
    pixels[0, 0] = 254
    grid = load_bytes(tmp_path, pgm(pixels), crop=True, crop_margin=3)
    assert grid.shape == (4, 4) and grid.window == (0, 0, 10, 10)


# ---------------------------------------------------------------------------
# Robustness: random input gives a grid or a SegmapError, nothing else

NETPBM_HEADER = st.builds(
    lambda magic, width, height, maxval, sep: magic + sep + f"{width} {height}".encode() + sep
    + (b"" if magic in (b"P1", b"P4") else str(maxval).encode() + sep),
    st.sampled_from([b"P1", b"P2", b"P3", b"P4", b"P5", b"P6"]),
    st.integers(0, 40), st.integers(0, 40), st.sampled_from([0, 1, 100, 255, 256, 1023, 65535, 70000]),
    st.sampled_from([b"\n", b"\r\n", b" ", b"\n# c\n", b"\t"]))
IMAGE_BYTES = st.one_of(
    st.binary(max_size=600),
    st.builds(lambda head, body: head + body, NETPBM_HEADER, st.binary(max_size=4000)),
    st.builds(lambda head, body: head + body, NETPBM_HEADER,
              st.lists(st.integers(-5, 70000).map(str), max_size=200).map(lambda t: " ".join(t).encode())),
    st.builds(lambda data, cut: data[:cut], st.sampled_from([
        png(np.zeros((4, 5), np.uint8)), png(np.zeros((3, 3, 4), np.uint8)),
        png(np.zeros((3, 3), np.uint16)), pgm(np.zeros((4, 4)))]), st.integers(0, 120)),
    st.builds(lambda prefix, body: prefix + body, st.sampled_from([b"\x89PNG\r\n\x1a\n", b"BM", b"GIF89a",
                                                                  b"II*\x00", b"\xff\xd8\xff"]),
              st.binary(max_size=300)),
)


def assert_valid_grid(grid):
    assert isinstance(grid, OccupancyGrid)
    assert grid.cells.dtype == np.uint8 and grid.cells.ndim == 2 and grid.cells.size > 0
    assert set(np.unique(grid.cells)) <= {F, O, U}
    assert math.isfinite(grid.resolution) and grid.resolution > 0
    assert all(math.isfinite(value) for value in grid.origin)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=IMAGE_BYTES, name=st.sampled_from(["m.pgm", "m.png", "m"]))
def test_random_bytes_as_an_image(tmp_path, data, name):
    path = tmp_path / name
    path.write_bytes(data)
    try:
        grid = load_map(path, max_cells=10_000)
    except SegmapError as error:
        assert error.path == str(path) and "\n" not in str(error)
        return
    assert_valid_grid(grid)


YAML_SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=True),
                         st.text(max_size=8), st.sampled_from(["m.pgm", "5e-2", ".nan", "-.inf", "Raw",
                                                               "scale", "0x1", "yes", "missing.pgm", ""]))
YAML_VALUES = st.recursive(YAML_SCALARS, lambda inner: st.lists(inner, max_size=4)
                           | st.dictionaries(st.text(max_size=5), inner, max_size=3), max_leaves=8)
FIELD_NAMES = st.sampled_from(["image", "resolution", "origin", "negate", "occupied_thresh",
                               "free_thresh", "mode", "extra"])
VALID_FIELDS = {"image": "m.pgm", "resolution": 0.05, "origin": [0.0, 0.0, 0.0], "negate": 0,
                "occupied_thresh": 0.65, "free_thresh": 0.196}


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(changes=st.dictionaries(FIELD_NAMES | st.text(max_size=5), YAML_VALUES, max_size=6),
       dropped=st.sets(FIELD_NAMES, max_size=2),
       origin=st.lists(YAML_SCALARS, max_size=4))
def test_random_mappings_as_a_yaml(tmp_path, changes, dropped, origin):
    (tmp_path / "m.pgm").write_bytes(pgm([[0, 205, 254]]))
    fields = dict(VALID_FIELDS, **changes)
    if "origin" not in changes and len(origin) == 3:
        fields["origin"] = origin
    for name in dropped:
        fields.pop(name, None)
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump(fields, allow_unicode=True))
    try:
        grid = load_map(path)
    except SegmapError as error:
        assert error.path is not None and "\n" not in str(error)
        return
    assert_valid_grid(grid)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.one_of(st.text(max_size=200), st.binary(max_size=200)))
def test_random_text_as_a_yaml(tmp_path, text):
    path = tmp_path / "map.yaml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
    with pytest.raises(SegmapError) as caught:
        load_map(path)
    assert "\n" not in str(caught.value)


# ---------------------------------------------------------------------------
# The real ROS maps in ../shared

BROKEN_BY_DESIGN = {
    "nav2_empty_room_brokenref/empty_room.yaml": "image 'empty.pgm' not found",
    "nav2_testmap/invalid_image.yaml": "image 'invalid.png' not found",
}


def _ros_yamls():
    if not ROS_MAPS.is_dir():
        return ["absent"]
    return sorted(path.relative_to(ROS_MAPS).as_posix() for path in ROS_MAPS.rglob("*.yaml"))


def _ros_images():
    if not ROS_MAPS.is_dir():
        return ["absent"]
    return sorted(path.relative_to(ROS_MAPS).as_posix() for path in ROS_MAPS.rglob("*")
                  if path.suffix in (".pgm", ".png", ".bmp"))


@pytest.mark.parametrize("name", _ros_yamls())
def test_every_real_yaml_loads_or_fails_cleanly(name):
    path = shared_path("datasets", "ros_maps") / name
    if name.startswith("_yaml_only/") or name in BROKEN_BY_DESIGN:
        with pytest.raises(SegmapError, match="not found") as caught:
            load_map(path)
        assert caught.value.path == str(path)
        assert BROKEN_BY_DESIGN.get(name, "not found") in caught.value.message
        return
    grid = load_map(path)
    assert_valid_grid(grid)
    assert grid.resolution == read_map_yaml(path).resolution
    cropped = load_map(path, crop=True)
    assert cropped.counts()["free"] == grid.counts()["free"]


@pytest.mark.parametrize("name", _ros_images())
def test_every_real_image_loads_bare(name):
    grid = load_map(shared_path("datasets", "ros_maps") / name)
    assert_valid_grid(grid)


def _expected_counts(pixels, occupied_thresh, free_thresh, negate=False):
    """Counts worked out independently: Pillow's decoding and the ROS 1 formula."""
    pixels = np.asarray(pixels, dtype=float)
    grey = pixels.mean(axis=2) if pixels.ndim == 3 else pixels
    p = grey / 255 if negate else (255 - grey) / 255
    occupied = int((p > occupied_thresh).sum())
    free = int((p < free_thresh).sum())
    return {"free": free, "occupied": occupied, "unknown": grey.size - free - occupied}


@pytest.mark.parametrize("name, image, occupied, free, negate, rgb", [
    ("mdr_brsu-c069/map.yaml", "map.pgm", 0.65, 0.196, False, False),
    ("turtlebot_ctrl_room/ctrl_room.yaml", "ctrl_room.pgm", 0.65, 0.196, False, False),
    ("nav2_depot/depot.yaml", "depot.pgm", 0.65, 0.25, False, False),
    ("nav2_100by100_10_negate/100by100_10.yaml", "100by100_10.pgm", 0.65, 0.196, True, False),
    ("aws_small_warehouse_005/map.yaml", "map_rotated.png", 0.65, 0.196, False, True),
    ("ros1_map_server_test/testmap2.yaml", "testmap2.png", 0.5, 0.2, True, True),
])
def test_real_map_counts_match_an_independent_count(name, image, occupied, free, negate, rgb):
    path = shared_path("datasets", "ros_maps", *name.split("/"))
    pixels = np.asarray(Image.open(path.parent / image).convert("RGB" if rgb else "L"))
    assert load_map(path).counts() == _expected_counts(pixels, occupied, free, negate)


def test_known_real_map_values():
    # Recorded once and checked by eye against the images: the depot's 205
    # grey reads free (free_thresh 0.25) and the negated planner map is mostly free.
    depot = load_map(shared_path("datasets", "ros_maps", "nav2_depot", "depot.yaml"))
    assert depot.counts() == {"free": 179481, "occupied": 5947, "unknown": 0}
    negated = load_map(shared_path("datasets", "ros_maps", "nav2_100by100_10_negate", "100by100_10.yaml"))
    assert negated.counts() == {"free": 3586940, "occupied": 413060, "unknown": 0}
    brsu = load_map(shared_path("datasets", "ros_maps", "mdr_brsu-c069", "map.yaml"), crop=True,
                    crop_margin=0)
    assert brsu.shape == (524 - 153, 354 - 133) and brsu.window == (153, 133, 544, 576)


def test_ros_test_map_with_yaw():
    grid = load_map(shared_path("datasets", "ros_maps", "ros1_map_server_test", "testmap.yaml"))
    assert grid.origin == (2.0, 3.0, 1.0) and grid.shape == (10, 10)
    # The bottom-left corner of the bottom-left cell is the origin, whatever the yaw.
    x, y = grid.cell_to_world(9 + 0.5, -0.5)
    assert np.allclose([x, y], [2.0, 3.0])


def test_benchmark_images_with_a_grey_cut():
    folder = shared_path("datasets", "ipa_benchmark", "maps")
    for path in sorted(folder.glob("*.png"))[:4]:
        grid = load_map(path, free_above=250)
        grey = np.asarray(Image.open(path).convert("L"))
        assert grid.counts()["free"] == int((grey > 250).sum())
        assert grid.counts()["unknown"] == 0


# ---------------------------------------------------------------------------
# The sample maps in maps/

SAMPLE_MAPS = sorted((REPO / "maps").glob("*.yaml"))


def _generator():
    spec = importlib.util.spec_from_file_location("make_sample_maps", REPO / "tools" / "make_sample_maps.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_there_are_three_to_five_sample_maps():
    names = {path.stem for path in SAMPLE_MAPS}
    assert 3 <= len(names) <= 5
    assert {"office", "office_cluttered", "rubble"} <= names


@pytest.mark.parametrize("path", SAMPLE_MAPS, ids=lambda path: path.stem)
def test_sample_maps_are_written_as_map_saver_writes(path):
    image = path.with_suffix(".pgm")
    assert image.stat().st_size < 1_000_000
    grid = load_map(path)
    height, width = grid.shape
    data = image.read_bytes()
    header = f"P5\n# CREATOR: map_saver.cpp 0.050 m/pix\n{width} {height}\n255\n".encode()
    assert data.startswith(header) and len(data) == len(header) + width * height
    assert set(np.unique(np.frombuffer(data[len(header):], np.uint8))) <= {0, 205, 254}
    x, y, yaw = grid.origin
    assert path.read_text() == (f"image: {image.name}\nresolution: 0.050000\n"
                                f"origin: [{x:f}, {y:f}, {yaw:f}]\nnegate: 0\n"
                                "occupied_thresh: 0.65\nfree_thresh: 0.196\n\n")
    counts = grid.counts()
    assert counts["free"] > 0 and counts["occupied"] > 0 and counts["unknown"] > 0


def test_sample_maps_regenerate_byte_for_byte(tmp_path):
    written = _generator().write_maps(tmp_path)
    assert sorted(path.name for path in written) == sorted(
        path.name for path in (REPO / "maps").iterdir() if path.suffix in (".yaml", ".pgm"))
    for path in written:
        assert path.read_bytes() == (REPO / "maps" / path.name).read_bytes(), path.name


def test_office_sample_is_one_connected_floor():
    from scipy import ndimage

    grid = load_map(REPO / "maps" / "office.yaml")
    _, components = ndimage.label(grid.free)
    assert components == 1  # every room is reachable through a door
    assert grid.shape == (300, 400)  # 20 x 15 m at 0.05 m
