"""``segmap batch``: discovery, mirroring, failures, resume, atomicity, determinism
across -j and on a Dask cluster, the reports, and the Makefile example of
docs/pipelines.md."""

import csv
import html.parser
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from conftest import REPO, shared_path
from segmap.batch import (STAMP_NAME, THUMBNAIL_NAME, plan_jobs, run_local)
from segmap.cli import main

SEGMAP = Path(sys.executable).with_name("segmap")
REPORTS = {"summary.json", "summary.csv", "index.html"}


# -- small maps in the ROS map_saver layout ------------------------------------
def rooms_image(width=120, height=80, doors=1, seed=0):
    """Grey image of rooms side by side: 254 free, 0 walls, 205 unknown margin."""
    rng = np.random.default_rng(seed)
    grey = np.full((height, width), 205, dtype=np.uint8)
    grey[3:-3, 3:-3] = 0
    grey[5:-5, 5:-5] = 254
    for k in range(1, doors + 1):
        col = k * width // (doors + 1) + int(rng.integers(-3, 4))
        grey[5:-5, col:col + 2] = 0
        door = int(rng.integers(12, height - 30))
        grey[door:door + 14, col:col + 2] = 254
    return grey


def write_pgm(path, grey):
    height, width = grey.shape
    Path(path).write_bytes(b"P5\n%d %d\n255\n" % (width, height) + grey.tobytes())


