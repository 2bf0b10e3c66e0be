"""The sub-commands of ``pvhosting`` and their options.

Nothing here imports the scientific stack: ``pvhosting --help``, ``pvhosting COMMAND
--help`` and bad arguments answer without it. Each sub-command runs
:data:`studies.cli.commands.COMMANDS` ``[name]``, imported only then (:func:`_run`).
"""

from __future__ import annotations

import argparse
from importlib import metadata

from .status import UNDECIDED_STATUS

__all__ = ["build_parser", "add_scan_options", "add_output_dir_options", "METHODS",
           "DELAY_MODELS"]

#: The stability methods of ``--method`` (the keys of :data:`criteria.METHODS`, listed
#: here so that building the parser imports nothing heavy; a test keeps them equal).
METHODS = ("nyquist", "poles", "sampled")
#: The delay models of ``--delay`` (the keys of :data:`impedance.delay.DELAY_MODELS`).
DELAY_MODELS = ("exact", "pade1", "pade2", "pade3", "pade4", "pade5", "pade6")

QUANTITY_HELP = ("Physical values take a unit with an SI prefix (75us, 38uH, 1mOhm, 182uF, "
                 "10kHz, 1A, 100MW, 4MVA) or are bare numbers in SI units (75e-6 is 75 us, "
                 "4e6 a short-circuit power of 4 MVA).")
GRID_HELP = ("The paper's plant names two grids: 'calibrated' (L = 38 uH, R = 0, the fit of "
             "Table II that reproduces Tables II-IV; the default) and 'table_v' (Table V "
             "referred to the 270 V side: L = 4.0 uH, R = 25 uOhm).")
EPILOG_SWEEP = """example (Norton admittances of three delay classes, 20,000 frequencies, 1 Hz-10 kHz):
  pvhosting sweep --delays 67.5us,75us,82.5us --points 20000 --output sweep.nc
"""
EPILOG_BOUNDARIES = f"""examples (default grid 'calibrated'; the paper's numbers in brackets):
  pvhosting boundaries --add 75us
      Table II, Td = 75 us: boundaries 19.91, 708.76  [2N < 20, 2N > 708]
  pvhosting boundaries --base 67.5us:8 --add 75us --json
      Table III, case I: 18.07, 699.74  [N3 < 18, N3 > 699]
  pvhosting boundaries --base "75us:6;82.5us:2" --add 67.5us --method poles --delay pade2
      Table IV, case V: 29.95, 607.46  [N1 < 30, N1 > 607]
  pvhosting boundaries --add 75us --grid table_v
      Table V's grid (L = 4.0 uH): one boundary, 307.27, far from the paper's
  pvhosting boundaries --base 67.5us:8 --add 75us --feeder 75us=5uH,1mOhm
      a 5 uH, 1 mOhm feeder shared by the 75 us inverters
  pvhosting scan --add 75us --output scan.csv && pvhosting boundaries --add-scan scan.csv
      the added class from a frequency scan (band-limited Nyquist; here a time-domain scan
      of the digital loop, 1 Hz-9.99 kHz): 22.80, 695.35  [method sampled: 22.77, 695.62];
      its 3,000 samples leave N = 695 undecided (exit status 3; --points 20000 decides it)
  pvhosting scan --add 67.5us --output base.csv && pvhosting boundaries --base-scan base.csv:8 --add 75us --margin 0.2
      a scanned base class; only counts holding a modulus margin of 0.2 (--grid-scan FILE:
      the grid impedance from a scan as well)

{GRID_HELP}
Values: delays, inductances and resistances with a unit (75us, 5uH, 1mOhm) or bare in SI
units (75e-6 is 75 us). Ranges: delays 0-10 ms, counts 0-1e6 (whole numbers), --n-max up
to 1e5, inductances 0-1 H, resistances 0-1000 Ohm.
"""
EPILOG_PLANT = """examples:
  pvhosting plant                        # summary of the paper's plant and its grids
  pvhosting plant --write myplant.toml   # a copy of the paper's plant file to edit
  pvhosting boundaries --plant myplant.toml --add 75us
"""
EPILOG_MAP = """examples (default grid 'calibrated', L = 38 uH, R = 0, i.e. Ssc = 6.1 MVA at 270 V):
  pvhosting map --axis Td=50us:85us:71 --axis Ssc=2MVA:60MVA:100 --output map/
      hosting capacity of a plant of one delay class against Td and grid strength
  pvhosting map --axis kd=1.2e-3:2.4e-3:25 --axis SCR=1:20:40 --rating 100MW --output kd/
      the active-damping gain against the short-circuit ratio of a 100 MW plant
  pvhosting map --base 67.5us:8 --axis Td=70us:84us:15 --samples 200 --spread kd=10% --output mc/
      Monte-Carlo: kd within +-10 % per class, probability of instability against N

Axes: an inverter field of the added class (Td, kd, kp, kr, L1, L2, Cf, LT, ...; with
'all_' in front, e.g. all_kd, of every class), the grid's L [H] and R [Ohm], Ssc [VA]
(short-circuit power at 270 V, 50 Hz), XR, SCR (needs --rating) and N_base0, N_base1...
(counts of the base classes). NAME=START:STOP:COUNT or NAME=VALUE; units: s/ms/us,
H/mH/uH, Ohm/mOhm, F/uF, V/kV, VA/kVA/MVA/GVA, W/kW/MW, or a bare number in SI units;
none for dimensionless fields.
Spreads: FIELD=10% (uniform relative), FIELD=2us (uniform half-width, in the field's unit).
"""
EPILOG_SCAN = """examples:
  pvhosting scan --add 75us --output scan.csv
      time-domain scan of the 75 us inverter, 1 Hz .. 9.99 kHz (below f_s/2), 3000 points
  pvhosting scan --add 75us --source model --frame dq --f-max 20kHz --output dq.nc
      the continuous model of eqs. 7-9 sampled in the dq frame (no simulation)
  pvhosting boundaries --add-scan scan.csv
      critical counts of the scanned class on the default grid
"""


