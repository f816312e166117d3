"""`make scenes`: drawn floors of the errors issue 14 lists on unseen maps, with the rooms a person draws.

The benchmark half in ../shared has few of the layouts that segmap gets wrong on
the maps it has never seen, so each kind is drawn here as a small floor at
0.05 m with 0.1 m walls, in a few sizes, together with its rooms as a person
would draw them (rectangles of the floor plan, not tuned to any output):

* ``bays``: a row of eight 3 m x 4 m bays (cubicles, booths, offices without
  doors) along a 2 m corridor, each open onto it over a share of its width,
  the rest of its front wall a stub on either side;
* ``wall_gap``: two 5 m rooms apart by a wall with a wide gap;
* ``long_corridor``: a 40 m corridor with ten 4 m rooms on each side, through
  doors of the given width;
* ``alcove``: a dead-end corridor of the given width and depth cut into the
  solid beside an 8 m room (a stem too short for the stems rule), and
  ``corridor_between_rooms``: the same with thin walls and a room on either
  side of it;
* ``corridor_into_hall``: a 2 m corridor that runs into a hall along its
  whole width;
* ``l_room``: one L-shaped room;
* ``desks``: one 12 m x 8 m office with two rows of freestanding desks;
* ``turned``: a floor turned off the grid (the 80 % bays and the 4 m gap, by 7
  and 17 degrees), since a map's walls seldom run along its rows and columns.

Each floor is segmented with configs/default.yaml (or ``--config``) and
scored with segmap.evaluation like the benchmark (Bormann R / P of the rooms),
and the regions are counted. Nothing here is in the benchmark figures; the
table says which kinds of building segmap handles and which it does not.
"""

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from segmap.api import segment  # noqa: E402
from segmap.evaluation import bormann_scores  # noqa: E402
from segmap.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid  # noqa: E402
from segmap.params import resolve_params  # noqa: E402

RESOLUTION = 0.05
WALL = 0.1


@dataclass
class Scene:
    """A drawn floor: its cells, and its rooms (0 = in no room)."""

    name: str
    cells: np.ndarray
    rooms: np.ndarray

    @property
    def n_rooms(self):
        return int(self.rooms.max())


class Floor:
    """A floor plan drawn in metres: walls, openings and rooms on a grid of RESOLUTION."""

    def __init__(self, height, width):
        # An outer wall of WALL around height x width metres of floor; (0, 0) is the floor's
        # top left corner.
        self.border = _cells(WALL)
        shape = (_cells(height) + 2 * self.border, _cells(width) + 2 * self.border)
        self.cells = np.full(shape, OCCUPIED, dtype=np.uint8)
        self.cells[self.border:-self.border, self.border:-self.border] = FREE
        self.rooms = np.zeros(shape, dtype=np.int32)

    def _span(self, start, stop):
        return slice(self.border + _cells(start), self.border + _cells(stop))

    def _across(self, at):
        # The WALL-thick band of cells centred on the line ``at`` metres in.
        first = self.border + _cells(at) - _cells(WALL) // 2
        return slice(first, first + _cells(WALL))

    def wall_along(self, y, x0, x1):
        self.cells[self._across(y), self._span(x0, x1)] = OCCUPIED

    def wall_down(self, x, y0, y1):
        self.cells[self._span(y0, y1), self._across(x)] = OCCUPIED

    def open_along(self, y, x0, x1):
        self.cells[self._across(y), self._span(x0, x1)] = FREE

    def open_down(self, x, y0, y1):
        self.cells[self._span(y0, y1), self._across(x)] = FREE

    def solid(self, y0, x0, y1, x1):
        self.cells[self._span(y0, y1), self._span(x0, x1)] = OCCUPIED

    def room(self, y0, x0, y1, x1):
        """A room of the plan: the free cells of the rectangle that no earlier room holds (and
        that no wall drawn later covers)."""
        area = np.zeros(self.cells.shape, dtype=bool)
        area[self._span(y0, y1), self._span(x0, x1)] = True
        area &= (self.cells == FREE) & (self.rooms == 0)
        self.rooms[area] = self.rooms.max() + 1

    def scene(self, name):
        return Scene(name, self.cells, np.where(self.cells == FREE, self.rooms, 0))


def _cells(metres):
    return int(round(metres / RESOLUTION))


def bays(open_share):
    floor = Floor(6.0, 24.0)
    floor.wall_along(4.0, 0.0, 24.0)
    stub = 3.0 * (1.0 - open_share) / 2
    for k in range(8):
        if k:
            floor.wall_down(3.0 * k, 0.0, 4.0)
        floor.open_along(4.0, 3.0 * k + stub, 3.0 * (k + 1) - stub)
        floor.room(0.0, 3.0 * k, 4.0, 3.0 * (k + 1))
    floor.room(4.0, 0.0, 6.0, 24.0)
    return floor.scene(f"bays open {open_share:.0%} of their width")


def wall_gap(gap):
    floor = Floor(5.0, 10.0)
    floor.wall_down(5.0, 0.0, 5.0)
    floor.open_down(5.0, 2.5 - gap / 2, 2.5 + gap / 2)
    floor.room(0.0, 0.0, 5.0, 5.0)
    floor.room(0.0, 5.0, 5.0, 10.0)
    return floor.scene(f"two 5 m rooms, a {gap:g} m gap in their wall")


