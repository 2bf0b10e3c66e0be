"""Hosting-capacity maps: critical counts over a grid of parameters, with margins,
Monte-Carlo tolerances and optional dask scheduling.

Axes (names of ``axes=``):

- an :class:`impedance.Inverter` field (``Td``, ``kd``, ``kp``, ``L2``, ...):
  applied to the **added** class only (for ``Td`` its delay);
- ``all_<field>`` (e.g. ``all_kd``): applied to every class, base and added;
- grid fields ``L`` [H], ``R`` [Ohm]; derived ``Ssc`` [VA], the three-phase
  short-circuit power at the bus, ``Ssc = U^2 / |Z_g(j 2 pi f_grid)|`` with
  ``U`` the line-to-line voltage the grid is referred to (``voltage=``,
  default 270 V, the low side of Table V's split-winding transformers) and
  ``|Z_g| = sqrt(R^2 + (2 pi f_grid L)^2)``; ``XR`` = ``2 pi f_grid L / R``
  (fixes the split; without it ``Ssc`` keeps the X/R of ``grid``); ``SCR`` =
  ``Ssc / rating`` with the plant rating ``rating=`` [W]. At most one of
  ``L``, ``Ssc``, ``SCR`` and one of ``R``, ``XR``;
- ``N_base<k>``: the count of base class ``k`` (0-based, order of ``base``);
- ``pll_bandwidth`` [Hz]: the natural frequency of the added class's PLL
  (:meth:`impedance.Inverter.with_pll`, keeping its damping, 0.707 if it had none).

Classes with a PLL. When a class of a cell has a PLL (or a dc link)
the admittances depend on the count through the operating point, so the
batched closed form does not apply: each such cell is solved by the dq
boundary search, :func:`criteria.critical_counts` ->
:func:`criteria.dq.dq_critical_counts` (verdicts at every whole count up to
the power-flow limit, then bisection), one cell after another in chunks of at
most ``DQ_CHUNK`` cells (so ``progress`` reports as it goes; a 10 x 10 map
takes seconds). Those maps add ``feasible_up_to`` (the power-flow limit per
cell; the hosting count never exceeds it) and their ``crossing_frequency`` is in
the dq frame (``attrs["frequency_frame"] = "dq"``). ``margin=`` is not
available for them (ValueError).

Scanned classes. ``added`` and base classes may be
:class:`impedance.scan.Scan` admittances (or other admittance ports), and the
grid, when no grid axis is given, a :class:`impedance.Network` or an impedance
scan; those problems go through the band-limited path of the batched solver
(:func:`criteria.batch.solve_boundaries`). A scan has no parameters, so only the
axes that do not change a scanned class apply: ``N_base<k>`` and the grid axes
(on a :class:`impedance.Grid`); an inverter-field axis that would change a
scanned class (``Td`` of a scanned added class, ``all_<field>`` with any scanned
class), ``spread=`` over a scanned class and ``margin=`` (model problems only)
raise ``ValueError`` saying why. ``hosting_power`` of a scanned added class is NaN
(a scan states no rating).

The map is split into chunks of problems in a fixed way, so the in-process
run and a dask run compute exactly the same numbers.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from impedance.dataset import SHARED_VARIABLES, boundary_coordinate, make_dataset
from impedance.delay import check_delay_model
from impedance.parameters import INVERTER_FIELDS, Grid, Inverter

from .batch import BoundaryProblem, is_model_problem, solve_boundaries
from .boundaries import critical_counts
from .methods import method_entry
from .loci import class_port
from .population import (ClassLike, GridLike, N_MAX_DEFAULT, Population, check_count, check_grid,
                         check_population, has_pll)
from impedance.errors import PVHostingError
from impedance.ports import band_of, delay_of

__all__ = ["hosting_map", "short_circuit_power", "grid_from_ssc"]

GRID_AXES = {"L": ("H", "grid inductance"), "R": ("Ohm", "grid resistance"),
             "Ssc": ("VA", "short-circuit power at the bus"),
             "XR": ("1", "grid X/R ratio at f_grid"),
             "SCR": ("1", "short-circuit ratio Ssc / plant rating")}
CONNECT_TIMEOUT = "5s"
DQ_CHUNK = 10       #: cells per chunk of a map with PLL classes (solved one by one)
PLL_AXES = {"pll_bandwidth": ("Hz", "PLL natural frequency of the added class")}


def short_circuit_power(grid: Grid, voltage: float = 270.0, f_grid: float = 50.0) -> float:
    """``Ssc = U^2 / |R + j 2 pi f_grid L|`` [VA] (three-phase, ``U`` line-to-line [V])."""
    z = math.hypot(grid.R, 2 * math.pi * f_grid * grid.L)
    if z == 0:
        raise PVHostingError("the grid impedance is zero: the short-circuit power is infinite")
    return voltage ** 2 / z


def grid_from_ssc(Ssc: float, XR: float = math.inf, voltage: float = 270.0,
                  f_grid: float = 50.0) -> Grid:
    """The grid with short-circuit power ``Ssc`` [VA] and ratio ``XR`` [-] (inverse of
    :func:`short_circuit_power`)."""
    if not (math.isfinite(Ssc) and Ssc > 0):
        raise PVHostingError(f"Ssc must be a positive short-circuit power [VA], got {Ssc!r}")
    if not XR > 0:
        raise PVHostingError(f"XR must be positive (inf for a purely inductive grid), got {XR!r}")
    z = voltage ** 2 / Ssc
    R = 0.0 if math.isinf(XR) else z / math.sqrt(1 + XR ** 2)
    X = z if math.isinf(XR) else R * XR
    return Grid(L=X / (2 * math.pi * f_grid), R=R)


def _check_axes(axes, n_base, rating):
    if not isinstance(axes, dict) or not axes:
        raise PVHostingError("axes must be a non-empty dict of name -> 1-D array")
    fields = [f for f in INVERTER_FIELDS]
    known = fields + [f"all_{f}" for f in fields] + list(GRID_AXES) \
        + [f"N_base{k}" for k in range(n_base)] + list(PLL_AXES)
    out = {}
    for name, values in axes.items():
        if name not in known:
            raise PVHostingError(f"unknown axis {name!r}; known: {', '.join(known)}")
        v = np.asarray(values, dtype=float)
        if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)):
            raise PVHostingError(f"axis {name!r} must be a non-empty 1-D array of finite numbers, "
                             f"got {values!r}")
        if name in ("Ssc", "SCR", "XR", "pll_bandwidth") and np.any(v <= 0):
            raise PVHostingError(f"axis {name!r} must be positive, got {v[v <= 0][0]!r}")
        if name.startswith("N_base") or name in ("L", "R"):
            if np.any(v < 0):
                raise PVHostingError(f"axis {name!r} must be non-negative, got {v[v < 0][0]!r}")
        out[name] = v
    if sum(a in out for a in ("L", "Ssc", "SCR")) > 1 or sum(a in out for a in ("R", "XR")) > 1:
        raise PVHostingError("grid axes conflict: give at most one of L, Ssc, SCR and one of R, XR")
    if "SCR" in out and (rating is None or not rating > 0):
        raise PVHostingError(f"axis 'SCR' needs the plant rating: rating=... [W] > 0, got {rating!r}")
    return out


def _check_scan_axes(ax, classes, grid, spread):
    """Refuse the axes (and tolerances) that would change a scanned class or a grid that
    is not a :class:`Grid`: a scan has no parameters to change."""
    scanned = [k for k, c in enumerate(classes) if not isinstance(c, Inverter)]
    n_base = len(classes) - 1
    who = lambda k: "the added class" if k == n_base else f"base class {k}"    # noqa: E731
    for name in ax:
        if name in INVERTER_FIELDS and n_base in scanned:
            raise PVHostingError(f"axis {name!r} changes the added class, which is a "
                             f"{type(classes[-1]).__name__} (a scan has no {name}); axes that "
                             "apply to scans: N_base<k> and the grid axes "
                             + ", ".join(GRID_AXES))
        if name.startswith("all_") and scanned:
            raise PVHostingError(f"axis {name!r} changes every class, but {who(scanned[0])} is a "
                             f"{type(classes[scanned[0]]).__name__} (a scan has no "
                             f"{name[4:]}); axes that apply to scans: N_base<k> and the grid "
                             "axes " + ", ".join(GRID_AXES))
        if name in GRID_AXES and not isinstance(grid, Grid):
            raise PVHostingError(f"axis {name!r} changes the grid's R-L branch, but the grid is a "
                             f"{type(grid).__name__}; grid axes need grid= a Grid")
    if spread and scanned:
        raise PVHostingError(f"spread= perturbs inverter fields, but {who(scanned[0])} is a "
                         f"{type(classes[scanned[0]]).__name__}: give scanned classes no spread")


def _class_text(c) -> str:
    if isinstance(c, Inverter):
        return f"{c.Td * 1e6:g}us"
    band = band_of(c)
    return type(c).__name__ + (f"({band[0]:.6g}..{band[1]:.6g} Hz)" if band else "")


def _grid(grid, vals, voltage, f_grid, rating):
    """The cell's grid from the grid-axis values in ``vals``."""
    if not isinstance(grid, Grid):                    # a Network or a scan: no grid axes
        return grid
    w = 2 * math.pi * f_grid
    if "SCR" in vals or "Ssc" in vals:
        Ssc = vals["SCR"] * rating if "SCR" in vals else vals["Ssc"]
        z = voltage ** 2 / Ssc
        if "R" in vals:
            if vals["R"] > z:
                raise PVHostingError(f"R = {vals['R']} Ohm exceeds |Z_g| = {z:.4g} Ohm of Ssc = {Ssc} VA")
            return Grid(L=math.sqrt(z * z - vals["R"] ** 2) / w, R=vals["R"])
        XR = vals.get("XR", math.inf if grid.R == 0 else w * grid.L / grid.R)
        return grid_from_ssc(Ssc, XR, voltage, f_grid)
    L = vals.get("L", grid.L)
    R = L * w / vals["XR"] if "XR" in vals else vals.get("R", grid.R)
    return Grid(L=L, R=R)


