"""Frequency grids and admittance sweeps into xarray Datasets."""

from __future__ import annotations

from typing import TYPE_CHECKING

from collections.abc import Mapping
from types import SimpleNamespace

import numpy as np

from .dataset import make_dataset
from .delay import DELAY_MODELS, check_delay_model
from .norton_model import NORTON_FIELDS, Norton, grid_impedance, norton_arrays
from .checks import FREQUENCY_MAX, FREQUENCY_POINTS_MAX, check_range
if TYPE_CHECKING:                       # xarray is imported where a Dataset is built
    import xarray as xr

from .parameters import (INVERTER_FIELDS, PARAMETER_RANGES, Grid, Inverter, check_inverter,
                         check_rl_grid)
from .errors import PVHostingError

__all__ = ["frequency_grid", "check_frequency", "sweep"]


def frequency_grid(f_min: float, f_max: float, points: int) -> np.ndarray:
    """Log-spaced frequency grid.

    Parameters
    ----------
    f_min, f_max : float
        First and last frequency [Hz], ``0 < f_min < f_max <= FREQUENCY_MAX``
        (1e8 Hz).
    points : int
        Number of points, from 2 to ``FREQUENCY_POINTS_MAX`` (1e7).

    Returns
    -------
    ndarray
        ``points`` frequencies [Hz], strictly increasing.
    """
    f_min = check_range("f_min", f_min, "Hz", FREQUENCY_MAX, low_open=True)
    f_max = check_range("f_max", f_max, "Hz", FREQUENCY_MAX, low_open=True)
    if not f_max > f_min:
        raise PVHostingError(f"f_max must exceed f_min [Hz], got f_min={f_min!r}, f_max={f_max!r}")
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) \
            or not 2 <= points <= FREQUENCY_POINTS_MAX:
        raise PVHostingError(f"points must be an integer in [2, {FREQUENCY_POINTS_MAX}], got {points!r}")
    return np.geomspace(f_min, f_max, int(points))


def check_frequency(frequency) -> np.ndarray:
    """Return ``frequency`` as a float array, or raise ``ValueError`` unless it is a
    non-empty, strictly increasing 1-D grid of at most ``FREQUENCY_POINTS_MAX``
    (1e7) points in ``(0, FREQUENCY_MAX]`` (1e8 Hz) [Hz]."""
    n = np.size(frequency) if isinstance(frequency, np.ndarray) else None
    if n is not None and n > FREQUENCY_POINTS_MAX:        # refuse before copying
        raise PVHostingError(f"frequency must have at most {FREQUENCY_POINTS_MAX} points, got {n}")
    f = np.asarray(frequency, dtype=float)
    if f.ndim != 1 or f.size == 0:
        raise PVHostingError(f"frequency must be a non-empty 1-D array [Hz], got shape {f.shape}")
    if f.size > FREQUENCY_POINTS_MAX:
        raise PVHostingError(f"frequency must have at most {FREQUENCY_POINTS_MAX} points, got {f.size}")
    if not np.all(np.isfinite(f)) or np.any(f <= 0) or np.any(f > FREQUENCY_MAX):
        raise PVHostingError(f"frequency must be finite, in (0, {FREQUENCY_MAX:g}] [Hz]; got values "
                         f"from {np.nanmin(f):g} to {np.nanmax(f):g}")
    if np.any(np.diff(f) <= 0):
        raise PVHostingError("frequency must be strictly increasing [Hz]")
    return f


#: field -> units, those of the parameters (``kp``, ``kr``, ``kd`` in 1/A as everywhere)
_UNITS = {name: PARAMETER_RANGES[name][2] for name in INVERTER_FIELDS}
_LONG = {"L1": "inverter-side filter inductance", "L2": "grid-side filter inductance",
         "Cf": "filter capacitance", "kp": "PR proportional gain", "kr": "PR resonant gain",
         "omega_i": "PR resonant cut-off angular frequency",
         "omega_0": "fundamental angular frequency", "kd": "capacitor-current damping gain",
         "Vdc": "dc-link voltage", "Td": "total digital delay",
         "LT": "transformer leakage inductance per inverter", "rating": "rated power"}


