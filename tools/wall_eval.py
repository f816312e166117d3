"""Research tool: wall-line rules in the fusion decision, scored end to end, in sample and leave-one-map-out.

Each policy decides every fusion through tools/border_features.py's
recording decision object (the ``convexity`` hook of
:func:`segmap.fusion.fuse_by_saddle`); the shared benchmark half is segmented
with configs/default.yaml otherwise and scored with segmap.evaluation
(plain and furnished maps, both against the plain ground truth).

For the leave-one-map-out figures, the policy of the grid that scores best
on the other nine maps (mean of (R + P + MCC) / 3 over their plain and
furnished versions) is the one the held-out map is scored with. It prints
per policy the in-sample means, then the leave-one-map-out means and which
policy each held-out map got. Per-map results go to out/wall_eval/results.csv.
"""

import argparse
import csv
import os
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

BENCHMARK = ROOT.parent / "shared" / "datasets" / "ipa_benchmark"
OUT = ROOT / "out" / "wall_eval"
KINDS = ("maps", "maps_furnished")
FUSION_RATIO = 0.8  # configs/default.yaml's fusion_ratio


def policy_of(name):
    """``name`` -> policy(row) -> bool.

    Names: ``baseline``; ``open:W:CAP``, ``ext:W:CAP``, ``wall:W:CAP`` (refuse
    while that feature >= W and score < CAP); any of them after ``snap0|`` or
    ``snap01|`` (borders moved onto openings, or openings and extensions,
    first: see :func:`snap_of`).
    """
    name = name.split("|")[-1]
    if name == "baseline":
        return lambda row: bool(row["baseline"])
    if name.startswith(("lr@", "lrwall@", "lrlow@", "lrwalllow@")):
        return logistic_policy(name)
    kind, w, cap = name.split(":")
    feature = {"open": "sep_open", "ext": "sep_ext", "wall": "wall"}[kind]
    w, cap = float(w), float(cap)
    return lambda row: bool(row["baseline"]) and not (row[feature] >= w and row["score"] < cap)


def logistic_policy(name):
    """``lr@MAP`` / ``lrwall@MAP``: fuse where tools/border_model.py's logistic model, without or
    with the wall features, fitted on out/border_features/features.csv without MAP's rows (``all``:
    with every map's), says the two parts lie in one room. ``lrlow`` / ``lrwalllow``: the same
    model fitted on, and deciding, only the candidates below the fusion ratio."""
    import border_model as bm

    kind, held_out, *cut = name.split("@")
    cut = float(cut[0]) if cut else 0.5
    rows = [r for r in bm.load(bm.TABLE) if r["map"] not in held_out.split("+")]
    wall = kind.startswith("lrwall")
    if kind.endswith("low"):
        # Only below the fusion ratio, where today's decision never fuses; above it, today's.
        ratio = FUSION_RATIO
        rows = [r for r in rows if r["score"] < ratio]
        model = bm.fit_logistic(bm.design(rows, wall), np.array([1.0 - r["truth"] for r in rows]))
        return lambda row: (bool(row["baseline"]) if row["score"] >= ratio
                            else bool(model(bm.design([row], wall))[0] >= cut))
    model = bm.fit_logistic(bm.design(rows, wall), np.array([1.0 - r["truth"] for r in rows]))
    return lambda row: bool(model(bm.design([row], wall))[0] >= cut)


def snap_of(name):
    """The piece kinds a policy name snaps borders onto, or None."""
    prefix = name.split("|")[0] if "|" in name else ""
    return {"snap0": (0,), "snap01": (0, 1)}.get(prefix)


def score_one(job):
    import border_features as bf
    from segmap.evaluation import evaluate_pair, read_ground_truth
    from segmap.params import resolve_params

    name, kind, stem = job
    params = resolve_params(ROOT / "configs" / "default.yaml")
    truth = BENCHMARK / "ground_truth" / f"{stem}.png"
    labels, _ = bf.run_map(BENCHMARK / kind / f"{stem}.png", params, policy_of(name),
                           snap=snap_of(name))
    result = evaluate_pair(labels, read_ground_truth(truth))
    return name, kind, stem, {key: result[key] for key in ("bormann_recall", "bormann_precision",
                                                           "maoris_mcc")}


def summary(rows):
    recall = 100 * statistics.fmean(r["bormann_recall"] for r in rows)
    precision = 100 * statistics.fmean(r["bormann_precision"] for r in rows)
    mcc = [r["maoris_mcc"] for r in rows]
    return f"{recall:.1f} / {precision:.1f} | {statistics.fmean(mcc):.3f} / {statistics.median(mcc):.3f}"


def map_objective(scores):
    """One map's (R + P + MCC) / 3, on the 0..1 scale."""
    return (scores["bormann_recall"] + scores["bormann_precision"] + scores["maoris_mcc"]) / 3


def objective(results, name, stems):
    return statistics.fmean(map_objective(results[name, kind, stem])
                            for kind in KINDS for stem in stems)


def score_held_out(name_of, stems, jobs):
    """Each map, plain and furnished, segmented with the policy ``name_of(stem)``: {(kind, stem): scores}."""
    jobs_ = [(name_of(stem), kind, stem) for stem in stems for kind in KINDS]
    with ProcessPoolExecutor(jobs) as pool:
        return {(kind, stem): scores for _, kind, stem, scores in pool.map(score_one, jobs_)}


