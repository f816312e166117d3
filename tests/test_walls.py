"""Wall lines (segmap.walls): directions, segments, openings, and what they say about borders.

The maps are built here from rectangles in metres, optionally turned by an
angle, at 0.05 m: a corridor with doors, a row of cubicles open onto a
corridor, two rooms behind a wall with a wide gap.
"""

import math

import numpy as np
import pytest

from segmap.errors import SegmapError
from segmap.fusion import fuse_by_saddle
from segmap.grid import FREE, OCCUPIED
from segmap.kernels.labels import distance_to_false
from segmap.kernels.walls import (across_fronts, between_wall_ends, borders_onto_openings,
                                  cells_beyond_fronts)
from segmap.regions import Partition
from segmap.walls import (LineSides, WallLinesNear, WallParams, WallTest, bay_fronts,
                          border_wall_cells,
                          near_openings, refine_direction, side_counts, snap_borders, wall_lines)

RES = 0.05


def plan(size, walls, angle=0.0):
    """Obstacle mask of ``size`` (rows, cols) cells: walls (r0, c0, r1, c1) in metres, turned by ``angle`` degrees.

    Everything outside the plan's outer wall is an obstacle (as an unknown
    canvas is), so a turned plan sits in a block of obstacle.
    """
    rows, cols = np.mgrid[:size[0], :size[1]].astype(float)
    centre = (np.array(size) - 1) / 2.0
    a = math.radians(angle)
    # Plan coordinates of each cell: turn the cell about the centre by -angle.
    dr, dc = rows - centre[0], cols - centre[1]
    pr = (dr * math.cos(a) - dc * math.sin(a) + centre[0]) * RES
    pc = (dr * math.sin(a) + dc * math.cos(a) + centre[1]) * RES
    obstacle = np.zeros(size, dtype=bool)
    for r0, c0, r1, c1 in walls:
        obstacle |= (pr >= r0) & (pr < r1) & (pc >= c0) & (pc < c1)
    return obstacle


def outline(r0, c0, r1, c1, t=0.15):
    """The four walls of a box from (r0, c0) to (r1, c1) metres, and solid space beyond them."""
    big = 100.0
    return [(r0 - big, -big, r0 + t, big), (r1 - t, -big, r1 + big, big),
            (-big, c0 - big, big, c0 + t), (-big, c1 - t, big, c1 + big)]


def corridor_with_doors(angle=0.0):
    """A 2 m corridor along 16 m, four rooms above it, each with a 0.9 m door."""
    walls = outline(1.0, 1.0, 9.0, 17.0)
    walls.append((6.0, 1.0, 6.15, 17.0))            # the corridor's upper wall
    for k in range(1, 4):                            # walls between the rooms
        walls.append((1.0, 1.0 + 4 * k, 6.0, 1.15 + 4 * k))
    doors = [(6.0, 2.5 + 4 * k, 6.15, 3.4 + 4 * k) for k in range(4)]
    obstacle = plan((200, 380), walls, angle)
    for door in doors:
        obstacle &= ~plan((200, 380), [door], angle)
    return obstacle, doors


def cubicles():
    """A corridor whose upper side is a row of four 2.5 m cubicles open along their whole width.

    The cubicle walls end on the line of the corridor's side wall, which goes
    on for 2 m beyond the row at both ends.
    """
    walls = outline(1.0, 1.0, 8.0, 16.0)
    walls.append((4.0, 1.0, 4.15, 3.0))              # the corridor's side wall, left of the row
    walls.append((4.0, 13.0, 4.15, 16.0))            # and right of it
    for k in range(5):                               # cubicle walls, 0.15 m thick, ending on the line
        c = 3.0 + 2.5 * k
        walls.append((1.0, c - 0.15 if k == 4 else c, 4.15, c + 0.15 if k < 4 else c))
    return plan((180, 340), walls), [(4.0, 3.15 + 2.5 * k, 4.15, 5.5 + 2.5 * k) for k in range(4)]


