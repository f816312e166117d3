"""Sweep segmap's parameters on the shared benchmark half, in-sample and leave-one-map-out.

For each parameter named (all of tools/swept.yaml by default), every value of
its grid is run on every map, plain and furnished, the others at the preset's
values, and the in-sample figures of each value are printed; then the
out-of-sample figure of choosing among the values: each map scored with the
value chosen on the other maps (tools/loo.py explains the protocol). With
several parameters, the last table scores each held-out map with all its
fold's choices combined, as make eval does for the whole list.

Judge a change on the out-of-sample figure: an in-sample gain that the
leave-one-out choice does not keep was fitted to the ten maps.

    python tools/sweep.py fusion_ratio stem_ratio
    python tools/sweep.py --values fusion_ratio=0.7,0.75,0.8,0.85 --maps office_a lab_ipa NLB
"""

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import loo  # noqa: E402
from segmap.errors import SegmapError  # noqa: E402
from segmap.params import parse_assignment  # noqa: E402


def parse_values(text):
    """``name=v1,v2,...`` with each value read as YAML (0.5, true, null)."""
    name, _, raw = text.partition("=")
    if not raw:
        raise loo.LooError(f"--values expects name=v1,v2,..., got {text!r}")
    return name.strip(), [parse_assignment(f"{name}={item}")[1] for item in raw.split(",")]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", metavar="PARAMETER",
                        help="swept parameters (default: all of the sweep file)")
    parser.add_argument("--values", action="append", default=[], metavar="NAME=V1,V2,...",
                        help="sweep NAME over these values instead of its grid (repeatable)")
    parser.add_argument("--swept", type=Path, default=loo.SWEPT,
                        help="the list of swept parameters (default tools/swept.yaml)")
    parser.add_argument("--config", type=Path, default=loo.CONFIG,
                        help="the preset the sweep varies (default configs/default.yaml)")
    parser.add_argument("--maps", nargs="+", metavar="NAME", help="only these benchmark maps")
    parser.add_argument("-j", "--jobs", type=int, default=2, help="worker processes (default 2)")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    try:
        stems = benchmark_stems(args.maps)
        sweep = loo.read_sweep(args.swept, args.config)
        names = list(args.names)
        for text in args.values:
            name, values = parse_values(text)
            if name not in sweep.base:
                raise loo.LooError(f"segmap has no parameter {name!r}")
            if name not in sweep.grids:  # a parameter outside the list: swept here all the same
                sweep = loo.Sweep(base=sweep.base, grids={**sweep.grids, name: ()},
                                  plateau={**sweep.plateau, name: ((), ())}, fixed=sweep.fixed)
            sweep = sweep.with_values(name, values)
            names.append(name)
        if names:
            sweep = sweep.only(list(dict.fromkeys(names)))
        study = loo.run_study(sweep, stems, jobs=args.jobs, log=loo.log_stderr, robustness=False)
    except (loo.LooError, SegmapError) as error:
        print(f"sweep: error: {error}", file=sys.stderr)
        return 1
    print(f"## Sweep on {len(stems)} maps: in-sample figure of each value, and of the "
          "leave-one-map-out choice\n")
    print("\n".join(loo.sweep_table(study)))
    if len(sweep.grids) > 1:
        print("\n## All these parameters chosen together on the other maps\n")
        print("\n".join(loo.headline_table(study)))
        table, kept = loo.picks_table(study)
        if len(table) > 2:
            print("\nChoices of each fold (· = the preset's value):\n")
            print("\n".join(table))
        if kept:
            print(f"\nKept at the preset's value in every fold: {', '.join(kept)}.")
    print(f"\n{study.runner.cases} map runs in {time.perf_counter() - start:.0f} s "
          f"({args.jobs} workers)")
    return 0


def benchmark_stems(only=None):
    truth = loo.BENCHMARK / "ground_truth"
    if not truth.is_dir():
        raise loo.LooError(f"the benchmark is missing: {truth} (../shared/datasets)")
    stems = sorted(path.stem for path in truth.glob("*.png"))
    if only:
        unknown = sorted(set(only) - set(stems))
        if unknown:
            raise loo.LooError(f"not benchmark maps: {', '.join(unknown)}")
        stems = [stem for stem in stems if stem in only]
    return stems


if __name__ == "__main__":
    sys.exit(main())