def write_map(folder, name="map", resolution=0.05, image_name=None, **shape):
    """``folder/name.yaml`` naming ``folder/name.pgm`` (or ``image_name``), as map_saver writes them."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    image_name = image_name or f"{name}.pgm"
    write_pgm(folder / image_name, rooms_image(**shape))
    (folder / f"{name}.yaml").write_text(
        f"image: {image_name}\nresolution: {resolution}\norigin: [-1.0, -2.0, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return folder / f"{name}.yaml"


def run_cli(*args):
    result = CliRunner().invoke(main, [str(arg) for arg in args], catch_exceptions=False)
    return result


def summary(out):
    return json.loads((Path(out) / "summary.json").read_text())


def statuses(out):
    return {row["output"]: row["status"] for row in summary(out)["maps"]}


def tree_bytes(out, skip=REPORTS):
    """Every file below ``out`` (relative path -> bytes), the batch-wide reports left out."""
    out = Path(out)
    return {str(path.relative_to(out)): path.read_bytes() for path in sorted(out.rglob("*"))
            if path.is_file() and str(path.relative_to(out)) not in skip}


@pytest.fixture
def dataset(tmp_path):
    """Two maps both called map.yaml in different folders, and one more beside them."""
    root = tmp_path / "data"
    write_map(root / "site_a", seed=1)
    write_map(root / "site_b" / "floor1", seed=2, doors=2)
    write_map(root / "site_b", name="annex", seed=3, width=90)
    return root


# -- discovery -----------------------------------------------------------------------
def test_discovery_mirrors_folders_of_maps_with_the_same_name(dataset, tmp_path):
    jobs = plan_jobs([dataset], tmp_path / "out")
    assert [job.output for job in jobs] == ["site_a/map", "site_b/annex", "site_b/floor1/map"]
    assert all(job.source.is_absolute() for job in jobs)
    # The yaml and its image are what decides whether the outputs are current.
    assert [p.name for p in jobs[0].dependencies] == ["map.yaml", "map.pgm"]


def test_discovery_files_globs_and_the_common_root(dataset, tmp_path):
    jobs = plan_jobs([dataset / "site_a" / "map.yaml", str(dataset / "site_b" / "*" / "*.yaml")],
                     tmp_path / "out")
    assert [job.output for job in jobs] == ["site_a/map", "site_b/floor1/map"]
    single = plan_jobs([dataset / "site_b" / "annex.yaml"], tmp_path / "out")
    assert [job.output for job in single] == ["annex"]


def test_discovery_images_skips_the_ones_a_yaml_names(dataset, tmp_path):
    write_pgm(dataset / "site_a" / "scan.pgm", rooms_image(seed=9))
    Image.fromarray(rooms_image(seed=8)).save(dataset / "site_b" / "annex.png")
    without = {job.output for job in plan_jobs([dataset], tmp_path / "out")}
    assert without == {"site_a/map", "site_b/annex", "site_b/floor1/map"}
    with_images = {job.output for job in plan_jobs([dataset], tmp_path / "out", images=True)}
    # map.pgm files belong to their yaml; scan.pgm is a map of its own; annex.png
    # would share annex.yaml's folder, so both keep their suffix.
    assert with_images == {"site_a/map", "site_a/scan", "site_b/annex_yaml", "site_b/annex_png",
                           "site_b/floor1/map"}


def test_discovery_never_searches_the_output_folder(dataset):
    out = dataset / "out"
    write_map(out / "stale", seed=4)
    assert "out/stale/map" not in {job.output for job in plan_jobs([dataset], out)}


def test_usage_errors_exit_2(dataset, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    result = run_cli("batch", empty, "-o", tmp_path / "out")
    assert result.exit_code == 2 and "no maps found" in result.output
    result = run_cli("batch", tmp_path / "absent.yaml", "-o", tmp_path / "out")
    assert result.exit_code == 2 and "no such file" in result.output
    result = run_cli("batch", str(tmp_path / "nothing*" / "*.yaml"), "-o", tmp_path / "out")
    assert result.exit_code == 2 and "matches nothing" in result.output
    result = run_cli("batch", dataset, "-o", tmp_path / "out", "-c", tmp_path / "missing.yaml")
    assert result.exit_code == 2
    result = run_cli("batch", dataset, "-o", tmp_path / "out", "--set", "bandwidth=-1")
    assert result.exit_code == 2
    assert not (tmp_path / "out").exists()


# -- a batch, its failures and its reports ---------------------------------------------
def test_a_bad_map_is_reported_and_the_rest_succeed(dataset, tmp_path):
    broken = dataset / "broken"
    broken.mkdir()
    (broken / "map.yaml").write_text("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    (broken / "garbled.yaml").write_text("image: [unclosed\n")
    out = tmp_path / "out"
    result = run_cli("batch", dataset, "-o", out, "-j", "2")
    assert result.exit_code == 1
    assert statuses(out) == {"broken/garbled": "failed", "broken/map": "failed",
                             "site_a/map": "ok", "site_b/annex": "ok", "site_b/floor1/map": "ok"}
    assert "segmap: error: " in result.output and "missing.pgm" in result.output
    rows = {row["output"]: row for row in summary(out)["maps"]}
    assert "missing.pgm" in rows["broken/map"]["error"] and rows["broken/map"]["regions"] is None
    assert rows["site_a/map"]["regions"] >= 1 and rows["site_a/map"]["error"] is None
    assert summary(out)["counts"] == {"ok": 3, "skipped": 0, "failed": 2, "total": 5}
    assert not (out / "broken" / "map").exists()


def test_summary_csv_matches_json_and_names_every_map(dataset, tmp_path):
    out = tmp_path / "out"
    assert run_cli("batch", dataset, "-o", out, "-j", "1").exit_code == 0
    with open(out / "summary.csv", newline="") as handle:
        table = list(csv.DictReader(handle))
    assert list(table[0]) == ["input", "output", "status", "regions", "seconds", "error"]
    rows = summary(out)["maps"]
    assert len(table) == len(rows) == 3
    for line, row in zip(table, rows):
        assert line["input"] == row["input"] and Path(line["input"]).is_file()
        assert line["output"] == row["output"] and (out / line["output"] / "segmentation.json").is_file()
        assert line["status"] == "ok" and int(line["regions"]) == row["regions"]
        assert float(line["seconds"]) == pytest.approx(row["seconds"]) and line["error"] == ""
        recorded = json.loads((out / row["output"] / "segmentation.json").read_text())
        assert len(recorded["regions"]) == row["regions"]


class _Links(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.links = []

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if name in ("href", "src"):
                self.links.append(value)


def test_index_html_links_exist_and_need_nothing_online(dataset, tmp_path):
    out = tmp_path / "out"
    (dataset / "bad.yaml").write_text("not: a map\n")
    assert run_cli("batch", dataset, "-o", out).exit_code == 1
    page = (out / "index.html").read_text()
    parser = _Links()
    parser.feed(page)
    assert parser.links
    for link in parser.links:
        assert not re.match(r"^[a-z]+:", link), link  # relative only: readable offline
        assert (out / unquote(link)).is_file(), link
    for output in ("site_a/map", "site_b/annex", "site_b/floor1/map"):
        assert f"{output}/{THUMBNAIL_NAME}" in parser.links
        assert f"{output}/overlay.png" in parser.links
        assert f"{output}/segmentation.json" in parser.links
        with Image.open(out / output / THUMBNAIL_NAME) as thumbnail:
            assert max(thumbnail.size) <= 256
    assert "bad" in page and "failed" in page


# -- resume -----------------------------------------------------------------------------
def touch(path):
    now = time.time_ns()
    os.utime(path, ns=(now, now))


def test_resume_skips_current_maps_and_redoes_changed_ones(dataset, tmp_path):
    out = tmp_path / "out"
    assert run_cli("batch", dataset, "-o", out).exit_code == 0
    assert set(statuses(out).values()) == {"ok"}
    before = tree_bytes(out)

    result = run_cli("batch", dataset, "-o", out)
    assert result.exit_code == 0 and set(statuses(out).values()) == {"skipped"}
    assert "skipped" in result.output and tree_bytes(out).keys() == before.keys()

    touch(dataset / "site_a" / "map.yaml")
    touch(dataset / "site_b" / "annex.pgm")  # the image alone counts too
    assert run_cli("batch", dataset, "-o", out).exit_code == 0
    assert statuses(out) == {"site_a/map": "ok", "site_b/annex": "ok", "site_b/floor1/map": "skipped"}

    # A lost output file makes its folder incomplete.
    (out / "site_b" / "floor1" / "map" / "regions.png").unlink()
    assert run_cli("batch", dataset, "-o", out).exit_code == 0
    assert statuses(out)["site_b/floor1/map"] == "ok"

    assert run_cli("batch", dataset, "-o", out, "--set", "bandwidth=1.2").exit_code == 0
    assert set(statuses(out).values()) == {"ok"}
    assert run_cli("batch", dataset, "-o", out, "--set", "bandwidth=1.2").exit_code == 0
    assert set(statuses(out).values()) == {"skipped"}
    # Load options are part of what the outputs depend on.
    assert run_cli("batch", dataset, "-o", out, "--set", "bandwidth=1.2",
                   "--comparison", "nav2").exit_code == 0
    assert set(statuses(out).values()) == {"ok"}

    assert run_cli("batch", dataset, "-o", out, "--set", "bandwidth=1.2", "--comparison", "nav2",
                   "--force").exit_code == 0
    assert set(statuses(out).values()) == {"ok"}


# -- atomicity --------------------------------------------------------------------------
def _check_every_file_is_whole(out):
    for path in Path(out).rglob("*"):
        if not path.is_file() or path.name.startswith("."):
            continue
        if path.suffix == ".png":
            with Image.open(path) as image:
                image.load()
        elif path.suffix == ".json":
            json.loads(path.read_text())


def test_a_killed_run_leaves_whole_files_and_a_rerun_completes_it(tmp_path):
    data = tmp_path / "data"
    for k in range(8):
        write_map(data / f"m{k}", seed=k, width=260, height=200, doors=3)
    out = tmp_path / "out"
    process = subprocess.Popen([SEGMAP, "batch", data, "-o", out, "-j", "1"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob(f"*/map/{STAMP_NAME}")):
            assert process.poll() is None and time.monotonic() < deadline, "no map finished"
            time.sleep(0.005)
    finally:
        # The whole session: the batch, its fork server and its worker.
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    done = {path.parent.parent.name for path in out.glob(f"*/map/{STAMP_NAME}")}
    assert 1 <= len(done) < 8
    assert not (out / "summary.json").exists()
    _check_every_file_is_whole(out)

    rerun = subprocess.run([SEGMAP, "batch", data, "-o", out, "-j", "1"], capture_output=True, text=True)
    assert rerun.returncode == 0, rerun.stderr
    result = statuses(out)
    assert {name for name, status in result.items() if status == "skipped"} == {f"{k}/map" for k in done}
    assert sum(status == "ok" for status in result.values()) == 8 - len(done)
    _check_every_file_is_whole(out)
    assert not [path for path in out.rglob("*.tmp")], "a temporary file was left behind"


def _crash_on_second(task):
    """A per-map task whose second map kills its own worker, as a segfault would."""
    if task == "crash":
        os.kill(os.getpid(), signal.SIGKILL)
    return {"status": "ok", "regions": 1, "seconds": 0.0, "error": None, "pid": os.getpid()}


def test_a_worker_crash_fails_that_map_only():
    results = {}
    run_local(["a", "crash", "b", "c"], 1, results.__setitem__, task_function=_crash_on_second)
    assert sorted(results) == [0, 1, 2, 3]
    assert results[1]["status"] == "failed" and "SIGKILL" in results[1]["error"]
    assert all(results[k]["status"] == "ok" for k in (0, 2, 3))
    assert results[0]["pid"] != results[2]["pid"], "a fresh worker took over"


# -- determinism: -j and Dask --------------------------------------------------------------
def _folders(tree):
    """The map folders of a tree, each checked to hold segment's outputs and a stamp."""
    folders = {str(Path(name).parent) for name in tree}
    for folder in folders:
        for name in ("labels.png", "regions.png", "overlay.png", "segmentation.json",
                     THUMBNAIL_NAME, STAMP_NAME):
            assert f"{folder}/{name}" in tree
    return folders


