"""The output writers' encodings: PNG images (Pillow), their colour tables, and
graph.graphml (networkx)."""

import io
import subprocess
import sys

import networkx as nx
import numpy as np
import pytest
from PIL import Image

from conftest import REPO
from segmap.api import segment
from segmap.graph import graphml_bytes, region_graph_parts, region_graphml_bytes, topological_graph
from segmap.grid import FREE, OCCUPIED, UNKNOWN
from segmap.io import load_map
from segmap.writers import (map_greys, overlay_index, overlay_rgb, overlay_table, png_bytes,
                            region_colours, regions_rgb, regions_table, table_index, table_png_bytes)



def _decoded(data):
    with Image.open(io.BytesIO(data)) as image:
        assert image.format == "PNG"
        return image.mode, np.asarray(image)


@pytest.mark.parametrize("shape, dtype, mode", [
    ((7, 5), np.uint8, "L"),
    ((7, 5, 2), np.uint8, "LA"),
    ((7, 5, 3), np.uint8, "RGB"),
    ((7, 5, 4), np.uint8, "RGBA"),
    ((7, 5), np.uint16, "I;16"),
    ((1, 9, 3), np.uint8, "RGB"),
    ((9, 1), np.uint16, "I;16"),
])
def test_png_decodes_to_the_array(shape, dtype, mode):
    rng = np.random.default_rng(3)
    array = rng.integers(0, np.iinfo(dtype).max, size=shape, endpoint=True).astype(dtype)
    decoded_mode, pixels = _decoded(png_bytes(array))
    assert decoded_mode == mode
    assert np.array_equal(pixels, array)


def test_png_of_a_view_and_of_its_copy_are_the_same_bytes():
    rng = np.random.default_rng(4)
    array = rng.integers(0, 256, size=(40, 30, 3)).astype(np.uint8)
    view = array[::2, ::-1]
    assert png_bytes(view) == png_bytes(np.ascontiguousarray(view))
    assert np.array_equal(_decoded(png_bytes(view))[1], view)


@pytest.mark.parametrize("array", [np.zeros((3, 3), np.int32), np.zeros((3, 3), np.float64),
                                   np.zeros((3, 3, 3), np.uint16), np.zeros((3, 3, 5), np.uint8),
                                   np.zeros(4, np.uint8)])
def test_png_refuses_what_it_cannot_encode(array):
    with pytest.raises(ValueError):
        png_bytes(array)


