"""Figures of the grid-forming study: drawings of results computed by
:mod:`studies.gfm`; nothing here calls :mod:`impedance` or :mod:`criteria`.

- :func:`plot_hosting_map` -- hosting capacity of grid-following inverters against
  the grid-forming count and Ssc, with the binding limit marked;
- :func:`plot_power_loop` -- damping ratio of one grid-forming unit's power loop
  against Ssc.
"""

from __future__ import annotations


from .style import DPI, pyplot_figure

__all__ = ["plot_hosting_map", "plot_power_loop", "BINDING_LETTERS"]

#: one letter per binding limit, as in the figure's caption
BINDING_LETTERS = {"pll": "P", "harmonic": "H", "power flow": "F", "grid-forming": "G",
                   "search limit": "S"}


def _save(fig, path):
    if path is not None:
        fig.savefig(path, dpi=DPI)
    return fig


def plot_hosting_map(res, path=None, title="Hosting capacity beside grid-forming units"):
    """One panel per PLL bandwidth: the hosting count [inverters] as a coloured table of
    grid-forming count (columns) against Ssc [MVA] (rows), with the binding limit's letter."""
    nb = res.bandwidths.size
    fig = pyplot_figure(figsize=(4.6 * nb, 4.4))
    w = 0.84 / nb
    vmax = max(1, int(res.hosting.max()))
    for b, bw in enumerate(res.bandwidths):
        ax = fig.add_axes([0.09 + b * (w + 0.02), 0.14, w - 0.04, 0.72])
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
    fig.colorbar(im, ax=fig.axes, fraction=0.03, pad=0.02, label="hosting [inverters]")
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
