"""Tests of segmap.evaluation and ``segmap evaluate``.

The benchmark test reproduces the reference values of the shared datasets'
README on ipa's Voronoi outputs; the synthetic cases have values worked out by
hand in the comments.
"""

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from segmap import evaluation as ev
from segmap.cli import main
from segmap.errors import SegmapError

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
BENCHMARK = SHARED / "datasets" / "ipa_benchmark"

# ../shared/datasets/README.md: Bormann recall, precision, pooled recall, pooled precision, MAORIS MCC
REFERENCE = {
    "Freiburg101_scan": (0.939, 0.923, 0.758, 0.989, 0.566),
    "Freiburg52_scan": (0.935, 0.949, 0.914, 0.928, 0.728),
    "NLB": (0.959, 0.938, 0.797, 0.948, 0.584),
    "lab_c_scan": (0.933, 0.910, 0.872, 0.953, 0.825),
    "lab_intel": (0.964, 0.954, 0.717, 0.945, 0.623),
    "lab_ipa": (0.892, 0.825, 0.887, 0.847, 0.564),
    "office_a": (0.966, 0.992, 0.834, 0.994, 0.598),
    "office_c": (0.962, 0.993, 0.890, 0.993, 0.823),
    "office_e": (0.967, 0.979, 0.829, 0.982, 0.657),
    "office_g": (0.970, 0.983, 0.829, 0.992, 0.602),
}
REFERENCE_MEAN_MCC, REFERENCE_MEDIAN_MCC = 0.657, 0.613
BORMANN_TOLERANCE, MCC_TOLERANCE = 0.002, 0.01

needs_shared = pytest.mark.skipif(
    not (BENCHMARK / "reference_outputs" / "ipa_voronoi").is_dir(),
    reason="../shared/datasets/ipa_benchmark is absent (CI always has it)")


# --------------------------------------------------------------------------- the benchmark


@pytest.fixture(scope="module")
def voronoi_scores():
    return {name: ev.evaluate_files(BENCHMARK / "reference_outputs" / "ipa_voronoi" / f"{name}.png",
                                    BENCHMARK / "ground_truth" / f"{name}.png")
            for name in REFERENCE}


@needs_shared
@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_reproduces_reference_values(voronoi_scores, name):
    scores = voronoi_scores[name]
    recall, precision, recall_pooled, precision_pooled, mcc = REFERENCE[name]
    assert scores["bormann_recall"] == pytest.approx(recall, abs=BORMANN_TOLERANCE)
    assert scores["bormann_precision"] == pytest.approx(precision, abs=BORMANN_TOLERANCE)
    assert scores["bormann_recall_pooled"] == pytest.approx(recall_pooled, abs=BORMANN_TOLERANCE)
    assert scores["bormann_precision_pooled"] == pytest.approx(precision_pooled, abs=BORMANN_TOLERANCE)
    assert scores["maoris_mcc"] == pytest.approx(mcc, abs=MCC_TOLERANCE)


@needs_shared
def test_reproduces_reference_mean_and_median(voronoi_scores):
    summary = ev.aggregate(voronoi_scores.values())
    assert summary["maps"] == len(REFERENCE)
    means = np.mean(list(REFERENCE.values()), axis=0)
    for key, value in zip(ev.METRIC_KEYS[:4], means[:4]):
        assert summary["mean"][key] == pytest.approx(value, abs=BORMANN_TOLERANCE)
    assert summary["mean"]["maoris_mcc"] == pytest.approx(REFERENCE_MEAN_MCC, abs=MCC_TOLERANCE)
    assert summary["median"]["maoris_mcc"] == pytest.approx(REFERENCE_MEDIAN_MCC, abs=MCC_TOLERANCE)


# --------------------------------------------------------------------------- synthetic maps
#
# Two rooms: a 20 x 41 white image split by a black column (column 20), so each
# room is 20 x 20 = 400 px and the line is 20 px.


def two_rooms():
    gt = np.full((20, 41), 255, dtype=np.uint8)
    gt[:, 20] = 0
    return gt


def perfect_labels():
    labels = np.zeros((20, 41), dtype=np.int64)
    labels[:, :20] = 1
    labels[:, 21:] = 2
    return labels


def test_perfect_segmentation_scores_one_everywhere():
    scores = ev.evaluate_pair(perfect_labels(), two_rooms())
    for key in ev.METRIC_KEYS[:8]:
        assert scores[key] == pytest.approx(1.0), key
    assert scores["segments"] == 2 and scores["rooms"] == 2


