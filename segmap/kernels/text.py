"""Numba kernel of the output files' number text: lists of points as JSON writes them.

regions.geojson and paths.json hold hundreds of thousands of coordinates on
a large map. Built as Python lists for :func:`json.dumps`, each coordinate
is a Python float and each point a list the garbage collector then walks
again and again (on strands_tsc_1701 that was most of regions.geojson's
time). :func:`json_point_lists` writes the same text straight from the
array: each value rounded as :func:`numpy.round` rounds it and spelt as
Python's ``repr`` spells that float (the shortest text that reads back to
it, in exponent form below 1e-4), points as ``[x, y]`` joined by ``", "``.
"""

import numpy as np
from numba import njit

#: The kernel writes values with fewer than 15 significant digits once rounded
#: (below 1e15 units of the last decimal: 1e9 m at 6 decimals), where each
#: decimal reads back to a float of its own, so the shortest text of the rounded
#: float is that decimal; beyond it (and for NaN or infinity) it reports failure
#: and the caller lets json write the list.
MAX_UNITS = 1e15


@njit(cache=True, nogil=True)
def _digit_count(value):
    # Decimal digits of a positive integer.
    digits = 0
    while value > 0:
        digits += 1
        value //= 10
    return digits


@njit(cache=True, nogil=True)
def _write_int(out, at, value):
    # Decimal digits of a non-negative integer.
    if value == 0:
        out[at] = 48
        return at + 1
    digits = _digit_count(value)
    for k in range(digits - 1, -1, -1):
        out[at + k] = 48 + value % 10
        value //= 10
    return at + digits


@njit(cache=True, nogil=True)
def _write_number(out, at, value, decimals, scale):
    # ``repr(float(np.round(value, decimals)))``: the rounded float is the
    # nearest double to units / 10**decimals, and (see MAX_UNITS) its repr is
    # that quotient written out, trailing zeros dropped.
    scaled = np.rint(value * scale)
    negative = scaled < 0 or (scaled == 0 and np.signbit(scaled))
    units = np.int64(abs(scaled))
    if negative:
        out[at] = 45  # "-"
        at += 1
    if units == 0:
        out[at] = 48
        out[at + 1] = 46
        out[at + 2] = 48
        return at + 3
    # Significant digits of ``units`` without its trailing zeros, and the
    # decimal exponent of the first one.
    digits = _digit_count(units)
    exponent = digits - 1 - decimals
    if exponent < -4:
        # repr's exponent form: d[.ddd]e-XX
        mantissa = units
        kept = digits
        while mantissa % 10 == 0:
            mantissa //= 10
            kept -= 1
        first = mantissa
        for _ in range(kept - 1):
            first //= 10
        out[at] = 48 + first
        at += 1
        if kept > 1:
            out[at] = 46
            at += 1
            rest = mantissa - first * 10 ** (kept - 1)
            for k in range(kept - 2, -1, -1):
                out[at + k] = 48 + rest % 10
                rest //= 10
            at += kept - 1
        out[at] = 101  # "e"
        out[at + 1] = 45
        at += 2
        power = -exponent
        if power < 10:
            out[at] = 48
            at += 1
        return _write_int(out, at, power)
    whole = units // np.int64(scale)
    fraction = units - whole * np.int64(scale)
    at = _write_int(out, at, whole)
    out[at] = 46  # "."
    at += 1
    if fraction == 0:
        out[at] = 48
        return at + 1
    width = decimals
    while fraction % 10 == 0:
        fraction //= 10
        width -= 1
    for k in range(width - 1, -1, -1):
        out[at + k] = 48 + fraction % 10
        fraction //= 10
    return at + width


@njit(cache=True, nogil=True)
def json_point_lists(points, starts, decimals):
    """The JSON text of lists of points, as ``json.dumps(np.round(points[a:b], decimals).tolist())``.

    Parameters
    ----------
    points : ndarray of float64, shape (n, 2)
    starts : ndarray of int64, shape (m + 1,)
        List ``k`` is ``points[starts[k]:starts[k + 1]]``.
    decimals : int
        0 to 9.

    Returns
    -------
    text : ndarray of uint8
        The lists' texts one after another (ASCII).
    ends : ndarray of int64, shape (m + 1,)
        List ``k``'s text is ``text[ends[k]:ends[k + 1]]``.
    ok : bool
        False when a value is not finite or too large (:data:`MAX_UNITS`);
        the text is then not written.
    """
    n = points.shape[0]
    ends = np.zeros(starts.shape[0], dtype=np.int64)
    scale = 10.0 ** decimals
    for k in range(n):
        for j in range(2):
            if not (abs(points[k, j]) * scale < MAX_UNITS):
                return np.zeros(0, dtype=np.uint8), ends, False
    # A value takes at most 18 characters (sign, 15 digits, point, a zero),
    # a point 6 more ("[", ", ", "]", ", "), a list 2.
    out = np.empty(n * 42 + starts.shape[0] * 2, dtype=np.uint8)
    at = 0
    for m in range(starts.shape[0] - 1):
        ends[m] = at
        out[at] = 91  # "["
        at += 1
        for k in range(starts[m], starts[m + 1]):
            if k > starts[m]:
                out[at] = 44
                out[at + 1] = 32
                at += 2
            out[at] = 91
            at = _write_number(out, at + 1, points[k, 0], decimals, scale)
            out[at] = 44
            out[at + 1] = 32
            at = _write_number(out, at + 2, points[k, 1], decimals, scale)
            out[at] = 93  # "]"
            at += 1
        out[at] = 93
        at += 1
    ends[starts.shape[0] - 1] = at
    return out[:at].copy(), ends, True
