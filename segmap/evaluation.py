"""Scoring a segmentation against a ground-truth room map.

Three families of metrics, all computed from overlap tables (``np.bincount``
over combined label keys), never by looping over pixels:

* the Bormann et al. recall and precision of ipa_room_segmentation, in both its
  forms (mean of per-room / per-segment ratios, and pooled pixel ratios);
* the per-zone "MCC" of MAORIS's evaluation code, quirks included
  (:func:`maoris_mcc`);
* a clean metric of our own: one-to-one Hungarian matching on IoU, the mean
  IoU of the matches, the F1 of matches at IoU >= 0.5, and the adjusted Rand
  index over the ground truth's free pixels.

Besides these, :func:`label_change` compares two segmentations of one map
(the share of cells whose region changes, regions matched one to one), to
measure how much a perturbation of the map moves the result.

The first two reproduce the published evaluation code as described in the
project's METRICS.md (sections 1.1 and 1.2) so that our figures can stand
beside the published ones; the third is what we trust.

Conventions
-----------
A *segmentation* is a 2-D integer label image, 0 = no segment.  A
*ground truth* is the grey image a person drew (``uint8``): grey > 250 is
free, black lines split the free space into rooms.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError
from scipy import ndimage
from scipy.optimize import linear_sum_assignment

from .errors import SegmapError

FREE_ABOVE = 250
"""Ground-truth grey values strictly above this are free (``cv::threshold(.., 250, ..)``)."""

MIN_AREA = 100
"""Rooms and segments of this many pixels or fewer are dropped by the Bormann metric."""

IOU_THRESHOLD = 0.5
"""A Hungarian match counts as a hit for the F1 when its IoU is at least this."""

MAORIS_MAX_LABEL = 255
"""MAORIS works on 8-bit images: zone values saturate here."""

_EIGHT = np.ones((3, 3), dtype=bool)

# OpenCV's cvtColor(RGB2GRAY) in 14-bit fixed point: round(0.299 R + 0.587 G + 0.114 B).
_LUMA_WEIGHTS = (4899, 9617, 1868)
_LUMA_SHIFT = 14

METRIC_KEYS = (
    "bormann_recall",
    "bormann_precision",
    "bormann_recall_pooled",
    "bormann_precision_pooled",
    "maoris_mcc",
    "mean_iou",
    "f1",
    "ari",
    "segments",
    "rooms",
)
"""The keys of :func:`evaluate_pair`'s result, in report order."""


@dataclass(frozen=True, eq=False)
class Segmentation:
    """A segmentation as the metrics need it.

    Parameters
    ----------
    labels : ndarray of int64, shape (H, W)
        0 = no segment, every other value one segment.
    grey : ndarray of uint8, shape (H, W)
        The 8-bit image MAORIS's evaluation would see for the same input: the
        luminance of a colour image, or the labels saturated at 255 (see
        :func:`read_segmentation`). Only :func:`maoris_mcc` uses it.
    source : str, optional
        Where it was read from, for messages.
    """

    labels: np.ndarray
    grey: np.ndarray
    source: str | None = None

    @property
    def shape(self):
        return self.labels.shape


# --------------------------------------------------------------------------- reading


def _open_image(path):
    path = Path(path)
    if not path.exists():
        raise SegmapError("no such file", path)
    if path.is_dir():
        raise SegmapError("is a folder, expected an image", path)
    try:
        with Image.open(path) as image:
            image.load()
            return image.copy()
    except (UnidentifiedImageError, OSError, ValueError) as error:
        raise SegmapError(f"cannot read image ({error})", path) from error


def luminance(rgb):
    """Grey value of RGB pixels as OpenCV's ``cvtColor(.., COLOR_RGB2GRAY)`` computes it.

    OpenCV's weights 0.299, 0.587, 0.114 in 14-bit fixed point, rounded to the
    nearest 8-bit value: ``(4899 R + 9617 G + 1868 B + 8192) >> 14``. Grey
    pixels (R = G = B) keep their value exactly.

    Why this conversion: it is the one under the benchmark's reference MCC
    values (they agree within 0.0005 on every map). Reading a colour PNG with
    ``imread(.., IMREAD_GRAYSCALE)`` goes through libpng's own conversion,
    which truncates instead of rounding; on the ipa Voronoi outputs that
    merges other colour pairs and moves MAORIS's MCC by up to 0.065. On grey
    pixels, such as every pixel of the benchmark's ground truth, both agree.

    Parameters
    ----------
    rgb : ndarray of uint8, shape (..., 3)

    Returns
    -------
    ndarray of uint8, shape (...)
    """
    rgb = np.asarray(rgb)
    wr, wg, wb = _LUMA_WEIGHTS
    total = (wr * rgb[..., 0].astype(np.uint32) + wg * rgb[..., 1].astype(np.uint32)
             + wb * rgb[..., 2].astype(np.uint32) + (1 << (_LUMA_SHIFT - 1)))
    return (total >> _LUMA_SHIFT).astype(np.uint8)