def long_corridor(door):
    floor = Floor(9.8, 40.0)
    floor.wall_along(4.0, 0.0, 40.0)
    floor.wall_along(5.8, 0.0, 40.0)
    for k in range(10):
        if k:
            floor.wall_down(4.0 * k, 0.0, 4.0)
            floor.wall_down(4.0 * k, 5.8, 9.8)
        middle = 4.0 * k + 2.0
        floor.open_along(4.0, middle - door / 2, middle + door / 2)
        floor.open_along(5.8, middle - door / 2, middle + door / 2)
        floor.room(0.0, 4.0 * k, 4.0, 4.0 * (k + 1))
        floor.room(5.8, 4.0 * k, 9.8, 4.0 * (k + 1))
    floor.room(4.0, 0.0, 5.8, 40.0)
    return floor.scene(f"40 m corridor, 20 rooms through {door:g} m doors")


def alcove(width, depth):
    floor = Floor(8.0, 8.0 + depth)
    floor.wall_down(8.0, 0.0, 8.0)
    floor.open_down(8.0, 4.0 - width / 2, 4.0 + width / 2)
    floor.solid(0.0, 8.0, 4.0 - width / 2, 8.0 + depth)
    floor.solid(4.0 + width / 2, 8.0, 8.0, 8.0 + depth)
    floor.room(0.0, 0.0, 8.0, 8.0)
    floor.room(0.0, 8.0, 8.0, 8.0 + depth)
    return floor.scene(f"{width:g} m x {depth:g} m dead end off an 8 m room")


def corridor_between_rooms(width, depth):
    # A dead end as buildings have them: thin walls, with a room on either side of it (whose
    # doors are off the drawn floor).
    floor = Floor(8.0, 8.0 + depth)
    floor.wall_down(8.0, 0.0, 8.0)
    floor.open_down(8.0, 4.0 - width / 2, 4.0 + width / 2)
    floor.wall_along(4.0 - width / 2, 8.0, 8.0 + depth)
    floor.wall_along(4.0 + width / 2, 8.0, 8.0 + depth)
    floor.room(0.0, 0.0, 8.0, 8.0)
    floor.room(4.0 - width / 2, 8.0, 4.0 + width / 2, 8.0 + depth)
    floor.room(0.0, 8.0, 4.0 - width / 2, 8.0 + depth)
    floor.room(4.0 + width / 2, 8.0, 8.0, 8.0 + depth)
    return floor.scene(f"{width:g} m x {depth:g} m corridor off an 8 m room, rooms beside it")


def corridor_into_hall():
    floor = Floor(10.0, 25.0)
    floor.solid(0.0, 10.0, 4.0, 25.0)
    floor.solid(6.0, 10.0, 10.0, 25.0)
    floor.room(0.0, 0.0, 10.0, 10.0)
    floor.room(4.0, 10.0, 6.0, 25.0)
    return floor.scene("2 m corridor into a 10 m hall")


def l_room():
    floor = Floor(8.0, 8.0)
    floor.solid(0.0, 4.0, 4.0, 8.0)
    floor.room(0.0, 0.0, 8.0, 8.0)
    return floor.scene("an L-shaped room")


def desks():
    floor = Floor(8.0, 12.0)
    for y in (2.5, 5.0):
        for x in (1.5, 4.5, 7.5):
            floor.solid(y, x, y + 0.8, x + 1.6)
    floor.room(0.0, 0.0, 8.0, 12.0)
    return floor.scene("12 m x 8 m office, six desks")


def turned(scene, degrees):
    """``scene`` turned by ``degrees`` (nearest cell), unknown space around it: a map's walls
    seldom run along its rows and columns."""
    cells = ndimage.rotate(scene.cells, degrees, order=0, mode="constant", cval=UNKNOWN)
    rooms = ndimage.rotate(scene.rooms, degrees, order=0, mode="constant", cval=0)
    return Scene(f"{scene.name}, turned {degrees:g} degrees", cells,
                 np.where(cells == FREE, rooms, 0))


def scenes():
    """Every scene, in the order of the table."""
    return ([bays(share) for share in (0.6, 0.7, 0.8, 0.9, 1.0)]
            + [wall_gap(gap) for gap in (2.5, 3.0, 4.0, 4.5)]
            + [long_corridor(door) for door in (0.9, 1.6)]
            + [alcove(1.5, depth) for depth in (3.0, 4.5, 6.0)]
            + [corridor_between_rooms(1.5, depth) for depth in (3.0, 4.5)]
            + [corridor_into_hall(), l_room(), desks()]
            + [turned(bays(0.8), degrees) for degrees in (7, 17)]
            + [turned(wall_gap(4.0), degrees) for degrees in (7, 17)])


def score(scene, params):
    """Regions and Bormann R / P of ``scene`` segmented with ``params``."""
    grid = OccupancyGrid(scene.cells, RESOLUTION, (0.0, 0.0, 0.0), source=scene.name)
    result = segment(grid, params)
    scores = bormann_scores(result.labels, scene.rooms)
    return result.n_regions, scores["recall"], scores["precision"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "configs" / "default.yaml"))
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter, as `segmap segment --set` does")
    args = parser.parse_args(argv)
    params = resolve_params(args.config, args.set)
    print("| scene | rooms | regions | R / P (%) |")
    print("|---|---|---|---|")
    for scene in scenes():
        regions, recall, precision = score(scene, params)
        print(f"| {scene.name} | {scene.n_rooms} | {regions} | "
              f"{100 * recall:.1f} / {100 * precision:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
