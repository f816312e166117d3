"""``segmap info`` and the loader's bad-input cases as a user meets them.

Every bad input gives exit code 2, one stderr line ``segmap: error: FILE: ...``
naming the file, no traceback and no file written.
"""

import json
import os
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from conftest import REPO, shared_path
from segmap.cli import main
from test_io import pgm, png, write_map


NOISE_PNG = png(np.random.default_rng(0).integers(0, 256, (50, 50)).astype(np.uint8))


def run(*args):
    return CliRunner().invoke(main, ["info", *map(str, args)])


def assert_one_error_line(result, path, *fragments):
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"segmap: error: {path}: "), lines[0]
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    assert "Traceback" not in result.output
    assert result.stdout == ""


def assert_bad_yaml(tmp_path, *fragments, **fields):
    """Write map.yaml with ``fields`` changed, run info, expect the one-line error."""
    path = write_map(tmp_path, **fields)
    before = sorted(tmp_path.iterdir())
    result = run(path)
    assert_one_error_line(result, path, *fragments)
    assert sorted(tmp_path.iterdir()) == before  # nothing written


# ---------------------------------------------------------------------------
# Bad input, one test per case


def test_missing_file(tmp_path):
    assert_one_error_line(run(tmp_path / "nope.yaml"), tmp_path / "nope.yaml", "no such file")


def test_directory_instead_of_a_file(tmp_path):
    assert_one_error_line(run(tmp_path), tmp_path, "is a directory")
    folder = tmp_path / "maps.yaml"
    folder.mkdir()
    assert_one_error_line(run(folder), folder, "is a directory")


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root reads any file")
def test_unreadable_file(tmp_path):
    path = write_map(tmp_path)
    path.chmod(0)
    try:
        assert_one_error_line(run(path), path, "cannot read")
    finally:
        path.chmod(0o644)


def test_unreadable_file_even_as_root(tmp_path, monkeypatch):
    path = write_map(tmp_path)
    real_read_bytes = Path.read_bytes

    def refuse(self):
        if self == path:
            raise PermissionError(13, "Permission denied", str(self))
        return real_read_bytes(self)

    monkeypatch.setattr(Path, "read_bytes", refuse)
    assert_one_error_line(run(path), path, "cannot read: Permission denied")


