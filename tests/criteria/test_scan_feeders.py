"""A scanned class with class feeders keeps both boundaries (issue 14, item 10).

The band-limited path (scans) and the model path (closed-form admittances) solve the
same characteristic with feeders, ``1 + Z_g S_B + N A`` (:mod:`criteria.batch`); a
scan of the model on 1 Hz .. 20 kHz (20000 samples) must give the model's critical
counts, the lower (about 18-22) and the upper (hundreds) boundary both. The model
path with feeders is itself checked against a circuit written out inverter by
inverter (tests/criteria/test_feeders.py).
"""

import numpy as np
import pytest

from criteria import critical_counts
from impedance import Grid, Inverter, Scan

F = np.geomspace(1.0, 2e4, 20000)
GRID = Grid(L=38e-6)


@pytest.fixture
def classes():
    inv = Inverter.paper()
    return inv.with_delay(67.5e-6), inv, Scan.from_model(inv, F)


@pytest.mark.slow                                     # about 4 s each
@pytest.mark.parametrize("feeders", [
    [None, Grid(L=1e-6, R=0.2e-3)],                   # on the added class
    [Grid(L=0.5e-6), None],                           # on the base class
    [Grid(L=0.5e-6), Grid(L=1e-6)],                   # on both
], ids=["added", "base", "both"])
def test_scanned_added_class_with_feeders_equals_the_model(classes, feeders):
    b67, inv, scan = classes
    ref = critical_counts([(b67, 8)], inv, GRID, feeders=feeders, n_max=1000)
    got = critical_counts([(b67, 8)], scan, GRID, feeders=feeders, n_max=1000)
    assert len(ref.counts) == 2 and 15 < ref.counts[0] < 25 and 300 < ref.counts[1] < 1000
    assert len(got.counts) == 2
    np.testing.assert_allclose(got.counts, ref.counts, atol=0.05, rtol=0)
    assert got.stable_at_start == ref.stable_at_start
    np.testing.assert_allclose(got.frequencies, ref.frequencies, rtol=1e-3)


@pytest.mark.slow                                     # about 4 s
def test_scanned_base_class_with_feeders_equals_the_model(classes):
    b67, inv, _ = classes
    scan67 = Scan.from_model(b67, F)
    feeders = [Grid(L=0.5e-6, R=0.1e-3), Grid(L=1e-6)]
    ref = critical_counts([(b67, 8)], inv, GRID, feeders=feeders, n_max=1000)
    got = critical_counts([(scan67, 8)], inv, GRID, feeders=feeders, n_max=1000)
    assert len(ref.counts) == 2
    np.testing.assert_allclose(got.counts, ref.counts, atol=0.05, rtol=0)
