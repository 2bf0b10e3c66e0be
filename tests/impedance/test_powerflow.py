"""The operating point delivers its set-points P + jQ (issue 14, item 10).

Convention (module docstring of :mod:`impedance.powerflow`): amplitude-invariant
space vectors, ``|x|`` the phase peak, so one inverter delivers ``S = 1.5 v conj(i)``
(``= 3 V_rms conj(I_rms)``) at its port, ``i`` out of the port; positive ``Q`` is
injected (capacitive). The power is computed here from the phasors in the bus frame
(``U e^{j angle}``, ``current e^{j angle}``), not through :attr:`ClassPoint.power`; and
for ``P = 0`` on a lossless grid the bus voltage has a closed form:
``i = -j Q / (1.5 U)`` and ``E = U - j X N i = U - X N Q / (1.5 U)``, so
``U = (E + sqrt(E^2 + 4 X N Q / 1.5)) / 2`` -- above ``E`` when the plant injects
vars, below it when it absorbs them.
"""

import math

import numpy as np
import pytest

from impedance import Grid, Inverter
from impedance.errors import PVHostingError
from impedance.powerflow import has_power_flow, operating_point

W1 = 2 * math.pi * 50.0
E = math.sqrt(2) * 156.0                 # source phase peak [V] (156 V rms default)


@pytest.fixture
def inv():
    return Inverter.paper()


def _delivered(c):
    v = c.U * np.exp(1j * c.angle)                   # port voltage, bus frame
    i = c.current * np.exp(1j * c.angle)             # current out of the port, bus frame
    return 1.5 * v * np.conj(i)


@pytest.mark.parametrize("Q", [150e3, -150e3])
def test_pure_reactive_plant_by_hand(inv, Q):
    n, L = 6, 20e-6
    X = W1 * L
    op = operating_point([(inv.replace(P=0.0, Q=Q), n)], Grid(L=L))
    U = (E + math.sqrt(E * E + 4 * X * n * Q / 1.5)) / 2
    assert op.bus.real == pytest.approx(U, rel=1e-12) and op.bus.imag == 0
    assert (op.bus.real > E) == (Q > 0)              # injected vars raise the voltage
    c = op[0]
    assert c.current == pytest.approx(-1j * Q / (1.5 * U), rel=1e-12)
    S = _delivered(c)
    assert S.real == pytest.approx(0.0, abs=1e-6 * abs(Q))
    assert S.imag == pytest.approx(Q, rel=1e-12)
    assert abs(op.source) == pytest.approx(E, rel=1e-12)


@pytest.mark.parametrize("Q", [200e3, -200e3])
def test_active_and_reactive_set_points_are_delivered(inv, Q):
    grid = Grid(L=10e-6, R=1e-3)
    n = 8
    op = operating_point([(inv.replace(P=400e3, Q=Q), n)], grid)
    c = op[0]
    assert _delivered(c) == pytest.approx(400e3 + 1j * Q, rel=1e-10)
    # Kirchhoff by hand: the source sees the bus minus the drop of N currents on R + j X
    i_bus = c.current * np.exp(1j * c.angle)
    src = op.bus - complex(grid.R, W1 * grid.L) * n * i_bus
    assert src == pytest.approx(op.source, rel=1e-12)
    assert abs(src) == pytest.approx(E, rel=1e-10)
    # reactive current in the bus frame: i_q = -Q / (1.5 U) (lags for Q > 0 injected)
    assert i_bus.imag == pytest.approx(-Q / (1.5 * abs(op.bus)), rel=1e-10)


@pytest.mark.parametrize("Q", [100e3, -100e3])
def test_set_points_delivered_at_each_port_with_feeders(inv, Q):
    a, b = inv.replace(P=300e3, Q=Q), inv.with_delay(67.5e-6).replace(P=200e3, Q=-Q / 2)
    grid, fa = Grid(L=8e-6, R=1e-3), Grid(L=2e-6, R=0.5e-3)
    op = operating_point([(a, 4), (b, 6)], grid, [fa, None])
    assert _delivered(op[0]) == pytest.approx(300e3 + 1j * Q, rel=1e-9)
    assert _delivered(op[1]) == pytest.approx(200e3 - 0.5j * Q, rel=1e-9)
    # the feeder's own vars: the port of class a is above the bus by Zf 4 i_a
    i_a = op[0].current * np.exp(1j * op[0].angle)
    v_a = op[0].U * np.exp(1j * op[0].angle)
    assert v_a == pytest.approx(op.bus + complex(fa.R, W1 * fa.L) * 4 * i_a, rel=1e-9)


@pytest.mark.parametrize("feeders", [False, True])
def test_has_power_flow_says_whether_operating_point_finds_one(inv, feeders):
    # issue 16: the feasibility check of the count searches skips the search for the largest
    # transferable power that operating_point's error message reports; it must agree with
    # operating_point on both sides of the limit, with and without grid-forming classes
    gfm, gfl = inv.with_gfm("droop"), inv.with_pll(50.0)
    grid = Grid(L=20e-6, R=1e-4)
    seen = set()
    for base in ([], [(gfm, 2.0)]):
        for n in np.linspace(1.0, 16.0, 6):       # both sides of the limit (about 12)
            pop = base + [(gfl, float(n))]
            fd = [Grid(L=2e-6)] * len(pop) if feeders else None
            try:
                operating_point(pop, grid, fd)
                found = True
            except PVHostingError as exc:
                assert "infeasible" in str(exc)
                found = False
            assert has_power_flow(pop, grid, fd) == found, (base, n)
            seen.add(found)
    assert seen == {True, False}
    with pytest.raises(PVHostingError, match="count"):
        has_power_flow([(gfl, -1.0)], grid)                 # other errors as operating_point
