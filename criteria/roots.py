"""Roots and extrema of scalar functions, without ``scipy.optimize`` (about 0.2-0.35 s to
import, on the critical path of every command that needs a root):

- :func:`illinois` -- a vectorized root finder for brackets of sign changes (Illinois,
  modified regula falsi): the batched solver's crossing frequencies, eq. 11's candidates;
- :func:`brentq` -- Brent's root finder on one bracket, step for step as
  ``scipy.optimize.brentq`` computes it (the pole and sampled-data boundaries);
- :func:`bounded_minimum` -- Brent's bounded minimization, step for step as
  ``scipy.optimize.minimize_scalar(method="bounded")`` (the calibration, and the search
  for narrow bands between scan points).

The last two give scipy's results to the bit (``tests/criteria/test_roots.py`` checks
it), so that moving to them changed no boundary.
"""

from __future__ import annotations

import math

import numpy as np

from impedance.errors import PVHostingError

__all__ = ["illinois", "brentq", "bounded_minimum"]

#: scipy's smallest relative tolerance for brentq (four machine epsilons).
BRENTQ_RTOL = 4 * np.finfo(float).eps


def illinois(g, a, b, rtol=1e-14, iters=80, ga=None, gb=None):
    """Vectorized Illinois (modified regula falsi) on brackets ``[a, b]`` of sign
    changes of ``g(idx, w)``; only unconverged brackets are evaluated (``ga``, ``gb``:
    the values at the ends when already known)."""
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    idx = np.arange(a.size)
    ga = g(idx, a) if ga is None else np.array(ga, dtype=float)
    gb = g(idx, b) if gb is None else np.array(gb, dtype=float)
    side = np.zeros(a.size, dtype=int)
    act = idx.copy()
    for _ in range(iters):
        if act.size == 0:
            break
        A, B, GA, GB = a[act], b[act], ga[act], gb[act]
        with np.errstate(divide="ignore", invalid="ignore"):
            m = (A * GB - B * GA) / (GB - GA)
        bad = ~np.isfinite(m) | (m <= np.minimum(A, B)) | (m >= np.maximum(A, B))
        m = np.where(bad, 0.5 * (A + B), m)
        gm = g(act, m)
        left = np.sign(gm) == np.sign(GA)
        sd = side[act]
        a[act] = np.where(left, m, A)
        ga[act] = np.where(left, gm, GA)
        b[act] = np.where(left, B, m)
        gb[act] = np.where(left, GB, gm)
        gb[act] = np.where(left & (sd == 1), 0.5 * gb[act], gb[act])
        ga[act] = np.where(~left & (sd == -1), 0.5 * ga[act], ga[act])
        side[act] = np.where(left, 1, -1)
        done = (np.abs(b[act] - a[act]) <= rtol * np.abs(b[act])) | (gm == 0)
        act = act[~done]
    return np.where(np.abs(ga) < np.abs(gb), a, b)


