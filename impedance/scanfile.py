"""Scan files: CSV and netCDF readers and writers for :class:`impedance.Scan`.

Conventions (the same as :class:`impedance.Scan`)
--------------------------------------------------
* An admittance is ``Y = i / v`` with ``v`` the bus voltage (phase to
  neutral) at the element and ``i`` the current flowing *from the bus into
  the element*; an inverter's is its Norton admittance ``Y_pv`` (eq. 7), and
  a passive element has ``Re Y >= 0``. A tool that measures the current the
  inverter *delivers* gives ``-Y``: negate it before writing.
* dq entries are ``[[dd, dq], [qd, qq]]``, rows the responses (currents of an
  admittance), columns the excitations (voltages): ``Ydq = d i_d / d v_q``.
  The d axis is on the bus (PCC) voltage; a dq frequency is the frequency in
  the frame rotating at ``f1`` (a stationary-frame ``f`` appears at
  ``f - f1``). An R-L impedance is ``[[R + s L, -w1 L], [w1 L, R + s L]]``.

CSV format
----------
Optional comment lines ``# key = value`` (``kind``, ``frame``, ``f1_Hz``,
``axis_poles_Hz`` as a ``;``-separated list, ``open_loop_rhp_poles`` as a
whole number or ``unknown``, and the operating point ``P_W`` [W], ``Q_var``
[var], ``U_V`` [V rms phase-to-neutral], ``count``), then one header row,
then one row per frequency. A bad value is an error that names the field.
The first column is the frequency, named ``frequency_Hz`` or ``frequency
[Hz]`` (``kHz`` and ``MHz`` are converted). The other columns give the
matrix entries row-major (siso: one entry; dq: dd, dq, qd, qq), each either
as a pair ``<name>_real,<name>_imag`` or as one column of Python complex
strings (``1.5-2e-3j``). A column name may carry its unit in brackets, one
unit for all response columns: ``S``, ``mS``, ``uS``, ``kS`` (an admittance)
or ``Ohm``, ``mOhm``, ``uOhm``, ``kOhm``, ``MOhm`` (an impedance), converted
to S or Ohm; without a unit the values are S or Ohm. A UTF-8 byte-order mark
(Excel's "CSV UTF-8") is skipped. Example (a dq admittance)::

    # kind = admittance
    # frame = dq
    # f1_Hz = 50.0
    frequency_Hz,Ydd_real [S],Ydd_imag [S],Ydq [S],Yqd [S],Yqq_real [S],Yqq_imag [S]
    1.0,0.5,-0.1,0.02+0.01j,-0.02-0.01j,0.5,-0.1
    2.0,0.49,-0.12,0.021+0.011j,-0.021-0.011j,0.49,-0.12

The writer uses ``repr`` of each float (shortest round-trip form) in S or
Ohm and Hz, so a written scan reads back bit for bit.

netCDF format
-------------
A pvhosting Dataset (``pvhosting_kind = "scan"``) written by
:func:`impedance.write_archive`: variable ``response`` on ``frequency``
(and ``row``, ``col`` for dq, labelled ``d``, ``q`` by ``row_label``,
``col_label``), complex stored as ``response_real`` / ``response_imag``; attributes ``kind``, ``frame``, ``f1`` [Hz],
``axis_poles`` [Hz] (a ``;``-separated string), ``open_loop_rhp_poles`` (a
number or ``"unknown"``) and, when known, ``P_W``, ``Q_var``, ``U_V``,
``count``. The reader honours the ``units`` attribute of ``frequency``
(``Hz``, ``kHz``, ``MHz``) and of the response parts (the units of the CSV
columns, the same for both parts) and refuses any other.
"""

from __future__ import annotations

import csv
import io
import os
import re
from pathlib import Path

import numpy as np

from .archive import create_temporary, open_archive, rename_no_clobber, write_archive
from .dataset import make_dataset
from .checks import check_real
from .ports import FRAMES, KINDS
from .scan import FREQUENCY_UNITS, OPERATING_POINT_FIELDS, RESPONSE_UNITS, Scan
from .errors import PVHostingError

__all__ = ["read_scan", "write_scan"]

_UNITS = {"admittance": "S", "impedance": "Ohm"}
_DQ_NAMES = ("dd", "dq", "qd", "qq")
_HEADER = re.compile(r"^\s*(.*?)\s*(?:\[([^\]]*)\])?\s*$")


#: file key -> operating-point key (the same names in CSV headers and netCDF attributes)
_OP_KEYS = {f"{key}_{unit}" if unit != "1" else key: key
            for key, (unit, _) in OPERATING_POINT_FIELDS.items()}
