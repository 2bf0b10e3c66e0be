"""Critical counts and stable ranges from scans through the batched solver (issue 9).

Reference values come from the model path (criteria.critical_counts on Inverter
objects: the winding of the whole Nyquist contour), an independent code path from
the band-limited crossing count that judges scans.
"""

import numpy as np
import pytest

from criteria import critical_counts, is_stable, stable_counts
from criteria.batch import END_ATOL
from criteria.nyquist import nyquist_verdict
from criteria.margins import margins
from impedance import Grid, Inverter, Scan
from studies.problems import paper_problems

GRID = Grid(L=38e-6, R=0)
F = np.geomspace(1.0, 2e4, 12000)        # 1 Hz .. 20 kHz, 0.08 % apart


@pytest.fixture(scope="module")
def problems():
    return paper_problems(Inverter.paper())


@pytest.fixture(scope="module")
def scans(problems):
    out = {}
    for p in problems:
        for c in [c for c, _ in p.base] + [p.added]:
            if c not in out:
                out[c] = Scan.from_model(c, F)
    return out


def _scanned(p, scans):
    return [(scans[c], n) for c, n in p.base], scans[p.added]


@pytest.mark.slow
def test_scanned_paper_tables_equal_model_counts(problems, scans):
    """Tables II-IV: a dense model scan gives the model's critical counts within 0.01."""
    worst = 0.0
    for p in problems:
        ref = critical_counts(p.base, p.added, GRID)
        base, added = _scanned(p, scans)
        b = critical_counts(base, added, GRID)
        # where the data leave counts undecided, only about a candidate (a pole pair on the
        # axis), less than 0.1 wide; each end as found, to within the search's tolerance
        for lo, hi in b.undecided:
            assert any(lo <= c <= hi for c in b.candidates), (p.label, lo, hi)
            assert hi - lo < 0.1 + 2 * END_ATOL, (p.label, lo, hi)
            for end in (lo, hi):                   # decided just outside, as reported
                side = end * (1 - 1e-9) if end == lo else end * (1 + 1e-9)
                assert is_stable(base + [(added, side)], GRID).decided, (p.label, end)
        assert len(b.counts) == len(ref.counts), p.label
        assert b.stable_at_start == ref.stable_at_start, p.label
        if ref.counts:
            worst = max(worst, float(np.max(np.abs(np.subtract(b.counts, ref.counts)))))
            np.testing.assert_allclose(b.frequencies, ref.frequencies, rtol=1e-3)
    assert worst < 0.01


def _refined_verdict(pop, rounds=4):
    """The band-limited verdict; where the scan's samples leave a crossing ambiguous,
    resampled there by the scan's stated interpolation (200 points per interval)."""
    v = is_stable(pop, GRID)
    f = v.frequency
    for _ in range(rounds):
        if v.decided:
            break
        f = np.unique(np.concatenate([f] + [np.geomspace(a, b, 200) for _, a, b in v.ambiguous]))
        v = is_stable(pop, GRID, frequency=f)
    return v


@pytest.mark.slow
def test_scanned_verdicts_at_integers_near_each_boundary(problems, scans):
    """Same verdicts as the model at the integers either side of every boundary
    (Table III), or undecided; undecided exactly where critical_counts of the same
    scans says the count is undecided (one evaluation, one rule)."""
    undecided = 0
    for p in [q for q in problems if q.table == "III"]:
        ref = critical_counts(p.base, p.added, GRID)
        base, added = _scanned(p, scans)
        b = critical_counts(base, added, GRID)
        for c in ref.counts:
            for n in (np.floor(c), np.ceil(c)):
                want = nyquist_verdict(list(p.base) + [(p.added, n)], GRID).stable
                raw = is_stable(base + [(added, n)], GRID)
                assert raw.stable in (want, None), (p.label, n)
                inside = any(lo < n < hi for lo, hi in b.undecided)
                assert (raw.stable is None) == inside, (p.label, n, b.undecided)
                undecided += raw.stable is None
    assert undecided <= 2                     # of 16 verdicts: a count 4e-7 from its boundary


