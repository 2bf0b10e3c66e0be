"""The Norton model of one digitally controlled inverter (eqs. 1, 6-9) and the
grid impedance.

Every function takes an :class:`Inverter`, complex frequencies ``s`` [rad/s]
and a delay model name, and returns complex arrays of the shape of ``s``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .delay import delay_response
from .parameters import Grid, Inverter

__all__ = ["Norton", "pr_controller", "norton", "current_gain", "output_admittance",
           "norton_admittance", "norton_gain", "grid_impedance", "characteristic",
           "characteristic_parts"]


class Norton(NamedTuple):
    """Responses of one inverter at the frequencies it was evaluated at."""
    G: np.ndarray       #: closed-loop current gain i_s/i_s* on a stiff PCC, eq. 8 [-]
    Y_eq: np.ndarray    #: output admittance at the filter terminal, eq. 9 [S]
    H_pv: np.ndarray    #: Norton source gain i_pv/i_s* including LT, eq. 6 [-]
    Y_pv: np.ndarray    #: Norton admittance including LT, eq. 7 [S]


def _s(s) -> np.ndarray:
    s = np.asarray(s, dtype=complex)
    if not np.all(np.isfinite(s)):
        raise ValueError("s must be finite complex frequencies [rad/s]")
    return s


def pr_controller(inv: Inverter, s) -> np.ndarray:
    """Proportional-resonant current controller ``Gc(s)``, eq. 1 [-]."""
    s = _s(s)
    return inv.kp + 2 * inv.kr * inv.omega_i * s / (s**2 + 2 * inv.omega_i * s + inv.omega_0**2)


def norton(inv: Inverter, s, delay: str = "exact") -> Norton:
    """Norton equivalent of one inverter, eqs. 6-9, in one evaluation.

    Parameters
    ----------
    inv : Inverter
        Inverter parameters.
    s : array_like of complex
        Laplace variable [rad/s].
    delay : str, default "exact"
        Delay model name, see :data:`impedance.DELAY_MODELS`.

    Returns
    -------
    Norton
        ``G``, ``Y_eq``, ``H_pv``, ``Y_pv`` at ``s``.
    """
    s = _s(s)
    Gs = inv.kpwm * delay_response(s, inv.Td, delay)          # G_s = kpwm G_d
    Gc = pr_controller(inv, s)
    wr2 = 1.0 / (inv.L2 * inv.Cf)                             # omega_r^2
    wres2 = (inv.L1 + inv.L2) / (inv.L1 * inv.L2 * inv.Cf)    # omega_res^2
    den = inv.L1 * s**3 + inv.kd * Gs * s**2 + inv.L1 * wres2 * s + Gs * Gc * wr2  # eqs. 8-9
    G = Gs * wr2 * Gc / den                                   # eq. 8
    Y_eq = ((inv.L1 / inv.L2) * s**2 + (inv.kd * Gs / inv.L2) * s + wr2) / den     # eq. 9
    series = Y_eq * inv.LT * s + 1.0
    return Norton(G=G, Y_eq=Y_eq, H_pv=G / series, Y_pv=Y_eq / series)   # eqs. 6, 7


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
