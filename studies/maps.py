"""``pvhosting map``: hosting-capacity maps against two parameters.

Computes with :func:`criteria.hosting_map`, draws with :mod:`studies.mapfigures`,
writes through :func:`studies.output.staged_output` (nothing half-written).
"""

from __future__ import annotations

import math
import re
import sys
import time
from decimal import Decimal

import numpy as np
from impedance.dataset import decimal_axis
from impedance.errors import PVHostingError

__all__ = ["parse_axis", "parse_spread", "register", "paper_points", "capacity_summary"]

_PREFIX = {"G": 9, "M": 6, "k": 3, "": 0, "m": -3, "u": -6, "n": -9}
_NUM = r"[-+]?[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?"
_VALUE = re.compile(rf"^\s*({_NUM})\s*([GMkmun]?)(s|H|Ohm|VA|W|F|V)?\s*$")
_AXIS_UNIT = {"Td": "s", "LT": "H", "L1": "H", "L2": "H", "Cf": "F", "Vdc": "V", "L": "H",
              "R": "Ohm", "Ssc": "VA"}
MAX_CELLS = 4_000_000
PROGRESS_AFTER = 5_000


def _value(text: str, unit: str | None, what: str) -> float:
    m = _VALUE.match(text)
    if not m or (m.group(2) and not m.group(3)):
        raise PVHostingError(f"{what}: {text!r} is not a number"
                         + (f" with a unit of {unit}" if unit else ""))
    if m.group(3) and m.group(3) != unit:
        raise PVHostingError(f"{what}: {text!r} has unit {m.group(3)}, expected "
                         + (unit or "no unit"))
    v = float(Decimal(m.group(1)).scaleb(_PREFIX[m.group(2)]))
    if not math.isfinite(v):
        raise PVHostingError(f"{what}: {text!r} is not finite")
    return v


def _unit(name: str) -> str | None:
    return _AXIS_UNIT.get(name[4:] if name.startswith("all_") else name)


def parse_axis(spec: str):
    """``"Td=50us:85us:71"`` -> ``("Td", array of 71 values [s])``; ``"kd=1.7e-3"``."""
    name, eq, rest = spec.partition("=")
    name = name.strip()
    if not eq or not name:
        raise PVHostingError(f"--axis {spec!r}: write NAME=START:STOP:COUNT, e.g. Td=50us:85us:71")
    parts = rest.split(":")
    unit = _unit(name)
    what = f"--axis {name}"
    if len(parts) == 1:
        return name, np.array([_value(parts[0], unit, what)])
    if len(parts) != 3:
        raise PVHostingError(f"--axis {spec!r}: write NAME=START:STOP:COUNT or NAME=VALUE")
    lo, hi = _value(parts[0], unit, what), _value(parts[1], unit, what)
    try:
        n = int(parts[2])
    except ValueError:
        raise PVHostingError(f"{what}: COUNT {parts[2]!r} must be a whole number") from None
    if not 1 <= n <= 100_000:
        raise PVHostingError(f"{what}: COUNT must be in [1, 100000], got {n}")
    if n > 1 and not hi > lo:
        raise PVHostingError(f"{what}: STOP must exceed START, got {parts[0]} : {parts[1]}")
    return name, decimal_axis(np.linspace(lo, hi, n))


def parse_spread(spec: str):
    """``"kd=10%"`` -> ``("kd", 0.1)``; ``"Td=2us"`` -> ``("Td", ("uniform", 2e-6))``."""
    name, eq, rest = spec.partition("=")
    name, rest = name.strip(), rest.strip()
    if not eq or not name or not rest:
        raise PVHostingError(f"--spread {spec!r}: write FIELD=10% or FIELD=2us")
    if rest.endswith("%"):
        v = _value(rest[:-1], None, f"--spread {name}") / 100
        if not 0 <= v < 1:
            raise PVHostingError(f"--spread {name}: a relative spread must be in [0, 100) %, got {rest}")
        return name, v
    v = _value(rest, _unit(name), f"--spread {name}")
    if v < 0:
        raise PVHostingError(f"--spread {name}: the half-width must be >= 0, got {rest}")
    return name, ("uniform", v)


def paper_points(inverter, grid, x, y, voltage=270.0, f_grid=50.0):
    """The paper's Table II cases (delay, calibrated grid) on axes ``x``, ``y`` [SI]."""
    from criteria.hosting import short_circuit_power
    from .problems import paper_problems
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


def register(sub, add_plant_options=None, plant_loader=None):
    """Add the ``pvhosting map`` sub-command to the sub-parsers ``sub`` (its arguments are
    defined in :mod:`studies.cli`, which imports this module only when the command runs;
    ``add_plant_options`` and ``plant_loader`` are the CLI's own and are not used)."""
    from .cli import add_command
    add_command(sub, "map")


