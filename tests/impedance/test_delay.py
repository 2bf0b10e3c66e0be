"""Delay models (eqs. 2-5): Pade coefficients, all-pass property, accuracy."""

from math import factorial

import numpy as np
import pytest

from impedance.delay import DELAY_MODELS, check_delay_model, delay_response, pade_coefficients, pade_order
from tests.references.lcl import pade_reference

TS = 1 / 20e3          # sampling period of the paper [s]
TD = 1.5 * TS          # eq. 4 [s]


def test_known_models():
    assert list(DELAY_MODELS) == ["exact"] + [f"pade{m}" for m in range(1, 7)]
    assert [pade_order(name) for name in DELAY_MODELS] == list(range(7))
    assert check_delay_model("pade3") == "pade3"


def test_pade2_coefficients_are_eq5():
    """(x^2 - 6x + 12) / (x^2 + 6x + 12), x = 1.5 s Ts (eq. 5), ascending powers."""
    num, den = pade_coefficients(2)
    np.testing.assert_allclose(12 * num, [12.0, -6.0, 1.0], rtol=1e-15, atol=0)
    np.testing.assert_allclose(12 * den, [12.0, 6.0, 1.0], rtol=1e-15, atol=0)


def test_pade2_response_is_eq5():
    s = 2j * np.pi * np.geomspace(1.0, 20e3, 50) + 300.0
    x = 1.5 * s * TS
    eq5 = (x**2 - 6 * x + 12) / (x**2 + 6 * x + 12)
    np.testing.assert_allclose(delay_response(s, TD, "pade2"), eq5, rtol=1e-14, atol=0)


@pytest.mark.parametrize("order", range(1, 7))
def test_pade_coefficients_match_scipy(order):
    """Against scipy.interpolate.pade built from the Taylor series of exp(-x)."""
    num_ref, den_ref = pade_reference(order)
    num, den = pade_coefficients(order)
    assert num.shape == den.shape == (order + 1,)
    assert num[0] == den[0] == 1.0
    # scipy solves a linear system for them: good to a few 1e-12
    np.testing.assert_allclose(num, num_ref.coeffs[::-1], rtol=1e-10, atol=0)
    np.testing.assert_allclose(den, den_ref.coeffs[::-1], rtol=1e-10, atol=0)
    np.testing.assert_allclose(num, den * (-1.0) ** np.arange(order + 1), rtol=1e-15, atol=0)


@pytest.mark.parametrize("order", range(1, 7))
def test_pade_order_conditions(order):
    """The defining property: den(x) exp(-x) - num(x) = O(x^(2m+1)), i.e. the
    Taylor coefficients of order 0..2m of den * exp(-x) are those of num."""
    num, den = pade_coefficients(order)
    taylor = np.array([(-1.0) ** k / factorial(k) for k in range(2 * order + 1)])
    for k in range(2 * order + 1):
        terms = [den[j] * taylor[k - j] for j in range(min(k, order) + 1)]
        residual = sum(terms) - (num[k] if k <= order else 0.0)
        assert abs(residual) <= 1e-15 * sum(abs(t) for t in terms), (order, k)


@pytest.mark.parametrize("delay", [f"pade{m}" for m in range(1, 7)])
def test_pade_response_matches_scipy(delay):
    num_ref, den_ref = pade_reference(pade_order(delay))
    s = (2j * np.pi * np.geomspace(1.0, 20e3, 80)) * (1 + 0.2j)
    x = s * TD
    np.testing.assert_allclose(delay_response(s, TD, delay), num_ref(x) / den_ref(x),
                               rtol=1e-10, atol=0)


@pytest.mark.parametrize("delay", list(DELAY_MODELS))
def test_all_pass_on_the_imaginary_axis(delay):
    s = 2j * np.pi * np.geomspace(1e-2, 1e6, 500)
    np.testing.assert_allclose(np.abs(delay_response(s, 82.5e-6, delay)), 1.0,
                               rtol=1e-12, atol=0)


def test_exact_is_the_exponential():
    s = 2j * np.pi * np.geomspace(1.0, 20e3, 50) - 40.0
    np.testing.assert_allclose(delay_response(s, TD, "exact"), np.exp(-s * TD),
                               rtol=1e-15, atol=0)


def test_error_at_unit_phase_falls_with_order():
    """|G_pade(jw) - exp(-jw Td)| at w Td = 1 decreases strictly from order 1
    to 6, and for order 6 it is of the order of the remainder term
    (m!)^2 / ((2m)! (2m+1)!) ~ 1.7e-13."""
    s = 1j / TD
    exact = np.exp(-1j)
    errors = [abs(delay_response(s, TD, f"pade{m}") - exact) for m in range(1, 7)]
    assert all(later < earlier for earlier, later in zip(errors, errors[1:])), errors
    assert errors[0] > 1e-3
    assert errors[-1] < 1e-12
    remainder = factorial(6) ** 2 / (factorial(12) * factorial(13))
    assert errors[-1] == pytest.approx(remainder, rel=0.01)


def test_zero_delay_is_one():
    for delay in DELAY_MODELS:
        np.testing.assert_array_equal(delay_response(np.array([1j, 1e5j]), 0.0, delay), 1.0)


def test_shape_of_s_is_kept():
    s = 1j * np.arange(1.0, 7.0).reshape(2, 3) * 1e3
    for delay in ("exact", "pade3"):
        out = delay_response(s, TD, delay)
        assert out.shape == (2, 3)
        np.testing.assert_allclose(out.ravel(), delay_response(s.ravel(), TD, delay),
                                   rtol=1e-15, atol=0)
        assert np.shape(delay_response(1e3j, TD, delay)) == ()


@pytest.mark.parametrize("delay", ["pade0", "pade7", "Pade2", "", None, 2])
def test_unknown_delay_model(delay):
    with pytest.raises(ValueError, match="^delay must be one of") as info:
        delay_response(1j, TD, delay)
    for name in DELAY_MODELS:
        assert name in str(info.value)


@pytest.mark.parametrize("order", [0, 7, 2.0, "2", True])
def test_bad_pade_order(order):
    with pytest.raises(ValueError, match="^order must be"):
        pade_coefficients(order)


@pytest.mark.parametrize("Td", [-1e-6, np.nan, np.inf, "75e-6"])
def test_bad_delay_value(Td):
    with pytest.raises(ValueError, match=r"^Td must be .*\[s\]"):
        delay_response(1j, Td, "exact")
