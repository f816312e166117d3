"""`make figures`: the paper's parameter study (its Figures 6 to 8) on a sample map.

Writes three images, each one row of four panels with a caption under each:

* ``fig6_sigma.png``: (a) the map, (b)-(d) the clearance D~ for
  sigma = 15, 30, 45 cells (t_s and b play no part in D~);
* ``fig7_safe_threshold.png``: (a) D~ at sigma = 15 cells, (b)-(d) the safe
  area (green) over the map for t_s = 0.8, 0.9, 0.99;
* ``fig8_bandwidth.png``: (a) the safe area at sigma = 15 cells, t_s = 0.9,
  (b)-(d) the segmentation for b = 3, 5, 7 cells.

Every other parameter is the paper preset's (configs/paper.yaml: safe cells
only, no fill, nothing merged), with fusion switched off as in the paper. The
paper gives sigma and b in cells without a cell size; they are converted here
at the preset's working resolution, 0.05 m a cell (sigma = 15 cells = 0.75 m,
b = 5 cells = 0.25 m), and segmap keeps the metres on a map of another
resolution. The default map is maps/office.yaml (400 x 300 cells; the paper's
figure uses a 499 x 319 map); ``--map`` takes any map segmap reads.

The images are the same bytes on every run and are written atomically; the
script prints the safe-area fractions and region counts it measured.
"""

import argparse
import io
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from segmap.api import segment  # noqa: E402
from segmap.clearance import build_working_grid  # noqa: E402
from segmap.errors import SegmapError  # noqa: E402
from segmap.grid import FREE  # noqa: E402
from segmap.io import load_map  # noqa: E402
from segmap.params import resolve_params  # noqa: E402
from segmap.writers import map_greys, png_bytes, regions_rgb, write_bytes  # noqa: E402

DEFAULT_MAP = ROOT / "maps" / "office.yaml"
DEFAULT_CONFIG = ROOT / "configs" / "paper.yaml"
DEFAULT_OUT = ROOT / "docs" / "figures"

#: The paper's settings, in cells (its Section 4).
SIGMAS = (15, 30, 45)
SAFE_THRESHOLDS = (0.8, 0.9, 0.99)
BANDWIDTHS = (3, 5, 7)
#: The fixed values of the other two parameters while one varies (its Fig. 10).
FIXED_SIGMA, FIXED_SAFE_THRESHOLD, FIXED_BANDWIDTH = 15, 0.9, 5
#: The paper fuses nothing; the preset may not say so yet, so say it here
#: (applied only where segmap has the parameter).
PAPER_OVERRIDES = {"fusion_ratio": None}

FIGURE_NAMES = ("fig6_sigma.png", "fig7_safe_threshold.png", "fig8_bandwidth.png")
PANELS_PER_FIGURE = 4
GAP = 6                     # white pixels between and around the panels
CAPTION_LINES = 2
LINE_HEIGHT = 13
SAFE_GREEN = np.array((40, 170, 70), dtype=np.float64)
SAFE_ALPHA = 0.75
CLEARANCE_LEVELS = 64
#: Anchors of the "inferno" colour map (0 dark, 1 bright), for D~.
INFERNO = np.array([(0, 0, 4), (40, 11, 84), (101, 21, 110), (159, 42, 99), (212, 72, 66),
                    (245, 125, 21), (250, 193, 39), (252, 255, 164)], dtype=np.float64)


@dataclass(frozen=True)
class Study:
    """What the parameter study measured, as arrays and numbers.

    Attributes
    ----------
    grid : OccupancyGrid
        The map.
    cell : float
        Metres per paper cell (the preset's working resolution).
    clearances : dict of int to ndarray
        D~ on the map's grid for each sigma of :data:`SIGMAS` (in cells).
    safe : dict of float to ndarray of bool
        Safe area on the map's grid for each t_s of :data:`SAFE_THRESHOLDS`.
    safe_fraction : dict of float to float
        Safe working cells over obstacle-free working cells, per t_s.
    labels : dict of int to ndarray of int32
        Region labels on the map's grid for each b of :data:`BANDWIDTHS`.
    regions : dict of int to int
        Number of regions per b.
    """

    grid: object
    cell: float
    clearances: dict
    safe: dict
    safe_fraction: dict
    labels: dict
    regions: dict


def base_params(config=DEFAULT_CONFIG):
    """The paper preset with fusion off, at the fixed sigma, t_s and b.

    Parameters
    ----------
    config : path-like
        The preset to start from.

    Returns
    -------
    Params
    """
    params = resolve_params(config)
    known = params.to_dict()
    params = params.replace(**{key: value for key, value in PAPER_OVERRIDES.items() if key in known})
    if params.working_resolution is None:
        raise SegmapError("the figures need a working_resolution to convert cells to metres", config)
    cell = params.working_resolution
    return params.replace(sigma=FIXED_SIGMA * cell, safe_threshold=FIXED_SAFE_THRESHOLD,
                          bandwidth=FIXED_BANDWIDTH * cell)