def _check_spread(spread, samples):
    if spread is None:
        return {}
    if samples is None:
        raise PVHostingError("spread= needs samples=N (Monte-Carlo draws)")
    out = {}
    for name, spec in dict(spread).items():
        if name not in INVERTER_FIELDS or name == "rating":
            raise PVHostingError(f"spread names an unknown inverter field {name!r}; known: "
                             f"{', '.join(f for f in INVERTER_FIELDS if f != 'rating')}")
        if isinstance(spec, (int, float)) and not isinstance(spec, bool):
            spec = ("relative", float(spec))
        if not (isinstance(spec, tuple) and len(spec) == 2
                and spec[0] in ("relative", "uniform", "normal")):
            raise PVHostingError(f"spread[{name!r}] must be a relative tolerance or ('uniform', "
                             f"half_width) / ('normal', sigma) in the field's unit, got {spec!r}")
        width = float(spec[1])
        if not (math.isfinite(width) and width >= 0) or (spec[0] == "relative" and width >= 1):
            raise PVHostingError(f"spread[{name!r}] = {spec!r}: the width must be finite, >= 0 "
                             f"(and < 1 for a relative tolerance)")
        out[name] = (spec[0], width)
    return out


def _draws(spread, samples, n_class, seed):
    """Per field, per draw and per class: the value's perturbation (factor or offset)."""
    rng = np.random.default_rng(seed)
    out = {}
    for name, (kind, w) in sorted(spread.items()):
        if kind == "relative":
            out[name] = 1 + rng.uniform(-w, w, (samples, n_class))
        elif kind == "uniform":
            out[name] = rng.uniform(-w, w, (samples, n_class))
        else:
            out[name] = rng.normal(0.0, w, (samples, n_class))
    return out


