"""Calibrate one effective grid impedance on Table II only.

The paper computed its tables with some effective grid impedance that its
Table V does not give directly. We fit one grid inductance (and, when asked,
a resistance) to the six Table II boundaries with a non-zero delay, in
absolute counts (the printed integers are all rounded to about one
inverter), and then use that single grid, unchanged, to predict Tables III
and IV: an out-of-sample check. The Td = 0 row is excluded because no
delay model gives any instability at Td = 0 (see the report).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from criteria import critical_counts
from impedance import Grid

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
    c = list(b.counts) + [np.nan, np.nan]
    return np.array(c[:2]), b


def _residuals(problems, grid, method, delay, options):
    out = []
    for p in problems:
        pair, _ = boundary_pair(p, grid, method, delay, **options)
        pair = np.where(np.isnan(pair), 1e4, pair)       # a missing boundary is a large miss
        out += [pair[0] - p.paper_lower, pair[1] - p.paper_upper]
    return np.array(out)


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
        raise ValueError("calibrate_grid needs at least one problem")
    labels = tuple(p.label for p in problems)
    lo, hi = np.log(L_range[0]), np.log(L_range[1])

    def cost_L(logL, R=0.0):
        r = _residuals(problems, Grid(L=float(np.exp(logL)), R=R), method, delay, options)
        return float(np.sum(r**2))

    if start is not None and fit_R and not start.fit_R and start.problems == labels \
            and (start.method, start.delay) == (method, delay):
        x_L = float(np.log(start.grid.L))
    else:
        # coarse scan first: the cost is not convex far from the optimum
        grid_logs = np.linspace(lo, hi, 41)
        first = grid_logs[int(np.argmin([cost_L(x) for x in grid_logs]))]
        step = grid_logs[1] - grid_logs[0]
        x_L = minimize_scalar(cost_L, bounds=(first - step, first + step), method="bounded",
                              options={"xatol": 1e-7}).x
    grid = Grid(L=float(np.exp(x_L)))
    if fit_R:
        scale = 2 * np.pi * 50 * grid.L              # R in units of the 50 Hz reactance

        def cost(x):
            return cost_L(x[0], R=abs(x[1]) * scale)
        # tolerances well below the 4 digits the report prints of L and R
        r2 = minimize(cost, x0=[x_L, 0.0], method="Nelder-Mead",
                      options={"xatol": 1e-5, "fatol": 1e-6, "initial_simplex":
                               [[x_L, 0.0], [x_L + 0.01, 0.0], [x_L, 0.01]]})
        grid = Grid(L=float(np.exp(r2.x[0])), R=float(abs(r2.x[1]) * scale))
    r = _residuals(problems, grid, method, delay, options)
    return Calibration(grid=grid, fit_R=fit_R, rms_error=float(np.sqrt(np.mean(r**2))),
                       residuals=tuple(float(x) for x in r), problems=labels,
                       method=method, delay=delay)
