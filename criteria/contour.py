"""How the band-limited criterion closes what the data leave open of the Nyquist
contour: arcs round poles on the imaginary axis, and the band's edges.

Poles on the axis (``axis_poles`` of a port, e.g. a series capacitor, whose
dq impedance has a pole at ``f1``). Each is passed on a small semicircle to
its right; the locus then sweeps a large clockwise arc of ``k pi`` for a
pole of order ``k``, from its value just below the pole to its value just
above. The order is estimated from the data on both sides (``|lambda| ~
|f - f_p|**-k``), the arc's sense and extent from the phase on both sides,
and its crossings of the negative real axis are counted like any other. A
locus that does not grow toward the pole is joined across it as usual; data
that stop short of the pole (``|lambda| <`` :data:`ARC_MIN` at the gap) or
whose two sides disagree leave the verdict undecided. A pole at ``f = 0``
(siso) closes the contour's low end the same way (counted once, it is its
own mirror).

Band coverage. Where a locus at a band edge lies outside the unit circle, a
crossing beyond the band cannot be excluded unless the data show the locus
settling there: toward a positive real number (its phase within 45 deg of 0
over the last tenth of the band, in log frequency, as an L-filter converter
on an inductive grid does at high frequency), or shrinking toward the edge
inside the right half plane (phase within 80 deg of 0, as the same loop does
toward f = 0). Otherwise the verdict holds within the band only
(``within_band``) and says so.

The functions work on the loci of :meth:`criteria.bandlimited.BandLoop.judge`:
``lam`` (R, S, n) at the points ``f`` (S,) [Hz], ``gap`` (S-1,) the intervals
holding an axis pole.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ARC_MIN", "EDGE_FRACTION", "pole_reach", "pole_arc", "arc_count", "origin_arc",
           "within_band"]

TWO_PI = 2 * np.pi
#: Smallest ``|lambda|`` on both sides of an axis-pole gap for its arc to count as large [-].
ARC_MIN = 10.0
_ORDER_TOL = 0.3            # a pole order estimate within this of a whole number
_ARC_PHASE_TOL = np.pi / 3  # the phase either side of a pole within this of k pi
#: The band edge region for settling: this fraction of the band in log frequency [-].
EDGE_FRACTION = 0.1
_COS_SETTLED = np.cos(np.pi / 4)            # settled: phase within 45 deg of 0
_COS_SHRINKING = np.cos(4 * np.pi / 9)      # shrinking: phase within 80 deg of 0


def pole_reach(lam, gap):
    """(R, S) points next to an axis-pole gap where a locus stays beyond
    :data:`ARC_MIN` all the way to the gap: there the readings cannot measure
    the response (it runs to infinity) and the arc's own checks decide."""
    R, S, _ = lam.shape
    big = np.abs(lam).max(axis=-1) >= ARC_MIN
    out = np.zeros((R, S), dtype=bool)
    for g in np.flatnonzero(gap):
        run = np.cumprod(big[:, g::-1], axis=1).astype(bool)        # g, g-1, ... while big
        out[:, g::-1] |= run
        run = np.cumprod(big[:, g + 1:], axis=1).astype(bool)
        out[:, g + 1:] |= run
    return out


def pole_arc(lam, f, g, gm, gp, fp, arcs, arc_bad, arc_total, sign):
    """The large arc round the axis pole ``fp`` in gap interval ``g`` (module
    docstring); ``gm`` and ``gp`` are the loop's own points before ``g`` and after
    ``g + 1``, from which the pole's order is estimated."""
    R, S, n = lam.shape
    if gm < 0 or gp < 0:
        for r in range(R):
            arc_bad.append((r, fp, "the band ends too close to the pole to see both sides"))
        return
    with np.errstate(divide="ignore", invalid="ignore"):
        kl = -(np.log(np.abs(lam[:, g])) - np.log(np.abs(lam[:, gm]))) / (
            np.log(fp - f[g]) - np.log(fp - f[gm]))
        kr = -(np.log(np.abs(lam[:, g + 1])) - np.log(np.abs(lam[:, gp]))) / (
            np.log(f[g + 1] - fp) - np.log(f[gp] - fp))
    for r in range(R):
        for k in range(n):
            a, b = lam[r, g, k], lam[r, g + 1, k]
            ol, orr = kl[r, k], kr[r, k]
            if abs(ol) < _ORDER_TOL and abs(orr) < _ORDER_TOL:
                # this locus does not see the pole: joined across the gap as usual
                if (a.imag >= 0) != (b.imag >= 0):
                    tt = a.imag / (a.imag - b.imag)
                    if a.real + tt * (b.real - a.real) < -1:
                        sign[r, g, k] = 1 if b.imag >= 0 else -1
                continue
            order = int(np.rint(ol))
            if order < 1 or abs(ol - order) > _ORDER_TOL or abs(orr - order) > _ORDER_TOL:
                arc_bad.append((r, fp, f"locus {k} grows toward the pole like |f - fp|^-"
                                       f"{ol:.2g} below and ^-{orr:.2g} above it: no clean "
                                       "pole order; scan closer to the pole on both sides"))
                continue
            if min(abs(a), abs(b)) < ARC_MIN:
                arc_bad.append((r, fp, f"the data stop short of the pole (|lambda| = "
                                       f"{min(abs(a), abs(b)):.3g} < {ARC_MIN:g} at the gap); "
                                       "scan closer to the pole"))
                continue
            cnt = arc_count(np.angle(a), np.angle(b), order)
            if cnt is None:
                arc_bad.append((r, fp, f"the phase on both sides of the pole does not match "
                                       f"a pole of order {order}; scan closer to the pole"))
                continue
            arc_total[r] += cnt
            if cnt:
                arcs.append((r, k, fp, cnt))


