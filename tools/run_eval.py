"""`make eval`: segment the benchmark maps with the default preset and score them, in and out of sample.

Runs ``segmap segment -c configs/default.yaml --resolution 0.05 --free-above 250``
on ../shared/datasets/ipa_benchmark/maps and on maps_furnished, scores both
against ground_truth (the furnished maps against the plain maps' ground truth,
as the benchmark does), scores ipa's Voronoi outputs the same way for
comparison, and writes under out/eval/:

* results.md and results.csv: per map and as means, Bormann recall and
  precision, MAORIS MCC, F1 and mean IoU of the one-to-one matching, the number
  of regions and the seconds of the segmentation (segmentation.json's
  ``timings.total``); results.csv also has the pooled Bormann forms and the ARI;
* plain/<map>.png and furnished/<map>.png: map | ours | ground truth.

The preset was chosen by sweeps on these same maps, so those figures are
in-sample. Then (tools/loo.py, skipped with --no-loo) every parameter of
tools/swept.yaml is swept one at a time on every map, each map in turn is
segmented with the values chosen on the other maps and scored: the
out-of-sample figures. The same runs give the bins variant
(maps_trashbins, scored against the plain ground truth), 0.5 % salt noise on
the plain maps (its scores and the share of labels it changes) and the
plateau of each swept parameter at -30 % and +30 %. results.md gets these
tables too; sweep.csv has every run's scores and folds.csv each held-out
map's.

It prints the means, the out-of-sample figures and how long it took. All
scoring is segmap.evaluation's; this script only runs the segmentation and
lays out the results.
"""

import argparse
import csv
import io
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

import loo  # noqa: E402

from segmap import evaluation as ev  # noqa: E402
from segmap.errors import SegmapError  # noqa: E402
from segmap.writers import write_bytes, write_text  # noqa: E402

BENCHMARK = ROOT.parent / "shared" / "datasets" / "ipa_benchmark"
CONFIG = ROOT / "configs" / "default.yaml"
TRUTH = "ground_truth"  # the rooms of the ground truth, scored as if they were a segmentation
OUT = ROOT / "out" / "eval"
SEGMENT_OPTIONS = ("--resolution", "0.05", "--free-above", "250")

# (method key, what the report calls it, map folder segmented, or None for a reference output)
METHODS = (
    ("ours_plain", "ours, plain maps", "maps"),
    ("ours_furnished", "ours, furnished maps", "maps_furnished"),
    ("ipa_voronoi", "ipa Voronoi (reference output, plain maps)", None),
    (TRUTH, "the ground truth's own rooms, scored as a segmentation", None),
)
REPORT_COLUMNS = (  # key, header, format
    ("bormann_recall", "R", "{:.3f}"),
    ("bormann_precision", "P", "{:.3f}"),
    ("maoris_mcc", "MCC", "{:.3f}"),
    ("f1", "F1", "{:.3f}"),
    ("mean_iou", "mIoU", "{:.3f}"),
    ("regions", "regions", "{:.0f}"),
    ("seconds", "seconds", "{:.2f}"),
)
CSV_KEYS = ev.METRIC_KEYS + ("regions", "seconds")


class EvalError(Exception):
    """A reason to stop, printed as one message."""


def segmap_executable():
    beside = Path(sys.executable).with_name("segmap")
    found = str(beside) if beside.exists() else shutil.which("segmap")
    if not found:
        raise EvalError("cannot find the segmap command; run `make eval` (it installs it)")
    return found


def run_segment(map_paths, out_dir, config):
    """Run ``segmap segment`` on ``map_paths`` into ``out_dir``; EvalError if it fails."""
    command = [segmap_executable(), "segment", *map(str, map_paths), "-o", str(out_dir),
               "-c", str(config), *SEGMENT_OPTIONS]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        detail = (done.stderr or done.stdout).strip().splitlines()
        raise EvalError(f"`segmap segment` failed (exit {done.returncode}) on {map_paths[0].parent}:\n  "
                        + "\n  ".join(detail[-10:] or ["(no output)"]))
    return time.perf_counter() - start


def score_ours(seg_dir, stems, gt_dir):
    """Scores of ``seg_dir/<stem>/`` (segment outputs), with regions and seconds from the JSON."""
    rows = {}
    for stem in stems:
        folder = seg_dir / stem
        info_path = folder / "segmentation.json"
        if not info_path.is_file() or not (folder / "labels.png").is_file():
            raise EvalError(f"{folder}: `segmap segment` left no labels.png / segmentation.json")
        info = json.loads(info_path.read_text())
        scores = ev.evaluate_files(folder, gt_dir / f"{stem}.png")
        seconds = (info.get("timings") or {}).get("total")
        rows[stem] = {**scores, "regions": len(info.get("regions", [])),
                      "seconds": None if seconds is None else float(seconds)}
    return rows


