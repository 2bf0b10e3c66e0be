"""Scan files: CSV and netCDF readers and writers for :class:`impedance.Scan`.

CSV format
----------
Optional comment lines ``# key = value`` (``kind``, ``frame``, ``f1_Hz``,
``axis_poles_Hz`` as a ``;``-separated list, ``open_loop_rhp_poles``), then
one header row, then one row per frequency. The first column is the
frequency in Hz, named ``frequency_Hz`` or ``frequency [Hz]``. The other
columns give the matrix entries row-major (siso: one entry; dq: dd, dq, qd,
qq), each either as a pair ``<name>_real,<name>_imag`` or as one column of
Python complex strings (``1.5-2e-3j``). A column name may carry its unit in
brackets, which must then be ``S`` for an admittance and ``Ohm`` for an
impedance. Example (a dq admittance)::

    # kind = admittance
    # frame = dq
    # f1_Hz = 50.0
    frequency_Hz,Ydd_real [S],Ydd_imag [S],Ydq [S],Yqd [S],Yqq_real [S],Yqq_imag [S]
    1.0,0.5,-0.1,0.02+0.01j,-0.02-0.01j,0.5,-0.1
    2.0,0.49,-0.12,0.021+0.011j,-0.021-0.011j,0.49,-0.12

The writer uses ``repr`` of each float (shortest round-trip form), so a
written scan reads back bit for bit.

netCDF format
-------------
A pvhosting Dataset (``pvhosting_kind = "scan"``) written by
:func:`impedance.write_archive`: variable ``response`` on ``frequency``
[Hz] (and ``row``, ``col`` for dq), complex stored as ``_real``/``_imag``
pairs; attributes ``kind``, ``frame``, ``f1`` [Hz], ``axis_poles`` [Hz] (a
``;``-separated string), ``open_loop_rhp_poles`` (a number or ``"unknown"``).
"""

from __future__ import annotations

import csv
import io
import os
import re
from pathlib import Path

import numpy as np

from .archive import _create_temporary, _rename_no_clobber, open_archive, write_archive
from .dataset import make_dataset
from .scan import Scan

__all__ = ["read_scan", "write_scan"]

_UNITS = {"admittance": "S", "impedance": "Ohm"}
_DQ_NAMES = ("dd", "dq", "qd", "qq")
_HEADER = re.compile(r"^\s*(.*?)\s*(?:\[([^\]]*)\])?\s*$")


def _list(text: str) -> tuple:
    return tuple(float(x) for x in text.split(";") if x.strip())


