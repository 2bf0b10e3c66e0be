"""The Nyquist atlas: loci of the minor-loop gain L = Z_g · Σ N_k Y_pv,k with their
verdicts, from models (closed loci) and from scans (band-limited)."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.ticker import FixedFormatter, FixedLocator, FuncFormatter, MaxNLocator, \
    NullLocator

from impedance.errors import PVHostingError

from .style import STABLE_COLOR, UNSTABLE_COLOR, delay_color, figure_or_new, finish, \
    frequency_text, styled

__all__ = ["plot_nyquist_atlas", "NYQUIST_DEFINITION", "BAND_DEFINITION"]

TWO_PI = 2 * np.pi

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
    ins.yaxis.set_major_locator(MaxNLocator(4))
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
        word, color = ("stable", STABLE_COLOR) if v.stable else ("unstable", UNSTABLE_COLOR)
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
    """Major ticks 0, ±1, ±10, ... up to ``R`` (every other decade beyond 1 from
    ``R = 1e4``: each tick costs about a millisecond to draw) with plain labels."""
    k = int(round(math.log10(R)))
    step = 2 if k >= 4 else 1
    pos = [10.0 ** e for e in range(k % step, k + 1, step)]
    pos = ([1.0] if pos[0] != 1.0 else []) + pos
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


@styled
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
    fig, own = figure_or_new(fig, (math.ceil(W * 10) / 10, math.ceil(H * 10) / 10))   # whole pixels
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
                        label=f"locus at {frequency_text(f[0])} (band start)" if k == 0 else None)
                ax.plot(z[-1].real, z[-1].imag, "^", ms=7, mfc=c, mec="k", mew=0.8, zorder=6,
                        label=f"locus at {frequency_text(f[-1])} (band end)" if k == 0 else None)
        ax.plot(-1, 0, marker="+", color="tab:red", ms=14, mew=2.5, ls="none", zorder=5,
                label="critical point −1")
        ax.plot([-1, z_close.real], [0, z_close.imag], color="tab:red", lw=1, ls=":")
        ax.plot(z_close.real, z_close.imag, "o", ms=5, mfc="none", mec="tab:red",
                label="closest approach to −1")
        ax.axhline(0.0, color="0.5", lw=0.6, zorder=0)
        ax.set_xlim(-R, R)
        ax.set_ylim(-R, R)
        ticks = _symlog_ticks(R)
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
                     f"{frequency_text(f_close)}", color=tcolor, fontsize=10)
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
    return finish(fig, path, own)