def two_rooms(gap):
    """Two 6 x 5 m rooms side by side; the wall between them has a central gap ``gap`` m wide."""
    walls = outline(1.0, 1.0, 6.0, 13.0)
    top = 1.0 + (5.0 - gap) / 2
    walls += [(1.0, 7.0, top, 7.15), (top + gap, 7.0, 6.0, 7.15)]
    return plan((140, 280), walls), (top, 7.0, top + gap, 7.15)


def cells_of(box, shape, angle=0.0):
    return plan(shape, [box], angle)


def off(direction, degrees):
    """Degrees between a direction (radians) and ``degrees``, modulo 180."""
    difference = abs(math.degrees(direction) - degrees) % 180.0
    return min(difference, 180.0 - difference)


def test_corridor_directions_and_segments():
    obstacle, _ = corridor_with_doors()
    lines = wall_lines(obstacle, RES)
    assert len(lines.directions) == 2
    assert min(off(d, 0.0) for d in lines.directions) < 0.5
    assert min(off(d, 90.0) for d in lines.directions) < 0.5
    # The corridor's upper wall is long: some segment along the rows lies on it, 2-4 m long
    # between the doors.
    rows_direction = int(np.argmin([off(d, 0.0) for d in lines.directions]))
    along = lines.segments[lines.segment_direction == rows_direction]
    on_wall = along[(np.abs(along[:, 0] - 121) <= 3) & (np.abs(along[:, 2] - 121) <= 3)]
    lengths = np.abs(on_wall[:, 3] - on_wall[:, 1]) * RES
    assert on_wall.shape[0] >= 4
    assert lengths.max() >= 2.5
    assert lengths.max() <= 16.0


@pytest.mark.parametrize("angle", [0.0, 30.0])
def test_door_gaps_are_openings_and_the_corridor_is_not(angle):
    obstacle, doors = corridor_with_doors(angle)
    lines = wall_lines(obstacle, RES)
    if angle:
        assert min(off(d, angle) for d in lines.directions) < 0.5
        assert min(off(d, 90.0 + angle) for d in lines.directions) < 0.5
    near = near_openings(lines.openings, RES, 0.1)
    for door in doors:
        gap = cells_of(door, obstacle.shape, angle) & ~obstacle
        # Every door's gap lies on a wall line that goes on at both of its sides.
        assert near[gap].mean() > 0.9
    # The corridor itself is free of openings: nothing runs along or across its middle.
    middle = cells_of((7.3, 2.0, 7.7, 16.0), obstacle.shape, angle)
    assert not lines.openings[middle].any()


def test_cubicle_fronts_are_openings():
    obstacle, fronts = cubicles()
    lines = wall_lines(obstacle, RES)
    near = near_openings(lines.openings, RES, 0.1)
    for front in fronts:
        line = cells_of(front, obstacle.shape) & ~obstacle
        assert near[line].mean() > 0.9
    # The cubicles' own insides hold no opening (their walls end on the line, not in them).
    assert not lines.openings[cells_of((1.5, 3.5, 3.5, 12.5), obstacle.shape)].any()


def test_wide_gap_is_an_opening_up_to_max_opening():
    obstacle, gap = two_rooms(2.5)
    lines = wall_lines(obstacle, RES)
    cells = cells_of(gap, obstacle.shape) & ~obstacle
    assert near_openings(lines.openings, RES, 0.1)[cells].mean() > 0.9
    narrow = wall_lines(obstacle, RES, WallParams(max_opening=2.0))
    assert not narrow.openings[cells].any()


def test_ragged_walls_still_give_the_doors():
    obstacle, doors = corridor_with_doors()
    rng = np.random.default_rng(4)
    # Dents and bumps of one cell along every wall face, as a scan draws them.
    faces = obstacle ^ np.roll(obstacle, 1, axis=0)
    flip = faces & (rng.random(obstacle.shape) < 0.3)
    ragged = obstacle ^ flip
    lines = wall_lines(ragged, RES)
    near = near_openings(lines.openings, RES, 0.15)
    hit = [near[cells_of(door, obstacle.shape) & ~ragged].mean() for door in doors]
    assert min(hit) > 0.8