def _grey_of(image, path):
    """8-bit grey of a PIL image the way OpenCV reads one as grey: alpha dropped (not
    composited), colour by :func:`luminance`, 16 bits cut to their high byte."""
    mode = image.mode
    if mode in ("1", "L", "LA"):
        return np.asarray(image.convert("L"), dtype=np.uint8)
    if mode.startswith("I"):
        values = np.asarray(image).astype(np.int64)
        if values.min(initial=0) < 0 or values.max(initial=0) > 0xFFFF:
            raise SegmapError(f"unsupported {mode} image with values outside 0..65535", path)
        return (values >> 8).astype(np.uint8)
    if mode in ("P", "PA", "RGB", "RGBA", "RGBX"):
        return luminance(np.asarray(image.convert("RGB")))
    raise SegmapError(f"unsupported image mode {mode}", path)


def read_grey(path):
    """Read an image as 8-bit grey, like OpenCV's ``imread(path, IMREAD_GRAYSCALE)``.

    Colour pixels are converted by :func:`luminance` (see there for how that
    differs from libpng's truncating conversion; on grey pixels it does not).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    ndarray of uint8, shape (H, W)

    Raises
    ------
    SegmapError
        If the file is missing or is not a readable image.
    """
    return _grey_of(_open_image(path), path)


def read_ground_truth(path):
    """Read a ground-truth image of the ipa benchmark's kind as 8-bit grey.

    The benchmark's evaluation reads it with ``imread(.., CV_8U)`` (= grey), so
    this is :func:`read_grey`; the rooms are :func:`ground_truth_rooms` of it.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    ndarray of uint8, shape (H, W)
    """
    return read_grey(path)


def segmentation_from_labels(labels, source=None):
    """Wrap an integer label image (0 = none) as a :class:`Segmentation`.

    The grey image MAORIS would see is the labels saturated at 255, which is
    what its ``convertTo(CV_8U)`` of an in-memory label image does.

    Parameters
    ----------
    labels : array_like of int, shape (H, W)
        Non-negative labels.
    source : str, optional
    """
    labels = np.asarray(labels)
    if labels.ndim != 2 or labels.dtype.kind not in "biu":
        raise SegmapError("a label image must be a 2-D integer array", source)
    labels = labels.astype(np.int64)
    if labels.size and labels.min() < 0:
        raise SegmapError("negative labels", source)
    grey = np.minimum(labels, MAORIS_MAX_LABEL).astype(np.uint8)
    return Segmentation(labels=labels, grey=grey, source=source)


def segmentation_from_colours(rgb, source=None):
    """Wrap a colour-coded image (each distinct colour a segment, black none).

    Parameters
    ----------
    rgb : array_like of uint8, shape (H, W, 3) or (H, W, 4)
        An alpha channel, if any, is ignored (as OpenCV's imread ignores it).
    source : str, optional

    Returns
    -------
    Segmentation
        ``labels`` numbers the colours 1..N in increasing order of their packed
        ``0xRRGGBB`` value; ``grey`` is their :func:`luminance`, so two colours
        of equal luminance are one zone for :func:`maoris_mcc`, as in MAORIS.
    """
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] not in (3, 4) or rgb.dtype != np.uint8:
        raise SegmapError("a colour image must be an (H, W, 3|4) uint8 array", source)
    rgb = rgb[..., :3]
    packed = (rgb[..., 0].astype(np.int64) << 16) | (rgb[..., 1].astype(np.int64) << 8) \
        | rgb[..., 2].astype(np.int64)
    values, inverse = np.unique(packed.ravel(), return_inverse=True)
    labels = inverse.reshape(packed.shape).astype(np.int64)
    if values.size == 0 or values[0] != 0:  # no black: colours start at 1
        labels += 1
    return Segmentation(labels=labels, grey=luminance(rgb), source=source)


