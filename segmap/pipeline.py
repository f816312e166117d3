"""One map from file to output folder: load, segment, write. The unit of work that
``segmap segment`` runs per map and ``segmap batch`` runs per worker."""

import threading
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager, nullcontext
from pathlib import Path

import numba
import numpy as np

from .api import segment
from .clearance import known_part
from .errors import SegmapError
from .io import load_map, map_files
from .threads import kernels_run_side_by_side
from .writers import write_segmentation

#: Maps of at most this many cells are segmented side by side, one core each, when a run has
#: several: on a map this small the interpreter's share of a run (between the kernels, and most
#: of the outputs) keeps one core at a time busy, so two maps at once finish sooner than two maps
#: one after the other on both cores. A larger map gets every core to itself, which also keeps
#: the memory of a run to one large map's.
SHARED_CORE_CELLS = 8_000_000


def map_stem(map_path):
    """The output folder name of a map: its file name without extension."""
    return Path(map_path).stem


def segment_map(map_path, folder, params, load_options=None, include_timings=True, cores=None):
    """Load ``map_path``, segment it with ``params`` and write its outputs into ``folder``.

    Parameters
    ----------
    map_path : path
        A map.yaml or a bare image.
    folder : path
        Output folder (created if absent).
    params : Params
    load_options : dict, optional
        Keyword arguments for :func:`segmap.io.load_map`.
    include_timings : bool
        Put the per-stage times into ``segmentation.json`` (they are the only
        part of the outputs that differs between runs).
    cores : CoreBudget, optional
        Shared by maps segmented side by side: the segmentation waits for
        the cores its map's size calls for and runs on them.

    Returns
    -------
    dict
        ``input``, ``output``, ``regions`` and ``seconds``.

    Raises
    ------
    SegmapError
        For a map that cannot be read; nothing is written then.
    """
    start = time.perf_counter()
    grid = load_map(map_path, **(load_options or {}))
    # A small building on a mapper's wide unknown canvas costs what the
    # building does (segment() works on the known part), so that sets the cores.
    with nullcontext() if cores is None else cores.for_map(known_part(grid, params).cells.size):
        segmentation = segment(grid, params)
    write_segmentation(segmentation, folder, include_timings=include_timings)
    return {"input": str(map_path), "output": str(folder), "regions": segmentation.n_regions,
            "seconds": time.perf_counter() - start}


def segment_maps(jobs, params, load_options=None, include_timings=True):
    """Segment maps and write their outputs, using every core numba may use.

    With several maps and several cores, maps of at most
    :data:`SHARED_CORE_CELLS` cells are segmented side by side, each on one
    core (as many at once as there are cores), and a larger map waits for
    every core; the maps with the largest files start first. Otherwise (one
    map or one core, or a numba threading layer that cannot run kernels from
    two threads at once: :mod:`segmap.threads`) the maps are segmented one
    after another, each one's outputs written on a second thread while the
    next is segmented, or after it where the layer cannot. The outputs of a
    map are the same either way.

    Parameters
    ----------
    jobs : iterable of (path, path)
        Each map and its output folder.
    params, load_options, include_timings
        As for :func:`segment_map`.

    Yields
    ------
    (map_path, folder, dict or SegmapError)
        In the order of ``jobs``: :func:`segment_map`'s summary, or the error
        that stopped that map (nothing of it is written then).
    """
    jobs = list(jobs)
    cores = numba.get_num_threads()
    if len(jobs) > 1 and cores > 1 and kernels_run_side_by_side():
        yield from _side_by_side(jobs, params, load_options, include_timings, cores)
        return

    def finished(job):
        map_path, folder, start, future, regions = job
        try:
            future.result()
        except SegmapError as error:
            return map_path, folder, error
        return map_path, folder, {"input": str(map_path), "output": str(folder),
                                  "regions": regions, "seconds": time.perf_counter() - start}

    # The writing overlaps the next map's segmentation only where kernels may run side by side.
    with ThreadPoolExecutor(max_workers=1) if kernels_run_side_by_side() else _InThisThread() \
            as writer:
        pending = None
        for map_path, folder in jobs:
            start = time.perf_counter()
            try:
                segmentation = segment(load_map(map_path, **(load_options or {})), params)
            except SegmapError as error:
                if pending is not None:
                    yield finished(pending)
                    pending = None
                yield map_path, folder, error
                continue
            if pending is not None:
                yield finished(pending)
            pending = (map_path, folder, start,
                       writer.submit(write_segmentation, segmentation, folder,
                                     include_timings=include_timings),
                       segmentation.n_regions)
            del segmentation
        if pending is not None:
            yield finished(pending)


class _InThisThread:
    """An executor that runs each job on the calling thread as it is submitted."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def submit(self, func, *args, **kwargs):
        future = Future()
        try:
            future.set_result(func(*args, **kwargs))
        except Exception as error:  # re-raised by future.result(), as a pool's would be
            future.set_exception(error)
        return future


def _side_by_side(jobs, params, load_options, include_timings, cores):
    budget = CoreBudget(cores)

    def run(map_path, folder):
        try:
            return segment_map(map_path, folder, params, load_options, include_timings, budget)
        except SegmapError as error:
            return error

    pool = ThreadPoolExecutor(max_workers=cores)
    try:
        # The largest files start first, so that no long map starts last while the other cores
        # idle; the results still come in the order of the jobs.
        futures = {}
        for index in sorted(range(len(jobs)), key=lambda index: -_file_size(jobs[index][0])):
            futures[index] = pool.submit(run, *jobs[index])
        for index, (map_path, folder) in enumerate(jobs):
            yield map_path, folder, futures[index].result()
    finally:
        # A consumer that stops early (an interrupt, an internal error) starts no further map.
        pool.shutdown(wait=True, cancel_futures=True)


def _file_size(path):
    # A map's size before it is read, as the bytes of its files.
    total = 0
    for name in map_files(path):
        try:
            total += Path(name).stat().st_size
        except OSError:
            pass
    return total


class CoreBudget:
    """The cores of maps segmented side by side, handed out first come, first served (so a
    large map waiting for all of them is not passed over by the small maps after it).

    Parameters
    ----------
    cores : int
    """

    def __init__(self, cores):
        self.cores = cores
        self._free = cores
        self._waiting = deque()
        self._changed = threading.Condition()

    @contextmanager
    def for_map(self, cells):
        """Hold one core for a map of at most :data:`SHARED_CORE_CELLS` cells (the cells
        ``segment()`` works on), every core for a larger one, and run this thread's parallel
        kernels on them meanwhile."""
        count = 1 if cells <= SHARED_CORE_CELLS else self.cores
        ticket = object()
        with self._changed:
            self._waiting.append(ticket)
            self._changed.wait_for(lambda: self._waiting[0] is ticket and self._free >= count)
            self._waiting.popleft()
            self._free -= count
            self._changed.notify_all()
        numba.set_num_threads(count)  # this thread's, not the process's
        try:
            yield
        finally:
            with self._changed:
                self._free += count
                self._changed.notify_all()
