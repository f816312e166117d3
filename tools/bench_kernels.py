"""`make bench`: the kernels that stand in for SciPy in a segmentation, against SciPy.

``segment()`` and the writers never import scipy.ndimage or scipy.spatial:
four functions of theirs have a kernel of segmap's own that gives the same
answer (``tests/test_library_twins.py`` pins each to its twin). Issue 13 asks
that a hand-written replacement stay only where it saves at least a fifth of
a typical map's run, as ``make bench`` measures it; this is that measure:

* every call a segmentation makes to the four: on each of the ten shared
  benchmark maps (bare images, ``--resolution 0.05 --free-above 250``) one
  ``segment()`` and ``writers.render_outputs()`` with the functions wrapped
  record every call's inputs; each recorded call is then timed with the
  kernel and with SciPy's function (best of ``--repeats``), and the two
  answers compared;
* the import of scipy.ndimage and scipy.spatial in a fresh process that has
  already imported what a ``segmap segment`` process imports;
* a typical map's run: ``segmap segment`` over the ten maps in one process,
  per map (``tools/bench_outputs.py``'s measure), and a one-map command.

Every figure is best-of-N in this run; compare the ratios, not seconds across runs.
"""

import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from segmap import writers  # noqa: E402
from segmap.api import segment  # noqa: E402
from segmap.geometry import convex_hull  # noqa: E402
from segmap.io import load_map  # noqa: E402
from segmap.kernels.labels import components, distance_to_false, gaussian_smooth  # noqa: E402
from bench_outputs import LOAD, benchmark_run, best_of, cli_seconds_per_map  # noqa: E402

OURS = {"distance_to_false": distance_to_false, "components": components,
        "gaussian_smooth": gaussian_smooth, "convex_hull": convex_hull}


def scipy_twins():
    """SciPy's function for each kernel, called as the kernel is called."""
    from scipy import ndimage
    from scipy.spatial import ConvexHull

    eight = np.ones((3, 3), dtype=bool)

    def distance(mask):  # the kernel counts the cells beyond the grid as False
        return ndimage.distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1]

    def smooth(values, sigma, truncate, cval):
        return ndimage.gaussian_filter(np.asarray(values, dtype=np.float64), sigma,
                                       mode="constant", cval=cval, truncate=truncate)

    def hull(points):
        points = np.asarray(points, dtype=np.float64)
        try:
            return ConvexHull(points)
        except Exception:  # Qhull refuses points that enclose no area; the kernel says None
            return None

    return {"distance_to_false": distance,
            "components": lambda mask: ndimage.label(mask, structure=eight)[0],
            "gaussian_smooth": smooth, "convex_hull": hull}


def same_answer(name, ours, theirs):
    if name == "convex_hull":
        if ours is None or theirs is None:
            return ours is None and (theirs is None or theirs.volume < 1e-12)
        return abs(ours.volume - theirs.volume) < 1e-9
    return np.array_equal(ours, theirs)


def recorded_calls(grid, params):
    """Every call of the four functions that one segmentation and its outputs make:
    ``[(name, args), ...]``, the arrays copied as they were passed."""
    calls = []
    patched = []
    # Not inside segmap.kernels: a kernel compiled there now would find a Python function.
    for module in [m for name, m in list(sys.modules.items())
                   if name.startswith("segmap") and not name.startswith("segmap.kernels")
                   and m is not None]:
        for name, func in OURS.items():
            if getattr(module, name, None) is func:
                def wrapper(*args, _name=name, _func=func):
                    calls.append((_name, [np.array(a, copy=True) if isinstance(a, np.ndarray)
                                          else a for a in args]))
                    return _func(*args)
                patched.append((module, name, func))
                setattr(module, name, wrapper)
    try:
        writers.render_outputs(segment(grid, params), include_timings=False)
    finally:
        for module, name, func in patched:
            setattr(module, name, func)
    return calls


def import_seconds(repeats=5):
    """Seconds ``import scipy.ndimage, scipy.spatial`` adds to a process with segmap's imports."""
    code = ("import time, numpy, numba, PIL.Image, networkx, segmap.api, segmap.writers; "
            "t = time.perf_counter(); import scipy.ndimage, scipy.spatial; "
            "print(time.perf_counter() - t)")
    samples = []
    for _ in range(repeats):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, cwd=ROOT)
        samples.append(float(out.stdout.strip()))
    return min(samples)


