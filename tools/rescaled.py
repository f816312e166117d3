"""`make rescaled`: the benchmark's maps at other resolutions, scored like the benchmark.

The benchmark's maps are all 0.05 m a cell, and so were the maps the defaults were
chosen on; real maps come at 0.025 m, 0.1 m and in between, and every parameter is
in metres so that the same preset serves them. Each map of the shared benchmark
half is segmented at

* a coarser grid: each ``k`` x ``k`` block of cells one cell, occupied where any
  of its cells is (a scan at that resolution marks a cell that a wall passes
  through), at ``k`` times 0.05 m;
* a finer grid: each cell ``k`` x ``k`` cells, at 0.05 / ``k`` m;

and the labels are taken back to the benchmark's own grid (each coarse cell's
label to its block; each fine block's first cell) and scored with
segmap.evaluation against the untouched ground truth: Bormann R / P and MAORIS
MCC, as `make eval` scores them.

A coarse grid loses the free cells of every block a wall passes through, so no
segmentation of it reaches R 100: the table's ceiling row scores the ground
truth's own rooms cut to the coarse grid's free cells, so what lies between
it and segmap's row is segmap's. Nothing here enters the benchmark figures; the
table says how much of them holds on a map drawn at another resolution.
"""

import argparse
import os
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT.parent / "shared" / "datasets" / "ipa_benchmark"
sys.path.insert(0, str(ROOT))

from segmap.api import segment  # noqa: E402
from segmap.evaluation import (evaluate_pair, ground_truth_rooms, read_ground_truth,  # noqa: E402
                               read_grey)
from segmap.grid import FREE, OCCUPIED, OccupancyGrid  # noqa: E402
from segmap.params import resolve_params  # noqa: E402

RESOLUTION = 0.05
FREE_ABOVE = 250  # the benchmark's maps: free iff grey > 250
#: Benchmark cells per new cell along each axis: 2 is a 0.1 m grid, 0.5 a 0.025 m one.
SCALES = (1.0, 2.0, 0.5)


def rescaled_free(free, scale):
    """The free cells of a map drawn at ``scale`` times its cell size (an integer or its
    inverse): coarser, a block is free only where all its cells are; finer, each cell is
    split into equal cells."""
    if scale == 1:
        return free
    if scale > 1:
        k = int(round(scale))
        height, width = -(-free.shape[0] // k), -(-free.shape[1] // k)
        padded = np.zeros((height * k, width * k), dtype=bool)
        padded[:free.shape[0], :free.shape[1]] = free
        return padded.reshape(height, k, width, k).all(axis=(1, 3))
    k = int(round(1 / scale))
    return np.repeat(np.repeat(free, k, axis=0), k, axis=1)


def labels_back(labels, scale, shape):
    """Labels of a rescaled grid on the original grid of ``shape``."""
    if scale == 1:
        return labels
    if scale > 1:
        k = int(round(scale))
        return np.repeat(np.repeat(labels, k, axis=0), k, axis=1)[:shape[0], :shape[1]]
    k = int(round(1 / scale))
    return labels[::k, ::k]


def score_one(job):
    """R, P, MCC and region count of one map at one scale, and the ceiling's R, P, MCC."""
    map_path, gt_path, scale, config = job
    free = read_grey(map_path) > FREE_ABOVE
    cells = np.where(rescaled_free(free, scale), FREE, OCCUPIED).astype(np.uint8)
    result = segment(OccupancyGrid(cells, RESOLUTION * scale), resolve_params(config))
    truth = read_ground_truth(gt_path)
    metrics = evaluate_pair(labels_back(result.labels, scale, free.shape), truth)
    # The ground truth's own rooms on the cells the rescaled grid keeps free.
    kept = labels_back(rescaled_free(free, scale), scale, free.shape)
    ceiling = evaluate_pair(np.where(kept, ground_truth_rooms(truth), 0), truth)
    keys = ("bormann_recall", "bormann_precision", "maoris_mcc")
    return (Path(map_path).stem, scale, *(metrics[key] for key in keys), result.n_regions,
            *(ceiling[key] for key in keys))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "configs" / "default.yaml"))
    parser.add_argument("--variant", default="maps", help="maps, maps_furnished or maps_trashbins")
    parser.add_argument("--scales", type=float, nargs="+", default=list(SCALES),
                        help="benchmark cells per new cell: 2 is 0.1 m, 0.5 is 0.025 m")
    parser.add_argument("--per-map", action="store_true", help="a row per map and scale too")
    args = parser.parse_args(argv)
    for scale in args.scales:
        whole = scale if scale >= 1 else 1 / scale
        if scale <= 0 or abs(whole - round(whole)) > 1e-9:
            parser.error(f"scale {scale:g}: an integer or the inverse of one")
    folder = BENCHMARK / args.variant
    if not folder.is_dir():
        print(f"rescaled: skipped, no benchmark at {folder.relative_to(ROOT.parent)}")
        return 0
    names = sorted(path.name for path in folder.glob("*.png"))
    jobs = [(folder / name, BENCHMARK / "ground_truth" / name, scale, args.config)
            for scale in args.scales for name in names]
    with ProcessPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as pool:
        rows = list(pool.map(score_one, jobs))
    print(f"Benchmark half ({args.variant}) at other resolutions: mean over {len(names)} maps")
    print("| cell | R / P (%) | MCC mean / median | ceiling: the ground truth's rooms on "
          "its free cells, R / P (%), MCC mean |")
    print("|---|---|---|---|")
    for scale in args.scales:
        of_scale = [row for row in rows if row[1] == scale]
        mean = [statistics.fmean(row[i] for row in of_scale) for i in (2, 3, 4, 6, 7, 8)]
        median = statistics.median(row[4] for row in of_scale)
        print(f"| {RESOLUTION * scale:g} m | {100 * mean[0]:.1f} / {100 * mean[1]:.1f} | "
              f"{mean[2]:.3f} / {median:.3f} | {100 * mean[3]:.1f} / {100 * mean[4]:.1f}, "
              f"{mean[5]:.3f} |")
    if args.per_map:
        print("\n| map | cell | R / P (%) | MCC | regions | ceiling R (%), MCC |")
        print("|---|---|---|---|---|---|")
        for name, scale, recall, precision, mcc, regions, ceiling_r, _, ceiling_mcc in rows:
            print(f"| {name} | {RESOLUTION * scale:g} m | {100 * recall:.1f} / "
                  f"{100 * precision:.1f} | {mcc:.3f} | {regions} | {100 * ceiling_r:.1f}, "
                  f"{ceiling_mcc:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
