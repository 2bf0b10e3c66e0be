"""Band-limited Nyquist on scans (issue 9): crossings left of -1, mirrored; ambiguity;
dq = siso; axis poles; evidence and assumptions."""

import numpy as np
import pytest

from criteria import generalized_nyquist, is_stable
from impedance import Grid, Inverter, Network, Scan

TWO_PI = 2 * np.pi


def cubic_scan(K, f):
    """Admittance K / (s + 1)^3 [S]: with a 1 Ohm grid the loop is L = K / (s + 1)^3.
    Hand derivation: phase -180 deg at w = sqrt(3) rad/s where |L| = K / 8, so the
    closed loop (P = 0) is unstable for K > 8 with N = 2 clockwise encirclements."""
    s = 1j * TWO_PI * f
    return Scan(f, K / (s + 1) ** 3, "admittance", "siso", open_loop_rhp_poles=0)


ONE_OHM = Grid(L=0.0, R=1.0)


def test_crossings_of_a_hand_derived_locus():
    f = np.geomspace(1e-3, 100, 2000)
    for K, stable, N in ((4.0, True, 0), (7.5, True, 0), (8.5, False, 2), (27.0, False, 2)):
        v = is_stable([(cubic_scan(K, f), 1)], ONE_OHM)
        assert (v.stable, v.encirclements, v.decided) == (stable, N, True)
    v = is_stable([(cubic_scan(27.0, f), 1)], ONE_OHM)
    (locus, fc, re, sign), = v.crossings
    assert fc == pytest.approx(np.sqrt(3) / TWO_PI, rel=2e-3)
    assert re == pytest.approx(-27 / 8, rel=2e-3)
    assert sign == 1
    assert v.band == (1e-3, 100.0)
    assert abs(v.ends[0][0]) == pytest.approx(27.0, rel=1e-3)       # |L(j 0+)| -> K


def test_ambiguous_crossing_is_said_not_guessed():
    # K = 8.2 crosses at -1.025; two samples straddle the crossing with a large turn about -1
    fc = np.sqrt(3) / TWO_PI
    f = np.array([1e-3, 0.1, 0.8 * fc, 1.25 * fc, 2.0, 100.0])
    v = is_stable([(cubic_scan(8.2, f), 1)], ONE_OHM)
    assert v.stable is None and not v.decided and v.encirclements is None
    assert any(a <= fc <= b for _, a, b in v.ambiguous)           # the band to rescan holds it
    assert any("undecided" in n for n in v.notes)
    dense = is_stable([(cubic_scan(8.2, np.geomspace(1e-3, 100, 3000)), 1)], ONE_OHM)
    assert dense.decided and dense.stable is False


def test_assumptions_are_stated():
    inv = Inverter.paper().with_delay(75e-6)
    f = np.geomspace(1, 2e4, 2000)
    model = Scan.from_model(inv, f)           # from_model counts P; a bare scan does not
    scan = Scan(model.frequency, model.values, "admittance", "siso")
    v = is_stable([(scan, 5)], Grid(L=38e-6))
    assert v.open_loop_rhp_poles == 0
    assert any("P = 0 assumed" in a for a in v.assumptions)
    assert any("contour not closed" in a for a in v.assumptions)
    assert v.method == "nyquist (band-limited)"


@pytest.mark.parametrize("n", [5, 30, 100])
def test_dq_scans_agree_with_siso(n):
    """The dq frame is the siso model in another frame: same verdict; the real-frame
    2 x 2 system holds each siso closed-loop pole twice (alpha and beta)."""
    inv = Inverter.paper().with_delay(75e-6)
    grid = Grid(L=38e-6, R=0.0)
    f = np.geomspace(1, 2e4, 3000)
    siso = is_stable([(inv, n)], grid)
    dq = is_stable([(Scan.from_model(inv, f, frame="dq"), n)], Scan.from_model(grid, f, frame="dq"))
    assert dq.frame == "dq" and dq.decided
    assert dq.stable == siso.stable
    assert dq.encirclements == 2 * siso.encirclements


def test_axis_pole_of_a_compensated_grid_in_dq():
    """A series capacitor's pole at f = 0 sits at f1 in the dq frame: the loci are
    indented round it and the verdicts equal the model network's (full contour)."""
    inv = Inverter.paper().with_delay(75e-6)
    f = np.geomspace(1, 2e4, 3000)
    net = Network(f1=50.0).line(L=38e-6, compensation=0.5)
    gs = Scan.from_model(net, f[np.abs(f - 50) > 1e-3], frame="dq")
    assert gs.axis_poles == (50.0,)
    for n in (5, 30):
        a, b = is_stable([(inv, n)], net), is_stable([(inv, n)], gs)
        assert b.decided and a.stable == b.stable


def test_feeders_on_scans_match_the_model():
    inv, inv2 = Inverter.paper().with_delay(75e-6), Inverter.paper().with_delay(67.5e-6)
    f = np.geomspace(1, 2e4, 3000)
    grid, fd = Grid(L=38e-6), [Grid(L=5e-6), None]
    for n in (3, 20):
        a = generalized_nyquist([(inv, n), (inv2, 8)], grid, feeders=fd)
        b = generalized_nyquist([(Scan.from_model(inv, f), n), (Scan.from_model(inv2, f), 8)],
                                grid, feeders=fd)
        assert (a.stable, a.encirclements) == (b.stable, b.encirclements)
        assert b.eigenloci.shape[1] == 2


def test_bad_input():
    inv = Inverter.paper().with_delay(75e-6)
    a = Scan.from_model(inv, np.geomspace(1, 100, 50))
    b = Scan.from_model(inv, np.geomspace(200, 1e3, 50))
    with pytest.raises(ValueError, match="do not overlap"):
        is_stable([(a, 1), (b, 1)], Grid(L=38e-6))
    with pytest.raises(ValueError, match="not covered by the scans' common band"):
        is_stable([(a, 1)], Grid(L=38e-6), frequency=np.geomspace(1, 1e3, 10))
    with pytest.raises(ValueError, match="needs model inverters"):
        is_stable([(a, 1)], Grid(L=38e-6), method="poles", delay="pade2")
    with pytest.raises(ValueError, match="different frame frequencies"):
        is_stable([(Scan.from_model(inv, np.geomspace(1, 1e3, 50), frame="dq", f1=50.0), 1),
                   (Scan.from_model(inv, np.geomspace(1, 1e3, 50), frame="dq", f1=60.0), 1)],
                  Grid(L=38e-6))
    with pytest.raises(ValueError, match="must be an Inverter or a Port"):
        is_stable([(np.ones(3), 1)], Grid(L=38e-6))
