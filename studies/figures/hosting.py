"""The hosting-capacity chart: stable and unstable counts against the delay, Table II
as a chart, with the plant's capacity in MW."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.ticker import FuncFormatter, NullFormatter

from impedance.errors import PVHostingError

from .style import UNSTABLE_COLOR, axes_or_new, finish, plain_log_label, real_1d, set_margins, \
    styled

__all__ = ["plot_hosting_chart"]


@styled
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
    Td = real_1d("Td", Td, "s")
    lo = real_1d("lower", lower, "-")
    hi = real_1d("upper", upper, "-")
    if lo.shape != Td.shape or hi.shape != Td.shape:
        raise PVHostingError(f"lower and upper must have the shape of Td {Td.shape}, "
                         f"got {lo.shape} and {hi.shape}")
    if not (isinstance(rating, (int, float)) and math.isfinite(rating) and rating > 0):
        raise PVHostingError(f"rating must be positive [W], got {rating!r}")
    fig, ax, own = axes_or_new(ax, (8, 6.6))
    if own:
        set_margins(fig, left=0.85, right=0.9, bottom=1.3, top=0.45)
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
    ax.fill_between(x, lo, top, where=band, color=UNSTABLE_COLOR, alpha=0.15, lw=0,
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
    sec.yaxis.set_major_formatter(FuncFormatter(plain_log_label))
    sec.yaxis.set_minor_formatter(NullFormatter())
    sec.set_ylabel(f"plant capacity {count_symbol} × {rating / 1e3:g} kW [MW]")
    ax.text(0.02, 0.03, "stable", transform=ax.transAxes, fontsize=10, color="tab:green",
            fontweight="bold")
    ax.text(0.02, 0.96, "stable" if np.all(np.isfinite(hi[band])) else "",
            transform=ax.transAxes, fontsize=10, color="tab:green", fontweight="bold", va="top")
    # below the axes: inside, every corner holds the band or a curve
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2, fontsize=8, frameon=False,
              borderaxespad=0.0)
    return finish(fig, path, own)
