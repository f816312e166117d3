"""`segment_maps`: maps side by side on the cores give the outputs of one map at a time."""

import threading
import time

import numba
import numpy as np
import pytest

from segmap.errors import SegmapError
from segmap.params import Params
from segmap.threads import kernels_run_side_by_side
from segmap.pipeline import (SHARED_CORE_CELLS, CoreBudget, segment_map,
                             segment_maps)

from conftest import REPO

SAMPLES = [REPO / "maps" / name for name in ("office.yaml", "rubble.yaml", "office_cluttered.yaml",
                                             "office_rotated.yaml")]


def _files(folder):
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_side_by_side_gives_the_outputs_of_one_map_at_a_time(tmp_path):
    if numba.get_num_threads() < 2 or not kernels_run_side_by_side():
        pytest.skip("maps run side by side only on two or more cores with a thread-safe numba layer")
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: nowhere.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                   "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    maps = [SAMPLES[0], bad, *SAMPLES[1:]]
    jobs = [(path, tmp_path / "together" / path.stem) for path in maps]
    results = list(segment_maps(jobs, Params(), include_timings=False))
    # In the order of the jobs, whichever map finished first; the bad map reported in its place.
    assert [(r[0], r[1]) for r in results] == jobs
    assert isinstance(results[1][2], SegmapError) and "bad.yaml" in str(results[1][2])
    assert not (tmp_path / "together" / "bad").exists()
    for path in SAMPLES:
        alone = tmp_path / "alone" / path.stem
        summary = segment_map(path, alone, Params(), include_timings=False)
        together = tmp_path / "together" / path.stem
        assert _files(together) == _files(alone), path.name
        assert next(r[2] for r in results if r[0] == path)["regions"] == summary["regions"]


def test_core_budget_gives_a_large_map_every_core_and_serves_in_turn():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba may use one thread here")
    budget = CoreBudget(2)
    granted, threads_seen = [], {}
    small_held = threading.Event()
    release_small = threading.Event()

    def small(name, hold=None):
        with budget.for_map(SHARED_CORE_CELLS):
            granted.append(name)
            threads_seen[name] = numba.get_num_threads()
            if hold is not None:
                small_held.set()
                hold.wait(5)

    def large(name):
        with budget.for_map(SHARED_CORE_CELLS + 1):
            granted.append(name)
            threads_seen[name] = numba.get_num_threads()

    first = threading.Thread(target=small, args=("small 1", release_small))
    first.start()
    assert small_held.wait(5)
    waiting_large = threading.Thread(target=large, args=("large",))
    waiting_large.start()
    time.sleep(0.05)  # the large map asks before the next small one
    later_small = threading.Thread(target=small, args=("small 2",))
    later_small.start()
    time.sleep(0.05)
    # One core is free, but the large map asked first: the small map after it waits its turn.
    assert granted == ["small 1"]
    release_small.set()
    for thread in (first, waiting_large, later_small):
        thread.join(5)
    assert granted == ["small 1", "large", "small 2"]
    assert threads_seen == {"small 1": 1, "large": 2, "small 2": 1}


def test_a_yaml_naming_an_unusable_image_path_is_reported_in_its_place(tmp_path):
    # Sizing the maps to order them must not stumble where the loader gives a clean error.
    bad = tmp_path / "long.yaml"  # a name too long for the file system: stat raises
    bad.write_text(f"image: {'a' * 5000}.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                   "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    jobs = [(bad, tmp_path / "long"), (SAMPLES[0], tmp_path / "office")]
    results = list(segment_maps(jobs, Params(), include_timings=False))
    assert isinstance(results[0][2], SegmapError) and "long.yaml" in str(results[0][2])
    assert results[1][2]["regions"] > 0


def test_core_budget_sizes_a_map_by_the_part_segment_works_on(tmp_path):
    # A small office on a 9 Mpx unknown canvas takes one core, not all.
    from PIL import Image

    from segmap.grid import FREE, OCCUPIED, UNKNOWN
    from synthetic import office

    canvas = np.full((3000, 3000), UNKNOWN, dtype=np.uint8)
    room = office().cells
    canvas[1000:1000 + room.shape[0], 1200:1200 + room.shape[1]] = room
    assert canvas.size > SHARED_CORE_CELLS
    grey = np.select([canvas == FREE, canvas == OCCUPIED], [254, 0], 205).astype(np.uint8)
    Image.fromarray(grey).save(tmp_path / "canvas.pgm")
    (tmp_path / "canvas.yaml").write_text("image: canvas.pgm\nresolution: 0.05\n"
                                          "origin: [0, 0, 0]\nnegate: 0\n"
                                          "occupied_thresh: 0.65\nfree_thresh: 0.196\n")

    class Recording(CoreBudget):
        asked = []

        def for_map(self, cells):
            self.asked.append(cells)
            return super().for_map(cells)

    segment_map(tmp_path / "canvas.yaml", tmp_path / "out", Params(), include_timings=False,
                cores=Recording(2))
    assert len(Recording.asked) == 1 and Recording.asked[0] < room.size * 1.1
