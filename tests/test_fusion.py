"""Region fusion (segmap.fusion): what fuses across a border and what does not."""

import numpy as np
import pytest

from segmap import evaluation as ev
from segmap import fusion
from segmap.api import segment
from segmap.fusion import (ConvexityTest, freestanding_furniture, furniture_passages,
                           fuse_by_saddle)
from segmap.grid import FREE, OCCUPIED, OccupancyGrid
from segmap.io import load_map
from segmap.kernels.labels import distance_to_false
from segmap.params import Params
from segmap.regions import Partition

from conftest import shared_path
from synthetic import box, walls_around

NO_CONVEXITY = Params(convexity_loss=None)
DOUBTFUL, SURE = 0.82, 0.9  # fusion scores below and above segmap.fusion.SURE_FUSION


def _grid(cells):
    return OccupancyGrid(cells=cells, resolution=0.05, origin=(0.0, 0.0, 0.0))


def hall_and_room(gap=80):
    """A 10 x 8.5 m hall with a 6 x 4.5 m room beside it, open through a ``gap``-cell opening."""
    cells = np.full((170, 340), FREE, dtype=np.uint8)
    walls_around(cells, 5)
    box(cells, 0, 205, 170, 209)
    box(cells, 0, 205, 40, 340)
    box(cells, 130, 205, 170, 340)
    cells[45:45 + gap, 205:209] = FREE
    return _grid(cells)


def square_ring(width):
    """A ring corridor round a 12 x 12 m block, ``width`` cells wide."""
    cells = np.full((260, 260), OCCUPIED, dtype=np.uint8)
    cells[10:250, 10:250] = FREE
    cells[10 + width:250 - width, 10 + width:250 - width] = OCCUPIED
    return _grid(cells)


def test_a_room_behind_a_wide_opening_stays_apart_from_the_hall(monkeypatch):
    grid = hall_and_room()
    hall, room = (85, 100), (85, 270)
    with_test = segment(grid, Params())
    assert with_test.labels[hall] != with_test.labels[room]
    # The opening lies between the ends of its wall, which keep the room apart on their own.
    without = segment(grid, NO_CONVEXITY)
    assert without.labels[hall] != without.labels[room]
    monkeypatch.setattr(fusion, "WALL_ENDS", False)
    with_test = segment(grid, Params())
    without = segment(grid, NO_CONVEXITY)
    assert with_test.labels[hall] != with_test.labels[room]
    assert without.labels[hall] == without.labels[room]  # the saddle test alone fuses them


@pytest.mark.parametrize("width", [24, 30, 40])
def test_corridors_still_fuse_round_their_corners(width):
    ring = square_ring(width)
    assert segment(ring, Params()).n_regions == 1
    corner = ring.cells.copy()
    corner[130:, :] = OCCUPIED  # keep only the top leg and the two side legs' upper halves
    assert segment(_grid(corner), Params()).n_regions == 1


def _test_on(labels, **changes):
    distance = distance_to_false(labels >= 0)
    kwargs = {"below": Params().convex_fusion_below, "max_loss": 0.05, **changes}
    return ConvexityTest(labels, distance, int(labels.max()) + 1, **kwargs)


def test_two_halves_of_a_room_fuse_but_a_room_beside_a_hall_does_not():
    halves = np.full((60, 120), -1, dtype=np.int32)
    halves[:, :60], halves[:, 60:] = 0, 1
    assert _test_on(halves).allows(0, 1, DOUBTFUL)

    beside = np.full((120, 160), -1, dtype=np.int32)
    beside[:, :80] = 0            # the hall, 120 x 80 cells
    beside[40:80, 80:130] = 1     # a room at the middle of its side
    convexity = _test_on(beside)
    assert not convexity.allows(0, 1, DOUBTFUL)
    assert convexity.allows(0, 1, SURE)  # a clear saddle fuses whatever the shape


