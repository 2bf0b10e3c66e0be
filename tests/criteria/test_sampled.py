"""Tests of the exact sampled-data verdict (criteria/sampled.py, issue 5).

Second criteria used here:

* the closed-loop poles of the *continuous* model (eqs. 7-9 with a Pade (6,6)
  delay), as roots of the characteristic polynomial built in this file from
  the circuit equations; the two models differ near boundaries only, so
  populations far from them must get the same verdict;
* the frequency-domain Nyquist condition with the sampled-data admittance,
  ``N = -(1 + Z_g sum_base N_k Y_k) / (Z_g Y_added)`` real at a crossing;
* the known results: the inverter alone is stable at 75 us and unstable at
  90 us (eq. 11: below 85.5 us); on Grid(L = 38 uH) at 75 us, N = 10 stable,
  100 unstable, 1000 stable (Table II: 2N < 20 or 2N > 708).
"""

import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial as P
from scipy.optimize import brentq

from criteria.sampled import (SampledVerdict, alone_eigenvalues, sampled_critical_counts,
                              sampled_delay_limit, sampled_verdict)
from impedance import Grid, Inverter
from impedance.delay import pade_coefficients
from impedance.norton_model import grid_impedance
from impedance.sampled import sampled_admittance

US = 1e-6
GRID = Grid(L=38e-6)
W = 1e4          # frequency scale of the polynomials [rad/s]: s = W * x


@pytest.fixture
def inv():
    return Inverter.paper()


# --- the continuous model as polynomials (independent of the package's code) ------------------

def _norton_polys(inv, order=6):
    """Y_pv = num/den of eqs. 7, 9 with the Pade delay, as polynomials in x = s/W."""
    s = P([0.0, W])
    pn, pd = pade_coefficients(order)
    num_d = sum(c * (s * inv.Td) ** k for k, c in enumerate(pn))
    den_d = sum(c * (s * inv.Td) ** k for k, c in enumerate(pd))
    kpwm = inv.Vdc / 2
    wr2 = 1 / (inv.L2 * inv.Cf)
    wres2 = (inv.L1 + inv.L2) / (inv.L1 * inv.L2 * inv.Cf)
    r = s**2 + 2 * inv.omega_i * s + inv.omega_0**2
    gc_num = inv.kp * r + 2 * inv.kr * inv.omega_i * s              # Gc = gc_num / r
    # eq. 9 with Gs = kpwm num_d/den_d, multiplied through by den_d * r
    den = (inv.L1 * s**3 + inv.L1 * wres2 * s) * den_d * r \
        + kpwm * num_d * (inv.kd * s**2 * r + wr2 * gc_num)
    num = ((inv.L1 / inv.L2) * s**2 + wr2) * den_d * r + (inv.kd * kpwm / inv.L2) * num_d * s * r
    return num, den + inv.LT * s * num                                # eq. 7


def _max_real_part(poly):
    return float(np.max(poly.roots().real)) * W


def continuous_stable(population, grid):
    """Closed-loop poles of 1 + Z_g sum N_k Y_pv,k = 0, plus the inverter alone for
    classes with N_k > 1."""
    s = P([0.0, W])
    zg = grid.R + grid.L * s
    polys = [_norton_polys(i) for i, _ in population]
    char = P([1.0])
    for _, d in polys:
        char = char * d
    for k, (n, _) in enumerate(polys):
        term = population[k][1] * zg * n
        for j, (_, d) in enumerate(polys):
            if j != k:
                term = term * d
        char = char + term
    stable = _max_real_part(char / np.max(np.abs(char.coef))) < 0
    for (i, count), (_, d) in zip(population, polys):
        if count > 1:
            stable = stable and _max_real_part(d / np.max(np.abs(d.coef))) < 0
    return stable


def test_polynomials_reproduce_eq11(inv):
    """The test's own continuous model: alone stable at 75 us, unstable at 90 us."""
    assert _max_real_part(_norton_polys(inv.with_delay(75 * US))[1]) < 0
    assert _max_real_part(_norton_polys(inv.with_delay(90 * US))[1]) > 0


# --- known results ------------------------------------------------------------------------

def test_inverter_alone(inv):
    assert sampled_verdict([(inv.with_delay(75 * US), 1)], Grid(L=0.0)).stable
    v = sampled_verdict([(inv.with_delay(90 * US), 1)], Grid(L=0.0))
    assert not v.stable
    assert v.frequency == pytest.approx(3300, rel=0.05)       # the LCL resonance region


@pytest.mark.parametrize("count, stable", [(10, True), (100, False), (1000, True)])
def test_table2_population_at_75us(inv, count, stable):
    v = sampled_verdict([(inv, count)], GRID)
    assert isinstance(v, SampledVerdict)
    assert v.stable is stable
    assert v.method == "sampled" and v.Ts == pytest.approx(50e-6)


