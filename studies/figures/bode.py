"""The Bode atlas: each class's Norton admittance, and the impedance-ratio picture of
the grid against the aggregated plant at the boundaries (eqs. 12-15)."""

from __future__ import annotations

import math

import numpy as np

from impedance.errors import PVHostingError

from ..populations import band_text
from .style import delay_color, delay_text, delays_of, figure_or_new, finish, frequency_text, \
    set_margins, styled

__all__ = ["plot_bode_atlas", "PHASE_WINDOW"]


# Aggregated loads of the impedance-ratio picture: a palette apart from the delay classes.
_LOAD_COLORS = ("tab:brown", "tab:pink", "teal", "tab:olive", "darkgoldenrod", "tab:cyan")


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


@styled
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
    fig, own = figure_or_new(fig, (11.5, 10.5 if loads else 6.5))
    axes = fig.subplots(4 if loads else 2, 1, sharex=True,
                        gridspec_kw={"height_ratios": [1.2, 1, 1.2, 1] if loads else [1.2, 1]})
    set_margins(fig, left=0.95, right=2.75, bottom=0.6, top=0.8, hspace=0.3)
    outside = dict(loc="upper left", bbox_to_anchor=(1.025, 1.0), borderaxespad=0.0)
    Y = np.asarray(sweep_ds["Y_pv"].values)
    labels = [str(v) for v in sweep_ds["inverter"].values]
    tds = delays_of(sweep_ds, "inverter")
    for i, (lbl, Td) in enumerate(zip(labels, tds)):
        color = delay_color(Td) if Td is not None else f"C{i}"
        name = f"Td = {delay_text(Td)}" if Td is not None else lbl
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
                at_marks.append(f"{frequency_text(fx)}: Δφ = {at:.2f}°")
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
    return finish(fig, path, own)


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
