"""``segmap path MAP --from X Y --to X Y``: a clearance-optimal route between two points."""

import json
from pathlib import Path

import click

from ..errors import SegmapError
from ..io import load_map
from ..paths import COSTS, Planner
from ..writers import write_text
from . import reports_errors
from ._options import (load_options_from, map_loading_options, parameter_options,
                       params_from_options)


@click.command("path")
@click.argument("map_path", metavar="MAP", type=click.Path(path_type=Path))
@click.option("--from", "start", type=float, nargs=2, required=True, metavar="X Y",
              help="Start, world metres in the map frame.")
@click.option("--to", "goal", type=float, nargs=2, required=True, metavar="X Y",
              help="Goal, world metres in the map frame.")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the route to this JSON file instead of printing it.")
@parameter_options
@click.option("--segmentation", "folder", type=click.Path(path_type=Path), metavar="OUT/STEM",
              help="Reuse the outputs segmap segment wrote for MAP instead of segmenting again.")
@click.option("--cost", type=click.Choice(COSTS), default="clearance", show_default=True,
              help="What the route minimises: path length, or length divided by clearance "
                   "(narrow passages cost more).")
@click.option("--through-modes", is_flag=True,
              help="Climb to every basin's mode and back, as the paper draws it, instead of "
                   "cutting the retrace where the two convergence paths meet.")
@map_loading_options
@reports_errors
def command(map_path, start, goal, output, config, assignments, unknown, folder, cost,
            through_modes, **loading):
    """Plan a route from --from to --to over MAP's regions.

    Prints (or writes with -o) {start, goal, frame_id, length_m, min_clearance_m,
    regions, poses}: world metres, the regions in the order the route visits them.
    """
    grid = load_map(map_path, **load_options_from(loading))
    if folder is not None:
        if config is not None or assignments:
            raise SegmapError("--segmentation reuses that run's parameters; "
                              "drop -c/--set or drop --segmentation")
        planner = Planner.from_folder(folder, grid)
    else:
        # Imported here: with --segmentation the segmentation stages (and SciPy)
        # are not needed, which saves most of the process's start.
        from ..api import segment

        params = params_from_options(config, assignments, unknown)
        planner = Planner.from_segmentation(segment(grid, params))
    route = planner.route(start, goal, cost=cost, through_modes=through_modes)
    text = json.dumps(route.to_dict(start, goal), allow_nan=False)
    if output is None:
        click.echo(text)
        return
    write_text(output, text + "\n")
    click.echo(f"{len(route.poses)} poses, {route.length_m:.2f} m, regions "
               f"{' '.join(map(str, route.regions))} -> {output}", err=True)
