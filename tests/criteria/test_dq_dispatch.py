"""A class whose admittance needs the dq model (a PLL or a dc-link loop) is never
judged on the frame-symmetric eqs. 6-9 model: is_stable and critical_counts pick
the dq criterion by themselves, and its verdict matches the dq closed-loop poles."""

import pytest

from criteria import is_stable
from criteria.dq import dq_pole_verdict
from impedance import DCLink, Grid, Inverter


@pytest.mark.parametrize("count", [1, 3, 6])
def test_dc_link_without_pll_is_judged_in_dq(count):
    inv = Inverter.paper().replace(dc_link=DCLink(C=10e-3, kp=1.0, ki=10.0))
    grid = Grid(L=10e-6)
    v = is_stable([(inv, count)], grid)
    assert type(v).__name__ == "DQVerdict"
    assert v.stable == dq_pole_verdict([(inv, count)], grid, delay="pade6").stable