def test_outputs_are_byte_identical_across_jobs(dataset, tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    assert run_cli("batch", dataset, "-o", one, "-j", "1", "--no-timings").exit_code == 0
    assert run_cli("batch", dataset, "-o", two, "-j", "2", "--no-timings").exit_code == 0
    first, second = tree_bytes(one), tree_bytes(two)
    assert first.keys() == second.keys()
    assert _folders(first) == {"site_a/map", "site_b/annex", "site_b/floor1/map"}
    assert [name for name in first if first[name] != second[name]] == []


def test_a_dask_cluster_writes_the_same_bytes_as_the_local_pool(tmp_path):
    distributed = pytest.importorskip("distributed", reason="needs the dask extra (pip install segmap[dask])")
    data = tmp_path / "data"
    write_map(data / "a", seed=5)
    write_map(data / "b", seed=6, doors=2)
    write_map(data / "b", name="annex", seed=7, width=90)
    local, remote = tmp_path / "local", tmp_path / "dask"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", protocol="tcp", dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        # A process of its own, like the cluster's workers, rather than this
        # test process's pool.
        pool = subprocess.run([SEGMAP, "batch", data, "-o", local, "-j", "2", "--no-timings"],
                              capture_output=True, text=True)
        assert pool.returncode == 0, pool.stderr
        result = run_cli("batch", data, "-o", remote, "--scheduler", address, "--no-timings")
        assert result.exit_code == 0, result.output
        with distributed.Client(cluster) as client:
            worker_pids = client.run(os.getpid)
        assert len(worker_pids) == 2 and os.getpid() not in worker_pids.values()
    assert summary(remote)["scheduler"] == address
    first, second = tree_bytes(local), tree_bytes(remote)
    assert first.keys() == second.keys() and _folders(first) == {"a/map", "b/map", "b/annex"}
    assert [name for name in first if first[name] != second[name]] == []


def test_an_unreachable_scheduler_is_a_usage_error(dataset, tmp_path):
    pytest.importorskip("distributed", reason="needs the dask extra (pip install segmap[dask])")
    result = run_cli("batch", dataset, "-o", tmp_path / "out", "--scheduler", "tcp://127.0.0.1:9")
    assert result.exit_code == 2 and "cannot connect" in result.output


def test_real_maps_with_broken_ones_among_them(tmp_path):
    ros_maps = shared_path("datasets", "ros_maps")
    out = tmp_path / "out"
    inputs = [ros_maps / "nav2_testmap", ros_maps / "nav2_empty_room_brokenref",
              ros_maps / "turtlebot_ctrl_room"]
    result = subprocess.run([SEGMAP, "batch", *inputs, "-o", out, "-j", "2", "--images"],
                            capture_output=True, text=True)
    assert result.returncode == 1
    found = statuses(out)
    assert found["nav2_testmap/invalid_image"] == "failed"
    # The yaml names a missing image; the bare images beside it are maps of their own,
    # and all three would share one folder, so each keeps its suffix.
    assert found["nav2_empty_room_brokenref/empty_room_yaml"] == "failed"
    assert found["nav2_empty_room_brokenref/empty_room_png"] == "ok"
    assert found["nav2_empty_room_brokenref/empty_room_pgm"] == "ok"
    assert found["turtlebot_ctrl_room/ctrl_room"] == "ok"
    assert "turtlebot_ctrl_room/ctrl_room_pgm" not in found  # the yaml's own image
    # testmap.yaml names testmap.png, which is not segmented again; testmap.pgm is.
    assert {"nav2_testmap/testmap_yaml", "nav2_testmap/testmap_pgm"} <= set(found)
    assert "nav2_testmap/testmap_png" not in found
    assert result.stderr.count("segmap: error:") == sum(s == "failed" for s in found.values())


# -- the Makefile example ------------------------------------------------------------------
def pipelines_makefile():
    text = (REPO / "docs" / "pipelines.md").read_text()
    blocks = re.findall(r"```make\n(.*?)```", text, flags=re.S)
    assert blocks, "docs/pipelines.md has no ```make block"
    return blocks[0]


def test_the_makefile_example_segments_a_folder_with_make_j2(tmp_path):
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    (tmp_path / "Makefile").write_text(pipelines_makefile())
    write_map(tmp_path / "maps", name="lab", seed=1)
    write_map(tmp_path / "maps", name="hall", seed=2, doors=2)
    make = ["make", "-j2", f"SEGMAP={SEGMAP}"]
    first = subprocess.run(make, cwd=tmp_path, capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    for name in ("lab", "hall"):
        folder = tmp_path / "out" / name
        assert {"labels.png", "regions.png", "overlay.png", "segmentation.json"} <= \
            {path.name for path in folder.iterdir()}
    stamp = (tmp_path / "out" / "lab" / "segmentation.json").stat().st_mtime_ns
    again = subprocess.run(make, cwd=tmp_path, capture_output=True, text=True)
    assert again.returncode == 0 and "segmap" not in again.stdout
    assert (tmp_path / "out" / "lab" / "segmentation.json").stat().st_mtime_ns == stamp

    # A bad map fails make (segment exits 2); -k still builds the others.
    (tmp_path / "maps" / "broken.yaml").write_text("image: missing.pgm\n")
    touch(tmp_path / "maps" / "hall.pgm")
    broken = subprocess.run(make + ["-k"], cwd=tmp_path, capture_output=True, text=True)
    assert broken.returncode != 0 and "broken.yaml" in broken.stderr
    assert not (tmp_path / "out" / "broken").exists()
    assert (tmp_path / "out" / "hall" / "segmentation.json").stat().st_mtime_ns > stamp
