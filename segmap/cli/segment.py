"""``segmap segment``: segment maps and write their outputs."""

from pathlib import Path

import click

from ..errors import SegmapError
from ..pipeline import map_stem, segment_maps
from . import reports_errors
from ._options import (load_options_from, map_loading_options, parameter_options,
                       params_from_options)


@click.command("segment")
@click.argument("maps", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("-o", "--output", "out", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Folder that receives OUT/<stem>/ per map.")
@parameter_options
@click.option("--timings/--no-timings", default=True,
              help="Record per-stage times in segmentation.json (the only part that varies between runs).")
@map_loading_options
@click.pass_context
@reports_errors
def command(ctx, maps, out, config, assignments, unknown, timings, **loading):
    """Segment MAP... (map.yaml or image files) into regions; writes OUT/<stem>/ per map:
    labels.png, regions.png, overlay.png, segmentation.json and the graph and path files."""
    params = params_from_options(config, assignments, unknown)
    load_options = load_options_from(loading)
    stems = [map_stem(m) for m in maps]
    clashes = sorted({s for s in stems if stems.count(s) > 1})
    if clashes:
        raise SegmapError(f"several maps share the output name {clashes[0]!r}; "
                          "use segmap batch, which mirrors their folders")
    failed = 0
    jobs = [(map_path, out / stem) for map_path, stem in zip(maps, stems)]
    for map_path, folder, summary in segment_maps(jobs, params, load_options, timings):
        if isinstance(summary, SegmapError):
            failed += 1
            click.echo(f"segmap: error: {summary}", err=True)
            continue
        count = summary["regions"]
        click.echo(f"{map_path}: {count} region{'' if count == 1 else 's'} "
                   f"in {summary['seconds']:.2f} s -> {folder}")
    if failed:
        ctx.exit(2)
