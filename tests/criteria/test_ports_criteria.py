"""Criteria consume the Port protocol (issue 9): model classes as ports, Network grids."""

import numpy as np
import pytest

from criteria import generalized_nyquist, is_stable
from impedance import Grid, Inverter, Network
from impedance.ports import InverterPort


@pytest.fixture
def inv():
    return Inverter.paper().with_delay(75e-6)


def test_inverter_port_is_the_inverter(inv):
    grid = Grid(L=38e-6)
    for n in (10, 30):
        a = is_stable([(inv, n)], grid)
        b = is_stable([(InverterPort(inv), n)], grid)
        assert a.stable == b.stable
        assert a.encirclements == b.encirclements
        assert a.closest_approach == pytest.approx(b.closest_approach, rel=1e-12)


def test_network_of_a_grid_is_the_grid(inv):
    # one series R-L branch: the same impedance, hence the same verdict and count
    grid = Grid(L=38e-6, R=1e-3)
    net = Network.from_grid(grid)
    for n in (5, 18, 40):
        a, b = is_stable([(inv, n)], grid), is_stable([(inv, n)], net)
        assert (a.stable, a.encirclements) == (b.stable, b.encirclements)
        g = generalized_nyquist([(inv, n)], net)
        assert g.stable == a.stable


def test_poles_and_sampled_need_models(inv):
    net = Network.from_grid(Grid(L=38e-6))
    for method in ("poles", "sampled"):
        with pytest.raises(ValueError, match="needs model inverters .* on a Grid"):
            is_stable([(inv, 3)], net, method=method, delay="pade2" if method == "poles" else "exact")


def test_bad_class_and_grid(inv):
    with pytest.raises(ValueError, match="must be an Inverter or a Port"):
        is_stable([("75us", 3)], Grid(L=38e-6))
    with pytest.raises(ValueError, match="grid must be a Grid, a Network or a Port"):
        is_stable([(inv, 3)], 38e-6)
