"""Populations: inverter classes with their counts on one common bus.

A population is a sequence of ``(Inverter, count)`` pairs (eqs. 10, 14, 15);
identical inverters of a class move together, so a class enters the models
as ``count * Y_pv``. Counts are non-negative and may be non-integer (the
boundary search treats the count as a continuous parameter).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

from impedance import Grid, Inverter
from impedance.checks import COUNT_MAX
from impedance.ports import InverterPort, Port, check_grid, is_port
from impedance.errors import PVHostingError

__all__ = ["Population", "check_population", "check_grid", "check_count", "check_feeders",
           "N_MAX_DEFAULT"]

Population = Sequence[tuple[Inverter, float]]

#: Default search limit of the boundary searches and hosting maps [inverters]: no
#: boundary found up to it means "at least N_MAX_DEFAULT", never a capacity of it.
#: What a population class may be: a model inverter or any admittance port (a Scan, ...).
ClassLike = Inverter | Port
#: What a grid may be: an R-L Grid, or any impedance port (a Network, a Scan, ...).
GridLike = Grid | Port
#: ``(class, count)`` pairs.
Population = Sequence[tuple[ClassLike, float]]
#: One R-L feeder (or None) per class, or None for none.
Feeders = Sequence[Grid | None] | None

N_MAX_DEFAULT = 2000.0


def check_count(name: str, value) -> float:
    """Return ``value`` as float, or raise ``ValueError`` unless it is a real number
    (int, float or a numpy number; not bool, not str) in ``[0, COUNT_MAX]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise PVHostingError(f"{name} must be a real number of inverters in [0, {COUNT_MAX:g}], "
                         f"got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and 0 <= v <= COUNT_MAX):
        raise PVHostingError(f"{name} must be a non-negative finite number of inverters, at most "
                         f"{COUNT_MAX:g} (accepted range [0, {COUNT_MAX:g}]), got {value!r}")
    return v


def check_feeders(feeders, n: int, name: str = "feeders"):
    """Validate per-class feeders: ``None``, or one ``Grid`` (or ``None``, no
    feeder) per class, in population order. Returns ``None`` when there is no
    feeder at all (every entry None or zero), else a tuple of ``Grid``.

    A class's feeder is one series ``R + s L`` between the class and the bus,
    shared by the class's inverters (it carries their summed current).
    """
    if feeders is None:
        return None
    if isinstance(feeders, (str, bytes, Grid)) or not isinstance(feeders, Sequence):
        raise PVHostingError(f"{name} must be a sequence of Grid or None, one per class, "
                         f"got {type(feeders).__name__}")
    if len(feeders) != n:
        raise PVHostingError(f"{name} must give one impedance per class ({n}), got {len(feeders)}")
    out = []
    for i, f in enumerate(feeders):
        if f is None:
            f = Grid(L=0.0)
        if not isinstance(f, Grid):
            raise PVHostingError(f"{name}[{i}] must be a Grid (R + sL) impedance or None, "
                             f"got {type(f).__name__}")
        out.append(f)
    return tuple(out) if any(f.L or f.R for f in out) else None


def check_population(population, allow_empty: bool = False, name: str = "population",
                     ports: bool = False) -> tuple[tuple[Inverter, float], ...]:
    """Validate a population and return it as a tuple of ``(class, float)`` pairs.

    The one population validator of the criteria. Classes with
    count 0 are kept (they change nothing); counts are checked by
    :func:`check_count`.

    Parameters
    ----------
    population : sequence of (class, count)
        The classes and their counts [-].
    allow_empty : bool, default False
        Permit an empty sequence or one whose counts are all zero.
    name : str, default "population"
        The parameter's name in error messages.
    ports : bool, default False
        ``False``: every class must be an :class:`Inverter` (the model methods
        ``poles`` and ``sampled``); ``True``: a class may also be any
        :class:`impedance.ports.Port` (e.g. a Scan), for the Nyquist criteria.
    """
    what = "(class, count)" if ports else "(Inverter, count)"
    if isinstance(population, (str, bytes)) or not isinstance(population, Sequence):
        raise PVHostingError(f"{name} must be a sequence of {what} pairs, "
                         f"got {type(population).__name__}")
    out = []
    for i, item in enumerate(population):
        if not (isinstance(item, Sequence) and len(item) == 2):
            article = "a" if ports else "an"
            raise PVHostingError(f"{name}[{i}] must be {article} {what} pair, got {item!r}")
        obj, count = item
        if ports and not (isinstance(obj, (Inverter, InverterPort)) or is_port(obj)):
            raise PVHostingError(f"{name}[{i}][0] must be an Inverter or a Port (e.g. a Scan), "
                             f"got {type(obj).__name__}")
        if not ports and not isinstance(obj, Inverter):
            raise PVHostingError(f"{name}[{i}][0] must be an Inverter, got {type(obj).__name__}")
        out.append((obj, check_count(f"{name}[{i}] count", count)))
    if not allow_empty and sum(c for _, c in out) == 0:
        raise PVHostingError(f"{name} is empty: at least one class needs a positive count")
    return tuple(out)


def has_pll(population) -> bool:
    """True when any class of ``(class, count)`` pairs is an Inverter that needs the dq
    model: one with a PLL, a dc-link loop, a PCC-voltage feed-forward or a
    grid-forming control (their
    admittance depends on the operating point or is not frame-symmetric)."""
    return any(isinstance(c, Inverter) and (c.pll is not None or c.dc_link is not None
                                            or c.feedforward is not None or c.gfm is not None)
               for c, _ in population)
