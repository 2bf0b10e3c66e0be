"""Tests of the exact sampled-data model (impedance/sampled.py, issue 5).

Expected values come from closed forms derived here (first-order plant with
a delayed ZOH, the bilinear transform's frequency warping), from the
circuit's defining equations, from the continuous model of eqs. 7-9 and from
an independent brute-force time-domain simulation written in this file.
"""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from impedance import Grid, Inverter, norton
from impedance.sampled import (DISCRETIZATIONS, alone_model, closed_loop_matrix, delay_split,
                               expm_batch, held_input_map, plant_matrices, pr_discrete,
                               sampled_admittance, sampled_model, sampling_period,
                               transition_family)

TS = 50e-6
US = 1e-6


@pytest.fixture
def inv():
    return Inverter.paper()


# --- delay split ---------------------------------------------------------------------------

@pytest.mark.parametrize("Td, lam, d, mu", [(75e-6, 1.0, 1, 0.0), (67.5e-6, 0.85, 0, 0.85),
                                            (82.5e-6, 1.15, 1, 0.15), (72e-6, 0.94, 0, 0.94),
                                            (79.5e-6, 1.09, 1, 0.09), (25e-6, 0.0, 0, 0.0),
                                            (140e-6, 2.3, 2, 0.3), (125e-6, 2.0, 2, 0.0)])
def test_delay_split(Td, lam, d, mu):
    s = delay_split(Td, TS)
    assert s.d == d
    assert s.lam == pytest.approx(lam, abs=1e-12)
    assert s.mu == pytest.approx(mu, abs=1e-12)
    assert 0 <= s.mu < 1


def test_delay_split_rejects_negative_lambda():
    with pytest.raises(ValueError, match=r"Td = 2e-05.*Ts = 5e-05"):
        delay_split(20e-6, TS)


def test_default_sampling_period_is_the_plants():
    assert sampling_period() == pytest.approx(50e-6, rel=1e-12)
    with pytest.raises(ValueError, match="Ts"):
        sampling_period(-1.0)


# --- known answer: first-order plant with a delayed ZOH -------------------------------------

@pytest.mark.parametrize("lam", [0.0, 0.4, 0.85, 1.0, 1.15, 2.3])
def test_first_order_plant_with_delayed_hold(lam):
    """dx/dt = -a x + b u, u held and applied lam*Ts after the sample, u_k = -g x_k.

    Over one period (d = floor(lam), mu = lam - d): x holds u_{k-d-1} for
    mu*Ts, then u_{k-d} for (1-mu)*Ts, so
    x_{k+1} = p x_k + g0 u_{k-d} + g1 u_{k-d-1}, p = exp(-a Ts),
    g0 = b (1 - exp(-a (1-mu) Ts))/a, g1 = b exp(-a (1-mu) Ts)(1 - exp(-a mu Ts))/a.
    With u_k = -g x_k the poles are the roots of
    z^(d+2) - p z^(d+1) + g g0 z + g g1 = 0  (mu > 0), or
    z^(d+1) - p z^d + g g0 = 0               (mu = 0).
    """
    a, b, g, Ts = 3000.0, 2.0e3, 1.2, TS
    d = int(math.floor(lam))
    mu = lam - d
    p = math.exp(-a * Ts)
    g0 = b * (1 - math.exp(-a * (1 - mu) * Ts)) / a
    g1 = b * math.exp(-a * (1 - mu) * Ts) * (1 - math.exp(-a * mu * Ts)) / a
    held = held_input_map([[-a]], [[b]], Ts, [lam])
    assert held.F[0, 0] == pytest.approx(p, rel=1e-13)
    assert held.G[d][0, 0] == pytest.approx(g0, rel=1e-12)
    if mu > 0:
        assert held.G[d + 1][0, 0] == pytest.approx(g1, rel=1e-12)
        poly = np.zeros(d + 3)
        poly[0], poly[1] = 1.0, -p
        poly[-2] += g * g0
        poly[-1] += g * g1
    else:
        poly = np.zeros(d + 2)
        poly[0], poly[1] = 1.0, -p
        poly[-1] += g * g0
    expected = np.sort_complex(np.roots(poly))
    Phi = closed_loop_matrix(held, np.zeros((0, 0)), np.zeros((0, 1)), [[-g]], np.zeros((1, 0)))
    got = np.sort_complex(np.linalg.eigvals(Phi))
    got = got[np.abs(got) > 1e-12] if mu == 0 and d == 0 else got
    assert got.shape == expected.shape
    assert np.allclose(got, expected, atol=1e-10)


