"""dq verdicts and poles against independent computations (issue 14, item 10).

- Open-loop RHP poles of a PLL class unstable alone (90 us, past the delay limit):
  the count the dq Nyquist rule uses must be the RHP eigenvalue count of the class's
  own state space on a stiff bus (:func:`impedance.dq_model.pll_statespace`, a second
  derivation), and the closed-loop count ``Z = P - turns`` the RHP count of the
  population's closed-loop state space (:func:`criteria.dq.dq_pole_verdict`), at N = 1
  on a grid where the class is stabilised and on one where it is not.
- Pole locations: the rightmost closed-loop pair of the population's state space
  (:func:`impedance.dq_population_poles`, via ``dq_pole_verdict``) must be a zero of
  ``det(I + Z_g(s) N Y(s))`` built here from the frequency-domain dq admittance
  (:func:`impedance.dq_response`, the same Pade-4 delay) and the grid written by hand
  in dq, ``Z_g = [[R + sL, -w1 L], [w1 L, R + sL]]``; found by Newton's method in
  the complex plane.
"""

import math
import warnings

import numpy as np
import pytest

from criteria.dq import dq_pole_verdict, dq_verdict
from impedance import Grid, Inverter
from impedance.dq_model import dq_response, pll_statespace

W1 = 2 * math.pi * 50.0


@pytest.fixture
def inv():
    return Inverter.paper()


# ---- open-loop RHP count of a class unstable alone --------------------------------------------

@pytest.mark.parametrize("L, stable", [(38e-6, True), (1e-6, False)])
def test_rhp_counts_of_a_pll_class_unstable_alone(inv, L, stable):
    past = inv.with_delay(90e-6).with_pll(20.0)
    grid = Grid(L=L)
    v = dq_verdict([(past, 1)], grid)
    # alone on a stiff bus, at the same operating point: its own state space
    alone = pll_statespace(past, v.operating_point, "pade6").eigenvalues()
    P = int(np.count_nonzero(alone.real > 0))
    assert P == 4                                  # one siso pair, seen at p -+ j w1
    assert v.open_loop_rhp_poles == P
    # closed loop on the grid: the population's state space
    pv = dq_pole_verdict([(past, 1)], grid, delay="pade6")
    Z = int(np.count_nonzero(pv.poles.real > 0))
    assert v.closed_loop_rhp_poles == Z
    assert v.stable is stable and pv.stable is stable
    assert Z == (0 if stable else 4)
    assert v.encirclements == Z - P                # Z = N + P, N clockwise


# ---- pole locations -----------------------------------------------------------------------------

def _det(model, n, grid, point):
    def f(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        Y = dq_response(model, s, point, "pade4")
        Z = np.zeros(s.shape + (2, 2), dtype=complex)
        Z[..., 0, 0] = Z[..., 1, 1] = grid.R + s * grid.L
        Z[..., 0, 1], Z[..., 1, 0] = -W1 * grid.L, W1 * grid.L
        return np.linalg.det(np.eye(2) + n * Z @ Y)[0]
    return f


def _newton(f, s, iters=60):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for _ in range(iters):
            h = 1e-6 * abs(s)
            step = f(s) / ((f(s + h) - f(s - h)) / (2 * h))     # f is analytic in s
            s = s - step
            if not np.isfinite(s):
                pytest.fail("Newton's method left the finite plane")
            if abs(step) < 1e-13 * abs(s):
                return s
    pytest.fail("Newton's method did not converge")


@pytest.mark.parametrize("R, n", [(0.0, 8), (1e-3, 8), (0.5e-3, 10)])
def test_rightmost_dq_poles_are_zeros_of_the_return_difference(inv, R, n):
    model = inv.with_pll(100.0)                    # fast PLL, weak grid: a q-channel mode
    grid = Grid(L=10e-6, R=R)
    pv = dq_pole_verdict([(model, n)], grid, delay="pade4")
    assert not pv.stable                           # the pair is in the RHP: it matters
    p = pv.poles[np.argmax(pv.poles.real)]
    f = _det(model, n, grid, pv.operating_point[0])
    # start a little away from the state-space pole: the root is the det's own
    root = _newton(f, p * (1 + 2e-3j) + 5.0)
    assert root.real == pytest.approx(p.real, rel=1e-3)
    assert abs(root.imag) == pytest.approx(abs(p.imag), rel=1e-3)
    assert abs(root - p) < 1e-6 * abs(p)
    # and it is the pair the dq Nyquist verdict sees: a few hundred Hz in the dq frame
    assert 250 < abs(p.imag) / (2 * math.pi) < 400
