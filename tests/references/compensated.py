"""Independent reference for a series-compensated grid (not collected).

Like :mod:`tests.references.feeder`, and sharing no algebra with ``impedance`` or
``criteria``, the plant is written from the circuit (Fig. 2) and its
closed-loop poles are the eigenvalues of the state matrix. Per inverter
(``i_ref = 0``): ``L1 i1' = v - uc``, ``Cf uc' = i1 - i2``,
``(L2 + LT) i2' = uc - u_b``, the PR controller
``Gc = kp + 2 kr wi s / (s^2 + 2 wi s + w0^2)`` in companion form (``p1' = p2``,
``p2' = -w0^2 p1 - 2 wi p2 + e``, ``e = -i2``), the controller output
``w = kpwm (kp e + 2 kr wi p2 - kd (i1 - i2))`` and ``v = P(s Td) w`` with the
Pade-2 approximant of :func:`scipy.interpolate.pade` realised by
:func:`scipy.signal.tf2ss`. Bus: ``i_g = sum of the inverters' i2``. Grid: a
series R-L line and a series capacitor ``C_s`` before the stiff source,
``L_g i_g' = u_b - R_g i_g - v_c`` and ``C_s v_c' = i_g`` (``C_s = None``: no
capacitor).

The bus joins inductive branches only, so ``u_b`` is not a state: with
``Lt = L2 + LT``, ``sum_j i2_j' = L_g^-1 (u_b - R_g i_g - v_c)`` and
``i2_j' = (uc_j - u_b) / Lt`` give
``u_b (1 + N L_g / Lt) = (L_g / Lt) sum_j uc_j + R_g i_g + v_c``. The state
matrix is built in SI units and its eigenvalues found by LAPACK ``geev``,
which balances it first (a descriptor pencil with the bus as an algebraic
unknown has index 2 here, and unbalanced QZ lost the slow, lightly damped
modes of a compensated grid to rounding, by up to 1e1 1/s).

Common mode (``explicit=False``, the default). ``N`` identical inverters on one
bus are invariant under any permutation of the inverters, so the state space
splits exactly into the common mode (every inverter in the same state) and
``N - 1`` differential modes (inverter states summing to zero). In the common
mode the inverters' currents add to ``i_g = N i2``: one inverter whose terminal
current enters the bus KCL multiplied by ``N``, i.e.
``(Lt + N L_g) i2' = uc - N R_g i2 - v_c`` and ``C_s v_c' = N i2``. A
differential mode injects no net current into the bus, so ``i_g`` and ``v_c``
stay at rest and ``u_b = 0``: each inverter sees a stiff terminal and the
differential poles are those of one inverter alone on a stiff grid
(:func:`alone_poles`; stable for ``Td`` below eq. 11's limit, about 85.9 us),
each ``N - 1`` times. So the closed-loop spectrum is the common mode's (where
``N`` may be taken real) plus, for ``N >= 2``, the stiff-terminal poles; the
common mode has 8 states whatever ``N``. The explicit model (every inverter
written out) checks the aggregation for small ``N``.
"""

from __future__ import annotations

import numpy as np
import scipy.interpolate
import scipy.linalg
import scipy.signal

TWO_PI = 2 * np.pi
_PER_INVERTER = 7        # i1, uc, i2, p1, p2 and the two Pade states


def _pade2_ss(Td: float):
    num, den = scipy.interpolate.pade([1.0, -1.0, 0.5, -1.0 / 6, 1.0 / 24], 2)   # exp(-x)
    n = np.array(num.coeffs) * Td ** np.arange(len(num.coeffs) - 1, -1, -1)    # x = s Td
    d = np.array(den.coeffs) * Td ** np.arange(len(den.coeffs) - 1, -1, -1)
    return scipy.signal.tf2ss(n / d[0], d / d[0])


def series_capacitor(k: float, L: float, f1: float = 50.0) -> float:
    """``C_s`` [F] of compensation ``k`` of a line of inductance ``L`` [H]: its
    reactance at ``f1`` is ``k`` times the line's, ``1 / (w1 C_s) = k w1 L``."""
    w1 = TWO_PI * f1
    return 1.0 / (k * w1 * w1 * L)


def _inverter_rows(A, p, o, ub_row, weight):
    """Rows of one inverter with states at ``A[o:o+7]``: ``i1, uc, i2, p1, p2, z1, z2``.

    ``ub_row`` is the bus voltage as a row over all states (None: stiff
    terminal); ``weight`` multiplies ``L_g`` in ``i2``'s row when the common mode
    folds the grid into it (then ``ub_row`` holds only what is not folded)."""
    Ad, Bd, Cd, Dd = _pade2_ss(p["Td"])
    kpwm = p["Vdc"] / 2
    i1, uc, i2, p1, p2, z1 = o, o + 1, o + 2, o + 3, o + 4, o + 5
    w = np.zeros(A.shape[1])                            # controller output as a row
    w[i2] = -kpwm * p["kp"] + kpwm * p["kd"]
    w[p2] = kpwm * 2 * p["kr"] * p["omega_i"]
    w[i1] = -kpwm * p["kd"]
    v = Dd[0, 0] * w
    v[z1:z1 + 2] += Cd[0]
    A[i1] = v / p["L1"]
    A[i1, uc] -= 1.0 / p["L1"]
    A[uc, i1], A[uc, i2] = 1.0 / p["Cf"], -1.0 / p["Cf"]
    Lt = p["L2"] + p["LT"]
    A[i2, uc] = 1.0 / (Lt + weight)
    if ub_row is not None:
        A[i2] -= ub_row / (Lt + weight)
    A[p1, p2] = 1.0
    A[p2, p1], A[p2, p2], A[p2, i2] = -p["omega_0"] ** 2, -2 * p["omega_i"], -1.0
    for m in range(2):
        A[z1 + m] = Bd[m, 0] * w
        A[z1 + m, z1:z1 + 2] += Ad[m]


