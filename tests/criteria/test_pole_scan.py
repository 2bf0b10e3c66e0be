"""The pole method's hinted scan (criteria/poles.py): the frequency-domain
counts only place scan points; the verdict stays the eigenvalues'."""

import pytest

import criteria.poles as poles
from criteria import critical_counts
from impedance import Grid, Inverter

GRID = Grid(L=38e-6)


@pytest.mark.parametrize("base, Td", [((), 75e-6), ((), 82.5e-6), (((67.5e-6, 8),), 79.5e-6)])
def test_hinted_scan_equals_the_dense_scan(base, Td):
    inv = Inverter.paper()
    b = [(inv.with_delay(d), n) for d, n in base]
    dense = poles.pole_critical_counts(b, inv.with_delay(Td), GRID, n_max=400, scan="dense")
    hinted = critical_counts(b, inv.with_delay(Td), GRID, method="poles", delay="pade2", n_max=400)
    hinted = list(zip(hinted.counts, hinted.frequencies))
    assert len(dense) == len(hinted) >= 1
    for (c1, f1), (c2, f2) in zip(dense, hinted):
        assert c2 == pytest.approx(c1, rel=1e-8)
        assert f2 == pytest.approx(f1, rel=1e-6)


def test_wrong_or_missing_hints_do_not_change_the_verdict():
    inv = Inverter.paper()
    hints = list(critical_counts([], inv, GRID, delay="pade2", n_max=400).candidates)
    right = poles.pole_critical_counts([], inv, GRID, n_max=400, hints=hints)
    wrong = poles.pole_critical_counts([], inv, GRID, n_max=400, hints=[123.4, 250.0])  # nothing there
    none = poles.pole_critical_counts([], inv, GRID, n_max=400)
    assert [c for c, _ in wrong] == pytest.approx([c for c, _ in right], rel=1e-8)
    assert [c for c, _ in none] == pytest.approx([c for c, _ in right], rel=1e-8)


def test_scan_name_is_checked():
    with pytest.raises(ValueError, match="scan"):
        poles.pole_critical_counts([], Inverter.paper(), GRID, scan="fast")
