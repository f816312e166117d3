"""`make bench`: how the cost of ``segment()`` grows with the map (issue 13's scaling targets).

Segments the synthetic families of ``tools/synthetic_families.py`` at 500^2,
1000^2, 2000^2 and 4000^2 cells (0.25, 1, 4 and 16 Mpx at 0.05 m) and every
map in ``../shared/datasets/real_maps``, each map in a fresh process of its
own with a time limit, and prints per map the seconds of ``segment()`` per
stage and in total, as seconds per Mpx, and the peak memory in bytes per
cell; then the targets, PASS or FAIL (it always exits 0: a benchmark
reports, the tests assert).

How each map is measured:

* the worker process first segments two small maps, so the numba kernels
  are compiled or loaded from their cache before the clock starts, and has
  the C allocator keep freed memory as the ``segmap`` command does
  (:func:`segmap.allocator.keep_freed_memory`; ``--system-allocator``
  leaves it as it is);
* time: wall seconds around ``segment()``, the best of 3 runs up to 1.5 Mpx
  and of 2 above (no further run once one took 10 s); the per-stage split is
  that run's ``Segmentation.timings``. Every size gets a second run because
  the first run of a map in a process also pays for touching its memory for
  the first time, and the later runs of the same map do not: with one run
  at 16 Mpx and the best of three at 1 Mpx, the ratio of the two would
  compare a cold run with a warm one. The first run's s/Mpx is printed
  beside (``1st/Mpx``);
* memory: the process's peak resident set size during loading and
  segmenting minus its resident size just before the map was loaded (the
  kernel's high-water mark is reset there), divided by the map's cells;
* a map that has not finished within ``--timeout`` seconds of the warm-up's
  end is stopped and shown as "> N s"; the larger sizes of its family are
  then skipped.

Quick runs: ``--families ring_track --sizes 1000 --timeout 30``; ``--families
real`` is the real maps alone. ``--plot docs/scaling.svg`` draws s/Mpx
against map size per family; ``--maps-dir DIR`` keeps the synthetic maps
(ROS yaml + png) for ``segmap segment``.
"""

import argparse
import ctypes
import json
import math
import os
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REAL_MAPS = ROOT.parent / "shared" / "datasets" / "real_maps"
CONFIG = ROOT / "configs" / "default.yaml"
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

import synthetic_families  # noqa: E402

SIZES = (500, 1000, 2000, 4000)
WARM_LIMIT = 600  # seconds allowed for a worker's warm-up (a cold numba cache compiles)
SLOW_RUN = 10.0  # seconds: a run this long is not repeated

# The targets of issue 13, item 2.
MAX_S_PER_MPX = 0.5  # at every size from 1 Mpx up
MIN_MPX_FOR_RATE = 1.0
MAX_GROWTH = 1.3  # 16 Mpx figure over the 1 Mpx figure
RACE_TRACK_SIDE = 2000
MAX_RACE_TRACK_S = 2.0
MAX_BYTES_PER_CELL = 80.0


# ---------------------------------------------------------------------------
# The worker: one map, in a process of its own


def _proc_status(*keys):
    """``VmRSS``/``VmHWM`` and the like from /proc/self/status, in bytes (None where absent)."""
    values = dict.fromkeys(keys)
    try:
        with open("/proc/self/status") as status:
            for line in status:
                name, _, rest = line.partition(":")
                if name in values:
                    values[name] = int(rest.split()[0]) * 1024
    except OSError:
        pass
    return values


def _reset_peak():
    """Reset the kernel's peak-RSS mark to the current RSS; False where it cannot."""
    try:
        with open("/proc/self/clear_refs", "w") as handle:
            handle.write("5")
        return True
    except OSError:
        return False


def _give_back_freed_memory():
    """Return the C heap's free memory to the system (glibc's ``malloc_trim``), where there is one."""
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):
        pass


def _peak_rss(resettable):
    if resettable:
        peak = _proc_status("VmHWM")["VmHWM"]
        if peak is not None:
            return peak
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _emit(**record):
    print(json.dumps(record), flush=True)


