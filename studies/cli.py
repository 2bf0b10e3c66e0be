"""The ``pvhosting`` command line.

Every sub-command has ``--help`` with an example. Bad input gives one line on
stderr naming what is wrong and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["main", "build_parser"]

EPILOG_SWEEP = """example:
  pvhosting sweep --delays 67.5us,75us,82.5us --points 20000 --output sweep.nc
"""
EPILOG_BOUNDARIES = """examples:
  pvhosting boundaries --add 75us --grid-L 38e-6
  pvhosting boundaries --base 67.5us:8 --add 75us --grid-L 38e-6 --json
  pvhosting boundaries --base "67.5us:2;75us:6" --add 82.5us --method poles --delay pade2 --grid-L 38e-6
"""


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class UsageError(Exception):
    """Bad input on the command line: one line, exit status 2."""


def _plant(args):
    from impedance import Grid, load_plant
    plant = load_plant(args.plant)
    inverter = plant["inverter"]
    if args.LT is not None:
        inverter = inverter.replace(LT=args.LT)
    grid = plant["grid"]
    if args.grid_L is not None or args.grid_R is not None:
        grid = Grid(L=grid.L if args.grid_L is None else args.grid_L,
                    R=grid.R if args.grid_R is None else args.grid_R)
    return plant, inverter, grid


def _add_plant_options(p):
    p.add_argument("--plant", metavar="FILE", help="plant file in the format of data/paper.toml "
                   "(default: the paper's plant)")
    p.add_argument("--grid-L", dest="grid_L", type=float, metavar="H",
                   help="grid inductance referred to the inverters' side [H] "
                        "(default: from the plant's Table V network)")
    p.add_argument("--grid-R", dest="grid_R", type=float, metavar="OHM",
                   help="grid resistance [Ohm] (default: from the plant's network)")
    p.add_argument("--LT", type=float, metavar="H",
                   help="transformer leakage per inverter [H] (default: the plant's, 0 for the paper)")


def _cmd_sweep(args):
    from impedance import frequency_grid, sweep, write_archive
    from .specs import parse_class
    _, inverter, grid = _plant(args)
    delays = [d for d in args.delays.split(",") if d.strip()]
    invs = {d.strip(): parse_class(d.strip(), inverter, count_required=False) for d in delays}
    f = frequency_grid(args.f_min, args.f_max, args.points)
    ds = sweep(invs, grid, f, delay=args.delay)
    out = Path(args.output)
    write_archive(ds, out, overwrite=args.overwrite)
    print(f"wrote {out}: {len(invs)} inverter classes x {f.size} frequencies "
          f"({args.f_min:g}-{args.f_max:g} Hz), delay model {args.delay}")
    return 0


def _cmd_boundaries(args):
    from criteria import stable_counts
    from .specs import format_population, parse_class, parse_population
    plant, inverter, grid = _plant(args)
    base = parse_population(args.base, inverter) if args.base else []
    added = parse_class(args.add, inverter, count_required=False)
    opts = {"Ts": 1.0 / plant["f_s"]} if args.method == "sampled" else {}
    r = stable_counts(base, added, grid, method=args.method, delay=args.delay, n_max=args.n_max,
                      **opts)
    b = r.boundaries
    if args.json:
        print(json.dumps({
            "base": format_population(base), "added_Td_s": added.Td,
            "grid": {"L_H": grid.L, "R_Ohm": grid.R}, "method": b.method, "delay": b.delay,
            "n_max": b.n_max, "critical_counts": list(b.counts),
            "crossing_frequencies_Hz": list(b.frequencies),
            "stable_at_start": b.stable_at_start, "stable_ranges": [list(x) for x in r.ranges]},
            indent=2))
    else:
        print(f"base: {format_population(base) or '(empty)'}; added: {added.Td * 1e6:g} us; "
              f"grid L = {grid.L:.4g} H, R = {grid.R:.4g} Ohm; method {b.method}, delay {b.delay}")
        print("stable for " + r.describe("N"))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pvhosting", description=(
        "How many digitally controlled PV inverters can a grid connection host before the "
        "grid-side current loses stability? Models, Nyquist/pole/sampled verdicts and the "
        "reproduction of Liu, Zhou, Molinas (Tables II-IV)."))
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("sweep", help="evaluate inverter and grid admittances into a netCDF archive",
                       description="Sweep the Norton admittance (eqs. 6-9) of inverter classes "
                       "and the grid impedance over a log frequency grid; write a netCDF-4 archive.",
                       epilog=EPILOG_SWEEP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--delays", default="67.5us,75us,82.5us",
                   help="comma-separated total delays with unit (default: %(default)s)")
    p.add_argument("--f-min", dest="f_min", type=float, default=1.0, help="first frequency [Hz]")
    p.add_argument("--f-max", dest="f_max", type=float, default=10e3, help="last frequency [Hz]")
    p.add_argument("--points", type=int, default=10000, help="number of frequencies")
    p.add_argument("--delay", default="exact", help="delay model: exact, pade1..pade6")
    p.add_argument("--output", default="sweep.nc", help="archive to write (default: %(default)s)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing archive")
    _add_plant_options(p)
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("boundaries", help="critical counts of an added inverter class",
                       description="Counts of the added class at which stability changes, on top "
                       "of a base population, and the stable integer ranges (Tables II-IV).",
                       epilog=EPILOG_BOUNDARIES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--base", default="", help='base population, "DELAY:COUNT;..." e.g. "67.5us:8" '
                   "(default: empty, as Table II)")
    p.add_argument("--add", required=True, help="delay of the added class, e.g. 75us")
    p.add_argument("--method", default="nyquist", help="nyquist, poles or sampled")
    p.add_argument("--delay", default=None,
                   help="delay model: exact (default; nyquist, sampled) or pade1..pade6 (poles: pade2)")
    p.add_argument("--n-max", dest="n_max", type=float, default=2000, help="largest count")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    _add_plant_options(p)
    p.set_defaults(func=_cmd_boundaries)

    for register in _extra_commands():
        register(sub, _Parser, _add_plant_options, _plant)
    return parser


def _extra_commands():
    """Sub-commands defined in other study modules (reproduce, atlas, simulate)."""
    found = []
    for name in ("studies.paper", "studies.atlas", "studies.simulate"):
        try:
            module = __import__(name, fromlist=["register"])
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            continue
        found.append(module.register)
    return found


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "delay", "x") is None:
        args.delay = "pade2" if getattr(args, "method", "") == "poles" else "exact"
    try:
        return args.func(args) or 0
    except (ValueError, UsageError, OSError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"pvhosting {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pvhosting {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