def arc_count(theta_a, theta_b, order):
    """Clockwise passes of angle pi on the arc from ``theta_a`` to ``theta_b``
    sweeping about ``order * pi``; None when the sides disagree with that."""
    d0 = np.mod(theta_a - theta_b, TWO_PI)
    target = order * np.pi
    sweep = d0 + TWO_PI * np.rint((target - d0) / TWO_PI)
    if abs(sweep - target) > _ARC_PHASE_TOL:
        return None
    return int(np.floor((theta_a - np.pi) / TWO_PI) - np.floor((theta_a - sweep - np.pi) / TWO_PI))


def origin_arc(lam, f, arcs, arc_bad, origin):
    """The arc round a pole at ``f = 0`` (siso), from ``conj(lambda(f_min))`` to
    ``lambda(f_min)``: its own mirror, counted once."""
    R, S, n = lam.shape
    with np.errstate(divide="ignore", invalid="ignore"):
        kk = -(np.log(np.abs(lam[:, 1])) - np.log(np.abs(lam[:, 0]))) / (np.log(f[1] / f[0]))
    for r in range(R):
        for k in range(n):
            a, ok = lam[r, 0, k], kk[r, k]
            if abs(ok) < _ORDER_TOL:
                continue
            order = int(np.rint(ok))
            if order < 1 or abs(ok - order) > _ORDER_TOL or abs(a) < ARC_MIN:
                arc_bad.append((r, 0.0, f"locus {k} at f_min = {f[0]:.6g} Hz (|lambda| = "
                                        f"{abs(a):.3g}, growth order {ok:.2g}) does not show "
                                        "the pole at f = 0 clearly; scan lower"))
                continue
            cnt = arc_count(-np.angle(a), np.angle(a), order)
            if cnt is None:
                arc_bad.append((r, 0.0, "the phase at f_min does not match the pole at f = 0"))
                continue
            origin[r] += cnt
            if cnt:
                arcs.append((r, k, 0.0, cnt))


def within_band(lam, f, origin_pole: bool = False):
    """Rows where a locus ends outside the unit circle at a band edge that the
    data do not show settling: toward a positive real number (phase within
    45 deg of 0 over the edge region), or shrinking toward the edge inside the
    right half plane (phase within 80 deg of 0), as an inductive grid's loop
    does toward f = 0."""
    x = np.log(f)
    span = x[-1] - x[0]
    out = np.zeros(lam.shape[0], dtype=bool)
    ends = [("top", x >= x[-1] - EDGE_FRACTION * span, -1)]
    if not origin_pole:
        ends.append(("bottom", x <= x[0] + EDGE_FRACTION * span, 0))
    for _, region, i in ends:
        if np.count_nonzero(region) < 3:
            region = np.zeros(f.size, dtype=bool)
            region[[i, i - 1 if i == -1 else 1, i - 2 if i == -1 else 2]] = True
        outside = np.abs(lam[:, i]) >= 1                                  # (R, n)
        rows = np.flatnonzero(outside.any(axis=1) & ~out)
        if not rows.size:
            continue
        z = lam[rows[:, None], np.flatnonzero(region)[None, :]]         # (r, W, n)
        mag = np.abs(z)
        re = z.real                        # |phase| <= a  <=>  Re z >= |z| cos a
        settled = np.all(re >= mag * _COS_SETTLED, axis=1)
        toward = np.diff(mag, axis=1) > 0 if i == 0 else np.diff(mag, axis=1) < 0
        shrinking = np.all(toward, axis=1) & np.all(re >= mag * _COS_SHRINKING, axis=1)
        out[rows] |= np.any(outside[rows] & ~settled & ~shrinking, axis=1)
    return out
