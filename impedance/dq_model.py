"""The inverter with its PLL as a 2 x 2 dq admittance.

Frame and signs: real-frame dq vectors ``[d, q]`` of a frame rotating at
``w1 = 2 pi f1`` (:mod:`impedance.ports`); a class's own frame has its d-axis
on its port voltage (amplitude ``U``, :class:`impedance.powerflow.ClassPoint`);
``i`` is the current of one inverter out of its port, ``v`` the port
voltage; the admittance is ``Y = -di/dv`` (the Norton sign of eq. 7).

Derivation, step by step
------------------------
1. The paper's current loop (eqs. 1-9) is linear and symmetric in the
   stationary frame: ``i = H_pv(s) i* - Y_pv(s) v`` for space vectors. A
   rotating frame sees it at ``s + j w1`` (``x_dq = x_ab e^{-j w1 t}``), so
   in real dq form ``i = H0(s) i*_dq - Y0(s) v`` with ``H0``, ``Y0`` the
   frame-symmetric matrices of :func:`impedance.ports.siso_to_dq`
   (``[[A, -B], [B, A]]``-type, the same in every frame of this speed).
2. Steady state at ``s = j w1`` (phasors): ``I0 = H_pv(j w1) I* - Y_pv(j w1) U``;
   the reference that holds the set-point current ``I0`` is
   ``I* = (I0 + Y_pv(j w1) U) / H_pv(j w1)`` (``I* = I0`` within the PR's
   finite resonant gain).
3. The PLL (:mod:`impedance.pll`): ``dtheta = G_pll(s) v_q / U`` (Wen,
   Boroyevich, Burgos, Mattavelli, Shen, IEEE TPEL 31(1) 2016, eqs. 10-13,
   with the normalised PI).
4. Where the PLL acts. The paper's PR controller and the capacitor-current
   damping act in the stationary frame on measured quantities; only the
   reference is formed in the PLL frame and rotated to the stationary frame by
   the PLL angle: ``i*_ab = e^{j theta_pll} I*``. In the grid frame this is
   ``e^{j dtheta} I* ~ I* + j I* dtheta``:
   ``di*_d = -Im(I*) dtheta``, ``di*_q = Re(I*) dtheta``. (A controller
   implemented in the PLL frame would also rotate the measured current,
   ``-j I0 dtheta``, which enters with the opposite sign and cancels this up
   to ``j(I* - I0)``, and its output voltage, ``+j V0 dtheta``: Wen et al.'s
   matrices ``G_pll^i`` and ``G_pll^d``. Those terms do not exist here.)
5. Hence ``i = -Y0 v + H0 r G_pll(s) v_q / U`` with ``r = [-Im I*, Re I*]``:

       Y(s) = Y0(s) - (H0(s) r) [0, G_pll(s) / U],

   only the q column changes. At low frequency ``H0 -> I``, ``G_pll -> 1``:
   ``Y_qq -> Y0_qq - Re(I*) / U = Y0_qq - P / (1.5 U^2)``, the negative
   conductance of a grid-following inverter below its PLL bandwidth; the d
   column is the paper's (no dc-link loop).
6. To the common (bus) frame, where the class's port voltage has the angle
   ``phi``: ``Y_bus = T(phi) Y T(phi)^T`` with ``T`` the rotation (``Y0`` and
   ``H0`` commute with ``T``: only the PLL and dc-link terms turn).
7. The dc-link loop (:class:`impedance.DCLink`, optional). Power balance of
   the capacitor: ``C Vdc dVdc/dt = P_pv - P_b``, ``P_b = 1.5 v_b^T i1`` the power
   the bridge delivers (bridge voltage ``v_b``, bridge current ``i1``; lossless
   switching). It is not the port's ``1.5 v^T i``: the two differ by the rate of
   the energy the filter stores, ``P_b = 1.5 v^T i + dW/dt``, ``W = 0.75 (L1 |i1|^2
   + Cf |uc|^2 + (L2 + LT) |i|^2)``, zero in steady state only (the paper's filter
   at 500 kW, a dc loop of 13 Hz: up to 3 % of ``|Y|`` between 1 and 300 Hz).
   Linearized, ``C V0 s dVdc = dP_pv - dP_b`` with ``dP_b = 1.5 (V_b0^T di1 +
   I1_0^T dv_b)``, the filter's steady phasors ``Uc0 = U + j w1 (L2 + LT) I0``,
   ``I1_0 = I0 + j w1 Cf Uc0``, ``V_b0 = Uc0 + j w1 L1 I1_0``
   (:func:`filter_steady_state`) and, by the filter's own equations in the
   rotating frame (``Z_L = L (s I + w1 J)``, ``Y_C = C (s I + w1 J)``), ``uc = v +
   Z_L2' i``, ``i1 = i + Y_Cf uc``, ``v_b = uc + Z_L1 i1`` (``L2' = L2 + LT``), so
   in the port's quantities

       dP_b = 1.5 (a^T i + b^T v),   M = I + Y_Cf Z_L2',
       a^T = V_b0^T M + I1_0^T (Z_L2' + Z_L1 M),   b^T = V_b0^T Y_Cf + I1_0^T (I + Z_L1 Y_Cf)

   (:func:`bridge_power_rows`; at ``s = 0`` the port's rows ``a = [U, 0]``,
   ``b = I0``). ``dP_pv = c dVdc`` (``c = 0``: constant
   power; ``c = P / V0``: constant current). The PI adds to the d-axis
   reference in the PLL frame ``di*_d,pll = K(s) dVdc``, ``K = kp + ki/s`` (error
   ``Vdc - Vdc_ref``: more dc voltage, more ac current); the modulator
   divides by the measured ``Vdc``, so ``kpwm`` stays fixed. The controller
   knows no other frame: in the class frame that reference lies along the
   PLL's steady d-axis ``u = [cos phi_pll, sin phi_pll]``, ``di* = u K dVdc``
   (``phi_pll = 0`` with the PLL on the port or without a PLL, ``phi_pll =
   phi_t``, the angle of the terminal voltage, with the PLL at the terminal,
   step 9; the PLL's own deviation turns ``u K dVdc`` only in second order,
   the steady PI output being zero). With
   ``D = C V0 s - c`` and ``q = s D / (1.5 (kp s + ki))``, eliminating
   ``dVdc`` (``i = -Y_pll v - h_d lambda`` with ``h_d = H0 u``,
   ``lambda = (a^T i + b^T v) / q = -K dVdc``):

       Y = Y_pll + h_d (b^T - a^T Y_pll) / (q + a^T h_d),

   finite at ``s = 0``. Below the dc-loop bandwidth ``q -> 0`` and
   ``a^T di = -b^T v``, at ``s -> 0`` ``U di_d = -I0^T v``: the inverter holds its
   ac power, a constant-power source, ``Y_dd -> P / (1.5 U^2)`` (module :mod:`impedance.pll`).
   In this Norton sign (``i`` out of the port) that is positive for an
   inverter feeding power: its current falls as the voltage rises, the
   "negative incremental resistance" of the constant-power literature in the
   source convention (``dv/di_out = -1.5 U^2 / P``); for a rectifier
   (``P < 0``) ``Y_dd`` itself is negative. Without the loop ``Y_dd -> Y0_dd``,
   the current source's near-zero conductance.

8. PCC-voltage feed-forward (:class:`impedance.pll.FeedForward`, optional).
   The measured port voltage ``v`` (the PCC, the voltage the PLL measures;
   with ``LT = 0`` also the filter terminal) is added to the modulator command
   in the stationary frame, ``m += g H_ff(s) v / kpwm``, so the bridge
   voltage of Fig. 2 gets ``+ F(s) v`` with ``F = g G_d(s) H_ff(s)``
   (``H_ff = 1`` or ``1 / (1 + s / wc)``). The circuit is linear: by
   superposition the extra bridge voltage adds ``X_pv(s) F(s) v`` to ``i``,
   where ``X_pv`` is the current per unit bridge voltage of the closed
   current loop on a stiff port. From the denominator of eqs. 8-9,
   ``den = G_d kpwm (kd s^2 + wr^2 G_c) + L1 s (s^2 + wres^2)``, on the
   filter terminal ``X = wr^2 / den`` (the bare LCL's ``1 / (L1 L2 Cf s^3 +
   (L1 + L2) s)`` closed by the loop; ``G = X kpwm G_d G_c`` is eq. 8);
   behind ``LT`` (eqs. 6-7, the terminal voltage ``v + LT s i``)
   ``X_pv = X / (1 + Y_eq LT s)``. Hence

       H_pv unchanged,    Y_pv,ff(s) = Y_pv(s) - g G_d(s) H_ff(s) X_pv(s),

   with ``LT = 0``: ``Y_eq,ff = (q + G_d c - g G_d H_ff wr^2) / den``
   (``q = (L1/L2) s^2 + wr^2``, ``c = kpwm kd s / L2``). With ``g = 1``,
   no delay and no filter the ``wr^2`` of ``q`` cancels: ``Y -> (L1/L2 s^2 +
   c) / den``, which vanishes like ``s`` where ``den`` is dominated by
   ``kpwm wr^2 G_c`` -- the feed-forward removes the grid voltage from the
   loop. With a delay the cancellation is only ``1 - G_d H_ff``, small at
   low frequency but a phase-shifted copy of the voltage where ``w Td`` is
   not small: the standard result that full grid-voltage feed-forward
   reshapes the output admittance of an LCL-filtered inverter, and that the
   delay makes the reshaped admittance non-passive in a band (X. Wang,
   X. Ruan, S. Liu, C. K. Tse, "Full feedforward of grid voltage for
   grid-connected inverter with LCL filter to suppress current distortion
   due to grid voltage harmonics", IEEE TPEL 25(12) 2010; D. Yang, X. Ruan,
   H. Wu, "Impedance shaping of the grid-connected inverter with LCL filter
   to improve its adaptability to the weak grid condition", IEEE TPEL
   29(11) 2014). In the
   rotating frame it is one more frame-symmetric term of step 1 (``Y0``
   built from ``Y_pv,ff``), which also enters ``I*`` (step 2); the PLL and
   dc-link terms (steps 5, 7) are unchanged, since the feed-forward uses the
   measured ``v`` in the stationary frame, not the PLL angle, and the
   modulator's ``Vdc`` compensation keeps ``kpwm`` fixed. The state-space
   model adds, per axis, ``g y_ff`` to the command before the delay, with
   ``y_ff = v`` or the filter's state ``y' = wc (v - y) -+ w1 y`` (rotating
   frame); the simulation adds ``g y_ff`` (stationary frame) likewise.

9. Where the PLL measures (:class:`impedance.PLL` ``measure``). Steps 3-5
   take the port (bus) voltage ``v``. A PLL at the inverter's own terminal,
   between ``L2`` and ``LT``, sees ``v_t = v + Z_LT i`` (``Z_LT = LT (s I + w1 J)``;
   ``V_t = U + j w1 LT I0`` in steady state, angle ``phi_t``), so
   ``dtheta = G_pll c^T v_t`` with ``c = [-sin phi_t, cos phi_t] / |V_t|`` and
   ``i = -Y0 v + h dtheta`` (``h = H0 r``) becomes ``(I - h w^T) i = -(Y0 - h c^T) v``,
   ``w^T = G_pll c^T Z_LT``:

       Y = (I - h w^T)^-1 (Y0 - h G_pll c^T),   (I - h w^T)^-1 = I + h w^T / (1 - w^T h),

   and the dc-link loop's ``h_d = H0 u`` (step 7, ``u = V_t / |V_t|`` here) goes through
   the same inverse: ``h_d = (I - h w^T)^-1 H0 u``. In the
   state space ``v_t = (L2 v + LT uc) / (L2 + LT)`` per axis (the inductive
   divider, ``uc`` the capacitor voltage). ``"terminal"`` is the default,
   what a real inverter measures; ``"bus"``, the model of earlier results, is
   optimistic for fast PLLs (8 MVA grid, ``Td = 75 us``, ``LT = 20.9 uH``,
   PLL 100 Hz: critical counts 1.891 on the bus side, 1.438 at the terminal).

The state-space model (:func:`pll_statespace`) is the second derivation: the
circuit's states of :func:`impedance.statespace.inverter_statespace` in the rotating
frame (``dx/dt = (A - j w1) x + ...`` in real form) plus two PLL states
(the PI integrator and the angle), with a Pade delay.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .delay import check_delay_model, delay_arrays
from .gfm_model import gfm_port, gfm_responses, gfm_statespace
from .norton_model import Norton, norton, pr_controller
from .powerflow import U_GRID_RMS, ClassPoint, OperatingPoint
from .parameters import Grid, Inverter, check_inverter, check_rl_grid, lcl_resonance
from .ports import BLOCK, DQClassPort, InverterPort, dq_from_parts
from .statespace import (I1, I2, UC, DQStateSpace, class_block, pade_realization,
                         rational_delay_order)
from .errors import PVHostingError

__all__ = ["dq_admittance", "dq_response", "dq_responses", "dq_port", "PLLPort", "pll_statespace",
           "DQStateSpace", "dq_population_poles", "rotation", "bridge_current_gain",
           "feedforward_norton", "feedforward_admittance", "filter_steady_state",
           "bridge_power_rows"]

TWO_PI = 2 * np.pi


def rotation(phi: float) -> np.ndarray:
    """``T(phi) = [[cos, -sin], [sin, cos]]``: a dq vector turned by ``phi`` [rad]."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