def one_map_command_seconds(path, repeats=2):
    import tempfile

    segmap = Path(sys.executable).with_name("segmap")
    with tempfile.TemporaryDirectory(prefix="segmap-bench-kernels-") as out:
        command = [str(segmap), "segment", str(path), *sum(
            ([f"--{k.replace('_', '-')}", str(v)] for k, v in LOAD.items()), []),
            "-o", out, "--no-timings"]
        best = np.inf
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True)
            best = min(best, time.perf_counter() - start)
    return best


def recorded_example(name):
    """Small inputs of each function's kind, for warming SciPy up."""
    mask = np.zeros((8, 8), dtype=bool)
    mask[2:6, 2:6] = True
    return {"distance_to_false": (mask,), "components": (mask,),
            "gaussian_smooth": (mask.astype(float), 1.0, 4.0, 1.0),
            "convex_hull": (np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),)}[name]


def main():
    setup = benchmark_run("bench_kernels", __doc__.splitlines()[0])
    if setup is None:
        return
    args, paths, params = setup
    twins = scipy_twins()
    for name, func in twins.items():  # SciPy's first calls pay for its own set-up
        func(*recorded_example(name))

    print(f"segment() and its outputs' calls of the kernels that stand in for SciPy, best of "
          f"{args.repeats} per call, ms per map (ours / SciPy's)")
    names = list(OURS)
    print(f"{'map':<18} " + " ".join(f"{n:>26}" for n in names))
    saved = {n: [] for n in names}
    for path in paths:
        calls = recorded_calls(load_map(path, **LOAD), params)
        row = []
        for name in names:
            mine = theirs = 0.0
            count = 0
            for _, call in (c for c in calls if c[0] == name):
                t_mine, a = best_of(args.repeats, lambda: OURS[name](*call))
                t_theirs, b = best_of(args.repeats, lambda: twins[name](*call))
                if not same_answer(name, a, b):
                    raise SystemExit(f"bench_kernels: {name} and SciPy's twin differ on {path.stem}")
                mine += t_mine
                theirs += t_theirs
                count += 1
            saved[name].append(theirs - mine)
            row.append(f"{count:>3} calls {1000 * mine:6.1f} / {1000 * theirs:6.1f}")
        print(f"{path.stem:<18} " + " ".join(f"{cell:>26}" for cell in row))

    per_map = cli_seconds_per_map(paths, repeats=2)
    one_map = one_map_command_seconds(paths[0])
    imports = import_seconds()
    fifth = per_map / 5
    print(f"\nA replacement pays when it saves at least a fifth of a typical map's run: "
          f"`segmap segment` over the {len(paths)} maps in one process takes {per_map:.3f} s "
          f"per map, so {1000 * fifth:.0f} ms (a one-map command: {one_map:.2f} s)")
    total = 0.0
    for name in names:
        median = statistics.median(saved[name])
        total += median
        print(f"  {name}: with SciPy {1000 * median:+.1f} ms per map (median; "
              f"{100 * median / per_map:+.0f} % of a map's run)")
    print(f"  the import of scipy.ndimage and scipy.spatial: {1000 * imports:.0f} ms once per "
          f"process ({1000 * imports / len(paths):.0f} ms per map over {len(paths)} maps, "
          f"{100 * imports / one_map:.0f} % of a one-map command)")
    # Any one of the four taken from SciPy brings the import: they stand or fall together.
    share = total + imports / len(paths)
    verdict = "keep the kernels" if share >= fifth else "back to SciPy"
    print(f"  any of them from SciPy brings the import, so they go together: "
          f"{1000 * share:+.0f} ms per map in the {len(paths)}-map process "
          f"({100 * share / per_map:.0f} % of its run), {1000 * (total + imports):+.0f} ms of a "
          f"one-map command ({100 * (total + imports) / one_map:.0f} %) -> {verdict}")


if __name__ == "__main__":
    main()