def test_expm_batch_matches_scipy():
    rng = np.random.default_rng(1)
    M = rng.normal(size=(7, 9, 9)) * np.array([0.01, 0.3, 1.0, 3.0, 10.0, 30.0, 0.0])[:, None, None]
    for m, e in zip(M, expm_batch(M)):
        assert np.allclose(e, expm(m), rtol=1e-12, atol=1e-12 * np.abs(expm(m)).max())


# --- PR discretization ----------------------------------------------------------------------

def _freq(pr, z):
    return (pr.C @ np.linalg.solve(z * np.eye(2) - pr.A, pr.B) + pr.D)[0, 0]


def _Gc(inv, s):
    return inv.kp + 2 * inv.kr * inv.omega_i * s / (s**2 + 2 * inv.omega_i * s + inv.omega_0**2)


def test_pr_prewarp_puts_the_resonance_exactly_at_omega0(inv):
    """A bilinear map s = K (z-1)/(z+1) gives Gd(exp(j w Ts)) = Gc(j K tan(w Ts/2)).
    Pre-warped K = w0/tan(w0 Ts/2): Gd(exp(j w0 Ts)) = Gc(j w0) = kp + kr exactly;
    plain Tustin K = 2/Ts moves the peak to w = (2/Ts) atan(w0 Ts/2)."""
    Ts = TS
    w0 = inv.omega_0
    pw = pr_discrete(inv, Ts, "tustin_prewarp")
    tu = pr_discrete(inv, Ts, "tustin")
    K = w0 / math.tan(w0 * Ts / 2)
    for w in (0.3 * w0, w0, 2 * np.pi * 300, 2 * np.pi * 3000):
        z = np.exp(1j * w * Ts)
        assert _freq(pw, z) == pytest.approx(_Gc(inv, 1j * K * math.tan(w * Ts / 2)), rel=1e-9)
        assert _freq(tu, z) == pytest.approx(_Gc(inv, 1j * (2 / Ts) * math.tan(w * Ts / 2)),
                                             rel=1e-9)
    assert _freq(pw, np.exp(1j * w0 * Ts)) == pytest.approx(inv.kp + inv.kr, rel=1e-10)
    # plain Tustin: exactly kp + kr at the warped frequency, and below it at w0
    wp = (2 / Ts) * math.atan(w0 * Ts / 2)
    assert _freq(tu, np.exp(1j * wp * Ts)) == pytest.approx(inv.kp + inv.kr, rel=1e-10)
    assert abs(_freq(tu, np.exp(1j * w0 * Ts))) < inv.kp + inv.kr - 1e-6
    assert w0 - wp == pytest.approx(w0 * (w0 * Ts) ** 2 / 12, rel=1e-2)


def test_unknown_discretization_is_rejected(inv):
    with pytest.raises(ValueError, match="tustin_prewarp"):
        pr_discrete(inv, TS, "zoh")
    assert set(DISCRETIZATIONS) == {"tustin_prewarp", "tustin"}


# --- the continuous plant and the bus elimination -------------------------------------------

def test_bus_elimination_satisfies_the_circuit_equations(inv):
    """u_bus = u_g + R i_g + L di_g/dt, i_g = sum N_k i2_k, and
    (L2 + LT) di2_k/dt = uc_k - u_bus, checked on random states."""
    pop = [(inv.replace(LT=20e-6), 3.0), (inv.with_delay(82.5e-6).replace(L2=25e-6), 11.5)]
    grid = Grid(L=38e-6, R=0.02)
    plant = plant_matrices(pop, grid)
    rng = np.random.default_rng(0)
    N = np.array([n for _, n in pop])
    for _ in range(5):
        x = rng.normal(size=6) * 100
        v = rng.normal(size=2) * 300
        ug = rng.normal() * 200
        xdot = plant.A @ x + plant.B @ v + plant.Bg * ug
        ubus = plant.bus @ x + plant.bus_g * ug
        i2, di2 = x[[2, 5]], xdot[[2, 5]]
        assert ubus == pytest.approx(ug + grid.R * N @ i2 + grid.L * N @ di2, rel=1e-12)
        for k, (c, _) in enumerate(pop):
            assert (c.L2 + c.LT) * di2[k] == pytest.approx(x[3 * k + 1] - ubus, rel=1e-12)
            assert c.L1 * xdot[3 * k] == pytest.approx(v[k] - x[3 * k + 1], rel=1e-12)
            assert c.Cf * xdot[3 * k + 1] == pytest.approx(x[3 * k] - x[3 * k + 2], rel=1e-12)


