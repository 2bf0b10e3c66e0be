"""What every figure of :mod:`studies.figures` shares: the style, the colours of the
delay classes, a new figure or the caller's, fixed margins, and saving with curves
decimated to within half a pixel.

pyplot is imported only when a figure is created (:func:`pyplot_figure`), never when
a module is imported, and no backend is selected here: the command line and the
renderer's workers select Agg (:func:`studies.render.use_agg`) where the user chose none.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from impedance.errors import PVHostingError

from ..quantities import parse_quantity
from ..render import all_axes, decimate_lines, thin_scatters
from .png import save_figure_png

__all__ = ["DPI", "TOLERANCE_PX", "STABLE_COLOR", "UNSTABLE_COLOR", "delay_color", "styled",
           "pyplot_figure", "close", "figure_or_new", "axes_or_new", "set_margins", "finish",
           "plain_log_label", "frequency_text", "delay_text", "real_1d", "delays_of"]

#: Resolution of saved PNGs [dots per inch].
DPI = 110


#: The rc style every figure is drawn with (:func:`styled`).
_STYLE = {
    "font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10, "legend.fontsize": 8.5,
    "xtick.labelsize": 9, "ytick.labelsize": 9, "figure.titlesize": 12,
    "axes.grid": True, "grid.alpha": 0.35, "grid.linestyle": ":",
    "axes.formatter.limits": (-3, 4), "axes.formatter.use_mathtext": False,
    # titles at a fixed height: their automatic placement measured every axes' tick labels
    "axes.titley": 1.0,
    # glyphs not fitted to the pixel grid: no visible change at 110 dpi, 7 % less drawing
    "text.hinting": "no_hinting",
}


# The paper's delay classes (Tables II-IV) [us] -> colour; other delays use _DELAY_CMAP.
_DELAY_COLORS = {0.0: "0.35", 67.5: "tab:blue", 72.0: "tab:green", 75.0: "tab:orange",
                 79.5: "tab:purple", 82.5: "tab:red"}


_DELAY_CMAP = "viridis"
_DELAY_RANGE_US = (0.0, 100.0)
#: Colours of a stable and an unstable verdict.
STABLE_COLOR, UNSTABLE_COLOR = "tab:green", "tab:red"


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
    return matplotlib.colormaps[_DELAY_CMAP](min(max((us - lo) / (hi - lo), 0.0), 1.0))


def styled(func):
    """Draw with the figures' rc style (font sizes, grid) without touching the user's."""
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with matplotlib.rc_context(_STYLE):
            return func(*args, **kwargs)
    return wrapper


def pyplot_figure(figsize, dpi=None):
    """A new pyplot figure of ``figsize`` [inches] (pyplot is imported here, when a figure
    is drawn, so that importing a figure module selects no backend)."""
    import matplotlib.pyplot as plt
    return plt.figure(figsize=figsize, dpi=dpi)


def close(fig):
    """Release a drawn and saved figure (pyplot keeps every open figure alive)."""
    import matplotlib.pyplot as plt
    plt.close(fig)


def axes_or_new(ax, figsize):
    """``(figure, axes, own)``: the caller's axes ``ax``, or one on a new figure."""
    if ax is None:
        fig = pyplot_figure(figsize)
        return fig, fig.add_subplot(1, 1, 1), True
    return ax.figure, ax, False


def figure_or_new(fig, figsize):
    """``(figure, own)``: the caller's empty figure ``fig``, or a new one."""
    if fig is None:
        return pyplot_figure(figsize), True
    if not isinstance(fig, Figure):
        raise PVHostingError(f"fig must be a matplotlib Figure, got {type(fig).__name__}")
    return fig, False


def plain_log_label(x, _pos=None) -> str:
    """``0.01``, ``1``, ``100``, ``10k``, ``1M``: log ticks without mathtext (whose
    parsing dominated the drawing time)."""
    if x <= 0 or not math.isfinite(x):
        return ""
    for div, suffix in ((1e6, "M"), (1e3, "k")):
        if x >= div:
            return f"{x / div:g}{suffix}"
    return f"{x:g}"


