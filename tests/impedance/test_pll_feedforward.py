"""Issue 11: the PCC-voltage feed-forward of the inverter with its PLL
(:class:`impedance.pll.FeedForward`, step 8 of :mod:`impedance.dq_model`)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import impedance as im
from impedance.dq_model import (dq_admittance, dq_population_poles, feedforward_admittance,
                                pll_statespace, reference_current)
from impedance.norton_model import norton
from impedance.powerflow import operating_point
from impedance.pll import FeedForward
from impedance.timedomain.grid_following import dq_frequency_scan, steady_reference

from tests.references.lcl import circuit_current, delay_reference

GRID = im.Grid(L=10e-6)


@pytest.fixture
def inv():
    return im.Inverter.paper().replace(LT=im.load_plant()["LT"]).with_pll(20.0) \
        .replace(Q=100e3)


def _circuit_admittance(inv, s, delay, gain, cutoff):
    """Independent: the element equations of Fig. 2 (as in tests.references.lcl.circuit_current)
    with the extra bridge voltage ``gain D(s) H_ff(s) u`` (``u`` the bus voltage behind
    LT), solved with numpy at each s; ``Y = -i2 / u`` with ``i_ref = 0``."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    D = delay_reference(s, inv.Td, delay)
    H = np.ones_like(s) if cutoff is None else 1 / (1 + s / (2 * np.pi * cutoff))
    kpwm, u = inv.Vdc / 2, 1.0
    i1, uc, i2, ut, v, yr = range(6)
    M = np.zeros((s.size, 6, 6), complex)
    b = np.zeros((s.size, 6), complex)
    M[:, 0, i1], M[:, 0, v], M[:, 0, uc] = inv.L1 * s, -1, 1         # L1 s i1 = v - uc
    M[:, 1, uc], M[:, 1, i1], M[:, 1, i2] = inv.Cf * s, -1, 1         # Cf s uc = i1 - i2
    M[:, 2, i2], M[:, 2, uc], M[:, 2, ut] = inv.L2 * s, -1, 1         # L2 s i2 = uc - ut
    M[:, 3, i2], M[:, 3, ut], b[:, 3] = inv.LT * s, -1, -u            # LT s i2 = ut - u
    g = kpwm * D                                                      # v = kpwm D (...) + ff
    M[:, 4, v], M[:, 4, i2], M[:, 4, yr], M[:, 4, i1] = 1, g * (inv.kp - inv.kd), -g, g * inv.kd
    b[:, 4] = gain * D * H * u
    M[:, 5, yr] = s**2 + 2 * inv.omega_i * s + inv.omega_0**2
    M[:, 5, i2] = 2 * inv.kr * inv.omega_i * s
    x = np.linalg.solve(M, b[..., None])[..., 0]
    return -x[:, i2] / u


def test_feedforward_validates_and_is_hashable(inv):
    ff = FeedForward(0.9, 300.0)
    model = inv.replace(feedforward=ff)
    assert hash(model) == hash(inv.replace(feedforward=FeedForward(0.9, 300.0)))
    with pytest.raises(dataclasses.FrozenInstanceError):
        ff.gain = 1.0
    assert FeedForward().gain == 1.0 and FeedForward().cutoff is None
    for kwargs, match in [({"gain": -0.1}, "feed-forward gain"), ({"gain": np.nan}, "gain"),
                          ({"cutoff": 0.0}, "feed-forward cutoff"), ({"gain": "1"}, "gain")]:
        with pytest.raises(ValueError, match=match):
            FeedForward(**kwargs)
    with pytest.raises(ValueError, match="feedforward must be"):
        inv.replace(feedforward=1.0)
    with pytest.raises(ValueError, match="needs a pll"):      # the siso criteria ignore it
        inv.replace(pll=None, feedforward=ff)


def test_gain_zero_is_the_model_without_feedforward(inv):
    op = operating_point([(inv, 10)], GRID)
    off = inv.replace(feedforward=FeedForward(0.0, 200.0))
    f = np.array([1.0, 20.0, 300.0, 3000.0])
    assert np.array_equal(dq_admittance(off, f, op), dq_admittance(inv, f, op))
    a = pll_statespace(off, op, "pade4").admittance(2j * np.pi * f)
    b = pll_statespace(inv, op, "pade4").admittance(2j * np.pi * f)
    assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max()
    pa = np.sort_complex(dq_population_poles([(off, 10)], GRID, op, "pade4"))
    pb = np.sort_complex(dq_population_poles([(inv, 10)], GRID, op, "pade4"))
    assert np.abs(pa - pb).max() <= 1e-12 * np.abs(pb).max()
    assert steady_reference(off, op[0].current, op[0].U)[0] == \
        steady_reference(inv, op[0].current, op[0].U)[0]


@pytest.mark.parametrize("delay", ["exact", "pade2"])
@pytest.mark.parametrize("gain, cutoff", [(1.0, None), (0.7, 400.0)])
def test_siso_admittance_matches_circuit_solve(inv, delay, gain, cutoff):
    model = inv.replace(feedforward=FeedForward(gain, cutoff))
    s = 2j * np.pi * np.geomspace(1.0, 2e4, 40)
    ref = _circuit_admittance(model, s, delay, gain, cutoff)
    assert np.abs(feedforward_admittance(model, s, delay) - ref).max() \
        <= 1e-9 * np.abs(ref).max()
    # the test's own solve without the term is tests.references.lcl's circuit
    base = -circuit_current(model, s, delay, 0.0, 1.0, terminal=False)
    assert np.abs(_circuit_admittance(model, s, delay, 0.0, None) - base).max() \
        <= 1e-12 * np.abs(base).max()
    assert np.array_equal(norton(model, s, delay).Y_pv, norton(inv, s, delay).Y_pv)


