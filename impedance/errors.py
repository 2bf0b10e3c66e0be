"""The toolkit's own errors, so that a caller (and the command line) can tell
bad input from a bug.

Every check of user input raises :class:`PVHostingError` (or a subclass); it is
a ``ValueError``, so code that catches ``ValueError`` keeps working. A wrong
type raises :class:`ParameterTypeError`, both a ``TypeError`` and a
:class:`PVHostingError`. Anything else that escapes the toolkit is a bug, and
the command line shows its traceback.
"""

from __future__ import annotations

__all__ = ["PVHostingError", "ParameterTypeError"]


class PVHostingError(ValueError):
    """Bad input to the toolkit: a parameter out of range, a malformed file, a
    population or option the method cannot take. The message names the
    parameter, the value and what was expected."""


class ParameterTypeError(TypeError, PVHostingError):
    """A parameter of the wrong type (a string where a number belongs, ...):
    a ``TypeError``, as Python raises for a wrong type, and a
    :class:`PVHostingError`, so that callers catching bad input keep catching it."""
