"""The smallest count of a candidate class that makes a plant stable.

A planner's question: a grid-following plant (``base``) is unstable on its grid;
how many units of a ``candidate`` class (grid-forming units, say) make it stable?
:func:`minimum_count` answers it from the stable integer ranges of the candidate's
count (:func:`criteria.stable_counts`, so from the one boundary search of
:func:`criteria.critical_counts`), and checks the answer with two independent
verdicts of :func:`criteria.is_stable`, one count below and at the answer.

What it does not decide is said, never guessed: counts the data do not decide
(a scan), counts whose power flow does not exist (they are never stable) and a
candidate class that is itself unstable alone (beyond one unit its differential
modes are unstable) end the search with ``count = None`` and the reason.
"""

from __future__ import annotations

import math

import numpy as np

from .boundaries import stable_counts
from .population import ClassLike, Feeders, GridLike, N_MAX_DEFAULT, Population, check_population
from .results import MinimumCount
from .stability import is_stable
from impedance.errors import PVHostingError

__all__ = ["minimum_count"]


def minimum_count(base: Population, candidate: ClassLike, grid: GridLike,
                  method: str = "nyquist", delay: str = "exact", n_max: float = N_MAX_DEFAULT,
                  feeders: Feeders = None, **options) -> MinimumCount:
    """Smallest whole count of ``candidate`` that makes ``base`` stable (module docstring).

    Parameters
    ----------
    base : sequence of (Inverter or Port, count)
        The plant to stabilise; at least one class with a positive count.
    candidate : Inverter or Port
        The class added, e.g. ``inverter.with_gfm("vsm")``.
    grid : Grid, Network or impedance Port
    method, delay, n_max, feeders, **options
        As :func:`criteria.critical_counts` (``feeders``: the base classes, then
        the candidate); ``n_max`` [inverters] is the largest count tried.

    Returns
    -------
    MinimumCount
        ``count`` (0 when the base is already stable), the boundary crossed, its
        frequency and channel, the verdicts either side, or ``count = None`` with
        the reason.
    """
    pop = check_population(base, name="base", ports=True)
    if not any(n > 0 for _, n in pop):
        raise PVHostingError("base must hold at least one class with a positive count: "
                             "there is nothing to stabilise")
    sr = stable_counts(base, candidate, grid, method=method, delay=delay, n_max=n_max,
                       feeders=feeders, **options)
    b = sr.boundaries
    top = float(min(b.n_max, b.unstable_above, b.feasible_up_to))
    undecided = tuple(sr.undecided)
    common = dict(boundaries=b, top=top, undecided=undecided)

    def verdict(n):
        if n == 0:
            fd = None if feeders is None else list(feeders)[:-1]
            return bool(is_stable(list(base), grid, method, delay, fd, **options).stable)
        return bool(is_stable(list(base) + [(candidate, n)], grid, method, delay, feeders,
                              **options).stable)

    firsts = [lo for lo, _ in sr.ranges]
    if not firsts:
        return MinimumCount(count=None, reason=_none_reason(b, top, undecided), **common)
    n = int(min(firsts))
    if n == 0:
        return MinimumCount(count=0, reason="the base is stable without the candidate class",
                            stable_at=verdict(0), **common)
    below = [c for c in b.counts if c < n]
    k = len(below) - 1
    boundary = float(below[-1]) if below else float("nan")
    freq = float(b.frequencies[k]) if below else float("nan")
    chan = b.channels[k] if below and b.channels else ""
    early = [r for r in undecided if r[0] < n]
    decided = not early
    reason = (f"stable from {n} units of the candidate: its count crosses the boundary "
              f"N = {boundary:.4g}" + (f" (mode at {freq:.4g} Hz" + (f" dq, {chan}" if chan else "")
                                       + ")" if math.isfinite(freq) else ""))
    if not decided:
        reason += ("; counts " + ", ".join(f"{a}-{c}" if a != c else f"{a}" for a, c in early)
                   + " are undecided, so a smaller count may be stable too")
    return MinimumCount(count=n, reason=reason, boundary=boundary, frequency=freq, channel=chan,
                        stable_below=verdict(n - 1), stable_at=verdict(n), decided=decided,
                        **common)


def _none_reason(b, top: float, undecided) -> str:
    """Why no count up to the search top is stable."""
    if undecided:
        return ("no count is shown stable: counts " + ", ".join(
            f"{a}-{c}" for a, c in undecided) + " are undecided")
    if any(a.role == "base" for a in b.unstable_alone) and b.unstable_above == 0:
        return "a base class is unstable alone: no count of the candidate can stabilise it"
    if b.feasible_up_to == 0:
        return "the base has no power flow even without the candidate class (infeasible set-points)"
    if np.isfinite(b.feasible_up_to) and b.feasible_up_to <= b.n_max:
        return (f"no count up to the power-flow limit N = {b.feasible_up_to:.4g} is stable "
                "(above it the set-points cannot be supplied)")
    if b.unstable_above < b.n_max:
        return (f"the candidate class is unstable alone: no count up to {b.unstable_above:g} "
                "(where its differential modes become unstable) is stable")
    return f"no count up to n_max = {b.n_max:g} is stable"
