"""Class feeders (one series R-L per class, shared by its inverters) against an
independent circuit model with every inverter, feeder and the grid as elements
(tests/criteria/feeder_reference.py, Pade-2 delay)."""

import numpy as np
import pytest
import xarray as xr

from criteria import critical_counts, generalized_nyquist, is_stable, stability_map, stable_counts
from impedance import Grid, Inverter, sweep

import feeder_reference as ref

GRID = Grid(L=38e-6)


def _us(x):
    return Inverter.paper().with_delay(x * 1e-6)


def _reference(pop, feeders, grid=GRID):
    classes = [(ref.params(inv), n, f.L if f else 0.0, f.R if f else 0.0)
               for (inv, n), f in zip(pop, feeders)]
    return ref.stable(classes, grid.L, grid.R)


# (population, feeders): near boundaries, with classes unstable alone (90 us, past eq. 11)
CASES = [
    ([(_us(75), 17)], [Grid(L=5e-6)]),
    ([(_us(75), 19)], [Grid(L=2e-6)]),
    ([(_us(75), 25)], [Grid(L=40e-6)]),
    ([(_us(67.5), 8), (_us(75), 12)], [None, Grid(L=5e-6)]),
    ([(_us(67.5), 8), (_us(75), 14)], [Grid(L=20e-6), Grid(L=5e-6)]),
    ([(_us(67.5), 4), (_us(75), 4)], [Grid(L=100e-6), Grid(L=100e-6)]),
    ([(_us(90), 1), (_us(75), 10)], [None, Grid(L=5e-6)]),
    ([(_us(90), 1), (_us(75), 10)], [Grid(L=30e-6), None]),
    ([(_us(90), 2), (_us(75), 10)], [Grid(L=30e-6), None]),
    ([(_us(90), 3)], [Grid(L=100e-6)]),
    ([(_us(90), 1)], [Grid(L=5e-6)]),
    ([(_us(88), 1), (_us(67.5), 6)], [Grid(L=1e-6, R=1e-3), Grid(L=10e-6)]),
    ([(_us(82.5), 6), (_us(67.5), 10)], [Grid(L=10e-6, R=2e-3), Grid(L=3e-6)]),
]


def test_verdicts_with_feeders_equal_the_circuit_model():
    ignoring = folding = 0
    for pop, fd in CASES:
        truth = _reference(pop, fd)
        assert is_stable(pop, GRID, delay="pade2", feeders=fd).stable == truth, (pop, fd)
        assert generalized_nyquist(pop, GRID, fd, delay="pade2").stable == truth, (pop, fd)
        # the test can tell: ignoring the feeders, or folding each into LT + N Lf (which
        # judges the class alone with the wrong inductance), is wrong in some cases
        ignoring += is_stable(pop, GRID, delay="pade2").stable != truth
        folded = [(inv.replace(LT=inv.LT + n * (f.L if f else 0.0)), n)
                  for (inv, n), f in zip(pop, fd)]
        folding += is_stable(folded, GRID, delay="pade2").stable != truth
    assert ignoring >= 3 and folding >= 1, (ignoring, folding)


def test_critical_counts_with_a_feeder_bracket_the_circuit_verdicts():
    # one class behind a 2 uH feeder: the lower boundary moves from 19.91 to about
    # 19.91 * 38 / 40 = 18.9 (the class sees Lf + Lg)
    b = critical_counts([], _us(75), GRID, feeders=[Grid(L=2e-6)], delay="pade2", n_max=60)
    assert len(b) >= 1 and 18 < b[0] < 19
    assert _reference([(_us(75), 18)], [Grid(L=2e-6)])
    assert not _reference([(_us(75), 19)], [Grid(L=2e-6)])
    r = stable_counts([], _us(75), GRID, feeders=[Grid(L=2e-6)], delay="pade2", n_max=60)
    assert r.ranges[0] == (0, 18)


def test_two_class_boundary_with_feeders_is_confirmed_on_both_sides():
    base = [(_us(67.5), 8)]
    fd = [Grid(L=20e-6), Grid(L=5e-6)]           # base class, then the added one
    b = critical_counts(base, _us(75), GRID, feeders=fd, delay="pade2", n_max=60)
    assert len(b) >= 1
    c = b[0]
    lo, hi = int(np.floor(c)), int(np.ceil(c))
    assert _reference(base + [(_us(75), lo)], fd) != _reference(base + [(_us(75), hi)], fd)
    for n, want in ((c - 0.01, True), (c + 0.01, False)):
        assert is_stable(base + [(_us(75), n)], GRID, delay="pade2", feeders=fd).stable == want
    # without the feeders the boundary is elsewhere
    assert abs(critical_counts(base, _us(75), GRID, delay="pade2", n_max=60)[0] - c) > 0.5


def test_added_class_unstable_alone_with_feeders():
    fd = [None, Grid(L=5e-6)]
    r = stable_counts([(_us(75), 10)], _us(90), GRID, feeders=fd, n_max=50)
    assert [a.role for a in r.boundaries.unstable_alone] == ["added"]
    assert all(hi <= 1 for _, hi in r.ranges)
    assert not _reference([(_us(75), 10), (_us(90), 2)], fd)       # N = 2: differential modes
    assert ((0, 1) in r.ranges) == _reference([(_us(75), 10), (_us(90), 1)], fd)


def test_feeders_are_refused_where_the_model_cannot_hold_them():
    pop = [(_us(75), 3)]
    for method, delay in (("poles", "pade2"), ("sampled", "exact")):
        with pytest.raises(ValueError, match="cannot represent class feeders"):
            is_stable(pop, GRID, method=method, delay=delay, feeders=[Grid(L=1e-6)])
        with pytest.raises(ValueError, match="cannot represent class feeders"):
            critical_counts([], _us(75), GRID, method=method, delay=delay,
                            feeders=[Grid(L=1e-6)])
    # no feeder at all (None or zero) is accepted by every method
    assert is_stable(pop, GRID, method="poles", delay="pade2", feeders=[None]).stable


@pytest.mark.parametrize("feeders, message", [
    ([Grid(L=1e-6)] * 2, "one impedance per class"),
    ([1e-6], "must be a Grid"),
    (Grid(L=1e-6), "sequence"),
])
def test_bad_feeders(feeders, message):
    with pytest.raises(ValueError, match=message):
        is_stable([(_us(75), 3)], GRID, feeders=feeders)


def test_stability_map_with_feeders_equals_single_verdicts():
    ds = sweep({"a": _us(67.5), "b": _us(75)}, GRID, np.geomspace(1, 1e4, 50))
    rows = np.array([[8, 12], [8, 14], [4, 19], [0, 19]], dtype=float)
    fd = [Grid(L=20e-6), Grid(L=5e-6)]
    m = stability_map(ds, xr.DataArray(rows, dims=("n", "inverter"),
                                       coords={"inverter": ["a", "b"]}), feeders=fd)
    want = [is_stable([(_us(67.5), a), (_us(75), b)], GRID, feeders=fd).stable for a, b in rows]
    assert m["stable"].values.astype(bool).tolist() == want
    assert float(m["feeder_L"].sel(inverter="b")) == 5e-6


def test_generalized_verdict_says_why_between_inverters_of_a_class():
    v = generalized_nyquist([(_us(90), 3), (_us(75), 5)], GRID, [Grid(L=100e-6), None])
    assert not v.stable
    assert not v.alone[0].stable and v.alone[1].stable
    assert any("differential modes" in n and "90 us" in n for n in v.notes)
