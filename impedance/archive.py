"""netCDF-4 archives of pvhosting Datasets, in the CF conventions (CF-1.9).

An archive holds the Dataset as built (:mod:`impedance.dataset`: global
attributes, units, flags), with two encodings for what netCDF and CF cannot
store as it is, both undone by :func:`open_archive`:

* netCDF has no complex type. A complex variable ``X`` is stored as two float64
  variables ``X_real`` and ``X_imag`` that keep ``X``'s attributes plus
  ``complex_part`` ("real" or "imag") and ``complex_variable`` ("X"); where
  such pairs exist, the global attribute ``complex_encoding`` says so in
  words, so that any netCDF reader (ncdump, netCDF4-python, xarray alone) can
  rebuild ``X = X_real + 1j X_imag``.
* A CF coordinate variable is numeric. A dimension ``D`` labelled by strings
  (``inverter``, ``variant``, dq ``row``/``col``) is stored as the index
  ``D = 0, 1, ...`` and the labels as the auxiliary coordinate ``D_label``
  (CF section 6.1), which has the attribute ``labels_of = "D"``.

Coordinates carry no ``_FillValue`` (CF section 2.5.1); strings are stored as
character arrays (UTF-8, CF section 2.2). An archive written
before this layout (a lowercase ``conventions`` attribute, no
``Conventions``) is read as well: its global attributes are completed and the
units of its string variables dropped, its variables are kept as written.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import xarray as xr

from .dataset import CONVENTIONS, REFERENCES, TOOLKIT, default_title, history_line, validate_dataset
from .errors import PVHostingError

__all__ = ["write_archive", "open_archive", "create_temporary", "rename_no_clobber"]

COMPLEX_ENCODING = ("complex variable X stored as float64 variables X_real and X_imag "
                    "(attributes complex_variable='X', complex_part='real'/'imag'); X = X_real + 1j*X_imag")
#: attribute of the auxiliary coordinate ``D_label`` that holds the labels of dimension ``D``
LABELS_OF = "labels_of"


def _is_text(var) -> bool:
    return var.dtype.kind in "OSU"


def _split_complex(ds: xr.Dataset) -> xr.Dataset:
    import xarray as xr  # xarray (and netCDF4) only where archives are written or read
    out = ds.copy()
    for name in list(ds.variables):
        var = ds[name].variable
        if not np.iscomplexobj(var.values):
            continue
        is_coord = name in ds.coords
        out = out.drop_vars(name)
        for part, values in (("real", var.values.real), ("imag", var.values.imag)):
            attrs = dict(var.attrs, complex_variable=name, complex_part=part)
            new = xr.Variable(var.dims, np.ascontiguousarray(values), attrs)
            if is_coord:
                out = out.assign_coords({f"{name}_{part}": new})
            else:
                out[f"{name}_{part}"] = new
    if any(np.iscomplexobj(v.values) for v in ds.variables.values()):
        out.attrs["complex_encoding"] = COMPLEX_ENCODING
    return out


def _index_labels(ds: xr.Dataset) -> xr.Dataset:
    """Each string dimension coordinate ``D`` as the index ``D`` and the labels ``D_label``."""
    import xarray as xr
    out = ds
    for dim in ds.dims:
        if dim not in ds.coords or not _is_text(ds[dim].variable):
            continue
        label = f"{dim}_label"
        if label in ds.variables:
            raise PVHostingError(f"ds: the labels of dimension {dim!r} are stored as {label!r}, "
                                 f"but the Dataset already has a variable {label!r}")
        var = ds[dim].variable
        index = xr.Variable((dim,), np.arange(var.size),
                            {"units": "1", "long_name": f"index of {label}"})
        labels = xr.Variable((dim,), var.values, dict(var.attrs, **{LABELS_OF: dim}))
        out = out.drop_vars(dim).assign_coords({dim: index, label: labels})
    return out


def _join_labels(ds: xr.Dataset) -> xr.Dataset:
    """Undo :func:`_index_labels`: ``D_label`` becomes the dimension coordinate ``D``."""
    out = ds
    for name in list(ds.variables):
        var = ds.variables[name]
        dim = var.attrs.get(LABELS_OF)
        if dim is None:
            continue
        if var.dims != (dim,):
            raise PVHostingError(f"variable {name!r} holds the labels of dimension {dim!r} but "
                                 f"lies on {var.dims}")
        attrs = {k: v for k, v in var.attrs.items() if k != LABELS_OF}
        out = out.drop_vars([name] + ([dim] if dim in out.variables else []))
        out = out.assign_coords({dim: (dim, var.values, attrs)})
    return out


def _previous_layout(ds: xr.Dataset) -> xr.Dataset:
    """An archive written before the CF layout, with the CF global attributes completed
    and no units on its strings; its variables as written."""
    attrs = dict(ds.attrs)
    if attrs.get("toolkit") != TOOLKIT or "Conventions" in attrs:
        return ds
    comment = attrs.pop("conventions", None)
    old = attrs.get("toolkit_version", "an unknown version")
    cf = {"Conventions": CONVENTIONS, "title": default_title(str(attrs.get("pvhosting_kind", ""))),
          "history": f"{history_line()}: read an archive of {TOOLKIT} {old} (written before "
                     f"the {CONVENTIONS} layout)",
          "source": f"{TOOLKIT} {old}", "references": REFERENCES}
    if comment is not None:
        cf["comment"] = comment
    out = ds.copy()
    out.attrs = {**cf, **attrs}
    for name, var in out.variables.items():
        if _is_text(var):
            var.attrs.pop("units", None)
    return out


def _encode(ds: xr.Dataset):
    """The Dataset as stored, and its netCDF encoding: no _FillValue on coordinates,
    strings as character arrays (which every CF version and tool reads)."""
    out = _index_labels(_split_complex(ds))
    encoding = {name: {"dtype": "S1"} if _is_text(var) else {"_FillValue": None}
                for name, var in out.variables.items() if _is_text(var) or name in out.coords}
    return out, encoding


def _join_complex(ds: xr.Dataset) -> xr.Dataset:
    import xarray as xr
    out = ds
    for name in list(ds.variables):
        var = ds.variables[name]
        if var.attrs.get("complex_part") != "real":
            continue
        base = var.attrs["complex_variable"]
        imag = ds.variables[f"{base}_imag"]
        if var.attrs.get("units") != imag.attrs.get("units"):
            raise PVHostingError(f"{name} has units {var.attrs.get('units')!r} but {base}_imag has "
                             f"{imag.attrs.get('units')!r}; the parts of one complex variable "
                             "share their units")
        attrs = {k: v for k, v in var.attrs.items() if k not in ("complex_variable", "complex_part")}
        # not re + 1j*im: 1j*inf gives a NaN real part and -0.0 + 0.0 loses the sign
        values = np.empty(var.shape, dtype=np.result_type(var.dtype, np.complex64))
        values.real, values.imag = var.values, imag.values
        joined = xr.Variable(var.dims, values, attrs)
        is_coord = name in ds.coords
        out = out.drop_vars([name, f"{base}_imag"])
        out = out.assign_coords({base: joined}) if is_coord else out.assign({base: joined})
    out.attrs.pop("complex_encoding", None)
    return out


def write_archive(ds: xr.Dataset, path, overwrite: bool = False) -> Path:
    """Write a pvhosting Dataset to a netCDF-4 file, atomically.

    The file is written to a temporary file beside ``path`` (created with the
    permissions of a plain ``open``, i.e. 0o666 less the umask) and then moved
    into place: renamed over an old file with ``overwrite=True``, otherwise
    hard-linked, which fails if ``path`` appeared meanwhile. An error leaves
    neither a half-written ``path`` nor the temporary file.

    Parameters
    ----------
    ds : xarray.Dataset
        A Dataset made by pvhosting (see :func:`impedance.dataset.validate_dataset`).
    path : str or Path
        Destination ``.nc`` file; its directory must exist.
    overwrite : bool, default False
        Replace an existing file; otherwise an existing file is an error.

    Returns
    -------
    Path
        The written file.
    """
    try:
        validate_dataset(ds)
    except ValueError as exc:
        raise PVHostingError(f"ds: {exc}") from None
    user = path = Path(path)
    if path.is_symlink():                      # write the link's target, never replace the link
        path = path.resolve()
    if path.is_dir():
        raise PVHostingError(f"path {str(user)!r} is a directory; name a file")
    if path.exists() and not overwrite:
        raise PVHostingError(f"path {str(path)!r} exists; pass overwrite=True to replace it")
    if not path.parent.is_dir():
        raise PVHostingError(f"path {str(path)!r}: directory {str(path.parent)!r} does not exist")
    encoded, encoding = _encode(ds)
    try:
        tmp = create_temporary(path)
    except OSError as exc:
        raise PVHostingError(f"path {str(user)!r} cannot be written ({exc.strerror})") from None
    try:
        encoded.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=encoding)
        if overwrite:
            os.replace(tmp, path)
        else:
            rename_no_clobber(tmp, path)
    except OSError as exc:                     # never name the temporary file
        reason = (exc.strerror or str(exc) or type(exc).__name__).replace(str(tmp), str(user))
        raise PVHostingError(f"path {str(user)!r}: writing failed ({reason})") from None
    finally:
        tmp.unlink(missing_ok=True)
    return user


def create_temporary(path: Path) -> Path:
    """Create an empty, new file beside ``path`` with the permissions a plain
    ``open`` would give (0o666 less the umask; ``tempfile.mkstemp`` gives 0o600,
    which the archive would keep after the rename)."""
    while True:
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
        try:
            os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
        except FileExistsError:
            continue
        return tmp


def rename_no_clobber(tmp: Path, path: Path) -> None:
    """Move ``tmp`` to ``path`` unless ``path`` has appeared meanwhile."""
    try:
        os.link(tmp, path)                     # atomic, fails if path exists
    except FileExistsError:
        raise PVHostingError(f"path {str(path)!r} exists; pass overwrite=True to replace it") from None
    except OSError:                            # file system without hard links
        if path.exists():
            raise PVHostingError(f"path {str(path)!r} exists; pass overwrite=True to replace it") from None
        os.replace(tmp, path)


def open_archive(path, validate: bool = True) -> xr.Dataset:
    """Read an archive written by :func:`write_archive` into memory.

    Parameters
    ----------
    path : str or Path
    validate : bool, default True
        Check the Dataset with :func:`impedance.dataset.validate_dataset`;
        ``False`` for a reader that checks what it needs itself (e.g. a scan
        whose frequency is in kHz, converted by :func:`impedance.read_scan`).

    Returns
    -------
    xarray.Dataset
        The Dataset as written: complex variables rebuilt, string labels as
        the dimension coordinates they were (module docstring).
    """
    path = Path(path)
    name = repr(str(path))
    if path.is_dir():
        raise PVHostingError(f"archive {name} is a directory, not a netCDF file")
    if not path.exists():
        raise PVHostingError(f"archive {name} does not exist")
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError as exc:
        raise PVHostingError(f"archive {name} cannot be read ({exc.strerror})") from None
    if not head:
        raise PVHostingError(f"archive {name} is empty (0 bytes)")
    if head[:4] != b"\x89HDF" and head[:3] != b"CDF":
        raise PVHostingError(f"archive {name} is not a netCDF file (it does not start with a "
                         "netCDF or HDF5 signature)")
    import xarray as xr
    try:
        # No CF time decoding: values come back as they were written, bit for bit.
        with xr.open_dataset(path, engine="netcdf4", decode_times=False,
                             decode_timedelta=False) as ds:
            loaded = ds.load()
    except (OSError, RuntimeError, ValueError, KeyError, IndexError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise PVHostingError(f"archive {name} is truncated or corrupt: netCDF cannot read it "
                         f"({reason})") from None
    try:
        joined = _previous_layout(_join_labels(_join_complex(loaded)))
        return validate_dataset(joined) if validate else joined
    except KeyError as exc:
        raise PVHostingError(f"archive {name}: complex variable lacks its part {exc}") from None
    except ValueError as exc:
        raise PVHostingError(f"archive {name}: {exc}") from None