def brentq(f, a: float, b: float, xtol: float = 2e-12, rtol: float = BRENTQ_RTOL,
           maxiter: int = 100) -> float:
    """A root of the scalar function ``f`` in ``[a, b]``, where it changes sign.

    Brent's method (inverse quadratic extrapolation, secant steps and bisection) to
    ``|x - x*| <= xtol + rtol |x|``, the same steps and the same result as
    ``scipy.optimize.brentq(f, a, b, xtol=xtol, rtol=rtol, maxiter=maxiter)``.

    Raises
    ------
    ValueError
        If ``f(a)`` and ``f(b)`` have the same sign, a value is NaN, a tolerance is out of
        range, or it has not converged in ``maxiter`` iterations.
    """
    if not xtol > 0:
        raise PVHostingError(f"xtol must be positive, got {xtol!r}")
    if not rtol >= BRENTQ_RTOL:
        raise PVHostingError(f"rtol must be at least {BRENTQ_RTOL!r}, got {rtol!r}")

    def value(x):
        v = float(f(x))
        if math.isnan(v):
            raise PVHostingError(f"the function is NaN at x = {x!r}; no root can be found")
        return v

    x_prev, x_cur = float(a), float(b)
    f_prev, f_cur = value(x_prev), value(x_cur)
    if f_prev * f_cur > 0:
        raise PVHostingError(f"f(a) and f(b) must have different signs, got f({a!r}) = {f_prev!r} "
                             f"and f({b!r}) = {f_cur!r}")
    if f_prev == 0:
        return x_prev
    if f_cur == 0:
        return x_cur
    x_blk = f_blk = s_prev = s_cur = 0.0        # the bracket's other end, the last two steps
    for _ in range(maxiter):
        if f_prev != 0 and f_cur != 0 and math.copysign(1.0, f_prev) != math.copysign(1.0, f_cur):
            x_blk, f_blk = x_prev, f_prev          # the root lies between x_cur and x_blk
            s_prev = s_cur = x_cur - x_prev
        if abs(f_blk) < abs(f_cur):                # x_cur the better end
            x_prev, x_cur, x_blk = x_cur, x_blk, x_cur
            f_prev, f_cur, f_blk = f_cur, f_blk, f_cur
        delta = (xtol + rtol * abs(x_cur)) / 2
        s_bis = (x_blk - x_cur) / 2
        if f_cur == 0 or abs(s_bis) < delta:
            return x_cur
        bisect = True
        if abs(s_prev) > delta and abs(f_cur) < abs(f_prev):
            if x_prev == x_blk:                    # secant through the bracket's ends
                s_try = -f_cur * (x_cur - x_prev) / (f_cur - f_prev)
            else:                                  # inverse quadratic through three points
                d_prev = (f_prev - f_cur) / (x_prev - x_cur)
                d_blk = (f_blk - f_cur) / (x_blk - x_cur)
                s_try = -f_cur * (f_blk * d_blk - f_prev * d_prev) / (d_blk * d_prev * (f_blk - f_prev))
            if 2 * abs(s_try) < min(abs(s_prev), 3 * abs(s_bis) - delta):
                s_prev, s_cur = s_cur, s_try       # a short enough step: take it
                bisect = False
        if bisect:
            s_prev = s_cur = s_bis
        x_prev, f_prev = x_cur, f_cur
        x_cur += s_cur if abs(s_cur) > delta else (delta if s_bis > 0 else -delta)
        f_cur = value(x_cur)
    raise PVHostingError(f"brentq did not converge in {maxiter} iterations (last x = {x_cur!r})")


def bounded_minimum(f, lo: float, hi: float, xatol: float = 1e-5, maxiter: int = 500) -> float:
    """The ``x`` in ``[lo, hi]`` that minimizes the scalar function ``f``.

    Golden-section steps and parabolic interpolation (Brent), to ``xatol`` in ``x``
    or ``maxiter`` evaluations, exactly as ``scipy.optimize.minimize_scalar(f,
    bounds=(lo, hi), method="bounded", options={"xatol": xatol})``.
    """
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise PVHostingError(f"bounds must be finite with lo <= hi, got ({lo!r}, {hi!r})")
    sqrt_eps = math.sqrt(2.2e-16)
    golden_mean = 0.5 * (3.0 - math.sqrt(5.0))
    a, b = lo, hi
    fulc = a + golden_mean * (b - a)
    nfc, xf = fulc, fulc
    rat = e = 0.0
    x = xf
    fx = f(x)
    num = 1
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = sqrt_eps * np.abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while np.abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        golden = 1
        if np.abs(e) > tol1:                      # a parabola through the three best points
            golden = 0
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = np.abs(q)
            r = e
            e = rat
            if (np.abs(p) < np.abs(0.5 * q * r)) and (p > q * (a - xf)) and (p < q * (b - xf)):
                rat = (p + 0.0) / q
                x = xf + rat
                if ((x - a) < tol2) or ((b - x) < tol2):
                    si = np.sign(xm - xf) + ((xm - xf) == 0)
                    rat = tol1 * si
            else:
                golden = 1
        if golden:                                # a golden-section step
            e = a - xf if xf >= xm else b - xf
            rat = golden_mean * e
        si = np.sign(rat) + (rat == 0)
        x = xf + si * np.maximum(np.abs(rat), tol1)
        fu = f(x)
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if (fu <= fnfc) or (nfc == xf):
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif (fu <= ffulc) or (fulc == xf) or (fulc == nfc):
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * np.abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= maxiter:
            break
    return xf
