"""Hosting-capacity maps (issue 10): cells against the per-problem path, unit
conversions by hand, Monte-Carlo reproducibility, margins, dask."""

import math

import numpy as np
import pytest

from criteria import critical_counts
from criteria.nyquist import nyquist_verdict
from criteria.hosting import grid_from_ssc, hosting_map, short_circuit_power
from criteria.population import N_MAX_DEFAULT
from impedance import Grid, Inverter


@pytest.fixture
def inv():
    return Inverter.paper()


def _counts(ds, **cell):
    c = ds["critical_count"].sel(**cell).values
    return c[~np.isnan(c)]


def test_td_ssc_map_matches_per_problem_critical_counts(inv):
    s38 = 270.0 ** 2 / (2 * math.pi * 50 * 38e-6)             # L = 38 uH, R = 0
    Td, Ssc = [60e-6, 75e-6, 82.5e-6], [4e6, s38, 20e6]
    ds = hosting_map(inv, Grid(L=38e-6), {"Td": Td, "Ssc": Ssc})
    assert ds["critical_count"].dims == ("Td", "Ssc", "boundary")
    assert ds["Ssc"].attrs["units"] == "VA" and ds["crossing_frequency"].attrs["units"] == "Hz"
    for t in Td:
        for s in Ssc:
            L = 270.0 ** 2 / s / (2 * math.pi * 50)          # hand arithmetic, R = 0
            ref = critical_counts((), inv.with_delay(t), Grid(L=L))
            np.testing.assert_allclose(_counts(ds, Td=t, Ssc=s), ref.counts, atol=1e-6, rtol=0)
            h = ds["hosting_count"].sel(Td=t, Ssc=s).item()
            assert h == (math.ceil(ref.counts[0]) - 1 if ref.counts else N_MAX_DEFAULT)
            assert ds["hosting_power"].sel(Td=t, Ssc=s).item() == pytest.approx(h * 0.5e6)
    # the paper's Table II cell (75 us, L = 38 uH): N <= 19, then 709 <= N
    cell = ds.sel(Td=75e-6, Ssc=s38)
    assert cell["stable_low"].values[:2].tolist() == [0, 709]
    assert cell["stable_high"].values[0] == 19


def test_maps_and_boundary_searches_share_one_search_limit(inv):
    """Issue 14: hosting_map used to stop at 1000 while critical_counts and
    stable_counts went to 2000; one default, N_MAX_DEFAULT = 2000."""
    import inspect
    from criteria import stable_counts
    from criteria.batch import BoundaryProblem
    from criteria.poles import pole_critical_counts
    assert N_MAX_DEFAULT == 2000
    for fn in (hosting_map, critical_counts, stable_counts, pole_critical_counts):
        assert inspect.signature(fn).parameters["n_max"].default == N_MAX_DEFAULT, fn
    assert BoundaryProblem((), inv, Grid(L=38e-6)).n_max == N_MAX_DEFAULT
    # 75 us on 38 uH: stable again from 709 (Table II); a map stopping at 1000 and one at
    # 2000 agree there, and the default map reports its own limit
    ds = hosting_map(inv, Grid(L=38e-6), {"Td": [75e-6]})
    assert ds.attrs["n_max"] == 2000
    assert ds["stable_high"].values[0, 1] == 2000


def test_ssc_scr_xr_conversions_by_hand():
    g = Grid(L=38e-6)
    assert short_circuit_power(g) == pytest.approx(72900 / (2 * math.pi * 50 * 38e-6))
    assert short_circuit_power(g) == pytest.approx(6.1065e6, rel=1e-4)
    g = grid_from_ssc(10e6, XR=10)                            # |Z| = 72900 / 1e7 = 7.29 mOhm
    assert g.R == pytest.approx(7.29e-3 / math.sqrt(101))
    assert g.L == pytest.approx(10 * 7.29e-3 / math.sqrt(101) / (100 * math.pi))
    assert short_circuit_power(g) == pytest.approx(10e6)
    with pytest.raises(ValueError, match="Ssc"):
        grid_from_ssc(-1.0)


def test_scr_and_base_count_axes(inv):
    base = ((inv.with_delay(67.5e-6), 8.0),)
    ds = hosting_map(inv, Grid(L=38e-6), {"SCR": [3.0], "XR": [8.0], "N_base0": [2.0, 8.0]},
                     base=base, rating=2e6)
    Z = 72900 / 6e6                                           # Ssc = SCR * rating = 6 MVA
    R = Z / math.sqrt(65)
    grid = Grid(L=8 * R / (100 * math.pi), R=R)
    for n in (2.0, 8.0):
        ref = critical_counts(((base[0][0], n),), inv, grid)
        np.testing.assert_allclose(_counts(ds, SCR=3.0, XR=8.0, N_base0=n), ref.counts, atol=1e-6)


def test_all_classes_axis_retunes_base_and_added(inv):
    b = inv.with_delay(82.5e-6)
    ds = hosting_map(inv, Grid(L=38e-6), {"all_kd": [0.0019]}, base=((b, 2.0),))
    ref = critical_counts(((b.replace(kd=0.0019), 2.0),), inv.replace(kd=0.0019), Grid(L=38e-6))
    np.testing.assert_allclose(_counts(ds, all_kd=0.0019), ref.counts, atol=1e-6)


