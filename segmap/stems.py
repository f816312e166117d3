"""Stems: narrow, elongated parts of a region that open onto a much wider part.

A corridor that ends in a hall (a dead end, or a stem between two halls) is
as narrow all along as at its mouth, so the clearance density rises steadily
from it into the hall: it has no maximum of its own, the mean-shift carries
it into the hall's basin, and no border is left where it opens out. People
count it as a place of its own. A stem is found as what a morphological
opening of its region takes away: with a disc whose radius is a share
(``stem_ratio``) of the region's widest point, the opening keeps the wide body
and drops the parts narrower than that disc. A dropped part counts as a stem
when it is large (the smallest region area) and elongated (:data:`CORRIDOR`), so
a doorway's stub, a niche or the corner of a room stays where it is, and
when it opens onto the body in at most two places (:data:`CORRIDOR_MOUTHS`),
so the network of narrow space between the obstacles of an open field, whose
region's widest point grows with the field, is no stem.
The mean-shift then runs again within each stem, which gives it a maximum,
a basin, and a doorway-like border with the body that fusion keeps.
Measured by ``make eval`` on the shared benchmark half (plain maps): MAORIS
MCC mean 0.880 -> 0.895 (Freiburg101 0.61 -> 0.76), F1 0.941 -> 0.954, at
Bormann precision 97.6 -> 97.5; the second grouping costs Freiburg101 about
0.1 s.
"""

import numpy as np

from .geometry import elongation
from .kernels.labels import (compare_within_labels, count_labels, label_maxima, label_pieces,
                             lookup, mouth_cells, pieces_per_label)


#: A stem is a corridor: its area is at least this many times the square of its widest point's
#: diameter (a corridor piece 6 m long and 1.5 m wide is 4; a door's stub, a niche or a room's
#: corner is about 1).
CORRIDOR = 3.0

#: A corridor has two ends, so a stem opens onto its region's body in at most two places (a dead
#: end in one, a corridor between two halls in two). The narrow space between the rocks of an
#: open field is as large and as narrow, but a network that opens onto the body all around.
CORRIDOR_MOUTHS = 2


def narrow_stems(region_cells, clearance, *, ratio, min_cells, min_elongation=None):
    """Working cells in the stems of regions.

    Every region is opened at once, each by its own disc: a cell of a region
    stays in its body when a disc centre of that region (a cell farther than
    the region's radius from the region's outside) lies within the radius.
    Both distances are measured within the labels
    (:func:`segmap.kernels.labels.compare_within_labels`), so the cost is
    linear in the grid however many regions there are and however far their
    bounding boxes overlap (a ring track's regions each span the whole map).
    A dropped part is a stem when it is large, elongated and opens onto its
    region's body in at most :data:`CORRIDOR_MOUTHS` places (8-connected
    pieces of its cells beside the body).

    Parameters
    ----------
    region_cells : ndarray of int, shape (H, W)
        Region of each working cell, -1 for none.
    clearance : ndarray of float64, shape (H, W)
        Distance of each cell to the nearest obstacle, in cells.
    ratio : float
        Opening radius as a share of the region's largest ``clearance``.
    min_cells : float
        Smallest stem, and smallest body left beside it, in cells.
    min_elongation : float, optional
        A stem's area must be at least this many times the square of its
        widest point's diameter (twice its largest ``clearance``);
        :data:`CORRIDOR` by default.

    Returns
    -------
    ndarray of bool, shape (H, W)
    """
    min_elongation = CORRIDOR if min_elongation is None else min_elongation
    labels = np.ascontiguousarray(region_cells, dtype=np.int32)
    labelled = labels >= 0
    if not labelled.any():
        return np.zeros(labels.shape, dtype=bool)
    clearance = np.ascontiguousarray(clearance, dtype=np.float64)
    n_regions = int(labels.max()) + 1
    sizes = count_labels(labels, n_regions, np.zeros((0, 0), dtype=bool))
    widest = label_maxima(clearance, labels + 1, n_regions)[1:]
    radius = ratio * np.maximum(widest, 0.0)
    centres = compare_within_labels(labels, np.zeros(labels.shape, dtype=bool), True, radius, True)
    body = compare_within_labels(labels, centres, False, radius, False)
    del centres
    body_sizes = count_labels(labels, n_regions, body)
    eligible = (sizes >= 2 * min_cells) & (body_sizes >= min_cells)
    thin = lookup(eligible, labels, False)
    thin &= ~body
    thin_labels = labels.copy()  # in place: one full-size array at a time
    thin_labels[~thin] = -1
    parts, count = label_pieces(thin_labels)
    del thin_labels
    if count == 0:
        return thin
    part_sizes = count_labels(parts, count + 1, np.zeros((0, 0), dtype=bool))
    part_widest = label_maxima(clearance, parts, count)
    keep = (part_sizes >= min_cells) & (elongation(part_sizes, np.maximum(part_widest, 0.0))
                                         >= min_elongation)
    keep[0] = False
    if keep.any():
        del thin
        mouths, n_mouths = label_pieces(mouth_cells(parts, keep, labels, body))
        keep &= pieces_per_label(mouths, n_mouths, parts, count) <= CORRIDOR_MOUTHS
    return lookup(keep, parts, False)
