"""The last stable range ends at n_max itself (issue 14, item 10).

``stable_counts``: "The last stretch ends at ``n_max`` (included)", so a plant stable
up to ``n_max`` reports its top range ending at ``floor(n_max)``; below an upper
boundary ``c`` the first stable integer is ``floor(c) + 1``, above a lower one the
last is ``ceil(c) - 1``. The integers are computed here from the boundaries, and the
verdicts at them and next to them are checked with :func:`criteria.is_stable`.
The hosting map's bands (``stable_low``/``stable_high``) follow the same rule.
"""

import math

import pytest

from criteria import critical_counts, is_stable, stable_counts
from criteria.hosting import hosting_map
from impedance import Grid, Inverter

W1 = 2 * math.pi * 50.0


@pytest.fixture
def inv():
    return Inverter.paper()


@pytest.mark.parametrize("n_max", [40, 37.5])
def test_plant_stable_to_n_max_ends_at_floor_n_max(inv, n_max):
    grid = Grid(L=38e-6, R=W1 * 38e-6 / 10)          # X/R = 10: no boundary up to 1000
    r = stable_counts((), inv, grid, n_max=n_max)
    assert r.boundaries.counts == ()
    top = math.floor(n_max)
    assert r.ranges == ((0, top),)
    assert is_stable([(inv, top)], grid).stable
    ds = hosting_map(inv, grid, {"Td": [75e-6]}, n_max=n_max)
    assert ds["hosting_count"].item() == top
    assert ds["stable_high"].values[0, 0] == top


@pytest.mark.parametrize("n_max", [1000, 850.5])
def test_upper_range_from_first_stable_integer_to_n_max(inv, n_max):
    grid = Grid(L=38e-6)                              # Table II, 75 us: 20 and 708
    b = critical_counts((), inv, grid, n_max=n_max)
    assert len(b.counts) == 2 and b.stable_at_start
    last_low = math.ceil(b.counts[0]) - 1             # 19.91 -> 19
    first_high = math.floor(b.counts[1]) + 1          # 708.76 -> 709
    top = math.floor(n_max)
    r = stable_counts((), inv, grid, n_max=n_max)
    assert r.ranges == ((0, last_low), (first_high, top))
    for n, stable in ((last_low, True), (last_low + 1, False), (first_high - 1, False),
                      (first_high, True), (top, True)):
        assert is_stable([(inv, n)], grid).stable is stable, n
    ds = hosting_map(inv, grid, {"Td": [75e-6]}, n_max=n_max)
    assert ds["stable_low"].values[0, :2].tolist() == [0, first_high]
    assert ds["stable_high"].values[0, :2].tolist() == [last_low, top]
