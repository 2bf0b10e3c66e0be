"""Critical counts of classes with a PLL (issue 11): criteria.critical_counts dispatches
to criteria.dq.dq_critical_counts (verdicts at every whole count, bisection in N)."""

import numpy as np
import pytest

from criteria import critical_counts, stable_counts
from criteria.dq import dq_pole_verdict
from criteria.hosting import grid_from_ssc
from impedance import Grid, Inverter

US = 1e-6
GRID = Grid(L=38e-6, R=0.0)              # the calibrated grid (fit of Table II)
INV = Inverter.paper()


def _p_max(grid, e_rms=156.0):
    """Hand arithmetic: ``P_max = 3 E_rms^2 / (2 X)`` for R = 0, unity power factor [W]."""
    return 3 * e_rms ** 2 / (2 * 2 * np.pi * 50.0 * grid.L)


def test_paper_limit_table_ii_75us():
    """PLL -> 0 and P -> 0: the dq search gives Table II's boundaries at 75 us
    (reference circuit 708.756 upper, tests/criteria/test_pins.py; paper 2N < 20, 2N > 708)."""
    ref = critical_counts([], INV, GRID, n_max=720)
    b = critical_counts([], INV.replace(P=0.0).with_pll(1e-3), GRID, n_max=720)
    assert b.method == "nyquist (dq)" and len(b) == len(ref) == 2
    assert np.allclose(b.counts, ref.counts, atol=0.01)
    assert b[1] == pytest.approx(708.756, abs=0.01)
    assert b.stable_at_start and np.isinf(b.feasible_up_to)


def test_paper_limit_table_iii_case_i():
    """Table III case I (67.5 us: 8, add 75 us): reference circuit 18.068 and 699.744."""
    base = [(INV.with_delay(67.5 * US).replace(P=0.0).with_pll(1e-3), 8)]
    b = critical_counts(base, INV.replace(P=0.0).with_pll(1e-3), GRID, n_max=705)
    assert len(b) == 2
    assert b[0] == pytest.approx(18.068, abs=0.01) and b[1] == pytest.approx(699.744, abs=0.01)


def test_weak_grid_boundary_agrees_with_poles_and_names_its_mode():
    """8 MVA, PLL 50 Hz, 67.5 us: one boundary; the whole counts either side are
    judged the same way by the closed-loop poles (Pade-6, an independent model)."""
    g = grid_from_ssc(8e6)
    inv = INV.with_delay(67.5 * US).with_pll(50.0)
    b = critical_counts([], inv, g)
    assert len(b) == 1 and b.stable_at_start
    n = int(np.floor(b[0]))
    assert dq_pole_verdict([(inv, n)], g, "pade6").stable
    assert not dq_pole_verdict([(inv, n + 1)], g, "pade6").stable
    assert b.channels == ("q",)                      # the PLL's channel
    assert 250.0 < b.frequencies[0] < 400.0          # dq frame, not sub-synchronous
    bp = critical_counts([], inv, g, method="poles", delay="pade6")
    assert bp.counts == pytest.approx(b.counts, abs=0.01)


def test_feasibility_limit_is_reported_never_stable():
    """Calibrated grid, rated 500 kW, PLL 20 Hz: power flow ends at P_max / 500 kW
    = 6.116 inverters (hand arithmetic); no count above it is stable."""
    inv = INV.with_pll(20.0)
    b = critical_counts([], inv, GRID)
    assert b.feasible_up_to == pytest.approx(_p_max(GRID) / 500e3, rel=1e-5)
    assert "infeasible above N = 6.116" in b.note
    r = stable_counts([], inv, GRID)
    assert max(hi for _, hi in r.ranges) <= 6
    assert "infeasible above N = 6.116" in r.describe()
    for n in range(1, 7):
        inside = any(lo <= n <= hi for lo, hi in r.ranges)
        assert inside == dq_pole_verdict([(inv, n)], GRID, "pade6").stable


def test_stiff_grid_no_pll_boundary_below_feasibility():
    """A stiff grid (60 MVA) and a 5 Hz PLL: no boundary up to the power-flow limit."""
    b = critical_counts([], INV.with_pll(5.0), grid_from_ssc(60e6))
    assert len(b) == 0 and b.stable_at_start
    assert b.feasible_up_to == pytest.approx(_p_max(grid_from_ssc(60e6)) / 500e3, rel=1e-5)


def test_bad_methods():
    inv = INV.with_pll(20.0)
    with pytest.raises(ValueError, match="sampled"):
        critical_counts([], inv, GRID, method="sampled")
    with pytest.raises(ValueError, match="pade|Pade|delay"):
        critical_counts([], inv, GRID, method="poles")           # exact delay: no state space
    with pytest.raises(ValueError, match="margin"):
        stable_counts([], inv, GRID, margin=0.1)
