"""`make bench`: what writing the outputs costs (issue 13's items 3 and 6).

On the shared benchmark maps (bare images, ``--resolution 0.05
--free-above 250``):

* outputs: per map the warm ``segment()`` time, the time of all output files
  (``writers.render_outputs``) and its ratio (target: <= 0.5), with the
  share of each file, each time the least of at least ``--repeats`` runs
  and of :data:`TIMING_BUDGET` seconds of runs; then the same on the real deployments of
  ../shared/datasets/real_maps;
* ``segmap segment`` over the ten maps in one process, process start
  included: seconds per map (best of 3; target <= 0.3 s);
* libraries against hand-written code (issue 13, item 6): a hand-written
  replacement stays only where it saves at least a fifth of a typical map's
  run, the per-map seconds of the line above (a cost paid once per process
  counts a tenth to each of the ten maps; the one-map process is shown too).
  Measured here: the PNG images by Pillow against a plain numpy + zlib
  encoder (kept below for the comparison only), and what networkx costs a
  run (its import, in a fresh process, and the searches the planner makes
  with it).

Every figure is best-of-N in this run; compare ratios, not seconds across runs.
"""

import argparse
import io
import os
import statistics
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT.parent / "shared" / "datasets" / "ipa_benchmark" / "maps"
REAL_MAPS = ROOT.parent / "shared" / "datasets" / "real_maps"
CONFIG = ROOT / "configs" / "default.yaml"
sys.path.insert(0, str(ROOT))

from segmap import writers  # noqa: E402
from segmap.allocator import keep_freed_memory  # noqa: E402
from segmap.api import segment  # noqa: E402
from segmap.errors import SegmapError  # noqa: E402
from segmap.grid import UNKNOWN  # noqa: E402
from segmap.io import load_map  # noqa: E402
from segmap.openmp import shorten_idle_spin  # noqa: E402
from segmap.params import resolve_params  # noqa: E402

LOAD = {"resolution": 0.05, "free_above": 250}


#: Seconds of runs each timed quantity gets at least (``best_of``'s ``budget``): a 20 ms
#: map timed three times drew ratios of 0.42 to 0.61 from one run to the next, its
#: segment() alone 20 to 30 ms; the least of a third of a second of runs varies far less.
TIMING_BUDGET = 0.3
#: The most runs a budget asks for.
MAX_RUNS = 50


def best_of(repeats, func, budget=0.0):
    """The least wall time of ``func``'s calls and its last result.

    ``func`` is called ``repeats`` times, and more while the calls so far
    took less than ``budget`` seconds in all (at most :data:`MAX_RUNS`), so a
    short call is timed often enough for its least time to settle.
    """
    best, result, spent, runs = np.inf, None, 0.0, 0
    while runs < repeats or (spent < budget and runs < MAX_RUNS):
        start = time.perf_counter()
        result = func()
        took = time.perf_counter() - start
        best, spent, runs = min(best, took), spent + took, runs + 1
    return best, result


def file_times(segmentation):
    """Seconds of each output file, timed by wrapping the writers' encoders."""
    spent = {}

    def timed(name, func):
        def wrapper(*args, **kwargs):
            start = time.perf_counter()
            try:
                return func(*args, **kwargs)
            finally:
                spent[name] = spent.get(name, 0.0) + time.perf_counter() - start
        return wrapper

    saved = {name: getattr(writers, name) for name in
             ("labels_png", "table_png_bytes", "table_index", "overlay_index", "Planner",
              "graphml_bytes", "topological_graph", "geojson_bytes", "paths_json_bytes",
              "routing_npz_bytes", "segmentation_record")}
    groups = {"labels_png": "images", "table_png_bytes": "images", "table_index": "images",
              "overlay_index": "images", "Planner": "planner", "graphml_bytes": "graph",
              "topological_graph": "graph", "geojson_bytes": "geojson",
              "paths_json_bytes": "paths.json", "routing_npz_bytes": "routing.npz",
              "segmentation_record": "segmentation.json"}
    try:
        for name, func in saved.items():
            if name == "Planner":
                class Timed(func):
                    @classmethod
                    def from_segmentation(cls, seg, _f=func.from_segmentation):
                        return timed("planner", _f)(seg)
                setattr(writers, name, Timed)
            else:
                setattr(writers, name, timed(groups[name], func))
        start = time.perf_counter()
        writers.render_outputs(segmentation, include_timings=False)
        total = time.perf_counter() - start
    finally:
        for name, func in saved.items():
            setattr(writers, name, func)
    return total, spent


def least_file_times(segmentation, repeats):
    """:func:`file_times` of the fastest of the runs :func:`best_of` makes (at least ``repeats``
    and :data:`TIMING_BUDGET` seconds of them)."""
    fastest = [np.inf, None]

    def run():
        total, spent = file_times(segmentation)
        if total < fastest[0]:
            fastest[:] = total, spent

    best_of(repeats, run, TIMING_BUDGET)
    return tuple(fastest)


