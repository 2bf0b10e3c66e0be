"""Time-domain simulation of a population on a common bus with the exact
sampled-data model of :mod:`impedance.sampled` (cf. Section V, Figs. 11-16).

The state is advanced by the one-period transition map of the closed loop
(in blocks of its precomputed powers, :func:`impedance.timedomain.circuit.propagate`), in which the 50 Hz grid voltage ``u_g`` and the current
reference ``i_ref`` come from two exogenous states
``(cos omega_g t, sin omega_g t)`` that the matrix exponential integrates
exactly; there is no ODE solver and no discretization error.

Identical inverters and what ``i_s`` is
---------------------------------------
A class of ``N > 1`` inverters is simulated as one *tagged* inverter plus
the other ``N - 1`` aggregated (count ``N - 1``); the disturbance acts on the
tagged one. Its current ``i_s`` therefore shows both the common dynamics of
the class and the differential modes (the inverter alone on a stiff bus),
whose instability the aggregated model alone cannot show. A class of
``N <= 1`` is one unit of weight ``N`` (``N = 0``: a test inverter that does
not load the bus).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .circuit import propagate
from ..dataset import decimal_axis, make_dataset
from ..checks import check_positive
from ..parameters import Grid, check_rl_grid
from ..sampled import (check_classes, check_discretization, delay_split, rated_voltage,
                      sampling_period, transition_map)
from ..errors import PVHostingError

__all__ = ["simulate", "growth_rate", "rated_current", "MAX_STEPS"]

#: Largest number of sampling periods :func:`simulate` accepts.
MAX_STEPS = 10_000_000


def rated_current(rating: float, voltage: float | None = None) -> float:
    """Peak rated phase current ``sqrt(2) rating / (3 U)`` [A].

    With the paper's 500 kW and ``u_pv(rms) = 156 V`` (270 V line to line,
    Table I) this is 1511 A peak (1068 A rms).

    Parameters
    ----------
    rating : float
        Rated power [W].
    voltage : float, optional
        Phase voltage [V rms]; default ``u_pv(rms)`` of the plant file.
    """
    rating = check_positive("rating", rating, "W")
    U = rated_voltage() if voltage is None else check_positive("voltage", voltage, "V")
    return math.sqrt(2.0) * rating / (3.0 * U)


def growth_rate(time, deviation, floor: float | None = None) -> float:
    """Growth (> 0) or decay (< 0) rate of a deviation from its envelope [1/s].

    The envelope is ``max_k |deviation[k](t)|`` (over classes) in consecutive
    windows of about one period of the oscillation (estimated from the zero
    crossings of the largest row in the second half; 1/20 of that half if it
    hardly oscillates). ``log`` of the window maxima is fitted by least
    squares against the times of the maxima over the second half of the
    record above ``floor``, where the dominant mode has taken over.

    Parameters
    ----------
    time : array_like, shape (n,)
        Uniformly spaced times [s].
    deviation : array_like, shape (n,) or (m, n)
        Deviation from the steady state [any unit].
    floor : float, optional
        Envelope values below it are ignored (round-off); default 1e-9 of
        the largest.

    Returns
    -------
    float
        Rate [1/s]; NaN if fewer than 40 points are usable.
    """
    t = np.asarray(time, dtype=float)
    dev = np.atleast_2d(np.asarray(deviation, dtype=float))
    if t.ndim != 1 or dev.shape[-1] != t.size:
        raise PVHostingError(f"time (shape {t.shape}) and deviation (shape {dev.shape}) must share "
                         "their last dimension")
    mag = np.abs(dev)
    e = np.max(mag, axis=0)
    if e.size == 0 or not np.all(np.isfinite(e)) or e.max() == 0:
        return math.nan
    floor = 1e-9 * e.max() if floor is None else float(floor)
    usable = np.nonzero(e > floor)[0]
    if usable.size < 40:
        return math.nan
    last = usable[-1] + 1
    start = last // 2
    if last - start < 20:
        return math.nan
    seg = slice(start, last)
    row = dev[np.argmax(np.max(mag[:, seg], axis=1)), seg]
    crossings = np.count_nonzero(np.diff(np.signbit(row)))
    n = last - start
    if crossings >= 4:
        width = int(math.ceil(2.0 * n / crossings)) + 1
    else:
        width = n // 20
    width = int(min(max(width, 2), max(n // 8, 2)))
    windows = (last - start) // width                 # whole windows from ``start``
    w = e[start:start + windows * width].reshape(windows, width)
    i = np.argmax(w, axis=1)
    peak = w[np.arange(windows), i]
    keep = peak > floor
    if np.count_nonzero(keep) < 4:
        return math.nan
    times = t[start + width * np.arange(windows) + i][keep]
    return float(np.polyfit(times, np.log(peak[keep]), 1)[0])


def _steady_state(Pyy, Pyw, Rw):
    """``M`` with ``Pyy M + Pyw = M Rw``, ``Rw`` a rotation by ``theta``.

    With ``m = M[:, 0] - j M[:, 1]`` this is the complex system
    ``(exp(j theta) I - Pyy) m = Pyw[:, 0] - j Pyw[:, 1]``, solved by LU with
    one step of iterative refinement (residual ~1e-13 of the steady state;
    a real Sylvester solver leaves ~1e-9, visible as a 50 Hz "deviation").
    """
    theta = math.atan2(Rw[1, 0], Rw[0, 0])
    S = np.exp(1j * theta) * np.eye(Pyy.shape[0]) - Pyy
    rhs = Pyw[:, 0] - 1j * Pyw[:, 1]
    m = np.linalg.solve(S, rhs)
    m = m + np.linalg.solve(S, rhs - S @ m)
    return np.column_stack([m.real, -m.imag])


def _per_class(name, value, K, default, unit):
    if value is None:
        return np.asarray(default, dtype=float)
    if isinstance(value, (str, bytes)):
        raise PVHostingError(f"{name} must be a number or one number per class [{unit}], got {value!r}")
    if isinstance(value, Sequence) or isinstance(value, np.ndarray):
        arr = np.asarray(value, dtype=float)
        if arr.shape != (K,):
            raise PVHostingError(f"{name} must be a number or {K} numbers (one per class) [{unit}], "
                             f"got shape {arr.shape}")
    else:
        try:
            arr = np.full(K, float(value))
        except (TypeError, ValueError):
            raise PVHostingError(f"{name} must be a number [{unit}], got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise PVHostingError(f"{name} must be finite [{unit}], got {value!r}")
    return arr


def simulate(population, grid: Grid, duration: float, Ts: float | None = None,
             disturbance=1.0, reference=None, bound: float | None = None, *,
             grid_voltage: float | None = None, voltage: float | None = None,
             f_grid: float = 50.0,
             discretization: str = "tustin_prewarp", max_steps: int = MAX_STEPS):
    """Simulate the grid-side currents of a population after a small disturbance.

    The run starts from the periodic steady state at ``f_grid`` (solved
    exactly: the transition map on (plant, controller, delay) states ``y``
    and the 50 Hz exogenous states ``w`` gives ``y = M w`` with
    ``Phi_yy M - M R = -Phi_yw``, ``R`` the rotation by ``omega_g Ts``) --
    this steady state exists for unstable populations too -- plus
    ``disturbance`` on the grid-side current of the tagged inverter of each
    class. Samples ``t = k Ts``, ``k = 0 .. steps``, are recorded (the
    controller's view; the intersample ripple is not recorded).

    Parameters
    ----------
    population : sequence of (Inverter, count)
        Non-empty, counts >= 0 and not all zero.
    grid : Grid
        Grid behind the common bus.
    duration : float
        Simulated time [s]; ``duration / Ts`` must be at most ``max_steps``.
    Ts : float, optional
        Sampling period [s]; default ``1/f_s`` of the plant (50 us).
    disturbance : float or sequence of float, default 1.0
        Initial deviation of the tagged inverter's ``i2`` from the steady
        state, one value or one per class [A].
    reference : float or sequence of float, optional
        Peak of the 50 Hz current reference ``i_ref``, in phase with ``u_g``
        [A]; default the rated current of each class,
        :func:`rated_current` (``sqrt(2) rating / (3 * 156 V)`` = 1511 A for
        500 kW).
    bound : float, optional
        Stop when any ``|i_s|`` exceeds it [A]; default 10 times the largest
        steady-state ``|i_s|``.
    grid_voltage : float, optional
        Peak phase voltage of ``u_g`` [V]; default ``sqrt(2) u_pv(rms)``
        (220.6 V).
    voltage : float, optional
        Rated phase voltage ``u_pv(rms)`` [V rms] behind the default
        ``reference`` and ``grid_voltage``; default the packaged plant's
        (:func:`impedance.sampled.rated_voltage`, 156 V). Pass
        ``rated_voltage(path)`` for a user's plant file.
    f_grid : float, default 50
        Frequency of ``u_g`` and ``i_ref`` [Hz].
    discretization : str, default "tustin_prewarp"
        PR discretization, see :data:`impedance.sampled.DISCRETIZATIONS`.
    max_steps : int, default 10_000_000

    Returns
    -------
    xarray.Dataset
        Kind ``"simulation"``: ``i_s`` (class, elapsed_time) grid-side
        current of one inverter of each class [A], ``i_s_deviation`` (class,
        elapsed_time) its deviation from the steady state [A], ``u_bus`` and
        ``u_g`` (elapsed_time) [V]; coordinate ``elapsed_time`` [s] from the
        start of the run; per-class coordinates ``Td``, ``count``, ``reference``. Attrs:
        ``status`` ("stable, decayed to X of its initial size in Y s" or
        "unstable, grew by X in Y s"), ``stopped_at_bound`` (0/1),
        ``growth_rate_estimate`` (:func:`growth_rate` of ``i_s_deviation``)
        and ``growth_rate_predicted`` (``ln rho / Ts`` of the transition
        matrix) [1/s], ``frequency_predicted`` [Hz], ``spectral_radius``,
        ``steps``.
    """
    classes = check_classes(population)
    if sum(n for _, n in classes) == 0:
        raise PVHostingError("population is empty: at least one class needs a positive count")
    check_rl_grid(grid)
    Ts = sampling_period(Ts)
    check_discretization(discretization)
    duration = check_positive("duration", duration, "s")
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise PVHostingError(f"max_steps must be a positive integer, got {max_steps!r}")
    steps = int(math.ceil(duration / Ts - 1e-9))
    if steps < 1:
        raise PVHostingError(f"duration / Ts must be at least 1, got duration = {duration!r} s, "
                         f"Ts = {Ts!r} s")
    if steps > max_steps:
        raise PVHostingError(f"duration / Ts = {steps} sampling periods exceeds max_steps = "
                         f"{max_steps}; shorten duration or raise max_steps")
    for inv, _ in classes:
        delay_split(inv.Td, Ts)
    K = len(classes)
    U_rms = rated_voltage() if voltage is None else check_positive("voltage", voltage, "V")
    iref = _per_class("reference", reference, K,
                      [rated_current(inv.rating, U_rms) for inv, _ in classes], "A")
    dist = _per_class("disturbance", disturbance, K, None, "A")
    Ug = math.sqrt(2.0) * U_rms if grid_voltage is None else check_positive(
        "grid_voltage", grid_voltage, "V")
    f_grid = check_positive("f_grid", f_grid, "Hz")
    if bound is not None:
        bound = check_positive("bound", bound, "A")

    # tagged inverter + the rest of each class
    expanded, tagged = [], []
    iref_x = []
    for k, (inv, n) in enumerate(classes):
        tagged.append(len(expanded))
        if n > 1:
            expanded += [(inv, 1.0), (inv, n - 1.0)]
            iref_x += [iref[k], iref[k]]
        else:
            expanded.append((inv, n))
            iref_x.append(iref[k])
    omega_g = 2 * math.pi * f_grid
    counts = np.array([n for _, n in expanded])
    Phi, bus, _ = transition_map(tuple(expanded), grid, Ts, discretization, counts,
                                 exo=(omega_g, Ug, np.array(iref_x)))
    nz = Phi.shape[0]
    nxp = 3 * len(expanded)
    w_idx = np.array([nxp, nxp + 1])
    y_idx = np.setdiff1d(np.arange(nz), w_idx)
    Pyy = Phi[np.ix_(y_idx, y_idx)]
    Pyw = Phi[np.ix_(y_idx, w_idx)]
    Rw = Phi[np.ix_(w_idx, w_idx)]
    M = _steady_state(Pyy, Pyw, Rw)              # y = M w in the periodic steady state
    ev = np.linalg.eigvals(Pyy)
    z_dom = ev[np.argmax(np.abs(ev))]
    rho = float(abs(z_dom))
    rate_pred = math.log(rho) / Ts
    freq_pred = abs(math.atan2(z_dom.imag, z_dom.real)) / (2 * math.pi * Ts)

    i2_rows = np.array([3 * j + 2 for j in tagged])     # positions in z
    i2_y = np.searchsorted(y_idx, i2_rows)               # positions in y
    z = np.zeros(nz)
    z[w_idx] = (1.0, 0.0)
    z[y_idx] = M @ z[w_idx]
    z[i2_rows] += dist
    out_rows = np.vstack([np.eye(nz)[i2_rows], bus[None, :], Ug * np.eye(nz)[w_idx[:1]]])
    steady_rows = np.zeros((K, nz))
    steady_rows[:, w_idx] = M[i2_y]

    steady_peak = float(np.max(np.hypot(M[i2_y, 0], M[i2_y, 1])))
    if bound is None:
        bound = 10.0 * max(steady_peak, float(np.max(np.abs(dist))), 1e-12)
    both, stopped = propagate(Phi, z, np.vstack([out_rows, steady_rows]), steps,
                              bound=bound, watch=K)
    rec, i_ss = both[:, :out_rows.shape[0]], both[:, out_rows.shape[0]:].T
    time = Ts * np.arange(rec.shape[0])
    i_s = rec[:, :K].T
    dev = i_s - i_ss
    est = growth_rate(time, dev) if np.any(dist != 0) else math.nan
    initial = float(np.max(np.abs(dist)))
    tail = max(2, min(int(round(0.02 / Ts)), dev.shape[1] // 10))   # last 20 ms or 10 %
    final = float(np.max(np.abs(dev[:, -tail:])))
    span = float(time[-1])
    if initial == 0:
        status = "no disturbance"
    elif stopped or (math.isfinite(est) and est > 0):
        status = (f"unstable, grew by {final / initial:.4g} in {span:.6g} s "
                  f"(deviation now {final / initial:.4g} of its initial size; "
                  f"fitted rate {est:+.4g} 1/s)")
    else:
        status = (f"stable, decayed to {final / initial:.4g} of its initial size in {span:.6g} s "
                  f"(fitted rate {est:+.4g} 1/s)")
    if stopped:
        status += f" (stopped: |i_s| exceeded bound = {bound:.6g} A)"
    data_vars = {
        "i_s": (("class", "elapsed_time"), i_s,
                {"units": "A", "long_name": "grid-side current of one inverter of each class"}),
        "i_s_deviation": (("class", "elapsed_time"), dev,
                          {"units": "A", "long_name": "deviation of i_s from the periodic "
                                                      "steady state"}),
        "u_bus": (("elapsed_time",), rec[:, K], {"units": "V", "long_name": "common-bus voltage"}),
        "u_g": (("elapsed_time",), rec[:, K + 1], {"units": "V", "long_name": "grid voltage source"}),
    }
    coords = {
        # not "time": CF reads a coordinate of that name as dates ("s since" an epoch)
        "elapsed_time": ("elapsed_time", decimal_axis(time),
                         {"units": "s", "long_name": "time since the start of the run (sample "
                                                     "instants k Ts)"}),
        "class": ("class", np.arange(K), {"units": "1", "long_name": "inverter class index"}),
        "Td": ("class", np.array([inv.Td for inv, _ in classes]),
               {"units": "s", "long_name": "total digital delay"}),
        "count": ("class", np.array([n for _, n in classes]),
                  {"units": "1", "long_name": "number of inverters in the class"}),
        "reference": ("class", iref, {"units": "A", "long_name": "peak of the 50 Hz current "
                                                                 "reference"}),
    }
    attrs = {
        "status": status, "stopped_at_bound": int(stopped), "bound": float(bound),
        "growth_rate_estimate": est, "growth_rate_predicted": rate_pred,
        "frequency_predicted": freq_pred, "spectral_radius": rho,
        "steps": int(rec.shape[0] - 1), "steps_requested": steps, "Ts": Ts,
        "grid_L": grid.L, "grid_R": grid.R, "grid_voltage": Ug, "f_grid": f_grid,
        "discretization": discretization,
        "model": ("exact sampled-data transition map (ZOH, delay lambda = Td/Ts - 0.5, "
                  "discrete PR, capacitor-current damping); one tagged inverter per class"),
        "initial_condition": "periodic steady state plus disturbance on the tagged i2",
    }
    return make_dataset("simulation", data_vars, coords, attrs,
                        title="sampled-data simulation of the grid-side currents of a PV plant")