def test_verdict_evidence(inv):
    v = sampled_verdict([(inv, 100)], GRID)
    assert v.spectral_radius == pytest.approx(abs(v.dominant))
    assert v.spectral_radius == pytest.approx(np.max(np.abs(v.eigenvalues)))
    assert v.rate == pytest.approx(math.log(abs(v.dominant)) / v.Ts)
    assert v.frequency == pytest.approx(np.angle(v.dominant) / (2 * np.pi * v.Ts))
    assert 0 < v.frequency < 0.5 / v.Ts
    assert v.rate > 0 and v.dominant_mode == "aggregate"
    assert v.alone_stable == (True,) and v.counts == (100.0,)


def test_differential_modes_decide_when_the_alone_inverter_is_unstable(inv):
    bad = inv.with_delay(90 * US)
    # one inverter of weight 1 on the grid: no differential modes
    one = sampled_verdict([(bad, 1), (inv, 5)], GRID)
    three = sampled_verdict([(bad, 3), (inv, 5)], GRID)
    assert three.alone_stable == (False, True)
    assert not three.stable and three.dominant_mode == "differential[0]"
    assert three.differential_eigenvalues[0].size > 0
    assert one.differential_eigenvalues[0].size == 0
    assert np.allclose(np.sort_complex(three.differential_eigenvalues[0]),
                       np.sort_complex(alone_eigenvalues(bad)))


# --- agreement with the continuous model far from boundaries -------------------------------

POPULATIONS = [
    ([(75, 5)], Grid(L=38e-6)),
    ([(75, 100)], Grid(L=38e-6)),
    ([(75, 1500)], Grid(L=38e-6)),
    ([(67.5, 20)], Grid(L=38e-6)),
    ([(82.5, 300)], Grid(L=38e-6)),
    ([(67.5, 2), (82.5, 1)], Grid(L=38e-6)),
    ([(67.5, 100), (82.5, 100)], Grid(L=38e-6)),
    ([(67.5, 6), (75, 2), (82.5, 2)], Grid(L=38e-6, R=0.01)),
    ([(67.5, 500), (75, 400), (82.5, 300)], Grid(L=38e-6)),
    ([(90, 3)], Grid(L=38e-6)),
    ([(75, 50)], Grid(L=10e-6, R=0.005)),
]


@pytest.mark.parametrize("pop, grid", POPULATIONS)
def test_sampled_verdict_agrees_with_continuous_poles(inv, pop, grid):
    population = [(inv.with_delay(td * US), n) for td, n in pop]
    assert sampled_verdict(population, grid).stable == continuous_stable(population, grid)


def test_the_agreement_test_sees_both_verdicts(inv):
    verdicts = {sampled_verdict([(inv.with_delay(td * US), n) for td, n in pop], g).stable
                for pop, g in POPULATIONS}
    assert verdicts == {True, False}


def test_with_transformer_leakage(inv):
    i = inv.replace(LT=20.9e-6)
    for n in (3, 60, 2000):
        assert sampled_verdict([(i, n)], GRID).stable == continuous_stable([(i, n)], GRID)


# --- critical counts -----------------------------------------------------------------------

def _nyquist_counts(base, added, grid):
    """Counts N > 0 where -(1 + Z_g sum_base N_k Y_k)/(Z_g Y_added) is real, with the
    sampled-data admittances."""
    f = np.geomspace(30.0, 1500.0, 300)

    def q(fr):
        fr = np.atleast_1d(fr)
        zg = grid_impedance(grid, 2j * np.pi * fr)
        b = sum((n * sampled_admittance(i, fr) for i, n in base), np.zeros(fr.size, complex))
        return -(1 + zg * b) / (zg * sampled_admittance(added, fr))

    qv = q(f)
    out = []
    for k in np.nonzero(np.diff(np.sign(qv.imag)))[0]:
        fr = brentq(lambda x: q(x)[0].imag, f[k], f[k + 1], xtol=1e-9)
        n = q(fr)[0].real
        if n > 0:
            out.append(n)
    return sorted(out)


@pytest.mark.parametrize("base, added", [
    pytest.param([], 75, marks=pytest.mark.slow), ([], 67.5), ([], 82.5),
    pytest.param([(82.5, 8)], 75, marks=pytest.mark.slow),
    pytest.param([(67.5, 2), (75, 6)], 79.5, marks=pytest.mark.slow)])   # 75 us and up: ~3 s each
