"""Region fusion: joining basins that are parts of one room, hall or corridor.

The mean-shift splits elongated and large open areas into several basins (the
paper's own future work). Two neighbouring parts of one area meet across a
border about as wide as the space on either side of it, while at a doorway
the space widens right behind the border, on one side at least. Measured by
the distance to the nearest obstacle, the *saddle* of a border (its widest
point) is compared with the widest point found within ``fusion_reach`` of the
border on each side:

    score = saddle / max(width_a, width_b)

Pairs are fused, best score first, while the score is at least the fusion
ratio; a fused border keeps the larger saddle and widths of the borders it
is made of. Looking only near the border keeps the test local: a corridor
whose far end opens into a hall is judged by its own width where two of its
pieces meet, and comparing with the peaks of whole regions instead (plain
persistence) either fuses a narrow corridor into every room it opens onto
(lower peak) or never fuses the pieces of a corridor with a wide bay (higher
peak). Tried on the shared benchmark half: mean Bormann recall 91 -> 97.5 at
unchanged precision.
"""

import heapq

import numpy as np

from .kernels.labels import border_cells, near_border_peaks


def fuse_by_saddle(partition, pairs, saddles, side_peaks, ratio):
    """Fuse regions of ``partition`` (in place) while saddle / wider side >= ``ratio``.

    Parameters
    ----------
    partition : segmap.regions.Partition
    pairs, saddles : ndarray
        Touching basin pairs and their saddles (:func:`segmap.regions.label_adjacency`).
    side_peaks : ndarray of float64, shape (len(pairs), 2)
        How wide each side of each border gets (:func:`near_border_widths`).
    ratio : float
        Fusion threshold in (0, 1]; higher fuses less.

    Returns
    -------
    int
        Number of fusions made.
    """
    roots = partition.roots()
    # edges[a][b] = [saddle, width on a's side, width on b's side]
    edges = {}
    for (a, b), saddle, (wa, wb) in zip(roots[pairs].tolist() if len(pairs) else [],
                                         saddles.tolist(), side_peaks.tolist()):
        if a != b:
            _join_edge(edges, a, b, [saddle, wa, wb])
    version = dict.fromkeys(edges, 0)

    def score(a, b):
        saddle, wa, wb = edges[a][b]
        return saddle / max(wa, wb, 1e-12)

    heap = [(-score(a, b), a, b, 0, 0) for a in edges for b in edges[a] if a < b]
    heapq.heapify(heap)
    fused = 0
    while heap:
        negative, a, b, va, vb = heapq.heappop(heap)
        if version.get(a) != va or version.get(b) != vb:
            continue
        if -negative < ratio:
            break
        keep = partition.union(a, b)
        gone = b if keep == a else a
        version.pop(gone)
        version[keep] += 1
        del edges[keep][gone]
        for other, (saddle, w_gone, w_other) in edges.pop(gone).items():
            if other == keep:
                continue
            del edges[other][gone]
            _join_edge(edges, keep, other, [saddle, w_gone, w_other])
        for other in edges[keep]:
            lo, hi = min(keep, other), max(keep, other)
            heapq.heappush(heap, (-score(lo, hi), lo, hi, version[lo], version[hi]))
        fused += 1
    return fused


def _join_edge(edges, a, b, values):
    """Add border values (saddle, a-side width, b-side width) to the edge a-b, keeping maxima."""
    edges.setdefault(a, {})
    edges.setdefault(b, {})
    old = edges[a].get(b)
    if old is not None:
        values = [max(old[0], values[0]), max(old[1], values[1]), max(old[2], values[2])]
    edges[a][b] = values
    edges[b][a] = [values[0], values[2], values[1]]


def near_border_widths(basin_labels, distance, pairs, reach_cells):
    """For each touching pair, the largest distance on each side within ``reach_cells`` of the border.

    Returns
    -------
    ndarray of float64, shape (len(pairs), 2)
        Column 0 for ``pairs[:, 0]``'s side, 1 for ``pairs[:, 1]``'s.
    """
    labels = np.ascontiguousarray(basin_labels)
    cells, others = border_cells(labels)
    own = labels.ravel()[cells].astype(np.int64)
    lo, hi = np.minimum(own, others), np.maximum(own, others)
    base = int(max(pairs.max(), hi.max())) + 1 if len(pairs) else 1
    pair_keys = pairs[:, 0] * base + pairs[:, 1]
    index = np.searchsorted(pair_keys, lo * base + hi)
    index = np.clip(index, 0, len(pair_keys) - 1)
    valid = pair_keys[index] == lo * base + hi
    return near_border_peaks(labels, distance, cells[valid], index[valid],
                             (own[valid] != lo[valid]).astype(np.int64), len(pairs), int(reach_cells))
