"""Research tool: leave-one-map-out classifiers of fusion candidates, from border_features.py's table.

Reads out/border_features/features.csv (run tools/border_features.py first)
and compares, map by map with every rule or model fitted on the other nine
maps (plain and furnished of a map are held out together):

* today's decision (score >= 0.8 and the convexity test),
* a wall rule on top of it: refuse while ``wall feature >= w`` and
  ``score < cap``, ``w`` and ``cap`` chosen on the nine maps,
* a logistic regression over the border features with and without the wall
  features (L2-penalised, fitted with scipy; no scikit-learn needed).

A candidate's decision is right when it fuses a pair in one ground-truth
room or keeps apart a pair in different rooms. Counts are over all
candidates the fusion popped under today's decisions (so later candidates
are those of today's run, not of the rule's; tools/wall_eval.py scores the
rules end to end).
"""

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "out" / "border_features" / "features.csv"


def load(path):
    rows = list(csv.DictReader(open(path)))
    for row in rows:
        for key in row:
            if key not in ("kind", "map"):
                row[key] = float(row[key]) if row[key] != "" else float("nan")
    return rows


def design(rows, wall=True, which="sep_ext"):
    columns = [[r["score"] for r in rows],
               [r["solidity_loss"] * r["compact"] for r in rows],
               [r["compact"] for r in rows],
               [np.log(r["area_small"] + 0.1) for r in rows],
               [np.log(r["area_large"] + 0.1) for r in rows]]
    if wall:
        columns += [[r["sep_open"] for r in rows], [r[which] for r in rows]]
    return np.array(columns, dtype=float).T


def fit_logistic(x, y, penalty=1.0):
    mean, scale = x.mean(0), x.std(0) + 1e-9
    z = np.c_[np.ones(len(x)), (x - mean) / scale]

    def loss(w):
        margin = z @ w
        return (np.logaddexp(0, margin) - y * margin).sum() + 0.5 * penalty * (w[1:] ** 2).sum()

    def grad(w):
        p = 1 / (1 + np.exp(-(z @ w)))
        g = z.T @ (p - y)
        g[1:] += penalty * w[1:]
        return g

    w = minimize(loss, np.zeros(z.shape[1]), jac=grad, method="L-BFGS-B").x
    return lambda xs: 1 / (1 + np.exp(-(np.c_[np.ones(len(xs)), (xs - mean) / scale] @ w)))


def wall_rule(rows, w, cap, feature):
    return np.array([r["baseline"] == 1 and not (r[feature] >= w and r["score"] < cap)
                     for r in rows], dtype=float)


def errors(fuse, rows):
    truth = np.array([r["truth"] for r in rows])
    return int(((fuse == 1) & (truth == 1)).sum() + ((fuse == 0) & (truth == 0)).sum())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", type=Path, default=TABLE)
    args = parser.parse_args(argv)
    rows = load(args.table)
    stems = sorted({r["map"] for r in rows})
    grid = [(w, cap) for w in (0.6, 0.7, 0.8, 0.9, 0.95) for cap in (0.87, 0.95, 1.05, 9.0)]
    totals = {}
    print("| held-out map | candidates | today | wall rule (open) | wall rule (ext) | LR no wall | LR wall |")
    print("|---|---|---|---|---|---|---|")
    for stem in stems:
        test = [r for r in rows if r["map"] == stem]
        train = [r for r in rows if r["map"] != stem]
        cells = [stem, str(len(test)), str(errors(np.array([r["baseline"] for r in test]), test))]
        for feature in ("sep_open", "sep_ext"):
            best = min(grid, key=lambda g: (errors(wall_rule(train, *g, feature), train), -g[0], g[1]))
            cells.append(f"{errors(wall_rule(test, *best, feature), test)} (w {best[0]}, cap {best[1]})")
        for wall in (False, True):
            y = np.array([1.0 - r["truth"] for r in train])  # 1 = fuse
            model = fit_logistic(design(train, wall), y)
            fuse = (model(design(test, wall)) >= 0.5).astype(float)
            cells.append(str(errors(fuse, test)))
        for k, value in enumerate(cells[2:]):
            totals[k] = totals.get(k, 0) + int(value.split()[0])
        print("| " + " | ".join(cells) + " |")
    print("| all | " + str(len(rows)) + " | " + " | ".join(str(totals[k]) for k in sorted(totals)) + " |")


if __name__ == "__main__":
    sys.exit(main())