def test_critical_counts_match_the_sampled_nyquist_condition(inv, base, added):
    b = [(inv.with_delay(td * US), n) for td, n in base]
    a = inv.with_delay(added * US)
    found = sampled_critical_counts(b, a, GRID)
    expected = _nyquist_counts(b, a, GRID)
    assert len(found) == len(expected) == 2
    for (n, f), m in zip(found, expected):
        assert n == pytest.approx(m, rel=0.01)
        assert 30 < f < 1000
    # the verdict changes at each count
    for n, _ in found:
        before = sampled_verdict(b + [(a, n * (1 - 1e-3))], GRID).stable
        after = sampled_verdict(b + [(a, n * (1 + 1e-3))], GRID).stable
        assert before != after


def test_table2_at_75us_is_near_the_paper(inv):
    """Paper (continuous, Pade): 2N < 20 or 2N > 708. The exact sampled model moves the
    lower boundary to ~22.8 (the crossing is at ~220 Hz where the loop is very flat in
    N) and the upper to ~696."""
    (n1, f1), (n2, f2) = sampled_critical_counts([], inv, GRID)
    assert 19 < n1 < 25 and 680 < n2 < 712
    assert f1 > f2


def test_a_band_between_two_scan_points_is_found(inv, monkeypatch):
    """Regression guard (issue 5) for the narrow-band search: with a scan grid whose points all
    lie outside the unstable band (both neighbours stable), the band is still found
    from the local maximum of the spectral radius."""
    import criteria.sampled as cs
    full = sampled_critical_counts([], inv, GRID)
    monkeypatch.setattr(cs, "_count_grid", lambda n_max: np.array([0.0, 1.0, 10.0, 1000.0,
                                                                   2000.0]))
    coarse = cs.sampled_critical_counts([], inv, GRID)
    assert len(coarse) == 2
    for (n, _), (m, _) in zip(coarse, full):
        assert n == pytest.approx(m, abs=1e-3)


def test_pre_warping_changes_the_counts_very_little(inv):
    a = sampled_critical_counts([], inv, GRID, discretization="tustin_prewarp")
    b = sampled_critical_counts([], inv, GRID, discretization="tustin")
    for (n, _), (m, _) in zip(a, b):
        assert n == pytest.approx(m, rel=5e-3)


def test_added_inverter_unstable_alone_is_unstable_for_every_count(inv):
    """90-us inverters: a few of them are the inverter alone (unstable), more of them
    bring the unstable differential mode; count 0 means the limit 0+."""
    bad = inv.with_delay(90 * US)
    assert sampled_critical_counts([(inv, 5)], bad, GRID, n_max=50) == []
    for n in (1e-3, 0.5, 1.5, 40):
        v = sampled_verdict([(inv, 5), (bad, n)], GRID)
        assert not v.stable
        assert v.dominant_mode == ("differential[1]" if n > 1 else "aggregate")


# --- delay limit ----------------------------------------------------------------------------

def test_delay_limit_of_the_paper_inverter(inv):
    Td, f = sampled_delay_limit(inv)
    assert Td == pytest.approx(85.5 * US, rel=0.01)                 # eq. 11
    assert f == pytest.approx(3300, rel=0.05)
    assert sampled_verdict([(inv.with_delay(Td - 0.05 * US), 1)], Grid(0.0)).stable
    assert not sampled_verdict([(inv.with_delay(Td + 0.05 * US), 1)], Grid(0.0)).stable
    # the continuous model's own poles cross near the same delay
    assert _max_real_part(_norton_polys(inv.with_delay(Td - 1.0 * US))[1]) < 0
    assert _max_real_part(_norton_polys(inv.with_delay(Td + 1.0 * US))[1]) > 0


def test_delay_limit_without_answer(inv):
    swapped = inv.replace(kp=0.0017, kd=0.001)      # unstable already at small delays
    with pytest.raises(ValueError, match="Ts/2"):
        sampled_delay_limit(swapped)
    with pytest.raises(ValueError, match="Td_max"):
        sampled_delay_limit(inv, Td_max=60 * US)


# --- bad input -------------------------------------------------------------------------------

def test_bad_input(inv):
    with pytest.raises(ValueError, match="empty"):
        sampled_verdict([], GRID)
    with pytest.raises(ValueError, match="empty"):
        sampled_verdict([(inv, 0)], GRID)
    with pytest.raises(ValueError, match="grid"):
        sampled_verdict([(inv, 1)], None)
    with pytest.raises(ValueError, match="Td"):
        sampled_verdict([(inv.with_delay(20 * US), 1)], GRID)
    with pytest.raises(ValueError, match="Ts"):
        sampled_verdict([(inv, 1)], GRID, Ts=-50e-6)
    with pytest.raises(ValueError, match="added_inverter"):
        sampled_critical_counts([], "inv", GRID)
    with pytest.raises(ValueError, match="n_max"):
        sampled_critical_counts([], inv, GRID, n_max=0)
    with pytest.raises(ValueError, match="base"):
        sampled_critical_counts([(inv, -2)], inv, GRID)
    with pytest.raises(ValueError, match="inverter"):
        sampled_delay_limit(None)