def test_elongated_parts_fuse_into_a_bend():
    bend = np.full((100, 100), -1, dtype=np.int32)
    bend[:10, :] = 0              # two corridor legs, 10 cells wide, 100 long
    bend[10:, :10] = 1
    assert _test_on(bend).allows(0, 1, DOUBTFUL)
    # with a limit that makes the legs room-like, the bend is refused
    assert not _test_on(bend, compact_elongation=20.0).allows(0, 1, DOUBTFUL)


def test_a_fused_region_is_judged_whole():
    split = np.full((120, 160), -1, dtype=np.int32)
    split[:60, :80], split[60:, :80] = 0, 2    # the hall in two basins
    split[40:80, 80:130] = 1                   # the room beside it
    whole = np.where(split == 2, 0, split)
    answers = []
    for loss in (0.0, 0.05, 0.1, 0.15, 0.2, 0.3):
        pieces = _test_on(split, max_loss=loss)
        assert pieces.allows(0, 2, DOUBTFUL)  # two halves of a rectangle
        pieces.fused(0, 2)
        answer = pieces.allows(0, 1, DOUBTFUL)
        assert answer == _test_on(whole, max_loss=loss).allows(0, 1, DOUBTFUL)
        answers.append(answer)
    assert answers[0] is False and answers[-1] is True  # the losses span the decision


def test_fuse_by_saddle_skips_a_refused_pair():
    labels = np.full((120, 160), -1, dtype=np.int32)
    labels[:, :80] = 0
    labels[40:80, 80:130] = 1
    pairs = np.array([[0, 1]])
    saddles, widths = np.array([DOUBTFUL]), np.array([[1.0, 1.0]])
    refused = Partition(2)
    assert fuse_by_saddle(refused, pairs, saddles, widths, 0.8, _test_on(labels)) == 0
    assert refused.find(1) != refused.find(0)
    plain = Partition(2)
    assert fuse_by_saddle(plain, pairs, saddles, widths, 0.8) == 1
    assert plain.find(1) == plain.find(0)


def test_two_pieces_of_a_straight_corridor_continue_but_a_side_room_or_a_bend_do_not():
    # Basins drawn with a frame of no basin around them, so that their widths are their own.
    def framed(shape):
        return np.full((shape[0] + 2, shape[1] + 2), -1, dtype=np.int32)

    straight = framed((20, 200))
    straight[1:21, 1:101], straight[2:20, 101:201] = 0, 1    # a corridor that narrows
    assert _test_on(straight).continues(0, 1, 3.0)
    side = framed((100, 200))
    side[81:101, 1:201] = 0                                   # a corridor, 20 cells wide
    side[1:81, 91:111] = 1                                    # a passage off it at a right angle
    assert not _test_on(side).continues(0, 1, 3.0)
    room = framed((60, 200))
    room[41:61, 1:201] = 0
    room[1:41, 81:121] = 1                                    # a square room off the corridor
    assert not _test_on(room).continues(0, 1, 3.0)
    # After a fusion the region is judged with all its basins.
    pieces = framed((20, 300))
    pieces[1:21, 1:101], pieces[1:21, 101:201], pieces[2:20, 201:301] = 0, 1, 2
    convexity = _test_on(pieces)
    convexity.fused(0, 1)
    assert convexity.continues(0, 2, 3.0)
    # The narrow piece is 5.6 times as long as it is wide: no corridor by a stricter measure.
    assert not convexity.continues(0, 2, 7.0)


@pytest.mark.parametrize("narrows, saddle, fused", [(True, 0.75, True), (False, 0.75, False),
                                                     (True, 0.65, False)])
def test_a_narrowing_passage_fuses_from_the_share_of_a_border_that_is_no_doorway(narrows, saddle,
                                                                               fused):
    # A border below the fusion ratio fuses where the narrowing test says the two parts are
    # one passage, from the furniture ratio (0.7) up, and asks the test with the border's cell.
    pairs, widths = np.array([[0, 1]]), np.array([[1.0, 1.0]])
    asked = []

    def narrowing(a, b, cell):
        asked.append((a, b, cell))
        return narrows

    partition = Partition(2)
    fuse_by_saddle(partition, pairs, np.array([saddle]), widths, 0.8, None, None, 0.7,
                   saddle_cells=np.array([1234]), narrowing=narrowing)
    assert (partition.find(0) == partition.find(1)) == fused
    assert asked == ([(0, 1, 1234)] if saddle >= 0.7 else [])


