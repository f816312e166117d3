"""Research tool: the features of every border that fusion considers, with its ground truth.

For each map of the shared benchmark half (plain and furnished), segmap runs
with configs/default.yaml while a recording decision object stands in for the
fusion's convexity test (through the ``convexity`` hook of
:func:`segmap.fusion.fuse_by_saddle`). Every pair of regions the fusion pops
from its queue is recorded with

* ``score``: saddle over the wider side's width (the fusion's own score),
* ``saddle``, ``width_lo``, ``width_hi`` (metres),
* ``solidity_loss``: the less convex part's solidity minus the fused region's,
  and ``compact``: whether either part is room-like (the convexity test),
* ``area_small``, ``area_large`` (m^2) and ``border`` (border cells, metres),
* ``wall``: the share of the border's cells within ``line_distance`` of an
  opening of a wall line (:mod:`segmap.walls`),
* ``sep_open``, ``sep_ext``: how cleanly a piece of a wall line puts the two
  regions on its two sides (:meth:`segmap.walls.LineSides.separation`, within
  1 m of the piece), over openings only and over openings and extensions,
* ``baseline``: what today's decision says (fuse or not) by the fusion ratio and the
  convexity test; the narrowing-passage rule (:data:`segmap.fusion.NARROWINGS`), which
  decides no border of the benchmark, is left out; a border between two wall ends
  (:data:`segmap.fusion.WALL_ENDS`) is refused before any policy is asked, as in ``segment()``,
  and recorded by none,
* ``truth``: 1 if the two regions lie mostly in different ground-truth rooms
  (a true room boundary), 0 if in the same room.

The fusion runs down to ``--floor`` (0.5) instead of ``fusion_ratio`` so that
borders just below the threshold are recorded too; the recorder refuses them
under the baseline policy, which leaves today's result unchanged.

It prints, per map and pooled, how well each feature separates true from
false boundaries (AUC) among the candidates, and writes the table to
out/border_features/features.csv for tools/border_model.py.
:func:`run_map` is also what tools/wall_eval.py runs policies and border
snapping through, end to end.
"""

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from segmap import api  # noqa: E402
from segmap import fusion  # noqa: E402
from segmap.clearance import structure_mask  # noqa: E402
from segmap.evaluation import evaluate_pair, ground_truth_rooms, read_ground_truth  # noqa: E402
from segmap.fusion import ConvexityTest, _solidity, _stack, near_border_widths  # noqa: E402
from segmap.io import load_map  # noqa: E402
from segmap.params import resolve_params  # noqa: E402
from segmap.regions import label_adjacency  # noqa: E402
from segmap.walls import (LineSides, WallParams, border_wall_cells, near_openings, side_counts,  # noqa: E402
                          snap_borders, wall_lines)

BENCHMARK = ROOT.parent / "shared" / "datasets" / "ipa_benchmark"
OUT = ROOT / "out" / "border_features"
FEATURES = ("score", "saddle", "width_lo", "width_hi", "solidity_loss", "compact",
            "area_small", "area_large", "border", "wall", "sep_open", "sep_ext")