def worker(map_path, repeats, system_allocator=False):
    """Segment ``map_path`` ``repeats`` times, printing one JSON line per event.

    The C allocator keeps freed memory as in a ``segmap`` process
    (:func:`segmap.allocator.keep_freed_memory`), unless ``system_allocator``.
    """
    import gc

    from segmap.allocator import keep_freed_memory

    if not system_allocator:
        keep_freed_memory()
    from segmap.openmp import shorten_idle_spin

    shorten_idle_spin()  # as the segmap command does

    from segmap.api import segment
    from segmap.errors import SegmapError
    from segmap.grid import OccupancyGrid
    from segmap.io import load_map
    from segmap.params import resolve_params

    params = resolve_params(CONFIG if CONFIG.exists() else None)
    start = time.perf_counter()
    for family in (synthetic_families.noisy_scan, synthetic_families.scattered):
        segment(OccupancyGrid(family(400), synthetic_families.RESOLUTION), params)
    _emit(event="warm", seconds=time.perf_counter() - start)

    gc.collect()
    # The allocator keeps what the warm-up freed (compiling a kernel frees a lot), and the map's
    # arrays would reuse it without raising the RSS: a small map's peak then read as nothing.
    _give_back_freed_memory()
    baseline = _proc_status("VmRSS")["VmRSS"]
    resettable = _reset_peak()
    try:
        grid = load_map(map_path)
        for _ in range(repeats):
            clock, cpu = time.perf_counter(), time.process_time()
            result = segment(grid, params)
            wall, cpu = time.perf_counter() - clock, time.process_time() - cpu
            peak = _peak_rss(resettable)
            _emit(event="run", wall=wall, cpu=cpu, timings=result.timings, regions=result.n_regions,
                  cells=int(grid.cells.size), shape=list(grid.shape),
                  peak_bytes=None if baseline is None else peak - baseline,
                  peak_since="map load" if resettable else "process start")
            result = None  # free it before the next run, so runs do not stack up
            if wall > SLOW_RUN:
                break
    except SegmapError as error:
        _emit(event="error", message=str(error))


# ---------------------------------------------------------------------------
# The parent: a worker per map, with a time limit


def _read_lines(stream, lines):
    for line in stream:
        lines.put(line)
    lines.put(None)


def _stop(process):
    """End a worker this benchmark started, and its process group, by its pid."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()


def measure(map_path, repeats, timeout, system_allocator=False):
    """Run a worker on ``map_path``; returns a result dict (``status`` ok, timeout or error)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT)] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else []))}
    with tempfile.TemporaryFile("w+") as errors:
        process = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--worker", str(map_path),
             "--repeats", str(repeats)] + (["--system-allocator"] if system_allocator else []),
            stdout=subprocess.PIPE, stderr=errors, text=True, cwd=ROOT, env=env,
            start_new_session=True)
        lines = queue.Queue()
        reader = threading.Thread(target=_read_lines, args=(process.stdout, lines), daemon=True)
        reader.start()
        runs, status, message = [], "ok", None
        deadline = time.monotonic() + WARM_LIMIT
        while True:
            try:
                line = lines.get(timeout=max(deadline - time.monotonic(), 0))
            except queue.Empty:
                status = "timeout" if not runs else "ok"
                _stop(process)
                break
            if line is None:
                process.wait()
                break
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            if record["event"] == "warm":
                deadline = time.monotonic() + timeout
            elif record["event"] == "run":
                runs.append(record)
            elif record["event"] == "error":
                status, message = "error", record["message"]
        if status == "ok" and not runs:
            errors.seek(0)
            tail = errors.read().strip().splitlines()
            status, message = "error", tail[-1] if tail else f"worker exited {process.returncode}"
    result = {"status": status, "message": message, "runs": len(runs), "timeout": timeout}
    if runs:
        best = min(runs, key=lambda run: run["wall"])
        peaks = [run["peak_bytes"] for run in runs if run["peak_bytes"] is not None]
        result.update(wall=best["wall"], first_wall=runs[0]["wall"], cpu=best["cpu"],
                      timings=best["timings"], regions=best["regions"],
                      cells=best["cells"], shape=best["shape"],
                      peak_bytes=max(peaks) if peaks else None, peak_since=best["peak_since"])
    return result