def test_a_fused_border_keeps_the_cell_of_its_widest_part():
    # Basins 1 and 2 fuse first (a sure border); their two borders with basin 0 become one,
    # whose saddle and cell are those of the wider of the two.
    pairs = np.array([[0, 1], [0, 2], [1, 2]])
    saddles = np.array([0.72, 0.75, 1.0])
    widths = np.ones((3, 2))
    asked = []

    def narrowing(a, b, cell):
        asked.append(cell)
        return False

    fuse_by_saddle(Partition(3), pairs, saddles, widths, 0.8, None, None, 0.7,
                   saddle_cells=np.array([10, 20, 30]), narrowing=narrowing)
    assert asked == [20]


def test_narrowing_passages_join_the_corridor_of_giraff_uma_236(monkeypatch):
    # Its long corridor narrows where cupboards and pillars stand along a wall, with no wall
    # line across it: measured 11 regions with the rule, 12 without.
    path = shared_path("datasets", "real_maps", "giraff_UMA_236", "UMA_236.yaml")
    grid = load_map(path)
    with_rule = segment(grid, Params()).n_regions
    monkeypatch.setattr(fusion, "NARROWINGS", False)
    assert with_rule < segment(grid, Params()).n_regions


@pytest.mark.parametrize("onward_saddle, fused", [(DOUBTFUL, True), (0.3, False)])
def test_a_compact_piece_that_leads_on_is_a_passage_not_a_room(onward_saddle, fused):
    # A compact piece beside a corridor, with a third part beyond it: where the piece's
    # border with that part is as wide as its border with the corridor, the piece is a
    # stretch of a passage and joins the corridor; where it is narrow (a door), it is a room.
    labels = np.full((200, 160), -1, dtype=np.int32)
    labels[:, :20] = 0            # the corridor, 20 cells wide and 200 long
    labels[80:120, 20:70] = 1
    labels[80:120, 70:] = 2
    pairs = np.array([[0, 1], [1, 2]])
    saddles = np.array([DOUBTFUL, onward_saddle])
    widths = np.array([[1.0, 1.0], [1.2, 1.2]])  # the onward border scores below the ratio
    partition = Partition(3)
    fuse_by_saddle(partition, pairs, saddles, widths, 0.8, _test_on(labels))
    assert bool(partition.find(1) == partition.find(0)) is fused
    assert partition.find(2) != partition.find(1)


def _benchmark(stem):
    grid = load_map(shared_path("datasets", "ipa_benchmark", "maps", f"{stem}.png"),
                    resolution=0.05, free_above=250)
    truth = ev.read_ground_truth(shared_path("datasets", "ipa_benchmark", "ground_truth", f"{stem}.png"))
    return grid, truth


def test_office_a_room_open_to_the_curved_hall_is_its_own_region():
    grid, truth = _benchmark("office_a")
    scores = {}
    for name, params in (("with", Params()), ("without", NO_CONVEXITY)):
        labels = ev.segmentation_from_labels(segment(grid, params).labels_in_image_frame())
        scores[name] = ev.evaluate_pair(labels, truth)
    # measured: MCC 0.999, precision 0.997. Since a flat top of the density is one mode,
    # the saddle alone keeps the room apart too (it scored MCC 0.957 without the test
    # when the hall was many basins); the test must not undo that.
    assert scores["with"]["maoris_mcc"] > 0.99
    assert scores["with"]["bormann_precision"] > 0.995
    assert scores["with"]["maoris_mcc"] >= scores["without"]["maoris_mcc"]


def test_the_corridor_ring_of_nlb_is_not_cut_by_the_test():
    # The corridor round a small block of rooms and on down the west side is one region with the
    # convexity test (points on the ring's two legs and below it), and the test moves little
    # else. (Without the test the ring comes apart below the block since long thin freestanding
    # pieces stopped counting as furniture: 1.9 % of the labels change, none before.)
    grid, _ = _benchmark("NLB")
    with_test, without = segment(grid, Params()), segment(grid, NO_CONVEXITY)
    ring = [with_test.labels[point] for point in ((124, 128), (174, 203), (274, 128))]
    assert ring[0] > 0 and len(set(ring)) == 1
    assert ev.label_change(with_test.labels, without.labels) < 0.03


