"""What the nonlinear simulators share: the exact first-order-hold step of a linear
circuit, the PLL's phase detector, and the digital controllers of a grid-forming and
a grid-following unit, each advanced one sampling instant at a time.

The controllers see the measured space vectors (stationary frame, complex,
amplitude-invariant, one column per run) at ``t_k = k Ts`` and return the bridge
voltage that the modulator holds over ``[t_{k+1}, t_{k+2})``: one period of
computation, then the zero-order hold's half period, the paper's ``Td = 1.5 Ts``.
They hold no circuit: the simulators integrate the circuit between samples
(:mod:`impedance.timedomain.grid_forming` for one grid-forming unit on a prescribed
port voltage, :mod:`impedance.timedomain.mixed` for a plant of both kinds on a grid).

* :class:`GridFormingController`: the loops of :mod:`impedance.gfm` (voltage PI and
  angle as trapezoidal integrators, power filters and the virtual resistance's
  high-pass as exact first-order steps, powers and angle nonlinear).
* :class:`GridFollowingController`: the paper's PR current control (eq. 1, discretized
  by :func:`impedance.sampled.pr_discrete`, the bilinear map pre-warped at the
  fundamental, as the sampled-data verdict) with capacitor-current damping, and an
  SRF-PLL (:mod:`impedance.pll`) whose angle and PI integrator advance by the
  trapezoidal rule over the samples (or by forward Euler steps, :data:`PLL_RULES`).
"""

from __future__ import annotations

import cmath
import math

import numpy as np

from ..errors import PVHostingError
from ..gfm_model import GFMSteadyState
from ..parameters import Inverter
from ..sampled import pr_discrete

__all__ = ["first_order_hold", "pll_error", "GridFormingController", "GridFollowingController",
           "PLL_RULES"]

#: the grid-following PLL's integration rules (:class:`GridFollowingController`)
PLL_RULES = ("trapezoidal", "euler")
#: Newton steps of the trapezoidal PLL's angle from its Euler prediction (``beta`` ~ 0.02 and
#: a start within ~Ts^2 |phi''|: the first step already leaves an error of ~beta e^2)
NEWTON_STEPS = 2


def first_order_hold(A, B, h):
    """Exact step of ``x' = A x + B u`` over ``h`` [s] with ``u`` linear over the step:
    ``x+ = P x + G0 u + G1 u+``; returns ``(P, G0, G1)``."""
    import scipy.linalg   # where used: importing the simulators stays quick
    n, m = B.shape
    M = np.zeros((n + 2 * m, n + 2 * m))
    M[:n, :n], M[:n, n:n + m], M[n:n + m, n + m:] = A * h, B * h, np.eye(m)
    E = scipy.linalg.expm(M)
    P, G1, G2 = E[:n, :n], E[:n, n:n + m], E[:n, n + m:]
    return P, G1 - G2, G2


def pll_error(v, rot, phi):
    """Phase detector of the SRF-PLL: ``Im(u) / |u|`` of the measured voltage ``v``
    (stationary frame) turned into the PLL frame, ``u = v conj(rot) e^{-j phi}``
    (``rot = e^{j w1 t}``, ``phi`` the PLL angle against ``w1 t`` [rad]): the sine of the
    angle error, amplitude-normalised (:mod:`impedance.pll`)."""
    u = v * np.conj(rot) * np.exp(-1j * phi)
    return u.imag / np.abs(u)


