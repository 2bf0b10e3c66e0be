"""Figures of hosting-capacity maps (:func:`criteria.hosting_map`); they draw, never compute.

Axes positions are fixed (no ``tight_layout``: it costs more than the drawing).
"""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import MaxNLocator

from .style import pyplot_figure, save_png

__all__ = ["axis_scale", "axis_value_text", "plot_hosting_heatmap", "plot_bands", "plot_probability",
           "search_limit_label"]

# axis name -> (factor, label); values are shown as value * factor
_SCALES = {"Td": (1e6, "Td [us]"), "Ssc": (1e-6, "Ssc [MVA]"), "L": (1e6, "grid L [uH]"),
           "R": (1e3, "grid R [mOhm]"), "XR": (1.0, "X/R [-]"), "SCR": (1.0, "SCR [-]"),
           "kd": (1e3, "kd [1e-3 1/A]")}
# unit of a mapped variable -> (factor, unit shown); power is archived in W, shown in MW
_VALUE_SCALES = {"W": (1e-6, "MW")}


def axis_value_text(name: str, value: float, attrs=None) -> str:
    """``"Ssc = 14.67 MVA"``: a value [SI] of axis ``name`` in the unit of its axis label."""
    f, label = axis_scale(name, attrs)
    words, _, unit = label.partition(" [")
    unit = unit.rstrip("]")
    return f"{words} = {value * f:.4g}" + (f" {unit}" if unit and unit != "-" else "")


def axis_scale(name: str, attrs=None):
    """``(factor, label)`` for showing axis ``name`` (units from its attributes)."""
    if name in _SCALES:
        return _SCALES[name]
    unit = (attrs or {}).get("units", "1")
    return 1.0, f"{name} [{unit if unit != '1' else '-'}]"


def _figure(size=(7.0, 5.0)):
    return pyplot_figure(size, dpi=100)


def _line_figure():
    """A figure with one axes at the fixed position of the line plots."""
    fig = _figure((7.0, 4.5))
    return fig, fig.add_axes([0.11, 0.12, 0.85, 0.78])


def _finish(fig, ax, title, path, legend_loc):
    """Title, legend at ``legend_loc``, and ``savefig(path)`` unless ``path`` is None."""
    ax.set_title(title, fontsize=9)
    ax.legend(loc=legend_loc, fontsize=7)
    save_png(fig, path, dpi=fig.dpi)
    return fig


def _edges(v):
    v = np.asarray(v, dtype=float)
    if v.size == 1:
        return np.array([v[0] * 0.95, v[0] * 1.05]) if v[0] else np.array([-0.5, 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def search_limit_label(n_max: float, unit: str = "inverters") -> str:
    """How a value at the search limit reads on a figure: ``"≥ 2000 inverters (search
    limit)"``; never a plain 2000."""
    return f"≥ {n_max:g} {unit} (search limit)"


def _at_limit(ds, y, x):
    """Cells whose hosting count is the search limit (``at_search_limit``)."""
    if "at_search_limit" not in ds:
        return np.zeros((ds.sizes[y], ds.sizes[x]), dtype=bool)
    return ds["at_search_limit"].transpose(y, x).values.astype(bool)


def plot_hosting_heatmap(ds, x: str, y: str, variable: str = "hosting_count", paper=(),
                         title: str = "", path=None):
    """Heat map and contours of ``variable`` against axes ``x`` and ``y``.

    Cells where one added inverter is already unstable (hosting count 0) are
    hatched; cells at the search limit (``at_search_limit``: no boundary up
    to ``n_max``) are dotted and the colour bar's top reads "≥ n_max (search
    limit)"; ``paper`` is a sequence of ``(x, y, label)`` points in SI units.
    """
    fig = _figure((7.0, 5.6))
    ax = fig.add_axes([0.11, 0.22, 0.70, 0.71])         # the legend goes below, off the map
    cax = fig.add_axes([0.84, 0.22, 0.03, 0.71])
    fx, lx = axis_scale(x, ds[x].attrs)
    fy, ly = axis_scale(y, ds[y].attrs)
    unit = ds[variable].attrs.get("units", "1")
    fz, unit = _VALUE_SCALES.get(unit, (1.0, unit))
    z = ds[variable].transpose(y, x).values.astype(float) * fz
    xs, ys = ds[x].values * fx, ds[y].values * fy
    mesh = ax.pcolormesh(_edges(xs), _edges(ys), z, cmap="viridis", shading="flat")
    what = "hosting capacity " + ("[inverters]" if unit == "1" else f"[{unit}]")
    limit = _at_limit(ds, y, x)
    cbar = fig.colorbar(mesh, cax=cax, label=what)
    if limit.any():
        top = float(np.nanmax(z[limit]))                      # n_max in the variable's unit
        unit_text = "inverters" if unit == "1" else unit
        cbar.set_label(f"{what}; top: {search_limit_label(top, unit_text)}")
        ticks = [t for t in cbar.get_ticks() if np.nanmin(z) <= t < 0.95 * top] + [top]
        cbar.set_ticks(ticks)
        cbar.set_ticklabels([f"{t:g}" for t in ticks[:-1]] + [f"≥ {top:g}"])
    below = np.where(limit, np.nan, z)                    # no contours piled on the search limit
    if xs.size > 1 and ys.size > 1 and np.isfinite(below).any() \
            and np.nanmax(below) > np.nanmin(below):
        levels = MaxNLocator(7).tick_values(np.nanmin(below), np.nanmax(below))
        levels = levels[(levels > np.nanmin(below)) & (levels < np.nanmax(below))]
        if levels.size:
            cs = ax.contour(xs, ys, below, levels=levels, colors="white", linewidths=0.7)
            _declutter(fig, ax.clabel(cs, fmt="%g", fontsize=7, inline_spacing=3))
    zero = ds["hosting_count"].transpose(y, x).values == 0
    if zero.any() and not zero.all():
        ax.contourf(xs, ys, zero.astype(float), levels=[0.5, 1.5], colors="none",
                    hatches=["///"])
    if zero.any():
        ax.plot([], [], " ", label="hatched: unstable from one inverter on")
    if limit.any() and not limit.all():
        ax.contourf(xs, ys, limit.astype(float), levels=[0.5, 1.5], colors="none",
                    hatches=[".."])
    if limit.any():
        ax.plot([], [], " ", label=f"dotted: no boundary up to the search limit, "
                f"{search_limit_label(float(ds.attrs['n_max']))}")
    for px, py, lbl in paper:
        ax.plot(px * fx, py * fy, "o", mfc="none", mec="red", ms=7)
        ax.annotate(lbl, (px * fx, py * fy), textcoords="offset points", xytext=(4, 4),
                    fontsize=7, color="red")
    if paper:
        ax.plot([], [], "o", mfc="none", mec="red", label="the paper's cases")
    ax.set_xlabel(lx)
    ax.set_ylabel(ly)
    ax.set_title(title, fontsize=9)
    if zero.any() or limit.any() or paper:
        ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.1), fontsize=7, frameon=False,
                  borderaxespad=0.0)
    save_png(fig, path, dpi=fig.dpi)
    return fig