def _point(inv: Inverter, point, index: int = 0) -> ClassPoint:
    if point is None:
        return ClassPoint(U=math.sqrt(2) * U_GRID_RMS, current=0j, angle=0.0,
                          f1=inv.omega_0 / TWO_PI)
    if isinstance(point, OperatingPoint):
        return point[index]
    if isinstance(point, ClassPoint):
        return point
    raise PVHostingError(f"operating_point must be an OperatingPoint, a ClassPoint or None, "
                     f"got {type(point).__name__}")


def dc_operating_voltage(inv: Inverter) -> float:
    """Steady dc-link voltage ``V0`` [V]: ``Vdc_ref``, or the inverter's ``Vdc``."""
    dc = inv.dc_link
    return inv.Vdc if dc is None or dc.Vdc_ref is None else dc.Vdc_ref


def _dc_source_slope(inv: Inverter, point: ClassPoint) -> float:
    """``dP_pv/dVdc`` [W/V]: 0 for a constant-power array, ``P / V0`` for constant current."""
    return 0.0 if inv.dc_link.source == "power" else point.power.real / dc_operating_voltage(inv)


def bridge_current_gain(inv: Inverter, s, delay: str = "exact") -> np.ndarray:
    """``X_pv(s)``: port current per unit of a voltage added at the bridge, with the
    current loop closed and the port short-circuited [S] (module docstring, step 8)."""
    check_delay_model(delay)
    s = np.asarray(s, dtype=complex)
    Gd = delay_arrays(s, inv.Td, delay)
    wr2 = 1.0 / (inv.L2 * inv.Cf)
    wres2 = (inv.L1 + inv.L2) / (inv.L1 * inv.L2 * inv.Cf)
    den = Gd * inv.kpwm * (inv.kd * s * s + wr2 * pr_controller(inv, s)) \
        + inv.L1 * s * (s * s + wres2)
    X = wr2 / den
    if inv.LT == 0:
        return X
    return X / (1.0 + norton(inv, s, delay).Y_eq * inv.LT * s)


