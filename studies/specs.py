"""The command line's input specs and their accepted ranges.

Populations: ``67.5us:8`` (delay with unit, whole count), ``"67.5us:2;75us:6"``;
feeders: ``75us=5uH`` or ``75us=5uH,1mOhm``. Every value is checked against
the ranges below before anything is computed, so that an absurd request fails
in milliseconds instead of allocating without bound.
"""

from __future__ import annotations

import math
import re
import sys
from decimal import Decimal

from impedance import Grid, Inverter
from impedance.checks import COUNT_MAX, F_S_MAX, INDUCTANCE_MAX, RESISTANCE_MAX, TD_MAX
from impedance.errors import PVHostingError

__all__ = ["parse_delay", "parse_class", "parse_population", "format_population",
           "parse_feeders", "feeders_for", "in_range", "strict_json", "LIMITS", "read_scan_file",
           "parse_scan_class", "describe_class", "search_limit", "count_text"]

#: Accepted ranges of the command line's values: name -> (low, high, unit,
#: low is inclusive). The library checks its own ranges as well.
#: Exit status of a command whose answer is undecided for some counts (the data do not
#: decide them); 0 is a decided answer, 2 bad input, 130 an interrupt.
UNDECIDED_STATUS = 3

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
_NUM = r"[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?"
_DELAY = re.compile(rf"^\s*({_NUM})\s*(us|ms|s)\s*$")
_L_UNITS = {"H": 0, "mH": -3, "uH": -6, "nH": -9}
_R_UNITS = {"Ohm": 0, "mOhm": -3, "uOhm": -6}


def _scaled(number: str, power: int) -> float:
    return float(Decimal(number).scaleb(power))
_L = re.compile(rf"^\s*({_NUM})\s*(H|mH|uH|nH)\s*$")
_R = re.compile(rf"^\s*({_NUM})\s*(Ohm|mOhm|uOhm)\s*$", re.IGNORECASE)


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


def search_limit(value) -> float:
    """``--n-max``: ``value`` checked against ``LIMITS["n_max"]``, or the library's
    search limit :data:`criteria.population.N_MAX_DEFAULT` when not given (None)."""
    if value is None:
        from criteria.population import N_MAX_DEFAULT
        return N_MAX_DEFAULT
    return in_range("--n-max", value, "n_max")


def parse_delay(text: str) -> float:
    """``"75us"`` -> 7.5e-05 [s]. Units: us, ms, s (required); at most 10 ms."""
    m = _DELAY.match(text)
    if not m:
        raise PVHostingError(f"delay {text!r} not understood; write it with a unit, e.g. 75us")
    return in_range("delay", _scaled(m.group(1), _UNITS[m.group(2)]), "delay",
                    f"delay {text.strip()!r}")


def _count(text: str, spec: str) -> float:
    try:
        n = float(text)
    except ValueError:
        raise PVHostingError(f"count in {spec!r} is not a number; write DELAY:COUNT, "
                         "e.g. 67.5us:8") from None
    if not n >= 0 or math.isinf(n):
        raise PVHostingError(f"count in {spec!r} must be a non-negative number")
    in_range("count", n, "count", f"count in {spec!r}")
    if n != int(n):
        raise PVHostingError(f"count in {spec!r} must be a whole number of inverters")
    return n


def parse_class(text: str, inverter: Inverter, count_required: bool = True):
    """``"67.5us:8"`` -> ``(inverter.with_delay(67.5e-6), 8.0)``; ``"75us"`` -> the Inverter."""
    if ":" in text:
        delay, _, count = text.partition(":")
        n = _count(count, text)
        return inverter.with_delay(parse_delay(delay)), n
    if count_required:
        raise PVHostingError(f"class {text!r} lacks a count; write DELAY:COUNT, e.g. 67.5us:8")
    return inverter.with_delay(parse_delay(text))


def parse_population(text: str, inverter: Inverter):
    """``"67.5us:2;75us:6"`` (or comma separated) -> list of (Inverter, count)."""
    items = [t for t in re.split(r"[;,]", text) if t.strip()]
    return [parse_class(t.strip(), inverter) for t in items]


def format_population(population) -> str:
    """The inverse of :func:`parse_population` (delays in us)."""
    return ";".join(f"{inv.Td * 1e6:g}us:{n:g}" for inv, n in population)


def count_text(count, n_max, unit: str = "") -> str:
    """A hosting count as text: ``"19"``, or ``"at least 2000, the search limit"``
    when it is the search limit ``n_max`` (no boundary was found up to it, so it is a
    lower bound, never a capacity). ``unit`` follows the number (e.g. ``" MW"``)."""
    if count >= math.floor(n_max + 1e-9):
        return f"at least {count:g}{unit}, the search limit"
    return f"{count:g}{unit}"


