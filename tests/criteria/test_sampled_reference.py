"""The exact sampled-data verdict against the continuous Nyquist verdict on the
paper's populations (issue 5): they agree away from the boundaries, and where
they differ the disagreement is confined to the band between the two methods'
boundaries, whose width is bounded here and reported by `pvhosting reproduce`."""

import numpy as np
import pytest
import xarray as xr

from criteria import critical_counts, delay_limit, stability_map
from criteria.sampled import sampled_verdict
from impedance import Grid, Inverter, sweep
from studies.problems import paper_problems

GRID = Grid(L=38e-6)
PROBLEMS = paper_problems(Inverter.paper(), include_zero_delay=False)
# Table II by default; Tables III-IV (about 1 s each) with the slow cases
CASES = [p if p.table == "II" else pytest.param(p, marks=pytest.mark.slow) for p in PROBLEMS]


@pytest.mark.parametrize("problem", CASES, ids=lambda p: p.label)
def test_disagreement_only_between_the_two_boundaries(problem):
    counts = np.arange(1, 1001, dtype=float)
    sampled = np.array([sampled_verdict(list(problem.base) + [(problem.added, n)], GRID).stable
                        for n in counts])
    classes = {f"b{i}": inv for i, (inv, _) in enumerate(problem.base)}
    classes["add"] = problem.added
    rows = np.zeros((counts.size, len(classes)))
    for i, (_, n) in enumerate(problem.base):
        rows[:, i] = n
    rows[:, -1] = counts
    ds = sweep(classes, GRID, np.geomspace(1, 1e4, 50))
    nyq = stability_map(ds, xr.DataArray(rows, dims=("n", "inverter"),
                                         coords={"inverter": list(classes)}))["stable"].values == 1
    bn = critical_counts(problem.base, problem.added, GRID, method="nyquist")
    bs = critical_counts(problem.base, problem.added, GRID, method="sampled")
    assert len(bn) == len(bs) == 2
    allowed = np.zeros(counts.size, dtype=bool)
    # the sampled model moves the lower boundary up by at most 3 inverters and the
    # upper one down by at most 13 (the report's figures; largest at 75 us added)
    assert 0 < bs[0] - bn[0] <= 3.0, (bn[0], bs[0])
    assert 0 < bn[1] - bs[1] <= 13.5, (bn[1], bs[1])
    for cn, cs in zip(bn, bs):
        allowed |= (counts >= min(cn, cs)) & (counts <= max(cn, cs))
    differ = sampled != nyq
    assert not np.any(differ & ~allowed), counts[differ & ~allowed]
    # and the band is really there in both
    assert 0 < (~sampled).sum() < counts.size


def test_delay_limits_close():
    inv = Inverter.paper()
    ny = delay_limit(inv, method="nyquist")
    sa = delay_limit(inv, method="sampled")
    assert abs(ny.Td - sa.Td) < 1e-6
    assert abs(ny.frequency - sa.frequency) < 50
