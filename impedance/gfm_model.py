"""A grid-forming inverter (:mod:`impedance.gfm`) as a 2 x 2 dq admittance.

Frame and signs as :mod:`impedance.dq_model`: real-frame dq vectors ``[d, q]``
of the frame rotating at ``w1 = 2 pi f1``; the class frame has its d-axis on
the port voltage (amplitude ``U``, :class:`impedance.powerflow.ClassPoint`),
``i`` is the current of one inverter out of its port (the grid side of ``L2 +
LT``), ``Y = -di/dv``, turned to the bus frame by ``T(phi) Y T(phi)^T``.
``J = [[0, -1], [1, 0]]`` (``j`` of a space vector), ``L2' = L2 + LT``.

Analytic derivation (:func:`gfm_response`)
------------------------------------------
1. Steady state from the port's phasors (``s = j w1``, lossless circuit):
   ``vc0 = U + j w1 L2' I``, ``i1_0 = I + j w1 Cf vc0``,
   ``vb0 = vc0 + j w1 L1 i1_0``; the command before the delay
   ``vb*0 = e^{-j phid} vb0`` with ``phid = (w0 - w1) Td`` (the delay's rotation
   left over by the nominal compensation ``w0 Td``; 0 at nominal frequency).
   The voltage PI holds ``vc^c = E e_d - Rv(0) i2^c``, so the unit's angle and
   internal voltage are ``E e^{j delta0} = vc0 + Rv(0) I``; ``Rv(s) = Rv`` (steady)
   or ``Rv s / (s + wr)`` (transient, :class:`impedance.gfm.GridForming`), so
   ``Rv(0) = 0``.
2. With the angle ``delta`` (unit frame against the class frame) and ``E``
   frozen, every loop is a scalar transfer function acting alike on d and q
   and the circuit in the rotating frame is ``L (s + j w1)``: a
   frame-symmetric system, written for space vectors with ``zL1 = L1 (s + j
   w1)``, ``yC = Cf (s + j w1)``, ``zL2 = L2' (s + j w1)``, ``Gd = e^{-s Td}
   e^{j phid}``, ``Gv = kpv + kiv / s``. The bridge ``vb = zL1 (yC vc + i2) +
   vc`` equals ``Gd (kpc (Gv (-Rv(s) i2 - vc) + i2 - yC vc - i2) + vc + e)`` for
   a command ``e`` added before the delay, i.e. ``alpha vc + beta i2 = Gd e``
   with (both times ``s``, finite at ``s = 0``)::

       s alpha = s (zL1 yC + 1 + Gd (kpc yC - 1)) + Gd kpc (kpv s + kiv),
       s beta  = s zL1 + Gd kpc Rv(s) (kpv s + kiv),

   and with ``vc = v + zL2 i2``: ``i2 = -Y0 v + Hs (s e)``,
   ``Y0 = s alpha / (s alpha zL2 + s beta)``, ``Hs = Gd / (s alpha zL2 + s beta)``,
   in real dq form :func:`impedance.ports.dq_from_parts` of the ``+ j w1`` and
   ``- j w1`` versions.
3. The angle. The loops see the measured vectors turned by ``-delta``
   (``dx^c = T(-delta0)(dx - J x0 d delta)``) and their output is turned back
   (``d vb* = T0 du^c + J vb*0 d delta``), so ``d delta`` adds before the delay
   ``e = w_delta d delta`` with
   ``w_delta = J vb*0 + kpc Gv (Rv(s) J I + J vc0) - kpc J I + kpc J i1_0 - J vc0``;
   ``dE`` adds ``w_E dE``, ``w_E = kpc Gv [cos delta0, sin delta0]``.
4. The power loops: ``dp = 1.5 (vc0^T di2 + I^T dvc)``,
   ``dq = 1.5 (vc0^T J di2 - I^T J dvc)``; ``d delta = -dp / (s (M s + Kd))``
   (:class:`impedance.gfm.GFMGains`) and ``dE = -nq wf / (s + wf) dq``. With
   ``c = [d delta, dE]``, ``W = [w_delta, w_E]``, ``R_i``, ``R_v`` the rows of
   ``dp, dq`` on ``di2`` and ``dvc``, ``R = R_i + R_v ZL2`` (``dvc = v + ZL2 di2``)
   and ``K^-1 = diag(s (M s + Kd), (s + wf) / (nq wf))``::

       Y = Y0 + Hs Ws (K^-1 + R Hs Ws)^-1 (R_v - R Y0),     Ws = s W.

   Below the power-loop bandwidth the unit is a voltage source behind its
   output impedance that follows the grid's angle slowly; at high frequency
   ``Y ~ I / (L2' s)`` as the grid-following inverter (the loops' gains fall
   behind ``L1 s``).

The state space (:func:`gfm_statespace`) is the second derivation: the
nonlinear state equations of the circuit, the loops (in the unit's frame, with
the rotations), the power loop and a Pade realization of the delay in the
rotating frame, written as one function and linearized by complex-step
differentiation at the equilibrium (no algebra shared with the steps above).
The third, :mod:`impedance.timedomain.grid_forming`, samples a discrete controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .delay import check_delay_model, delay_response
from .errors import PVHostingError
from .powerflow import U_GRID_RMS, ClassPoint, OperatingPoint
from .parameters import Inverter
from .ports import BLOCK, DQClassPort
from .statespace import DQStateSpace, pade_realization, rational_delay_order

__all__ = ["GFMSteadyState", "gfm_steady_state", "gfm_response", "gfm_responses", "GFMPort",
           "gfm_port", "gfm_statespace", "GFMStateSpace", "check_grid_forming", "class_point", "gfm_equations", "is_grid_forming"]

TWO_PI = 2 * np.pi


def is_grid_forming(inv) -> bool:
    """True for an :class:`impedance.Inverter` with grid-forming control."""
    return isinstance(inv, Inverter) and inv.gfm is not None


def check_grid_forming(inv) -> Inverter:
    """``inv`` if it is an Inverter with ``gfm``, else :class:`PVHostingError`."""
    if not is_grid_forming(inv):
        raise PVHostingError(f"inverter must be an Inverter with gfm (Inverter.with_gfm), "
                             f"got {type(inv).__name__}"
                             + (" without gfm" if isinstance(inv, Inverter) else ""))
    return inv


def _turn(phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


def _vec(z: complex) -> np.ndarray:
    return np.array([z.real, z.imag])


def class_point(inv: Inverter, point, index: int = 0) -> ClassPoint:
    """The :class:`ClassPoint` of class ``index`` of ``point``; ``None``: no current at
    the unit's reference voltage ``sqrt(2) V_ref`` [V, peak]."""
    if point is None:       # no current at the reference voltage
        return ClassPoint(U=math.sqrt(2) * (inv.gfm.V_ref if inv.gfm else U_GRID_RMS),
                          current=0j, angle=0.0, f1=inv.omega_0 / TWO_PI)
    if isinstance(point, OperatingPoint):
        return point[index]
    if isinstance(point, ClassPoint):
        return point
    raise PVHostingError(f"operating_point must be an OperatingPoint, a ClassPoint or None, "
                         f"got {type(point).__name__}")


