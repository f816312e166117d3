"""Output writers. Every file is written atomically: a temporary file in the
same folder, then a rename, so a run stopped at any moment leaves either the
old file or the new one, never half of one."""

import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    On any exception the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_bytes(path, data):
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path, text):
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    write_bytes(path, text.encode("utf-8"))


def write_json(path, obj):
    """Write ``obj`` as indented JSON to ``path`` atomically."""
    write_text(path, json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n")


# -- images -------------------------------------------------------------------
import io as _io

import numpy as np
from PIL import Image

from .grid import OCCUPIED, UNKNOWN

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


def map_greys(cells):
    """The map as grey levels: free white, unknown grey, obstacles black."""
    grey = np.full(cells.shape, FREE_GREY, dtype=np.uint8)
    grey[cells == UNKNOWN] = UNKNOWN_GREY
    grey[cells == OCCUPIED] = OBSTACLE_GREY
    return grey


def png_bytes(array, mode=None):
    """PNG encoding of an array; the same array always gives the same bytes."""
    buffer = _io.BytesIO()
    Image.fromarray(array, mode=mode).save(buffer, format="PNG", optimize=False, compress_level=6)
    return buffer.getvalue()


def labels_png(labels):
    """16-bit grey PNG of a label image (0 = none)."""
    if labels.size and int(labels.max()) > 65535:
        raise ValueError("more than 65535 regions do not fit a 16-bit label image")
    return png_bytes(np.ascontiguousarray(labels, dtype=np.uint16))


def regions_rgb(labels, cells):
    """Colour image: each region its colour, obstacles black, unknown grey, unlabelled free white."""
    n = int(labels.max()) if labels.size else 0
    rgb = region_colours(n)[labels]
    unlabelled = labels == 0
    grey = map_greys(cells)
    rgb[unlabelled] = grey[unlabelled][:, None]
    return rgb


def overlay_rgb(labels, cells, centres, alpha=0.45, marker_radius=None):
    """The map with the regions translucent over it and each centre marked.

    ``centres`` are fractional (row, col) pairs in the image frame.
    """
    n = int(labels.max()) if labels.size else 0
    base = map_greys(cells).astype(np.float64)[..., None].repeat(3, axis=2)
    colour = region_colours(n)[labels].astype(np.float64)
    mask = (labels > 0)[..., None]
    out = np.where(mask, (1 - alpha) * base + alpha * colour, base)
    height, width = labels.shape
    radius = marker_radius or max(2, int(round(min(height, width) / 150)))
    for row, col in centres:
        r, c = int(round(row)), int(round(col))
        r0, r1 = max(r - radius, 0), min(r + radius + 1, height)
        c0, c1 = max(c - radius, 0), min(c + radius + 1, width)
        if r0 >= r1 or c0 >= c1:
            continue
        rr, cc = np.ogrid[r0:r1, c0:c1]
        disc = (rr - r) ** 2 + (cc - c) ** 2 <= radius ** 2
        ring = disc & ((rr - r) ** 2 + (cc - c) ** 2 > (radius - 1.5) ** 2)
        patch = out[r0:r1, c0:c1]
        patch[disc] = (255, 255, 255)
        patch[ring] = (20, 20, 20)
    return np.round(out).astype(np.uint8)