def parse_feeders(specs) -> dict:
    """``["75us=5uH", "82.5us=2uH,1mOhm"]`` -> ``{Td [s]: Grid(L, R)}``."""
    out = {}
    for spec in specs or ():
        delay, eq, rest = spec.partition("=")
        parts = rest.split(",")
        if not eq or not 1 <= len(parts) <= 2:
            raise PVHostingError(f"feeder {spec!r} not understood; write DELAY=L[,R], e.g. 75us=5uH "
                             "or 75us=5uH,1mOhm")
        m = _L.match(parts[0])
        if not m:
            raise PVHostingError(f"feeder {spec!r}: inductance {parts[0]!r} needs a unit H, mH, uH "
                             "or nH, e.g. 5uH")
        L = in_range("L", _scaled(m.group(1), _L_UNITS[m.group(2)]), "inductance",
                     f"feeder {spec!r} inductance [H]")
        R = 0.0
        if len(parts) == 2:
            m = _R.match(parts[1])
            if not m:
                raise PVHostingError(f"feeder {spec!r}: resistance {parts[1]!r} needs a unit Ohm, "
                                 "mOhm or uOhm, e.g. 1mOhm")
            unit = {u.lower(): u for u in _R_UNITS}[m.group(2).lower()]
            R = in_range("R", _scaled(m.group(1), _R_UNITS[unit]), "resistance",
                         f"feeder {spec!r} resistance [Ohm]")
        Td = parse_delay(delay)
        if Td in out:
            raise PVHostingError(f"feeder for {delay.strip()} given twice")
        out[Td] = Grid(L=L, R=R)
    return out


def feeders_for(feeders: dict, classes) -> list | None:
    """One feeder (Grid or None) per class of ``classes`` (Inverters, in
    population order), from :func:`parse_feeders`; None if there are none."""
    if not feeders:
        return None
    known = {inv.Td for inv in classes}
    unknown = [Td for Td in feeders if Td not in known]
    if unknown:
        raise PVHostingError(f"--feeder {unknown[0] * 1e6:g}us names no class; the classes are "
                         + ", ".join(f"{Td * 1e6:g}us" for Td in sorted(known)))
    return [feeders.get(inv.Td) for inv in classes]


def strict_json(obj, notes: list, path: str = ""):
    """``obj`` with every NaN/inf float replaced by None (JSON null); for each,
    a line "PATH: null (was nan)" is appended to ``notes`` unless a note on
    PATH is there already."""
    if isinstance(obj, dict):
        return {k: strict_json(v, notes, f"{path}.{k}" if path else str(k)) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json(v, notes, path) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        if not any(n.startswith(path + ":") for n in notes):
            notes.append(f"{path}: null where the value is not a finite number ({obj!r})")
        return None
    return obj


def read_scan_file(path: str, kind: str, option: str):
    """The :class:`impedance.Scan` in ``path`` (CSV or netCDF); a file that states no
    kind is read as ``kind``. Errors name the option and the file.

    A grid (``kind="impedance"``) that is an admittance, or that is not passive
    somewhere in its band, is read as it is (an active grid is legitimate) with a
    one-line note on stderr: it may be an inverter's scan given as the grid."""
    from impedance import read_scan
    try:
        try:
            scan = read_scan(path)
        except ValueError as exc:
            if "kind not given" not in str(exc):
                raise
            scan = read_scan(path, kind=kind)
    except (ValueError, OSError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise PVHostingError(f"{option} {path}: {msg}") from None
    if kind == "impedance":
        bands = scan.non_passive_bands()
        notes = []
        if scan.kind != "impedance":
            notes.append(f"is an {scan.kind}")
        if bands:
            where = ", ".join(f"{lo:.4g}..{hi:.4g} Hz" for lo, hi in bands[:3])
            more = f" (and {len(bands) - 3} more)" if len(bands) > 3 else ""
            notes.append(f"is not passive at {where}{more}")
        if notes:
            print(f"note: {option} {path} {' and '.join(notes)}: is it an inverter's scan? "
                  "(read as given)", file=sys.stderr)
    return scan


def parse_scan_class(text: str, option: str = "--base-scan"):
    """``"FILE:COUNT"`` -> ``(Scan, count)`` (an admittance unless the file says otherwise)."""
    path, sep, count = text.rpartition(":")
    if not sep or not path:
        raise PVHostingError(f"{option} {text!r} lacks a count; write FILE:COUNT, e.g. inverter.csv:20")
    n = _count(count, text)
    return read_scan_file(path, "admittance", option), n


def describe_class(c) -> str:
    """``"75 us"`` for a model inverter, ``"scan 1..9990 Hz"`` for a Scan."""
    if isinstance(c, Inverter):
        return f"{c.Td * 1e6:g} us"
    lo, hi = c.band
    return f"scan ({c.frame}, {lo:.4g}..{hi:.4g} Hz)"

