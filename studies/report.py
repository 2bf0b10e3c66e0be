"""Write a reproduction: Markdown report, CSV tables, netCDF archives, figures.

Everything goes to a temporary directory beside the output first and is moved
into place at the end, so an error leaves nothing half-written.
"""

from __future__ import annotations

import concurrent.futures
import csv
import math
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from impedance import sweep, write_archive
from impedance.dataset import SHARED_VARIABLES, boundary_coordinate, make_dataset, toolkit_version
from impedance.sweeps import frequency_grid

from .atlas import figure_data, reproduction_figures
from .blas import single_threaded_blas
from . import figures as figure_modules      # each loaded on first use
from .maps import design_study
from .output import prepare_output, staged_output
from .paper import comparison_rows
from .render import Renderer
from .weakgrid import report_section

try:
    import resource
except ImportError:                                   # not on Windows
    resource = None

__all__ = ["write_reproduction", "boundaries_dataset"]

def _fmt(x, digits=2):
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def paper_sweep(rep):
    """The admittance of each delay class of the plant (and 0 us) and the calibrated grid's
    impedance, 1 Hz - 10 kHz (:func:`impedance.sweep`)."""
    inv = rep.plant["inverter"]
    classes = {"0us": inv.with_delay(0.0)}
    classes.update({f"{d * 1e6:g}us": inv.with_delay(d) for d in rep.plant["delays"]})
    return sweep(classes, rep.grids["calibrated"], frequency_grid(1.0, 10e3, 4000))


def write_paper_archives(rep, directory, sw=None) -> None:
    """Write ``boundaries.nc`` (:func:`boundaries_dataset`) and ``sweeps.nc`` (``sw``,
    default :func:`paper_sweep`) into ``directory``."""
    write_archive(boundaries_dataset(rep), Path(directory) / "boundaries.nc")
    write_archive(paper_sweep(rep) if sw is None else sw, Path(directory) / "sweeps.nc")


def boundaries_dataset(rep):
    """The critical counts of every problem and variant as a pvhosting Dataset."""
    variants = rep.variants()
    P, V = len(rep.problems), len(variants)
    count = np.full((P, 2, V), np.nan)
    freq = np.full((P, 2, V), np.nan)
    for k, v in enumerate(variants):
        for i, b in enumerate(rep.boundaries[v.key]):
            for j in range(min(2, len(b.counts))):
                count[i, j, k] = b.counts[j]
                freq[i, j, k] = b.frequencies[j]
    probs = rep.problems
    coords = {
        "problem": ("problem", np.arange(P), {"units": "1", "long_name": "problem index"}),
        "boundary": boundary_coordinate(2),
        "variant": ("variant", np.array([v.key for v in variants], dtype=object),
                    {"long_name": "grid case:method:delay model"}),
        "table": ("problem", np.array([p.table for p in probs], dtype=object),
                  {"long_name": "table of the paper"}),
        "case": ("problem", np.array([p.case for p in probs], dtype=object),
                 {"long_name": "case of the paper"}),
        "base": ("problem", np.array([p.base_spec for p in probs], dtype=object),
                 {"long_name": "original plant, DELAY:COUNT pairs"}),
        "added_Td": ("problem", np.array([p.added.Td for p in probs]),
                     {"units": "s", "long_name": "total delay of the added class"}),
        "grid_case": ("variant", np.array([v.grid_case for v in variants], dtype=object),
                      {"long_name": "grid used"}),
        "method": ("variant", np.array([v.method for v in variants], dtype=object),
                   {"long_name": "stability method"}),
        "delay_model": ("variant", np.array([v.delay for v in variants], dtype=object),
                        {"long_name": "delay model"}),
        "grid_L": ("variant", np.array([rep.grids[v.grid_case].L for v in variants]),
                   {"units": "H", "long_name": "grid inductance"}),
        "grid_R": ("variant", np.array([rep.grids[v.grid_case].R for v in variants]),
                   {"units": "Ohm", "long_name": "grid resistance"}),
        "LT": ("variant", np.array([rep.LT[v.grid_case] for v in variants]),
               {"units": "H", "long_name": "transformer leakage per inverter"}),
    }
    paper = np.array([[p.paper_lower, p.paper_upper] for p in probs])
    data = {
        "critical_count": (("problem", "boundary", "variant"), count,
                           SHARED_VARIABLES["critical_count"]),
        "crossing_frequency": (("problem", "boundary", "variant"), freq,
                               SHARED_VARIABLES["crossing_frequency"]),
        "paper_count": (("problem", "boundary"), paper,
                        {"units": "1", "long_name": "the paper's published boundary (input)"}),
    }
    inv = rep.plant["inverter"]
    attrs = {f"inverter_{k}": float(getattr(inv, k)) for k in
             ("L1", "L2", "Cf", "kp", "kr", "omega_i", "omega_0", "kd", "Vdc", "rating")}
    c = rep.calibration
    attrs.update({"calibrated_grid_L": c.grid.L, "calibrated_grid_R": c.grid.R,
                  "calibration_rms_error": c.rms_error,
                  "calibration_fitted_on": "; ".join(c.problems),
                  "calibration_with_R_grid_L": rep.calibration_R.grid.L,
                  "calibration_with_R_grid_R": rep.calibration_R.grid.R,
                  "calibration_with_R_rms_error": rep.calibration_R.rms_error,
                  "plant_source": rep.plant["source"], "sampling_frequency": rep.plant["f_s"]})
    return make_dataset("critical_counts", data, coords, attrs,
                        title="critical counts of Tables II-IV of Liu, Zhou, Molinas, recomputed")


