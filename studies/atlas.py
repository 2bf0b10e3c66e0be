"""Atlases: compute what the figures show (with ``criteria``), then draw them
(with the modules of :mod:`studies.figures`, which never compute). Used by
``pvhosting reproduce`` and by ``pvhosting atlas`` for a user's own plant.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from criteria import critical_counts, is_stable
from criteria.loci import class_port
from criteria.poles import alone_poles, match_poles, root_locus
from criteria.population import N_MAX_DEFAULT, check_grid
from impedance import Grid, Inverter, sweep
from impedance.dataset import SHARED_VARIABLES, boundary_coordinate, decimal_axis, make_dataset
from impedance.errors import PVHostingError
from impedance.sweeps import frequency_grid
from impedance.timedomain.sampled import simulate

from . import figures
from .maps import design_maps
from .populations import band_text
from .render import Renderer

__all__ = ["delay_locus_data", "locus_counts", "nyquist_entries", "boundary_loads",
           "atlas_responses", "hosting_data", "locus_problems", "figure_data",
           "reproduction_figures", "atlas_classes",
           "write_population_atlas", "common_band"]


def delay_locus_data(inverter, Td, delay="pade2"):
    """Poles of the inverter alone for each delay in ``Td`` [s] (Fig. 4), tracked."""
    rows = [np.sort_complex(alone_poles(inverter.with_delay(float(t)), delay)) for t in Td]
    width = max(r.size for r in rows)
    out = np.full((len(rows), width), np.nan + 0j)
    out[0, :rows[0].size] = rows[0]
    for i in range(1, len(rows)):
        r = rows[i]
        if r.size == width and np.all(np.isfinite(out[i - 1])):
            out[i] = match_poles(out[i - 1], r)
        else:
            out[i, :r.size] = r
    return out


def locus_counts(n_max=1000.0, points=400):
    """Counts for a root locus: dense near zero (poles move fast), then linear."""
    return np.unique(np.concatenate([np.geomspace(0.01, 20, points // 2),
                                     np.linspace(20, n_max, points // 2)]))


def nyquist_entries(base, added, grid, boundaries, delay="exact"):
    """Verdicts one inverter inside and outside each boundary, labelled."""
    entries = []
    for c in boundaries.counts[:2]:
        for n in sorted({max(math.floor(c), 1), math.ceil(c) if math.ceil(c) != c else c + 1}):
            v = is_stable(list(base) + [(added, float(n))], grid, delay=delay)
            entries.append((f"N = {n:g}", v))
    return entries


def _is_model(c) -> bool:
    return isinstance(c, (Inverter, Grid))


def common_band(classes, grid):
    """``(f_min, f_max)`` [Hz] shared by every scan among ``classes`` and ``grid``
    (the band of a band-limited verdict), or None when all are models."""
    bands = [c.band for c in list(classes) + [grid] if hasattr(c, "band")]
    if not bands:
        return None
    lo, hi = max(b[0] for b in bands), min(b[1] for b in bands)
    if lo >= hi:
        raise PVHostingError("the scans do not overlap: bands " + ", ".join(
            f"{a:.6g}..{b:.6g} Hz" for a, b in bands) + "; an atlas needs one common band")
    return float(lo), float(hi)


def atlas_responses(classes: dict, grid, delay: str = "exact", points: int = 4000):
    """What the Bode atlas draws, for model and scanned classes alike.

    All models on a Grid: :func:`impedance.sweep` on 1 Hz .. 10 kHz. With a scan
    (a class, or the grid): the same variables (``Y_pv`` per class, ``Z_grid``)
    on a log grid from ``min(1 Hz, f_min)`` to ``max(10 kHz, f_max)`` with the
    scans' own samples inside the common band added; a scan is given by its
    stated interpolation inside its band and NaN outside it (never extrapolated);
    a dq scan by its siso equivalent (frame-symmetric scans only).

    Returns
    -------
    (xarray.Dataset, (f_min, f_max) or None)
        The responses and the common band of the scans.
    """
    import xarray as xr

    band = common_band(classes.values(), grid)
    if band is None and all(_is_model(c) for c in list(classes.values()) + [grid]):
        return sweep(classes, grid, frequency_grid(1.0, 10e3, points)), None
    lo, hi = band if band is not None else (1.0, 10e3)
    f = frequency_grid(min(1.0, lo), max(10e3, hi), points)
    own = [c.frequency for c in list(classes.values()) + [grid] if hasattr(c, "band")]
    f = np.unique(np.concatenate([f] + [x[(x >= lo) & (x <= hi)] for x in own]))

    def siso(port, what):
        if port.frame == "siso":
            return port
        if not hasattr(port, "to_frame"):
            raise PVHostingError(f"{what} is a dq model: the atlas draws siso responses")
        try:
            return port.to_frame("siso")
        except ValueError as exc:
            raise PVHostingError(f"{what}: the atlas draws siso responses; {exc}") from None

    def response(port):
        out = np.full(f.size, np.nan + 0j)
        inside = np.ones(f.size, bool)
        if hasattr(port, "band"):
            a, b = port.band
            inside = (f >= a) & (f <= b)
        out[inside] = np.asarray(port.response(2j * np.pi * f[inside])).reshape(-1)
        return out

    labels = list(classes)
    Y = np.stack([response(siso(class_port(c, delay, f"class {k}"), f"class {k}"))
                  for k, c in classes.items()])
    Zg = response(siso(check_grid(grid, ports=True), "the grid"))
    Td = [float(getattr(c, "Td", np.nan)) for c in classes.values()]
    ds = xr.Dataset(
        {"Y_pv": (("inverter", "frequency"), Y, {"units": "S", "long_name": "admittance of one inverter"}),
         "Z_grid": (("frequency",), Zg, {"units": "Ohm", "long_name": "grid impedance"})},
        coords={"frequency": ("frequency", f, {"units": "Hz", "long_name": "frequency"}),
                "inverter": ("inverter", np.array(labels, dtype=object)),
                "Td": ("inverter", np.array(Td), {"units": "s", "long_name": "total digital delay"})},
        attrs={"band_min": band[0] if band else np.nan, "band_max": band[1] if band else np.nan})
    return ds, band


def boundary_loads(sweep_ds, label, base_counts, added_label, boundaries):
    """``Z_load = 1 / sum N_k Y_pv,k`` from a sweep at each boundary count."""
    loads = []
    Y = sweep_ds["Y_pv"]
    base_sum = sum((n * Y.sel(inverter=k).values for k, n in base_counts.items()),
                   np.zeros(sweep_ds.sizes["frequency"], dtype=complex))
    for c, f in zip(boundaries.counts, boundaries.frequencies):
        total = base_sum + c * Y.sel(inverter=added_label).values
        with np.errstate(invalid="ignore"):            # NaN outside a scan's band
            Z_load = 1.0 / total
        loads.append({"label": f"{label}, N = {c:.2f}", "Z_load": Z_load,
                      "frequency_cross": f if np.isfinite(f) else None})
    return loads


def hosting_data(inverter, grid, Td, n_max=N_MAX_DEFAULT):
    """First two critical counts against the delay (Table II as a curve), as a Dataset.

    ``critical_count`` (Td, boundary); ``hosting_power`` [W] is the rated power
    below the first boundary; where no boundary exists up to ``n_max`` it is
    that of ``n_max`` inverters and ``at_search_limit`` is 1: at least that,
    never a capacity."""
    counts = np.full((len(Td), 2), np.nan)
    freqs = np.full((len(Td), 2), np.nan)
    for i, t in enumerate(Td):
        b = critical_counts([], inverter.with_delay(float(t)), grid, n_max=n_max)
        k = min(2, len(b))
        counts[i, :k], freqs[i, :k] = b.counts[:k], b.frequencies[:k]
    lower = counts[:, 0]
    return make_dataset(
        "hosting_capacity",
        {"critical_count": (("Td", "boundary"), counts, SHARED_VARIABLES["critical_count"]),
         "crossing_frequency": (("Td", "boundary"), freqs, SHARED_VARIABLES["crossing_frequency"]),
         "hosting_power": (("Td",), np.floor(np.nan_to_num(lower, nan=n_max)) * inverter.rating,
                           dict(SHARED_VARIABLES["hosting_power"],
                                long_name="rated power of the largest stable plant below the "
                                          "first boundary",
                                comment="where at_search_limit is 1, the plant of n_max "
                                        "inverters: the capacity is at least that")),
         "at_search_limit": (("Td",), np.isnan(lower).astype(np.int8),
                             {"units": "1", "long_name": "no boundary up to the search limit n_max "
                              "(hosting_power is a lower bound)",
                              "flag_values": np.array([0, 1], dtype=np.int8),
                              "flag_meanings": "below_search_limit at_least_search_limit"})},
        {"Td": ("Td", np.asarray(Td, dtype=float), {"units": "s", "long_name": "total digital delay"}),
         "boundary": boundary_coordinate(2)},
        {"grid_L": grid.L, "grid_R": grid.R, "n_max": n_max, "method": "nyquist",
         "delay_model": "exact"},
        title="first and second critical counts of one inverter class against its delay")


def waveform_runs(problem, counts, grid, Ts, duration=2.0):
    """Simulations of ``problem`` with several counts of the added class, stacked:
    the added class's current deviation per run along ``class``."""
    import xarray as xr
    runs = []
    for n in counts:
        ds = simulate(list(problem.base) + [(problem.added, float(n))], grid, duration, Ts=Ts)
        k = ds.sizes["class"] - 1
        runs.append(ds[["i_s_deviation"]].isel({"class": [k]}))
    out = xr.concat(runs, dim="class", join="outer")
    out.attrs = dict(runs[0].attrs)
    return out