def test_one_segment_over_everything():
    scores = ev.evaluate_pair(np.ones((20, 41), dtype=np.int64), two_rooms())
    # The segment has 820 px (the line too); its best room has 400 of them.
    assert scores["bormann_precision"] == pytest.approx(400 / 820)
    assert scores["bormann_precision_pooled"] == pytest.approx(400 / 820)
    # Each room is wholly inside it.
    assert scores["bormann_recall"] == pytest.approx(1.0)
    assert scores["bormann_recall_pooled"] == pytest.approx(1.0)
    # One match, IoU 400/820 < 0.5, over two rooms; no hit at 0.5.
    assert scores["mean_iou"] == pytest.approx(400 / 820 / 2)
    assert scores["f1"] == 0.0
    # One cluster against two: the index equals its expectation.
    assert scores["ari"] == pytest.approx(0.0)
    # MAORIS: GT zones after erode/dilate cover columns 0-19 and 21-40 (n = 800).
    # The right zone (found last, so value 1) wins the tie: tp 400, fp 400, fn 0,
    # tn as coded = 800 - (400 - 400) = 800, mcc = 400*800 / sqrt(800*400*1200*800)
    # = 1/sqrt(3); the left zone is a non-associated candidate with mcc 0.
    assert scores["maoris_mcc"] == pytest.approx(1 / math.sqrt(3) / 2)


def over_segmented_labels():
    labels = perfect_labels()
    labels[10:, :20] = 3
    labels[10:, 21:] = 4
    return labels  # four segments of 200 px, two per room


def test_over_segmentation():
    scores = ev.evaluate_pair(over_segmented_labels(), two_rooms())
    # Each segment lies in one room; each room's best segment has half of it.
    assert scores["bormann_precision"] == pytest.approx(1.0)
    assert scores["bormann_precision_pooled"] == pytest.approx(1.0)
    assert scores["bormann_recall"] == pytest.approx(0.5)
    assert scores["bormann_recall_pooled"] == pytest.approx(0.5)
    # Hungarian: two matches of IoU 200/400 = 0.5, both hits; F1 = 2*2 / (4 + 2).
    assert scores["mean_iou"] == pytest.approx(0.5)
    assert scores["f1"] == pytest.approx(2 / 3)
    # ARI over the 800 free px: index = 4 C(200,2) = 79600, seg pairs 79600,
    # truth pairs 2 C(400,2) = 159600, all pairs C(800,2) = 319600.
    expected = 79600 * 159600 / 319600
    assert scores["ari"] == pytest.approx((79600 - expected) / ((79600 + 159600) / 2 - expected))
    # MAORIS: every seg zone has one candidate. Zones 1 and 3 take their rooms;
    # zones 2 and 4 find them taken and, by the loop quirk, take them again.
    # Each pair: tp 200, fp 0, fn 200, tn = 800 - (0 - 400) = 1200,
    # mcc = 200*1200 / sqrt(200*400*1200*1400) = sqrt(3/7); mean sqrt(3/7).
    assert scores["maoris_mcc"] == pytest.approx(math.sqrt(3 / 7))


def test_unlabelled_free_pixels_are_singletons_for_the_ari():
    gt = two_rooms()
    assert ev.adjusted_rand_index(np.zeros(gt.shape, dtype=np.int64), gt) == pytest.approx(0.0)
    # Labels on the dividing line (not free in the ground truth) do not enter.
    labels = perfect_labels()
    labels[:, 20] = 7
    assert ev.adjusted_rand_index(labels, gt) == pytest.approx(1.0)
    # Two unlabelled px in the left room: they lose their pairs with everyone.
    labels = perfect_labels()
    labels[0, :2] = 0
    index = 398 * 397 / 2 + 400 * 399 / 2  # C(398,2) + C(400,2), also the seg pairs
    truth = 2 * 400 * 399 / 2
    expected = index * truth / (800 * 799 / 2)
    assert ev.adjusted_rand_index(labels, gt) == pytest.approx(
        (index - expected) / ((index + truth) / 2 - expected))


