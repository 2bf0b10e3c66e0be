"""The calibration's minimizers equal scipy.optimize's to the last bit (they are its
loops, without its import), on test functions and on the calibration itself (the scalar
one, criteria.roots.bounded_minimum, also in tests/criteria/test_roots.py)."""

import numpy as np
import pytest
from scipy.optimize import minimize, minimize_scalar

from studies.minimize import nelder_mead

def _rosen(x):
    return (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2


SIMPLEX = [
    (_rosen, [[-1.2, 1.0], [-1.1, 1.0], [-1.2, 1.1]]),
    (lambda x: (x[0] - 2) ** 2 + abs(x[1]) * 3, [[0.0, 0.0], [0.01, 0.0], [0.0, 0.01]]),
    (lambda x: np.sum((x - [1, -2, 3]) ** 4), [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]),
]


@pytest.mark.parametrize("k", range(len(SIMPLEX)))
@pytest.mark.parametrize("maxfev", [None, 30])               # 30: the budget runs out
def test_nelder_mead_is_scipys(k, maxfev):
    f, sim = SIMPLEX[k]
    opts = {"xatol": 1e-5, "fatol": 1e-6, "initial_simplex": sim}
    if maxfev:
        opts["maxfev"] = maxfev
    ref = minimize(f, x0=sim[0], method="Nelder-Mead", options=opts)
    np.testing.assert_array_equal(nelder_mead(f, sim, xatol=1e-5, fatol=1e-6, maxfev=maxfev),
                                  ref.x)


def test_a_bad_simplex_is_refused():
    with pytest.raises(ValueError, match="simplex"):
        nelder_mead(abs, [[0.0, 1.0]])


def test_the_calibrated_grid_is_the_same_as_with_scipy(monkeypatch):
    from impedance import Inverter
    from studies import calibration
    from studies.problems import paper_problems
    table2 = [p for p in paper_problems(Inverter.paper())
              if p.table == "II" and p.added.Td > 0]
    ours = calibration.calibrate_grid(table2, fit_R=True)
    monkeypatch.setattr(calibration, "bounded_minimum", lambda f, lo, hi, xatol: minimize_scalar(
        f, bounds=(lo, hi), method="bounded", options={"xatol": xatol}).x)
    monkeypatch.setattr(calibration, "nelder_mead", lambda f, sim, xatol, fatol: minimize(
        f, x0=sim[0], method="Nelder-Mead",
        options={"xatol": xatol, "fatol": fatol, "initial_simplex": sim}).x)
    ref = calibration.calibrate_grid(table2, fit_R=True)
    assert (ours.grid.L, ours.grid.R) == (ref.grid.L, ref.grid.R) and ours.grid.R > 0
