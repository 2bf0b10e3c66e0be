"""Figures of the grid-forming study: drawings of results computed by
:mod:`studies.gfm`; nothing here calls :mod:`impedance` or :mod:`criteria`.

- :func:`plot_hosting_map` -- hosting capacity of grid-following inverters against
  the grid-forming count and Ssc, with the binding limit marked;
- :func:`plot_power_loop` -- damping ratio of one grid-forming unit's power loop
  against Ssc;
- :func:`plot_mixed_bode` -- the dq Bode atlas of a mixed plant: each class's dq
  admittance and the plant's against the grid's impedance;
- :func:`plot_waveforms` -- simulated current deviations of the rescued plant and of a
  grid-forming instability, and the unit's frequency.
"""

from __future__ import annotations

import numpy as np

from .dq import DQ_ENTRIES, dq_bode_axes, finish_dq_bode
from .style import pyplot_figure, save_png

__all__ = ["plot_hosting_map", "plot_power_loop", "plot_mixed_bode", "plot_waveforms",
           "BINDING_LETTERS"]

_CLASS_COLORS = {"grid-following": "tab:blue", "grid-forming": "tab:red"}

#: one letter per binding limit, as in the figure's caption
BINDING_LETTERS = {"pll": "P", "harmonic": "H", "power flow": "F", "grid-forming": "G",
                   "search limit": "S"}


def _save(fig, path):
    save_png(fig, path)
    return fig


def plot_hosting_map(res, path=None, title="Hosting capacity beside grid-forming units"):
    """One panel per PLL bandwidth: the hosting count [inverters] as a coloured table of
    grid-forming count (columns) against Ssc [MVA] (rows), with the binding limit's letter."""
    nb = res.bandwidths.size
    left, panel, gap, right = 0.85, 3.5, 0.35, 1.25       # [in]: tick labels, colour bar
    width = left + nb * panel + (nb - 1) * gap + right
    fig = pyplot_figure(figsize=(width, 4.4))
    vmax = max(1, int(res.hosting.max()))
    for b, bw in enumerate(res.bandwidths):
        ax = fig.add_axes([(left + b * (panel + gap)) / width, 0.14, panel / width, 0.72])
        H = res.hosting[b].T                              # rows Ssc, columns count
        im = ax.imshow(H, origin="lower", aspect="auto", cmap="viridis", vmin=0, vmax=vmax)
        for s in range(H.shape[0]):
            for m in range(H.shape[1]):
                ax.text(m, s, f"{H[s, m]}{BINDING_LETTERS[res.binding[b, m, s]]}",
                        ha="center", va="center", fontsize=9,
                        color="white" if H[s, m] < 0.6 * vmax else "black")
        ax.set_xticks(range(res.counts.size), [str(c) for c in res.counts])
        ax.set_yticks(range(res.ssc.size), [f"{x / 1e6:.3g}" for x in res.ssc])
        ax.set_xlabel("grid-forming units [-]")
        if b == 0:
            ax.set_ylabel("Ssc [MVA]")
        ax.set_title(f"PLL {bw:g} Hz", fontsize=10)
    cax = fig.add_axes([(width - right + 0.2) / width, 0.14, 0.15 / width, 0.72])
    fig.colorbar(im, cax=cax, label="hosting [inverters]")
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def plot_power_loop(res, path=None, title="Power loop of one grid-forming unit"):
    """Damping ratio [-] of the power-loop pair against Ssc [MVA], one curve per design."""
    fig = pyplot_figure(figsize=(7.5, 4.6))
    ax = fig.add_axes([0.1, 0.27, 0.86, 0.63])
    for d, name in enumerate(res.designs):
        ax.semilogx(res.stiff_ssc / 1e6, res.loop_damping[d], marker="o", ms=3, label=name)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("Ssc [MVA]")
    ax.set_ylabel("damping ratio [-]")
    ax.grid(True, which="both", alpha=0.3)
    fig.legend(loc="lower center", ncol=min(5, len(res.designs)), frameon=False, fontsize=9)
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def _mode_title(head, run):
    m, p = run["mode"], run["pole"]
    verb = "grows" if run["growth"] > 0 else "decays"
    return (f"{head}\nsimulation: {verb}, mode {m.real:+.3g} 1/s at {m.imag / (2 * np.pi):.4g} Hz"
            f"\ndq: pole {p.real:+.3g} 1/s at {abs(p.imag) / (2 * np.pi):.4g} Hz "
            f"({'stable' if run['stable'] else 'unstable'})")


