"""The two minimizers the calibration uses, as scipy.optimize computes them.

``scipy.optimize`` costs about 0.2 s to import, a sixth of the quick reproduction, for
two small loops. These are those loops, step for step, so that the fitted grid, which
every later stage uses, is the same to the last bit (``tests/studies/test_minimize.py``
checks it against scipy):

- :func:`bounded_minimum` -- Brent's bounded scalar minimization,
  ``scipy.optimize.minimize_scalar(method="bounded")``;
- :func:`nelder_mead` -- the simplex search of
  ``scipy.optimize.minimize(method="Nelder-Mead")`` (standard coefficients, no bounds).
"""

from __future__ import annotations

import math

import numpy as np

from impedance.errors import PVHostingError

__all__ = ["bounded_minimum", "nelder_mead"]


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


class _Budget(Exception):
    """The evaluation budget of :func:`nelder_mead` is spent."""


def nelder_mead(f, simplex, xatol: float = 1e-4, fatol: float = 1e-4,
                maxfev: int | None = None) -> np.ndarray:
    """The vertex that minimizes ``f`` found by the Nelder-Mead simplex search.

    Reflection 1, expansion 2, contraction and shrink 0.5, from the ``(n + 1, n)``
    vertices ``simplex``; it stops when every vertex is within ``xatol`` of the best
    and every value within ``fatol``, or after ``maxfev`` (default ``200 n``)
    evaluations or iterations, exactly as ``scipy.optimize.minimize(f, simplex[0],
    method="Nelder-Mead", options={"xatol": xatol, "fatol": fatol, "initial_simplex":
    simplex})``.
    """
    sim = np.array(simplex, dtype=float)
    if sim.ndim != 2 or sim.shape[0] != sim.shape[1] + 1:
        raise PVHostingError(f"simplex must have shape (n + 1, n), got {sim.shape}")
    N = sim.shape[1]
    maxfun = maxiter = N * 200 if maxfev is None else int(maxfev)
    calls = [0]

    def func(x):
        if calls[0] >= maxfun:
            raise _Budget
        calls[0] += 1
        return float(f(np.copy(x)))

    fsim = np.full((N + 1,), np.inf, dtype=float)
    try:
        for k in range(N + 1):
            fsim[k] = func(sim[k])
    except _Budget:
        pass
    ind = np.argsort(fsim)
    sim, fsim = np.take(sim, ind, 0), np.take(fsim, ind, 0)
    ind = np.argsort(fsim)
    fsim, sim = np.take(fsim, ind, 0), np.take(sim, ind, 0)
    iterations = 1
    while calls[0] < maxfun and iterations < maxiter:
        try:
            if (np.max(np.ravel(np.abs(sim[1:] - sim[0]))) <= xatol
                    and np.max(np.abs(fsim[0] - fsim[1:])) <= fatol):
                break
            xbar = np.add.reduce(sim[:-1], 0) / N
            xr = 2 * xbar - sim[-1]
            fxr = func(xr)
            shrink = False
            if fxr < fsim[0]:
                xe = 3 * xbar - 2 * sim[-1]
                fxe = func(xe)
                sim[-1], fsim[-1] = (xe, fxe) if fxe < fxr else (xr, fxr)
            elif fxr < fsim[-2]:
                sim[-1], fsim[-1] = xr, fxr
            else:
                if fxr < fsim[-1]:                # contract outside
                    xc = 1.5 * xbar - 0.5 * sim[-1]
                    fxc = func(xc)
                    if fxc <= fxr:
                        sim[-1], fsim[-1] = xc, fxc
                    else:
                        shrink = True
                else:                             # contract inside
                    xcc = 0.5 * xbar + 0.5 * sim[-1]
                    fxcc = func(xcc)
                    if fxcc < fsim[-1]:
                        sim[-1], fsim[-1] = xcc, fxcc
                    else:
                        shrink = True
                if shrink:
                    for j in range(1, N + 1):
                        sim[j] = sim[0] + 0.5 * (sim[j] - sim[0])
                        fsim[j] = func(sim[j])
            iterations += 1
        except _Budget:
            pass
        ind = np.argsort(fsim)
        sim, fsim = np.take(sim, ind, 0), np.take(fsim, ind, 0)
    return sim[0]