def feedforward_norton(inv: Inverter, s, delay: str = "exact") -> Norton:
    """Eqs. 6-9 with the PCC-voltage feed-forward of ``inv`` (module docstring,
    step 8): ``Y_pv - g G_d H_ff X_pv``; ``G``, ``Y_eq`` (without the
    feed-forward) and ``H_pv`` as eqs. 6-9. Without ``inv.feedforward``: eqs. 6-9."""
    nt = norton(inv, s, delay)
    ff = inv.feedforward
    if ff is None or ff.gain == 0:
        return nt
    s = np.asarray(s, dtype=complex)
    F = delay_arrays(s, inv.Td, delay) * ff.response(s)
    return nt._replace(Y_pv=nt.Y_pv - F * bridge_current_gain(inv, s, delay))


def feedforward_admittance(inv: Inverter, s, delay: str = "exact") -> np.ndarray:
    """Stationary-frame (siso) Norton admittance with the feed-forward at ``s``
    [rad/s], ``Y_pv,ff`` [S] (module docstring, step 8)."""
    return feedforward_norton(inv, s, delay).Y_pv


def reference_current(inv: Inverter, point: ClassPoint, delay: str = "exact") -> complex:
    """``I* = (I0 + Y_pv(j w1) U) / H_pv(j w1)`` [A] (module docstring, step 2)."""
    return _reference(_fundamental_norton(inv, point.f1, delay), point)