@pytest.mark.parametrize("data", [b"this is not an image", b"\x89PNG\r\n\x1a\n" + b"\x00" * 40,
                                  NOISE_PNG[:len(NOISE_PNG) // 2]],
                         ids=["text", "png-signature-only", "cut-png"])
def test_corrupt_image(tmp_path, data):
    path = tmp_path / "map.png"
    path.write_bytes(data)
    assert_one_error_line(run(path), path)


def test_corrupt_image_referenced_by_a_yaml(tmp_path):
    path = write_map(tmp_path, image_bytes=b"GIF89a broken")
    assert_one_error_line(run(path), tmp_path / "m.pgm")


def test_truncated_pgm(tmp_path):
    path = tmp_path / "map.pgm"
    path.write_bytes(pgm(np.zeros((10, 10)))[:-30])
    assert_one_error_line(run(path), path, "truncated PGM", "70 bytes", "expected 100")
    path.write_bytes(b"P5\n10 10\n")
    assert_one_error_line(run(path), path, "malformed or truncated PGM header")


@pytest.mark.parametrize("text", ["- image: m.pgm\n- resolution: 0.05\n", "just a sentence\n",
                                  "", "42\n"])
def test_yaml_that_is_not_a_mapping(tmp_path, text):
    path = tmp_path / "map.yaml"
    path.write_text(text)
    assert_one_error_line(run(path), path, "mapping")


def test_yaml_syntax_error(tmp_path):
    path = tmp_path / "map.yaml"
    path.write_text('image: "C:\\maps\\a.pgm"\nresolution: [0.05\n')
    assert_one_error_line(run(path), path, "not valid YAML", "line")


@pytest.mark.parametrize("key", ["image", "resolution", "origin", "negate", "occupied_thresh",
                                 "free_thresh"])
def test_missing_required_key(tmp_path, key):
    assert_bad_yaml(tmp_path, f"missing required key '{key}'", **{key: None})


@pytest.mark.parametrize("key, value, message", [
    ("resolution", "fast", "'resolution' must be a number"),
    ("resolution", "1_0", "'resolution' must be a number"),
    ("occupied_thresh", "[0.65]", "'occupied_thresh' must be a number"),
    ("negate", "2", "'negate' must be 0, 1, true or false"),
    ("negate", "1.0", "'negate' must be 0, 1, true or false"),
    ("image", "[a.pgm]", "'image' must be a file name"),
    ("mode", "[trinary]", "'mode' must be text"),
    ("origin", "0.0", "'origin' must be a list"),
])
def test_key_of_the_wrong_type(tmp_path, key, value, message):
    assert_bad_yaml(tmp_path, message, **{key: value})


@pytest.mark.parametrize("value", ["0", "-0.05", ".nan", ".inf", "1e999"])
def test_resolution_not_positive_and_finite(tmp_path, value):
    assert_bad_yaml(tmp_path, "'resolution' must be a finite number above 0", resolution=value)


@pytest.mark.parametrize("value", ["0.0001", "1e-200", "1001", "1e308"])
def test_resolution_no_map_has(tmp_path, value):
    # Cells of a tenth of a millimetre made the stages' widths thousands of cells (minutes on a
    # map of 300 x 200 cells, or a memory error), and 1e308 overflowed a cell's area.
    assert_bad_yaml(tmp_path, "'resolution' ", "m is outside 0.001..1000 m a cell", resolution=value)


@pytest.mark.parametrize("value, message", [
    ("[0.0, 0.0]", "must have 3 elements"),
    ("[0.0, 0.0, 0.0, 0.0]", "must have 3 elements"),
    ("[0.0, .nan, 0.0]", "three finite numbers"),
    ("[-.inf, 0.0, 0.0]", "three finite numbers"),
    ("[0.0, x, 0.0]", "'origin[1]' must be a number"),
    ("{x: 0, y: 0, yaw: 0}", "'origin' must be a list"),
])
def test_origin_not_three_finite_numbers(tmp_path, value, message):
    assert_bad_yaml(tmp_path, message, origin=value)


@pytest.mark.parametrize("fields, message", [
    ({"occupied_thresh": "1.5"}, "'occupied_thresh' must be within [0, 1]"),
    ({"free_thresh": "-0.1"}, "'free_thresh' must be within [0, 1]"),
    ({"free_thresh": ".nan"}, "'free_thresh' must be within [0, 1]"),
    ({"free_thresh": "0.7"}, "must be below 'occupied_thresh'"),
    ({"free_thresh": "0.65"}, "must be below 'occupied_thresh'"),
])
def test_thresholds_out_of_range_or_crossed(tmp_path, fields, message):
    assert_bad_yaml(tmp_path, message, **fields)


def test_unknown_mode(tmp_path):
    assert_bad_yaml(tmp_path, "unknown mode 'binary'", mode="binary")


def test_image_reference_to_a_missing_file(tmp_path):
    path = write_map(tmp_path)
    path.write_text(path.read_text().replace("m.pgm", "gone.pgm"))
    assert_one_error_line(run(path), path, "image 'gone.pgm' not found")
    path.write_text(path.read_text().replace("gone.pgm", '""'))
    assert_one_error_line(run(path), path, "'image' is empty")


def test_empty_image(tmp_path):
    path = tmp_path / "empty.pgm"
    path.write_bytes(b"P5\n0 0\n255\n")
    assert_one_error_line(run(path), path, "image is empty (0 x 0 pixels)")


def test_image_above_the_cell_limit(tmp_path):
    path = tmp_path / "big.pgm"
    path.write_bytes(pgm(np.zeros((10, 12))))
    assert_one_error_line(CliRunner().invoke(main, ["info", "--max-cells", "100", str(path)]),
                          path, "12 x 10 = 120 pixels", "limit of 100")
    # The header alone decides: a huge claimed size is refused before any decoding.
    path.write_bytes(b"P5\n200000 200000\n255\n")
    assert_one_error_line(run(path), path, "above the limit of 100000000")


def test_bad_option_value_is_one_line_too(tmp_path):
    path = write_map(tmp_path)
    result = CliRunner().invoke(main, ["info", "--resolution", "nan", str(path), str(path)])
    assert result.exit_code == 2
    assert result.stderr.splitlines() == ["segmap: error: resolution must be a finite number "
                                          "above 0, got nan"]
    assert "Traceback" not in result.output


# ---------------------------------------------------------------------------
# Output


def test_text_output_reports_size_origin_counts_and_known_box(tmp_path):
    pixels = np.full((4, 6), 205)
    pixels[1:3, 1:5] = 254
    pixels[1, 1] = 0
    path = write_map(tmp_path, pgm(pixels), origin="[1.0, 2.0, 0.0]", resolution="0.5")
    result = run(path)
    assert result.exit_code == 0, result.output
    text = result.stdout
    assert text.startswith(f"{path}\n")
    assert "6 x 4 cells = 3.00 x 2.00 m at 0.5 m/cell" in text
    assert "origin     x 1.000 m, y 2.000 m, yaw 0.0000 rad" in text
    assert "free       7 (29.2 %)" in text
    assert "occupied   1 (4.2 %)" in text
    assert "unknown    16 (66.7 %)" in text
    assert "rows 1..3, cols 1..5" in text
    assert "x 1.500..3.500 m, y 2.500..3.500 m" in text


def test_json_output_one_object_per_line(tmp_path):
    first = write_map(tmp_path)
    second = tmp_path / "bare.pgm"
    second.write_bytes(pgm([[0, 254], [205, 205]]))
    result = CliRunner().invoke(main, ["info", "--json", str(first), str(second)])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert len(lines) == 2
    one, two = (json.loads(line) for line in lines)
    assert one["map"] == str(first) and one["counts"] == {"free": 1, "occupied": 1, "unknown": 1}
    assert one["width"] == 3 and one["height"] == 1 and one["origin"] == [0.0, 0.0, 0.0]
    assert one["known_bounds"] == {"row0": 0, "col0": 0, "row1": 1, "col1": 3}
    assert one["mode"] == "trinary" and one["comparison"] == "ros1" and one["negate"] is False
    assert two["resolution"] == 0.05 and two["yaml"] is None
    assert two["known_bounds"] == {"row0": 0, "col0": 0, "row1": 1, "col1": 2}


def test_a_bad_map_among_good_ones_is_reported_and_the_rest_printed(tmp_path):
    good = write_map(tmp_path)
    missing = tmp_path / "missing.yaml"
    result = CliRunner().invoke(main, ["info", "--json", str(good), str(missing), str(good)])
    assert result.exit_code == 2
    assert len(result.stdout.splitlines()) == 2
    assert result.stderr.splitlines() == [f"segmap: error: {missing}: no such file"]


def test_loader_options_reach_the_loader(tmp_path):
    pixels = np.full((10, 10), 128)  # p = 0.498: unknown under both comparisons
    pixels[4:6, 4:6] = [[51, 204], [254, 251]]
    path = write_map(tmp_path, pgm(pixels), occupied_thresh="0.8", free_thresh="0.2")

    def counts(*options):
        result = CliRunner().invoke(main, ["info", "--json", *options, str(path)])
        assert result.exit_code == 0, result.output
        return json.loads(result.stdout)

    assert counts()["counts"] == {"free": 2, "occupied": 0, "unknown": 98}
    assert counts("--comparison", "nav2")["counts"] == {"free": 3, "occupied": 1, "unknown": 96}
    assert counts("--free-above", "250")["counts"] == {"free": 2, "occupied": 98, "unknown": 0}
    cropped = counts("--crop", "--crop-margin", "1")
    # Under ros1 only row 5 (254 and 251) is known: rows 5..6, cols 4..6, one cell of margin.
    assert (cropped["width"], cropped["height"]) == (4, 3)
    assert cropped["window"] == {"row0": 4, "col0": 3, "full_height": 10, "full_width": 10}
    assert counts("--resolution", "0.1")["resolution"] == 0.1


def test_crop_is_shown_in_text(tmp_path):
    pixels = np.full((30, 30), 205)
    pixels[14:16, 14:17] = 254
    path = write_map(tmp_path, pgm(pixels))
    assert "cropped" not in run(path).stdout
    result = run(path, "--crop")  # the default margin is 5 cells
    assert result.exit_code == 0
    assert "size       13 x 12 cells" in result.stdout
    assert "cropped    from 30 x 30 cells at row 9, col 9" in result.stdout


def test_info_on_the_sample_maps():
    maps = sorted((REPO / "maps").glob("*.yaml"))
    result = CliRunner().invoke(main, ["info", "--json", *map(str, maps)])
    assert result.exit_code == 0, result.output
    assert len(result.stdout.splitlines()) == len(maps) >= 3


def test_info_on_every_real_map_reports_the_broken_ones():
    folder = shared_path("datasets", "ros_maps")
    maps = sorted(folder.rglob("*.yaml"))
    result = CliRunner().invoke(main, ["info", "--json", *map(str, maps)])
    assert result.exit_code == 2
    errors = result.stderr.splitlines()
    broken = [path for path in maps if path.parent.name in ("_yaml_only",)
              or path.name in ("empty_room.yaml", "invalid_image.yaml")]
    assert len(errors) == len(broken) == 6
    assert len(result.stdout.splitlines()) == len(maps) - len(broken)
    assert all(line.startswith("segmap: error: ") and "not found" in line for line in errors)
