"""Band-limited verdicts along one count axis, computed only where they can change.

A critical-count search (:mod:`criteria.batch`) asks the band-limited verdict
(:meth:`criteria.bandlimited.BandLoop.judge`) of many counts on one axis,
``N = b + x e_j``. With one locus and no feeders the loop is affine in ``x``
at every point, ``lambda(x) = lambda_B + x A``, and so is each point's
uncertainty, ``delta(x) = delta_B + x delta_A`` (the readings' spread is linear
in the counts). On an interval ``(a, b)`` of the loop's points, wherever

    ``min(|1 + lambda_a(x)|, |1 + lambda_b(x)|) > K |lambda_b(x) - lambda_a(x)| + d(x)``    (*)

with ``K =`` :data:`K_TURN` ``> 1 / sin(pi / 8)`` and ``d`` the interval's
largest dilated uncertainty, ``1 + lambda`` turns by less than
:data:`criteria.bandlimited.REFINE_STEP` across it (the judge does not refine
it) and its chord stays farther from -1 than the uncertainty (it is resolved).
With ``|lambda_b - lambda_a| <= |dlambda_B| + x |dA|`` and the uncertainties
bounded the same way, each side of (*) fails only on one interval of ``x``
(a quadratic inequality; ``|c + x A| - x r`` is convex), computed once per
point for every count.

A count is then judged by :meth:`BandLoop.judge` on windows of the loop
(:meth:`BandLoop.window`) around the intervals where (*) can fail for it, two
intervals wider on each side and one more at each end; everywhere else its
chords are the loop's own points, resolved, and their crossings of the real
axis left of -1 are counted from them. The verdicts (undecided or not, the
crossing count, the ``Z = N + P`` reading, whether it holds within the band
only) are those of :meth:`BandLoop.judge` on the whole band, exactly
(``tests/criteria/test_axisjudge.py``), at the cost of the windows. Loops with
more than one locus, feeders, poles on the axis or data that never decide
are judged on the whole band.
"""

from __future__ import annotations

import numpy as np

from .contour import EDGE_FRACTION
from .loci import mask_runs

__all__ = ["AxisJudge", "K_TURN"]

#: Factor of the chord length in (*): above ``1 / sin(pi / 8) = 2.613``.
K_TURN = 2.7
_ROUND = 1e-9               # relative slack for rounding between (*) and the judge
_WIDEN = 2                  # intervals added on each side of a hot one


def _dilate(v):
    """Each point's largest value over itself and its two neighbours."""
    out = v.copy()
    np.maximum(out[1:], v[:-1], out=out[1:])
    np.maximum(out[:-1], v[1:], out=out[:-1])
    return out


