"""``segmap batch``: segment a whole dataset, in parallel, resumably, with reports."""

import sys
from pathlib import Path

import click

from ..batch import FAILED, INDEX_HTML, OK, SKIPPED, run_batch
from . import reports_errors
from ._options import (load_options_from, map_loading_options, parameter_options,
                       params_from_options)

EXIT_MAP_FAILED = 1


class _Reporter:
    """Progress of a batch: a bar on a terminal, otherwise one line per map."""

    def __init__(self, use_bar):
        self.use_bar = use_bar
        self.bar = None
        self.failed = 0

    def start(self, jobs):
        if self.use_bar:
            from tqdm import tqdm

            self.bar = tqdm(total=len(jobs), unit="map", file=sys.stderr, dynamic_ncols=True)
            self.bar.set_postfix(failed=0)

    def row(self, row):
        if row["status"] == FAILED:
            self.failed += 1
            self._say(f"segmap: error: {row['input']}: {row['error']}", err=True)
        elif self.bar is None:
            if row["status"] == SKIPPED:
                self._say(f"{row['input']}: skipped, outputs up to date -> {row['output']}")
            else:
                self._say(f"{row['input']}: {row['regions']} regions in {row['seconds']:.2f} s "
                          f"-> {row['output']}")
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(failed=self.failed)

    def _say(self, text, err=False):
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr)
        else:
            click.echo(text, err=err)

    def close(self):
        if self.bar is not None:
            self.bar.close()


@click.command("batch")
@click.argument("inputs", nargs=-1, required=True)
@click.option("-o", "--output", "out", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Folder that receives one output folder per map, mirroring the inputs' folders, "
                   "and summary.json, summary.csv and index.html.")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None, metavar="N",
              help="Worker processes (default: the number of cores; not used with --scheduler).")
@parameter_options
@click.option("--images", is_flag=True,
              help="In folders, also take bare PNG/PGM images (not those a yaml already names).")
@click.option("--force", is_flag=True, help="Redo every map, even those whose outputs are up to date.")
@click.option("--scheduler", metavar="ADDRESS",
              help="Run the maps on a Dask cluster, e.g. tcp://host:8786 (needs segmap[dask]); "
                   "the workers must see the inputs and OUT at the same paths.")
@click.option("--timings/--no-timings", default=True,
              help="Record per-stage times in segmentation.json (the only part that varies between runs).")
@map_loading_options
@click.pass_context
@reports_errors
def command(ctx, inputs, out, jobs, config, assignments, unknown, images, force, scheduler, timings,
            **loading):
    """Segment every map in INPUTS... (map.yaml files, folders searched recursively, globs).

    Each map's outputs go to OUT/<its path relative to the inputs' common folder>/.
    A map whose outputs are newer than its files and made with the same
    parameters is skipped. Exit code 0 when every map succeeded or was skipped,
    1 when any failed, 2 for a usage error.
    """
    params = params_from_options(config, assignments, unknown)
    load_options = load_options_from(loading)
    reporter = _Reporter(use_bar=sys.stderr.isatty())
    try:
        result = run_batch(inputs, out, params, load_options, jobs=jobs, images=images, force=force,
                           scheduler=scheduler, include_timings=timings, on_row=reporter.row,
                           on_start=reporter.start)
    finally:
        reporter.close()
    click.echo(f"{len(result.rows)} maps: {result.count(OK)} ok, {result.count(SKIPPED)} skipped, "
               f"{result.failed} failed in {result.seconds:.1f} s -> {out / INDEX_HTML}")
    if result.failed:
        ctx.exit(EXIT_MAP_FAILED)
