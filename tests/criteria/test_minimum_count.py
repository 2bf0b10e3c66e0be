"""Issue 16: criteria.minimum_count, the smallest count of a candidate class (grid-forming
units) that makes a base population (grid-following, fast PLL, weak grid) stable."""

import math

import numpy as np
import pytest

import criteria
import impedance as im
from criteria.dq import dq_pole_verdict
from impedance.errors import PVHostingError


@pytest.fixture
def inv():
    return im.Inverter.paper().replace(LT=im.load_plant()["LT"])


def test_grid_forming_units_rescue_a_weak_grid_plant(inv):
    """5 grid-following inverters with a 100 Hz PLL (at their terminal) on 20 uH are
    unstable; 8 droop units make the plant stable, 7 do not. Checked against independent
    verdicts (the dq Nyquist verdict of is_stable at 7 and 8) and the closed-loop poles of
    the mixed plant's state space (Pade-6)."""
    gfm, gfl = inv.with_gfm("droop"), inv.with_pll(100.0)
    grid = im.Grid(L=20e-6)
    r = criteria.minimum_count([(gfl, 5)], gfm, grid, n_max=20)
    assert r.count == 8 and r.decided and r.undecided == ()
    assert 7 < r.boundary < 8 and r.channel == "q" and 100 < r.frequency < 400
    assert r.stable_below is False and r.stable_at is True
    assert "8 units" in r.reason and "7.05" in r.reason
    assert not criteria.is_stable([(gfl, 5), (gfm, 7)], grid).stable
    assert criteria.is_stable([(gfl, 5), (gfm, 8)], grid).stable
    poles = [dq_pole_verdict([(gfl, 5), (gfm, n)], grid, "pade6") for n in (7, 8)]
    assert poles[0].abscissa > 0 > poles[1].abscissa
    assert r.boundaries.feasible_up_to > r.count           # supplied: not a power-flow artefact


def test_already_stable_base_needs_none(inv):
    gfm, gfl = inv.with_gfm("vsm"), inv.with_pll(100.0)
    grid = im.Grid(L=20e-6)
    assert criteria.is_stable([(gfl, 2)], grid).stable       # independently
    r = criteria.minimum_count([(gfl, 2)], gfm, grid, n_max=10)
    assert r.count == 0 and r.stable_at is True and "without" in r.reason
    assert math.isnan(r.boundary)


def test_none_with_a_reason(inv):
    gfm, gfl = inv.with_gfm("droop"), inv.with_pll(100.0)
    grid = im.Grid(L=20e-6)
    # the search stops below the answer (8): none up to n_max = 5
    r = criteria.minimum_count([(gfl, 5)], gfm, grid, n_max=5)
    assert r.count is None and "n_max = 5" in r.reason and r.stable_at is None
    # 30 inverters on 20 uH: P_max = 3 E^2 / (2 X) = 11.6 MW, no power flow at all
    r = criteria.minimum_count([(gfl, 30)], gfm, grid, n_max=20)
    assert r.count is None and "power flow" in r.reason and r.top == 0


def test_rejects_an_empty_base(inv):
    with pytest.raises(PVHostingError, match="base"):
        criteria.minimum_count([], inv.with_gfm("droop"), im.Grid(L=20e-6))
    with pytest.raises(PVHostingError, match="base"):
        criteria.minimum_count([(inv.with_pll(20.0), 0)], inv.with_gfm("droop"), im.Grid(L=20e-6))


def test_paper_model_siso_path():
    """The paper's model (no PLL): 21 inverters of 75 us on the calibrated 38 uH grid lie
    between Table II's boundaries (19.9, 708) and are unstable; enough 67.5 us inverters
    carry the plant past the upper boundary: 597 (boundary 596.26, a 66 Hz mode). The
    closed-loop poles (Pade-6) give the same count, and is_stable either side agrees."""
    plant = im.load_plant()
    grid = plant["grid"]
    base = [(plant["inverter"].with_delay(75e-6), 21)]
    candidate = plant["inverter"].with_delay(67.5e-6)
    assert not criteria.is_stable(base, grid).stable
    r = criteria.minimum_count(base, candidate, grid)
    assert r.count == 597 and r.stable_below is False and r.stable_at is True
    assert r.channel == "" and r.boundary == pytest.approx(596.26, abs=0.01)
    assert criteria.minimum_count(base, candidate, grid, n_max=500).count is None
    p = criteria.minimum_count(base, candidate, grid, method="poles", delay="pade6")
    assert p.count == 597 and p.boundary == pytest.approx(r.boundary, abs=1e-3)
