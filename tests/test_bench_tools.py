"""The measuring instruments of tools/bench_scaling.py, tools/bench_throughput.py and
tools/bench_kernels.py: a map measured in a process of its own, one stopped at the time limit,
the verdicts on the targets, the plot, reading a `segmap segment` run's own report, and the
calls a segmentation makes of the kernels that stand in for SciPy. No speed is asserted here."""

import importlib.util
import json
import xml.etree.ElementTree as ElementTree

import pytest

from conftest import REPO


def _tool(name):
    spec = importlib.util.spec_from_file_location(name, REPO / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


scaling = _tool("bench_scaling")
throughput = _tool("bench_throughput")
kernels = _tool("bench_kernels")


@pytest.fixture(scope="module")
def small_map(tmp_path_factory):
    families = scaling.synthetic_families
    return families.write_ros_map(families.room_lattice(300), tmp_path_factory.mktemp("maps"), "lattice")


def test_a_map_is_measured_in_a_worker_process(small_map):
    result = scaling.measure(small_map, repeats=2, timeout=300)
    assert result["status"] == "ok", result["message"]
    assert result["runs"] == 2 and result["cells"] == 300 * 300 and result["shape"] == [300, 300]
    assert result["regions"] >= 4
    assert result["timings"]["total"] == pytest.approx(sum(
        seconds for stage, seconds in result["timings"].items() if stage != "total"))
    assert 0 < result["timings"]["total"] <= result["wall"] + 1e-3
    assert result["peak_bytes"] > 0  # the map and its arrays, at least


def test_a_map_past_the_time_limit_is_stopped_and_reported_as_a_lower_bound(small_map):
    result = scaling.measure(small_map, repeats=1, timeout=1e-4)
    assert result["status"] == "timeout" and result["runs"] == 0
    result.update(cells=4_000_000, shape=[2000, 2000])
    assert scaling.per_mpx(result) == pytest.approx(1e-4 / 4)
    assert scaling._seconds_text(result) == "> 0 s"


def _row(family, side, wall=None, status="ok", peak=None, name=None, timeout=60.0):
    row = {"family": family, "side": side, "name": name or f"{family}_{side}", "cells": side * side,
           "shape": [side, side], "status": status, "timeout": timeout, "runs": 1 if wall else 0}
    if wall is not None:
        row.update(wall=wall, cpu=wall, timings={"stems": wall * 0.75, "fill": wall * 0.25, "total": wall})
        row["peak_bytes"] = peak if peak is not None else 50 * side * side
    return row


def _verdicts(rows):
    return {text: verdict for text, verdict, _ in scaling.check_targets(rows)}


def test_the_targets_are_judged_from_1_mpx_up_with_timeouts_as_lower_bounds():
    rows = [_row("open_hall", 500, wall=10.0),  # 40 s/Mpx at 0.25 Mpx: not judged
            _row("open_hall", 1000, wall=0.4), _row("open_hall", 4000, wall=8.0),
            _row("ring_track", 1000, wall=0.3), _row("ring_track", 2000, wall=1.5),
            _row("ring_track", 4000, status="timeout", timeout=60.0),
            _row("real", 2000, wall=2.4, name="f1tenth_Somewhere"),
            _row("real", 1000, wall=0.2, name="an_office", peak=90 * 1000 * 1000),
            _row("real", 500, wall=1.0, name="a_small_home")]
    verdicts = _verdicts(rows)
    assert verdicts["open_hall: <= 0.5 s/Mpx from 1 Mpx up"] == "PASS"
    assert verdicts["open_hall: 16 Mpx s/Mpx <= 1.3x the 1 Mpx figure"] == "PASS"  # 0.5 / 0.4
    assert verdicts["ring_track: <= 0.5 s/Mpx from 1 Mpx up"] == "FAIL"  # > 60 s / 16 Mpx
    assert verdicts["ring_track: 16 Mpx s/Mpx <= 1.3x the 1 Mpx figure"] == "FAIL"
    assert verdicts["race track ring_track_2000: <= 2.0 s"] == "PASS"
    assert verdicts["race track f1tenth_Somewhere: <= 2.0 s"] == "FAIL"
    assert verdicts["real maps: <= 0.5 s/Mpx from 1 Mpx up"] == "FAIL"  # the track's 0.6
    rows = [row for row in rows if row["name"] != "f1tenth_Somewhere"]
    assert _verdicts(rows)["real maps: <= 0.5 s/Mpx from 1 Mpx up"] == "PASS"  # the home is small
    assert verdicts["peak memory <= 80 bytes per cell"] == "FAIL"  # the office's 90


def test_a_target_with_a_map_left_unmeasured_does_not_pass():
    rows = [_row("open_hall", 1000, wall=0.4), _row("open_hall", 4000, status="error")]
    verdicts = _verdicts(rows)
    assert verdicts["open_hall: <= 0.5 s/Mpx from 1 Mpx up"] == "NOT MEASURED"
    assert verdicts["open_hall: 16 Mpx s/Mpx <= 1.3x the 1 Mpx figure"] == "NOT MEASURED"
    assert verdicts["peak memory <= 80 bytes per cell"] == "NOT MEASURED"


def test_the_plot_draws_each_family_and_marks_stopped_maps(tmp_path):
    rows = [_row("open_hall", 500, wall=0.1), _row("open_hall", 1000, wall=0.5),
            _row("open_hall", 2000, status="timeout"),
            _row("scattered", 500, wall=0.2), _row("real", 1000, wall=1.0, name="an_office")]
    path = tmp_path / "plot.svg"
    scaling.write_plot(rows, path, "a title")
    svg = ElementTree.parse(path).getroot()
    texts = [element.text for element in svg.iter("{http://www.w3.org/2000/svg}text")]
    assert {"open_hall", "scattered", "an_office", "a title"} <= set(texts)
    circles = list(svg.iter("{http://www.w3.org/2000/svg}circle"))
    hollow = [c for c in circles if c.get("fill") == "white"]
    assert len(circles) == 4 + 2 and len(hollow) == 1  # 4 points and 2 legend markers


def test_a_segment_run_is_split_by_its_own_report(tmp_path):
    maps = [tmp_path / "a.png", tmp_path / "b.png"]
    for path, total in zip(maps, (0.2, 0.3)):
        (tmp_path / "out" / path.stem).mkdir(parents=True)
        (tmp_path / "out" / path.stem / "segmentation.json").write_text(
            json.dumps({"timings": {"clearance": total, "total": total}}))
    stdout = "".join(f"{path}: 3 regions in {seconds:.2f} s -> out/{path.stem}\n"
                     for path, seconds in zip(maps, (0.5, 0.6)))
    split = throughput.command_split(stdout, tmp_path / "out", maps)
    assert split == {"per_map": [0.5, 0.6], "segment": [0.2, 0.3]}
    assert throughput.command_split("", tmp_path / "out", maps) is None


def test_maoris_input_has_free_space_black(tmp_path):
    import numpy as np
    from PIL import Image

    grey = np.array([[0, 205, 250, 251, 254, 255]], dtype=np.uint8)
    Image.fromarray(grey).save(tmp_path / "map.png")
    (tmp_path / "in").mkdir()
    [written] = throughput.maoris_inputs([tmp_path / "map.png"], tmp_path / "in")
    assert np.asarray(Image.open(written)).tolist() == [[255, 255, 255, 0, 0, 0]]


def test_every_call_of_a_scipy_stand_in_is_recorded_and_answers_as_scipy(small_map):
    from segmap.io import load_map
    from segmap.params import Params

    calls = kernels.recorded_calls(load_map(small_map), Params())
    assert {name for name, _ in calls} == set(kernels.OURS)  # each of the four is used
    twins = kernels.scipy_twins()
    for name, args in calls:
        assert kernels.same_answer(name, kernels.OURS[name](*args), twins[name](*args)), name
    # The wrappers are gone afterwards.
    from segmap import api, clearance
    assert api.distance_to_false is kernels.OURS["distance_to_false"]
    assert clearance.gaussian_smooth is kernels.OURS["gaussian_smooth"]