def repeats_for(cells):
    """Best of three where a run is cheap, of two for the larger maps (see the module's notes)."""
    return 3 if cells / 1e6 <= 1.5 else 2


def real_maps():
    return sorted(REAL_MAPS.glob("*/*.yaml")) if REAL_MAPS.is_dir() else []


def is_race_track(name):
    """The f1tenth maps of ``real_maps`` are the race tracks."""
    return name.startswith("f1tenth")


# ---------------------------------------------------------------------------
# Reporting


def per_mpx(result):
    """Seconds per Mpx, or for a map stopped at the limit its lower bound."""
    mpx = result["cells"] / 1e6
    if result["status"] == "timeout":
        return result["timeout"] / mpx
    return result["wall"] / mpx if "wall" in result else None


def dominant_stage(timings):
    stages = {name: seconds for name, seconds in timings.items() if name != "total"}
    name = max(stages, key=stages.get)
    total = sum(stages.values()) or 1.0
    return name, stages[name] / total


def _seconds_text(result):
    if result["status"] == "timeout":
        return f"> {result['timeout']:.0f} s"
    if result["status"] == "skipped":
        return "skipped"
    if result["status"] == "error":
        return "error"
    return f"{result['wall']:.2f}"


def print_details(rows):
    stages = []
    for row in rows:
        for name in row.get("timings", {}):
            if name != "total" and name not in stages:
                stages.append(name)
    print(f"{'map':<26} {'cells':>11} {'Mpx':>6} {'total s':>9} {'s/Mpx':>7} {'1st/Mpx':>7} "
          f"{'cpu/Mpx':>7} {'B/cell':>7} "
          f"{'runs':>4} "
          + " ".join(f"{name[:10]:>10}" for name in stages))
    for row in rows:
        mpx = row["cells"] / 1e6
        rate = per_mpx(row)
        rate_text = "" if rate is None else (f">{rate:.1f}" if row["status"] == "timeout" else f"{rate:.3f}")
        memory = row.get("peak_bytes")
        memory_text = "" if memory is None else f"{memory / row['cells']:.1f}"
        cpu_text = f"{row['cpu'] / mpx:.3f}" if "cpu" in row else ""
        first_text = f"{row['first_wall'] / mpx:.3f}" if "first_wall" in row else ""
        stage_text = " ".join(f"{row['timings'].get(name, 0.0) / mpx:>10.3f}" if "timings" in row
                              else f"{'':>10}" for name in stages)
        height, width = row["shape"]
        print(f"{row['name']:<26} {f'{height}x{width}':>11} {mpx:>6.2f} {_seconds_text(row):>9} "
              f"{rate_text:>7} {first_text:>7} {cpu_text:>7} {memory_text:>7} {row.get('runs', 0):>4} "
              f"{stage_text}")
        if row["status"] == "error":
            print(f"{'':<26} error: {row['message']}")
    print("(s/Mpx: wall seconds of segment() per Mpx, the best run; 1st/Mpx: the first run's; "
          "cpu/Mpx: CPU seconds of all its threads per Mpx, "
          "less swayed by other work on the machine; stage columns: wall seconds per Mpx of each stage; "
          "B/cell: peak RSS while loading and segmenting minus the RSS just before loading, per map cell)")
    if any(row.get("peak_since") == "process start" for row in rows):
        print("(the peak-RSS mark could not be reset here: peaks count from the process start, "
              "warm-up included)")


