"""Borders between labels: where two labelled areas touch, and how widely.

Regions and the mean-shift's basins are both label images; the basin graph
the planner searches and the region graph a user sees both have an edge per
pair of labels whose cells are 8-neighbours. :func:`border_pairs` finds those
pairs in one pass over the image, with the best place to cross each border.
"""

import numpy as np


def border_pairs(labels, distance):
    """The best crossing and the border size of every pair of touching labels.

    Two cells touch when they are 8-neighbours. The best crossing of a pair
    is the touching cell pair of highest clearance (the lower ``distance`` of
    its two cells); ties go to a side-by-side pair over a diagonal one, then
    to the lowest cell index, so the choice is deterministic.

    Parameters
    ----------
    labels : ndarray of int, shape (H, W)
        Labels ``>= 0``; cells below 0 belong to no label.
    distance : ndarray of float, shape (H, W)
        Clearance of each cell.

    Returns
    -------
    dict of ndarray
        One entry per touching pair, sorted by ``(a, b)``: ``a < b`` (labels),
        ``cell_a``, ``cell_b`` (flat indices of the best crossing, ``cell_a``
        labelled ``a``), ``clearance`` (of the crossing) and ``border_cells``
        (cells of either label with an 8-neighbour of the other).
    """
    # Neighbours are found on the flat image, at a fixed offset each, rather
    # than on 2-D slices: comparing contiguous 1-D views and taking indices
    # with flatnonzero is about twice as fast, and border_pairs runs twice on
    # every `segmap segment` run. The parts come in the same order as cells
    # and directions would on slices.
    height, width = labels.shape
    size = labels.size
    flat = np.ascontiguousarray(labels).ravel()
    valid = flat >= 0
    edge = np.ones(labels.shape, dtype=bool)
    edge[:, -1] = False
    valid_not_last = valid & edge.ravel()          # may step to col + 1
    edge[:, -1] = True
    edge[:, 0] = False
    valid_not_first = valid & edge.ravel()         # may step to col - 1
    parts = []
    for offset, diagonal, first_ok in ((1, False, valid_not_last), (width, False, valid),
                                       (width + 1, True, valid_not_last),
                                       (width - 1, True, valid_not_first)):
        if offset <= 0 or offset >= size:
            continue
        touching = (flat[:-offset] != flat[offset:]) & first_ok[:-offset] & valid[offset:]
        ia = np.flatnonzero(touching)
        ib = ia + offset
        la, lb = flat[ia].astype(np.int64), flat[ib].astype(np.int64)
        swap = la > lb
        parts.append((np.where(swap, lb, la), np.where(swap, la, lb),
                      np.where(swap, ib, ia), np.where(swap, ia, ib),
                      np.full(la.shape, diagonal)))
    empty = {"a": np.zeros(0, np.int64), "b": np.zeros(0, np.int64),
             "cell_a": np.zeros(0, np.int64), "cell_b": np.zeros(0, np.int64),
             "clearance": np.zeros(0), "border_cells": np.zeros(0, np.int64)}
    if not parts:
        return empty
    a, b, cell_a, cell_b, diagonal = (np.concatenate(column) for column in zip(*parts))
    if a.size == 0:
        return empty
    flat_distance = np.asarray(distance).ravel()
    clearance = np.minimum(flat_distance[cell_a], flat_distance[cell_b])
    base = int(max(a.max(), b.max())) + 1
    key = a * base + b
    order = np.lexsort((cell_b, cell_a, diagonal, -clearance, key))
    key_sorted = key[order]
    first_of_key = np.flatnonzero(np.r_[True, key_sorted[1:] != key_sorted[:-1]])
    best = order[first_of_key]
    # Border cells: distinct (pair, cell) over both sides of every touching
    # pair, counted per pair from one sort (np.unique hashes, which is slower here).
    distinct = np.sort(np.concatenate([key, key]) * size + np.concatenate([cell_a, cell_b]))
    distinct = distinct[np.r_[True, distinct[1:] != distinct[:-1]]]
    pair_of = distinct // size
    starts = np.flatnonzero(np.r_[True, pair_of[1:] != pair_of[:-1]])
    pair_keys = pair_of[starts]
    border = np.diff(np.r_[starts, pair_of.size])
    assert np.array_equal(pair_keys, key[best])
    return {"a": a[best], "b": b[best], "cell_a": cell_a[best], "cell_b": cell_b[best],
            "clearance": clearance[best], "border_cells": border.astype(np.int64)}


