"""criteria.roots: illinois solves every bracket of a sign change at once, to its
relative tolerance, with only the unconverged ones evaluated again; brentq and
bounded_minimum equal scipy.optimize's to the last bit (they are its loops, without its
import), on test functions and on the sampled-data and pole boundaries."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq as scipy_brentq, minimize_scalar

from criteria.roots import brentq, bounded_minimum, illinois


def test_each_bracket_converges_to_its_own_root():
    roots = np.array([0.3, 2.0, 1e3, 7.5e4])
    calls = []

    def g(k, x):
        calls.append(len(k))
        return np.tanh(x / roots[k] - 1.0) ** 3          # flat at the root: slow for a secant
    lo, hi = 0.1 * roots, 3.0 * roots
    lo[-1], hi[-1] = roots[-1] * (1 - 2e-15), roots[-1] * (1 + 2e-15)   # already tight
    x = illinois(g, lo, hi)
    np.testing.assert_allclose(x, roots, rtol=1e-5)     # a cubic zero: |x - r| ~ |g|^(1/3)
    assert calls[:3] == [4, 4, 4] and calls[3] == 3      # the converged bracket drops out


def test_simple_roots_to_the_tolerance():
    r = np.geomspace(1e-3, 1e6, 7)
    x = illinois(lambda k, v: np.log(v / r[k]), r / 7, r * 5)
    np.testing.assert_allclose(x, r, rtol=1e-13)


SCALAR = [
    (lambda x: (x - 0.3) ** 2, (-1.0, 2.0)),
    (lambda x: np.cos(3 * x) + 0.1 * x, (0.0, 4.0)),            # several minima
    (lambda x: abs(x - 1.234567), (0.0, 10.0)),                  # a kink
    (lambda x: float(np.floor(8 * x) ** 2) + x, (-3.0, 3.0)),    # steps
    (lambda x: -x, (0.0, 1.0)),                                  # at a bound
]


@pytest.mark.parametrize("k", range(len(SCALAR)))
@pytest.mark.parametrize("xatol", [1e-5, 1e-7])
def test_bounded_minimum_is_scipys(k, xatol):
    f, (lo, hi) = SCALAR[k]
    ref = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": xatol})
    assert bounded_minimum(f, lo, hi, xatol=xatol) == ref.x


def test_bad_bounds_are_refused():
    with pytest.raises(ValueError, match="bounds"):
        bounded_minimum(abs, 1.0, 0.0)


ROOTS = [
    (lambda x: x ** 3 - 2 * x - 5, (2.0, 3.0)),
    (lambda x: math.cos(x) - x, (0.0, 1.0)),
    (lambda x: math.tanh(50 * (x - 0.123)), (-1.0, 2.0)),
    (lambda x: math.tanh(50 * (x - 0.123)) ** 3, (-1.0, 2.0)),      # flat: bisections
    (lambda x: (x - 0.123) ** 3, (-1.0, 2.0)),
    (lambda x: math.exp(x) - 1e6, (0.0, 30.0)),
    (lambda x: float(np.floor(10 * x)) - 3.5, (0.0, 1.0)),          # a step: no root, a jump
    (lambda x: x - 0.25, (0.25, 3.0)),                              # a root at an end
    (lambda x: 1e-300 * (x - 0.7), (0.0, 1.0)),                     # tiny values
]


@pytest.mark.parametrize("k", range(len(ROOTS)))
@pytest.mark.parametrize("xtol, rtol", [(2e-12, 4 * np.finfo(float).eps), (1e-4, 1e-9),
                                        (1e-12, 1e-9)])
def test_brentq_is_scipys(k, xtol, rtol):
    f, (a, b) = ROOTS[k]
    for lo, hi in ((a, b), (b, a)):
        try:
            ref = scipy_brentq(f, lo, hi, xtol=xtol, rtol=rtol)
        except RuntimeError:                     # 100 iterations spent: so ours too
            with pytest.raises(ValueError, match="did not converge in 100 iterations"):
                brentq(f, lo, hi, xtol=xtol, rtol=rtol)
        else:
            assert brentq(f, lo, hi, xtol=xtol, rtol=rtol) == ref


def test_brentq_refuses_what_it_cannot_solve():
    with pytest.raises(ValueError, match=r"different signs, got f\(1.0\) = 1.0"):
        brentq(lambda x: x * x, 1.0, 2.0)
    with pytest.raises(ValueError, match="NaN at x = "):
        brentq(lambda x: math.nan if x > 0.5 else -1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="did not converge in 2 iterations"):
        brentq(lambda x: math.cos(x) - x, 0.0, 1.0, maxiter=2)
    with pytest.raises(ValueError, match="rtol must be at least"):
        brentq(lambda x: x, -1.0, 1.0, rtol=1e-17)


def test_the_boundaries_are_the_same_as_with_scipy(monkeypatch):
    """The sampled-data and pole boundaries of a Table II row, and eq. 11 by both, with
    scipy's brentq and minimize_scalar put back in their place: the same to the bit."""
    from criteria import poles, roots, sampled
    from impedance import Grid, Inverter
    inv = Inverter.paper().with_delay(75e-6)
    grid = Grid(R=0.0, L=1.9e-5)

    def run():
        return (sampled.sampled_critical_counts((), inv, grid, Ts=50e-6),
                sampled.sampled_delay_limit(inv, Ts=50e-6),
                poles.pole_critical_counts((), inv, grid, scan="dense"),
                poles.pole_delay_limit(inv))
    ours = run()

    def scipys_minimum(f, lo, hi, xatol=1e-5, maxiter=500):
        return minimize_scalar(f, bounds=(lo, hi), method="bounded",
                               options={"xatol": xatol, "maxiter": maxiter}).x
    for module in (poles, sampled):
        monkeypatch.setattr(module, "brentq", scipy_brentq)
        monkeypatch.setattr(module, "bounded_minimum", scipys_minimum)
    assert roots.brentq is not scipy_brentq
    assert run() == ours