def summary_cells(scored, stems):
    return [summary([scored[kind, stem] for stem in stems]) for kind in KINDS]


def nested_cut(model, cuts, stems, jobs):
    """Leave one map out with the model's cut chosen inside each fold.

    For each held-out map, each cut is scored on each of the other maps with the model fitted
    without both maps, the cut with the best objective over them is taken, and the held-out map
    is segmented with that cut and the model fitted on all the other maps.
    """
    inner = [(f"{model}@{held}+{other}@{cut}", kind, other) for held in stems for other in stems
             if other != held for cut in cuts for kind in KINDS]
    with ProcessPoolExecutor(jobs) as pool:
        inner_scores = {(name, kind, stem): s for name, kind, stem, s in pool.map(score_one, inner)}

    def inner_objective(held, cut):
        return statistics.fmean(map_objective(inner_scores[f"{model}@{held}+{other}@{cut}", kind, other])
                                for other in stems if other != held for kind in KINDS)

    chosen = {held: max(cuts, key=lambda cut: (inner_objective(held, cut), -abs(cut - 0.5)))
              for held in stems}
    scored = score_held_out(lambda held: f"{model}@{held}@{chosen[held]}", stems, jobs)
    cells = summary_cells(scored, stems)
    print(f"| {model}, cut chosen in each fold (nested leave one map out) | {cells[0]} | {cells[1]} |")
    print("cut chosen per held-out map:", ", ".join(f"{stem}: {chosen[stem]}" for stem in stems))
    with open(OUT / "nested.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["held_out", "cut", "kind", "R", "P", "MCC"])
        for stem in stems:
            for kind in KINDS:
                s = scored[kind, stem]
                writer.writerow([stem, chosen[stem], kind, f"{s['bormann_recall']:.5f}",
                                 f"{s['bormann_precision']:.5f}", f"{s['maoris_mcc']:.5f}"])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policies", nargs="+",
                        default=["baseline", "open:0.6:0.95", "open:0.6:9", "open:0.8:0.95",
                                 "open:0.8:9", "ext:0.8:0.87", "ext:0.9:0.87", "ext:0.8:0.95",
                                 "ext:0.9:0.95"])
    parser.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--logistic", nargs="*", metavar="MODEL",
                        help="also these logistic models of tools/border_model.py, end to end and "
                             "leave one map out (run tools/border_features.py first): lr or lrwall "
                             "(without or with the wall features), optionally @CUT, the probability "
                             "from which they fuse (0.5); as policies, lr@all and lrwall@all[@CUT] "
                             "are the models fitted on every map")
    parser.add_argument("--nested-cut", metavar="MODEL",
                        help="lr, lrwall, lrlow or lrwalllow with its cut chosen inside each fold "
                             "among --cuts")
    parser.add_argument("--cuts", nargs="+", type=float, default=[0.5, 0.6, 0.7, 0.8])
    args = parser.parse_args(argv)
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    stems = sorted(p.stem for p in (BENCHMARK / "ground_truth").glob("*.png"))
    jobs = [(name, kind, stem) for name in args.policies for kind in KINDS for stem in stems]
    results = {}
    with ProcessPoolExecutor(args.jobs) as pool:
        for name, kind, stem, scores in pool.map(score_one, jobs):
            results[name, kind, stem] = scores
    OUT.mkdir(parents=True, exist_ok=True)
    with open(OUT / "results.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["policy", "kind", "map", "R", "P", "MCC"])
        for (name, kind, stem), s in sorted(results.items()):
            writer.writerow([name, kind, stem, f"{s['bormann_recall']:.5f}",
                             f"{s['bormann_precision']:.5f}", f"{s['maoris_mcc']:.5f}"])
    print("| policy | plain R / P | plain MCC mean / median | furnished R / P | furnished MCC mean / median |")
    print("|---|---|---|---|---|")
    for name in args.policies:
        cells = [summary([results[name, kind, stem] for stem in stems]) for kind in KINDS]
        print(f"| {name} (in sample) | {cells[0]} | {cells[1]} |")
    if args.logistic:
        # End to end, leave one map out: each map segmented with the model fitted on the others.
        for kind_of_model in args.logistic:
            kind_name, _, cut = kind_of_model.partition("@")
            scored = score_held_out(lambda stem: f"{kind_name}@{stem}" + (f"@{cut}" if cut else ""),
                                    stems, args.jobs)
            cells = summary_cells(scored, stems)
            print(f"| {kind_of_model}, fitted on the other maps (leave one map out) | {cells[0]} | {cells[1]} |")
    if args.nested_cut:
        nested_cut(args.nested_cut, args.cuts, stems, args.jobs)
    chosen = {}
    for stem in stems:
        train = [s for s in stems if s != stem]
        chosen[stem] = max(args.policies, key=lambda name: (objective(results, name, train),
                                                             name == "baseline"))
    cells = [summary([results[chosen[stem], kind, stem] for stem in stems]) for kind in KINDS]
    print(f"| leave-one-map-out choice | {cells[0]} | {cells[1]} |")
    print("chosen per held-out map:", ", ".join(f"{stem}: {chosen[stem]}" for stem in stems))
    return 0


if __name__ == "__main__":
    sys.exit(main())