def test_separation_tells_a_door_from_a_cut_across_the_corridor():
    obstacle, doors = corridor_with_doors()
    lines = wall_lines(obstacle, RES)
    # Labels: 0 the corridor's left half, 1 its right half, 2 the first room.
    labels = np.full(obstacle.shape, -1, dtype=np.int32)
    corridor = cells_of((6.15, 1.15, 8.85, 16.85), obstacle.shape) & ~obstacle
    labels[corridor] = 0
    labels[corridor & cells_of((0.0, 9.0, 20.0, 20.0), obstacle.shape)] = 1
    room = cells_of((1.15, 1.15, 6.0, 5.0), obstacle.shape) & ~obstacle
    labels[room] = 2
    # The door's own cells go with the room, as the fill would give them to either side.
    labels[cells_of(doors[0], obstacle.shape) & ~obstacle] = 2
    sides = LineSides(side_counts(labels, lines, round(1.0 / RES)), 3)
    assert sides.separation(0, 2) > 0.9
    assert sides.separation(0, 1) == 0.0
    # Once the room has joined the corridor's left half, that region and the right half are
    # still not separated by a wall line.
    sides.fused(0, 2)
    assert sides.separation(0, 1) == 0.0


def test_snap_moves_a_border_off_the_line_onto_it():
    obstacle, gap = two_rooms(2.5)
    lines = wall_lines(obstacle, RES)
    free = ~obstacle
    # The left room's label reaches 0.6 m into the right room through the gap, as a
    # mean-shift basin may: a border beside the wall line, not on it.
    left = free & cells_of((0.0, 0.0, 20.0, 7.75), obstacle.shape)
    labels = np.where(free, np.where(left, 0, 1), -1).astype(np.int32)
    beyond = free & cells_of((gap[0], 7.3, gap[2], 7.75), obstacle.shape)
    assert (labels[beyond] == 0).all()
    moved = snap_borders(labels, lines, round(1.0 / RES))
    assert moved > 0
    assert (labels[beyond] == 1).all()
    # Cells away from the gap keep their labels: the left room stays whole on its side.
    assert (labels[free & cells_of((1.2, 1.2, 5.8, 6.8), obstacle.shape)] == 0).all()
    assert (labels[free & cells_of((1.2, 7.8, 5.8, 12.8), obstacle.shape)] == 1).all()
    # A border already on the line stays where it is.
    again = labels.copy()
    snap_borders(again, lines, round(1.0 / RES))
    assert np.array_equal(again, labels)


def test_border_wall_cells_counts_the_border_along_the_line():
    obstacle, gap = two_rooms(2.5)
    lines = wall_lines(obstacle, RES)
    labels = np.full(obstacle.shape, -1, dtype=np.int32)
    free = ~obstacle
    labels[free & cells_of((0.0, 0.0, 20.0, 7.075), obstacle.shape)] = 0
    labels[free & ~cells_of((0.0, 0.0, 20.0, 7.075), obstacle.shape)] = 1
    cells, on = border_wall_cells(labels, np.array([[0, 1]]), near_openings(lines.openings, RES))
    assert cells[0] > 0
    assert on[0] == cells[0]


def test_empty_and_solid_maps_have_no_lines():
    for obstacle in (np.zeros((50, 60), dtype=bool), np.ones((50, 60), dtype=bool)):
        lines = wall_lines(obstacle, RES)
        assert lines.directions.size == 0
        assert lines.segments.shape == (0, 4)
        assert not lines.openings.any()


def test_same_lines_every_run():
    obstacle, _ = cubicles()
    first, second = wall_lines(obstacle, RES), wall_lines(obstacle.copy(), RES)
    assert np.array_equal(first.segments, second.segments)
    assert np.array_equal(first.pieces, second.pieces)
    assert np.array_equal(first.openings, second.openings)


@pytest.mark.parametrize("changes", [{"min_length": 0}, {"max_opening": -1.0}, {"roughness": -0.1},
                                     {"angle_tolerance": 50.0}, {"line_distance": True}])
def test_bad_parameters_are_one_line_errors(changes):
    with pytest.raises(SegmapError):
        WallParams(**changes)


