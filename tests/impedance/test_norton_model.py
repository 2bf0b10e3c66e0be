"""Norton model of one inverter (eqs. 1, 6-9) against an independent solution
of the circuit of Fig. 2, and ``characteristic`` against state-space poles."""

import numpy as np
import pytest

from impedance import Grid, Inverter, norton
from impedance.delay import DELAY_MODELS
from impedance.norton_model import (characteristic, current_gain, grid_impedance, norton_admittance, norton_gain,
                                output_admittance, pr_controller)
from tests.references.lcl import circuit_current, closed_loop_poles

RTOL = 1e-9
N_SETS = 24


def random_inverter(rng, LT=None) -> Inverter:
    """Physically sensible random parameters (ranges from the issue)."""
    return Inverter(L1=rng.uniform(10e-6, 500e-6), L2=rng.uniform(10e-6, 500e-6),
                    Cf=rng.uniform(10e-6, 500e-6), kp=rng.uniform(0.0, 0.01),
                    kr=rng.uniform(0.0, 2.0), omega_i=rng.uniform(1.0, 10.0),
                    omega_0=rng.choice([100 * np.pi, 120 * np.pi]),
                    kd=rng.uniform(0.0, 0.01), Vdc=rng.uniform(300.0, 1000.0),
                    Td=rng.uniform(0.0, 150e-6),
                    LT=rng.uniform(0.0, 50e-6) if LT is None else LT)


