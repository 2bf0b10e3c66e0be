"""hosting_map on classes with a PLL (issue 11): the axis pll_bandwidth and per-cell dq
boundary searches, checked cell by cell against critical_counts / stable_counts."""

import numpy as np
import pytest

from criteria import critical_counts, stable_counts
from criteria.hosting import grid_from_ssc, hosting_map
from impedance import Grid, Inverter
from impedance.scan import Scan

INV = Inverter.paper().with_delay(67.5e-6)


def test_small_pll_map_matches_per_cell_search():
    ssc, bw = np.array([3e6, 20e6]), np.array([5.0, 50.0])
    calls = []
    ds = hosting_map(INV.with_pll(20.0), Grid(L=38e-6), {"Ssc": ssc, "pll_bandwidth": bw},
                     progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (4, 4)
    assert ds.attrs["frequency_frame"] == "dq"
    for i, s in enumerate(ssc):
        for j, f in enumerate(bw):
            inv, g = INV.with_pll(float(f)), grid_from_ssc(float(s))
            b = critical_counts([], inv, g)
            got = ds.critical_count.values[i, j]
            assert np.allclose(got[~np.isnan(got)], b.counts, atol=1e-9)
            assert ds.feasible_up_to.values[i, j] == pytest.approx(b.feasible_up_to)
            r = stable_counts([], inv, g)
            first = next((hi for lo, hi in r.ranges if lo <= 1 <= hi), 0)
            assert ds.hosting_count.values[i, j] == first
    # the faster PLL hosts fewer inverters on both grids (issue 11, physics sanity)
    assert np.all(ds.hosting_count.values[:, 1] < ds.hosting_count.values[:, 0])
    # never above the power-flow limit
    assert np.all(ds.hosting_count.values <= np.floor(ds.feasible_up_to.values))


def test_pll_axis_bad_input():
    with pytest.raises(ValueError, match="pll_bandwidth"):
        hosting_map(INV, Grid(L=38e-6), {"pll_bandwidth": [0.0, 5.0]})
    with pytest.raises(ValueError, match="margin"):
        hosting_map(INV.with_pll(5.0), Grid(L=38e-6), {"Ssc": [3e6]}, margin=0.1)
    scan = Scan.from_model(INV, np.geomspace(1.0, 1e4, 200))
    with pytest.raises(ValueError, match="pll_bandwidth"):
        hosting_map(scan, Grid(L=38e-6), {"pll_bandwidth": [5.0]})