def test_wall_test_refuses_a_fusion_across_a_wide_gap_in_a_wall():
    # Two rooms behind a wall with a 2.5 m gap: their border scores as high as a cut across a
    # corridor (the space does not widen behind so wide a gap), so fusion alone joins them;
    # the wall line that goes on on both sides of the gap keeps them apart. Basins: 0, 1 the
    # left room's halves (top, bottom), 2 the right room.
    obstacle, gap = two_rooms(2.5)
    lines = wall_lines(obstacle, RES)
    free = ~obstacle
    labels = np.where(free, 2, -1).astype(np.int32)
    left = free & cells_of((0.0, 0.0, 20.0, 7.075), obstacle.shape)
    labels[left] = 0
    labels[left & cells_of((3.5, 0.0, 20.0, 20.0), obstacle.shape)] = 1
    sides = LineSides(side_counts(labels, lines, round(1.0 / RES)), 3)
    pairs = np.array([[0, 1], [0, 2], [1, 2]])
    saddles = np.array([40.0, 25.0, 25.0])          # cells: wide borders everywhere
    widths = np.array([[42.0, 42.0], [28.0, 28.0], [28.0, 28.0]])
    plain = Partition(3)
    fuse_by_saddle(plain, pairs, saddles, widths, 0.8)
    assert len(set(plain.roots().tolist())) == 1
    walled = Partition(3)
    fuse_by_saddle(walled, pairs, saddles, widths, 0.8, WallTest(sides, below=0.95))
    roots = walled.roots()
    assert roots[0] == roots[1] != roots[2]


def test_wall_test_leaves_high_scores_and_unseparated_pairs_to_the_inner_decision():
    class Refuse:
        def __init__(self):
            self.asked, self.joined = [], []

        def allows(self, a, b, score, leads_on=None):
            self.asked.append((a, b))
            return False

        def fused(self, keep, gone):
            self.joined.append((keep, gone))

    counts = np.array([[0, 0, 0, 50], [0, 1, 1, 50]])   # piece 0 separates basins 0 and 1
    inner = Refuse()
    test = WallTest(LineSides(counts, 3), min_separation=0.9, below=0.87, inner=inner)
    assert not test.allows(0, 1, 0.85)
    assert inner.asked == []
    assert not test.allows(0, 2, 0.85)                  # no piece between them: the inner decides
    assert inner.asked == [(0, 2)]
    test.allows(0, 1, 0.9)                              # scores above below: the inner decides
    assert inner.asked[-1] == (0, 1)
    test.fused(0, 2)
    assert inner.joined == [(0, 2)]


def test_wall_lines_near_a_saddle_tell_a_door_from_a_cut_across_the_corridor():
    # The same question as the separation test, asked of the lines found in a window around
    # one cell of each border: the door of the first room, and a cut across the corridor
    # between two rooms' walls (a cut in line with one is on that wall's extension).
    obstacle, doors = corridor_with_doors()
    labels = np.full(obstacle.shape, -1, dtype=np.int32)
    corridor = cells_of((6.15, 1.15, 8.85, 16.85), obstacle.shape) & ~obstacle
    labels[corridor] = 0
    labels[corridor & cells_of((0.0, 11.0, 20.0, 20.0), obstacle.shape)] = 1
    labels[cells_of((1.15, 1.15, 6.0, 5.0), obstacle.shape) & ~obstacle] = 2
    labels[cells_of(doors[0], obstacle.shape) & ~obstacle] = 2
    near = WallLinesNear(obstacle, labels, RES)
    width = obstacle.shape[1]
    joined = {0: 0, 1: 1, 2: 0}                     # after the room joined the left half

    def region_of(basins):
        return np.array([joined.get(basin, -1) for basin in basins.tolist()])

    door = round(6.1 / RES) * width + round(2.95 / RES)
    middle = round(7.5 / RES) * width + round(11.0 / RES)
    in_line = round(7.5 / RES) * width + round(9.0 / RES)
    assert near.between(0, 2, door)
    assert not near.between(0, 1, middle)
    # Regions are sets of basins: the room with the corridor's left half, against the right half.
    assert not near.between(0, 1, middle, region_of)
    assert not near.between(0, 1, door, region_of)
    split_in_line = labels.copy()
    split_in_line[corridor] = 0
    split_in_line[corridor & cells_of((0.0, 9.15, 20.0, 20.0), obstacle.shape)] = 1
    assert WallLinesNear(obstacle, split_in_line, RES).between(0, 1, in_line)
    assert near.radius == math.ceil((3.0 + 0.5 + 1.0) / RES)


