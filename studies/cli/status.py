"""Exit statuses of the ``pvhosting`` command line, and the error of a bad command line.

0 is an answer, 2 bad input (one line on stderr), :data:`UNDECIDED_STATUS` an answer
from scans that the data do not decide for some counts or margins, 130 an interrupt.
"""

from __future__ import annotations

__all__ = ["UNDECIDED_STATUS", "UsageError"]

#: Exit status of a command whose answer is undecided for some counts (the data do not
#: decide them); 0 is a decided answer, 2 bad input, 130 an interrupt.
UNDECIDED_STATUS = 3


class UsageError(Exception):
    """Bad input on the command line: one line, exit status 2."""