# -- a hand-written PNG encoder, for the comparison only ---------------------------------
_PNG_COLOUR_TYPES = {1: 0, 3: 2}


def _chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(
        ">I", zlib.crc32(data, zlib.crc32(kind)) & 0xFFFFFFFF)


def handwritten_png(array):
    """PNG of a grey (uint8/uint16) or RGB image: every row "Up"-filtered, deflate level 1."""
    channels = 1 if array.ndim == 2 else array.shape[2]
    height, width = array.shape[:2]
    rows = np.ascontiguousarray(array, dtype=array.dtype.newbyteorder(">")).view(np.uint8)
    rows = rows.reshape(height, -1)
    filtered = np.empty((height, rows.shape[1] + 1), dtype=np.uint8)
    filtered[:, 0] = 2
    filtered[:1, 1:] = rows[:1]
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])
    header = struct.pack(">IIBBBBB", width, height, 8 * array.dtype.itemsize,
                         _PNG_COLOUR_TYPES[channels], 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", header)
            + _chunk(b"IDAT", zlib.compress(filtered, 1)) + _chunk(b"IEND", b""))


def images_of(segmentation):
    """The three images as the writers encode them (a label image and two (index, colour table)
    pairs) and as the pixel arrays they decode to."""
    grid = segmentation.grid
    labels = segmentation.labels_in_image_frame()
    cells = grid.uncrop(grid.cells, fill=UNKNOWN)
    centres = [(r.row + grid.offset[0], r.col + grid.offset[1]) for r in segmentation.regions]
    n = int(labels.max()) if labels.size else 0
    tables = [(writers.table_index(labels, cells), writers.regions_table(n)),
              (writers.overlay_index(labels, cells, centres), writers.overlay_table(n))]
    arrays = [np.ascontiguousarray(labels, dtype=np.uint16)] + [np.take(table, index, axis=0)
                                                                for index, table in tables]
    return labels, tables, arrays


def png_comparison(segmentations, repeats):
    """Per map seconds of the three images' encoding, Pillow and hand-written, and their sizes.

    Pillow encodes them as the writers do (the colour images as palette PNGs
    where their colours fit); the hand-written encoder the pixels they decode to.
    """
    from PIL import Image

    rows = []
    for name, segmentation in segmentations:
        labels, tables, arrays = images_of(segmentation)
        pillow, encoded = best_of(repeats, lambda: [writers.labels_png(labels)] + [
            writers.table_png_bytes(index, table) for index, table in tables])
        hand, mine = best_of(repeats, lambda: [handwritten_png(a) for a in arrays])
        for array, data, ours in zip(arrays, mine, encoded):
            for png in (data, ours):
                with Image.open(io.BytesIO(png)) as image:
                    pixels = np.asarray(image if image.mode.startswith("I") else image.convert(
                        "RGB" if array.ndim == 3 else image.mode))
                    assert np.array_equal(pixels, array)
        rows.append((name, pillow, hand, sum(map(len, encoded)), sum(map(len, mine))))
    return rows


def networkx_import_seconds(repeats=5):
    """Seconds ``import networkx`` adds to a process that has numpy and scipy loaded."""
    code = ("import time, numpy, scipy.ndimage; t = time.perf_counter(); import networkx; "
            "print(time.perf_counter() - t)")
    samples = []
    for _ in range(repeats):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True)
        samples.append(float(out.stdout.strip()))
    return min(samples)


def networkx_search_seconds(segmentation, repeats):
    """Seconds of the planner's networkx work on a map: the basin graph and the edge searches."""
    from segmap.paths import Planner

    def run():
        planner = Planner.from_segmentation(segmentation)
        start = time.perf_counter()
        planner._basin_graph()
        for crossing in planner.region_crossings():
            planner._walk_from_centre(crossing["a"], crossing["basin_a"])
            planner._walk_from_centre(crossing["b"], crossing["basin_b"])
        return time.perf_counter() - start

    return min(run() for _ in range(repeats))


def cli_seconds_per_map(paths, repeats=3):
    """Seconds per map of one `segmap segment` process over ``paths``, best of ``repeats``."""
    segmap = Path(sys.executable).with_name("segmap")
    with tempfile.TemporaryDirectory(prefix="segmap-bench-outputs-") as out:
        command = [str(segmap), "segment", *map(str, paths), "--resolution", "0.05",
                   "--free-above", "250", "-o", out, "--no-timings"]
        if CONFIG.exists():
            command += ["-c", str(CONFIG)]
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        subprocess.run(command, check=True, capture_output=True, env=env)  # warm the caches
        best = np.inf
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True, env=env)
            best = min(best, time.perf_counter() - start)
    return best / len(paths)


