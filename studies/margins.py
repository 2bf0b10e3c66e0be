"""``pvhosting margins``: stability margins of a population, from models or scans."""

from __future__ import annotations

import json

from criteria.margins import margins

from .specs import UNDECIDED_STATUS
from impedance.errors import PVHostingError

__all__ = ["register"]


def register(sub, add_plant_options=None, plant_loader=None):
    """Add the ``pvhosting margins`` sub-command to the sub-parsers ``sub`` (its arguments are
    defined in :mod:`studies.cli`, which imports this module only when the command runs;
    ``add_plant_options`` and ``plant_loader`` are the CLI's own and are not used)."""
    from .cli import add_command
    add_command(sub, "margins")


def _cmd_margins(args, plant_loader):
    from .specs import parse_class, parse_population, parse_scan_class, read_scan_file, \
        strict_json
    _, inverter, grid = plant_loader(args)
    population = parse_population(args.base, inverter) if args.base else []
    if args.add:
        population.append(parse_class(args.add, inverter))
    population += [parse_scan_class(t, "--scan") for t in args.scan]
    if not population:
        raise PVHostingError("no class given: use --base, --add or --scan")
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
