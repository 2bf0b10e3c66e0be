"""stability_map and hosting_map with scanned classes and grids (issue 9); the text
of a scanned class unstable alone."""

import numpy as np

from criteria.boundaries import AloneInstability, stable_counts
from impedance.parameters import Grid, Inverter
from impedance.scan import Scan

GRID = Grid(L=38e-6, R=0)


def test_scanned_class_unstable_alone_is_named_not_nan_us():
    f = np.geomspace(1.0, 2e4, 400)
    scan = Scan.from_model(Inverter.paper().with_delay(75e-6), f, open_loop_rhp_poles=2)
    text = stable_counts([], scan, GRID).describe()
    assert "nan" not in text
    assert "unstable at every N >= 1: the added class (scanned class siso, 1..20000 Hz)" in text
    rec = AloneInstability(Td=float("nan"), frequency=float("nan"), criterion="given",
                           role="base", count=3.0, label="inverter.csv")
    assert rec.describe() == ("a base class (scanned class inverter.csv, 3 inverters) is "
                              "unstable alone (mode frequency unknown, given)")
