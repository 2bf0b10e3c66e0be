"""Populations written as text: ``67.5us:8`` (delay, whole count),
``"67.5us:2;75us:6"``; and classes, scan bands and counts of inverters as a report
states them."""

from __future__ import annotations

import math
import re

from impedance import Inverter
from impedance.errors import PVHostingError

from .quantities import in_range, parse_delay

__all__ = ["parse_count", "parse_class", "parse_population", "format_population",
           "describe_class", "band_text", "count_text"]


def parse_count(text: str, spec: str, option: str | None = None) -> float:
    """The whole count ``text`` of the spec ``spec`` [inverters]; errors name ``spec``
    and the ``option`` it came from."""
    where = f"{option}: count in {spec!r}" if option else f"count in {spec!r}"
    try:
        n = float(text)
    except ValueError:
        raise PVHostingError(f"{where} is not a number; write DELAY:COUNT, "
                             "e.g. 67.5us:8") from None
    if not n >= 0 or math.isinf(n):
        raise PVHostingError(f"{where} must be a non-negative number")
    in_range("count", n, "count", where)
    if n != int(n):
        raise PVHostingError(f"{where} must be a whole number of inverters")
    return n


def parse_class(text: str, inverter: Inverter, count_required: bool = True,
                option: str | None = None):
    """``"67.5us:8"`` -> ``(inverter.with_delay(67.5e-6), 8.0)``; ``"75us"`` -> the Inverter.

    The delay is a time (:func:`studies.quantities.parse_delay`: ``75us``, or ``75e-6``
    in seconds); errors name ``option`` (e.g. ``"--add"``) when given."""
    what = f"{option} delay" if option else "delay"
    if ":" in text:
        delay, _, count = text.partition(":")
        n = parse_count(count, text, option)
        return inverter.with_delay(parse_delay(delay, what)), n
    if count_required:
        where = f"{option}: class" if option else "class"
        raise PVHostingError(f"{where} {text!r} lacks a count; write DELAY:COUNT, e.g. 67.5us:8")
    return inverter.with_delay(parse_delay(text, what))


def parse_population(text: str, inverter: Inverter, option: str | None = None):
    """``"67.5us:2;75us:6"`` (or comma separated) -> list of (Inverter, count)."""
    items = [t for t in re.split(r"[;,]", text) if t.strip()]
    return [parse_class(t.strip(), inverter, option=option) for t in items]


def format_population(population) -> str:
    """The inverse of :func:`parse_population` (delays in us)."""
    return ";".join(f"{inv.Td * 1e6:g}us:{n:g}" for inv, n in population)


def describe_class(c) -> str:
    """``"75 us"`` for a model inverter, ``"scan 1..9990 Hz"`` for a Scan."""
    if isinstance(c, Inverter):
        return f"{c.Td * 1e6:g} us"
    lo, hi = c.band
    return f"scan ({c.frame}, {lo:.4g}..{hi:.4g} Hz)"


def band_text(band) -> str:
    """``"scan band 1..2e+04 Hz"``: the words every figure and summary use for a scan's
    band ``(f_min, f_max)`` [Hz]."""
    return f"scan band {band[0]:.6g}..{band[1]:.6g} Hz"


def count_text(count, n_max, unit: str = "") -> str:
    """A hosting count as text: ``"19"``, or ``"at least 2000, the search limit"``
    when it is the search limit ``n_max`` (no boundary was found up to it, so it is a
    lower bound, never a capacity). ``unit`` follows the number (e.g. ``" MW"``)."""
    if count >= math.floor(n_max + 1e-9):
        return f"at least {count:g}{unit}, the search limit"
    return f"{count:g}{unit}"