def read_segmentation(path):
    """Read a segmentation from a label image, a colour-coded image or a ``segment`` folder.

    * A folder must hold ``labels.png`` (what ``segmap segment`` writes per map).
    * A grey image (8- or 16-bit, e.g. ``labels.png``) is a label image: each
      value one segment, 0 none.
    * A colour or palette image is colour-coded: each distinct RGB colour one
      segment, black none; alpha is ignored.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Segmentation

    Raises
    ------
    SegmapError
        If the file or ``labels.png`` is missing or unreadable.
    """
    path = Path(path)
    if path.is_dir():
        labels_png = path / "labels.png"
        if not labels_png.is_file():
            raise SegmapError("folder has no labels.png (not a segment output)", path)
        path = labels_png
    image = _open_image(path)
    mode = image.mode
    if mode in ("1", "L", "LA"):
        return segmentation_from_labels(np.asarray(image.convert("L")), source=str(path))
    if mode.startswith("I"):
        values = np.asarray(image)
        if values.size and values.min() < 0:
            raise SegmapError("label image has negative values", path)
        return segmentation_from_labels(values, source=str(path))
    if mode in ("P", "PA", "RGB", "RGBA", "RGBX"):
        return segmentation_from_colours(np.asarray(image.convert("RGB")), source=str(path))
    raise SegmapError(f"unsupported image mode {mode} for a segmentation", path)


def as_segmentation(seg):
    """Accept a :class:`Segmentation`, a 2-D label array or an (H, W, 3|4) colour array."""
    if isinstance(seg, Segmentation):
        return seg
    array = np.asarray(seg)
    if array.ndim == 3:
        return segmentation_from_colours(array)
    return segmentation_from_labels(array)


# --------------------------------------------------------------------------- helpers


def _compact(labels):
    """Renumber labels to 0..N keeping 0 as 0; return ``(ids, N)``."""
    labels = np.asarray(labels)
    if labels.size == 0:
        return labels.astype(np.int64), 0
    top = int(labels.max())
    if top < (1 << 20):
        present = np.bincount(labels.ravel(), minlength=top + 1) > 0
        present[0] = False
        lut = np.cumsum(present)
        return lut[labels], int(lut[-1])
    values, inverse = np.unique(labels.ravel(), return_inverse=True)
    ids = inverse.reshape(labels.shape)
    if values[0] != 0:
        ids = ids + 1
    return ids, int(values.size - (values[0] == 0))


def _contingency(a, n_a, b, n_b):
    """``table[i, j]`` = number of pixels with ``a == i`` and ``b == j`` (ids 0..n)."""
    keys = a.ravel().astype(np.int64) * (n_b + 1) + b.ravel()
    return np.bincount(keys, minlength=(n_a + 1) * (n_b + 1)).reshape(n_a + 1, n_b + 1)


def _check_shapes(seg_shape, gt_shape):
    if tuple(seg_shape) != tuple(gt_shape):
        raise SegmapError(
            f"segmentation is {seg_shape[1]}x{seg_shape[0]} px but the ground truth is "
            f"{gt_shape[1]}x{gt_shape[0]} px")


def _ratio(num, den):
    return float(num) / float(den) if den else float("nan")


def _mean(values):
    values = np.asarray(values, dtype=float)
    return float(values.mean()) if values.size else float("nan")


def free_components(gt_grey):
    """8-connected components of the ground truth's free pixels (grey > 250).

    This is what ipa's evaluation gets by flood-filling (8-connectivity, zero
    tolerance) from each still-unfilled free pixel in raster order; scipy's
    labelling numbers the components in the same raster order.

    Parameters
    ----------
    gt_grey : ndarray of uint8, shape (H, W)

    Returns
    -------
    labels : ndarray of int32, shape (H, W)
        0 outside the free space, 1..K per component.
    count : int
    """
    free = np.asarray(gt_grey) > FREE_ABOVE
    labels, count = ndimage.label(free, structure=_EIGHT)
    return labels, int(count)


def ground_truth_rooms(gt_grey, min_area=MIN_AREA):
    """The ground-truth rooms, exactly as ipa's evaluation builds them (METRICS.md 1.1).

    A room is an 8-connected component of pixels with grey > 250 (strictly);
    rooms of ``min_area`` pixels or fewer are dropped.

    Parameters
    ----------
    gt_grey : ndarray of uint8, shape (H, W)
    min_area : int
        Rooms must have more than this many pixels.

    Returns
    -------
    ndarray of int32, shape (H, W)
        0 = not in a room, 1..K = room, numbered in raster order.
    """
    labels, count = free_components(gt_grey)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    keep = sizes > min_area
    keep[0] = False
    lut = np.where(keep, np.cumsum(keep), 0).astype(np.int32)
    return lut[labels]