def _perturb(inv, draws, spread, s, k):
    if not draws:
        return inv
    ch = {}
    for name, d in draws.items():
        v = getattr(inv, name)
        ch[name] = v * d[s, k] if spread[name][0] == "relative" else v + d[s, k]
    try:
        return inv.replace(**ch)
    except ValueError as e:
        raise PVHostingError(f"spread {spread} makes a parameter non-physical in draw {s}: {e}") from None


def _is_dq(problem) -> bool:
    """A class of the problem needs the dq model (:func:`criteria.population.has_pll`)."""
    return has_pll(list(problem.base) + [(problem.added, 1)])


def _solve_chunk(problems, delay, margin):
    """One chunk through the batched solver, as plain arrays (picklable)."""
    if any(_is_dq(p) for p in problems):
        return _solve_dq_chunk(problems, delay)
    b = solve_boundaries(problems, delay=delay, margin=margin)
    alone_f = np.array([r[0].frequency if r else np.nan for r in b.unstable_alone])
    flag = np.array([bool(r) for r in b.unstable_alone])
    und = np.array([b.undecided[i][0][0] if b.undecided and b.undecided[i] else np.inf
                    for i in range(len(problems))])
    return (b.counts, b.frequencies, b.stable_at_start, flag, alone_f, b.margin_count,
            b.unstable_above, np.full(len(problems), np.inf), und)