def _delay_limit_lines(rep):
    pub = rep.published_delay_limit
    lines = ["| method | delay model | Td limit [us] | frequency [Hz] | paper [us] | difference [us] |",
             "|---|---|---|---|---|---|"]
    for key, d in rep.delay_limits.items():
        lines.append(f"| {d.method} | {d.delay} | {d.Td * 1e6:.2f} | {d.frequency:.0f} | "
                     f"{pub * 1e6:.1f} | {(d.Td - pub) * 1e6:+.2f} |")
    return lines


def _grid_lines(rep):
    tv, cal, calR = rep.grids["table_v"], rep.calibration, rep.calibration_R
    U = rep.plant["network"]["split_U_low"]
    f0 = rep.plant["network"]["f_grid"]
    w0 = 2 * math.pi * f0
    ratio = cal.grid.L / tv.L
    S_sc_cal = U**2 / (w0 * cal.grid.L)
    S_sc_tv = U**2 / abs(complex(tv.R, w0 * tv.L))
    rating = rep.plant["inverter"].rating
    step_S, step_uk = rep.plant["network"]["step_S"], rep.plant["network"]["step_uk"]
    return [
        "| grid | L [uH] | R [mOhm] | LT [uH] | X at 50 Hz [mOhm] | short-circuit power at the bus [MVA] |",
        "|---|---|---|---|---|---|",
        f"| Table V, per-unit referral (`Grid.from_network`) | {tv.L * 1e6:.3f} | {tv.R * 1e3:.4f} | "
        f"{rep.LT['table_v'] * 1e6:.2f} | {w0 * tv.L * 1e3:.3f} | {S_sc_tv / 1e6:.1f} |",
        f"| calibrated on Table II (L only, used) | {cal.grid.L * 1e6:.3f} | 0 | 0 | "
        f"{w0 * cal.grid.L * 1e3:.3f} | {S_sc_cal / 1e6:.2f} |",
        f"| calibrated on Table II (L and R, reported) | {calR.grid.L * 1e6:.3f} | "
        f"{calR.grid.R * 1e3:.5f} | 0 | {w0 * calR.grid.L * 1e3:.3f} | — |",
        "",
        f"Calibration: rms error {cal.rms_error:.2f} inverters over the six Table II boundaries with "
        f"Td > 0 (residuals {', '.join(f'{r:+.2f}' for r in cal.residuals)}). Fitting a resistance too "
        f"gives R = {calR.grid.R * 1e6:.2f} uOhm (R/X at 50 Hz = {calR.grid.R / (w0 * calR.grid.L):.1e}) "
        f"and rms {calR.rms_error:.2f}: within the rounding of the printed integers, so the data does "
        "not support a resistance and R = 0 is used.",
        "",
        f"What it means: the calibrated inductance is {ratio:.2f} times what Table V gives by a "
        f"straightforward referral. On the 270 V bus it is a short-circuit power of "
        f"{S_sc_cal / 1e6:.2f} MVA, i.e. {S_sc_cal / rating:.1f} times one inverter's rating "
        f"(per unit on a 500 kW, 270 V base: {w0 * cal.grid.L / (U**2 / rating):.3f}). It equals the "
        f"step-up transformer's {step_uk:.3f} p.u. on a {step_S * tv.L / cal.grid.L / 1e3:.0f} kVA "
        f"base instead of {step_S / 1e3:.0f} kVA — consistent with the paper having referred the "
        "transformer with a rating one decade lower (our reading; the paper does not say).",
        "The Table V grid also carries a line resistance; the upper boundaries are sensitive to it "
        "(see the Table V columns below).",
    ]