def _run(name):
    """The ``func`` of sub-command ``name``: its work is imported only when it runs, so
    that ``--help`` and bad arguments import nothing heavy."""
    def run(args):
        from .commands import COMMANDS
        return COMMANDS[name](args)
    return run


class _Version(argparse.Action):
    """``--version``: the installed toolkit's version (as :data:`impedance.__version__`),
    read from the package metadata only when asked, importing nothing heavy."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="print the toolkit's version and exit"):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        try:
            version = metadata.version("pvhosting")
        except metadata.PackageNotFoundError:
            version = "0+unknown"                 # run from a source tree, not installed
        print(f"pvhosting {version}")
        parser.exit(0)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def add_scan_options(p) -> None:
    """The options that take classes and the grid from scan files (boundaries, atlas)."""
    p.add_argument("--add-scan", dest="add_scan", metavar="FILE", default=None,
                   help="the added class as a frequency scan (CSV or netCDF, see "
                        "impedance.read_scan; e.g. from 'pvhosting scan'), instead of --add")
    p.add_argument("--base-scan", dest="base_scan", action="append", default=[],
                   metavar="FILE:COUNT", help="a scanned base class and its count (repeatable)")
    p.add_argument("--grid-scan", dest="grid_scan", metavar="FILE", default=None,
                   help="the grid impedance as a scan (a file without a kind is an impedance)")


def add_output_dir_options(p, default, what) -> None:
    """``--output DIR`` and ``--overwrite`` of a command that writes a directory through
    :func:`studies.output.staged_output` (reproduce, atlas, map, weakgrid). ``default``
    ``None`` makes ``--output`` required; ``what`` names the earlier output it replaces."""
    if default is None:
        p.add_argument("--output", required=True, help="output directory")
    else:
        p.add_argument("--output", default=default,
                       help="output directory (default: %(default)s)")
    p.add_argument("--overwrite", action="store_true",
                   help=f"replace an earlier pvhosting {what} in --output (never other files)")


def _add_plant_options(p):
    p.add_argument("--plant", metavar="FILE", help="your plant file (default: the paper's; "
                   "'pvhosting plant --write FILE' writes a copy to start from)")
    p.add_argument("--grid", metavar="NAME", help="named grid of the plant file (default: the "
                   "file's default; for the paper's plant 'calibrated', L = 38 uH, R = 0; "
                   "'table_v' for Table V's network)")
    p.add_argument("--grid-l", "--grid-L", dest="grid_L", metavar="L",
                   help="grid inductance referred to the inverters' side, e.g. 38uH (a bare "
                        "number is in H), 0-1 H; overrides the named grid's L")
    p.add_argument("--grid-r", "--grid-R", dest="grid_R", metavar="R",
                   help="grid resistance, e.g. 25uOhm (a bare number is in Ohm), 0-1000 Ohm; "
                        "overrides the named grid's R")
    p.add_argument("--lt", "--LT", dest="LT", metavar="L",
                   help="transformer leakage per inverter, e.g. 20.88uH (a bare number is in "
                        "H), 0-1 H (default: the plant's, 0 for the paper)")


def _add_sweep(sub):
    """The ``pvhosting sweep`` sub-command."""
    p = sub.add_parser("sweep", help="evaluate inverter and grid admittances into a netCDF archive",
                       description="Sweep the Norton admittance (eqs. 6-9) of inverter classes "
                       "and the grid impedance over a log frequency grid; write a netCDF-4 archive.",
                       epilog=EPILOG_SWEEP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--delays", default="67.5us,75us,82.5us",
                   help="comma-separated total delays, 0-10 ms (default: %(default)s)")
    p.add_argument("--f-min", dest="f_min", default="1Hz", metavar="F",
                   help="first frequency, 1 mHz to 1 MHz (default: %(default)s)")
    p.add_argument("--f-max", dest="f_max", default="10kHz", metavar="F",
                   help="last frequency, 1 mHz to 1 MHz (default: %(default)s)")
    p.add_argument("--points", type=int, default=10000,
                   help="number of frequencies, 2 to 1,000,000 (default: %(default)s)")
    p.add_argument("--delay", default="exact", choices=DELAY_MODELS,
                   help="delay model: exact, or the Pade approximant of order 1-6 (default: "
                        "%(default)s)")
    p.add_argument("--output", default="sweep.nc", help="archive to write (default: %(default)s)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing archive")
    _add_plant_options(p)
    p.set_defaults(func=_run("sweep"))


def _add_boundaries(sub):
    """The ``pvhosting boundaries`` sub-command."""
    p = sub.add_parser("boundaries", help="critical counts of an added inverter class",
                       description="Counts of the added class at which stability changes, on top "
                       "of a base population, and the stable integer ranges (Tables II-IV).",
                       epilog=EPILOG_BOUNDARIES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--base", default="", help='base population, "DELAY:COUNT;..." e.g. "67.5us:8" '
                   "(default: empty, as Table II)")
    p.add_argument("--add", default=None, help="delay of the added class, e.g. 75us")
    add_scan_options(p)
    p.add_argument("--margin", type=float, default=None, metavar="M",
                   help="keep only counts whose modulus margin min sigma_min(I + L) is >= M")
    p.add_argument("--method", default="nyquist", choices=METHODS,
                   help="stability method (default: %(default)s; scans: nyquist only)")
    p.add_argument("--delay", default=None, choices=DELAY_MODELS,
                   help="delay model: exact (default; nyquist, sampled) or a Pade approximant "
                        "(poles: pade2, the default there)")
    p.add_argument("--n-max", dest="n_max", type=float, default=None,
                   help="largest count searched, up to 1e5 (default: 2000, the search limit)")
    p.add_argument("--feeder", action="append", metavar="DELAY=L[,R]",
                   help="feeder impedance between the bus and the class with that delay, shared "
                        "by its inverters (methods nyquist and poles), e.g. 75us=5uH or "
                        "75us=5uH,1mOhm (repeatable)")
    p.add_argument("--json", action="store_true", help="machine-readable output (strict JSON)")
    _add_plant_options(p)
    p.set_defaults(func=_run("boundaries"))


def _add_plant(sub):
    """The ``pvhosting plant`` sub-command."""
    p = sub.add_parser("plant", help="summary of a plant file, or a copy of the paper's to edit",
                       description="Print the inverter parameters, sampling frequency, delay "
                       "classes and named grids of a plant file (default the paper's), or write "
                       "the paper's plant file as a template for your own.",
                       epilog=EPILOG_PLANT, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--plant", metavar="FILE", help="plant file to summarise (default: the paper's)")
    p.add_argument("--write", metavar="FILE", help="write the paper's plant file to FILE")
    p.add_argument("--overwrite", action="store_true", help="replace an existing FILE")
    p.set_defaults(func=_run("plant"))


def _add_reproduce(sub):
    """The ``pvhosting reproduce`` sub-command."""
    p = sub.add_parser(
        "reproduce", help="reproduce the paper: eq. 11, Tables II-IV, figures, report, archives",
        description="Reproduce Liu, Zhou, Molinas: the delay limit (eq. 11) and Tables II-IV by "
        "Nyquist (exact delay), poles (Pade-2) and the exact sampled-data model, on the grid of "
        "Table V and on one grid inductance calibrated on Table II; writes a Markdown report, "
        "CSV tables, PNG figures and netCDF archives.",
        epilog="example:\n  pvhosting reproduce --output results/\n",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    add_output_dir_options(p, "results", "output")
    p.add_argument("--plant", metavar="FILE", help="plant file (default: the paper's; "
                   "'pvhosting plant --write FILE' writes a copy to start from)")
    p.add_argument("--quick", action="store_true",
                   help="Nyquist only, no figures, the weak-grid study at 75 us only and no "
                        "grid-forming section (a fast check)")
    p.add_argument("--jobs", type=_jobs, default=None, metavar="N",
                   help="processes drawing the figures (default: the cores available, within "
                        "OMP_NUM_THREADS and the like; 1: one after the other, in this process)")
    p.set_defaults(func=_run("reproduce"))


def _jobs(text):
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"--jobs must be a whole number >= 1, got {text!r}")
    return n


def _add_atlas(sub):
    """The ``pvhosting atlas`` sub-command."""
    p = sub.add_parser(
        "atlas", help="Bode, Nyquist and root-locus atlases for a population",
        description="Draw the Bode atlas (Y_pv of each class, Z_grid against the aggregated "
        "plant impedance at the boundaries), the Nyquist atlas (one inverter inside and outside "
        "each boundary) and the root locus of the added class, for a base plant plus an added "
        "class. Classes and the grid may be frequency scans (--add-scan, --base-scan, "
        "--grid-scan): they are drawn like models inside the scan band, which the figures mark; "
        "their verdicts are band-limited, and a root locus needs models only.",
        epilog="examples (default grid 'calibrated', L = 38 uH, R = 0):\n"
               "  pvhosting atlas --base 67.5us:8 --add 75us --output atlas/\n"
               "      Table III, case I: boundaries 18.07 and 699.74, three PNG figures\n"
               "  pvhosting scan --add 75us --output scan.csv && "
               "pvhosting atlas --base 67.5us:8 --add-scan scan.csv --output atlas/\n"
               "      the added class from a frequency scan: Bode and Nyquist atlases over "
               "the scan band\n",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--base", default="", help='base population, "DELAY:COUNT;..." (default empty)')
    p.add_argument("--add", default=None, help="delay of the added class, e.g. 75us")
    add_scan_options(p)
    add_output_dir_options(p, "atlas", "atlas")
    p.add_argument("--n-max", dest="n_max", type=float, default=None,
                   help="largest count searched, up to 1e5 (default: 2000, the search limit)")
    _add_plant_options(p)
    p.set_defaults(func=_run("atlas"))


def _add_simulate(sub):
    """The ``pvhosting simulate`` sub-command."""
    p = sub.add_parser(
        "simulate", help="time-domain simulation of a population (exact sampled-data model)",
        description="Simulate a population on the common bus as the digital controllers run it "
        "(ZOH, delay lambda*Ts, exact integration between samples), from the 50 Hz steady state "
        "plus a small disturbance; report the growth or decay rate against the dominant "
        "eigenvalue and write the waveforms to a netCDF archive. The grid voltage and the "
        "current references follow the plant's rated voltage (u_pv_rms) and rating.",
        epilog="examples (default grid 'calibrated', L = 38 uH, R = 0):\n"
               "  pvhosting simulate --population 75us:100 --duration 1 --output sim.nc\n"
               "      Table II: 100 inverters at 75 us lie between the boundaries 19.91 and "
               "708.76, unstable: the deviation grows\n"
               "  pvhosting simulate --population \"67.5us:8;75us:10\" --plot sim.png "
               "--output sim.nc\n"
               "      Table III, case I with 10 < 18.07 added inverters: stable, it decays\n"
               "Ranges: --duration up to 10 s, --disturbance up to 10 kA, --fs up to 1 MHz "
               "(with a unit, e.g. 500ms, or bare in s, A, Hz).\n",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--population", required=True, help='"DELAY:COUNT;...", e.g. 75us:100')
    p.add_argument("--duration", default="1s", metavar="T",
                   help="simulated time, up to 10 s (default: %(default)s)")
    p.add_argument("--disturbance", default="1A", metavar="I",
                   help="initial deviation of one inverter's current, > 0 (default: "
                        "%(default)s)")
    p.add_argument("--bound", default=None, metavar="I",
                   help="stop when |i_s| exceeds it, e.g. 5kA (default 10x the steady state)")
    p.add_argument("--fs", default=None, metavar="F",
                   help="sampling frequency, e.g. 20kHz, up to 1 MHz (default: the plant's)")
    p.add_argument("--output", default="simulation.nc", help="archive (default: %(default)s)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing archive or plot")
    p.add_argument("--plot", metavar="PNG", help="also draw the waveforms")
    _add_plant_options(p)
    p.set_defaults(func=_run("simulate"))


def _add_map(sub):
    """The ``pvhosting map`` sub-command."""
    p = sub.add_parser(
        "map", help="hosting-capacity maps against two parameters (archive and figures)",
        description="Critical counts and hosting capacity (inverters and MW) of an added "
        "class over a grid of one or two parameters, optionally Monte-Carlo over parameter "
        "tolerances and on a dask cluster; writes map.nc and PNG figures.",
        epilog=EPILOG_MAP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--axis", action="append", required=True, metavar="NAME=START:STOP:COUNT",
                   help="a map axis (one or two)")
    p.add_argument("--base", default="", help='base population, "DELAY:COUNT;..." (default empty)')
    p.add_argument("--add", default=None,
                   help="delay of the added class, e.g. 75us (default: the plant's)")
    p.add_argument("--samples", type=int, default=None, help="Monte-Carlo draws (1-100000)")
    p.add_argument("--spread", action="append", default=[], metavar="FIELD=TOL",
                   help="tolerance of an inverter field per class, e.g. kd=10%% or Td=2us")
    p.add_argument("--seed", type=int, default=0, help="Monte-Carlo seed (default: %(default)s)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS|processes",
                   help="dask scheduler: 'processes' or tcp://host:8786 (default: in-process)")
    p.add_argument("--rating", default=None, metavar="P",
                   help="plant rating for the SCR axis, e.g. 100MW (a bare number is in W)")
    p.add_argument("--n-max", dest="n_max", type=float, default=None,
                   help="largest count searched, up to 1e5 (default: 2000, the search limit "
                        "of every command); a cell without a boundary up to it hosts at least "
                        "n_max")
    add_output_dir_options(p, None, "map")
    _add_plant_options(p)
    p.set_defaults(func=_run("map"))


def _add_margins(sub):
    """The ``pvhosting margins`` sub-command."""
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
    _add_plant_options(p)
    p.set_defaults(func=_run("margins"))


def _add_scan(sub):
    """The ``pvhosting scan`` sub-command."""
    p = sub.add_parser(
        "scan", help="frequency scan of an inverter into a CSV or netCDF file",
        description="Scan the admittance of one inverter class as a scan tool would: by default "
        "on the time-domain sampled-data circuit simulator (a bus-voltage perturbation at each "
        "frequency, steady state, Fourier coefficient of the current; frequencies below f_s/2), "
        "or (--source model) from the continuous model of eqs. 7-9. The file is read back by "
        "impedance.read_scan and by --add-scan / --base-scan / --scan of the other commands.",
        epilog=EPILOG_SCAN, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--add", required=True, help="delay of the scanned class, e.g. 75us")
    p.add_argument("--source", default="simulation", choices=("simulation", "model"),
                   help="simulation (time domain, the default) or model")
    p.add_argument("--frame", default="siso", choices=("siso", "dq"),
                   help="frame of a model scan (a simulation scan is siso)")
    p.add_argument("--f-min", dest="f_min", default="1Hz", metavar="F",
                   help="first frequency (default: %(default)s)")
    p.add_argument("--f-max", dest="f_max", default=None, metavar="F",
                   help="last frequency, e.g. 20kHz (default: 0.999 f_s/2 for a simulation, "
                        "20 kHz for a model)")
    p.add_argument("--points", type=int, default=3000,
                   help="number of log-spaced frequencies, 2 to 100,000 (default: %(default)s)")
    p.add_argument("--output", required=True, help="file to write: .csv or .nc")
    p.add_argument("--overwrite", action="store_true", help="replace an existing file")
    _add_plant_options(p)
    p.set_defaults(func=_run("scan"))


def _add_weakgrid(sub):
    """The ``pvhosting weakgrid`` sub-command."""
    p = sub.add_parser(
        "weakgrid", help="hosting capacity against short-circuit power, with a PLL",
        description="Hosting capacity of one inverter class against the short-circuit power at "
        "the bus (2-60 MVA) for PLL bandwidths 5, 20, 50 Hz and the delays 67.5, 75, 82.5 us: "
        "the power-flow limit, the paper's harmonic boundary and the PLL (dq) limit, with dq "
        "Bode, Nyquist and waveform figures of a PLL-driven instability.",
        epilog="examples:\n  pvhosting weakgrid --output weakgrid/\n"
               "  pvhosting weakgrid --ssc 5MVA,20MVA --bandwidths 5Hz,50Hz --delays 75us "
               "--no-examples --output wg/\n",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    add_output_dir_options(p, "weakgrid", "weakgrid")
    p.add_argument("--ssc", default=None, metavar="S,...",
                   help="short-circuit powers, comma-separated, e.g. 5MVA,20MVA (a bare "
                        "number is in VA; default 10 from 2 MVA to 60 MVA)")
    p.add_argument("--bandwidths", default=None, metavar="F,...",
                   help="PLL natural frequencies, comma-separated (a bare number is in Hz; "
                        "default 5Hz,20Hz,50Hz)")
    p.add_argument("--delays", default=None, metavar="T,...",
                   help="total delays, comma-separated, e.g. 75us (a bare number is in s; "
                        "default 67.5us,75us,82.5us)")
    p.add_argument("--no-examples", action="store_true",
                   help="skip the example case (dq Bode, Nyquist and waveform figures)")
    _add_plant_options(p)
    p.set_defaults(func=_run("weakgrid"))


def _add_gfm(sub):
    """The ``pvhosting gfm`` sub-command."""
    p = sub.add_parser(
        "gfm", help="mixed plants: grid-following hosting beside grid-forming units",
        description="Hosting capacity of grid-following inverters (with a PLL) against the "
        "number of grid-forming units and the short-circuit power, with the binding limit "
        "(power flow, PLL, harmonic, grid-forming); the smallest grid-forming count that "
        "makes a grid-following plant stable; the power-loop mode of one grid-forming unit "
        "against grid strength; eigenloci and time-domain waveforms of a rescued plant and "
        "waveforms of a grid-forming instability.",
        epilog="examples:\n  pvhosting gfm --output gfm/\n"
               "  pvhosting gfm --ssc 8MVA,30MVA --bandwidths 100Hz --counts 0,5 "
               "--no-example --output gfm-small/\n",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    add_output_dir_options(p, "gfm", "gfm")
    p.add_argument("--ssc", default=None, metavar="S,...",
                   help="short-circuit powers, comma-separated, e.g. 8MVA,30MVA (a bare "
                        "number is in VA; default 4MVA,8MVA,15MVA,30MVA,60MVA)")
    p.add_argument("--bandwidths", default=None, metavar="F,...",
                   help="PLL natural frequencies of the grid-following inverters, "
                        "comma-separated (a bare number is in Hz; default 50Hz,100Hz)")
    p.add_argument("--counts", default="0,2,5,10,20", metavar="M,...",
                   help="grid-forming counts, comma-separated whole numbers 0-1000 "
                        "(default: %(default)s)")
    p.add_argument("--control", choices=("droop", "vsm"), default="droop",
                   help="grid-forming control, default design (default: %(default)s)")
    p.add_argument("--plant-count", dest="plant_count", type=int, default=5, metavar="N",
                   help="grid-following inverters of the plant to stabilise, 1-1000 "
                        "(default: %(default)s)")
    p.add_argument("--no-example", dest="no_example", action="store_true",
                   help="skip the examples: eigenloci and waveforms of a rescued plant, "
                        "waveforms of a grid-forming instability")
    _add_plant_options(p)
    p.set_defaults(func=_run("gfm"))


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pvhosting", description=(
        "How many digitally controlled PV inverters can a grid connection host before the "
        "grid-side current loses stability? Models, Nyquist/pole/sampled verdicts and the "
        "reproduction of Liu, Zhou, Molinas (Tables II-IV). " + GRID_HELP),
        epilog=QUANTITY_HELP + "\n\nexit status: 0 answered; 2 bad input; "
               f"{UNDECIDED_STATUS} undecided (from scans: the data do not decide some counts "
               "or margins, the headline says which and why); 130 interrupted")
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for add in (_add_sweep, _add_boundaries, _add_plant, _add_reproduce, _add_atlas,
                _add_simulate, _add_map, _add_margins, _add_scan, _add_weakgrid,
                _add_gfm):
        add(sub)
    return parser
