"""The work of each ``pvhosting`` sub-command: ``COMMANDS[name](args)``.

Each command checks its options and its outputs before anything is computed, then
calls the studies and prints what it found. A command that needs a study module
beyond the light ones imported here (impedance, criteria) imports it when it runs,
in its first line, so that one command never pays for another's imports.
"""

from __future__ import annotations

import json
import math
import re
import sys
import time
from contextlib import nullcontext
from importlib import resources
from pathlib import Path

import numpy as np

import impedance
from criteria import critical_counts, hosting_map, stable_counts
from criteria.alone import alone_verdict
from criteria.margins import margins
from impedance import Scan, write_archive, write_scan
from impedance.errors import PVHostingError
from impedance.sweeps import frequency_grid
from impedance.timedomain.sampled import simulate

from ..output import atomic_file, check_output_file, prepare_output, staged_output
from ..populations import band_text, describe_class, format_population, parse_class, \
    parse_population
from ..quantities import in_range, parse_quantity
from ..render import own_process_gc, use_agg
from .inputs import classes_from_args, feeders_for, parse_axis, parse_feeders, \
    parse_scan_class, parse_spread, plant_file, plant_from_args, positive_quantities, \
    read_scan_file, search_limit
from .status import UNDECIDED_STATUS, UsageError

__all__ = ["COMMANDS", "strict_json"]

#: Largest map in one run [problems: axes x (samples + 1)].
MAX_CELLS = 4_000_000
#: A map of at least this many problems reports its progress on stderr.
PROGRESS_AFTER = 5_000


