"""The windowed verdicts of a count axis (criteria.axisjudge) are the whole band's.

``AxisJudge.decide`` judges a count only on windows of the loop around the intervals
where, by a closed-form bound, its chords can come near -1 or be refined; it must
give exactly what ``BandLoop.judge`` gives on the whole band (undecided or not, the
crossing count, the Z = N + P reading, within the band only), on scans of every
density, with and without a scanned base class, at counts next to the boundaries
(where the judge refines deepest) and anywhere else.
"""

import numpy as np
import pytest

from criteria import critical_counts
from criteria.axisjudge import AxisJudge, _hot_span
from criteria.bandlimited import BandLoop
from impedance import Grid, Inverter, Scan

INV = Inverter.paper()


def _cases(seed):
    rng = np.random.default_rng(seed)
    for _ in range(3):
        td = rng.uniform(50e-6, 110e-6)
        points = int(rng.choice([12, 40, 150, 600, 3000]))
        grid = Grid(L=rng.uniform(15e-6, 60e-6), R=rng.choice([0.0, 1e-3]))
        scan = Scan.from_model(INV.with_delay(td), np.geomspace(1, 2e4, points))
        if rng.random() < 0.5:
            yield [scan], np.zeros(1), grid
        else:
            base = Scan.from_model(INV.with_delay(rng.uniform(40e-6, 70e-6)),
                                   np.geomspace(1, 2e4, points))
            yield [base, scan], np.array([float(rng.integers(1, 12)), 0.0]), grid


@pytest.mark.parametrize("seed", range(6))
def test_windows_give_the_whole_band_verdict(seed):
    rng = np.random.default_rng(100 + seed)
    for classes, b, grid in _cases(seed):
        loop = BandLoop(classes, grid)
        j = len(classes) - 1
        cc = critical_counts([(c, n) for c, n in zip(classes[:-1], b[:-1])], classes[-1], grid)
        near = []
        for c in cc.candidates:
            near += [c, c * (1 - 1e-3), c * (1 + 1e-3), c * (1 - 3e-5), c * (1 + 3e-5)]
        for lo, hi in cc.undecided:
            near += [lo, hi, lo * (1 - 1e-5), hi * (1 + 1e-5)]
        xs = np.concatenate([np.array(near, dtype=float), rng.uniform(0.01, 2000, 20),
                             np.geomspace(1e-3, 2000, 12)])
        xs = xs[(xs > 0) & np.isfinite(xs)]
        axis = AxisJudge(loop, b, j)
        got = axis.decide(xs, reading=np.ones(xs.size, dtype=bool), within=True)
        rows = np.repeat(b[None], xs.size, axis=0)
        rows[:, j] += xs
        ref = loop.judge(rows)
        np.testing.assert_array_equal(got["ambiguous"], ref["ambiguous"])
        np.testing.assert_array_equal(got["N"], ref["N"])
        np.testing.assert_array_equal(got["stable_reading"], ref["stable_reading"])
        np.testing.assert_array_equal(got["within_band"], ref["within_band"])


def test_the_windows_are_small_on_a_dense_scan():
    """The point of it: next to a boundary of a 3,000-point scan the windows hold a
    few dozen of the loop's 6,000 points, not the band."""
    scan = Scan.from_model(INV, np.geomspace(1, 2e4, 3000))
    loop = BandLoop([scan], Grid(L=38e-6))
    axis = AxisJudge(loop, np.zeros(1), 0)
    assert axis.fast
    hot = axis._hot(np.array([708.7, 708.8]))
    held = sum(b - a + 1 for a, b in axis._windows(hot))
    assert 0 < held < 100 < loop.frequency.size


def test_hot_span_holds_every_count_where_the_bound_fails():
    """``_hot_span`` against a dense sweep of x: wherever |c + x A| <= x r + s, x lies
    in the span (it may be wider, never narrower)."""
    rng = np.random.default_rng(7)
    n = 4000
    c = rng.normal(size=n) + 1j * rng.normal(size=n)
    A = (rng.normal(size=n) + 1j * rng.normal(size=n)) * 10.0 ** rng.uniform(-3, 1, n)
    r = np.abs(A) * 10.0 ** rng.uniform(-3, 0.5, n)
    s = 10.0 ** rng.uniform(-4, 0.3, n)
    lo, hi = _hot_span(c, A, r, s)
    x = np.concatenate([[0.0], np.geomspace(1e-4, 1e4, 3000)])
    fails = np.abs(c[:, None] + x[None] * A[:, None]) <= x[None] * r[:, None] + s[:, None]
    inside = (lo[:, None] <= x[None]) & (x[None] <= hi[:, None])
    assert not (fails & ~inside).any()
    assert fails.any() and (~fails).any()


def test_an_end_bracket_holding_a_whole_count_judges_it():
    """_narrow_ends on a verdict undecided above 10.005 with a slack far from linear: the
    last bracket ends within END_ATOL, and the whole count 10 inside it is judged itself
    and put on the decided side (so a reported interval never holds a decided whole count)."""
    from criteria.batch import END_ATOL, _narrow_ends

    class Threshold:                   # undecided above t; slack cubic, so secants err
        t = 10.005

        def decide(self, xs):
            xs = np.asarray(xs, dtype=float)
            return {"ambiguous": xs > self.t, "slack": (self.t - xs) ** 3}

    ax = Threshold()
    out, inn = _narrow_ends(ax, np.array([9.0]), np.array([11.0]),
                            np.array([(ax.t - 9.0) ** 3]), np.array([(ax.t - 11.0) ** 3]))
    assert out[0] <= ax.t < inn[0] and inn[0] - out[0] <= END_ATOL
    assert out[0] >= 10.0                    # 10 is decided: it sits on the out side
