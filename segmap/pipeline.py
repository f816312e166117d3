"""One map from file to output folder: load, segment, write. The unit of work that
``segmap segment`` runs per map and ``segmap batch`` runs per worker."""

import time
from pathlib import Path

from .api import segment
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
