"""Whether numba's threading layer lets two Python threads run parallel kernels at once.

Numba picks its threading layer at the first parallel kernel. OpenMP and TBB
take launches from several threads; the fallback layer, workqueue (used where
neither library is installed), ends the process when two threads launch
parallel kernels at the same time. Code that overlaps work on two threads
(the output files of one map, the next map's segmentation beside the last
one's writing) asks :func:`kernels_run_side_by_side` first and works on one
thread otherwise, and gives each thread its share of the cores with
:func:`kernel_threads`.
"""

import functools
from contextlib import contextmanager

import numba
import numpy as np


@functools.cache
def kernels_run_side_by_side():
    """True when parallel kernels may be launched from two Python threads at once.

    Asked once per process: the layer cannot change after the first parallel
    kernel, and asking launches one, whose idle OpenMP workers then spin for
    some milliseconds, taking the core a thread about to start needs.
    """
    from .kernels.labels import distance_to_false

    distance_to_false(np.ones((1, 1), dtype=bool))  # makes numba choose its layer
    return numba.threading_layer() in ("omp", "tbb")


@contextmanager
def kernel_threads(count):
    """Run the calling thread's parallel kernels on ``count`` threads (at least one) meanwhile.

    Numba's thread count is the calling thread's own, so this changes no
    other thread's. Two Python threads that each launch kernels on every core
    run slower together than apart on a machine with few cores: each should
    take its share.
    """
    before = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(count), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(before)