def print_summary(rows, sizes):
    """Family x size: s/Mpx, the dominant stage and its share, peak bytes per cell."""
    families = [name for name in dict.fromkeys(row["family"] for row in rows) if name != "real"]
    if not families:
        return
    print("\nPer family and size: s/Mpx of segment(), the stage that dominates and its share, "
          "peak bytes per cell")
    print(f"{'family':<16}" + "".join(f"{f'{s}^2 = {s * s / 1e6:g} Mpx':>28}" for s in sizes))
    for family in families:
        cells = []
        for side in sizes:
            row = next((r for r in rows if r["family"] == family and r["side"] == side), None)
            if row is None:
                cells.append("")
            elif row["status"] == "ok":
                stage, share = dominant_stage(row["timings"])
                memory = row.get("peak_bytes")
                memory_text = "" if memory is None else f" {memory / row['cells']:.0f} B"
                cells.append(f"{per_mpx(row):.3f} {stage} {share:.0%}{memory_text}")
            elif row["status"] == "timeout":
                cells.append(f"> {per_mpx(row):.1f} (> {row['timeout']:.0f} s)")
            else:
                cells.append(row["status"])
        print(f"{family:<16}" + "".join(f"{text:>28}" for text in cells))


def check_targets(rows):
    """The targets as (target text, verdict, detail) triples."""
    checks = []

    def verdict(bad, unknown):
        return "FAIL" if bad else "NOT MEASURED" if unknown else "PASS"

    rated = [r for r in rows if r["cells"] / 1e6 >= MIN_MPX_FOR_RATE and r["status"] != "skipped"]
    by_family = {}
    for row in rated:
        by_family.setdefault(row["family"], []).append(row)
    for family, group in by_family.items():
        bad = [r for r in group if per_mpx(r) is not None and per_mpx(r) > MAX_S_PER_MPX]
        unknown = [r for r in group if per_mpx(r) is None]
        worst = max((r for r in group if per_mpx(r) is not None), key=per_mpx, default=None)
        detail = "" if worst is None else f"worst {worst['name']} {_rate_text(worst)} s/Mpx"
        label = "real maps" if family == "real" else family
        checks.append((f"{label}: <= {MAX_S_PER_MPX} s/Mpx from 1 Mpx up", verdict(bad, unknown), detail))

    for family in dict.fromkeys(r["family"] for r in rows):
        small = _at(rows, family, 1000)
        large = _at(rows, family, 4000)
        if small is None or large is None:
            continue
        text = f"{family}: 16 Mpx s/Mpx <= {MAX_GROWTH}x the 1 Mpx figure"
        if small["status"] != "ok" or large["status"] not in ("ok", "timeout"):
            checks.append((text, "NOT MEASURED", f"1 Mpx {small['status']}, 16 Mpx {large['status']}"))
            continue
        ratio = per_mpx(large) / per_mpx(small)
        bound = ">" if large["status"] == "timeout" else ""
        checks.append((text, "FAIL" if ratio > MAX_GROWTH else "PASS", f"{bound}{ratio:.2f}x"))

    tracks = [r for r in rows if (r["family"] == "ring_track" and r.get("side") == RACE_TRACK_SIDE)
              or (r["family"] == "real" and is_race_track(r["name"]))]
    for row in tracks:
        bad = row["status"] == "timeout" and row["timeout"] > MAX_RACE_TRACK_S or (
            row["status"] == "ok" and row["wall"] > MAX_RACE_TRACK_S)
        unknown = row["status"] not in ("ok", "timeout")
        checks.append((f"race track {row['name']}: <= {MAX_RACE_TRACK_S} s", verdict(bad, unknown),
                       f"{_seconds_text(row)} s".replace("s s", "s")))

    measured = [r for r in rows if r.get("peak_bytes") is not None]
    unmeasured = [r for r in rows if r.get("peak_bytes") is None and r["status"] != "skipped"]
    bad = [r for r in measured if r["peak_bytes"] / r["cells"] > MAX_BYTES_PER_CELL]
    worst = max(measured, key=lambda r: r["peak_bytes"] / r["cells"], default=None)
    detail = "" if worst is None else (f"worst {worst['name']} "
                                       f"{worst['peak_bytes'] / worst['cells']:.1f} B/cell")
    if unmeasured:
        detail += f"; {len(unmeasured)} map(s) not measured (stopped or failed)"
    checks.append((f"peak memory <= {MAX_BYTES_PER_CELL:.0f} bytes per cell", verdict(bad, unmeasured),
                   detail))
    return checks