def _solve_dq_chunk(problems, delay):
    """Cells with PLL classes, one dq boundary search each (module docstring)."""
    bs = [critical_counts(p.base, p.added, p.grid, delay=delay, n_max=p.n_max, feeders=p.feeders)
          for p in problems]
    B = max([len(b) for b in bs] + [1])
    counts, freqs = np.full((len(bs), B), np.nan), np.full((len(bs), B), np.nan)
    for i, b in enumerate(bs):
        counts[i, :len(b)] = b.counts
        freqs[i, :len(b)] = b.frequencies
    alone_f = np.array([b.unstable_alone[0].frequency if b.unstable_alone else np.nan for b in bs])
    return (counts, freqs, np.array([b.stable_at_start for b in bs]),
            np.array([bool(b.unstable_alone) for b in bs]), alone_f,
            np.full(len(bs), np.nan), np.array([b.unstable_above for b in bs]),
            np.array([b.feasible_up_to for b in bs]),
            np.array([b.undecided[0][0] if b.undecided else np.inf for b in bs]))


def _run(chunks, delay, margin, scheduler, progress):
    total = sum(len(c) for c in chunks)
    if scheduler is None:
        out, done = [], 0
        for c in chunks:
            out.append(_solve_chunk(c, delay, margin))
            done += len(c)
            if progress is not None:
                progress(done, total)
        return out
    try:
        import dask
    except ImportError:
        raise PVHostingError("scheduler= needs the optional dask extra (pip install -e .[dask])") from None
    if isinstance(scheduler, str) and scheduler == "processes":
        from contextlib import nullcontext
        from dask.diagnostics import ProgressBar          # dask's own bar, on stdout
        tasks = [dask.delayed(_solve_chunk)(c, delay, margin) for c in chunks]
        with ProgressBar() if progress is not None else nullcontext():
            out = list(dask.compute(*tasks, scheduler="processes"))
        if progress is not None:
            progress(total, total)
        return out
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise PVHostingError("a dask cluster needs the optional extra 'distributed' "
                         "(pip install -e .[dask])") from None
    own = isinstance(scheduler, str)
    if own:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as e:
            raise PVHostingError(f"scheduler {scheduler!r} cannot be reached: {e}") from None
    elif isinstance(scheduler, Client):
        client = scheduler
    else:
        raise PVHostingError(f"scheduler must be None, 'processes', an address or a "
                         f"distributed.Client, got {scheduler!r}")
    try:
        # the futures also show on the cluster's own dashboard (client.dashboard_link)
        futures = client.map(_solve_chunk, chunks, delay=delay, margin=margin, pure=False)
        done = 0
        for fut in as_completed(futures):
            done += len(chunks[futures.index(fut)])
            if progress is not None:
                progress(done, total)
        return client.gather(futures)
    finally:
        if own:
            client.close()


def _pad(arrays, width):
    out = np.full((sum(a.shape[0] for a in arrays), width), np.nan)
    r = 0
    for a in arrays:
        out[r:r + a.shape[0], :a.shape[1]] = a
        r += a.shape[0]
    return out


