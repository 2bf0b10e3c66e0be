"""The one builder and the one validator of pvhosting Datasets.

Every Dataset follows the CF conventions (``Conventions = "CF-1.9"``) so that
CF tools read its archives: global attributes ``title``, ``history`` (when and
by which command line it was made), ``source`` (the toolkit and its version),
``references`` (the paper) and ``comment``, the toolkit's own conventions:
frequency coordinate ``frequency`` in Hz; complex responses at ``s = j 2 pi
f``; currents flow out of the inverters into the grid; ``Y_pv`` and
``Z_grid`` are referred to the inverters' low-voltage side. Every variable
carries ``long_name``, every numeric one ``units`` (SI, written as udunits
reads them; ``"1"`` for a count or a ratio) and a string one none; a 0/1 or
coded variable carries ``flag_values`` and ``flag_meanings``. What netCDF
cannot store as it is (complex values, string dimension coordinates) the
archive encodes (:mod:`impedance.archive`).
"""

from __future__ import annotations

import functools
import shlex
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from .errors import PVHostingError

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["TOOLKIT", "toolkit_version", "CONVENTIONS", "REFERENCES", "COMMENT",
           "SHARED_VARIABLES", "make_dataset", "validate_dataset", "default_title",
           "history_line", "decimal_axis", "boundary_coordinate"]

TOOLKIT = "pvhosting"
#: the CF version the Datasets and archives follow
CONVENTIONS = "CF-1.9"
#: the seed paper, the global attribute ``references`` of every Dataset
REFERENCES = ('Liu, Zhou, Molinas, "Impact of Digital Time Delay on the Stable Grid Hosting '
              'Capacity of Large-scale Centralized Photovoltaic Plant"')
#: the toolkit's own conventions, the global attribute ``comment`` of every Dataset
COMMENT = ("frequency coordinate in Hz; complex responses at s = j*2*pi*frequency; "
           "currents out of the inverters towards the grid; admittances and impedances "
           "referred to the inverters' low-voltage side; SI units")
#: global attributes every Dataset has (CF-1.9, section 2.6.2)
GLOBAL_ATTRIBUTES = ("Conventions", "title", "history", "source", "references")
#: attributes of the variables that several kinds of Dataset hold: one name, one unit and
#: one meaning in every archive
SHARED_VARIABLES = {
    "critical_count": {"units": "1", "long_name": "count of the added class at which stability "
                                                  "changes"},
    "crossing_frequency": {"units": "Hz", "long_name": "frequency at which closed-loop poles "
                                                       "cross the imaginary axis"},
    "hosting_power": {"units": "W", "long_name": "rated power of the added inverters at the "
                                                 "hosting count"},
}


@functools.lru_cache(maxsize=1)
def toolkit_version() -> str:
    """Installed version of pvhosting, or ``"0+unknown"`` when run from a tree (read once
    per process: each reading parses the package's metadata, 3-4 ms, and every Dataset's
    history asks for it)."""
    try:
        return metadata.version(TOOLKIT)
    except metadata.PackageNotFoundError:
        return "0+unknown"


def history_line() -> str:
    """One line of a ``history`` attribute: UTC time, the command that ran, toolkit version.

    ``"2026-05-04T10:20:30Z pvhosting sweep --output s.nc (pvhosting 0.1.0)"``; the
    command is this process's command line (``sys.argv``, the program by its file name).
    """
    when = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    argv = [str(a) for a in sys.argv] or [""]
    program = Path(argv[0]).name
    if not program or program in ("-c", "-m") or program.endswith(".py"):
        argv = ["python"] + ([program] if program else []) + argv[1:]
    else:
        argv = [program] + argv[1:]
    return f"{when} {shlex.join(argv)} ({TOOLKIT} {toolkit_version()})"


def decimal_axis(values, digits: int = 12) -> np.ndarray:
    """``values`` rounded to ``digits`` significant decimal digits, as floats.

    An axis built by ``linspace`` (or ``k * Ts``) then holds the numbers a
    user types: ``np.linspace(60e-6, 82.5e-6, 4)[2]`` is 7.500000000000001e-05,
    its rounded value 7.5e-05, so that ``ds.sel(Td=75e-6)`` finds it. Zeros
    and non-finite values are kept.
    """
    v = np.asarray(values, dtype=float)
    out = v.copy()
    ok = np.isfinite(v) & (v != 0)
    x = v[ok]
    keep = digits - 1 - np.floor(np.log10(np.abs(x))).astype(int)     # decimals kept
    exact = np.abs(keep) <= 22                                        # 10**keep is a double
    p = 10.0 ** np.abs(np.where(exact, keep, 0))
    # an integer times or over an exact power of ten: the double nearest the decimal
    r = np.where(keep >= 0, np.round(x * p) / p, np.round(x / p) * p)
    r[~exact] = [float(f"{y:.{digits}g}") for y in x[~exact]]
    out[ok] = r
    return out


