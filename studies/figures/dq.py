"""Figures of the weak-grid study (dq frame, with a PLL): drawings of results computed
by :mod:`studies.weakgrid`; nothing here calls :mod:`impedance` or :mod:`criteria`.

Axes sit at fixed positions (``fig.add_axes``; no ``tight_layout``), legends
below the panels, clear of the data; units in every axis label.

- :func:`plot_weakgrid_limits` -- the three limits against short-circuit power;
- :func:`plot_dq_bode` -- the four dq admittance entries, stable and unstable case;
- :func:`plot_dq_nyquist` -- eigenloci of the dq return ratio;
- :func:`plot_dq_waveforms` -- simulated d and q currents and the PLL angle.
"""

from __future__ import annotations

import matplotlib
import matplotlib.ticker
import numpy as np

from .style import pyplot_figure, save_png

__all__ = ["plot_weakgrid_limits", "plot_dq_bode", "plot_dq_nyquist", "plot_dq_waveforms",
           "dq_bode_axes", "finish_dq_bode", "DQ_ENTRIES"]

RUN_COLORS = ("tab:blue", "tab:red")       # stable, unstable


def _save(fig, path):
    save_png(fig, path)
    return fig


def _grid_axes(fig, rows, cols, left=0.08, right=0.02, bottom=0.2, top=0.1, hgap=0.06,
               vgap=0.08):
    """Fixed positions, row-major, top row first."""
    w = (1 - left - right - hgap * (cols - 1)) / cols
    h = (1 - bottom - top - vgap * (rows - 1)) / rows
    return [[fig.add_axes([left + c * (w + hgap), 1 - top - (r + 1) * h - r * vgap, w, h])
             for c in range(cols)] for r in range(rows)]


def plot_weakgrid_limits(res, path=None, title="Hosting limits against grid strength"):
    """One panel per delay: power-flow, harmonic and PLL limits [inverters] against Ssc [MVA]."""
    nd = res.delays.size
    fig = pyplot_figure(figsize=(4.2 * nd, 4.6))
    axes = _grid_axes(fig, 1, nd, bottom=0.27, top=0.12)[0]
    x = res.ssc / 1e6
    colors = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.85, res.bandwidths.size))
    for d, ax in enumerate(axes):
        ax.plot(x, res.power_flow, "k--", lw=1.5, label="power-flow limit")
        ax.plot(x, res.harmonic[d], color="0.55", lw=3, label="harmonic boundary (no PLL)")
        for b, bw in enumerate(res.bandwidths):
            ax.plot(x, res.pll[b, d], "o-", ms=4, color=colors[b],
                    label=f"first unstable, PLL {bw:g} Hz")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ticks = [t for t in (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000) if x.min() <= t <= x.max()]
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("short-circuit power at the bus [MVA]")
        ax.set_title(f"Td = {res.delays[d] * 1e6:g} µs", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        if d == 0:
            ax.set_ylabel("count [inverters]")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 3), frameon=False,
               fontsize=9)
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


#: The four entries of a dq matrix: (name, row, column).
DQ_ENTRIES = (("dd", 0, 0), ("dq", 0, 1), ("qd", 1, 0), ("qq", 1, 1))


def dq_bode_axes(fig):
    """The panels of a dq Bode atlas: magnitude and phase of the four entries (rows 0
    and 1, labelled and gridded), and one bottom-left panel for impedances (row 2)."""
    ax = _grid_axes(fig, 3, 4, left=0.07, bottom=0.08, top=0.08, hgap=0.05, vgap=0.1)
    for k, (name, _, _) in enumerate(DQ_ENTRIES):
        ax[0][k].set_title(f"Y_{name}", fontsize=10)
        ax[0][k].set_ylabel("magnitude [S]" if k == 0 else "")
        ax[1][k].set_ylabel("phase [deg]" if k == 0 else "")
        ax[1][k].set_ylim(-180, 180)
        ax[1][k].set_yticks([-180, -90, 0, 90, 180])
        ax[1][k].set_xlabel("dq-frame frequency [Hz]")
    for k in range(1, 4):
        ax[2][k].set_visible(False)
    g = ax[2][0]
    g.set_xlabel("dq-frame frequency [Hz]")
    g.set_ylabel("[Ohm]")
    return ax


def finish_dq_bode(fig, ax, title, anchor=(0.95, 0.12)):
    """Grids, one legend of the entry and impedance panels at ``anchor`` (figure
    coordinates, lower right, clear of the panels) and the title."""
    for row in ax[:2]:
        for a in row:
            a.grid(True, which="both", alpha=0.3)
    g = ax[2][0]
    g.grid(True, which="both", alpha=0.3)
    handles, labels = ax[0][0].get_legend_handles_labels()
    h2, l2 = g.get_legend_handles_labels()
    fig.legend(handles + h2, labels + l2, loc="lower right", bbox_to_anchor=anchor,
               frameon=False, fontsize=10)
    fig.suptitle(title, fontsize=11)