def _us(Td):
    return f"{Td * 1e6:g} µs"


def figure_label(problem):
    """A problem named for a figure title, in the figures' units (µs): e.g.
    ``"Table III I: base 8 × 67.5 µs, add 75 µs"``."""
    base = " + ".join(f"{n:g} × {_us(inv.Td)}" for inv, n in problem.base) or "empty"
    return f"Table {problem.table} {problem.case}: base {base}, add {_us(problem.added.Td)}"


#: The delays of the delay-locus figure (Fig. 4) [s] and of the hosting curve [s].
DELAY_LOCUS_TD = np.linspace(0.0, 100e-6, 201)
HOSTING_TD = decimal_axis(np.linspace(50e-6, 85e-6, 36))


def locus_problems(problems):
    """Indices of the problems whose root locus the reproduction draws: every Table II
    delay, and the first added delay of each case of Tables III and IV."""
    shown, out = set(), []
    for i, p in enumerate(problems):
        if p.added.Td == 0 or (p.table != "II" and (p.table, p.case) in shown):
            continue
        shown.add((p.table, p.case))
        out.append(i)
    return out


def figure_data(inverter, grid, problems, datasets: bool = True) -> dict:
    """What the reproduction's figures show that needs none of its boundaries: the delay
    locus (``"delay_locus"``), the root loci of :func:`locus_problems` (``"loci"``, by
    problem index), and with ``datasets`` the hosting curve (``"hosting"``,
    :func:`hosting_data`) and the design maps (``"design"``,
    :func:`studies.maps.design_maps`). Computed ahead, in another process, while the
    boundaries are (:func:`studies.paper.run_reproduction`): there without ``datasets``,
    whose Datasets would load xarray in that process too (0.4 s); :func:`reproduction_figures`
    and :func:`studies.maps.design_study` compute what is missing."""
    out = {"delay_locus": delay_locus_data(inverter, DELAY_LOCUS_TD),
           "loci": {i: root_locus(problems[i].base, problems[i].added, grid, locus_counts(),
                                  delay="pade2") for i in locus_problems(problems)}}
    if datasets:
        out.update(hosting=hosting_data(inverter, grid, HOSTING_TD),
                   design=design_maps(inverter, grid))
    return out


