"""``pvhosting margins``: stability margins of a population, from models or scans."""

from __future__ import annotations

import json

from criteria.margins import margins

from .specs import UNDECIDED_STATUS

__all__ = ["register"]


def register(sub, add_plant_options, plant_loader):
    """The ``pvhosting margins`` sub-command."""
    import argparse
    p = sub.add_parser(
        "margins", help="modulus, gain and phase margins and passivity of a population",
        description="Margins of a population on the grid: modulus margin min sigma_min(I + L), "
        "gain and phase margins of the impedance ratio (its eigenloci in dq), and the passivity "
        "index of each port with the bands where it is not passive. Classes are model inverters "
        "(--base, --add) or scanned admittances (--scan FILE:COUNT); the grid may be a scan "
        "(--grid-scan FILE).",
        epilog="examples:\n"
               "  pvhosting margins --base 67.5us:8 --add 75us:10 --json\n"
               "  pvhosting margins --scan inverter.csv:20 --grid-scan grid.nc\n",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--base", default="", help='model classes, "DELAY:COUNT;..." (default none)')
    p.add_argument("--add", default="", help="one more model class, DELAY:COUNT, e.g. 75us:10")
    p.add_argument("--scan", action="append", default=[], metavar="FILE:COUNT",
                   help="a scanned class (CSV or netCDF, see impedance.read_scan) and its count; "
                        "repeatable; a file without a kind is read as an admittance")
    p.add_argument("--grid-scan", dest="grid_scan", metavar="FILE",
                   help="the grid as a scan (a file without a kind is read as an impedance)")
    p.add_argument("--json", action="store_true", help="machine-readable output (strict JSON)")
    add_plant_options(p)
    p.set_defaults(func=lambda args: _cmd_margins(args, plant_loader))


def _cmd_margins(args, plant_loader):
    from .specs import parse_class, parse_population, parse_scan_class, read_scan_file, \
        strict_json
    _, inverter, grid = plant_loader(args)
    population = parse_population(args.base, inverter) if args.base else []
    if args.add:
        population.append(parse_class(args.add, inverter))
    population += [parse_scan_class(t, "--scan") for t in args.scan]
    if not population:
        raise ValueError("no class given: use --base, --add or --scan")
    if args.grid_scan:
        grid = read_scan_file(args.grid_scan, "impedance", "--grid-scan")
    m = margins(population, grid)
    doc = m.to_dict()
    if args.json:
        notes = list(doc["notes"])
        doc = strict_json(doc, notes)
        doc["notes"] = notes
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0 if m.decided else UNDECIDED_STATUS
    band = f"{m.band[0]:.4g}..{m.band[1]:.4g} Hz" + (" (scan band)" if m.band_limited else "")
    print(f"frame {m.frame}, band {band}")
    if not m.decided:
        print(f"undecided: {m.undecided_reasons[0]}")
    spread = f" +- {m.modulus_uncertainty:.2g} (the data's spread)" if m.modulus_uncertainty else ""
    print(f"modulus margin {m.modulus_margin:.4g}{spread} at {m.modulus_frequency:.4g} Hz"
          + ("" if m.decided else " (undecided)"))
    print(f"gain margin    {m.gain_margin:.4g} at {m.gain_frequency:.4g} Hz")
    print(f"phase margin   {m.phase_margin:.4g} deg at {m.phase_frequency:.4g} Hz")
    for p in m.passivity:
        bands = ", ".join(f"{a:.4g}..{b:.4g}" for a, b in p.bands) or "none"
        print(f"{p.name}: passivity index min {p.minimum:.3g} at {p.minimum_frequency:.4g} Hz; "
              f"not passive on {bands} Hz")
    for n in m.notes:
        print(f"note: {n}")
    return 0 if m.decided else UNDECIDED_STATUS
