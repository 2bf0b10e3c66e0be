"""Time-domain simulation of the NONLINEAR inverter with its PLL (and dc link), the
third derivation of the dq model.

Model (stationary frame, complex space vectors ``x = x_alpha + j x_beta``,
amplitude-invariant: the balanced three-wire abc circuit without zero
sequence). One representative inverter of a class of ``N`` feeds the source
``E(t)`` through the grid ``R + s L`` that carries ``N`` times its current:

* LCL, eqs. 6-7 circuit: ``L1 i1' = v_inv - uc``, ``Cf uc' = i1 - i2``,
  ``(L2' + N L) i2' = uc - E - N R i2`` (``L2' = L2 + LT``; the bus node
  joins only inductors, so ``v = E + N R i2 + N L i2'`` is algebraic);
* PR control in the stationary frame, eq. 1, on ``e = i* - i2``:
  ``p1' = w0 p2``, ``p2' = -w0 p1 - 2 wi p2 + e``, output before the delay
  ``w = kpwm (kp e + 2 kr wi p2 - kd (i1 - i2))`` (capacitor-current damping);
* the delay: ``v_inv(t) = w(t - Td)``, a CONTINUOUS transport delay, exact:
  the step is ``h = Td / K`` with ``K`` whole and ``w`` is kept in a ring
  buffer. (Not a sampled controller: that would differ from the
  ``exp(-s Td)`` model by the sampler's aliasing and ZOH shape; the exact
  sampled-data model is :mod:`impedance.sampled`.)
* SRF-PLL, nonlinear: ``theta = w1 t + phi``, ``e_pll = Im(v e^{-j theta}) / |v|``
  (``PLL.measure == "terminal"``: ``v`` replaced by the terminal voltage
  ``(L2 v + LT uc) / (L2 + LT)``, the reference turned by its steady angle)
  (``sin`` of the angle error, amplitude-normalised, :mod:`impedance.pll`),
  ``phi' = 2 zeta wn e_pll + xi``, ``xi' = wn^2 e_pll``;
* the current reference, formed in the PLL frame and rotated by the PLL
  angle: ``i* = e^{j theta} (I* + delta)``, ``I*`` the constant set-point
  reference that gives the power-flow current ``I0`` at ``P``, ``Q`` (solved
  from this model's own phasor steady state, not from eqs. 6-9), ``delta``
  the dc-link PI output on the d-axis of the PLL frame (``0`` without a dc
  link): ``e^{j theta} delta`` lies along the voltage the PLL measures;
* dc link (optional): ``C Vdc Vdc' = P_pv - P_ac``,
  ``P_ac = 1.5 Re(v_inv conj(i1))``, the power the bridge delivers (the port's
  ``1.5 Re(v conj(i2))`` and the rate of the energy the filter stores,
  :mod:`impedance.dq_model`, step 7), ``P_pv = P`` (constant power) or
  ``I_pv Vdc`` with ``I_pv = P / Vdc_ref`` (constant current);
  ``delta = kp (Vdc - Vdc_ref) + zeta``, ``zeta' = ki (Vdc - Vdc_ref)``;
  the modulator divides by the measured ``Vdc`` (the ac side sees ``kpwm``
  fixed), as :func:`impedance.dq_admittance` assumes.
* PCC-voltage feed-forward (optional, :class:`impedance.pll.FeedForward`):
  ``w += g y`` with ``y = v`` (the port voltage, stationary frame) or the
  low-pass state ``y' = wc (v - y)``, a sixth state of the linear part, so it
  is delayed with the rest of the command.

Integration: the linear part (LCL, grid, PR) exactly over each step with its
inputs ``v_inv``, ``i*``, ``E`` linear between the step points (first-order
hold: error O(h^2) for signals near the LCL resonance); the PLL and dc-link
states by the two-step Adams-Bashforth rule (O(h^2)). Many runs
(frequencies, perturbation directions) advance together as columns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..powerflow import ClassPoint, OperatingPoint
from ..checks import COUNT_MAX, check_range
from ..parameters import Grid, Inverter, check_inverter
from ..errors import PVHostingError
from .controllers import first_order_hold, pll_error

__all__ = ["PLLSimulation", "simulate_pll", "dq_frequency_scan", "steady_reference"]

TWO_PI = 2 * np.pi
#: largest step [s]
H_MAX = 10e-6


def _matrices(inv: Inverter, N: float, grid: Grid):
    """Continuous ``A`` and input columns ``B = [v_inv, i*, E]`` of the linear part (SI)."""
    L2p = inv.L2 + inv.LT
    Lt, Rt = L2p + N * grid.L, N * grid.R
    A = np.zeros((5, 5))
    A[0, 1] = -1 / inv.L1
    A[1, 0], A[1, 2] = 1 / inv.Cf, -1 / inv.Cf
    A[2, 1], A[2, 2] = 1 / Lt, -Rt / Lt
    A[3, 4] = inv.omega_0
    A[4, 3], A[4, 4], A[4, 2] = -inv.omega_0, -2 * inv.omega_i, -1.0
    B = np.zeros((5, 3))
    B[0, 0] = 1 / inv.L1
    B[4, 1] = 1.0
    B[2, 2] = -1 / Lt
    kpwm = inv.kpwm
    cx = kpwm * np.array([-inv.kd, 0.0, inv.kd - inv.kp, 0.0, 2 * inv.kr * inv.omega_i])
    cr = kpwm * inv.kp                      # w = cx.x + cr i*
    # bus voltage v = E + N R i2 + N L (uc - E - N R i2) / Lt = vx.x + ve E
    vx = np.array([0.0, N * grid.L / Lt, Rt - N * grid.L * Rt / Lt, 0.0, 0.0])
    ve = 1.0 - N * grid.L / Lt
    ce = 0.0                                # w = cx.x + cr i* + ce E
    ff = inv.feedforward
    if ff is not None and ff.gain != 0:
        if ff.cutoff is None:               # w += g v
            cx = cx + ff.gain * vx
            ce = ff.gain * ve
        else:                               # w += g y, y' = wc (v - y): a sixth state
            wc = ff.omega_c
            A = np.pad(A, ((0, 1), (0, 1)))
            B = np.pad(B, ((0, 1), (0, 0)))
            A[5, :5], A[5, 5] = wc * vx, -wc
            B[5, 2] = wc * ve
            cx, vx = np.append(cx, ff.gain), np.append(vx, 0.0)
    return A, B, cx, cr, vx, ve, ce


def steady_reference(inv: Inverter, I0: complex, E: complex, N: float = 1.0,
                     grid: Grid | None = None, f1: float = 50.0):
    """The set-point reference ``I*`` [A] that holds ``i2 = I0`` against the source
    phasor ``E`` [V], and the steady state (phasors at ``t = 0``), from this
    module's own equations at ``s = j w1`` with the exact delay."""
    grid = Grid(L=0.0) if grid is None else grid
    A, B, cx, cr, _, _, ce = _matrices(inv, N, grid)
    w1 = TWO_PI * f1
    d = np.exp(-1j * w1 * inv.Td)
    S = 1j * w1 * np.eye(A.shape[0]) - A - np.outer(B[:, 0] * d, cx)
    a = np.linalg.solve(S, B[:, 0] * d * cr + B[:, 1])      # X per unit I*
    b = np.linalg.solve(S, B[:, 2] + B[:, 0] * d * ce)       # X per unit E
    Istar = (I0 - b[2] * E) / a[2]
    X = a * Istar + b * E
    return complex(Istar), X, complex(cx @ X + cr * Istar + ce * E)