def test_wall_lines_near_a_cell_at_the_map_edge_and_in_open_space():
    # A window cut by the map's edge, and one with no wall in it at all.
    obstacle = np.zeros((300, 300), dtype=bool)
    obstacle[:, :3] = True
    labels = np.zeros(obstacle.shape, dtype=np.int32)
    labels[:, 150:] = 1
    near = WallLinesNear(obstacle, labels, RES)
    assert not near.between(0, 1, 5 * 300 + 4)
    assert not near.between(0, 1, 150 * 300 + 150)


def test_refine_direction_scores_every_candidate_as_one_at_a_time_would():
    # The candidates are scored in blocks of rows; the choice must be the one a plain loop over
    # the candidates, nearest the given direction first, makes.
    rng = np.random.default_rng(3)
    t = rng.uniform(0, 200, 400)
    rows = np.round(40 + t * math.sin(0.31) + rng.normal(0, 0.6, t.size))
    cols = np.round(10 + t * math.cos(0.31) + rng.normal(0, 0.6, t.size))

    def one_at_a_time(direction, span=3.0, step=0.1):
        best, best_score = direction, -1.0
        offsets = np.arange(-span, span + step / 2, step)
        for offset in offsets[np.argsort(np.abs(offsets), kind="stable")]:
            a = direction + math.radians(offset)
            rho = rows * math.cos(a) - cols * math.sin(a)
            rho = rho - rho.min()
            low = np.floor(rho).astype(np.int64)
            share = rho - low
            counts = (np.bincount(low, weights=1.0 - share, minlength=low.max() + 2)
                      + np.bincount(low + 1, weights=share, minlength=low.max() + 2))
            score = float((counts * counts).sum())
            if score > best_score * (1.0 + 1e-9):
                best, best_score = a, score
        return float(np.mod(best, np.pi))

    for direction in (0.29, 0.31, 0.335, 1.2):
        assert refine_direction(rows, cols, direction) == pytest.approx(one_at_a_time(direction),
                                                                        abs=1e-12)


def test_side_counts_are_sorted_by_piece_label_and_side():
    obstacle, _ = corridor_with_doors()
    lines = wall_lines(obstacle, RES)
    rng = np.random.default_rng(0)
    labels = np.where(obstacle, -1, rng.integers(0, 7, obstacle.shape)).astype(np.int32)
    counts = side_counts(labels, lines, round(1.0 / RES), kinds=(0, 1))
    assert counts.shape[1] == 4 and counts.shape[0] > 0
    keys = counts[:, :3]
    order = np.lexsort(keys.T[::-1])
    assert np.array_equal(order, np.arange(len(keys)))
    assert len(np.unique(keys, axis=0)) == len(keys)
    assert set(np.unique(counts[:, 2]).tolist()) <= {0, 1} and (counts[:, 3] > 0).all()


def _saddle_between(cells, row, col, labels=None, scale=4.0):
    # Whether the border of basins 0 and 1 whose saddle is (row, col) lies between wall ends;
    # ``labels`` defaults to the free space split into basin 0 left of ``col`` and 1 from it.
    obstacle = cells == OCCUPIED
    distance = distance_to_false(~obstacle)
    if labels is None:
        labels = np.where(np.arange(cells.shape[1]) < col, 0, 1) * np.ones_like(cells, np.int32)
    labels = np.where(obstacle, -1, labels).astype(np.int32)
    between, openings = between_wall_ends(obstacle, distance, labels, np.array([[0, 1]]),
                                          np.array([row * cells.shape[1] + col]), scale, scale)
    assert np.isnan(openings[0]).all() != between[0]  # an opening exactly where one is found
    return bool(between[0])


