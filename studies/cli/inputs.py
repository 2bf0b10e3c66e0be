"""What the commands read from their options: the plant and its grid, classes from
models and scans, feeders, map axes and spreads, the search limit.

Every error names the option and the value, and is a
:class:`impedance.errors.PVHostingError` or a :class:`studies.cli.status.UsageError`
(one line and exit status 2).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from criteria.population import N_MAX_DEFAULT
from impedance import Grid, load_plant, read_scan
from impedance.dataset import decimal_axis
from impedance.errors import PVHostingError

from ..populations import parse_class, parse_count, parse_population
from ..quantities import in_range, parse_delay, parse_quantities, parse_quantity
from .status import UsageError

__all__ = ["plant_from_args", "plant_file", "classes_from_args", "search_limit", "parse_feeders",
           "feeders_for", "read_scan_file", "parse_scan_class", "parse_axis", "parse_spread",
           "positive_quantities", "AXIS_DIMENSIONS"]

#: The plant options: attribute of the parsed arguments -> (option, dimension).
PLANT_QUANTITIES = {"grid_L": ("--grid-l", "inductance"), "grid_R": ("--grid-r", "resistance"),
                    "LT": ("--lt", "inductance")}


def plant_from_args(args):
    """(plant dict, inverter, grid) from --plant, --grid, --grid-l, --grid-r, --lt; the
    values of the last three are replaced in ``args`` by floats [SI]."""
    for name, (option, dimension) in PLANT_QUANTITIES.items():
        if getattr(args, name, None) is not None:
            setattr(args, name, parse_quantity(getattr(args, name), dimension, option,
                                               dimension))
    plant = plant_file(args.plant)
    inverter = plant["inverter"]
    if args.LT is not None:
        inverter = inverter.replace(LT=args.LT)
    if args.grid is None:
        grid = plant["grid"]
    elif args.grid in plant["grids"]:
        grid = plant["grids"][args.grid]
    else:
        raise UsageError(f"--grid {args.grid!r} is not a grid of plant {plant['source']}; "
                         f"known: {', '.join(plant['grids'])}")
    if args.grid_L is not None or args.grid_R is not None:
        grid = Grid(L=grid.L if args.grid_L is None else args.grid_L,
                    R=grid.R if args.grid_R is None else args.grid_R)
    return plant, inverter, grid


def plant_file(path):
    """:func:`impedance.load_plant` of ``--plant`` (None: the paper's); its errors
    name the option."""
    try:
        return load_plant(path)
    except (PVHostingError, OSError) as exc:
        if path is None:
            raise
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise PVHostingError(f"--plant: {msg}") from None


def classes_from_args(args, inverter, grid):
    """``(base, added, grid, names)`` from --base/--base-scan, --add/--add-scan and
    --grid-scan (see :func:`studies.cli.parser.add_scan_options`); ``names`` maps ``id()``
    of each class read from a file to ``"scan FILE"`` (the file's name) for titles and
    legends."""
    base = parse_population(args.base, inverter, "--base") if args.base else []
    names = {}
    for text in args.base_scan:
        scan, n = parse_scan_class(text, "--base-scan")
        names[id(scan)] = f"scan {Path(text.rpartition(':')[0]).name}"
        base.append((scan, n))
    if args.add_scan is not None:
        added = read_scan_file(args.add_scan, "admittance", "--add-scan")
        names[id(added)] = f"scan {Path(args.add_scan).name}"
    else:
        added = parse_class(args.add, inverter, count_required=False, option="--add")
    if args.grid_scan is not None:
        grid = read_scan_file(args.grid_scan, "impedance", "--grid-scan")
    return base, added, grid, names


def search_limit(value) -> float:
    """``--n-max``: ``value`` checked against ``LIMITS["n_max"]``, or the library's
    search limit :data:`criteria.population.N_MAX_DEFAULT` when not given (None)."""
    if value is None:
        return N_MAX_DEFAULT
    return in_range("--n-max", value, "n_max")


def parse_feeders(specs, option: str = "--feeder") -> dict:
    """``["75us=5uH", "82.5us=2uH,1mOhm"]`` -> ``{Td [s]: Grid(L, R)}`` (bare numbers
    are in SI units: ``75e-6=5e-6`` is the first)."""
    out = {}
    for spec in specs or ():
        delay, eq, rest = spec.partition("=")
        parts = rest.split(",")
        if not eq or not 1 <= len(parts) <= 2:
            raise PVHostingError(f"{option} {spec!r} not understood; write DELAY=L[,R], e.g. "
                                 "75us=5uH or 75us=5uH,1mOhm")
        what = f"{option} {spec!r}"
        L = parse_quantity(parts[0], "inductance", f"{what} inductance", "inductance",
                           label=f"{what} inductance")
        R = 0.0
        if len(parts) == 2:
            R = parse_quantity(parts[1], "resistance", f"{what} resistance", "resistance",
                               label=f"{what} resistance")
        Td = parse_delay(delay, f"{what} delay")
        if Td in out:
            raise PVHostingError(f"{option}: the feeder for {delay.strip()} is given twice")
        out[Td] = Grid(L=L, R=R)
    return out


def feeders_for(feeders: dict, classes) -> list | None:
    """One feeder (Grid or None) per class of ``classes`` (Inverters, in
    population order), from :func:`parse_feeders`; None if there are none."""
    if not feeders:
        return None
    known = {inv.Td for inv in classes}
    unknown = [Td for Td in feeders if Td not in known]
    if unknown:
        raise PVHostingError(f"--feeder {unknown[0] * 1e6:g}us names no class; the classes are "
                             + ", ".join(f"{Td * 1e6:g}us" for Td in sorted(known)))
    return [feeders.get(inv.Td) for inv in classes]


def read_scan_file(path: str, kind: str, option: str):
    """The :class:`impedance.Scan` in ``path`` (CSV or netCDF); a file that states no
    kind is read as ``kind``. Errors name the option and the file.

    A grid (``kind="impedance"``) that is an admittance, or that is not passive
    somewhere in its band, is read as it is (an active grid is legitimate) with a
    one-line note on stderr: it may be an inverter's scan given as the grid."""
    try:
        try:
            scan = read_scan(path)
        except ValueError as exc:
            if "kind not given" not in str(exc):
                raise
            scan = read_scan(path, kind=kind)
    except (ValueError, OSError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise PVHostingError(f"{option} {path}: {msg}") from None
    if kind == "impedance":
        bands = scan.non_passive_bands()
        notes = []
        if scan.kind != "impedance":
            notes.append(f"is an {scan.kind}")
        if bands:
            where = ", ".join(f"{lo:.4g}..{hi:.4g} Hz" for lo, hi in bands[:3])
            more = f" (and {len(bands) - 3} more)" if len(bands) > 3 else ""
            notes.append(f"is not passive at {where}{more}")
        if notes:
            print(f"note: {option} {path} {' and '.join(notes)}: is it an inverter's scan? "
                  "(read as given)", file=sys.stderr)
    return scan


def parse_scan_class(text: str, option: str = "--base-scan"):
    """``"FILE:COUNT"`` -> ``(Scan, count)`` (an admittance unless the file says otherwise)."""
    path, sep, count = text.rpartition(":")
    if not sep or not path:
        raise PVHostingError(f"{option} {text!r} lacks a count; write FILE:COUNT, "
                             "e.g. inverter.csv:20")
    n = parse_count(count, text)
    return read_scan_file(path, "admittance", option), n


#: Dimensions of the map's axes and spreads (an inverter field with ``all_`` in front
#: has the field's); a name not listed takes a number without a unit.
AXIS_DIMENSIONS = {"Td": "time", "LT": "inductance", "L1": "inductance", "L2": "inductance",
                   "Cf": "capacitance", "Vdc": "voltage", "rating": "power", "L": "inductance",
                   "R": "resistance", "Ssc": "apparent power"}


def _dimension(name: str) -> str:
    return AXIS_DIMENSIONS.get(name[4:] if name.startswith("all_") else name, "number")


def parse_axis(spec: str):
    """``"Td=50us:85us:71"`` -> ``("Td", array of 71 values [s])``; ``"kd=1.7e-3"``."""
    name, eq, rest = spec.partition("=")
    name = name.strip()
    if not eq or not name:
        raise PVHostingError(f"--axis {spec!r}: write NAME=START:STOP:COUNT, e.g. Td=50us:85us:71")
    parts = rest.split(":")
    dimension = _dimension(name)
    what = f"--axis {name}"
    if len(parts) == 1:
        return name, np.array([parse_quantity(parts[0], dimension, what)])
    if len(parts) != 3:
        raise PVHostingError(f"--axis {spec!r}: write NAME=START:STOP:COUNT or NAME=VALUE")
    lo, hi = (parse_quantity(p, dimension, what) for p in parts[:2])
    try:
        n = int(parts[2])
    except ValueError:
        raise PVHostingError(f"{what}: COUNT {parts[2]!r} must be a whole number") from None
    if not 1 <= n <= 100_000:
        raise PVHostingError(f"{what}: COUNT must be in [1, 100000], got {n}")
    if n > 1 and not hi > lo:
        raise PVHostingError(f"{what}: STOP must exceed START, got {parts[0]} : {parts[1]}")
    return name, decimal_axis(np.linspace(lo, hi, n))


def parse_spread(spec: str):
    """``"kd=10%"`` -> ``("kd", 0.1)``; ``"Td=2us"`` -> ``("Td", ("uniform", 2e-6))``."""
    name, eq, rest = spec.partition("=")
    name, rest = name.strip(), rest.strip()
    if not eq or not name or not rest:
        raise PVHostingError(f"--spread {spec!r}: write FIELD=10% or FIELD=2us")
    if rest.endswith("%"):
        v = parse_quantity(rest, "ratio", f"--spread {name}")
        if not 0 <= v < 1:
            raise PVHostingError(f"--spread {name}: a relative spread must be in [0, 100) %, "
                                 f"got {rest}")
        return name, v
    v = parse_quantity(rest, _dimension(name), f"--spread {name}")
    if v < 0:
        raise PVHostingError(f"--spread {name}: the half-width must be >= 0, got {rest}")
    return name, ("uniform", v)


def positive_quantities(text, dimension: str, option: str, kind: str, default):
    """``"5MVA,20MVA"`` -> array [SI] of positive values within ``LIMITS[kind]``
    (:func:`studies.quantities.parse_quantities`), or ``default`` when not given (None)."""
    if text is None:
        return default
    v = np.array(parse_quantities(text, dimension, option, kind))   # exact: 82.5us is 8.25e-05
    if np.any(v <= 0):
        raise PVHostingError(f"{option} must be positive, got {text!r}")
    return v
