"""The ``pvhosting`` command line.

Every sub-command has ``--help`` with examples that produce what they say.
Bad input gives one line on stderr naming what is wrong and exit status 2,
never a traceback; outputs are checked before anything is computed; Ctrl-C
gives exit status 130 and leaves no half-written file. An answer from scans
that the data do not decide for some counts (``undecided for a <= N <= b``)
exits with status 3 (:data:`UNDECIDED_STATUS`), never 0.

- :mod:`studies.cli.parser` -- the sub-commands and their options (imports nothing
  heavy, so that ``--help`` and bad arguments answer at once);
- :mod:`studies.cli.commands` -- the work of each sub-command, imported when one runs;
- :mod:`studies.cli.inputs` -- what the commands read from their options: the plant
  and grid, classes from models and scans, feeders, map axes;
- :mod:`studies.cli.status` -- exit statuses and the usage error.
"""

from __future__ import annotations

import os
import sys

from .parser import build_parser
from .status import UNDECIDED_STATUS, UsageError

__all__ = ["main", "run", "build_parser", "UNDECIDED_STATUS", "UsageError"]


def _own_error(exc) -> bool:
    """True for the toolkit's own input errors (imported only once one is raised,
    so that ``--help`` stays light)."""
    from impedance.errors import PVHostingError
    return isinstance(exc, PVHostingError)


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "delay", "x") is None:
        args.delay = "pade2" if getattr(args, "method", "") == "poles" else "exact"
    try:
        return args.func(args) or 0
    except (UsageError, OSError, ValueError) as exc:
        if isinstance(exc, ValueError) and not _own_error(exc):
            raise                      # a bug, not bad input: keep its traceback
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"pvhosting {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pvhosting {args.command}: interrupted", file=sys.stderr)
        return 130


def run():
    """The ``pvhosting`` command: :func:`main`; after a success, stdout and stderr are
    flushed and the process ends at once, without the interpreter's teardown of the
    modules loaded (0.3 s after a full reproduction). By then
    everything the command wrote is closed and in place and its other processes have
    ended; any other ending (an error, Ctrl-C, ``--help``) exits as usual."""
    code = main()
    if code != 0:
        sys.exit(code)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
