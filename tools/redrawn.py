"""`make redrawn`: the benchmark's maps as other maps draw them, scored like the benchmark.

The benchmark's maps are all 0.05 m a cell with walls a few cells thick and
unbroken, and so were the maps the defaults were chosen on. Real maps come at
0.025 m, 0.1 m and in between (every parameter is in metres so that the same
preset serves them), their walls are as thick as a scanner's noise makes
them, and a scan leaves holes in a wall where a beam passed a jamb or missed
a dark surface. Each map of the shared benchmark half is segmented

* at a coarser grid (``--scales`` 2: 0.1 m): each ``k`` x ``k`` block of cells
  one cell, occupied where any of its cells is (a scan at that resolution
  marks a cell that a wall passes through);
* at a finer grid (``--scales`` 0.5: 0.025 m): each cell ``k`` x ``k`` cells;
* with thicker walls (``--thicker``, metres): every free cell within that
  distance of an obstacle occupied;
* with holes in its walls (``--holes``, a share): that share of the obstacle
  cells beside free space freed, at random (seeded);
* as a ROS map draws a scan (``--surfaces``, metres): the obstacles occupied
  only within that distance of the free space, unknown behind (outside the
  building, inside thick walls and furniture);

and the labels are taken back to the benchmark's own grid (each coarse cell's
label to its block; each fine block's first cell) and scored with
segmap.evaluation against the untouched ground truth: Bormann R / P and MAORIS
MCC, as `make eval` scores them.

A coarse grid or a thicker wall loses free cells, so no segmentation of it
reaches R 100: the ceiling column scores the ground truth's own rooms cut to
the redrawn map's free cells, so what lies between it and segmap's row is
segmap's. Nothing here enters the benchmark figures; the table says how much
of them holds on a map drawn another way.
"""

import argparse
import os
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy import ndimage

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from segmap.api import segment  # noqa: E402
from segmap.evaluation import (evaluate_pair, ground_truth_rooms, read_ground_truth,  # noqa: E402
                               read_grey)
from segmap.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid  # noqa: E402
from segmap.params import resolve_params  # noqa: E402
# The benchmark half as `make turned` reads it: where it lies, its cell size, its free grey.
from turned import BENCHMARK, FREE_ABOVE, RESOLUTION  # noqa: E402

#: Benchmark cells per new cell along each axis: 2 is a 0.1 m grid, 0.5 a 0.025 m one.
SCALES = (1.0, 2.0, 0.5)
#: Metres added to every wall on each side: a wall scanned 0.1 m and 0.2 m thicker.
THICKER = (0.05, 0.1)
#: Shares of the wall faces freed.
HOLES = (0.03,)
#: Metres of an obstacle's surface a scan sees, the rest of it unknown as in a ROS map.
SURFACES = (0.1,)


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


def thicker_walls(free, metres):
    """``free`` with every free cell within ``metres`` of an obstacle occupied (between cell
    centres, the map's edge no obstacle)."""
    if metres <= 0:
        return free
    return ndimage.distance_transform_edt(free) * RESOLUTION > metres + 1e-9


def holed_walls(free, share, seed=0):
    """``free`` with ``share`` of its wall faces (obstacle cells with a free 8-neighbour)
    freed, chosen at random from ``seed``."""
    faces = ~free & ndimage.binary_dilation(free, np.ones((3, 3), dtype=bool))
    return free | (faces & (np.random.default_rng(seed).random(free.shape) < share))


def drawings(scales, thicker, holes, surfaces):
    """The redrawings of a run, in the table's order: ``(kind, value)``."""
    return ([("scale", scale) for scale in scales] + [("thicker", m) for m in thicker]
            + [("holes", share) for share in holes] + [("surfaces", m) for m in surfaces])


def drawing_name(drawing):
    kind, value = drawing
    if kind == "scale":
        return f"{RESOLUTION * value:g} m a cell"
    if kind == "thicker":
        return f"obstacles {value:g} m thicker on each side"
    if kind == "surfaces":
        return f"obstacles unknown beyond {value:g} m of their surface"
    return f"{100 * value:g} % of wall faces freed"


def surfaces_seen(free, metres):
    """The cells of a map of ``free`` that a scan draws: free, occupied within ``metres`` of the
    free space (the surfaces a beam hits), unknown behind them."""
    cells = np.where(free, FREE, OCCUPIED).astype(np.uint8)
    cells[ndimage.distance_transform_edt(~free) * RESOLUTION > metres + 1e-9] = UNKNOWN
    return cells


