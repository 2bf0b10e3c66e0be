"""The accepted ranges of every parameter and the checks of numbers that enforce them.

Every check names the parameter, the value and the unit, and raises
:class:`impedance.errors.PVHostingError` (a ``ValueError``) for a value out of
range or :class:`impedance.errors.ParameterTypeError` (a ``TypeError``) for a
value that is not a number. The parameter dataclasses (:mod:`impedance.parameters`,
:mod:`impedance.pll`) and the models check their inputs with these.

Accepted ranges
---------------
The constants below (``TD_MAX``, ``INDUCTANCE_MAX``, ...)
are generous -- orders of magnitude beyond any real inverter or grid --
and exist so that an absurd value is refused at once, with the range, before
any array is sized from it:

==================  ===================  ===========================================
quantity            accepted range       why this bound
==================  ===================  ===========================================
Td                  [0, 10 ms]           1.5 Ts at f_s = 150 Hz; the paper: 75 us.
                    and <= 10 Ts         where Ts is known (sampled model), since a
                                         delay of d samples costs d states
L1, L2, LT, grid L  [0, 1 H]             (L1, L2 > 0); the paper: 18-90 uH
feeder L            [0, 1 H]             a feeder is a Grid
R (grid, feeder)    [0, 1 kOhm]          the paper: 25 uOhm
Cf                  (0, 1 F]             the paper: 182 uF
kp, kr, kd          [0, 1e3] [1/A]       the paper: 1e-3, 1, 1.7e-3
omega_i, omega_0    (0, 2 pi 1 MHz]      the paper: pi, 100 pi rad/s
Vdc                 (0, 100 kV]          the paper: 553 V
rating              (0, 1 GW]            the paper: 500 kW
f_s                 (0, 1 MHz]           Ts >= 1 us; the paper: 20 kHz
inverter counts     [0, 1e6]             real numbers, not bool or str
frequency points    <= 1e7 per grid      80 MB of float64
frequencies         (0, 1e8 Hz]          the models settle far below
==================  ===================  ===========================================
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import ParameterTypeError, PVHostingError

__all__ = ["check_real", "check_array", "check_finite", "check_positive", "check_nonnegative",
           "check_range", "TD_MAX", "TD_MAX_PERIODS", "INDUCTANCE_MAX", "RESISTANCE_MAX",
           "CAPACITANCE_MAX", "GAIN_MAX", "ANGULAR_FREQUENCY_MAX", "VDC_MAX", "RATING_MAX",
           "F_S_MAX", "COUNT_MAX", "FREQUENCY_POINTS_MAX", "FREQUENCY_MAX"]

TD_MAX = 10e-3                      #: largest total digital delay [s]
TD_MAX_PERIODS = 10.0               #: largest delay in sampling periods where Ts is known [-]
INDUCTANCE_MAX = 1.0                #: largest inductance [H]
RESISTANCE_MAX = 1e3                #: largest resistance [Ohm]
CAPACITANCE_MAX = 1.0               #: largest capacitance [F]
GAIN_MAX = 1e3                      #: largest controller gain kp, kr, kd [1/A]
ANGULAR_FREQUENCY_MAX = 2 * math.pi * 1e6   #: largest omega_i, omega_0 [rad/s]
VDC_MAX = 1e5                       #: largest dc-link voltage [V]
RATING_MAX = 1e9                    #: largest rated power [W]
F_S_MAX = 1e6                       #: largest sampling frequency [Hz]
COUNT_MAX = 1e6                     #: largest inverter count [-]
FREQUENCY_POINTS_MAX = 10_000_000   #: most points of one frequency grid [-]
FREQUENCY_MAX = 1e8                 #: highest frequency of a grid [Hz]


def check_real(name: str, value, unit: str) -> float:
    """``value`` as a float if it is a real number (not a string, bytes, bool or
    complex), else :class:`ParameterTypeError` naming ``name``, the value and the
    unit. Finite or not is left to the caller."""
    if isinstance(value, (str, bytes, bool)) or _is_complex(value):
        raise ParameterTypeError(f"{name} must be a real number [{unit}], got {value!r} "
                                 f"({type(value).__name__})")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ParameterTypeError(f"{name} must be a real number [{unit}], got {value!r} "
                                 f"({type(value).__name__})") from None


def _is_complex(value) -> bool:
    """True for a complex scalar (Python or numpy), whose ``float`` would fail or drop
    the imaginary part."""
    return isinstance(value, complex) or getattr(getattr(value, "dtype", None), "kind", "") == "c"


_ARRAY_KINDS = {"real": "iuf", "complex": "iufc"}


def check_array(name: str, value, unit: str, numbers_of: str = "real") -> np.ndarray:
    """``value`` as a float (``numbers_of="real"``) or complex (``"complex"``) array,
    or :class:`ParameterTypeError` naming ``name``, the value and the unit when it
    holds anything else (strings such as ``"1,2"`` or ``["1", "2"]``, which numpy
    would convert silently, booleans, ``None``; complex numbers where reals belong).
    Shape and finiteness are left to the caller."""
    kinds = _ARRAY_KINDS[numbers_of]
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):             # ragged nesting
        a = np.asarray(value, dtype=object) if not isinstance(value, str) else np.asarray(value)
    if a.dtype.kind == "O":
        flat = a.ravel()
        ok = all(isinstance(x, numbers.Number) and not isinstance(x, bool)
                 and (numbers_of == "complex" or not _is_complex(x)) for x in flat)
        if ok:
            a = a.astype(complex if numbers_of == "complex" else float)
    if a.dtype.kind not in kinds:
        text = repr(value)
        text = text if len(text) <= 60 else text[:57] + "..."
        raise ParameterTypeError(f"{name} must be {numbers_of} numbers [{unit}], got {text} "
                                 f"({type(value).__name__} of {a.dtype})")
    return a.astype(complex if numbers_of == "complex" else float, copy=False)


def check_finite(name: str, value: float, unit: str) -> float:
    """Return ``value`` as float: a real number (:func:`check_real`) and finite."""
    v = check_real(name, value, unit)
    if not math.isfinite(v):
        raise PVHostingError(f"{name} must be finite [{unit}], got {value!r}")
    return v


def check_positive(name: str, value: float, unit: str) -> float:
    """Return ``value`` as float, or raise ``ValueError`` unless finite and > 0."""
    v = check_finite(name, value, unit)
    if v <= 0:
        raise PVHostingError(f"{name} must be positive [{unit}], got {value!r}")
    return v


def check_nonnegative(name: str, value: float, unit: str) -> float:
    """Return ``value`` as float, or raise ``ValueError`` unless finite and >= 0."""
    v = check_finite(name, value, unit)
    if v < 0:
        raise PVHostingError(f"{name} must be non-negative [{unit}], got {value!r}")
    return v


def check_range(name: str, value: float, unit: str, high: float, low: float = 0.0,
                low_open: bool = False) -> float:
    """Return ``value`` as float, or raise ``ValueError`` unless it is a real number
    in ``[low, high]`` (``(low, high]`` if ``low_open``), naming the range."""
    v = check_finite(name, value, unit)
    span = f"{'(' if low_open else '['}{low:g}, {high:g}]"
    if v < low or (low_open and v == low):
        kind = ("positive" if low_open else "non-negative") if low == 0 else f"above {low:g}"
        raise PVHostingError(f"{name} must be {kind} [{unit}], accepted range {span}, got {value!r}")
    if v > high:
        raise PVHostingError(f"{name} must be at most {high:g} [{unit}], accepted range {span}, "
                         f"got {value!r}")
    return v
