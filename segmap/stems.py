"""Stems: narrow, elongated parts of a region that open onto a much wider part.

A corridor that ends in a hall (a dead end, or a stem between two halls) is
as narrow all along as at its mouth, so the clearance density rises steadily
from it into the hall: it has no maximum of its own, the mean-shift carries
it into the hall's basin, and no border is left where it opens out. People
count it as a place of its own. A stem is found as what a morphological
opening of its region takes away: with a disc whose radius is a share
(``stem_ratio``) of the region's widest point, the opening keeps the wide body
and drops the parts narrower than that disc. A dropped part counts as a stem
when it is large (``stem_min_area``) and elongated (``stem_elongation``), so
a doorway's stub, a niche or the corner of a room stays where it is.
The mean-shift then runs again within each stem, which gives it a maximum,
a basin, and a doorway-like border with the body that fusion keeps.
Measured by ``make eval`` on the shared benchmark half (plain maps): MAORIS
MCC mean 0.880 -> 0.895 (Freiburg101 0.61 -> 0.76), F1 0.941 -> 0.954, at
Bormann precision 97.6 -> 97.5; the second grouping costs Freiburg101 about
0.1 s.
"""

import numpy as np
from scipy import ndimage

from .geometry import elongation, opening
from .kernels.labels import label_maxima


def narrow_stems(region_cells, clearance, *, ratio, min_cells, min_elongation):
    """Working cells in the stems of regions.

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
    min_elongation : float
        A stem's area must be at least this many times the square of its
        widest point's diameter (twice its largest ``clearance``).

    Returns
    -------
    ndarray of bool, shape (H, W)
    """
    labels = np.ascontiguousarray(region_cells)
    stems = np.zeros(labels.shape, dtype=bool)
    eight = np.ones((3, 3), dtype=bool)
    for region, box in enumerate(ndimage.find_objects(labels + 1)):
        if box is None:
            continue
        box = tuple(slice(max(0, s.start - 1), s.stop + 1) for s in box)
        mask = labels[box] == region
        if np.count_nonzero(mask) < 2 * min_cells:
            continue
        width = clearance[box]
        radius = ratio * width[mask].max()
        body = opening(mask, radius)
        if np.count_nonzero(body) < min_cells:
            continue
        parts, count = ndimage.label(mask & ~body, eight)
        if count == 0:
            continue
        sizes = np.bincount(parts.ravel(), minlength=count + 1)
        widest = label_maxima(np.ascontiguousarray(width, dtype=np.float64), parts.astype(np.int32), count)
        keep = (sizes >= min_cells) & (elongation(sizes, np.maximum(widest, 0.0)) >= min_elongation)
        keep[0] = False
        stems[box] |= keep[parts]
    return stems