# --------------------------------------------------------------------------- Bormann


def bormann_scores(seg_labels, rooms, min_area=MIN_AREA):
    """Recall and precision of ipa_room_segmentation (Bormann et al. 2016), as coded.

    Follows ``EvaluationSegmentation::computePrecisionRecall`` (METRICS.md 1.1):

    * every non-zero label is a segment; segments of ``min_area`` px or fewer
      are dropped; a segment's size counts *all* its pixels, also those outside
      every room (walls, the ground truth's border lines, dropped mini rooms);
    * matching is max-overlap, not one-to-one: each segment takes its
      best-overlapping room and each room its best-overlapping segment,
      independently;
    * ``precision`` = mean over segments of best overlap / segment size,
      ``recall`` = mean over rooms of best overlap / room size. ipa calls these
      the "micro" forms (its naming is swapped against the usual one);
    * ``precision_pooled`` = sum of best overlaps / sum of segment sizes, and
      ``recall_pooled`` likewise over rooms: ipa's "macro" forms.

    The paper's table is the mean over maps of the "micro" (mean-of-ratios)
    forms. A value with nothing to average over (no segment, no room) is NaN.

    Parameters
    ----------
    seg_labels : ndarray of int, shape (H, W)
        0 = no segment.
    rooms : ndarray of int, shape (H, W)
        :func:`ground_truth_rooms` of the ground truth.
    min_area : int

    Returns
    -------
    dict
        ``recall``, ``precision``, ``recall_pooled``, ``precision_pooled``.
    """
    seg_ids, n_seg = _compact(seg_labels)
    room_ids, n_rooms = _compact(rooms)
    _check_shapes(seg_ids.shape, room_ids.shape)
    table = _contingency(seg_ids, n_seg, room_ids, n_rooms)
    return _bormann_from_table(table, min_area)


def _bormann_from_table(table, min_area):
    seg_sizes = table[1:].sum(axis=1)
    kept = table[1:][seg_sizes > min_area]
    kept_sizes = seg_sizes[seg_sizes > min_area]
    overlaps = kept[:, 1:]
    room_sizes = table[:, 1:].sum(axis=0)
    n_kept, n_rooms = overlaps.shape
    best_for_seg = overlaps.max(axis=1) if n_rooms else np.zeros(n_kept, dtype=np.int64)
    best_for_room = overlaps.max(axis=0) if n_kept else np.zeros(n_rooms, dtype=np.int64)
    return {
        "recall": _mean(best_for_room / np.maximum(room_sizes, 1)) if n_rooms else float("nan"),
        "precision": _mean(best_for_seg / kept_sizes) if n_kept else float("nan"),
        "recall_pooled": _ratio(best_for_room.sum(), room_sizes.sum()),
        "precision_pooled": _ratio(best_for_seg.sum(), kept_sizes.sum()),
    }


# --------------------------------------------------------------------------- MAORIS


def maoris_ground_truth(gt_grey):
    """The ground-truth zones as MAORIS's ``segment_Ground_Truth`` makes them (METRICS.md 1.2).

    Steps, and why the scipy equivalents match OpenCV's:

    1. ``gt > 250`` as 0/255, eroded once with a 3x3 rectangle. OpenCV's
       default border for erosion is "+infinity", i.e. the image edge never
       erodes: ``binary_erosion(.., border_value=1)``.
    2. ``findContours(RETR_CCOMP)`` then, for each top-level contour,
       ``drawContours(value=k, FILLED, hierarchy)``. Under RETR_CCOMP the top
       level holds the outer border of *every* 8-connected white component,
       including an island standing inside another component's hole; the
       second level holds only hole borders, which have no children. Drawing a
       top-level contour filled with its hierarchy draws it with its holes
       (even-odd fill, hole borders being the component's own pixels), so it
       paints exactly the pixels of that component: its holes stay 0, and an
       island inside a hole is not painted by the surrounding component but by
       its own top-level contour with its own value. The result is therefore
       the 8-connected labelling of the white pixels, black left 0.
    3. The values: OpenCV links each newly found contour in front of its
       siblings, so the top-level chain runs in *reverse* order of discovery,
       and discovery is the raster order of each component's first pixel. The
       k-th component of that chain gets ``min(k, 255)`` (the image is 8-bit,
       so all components from the 255th on share the value 255).
    4. ``dilate`` once with a 3x3 rectangle (grey dilation = 3x3 maximum,
       the border never wins), so where two zones come within one pixel the
       higher value wins.

    Parameters
    ----------
    gt_grey : ndarray of uint8, shape (H, W)

    Returns
    -------
    ndarray of uint8, shape (H, W)
        0 = background, 1..255 = zone.
    """
    white = np.asarray(gt_grey) > FREE_ABOVE
    white = ndimage.binary_erosion(white, structure=_EIGHT, border_value=1)
    components, count = ndimage.label(white, structure=_EIGHT)
    drawing = np.zeros(white.shape, dtype=np.uint8)
    if count:
        # scipy numbers components in raster order of their first pixel (see the
        # tests); the contour chain runs the other way round.
        value = np.zeros(count + 1, dtype=np.uint8)
        value[1:] = np.minimum(np.arange(count, 0, -1), MAORIS_MAX_LABEL)
        drawing = value[components]
    return ndimage.maximum_filter(drawing, size=3, mode="constant", cval=0)