def _bands(counts, stable0, n_max):
    """Lowest and highest integer count of each stable band (as ``stable_counts``, over
    ``0 < N <= n_max``; ``n_max`` per problem: the search top ``min(n_max, unstable_above)``)."""
    P, B = counts.shape
    nb = np.sum(~np.isnan(counts), axis=1)
    n_max = np.broadcast_to(np.asarray(n_max, dtype=float), (P,))
    edges = np.concatenate([np.zeros((P, 1)), counts, np.full((P, 1), np.nan)], axis=1)
    edges[np.arange(P), nb + 1] = n_max
    top = np.floor(n_max + 1e-9)
    K = B // 2 + 1
    low, high = np.full((P, K), np.nan), np.full((P, K), np.nan)
    for k in range(K):
        j = 2 * k + np.where(stable0, 0, 1)
        ok = j <= nb
        jj = np.minimum(j, B + 1)
        lo = edges[np.arange(P), jj]
        hi = edges[np.arange(P), np.minimum(jj + 1, B + 1)]
        first = np.where(jj == 0, 0, np.floor(lo + 1e-9) + 1)
        last = np.where(jj + 1 == nb + 1, top, np.ceil(hi - 1e-9) - 1)
        ok &= first <= last
        low[:, k] = np.where(ok, first, np.nan)
        high[:, k] = np.where(ok, last, np.nan)
    return low, high


#: What a hosting count equal to the search limit means (attribute of the map).
SEARCH_LIMIT_COMMENT = ("where at_search_limit is 1 the value is the search limit n_max: the "
                        "capacity is at least that, not equal to it")


