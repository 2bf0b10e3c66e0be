"""The grid calibration: its shortcut (boundaries scale as 1/L without a base) against
solves at each inductance."""

import dataclasses

import numpy as np
import pytest

from impedance import Grid, Inverter
from studies.calibration import _residuals, _scaled_costs, calibrate_grid
from studies.problems import paper_problems


@pytest.fixture(scope="module")
def table2():
    return [p for p in paper_problems(Inverter.paper()) if p.table == "II" and p.added.Td > 0]


@pytest.mark.parametrize("method, options, tol", [("nyquist", {}, 1e-8),
                                                  ("sampled", {"Ts": 5e-5}, 2e-2)])
def test_scaled_cost_equals_solves_at_each_inductance(table2, method, options, tol):
    L_ref = 38e-6
    cost = _scaled_costs(table2, L_ref, 60e-6, method, "exact", options)
    for L in (20e-6, 38e-6, 60e-6):
        direct = float(np.sum(_residuals(table2, Grid(L=L), method, "exact", options) ** 2))
        assert cost(np.log(L)) == pytest.approx(direct, rel=tol, abs=tol)


def test_no_shortcut_with_a_base(table2):
    p = dataclasses.replace(table2[0], base=((table2[1].added, 10.0),))
    assert _scaled_costs([p], 38e-6, 60e-6, "nyquist", "exact", {}) is None


def test_fit_matches_a_plain_search(table2):
    """The fitted inductance minimizes the cost of solves at each inductance."""
    cal = calibrate_grid(table2)
    x = np.log(cal.grid.L)

    def cost(logL):
        return float(np.sum(_residuals(table2, Grid(L=float(np.exp(logL))), "nyquist", "exact",
                                       {}) ** 2))
    assert cost(x) <= min(cost(x - 1e-4), cost(x + 1e-4))
    assert cal.rms_error == pytest.approx(np.sqrt(cost(x) / 6), rel=1e-12)