@dataclass(frozen=True)
class MaorisEntry:
    """One entry of MAORIS's per-zone list: an association, or an unmatched zone (all zero)."""

    seg: int | None
    gt: int | None
    tp: int = 0
    fp: int = 0
    fn: int = 0
    tn: int = 0
    precision: float = 0.0
    recall: float = 0.0
    mcc: float = 0.0


def maoris_entries(seg_grey, gt_zones):
    """MAORIS's ``compareImagesUnbiased``: the per-zone list its MCC is the mean of.

    Parameters
    ----------
    seg_grey : ndarray of uint8, shape (H, W)
        The segmentation as MAORIS sees it (:attr:`Segmentation.grey`); 0 = none.
    gt_zones : ndarray of uint8, shape (H, W)
        :func:`maoris_ground_truth` of the ground truth.

    Returns
    -------
    entries : list of MaorisEntry
        The associations in the order they were made, then one zero entry per
        occurrence of a non-associated GT zone in a segment zone's candidate list
        (``seg`` is the segment zone whose list it came from, ``gt`` the zone).
    n : int
        Number of pixels labelled in both images.

    Notes
    -----
    See :func:`maoris_mcc` for the procedure. Ties in the descending sorts are
    broken by the smaller zone value (the C++ sorts leave them unspecified).
    """
    seg = np.asarray(seg_grey)
    gt = np.asarray(gt_zones)
    _check_shapes(seg.shape, gt.shape)
    if seg.dtype != np.uint8 or gt.dtype != np.uint8:
        raise SegmapError("MAORIS images must be 8-bit")
    both = (seg > 0) & (gt > 0)
    n = int(both.sum())
    overlap = np.bincount(seg[both].astype(np.int64) * 256 + gt[both],
                          minlength=256 * 256).reshape(256, 256)
    seg_size = overlap.sum(axis=1)
    gt_size = overlap.sum(axis=0)

    candidates = {}
    for s in np.flatnonzero(seg_size):
        row = overlap[s]
        gs = np.flatnonzero(row)
        candidates[int(s)] = [int(g) for g in gs[np.argsort(-row[gs], kind="stable")]]
    order = sorted(candidates, key=lambda s: (-overlap[s, candidates[s][0]], s))

    entries = []
    associated = set()
    for s in order:
        cand = candidates[s]
        # C++: the walk stops at the first free GT zone, or runs out on the last
        # candidate, and the pair is appended either way.
        g = next((g for g in cand if g not in associated), cand[-1])
        associated.add(g)
        tp = int(overlap[s, g])
        fp = int(seg_size[s]) - tp
        fn = int(gt_size[g]) - tp
        tn = n - (fp - int(gt_size[g]))  # as coded; correct would be n - tp - fp - fn
        denominator = float(tp + fp) * float(tp + fn) * float(tn + fp) * float(tn + fn)
        mcc = (float(tp) * tn - float(fp) * fn) / np.sqrt(denominator) if denominator else 0.0
        entries.append(MaorisEntry(
            seg=s, gt=g, tp=tp, fp=fp, fn=fn, tn=tn,
            precision=_ratio(tp, tp + fp), recall=_ratio(tp, tp + fn), mcc=float(mcc)))
    for s in candidates:  # every non-associated candidate, once per list it is in
        entries.extend(MaorisEntry(seg=s, gt=g) for g in candidates[s] if g not in associated)
    # non-associated segment zones would follow, but every zone in the list has at
    # least one candidate, so the loop above always associates it.
    return entries, n


