"""Margins (issue 9) against hand derivations on L = K / (s + 1)^3 and simple ports."""

import numpy as np
import pytest

from criteria.margins import margins
from impedance import Grid, Inverter, Scan

TWO_PI = 2 * np.pi
ONE_OHM = Grid(L=0.0, R=1.0)


def cubic(K, f=np.geomspace(1e-3, 100, 4000)):
    s = 1j * TWO_PI * f
    return Scan(f, K / (s + 1) ** 3, "admittance", "siso")


def test_gain_and_phase_margins_by_hand():
    # phase crossover at w = sqrt(3): |L| = K/8 -> GM = 8/K; gain crossover where
    # (1 + w^2)^(3/2) = K: PM = 180 - 3 atan(w) [deg]
    K = 4.0
    m = margins([(cubic(K), 1)], ONE_OHM)
    assert m.gain_margin == pytest.approx(8 / K, rel=1e-3)
    assert m.gain_frequency == pytest.approx(np.sqrt(3) / TWO_PI, rel=1e-3)
    w = np.sqrt(K ** (2 / 3) - 1)
    assert m.phase_margin == pytest.approx(180 - 3 * np.degrees(np.arctan(w)), abs=0.05)
    assert m.phase_frequency == pytest.approx(w / TWO_PI, rel=1e-3)
    assert m.band_limited and m.band == (1e-3, 100.0)


def test_modulus_margin_by_hand():
    # |1 + L| for L = K/(s+1)^3 with K = 0.5: minimum over w found by a dense scan
    w = np.geomspace(1e-3 * TWO_PI, 100 * TWO_PI, 200_000)
    ref = np.abs(1 + 0.5 / (1j * w + 1) ** 3)
    m = margins([(cubic(0.5), 1)], ONE_OHM)
    assert m.modulus_margin == pytest.approx(ref.min(), rel=1e-4)
    assert m.modulus_frequency == pytest.approx(w[np.argmin(ref)] / TWO_PI, rel=2e-2)


def test_passivity_index_and_bands():
    # Y = 1/(s+1)^3: Re Y < 0 where the phase -3 atan(w) is beyond -90 deg,
    # i.e. w > tan(30 deg) = 1/sqrt(3), until -270 deg (never reached); nu = cos(phase)
    m = margins([(cubic(1.0), 1)], ONE_OHM)
    cls, grid = m.passivity
    (a, b), = cls.bands
    assert a == pytest.approx(1 / np.sqrt(3) / TWO_PI, rel=1e-3) and b == 100.0
    assert cls.minimum == pytest.approx(-1.0, abs=1e-4)        # phase -180 deg at w = sqrt(3)
    assert grid.bands == () and grid.minimum == pytest.approx(1.0)


def test_no_crossover_is_nan_with_a_note():
    m = margins([(cubic(0.5), 1)], ONE_OHM)
    assert np.isnan(m.phase_margin)
    assert any(n.startswith("phase_margin") for n in m.notes)
    d = m.to_dict()
    assert np.isnan(d["phase_margin_deg"]) and d["band_limited"] is True


def test_model_and_dq_scan_margins_agree():
    """The model inverter on an R-L grid and its dq scans: the same modulus margin
    (the dq loci are the siso locus at f + f1 and f - f1)."""
    inv = Inverter.paper().with_delay(75e-6)
    grid = Grid(L=38e-6, R=0.01)
    f = np.geomspace(1, 2e4, 4000)
    a = margins([(inv, 10)], grid)
    b = margins([(Scan.from_model(inv, f, frame="dq"), 10)], Scan.from_model(grid, f, frame="dq"))
    assert b.frame == "dq"
    assert b.modulus_margin == pytest.approx(a.modulus_margin, rel=2e-2)
    assert abs(b.modulus_frequency - a.modulus_frequency) == pytest.approx(50.0, rel=2e-2)


def test_phase_margin_note_where_the_gain_rises_through_one():
    """Table III case I at N3 = 10 is stable (N3 < 18), yet |L| rises through 1 near
    246 Hz just above -1: a negative phase margin there must come with a note."""
    from criteria import is_stable
    from impedance.norton_model import norton
    inv = Inverter.paper()
    pop = [(inv.with_delay(67.5e-6), 8), (inv, 10)]
    grid = Grid(L=38e-6)

    def L(f):
        s = 2j * np.pi * f
        return grid.L * s * sum(n * norton(i, s, "exact").Y_pv for i, n in pop)

    assert abs(L(240.0)) < 1 < abs(L(250.0))                 # rising through the unit circle
    assert is_stable(pop, grid).stable
    m = margins(pop, grid)
    assert 240 < m.phase_frequency < 250 and m.phase_margin < 0
    assert any("rises through 1" in n for n in m.notes)
