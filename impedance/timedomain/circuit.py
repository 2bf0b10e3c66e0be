"""Independent time-domain check of the sampled verdict: the circuit laws
integrated between sampling instants, the digital controller as difference
equations.

This module shares no code with the verdict path (:mod:`impedance.sampled`,
:mod:`impedance.statespace`, :mod:`criteria`). It is built from scratch:

* **Circuit** (Fig. 2). Per inverter ``j``: ``L1 di1/dt = v - uc``,
  ``Cf duc/dt = i1 - i2``, ``(L2 + LT) di2/dt = uc - u_bus``. Grid behind the
  bus: ``L dig/dt + R ig = u_bus - u_g`` with ``ig = sum_j n_j i2_j`` (KCL at
  the bus, ``n_j`` inverters in group ``j``). The bus voltage and the current
  derivatives are the unknowns of one linear system per state (a descriptor
  form solved numerically), not an eliminated formula.
* **Controller** (eq. 1, digital). At each sampling instant ``t = k Ts`` the
  grid-side current ``i2`` and the capacitor current ``ic = i1 - i2`` are
  sampled; the PR controller is the difference equation of its transfer
  function under the bilinear map ``s = K (z - 1)/(z + 1)``,
  ``K = omega_0 / tan(omega_0 Ts / 2)`` (pre-warped at the fundamental):
  ``r_k = b0 e_k + b2 e_{k-2} - a1 r_{k-1} - a2 r_{k-2}``, and the command is
  ``c_k = kpwm (kp e_k + r_k - kd ic_k)``, ``e = i_ref - i2``.
* **Delay and PWM.** The command computed at ``k Ts`` is held (zero-order
  hold, the PWM average) from ``(k + lambda) Ts`` for one period,
  ``lambda = Td/Ts - 1/2`` (computation delay; the hold adds the other half
  period of eq. 4). It is implemented as a queue of past commands.
* **Between samples** the circuit is linear with piecewise-constant inputs;
  each piece is integrated exactly by ``expm`` of ``[[A, B], [0, 0]] h``.

The model is linear, so the deviation from the 50 Hz periodic steady state
obeys the same equations with ``u_g = 0`` and ``i_ref = 0``; that is what is
simulated. A class of ``N > 1`` identical inverters is one tagged inverter
(disturbed) plus a group of ``N - 1`` (identical, hence moving together), so
both the modes between inverters and those of the whole class appear.

The one-period map is obtained by applying the step (sampling, controller,
queue, integration) to the unit vectors; a run then advances in blocks of
precomputed powers of that map (:func:`propagate`), which equals stepping
one period at a time to round-off.
"""

from __future__ import annotations

import math

import numpy as np

from ..parameters import Grid, Inverter, check_rl_grid
from ..errors import PVHostingError

__all__ = ["CircuitMap", "circuit_map", "circuit_run", "propagate"]


def _pr_coefficients(inv: Inverter, Ts: float):
    """``(b0, b2, a1, a2)`` of the resonant term ``2 kr wi s / (s^2 + 2 wi s + w0^2)``
    under the pre-warped bilinear map (``b1 = 0``, ``b2 = -b0``)."""
    w0, wi, kr = inv.omega_0, inv.omega_i, inv.kr
    if not w0 * Ts < math.pi:
        raise PVHostingError(f"pre-warping needs omega_0 * Ts < pi, got {w0 * Ts!r}")
    K = w0 / math.tan(w0 * Ts / 2)
    a0 = K * K + 2 * wi * K + w0 * w0
    b0 = 2 * kr * wi * K / a0
    return b0, -b0, (2 * w0 * w0 - 2 * K * K) / a0, (K * K - 2 * wi * K + w0 * w0) / a0