def maoris_mcc(seg_grey, gt_grey):
    """The per-zone "MCC" of MAORIS's evaluation (Mielle et al. 2018), as coded.

    This is *not* a textbook Matthews correlation coefficient. It reproduces
    ``compareImagesUnbiased`` (METRICS.md 1.2) so that our values can stand
    beside MAORIS's published ones; do not compare it with an MCC from elsewhere.

    Procedure:

    1. The ground truth becomes zones by :func:`maoris_ground_truth`
       (threshold, erode, one value per 8-connected component, dilate).
    2. Only pixels labelled in *both* images are scored (``n`` of them); zone
       sizes are counted on those pixels only.
    3. Greedy association: each segment zone lists the GT zones it overlaps by
       decreasing overlap; zones are visited by decreasing largest overlap, and
       each takes its first candidate not yet taken. When all its candidates are
       taken, it still takes its *last* candidate (a loop quirk), so a GT zone
       can be matched more than once and no segment zone stays unmatched.
    4. Every non-associated GT zone is added with MCC 0 once per segment zone
       whose candidate list holds it (duplicates).
    5. Per association: ``tp`` = overlap, ``fp = |s| - tp``, ``fn = |g| - tp``,
       ``tn = n - (fp - |g|)`` as coded, and
       ``mcc = (tp tn - fp fn) / sqrt((tp+fp)(tp+fn)(tn+fp)(tn+fn))``.
    6. The map's value is the mean over that list.

    Differences from a textbook per-zone MCC: unlabelled pixels of either image
    are ignored rather than counted as errors (a method that labels only the
    easy part of the free space is not hurt); TN exceeds the true count by
    ``2 |g|``, which, TN dominating, pulls the value towards
    ``sqrt(precision * recall)`` of the zone; the association is greedy and can
    reuse a GT zone; unmatched GT zones are counted once per touching segment
    zone; and both images are 8-bit, so zone values beyond 255 merge, as do
    colours of equal luminance (:attr:`Segmentation.grey`).

    Parameters
    ----------
    seg_grey : ndarray of uint8, shape (H, W)
        The segmentation as MAORIS sees it: :attr:`Segmentation.grey`.
    gt_grey : ndarray of uint8, shape (H, W)
        The ground-truth grey image (not yet prepared).

    Returns
    -------
    float
        Mean over the per-zone list; NaN if no pixel is labelled in both.
    """
    entries, _ = maoris_entries(seg_grey, maoris_ground_truth(gt_grey))
    return _mean([entry.mcc for entry in entries])


# --------------------------------------------------------------------------- our own


def matching_scores(seg_labels, rooms, min_area=MIN_AREA, iou_threshold=IOU_THRESHOLD):
    """One-to-one matching of segments to rooms: mean IoU and F1 (our own metric).

    Segments are the non-zero labels of more than ``min_area`` px (the same
    cut the Bormann metric makes, so tiny specks are neither matched nor
    counted); rooms are :func:`ground_truth_rooms`. IoU uses whole pixel sets:
    a segment's pixels on walls or on the ground truth's dividing lines are in
    its union with a room, so bleeding into walls costs IoU. The Hungarian
    method (``linear_sum_assignment``) pairs segments and rooms one-to-one so
    that the sum of IoU is largest; pairs with IoU 0 are not matches.

    * ``mean_iou`` = sum of the matched IoUs / number of rooms: every room
      counts, an unmatched room counts as 0, unmatched segments do not enter
      (they cost F1 instead). NaN if there is no room.
    * ``f1`` = 2 TP / (segments + rooms), TP = matches with IoU >= ``iou_threshold``,
      i.e. the harmonic mean of TP/segments and TP/rooms; NaN if both are 0.

    Parameters
    ----------
    seg_labels : ndarray of int, shape (H, W)
    rooms : ndarray of int, shape (H, W)
    min_area : int
    iou_threshold : float

    Returns
    -------
    dict
        ``mean_iou``, ``f1``, ``matches`` (TP), ``segments``, ``rooms`` (the
        counts entering the F1).
    """
    seg_ids, n_seg = _compact(seg_labels)
    room_ids, n_rooms = _compact(rooms)
    _check_shapes(seg_ids.shape, room_ids.shape)
    return _matching_from_table(_contingency(seg_ids, n_seg, room_ids, n_rooms),
                                min_area, iou_threshold)