def poles(classes, grid_L: float, grid_R: float = 0.0, C_s: float | None = None,
          explicit: bool = False) -> np.ndarray:
    """Closed-loop poles [rad/s] of ``classes`` = list of ``(params, count)`` on one
    bus behind ``R_g + s L_g`` and a series capacitor ``C_s`` [F] (None: none).

    ``explicit=False``: one class by its common mode (``count`` real, > 0); the
    differential modes are not included (see :func:`alone_poles`).
    ``explicit=True``: every inverter of every class written out (whole counts).
    """
    cap = C_s is not None
    if not explicit:
        if len(classes) != 1:
            raise ValueError("the common mode is written for one class of identical inverters")
        (p, N), = classes
        if not N > 0:
            raise ValueError(f"count must be > 0, got {N!r}")
        n = _PER_INVERTER + cap
        A = np.zeros((n, n))
        i2 = 2
        ub = np.zeros(n)                                # u_b = N L_g i2' + N R_g i2 + v_c
        ub[i2] = N * grid_R
        if cap:
            ub[-1] = 1.0
            A[-1, i2] = N / C_s
        _inverter_rows(A, p, 0, ub, N * grid_L)
        return np.linalg.eigvals(A)
    invs = [p for p, count in classes for _ in range(_whole(count))]
    n = _PER_INVERTER * len(invs) + cap
    A = np.zeros((n, n))
    # u_b (1 + L_g sum 1/Lt_j) = L_g sum uc_j / Lt_j + R_g i_g + v_c
    ub = np.zeros(n)
    scale = 1.0 + grid_L * sum(1.0 / (p["L2"] + p["LT"]) for p in invs)
    for j, p in enumerate(invs):
        o = _PER_INVERTER * j
        ub[o + 1] = grid_L / (p["L2"] + p["LT"])
        ub[o + 2] = grid_R
        if cap:
            A[-1, o + 2] = 1.0 / C_s
    if cap:
        ub[-1] = 1.0
    ub /= scale
    for j, p in enumerate(invs):
        _inverter_rows(A, p, _PER_INVERTER * j, ub, 0.0)
    return np.linalg.eigvals(A)


def _whole(count) -> int:
    if count != int(count) or count < 0:
        raise ValueError(f"explicit inverters need a whole count >= 0, got {count!r}")
    return int(count)


def alone_poles(p) -> np.ndarray:
    """Poles [rad/s] of one inverter on a stiff terminal (``u = 0``): the
    differential modes of any count of identical inverters on one bus."""
    A = np.zeros((_PER_INVERTER, _PER_INVERTER))
    _inverter_rows(A, p, 0, None, 0.0)
    return np.linalg.eigvals(A)


def params(inv) -> dict:
    """The fields this reference needs, read off an ``Inverter``-like object."""
    return {k: float(getattr(inv, k)) for k in
            ("L1", "L2", "LT", "Cf", "kp", "kr", "omega_i", "omega_0", "kd", "Vdc", "Td")}


def abscissa(p, count: float, grid_L: float, grid_R: float = 0.0,
             C_s: float | None = None) -> float:
    """Rightmost real part [1/s] of the common mode of ``count`` inverters ``p``."""
    return float(poles([(p, count)], grid_L, grid_R, C_s).real.max())


def stable(p, count: int, grid_L: float, grid_R: float = 0.0, C_s: float | None = None) -> bool:
    """All closed-loop poles of ``count`` inverters ``p`` strictly in the LHP
    (common mode, and for ``count >= 2`` the stiff-terminal differential modes)."""
    ok = abscissa(p, count, grid_L, grid_R, C_s) < 0
    if count >= 2:
        ok = ok and bool(alone_poles(p).real.max() < 0)
    return ok


def thresholds(p, grid_L: float, grid_R: float = 0.0, C_s: float | None = None,
               n_max: float = 800.0, n_grid: int = 400, rtol: float = 1e-9) -> tuple:
    """Real counts in ``(0.5, n_max]`` where the common mode's rightmost pole
    crosses ``Re = 0``: sign changes of :func:`abscissa` on a geometric grid of
    ``n_grid`` counts, bisected to ``rtol``. Returns ``(counts, stable_at_start)``."""
    n = np.geomspace(0.5, n_max, n_grid)
    a = np.array([abscissa(p, x, grid_L, grid_R, C_s) for x in n])
    out = []
    for i in np.flatnonzero(np.sign(a[:-1]) != np.sign(a[1:])):
        lo, hi, slo = n[i], n[i + 1], np.sign(a[i])
        while hi - lo > rtol * hi:
            mid = 0.5 * (lo + hi)
            if np.sign(abscissa(p, mid, grid_L, grid_R, C_s)) == slo:
                lo = mid
            else:
                hi = mid
        out.append(0.5 * (lo + hi))
    return tuple(out), bool(a[0] < 0)
