"""The kernels that stand in for SciPy on the segmentation's path give SciPy's answers.

segment() does not import scipy.ndimage or scipy.spatial (0.5 s of every `segmap`
process); these tests pin each replacement to the library it replaces.
"""

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import ConvexHull

from segmap.clearance import GAUSSIAN_TRUNCATE, pool
from segmap.geometry import convex_hull
from segmap.kernels.labels import (components, gaussian_smooth, gaussian_smooth_nearest,
                                   inscribed_radii, label_pieces, sobel_nearest,
                                   largest_piece_of_each_label)


@pytest.mark.parametrize("seed", range(5))
def test_gaussian_smooth_is_scipys_gaussian_filter_to_the_last_bit(seed):
    rng = np.random.default_rng(seed)
    values = (rng.random((120 + seed, 90 + 7 * seed)) < 0.3) * rng.random()
    sigma = rng.uniform(0.8, 9.0)
    expected = ndimage.gaussian_filter(values, sigma=sigma, mode="constant", cval=1.0,
                                       truncate=GAUSSIAN_TRUNCATE)
    assert np.array_equal(gaussian_smooth(values, sigma, GAUSSIAN_TRUNCATE, 1.0), expected)


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("density", [0.05, 0.45, 0.6, 0.97])
@pytest.mark.parametrize("shape", [(70, 95), (1, 40), (40, 1), (3, 3)])
def test_components_are_scipys_eight_connected_labels(seed, density, shape):
    # Densities around the percolation threshold join runs through long chains of rows.
    mask = np.random.default_rng(seed).random(shape) < density
    expected, _ = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    assert np.array_equal(components(mask), expected)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("block", [1, 3])
def test_largest_pieces_are_each_labels_largest_scipy_component(seed, block):
    rng = np.random.default_rng(seed)
    labels = rng.integers(-1, 5, (30, 40)).astype(np.int32)
    labels = np.repeat(np.repeat(labels, block, axis=0), block, axis=1)[:70, :95]
    expected = np.zeros(labels.shape, dtype=bool)
    for label in range(1, 5):
        pieces, count = ndimage.label(labels == label, structure=np.ones((3, 3), dtype=bool))
        if count:
            sizes = np.bincount(pieces.ravel())[1:]
            expected |= pieces == 1 + int(np.argmax(sizes))  # ties: the first in raster order
    assert np.array_equal(largest_piece_of_each_label(labels), expected)


@pytest.mark.parametrize("seed", range(4))
def test_label_pieces_are_scipys_components_of_each_label_numbered_in_raster_order(seed):
    labels = np.random.default_rng(seed).integers(-1, 4, (50, 65)).astype(np.int32)
    pieces, count = label_pieces(labels)
    expected = np.zeros(labels.shape, dtype=np.int64)
    for label in range(4):  # 0 is a label; below 0, none
        each, n = ndimage.label(labels == label, structure=np.ones((3, 3), dtype=bool))
        expected[each > 0] = each[each > 0] + 1000 * (label + 1)
    # the same pieces, numbered by their first cell in raster order
    _, first = np.unique(expected.ravel(), return_index=True)
    order = np.argsort(first[1:])
    renumber = np.zeros(expected.max() + 1, dtype=np.int64)
    renumber[np.unique(expected)[1:][order]] = np.arange(1, order.size + 1)
    assert count == order.size
    assert np.array_equal(pieces, renumber[expected])


@pytest.mark.parametrize("seed", range(4))
def test_inscribed_radii_are_each_labels_largest_scipy_distance(seed):
    rng = np.random.default_rng(seed)
    mask = rng.random((80, 110)) < 0.55
    labels = components(mask)
    count = int(labels.max())
    wanted = rng.random(count + 1) < 0.5
    wanted[0] = False
    radius = inscribed_radii(labels, wanted, count, 10 ** 9)
    for k in range(1, count + 1):
        if wanted[k]:
            distance = ndimage.distance_transform_edt(np.pad(labels == k, 1))[1:-1, 1:-1]
            assert radius[k] == distance[labels == k].max(), k
        else:
            assert radius[k] == 0
    # Boxes holding more cells than allowed: no answer, the caller measures otherwise.
    assert inscribed_radii(labels, wanted, count, 10).size == 0