@pytest.mark.slow
def test_dq_scans_give_the_siso_counts(problems, scans):
    """The dq path is the siso path in another frame: dq scans (as an EMT tool gives
    them, 1 Hz .. 20 kHz in the dq frame) give the siso scans' counts; each crossing
    frequency moves by the frame frequency f1 = 50 Hz."""
    for i in (2, 8, 16):
        p = problems[i]
        base, added = _scanned(p, scans)
        siso = critical_counts(base, added, GRID)
        dq = critical_counts([(Scan.from_model(c, F, frame="dq"), n) for c, n in p.base],
                             Scan.from_model(p.added, F, frame="dq"), GRID)
        assert dq.note == ""
        assert dq.stable_at_start == siso.stable_at_start
        np.testing.assert_allclose(dq.counts, siso.counts, atol=0.01)
        np.testing.assert_allclose(np.abs(np.subtract(dq.frequencies, siso.frequencies)), 50.0,
                                   atol=0.05)


def test_mixed_model_base_and_scanned_grid(problems, scans):
    """A model base with a scanned added class, and a grid given as an impedance scan."""
    p = problems[4]                                         # Table III I: 67.5 us x 8, add 75 us
    ref = critical_counts(p.base, p.added, GRID)
    b = critical_counts(p.base, scans[p.added], Scan.from_model(GRID, F))
    np.testing.assert_allclose(b.counts, ref.counts, atol=0.01)


def test_evidence_states_band_and_assumptions(problems, scans):
    p = problems[2]
    b = critical_counts(*_scanned(p, scans), GRID)
    assert b.band == (1.0, 2e4)
    text = " ".join(b.assumptions)
    assert "P = 0 open-loop RHP poles, as given" in text and "1..20000 Hz" in text
    assert critical_counts(p.base, p.added, GRID).band is None


def test_stable_counts_of_a_scan_equal_the_model(problems, scans):
    p = problems[2]                                         # Table II 75 us: N < 20, N > 708
    got = stable_counts(*_scanned(p, scans), GRID)
    assert got.ranges == ((0, 19), (709, 2000))


@pytest.mark.parametrize("method", ["poles", "sampled"])
def test_methods_without_scan_support_refuse(problems, scans, method):
    p = problems[2]
    with pytest.raises(ValueError, match="use method='nyquist' for scans"):
        critical_counts(*_scanned(p, scans), GRID, method=method)


def test_stable_counts_margin_agrees_with_margins_at_integer_counts():
    """Every count in the margin ranges holds the margin by criteria.margins; the next
    integer outside each range either is unstable or does not."""
    inv = Inverter.paper().with_delay(67.5e-6)
    free = stable_counts([], inv, GRID)
    for m in (0.1, 0.25):
        r = stable_counts([], inv, GRID, margin=m, n_max=300)
        assert r.ranges and r.ranges[0][0] == 0
        stable = {k for lo, hi in free.ranges for k in range(lo, min(hi, 300) + 1)}
        for lo, hi in r.ranges:
            for n in {lo, hi} - {0}:
                assert margins([(inv, n)], GRID).modulus_margin >= m
            n = hi + 1
            if n <= 300 and n in stable:
                assert margins([(inv, n)], GRID).modulus_margin < m
        assert "modulus margin >= " in r.describe()


def test_stable_counts_margin_on_a_scan_equals_margins():
    inv = Inverter.paper().with_delay(75e-6)
    s = Scan.from_model(inv, np.geomspace(1, 2e4, 3000))
    r = stable_counts([], s, GRID, margin=0.2, n_max=100)
    hi = r.ranges[-1][1]
    assert margins([(s, hi)], GRID).modulus_margin >= 0.2
    assert margins([(s, hi + 1)], GRID).modulus_margin < 0.2


def test_margin_must_be_positive():
    with pytest.raises(ValueError, match="margin must be a positive"):
        stable_counts([], Inverter.paper(), GRID, margin=-1)
