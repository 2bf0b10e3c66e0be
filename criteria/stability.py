"""One entry point for a verdict: ``is_stable(population, grid, method, delay)``."""

from __future__ import annotations

from impedance import Grid, Inverter
from impedance.delay import check_delay_model

from .methods import method_entry
from .options import check_options
from .results import Verdict
from .population import (Feeders, GridLike, Population, check_feeders, check_grid,
                         check_population, has_pll)
from impedance.errors import PVHostingError

__all__ = ["is_stable"]


def is_stable(population: Population, grid: GridLike, method: str = "nyquist",
              delay: str = "exact", feeders: Feeders = None, **options) -> Verdict:
    """Judge the stability of a population of inverters on a common bus.

    Parameters
    ----------
    population : sequence of (Inverter or Port, count)
        Counts >= 0, not all zero. A class may be any admittance port, e.g. an
        :class:`impedance.Scan` (``method="nyquist"`` only).
    grid : Grid, Network or impedance Port
        E.g. an :class:`impedance.Network` or a Scan of kind impedance
        (``method="nyquist"`` only for anything but a Grid).
    method : {"nyquist", "poles", "sampled"}, default "nyquist"
        Impedance-ratio Nyquist (any delay model), closed-loop poles (Pade
        delay models) or the exact sampled-data transition matrix.
    delay : str, default "exact"
        Delay model; see :data:`impedance.delay.DELAY_MODELS`.
    feeders : sequence of (Grid or None), optional
        One per class of ``population``, in its order: a series ``R + s L``
        between the class and the bus, shared by that class's inverters
        (:mod:`criteria.nyquist`). ``"nyquist"`` and ``"poles"`` represent
        them; ``"sampled"`` refuses them.
    **options
        Passed to the method; one it does not take is a ``TypeError``
        (:mod:`criteria.options`). (A class with a PLL, ``Inverter.pll``, is judged
        in the dq frame at its operating point by :mod:`criteria.dq`, which
        takes ``u_grid_rms`` [V] and ``f1`` [Hz]): ``frequency`` [Hz] for ``"nyquist"``, ``Ts`` [s]
        for ``"sampled"``.

    Returns
    -------
    verdict
        ``NyquistVerdict``, ``PoleVerdict`` or ``SampledVerdict``; each has
        ``.stable`` and the evidence behind it.
    """
    entry = method_entry(method)
    check_options("is_stable", method, options, population)
    check_delay_model(delay)
    pop = check_population(population, ports=True)
    if has_pll(pop):                            # dq classes, operating point first
        fd = check_feeders(feeders, len(pop))
        return entry.check_dq()(pop, grid, delay=delay, feeders=fd, **options)
    check_grid(grid, ports=True)
    fd = check_feeders(feeders, len(pop))
    if entry.models_only:
        models = [type(c).__name__ for c, _ in pop if not isinstance(c, Inverter)]
        if models or not isinstance(grid, Grid):
            what = (f"classes {', '.join(models)}" if models else "") + \
                (" and " if models and not isinstance(grid, Grid) else "") + \
                ("" if isinstance(grid, Grid) else f"grid {type(grid).__name__}")
            raise PVHostingError(f"method {method!r} needs model inverters (Inverter) on a Grid "
                                 f"(R + sL); got {what}: use method='nyquist' for scans and "
                                 "networks")
        pop = check_population(pop)
        entry.check_feeders(fd)
        if entry.delays == "exact":
            entry.check_delay(delay)
            return entry.verdict(pop, grid, **options)
    return entry.verdict(pop, grid, delay=delay, feeders=fd, **options)
