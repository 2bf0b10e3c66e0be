"""``python -m studies.cli``: the ``pvhosting`` command."""

from . import run

run()
