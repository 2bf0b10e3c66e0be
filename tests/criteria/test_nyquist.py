"""Impedance-ratio Nyquist verdicts: known answers on textbook loops and the
paper's inverter (independent checks live beside: poles, sampled)."""

import numpy as np
import pytest

from criteria.winding import phase_change
from criteria import is_stable
from criteria.alone import alone_verdict
from criteria.nyquist import nyquist_verdict
from impedance import Grid, Inverter


def test_phase_change_counts_known_polynomial_roots():
    # (s+1)(s-2)(s^2+0.2s+100): 3 LHP, 1 RHP -> delta = (4 - 2*1) pi/2 = pi
    f = lambda w: (1j * w + 1) * (1j * w - 2) * ((1j * w) ** 2 + 0.2j * w + 100)  # noqa: E731
    pc = phase_change(f, np.linspace(0, 1e4, 50))
    tail = np.angle((1j * pc.omega[-1]) ** 4 / pc.values[-1])
    assert pc.converged
    assert (pc.delta + tail) == pytest.approx(np.pi, abs=1e-6)


def test_phase_change_refines_a_sharp_resonance_missed_by_a_coarse_grid():
    # 1 + k/(s^2 + 2 z w0 s + w0^2) with a sharp, lightly damped resonance
    w0, z = 1000.0, 1e-4
    f = lambda w: 1 + 3e6 / ((1j * w) ** 2 + 2 * z * w0 * 1j * w + w0**2)  # noqa: E731
    coarse = np.array([0.0, 10.0, 500.0, 1990.0, 1e5])
    pc = phase_change(f, coarse)
    # closed loop s^2 + 2 z w0 s + w0^2 + 3e6 is stable: net change 0 over [0, inf)
    assert pc.converged and abs(pc.delta) < 1e-6
    assert pc.omega.size > coarse.size


def test_alone_verdict_matches_eq11_side_of_the_paper_inverter():
    inv = Inverter.paper()
    assert alone_verdict(inv.with_delay(75e-6)).stable
    v = alone_verdict(inv.with_delay(90e-6))
    assert not v.stable and v.rhp_zeros == 2


def test_verdict_carries_evidence():
    inv = Inverter.paper()
    v = nyquist_verdict([(inv, 100)], Grid(L=38e-6))
    assert not v.stable
    assert v.closed_loop_rhp_poles == 2 and v.open_loop_rhp_poles == 0
    assert v.encirclements == 2
    assert v.frequency.shape == v.L.shape
    assert any(re < -1 for _, re in v.crossings)         # the locus crosses left of -1
    ok = nyquist_verdict([(inv, 5)], Grid(L=38e-6))
    assert ok.stable and all(re > -1 for _, re in ok.crossings)


def test_unstable_alone_class_is_reported_and_counts_matter():
    bad = Inverter.paper().with_delay(95e-6)
    v = nyquist_verdict([(bad, 3)], Grid(L=1e-6))
    assert not v.stable
    assert v.open_loop_rhp_poles == 2
    assert any("unstable alone" in n for n in v.notes)


def test_result_does_not_depend_on_user_grid_density():
    # expected verdicts from the reference circuit (tests/criteria/test_pins.py):
    # on this grid the 75 us class is unstable for 19.912 < N < 708.756
    inv = Inverter.paper()
    g = Grid(L=38e-6)
    for n, expected in ((19.5, True), (20.5, False), (690, False), (720, True)):
        dense = nyquist_verdict([(inv, n)], g, frequency=np.geomspace(0.1, 1e6, 20000))
        sparse = nyquist_verdict([(inv, n)], g, frequency=np.geomspace(0.1, 1e6, 30))
        assert dense.stable == sparse.stable == expected, n
        assert dense.encirclements == sparse.encirclements == (0 if expected else 2), n


def test_too_narrow_user_grid_is_reported():
    with pytest.raises(ValueError, match="too narrow"):
        nyquist_verdict([(Inverter.paper(), 10)], Grid(L=38e-6),
                        frequency=np.geomspace(1, 100, 100))


@pytest.mark.parametrize("population, message", [
    ([], "empty"),
    ([(Inverter.paper(), -1)], "non-negative"),
    ([(Inverter.paper(), float("nan"))], "non-negative"),
    ([(Inverter.paper(), 0)], "empty"),
    ([("inv", 3)], "Inverter"),
])
def test_bad_population(population, message):
    with pytest.raises(ValueError, match=message):
        is_stable(population, Grid(L=38e-6))


def test_bad_method_and_delay():
    pop = [(Inverter.paper(), 3)]
    with pytest.raises(ValueError, match="method must be one of"):
        is_stable(pop, Grid(L=38e-6), method="bode")
    with pytest.raises(ValueError, match="delay must be one of"):
        is_stable(pop, Grid(L=38e-6), delay="pade9")


from criteria.winding import nyquist_turns  # noqa: E402


@pytest.mark.parametrize("k, Z", [(0.5, 1), (2.0, 0)])
def test_textbook_open_loop_unstable_plant(k, Z):
    # L = k/(s - 1): P = 1, closed loop s - 1 + k has Z = 1 for k < 1, 0 for k > 1
    t = nyquist_turns(lambda s: k / (s - 1), np.geomspace(1e-3, 1e4, 50), limit=0.0)
    assert t.converged
    assert 1 - round(float(t.turns)) == Z


@pytest.mark.parametrize("k, Z", [(0.5, 0), (3.0, 2)])
def test_textbook_pole_on_the_axis_by_indentation(k, Z):
    # L = k/(s (s+1)^2): pole at the origin, P = 0 after indentation;
    # closed loop s^3 + 2 s^2 + s + k is stable iff k < 2 (Routh), else 2 RHP roots
    t = nyquist_turns(lambda s: k / (s * (s + 1) ** 2), np.geomspace(1e-4, 1e4, 60),
                      limit=0.0, axis_poles=[0.0])
    assert 0 - round(float(t.turns)) == Z
    roots = np.roots([1, 2, 1, k])
    assert (roots.real > 0).sum() == Z


def test_textbook_imaginary_axis_pole_pair_by_indentation():
    # L = k s/(s^2 + 1): poles at +-j; closed loop s^2 + k s + 1 stable for k > 0
    for k, Z in ((0.3, 0), (-0.3, 2)):
        t = nyquist_turns(lambda s: k * s / (s**2 + 1), np.linspace(0, 100, 400),
                          limit=0.0, axis_poles=[1.0])
        assert 0 - round(float(t.turns)) == Z


def test_boundary_search_bad_input():
    from criteria import critical_counts, delay_limit
    inv = Inverter.paper()
    g = Grid(L=38e-6)
    with pytest.raises(ValueError, match="n_max must be positive"):
        critical_counts([], inv, g, n_max=0)
    with pytest.raises(ValueError, match="n_max"):
        critical_counts([], inv, g, n_max=float("nan"))
    with pytest.raises(ValueError, match="pade"):
        critical_counts([], inv, g, method="poles", delay="exact")
    with pytest.raises(ValueError, match="sampled"):
        critical_counts([], inv, g, method="sampled", delay="pade2")
    with pytest.raises(ValueError, match="pade"):
        is_stable([(inv, 3)], g, method="poles", delay="exact")
    with pytest.raises(ValueError, match="added must be an Inverter"):
        critical_counts([], "75us", g)
    with pytest.raises(ValueError, match="base"):
        critical_counts([(inv, -2)], inv, g)
    with pytest.raises(ValueError, match="unstable alone already at Td = 0"):
        delay_limit(inv.replace(kp=0.0017, kd=0.001))
