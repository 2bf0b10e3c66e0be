"""Issue 11, third derivation: the simulated NONLINEAR inverter with its PLL against the
analytic dq admittance and the closed-loop poles."""

import numpy as np
import pytest

import impedance as im
from impedance.dq_model import dq_population_poles, reference_current
from impedance.powerflow import operating_point
from impedance.timedomain.sampled import growth_rate
from impedance.timedomain.grid_following import dq_frequency_scan, simulate_pll, steady_reference


@pytest.fixture
def inv():
    return im.Inverter.paper().replace(LT=im.load_plant()["LT"])


def test_steady_reference_equals_the_norton_one(inv):
    # the simulator solves its own circuit at j w1 (exact delay); eqs. 6-9 give the same I*
    model = inv.with_pll(20.0).replace(Q=150e3)
    op = operating_point([(model, 10)], im.Grid(L=10e-6))
    Istar, X, _ = steady_reference(model, op[0].current, op[0].U)
    assert Istar == pytest.approx(reference_current(model, op[0]), rel=1e-9)
    assert X[2] == pytest.approx(op[0].current, rel=1e-12)


@pytest.mark.slow
def test_frequency_scan_matches_analytic_dq_admittance(inv):
    """Agreement per band. What limits it: the step (h = 7.5 us, the inputs linear between
    steps: O((w h)^2), 4e-4 at 1 kHz, 1e-4 at 300 Hz, halving h quarters it), the
    start-up transient (the PR resonance's closed-loop mode at 50 Hz in dq decays at only
    ~16 1/s; near it, e.g. at 40 Hz, the error is 2e-3 after 0.2 s; elsewhere ~1e-4), and the
    amplitude (1 % of U: the PLL's sin() and the power's products are second order,
    < 1e-4). The delay is the same continuous exp(-s Td) as the analytic model."""
    model = inv.with_pll(20.0).replace(Q=100e3)
    op = operating_point([(model, 10)], im.Grid(L=10e-6))
    f = np.array([20.0, 100.0, 300.0, 1000.0])
    Ys = dq_frequency_scan(model, op, f, amplitude=0.01, settle=0.2)
    Ya = im.dq_admittance(model, f, op)
    err = np.abs(Ys - Ya).max(axis=(1, 2)) / np.abs(Ya).max(axis=(1, 2))
    assert np.all(err[:3] < 1e-3) and err[3] < 2e-3
    # the PLL's fingerprint is really in the simulation: Yqq's low-frequency negative
    # conductance, absent from Ydd
    assert Ys[0, 1, 1].real < 0 < Ys[0, 0, 0].real


@pytest.mark.parametrize("measure, kick, duration", [("terminal", 1e-8, 0.06),
                                                     ("bus", 1e-7, 0.1)])
def test_growth_rate_matches_dominant_closed_loop_pole(inv, measure, kick, duration):
    # weak grid (23 MVA), fast PLL (50 Hz): a PLL-driven mode near 250-270 Hz in dq. Issue 16:
    # the PLL at the inverter terminal (the default) grows faster (pole 117.8 + 1546.8j 1/s,
    # the simulation 115.9) than on the bus side (93.3 + 1674.7j, simulated 95.3), so its run
    # is shorter and its kick smaller to stay small-signal
    grid, n = im.Grid(L=10e-6), 15
    model = inv.with_pll(50.0, measure=measure)
    op = operating_point([(model, n)], grid)
    poles = dq_population_poles([(model, n)], grid, op, "pade6")
    p = poles[np.argmax(poles.real)]
    assert p.real > 50
    sim = simulate_pll(model, op, duration, count=n, grid=grid, kick=kick, decimate=2)
    dev = sim.current[0] - sim.I0
    assert np.abs(dev).max() < 0.01 * abs(sim.I0)         # still small signal at the end
    rate = growth_rate(sim.time, np.vstack([dev.real, dev.imag]))
    assert rate == pytest.approx(p.real, rel=0.05)


@pytest.mark.parametrize("measure", ["terminal", "bus"])
def test_unperturbed_run_stays_at_the_operating_point(inv, measure):
    model = inv.with_pll(20.0, measure=measure).replace(dc_link=None)
    op = operating_point([(model, 5)], im.Grid(L=10e-6))
    sim = simulate_pll(model, op, 0.02, count=5, grid=im.Grid(L=10e-6))
    assert np.abs(sim.current[0] - sim.I0).max() < 1e-3 * abs(sim.I0)
    assert np.abs(sim.voltage[0] - op.bus).max() < 1e-3 * abs(op.bus)
    # the PLL holds the angle of the voltage it measures (issue 16): the bus's, 0, or the
    # terminal's, angle(U + j w1 LT I0) = 0.0454 rad from the operating point
    c = op[0]
    steady = 0.0 if measure == "bus" else np.angle(c.U + 1j * 2 * np.pi * c.f1 * inv.LT * c.current)
    assert measure == "bus" or steady > 0.04
    assert np.abs(sim.angle - steady).max() < 1e-5


@pytest.mark.parametrize("kwargs, match", [({"duration": -1.0}, "duration"),
                                           ({"duration": 0.01, "step": 1e-3}, "step")])
def test_simulation_rejects_bad_input(inv, kwargs, match):
    op = operating_point([(inv, 1)], im.Grid(L=10e-6))
    with pytest.raises(ValueError, match=match):
        simulate_pll(inv, op, **kwargs)
    with pytest.raises(ValueError, match="Td must be positive"):
        simulate_pll(inv.with_delay(0.0), op, 0.01)
    with pytest.raises(ValueError, match="whole multiples"):
        dq_frequency_scan(inv, op, [20.0, 30.5])