@dataclass(frozen=True)
class PLLSimulation:
    """Result of :func:`simulate_pll`.

    Attributes
    ----------
    time : ndarray, shape (n,)
        [s]
    current : ndarray of complex, shape (M, n)
        Inverter current ``i_d + j i_q`` in the frame rotating at ``w1`` with
        its d-axis on the steady bus voltage [A].
    voltage : ndarray of complex, shape (M, n)
        Port (bus) voltage in that frame [V].
    angle : ndarray, shape (M, n)
        PLL angle error ``theta - w1 t`` [rad].
    vdc : ndarray, shape (M, n) or None
        DC-link voltage [V] (with a dc link).
    I0 : complex
        Steady-state current in that frame [A].
    step : float
        Integration step [s].
    """
    time: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    angle: np.ndarray
    vdc: np.ndarray | None
    I0: complex
    step: float


def simulate_pll(inv: Inverter, point, duration: float, count: float = 1.0,
                 grid: Grid | None = None, perturbation=None, kick: float = 0.0,
                 step: float = 7.5e-6, decimate: int = 1) -> PLLSimulation:
    """Simulate the nonlinear model (module docstring) from its steady state.

    Parameters
    ----------
    inv : Inverter
        With ``Td > 0``; ``pll`` and ``dc_link`` optional.
    point : OperatingPoint or ClassPoint
        Power flow of the population (class 0 of an OperatingPoint; its bus
        voltage ``U`` and, with a grid, source voltage).
    duration : float
        [s], in (0, 10].
    count : float, default 1
        Inverters ``N`` that the representative one stands for on ``grid``.
    grid : Grid, optional
        Default none: a stiff bus (the source is the bus).
    perturbation : callable, optional
        ``perturbation(t) -> complex array (M,)``: added to the source in the
        rotating frame [V] (``E(t) = e^{j w1 t} (E0 + perturbation(t))``);
        ``M`` runs advance together.
    kick : float, default 0
        Initial PLL angle offset [rad] (to excite the modes).
    step : float, default 7.5e-6
        Largest step [s]; the step used is ``Td / ceil(Td / step)``.
    decimate : int, default 1
        Keep every ``decimate``-th point.
    """
    check_inverter(inv, "inv")
    if inv.Td <= 0:
        raise PVHostingError(f"Td must be positive for the delay buffer [s], got {inv.Td!r}")
    duration = check_range("duration", duration, "s", 10.0, low_open=True)
    step = check_range("step", step, "s", H_MAX, low_open=True)
    count = check_range("count", count, "1", COUNT_MAX, low_open=True)
    if isinstance(point, OperatingPoint):
        if len(point) != 1:
            raise PVHostingError(f"point must hold one class (no feeders), got {len(point)}")
        pt, E0 = point[0], point.source
    elif isinstance(point, ClassPoint):
        pt, E0 = point, None
    else:
        raise PVHostingError(f"point must be an OperatingPoint or ClassPoint, got {type(point).__name__}")
    grid = Grid(L=0.0) if grid is None else grid
    if E0 is None or (grid.L == 0 and grid.R == 0):
        E0 = complex(pt.U)
    f1 = pt.f1
    w1 = TWO_PI * f1
    K = int(math.ceil(inv.Td / step - 1e-9))
    h = inv.Td / K
    n = int(math.ceil(duration / h))
    A, B, cx, cr, vx, ve, ce = _matrices(inv, count, grid)
    P, G0, G1 = first_order_hold(A, B, h)
    I0 = complex(pt.current)                    # bus angle 0: class frame = bus frame
    Istar, X, W = steady_reference(inv, I0, E0, count, grid, f1)
    pert = (lambda t: np.zeros(1, complex)) if perturbation is None else perturbation
    M = np.atleast_1d(pert(0.0)).size
    x = np.repeat(X[:, None], M, axis=1).astype(complex)
    buf = np.empty((K + 1, M), dtype=complex)      # w at steps k-K .. k (ring)
    for j in range(K + 1):                         # steady past: w(t) = W e^{j w1 t}
        buf[(-j) % (K + 1)] = W * np.exp(-1j * w1 * j * h)
    pll, dc = inv.pll, inv.dc_link
    L2p = inv.L2 + inv.LT
    terminal = pll is not None and pll.measure == "terminal" and inv.LT > 0
    # the PLL's steady angle: on the measured voltage (the port, or the terminal
    # (L2 v + LT uc) / (L2 + LT) of this model's own steady state)
    phi_t = float(np.angle((inv.L2 * (vx @ X + ve * E0) + inv.LT * X[1]) / L2p)) \
        if terminal else 0.0
    Istar_pll = Istar * np.exp(-1j * phi_t)
    phi = np.full(M, float(kick) + phi_t)
    xi = np.zeros(M)
    if pll is not None:
        a1, a2 = 2 * pll.damping * pll.omega_n, pll.omega_n**2
    if dc is not None:
        Vref = inv.Vdc if dc.Vdc_ref is None else dc.Vdc_ref
        vdc = np.full(M, Vref)
        zeta = np.zeros(M)
        P_pv = (pt.power.real if dc.source == "power" else None)
        I_pv = pt.power.real / Vref
    keep = np.arange(0, n + 1, decimate)
    out_i = np.empty((M, keep.size), complex)
    out_v = np.empty((M, keep.size), complex)
    out_a = np.empty((M, keep.size))
    out_dc = np.empty((M, keep.size)) if dc is not None else None
    rot_step = np.exp(1j * w1 * h)
    rot = 1.0 + 0j
    Et = E0 + np.asarray(pert(0.0), complex)
    prev = None

    def derivs(xk, Ek, rotk, phik, xik, vdck, vinvk):
        v = vx @ xk + ve * Ek                       # stationary bus voltage
        out = []
        if pll is not None:
            vm = (inv.L2 * v + inv.LT * xk[1]) / L2p if terminal else v
            e = pll_error(vm, rotk, phik)
            out += [a1 * e + xik, a2 * e]
        if dc is not None:
            pac = 1.5 * (vinvk * np.conj(xk[0])).real     # the bridge's power
            ppv = P_pv if P_pv is not None else I_pv * vdck
            out += [(ppv - pac) / (dc.C * vdck), dc.ki * (vdck - Vref)]
        return v, out

    def reference(phik, rotk, vdck, zetak):
        delta = 0.0 if dc is None else dc.kp * (vdck - Vref) + zetak
        return rotk * np.exp(1j * phik) * (Istar_pll + delta)

    vdc_k = vdc if dc is not None else None
    zeta_k = zeta if dc is not None else None
    E_k = rot * Et
    istar_k = reference(phi, rot, vdc_k, zeta_k)
    j_out = 0
    for k in range(n + 1):
        v, f = derivs(x, E_k, rot, phi, xi, vdc_k, buf[(k - K) % (K + 1)])   # v_inv(t_k)
        if j_out < keep.size and k == keep[j_out]:
            c = np.conj(rot)
            out_i[:, j_out] = x[2] * c
            out_v[:, j_out] = v * c
            out_a[:, j_out] = phi
            if dc is not None:
                out_dc[:, j_out] = vdc_k
            j_out += 1
        if k == n:
            break
        # PLL and dc link: Adams-Bashforth 2 (Euler on the first step)
        if f:
            g = f if prev is None else [1.5 * a - 0.5 * b for a, b in zip(f, prev)]
            prev = f
            i = 0
            if pll is not None:
                phi, xi = phi + h * g[0], xi + h * g[1]
                i = 2
            if dc is not None:
                vdc_k, zeta_k = vdc_k + h * g[i], zeta_k + h * g[i + 1]
        rot = rot * rot_step
        t1 = (k + 1) * h
        E1 = rot * (E0 + np.asarray(pert(t1), complex))
        istar1 = reference(phi, rot, vdc_k, zeta_k)
        u0 = np.stack([buf[(k + 1 - K - 1) % (K + 1)], istar_k, E_k])   # v_inv(t_k) = w_{k-K}
        u1 = np.stack([buf[(k + 1 - K) % (K + 1)], istar1, E1])
        x = P @ x + G0 @ u0 + G1 @ u1
        buf[(k + 1) % (K + 1)] = cx @ x + cr * istar1 + ce * E1
        E_k, istar_k = E1, istar1
    return PLLSimulation(time=keep * h, current=out_i, voltage=out_v, angle=out_a, vdc=out_dc,
                         I0=I0, step=h)


