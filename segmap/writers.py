"""Output writers: a segmentation's output folder, file by file.

Every file is written atomically: a temporary file in the same folder, then a
rename, so a run stopped at any moment leaves either the old file or the new
one, never half of one. The graph and path files come from the modules below
this one, :mod:`segmap.graph` and :mod:`segmap.paths`; the images are
encoded here."""

import collections
import functools
import io
import json
import os
import tempfile
import threading
from contextlib import nullcontext
from pathlib import Path

import numba
import numpy as np

from .borders import touching_pairs
from .graph import geojson_bytes, graphml_bytes, topological_graph
from .grid import OCCUPIED, UNKNOWN
from .io import image_origin
from .paths import Planner, paths_json_bytes, routing_npz_bytes
from .threads import kernel_threads, kernels_run_side_by_side


def write_bytes(path, data):
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder, then a rename.

    On any exception the temporary file is removed and ``path`` is untouched.
    The data goes through the descriptor ``mkstemp`` opened (a quarter less
    time than reopening the file by name: a millisecond of a map's eight
    files), and the file gets the mode a plain ``open()`` would give, where
    ``mkstemp`` makes it private.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as file:
            file.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


@functools.cache
def _umask():
    # Read once: reading it means setting it, which no other thread should see.
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path, text):
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    write_bytes(path, text.encode("utf-8"))


