"""Labels stay inside the building, in one piece: on every map in ../shared, in both labelling modes."""

import numpy as np
import pytest

from segmap.api import segment
from segmap.clearance import outside_space
from segmap.errors import SegmapError
from segmap.io import load_map
from segmap.kernels.labels import label_pieces
from segmap.params import Params
from segmap.regions import largest_pieces

from conftest import SHARED, shared_path
from synthetic import box

MODES = {"default": Params(),
         "free cells only": Params(labelling="free")}


def _shared_maps():
    datasets = SHARED / "datasets"
    maps = sorted(datasets.glob("ros_maps/*/*.yaml")) + sorted(datasets.glob("real_maps/*/*.yaml"))
    maps += sorted(datasets.glob("ipa_benchmark/maps*/*.png"))
    return [path.relative_to(datasets).as_posix() for path in maps]


def _pieces_per_region(labels):
    pieces, count = label_pieces(np.where(labels > 0, labels, -1).astype(np.int32))
    region_of_piece = np.zeros(count + 1, dtype=np.int64)
    region_of_piece[pieces.ravel()] = labels.ravel()
    return np.bincount(region_of_piece[1:], minlength=int(labels.max()) + 1)[1:]


def assert_whole_and_inside(segmentation):
    labels = segmentation.labels
    pieces = _pieces_per_region(labels)
    broken = np.flatnonzero(pieces > 1) + 1
    assert broken.size == 0, f"regions {broken.tolist()} are in several pieces"
    outside = outside_space(segmentation.grid.cells)
    assert not np.any((labels > 0) & outside), "labels reach the unknown space around the map"


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", _shared_maps() or ["(none)"])
def test_every_region_is_one_piece_inside_the_building(name, mode):
    path = shared_path("datasets", *name.split("/"))
    try:
        grid = load_map(path, resolution=0.05, free_above=250) if path.suffix == ".png" \
            else load_map(path)
    except SegmapError:
        pytest.skip(f"{name} is one of the broken ros_maps (a clean error is tested elsewhere)")
    assert_whole_and_inside(segment(grid, MODES[mode]))


def test_a_room_outline_does_not_claim_the_unknown_space_around_the_map():
    # A square room one of whose corners the unknown space around the map cuts off: the
    # room's outline (its bounding rectangle) covers that corner.
    from segmap.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

    cells = np.full((140, 140), UNKNOWN, dtype=np.uint8)
    cells[10:130, 10:130] = OCCUPIED
    cells[13:127, 13:127] = FREE
    box(cells, 0, 13, 40, 40, UNKNOWN)
    grid = OccupancyGrid(cells, 0.05, (0.0, 0.0, 0.0))
    result = segment(grid, Params())
    assert result.n_regions == 1
    assert_whole_and_inside(result)


def test_largest_pieces_keeps_one_piece_per_label():
    labels = np.zeros((20, 30), dtype=np.int32)
    labels[2:8, 2:8] = 1      # the larger piece of 1
    labels[12:14, 2:4] = 1    # a stray piece of 1
    labels[2:5, 20:23] = 2
    labels[10:13, 20:23] = 2  # two equal pieces of 2: the first in raster order stays
    keep = largest_pieces(labels)
    assert keep[2:8, 2:8].all() and not keep[12:14, 2:4].any()
    assert keep[2:5, 20:23].all() and not keep[10:13, 20:23].any()
    assert not keep[labels == 0].any()