#: Most intervals between the ticks of a linear axis left to matplotlib's default locator
#: (which takes up to about nine on a panel of these figures; each tick costs about a
#: millisecond to build and draw).
LINEAR_TICK_BINS = 6


def _ticks(fig):
    """Log axes: plain labels (no mathtext), no minor ticks. Linear axes with matplotlib's
    default locator: at most :data:`LINEAR_TICK_BINS` intervals, the same round steps."""
    from matplotlib.ticker import AutoLocator, FuncFormatter, MaxNLocator, NullFormatter, \
        NullLocator
    for ax in all_axes(fig):
        for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
            if scale == "log":
                axis.set_major_formatter(FuncFormatter(plain_log_label))
                axis.set_minor_formatter(NullFormatter())
                axis.set_minor_locator(NullLocator())     # unlabelled, and costly to draw
            elif type(axis.get_major_locator()) is AutoLocator:
                axis.set_major_locator(MaxNLocator(nbins=LINEAR_TICK_BINS,
                                                   steps=[1, 2, 2.5, 5, 10]))


def set_margins(fig, left, right, bottom, top, wspace=0.0, hspace=0.0):
    """Fixed subplot margins in inches (no layout engine: tight and constrained
    layout measured every text several times and dominated the drawing time)."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h,
                        wspace=wspace, hspace=hspace)


#: Largest distance of a drawn curve from its data [pixels of the saved PNG].
TOLERANCE_PX = 0.5


def finish(fig, path, own: bool = False, decimate: bool = True):
    """Plain tick labels and fewer ticks (:func:`_ticks`), curves decimated to within
    :data:`TOLERANCE_PX` of their data, then save (one draw: no layout engine, no tight
    bbox)."""
    _ticks(fig)
    if decimate:
        decimate_lines(fig, TOLERANCE_PX, dpi=DPI)
        thin_scatters(fig, TOLERANCE_PX, dpi=DPI)
    save_png(fig, path)
    return fig


def save_png(fig, path, dpi=DPI):
    """Save ``fig`` as a PNG at ``path`` [``dpi`` dots per inch]
    (:func:`studies.figures.png.save_figure_png`); nothing when ``path`` is None."""
    if path is None:
        return
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise PVHostingError(f"path must name a .png file, got {str(path)!r}")
    save_figure_png(fig, path, dpi)


def frequency_text(f_hz: float) -> str:
    """``"235 Hz"``, ``"57.3 Hz"``, ``"3.30 kHz"``, ``"12.5 kHz"``."""
    if f_hz >= 1e4:
        return f"{f_hz / 1e3:.1f} kHz"
    if f_hz >= 1e3:
        return f"{f_hz / 1e3:.2f} kHz"
    return f"{f_hz:.3g} Hz" if f_hz < 100 else f"{f_hz:.0f} Hz"


def delay_text(Td: float) -> str:
    """``"75 µs"``: a delay [s] in the figures' unit."""
    return f"{Td * 1e6:.4g} µs"


def real_1d(name, values, unit):
    """``values`` as a non-empty 1-D float array, or an error naming ``name`` and ``unit``."""
    a = np.asarray(values, dtype=float)
    if a.ndim != 1 or a.size == 0:
        raise PVHostingError(f"{name} must be a non-empty 1-D array [{unit}], got shape {a.shape}")
    return a


def delays_of(ds, dim):
    """The delay [s] of each class along ``dim`` of ``ds``: its ``Td`` coordinate, or
    its label read as a time (``"75us"``); None for a scan or a label that is none."""
    if "Td" in ds.coords and ds["Td"].dims == (dim,):          # NaN: a scanned class
        return [float(v) if math.isfinite(float(v)) else None for v in ds["Td"].values]
    out = []
    for label in ds[dim].values:
        try:
            out.append(parse_quantity(str(label), "time", "label"))
        except PVHostingError:
            out.append(None)
    return out
