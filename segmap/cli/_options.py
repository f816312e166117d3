"""Command-line options shared by the commands: loading maps, and choosing parameters.

Kept apart from the commands so that one command's module does not import
another's (``segmap path --segmentation`` needs none of the segmentation).

A command takes them with :func:`map_loading_options` and hands them on with
:func:`load_options_from`::

    @click.command("info")
    @click.argument("maps", nargs=-1, required=True)
    @map_loading_options
    def command(maps, **options):
        for path in maps:
            grid = load_map(path, **load_options_from(options))
"""

from pathlib import Path

import click

from ..io import COMPARISONS, DEFAULT_CROP_MARGIN, DEFAULT_MAX_CELLS
from ..params import UNKNOWN_POLICIES, resolve_params

LOADER_OPTION_NAMES = ("resolution", "free_above", "comparison", "crop", "crop_margin", "max_cells")


def map_loading_options(command):
    """Add the map loader's options to a click command.

    Parameters
    ----------
    command : callable
        The command function (below ``@click.command``); it receives the
        values as the keyword arguments named in :data:`LOADER_OPTION_NAMES`.

    Returns
    -------
    callable
        ``command`` with the options ``--resolution``, ``--free-above``,
        ``--comparison``, ``--crop/--no-crop``, ``--crop-margin`` and
        ``--max-cells`` attached.
    """
    options = [
        click.option("--resolution", type=click.FloatRange(min=0, min_open=True), default=None,
                     metavar="METRES",
                     help="Metres per cell. Bare images default to 0.05; a map.yaml's own "
                          "value is overridden when this is given."),
        click.option("--free-above", type=click.FloatRange(0, 255), default=None, metavar="GREY",
                     help="Grey cut instead of the yaml's thresholds: free iff grey > GREY, "
                          "otherwise occupied (the room-segmentation benchmark: 250)."),
        click.option("--comparison", type=click.Choice(COMPARISONS, case_sensitive=False),
                     default="ros1", show_default=True,
                     help="Threshold comparison: ros1 is strict (p > occupied, p < free; ROS 1 "
                          "and nav2 up to humble), nav2 inclusive (p >= occupied, p <= free; "
                          "nav2 jazzy and later)."),
        click.option("--crop/--no-crop", default=False, show_default=True,
                     help="Cut each map to its known cells plus a margin; world coordinates "
                          "are kept."),
        click.option("--crop-margin", type=click.IntRange(min=0), default=DEFAULT_CROP_MARGIN,
                     show_default=True, metavar="CELLS",
                     help="Cells kept around the known bounding box when cropping."),
        click.option("--max-cells", type=click.IntRange(min=1), default=DEFAULT_MAX_CELLS,
                     show_default=True, metavar="N",
                     help="Refuse images with more pixels than this."),
    ]
    for option in reversed(options):
        command = option(command)
    return command


def load_options_from(options):
    """The keyword arguments for :func:`segmap.io.load_map` among a command's options.

    Parameters
    ----------
    options : mapping
        The keyword arguments click passed to the command; names other than
        the loader's are ignored.

    Returns
    -------
    dict
        Only the loader's options, ready for ``load_map(path, **kwargs)``.
    """
    return {name: options[name] for name in LOADER_OPTION_NAMES if name in options}


def parameter_options(func):
    """``-c CONFIG``, ``--set key=value`` and ``--unknown``, shared by the commands that segment.

    The command receives ``config``, ``assignments`` and ``unknown``; it turns
    them into parameters with :func:`params_from_options`.
    """
    func = click.option("--unknown", type=click.Choice(UNKNOWN_POLICIES), default=None,
                        help="How unknown cells count: as obstacles (the default, as in the "
                             "paper) or as free space. Same as --set unknown=...")(func)
    func = click.option("--set", "assignments", multiple=True, metavar="KEY=VALUE",
                        help="Override one parameter (repeatable), e.g. --set bandwidth=2.0.")(func)
    func = click.option("-c", "--config", type=click.Path(dir_okay=False, path_type=Path),
                        help="YAML preset of parameters (see configs/).")(func)
    return func


def params_from_options(config, assignments, unknown=None):
    """The parameters that ``-c``, ``--set`` and ``--unknown`` ask for."""
    extra = (f"unknown={unknown}",) if unknown else ()
    return resolve_params(config, tuple(assignments) + extra)