def _rooms_by_rows(shape, first_row):
    # Basin 0 above ``first_row``, 1 from it down.
    return np.where(np.arange(shape[0])[:, None] < first_row, 0, 1) * np.ones(shape, np.int32)


def test_wall_ends_are_found_at_a_gap_in_a_wall_and_nowhere_else():
    cells = np.full((104, 204), FREE, dtype=np.uint8)
    cells[:2] = cells[-2:] = OCCUPIED
    cells[:, :2] = cells[:, -2:] = OCCUPIED
    cells[:, 101:103] = OCCUPIED
    cells[22:82, 101:103] = FREE                   # a 3 m gap in the wall between two rooms
    assert _saddle_between(cells, 52, 101)
    assert not _saddle_between(cells, 52, 50)      # a room's middle: walls' faces all round
    corridor = np.full((60, 200), OCCUPIED, dtype=np.uint8)
    corridor[20:40, :] = FREE                       # a 1 m corridor
    corridor[:20, 100:102] = OCCUPIED               # a partition meeting its wall from behind
    corridor[:18, 60:140] = FREE
    corridor[:18, 100:102] = OCCUPIED
    assert not _saddle_between(corridor, 30, 101)  # a cut across it at the partition
    assert not _saddle_between(corridor, 30, 10)   # its end: a wall's face and the edge
    assert not _saddle_between(cells, 0, 0)        # no clearance at all
    assert not _saddle_between(cells, 52, 2)       # beside the outer wall


def test_a_gap_between_wall_ends_is_no_boundary_where_it_does_not_part_the_two_basins():
    cells = np.full((104, 204), FREE, dtype=np.uint8)
    cells[:2] = cells[-2:] = OCCUPIED
    cells[:, :2] = cells[:, -2:] = OCCUPIED
    cells[:, 101:103] = OCCUPIED
    cells[22:82, 101:103] = FREE
    # Both sides of the gap in one basin, the other basin below it: the gap parts neither.
    assert not _saddle_between(cells, 52, 101, _rooms_by_rows(cells.shape, 90))


def _bays_and_corridor(open_share, bays=3):
    # A row of 3 m x 4 m bays (three unless told) above a 2 m corridor, each open onto it along
    # ``open_share`` of its front: 0.1 m walls, and the rest of the front a stub on either side
    # of each partition.
    width = 60 * bays + 4
    cells = np.full((124, width), OCCUPIED, dtype=np.uint8)
    cells[2:122, 2:width - 2] = FREE
    for k in range(1, bays):
        cells[2:82, 60 * k:60 * k + 2] = OCCUPIED
    cells[81:83, 2:width - 2] = OCCUPIED
    stub = round(60 * (1 - open_share) / 2)
    for k in range(bays):
        cells[81:83, 60 * k + stub + 2:60 * (k + 1) - stub] = FREE
    return cells


def test_a_bay_open_along_most_of_its_front_is_between_wall_ends():
    cells = _bays_and_corridor(0.8)
    # The bay's border with the corridor lies a little inside the bay, off the line of its
    # front (where the mean-shift puts it): the stubs' ends still part the bay from the corridor.
    assert _saddle_between(cells, 72, 91, _rooms_by_rows(cells.shape, 73))
    # Two pieces of the corridor in front of two bays: the cut runs across the corridor under
    # a partition's end, whose stubs end no opening between the pieces.
    assert not _saddle_between(cells, 102, 61)


def test_a_border_kept_at_an_opening_moves_onto_it():
    cells = _bays_and_corridor(0.8)
    obstacle = cells == OCCUPIED
    # The corridor's basin reaches 0.4 m into the middle bay, as the mean-shift leaves it.
    labels = np.where(obstacle, -1, _rooms_by_rows(cells.shape, 73)).astype(np.int32)
    pairs = np.array([[0, 1]])
    between, openings = between_wall_ends(obstacle, distance_to_false(~obstacle), labels, pairs,
                                          np.array([72 * cells.shape[1] + 91]), 4.0, 4.0)
    assert between[0]
    before = labels.copy()
    moved = borders_onto_openings(labels, np.array([0, 1], dtype=np.int32), pairs, openings)
    assert moved > 0
    assert (labels[73:81, 70:112] == 0).all()       # the bay ends at its front's line
    assert (labels[84:, :] == before[84:, :]).all()  # the corridor's own side keeps its cells
    assert (labels[:, :62] == before[:, :62]).all()  # the other bays' fronts are not this one
    # Regions already one (or gone) are left as they are.
    again = before.copy()
    assert borders_onto_openings(again, np.array([0, 0], dtype=np.int32), pairs, openings) == 0
    assert borders_onto_openings(again, np.array([0, -1], dtype=np.int32), pairs, openings) == 0
    assert (again == before).all()