def _eig(Phi):
    e = np.linalg.eigvals(Phi)
    return np.sort_complex(e[np.abs(e) > 1e-9])


def test_stiff_bus_decouples_the_classes(inv):
    """With L = R = 0 the bus is u_g: the population's eigenvalues are those of its
    inverters alone."""
    a, b = inv.with_delay(67.5e-6), inv.with_delay(82.5e-6)
    got = _eig(sampled_model([(a, 7), (b, 300)], Grid(L=0.0)).Phi)
    expected = np.sort_complex(np.concatenate([_eig(alone_model(a).Phi), _eig(alone_model(b).Phi)]))
    assert np.allclose(got, expected, atol=1e-9)


def test_splitting_a_class_adds_the_alone_modes(inv):
    """(inv, 3) + (inv, 7) is (inv, 10) plus the differential mode of the two
    subclasses, which is the inverter alone."""
    grid = Grid(L=38e-6)
    got = _eig(sampled_model([(inv, 3), (inv, 7)], grid).Phi)
    expected = np.sort_complex(np.concatenate([_eig(sampled_model([(inv, 10)], grid).Phi),
                                               _eig(alone_model(inv).Phi)]))
    assert got.shape == expected.shape
    # match each expected eigenvalue to the nearest computed one
    for e in expected:
        assert np.min(np.abs(got - e)) < 1e-7


def test_transition_family_matches_single_models(inv):
    base = [(inv.with_delay(67.5e-6), 6), (inv.with_delay(82.5e-6), 2)]
    added = inv.with_delay(79.5e-6)
    counts = [0.0, 3.5, 40.0, 1200.0]
    fam = transition_family(base + [(added, 1)], Grid(L=38e-6), 2, counts)
    for n, Phi in zip(counts, fam):
        single = sampled_model(base + [(added, n)], Grid(L=38e-6)).Phi
        assert np.allclose(Phi, single, rtol=1e-12, atol=1e-12)


def test_state_layout(inv):
    m = sampled_model([(inv.with_delay(67.5e-6), 2), (inv.with_delay(82.5e-6), 3)], Grid(38e-6))
    # plant 3+3, PR 2+2, delay line 1 (d=0, mu>0) + 2 (d=1, mu>0)
    assert m.Phi.shape == (13, 13)
    assert m.labels[:3] == ("i1[0]", "uc[0]", "i2[0]")
    assert m.labels[-3:] == ("c[0](k-1)", "c[1](k-1)", "c[1](k-2)")
    assert list(m.i2) == [2, 5]


# --- frequency response -------------------------------------------------------------------

@pytest.mark.parametrize("Td", [67.5e-6, 75e-6, 82.5e-6])
@pytest.mark.parametrize("LT", [0.0, 20.9e-6])
def test_sampled_admittance_matches_continuous_Y_pv_at_low_frequency(inv, Td, LT):
    """The continuous model is the sampled one with exp(-s Td) for sampler, delay and
    ZOH; well below f_s/2 they agree: < 1.5 % up to 300 Hz, < 5 % up to 2 kHz."""
    i = inv.with_delay(Td).replace(LT=LT)
    f = np.geomspace(5.0, 2000.0, 120)
    ratio = sampled_admittance(i, f) / norton(i, 2j * np.pi * f).Y_pv
    err = np.abs(ratio - 1)
    assert err[f <= 300].max() < 0.015
    assert err.max() < 0.05