def score_reference(ref_dir, stems, gt_dir):
    """Scores of reference output images ``ref_dir/<stem>.png``; regions = their segments."""
    rows = {}
    for stem in stems:
        scores = ev.evaluate_files(ref_dir / f"{stem}.png", gt_dir / f"{stem}.png")
        rows[stem] = {**scores, "regions": scores["segments"], "seconds": None}
    return rows


def score_ground_truth(stems, gt_dir):
    """Scores of the ground truth's own rooms as a segmentation: what a perfect result would get.

    Bormann R and P are then 1, but MAORIS's MCC is not: its erosion of the
    ground truth cuts narrow parts of a room off as zones of their own, which
    the room then touches without being matched to them.
    """
    rows = {}
    for stem in stems:
        truth = ev.read_ground_truth(gt_dir / f"{stem}.png")
        rooms = ev.ground_truth_rooms(truth)
        scores = ev.evaluate_pair(ev.segmentation_from_labels(rooms), truth)
        rows[stem] = {**scores, "regions": int(rooms.max()), "seconds": None}
    return rows


def summarise(rows):
    """``{"mean": ..., "median": ...}`` over the maps of one method."""
    return ev.aggregate(rows.values(), keys=CSV_KEYS)


# --------------------------------------------------------------------------- pictures


def colourise(labels, background):
    """Labels in fixed pseudo-random colours; ``background`` (grey) where 0."""
    top = int(labels.max(initial=0))
    palette = np.random.default_rng(7).integers(40, 256, size=(top + 1, 3), dtype=np.uint8)
    image = palette[labels]
    image[labels == 0] = background[labels == 0, None]
    return image


def picture(map_grey, seg_labels, gt_grey):
    """map | ours | ground truth, side by side with a 4 px grey gap."""
    ours = colourise(seg_labels, map_grey)
    truth = colourise(ev.ground_truth_rooms(gt_grey), gt_grey)
    gap = np.full((map_grey.shape[0], 4, 3), 128, dtype=np.uint8)
    panels = [np.repeat(map_grey[..., None], 3, axis=2), gap, ours, gap, truth]
    buffer = io.BytesIO()
    Image.fromarray(np.concatenate(panels, axis=1)).save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()


def write_pictures(out, variant, map_dir, seg_dir, stems, gt_dir):
    for stem in stems:
        map_grey = ev.read_grey(map_dir / f"{stem}.png")
        seg = ev.read_segmentation(seg_dir / stem)
        write_bytes(out / variant / f"{stem}.png",
                    picture(map_grey, seg.labels, ev.read_ground_truth(gt_dir / f"{stem}.png")))


# --------------------------------------------------------------------------- report


def _fmt(value, pattern):
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "–"
    return pattern.format(value)


def means_table(results, names):
    header = ["method"] + [title for _, title, _ in REPORT_COLUMNS] + ["MCC median"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for method, rows in results.items():
        summary = summarise(rows)
        cells = [names[method]]
        for key, _, pattern in REPORT_COLUMNS:  # a mean number of regions has a fraction
            cells.append(_fmt(summary["mean"][key], "{:.1f}" if key == "regions" else pattern))
        cells.append(_fmt(summary["median"]["maoris_mcc"], "{:.3f}"))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def results_markdown(results, names, stems, config, pictures, extra=()):
    lines = [
        f"# Evaluation on the ipa room-segmentation benchmark ({len(stems)} maps)",
        "",
        f"Ours: `segmap segment -c {config} {' '.join(SEGMENT_OPTIONS)}` on `maps/` and "
        "`maps_furnished/`, both scored against `ground_truth/` (the plain maps' ground truth). "
        "Reference: ipa's Voronoi segmentation of the plain maps (`reference_outputs/ipa_voronoi`). "
        "The last row scores the ground truth's own rooms as a segmentation: the best any method "
        "can get, which for MAORIS's MCC is below 1 on maps whose rooms have narrow parts.",
        "",
        "- **R**, **P**: Bormann recall and precision as ipa's evaluation computes them "
        "(mean of per-room / per-segment best-overlap ratios; its \"micro\" forms).",
        "- **MCC**: the per-zone MCC of MAORIS's evaluation code, quirks included; "
        "not a textbook MCC.",
        "- **F1**, **mIoU**: our one-to-one Hungarian matching on IoU: F1 of matches with "
        "IoU >= 0.5, and the sum of matched IoUs over the number of ground-truth rooms.",
        "- **regions**: regions in the output; **seconds**: `timings.total` of "
        "segmentation.json (none for the reference outputs).",
        "- results.csv also has the pooled Bormann forms and the adjusted Rand index.",
        "",
        "## Means over maps",
        "",
        *means_table(results, names),
        "",
        *extra,
        "## Per map",
        "",
    ]
    header = ["map", "method"] + [title for _, title, _ in REPORT_COLUMNS]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for stem in stems:
        for method, rows in results.items():
            if stem in rows:
                cells = [stem, names[method]] + [_fmt(rows[stem][key], pattern)
                                                 for key, _, pattern in REPORT_COLUMNS]
                lines.append("| " + " | ".join(cells) + " |")
    if pictures:
        lines += ["", "## Pictures", "", "map | ours | ground truth:", ""]
        lines += [f"- {stem}: " + ", ".join(f"[{variant}]({variant}/{stem}.png)"
                                           for variant in pictures) for stem in stems]
    return "\n".join(lines) + "\n"


def results_csv(results):
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["method", "map", *CSV_KEYS])
    for method, rows in results.items():
        summary = summarise(rows)
        for stem, row in rows.items():
            writer.writerow([method, stem, *(_csv(row[key]) for key in CSV_KEYS)])
        for which in ("mean", "median"):
            writer.writerow([method, which, *(_csv(summary[which][key]) for key in CSV_KEYS)])
    return out.getvalue()


