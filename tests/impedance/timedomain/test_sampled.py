"""Tests of the sampled-data time-domain simulation (impedance/timedomain/sampled.py, issue 5).

The growth rate fitted to the simulated deviation is compared with the
eigenvalue of largest modulus of the criteria's sampled verdict (a second
model: aggregated classes plus the inverter alone for the differential
modes, where the simulation splits each class into a tagged inverter and the
rest).
"""

import math

import numpy as np
import pytest

from criteria.sampled import sampled_verdict
from impedance import Grid, Inverter
from impedance.dataset import validate_dataset
from impedance.timedomain.sampled import growth_rate, rated_current, simulate

GRID = Grid(L=38e-6)


@pytest.fixture
def inv():
    return Inverter.paper()


def test_rated_current_of_the_paper_inverter():
    # 500 kW at 156 V rms phase (270 V line to line): I = 500e3 / (3 * 156) rms
    assert rated_current(500e3) == pytest.approx(math.sqrt(2) * 500e3 / (3 * 156.0), rel=1e-12)
    assert rated_current(500e3) == pytest.approx(1511, abs=1)


@pytest.mark.parametrize("sigma, f", [(-20.0, 230.0), (6.0, 3300.0), (-3.0, 0.0)])
def test_growth_rate_of_a_known_signal(sigma, f):
    t = np.arange(0, 0.8, 50e-6)
    x = np.exp(sigma * t) * np.cos(2 * np.pi * f * t + 0.3) + 0.3 * np.exp(-400 * t)
    assert growth_rate(t, x) == pytest.approx(sigma, rel=0.02, abs=0.05)


def test_steady_state_without_disturbance(inv):
    ds = simulate([(inv, 5)], GRID, 0.04, disturbance=0.0)
    validate_dataset(ds)
    assert ds.attrs["pvhosting_kind"] == "simulation"
    assert ds["elapsed_time"].attrs["units"] == "s"
    i_s = ds["i_s"].values[0]
    assert np.max(np.abs(ds["i_s_deviation"].values)) < 1e-6
    # periodic at 50 Hz (400 samples), amplitude close to the rated reference
    assert np.allclose(i_s[400:800], i_s[:400], atol=1e-6)
    assert np.max(np.abs(i_s)) == pytest.approx(rated_current(inv.rating), rel=2e-3)
    assert np.max(np.abs(ds["u_g"].values)) == pytest.approx(math.sqrt(2) * 156, rel=1e-4)
    assert ds.attrs["status"] == "no disturbance"


def test_stable_case_decays_at_the_predicted_rate(inv):
    pop = [(inv, 5)]
    ds = simulate(pop, GRID, 0.5)
    v = sampled_verdict(pop, GRID)
    assert v.stable and ds.attrs["status"].startswith("stable")
    assert ds.attrs["growth_rate_predicted"] == pytest.approx(v.rate, rel=1e-9)
    assert ds.attrs["growth_rate_estimate"] == pytest.approx(v.rate, rel=0.03)
    assert not np.any(np.isnan(ds["i_s"].values))


def test_unstable_case_grows_at_the_predicted_rate(inv):
    pop = [(inv.with_delay(82.5e-6), 23)]                 # inside 9.46 < N < 791.6
    ds = simulate(pop, GRID, 1.5)
    v = sampled_verdict(pop, GRID)
    assert not v.stable and v.dominant_mode == "aggregate"
    assert ds.attrs["status"].startswith("unstable, grew by")
    assert ds.attrs["growth_rate_estimate"] == pytest.approx(v.rate, rel=0.03)
    assert ds.attrs["frequency_predicted"] == pytest.approx(v.frequency, rel=1e-9)


def test_differential_instability_is_seen_and_stops_at_the_bound(inv):
    """Three 90-us inverters: the aggregate loop is stable on this grid but the
    inverter alone is not; the tagged inverter's current shows it."""
    pop = [(inv.with_delay(90e-6), 3)]
    v = sampled_verdict(pop, GRID)
    assert v.dominant_mode == "differential[0]" and not v.alone_stable[0]
    ds = simulate(pop, GRID, 0.5, bound=5000.0)
    validate_dataset(ds)
    assert ds.attrs["stopped_at_bound"] == 1
    assert ds.attrs["steps"] < ds.attrs["steps_requested"]
    assert ds.attrs["status"].startswith("unstable, grew by")
    assert "in " in ds.attrs["status"] and "bound" in ds.attrs["status"]
    for name in ("i_s", "i_s_deviation", "u_bus", "u_g"):
        assert not np.any(np.isnan(ds[name].values))
    assert np.max(np.abs(ds["i_s"].values[:, -1])) > 5000.0
    assert np.max(np.abs(ds["i_s"].values[:, :-1])) <= 5000.0
    assert ds.attrs["growth_rate_estimate"] == pytest.approx(v.rate, rel=0.03)


def test_three_classes(inv):
    pop = [(inv.with_delay(67.5e-6), 2), (inv, 6), (inv.with_delay(82.5e-6), 3)]
    ds = simulate(pop, GRID, 0.05, disturbance=[1.0, 0.0, 2.0])
    assert ds["i_s"].shape == (3, 1001)
    assert list(ds["count"].values) == [2, 6, 3]
    assert np.allclose(ds["Td"].values, [67.5e-6, 75e-6, 82.5e-6])
    assert ds.attrs["growth_rate_predicted"] == pytest.approx(sampled_verdict(pop, GRID).rate,
                                                              rel=1e-9)


