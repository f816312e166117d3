"""One map from file to output folder: load, segment, write. The unit of work that
``segmap segment`` runs per map and ``segmap batch`` runs per worker."""

import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .api import segment
from .errors import SegmapError
from .io import load_map
from .writers import write_segmentation


def map_stem(map_path):
    """The output folder name of a map: its file name without extension."""
    return Path(map_path).stem


def segment_map(map_path, folder, params, load_options=None, include_timings=True):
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
    segmentation = segment(grid, params)
    write_segmentation(segmentation, folder, include_timings=include_timings)
    return {"input": str(map_path), "output": str(folder), "regions": segmentation.n_regions,
            "seconds": time.perf_counter() - start}


def segment_maps(jobs, params, load_options=None, include_timings=True):
    """Segment maps one after another, writing each one's outputs while the next is segmented.

    The writing (images, planner, graph and path files) runs on a second
    thread: the kernels of both release the interpreter, so on two cores a
    run over many maps takes about the segmentation's time alone.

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
    def finished(job):
        map_path, folder, start, future, regions = job
        try:
            future.result()
        except SegmapError as error:
            return map_path, folder, error
        return map_path, folder, {"input": str(map_path), "output": str(folder),
                                  "regions": regions, "seconds": time.perf_counter() - start}

    with ThreadPoolExecutor(max_workers=1) as writer:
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