def test_sampled_admittance_against_brute_force_time_domain():
    """An independent simulation (own PR discretization, own delay bookkeeping,
    exact substeps) driven by u_bus = cos(w t); the fundamental of i2 is fitted by
    least squares over whole periods of w and of the sampling."""
    from scipy.signal import cont2discrete
    inv = Inverter.paper().with_delay(67.5e-6)             # lambda = 0.85: d = 0, mu = 0.85
    Ts, f = TS, 250.0
    w = 2 * np.pi * f
    nsub, isw = 20, 17                                     # switch at mu*Ts = 17/20 Ts
    L1, L2, Cf = inv.L1, inv.L2, inv.Cf
    M = np.zeros((6, 6))                                   # x (3), cos, sin, v
    M[:3, :3] = [[0, -1 / L1, 0], [1 / Cf, 0, -1 / Cf], [0, 1 / L2, 0]]
    M[2, 3] = -1 / L2                                      # u_bus = cos(w t)
    M[0, 5] = 1 / L1
    M[3, 4], M[4, 3] = -w, w
    Esub = expm(M * Ts / nsub)
    Ea, Eb = np.linalg.matrix_power(Esub, isw), np.linalg.matrix_power(Esub, nsub - isw)
    w0 = inv.omega_0
    K = w0 / math.tan(w0 * Ts / 2)
    Ad, Bd, Cd, Dd, _ = cont2discrete((np.array([[0, 1], [-w0**2, -2 * inv.omega_i]]),
                                       np.array([[0], [1]]),
                                       np.array([[0, 2 * inv.kr * inv.omega_i]]),
                                       np.array([[inv.kp]])), 2 / K, method="bilinear")
    y = np.zeros(6)
    y[3] = 1.0
    xi = np.zeros(2)
    prev = 0.0
    periods, keep = 32000, 80                              # 1.6 s: slowest mode -15.6/s dies
    t_rec, i_rec = [], []
    for k in range(periods):
        e, ic = -y[2], y[0] - y[2]
        c = inv.kpwm * ((Cd @ xi)[0] + Dd[0, 0] * e - inv.kd * ic)
        xi = Ad @ xi + Bd[:, 0] * e
        if k < periods - keep:
            y[5] = prev
            y = Ea @ y
            y[5] = c
            y = Eb @ y
        else:
            for j in range(nsub):
                y[5] = prev if j < isw else c
                t_rec.append((k * nsub + j) * Ts / nsub)
                i_rec.append(y[2])
                y = Esub @ y
        prev = c
    t = np.array(t_rec)
    a, b = np.linalg.lstsq(np.column_stack([np.cos(w * t), np.sin(w * t)]), np.array(i_rec),
                           rcond=None)[0]
    brute = -(a - 1j * b)
    assert sampled_admittance(inv, [f])[0] == pytest.approx(brute, rel=1e-6)


def test_sampled_admittance_rejects_frequencies_beyond_nyquist(inv):
    with pytest.raises(ValueError, match="f_s/2"):
        sampled_admittance(inv, [100.0, 10e3])
    with pytest.raises(ValueError, match="frequency"):
        sampled_admittance(inv, [-5.0])


# --- bad input ----------------------------------------------------------------------------

def test_bad_input(inv):
    g = Grid(L=38e-6)
    with pytest.raises(ValueError, match="empty"):
        sampled_model([], g)
    with pytest.raises(ValueError, match="count"):
        sampled_model([(inv, -1)], g)
    with pytest.raises(ValueError, match="Inverter"):
        sampled_model([("inv", 1)], g)
    with pytest.raises(ValueError, match="grid"):
        sampled_model([(inv, 1)], 38e-6)
    with pytest.raises(ValueError, match="Td"):
        sampled_model([(inv.with_delay(10e-6), 1)], g)
    with pytest.raises(ValueError, match="discretization"):
        sampled_model([(inv, 1)], g, discretization="euler")
    with pytest.raises(ValueError, match="index"):
        transition_family([(inv, 1)], g, 1, [1.0])
    with pytest.raises(ValueError, match="counts"):
        transition_family([(inv, 1)], g, 0, [-1.0])
    with pytest.raises(ValueError, match="lam"):
        held_input_map([[-1.0]], [[1.0]], TS, [-0.1])