def test_ari_does_not_depend_on_label_values():
    rng = np.random.default_rng(5)
    gt = two_rooms()
    labels = rng.integers(0, 5, size=gt.shape)
    shuffled = np.array([0, 40, 3, 17, 9])[labels]
    assert ev.adjusted_rand_index(labels, gt) == pytest.approx(ev.adjusted_rand_index(shuffled, gt))


def test_the_100_px_cut():
    gt = np.zeros((20, 40), dtype=np.uint8)
    gt[:, :20] = 255           # the room: 400 px
    gt[5:15, 25:35] = 255      # a 10 x 10 island of exactly 100 px: dropped
    gt[0:1, 22:23] = 255       # and one stray free pixel
    rooms = ev.ground_truth_rooms(gt)
    assert rooms.max() == 1 and (rooms == 1).sum() == 400
    gt_101 = gt.copy()
    gt_101[15, 25] = 255       # 101 px: kept
    assert ev.ground_truth_rooms(gt_101).max() == 2

    labels = np.zeros(gt.shape, dtype=np.int64)
    labels[:, :20] = 1
    labels[5:15, 25:35] = 2    # 100 px: a dropped segment
    scores = ev.bormann_scores(labels, rooms)
    assert scores["precision"] == pytest.approx(1.0)
    assert ev.matching_scores(labels, rooms)["segments"] == 1
    labels[15, 25] = 2         # 101 px, all outside rooms: counts, best overlap 0
    scores = ev.bormann_scores(labels, rooms)
    assert scores["precision"] == pytest.approx(0.5)
    assert scores["precision_pooled"] == pytest.approx(400 / 501)
    assert scores["recall"] == pytest.approx(1.0)


def test_segment_sizes_include_pixels_outside_rooms():
    gt = two_rooms()
    labels = perfect_labels()
    labels[:, 20] = 1          # segment 1 bleeds over the 20 px line
    scores = ev.bormann_scores(labels, ev.ground_truth_rooms(gt))
    assert scores["precision"] == pytest.approx((400 / 420 + 1) / 2)
    assert scores["precision_pooled"] == pytest.approx(800 / 820)
    assert scores["recall"] == pytest.approx(1.0)
    assert ev.matching_scores(labels, ev.ground_truth_rooms(gt))["mean_iou"] == \
        pytest.approx((400 / 420 + 1) / 2)


def test_hungarian_matching_is_one_to_one():
    # Segment 1: the left room, the line and columns 21-34 of the right room
    # (400 + 20 + 280 = 700 px); segment 2: columns 35-40 (120 px).
    gt = two_rooms()
    labels = np.ones(gt.shape, dtype=np.int64)
    labels[:, 35:] = 2
    rooms = ev.ground_truth_rooms(gt)
    # Max-overlap lets segment 1 be the best of both rooms: recall (1 + 280/400) / 2.
    assert ev.bormann_scores(labels, rooms)["recall"] == pytest.approx(0.85)
    # One-to-one: IoU(1, left) = 400/700, IoU(1, right) = 280/820, IoU(2, right) =
    # 120/400; the best assignment is 1 -> left, 2 -> right (0.871 > 0.341).
    result = ev.matching_scores(labels, rooms)
    assert result["mean_iou"] == pytest.approx((400 / 700 + 120 / 400) / 2)
    # One hit at IoU >= 0.5 among 2 segments and 2 rooms: F1 = 2*1 / 4.
    assert result["matches"] == 1 and result["f1"] == pytest.approx(0.5)


def test_bormann_and_matching_with_nothing_to_score():
    gt = two_rooms()
    nothing = np.zeros(gt.shape, dtype=np.int64)
    scores = ev.evaluate_pair(nothing, gt)
    assert math.isnan(scores["bormann_precision"]) and scores["bormann_recall"] == 0.0
    assert scores["mean_iou"] == 0.0 and scores["f1"] == 0.0
    assert math.isnan(scores["maoris_mcc"])
    assert scores["segments"] == 0


# --------------------------------------------------------------------------- MAORIS details


def strip(*runs):
    """A 1-row image from ``(value, length)`` runs."""
    return np.concatenate([np.full(length, value, dtype=np.uint8) for value, length in runs])[None, :]


