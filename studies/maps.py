"""Hosting-capacity maps against one or two parameters: their figures and summary
(``pvhosting map``), and the report's design study.

Computes with :func:`criteria.hosting_map`, draws with :mod:`studies.figures.maps`.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from criteria import hosting_map
from criteria.hosting import short_circuit_power
from impedance.dataset import decimal_axis

from . import figures
from .populations import count_text, format_population
from .problems import paper_problems
from .render import Renderer

__all__ = ["paper_points", "capacity_summary", "map_figures", "DESIGN_AXES", "design_maps",
           "design_study"]


def paper_points(inverter, grid, x, y, voltage=270.0, f_grid=50.0):
    """The paper's Table II cases (delay, calibrated grid) on axes ``x``, ``y`` [SI]."""
    have = {"Ssc": short_circuit_power(grid, voltage, f_grid), "L": grid.L, "R": grid.R,
            "kd": inverter.kd}
    out = []
    for p in paper_problems(inverter, include_zero_delay=False):
        if p.table != "II":
            continue
        v = dict(have, Td=p.added.Td)
        if x in v and y in v:
            out.append((v[x], v[y], f"{p.added.Td * 1e6:g} us"))
    return out


def capacity_summary(ds) -> str:
    """``"hosting capacity 19-700 inverters (up to 350 MW)"``; where cells reach the
    search limit, their value is stated as a lower bound, never as a capacity."""
    h = ds["hosting_count"]
    lo, hi, mw = int(h.min()), int(h.max()), float(ds["hosting_power"].max()) / 1e6
    n_max = float(ds.attrs["n_max"])
    at = int(ds["at_search_limit"].sum()) if "at_search_limit" in ds else 0
    if not at:
        return f"hosting capacity {lo}-{hi} inverters (up to {mw:g} MW)"
    return (f"hosting capacity {lo} inverters to {count_text(hi, n_max)} ({at} of {h.size} "
            f"cells have no boundary up to n_max = {n_max:g}: at least {mw:g} MW there)")