class CircuitMap:
    """The one-period map of the circuit with its digital controllers.

    Attributes
    ----------
    Phi : ndarray, shape (n, n)
        State after one period as a function of the state before.
    i2 : ndarray of int
        Positions of each group's grid-side current ``i2`` in the state.
    labels : list of str
    """

    def __init__(self, groups, grid: Grid, Ts: float):
        self.groups, self.grid, self.Ts = groups, grid, Ts
        m = len(groups)
        # state: (i1, uc, i2) per group, then PR memory (e1, e2, r1, r2) per group,
        # then the queue of past commands per group (c_{k-1} .. c_{k-d-1})
        self.labels = []
        for j in range(m):
            self.labels += [f"i1[{j}]", f"uc[{j}]", f"i2[{j}]"]
        self.pr_at = 3 * m
        for j in range(m):
            self.labels += [f"e1[{j}]", f"e2[{j}]", f"r1[{j}]", f"r2[{j}]"]
        self.queue_at = []
        self.delays = []
        for j, (inv, _) in enumerate(groups):
            lam = inv.Td / Ts - 0.5
            if abs(lam - round(lam)) < 1e-9:
                lam = float(round(lam))
            if lam < 0:
                raise PVHostingError(f"Td = {inv.Td!r} s is below Ts/2 = {Ts / 2!r} s: the command "
                                 "would act before its sample")
            d = int(math.floor(lam))
            self.delays.append((d, lam - d))
            self.queue_at.append(len(self.labels))
            self.labels += [f"c{q + 1}[{j}]" for q in range(d + 1)]
        self.n = len(self.labels)
        self.i2 = np.array([3 * j + 2 for j in range(m)])
        self.pr = [_pr_coefficients(inv, Ts) for inv, _ in groups]
        self._pieces = self._integrators()
        self.Phi = self.step(np.eye(self.n))

    def _continuous(self):
        """``dx/dt = A x + B v`` of the circuit, x = (i1, uc, i2) per group, v per group."""
        m = len(self.groups)
        L, R = self.grid.L, self.grid.R
        A = np.zeros((3 * m, 3 * m))
        B = np.zeros((3 * m, m))
        # unknowns y = (di2/dt per group, u_bus): L2'_j di2_j + u_bus = uc_j;
        # L sum_j n_j di2_j - u_bus = -R sum_j n_j i2_j  (u_g = 0)
        M = np.zeros((m + 1, m + 1))
        rhs = np.zeros((m + 1, 3 * m))
        for j, (inv, n) in enumerate(self.groups):
            i1, uc, i2 = 3 * j, 3 * j + 1, 3 * j + 2
            A[i1, uc] = -1.0 / inv.L1
            B[i1, j] = 1.0 / inv.L1
            A[uc, i1] = 1.0 / inv.Cf
            A[uc, i2] = -1.0 / inv.Cf
            M[j, j] = inv.L2 + inv.LT
            M[j, m] = 1.0
            rhs[j, uc] = 1.0
            M[m, j] = L * n
            rhs[m, i2] = -R * n
        M[m, m] = -1.0
        y = np.linalg.solve(M, rhs)
        for j in range(m):
            A[3 * j + 2] = y[j]
        return A, B

    def _integrators(self):
        """Pieces of one period between the switching instants ``mu_j Ts``:
        ``(x, v) -> expm([[A, B], [0, 0]] h) (x, v)`` per piece, plus which
        groups switch to the new command at the start of each piece."""
        from scipy.linalg import expm  # scipy where it is used: ``import impedance`` stays quick
        A, B = self._continuous()
        nx, nv = A.shape[0], B.shape[1]
        aug = np.zeros((nx + nv, nx + nv))
        aug[:nx, :nx], aug[:nx, nx:] = A, B
        cuts = sorted({mu for _, mu in self.delays if mu > 0} | {0.0})
        pieces = []
        for a, b in zip(cuts, cuts[1:] + [1.0]):
            switch = [j for j, (_, mu) in enumerate(self.delays) if mu == a]
            pieces.append((switch, expm(aug * (b - a) * self.Ts)))
        return pieces

    def step(self, Z: np.ndarray) -> np.ndarray:
        """One sampling period applied to states ``Z`` (columns), shape (n, k)."""
        Z = np.asarray(Z, dtype=float)
        m = len(self.groups)
        out = np.zeros_like(Z)
        old_cmd, new_cmd = np.zeros((m, Z.shape[1])), np.zeros((m, Z.shape[1]))
        for j, (inv, _) in enumerate(self.groups):
            i1, i2 = Z[3 * j], Z[3 * j + 2]
            e = -i2                                   # i_ref = 0 (deviation)
            ic = i1 - i2
            p = self.pr_at + 4 * j
            e1, e2, r1, r2 = Z[p], Z[p + 1], Z[p + 2], Z[p + 3]
            b0, b2, a1, a2 = self.pr[j]
            r = b0 * e + b2 * e2 - a1 * r1 - a2 * r2
            c = inv.kpwm * (inv.kp * e + r - inv.kd * ic)
            out[p], out[p + 1], out[p + 2], out[p + 3] = e, e1, r, r1
            d, _ = self.delays[j]
            q = self.queue_at[j]
            queue = np.vstack([c[None, :], Z[q:q + d + 1]])   # c_k, c_{k-1}, .., c_{k-d-1}
            out[q:q + d + 1] = queue[:d + 1]
            old_cmd[j], new_cmd[j] = queue[d + 1], queue[d]
        x = Z[:3 * m]
        v = old_cmd.copy()
        for switch, E in self._pieces:
            for j in switch:
                v[j] = new_cmd[j]
            xv = E @ np.vstack([x, v])
            x = xv[:3 * m]
        out[:3 * m] = x
        return out