def strict_json(obj, notes: list, path: str = ""):
    """``obj`` with every NaN/inf float replaced by None (JSON null); for each,
    a line "PATH: null (was nan)" is appended to ``notes`` unless a note on
    PATH is there already."""
    if isinstance(obj, dict):
        return {k: strict_json(v, notes, f"{path}.{k}" if path else str(k)) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json(v, notes, path) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        if not any(n.startswith(path + ":") for n in notes):
            notes.append(f"{path}: null where the value is not a finite number ({obj!r})")
        return None
    return obj


# --------------------------------------------------------------------------- sweep
def _frequencies(args):
    """``--f-min`` and ``--f-max`` [Hz] (``--f-max`` None stays None)."""
    args.f_min = parse_quantity(args.f_min, "frequency", "--f-min", "frequency")
    if args.f_max is not None:
        args.f_max = parse_quantity(args.f_max, "frequency", "--f-max", "frequency")


def run_sweep(args):
    in_range("--points", args.points, "points")
    _frequencies(args)
    if not args.f_min < args.f_max:
        raise UsageError(f"--f-min ({args.f_min:g} Hz) must be below --f-max ({args.f_max:g} Hz)")
    check_output_file(args.output, args.overwrite, "--output")
    _, inverter, grid = plant_from_args(args)
    delays = [d.strip() for d in args.delays.split(",") if d.strip()]
    if not delays:
        raise UsageError("--delays is empty; write e.g. 67.5us,75us")
    invs = {d: parse_class(d, inverter, count_required=False, option="--delays") for d in delays}
    f = frequency_grid(args.f_min, args.f_max, args.points)
    ds = impedance.sweep(invs, grid, f, delay=args.delay)
    write_archive(ds, args.output, overwrite=args.overwrite)
    print(f"wrote {args.output}: {len(invs)} inverter classes x {f.size} frequencies "
          f"({args.f_min:g}-{args.f_max:g} Hz), delay model {args.delay}")
    return 0


# --------------------------------------------------------------------------- boundaries
def _unstable_alone(b):
    """Classes unstable on their own (criteria.boundaries.AloneInstability), as JSON dicts."""
    return [{"role": a.role, "Td_s": a.Td, "count": a.count, "frequency_Hz": a.frequency,
             "criterion": a.criterion, "text": a.describe()} for a in b.unstable_alone]


def run_boundaries(args):
    args.n_max = search_limit(args.n_max)
    if (args.add is None) == (args.add_scan is None):
        raise UsageError("give the added class as --add DELAY or --add-scan FILE (one of them)")
    if args.margin is not None and not (math.isfinite(args.margin) and args.margin > 0):
        raise UsageError(f"--margin must be a positive modulus margin, got {args.margin!r}")
    feeders = parse_feeders(args.feeder)
    plant, inverter, grid = plant_from_args(args)
    base, added, grid, _ = classes_from_args(args, inverter, grid)
    scanned = args.add_scan is not None or bool(args.base_scan) or args.grid_scan is not None
    opts = {"Ts": 1.0 / plant["f_s"]} if args.method == "sampled" else {}
    if feeders:
        if scanned:
            raise UsageError("--feeder applies to model classes by delay; it cannot be "
                             "combined with --add-scan, --base-scan or --grid-scan")
        opts["feeders"] = feeders_for(feeders, [inv for inv, _ in base] + [added])
    r = stable_counts(base, added, grid, method=args.method, delay=args.delay, n_max=args.n_max,
                      margin=args.margin, **opts)
    b = r.boundaries
    alone = _unstable_alone(b)
    ranges = [list(x) for x in r.ranges]
    summary = r.headline("N")
    if scanned:
        return _print_scanned(args, base, added, grid, r, summary, alone)
    if args.json:
        notes = []
        if any(not math.isfinite(f) for f in b.frequencies):
            notes.append("crossing_frequencies_Hz: null where the crossing frequency is unknown")
        if math.isinf(b.unstable_above):
            notes.append("unstable_above: null, no class is unstable alone, so no count is "
                         "unstable by that alone")
        if alone:
            notes.append("unstable_alone: " + summary)
        doc = {"base": format_population(base), "added_Td_s": added.Td,
               "grid": {"L_H": grid.L, "R_Ohm": grid.R},
               "feeders": {f"{Td * 1e6:g}us": {"L_H": g.L, "R_Ohm": g.R}
                           for Td, g in feeders.items()},
               "method": b.method, "delay": b.delay, "n_max": b.n_max,
               "critical_counts": list(b.counts), "crossing_frequencies_Hz": list(b.frequencies),
               "stable_at_start": b.stable_at_start, "stable_ranges": ranges,
               "unstable_above": b.unstable_above, "unstable_alone": alone,
               "summary": summary}
        doc = strict_json(doc, notes)
        doc["notes"] = notes
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0
    feeder_text = "".join(f"; feeder {Td * 1e6:g} us: L = {g.L:.4g} H, R = {g.R:.4g} Ohm"
                          for Td, g in feeders.items())
    print(f"base: {format_population(base) or '(empty)'}; added: {added.Td * 1e6:g} us; "
          f"grid L = {grid.L:.4g} H, R = {grid.R:.4g} Ohm{feeder_text}; method {b.method}, "
          f"delay {b.delay}")
    print(summary)
    return 0


def _print_scanned(args, base, added, grid, r, summary, alone):
    """Output of ``boundaries`` when a class or the grid is a scan: exit status
    :data:`UNDECIDED_STATUS` when the data leave counts undecided."""
    b = r.boundaries
    base_text = "; ".join(f"{describe_class(c)} x {n:g}" for c, n in base) or "(empty)"
    grid_text = describe_class(grid) if not hasattr(grid, "L") else \
        f"L = {grid.L:.4g} H, R = {grid.R:.4g} Ohm"
    if args.json:
        notes = []
        if math.isinf(b.unstable_above):
            notes.append("unstable_above: null, no class is unstable alone")
        doc = {"base": base_text, "added": describe_class(added),
               "added_scan": args.add_scan, "base_scans": list(args.base_scan),
               "grid": grid_text, "grid_scan": args.grid_scan, "method": b.method,
               "delay": b.delay, "n_max": b.n_max, "margin": r.margin,
               "band_Hz": list(b.band) if b.band else None,
               "assumptions": list(b.assumptions), "note": b.note,
               "critical_counts": list(b.counts), "crossing_frequencies_Hz": list(b.frequencies),
               "stable_at_start": b.stable_at_start, "stable_ranges": [list(x) for x in r.ranges],
               "undecided_ranges": [list(x) for x in r.undecided],
               "undecided_intervals": [list(x) for x in b.undecided],
               "undecided_reasons": list(b.undecided_reasons), "within_band": b.within_band,
               "assumes_P0": b.assumes_P0,
               "unstable_above": b.unstable_above, "unstable_alone": alone, "summary": summary}
        doc = strict_json(doc, notes)
        doc["notes"] = notes
        print(json.dumps(doc, indent=2, allow_nan=False))
        return UNDECIDED_STATUS if r.undecided else 0
    print(f"base: {base_text}; added: {describe_class(added)}; grid {grid_text}; "
          f"method {b.method} (band-limited), delay {b.delay}")
    print(summary)
    if b.band:
        print(f"band: {b.band[0]:.6g}..{b.band[1]:.6g} Hz")
    for a in b.assumptions:
        print(f"assumes: {a}")
    if b.note:
        print(f"note: {b.note}")
    return UNDECIDED_STATUS if r.undecided else 0


# --------------------------------------------------------------------------- plant
def run_plant(args):
    if args.write:
        text = resources.files("impedance").joinpath("paper.toml").read_bytes()
        with atomic_file(args.write, args.overwrite, "--write") as tmp:
            tmp.write_bytes(text)
        print(f"wrote {args.write}: the paper's plant file; edit it and pass --plant "
              f"{args.write}")
        return 0
    p = plant_file(args.plant)
    inv = p["inverter"]
    print(f"plant {p['source']}")
    print(f"inverter: L1 = {inv.L1 * 1e6:g} uH, L2 = {inv.L2 * 1e6:g} uH, Cf = {inv.Cf * 1e6:g} "
          f"uF, kp = {inv.kp:g}, kr = {inv.kr:g}, kd = {inv.kd:g}, omega_0 = {inv.omega_0:.6g} "
          f"rad/s, omega_i = {inv.omega_i:.6g} rad/s, Vdc = {inv.Vdc:g} V, Td = "
          f"{inv.Td * 1e6:g} us, LT = {inv.LT * 1e6:g} uH, rating = {inv.rating / 1e3:g} kW")
    print(f"sampling f_s = {p['f_s'] / 1e3:g} kHz; rated phase voltage {p['u_pv_rms']:g} V rms; "
          f"delay classes: {', '.join(f'{d * 1e6:g}' for d in p['delays'])} us; "
          f"split-winding leakage {p['LT'] * 1e6:.4g} uH per inverter")
    print("grids (--grid NAME):")
    for name, g in p["grids"].items():
        mark = "  (default)" if name == p["grid_name"] else ""
        print(f"  {name:<12} L = {g.L * 1e6:.4g} uH, R = {g.R * 1e6:.4g} uOhm{mark}")
    return 0


# --------------------------------------------------------------------------- reproduce
def run_reproduce(args):
    from .. import paper, report
    own_process_gc()
    out = prepare_output(args.output, args.overwrite)   # checks before any computing
    start = time.perf_counter()

    def progress(text):
        print(f"[{time.perf_counter() - start:6.1f} s] {text}", file=sys.stderr, flush=True)

    variants = [v for v in paper.VARIANTS if v.method == "nyquist"] if args.quick \
        else paper.VARIANTS
    rep = paper.run_reproduction(args.plant, variants=variants, progress=progress,
                                 grid_forming=not args.quick,
                                 weak_grid=paper.WEAKGRID_QUICK if args.quick else None,
                                 jobs=args.jobs, defer=True,
                                 prepare="archives" if args.quick else "figures")
    path = report.write_reproduction(rep, out, figures=not args.quick, progress=progress,
                                     overwrite=args.overwrite, jobs=args.jobs)
    print(f"wrote {path} ({time.perf_counter() - start:.1f} s)")
    return 0


# --------------------------------------------------------------------------- atlas
def run_atlas(args):
    from .. import atlas
    args.n_max = search_limit(args.n_max)
    if (args.add is None) == (args.add_scan is None):
        raise UsageError("give the added class as --add DELAY or --add-scan FILE (one of them)")
    _, inverter, grid = plant_from_args(args)
    base, added, grid, names = classes_from_args(args, inverter, grid)
    # before any output: scans without a common band are refused
    band = atlas.common_band(atlas.atlas_classes(base, added, names).values(), grid)
    out = prepare_output(args.output, args.overwrite)
    b = critical_counts(base, added, grid, n_max=args.n_max)
    use_agg()
    with staged_output(out, "atlas", args.overwrite) as tmp:
        written, notes = atlas.write_population_atlas(
            base, added, grid, b, tmp, names, n_max=args.n_max,
            grid_name=Path(args.grid_scan).name if args.grid_scan else None)
    print(f"wrote {out}/: {', '.join(written)}" + (f" ({'; '.join(notes)})" if notes else "")
          + f"; boundaries {', '.join(f'{c:.2f}' for c in b.counts) or 'none'}"
          + (f"; {band_text(band)}, band-limited verdicts" if band else ""))
    if b.note:
        print(f"note: {b.note}")
    return UNDECIDED_STATUS if b.note.startswith("undecided") else 0


# --------------------------------------------------------------------------- simulate
def _rate(r: float) -> str:
    if not math.isfinite(r):
        return "has no measurable rate"
    return f"grows at {r:.4g} 1/s" if r > 0 else f"decays at {-r:.4g} 1/s"


def run_simulate(args):
    args.duration = parse_quantity(args.duration, "time", "--duration", "duration")
    args.disturbance = parse_quantity(args.disturbance, "current", "--disturbance",
                                      "disturbance")
    if args.bound is not None:
        args.bound = parse_quantity(args.bound, "current", "--bound", "bound")
    if args.fs is not None:
        args.fs = parse_quantity(args.fs, "frequency", "--fs", "f_s")
    check_output_file(args.output, args.overwrite, "--output")
    if args.plot:
        check_output_file(args.plot, args.overwrite, "--plot")
        if not args.plot.lower().endswith(".png"):
            raise PVHostingError(f"--plot {args.plot!r}: name a .png file")
    plant, inverter, grid = plant_from_args(args)
    Ts = 1.0 / (args.fs or plant["f_s"])
    pop = parse_population(args.population, inverter, "--population")
    if not pop:
        raise PVHostingError("--population is empty; write DELAY:COUNT;..., e.g. 75us:100")
    U = plant["u_pv_rms"]
    ds = simulate(pop, grid, args.duration, Ts=Ts, disturbance=args.disturbance,
                  bound=args.bound, voltage=U)
    with (atomic_file(args.plot, args.overwrite, "--plot") if args.plot else nullcontext()) as png:
        if png is not None:
            from ..figures import style, waveforms
            use_agg()
            style.close(waveforms.plot_waveforms(ds, title=f"deviation of i_s, population "
                                                 f"{args.population}", path=png,
                                                 variable="i_s_deviation"))
        write_archive(ds, args.output, overwrite=args.overwrite)
    a = ds.attrs
    verdict = a["status"].split(",")[0]         # "stable" or "unstable"
    if a.get("stopped_at_bound"):
        verdict += f" (stopped when |i_s| exceeded {a['bound']:.4g} A)"
    print(verdict)
    print(f"the deviation of i_s {_rate(a['growth_rate_estimate'])} (simulated); the dominant "
          f"eigenvalue predicts it {_rate(a['growth_rate_predicted'])} at "
          f"{a['frequency_predicted']:.1f} Hz; wrote {args.output}"
          + (f" and {args.plot}" if args.plot else ""))
    return 0


# --------------------------------------------------------------------------- map
def _map_progress(total):
    """``progress(done, total)`` printing a line on stderr, for maps of at least
    :data:`PROGRESS_AFTER` problems (None for smaller ones)."""
    if total < PROGRESS_AFTER:
        return None
    t0 = time.perf_counter()

    def show(done, total):
        el = time.perf_counter() - t0
        eta = el / done * (total - done) if done else float("nan")
        print(f"\rmap: {done}/{total} problems, {el:.0f} s, about {eta:.0f} s left",
              end="" if done < total else "\n", file=sys.stderr, flush=True)
    return show


def run_map(args):
    from .. import maps
    axes = {}
    for spec in args.axis:
        name, values = parse_axis(spec)
        if name in axes:
            raise PVHostingError(f"--axis {name} given twice")
        axes[name] = values
    if len(axes) > 2:
        raise PVHostingError(f"at most two --axis (a map has two dimensions), got {len(axes)}")
    if args.samples is not None and not 1 <= args.samples <= 100_000:
        raise PVHostingError(f"--samples must be a whole number of draws in [1, 100000], "
                             f"got {args.samples}")
    spread = dict(parse_spread(s) for s in args.spread)
    if spread and args.samples is None:
        raise PVHostingError("--spread needs --samples N")
    rating = None if args.rating is None else \
        parse_quantity(args.rating, "power", "--rating", "rating")
    args.n_max = search_limit(args.n_max)
    if args.scheduler is not None and args.scheduler != "processes" \
            and not re.match(r"^(tcp|tls|inproc|ucx)://\S+$", args.scheduler):
        raise PVHostingError(f"--scheduler must be 'processes' or an address like "
                             f"tcp://host:8786, got {args.scheduler!r}")
    cells = int(np.prod([v.size for v in axes.values()])) * (1 + (args.samples or 0))
    if cells > MAX_CELLS:
        raise PVHostingError(f"the map has {cells} problems (axes x (samples + 1)); at most "
                             f"{MAX_CELLS} in one run")
    out = prepare_output(args.output, args.overwrite)
    _, inverter, grid = plant_from_args(args)
    base = parse_population(args.base, inverter, "--base") if args.base else []
    added = parse_class(args.add, inverter, count_required=False, option="--add") if args.add \
        else inverter
    t0 = time.perf_counter()
    ds = hosting_map(inverter, grid, axes, base=base, added=added, n_max=args.n_max,
                     rating=rating, scheduler=args.scheduler, samples=args.samples,
                     spread=spread or None, seed=args.seed if args.samples else None,
                     progress=_map_progress(cells))
    elapsed = time.perf_counter() - t0
    use_agg()
    with staged_output(out, "map", args.overwrite) as tmp:
        write_archive(ds, tmp / "map.nc")
        written = ["map.nc"] + maps.map_figures(ds, list(axes), inverter, grid, base, added, tmp)
    print(f"wrote {out}/: {', '.join(written)}; {cells} problems in {elapsed:.2f} s; "
          + maps.capacity_summary(ds))
    return 0


# --------------------------------------------------------------------------- margins
def run_margins(args):
    _, inverter, grid = plant_from_args(args)
    population = parse_population(args.base, inverter, "--base") if args.base else []
    if args.add:
        population.append(parse_class(args.add, inverter, option="--add"))
    population += [parse_scan_class(t, "--scan") for t in args.scan]
    if not population:
        raise PVHostingError("no class given: use --base, --add or --scan")
    if args.grid_scan:
        grid = read_scan_file(args.grid_scan, "impedance", "--grid-scan")
    m = margins(population, grid)
    doc = m.to_dict()
    if args.json:
        notes = list(doc["notes"])
        doc = strict_json(doc, notes)
        doc["notes"] = notes
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0 if m.decided else UNDECIDED_STATUS
    band = f"{m.band[0]:.4g}..{m.band[1]:.4g} Hz" + (" (scan band)" if m.band_limited else "")
    print(f"frame {m.frame}, band {band}")
    if not m.decided:
        print(f"undecided: {m.undecided_reasons[0]}")
    spread = f" +- {m.modulus_uncertainty:.2g} (the data's spread)" if m.modulus_uncertainty else ""
    print(f"modulus margin {m.modulus_margin:.4g}{spread} at {m.modulus_frequency:.4g} Hz"
          + ("" if m.decided else " (undecided)"))
    print(f"gain margin    {m.gain_margin:.4g} at {m.gain_frequency:.4g} Hz")
    print(f"phase margin   {m.phase_margin:.4g} deg at {m.phase_frequency:.4g} Hz")
    for p in m.passivity:
        bands = ", ".join(f"{a:.4g}..{b:.4g}" for a, b in p.bands) or "none"
        print(f"{p.name}: passivity index min {p.minimum:.3g} at {p.minimum_frequency:.4g} Hz; "
              f"not passive on {bands} Hz")
    for n in m.notes:
        print(f"note: {n}")
    return 0 if m.decided else UNDECIDED_STATUS


# --------------------------------------------------------------------------- scan
def run_scan(args):
    from ..scan import time_domain_scan
    if not str(args.output).endswith((".csv", ".nc")):
        raise PVHostingError(f"--output {args.output!r} must end in .csv or .nc")
    in_range("--points", args.points, "points")
    if args.points > 100_000:
        raise PVHostingError(f"--points must be at most 100000 for a scan, got {args.points}")
    _frequencies(args)
    plant, inverter, _ = plant_from_args(args)
    Ts = 1.0 / plant["f_s"]
    f_max = args.f_max
    if f_max is None:
        f_max = 0.999 * 0.5 / Ts if args.source == "simulation" else 20e3
    if not args.f_min < f_max:
        raise PVHostingError(f"--f-min ({args.f_min:g} Hz) must be below --f-max ({f_max:g} Hz)")
    if args.source == "simulation":
        if args.frame != "siso":
            raise PVHostingError("--frame dq needs --source model (the simulator scans the "
                                 "siso frame)")
        if f_max >= 0.5 / Ts:
            raise PVHostingError(f"--f-max must be below f_s/2 = {0.5 / Ts:g} Hz for a "
                                 f"simulation scan, got {f_max:g}")
    check_output_file(args.output, args.overwrite, "--output")
    inv = parse_class(args.add, inverter, count_required=False, option="--add")
    f = frequency_grid(args.f_min, f_max, args.points)
    if args.source == "simulation":
        def progress(done, total):
            print(f"pvhosting scan: simulated {done} of {total} frequencies "
                  f"({100 * done / total:.0f} %)", file=sys.stderr, flush=True)
        scan = time_domain_scan(inv, f, Ts, progress=progress)
    else:
        alone = alone_verdict(inv)                  # the RHP poles of Y_pv alone, eq. 7
        P = alone.rhp_zeros * (2 if args.frame == "dq" else 1)
        if not alone.stable:
            mode = alone.unstable_mode
            where = f" (a mode near {abs(mode.imag) / (2 * np.pi):.4g} Hz grows)" \
                if np.isfinite(mode) else ""
            print(f"pvhosting scan: note: the {inv.Td * 1e6:g} us class is unstable alone on a "
                  f"stiff bus{where}; the file records open_loop_rhp_poles = {P}",
                  file=sys.stderr)
        scan = Scan.from_model(inv, f, frame=args.frame, open_loop_rhp_poles=P)
    write_scan(scan, args.output, overwrite=args.overwrite)
    print(f"wrote {args.output}: {args.source} scan of the {inv.Td * 1e6:g} us inverter, "
          f"{args.frame}, {f.size} frequencies {args.f_min:g}-{f_max:g} Hz")
    return 0


# --------------------------------------------------------------------------- weakgrid
def run_weakgrid(args):
    from .. import weakgrid
    ssc = positive_quantities(args.ssc, "apparent power", "--ssc", "short_circuit_power",
                              weakgrid.SSC)
    bws = positive_quantities(args.bandwidths, "frequency", "--bandwidths", "frequency",
                              weakgrid.BANDWIDTHS)
    tds = positive_quantities(args.delays, "time", "--delays", "delay", weakgrid.DELAYS)
    out = prepare_output(args.output, args.overwrite)
    plant, inverter, _ = plant_from_args(args)
    if args.LT is None:
        inverter = inverter.replace(LT=plant["LT"])
    res = weakgrid.weakgrid_study(inverter, ssc=ssc, bandwidths=bws, delays=tds,
                                  examples=not args.no_examples)
    with staged_output(out, "weakgrid", args.overwrite) as tmp:
        names = weakgrid.write_study(res, Path(tmp))
    binds = {k: int(np.sum(res.binding == k))
             for k in ("pll", "harmonic", "power flow", "search limit")}
    print(f"wrote {out}/: {', '.join(names)}; {res.binding.size} cases, binding limit: "
          + ", ".join(f"{k} {v}" for k, v in binds.items()) + f" ({res.seconds:.1f} s)")
    return 0


# --------------------------------------------------------------------------- gfm
def _counts(text: str, option: str) -> list[int]:
    """``"0,2,5"`` -> whole numbers in 0-1000 (``option`` names the flag in errors)."""
    out = []
    for part in text.split(","):
        part = part.strip()
        if not re.fullmatch(r"\d+", part) or int(part) > 1000:
            raise PVHostingError(f"{option} takes whole numbers 0-1000, comma-separated, "
                                 f"got {text!r}")
        out.append(int(part))
    return sorted(set(out))


def run_gfm(args):
    from .. import gfm
    ssc = positive_quantities(args.ssc, "apparent power", "--ssc", "short_circuit_power",
                              gfm.SSC)
    bws = positive_quantities(args.bandwidths, "frequency", "--bandwidths", "frequency",
                              gfm.BANDWIDTHS)
    counts = _counts(args.counts, "--counts")
    if not 1 <= args.plant_count <= 1000:
        raise PVHostingError(f"--plant-count must be a whole number 1-1000, got "
                             f"{args.plant_count}")
    out = prepare_output(args.output, args.overwrite)
    plant, inverter, _ = plant_from_args(args)
    if args.LT is None:
        inverter = inverter.replace(LT=plant["LT"])
    start = time.perf_counter()

    def progress(text):
        print(f"[{time.perf_counter() - start:6.1f} s] {text}", file=sys.stderr, flush=True)

    res = gfm.gfm_study(inverter, ssc=ssc, bandwidths=bws, counts=counts, control=args.control,
                        plant_count=args.plant_count, example=not args.no_example,
                        progress=progress)
    with staged_output(out, "gfm", args.overwrite) as tmp:
        names = gfm.write_study(res, Path(tmp))
    binds = {k: int(np.sum(res.binding == k)) for k in gfm.BINDINGS}
    print(f"wrote {out}/: {', '.join(names)}; {res.binding.size} cases, binding limit: "
          + ", ".join(f"{k} {v}" for k, v in binds.items()) + f" ({res.seconds:.1f} s)")
    return 0


#: The sub-commands by name (:mod:`studies.cli.parser` defines their options).
COMMANDS = {"sweep": run_sweep, "boundaries": run_boundaries, "plant": run_plant,
            "reproduce": run_reproduce, "atlas": run_atlas, "simulate": run_simulate,
            "map": run_map, "margins": run_margins, "scan": run_scan, "weakgrid": run_weakgrid,
            "gfm": run_gfm}
