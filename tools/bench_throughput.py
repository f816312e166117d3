"""`make bench`: ``segmap segment`` over the ten benchmark maps against maoris-py (issue 13, item 3).

Both run over the ten plain maps of ``../shared/datasets/ipa_benchmark/maps``
in the same run, taking turns, best of ``--repeats``:

* segmap: one ``segmap segment MAP1 ... MAP10 --resolution 0.05
  --free-above 250 -c configs/default.yaml -o TMP`` command, process start
  included (this checkout's code first on the path);
* maoris-py: one Python process that calls ``maoris_py.maoris(image,
  folder)`` on each map, process start included. maoris-py reads an 8-bit
  grey image and segments its black area, so each map is first written with
  its free cells (grey > 250) black and every other cell white; that
  conversion is not timed.

Then, inside this process, per map: seconds of ``load_map``, ``segment()``
and writing all outputs (``write_segmentation``), best of ``--repeats``, and
the writing / ``segment()`` ratio. What the command costs beyond their sum is
process start, imports and loading the numba cache.

maoris-py is no dependency of segmap. Version 0.0.1 ships only a CPython 3.10
wheel whose extension does not link libpython, so this benchmark fetches
that wheel with pip into a folder of its own (``--maoris-dir``, default
``out/bench/maoris-py``), renames the extension for this interpreter and
puts the folder on the maoris process's path only. Where that fails (no
network, another platform) the comparison is skipped with a note.
"""

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT.parent / "shared" / "datasets" / "ipa_benchmark" / "maps"
CONFIG = ROOT / "configs" / "default.yaml"
MAORIS_DIR = ROOT / "out" / "bench" / "maoris-py"
MAORIS_REQUIREMENT = "maoris-py==0.0.1"
sys.path.insert(0, str(ROOT))

from bench_outputs import MAX_RUNS, TIMING_BUDGET  # noqa: E402

FREE_ABOVE = 250  # the benchmark's maps: free iff grey > 250
RESOLUTION = 0.05

# The targets of issue 13, item 3.
MAX_SECONDS_PER_MAP = 0.3
MIN_SPEED_UP = 6.0
MAX_WRITE_SHARE = 0.5

MAORIS_SCRIPT = """
import os, sys
import maoris_py
out = sys.argv[1]
for image in sys.argv[2:]:
    folder = os.path.join(out, os.path.splitext(os.path.basename(image))[0])
    os.makedirs(folder, exist_ok=True)
    maoris_py.maoris(image, folder)
"""


# ---------------------------------------------------------------------------
# maoris-py, on the side


def install_maoris(folder):
    """maoris-py in ``folder``, importable by this interpreter; returns None or why not."""
    folder = Path(folder)
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    package = folder / "maoris_py"
    if not list(package.glob(f"maoris_py{suffix}")):
        if not list(package.glob("maoris_py.*.so")):
            command = [sys.executable, "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                       "--no-deps", "--only-binary=:all:", "--python-version", "3.10",
                       "--timeout", "30", "--retries", "1",
                       "--upgrade", "--target", str(folder), MAORIS_REQUIREMENT]
            try:
                done = subprocess.run(command, capture_output=True, text=True, timeout=600)
            except subprocess.TimeoutExpired:
                return "pip did not finish within 600 s"
            if done.returncode != 0:
                tail = (done.stderr or done.stdout).strip().splitlines()
                return f"pip could not fetch {MAORIS_REQUIREMENT}: {tail[-1] if tail else done.returncode}"
        # The 3.10 extension does not link libpython, so it loads here once named for this Python.
        built = sorted(package.glob("maoris_py.*.so"))
        if not built:
            return f"the {MAORIS_REQUIREMENT} wheel has no extension module for this platform"
        built[0].rename(package / f"maoris_py{suffix}")
    check = subprocess.run([sys.executable, "-c", "import maoris_py; maoris_py.maoris"],
                           env=_env_with_path(folder), capture_output=True, text=True)
    if check.returncode != 0:
        tail = check.stderr.strip().splitlines()
        return f"maoris_py does not import under Python {sys.version.split()[0]}: {tail[-1] if tail else ''}"
    return None


def maoris_inputs(maps, folder):
    """Each map as maoris-py reads it: free cells black, every other cell white."""
    import numpy as np
    from PIL import Image

    inputs = []
    for path in maps:
        with Image.open(path) as image:
            grey = np.asarray(image.convert("L"))
        target = Path(folder) / f"{path.stem}.png"
        Image.fromarray(np.where(grey > FREE_ABOVE, 0, 255).astype(np.uint8)).save(target)
        inputs.append(target)
    return inputs


def _env_with_path(*folders):
    parts = [str(f) for f in folders] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])
    return {**os.environ, "PYTHONPATH": os.pathsep.join(parts)}


# ---------------------------------------------------------------------------
# The two commands


def segmap_command(maps, out):
    script = Path(sys.executable).with_name("segmap")
    start = [str(script)] if script.exists() else [sys.executable, "-m", "segmap.cli"]
    command = start + ["segment", *map(str, maps), "--resolution", str(RESOLUTION),
                       "--free-above", str(FREE_ABOVE), "-o", str(out)]
    if CONFIG.exists():
        command += ["-c", str(CONFIG)]
    return command


