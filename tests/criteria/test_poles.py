"""Pole verdicts (criteria.poles) against independent evidence: the frequency-domain
Norton model (eqs. 7-9, 13, 15), an unaggregated population, and the paper's Table II."""

import numpy as np
import pytest
import scipy.optimize

from criteria.poles import (_crossings, alone_poles, closed_loop_poles, match_poles,
                            pole_critical_counts, pole_delay_limit, pole_residuals, pole_verdict,
                            root_locus)
from impedance import Grid, Inverter, norton
from impedance.norton_model import characteristic, grid_impedance
from impedance.statespace import population_statespace


@pytest.fixture
def paper():
    return Inverter.paper()


@pytest.fixture
def grid():
    return Grid(L=38e-6, R=0.0)


def _match_error(a, b):
    cost = np.abs(a[:, None] - b[None, :]) / np.maximum(np.abs(a[:, None]), 1.0)
    r, c = scipy.optimize.linear_sum_assignment(cost)
    return cost[r, c].max()


def _frequency_domain_counts(base, added, grid, delay="pade2", n_max=2000.0):
    """Counts N at which 1 + Z_g (Y_base + N Y_added) vanishes at some s = j 2 pi f:
    N(f) = -(1 + Z_g Y_base) / (Z_g Y_added) is real and in (0, n_max]. No eigenvalues."""
    def N_of(f):
        s = 2j * np.pi * np.asarray(f)
        Zg = grid_impedance(grid, s)
        Yb = sum(n * norton(inv, s, delay).Y_pv for inv, n in base) if base else 0.0
        return -(1 + Zg * Yb) / (Zg * norton(added, s, delay).Y_pv)
    f = np.geomspace(1.0, 1e5, 200001)
    im = N_of(f).imag
    out = []
    for i in np.nonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0)[0]:
        fc = scipy.optimize.brentq(lambda x: N_of(x).imag, f[i], f[i + 1], xtol=1e-12, rtol=1e-14)
        N = N_of(fc).real
        if 0 < N <= n_max:
            out.append((N, fc))
    return sorted(out)


def test_paper_population_stable_unstable_stable(paper, grid):
    """Td = 75 us (Table II): stable at N = 10, unstable at 100, stable again at 1000."""
    verdicts = [pole_verdict([(paper, N)], grid, "pade2") for N in (10, 100, 1000)]
    assert [v.stable for v in verdicts] == [True, False, True]
    for v in verdicts:
        assert v.rightmost_mode == "aggregated"
        assert v.residual < 1e-10
        assert v.delay == "pade2"
        assert v.spectral_abscissa == pytest.approx(v.poles.real.max())
        assert np.all(v.rightmost.imag >= 0) and np.all(np.diff(v.rightmost.real) <= 0)
    assert 100 < verdicts[1].frequency < 400      # the unstable pair is at a few hundred Hz


def test_paper_critical_counts_table2(paper, grid):
    """Table II, Td = 75 us, 2N < 20 and 2N > 708 stable; with L = 38 uH, R = 0, LT = 0.

    (The helpers' brief quoted 696 for the upper count: that is the count for
    L of about 38.7 uH; with 38 uH the frequency-domain check below and the
    paper's Table II both give about 708.8.)
    """
    cc = pole_critical_counts([], paper, grid, "pade2")
    assert len(cc) == 2
    (n1, f1), (n2, f2) = cc
    assert n1 == pytest.approx(19.9, abs=0.5)
    assert 708 < n2 < 709
    fd = _frequency_domain_counts([], paper, grid)
    assert len(fd) == 2
    assert n1 == pytest.approx(fd[0][0], rel=1e-6) and f1 == pytest.approx(fd[0][1], rel=1e-5)
    assert n2 == pytest.approx(fd[1][0], rel=1e-6) and f2 == pytest.approx(fd[1][1], rel=1e-5)
    # verdicts between and around the crossings agree
    for N, stable in [(n1 * 0.99, True), (n1 * 1.01, False), (n2 * 0.99, False), (n2 * 1.01, True)]:
        assert pole_verdict([(paper, N)], grid).stable is stable


@pytest.mark.parametrize("Td, lo, hi", [(67.5e-6, (47, 48), (613, 614)),
                                        (82.5e-6, (9, 10), (794, 795))])
def test_paper_critical_counts_other_delays(paper, grid, Td, lo, hi):
    """Table II rows 67.5 us (2N < 48, 2N > 613) and 82.5 us (2N < 9, 2N > 794)."""
    (n1, _), (n2, _) = pole_critical_counts([], paper.with_delay(Td), grid)
    assert lo[0] < n1 < lo[1] and hi[0] < n2 < hi[1]


def test_critical_counts_with_a_base_plant_match_the_frequency_domain(paper, grid):
    """Table III Case II, N5 = 8 at 82.5 us, adding 75 us inverters (paper: N3 < 3, N3 > 701)."""
    base = [(paper.with_delay(82.5e-6), 8)]
    cc = pole_critical_counts(base, paper, grid)
    fd = _frequency_domain_counts(base, paper, grid)
    assert len(cc) == len(fd) == 2
    for (n, f), (nf, ff) in zip(cc, fd):
        assert n == pytest.approx(nf, rel=1e-6) and f == pytest.approx(ff, rel=1e-5)
    assert 2 < cc[0][0] < 4 and 700 < cc[1][0] < 703


