"""The ``segmap`` command: a click group whose subcommands live one per module
in this package. Each module exposes ``command``; this file only gathers them
and turns :class:`~segmap.errors.SegmapError` into one line and exit code 2."""

import functools
import gc
import importlib
import os
import pkgutil
import sys

import click

from ..allocator import keep_freed_memory
from ..errors import SegmapError
from ..openmp import shorten_idle_spin

EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 1


def reports_errors(func):
    """Decorate a command body: a SegmapError becomes one stderr line and exit 2."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except SegmapError as error:
            click.echo(f"segmap: error: {error}", err=True)
            sys.exit(EXIT_BAD_INPUT)
        except (click.exceptions.Exit, click.exceptions.ClickException, KeyboardInterrupt):
            raise
        except Exception as error:  # a bug, not bad input: still one line, unless debugging
            if os.environ.get("SEGMAP_DEBUG"):
                raise
            click.echo(f"segmap: internal error: {type(error).__name__}: {error} "
                       "(set SEGMAP_DEBUG=1 for the traceback)", err=True)
            sys.exit(EXIT_INTERNAL)

    return wrapper


class LazyGroup(click.Group):
    """A group whose subcommands are imported only when one is run, so that
    ``segmap segment`` does not pay for the imports of ``batch`` or ``evaluate``."""

    def list_commands(self, ctx):
        return sorted(info.name for info in pkgutil.iter_modules(__path__)
                      if not info.name.startswith("_"))

    def get_command(self, ctx, name):
        if name not in self.list_commands(ctx):
            return None
        return importlib.import_module(f"{__name__}.{name}").command

    def main(self, args=None, **kwargs):
        """Run the command line; as the process's own entry point, collect less.

        Called without ``args`` in standalone mode (the ``segmap`` script and
        ``python -m segmap.cli``), the command reads the process's own
        arguments and always ends by raising SystemExit. The cyclic garbage
        collector then stays off while the subcommand's modules are imported
        and freezes what they allocated before the subcommand runs: numba's
        and SciPy's objects live as long as the process, and the collections
        that kept traversing them during imports and again at shutdown cost
        about 0.1 s and 0.2 s of every warm ``segmap segment`` run on
        Freiburg101. The heap is frozen again as the process ends. The C
        allocator keeps freed memory for the next large arrays
        (:func:`segmap.allocator.keep_freed_memory`), and idle OpenMP workers
        spin less before they sleep (:func:`segmap.openmp.shorten_idle_spin`). atexit
        handlers, flushing and the exit code are as before. Given ``args``
        (as click's test runner does), or outside standalone mode, the
        collector is left alone.
        """
        if args is not None or not kwargs.get("standalone_mode", True):
            return super().main(args, **kwargs)
        self._entry_point = True
        keep_freed_memory()
        shorten_idle_spin()
        gc.disable()
        try:
            return super().main(args, **kwargs)
        finally:
            self._entry_point = False
            gc.freeze()
            gc.enable()

    def resolve_command(self, ctx, args):
        resolved = super().resolve_command(ctx, args)
        if getattr(self, "_entry_point", False):
            gc.freeze()
            gc.enable()
        return resolved


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="segmap")
def main():
    """Turn occupancy-grid maps into regions, a topological graph and safe paths."""