def _declutter(fig, labels, pad=2.0):
    """Remove contour labels that overlap an earlier one (a steep edge packs contours
    closer than their labels are wide)."""
    renderer = fig.canvas.get_renderer()
    kept = []
    for t in labels:
        box = t.get_window_extent(renderer).expanded(1.0, 1.0).padded(pad)
        if any(box.overlaps(k) for k in kept):
            t.remove()
        else:
            kept.append(box)


def plot_bands(ds, x: str, sel: dict | None = None, title: str = "", path=None, n_max=None):
    """Stable bands (green) and unstable bands (red) of the added count against axis
    ``x``, at the cell ``sel`` of the other axes."""
    fig, ax = _line_figure()
    cut = ds.sel(sel or {}, method="nearest") if sel else ds
    fx, lx = axis_scale(x, ds[x].attrs)
    xs = cut[x].values * fx
    top = float(n_max if n_max is not None else ds.attrs["n_max"])
    ax.fill_between(xs, 0, top, color="tab:red", alpha=0.25, step="mid", lw=0,
                    label="unstable")
    lows = cut["stable_low"].transpose(x, "band").values
    highs = cut["stable_high"].transpose(x, "band").values
    for k in range(lows.shape[1]):
        lo, hi = lows[:, k], highs[:, k]
        ok = ~np.isnan(lo)
        if ok.any():
            ax.fill_between(xs, np.where(ok, lo, np.nan), np.where(ok, hi, np.nan),
                            color="tab:green", alpha=0.6, step="mid", lw=0,
                            label="stable" if k == 0 else None)
    ax.set_xlim(xs.min(), xs.max() if xs.size > 1 else xs.min() + 1)
    ax.set_ylim(0, top)
    ax.set_xlabel(lx)
    ax.set_ylabel(f"added inverters N [-], searched up to {top:g} (search limit)")
    return _finish(fig, ax, title, path, "upper left")


def plot_probability(ds, cells, title: str = "", path=None):
    """Probability of instability against the added count for a few cells
    (``cells``: list of ``(sel dict, label)``)."""
    fig, ax = _line_figure()
    n = ds["count"].values
    for sel, lbl in cells:
        p = ds["probability_unstable"].sel(sel, method="nearest").values
        ax.step(n, p, where="mid", label=lbl)
    ax.set_xlabel("added inverters N [-]")
    ax.set_ylabel("probability of instability [-]")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlim(0, n[-1])
    return _finish(fig, ax, title, path, "lower right")


def plot_kd_study(kd, worst, delays, best, title: str = "", path=None, n_max=None):
    """Worst-case hosting count over a span of grid strengths against ``kd``, one
    line per delay (``worst``: delays x kd); the best ``kd`` of each marked. With
    ``n_max``, values at the search limit are labelled "≥ n_max (search limit)"."""
    fig, ax = _line_figure()
    for Td, w, b in zip(delays, worst, best):
        line, = ax.plot(np.asarray(kd) * 1e3, w, label=f"Td = {Td * 1e6:g} us")
        ax.plot(b * 1e3, np.max(w), "o", color=line.get_color())
    ax.set_xlabel("active-damping gain kd [1e-3 1/A]")
    ax.set_ylabel("smallest hosting capacity over the span [inverters]")
    if n_max is not None and np.max(worst) >= np.floor(n_max + 1e-9):
        ax.axhline(n_max, color="0.5", lw=0.8, ls=":",
                   label=f"top: {search_limit_label(n_max)}")
    return _finish(fig, ax, title, path, "best")