def reproduction_figures(rep, sweep_ds, out: Path, progress=None, renderer=None, data=None):
    """Draw the reproduction's figures into ``out/figures``; return report lines.

    The data of each figure is computed here, in order; each figure is drawn
    by ``renderer`` (:class:`studies.render.Renderer`; default: serially, in
    this process), in a worker process while the next figure's data is
    computed when it has several. The caller waits for the renderer. ``data``: what
    :func:`figure_data` computed ahead for ``rep`` (default: computed here)."""
    if renderer is None:
        with Renderer(1) as serial:
            return reproduction_figures(rep, sweep_ds, out, progress, serial, data)
    figdir = Path(out) / "figures"
    figdir.mkdir(exist_ok=True)
    inv = rep.plant["inverter"]
    grid = rep.grids["calibrated"]
    ref = rep.variants()[0].key
    lines = ["## Figures", ""]

    def draw(name, function, alt, caption, **data):
        """One figure: drawn by the renderer, shown in the report with a short alt
        text and its caption (said once)."""
        renderer.submit(name, function, path=figdir / name, **data)
        lines.extend([f"![{alt}](figures/{name})", "", f"*{caption}*", ""])

    if progress:
        progress("figures: delay locus (Fig. 4)")
    if data is None:
        data = figure_data(inv, grid, rep.problems)
    Td = DELAY_LOCUS_TD
    limit = rep.delay_limits.get("poles:pade2") or rep.delay_limits["nyquist:pade2"]
    draw("fig04_delay_locus.png", figures.loci.plot_delay_locus, "Fig. 4 analogue: delay locus",
         f"Fig. 4 analogue: roots of one inverter alone on a stiff bus "
         f"(Pade-2 delay) as Td grows from 0 to 100 µs, coloured by Td; left the whole picture, "
         f"right the pair that crosses the imaginary axis. It crosses at Td = "
         f"{limit.Td * 1e6:.2f} µs ({limit.frequency:.0f} Hz), the delay limit of eq. 11.",
         Td=Td, poles=data["delay_locus"], limit=limit,
         title="Fig. 4: one inverter alone as Td grows (Pade-2 poles)")

    if progress:
        progress("figures: root loci (Figs. 5-10)")
    for i in locus_problems(rep.problems):
        p = rep.problems[i]
        b = rep.boundaries[ref][i]
        loc = data["loci"][i]
        name = f"locus_{p.table}_{p.case}_{p.added.Td * 1e7:.0f}.png".replace("=", "")
        draw(name, figures.loci.plot_root_locus, f"Root locus, {figure_label(p)}",
             f"Root locus, {figure_label(p)}: closed-loop poles (Pade-2 delay) as the "
             f"added count N grows from 0.01 to 1000, coloured by N; right, the pair that crosses "
             f"the imaginary axis, with the critical counts of the reference method (Nyquist, "
             f"exact delay) circled where it crosses.",
             counts=loc.counts, poles=loc.poles, boundaries=b,
             title=f"Root locus, {figure_label(p)}")

    if progress:
        progress("figures: Bode and Nyquist atlases")
    table2 = [(i, p) for i, p in enumerate(rep.problems) if p.table == "II" and p.added.Td > 0]
    loads = []
    for i, p in table2:
        lbl = f"{p.added.Td * 1e6:g}us"
        loads += boundary_loads(sweep_ds, f"Td = {_us(p.added.Td)}", {}, lbl, rep.boundaries[ref][i])
    draw("bode_atlas.png", figures.bode.plot_bode_atlas, "Bode atlas of the delay classes",
         "Bode atlas: top two panels, magnitude and phase of one inverter's "
         "Norton admittance Y_pv for each delay class; bottom two, the calibrated grid impedance "
         "|Z_grid| against the plant impedance |1/(N Y_pv)| at each Table II boundary count, and "
         "their phase difference. Where the magnitudes meet (dotted lines) the difference is "
         "180°: a closed-loop pole pair sits on the imaginary axis there. Phases are kept in "
         "a 360° window; a curve that leaves it at one edge comes back at the other.",
         sweep_ds=sweep_ds, boundary_loads=loads,
         title="Bode atlas: Y_pv of each delay class; Z_grid against 1/(N Y_pv) at the Table II "
               "boundaries")
    for i, p in table2:
        entries = nyquist_entries(p.base, p.added, grid, rep.boundaries[ref][i])
        name = f"nyquist_II_{p.added.Td * 1e7:.0f}.png"
        draw(name, figures.nyquist.plot_nyquist_atlas,
             f"Nyquist atlas, Table II, Td = {p.added.Td * 1e6:g} µs",
             f"Nyquist atlas, Table II, Td = {p.added.Td * 1e6:g} µs: the minor-loop gain "
             f"L = Z_g · N Y_pv (grid impedance times the plant's admittance, N inverters) one "
             f"inverter inside and outside each boundary, on symmetric-log axes (linear within "
             f"±1); the small panels magnify the neighbourhood of −1 on linear axes. Z = E + P "
             f"is the number of closed-loop right-half-plane poles from E clockwise "
             f"encirclements of −1 and P open-loop right-half-plane poles.",
             entries=entries, title=f"Nyquist atlas, Table II, Td = {_us(p.added.Td)} (exact delay)")

    sampled_key = "calibrated:sampled:exact"
    if sampled_key in rep.boundaries:
        if progress:
            progress("figures: simulated waveforms (Figs. 11-16)")
        Ts = 1 / rep.plant["f_s"]
        done = set()
        for i, p in enumerate(rep.problems):
            b = rep.boundaries[sampled_key][i]
            if not b.counts or (p.table, p.case) in done:
                continue
            done.add((p.table, p.case))
            lower = b.counts[0]
            counts = sorted({max(1, math.floor(lower / 2)), math.ceil(2 * lower)})
            ds = waveform_runs(p, counts, grid, Ts, duration=2.0)
            name = f"waveforms_{p.table}_{p.case}_{p.added.Td * 1e7:.0f}.png".replace("=", "")
            draw(name, figures.waveforms.plot_waveforms, f"Simulated waveforms, {figure_label(p)}",
                 f"Sampled-data simulation (Figs. 11-16 analogue), {figure_label(p)}: "
                 f"deviation of one added inverter's grid-side current [A] from its periodic "
                 f"steady state over 2 s, for N = {counts[0]} (inside the stable range: it decays) "
                 f"and N = {counts[1]} (inside the unstable band: it grows; sampled boundary "
                 f"{lower:.2f}).",
                 ds=ds, variable="i_s_deviation",
                 title=f"Simulated grid-side current deviation, {figure_label(p)}: N = "
                       + " and ".join(str(c) for c in counts))

    if progress:
        progress("figures: hosting capacity against Td")
    Tds = HOSTING_TD
    hosting = data["hosting"] if "hosting" in data else hosting_data(inv, grid, Tds)
    rep.extras.setdefault("archives", {})["hosting.nc"] = hosting
    paper = [(p.added.Td, p.paper_lower, p.paper_upper) for _, p in table2]
    lower, upper = hosting["critical_count"].values.T
    found = hosting.Td.values[np.isfinite(lower)]
    first = float(found.min()) * 1e6 if found.size and found.min() > Tds[0] else None
    draw("hosting_chart.png", figures.hosting.plot_hosting_chart, "Hosting capacity against Td",
         "Hosting capacity on the calibrated grid: first and second "
         "critical counts of one inverter class against its delay Td (left axis in inverters, "
         "right axis in MW); the plant is unstable in the shaded band between them, and the "
         "triangles are the paper's Table II bounds."
         + (f" Below {first:g} µs no boundary exists up to the search limit of "
            f"{hosting.attrs['n_max']:g} inverters (a capacity of at least that)." if first else ""),
         Td=hosting.Td.values, lower=lower, upper=upper,
         rating=inv.rating, paper=paper,
         title=f"Stable counts against Td (calibrated grid, L = {grid.L * 1e6:.1f} µH)")
    return lines


