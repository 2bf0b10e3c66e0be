"""Time-domain figures: simulated grid-side currents of each class (Figs. 11-16)."""

from __future__ import annotations

import numpy as np

from impedance.errors import PVHostingError

from .style import delay_color, delay_text, delays_of, figure_or_new, finish, set_margins, styled

__all__ = ["plot_waveforms"]

_LEGEND_ABOVE = dict(loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False, borderaxespad=0.1)


#: Axis names in words of the simulated variables.
_WORDS = {"i_s": "grid-side current", "i_s_deviation": "grid-side current deviation",
          "u_bus": "bus voltage"}


@styled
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
    fig, own = figure_or_new(fig, (9, 2.3 * (n_cls + has_u) + 1.0))
    axes = np.atleast_1d(fig.subplots(n_cls + has_u, 1, sharex=True, squeeze=False)).ravel()
    set_margins(fig, left=0.95, right=0.25, bottom=0.55, top=0.8, hspace=0.32)
    labels = [str(v) for v in da[dim].values] if dim in da.coords else [str(i) for i in range(n_cls)]
    tds = delays_of(ds, dim) if dim in ds.coords else [None] * n_cls
    counts = ([float(v) for v in ds["count"].values]
              if "count" in ds.coords and ds["count"].dims == (dim,) else [None] * n_cls)
    units = da.attrs.get("units", "A")
    long = da.attrs.get("long_name", "grid-side current")
    for i, ax in enumerate(axes[:n_cls]):
        Td = tds[i]
        color = delay_color(Td) if Td is not None else f"C{i}"
        name = f"Td = {delay_text(Td)}" if Td is not None else labels[i]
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
    return finish(fig, path, own, decimate=False)   # dense oscillations: Agg simplifies them
