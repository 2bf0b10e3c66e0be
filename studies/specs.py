"""Parsing of the command line's population specs: ``67.5us:8``, ``75us``."""

from __future__ import annotations

import re

from impedance import Inverter

__all__ = ["parse_delay", "parse_class", "parse_population", "format_population"]

_UNITS = {"us": 1e-6, "ms": 1e-3, "s": 1.0}
_DELAY = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(us|ms|s)\s*$")


def parse_delay(text: str) -> float:
    """``"75us"`` -> 7.5e-05 [s]. Units: us, ms, s (required)."""
    m = _DELAY.match(text)
    if not m:
        raise ValueError(f"delay {text!r} not understood; write it with a unit, e.g. 75us")
    return float(m.group(1)) * _UNITS[m.group(2)]


def parse_class(text: str, inverter: Inverter, count_required: bool = True):
    """``"67.5us:8"`` -> ``(inverter.with_delay(67.5e-6), 8.0)``; ``"75us"`` -> the Inverter."""
    if ":" in text:
        delay, _, count = text.partition(":")
        try:
            n = float(count)
        except ValueError:
            raise ValueError(f"count in {text!r} is not a number; write DELAY:COUNT, e.g. 67.5us:8") from None
        if not n >= 0 or n != n or n == float("inf"):
            raise ValueError(f"count in {text!r} must be a non-negative number")
        return inverter.with_delay(parse_delay(delay)), n
    if count_required:
        raise ValueError(f"class {text!r} lacks a count; write DELAY:COUNT, e.g. 67.5us:8")
    return inverter.with_delay(parse_delay(text))


def parse_population(text: str, inverter: Inverter):
    """``"67.5us:2;75us:6"`` (or comma separated) -> list of (Inverter, count)."""
    items = [t for t in re.split(r"[;,]", text) if t.strip()]
    return [parse_class(t.strip(), inverter) for t in items]


def format_population(population) -> str:
    """The inverse of :func:`parse_population` (delays in us)."""
    return ";".join(f"{inv.Td * 1e6:g}us:{n:g}" for inv, n in population)