def test_delay_limit_of_the_paper_inverter(paper):
    """Eq. 11: the inverter alone is stable for Td below about 86 us."""
    Td, f = pole_delay_limit(paper, "pade2")
    assert 80e-6 < Td < 90e-6
    assert alone_poles(paper.with_delay(Td * 0.999))[0].real < 0
    assert alone_poles(paper.with_delay(Td * 1.001))[0].real > 0
    # independent: at the limit the characteristic function vanishes on the jw axis
    inv = paper.with_delay(Td)
    w = 2 * np.pi * f
    c0 = characteristic(inv, 1j * w, "pade2")
    dc = (characteristic(inv, 1j * w * (1 + 1e-6), "pade2")
          - characteristic(inv, 1j * w * (1 - 1e-6), "pade2")) / (2e-6j * w)
    assert abs(c0 / dc) / w < 1e-8
    assert 2e3 < f < 5e3                                  # near the LCL resonance


def test_delay_limit_unstable_without_delay(paper):
    """With kp and kd of Table I swapped the inverter is unstable already at Td = 0."""
    with pytest.raises(ValueError, match="unstable already"):
        pole_delay_limit(paper.replace(kp=0.0017, kd=0.001))


def test_differential_modes_equal_an_unaggregated_population(paper, grid):
    """Three identical inverters as three classes of one = aggregated class of three
    plus two copies of the inverter alone on a stiff bus."""
    inv = paper.replace(LT=20e-6)
    full = population_statespace([(inv, 1.0)] * 3, grid).eigenvalues()
    agg = population_statespace([(inv, 3.0)], grid).eigenvalues()
    alone = alone_poles(inv)
    assert _match_error(full, np.concatenate([agg, alone, alone])) < 1e-8
    cl = closed_loop_poles([(inv, 3)], grid)
    assert _match_error(cl, np.concatenate([agg, alone])) < 1e-12
    assert np.all(np.diff(cl.real) <= 0)


def test_closed_loop_poles_drop_empty_classes_and_single_inverters(paper, grid):
    other = paper.with_delay(60e-6)
    p1 = closed_loop_poles([(paper, 1.0), (other, 0.0)], grid)
    assert p1.size == 7                                   # one inverter: aggregated only
    p2 = closed_loop_poles([(paper, 2.0), (other, 5.0)], grid)
    assert p2.size == 14 + 7 + 7


def _random_inverter(rng, base):
    return base.replace(L1=rng.uniform(20e-6, 300e-6), L2=rng.uniform(20e-6, 300e-6),
                        Cf=rng.uniform(20e-6, 300e-6), kp=rng.uniform(5e-4, 5e-3),
                        kd=rng.uniform(0, 5e-3), Td=rng.uniform(0, 120e-6),
                        LT=rng.uniform(0, 40e-6))


def test_residuals_on_random_plants(paper):
    """50 random plants: every pole is a zero of the frequency-domain characteristic
    function built from norton()/characteristic() to a relative 1e-8."""
    rng = np.random.default_rng(20240611)
    worst = 0.0
    for _ in range(50):
        pop = [(_random_inverter(rng, paper), float(rng.integers(1, 501)))
               for _ in range(rng.integers(1, 4))]
        grid = Grid(L=rng.uniform(1e-6, 100e-6), R=rng.uniform(0, 0.02))
        v = pole_verdict(pop, grid, "pade2")
        worst = max(worst, v.residual)
        assert v.residual < 1e-8, pop
    assert worst > 0


def test_residual_detects_wrong_poles(paper, grid):
    """The residual is a relative pole error: poles moved by 1e-6 show about 1e-6."""
    pop = [(paper, 50.0), (paper.with_delay(60e-6), 10.0)]
    p = population_statespace(pop, grid).eigenvalues()
    assert pole_residuals(pop, grid, p).max() < 1e-10
    r = pole_residuals(pop, grid, p * (1 + 1e-6))
    assert np.all((r > 3e-7) & (r < 3e-6))
    wrong = population_statespace([(paper, 51.0), (paper.with_delay(60e-6), 10.0)], grid)
    assert pole_residuals(pop, grid, wrong.eigenvalues()).max() > 1e-6


