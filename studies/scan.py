"""A frequency scan of the digital loop, taken on the time-domain circuit simulator.

What a scan tool does on an EMT model or a test bench, here on the independent
sampled-data circuit of :mod:`impedance.circuit_sim` (circuit laws integrated
exactly between samples, the PR controller as difference equations, the
delayed zero-order hold as a queue of commands): one inverter on a stiff bus,
a small voltage perturbation ``u(t) = eps exp(j w t)`` added at the bus, the
simulation run until the transient has died out, and the Fourier coefficient
of the grid-side current at ``w`` over one sampling period of the steady
state, ``I(w) = (1/Ts) int i2(t) exp(-j w t) dt``; the admittance is
``Y(w) = -I(w) / eps`` (``i2`` flows into the bus, ``Y_pv`` of eq. 7 is the
Norton admittance seen from it). The model is linear, so a complex
exponential stands for the pair of real sinusoids a bench would inject.

A sampled system answers a perturbation at ``w`` with every ``w + k 2 pi/Ts``
(the samples alias); the scan measures the response at the perturbation
frequency only, as a scan tool does, and only below ``f_s/2``.

How it runs. The bus voltage is one more state (``du/dt = j w u``), so each
piece between switching instants is integrated exactly by ``expm``; the
one-period map ``Psi(w)`` of the whole loop is built by stepping unit
vectors, and ``2**k`` periods are stepped at once by repeated squaring (equal
to stepping one period at a time to round-off, as :func:`impedance.circuit_sim.propagate`).
The frequencies are sliced into ten batches (progress is reported after each),
never looped over one by one. Before any of it the one-period map of the loop
alone is checked: a growing mode (the inverter unstable on a stiff bus) has no
steady state to measure.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from impedance import Grid, Inverter, Scan
from impedance.errors import PVHostingError
from impedance.sampled import sampling_period
from impedance.timedomain.circuit import CircuitMap

__all__ = ["time_domain_scan"]

TWO_PI = 2 * np.pi


def _step(cm: CircuitMap, pieces, Z):
    """One sampling period of the circuit with its controller, states ``Z`` (F, n, c)
    complex; the last state is the bus voltage ``u`` (integrated in ``pieces``)."""
    out = np.zeros_like(Z)
    inv = cm.groups[0][0]
    i1, i2 = Z[:, 0], Z[:, 2]
    e, ic = -i2, i1 - i2
    p = cm.pr_at
    e1, e2, r1, r2 = Z[:, p], Z[:, p + 1], Z[:, p + 2], Z[:, p + 3]
    b0, b2, a1, a2 = cm.pr[0]
    r = b0 * e + b2 * e2 - a1 * r1 - a2 * r2
    c = inv.kpwm * (inv.kp * e + r - inv.kd * ic)
    out[:, p], out[:, p + 1], out[:, p + 2], out[:, p + 3] = e, e1, r, r1
    d, _ = cm.delays[0]
    q = cm.queue_at[0]
    queue = np.concatenate([c[:, None], Z[:, q:q + d + 1]], axis=1)
    out[:, q:q + d + 1] = queue[:, :d + 1]
    old, new = queue[:, d + 1], queue[:, d]
    x = np.concatenate([Z[:, :3], old[:, None], Z[:, -1:]], axis=1)     # (i1, uc, i2, v, u)
    for switch, E in pieces:
        if switch:
            x[:, 3] = new
        x = E @ x
    out[:, :3], out[:, -1] = x[:, :3], x[:, 4]
    return out


def time_domain_scan(inverter: Inverter, frequency, Ts: float | None = None,
                     periods_log2: int = 17, substeps: int = 64, progress=None) -> Scan:
    """Admittance scan of one inverter by time-domain simulation (module docstring).

    Parameters
    ----------
    inverter : Inverter
        ``LT`` included; ``Td >= Ts/2``.
    frequency : array_like of float
        Perturbation frequencies [Hz], increasing, in ``(0, f_s/2)``.
    Ts : float, optional
        Sampling period [s]; default the plant's (:func:`impedance.sampled.sampling_period`).
    periods_log2 : int, default 17
        ``2**periods_log2`` sampling periods are simulated before the measurement
        (6.6 s at 50 us: the PR resonance's transient decays like ``exp(-omega_i t)``).
    substeps : int, default 64
        Points per switching piece of the measured period (Simpson's rule).
    progress : callable, optional
        ``progress(done, total)`` after each tenth of the frequencies.

    Returns
    -------
    Scan
        ``kind="admittance"``, ``frame="siso"`` [S], ``open_loop_rhp_poles=0``:
        the loop's one-period map is checked first, and an inverter unstable
        alone (a growing mode, which no steady state would follow) is a
        ``ValueError`` that names the delay and the mode's frequency.
    """
    if not isinstance(inverter, Inverter):
        raise PVHostingError(f"inverter must be an Inverter, got {type(inverter).__name__}")
    Ts = sampling_period(Ts)
    f = np.asarray(frequency, dtype=float)
    if f.ndim != 1 or f.size < 2 or not np.all(np.isfinite(f)) or np.any(f <= 0) \
            or np.any(f >= 0.5 / Ts) or np.any(np.diff(f) <= 0):
        raise PVHostingError(f"frequency must be an increasing 1-D array of at least 2 frequencies "
                         f"in (0, f_s/2 = {0.5 / Ts:g}) [Hz]")
    if not (isinstance(periods_log2, int) and 1 <= periods_log2 <= 24):
        raise PVHostingError(f"periods_log2 must be a whole number in [1, 24], got {periods_log2!r}")
    if not (isinstance(substeps, int) and substeps >= 2 and substeps % 2 == 0):
        raise PVHostingError(f"substeps must be an even whole number >= 2, got {substeps!r}")
    cm = CircuitMap([(inverter, 1.0)], Grid(L=0.0), Ts)     # stiff bus: u_bus = 0 in A
    growing = _growing_modes(cm, inverter, Ts)
    if growing.size:
        fastest = growing[np.argmax(np.abs(growing))]
        f_mode = abs(np.angle(fastest)) / (TWO_PI * Ts)
        raise PVHostingError(f"the {inverter.Td * 1e6:g} us inverter is unstable alone on a stiff bus "
                         f"(its sampled loop has {growing.size} growing modes, the fastest near "
                         f"{f_mode:.4g} Hz, growing at {np.log(abs(fastest)) / Ts:.3g} 1/s): a "
                         "time-domain scan never reaches a steady state; scan its model instead, "
                         "which records the open-loop RHP poles")
    chunks = np.array_split(np.arange(f.size), min(10, f.size))
    I = np.empty(f.size, dtype=complex)
    done = 0
    for idx in chunks:
        I[idx] = _current_response(cm, inverter, f[idx], Ts, periods_log2, substeps)
        done += idx.size
        if progress is not None:
            progress(done, f.size)
    return Scan(f, -I, "admittance", "siso", open_loop_rhp_poles=0)


def _growing_modes(cm: CircuitMap, inverter: Inverter, Ts: float) -> np.ndarray:
    """Eigenvalues ``z`` with ``|z| > 1`` of the one-period map of the loop on a stiff
    bus (the bus-voltage state, which only drives the loop, left out)."""
    A, B = cm._continuous()
    G = np.zeros((1, 5, 5), dtype=complex)
    G[:, :3, :3], G[:, :3, 3] = A, B[:, 0]
    cuts = sorted({mu for _, mu in cm.delays if mu > 0} | {0.0})
    spans = list(zip(cuts, cuts[1:] + [1.0]))
    pieces = [([0] if a == cm.delays[0][1] else [], expm(G * (b - a) * Ts)) for a, b in spans]
    n = cm.n + 1
    Psi = _step(cm, pieces, np.eye(n, dtype=complex)[None].copy())[0, :-1, :-1]
    z = np.linalg.eigvals(Psi)
    return z[np.abs(z) > 1 + 1e-9]


def _current_response(cm: CircuitMap, inverter: Inverter, f: np.ndarray, Ts: float,
                      periods_log2: int, substeps: int) -> np.ndarray:
    """Fourier coefficient ``I(w)`` [A per V] of ``i2`` at each of ``f`` [Hz] (one batch)."""
    A, B = cm._continuous()
    L2 = inverter.L2 + inverter.LT
    w = TWO_PI * f
    F = f.size
    # augmented generator of (i1, uc, i2, v, u): du/dt = j w u, di2/dt += -u / L2'
    G = np.zeros((F, 5, 5), dtype=complex)
    G[:, :3, :3], G[:, :3, 3] = A, B[:, 0]
    G[:, 2, 4] = -1.0 / L2
    G[:, 4, 4] = 1j * w
    cuts = sorted({mu for _, mu in cm.delays if mu > 0} | {0.0})
    spans = list(zip(cuts, cuts[1:] + [1.0]))
    pieces = [([0] if a == cm.delays[0][1] else [], expm(G * (b - a) * Ts)) for a, b in spans]
    n = cm.n + 1                                            # the loop's states and u
    Psi = _step(cm, pieces, np.broadcast_to(np.eye(n, dtype=complex), (F, n, n)).copy())
    for _ in range(periods_log2):
        Psi = Psi @ Psi
    z0 = np.zeros((F, n, 1), dtype=complex)
    z0[:, -1, 0] = 1.0                                      # eps = 1 (linear model)
    z = (Psi @ z0)[:, :, 0]
    # the measured period: i2(t) exp(-j w t) by Simpson's rule on each piece
    t0 = (2 ** periods_log2) * Ts
    acc = np.zeros(F, dtype=complex)
    inv = cm.groups[0][0]
    zz = _step(cm, [(s, np.eye(5)) for s, _ in pieces], z[:, :, None])[:, :, 0]  # controller only
    c_old = z[:, cm.queue_at[0] + cm.delays[0][0]]
    c_new = zz[:, cm.queue_at[0]] if cm.delays[0][0] == 0 else z[:, cm.queue_at[0] + cm.delays[0][0] - 1]
    x = np.stack([z[:, 0], z[:, 1], z[:, 2], c_old, z[:, -1]], axis=1)
    del inv
    for (switch, _), (a, b) in zip(pieces, spans):
        if switch:
            x[:, 3] = c_new
        h = (b - a) * Ts / substeps
        E = expm(G * h)
        vals = [x[:, 2] * np.exp(-1j * w * (t0 + a * Ts))]
        for k in range(1, substeps + 1):
            x = (E @ x[:, :, None])[:, :, 0]
            vals.append(x[:, 2] * np.exp(-1j * w * (t0 + a * Ts + k * h)))
        v = np.stack(vals, axis=1)
        acc += h / 3 * (v[:, 0] + v[:, -1] + 4 * v[:, 1:-1:2].sum(axis=1) + 2 * v[:, 2:-1:2].sum(axis=1))
    return acc / Ts
