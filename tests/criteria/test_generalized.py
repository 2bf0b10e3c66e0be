"""Generalized Nyquist: reduces to the scalar criterion on one bus; multi-port
case checked against an independent equivalence."""

import numpy as np
import pytest

from criteria import nyquist_verdict
from criteria.generalized import generalized_nyquist, return_ratio
from impedance import Grid, Inverter


def _us(x):
    return Inverter.paper().with_delay(x * 1e-6)


@pytest.mark.parametrize("pop", [
    [(_us(67.5), 8), (_us(75), 10)],
    [(_us(67.5), 8), (_us(75), 30)],
    [(_us(67.5), 2), (_us(75), 6), (_us(82.5), 8)],
    [(_us(67.5), 300), (_us(82.5), 400)],
    [(_us(67.5), 3), (_us(82.5), 700)],
])
def test_single_bus_reduces_to_scalar(pop):
    g = Grid(L=38e-6)
    gv = generalized_nyquist(pop, g)
    v = nyquist_verdict(pop, g)
    assert gv.stable == v.stable
    assert gv.encirclements == v.encirclements
    assert sum(gv.eigenlocus_encirclements) == pytest.approx(gv.encirclements, abs=1e-6)


def test_det_of_return_ratio_is_scalar_characteristic_without_feeders():
    pop = [(_us(67.5), 5), (_us(80), 7)]
    g = Grid(L=30e-6, R=1e-3)
    s = 2j * np.pi * np.geomspace(1, 1e4, 50)
    L = return_ratio(pop, g, s)
    det = np.linalg.det(np.eye(2) + L)
    from criteria import minor_loop_gain
    np.testing.assert_allclose(det, 1 + minor_loop_gain(pop, g, s), rtol=1e-12)


@pytest.mark.parametrize("feeder_L, counts", [
    ((20e-6, 5e-6), (8, 30)),
    ((1e-6, 60e-6), (8, 30)),
    ((100e-6, 100e-6), (4, 4)),
    ((2e-6, 0.0), (40, 3)),
])
def test_feeders_match_leakage_equivalent(feeder_L, counts):
    # Independent check: a feeder of inductance Lf shared by N inverters carries N times
    # their current, so for the common mode each inverter sees LT + N*Lf in series.
    g = Grid(L=38e-6)
    pop = [(_us(67.5), counts[0]), (_us(75), counts[1])]
    fd = [Grid(L=x) for x in feeder_L]
    gv = generalized_nyquist(pop, g, fd)
    eq = [(inv.replace(LT=inv.LT + n * f.L), n) for (inv, n), f in zip(pop, fd)]
    v = nyquist_verdict(eq, g)
    assert gv.stable == v.stable
    assert gv.closed_loop_rhp_poles == v.closed_loop_rhp_poles


def test_feeders_change_the_verdict_somewhere():
    # the multi-port case is not the scalar one: a feeder moves a boundary
    g = Grid(L=38e-6)
    pop = [(_us(67.5), 8), (_us(75), 17.5)]
    assert generalized_nyquist(pop, g).stable != generalized_nyquist(
        pop, g, [Grid(L=0.0), Grid(L=5e-6)]).stable


def test_bad_feeders():
    with pytest.raises(ValueError, match="one impedance per class"):
        generalized_nyquist([(_us(75), 3)], Grid(L=38e-6), [Grid(L=1e-6), Grid(L=1e-6)])


@pytest.mark.parametrize("feeder_L, counts", [
    ((20e-6, 5e-6), (8, 30)),
    ((0.0, 5e-6), (8, 17.5)),
    ((100e-6, 100e-6), (4, 4)),
])
def test_multiport_feeders_equal_the_pole_verdict(feeder_L, counts):
    # the pole verdict of the state-space model with each class's feeder folded into
    # its series inductance (LT + N Lf; valid for the common mode, and every class here
    # is stable alone with either inductance, so the differential modes agree too)
    g = Grid(L=38e-6)
    pop = [(_us(67.5), counts[0]), (_us(75), counts[1])]
    fd = [Grid(L=x) for x in feeder_L]
    eq = [(inv.replace(LT=inv.LT + n * f.L), n) for (inv, n), f in zip(pop, fd)]
    from criteria import alone_verdict, is_stable
    assert all(alone_verdict(inv, "pade2").stable for inv, _ in pop + eq)
    gv = generalized_nyquist(pop, g, fd, delay="pade2")
    assert gv.stable == is_stable(eq, g, method="poles", delay="pade2").stable
