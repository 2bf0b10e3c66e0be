"""The stability rule shared by the Nyquist verdicts (criteria.nyquist.stability_rule)
and its effect on populations with a class that is unstable alone.

A class unstable on a stiff bus has differential modes (between identical
inverters) that see the stiff bus, so two or more of them are unstable
whatever the grid; one of them behind a soft grid may well be stable. The
reference for that is the circuit model of tests/references/lcl.py:
N identical inverters on an R = 0 grid have the common mode of one inverter
behind LT + N L_g and differential modes of the inverter alone."""

import numpy as np
import pytest

from criteria import is_stable
from criteria.loci import stability_rule
from impedance import Grid, Inverter
from tests.references import lcl as ref

GRID = Grid(L=38e-6, R=0.0)
BAD = Inverter.paper().with_delay(90e-6)      # past eq. 11's limit (85.9 us)
GOOD = Inverter.paper().with_delay(75e-6)


def test_rule_unstable_alone_class_from_two_inverters():
    Z = np.zeros(4, dtype=int)
    counts = np.array([[3.0, 2.0], [3.0, 1.0], [3.0, 0.0], [7.0, 0.5]])
    out = stability_rule(Z, [True, False], counts, np.zeros(4), True)
    # two bad inverters: a differential mode on the stiff bus; one: the aggregated
    # loop (Z, which counts its own RHP poles) decides
    assert out.tolist() == [False, True, True, True]


def test_rule_requires_no_rhp_pole_a_whole_count_and_a_resolved_locus():
    counts = np.array([[5.0]] * 4)
    out = stability_rule([0, 1, 0, 2], [True], counts, [0.0, 0.0, 0.3, 0.0], True)
    assert out.tolist() == [True, False, False, False]
    assert not stability_rule([0], [True], [[5.0]], [0.05], False).any()
    assert stability_rule([0], [True], [[5.0]], [0.05], True).all()


def test_reference_one_bad_inverter_is_stable_behind_the_grid_two_are_not():
    common_1 = ref.closed_loop_poles(BAD.replace(LT=BAD.LT + GRID.L), "pade6")
    alone = ref.closed_loop_poles(BAD, "pade6")
    assert common_1.real.max() < 0 < alone.real.max()


@pytest.mark.parametrize("method, delay", [("nyquist", "exact"), ("poles", "pade6"),
                                           ("sampled", "exact")])
def test_class_unstable_alone_at_count_two(method, delay):
    assert is_stable([(BAD, 1)], GRID, method=method, delay=delay).stable
    assert not is_stable([(BAD, 2)], GRID, method=method, delay=delay).stable
    # with a stable class beside it two are still unstable (differential mode)
    assert not is_stable([(GOOD, 5), (BAD, 2)], GRID, method=method, delay=delay).stable
