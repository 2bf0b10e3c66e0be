"""Figures of the studies: matplotlib drawings of results computed elsewhere.

Every function here only *draws*: it takes arrays, verdicts
(:class:`criteria.NyquistVerdict`, :class:`criteria.Boundaries`,
:class:`criteria.DelayLimit`) or Datasets that a study has already computed,
and never calls back into :mod:`impedance` or :mod:`criteria` (a test replaces
those functions by ones that raise and draws every figure). The figures
follow the paper's:

- :func:`plot_delay_locus` -- Fig. 4, roots of the inverter alone as ``Td`` grows;
- :func:`plot_root_locus` -- Figs. 5-10, closed-loop poles as an added count grows;
- :func:`plot_bode_atlas` -- the impedance-ratio picture behind eqs. 12-15;
- :func:`plot_nyquist_atlas` -- minor-loop gain loci and their verdicts;
- :func:`plot_hosting_chart` -- Table II as a chart of stable counts against ``Td``;
- :func:`plot_waveforms` -- Figs. 11-16, simulated grid-side currents.

Each function takes an optional ``ax`` (one panel) or ``fig`` (several
panels) to draw into, returns the :class:`matplotlib.figure.Figure`, and
saves a PNG at :data:`DPI` (110) dpi when ``path`` is given. Curves are drawn with the
fewest points that keep them within half a pixel of the data
(:func:`studies.render.decimate`). Importing this module selects no backend:
the command line and the renderer's workers select Agg
(:func:`studies.render.use_agg`). Every delay class gets the same colour in
every figure (:func:`delay_color`).
"""

from __future__ import annotations

import functools
import math
import re
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import colors as mcolors
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MaxNLocator

from impedance.errors import PVHostingError

from .populations import band_text
from .render import decimate_lines

__all__ = ["delay_color", "plot_delay_locus", "plot_root_locus", "plot_bode_atlas",
           "plot_nyquist_atlas", "plot_hosting_chart", "plot_waveforms", "DPI"]

#: Resolution of saved PNGs [dots per inch].
DPI = 110

TWO_PI = 2 * np.pi

_STYLE = {
    "font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10, "legend.fontsize": 8.5,
    "xtick.labelsize": 9, "ytick.labelsize": 9, "figure.titlesize": 12,
    "axes.grid": True, "grid.alpha": 0.35, "grid.linestyle": ":",
    "axes.formatter.limits": (-3, 4), "axes.formatter.use_mathtext": False,
    # titles at a fixed height: their automatic placement measured every axes' tick labels
    "axes.titley": 1.0,
}

# The paper's delay classes (Tables II-IV) [us] -> colour; other delays use _DELAY_CMAP.
_DELAY_COLORS = {0.0: "0.35", 67.5: "tab:blue", 72.0: "tab:green", 75.0: "tab:orange",
                 79.5: "tab:purple", 82.5: "tab:red"}
_DELAY_CMAP = "viridis"
_DELAY_RANGE_US = (0.0, 100.0)
# Aggregated loads of the impedance-ratio picture: a palette apart from the delay classes.
_LOAD_COLORS = ("tab:brown", "tab:pink", "teal", "tab:olive", "darkgoldenrod", "tab:cyan")
_STABLE_COLOR, _UNSTABLE_COLOR = "tab:green", "tab:red"
_LEGEND_ABOVE = dict(loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False, borderaxespad=0.1)


def delay_color(Td: float):
    """Colour of the delay class ``Td`` [s], the same in every figure.

    The paper's delays (0, 67.5, 72, 75, 79.5, 82.5 us) have fixed distinct
    colours; any other delay takes its colour from a colormap over 0-100 us.
    """
    us = float(Td) * 1e6
    if not math.isfinite(us):
        raise PVHostingError(f"Td must be a finite delay [s], got {Td!r}")
    for key, color in _DELAY_COLORS.items():
        if abs(us - key) < 1e-6:
            return color
    lo, hi = _DELAY_RANGE_US
    return plt.get_cmap(_DELAY_CMAP)(min(max((us - lo) / (hi - lo), 0.0), 1.0))


def _styled(func):
    """Draw with the module's rc style (font sizes, grid) without touching the user's."""
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with plt.rc_context(_STYLE):
            return func(*args, **kwargs)
    return wrapper


def _axes(ax, figsize):
    if ax is None:
        fig = plt.figure(figsize=figsize)
        return fig, fig.add_subplot(1, 1, 1), True
    return ax.figure, ax, False


def _figure(fig, figsize):
    if fig is None:
        return plt.figure(figsize=figsize), True
    if not isinstance(fig, Figure):
        raise PVHostingError(f"fig must be a matplotlib Figure, got {type(fig).__name__}")
    return fig, False


def _plain_log_label(x, _pos=None) -> str:
    """``0.01``, ``1``, ``100``, ``10k``, ``1M``: log ticks without mathtext (whose
    parsing dominated the drawing time)."""
    if x <= 0 or not math.isfinite(x):
        return ""
    for div, suffix in ((1e6, "M"), (1e3, "k")):
        if x >= div:
            return f"{x / div:g}{suffix}"
    return f"{x:g}"


def _plain_log_ticks(fig):
    from matplotlib.ticker import FuncFormatter, NullFormatter, NullLocator
    for ax in [a for top in fig.get_axes() for a in (top, *top.child_axes)]:
        for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
            if scale == "log":
                axis.set_major_formatter(FuncFormatter(_plain_log_label))
                axis.set_minor_formatter(NullFormatter())
                axis.set_minor_locator(NullLocator())     # unlabelled, and costly to draw


