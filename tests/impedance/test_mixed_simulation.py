"""Issue 16, the time domain of a mixed plant: impedance.timedomain.mixed.simulate_plant
(grid-forming and grid-following classes on one bus behind the grid, every controller
sampled) against independent references.

1. Degenerate plants reproduce the simulators written before it: one grid-following
   class without PLL is the exact linear sampled-data circuit map of
   impedance.timedomain.circuit (no code shared) to round-off, with PLL it is
   simulate_pll (a continuous delay) within the sampling's own difference; one
   grid-forming class on a stiff bus is simulate_gfm to round-off.
2. Against the dq small-signal model: the rescued plant (criteria.minimum_count) grows
   one grid-forming unit below the smallest count and decays at it, and a grid-forming
   unit whose power loop the dq poles call unstable grows; the modes fitted to the
   simulated deviation (impedance.timedomain.modes.fit_modes) agree with the dq poles of
   the aggregated plant (impedance.dq_model.dq_population_poles, differential=False).

Tolerances against the dq poles. The sampled controller is not the ``exp(-s Td)`` of the
dq model: the zero-order hold and one period of computation, the pre-warped discrete PR,
the PLL advanced by the trapezoidal rule. For the current loop alone this moves the modes
of the same plant by a few 1/s (test_sampling_moves_the_current_loop_modes: the exact
sampled-data map against the continuous poles, 6 1/s and 0.4 Hz at 473 Hz): a PLL-driven
mode near 300 Hz is allowed RATE_TOL = 6 1/s and 0.5 % of its frequency. The power loop
near 8 Hz is sampled 2500 times per period (the hold's ``(w Ts)^2 / 24`` is 1e-6): what
is left is the fit over three periods of a record with other modes in it, POWER_RATE_TOL
= 0.1 1/s and 0.05 Hz.
"""

import dataclasses
import math

import numpy as np
import pytest

import impedance as im
from criteria import minimum_count
from criteria.dq import dq_verdict
from criteria.hosting import grid_from_ssc
from impedance.dq_model import dq_population_poles, pll_statespace
from impedance.errors import PVHostingError
from impedance.gfm_model import gfm_statespace
from impedance.pll import DCLink
from impedance.powerflow import operating_point
from impedance.timedomain.circuit import CircuitMap
from impedance.timedomain.grid_following import simulate_pll
from impedance.timedomain.grid_forming import simulate_gfm
from impedance.timedomain.mixed import PlantSimulation, simulate_plant
from impedance.timedomain.sampled import growth_rate

RATE_TOL = 6.0            #: [1/s], a PLL-driven mode (module docstring)
FREQ_TOL = 0.005          #: [-], relative
POWER_RATE_TOL = 0.1      #: [1/s], a power-loop mode
POWER_FREQ_TOL = 0.05     #: [Hz]


@pytest.fixture
def inv():
    return im.Inverter.paper().replace(LT=im.load_plant()["LT"])


def _hz(p):
    return abs(p.imag) / (2 * math.pi)


def _stationary(sim_dev, time, w1=2 * math.pi * 50.0):
    return sim_dev * np.exp(1j * w1 * time)


# ---- 1. the degenerate plants ------------------------------------------------------------

def test_grid_following_without_pll_is_the_exact_circuit_map(inv):
    """Two classes without PLL are linear: the deviation after a kick of the grid-side
    currents must be the one-period map of impedance.timedomain.circuit (descriptor form
    of the same circuit solved numerically, its own PR difference equation and command
    queue), applied to the real and imaginary parts. Grid with resistance, unequal counts
    and gains: the bus elimination and the aggregation are what is checked."""
    other = inv.replace(kd=1.2e-3, kp=1.5e-3)
    grid = im.Grid(L=10e-6, R=2e-3)
    kick = np.array([4.0 + 1.5j, -2.0 + 3.0j])
    sim = simulate_plant([(inv, 6), (other, 3)], grid, 0.04, current_kick=kick)
    cm = CircuitMap([(inv, 6.0), (other, 3.0)], grid, inv.Td / 1.5)
    zr, zi = np.zeros(cm.n), np.zeros(cm.n)
    zr[cm.i2], zi[cm.i2] = kick.real, kick.imag
    ref = []
    for _ in sim.time:
        ref.append(zr[cm.i2] + 1j * zi[cm.i2])
        zr, zi = cm.Phi @ zr, cm.Phi @ zi
    ref = np.array(ref).T
    got = _stationary(sim.current_deviation, sim.time)
    assert np.abs(ref).max() > 1.0
    assert np.abs(got - ref).max() < 1e-9 * np.abs(ref).max()


