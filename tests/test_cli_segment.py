"""`segmap segment` end to end: outputs, frames, clean errors, and determinism."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from segmap.cli import main

from conftest import REPO, shared_path

SAMPLE = REPO / "maps" / "office.yaml"


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def test_segment_writes_the_output_folder(tmp_path):
    result = run("segment", SAMPLE, "-o", tmp_path)
    assert result.exit_code == 0, result.output
    folder = tmp_path / "office"
    labels = np.asarray(Image.open(folder / "labels.png"))
    image = Image.open(REPO / "maps" / "office.pgm")
    assert labels.shape == (image.height, image.width)
    assert Image.open(folder / "labels.png").mode.startswith("I")
    # A palette image while its colours fit in 256 (here), RGB beyond.
    assert Image.open(folder / "regions.png").mode in ("P", "RGB")
    assert Image.open(folder / "regions.png").convert("RGB").size == image.size
    assert Image.open(folder / "overlay.png").size == image.size
    record = json.loads((folder / "segmentation.json").read_text())
    ids = [region["id"] for region in record["regions"]]
    assert ids == list(range(1, len(ids) + 1)) and set(np.unique(labels)) - {0} == set(ids)
    assert {"clearance", "mean_shift", "fill", "total"} <= set(record["timings"])
    assert record["params"]["sigma"] > 0 and record["map"]["resolution"] == 0.05
    for region in record["regions"]:
        assert region["area_m2"] > 0 and region["n_cells"] > 0


def test_region_centres_lie_in_their_regions_in_world_metres(tmp_path):
    assert run("segment", SAMPLE, "-o", tmp_path).exit_code == 0
    from segmap.io import load_map

    grid = load_map(SAMPLE)
    labels = np.asarray(Image.open(tmp_path / "office" / "labels.png")).astype(int)
    record = json.loads((tmp_path / "office" / "segmentation.json").read_text())
    for region in record["regions"]:
        rows, cols = grid.world_to_cell(region["x"], region["y"])
        assert labels[int(rows), int(cols)] == region["id"]


@pytest.mark.parametrize("labelling", ["free", "rooms"])
def test_cropped_run_maps_back_to_the_original_frame(tmp_path, labelling):
    ros = shared_path("datasets", "ros_maps", "turtlebot_ctrl_room", "ctrl_room.yaml")
    option = ("--set", f"labelling={labelling}")
    assert run("segment", ros, *option, "-o", tmp_path / "full").exit_code == 0
    assert run("segment", ros, *option, "--crop", "-o", tmp_path / "crop").exit_code == 0
    full = json.loads((tmp_path / "full" / "ctrl_room" / "segmentation.json").read_text())
    crop = json.loads((tmp_path / "crop" / "ctrl_room" / "segmentation.json").read_text())
    assert crop["map"]["origin"] == pytest.approx(full["map"]["origin"])
    assert (crop["map"]["width"], crop["map"]["height"]) == (full["map"]["width"], full["map"]["height"])
    a = np.asarray(Image.open(tmp_path / "full" / "ctrl_room" / "labels.png"))
    b = np.asarray(Image.open(tmp_path / "crop" / "ctrl_room" / "labels.png"))
    assert a.shape == b.shape
    if labelling == "free":
        assert np.array_equal(a > 0, b > 0)
    else:
        # The crop moves the working grid by an odd number of map cells, which
        # moves region borders by a cell or two, and with them the outlines
        # that furniture is claimed by: the labelled area agrees within 1 %.
        assert np.count_nonzero((a > 0) != (b > 0)) <= 0.01 * np.count_nonzero(a > 0)


def test_bad_map_is_one_line_exit_two_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: nowhere.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                   "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    result = CliRunner().invoke(main, ["segment", str(bad), str(SAMPLE), "-o", str(tmp_path / "out")])
    assert result.exit_code == 2
    errors = [line for line in result.stderr.splitlines() if line]
    assert len(errors) == 1 and "bad.yaml" in errors[0] and "Traceback" not in result.output
    assert not (tmp_path / "out" / "bad").exists()
    assert (tmp_path / "out" / "office" / "segmentation.json").exists()


@pytest.mark.parametrize("assignment, word", [("sigma=-1", "sigma"), ("nonsense=3", "unknown parameter"),
                                              ("fill", "key=value")])
def test_bad_parameters_are_clean_errors(tmp_path, assignment, word):
    result = CliRunner().invoke(main, ["segment", str(SAMPLE), "-o", str(tmp_path), "--set", assignment])
    assert result.exit_code == 2 and word in result.stderr
    assert not any(tmp_path.iterdir())


def test_presets_load(tmp_path):
    for preset in ("default", "paper"):
        result = run("segment", SAMPLE, "-o", tmp_path / preset, "-c", REPO / "configs" / f"{preset}.yaml")
        assert result.exit_code == 0, result.output


def test_default_preset_is_the_library_default():
    from segmap.params import Params, resolve_params

    assert resolve_params(REPO / "configs" / "default.yaml") == Params()


def _segment_in_subprocess(out, threads, layer=None):
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
    if layer:
        env["NUMBA_THREADING_LAYER"] = layer
    command = [sys.executable, "-m", "segmap.cli", "segment", str(SAMPLE),
               str(REPO / "maps" / "office_cluttered.yaml"), "--no-timings", "-o", str(out)]
    return subprocess.run(command, env=env, capture_output=True, text=True, cwd=REPO)


def _same_folders(one, two):
    files = sorted(p.relative_to(one) for p in one.rglob("*") if p.is_file())
    assert len(files) >= 8
    for name in files:
        assert (one / name).read_bytes() == (two / name).read_bytes(), name


def test_outputs_are_byte_identical_on_one_and_two_threads(tmp_path):
    assert _segment_in_subprocess(tmp_path / "one", 1).returncode == 0
    assert _segment_in_subprocess(tmp_path / "two", 2).returncode == 0
    _same_folders(tmp_path / "one", tmp_path / "two")


def test_two_maps_run_on_numbas_fallback_threading_layer(tmp_path):
    # workqueue, where neither OpenMP nor TBB is installed, ends the process when two
    # threads launch parallel kernels at once: the outputs and the next map then take turns.
    done = _segment_in_subprocess(tmp_path / "workqueue", 2, layer="workqueue")
    assert done.returncode == 0, done.stderr
    assert _segment_in_subprocess(tmp_path / "default", 2).returncode == 0
    _same_folders(tmp_path / "workqueue", tmp_path / "default")


def test_unknown_free_option_sets_the_parameter(tmp_path):
    assert run("segment", SAMPLE, "--unknown", "free", "-o", tmp_path).exit_code == 0
    record = json.loads((tmp_path / "office" / "segmentation.json").read_text())
    assert record["params"]["unknown"] == "free"


def test_readme_shows_the_pipeline_makefile_that_the_tests_run():
    def make_blocks(text):
        return [block.split("```", 1)[0] for block in text.split("```make\n")[1:]]

    readme = make_blocks((REPO / "README.md").read_text())
    docs = make_blocks((REPO / "docs" / "pipelines.md").read_text())
    assert readme and readme[0] == docs[0]
