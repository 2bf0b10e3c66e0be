"""Independent verdicts agree: impedance-ratio Nyquist (exact and Pade-2, from
the transfer functions of eqs. 6-9) against closed-loop poles (Pade-2, from the
circuit's state space, built separately in impedance/statespace.py)."""

import numpy as np
import pytest
import xarray as xr

from criteria import critical_counts, stability_map
from criteria.poles import root_locus
from impedance import Grid, Inverter, sweep
from studies.problems import paper_problems

GRID = Grid(L=38e-6)
PROBLEMS = paper_problems(Inverter.paper(), include_zero_delay=False)


def _nyquist_every_count(problem, delay, counts):
    classes = {f"b{i}": inv for i, (inv, _) in enumerate(problem.base)}
    classes["add"] = problem.added
    ds = sweep(classes, GRID, np.geomspace(1, 1e4, 50), delay=delay)
    rows = np.zeros((counts.size, len(classes)))
    for i, (_, n) in enumerate(problem.base):
        rows[:, i] = n
    rows[:, -1] = counts
    da = xr.DataArray(rows, dims=("n", "inverter"), coords={"inverter": list(classes)})
    return stability_map(ds, da)["stable"].values.astype(bool)


@pytest.mark.parametrize("problem", [p if p.table != "IV" else pytest.param(p, marks=pytest.mark.slow)
                                     for p in PROBLEMS], ids=lambda p: p.label)   # Table IV: slow
def test_integer_verdicts_agree_over_0_to_1000(problem):
    # issue 3: at every integer count the three verdicts agree
    counts = np.arange(0 if problem.base else 1, 1001, dtype=float)
    exact = _nyquist_every_count(problem, "exact", counts)
    pade2 = _nyquist_every_count(problem, "pade2", counts)
    locus = root_locus(problem.base, problem.added, GRID, counts, delay="pade2")
    poles = locus.spectral_abscissa < 0
    np.testing.assert_array_equal(exact, poles)
    np.testing.assert_array_equal(pade2, poles)
    assert 0 < (~poles).sum() < counts.size          # the band is there, not everywhere


@pytest.mark.parametrize("problem", PROBLEMS, ids=lambda p: p.label)
def test_critical_counts_agree_to_a_hundredth(problem):
    ny = critical_counts(problem.base, problem.added, GRID, method="nyquist", delay="exact")
    ny2 = critical_counts(problem.base, problem.added, GRID, method="nyquist", delay="pade2")
    po = critical_counts(problem.base, problem.added, GRID, method="poles", delay="pade2")
    assert len(ny) == len(po) == len(ny2) == 2
    np.testing.assert_allclose(ny.counts, po.counts, atol=0.01)
    np.testing.assert_allclose(ny2.counts, po.counts, atol=1e-4)
    np.testing.assert_allclose(ny.frequencies, po.frequencies, rtol=1e-3)


def _random_plant(rng):
    paper = Inverter.paper()

    def inv():
        if rng.random() < 0.5:                      # the paper's inverter, perturbed
            f = lambda: rng.uniform(0.7, 1.3)       # noqa: E731
            return paper.replace(L1=paper.L1 * f(), L2=paper.L2 * f(), Cf=paper.Cf * f(),
                                 kp=paper.kp * f(), kd=paper.kd * f(),
                                 Td=rng.uniform(50e-6, 88e-6))
        return Inverter(L1=rng.uniform(30e-6, 300e-6), L2=rng.uniform(10e-6, 100e-6),
                        Cf=rng.uniform(30e-6, 300e-6), kp=rng.uniform(0.0005, 0.004),
                        kr=rng.uniform(0.2, 2.0), omega_i=np.pi, omega_0=100 * np.pi,
                        kd=rng.uniform(0.0, 0.005), Vdc=rng.uniform(500, 1200),
                        Td=rng.uniform(0.0, 130e-6), LT=rng.choice([0.0, rng.uniform(0, 30e-6)]))
    grid = Grid(L=rng.uniform(2e-6, 100e-6), R=rng.choice([0.0, rng.uniform(0, 5e-3)]))
    base = [(inv(), float(rng.integers(1, 30))) for _ in range(rng.integers(0, 3))]
    return base, inv(), grid


@pytest.mark.slow
def test_randomized_plants_agree():
    # 200 plants, fixed seed: some unstable alone, some near a boundary
    rng = np.random.default_rng(20261212)
    n_alone_unstable = n_with_boundary = 0
    for k in range(200):
        base, added, grid = _random_plant(rng)
        ny = critical_counts(base, added, grid, method="nyquist", delay="pade2", n_max=500)
        po = critical_counts(base, added, grid, method="poles", delay="pade2", n_max=500)
        assert len(ny) == len(po), (k, ny, po)
        np.testing.assert_allclose(ny.counts, po.counts, atol=0.01, err_msg=str(k))
        assert ny.stable_at_start == po.stable_at_start, k
        n_with_boundary += len(ny) > 0
        if any(a.role == "added" for a in ny.unstable_alone):
            n_alone_unstable += 1
        # and the verdicts themselves, at counts near each boundary
        from criteria import is_stable
        for c in ny.counts[:2]:
            for n in (c * 0.999, c * 1.001):
                pop = base + [(added, n)]
                assert is_stable(pop, grid, "nyquist", "pade2").stable == \
                    is_stable(pop, grid, "poles", "pade2").stable, (k, n)
    # the sample must exercise both situations, not only easy plants
    assert n_alone_unstable >= 20 and n_with_boundary >= 40, (n_alone_unstable, n_with_boundary)
