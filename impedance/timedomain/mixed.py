"""Time-domain simulation of a MIXED plant: grid-forming and grid-following classes on
one bus behind the grid, each with its NONLINEAR sampled controller.

Model (stationary frame, complex space vectors ``x = x_alpha + j x_beta``,
amplitude-invariant, peak values):

* **Classes.** Class ``k`` of ``N_k`` identical units in parallel is one unit whose
  current enters the bus ``N_k`` times (the units move together: the differential
  modes between units of a class, the unit alone on a stiff bus, are not simulated).
  Per class the LCL and the split-winding leakage ``LT``::

      L1 i1' = vb - uc,   Cf uc' = i1 - i2,   (L2 + LT) i2' = uc - v.

* **Bus and grid.** ``v = E + R i_g + L i_g'``, ``i_g = sum_k N_k i2_k``. Only inductors
  meet at the bus (the ``L2 + LT`` of every class and the grid's ``L``: a cutset), so
  the bus voltage is algebraic and is eliminated exactly, with no bus capacitance::

      v (1 + L sum_k N_k / L2'_k) = E + R sum_k N_k i2_k + L sum_k N_k uc_k / L2'_k;

  the state is ``(i1, uc, i2)`` per class and nothing for the grid; ``L = R = 0`` is a
  stiff bus (``v = E``).
* **Controllers** (:mod:`impedance.timedomain.controllers`), sampled at
  ``Ts = Td / 1.5`` (every class has the same ``Td``): at ``t_k = k Ts`` each samples its
  own ``i1``, ``uc``, ``i2`` (and the grid-following ones the bus voltage ``v``, or their
  terminal voltage ``(L2 v + LT uc) / (L2 + LT)``), and the bridge holds the command
  over ``[t_{k+1}, t_{k+2})``: one period of computation, half a period of the
  zero-order hold, the paper's ``1.5 Ts``. Grid-forming classes (``Inverter.gfm``): the
  droop or VSM loops of :mod:`impedance.gfm`, the same per-sample code as
  :func:`impedance.timedomain.grid_forming.simulate_gfm`; grid-following classes: the
  paper's PR current control with capacitor-current damping and an SRF-PLL (optional),
  the PR discretized as the sampled-data verdict's (:func:`impedance.sampled.pr_discrete`).
  The powers, the PLL's phase detector and the rotations use ``cos``, ``sin`` of the
  true angles: the model is nonlinear.
* **Between samples** the circuit is linear: it is integrated exactly over ``substeps``
  steps per period by the matrix exponential, the bridge voltages held and the source
  linear between the steps (first-order hold; the source's own 50 Hz rotation costs an
  error of ``(w1 h)^2 / 12``, 1e-6 at ``h = 6.25 us``).

The run starts from the steady state of the operating point of the continuous models
(the power flow :func:`impedance.powerflow.operating_point`; per class its phasors at
the bus voltage: :func:`impedance.gfm_model.gfm_steady_state`,
:func:`impedance.timedomain.grid_following.steady_reference` with the exact delay).
The sampled controllers' own steady state differs from it: a start-up transient of up
to 3e-3 of a grid-forming unit's current (4 A of 1560 A, the same in
:func:`~impedance.timedomain.grid_forming.simulate_gfm`), 1e-4 of a grid-following one's,
decaying in some 50 ms; on an unstable plant it seeds the growing mode. So an
unperturbed run advances beside the disturbed one and the result gives the deviations
from it.

Without a disturbance the two runs are identical; the disturbances are a step of the
source phasor (magnitude and phase) and an initial deviation of the grid-side currents.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import COUNT_MAX, check_range
from ..errors import ParameterTypeError, PVHostingError
from ..gfm_model import gfm_steady_state
from ..parameters import Grid, Inverter, check_rl_grid
from ..powerflow import U_GRID_RMS, ClassPoint, OperatingPoint, operating_point
from .controllers import (PLL_RULES, GridFollowingController, GridFormingController,
                          first_order_hold)
from .grid_following import steady_reference
from .modes import ModeFit, fit_modes
from .sampled import growth_rate

__all__ = ["PlantSimulation", "simulate_plant", "KINDS", "DURATION_MAX", "SUBSTEPS_MAX"]

TWO_PI = 2 * np.pi
KINDS = ("grid-following", "grid-forming")     #: the kinds of class
DURATION_MAX = 10.0                            #: longest simulated time [s]
SUBSTEPS_MAX = 64                              #: most circuit steps per sampling period


@dataclass(frozen=True, eq=False)
class PlantSimulation:
    """Result of :func:`simulate_plant` (arrays read-only).

    Attributes
    ----------
    time : ndarray, shape (n,)
        Sampling instants ``k Ts`` kept [s].
    current : ndarray of complex, shape (classes, n)
        Port current of one unit of each class (the grid side of ``LT``; the class
        carries ``count`` times it) in the grid frame: rotating at ``f1``, its d-axis on
        the steady bus voltage, ``i_d + j i_q`` [A, peak].
    voltage : ndarray of complex, shape (n,)
        Bus voltage in that frame [V, peak].
    frequency : ndarray, shape (classes, n)
        Each class's frequency at the samples: the PLL's (``f1`` without a PLL) or the
        grid-forming unit's [Hz].
    angle : ndarray, shape (classes, n)
        The PLL's or the grid-forming unit's angle against ``2 pi f1 t`` [rad] (0 for a
        grid-following class without PLL).
    current_deviation, voltage_deviation, frequency_deviation : ndarray or None
        The same minus those of the unperturbed run [A, V, Hz]; None without it.
    kinds : tuple of str
        Per class, one of :data:`KINDS`.
    counts : tuple of float
        Units per class.
    point : OperatingPoint
        The power flow the run started from.
    Ts : float
        Sampling period [s].
    step : float
        Circuit integration step ``Ts / substeps`` [s].
    disturbance : str
        What disturbed the run, in words.
    """
    time: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    frequency: np.ndarray
    angle: np.ndarray
    current_deviation: np.ndarray | None
    voltage_deviation: np.ndarray | None
    frequency_deviation: np.ndarray | None
    kinds: tuple
    counts: tuple
    point: OperatingPoint
    Ts: float
    step: float
    disturbance: str

    def __post_init__(self):
        for name in ("time", "current", "voltage", "frequency", "angle", "current_deviation",
                     "voltage_deviation", "frequency_deviation"):
            a = getattr(self, name)
            if a is not None:
                a.setflags(write=False)

    def deviations(self) -> np.ndarray:
        """The deviations of every class's current and of the bus voltage, each row
        divided by its largest magnitude: complex, shape (classes + 1, n) [-]."""
        if self.current_deviation is None:
            raise PVHostingError("the deviations need the unperturbed run: simulate with "
                                 "baseline=True")
        d = np.vstack([self.current_deviation, self.voltage_deviation[None]])
        peak = np.abs(d).max(axis=1, keepdims=True)
        return d / np.where(peak > 0, peak, 1.0)

    def growth(self) -> float:
        """:func:`impedance.timedomain.sampled.growth_rate` of :meth:`deviations` (real and
        imaginary parts): > 0 grows, < 0 decays [1/s]."""
        d = self.deviations()
        return growth_rate(self.time, np.vstack([d.real, d.imag]))

    def modes(self, start: float = 0.0, stop: float | None = None, rate: float = 2000.0,
              order: int = 16) -> ModeFit:
        """:func:`impedance.timedomain.modes.fit_modes` of :meth:`deviations` over
        ``[start, stop]`` [s] at ``rate`` [Hz]: the damped sinusoids of the record."""
        return fit_modes(self.time, self.deviations(), start=start, stop=stop, rate=rate,
                         order=order)


def _check_population(population):
    if isinstance(population, (str, bytes)) or not isinstance(population, Sequence):
        raise ParameterTypeError(f"population must be a sequence of (Inverter, count) pairs, "
                                 f"got {type(population).__name__}")
    if not population:
        raise PVHostingError("population must hold at least one (Inverter, count) class, got "
                             "none")
    out = []
    for i, item in enumerate(population):
        if not (isinstance(item, Sequence) and len(item) == 2 and isinstance(item[0], Inverter)):
            raise ParameterTypeError(f"population[{i}] must be an (Inverter, count) pair, "
                                     f"got {item!r}")
        inv, n = item
        n = check_range(f"population[{i}] count", n, "1", COUNT_MAX, low_open=True)
        if inv.gfm is None and (inv.dc_link is not None or inv.feedforward is not None):
            part = "dc_link" if inv.dc_link is not None else "feedforward"
            raise PVHostingError(f"population[{i}] has a {part}, which simulate_plant does not "
                                 f"model: expected a grid-following inverter with a PLL (or "
                                 f"none) and no {part}, or a grid-forming one")
        if inv.Td <= 0:
            raise PVHostingError(f"population[{i}] Td must be positive for the sampled "
                                 f"controller (Ts = Td / 1.5) [s], got {inv.Td!r}")
        if out and inv.Td != out[0][0].Td:
            raise PVHostingError(f"population[{i}] Td must equal population[0]'s "
                                 f"{out[0][0].Td!r} s (one sampling period for the plant), "
                                 f"got {inv.Td!r}")
        out.append((inv, n))
    return out


def _check_point(point, classes, grid: Grid) -> OperatingPoint:
    if not isinstance(point, OperatingPoint):
        raise ParameterTypeError(f"point must be an OperatingPoint or None, got "
                                 f"{type(point).__name__}")
    if len(point) != len(classes) or any(
            abs(a - n) > 1e-9 * max(1.0, n) for a, (_, n) in zip(point.counts, classes)):
        raise PVHostingError(f"point must be the power flow of this population (counts "
                             f"{[n for _, n in classes]}), got counts {list(point.counts)}")
    if any(abs(c.angle) > 1e-9 for c in point.classes):
        raise PVHostingError("point must have no feeders (every class at the bus voltage, "
                             f"angle 0), got class angles {[c.angle for c in point.classes]} rad")
    w1 = TWO_PI * point.f1
    ig = sum(n * c.current for c, n in zip(point.classes, point.counts))
    src = point.bus - complex(grid.R, w1 * grid.L) * ig
    if abs(src - point.source) > 1e-6 * abs(point.source):
        raise PVHostingError(f"point must be the power flow on this grid (L = {grid.L!r} H, "
                             f"R = {grid.R!r} Ohm): its source {point.source:.6g} V differs "
                             f"from bus - Z_g i_g = {src:.6g} V")
    return point


def _per_class(name, value, m: int, unit: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind not in "biufc" or arr.ndim > 1 or (arr.ndim == 1 and arr.size != m):
        raise PVHostingError(f"{name} must be a number or one number per class ({m}) [{unit}], "
                             f"got {value!r}")
    arr = np.broadcast_to(arr.astype(complex), (m,))
    if not np.all(np.isfinite(arr)):
        raise PVHostingError(f"{name} must be finite [{unit}], got {value!r}")
    return arr


def _complex(name, value, unit: str) -> complex:
    if isinstance(value, (str, bytes, bool)) or np.ndim(value) != 0:
        raise ParameterTypeError(f"{name} must be a complex number [{unit}], got {value!r}")
    try:
        z = complex(value)
    except (TypeError, ValueError):
        raise ParameterTypeError(f"{name} must be a complex number [{unit}], got {value!r}") \
            from None
    if not cmath.isfinite(z):
        raise PVHostingError(f"{name} must be finite [{unit}], got {value!r}")
    return z


def _circuit(classes, grid: Grid):
    """``x' = A x + B [vb_1 .. vb_m, E]`` with the bus eliminated (module docstring), and
    the bus voltage ``v = cv . x + ce E``."""
    m = len(classes)
    L2p = np.array([inv.L2 + inv.LT for inv, _ in classes])
    N = np.array([n for _, n in classes])
    den = 1.0 + grid.L * np.sum(N / L2p)
    cv = np.zeros(3 * m)
    cv[1::3] = grid.L * N / L2p / den
    cv[2::3] = grid.R * N / den
    ce = 1.0 / den
    A = np.zeros((3 * m, 3 * m))
    B = np.zeros((3 * m, m + 1))
    for j, (inv, _) in enumerate(classes):
        i1, uc, i2 = 3 * j, 3 * j + 1, 3 * j + 2
        A[i1, uc] = -1 / inv.L1
        B[i1, j] = 1 / inv.L1
        A[uc, i1], A[uc, i2] = 1 / inv.Cf, -1 / inv.Cf
        A[i2] = -cv / L2p[j]
        A[i2, uc] += 1 / L2p[j]
        B[i2, m] = -ce / L2p[j]
    return A, B, cv, ce


def _controller(inv: Inverter, pt: ClassPoint, runs: int, Ts: float, pll_rule: str):
    """The sampled controller of a class started in the continuous steady state at its
    class point, and that state ``(i1, uc, i2)`` at ``t = 0``."""
    if inv.gfm is not None:
        ss = gfm_steady_state(inv, pt)
        return GridFormingController(inv, ss, runs, Ts), (ss.i1, ss.vc, ss.i2)
    # the unit on its port voltage U (a stiff bus for its own steady state)
    Istar, X, W = steady_reference(inv, pt.current, pt.U, f1=pt.f1)
    terminal = inv.pll is not None and inv.pll.measure == "terminal" and inv.LT > 0
    L2p = inv.L2 + inv.LT
    phi0 = float(np.angle((inv.L2 * pt.U + inv.LT * X[1]) / L2p)) if terminal else 0.0
    ctrl = GridFollowingController(inv, Istar, Istar - X[2], W, phi0, runs, Ts, pt.f1, pll_rule)
    return ctrl, (X[0], X[1], X[2])


def simulate_plant(population, grid: Grid, duration: float, point: OperatingPoint | None = None,
                   *, source_step: complex = 0.0, phase_step: float = 0.0, current_kick=0.0,
                   baseline: bool = True, pll_rule: str = "trapezoidal", substeps: int = 8,
                   decimate: int = 1, u_grid_rms: float = U_GRID_RMS,
                   f1: float = 50.0) -> PlantSimulation:
    """Simulate a mixed plant (module docstring) from its steady state after a disturbance.

    Parameters
    ----------
    population : sequence of (Inverter, count)
        Grid-forming (``Inverter.gfm``) and grid-following classes (with a PLL or none;
        no dc link or feed-forward), counts in (0, 1e6], one ``Td > 0`` for all.
    grid : Grid
        ``R + s L`` between the bus and the ideal source.
    duration : float
        Simulated time [s], in (0, 10].
    point : OperatingPoint, optional
        The power flow of ``population`` on ``grid`` without feeders; default
        :func:`impedance.powerflow.operating_point` with ``u_grid_rms`` and ``f1``.
    source_step : complex, default 0
        Added to the source phasor ``E`` (grid frame) [V, peak].
    phase_step : float, default 0
        Turns the source phasor [rad], in [-pi, pi]; with ``source_step`` the source
        becomes ``(E + source_step) e^{j phase_step}``. Both rise linearly over the first
        circuit step (the source's first-order hold).
    current_kick : complex or sequence of complex, default 0
        Initial deviation of each class's grid-side current ``i2`` (grid frame) [A].
    baseline : bool, default True
        Also run the unperturbed plant and give the deviations from it.
    pll_rule : {"trapezoidal", "euler"}, default "trapezoidal"
        How the sampled PLLs integrate (:class:`impedance.timedomain.controllers.
        GridFollowingController`): the trapezoidal rule, closest to the continuous PLL of
        the dq model, or forward Euler.
    substeps : int, default 8
        Circuit steps per sampling period, even, in [2, 64].
    decimate : int, default 1
        Keep every ``decimate``-th sample.
    u_grid_rms : float, default 156
        Source phase voltage [V rms] of the default ``point``.
    f1 : float, default 50
        Grid frequency [Hz] of the default ``point``.

    Returns
    -------
    PlantSimulation
    """
    classes = _check_population(population)
    check_rl_grid(grid)
    if pll_rule not in PLL_RULES:
        raise PVHostingError(f"pll_rule must be one of {', '.join(PLL_RULES)}, got {pll_rule!r}")
    duration = check_range("duration", duration, "s", DURATION_MAX, low_open=True)
    for name, value, low, high in (("substeps", substeps, 2, SUBSTEPS_MAX),
                                   ("decimate", decimate, 1, 10**6)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ParameterTypeError(f"{name} must be a whole number, got {value!r}")
        if not low <= value <= high or (name == "substeps" and value % 2):
            raise PVHostingError(f"{name} must be a{'n even' if name == 'substeps' else ''} "
                                 f"whole number in [{low}, {high}], got {value!r}")
    source_step = _complex("source_step", source_step, "V")
    phase_step = check_range("phase_step", phase_step, "rad", math.pi, low=-math.pi)
    kick = _per_class("current_kick", current_kick, len(classes), "A")
    if point is None:
        point = operating_point(classes, grid, u_grid_rms=u_grid_rms, f1=f1)
    point = _check_point(point, classes, grid)
    m = len(classes)
    Ts = classes[0][0].Td / 1.5
    M = int(substeps)
    h = Ts / M
    w1 = TWO_PI * point.f1
    runs = 2 if baseline else 1
    n = int(math.ceil(duration / Ts - 1e-9))

    # the circuit over one sampling period, bridge voltages held, source at the M + 1
    # step points: x+ = P x + Gb vb + We E
    A, B, cv, ce = _circuit(classes, grid)
    P, G0, G1 = first_order_hold(A, B, h)
    Pk, Gb, We = np.eye(3 * m), np.zeros((3 * m, m)), np.zeros((3 * m, M + 1))
    for s in range(M):
        Pk, Gb, We = P @ Pk, P @ Gb + G0[:, :m] + G1[:, :m], P @ We
        We[:, s] += G0[:, m]
        We[:, s + 1] += G1[:, m]

    # the source at every step point, stationary frame, (steps + 1, runs)
    t_all = np.arange(n * M + 1) * h
    E0 = complex(point.source)
    E_rot = np.full((t_all.size, runs), E0)
    E_rot[1:, 0] = (E0 + source_step) * cmath.exp(1j * phase_step)
    E_all = np.exp(1j * w1 * t_all)[:, None] * E_rot

    ctrls, x = [], np.empty((3 * m, runs), dtype=complex)
    for j, (inv, _) in enumerate(classes):
        ctrl, state = _controller(inv, point[j], runs, Ts, pll_rule)
        ctrls.append(ctrl)
        x[3 * j:3 * j + 3] = np.asarray(state, dtype=complex)[:, None]
    x[2::3, 0] += kick
    held = np.array([c.initial_bridge for c in ctrls])          # (m, runs) over [t_k, t_{k+1})
    keep = np.arange(0, n + 1, int(decimate))
    cur = np.empty((runs, m, keep.size), dtype=complex)
    vol = np.empty((runs, keep.size), dtype=complex)
    freq = np.empty((runs, m, keep.size))
    ang = np.zeros((runs, m, keep.size))
    j_out = 0
    new = np.empty_like(held)
    wk = np.empty((m, runs))
    for k in range(n + 1):
        tk = k * Ts
        v = cv @ x + ce * E_all[k * M]
        for j, c in enumerate(ctrls):
            i1, uc, i2 = x[3 * j], x[3 * j + 1], x[3 * j + 2]
            if isinstance(c, GridFormingController):
                new[j], wk[j] = c.sample(tk, i1, uc, i2)
            else:
                new[j], wk[j] = c.sample(tk, i1, uc, i2, v)
        if j_out < keep.size and keep[j_out] == k:
            for j, c in enumerate(ctrls):
                ang[:, j, j_out] = c.angle
            back = cmath.exp(-1j * w1 * tk)
            cur[:, :, j_out] = (x[2::3] * back).T
            vol[:, j_out] = v * back
            freq[:, :, j_out] = wk.T / TWO_PI
            j_out += 1
        if k == n:
            break
        x = Pk @ x + Gb @ held + We @ E_all[k * M:k * M + M + 1]
        held, new = new, held
    kinds = tuple(KINDS[inv.gfm is not None] for inv, _ in classes)
    words = []
    if source_step != 0:
        words.append(f"source phasor step {source_step:.4g} V")
    if phase_step != 0:
        words.append(f"source phase step {phase_step:.4g} rad")
    if np.any(kick != 0):
        words.append("grid-side current kick " + ", ".join(f"{z:.4g}" for z in kick) + " A")
    dev = (lambda a: a[0] - a[1]) if baseline else (lambda a: None)
    return PlantSimulation(time=keep * Ts, current=cur[0], voltage=vol[0], frequency=freq[0],
                           angle=ang[0], current_deviation=dev(cur), voltage_deviation=dev(vol),
                           frequency_deviation=dev(freq), kinds=kinds,
                           counts=tuple(n for _, n in classes), point=point, Ts=Ts, step=h,
                           disturbance="; ".join(words) or "none")
