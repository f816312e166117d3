"""Borders between labels: where two labelled areas touch, and how widely.

Regions and the mean-shift's basins are both label images; the basin graph
the planner searches and the region graph a user sees both have an edge per
pair of labels whose cells are 8-neighbours. :func:`border_pairs` finds those
pairs in one pass over the image, with the best place to cross each border;
:func:`touching_pairs` and :func:`summarise_borders` are its two halves, so a
coarser labelling of the same cells (regions made of basins) is summarised
from the finer one's touching cells without another pass over the image.
"""

import numpy as np

from .kernels.labels import best_in_groups, touching_cells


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
    return summarise_borders(touching_pairs(labels), distance)


def touching_pairs(labels):
    """Every pair of touching cells of different labels, as ``(a, b, cell_a, cell_b, diagonal)``.

    ``a < b`` are the labels of ``cell_a`` and ``cell_b`` (flat indices);
    ``diagonal`` says whether the two are diagonal neighbours.
    """
    first, second, diagonal = touching_cells(np.ascontiguousarray(labels))
    flat = np.ascontiguousarray(labels).ravel()
    return ordered_pairs(flat[first].astype(np.int64), flat[second].astype(np.int64),
                         first, second, diagonal)


def ordered_pairs(label_first, label_second, first, second, diagonal):
    """Touching cells relabelled so that ``a < b``: ``(a, b, cell_a, cell_b, diagonal)``."""
    swap = label_first > label_second
    return (np.where(swap, label_second, label_first), np.where(swap, label_first, label_second),
            np.where(swap, second, first), np.where(swap, first, second), diagonal)


def summarise_borders(pairs, distance):
    """:func:`border_pairs` of the touching cells ``pairs`` (as :func:`touching_pairs` gives them)."""
    a, b, cell_a, cell_b, diagonal = pairs
    if a.size == 0:
        return {"a": np.zeros(0, np.int64), "b": np.zeros(0, np.int64),
                "cell_a": np.zeros(0, np.int64), "cell_b": np.zeros(0, np.int64),
                "clearance": np.zeros(0), "border_cells": np.zeros(0, np.int64)}
    size = np.asarray(distance).size
    flat_distance = np.asarray(distance).ravel()
    clearance = np.minimum(flat_distance[cell_a], flat_distance[cell_b])
    base = int(max(a.max(), b.max())) + 1
    key = a * base + b
    # Of each pair, the touching cells of highest clearance, straight before diagonal, then
    # by cell: one stable sort by pair and a scan of each pair's run.
    best = best_in_groups(np.argsort(key, kind="stable"), key, clearance, diagonal, cell_a, cell_b)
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