@pytest.mark.slow
@pytest.mark.parametrize("bandwidth", [None, 20.0])
def test_one_grid_following_class_is_simulate_pll(inv, bandwidth):
    """simulate_pll has a CONTINUOUS delay ``exp(-s Td)`` and PLL; the plant simulator a
    sampled current loop and PLL. Their deviations after the same source phase step
    (ramped over the same first 6.25 us step) may differ by what sampling changes: without
    PLL this is the current loop's sampling alone, which the previous test shows is
    exact in the plant simulator; 2.5 % of the peak deviation here, in the fast
    transient (LCL and PR modes of some hundred Hz, moved by a few 1/s). Tolerance 3 %,
    with or without the 20 Hz PLL."""
    model = inv if bandwidth is None else inv.with_pll(bandwidth)
    grid, n = im.Grid(L=10e-6), 10
    op = operating_point([(model, n)], grid)
    dE = op.source * (np.exp(0.01j) - 1)
    sim = simulate_plant([(model, n)], grid, 0.06, phase_step=0.01)
    ref = simulate_pll(model, op, 0.06, count=n, grid=grid, step=sim.step,
                       perturbation=lambda t: np.array([dE * (t > 0), 0.0]))
    every = int(round(sim.Ts / ref.step))
    k = min(sim.time.size, ref.time[::every].size)
    assert np.allclose(ref.time[::every][:k], sim.time[:k], rtol=0, atol=1e-12)
    want = (ref.current[0] - ref.current[1])[::every][:k]
    peak = np.abs(want).max()
    assert peak > 2.0                                               # a real response [A]
    assert np.abs(sim.current_deviation[0, :k] - want).max() < 0.03 * peak
    vwant = (ref.voltage[0] - ref.voltage[1])[::every][:k]
    assert np.abs(sim.voltage_deviation[:k] - vwant).max() < 0.03 * np.abs(vwant).max()
    if bandwidth is not None:                                       # the PLL's angle too
        awant = (ref.angle[0] - ref.angle[1])[::every][:k]
        assert np.abs(awant).max() > 5e-3
        assert np.abs((sim.angle[0] - _baseline_angle(model, grid, n))[:k] - awant).max() \
            < 0.03 * np.abs(awant).max()


def _baseline_angle(model, grid, n):
    return simulate_plant([(model, n)], grid, 0.06, baseline=False).angle[0]


@pytest.mark.parametrize("L, tol", [(0.0, 1e-10), (1e-9, 1e-4)])
def test_one_grid_forming_class_on_a_stiff_grid_is_simulate_gfm(inv, L, tol):
    """The same controller code, but the circuit, the bus elimination, the source and the
    steady state are the plant simulator's own: on a stiff bus (L = 0) they must give
    simulate_gfm's run to round-off; on a 1 nH grid the bus moves by L / (L2 + LT) =
    2.6e-5 of the source's change (measured 1e-5 of the peak deviation: tolerance 1e-4)."""
    unit = inv.with_gfm("droop")
    grid = im.Grid(L=L)
    sim = simulate_plant([(unit, 1)], grid, 0.15, phase_step=0.01)
    U = sim.point.bus
    ref = simulate_gfm(unit, sim.point, 0.15,
                       lambda t: U * (np.exp(0.01j) - 1) * (t > 0) * np.array([[1.0, 0.0]]))
    want = (ref.current[0] - ref.current[1])[::2]                   # its samples
    k = min(want.size, sim.time.size)
    peak = np.abs(want).max()
    assert peak > 50.0
    assert np.abs(sim.current_deviation[0, :k] - want[:k]).max() < tol * peak
    f = ref.frequency[0] - ref.frequency[1]
    got = 2 * math.pi * sim.frequency_deviation[0, :f.size]
    assert np.abs(got - f).max() < max(tol, 1e-9) * np.abs(f).max()


