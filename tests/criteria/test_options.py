"""Unknown keyword options are errors, never dropped (issue 14): critical_counts(...,
foo=1) used to return the same boundaries as without it."""

import pytest

from criteria import critical_counts, is_stable, stable_counts
from criteria.options import check_options
from impedance import PLL, Grid, Inverter

GRID = Grid(L=38e-6)
INV = Inverter.paper()


@pytest.mark.parametrize("call, text", [
    (lambda: critical_counts([], INV, GRID, foo=1),
     "critical_counts() got an unexpected keyword argument 'foo' (known for method 'nyquist': none)"),
    (lambda: stable_counts([], INV, GRID, foo=1),
     "stable_counts() got an unexpected keyword argument 'foo' (known for method 'nyquist': none)"),
    (lambda: critical_counts([], INV, GRID, method="sampled", frequency=[1.0, 2.0]),
     "critical_counts() got an unexpected keyword argument 'frequency' (known for method "
     "'sampled': Ts, discretization)"),
    (lambda: stable_counts([(INV, 2)], INV, GRID, method="poles", delay="pade2", Ts=5e-5),
     "stable_counts() got an unexpected keyword argument 'Ts' (known for method 'poles': none)"),
    (lambda: is_stable([(INV, 1)], GRID, Ts=5e-5),
     "is_stable() got an unexpected keyword argument 'Ts' (known for method 'nyquist': frequency)"),
    (lambda: is_stable([(INV, 1)], GRID, method="sampled", u_grid_rms=156.0),
     "is_stable() got an unexpected keyword argument 'u_grid_rms' (known for method 'sampled': "
     "Ts, discretization)"),
])
def test_unknown_options_raise_type_error(call, text):
    with pytest.raises(TypeError) as err:
        call()
    assert str(err.value) == text


def test_dq_classes_take_the_operating_point_options():
    pll = INV.replace(pll=PLL(20.0, 0.8))
    check_options("critical_counts", "nyquist", {"u_grid_rms": 156.0, "f1": 50.0, "tol": 1e-3},
                  [], pll)
    check_options("is_stable", "nyquist", {"u_grid_rms": 156.0, "f1": 50.0}, [(pll, 1)])
    with pytest.raises(TypeError, match=r"'frequency' \(known for method 'nyquist' with a PLL "
                                        r"class \(dq\): u_grid_rms, f1\)"):
        check_options("is_stable", "nyquist", {"frequency": [1.0]}, [(pll, 1)])
    with pytest.raises(TypeError, match="'u_grid_rms'"):     # no PLL: not a dq problem
        check_options("critical_counts", "nyquist", {"u_grid_rms": 156.0}, [], INV)


def test_known_options_still_work():
    a = critical_counts([], INV, GRID, method="sampled", Ts=50e-6)
    b = critical_counts([], INV, GRID, method="sampled", Ts=50e-6, discretization="tustin_prewarp")
    assert a.counts == b.counts and len(a.counts) == 2
    import numpy as np
    v = is_stable([(INV, 5)], GRID, frequency=np.geomspace(1.0, 1e5, 20000))
    assert v.stable is True                         # Table II, 75 us: stable for N < 20
