"""Issue 16: mixed plants of grid-forming and grid-following classes through the dq
criteria, verdicts against closed-loop poles, and the qualitative results with poles."""

import numpy as np
import pytest

import criteria
import impedance as im
from criteria.dq import dq_pole_verdict, dq_verdict
from impedance.dq_model import dq_population_poles
from impedance.powerflow import operating_point


@pytest.fixture
def inv():
    return im.Inverter.paper().replace(LT=im.load_plant()["LT"])


def test_dq_nyquist_equals_closed_loop_poles_on_random_mixed_plants(inv):
    rng = np.random.default_rng(16)
    verdicts = []
    while len(verdicts) < 14:
        if rng.random() < 0.5:
            gfm = inv.with_gfm("droop", mp=rng.uniform(0.01, 0.12),
                               filter_cutoff=rng.uniform(2, 15), nq=rng.uniform(0, 0.1))
        else:
            gfm = inv.with_gfm("vsm", H=rng.uniform(0.3, 5), D=rng.uniform(15, 80))
        gfl = inv.with_pll(rng.uniform(10, 120), rng.uniform(0.6, 1.1))
        pop = [(gfm, int(rng.integers(1, 6))), (gfl, int(rng.integers(0, 16)))]
        pop = [(c, n) for c, n in pop if n > 0]
        grid = im.Grid(L=10 ** rng.uniform(-5.7, -4.3), R=rng.uniform(0, 1e-3))
        try:
            op = operating_point(pop, grid)
        except im.errors.PVHostingError:
            continue
        poles = dq_population_poles(pop, grid, op, "pade4")
        a = poles.real.max()
        if abs(a) < 0.05:                   # marginal: neither criterion is decisive
            continue
        v = dq_verdict(pop, grid, "pade4", operating_point_=op)
        assert v.stable == bool(a < 0), (pop, grid, a)
        assert dq_pole_verdict(pop, grid, "pade4").stable == bool(a < 0)
        verdicts.append(v.stable)
    assert any(verdicts) and not all(verdicts)


def test_is_stable_and_critical_counts_take_mixed_plants(inv):
    gfm, gfl = inv.with_gfm("droop"), inv.with_pll(100.0)
    grid = im.Grid(L=20e-6)
    v = criteria.is_stable([(gfm, 2), (gfl, 6)], grid)
    assert not v.stable and v.open_loop_rhp_poles == 0
    # grid-forming units rescue the fast-PLL plant: a boundary in their count. Issue 16: with
    # the PLL at the inverter terminal (the default) it takes 8 units (boundary 7.06), with
    # the bus-side PLL of earlier results 4 (3.58); the closed-loop poles (Pade-6 state
    # space of each model) agree: unstable one unit below, stable at it
    for measure, lo, hi in (("terminal", 6, 8), ("bus", 2, 6)):
        gfl = inv.with_pll(100.0, measure=measure)
        b = criteria.critical_counts([(gfl, 5)], gfm, grid, n_max=20)
        assert not b.stable_at_start and len(b.counts) == 1 and lo < b.counts[0] < hi
        n = int(np.ceil(b.counts[0]))
        assert criteria.is_stable([(gfl, 5), (gfm, n)], grid).stable
        assert [criteria.is_stable([(gfl, 5), (gfm, k)], grid, method="poles",
                                   delay="pade6").stable for k in (n - 1, n)] == [False, True]


# ---- qualitative results, with the poles -------------------------------------------------

def _abscissa(pop, grid):
    op = operating_point(pop, grid)
    p = dq_population_poles(pop, grid, op, "pade6")
    return p[np.argmax(p.real)]


def test_grid_forming_stable_where_fast_pll_is_not(inv):
    """6 grid-following inverters with a 100 Hz PLL on 20 uH (Ssc 11.6 MVA, SCR 3.9): a
    pole pair at about +480 1/s, 180 Hz in dq; the same hardware grid-forming (droop or VSM,
    the default design): every pole left of -2 1/s."""
    grid = im.Grid(L=20e-6)
    p = _abscissa([(inv.with_pll(100.0), 6)], grid)
    assert p.real > 300 and 100 < abs(p.imag) / (2 * np.pi) < 300
    for ctl in ("droop", "vsm"):
        assert _abscissa([(inv.with_gfm(ctl), 6)], grid).real < -1.5


def _power_loop_pair(model, L):
    grid = im.Grid(L=L)
    op = operating_point([(model, 1)], grid)
    P = dq_population_poles([(model, 1)], grid, op, "pade6")
    p = P[(P.imag > 0.5) & (P.imag < 2 * np.pi * 15)]          # the power loop: below 15 Hz
    zeta = -p.real / np.abs(p)
    return p[np.argmin(zeta)], zeta.min()


def test_power_loop_loses_damping_as_the_grid_stiffens(inv):
    """One droop unit (mp = 5 %, 500 kW): its power-loop pair moves from 2.1 Hz to 6.2 Hz
    and its damping ratio falls as the grid stiffens: measured 0.71, 0.24, 0.108, 0.054,
    0.029 at SCR 1.5, 4.6, 15.5, 46, 310 (poles -13.4+13.3j, -7.3+29.1j, -3.8+35.5j,
    -2.0+37.7j, -1.1+38.7j 1/s)."""
    model = inv.with_gfm("droop", mp=0.05)
    Ls = [300e-6, 100e-6, 30e-6, 10e-6, 1.5e-6]                 # SCR 1.5, 4.6, 15.5, 46, 310
    pairs = [_power_loop_pair(model, L) for L in Ls]
    zetas = [z for _, z in pairs]
    assert all(a > b for a, b in zip(zetas, zetas[1:])) and zetas[0] > 10 * zetas[-1]
    assert all(2 < p.imag / (2 * np.pi) < 7 for p, _ in pairs)
    # a higher gain (mp = 10 %) crosses near SCR 10: -1.8+40.7j at SCR 4.6, +3.2+45.9j at 15.5
    fast = inv.with_gfm("droop", mp=0.10)
    assert _abscissa([(fast, 1)], im.Grid(L=300e-6)).real < 0
    p, z = _power_loop_pair(fast, 1.5e-6)
    assert z < 0 and p.real > 3
    # the VSM too: damping falls as the grid stiffens
    vsm = inv.with_gfm("vsm", D=20.0)
    assert _power_loop_pair(vsm, 300e-6)[1] > _power_loop_pair(vsm, 1.5e-6)[1]


def test_high_power_loop_gain_on_weak_grids_evidence(inv):
    """The literature reports that a high power-loop gain destabilises a grid-forming unit on
    weak grids. This model does not show it within the feasible power flow: at half power,
    SCR 0.8 and 1.5, even mp = 20 % or a 20 Hz power filter keep every pole left of -2 1/s
    (the dominant one real: the virtual resistance's high-pass), while mp = 20 % is unstable
    on stiffer grids (+4.7+-55j 1/s at SCR 4.6, a 9.6 Hz pair at SCR 155; the 20 Hz filter
    with mp = 5 % stays stable there too). Kept as evidence for the report."""
    for kw in ({"mp": 0.2}, {"mp": 0.05, "filter_cutoff": 20.0}):
        model = inv.with_gfm("droop", **kw).replace(P=0.5 * inv.rating)
        for L in (600e-6, 300e-6):                              # SCR 0.8, 1.5
            assert _abscissa([(model, 1)], im.Grid(L=L)).real < -2
        assert (_abscissa([(model, 1)], im.Grid(L=3e-6)).real > 0) == (kw["mp"] == 0.2)