def _name(c, names) -> str:
    """A class in a figure title: its delay (``75 µs``) or its scan file's name."""
    return names.get(id(c)) or (_us(c.Td) if hasattr(c, "Td") else "scan")


def atlas_classes(base, added, names=None) -> dict:
    """The classes of the Bode atlas by their legend labels: ``base0``, ``base1``, ...,
    ``added``, each followed by its scan file's name where ``names`` (``id()`` -> name,
    see :func:`studies.cli.inputs.classes_from_args`) has one."""
    names = names or {}
    keys = [f"base{i}" + (f": {names[id(c)]}" if id(c) in names else "")
            for i, (c, _) in enumerate(base)]
    classes = dict(zip(keys, [c for c, _ in base]))
    classes["added" + (f": {names[id(added)]}" if id(added) in names else "")] = added
    return classes


def write_population_atlas(base, added, grid, boundaries, directory, names=None,
                           n_max=N_MAX_DEFAULT, grid_name=None):
    """Draw the atlases of a population into ``directory``: the Bode atlas, the Nyquist
    atlas one inverter inside and outside each of ``boundaries`` (when there is one) and
    the root locus of the added class (models only).

    Classes and the grid may be scans (drawn within their common band, which the
    figures mark); ``names`` gives scanned classes their files' names, ``grid_name``
    the grid's scan file. Returns ``(file names written, notes on what was not drawn)``.
    """
    names = names or {}
    classes = atlas_classes(base, added, names)
    keys, added_key = list(classes)[:-1], list(classes)[-1]
    band = common_band(classes.values(), grid)
    models = band is None and all(_is_model(c) for c in list(classes.values()) + [grid])
    label = (f"base {' + '.join(f'{n:g} × {_name(c, names)}' for c, n in base) or 'empty'}, "
             f"add {_name(added, names)}" + (f", grid scan {grid_name}" if grid_name else ""))
    band_note = f" ({band_text(band)})" if band else ""
    directory = Path(directory)
    written = ["bode_atlas.png"]
    sw, _ = atlas_responses(classes, grid)
    loads = boundary_loads(sw, f"add {_name(added, names)}",
                           {k: n for k, (_, n) in zip(keys, base)}, added_key, boundaries)
    close = figures.style.close
    close(figures.bode.plot_bode_atlas(sw, loads, title=f"Bode atlas: {label}{band_note}",
                                       path=directory / "bode_atlas.png", band=band))
    if len(boundaries):
        kind = "band-limited Nyquist atlas" if band else "Nyquist atlas"
        close(figures.nyquist.plot_nyquist_atlas(nyquist_entries(base, added, grid, boundaries),
                                                 title=f"{kind[0].upper()}{kind[1:]}: {label}{band_note}",
                                                 path=directory / "nyquist_atlas.png"))
        written.append("nyquist_atlas.png")
    if models:
        loc = root_locus(base, added, grid, locus_counts(n_max), delay="pade2")
        close(figures.loci.plot_root_locus(loc.counts, loc.poles, boundaries,
                                           title=f"Root locus: {label}",
                                           path=directory / "root_locus.png"))
        written.append("root_locus.png")
    notes = []
    if not len(boundaries):
        notes.append("no boundary below n_max: no Nyquist atlas")
    if not models:
        notes.append("no root locus: a scan has no poles")
    return written, notes
