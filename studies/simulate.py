"""Time-domain validation (Section V): simulate populations one inverter inside
and outside each boundary with the exact sampled-data model, and the
``pvhosting simulate`` command."""

from __future__ import annotations

import math
from dataclasses import dataclass

from criteria import is_stable
from impedance import simulate, write_archive

__all__ = ["ValidationRow", "boundary_neighbours", "validation_study", "register"]


@dataclass(frozen=True)
class ValidationRow:
    """One simulated population next to a boundary.

    Attributes
    ----------
    label : str
        The problem.
    bound : str
        ``"lower"`` or ``"upper"``.
    count : int
        Count of the added class simulated.
    boundary : float
        The sampled-data boundary it is next to.
    offset : str
        ``"±1"`` (one inverter from the boundary) or ``"±8%"``.
    sampled_stable, nyquist_stable : bool
        Predictions: exact sampled-data eigenvalues, Nyquist with the
        continuous exact delay.
    rate_predicted : float
        ``ln |z| / Ts`` of the dominant eigenvalue [1/s].
    rate_simulated : float
        Fitted from the simulated current [1/s].
    frequency : float
        Frequency of the dominant mode [Hz].
    status : str
        The simulation's own account.
    duration : float
        Simulated time [s].
    """
    label: str
    bound: str
    count: int
    boundary: float
    offset: str
    sampled_stable: bool
    nyquist_stable: bool
    rate_predicted: float
    rate_simulated: float
    frequency: float
    status: str
    duration: float

    @property
    def rate_error(self) -> float:
        """``|simulated - predicted| / |predicted|`` [-]."""
        return abs(self.rate_simulated - self.rate_predicted) / abs(self.rate_predicted)

    @property
    def simulated_stable(self) -> bool:
        """Sign of the fitted rate."""
        return bool(self.rate_simulated < 0)


def boundary_neighbours(boundaries, n_max=2000, spread=0.08):
    """Integer counts just inside and just outside each boundary, and, for the
    upper boundary (where one inverter changes the growth rate by only about
    1e-3 1/s), also ``spread`` (relative) inside and outside it.

    Returns a list of ``(bound_name, boundary, count, offset)`` with offset
    ``"±1"`` or ``"±8%"``."""
    out = []
    for j, c in enumerate(boundaries.counts[:2]):
        name = ("lower", "upper")[j]
        lo, hi = math.floor(c), math.ceil(c) if math.ceil(c) != c else c + 1
        pairs = [(lo, hi, "±1")]
        if name == "upper":
            pairs.append((round(c * (1 - spread)), round(c * (1 + spread)), f"±{spread:.0%}"))
        for a, b, tag in pairs:
            for n in (a, b):
                if 1 <= n <= n_max:
                    out.append((name, c, int(n), tag))
    return out


def validation_study(problems, sampled_boundaries, grid, Ts, duration=2.0, progress=None,
                     keep=()):
    """Simulate each problem one inverter inside and outside each sampled boundary.

    Parameters
    ----------
    problems : list of studies.problems.Problem
    sampled_boundaries : list of criteria.Boundaries
        ``method="sampled"`` boundaries of the same problems.
    grid : Grid
    Ts : float
        Sampling period [s].
    duration : float
        Simulated time per run [s].
    keep : collection of int
        Indices of problems whose simulation Datasets are returned too.

    Returns
    -------
    rows : list of ValidationRow
    datasets : dict
        ``(problem index, count) -> simulation Dataset`` for ``keep``.
    """
    rows, datasets = [], {}
    for i, (p, b) in enumerate(zip(problems, sampled_boundaries)):
        if not b.counts:
            continue
        if progress:
            progress(f"simulating {p.label}")
        for name, c, n, offset in boundary_neighbours(b):
            pop = list(p.base) + [(p.added, float(n))]
            ds = simulate(pop, grid, duration, Ts=Ts)
            ny = is_stable(pop, grid).stable
            sv = is_stable(pop, grid, method="sampled", Ts=Ts)
            rows.append(ValidationRow(
                label=p.label, bound=name, count=n, boundary=c, offset=offset,
                sampled_stable=sv.stable,
                nyquist_stable=ny, rate_predicted=float(ds.attrs["growth_rate_predicted"]),
                rate_simulated=float(ds.attrs["growth_rate_estimate"]),
                frequency=float(ds.attrs["frequency_predicted"]), status=ds.attrs["status"],
                duration=duration))
            if i in keep:
                datasets[(i, n)] = ds
    return rows, datasets


