"""Steady-state power flow of a population on its grid.

Phasors are amplitude-invariant space vectors of the fundamental
(``x = (2/3)(x_a + a x_b + a^2 x_c)``, ``|x|`` the phase peak value), so the
power of one inverter is ``S = P + j Q = 1.5 v conj(i)``. The frame is the
one of the dq models: rotating at ``f1``, its d-axis on the bus voltage.

Each class ``k`` (``N_k`` identical inverters, set-points ``P_k``, ``Q_k``
per inverter at its port) feeds the bus through its feeder ``Z_f,k`` (shared,
so it carries ``N_k i_k``); the bus feeds the ideal grid source ``E`` through
``Z_g = R + j w1 L``::

    v_k = v_bus + Z_f,k N_k i_k,     1.5 v_k conj(i_k) = P_k + j Q_k,
    v_bus = E + Z_g sum_k N_k i_k.

Without feeders, with ``v_bus = U`` real and ``S = sum_k N_k S_k``,
``|E|^2 U^2 = (U^2 - a)^2 + b^2`` where ``a + j b = Z_g conj(S) / 1.5``:
a quadratic in ``U^2`` whose larger root is the operating point (the
high-voltage solution). It is real only while
``|E|^4 + 4 a |E|^2 - 4 b^2 >= 0``; scaling ``S`` by ``t`` the largest
transferable power is ``t_max S`` with
``t_max = |E|^2 (a1 + sqrt(a1^2 + b1^2)) / (2 b1^2)`` (``a1, b1`` of
``S``). With ``R = 0`` and unity power factor this is the textbook
``P_max = 1.5 |E|^2 / (2 X) = 3 E_rms^2 / (2 X)``. With feeders the
equations are solved by Newton's method from that point, and the maximum
by bisection on ``t``.

Every voltage here is the amplitude (phase peak value) of an
amplitude-invariant space vector: ``OperatingPoint.bus``, ``source`` and
``ClassPoint.U`` are peak values (the paper's 156 V rms phase voltage is
``sqrt(2) 156 = 220.6 V``); only ``u_grid_rms`` (and a grid-forming unit's
``V_ref``) is an rms value.

Grid-forming classes (``Inverter.gfm``, :mod:`impedance.gfm`) set their own
voltage. Their active power at the grid frequency ``f1`` is the droop's
``P = P* + Kd (w0 - w1)`` (``P*``: the inverter's ``active_power``; ``P = P*``
at the nominal frequency); their reactive power is not a set-point but what
their Q-V droop gives at the voltage the network leaves them:
``|vc + Rv(0) i| = E0 + nq (Q* - q_c)``, ``vc = v + j w1 (L2 + LT) i`` the
capacitor voltage, ``q_c = 1.5 Im(vc conj(i))`` the reactive power measured
there (``Q*``: the inverter's ``Q``; with ``nq = 0`` the unit holds ``|vc + Rv(0)
i| = E0``, a voltage-controlled bus). These reactive powers are found by
Newton's method around the power flow above; ``OperatingPoint.sharing``
says, per class, which rule fixed its powers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .checks import COUNT_MAX, check_range
from .parameters import Grid, check_inverter, check_rl_grid
from .errors import PVHostingError

__all__ = ["ClassPoint", "OperatingPoint", "operating_point", "has_power_flow", "U_GRID_RMS"]

U_GRID_RMS = 156.0      #: default grid phase voltage [V rms]: Table I's 156 V (270 V line)


@dataclass(frozen=True)
class ClassPoint:
    """Operating point of one inverter of a class, in the frame of its port voltage.

    Attributes
    ----------
    U : float
        Amplitude of the port voltage [V, phase peak, not rms].
    current : complex
        Current of one inverter, ``i_d + j i_q`` [A], in the frame whose d-axis
        is the port voltage.
    angle : float
        Angle of the port voltage in the common (bus) frame [rad].
    f1 : float
        Fundamental frequency [Hz].
    """
    U: float
    current: complex
    angle: float = 0.0
    f1: float = 50.0

    @property
    def power(self) -> complex:
        """``P + j Q = 1.5 U conj(i)`` of one inverter [VA]."""
        return 1.5 * self.U * np.conj(self.current)


@dataclass(frozen=True)
class OperatingPoint:
    """Power flow of a population (module docstring).

    Attributes
    ----------
    bus : complex
        Bus voltage [V, phase peak, not rms], real (the frame's d-axis):
        ``216.6`` for the paper's plant is ``153.2 V`` rms.
    source : complex
        Grid source voltage ``E`` in that frame [V, phase peak].
    classes : tuple of ClassPoint
        One per class, in population order.
    counts : tuple of float
    f1 : float
        [Hz]
    sharing : tuple of str
        Per class, how its power is set: ``"set-point"`` (grid-following:
        ``P``, ``Q`` at its port), ``"droop"`` (grid-forming: ``P`` by the P-f
        droop at ``f1``, ``Q`` by the Q-V droop) or ``"voltage"`` (grid-forming
        without Q-V droop: ``Q`` is what holds its voltage at ``V_ref``).
    """
    bus: complex
    source: complex
    classes: tuple
    counts: tuple
    f1: float
    sharing: tuple = ()

    def __getitem__(self, k) -> ClassPoint:
        return self.classes[k]

    def __len__(self) -> int:
        return len(self.classes)


def _setpoints(classes, w1: float):
    """Port powers ``P + j Q`` per inverter: the set-points; a grid-forming class's
    ``P`` from its P-f droop at ``w1`` (its ``Q`` is a first guess)."""
    out = []
    for inv, _ in classes:
        P = inv.active_power
        if inv.gfm is not None:
            P += inv.gfm.gains(inv).Kd * (inv.omega_0 - w1)
        out.append(P + 1j * inv.Q)
    return np.array(out)


def _sharing(inv) -> str:
    if inv.gfm is None:
        return "set-point"
    return "droop" if inv.gfm.nq > 0 else "voltage"


def _droop_residual(inv, i: complex, v: complex, w1: float, g=None) -> float:
    """Q-V droop of a grid-forming class (module docstring) [V]: 0 when satisfied
    (``g``: its gains, :meth:`impedance.gfm.GridForming.gains`, if known)."""
    g = inv.gfm.gains(inv) if g is None else g
    vc = v + 1j * w1 * (inv.L2 + inv.LT) * i
    qc = 1.5 * (vc * np.conj(i)).imag
    Rv0 = inv.gfm.Rv if inv.gfm.Rv_cutoff is None else 0.0
    return float(abs(vc + Rv0 * i) - (g.E0 + g.nq * (inv.Q - qc)))


def operating_point(population, grid: Grid, feeders=None, u_grid_rms: float = U_GRID_RMS,
                    f1: float = 50.0) -> OperatingPoint:
    """The steady state of a population at its set-points ``P``, ``Q``.

    Parameters
    ----------
    population : sequence of (Inverter, count)
        Classes and counts; each inverter's ``active_power`` and ``Q`` are
        its set-points per inverter at its port.
    grid : Grid
        ``R + s L`` between the bus and the ideal source.
    feeders : sequence of (Grid or None), optional
        One per class (shared by the class's inverters).
    u_grid_rms : float, default 156
        Phase voltage of the grid source [V rms] (Table I: 270 V line).
    f1 : float, default 50
        Fundamental frequency [Hz].

    Returns
    -------
    OperatingPoint

    Raises
    ------
    ValueError
        When no real solution exists: the power cannot be transferred at this
        grid strength; the message gives the largest transferable power.
    """
    point, failure = _flow(population, grid, feeders, u_grid_rms, f1)
    if point is None:
        raise PVHostingError(failure())
    return point


def has_power_flow(population, grid: Grid, feeders=None, u_grid_rms: float = U_GRID_RMS,
                   f1: float = 50.0) -> bool:
    """Whether :func:`operating_point` finds the steady state (True) or finds it
    infeasible (False), without the search for the largest transferable power that
    its message reports. Parameters and other errors as :func:`operating_point`."""
    return _flow(population, grid, feeders, u_grid_rms, f1)[0] is not None


def _flow(population, grid, feeders, u_grid_rms, f1):
    """``(OperatingPoint, None)``, or ``(None, message)`` when infeasible, ``message()``
    the text of :func:`operating_point`'s error (it searches the largest transferable
    power, 50 more power flows, only when asked)."""
    classes = []
    for i, item in enumerate(population):
        inv, n = item
        check_inverter(inv, f"population[{i}][0]")
        classes.append((inv, check_range(f"population[{i}] count", n, "1", COUNT_MAX)))
    if not classes:
        raise PVHostingError("population must hold at least one (Inverter, count) class")
    check_rl_grid(grid, purpose=" for the power flow")
    E = math.sqrt(2) * check_range("u_grid_rms", u_grid_rms, "V", 1e6, low_open=True)
    f1 = check_range("f1", f1, "Hz", 1e4, low_open=True)
    w1 = 2 * math.pi * f1
    N = np.array([n for _, n in classes])
    S_k = _setpoints(classes, w1)
    Zg = complex(grid.R, w1 * grid.L)
    fd = [None] * len(classes) if feeders is None else list(feeders)
    if len(fd) != len(classes):
        raise PVHostingError(f"feeders must give one entry per class ({len(classes)}), got {len(fd)}")
    for k, f in enumerate(fd):
        if f is not None and not isinstance(f, Grid):
            raise PVHostingError(f"feeders[{k}] must be a Grid or None, got {type(f).__name__}")
    Zf = np.array([0j if f is None else complex(f.R, w1 * f.L) for f in fd])
    no_feeders = not np.any(Zf)
    E2, E4, EE = E**2, E**4, E * E

    def lumped(t, S_k=S_k):
        """Bus voltage amplitude without feeders at power scale t, or None."""
        S = t * (N * S_k).sum()
        ab = Zg * S.conjugate() / 1.5
        a, b = ab.real, ab.imag
        disc = E4 + 4 * a * E2 - 4 * b * b
        if disc < 0:
            return None
        x = (2 * a + EE + math.sqrt(disc)) / 2
        return math.sqrt(x) if x > 0 else None

    def solve(t, U0=None, S_k=S_k):
        """(bus U, class currents, class voltages) at power scale t, or None."""
        U = lumped(t, S_k) if U0 is None else U0
        if U is None:
            return None
        if no_feeders:
            i = np.conj(t * S_k / (1.5 * U))
            return U, i, np.full(len(classes), complex(U))
        # Newton on the bus voltage (real U: frame) and the source angle
        # unknowns z = [U, phi, Re/Im i_k]; residuals: source magnitude, powers.
        def resid(z):
            U, i = z[0], z[1::2] + 1j * z[2::2]
            v = U + Zf * N * i
            r_s = 1.5 * v * np.conj(i) - t * S_k
            e = U - Zg * np.sum(N * i)
            return np.concatenate([[abs(e) - E], np.column_stack([r_s.real, r_s.imag]).ravel()
                                   / max(abs(S_k).max(), 1.0)])
        i0 = np.conj(t * S_k / (1.5 * U))
        z = np.concatenate([[U], np.column_stack([i0.real, i0.imag]).ravel()])
        for _ in range(60):
            r = resid(z)
            if np.max(np.abs(r[1:])) < 1e-12 and abs(r[0]) < 1e-9 * E:
                break
            J = np.empty((r.size, z.size))
            for j in range(z.size):
                dz = np.zeros(z.size)
                dz[j] = 1e-7 * max(abs(z[j]), 1.0)
                J[:, j] = (resid(z + dz) - r) / dz[j]
            step, *_ = np.linalg.lstsq(J, -r, rcond=None)
            z = z + step
            if z[0] <= 0 or not np.all(np.isfinite(z)):
                return None
        else:
            return None
        if np.max(np.abs(resid(z))) > 1e-6:
            return None
        U, i = z[0], z[1::2] + 1j * z[2::2]
        return U, i, U + Zf * N * i

    forming = [k for k, (inv, _) in enumerate(classes) if inv.gfm is not None and N[k] > 0]
    why = "no real power-flow solution"
    if forming:                         # the droops set the grid-forming classes' powers
        S_k, sol, why = _droop_flow(classes, forming, S_k, solve, w1)
    else:
        sol = solve(1.0)
    if sol is None:
        def message():
            lo, hi = 0.0, 1.0
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                if solve(mid) is None:
                    hi = mid
                else:
                    lo = mid
            P = float(np.sum(N * S_k.real))
            Q = float(np.sum(N * S_k.imag))
            return (f"operating point infeasible: {P / 1e6:.6g} MW, {Q / 1e6:.6g} Mvar cannot be "
                    f"transferred through this grid (L = {grid.L:.6g} H, R = {grid.R:.6g} Ohm, "
                    f"E = {u_grid_rms:g} V rms): {why}; at this power factor "
                    f"at most {lo * P / 1e6:.6g} MW ({lo:.4g} of the set-points)")
        return None, message
    U, i, v = sol
    src = U - Zg * np.sum(N * i)
    points = tuple(ClassPoint(U=float(abs(vk)), current=complex(ik * np.exp(-1j * np.angle(vk))),
                              angle=float(np.angle(vk)), f1=f1) for ik, vk in zip(i, v))
    return OperatingPoint(bus=complex(U), source=complex(src), classes=points,
                          counts=tuple(float(n) for n in N), f1=f1,
                          sharing=tuple(_sharing(inv) for inv, _ in classes)), None


def _droop_flow(classes, forming, S_k, solve, w1):
    """The reactive powers of the grid-forming classes ``forming`` that satisfy their
    Q-V droops (module docstring), by Newton's method on the power flow ``solve``.

    Returns ``(S_k, solution, why)``; ``solution`` is None when there is none (``why``
    names the limit: the power flow, or a unit's rating)."""
    S_k = S_k.copy()
    gains = [classes[k][0].gfm.gains(classes[k][0]) for k in forming]

    def resid(Qg):
        S = S_k.copy()
        S[forming] = S[forming].real + 1j * Qg
        sol = solve(1.0, S_k=S)
        if sol is None:
            return None, None, S
        _, i, v = sol
        return np.array([_droop_residual(classes[k][0], i[k], v[k], w1, g)
                         for k, g in zip(forming, gains)]), sol, S

    Qg = S_k[forming].imag.astype(float)
    scale = max(max(inv.rating for inv, _ in classes), 1.0)
    r, sol, S = resid(Qg)
    for guess in (0.25, 0.5, 1.0, 1.5):       # a feasible start: the units' reactive power
        if r is not None:
            break
        Qg = S_k[forming].imag + guess * np.array([classes[k][0].rating for k in forming])
        r, sol, S = resid(Qg)
    if r is None:
        return S, None, "no real power-flow solution with the grid-forming units' reactive power"
    tol = 1e-9 * max(classes[k][0].gfm.V_ref for k in forming)
    size = lambda x: max(abs(float(v)) for v in x)      # noqa: E731 (a few classes: no numpy)
    for _ in range(50):
        if size(r) < tol:
            break
        Jm = np.empty((len(forming), len(forming)))
        for j in range(len(forming)):
            dq = np.zeros(len(forming))
            dq[j] = 1e-6 * scale
            r2, _, _ = resid(Qg + dq)
            if r2 is None:
                dq[j] = -dq[j]
                r2, _, _ = resid(Qg + dq)
                if r2 is None:
                    return S, None, "no real power-flow solution near the droop's reactive power"
            Jm[:, j] = (r2 - r) / dq[j]
        if Jm.size == 1 and Jm[0, 0] != 0:     # one grid-forming class: a scalar step
            step = -r / Jm[0, 0]
        else:
            step = -np.linalg.lstsq(Jm, r, rcond=None)[0]
        for _ in range(20):                     # damped: stay where the flow exists
            r_new, sol_new, S_new = resid(Qg + step)
            if r_new is not None and size(r_new) < max(size(r), tol) * 1.5:
                break
            step = step / 2
        else:
            return S, None, "the Q-V droops of the grid-forming units have no solution"
        Qg, r, sol, S = Qg + step, r_new, sol_new, S_new
    else:
        return S, None, "the Q-V droops of the grid-forming units have no solution"
    for k in forming:
        inv = classes[k][0]
        if abs(S[k]) > 1.5 * inv.rating:
            return S, None, (f"a grid-forming class (index {k}) would carry {abs(S[k]) / 1e3:.4g} "
                             f"kVA, above 1.5 times its rating ({inv.rating / 1e3:.4g} kVA)")
    return S, sol, ""
