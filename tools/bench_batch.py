"""`make bench`: throughput of ``segmap batch`` and its overhead (issue 6's measures).

Over the shared benchmark maps (bare images, read with ``--resolution 0.05
--free-above 250``), a forced batch with each ``-j`` in turn, into a fresh
temporary folder:

* throughput: maps per second of wall time, and its ratio against ``-j 1``;
* overhead: wall time against the sum of the per-map times the summary
  reports (each map's task inside its worker). With N workers the ideal wall
  time is that sum / N; what is left is worker start-up, discovery, the
  resume checks, the reports and the idle tail when maps are unequal.

Numba's on-disk cache is warmed first (one map in this process), so the
first run does not pay for compiling the kernels.
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT.parent / "shared" / "datasets" / "ipa_benchmark" / "maps"
sys.path.insert(0, str(ROOT))

from segmap.batch import run_batch  # noqa: E402
from segmap.params import resolve_params  # noqa: E402
from segmap.pipeline import segment_map  # noqa: E402

LOAD_OPTIONS = {"resolution": 0.05, "free_above": 250}


def measure(maps_folder, jobs, params, repeats):
    """Best-of-``repeats`` wall time of a forced batch, with that run's per-map sum."""
    best = None
    for _ in range(repeats):
        with tempfile.TemporaryDirectory(prefix="segmap-bench-batch-") as out:
            start = time.perf_counter()
            result = run_batch([maps_folder], out, params, LOAD_OPTIONS, jobs=jobs, images=True,
                               force=True, include_timings=False)
            wall = time.perf_counter() - start
        if result.failed:
            failed = [row["input"] for row in result.rows if row["status"] == "failed"]
            raise SystemExit(f"bench_batch: maps failed: {', '.join(failed)}")
        per_map = sum(row["seconds"] for row in result.rows)
        if best is None or wall < best[0]:
            best = (wall, per_map, len(result.rows))
    return best


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", type=Path, default=BENCHMARK, help="folder of map images")
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeats", type=int, default=1, help="runs per -j; the fastest counts")
    args = parser.parse_args(argv)
    if not args.maps.is_dir():
        print(f"bench_batch: skipped, {args.maps} is absent")
        return 0
    params = resolve_params(ROOT / "configs" / "default.yaml")
    first = sorted(args.maps.glob("*.png"))[0]
    with tempfile.TemporaryDirectory(prefix="segmap-bench-warm-") as out:
        segment_map(first, Path(out) / "warm", params, LOAD_OPTIONS)

    rows = []
    for jobs in args.jobs:
        wall, per_map, count = measure(args.maps, jobs, params, args.repeats)
        rows.append((jobs, count, wall, per_map))
    base_rate = rows[0][1] / rows[0][2]
    print(f"segmap batch over {rows[0][1]} maps of {args.maps.name}/ (forced, no timings)")
    print(f"{'-j':>3} {'wall s':>8} {'maps/s':>8} {'speed-up':>9} {'sum per-map s':>14} "
          f"{'ideal s':>8} {'overhead s':>11} {'overhead %':>11}")
    for jobs, count, wall, per_map in rows:
        rate = count / wall
        ideal = per_map / jobs
        overhead = wall - ideal
        print(f"{jobs:>3} {wall:>8.2f} {rate:>8.3f} {rate / base_rate:>9.2f} {per_map:>14.2f} "
              f"{ideal:>8.2f} {overhead:>11.2f} {100 * overhead / wall:>10.1f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
