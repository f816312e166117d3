"""The ablation and plateau tables of the README.

The ablation switches each step of segmap's pipeline off in turn; the
plateau table moves each swept parameter by -30 % and +30 %.

Runs the segmentation in-process on the shared benchmark half (plain and
furnished maps, scored against the plain ground truth) and prints a Markdown
table of mean Bormann recall/precision, MAORIS MCC (mean and median), our F1
and the median seconds per map; then, for every parameter of tools/swept.yaml,
R and P at -30 %, the preset's value and +30 %, flagged where one of them
moves by 0.3 points or more (a value on no plateau was fitted to these maps).
`make ablation` runs it.
"""

import argparse
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT.parent / "shared" / "datasets" / "ipa_benchmark"
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

#: (row name, parameter changes against configs/default.yaml, or a preset file); a name with
#: a dot is a constant of a segmap module (see tools/loo.py's configure).
VARIANTS = [
    ("segmap defaults (configs/default.yaml)", {}),
    ("without fusion", {"fusion_ratio": None}),
    ("fusion without the convexity test", {"convexity_loss": None}),
    ("compact pieces of a passage judged as rooms (no leading-on test)",
     {"fusion.PASSAGES_LEAD_ON": False}),
    ("furniture passages judged as doors (no freestanding-furniture rule)",
     {"fusion.FURNITURE_PASSAGE": None}),
    ("corridors that narrow judged by the fusion ratio alone (no narrowing rule; changes real "
     "maps, not the benchmark)",
     {"fusion.NARROWINGS": False}),
    ("openings between wall ends judged by the fusion ratio alone, and borders left where the "
     "basins meet (no wall-ends rule; changes the drawn floors of `make scenes`, and at most "
     "0.08 % of a benchmark map's labels)",
     {"fusion.WALL_ENDS": False}),
    ("rows of bays open along their whole front judged without the line of their partitions' "
     "tips (no bay-fronts rule; changes the drawn floors of `make scenes`, not the benchmark)",
     {"fusion.BAY_FRONTS": False}),
    ("corridors opening onto a hall not split off (no stems)", {"stem_ratio": None}),
    ("slivers labelled (regions reach through gaps in walls)", {"sliver_width": None}),
    ("fans of scan rays kept as regions (no scan-leak rule; the benchmark has no unknown cells)",
     {"regions.LEAK_SHARE": None}),
    ("without clutter (every obstacle is structure)", {"clutter_area": 0.0}),
    ("clutter of any shape (no compactness test)", {"clearance.COMPACT_CLUTTER": None}),
    ("short thin strokes judged by their compactness alone (no length test)",
     {"clearance.CLUTTER_WITHIN_SIGMA": False}),
    ("free cells only (clutter and furniture not labelled)", {"labelling": "free"}),
    ("furniture outlines: convex hull only, no rectangles", {"furniture.OUTLINE_RECTANGULARITY": 1.0}),
    ("no minimum region area", {"min_region_area": 0.0}),
    ("the seed method: all of the above off", {"fusion_ratio": None, "clutter_area": 0.0,
                                               "min_region_area": 0.0, "labelling": "free",
                                               "stem_ratio": None, "sliver_width": None}),
    ("configs/paper.yaml (the paper's parameters, safe cells only)", ROOT / "configs" / "paper.yaml"),
]


def score(variant):
    from segmap.api import segment
    from segmap.evaluation import evaluate_pair, read_ground_truth
    from segmap.io import load_map
    from segmap.params import resolve_params

    from loo import configure, constant_value

    name, changes = variant
    if isinstance(changes, Path):
        params = resolve_params(changes)
    else:
        base = resolve_params(ROOT / "configs" / "default.yaml").to_dict()
        base.update({key: constant_value(key) for key in changes if "." in key})
        params = configure({**base, **changes})
    rows = {}
    for kind in ("maps", "maps_furnished"):
        results = []
        for image in sorted((BENCHMARK / kind).glob("*.png")):
            grid = load_map(image, resolution=0.05, free_above=250)
            start = time.perf_counter()
            labels = segment(grid, params).labels
            seconds = time.perf_counter() - start
            result = evaluate_pair(labels, read_ground_truth(BENCHMARK / "ground_truth" / image.name))
            result["seconds"] = seconds
            results.append(result)
        rows[kind] = results
    return name, rows


def summary(results):
    mean = lambda key: statistics.fmean(r[key] for r in results)  # noqa: E731
    median = lambda key: statistics.median(r[key] for r in results)  # noqa: E731
    return (f"{100 * mean('bormann_recall'):.1f} / {100 * mean('bormann_precision'):.1f} | "
            f"{mean('maoris_mcc'):.2f} / {median('maoris_mcc'):.2f} | {mean('f1'):.2f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1)
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--no-plateau", action="store_true", help="the ablation table only")
    which.add_argument("--plateau-only", action="store_true", help="the plateau table only")
    parser.add_argument("--swept", type=Path, default=ROOT / "tools" / "swept.yaml",
                        help="the list of swept parameters (default tools/swept.yaml)")
    args = parser.parse_args()
    if not BENCHMARK.is_dir():
        sys.exit("ablation: ../shared/datasets/ipa_benchmark is absent")
    if not args.plateau_only:
        ablation(args.jobs)
    if not args.no_plateau:
        plateau(args.jobs, args.swept)


def ablation(jobs):
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    print("| variant | plain R / P | plain MCC mean / median | plain F1 | furnished R / P "
          "| furnished MCC mean / median | furnished F1 | s per map (median) |")
    print("|---|---|---|---|---|---|---|---|")
    with ProcessPoolExecutor(jobs) as pool:
        for name, rows in pool.map(score, VARIANTS):
            seconds = statistics.median(r["seconds"] for r in rows["maps"])
            print(f"| {name} | {summary(rows['maps'])} | {summary(rows['maps_furnished'])} "
                  f"| {seconds:.2f} |", flush=True)


def plateau(jobs, swept):
    import loo

    try:
        sweep = loo.read_sweep(swept, ROOT / "configs" / "default.yaml")
        stems = sorted(path.stem for path in (BENCHMARK / "ground_truth").glob("*.png"))
        study = loo.run_study(sweep, stems, jobs=jobs, log=loo.log_stderr, robustness=False,
                              plateau_only=True, folds=False)
    except loo.LooError as error:
        sys.exit(f"ablation: {error}")
    print(f"\nPlateaus ({len(stems)} maps; R and P in % at -30 % / the preset / +30 %, "
          f"flagged where one moves by {loo.PLATEAU_POINTS} points or more):\n")
    print("\n".join(loo.plateau_table(study)))
    steep = loo.steep(study)
    print(f"\nNo plateau ({len(steep)} of {len(sweep.grids)} swept): {', '.join(steep) or 'none'}")


if __name__ == "__main__":
    main()
