"""Reproduce the paper: eq. 11, Tables II-IV, with figures, report and archives.

``run_reproduction`` computes everything and returns a :class:`Reproduction`
(no files); :func:`studies.report.write_reproduction` turns it into a report, CSV
tables, PNG figures and netCDF archives. ``pvhosting reproduce`` does both.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import math
import pickle
import time
from dataclasses import dataclass, field

import numpy as np

from criteria import Boundaries, critical_counts, delay_limit, is_stable
from impedance import Grid, load_plant
from impedance.errors import PVHostingError

from .atlas import figure_data
from .blas import single_threaded_blas
from .render import default_jobs, process_context
from .calibration import Calibration, calibrate_grid
from .gfm import DESIGNS, gfm_study
from .problems import paper_problems
from .simulate import validation_study
from .weakgrid import DELAYS, weakgrid_study

__all__ = ["Variant", "Reproduction", "run_reproduction", "VARIANTS", "GFM_SECTION",
           "comparison_rows", "zero_delay_evidence"]


@dataclass(frozen=True)
class Variant:
    """One way of computing the boundaries: a grid case, a method and a delay model."""
    grid_case: str          #: "calibrated" or "table_v"
    method: str
    delay: str

    @property
    def key(self) -> str:
        return f"{self.grid_case}:{self.method}:{self.delay}"


#: The reproduction's short grid-forming section (:func:`studies.gfm.gfm_study` on a small
#: grid, about 1 s of CPU with its figures; ``pvhosting gfm`` computes the whole study): the
#: fast PLL, a weak, a middling and a stiff grid, no and five grid-forming units (and the
#: smallest count for five grid-following inverters), grid-following counts up to 20, and
#: the stiff-grid sweep of the default droop and of a steep one that loses its damping
GFM_SECTION = dict(ssc=(6e6, 15e6, 60e6), bandwidths=(100.0,), counts=(0, 5), n_max=20.0,
                   designs=(DESIGNS[0], DESIGNS[2]),
                   stiff_ssc=(1.5e6, 4e6, 10e6, 25e6, 60e6, 150e6, 400e6), example=False)

#: The reproduction's weak-grid section (:func:`studies.weakgrid.weakgrid_study`; ``pvhosting
#: weakgrid`` computes the whole study): six grids, a slow and a middling PLL, the paper's
#: three delays; the quick reproduction's at the middle delay only.
WEAKGRID_SECTION = dict(ssc=tuple(np.geomspace(2e6, 60e6, 6).tolist()), bandwidths=(5.0, 50.0),
                        delays=DELAYS, examples=False)
WEAKGRID_QUICK = dict(WEAKGRID_SECTION, delays=(DELAYS[1],))

#: The variants computed by the reproduction, the reference first.
VARIANTS = (
    Variant("calibrated", "nyquist", "exact"),
    Variant("calibrated", "nyquist", "pade2"),
    Variant("calibrated", "poles", "pade2"),
    Variant("calibrated", "sampled", "exact"),
    Variant("table_v", "nyquist", "exact"),
)


@dataclass(frozen=True)
class Reproduction:
    """Everything the reproduction computed.

    Attributes
    ----------
    plant : dict
        From :func:`impedance.load_plant`.
    published_delay_limit : float
        Eq. 11 [s].
    delay_limits : dict
        ``"method:delay" -> criteria.boundaries.DelayLimit``.
    grids : dict
        ``"table_v"`` (Grid.from_network) and ``"calibrated"``.
    LT : dict
        Transformer leakage used with each grid [H].
    calibration, calibration_R : Calibration
        Inductance only (used), and inductance plus resistance (reported).
    problems : list of Problem
    boundaries : dict
        ``variant key -> list of criteria.Boundaries`` (one per problem).
    zero_delay : dict
        Evidence on Table II's Td = 0 row.
    validation : list of studies.simulate.ValidationRow
        Simulations next to each sampled boundary (when the sampled variant ran).
    timings : dict
        Seconds per stage.
    extras : dict
        Beyond the paper: ``"weakgrid"`` (:class:`studies.weakgrid.WeakGridResult`),
        ``"gfm"`` (:class:`studies.gfm.GFMResult`, :data:`GFM_SECTION`; absent when not
        asked for), ``"calibration_sampled"``, and the design study's ``"archives"``.
    """
    plant: dict
    published_delay_limit: float
    delay_limits: dict
    grids: dict
    LT: dict
    calibration: Calibration
    calibration_R: Calibration
    problems: list
    boundaries: dict
    zero_delay: dict
    timings: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)
    validation: list = field(default_factory=list)
    pending: dict = field(default_factory=dict, repr=False)

    def beside(self, function, *args):
        """``function(*args)`` submitted to the second process that ``defer`` kept (a
        :class:`concurrent.futures.Future`; collect it before :meth:`settle`), or None
        when there is none. An argument that is this reproduction goes without its
        pending work (which cannot travel). Its result must be plain data (it is unpickled
        in the pool's thread: see :func:`_pickled`)."""
        pool = self.pending.get("pool")
        if pool is None:
            return None
        return pool.submit(function, *(dataclasses.replace(self, pending={}) if a is self else a
                                       for a in args))

    def prepared(self, name: str):
        """What the second process prepared (``run_reproduction(prepare="figures")``:
        ``"figure_data"``, :func:`studies.atlas.figure_data`), or None; once."""
        todo = self.pending.pop(name, None)
        return None if todo is None else _unpickled(todo)

    def settle(self, discard: bool = False) -> "Reproduction":
        """The reproduction complete: wait for what a second process still computes
        (:func:`run_reproduction` with ``defer=True``: the validation runs), return a
        copy with it in place and shut that process down; with ``discard``, drop it
        without waiting (after an error). ``self`` when nothing is pending."""
        if not self.pending:
            return self
        pool, todo = self.pending.pop("pool", None), self.pending.pop("validation", None)
        try:
            if todo is None or discard:
                return dataclasses.replace(self, pending={})
            rows, seconds = _unpickled(todo)
            self.timings["validation"] = seconds
            return dataclasses.replace(self, validation=rows, pending={})
        finally:
            self.pending.clear()
            if pool is not None:
                pool.shutdown(wait=not discard, cancel_futures=True)

    def inverter_for(self, grid_case: str, inv):
        return inv.replace(LT=self.LT[grid_case])

    def variants(self):
        return [v for v in VARIANTS if v.key in self.boundaries]


def _pickled(function, *args, **kwargs):
    """``function(*args, **kwargs)`` pickled, in the second process: the caller unpickles
    it in its own thread (:func:`_unpickled`). Unpickled by the pool's result thread, a
    result holding a Dataset imports xarray there, and when the main thread is importing
    xarray at the same moment (to write the archives) Python's import locks raise
    ``_DeadlockError``."""
    return pickle.dumps(function(*args, **kwargs), protocol=pickle.HIGHEST_PROTOCOL)


def _unpickled(future):
    """The result of a future of :func:`_pickled`, waited for and unpickled here."""
    return pickle.loads(future.result())


def _progress(progress, text):
    if progress is not None:
        progress(text)


def _problems_for(problems, LT):
    """The problems with every class's LT set (the transformer of Table V, or none)."""
    def fix(inv):
        return inv.replace(LT=LT)
    return [dataclasses.replace(p, base=tuple((fix(i), n) for i, n in p.base), added=fix(p.added))
            for p in problems]


def _boundaries_or_note(problem, grid, v, opts):
    """Critical counts, or an empty result saying why the method cannot judge the problem
    (the sampled model cannot represent a delay below half a sample, e.g. Td = 0)."""
    if v.method == "sampled":
        Ts = opts["Ts"]
        if min([problem.added.Td] + [inv.Td for inv, _ in problem.base]) < Ts / 2:
            return Boundaries(counts=(), frequencies=(), stable_at_start=True, candidates=(),
                              method=v.method, delay=v.delay, n_max=2000.0,
                              note=f"a delay below Ts/2 = {Ts / 2 * 1e6:g} us cannot be represented "
                                   "by the sampled model")
    return critical_counts(problem.base, problem.added, grid, method=v.method, delay=v.delay,
                           n_max=2000, **opts)


def zero_delay_evidence(inverter, paper_lower, paper_upper):
    """Why Table II's Td = 0 row cannot be reproduced: no grid inductance from
    0.1 uH to 10 mH gives any boundary at Td = 0, and the middle of the paper's
    unstable band is stable for every one of them."""
    inv0 = inverter.with_delay(0.0)
    Ls = np.geomspace(1e-7, 1e-2, 26)
    found = [len(critical_counts([], inv0, Grid(L=L), n_max=5000)) for L in Ls]
    mid = 0.5 * (paper_lower + paper_upper)
    verdicts = [is_stable([(inv0, mid)], Grid(L=L)) for L in Ls]
    return {"grid_L": Ls, "boundaries_found": np.array(found),
            "mid_band_count": mid, "mid_band_stable": np.array([v.stable for v in verdicts]),
            "mid_band_closest": np.array([v.closest_approach for v in verdicts])}


def run_reproduction(plant_path=None, variants=VARIANTS, progress=None,
                     grid_forming: bool = True, weak_grid=None, jobs: int | None = None,
                     defer: bool = False, prepare: str | None = None) -> Reproduction:
    """Compute the paper's study.

    Parameters
    ----------
    plant_path : str or Path, optional
        Plant file (default the paper's, ``data/paper.toml``).
    variants : sequence of Variant
        Which boundaries to compute (default all of :data:`VARIANTS`).
    progress : callable, optional
        Called with one line of text per stage.
    grid_forming : bool, default True
        Also compute the short grid-forming section (:data:`GFM_SECTION`; the quick
        reproduction leaves it out).
    weak_grid : dict, optional
        Arguments of the weak-grid section (default :data:`WEAKGRID_SECTION`; the quick
        reproduction's :data:`WEAKGRID_QUICK`).
    jobs : int, optional
        Processes that may compute at once (default :func:`studies.render.default_jobs`):
        with two or more, the sections beyond the paper (weak grid, grid-forming), which
        need none of its results, are computed in a second process beside the paper's
        stages (the same functions and arguments, so the same results).
    defer : bool, default False
        With a second process, leave the validation runs to it and return before they
        end: the caller draws the figures meanwhile and calls
        :meth:`Reproduction.settle` before it reads ``validation``.
    prepare : {None, "archives", "figures"}
        With ``defer`` and a second process, what it prepares there for
        :func:`studies.report.write_reproduction` while the paper's stages run:
        ``"archives"`` loads xarray and netCDF4 (without figures the archives are then
        written there, and this process never loads them); ``"figures"`` computes the
        figures' data that need none of the boundaries and no Dataset
        (:func:`studies.atlas.figure_data` without ``datasets``, once the grid is
        calibrated; :meth:`Reproduction.prepared` returns it).
    """
    if prepare not in (None, "archives", "figures"):
        raise PVHostingError(f"prepare must be None, 'archives' or 'figures', got {prepare!r}")
    jobs = default_jobs() if jobs is None else jobs
    with single_threaded_blas():
        return _run_reproduction(plant_path, variants, progress, grid_forming,
                                 WEAKGRID_SECTION if weak_grid is None else weak_grid, jobs,
                                 defer, prepare if defer else None)


#: Methods whose boundaries the second process computes, where there is one: the pole
#: variant needs only the calibrated grid, and fills that process's time before the
#: validation runs, which wait for the sampled boundaries computed here.
BESIDE_METHODS = ("poles",)


def _beside(jobs, inverter, variants, f_s, weak_grid, grid_forming, prepare):
    """What needs none of the paper's boundaries, submitted to a second process when
    ``jobs > 1`` (eq. 11's delay limits unless that process computes the boundaries of
    :data:`BESIDE_METHODS`, then the sections beyond the paper; the inverter without
    ``LT`` for the first, with it for the others; then, to ``prepare`` the archives,
    their modules' import): ``(pool, {name: future})``, or ``(None, {})``."""
    if jobs < 2:
        return None, {}
    context = process_context()
    if context.get_start_method() == "fork" and \
            any(v.method in ("sampled", "poles") for v in variants):
        # both processes use it (eq. 11 and the poles there, the checks of each class
        # alone and the sampled model here): loaded once, before the fork, not in each
        import scipy.linalg  # noqa: F401 (loaded, not used, here)
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=1, mp_context=context)
    plain, with_lt = inverter
    todo = {}
    if not any(v.method in BESIDE_METHODS for v in variants):
        # eq. 11 there too, unless that process computes boundaries: the paper's stages
        # then finish first here, and this process would wait for that one's
        todo["delay_limits"] = pool.submit(_pickled, _delay_limits, plain, variants, f_s)
    todo["weakgrid"] = pool.submit(_pickled, weakgrid_study, with_lt, **weak_grid)
    if grid_forming:
        todo["gfm"] = pool.submit(_pickled, gfm_study, with_lt, **GFM_SECTION)
    if prepare == "archives":
        pool.submit(_load_archive_modules)
    return pool, todo