def _csv(value):
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return ""
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def write_report(out, results, stems, config, pictures=(), extra=()):
    """Write results.md and results.csv under ``out``; return the means table lines.

    ``extra`` are Markdown lines placed after the means (the out-of-sample sections).
    """
    names = {key: name for key, name, _ in METHODS}
    write_text(out / "results.md", results_markdown(results, names, stems, config, pictures, extra))
    write_text(out / "results.csv", results_csv(results))
    return means_table(results, names)


# --------------------------------------------------------------------------- out of sample


def out_of_sample_markdown(study, swept):
    """The leave-one-map-out, robustness, target, plateau and sweep sections of results.md."""
    table, kept = loo.picks_table(study)
    lines = [
        "## Out of sample: leave one map out",
        "",
        "The preset was chosen by sweeps on these same maps, so the figures above are in-sample. "
        "Here each map in turn is held out: every swept parameter's value is chosen on the other "
        "maps and the held-out map is scored with those choices.",
        "",
        *loo.describe(study, swept),
        "",
        *loo.headline_table(study),
        "",
        "The third row applies every parameter's own choice at once without checking the "
        "combination (what the one-at-a-time protocol alone gives). The last row is what a "
        "sweep on all the maps would choose today, scored on the same maps; the gap between it "
        "and the out-of-sample row is what choosing on the scored maps gains.",
        "",
        "### Per held-out map (R / P in %, MAORIS MCC)",
        "",
        *loo.folds_table(study),
        "",
        "### Values each fold chose",
        "",
        "`·` is the preset's value; a value in brackets was chosen alone but dropped from the "
        "combination because it did not help together with the others. A parameter whose choice "
        "moves between folds is fitted to the maps it is chosen on.",
        "",
    ]
    lines += table if len(table) > 2 else ["Every fold kept every preset value."]
    if kept and len(table) > 2:
        lines += ["", "Kept at the preset's value in every fold: " + ", ".join(kept) + "."]
    lines += [
        "",
        "## Robustness: bins and salt noise",
        "",
        "Bins: the benchmark's `maps_trashbins`, scored against the plain maps' ground truth. "
        f"Noise: {100 * loo.SALT_SHARE:g} % of each plain map's free pixels turned occupied "
        f"(seeded per map, seed {loo.SALT_SEED}), scored against the ground truth; labels changed "
        "is the share of cells labelled in either segmentation whose region differs from the "
        "clean segmentation's, regions matched one to one (`segmap.evaluation.label_change`).",
        "",
        *loo.robustness_table(study),
        "",
        "## Targets of issue 14, out-of-sample",
        "",
        *loo.targets_table(study),
        "",
        "## Plateaus: each swept parameter at -30 % and +30 %",
        "",
        f"R and P (%) at the value below, at and above the preset's (the other parameters at "
        f"theirs), over all maps; a parameter has a plateau when none of the four moves by "
        f"{loo.PLATEAU_POINTS} points or more. Booleans and choices show their other value(s).",
        "",
        *loo.plateau_table(study),
        "",
        "## Sweep: every value, in-sample, and the leave-one-map-out choice",
        "",
        "Objective: mean over the maps, plain and furnished, of (R + P + MCC) / 3, on the 0..1 "
        "scale. The choice row scores each map with the value chosen on the others (this "
        "parameter alone chosen, the others at the preset's).",
        "",
        *loo.sweep_table(study),
        "",
    ]
    return lines


def check_in_process(results, study):
    """Lines naming maps where the in-process preset run scores differently from `segmap segment`."""
    keys = ("bormann_recall", "bormann_precision", "maoris_mcc")
    odd = []
    for method, kind in (("ours_plain", "plain"), ("ours_furnished", "furnished")):
        for stem, row in zip(study.stems, study.in_sample(kind)):
            cli = results[method][stem]
            if any(abs(float(cli[key]) - float(row[key])) > 1e-9 for key in keys):
                odd.append(f"{kind}/{stem}")
    return odd