#: CSV header key -> metadata key
_CSV_KEYS = {"kind": "kind", "frame": "frame", "f1_Hz": "f1", "axis_poles_Hz": "axis_poles",
             "open_loop_rhp_poles": "rhp", **_OP_KEYS}
#: metadata key -> its name in a CSV header / a netCDF attribute
_NAMES = {"csv": {v: k for k, v in _CSV_KEYS.items()},
          "nc": {"kind": "kind", "frame": "frame", "f1": "f1", "axis_poles": "axis_poles",
                 "rhp": "open_loop_rhp_poles", **{v: k for k, v in _OP_KEYS.items()}}}


def _real(text) -> float:
    if isinstance(text, (bool, np.bool_)):
        raise ValueError
    x = float(text)
    if not np.isfinite(x):
        raise ValueError
    return x


def _list(text) -> tuple:
    if isinstance(text, str):
        return tuple(_real(x) for x in text.split(";") if x.strip())
    return tuple(_real(x) for x in np.atleast_1d(text))


def _whole(text):
    if isinstance(text, str) and text.strip().lower() in ("unknown", ""):
        return None
    if isinstance(text, (bool, np.bool_)):
        raise ValueError
    x = float(text) if not isinstance(text, str) else int(text.strip())
    if x != int(x) or x < 0:
        raise ValueError
    return int(x)


def _choice(options):
    def convert(text):
        if text not in options:
            raise ValueError
        return text
    return convert


# metadata key -> (convert, what is expected)
_META = {"kind": (_choice(KINDS), "one of " + ", ".join(KINDS)),
         "frame": (_choice(FRAMES), "one of " + ", ".join(FRAMES)),
         "f1": (_real, "a number [Hz] (finite)"),
         "axis_poles": (_list, "a ';'-separated list of frequencies [Hz], e.g. 0.0;50.0"),
         "rhp": (_whole, "a whole number >= 0 or 'unknown'"),
         **{key: (_real, f"a finite number [{unit}]")
            for key, (unit, _) in OPERATING_POINT_FIELDS.items()}}


def _parse_meta(raw: dict, where: str, style: str) -> dict:
    """Convert and check the metadata ``raw`` (metadata key -> text or attribute value);
    a bad value is a ValueError naming the file, the field, the value and what is expected."""
    out = {}
    for key, value in raw.items():
        if value is None:
            out[key] = None
            continue
        convert, expected = _META[key]
        if isinstance(value, str):
            value = value.strip()
        try:
            out[key] = convert(value)
        except (TypeError, ValueError):
            field = _NAMES[style][key]
            label = f"header field {field}" if style == "csv" else f"attribute {field}"
            raise PVHostingError(f"{where}: {label} = {value!r} is not {expected}") from None
    return out


