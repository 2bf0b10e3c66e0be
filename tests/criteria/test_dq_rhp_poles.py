"""Open-loop RHP poles in the dq frame: twice the siso count (each pole p of a
frame-symmetric response appears at p - j w1 and p + j w1), so a class that is
unstable alone gets the same verdict in both frames."""

import numpy as np
import pytest

from criteria import is_stable
from criteria.alone import port_alone_verdict
from impedance import Grid, Inverter, Scan
from impedance.ports import as_port

GRID = Grid(L=38e-6)


@pytest.fixture
def past_limit():
    return Inverter.paper().with_delay(90e-6)          # beyond the eq. 11 limit (85.9 us)


def test_frame_conversion_doubles_and_halves_the_count(past_limit):
    f = np.geomspace(1.0, 2e4, 400)
    siso = Scan.from_model(past_limit, f, open_loop_rhp_poles=2)
    dq = siso.to_frame("dq")
    assert dq.open_loop_rhp_poles == 4
    assert dq.to_frame("siso").open_loop_rhp_poles == 2
    odd = Scan(dq.frequency, dq.values, dq.kind, "dq", dq.f1, (), 3)
    with pytest.raises(ValueError, match="even number"):
        odd.to_frame("siso")


def test_dq_view_of_a_model_counts_twice_the_alone_poles(past_limit):
    siso = port_alone_verdict(past_limit)
    dq = port_alone_verdict(as_port(past_limit, frame="dq"))
    assert siso.rhp_zeros == 2 and dq.rhp_zeros == 4 and not dq.stable
    assert as_port(past_limit, frame="dq", open_loop_rhp_poles=2).open_loop_rhp_poles == 4


@pytest.mark.parametrize("count, stable", [(1, True), (2, False), (3, False)])
def test_unstable_alone_class_same_verdict_in_both_frames(past_limit, count, stable):
    """One 90 us inverter sees L2 + 38 uH and is stable; from two on the
    differential modes see a stiff bus (the circuit-model tests pin this)."""
    f = np.unique(np.concatenate([np.geomspace(1.0, 2e4, 6000), np.linspace(45.0, 55.0, 400)]))
    siso = Scan.from_model(past_limit, f, open_loop_rhp_poles=2)
    dq = siso.to_frame("dq")
    for cls in (past_limit, siso, dq):
        v = is_stable([(cls, count)], GRID)
        assert v.stable is stable
    vs, vd = is_stable([(siso, count)], GRID), is_stable([(dq, count)], GRID)
    assert vd.encirclements == 2 * vs.encirclements and vd.open_loop_rhp_poles == 4