@pytest.mark.parametrize("cutoff", [None, 500.0])
def test_dq_admittance_matches_statespace(inv, cutoff):
    model = inv.replace(feedforward=FeedForward(0.9, cutoff))
    op = operating_point([(model, 10)], GRID)
    f = np.geomspace(0.5, 1e4, 30)
    for delay in ("pade2", "pade4"):
        Ya = dq_admittance(model, f, op, delay=delay)
        Ys = pll_statespace(model, op, delay).admittance(2j * np.pi * f)
        assert np.abs(Ys - Ya).max() <= 1e-9 * np.abs(Ya).max()


@pytest.mark.slow
@pytest.mark.parametrize("cutoff", [None, 500.0])
def test_simulation_scan_matches_analytic(inv, cutoff):
    """The nonlinear simulation's dq scan against the analytic exact-delay model, with the
    tolerances of tests/impedance/timedomain/test_grid_following.py (step h = 7.5 us; 1 % amplitude;
    0.2 s settling). The scan runs on a stiff bus, where the class is stable."""
    model = inv.replace(feedforward=FeedForward(1.0, cutoff))
    op = operating_point([(model, 10)], GRID)
    f = np.array([20.0, 100.0, 300.0, 1000.0])
    Ys = dq_frequency_scan(model, op, f, amplitude=0.01, settle=0.2)
    Ya = dq_admittance(model, f, op)
    err = np.abs(Ys - Ya).max(axis=(1, 2)) / np.abs(Ya).max(axis=(1, 2))
    assert np.all(err[:3] < 1e-3) and err[3] < 2e-3
    # the feed-forward is really in the simulation: it changes Y by 10x the tolerance or more
    # (2 % at 20 Hz, where the PLL term dominates Yqq; 40-140 % above)
    Y0 = dq_admittance(inv, f, op)
    assert np.all(np.abs(Ya - Y0).max(axis=(1, 2)) / np.abs(Ya).max(axis=(1, 2)) > 0.01)
    # and the simulator's own phasor steady state needs the same reference as eqs. 6-9 + step 8
    Istar = steady_reference(model, op[0].current, op[0].U)[0]
    assert Istar == pytest.approx(reference_current(model, op[0]), rel=1e-9)


def test_full_feedforward_without_delay_removes_low_frequency_admittance(inv):
    """With g = 1, no delay, no filter and LT = 0 the feed-forward cancels the wr^2 of the
    numerator of eq. 9 (module docstring, step 8): by hand, at s -> 0 the PR gain is kp
    (its resonant part vanishes like s) and

        Y_eq      -> wr^2 / (kpwm wr^2 kp) = 1 / (kpwm kp)        (3.62 S here)
        Y_eq,ff   -> (kpwm kd s / L2) / (kpwm wr^2 kp) = kd Cf s / kp,

    so the conductance that the current loop leaves finite (its gain kp is small: 1e-3 1/A)
    vanishes. Checked at 1 mHz, where the resonant part of G_c, 2 kr wi s / w0^2, is
    4e-4 of kp."""
    model = inv.replace(Td=0.0, LT=0.0, feedforward=FeedForward(1.0))
    s = np.array([2j * np.pi * 1e-3])
    plain = norton(model, s).Y_pv[0]
    assert plain == pytest.approx(1 / (model.kpwm * model.kp), rel=1e-3)
    Y = feedforward_admittance(model, s)[0]
    assert Y == pytest.approx(model.kd * model.Cf * s[0] / model.kp, rel=1e-3)
    assert abs(Y) < 1e-5 * abs(plain)
    # with the paper's delay the cancellation is 1 - exp(-s Td) ~ s Td: still -> 0 like s
    delayed = feedforward_admittance(model.replace(Td=75e-6), s)[0]
    assert abs(delayed) < 1e-4 * abs(plain)
    # and a low-pass filter at fc leaves 1 - 1/(1 + s/wc) ~ s/wc: Y ~ s / (wc kpwm kp)
    filt = feedforward_admittance(model.replace(feedforward=FeedForward(1.0, 100.0)), s)[0]
    assert filt == pytest.approx(s[0] / (2 * np.pi * 100.0) / (model.kpwm * model.kp)
                                 + model.kd * model.Cf * s[0] / model.kp, rel=1e-2)


def test_plant_file_feedforward_keys(tmp_path):
    assert im.load_plant()["feedforward"] is None                # the paper's plant: off
    text = (Path(__file__).resolve().parents[2] / "data" / "paper.toml").read_text()
    path = tmp_path / "ff.toml"
    path.write_text(text.replace("[pll]\n", "[pll]\nfeedforward_gain = 0.9\n"
                                 "feedforward_cutoff = 250.0\n"))
    assert im.load_plant(path)["feedforward"] == FeedForward(0.9, 250.0)
    path.write_text(text.replace("[pll]\n", "[pll]\nfeedforward_cutoff = 250.0\n"))
    with pytest.raises(ValueError, match="feedforward_cutoff needs feedforward_gain"):
        im.load_plant(path)
    path.write_text(text.replace("[pll]\n", "[pll]\nfeedforward_gain = 20.0\n"))
    with pytest.raises(ValueError, match=r"ff.toml: \[pll\] feed-forward gain"):
        im.load_plant(path)