def test_sampling_moves_the_current_loop_modes(inv):
    """The yardstick of RATE_TOL: the exact sampled-data map of the plant without PLL
    (impedance.timedomain.circuit) against the continuous dq poles of the same plant. The
    least-damped current-loop mode (473 Hz in the stationary frame, 423 and 523 Hz in dq)
    moves by a few 1/s and under 1 Hz: sampling matters, within RATE_TOL."""
    grid, n = im.Grid(L=10e-6), 10
    op = operating_point([(inv, n)], grid)
    P = dq_population_poles([(inv, n)], grid, op, "pade6", differential=False)
    cm = CircuitMap([(inv, float(n))], grid, inv.Td / 1.5)
    z = np.linalg.eigvals(cm.Phi)
    s = np.log(z[np.abs(z) > 1e-12].astype(complex)) / (inv.Td / 1.5)
    s = s[(s.imag > 2 * math.pi * 200) & (s.imag < 2 * math.pi * 1000)]
    p_s = s[np.argmax(s.real)]
    dq = P[(P.imag > 2 * math.pi * 200) & (P.imag < 2 * math.pi * 1000)]
    pair = dq[np.argsort(-dq.real)[:2]]                     # the +- 50 Hz images in dq
    assert abs(pair[0].real - pair[1].real) < 1e-6 * abs(pair[0])
    f_c = 0.5 * (_hz(pair[0]) + _hz(pair[1]))
    assert abs(_hz(pair[0]) - _hz(pair[1])) == pytest.approx(100.0, abs=0.01)
    shift = abs(p_s.real - pair[0].real)
    assert 1.0 < shift < RATE_TOL + 0.5
    assert abs(_hz(p_s) - f_c) < 1.0


# ---- 2. against the dq model ---------------------------------------------------------------

def test_differential_false_leaves_out_the_units_against_each_other(inv):
    gfl, gfm = inv.with_pll(100.0), inv.with_gfm("droop")
    pop, grid = [(gfl, 5), (gfm, 5)], grid_from_ssc(15e6)
    op = operating_point(pop, grid)
    full = dq_population_poles(pop, grid, op, "pade6")
    agg = dq_population_poles(pop, grid, op, "pade6", differential=False)
    alone = np.concatenate([pll_statespace(gfl, op, "pade6", index=0).eigenvalues(),
                            gfm_statespace(gfm, op, "pade6", index=1).eigenvalues()])
    assert full.size == agg.size + alone.size
    assert np.allclose(np.sort_complex(full), np.sort_complex(np.concatenate([agg, alone])),
                       rtol=1e-9, atol=1e-6)


def _rescued(inv):
    gfl, gfm = inv.with_pll(100.0), inv.with_gfm("droop")
    grid = grid_from_ssc(15e6)
    M = minimum_count([(gfl, 5)], gfm, grid, n_max=40).count
    return gfl, gfm, grid, M


def _pll_mode(P):
    """The least-damped mode above 100 Hz [1/s]: the PLL-driven one of the rescued plant."""
    osc = P[P.imag > 2 * math.pi * 100]
    return osc[np.argmax(osc.real)]


@pytest.mark.slow
def test_rescued_plant_grows_below_the_minimum_count_and_decays_at_it(inv):
    """Five grid-following inverters with a 100 Hz PLL on 15 MVA, rescued by M droop
    units (M = 5 by criteria.minimum_count). With M - 1 the dq verdict is unstable and the
    least-damped pole of the plant is the PLL-driven one (+17.7 at 297.4 Hz): the
    simulation grows, its dominant mode within RATE_TOL and FREQ_TOL of it. With M the
    verdict is stable: the simulation decays and the same mode (-43.0 at 297.2 Hz) is in
    the record, damped as the dq pole says."""
    gfl, gfm, grid, M = _rescued(inv)
    assert M == 5
    for m, duration, start in ((M - 1, 0.15, 0.02), (M, 0.12, 0.005)):
        pop = [(gfl, 5), (gfm, m)]
        op = operating_point(pop, grid)
        verdict = dq_verdict(pop, grid, operating_point_=op)
        P = dq_population_poles(pop, grid, op, "pade6", differential=False)
        p = _pll_mode(P)
        sim = simulate_plant(pop, grid, duration, op, current_kick=[1.0, -1.0])
        fit = sim.modes(start=start)
        if m < M:
            assert not verdict.stable and p.real > 10 and p.real == P.real.max()
            assert sim.growth() > 10
            got = fit.dominant
        else:
            assert verdict.stable and p.real < -30
            assert sim.growth() < -5
            got = fit.nearest(p)
        assert abs(got.real - p.real) < RATE_TOL, (m, got, p)
        assert abs(_hz(got) - _hz(p)) < FREQ_TOL * _hz(p), (m, got, p)
        # still small signal: the deviation is a small part of the current
        assert np.abs(sim.current_deviation).max() < 0.01 * abs(op[0].current)


