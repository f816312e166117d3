"""Batch runs over map datasets: discovery, resume, a local worker pool or a Dask
cluster, and the reports (``summary.json``, ``summary.csv``, ``index.html``).

The unit of work is :func:`run_map_task`: one map segmented into its output
folder by :func:`segmap.pipeline.segment_map`, then a thumbnail and a stamp
(``batch.json``) written last. The stamp records the settings and the state of
the input files the outputs were made from, so a later run can tell that a
folder is complete and current and skip it. Every file is written atomically
(:mod:`segmap.writers`), so a run killed at any moment leaves whole files only,
and a folder without a stamp is simply redone.

Output folders mirror each input's path relative to the common root of the
inputs, so ``a/map.yaml`` and ``b/map.yaml`` land in ``OUT/a/map/`` and
``OUT/b/map/``.
"""

import csv
import glob
import html
import io
import json
import multiprocessing
import multiprocessing.connection
import os
import signal
import socket
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from urllib.parse import quote, urlsplit

from PIL import Image

from . import __version__
from .errors import SegmapError
from .io import YAML_SUFFIXES, map_files, referenced_image
from .pipeline import segment_map
from .writers import write_bytes, write_json, write_text

STAMP_NAME = "batch.json"
THUMBNAIL_NAME = "thumbnail.png"
OVERLAY_NAME = "overlay.png"
SUMMARY_JSON = "summary.json"
SUMMARY_CSV = "summary.csv"
INDEX_HTML = "index.html"
#: Names at the top of OUT that a mirrored map folder must not take.
RESERVED_NAMES = frozenset({SUMMARY_JSON, SUMMARY_CSV, INDEX_HTML})

IMAGE_SUFFIXES = (".png", ".pgm")
THUMBNAIL_SIZE = 256
SUMMARY_FIELDS = ("input", "output", "status", "regions", "seconds", "error")
OK, SKIPPED, FAILED = "ok", "skipped", "failed"


# -- discovery -----------------------------------------------------------------
@dataclass(frozen=True)
class MapJob:
    """One map of a batch.

    Attributes
    ----------
    input : pathlib.Path
        The map file as found from the command line (for messages and the summary).
    source : pathlib.Path
        The same file as an absolute path: what the workers read, wherever
        their working directory is.
    output : str
        The output folder relative to OUT, POSIX style (``"a/map"``).
    dependencies : tuple of pathlib.Path
        Absolute paths of the files the outputs are made from: the yaml and its
        image, or the bare image.
    """

    input: Path
    source: Path
    output: str
    dependencies: tuple

    @property
    def size(self):
        """Bytes of the input files, a rough measure of the work, for ordering."""
        total = 0
        for path in self.dependencies:
            try:
                total += path.stat().st_size
            except OSError:
                pass
        return total


def _has_glob(text):
    return any(char in text for char in "*?[")


def _is_hidden(name):
    return name.startswith(".")


def _map_suffixes(images):
    return YAML_SUFFIXES + (IMAGE_SUFFIXES if images else ())


def _walk_folder(folder, suffixes, excluded):
    """Map files below ``folder``, in a stable order, skipping hidden entries and ``excluded``."""
    found = []
    visited = set()
    for root, dirs, files in os.walk(folder, followlinks=True):
        real = os.path.realpath(root)
        # Following links is what users of linked dataset folders expect; the
        # visited set keeps a link loop from recursing forever.
        if real in visited or real in excluded:
            dirs[:] = []
            continue
        visited.add(real)
        dirs[:] = sorted(d for d in dirs if not _is_hidden(d)
                         and os.path.realpath(os.path.join(root, d)) not in excluded)
        for name in sorted(files):
            if not _is_hidden(name) and name.lower().endswith(suffixes):
                found.append(Path(root) / name)
    return found