def test_regions_rgb_is_colour_shade_or_map_grey_per_cell():
    rng = np.random.default_rng(5)
    labels = rng.integers(0, 6, size=(30, 40)).astype(np.int32)
    cells = rng.choice(np.array([FREE, OCCUPIED, UNKNOWN], dtype=np.uint8), size=labels.shape)
    colours = region_colours(int(labels.max()))
    expected = np.where((cells == FREE)[..., None], colours[labels], colours[labels] // 2)
    expected = np.where((labels == 0)[..., None], map_greys(cells)[..., None], expected)
    assert np.array_equal(regions_rgb(labels, cells), expected)


@pytest.mark.parametrize("n_regions, mode", [(5, "P"), (84, "P"), (85, "RGB"), (300, "RGB")])
def test_colour_images_decode_to_their_tables_colours_palette_or_rgb(n_regions, mode):
    # Up to 84 regions the 3 (n + 1) colours of regions.png fit a palette, beyond it is RGB;
    # either way the file decodes to the same pixels.
    rng = np.random.default_rng(n_regions)
    labels = rng.integers(0, n_regions + 1, size=(40, 60)).astype(np.int32)
    labels[0, 0] = n_regions
    cells = rng.choice(np.array([FREE, OCCUPIED, UNKNOWN], dtype=np.uint8), size=labels.shape)
    data = table_png_bytes(table_index(labels, cells), regions_table(n_regions))
    with Image.open(io.BytesIO(data)) as image:
        assert image.format == "PNG" and image.mode == mode
        assert np.array_equal(np.asarray(image.convert("RGB")), regions_rgb(labels, cells))


def test_overlay_marks_each_centre_with_a_white_disc_in_a_dark_ring():
    labels = np.zeros((60, 60), dtype=np.int32)
    labels[10:50, 10:50] = 1
    cells = np.full(labels.shape, FREE, dtype=np.uint8)
    index = overlay_index(labels, cells, [(30.0, 30.0)], marker_radius=5)
    rgb = overlay_rgb(labels, cells, [(30.0, 30.0)], marker_radius=5)
    assert np.array_equal(rgb, overlay_table(1)[index])
    assert tuple(rgb[30, 30]) == (255, 255, 255) and tuple(rgb[30, 35]) == (20, 20, 20)
    assert tuple(rgb[30, 45]) == tuple(overlay_table(1)[3 * 1 + FREE])  # the region, blended
    assert tuple(rgb[5, 5]) == (255, 255, 255) and index[5, 5] == 0     # free, no region


def test_overlapping_markers_are_drawn_in_centre_order_and_clipped_at_the_edge():
    # The markers are drawn all at once; where two overlap, the later centre's lies on top, as
    # drawing them one after the other would leave them, and a marker past the edge is cut.
    labels = np.ones((20, 20), dtype=np.int32)
    cells = np.full(labels.shape, FREE, dtype=np.uint8)
    fill, ring = 3 * 2, 3 * 2 + 1
    index = overlay_index(labels, cells, [(10.0, 8.0), (10.0, 12.0), (0.0, 19.0)],
                          marker_radius=4)
    assert index[10, 12] == fill and index[10, 8] == ring   # the second disc covers the first's
    assert index[10, 4] == ring and index[10, 16] == ring   # each ring's far side
    assert index[10, 3] == 3 * 1 + FREE                     # beyond both: the region
    assert index[0, 19] == fill and index[4, 19] == ring    # the corner marker, cut at the edge
    assert index[0, 14] == 3 * 1 + FREE


def test_reading_a_png_map_imports_only_the_plugins_of_the_loaders_formats(tmp_path):
    # Image.init() would import all of Pillow's plugins, a cost of every run.
    image = tmp_path / "map.png"
    Image.fromarray(np.full((8, 8), 255, dtype=np.uint8)).save(image)
    code = ("import sys; from segmap.io import load_map, PILLOW_FORMATS, _pillow_formats;"
            f"load_map({str(image)!r});"
            "assert _pillow_formats() == list(PILLOW_FORMATS), _pillow_formats();"
            "print(*sorted(m for m in sys.modules if m.endswith('ImagePlugin')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    # Pillow itself loads the PPM plugin with the common ones before opening anything.
    expected = {f"PIL.{name}ImagePlugin" for name in ("Png", "Bmp", "Gif", "Tiff", "Jpeg", "WebP", "Ppm")}
    assert set(out.stdout.split()) == expected


# -- graph.graphml ---------------------------------------------------------------------
def test_graphml_is_what_networkx_writes_with_pythons_xml_writer():
    segmentation = segment(load_map(REPO / "maps" / "office.yaml"))
    graph = topological_graph(segmentation)
    buffer = io.BytesIO()
    nx.readwrite.graphml.write_graphml_xml(graph, buffer, encoding="utf-8", prettyprint=True,
                                           named_key_ids=True)
    assert graph.number_of_edges() > 5
    assert graphml_bytes(graph) == buffer.getvalue()
    assert region_graphml_bytes(*region_graph_parts(segmentation)) == buffer.getvalue()


def test_region_graphml_refuses_types_graphml_lacks():
    with pytest.raises(nx.NetworkXError, match="does not support"):
        region_graphml_bytes({"frame_id": ["map"]}, [], [])


# -- all files of a segmentation -----------------------------------------------------
@pytest.mark.parametrize("failing", ["labels_png", "routing_npz_bytes", "geojson_bytes",
                                     "graphml_bytes"])
def test_render_outputs_raises_what_either_thread_raises(failing, monkeypatch):
    from segmap import writers

    segmentation = segment(load_map(REPO / "maps" / "office.yaml"))
    files = writers.render_outputs(segmentation, include_timings=False)
    assert list(files) == ["labels.png", "regions.png", "overlay.png", "graph.graphml",
                           "regions.geojson", "paths.json", "routing.npz", "segmentation.json"]

    def broken(*args, **kwargs):
        raise OSError(f"{failing} failed")

    monkeypatch.setattr(writers, failing, broken)
    with pytest.raises(OSError, match=f"{failing} failed"):
        writers.render_outputs(segmentation, include_timings=False)


def test_the_two_writing_threads_share_the_cores_and_give_one_threads_bytes(monkeypatch):
    import threading

    import numba

    from segmap import threads, writers

    if numba.config.NUMBA_NUM_THREADS < 2 or not threads.kernels_run_side_by_side():
        pytest.skip("the files are made on two threads only with two cores and a thread-safe layer")
    segmentation = segment(load_map(REPO / "maps" / "office_cluttered.yaml"))
    seen = {}
    planner_build = writers.Planner.from_segmentation
    first, *others = writers._SIDE_JOBS

    def watched(name, func):
        def call(*args, **kwargs):
            seen[name] = (threading.current_thread() is threading.main_thread(),
                          numba.get_num_threads())
            return func(*args, **kwargs)
        return call

    monkeypatch.setattr(writers.Planner, "from_segmentation", watched("planner", planner_build))
    monkeypatch.setattr(writers, "_SIDE_JOBS", (watched("side", first), *others))
    numba.set_num_threads(2)
    both = writers.render_outputs(segmentation, include_timings=False)
    # Each thread its own core; the caller's count is back afterwards.
    assert seen == {"planner": (True, 1), "side": (False, 1)}
    assert numba.get_num_threads() == 2
    monkeypatch.setattr(writers, "kernels_run_side_by_side", lambda: False)
    seen.clear()
    one = writers.render_outputs(segmentation, include_timings=False)
    assert seen == {"planner": (True, 2), "side": (True, 2)}
    assert one == both


def test_many_regions_share_colours_only_where_they_do_not_touch():
    from segmap.borders import touching_pairs
    from segmap.writers import PALETTE_REGIONS, region_colour_ids

    # A 20 x 15 lattice of 300 square regions: a palette holds 83 colours.
    labels = np.kron(np.arange(1, 301, dtype=np.int32).reshape(20, 15), np.ones((4, 4), np.int32))
    few = np.kron(np.arange(1, 22, dtype=np.int32).reshape(3, 7), np.ones((4, 4), np.int32))
    assert region_colour_ids(few) is None   # 21 regions: each its own colour
    colour = region_colour_ids(labels)
    assert colour.shape == (301,) and colour[0] == 0
    assert 1 <= colour[1:].min() and colour.max() <= PALETTE_REGIONS
    a, b, _, _, _ = touching_pairs(labels)
    assert np.all(colour[a] != colour[b])
    # A region coloured after more neighbours than there are colours, each already in its
    # own: no colour is left for it, and every region keeps its own.
    hub = np.zeros((3, 2 * PALETTE_REGIONS + 1), dtype=np.int32)
    hub[0, ::2] = np.arange(1, PALETTE_REGIONS + 2)
    hub[1:] = PALETTE_REGIONS + 2
    assert region_colour_ids(hub) is None


def test_regions_and_overlay_of_many_regions_are_palette_images():
    from segmap.grid import OccupancyGrid

    labels = np.kron(np.arange(1, 301, dtype=np.int32).reshape(20, 15), np.ones((4, 4), np.int32))
    cells = np.full(labels.shape, FREE, dtype=np.uint8)
    cells[::7, ::5] = OCCUPIED
    from segmap import writers

    class Fake:  # the parts of a Segmentation that the images read
        grid = OccupancyGrid(cells, 0.05)
        regions = []

        @staticmethod
        def labels_in_image_frame():
            return labels

    images = {**writers._label_image(Fake), **writers._colour_images(Fake)}
    for name in ("regions.png", "overlay.png"):
        with Image.open(io.BytesIO(images[name])) as image:
            assert image.mode == "P", name
    assert _decoded(images["labels.png"])[1].astype(np.int32).tolist() == labels.tolist()


def test_files_are_written_atomically_with_the_mode_a_plain_open_gives(tmp_path, monkeypatch):
    import os

    from segmap import writers

    target = tmp_path / "out" / "file.bin"
    writers.write_bytes(target, b"first")
    plain = tmp_path / "plain.bin"
    plain.write_bytes(b"x")
    assert target.read_bytes() == b"first"
    assert (target.stat().st_mode & 0o777) == (plain.stat().st_mode & 0o777)

    # A failure before the rename leaves the old file and no temporary one.
    def refuse(*args):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OSError, match="disk full"):
        writers.write_bytes(target, b"second")
    assert target.read_bytes() == b"first"
    assert [p.name for p in target.parent.iterdir()] == ["file.bin"]
