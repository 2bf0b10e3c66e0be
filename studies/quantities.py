"""Physical quantities written as text, and the accepted ranges of the command line's values.

One parser reads every physical value the command line takes: a number with a
unit of the expected dimension and an SI prefix (``75us``, ``38uH``, ``1mOhm``,
``4MVA``, ``10kHz``, ``100MW``), or a bare number, which is in SI units
(``75e-6`` is 75 us, ``38e-6`` is 38 uH). Decimal scaling makes ``5uH`` exactly
the float ``5e-6``. A wrong unit, a malformed number or a value outside
:data:`LIMITS` raises :class:`impedance.errors.PVHostingError` naming the option,
the value and the expected unit or range, before anything is computed, so that
an absurd request fails in milliseconds instead of allocating without bound.
"""

from __future__ import annotations

import math
import re
from decimal import Decimal, InvalidOperation

from impedance.errors import PVHostingError
from impedance.checks import COUNT_MAX, F_S_MAX, INDUCTANCE_MAX, RESISTANCE_MAX, TD_MAX

__all__ = ["parse_quantity", "parse_quantities", "parse_delay", "in_range", "DIMENSIONS",
           "PREFIXES", "LIMITS"]

#: The dimensions a value may have: name -> (SI unit, the words for it, the units
#: offered in messages, an example). "number" takes no unit, "ratio" a bare
#: number or a percentage.
DIMENSIONS = {
    "time": ("s", "a time", "s, ms, us", "75us"),
    "frequency": ("Hz", "a frequency", "Hz, kHz", "10kHz"),
    "inductance": ("H", "an inductance", "H, mH, uH, nH", "38uH"),
    "resistance": ("Ohm", "a resistance", "Ohm, mOhm, uOhm", "1mOhm"),
    "capacitance": ("F", "a capacitance", "F, mF, uF, nF", "182uF"),
    "voltage": ("V", "a voltage", "V, kV", "553V"),
    "current": ("A", "a current", "A, mA, kA", "1A"),
    "power": ("W", "an active power", "W, kW, MW, GW", "100MW"),
    "apparent power": ("VA", "an apparent power", "VA, kVA, MVA, GVA", "4MVA"),
    "number": ("", "a number without a unit", "", "1.7e-3"),
    "ratio": ("", "a number or a percentage", "%", "10%"),
}
#: Where a bare number is out of range, the unit it was probably meant in.
_USUAL = {"time": "us", "inductance": "uH", "resistance": "mOhm", "capacitance": "uF",
          "apparent power": "MVA", "power": "MW"}
#: SI prefixes -> power of ten (``u``, ``µ`` and ``μ`` are micro).
PREFIXES = {"G": 9, "M": 6, "k": 3, "": 0, "m": -3, "u": -6, "\u00b5": -6, "\u03bc": -6,
            "n": -9}
# unit words compared without case (their case carries no meaning; a prefix's does)
_CASELESS = {"Ohm": ("ohm", "\u03c9"), "Hz": ("hz",)}
_NUMBER = re.compile(r"^\s*([-+]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
                     r"|inf|nan))\s*(.*?)\s*$", re.IGNORECASE)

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
    "short_circuit_power": (1e3, 1e12, "VA", True),     # 1 kVA to 1 TVA at the bus
    "rating": (0.0, 1e12, "W", False),
}


def in_range(name: str, value, kind: str, label: str | None = None):
    """``value`` if finite and within ``LIMITS[kind]``, else a PVHostingError that
    names ``name`` (or ``label``), the value and the accepted range."""
    lo, hi, unit, closed = LIMITS[kind]
    label = label or name
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) \
        and (value >= lo if closed else value > lo) and value <= hi
    if not ok:
        left = "[" if closed else "("
        raise PVHostingError(f"{label} must be in {left}{lo:g}, {hi:g}] {unit}, got {value!r}")
    return value


def _expected(dimension: str) -> str:
    si, words, units, example = DIMENSIONS[dimension]
    if not si:
        return f"expected {words}, e.g. {example}"
    return (f"expected {words} in {si} ({units}; a number without a unit is in {si}), "
            f"e.g. {example}")


def _unit_power(suffix: str, dimension: str) -> int | None:
    """The power of ten of ``suffix`` (prefix and unit) in ``dimension``, or None."""
    si = DIMENSIONS[dimension][0]
    if dimension == "ratio":
        return -2 if suffix == "%" else None
    if not si:
        return None
    words = [(si, False)] + [(w, True) for w in _CASELESS.get(si, ())]
    for word, caseless in words:
        tail = suffix[-len(word):]
        if len(suffix) >= len(word) and (tail.lower() == word if caseless else tail == word):
            prefix = suffix[:-len(word)]
            if prefix in PREFIXES:
                return PREFIXES[prefix]
    return None


