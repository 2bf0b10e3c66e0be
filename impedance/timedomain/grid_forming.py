"""Time-domain simulation of the NONLINEAR grid-forming inverter with a SAMPLED
controller, the third derivation of its dq admittance (:mod:`impedance.gfm_model`).

Model (stationary frame, complex space vectors, amplitude-invariant):

* the LCL on a stiff bus: ``L1 i1' = vb - vc``, ``Cf vc' = i1 - i2``,
  ``(L2 + LT) i2' = vc - v(t)``, integrated exactly over sub-steps of the
  sampling period (``vb`` held, ``v`` linear between sub-steps);
* a digital controller sampled at ``Ts = Td / 1.5`` (the paper's 1.5 Ts delay:
  one period of computation, half a period of the zero-order hold): at
  ``t_k = k Ts`` it samples ``i1``, ``vc``, ``i2``, turns them by ``-theta_k``,
  runs the loops of :mod:`impedance.gfm` (the voltage PI and the angle as
  trapezoidal integrators, the power filters and the virtual resistance's
  high-pass as exact first-order steps) and computes ``u_k``; the bridge holds
  ``e^{j (theta_k + 1.5 w0 Ts)} u_k`` over ``[t_{k+1}, t_{k+2})`` (averaged
  modulator, no switching ripple);
* the powers ``p = 1.5 Re(vc conj(i2))``, ``q = 1.5 Im(vc conj(i2))`` from the
  samples, nonlinear, and ``theta`` nonlinear (``cos``, ``sin`` of the true
  angle).

No equation is shared with the analytic model or the state space: the
frequency scan (:func:`gfm_frequency_scan`) measures ``Y = -di/dv`` from the
Fourier coefficients of the simulated current. The sampled controller differs
from the continuous ``exp(-s Td)`` model by the zero-order hold's
``sinc(w Ts / 2)`` and by the discrete integrators: about ``(w Ts)^2 / 24``, a few
1e-4 at 1 kHz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ..checks import check_range
from ..errors import PVHostingError
from ..gfm_model import check_grid_forming, class_point, gfm_steady_state
from ..powerflow import ClassPoint, OperatingPoint
from .controllers import GridFormingController, first_order_hold

__all__ = ["GFMSimulation", "simulate_gfm", "gfm_frequency_scan"]

TWO_PI = 2 * np.pi


@dataclass(frozen=True, eq=False)
class GFMSimulation:
    """Result of :func:`simulate_gfm`.

    Attributes
    ----------
    time : ndarray
        The samples and the middles of the sampling periods [s].
    current, voltage : ndarray, shape (runs, time)
        Port current and voltage in the frame rotating at ``f1`` (class frame) [A, V].
    frequency : ndarray, shape (runs, samples)
        The unit's angular frequency at each sample [rad/s].
    """
    time: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    frequency: np.ndarray


def simulate_gfm(inv, point, duration: float, perturbation=None, substeps: int = 8,
                 ramp: float = 0.0) -> GFMSimulation:
    """Simulate one grid-forming unit on a stiff bus at its operating point.

    Parameters
    ----------
    inv : Inverter
        With ``gfm`` and ``Td > 0`` (``Ts = Td / 1.5``).
    point : ClassPoint or OperatingPoint
        The steady state (port voltage ``U`` on the d-axis, current).
    duration : float
        [s].
    perturbation : callable, optional
        ``t -> (n, runs)`` complex dq perturbation of the port voltage [V]
        (class frame), broadcasting over an array ``t`` of shape ``(n, 1)``;
        default none, one run.
    substeps : int, default 8
        Circuit steps per sampling period (even; the port voltage is linear between them).
    ramp : float, default 0
        The perturbation rises as ``sin^2`` over this time [s] (fewer start-up
        transients of the slow power-loop modes).
    """
    check_grid_forming(inv)
    if inv.Td <= 0:
        raise PVHostingError("the sampled simulation needs Td > 0 [s] (Ts = Td / 1.5), got 0")
    duration = check_range("duration", duration, "s", 100.0, low_open=True)
    pt = class_point(inv, point)
    pt = ClassPoint(U=pt.U, current=pt.current, angle=0.0, f1=pt.f1)
    ss = gfm_steady_state(inv, pt)
    Ts = inv.Td / 1.5
    h = Ts / int(substeps)
    w1 = TWO_PI * pt.f1
    L2p = inv.L2 + inv.LT
    A = np.array([[0, -1 / inv.L1, 0], [1 / inv.Cf, 0, -1 / inv.Cf], [0, 1 / L2p, 0]])
    B = np.array([[1 / inv.L1, 0], [0, 0], [0, -1 / L2p]])
    P, G0, G1 = first_order_hold(A, B, h)
    M = int(substeps)
    half = M // 2
    # one sampling period (and its middle) at once: x+ = Pk x + gb vb + Wv @ v(substep points)
    def span(n):
        Pk, gb, Wv = np.eye(3), np.zeros(3), np.zeros((3, M + 1))
        for m in range(n):
            Pk, gb, Wv = P @ Pk, P @ gb + G0[:, 0] + G1[:, 0], P @ Wv
            Wv[:, m] += G0[:, 1]
            Wv[:, m + 1] += G1[:, 1]
        return Pk, gb, Wv
    P_full, gb_full, Wv_full = span(M)
    P_half, gb_half, Wv_half = span(half)
    runs = 1 if perturbation is None else np.size(perturbation(0.0))
    pert = (lambda t: np.zeros(np.shape(t)[:1] + (runs,))) if perturbation is None else perturbation

    def port(t):                                    # stationary-frame port voltage, (len(t), runs)
        t = np.asarray(t, dtype=float)[:, None]
        r = np.ones_like(t) if ramp <= 0 else np.sin(0.5 * np.pi * np.minimum(t / ramp, 1.0)) ** 2
        return np.exp(1j * w1 * t) * (pt.U + r * pert(t))

    # initial state: the continuous model's steady state (the sampled one differs
    # slightly; callers subtract an unperturbed run)
    x = np.tile(np.array([ss.i1, ss.vc, ss.i2])[:, None], (1, runs)).astype(complex)
    ctrl = GridFormingController(inv, ss, runs, Ts)
    # the bridge voltage of the first hold interval: the steady one
    held = [ctrl.initial_bridge]
    n_samples = int(round(duration / Ts))
    times = np.arange(2 * n_samples + 1) * (0.5 * Ts)
    cur = np.empty((runs, times.size), dtype=complex)
    vol = np.empty((runs, times.size), dtype=complex)
    freq = np.empty((runs, n_samples))
    sub = np.arange(M + 1) * h
    cur[:, 0] = x[2]
    vol[:, 0] = port([0.0])[0]
    for k in range(n_samples):
        tk = k * Ts
        # --- controller at t_k
        bridge, freq[:, k] = ctrl.sample(tk, x[0], x[1], x[2])
        held.append(bridge)
        # --- circuit over [t_k, t_{k+1}) with the bridge voltage held
        vb = held.pop(0)
        vs = port(tk + sub)                         # (M + 1, runs)
        x_mid = P_half @ x + np.outer(gb_half, vb) + Wv_half @ vs
        x = P_full @ x + np.outer(gb_full, vb) + Wv_full @ vs
        for j, (xx, tt, vv) in enumerate(((x_mid, tk + 0.5 * Ts, vs[half]),
                                          (x, tk + Ts, vs[M]))):
            back = np.exp(-1j * w1 * tt)
            cur[:, 2 * k + 1 + j] = xx[2] * back
            vol[:, 2 * k + 1 + j] = vv * back
    return GFMSimulation(time=times, current=cur, voltage=vol, frequency=freq)


def gfm_frequency_scan(inv, point, frequency, amplitude: float = 0.01, settle: float = 1.0,
                       periods: int = 1, substeps: int = 8, ramp: float = 0.2) -> np.ndarray:
    """The 2 x 2 dq admittance ``Y = -di/dv`` [S] of the simulated sampled nonlinear unit
    on a stiff bus (class frame): a sinusoid ``amplitude U cos(2 pi f t)`` in d, then
    in q, at each frequency (one vectorised simulation, with an unperturbed run
    subtracted), Fourier coefficients over whole periods after ``settle`` [s].

    Parameters
    ----------
    inv : Inverter
        With ``gfm``.
    point : ClassPoint or OperatingPoint
    frequency : array_like
        dq-frame frequencies [Hz], > 0, whole multiples of ``min(frequency) / periods``.
    amplitude : float, default 0.01
        Relative to ``U`` [-].
    settle : float, default 1
        Time for the transients of the slow power-loop modes [s].
    periods : int, default 1
    substeps : int, default 8
    ramp : float, default 0.2
        Rise time of the perturbation [s].

    Returns
    -------
    ndarray of complex, shape (n, 2, 2)
    """
    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise PVHostingError("frequency must be a 1-D array of positive finite values [Hz]")
    amplitude = check_range("amplitude", amplitude, "-", 0.5, low_open=True)
    pt = point[0] if isinstance(point, OperatingPoint) else class_point(inv, point)
    window = periods / f.min()
    cycles = f * window
    if np.any(np.abs(cycles - np.rint(cycles)) > 1e-9):
        raise PVHostingError(f"frequency must be whole multiples of min(frequency) / periods "
                             f"= {1 / window:g} Hz, got {f!r}")
    delta = amplitude * pt.U
    dirs = np.concatenate([np.ones(f.size), 1j * np.ones(f.size), [0.0]])
    ww = np.concatenate([TWO_PI * f, TWO_PI * f, [0.0]])
    Ts = inv.Td / 1.5
    duration = math.ceil((settle + window) / Ts) * Ts
    sim = simulate_gfm(inv, pt, duration, lambda t: delta * dirs * np.cos(ww * t),
                       substeps=substeps, ramp=ramp)
    t = sim.time
    sel = t >= t[-1] - window - 1e-12
    t, i, v = t[sel][:-1], sim.current[:, sel][:, :-1], sim.voltage[:, sel][:, :-1]
    i, v = i - i[-1], v - v[-1]
    ph = np.exp(-1j * ww[:, None] * t[None, :])

    def coef(x):
        return 2 * np.mean(x * ph, axis=1)

    Id, Iq, Vd, Vq = coef(i.real), coef(i.imag), coef(v.real), coef(v.imag)
    nf = f.size
    Imat = np.stack([np.stack([Id[:nf], Id[nf:2 * nf]], -1),
                     np.stack([Iq[:nf], Iq[nf:2 * nf]], -1)], -2)
    Vmat = np.stack([np.stack([Vd[:nf], Vd[nf:2 * nf]], -1),
                     np.stack([Vq[:nf], Vq[nf:2 * nf]], -1)], -2)
    return -Imat @ np.linalg.inv(Vmat)