def test_a_forward_euler_pll_damps_the_rescued_plant_below_its_minimum_count(inv):
    """The PLL's integration rule moves the PLL-driven mode by tens of 1/s: with forward
    Euler (the reference's angle half a period late) the plant that the dq model (and the
    trapezoidal PLL) call unstable decays. Regression guard of the default rule."""
    gfl, gfm, grid, M = _rescued(inv)
    pop = [(gfl, 5), (gfm, M - 1)]
    sim = simulate_plant(pop, grid, 0.15, current_kick=[1.0, -1.0], pll_rule="euler")
    fit = sim.modes(start=0.02)
    got = fit.nearest(_pll_mode(dq_population_poles(pop, grid, operating_point(pop, grid),
                                                    "pade6", differential=False)))
    assert got.real < -10 and abs(_hz(got) - 297) < 15


@pytest.mark.parametrize("mp, unstable", [(0.10, True), (0.02, False)])
def test_grid_forming_power_loop_against_its_dq_pair(inv, mp, unstable):
    """One droop unit on a stiff 400 MVA grid: with 10 % droop its power loop is
    unstable (the study's DESIGNS), with 2 % stable. The simulation grows or decays and
    its power-loop mode agrees with the dq pair below 15 Hz within POWER_RATE_TOL and
    POWER_FREQ_TOL."""
    unit, grid = inv.with_gfm("droop", mp=mp), grid_from_ssc(400e6)
    op = operating_point([(unit, 1)], grid)
    assert dq_verdict([(unit, 1)], grid, operating_point_=op).stable is not unstable
    P = dq_population_poles([(unit, 1)], grid, op, "pade6")
    pair = P[(P.imag > 0.5) & (P.imag < 2 * math.pi * 15)]
    p = pair[np.argmax(pair.real)]
    sim = simulate_plant([(unit, 1)], grid, 0.3, op, current_kick=1.0)
    rate = sim.growth()
    assert (rate > 2) if unstable else (rate < -2)
    fit = sim.modes(start=0.03, rate=1000.0)
    got = fit.dominant if unstable else fit.nearest(p)
    if unstable:
        assert p.real == P.real.max()
    assert abs(got.real - p.real) < POWER_RATE_TOL, got
    assert abs(_hz(got) - _hz(p)) < POWER_FREQ_TOL, got


@pytest.mark.slow
def test_rescued_plant_at_its_minimum_count_settles_with_its_slowest_mode(inv):
    """At the smallest count the least-damped pole of the aggregated plant is real and
    slow (-2.44 1/s, the grid-forming units' power loop; the dq verdict's -2.39 is the
    units of that class against each other, which the aggregated simulation does not
    hold). After 0.5 s it dominates the record: its fitted rate within 0.05 1/s; the
    envelope's growth_rate (fitted over the last half, 1-1.5 s, where the next mode, -4.69
    1/s, is still e^-2 of it) within 0.3 1/s."""
    gfl, gfm, grid, M = _rescued(inv)
    pop = [(gfl, 5), (gfm, M)]
    op = operating_point(pop, grid)
    P = dq_population_poles(pop, grid, op, "pade6", differential=False)
    slow = P[np.argmax(P.real)]
    assert abs(slow.imag) < 1e-6 and -3 < slow.real < -2
    sim = simulate_plant(pop, grid, 1.5, op, current_kick=[1.0, -1.0], decimate=10)
    fit = sim.modes(start=0.5, rate=400.0, order=8)
    assert abs(fit.dominant.real - slow.real) < 0.05 and _hz(fit.dominant) < 0.01
    late = sim.time > 0.5
    d = sim.deviations()[:, late]
    assert growth_rate(sim.time[late], np.vstack([d.real, d.imag])) == \
        pytest.approx(slow.real, abs=0.3)


# ---- the run itself ------------------------------------------------------------------------

