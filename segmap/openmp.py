"""How long numba's idle OpenMP workers spin before they sleep.

An OpenMP worker whose parallel kernel has ended waits for the next one by
spinning on its core before it sleeps: GNU OpenMP (numba's ``omp`` threading
layer) spins 300,000 times by default, a few milliseconds on the 2-core
machines of ``make bench``. The ``segmap`` command works in short kernels
between stretches of Python, and on two Python threads when it writes a map's
outputs (:func:`segmap.writers.render_outputs`), so the workers that
``segment()`` left spinning took the core the writers' second thread needed:
Freiburg52's outputs took 12.7 to 12.9 ms made right after its ``segment()``
on two threads, and 9.4 ms made again at once, in each of two processes.
This module imports nothing heavy, so the command can call it before numba
loads OpenMP.
"""

import os

#: Spins an idle GNU OpenMP worker makes before it sleeps (``GOMP_SPINCOUNT``), set by
#: :func:`shorten_idle_spin`: a third of the library's default. With it the outputs made right
#: after a ``segment()`` took what they take made again (11.8 against 11.6 ms on Freiburg52;
#: the default's 13.9 against 10.3 in the same run), and ``segment()`` over the ten benchmark
#: maps took 1.15 to 1.33 s against the default's 1.31 to 1.35 in four alternating pairs of
#: processes. A spin of 30,000 made f1tenth Silverstone's ``segment()`` slower in three of
#: seven runs; 0 (the passive policy) made Freiburg52's 60 % slower.
IDLE_SPINS = 100_000


def shorten_idle_spin():
    """Have GNU OpenMP's idle workers spin :data:`IDLE_SPINS` times before they sleep.

    Sets ``GOMP_SPINCOUNT``, which the OpenMP library reads when numba first
    loads it (at the first parallel kernel): called later, or where numba's
    threading layer is not GNU OpenMP, it changes nothing. A wait policy the
    user set (``OMP_WAIT_POLICY`` or ``GOMP_SPINCOUNT``) is left as it is.
    The results are the same either way. The ``segmap`` command calls this as
    its entry point, and ``make bench`` where it times what the command does.

    Returns
    -------
    bool
        Whether the variable was set.
    """
    if "OMP_WAIT_POLICY" in os.environ or "GOMP_SPINCOUNT" in os.environ:
        return False
    os.environ["GOMP_SPINCOUNT"] = str(IDLE_SPINS)
    return True
