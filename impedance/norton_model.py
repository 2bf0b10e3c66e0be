"""The Norton model of one digitally controlled inverter (eqs. 1, 6-9) and the
grid impedance.

Every function takes an :class:`Inverter`, complex frequencies ``s`` [rad/s]
and a delay model name, and returns complex arrays of the shape of ``s``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .delay import check_delay_model, delay_arrays, delay_response
from .checks import check_array
from .parameters import Grid, Inverter, check_inverter
from .errors import PVHostingError

__all__ = ["Norton", "pr_controller", "norton", "current_gain", "output_admittance",
           "norton_admittance", "norton_gain", "grid_impedance", "characteristic",
           "characteristic_parts", "rhp_poles_alone", "norton_arrays", "NORTON_FIELDS"]


class Norton(NamedTuple):
    """Responses of one inverter at the frequencies it was evaluated at."""
    G: np.ndarray       #: closed-loop current gain i_s/i_s* on a stiff PCC, eq. 8 [-]
    Y_eq: np.ndarray    #: output admittance at the filter terminal, eq. 9 [S]
    H_pv: np.ndarray    #: Norton source gain i_pv/i_s* including LT, eq. 6 [-]
    Y_pv: np.ndarray    #: Norton admittance including LT, eq. 7 [S]


def _s(s) -> np.ndarray:
    s = check_array("s", s, "rad/s", "complex")
    if not np.all(np.isfinite(s)):
        raise PVHostingError("s must be finite complex frequencies [rad/s]")
    return s


def pr_controller(inv: Inverter, s) -> np.ndarray:
    """Proportional-resonant current controller ``Gc(s)``, eq. 1 [-]."""
    s = _s(s)
    return inv.kp + 2 * inv.kr * inv.omega_i * s / (s**2 + 2 * inv.omega_i * s + inv.omega_0**2)


#: The Inverter fields that eqs. 6-9 read (:func:`norton_arrays`).
NORTON_FIELDS = ("L1", "L2", "Cf", "kp", "kr", "omega_i", "omega_0", "kd", "Vdc", "Td", "LT")


def norton_arrays(p, s: np.ndarray, delay: str) -> Norton:
    """Eqs. 6-9 for parameters ``p`` broadcastable against ``s``, without checks
    (:func:`norton` is the checked entry for one inverter).

    ``p`` is an :class:`Inverter` or any object with the same attribute names
    whose values are floats or arrays (e.g. of shape ``(n_inv, 1)`` against
    ``s`` of shape ``(n_freq,)``). Written to keep the number of full-size
    complex operations small: quantities that depend only on ``s`` and on
    parameters common to all inverters are formed on the smaller shape, the
    exponential is evaluated once, and in-place updates avoid temporaries.
    """
    shape = np.broadcast_shapes(s.shape, *(getattr(getattr(p, name), "shape", ()) for name in NORTON_FIELDS))
    # Factors that do not involve the delay: formed on the shape of s (or of
    # the parameters that differ between inverters), never bigger than needed.
    kpwm = 0.5 * p.Vdc                                         # G_s = kpwm G_d
    s2 = s * s
    wr2 = 1.0 / (p.L2 * p.Cf)                                  # omega_r^2
    wres2 = (p.L1 + p.L2) / (p.L1 * p.L2 * p.Cf)               # omega_res^2
    Gc = p.kp + (2.0 * p.kr * p.omega_i) * s / (s2 + (2.0 * p.omega_i) * s + p.omega_0**2)  # eq. 1
    b = (kpwm * wr2) * Gc                                      # kpwm wr^2 Gc
    a = (kpwm * p.kd) * s2 + b                                 # kpwm (kd s^2 + wr^2 Gc)
    c = (kpwm * p.kd / p.L2) * s                               # kpwm kd s / L2
    q = (p.L1 / p.L2) * s2 + wr2                               # (L1/L2) s^2 + wr^2
    d = p.L1 * s * (s2 + wres2)                                # L1 s^3 + L1 wres^2 s
    # Full-size work: the delay once, then in-place updates.
    Gd = delay_arrays(s, p.Td, delay)                          # G_d, a fresh array
    if Gd.shape != shape:
        Gd = np.array(np.broadcast_to(Gd, shape), order="C")
    inv_den = Gd * a                                           # denominator of eqs. 8-9
    inv_den += d
    np.reciprocal(inv_den, out=inv_den)
    G = Gd * b                                                 # eq. 8
    G *= inv_den
    Y_eq = Gd                                                  # eq. 9, in G_d's memory
    Y_eq *= c
    Y_eq += q
    Y_eq *= inv_den
    H_pv = inv_den                                             # no longer needed: reuse
    if np.ndim(p.LT) == 0 and p.LT == 0.0:                     # eqs. 6, 7 with LT = 0
        np.copyto(H_pv, G)
        return Norton(G=G, Y_eq=Y_eq, H_pv=H_pv, Y_pv=Y_eq.copy())
    inv_series = Y_eq * (p.LT * s)                             # 1 / (Y_eq LT s + 1)
    inv_series += 1.0
    np.reciprocal(inv_series, out=inv_series)
    np.multiply(G, inv_series, out=H_pv)                       # eq. 6
    Y_pv = np.multiply(Y_eq, inv_series, out=inv_series)       # eq. 7
    return Norton(G=G, Y_eq=Y_eq, H_pv=H_pv, Y_pv=Y_pv)


def norton(inv: Inverter, s, delay: str = "exact") -> Norton:
    """Norton equivalent of one inverter, eqs. 6-9, in one evaluation.

    Parameters
    ----------
    inv : Inverter
        Inverter parameters.
    s : array_like of complex
        Laplace variable [rad/s].
    delay : str, default "exact"
        Delay model name, see :data:`impedance.delay.DELAY_MODELS`.

    Returns
    -------
    Norton
        ``G``, ``Y_eq``, ``H_pv``, ``Y_pv`` at ``s``, each of the shape of ``s``.
    """
    check_delay_model(delay)
    s = _s(s)
    if s.ndim == 0:
        return Norton(*(r[0] for r in norton_arrays(inv, s.reshape(1), delay)))
    return norton_arrays(inv, s, delay)


def current_gain(inv: Inverter, s, delay: str = "exact") -> np.ndarray:
    """Closed-loop current gain ``G(s)`` on a stiff terminal, eq. 8 [-]."""
    return norton(inv, s, delay).G


def output_admittance(inv: Inverter, s, delay: str = "exact") -> np.ndarray:
    """Output admittance ``Y_eq(s)`` at the LCL terminal, eq. 9 [S]."""
    return norton(inv, s, delay).Y_eq


def norton_admittance(inv: Inverter, s, delay: str = "exact") -> np.ndarray:
    """Norton admittance ``Y_pv(s)`` behind the transformer leakage ``LT``, eq. 7 [S]."""
    return norton(inv, s, delay).Y_pv


def norton_gain(inv: Inverter, s, delay: str = "exact") -> np.ndarray:
    """Norton source gain ``i_pv / i_s*`` behind ``LT``, eq. 6 [-]."""
    return norton(inv, s, delay).H_pv


def grid_impedance(grid: Grid, s) -> np.ndarray:
    """Grid impedance ``Z_g(s) = R + s L`` [Ohm]."""
    s = _s(s)
    return grid.R + s * grid.L


def characteristic(inv: Inverter, s, delay: str = "exact") -> np.ndarray:
    """Characteristic function of the inverter alone on a stiff bus (with ``LT``).

    Its zeros are the poles of ``Y_pv`` (and of ``G`` when ``LT = 0``): the
    denominator of eqs. 8-9 with ``L2 + LT`` in place of ``L2``, multiplied by
    the PR denominator ``r(s) = s^2 + 2 omega_i s + omega_0^2`` so that it has
    no poles, and divided by ``L1 (L2 + LT) Cf`` so that it is monic in
    ``s^5``. With ``delay="exact"`` it is a retarded quasi-polynomial.

    Returns
    -------
    ndarray of complex
        ``s^5 + ... `` at ``s`` [rad^5/s^5].
    """
    P0, P1 = characteristic_parts(inv, s)
    return P0 + delay_response(s, inv.Td, delay) * P1


def characteristic_parts(inv: Inverter, s) -> tuple[np.ndarray, np.ndarray]:
    """Delay-free and delayed parts of :func:`characteristic`.

    ``characteristic(inv, s, delay) = P0(s) + D(s) P1(s)`` with ``D`` the delay
    model's response; ``P0`` is monic of degree 5, ``P1`` of degree 4, so that
    a root on the imaginary axis needs ``|P0(j w)| = |P1(j w)|`` (used to find
    delay limits directly).

    Returns
    -------
    P0, P1 : ndarray of complex
    """
    s = _s(s)
    L2 = inv.L2 + inv.LT
    lead = inv.L1 * L2 * inv.Cf
    r = s**2 + 2 * inv.omega_i * s + inv.omega_0**2
    ctrl = inv.kd * L2 * inv.Cf * s**2 * r + inv.kp * r + 2 * inv.kr * inv.omega_i * s
    P0 = (inv.L1 * L2 * inv.Cf * s**3 + (inv.L1 + L2) * s) * r / lead
    P1 = inv.kpwm * ctrl / lead
    return P0, P1


def rhp_poles_alone(inv: Inverter, delay: str = "exact", max_points: int = 2_000_000) -> int | None:
    """Right-half-plane poles of ``Y_pv`` (eq. 7): the inverter alone on a stiff bus.

    The poles of ``Y_pv`` are the zeros of :func:`characteristic` ``Q``, which
    tends to ``s^5`` for every delay model (``P1`` has degree 4). With no zero
    on the imaginary axis, ``arg Q(j w)`` grows by ``(5 - 2 Z) pi / 2`` as
    ``w`` goes from 0 to infinity (Mikhailov; a Pade model's denominator,
    Hurwitz, cancels its own degree): ``Z`` is the count. The phase is
    followed on a grid refined until no step exceeds 0.3 rad; the grid ends
    where ``|P1 / P0| < 1e-3``, beyond which the phase of ``Q`` stays within
    1e-3 rad of that of ``P0``, and the last turn to ``(j w)^5`` is read
    directly.

    Parameters
    ----------
    inv : Inverter
    delay : str, default "exact"
        Delay model (:data:`impedance.delay.DELAY_MODELS`).
    max_points : int, default 2,000,000
        Most grid points the refinement may use.

    Returns
    -------
    int or None
        The count; ``None`` when it cannot be told (a zero on or within
        round-off of the imaginary axis, or a count that is not near a whole
        number).
    """
    check_inverter(inv, "inv")
    check_delay_model(delay)

    def Q(w):
        return characteristic(inv, 1j * w, delay)

    L2 = inv.L2 + inv.LT
    w_res = np.sqrt((inv.L1 + L2) / (inv.L1 * L2 * inv.Cf))
    probe = np.geomspace(1.0, 1e13, 261)
    P0, P1 = characteristic_parts(inv, 1j * probe)
    loud = np.flatnonzero(np.abs(P1) >= 1e-3 * np.abs(P0))
    w_loud = probe[loud[-1] + 1] if loud.size else 1.0     # beyond: |P1 / P0| < 1e-3
    w_top = max(w_loud, 1e3 * w_res, 1e3 * inv.omega_0)
    w_low = 1e-3 * min(inv.omega_i, inv.omega_0, w_res)
    w = np.concatenate([[0.0], np.geomspace(w_low, w_top, 4000)])
    if inv.Td > 0 and delay == "exact":          # the delay turns 0.3 rad a step where it counts
        w_turn = probe[np.flatnonzero(np.abs(P1) >= 0.3 * np.abs(P0))[-1:] + 1]
        if w_turn.size and w_turn[0] / (0.3 / inv.Td) < max_points:
            w = np.union1d(w, np.arange(0.0, w_turn[0], 0.3 / inv.Td))
    q = Q(w)
    while True:
        step = np.angle(q[1:] / q[:-1])
        bad = np.flatnonzero(np.abs(step) > 0.3)
        if bad.size == 0:
            break
        if w.size + bad.size > max_points:
            return None
        mid = np.where(w[bad] > 0, np.sqrt(w[bad] * w[bad + 1]), 0.5 * w[bad + 1])
        w = np.insert(w, bad + 1, mid)
        q = np.insert(q, bad + 1, Q(mid))
    P0, P1 = characteristic_parts(inv, 1j * w)
    if np.min(np.abs(q) / (np.abs(P0) + np.abs(P1))) < 1e-9:
        return None                                 # a zero on (or at round-off from) the axis
    total = step.sum() + np.angle((1j * w[-1]) ** 5 / q[-1])
    raw = (5 - 2 * total / np.pi) / 2
    z = int(np.rint(raw))
    return z if abs(raw - z) < 0.05 and z >= 0 else None