class Recorder:
    """A fusion decision that records every candidate pair's features and truth.

    Parameters
    ----------
    basin_labels, distance, n_basins
        As :class:`segmap.fusion.ConvexityTest` gets them.
    params : segmap.params.Params
    on_line : ndarray of bool
        Cells near an opening of a wall line.
    rooms : ndarray of int
        Ground-truth room of each cell (0 = none), or None.
    resolution : float
    policy : callable
        ``policy(features) -> bool``: whether to fuse.
    """

    def __init__(self, basin_labels, distance, n_basins, params, on_line, rooms, resolution, policy,
                 lines=None, reach=1.0):
        self.inner = ConvexityTest(basin_labels, distance, n_basins,
                                   below=params.convex_fusion_below or 0.0,
                                   max_loss=params.convexity_loss or 0.0)
        self.params, self.policy, self.resolution = params, policy, resolution
        self.rows = []
        pairs, _, saddles = label_adjacency(basin_labels, distance)
        widths = near_border_widths(basin_labels, distance, pairs,
                                    params.fusion_reach / resolution)
        cells, on = border_wall_cells(basin_labels, pairs, on_line)
        self.edges = {}
        for (a, b), saddle, (wa, wb), n, k in zip(pairs.tolist(), saddles.tolist(),
                                                  widths.tolist(), cells.tolist(), on.tolist()):
            self._join(a, b, [saddle, wa, wb, n, k])
        self.sides = {}
        if lines is not None:
            for name, kinds in (("sep_open", (0,)), ("sep_ext", (0, 1))):
                self.sides[name] = LineSides(side_counts(basin_labels, lines,
                                                         round(reach / resolution), kinds), n_basins)
        counts = np.bincount(basin_labels[basin_labels >= 0], minlength=n_basins)
        self.cells = {b: int(counts[b]) for b in range(n_basins)}
        self.rooms = None
        if rooms is not None:
            valid = basin_labels >= 0
            n_rooms = int(rooms.max()) + 1
            table = np.bincount(basin_labels[valid].astype(np.int64) * n_rooms + rooms[valid],
                                minlength=n_basins * n_rooms).reshape(n_basins, n_rooms)
            table[:, 0] = 0
            self.rooms = {b: table[b] for b in range(n_basins)}

    def _join(self, a, b, values):
        self.edges.setdefault(a, {})
        self.edges.setdefault(b, {})
        old = self.edges[a].get(b)
        if old is not None:
            values = [max(old[0], values[0]), max(old[1], values[1]), max(old[2], values[2]),
                      old[3] + values[3], old[4] + values[4]]
        self.edges[a][b] = values
        self.edges[b][a] = [values[0], values[2], values[1], values[3], values[4]]

    def features(self, a, b, score, leads_on=None):
        saddle, wa, wb, n, k = self.edges[a][b]
        shape_a, shape_b = self.inner._measure(a), self.inner._measure(b)
        solidity = min(_solidity(shape_a[2], shape_a[0]), _solidity(shape_b[2], shape_b[0]))
        fused = _solidity(_stack(shape_a[2], shape_b[2]), shape_a[0] + shape_b[0])
        area = self.resolution ** 2
        small, large = sorted((self.cells[a] * area, self.cells[b] * area))
        row = {"score": score, "saddle": saddle * self.resolution,
               "width_lo": min(wa, wb) * self.resolution, "width_hi": max(wa, wb) * self.resolution,
               "solidity_loss": solidity - fused,
               "compact": float(self.inner._compact(shape_a) or self.inner._compact(shape_b)),
               "area_small": small, "area_large": large, "border": n * self.resolution / 2,
               "wall": k / max(n, 1)}
        for name, sides in self.sides.items():
            row[name] = sides.separation(a, b)
        row["baseline"] = float(score >= self.params.fusion_ratio
                                and self.inner.allows(a, b, score, leads_on))
        if self.rooms is not None:
            ra, rb = self.rooms[a], self.rooms[b]
            row["truth"] = float(ra.max() > 0 and rb.max() > 0 and ra.argmax() != rb.argmax())
            row["purity"] = min(ra.max() / max(ra.sum(), 1), rb.max() / max(rb.sum(), 1))
        return row

    def continues(self, a, b):
        return self.inner.continues(a, b)

    def allows(self, a, b, score, leads_on=None):
        row = self.features(a, b, score, leads_on)
        row["members"] = (list(self.inner._members.get(a, [a])), list(self.inner._members.get(b, [b])))
        decision = bool(self.policy(row))
        row["decision"] = float(decision)
        self.rows.append(row)
        return decision

    def fused(self, keep, gone):
        self.inner.fused(keep, gone)
        for sides in self.sides.values():
            sides.fused(keep, gone)
        self.cells[keep] += self.cells.pop(gone)
        if self.rooms is not None:
            self.rooms[keep] = self.rooms[keep] + self.rooms.pop(gone)
        del self.edges[keep][gone]
        for other, values in self.edges.pop(gone).items():
            if other == keep:
                continue
            del self.edges[other][gone]
            self._join(keep, other, values)


def baseline_policy(row):
    return bool(row["baseline"])