def to_map_grid(array, factor, shape):
    """Working-grid ``array`` repeated ``factor`` times along each axis, cut to ``shape``."""
    if factor > 1:
        array = np.repeat(np.repeat(array, factor, axis=0), factor, axis=1)
    return array[:shape[0], :shape[1]]


def run_study(grid, params):
    """Compute D~, safe areas and segmentations for the paper's settings.

    Parameters
    ----------
    grid : OccupancyGrid
    params : Params
        From :func:`base_params`; sigma, t_s and b are varied one at a time
        around its values.

    Returns
    -------
    Study
    """
    cell = params.working_resolution
    clearances = {}
    for sigma in SIGMAS:
        working = build_working_grid(grid, params.replace(sigma=sigma * cell))
        clearances[sigma] = to_map_grid(working.clearance, working.factor, grid.shape)
    safe, safe_fraction = {}, {}
    for threshold in SAFE_THRESHOLDS:
        working = build_working_grid(grid, params.replace(safe_threshold=threshold))
        safe[threshold] = to_map_grid(working.safe, working.factor, grid.shape)
        free = int((~working.obstacle).sum())
        safe_fraction[threshold] = int(working.safe.sum()) / free if free else 0.0
    labels, regions = {}, {}
    for bandwidth in BANDWIDTHS:
        result = segment(grid, params.replace(bandwidth=bandwidth * cell))
        labels[bandwidth] = result.labels_in_image_frame()
        regions[bandwidth] = result.n_regions
    return Study(grid=grid, cell=cell, clearances=clearances, safe=safe,
                 safe_fraction=safe_fraction, labels=labels, regions=regions)


# -- rendering -----------------------------------------------------------------

def clearance_rgb(d_tilde, cells):
    """D~ through the inferno colour map, obstacle and unknown cells black.

    D~ is rounded to :data:`CLEARANCE_LEVELS` levels, which keeps the PNGs
    small and draws faint contour steps. Unknown cells are black because the
    paper preset counts them as obstacles.
    """
    positions = np.linspace(0.0, 1.0, len(INFERNO))
    values = np.round(np.clip(d_tilde, 0.0, 1.0) * (CLEARANCE_LEVELS - 1)) / (CLEARANCE_LEVELS - 1)
    rgb = np.stack([np.interp(values, positions, INFERNO[:, k]) for k in range(3)], axis=-1)
    rgb[cells != FREE] = 0
    return np.round(rgb).astype(np.uint8)


def safe_rgb(safe, cells):
    """The map in greys with the safe cells green."""
    grey = map_greys(cells).astype(np.float64)[..., None].repeat(3, axis=2)
    tinted = (1 - SAFE_ALPHA) * grey + SAFE_ALPHA * SAFE_GREEN
    return np.round(np.where(safe[..., None], tinted, grey)).astype(np.uint8)


def _font():
    # The bitmap default font: no font file to ship and no FreeType version in the bytes.
    loader = getattr(ImageFont, "load_default_imagefont", ImageFont.load_default)
    return loader()


def panel_row(panels, captions):
    """One image: the panels side by side, each with its caption lines under it.

    Parameters
    ----------
    panels : list of ndarray of uint8, shape (H, W, 3)
        All the same shape.
    captions : list of tuple of str
        Up to :data:`CAPTION_LINES` lines per panel.

    Returns
    -------
    ndarray of uint8, shape (H', W', 3)
    """
    height, width = panels[0].shape[:2]
    caption_height = CAPTION_LINES * LINE_HEIGHT + GAP
    canvas = np.full((GAP + height + caption_height,
                      GAP + len(panels) * (width + GAP), 3), 255, dtype=np.uint8)
    for index, panel in enumerate(panels):
        left = GAP + index * (width + GAP)
        canvas[GAP:GAP + height, left:left + width] = panel
    image = Image.fromarray(canvas)
    draw = ImageDraw.Draw(image)
    font = _font()
    for index, lines in enumerate(captions):
        left = GAP + index * (width + GAP)
        for line_number, line in enumerate(lines[:CAPTION_LINES]):
            draw.text((left, GAP + height + 3 + line_number * LINE_HEIGHT), line,
                      fill=(0, 0, 0), font=font)
    return np.asarray(image)