class GridFormingController:
    """The sampled grid-forming controller of ``inv`` (module docstring), started in the
    steady state ``ss`` of the continuous model, ``runs`` columns.

    Parameters
    ----------
    inv : Inverter
        With ``gfm`` and ``Td > 0``.
    ss : GFMSteadyState
        :func:`impedance.gfm_model.gfm_steady_state` of the unit at its class point.
    runs : int
    Ts : float
        Sampling period [s].

    Attributes
    ----------
    initial_bridge : ndarray of complex, shape (runs,)
        The bridge voltage held over ``[0, Ts)`` (computed before ``t = 0``): the
        steady one at the middle of that period [V].
    theta : ndarray, shape (runs,)
        The unit's angle against ``w1 t`` [rad] (before the next sample).
    angle : ndarray, shape (runs,)
        The angle the last sample used, ``theta + Ts/2 (w - w1)`` (the trapezoidal
        angle) [rad].
    """

    def __init__(self, inv: Inverter, ss: GFMSteadyState, runs: int, Ts: float):
        gf, g = inv.gfm, inv.gfm.gains(inv)
        self.gf, self.g, self.Ts = gf, g, Ts
        w1 = self.w1 = ss.w1
        d0 = ss.delta
        u0 = np.exp(-1j * d0) * ss.vb_cmd
        i2c0 = np.exp(-1j * d0) * ss.i2
        i1c0, vcc0 = np.exp(-1j * d0) * ss.i1, np.exp(-1j * d0) * ss.vc
        self.z = np.full(runs, ((u0 - vcc0) / g.kpc + i1c0 - i2c0) / g.kiv, dtype=complex)
        self.P_set = ss.p + g.Kd * (w1 - g.w0)
        self.Q_set = ss.q + ((ss.E - g.E0) / g.nq if g.nq > 0 else 0.0)
        self.E_fix = ss.E if g.nq == 0 else None
        self.theta = np.full(runs, d0)              # angle against w1 t: theta_abs = w1 t + theta
        self.angle = self.theta                     # the angle used at the last sample
        self.pf = np.full(runs, ss.p)
        self.xw = np.full(runs, w1 - g.w0)
        self.qf = np.full(runs, ss.q)
        self.i2f = np.full(runs, i2c0, dtype=complex)
        self.af = 1 - math.exp(-g.wf * Ts)
        self.ar = 0.0 if g.wr is None else 1 - math.exp(-g.wr * Ts)
        self.comp = 1.5 * g.w0 * Ts
        self.initial_bridge = np.full(runs, ss.vb * np.exp(0.5j * w1 * Ts))

    def sample(self, tk: float, i1, vc, i2):
        """The controller at ``t_k`` [s] on the sampled ``i1``, ``vc``, ``i2`` (stationary
        frame, shape (runs,)): returns ``(bridge, w)``, the bridge voltage to hold over
        ``[t_{k+1}, t_{k+2})`` [V] and the unit's angular frequency at ``t_k`` [rad/s]."""
        gf, g, Ts, w1 = self.gf, self.g, self.Ts, self.w1
        w = g.w0 + (g.Kd ** -1 * (self.P_set - self.pf) if gf.control == "droop" else self.xw)
        th_mid = self.theta + 0.5 * Ts * (w - w1)       # trapezoidal angle
        rot = np.exp(-1j * (w1 * tk + th_mid))
        i1c, vcc, i2c = i1 * rot, vc * rot, i2 * rot
        S = 1.5 * vc * np.conj(i2)
        p, q = S.real, S.imag
        E = self.E_fix if self.E_fix is not None else g.E0 + g.nq * (self.Q_set - self.qf)
        Rterm = gf.Rv * (i2c - self.i2f) if g.wr is not None else gf.Rv * i2c
        err = E - Rterm - vcc
        i1ref = g.kpv * err + g.kiv * (self.z + 0.5 * Ts * err) + i2c
        u = g.kpc * (i1ref - i1c) + vcc
        bridge = np.exp(1j * (w1 * tk + th_mid + self.comp)) * u
        self.angle = th_mid
        # --- state updates
        self.z = self.z + Ts * err
        self.theta = self.theta + Ts * (w - w1)
        if gf.control == "droop":
            self.pf = self.pf + self.af * (p - self.pf)
        else:
            self.xw = self.xw + Ts * (self.P_set - p - g.Kd * self.xw) / g.M
        self.qf = self.qf + self.af * (q - self.qf)
        if g.wr is not None:
            self.i2f = self.i2f + self.ar * (i2c - self.i2f)
        return bridge, w


