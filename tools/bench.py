"""`make bench`: speed figures of the segmentation (issue 3's targets).

Prints, for the shared benchmark maps, per-stage warm times and the cold time
of a first run that compiles; for a synthetic 5000 x 5000 map at 0.02 m the
warm time and peak memory; the mean-shift stage on 1 and 2 threads and the
ratio; and a warm `segmap segment` run with process start. Figures are
measured in this run only and compared as ratios where the machine's noise
matters.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT.parent / "shared" / "datasets" / "ipa_benchmark" / "maps"
sys.path.insert(0, str(ROOT))

from segmap.allocator import keep_freed_memory  # noqa: E402
from segmap.api import segment  # noqa: E402
from segmap.grid import FREE, OCCUPIED, OccupancyGrid  # noqa: E402
from segmap.io import load_map  # noqa: E402
from segmap.openmp import shorten_idle_spin  # noqa: E402
from segmap.params import resolve_params  # noqa: E402

CONFIG = ROOT / "configs" / "default.yaml"


def lattice_map(size=5000, resolution=0.02, room=250, wall=5, door=50, seed=0):
    """A synthetic building: a lattice of rooms with a door in every wall, plus salt noise."""
    cells = np.full((size, size), FREE, dtype=np.uint8)
    for k in range(0, size, room):
        cells[k:k + wall, :] = OCCUPIED
        cells[:, k:k + wall] = OCCUPIED
    cells[-wall:, :] = OCCUPIED
    cells[:, -wall:] = OCCUPIED
    for k in range(0, size - room, room):
        for j in range(0, size, room):
            mid = j + room // 2
            cells[k + room:k + room + wall, mid - door // 2:mid + door // 2] = FREE
            cells[mid - door // 2:mid + door // 2, k + room:k + room + wall] = FREE
    rng = np.random.default_rng(seed)
    noise = rng.random((size, size)) < 0.001
    cells[noise] = OCCUPIED
    return OccupancyGrid(cells, resolution, (0.0, 0.0, 0.0), source="lattice")


def params():
    return resolve_params(CONFIG if CONFIG.exists() else None)


def benchmark_maps():
    return sorted(BENCHMARK.glob("*.png")) if BENCHMARK.is_dir() else []


def warm_stage_times(paths, repeats=3):
    rows = []
    p = params()
    for path in paths:
        grid = load_map(path, resolution=0.05, free_above=250)
        segment(grid, p)  # compile or load the cache
        runs = [segment(grid, p).timings for _ in range(repeats)]
        best = min(runs, key=lambda t: t["total"])
        rows.append((path.stem, grid.shape, best))
    return rows


def cold_time(path):
    """Seconds of a first segmentation in a fresh process with an empty numba cache."""
    with tempfile.TemporaryDirectory() as cache:
        code = ("import time,sys; t=time.perf_counter();"
                "from segmap.io import load_map; from segmap.api import segment;"
                "from segmap.params import resolve_params;"
                f"g=load_map({str(path)!r}, resolution=0.05, free_above=250);"
                f"segment(g, resolve_params({str(CONFIG)!r} if {CONFIG.exists()} else None));"
                "print(time.perf_counter()-t)")
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True, cwd=ROOT)
        return float(out.stdout.strip().splitlines()[-1])


def big_map_run():
    """Warm time and peak memory of the 5000 x 5000 map, in a process of its own."""
    code = ("import resource, time, sys; sys.path.insert(0, 'tools');"
            "from segmap.allocator import keep_freed_memory; keep_freed_memory();"
            "from segmap.openmp import shorten_idle_spin; shorten_idle_spin();"
            "from bench import lattice_map, params; from segmap.api import segment;"
            "g = lattice_map(); p = params(); segment(g.__class__(g.cells[:600, :600], g.resolution), p);"
            "t = time.perf_counter(); s = segment(g, p); total = time.perf_counter() - t;"
            "import json; print(json.dumps({'total': total, 'timings': s.timings, 'regions': s.n_regions,"
            "'peak_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def thread_ratio(grid, repeats=7):
    """Mean-shift stage seconds with 1 and with 2 threads, best of ``repeats``.

    The two thread counts take turns, so a slow spell of the machine falls on
    both rather than on one of them.
    """
    import numba

    from segmap.clearance import build_working_grid
    from segmap.meanshift import run_mean_shift

    p = params()
    working = build_working_grid(grid, p)
    samples = {1: [], 2: []}
    run_mean_shift(working, p)
    for _ in range(repeats):
        for threads in samples:
            numba.set_num_threads(threads)
            t = time.perf_counter()
            run_mean_shift(working, p)
            samples[threads].append(time.perf_counter() - t)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return {threads: min(times) for threads, times in samples.items()}


def cli_warm_run(path, repeats=5):
    """Seconds of a warm `segmap segment` run with process start, best of ``repeats``.

    A first run warms the numba cache. Best of five rather than three: on a
    shared two-core machine single runs vary by 0.3 s and more.
    """
    with tempfile.TemporaryDirectory() as out:
        command = [str(Path(sys.executable).with_name("segmap")), "segment", str(path),
                   "--resolution", "0.05", "--free-above", "250", "-o", out]
        if CONFIG.exists():
            command += ["-c", str(CONFIG)]
        subprocess.run(command, check=True, capture_output=True)
        samples = []
        for _ in range(repeats):
            t = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True)
            samples.append(time.perf_counter() - t)
        return min(samples)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the 5000 x 5000 map")
    args = parser.parse_args()
    keep_freed_memory()  # as in a segmap process
    shorten_idle_spin()
    paths = benchmark_maps()
    print(f"threads available: {os.cpu_count()}; config: {CONFIG.name if CONFIG.exists() else 'defaults'}")
    if paths:
        print("\nBenchmark maps, warm (best of 3), seconds per stage")
        rows = warm_stage_times(paths)
        stages = list(rows[0][2])
        print(f"{'map':<18} {'size':>10} " + " ".join(f"{s:>10}" for s in stages))
        for name, shape, timings in rows:
            print(f"{name:<18} {shape[0]:>4}x{shape[1]:<5} " + " ".join(f"{timings[s]:>10.3f}" for s in stages))
        totals = [t["total"] for _, _, t in rows]
        print(f"median warm end-to-end: {statistics.median(totals):.3f} s (target <= 0.3 s)")
        print(f"cold first run (compiling, fresh cache), {paths[0].stem}: {cold_time(paths[0]):.2f} s")
        print(f"warm `segmap segment` with process start, {paths[0].stem}: {cli_warm_run(paths[0]):.2f} s "
              "(best of 5; target <= 1.5 s)")
        grid = load_map(max(paths, key=lambda p: p.stat().st_size), resolution=0.05, free_above=250)
        times = thread_ratio(grid)
        print(f"mean-shift stage on a benchmark map: 1 thread {times[1]:.3f} s, 2 threads {times[2]:.3f} s, "
              f"speed-up {times[1] / times[2]:.2f}x")
    else:
        print("(../shared/datasets/ipa_benchmark is absent: benchmark maps skipped)")
    if not args.quick:
        big = big_map_run()
        print(f"\n5000 x 5000 map at 0.02 m: {big['total']:.2f} s warm (target <= 10 s), "
              f"peak memory {big['peak_mb']:.0f} MB (target <= 3000 MB), {big['regions']} regions")
        print("  stages: " + ", ".join(f"{k} {v:.2f}" for k, v in big["timings"].items()))
        times = thread_ratio(lattice_map())
        print(f"  mean-shift stage: 1 thread {times[1]:.3f} s, 2 threads {times[2]:.3f} s, "
              f"speed-up {times[1] / times[2]:.2f}x (target >= 1.7x)")


if __name__ == "__main__":
    main()
