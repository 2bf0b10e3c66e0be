"""The batched boundary solver against the per-problem path and the generalized Nyquist
criterion (issue 10)."""

import numpy as np
import pytest

from criteria import critical_counts, delay_limit
from criteria.nyquist import nyquist_verdict
from criteria.batch import BoundaryProblem, solve_boundaries
from criteria.generalized import generalized_nyquist, return_ratio
from impedance import Grid, Inverter
from studies.problems import paper_problems


@pytest.fixture
def inv():
    return Inverter.paper()


def _same(batch, i, ref):
    c = batch.counts[i][~np.isnan(batch.counts[i])]
    f = batch.frequencies[i][~np.isnan(batch.frequencies[i])]
    assert len(c) == len(ref.counts), (c, ref.counts)
    np.testing.assert_allclose(c, ref.counts, atol=1e-6, rtol=0)
    np.testing.assert_allclose(f, ref.frequencies, rtol=1e-6)
    assert bool(batch.stable_at_start[i]) == ref.stable_at_start
    assert batch.notes[i] == ""


def test_paper_tables_equal_per_problem_critical_counts(inv):
    grid = Grid(L=38e-6, R=0)
    probs = paper_problems(inv)
    batch = solve_boundaries([(p.base, p.added, grid) for p in probs])
    assert len(batch) == 24
    assert np.sum(~np.isnan(batch.counts)) == 46
    for i, p in enumerate(probs):
        _same(batch, i, critical_counts(p.base, p.added, grid))
    # Table II, 75 us: the paper prints N < 20, N > 708 (data/paper_tables.csv)
    assert np.nanmax(batch.counts[2]) == pytest.approx(708.76, abs=0.05)


def test_random_plants_with_resistance_equal_per_problem(inv):
    rng = np.random.default_rng(0)
    probs = []
    for _ in range(10):
        base = tuple((inv.with_delay(rng.uniform(50e-6, 84e-6)), float(rng.integers(0, 40)))
                     for _ in range(rng.integers(0, 3)))
        added = inv.with_delay(rng.uniform(50e-6, 84e-6)).replace(kd=rng.uniform(0.0014, 0.002))
        grid = Grid(L=rng.uniform(20e-6, 60e-6), R=rng.uniform(0, 0.6e-3))
        probs.append(BoundaryProblem(base, added, grid, n_max=1500))
    batch = solve_boundaries(probs)
    # the draw has plants with two, one and no boundaries, and one unstable at the start
    assert {int(k) for k in np.sum(~np.isnan(batch.counts), axis=1)} == {0, 1, 2}
    assert not batch.stable_at_start.all()
    for i, p in enumerate(probs):
        _same(batch, i, critical_counts(p.base, p.added, p.grid, n_max=1500))


def test_pade_delay_equals_per_problem(inv):
    grid = Grid(L=38e-6, R=5e-3)
    p = paper_problems(inv)[6]
    batch = solve_boundaries([(p.base, p.added, grid)], delay="pade2")
    _same(batch, 0, critical_counts(p.base, p.added, grid, delay="pade2"))


def test_added_class_unstable_alone_is_searched_up_to_one(inv):
    grid = Grid(L=38e-6)
    bad = inv.with_delay(90e-6)                       # past the eq. 11 limit (85.92 us)
    batch = solve_boundaries([((), bad, grid), (((inv, 4.0),), bad, grid)])
    lim = delay_limit(inv)
    for i in range(2):
        assert not batch.stable_at_start[i] and batch.unstable_above[i] == 1.0
        assert np.all(np.nan_to_num(batch.counts[i]) < 1)
        (rec,) = batch.unstable_alone[i]
        assert rec.role == "added" and rec.Td == 90e-6 and "nyquist" in rec.criterion
        # the mode has moved a little from where it crossed the axis at the limit
        assert rec.frequency == pytest.approx(lim.frequency, rel=0.1)
    # alone on this grid one inverter (L2 + Lg) is stable: a boundary below 1; on the
    # base of four it is not
    assert np.sum(~np.isnan(batch.counts[0])) == 1 and nyquist_verdict([(bad, 1)], grid).stable
    assert np.all(np.isnan(batch.counts[1]))
    for n in (1, 2, 5, 40):
        assert not nyquist_verdict([(inv, 4.0), (bad, n)], grid).stable


