"""Hosting maps on problems with boundaries, against grids and counts built by hand
(issue 14, item 10).

Each grid axis is checked twice: the grid each cell hands to the solver (recorded by a
spy around :func:`criteria.hosting.solve_boundaries`) equals the ``Grid(L, R)`` computed
here from the axis definitions of the module docstring, and the cell's critical counts
and hosting count equal :func:`criteria.critical_counts` of that hand-built grid. The
problems are chosen so that the boundaries exist (paper inverter, 75 us, a few tens of
uH), so a wrong grid moves or removes them.
"""

import math

import numpy as np
import pytest

import criteria.hosting as hosting
from criteria import critical_counts
from criteria.hosting import hosting_map
from impedance import Grid, Inverter

U = 270.0                      # line-to-line voltage the grid is referred to [V] (default)
W1 = 2 * math.pi * 50.0        # f_grid = 50 Hz
N_MAX = 1000


@pytest.fixture
def inv():
    return Inverter.paper()                                   # Td = 75 us


@pytest.fixture
def grids_used(monkeypatch):
    """The grid of every problem the map solves, in order."""
    seen = []
    real = hosting.solve_boundaries

    def spy(problems, *args, **kwargs):
        seen.extend(p.grid for p in problems)
        return real(problems, *args, **kwargs)

    monkeypatch.setattr(hosting, "solve_boundaries", spy)
    return seen


def _counts(ds, **cell):
    c = ds["critical_count"].sel(**cell).values
    return c[~np.isnan(c)]


def _hosting_by_hand(b):
    """Largest N with 1..N stable: below the first boundary, n_max if none."""
    if not b.stable_at_start:
        return 0
    return math.ceil(b.counts[0] - 1e-9) - 1 if b.counts else N_MAX


def _check_cell(ds, inv, grid, **cell):
    ref = critical_counts((), inv, grid, n_max=N_MAX)
    np.testing.assert_allclose(_counts(ds, **cell), ref.counts, rtol=1e-7, atol=0)
    assert ds["hosting_count"].sel(**cell).item() == _hosting_by_hand(ref)
    return ref


def _same_grid(got, L, R):
    assert isinstance(got, Grid)
    assert got.L == pytest.approx(L, rel=1e-12, abs=0)
    assert got.R == pytest.approx(R, rel=1e-12, abs=1e-300)


def test_xr_axis_sets_r_from_omega_l(inv, grids_used):
    """``XR = 2 pi f_grid L / R``: R = w1 L / XR [Ohm], with the L of the L axis."""
    Ls, XRs = [38e-6, 60e-6], [10.0, 50.0, 100.0]
    ds = hosting_map(inv, Grid(L=38e-6), {"L": Ls, "XR": XRs}, n_max=N_MAX)
    cells = [(L, xr) for L in Ls for xr in XRs]
    assert len(grids_used) == len(cells)
    with_boundaries = 0
    for (L, xr), got in zip(cells, grids_used):
        R = W1 * L / xr                                       # e.g. 38 uH, X/R 10: 1.194 mOhm
        _same_grid(got, L, R)
        ref = _check_cell(ds, inv, Grid(L=L, R=R), L=L, XR=xr)
        with_boundaries += bool(ref.counts)
    assert with_boundaries >= 3                               # the test can fail
    # 38 uH at X/R = 10 (R = 1.19 mOhm) damps both boundaries away; an R of L / XR
    # (3.8 uOhm, no omega) would leave the undamped 38 uH grid: N <= 19
    assert 38e-6 * W1 / 10 == pytest.approx(1.1938e-3, rel=1e-4)
    assert ds["hosting_count"].sel(L=38e-6, XR=10.0).item() == N_MAX
    assert critical_counts((), inv, Grid(L=38e-6, R=38e-6 / 10), n_max=N_MAX).counts[0] < 21
    # X/R = 100 keeps boundaries, and they differ from the lossless grid's
    lossless = critical_counts((), inv, Grid(L=38e-6), n_max=N_MAX).counts
    assert abs(_counts(ds, L=38e-6, XR=100.0)[0] - lossless[0]) > 1.0