def test_unperturbed_mixed_plant_stays_at_its_operating_point(inv):
    """The continuous steady state under the sampled controllers: a start-up transient of
    4 A (2.6e-3) in the grid-forming class, 0.2 A (1.4e-4) in the grid-following one, the
    PLL's frequency within 0.01 Hz. simulate_gfm starts the same way: a grid-forming unit
    alone on a stiff bus gives its raw run to round-off."""
    pop = [(inv.with_pll(20.0), 4), (inv.with_gfm("vsm"), 2)]
    grid = im.Grid(L=20e-6)
    sim = simulate_plant(pop, grid, 0.05, baseline=False)
    op = sim.point
    for k, tol in ((0, 3e-4), (1, 5e-3)):
        assert np.abs(sim.current[k] - op[k].current).max() < tol * abs(op[k].current)
    assert np.abs(sim.voltage - op.bus).max() < 1e-3 * abs(op.bus)
    assert np.abs(sim.frequency - 50.0).max() < 0.02
    assert sim.current_deviation is None and sim.disturbance == "none"
    assert sim.kinds == ("grid-following", "grid-forming") and sim.counts == (4.0, 2.0)
    # without a disturbance the two runs are the same run
    same = simulate_plant(pop, grid, 0.01)
    assert np.all(same.current_deviation == 0) and np.all(same.frequency_deviation == 0)
    unit = inv.with_gfm("vsm")
    alone = simulate_plant([(unit, 1)], im.Grid(L=0.0), 0.03, baseline=False)
    ref = simulate_gfm(unit, alone.point, 0.03)
    k = min(alone.time.size, ref.current[0, ::2].size)
    assert np.abs(alone.current[0, :k] - ref.current[0, ::2][:k]).max() < 1e-9 * 1560
    assert np.abs(alone.current[0] - alone.point[0].current).max() > 1.0


def test_result_is_immutable(inv):
    sim = simulate_plant([(inv.with_gfm("droop"), 1)], im.Grid(L=1e-5), 0.002, current_kick=1.0)
    assert isinstance(sim, PlantSimulation)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sim.Ts = 1.0
    with pytest.raises(ValueError):
        sim.current[0, 0] = 0.0
    assert sim.disturbance.startswith("grid-side current kick")


@pytest.mark.parametrize("kwargs, words", [
    ({"duration": 0.0}, ["duration", "0.0", "positive"]),
    ({"duration": 20.0}, ["duration", "20.0", "at most 10"]),
    ({"substeps": 7}, ["substeps", "7", "even"]),
    ({"substeps": 2.5}, ["substeps", "2.5", "whole"]),
    ({"decimate": 0}, ["decimate", "0"]),
    ({"pll_rule": "rk4"}, ["pll_rule", "rk4", "trapezoidal", "euler"]),
    ({"phase_step": 4.0}, ["phase_step", "4.0", "rad"]),
    ({"current_kick": [1.0, 2.0, 3.0]}, ["current_kick", "one number per class (2)"]),
    ({"source_step": float("nan")}, ["source_step", "finite"]),
])
def test_bad_input_names_parameter_value_and_expectation(inv, kwargs, words):
    pop = [(inv.with_pll(20.0), 2), (inv.with_gfm("droop"), 1)]
    args = {"duration": 0.01, **kwargs}
    with pytest.raises(ValueError) as exc:
        simulate_plant(pop, im.Grid(L=1e-5), **args)
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))


def test_bad_population_and_point(inv):
    grid = im.Grid(L=1e-5)
    with pytest.raises(TypeError, match="population"):
        simulate_plant("inverters", grid, 0.01)
    with pytest.raises(TypeError, match=r"population\[0\]"):
        simulate_plant([(object(), 1)], grid, 0.01)
    with pytest.raises(ValueError, match="at least one"):
        simulate_plant([], grid, 0.01)
    with pytest.raises(ValueError, match=r"population\[0\] count must be positive"):
        simulate_plant([(inv, 0)], grid, 0.01)
    with pytest.raises(ValueError, match=r"population\[1\] Td must equal .* 7\.5e-05 s"):
        simulate_plant([(inv, 1), (inv.with_delay(60e-6), 1)], grid, 0.01)
    with pytest.raises(ValueError, match="Td must be positive"):
        simulate_plant([(inv.with_delay(0.0), 1)], grid, 0.01)
    dc = inv.with_pll(20.0).replace(dc_link=DCLink(C=0.01, kp=0.05, ki=2.0))
    with pytest.raises(ValueError, match="dc_link"):
        simulate_plant([(dc, 1)], grid, 0.01)
    with pytest.raises(ValueError, match="must be a Grid"):
        simulate_plant([(inv, 1)], 1e-5, 0.01)
    op = operating_point([(inv, 2)], grid)
    with pytest.raises(ValueError, match="counts"):
        simulate_plant([(inv, 3)], grid, 0.01, op)
    with pytest.raises(ValueError, match="power flow on this grid"):
        simulate_plant([(inv, 2)], im.Grid(L=2e-5), 0.01, op)
    with pytest.raises(TypeError, match="OperatingPoint"):
        simulate_plant([(inv, 2)], grid, 0.01, op[0])
    with pytest.raises(PVHostingError, match="baseline=True"):
        simulate_plant([(inv, 2)], grid, 0.002, baseline=False).modes()
