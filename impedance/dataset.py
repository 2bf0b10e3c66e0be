"""The one builder and the one validator of pvhosting Datasets.

Conventions (stored in every Dataset's ``conventions`` attribute): frequency
coordinate ``frequency`` in Hz; complex responses at ``s = j 2 pi f``;
currents flow out of the inverters into the grid; ``Y_pv`` and ``Z_grid`` are
referred to the inverters' low-voltage side. Every variable and coordinate
carries ``units`` and ``long_name``.
"""

from __future__ import annotations

from importlib import metadata
from typing import TYPE_CHECKING

import numpy as np
from .errors import PVHostingError

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["TOOLKIT", "toolkit_version", "CONVENTIONS", "make_dataset", "validate_dataset"]

TOOLKIT = "pvhosting"
CONVENTIONS = ("frequency coordinate in Hz; complex responses at s = j*2*pi*frequency; "
               "currents out of the inverters towards the grid; admittances and impedances "
               "referred to the inverters' low-voltage side; SI units")


def toolkit_version() -> str:
    """Installed version of pvhosting, or ``"0+unknown"`` when run from a tree."""
    try:
        return metadata.version(TOOLKIT)
    except metadata.PackageNotFoundError:
        return "0+unknown"


def make_dataset(kind: str, data_vars: dict, coords: dict, attrs: dict | None = None) -> xr.Dataset:
    """Build a pvhosting Dataset and validate it.

    Parameters
    ----------
    kind : str
        What the Dataset holds (``"admittance_sweep"``, ``"critical_counts"``,
        ``"simulation"``, ...), stored as attribute ``pvhosting_kind``.
    data_vars, coords : dict
        As for :class:`xarray.Dataset`; each entry ``(dims, values, attrs)``
        with ``units`` and ``long_name`` in ``attrs``.
    attrs : dict, optional
        Further global attributes (numbers or strings).
    """
    import xarray as xr  # here, not at the top: ``import impedance`` stays quick
    ds = xr.Dataset(data_vars=data_vars, coords=coords)
    ds.attrs.update({"toolkit": TOOLKIT, "toolkit_version": toolkit_version(),
                     "pvhosting_kind": kind, "conventions": CONVENTIONS})
    ds.attrs.update(attrs or {})
    validate_dataset(ds)
    return ds


def validate_dataset(ds) -> xr.Dataset:
    """Check that ``ds`` is a pvhosting Dataset; return it or raise ``ValueError``.

    Checks: it is an :class:`xarray.Dataset` made by :func:`make_dataset`
    (attributes ``toolkit`` and ``pvhosting_kind``); every variable and
    coordinate has ``units`` and ``long_name``; a ``frequency`` coordinate is
    in Hz, positive and strictly increasing; attributes are strings or
    numbers (what netCDF can store).
    """
    import xarray as xr
    if not isinstance(ds, xr.Dataset):
        raise PVHostingError(f"expected an xarray.Dataset made by pvhosting, got {type(ds).__name__}")
    if ds.attrs.get("toolkit") != TOOLKIT or "pvhosting_kind" not in ds.attrs:
        raise PVHostingError("Dataset is not a pvhosting Dataset (attrs 'toolkit' and "
                         "'pvhosting_kind' missing); build it with impedance.dataset.make_dataset")
    for name, var in ds.variables.items():
        for key in ("units", "long_name"):
            if key not in var.attrs:
                raise PVHostingError(f"variable {name!r} lacks the attribute {key!r}")
    if "frequency" in ds.coords:
        f = ds["frequency"]
        if f.attrs.get("units") != "Hz":
            raise PVHostingError(f"frequency must be in Hz, got units {f.attrs.get('units')!r}")
        fv = np.asarray(f.values, dtype=float)
        if fv.ndim != 1 or fv.size == 0 or np.any(fv <= 0) or np.any(np.diff(fv) <= 0):
            raise PVHostingError("frequency must be a non-empty, positive, strictly increasing "
                             "1-D coordinate [Hz]")
    for where, attrs in [("global", ds.attrs)] + [(n, v.attrs) for n, v in ds.variables.items()]:
        for key, value in attrs.items():
            if isinstance(value, bool) or not isinstance(value, (str, int, float, np.number,
                                                                  np.ndarray, list, tuple)):
                raise PVHostingError(f"attribute {key!r} of {where} must be a string or a number, "
                                 f"got {type(value).__name__}")
    return ds