def random_s(rng, n=200) -> np.ndarray:
    """j 2 pi f for f log-uniform in 1 Hz - 20 kHz, plus points off the axis."""
    f = 10 ** rng.uniform(0.0, np.log10(20e3), n)
    w = 2 * np.pi * f
    sigma = rng.uniform(-0.3, 0.3, n) * w
    sigma[: n // 2] = 0.0
    return sigma + 1j * w


def rel_err(a, b):
    return np.max(np.abs(a - b) / np.abs(b))


@pytest.fixture
def rng():
    return np.random.default_rng(20240611)


@pytest.fixture
def paper():
    return Inverter(L1=90e-6, L2=18e-6, Cf=182e-6, kp=0.001, kr=1.0, omega_i=np.pi,
                    omega_0=100 * np.pi, kd=0.0017, Vdc=553.0, Td=75e-6)


@pytest.mark.parametrize("delay", ["exact", "pade1", "pade2", "pade6"])
def test_G_and_Y_eq_match_circuit_solution(rng, delay):
    """Eqs. 8 and 9 at the filter terminal: i2 = G i_ref - Y_eq u_T."""
    for _ in range(N_SETS):
        inv = random_inverter(rng)
        s = random_s(rng)
        resp = norton(inv, s, delay)
        G_ref = circuit_current(inv, s, delay, i_ref=1.0, u=0.0, terminal=True)
        Y_ref = -circuit_current(inv, s, delay, i_ref=0.0, u=1.0, terminal=True)
        assert rel_err(resp.G, G_ref) <= RTOL, inv
        assert rel_err(resp.Y_eq, Y_ref) <= RTOL, inv


@pytest.mark.parametrize("delay", ["exact", "pade2", "pade5"])
def test_H_pv_and_Y_pv_match_circuit_with_LT_in_series(rng, delay):
    """Eqs. 6 and 7: the same circuit with LT between the filter and the bus."""
    for _ in range(N_SETS):
        inv = random_inverter(rng)
        s = random_s(rng)
        resp = norton(inv, s, delay)
        H_ref = circuit_current(inv, s, delay, i_ref=1.0, u=0.0, terminal=False)
        Y_ref = -circuit_current(inv, s, delay, i_ref=0.0, u=1.0, terminal=False)
        assert rel_err(resp.H_pv, H_ref) <= RTOL, inv
        assert rel_err(resp.Y_pv, Y_ref) <= RTOL, inv


def test_Y_pv_with_LT_is_Y_eq_with_L2_plus_LT(rng):
    """Seen from the bus, LT in series with L2 is one inductance L2 + LT."""
    for _ in range(N_SETS):
        inv = random_inverter(rng)
        s = random_s(rng)
        merged = inv.replace(L2=inv.L2 + inv.LT, LT=0.0)
        assert rel_err(norton(inv, s).Y_pv, norton(merged, s).Y_eq) <= RTOL


def test_LT_zero_leaves_the_terminal_model(rng):
    inv = random_inverter(rng, LT=0.0)
    resp = norton(inv, random_s(rng))
    np.testing.assert_array_equal(resp.H_pv, resp.G)
    np.testing.assert_array_equal(resp.Y_pv, resp.Y_eq)


def test_single_response_functions_agree_with_norton(rng):
    inv = random_inverter(rng)
    s = random_s(rng)
    resp = norton(inv, s, "pade3")
    np.testing.assert_array_equal(current_gain(inv, s, "pade3"), resp.G)
    np.testing.assert_array_equal(output_admittance(inv, s, "pade3"), resp.Y_eq)
    np.testing.assert_array_equal(norton_gain(inv, s, "pade3"), resp.H_pv)
    np.testing.assert_array_equal(norton_admittance(inv, s, "pade3"), resp.Y_pv)


def test_norton_keeps_the_shape_of_s(rng):
    inv = random_inverter(rng)
    s = random_s(rng, 24).reshape(2, 3, 4)
    resp = norton(inv, s)
    flat = norton(inv, s.ravel())
    for got, ref in zip(resp, flat):
        assert got.shape == (2, 3, 4)
        np.testing.assert_allclose(got.ravel(), ref, rtol=1e-14, atol=0)
    scalar = norton(inv, s[0, 0, 0])
    for got, ref in zip(scalar, flat):
        assert np.shape(got) == ()
        assert abs(got - ref[0]) <= 1e-14 * abs(ref[0])


def test_pr_controller_closed_form(paper):
    """Eq. 1: Gc = kp at dc, kp + kr at w0 (the resonance peak)."""
    assert pr_controller(paper, 0.0) == pytest.approx(paper.kp, rel=1e-15)
    assert pr_controller(paper, 1j * paper.omega_0) == pytest.approx(paper.kp + paper.kr,
                                                                    rel=1e-12)


def test_grid_impedance():
    s = 2j * np.pi * np.array([50.0, 1e3])
    np.testing.assert_allclose(grid_impedance(Grid(L=38e-6, R=0.01), s),
                               0.01 + s * 38e-6, rtol=1e-15)


@pytest.mark.parametrize("delay", ["pade2", "pade4"])
def test_characteristic_vanishes_at_state_space_poles(rng, delay):
    """The zeros of ``characteristic`` are the eigenvalues of the closed-loop
    state matrix, and Y_pv (and H_pv) blow up there."""
    invs = [random_inverter(rng) for _ in range(6)]
    invs[0] = invs[0].replace(Td=75e-6)
    for inv in invs:
        poles = closed_loop_poles(inv, delay)
        assert poles.size == 5 + int(delay[4:])
        for p in poles:
            near = p * (1 + 1e-3)
            c0 = abs(characteristic(inv, p, delay))
            c1 = abs(characteristic(inv, near, delay))
            assert c0 <= 1e-6 * c1, (inv, p)
            with np.errstate(all="ignore"):
                Y0 = norton(inv, p, delay).Y_pv
            Y1 = norton(inv, near, delay).Y_pv
            assert not np.isfinite(Y0) or abs(Y0) >= 1e5 * abs(Y1), (inv, p)


@pytest.mark.parametrize("delay", ["pade2", "pade6"])
def test_characteristic_has_no_other_zeros(rng, delay):
    """``characteristic`` times the Pade denominator is the monic polynomial
    whose roots are the state-space poles: the two agree at arbitrary s."""
    from tests.references.lcl import pade_reference
    m = int(delay[4:])
    for _ in range(6):
        inv = random_inverter(rng).replace(Td=rng.uniform(10e-6, 150e-6))
        poles = closed_loop_poles(inv, delay)
        _, den = pade_reference(m)
        lead = den.coeffs[0] * inv.Td**m             # leading coefficient of den(s Td)
        s = random_s(rng, 50)
        lhs = characteristic(inv, s, delay) * den(s * inv.Td) / lead
        rhs = np.prod(s[:, None] - poles[None, :], axis=1)
        assert rel_err(lhs, rhs) <= 1e-7


def test_characteristic_is_monic_of_degree_five(paper):
    s = 1e7 * np.exp(1j * np.linspace(0.1, 1.4, 5))
    c = characteristic(paper.with_delay(0.0), s, "exact")
    np.testing.assert_allclose(c / s**5, 1.0, rtol=1e-3)


def test_unknown_delay_model_is_refused(paper):
    for fn in (norton, characteristic, current_gain):
        with pytest.raises(ValueError, match="delay") as info:
            fn(paper, 1j, "pade7")
        for name in DELAY_MODELS:
            assert name in str(info.value)


@pytest.mark.parametrize("bad", [np.nan, np.inf, complex(1.0, np.inf)])
def test_non_finite_s_is_refused(paper, bad):
    with pytest.raises(ValueError, match="^s must be finite"):
        norton(paper, np.array([1j, bad]))


@pytest.mark.parametrize("delay", ["pade2", "pade4", "pade6"])
def test_rhp_poles_alone_counts_the_state_space_poles(rng, delay):
    """issue 14: the count a scan carries is the number of unstable eigenvalues of
    the independent closed-loop state matrix (tests.references.lcl), not a guess."""
    from impedance.norton_model import rhp_poles_alone
    counted = []
    for _ in range(30):
        inv = random_inverter(rng).replace(Td=rng.uniform(1e-6, 300e-6))
        poles = closed_loop_poles(inv, delay)
        if np.min(np.abs(poles.real) / np.abs(poles)) < 1e-6:
            continue                                 # too close to the axis to count
        want = int(np.sum(poles.real > 0))
        assert rhp_poles_alone(inv, delay) == want, inv
        counted.append(want)
    assert len(set(counted)) >= 2                    # stable and unstable ones were tried


def test_rhp_poles_alone_exact_delay_of_the_paper(paper):
    """eq. 11: alone on a stiff bus the paper's inverter is stable for Td below about
    86 us and loses stability by one complex pair; far beyond, a high-order Pade
    model agrees where its accuracy holds (|s Td| < 3 at the unstable modes: error ~1e-7)."""
    from impedance.norton_model import rhp_poles_alone
    assert rhp_poles_alone(paper.with_delay(75e-6)) == 0
    assert rhp_poles_alone(paper.with_delay(85e-6)) == 0
    assert rhp_poles_alone(paper.with_delay(87e-6)) == 2
    for Td in (90e-6, 105e-6, 120e-6):
        inv = paper.with_delay(Td)
        poles = closed_loop_poles(inv, "pade6")
        assert np.max(np.abs(poles[poles.real > 0]) * Td) < 3
        assert rhp_poles_alone(inv) == int(np.sum(poles.real > 0))
