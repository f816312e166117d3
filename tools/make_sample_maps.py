"""Generate the sample maps in maps/: NAME.yaml + NAME.pgm as ROS 1 map_saver writes them.

Run from the repository root::

    .venv/bin/python tools/make_sample_maps.py            # rewrites maps/
    .venv/bin/python tools/make_sample_maps.py --out DIR  # somewhere else

Everything is drawn with numpy and scipy from fixed seeds, so the output is
the same byte for byte on every run; a test regenerates the maps and compares.

The maps (0.05 m per cell):

* ``office``: a floor of about 19 x 14 m inside a 20 x 15 m image: an east-west
  corridor with four rooms north of it and four south, one of those split
  into a front room and a back room reached through it, a connecting door
  between two north rooms, an entrance at the west end, and a rim of
  unknown outside the building.
* ``office_cluttered``: the same floor as a laser scan would leave it: ragged
  wall faces, furniture (cabinets against walls, tables seen as four legs,
  round bins), unscanned patches, salt noise and a few unobserved cells.
* ``office_rotated``: ``office`` turned by 17 degrees inside the image with
  yaw 0, as when a SLAM run starts askew; nothing is axis-aligned.
* ``rubble``: an outdoor or collapsed area of 20 x 20 m with no rooms:
  obstacles of every size (rocks, slabs, beams, irregular heaps whose insides
  were never seen) inside an irregular scanned region.
"""

import argparse
from pathlib import Path

import numpy as np
from scipy import ndimage

RESOLUTION = 0.05  # metres per cell
FREE, OCCUPIED, UNKNOWN = 0, 1, 2
# map_saver: free -> 254, occupied -> 0, anything else -> 205.
GREY_OF_STATE = np.array([254, 0, 205], dtype=np.uint8)

OUTER_WALL = 4  # cells: 0.2 m
INNER_WALL = 3  # cells: 0.15 m
DOOR = 18  # cells: 0.9 m
ENTRANCE = 20  # cells: 1.0 m


# ---------------------------------------------------------------------------
# The office floor


def office_floor(seed=2):
    """The clean office floor and its rooms.

    Parameters
    ----------
    seed : int
        Seed of the room widths and door positions.

    Returns
    -------
    cells : ndarray of uint8, shape (300, 400)
        FREE / OCCUPIED / UNKNOWN, row 0 at the top.
    rooms : list of tuple
        ``(row0, col0, row1, col1)`` (end-exclusive) of each room's free interior.
    doorways : ndarray of bool, shape (300, 400)
        The cells of every door opening, so clutter can keep them clear.
    """
    rng = np.random.default_rng(seed)
    height, width = 300, 400
    top, left, bottom, right = 12, 12, 288, 388  # the building's outer faces
    cells = np.full((height, width), UNKNOWN, dtype=np.uint8)
    doorways = np.zeros((height, width), dtype=bool)
    cells[top:bottom, left:right] = OCCUPIED
    inner = (top + OUTER_WALL, left + OUTER_WALL, bottom - OUTER_WALL, right - OUTER_WALL)
    cells[inner[0]:inner[2], inner[1]:inner[3]] = FREE

    corridor_top, corridor_bottom = 132, 168  # 1.8 m of corridor
    cells[corridor_top - INNER_WALL:corridor_top, inner[1]:inner[3]] = OCCUPIED
    cells[corridor_bottom:corridor_bottom + INNER_WALL, inner[1]:inner[3]] = OCCUPIED

    rooms = []
    north = _split_into_rooms(cells, rng, inner[0], corridor_top - INNER_WALL, inner[1], inner[3], 4)
    south = _split_into_rooms(cells, rng, corridor_bottom + INNER_WALL, inner[2], inner[1], inner[3], 4)
    for row0, col0, row1, col1 in north:
        _door_in_row_wall(cells, doorways, rng, corridor_top - INNER_WALL, col0, col1)
    for row0, col0, row1, col1 in south:
        _door_in_row_wall(cells, doorways, rng, corridor_bottom, col0, col1)

    # Two north rooms share a connecting door.
    _, _, row1, col1 = north[1]
    door_row = int(rng.integers(inner[0] + 10, row1 - DOOR - 10))
    _open(cells, doorways, door_row, col1, door_row + DOOR, col1 + INNER_WALL)

    # The third south room gets a back room, reached only through it.
    row0, col0, row1, col1 = south[2]
    split = row0 + (row1 - row0) // 2
    cells[split:split + INNER_WALL, col0:col1] = OCCUPIED
    _door_in_row_wall(cells, doorways, rng, split, col0, col1)
    south[2:3] = [(row0, col0, split, col1), (split + INNER_WALL, col0, row1, col1)]

    # The entrance at the corridor's west end, and the bit of outside seen through it.
    door0 = corridor_top + (corridor_bottom - corridor_top - ENTRANCE) // 2
    _open(cells, doorways, door0, left, door0 + ENTRANCE, inner[1])
    rows, cols = np.ogrid[:height, :width]
    seen_outside = ((rows - (door0 + ENTRANCE / 2)) ** 2 + (cols - left) ** 2 < 11 ** 2) & (cols < left)
    cells[seen_outside] = FREE

    rooms.extend(north)
    rooms.extend(south)
    return cells, rooms, doorways