def _hot_span(c, A, r, s):
    """``(lo, hi)``: the ``x >= 0`` where ``|c + x A| <= x r + s`` (``r, s >= 0``),
    elementwise; empty as ``lo > hi``, a superset where rounding could decide.

    Squared, ``qa x^2 + 2 qb x + qc <= 0`` with ``qa = |A|^2 - r^2``,
    ``qb = Re(c conj(A)) - r s``, ``qc = |c|^2 - s^2``.
    """
    qa = A.real ** 2 + A.imag ** 2 - r * r
    qb = (c * np.conj(A)).real - r * s
    qc = c.real ** 2 + c.imag ** 2 - s * s
    lo, hi = np.full(c.shape, np.inf), np.full(c.shape, -np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        disc = qb * qb - qa * qc
        sq = np.sqrt(np.maximum(disc, 0.0))
        t = -(qb + np.copysign(sq, qb))
        r1, r2 = t / qa, qc / t
        x1, x2 = np.fmin(r1, r2), np.fmax(r1, r2)
        up = (qa > 0) & (disc >= 0) & (x2 >= 0)
        lo = np.where(up, np.maximum(x1, 0.0), lo)
        hi = np.where(up, x2, hi)
        down = qa < 0
        ray = down & (disc >= 0) & (x1 < 0) & (x2 > 0)      # [x2, inf)
        lo = np.where(ray, x2, lo)
        hi = np.where(ray, np.inf, hi)
        whole = (down & ~ray) | (qa == 0) | ~np.isfinite(qa + qb + qc) | ~np.isfinite(x1 + x2) & (
            qa != 0) & (disc >= 0)
    lo = np.where(whole, 0.0, lo)
    hi = np.where(whole, np.inf, hi)
    return lo * (1 - 1e-6), hi * (1 + 1e-6)


class AxisJudge:
    """Band-limited verdicts of the counts ``b + x e_j`` on one loop (module docstring).

    Parameters
    ----------
    loop : criteria.bandlimited.BandLoop
    b_counts : array_like, shape (K,)
        The base counts; ``x`` is added to class ``j``.
    j : int
    """

    def __init__(self, loop, b_counts, j: int):
        self.loop = loop
        self.b = np.asarray(b_counts, dtype=float)
        self.j = int(j)
        P = loop.products
        self.fast = (P is not None and P.shape[-1] == 1 and not loop.axis_poles
                     and not loop.origin_pole and not loop.static_reasons)
        if not self.fast:
            return
        P0 = P[0][..., 0, 0]                                          # (K, S)
        on = self.b > 0
        self.lam_b = self.b[on] @ P0[on] if on.any() else np.zeros(P0.shape[1], dtype=complex)
        self.A = P0[self.j]
        self.P0 = P0
        d = loop.spread
        dB = _dilate(self.b[on] @ d[on] if on.any() else np.zeros(d.shape[1]))
        dA = _dilate(d[self.j])
        c = 1 + self.lam_b
        A = self.A
        r = K_TURN * np.abs(np.diff(A)) + np.maximum(dA[:-1], dA[1:])
        s = K_TURN * np.abs(np.diff(self.lam_b)) + np.maximum(dB[:-1], dB[1:])
        r = r + _ROUND * (np.abs(A[:-1]) + np.abs(A[1:]))
        s = s + _ROUND * (1 + np.abs(c[:-1]) + np.abs(c[1:]))
        bad = ~np.isfinite(r + s)
        r, s = np.where(bad, 0.0, r), np.where(bad, 0.0, s)
        lo_a, hi_a = _hot_span(c[:-1], A[:-1], r, s)
        lo_b, hi_b = _hot_span(c[1:], A[1:], r, s)
        lo, hi = np.fmin(lo_a, lo_b), np.fmax(hi_a, hi_b)
        lo, hi = np.where(bad, 0.0, lo), np.where(bad, np.inf, hi)
        self.cand = np.flatnonzero(lo <= hi)                          # intervals hot for some x
        self.lo, self.hi = lo[self.cand], hi[self.cand]
        f = loop.frequency
        x = np.log(f)
        span = x[-1] - x[0]
        edge = (x >= x[-1] - EDGE_FRACTION * span) | (x <= x[0] + EDGE_FRACTION * span)
        edge[[0, 1, 2, -3, -2, -1][:f.size]] = True
        self.edge_cols = np.flatnonzero(edge)
        self.edge_interval = edge[:-1] | edge[1:]

    def rows(self, xs) -> np.ndarray:
        """The count rows ``b + x e_j`` (R, K)."""
        xs = np.asarray(xs, dtype=float)
        rows = np.repeat(self.b[None, :], xs.size, axis=0)
        rows[:, self.j] += xs
        return rows

    def _hot(self, xs):
        """(R, C) the candidate intervals hot for each count."""
        xs = np.asarray(xs, dtype=float)[:, None]
        return (self.lo[None] <= xs) & (xs <= self.hi[None])

    def _windows(self, hot):
        """Point ranges ``(p0, p1)`` of the loop around the intervals hot for some
        row: runs of them widened by :data:`_WIDEN` intervals, one more at each end."""
        n_int = self.loop.frequency.size - 1
        wide = np.zeros(n_int, dtype=bool)
        wide[self.cand[hot.any(axis=0)]] = True
        core = wide.copy()
        for k in range(1, _WIDEN + 1):
            wide[k:] |= core[:-k]
            wide[:-k] |= core[k:]
        return [(max(g0 - 1, 0), min(g1 + 1, n_int - 1) + 1) for g0, g1 in mask_runs(wide)]

    def decide(self, xs, reading=None, within: bool = False, reasons: bool = False) -> dict:
        """Verdicts of the counts ``b + x e_j``, as :meth:`BandLoop.judge` gives them.

        Parameters
        ----------
        xs : array_like of float
            Counts added to class ``j``.
        reading : array_like of bool, optional
            Rows whose crossing count and ``Z = N + P`` reading are wanted (default
            none).
        within : bool, default False
            Also whether each row holds within the band only.
        reasons : bool, default False
            Keep what :meth:`reasons` needs to say why a row of this call is undecided.

        Returns
        -------
        dict
            ``ambiguous`` (R,), ``slack`` (R,) the least slack of the row's loci from
            -1 on the windows (:meth:`BandLoop.judge`; +inf when no count has a
            chord near -1), and for
            the rows in ``reading`` ``N`` and
            ``stable_reading`` (R,; 0 and False elsewhere); with ``within``,
            ``within_band`` (R,).
        """
        xs = np.asarray(xs, dtype=float)
        rows = self.rows(xs)
        R = xs.size
        want = np.zeros(R, dtype=bool) if reading is None else np.asarray(reading, dtype=bool)
        loop = self.loop
        if not self.fast:
            r = loop.judge(rows)
            out = dict(ambiguous=r["ambiguous"], N=np.where(want, r["N"], 0),
                       stable_reading=r["stable_reading"] & want, slack=r["slack"].min(axis=1))
            if within:
                out["within_band"] = r["within_band"]
            if reasons:
                self._why = (loop, r, np.arange(R))
            return out
        hot = self._hot(xs)
        ambiguous = np.zeros(R, dtype=bool)
        slack = np.full(R, np.inf)
        N = np.zeros(R, dtype=int)
        wr = np.flatnonzero(want)
        signs = self._base_signs(rows[wr]) if wr.size else None
        if wr.size:
            N[wr] = 2 * signs.sum(axis=1)
        if hot.any():
            # every row on the windows: a row cold there is resolved there too, and its
            # least slack on them tells a search where its verdict is heading
            view = loop.windows(self._windows(hot))
            r = view.judge(rows, edges=False)
            ambiguous[:] = r["ambiguous"]
            slack[:] = r["slack"].min(axis=1)
            if wr.size:
                held = signs[:, view.intervals].sum(axis=1)
                N[wr] += r["N"][wr] - 2 * held
            if reasons:
                self._why = (view, r, np.arange(R))
        out = dict(ambiguous=ambiguous, N=N, stable_reading=np.zeros(R, dtype=bool), slack=slack)
        if wr.size:
            out["stable_reading"][wr] = loop.reading(rows[wr], N[wr])[1]
        if within:
            out["within_band"] = self._within(rows, hot)
        return out

    def reasons(self, k: int) -> list:
        """:meth:`BandLoop.reasons` of row ``k`` of the last :meth:`decide` called with
        ``reasons=True`` (empty where decided)."""
        loop, r, at = self._why
        i = int(at[k])
        return loop.reasons(r, i) if i >= 0 and r["ambiguous"][i] else []

    def _base_signs(self, rows):
        """Signed crossings left of -1 of the chords between the loop's own points
        (R, intervals), as :meth:`BandLoop.judge` counts them."""
        lam = rows @ self.P0
        a, b = lam[:, :-1], lam[:, 1:]
        up_a, up_b = a.imag >= 0, b.imag >= 0
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(up_a != up_b, a.imag / (a.imag - b.imag), 0.0)
        re = a.real + t * (b.real - a.real)
        return np.where((up_a != up_b) & (re < -1), np.where(up_b, 1, -1), 0)

    def _within(self, rows, hot):
        """:meth:`BandLoop.within_band` of each row: from the loop's own points at the
        band edges, or from the whole judge where a row is refined there."""
        loop = self.loop
        touch = (hot & self.edge_interval[self.cand][None]).any(axis=1)
        out = np.zeros(rows.shape[0], dtype=bool)
        calm = np.flatnonzero(~touch)
        if calm.size:
            cols = self.edge_cols
            lam = (rows[calm] @ self.P0[:, cols])[..., None]
            out[calm] = loop.within_band(lam, loop.frequency[cols])
        busy = np.flatnonzero(touch)
        if busy.size:
            out[busy] = loop.judge(rows[busy])["within_band"]
        return out