def _reference_border_peaks(labels, distance, seeds, seed_border, seed_side, n_borders, max_steps):
    """One breadth-first wave over all labels at once, in plain Python."""
    height, width = labels.shape
    owner = {}
    level = []
    for i, b, s in zip(seeds.tolist(), seed_border.tolist(), seed_side.tolist()):
        if i not in owner:
            owner[i] = (b, s)
            level.append(i)
    peaks = np.full((n_borders, 2), -np.inf)
    for step in range(max_steps + 1):
        following = []
        for i in level:
            r, c = divmod(i, width)
            b, s = owner[i]
            peaks[b, s] = max(peaks[b, s], distance[r, c])
            if step == max_steps:
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    j = rr * width + cc
                    if 0 <= rr < height and 0 <= cc < width and j not in owner \
                            and labels[rr, cc] == labels[r, c]:
                        owner[j] = (b, s)
                        following.append(j)
        level = following
    return peaks


@pytest.mark.parametrize("seed", range(6))
# Reaches of a few cells give many groups of waves per label; one longer than the map gives
# every wave a box of the whole map, so the groups share two parts instead of sixteen.
@pytest.mark.parametrize("reach", [2, 7, 60])
def test_near_border_peaks_is_one_wave_over_all_labels_on_any_number_of_threads(seed, reach):
    import numba
    from scipy import ndimage

    from segmap.kernels.labels import border_cells, near_border_peaks

    rng = np.random.default_rng(seed)
    labels = ndimage.median_filter(rng.integers(-1, 6, (40, 55)), size=5).astype(np.int32)
    distance = rng.random(labels.shape) * 5  # which border a cell joins shows in the peaks
    cells, others = border_cells(labels)
    own = labels.ravel()[cells].astype(np.int64)
    lo, hi = np.minimum(own, others), np.maximum(own, others)
    _, border = np.unique(lo * 100 + hi, return_inverse=True)
    side = (own != lo).astype(np.int64)
    args = (labels, distance, cells, border.astype(np.int64), side, int(border.max()) + 1, reach)
    expected = _reference_border_peaks(*args)
    threads = numba.get_num_threads()
    try:
        for n in sorted({1, threads}):
            numba.set_num_threads(n)
            assert np.array_equal(near_border_peaks(*args), expected)
    finally:
        numba.set_num_threads(threads)


def _reference_fusion(n, pairs, saddles, widths, ratio):
    """Fusion by queueing every border of a fused region again, in plain Python."""
    import heapq

    parent = list(range(n))

    def find(x):
        while parent[x] != x:
            x = parent[x]
        return x

    edges = {}
    for (a, b), s, (wa, wb) in zip(pairs.tolist(), saddles.tolist(), widths.tolist()):
        for x, y, wx, wy in ((a, b, wa, wb), (b, a, wb, wa)):
            old = edges.setdefault(x, {}).get(y)
            edges[x][y] = [s, wx, wy] if old is None else [max(old[0], s), max(old[1], wx), max(old[2], wy)]
    heap = [(-v[0] / max(v[1], v[2]), a, b) for a in edges for b, v in edges[a].items() if a < b]
    heapq.heapify(heap)
    while heap:
        negative, a, b = heapq.heappop(heap)
        if find(a) != a or find(b) != b or b not in edges.get(a, {}):
            continue
        if -negative < ratio:
            break
        current = edges[a][b]
        if abs(-negative - current[0] / max(current[1], current[2])) > 1e-12:
            continue  # a stale entry: this border was joined with another since
        parent[b] = a
        del edges[a][b]
        for other, (s, wb, wo) in edges.pop(b).items():
            if other == a:
                continue
            del edges[other][b]
            old = edges[a].get(other)
            new = [s, wb, wo] if old is None else [max(old[0], s), max(old[1], wb), max(old[2], wo)]
            edges[a][other], edges[other][a] = new, [new[0], new[2], new[1]]
        for other, v in edges[a].items():
            lo, hi = min(a, other), max(a, other)
            value = v if lo == a else edges[other][a]
            heapq.heappush(heap, (-value[0] / max(value[1], value[2]), lo, hi))
    return [find(x) for x in range(n)]