def benchmark_run(tool, description):
    """A timing tool's set-up over the shared benchmark maps, as a segmap process has it.

    Parses ``--repeats``, keeps freed memory and shortens OpenMP's idle spin as the
    ``segmap`` command does, and runs one map and its outputs, so every kernel is
    compiled or loaded before timing.

    Returns
    -------
    (args, paths, params), or None (having said so) when ../shared is absent.
    """
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    keep_freed_memory()
    shorten_idle_spin()
    paths = sorted(BENCHMARK.glob("*.png")) if BENCHMARK.is_dir() else []
    if not paths:
        print(f"{tool}: no benchmark maps (../shared absent); nothing measured")
        return None
    params = resolve_params(CONFIG if CONFIG.exists() else None)
    writers.render_outputs(segment(load_map(paths[0], **LOAD), params), include_timings=False)
    return args, paths, params


def main():
    setup = benchmark_run("bench_outputs", __doc__.splitlines()[0])
    if setup is None:
        return
    args, paths, params = setup

    print(f"Outputs against segment(), warm, best of {args.repeats} runs and at least "
          f"{TIMING_BUDGET} s of runs")
    parts = ("images", "planner", "graph", "geojson", "paths.json", "routing.npz")
    print(f"{'map':<18} {'segment':>8} {'outputs':>8} {'ratio':>6} | "
          + " ".join(f"{p:>11}" for p in parts))
    segmentations, ratios, seg_total, out_total = [], [], 0.0, 0.0
    for path in paths:
        grid = load_map(path, **LOAD)
        seg_time, segmentation = best_of(args.repeats, lambda: segment(grid, params),
                                         TIMING_BUDGET)
        out_time, spent = least_file_times(segmentation, args.repeats)
        segmentations.append((path.stem, segmentation))
        ratios.append(out_time / seg_time)
        seg_total += seg_time
        out_total += out_time
        print(f"{path.stem:<18} {seg_time:>8.3f} {out_time:>8.3f} {out_time / seg_time:>6.2f} | "
              + " ".join(f"{spent.get(p, 0.0):>11.3f}" for p in parts))
    print(f"all outputs / segment(): {out_total / seg_total:.2f} over the maps, "
          f"median {statistics.median(ratios):.2f}, worst {max(ratios):.2f} (target <= 0.5)")
    real = sorted(REAL_MAPS.glob("*/*.yaml")) if REAL_MAPS.is_dir() else []
    if real:
        print(f"\nThe same on the real deployments ({REAL_MAPS.name}/, their own map.yaml)")
        for path in real:
            try:
                grid = load_map(path)
            except SegmapError as error:
                print(f"  {path.parent.name}: not measured ({error})")
                continue
            segment(grid, params)  # the first run of a large map pays for its memory
            seg_time, segmentation = best_of(args.repeats, lambda: segment(grid, params),
                                             TIMING_BUDGET)
            out_time, spent = least_file_times(segmentation, args.repeats)
            print(f"{path.parent.name[:18]:<18} {seg_time:>8.3f} {out_time:>8.3f} "
                  f"{out_time / seg_time:>6.2f} | "
                  + " ".join(f"{spent.get(p, 0.0):>11.3f}" for p in parts))

    per_map = cli_seconds_per_map(paths)
    print(f"\n`segmap segment` over the {len(paths)} maps in one process: {per_map:.3f} s per map, "
          "process start included (target <= 0.3 s)")

    fifth = per_map / 5
    print(f"\nLibraries against hand-written code: a replacement pays when it saves at least a "
          f"fifth of a typical map's run, {fifth * 1000:.0f} ms")
    rows = png_comparison(segmentations, args.repeats)
    pillow = statistics.median(r[1] for r in rows)
    hand = statistics.median(r[2] for r in rows)
    print(f"  PNG images (three per map): Pillow {pillow * 1000:.1f} ms, hand-written numpy + zlib "
          f"{hand * 1000:.1f} ms (medians); saves {(pillow - hand) * 1000:.1f} ms, "
          f"{(pillow - hand) / per_map:.0%} of a run -> "
          f"{'hand-written pays' if pillow - hand >= fifth else 'Pillow'}; sizes "
          f"{sum(r[3] for r in rows) // len(rows) // 1024} kB vs "
          f"{sum(r[4] for r in rows) // len(rows) // 1024} kB per map")
    imported = networkx_import_seconds()
    searches = statistics.median(networkx_search_seconds(s, args.repeats) for _, s in segmentations)
    single = cli_seconds_per_map(paths[len(paths) // 2:len(paths) // 2 + 1])
    per_map_cost = imported / len(paths)
    print(f"  networkx: import {imported * 1000:.0f} ms once per process, basin graph and searches "
          f"{searches * 1000:.1f} ms per map (median). A hand-written graph and Dijkstra save at "
          f"most the import: {per_map_cost * 1000:.0f} ms per map over {len(paths)} maps in one "
          f"process ({per_map_cost / per_map:.0%} of a map's run), {imported * 1000:.0f} ms of a "
          f"one-map process ({single:.2f} s, {imported / single:.0%}) -> "
          f"{'hand-written pays' if per_map_cost >= fifth else 'networkx'}")

if __name__ == "__main__":
    main()