def test_base_class_unstable_alone_makes_every_count_unstable(inv):
    grid = Grid(L=38e-6)
    bad = inv.with_delay(90e-6)
    batch = solve_boundaries([(((bad, 3.0),), inv, grid)])
    assert np.all(np.isnan(batch.counts[0])) and not batch.stable_at_start[0]
    assert [r.role for r in batch.unstable_alone[0]] == ["base"]
    for n in (1, 10, 800):
        assert not nyquist_verdict([(bad, 3.0), (inv, n)], grid).stable


def test_feeders_agree_with_generalized_nyquist(inv):
    grid = Grid(L=30e-6)
    c675, c825 = inv.with_delay(67.5e-6), inv.with_delay(82.5e-6)
    # a feeder shared by a class of N adds N Lf to its common mode: small values matter
    probs = [BoundaryProblem((), inv, grid, (Grid(L=0.03e-6, R=1e-4),), n_max=1200),
             BoundaryProblem(((c675, 6.0),), c825, grid,
                             (Grid(L=0.05e-6), Grid(L=0.02e-6, R=1e-4)), n_max=1200),
             BoundaryProblem(((c825, 2.0), (c675, 5.0)), inv, grid,
                             (None, Grid(L=0.04e-6), Grid(L=0.01e-6, R=5e-5)), n_max=1200)]
    plain = solve_boundaries([(p.base, p.added, grid, None, 1200) for p in probs])
    batch = solve_boundaries(probs)
    checked = 0
    for i, p in enumerate(probs):
        counts = batch.counts[i][~np.isnan(batch.counts[i])]
        freqs = batch.frequencies[i][~np.isnan(batch.frequencies[i])]
        assert len(counts) >= 1 and batch.notes[i] == ""
        assert np.nanmin(np.abs(counts - plain.counts[i][:len(counts)])) > 0.5  # feeders matter
        stable = bool(batch.stable_at_start[i])
        fd = [f or Grid(L=0.0) for f in p.feeders]
        for c, f in zip(counts, freqs):
            # the closed form puts a root of det(I + L) on the axis there
            pop = list(p.base) + [(p.added, c)]
            d = np.linalg.det(np.eye(len(pop)) + return_ratio(pop, grid, [2j * np.pi * f],
                                                              fd))[0]
            assert abs(d) < 1e-6
            for n, expect in ((np.floor(c), stable), (np.ceil(c), not stable)):
                if abs(n - c) > 0.01 and n >= 1:
                    v = generalized_nyquist(list(p.base) + [(p.added, n)], grid, feeders=fd)
                    assert v.stable == expect, (i, c, n)
                    checked += 1
            stable = not stable
    assert checked >= 8


def test_bad_input(inv):
    grid = Grid(L=38e-6)
    with pytest.raises(ValueError, match="method='nyquist'"):
        solve_boundaries([((), inv, grid)], method="poles")
    with pytest.raises(ValueError, match="feeders"):
        solve_boundaries([BoundaryProblem((), inv, grid, (Grid(L=1e-6), None))])
    with pytest.raises(ValueError, match="n_max"):
        solve_boundaries([BoundaryProblem((), inv, grid, n_max=0)])
    with pytest.raises(ValueError, match="delay"):
        solve_boundaries([((), inv, grid)], delay="pade9")


# --- the batched solver against the old per-problem search (tests/references/per_problem.py)

def _equal_to_reference(batch, i, ref):
    b = batch.boundaries(i)
    assert len(b.counts) == len(ref.counts), (i, b.counts, ref.counts)
    np.testing.assert_allclose(b.counts, ref.counts, atol=1e-6, rtol=0)
    np.testing.assert_allclose(b.frequencies, ref.frequencies, rtol=1e-6)
    assert b.stable_at_start == ref.stable_at_start, i
    assert b.unstable_alone == ref.unstable_alone, i
    assert b.unstable_above == ref.unstable_above, i


