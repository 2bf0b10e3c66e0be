"""Grid networks: closed forms, resonances, passivity, frames (issue 9)."""

import numpy as np
import pytest

from impedance import Grid, Network, Scan, as_port, load_plant
from impedance.norton_model import grid_impedance
from impedance.ports import Port

TWO_PI = 2 * np.pi
W1 = TWO_PI * 50.0
S = 1j * TWO_PI * np.geomspace(0.1, 1e5, 400)


def test_series_rl_is_the_grid():
    g = Grid(L=38e-6, R=0.02)
    net = Network.from_grid(g)
    s = np.concatenate([S, S + 30.0])
    np.testing.assert_array_equal(net.response(s), grid_impedance(g, s))
    np.testing.assert_array_equal(net.response(s), as_port(g).response(s))
    assert isinstance(net, Port) and net.kind == "impedance" and net.open_loop_rhp_poles == 0
    assert net.asymptote().power == 1 and net.asymptote().coefficient == pytest.approx(38e-6)
    assert net.axis_poles == () and net.features() == ()


def test_series_compensated_line_closed_form():
    R, L, k = 0.01, 1e-4, 0.3
    net = Network().line(R=R, L=L, compensation=k)
    C = 1 / (k * W1**2 * L)                                   # 1/(w1 C) = k w1 L
    np.testing.assert_allclose(net.response(S), R + S * L + 1 / (S * C), rtol=1e-14)
    assert net.response(1j * W1).imag == pytest.approx(W1 * L * (1 - k), rel=1e-13)
    # series resonance (zero of Z) at f1 sqrt(k) by hand
    assert [fc for fc, _ in net.features()] == [pytest.approx(50 * np.sqrt(k), rel=1e-9)]
    assert net.axis_poles == (0.0,)                           # 1/(sC) at dc
    assert net.in_frame("dq").axis_poles == (50.0,)          # moved to +-f1 in dq
    assert Network().line(L=L).elements == Network().series(0, L).elements


def test_shunt_capacitor_resonates_with_the_line():
    L, C = 1e-3, 1e-4
    net = Network().shunt_capacitor(C).series(0, L)
    f_res = 1 / (TWO_PI * np.sqrt(L * C))                     # 503.29 Hz
    assert [fc for fc, _ in net.features()] == [pytest.approx(f_res, rel=1e-9)]
    assert net.axis_poles == (pytest.approx(f_res, rel=1e-9),)  # lossless: pole on the axis
    np.testing.assert_allclose(net.response(S), S * L / (1 + S**2 * L * C), rtol=1e-12)
    a = net.asymptote()
    assert a.power == -1 and a.coefficient == pytest.approx(1 / C)   # Z -> 1/(sC)
    lossy = Network().shunt_capacitor(C).series(0.5, L)
    f = np.linspace(400, 600, 2001)
    assert abs(f[np.argmax(np.abs(lossy.response(1j * TWO_PI * f)))] - f_res) < 2.0
    assert lossy.axis_poles == ()


def test_tuned_filter_is_its_resistance_at_the_tuning_frequency():
    C, q, h, Lg = 50e-6, 40.0, 5.0, 1e-3
    net = Network().tuned_filter(h, C, quality=q).series(0, Lg)
    Lf = 1 / ((h * W1) ** 2 * C)
    Rf = np.sqrt(Lf / C) / q
    s = 1j * h * W1
    assert net.response(s) == pytest.approx(Rf * s * Lg / (Rf + s * Lg), rel=1e-9)
    centres = [fc for fc, _ in net.features()]
    assert any(abs(fc - 250.0) < 1.0 for fc in centres)       # the filter's series resonance


def test_transformer_referral_reproduces_grid_from_network():
    net = load_plant()["network"]
    g = load_plant()["network_grid"]              # Table V, referred (Grid.from_network)
    U_ref = net["split_U_low"]
    X_T = net["step_uk"] * net["step_U_low"] ** 2 / net["step_S"]
    w = TWO_PI * net["f_grid"]
    ladder = (Network(f1=net["f_grid"])
              .transformer(ratio=net["step_U_low"] / U_ref)               # level change only
              .transformer(ratio=net["step_U_high"] / net["step_U_low"], L=X_T / w)
              .series(net["line_r"] * net["line_length"], net["line_x"] * net["line_length"] / w))
    Z = ladder.response(1j * w)
    assert Z.real == pytest.approx(g.R, rel=1e-12)
    assert Z.imag / w == pytest.approx(g.L, rel=1e-12)


def test_rational_form_agrees_with_the_ladder():
    net = (Network().shunt_capacitor(30e-6).line(0.02, 2e-4, compensation=0.4)
           .tuned_filter(7, 20e-6).transformer(3.0, 1e-5, 1e-3).series(0.1, 5e-3))
    num, den = net.rational()
    x = S / W1 + 0.01
    np.testing.assert_allclose(np.polynomial.polynomial.polyval(x, num)
                               / np.polynomial.polynomial.polyval(x, den),
                               net.response(x * W1), rtol=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_passive(seed):
    rng = np.random.default_rng(seed)
    net = Network()
    for _ in range(4):
        pick = rng.integers(4)
        if pick == 0:
            net = net.line(rng.uniform(0, 0.1), rng.uniform(1e-5, 1e-3), rng.uniform(0, 0.7))
        elif pick == 1:
            net = net.shunt_capacitor(rng.uniform(1e-6, 1e-4))
        elif pick == 2:
            net = net.tuned_filter(rng.uniform(3, 13), rng.uniform(1e-6, 1e-4), rng.uniform(5, 80))
        else:
            net = net.transformer(rng.uniform(0.5, 20), rng.uniform(0, 1e-4), rng.uniform(0, 0.01))
    net = net.series(rng.uniform(0.001, 0.1), rng.uniform(1e-5, 1e-3))
    Z = net.response(S)
    assert np.all(Z.real >= -1e-12 * np.abs(Z)), net.elements
    assert all(p.real <= 1e-9 * max(abs(p), 1) for p in net.poles_zeros()[0])


def test_dq_frame_of_rl_network():
    R, L = 0.05, 2e-4
    dq = Network().series(R, L).in_frame("dq")
    Y = dq.response(S[:3])
    np.testing.assert_allclose(Y[:, 0, 1], -W1 * L, rtol=1e-12)
    np.testing.assert_allclose(Y[:, 1, 1], R + S[:3] * L, rtol=1e-14)
    f = np.array([5.0, 70.0])
    np.testing.assert_allclose(Scan.from_model(Network().series(R, L), f, frame="dq").values,
                               Scan.from_model(Grid(L=L, R=R), f, frame="dq").values, rtol=0)


def test_bad_network_input():
    with pytest.raises(ValueError, match="R must be non-negative"):
        Network().series(R=-1.0)
    with pytest.raises(ValueError, match=r"compensation must be in \[0, 1\]"):
        Network().line(L=1e-3, compensation=1.5)
    with pytest.raises(ValueError, match="compensation needs a line inductance"):
        Network().line(R=1.0, compensation=0.5)
    with pytest.raises(ValueError, match="harmonic must be positive"):
        Network().tuned_filter(0, 1e-6)
    with pytest.raises(ValueError, match="C must be positive"):
        Network().shunt_capacitor(0)
    with pytest.raises(ValueError, match="ratio must be positive"):
        Network().transformer(ratio=0)
    with pytest.raises(ValueError, match="frame must be"):
        Network().in_frame("abc")