def boundary_coordinate(count: int) -> tuple:
    """The dimension coordinate ``boundary`` of ``count`` critical counts, the same in
    every Dataset: ``(dims, values, attrs)`` for :func:`make_dataset`."""
    return ("boundary", np.arange(count), {
        "units": "1", "long_name": "boundary index: 0 the first critical count (the lower "
                                   "boundary), 1 the second (the upper), ..."})


def default_title(kind: str) -> str:
    """The ``title`` of a Dataset of ``kind`` whose builder names none."""
    return f"{TOOLKIT} {kind.replace('_', ' ')}"


def make_dataset(kind: str, data_vars: dict, coords: dict, attrs: dict | None = None,
                 title: str | None = None) -> xr.Dataset:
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
    title : str, optional
        What the Dataset holds, in words (the CF global attribute ``title``);
        default from ``kind``.
    """
    import xarray as xr  # here, not at the top: ``import impedance`` stays quick
    ds = xr.Dataset(data_vars=data_vars, coords=coords)
    version = toolkit_version()
    ds.attrs.update({"Conventions": CONVENTIONS, "title": title or default_title(kind),
                     "history": history_line(), "source": f"{TOOLKIT} {version}",
                     "references": REFERENCES, "comment": COMMENT,
                     "toolkit": TOOLKIT, "toolkit_version": version, "pvhosting_kind": kind})
    ds.attrs.update(attrs or {})
    validate_dataset(ds)
    return ds


def validate_dataset(ds) -> xr.Dataset:
    """Check that ``ds`` is a pvhosting Dataset; return it or raise ``ValueError``.

    Checks: it is an :class:`xarray.Dataset` made by :func:`make_dataset`
    (attributes ``toolkit`` and ``pvhosting_kind``) with the CF global
    attributes ``Conventions``, ``title``, ``history``, ``source`` and
    ``references``; every variable and coordinate has ``long_name``, a
    numeric one ``units`` and a string one none; ``flag_values`` (of the
    variable's type) and ``flag_meanings`` name the same flags; a ``frequency`` coordinate is
    in Hz, positive and strictly increasing; attributes are strings or
    numbers (what netCDF can store).
    """
    import xarray as xr
    if not isinstance(ds, xr.Dataset):
        raise PVHostingError(f"expected an xarray.Dataset made by pvhosting, got {type(ds).__name__}")
    if ds.attrs.get("toolkit") != TOOLKIT or "pvhosting_kind" not in ds.attrs:
        raise PVHostingError("Dataset is not a pvhosting Dataset (attrs 'toolkit' and "
                         "'pvhosting_kind' missing); build it with impedance.dataset.make_dataset")
    for key in GLOBAL_ATTRIBUTES:
        value = ds.attrs.get(key)
        if not isinstance(value, str) or not value.strip():
            raise PVHostingError(f"global attribute {key!r} must be a non-empty string (CF), got "
                                 f"{value!r}")
    if not ds.attrs["Conventions"].startswith("CF-"):
        raise PVHostingError(f"global attribute 'Conventions' must name a CF version, e.g. "
                             f"{CONVENTIONS!r}, got {ds.attrs['Conventions']!r}")
    for name, var in ds.variables.items():
        if "long_name" not in var.attrs:
            raise PVHostingError(f"variable {name!r} lacks the attribute 'long_name'")
        text = var.dtype.kind in "OSU"
        if text and "units" in var.attrs:
            raise PVHostingError(f"variable {name!r} holds strings and has units "
                                 f"{var.attrs['units']!r}; strings have none (CF)")
        if not text and "units" not in var.attrs:
            raise PVHostingError(f"variable {name!r} lacks the attribute 'units'")
    for name, var in ds.variables.items():
        if "flag_values" in var.attrs or "flag_meanings" in var.attrs:
            values = np.atleast_1d(var.attrs.get("flag_values", []))
            meanings = str(var.attrs.get("flag_meanings", "")).split()
            if values.size == 0 or len(meanings) != values.size:
                raise PVHostingError(f"variable {name!r}: flag_values {values.tolist()} and "
                                     f"flag_meanings {meanings} must name each flag once")
            if values.dtype != var.dtype:
                raise PVHostingError(f"variable {name!r}: flag_values must have its type "
                                     f"{var.dtype}, got {values.dtype}")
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