class GridFollowingController:
    """The sampled grid-following controller of ``inv`` (module docstring), started in
    a steady state of the continuous model, ``runs`` columns.

    At ``t_k``: the PLL's phase detector ``e_k = sin(psi_k - phi_k)`` (:func:`pll_error`:
    ``psi_k`` the angle of the port voltage ``v``, or of the terminal voltage
    ``(L2 v + LT uc) / (L2 + LT)`` when ``pll.measure`` is ``"terminal"``, against
    ``w1 t_k``), its frequency ``w_k = w1 + 2 zeta wn e_k + xi_k``, the reference
    ``i*_k = e^{j (w1 t_k + phi_k)} I*`` (``I*`` turned by the PLL's steady angle), the PR
    state space on ``i*_k - i2_k`` and the command
    ``c_k = kpwm (Gc(z)(i* - i2) - kd (i1 - i2))``. Without a PLL the reference turns at
    ``w1``. The PLL's angle ``phi`` and PI integrator ``xi`` (:data:`PLL_RULES`):

    * ``"trapezoidal"`` (default): the trapezoidal rule of ``phi' = 2 zeta wn e + xi``,
      ``xi' = wn^2 e`` over the samples, ``phi_k = phi_{k-1} + Ts/2 (w_{k-1} + w_k - 2 w1)``,
      ``xi_k = xi_{k-1} + Ts/2 wn^2 (e_{k-1} + e_k)``; the phase detector at ``t_k``
      uses ``phi_k`` itself, so ``phi_k`` solves ``phi_k = c_k + beta sin(psi_k - phi_k)``
      (``beta = Ts/2 (2 zeta wn + Ts/2 wn^2)``, a few 1e-2), by Newton's method;
      second-order accurate, the sampled PLL closest to the continuous one of the dq
      model;
    * ``"euler"``: forward Euler, ``phi_{k+1} = phi_k + Ts (w_k - w1)``,
      ``xi_{k+1} = xi_k + Ts wn^2 e_k``, ``e_k`` on ``phi_k``: the reference's angle
      lags the continuous PLL's by about half a period, which for a fast PLL on a weak
      grid damps its mode near 300 Hz by tens of 1/s (a real controller's choice, not
      the dq model's).

    Parameters
    ----------
    inv : Inverter
        Grid-following (``gfm`` None), ``Td > 0``; a dc link or feed-forward is not modelled.
    reference : complex
        The set-point reference ``I*`` [A] at ``t = 0`` in the stationary frame (the
        PLL frame's angle at ``t = 0`` is ``phi0``).
    error : complex
        The phasor of the PR input ``i* - i2`` at ``t = 0`` [A] (its controller state
        is the sampled steady state of that phasor).
    bridge : complex
        The phasor ``W`` of the command before the delay at ``t = 0`` [V]; the bridge
        holds ``W e^{-j w1 Ts}`` over ``[0, Ts)``.
    phi0 : float
        The PLL's steady angle against ``w1 t`` [rad].
    runs : int
    Ts : float
        Sampling period [s].
    f1 : float
        Frequency of the grid frame [Hz].
    pll_rule : str, default "trapezoidal"
        One of :data:`PLL_RULES`.

    Attributes
    ----------
    angle : ndarray, shape (runs,)
        The PLL's angle ``phi`` against ``w1 t`` used at the last sample [rad] (``phi0``
        before the first; 0 without a PLL).
    """

    def __init__(self, inv: Inverter, reference: complex, error: complex, bridge: complex,
                 phi0: float, runs: int, Ts: float, f1: float, pll_rule: str = "trapezoidal"):
        if pll_rule not in PLL_RULES:
            raise PVHostingError(f"pll_rule must be one of {', '.join(PLL_RULES)}, "
                                 f"got {pll_rule!r}")
        self.inv, self.Ts, self.rule = inv, Ts, pll_rule
        self.kpwm, self.kd = inv.kpwm, inv.kd
        self.w1 = w1 = 2 * math.pi * f1
        self.pr = pr_discrete(inv, Ts)
        zk = np.exp(1j * w1 * Ts)
        xi0 = np.linalg.solve(zk * np.eye(2) - self.pr.A, self.pr.B[:, 0] * error)
        self.xi = np.repeat(xi0[:, None], runs, axis=1)
        pll = inv.pll
        self.pll = pll
        self.terminal = pll is not None and pll.measure == "terminal" and inv.LT > 0
        self.reference = reference * np.exp(-1j * phi0)   # in the PLL frame
        self.angle = np.full(runs, float(phi0))
        self.next_angle = self.angle                       # "euler": phi_k before the sample
        self.integral = np.zeros(runs)                     # the PLL's PI integrator xi [rad/s]
        self.dw = np.zeros(runs)                           # w - w1 at the last sample [rad/s]
        self.e = np.zeros(runs)                            # phase detector at the last sample
        if pll is not None:
            self.a1, self.a2 = 2 * pll.damping * pll.omega_n, pll.omega_n ** 2
            self.beta = 0.5 * Ts * (self.a1 + 0.5 * Ts * self.a2)
        self.initial_bridge = np.full(runs, bridge * np.exp(-1j * w1 * Ts))

    def _pll(self, vm, rot):
        """Advance the PLL to ``t_k``: the angle for the reference and ``w_k - w1``."""
        Ts, a1, a2 = self.Ts, self.a1, self.a2
        if self.rule == "euler":
            phi = self.next_angle
            e = pll_error(vm, rot, phi)
            dw = a1 * e + self.integral
            self.next_angle = phi + Ts * dw
            self.integral = self.integral + Ts * a2 * e
            return phi, dw
        psi = np.angle(vm * np.conj(rot))
        xi_b = self.integral + 0.5 * Ts * a2 * self.e
        c = self.angle + 0.5 * Ts * self.dw + 0.5 * Ts * xi_b
        phi = self.angle + Ts * self.dw                   # the Euler prediction, then Newton
        beta = self.beta
        for _ in range(NEWTON_STEPS):
            d = psi - phi
            phi = phi - (phi - c - beta * np.sin(d)) / (1 + beta * np.cos(d))
        e = np.sin(psi - phi)
        self.integral = xi_b + 0.5 * Ts * a2 * e
        self.e = e
        return phi, a1 * e + self.integral

    def sample(self, tk: float, i1, uc, i2, v):
        """The controller at ``t_k`` [s] on the sampled ``i1``, ``uc``, ``i2`` and the port
        voltage ``v`` (stationary frame, shape (runs,)): returns ``(bridge, w)``, the
        command to hold over ``[t_{k+1}, t_{k+2})`` [V] and the PLL's angular frequency
        at ``t_k`` [rad/s]."""
        inv, w1 = self.inv, self.w1
        rot = cmath.exp(1j * w1 * tk)
        if self.pll is not None:
            vm = (inv.L2 * v + inv.LT * uc) / (inv.L2 + inv.LT) if self.terminal else v
            self.angle, self.dw = self._pll(vm, rot)
        err = rot * np.exp(1j * self.angle) * self.reference - i2
        pr = self.pr
        y = pr.C[0] @ self.xi + pr.D[0, 0] * err
        self.xi = pr.A @ self.xi + pr.B * err
        bridge = self.kpwm * (y - self.kd * (i1 - i2))
        return bridge, w1 + self.dw
