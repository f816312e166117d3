"""``python -m segmap.cli``: the same as the ``segmap`` command."""

from . import main

main()