@functools.lru_cache(maxsize=256)
def _fundamental_norton(inv: Inverter, f1: float, delay: str) -> Norton:
    """:func:`feedforward_norton` at ``j 2 pi f1`` alone (read-only arrays), kept per
    class: the reference of every operating point of the class reads it."""
    nt = feedforward_norton(inv, np.array([1j * TWO_PI * f1]), delay)
    for arr in nt:
        arr.setflags(write=False)
    return nt


def _reference(nt1: Norton, point: ClassPoint) -> complex:
    """:func:`reference_current` from the Norton model ``nt1`` at ``j w1`` alone."""
    return complex((point.current + nt1.Y_pv[0] * point.U) / nt1.H_pv[0])


def dq_response(inv: Inverter, s, point=None, delay: str = "exact", index: int = 0) -> np.ndarray:
    """dq admittance (module docstring) at complex ``s`` [rad/s]: shape ``s.shape + (2, 2)`` [S]."""
    check_inverter(inv)
    check_delay_model(delay)
    return dq_responses(inv, s, [_point(inv, point, index)], delay)[0]


def dq_responses(inv: Inverter, s, points, delay: str = "exact") -> np.ndarray:
    """:func:`dq_response` of one class at many operating points at once (one
    evaluation of the current loop, shared): shape ``(len(points),) + s.shape + (2, 2)``
    [S]. ``points``: ClassPoints of one fundamental frequency."""
    check_inverter(inv)
    check_delay_model(delay)
    pts = list(points)
    if not pts or any(not isinstance(p, ClassPoint) for p in pts):
        raise PVHostingError("points must be a non-empty sequence of ClassPoint")
    f1 = pts[0].f1
    if any(p.f1 != f1 for p in pts):
        raise PVHostingError("points must share one fundamental frequency f1")
    if inv.gfm is not None:                                         # grid-forming control
        return gfm_responses(inv, s, pts, delay)
    s = np.asarray(s, dtype=complex)
    w1 = TWO_PI * f1
    both = feedforward_norton(inv, np.stack([s + 1j * w1, s - 1j * w1]), delay)
    Y0 = dq_from_parts(both.Y_pv[0], both.Y_pv[1], s.shape)     # siso_to_dq, one evaluation
    if inv.pll is None and inv.dc_link is None:
        return np.broadcast_to(Y0, (len(pts),) + Y0.shape).copy()
    hp, hm = both.H_pv[0], both.H_pv[1]
    Ha, Hb = 0.5 * (hp + hm), 0.5j * (hp - hm)                      # H0 = [[Ha, Hb], [-Hb, Ha]]
    if inv.pll is not None:
        nt1 = _fundamental_norton(inv, f1, delay)                   # step 2, shared
        G = inv.pll.response(s)
    K = len(pts)
    Y = np.broadcast_to(Y0, (K,) + Y0.shape).copy()                 # (K, ..., 2, 2)
    hd = None
    if inv.pll is not None:             # every point at once, a block of frequencies at a time
        Istar = np.array([_reference(nt1, pt) for pt in pts])
        rd, rq = -Istar.imag[:, None], Istar.real[:, None]
        U = np.array([pt.U for pt in pts])[:, None]
        terminal = inv.pll.measure == "terminal" and inv.LT > 0
        flat = Y.reshape(K, -1, 2, 2)                                # views, one frequency axis
        sf, Gf, Haf, Hbf = (x.reshape(-1) for x in (s, G, Ha, Hb))
        if terminal and inv.dc_link is not None:
            hd = np.empty((K, sf.size, 2), dtype=complex)
        step = max(1, BLOCK // K)
        for lo in range(0, sf.size, step):
            f = slice(lo, lo + step)
            h = np.stack([Haf[f] * rd + Hbf[f] * rq, -Hbf[f] * rd + Haf[f] * rq], axis=-1)  # H0 r
            if terminal:
                _, hdf = _terminal_pll(inv, pts, sf[f], flat[:, f], h, Gf[f], Haf[f], Hbf[f])
                if hd is not None:
                    hd[:, f] = hdf
            else:
                flat[:, f, :, 1] -= h * (Gf[f][None] / U)[..., None]
        if hd is not None:
            hd = hd.reshape((K,) + s.shape + (2,))
    if inv.dc_link is not None:
        for k, pt in enumerate(pts):
            Y[k] = _dc_link_term(inv, pt, s, Y[k], Ha, Hb, None if hd is None else hd[k])
    angles = np.array([pt.angle for pt in pts])
    if np.any(angles != 0):                                         # step 6 (Y0 commutes)
        T = np.stack([rotation(a) for a in angles])                 # (K, 2, 2)
        T = T.reshape((K,) + (1,) * s.ndim + (2, 2))
        Y = T @ Y @ np.swapaxes(T, -1, -2)
    return Y


def _terminal_pll(inv, pts, s, Y0, h, G, Ha, Hb):
    """The PLL measuring the terminal ``v_t = v + Z_LT i`` (module docstring, step 9),
    at every operating point of ``pts`` at once (leading axis): ``Y = (I - h w)^-1
    (Y0 - h c)`` by Sherman-Morrison, and, for a class with a dc link, the dc loop's
    ``h_d = (I - h w)^-1 H0 u_t`` (its reference on the PLL's d-axis ``u_t = V_t / |V_t|``,
    step 7) through the same inverse (else None). ``Y0`` (one matrix per point) is
    overwritten; the 2 x 2 algebra is written out on its entries."""
    w1 = TWO_PI * pts[0].f1
    Vt = np.array([pt.U + 1j * w1 * inv.LT * pt.current for pt in pts])
    ph = np.angle(Vt)
    ex = (slice(None),) + (None,) * s.ndim
    c0 = G[None] * (-np.sin(ph) / np.abs(Vt))[ex]                   # c, a row (K, ...)
    c1 = G[None] * (np.cos(ph) / np.abs(Vt))[ex]
    # w = c Z_LT, Z_LT = LT [[s, -w1], [w1, s]]
    wd = inv.LT * (c0 * s + c1 * w1)
    wq = inv.LT * (c1 * s - c0 * w1)
    h0, h1 = h[..., 0], h[..., 1]
    k = 1.0 / (1.0 - (wd * h0 + wq * h1))                            # Sherman-Morrison
    Y = Y0
    y00, y01 = Y[..., 0, 0] - h0 * c0, Y[..., 0, 1] - h0 * c1          # Y0 - h c
    y10, y11 = Y[..., 1, 0] - h1 * c0, Y[..., 1, 1] - h1 * c1
    r0, r1 = wd * y00 + wq * y10, wd * y01 + wq * y11                # w (Y0 - h c)
    hk0, hk1 = h0 * k, h1 * k
    Y[..., 0, 0], Y[..., 0, 1] = y00 + hk0 * r0, y01 + hk0 * r1
    Y[..., 1, 0], Y[..., 1, 1] = y10 + hk1 * r0, y11 + hk1 * r1
    if inv.dc_link is None:
        return Y, None
    cph, sph = np.cos(ph)[ex], np.sin(ph)[ex]                        # u_t, the PLL's d-axis
    hd = np.stack([Ha[None] * cph + Hb[None] * sph, Ha[None] * sph - Hb[None] * cph], axis=-1)
    hd = hd + h * (k * np.sum(np.stack([wd, wq], axis=-1) * hd, axis=-1))[..., None]
    return Y, hd


def filter_steady_state(inv: Inverter, point: ClassPoint) -> tuple:
    """Steady phasors of the filter in the class frame (module docstring, step 7):
    the capacitor voltage ``Uc0 = U + j w1 (L2 + LT) I0`` [V], the bridge current
    ``I1_0 = I0 + j w1 Cf Uc0`` [A] and the bridge voltage ``V_b0 = Uc0 + j w1 L1
    I1_0`` [V], a tuple of three complex numbers."""
    w1 = TWO_PI * point.f1
    uc = point.U + 1j * w1 * (inv.L2 + inv.LT) * point.current
    i1 = point.current + 1j * w1 * inv.Cf * uc
    return complex(uc), complex(i1), complex(uc + 1j * w1 * inv.L1 * i1)


def bridge_power_rows(inv: Inverter, point: ClassPoint, s) -> tuple:
    """``(a, b)``, each of shape ``s.shape + (2,)``: the bridge power linearised in the
    port current ``i`` and voltage ``v`` of the class frame, ``dP_b = 1.5 (a^T i + b^T
    v)`` [V, A] at ``s`` [rad/s] (module docstring, step 7). ``a -> [U, 0]`` and
    ``b -> I0`` at ``s = 0``, the port's rows: in steady state the lossless filter
    passes the port's power."""
    s = np.asarray(s, dtype=complex)
    w1 = TWO_PI * point.f1
    _, i1, vb = filter_steady_state(inv, point)

    # frame-symmetric 2 x 2 matrices alpha I + beta J (J = [[0, -1], [1, 0]]) as pairs
    def mul(x, y):
        return x[0] * y[0] - x[1] * y[1], x[0] * y[1] + x[1] * y[0]

    def add(x, y):
        return x[0] + y[0], x[1] + y[1]

    def row(r, m):                                 # r^T (alpha I + beta J)
        return np.stack([m[0] * r.real + m[1] * r.imag, m[0] * r.imag - m[1] * r.real], axis=-1)

    one = (np.ones_like(s), np.zeros_like(s))
    z2 = ((inv.L2 + inv.LT) * s, (inv.L2 + inv.LT) * w1 * one[0])
    z1 = (inv.L1 * s, inv.L1 * w1 * one[0])
    yc = (inv.Cf * s, inv.Cf * w1 * one[0])
    mi = add(one, mul(yc, z2))                     # di1 = mi di + yc dv
    a = row(vb, mi) + row(i1, add(z2, mul(z1, mi)))     # dvb = (z2 + z1 mi) di + (1 + z1 yc) dv
    b = row(vb, yc) + row(i1, add(one, mul(z1, yc)))
    return a, b


def _dc_link_term(inv, pt, s, Y, Ha, Hb, hd=None):
    """Close the dc-link loop on the class-frame admittance ``Y`` (step 7 of the
    module docstring): ``Y + h_d (b^T - a^T Y) / (q + a^T h_d)`` with the bridge
    power's rows ``a``, ``b`` (:func:`bridge_power_rows`); ``hd``: the dc loop's
    current per unit reference, default ``H0 e_d`` (the PLL's d-axis on the port
    voltage, or no PLL)."""
    dc = inv.dc_link
    if dc.kp == 0 and dc.ki == 0:
        return Y                                   # no controller: the reference ignores Vdc
    V0 = dc_operating_voltage(inv)
    D = dc.C * V0 * s - _dc_source_slope(inv, pt)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = s * D / (1.5 * (dc.kp * s + dc.ki))
    a, b = bridge_power_rows(inv, pt, s)
    row = b - np.einsum("...i,...ij->...j", a, Y)
    if hd is None:
        hd = np.stack([Ha, -Hb], axis=-1)           # H0 e_d
    den = (q + np.sum(a * hd, axis=-1))[..., None, None]
    return Y + hd[..., :, None] * row[..., None, :] / den


def dq_admittance(inv: Inverter, frequency, operating_point=None, delay: str = "exact",
                  index: int = 0) -> np.ndarray:
    """Small-signal dq admittance of one inverter with its PLL (module docstring).

    Parameters
    ----------
    inv : Inverter
        With ``pll`` (or without: then the frame-converted eq. 7).
    frequency : array_like of float
        Frequencies in the dq frame [Hz], finite.
    operating_point : OperatingPoint, ClassPoint or None
        The class's steady state (:func:`impedance.powerflow.operating_point`); ``None``:
        no current at the rated voltage. The PLL still acts then: its term
        turns the reference ``I* = Y_pv(j w1) U / H_pv(j w1)`` that holds the
        zero current against the voltage (module docstring, steps 2 and 5),
        which is not zero.
    delay : str, default "exact"
    index : int, default 0
        The class in an :class:`OperatingPoint`.

    Returns
    -------
    ndarray of complex, shape (n, 2, 2)
        ``[[Ydd, Ydq], [Yqd, Yqq]]`` [S] in the bus frame.
    """
    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    if f.ndim != 1 or not np.all(np.isfinite(f)):
        raise PVHostingError("frequency must be a 1-D array of finite values [Hz]")
    return dq_response(inv, 1j * TWO_PI * f, operating_point, delay, index)


@dataclass(frozen=True)
class PLLPort(DQClassPort):
    """An inverter with its PLL at its operating point as a dq admittance port.

    ``open_loop_rhp_poles`` is ``None``: the criteria count the poles of the
    inverter alone on a stiff bus themselves (the PLL alone is stable: on a
    stiff bus ``v_q = 0`` and its loop is the stable ``G_pll``).
    """
    inverter: Inverter
    point: ClassPoint
    delay: str = "exact"
    open_loop_rhp_poles = None

    def __post_init__(self):
        check_inverter(self.inverter)
        self._check_point()

    def response(self, s) -> np.ndarray:
        return dq_response(self.inverter, s, self.point, self.delay)

    def features(self) -> tuple:
        """PR and LCL resonances moved to ``|f -+ f1|``, and the PLL's ``fn``."""
        out = []
        for fc, hw in InverterPort(self.inverter, self.delay).features():
            out += [(abs(fc - self.f1), hw), (fc + self.f1, hw)]
        if self.inverter.pll is not None:
            fn = self.inverter.pll.bandwidth
            out.append((fn, fn))
        dc = self.inverter.dc_link
        if dc is not None:                  # dc-loop crossover and natural frequency
            cv = dc.C * dc_operating_voltage(self.inverter)
            for f in (1.5 * self.point.U * dc.kp / cv / TWO_PI,
                      math.sqrt(1.5 * self.point.U * dc.ki / cv) / TWO_PI):
                if f > 0:
                    out.append((f, f))
        return tuple(out)

    @staticmethod
    def _statespace(inverter, point, delay):
        return pll_statespace(inverter, point, delay)


def dq_port(inv: Inverter, operating_point=None, delay: str = "exact", index: int = 0) -> PLLPort:
    """:class:`PLLPort` of ``inv`` at its operating point (see :func:`dq_admittance`);
    for a grid-forming ``inv`` its :class:`impedance.gfm_model.GFMPort`."""
    check_inverter(inv)
    if inv.gfm is not None:
        return gfm_port(inv, operating_point, delay, index)
    return PLLPort(inv, _point(inv, operating_point, index), delay)


def pll_statespace(inv: Inverter, operating_point=None, delay: str = "pade4",
                   omega_ref: float | None = None, V_b: float | None = None,
                   index: int = 0) -> DQStateSpace:
    """dq state space of one inverter with its PLL, Pade delay (module docstring).

    Built from the circuit block of :func:`impedance.statespace.inverter_statespace`
    (stationary frame, per unit) without using eqs. 6-9: in the frame
    rotating at ``w1`` each state pair obeys ``x_d' = A x_d + w1 x_q``,
    ``x_q' = A x_q - w1 x_d``; the PLL adds ``dtheta' = 2 zeta wn e + xi``,
    ``xi' = wn^2 e`` with ``e = v_q / U - dtheta``, and the reference
    ``i* = I* + j I* dtheta``; a dc link adds ``dVdc``, driven by the bridge's power
    read from the model's own bridge voltage and current, and its PI's integral, whose
    output enters the reference along the PLL's d-axis (module docstring, step 7);
    the feed-forward adds ``g v`` (or ``g y``, a first-order filter's two states) to
    the command before the delay (step 8).

    Parameters
    ----------
    inv : Inverter
    operating_point : OperatingPoint, ClassPoint or None
    delay : str, default "pade4"
        ``"pade1"`` ... ``"pade6"``.
    omega_ref, V_b : float, optional
        Time and voltage scales [rad/s, V]; default the LCL resonance and ``kpwm``.
    index : int
        Class of an OperatingPoint.
    """
    check_inverter(inv)
    m = rational_delay_order(delay)
    pt = _point(inv, operating_point, index)
    w = lcl_resonance(inv) if omega_ref is None else float(omega_ref)
    Vb = inv.kpwm if V_b is None else float(V_b)
    blk = class_block(inv, m, w, Vb)
    A1, bu, br = blk["A"], blk["b_bus"], blk["b_ref"]
    n = A1.shape[0]
    I_b = blk["I_b"]
    w1 = TWO_PI * pt.f1 / w
    eye = np.eye(n)
    A = np.zeros((2 * n + 2, 2 * n + 2))
    A[:n, :n] = A1
    A[n:2 * n, n:2 * n] = A1
    A[:n, n:2 * n] = w1 * eye
    A[n:2 * n, :n] = -w1 * eye
    B = np.zeros((2 * n + 2, 2))
    B[:n, 0] = bu
    B[n:2 * n, 1] = bu
    th, xi = 2 * n, 2 * n + 1
    terminal = inv.pll is not None and inv.pll.measure == "terminal" and inv.LT > 0
    if terminal:                             # the PLL's d-axis: the terminal voltage (step 9)
        Vt = pt.U + 1j * TWO_PI * pt.f1 * inv.LT * pt.current
        ut = Vt / abs(Vt)
    else:
        ut = 1.0 + 0j                        # the port voltage, or no PLL: the class frame
    dc = inv.dc_link
    if dc is not None:                       # two more states: dVdc / V_b, PI integral / I_b
        A = np.pad(A, ((0, 2), (0, 2)))
        B = np.pad(B, ((0, 2), (0, 0)))
        y, z = 2 * n + 2, 2 * n + 3          # the dVdc row: below, once A is complete
        A[z, y] = dc.ki * Vb / (w * I_b)
        # di* = u_t (kp dVdc + integral): the d-axis of the PLL frame (step 7)
        for rows, u in ((slice(0, n), ut.real), (slice(n, 2 * n), ut.imag)):
            A[rows, y] += u * br * dc.kp * Vb / I_b
            A[rows, z] += u * br
    if inv.pll is not None:
        Istar = reference_current(inv, pt, delay) / I_b
        A[:n, th] = br * (-Istar.imag)
        A[n:2 * n, th] = br * Istar.real
        wn, z = inv.pll.omega_n / w, inv.pll.damping
        # e = (Vb / U) v_q - dtheta (bus); terminal (step 9): e = (Vb / |Vt|) [-sin, cos] v_t
        # - dtheta with v_t = (L2 v + LT uc) / (L2 + LT) per axis
        e_v, e_x = np.array([0.0, Vb / pt.U]), np.zeros(A.shape[0])
        if terminal:
            row = np.array([-ut.imag, ut.real]) * Vb / abs(Vt)
            e_v = row * inv.L2 / (inv.L2 + inv.LT)
            e_x[UC], e_x[n + UC] = row * inv.LT / (inv.L2 + inv.LT)
        A[th, th], A[th, xi] = -2 * z * wn, 1.0
        A[th] += 2 * z * wn * e_x
        B[th] = 2 * z * wn * e_v
        A[xi, th] = -wn**2
        A[xi] += wn**2 * e_x
        B[xi] = wn**2 * e_v
    else:
        A[th, th] = A[xi, xi] = -1.0        # decoupled, stable: no PLL
    if inv.feedforward is not None and inv.feedforward.gain != 0:
        A, B = _feedforward_states(inv, A, B, n, m, w, w1)
    if dc is not None:
        A, B = _dc_power_row(inv, pt, A, B, n, w, w1, Vb, I_b)
    C = np.zeros((2, A.shape[0]))
    C[0, I2] = C[1, n + I2] = 1.0
    if pt.angle:
        T = rotation(pt.angle)
        B = B @ T.T                          # v_local = T^T v_bus
        C = T @ C                            # i_bus = T i_local
    return DQStateSpace(A=A, B=B, C=C, omega_ref=w, V_b=Vb, I_b=I_b)


def _dc_power_row(inv, pt, A, B, n, w, w1, Vb, I_b):
    """The dc-link row of the per-unit dq model (module docstring, step 7),
    ``C V0 dVdc/dt = c dVdc - dP_b`` with the bridge power ``P_b = 1.5 v_b^T i1``
    linearised, ``dP_b = 1.5 (V_b0^T di1 + I1_0^T dv_b)``: the bridge voltage read from
    the completed ``i1`` rows, ``v_b = uc + L1 (di1/dt + w1 J i1)`` per unit (KVL of
    ``L1`` in the rotating frame), so it carries every term of the command (the
    delay's direct part, the PLL, the dc loop, the feed-forward) as the model has it."""
    y = 2 * n + 2
    _, i1, vb = filter_steady_state(inv, pt)
    k = 1.0 / (w * inv.dc_link.C * dc_operating_voltage(inv))
    vb_d, vb_q = A[I1].copy(), A[n + I1].copy()      # di1/dt, then + w1 J i1 and uc
    vb_d[n + I1] -= w1
    vb_q[I1] += w1
    vb_d[UC] += 1.0
    vb_q[n + UC] += 1.0
    row = i1.real * vb_d + i1.imag * vb_q            # I1_0^T dv_b / V_b
    row[I1] += vb.real * I_b / Vb                    # V_b0^T di1 / V_b
    row[n + I1] += vb.imag * I_b / Vb
    A, B = A.copy(), B.copy()
    A[y] = -k * 1.5 * row
    A[y, y] += k * _dc_source_slope(inv, pt)
    B[y] = -k * 1.5 * (i1.real * B[I1] + i1.imag * B[n + I1])
    return A, B


def _command_column(inv: Inverter, n: int, m: int, w: float) -> np.ndarray:
    """How a per-unit voltage added to the command before the delay enters one
    axis of :func:`impedance.statespace.class_block` (its delay realisation)."""
    col = np.zeros(n)
    if inv.Td > 0:
        _, Bp, _, Dp = pade_realization(m)
        col[5:5 + m] = Bp / (w * inv.Td)
        col[I1] = Dp
    else:
        col[I1] = 1.0
    return col


def _feedforward_states(inv, A, B, n, m, w, w1):
    """Add the feed-forward (module docstring, step 8) to the per-unit dq model:
    ``g v`` into the command of each axis, or ``g y`` with two filter states
    ``y' = wc (v - y) -+ w1 y`` appended (d then q)."""
    ff = inv.feedforward
    col = _command_column(inv, n, m, w)
    if ff.cutoff is None:
        B = B.copy()
        B[:n, 0] += ff.gain * col
        B[n:2 * n, 1] += ff.gain * col
        return A, B
    A = np.pad(A, ((0, 2), (0, 2)))
    B = np.pad(B, ((0, 2), (0, 0)))
    yd, yq = A.shape[0] - 2, A.shape[0] - 1
    wc = ff.omega_c / w
    A[yd, yd] = A[yq, yq] = -wc
    A[yd, yq], A[yq, yd] = w1, -w1            # the stationary filter seen at s + j w1
    B[yd, 0] = B[yq, 1] = wc
    A[:n, yd] += ff.gain * col
    A[n:2 * n, yq] += ff.gain * col
    return A, B


def dq_population_poles(population, grid: Grid, operating_point: OperatingPoint,
                        delay: str = "pade4", differential: bool = True) -> np.ndarray:
    """Closed-loop poles of a population with PLLs on ``Grid(L, R)`` [rad/s].

    Each class is one representative inverter (:func:`pll_statespace`) whose
    current counts ``N_k`` times; the bus voltage is algebraic (an inductor
    cutset): with ``i_g = sum N_k I_b,k C_k x_k`` and the grid
    ``v = (R + w1 L J) i_g + L di_g/dt`` in dq (``J = [[0, -1], [1, 0]]``),
    ``v = (I - L w_ref sum N_k I_b,k C_k B_k / V_b)^-1 (...) x``. Classes with
    ``N_k > 1`` add their poles alone on a stiff bus (differential modes: the
    units of a class against each other), unless ``differential`` is False (the
    poles of the aggregated plant only, where the units of a class move together, as
    in :func:`impedance.timedomain.mixed.simulate_plant`). Feeders are not represented.
    """
    check_rl_grid(grid)
    classes = [(inv, float(n)) for inv, n in population]
    w = max(lcl_resonance(inv) for inv, _ in classes)
    Vb = max(inv.kpwm for inv, _ in classes)
    blocks = [(pll_statespace if inv.gfm is None else gfm_statespace)(
        inv, operating_point, delay, w, Vb, k) for k, (inv, _) in enumerate(classes)]
    import scipy.linalg
    A_open = scipy.linalg.block_diag(*[b.A for b in blocks])
    B_all = np.vstack([b.B for b in blocks])
    w1 = TWO_PI * operating_point.f1
    J = np.array([[0.0, -1.0], [1.0, 0.0]])
    Zr = grid.R * np.eye(2) + w1 * grid.L * J
    NC = np.hstack([n * b.I_b * b.C for b, (_, n) in zip(blocks, classes)])      # i_g [A]
    NCA = np.hstack([n * b.I_b * b.C @ b.A for b, (_, n) in zip(blocks, classes)])
    G = sum(n * b.I_b * b.C @ b.B for b, (_, n) in zip(blocks, classes)) * grid.L * w / Vb
    K = np.linalg.solve(np.eye(2) - G, (Zr @ NC + grid.L * w * NCA) / Vb)
    poles = [w * scipy.linalg.eigvals(A_open + B_all @ K)]
    if differential:
        poles += [b.eigenvalues() for b, (_, n) in zip(blocks, classes) if n > 1]
    return np.concatenate(poles)
