"""``segmap evaluate SEG GT``: score segmentations against ground truth.

SEG and GT are files or folders. Two files (or a ``segment`` output folder and
a file) are one pair. Given folders, maps pair by file stem: a SEG folder may
hold ``segment`` outputs (``SEG/<stem>/labels.png``) or images
(``SEG/<stem>.png``); a GT folder holds images. Maps found on one side only are
named on one stderr line and left out; no pair at all is an error.

The metrics are those of :mod:`segmap.evaluation`: per map, then their mean and
median over maps.
"""

import csv
import io
import json
import math
from pathlib import Path

import click

from .. import evaluation
from ..errors import SegmapError
from . import reports_errors

IMAGE_SUFFIXES = (".png", ".pgm", ".ppm", ".pnm", ".bmp", ".tif", ".tiff")
"""Files a folder is searched for (lower case)."""

COLUMNS = (
    # key, text-table header, decimals in the text table
    ("bormann_recall", "R", 3),
    ("bormann_precision", "P", 3),
    ("bormann_recall_pooled", "R_pool", 3),
    ("bormann_precision_pooled", "P_pool", 3),
    ("maoris_mcc", "MAORIS_MCC", 3),
    ("mean_iou", "mIoU", 3),
    ("f1", "F1@.5", 3),
    ("ari", "ARI", 3),
    ("segments", "segs", 0),
    ("rooms", "rooms", 0),
)
SUMMARY_ROWS = ("mean", "median")


def _is_segment_output(path):
    return path.is_dir() and (path / "labels.png").is_file()


def _images_in(folder):
    """``{stem: path}`` of the image files directly in ``folder``."""
    found = {}
    for path in sorted(folder.iterdir()):
        if path.name.startswith(".") or not path.is_file() or path.suffix.lower() not in IMAGE_SUFFIXES:
            continue
        if path.stem in found:
            raise SegmapError(f"two images named {path.stem!r} ({found[path.stem].name}, "
                              f"{path.name})", folder)
        found[path.stem] = path
    return found


def _segmentations_in(folder):
    """``{stem: path}`` of the segment outputs and images directly in ``folder``."""
    found = _images_in(folder)
    for path in sorted(folder.iterdir()):
        if path.name.startswith(".") or not _is_segment_output(path):
            continue
        if path.name in found:
            raise SegmapError(f"both a folder and an image named {path.name!r}", folder)
        found[path.name] = path
    return found


def _seg_name(path):
    """The map name of one segmentation: its folder's name for segment outputs."""
    if path.is_dir():
        return path.name
    return path.parent.name if path.name == "labels.png" and path.parent.name else path.stem


def pair_inputs(seg, gt):
    """Pair segmentations with ground-truth images.

    Parameters
    ----------
    seg, gt : pathlib.Path
        As the command's SEG and GT arguments.

    Returns
    -------
    pairs : list of (str, Path, Path)
        ``(map name, segmentation, ground truth)``, sorted by name.
    unpaired : dict
        ``{"segmentation": [names], "ground_truth": [names]}``: maps found in a
        folder on one side only.

    Raises
    ------
    SegmapError
        A path is missing, a folder is ambiguous, or nothing pairs.
    """
    for path in (seg, gt):
        if not path.exists():
            raise SegmapError("no such file or folder", path)
    unpaired = {"segmentation": [], "ground_truth": []}
    seg_single = seg.is_file() or _is_segment_output(seg)
    if seg_single and gt.is_file():
        return [(gt.stem, seg, gt)], unpaired
    if seg_single:
        name = _seg_name(seg)
        truths = _images_in(gt)
        if name not in truths:
            raise SegmapError(f"no ground-truth image named {name!r} in {gt}", seg)
        return [(name, seg, truths[name])], unpaired
    segs = _segmentations_in(seg)
    if gt.is_file():
        if gt.stem not in segs:
            raise SegmapError(f"no segmentation named {gt.stem!r} in {seg}", gt)
        return [(gt.stem, segs[gt.stem], gt)], unpaired
    truths = _images_in(gt)
    names = sorted(set(segs) & set(truths))
    if not names:
        raise SegmapError(f"no map names in common with the ground truth in {gt} "
                          f"({len(segs)} segmentations, {len(truths)} ground-truth images)", seg)
    unpaired["segmentation"] = sorted(set(segs) - set(truths))
    unpaired["ground_truth"] = sorted(set(truths) - set(segs))
    return [(name, segs[name], truths[name]) for name in names], unpaired


