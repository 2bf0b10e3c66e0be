"""Independent reference models of one inverter for the tests (not collected).

Nothing here uses eqs. 6-9 or ``impedance``'s algebra: the circuit of Fig. 2
is written as it is described (element equations plus the controller and
delay relations) and solved numerically.

* :func:`circuit_current` -- the frequency-domain linear equations of the LCL
  filter, the transformer leakage, the PR controller and the delay, solved
  with :func:`numpy.linalg.solve` at every ``s``.
* :func:`closed_loop_poles` -- a state-space model of the inverter alone on a
  stiff bus (plant, PR controller, Pade delay realised by
  :func:`scipy.signal.tf2ss` from :func:`scipy.interpolate.pade`) and its
  eigenvalues.
* :func:`pade_reference` -- the Pade approximant of ``exp(-x)`` from Taylor
  coefficients by :func:`scipy.interpolate.pade`.
"""

from __future__ import annotations

from math import factorial

import numpy as np
import scipy.interpolate
import scipy.signal

#: Time scale of the scaled state-space model, ``s = p / TAU`` [s].
TAU = 1e-4


def pade_reference(order: int):
    """``(num, den)`` poly1d in ``x`` with ``exp(-x) ~ num(x)/den(x)``, ``den(0) = 1``."""
    taylor = [(-1.0) ** k / factorial(k) for k in range(2 * order + 1)]
    return scipy.interpolate.pade(taylor, order)


def delay_reference(s, Td: float, delay: str) -> np.ndarray:
    """``exp(-s Td)`` or its Pade approximant, from :func:`pade_reference`."""
    x = np.asarray(s, dtype=complex) * Td
    if delay == "exact":
        return np.exp(-x)
    num, den = pade_reference(int(delay.removeprefix("pade")))
    return num(x) / den(x)


# unknowns of the circuit equations
_I1, _UC, _I2, _UT, _V, _YR = range(6)


def circuit_current(inv, s, delay: str, i_ref: float, u: float, terminal: bool) -> np.ndarray:
    """Grid-side current ``i2`` of the circuit at each ``s``.

    Unknowns ``i1, uc, i2, uT, v, yr`` (``uT`` the filter terminal voltage,
    ``v`` the inverter voltage, ``yr`` the resonant part of the PR output):

    ====  ======================================================================
    0     ``L1 s i1 = v - uc``                         (inverter-side inductor)
    1     ``Cf s uc = i1 - i2``                        (capacitor)
    2     ``L2 s i2 = uc - uT``                        (grid-side inductor)
    3     ``uT = u`` if ``terminal`` else ``LT s i2 = uT - u``  (leakage to bus)
    4     ``v = kpwm D (kp e + yr - kd (i1 - i2))``, ``e = i_ref - i2``
    5     ``(s^2 + 2 wi s + w0^2) yr = 2 kr wi s e``   (resonant part of eq. 1)
    ====  ======================================================================

    With ``terminal=True`` the voltage ``u`` is applied at the filter terminal
    (``i2 = G i_ref - Y_eq u``); otherwise at the bus behind ``LT``
    (``i2 = H_pv i_ref - Y_pv u``).
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    D = delay_reference(s, inv.Td, delay)
    kpwm = inv.Vdc / 2
    n = s.size
    M = np.zeros((n, 6, 6), dtype=complex)
    b = np.zeros((n, 6), dtype=complex)
    M[:, 0, _I1] = inv.L1 * s
    M[:, 0, _V] = -1
    M[:, 0, _UC] = 1
    M[:, 1, _UC] = inv.Cf * s
    M[:, 1, _I1] = -1
    M[:, 1, _I2] = 1
    M[:, 2, _I2] = inv.L2 * s
    M[:, 2, _UC] = -1
    M[:, 2, _UT] = 1
    if terminal:
        M[:, 3, _UT] = 1
        b[:, 3] = u
    else:
        M[:, 3, _I2] = inv.LT * s
        M[:, 3, _UT] = -1
        b[:, 3] = -u
    g = kpwm * D
    M[:, 4, _V] = 1
    M[:, 4, _I2] = g * inv.kp - g * inv.kd
    M[:, 4, _YR] = -g
    M[:, 4, _I1] = g * inv.kd
    b[:, 4] = g * inv.kp * i_ref
    M[:, 5, _YR] = s**2 + 2 * inv.omega_i * s + inv.omega_0**2
    M[:, 5, _I2] = 2 * inv.kr * inv.omega_i * s
    b[:, 5] = 2 * inv.kr * inv.omega_i * s * i_ref
    # equilibrate rows (a scaling of each equation, no algebra)
    scale = np.max(np.abs(M), axis=2)
    x = np.linalg.solve(M / scale[..., None], (b / scale)[..., None])[..., 0]
    return x[:, _I2]


def closed_loop_matrix(inv, delay: str) -> np.ndarray:
    """State matrix of the inverter alone on a stiff bus, time scaled by ``TAU``.

    States ``i1, uc, i2`` (plant, ``L2 + LT`` between ``uc`` and the stiff
    bus), ``z1, z2`` (controllable realisation of the resonant term
    ``2 kr wi s / (s^2 + 2 wi s + w0^2)``) and the delay states (Pade model
    realised by :func:`scipy.signal.tf2ss`; none for ``Td = 0``). The
    eigenvalues ``p`` of the returned matrix are the poles ``s = p / TAU``.
    """
    L2 = inv.L2 + inv.LT
    kpwm = inv.Vdc / 2
    # controller output u_c = K x with e = -i2 (i_ref = 0)
    K = np.array([-inv.kd, 0.0, -inv.kp + inv.kd, 0.0, 2 * inv.kr * inv.omega_i])
    A = np.zeros((5, 5))
    A[1, 0], A[1, 2] = 1 / inv.Cf, -1 / inv.Cf              # Cf duc/dt = i1 - i2
    A[2, 1] = 1 / L2                                        # (L2+LT) di2/dt = uc
    A[0, 1] = -1 / inv.L1                                   # L1 di1/dt = v - uc
    A[3, 4] = 1.0                                           # z1' = z2
    A[4, 3], A[4, 4], A[4, 2] = -inv.omega_0**2, -2 * inv.omega_i, -1.0  # z2' = ... + e
    A *= TAU
    if inv.Td == 0:
        A[0, :] += TAU * kpwm / inv.L1 * K
        return A
    # delay in the scaled variable p = s TAU: x = s Td = p Td / TAU
    num, den = pade_reference(int(delay.removeprefix("pade")))
    r = inv.Td / TAU
    m = den.order
    num_p = num.coeffs * r ** np.arange(m, -1, -1)          # highest power first
    den_p = den.coeffs * r ** np.arange(m, -1, -1)
    Ad, Bd, Cd, Dd = scipy.signal.tf2ss(num_p, den_p)
    n = 5 + m
    Af = np.zeros((n, n))
    Af[:5, :5] = A
    Af[5:, 5:] = Ad
    Af[5:, :5] = Bd @ K[None, :]                            # delay input u_c
    # v = kpwm (Cd w + Dd u_c) drives L1 di1/dt
    Af[0, 5:] += TAU * kpwm / inv.L1 * Cd[0]
    Af[0, :5] += TAU * kpwm / inv.L1 * Dd[0, 0] * K
    return Af


def closed_loop_poles(inv, delay: str) -> np.ndarray:
    """Poles [rad/s] of the inverter alone on a stiff bus (Pade delay model)."""
    return np.linalg.eigvals(closed_loop_matrix(inv, delay)) / TAU