def figure_png(rgb):
    """PNG bytes of an RGB image, as a palette image when it has at most 256 colours.

    The palette is the sorted list of the image's colours, so equal arrays
    give equal bytes.
    """
    flat = rgb.reshape(-1, 3).astype(np.uint32)
    packed, index = np.unique((flat[:, 0] << 16) | (flat[:, 1] << 8) | flat[:, 2],
                              return_inverse=True)
    if len(packed) > 256:
        return png_bytes(np.ascontiguousarray(rgb))
    colours = np.stack([(packed >> shift) & 255 for shift in (16, 8, 0)], axis=1)
    height, width = rgb.shape[:2]
    image = Image.frombytes("P", (width, height), index.astype(np.uint8).tobytes())
    image.putpalette(colours.astype(np.uint8).ravel().tolist())
    buffer = io.BytesIO()
    image.save(buffer, format="PNG", optimize=False, compress_level=9)
    return buffer.getvalue()


def _cells(count, cell):
    return f"{count} cells = {count * cell:.2f} m"


def figure_images(study, map_name):
    """The three figures as arrays, keyed by file name."""
    grid, cell = study.grid, study.cell
    cells = grid.cells
    height, width = grid.shape
    fixed = f"sigma = {FIXED_SIGMA}"
    fig6 = panel_row(
        [map_greys(cells)[..., None].repeat(3, axis=2)]
        + [clearance_rgb(study.clearances[sigma], cells) for sigma in SIGMAS],
        [(f"(a) {map_name}, {width} x {height} cells of {grid.resolution:g} m",
          f"the paper's cells taken as {cell:g} m")]
        + [(f"({chr(98 + k)}) D~, sigma = {_cells(sigma, cell)}", "dark 0 .. bright 1")
           for k, sigma in enumerate(SIGMAS)])
    fig7 = panel_row(
        [clearance_rgb(study.clearances[FIXED_SIGMA], cells)]
        + [safe_rgb(study.safe[threshold], cells) for threshold in SAFE_THRESHOLDS],
        [(f"(a) D~, sigma = {_cells(FIXED_SIGMA, cell)}", "dark 0 .. bright 1")]
        + [(f"({chr(98 + k)}) safe (green), t_s = {threshold:g}",
            f"{fixed}; {100 * study.safe_fraction[threshold]:.1f} % of free cells")
           for k, threshold in enumerate(SAFE_THRESHOLDS)])
    fig8 = panel_row(
        [safe_rgb(study.safe[FIXED_SAFE_THRESHOLD], cells)]
        + [regions_rgb(study.labels[bandwidth], cells) for bandwidth in BANDWIDTHS],
        [(f"(a) safe (green), t_s = {FIXED_SAFE_THRESHOLD:g}", f"{fixed} cells")]
        + [(f"({chr(98 + k)}) b = {_cells(bandwidth, cell)}",
            f"{study.regions[bandwidth]} regions; {fixed}, t_s = {FIXED_SAFE_THRESHOLD:g}")
           for k, bandwidth in enumerate(BANDWIDTHS)])
    return dict(zip(FIGURE_NAMES, (fig6, fig7, fig8)))


def report(study):
    """The measured numbers as text lines."""
    lines = [f"cell = {study.cell:g} m (the preset's working resolution)"]
    lines += [f"t_s = {threshold:<5g} safe {100 * study.safe_fraction[threshold]:5.1f} % of free cells"
              for threshold in SAFE_THRESHOLDS]
    lines += [f"b = {bandwidth} cells ({bandwidth * study.cell:.2f} m): {study.regions[bandwidth]} regions"
              for bandwidth in BANDWIDTHS]
    return lines


def _shown(path):
    """``path`` relative to the working folder when it lies inside it."""
    try:
        return Path(path).resolve().relative_to(Path.cwd().resolve())
    except ValueError:
        return path


def main(argv=None):
    """Build the figures; returns the :class:`Study` (for the tests).

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments; ``sys.argv[1:]`` when omitted.

    Returns
    -------
    Study
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--map", type=Path, default=DEFAULT_MAP,
                        help="map yaml or image (default: maps/office.yaml)")
    parser.add_argument("--config", type=Path, default=DEFAULT_CONFIG,
                        help="preset the study starts from (default: configs/paper.yaml)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help="folder for the PNGs (default: docs/figures)")
    parser.add_argument("--quiet", action="store_true", help="print nothing")
    args = parser.parse_args(argv)
    try:
        grid = load_map(args.map)
        study = run_study(grid, base_params(args.config))
    except SegmapError as error:
        parser.exit(2, f"make_figures: {error}\n")
    map_name = args.map.stem
    for name, image in figure_images(study, map_name).items():
        write_bytes(args.out / name, figure_png(image))
    if not args.quiet:
        print(f"{map_name}: figures in {_shown(args.out)}")
        for line in report(study):
            print("  " + line)
    return study


if __name__ == "__main__":
    main()