def run_map(image, params, policy, wall_params=None, floor=0.5, truth_image=None, snap=None,
            snap_reach=1.5):
    """Segment one map with ``policy`` deciding every fusion; returns (labels, recorded rows).

    ``image`` is a benchmark image (read at 0.05 m, free above grey 250) or an
    :class:`segmap.grid.OccupancyGrid` already loaded. With ``snap`` (a tuple
    of piece kinds: 0 openings, 1 extensions) the basins' borders are first
    moved onto those pieces (:func:`segmap.walls.snap_borders`, within
    ``snap_reach`` metres), and the ``wall`` feature counts border cells near
    any of them.
    """
    grid = image if hasattr(image, "cells") else load_map(image, resolution=0.05, free_above=250)
    obstacles = structure_mask(grid, params)
    lines = wall_lines(obstacles, grid.resolution, wall_params)
    pieces = lines.openings | (lines.extensions if snap and 1 in snap else False)
    on_line = near_openings(pieces, grid.resolution, (wall_params or WallParams()).line_distance)
    rooms = None
    if truth_image is not None:
        rooms = ground_truth_rooms(read_ground_truth(truth_image)).astype(np.int64)
    recorders = []

    def factory(basin_labels, distance, n_basins, **_):
        recorder = Recorder(basin_labels, distance, n_basins, params, on_line, rooms,
                            grid.resolution, policy, lines)
        recorders.append(recorder)
        return recorder

    original = api.fuse_by_saddle

    def fuse(partition, pairs, saddles, side_peaks, ratio, convexity=None, *passages, **keywords):
        # The furniture passages (and their own ratio) pass through unchanged; the narrowing
        # rule is left out (the policy decides every border, see the module's docstring).
        keywords.pop("narrowing", None)
        return original(partition, pairs, saddles, side_peaks, min(ratio, floor), convexity,
                        *passages, **keywords)

    adjacency = api.label_adjacency

    def snapped_adjacency(basin_labels, distance, **options):
        if snap:
            snap_borders(basin_labels, lines, round(snap_reach / grid.resolution), snap)
        return adjacency(basin_labels, distance, **options)

    saved = api.ConvexityTest, api.fuse_by_saddle, api.label_adjacency
    api.ConvexityTest, api.fuse_by_saddle, api.label_adjacency = factory, fuse, snapped_adjacency
    try:
        result = api.segment(grid, params)
    finally:
        api.ConvexityTest, api.fuse_by_saddle, api.label_adjacency = saved
    # The last grouping (after the stems) is the one the result comes from.
    run_map.last = (result, lines, on_line, rooms)
    return result.labels, (recorders[-1].rows if recorders else [])


def auc(scores, truth):
    """Area under the ROC curve of ``scores`` ranking true (1) above false (0), ties half."""
    scores, truth = np.asarray(scores, float), np.asarray(truth, bool)
    n_true, n_false = truth.sum(), (~truth).sum()
    if n_true == 0 or n_false == 0:
        return float("nan")
    order = np.argsort(scores, kind="mergesort")
    ranks = np.empty(len(scores))
    sorted_scores = scores[order]
    # Average ranks over ties.
    starts = np.r_[0, np.flatnonzero(sorted_scores[1:] != sorted_scores[:-1]) + 1]
    ends = np.r_[starts[1:], len(scores)]
    for s, e in zip(starts, ends):
        ranks[order[s:e]] = (s + e + 1) / 2.0
    return float((ranks[truth].sum() - n_true * (n_true + 1) / 2) / (n_true * n_false))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kinds", nargs="+", default=["maps", "maps_furnished"])
    parser.add_argument("--maps", nargs="+", help="only these map stems")
    parser.add_argument("--floor", type=float, default=0.5,
                        help="record candidates down to this score (default 0.5)")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    params = resolve_params(ROOT / "configs" / "default.yaml")
    rows = []
    for kind in args.kinds:
        for image in sorted((BENCHMARK / kind).glob("*.png")):
            if args.maps and image.stem not in args.maps:
                continue
            truth = BENCHMARK / "ground_truth" / image.name
            labels, recorded = run_map(image, params, baseline_policy, floor=args.floor,
                                       truth_image=truth)
            scores = evaluate_pair(labels, read_ground_truth(truth))
            for row in recorded:
                rows.append({"kind": kind, "map": image.stem, **row})
            print(f"{kind}/{image.stem}: {len(recorded)} candidates, R {scores['bormann_recall']:.3f} "
                  f"P {scores['bormann_precision']:.3f} MCC {scores['maoris_mcc']:.3f}", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    keys = ["kind", "map", *FEATURES, "baseline", "decision", "truth", "purity"]
    with open(args.out / "features.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, keys, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    report(rows)
    return 0


def report(rows):
    """AUC of each feature (higher = more likely a true boundary), per map and pooled."""
    maps = sorted({(r["kind"], r["map"]) for r in rows})
    signs = {"score": -1, "solidity_loss": 1, "wall": 1, "sep_open": 1, "sep_ext": 1, "border": 1, "saddle": -1,
             "width_lo": 1, "width_hi": 1, "area_small": 1, "area_large": 1, "compact": 1}
    shown = ("score", "solidity_loss", "wall", "sep_open", "sep_ext")
    header = ["map", "n", "true", "base err"] + [f"AUC {f}" for f in shown]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for key in maps + [("all", "pooled")]:
        subset = rows if key[0] == "all" else [r for r in rows if (r["kind"], r["map"]) == key]
        truth = np.array([r["truth"] for r in subset])
        base = np.array([r["baseline"] for r in subset])
        errors = int(((base == 1) & (truth == 1)).sum() + ((base == 0) & (truth == 0)).sum())
        cells = [f"{key[0]}/{key[1]}", str(len(subset)), str(int(truth.sum())), str(errors)]
        for feature in shown:
            values = np.array([signs[feature] * r[feature] for r in subset])
            cells.append(f"{auc(values, truth):.3f}")
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    sys.exit(main())
