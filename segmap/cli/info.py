"""``segmap info MAP...``: what the loader makes of each map.

For every map: size, resolution, origin, free / occupied / unknown counts and
the bounding box of the known cells; ``--json`` prints one JSON object per line
per map instead. A map that fails to load is reported on one stderr line and
the others are still printed; the exit code is then 2.
"""

import json
import sys

import click

from ..errors import SegmapError
from ..io import load_map
from . import EXIT_BAD_INPUT, reports_errors
from ._options import load_options_from, map_loading_options


@click.command("info")
@click.argument("maps", nargs=-1, required=True, metavar="MAP...")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object per line per map.")
@map_loading_options
@reports_errors
def command(maps, as_json, **options):
    """Print size, resolution, origin, cell counts and known bounding box of each MAP.

    MAP is a ROS map.yaml or a bare map image.
    """
    kwargs = load_options_from(options)
    failed = False
    for map_path in maps:
        try:
            grid = load_map(map_path, **kwargs)
        except SegmapError as error:
            if error.path is None:
                raise  # a bad option, not a bad map: say it once and stop
            click.echo(f"segmap: error: {error}", err=True)
            failed = True
            continue
        summary = map_summary(grid)
        click.echo(json.dumps(summary, allow_nan=False) if as_json else format_summary(summary))
    if failed:
        sys.exit(EXIT_BAD_INPUT)


def map_summary(grid):
    """The facts ``segmap info`` reports about a grid, as a JSON-ready dict.

    Parameters
    ----------
    grid : OccupancyGrid

    Returns
    -------
    dict
        ``map``, ``width``, ``height`` (cells), ``resolution``, ``origin``
        ``[x, y, yaw]``, ``counts``, ``known_bounds`` (image rows/columns,
        end-exclusive, or None), ``known_extent`` (world ``x_min``... of that
        box's corners, or None), ``window`` (where a cropped grid sits in the
        original image, or None) and the loader's ``meta`` fields.
    """
    height, width = grid.shape
    bounds = grid.known_bounds()
    summary = {
        "map": grid.source,
        "width": width,
        "height": height,
        "resolution": grid.resolution,
        "origin": [float(value) for value in grid.origin],
        "counts": grid.counts(),
        "known_bounds": None,
        "known_extent": None,
        "window": None,
    }
    if bounds is not None:
        row0, col0, row1, col1 = bounds
        summary["known_bounds"] = {"row0": row0, "col0": col0, "row1": row1, "col1": col1}
        summary["known_extent"] = _world_extent(grid, bounds)
    if grid.window is not None:
        row0, col0, full_height, full_width = grid.window
        summary["window"] = {"row0": row0, "col0": col0, "full_height": full_height,
                             "full_width": full_width}
    summary.update(grid.meta)
    return summary


def _world_extent(grid, bounds):
    # The outer corners of the box (cell edges, not centres); with a yaw the
    # box is rotated in the world, so report the range of its four corners.
    row0, col0, row1, col1 = bounds
    rows = [row0 - 0.5, row0 - 0.5, row1 - 0.5, row1 - 0.5]
    cols = [col0 - 0.5, col1 - 0.5, col0 - 0.5, col1 - 0.5]
    x, y = grid.cell_to_world(rows, cols)
    return {"x_min": float(x.min()), "y_min": float(y.min()),
            "x_max": float(x.max()), "y_max": float(y.max())}


def format_summary(summary):
    """The human-readable block ``segmap info`` prints for one map summary."""
    width, height, resolution = summary["width"], summary["height"], summary["resolution"]
    x, y, yaw = summary["origin"]
    total = width * height
    lines = [
        summary["map"],
        f"  image      {summary['image']} ({summary['image_format']})",
        f"  reading    {_reading(summary)}",
        f"  size       {width} x {height} cells = {width * resolution:.2f} x "
        f"{height * resolution:.2f} m at {resolution:g} m/cell",
        f"  origin     x {x:.3f} m, y {y:.3f} m, yaw {yaw:.4f} rad",
    ]
    for state in ("free", "occupied", "unknown"):
        count = summary["counts"][state]
        lines.append(f"  {state:<10} {count} ({100.0 * count / total:.1f} %)")
    bounds = summary["known_bounds"]
    if bounds is None:
        lines.append("  known box  none (no known cell)")
    else:
        extent = summary["known_extent"]
        lines.append(f"  known box  rows {bounds['row0']}..{bounds['row1']}, "
                     f"cols {bounds['col0']}..{bounds['col1']} (end-exclusive); "
                     f"x {extent['x_min']:.3f}..{extent['x_max']:.3f} m, "
                     f"y {extent['y_min']:.3f}..{extent['y_max']:.3f} m")
    window = summary["window"]
    if window is not None:
        lines.append(f"  cropped    from {window['full_width']} x {window['full_height']} cells "
                     f"at row {window['row0']}, col {window['col0']}")
    return "\n".join(lines)


def _reading(summary):
    if summary.get("free_above") is not None:
        return f"free iff grey > {summary['free_above']:g}, otherwise occupied"
    strict = summary["comparison"] == "ros1"
    return (f"{summary['mode']}, negate {int(summary['negate'])}, "
            f"occupied if p {'>' if strict else '>='} {summary['occupied_thresh']:g}, "
            f"free if p {'<' if strict else '<='} {summary['free_thresh']:g} "
            f"({summary['comparison']})")
