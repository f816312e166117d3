"""Synthetic map families for the scaling benchmark (``tools/bench_scaling.py``).

Each family is a function ``family(side, seed=0)`` returning an ``(side, side)``
array of cell states (``FREE``, ``OCCUPIED``, ``UNKNOWN``) at 0.05 m per cell,
drawn with numpy and scipy from a fixed seed, so a map is the same on every
run. The structure scales the way real maps do: a larger map has more rooms,
a longer track or a larger hall, never thicker walls or larger rooms.

* ``open_hall``: one empty rectangular hall filling the image.
* ``ring_track``: a closed, winding corridor 3 m wide drawn in open free
  space around an unknown block, as race-track maps are.
* ``scattered``: an open walled field with random rocks and posts.
* ``room_lattice``: a grid of 6 m rooms with a door in every wall.
* ``noisy_scan``: a building of rooms along corridors as a laser scan leaves
  it: ragged walls, salt noise, and rays that escaped through windows into
  the unknown space outside.
* ``mostly_unknown``: a small building (a quarter of the image's side) in the
  middle of a large unknown canvas.

Run it to write the maps as ROS ``NAME.yaml`` + ``NAME.png`` for a look::

    python tools/synthetic_families.py --sizes 500 1000 -o out/synthetic
"""

import argparse
from pathlib import Path

import numpy as np
from scipy import ndimage

RESOLUTION = 0.05  # metres per cell
FREE, OCCUPIED, UNKNOWN = np.uint8(0), np.uint8(1), np.uint8(2)
# map_saver's greys: free 254, occupied 0, anything else 205.
GREY_OF_STATE = np.array([254, 0, 205], dtype=np.uint8)

WALL = 4  # cells (0.2 m): an outer or inner wall
DOOR = 20  # cells (1.0 m): a door opening
ROOM = 120  # cells (6 m): a lattice room's pitch


def _cells(side, state):
    return np.full((side, side), state, dtype=np.uint8)


def _walled_box(cells, top, left, bottom, right, wall=WALL):
    """A free rectangle with walls of ``wall`` cells inside [top, bottom) x [left, right)."""
    cells[top:bottom, left:right] = OCCUPIED
    cells[top + wall:bottom - wall, left + wall:right - wall] = FREE