def test_bad_input(inv):
    with pytest.raises(ValueError, match="duration"):
        simulate([(inv, 1)], GRID, 0.0)
    with pytest.raises(ValueError, match="duration"):
        simulate([(inv, 1)], GRID, -1.0)
    with pytest.raises(ValueError, match="Ts"):
        simulate([(inv, 1)], GRID, 0.1, Ts=0.0)
    with pytest.raises(ValueError, match="40000000 sampling periods"):
        simulate([(inv, 1)], GRID, 2000.0)
    with pytest.raises(ValueError, match="empty"):
        simulate([], GRID, 0.1)
    with pytest.raises(ValueError, match="empty"):
        simulate([(inv, 0)], GRID, 0.1)
    with pytest.raises(ValueError, match="Td"):
        simulate([(inv.with_delay(10e-6), 1)], GRID, 0.1)
    with pytest.raises(ValueError, match="disturbance"):
        simulate([(inv, 1)], GRID, 0.1, disturbance=[1.0, 2.0])
    with pytest.raises(ValueError, match="bound"):
        simulate([(inv, 1)], GRID, 0.1, bound=-1.0)


# --- block stepping and the independent circuit integrator (impedance/timedomain/circuit.py) ---

from impedance.timedomain.circuit import circuit_map, circuit_run, propagate  # noqa: E402


def test_block_stepping_equals_one_step_stepping(inv):
    """Blocks of precomputed powers against one-step stepping in extended precision.

    The map is far from normal (its delay and PR memory states make nilpotent
    blocks, condition number ~1e20), so the products rows Phi^i round a little
    worse than one step at a time: measured 7e-12 of the largest output after
    1000 periods (one step at a time in float64: 2e-13)."""
    cm = circuit_map([(inv.with_delay(67.5e-6), 8), (inv.with_delay(82.5e-6), 30)], GRID, 50e-6)
    z = np.zeros(cm.n)
    z[cm.i2] = 1.0
    rows = np.eye(cm.n)[cm.i2]
    # the map is the step itself (linear): one step of each agrees to round-off
    assert np.allclose(cm.step(z[:, None])[:, 0], cm.Phi @ z, rtol=0, atol=1e-14)
    Y, stopped = propagate(cm.Phi, z, rows, 1000, block=64)
    P, zl = cm.Phi.astype(np.longdouble), z.astype(np.longdouble)
    ref = [rows @ zl]
    for _ in range(1000):
        zl = P @ zl
        ref.append(rows @ zl)
    ref = np.array(ref, dtype=float)
    assert not stopped and Y.shape == ref.shape
    assert np.max(np.abs(Y - ref)) <= 2e-11 * np.max(np.abs(ref))
    Y1, _ = propagate(cm.Phi, z, rows, 1000, block=1)       # block of one: plain stepping
    assert np.max(np.abs(Y1 - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_propagate_stops_after_the_bound():
    Phi = np.array([[1.1]])
    Y, stopped = propagate(Phi, np.array([1.0]), np.eye(1), 100, block=8, bound=2.0)
    assert stopped and Y[-1, 0] > 2.0 and np.all(Y[:-1, 0] <= 2.0)
    assert Y[-1, 0] == pytest.approx(1.1 ** 8)            # 1.1^8 = 2.14 is the first past 2


def test_circuit_map_of_an_lc_circuit_by_hand(inv):
    """No controller gain, stiff bus: i2 after one period follows the undamped LCL
    resonance, omega = sqrt((L1 + L2) / (L1 L2 Cf)) (closed form)."""
    inv0 = inv.replace(kp=0.0, kr=0.0, kd=0.0)
    cm = circuit_map([(inv0, 0.0)], Grid(L=0.0), 50e-6)
    ev = np.linalg.eigvals(cm.Phi)
    w = math.sqrt((inv.L1 + inv.L2) / (inv.L1 * inv.L2 * inv.Cf))
    ev = ev[np.abs(ev) > 0.5]                    # drop the memory states' zeros
    top = ev[np.argmax(np.abs(np.angle(ev)))]
    assert abs(top) == pytest.approx(1.0, abs=1e-12)
    assert abs(np.angle(top)) == pytest.approx(w * 50e-6, rel=1e-12)


@pytest.mark.parametrize("pop", [
    [(Inverter.paper(), 5)],                                            # decays (PR mode)
    [(Inverter.paper().with_delay(82.5e-6), 23)],                       # grows, aggregate
    [(Inverter.paper().with_delay(67.5e-6), 8), (Inverter.paper(), 30)],
    [(Inverter.paper().with_delay(90e-6), 3)],                          # differential mode
])
def test_circuit_run_rate_equals_the_sampled_verdict(pop):
    """Two discretizations of one circuit sharing no code: same dominant eigenvalue."""
    r = circuit_run(pop, GRID, 50e-6, 0.5)
    v = sampled_verdict(pop, GRID)
    assert r["rate_map"] == pytest.approx(v.rate, rel=1e-8, abs=1e-7)
    assert r["frequency_map"] == pytest.approx(v.frequency, rel=1e-8, abs=1e-6)
    assert growth_rate(r["time"], r["i2"]) == pytest.approx(v.rate, rel=0.03)


def test_circuit_run_bad_input(inv):
    with pytest.raises(ValueError, match="Td"):
        circuit_run([(inv.with_delay(10e-6), 1)], GRID, 50e-6, 0.1)
    with pytest.raises(ValueError, match="duration"):
        circuit_run([(inv, 1)], GRID, 50e-6, 0.0)
    with pytest.raises(ValueError, match="disturbance"):
        circuit_run([(inv, 1)], GRID, 50e-6, 0.1, disturbance=0.0)
    with pytest.raises(ValueError, match="grid"):
        circuit_run([(inv, 1)], 38e-6, 50e-6, 0.1)