def redrawn(free, drawing):
    """The cells and cell size of ``free`` redrawn as ``drawing`` says."""
    kind, value = drawing
    if kind == "surfaces":
        return surfaces_seen(free, value), RESOLUTION
    if kind == "scale":
        drawn, resolution = rescaled_free(free, value), RESOLUTION * value
    elif kind == "thicker":
        drawn, resolution = thicker_walls(free, value), RESOLUTION
    else:
        drawn, resolution = holed_walls(free, value), RESOLUTION
    return np.where(drawn, FREE, OCCUPIED).astype(np.uint8), resolution


def score_one(job):
    """R, P, MCC and region count of one map in one drawing, and the ceiling's R, P, MCC."""
    map_path, gt_path, drawing, config = job
    free = read_grey(map_path) > FREE_ABOVE
    cells, resolution = redrawn(free, drawing)
    scale = drawing[1] if drawing[0] == "scale" else 1
    result = segment(OccupancyGrid(cells, resolution), resolve_params(config))
    truth = read_ground_truth(gt_path)
    metrics = evaluate_pair(labels_back(result.labels_in_image_frame(), scale, free.shape), truth)
    # The ground truth's own rooms on the cells the redrawn map keeps free.
    kept = labels_back(cells == FREE, scale, free.shape)
    ceiling = evaluate_pair(np.where(kept, ground_truth_rooms(truth), 0), truth)
    keys = ("bormann_recall", "bormann_precision", "maoris_mcc")
    return (Path(map_path).stem, drawing, *(metrics[key] for key in keys), result.n_regions,
            *(ceiling[key] for key in keys))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "configs" / "default.yaml"))
    parser.add_argument("--variant", default="maps", help="maps, maps_furnished or maps_trashbins")
    parser.add_argument("--scales", type=float, nargs="*", default=list(SCALES),
                        help="benchmark cells per new cell: 2 is 0.1 m, 0.5 is 0.025 m")
    parser.add_argument("--thicker", type=float, nargs="*", default=list(THICKER),
                        help="metres added to every wall on each side")
    parser.add_argument("--holes", type=float, nargs="*", default=list(HOLES),
                        help="share of the wall faces freed")
    parser.add_argument("--surfaces", type=float, nargs="*", default=list(SURFACES),
                        help="metres of each obstacle's surface kept occupied, the rest unknown")
    parser.add_argument("--per-map", action="store_true", help="a row per map and drawing too")
    args = parser.parse_args(argv)
    for scale in args.scales:
        whole = scale if scale >= 1 else 1 / scale
        if scale <= 0 or abs(whole - round(whole)) > 1e-9:
            parser.error(f"scale {scale:g}: an integer or the inverse of one")
    if (any(m < 0 for m in args.thicker) or any(not 0 <= share <= 1 for share in args.holes)
            or any(m <= 0 for m in args.surfaces)):
        parser.error("--thicker takes metres >= 0, --holes shares in [0, 1], --surfaces metres > 0")
    folder = BENCHMARK / args.variant
    if not folder.is_dir():
        print(f"redrawn: skipped, no benchmark at {folder.relative_to(ROOT.parent)}")
        return 0
    names = sorted(path.name for path in folder.glob("*.png"))
    runs = drawings(args.scales, args.thicker, args.holes, args.surfaces)
    jobs = [(folder / name, BENCHMARK / "ground_truth" / name, drawing, args.config)
            for drawing in runs for name in names]
    with ProcessPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as pool:
        rows = list(pool.map(score_one, jobs))
    print(f"Benchmark half ({args.variant}) drawn other ways: mean over {len(names)} maps")
    print("| drawing | R / P (%) | MCC mean / median | ceiling: the ground truth's rooms on "
          "its free cells, R / P (%), MCC mean |")
    print("|---|---|---|---|")
    for drawing in runs:
        of_drawing = [row for row in rows if row[1] == drawing]
        mean = [statistics.fmean(row[i] for row in of_drawing) for i in (2, 3, 4, 6, 7, 8)]
        median = statistics.median(row[4] for row in of_drawing)
        print(f"| {drawing_name(drawing)} | {100 * mean[0]:.1f} / {100 * mean[1]:.1f} | "
              f"{mean[2]:.3f} / {median:.3f} | {100 * mean[3]:.1f} / {100 * mean[4]:.1f}, "
              f"{mean[5]:.3f} |")
    if args.per_map:
        print("\n| map | drawing | R / P (%) | MCC | regions | ceiling R (%), MCC |")
        print("|---|---|---|---|---|---|")
        for name, drawing, recall, precision, mcc, regions, ceiling_r, _, ceiling_mcc in rows:
            print(f"| {name} | {drawing_name(drawing)} | {100 * recall:.1f} / "
                  f"{100 * precision:.1f} | {mcc:.3f} | {regions} | {100 * ceiling_r:.1f}, "
                  f"{ceiling_mcc:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