def circuit_map(population, grid: Grid, Ts: float) -> CircuitMap:
    """The one-period map of a population, one tagged inverter per class.

    Parameters
    ----------
    population : sequence of (Inverter, count)
        Classes; a class of count ``N > 1`` becomes a tagged inverter and a
        group of ``N - 1``; a class of ``N <= 1`` is one group of weight ``N``.
    grid : Grid
    Ts : float
        Sampling period [s].

    Returns
    -------
    CircuitMap
        ``tagged`` attribute: the group index of each class's tagged inverter.
    """
    check_rl_grid(grid)
    if not (isinstance(Ts, (int, float)) and math.isfinite(Ts) and Ts > 0):
        raise PVHostingError(f"Ts must be a positive sampling period [s], got {Ts!r}")
    groups, tagged = [], []
    for i, item in enumerate(population):
        inv, n = item
        if not isinstance(inv, Inverter):
            raise PVHostingError(f"population[{i}] must be an (Inverter, count) pair, got {item!r}")
        n = float(n)
        if not math.isfinite(n) or n < 0:
            raise PVHostingError(f"population[{i}] count must be a finite number >= 0, got {n!r}")
        tagged.append(len(groups))
        groups += [(inv, 1.0), (inv, n - 1.0)] if n > 1 else [(inv, n)]
    if not groups:
        raise PVHostingError("population is empty")
    cm = CircuitMap(groups, grid, float(Ts))
    cm.tagged = np.array(tagged)
    return cm


