"""Answers from scans are right or say "undecided", and every function gives the same
answer to the same question (the data-trust cases found tried as a new user would).

The truth is the model path (criteria on ``Inverter`` objects: the winding of the whole
Nyquist contour, exact delay), an independent code path from the band-limited crossing
count that judges scans.
"""

import numpy as np
import pytest

from criteria import critical_counts, is_stable, margins, stable_counts
from criteria.hosting import hosting_map
from impedance import Grid, Inverter, Scan

INV = Inverter.paper()                       # Td = 75 us
GRID = Grid(L=38e-6)
F = np.geomspace(1, 2e4, 20000)


def _model_boundaries():
    return list(critical_counts([], INV, GRID))          # 19.91, 708.76 (Table II, 75 us)


def test_dq_grid_scan_gives_the_model_boundaries():
    """Case 1: a 3,000-point dq scan of the grid and the model inverter: the model's
    boundaries within 0.05, and is_stable flips across each of them."""
    gdq = Scan.from_model(GRID, np.geomspace(1, 2e4, 3000), frame="dq")
    ref = _model_boundaries()
    b = critical_counts([], INV, gdq)
    np.testing.assert_allclose(list(b), ref, atol=0.05)
    assert not is_stable([(INV, 100)], gdq).stable
    for c in b:
        lo, hi = is_stable([(INV, c * (1 - 2e-3))], gdq), is_stable([(INV, c * (1 + 2e-3))], gdq)
        assert lo.decided and hi.decided and lo.stable != hi.stable


@pytest.mark.parametrize("points", [20, 2])
def test_sparse_scans_are_undecided_everywhere_they_cannot_decide(points):
    """Cases 2 and 3: a 20- and a 2-point scan of the 75 us class: is_stable(N = 100) is
    undecided (truth: unstable), stable_counts and hosting_map never count an undecided
    count as stable or hosted, margins are not evidence."""
    sc = Scan.from_model(INV, np.geomspace(1, 2e4, points))
    v = is_stable([(sc, 100)], GRID)
    assert v.stable is None and not v.decided and v.undecided_reasons
    r = stable_counts([], sc, GRID)
    assert not r.decided
    assert not any(lo <= 100 <= hi for lo, hi in r.ranges)
    assert any(lo <= 100 <= hi for lo, hi in r.undecided)
    assert r.headline().startswith("undecided")
    m = hosting_map(sc, GRID, {"L": [38e-6]})
    assert int(m["hosting_count"].values[0]) <= 19          # the truth, never the cap
    assert int(m["undecided"].values[0]) == 1
    assert not margins([(sc, 100)], GRID).decided


def test_dense_dq_scans_decide_next_to_the_boundary():
    """20,000-point dq scans of the paper's inverter and grid decide at N = 707 and 710
    (upper boundary 708.76) as the model does."""
    sdq, gdq = Scan.from_model(INV, F, frame="dq"), Scan.from_model(GRID, F, frame="dq")
    for n in (707, 710):
        v = is_stable([(sdq, n)], gdq)
        assert v.decided and v.stable == is_stable([(INV, n)], GRID).stable, n


def test_a_sample_at_f1_is_stepped_around_not_a_crash():
    """A dq grid scan with a sample exactly at f1 (its dq impedance is singular there):
    critical_counts takes what is_stable takes."""
    f = np.unique(np.r_[np.geomspace(1, 2e4, 3000), 50.0])
    gdq = Scan.from_model(GRID, f, frame="dq")
    b = critical_counts([], INV, gdq)
    np.testing.assert_allclose(list(b), _model_boundaries(), atol=0.05)
    assert is_stable([(INV, 100)], gdq).stable is False


def test_one_rule_for_every_question():
    """critical_counts' undecided intervals are exactly where is_stable is undecided,
    and its boundaries are where is_stable flips, on scans of several densities."""
    ref = _model_boundaries()
    for points in (20000, 3000, 300):
        sc = Scan.from_model(INV, np.geomspace(1, 2e4, points))
        b = critical_counts([], sc, GRID)
        assert len(b) == len(ref)
        for c in b:
            inside = [iv for iv in b.undecided if iv[0] <= c <= iv[1]]
            lo, hi = (inside[0] if inside else (c, c))
            below = is_stable([(sc, lo * (1 - 1e-4))], GRID)
            above = is_stable([(sc, hi * (1 + 1e-4))], GRID)
            assert below.decided and above.decided, (points, c, b.undecided)
            assert below.stable != above.stable, (points, c)
        for n in range(1, 800, 37):
            v = is_stable([(sc, n)], GRID)
            inside = any(lo < n < hi for lo, hi in b.undecided)
            assert (v.stable is None) == inside, (points, n, b.undecided)