def test_batch_equals_old_per_problem_search_on_the_paper_tables(inv):
    from tests.references.per_problem import reference_critical_counts
    grid = Grid(L=38e-6, R=0)
    probs = paper_problems(inv)
    batch = solve_boundaries([(p.base, p.added, grid) for p in probs])
    for i, p in enumerate(probs):
        _equal_to_reference(batch, i, reference_critical_counts(p.base, p.added, grid))
    assert sum(len(batch.boundaries(i)) for i in range(len(probs))) == 46


def test_batch_equals_old_per_problem_search_on_random_and_odd_plants(inv):
    from tests.references.per_problem import reference_critical_counts
    rng = np.random.default_rng(7)
    bad = inv.with_delay(90e-6)                       # past the eq. 11 limit: unstable alone
    probs = []
    for k in range(8):                                # resistance, mixed bases, kd retuned
        base = tuple((inv.with_delay(rng.uniform(50e-6, 84e-6)), float(rng.integers(1, 30)))
                     for _ in range(rng.integers(0, 3)))
        added = inv.with_delay(rng.uniform(50e-6, 84e-6)).replace(kd=rng.uniform(0.0014, 0.002))
        grid = Grid(L=rng.uniform(20e-6, 60e-6), R=rng.uniform(0, 0.6e-3))
        fd = None
        if k % 2:                                     # class feeders, some with resistance
            fd = tuple(Grid(L=rng.uniform(0.01e-6, 0.05e-6), R=rng.uniform(0, 1e-4))
                       for _ in range(len(base) + 1))
        probs.append(BoundaryProblem(base, added, grid, fd, n_max=1200))
    soft, stiff = Grid(L=300e-6, R=1e-3), Grid(L=10e-6)
    probs += [BoundaryProblem((), bad, soft), BoundaryProblem((), bad, stiff),
              BoundaryProblem(((inv, 4.0),), bad, soft),          # added alone, plain base
              BoundaryProblem(((bad, 0.5),), bad, soft),          # same class: above 1 - 0.5
              BoundaryProblem(((bad, 1.0),), inv, soft, n_max=500),  # base alone, count 1
              BoundaryProblem(((bad, 3.0),), inv, soft),          # base alone, count 3
              BoundaryProblem(((bad, 1.0),), inv, soft, (Grid(L=0.02e-6), None), n_max=500)]
    batch = solve_boundaries(probs)
    for i, p in enumerate(probs):
        ref = reference_critical_counts(p.base, p.added, p.grid, n_max=p.n_max,
                                        feeders=p.feeders)
        _equal_to_reference(batch, i, ref)
    assert any(len(batch.boundaries(i)) for i in range(8, len(probs)))


def test_stability_map_shared_grid_equals_per_population_refinement(inv):
    """The fast shared-grid winding of stability_map against the per-population refined
    Nyquist path, on random 3-class populations (one class unstable alone)."""
    import xarray as xr

    from criteria import stability_map
    from criteria.maps import _refined_verdicts
    from criteria.nyquist import ModelLoop
    from impedance import sweep
    rng = np.random.default_rng(11)
    classes = {"a": inv.with_delay(60e-6), "b": inv.with_delay(82.5e-6),
               "c": inv.with_delay(90e-6)}                # c: unstable alone
    for grid in (Grid(L=38e-6), Grid(L=25e-6, R=3e-3)):
        rows = rng.integers(0, 600, (200, 3)).astype(float)
        rows[:, 2] = rng.integers(0, 3, 200)
        rows[rows.sum(axis=1) == 0, 0] = 1
        ds = sweep(classes, grid, np.geomspace(1, 1e5, 50))
        m = stability_map(ds, xr.DataArray(rows, dims=("n", "inverter"),
                                           coords={"inverter": list(classes)}))
        N, P, stable, _ = _refined_verdicts(ModelLoop(list(classes.values()), grid, "exact"), rows)
        np.testing.assert_array_equal(m["stable"].values.astype(bool), stable)
        np.testing.assert_array_equal(m["encirclements"].values, N)
        np.testing.assert_array_equal(m["open_loop_rhp_poles"].values, P)
        assert 0 < stable.mean() < 1 or grid.R
        # two verdicts by hand: the c class twice is unstable whatever the rest
        assert not m["stable"].values[rows[:, 2] == 2].any()