@dataclass(frozen=True)
class GFMSteadyState:
    """Steady state of one grid-forming unit in its class frame (module docstring, step 1).

    Attributes
    ----------
    vc, i1, i2, vb, vb_cmd : complex
        Capacitor voltage, inverter-side current, port current, bridge voltage and
        the command before the delay [V or A, peak], class frame.
    delta : float
        Angle of the unit's frame in the class frame [rad].
    E : float
        Internal voltage amplitude [V, peak].
    p, q : float
        Powers measured at the capacitor [W, var].
    phid : float
        Delay rotation left by the nominal compensation ``(w0 - w1) Td`` [rad].
    w1 : float
        Frame angular frequency [rad/s].
    """
    vc: complex
    i1: complex
    i2: complex
    vb: complex
    vb_cmd: complex
    delta: float
    E: float
    p: float
    q: float
    phid: float
    w1: float


def gfm_steady_state(inv: Inverter, point: ClassPoint) -> GFMSteadyState:
    """Steady state of ``inv`` at its class point (module docstring, step 1)."""
    check_grid_forming(inv)
    w1 = TWO_PI * point.f1
    I = complex(point.current)
    L2p = inv.L2 + inv.LT
    vc = point.U + 1j * w1 * L2p * I
    i1 = I + 1j * w1 * inv.Cf * vc
    vb = vc + 1j * w1 * inv.L1 * i1
    phid = (inv.omega_0 - w1) * inv.Td
    Ed = vc + (inv.gfm.Rv * I if inv.gfm.Rv_cutoff is None else 0.0)
    S = 1.5 * vc * np.conj(I)
    return GFMSteadyState(vc=complex(vc), i1=complex(i1), i2=I, vb=complex(vb),
                          vb_cmd=complex(vb * np.exp(-1j * phid)), delta=float(np.angle(Ed)),
                          E=float(abs(Ed)), p=float(S.real), q=float(S.imag), phid=phid, w1=w1)