def test_components_of_no_cells():
    for shape in [(0, 0), (0, 7), (7, 0), (4, 5)]:
        labels = components(np.zeros(shape, dtype=bool))
        assert labels.shape == shape and not labels.any()


@pytest.mark.parametrize("shape", [(40, 65), (1, 9), (9, 1), (3, 3)])
@pytest.mark.parametrize("sigma", [1.0, 1.7])
def test_the_wall_faces_filters_are_scipys_in_mode_nearest_to_the_last_bit(shape, sigma):
    rng = np.random.default_rng(shape[0] * 100 + shape[1])
    for values in ((rng.random(shape) < 0.3).astype(np.float32),
                   (rng.random(shape) * 3).astype(np.float32)):
        expected = ndimage.gaussian_filter(values, sigma, mode="nearest")
        assert np.array_equal(gaussian_smooth_nearest(values, sigma), expected)
        for axis in (0, 1):
            expected = ndimage.sobel(values, axis=axis, mode="nearest")
            assert np.array_equal(sobel_nearest(values, axis), expected)


def test_segmentation_does_not_import_scipy_ndimage_or_spatial():
    import subprocess
    import sys

    code = ("import sys, numpy as np; from segmap.api import segment; "
            "from segmap.grid import OccupancyGrid; from segmap.writers import write_segmentation; "
            "c = np.zeros((120, 160), np.uint8); c[:3] = 100; c[-3:] = 100; c[:, :3] = 100; "
            "c[:, -3:] = 100; c[:, 80] = 100; c[50:70, 80] = 0; "
            "segment(OccupancyGrid(c, 0.05)); "
            # the wall lines, which the fusion asks about where a corridor narrows
            "from segmap.walls import wall_lines; wall_lines(c == 100, 0.05); "
            "print(sorted(m for m in sys.modules if m.startswith(('scipy.ndimage', 'scipy.spatial'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("seed", range(6))
def test_convex_hull_is_scipys(seed):
    rng = np.random.default_rng(seed)
    points = np.round(rng.random((rng.integers(3, 120), 2)) * 60) / 2  # cell corners: halves
    expected = ConvexHull(points)
    hull = convex_hull(points)
    assert hull.volume == pytest.approx(expected.volume, abs=1e-9)
    assert set(map(tuple, points[hull.vertices])) == set(map(tuple, points[expected.vertices]))
    probe = rng.random((300, 2)) * 30
    inside = np.all(probe @ hull.equations[:, :2].T + hull.equations[:, 2] <= 1e-9, axis=1)
    reference = np.all(probe @ expected.equations[:, :2].T + expected.equations[:, 2] <= 1e-9,
                       axis=1)
    assert np.array_equal(inside, reference)


def test_collinear_points_have_no_hull():
    assert convex_hull(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])) is None


@pytest.mark.parametrize("factor", [1, 2, 3])
def test_pooling_is_the_blocks_any_and_mean_with_the_padding_an_obstacle(factor):
    mask = np.random.default_rng(factor).random((31, 44)) < 0.2
    pad_h, pad_w = (-mask.shape[0]) % factor, (-mask.shape[1]) % factor
    padded = np.pad(mask, ((0, pad_h), (0, pad_w)), constant_values=True)
    blocks = padded.reshape(padded.shape[0] // factor, factor, padded.shape[1] // factor, factor)
    any_true, fraction = pool(mask, factor)
    assert np.array_equal(any_true, blocks.any(axis=(1, 3)))
    assert np.allclose(fraction, blocks.mean(axis=(1, 3)))
