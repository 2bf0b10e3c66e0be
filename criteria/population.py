"""Populations: inverter classes with their counts on one common bus.

A population is a sequence of ``(Inverter, count)`` pairs (eqs. 10, 14, 15);
identical inverters of a class move together, so a class enters the models
as ``count * Y_pv``. Counts are non-negative and may be non-integer (the
boundary search treats the count as a continuous parameter).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from impedance import Inverter

__all__ = ["Population", "check_population", "check_count"]

Population = Sequence[tuple[Inverter, float]]


def check_count(name: str, value) -> float:
    """Return ``value`` as float, or raise ``ValueError`` unless finite and >= 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a non-negative number of inverters, got {value!r}") from None
    if not math.isfinite(v) or v < 0:
        raise ValueError(f"{name} must be a non-negative finite number of inverters, got {value!r}")
    return v


def check_population(population, allow_empty: bool = False, name: str = "population"
                     ) -> tuple[tuple[Inverter, float], ...]:
    """Validate a population and return it as a tuple of ``(Inverter, float)``.

    Classes with count 0 are kept (they change nothing). ``allow_empty``
    permits an empty sequence or one whose counts are all zero.
    """
    if isinstance(population, (str, bytes)) or not isinstance(population, Sequence):
        raise ValueError(f"{name} must be a sequence of (Inverter, count) pairs, "
                         f"got {type(population).__name__}")
    out = []
    for i, item in enumerate(population):
        if not (isinstance(item, Sequence) and len(item) == 2):
            raise ValueError(f"{name}[{i}] must be an (Inverter, count) pair, got {item!r}")
        inv, count = item
        if not isinstance(inv, Inverter):
            raise ValueError(f"{name}[{i}][0] must be an Inverter, got {type(inv).__name__}")
        out.append((inv, check_count(f"{name}[{i}] count", count)))
    if not allow_empty and sum(c for _, c in out) == 0:
        raise ValueError(f"{name} is empty: at least one class needs a positive count")
    return tuple(out)
