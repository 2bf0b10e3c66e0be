"""Counts, feeders and sampling periods out of range are refused at once, with the
range; large but accepted requests stay bounded in time."""

import time

import numpy as np
import pytest

from criteria import critical_counts, is_stable
from criteria.population import check_count
from criteria.sampled import sampled_verdict
from criteria import winding
from impedance import Grid, Inverter
from impedance.checks import COUNT_MAX, F_S_MAX, TD_MAX_PERIODS

INV = Inverter.paper()
GRID = Grid(L=38e-6)


@pytest.mark.parametrize("value", [True, False, "5", b"5", None, [5], np.bool_(True), 3 + 0j])
def test_counts_must_be_real_numbers(value):
    with pytest.raises(ValueError, match="must be a real number of inverters"):
        check_count("count", value)
    with pytest.raises(ValueError, match="count"):
        is_stable([(INV, value)], GRID)


@pytest.mark.parametrize("value", [5, 5.0, np.int64(5), np.float32(5.5), 0, COUNT_MAX])
def test_counts_accepted(value):
    assert check_count("count", value) == float(value)


@pytest.mark.parametrize("value", [COUNT_MAX * (1 + 1e-9), 1e300, -1e-9, float("inf")])
def test_counts_out_of_range(value):
    t = time.perf_counter()
    with pytest.raises(ValueError, match=r"accepted range \[0, 1e\+06\]|non-negative"):
        check_count("n_max", value)
    with pytest.raises(ValueError, match="n_max"):
        critical_counts([], INV, GRID, n_max=value)
    assert time.perf_counter() - t < 0.05


def test_largest_n_max_stays_fast():
    t = time.perf_counter()
    b = critical_counts([], INV, GRID, n_max=COUNT_MAX)
    assert time.perf_counter() - t < 3.0
    assert b[0] == pytest.approx(19.9, abs=0.1)        # Table II, 75 us (calibrated grid)


def test_sampled_delay_within_ten_periods():
    Ts = 50e-6
    assert sampled_verdict([(INV.with_delay(TD_MAX_PERIODS * Ts), 1)], Grid(L=0.0), Ts=Ts)
    with pytest.raises(ValueError, match="at most 10 sampling periods"):
        sampled_verdict([(INV.with_delay(TD_MAX_PERIODS * Ts * 1.001), 1)], Grid(L=0.0), Ts=Ts)
    with pytest.raises(ValueError, match="Ts must be at least"):
        sampled_verdict([(INV.with_delay(1e-6), 1)], Grid(L=0.0), Ts=0.999 / F_S_MAX)


def test_refinement_memory_is_capped(monkeypatch):
    monkeypatch.setattr(winding, "MAX_VALUES", 20_000)
    rows = np.arange(1, 101)[:, None] * 1e-3

    def fast_turning(w):                         # a locus that needs dense sampling
        return np.exp(1j * rows * np.asarray(w)[None, :])

    with pytest.raises(ValueError, match="judge fewer populations"):
        winding.phase_change(fast_turning, np.linspace(0, 1e5, 50))