def test_ssc_axis_keeps_the_x_over_r_of_a_resistive_grid(inv, grids_used):
    """Without an XR axis an Ssc axis keeps the grid's X/R: |Z| = U^2 / Ssc split by
    R = |Z| / sqrt(1 + XR^2), X = XR R, L = X / w1."""
    xr = 50.0
    base = Grid(L=38e-6, R=W1 * 38e-6 / xr)                    # X/R = 50 at 50 Hz
    s_base = U ** 2 / math.hypot(base.R, W1 * base.L)         # its own Ssc, 6.10 MVA
    Sscs = [4e6, s_base, 10e6]
    ds = hosting_map(inv, base, {"Ssc": Sscs}, n_max=N_MAX)
    assert len(grids_used) == len(Sscs)
    for ssc, got in zip(Sscs, grids_used):
        z = U ** 2 / ssc                                      # 4 MVA: 18.2 mOhm
        R = z / math.sqrt(1 + xr ** 2)
        L = xr * R / W1
        _same_grid(got, L, R)
        ref = _check_cell(ds, inv, Grid(L=L, R=R), Ssc=ssc)
        assert len(ref.counts) == 2                           # both boundaries exist
    # at the grid's own Ssc the cell is the grid itself
    _same_grid(grids_used[1], base.L, base.R)
    # |Z| scales as 1 / Ssc at fixed X/R, and so do both boundaries (N Y Zg is the loop)
    np.testing.assert_allclose(_counts(ds, Ssc=10e6), _counts(ds, Ssc=4e6) * 2.5, rtol=1e-6)


def test_scr_axis_is_ssc_over_the_plant_rating(inv, grids_used):
    """``SCR = Ssc / rating`` (module docstring), no sqrt(3): Ssc = SCR * rating [VA]."""
    rating = 2e6
    SCRs = [1.5, 2.0, 3.0]
    ds = hosting_map(inv, Grid(L=38e-6), {"SCR": SCRs}, rating=rating, n_max=N_MAX)
    assert len(grids_used) == len(SCRs)
    for scr, got in zip(SCRs, grids_used):
        L = U ** 2 / (scr * rating) / W1                      # SCR 3: 6 MVA, 38.7 uH; R = 0
        _same_grid(got, L, 0.0)
        ref = _check_cell(ds, inv, Grid(L=L), SCR=scr)
        assert len(ref.counts) == 2
    # SCR 3 on 2 MW is 6 MVA, just above the 38 uH grid's 6.11 MVA: about Table II's 20
    assert _counts(ds, SCR=3.0)[0] == pytest.approx(19.56, abs=0.05)


def test_scr_with_xr_axis(inv, grids_used):
    rating, xr = 2e6, 50.0
    ds = hosting_map(inv, Grid(L=38e-6), {"SCR": [1.5, 3.0], "XR": [xr]}, rating=rating,
                     n_max=N_MAX)
    for scr, got in zip([1.5, 3.0], grids_used):
        z = U ** 2 / (scr * rating)
        R = z / math.sqrt(1 + xr ** 2)
        _same_grid(got, xr * R / W1, R)
        ref = _check_cell(ds, inv, Grid(L=xr * R / W1, R=R), SCR=scr, XR=xr)
        assert ref.counts


# ---- Monte-Carlo tolerances ------------------------------------------------------------------

def test_monte_carlo_relative_spread_and_confidence_count(inv):
    """A relative tolerance ``w`` draws the factor uniformly on [1 - w, 1 + w] (standard
    deviation w / sqrt(3)); the draws are applied to the class, and the confidence count
    is the count the 95th percentile of the delay allows."""
    w, S = 0.1, 1000
    grid = Grid(L=38e-6)
    ds = hosting_map(inv, grid, {"Td": [75e-6]}, samples=S, spread={"Td": w}, seed=7,
                     n_max=N_MAX)
    factor = ds["draw_Td"].sel({"class": "added"}).values
    assert factor.shape == (S,)
    assert factor.min() >= 1 - w and factor.max() <= 1 + w
    assert factor.min() < 1 - 0.95 * w and factor.max() > 1 + 0.95 * w
    # sd of the sample sd of a uniform: sigma sqrt(0.2 / S) = 1.4 % of sigma at S = 1000
    assert factor.std(ddof=1) == pytest.approx(w / math.sqrt(3), rel=0.05)
    assert abs(factor.mean() - 1) < 4 * w / math.sqrt(3 * S)

    def h(td):
        return _hosting_by_hand(critical_counts((), inv.replace(Td=td), grid, n_max=N_MAX))

    # each draw's hosting count is that of the class with its drawn delay
    hs = ds["sample_hosting_count"].sel(Td=75e-6).values
    for s in (0, 1, 2, int(np.argmax(factor)), int(np.argmin(factor))):
        assert hs[s] == h(75e-6 * factor[s])
    # 95 % of the draws have Td below the 0.95 quantile of U(1 - w, 1 + w) times 75 us,
    # 1 + 0.9 w = 1.09 (81.75 us, about 10 inverters); the empirical quantile of 1000
    # draws is within 3 x 0.0014 of it
    q = 1 + w * (2 * 0.95 - 1)
    dq = 3 * 2 * w * math.sqrt(0.95 * 0.05 / S)
    lo, hi = h(75e-6 * (q + dq)), h(75e-6 * (q - dq))
    conf = ds["hosting_count_confidence"].sel(Td=75e-6).item()
    assert lo <= conf <= hi
    assert hi - lo <= 2 and h(75e-6) - hi >= 5                # the spread costs counts
