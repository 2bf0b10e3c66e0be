"""Generalized Nyquist: reduces to the scalar criterion on one bus; multi-port
case checked against an independent equivalence."""

import numpy as np
import pytest

from criteria.nyquist import nyquist_verdict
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
    from criteria.nyquist import minor_loop_gain
    np.testing.assert_allclose(det, 1 + minor_loop_gain(pop, g, s), rtol=1e-12)


# Feeders are checked against an independent circuit model with every inverter and
# feeder as elements in tests/criteria/test_feeders.py (the former check here folded
# each feeder into LT + N Lf, which judges the class alone with the wrong inductance).


def test_feeders_change_the_verdict_somewhere():
    # the multi-port case is not the scalar one: a feeder moves a boundary
    g = Grid(L=38e-6)
    pop = [(_us(67.5), 8), (_us(75), 17.5)]
    assert generalized_nyquist(pop, g).stable != generalized_nyquist(
        pop, g, [Grid(L=0.0), Grid(L=5e-6)]).stable


def test_bad_feeders():
    with pytest.raises(ValueError, match="one impedance per class"):
        generalized_nyquist([(_us(75), 3)], Grid(L=38e-6), [Grid(L=1e-6), Grid(L=1e-6)])