def test_maoris_loop_quirk_takes_the_last_candidate():
    # GT zones:  G1 = 70 px, G2 = 36 px.
    # seg 1: 50 px in G1.   seg 2: 30 px in G2.   seg 3: 20 px in G1 and 6 px in G2.
    gt = strip((1, 50), (2, 30), (1, 20), (2, 6))
    seg = strip((1, 50), (2, 30), (3, 20), (3, 6))
    entries, n = ev.maoris_entries(seg, gt)
    assert n == 106
    # Visit order by largest overlap: seg 1 (50), seg 2 (30), seg 3 (20). Both of
    # seg 3's candidates [G1, G2] are taken, so it ends on the last one, G2.
    assert [(e.seg, e.gt, e.tp) for e in entries] == [(1, 1, 50), (2, 2, 30), (3, 2, 6)]
    last = entries[2]
    # tp 6, fp 26 - 6 = 20, fn 36 - 6 = 30, tn as coded 106 - (20 - 36) = 122.
    assert (last.fp, last.fn, last.tn) == (20, 30, 122)
    assert last.mcc == pytest.approx((6 * 122 - 20 * 30) / math.sqrt(26 * 36 * 142 * 152))


def test_maoris_duplicates_non_associated_gt_zones():
    # G3 touches seg 1 and seg 2 but is never taken: two zero entries.
    gt = strip((1, 50), (3, 2), (2, 30), (3, 3))
    seg = strip((1, 50), (1, 2), (2, 30), (2, 3))
    entries, _ = ev.maoris_entries(seg, gt)
    assert [(e.seg, e.gt) for e in entries] == [(1, 1), (2, 2), (1, 3), (2, 3)]
    assert [e.mcc for e in entries[2:]] == [0.0, 0.0]


def test_maoris_counts_only_pixels_labelled_in_both():
    gt = strip((1, 40), (0, 10), (2, 40))
    seg = strip((1, 40), (1, 10), (0, 40))
    entries, n = ev.maoris_entries(seg, gt)
    assert n == 40
    assert [(e.seg, e.gt, e.tp, e.fp, e.fn) for e in entries] == [(1, 1, 40, 0, 0)]
    assert entries[0].mcc == pytest.approx(1.0)


def ring_with_island():
    """A white 30 x 30 square A with a 3-px black ring (rows/cols 8-21) around a
    white 8 x 8 island B (rows/cols 11-18)."""
    gt = np.full((30, 30), 255, dtype=np.uint8)
    gt[8:22, 8:22] = 0
    gt[11:19, 11:19] = 255
    return gt


def test_maoris_ground_truth_keeps_holes_and_labels_islands_on_their_own():
    gt = ring_with_island()
    zones = ev.maoris_ground_truth(gt)
    island = np.zeros(gt.shape, dtype=bool)
    island[11:19, 11:19] = True
    ring = gt == 0
    outer = (gt > 250) & ~island
    # Erode then dilate gives the white areas back exactly (the ring is 3 px wide,
    # the image edge never erodes). The ring -- A's hole -- stays 0; the island in
    # it is its own top-level contour. Contours come last-found first: B is found
    # after A in raster order, so B is 1 and A is 2.
    assert (zones[ring] == 0).all()
    assert (zones[island] == 1).all()
    assert (zones[outer] == 2).all()


def test_maoris_ground_truth_saturates_at_255():
    # 300 white 3 x 3 blocks, 3 px apart: each erodes to one pixel, dilates back.
    gt = np.zeros((15 * 6, 20 * 6), dtype=np.uint8)
    for row in range(15):
        gt[row * 6:row * 6 + 3] = np.tile(np.r_[np.full(3, 255), np.zeros(3)], 20)
    zones = ev.maoris_ground_truth(gt)
    assert np.array_equal(zones > 0, gt > 0)
    # The first block in raster order is last in the contour chain: 300 -> 255;
    # the last block is first: 1. Values 1..254 are distinct, 255 is shared by 46.
    assert zones[0, 0] == 255 and zones[-4, -4] == 1
    values, counts = np.unique(zones[zones > 0], return_counts=True)
    assert values.tolist() == list(range(1, 256))
    assert counts[-1] == 46 * 9 and (counts[:-1] == 9).all()


def test_scipy_labels_components_in_raster_order():
    # maoris_ground_truth relies on it to number contours as OpenCV does.
    rng = np.random.default_rng(1)
    from scipy import ndimage
    for _ in range(20):
        white = rng.random((30, 40)) < 0.45
        labels, count = ndimage.label(white, structure=np.ones((3, 3)))
        _, first = np.unique(labels.ravel(), return_index=True)
        assert np.all(np.diff(first[1:]) > 0)


