"""JSON text of the output files whose bulk is lists of points (regions.geojson, paths.json).

``json.dumps`` of such a record first needs every coordinate as a Python
float in a Python list; on a large map that is hundreds of thousands of
objects, and the garbage collector walks them again and again while they
are built. Here the lists' text comes from a kernel
(:func:`segmap.kernels.text.json_point_lists`) and is put into the rest of
the record's text, which ``json.dumps`` writes as before: the same
characters as ``json.dumps`` of the whole record with the lists rounded by
:func:`numpy.round`.
"""

import json
import re

import numpy as np

from .kernels.text import json_point_lists

# json.dumps writes the placeholder string "\x00<k>" as "\u0000<k>"; no other
# string of a record holds a NUL.
_MARK = "\x00"
_TOKEN = re.compile(r'"\\u0000(\d+)"')


def point_list_texts(points, starts, decimals):
    """The JSON text of each list of points ``points[starts[k]:starts[k + 1]]``, rounded to
    ``decimals``; None when a value is not finite or too large for the kernel (json then
    writes the lists)."""
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    text, ends, ok = json_point_lists(points, np.asarray(starts, dtype=np.int64), int(decimals))
    if not ok:
        return None
    text = text.tobytes().decode("ascii")
    return [text[a:b] for a, b in zip(ends[:-1].tolist(), ends[1:].tolist())]


def placeholder(k):
    """The value to put in a record where the ``k``-th raw text of :func:`dumps_with_raw` goes."""
    return _MARK + str(k)


def dumps_with_raw(record, raw):
    """``json.dumps(record)`` (NaN refused) with each :func:`placeholder` ``k`` replaced by
    ``raw[k]``, as UTF-8 bytes ending in a newline."""
    text = json.dumps(record, allow_nan=False)
    return (_TOKEN.sub(lambda found: raw[int(found.group(1))], text) + "\n").encode("utf-8")


def json_bytes(record):
    """``json.dumps(record)`` (NaN refused) as UTF-8 bytes ending in a newline."""
    return (json.dumps(record, allow_nan=False) + "\n").encode("utf-8")