def write_json(path, obj):
    """Write ``obj`` as indented JSON to ``path`` atomically."""
    write_text(path, json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n")


# -- images -------------------------------------------------------------------
_GOLDEN = 0.6180339887498949
FREE_GREY, UNKNOWN_GREY, OBSTACLE_GREY = 255, 160, 0


def region_colours(n_regions):
    """Distinct, deterministic RGB colours for regions 1..n (row 0 is unused)."""
    ids = np.arange(n_regions + 1, dtype=np.float64)
    hue = (ids * _GOLDEN) % 1.0
    sat = 0.55 + 0.35 * ((ids * 0.37) % 1.0)
    val = 0.80 + 0.20 * ((ids * 0.73) % 1.0)
    i = np.floor(hue * 6).astype(int) % 6
    f = hue * 6 - np.floor(hue * 6)
    p, q, t = val * (1 - sat), val * (1 - f * sat), val * (1 - (1 - f) * sat)
    table = np.select([(i == k)[:, None] for k in range(6)],
                      [np.stack(c, axis=1) for c in ((val, t, p), (q, val, p), (p, val, t),
                                                     (p, q, val), (t, p, val), (val, p, q))])
    rgb = np.round(table * 255).astype(np.uint8)
    rgb[0] = 0
    return rgb


#: The most colours of regions that the overlay's palette holds (three shades of each, the map's
#: three greys and the two colours of the centre markers in 256 entries).
PALETTE_REGIONS = 83


def region_colour_ids(labels):
    """The colour of each region in regions.png and overlay.png, or ``None`` for its own.

    Up to :data:`PALETTE_REGIONS` regions each has its own colour (``None``).
    Beyond, a region takes one of that many colours, its id's own where no
    region it touches (8-neighbours) has it yet, else the next free one, in
    the order of the ids: regions that touch always differ, and the images
    stay palette PNGs, which on a map of a few hundred regions encode in a
    tenth of the time of RGB ones. ``None`` too where some region touches
    so many others that no colour is left.

    Returns
    -------
    ndarray of int32, shape (n_regions + 1,) or None
        Colour id (1..PALETTE_REGIONS) of each region, 0 for none.
    """
    n = _n_labels(labels)
    if n <= PALETTE_REGIONS:
        return None
    a, b, _, _, _ = touching_pairs(np.where(labels > 0, labels, -1).astype(np.int32))
    # Each touching pair of regions once, both ways round, sorted by region.
    keys = np.unique(np.concatenate([a * (n + 1) + b, b * (n + 1) + a]))
    region_of, other = np.divmod(keys, n + 1)
    starts = np.searchsorted(region_of, np.arange(n + 2))
    colour = np.zeros(n + 1, dtype=np.int32)
    for region in range(1, n + 1):
        taken = set(colour[other[starts[region]:starts[region + 1]]].tolist())
        first = (region - 1) % PALETTE_REGIONS
        for step in range(PALETTE_REGIONS):
            candidate = (first + step) % PALETTE_REGIONS + 1
            if candidate not in taken:
                colour[region] = candidate
                break
        else:
            return None
    return colour


# Indexed by cell state: FREE = 0, OCCUPIED = 1, UNKNOWN = 2.
_GREY_OF_STATE = np.array([FREE_GREY, OBSTACLE_GREY, UNKNOWN_GREY], dtype=np.uint8)


def map_greys(cells):
    """The map as grey levels: free white, unknown grey, obstacles black."""
    return _GREY_OF_STATE[cells]


#: Pillow's mode of each PNG kind this module writes: (dtype, channels) -> mode.
_PNG_MODES = {("uint8", 1): "L", ("uint8", 2): "LA", ("uint8", 3): "RGB", ("uint8", 4): "RGBA",
              ("uint16", 1): "I;16"}


def png_bytes(array):
    """PNG encoding of an image array, by Pillow; the same array always gives the same bytes.

    Deflated at level 1: at Pillow's default level 6 the images of a map take
    about twice as long for half the size, and they are written on every run.

    Parameters
    ----------
    array : ndarray of uint8 or uint16, shape (H, W) or (H, W, C)
        Grey (uint8 or uint16) or, with C = 2, 3 or 4 channels of uint8,
        grey + alpha, RGB or RGBA.

    Returns
    -------
    bytes
        A non-interlaced PNG that decodes to ``array``.

    Raises
    ------
    ValueError
        For another shape or dtype.
    """
    from PIL import Image

    array = np.asarray(array)
    channels = 1 if array.ndim == 2 else (array.shape[2] if array.ndim == 3 else 0)
    mode = _PNG_MODES.get((array.dtype.name, channels))
    if mode is None:
        raise ValueError(f"no PNG encoding for an array of {array.dtype} with shape {array.shape}")
    if channels == 1:
        array = array.reshape(array.shape[:2])
    image = Image.fromarray(np.ascontiguousarray(array))
    if image.mode != mode:
        raise ValueError(f"Pillow reads an array of {array.dtype} with shape {array.shape} "
                         f"as {image.mode}, not {mode}")
    buffer = io.BytesIO()
    image.save(buffer, format="PNG", compress_level=1)
    return buffer.getvalue()


def labels_png(labels):
    """16-bit grey PNG of a label image (0 = none)."""
    if labels.size and int(labels.max()) > 65535:
        raise ValueError("more than 65535 regions do not fit a 16-bit label image")
    return png_bytes(np.ascontiguousarray(labels, dtype=np.uint16))


def regions_table(n_regions):
    """Colours of ``regions.png``: row ``label * 3 + state`` for labels 0..n and the three cell states.

    Each region its colour, the obstacle and unknown cells given to it (clutter,
    furniture) a darker shade of it, so they stay visible as obstacles; cells of
    no region free white, obstacles black, unknown grey.
    """
    table = np.repeat(region_colours(n_regions)[:, None, :], 3, axis=1)
    table[:, OCCUPIED] //= 2
    table[:, UNKNOWN] //= 2
    table[0] = _GREY_OF_STATE[:, None]
    return table.reshape(-1, 3)


def regions_rgb(labels, cells):
    """Colour image: each region its colour, obstacles black, unknown grey, unlabelled free white.

    See :func:`regions_table`.
    """
    return np.take(regions_table(_n_labels(labels)), table_index(labels, cells), axis=0)


def table_index(labels, cells):
    """Row of each pixel in a table of (n + 1) labels x 3 cell states: ``label * 3 + state``.

    In 32 bits, which halves the temporary of a large map; ``np.take`` along
    a table's rows is about three times as fast as fancy indexing.
    """
    index = labels.astype(np.int32)
    index *= 3
    index += cells
    return index


def _n_labels(labels):
    return int(labels.max()) if labels.size else 0


#: Rows of the overlay's table after the (n + 1) x 3 blended colours: the centre markers' fill
#: and ring.
_MARKER_FILL, _MARKER_RING = (255, 255, 255), (20, 20, 20)


def overlay_table(n_regions, alpha=0.45):
    """Colours of ``overlay.png``: the map's greys with each region's colour blended in at ``alpha``.

    Rows as :func:`regions_table`, then the centre marker's fill and ring.
    """
    # Every pixel is one of (n + 1) labels over one of three cell states: blend
    # the (n + 1) x 3 combinations once and look each pixel up.
    greys = _GREY_OF_STATE.astype(np.float64)[None, :, None]
    colours = region_colours(n_regions).astype(np.float64)[:, None, :]
    table = np.where(np.arange(n_regions + 1)[:, None, None] > 0,
                     (1 - alpha) * greys + alpha * colours,
                     np.broadcast_to(greys, (n_regions + 1, 3, 3)))
    table = np.round(table).astype(np.uint8).reshape(-1, 3)
    return np.concatenate([table, np.array([_MARKER_FILL, _MARKER_RING], dtype=np.uint8)])


def overlay_index(labels, cells, centres, marker_radius=None, index=None):
    """Row of :func:`overlay_table` of each pixel, the centres marked (fractional (row, col) pairs).

    ``index``, when given, is :func:`table_index` of ``labels`` and ``cells``
    (the rows of regions.png), and the markers are drawn into it.
    """
    index = table_index(labels, cells) if index is None else index
    fill = 3 * (_n_labels(labels) + 1)
    height, width = labels.shape
    radius = marker_radius or max(2, int(round(min(height, width) / 150)))
    centres = np.rint(np.asarray(centres, dtype=np.float64).reshape(-1, 2)).astype(np.int64)
    if centres.size == 0:
        return index
    # Every marker's pixels at once (a map may have hundreds of regions): a disc of fill with a
    # ring, where markers overlap the later centre's pixel on top, as drawing them in turn would.
    dr, dc = np.mgrid[-radius:radius + 1, -radius:radius + 1]
    gap = dr ** 2 + dc ** 2
    disc = gap <= radius ** 2
    value = np.where(gap > (radius - 1.5) ** 2, fill + 1, fill)[disc]
    rows = centres[:, :1] + dr[disc]
    cols = centres[:, 1:] + dc[disc]
    inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    pixel = (rows * width + cols)[inside]
    value = np.broadcast_to(value, rows.shape)[inside]
    # A pixel's last entry, in centre order, is the one drawn last: the first one backwards.
    pixel, value = pixel[::-1], value[::-1]
    _, last = np.unique(pixel, return_index=True)
    np.put(index, pixel[last], value[last])
    return index


def overlay_rgb(labels, cells, centres, alpha=0.45, marker_radius=None):
    """The map with the regions translucent over it and each centre marked.

    ``centres`` are fractional (row, col) pairs in the image frame.
    """
    return np.take(overlay_table(_n_labels(labels), alpha),
                   overlay_index(labels, cells, centres, marker_radius), axis=0)


def table_png_bytes(index, table):
    """PNG of the image whose pixels are the rows ``index`` of the colour ``table``.

    A palette PNG where the table has at most 256 colours (the regions of up
    to 84 regions, the overlay of up to 83): a third of the pixel data, which
    Pillow deflates without PNG's per-row filters, in about a fifth of the
    time of the RGB image it decodes to; an RGB PNG otherwise.
    """
    if table.shape[0] > 256:
        return png_bytes(np.take(table, index, axis=0))
    from PIL import Image

    image = Image.fromarray(index.astype(np.uint8))
    image.putpalette(np.ascontiguousarray(table, dtype=np.uint8).tobytes())
    buffer = io.BytesIO()
    image.save(buffer, format="PNG", compress_level=1)
    return buffer.getvalue()


# -- a segmentation's output folder ------------------------------------------
def segmentation_record(segmentation, include_timings=True):
    """The content of ``segmentation.json``: parameters, map metadata, regions, timings."""
    from . import __version__

    grid = segmentation.grid
    height, width = grid.full_shape
    record = {
        "segmap_version": __version__,
        "map": {
            "source": grid.source,
            "width": int(width), "height": int(height),
            "resolution": grid.resolution,
            "origin": [round(float(v), 9) for v in image_origin(grid)],
            "crop_window": None if grid.window is None else {
                "row": int(grid.window[0]), "col": int(grid.window[1]),
                "height": int(grid.shape[0]), "width": int(grid.shape[1]),
                "origin": [round(float(v), 9) for v in grid.origin]},
            "frame_id": "map",
            **{key: value for key, value in grid.meta.items() if _is_plain(value)},
        },
        "params": segmentation.params.to_dict(),
        "stats": segmentation.stats(),
        "regions": [_region_record(region, grid) for region in segmentation.regions],
    }
    if include_timings:
        record["timings"] = {name: round(seconds, 6) for name, seconds in segmentation.timings.items()}
    return record


def _region_record(region, grid):
    row0, col0 = grid.offset
    return {"id": region.id, "x": round(region.x, 6), "y": round(region.y, 6),
            "row": round(region.row + row0, 3), "col": round(region.col + col0, 3),
            "area_m2": round(region.area_m2, 6), "n_cells": region.n_cells,
            "max_clearance": round(region.max_clearance, 6),
            "max_clearance_m": round(region.max_clearance_m, 6)}


def _is_plain(value):
    return isinstance(value, (str, int, float, bool, type(None))) or (
        isinstance(value, (list, tuple)) and all(isinstance(v, (str, int, float, bool)) for v in value))


def render_outputs(segmentation, include_timings=True):
    """Every output file of a segmentation, as ``{file name: bytes}``, in writing order.

    The files that need no planner (routing.npz, labels.png, the two colour
    images and regions.geojson) are made by a second thread, taken in that
    order (:data:`_SIDE_JOBS`), while this one builds the planner, the graph
    and paths.json; this thread then takes what is left from the other end.
    Pillow, zlib and the kernels let go of the interpreter while they work, so
    on a machine with a free core most of the shorter side is hidden, whichever
    side that is on a given map. Meanwhile each thread runs its parallel
    kernels on half of the calling thread's cores
    (:func:`segmap.threads.kernel_threads`). Each file is computed on its own,
    so the bytes are the same either way, and the same where numba's threading
    layer cannot run kernels from two threads at once (:mod:`segmap.threads`)
    and one thread makes them all.
    """
    side_files = collections.deque(_SIDE_JOBS)
    made, failed = {}, []
    # Two threads that both launch kernels on every core slow each other
    # down: on two cores the pair then took as long as one thread doing both.
    cores = numba.get_num_threads()
    helper_cores = max(1, cores // 2)

    def make(take, cores=None):
        with nullcontext() if cores is None else kernel_threads(cores):
            while True:
                try:
                    job = take()
                except IndexError:
                    return
                try:
                    made.update(job(segmentation))
                except BaseException as error:  # re-raised on the calling thread
                    failed.append(error)
                    side_files.clear()
                    return

    helper = threading.Thread(target=make, args=(side_files.popleft, helper_cores), daemon=True)
    side_by_side = kernels_run_side_by_side()
    if side_by_side:
        helper.start()
    else:  # the side files first, on this thread
        make(side_files.popleft)
    try:
        with kernel_threads(cores - helper_cores) if side_by_side else nullcontext():
            # The graph, the edge paths and what `segmap path --segmentation`
            # reloads all come from one planner, built once here.
            planner = Planner.from_segmentation(segmentation)
            graphml = graphml_bytes(topological_graph(segmentation, planner))
            paths = paths_json_bytes(segmentation, planner)
            record = segmentation_record(segmentation, include_timings)
            record = (json.dumps(record, indent=2, allow_nan=False) + "\n").encode()
            make(side_files.pop)
    except BaseException:
        side_files.clear()
        raise
    finally:
        if helper.is_alive():
            helper.join()
    if failed:
        raise failed[0]
    files = {"labels.png": made["labels.png"], "regions.png": made["regions.png"],
             "overlay.png": made["overlay.png"], "graph.graphml": graphml,
             "regions.geojson": made["regions.geojson"], "paths.json": paths,
             "routing.npz": made["routing.npz"]}
    # Written last, so its presence means the folder is complete.
    files["segmentation.json"] = record
    return files


def _routing(segmentation):
    return {"routing.npz": routing_npz_bytes(segmentation)}


def _geojson(segmentation):
    return {"regions.geojson": geojson_bytes(segmentation)}


def _label_image(segmentation):
    # labels.png, in the original image's frame: the longest image to encode
    # (16 bits a pixel, filtered row by row), so a job of its own.
    return {"labels.png": labels_png(segmentation.labels_in_image_frame())}


def _colour_images(segmentation):
    # regions.png and overlay.png, in the original image's frame.
    grid = segmentation.grid
    labels = segmentation.labels_in_image_frame()
    cells = grid.uncrop(grid.cells, fill=UNKNOWN)
    row0, col0 = grid.offset
    centres = [(r.row + row0, r.col + col0) for r in segmentation.regions]
    colour = region_colour_ids(labels)
    shown = labels if colour is None else np.take(colour, labels)
    n = _n_labels(shown)
    index = table_index(shown, cells)
    regions = table_png_bytes(index, regions_table(n))
    # The overlay's rows are the same but at the centre markers, drawn over regions.png's.
    overlay = table_png_bytes(overlay_index(shown, cells, centres, index=index), overlay_table(n))
    return {"regions.png": regions, "overlay.png": overlay}


#: The files that need no planner, in the order the helper thread takes them: routing.npz, whose
#: zip is made in many short steps of interpreter work, while the main thread builds the planner,
#: mostly in kernels; then the images, mostly Pillow's and numpy's work away from the interpreter,
#: while the main thread makes the edge paths and the GraphML, all interpreter work. Taken the
#: other way round the two threads' interpreter work coincided: 7-11 % longer over four maps.
_SIDE_JOBS = (_routing, _label_image, _colour_images, _geojson)


def write_segmentation(segmentation, folder, include_timings=True):
    """Write a segmentation's outputs into ``folder`` (each file atomically)."""
    folder = Path(folder)
    files = render_outputs(segmentation, include_timings)
    for name, data in files.items():
        write_bytes(folder / name, data)
    return [folder / name for name in files]