@pytest.mark.parametrize("seed", range(8))
def test_fusion_queues_only_what_changed_but_fuses_as_if_it_queued_everything(seed):
    rng = np.random.default_rng(seed)
    n = 300
    # a random planar-ish graph: each basin touches a few of its neighbours in index order
    a = rng.integers(0, n - 1, 900)
    b = np.minimum(a + rng.integers(1, 12, a.size), n - 1)
    pairs = np.unique(np.stack([a, b], axis=1), axis=0)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    saddles = rng.uniform(1, 10, len(pairs))
    widths = saddles[:, None] / rng.uniform(0.6, 1.0, (len(pairs), 2))
    partition = Partition(n)
    fuse_by_saddle(partition, pairs, saddles, widths, 0.8)
    assert partition.roots().tolist() == _reference_fusion(n, pairs, saddles, widths, 0.8)


# -- furniture passages: a border that a freestanding piece of furniture bounds is no door ----
def test_fuse_by_saddle_fuses_a_furniture_passage_down_to_its_own_ratio():
    pairs = np.array([[0, 1]])
    widths = np.array([[1.0, 1.0]])
    for score, passage, fused in ((0.75, False, False), (0.75, True, True), (0.6, True, False)):
        partition = Partition(2)
        count = fuse_by_saddle(partition, pairs, np.array([score]), widths, 0.8,
                               furniture=np.array([passage]), furniture_ratio=0.7)
        assert (count == 1) == fused, (score, passage)
    # Above the fusion ratio a furniture passage skips the convexity test.
    labels = np.full((120, 160), -1, dtype=np.int32)
    labels[:, :80] = 0
    labels[40:80, 80:130] = 1
    for passage, fused in ((False, 0), (True, 1)):
        assert fuse_by_saddle(Partition(2), pairs, np.array([DOUBTFUL]), widths, 0.8,
                              _test_on(labels), np.array([passage]), 0.7) == fused


def test_freestanding_furniture_is_pieces_that_touch_no_wall():
    cells = np.full((100, 160), FREE, dtype=np.uint8)
    walls_around(cells, 3)
    box(cells, 3, 80, 40, 83)        # a wall stub joined to the outer wall
    box(cells, 60, 30, 76, 62)       # a desk, 0.8 x 1.6 m
    box(cells, 70, 70, 72, 74)       # a small box
    box(cells, 20, 100, 90, 150)     # a block of 3.5 x 2.5 m, larger than max_area below
    mask, (row0, col0) = freestanding_furniture(cells == OCCUPIED, 0.05, 4.0)
    furniture = np.zeros(cells.shape, dtype=bool)
    furniture[row0:row0 + mask.shape[0], col0:col0 + mask.shape[1]] = mask
    expected = np.zeros(cells.shape, dtype=bool)
    expected[60:76, 30:62] = expected[70:72, 70:74] = True
    assert np.array_equal(furniture, expected)
    # On a plan drawn on a free margin, the walls (the largest piece) are no furniture; nor,
    # where unknown cells count as free, is a piece beside the unknown space around the map.
    margin = np.full((120, 180), FREE, dtype=np.uint8)
    margin[10:110, 10:170] = cells
    mask, (row0, col0) = freestanding_furniture(margin == OCCUPIED, 0.05, 4.0)
    assert mask.sum() == expected.sum() and (row0, col0) == (70, 40)
    outside = np.zeros(margin.shape, dtype=bool)
    outside[:, :5] = True
    margin[30:40, 5:9] = OCCUPIED  # a small piece beside the unknown space
    mask, _ = freestanding_furniture(margin == OCCUPIED, 0.05, 4.0, outside)
    assert mask.sum() == expected.sum()
    # A map without any: nothing is kept.
    empty = np.full((100, 160), FREE, dtype=np.uint8)
    walls_around(empty, 3)
    box(empty, 3, 80, 40, 83)
    assert freestanding_furniture(empty == OCCUPIED, 0.05, 4.0) is None