def _table_lines(rep, table):
    variants = rep.variants()
    head = ["case", "base", "added [us]", "bound", "paper"]
    for v in variants:
        head.append(f"{v.method}/{v.delay} ({v.grid_case})")
    head += ["f [Hz]", "diff (ref)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    ref = variants[0].key
    for row in _rows(rep):
        if row["table"] != table:
            continue
        cells = [row["case"], row["base"] or "—", f"{row['added_us']:g}", row["boundary"],
                 f"{row['paper']:g}"]
        cells += [_fmt(row[v.key]) for v in variants]
        cells += [_fmt(row[ref + ":Hz"], 1), _fmt(row[ref + ":diff"])]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _rows(rep):
    return comparison_rows(rep)


def _summary(rep):
    ref = rep.variants()[0].key
    rows = [r for r in _rows(rep) if r["added_us"] > 0]
    lines = []
    for name, sel in (("Table II (fitted)", lambda r: r["table"] == "II"),
                      ("Tables III and IV (predicted)", lambda r: r["table"] != "II")):
        d = np.array([r[ref + ":diff"] for r in rows if sel(r)])
        ok = np.sum(np.abs(d) <= 1)
        lines.append(f"- {name}: {ok} of {d.size} boundaries within one inverter of the paper; "
                     f"max |difference| {np.nanmax(np.abs(d)):.2f}, mean {np.nanmean(d):+.2f}.")
    misses = [r for r in rows if not abs(r[ref + ":diff"]) <= 1]
    for r in misses:
        lines.append(f"  - not reproduced within one inverter: Table {r['table']} case {r['case']}, "
                     f"base {r['base'] or 'empty'}, added {r['added_us']:g} us, {r['boundary']}: "
                     f"paper {r['paper']:g}, ours {_fmt(r[ref])}.")
    keys = [v.key for v in rep.variants()]
    for other in keys[1:]:
        if other.startswith("table_v"):
            continue
        d = np.array([r[other] - r[ref] for r in _rows(rep) if r["added_us"] > 0])
        lines.append(f"- {other} vs {ref}: max |difference| {np.nanmax(np.abs(d)):.4f} inverters.")
    return lines


def _zero_lines(rep):
    z = rep.zero_delay
    return [
        f"The paper prints an unstable band 520 < 2N < 566 at Td = 0. With Td = 0 the capacitor-"
        f"current damping is a pure resistance and the loop is passive above the PR band; we find "
        f"no critical count at all (up to 5000 inverters) for any of {len(z['grid_L'])} grid "
        f"inductances from {z['grid_L'][0] * 1e6:.1f} uH to {z['grid_L'][-1] * 1e3:.0f} mH "
        f"(boundaries found: {int(np.sum(z['boundaries_found']))}), and the middle of the "
        f"paper's band (N = {z['mid_band_count']:g}) is stable on every one of them "
        f"({int(np.sum(z['mid_band_stable']))} of {len(z['grid_L'])}; closest approach of L to -1 "
        f"at least {np.min(z['mid_band_closest']):.3f}). The Pade approximants equal 1 at Td = 0, so "
        "no delay model changes this. This row is not reproduced; its cause in the paper is unknown "
        "to us.",
    ]


def _sampled_lines(rep):
    """How far the continuous models are from the exact sampled-data reference."""
    ref = "calibrated:sampled:exact"
    if ref not in rep.boundaries:
        return []
    rows = [r for r in _rows(rep) if r["added_us"] > 0 and not math.isnan(r[ref])]
    lines = ["## The exact sampled-data reference", "",
             "The controller is digital: sampling, computation and the zero-order hold are "
             "represented exactly by the one-period transition matrix, without the "
             "e^(-s Td) model of eqs. 2-4. Differences from it, in inverters:", "",
             "| model | boundary | max abs diff | mean diff | largest at |", "|---|---|---|---|---|"]
    for key in ("calibrated:nyquist:exact", "calibrated:poles:pade2"):
        if key not in rep.boundaries:
            continue
        for which in ("lower", "upper"):
            sel = [r for r in rows if r["boundary"] == which]
            d = np.array([r[key] - r[ref] for r in sel])
            k = int(np.nanargmax(np.abs(d)))
            lines.append(f"| {key} | {which} | {np.nanmax(np.abs(d)):.2f} | {np.nanmean(d):+.2f} | "
                         f"Table {sel[k]['table']} {sel[k]['case']}, base {sel[k]['base'] or 'empty'}, "
                         f"add {sel[k]['added_us']:g} us |")
    dpaper = np.array([r[ref] - r["paper"] for r in rows])
    ok = int(np.sum(np.abs(dpaper) <= 1))
    lim = rep.delay_limits.get("sampled:exact")
    lines += ["", f"Against the paper the sampled reference (on the grid calibrated with the "
              f"continuous model) is within one inverter for {ok} of {dpaper.size} boundaries "
              f"(max |difference| {np.nanmax(np.abs(dpaper)):.2f}). The paper's tables follow the "
              "continuous e^(-s Td) model; the exact digital loop moves the lower boundaries "
              "(crossings at 150-330 Hz) by up to the amount above, because the sampled capacitor-"
              "current damping and the hold are not a pure delay at those phase-sensitive crossings."]
    if lim is not None:
        lines.append(f"Delay limit (eq. 11) by the sampled model: {lim.Td * 1e6:.2f} us at "
                     f"{lim.frequency:.0f} Hz.")
    cs = rep.extras.get("calibration_sampled")
    if cs is not None:
        lines += ["", f"Could the paper's tables come from the exact digital loop with some other "
                  f"grid? Calibrating the inductance on Table II with the sampled model gives "
                  f"L = {cs.grid.L * 1e6:.3f} uH with an rms error of {cs.rms_error:.2f} inverters "
                  f"(residuals {', '.join(f'{r:+.2f}' for r in cs.residuals)}), against "
                  f"{rep.calibration.rms_error:.2f} for the continuous model (order: 67.5, 75, 82.5 us, "
                  "lower then upper). The sampled boundaries change with Td in other proportions "
                  "than the paper's, which no single inductance undoes: the published numbers are "
                  "those of the continuous e^(-s Td) model."]
    return lines + [""]


def _cpu_seconds():
    """CPU time of this process and of its finished (waited-for) children [s]."""
    if resource is None:
        return time.process_time()
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


VALIDATION_FIELDS = ("label", "bound", "offset", "count", "boundary", "sampled_stable",
                     "nyquist_stable", "rate_predicted", "rate_map", "rate_simulated",
                     "frequency", "frequency_map", "duration")


def _write_validation_csv(rep, path):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(VALIDATION_FIELDS)
        for r in rep.validation:
            w.writerow([getattr(r, k) for k in VALIDATION_FIELDS])


def _validation_lines(rep):
    v = rep.validation
    if not v:
        return []
    diff = np.array([r.map_difference for r in v])
    agree = sum(r.map_agrees for r in v)
    lines = ["## Time-domain validation (Section V)", "",
             f"{len(v)} simulations of {v[0].duration:g} s, one inverter inside and one outside "
             "each sampled boundary, and 8 % inside and outside each upper boundary; each starts "
             "with a 1 A disturbance on one inverter's grid-side current. The simulator shares no "
             "code with the sampled verdict: it integrates the circuit equations of the LCL "
             "filters and the grid exactly between sampling instants (matrix exponentials of the "
             "circuit built from Kirchhoff's laws), and runs the digital controller as its own "
             "difference equations (PR by the pre-warped bilinear transform, capacitor-current "
             "damping, a queue of past commands for the computation delay, zero-order hold).", "",
             f"- The dominant eigenvalue of the simulator's own one-period map gives the same "
             f"rate ln|z|/Ts as the sampled verdict in {agree} of {len(v)} runs (max difference "
             f"{diff.max():.1e} 1/s; accepted: 1e-7 relative + 1e-6 1/s). A 3 % error in kd "
             "inside the verdict's model changes these rates by 0.1-1 1/s and fails this check."]
    for bound, offset in (("lower", "±1"), ("upper", "±1"), ("upper", "±8%")):
        sel = [r for r in v if r.bound == bound and r.offset == offset]
        if not sel:
            continue
        ok = sum(r.rate_error <= 0.05 for r in sel)
        sign = sum(r.simulated_stable == r.sampled_stable for r in sel)
        rates = np.array([abs(r.rate_predicted) for r in sel])
        fit = (f"rate fitted to the simulated envelope (second half of the run) within 5 % of "
               f"ln|z|/Ts in {ok} of {len(sel)} runs")
        if bound == "upper" and offset == "±1":
            # why the fit cannot test these runs comes before its count
            fit = (f"one inverter changes the dominant rate by only about 1e-3 1/s here "
                   f"(an e-folding time of the order of 10^3 s, beyond any practical "
                   f"simulation) and a second slow mode dominates a {v[0].duration:g} s fit, so "
                   f"the ±8 % runs below carry the fitted time-domain evidence and the eigenvalue "
                   f"check above the exact one; for the record, the fit is within 5 % in {ok} "
                   f"of {len(sel)} runs")
        lines.append(f"- {bound} boundaries, {offset}: {fit}; "
                     f"growth/decay as predicted in {sign} of {len(sel)}; "
                     f"|rate| from {rates.min():.2g} to {rates.max():.2g} 1/s.")
    ny = sum(r.nyquist_stable == r.sampled_stable for r in v if r.offset == "±1")
    n1 = sum(r.offset == "±1" for r in v)
    lines += [
        "", f"The continuous Nyquist verdict (exact delay) agrees with the sampled one in {ny} of {n1} "
        "of the ±1 populations: next to a boundary the two models differ (see above).", "",
        "Every run is listed in `validation.csv` (see Files).", ""]
    return lines


def _gfm_figures(res, figdir, renderer):
    """Submit the grid-forming section's figures; return ``(name, alt, caption)`` of each."""
    gfmfigures = figure_modules.gfm          # loaded here: a report without figures needs none
    letters = ", ".join(f"{v} {'PLL' if k == 'pll' else k}"
                        for k, v in gfmfigures.BINDING_LETTERS.items())
    bws = ", ".join(f"{b:g}" for b in res.bandwidths)
    designs = " and ".join(res.designs)
    figs = [("gfm_hosting.png", gfmfigures.plot_hosting_map, "Grid-forming section: hosting map",
             f"Hosting capacity of grid-following inverters (PLL {bws} Hz) against the number "
             f"of grid-forming units (columns) and Ssc (rows); the letter names the binding "
             f"limit ({letters})."),
            ("gfm_power_loop.png", gfmfigures.plot_power_loop,
             "Grid-forming section: power-loop damping",
             f"One grid-forming unit alone on grids of {res.stiff_ssc[0] / 1e6:.3g}-"
             f"{res.stiff_ssc[-1] / 1e6:.3g} MVA: damping ratio of its power-loop pole pair "
             f"(Pade-6 poles) against Ssc, {designs}; below zero it is unstable.")]
    for name, function, _, _ in figs:
        renderer.submit(name, function, res=res, path=figdir / name)
    return [(name, alt, caption) for name, _, alt, caption in figs]


def _gfm_lines(rep, drawn) -> list[str]:
    """The report's grid-forming section from ``rep.extras["gfm"]`` (a short
    :func:`studies.gfm.gfm_study`) and its figures ``drawn`` (name, alt, caption)."""
    res = rep.extras.get("gfm")
    head = ["## Grid-forming units beside the grid-following plant", ""]
    if res is None:
        return head + ["Not part of this (quick) reproduction: `pvhosting reproduce` has a short "
                       "grid-forming section, `pvhosting gfm` the whole study.", ""]
    bws = ", ".join(f"{b:g}" for b in res.bandwidths)
    sscs = ", ".join(f"{x / 1e6:.3g}" for x in res.ssc)
    lines = head + [
        f"Beyond the paper: the inverter with an SRF-PLL of {bws} Hz (damping 0.707, measuring "
        f"its own terminal) beside grid-forming units of the same hardware ({res.control} "
        f"control, default design), each at rated power ({res.rating / 1e3:g} kW, unity power "
        f"factor), on purely inductive grids of {sscs} MVA at 270 V; counts of the "
        f"grid-following class searched up to {res.n_max:g} ({res.binding.size} cases, "
        f"{res.seconds:.1f} s of CPU). A short section: `pvhosting gfm` computes the whole "
        "study (more PLL bandwidths, grids, grid-forming counts and designs, the eigenloci and "
        "the time domain of a rescued plant).", ""]
    first, last = res.hosting[:, 0, :], res.hosting[:, -1, :]
    for b, bw in enumerate(res.bandwidths):
        lines.append(f"With the {bw:g} Hz PLL, {res.counts[-1]} grid-forming units change the "
                     f"hosting capacity from " + ", ".join(str(h) for h in first[b]) + " to "
                     + ", ".join(str(h) for h in last[b]) + f" inverters on {sscs} MVA "
                     f"(M = {res.counts[0]} and M = {res.counts[-1]} below).")
    lines += [""] + res.describe() + [""]
    for name, alt, caption in drawn:
        lines += [f"![{alt}](figures/{name})", "", f"*{caption}*", ""]
    return lines


_ARCHIVE_TEXT = {
    "hosting.nc": "the hosting-capacity chart's data: lower and upper critical counts of one "
                  "class on the calibrated grid against its delay Td [s] (netCDF-4).",
    "design_td_ssc.nc": "the design study's hosting map against Td [s] and Ssc [VA] "
                        "(criteria.hosting_map, netCDF-4).",
    "design_kd.nc": "the design study's map against kd (every class), Ssc [VA] and the "
                    "paper's delays (netCDF-4).",
    "gfm.nc": "the grid-forming section: hosting counts, binding limits, power-flow limits and "
              "smallest grid-forming counts against PLL bandwidth, grid-forming count and Ssc "
              "[VA], and the power-loop pair of one unit against Ssc (netCDF-4; the same "
              "Dataset as `pvhosting gfm` writes).",
}


def write_reproduction(rep, out, figures: bool = True, progress=None, overwrite: bool = False,
                       jobs: int | None = None) -> Path:
    """Write report, tables, archives (and figures) of ``rep`` into ``out``.

    ``jobs``: processes drawing the figures (default :func:`studies.render.default_jobs`,
    the cores available; 1 draws them serially in this process). The figure stage's
    wall time and CPU time (this process and its workers) go into ``rep.timings``
    as ``figures`` and ``figures_cpu`` [s].

    Returns
    -------
    Path
        The report file.
    """
    try:
        out = prepare_output(out, overwrite)
        return _write_reproduction(rep, out, figures, progress, overwrite, jobs)
    except BaseException:
        rep.settle(discard=True)              # never leave the other process behind
        raise


def _write_other_archives(rep, directory):
    """The archives beyond the paper's two: the design study's and the grid-forming
    section's."""
    for name, ds in rep.extras.get("archives", {}).items():
        write_archive(ds, directory / name)
    if "gfm" in rep.extras:
        write_archive(rep.extras["gfm"].to_dataset(), directory / "gfm.nc")


def _write_reproduction(rep, out, figures, progress, overwrite, jobs) -> Path:
    with single_threaded_blas(), staged_output(out, "reproduce", overwrite) as tmp:
        (tmp / "archives").mkdir()
        rows = _rows(rep)
        with open(tmp / "tables.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        # without figures, in the second process where there is one (this one then never
        # loads xarray); the figures draw from the sweep
        beside = None if figures else rep.beside(write_paper_archives, rep, tmp / "archives")
        if progress:
            progress("writing archives" + (" (in the second process)" if beside else ""))
        sw = None
        if beside is None:
            sw = paper_sweep(rep)
            write_paper_archives(rep, tmp / "archives", sw)
        fig_lines, gfm_figures = [], []
        if figures:
            t0, c0 = time.perf_counter(), _cpu_seconds()
            data = rep.prepared("figure_data") or figure_data(   # computed ahead, or here
                rep.plant["inverter"], rep.grids["calibrated"], rep.problems)
            with Renderer(jobs) as renderer:
                fig_lines = reproduction_figures(rep, sw, tmp, progress=progress,
                                                 renderer=renderer, data=data)
                design, archives = design_study(rep.plant["inverter"], rep.grids["calibrated"],
                                                tmp / "figures", renderer=renderer,
                                                maps=data.get("design"))
                if "gfm" in rep.extras:
                    gfm_figures = _gfm_figures(rep.extras["gfm"], tmp / "figures", renderer)
                # the other archives while the workers draw; their time is not the figures'
                t1, c1 = time.perf_counter(), _cpu_seconds()
                rep.extras.setdefault("archives", {}).update(archives)
                _write_other_archives(rep, tmp / "archives")
                t_arch, c_arch = time.perf_counter() - t1, _cpu_seconds() - c1
                if progress and renderer.jobs > 1:
                    progress(f"figures: waiting for {renderer.jobs} drawing processes")
            rep.timings["figures"] = time.perf_counter() - t0 - t_arch
            rep.timings["figures_cpu"] = _cpu_seconds() - c0 - c_arch
            fig_lines += design
        else:
            _write_other_archives(rep, tmp / "archives")
        if beside is not None:
            try:
                beside.result()
            except BaseException:             # the other process done with tmp before it goes
                concurrent.futures.wait([beside])
                raise
        rep = rep.settle()                    # the validation runs, if another process ran them
        if rep.validation:
            _write_validation_csv(rep, tmp / "validation.csv")
        lines = [
            "# pvhosting: reproduction of Liu, Zhou, Molinas",
            "",
            "*Impact of Digital Time Delay on the Stable Grid Hosting Capacity of Large-scale "
            "Centralized Photovoltaic Plant* — eq. 11 and Tables II-IV, recomputed.",
            "",
            f"pvhosting {toolkit_version()}, {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, "
            f"plant {rep.plant['source']}. Reference method: impedance-ratio Nyquist with the exact "
            "delay e^(-s Td); cross-checks: Nyquist with Pade-2 (eq. 5), closed-loop poles with "
            "Pade-2, and the exact sampled-data model (f_s = "
            f"{rep.plant['f_s'] / 1e3:g} kHz, delay lambda*Ts with Td = (lambda + 0.5) Ts).",
            "",
            "## Summary",
            "",
            *_summary(rep),
            "",
            "## Delay limit of one inverter (eq. 11)",
            "",
            *_delay_limit_lines(rep),
            "",
            "## The grid",
            "",
            *_grid_lines(rep),
            "",
        ]
        lines += ["## Tables II-IV", "",
                  "Counts of the added class where stability changes (the paper prints "
                  "'N < lower, N > upper'); 'diff (ref)' is the reference minus the paper. "
                  "A dash (—) means no value: that method found no such boundary up to 2000 "
                  "inverters, or cannot judge the row (the sampled model cannot represent a "
                  "delay below half a sampling period, e.g. Td = 0), or the base plant is "
                  "empty (column 'base'). This holds for the three tables below.", ""]
        for table in ("II", "III", "IV"):
            lines += [f"### Table {table}", "", *_table_lines(rep, table), ""]
        lines += ["## Table II at Td = 0", "", *_zero_lines(rep), ""]
        lines += _sampled_lines(rep)
        lines += _validation_lines(rep)
        if "weakgrid" in rep.extras:                      # beyond the paper
            lines += report_section(rep.extras["weakgrid"], rep.plant["inverter"],
                                    rep.grids["calibrated"])
        lines += fig_lines
        lines += _gfm_lines(rep, gfm_figures)
        lines += ["## Files", "",
                  "- `tables.csv`: every boundary, every variant, crossing frequencies and differences.",
                  "- `archives/boundaries.nc`: the same as a netCDF-4 Dataset (problem x boundary x variant) "
                  "with the paper's values, the grids and the calibration in its attributes.",
                  "- `archives/sweeps.nc`: Norton admittances of the delay classes and the calibrated "
                  "grid impedance, 1 Hz - 10 kHz (complex values as `_real`/`_imag` pairs).",
                  *(["- `validation.csv`: one row per time-domain run: problem (`label`), "
                     "boundary (`bound`, `boundary`), `offset` and `count` simulated, the sampled "
                     "and Nyquist verdicts, `rate_predicted` (ln|z|/Ts of the sampled verdict), "
                     "`rate_map` (the same from the independent simulator's map), "
                     "`rate_simulated` (fitted to the simulated envelope) [1/s], the frequencies "
                     "of the dominant modes [Hz] and the simulated `duration` [s]."]
                    if rep.validation else []),
                  *[f"- `archives/{n}`: " + _ARCHIVE_TEXT.get(n, "a pvhosting netCDF-4 Dataset.")
                    for n in list(rep.extras.get("archives", {}))
                    + (["gfm.nc"] if "gfm" in rep.extras else [])],
                  "",
                  "Timings [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in rep.timings.items()), ""]
        (tmp / "report.md").write_text("\n".join(lines))
    return out / "report.md"