def test_a_door_beside_a_cut_across_a_corridor_does_not_part_the_corridor():
    cells = np.full((104, 204), OCCUPIED, dtype=np.uint8)
    cells[60:100, 2:202] = FREE                     # a 2 m corridor
    cells[2:58, 2:202] = FREE                       # a room along it, behind a wall
    cells[58:60, 92:110] = FREE                     # the room's 0.9 m door
    # Seen from a point below the door its nearer jamb is the nearest obstacle, and the other
    # jamb lies across the door in line: the door parts the room from the corridor ...
    assert _saddle_between(cells, 70, 101, _rooms_by_rows(cells.shape, 59))
    # ... but not the corridor's two pieces, meeting under it.
    labels = np.where(np.arange(204) < 101, 0, 1) * np.ones((104, 204), np.int32)
    labels[:59] = 2
    assert not _saddle_between(cells, 70, 101, labels)


def test_no_wall_ends_where_the_distance_knows_no_obstacle():
    obstacle = np.zeros((30, 30), dtype=bool)
    distance = np.full((30, 30), np.inf)
    labels = np.zeros((30, 30), dtype=np.int32)
    between, openings = between_wall_ends(obstacle, distance, labels, np.array([[0, 1], [0, 1]]),
                                          np.array([465, -1]), 4.0, 4.0)
    assert not between.any() and np.isnan(openings).all()


def _fronts_of(cells, seeds):
    # bay_fronts of a drawn plan (0.05 m cells), from saddles at the (row, col) ``seeds``.
    obstacle = cells == OCCUPIED
    distance = distance_to_false(~obstacle)
    saddles = np.array([r * cells.shape[1] + c for r, c in seeds], dtype=np.int64)
    return bay_fronts(obstacle, distance, saddles, RES, 0.2, 20.0)


def _corridor_seeds(cells):
    # A seed every metre along the corridor below the bays, as the borders across it give.
    return [(102, c) for c in range(10, cells.shape[1] - 10, 20)]


def test_the_fronts_of_a_row_of_open_bays_run_from_tip_to_tip():
    cells = _bays_and_corridor(1.0, bays=5)
    fronts = _fronts_of(cells, _corridor_seeds(cells))
    assert len(fronts)
    # On the line of the partitions' tips (their last row is 82), across the bays' width,
    # pointing from the bays to the corridor (down, +row), one from each tip to either side.
    assert len(fronts) == 8
    assert np.all(np.abs(fronts[:, [0, 2]] - 82) <= 1.0)
    assert np.all(fronts[:, 4] > 0.99)
    spans = np.abs(fronts[:, 3] - fronts[:, 1])
    assert np.all((spans > 50) & (spans < 62))


def test_no_fronts_without_a_row_of_partitions():
    # Two partitions are no row: a bay of its own (or a door's jambs) is left to the fusion.
    cells = _bays_and_corridor(1.0)
    assert len(_fronts_of(cells, _corridor_seeds(cells))) == 0
    # Partitions that stand free of the building's walls (racks, a pallet's outline) are none.
    racks = _bays_and_corridor(1.0, bays=5)
    racks[2:20, 2:-2] = FREE
    assert len(_fronts_of(racks, _corridor_seeds(racks))) == 0
    # Doors facing each other across a corridor: each jamb has the wall going on across its
    # door ahead of it, so no jamb is a partition's tip.
    doors = np.full((104, 204), OCCUPIED, dtype=np.uint8)
    doors[42:62, 2:202] = FREE                     # a 1 m corridor
    doors[2:40, 2:202] = FREE                      # rooms above it
    doors[64:102, 2:202] = FREE                    # and below it
    for c in (40, 100, 160):
        doors[2:40, c:c + 2] = OCCUPIED            # walls between the rooms
        doors[64:102, c:c + 2] = OCCUPIED
    for c in (20, 70, 130, 180):
        doors[40:42, c - 9:c + 9] = FREE           # 0.9 m doors, facing each other
        doors[62:64, c - 9:c + 9] = FREE
    assert len(_fronts_of(doors, [(52, c) for c in range(10, 200, 10)])) == 0