def _margins(fig, left, right, bottom, top, wspace=0.0, hspace=0.0):
    """Fixed subplot margins in inches (no layout engine: tight and constrained
    layout measured every text several times and dominated the drawing time)."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h,
                        wspace=wspace, hspace=hspace)


#: Largest distance of a drawn curve from its data [pixels of the saved PNG].
TOLERANCE_PX = 0.5


def _finish(fig, path, own: bool = False, decimate: bool = True):
    """Plain tick labels, curves decimated to within :data:`TOLERANCE_PX` of their
    data, then save (one draw: no layout engine, no tight bbox)."""
    _plain_log_ticks(fig)
    if decimate:
        decimate_lines(fig, TOLERANCE_PX, dpi=DPI)
    if path is not None:
        path = Path(path)
        if path.suffix.lower() != ".png":
            raise PVHostingError(f"path must name a .png file, got {str(path)!r}")
        fig.savefig(path, dpi=DPI)
    return fig


def _freq_unit(max_hz: float):
    """(divisor, unit) showing frequencies up to ``max_hz`` [Hz] with small numbers."""
    return (1e3, "kHz") if max_hz >= 2e3 else (1.0, "Hz")


def _fmt_freq(f_hz: float) -> str:
    """``"235 Hz"``, ``"57.3 Hz"``, ``"3.30 kHz"``, ``"12.5 kHz"``."""
    if f_hz >= 1e4:
        return f"{f_hz / 1e3:.1f} kHz"
    if f_hz >= 1e3:
        return f"{f_hz / 1e3:.2f} kHz"
    return f"{f_hz:.3g} Hz" if f_hz < 100 else f"{f_hz:.0f} Hz"


def _us(Td: float) -> str:
    return f"{Td * 1e6:.4g} µs"


def _complex_2d(name, values, n):
    a = np.asarray(values, dtype=complex)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] != n:
        raise PVHostingError(f"{name} must be a complex array of shape ({n}, m) [rad/s], "
                         f"got shape {np.shape(values)}")
    return a


def _real_1d(name, values, unit):
    a = np.asarray(values, dtype=float)
    if a.ndim != 1 or a.size == 0:
        raise PVHostingError(f"{name} must be a non-empty 1-D array [{unit}], got shape {a.shape}")
    return a


# --------------------------------------------------------------------------- root loci
def _re_unit(max_abs: float):
    """(divisor, unit) for real parts up to ``max_abs`` [1/s]."""
    return (1e3, "10³/s") if max_abs >= 2e4 else (1.0, "1/s")


def _dominant(p):
    """Columns of the trajectories that cross the imaginary axis, else the pair nearest it."""
    finite = np.isfinite(p)
    any_f = finite.any(axis=0)
    re_max = np.where(any_f, np.max(np.where(finite, p.real, -np.inf), axis=0), -np.inf)
    re_min = np.where(any_f, np.min(np.where(finite, p.real, np.inf), axis=0), np.inf)
    cross = np.nonzero((re_max > 0) & (re_min < 0))[0]
    if cross.size:
        return cross
    order = np.argsort(re_max)[::-1]
    top = re_max[order[0]]
    if not np.isfinite(top):
        return order[:2]
    return order[re_max[order] >= top - 1e-6 * max(abs(top), 1.0)][:2]


def _locus_figure(fig, param, p, *, norm, cmap, cbar_label, start_label, marks, notes,
                  ticks, tick_label, zoom_re, title, zoom_title):
    """Two panels, the whole locus and a zoom on its dominant pair (upper half-plane).

    ``marks`` are ``(text, f [Hz], legend label)`` points on the imaginary
    axis at ``±j 2 pi f``; ``ticks`` parameter values labelled along the
    dominant trajectories in the zoom (``tick_label(value)`` gives the text).
    """
    ax_all, ax_zoom = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.15]})
    _margins(fig, left=0.8, right=1.15, bottom=1.05, top=0.75, wspace=0.2)
    ok = np.isfinite(p)
    c = np.broadcast_to(param[:, None], p.shape)
    mark_f = [f for _, f, _ in marks]
    f_top = max([np.max(np.abs(p.imag[ok])) / TWO_PI if ok.any() else 1.0] + mark_f)
    div_all, unit_all = _freq_unit(f_top)
    rdiv_all, runit_all = _re_unit(np.max(np.abs(p.real[ok])) if ok.any() else 1.0)

    dom = _dominant(p)
    pd, okd = p[:, dom], ok[:, dom]
    r = np.max(pd.real[okd]) if okd.any() else -1.0
    d = max(abs(r), 1e-9)
    lo, hi = (min(r, 0.0) - 3 * d, max(r, 0.0) + 0.6 * d) if zoom_re is None else map(float, zoom_re)
    inside = okd & (pd.real >= lo) & (pd.real <= hi) & (pd.imag >= 0)
    f_in = list(pd.imag[inside] / TWO_PI) + [f for f in mark_f if f >= 0]
    f_lo, f_hi = (min(f_in), max(f_in)) if f_in else (0.0, 1.0)
    div_z, unit_z = _freq_unit(f_hi)
    rdiv_z, runit_z = _re_unit(max(abs(lo), abs(hi)))
    pad = 0.08 * max(f_hi - f_lo, 0.05 * f_hi, 1e-9)
    y0, y1 = max(f_lo - pad, 0.0), f_hi + pad

    sc = None
    for ax, div, rdiv, runit, unit in ((ax_all, div_all, rdiv_all, runit_all, unit_all),
                                       (ax_zoom, div_z, rdiv_z, runit_z, unit_z)):
        ax.plot(p.real / rdiv, p.imag / TWO_PI / div, color="0.75", lw=0.8, zorder=1)
        sc = ax.scatter(p.real[ok] / rdiv, p.imag[ok] / TWO_PI / div, c=c[ok], cmap=cmap, norm=norm,
                        s=10, zorder=2, edgecolors="none")
        start = np.isfinite(p[0])
        ax.plot(p[0].real[start] / rdiv, p[0].imag[start] / TWO_PI / div, "x", color="k", ms=7,
                mew=1.5, zorder=3, label=start_label)
        ax.axvline(0.0, color="k", lw=1.0, zorder=0)
        for k, (text, f, legend) in enumerate(marks):
            ax.plot([0, 0], [f / div, -f / div], ls="none", marker="o", ms=8, mfc="none",
                    mec="tab:red", mew=2, zorder=5, label=legend)
        ax.set_xlabel(f"Re s [{runit}]")
        ax.set_ylabel(f"Im s / 2π [{unit}]")
    for k, (text, f, _) in enumerate(marks):
        right = k % 2 == 0
        ax_zoom.annotate(text, (0, f / div_z), xytext=(12 if right else -12, 0),
                         textcoords="offset points", ha="left" if right else "right", va="center",
                         fontsize=9, zorder=6,
                         bbox=dict(boxstyle="round,pad=0.25", fc="white", ec="tab:red", alpha=0.9))
    for value in ticks:
        if not (param.min() <= value <= param.max()):
            continue
        i = int(np.argmin(np.abs(np.log(np.maximum(param, 1e-300)) - np.log(value)))
                if value > 0 else np.argmin(np.abs(param - value)))
        for z in pd[i]:
            if np.isfinite(z) and lo <= z.real <= hi and y0 <= z.imag / TWO_PI <= y1:
                ax_zoom.plot(z.real / rdiv_z, z.imag / TWO_PI / div_z, "o", ms=4, color="k", zorder=4)
                ax_zoom.annotate(tick_label(value), (z.real / rdiv_z, z.imag / TWO_PI / div_z),
                                 xytext=(-6, 4), textcoords="offset points", ha="right",
                                 fontsize=8, color="0.15")
    if notes:
        ax_zoom.text(0.02, 0.02, "\n".join(notes), transform=ax_zoom.transAxes, fontsize=8.5,
                     va="bottom", bbox=dict(fc="white", ec="0.6", alpha=0.9))
    ax_zoom.set_xlim(lo / rdiv_z, hi / rdiv_z)
    ax_zoom.set_ylim(y0 / div_z, y1 / div_z)
    ax_all.indicate_inset([lo / rdiv_all, y0 / div_all, (hi - lo) / rdiv_all, (y1 - y0) / div_all],
                          edgecolor="tab:red", alpha=0.9, lw=1.2)
    ax_all.set_title("whole picture")
    ax_zoom.set_title(zoom_title)
    # below the panel, never over the poles
    ax_all.legend(loc="upper left", bbox_to_anchor=(0.0, -0.13), ncol=2, frameon=False,
                  borderaxespad=0.0)
    w, h = fig.get_size_inches()
    pos = ax_zoom.get_position()
    cax = fig.add_axes([pos.x1 + 0.15 / w, pos.y0, 0.18 / w, pos.height])
    cb = fig.colorbar(sc, cax=cax)
    cb.set_label(cbar_label)
    fig.suptitle(title)
    return ax_all, ax_zoom


@_styled
def plot_delay_locus(Td, poles, limit=None, title: str = "Roots of one inverter alone as Td grows",
                     *, fig=None, path=None, zoom_re=None):
    """Root locus of the inverter alone on a stiff bus as the delay grows (Fig. 4).

    Two panels: the whole locus, and a zoom (upper half-plane) on the pole
    pair that crosses the imaginary axis (or the pair nearest to it).

    Parameters
    ----------
    Td : array_like, shape (n,)
        Total digital delays [s].
    poles : array_like of complex, shape (n, m)
        Roots of the inverter's characteristic equation at each delay [rad/s],
        tracked so that each column is one trajectory (NaN for a missing root).
    limit : criteria.DelayLimit, optional
        The delay limit (eq. 11): ``.Td`` [s] and ``.frequency`` [Hz] of the
        pole pair on the imaginary axis; marked and annotated
        ``"Td = 85.9 µs, 3.30 kHz"``.
    title : str
        Title naming the case.
    fig : matplotlib Figure, optional
        An empty figure to draw into (default: a new one).
    path : str or Path, optional
        Save the figure there as a PNG at :data:`DPI`.
    zoom_re : (float, float), optional
        Real-part window of the zoom [1/s] (default: from the crossing pair).

    Returns
    -------
    matplotlib.figure.Figure
    """
    Td = _real_1d("Td", Td, "s")
    p = _complex_2d("poles", poles, Td.size)
    fig, own = _figure(fig, (13, 6.0))
    us = Td * 1e6
    marks = []
    if limit is not None:
        marks.append((f"Td = {limit.Td * 1e6:.1f} µs, {_fmt_freq(limit.frequency)}",
                      float(limit.frequency), f"delay limit (eq. 11): Td = {_us(limit.Td)}"))
    step = 10.0 if us.max() - us.min() > 30 else 5.0
    ticks = np.arange(np.ceil(us.min() / step) * step, us.max() + 1e-9, step)
    _locus_figure(fig, us, p, norm=mcolors.Normalize(us.min(), max(us.max(), us.min() + 1e-9)),
                  cmap="plasma", cbar_label="total digital delay Td [µs]",
                  start_label=f"Td = {us[0]:.3g} µs (start)", marks=marks, notes=[],
                  ticks=ticks, tick_label=lambda v: f"{v:g} µs", zoom_re=zoom_re, title=title,
                  zoom_title="pole pair crossing the imaginary axis (Im s > 0)")
    return _finish(fig, path, own)


@_styled
def plot_root_locus(counts, poles, boundaries=None, title: str = "Closed-loop poles as the count grows",
                    *, fig=None, path=None, zoom_re=None, count_symbol: str = "N"):
    """Closed-loop pole trajectories as the added inverter count grows (Figs. 5-10).

    Two panels: the whole picture, and a zoom (upper half-plane) on the
    dominant pole pair, the trajectories that cross the imaginary axis (or
    the pair nearest to it), with the counts labelled along them.

    Parameters
    ----------
    counts : array_like, shape (n,)
        Added inverter counts [-].
    poles : array_like of complex, shape (n, m)
        Closed-loop poles [rad/s], tracked so that each column is one
        continuous trajectory (NaN for a missing pole).
    boundaries : criteria.Boundaries, optional
        Critical counts ``.counts`` and the crossing frequencies
        ``.frequencies`` [Hz]; each is marked on the imaginary axis at
        ``±j 2 pi f`` and labelled ``"N = 19.89 @ 235 Hz"`` (a NaN frequency,
        a class unstable alone, is noted in text).
    title : str
        Title naming the case.
    fig : matplotlib Figure, optional
        An empty figure to draw into.
    path : str or Path, optional
        Save the figure there as a PNG at :data:`DPI`.
    zoom_re : (float, float), optional
        Real-part window of the zoom [1/s] (default: from the dominant trajectories).
    count_symbol : str, default "N"
        Name of the count in labels (e.g. ``"N3"``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = _real_1d("counts", counts, "-")
    p = _complex_2d("poles", poles, n.size)
    fig, own = _figure(fig, (13, 6.0))
    positive = n[n > 0]
    c_lo = positive.min() if positive.size else 1.0
    c_hi = max(n.max(), c_lo * 1.0001)
    log = c_hi / c_lo > 20
    norm = mcolors.LogNorm(c_lo, c_hi) if log else mcolors.Normalize(n.min(), c_hi)
    marks, notes = [], []
    if boundaries is not None:
        for k, (cnt, f) in enumerate(zip(boundaries.counts, boundaries.frequencies)):
            if np.isfinite(f):
                marks.append((f"{count_symbol} = {cnt:.2f} @ {_fmt_freq(f)}", float(f),
                              "stability boundary" if not marks else None))
            else:
                notes.append(f"{count_symbol} = {cnt:.2f}: class unstable alone (differential modes)")
    if log:
        ticks = [m * 10.0 ** k for k in range(int(np.floor(np.log10(c_lo))), int(np.ceil(np.log10(c_hi))) + 1)
                 for m in (1, 3)]
    else:
        ticks = list(np.linspace(n.min(), n.max(), 5))
    _locus_figure(fig, np.maximum(n, c_lo), p, norm=norm, cmap="viridis",
                  cbar_label=f"added inverter count {count_symbol} [-]",
                  start_label=f"{count_symbol} = {n[0]:.3g} (start)", marks=marks, notes=notes,
                  ticks=ticks, tick_label=lambda v: f"{count_symbol} = {v:g}", zoom_re=zoom_re,
                  title=title, zoom_title="dominant pole pair near the imaginary axis (Im s > 0)")
    return _finish(fig, path, own)


# --------------------------------------------------------------------------- impedance ratio
def _td_values(ds, dim):
    if "Td" in ds.coords and ds["Td"].dims == (dim,):          # NaN: a scanned class
        return [float(v) if math.isfinite(float(v)) else None for v in ds["Td"].values]
    out = []
    for label in ds[dim].values:
        m = re.match(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(us|µs|ms|s)\b", str(label))
        out.append(float(m.group(1)) * {"us": 1e-6, "µs": 1e-6, "ms": 1e-3, "s": 1.0}[m.group(2)]
                   if m else None)
    return out


#: Window of the phase difference [deg]: 180 deg (the point -1) in its middle, and the
#: differences just below 0 of a non-passive plant against an inductive grid kept below
#: 0 instead of wrapping to 360.
PHASE_WINDOW = (-90.0, 270.0)


def _in_window(deg):
    lo, hi = PHASE_WINDOW
    return np.mod(np.asarray(deg, dtype=float) - lo, hi - lo) + lo


def _phase_diff(Zg, Zl):
    """``arg Z_grid - arg Z_load`` in :data:`PHASE_WINDOW` [deg]: 180 deg is the point -1
    of ``Z_grid/Z_load``."""
    return _in_window(np.degrees(np.angle(Zg) - np.angle(Zl)))


def _break_wraps(f, deg):
    """``(f, deg)`` with a NaN between samples where a phase kept in a 360 deg window
    wraps (a jump of more than 180 deg), so that no vertical line joins the two edges
    of the window: the curve leaves at one edge and comes back at the other."""
    f = np.asarray(f, dtype=float)
    deg = np.asarray(deg, dtype=float)
    with np.errstate(invalid="ignore"):
        jump = np.nonzero(np.abs(np.diff(deg)) > 180.0)[0] + 1
    return np.insert(f, jump, np.nan), np.insert(deg, jump, np.nan)


def _crossings(f, a, b):
    """Frequencies where ``|a| = |b|`` on the sampled arrays (log-linear interpolation) [Hz]."""
    g = np.log(np.abs(a)) - np.log(np.abs(b))
    i = np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]
    t = g[i] / (g[i] - g[i + 1])
    return list(np.exp(np.log(f[i]) + t * (np.log(f[i + 1]) - np.log(f[i]))))


@_styled
def plot_bode_atlas(sweep_ds, boundary_loads=None,
                    title: str = "Inverter admittances and the impedance ratio", *, fig=None, path=None,
                    band=None):
    """Bode atlas of an admittance sweep and the impedance-ratio picture (eqs. 12-15).

    Panels: ``|Y_pv|`` [dB S] and its phase [deg] for each inverter class;
    then, when ``boundary_loads`` is given, ``|Z_grid|`` against the
    aggregated plant impedance ``|Z_load| = |1 / sum N_k Y_pv,k|`` [dB Ohm]
    and their phase difference ``arg Z_grid - arg Z_load`` in the 360 deg window
    :data:`PHASE_WINDOW` (-90..270 deg, 180 deg is the critical point). A phase
    that wraps at a window's edge is broken there, never joined by a vertical
    line. Where the magnitudes meet, a vertical line and the phase difference
    there are marked.

    Scanned classes are drawn like model classes where they are known (NaN
    outside a scan's band leaves a gap); with ``band`` the frequencies outside
    it are shaded on every panel, dashed vertical lines mark its edges and the
    legend says ``"scan band a..b Hz"``.

    Parameters
    ----------
    sweep_ds : xarray.Dataset
        From :func:`impedance.sweep` (or :func:`studies.atlas.atlas_responses`):
        ``Y_pv`` (inverter, frequency), ``Z_grid`` (frequency), per-inverter
        coordinate ``Td`` [s] (NaN for a scanned class: its label names it),
        ``frequency`` [Hz].
    boundary_loads : list of dict, optional
        Each ``{"label": str, "Z_load": complex array on sweep_ds.frequency
        [Ohm], "frequency_cross": float [Hz] or None}``, computed by the
        caller; with ``None`` the crossings are read off the sampled arrays.
    title : str
        Title naming the case.
    fig : matplotlib Figure, optional
    path : str or Path, optional
    band : (float, float), optional
        ``(f_min, f_max)`` [Hz] of the scans behind the verdicts.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if band is not None:
        band = tuple(float(x) for x in band)
        if len(band) != 2 or not (0 < band[0] < band[1]) or not math.isfinite(band[1]):
            raise PVHostingError(f"band must be (f_min, f_max) [Hz] with 0 < f_min < f_max, got {band!r}")
    for name in ("Y_pv", "Z_grid"):
        if name not in sweep_ds:
            raise PVHostingError(f"sweep_ds must hold {name!r} (an impedance.sweep Dataset)")
    f = np.asarray(sweep_ds["frequency"].values, dtype=float)
    loads = list(boundary_loads or [])
    for k, load in enumerate(loads):
        if "Z_load" not in load or np.shape(load["Z_load"]) != f.shape:
            raise PVHostingError(f"boundary_loads[{k}]['Z_load'] must be a complex array of shape "
                             f"{f.shape} (on sweep_ds.frequency) [Ohm]")
    fig, own = _figure(fig, (11.5, 10.5 if loads else 6.5))
    axes = fig.subplots(4 if loads else 2, 1, sharex=True,
                        gridspec_kw={"height_ratios": [1.2, 1, 1.2, 1] if loads else [1.2, 1]})
    _margins(fig, left=0.95, right=2.75, bottom=0.6, top=0.8, hspace=0.3)
    outside = dict(loc="upper left", bbox_to_anchor=(1.025, 1.0), borderaxespad=0.0)
    Y = np.asarray(sweep_ds["Y_pv"].values)
    labels = [str(v) for v in sweep_ds["inverter"].values]
    tds = _td_values(sweep_ds, "inverter")
    for i, (lbl, Td) in enumerate(zip(labels, tds)):
        color = delay_color(Td) if Td is not None else f"C{i}"
        name = f"Td = {_us(Td)}" if Td is not None else lbl
        axes[0].semilogx(f, 20 * np.log10(np.abs(Y[i])), color=color, label=name)
        axes[1].semilogx(*_break_wraps(f, np.degrees(np.angle(Y[i]))), color=color, label=name)
    axes[0].set_ylabel("|Y_pv| [dB S]")
    axes[0].set_title("Norton admittance of one inverter, Y_pv (eq. 7)")
    axes[0].legend(**outside)
    axes[1].set_ylabel("arg Y_pv [deg]")
    axes[1].set_ylim(-190, 190)
    axes[1].set_yticks([-180, -90, 0, 90, 180])
    for y in (-90, 90):
        axes[1].axhline(y, color="k", ls="--", lw=0.8)
    axes[1].text(0.01, 0.97, "|arg Y_pv| > 90°: not passive", transform=axes[1].transAxes,
                 va="top", fontsize=8.5, color="0.3")
    if loads:
        Zg = np.asarray(sweep_ds["Z_grid"].values)
        ax_m, ax_p = axes[2], axes[3]
        ax_m.semilogx(f, 20 * np.log10(np.abs(Zg)), color="k", lw=2, label="|Z_grid|")
        for k, load in enumerate(loads):
            color = _LOAD_COLORS[k % len(_LOAD_COLORS)]
            Zl = np.asarray(load["Z_load"], dtype=complex)
            label = str(load.get("label", f"load {k + 1}"))
            ax_m.semilogx(f, 20 * np.log10(np.abs(Zl)), color=color, label=f"|Z_load|, {label}")
            dphi = _phase_diff(Zg, Zl)
            fc = load.get("frequency_cross")
            marks = [float(fc)] if fc is not None and np.isfinite(fc) else _crossings(f, Zg, Zl)
            at_marks = []
            known = np.isfinite(dphi)                  # a scan's band only
            for fx in marks:
                at = float(np.interp(np.log(fx), np.log(f[known]),
                                     np.unwrap(np.radians(dphi[known]))))
                at = float(_in_window(np.degrees(at)))
                at_marks.append(f"{_fmt_freq(fx)}: Δφ = {at:.2f}°")
                for ax in (ax_m, ax_p):
                    ax.axvline(fx, color=color, ls=":", lw=1.3)
                ax_p.plot(fx, at, "o", color=color, ms=6, mec="k")
            # the phase difference where the magnitudes meet goes into the legend, beside the
            # axes: annotations of nearby crossings overlapped each other and the curves
            ax_p.semilogx(*_break_wraps(f, dphi), color=color,
                          label="\n".join([label] + at_marks))
        ax_m.set_ylabel("magnitude [dB Ω]")
        ax_m.set_title("impedance ratio: grid Z_grid against the plant Z_load = 1 / Σ N_k Y_pv,k")
        ax_m.legend(**outside)
        ax_p.axhline(180.0, color="k", ls="--", lw=1.0)
        ax_p.text(0.01, 0.03, "180°: Z_grid/Z_load at −1", transform=ax_p.transAxes,
                  fontsize=8.5, color="0.3")
        ax_p.set_ylim(*PHASE_WINDOW)
        ax_p.set_yticks(np.arange(PHASE_WINDOW[0], PHASE_WINDOW[1] + 1, 90.0))
        ax_p.set_ylabel("arg Z_grid − arg Z_load [deg]")
        ax_p.legend(**outside, title="at |Z_grid| = |Z_load|", fontsize=8)
    axes[-1].set_xlabel("frequency [Hz]")
    axes[-1].set_xlim(f[0], f[-1])
    if band is not None:
        _mark_band(axes, band, f[0], f[-1])
    fig.suptitle(title)
    return _finish(fig, path, own)


def _mark_band(axes, band, f0, f1):
    """Shade the frequencies outside ``band`` and draw its edges on every panel; name it
    in the first panel's legend (beside the axes)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    lo, hi = band
    for ax in axes:
        for a, b in ((f0, lo), (hi, f1)):
            if b > a:
                ax.axvspan(a, b, color="0.5", alpha=0.12, lw=0, zorder=0)
        for x in (lo, hi):
            if f0 <= x <= f1:
                ax.axvline(x, color="0.3", ls="--", lw=1.0, zorder=0.5)
    lg = axes[0].get_legend()
    handles = list(lg.legend_handles) if lg is not None else []
    labels = [t.get_text() for t in lg.get_texts()] if lg is not None else []
    handles += [Line2D([], [], color="0.3", ls="--", lw=1.0),
                Patch(color="0.5", alpha=0.12, lw=0)]
    labels += [band_text(band), "outside the scan band (no data)"]
    axes[0].legend(handles, labels, loc="upper left", bbox_to_anchor=(1.025, 1.0),
                   borderaxespad=0.0)


# --------------------------------------------------------------------------- Nyquist
#: Symmetric-log scale of the Nyquist panels: linear inside |x| < 1 (around -1), logarithmic
#: outside, so that a locus spanning 1e-3 to 1e4 shows whole; the map is monotonic on each
#: axis, so crossings of the real axis and encirclements of -1 are those of the locus.
_NYQ_SCALE = dict(linthresh=1.0, linscale=1.5)


def _slog(x):
    """Monotonic log-compression like the panels' scale (for spacing arrows) [-]."""
    return np.sign(x) * np.log10(1.0 + np.abs(x))


def _arrows(ax, z, window, color, reverse=False, count=3, compress=False):
    """Direction arrows on the part of the locus ``z`` inside ``window`` (x0, x1, y0, y1),
    spaced evenly along its length (measured after :func:`_slog` when ``compress``)."""
    x0, x1, y0, y1 = window
    inside = np.nonzero((z.real > x0) & (z.real < x1) & (z.imag > y0) & (z.imag < y1))[0]
    inside = inside[inside < z.size - 1]
    if inside.size < 2:
        return
    zz = _slog(z.real) + 1j * _slog(z.imag) if compress else z
    seg = np.abs(np.diff(zz))[inside]
    s = np.cumsum(seg)
    for q in np.linspace(0, 1, count + 2)[1:-1]:
        i = inside[min(np.searchsorted(s, q * s[-1]), inside.size - 1)]
        a, b = (z[i + 1], z[i]) if reverse else (z[i], z[i + 1])
        if a == b:
            continue
        ax.annotate("", xy=(b.real, b.imag), xytext=(a.real, a.imag),
                    arrowprops=dict(arrowstyle="-|>", color=color, lw=1.2, mutation_scale=14))


def _nyquist_detail(ax, branches, colors, scale, closest, z_close, at):
    """Inset magnifying the loci around -1 (a different scale on each axis).

    ``at = (branch, index)`` of the closest approach; the vertical scale is
    that of the stretch of this branch around it that stays in the inset's
    horizontal window. The inset sits to the right of the panel.
    """
    hx = 3 * scale
    z = branches[at[0]]
    inside = (z.real > -1 - hx) & (z.real < -1 + hx)
    a = b = at[1]
    while a > 0 and inside[a - 1]:
        a -= 1
    while b < z.size - 1 and inside[b + 1]:
        b += 1
    im = np.max(np.abs(z.imag[a:b + 1]))
    hy = float(np.clip(1.3 * im, 3 * closest, hx))
    # beside the panel (room is left for it): inside, it covered parts of the loci
    ins = ax.inset_axes([1.17, 0.08, 0.5, 0.5])
    for z, c in zip(branches, colors):
        ins.plot(z.real, z.imag, color=c, lw=1.4)
        ins.plot(z.real, -z.imag, color=c, lw=1.0, ls="--")
        _arrows(ins, z, (-1 - hx, -1 + hx, -hy, hy), c, count=1)
        _arrows(ins, np.conj(z), (-1 - hx, -1 + hx, -hy, hy), c, reverse=True, count=1)
    ins.plot(-1, 0, marker="+", color="tab:red", ms=10, mew=2, ls="none", zorder=5)
    ins.plot([-1, z_close.real], [0, z_close.imag], color="tab:red", lw=1, ls=":")
    ins.plot(z_close.real, z_close.imag, "o", ms=4, mfc="none", mec="tab:red")
    ins.axhline(0.0, color="0.5", lw=0.6)
    ins.set_xlim(-1 - hx, -1 + hx)
    ins.set_ylim(-hy, hy)
    ins.tick_params(labelsize=7)
    ins.xaxis.set_major_locator(MaxNLocator(3))
    ins.xaxis.set_major_formatter(FuncFormatter(_near_minus_one))   # no offset text
    ins.set_title("detail near −1\n(linear, axes not to scale)", fontsize=7.5)
    ins.set_facecolor("white")
    for k in ("xaxis", "yaxis"):
        getattr(ins, k).get_offset_text().set_fontsize(7)
    return ins


def _near_minus_one(x, _pos=None) -> str:
    """A tick of the detail near −1 as an offset from it: ``−1``, ``−1+2e-04``, ``−1−0.003``
    (matplotlib's own offset text read "1e-4-1")."""
    d = x + 1.0
    if abs(d) < 1e-12 * max(1.0, abs(x)):
        return "−1"
    return f"−1{'+' if d > 0 else '−'}{abs(d):.2g}"


def _verdict_color(verdict):
    pop = getattr(verdict, "population", ())
    if pop and len(pop) == 1:
        Td = getattr(pop[0][0], "Td", None)            # a scan has none
        if Td is not None and math.isfinite(Td):
            return delay_color(Td)
    return "0.15"


_UNDECIDED_COLOR = "darkorange"


def _verdict_words(v):
    """``(title lines, colour)`` of a verdict: stable / unstable / undecided, and for a
    band-limited verdict its band."""
    if v.stable is None:
        word, color = "undecided", _UNDECIDED_COLOR
    else:
        word, color = ("stable", _STABLE_COLOR) if v.stable else ("unstable", _UNSTABLE_COLOR)
    band = getattr(v, "band", None)
    if band is not None:
        word += f" (band-limited, {band[0]:.6g}..{band[1]:.6g} Hz)"
    if v.encirclements is None:
        count = "crossings left of −1 ambiguous: scan more densely"
    else:
        count = (f"E = {v.encirclements} clockwise encirclement(s) of −1"
                 + (" (band, mirrored)" if band is not None else "")
                 + f", Z = {v.closed_loop_rhp_poles}")
    return word, count, color


def _symlog_ticks(R):
    """Major ticks 0, ±1, ±10, ... up to ``R`` with plain labels (no mathtext)."""
    k = int(round(math.log10(R)))
    pos = [10.0 ** e for e in range(0, k + 1)]
    return [-v for v in pos[::-1]] + [0.0] + pos


def _tick_text(v):
    a = abs(v)
    if a < 1e3:
        t = f"{a:g}"
    else:
        t = f"1e{int(round(math.log10(a)))}"
    return ("−" if v < 0 else "") + t


#: Definition printed under the Nyquist atlas's title.
NYQUIST_DEFINITION = ("L = Z_g · Σ N_k Y_pv,k: grid impedance times the summed Norton admittances "
                      "of the inverters (1 + L: denominator of eq. 10 times Z_g).\n"
                      "Z = E + P: closed-loop poles in the right half-plane (E clockwise "
                      "encirclements of −1, P open-loop right-half-plane poles; N is the "
                      "inverter count).")

#: The third line under the title when a verdict is band-limited (from scans).
BAND_DEFINITION = ("Band-limited (scans): the loci over the scan band only, not closed; E counts "
                   "their crossings of the real axis left of −1, mirrored to ω < 0.")


@_styled
def plot_nyquist_atlas(entries, title: str = "Minor-loop gain L = Z_g · Σ N_k Y_pv,k",
                       *, fig=None, path=None, ncols: int = 2):
    """Nyquist loci of the minor-loop gain, one panel per verdict.

    Each panel shows ``L(j w)`` for positive frequencies (solid, with arrows
    towards higher frequency) and its mirror for negative ones (dashed) on
    symmetric-log axes (linear for ``|Re|, |Im| < 1``, logarithmic beyond,
    the same on both axes, so the whole locus shows and each crossing of the
    real axis keeps its side of -1), the unit circle and the closest approach
    to -1. Where the loci pass close to -1 an inset shows that neighbourhood
    on linear axes. A legend below the panels names the line styles; each
    panel's title gives its verdict, the clockwise encirclements of -1, the
    closed-loop right-half-plane poles ``Z = E + P`` (``E`` encirclements, ``P``
    open-loop right-half-plane poles; ``N`` is always an inverter count) and the
    closest approach.

    A band-limited verdict (:class:`criteria.bandlimited.BandVerdict`, from
    scans) is drawn over its band only, never closed: its loci's end points
    are marked (a square at the band's lowest frequency, a triangle at its
    highest) and the title says "band-limited" with the band, and
    "undecided" when the data leave a crossing ambiguous.

    Parameters
    ----------
    entries : sequence of (str, NyquistVerdict)
        A label naming the case (e.g. ``"N = 21"``) and its verdict
        (``.frequency`` [Hz], ``.L``, ``.stable``, ``.encirclements``,
        ``.closest_approach``, ``.closest_frequency`` [Hz]). A
        :class:`criteria.GeneralizedVerdict` or a band-limited verdict
        (``.eigenloci``) draws each characteristic locus; a band-limited one
        (``.band``) may have ``stable`` and ``encirclements`` None (undecided).
    title : str
    fig : matplotlib Figure, optional
    path : str or Path, optional
    ncols : int, default 2
        Panels per row.

    Returns
    -------
    matplotlib.figure.Figure
    """
    entries = list(entries)
    if not entries:
        raise PVHostingError("entries must hold at least one (label, verdict) pair")
    if isinstance(ncols, bool) or not isinstance(ncols, int) or ncols < 1:
        raise PVHostingError(f"ncols must be a positive integer, got {ncols!r}")
    ncols = min(ncols, len(entries))
    nrows = math.ceil(len(entries) / ncols)
    side, gap_x, left, right = 4.3, 3.75, 0.85, 0.3     # gap_x holds the detail inset
    head, foot, top, bottom = 0.85, 0.55, 0.95, 0.5     # panel title, x label, suptitle, legend
    banded = any(getattr(v, "band", None) is not None for _, v in entries)
    if banded:
        bottom = 0.8                                     # two legend rows (band end markers)
        top = 1.1                                        # a third line of definition
    W = left + right + ncols * side + ncols * gap_x - 0.6
    H = top + bottom + nrows * (head + side + foot)
    fig, own = _figure(fig, (math.ceil(W * 10) / 10, math.ceil(H * 10) / 10))   # whole pixels
    W, H = fig.get_size_inches()
    axes = []
    for r in range(nrows):
        for c in range(ncols):
            x = left + c * (side + gap_x)
            y = H - top - r * (head + side + foot) - head - side
            axes.append(fig.add_axes([x / W, y / H, side / W, side / H]))
    theta = np.linspace(0, TWO_PI, 400)
    for ax, (label, v) in zip(axes, entries):
        f = np.asarray(v.frequency, dtype=float)
        if hasattr(v, "eigenloci"):
            loci = np.asarray(v.eigenloci, dtype=complex)
            loci = loci.reshape(f.size, -1)
            dist = np.abs(1 + loci)
            i, j = np.unravel_index(np.nanargmin(dist), dist.shape)
            closest, f_close, z_close = float(dist[i, j]), float(f[i]), loci[i, j]
            at = (int(j), int(i))
            branches = [loci[:, k] for k in range(loci.shape[1])]
        else:
            L = np.asarray(v.L, dtype=complex)
            closest, f_close = float(v.closest_approach), float(v.closest_frequency)
            at = (0, int(np.argmin(np.abs(f - f_close))))
            z_close = L[at[1]]
            branches = [L]
        pts = np.concatenate(branches)
        pts = pts[np.isfinite(pts)]
        big = max(2.0, float(np.max(np.abs(np.concatenate([pts.real, pts.imag])))) if pts.size else 2.0)
        R = 10.0 ** math.ceil(math.log10(1.05 * big))
        window = (-R, R, -R, R)
        color = _verdict_color(v)
        colors = [color if len(branches) == 1 else f"C{k}" for k in range(len(branches))]
        ax.set_xscale("symlog", **_NYQ_SCALE)
        ax.set_yscale("symlog", **_NYQ_SCALE)
        ax.plot(np.cos(theta), np.sin(theta), color="0.55", lw=0.9, ls="-.", label="|L| = 1")
        for k, (z, c) in enumerate(zip(branches, colors)):
            ax.plot(z.real, z.imag, color=c, lw=1.6, label="ω > 0" if k == 0 else None)
            ax.plot(z.real, -z.imag, color=c, lw=1.1, ls="--", label="ω < 0 (mirror)" if k == 0 else None)
            _arrows(ax, z, window, c, compress=True)
            _arrows(ax, np.conj(z), window, c, reverse=True, count=2, compress=True)
        if getattr(v, "band", None) is not None:          # the loci end where the data end
            for k, (z, c) in enumerate(zip(branches, colors)):
                ax.plot(z[0].real, z[0].imag, "s", ms=6, mfc="white", mec=c, mew=1.5, zorder=6,
                        label=f"locus at {_fmt_freq(f[0])} (band start)" if k == 0 else None)
                ax.plot(z[-1].real, z[-1].imag, "^", ms=7, mfc=c, mec="k", mew=0.8, zorder=6,
                        label=f"locus at {_fmt_freq(f[-1])} (band end)" if k == 0 else None)
        ax.plot(-1, 0, marker="+", color="tab:red", ms=14, mew=2.5, ls="none", zorder=5,
                label="critical point −1")
        ax.plot([-1, z_close.real], [0, z_close.imag], color="tab:red", lw=1, ls=":")
        ax.plot(z_close.real, z_close.imag, "o", ms=5, mfc="none", mec="tab:red",
                label="closest approach to −1")
        ax.axhline(0.0, color="0.5", lw=0.6, zorder=0)
        ax.set_xlim(-R, R)
        ax.set_ylim(-R, R)
        ticks = _symlog_ticks(R)
        from matplotlib.ticker import FixedFormatter, FixedLocator, NullLocator
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(FixedLocator(ticks))
            axis.set_major_formatter(FixedFormatter([_tick_text(t) for t in ticks]))
            axis.set_minor_locator(NullLocator())
        ax.tick_params(axis="x", labelrotation=90, labelsize=8)
        ax.tick_params(axis="y", labelsize=8)
        cross = [abs(c[-2] + 1) if len(c) == 4 else abs(c[1] + 1)     # (locus, f, re, sign)
                 for c in getattr(v, "crossings", ())]
        scale = max([closest] + ([min(cross)] if cross else []))
        if 0 < scale < 0.1:
            _nyquist_detail(ax, branches, colors, scale, closest, z_close, at)
        ax.set_xlabel("Re L(jω) [-] (log beyond ±1)")
        ax.set_ylabel("Im L(jω) [-] (log beyond ±1)")
        verdict, count, tcolor = _verdict_words(v)
        ax.set_title(f"{label}: {verdict}\n{count}\nmin |1 + L| = {closest:.3g} at "
                     f"{_fmt_freq(f_close)}", color=tcolor, fontsize=10)
    for ax in axes[len(entries):]:
        ax.set_visible(False)
    handles, labels = [], []
    for ax in axes[:len(entries)]:                    # band end markers may be in some panels only
        for h, lb in zip(*ax.get_legend_handles_labels()):
            if lb not in labels:
                handles.append(h)
                labels.append(lb)
    fig.legend(handles, labels, loc="lower center", ncol=len(labels) if len(labels) <= 5 else 4,
               frameon=False,
               bbox_to_anchor=(0.5, 0.05 / H), borderaxespad=0.0)
    fig.suptitle(title, y=1 - 0.12 / H, va="top")
    fig.text(0.5, 1 - 0.45 / H, NYQUIST_DEFINITION + ("\n" + BAND_DEFINITION if banded else ""),
             ha="center", va="top", fontsize=8.5, color="0.25")
    return _finish(fig, path, own)


# --------------------------------------------------------------------------- Table II
@_styled
def plot_hosting_chart(Td, lower, upper, rating: float = 500e3, paper=None,
                       title: str = "Stable inverter counts against the digital delay",
                       *, ax=None, path=None, count_symbol: str = "N"):
    """Stable and unstable inverter counts against the delay (Table II as a chart).

    Parameters
    ----------
    Td : array_like, shape (n,)
        Total digital delays [s].
    lower, upper : array_like, shape (n,)
        First and second critical counts [-] (NaN where none): the plant is
        unstable for ``lower < N < upper``; the band between them is shaded
        (up to the top of the chart where only ``lower`` exists).
    rating : float, default 500e3
        Rated power of one inverter [W], for the capacity axis in MW.
    paper : sequence of (Td [s], lower, upper), optional
        Published points, marked with distinct markers.
    title : str
    ax : matplotlib Axes, optional
    path : str or Path, optional
    count_symbol : str, default "N"

    Returns
    -------
    matplotlib.figure.Figure
    """
    Td = _real_1d("Td", Td, "s")
    lo = _real_1d("lower", lower, "-")
    hi = _real_1d("upper", upper, "-")
    if lo.shape != Td.shape or hi.shape != Td.shape:
        raise PVHostingError(f"lower and upper must have the shape of Td {Td.shape}, "
                         f"got {lo.shape} and {hi.shape}")
    if not (isinstance(rating, (int, float)) and math.isfinite(rating) and rating > 0):
        raise PVHostingError(f"rating must be positive [W], got {rating!r}")
    fig, ax, own = _axes(ax, (8, 6.6))
    if own:
        _margins(fig, left=0.85, right=0.9, bottom=1.3, top=0.45)
    order = np.argsort(Td)
    x, lo, hi = Td[order] * 1e6, lo[order], hi[order]
    pts = list(paper or [])
    finite = np.concatenate([lo[np.isfinite(lo)], hi[np.isfinite(hi)],
                             np.array([v for p in pts for v in p[1:]], dtype=float)])
    finite = finite[np.isfinite(finite) & (finite > 0)]
    y_min = finite.min() / 2 if finite.size else 0.5
    y_max = finite.max() * 2.5 if finite.size else 10.0
    top = np.where(np.isfinite(hi), hi, y_max)
    band = np.isfinite(lo)
    ax.fill_between(x, lo, top, where=band, color=_UNSTABLE_COLOR, alpha=0.15, lw=0,
                    label="unstable band", interpolate=False)
    ax.plot(x, lo, "-o", color="tab:blue", ms=4, label="first critical count (stability lost)")
    ax.plot(x, hi, "-s", color="tab:purple", ms=4, label="second critical count (stability regained)")
    markers = []
    for Tp, pl, pu in pts:
        markers.append((Tp * 1e6, pl, pu))
    if markers:
        mx = np.array(markers, dtype=float)
        ax.plot(mx[:, 0], mx[:, 1], "v", ms=9, mfc="none", mec="k", mew=1.5, ls="none",
                label="published, lower bound")
        ax.plot(mx[:, 0], mx[:, 2], "^", ms=9, mfc="none", mec="k", mew=1.5, ls="none",
                label="published, upper bound")
    ax.set_yscale("log")
    ax.set_ylim(y_min, y_max)
    ax.set_xlabel("total digital delay Td [µs]")
    ax.set_ylabel(f"inverter count {count_symbol} [-]")
    ax.set_title(title)
    sec = ax.secondary_yaxis("right", functions=(lambda n: n * rating / 1e6,
                                                 lambda mw: mw * 1e6 / rating))
    from matplotlib.ticker import FuncFormatter, NullFormatter
    sec.yaxis.set_major_formatter(FuncFormatter(_plain_log_label))
    sec.yaxis.set_minor_formatter(NullFormatter())
    sec.set_ylabel(f"plant capacity {count_symbol} × {rating / 1e3:g} kW [MW]")
    ax.text(0.02, 0.03, "stable", transform=ax.transAxes, fontsize=10, color="tab:green",
            fontweight="bold")
    ax.text(0.02, 0.96, "stable" if np.all(np.isfinite(hi[band])) else "",
            transform=ax.transAxes, fontsize=10, color="tab:green", fontweight="bold", va="top")
    # below the axes: inside, every corner holds the band or a curve
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2, fontsize=8, frameon=False,
              borderaxespad=0.0)
    return _finish(fig, path, own)