def hosting_map(inverter: ClassLike, grid: GridLike, axes: dict, base: Population = (), added=None,
                method: str = "nyquist", delay: str = "exact", margin: float | None = None,
                n_max: float = N_MAX_DEFAULT, rating: float | None = None, scheduler=None,
                samples: int | None = None, spread: dict | None = None, seed=None,
                progress=None, voltage: float = 270.0, f_grid: float = 50.0,
                confidence: float = 0.95, chunk_size: int = 10000):
    """Stable hosting capacity of ``added`` inverters over a grid of parameters.

    Parameters
    ----------
    inverter : Inverter or Scan
        The plant's inverter; the added class when ``added`` is None.
    grid : Grid, Network or impedance Scan
        Grid at the bus; axes override its fields (a Grid only).
    axes : dict of str to 1-D array
        See the module docstring for the names and what they change (and
        which apply to scanned classes).
    base : sequence of (Inverter or Scan, count)
        The plant before the addition.
    added : Inverter or Scan, optional
    method, delay : str
        ``"nyquist"`` with ``"exact"`` or ``"padeK"``.
    margin : float, optional
        Required modulus margin ``min_w |1 + L(jw)|`` [-] (one port): adds
        ``margin_count`` (the count where it is first lost, on the solver's
        refined grid) and ``hosting_count_margin``.
    n_max : float, default 2000
        Largest count considered, the search limit (the default is
        :data:`criteria.population.N_MAX_DEFAULT`, as for
        :func:`criteria.critical_counts`). A cell with no boundary up to it
        has ``hosting_count = n_max`` and ``at_search_limit = 1``: at least
        ``n_max``, not a capacity.
    rating : float, optional
        Plant rating [W] for the ``SCR`` axis.
    scheduler : None, "processes", str or distributed.Client
        None: in-process, vectorized. Otherwise dask (optional extra).
    samples : int, optional
        Monte-Carlo draws; with ``spread`` ({field: relative tolerance,
        ``("uniform", half_width)`` or ``("normal", sigma)`` in the field's
        unit}), drawn per class and per draw, shared by every cell.
    seed : int, optional
    progress : callable, optional
        ``progress(done, total)`` in problems, after each chunk.
    voltage : float, default 270
        Line-to-line voltage the grid is referred to, for ``Ssc`` [V].
    f_grid : float, default 50 [Hz]
    confidence : float, default 0.95
        For ``hosting_count_confidence``.
    chunk_size : int
        Problems per chunk (one task each under dask).

    Returns
    -------
    xarray.Dataset
        ``critical_count``, ``crossing_frequency`` [Hz] (axes, boundary);
        ``stable_at_start``, ``hosting_count`` (the largest ``N`` with every
        count ``1..N`` stable; 0 if one inverter is not), ``hosting_power`` [W]
        (rated power of the added inverters at the hosting count),
        ``at_search_limit`` (1 where the hosting count is the search limit
        ``n_max``: at least ``n_max``, flag_values/flag_meanings),
        ``unstable_alone``, ``unstable_above``, ``alone_frequency`` [Hz] (axes); ``stable_low``, ``stable_high``
        (axes, band). With ``samples``: ``probability_unstable`` (axes,
        count), ``hosting_count_confidence`` (axes), ``sample_hosting_count``
        (axes, sample) and the draws ``draw_<field>`` (sample, class).
    """
    if not method_entry(method).batched:
        raise PVHostingError(f"hosting maps use method='nyquist' (poles and sampled are not batched); "
                         f"got {method!r}")
    check_delay_model(delay)
    if not isinstance(inverter, Inverter):
        class_port(inverter, name="inverter")
    check_grid(grid, ports=True)
    added = inverter if added is None else added
    if not isinstance(added, Inverter):
        class_port(added, name="added")
    scanned_base = _pairs(base) and not all(isinstance(item[0], Inverter) for item in base)
    base = check_population(base, allow_empty=True, name="base", ports=bool(scanned_base))
    n_max = check_count("n_max", n_max)
    if n_max <= 0 or n_max > 1e6:
        raise PVHostingError(f"n_max must be in (0, 1e6] inverters, got {n_max!r}")
    for name, v in (("voltage", voltage), ("f_grid", f_grid)):
        if not (math.isfinite(v) and v > 0):
            raise PVHostingError(f"{name} must be positive and finite, got {v!r}")
    if not 0 < confidence < 1:
        raise PVHostingError(f"confidence must be in (0, 1), got {confidence!r}")
    if samples is not None and (isinstance(samples, bool) or int(samples) != samples
                                or not 1 <= samples <= 100_000):
        raise PVHostingError(f"samples must be an integer from 1 to 100000, got {samples!r}")
    ax = _check_axes(axes, len(base), rating)
    spread = _check_spread(spread, samples)
    S = int(samples) if samples is not None else 0
    classes = [inv for inv, _ in base] + [added]
    _check_scan_axes(ax, classes, grid, spread)
    if "pll_bandwidth" in ax and not isinstance(added, Inverter):
        raise PVHostingError(f"axis 'pll_bandwidth' needs a model added class (Inverter), got "
                         f"{type(added).__name__}")
    draws = _draws(spread, S, len(classes), seed) if S else {}
    names = list(ax)
    shape = tuple(ax[n].size for n in names)
    inv_ax = [n for n in names if n in INVERTER_FIELDS or n.startswith("all_")
              or n in PLL_AXES]
    grid_ax = [n for n in names if n in GRID_AXES]
    grids, invs = {}, {}
    problems = []
    for s in range(-1, S):                             # -1: the nominal plant
        for idx in itertools.product(*(range(k) for k in shape)):
            v = {n: float(ax[n][i]) for n, i in zip(names, idx)}
            gk = tuple(v[n] for n in grid_ax)
            if gk not in grids:
                grids[gk] = _grid(grid, v, voltage, f_grid, rating)
            ik = (s,) + tuple(v[n] for n in inv_ax)
            if ik not in invs:
                every = {n[4:]: v[n] for n in inv_ax if n.startswith("all_")}
                own = {n: v[n] for n in inv_ax if not n.startswith("all_") and n not in PLL_AXES}
                cl = [c.replace(**every) if every else c for c in classes]
                cl[-1] = cl[-1].replace(**own) if own else cl[-1]
                if "pll_bandwidth" in v:
                    pll = cl[-1].pll
                    cl[-1] = cl[-1].with_pll(v["pll_bandwidth"],
                                             0.707 if pll is None else pll.damping,
                                             "terminal" if pll is None else pll.measure)
                invs[ik] = [c if s < 0 else _perturb(c, draws, spread, s, k)
                            for k, c in enumerate(cl)]
            cl = invs[ik]
            b = tuple((c, v.get(f"N_base{k}", n)) for k, (c, (_, n)) in enumerate(zip(cl, base)))
            problems.append(BoundaryProblem(b, cl[-1], grids[gk], None, n_max))
    dq = any(_is_dq(p) for p in problems)
    if dq and margin is not None:
        raise PVHostingError("margin= is not available for classes with a PLL (dq models)")
    step = min(chunk_size, DQ_CHUNK) if dq else chunk_size
    chunks = [problems[i:i + step] for i in range(0, len(problems), step)]
    res = _run(chunks, delay, margin, scheduler, progress)
    B = max(r[0].shape[1] for r in res)
    counts, freqs = _pad([r[0] for r in res], B), _pad([r[1] for r in res], B)
    stable0 = np.concatenate([r[2] for r in res])
    flag, alone_f = np.concatenate([r[3] for r in res]), np.concatenate([r[4] for r in res])
    above = np.concatenate([r[6] for r in res])
    feasible = np.concatenate([r[7] for r in res])
    low, high = _bands(counts, stable0, np.minimum(np.minimum(n_max, above), feasible))
    # every count 1..hosting is stable (0 when one inverter is not)
    with np.errstate(invalid="ignore"):
        has_one = (low <= 1) & (high >= 1)
    hosting = np.where(has_one, high, 0).max(axis=1, initial=0).astype(int)
    # a count the data do not decide is never hosted: stop below the first undecided interval
    und_from = np.concatenate([r[8] for r in res])
    limit = np.where(np.isfinite(und_from), np.ceil(und_from - 1e-9) - 1, np.inf)
    undecided = limit < hosting + 1
    hosting = np.where(undecided, np.maximum(np.minimum(hosting, limit), 0), hosting).astype(int)
    M = int(np.prod(shape))
    rated = np.array([getattr(p.added, "rating", np.nan) for p in problems[:M]])
    dims = tuple(names)
    at = lambda a: a[:M].reshape(shape + a.shape[1:])          # noqa: E731
    one = {"units": "1"}
    data = {
        "critical_count": (dims + ("boundary",), at(counts), SHARED_VARIABLES["critical_count"]),
        "crossing_frequency": (dims + ("boundary",), at(freqs),
                               SHARED_VARIABLES["crossing_frequency"]),
        "stable_at_start": (dims, at(stable0).astype(np.int8),
                            dict(one, long_name="stable just above zero added inverters (1/0)",
                                 flag_values=np.array([0, 1], dtype=np.int8),
                                 flag_meanings="unstable_at_start stable_at_start")),
        "hosting_count": (dims, at(hosting),
                          dict(one, long_name="largest count below the first loss of stability "
                                              "or the first count the data do not decide",
                               comment=SEARCH_LIMIT_COMMENT)),
        "undecided": (dims, at(undecided).astype(np.int8), dict(
            one, long_name="the data do not decide the count just above hosting_count (1/0)",
            flag_values=np.array([0, 1], dtype=np.int8),
            flag_meanings="decided undecided_above_hosting_count")),
        "undecided_from": (dims, at(und_from), dict(one, long_name=(
            "lowest count the data do not decide (inf: every count decided)"))),
        "hosting_power": (dims, at(hosting[:M] * rated),
                          dict(SHARED_VARIABLES["hosting_power"], comment=SEARCH_LIMIT_COMMENT)),
        "at_search_limit": (dims, at(hosting >= np.floor(n_max + 1e-9)).astype(np.int8),
                            dict(one, long_name="hosting count at the search limit n_max: no "
                                 "loss of stability found up to n_max, the capacity is at least "
                                 "n_max", flag_values=np.array([0, 1], dtype=np.int8),
                                 flag_meanings="below_search_limit at_least_search_limit")),
        "stable_low": (dims + ("band",), at(low), dict(one, long_name="lowest stable count of band")),
        "stable_high": (dims + ("band",), at(high),
                        dict(one, long_name="highest stable count of band")),
        "unstable_alone": (dims, at(flag).astype(np.int8),
                           dict(one, long_name="a class present is unstable alone (1/0)",
                                flag_values=np.array([0, 1], dtype=np.int8),
                                flag_meanings="every_class_stable_alone a_class_unstable_alone")),
        "unstable_above": (dims, at(above), dict(one, long_name=(
            "count above which differential modes of a class unstable alone are unstable"))),
        "alone_frequency": (dims, at(alone_f),
                            {"units": "Hz", "long_name": "mode of the class unstable alone"}),
    }
    if dq:
        data["feasible_up_to"] = (dims, at(feasible), dict(one, long_name=(
            "largest count with a power-flow solution (inf: all up to n_max)")))
    if margin is not None:
        mc = np.concatenate([r[5] for r in res])
        hm = np.where(np.isfinite(mc), np.minimum(hosting, np.ceil(mc - 1e-9) - 1), hosting)
        hm = np.maximum(np.where(flag, 0, hm), 0).astype(int)
        data["margin_count"] = (dims, at(np.minimum(mc, n_max)),
                                dict(one, long_name=f"count where min |1 + L(jw)| < {margin}"))
        data["hosting_count_margin"] = (dims, at(hm), dict(one, long_name=(
            f"hosting count keeping the modulus margin {margin}")))
    coords = {n: (n, ax[n], _axis_attrs(n)) for n in names}
    coords["boundary"] = boundary_coordinate(B)
    coords["band"] = ("band", np.arange(low.shape[1]), dict(one, long_name="stable band index"))
    if S:
        _monte_carlo(data, coords, counts[M:], low[M:], high[M:], hosting[M:], shape, dims, S,
                     n_max, confidence, draws, spread, len(base))
    band_limited = not all(is_model_problem(p.base, p.added, p.grid) for p in problems[:1])
    attrs = {"method": method + (" (band-limited)" if band_limited else ""), "delay_model": delay, "n_max": float(n_max), "voltage": voltage,
             "f_grid": f_grid, "added_Td": delay_of(added), "samples": S,
             "added": _class_text(added),
             "base": "; ".join(f"{_class_text(inv)}:{n:g}" for inv, n in base),
             "axes_apply_to": "inverter fields: added class; all_<field>: every class"}
    if dq:
        attrs["frequency_frame"] = "dq"
        attrs["method"] = "nyquist (dq, per cell)"
    if rating is not None:
        attrs["rating"] = float(rating)
    if seed is not None:
        attrs["seed"] = str(seed)
    return make_dataset("hosting_map", data, coords, attrs,
                        title=f"hosting capacity of a PV plant against {', '.join(names)}")