def write_scan(scan: Scan, path, overwrite: bool = False) -> Path:
    """Write ``scan`` to ``path`` (``.csv`` or ``.nc``), atomically.

    Parameters
    ----------
    scan : Scan
    path : str or Path
        Destination; its suffix chooses the format.
    overwrite : bool, default False
        Replace an existing file; otherwise an existing file is an error.
    """
    if not isinstance(scan, Scan):
        raise ValueError(f"scan must be a Scan, got {type(scan).__name__}")
    path = Path(path)
    suffix = path.suffix.lower()
    poles = ";".join(repr(p) for p in scan.axis_poles)
    P = scan.open_loop_rhp_poles
    if suffix == ".nc":
        dims = ("frequency",) if scan.frame == "siso" else ("frequency", "row", "col")
        coords = {"frequency": ("frequency", scan.frequency, {"units": "Hz", "long_name": "frequency"})}
        if scan.frame == "dq":
            coords["row"] = ("row", ["d", "q"], {"units": "1", "long_name": "dq output axis"})
            coords["col"] = ("col", ["d", "q"], {"units": "1", "long_name": "dq input axis"})
        ds = make_dataset("scan", {"response": (dims, scan.values, {
            "units": _UNITS[scan.kind], "long_name": f"{scan.frame} {scan.kind}"})}, coords,
            {"kind": scan.kind, "frame": scan.frame, "f1": scan.f1, "axis_poles": poles,
             "open_loop_rhp_poles": "unknown" if P is None else int(P)})
        return write_archive(ds, path, overwrite=overwrite)
    if suffix != ".csv":
        raise ValueError(f"path {str(path)!r}: unknown scan format {suffix!r}; use .csv or .nc")
    if path.exists() and not overwrite:
        raise ValueError(f"path {str(path)!r} exists; pass overwrite=True to replace it")
    if not path.parent.is_dir():
        raise ValueError(f"path {str(path)!r}: directory {str(path.parent)!r} does not exist")
    unit = _UNITS[scan.kind]
    letter = "Y" if scan.kind == "admittance" else "Z"
    names = [letter] if scan.frame == "siso" else [letter + n for n in _DQ_NAMES]
    buf = io.StringIO()
    buf.write(f"# pvhosting scan\n# kind = {scan.kind}\n# frame = {scan.frame}\n"
              f"# f1_Hz = {scan.f1!r}\n# axis_poles_Hz = {poles}\n"
              f"# open_loop_rhp_poles = {'unknown' if P is None else int(P)}\n")
    header = ["frequency_Hz"] + [f"{n}_{part} [{unit}]" for n in names for part in ("real", "imag")]
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    flat = scan.values.reshape(scan.frequency.size, -1)
    for f, row in zip(scan.frequency, flat):
        writer.writerow([repr(float(f))] + [repr(float(x)) for v in row for x in (v.real, v.imag)])
    tmp = _create_temporary(path)
    try:
        tmp.write_text(buf.getvalue())
        if overwrite:
            os.replace(tmp, path)
        else:
            _rename_no_clobber(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _pick(name, given, found, where, convert=str):
    if given is None:
        if found is None:
            raise ValueError(f"{where}: {name} not given and not in the file; pass {name}=...")
        return convert(found)
    if found is not None and convert(found) != given:
        raise ValueError(f"{where}: {name}={given!r} contradicts the file's {name} = {found!r}")
    return given


def read_scan(path, kind: str | None = None, frame: str | None = None, f1: float | None = None,
              axis_poles=None, open_loop_rhp_poles: int | None = None) -> Scan:
    """Read a scan from a ``.csv`` or ``.nc`` file (formats: module docstring).

    Parameters
    ----------
    path : str or Path
    kind : {"admittance", "impedance"}, optional
        Required unless the file says it; must agree with the file if both do.
    frame : {"siso", "dq"}, optional
        Default from the file, else from the number of entries (1 or 4).
    f1 : float, optional
        dq frame frequency [Hz]; default from the file, else 50.
    axis_poles : sequence of float, optional
        [Hz]; default from the file, else none.
    open_loop_rhp_poles : int, optional
        Default from the file, else unknown.

    Returns
    -------
    Scan
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"scan file {str(path)!r} does not exist")
    suffix = path.suffix.lower()
    if suffix == ".nc":
        ds = open_archive(path)
        if ds.attrs.get("pvhosting_kind") != "scan" or "response" not in ds:
            raise ValueError(f"{path}: not a pvhosting scan archive (pvhosting_kind "
                             f"{ds.attrs.get('pvhosting_kind')!r})")
        a = ds.attrs
        meta = {"kind": a.get("kind"), "frame": a.get("frame"), "f1": a.get("f1"),
                "axis_poles": a.get("axis_poles"), "P": a.get("open_loop_rhp_poles")}
        f, values = ds["frequency"].values, ds["response"].values
    elif suffix == ".csv":
        f, values, meta = _read_csv(path)
    else:
        raise ValueError(f"{path}: unknown scan format {suffix!r}; use .csv or .nc")
    where = str(path)
    kind = _pick("kind", kind, meta["kind"], where)
    entries = values.shape[1] if values.ndim == 2 else values[0].size
    if frame is None and meta["frame"] is None:
        frame = {1: "siso", 4: "dq"}.get(entries)
        if frame is None:
            raise ValueError(f"{where}: frame not given and not in the file, and {entries} matrix "
                             "entries fit neither siso (1) nor dq (4); pass frame=...")
    else:
        frame = _pick("frame", frame, meta["frame"], where)
    if f1 is None and meta["f1"] is None:
        f1 = 50.0
    else:
        f1 = _pick("f1", None if f1 is None else float(f1), meta["f1"], where, float)
    if axis_poles is None:
        found = meta["axis_poles"]
        axis_poles = _list(found) if isinstance(found, str) else ()
    if open_loop_rhp_poles is None and meta["P"] not in (None, "unknown", ""):
        open_loop_rhp_poles = int(meta["P"])
    n = f.size
    if values.ndim == 2:                                      # CSV: (n, entries)
        want = 1 if frame == "siso" else 4
        if values.shape[1] != want:
            raise ValueError(f"{where}: frame {frame!r} needs {want} matrix entries, the file "
                             f"has {values.shape[1]}")
        values = values[:, 0] if frame == "siso" else values.reshape(n, 2, 2)
    try:
        return Scan(f, values, kind, frame, f1, axis_poles, open_loop_rhp_poles)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def _read_csv(path: Path):
    text = path.read_text()
    meta = {"kind": None, "frame": None, "f1": None, "axis_poles": None, "P": None}
    keys = {"kind": "kind", "frame": "frame", "f1_Hz": "f1", "axis_poles_Hz": "axis_poles",
            "open_loop_rhp_poles": "P"}
    rows = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        if line.lstrip().startswith("#"):
            key, eq, value = line.lstrip()[1:].partition("=")
            if eq and key.strip() in keys:
                meta[keys[key.strip()]] = value.strip()
            continue
        if line.strip():
            rows.append((lineno, line))
    if meta["f1"] is not None:
        try:
            meta["f1"] = float(meta["f1"])
        except ValueError:
            raise ValueError(f"{path}: f1_Hz = {meta['f1']!r} is not a number") from None
    if not rows:
        raise ValueError(f"{path}: no header row")
    (head_line, head), data = rows[0], rows[1:]
    header = next(csv.reader([head]))
    parsed = [_HEADER.match(h).groups() for h in header]
    names = [n for n, _ in parsed]
    units = [u.strip() if u is not None else None for _, u in parsed]
    fname, funit = names[0], units[0]
    if not (fname == "frequency_Hz" and funit in (None, "Hz")) and not (fname == "frequency" and funit == "Hz"):
        raise ValueError(f"{path}: line {head_line}: first column must be 'frequency_Hz' or "
                         f"'frequency [Hz]', got {header[0]!r}")
    # group columns into entries: <name>_real,<name>_imag pairs or one complex column
    entries, j = [], 1
    while j < len(names):
        if names[j].endswith("_real"):
            base = names[j][:-5]
            if j + 1 >= len(names) or names[j + 1] != base + "_imag":
                raise ValueError(f"{path}: column {header[j]!r} needs a following '{base}_imag' column")
            entries.append((j, j + 1))
            j += 2
        elif names[j].endswith("_imag"):
            raise ValueError(f"{path}: column {header[j]!r} has no preceding '_real' column")
        else:
            entries.append((j,))
            j += 1
    if not entries:
        raise ValueError(f"{path}: line {head_line}: no response columns after {header[0]!r}")
    given_units = {u for u in units[1:] if u is not None}
    if len(given_units) > 1:
        raise ValueError(f"{path}: response columns have different units {sorted(given_units)}")
    unit_kind = {v: k for k, v in _UNITS.items()}
    if given_units:
        u = given_units.pop()
        if u not in unit_kind:
            raise ValueError(f"{path}: unit [{u}] is neither [S] (admittance) nor [Ohm] (impedance)")
        if meta["kind"] is not None and unit_kind[u] != meta["kind"]:
            raise ValueError(f"{path}: unit [{u}] contradicts kind = {meta['kind']}")
        meta["kind"] = meta["kind"] or unit_kind[u]
    if not data:
        raise ValueError(f"{path}: no data rows after the header")
    f = np.empty(len(data))
    values = np.empty((len(data), len(entries)), dtype=complex)
    for r, (lineno, line) in enumerate(data):
        cells = next(csv.reader([line]))
        if len(cells) != len(header):
            raise ValueError(f"{path}: line {lineno}: {len(cells)} cells, the header has {len(header)}")
        f[r] = _number(cells[0], float, path, lineno, header[0])
        for e, cols in enumerate(entries):
            if len(cols) == 2:
                values[r, e] = complex(_number(cells[cols[0]], float, path, lineno, header[cols[0]]),
                                       _number(cells[cols[1]], float, path, lineno, header[cols[1]]))
            else:
                values[r, e] = _number(cells[cols[0]], complex, path, lineno, header[cols[0]])
    bad = np.flatnonzero(np.diff(f) <= 0)
    if bad.size:
        r = int(bad[0]) + 1
        raise ValueError(f"{path}: line {data[r][0]}: frequency {float(f[r])!r} Hz does not exceed the "
                         f"previous {float(f[r - 1])!r} Hz (frequencies must be strictly increasing)")
    return f, values, meta


def _number(cell: str, convert, path, lineno, column):
    try:
        x = convert(cell.strip().replace(" ", ""))
    except ValueError:
        raise ValueError(f"{path}: line {lineno}, column {column!r}: cannot read {cell!r} "
                         "as a number") from None
    if not np.isfinite(x):
        raise ValueError(f"{path}: line {lineno}, column {column!r}: {cell!r} is not finite")
    return x