def _code_version():
    """The checkout's commit, marked when segmap/ has changes on top of it."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "segmap"], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + (" + changes" if dirty else "")


def _load_average():
    try:
        return f"{os.getloadavg()[0]:.1f}"
    except OSError:
        return "unknown"


def _rate_text(row):
    rate = per_mpx(row)
    return f"> {rate:.2f}" if row["status"] == "timeout" else f"{rate:.3f}"


def _at(rows, family, side):
    return next((r for r in rows if r["family"] == family and r.get("side") == side), None)


# ---------------------------------------------------------------------------
# The plot: hand-written SVG, so matplotlib need not be a dependency

PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")


def write_plot(rows, path, title=""):
    """s/Mpx against Mpx per family, both axes logarithmic, with the 0.5 s/Mpx target line."""
    points = [(r["cells"] / 1e6, per_mpx(r), r) for r in rows if per_mpx(r) is not None]
    if not points:
        return
    width, height = 760, 480
    left, right, top, bottom = 70, 190, 30, 60
    xs = [p[0] for p in points]
    ys = [p[1] for p in points] + [MAX_S_PER_MPX]
    ys.append(max(ys) * 1.6)  # room for the arrows over the stopped maps
    x_lo, x_hi = math.log2(min(xs)) - 0.3, math.log2(max(xs)) + 0.3
    y_lo = math.floor(math.log10(min(ys)) * 2) / 2
    y_hi = math.ceil(math.log10(max(ys)) * 2) / 2
    if y_hi - y_lo < 1:
        y_hi = y_lo + 1

    def sx(mpx):
        return left + (math.log2(mpx) - x_lo) / (x_hi - x_lo) * (width - left - right)

    def sy(rate):
        return height - bottom - (math.log10(rate) - y_lo) / (y_hi - y_lo) * (height - top - bottom)

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'font-family="sans-serif" font-size="12">',
           f'<rect width="{width}" height="{height}" fill="white"/>',
           f'<text x="{left}" y="{top - 12}" font-size="13">{title}</text>']
    # Axes, ticks and grid.
    x0, x1, y0, y1 = left, width - right, height - bottom, top
    out.append(f'<rect x="{x0}" y="{y1}" width="{x1 - x0}" height="{y0 - y1}" fill="none" stroke="#444"/>')
    for exponent in range(math.ceil(x_lo), math.floor(x_hi) + 1):
        mpx = 2.0 ** exponent
        x = sx(mpx)
        out.append(f'<line x1="{x:.1f}" y1="{y0}" x2="{x:.1f}" y2="{y1}" stroke="#ddd"/>')
        out.append(f'<text x="{x:.1f}" y="{y0 + 16}" text-anchor="middle">{mpx:g}</text>')
    for decade in range(math.floor(y_lo), math.ceil(y_hi) + 1):
        for step in (1, 2, 5):
            rate = step * 10.0 ** decade
            if not y_lo <= math.log10(rate) <= y_hi:
                continue
            y = sy(rate)
            out.append(f'<line x1="{x0}" y1="{y:.1f}" x2="{x1}" y2="{y:.1f}" stroke="#ddd"/>')
            out.append(f'<text x="{x0 - 6}" y="{y + 4:.1f}" text-anchor="end">{rate:g}</text>')
    out.append(f'<text x="{(x0 + x1) / 2}" y="{height - 20}" text-anchor="middle">map size (Mpx, log scale)'
               '</text>')
    out.append(f'<text x="18" y="{(y0 + y1) / 2}" text-anchor="middle" '
               f'transform="rotate(-90 18 {(y0 + y1) / 2})">segment() seconds per Mpx (log scale)</text>')
    target = sy(MAX_S_PER_MPX)
    out.append(f'<line x1="{x0}" y1="{target:.1f}" x2="{x1}" y2="{target:.1f}" stroke="#000" '
               'stroke-dasharray="6 4"/>')
    out.append(f'<text x="{x1 - 4}" y="{target - 5:.1f}" text-anchor="end">'
               f'target {MAX_S_PER_MPX} s/Mpx</text>')

    families = [f for f in dict.fromkeys(r["family"] for r in rows) if f != "real"]
    legend_y = top + 10
    for index, family in enumerate(families):
        colour = PALETTE[index % len(PALETTE)]
        series = sorted((p for p in points if p[2]["family"] == family), key=lambda p: p[0])
        for (m0, r0, _), (m1, r1, row) in zip(series, series[1:]):
            dashes = ' stroke-dasharray="4 3"' if row["status"] == "timeout" else ""
            out.append(f'<line x1="{sx(m0):.1f}" y1="{sy(r0):.1f}" x2="{sx(m1):.1f}" y2="{sy(r1):.1f}" '
                       f'stroke="{colour}" stroke-width="2"{dashes}/>')
        for mpx, rate, row in series:
            stopped = row["status"] == "timeout"
            out.append(_marker(sx(mpx), sy(rate), colour, stopped))
            if stopped:  # an arrow up: the true figure is higher
                x, y = sx(mpx), sy(rate)
                out.append(f'<path d="M{x:.1f},{y - 6:.1f} V{y - 22:.1f} M{x - 4:.1f},{y - 17:.1f} '
                           f'L{x:.1f},{y - 22:.1f} L{x + 4:.1f},{y - 17:.1f}" fill="none" '
                           f'stroke="{colour}" stroke-width="1.5"/>')
        out.append(_marker(x1 + 18, legend_y, colour, False))
        out.append(f'<text x="{x1 + 28}" y="{legend_y + 4}">{family}</text>')
        legend_y += 18
    real = [p for p in points if p[2]["family"] == "real"]
    placed = []  # label positions so far, to keep labels of maps at one spot apart
    for mpx, rate, row in real:
        x, y = sx(mpx), sy(rate)
        stopped = row["status"] == "timeout"
        out.append(f'<path d="M{x:.1f},{y - 5:.1f} L{x + 5:.1f},{y:.1f} L{x:.1f},{y + 5:.1f} '
                   f'L{x - 5:.1f},{y:.1f} Z" fill="{"white" if stopped else "#000"}" stroke="#000"/>')
        if stopped:
            out.append(f'<path d="M{x:.1f},{y - 6:.1f} V{y - 22:.1f} M{x - 4:.1f},{y - 17:.1f} '
                       f'L{x:.1f},{y - 22:.1f} L{x + 4:.1f},{y - 17:.1f}" fill="none" stroke="#000" '
                       'stroke-width="1.5"/>')
        label_y = y + 4
        while any(abs(label_y - other_y) < 11 and abs(x - other_x) < 120 for other_x, other_y in placed):
            label_y += 11
        placed.append((x, label_y))
        out.append(f'<text x="{x + 7:.1f}" y="{label_y:.1f}" font-size="10">{row["name"]}</text>')
    if real:
        out.append(f'<path d="M{x1 + 18},{legend_y - 5} l5,5 l-5,5 l-5,-5 Z" fill="#000"/>')
        out.append(f'<text x="{x1 + 28}" y="{legend_y + 4}">real maps</text>')
        legend_y += 18
    out.append(f'<text x="{x1 + 12}" y="{legend_y + 8}" font-size="10">hollow, arrow: stopped at the</text>')
    out.append(f'<text x="{x1 + 12}" y="{legend_y + 21}" font-size="10">time limit (a lower bound)</text>')
    out.append("</svg>")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(out) + "\n")


def _marker(x, y, colour, hollow):
    fill = "white" if hollow else colour
    return f'<circle cx="{x:.1f}" cy="{y:.1f}" r="4" fill="{fill}" stroke="{colour}" stroke-width="1.5"/>'


# ---------------------------------------------------------------------------


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", nargs="+", metavar="FAMILY",
                        choices=list(synthetic_families.FAMILIES) + ["real"],
                        default=list(synthetic_families.FAMILIES) + ["real"],
                        help="synthetic families, and 'real' for the maps of real_maps "
                             f"(default: all of {', '.join(synthetic_families.FAMILIES)}, real)")
    parser.add_argument("--sizes", nargs="+", type=int, default=list(SIZES), metavar="SIDE",
                        help="image sides in cells of the synthetic maps (default: 500 1000 2000 4000)")
    parser.add_argument("--timeout", type=float, default=60.0,
                        help="seconds a map may take after its worker's warm-up (default 60)")
    parser.add_argument("--plot", type=Path, help="write an SVG of s/Mpx against map size here")
    parser.add_argument("--json", type=Path, help="write the results as JSON here")
    parser.add_argument("--maps-dir", type=Path,
                        help="write the synthetic maps here (ROS yaml + png) and keep them")
    parser.add_argument("--system-allocator", action="store_true",
                        help="leave the C allocator as it is, as a program using the library "
                             "that does not call segmap.allocator.keep_freed_memory (the segmap "
                             "command does)")
    parser.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--repeats", type=int, default=1, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker(args.worker, args.repeats, args.system_allocator)
        return 0

    sizes = sorted(set(args.sizes))
    print(f"segment() scaling, config {CONFIG.name if CONFIG.exists() else 'defaults'}, "
          f"{os.cpu_count()} cores, time limit {args.timeout:g} s per map, C allocator "
          f"{'as the system has it' if args.system_allocator else 'as segmap sets it'}; "
          "each map in a fresh, "
          "warmed-up process")
    load_before = _load_average()
    rows = []
    with tempfile.TemporaryDirectory(prefix="segmap-bench-scaling-") as scratch:
        folder = args.maps_dir or Path(scratch)
        for family in args.families:
            if family == "real":
                continue
            stopped = False
            for side in sizes:
                name = f"{family}_{side}"
                row = {"family": family, "side": side, "name": name, "cells": side * side,
                       "shape": [side, side]}
                if stopped:
                    row.update(status="skipped", message="a smaller size was stopped at the limit")
                else:
                    cells = synthetic_families.FAMILIES[family](side)
                    yaml = synthetic_families.write_ros_map(cells, folder, name)
                    del cells
                    row.update(measure(yaml, repeats_for(side * side), args.timeout,
                                       args.system_allocator))
                    stopped = row["status"] == "timeout"
                rows.append(row)
                print(f"  {name}: {_seconds_text(row)}", flush=True)
        if "real" in args.families:
            maps = real_maps()
            if not maps:
                print(f"  (real maps skipped: {REAL_MAPS.relative_to(ROOT.parent)} is absent)")
            for yaml in maps:
                from segmap.io import load_map

                shape = list(load_map(yaml).shape)
                cells = shape[0] * shape[1]
                row = {"family": "real", "side": None, "name": yaml.parent.name, "cells": cells,
                       "shape": shape}
                row.update(measure(yaml, repeats_for(cells), args.timeout, args.system_allocator))
                rows.append(row)
                print(f"  {row['name']}: {_seconds_text(row)}", flush=True)

    print(f"\nload average (1 min) at the start {load_before}, at the end {_load_average()}, on "
          f"{os.cpu_count()} cores: above that, other work slows the wall figures")
    print_details(rows)
    print_summary(rows, sizes)
    print("\nTargets (issue 13):")
    for text, result, detail in check_targets(rows):
        print(f"  {result:<12} {text}" + (f"  [{detail}]" if detail else ""))
    if args.plot:
        config = CONFIG.relative_to(ROOT) if CONFIG.exists() else "defaults"
        write_plot(rows, args.plot, f"segment() seconds per Mpx, {config}, code {_code_version()}, "
                                    f"{os.cpu_count()} cores, load average {load_before} to "
                                    f"{_load_average()}")
        print(f"plot: {args.plot}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
