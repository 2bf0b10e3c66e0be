"""Calibrate one effective grid impedance on Table II only.

The paper computed its tables with some effective grid impedance that its
Table V does not give directly. We fit one grid inductance (and, when asked,
a resistance) to the six Table II boundaries with a non-zero delay, in
absolute counts (the printed integers are all rounded to about one
inverter), and then use that single grid, unchanged, to predict Tables III
and IV: an out-of-sample check. The Td = 0 row is excluded because no
delay model gives any instability at Td = 0 (see the report).

Cost: Table II has no base plant, and on a lossless grid its boundaries scale
exactly as ``1/L`` (:func:`_scaled_costs`), so the coarse scan of the
inductance (and the bracketed search of the sampled model) needs one solve
instead of one per trial; the bracketed Nyquist search (about ten trials)
and the resistance search solve the problems of each trial in one batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from criteria import critical_counts
from criteria.batch import BoundaryProblem, solve_boundaries
from criteria.dq import has_pll
from criteria.population import COUNT_MAX, N_MAX_DEFAULT
from criteria.roots import bounded_minimum
from impedance import Grid
from impedance.errors import PVHostingError

from .minimize import nelder_mead

__all__ = ["Calibration", "calibrate_grid", "boundary_pair"]


@dataclass(frozen=True)
class Calibration:
    """An effective grid fitted to Table II.

    Attributes
    ----------
    grid : Grid
        The fitted grid.
    fit_R : bool
        Whether the resistance was fitted (else held at 0).
    rms_error : float
        Root-mean-square difference from the paper's boundaries [inverters].
    residuals : tuple of float
        ``ours - paper`` for each fitted boundary [inverters].
    problems : tuple of str
        Labels of the fitted problems.
    method, delay : str
    """
    grid: Grid
    fit_R: bool
    rms_error: float
    residuals: tuple
    problems: tuple
    method: str
    delay: str


def boundary_pair(problem, grid, method="nyquist", delay="exact", **options):
    """The first two critical counts of a problem (NaN where there are fewer)."""
    b = critical_counts(problem.base, problem.added, grid, method=method, delay=delay, **options)
    return _pair(b.counts), b


def _pair(counts, scale=1.0, n_max=N_MAX_DEFAULT):
    """The first two of ``counts * scale`` up to ``n_max`` (NaN where there are fewer)."""
    c = [x * scale for x in counts if x * scale <= n_max] + [np.nan, np.nan]
    return np.array(c[:2])


def _solve(problems, grids, method, delay, options, n_max=N_MAX_DEFAULT):
    """Boundaries of every problem on every grid, ``[grid][problem]``: Nyquist as one
    batch of all of them (:func:`criteria.batch.solve_boundaries`, which judges many
    problems at once), other methods one :func:`criteria.critical_counts` each."""
    P = len(problems)
    if method == "nyquist" and not options and \
            not has_pll([c for p in problems for c in ((p.added, 1.0),) + tuple(p.base)]):
        batch = solve_boundaries([BoundaryProblem(p.base, p.added, g, None, n_max)
                                  for g in grids for p in problems], delay=delay)
        flat = [batch.boundaries(i) for i in range(len(batch))]
    else:
        flat = [critical_counts(p.base, p.added, g, method=method, delay=delay, n_max=n_max,
                                **options) for g in grids for p in problems]
    return [flat[k * P:(k + 1) * P] for k in range(len(grids))]


def _residuals_of(problems, pairs):
    out = []
    for p, pair in zip(problems, pairs):
        pair = np.where(np.isnan(pair), 1e4, pair)       # a missing boundary is a large miss
        out += [pair[0] - p.paper_lower, pair[1] - p.paper_upper]
    return np.array(out)


def _residuals(problems, grid, method, delay, options):
    b = _solve(problems, [grid], method, delay, options)[0]
    return _residuals_of(problems, [_pair(x.counts) for x in b])


def _scaled_costs(problems, L_ref, L_max, method, delay, options):
    """``cost(log L)`` on lossless grids ``L <= L_max`` from one solve at ``L_ref``, or None.

    With no base class and no PLL, the loop (continuous or sampled) depends on the
    added count ``N`` and a lossless grid ``L`` only through ``N L``: the bus voltage
    is ``N L/L2'`` times the capacitor voltage over ``1 + N L/L2'`` (``L2' = L2 + LT``),
    and eq. 15 is ``q = -1/(Y_pv j w L)``. So the boundaries at ``L`` are those at
    ``L_ref`` times ``L_ref/L``, the crossing frequencies unchanged. Not so for a
    class unstable alone (its limit of one inverter does not scale): then None.
    """
    if any(p.base or has_pll([(p.added, 1.0)]) for p in problems):
        return None
    n_top = min(N_MAX_DEFAULT * L_max / L_ref, COUNT_MAX)
    ref = _solve(problems, [Grid(L=L_ref)], method, delay, options, n_max=n_top)[0]
    if any(b.unstable_alone or np.isfinite(b.unstable_above) for b in ref):
        return None

    def cost(logL):
        scale = L_ref / float(np.exp(logL))
        r = _residuals_of(problems, [_pair(b.counts, scale) for b in ref])
        return float(np.sum(r**2))
    return cost


def calibrate_grid(problems, fit_R: bool = False, method: str = "nyquist", delay: str = "exact",
                   L_range=(1e-6, 1e-3), start: Calibration | None = None,
                   **options) -> Calibration:
    """Fit the grid inductance (and optionally resistance) to ``problems``.

    Parameters
    ----------
    problems : sequence of studies.problems.Problem
        Table II rows with Td > 0.
    fit_R : bool, default False
        Also fit a non-negative resistance.
    L_range : (float, float)
        Search range of the inductance [H].
    method, delay : str
        The criterion the boundaries are computed with.
    start : Calibration, optional
        An inductance-only fit of the same problems, method and delay: with
        ``fit_R`` the search starts from it instead of fitting L again.
    **options
        Passed to :func:`criteria.critical_counts` (``Ts`` for ``"sampled"``).
    """
    if not problems:
        raise PVHostingError("calibrate_grid needs at least one problem")
    labels = tuple(p.label for p in problems)
    lo, hi = np.log(L_range[0]), np.log(L_range[1])

    def cost_L(logL, R=0.0):
        r = _residuals(problems, Grid(L=float(np.exp(logL)), R=R), method, delay, options)
        return float(np.sum(r**2))

    if start is not None and fit_R and not start.fit_R and start.problems == labels \
            and (start.method, start.delay) == (method, delay):
        x_L = float(np.log(start.grid.L))
    else:
        # coarse scan first: the cost is not convex far from the optimum; all 41 grids at
        # once (one solve, scaled, or one batch)
        grid_logs = np.linspace(lo, hi, 41)
        coarse = _scaled_costs(problems, L_range[1], L_range[1], method, delay, options)
        if coarse is not None:
            costs = [coarse(x) for x in grid_logs]
        else:
            sols = _solve(problems, [Grid(L=float(np.exp(x))) for x in grid_logs], method,
                          delay, options)
            costs = [float(np.sum(_residuals_of(problems, [_pair(b.counts) for b in s])**2))
                     for s in sols]
        first = grid_logs[int(np.argmin(costs))]
        step = grid_logs[1] - grid_logs[0]
        # the bracket: Nyquist trial by trial, one problem at a time (a few milliseconds
        # each), so that the fitted grid every later stage uses is the same to the last
        # bit; other methods from one solve near its middle where the boundaries scale
        fine = None if method == "nyquist" else _scaled_costs(
            problems, float(np.exp(first)), float(np.exp(first + step)), method, delay, options)
        if fine is None:
            def fine(logL):
                g = Grid(L=float(np.exp(logL)))
                pairs = [boundary_pair(p, g, method, delay, **options)[0] for p in problems]
                return float(np.sum(_residuals_of(problems, pairs)**2))
        x_L = bounded_minimum(fine, first - step, first + step, xatol=1e-7)
    grid = Grid(L=float(np.exp(x_L)))
    if fit_R:
        scale = 2 * np.pi * 50 * grid.L              # R in units of the 50 Hz reactance

        def cost(x):
            return cost_L(x[0], R=abs(x[1]) * scale)
        # tolerances well below the 4 digits the report prints of L and R
        x = nelder_mead(cost, [[x_L, 0.0], [x_L + 0.01, 0.0], [x_L, 0.01]], xatol=1e-5,
                        fatol=1e-6)
        grid = Grid(L=float(np.exp(x[0])), R=float(abs(x[1]) * scale))
    r = _residuals(problems, grid, method, delay, options)
    return Calibration(grid=grid, fit_R=fit_R, rms_error=float(np.sqrt(np.mean(r**2))),
                       residuals=tuple(float(x) for x in r), problems=labels,
                       method=method, delay=delay)