def _load_archive_modules():
    """Import what writing the archives needs (in the second process, ahead of them)."""
    import netCDF4  # noqa: F401 (loaded, not used, here)
    import xarray  # noqa: F401


def _delay_limits(inverter, variants, f_s):
    """Eq. 11 by the methods the variants use (Nyquist always), and its seconds."""
    t = time.perf_counter()
    limits = {}
    for method, delay in (("nyquist", "exact"), ("nyquist", "pade2"), ("poles", "pade2"),
                          ("sampled", "exact")):
        if any(v.method == method for v in variants) or method == "nyquist":
            opts = {"Ts": 1 / f_s} if method == "sampled" else {}
            limits[f"{method}:{delay}"] = delay_limit(inverter, method=method, delay=delay, **opts)
    return limits, time.perf_counter() - t


def _timed_validation(*args, **kwargs):
    """:func:`studies.simulate.validation_study`'s rows and its seconds (in the process
    that runs it)."""
    t = time.perf_counter()
    rows, _ = validation_study(*args, **kwargs)
    return rows, time.perf_counter() - t


def _run_reproduction(plant_path, variants, progress, grid_forming, weak_grid,
                      jobs, defer, prepare) -> Reproduction:
    timings = {}
    plant = load_plant(plant_path)
    inverter = plant["inverter"]
    published = plant.get("published", {}).get("delay_limit", 85.5e-6)
    f_s = plant["f_s"]
    pool, ahead = _beside(jobs, (inverter, inverter.replace(LT=plant["LT"])), variants, f_s,
                          weak_grid, grid_forming, prepare)
    if ahead:
        _progress(progress, f"{_sections_text(ahead)}: computing in a second process")
    rep = None
    try:
        rep = _paper_stages(plant, inverter, published, f_s, variants, progress, grid_forming,
                            weak_grid, timings, ahead, pool, defer, prepare)
        return rep
    finally:
        if pool is not None and (rep is None or "pool" not in rep.pending):
            pool.shutdown(cancel_futures=True)