# --------------------------------------------------------------------------- main


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, default=CONFIG, help="preset (default configs/default.yaml)")
    parser.add_argument("--maps", nargs="+", metavar="NAME", help="only these benchmark maps")
    parser.add_argument("--out", type=Path, default=OUT, help="output folder (default out/eval)")
    parser.add_argument("--swept", type=Path, default=loo.SWEPT,
                        help="the list of swept parameters (default tools/swept.yaml)")
    parser.add_argument("--no-loo", action="store_true",
                        help="in-sample figures only: no sweep, no leave-one-map-out, no robustness")
    parser.add_argument("-j", "--jobs", type=int, default=2,
                        help="worker processes of the out-of-sample runs (default 2)")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    study = None
    try:
        gt_dir = BENCHMARK / "ground_truth"
        if not gt_dir.is_dir():
            raise EvalError(f"the benchmark is missing: {gt_dir} (../shared/datasets)")
        if not args.config.is_file():
            raise EvalError(f"no preset at {args.config}")
        stems = sorted(path.stem for path in gt_dir.glob("*.png"))
        if args.maps:
            unknown = sorted(set(args.maps) - set(stems))
            if unknown:
                raise EvalError(f"not benchmark maps: {', '.join(unknown)}")
            stems = [stem for stem in stems if stem in args.maps]
        config, swept = (_relative(path) for path in (args.config, args.swept))
        sweep = None if args.no_loo else loo.read_sweep(args.swept, args.config)  # fail early
        results, pictures = {}, []
        for method, _, map_folder in METHODS:
            if method == TRUTH:
                results[method] = score_ground_truth(stems, gt_dir)
                continue
            if map_folder is None:
                results[method] = score_reference(BENCHMARK / "reference_outputs" / method, stems, gt_dir)
                continue
            map_dir = BENCHMARK / map_folder
            seg_dir = args.out / "segment" / map_folder
            seconds = run_segment([map_dir / f"{stem}.png" for stem in stems], seg_dir, args.config)
            print(f"segmented {len(stems)} maps of {map_folder}/ in {seconds:.1f} s -> {seg_dir}")
            results[method] = score_ours(seg_dir, stems, gt_dir)
            variant = method.removeprefix("ours_")
            write_pictures(args.out, variant, map_dir, seg_dir, stems, gt_dir)
            pictures.append(variant)
        extra = []
        if sweep is not None:
            print(f"out of sample: {len(sweep.grids)} swept parameters from {swept}", flush=True)
            study = loo.run_study(sweep, stems, jobs=args.jobs, log=print)
            odd = check_in_process(results, study)
            if odd:
                print("run_eval: warning: the in-process preset runs score differently from "
                      f"`segmap segment` on {', '.join(odd)}", file=sys.stderr)
            extra = out_of_sample_markdown(study, swept)
            if odd:
                extra += ["**Warning**: the in-process preset runs score differently from "
                          f"`segmap segment` on {', '.join(odd)}.", ""]
            write_text(args.out / "sweep.csv", loo.sweep_csv(study))
            write_text(args.out / "folds.csv", loo.folds_csv(study))
        took = time.perf_counter() - started
        runs = ""
        if study:
            cpu = study.runner.cpu_seconds()
            runs = (f"; {study.runner.cases} in-process map runs on {args.jobs} workers, "
                    f"{cpu / 60:.1f} processor-minutes in the workers, about "
                    f"{cpu / 60 / args.jobs:.1f} min of wall time on {args.jobs} idle cores")
        extra += [f"make eval took {took / 60:.1f} min{runs}.", ""]
        means = write_report(args.out, results, stems, config, pictures, extra)
    except (EvalError, SegmapError, loo.LooError) as error:
        print(f"run_eval: error: {error}", file=sys.stderr)
        return 1
    print(f"\nMeans over {len(stems)} maps (per map in {args.out / 'results.md'}):")
    print("\n".join(means))
    if study is not None:
        print("\nOut of sample (leave one map out):")
        print("\n".join(loo.headline_table(study)))
        print("\nRobustness:")
        print("\n".join(loo.robustness_table(study)))
        print("\nTargets, out-of-sample:")
        print("\n".join(loo.targets_table(study)))
        steep = loo.steep(study)
        print(f"\nNo plateau at +-30 % ({len(steep)} of {len(study.sweep.grids)} swept): "
              + (", ".join(steep) or "none"))
    print(f"\nmake eval took {took / 60:.1f} min{runs}")
    return 0


def _relative(path):
    try:
        return path.resolve().relative_to(ROOT)
    except ValueError:
        return path


if __name__ == "__main__":
    sys.exit(main())