def test_a_long_thin_piece_that_touches_no_wall_is_wall_not_furniture():
    # Freestanding, all three: a 0.8 x 1.6 m desk, a rack scanned as thin strokes (an H of
    # 0.1 m strokes, 0.8 m across) and a 0.2 m wall 6 m long (the walls of a block of rooms that a
    # corridor runs round meet no other wall). Compact or short is furniture; the wall is not.
    cells = np.full((120, 200), FREE, dtype=np.uint8)
    walls_around(cells, 3)
    box(cells, 20, 20, 36, 52)       # the desk
    box(cells, 60, 20, 76, 22)       # the rack: two uprights and a crossbar
    box(cells, 60, 34, 76, 36)
    box(cells, 67, 22, 69, 34)
    box(cells, 100, 30, 104, 150)    # the wall
    obstacle = cells == OCCUPIED
    mask, (row0, col0) = freestanding_furniture(obstacle, 0.05, 20.0, None, 8.0, 1.5)
    furniture = np.zeros(cells.shape, dtype=bool)
    furniture[row0:row0 + mask.shape[0], col0:col0 + mask.shape[1]] = mask
    assert furniture[20:36, 20:52].all() and furniture[60:76, 20:22].all()
    assert not furniture[100:104, 30:150].any()
    # Without the shape test every small piece that touches no wall is furniture.
    mask, _ = freestanding_furniture(obstacle, 0.05, 20.0)
    assert mask.sum() == furniture.sum() + 4 * 120


def test_a_desk_across_a_room_does_not_split_it_but_a_wall_of_its_shape_does():
    # A 9 x 4 m room; across its middle, 1.4 m from one long wall, leaving 2.45 m beside it:
    # a 0.5 m deep desk standing free of the wall, or the same shape as a wall joined to it.
    def room(joined):
        cells = np.full((90, 190), FREE, dtype=np.uint8)
        walls_around(cells, 5)
        box(cells, 5 if joined else 8, 92, 36, 102)
        return _grid(cells)

    def regions(grid):
        labels = segment(grid, Params()).labels
        return len(np.unique(labels[labels > 0]))

    assert regions(room(joined=False)) == 1
    assert regions(room(joined=True)) == 2


def test_furniture_passages_read_only_the_ring_a_whole_disc_would_give():
    rng = np.random.default_rng(5)
    obstacle = rng.random((80, 90)) < 0.03
    obstacle[30:34, 40:60] = True
    furniture = freestanding_furniture(obstacle, 0.05, 1e9)
    mask, (row0, col0) = furniture
    free = np.flatnonzero(~obstacle)
    cells = rng.choice(free, 300, replace=False)
    distance = distance_to_false(~obstacle).ravel()[cells]
    found = furniture_passages(cells, distance, furniture, obstacle.shape[1])
    rows, cols = np.divmod(cells, obstacle.shape[1])
    fr, fc = np.nonzero(mask)
    fr, fc = fr + row0, fc + col0
    for k in range(cells.size):
        near = (fr - rows[k]) ** 2 + (fc - cols[k]) ** 2 <= (distance[k] + 1.5) ** 2
        assert found[k] == near.any(), k
    assert found.any() and not found.all()


def test_the_desks_of_furnished_office_a_do_not_split_its_rooms(monkeypatch):
    grid = load_map(shared_path("datasets", "ipa_benchmark", "maps_furnished", "office_a.png"),
                    resolution=0.05, free_above=250)
    truth = ev.read_ground_truth(shared_path("datasets", "ipa_benchmark", "ground_truth",
                                             "office_a.png"))

    # measured: 0.993 with the rule, 0.953 without (rooms split where a desk stands out)
    with_rule = _default_score(grid, truth, "bormann_recall")
    monkeypatch.setattr(fusion, "FURNITURE_PASSAGE", None)
    assert with_rule > 0.985 > _default_score(grid, truth, "bormann_recall")


