"""`make turned`: the benchmark's maps turned off the grid, scored like the benchmark.

A map's walls seldom run along its rows and columns; the benchmark's walls
mostly do, and so do the maps the defaults were chosen on. Each map of the
shared benchmark half and its ground truth are turned by a few angles
(nearest cell, so walls become staircases of cells as in a scan taken at
that heading), segmented with configs/default.yaml (or ``--config``) and
scored with segmap.evaluation: Bormann R / P and MAORIS MCC, as `make eval`
scores them.

The ground truth is turned as its rooms, not as its image: its rooms are
8-connected components of free pixels apart by one-pixel lines, and a
turned one-pixel line has diagonal gaps that join the rooms on either side.
So the rooms are taken from the image first, turned as labels, and written
back as an image with a pixel of boundary wherever two rooms would touch.
The same turn of segmap's own untouched labels scores as the untouched map
does (checked: mean R / P / MCC within 0.01 points at 7 and 17 degrees), so
what the figures lose with the angle is segmap's, not the scoring's.

Nothing here enters the benchmark figures; the table says how much of them
holds on a map drawn at another heading.
"""

import argparse
import os
import statistics
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from PIL import Image
from scipy import ndimage

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT.parent / "shared" / "datasets" / "ipa_benchmark"
sys.path.insert(0, str(ROOT))

from segmap.api import segment  # noqa: E402
from segmap.evaluation import (evaluate_pair, ground_truth_rooms, read_ground_truth,  # noqa: E402
                               read_grey)
from segmap.io import load_map  # noqa: E402
from segmap.params import resolve_params  # noqa: E402

RESOLUTION = 0.05
FREE_ABOVE = 250  # the benchmark's maps: free iff grey > 250
ANGLES = (0.0, 7.0, 17.0, 30.0, 45.0)


def turned_map(grey, degrees):
    """The map image turned by ``degrees`` (nearest cell), the new corners occupied like the
    benchmark's own outside."""
    if not degrees:
        return grey
    return ndimage.rotate(grey, degrees, order=0, mode="constant", cval=0)


def turned_truth(gt_grey, degrees):
    """The ground truth turned by ``degrees`` as its rooms: an image whose 8-connected free
    components are the turned rooms (a pixel of boundary where two would touch)."""
    if not degrees:
        return gt_grey
    rooms = ndimage.rotate(ground_truth_rooms(gt_grey), degrees, order=0, mode="constant", cval=0)
    highest = ndimage.maximum_filter(rooms, size=3)
    lowest = ndimage.minimum_filter(np.where(rooms > 0, rooms, rooms.max() + 1), size=3)
    inner = (rooms > 0) & (highest == rooms) & (lowest == rooms)
    return np.where(inner, 255, 0).astype(np.uint8)


def score_one(job):
    """R, P and MCC of one map turned by one angle."""
    map_path, gt_path, degrees, config = job
    grey = turned_map(read_grey(map_path), degrees)
    # Read back as `make eval` reads the benchmark's maps, so the labels are in the image's frame.
    with tempfile.TemporaryDirectory() as scratch:
        image = Path(scratch) / Path(map_path).name
        Image.fromarray(grey).save(image)
        grid = load_map(image, resolution=RESOLUTION, free_above=FREE_ABOVE)
    result = segment(grid, resolve_params(config))
    metrics = evaluate_pair(result.labels, turned_truth(read_ground_truth(gt_path), degrees))
    return (Path(map_path).stem, degrees, metrics["bormann_recall"],
            metrics["bormann_precision"], metrics["maoris_mcc"], result.n_regions)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "configs" / "default.yaml"))
    parser.add_argument("--variant", default="maps", help="maps, maps_furnished or maps_trashbins")
    parser.add_argument("--angles", type=float, nargs="+", default=list(ANGLES))
    parser.add_argument("--per-map", action="store_true", help="a row per map and angle too")
    args = parser.parse_args(argv)
    folder = BENCHMARK / args.variant
    if not folder.is_dir():
        print(f"turned: skipped, no benchmark at {folder.relative_to(ROOT.parent)}")
        return 0
    names = sorted(path.name for path in folder.glob("*.png"))
    jobs = [(folder / name, BENCHMARK / "ground_truth" / name, degrees, args.config)
            for degrees in args.angles for name in names]
    with ProcessPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as pool:
        rows = list(pool.map(score_one, jobs))
    print(f"Benchmark half ({args.variant}), turned off the grid: mean over {len(names)} maps")
    print("| turned by | R / P (%) | MCC mean / median |")
    print("|---|---|---|")
    for degrees in args.angles:
        of_angle = [row for row in rows if row[1] == degrees]
        recall = 100 * statistics.fmean(row[2] for row in of_angle)
        precision = 100 * statistics.fmean(row[3] for row in of_angle)
        mcc = [row[4] for row in of_angle]
        print(f"| {degrees:g} degrees | {recall:.1f} / {precision:.1f} | "
              f"{statistics.fmean(mcc):.3f} / {statistics.median(mcc):.3f} |")
    if args.per_map:
        print("\n| map | turned by | R / P (%) | MCC | regions |")
        print("|---|---|---|---|---|")
        for name, degrees, recall, precision, mcc, regions in rows:
            print(f"| {name} | {degrees:g} | {100 * recall:.1f} / {100 * precision:.1f} | "
                  f"{mcc:.3f} | {regions} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