# --------------------------------------------------------------------------- reading


def test_luminance_matches_opencv():
    rgb = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255], [7, 7, 7]]],
                   dtype=np.uint8)
    assert ev.luminance(rgb).tolist() == [[76, 150, 29, 255, 7]]


def test_colour_image_segments_and_their_greys(tmp_path):
    rgb = np.zeros((10, 30, 3), dtype=np.uint8)
    rgb[:, 10:20] = (255, 0, 0)
    rgb[:, 20:] = (0, 130, 0)          # same luminance as pure red: 76
    path = tmp_path / "seg.png"
    Image.fromarray(rgb).convert("RGBA").save(path)
    seg = ev.read_segmentation(path)
    assert seg.labels[:, :10].max() == 0
    assert len(np.unique(seg.labels[:, 10:])) == 2  # two segments for Bormann
    assert np.unique(seg.grey[:, 10:]).tolist() == [76]  # one zone for MAORIS


def test_sixteen_bit_labels_and_segment_folders(tmp_path):
    labels = np.zeros((4, 5), dtype=np.uint16)
    labels[0, :] = 300
    labels[1, :] = 2
    folder = tmp_path / "office"
    folder.mkdir()
    Image.fromarray(labels).save(folder / "labels.png")
    for source in (folder, folder / "labels.png"):
        seg = ev.read_segmentation(source)
        assert seg.labels.tolist() == labels.astype(np.int64).tolist()
        assert seg.grey[0, 0] == 255 and seg.grey[1, 0] == 2  # 8-bit saturation


def test_ground_truth_is_read_as_grey(tmp_path):
    gt = two_rooms()
    path = tmp_path / "gt.png"
    Image.fromarray(np.stack([gt] * 3 + [np.full_like(gt, 255)], axis=-1)).save(path)
    assert np.array_equal(ev.read_ground_truth(path), gt)


def test_reading_errors(tmp_path):
    with pytest.raises(SegmapError, match="no such file"):
        ev.read_segmentation(tmp_path / "missing.png")
    with pytest.raises(SegmapError, match="no labels.png"):
        ev.read_segmentation(tmp_path)
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    with pytest.raises(SegmapError, match="cannot read image"):
        ev.read_ground_truth(bad)
    with pytest.raises(SegmapError, match="px but the ground truth"):
        ev.evaluate_pair(np.zeros((3, 3), dtype=np.int64), np.zeros((3, 4), dtype=np.uint8))


def test_aggregate_skips_undefined_values():
    rows = [{"a": 1.0, "b": float("nan")}, {"a": 3.0, "b": 2.0}, {"a": 8.0, "b": None}]
    summary = ev.aggregate(rows)
    assert summary["mean"] == {"a": 4.0, "b": 2.0}
    assert summary["median"] == {"a": 3.0, "b": 2.0}
    assert summary["maps"] == 3


# --------------------------------------------------------------------------- CLI


def save_grey(path, array):
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(array).save(path)


@pytest.fixture
def folders(tmp_path):
    """GT folder with maps a and b; SEG folder of segment outputs for a, b and c."""
    gt_dir, seg_dir = tmp_path / "gt", tmp_path / "seg"
    for name in ("a", "b"):
        save_grey(gt_dir / f"{name}.png", two_rooms())
    save_grey(seg_dir / "a" / "labels.png", perfect_labels().astype(np.uint16))
    save_grey(seg_dir / "b" / "labels.png", over_segmented_labels().astype(np.uint16))
    save_grey(seg_dir / "c" / "labels.png", perfect_labels().astype(np.uint16))
    return seg_dir, gt_dir


def run(*args):
    return CliRunner().invoke(main, ["evaluate", *map(str, args)])


def test_cli_table_pairs_folders_by_stem(folders):
    seg_dir, gt_dir = folders
    result = run(seg_dir, gt_dir)
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].split()[:3] == ["map", "R", "P"]
    names = [line.split()[0] for line in lines if line and line[0].isalpha()]
    assert names == ["map", "a", "b", "mean", "median"]
    row_a = next(line for line in lines if line.startswith("a "))
    assert row_a.split()[1:4] == ["1.000", "1.000", "1.000"]
    assert "left out" in result.stderr and "c" in result.stderr