def _progress(total):
    if total < PROGRESS_AFTER:
        return None
    t0 = time.perf_counter()

    def show(done, total):
        el = time.perf_counter() - t0
        eta = el / done * (total - done) if done else float("nan")
        print(f"\rmap: {done}/{total} problems, {el:.0f} s, about {eta:.0f} s left",
              end="" if done < total else "\n", file=sys.stderr, flush=True)
    return show


def _cmd_map(args, plant_loader):
    from criteria import hosting_map
    from impedance import write_archive
    from . import mapfigures
    from .output import prepare_output, staged_output
    from .specs import parse_class, parse_population, search_limit
    axes = {}
    for spec in args.axis:
        name, values = parse_axis(spec)
        if name in axes:
            raise PVHostingError(f"--axis {name} given twice")
        axes[name] = values
    if len(axes) > 2:
        raise PVHostingError(f"at most two --axis (a map has two dimensions), got {len(axes)}")
    spread = dict(parse_spread(s) for s in args.spread)
    if spread and args.samples is None:
        raise PVHostingError("--spread needs --samples N")
    rating = None if args.rating is None else _value(args.rating, "W", "--rating")
    if rating is not None and not rating > 0:
        raise PVHostingError(f"--rating must be positive, got {args.rating!r}")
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
    _, inverter, grid = plant_loader(args)
    base = parse_population(args.base, inverter) if args.base else []
    added = parse_class(args.add, inverter, count_required=False) if args.add else inverter
    t0 = time.perf_counter()
    ds = hosting_map(inverter, grid, axes, base=base, added=added, n_max=args.n_max,
                     rating=rating, scheduler=args.scheduler, samples=args.samples,
                     spread=spread or None, seed=args.seed if args.samples else None,
                     progress=_progress(cells))
    elapsed = time.perf_counter() - t0
    names = list(axes)
    with staged_output(out, "map", args.overwrite) as tmp:
        write_archive(ds, tmp / "map.nc")
        written = ["map.nc"] + _figures(ds, names, inverter, grid, base, added, tmp, mapfigures)
    print(f"wrote {out}/: {', '.join(written)}; {cells} problems in {elapsed:.2f} s; "
          + capacity_summary(ds))
    return 0


def capacity_summary(ds) -> str:
    """``"hosting capacity 19-700 inverters (up to 350 MW)"``; where cells reach the
    search limit, their value is stated as a lower bound, never as a capacity."""
    from .specs import count_text
    h = ds["hosting_count"]
    lo, hi, mw = int(h.min()), int(h.max()), float(ds["hosting_power"].max()) / 1e6
    n_max = float(ds.attrs["n_max"])
    at = int(ds["at_search_limit"].sum()) if "at_search_limit" in ds else 0
    if not at:
        return f"hosting capacity {lo}-{hi} inverters (up to {mw:g} MW)"
    return (f"hosting capacity {lo} inverters to {count_text(hi, n_max)} ({at} of {h.size} "
            f"cells have no boundary up to n_max = {n_max:g}: at least {mw:g} MW there)")


def _figures(ds, names, inverter, grid, base, added, tmp, mf):
    import matplotlib.pyplot as plt
    from .specs import format_population
    who = (f"base {format_population(base)}, " if base else "") + \
        (f"added class {added.Td * 1e6:g} us" if "Td" not in names else "added class")
    written = []

    def save(fig, name):
        plt.close(fig)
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


def design_study(inverter, grid, figdir=None, Td=(50e-6, 85e-6, 36), Ssc=(2e6, 40e6, 40),
                 delays=(67.5e-6, 75e-6, 82.5e-6), kd=(0.0, 3.0e-3, 31),
                 kd_span=(3e6, 30e6, 10), renderer=None):
    """The report's design study beyond the paper: hosting capacity against Td and
    Ssc, and the ``kd`` that maximizes the smallest hosting capacity over a span of
    grid strengths for the paper's delays. Returns ``(lines, archives)``. The two
    figures (with ``figdir``) are drawn by ``renderer`` (:class:`studies.render.Renderer`;
    default serially); the caller waits for it."""
    from criteria import hosting_map
    from criteria.hosting import short_circuit_power
    from . import mapfigures as mf
    from .specs import count_text
    t0 = time.perf_counter()
    tds = np.unique(np.concatenate([decimal_axis(np.linspace(*Td[:2], Td[2])), delays]))
    ds = hosting_map(inverter, grid, {"Td": tds, "Ssc": decimal_axis(np.linspace(*Ssc[:2], Ssc[2]))})
    t_map = time.perf_counter() - t0
    K = decimal_axis(np.linspace(*kd[:2], kd[2]))
    S = decimal_axis(np.linspace(*kd_span[:2], kd_span[2]))
    t0 = time.perf_counter()
    kds = hosting_map(inverter, grid, {"all_kd": K, "Ssc": S, "Td": np.array(delays)})
    t_kd = time.perf_counter() - t0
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
        from .render import Renderer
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