def discover_maps(inputs, images=False, exclude=()):
    """Map files named by the command-line inputs.

    Parameters
    ----------
    inputs : sequence of str or path
        Files (taken as given), folders (searched recursively for ``*.yaml``,
        and ``*.png``/``*.pgm`` with ``images``) and glob patterns (each match
        treated as if it had been named).
    images : bool
        Also take bare images found in folders. Images that a yaml of the same
        run names are dropped either way: they are that yaml's map.
    exclude : sequence of path
        Folders not to search (the output folder, when it lies inside an input).

    Returns
    -------
    list of (pathlib.Path, pathlib.Path)
        ``(map file, anchor)`` pairs, without duplicates; the anchor is the
        folder the file's output path is mirrored from (the named folder, or a
        named file's parent).

    Raises
    ------
    SegmapError
        When an input names nothing that exists.
    """
    excluded = {os.path.realpath(path) for path in exclude}
    suffixes = _map_suffixes(images)
    found = []
    for argument in inputs:
        text = str(argument)
        if Path(text).exists() or not _has_glob(text):
            paths = [Path(text)]
        else:
            paths = [Path(match) for match in sorted(glob.glob(text, recursive=True))]
        if not paths or not paths[0].exists():
            raise SegmapError("no such file or folder" if not _has_glob(text)
                              else "the pattern matches nothing", text)
        for path in paths:
            if path.is_dir():
                found.extend((file, path) for file in _walk_folder(path, suffixes, excluded))
            else:
                found.append((path, path.parent))
    unique, seen = [], set()
    for path, anchor in found:
        key = os.path.realpath(path)
        if key not in seen:
            seen.add(key)
            unique.append((path, anchor))
    claimed = set()
    for path, _ in unique:
        if path.suffix.lower() in YAML_SUFFIXES:
            image = referenced_image(path)
            if image is not None:
                claimed.add(os.path.realpath(image))
    return [(path, anchor) for path, anchor in unique
            if path.suffix.lower() in YAML_SUFFIXES or os.path.realpath(path) not in claimed]


def plan_jobs(inputs, out, images=False):
    """The jobs of a batch: each map with its mirrored output folder.

    Parameters
    ----------
    inputs : sequence of str or path
        As for :func:`discover_maps`.
    out : path
        The output folder (never searched for maps).
    images : bool
        As for :func:`discover_maps`.

    Returns
    -------
    list of MapJob
        Sorted by output folder.

    Raises
    ------
    SegmapError
        When an input names nothing, or no map is found at all.
    """
    found = discover_maps(inputs, images=images, exclude=[out])
    if not found:
        kinds = "*.yaml, *.png or *.pgm" if images else "*.yaml (add --images for bare PNG/PGM)"
        raise SegmapError(f"no maps found in {', '.join(map(str, inputs))} (looked for {kinds})")
    absolute = [(Path(os.path.abspath(path)), Path(os.path.abspath(anchor))) for path, anchor in found]
    root = Path(os.path.commonpath([str(anchor) for _, anchor in absolute]))
    relative = [path.relative_to(root) for path, _ in absolute]
    outputs = [PurePosixPath(*rel.parent.parts, rel.stem) for rel in relative]
    outputs = _disambiguate(outputs, relative)
    jobs = []
    for (shown, _), (source, _), output in zip(found, absolute, outputs):
        dependencies = tuple(Path(os.path.abspath(path)) for path in map_files(source))
        jobs.append(MapJob(input=shown, source=source, output=str(output),
                           dependencies=dependencies))
    return sorted(jobs, key=lambda job: job.output)


def _disambiguate(outputs, relative):
    """Keep the suffix in the folder name of maps that would share a folder.

    ``testmap.yaml`` beside a bare ``testmap.png`` would both map to
    ``testmap/``; they become ``testmap_yaml/`` and ``testmap_png/``.
    """
    counts = {}
    for output in outputs:
        counts[output] = counts.get(output, 0) + 1
    result = []
    for output, rel in zip(outputs, relative):
        if counts[output] > 1 or (len(output.parts) == 1 and output.name in RESERVED_NAMES):
            output = output.with_name(rel.name.replace(".", "_"))
        result.append(output)
    if len(set(result)) != len(result):
        clash = sorted(o for o in result if result.count(o) > 1)[0]
        raise SegmapError(f"several maps would write to the same output folder {str(clash)!r}")
    return result