def gfm_response(inv: Inverter, s, point=None, delay: str = "exact", index: int = 0) -> np.ndarray:
    """dq admittance (module docstring) at complex ``s`` [rad/s]: ``s.shape + (2, 2)`` [S],
    bus frame."""
    return gfm_responses(inv, s, [class_point(inv, point, index)], delay)[0]


def gfm_responses(inv: Inverter, s, points, delay: str = "exact") -> np.ndarray:
    """:func:`gfm_response` at many class points of one ``f1``:
    ``(len(points),) + s.shape + (2, 2)`` [S]."""
    check_grid_forming(inv)
    check_delay_model(delay)
    pts = list(points)
    if not pts or any(not isinstance(p, ClassPoint) for p in pts):
        raise PVHostingError("points must be a non-empty sequence of ClassPoint")
    if any(p.f1 != pts[0].f1 for p in pts):
        raise PVHostingError("points must share one fundamental frequency f1")
    s = np.asarray(s, dtype=complex)
    shape, s = s.shape, s.reshape(-1)                      # one frequency axis
    g = inv.gfm.gains(inv)
    L2p = inv.L2 + inv.LT
    Gd0 = delay_response(s, inv.Td, delay)
    pi_s = g.kpv * s + g.kiv                               # s Gv
    Rv = inv.gfm.Rv * (np.ones_like(s) if g.wr is None else s / (s + g.wr))   # Rv(s)
    w1 = TWO_PI * pts[0].f1
    phid = (inv.omega_0 - w1) * inv.Td
    parts = []
    for sign in (1, -1):                                   # step 2, + j w1 and - j w1
        x = s + sign * 1j * w1
        zL1, yC, zL2 = inv.L1 * x, inv.Cf * x, L2p * x
        Gd = Gd0 * np.exp(sign * 1j * phid)
        a = s * (zL1 * yC + 1 + Gd * (g.kpc * yC - 1)) + Gd * g.kpc * pi_s
        b = s * zL1 + Gd * g.kpc * Rv * pi_s
        inv_den = 1.0 / (a * zL2 + b)
        parts.append((a * inv_den, Gd * inv_den))
    # the frame-symmetric matrices [[p, q], [-q, p]] (dq_from_parts) by their (p, q):
    # Y0 and Hs of step 2
    y0p, y0q = 0.5 * (parts[0][0] + parts[1][0]), 0.5j * (parts[0][0] - parts[1][0])
    hp, hq = 0.5 * (parts[0][1] + parts[1][1]), 0.5j * (parts[0][1] - parts[1][1])
    kps = g.kpc * pi_s
    k00 = s * (g.M * s + g.Kd)                             # K^-1 = diag(k00, k11)
    k11 = (s + g.wf) / (g.nq * g.wf) if g.nq > 0 else np.ones_like(s)
    # step 3 onwards for every point at once, written out on the 2 x 2 entries (each an
    # array (K, frequencies), K the points; numpy's matmul of stacks of 2 x 2 is far
    # slower), a block of frequencies at a time (impedance.ports.BLOCK)
    sts = [gfm_steady_state(inv, pt) for pt in pts]

    def col(values):
        return np.array(values, dtype=float)[:, None]

    vbd, vbq = col([st.vb_cmd.real for st in sts]), col([st.vb_cmd.imag for st in sts])
    vcd, vcq = col([st.vc.real for st in sts]), col([st.vc.imag for st in sts])
    i1d, i1q = col([st.i1.real for st in sts]), col([st.i1.imag for st in sts])
    i2d, i2q = col([st.i2.real for st in sts]), col([st.i2.imag for st in sts])
    # s W: w_delta = s (J vb*0 - kpc J I + kpc J i1_0 - J vc0) + kpc (s Gv) (Rv(s) J I + J vc0),
    # J [x_d, x_q] = [-x_q, x_d]
    cd = -(vbq - g.kpc * i2q + g.kpc * i1q - vcq)
    cq = vbd - g.kpc * i2d + g.kpc * i1d - vcd
    dl = np.array([st.delta for st in sts])
    ed, eq = col(np.cos(dl)), col(np.sin(dl))
    Y = np.empty((len(pts), s.size, 2, 2), dtype=complex)
    step = max(1, BLOCK // len(pts))
    for lo in range(0, s.size, step):
        f = slice(lo, lo + step)
        sf, ks, Rf = s[f], kps[f], Rv[f]
        wdd = sf * cd + ks * (Rf * -i2q + -vcq)
        wdq = sf * cq + ks * (Rf * i2d + vcd)
        if g.nq > 0:
            wed, weq = ks * ed, ks * eq
        else:                                              # no Q-V droop: E is fixed
            wed = weq = np.zeros(1)
        # HW = Hs W (columns w_delta, w_E)
        hpf, hqf = hp[f], hq[f]
        hw00, hw10 = hpf * wdd + hqf * wdq, -hqf * wdd + hpf * wdq
        hw01, hw11 = hpf * wed + hqf * weq, -hqf * wed + hpf * weq
        # step 4: R_i = 1.5 [[vc_d, vc_q], [vc_q, -vc_d]], R_v = 1.5 [[i_d, i_q], [-i_q, i_d]],
        # R = R_i + R_v ZL2 with ZL2 = L2' [[s, -w1], [w1, s]]
        zx, zy = 1.5 * L2p * (i2d * sf + i2q * w1), 1.5 * L2p * (i2q * sf - i2d * w1)
        r00, r01 = 1.5 * vcd + zx, 1.5 * vcq + zy
        r10, r11 = 1.5 * vcq - zy, -1.5 * vcd + zx
        # M = K^-1 + R HW
        m00, m01 = k00[f] + r00 * hw00 + r01 * hw10, r00 * hw01 + r01 * hw11
        m10, m11 = r10 * hw00 + r11 * hw10, k11[f] + r10 * hw01 + r11 * hw11
        # B = R_v - R Y0
        yp, yq = y0p[f], y0q[f]
        b00 = 1.5 * i2d - (r00 * yp - r01 * yq)
        b01 = 1.5 * i2q - (r00 * yq + r01 * yp)
        b10 = -1.5 * i2q - (r10 * yp - r11 * yq)
        b11 = 1.5 * i2d - (r10 * yq + r11 * yp)
        # X = M^-1 B, Y = Y0 + HW X
        inv_det = 1.0 / (m00 * m11 - m01 * m10)
        x00, x01 = (m11 * b00 - m01 * b10) * inv_det, (m11 * b01 - m01 * b11) * inv_det
        x10, x11 = (m00 * b10 - m10 * b00) * inv_det, (m00 * b11 - m10 * b01) * inv_det
        Y[:, f, 0, 0] = yp + hw00 * x00 + hw01 * x10
        Y[:, f, 0, 1] = yq + hw00 * x01 + hw01 * x11
        Y[:, f, 1, 0] = -yq + hw10 * x00 + hw11 * x10
        Y[:, f, 1, 1] = yp + hw10 * x01 + hw11 * x11
    angles = np.array([pt.angle for pt in pts])
    if np.any(angles != 0):                                # T(phi) Y T(phi)^T, bus frame
        c, sn = np.cos(angles)[:, None], np.sin(angles)[:, None]
        a, b, cc, d = Y[..., 0, 0], Y[..., 0, 1], Y[..., 1, 0], Y[..., 1, 1]
        ta, tb, tc, td = c * a - sn * cc, c * b - sn * d, sn * a + c * cc, sn * b + c * d
        Y[..., 0, 0], Y[..., 0, 1] = ta * c - tb * sn, ta * sn + tb * c
        Y[..., 1, 0], Y[..., 1, 1] = tc * c - td * sn, tc * sn + td * c
    return Y.reshape((len(pts),) + shape + (2, 2))


# --- the second derivation: nonlinear equations, linearized ------------------------------

def gfm_equations(inv: Inverter, point: ClassPoint, m: int):
    """The nonlinear state equations of one unit in the class frame with an order-``m``
    Pade delay, and their equilibrium at ``point``.

    Returns ``(f, x0, v0, names)``: ``dx/dt = f(x, v)`` (SI; ``v`` the port voltage, a
    real dq 2-vector, class frame), the equilibrium state and input. States:
    ``i1`` (d, q), ``vc``, ``i2``, the voltage PI's integrals ``z`` (unit frame),
    the delay's ``m`` states per axis (d, then q; none for ``Td = 0``), then
    ``pf, qf, delta`` (droop) or ``x, qf, delta`` (VSM, ``x = w - w0``).
    Every operation is analytic, so complex-step differentiation is exact; ``f`` also
    takes columns of states ``(n, k)`` and inputs ``(2, k)`` at once.
    """
    check_grid_forming(inv)
    gf = inv.gfm
    g = gf.gains(inv)
    L2p = inv.L2 + inv.LT
    w1 = TWO_PI * point.f1
    md = m if inv.Td > 0 else 0
    Ap, Bp, Cp, Dp = pade_realization(m) if md else (None, None, None, 1.0)
    ss = gfm_steady_state(inv, point)
    # set-points that make this point an equilibrium (the power flow's job to be consistent)
    P_set = ss.p + g.Kd * (w1 - g.w0)
    Q_set = ss.q + ((ss.E - g.E0) / g.nq if g.nq > 0 else 0.0)
    E_fix = ss.E if g.nq == 0 else None
    nr = 0 if gf.Rv_cutoff is None else 2                 # the high-pass's low-pass states
    nx = 8 + 2 * md + 3 + nr
    ipd, ipq, ip, ir = 8, 8 + md, 8 + 2 * md, 11 + 2 * md

    def rot(a, x):          # T(a) x for a 2-vector, complex-step safe
        c, s_ = np.cos(a), np.sin(a)
        return np.array([c * x[0] - s_ * x[1], s_ * x[0] + c * x[1]])

    def Jx(x):
        return np.array([-x[1], x[0]])

    def f(x, v):
        i1, vc, i2, z = x[0:2], x[2:4], x[4:6], x[6:8]
        delta = x[ip + 2]
        i1c, vcc, i2c = rot(-delta, i1), rot(-delta, vc), rot(-delta, i2)
        if gf.control == "droop":
            pf, qf = x[ip], x[ip + 1]
            w = g.w0 + g.Kd ** -1 * (P_set - pf)           # mp_si = 1 / Kd
        else:
            xw, qf = x[ip], x[ip + 1]
            w = g.w0 + xw
        E = E_fix if E_fix is not None else g.E0 + g.nq * (Q_set - qf)
        if nr:
            i2f = x[ir:ir + 2]
            ref = np.array([E + 0 * delta, 0 * delta]) - gf.Rv * (i2c - i2f)
        else:
            ref = np.array([E + 0 * delta, 0 * delta]) - gf.Rv * i2c
        err = ref - vcc
        i1ref = g.kpv * err + g.kiv * z + i2c
        u = g.kpc * (i1ref - i1c) + vcc
        cmd = rot(delta, u)                                # bus (class) frame, before the delay
        if md:
            pd, pq = x[ipd:ipd + md], x[ipq:ipq + md]
            dpd = (Ap @ pd + np.multiply.outer(Bp, cmd[0])) / inv.Td
            dpq = (Ap @ pq + np.multiply.outer(Bp, cmd[1])) / inv.Td
            vb = rot(ss.phid, np.array([Cp @ pd + Dp * cmd[0], Cp @ pq + Dp * cmd[1]]))
        else:
            vb = rot(ss.phid, cmd)
        di1 = (vb - vc - w1 * inv.L1 * Jx(i1)) / inv.L1
        dvc = (i1 - i2 - w1 * inv.Cf * Jx(vc)) / inv.Cf
        di2 = (vc - v - w1 * L2p * Jx(i2)) / L2p
        p = 1.5 * (vc[0] * i2[0] + vc[1] * i2[1])
        q = 1.5 * (vc[1] * i2[0] - vc[0] * i2[1])
        if gf.control == "droop":
            dpw = g.wf * (p - pf)
        else:
            dpw = (P_set - p - g.Kd * xw) / g.M
        dqf = g.wf * (q - qf)
        parts = [di1, dvc, di2, err]
        if md:
            parts += [dpd, dpq]
        parts += [np.array([dpw, dqf, w - w1])]
        if nr:
            parts += [g.wr * (i2c - i2f)]
        return np.concatenate(parts)

    # equilibrium
    x0 = np.zeros(nx)
    x0[0:2], x0[2:4], x0[4:6] = _vec(ss.i1), _vec(ss.vc), _vec(ss.i2)
    Tm = _turn(-ss.delta)
    u0 = Tm @ _vec(ss.vb_cmd)
    i1c, vcc, i2c = Tm @ _vec(ss.i1), Tm @ _vec(ss.vc), Tm @ _vec(ss.i2)
    i1ref = (u0 - vcc) / g.kpc + i1c
    x0[6:8] = (i1ref - i2c) / g.kiv
    if md:
        steady = -np.linalg.solve(Ap, Bp)                  # states per unit command
        cmd0 = _vec(ss.vb_cmd)
        x0[ipd:ipd + md], x0[ipq:ipq + md] = steady * cmd0[0], steady * cmd0[1]
    x0[ip] = ss.p if gf.control == "droop" else w1 - g.w0
    x0[ip + 1], x0[ip + 2] = ss.q, ss.delta
    if nr:
        x0[ir:ir + 2] = i2c
    names = ("i1d", "i1q", "vcd", "vcq", "i2d", "i2q", "zd", "zq") \
        + tuple(f"pd{j}" for j in range(md)) + tuple(f"pq{j}" for j in range(md)) \
        + (("pf",) if gf.control == "droop" else ("x",)) + ("qf", "delta") \
        + (("ifd", "ifq") if nr else ())
    return f, x0, np.array([point.U, 0.0]), names


def _jacobian(f, x0, v0, inputs: bool = True):
    """``A = df/dx``, ``B = df/dv`` at ``(x0, v0)`` by complex steps, all columns at once
    (``B`` None without ``inputs``: the poles need only ``A``)."""
    h = 1e-30
    sx = np.maximum(np.abs(x0), 1.0)
    X = x0[:, None] + 1j * h * np.diag(sx)
    A = f(X, v0[:, None].astype(complex)).imag / (h * sx[None, :])
    if not inputs:
        return A, None
    sv = abs(v0[0])
    V = v0[:, None] + 1j * h * sv * np.eye(2)
    B = f(np.repeat(x0[:, None], 2, axis=1).astype(complex), V).imag / (h * sv)
    return A, B


#: The grid-forming class's state space has the fields and methods of the PLL class's.
GFMStateSpace = DQStateSpace


def gfm_statespace(inv: Inverter, operating_point=None, delay: str = "pade4",
                   omega_ref: float | None = None, V_b: float | None = None, index: int = 0):
    """dq state space of one grid-forming unit, Pade delay (module docstring).

    The same per-unit form as :func:`impedance.dq_model.pll_statespace`
    (:class:`GFMStateSpace`, the fields and methods of
    :class:`impedance.statespace.DQStateSpace`: ``dx/dtau = A x + B v``, ``i = C x``,
    bus frame), so that :func:`impedance.dq_model.dq_population_poles` takes it.

    Parameters
    ----------
    inv : Inverter
        With ``gfm``.
    operating_point : OperatingPoint, ClassPoint or None
    delay : str, default "pade4"
        ``"pade1"`` ... ``"pade6"``.
    omega_ref, V_b : float, optional
        Time and voltage scales [rad/s, V]; default ``1 / sqrt(L1 Cf)`` and ``kpwm``.
    index : int
        Class of an OperatingPoint.
    """
    m = rational_delay_order(delay)
    pt = class_point(check_grid_forming(inv), operating_point, index)
    A_pu, B, sc, w, Vb, I_b = _per_unit(inv, pt, m, omega_ref, V_b)
    B_pu = B * Vb / sc[:, None] / w
    C = np.zeros((2, A_pu.shape[0]))
    C[0, 4] = C[1, 5] = 1.0
    C_pu = C * sc[None, :] / I_b
    if pt.angle:
        T = _turn(pt.angle)
        B_pu = B_pu @ T.T
        C_pu = T @ C_pu
    return GFMStateSpace(A=A_pu, B=B_pu, C=C_pu, omega_ref=w, V_b=Vb, I_b=I_b)


def _per_unit(inv, pt, m, omega_ref=None, V_b=None, inputs: bool = True):
    """``(A_pu, B, state scales, omega_ref, V_b, I_b)`` of :func:`gfm_statespace` (``B``
    in SI, None without ``inputs``)."""
    f, x0, v0, names = gfm_equations(inv, pt, m)
    A, B = _jacobian(f, x0, v0, inputs)
    w = 1.0 / math.sqrt(inv.L1 * inv.Cf) if omega_ref is None else float(omega_ref)
    Vb = inv.kpwm if V_b is None else float(V_b)
    I_b = Vb / (w * inv.L1)
    scale = {"ifd": I_b, "ifq": I_b, "i": I_b, "v": Vb, "z": Vb / w, "p": Vb, "pf": 1.5 * Vb * I_b,
             "qf": 1.5 * Vb * I_b, "x": w, "delta": 1.0}
    sc = np.array([scale["i"] if n[0] == "i" else scale["v"] if n[0] == "v"
                   else scale["z"] if n[0] == "z" else scale["p"] if n[:2] in ("pd", "pq")
                   else scale[n] for n in names])
    return (A * sc[None, :]) / sc[:, None] / w, B, sc, w, Vb, I_b


def _open_loop_rhp(inv: Inverter, point: ClassPoint, delay: str) -> int:
    """RHP eigenvalues of :func:`gfm_statespace` (Pade-6 for the exact delay): its ``A``
    alone, the same matrix and eigenvalues as ``gfm_statespace(...).eigenvalues()``."""
    A_pu, _, _, w, _, _ = _per_unit(inv, point, rational_delay_order(
        "pade6" if delay == "exact" else delay), inputs=False)
    ev = GFMStateSpace(A=A_pu, B=None, C=None, omega_ref=w, V_b=None, I_b=None).eigenvalues()
    return int(np.count_nonzero(ev.real > 0))


@dataclass(frozen=True)
class GFMPort(DQClassPort):
    """A grid-forming unit at its operating point as a dq admittance port.

    ``open_loop_rhp_poles``: the eigenvalues of :func:`gfm_statespace` in the
    right half plane (the unit alone on a stiff bus; Pade-6 for the exact delay):
    a grid-forming unit may be unstable on a stiff bus, so the count is not 0 by
    assumption.
    """
    inverter: Inverter
    point: ClassPoint
    delay: str = "exact"

    def __post_init__(self):
        check_grid_forming(self.inverter)
        self._check_point()

    @property
    def open_loop_rhp_poles(self) -> int:
        return _open_loop_rhp(self.inverter, self.point, self.delay)

    def response(self, s) -> np.ndarray:
        return gfm_response(self.inverter, s, self.point, self.delay)

    def features(self) -> tuple:
        """The loop bandwidths, the power filter, the LC resonances (and their
        frame-shifted images) [Hz]."""
        inv, gf = self.inverter, self.inverter.gfm
        out = [(gf.filter_cutoff, gf.filter_cutoff), (gf.voltage_bandwidth, gf.voltage_bandwidth),
               (gf.current_bandwidth, 0.5 * gf.current_bandwidth)]
        if gf.control == "vsm":
            g = gf.gains(inv)
            fv = g.Kd / (g.M * TWO_PI)
            out.append((fv, fv))
        for w in (1 / math.sqrt(inv.L1 * inv.Cf),
                  math.sqrt((inv.L1 + inv.L2 + inv.LT) / (inv.L1 * (inv.L2 + inv.LT) * inv.Cf))):
            fc = w / TWO_PI
            out += [(abs(fc - self.f1), 0.3 * fc), (fc + self.f1, 0.3 * fc)]
        return tuple(out)

    @staticmethod
    def _statespace(inverter, point, delay):
        return gfm_statespace(inverter, point, delay)


def gfm_port(inv: Inverter, operating_point=None, delay: str = "exact", index: int = 0) -> GFMPort:
    """:class:`GFMPort` of ``inv`` at its operating point."""
    return GFMPort(check_grid_forming(inv), class_point(inv, operating_point, index), delay)