def dq_frequency_scan(inv: Inverter, point, frequency, amplitude: float = 0.01,
                      settle: float = 0.3, periods: int = 1, step: float = 7.5e-6) -> np.ndarray:
    """The 2 x 2 dq admittance ``Y = -di/dv`` [S] of the simulated nonlinear model on a
    stiff bus: a small sinusoid ``amplitude U cos(2 pi f t)`` in d, then in q, at each
    frequency (all runs in one vectorised simulation), Fourier coefficients of ``i``
    and ``v`` over whole periods after ``settle`` [s].

    Parameters
    ----------
    inv : Inverter
    point : ClassPoint or OperatingPoint
        The steady state (bus voltage ``U`` and current).
    frequency : array_like
        dq-frame frequencies [Hz], > 0.
    amplitude : float, default 0.01
        Of the perturbation, relative to ``U`` [-].
    settle : float, default 0.3
        Time left for the start-up transient [s] (the slowest closed-loop mode
        of the paper's inverter decays at about 16 1/s: the PR resonance).
    periods : int, default 1
        Periods of the lowest frequency in the Fourier window.

    Returns
    -------
    ndarray of complex, shape (n, 2, 2)
    """
    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise PVHostingError("frequency must be a 1-D array of positive finite values [Hz]")
    amplitude = check_range("amplitude", amplitude, "-", 0.5, low_open=True)
    pt = point[0] if isinstance(point, OperatingPoint) else point
    cp = ClassPoint(U=pt.U, current=pt.current, angle=0.0, f1=pt.f1)
    delta = amplitude * pt.U
    w = TWO_PI * f
    # runs: d at each frequency, q at each frequency, and one unperturbed run whose
    # response (the start-up transient of the discretised steady state) is subtracted
    dirs = np.concatenate([np.ones(f.size), 1j * np.ones(f.size), [0.0]])
    ww = np.concatenate([w, w, [0.0]])
    window = periods / f.min()
    cycles = f * window
    if np.any(np.abs(cycles - np.rint(cycles)) > 1e-9):
        raise PVHostingError(f"frequency must be whole multiples of min(frequency) / periods "
                         f"= {1 / window:g} Hz (whole periods in one Fourier window), got {f!r}")
    pert = lambda t: delta * dirs * np.cos(ww * t)                  # noqa: E731
    sim = simulate_pll(inv, cp, settle + window, perturbation=pert, step=step)
    t = sim.time
    sel = t >= t[-1] - window - 1e-12
    t, i, v = t[sel], sim.current[:, sel], sim.voltage[:, sel]
    # trapezoid-free rectangle rule over whole periods: drop the last point
    t, i, v = t[:-1], i[:, :-1] - i[-1, :-1], v[:, :-1] - v[-1, :-1]
    ph = np.exp(-1j * ww[:, None] * t[None, :])

    def coef(x):
        return 2 * np.mean(x * ph, axis=1)

    Id, Iq = coef(i.real), coef(i.imag)
    Vd, Vq = coef(v.real), coef(v.imag)
    nf = f.size
    Imat = np.stack([np.stack([Id[:nf], Id[nf:2 * nf]], -1), np.stack([Iq[:nf], Iq[nf:2 * nf]], -1)], -2)
    Vmat = np.stack([np.stack([Vd[:nf], Vd[nf:2 * nf]], -1), np.stack([Vq[:nf], Vq[nf:2 * nf]], -1)], -2)
    return -Imat @ np.linalg.inv(Vmat)          # columns: the d run, the q run