# -- resume ----------------------------------------------------------------------
def batch_settings(params, load_options=None, include_timings=True):
    """What, besides the input files, decides a map's outputs; stored in each stamp.

    Parameters
    ----------
    params : Params
    load_options : dict, optional
        Keyword arguments for :func:`segmap.io.load_map`.
    include_timings : bool

    Returns
    -------
    dict
        Plain JSON values (compared with the stamp's after a JSON round trip).
    """
    settings = {"segmap_version": __version__, "params": params.to_dict(),
                "load_options": dict(load_options or {}), "timings": bool(include_timings)}
    return json.loads(json.dumps(settings, default=str))


def file_signatures(paths):
    """Size and modification time (ns) of each file, as stored in a stamp."""
    signatures = []
    for path in paths:
        try:
            stat = os.stat(path)
            signatures.append({"path": str(path), "size": stat.st_size, "mtime_ns": stat.st_mtime_ns})
        except OSError:
            signatures.append({"path": str(path), "size": None, "mtime_ns": None})
    return signatures


def read_stamp(folder):
    """The stamp of an output folder, or ``None`` when it is missing or unreadable."""
    try:
        stamp = json.loads((Path(folder) / STAMP_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return stamp if isinstance(stamp, dict) else None


def current_stamp(job, folder, settings):
    """The stamp of ``folder`` if its outputs are complete and current for ``job``, else ``None``.

    Current means: the stamp was made with the same settings, from input files
    of the same size and modification time, it is newer than each of them (the
    rule make applies), and every file it lists is still there.
    """
    folder = Path(folder)
    stamp = read_stamp(folder)
    if stamp is None or stamp.get("settings") != settings:
        return None
    signatures = file_signatures(job.dependencies)
    if stamp.get("dependencies") != signatures:
        return None
    try:
        stamp_time = (folder / STAMP_NAME).stat().st_mtime_ns
    except OSError:
        return None
    if any(signature["mtime_ns"] is None or signature["mtime_ns"] >= stamp_time
           for signature in signatures):
        return None
    files = stamp.get("files")
    if not isinstance(files, list) or not all(isinstance(name, str) and (folder / name).is_file()
                                              for name in files):
        return None
    return stamp


# -- the per-map task -------------------------------------------------------------
def make_task(job, out, params, load_options, include_timings, settings):
    """The picklable description of one map's work, for a local worker or a Dask worker."""
    return {"source": str(job.source), "folder": str(Path(os.path.abspath(out)) / job.output),
            "dependencies": [str(path) for path in job.dependencies], "params": params,
            "load_options": dict(load_options or {}), "include_timings": bool(include_timings),
            "settings": settings}


def run_map_task(task):
    """Segment one map into its folder, then write its thumbnail and, last, its stamp.

    Parameters
    ----------
    task : dict
        As made by :func:`make_task`.

    Returns
    -------
    dict
        ``status`` (``"ok"`` or ``"failed"``), ``regions``, ``seconds`` and
        ``error`` (the message of a failure, else ``None``). Failures are
        returned, never raised, so one bad map cannot stop a batch.
    """
    start = time.perf_counter()
    folder = Path(task["folder"])
    try:
        # Without a stamp the folder reads as incomplete until this run is done.
        _unlink(folder / STAMP_NAME)
        _remove_stale_temporaries(folder)
        # Signatures taken before reading: if an input changes while it is being
        # segmented, the stamp is stale and the next run redoes the map.
        signatures = file_signatures(task["dependencies"])
        summary = segment_map(task["source"], folder, task["params"], task["load_options"],
                              task["include_timings"])
        write_thumbnail(folder)
        files = sorted(entry.name for entry in os.scandir(folder)
                       if entry.is_file() and not _is_hidden(entry.name) and entry.name != STAMP_NAME)
        write_json(folder / STAMP_NAME, {"settings": task["settings"], "input": task["source"],
                                         "dependencies": signatures, "files": files,
                                         "regions": summary["regions"]})
        return {"status": OK, "regions": summary["regions"],
                "seconds": time.perf_counter() - start, "error": None}
    except SegmapError as error:
        return _failure(str(error), start)
    except Exception as error:  # noqa: BLE001 - a bug on one map must not stop the batch
        return _failure(f"internal error: {type(error).__name__}: {error}", start)


def _failure(message, start=None):
    seconds = 0.0 if start is None else time.perf_counter() - start
    return {"status": FAILED, "regions": None, "seconds": seconds, "error": message}


def _unlink(path):
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def _remove_stale_temporaries(folder):
    # A run killed between mkstemp and rename leaves ".name.XXXX.tmp" behind.
    for path in glob.glob(os.path.join(glob.escape(str(folder)), ".*.tmp")):
        _unlink(path)


def write_thumbnail(folder, size=THUMBNAIL_SIZE):
    """Write a small PNG of the folder's overlay image (nothing when there is none).

    A box filter averages walls into the thumbnail instead of dropping them,
    and a 64-colour palette keeps the file a few kilobytes.
    """
    overlay = Path(folder) / OVERLAY_NAME
    if not overlay.is_file():
        return None
    with Image.open(overlay) as image:
        image = image.convert("RGB")
    image.thumbnail((size, size), Image.Resampling.BOX)
    image = image.quantize(64, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    buffer = io.BytesIO()
    image.save(buffer, format="PNG", optimize=False, compress_level=9)
    write_bytes(Path(folder) / THUMBNAIL_NAME, buffer.getvalue())
    return Path(folder) / THUMBNAIL_NAME


# -- local pool ---------------------------------------------------------------------
def default_jobs():
    """The number of cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def _worker_main(connection, numba_threads, task_function):
    # Ctrl-C reaches the whole process group; the parent decides what to do.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if numba_threads:
        try:
            import numba

            numba.set_num_threads(min(numba_threads, numba.config.NUMBA_NUM_THREADS))
        except (ImportError, ValueError):
            pass
    while True:
        try:
            task = connection.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        try:
            connection.send(task_function(task))
        except (BrokenPipeError, OSError):
            return


class _Worker:
    """One worker process and the task it is running."""

    def __init__(self, context, numba_threads, task_function):
        self.connection, child_end = context.Pipe()
        self.process = context.Process(target=_worker_main, daemon=True,
                                       args=(child_end, numba_threads, task_function))
        self.process.start()
        child_end.close()
        self.index = None

    def give(self, index, task):
        self.index = index
        self.connection.send(task)

    def stop(self):
        try:
            self.connection.send(None)
        except OSError:
            pass
        self.connection.close()

    def kill(self):
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self.connection.close()


def _pool_context():
    # A fork server imports segmap once and forks each worker from it: cheap
    # starts without forking a parent that may run threads (the progress bar).
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["segmap.batch"])
        return context
    return multiprocessing.get_context("spawn")


def run_local(tasks, jobs, on_result, task_function=run_map_task):
    """Run ``tasks`` on ``jobs`` worker processes, calling ``on_result(index, result)`` as each ends.

    Each worker runs one task at a time, so when a worker process dies (a
    crash, the kernel's out-of-memory killer) the parent knows which map it
    was running: that map is reported as failed and a fresh worker takes over.

    Parameters
    ----------
    tasks : sequence
        Task descriptions, in the order to start them.
    jobs : int
        Number of worker processes.
    on_result : callable
        Called in this process with the task's index and its result dict.
    task_function : callable
        The per-task function (picklable, importable by the workers).
    """
    if not tasks:
        return
    jobs = max(1, min(int(jobs), len(tasks)))
    context = _pool_context()
    numba_threads = max(1, default_jobs() // jobs)
    pending = deque(enumerate(tasks))
    workers = []
    try:
        for _ in range(jobs):
            worker = _Worker(context, numba_threads, task_function)
            worker.give(*pending.popleft())
            workers.append(worker)
        while workers:
            waitables = [w.connection for w in workers] + [w.process.sentinel for w in workers]
            ready = set(multiprocessing.connection.wait(waitables))
            for worker in list(workers):
                if worker.connection not in ready and worker.process.sentinel not in ready:
                    continue
                result = None
                try:
                    if worker.connection.poll():
                        result = worker.connection.recv()
                except (EOFError, OSError):
                    result = None
                if result is None:
                    # End of file on the pipe: the worker is gone or going.
                    worker.kill()
                    workers.remove(worker)
                    on_result(worker.index, _failure(_death_message(worker.process.exitcode)))
                    if pending:
                        replacement = _Worker(context, numba_threads, task_function)
                        replacement.give(*pending.popleft())
                        workers.append(replacement)
                    continue
                index = worker.index
                if pending:
                    worker.give(*pending.popleft())
                else:
                    worker.stop()
                    worker.process.join()
                    workers.remove(worker)
                on_result(index, result)
    finally:
        for worker in workers:
            worker.kill()


def _death_message(exitcode):
    if exitcode is not None and exitcode < 0:
        try:
            cause = f"signal {signal.Signals(-exitcode).name}"
        except ValueError:
            cause = f"signal {-exitcode}"
    else:
        cause = f"exit code {exitcode}"
    return f"the worker process died ({cause}) while segmenting this map"


# -- Dask ------------------------------------------------------------------------------
def run_dask(tasks, address, on_result, task_function=run_map_task):
    """Run ``tasks`` on the Dask cluster at ``address``, calling ``on_result(index, result)``.

    The workers run the same per-map task as the local pool; they must see
    the inputs and OUT at the same absolute paths as this machine.

    Raises
    ------
    SegmapError
        When distributed is not installed or the scheduler cannot be reached.
    """
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise SegmapError("--scheduler needs Dask: pip install 'segmap[dask]'") from None
    _check_reachable(address)
    try:
        client = Client(address, timeout="20s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as error:
        raise SegmapError(f"cannot connect to the Dask scheduler at {address}: {error}") from None
    with client:
        count = len(tasks)
        # Higher priority to the tasks listed first (the largest maps).
        futures = {client.submit(task_function, task, pure=False, priority=count - index): index
                   for index, task in enumerate(tasks)}
        for future in as_completed(futures, loop=client.loop):
            index = futures[future]
            try:
                result = future.result()
            except Exception as error:  # noqa: BLE001 - a lost task is that map's failure
                result = _failure(f"the Dask task failed: {type(error).__name__}: {error}")
            if result.get("status") == OK and not (Path(tasks[index]["folder"]) / STAMP_NAME).is_file():
                result = _failure(f"a worker reported success but {tasks[index]['folder']} is not "
                                  "visible here: OUT must be on a path the workers share")
            on_result(index, result)


def _check_reachable(address, seconds=5.0):
    """Fail fast on a tcp:// address nobody listens on (the client would retry for its timeout)."""
    parsed = urlsplit(address if "://" in address else f"tcp://{address}")
    if parsed.scheme != "tcp":
        return
    try:
        port = parsed.port
    except ValueError:
        port = None
    if not parsed.hostname or port is None:
        raise SegmapError(f"--scheduler expects tcp://HOST:PORT, got {address!r}")
    try:
        socket.create_connection((parsed.hostname, port), timeout=seconds).close()
    except OSError as error:
        raise SegmapError(f"cannot connect to the Dask scheduler at {address}: "
                          f"{error.strerror or error}") from None


# -- the batch --------------------------------------------------------------------------
@dataclass
class BatchResult:
    """What a batch did.

    Attributes
    ----------
    rows : list of dict
        One per map, sorted by output folder: ``input``, ``output``, ``status``,
        ``regions``, ``seconds``, ``error``.
    seconds : float
        Wall time of the whole batch.
    """

    rows: list
    seconds: float

    def count(self, status):
        return sum(1 for row in self.rows if row["status"] == status)

    @property
    def failed(self):
        return self.count(FAILED)


def run_batch(inputs, out, params, load_options=None, *, jobs=None, images=False, force=False,
              scheduler=None, include_timings=True, on_row=None, on_start=None):
    """Segment every map found in ``inputs`` into ``out``, then write the reports.

    Parameters
    ----------
    inputs : sequence of str or path
        Files, folders and globs (see :func:`discover_maps`).
    out : path
        Output folder; each map gets ``out/<mirrored path>/``.
    params : Params
    load_options : dict, optional
        Keyword arguments for :func:`segmap.io.load_map`.
    jobs : int, optional
        Local worker processes; default the number of cores. Ignored with ``scheduler``.
    images : bool
        Also take bare PNG/PGM images found in folders.
    force : bool
        Redo maps whose outputs are current.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:port``) to run the maps on.
    include_timings : bool
        Per-stage times in ``segmentation.json``.
    on_row : callable, optional
        Called with each map's summary row as soon as it is known.
    on_start : callable, optional
        Called once with the list of jobs before any runs.

    Returns
    -------
    BatchResult

    Raises
    ------
    SegmapError
        For usage problems: no maps, an input that names nothing, OUT not a
        folder, an unreachable scheduler.
    """
    start = time.perf_counter()
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SegmapError("the output is not a folder", out)
    job_list = plan_jobs(inputs, out, images=images)
    if on_start is not None:
        on_start(job_list)
    settings = batch_settings(params, load_options, include_timings)
    rows = [None] * len(job_list)

    def record(index, result):
        job = job_list[index]
        rows[index] = {"input": str(job.input), "output": job.output, "status": result["status"],
                       "regions": result.get("regions"),
                       "seconds": round(float(result.get("seconds") or 0.0), 6),
                       "error": _without_prefix(result.get("error"), f"{job.source}: ")}
        if on_row is not None:
            on_row(rows[index])

    to_run = []
    for index, job in enumerate(job_list):
        stamp = None if force else current_stamp(job, out / job.output, settings)
        if stamp is not None:
            record(index, {"status": SKIPPED, "regions": stamp.get("regions"), "seconds": 0.0})
        else:
            to_run.append(index)
    # Largest maps first, so that no long map starts last while the other workers idle.
    to_run.sort(key=lambda index: -job_list[index].size)
    tasks = [make_task(job_list[index], out, params, load_options, include_timings, settings)
             for index in to_run]

    def on_result(position, result):
        record(to_run[position], result)

    if tasks:
        if scheduler:
            run_dask(tasks, scheduler, on_result)
        else:
            run_local(tasks, jobs or default_jobs(), on_result)
    result = BatchResult(rows=rows, seconds=time.perf_counter() - start)
    meta = {"segmap_version": __version__, "inputs": [str(path) for path in inputs],
            "scheduler": scheduler, "jobs": None if scheduler else (jobs or default_jobs()),
            "settings": settings}
    write_reports(out, result, meta)
    return result


def _without_prefix(message, prefix):
    # Loader messages start with the file's absolute path; the row names the input already.
    if message and message.startswith(prefix):
        return message[len(prefix):]
    return message


# -- reports -------------------------------------------------------------------------------
def write_reports(out, result, meta=None):
    """Write ``summary.json``, ``summary.csv`` and ``index.html`` into ``out`` (atomically)."""
    out = Path(out)
    counts = {status: result.count(status) for status in (OK, SKIPPED, FAILED)}
    counts["total"] = len(result.rows)
    write_json(out / SUMMARY_JSON, {**(meta or {}), "counts": counts,
                                    "seconds": round(result.seconds, 6), "maps": result.rows})
    write_text(out / SUMMARY_CSV, summary_csv(result.rows))
    write_text(out / INDEX_HTML, index_html(out, result.rows, counts))


def summary_csv(rows):
    """The summary rows as CSV text with a header line."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=SUMMARY_FIELDS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({key: "" if row[key] is None else row[key] for key in SUMMARY_FIELDS})
    return buffer.getvalue()


_STYLE = """
body { font-family: sans-serif; margin: 1.5em; background: #fafafa; color: #222; }
h1 { font-size: 1.3em; }
.sheet { display: flex; flex-wrap: wrap; gap: 12px; }
figure { margin: 0; padding: 8px; width: 272px; background: #fff; border: 1px solid #ddd; }
figure.failed { border-color: #c33; background: #fff4f4; }
figure img { display: block; margin: 0 auto 6px; max-width: 256px; max-height: 256px;
             image-rendering: pixelated; }
figcaption { font-size: 0.8em; overflow-wrap: anywhere; }
.status { font-weight: bold; }
.failed .status { color: #c33; }
.error { white-space: pre-wrap; font-family: monospace; }
.files a { margin-right: 0.5em; }
"""


def _href(*parts):
    return quote(str(PurePosixPath(*parts)))


def _display_size(size):
    # Small maps are shown enlarged (pixelated), so every card is about the same size.
    width, height = size
    scale = THUMBNAIL_SIZE / max(width, height, 1)
    return max(1, round(width * scale)), max(1, round(height * scale))


def index_html(out, rows, counts):
    """An offline contact sheet: each map's thumbnail, linking to its overlay and its files."""
    escape = html.escape
    cards = []
    for row in rows:
        folder = Path(out) / row["output"]
        caption = [f'<span class="status">{escape(row["status"])}</span> '
                   f'<code>{escape(row["output"])}</code>',
                   f'<br>input: {escape(row["input"])}']
        image = ""
        if row["status"] == FAILED:
            caption.append(f'<div class="error">{escape(row["error"] or "")}</div>')
        else:
            caption.append(f'<br>{row["regions"]} regions'
                           + (f', {row["seconds"]:.2f} s' if row["status"] == OK else ""))
            thumbnail = folder / THUMBNAIL_NAME
            if thumbnail.is_file():
                with Image.open(thumbnail) as picture:
                    width, height = _display_size(picture.size)
                target = OVERLAY_NAME if (folder / OVERLAY_NAME).is_file() else THUMBNAIL_NAME
                image = (f'<a href="{_href(row["output"], target)}"><img src="'
                         f'{_href(row["output"], THUMBNAIL_NAME)}" width="{width}" height="{height}" '
                         f'alt="{escape(row["output"], quote=True)}"></a>')
            files = sorted(entry.name for entry in os.scandir(folder)
                           if entry.is_file() and not _is_hidden(entry.name)
                           and entry.name not in (THUMBNAIL_NAME, STAMP_NAME)) if folder.is_dir() else []
            links = " ".join(f'<a href="{_href(row["output"], name)}">{escape(name)}</a>' for name in files)
            caption.append(f'<div class="files">{links}</div>')
        css_class = ' class="failed"' if row["status"] == FAILED else ""
        cards.append(f'<figure{css_class}>{image}<figcaption>{"".join(caption)}</figcaption></figure>')
    heading = (f'{counts["total"]} maps: {counts[OK]} ok, {counts[SKIPPED]} skipped, '
               f'{counts[FAILED]} failed')
    return "\n".join([
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        "<title>segmap batch</title>",
        f"<style>{_STYLE}</style></head><body>",
        f"<h1>segmap batch: {escape(heading)}</h1>",
        f'<p><a href="{SUMMARY_CSV}">{SUMMARY_CSV}</a> <a href="{SUMMARY_JSON}">{SUMMARY_JSON}</a></p>',
        '<div class="sheet">',
        *cards,
        "</div></body></html>",
        "",
    ])
