"""`make bench`: how good and how fast the routes are (issue 4's measures).

On the shared benchmark maps, for random start/goal pairs of free cells that
a region reaches (fixed seed), with each route cost:

* length ratio: route length / shortest free-space path length (8-neighbour
  A* at full resolution, pulled taut; target: median <= 1.3);
* clearance ratio: route minimum clearance / the best achievable minimum
  clearance between the two cells, the max-min bottleneck over all free
  paths (target: median >= 0.9);
* query time: one route, the segmentation loaded and the planner built
  (target: median <= 10 ms).

The planner is built once per map, as ``segmap path --segmentation`` does.
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT.parent / "shared" / "datasets" / "ipa_benchmark" / "maps"
CONFIG = ROOT / "configs" / "default.yaml"
sys.path.insert(0, str(ROOT))

from segmap.api import segment  # noqa: E402
from segmap.io import load_map  # noqa: E402
from segmap.kernels.paths import bottleneck_clearances, shortest_cell_path, string_pull  # noqa: E402
from segmap.params import resolve_params  # noqa: E402
from segmap.paths import COSTS, Planner  # noqa: E402


def shortest_free_length(planner, start, goal):
    """Length (cells) of the shortest 8-neighbour free path between two cells, pulled taut."""
    height, width = planner.grid.shape
    window = np.array([0, 0, height, width], dtype=np.int64)
    cells = shortest_cell_path(planner.passable, np.array([start]), np.array([goal]), window)
    if cells.size == 0:
        return np.nan
    rows, cols = np.divmod(cells, width)
    rows, cols = rows.astype(np.float64), cols.astype(np.float64)
    keep = string_pull(planner.passable, planner.distance_m, rows, cols)
    return float(np.hypot(np.diff(rows[keep]), np.diff(cols[keep])).sum())


def random_pairs(planner, count, rng):
    """``count`` pairs of reachable free cells that a route can join."""
    reachable = np.flatnonzero(planner.descent_basin >= 0)
    starts, goals = [], []
    attempts = 0
    while len(starts) < count and attempts < 50 * count:
        attempts += 1
        a, b = rng.choice(reachable, 2)
        basin_a, basin_b = int(planner.descent_basin[a]), int(planner.descent_basin[b])
        if a == b or planner.basin_route(basin_a, basin_b) is None:
            continue
        starts.append(a)
        goals.append(b)
    return np.array(starts, dtype=np.int64), np.array(goals, dtype=np.int64)


def measure_map(path, params, pairs, rng):
    grid = load_map(path, free_above=250)
    planner = Planner.from_segmentation(segment(grid, params))
    starts, goals = random_pairs(planner, pairs, rng)
    width = grid.shape[1]
    best_clearance = bottleneck_clearances(planner.passable, planner.distance_m, starts, goals)
    # Pairs whose bottleneck is a passage on the way, not the clearance of an
    # end: the ratio says most about the route there.
    ends = np.minimum(planner.distance_m.ravel()[starts], planner.distance_m.ravel()[goals])
    inner = best_clearance < ends
    shortest = np.array([shortest_free_length(planner, a, b) for a, b in zip(starts, goals)])
    rows = {}
    for cost in COSTS:
        length_ratio, clearance_ratio, times = [], [], []
        for k, (a, b) in enumerate(zip(starts, goals)):
            start = grid.cell_to_world(*divmod(int(a), width))
            goal = grid.cell_to_world(*divmod(int(b), width))
            clock = time.perf_counter()
            route = planner.route(start, goal, cost=cost)
            times.append(time.perf_counter() - clock)
            length_ratio.append(route.length_m / grid.resolution / shortest[k])
            clearance_ratio.append(route.min_clearance_m / best_clearance[k])
        clearance_ratio = np.array(clearance_ratio)
        rows[cost] = (np.array(length_ratio), clearance_ratio, np.array(times),
                      clearance_ratio[inner])
    return rows, len(starts)


def _median(values):
    return statistics.median(values) if len(values) else float("nan")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=30, help="start/goal pairs per map")
    parser.add_argument("--seed", type=int, default=4)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a parameter of the preset")
    parser.add_argument("maps", nargs="*", type=Path, help="maps (default: the shared benchmark)")
    args = parser.parse_args()
    maps = args.maps or (sorted(BENCHMARK.glob("*.png")) if BENCHMARK.is_dir() else [])
    if not maps:
        print("bench_paths: no benchmark maps (../shared absent); nothing measured")
        return
    params = resolve_params(CONFIG if CONFIG.exists() else None, args.set)
    rng = np.random.default_rng(args.seed)
    # Compile the kernels outside the measured queries.
    measure_map(maps[0], params, 2, np.random.default_rng(0))
    totals = {cost: ([], [], [], []) for cost in COSTS}
    header = f"{'map':<20} {'pairs':>5}" + "".join(
        f" | {cost + ' len':>12} {'clear':>6} {'inner':>6} {'ms':>6}" for cost in COSTS)
    print("routes: median length / shortest, min clearance / best achievable (all pairs, and")
    print("'inner': pairs whose bottleneck is a passage, not an end's clearance), query ms")
    print(header)
    print("-" * len(header))
    for path in maps:
        rows, n = measure_map(path, params, args.pairs, rng)
        line = f"{path.stem:<20} {n:>5}"
        for cost in COSTS:
            length, clearance, times, inner = rows[cost]
            for total, values in zip(totals[cost], (length, clearance, times, inner)):
                total.extend(values.tolist())
            line += (f" | {np.median(length):>12.3f} {np.median(clearance):>6.3f}"
                     f" {_median(inner):>6.3f} {1000 * np.median(times):>6.2f}")
        print(line)
    print("-" * len(header))
    line = f"{'all maps':<20} {len(totals[COSTS[0]][0]):>5}"
    for cost in COSTS:
        length, clearance, times, inner = totals[cost]
        line += (f" | {statistics.median(length):>12.3f} {statistics.median(clearance):>6.3f}"
                 f" {_median(inner):>6.3f} {1000 * statistics.median(times):>6.2f}")
    print(line)
    print(f"inner pairs: {len(totals[COSTS[0]][3])}")
    print("targets: length <= 1.3, clearance >= 0.9, query <= 10 ms (medians)")


if __name__ == "__main__":
    main()