def plot_dq_bode(case, path=None, title="dq admittance"):
    """Magnitude [S] and phase [deg] of Y_dd, Y_dq, Y_qd, Y_qq per run; bottom, |Z_g| [Ohm]
    against |1 / (N Y_qq)|."""
    f = case["frequency"]
    fig = pyplot_figure(figsize=(11, 8))
    ax = dq_bode_axes(fig)
    for r, run in enumerate(case["runs"]):
        c = RUN_COLORS[r % 2]
        lab = f"N = {run['count']} ({'stable' if run['stable'] else 'unstable'})"
        for k, (_, i, j) in enumerate(DQ_ENTRIES):
            y = run["Y"][:, i, j]
            ax[0][k].loglog(f, np.abs(y), color=c, label=lab)
            ax[1][k].semilogx(f, np.degrees(np.angle(y)), color=c)
    g = ax[2][0]
    zg = np.abs(case["grid"].L * 2j * np.pi * (f + 50.0) + case["grid"].R)
    g.loglog(f, zg, "k--", label="|Z_g(j(w + w1))|")
    for r, run in enumerate(case["runs"]):
        g.loglog(f, 1 / np.abs(run["count"] * run["Y"][:, 1, 1]), color=RUN_COLORS[r % 2])
    g.set_title("|Z_g| and |1/(N Y_qq)|", fontsize=10)
    finish_dq_bode(fig, ax, title)
    return _save(fig, path)


def plot_dq_nyquist(case, path=None, title="Eigenloci"):
    """Both eigenvalues of Z_g N Y(jw) [-], w from -f_max to f_max, per run; left the
    whole picture (symmetric-log), right the neighbourhood of -1 (linear)."""
    fig = pyplot_figure(figsize=(11, 5.4))
    ax = _grid_axes(fig, 1, 2, left=0.08, bottom=0.22, top=0.1, hgap=0.09)[0]
    for r, run in enumerate(case["runs"]):
        c = RUN_COLORS[r % 2]
        lam = run["loci"]
        for k in range(lam.shape[1]):
            for a in ax:
                a.plot(lam[:, k].real, lam[:, k].imag, color=c, lw=1,
                       label=(f"N = {run['count']} ({'stable' if run['stable'] else 'unstable'})"
                              if k == 0 and a is ax[0] else None))
                a.plot(lam[:, k].real, -lam[:, k].imag, color=c, lw=1, ls=":")
    for a in ax:
        a.plot([-1], [0], "k+", ms=12, mew=2)
        a.set_xlabel("real part [-]")
        a.set_ylabel("imaginary part [-]")
        a.grid(True, alpha=0.3)
    ax[0].set_xscale("symlog", linthresh=1)
    ax[0].set_yscale("symlog", linthresh=1)
    ax[0].set_title("whole loci (symmetric log, linear within ±1)", fontsize=10)
    ax[1].set_xlim(-3, 1)
    ax[1].set_ylim(-2, 2)
    ax[1].set_aspect("equal", adjustable="box")
    ax[1].set_title("near -1 (solid w > 0, dotted w < 0)", fontsize=10)
    fig.legend(loc="lower center", ncol=2, frameon=False, fontsize=10)
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def plot_dq_waveforms(case, path=None, title="Simulated waveforms"):
    """Per run: d and q current deviations [A] and the PLL angle error [mrad] against
    time [ms]."""
    runs = case["runs"]
    fig = pyplot_figure(figsize=(11, 3.2 * len(runs) + 1))
    ax = _grid_axes(fig, len(runs), 2, left=0.08, bottom=0.14, top=0.1, hgap=0.09, vgap=0.12)
    for r, run in enumerate(runs):
        sim = run["sim"]
        t = sim.time * 1e3
        dev = sim.current[0] - sim.I0
        a, b = ax[r]
        a.plot(t, dev.real, color="tab:blue", lw=0.8, label="i_d - I_d0")
        a.plot(t, dev.imag, color="tab:orange", lw=0.8, label="i_q - I_q0")
        a.set_ylabel("current deviation [A]")
        b.plot(t, sim.angle[0] * 1e3, color="tab:green", lw=0.8, label="PLL angle error")
        b.set_ylabel("theta - w1 t [mrad]")
        st = "stable" if run["stable"] else "unstable"
        a.set_title(f"N = {run['count']} ({st}; dominant pole {run['pole'].real:.1f} 1/s, "
                    f"{abs(run['pole'].imag) / (2 * np.pi):.0f} Hz in dq)", fontsize=10)
        for x in (a, b):
            x.set_xlabel("time [ms]")
            x.grid(True, alpha=0.3)
    h1, l1 = ax[0][0].get_legend_handles_labels()
    h2, l2 = ax[0][1].get_legend_handles_labels()
    fig.legend(h1 + h2, l1 + l2, loc="lower center", ncol=3, frameon=False, fontsize=10)
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)