def _split(text: str, dimension: str, what: str):
    """``(number text, power of ten)`` of ``text``, or a PVHostingError naming ``what``."""
    if dimension not in DIMENSIONS:
        raise PVHostingError(f"dimension must be one of {', '.join(DIMENSIONS)}, "
                             f"got {dimension!r}")
    m = _NUMBER.match(text)
    if not m:
        raise PVHostingError(f"{what} {text!r} is not a number; {_expected(dimension)}")
    number, suffix = m.group(1), m.group(2)
    if not suffix:
        return number, 0
    power = _unit_power(suffix, dimension)
    if power is not None:
        return number, power
    for other in DIMENSIONS:
        if other != dimension and DIMENSIONS[other][0] and _unit_power(suffix, other) is not None:
            si, words = DIMENSIONS[other][:2]
            raise PVHostingError(f"{what} {text!r} has the unit of {words} ({si}); "
                                 f"{_expected(dimension)}")
    raise PVHostingError(f"{what} {text!r}: unit {suffix!r} not understood; "
                         f"{_expected(dimension)}")


def parse_quantity(text, dimension: str, what: str, kind: str | None = None,
                   label: str | None = None) -> float:
    """The value [SI] of ``text`` in ``dimension`` (a key of :data:`DIMENSIONS`).

    Parameters
    ----------
    text : str or float
        ``"75us"``, ``"75e-6"`` (a bare number is in SI units), ``"38uH"``,
        ``"4MVA"``, ``"1mOhm"``, ``"10%"`` (dimension ``"ratio"``), ...; a number
        (not a string) is taken as it is, in SI units.
    dimension : str
        The dimension expected.
    what : str
        The option or field named in errors, e.g. ``"--grid-l"``.
    kind : str, optional
        A key of :data:`LIMITS`: the value must lie in that range (then NaN and
        inf are refused by the range; without ``kind`` they are not numbers).
    label : str, optional
        How the range's message names the value (default ``what``).

    Returns
    -------
    float
        [SI]; decimal scaling, so ``"5uH"`` is exactly ``5e-6``.
    """
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        value, bare = float(text), False
    elif isinstance(text, str):
        number, power = _split(text, dimension, what)
        try:
            value = float(Decimal(number).scaleb(power))
        except InvalidOperation:                        # "nan" with a prefix
            value = math.nan
        bare = number.strip() == text.strip()
    else:
        raise PVHostingError(f"{what} must be text or a number, got {type(text).__name__}")
    if kind is None:
        if not math.isfinite(value):
            raise PVHostingError(f"{what} {text!r} is not a number (it must be finite); "
                                 f"{_expected(dimension)}")
        return value
    try:
        return in_range(what, value, kind, label)
    except PVHostingError as exc:
        usual = _USUAL.get(dimension)
        if not (bare and usual and _within(value * 10.0 ** _unit_power(usual, dimension), kind)):
            raise
        n = text.strip()              # a bare number that was meant in the usual unit
        raise PVHostingError(f"{exc} (a number without a unit is in {DIMENSIONS[dimension][0]}:"
                             f" for {n} {usual} write {n}{usual})") from None


def _within(value: float, kind: str) -> bool:
    try:
        in_range("", value, kind)
    except PVHostingError:
        return False
    return True


def parse_quantities(text: str, dimension: str, what: str, kind: str | None = None) -> list:
    """``"5MVA,20MVA"`` -> ``[5e6, 2e7]``: comma-separated values of one dimension
    (:func:`parse_quantity` each); an empty list is refused."""
    items = [t for t in str(text).split(",")]
    if not any(t.strip() for t in items):
        raise PVHostingError(f"{what} is empty; {_expected(dimension)}")
    return [parse_quantity(t, dimension, what, kind, label=f"{what} {t.strip()!r}")
            for t in items]


def parse_delay(text: str, what: str = "delay") -> float:
    """``"75us"`` -> 7.5e-05 [s] (``"75e-6"`` too: a bare number is in seconds), at most
    10 ms; ``what`` names the option in errors (e.g. ``"--add delay"``)."""
    return parse_quantity(text, "time", what, "delay", label=f"{what} {text.strip()!r}")
