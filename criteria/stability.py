"""One entry point for a verdict: ``is_stable(population, grid, method, delay)``."""

from __future__ import annotations

from impedance import Grid, check_delay_model

from .boundaries import check_method
from .nyquist import nyquist_verdict
from .population import check_feeders, check_population

__all__ = ["is_stable"]


def is_stable(population, grid: Grid, method: str = "nyquist", delay: str = "exact",
              feeders=None, **options):
    """Judge the stability of a population of inverters on a common bus.

    Parameters
    ----------
    population : sequence of (Inverter, count)
        Counts >= 0, not all zero.
    grid : Grid
    method : {"nyquist", "poles", "sampled"}, default "nyquist"
        Impedance-ratio Nyquist (any delay model), closed-loop poles (Pade
        delay models) or the exact sampled-data transition matrix.
    delay : str, default "exact"
        Delay model; see :data:`impedance.DELAY_MODELS`.
    feeders : sequence of (Grid or None), optional
        One per class of ``population``, in its order: a series ``R + s L``
        between the class and the bus, shared by that class's inverters
        (:mod:`criteria.nyquist`). Only ``"nyquist"`` can represent them.
    **options
        Passed to the method: ``frequency`` [Hz] for ``"nyquist"``, ``Ts`` [s]
        for ``"sampled"``.

    Returns
    -------
    verdict
        ``NyquistVerdict``, ``PoleVerdict`` or ``SampledVerdict``; each has
        ``.stable`` and the evidence behind it.
    """
    check_method(method)
    check_delay_model(delay)
    pop = check_population(population)
    if not isinstance(grid, Grid):
        raise ValueError(f"grid must be a Grid, got {type(grid).__name__}")
    fd = check_feeders(feeders, len(pop))
    if method == "nyquist":
        return nyquist_verdict(pop, grid, delay=delay, feeders=fd, **options)
    if fd is not None:
        raise ValueError(f"method {method!r} cannot represent class feeders (its model has the "
                         "classes on one bus); use method='nyquist' for feeders")
    if method == "poles":
        from .poles import pole_verdict
        return pole_verdict(pop, grid, delay=delay, **options)
    if delay != "exact":
        raise ValueError(f"method 'sampled' represents the delay exactly; delay must be 'exact', "
                         f"got {delay!r}")
    from .sampled import sampled_verdict
    return sampled_verdict(pop, grid, **options)
