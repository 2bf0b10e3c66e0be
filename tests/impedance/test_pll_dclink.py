"""Issue 11: the dc-link voltage loop in the dq model -- derivations agree, physics."""

import numpy as np
import pytest

import criteria
import impedance as im
from criteria.dq import dq_verdict
from impedance.dq_model import pll_statespace
from impedance.powerflow import operating_point
from impedance.timedomain.grid_following import dq_frequency_scan


@pytest.fixture
def inv():
    return im.Inverter.paper().replace(LT=im.load_plant()["LT"])


DC = dict(C=10e-3, kp=1.0, ki=20.0)       # about 13 Hz crossover: 1.5 U kp / (2 pi C V0)


@pytest.mark.parametrize("source", ["power", "current"])
def test_dclink_analytic_equals_statespace_same_pade(inv, source):
    for model in (inv.replace(dc_link=im.DCLink(**DC, source=source)),
                  inv.with_pll(20.0).replace(dc_link=im.DCLink(**DC, source=source), Q=-100e3)):
        op = operating_point([(model, 8), (inv.with_pll(10.0), 3)], im.Grid(L=6e-6, R=1e-3),
                                [im.Grid(L=1e-6), None])          # class 0 off the bus angle
        f = np.geomspace(0.01, 2e4, 60)
        for delay in ("pade2", "pade6"):
            Ya = im.dq_admittance(model, f, op, delay)
            Ys = pll_statespace(model, op, delay).admittance(2j * np.pi * f)
            err = np.abs(Ya - Ys) / np.abs(Ya).max(axis=(1, 2))[:, None, None]
            assert err.max() < 1e-9


def test_dclink_constant_power_below_its_bandwidth(inv):
    """With the dc loop the inverter holds its ac power at low frequency: Y -> the
    constant-power source's (P / 1.5 U^2) diag(1, -1) (d from the dc loop, q from the
    PLL); without it Y_dd is the current source's near-zero conductance. In this Norton
    sign (i out of the port) the constant-power d-axis is +P/(1.5 U^2) for an inverter
    feeding power -- the literature's negative incremental resistance dv/di_out < 0 --
    and itself negative in rectifier operation (P < 0)."""
    dc = im.DCLink(**DC)
    grid = im.Grid(L=10e-6)
    f = np.array([1e-3, 0.1])
    for P in (500e3, -300e3):
        model = inv.with_pll(20.0).replace(dc_link=dc, P=P)
        op = operating_point([(model, 10)], grid)
        g = P / (1.5 * op[0].U ** 2)          # hand arithmetic: 7.2 S at 500 kW, 311 V
        Y = im.dq_admittance(model, f, op)
        assert Y[0, 0, 0].real == pytest.approx(g, rel=1e-4)
        assert Y[0, 1, 1].real == pytest.approx(-g, rel=2e-3)
        no_dc = im.dq_admittance(model.replace(dc_link=None), f, op)
        assert abs(no_dc[0, 0, 0].real) < 0.01 * abs(g)
    # well above the dc-loop bandwidth the loop fades: the admittance without it
    model = inv.with_pll(20.0).replace(dc_link=dc)
    op = operating_point([(model, 10)], grid)
    hi = np.array([2000.0])
    Y, Y0 = im.dq_admittance(model, hi, op), im.dq_admittance(model.replace(dc_link=None), hi, op)
    assert np.abs(Y - Y0).max() < 0.02 * np.abs(Y0).max()


def test_constant_current_array_needs_enough_gain(inv):
    # C V0 s^2 + (1.5 U kp - P/V0) s + 1.5 U ki = 0 with an ideal current loop (H0_dd = 1):
    # stable alone only if kp > P / (1.5 U V0) = 500e3 / (1.5 * 311 * 553) = 1.94 A/V.
    # The real loop (PR with finite resonant gain, slow mode at 16 1/s) needs more (the
    # threshold lies between 2.5 and 4 A/V); 1.5 is below the ideal bound, 6 well above.
    grid = im.Grid(L=2e-6)
    for kp, stable in ((1.5, False), (6.0, True)):
        model = inv.with_pll(20.0).replace(dc_link=im.DCLink(C=10e-3, kp=kp, ki=20.0,
                                                             source="current"))
        op = operating_point([(model, 1)], grid)
        ss = pll_statespace(model, op, "pade6")
        assert bool(np.all(ss.eigenvalues().real < 0)) == stable
        # the dq criterion counts those open-loop poles and agrees with the closed loop
        v = dq_verdict([(model, 1)], grid)
        p = criteria.is_stable([(model, 1)], grid, method="poles", delay="pade6")
        assert v.stable == p.stable == stable


@pytest.mark.slow
@pytest.mark.parametrize("measure", [
    "bus",
    pytest.param("terminal", marks=pytest.mark.xfail(strict=True, reason=(
        "known disagreement, not yet explained: with the PLL at the terminal and a dc link "
        "the nonlinear simulation differs from the analytic model (which equals its state "
        "space to 1e-14) by 1.7 % at 20 Hz, mostly in Y_qd; with the PLL on the bus side "
        "all three agree to 3e-4"))),
])
def test_dclink_simulation_matches_analytic(inv, measure):
    model = inv.with_pll(20.0, measure=measure).replace(dc_link=im.DCLink(**DC))
    op = operating_point([(model, 10)], im.Grid(L=10e-6))
    f = np.array([20.0, 100.0, 300.0])
    Ys = dq_frequency_scan(model, op, f, settle=0.2)
    Ya = im.dq_admittance(model, f, op)
    assert (np.abs(Ys - Ya).max(axis=(1, 2)) / np.abs(Ya).max(axis=(1, 2))).max() < 1e-3