def _norton_stack(inverters: list[Inverter], s: np.ndarray, delay: str):
    """``norton`` of every inverter at ``s`` (1-D) in one broadcast evaluation.

    Each parameter becomes an ``(n_inv, 1)`` column against ``s``, or stays a
    scalar when all inverters share it (the responses are then formed once on
    the frequency axis only). Returns a :class:`Norton` of ``(n_inv, n_freq)``
    arrays, equal element by element to ``norton(inv, s, delay)``.
    """
    params = {}
    for name in NORTON_FIELDS:
        v = np.array([getattr(inv, name) for inv in inverters], dtype=float)
        params[name] = float(v[0]) if np.all(v == v[0]) else v[:, np.newaxis]
    out = norton_arrays(SimpleNamespace(**params), s, delay)
    shape = (len(inverters), s.size)
    return Norton(*(r if r.shape == shape else np.array(np.broadcast_to(r, shape), order="C")
                    for r in out))


def sweep(inverters: Mapping[str, Inverter], grid: Grid, frequency,
          delay: str = "exact") -> xr.Dataset:
    """Evaluate the inverters' Norton models and the grid on a frequency grid.

    Parameters
    ----------
    inverters : mapping of str to Inverter
        Labelled inverter classes.
    grid : Grid
        Grid seen from the common bus.
    frequency : array_like
        Frequencies [Hz], positive and strictly increasing.
    delay : str, default "exact"
        Delay model, a name of :data:`impedance.delay.DELAY_MODELS`.

    Returns
    -------
    xarray.Dataset
        Dims ``inverter`` x ``frequency``; complex ``Y_pv``, ``Y_eq``, ``G``,
        ``H_pv`` and ``Z_grid`` (frequency); every Table I parameter as a
        per-inverter coordinate; ``grid_L``, ``grid_R`` as scalar coordinates.
    """
    check_delay_model(delay)
    f = check_frequency(frequency)
    if not isinstance(inverters, Mapping) or len(inverters) == 0:
        raise PVHostingError("inverters must be a non-empty mapping of labels to Inverter")
    for label, inv in inverters.items():
        check_inverter(inv, f"inverters[{label!r}]")
    check_rl_grid(grid)
    labels = [str(k) for k in inverters]
    if len(set(labels)) != len(labels):
        raise PVHostingError("inverter labels must be unique")
    s = 2j * np.pi * f
    stack = _norton_stack(list(inverters.values()), s, delay)._asdict()
    dims = ("inverter", "frequency")
    data_vars = {
        "Y_pv": (dims, stack["Y_pv"], {"units": "S", "long_name": "Norton admittance of one inverter behind LT (eq. 7)"}),
        "Y_eq": (dims, stack["Y_eq"], {"units": "S", "long_name": "output admittance of one inverter at its LCL terminal (eq. 9)"}),
        "G": (dims, stack["G"], {"units": "1", "long_name": "closed-loop current gain on a stiff terminal (eq. 8)"}),
        "H_pv": (dims, stack["H_pv"], {"units": "1", "long_name": "Norton source gain i_pv/i_s* behind LT (eq. 6)"}),
        "Z_grid": (("frequency",), grid_impedance(grid, s), {"units": "Ohm", "long_name": "grid impedance R + sL"}),
    }
    coords = {
        "frequency": ("frequency", f, {"units": "Hz", "long_name": "frequency"}),
        "inverter": ("inverter", np.array(labels, dtype=object), {"long_name": "inverter class label"}),
        "grid_L": ((), grid.L, {"units": "H", "long_name": "grid inductance"}),
        "grid_R": ((), grid.R, {"units": "Ohm", "long_name": "grid resistance"}),
    }
    for field in INVERTER_FIELDS:
        coords[field] = ("inverter", np.array([getattr(inv, field) for inv in inverters.values()]),
                         {"units": _UNITS[field], "long_name": _LONG[field]})
    return make_dataset("admittance_sweep", data_vars, coords,
                        {"delay_model": delay, "delay_model_description": DELAY_MODELS[delay]},
                        title="Norton admittances of PV inverter classes and the grid impedance "
                              "against frequency")


def inverters_from_sweep(ds) -> dict[str, Inverter]:
    """Rebuild the ``Inverter`` objects from a sweep's per-inverter coordinates."""
    names = list(INVERTER_FIELDS)         # the Table I fields; pll etc. are not swept
    return {str(lbl): Inverter(**{n: float(ds[n].values[i]) for n in names})
            for i, lbl in enumerate(ds["inverter"].values)}