def test_cli_json(folders):
    seg_dir, gt_dir = folders
    result = run(seg_dir, gt_dir, "--json")
    assert result.exit_code == 0, result.output
    document = json.loads(result.stdout)
    assert [row["map"] for row in document["maps"]] == ["a", "b"]
    assert document["maps"][1]["bormann_recall"] == pytest.approx(0.5)
    assert document["mean"]["bormann_recall"] == pytest.approx(0.75)
    assert document["median"]["f1"] == pytest.approx((1 + 2 / 3) / 2)


def test_cli_csv(folders):
    seg_dir, gt_dir = folders
    result = run(seg_dir, gt_dir, "--csv")
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader(io.StringIO(result.stdout)))
    assert [row["map"] for row in rows] == ["a", "b", "mean", "median"]
    assert float(rows[1]["mean_iou"]) == pytest.approx(0.5)
    assert set(ev.METRIC_KEYS) <= set(rows[0])


def test_cli_single_files_and_folder_of_images(tmp_path, folders):
    seg_dir, gt_dir = folders
    result = run(seg_dir / "a" / "labels.png", gt_dir / "a.png", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["maps"][0]["map"] == "a"
    # A segment folder against a GT folder pairs by the folder's name.
    result = run(seg_dir / "b", gt_dir, "--json")
    assert json.loads(result.stdout)["maps"][0]["map"] == "b"
    # A folder of colour images.
    images = tmp_path / "colour"
    rgb = np.zeros((20, 41, 3), dtype=np.uint8)
    rgb[:, :20] = (200, 10, 10)
    rgb[:, 21:] = (10, 200, 10)
    save_grey(images / "a.png", rgb)
    result = run(images, gt_dir, "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["maps"][0]["mean_iou"] == pytest.approx(1.0)


def assert_clean_error(result, text):
    assert result.exit_code == 2
    assert result.stdout == ""
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert result.stderr.startswith("segmap: error: ") and text in result.stderr


def test_cli_errors(tmp_path, folders):
    seg_dir, gt_dir = folders
    assert_clean_error(run(tmp_path / "nope.png", gt_dir / "a.png"), "no such file")
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG broken")
    assert_clean_error(run(bad, gt_dir / "a.png"), "cannot read image")
    small = tmp_path / "small.png"
    save_grey(small, np.zeros((5, 5), dtype=np.uint8))
    assert_clean_error(run(small, gt_dir / "a.png"), "px but the ground truth")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert_clean_error(run(empty, gt_dir), "no map names in common")
    assert_clean_error(run(seg_dir / "c", gt_dir), "no ground-truth image named 'c'")


# --------------------------------------------------------------------------- tools/run_eval.py


@pytest.fixture(scope="module")
def run_eval():
    import importlib.util
    path = Path(__file__).resolve().parents[1] / "tools" / "run_eval.py"
    spec = importlib.util.spec_from_file_location("run_eval", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_run_eval_stops_clearly_when_segment_fails(run_eval, tmp_path):
    save_grey(tmp_path / "room.png", two_rooms())
    bad = tmp_path / "bad.yaml"
    bad.write_text("bandwidth: [\n")
    with pytest.raises(run_eval.EvalError, match="`segmap segment` failed"):
        run_eval.run_segment([tmp_path / "room.png"], tmp_path / "out", bad)


@needs_shared
def test_run_eval_report_on_reference_outputs(run_eval, tmp_path):
    # Stand-in segment outputs: the Voronoi labels as labels.png plus a JSON.
    stems = ["Freiburg52_scan", "lab_c_scan"]
    ref_dir = BENCHMARK / "reference_outputs" / "ipa_voronoi"
    seg_dir = tmp_path / "segment"
    for stem in stems:
        labels = ev.read_segmentation(ref_dir / f"{stem}.png").labels
        save_grey(seg_dir / stem / "labels.png", labels.astype(np.uint16))
        (seg_dir / stem / "segmentation.json").write_text(json.dumps(
            {"regions": [{}] * int(labels.max()), "timings": {"total": 1.5}}))
    gt_dir = BENCHMARK / "ground_truth"
    results = {"ours_plain": run_eval.score_ours(seg_dir, stems, gt_dir),
               "ipa_voronoi": run_eval.score_reference(ref_dir, stems, gt_dir)}
    assert results["ours_plain"]["lab_c_scan"]["regions"] == 21 == \
        results["ipa_voronoi"]["lab_c_scan"]["regions"]
    for key in ev.METRIC_KEYS[:4]:
        assert results["ours_plain"]["lab_c_scan"][key] == pytest.approx(
            results["ipa_voronoi"]["lab_c_scan"][key])
    run_eval.write_pictures(tmp_path, "plain", BENCHMARK / "maps", seg_dir, stems[:1], gt_dir)
    means = run_eval.write_report(tmp_path, results, stems, "configs/default.yaml", ["plain"])
    assert len(means) == 4 and "1.50" in means[2]
    markdown = (tmp_path / "results.md").read_text()
    assert "| lab_c_scan | ipa Voronoi" in markdown and "(plain/Freiburg52_scan.png)" in markdown
    rows = list(csv.DictReader(io.StringIO((tmp_path / "results.csv").read_text())))
    assert [(row["method"], row["map"]) for row in rows] == [
        ("ours_plain", "Freiburg52_scan"), ("ours_plain", "lab_c_scan"), ("ours_plain", "mean"),
        ("ours_plain", "median"), ("ipa_voronoi", "Freiburg52_scan"), ("ipa_voronoi", "lab_c_scan"),
        ("ipa_voronoi", "mean"), ("ipa_voronoi", "median")]
    assert float(rows[2]["seconds"]) == 1.5 and rows[6]["seconds"] == ""
    with Image.open(tmp_path / "plain" / "Freiburg52_scan.png") as image:
        assert image.size == (3 * 643 + 8, 354)


@needs_shared
def test_the_ground_truth_scored_as_a_segmentation_is_perfect_except_for_maoris_erosion(run_eval):
    gt_dir = BENCHMARK / "ground_truth"
    rows = run_eval.score_ground_truth(["Freiburg101_scan", "office_c"], gt_dir)
    for scores in rows.values():
        assert scores["bormann_recall"] == scores["bormann_precision"] == scores["f1"] == 1.0
    assert rows["office_c"]["maoris_mcc"] == pytest.approx(1.0)
    # MAORIS erodes the ground truth by one pixel: five bits of two rooms become zones of their
    # own, which the rooms touch unmatched (measured 0.679)
    assert rows["Freiburg101_scan"]["maoris_mcc"] < 0.7


# --------------------------------------------------------------------------- label change


def test_label_change_ignores_label_values():
    labels = perfect_labels()
    assert ev.label_change(labels, labels) == 0.0
    assert ev.label_change(labels, np.array([0, 9, 4])[labels]) == 0.0


def test_label_change_counts_cells_off_the_one_to_one_partner():
    labels = perfect_labels()                      # two regions of 400 cells, 20 unlabelled
    # A split: the left region's lower half (200 cells) becomes a region of its own,
    # which has no partner left; 200 of the 800 labelled cells change.
    split = labels.copy()
    split[10:, :20] = 3
    assert ev.label_change(labels, split) == pytest.approx(0.25)
    # Both regions split in two: 400 cells change.
    assert ev.label_change(labels, over_segmented_labels()) == pytest.approx(0.5)
    # A fusion: both regions one, so the right one (400 cells) loses its partner.
    fused = np.where(labels > 0, 1, 0)
    assert ev.label_change(labels, fused) == pytest.approx(0.5)
    # The matching maximises agreement, whichever way round: the big piece keeps the partner.
    moved = labels.copy()
    moved[:3, :20] = 2                             # 60 cells of the left region join the right
    assert ev.label_change(labels, moved) == pytest.approx(60 / 800)
    assert ev.label_change(moved, labels) == pytest.approx(60 / 800)


def test_label_change_counts_cells_gained_or_lost():
    labels = perfect_labels()
    lost = labels.copy()
    lost[0, :10] = 0                               # 10 cells no longer labelled
    assert ev.label_change(labels, lost) == pytest.approx(10 / 800)
    gained = labels.copy()
    gained[:, 20] = 1                              # the 20 line cells labelled: 820 in either
    assert ev.label_change(labels, gained) == pytest.approx(20 / 820)


def test_label_change_edge_cases():
    empty = np.zeros((4, 5), dtype=np.int64)
    assert math.isnan(ev.label_change(empty, empty))
    assert ev.label_change(empty, np.ones((4, 5), dtype=np.int64)) == 1.0
    with pytest.raises(SegmapError, match="differ in size"):
        ev.label_change(empty, np.zeros((5, 4), dtype=np.int64))
