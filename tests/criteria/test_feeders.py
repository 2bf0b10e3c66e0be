"""Class feeders (one series R-L per class, shared by its inverters) against an
independent circuit model with every inverter, feeder and the grid as elements
(tests/references/feeder.py, Pade-2 delay)."""

import numpy as np
import pytest
import scipy.optimize
import xarray as xr

from criteria import critical_counts, generalized_nyquist, is_stable, stability_map, stable_counts
from impedance import Grid, Inverter, sweep

from tests.references import feeder as ref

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


def test_sampled_refuses_feeders_and_says_so():
    pop = [(_us(75), 3)]
    with pytest.raises(ValueError, match="method 'sampled' cannot represent class feeders.*"
                                         "'nyquist' or method='poles'"):
        is_stable(pop, GRID, method="sampled", delay="exact", feeders=[Grid(L=1e-6)])
    with pytest.raises(ValueError, match="method 'sampled' cannot represent class feeders"):
        critical_counts([], _us(75), GRID, method="sampled", delay="exact",
                        feeders=[Grid(L=1e-6)])
    # no feeder at all (None or zero) is accepted by every method
    assert is_stable(pop, GRID, method="poles", delay="pade2", feeders=[None]).stable


def _random_plant(rng, max_count=40):
    """1-3 classes (60-85 us), random counts, feeders L 0-20 uH and R 0-5 mOhm (each
    zero now and then), grid L 10-80 uH."""
    K = int(rng.integers(1, 4))
    pop = [(_us(float(rng.uniform(60, 85))), int(rng.integers(1, max_count + 1)))
           for _ in range(K)]
    fd = [Grid(L=float(rng.choice([0.0, rng.uniform(0, 20e-6)])),
               R=float(rng.choice([0.0, 0.0, rng.uniform(0, 5e-3)]))) for _ in range(K)]
    return pop, fd, Grid(L=float(rng.uniform(10e-6, 80e-6)))


@pytest.mark.slow
def test_pole_verdicts_with_feeders_equal_the_nyquist_verdicts_on_random_plants():
    rng = np.random.default_rng(14)
    judged = stable = ignoring = 0
    for _ in range(60):
        pop, fd, grid = _random_plant(rng)
        ny = is_stable(pop, grid, method="nyquist", delay="pade2", feeders=fd)
        if ny.closest_approach < 1e-3:              # too close to marginal to call
            continue
        po = is_stable(pop, grid, method="poles", delay="pade2", feeders=fd)
        gn = generalized_nyquist(pop, grid, fd, delay="pade2")
        assert po.stable == ny.stable == gn.stable, (pop, fd, grid)
        assert po.residual < 1e-6, (pop, fd, grid)    # poles against det(I + L) of the Norton model
        judged += 1
        stable += po.stable
        ignoring += is_stable(pop, grid, method="poles", delay="pade2").stable != po.stable
    # the plants cover both verdicts, and the feeders change some of them
    assert judged >= 50 and 10 <= stable <= judged - 10 and ignoring >= 3, \
        (judged, stable, ignoring)


def test_pole_locations_with_feeders_equal_the_circuit_model():
    """Rightmost pole and every pole (with the differential modes' multiplicity N - 1)
    against the model with every inverter and feeder written out."""
    rng = np.random.default_rng(7)
    plants = [_random_plant(rng, max_count=6) for _ in range(4)]
    plants.append(([(_us(67.5), 8), (_us(75), 12)], [None, Grid(L=5e-6, R=1e-3)], GRID))
    for pop, fd, grid in plants:
        v = is_stable(pop, grid, method="poles", delay="pade2", feeders=fd)
        want = ref.poles([(ref.params(inv), n, f.L if f else 0.0, f.R if f else 0.0)
                          for (inv, n), f in zip(pop, fd)], grid.L, grid.R)
        top = want[np.argmax(want.real)]
        assert abs(v.poles[0].real - top.real) < 1e-6 * abs(top), (pop, fd, v.poles[0], top)
        assert abs(abs(v.poles[0].imag) - abs(top.imag)) < 1e-6 * abs(top), (pop, fd)
        mult = np.array([1 if m == "aggregated" else pop[int(m[13:-1])][1] - 1 for m in v.modes])
        mine = np.repeat(v.poles, mult)
        assert mine.size == want.size
        cost = np.abs(mine[:, None] - want[None, :]) / np.maximum(np.abs(want[None, :]), 1.0)
        r, c = scipy.optimize.linear_sum_assignment(cost)
        assert cost[r, c].max() < 1e-5, (pop, fd)    # the reference pencil is badly scaled


@pytest.mark.slow
@pytest.mark.parametrize("R", [0.0, 1e-4, 1e-3])
def test_pole_critical_counts_with_a_feeder_equal_the_nyquist_boundaries(R):
    """Table III's plant (8 x 67.5 us, 38 uH) with 75 us inverters added behind a shared
    5 uH feeder: both methods give the same boundaries to 0.01 inverters. With R = 1 mOhm
    the feeder's N R damps the loop and no boundary is left up to 2000."""
    base, fd = [(_us(67.5), 8)], [None, Grid(L=5e-6, R=R)]
    ny = critical_counts(base, _us(75), GRID, delay="pade2", feeders=fd)
    po = critical_counts(base, _us(75), GRID, method="poles", delay="pade2", feeders=fd)
    assert len(po.counts) == len(ny.counts) and po.stable_at_start == ny.stable_at_start
    assert np.all(np.abs(np.subtract(po.counts, ny.counts)) < 0.01), (po.counts, ny.counts)
    assert np.allclose(po.frequencies, ny.frequencies, rtol=1e-3)
    # the circuit model (every inverter written out, so only small counts) on either
    # side of the first boundary, or across the counts where it lies without the feeder
    lo, hi = (int(np.floor(po.counts[0])), int(np.ceil(po.counts[0]))) if po.counts else (18, 25)
    left, right = (_reference(base + [(_us(75), n)], fd) for n in (lo, hi))
    assert left and right != bool(po.counts), (R, lo, hi)
    if R == 0.0:                                # the feeder moves the boundary down from 18.07
        assert 16 < po.counts[0] < 17.5
    r = stable_counts(base, _us(75), GRID, method="poles", delay="pade2", feeders=fd)
    assert r.ranges == stable_counts(base, _us(75), GRID, delay="pade2", feeders=fd).ranges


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
