"""Independent reference for populations with class feeders (not collected).

Nothing here uses ``impedance`` or ``criteria`` algebra: every inverter of
every class is written out as its own circuit (Fig. 2) and the feeders and
the grid as circuit elements, as a descriptor system ``E dx/dtau = A x``
(time in units of ``TAU``) with the node voltages and the feeder and grid
currents as unknowns, and its finite generalized eigenvalues are the
closed-loop poles.

Per inverter (``i_ref = 0``): ``L1 i1' = v - uc``, ``Cf uc' = i1 - i2``,
``(L2 + LT) i2' = uc - u_k`` (``u_k`` its class's terminal), the PR
controller ``Gc = kp + 2 kr wi s / (s^2 + 2 wi s + w0^2)`` in companion form
(``p1' = p2``, ``p2' = -w0^2 p1 - 2 wi p2 + e``, ``e = -i2``), the controller
output ``w = kpwm (Gc e - kd (i1 - i2))`` and ``v = P(s Td) w`` with the
Pade-2 approximant from :func:`scipy.interpolate.pade` realised by
:func:`scipy.signal.tf2ss`. Class ``k``: ``i_fk = sum of its i2`` (KCL at its
terminal), ``L_fk i_fk' = u_k - u_b - R_fk i_fk`` (its feeder). Bus:
``i_g = sum_k i_fk``, ``L_g i_g' = u_b - R_g i_g`` (stiff source behind the
grid).
"""

from __future__ import annotations

import numpy as np
import scipy.interpolate
import scipy.linalg
import scipy.signal

TAU = 1e-4          #: time unit [s]


def _pade2_ss(Td: float):
    num, den = scipy.interpolate.pade([1.0, -1.0, 0.5, -1.0 / 6, 1.0 / 24], 2)   # exp(-x)
    # in s: x = s Td, poly1d coefficients are highest power first
    n = np.array(num.coeffs) * Td ** np.arange(len(num.coeffs) - 1, -1, -1)
    d = np.array(den.coeffs) * Td ** np.arange(len(den.coeffs) - 1, -1, -1)
    return scipy.signal.tf2ss(n / d[0], d / d[0])


def poles(classes, grid_L: float, grid_R: float = 0.0) -> np.ndarray:
    """Closed-loop poles [rad/s] of ``classes`` = list of ``(params, count, feeder_L,
    feeder_R)``, ``params`` a mapping with ``L1, L2, LT, Cf, kp, kr, omega_i,
    omega_0, kd, Vdc, Td``; ``count`` a whole number of inverters."""
    names = []

    def var(name):
        names.append(name)
        return name

    eqs = []                         # (E-dict, A-dict): sum E dx/dtau = sum A x
    class_terms = []
    for k, (p, count, Lf, Rf) in enumerate(classes):
        uk, ifk = var(f"u{k}"), var(f"if{k}")
        i2s = []
        Ad, Bd, Cd, Dd = _pade2_ss(p["Td"])
        kpwm = p["Vdc"] / 2
        for j in range(int(count)):
            t = f"{k}.{j}."
            i1, uc, i2, p1, p2 = (var(t + x) for x in ("i1", "uc", "i2", "p1", "p2"))
            z = [var(t + f"z{m}") for m in range(Ad.shape[0])]
            # w = kpwm (kp (-i2) + 2 kr wi p2 - kd (i1 - i2))
            w = {i2: -kpwm * p["kp"] + kpwm * p["kd"], p2: kpwm * 2 * p["kr"] * p["omega_i"],
                 i1: -kpwm * p["kd"]}
            v = {zm: Cd[0, m] for m, zm in enumerate(z)}
            for key, c in w.items():
                v[key] = v.get(key, 0.0) + Dd[0, 0] * c
            eqs.append(({i1: p["L1"] / TAU}, {**v, uc: v.get(uc, 0.0) - 1.0}))
            eqs.append(({uc: p["Cf"] / TAU}, {i1: 1.0, i2: -1.0}))
            eqs.append(({i2: (p["L2"] + p["LT"]) / TAU}, {uc: 1.0, uk: -1.0}))
            eqs.append(({p1: 1.0 / TAU}, {p2: 1.0}))
            eqs.append(({p2: 1.0 / TAU}, {p1: -p["omega_0"] ** 2, p2: -2 * p["omega_i"], i2: -1.0}))
            for m, zm in enumerate(z):
                a = {zn: Ad[m, n] for n, zn in enumerate(z)}
                for key, c in w.items():
                    a[key] = a.get(key, 0.0) + Bd[m, 0] * c
                eqs.append(({zm: 1.0 / TAU}, a))
            i2s.append(i2)
        eqs.append(({}, {ifk: -1.0, **{i2: 1.0 for i2 in i2s}}))          # KCL at the terminal
        class_terms.append((uk, ifk, Lf, Rf))
    ub, ig = var("ub"), var("ig")
    for uk, ifk, Lf, Rf in class_terms:                                 # feeders
        eqs.append(({ifk: Lf / TAU} if Lf else {}, {uk: 1.0, ub: -1.0, ifk: -Rf}))
    eqs.append(({}, {ig: -1.0, **{ifk: 1.0 for _, ifk, _, _ in class_terms}}))   # KCL at the bus
    eqs.append(({ig: grid_L / TAU}, {ub: 1.0, ig: -grid_R}))            # grid
    index = {n: i for i, n in enumerate(names)}
    if len(eqs) != len(names):
        raise RuntimeError(f"{len(eqs)} equations for {len(names)} unknowns")
    E = np.zeros((len(eqs), len(names)))
    A = np.zeros_like(E)
    for r, (e, a) in enumerate(eqs):
        for key, c in e.items():
            E[r, index[key]] += c
        for key, c in a.items():
            A[r, index[key]] += c
    alpha, beta = scipy.linalg.eig(A, E, right=False, homogeneous_eigvals=True)
    finite = np.abs(beta) > 1e-9 * np.abs(alpha)
    lam = alpha[finite] / beta[finite]
    lam = lam[np.abs(lam) < 1e4]                 # |s| < 1e8 rad/s: the rest is the pencil's infinity
    return lam / TAU


def params(inv) -> dict:
    """The fields this reference needs, read off an ``Inverter``-like object."""
    return {k: float(getattr(inv, k)) for k in
            ("L1", "L2", "LT", "Cf", "kp", "kr", "omega_i", "omega_0", "kd", "Vdc", "Td")}


def stable(classes, grid_L: float, grid_R: float = 0.0) -> bool:
    """All closed-loop poles strictly in the left half plane."""
    return bool(poles(classes, grid_L, grid_R).real.max() < 0)