def _split_into_rooms(cells, rng, row0, row1, col0, col1, count):
    """Split a band into ``count`` rooms with walls at random positions; returns the rooms."""
    span = col1 - col0 - (count - 1) * INNER_WALL
    weights = rng.uniform(0.8, 1.25, count)
    widths = np.floor(span * weights / weights.sum()).astype(int)
    widths[-1] = span - widths[:-1].sum()
    rooms = []
    start = col0
    for room_width in widths:
        rooms.append((row0, start, row1, start + room_width))
        start += room_width
        if start < col1:
            cells[row0:row1, start:start + INNER_WALL] = OCCUPIED
            start += INNER_WALL
    return rooms


def _door_in_row_wall(cells, doorways, rng, wall_row, col0, col1):
    """Open a door in the horizontal wall starting at ``wall_row``, within columns col0..col1."""
    door_col = int(rng.integers(col0 + 8, col1 - DOOR - 8))
    _open(cells, doorways, wall_row, door_col, wall_row + INNER_WALL, door_col + DOOR)


def _open(cells, doorways, row0, col0, row1, col1):
    cells[row0:row1, col0:col1] = FREE
    doorways[row0:row1, col0:col1] = True


# ---------------------------------------------------------------------------
# The same floor as a scan leaves it


def cluttered_office(cells, rooms, doorways, seed=3):
    """``cells`` with furniture, ragged walls, unscanned patches and noise.

    Parameters
    ----------
    cells : ndarray of uint8
        The clean floor from :func:`office_floor`.
    rooms : list of tuple
        Its rooms.
    doorways : ndarray of bool
        Its door openings; furniture and unscanned patches keep clear of them.
    seed : int
        Seed of everything added.

    Returns
    -------
    ndarray of uint8
    """
    rng = np.random.default_rng(seed)
    cells = cells.copy()
    # Keep a walking width in front of every door clear.
    keep_clear = ndimage.binary_dilation(doorways, iterations=DOOR // 2)
    for room in rooms:
        _furnish(cells, rng, room, keep_clear)
    _unscanned_corners(cells, rng, rooms, keep_clear)
    _ragged_walls(cells, rng)
    _speckle(cells, rng)
    return cells


def _place(cells, rng, keep_clear, candidates, value, attempts=30):
    """Set ``value`` on the first candidate mask that avoids ``keep_clear``."""
    for _ in range(attempts):
        mask = candidates(rng)
        if not (mask & keep_clear).any():
            cells[mask & (cells == FREE)] = value
            return True
    return False


def _furnish(cells, rng, room, keep_clear):
    row0, col0, row1, col1 = room
    rows, cols = np.ogrid[:cells.shape[0], :cells.shape[1]]

    def rectangle(top, left, bottom, right):
        return (rows >= top) & (rows < bottom) & (cols >= left) & (cols < right)

    def cabinet(rng):
        # A cabinet or shelf 0.4-0.6 m deep against one of the room's walls.
        depth, length = int(rng.integers(8, 13)), int(rng.integers(20, 40))
        side = rng.integers(4)
        if side < 2:
            start = int(rng.integers(col0, col1 - length))
            top = row0 if side == 0 else row1 - depth
            return rectangle(top, start, top + depth, start + length)
        start = int(rng.integers(row0, row1 - length))
        left = col0 if side == 2 else col1 - depth
        return rectangle(start, left, start + length, left + depth)

    def table(rng):
        # 1.6 x 0.8 m, seen by the laser only as its four legs.
        height, width, leg = 16, 32, 3
        top = int(rng.integers(row0 + 18, row1 - height - 18))
        left = int(rng.integers(col0 + 18, col1 - width - 18))
        legs = np.zeros(cells.shape, dtype=bool)
        for leg_row in (top, top + height - leg):
            for leg_col in (left, left + width - leg):
                legs[leg_row:leg_row + leg, leg_col:leg_col + leg] = True
        return legs

    def bin_or_plant(rng):
        radius = int(rng.integers(3, 7))
        centre_row = int(rng.integers(row0 + radius + 4, row1 - radius - 4))
        centre_col = int(rng.integers(col0 + radius + 4, col1 - radius - 4))
        return (rows - centre_row) ** 2 + (cols - centre_col) ** 2 <= radius ** 2

    _place(cells, rng, keep_clear, cabinet, OCCUPIED)
    _place(cells, rng, keep_clear, table, OCCUPIED)
    if rng.random() < 0.6:
        _place(cells, rng, keep_clear, bin_or_plant, OCCUPIED)


def _unscanned_corners(cells, rng, rooms, keep_clear):
    rows, cols = np.ogrid[:cells.shape[0], :cells.shape[1]]
    for index in rng.choice(len(rooms), size=4, replace=False):
        row0, col0, row1, col1 = rooms[index]
        inside = (rows >= row0) & (rows < row1) & (cols >= col0) & (cols < col1)

        def corner_patch(rng):
            corner_row = row0 if rng.random() < 0.5 else row1
            corner_col = col0 if rng.random() < 0.5 else col1
            radius_r, radius_c = rng.integers(10, 22, size=2)
            ellipse = ((rows - corner_row) / radius_r) ** 2 + ((cols - corner_col) / radius_c) ** 2 <= 1
            return ellipse & inside

        _place(cells, rng, keep_clear, corner_patch, UNKNOWN)


def _ragged_walls(cells, rng):
    occupied = cells == OCCUPIED
    free = cells == FREE
    cross = ndimage.generate_binary_structure(2, 1)
    free_by_wall = free & ndimage.binary_dilation(occupied, cross)
    wall_by_free = occupied & ndimage.binary_dilation(free, cross)
    wall_by_unknown = occupied & ndimage.binary_dilation(cells == UNKNOWN, cross)
    # Walls grow into the room in places and lose cells in others, and the
    # outer faces the scanner never saw fray into unknown.
    cells[free_by_wall & (rng.random(cells.shape) < 0.25)] = OCCUPIED
    cells[wall_by_free & ~wall_by_unknown & (rng.random(cells.shape) < 0.15)] = FREE
    cells[wall_by_unknown & ~wall_by_free & (rng.random(cells.shape) < 0.4)] = UNKNOWN


def _speckle(cells, rng):
    free = cells == FREE
    draw = rng.random(cells.shape)
    cells[free & (draw < 0.0015)] = OCCUPIED
    cells[free & (draw > 1 - 0.0010)] = UNKNOWN


# ---------------------------------------------------------------------------
# The rotated floor


def rotated_office(cells, degrees=17.0):
    """``cells`` turned by ``degrees`` inside a larger image, unknown around it."""
    # Nearest-neighbour sampling keeps the three states; walls 3 cells thick
    # stay closed at any angle.
    return ndimage.rotate(cells, degrees, reshape=True, order=0, mode="constant",
                          cval=UNKNOWN, prefilter=False).astype(np.uint8)


# ---------------------------------------------------------------------------
# Rubble


def rubble_field(seed=5):
    """An unstructured area with obstacles of varied size and no rooms.

    Parameters
    ----------
    seed : int

    Returns
    -------
    ndarray of uint8, shape (400, 400)
    """
    rng = np.random.default_rng(seed)
    size = 400
    rows, cols = np.mgrid[:size, :size]
    centre = (size - 1) / 2
    # The scanned region: a disc with a wobbling rim.
    angle = np.arctan2(rows - centre, cols - centre)
    rim = 175.0 + sum(rng.uniform(3, 12) * np.sin(k * angle + rng.uniform(0, 2 * np.pi))
                      for k in (2, 3, 5, 7))
    scanned = np.hypot(rows - centre, cols - centre) < rim

    obstacles = np.zeros((size, size), dtype=bool)
    # Irregular heaps: the high tops of smoothed noise.
    noise = ndimage.gaussian_filter(rng.standard_normal((size, size)), sigma=9)
    obstacles |= noise > 2.4 * noise.std()
    # Slabs and rocks: ellipses from large to pebble-sized.
    for semi_major in np.concatenate([rng.uniform(12, 28, 12), rng.uniform(4, 10, 40),
                                      rng.uniform(1.5, 3.5, 120)]):
        semi_minor = semi_major * rng.uniform(0.4, 1.0)
        theta = rng.uniform(0, np.pi)
        row0, col0 = rng.uniform(20, size - 20, 2)
        u = (cols - col0) * np.cos(theta) + (rows - row0) * np.sin(theta)
        v = -(cols - col0) * np.sin(theta) + (rows - row0) * np.cos(theta)
        obstacles |= (u / semi_major) ** 2 + (v / semi_minor) ** 2 <= 1
    # Beams: long thin bars.
    for _ in range(8):
        length, half_width = rng.uniform(40, 100), rng.uniform(1.0, 2.5)
        theta = rng.uniform(0, np.pi)
        row0, col0 = rng.uniform(40, size - 40, 2)
        u = (cols - col0) * np.cos(theta) + (rows - row0) * np.sin(theta)
        v = -(cols - col0) * np.sin(theta) + (rows - row0) * np.cos(theta)
        obstacles |= (np.abs(u) <= length / 2) & (np.abs(v) <= half_width)

    cells = np.full((size, size), UNKNOWN, dtype=np.uint8)
    cells[scanned] = FREE
    cells[scanned & obstacles] = OCCUPIED
    # A scanner sees only the skin of a big obstacle; its inside stays unknown.
    hidden = ndimage.binary_erosion(obstacles, iterations=3)
    cells[scanned & hidden] = UNKNOWN
    draw = rng.random((size, size))
    cells[(cells == FREE) & (draw < 0.001)] = OCCUPIED
    return cells


# ---------------------------------------------------------------------------
# Writing as map_saver does


def pgm_bytes(cells, resolution=RESOLUTION):
    """The PGM map_saver writes for ``cells`` (row 0 at the top, as in the file)."""
    width, height = cells.shape[1], cells.shape[0]
    header = "P5\n# CREATOR: map_saver.cpp %.3f m/pix\n%d %d\n255\n" % (
        np.float32(resolution), width, height)
    return header.encode("ascii") + GREY_OF_STATE[cells].tobytes()


def yaml_text(image_name, origin, resolution=RESOLUTION):
    """The map.yaml map_saver writes, with its fprintf layout and fixed thresholds."""
    # nav_msgs/MapMetaData stores the resolution as float32; %f prints that value.
    return ("image: %s\nresolution: %f\norigin: [%f, %f, %f]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\n\n"
            % (image_name, np.float32(resolution), origin[0], origin[1], origin[2]))


def sample_maps():
    """Every sample map as ``{name: (cells, origin)}``."""
    office, rooms, doorways = office_floor()
    return {
        "office": (office, (-10.0, -7.5, 0.0)),
        "office_cluttered": (cluttered_office(office, rooms, doorways), (-10.0, -7.5, 0.0)),
        "office_rotated": (rotated_office(office), (-12.5, -10.0, 0.0)),
        "rubble": (rubble_field(), (-10.0, -10.0, 0.0)),
    }


def write_maps(folder):
    """Write every sample map into ``folder``; returns the paths written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, (cells, origin) in sample_maps().items():
        image = folder / f"{name}.pgm"
        image.write_bytes(pgm_bytes(cells))
        description = folder / f"{name}.yaml"
        description.write_text(yaml_text(image.name, origin), encoding="ascii")
        written += [description, image]
    return written


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "maps",
                        help="folder to write into (default: the repository's maps/)")
    args = parser.parse_args(argv)
    for path in write_maps(args.out):
        print(path)


if __name__ == "__main__":
    main()
