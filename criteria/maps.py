"""Nyquist verdicts for many populations at once, over xarray dimensions.

The counts are a DataArray with an ``inverter`` dimension whose labels are
those of an admittance sweep (:func:`impedance.sweep`) and any other
dimensions (a population index, a count axis, a grid of two class counts...).
Without feeders the loop is linear in the counts, ``L = sum_k N_k L_k`` with
``L_k = Z_g Y_pv,k`` (eq. 15), so every class's ``L_k`` is evaluated once on one
shared grid, refined until each ``L_k`` turns by at most pi/32 and changes its
modulus by at most 5 % between neighbouring samples; the winding of ``1 + L``
of every population is then counted from the crossings of the negative real
axis of the sampled locus (the whole contour: twice the positive half plus the
passage through ``w = 0``; the arc at infinity maps to ``F_inf > 0``). Between
samples the chord of ``1 + L`` is at most ``sum_k N_k |dL_k|`` and the locus
stays within a sagitta (``tan(pi/128) / 2`` of the chord for a term turning
by pi/32) of it; where a population's polygon may come closer to the origin
than that, the shared grid is split there (four rounds at most, the union over
such populations), and what is still undecided, or has a locus that has not
settled at the top of the grid, is judged again by the per-population
refined Nyquist path (:class:`criteria.nyquist.ModelLoop`). With feeders (a
determinant not linear in the counts) every population takes that path.

Scanned classes: given ``{label: class}`` and a grid instead of a
sweep, model inverters on a :class:`impedance.Grid` take the path above; a
population with a scan (or a network grid) is judged by the band-limited
crossing count (:mod:`criteria.bandlimited`): the ports are evaluated once on
the scans' samples and every row of counts is judged from them, with the
band, the assumptions and, per population, whether the data decide it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from impedance.dataset import make_dataset, validate_dataset
from impedance.delay import check_delay_model
from impedance.parameters import Grid, Inverter
from impedance.sweeps import inverters_from_sweep

from .loci import class_features, class_port, stability_rule
from .bandlimited import shared_loop
from .batch import band_frequency
from .nyquist import ModelLoop
from .winding import base_omega, phase_change
from .population import check_count, check_feeders, check_grid
from impedance.errors import PVHostingError

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["stability_map"]

#: Populations judged together (their loci share one refined grid); bounds memory
#: at about CHUNK x 200,000 refinement points.
CHUNK = 64
#: (populations x frequency points) held at once by the shared-grid path.
BLOCK = 50_000          # small blocks stay in cache: about 2x faster than large ones
TWO_PI = 2 * np.pi
#: Relative closeness to the origin below which the shared grid cannot decide.
GUARD = 0.0125          # sagitta / chord of an arc turning by pi/32: tan(pi/128) / 2


def stability_map(sweep_ds, counts: xr.DataArray, feeders=None, grid=None,
                  delay: str = "exact") -> xr.Dataset:
    """Judge every population in ``counts`` by the impedance-ratio Nyquist criterion.

    Parameters
    ----------
    sweep_ds : xarray.Dataset or mapping of str to (Inverter or Port)
        An admittance sweep: it supplies the inverter classes (per-inverter
        coordinates), the grid (``grid_L``, ``grid_R``), the delay model
        (attribute ``delay_model``) and its frequencies as the starting grid
        (refined adaptively and extended to settle, so the verdict does not
        depend on the sweep's density). Or the classes themselves,
        ``{label: class}``, a class being an :class:`impedance.Inverter`, an
        :class:`impedance.scan.Scan` or another admittance port; then
        ``grid`` is required. Model classes on a :class:`impedance.Grid`
        take the path of a sweep; anything else (a scan, a network grid) is
        judged by the band-limited criterion (:class:`criteria.bandlimited.BandLoop`,
        one evaluation of the ports, all count rows vectorized).
    counts : xarray.DataArray
        Non-negative counts with dimension ``inverter`` (labels of the sweep
        or of the mapping) and any others.
    feeders : sequence of (Grid or None), optional
        One per class along the ``inverter`` dimension of ``counts``, in its
        order: a series ``R + s L`` between the class and the bus, shared by
        the class's inverters (:mod:`criteria.nyquist`).
    grid : Grid, Network or impedance Port, optional
        With a mapping of classes only: the grid at the bus.
    delay : str, default "exact"
        With a mapping of classes only: delay model of the model inverters.

    Returns
    -------
    xarray.Dataset
        ``stable``, ``encirclements``, ``open_loop_rhp_poles``,
        ``closest_approach`` (``min |1 + L(jw)|`` on the grid that judged the
        population: the shared one or its own refined one) over the dimensions
        of ``counts`` other than ``inverter``, and ``counts`` itself. On the
        band-limited path also ``decided`` (0 where neighbouring samples leave
        a crossing ambiguous; ``stable`` is 0 there), attributes ``band_min``,
        ``band_max`` [Hz], ``frame`` and ``assumptions``.
    """
    import xarray as xr  # here, not at the top: ``import criteria`` stays quick
    if isinstance(sweep_ds, xr.Dataset):
        if grid is not None:
            raise PVHostingError("grid= is for a mapping of classes; a sweep Dataset names its grid")
        validate_dataset(sweep_ds)
        if sweep_ds.attrs.get("pvhosting_kind") != "admittance_sweep":
            raise PVHostingError("sweep_ds must be an admittance sweep made by impedance.sweep")
        invs = inverters_from_sweep(sweep_ds)
        grid = Grid(L=float(sweep_ds["grid_L"]), R=float(sweep_ds["grid_R"]))
        delay = sweep_ds.attrs["delay_model"]
    elif isinstance(sweep_ds, Mapping):
        invs = _check_classes(sweep_ds)
        if grid is None:
            raise PVHostingError("grid= is required with a mapping of classes (a Grid, a Network or "
                             "an impedance Scan)")
        check_grid(grid, ports=True)
        check_delay_model(delay)
    else:
        raise PVHostingError("sweep_ds must be an admittance sweep Dataset or a mapping "
                         f"{{label: Inverter or Scan}}, got {type(sweep_ds).__name__}")
    if not isinstance(counts, xr.DataArray) or "inverter" not in counts.dims:
        raise PVHostingError("counts must be an xarray.DataArray with an 'inverter' dimension")
    values = np.asarray(counts.values, dtype=float)
    if not np.all(np.isfinite(values)) or np.any(values < 0):
        raise PVHostingError("counts must be finite and non-negative")
    if values.size:
        check_count("counts (largest)", float(values.max()))
    labels = [str(x) for x in counts["inverter"].values] if "inverter" in counts.coords \
        else list(invs)
    if len(labels) != counts.sizes["inverter"]:
        raise PVHostingError(f"counts has {counts.sizes['inverter']} inverter entries but "
                         f"{len(labels)} classes; label the 'inverter' dimension")
    unknown = [lbl for lbl in labels if lbl not in invs]
    if unknown:
        raise PVHostingError(f"counts name inverters not in the {'sweep' if isinstance(sweep_ds, xr.Dataset) else 'classes'}: {unknown}")
    other = [d for d in counts.dims if d != "inverter"]
    c = counts.transpose(*other, "inverter")
    rows = np.asarray(c.values, dtype=float).reshape(-1, len(labels))
    if np.any(rows.sum(axis=1) == 0):
        raise PVHostingError("every population needs at least one inverter (a row of counts is all zero)")
    fd = check_feeders(feeders, len(labels))
    classes = [invs[lbl] for lbl in labels]
    extra, attrs = {}, {"delay_model": delay, "method": "nyquist"}
    if isinstance(grid, Grid) and all(isinstance(k, Inverter) for k in classes):
        loop = ModelLoop(classes, grid, delay, fd)
        if loop.feeders is None:
            N, P, stable, closest = _shared_grid_verdicts(loop, rows)
        else:
            N, P, stable, closest = _refined_verdicts(loop, rows)
    else:
        N, P, stable, closest, decided, band_loop = _band_verdicts(classes, grid, delay, fd, rows)
        shape = [c.sizes[d] for d in other]
        extra["decided"] = (tuple(other), decided.reshape(shape).astype(np.int8), {
            "units": "1", "long_name": "the band-limited count is decided (1) or ambiguous (0)",
            "flag_values": np.array([0, 1], dtype=np.int8), "flag_meanings": "ambiguous decided"})
        lo, hi = band_loop.band
        attrs.update(method="nyquist (band-limited)", band_min=lo, band_max=hi,
                     frame=band_loop.frame,
                     assumptions="; ".join(band_loop.assumptions(rows.max(axis=0))))
    if isinstance(grid, Grid):
        attrs.update(grid_L=grid.L, grid_R=grid.R)
    else:
        attrs["grid"] = type(grid).__name__
    shape = [c.sizes[d] for d in other]
    dims = tuple(other)
    coords = {d: c[d] for d in other if d in c.coords}
    coords = {d: (d, np.asarray(v.values), _coordinate_attrs(d, v)) for d, v in coords.items()}
    coords["inverter"] = ("inverter", np.array(labels, dtype=object),
                          {"long_name": "inverter class label"})
    data = {
        "stable": (dims, stable.reshape(shape).astype(np.int8),
                   {"units": "1", "long_name": "closed loop stable (1) or not (0)",
                    "flag_values": np.array([0, 1], dtype=np.int8),
                    "flag_meanings": "unstable stable"}),
        "encirclements": (dims, N.reshape(shape),
                          {"units": "1", "long_name": "clockwise encirclements of -1 by L(jw)"}),
        "open_loop_rhp_poles": (dims, P.reshape(shape),
                                {"units": "1", "long_name": "RHP poles of L (inverters alone)"}),
        "closest_approach": (dims, closest.reshape(shape),
                             {"units": "1", "long_name": "min |1 + L(jw)|"}),
        "counts": (dims + ("inverter",), rows.reshape(shape + [len(labels)]),
                   {"units": "1", "long_name": "inverters per class"}),
    }
    data.update(extra)
    if fd is not None:
        data["feeder_L"] = (("inverter",), np.array([f.L for f in fd]),
                            {"units": "H", "long_name": "feeder inductance per class"})
        data["feeder_R"] = (("inverter",), np.array([f.R for f in fd]),
                            {"units": "Ohm", "long_name": "feeder resistance per class"})
    return make_dataset("stability_map", data, coords, attrs,
                        title="Nyquist verdicts of PV inverter populations on a common bus")


def _coordinate_attrs(name, coord) -> dict:
    """A coordinate of ``counts`` as the map keeps it: a long_name; units ("1" unless
    given) if numeric, none if strings."""
    attrs = dict(coord.attrs, long_name=coord.attrs.get("long_name", name))
    if coord.dtype.kind in "OSU":
        attrs.pop("units", None)
    else:
        attrs.setdefault("units", "1")
    return attrs


def _check_classes(classes) -> dict:
    """``{label: class}`` with string labels and admittance classes (Inverter or Port)."""
    if not classes:
        raise PVHostingError("the mapping of classes is empty; give {label: Inverter or Scan}")
    out = {}
    for label, obj in classes.items():
        class_port(obj, name=f"class {label!r}")
        out[str(label)] = obj
    return out


def _band_verdicts(classes, grid, delay, feeders, rows):
    """Band-limited verdicts of every row of counts on one :class:`BandLoop`:
    ``(N, P, stable, closest, decided, loop)``."""
    loop = shared_loop(classes, grid, delay, feeders, frequency=band_frequency(classes, grid, delay))
    parts = []
    for i in range(0, rows.shape[0], CHUNK):
        r = loop.judge(rows[i:i + CHUNK])
        closest = np.abs(1 + r["loci"]).min(axis=(1, 2))
        parts.append((r["N"], r["P"], r["stable"], closest, ~r["ambiguous"]))
    N, P, stable, closest, decided = (np.concatenate(x) for x in zip(*parts))
    return N.astype(int), P.astype(int), stable, closest, decided, loop


def _refined_verdicts(loop, rows):
    """Per-chunk refined Nyquist verdicts: ``(N, P, stable, closest)``."""
    # the sweep's grid would be too narrow for the tail; let the loop choose and settle
    parts = []
    for i in range(0, rows.shape[0], CHUNK):
        pc, N, P, _, stable = loop.verdicts(rows[i:i + CHUNK])
        parts.append((N, P, stable, np.abs(pc.values).min(axis=-1)))
    if not parts:
        return (np.zeros(0, dtype=int),) * 2 + (np.zeros(0, dtype=bool), np.zeros(0))
    return tuple(np.concatenate(x) for x in zip(*parts))


def _shared_grid_verdicts(loop, rows, rounds: int = 4):
    """Verdicts of many populations (no feeders) from one shared grid (module docstring).

    A population whose sampled polygon comes too close to the origin is judged again
    after the segments concerned (the union over such populations) are split in
    four; after ``rounds`` rounds the rest takes the per-population refined path."""
    invs = loop.inverters

    def Lk(w):                                        # per-class loop gains Z_g Y_k
        s = 1j * np.asarray(w, dtype=float)
        return loop.grid_port.response(s) * np.stack([p.response(s) for p in loop.ports])

    feats = sorted({(round(fc, 9), round(hw, 9)) for fc, hw in class_features(invs)})
    start = base_omega(feats, 1e6, points=200, per_feature=41, floor=1e-2)[1:]
    pc = phase_change(Lk, start, max_step=np.pi / 32, max_ratio=1.05)
    omega, Lw = pc.omega, pc.values
    alone = [loop.alone(inv) for inv in invs]
    rhp = np.array([a.rhp_zeros for a in alone])
    n = rows.shape[0]
    N = np.zeros(n, dtype=int)
    closest = np.zeros(n)
    pending = np.arange(n) if pc.converged else np.zeros(0, dtype=int)
    redo = np.zeros(n, dtype=bool) | (not pc.converged)
    for rnd in range(rounds + 1):
        if pending.size == 0:
            break
        if rnd == rounds:
            redo[pending] = True
            break
        Li, Lr = Lw.imag, Lw.real
        # chord of F on a segment <= sum_k N_k |dL_k|; |F| >= min(|F_a|, |F_b|) - chord / 2
        # on the chord, and the locus is within a sagitta (<= GUARD chord) of it
        bound = (0.5 + GUARD) * np.abs(np.diff(Lw, axis=1))
        W = omega.size
        step = max(1, BLOCK // W)
        flagged, segs = [], []
        for lo in range(0, pending.size, step):
            idx = pending[lo:lo + step]
            c = rows[idx]
            im = c @ Li
            re = c @ Lr
            re += 1.0
            mag2 = re * re
            mag2 += im * im
            closest[idx] = np.sqrt(mag2.min(axis=1))
            b = c @ bound
            b *= b
            near = np.minimum(mag2[:, 1:], mag2[:, :-1]) < b
            bad = near.any(axis=1)
            F_inf = loop.F_inf(c)
            bad |= np.abs(re[:, -1] + 1j * im[:, -1] - F_inf) >= 0.5 * np.abs(F_inf)
            sb = np.signbit(im)
            r, k = np.nonzero(sb[:, 1:] != sb[:, :-1])
            a, bb = im[r, k], im[r, k + 1]
            x = re[r, k] + a / (a - bb) * (re[r, k + 1] - re[r, k])
            ccw = np.where(x < 0, np.where(a > 0, 1, -1), 0)                # + to - at Re < 0
            turns = 2 * np.bincount(r, weights=ccw, minlength=c.shape[0])
            # w = 0: from conj(F(w_1)) to F(w_1) through F(0), real
            turns += np.where(re[:, 0] < 0, np.where(im[:, 0] < 0, 1, -1), 0)
            N[idx] = -np.rint(turns).astype(int)
            flagged.append(idx[bad])
            if bad.any():
                segs.append(np.nonzero(near[bad].any(axis=0))[0])
        pending = np.concatenate(flagged)
        if pending.size:
            seg = np.unique(np.concatenate(segs)) if segs else np.zeros(0, dtype=int)
            if seg.size == 0:                         # only unsettled: no grid can help
                redo[pending] = True
                break
            new = (omega[seg, None] + (omega[seg + 1] - omega[seg])[:, None]
                   * np.array([0.25, 0.5, 0.75])).ravel()
            omega_new = np.concatenate([omega, new])
            order = np.argsort(omega_new)
            omega = omega_new[order]
            Lw = np.concatenate([Lw, Lk(new)], axis=1)[:, order]
    P = (rows > 0) @ rhp
    stable = stability_rule(N + P, [a.stable for a in alone], rows, np.zeros(n), True)
    idx = np.nonzero(redo)[0]
    if idx.size:
        N2, P2, s2, c2 = _refined_verdicts(loop, rows[idx])
        N[idx], P[idx], stable[idx], closest[idx] = N2, P2, s2, c2
    return N, P, stable, closest