def timed(command, env, what):
    """Wall and CPU seconds of one process, start included, and its standard output."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True, cwd=ROOT)
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        tail = done.stderr.strip().splitlines()
        raise SystemExit(f"bench_throughput: {what} failed: {tail[-1] if tail else done.returncode}")
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return seconds, cpu, done.stdout


def command_split(stdout, out, maps):
    """What one ``segmap segment`` run spent per map: its own report and ``segmentation.json``.

    Returns
    -------
    dict or None
        ``per_map`` (seconds each map took inside the command: load, segment,
        write) and ``segment`` (seconds of ``segment()``, from the timings in
        ``segmentation.json``), both lists in map order; None where the
        command's report cannot be read.
    """
    per_map = [float(m) for m in re.findall(r" in ([0-9.]+) s -> ", stdout)]
    if len(per_map) != len(maps):
        return None
    segment_seconds = []
    for path in maps:
        record = json.loads((out / path.stem / "segmentation.json").read_text())
        if "total" not in record.get("timings", {}):
            return None
        segment_seconds.append(record["timings"]["total"])
    return {"per_map": per_map, "segment": segment_seconds}


def compare(maps, maoris_folder, repeats):
    """Best-of-``repeats`` runs of segmap's command and, if installed, of maoris-py's process.

    Returns
    -------
    dict
        ``segmap``: (wall seconds, CPU seconds, split of that run, see
        :func:`command_split`) of the fastest run; ``maoris-py``: (wall
        seconds, CPU seconds, None), where it ran.
    """
    segmap_env = _env_with_path(ROOT)
    samples = {"segmap": [], "maoris-py": []}
    with tempfile.TemporaryDirectory(prefix="segmap-bench-throughput-") as scratch:
        scratch = Path(scratch)
        inputs = maoris_inputs(maps, scratch) if maoris_folder else []
        maoris_command = [sys.executable, "-c", MAORIS_SCRIPT, str(scratch / "maoris")] + [
            str(p) for p in inputs]
        maoris_env = _env_with_path(maoris_folder) if maoris_folder else None
        # A first run of each is not counted: it fills the numba cache and the file cache.
        for run in range(repeats + 1):
            out = scratch / f"segmap-{run}"
            seconds, cpu, stdout = timed(segmap_command(maps, out), segmap_env, "segmap segment")
            written = [p for p in maps if (out / p.stem / "segmentation.json").exists()]
            if len(written) != len(maps):
                raise SystemExit(f"bench_throughput: segmap wrote {len(written)} of {len(maps)} maps")
            if run:
                samples["segmap"].append((seconds, cpu, command_split(stdout, out, maps)))
            if maoris_folder:
                seconds, cpu, _ = timed(maoris_command, maoris_env, "maoris-py")
                missing = [p.stem for p in inputs
                           if not (scratch / "maoris" / p.stem / "maoris.png").exists()]
                if missing:
                    raise SystemExit(f"bench_throughput: maoris-py wrote no maoris.png for {missing[0]}")
                if run:
                    samples["maoris-py"].append((seconds, cpu, None))
    return {name: min(runs, key=lambda run: run[0]) for name, runs in samples.items() if runs}


# ---------------------------------------------------------------------------
# segment() against writing, in this process


def stage_split(maps, repeats):
    """Per map: the least seconds of loading, ``segment()`` and writing all outputs.

    Each of at least ``repeats`` runs does all three; a map whose runs take
    less than ``TIMING_BUDGET`` seconds of ``segment()`` in all runs more.
    """
    from segmap.allocator import keep_freed_memory
    from segmap.api import segment
    from segmap.io import load_map
    from segmap.openmp import shorten_idle_spin
    from segmap.params import resolve_params
    from segmap.writers import write_segmentation

    # As the segmap command sets its process up, before this process's first kernel.
    keep_freed_memory()
    shorten_idle_spin()

    params = resolve_params(CONFIG if CONFIG.exists() else None)
    rows = []
    with tempfile.TemporaryDirectory(prefix="segmap-bench-writing-") as scratch:
        grid = load_map(maps[0], resolution=RESOLUTION, free_above=FREE_ABOVE)
        write_segmentation(segment(grid, params), Path(scratch) / "warm")
        for path in maps:
            load, seg, write = [], [], []
            run = 0
            # At least TIMING_BUDGET seconds of segment() runs, as bench_outputs times them.
            while run < repeats or (sum(seg) < TIMING_BUDGET and run < MAX_RUNS):
                clock = time.perf_counter()
                grid = load_map(path, resolution=RESOLUTION, free_above=FREE_ABOVE)
                load.append(time.perf_counter() - clock)
                clock = time.perf_counter()
                result = segment(grid, params)
                seg.append(time.perf_counter() - clock)
                clock = time.perf_counter()
                write_segmentation(result, Path(scratch) / f"{path.stem}-{run}")
                write.append(time.perf_counter() - clock)
                run += 1
            rows.append((path.stem, min(load), min(seg), min(write)))
    return rows


def startup_cost(path, repeats):
    """Best-of-``repeats`` wall seconds of a ``segmap segment`` command on one map, start included."""
    env = _env_with_path(ROOT)
    with tempfile.TemporaryDirectory(prefix="segmap-bench-start-") as scratch:
        runs = [timed(segmap_command([path], Path(scratch) / str(run)), env, "segmap segment")[0]
                for run in range(repeats + 1)]
    return min(runs[1:])


def _verdict(ok):
    return "PASS" if ok else "FAIL"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", type=Path, default=BENCHMARK, help="folder of the benchmark's map images")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each; the fastest counts")
    parser.add_argument("--maoris-dir", type=Path, default=MAORIS_DIR,
                        help="folder maoris-py is fetched into (never segmap's environment)")
    parser.add_argument("--no-maoris", action="store_true", help="time segmap only")
    args = parser.parse_args(argv)
    maps = sorted(args.maps.glob("*.png")) if args.maps.is_dir() else []
    if not maps:
        print(f"bench_throughput: skipped, no maps in {args.maps}")
        return 0

    maoris_folder = None
    if not args.no_maoris:
        problem = install_maoris(args.maoris_dir)
        if problem:
            print(f"maoris-py comparison skipped: {problem}")
        else:
            maoris_folder = args.maoris_dir
    best = compare(maps, maoris_folder, args.repeats)
    count = len(maps)
    print(f"\n`segmap segment` over the {count} maps of {args.maps.name}/ in one process, against maoris-py "
          f"in one process; best of {args.repeats}, taking turns, process start included")
    segmap_seconds, segmap_cpu, split = best["segmap"]
    segmap_per_map = segmap_seconds / count
    print(f"  segmap     {segmap_seconds:6.2f} s, {segmap_per_map:.3f} s per map (CPU {segmap_cpu:.2f} s)")
    if "maoris-py" in best:
        maoris_seconds, maoris_cpu, _ = best["maoris-py"]
        print(f"  maoris-py  {maoris_seconds:6.2f} s, {maoris_seconds / count:.3f} s per map "
              f"(CPU {maoris_cpu:.2f} s; its input written with free space black beforehand, not timed)")
        speed_up = maoris_seconds / segmap_seconds
        print(f"  segmap is {speed_up:.2f}x faster in wall time, {maoris_cpu / segmap_cpu:.2f}x in CPU time "
              f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    if split:
        print(f"  in that segmap run, segment() took {sum(split['segment']) / count:.3f} s per map "
              f"(segmentation.json's timings, one core each: maps this small are segmented two "
              f"at a time, see segmap.pipeline.segment_maps), so the per-map times overlap")

    rows = stage_split(maps, args.repeats)
    smallest, load, seg, write = min(rows, key=lambda row: row[2])
    one_map = startup_cost(next(p for p in maps if p.stem == smallest), args.repeats)
    warm = load + seg + write
    print(f"  process start, imports and the first use of every kernel (the numba cache): "
          f"{one_map - warm:.2f} s per command, {(one_map - warm) / count:.3f} s of each of the "
          f"{count} maps  [a one-map command on {smallest}: {one_map:.2f} s; the same work warm in "
          f"one process: {warm:.2f} s]")
    print(f"\nPer map in this process, best of {args.repeats} runs and at least {TIMING_BUDGET} s of "
          "segment() runs: load_map, segment(), writing all outputs")
    print(f"{'map':<18} {'load s':>8} {'segment s':>10} {'write s':>8} {'write/segment':>14}")
    for name, load, seg, write in rows:
        print(f"{name:<18} {load:>8.3f} {seg:>10.3f} {write:>8.3f} {write / seg:>14.2f}")
    loads, segs, writes = (statistics.mean(column) for column in list(zip(*rows))[1:])
    print(f"{'mean':<18} {loads:>8.3f} {segs:>10.3f} {writes:>8.3f} {writes / segs:>14.2f}")
    worst = max(rows, key=lambda row: row[3] / row[2])

    print("\nTargets (issue 13):")
    print(f"  {_verdict(segmap_per_map <= MAX_SECONDS_PER_MAP):<12} `segmap segment` over {count} maps "
          f"<= {MAX_SECONDS_PER_MAP} s per map  [{segmap_per_map:.3f} s]")
    if "maoris-py" in best:
        print(f"  {_verdict(speed_up >= MIN_SPEED_UP):<12} >= {MIN_SPEED_UP:g}x faster than maoris-py  "
              f"[{speed_up:.2f}x]")
    else:
        why = "not run (--no-maoris)" if args.no_maoris else "maoris-py unavailable"
        print(f"  {'NOT MEASURED':<12} >= {MIN_SPEED_UP:g}x faster than maoris-py  [{why}]")
    print(f"  {_verdict(worst[3] <= MAX_WRITE_SHARE * worst[2]):<12} every map's outputs written in "
          f"<= {MAX_WRITE_SHARE}x its segment() time  [worst {worst[0]} {worst[3] / worst[2]:.2f}x]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
