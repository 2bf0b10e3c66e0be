"""Nyquist verdicts for many populations at once, over xarray dimensions.

The counts are a DataArray with an ``inverter`` dimension whose labels are
those of an admittance sweep (:func:`impedance.sweep`) and any other
dimensions (a population index, a count axis, a grid of two class counts...).
All populations are judged in one vectorized evaluation on a common grid,
refined wherever any of them needs it.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from impedance import Grid, inverters_from_sweep, make_dataset, validate_dataset

from .nyquist import _Loop
from .population import check_count, check_feeders

__all__ = ["stability_map"]

#: Populations judged together (their loci share one refined grid); bounds memory
#: at about CHUNK x 200,000 refinement points.
CHUNK = 64


def stability_map(sweep_ds: xr.Dataset, counts: xr.DataArray, feeders=None) -> xr.Dataset:
    """Judge every population in ``counts`` by the impedance-ratio Nyquist criterion.

    Parameters
    ----------
    sweep_ds : xarray.Dataset
        An admittance sweep: it supplies the inverter classes (per-inverter
        coordinates), the grid (``grid_L``, ``grid_R``), the delay model
        (attribute ``delay_model``) and its frequencies as the starting grid
        (refined adaptively and extended to settle, so the verdict does not
        depend on the sweep's density).
    counts : xarray.DataArray
        Non-negative counts with dimension ``inverter`` (labels of the sweep)
        and any others.
    feeders : sequence of (Grid or None), optional
        One per class along the ``inverter`` dimension of ``counts``, in its
        order: a series ``R + s L`` between the class and the bus, shared by
        the class's inverters (:mod:`criteria.nyquist`).

    Returns
    -------
    xarray.Dataset
        ``stable``, ``encirclements``, ``open_loop_rhp_poles``,
        ``closest_approach`` over the dimensions of ``counts`` other than
        ``inverter``, and ``counts`` itself.
    """
    validate_dataset(sweep_ds)
    if sweep_ds.attrs.get("pvhosting_kind") != "admittance_sweep":
        raise ValueError("sweep_ds must be an admittance sweep made by impedance.sweep")
    if not isinstance(counts, xr.DataArray) or "inverter" not in counts.dims:
        raise ValueError("counts must be an xarray.DataArray with an 'inverter' dimension")
    values = np.asarray(counts.values, dtype=float)
    if not np.all(np.isfinite(values)) or np.any(values < 0):
        raise ValueError("counts must be finite and non-negative")
    if values.size:
        check_count("counts (largest)", float(values.max()))
    invs = inverters_from_sweep(sweep_ds)
    labels = [str(x) for x in counts["inverter"].values] if "inverter" in counts.coords \
        else list(invs)
    unknown = [lbl for lbl in labels if lbl not in invs]
    if unknown:
        raise ValueError(f"counts name inverters not in the sweep: {unknown}")
    grid = Grid(L=float(sweep_ds["grid_L"]), R=float(sweep_ds["grid_R"]))
    delay = sweep_ds.attrs["delay_model"]
    other = [d for d in counts.dims if d != "inverter"]
    c = counts.transpose(*other, "inverter")
    rows = np.asarray(c.values, dtype=float).reshape(-1, len(labels))
    if np.any(rows.sum(axis=1) == 0):
        raise ValueError("every population needs at least one inverter (a row of counts is all zero)")
    fd = check_feeders(feeders, len(labels))
    loop = _Loop([invs[lbl] for lbl in labels], grid, delay, fd)
    # the sweep's grid would be too narrow for the tail; let the loop choose and settle
    parts = []
    for i in range(0, rows.shape[0], CHUNK):
        pc, N, P, _, stable = loop.verdicts(rows[i:i + CHUNK])
        parts.append((N, P, stable, np.abs(pc.values).min(axis=-1)))
    N, P, stable, closest = (np.concatenate(x) for x in zip(*parts))
    shape = [c.sizes[d] for d in other]
    dims = tuple(other)
    coords = {d: c[d] for d in other if d in c.coords}
    coords = {d: (d, np.asarray(v.values), dict(v.attrs, units=v.attrs.get("units", "1"),
                                               long_name=v.attrs.get("long_name", d)))
              for d, v in coords.items()}
    coords["inverter"] = ("inverter", np.array(labels, dtype=object),
                          {"units": "1", "long_name": "inverter class label"})
    data = {
        "stable": (dims, stable.reshape(shape).astype(np.int8),
                   {"units": "1", "long_name": "closed loop stable (1) or not (0)"}),
        "encirclements": (dims, N.reshape(shape),
                          {"units": "1", "long_name": "clockwise encirclements of -1 by L(jw)"}),
        "open_loop_rhp_poles": (dims, P.reshape(shape),
                                {"units": "1", "long_name": "RHP poles of L (inverters alone)"}),
        "closest_approach": (dims, closest.reshape(shape),
                             {"units": "1", "long_name": "min |1 + L(jw)|"}),
        "counts": (dims + ("inverter",), rows.reshape(shape + [len(labels)]),
                   {"units": "1", "long_name": "inverters per class"}),
    }
    if fd is not None:
        data["feeder_L"] = (("inverter",), np.array([f.L for f in fd]),
                            {"units": "H", "long_name": "feeder inductance per class"})
        data["feeder_R"] = (("inverter",), np.array([f.R for f in fd]),
                            {"units": "Ohm", "long_name": "feeder resistance per class"})
    return make_dataset("stability_map", data, coords,
                        {"delay_model": delay, "method": "nyquist",
                         "grid_L": grid.L, "grid_R": grid.R})