def _margin(side):
    """Unknown rim around a building: 2 % of the side, at least 10 cells (0.5 m)."""
    return max(10, side // 50)


def open_hall(side, seed=0):
    """One empty rectangular hall, 0.8 times as deep as it is wide.

    Parameters
    ----------
    side : int
        Image side in cells.
    seed : int
        Unused: the hall has no randomness. Kept for a common signature.

    Returns
    -------
    cells : ndarray of uint8, shape (side, side)
    """
    cells = _cells(side, UNKNOWN)
    margin = _margin(side)
    depth = int(0.8 * (side - 2 * margin))
    top = (side - depth) // 2
    _walled_box(cells, top, margin, top + depth, side - margin)
    return cells


def ring_track(side, seed=0, width_m=3.0, line=2):
    """A closed winding corridor drawn as two wall lines in free space, like a race track.

    The track's centre line is a closed polar curve around the image centre,
    its radius 0.33 times the side with a few random harmonics; the corridor is
    ``width_m`` wide whatever the image size, so a larger map has a longer track.
    Inside the inner wall is an unknown block; outside the outer wall the
    image is free to its border, as in the f1tenth maps.

    Parameters
    ----------
    side : int
    seed : int
        Seed of the harmonics' amplitudes and phases.
    width_m : float
        Corridor width in metres.
    line : int
        Wall line thickness in cells.

    Returns
    -------
    cells : ndarray of uint8, shape (side, side)
    """
    rng = np.random.default_rng(seed)
    centre = (side - 1) / 2
    rows, cols = np.mgrid[0:side, 0:side].astype(np.float32)
    angle = np.arctan2(rows - centre, cols - centre)
    radius = np.hypot(rows - centre, cols - centre)
    harmonics = np.arange(2, 6)
    amplitudes = rng.uniform(0.03, 0.08, harmonics.size)
    phases = rng.uniform(0, 2 * np.pi, harmonics.size)
    shape = 1 + sum(a * np.sin(k * angle + p) for k, a, p in zip(harmonics, amplitudes, phases))
    offset = radius - 0.33 * side * shape  # signed radial distance to the centre line
    half = width_m / RESOLUTION / 2
    cells = _cells(side, FREE)
    cells[offset < -half] = UNKNOWN
    cells[(np.abs(offset) >= half) & (np.abs(offset) < half + line)] = OCCUPIED
    return cells


def scattered(side, seed=0, per_m2=0.08):
    """An open walled field with random rocks (0.3 to 1.6 m) and posts (0.1 to 0.25 m).

    Parameters
    ----------
    side : int
    seed : int
    per_m2 : float
        Obstacles per square metre of the field; the count grows with the area.

    Returns
    -------
    cells : ndarray of uint8, shape (side, side)
    """
    rng = np.random.default_rng(seed)
    cells = _cells(side, UNKNOWN)
    margin = _margin(side)
    _walled_box(cells, margin, margin, side - margin, side - margin)
    inner = side - 2 * (margin + WALL)
    count = int(per_m2 * (inner * RESOLUTION) ** 2)
    for _ in range(count):
        row, col = rng.integers(margin + WALL + 20, side - margin - WALL - 20, 2)
        if rng.random() < 0.6:  # a rock: the union of a few overlapping discs
            for _ in range(rng.integers(1, 4)):
                radius = rng.uniform(3, 16)
                dr, dc = rng.normal(0, radius / 2, 2)
                _disc(cells, row + dr, col + dc, radius)
        else:  # a post
            half = rng.integers(1, 3)
            cells[max(row - half, 0):row + half + 1, max(col - half, 0):col + half + 1] = OCCUPIED
    return cells


def _disc(cells, row, col, radius, state=OCCUPIED):
    r0, r1 = int(max(row - radius, 0)), int(min(row + radius + 1, cells.shape[0]))
    c0, c1 = int(max(col - radius, 0)), int(min(col + radius + 1, cells.shape[1]))
    if r0 >= r1 or c0 >= c1:
        return
    rr, cc = np.ogrid[r0:r1, c0:c1]
    window = cells[r0:r1, c0:c1]
    window[(rr - row) ** 2 + (cc - col) ** 2 <= radius ** 2] = state


def room_lattice(side, seed=0):
    """A grid of rooms ``ROOM`` cells apart, with a door at a random place in every inner wall.

    Parameters
    ----------
    side : int
    seed : int
        Seed of the door positions.

    Returns
    -------
    cells : ndarray of uint8, shape (side, side)
    """
    cells = _cells(side, UNKNOWN)
    margin = _margin(side)
    _lattice(cells, margin, margin, side - margin, side - margin, np.random.default_rng(seed))
    return cells


def _lattice(cells, top, left, bottom, right, rng, pitch=ROOM):
    """Rooms of about ``pitch`` cells in the box [top, bottom) x [left, right), walls included."""
    _walled_box(cells, top, left, bottom, right)
    rows = _splits(top, bottom, pitch)
    cols = _splits(left, right, pitch)
    for r in rows[1:-1]:
        cells[r - WALL // 2:r + WALL - WALL // 2, left:right] = OCCUPIED
    for c in cols[1:-1]:
        cells[top:bottom, c - WALL // 2:c + WALL - WALL // 2] = OCCUPIED
    # A door in each wall segment between two neighbouring rooms.
    for r in rows[1:-1]:
        for c0, c1 in zip(cols[:-1], cols[1:]):
            at = _door_position(rng, c0 + WALL, c1 - WALL)
            cells[r - WALL:r + WALL, at:at + DOOR] = FREE
    for c in cols[1:-1]:
        for r0, r1 in zip(rows[:-1], rows[1:]):
            at = _door_position(rng, r0 + WALL, r1 - WALL)
            cells[at:at + DOOR, c - WALL:c + WALL] = FREE
    _walled_frame(cells, top, left, bottom, right)


def _walled_frame(cells, top, left, bottom, right):
    """Restore the outer wall, which the door of a room narrower than a door may reach into."""
    cells[top:top + WALL, left:right] = OCCUPIED
    cells[bottom - WALL:bottom, left:right] = OCCUPIED
    cells[top:bottom, left:left + WALL] = OCCUPIED
    cells[top:bottom, right - WALL:right] = OCCUPIED


def _splits(start, stop, pitch):
    """Wall positions from ``start`` to ``stop``, about ``pitch`` apart, ends included."""
    count = max(1, round((stop - start) / pitch))
    return np.linspace(start, stop, count + 1).round().astype(int).tolist()


def _door_position(rng, low, high):
    """First cell of a door opening inside [low, high), clear of the corners."""
    if high - low <= DOOR + 2 * WALL:
        return max(low, (low + high - DOOR) // 2)
    return int(rng.integers(low + WALL, high - WALL - DOOR))


def noisy_scan(side, seed=0, corridor=40, depth=100, salt=0.002):
    """A building of rooms along corridors, as a laser scan leaves it.

    Bands of rooms ``depth`` cells deep line corridors ``corridor`` cells wide;
    each room has a door onto its corridor. The walls are ragged (their
    thickness wanders between 1 and 7 cells), salt noise speckles the free
    space, the outer walls have windows, and from each window a fan of laser
    rays (free lines ending in an occupied hit) escapes into the unknown
    space outside.

    Parameters
    ----------
    side : int
    seed : int
    corridor, depth : int
        Corridor width and room depth in cells.
    salt : float
        Share of free cells turned into occupied specks.

    Returns
    -------
    cells : ndarray of uint8, shape (side, side)
    """
    rng = np.random.default_rng(seed)
    margin = max(side // 10, 80)  # room outside for the rays
    band = 2 * depth + corridor  # rooms, corridor, rooms
    bands = max(1, (side - 2 * margin) // band)
    top, left, right = margin, margin, side - margin
    bottom = top + bands * band
    walls = np.zeros((side, side), dtype=bool)  # wall centre lines
    walls[top, left:right + 1] = walls[bottom, left:right + 1] = True
    walls[top:bottom + 1, left] = walls[top:bottom + 1, right] = True
    doors = []  # (row0, row1, col0, col1) of the openings cut through the walls
    for row in range(top, bottom, band):
        walls[row, left:right + 1] = True  # the back wall of the rooms above
        for edge, r0, r1 in ((row + depth, row, row + depth),
                             (row + depth + corridor, row + depth + corridor, row + band)):
            walls[edge, left:right + 1] = True
            cuts = _splits(left, right, int(rng.integers(70, 130)))
            for c0, c1 in zip(cuts[:-1], cuts[1:]):
                walls[r0:r1 + 1, c1] = True
                at = _door_position(rng, c0 + WALL, c1 - WALL)
                doors.append((edge - 8, edge + 9, at, at + DOOR))
    windows = []  # (row, col, outward row step, outward col step)
    for c in range(left + 60, right - 60, 160):
        windows += [(top, c, -1, 0), (bottom, c, 1, 0)]
    for r in range(top + 60, bottom - 60, 160):
        windows += [(r, left, 0, -1), (r, right, 0, 1)]

    # Ragged walls: each cell's wall half-thickness is a smooth random field plus jitter.
    distance = ndimage.distance_transform_edt(~walls)
    coarse = rng.random((side // 40 + 2, side // 40 + 2))
    field = ndimage.zoom(coarse, side / (coarse.shape[0] - 1), order=1)[:side, :side]
    thickness = 0.5 + 2.5 * field + rng.random((side, side)) * 0.8
    wall_cells = distance <= thickness
    cells = _cells(side, UNKNOWN)
    inside = np.zeros((side, side), dtype=bool)
    inside[top - WALL:bottom + WALL + 1, left - WALL:right + WALL + 1] = True
    cells[inside] = FREE
    cells[wall_cells & inside] = OCCUPIED
    for r0, r1, c0, c1 in doors:
        cells[r0:r1, c0:c1] = FREE
    free = cells == FREE
    cells[free & (rng.random((side, side)) < salt)] = OCCUPIED
    for r, c, dr, dc in windows:
        _window_with_rays(cells, r, c, dr, dc, rng)
    return cells


def _window_with_rays(cells, row, col, drow, dcol, rng, width=24, rays=12):
    """Open a window in an outer wall and draw the rays that escaped through it."""
    half = width // 2
    if drow:
        cells[row - 8:row + 9, col - half:col + half] = FREE
    else:
        cells[row - half:row + half, col - 8:col + 9] = FREE
    side = cells.shape[0]
    # The rays start from a point 2 m inside the room and pass through the window.
    source = np.array([row - drow * 40, col - dcol * 40], dtype=float)
    for _ in range(rays):
        across = rng.uniform(-half + 1, half - 1)
        through = np.array([row + (across if dcol else 0), col + (across if drow else 0)])
        direction = through - source
        direction /= np.hypot(*direction)
        length = rng.uniform(60, 240)  # 3 to 12 m in all
        steps = np.arange(0, length)
        rr = np.round(source[0] + steps * direction[0]).astype(int)
        cc = np.round(source[1] + steps * direction[1]).astype(int)
        keep = (rr >= 0) & (rr < side) & (cc >= 0) & (cc < side)
        rr, cc = rr[keep], cc[keep]
        if rr.size == 0:
            continue
        beyond = cells[rr, cc] == UNKNOWN
        cells[rr[beyond], cc[beyond]] = FREE
        if beyond[-1]:
            cells[rr[-1], cc[-1]] = OCCUPIED  # the hit that ended the ray


def mostly_unknown(side, seed=0):
    """A lattice building a quarter of the image's side across, in a large unknown canvas.

    Parameters
    ----------
    side : int
    seed : int

    Returns
    -------
    cells : ndarray of uint8, shape (side, side)
    """
    cells = _cells(side, UNKNOWN)
    building = max(side // 4, ROOM)
    start = (side - building) // 2
    _lattice(cells, start, start, start + building, start + building, np.random.default_rng(seed))
    return cells


FAMILIES = {
    "open_hall": open_hall,
    "ring_track": ring_track,
    "scattered": scattered,
    "room_lattice": room_lattice,
    "noisy_scan": noisy_scan,
    "mostly_unknown": mostly_unknown,
}


def write_ros_map(cells, folder, name, resolution=RESOLUTION):
    """Write ``cells`` as ``folder/name.png`` and ``folder/name.yaml`` as map_saver would.

    Returns
    -------
    Path
        The yaml file.
    """
    from PIL import Image

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    Image.fromarray(GREY_OF_STATE[cells]).save(folder / f"{name}.png", compress_level=1)
    yaml = folder / f"{name}.yaml"
    yaml.write_text(f"image: {name}.png\nresolution: {resolution}\norigin: [0.0, 0.0, 0.0]\n"
                    "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return yaml


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", nargs="+", choices=sorted(FAMILIES), default=list(FAMILIES))
    parser.add_argument("--sizes", nargs="+", type=int, default=[500, 1000],
                        help="image sides in cells")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("-o", "--out", type=Path, default=Path("out/synthetic"))
    args = parser.parse_args(argv)
    for name in args.families:
        for side in args.sizes:
            path = write_ros_map(FAMILIES[name](side, args.seed), args.out, f"{name}_{side}")
            print(path)


if __name__ == "__main__":
    main()
