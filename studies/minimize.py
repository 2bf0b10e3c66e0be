"""The simplex search the calibration uses, as scipy.optimize computes it.

``scipy.optimize`` costs about 0.2 s to import, a sixth of the quick reproduction, for
a small loop. :func:`nelder_mead` is the loop of
``scipy.optimize.minimize(method="Nelder-Mead")`` (standard coefficients, no bounds),
step for step, so that the fitted grid, which every later stage uses, is the same to the
last bit (``tests/studies/test_minimize.py`` checks it against scipy). The calibration's
scalar search is :func:`criteria.roots.bounded_minimum`.
"""

from __future__ import annotations

import numpy as np

from impedance.errors import PVHostingError

__all__ = ["nelder_mead"]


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