def test_added_unstable_alone_in_the_map(inv):
    ds = hosting_map(inv, Grid(L=38e-6), {"Td": [75e-6, 90e-6]})
    assert ds["unstable_alone"].values.tolist() == [0, 1]
    assert ds["unstable_above"].values.tolist() == [np.inf, 1.0]
    # one such inverter sees L2 + Lg and is stable on this grid; two are not
    assert nyquist_verdict([(inv.with_delay(90e-6), 1)], Grid(L=38e-6)).stable
    assert not nyquist_verdict([(inv.with_delay(90e-6), 2)], Grid(L=38e-6)).stable
    assert ds["hosting_count"].sel(Td=90e-6).item() == 1
    c = _counts(ds, Td=90e-6)
    assert len(c) == 1 and 0 < c[0] < 1
    ds = hosting_map(inv, Grid(L=38e-6), {"Td": [90e-6]}, base=((inv, 4.0),))
    assert ds["hosting_count"].item() == 0 and np.isnan(ds["critical_count"].values).all()
    assert 2000 < ds["alone_frequency"].sel(Td=90e-6).item() < 5000


def test_margin_count_against_nyquist_closest_approach(inv):
    margin = 0.3
    ds = hosting_map(inv, Grid(L=38e-6), {"Td": [60e-6, 75e-6]}, margin=margin)
    for t in (60e-6, 75e-6):
        mc = ds["margin_count"].sel(Td=t).item()
        assert 1 < mc < ds["critical_count"].sel(Td=t).values[0]
        lo, hi = math.floor(mc), math.ceil(mc)
        assert nyquist_verdict([(inv.with_delay(t), lo)], Grid(L=38e-6)).closest_approach > margin
        assert nyquist_verdict([(inv.with_delay(t), hi)], Grid(L=38e-6)).closest_approach < margin
        assert ds["hosting_count_margin"].sel(Td=t).item() == lo


def test_monte_carlo_reproducible_and_zero_spread_is_deterministic(inv):
    axes = {"Td": [72e-6, 79.5e-6]}
    kw = dict(n_max=400, samples=6, spread={"kd": 0.1, "Td": ("uniform", 2e-6)})
    a = hosting_map(inv, Grid(L=38e-6), axes, seed=3, **kw)
    b = hosting_map(inv, Grid(L=38e-6), axes, seed=3, **kw)
    c = hosting_map(inv, Grid(L=38e-6), axes, seed=4, **kw)
    assert a["probability_unstable"].equals(b["probability_unstable"])
    assert a["draw_kd"].equals(b["draw_kd"]) and not a["draw_kd"].equals(c["draw_kd"])
    assert a["draw_kd"].dims == ("sample", "class")
    assert np.all(np.abs(a["draw_kd"].values - 1) <= 0.1)
    z = hosting_map(inv, Grid(L=38e-6), axes, n_max=400, samples=3, spread={"kd": 0.0}, seed=1)
    for t in axes["Td"]:
        ref = critical_counts((), inv.with_delay(t), Grid(L=38e-6), n_max=400)
        n = np.arange(401)
        unstable = (n > ref.counts[0]) & (n < ref.counts[1]) if len(ref.counts) == 2 \
            else n > ref.counts[0]
        np.testing.assert_array_equal(z["probability_unstable"].sel(Td=t).values,
                                      unstable.astype(float))
        assert z["hosting_count_confidence"].sel(Td=t).item() == math.ceil(ref.counts[0]) - 1


def test_bad_input(inv):
    g = Grid(L=38e-6)
    with pytest.raises(ValueError, match="unknown axis 'Tdd'.*Td"):
        hosting_map(inv, g, {"Tdd": [1e-5]})
    with pytest.raises(ValueError, match="'Td'"):
        hosting_map(inv, g, {"Td": []})
    with pytest.raises(ValueError, match="'kd'"):
        hosting_map(inv, g, {"kd": [np.nan]})
    with pytest.raises(ValueError, match="'Ssc' must be positive"):
        hosting_map(inv, g, {"Ssc": [0.0, 1e6]})
    with pytest.raises(ValueError, match="rating"):
        hosting_map(inv, g, {"SCR": [3.0]})
    with pytest.raises(ValueError, match="conflict"):
        hosting_map(inv, g, {"L": [1e-5], "Ssc": [1e6]})
    with pytest.raises(ValueError, match="non-physical"):
        hosting_map(inv, g, {"Td": [75e-6]}, samples=20, spread={"Td": ("uniform", 1e-3)}, seed=0)
    with pytest.raises(ValueError, match="relative"):
        hosting_map(inv, g, {"Td": [75e-6]}, samples=2, spread={"kd": 1.5})
    with pytest.raises(ValueError, match="method='nyquist'"):
        hosting_map(inv, g, {"Td": [75e-6]}, method="poles")


def test_unreachable_scheduler_is_a_value_error(inv, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("criteria.hosting.CONNECT_TIMEOUT", "0.5s")
    with pytest.raises(ValueError, match="cannot be reached"):
        hosting_map(inv, Grid(L=38e-6), {"Td": [75e-6]}, scheduler="tcp://127.0.0.1:1")


def test_dask_local_cluster_identical_to_in_process(inv):
    distributed = pytest.importorskip("distributed")
    axes = {"Td": np.linspace(60e-6, 84e-6, 5), "Ssc": np.linspace(3e6, 30e6, 4)}
    local = hosting_map(inv, Grid(L=38e-6), axes, chunk_size=7)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        seen = []
        remote = hosting_map(inv, Grid(L=38e-6), axes, chunk_size=7, scheduler=client,
                             progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (20, 20) and len(seen) == 3
    for name in local.data_vars:
        np.testing.assert_array_equal(local[name].values, remote[name].values)
