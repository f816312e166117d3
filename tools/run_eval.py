"""`make eval`: segment the benchmark maps with the default preset and score them.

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

It prints the means. All scoring is segmap.evaluation's; this script only
runs the segmentation and lays out the results.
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


def results_markdown(results, names, stems, config, pictures):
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


def write_report(out, results, stems, config, pictures=()):
    """Write results.md and results.csv under ``out``; return the means table lines."""
    names = {key: name for key, name, _ in METHODS}
    write_text(out / "results.md", results_markdown(results, names, stems, config, pictures))
    write_text(out / "results.csv", results_csv(results))
    return means_table(results, names)


# --------------------------------------------------------------------------- main


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, default=CONFIG, help="preset (default configs/default.yaml)")
    parser.add_argument("--maps", nargs="+", metavar="NAME", help="only these benchmark maps")
    parser.add_argument("--out", type=Path, default=OUT, help="output folder (default out/eval)")
    args = parser.parse_args(argv)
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
        try:
            config = args.config.resolve().relative_to(ROOT)
        except ValueError:
            config = args.config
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
        means = write_report(args.out, results, stems, config, pictures)
    except (EvalError, SegmapError) as error:
        print(f"run_eval: error: {error}", file=sys.stderr)
        return 1
    print(f"\nMeans over {len(stems)} maps (per map in {args.out / 'results.md'}):")
    print("\n".join(means))
    return 0


if __name__ == "__main__":
    sys.exit(main())