def test_a_border_across_a_front_is_one_between_a_bay_and_the_corridor():
    cells = _bays_and_corridor(1.0)
    obstacle = cells == OCCUPIED
    distance = distance_to_false(~obstacle)
    fronts = np.array([[81.0, 62.0, 81.0, 120.0, 1.0, 0.0]])
    labels = np.where(obstacle, -1, 0).astype(np.int32)
    labels[82:] = 1                                 # the corridor below the middle bay's front
    labels[:, :60] = np.where(obstacle[:, :60], -1, 2)
    pairs = np.array([[0, 1], [1, 2]])
    saddles = np.array([82 * 184 + 91, 102 * 184 + 61])
    across, openings = across_fronts(labels, distance, pairs, saddles, fronts, 10)
    assert across.tolist() == [True, False]     # the bay's front; a cut under a partition
    assert np.allclose(openings[0], fronts[0, :4]) and np.isnan(openings[1]).all()


def test_the_corridor_a_bay_took_beyond_its_front_is_cut_off():
    cells = _bays_and_corridor(1.0)
    obstacle = cells == OCCUPIED
    region = np.where(obstacle, -1, 0).astype(np.int32)
    region[:, 61:] = np.where(obstacle[:, 61:], -1, 1)   # the middle bay and the corridor below it
    region[:, 121:] = np.where(obstacle[:, 121:], -1, 2)
    beyond = cells_beyond_fronts(region, np.array([[81.0, 62.0, 81.0, 120.0, 1.0, 0.0]]), 2.0)
    assert beyond.any()
    assert not beyond[:82].any()                         # nothing behind the front
    assert (region[beyond] == 1).all()                   # only the middle bay's region
    assert beyond[82:122, 62:120][~obstacle[82:122, 62:120]].all()


def test_the_fronts_are_the_same_on_one_and_two_threads():
    import numba

    cells = _bays_and_corridor(1.0, bays=5)
    threads = numba.get_num_threads()
    try:
        found = []
        for n in sorted({1, threads}):
            numba.set_num_threads(n)
            found.append(_fronts_of(cells, _corridor_seeds(cells)))
    finally:
        numba.set_num_threads(threads)
    assert len(found[0]) == 8
    assert all(np.array_equal(found[0], other) for other in found)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_neighbours_within_finds_every_pair_a_full_comparison_finds(seed):
    from segmap.kernels.walls import first_of_groups, neighbours_within

    rng = np.random.default_rng(seed)
    points = rng.uniform(-20, 60, (300, 2))
    others = np.concatenate([rng.uniform(0, 40, (200, 2)), points[:50] + 0.5])
    starts, found = neighbours_within(points, others, 3.0)
    gaps = np.hypot(points[:, None, 0] - others[None, :, 0], points[:, None, 1] - others[None, :, 1])
    for i in range(len(points)):
        assert found[starts[i]:starts[i + 1]].tolist() == np.flatnonzero(gaps[i] <= 3.0).tolist()
    # The first of each group of repeats, as a greedy pass over the points in order keeps them.
    directions = np.where(rng.random((300, 1)) < 0.5, [[1.0, 0.0]], [[0.0, 1.0]])
    kept = []
    for i in range(len(points)):
        if not any(np.hypot(*(points[i] - points[j])) <= 3.0 and directions[i] @ directions[j] >= 0.9
                   for j in kept):
            kept.append(i)
    assert first_of_groups(points, directions, 3.0, 0.9).tolist() == kept