# --------------------------------------------------------------------------- Figs. 11-16
#: Axis names in words of the simulated variables.
_WORDS = {"i_s": "grid-side current", "i_s_deviation": "grid-side current deviation",
          "u_bus": "bus voltage"}


@_styled
def plot_waveforms(ds, title: str | None = None, *, fig=None, path=None, variable: str = "i_s"):
    """Simulated grid-side currents of each class against time (Figs. 11-16).

    Parameters
    ----------
    ds : xarray.Dataset
        A simulation Dataset: coordinate ``elapsed_time`` [s]; ``i_s`` with
        dims ``(class, elapsed_time)`` [A]; optional ``u_bus`` (elapsed_time) [V], drawn in an
        extra panel. Per-class coordinates ``Td`` [s] and ``count`` [-] are
        used in labels when present. ``attrs["verdict"]`` (a string) and
        ``attrs["case"]`` go into the title.
    title : str, optional
        Title naming the case (default ``attrs["case"]`` or a generic one).
    fig : matplotlib Figure, optional
    path : str or Path, optional
    variable : str, default "i_s"

    Returns
    -------
    matplotlib.figure.Figure
    """
    if variable not in ds or "elapsed_time" not in ds.coords:
        raise PVHostingError(f"ds must hold {variable!r} over the coordinate 'elapsed_time' [s]")
    da = ds[variable]
    if da.ndim == 1:
        da = da.expand_dims("class")
    dim = [d for d in da.dims if d != "elapsed_time"]
    if len(dim) != 1:
        raise PVHostingError(f"{variable} must have dims (class, elapsed_time), got {da.dims}")
    dim = dim[0]
    da = da.transpose(dim, "elapsed_time")
    t_ms = np.asarray(ds["elapsed_time"].values, dtype=float) * 1e3
    has_u = "u_bus" in ds
    n_cls = da.sizes[dim]
    fig, own = _figure(fig, (9, 2.3 * (n_cls + has_u) + 1.0))
    axes = np.atleast_1d(fig.subplots(n_cls + has_u, 1, sharex=True, squeeze=False)).ravel()
    _margins(fig, left=0.95, right=0.25, bottom=0.55, top=0.8, hspace=0.32)
    labels = [str(v) for v in da[dim].values] if dim in da.coords else [str(i) for i in range(n_cls)]
    tds = _td_values(ds, dim) if dim in ds.coords else [None] * n_cls
    counts = ([float(v) for v in ds["count"].values]
              if "count" in ds.coords and ds["count"].dims == (dim,) else [None] * n_cls)
    units = da.attrs.get("units", "A")
    long = da.attrs.get("long_name", "grid-side current")
    for i, ax in enumerate(axes[:n_cls]):
        Td = tds[i]
        color = delay_color(Td) if Td is not None else f"C{i}"
        name = f"Td = {_us(Td)}" if Td is not None else labels[i]
        if counts[i] is not None:
            name += f", N = {counts[i]:g}"
        ax.plot(t_ms, np.asarray(da.values[i], dtype=float), color=color, lw=1.0, label=name)
        ax.set_ylabel(f"{_WORDS.get(variable, long)} [{units}]", fontsize=9)
        ax.legend(**_LEGEND_ABOVE)
    if has_u:
        u = ds["u_bus"]
        axes[-1].plot(t_ms, np.asarray(u.values, dtype=float).reshape(-1), color="0.2", lw=1.0,
                      label=u.attrs.get("long_name", "bus voltage"))
        axes[-1].set_ylabel(f"{_WORDS['u_bus']} [{u.attrs.get('units', 'V')}]", fontsize=9)
        axes[-1].legend(**_LEGEND_ABOVE)
    axes[-1].set_xlabel("time [ms]")
    axes[-1].set_xlim(t_ms[0], t_ms[-1])
    axes[0].set_title(long, loc="left")
    head = title or str(ds.attrs.get("case", "Simulated grid-side current"))
    verdict = ds.attrs.get("verdict")
    if isinstance(verdict, str) and verdict:
        head += f" — {verdict}"
    fig.suptitle(head)
    return _finish(fig, path, own, decimate=False)   # dense oscillations: Agg simplifies them
