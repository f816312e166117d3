"""How the C allocator treats the large arrays of a segmentation.

glibc's ``malloc`` gives an allocation larger than its mapping threshold (at
most 32 MB) pages of its own, mapped for it and unmapped when it is freed. A
16 Mpx map's label images and distances are all larger than that, so every
one of them that a stage makes pays its page faults anew, where a 1 Mpx map's
arrays reuse the memory of the arrays freed before them. That made a large
map's cost per cell grow with the map: measured with ``tools/bench_scaling.py``
in three paired runs on the 2-core machine of ``make bench``, the 16 Mpx
scattered field took 0.28, 0.25 and 0.23 s/Mpx with the allocator as it is and
0.24, 0.22 and 0.20 with freed memory kept (the 1 Mpx map 0.19, 0.17, 0.15
against 0.18, 0.15, 0.15), and f1tenth Silverstone's peak over two runs in one
process went from 81 to 75 bytes per cell.
"""

import ctypes
import sys

# mallopt's parameters, from glibc's malloc.h.
_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4
#: The freed memory the heap keeps rather than gives back (mallopt takes an int): in effect all.
_KEEP_FREED_BYTES = 2 ** 31 - 1


def keep_freed_memory():
    """Have the C allocator take large arrays from its heap and keep what is freed for reuse.

    Afterwards no allocation gets pages of its own, and freed memory stays
    with the process for the next arrays to use: the process holds its peak
    memory until it ends, and its peak is no higher (a run holds the same
    arrays either way). The ``segmap`` command calls this as the process's
    entry point, and ``make bench`` in the processes it times; a program
    using the library may call it once, before its first map, or leave the
    allocator as it is (the results are the same).

    Returns
    -------
    bool
        Whether the allocator took the settings: False where it is not
        glibc's (the function is then a no-op).
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_MMAP_MAX, 0)) and bool(mallopt(_M_TRIM_THRESHOLD, _KEEP_FREED_BYTES))
