"""Accepted parameter ranges (impedance.checks): the edges are accepted, just
outside is refused at once with the range in the message."""

import time

import numpy as np
import pytest

from impedance import Grid, Inverter
from impedance import checks
from impedance.sweeps import check_frequency, frequency_grid

PAPER = Inverter.paper()

EDGES = [  # field, largest accepted, smallest refused above it
    ("Td", checks.TD_MAX, checks.TD_MAX * (1 + 1e-9)),
    ("L1", checks.INDUCTANCE_MAX, checks.INDUCTANCE_MAX * (1 + 1e-9)),
    ("L2", checks.INDUCTANCE_MAX, 1e300),
    ("LT", checks.INDUCTANCE_MAX, np.nextafter(checks.INDUCTANCE_MAX, 2)),
    ("Cf", checks.CAPACITANCE_MAX, checks.CAPACITANCE_MAX * (1 + 1e-9)),
    ("kp", checks.GAIN_MAX, checks.GAIN_MAX * (1 + 1e-9)),
    ("kd", checks.GAIN_MAX, 1e9),
    ("Vdc", checks.VDC_MAX, checks.VDC_MAX * (1 + 1e-9)),
    ("omega_0", checks.ANGULAR_FREQUENCY_MAX, checks.ANGULAR_FREQUENCY_MAX * (1 + 1e-9)),
    ("rating", checks.RATING_MAX, checks.RATING_MAX * 2),
]


@pytest.mark.parametrize("name, inside, outside", EDGES)
def test_inverter_range_edges(name, inside, outside):
    assert getattr(PAPER.replace(**{name: inside}), name) == inside
    t = time.perf_counter()
    with pytest.raises(ValueError, match=rf"^{name} must be at most .*accepted range"):
        PAPER.replace(**{name: outside})
    assert time.perf_counter() - t < 0.05


def test_paper_values_are_well_inside():
    assert 0 < PAPER.Td < checks.TD_MAX / 100 and PAPER.L1 < checks.INDUCTANCE_MAX / 1000


@pytest.mark.parametrize("field, inside, outside", [
    ("L", checks.INDUCTANCE_MAX, 1e300), ("R", checks.RESISTANCE_MAX, checks.RESISTANCE_MAX * (1 + 1e-9))])
def test_grid_range_edges(field, inside, outside):
    assert getattr(Grid(**{"L": 1e-6, field: inside}), field) == inside
    with pytest.raises(ValueError, match=rf"{field} must be at most .*\[0, "):
        Grid(**{"L": 1e-6, field: outside})


def test_seconds_of_delay_refused():
    for Td in (1e9 * 1e-6, 2.0, 0.0100001):
        with pytest.raises(ValueError, match=r"Td must be at most 0.01 \[s\]"):
            PAPER.with_delay(Td)


def test_frequency_grid_limits_are_checked_before_allocating():
    assert frequency_grid(1.0, checks.FREQUENCY_MAX, 3)[-1] == pytest.approx(checks.FREQUENCY_MAX)
    t = time.perf_counter()
    with pytest.raises(ValueError, match="points must be an integer in"):
        frequency_grid(1.0, 1e4, checks.FREQUENCY_POINTS_MAX + 1)
    with pytest.raises(ValueError, match="points"):
        frequency_grid(1.0, 1e4, 10**10)
    with pytest.raises(ValueError, match="f_max must be at most"):
        frequency_grid(1.0, checks.FREQUENCY_MAX * 1.001, 10)
    assert time.perf_counter() - t < 0.05
    assert check_frequency([1.0, checks.FREQUENCY_MAX]).size == 2
    with pytest.raises(ValueError, match=r"in \(0, 1e\+08\]"):
        check_frequency([1.0, checks.FREQUENCY_MAX * (1 + 1e-9)])
