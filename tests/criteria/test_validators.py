"""The one population validator and the one grid check of the criteria (issue 9)."""

import numpy as np
import pytest

from criteria.population import check_population
from impedance import Grid, Inverter, Scan


@pytest.fixture
def inv():
    return Inverter.paper()


@pytest.fixture
def scan(inv):
    return Scan.from_model(inv, np.geomspace(1.0, 1e4, 50))


def test_models_only_by_default(inv, scan):
    assert check_population([(inv, 3)]) == ((inv, 3.0),)
    with pytest.raises(ValueError, match=r"population\[0\]\[0\] must be an Inverter, got Scan"):
        check_population([(scan, 3)])


def test_ports_accept_scans_and_models(inv, scan):
    assert check_population([(inv, 2), (scan, 1)], ports=True) == ((inv, 2.0), (scan, 1.0))
    with pytest.raises(ValueError, match=r"base\[0\]\[0\] must be an Inverter or a Port"):
        check_population([(Grid(L=1e-6), 1)], name="base", ports=True)
    with pytest.raises(ValueError, match=r"must be a sequence of \(class, count\) pairs"):
        check_population("75us", ports=True)
    with pytest.raises(ValueError, match=r"population\[0\] must be a \(class, count\) pair"):
        check_population([scan], ports=True)


def test_counts_and_empty(inv):
    with pytest.raises(ValueError, match=r"population\[0\] count must be a real number"):
        check_population([(inv, "3")])
    with pytest.raises(ValueError, match="is empty"):
        check_population([(inv, 0)])
    assert check_population([], allow_empty=True, ports=True) == ()


def test_grid_check_models_and_ports(inv, scan):
    from criteria.population import check_grid
    from impedance import Network
    from impedance.ports import GridPort

    grid = Grid(L=38e-6, R=0.1)
    assert check_grid(grid) is grid
    with pytest.raises(ValueError, match="^grid must be a Grid, got Scan$"):
        check_grid(scan)
    with pytest.raises(ValueError, match="^grid must be a Grid for the power flow, got str$"):
        check_grid("38uH", purpose=" for the power flow")
    port = check_grid(grid, ports=True)
    assert isinstance(port, GridPort)
    s = 2j * np.pi * np.array([50.0, 1e3])
    assert np.allclose(port.response(s), 0.1 + s * 38e-6)     # R + sL by hand
    net = Network().series(R=0.1, L=38e-6)
    assert check_grid(net, ports=True) is net
    with pytest.raises(ValueError, match="^grid must be a Grid, got Network$"):
        check_grid(net)
    z = check_grid(scan, ports=True)                          # an admittance scan, inverted
    assert z.kind == "impedance"
    with pytest.raises(ValueError, match="grid must be a Grid, a Network or a Port"):
        check_grid(1.0, ports=True)