def test_band_that_misses_a_crossing_says_within_band():
    """Case 7: a scan of 300 Hz - 20 kHz; the locus passes left of -1 at about 118 Hz,
    below the band: the verdict says it holds within the band only."""
    sc = Scan.from_model(INV, np.geomspace(300, 2e4, 3000))
    v = is_stable([(sc, 100)], GRID)
    assert v.within_band
    r = stable_counts([], sc, GRID)
    assert "within 300-20000 Hz" in r.headline()


def test_settled_loci_need_no_band_warning():
    """An L-filter-like loop that tends to a positive real number at the top of the band
    (the paper's inverter on an inductive grid: L / (L2 + LT)) is not flagged."""
    v = is_stable([(Scan.from_model(INV, np.geomspace(1, 2e4, 3000)), 5)], GRID)
    assert v.decided and not v.within_band
    assert not any("beyond" in n for n in v.notes)


@pytest.mark.parametrize("seed", [1, 2])
def test_decimated_model_scans_are_right_or_undecided(seed):
    """Model scans decimated from 20,000 points down to 2, over random plants (delay,
    damping gain, grid), siso and dq: at every density each verdict is the model's or
    undecided, never the opposite; the dense scans decide."""
    rng = np.random.default_rng(seed)
    wrong, dense_undecided = [], 0
    for trial in range(5):
        inv = INV.replace(Td=rng.uniform(55e-6, 84e-6), kd=INV.kd * rng.uniform(0.8, 1.2))
        g = Grid(L=rng.uniform(10e-6, 80e-6), R=rng.uniform(0, 2e-3))
        frame = "dq" if trial % 2 else "siso"
        full = Scan.from_model(inv, F)
        for n in rng.integers(1, 800, 2):
            truth = is_stable([(inv, int(n))], g).stable
            for step in (1, 20, 200, 2000, 19999):
                idx = np.unique(np.r_[np.arange(0, F.size, step), F.size - 1])
                if frame == "siso":
                    sc, gg = Scan(F[idx], full.values[idx], "admittance", "siso"), g
                else:
                    sc, gg = Scan.from_model(inv, F[idx], frame="dq"), \
                        Scan.from_model(g, F[idx], frame="dq")
                v = is_stable([(sc, int(n))], gg)
                if v.stable is not None and v.stable != truth:
                    wrong.append((seed, trial, frame, int(n), idx.size))
                dense_undecided += step == 1 and v.stable is None
    assert wrong == []
    assert dense_undecided == 0


def test_a_scan_at_one_operating_point_says_every_unit_is_assumed_there():
    f = np.geomspace(1, 2e4, 3000)
    sc = Scan(f, Scan.from_model(INV, f).values, "admittance", "siso",
              operating_point={"P": 500e3, "Q": 0.0, "U": 270 / np.sqrt(3), "count": 1})
    b = critical_counts([], sc, GRID)
    said = [a for a in b.assumptions if "operating point" in a]
    assert said and "P = 500000 W" in said[0] and "every one of its 1 units" in said[0]


def test_margins_refuse_to_drop_a_pll():
    """margins() of a PLL class used to return the siso margins of the inverter
    without its PLL; it now says how to give the dq model."""
    with pytest.raises(ValueError, match="dq_port"):
        margins([(INV.with_pll(20.0), 5)], GRID)


def test_strings_where_numbers_belong_are_type_errors():
    with pytest.raises(TypeError, match="margin"):
        stable_counts([], INV, GRID, margin="0.1")


def test_whole_counts_next_to_undecided_ends_agree_with_is_stable():
    """Every whole count within 3 of an end of an undecided interval is undecided by
    is_stable exactly when critical_counts puts it inside the interval (the ends are
    bracketed to a tolerance, and a whole count inside a last bracket is judged itself)."""
    for points in (300, 3000):
        sc = Scan.from_model(INV, np.geomspace(1, 2e4, points))
        b = critical_counts([], sc, GRID)
        assert b.undecided
        for lo, hi in b.undecided:
            for n in range(max(1, int(lo) - 3), int(hi) + 4):
                inside = lo < n < hi
                assert (is_stable([(sc, n)], GRID).stable is None) == inside, (points, n, lo, hi)