def _matching_from_table(table, min_area, iou_threshold):
    seg_sizes = table[1:].sum(axis=1)
    keep = seg_sizes > min_area
    overlaps = table[1:, 1:][keep].astype(float)
    seg_sizes = seg_sizes[keep].astype(float)
    room_sizes = table[:, 1:].sum(axis=0).astype(float)
    n_seg, n_rooms = overlaps.shape
    iou = overlaps / (seg_sizes[:, None] + room_sizes[None, :] - overlaps) if overlaps.size \
        else overlaps
    matched = np.zeros(0)
    if iou.size:
        rows, cols = linear_sum_assignment(iou, maximize=True)
        matched = iou[rows, cols]
        matched = matched[matched > 0]
    hits = int((matched >= iou_threshold).sum())
    return {
        "mean_iou": _ratio(matched.sum(), n_rooms),
        "f1": _ratio(2 * hits, n_seg + n_rooms),
        "matches": hits,
        "segments": int(n_seg),
        "rooms": int(n_rooms),
    }


def adjusted_rand_index(seg_labels, gt_grey):
    """Adjusted Rand index of the segmentation over the ground truth's free pixels.

    The pixels scored are those with ground-truth grey > 250. Their true
    classes are the 8-connected free components (all of them: the 100 px cut
    of the Bormann metric does not apply, every free pixel is scored). Their
    predicted classes are the segment labels; a free pixel the segmentation
    leaves unlabelled (0) is a class of its own, a singleton, so it agrees with
    no other pixel: leaving space unlabelled costs like splitting it into
    specks, and it is never rewarded as one big "none" segment would be.
    Labels on non-free pixels do not enter.

    Parameters
    ----------
    seg_labels : ndarray of int, shape (H, W)
    gt_grey : ndarray of uint8, shape (H, W)

    Returns
    -------
    float
        1 for identical partitions, about 0 for chance agreement; 1 when both
        partitions are trivially equal (all one class, or all singletons); NaN
        with fewer than two free pixels.
    """
    seg_labels = np.asarray(seg_labels)
    gt_grey = np.asarray(gt_grey)
    _check_shapes(seg_labels.shape, gt_grey.shape)
    truth, n_truth = free_components(gt_grey)
    free = truth > 0
    seg_ids, n_seg = _compact(seg_labels[free])
    table = _contingency(seg_ids, n_seg, truth[free], n_truth)
    n = int(free.sum())
    if n < 2:
        return float("nan")

    def pairs(counts):
        counts = counts.astype(np.int64)
        return float((counts * (counts - 1) // 2).sum())

    index = pairs(table[1:])                  # unlabelled pixels form no pairs
    seg_pairs = pairs(table[1:].sum(axis=1))
    truth_pairs = pairs(table.sum(axis=0))    # every free pixel has a true class
    expected = seg_pairs * truth_pairs / (n * (n - 1) / 2)
    best = (seg_pairs + truth_pairs) / 2
    if best == expected:
        return 1.0
    return (index - expected) / (best - expected)


def label_change(reference, other):
    """Share of labelled cells whose region changes between two segmentations of one map.

    The regions of ``other`` are matched one to one to those of ``reference``
    so that the most cells agree (the Hungarian method on the overlap table);
    a cell has changed when its label in ``other`` is not the partner of its
    label in ``reference``: it moved to another region, a region without a
    partner (a split-off piece, a fused-away one), or in or out of no region.
    Label values do not matter, only the partitions: renumbering gives 0.

    Used to measure how much a perturbation of the map (salt noise) moves the
    segmentation, apart from how either scores against a ground truth.

    Parameters
    ----------
    reference, other : ndarray of int, shape (H, W)
        Label images, 0 = no region.

    Returns
    -------
    float
        Changed cells over the cells labelled in either image, in [0, 1];
        NaN if neither labels any cell.

    Raises
    ------
    SegmapError
        If the two images differ in size.
    """
    reference, other = np.asarray(reference), np.asarray(other)
    if reference.shape != other.shape:
        raise SegmapError(f"the two label images differ in size: {reference.shape} and {other.shape}")
    ref_ids, n_ref = _compact(reference)
    other_ids, n_other = _compact(other)
    table = _contingency(ref_ids, n_ref, other_ids, n_other)
    labelled = int(table.sum() - table[0, 0])
    if not labelled:
        return float("nan")
    overlaps = table[1:, 1:]
    kept = 0
    if overlaps.size:
        rows, cols = linear_sum_assignment(overlaps, maximize=True)
        kept = int(overlaps[rows, cols].sum())
    return (labelled - kept) / labelled


# --------------------------------------------------------------------------- per map, over maps


def evaluate_pair(seg, gt):
    """All metrics of one segmentation against one ground truth.

    Parameters
    ----------
    seg : Segmentation or ndarray
        A :class:`Segmentation`, a 2-D label image or an (H, W, 3|4) colour image.
    gt : ndarray of uint8, shape (H, W)
        The ground-truth grey image (:func:`read_ground_truth`).

    Returns
    -------
    dict
        Keyed by :data:`METRIC_KEYS`: ``bormann_recall``, ``bormann_precision``
        (mean-of-ratios, ipa's "micro"), ``bormann_recall_pooled``,
        ``bormann_precision_pooled`` (ipa's "macro"), ``maoris_mcc``,
        ``mean_iou``, ``f1``, ``ari``, and the counts ``segments`` (distinct
        non-zero labels, before any size cut) and ``rooms`` (ground-truth rooms).

    Raises
    ------
    SegmapError
        If the two images differ in size.
    """
    seg = as_segmentation(seg)
    gt = np.asarray(gt)
    if gt.ndim != 2 or gt.dtype != np.uint8:
        raise SegmapError("the ground truth must be a 2-D uint8 grey image", seg.source)
    _check_shapes(seg.shape, gt.shape)
    rooms = ground_truth_rooms(gt)
    seg_ids, n_seg = _compact(seg.labels)
    room_ids, n_rooms = _compact(rooms)
    table = _contingency(seg_ids, n_seg, room_ids, n_rooms)
    bormann = _bormann_from_table(table, MIN_AREA)
    matching = _matching_from_table(table, MIN_AREA, IOU_THRESHOLD)
    return {
        "bormann_recall": bormann["recall"],
        "bormann_precision": bormann["precision"],
        "bormann_recall_pooled": bormann["recall_pooled"],
        "bormann_precision_pooled": bormann["precision_pooled"],
        "maoris_mcc": maoris_mcc(seg.grey, gt),
        "mean_iou": matching["mean_iou"],
        "f1": matching["f1"],
        "ari": adjusted_rand_index(seg_ids, gt),
        "segments": int(n_seg),
        "rooms": int(n_rooms),
    }


def evaluate_files(seg_path, gt_path):
    """:func:`evaluate_pair` of a segmentation file or folder and a ground-truth image.

    Parameters
    ----------
    seg_path : str or os.PathLike
        Anything :func:`read_segmentation` reads.
    gt_path : str or os.PathLike
        A ground-truth image (:func:`read_ground_truth`).

    Returns
    -------
    dict
        As :func:`evaluate_pair`.

    Raises
    ------
    SegmapError
        If either cannot be read or their sizes differ (the message names both).
    """
    seg = read_segmentation(seg_path)
    gt = read_ground_truth(gt_path)
    if seg.shape != gt.shape:
        raise SegmapError(
            f"is {seg.shape[1]}x{seg.shape[0]} px but the ground truth {gt_path} is "
            f"{gt.shape[1]}x{gt.shape[0]} px", seg_path)
    return evaluate_pair(seg, gt)


def aggregate(results, keys=None):
    """Mean and median over maps of each metric.

    Parameters
    ----------
    results : sequence of dict
        One :func:`evaluate_pair` result (or any dict of numbers) per map.
    keys : sequence of str, optional
        The metrics to aggregate; by default every key whose values are numbers.

    Returns
    -------
    dict
        ``{"mean": {key: value}, "median": {key: value}, "maps": count}``. A map
        where a metric is NaN or None is left out of that metric's mean and
        median; a metric defined on no map is NaN.
    """
    results = list(results)
    if keys is None:
        keys = [key for key in (results[0] if results else {})
                if all(isinstance(row.get(key), (int, float, np.number, type(None)))
                       and not isinstance(row.get(key), bool) for row in results)]
    mean, median = {}, {}
    for key in keys:
        values = np.array([np.nan if row.get(key) is None else float(row[key])
                           for row in results], dtype=float)
        values = values[np.isfinite(values)]
        mean[key] = float(values.mean()) if values.size else float("nan")
        median[key] = float(np.median(values)) if values.size else float("nan")
    return {"mean": mean, "median": median, "maps": len(results)}