def map_figures(ds, names, inverter, grid, base, added, directory) -> list[str]:
    """Draw the figures of the map ``ds`` (axes ``names``) of the class ``added`` on top
    of ``base`` into ``directory``: heat maps of the hosting capacity in inverters and MW
    (two axes), the stable and unstable bands against the first axis, and the probability
    of instability (Monte-Carlo). Returns the file names written."""
    mf = figures.maps
    tmp = Path(directory)
    who = (f"base {format_population(base)}, " if base else "") + \
        (f"added class {added.Td * 1e6:g} us" if "Td" not in names else "added class")
    written = []

    def save(fig, name):
        figures.style.close(fig)
        written.append(name)

    if len(names) == 2:
        x, y = names
        pts = paper_points(inverter, grid, x, y) if not base else []
        limit = (f"; at least {ds.attrs['n_max']:g} where no boundary is found up to the "
                 "search limit") if int(ds["at_search_limit"].sum()) else ""
        for var, label in (("hosting_count", "inverters"), ("hosting_power", "MW")):
            name = f"hosting_{label.lower()}.png"
            save(mf.plot_hosting_heatmap(ds, x, y, var, paper=pts, title=(
                f"Hosting capacity [{label}] ({who}): largest N with every count 1..N "
                f"stable{limit}"), path=tmp / name), name)
        mid = {y: float(ds[y].values[ds.sizes[y] // 2])}
        save(mf.plot_bands(ds, x, mid, title=f"Stable (green) and unstable (red) counts "
                           f"against {x} at {mf.axis_value_text(y, mid[y], ds[y].attrs)}",
                           path=tmp / "bands.png"), "bands.png")
    else:
        (x,) = names
        save(mf.plot_bands(ds, x, None, title=f"Stable (green) and unstable (red) counts "
                           f"against {x} ({who})", path=tmp / "bands.png"), "bands.png")
    if "probability_unstable" in ds:
        x = names[0]
        sel = {n: float(ds[n].values[ds.sizes[n] // 2]) for n in names[1:]}
        cells = []
        for i in sorted({0, ds.sizes[x] // 2, ds.sizes[x] - 1}):
            v = float(ds[x].values[i])
            cells.append((dict(sel, **{x: v}), mf.axis_value_text(x, v, ds[x].attrs)))
        save(mf.plot_probability(ds, cells, title=f"Probability of instability against the "
                                 f"count ({ds.attrs['samples']} draws)",
                                 path=tmp / "probability.png"), "probability.png")
    return written


#: The axes of the design study: Td and Ssc of its hosting map (from, to, points), the
#: paper's delays, and kd with the span of Ssc over which its worst capacity is taken.
DESIGN_AXES = {"Td": (50e-6, 85e-6, 36), "Ssc": (2e6, 40e6, 40),
               "delays": (67.5e-6, 75e-6, 82.5e-6), "kd": (0.0, 3.0e-3, 31),
               "kd_span": (3e6, 30e6, 10)}


def design_maps(inverter, grid, **axes) -> dict:
    """The design study's two hosting maps (:data:`DESIGN_AXES`, overridden by ``axes``):
    ``"td_ssc"`` against Td and Ssc, ``"kd"`` against kd, Ssc and the paper's delays, with
    the ``"seconds"`` each took and the ``"axes"`` used. :func:`design_study` reports and
    draws them."""
    ax = dict(DESIGN_AXES, **axes)
    Td, Ssc, delays, kd, kd_span = (ax[k] for k in ("Td", "Ssc", "delays", "kd", "kd_span"))
    t0 = time.perf_counter()
    tds = np.unique(np.concatenate([decimal_axis(np.linspace(*Td[:2], Td[2])), delays]))
    ds = hosting_map(inverter, grid, {"Td": tds, "Ssc": decimal_axis(np.linspace(*Ssc[:2], Ssc[2]))})
    t_map = time.perf_counter() - t0
    K = decimal_axis(np.linspace(*kd[:2], kd[2]))
    S = decimal_axis(np.linspace(*kd_span[:2], kd_span[2]))
    t0 = time.perf_counter()
    kds = hosting_map(inverter, grid, {"all_kd": K, "Ssc": S, "Td": np.array(delays)})
    return {"td_ssc": ds, "kd": kds, "seconds": (t_map, time.perf_counter() - t0), "axes": ax}


def design_study(inverter, grid, figdir=None, renderer=None, maps=None, **axes):
    """The report's design study beyond the paper: hosting capacity against Td and
    Ssc, and the ``kd`` that maximizes the smallest hosting capacity over a span of
    grid strengths for the paper's delays (``maps``: :func:`design_maps` of ``inverter``
    and ``grid``, computed here when None). Returns ``(lines, archives)``. The two
    figures (with ``figdir``) are drawn by ``renderer`` (:class:`studies.render.Renderer`;
    default serially); the caller waits for it."""
    mf = figures.maps
    maps = design_maps(inverter, grid, **axes) if maps is None else maps
    ax = maps["axes"]
    Td, Ssc, delays, kd, kd_span = (ax[k] for k in ("Td", "Ssc", "delays", "kd", "kd_span"))
    ds, kds = maps["td_ssc"], maps["kd"]
    t_map, t_kd = maps["seconds"]
    tds = ds["Td"].values
    K = kds["all_kd"].values
    worst = kds["hosting_count"].min("Ssc").transpose("Td", "all_kd").values
    # the centre of the run of kd values reaching the largest smallest capacity
    runs = []
    for w in worst:
        i = int(np.argmax(w))
        j = i
        while j + 1 < w.size and w[j + 1] == w[i]:
            j += 1
        runs.append((K[i], K[j]))
    best = np.array([0.5 * (a + b) for a, b in runs])
    s0 = short_circuit_power(grid)
    lines = ["## Design study: hosting capacity against delay, grid strength and kd", "",
             f"Beyond the paper: the plant of one delay class on grids of short-circuit power "
             f"{Ssc[0] / 1e6:g}-{Ssc[1] / 1e6:g} MVA at 270 V (R = 0; the calibrated grid is "
             f"{s0 / 1e6:.2f} MVA), {tds.size} x {Ssc[2]} problems by the batched solver in "
             f"{t_map:.2f} s. The hosting capacity is the largest N with every count 1..N "
             "stable (the first boundary of Tables II-IV, rounded down).", ""]
    rows = []
    for t in delays:
        cell = ds.sel(Td=t, method="nearest")
        h = cell["hosting_count"].values
        n_max = ds.attrs["n_max"]
        at_s0 = int(cell["hosting_count"].sel(Ssc=s0, method="nearest"))
        rows.append(f"| {t * 1e6:g} | {count_text(int(h[0]), n_max)} | "
                    f"{count_text(at_s0, n_max)} | {count_text(int(h[-1]), n_max)} |")
    lines += [f"| Td [us] | at {Ssc[0] / 1e6:g} MVA | at {s0 / 1e6:.1f} MVA (nearest) | "
              f"at {Ssc[1] / 1e6:g} MVA |", "|---|---|---|---|", *rows, ""]
    lines += [f"Active damping: for each of the paper's delays, the gain kd (every class, "
              f"{kd[0] * 1e3:g}-{kd[1] * 1e3:g} x 1e-3 1/A) that maximizes the smallest hosting "
              f"capacity over {kd_span[0] / 1e6:g}-{kd_span[1] / 1e6:g} MVA "
              f"({kd[2] * kd_span[2] * len(delays)} problems, {t_kd:.2f} s); the paper uses "
              f"kd = {inverter.kd * 1e3:g} x 1e-3 1/A.", "",
              "| Td [us] | best kd range [1e-3 1/A] | smallest hosting capacity there | "
              "at the paper's kd |", "|---|---|---|---|"]
    j = int(np.argmin(np.abs(K - inverter.kd)))
    top = kds.attrs["n_max"]
    for t, w, (a, b) in zip(delays, worst, runs):
        lines.append(f"| {t * 1e6:g} | {a * 1e3:.2f}-{b * 1e3:.2f} | {count_text(int(w.max()), top)} | "
                     f"{count_text(int(w[j]), top)} (kd = {K[j] * 1e3:.2f}) |")
    lines += ["", f"A smallest capacity of \"at least {top:g}, the search limit\" means every "
              f"count up to n_max = {top:g} is stable over the whole span and no count above it "
              "was searched: a lower bound, not a capacity. Outside the best range the smallest "
              "capacity falls (to 0 at kd = 0, to a few inverters at the top of the axis).", ""]
    if figdir is not None:
        own = renderer is None
        renderer = Renderer(1) if own else renderer
        pts = paper_points(inverter, grid, "Td", "Ssc")
        renderer.submit("design_td_ssc.png", mf.plot_hosting_heatmap, ds=ds, x="Td", y="Ssc",
                        paper=pts, title="Design study: hosting capacity [inverters] against "
                        "Td and Ssc", path=figdir / "design_td_ssc.png")
        renderer.submit("design_kd.png", mf.plot_kd_study, kd=K, worst=worst, delays=delays,
                        best=best, title=(f"Smallest hosting capacity over {kd_span[0] / 1e6:g}-"
                                          f"{kd_span[1] / 1e6:g} MVA against kd"),
                        path=figdir / "design_kd.png", n_max=top)
        if own:
            renderer.wait()
        zero = ds["hosting_count"].values == 0
        lines += ["![Hosting capacity against Td and Ssc](figures/design_td_ssc.png)", "",
                  "*Hosting capacity against the delay and the grid's short-circuit power; "
                  + ("hatched: unstable from one inverter on; " if zero.any() else "")
                  + (f"dotted: no boundary up to the search limit, at least "
                     f"{ds.attrs['n_max']:g} inverters; " if int(ds["at_search_limit"].sum()) else "")
                  + "circles: Table II's cases on the calibrated grid.*", "",
                  "![kd study](figures/design_kd.png)", "",
                  "*Smallest hosting capacity over the span of grid strengths against the "
                  "active-damping gain; dots: the centre of the best kd range per delay.*", ""]
    return lines, {"design_td_ssc.nc": ds, "design_kd.nc": kds}