def _current(ax, sim, k, whose):
    t = sim.time * 1e3
    d = sim.current_deviation[k]
    ax.plot(t, d.real, color="tab:blue", lw=0.8, label="i_d deviation")
    ax.plot(t, d.imag, color="tab:orange", lw=0.8, label="i_q deviation")
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("time [ms]")
    ax.set_ylabel(f"{whose} current deviation [A]")
    ax.grid(True, alpha=0.3)


def plot_waveforms(waveforms, path=None, title="Time domain of mixed plants"):
    """(a) The rescued plant one grid-forming unit below the smallest count and at it: the
    grid-following class's d and q current deviations [A] against time [ms]; (b) one
    grid-forming unit whose power loop is unstable: its current deviations [A] and its
    frequency deviation [mHz]. ``waveforms``: :attr:`studies.gfm.GFMResult.waveforms`."""
    rows = [k for k in ("rescued", "instability") if waveforms.get(k)]
    row_h = 3.9                                       # [in]
    fig = pyplot_figure(figsize=(11, row_h * len(rows) + 1.0))
    H = row_h * len(rows) + 1.0
    for r, key in enumerate(rows):
        top = 1 - (0.45 + r * row_h + 0.95) / H       # room for the suptitle and 3-line titles
        axes = [fig.add_axes([0.08 + c * 0.48, top - 2.45 / H, 0.4, 2.45 / H]) for c in range(2)]
        if key == "rescued":
            w = waveforms["rescued"]
            for ax, run in zip(axes, w["runs"]):
                _current(ax, run["sim"], 0, "grid-following")
                ax.set_title(_mode_title(f"(a) {w['plant_count']} grid-following (PLL "
                                         f"{w['bandwidth']:g} Hz) + {run['count']} grid-forming, "
                                         f"{w['ssc'] / 1e6:.3g} MVA", run), fontsize=9, loc="left")
        else:
            run = waveforms["instability"]
            sim = run["sim"]
            _current(axes[0], sim, 0, "grid-forming")
            axes[0].set_title(_mode_title(f"(b) one grid-forming unit ({run['design']}), "
                                          f"{run['ssc'] / 1e6:.3g} MVA", run),
                              fontsize=9, loc="left")
            t = sim.time * 1e3
            axes[1].plot(t, sim.frequency_deviation[0] * 1e3, color="tab:green", lw=0.8,
                         label="frequency deviation")
            axes[1].set_xlim(t[0], t[-1])
            axes[1].set_xlabel("time [ms]")
            axes[1].set_ylabel("frequency deviation [mHz]")
            axes[1].grid(True, alpha=0.3)
            axes[1].set_title("(b) the unit's frequency", fontsize=9, loc="left")
    h, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(h, labels, loc="lower center", ncol=2, frameon=False, fontsize=9)
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def plot_mixed_bode(case, path=None, title="dq admittances of a mixed plant"):
    """Magnitude [S] and phase [deg] of the four dq entries of one unit of each class at
    the first run's count (the stable one); bottom, the largest singular value of the
    grid's dq impedance [Ohm] against ``1 / sigma_min`` of the plant's admittance
    ``sum_k N_k Y_k`` [Ohm] for every run (where it is below, the loop gain exceeds one)."""
    f = case["frequency"]
    fig = pyplot_figure(figsize=(11, 8))
    ax = dq_bode_axes(fig)
    first = case["runs"][0]
    for name, _, Y in first["classes"]:
        c = _CLASS_COLORS.get(name, "k")
        for k, (_, i, j) in enumerate(DQ_ENTRIES):
            ax[0][k].loglog(f, np.abs(Y[:, i, j]), color=c, label=f"one {name} unit")
            ax[1][k].semilogx(f, np.degrees(np.angle(Y[:, i, j])), color=c)
    g = ax[2][0]
    zg = np.linalg.svd(case["grid_impedance"], compute_uv=False)[:, 0]
    g.loglog(f, zg, "k--", label="grid: sigma_max(Z_g)")
    for r, run in enumerate(case["runs"]):
        smin = np.linalg.svd(run["plant"], compute_uv=False)[:, -1]
        g.loglog(f, 1 / smin, color=("tab:green", "tab:orange")[r % 2],
                 label=f"plant: 1 / sigma_min, {run['count']} grid-forming "
                       f"({'stable' if run['stable'] else 'unstable'})")
    g.set_title("grid impedance against the plant's", fontsize=10)
    finish_dq_bode(fig, ax, title, anchor=(0.97, 0.1))
    return _save(fig, path)
