"""Physical quantities written as text, and the accepted ranges of the command line's values.

Every value is checked against :data:`LIMITS` before anything is computed, so
that an absurd request fails in milliseconds instead of allocating without bound.
"""

from __future__ import annotations

import math
import re
from decimal import Decimal

from impedance.errors import PVHostingError
from impedance.checks import COUNT_MAX, F_S_MAX, INDUCTANCE_MAX, RESISTANCE_MAX, TD_MAX

__all__ = ["parse_delay", "in_range", "LIMITS", "L_UNITS", "R_UNITS", "scaled"]

#: Accepted ranges of the command line's values: name -> (low, high, unit,
#: low is inclusive). The library checks its own ranges as well.
LIMITS = {
    "delay": (0.0, TD_MAX, "s", True),         # a few sampling periods is typical; 10 ms is far
    "count": (0.0, COUNT_MAX, "inverters", True),
    "n_max": (0.0, 1e5, "inverters", False),
    "points": (2, 1_000_000, "frequencies", True),
    "frequency": (1e-3, 1e6, "Hz", True),
    "inductance": (0.0, INDUCTANCE_MAX, "H", True),
    "resistance": (0.0, RESISTANCE_MAX, "Ohm", True),
    "duration": (0.0, 10.0, "s", False),
    "disturbance": (0.0, 1e4, "A", False),
    "bound": (0.0, 1e9, "A", False),
    "f_s": (0.0, F_S_MAX, "Hz", False),
}

# unit -> power of ten (decimal scaling, so that "5uH" is exactly the float 5e-6)
_UNITS = {"us": -6, "ms": -3, "s": 0}
NUMBER = r"[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?"
_DELAY = re.compile(rf"^\s*({NUMBER})\s*(us|ms|s)\s*$")
L_UNITS = {"H": 0, "mH": -3, "uH": -6, "nH": -9}
R_UNITS = {"Ohm": 0, "mOhm": -3, "uOhm": -6}


def scaled(number: str, power: int) -> float:
    """``number`` (decimal text) times ``10**power``, rounded once."""
    return float(Decimal(number).scaleb(power))


def in_range(name: str, value, kind: str, label: str | None = None):
    """``value`` if finite and within ``LIMITS[kind]``, else a ValueError that
    names ``name`` (or ``label``), the value and the accepted range."""
    lo, hi, unit, closed = LIMITS[kind]
    label = label or name
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) \
        and (value >= lo if closed else value > lo) and value <= hi
    if not ok:
        left = "[" if closed else "("
        raise PVHostingError(f"{label} must be in {left}{lo:g}, {hi:g}] {unit}, got {value!r}")
    return value


def parse_delay(text: str) -> float:
    """``"75us"`` -> 7.5e-05 [s]. Units: us, ms, s (required); at most 10 ms."""
    m = _DELAY.match(text)
    if not m:
        raise PVHostingError(f"delay {text!r} not understood; write it with a unit, e.g. 75us")
    return in_range("delay", scaled(m.group(1), _UNITS[m.group(2)]), "delay",
                    f"delay {text.strip()!r}")