def _unit_factor(unit: str, table: dict, variable: str, where: str):
    if unit not in table:
        raise PVHostingError(f"{where}: {variable} has units {unit!r}; known: {', '.join(table)}")
    return table[unit]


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
        raise PVHostingError(f"scan must be a Scan, got {type(scan).__name__}")
    path = Path(path)
    suffix = path.suffix.lower()
    poles = ";".join(repr(p) for p in scan.axis_poles)
    P = scan.open_loop_rhp_poles
    op = {name: float(scan.operating_point[key]) for name, key in _OP_KEYS.items()
          if scan.operating_point is not None and key in scan.operating_point}
    if suffix == ".nc":
        dims = ("frequency",) if scan.frame == "siso" else ("frequency", "row", "col")
        coords = {"frequency": ("frequency", scan.frequency, {"units": "Hz", "long_name": "frequency"})}
        if scan.frame == "dq":
            coords["row"] = ("row", ["d", "q"], {"long_name": "dq output axis"})
            coords["col"] = ("col", ["d", "q"], {"long_name": "dq input axis"})
        ds = make_dataset("scan", {"response": (dims, scan.values, {
            "units": _UNITS[scan.kind], "long_name": f"{scan.frame} {scan.kind}"})}, coords,
            {"kind": scan.kind, "frame": scan.frame, "f1": scan.f1, "axis_poles": poles,
             "open_loop_rhp_poles": "unknown" if P is None else int(P), **op},
            title=f"frequency scan of a {scan.frame} {scan.kind}")
        return write_archive(ds, path, overwrite=overwrite)
    if suffix != ".csv":
        raise PVHostingError(f"path {str(path)!r}: unknown scan format {suffix!r}; use .csv or .nc")
    if path.exists() and not overwrite:
        raise PVHostingError(f"path {str(path)!r} exists; pass overwrite=True to replace it")
    if not path.parent.is_dir():
        raise PVHostingError(f"path {str(path)!r}: directory {str(path.parent)!r} does not exist")
    unit = _UNITS[scan.kind]
    letter = "Y" if scan.kind == "admittance" else "Z"
    names = [letter] if scan.frame == "siso" else [letter + n for n in _DQ_NAMES]
    buf = io.StringIO()
    buf.write(f"# pvhosting scan\n# kind = {scan.kind}\n# frame = {scan.frame}\n"
              f"# f1_Hz = {scan.f1!r}\n# axis_poles_Hz = {poles}\n"
              f"# open_loop_rhp_poles = {'unknown' if P is None else int(P)}\n")
    for name, value in op.items():
        buf.write(f"# {name} = {value!r}\n")
    header = ["frequency_Hz"] + [f"{n}_{part} [{unit}]" for n in names for part in ("real", "imag")]
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    flat = scan.values.reshape(scan.frequency.size, -1)
    for f, row in zip(scan.frequency, flat):
        writer.writerow([repr(float(f))] + [repr(float(x)) for v in row for x in (v.real, v.imag)])
    tmp = create_temporary(path)
    try:
        tmp.write_text(buf.getvalue())
        if overwrite:
            os.replace(tmp, path)
        else:
            rename_no_clobber(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _pick(name, given, found, where, convert=str):
    if given is None:
        if found is None:
            raise PVHostingError(f"{where}: {name} not given and not in the file; pass {name}=...")
        return convert(found)
    if found is not None and convert(found) != given:
        raise PVHostingError(f"{where}: {name}={given!r} contradicts the file's {name} = {found!r}")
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
        raise PVHostingError(f"scan file {str(path)!r} does not exist")
    suffix = path.suffix.lower()
    where = str(path)
    if suffix == ".nc":
        ds = open_archive(path, validate=False)
        if ds.attrs.get("pvhosting_kind") != "scan" or "response" not in ds:
            raise PVHostingError(f"{path}: not a pvhosting scan archive (pvhosting_kind "
                             f"{ds.attrs.get('pvhosting_kind')!r})")
        a = ds.attrs
        meta = _parse_meta({key: a.get(name) for key, name in _NAMES["nc"].items()}, where, "nc")
        if "units" not in ds["frequency"].attrs:
            raise PVHostingError(f"{where}: variable 'frequency' has no units; expected one of "
                             f"{', '.join(FREQUENCY_UNITS)}")
        f = ds["frequency"].values * _unit_factor(ds["frequency"].attrs["units"], FREQUENCY_UNITS,
                                                  "variable 'frequency'", where)
        values = ds["response"].values
        unit = ds["response"].attrs.get("units")
        if unit is not None:
            unit_kind, factor = _unit_factor(unit, RESPONSE_UNITS, "variable 'response_real' / "
                                             "'response_imag'", where)
            if meta["kind"] is not None and meta["kind"] != unit_kind:
                raise PVHostingError(f"{where}: response units {unit!r} contradict kind = {meta['kind']}")
            meta["kind"] = unit_kind
            values = values * factor
    elif suffix == ".csv":
        f, values, meta = _read_csv(path)
    else:
        raise PVHostingError(f"{path}: unknown scan format {suffix!r}; use .csv or .nc")
    where = str(path)
    kind = _pick("kind", kind, meta["kind"], where)
    entries = values.shape[1] if values.ndim == 2 else values[0].size
    if frame is None and meta["frame"] is None:
        frame = {1: "siso", 4: "dq"}.get(entries)
        if frame is None:
            raise PVHostingError(f"{where}: frame not given and not in the file, and {entries} matrix "
                             "entries fit neither siso (1) nor dq (4); pass frame=...")
    else:
        frame = _pick("frame", frame, meta["frame"], where)
    if f1 is None and meta["f1"] is None:
        f1 = 50.0
    else:
        f1 = _pick("f1", None if f1 is None else check_real("f1", f1, "Hz"), meta["f1"], where, float)
    if axis_poles is None:
        axis_poles = meta["axis_poles"] or ()
    if open_loop_rhp_poles is None:
        open_loop_rhp_poles = meta["rhp"]
    op = {key: meta[key] for key in OPERATING_POINT_FIELDS if meta.get(key) is not None}
    n = f.size
    if values.ndim == 2:                                      # CSV: (n, entries)
        want = 1 if frame == "siso" else 4
        if values.shape[1] != want:
            raise PVHostingError(f"{where}: frame {frame!r} needs {want} matrix entries, the file "
                             f"has {values.shape[1]}")
        values = values[:, 0] if frame == "siso" else values.reshape(n, 2, 2)
    try:
        return Scan(f, values, kind, frame, f1, axis_poles, open_loop_rhp_poles, op or None)
    except ValueError as exc:
        raise PVHostingError(f"{where}: {exc}") from None


def _read_csv(path: Path):
    text = path.read_text(encoding="utf-8-sig")         # a byte-order mark (Excel) is dropped
    meta = dict.fromkeys(_META)
    keys = _CSV_KEYS
    rows = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        if line.lstrip().startswith("#"):
            key, eq, value = line.lstrip()[1:].partition("=")
            if eq and key.strip() in keys:
                meta[keys[key.strip()]] = value.strip()
            continue
        if line.strip():
            rows.append((lineno, line))
    meta = _parse_meta(meta, str(path), "csv")
    if not rows:
        raise PVHostingError(f"{path}: no header row")
    (head_line, head), data = rows[0], rows[1:]
    header = next(csv.reader([head]))
    parsed = [_HEADER.match(h).groups() for h in header]
    names = [n for n, _ in parsed]
    units = [u.strip() if u is not None else None for _, u in parsed]
    fname, funit = names[0], units[0]
    if fname.startswith("frequency_") and funit is None:
        fname, funit = "frequency", fname[len("frequency_"):]
    if fname != "frequency" or funit is None:
        raise PVHostingError(f"{path}: line {head_line}: first column must be 'frequency_Hz' or "
                         f"'frequency [Hz]' (or kHz, MHz), got {header[0]!r}")
    f_factor = _unit_factor(funit, FREQUENCY_UNITS, f"column {header[0]!r}", str(path))
    # group columns into entries: <name>_real,<name>_imag pairs or one complex column
    entries, j = [], 1
    while j < len(names):
        if names[j].endswith("_real"):
            base = names[j][:-5]
            if j + 1 >= len(names) or names[j + 1] != base + "_imag":
                raise PVHostingError(f"{path}: column {header[j]!r} needs a following '{base}_imag' column")
            entries.append((j, j + 1))
            j += 2
        elif names[j].endswith("_imag"):
            raise PVHostingError(f"{path}: column {header[j]!r} has no preceding '_real' column")
        else:
            entries.append((j,))
            j += 1
    if not entries:
        raise PVHostingError(f"{path}: line {head_line}: no response columns after {header[0]!r}")
    given_units = {u for u in units[1:] if u is not None}
    if len(given_units) > 1:
        raise PVHostingError(f"{path}: response columns have different units {sorted(given_units)}")
    factor = 1.0
    if given_units:
        u = given_units.pop()
        if u not in RESPONSE_UNITS:
            known = {k: ", ".join(u for u, (kind, _) in RESPONSE_UNITS.items() if kind == k)
                     for k in KINDS}
            raise PVHostingError(f"{path}: unit [{u}] is neither an admittance unit ({known['admittance']}) "
                             f"nor an impedance unit ({known['impedance']})")
        unit_kind, factor = RESPONSE_UNITS[u]
        if meta["kind"] is not None and unit_kind != meta["kind"]:
            raise PVHostingError(f"{path}: unit [{u}] contradicts kind = {meta['kind']}")
        meta["kind"] = unit_kind
    if not data:
        raise PVHostingError(f"{path}: no data rows after the header")
    f = np.empty(len(data))
    values = np.empty((len(data), len(entries)), dtype=complex)
    for r, (lineno, line) in enumerate(data):
        cells = next(csv.reader([line]))
        if len(cells) != len(header):
            raise PVHostingError(f"{path}: line {lineno}: {len(cells)} cells, the header has {len(header)}")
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
        raise PVHostingError(f"{path}: line {data[r][0]}: frequency {float(f[r])!r} {funit} does not exceed "
                         f"the previous {float(f[r - 1])!r} {funit} (frequencies must be strictly "
                         "increasing)")
    if f_factor != 1.0:
        f = f * f_factor
    if factor != 1.0:
        values = values * factor
    return f, values, meta


def _number(cell: str, convert, path, lineno, column):
    try:
        x = convert(cell.strip().replace(" ", ""))
    except ValueError:
        raise PVHostingError(f"{path}: line {lineno}, column {column!r}: cannot read {cell!r} "
                         "as a number") from None
    if not np.isfinite(x):
        raise PVHostingError(f"{path}: line {lineno}, column {column!r}: {cell!r} is not finite")
    return x