def _sections_text(ahead) -> str:
    """What the second process computes, for the progress lines: ``"delay limits, weak
    grid and grid-forming sections"``, ``"weak grid section"``, ..."""
    sections = [text for key, text in (("weakgrid", "weak grid"), ("gfm", "grid-forming"))
                if key in ahead]
    parts = ["delay limits"] if "delay_limits" in ahead else []
    if sections:
        parts.append(" and ".join(sections) + (" sections" if len(sections) > 1 else " section"))
    return ", ".join(parts)


def _variant_boundaries(problems, grid, v, opts):
    """The boundaries of ``problems`` by variant ``v``, and their seconds."""
    t = time.perf_counter()
    return [_boundaries_or_note(p, grid, v, opts) for p in problems], time.perf_counter() - t


def _paper_stages(plant, inverter, published, f_s, variants, progress, grid_forming,
                  weak_grid, timings, ahead, beside, defer, prepare) -> Reproduction:
    pool = beside if defer else None            # what the caller may leave to that process

    _progress(progress, "delay limit (eq. 11) by four methods"
              + (" (in the second process)" if "delay_limits" in ahead else ""))
    if "delay_limits" not in ahead:
        limits, timings["delay_limits"] = _delay_limits(inverter, variants, f_s)

    problems = paper_problems(inverter, path=None)
    table2 = [p for p in problems if p.table == "II" and p.added.Td > 0]
    t = time.perf_counter()
    _progress(progress, f"calibrating the grid inductance on Table II ({len(table2)} rows, Td > 0)")
    cal = calibrate_grid(table2)
    grids = {"calibrated": cal.grid, "table_v": plant["network_grid"]}
    LT = {"calibrated": 0.0, "table_v": plant["LT"]}
    there = {}
    for v in variants:
        if beside is not None and v.method in BESIDE_METHODS:
            there[v.key] = beside.submit(_pickled, _variant_boundaries,
                                         _problems_for(problems, LT[v.grid_case]),
                                         grids[v.grid_case], v, {})
    pending = {}
    if pool is not None and prepare == "figures":    # the second process draws nothing
        pending["figure_data"] = pool.submit(_pickled, figure_data, inverter, cal.grid,
                                               problems, datasets=False)
    cal_R = calibrate_grid(table2, fit_R=True, start=cal)
    extras = {}
    if any(v.method == "sampled" for v in variants):
        _progress(progress, "calibrating with the sampled-data model instead (does any grid "
                            "make the exact digital loop give Table II?)")
        extras["calibration_sampled"] = calibrate_grid(table2, method="sampled", Ts=1 / f_s)
    timings["calibration"] = time.perf_counter() - t

    boundaries = {}
    for v in variants:
        t = time.perf_counter()
        _progress(progress, f"boundaries of {len(problems)} problems: {v.grid_case} grid, "
                            f"{v.method}, delay {v.delay}"
                            + (" (in the second process)" if v.key in there else ""))
        if v.key in there:
            continue
        opts = {"Ts": 1 / f_s} if v.method == "sampled" else {}
        probs = _problems_for(problems, LT[v.grid_case])
        boundaries[v.key] = [_boundaries_or_note(p, grids[v.grid_case], v, opts) for p in probs]
        timings[v.key] = time.perf_counter() - t

    validation = []
    sampled_key = Variant("calibrated", "sampled", "exact").key
    if sampled_key in boundaries:
        _progress(progress, "time-domain validation: one inverter inside and outside each "
                            "sampled boundary" + (" (in the second process)" if pool else ""))
        # the Nyquist verdicts next to each boundary from the boundaries computed above
        nyq_key = Variant("calibrated", "nyquist", "exact").key
        nyq = boundaries.get(nyq_key) if _problems_for(problems, LT["calibrated"]) == problems \
            else None
        args = (problems, boundaries[sampled_key], grids["calibrated"], 1 / f_s)
        kw = dict(duration=2.0, nyquist_boundaries=nyq)
        if pool is not None:                     # left to the second process (defer)
            pending["validation"] = pool.submit(_pickled, _timed_validation, *args, **kw)
        else:
            validation, timings["validation"] = _timed_validation(*args, **kw)

    t = time.perf_counter()
    _progress(progress, "Table II, Td = 0: looking for any instability over grid inductances")
    zp = next(p for p in problems if p.table == "II" and p.added.Td == 0)
    zero = zero_delay_evidence(inverter, zp.paper_lower, zp.paper_upper)
    timings["zero_delay"] = time.perf_counter() - t

    t = time.perf_counter()
    for key, fut in there.items():
        boundaries[key], timings[key] = _unpickled(fut)
    boundaries = {v.key: boundaries[v.key] for v in variants}          # in their order
    if ahead:
        _progress(progress, f"{_sections_text(ahead)}: collecting them")
        for name, fut in ahead.items():
            if name == "delay_limits":
                limits, timings[name] = _unpickled(fut)
                continue
            extras[name] = _unpickled(fut)
            timings[name] = extras[name].seconds        # its CPU time in the other process
        timings["waiting"] = time.perf_counter() - t
    else:
        _progress(progress, "weak grid: a small PLL and power-flow study")
        extras["weakgrid"] = weakgrid_study(inverter.replace(LT=plant["LT"]), **weak_grid)
        timings["weakgrid"] = time.perf_counter() - t
        if grid_forming:
            t = time.perf_counter()
            _progress(progress, "grid-forming units: a small hosting map, smallest counts and "
                                "power loops")
            extras["gfm"] = gfm_study(inverter.replace(LT=plant["LT"]), **GFM_SECTION)
            timings["gfm"] = time.perf_counter() - t
    if pool is not None:                         # kept for what the caller leaves to it
        pending["pool"] = pool
    return Reproduction(plant=plant, published_delay_limit=published, delay_limits=limits,
                        grids=grids, LT=LT, calibration=cal, calibration_R=cal_R,
                        problems=problems, boundaries=boundaries, zero_delay=zero,
                        timings=timings, validation=validation, extras=extras, pending=pending)


def comparison_rows(rep: Reproduction):
    """One row per (problem, boundary): the paper's value, each variant's count,
    crossing frequency and difference from the paper."""
    rows = []
    for i, p in enumerate(rep.problems):
        for j, (which, paper) in enumerate((("lower", p.paper_lower), ("upper", p.paper_upper))):
            row = {"table": p.table, "case": p.case, "base": p.base_spec or "",
                   "added_us": p.added.Td * 1e6, "boundary": which, "paper": paper}
            for v in rep.variants():
                b = rep.boundaries[v.key][i]
                c = b.counts[j] if len(b.counts) > j else math.nan
                f = b.frequencies[j] if len(b.frequencies) > j else math.nan
                row[v.key] = c
                row[v.key + ":Hz"] = f
                row[v.key + ":diff"] = c - paper
            rows.append(row)
    return rows