def _pairs(base) -> bool:
    """``base`` looks like a sequence of pairs (else the validators say what is wrong)."""
    try:
        return all(len(item) == 2 for item in base)
    except TypeError:
        return False


def _axis_attrs(name):
    if name in PLL_AXES:
        return {"units": PLL_AXES[name][0], "long_name": PLL_AXES[name][1]}
    if name in GRID_AXES:
        return {"units": GRID_AXES[name][0], "long_name": GRID_AXES[name][1]}
    if name.startswith("N_base"):
        return {"units": "1", "long_name": f"count of base class {name[6:]}"}
    field = name[4:] if name.startswith("all_") else name
    who = "every class" if name.startswith("all_") else "added class"
    return {"units": INVERTER_FIELDS[field][0], "long_name": f"{field} of the {who}"}


def _monte_carlo(data, coords, counts, low, high, hosting, shape, dims, S, n_max, confidence,
                 draws, spread, n_base):
    n = np.arange(int(np.floor(n_max)) + 1)
    stable = np.zeros((low.shape[0], n.size), dtype=bool)
    for k in range(low.shape[1]):
        stable |= (low[:, k, None] <= n) & (n <= high[:, k, None])
    M = int(np.prod(shape))
    p_unst = 1 - stable.reshape(S, M, n.size).mean(axis=0)
    ok = (1 - p_unst[:, 1:]) >= confidence
    conf = np.where(ok.all(axis=1), n[-1], np.argmin(ok, axis=1))
    one = {"units": "1"}
    data["probability_unstable"] = (dims + ("count",), p_unst.reshape(shape + (n.size,)),
                                    dict(one, long_name="fraction of draws unstable at the count"))
    data["hosting_count_confidence"] = (dims, conf.reshape(shape), dict(one, long_name=(
        f"largest count with every count 1..N stable in >= {confidence:g} of draws")))
    data["sample_hosting_count"] = (dims + ("sample",),
                                    np.moveaxis(hosting.reshape((S,) + shape), 0, -1),
                                    dict(one, long_name="hosting count of each draw"))
    coords["count"] = ("count", n, dict(one, long_name="added inverters"))
    coords["sample"] = ("sample", np.arange(S), dict(one, long_name="Monte-Carlo draw"))
    coords["class"] = ("class", np.array([f"base{k}" for k in range(n_base)] + ["added"],
                                         dtype=object), {"long_name": "inverter class"})
    for name, d in draws.items():
        kind, w = spread[name]
        unit = "1" if kind == "relative" else INVERTER_FIELDS[name][0]
        what = "factor" if kind == "relative" else "offset"
        data[f"draw_{name}"] = (("sample", "class"), d, {"units": unit, "long_name": (
            f"{what} applied to {name} ({kind}, width {w:g})")})