def test_the_passage_at_lab_intels_inner_corner_joins_its_corridor(monkeypatch):
    # A short stretch of passage between the ring corridor and the inner corridor is as
    # compact as a room; it leads on at its far end, so the convexity test does not keep it
    # apart from the corridor it opens from.
    grid, truth = _benchmark("lab_intel")
    # measured: 0.964 with the leading-on test, 0.950 without
    leading_on = _default_score(grid, truth, "bormann_precision")
    monkeypatch.setattr(fusion, "PASSAGES_LEAD_ON", False)
    assert leading_on > 0.957 > _default_score(grid, truth, "bormann_precision")


def _default_score(grid, truth, measure):
    # One of evaluate_pair's measures of the default segmentation of ``grid``.
    labels = ev.segmentation_from_labels(segment(grid, Params()).labels_in_image_frame())
    return ev.evaluate_pair(labels, truth)[measure]


def two_rooms_with_a_gap(gap_m, resolution=0.05):
    """Two 5 x 5 m rooms side by side; their wall (0.1 m) has a ``gap_m`` gap in its middle."""
    cells = np.full((104, 204), FREE, dtype=np.uint8)
    walls_around(cells, 2)
    box(cells, 0, 101, 104, 103)
    half = int(round(gap_m / resolution / 2))
    cells[52 - half:52 + half, 101:103] = FREE
    return OccupancyGrid(cells=cells, resolution=resolution, origin=(0.0, 0.0, 0.0))


def test_a_wall_with_a_wide_gap_keeps_its_two_rooms_apart(monkeypatch):
    # A 4 m gap in a 5 m wall scores the fusion ratio itself, and the two rooms' union is a
    # rectangle; the walls end on either side of the gap, in line with it.
    grid = two_rooms_with_a_gap(4.0)
    apart = segment(grid, Params())
    assert apart.n_regions == 2
    assert apart.labels[52, 50] != apart.labels[52, 150]
    monkeypatch.setattr(fusion, "WALL_ENDS", False)
    assert segment(grid, Params()).n_regions == 1


def test_a_border_between_wall_ends_is_refused_unless_furniture_bounds_it():
    pairs, widths, saddles = np.array([[0, 1]]), np.array([[1.0, 1.0]]), np.array([SURE])
    for ends, passage, fused in [(False, False, True), (True, False, False), (True, True, True)]:
        partition = Partition(2)
        fuse_by_saddle(partition, pairs, saddles, widths, 0.8, None, np.array([passage]), 0.7,
                       wall_ends=np.array([ends]))
        assert (partition.find(0) == partition.find(1)) == fused


def test_a_fused_border_is_between_wall_ends_where_its_widest_part_is():
    # Basins 1 and 2 fuse (a sure border); of their two borders with basin 0 the wider one,
    # between wall ends, decides, then the narrower.
    pairs = np.array([[0, 1], [0, 2], [1, 2]])
    widths = np.ones((3, 2))
    for ends, fused in [([True, False, False], True), ([False, True, False], False)]:
        partition = Partition(3)
        fuse_by_saddle(partition, pairs, np.array([0.85, 0.9, 1.0]), widths, 0.8,
                       wall_ends=np.array(ends))
        assert partition.find(1) == partition.find(2)
        assert (partition.find(0) == partition.find(1)) == fused


def test_a_crack_neither_fuses_nor_widens_a_border():
    from segmap.fusion import without_cracks

    saddles = np.array([1.0, 2.0, 2.5, 10.0])
    widths = np.array([[30.0, 20.0], [5.0, 6.0], [7.0, 8.0], [11.0, 12.0]])
    kept_saddles, kept_widths = without_cracks(saddles, widths, 2.0)
    assert kept_saddles.tolist() == [0.0, 0.0, 2.5, 10.0]
    assert kept_widths.tolist() == [[0.0, 0.0], [0.0, 0.0], [7.0, 8.0], [11.0, 12.0]]
    assert saddles[0] == 1.0 and widths[0, 0] == 30.0  # the caller's arrays stay as they were
