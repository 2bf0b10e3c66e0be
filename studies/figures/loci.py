"""Root-locus figures: poles of one inverter as its delay grows (Fig. 4) and closed-loop
poles as an added count grows (Figs. 5-10). They draw tracked poles computed elsewhere
(:func:`criteria.poles.root_locus`, :func:`studies.atlas.delay_locus_data`)."""

from __future__ import annotations

import numpy as np
from matplotlib import colors as mcolors

from impedance.errors import PVHostingError

from .style import delay_text, figure_or_new, finish, frequency_text, real_1d, set_margins, \
    styled

__all__ = ["plot_delay_locus", "plot_root_locus"]

TWO_PI = 2 * np.pi


def _freq_unit(max_hz: float):
    """(divisor, unit) showing frequencies up to ``max_hz`` [Hz] with small numbers."""
    return (1e3, "kHz") if max_hz >= 2e3 else (1.0, "Hz")


def _complex_2d(name, values, n):
    a = np.asarray(values, dtype=complex)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] != n:
        raise PVHostingError(f"{name} must be a complex array of shape ({n}, m) [rad/s], "
                         f"got shape {np.shape(values)}")
    return a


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
    set_margins(fig, left=0.8, right=1.15, bottom=1.05, top=0.75, wspace=0.2)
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


@styled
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
        Save the figure there as a PNG at :data:`~studies.figures.style.DPI`.
    zoom_re : (float, float), optional
        Real-part window of the zoom [1/s] (default: from the crossing pair).

    Returns
    -------
    matplotlib.figure.Figure
    """
    Td = real_1d("Td", Td, "s")
    p = _complex_2d("poles", poles, Td.size)
    fig, own = figure_or_new(fig, (13, 6.0))
    us = Td * 1e6
    marks = []
    if limit is not None:
        marks.append((f"Td = {limit.Td * 1e6:.1f} µs, {frequency_text(limit.frequency)}",
                      float(limit.frequency), f"delay limit (eq. 11): Td = {delay_text(limit.Td)}"))
    step = 10.0 if us.max() - us.min() > 30 else 5.0
    ticks = np.arange(np.ceil(us.min() / step) * step, us.max() + 1e-9, step)
    _locus_figure(fig, us, p, norm=mcolors.Normalize(us.min(), max(us.max(), us.min() + 1e-9)),
                  cmap="plasma", cbar_label="total digital delay Td [µs]",
                  start_label=f"Td = {us[0]:.3g} µs (start)", marks=marks, notes=[],
                  ticks=ticks, tick_label=lambda v: f"{v:g} µs", zoom_re=zoom_re, title=title,
                  zoom_title="pole pair crossing the imaginary axis (Im s > 0)")
    return finish(fig, path, own)


@styled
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
        Save the figure there as a PNG at :data:`~studies.figures.style.DPI`.
    zoom_re : (float, float), optional
        Real-part window of the zoom [1/s] (default: from the dominant trajectories).
    count_symbol : str, default "N"
        Name of the count in labels (e.g. ``"N3"``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = real_1d("counts", counts, "-")
    p = _complex_2d("poles", poles, n.size)
    fig, own = figure_or_new(fig, (13, 6.0))
    positive = n[n > 0]
    c_lo = positive.min() if positive.size else 1.0
    c_hi = max(n.max(), c_lo * 1.0001)
    log = c_hi / c_lo > 20
    norm = mcolors.LogNorm(c_lo, c_hi) if log else mcolors.Normalize(n.min(), c_hi)
    marks, notes = [], []
    if boundaries is not None:
        for k, (cnt, f) in enumerate(zip(boundaries.counts, boundaries.frequencies)):
            if np.isfinite(f):
                marks.append((f"{count_symbol} = {cnt:.2f} @ {frequency_text(f)}", float(f),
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
    return finish(fig, path, own)