def _finite_or_none(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _cell(value, decimals):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{decimals}f}"


def format_table(rows, summary):
    """The text table: one row per map, then mean and median rows."""
    header = ["map"] + [title for _, title, _ in COLUMNS]
    body = [[row["map"]] + [_cell(row[key], decimals) for key, _, decimals in COLUMNS]
            for row in rows]
    for which in SUMMARY_ROWS:
        body.append([which] + [_cell(summary[which][key], max(decimals, 1))
                               for key, _, decimals in COLUMNS])
    widths = [max(len(line[i]) for line in [header] + body) for i in range(len(header))]

    def line(cells):
        return "  ".join([cells[0].ljust(widths[0])]
                         + [cell.rjust(width) for cell, width in zip(cells[1:], widths[1:])])

    rule = "-" * len(line(header))
    lines = [line(header), rule] + [line(cells) for cells in body[:len(rows)]] + [rule]
    lines += [line(cells) for cells in body[len(rows):]]
    return "\n".join(lines)


def format_csv(rows, summary):
    """CSV with the metric keys as header: per map, then ``mean`` and ``median`` rows."""
    keys = [key for key, _, _ in COLUMNS]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["map"] + keys)
    for row in rows:
        writer.writerow([row["map"]] + [_csv_value(row[key]) for key in keys])
    for which in SUMMARY_ROWS:
        writer.writerow([which] + [_csv_value(summary[which][key]) for key in keys])
    return out.getvalue().rstrip("\n")


def _csv_value(value):
    value = _finite_or_none(value)
    if value is None:
        return ""
    return repr(value) if isinstance(value, float) else str(value)


def format_json(rows, summary):
    """JSON: ``maps`` (per-map metrics with their inputs), ``mean``, ``median``; NaN is null."""
    document = {
        "maps": [{key: _finite_or_none(value) for key, value in row.items()} for row in rows],
        "mean": {key: _finite_or_none(value) for key, value in summary["mean"].items()},
        "median": {key: _finite_or_none(value) for key, value in summary["median"].items()},
    }
    return json.dumps(document, indent=2, allow_nan=False)


@click.command("evaluate")
@click.argument("seg", type=click.Path(path_type=Path), metavar="SEG")
@click.argument("gt", type=click.Path(path_type=Path), metavar="GT")
@click.option("--json", "output_format", flag_value="json", help="Print JSON instead of a table.")
@click.option("--csv", "output_format", flag_value="csv", help="Print CSV instead of a table.")
@reports_errors
def command(seg, gt, output_format):
    """Score segmentation SEG against ground truth GT, per map and as mean and median.

    SEG is a 16-bit labels.png, a colour-coded image (each colour a segment,
    black none), a `segment` output folder, or a folder of either; GT is a
    ground-truth image (grey > 250 free, black lines between rooms) or a folder
    of them; folders pair by file stem.

    Columns: Bormann recall and precision (mean of per-room / per-segment
    ratios) and their pooled forms; the per-zone MCC as MAORIS's evaluation
    code computes it; our own one-to-one Hungarian matching on IoU (mean IoU
    over rooms, F1 of matches with IoU >= 0.5); the adjusted Rand index over
    the ground truth's free pixels; the counts of segments and rooms.
    """
    pairs, unpaired = pair_inputs(seg, gt)
    for side, names in unpaired.items():
        if names:
            click.echo(f"segmap: warning: left out, no {'ground truth' if side == 'segmentation' else 'segmentation'}"
                       f" for: {', '.join(names)}", err=True)
    rows = []
    for name, seg_path, gt_path in pairs:
        scores = evaluation.evaluate_files(seg_path, gt_path)
        rows.append({"map": name, "segmentation": str(seg_path), "ground_truth": str(gt_path),
                     **scores})
    summary = evaluation.aggregate(rows, keys=evaluation.METRIC_KEYS)
    if output_format == "json":
        click.echo(format_json(rows, summary))
    elif output_format == "csv":
        click.echo(format_csv(rows, summary))
    else:
        click.echo(format_table(rows, summary))