def propagate(Phi, z0, rows, steps: int, block: int = 256, bound: float | None = None,
              watch: int | None = None):
    """Outputs ``rows @ z_k``, ``k = 0 .. steps``, of ``z_{k+1} = Phi z_k``, in blocks.

    Within a block of ``b`` periods the outputs are ``(rows Phi^i) z`` with the
    products ``rows Phi^i`` precomputed once; the state jumps by ``Phi^b``.

    Parameters
    ----------
    Phi : ndarray, shape (n, n)
    z0 : ndarray, shape (n,)
    rows : ndarray, shape (r, n)
        Output rows.
    steps : int
        Number of periods.
    block : int, default 256
        Periods per block.
    bound : float, optional
        Stop after the first block in which some ``|output|`` exceeds it; the
        record ends at the first sample past the bound.
    watch : int, optional
        Only the first ``watch`` outputs are compared with ``bound`` (default all).

    Returns
    -------
    Y : ndarray, shape (k + 1, r)
        Outputs at the samples computed (``k = steps`` unless stopped).
    stopped : bool
    """
    Phi = np.asarray(Phi, dtype=float)
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    b = int(max(1, min(block, steps)))
    RP = np.empty((b, rows.shape[0], Phi.shape[0]))
    RP[0] = rows
    # rows Phi^i by doubling: RP[k:2k] = RP[:k] Phi^k; Phi^b by repeated squaring
    k, Pk = 1, Phi.copy()
    while k < b:
        m = min(k, b - k)
        RP[k:k + m] = RP[:m] @ Pk
        k, Pk = k + m, Pk @ Pk
    Pb, e, base = np.eye(Phi.shape[0]), b, Phi.copy()
    while e:
        if e & 1:
            Pb = Pb @ base
        base = base @ base
        e >>= 1
    # the block starts z, Phi^b z, Phi^2b z, ... in chunks of a few blocks, each chunk's
    # outputs by one product (rows Phi^i) @ [z_j ...]; a chunk ends early once a state
    # passes the bound, so that the bound is checked before the states can overflow
    r = rows.shape[0]
    RP2 = RP.reshape(b * r, Phi.shape[0])
    z = np.asarray(z0, dtype=float).copy()
    out, done, stopped, chunk = [], 0, False, 1
    limit = None if bound is None else float(bound) ** 2
    while done <= steps and not stopped:
        starts = []
        while len(starts) < chunk and done + len(starts) * b <= steps:
            starts.append(z)
            z = Pb @ z
            if limit is not None and not z @ z <= limit:     # |z|^2 >= max z_i^2; NaN too
                break
        Y = (RP2 @ np.column_stack(starts)).reshape(b, r, len(starts))
        Y = Y.transpose(2, 0, 1).reshape(len(starts) * b, r)[:steps + 1 - done]
        if bound is not None:
            w = Y[:, :watch]
            if not (w.max(initial=-np.inf) <= bound and w.min(initial=np.inf) >= -bound):
                over = np.nonzero(np.any(np.abs(w) > bound, axis=1))[0]   # the first one past
                if over.size:
                    Y, stopped = Y[:over[0] + 1], True
        out.append(Y)
        done += len(starts) * b
        chunk = min(2 * chunk, 64)
    return np.concatenate(out), stopped


def circuit_run(population, grid: Grid, Ts: float, duration: float, disturbance: float = 1.0,
                bound_factor: float = 1e6):
    """Simulate the deviation after a disturbance on each tagged inverter's ``i2``.

    Parameters
    ----------
    population : sequence of (Inverter, count)
    grid : Grid
    Ts : float
        Sampling period [s].
    duration : float
        Simulated time [s].
    disturbance : float, default 1
        Initial deviation of each tagged ``i2`` [A].
    bound_factor : float, default 1e6
        Stop when a deviation exceeds this multiple of the disturbance.

    Returns
    -------
    dict
        ``time`` [s] (samples), ``i2`` (class, time) deviation of each tagged
        inverter's grid-side current [A], ``stopped`` (bool), ``rate_map``
        (``ln rho / Ts`` of the circuit's own one-period map [1/s]),
        ``frequency_map`` [Hz] of that eigenvalue.
    """
    if not (math.isfinite(duration) and duration > 0):
        raise PVHostingError(f"duration must be positive [s], got {duration!r}")
    if not (math.isfinite(disturbance) and disturbance != 0):
        raise PVHostingError(f"disturbance must be a non-zero current [A], got {disturbance!r}")
    cm = circuit_map(population, grid, Ts)
    steps = int(math.ceil(duration / Ts - 1e-9))
    z0 = np.zeros(cm.n)
    z0[cm.i2[cm.tagged]] = disturbance
    rows = np.eye(cm.n)[cm.i2[cm.tagged]]
    Y, stopped = propagate(cm.Phi, z0, rows, steps, bound=bound_factor * abs(disturbance))
    ev = np.linalg.eigvals(cm.Phi)
    z = ev[np.argmax(np.abs(ev))]
    return {"time": Ts * np.arange(Y.shape[0]), "i2": Y.T, "stopped": stopped,
            "rate_map": math.log(abs(z)) / Ts,
            "frequency_map": abs(math.atan2(z.imag, z.real)) / (2 * math.pi * Ts)}
