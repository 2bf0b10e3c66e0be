"""The port protocol and the adapters of Inverter and Grid (issue 9)."""

import numpy as np
import pytest

from criteria.loci import class_features
from criteria.nyquist import ModelLoop
from impedance import Grid, Inverter, Network, Scan, as_port, norton
from impedance.ports import (Asymptote, DQPort, GridPort, InverterPort, Port, dq_to_siso_parts,
                             product_limit, siso_to_dq)

W1 = 2 * np.pi * 50.0


@pytest.fixture
def inv():
    return Inverter.paper().replace(LT=23e-6)


def test_everything_is_a_port(inv):
    f = np.geomspace(1, 1e3, 5)
    for obj in (as_port(inv), as_port(Grid(L=1e-4)), as_port(inv, frame="dq"), Network().series(0, 1e-4),
                Network().series(0, 1e-4).in_frame("dq"), Scan.from_model(inv, f)):
        assert isinstance(obj, Port), type(obj).__name__
        assert obj.ports == (1 if obj.frame == "siso" else 2)


@pytest.mark.parametrize("delay", ["exact", "pade2"])
def test_inverter_port_is_the_norton_admittance(inv, delay):
    s = 1j * 2 * np.pi * np.geomspace(1, 1e5, 50) + np.linspace(-50, 50, 50)
    port = as_port(inv, delay=delay)
    assert port.kind == "admittance" and port.frame == "siso"
    np.testing.assert_array_equal(port.response(s), norton(inv, s, delay).Y_pv)
    assert (port.statespace() is None) == (delay == "exact")


def test_inverter_features_reproduce_class_features(inv):
    assert list(as_port(inv).features()) == class_features([inv])
    # eq. 8-9 resonance by hand: sqrt((L1 + L2')/(L1 L2' Cf)) with L2' = L2 + LT
    L2 = inv.L2 + 23e-6
    w_res = np.sqrt((inv.L1 + L2) / (inv.L1 * L2 * inv.Cf))
    assert as_port(inv).features()[1][0] == pytest.approx(w_res / (2 * np.pi), rel=1e-15)


def test_inverter_asymptote_is_one_over_s_L2_plus_LT(inv):
    a = as_port(inv).asymptote()
    assert a.power == -1 and a.coefficient == pytest.approx(1 / (inv.L2 + inv.LT))
    s = 1j * 2 * np.pi * 1e7                       # numerically: Y (L2 + LT) s -> 1
    assert abs(as_port(inv).response(s) * (inv.L2 + inv.LT) * s - 1) < 1e-3
    assert as_port(inv).limit_at_infinity() == 0


def test_loop_limit_reproduces_nyquist(inv):
    other = Inverter.paper().replace(Td=120e-6)
    grid = Grid(L=38e-6, R=0.02)
    counts = np.array([[3.0, 5.0], [0.0, 7.5]])
    loop = ModelLoop([inv, other], grid, "exact")
    mine = [sum(n * product_limit(as_port(grid).asymptote(), as_port(i).asymptote())
                for i, n in zip((inv, other), row)) for row in counts]
    np.testing.assert_allclose(np.array(mine), loop.F_inf(counts) - 1.0, rtol=1e-15)
    # by hand: L_g / (L2 + LT) per inverter
    assert product_limit(GridPort(grid).asymptote(), InverterPort(inv).asymptote()) == \
        pytest.approx(38e-6 / (inv.L2 + inv.LT), rel=1e-15)
    # no inductance: the loop tends to 0
    assert product_limit(GridPort(Grid(L=0, R=0.1)).asymptote(), InverterPort(inv).asymptote()) == 0


def test_product_limit_refuses_improper_and_unknown():
    with pytest.raises(ValueError, match="not proper"):
        product_limit(Asymptote(1.0, 1), Asymptote(1.0, 0))
    with pytest.raises(ValueError, match="unknown"):
        product_limit(Asymptote(1.0, 1), None)


def test_siso_to_dq_of_rl_is_the_hand_matrix():
    R, L = 0.05, 2e-4
    s = np.array([1j * 2 * np.pi * 7.0, 3.0 + 1j * 900.0, -2.0])
    Y = siso_to_dq(lambda x: R + x * L, s, W1)
    hand = np.empty((3, 2, 2), dtype=complex)
    hand[:, 0, 0] = hand[:, 1, 1] = R + s * L
    hand[:, 0, 1], hand[:, 1, 0] = -W1 * L, W1 * L
    np.testing.assert_allclose(Y, hand, rtol=1e-13, atol=1e-16)
    yp, ym = dq_to_siso_parts(Y)
    np.testing.assert_allclose(yp, R + (s + 1j * W1) * L, rtol=1e-13)
    np.testing.assert_allclose(ym, R + (s - 1j * W1) * L, rtol=1e-13)


def test_dq_port_of_inverter(inv):
    port = as_port(inv, frame="dq", f1=50.0)
    s = 1j * 2 * np.pi * np.array([3.0, 700.0])
    Y = port.response(s)
    assert Y.shape == (2, 2, 2)
    y = lambda x: norton(inv, x).Y_pv                          # noqa: E731
    np.testing.assert_allclose(Y[:, 0, 0], (y(s + 1j * W1) + y(s - 1j * W1)) / 2, rtol=1e-14)
    np.testing.assert_array_equal(Y[:, 1, 0], -Y[:, 0, 1])
    feats = dict(port.features())
    fc, hw = InverterPort(inv).features()[1]
    assert feats[fc + 50.0] == hw and feats[abs(fc - 50.0)] == hw
    np.testing.assert_array_equal(port.asymptote().coefficient, np.eye(2) / (inv.L2 + inv.LT))


def test_as_port_bad_input(inv):
    with pytest.raises(ValueError, match="Inverter, a Grid or a Port"):
        as_port(3.0)
    with pytest.raises(ValueError, match="frame must be one of"):
        as_port(inv, frame="abc")
    with pytest.raises(ValueError, match="delay must be one of"):
        as_port(inv, delay="pade9")
    with pytest.raises(ValueError, match="cannot view a dq port"):
        as_port(as_port(inv, frame="dq"), frame="siso")
    with pytest.raises(ValueError, match="f1 must be positive"):
        DQPort(as_port(inv), f1=0)