def test_root_locus_is_continuous(paper, grid):
    counts = np.concatenate([[0.0], np.geomspace(1e-3, 60, 121)])
    rl = root_locus([], paper, grid, counts)
    assert rl.poles.shape == (122, 7) and rl.delay == "pade2"
    # tracked trajectories agree with those tracked on a four times finer grid
    fine = root_locus([], paper, grid, np.concatenate([[0.0], np.geomspace(1e-3, 60, 481)]))
    same = np.r_[0, 1 + 4 * np.arange(121)]
    np.testing.assert_allclose(fine.counts[same], rl.counts)
    np.testing.assert_allclose(fine.poles[same], rl.poles, rtol=1e-9, atol=1e-9)
    # every step is small compared with the pole's distance from the origin
    step = np.abs(np.diff(rl.poles, axis=0)) / np.abs(rl.poles[1:])
    assert step.max() < 0.05
    # at every count the set of poles is the spectrum
    for i in (0, 40, 121):
        ref = population_statespace([(paper, counts[i])], grid).eigenvalues()
        assert _match_error(rl.poles[i], ref) < 1e-12
    # the spectral abscissa changes sign at the critical count
    n1 = pole_critical_counts([], paper, grid, n_max=60)[0][0]
    sa = rl.spectral_abscissa
    assert np.all(sa[counts < n1] < 0) and np.all(sa[(counts > n1) & (counts < 60)] > 0)


def test_root_locus_with_base(paper, grid):
    base = [(paper.with_delay(67.5e-6), 8), (paper.with_delay(82.5e-6), 0)]
    rl = root_locus(base, paper.with_delay(82.5e-6), grid, [0, 5, 10])
    assert rl.poles.shape == (3, 14)                       # empty class dropped


def test_crossings_find_a_narrow_band_between_grid_points():
    """A band of positive values (5.1, 5.3) whose neighbouring grid samples are all negative."""
    roots = _crossings(lambda x: 0.01 - (x - 5.2) ** 2, np.linspace(0, 10, 21))
    np.testing.assert_allclose(roots, [5.1, 5.3], rtol=1e-8)
    # and a negative dip between positive samples
    roots = _crossings(lambda x: (x - 7.3) ** 2 - 0.0025, np.linspace(0, 10, 21))
    np.testing.assert_allclose(roots, [7.25, 7.35], rtol=1e-8)


def test_inputs_are_validated(paper, grid):
    with pytest.raises(ValueError, match="pade1"):
        closed_loop_poles([(paper, 1)], grid, "exact")
    with pytest.raises(ValueError, match="rational"):
        pole_critical_counts([], paper, grid, "exact")
    with pytest.raises(ValueError, match="rational"):
        pole_delay_limit(paper, "exact")
    with pytest.raises(ValueError, match="count"):
        pole_verdict([(paper, -1)], grid)
    with pytest.raises(ValueError, match="count"):
        closed_loop_poles([(paper, float("nan"))], grid)
    with pytest.raises(ValueError, match="empty"):
        closed_loop_poles([(paper, 0)], grid)
    for n_max in (0, -5, float("inf"), "many"):
        with pytest.raises(ValueError, match="n_max"):
            pole_critical_counts([], paper, grid, n_max=n_max)
    with pytest.raises(ValueError, match="counts"):
        root_locus([], paper, grid, [0, -1])
    with pytest.raises(ValueError, match="counts"):
        root_locus([], paper, grid, [])
    with pytest.raises(ValueError, match="base"):
        pole_critical_counts([(paper, -2)], paper, grid)
    with pytest.raises(ValueError, match="added_inverter"):
        pole_critical_counts([], "paper", grid)
    with pytest.raises(ValueError, match="grid"):
        pole_verdict([(paper, 1)], 38e-6)
    with pytest.raises(ValueError, match="Td_max"):
        pole_delay_limit(paper, Td_max=0)
    with pytest.raises(ValueError, match="n_rightmost"):
        pole_verdict([(paper, 1)], grid, n_rightmost=0)


@pytest.mark.parametrize("n", [1, 2, 5, 8, 11])
def test_match_poles_is_the_least_total_distance(n):
    """match_poles equals scipy's linear_sum_assignment: where every pole has its own
    nearest (small steps), where poles contend for one (large steps: all assignments
    tried up to MATCH_EXHAUSTIVE poles), and beyond that (scipy itself)."""
    rng = np.random.default_rng(n)
    for step in (1e-3, 0.7, 3.0):
        prev = rng.normal(size=n) + 1j * rng.normal(size=n)
        new = (prev + step * (rng.normal(size=n) + 1j * rng.normal(size=n)))[rng.permutation(n)]
        cost = np.abs(prev[:, None] - new[None, :])
        _, cols = scipy.optimize.linear_sum_assignment(cost)
        np.testing.assert_array_equal(match_poles(prev, new), new[cols])


def test_match_poles_where_a_conjugate_pair_meets_the_real_axis():
    """Two assignments tie exactly there: the first in lexicographic order, one of least
    total distance."""
    prev = np.array([-5 - 0.1j, -5 + 0.1j, -1.0 + 0j])
    new = np.array([-5.2 + 0j, -4.8 + 0j, -1.01 + 0j])
    out = match_poles(prev, new)
    np.testing.assert_array_equal(out, new)
    cost = np.abs(prev[:, None] - new[None, :])
    r, c = scipy.optimize.linear_sum_assignment(cost)
    assert np.abs(prev - out).sum() == pytest.approx(cost[r, c].sum(), rel=1e-15)