def _parse_pop(text, inverter):
    from .specs import parse_population
    pop = parse_population(text, inverter)
    if not pop:
        raise ValueError("--population is empty; write DELAY:COUNT;..., e.g. 75us:100")
    return pop


def register(sub, parser_class, add_plant_options, plant_loader):
    """The ``pvhosting simulate`` sub-command."""
    import argparse
    p = sub.add_parser(
        "simulate", help="time-domain simulation of a population (exact sampled-data model)",
        description="Simulate a population on the common bus as the digital controllers run it "
        "(ZOH, delay lambda*Ts, exact integration between samples), from the 50 Hz steady state "
        "plus a small disturbance; report the growth or decay rate against the dominant "
        "eigenvalue and write the waveforms to a netCDF archive.",
        epilog="examples:\n  pvhosting simulate --population 75us:100 --grid-L 38e-6 --grid-R 0 "
               "--duration 1 --output sim.nc\n"
               '  pvhosting simulate --population "67.5us:8;75us:18" --grid-L 38e-6 --grid-R 0 '
               "--plot sim.png --output sim.nc\n",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--population", required=True, help='"DELAY:COUNT;...", e.g. 75us:100')
    p.add_argument("--duration", type=float, default=1.0, help="simulated time [s]")
    p.add_argument("--disturbance", type=float, default=1.0,
                   help="initial deviation of one inverter's current [A]")
    p.add_argument("--bound", type=float, default=None,
                   help="stop when |i_s| exceeds it [A] (default 10x the steady state)")
    p.add_argument("--fs", type=float, default=None, help="sampling frequency [Hz] (default: plant's)")
    p.add_argument("--output", default="simulation.nc", help="archive (default: %(default)s)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing archive")
    p.add_argument("--plot", metavar="PNG", help="also draw the waveforms")
    add_plant_options(p)
    p.set_defaults(func=lambda args: _cmd_simulate(args, plant_loader))


def _cmd_simulate(args, plant_loader):
    from pathlib import Path
    plant, inverter, grid = plant_loader(args)
    if args.fs is not None and not (args.fs > 0 and math.isfinite(args.fs)):
        raise ValueError(f"--fs must be a positive sampling frequency [Hz], got {args.fs!r}")
    Ts = 1.0 / (args.fs or plant["f_s"])
    pop = _parse_pop(args.population, inverter)
    out = Path(args.output)
    if out.exists() and not args.overwrite:
        raise ValueError(f"output {str(out)!r} exists; pass --overwrite to replace it")
    ds = simulate(pop, grid, args.duration, Ts=Ts, disturbance=args.disturbance, bound=args.bound)
    write_archive(ds, out, overwrite=args.overwrite)
    if args.plot:
        from . import figures
        import matplotlib.pyplot as plt
        plt.close(figures.plot_waveforms(ds, title=f"deviation of i_s, population {args.population}",
                                         path=args.plot, variable="i_s_deviation"))
    a = ds.attrs
    print(f"{a['status']}")
    print(f"growth rate: simulated {a['growth_rate_estimate']:+.4g} 1/s, predicted "
          f"{a['growth_rate_predicted']:+.4g} 1/s (dominant eigenvalue, {a['frequency_predicted']:.1f} Hz); "
          f"wrote {out}")
    return 0
