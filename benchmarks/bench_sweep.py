"""Benchmark: admittance sweep of 8 paper inverters over 100,000 frequencies.

Run from the repository root::

    python benchmarks/bench_sweep.py [--repeats 15] [--delay exact]

Target: ``impedance.sweep`` of 8 inverters (Table I, Td = 60 ... 85 us) over
100,000 log-spaced points (1 Hz - 20 kHz) in < 0.1 s on one core (best of
the repeats). Also reported: writing that sweep to a netCDF-4 archive and
reading it back. Times in seconds and machine units (``harness.py``). Exit status
0 on PASS, 1 on FAIL.

Importing this module runs nothing; :func:`main` sets the thread counts of
the numerical libraries to 1 before it imports numpy.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from harness import THREAD_VARS, Bench, one_core

TARGET = 0.1              # [s]
N_INVERTERS = 8
N_POINTS = 100_000
DELAYS_US = (60.0, 85.0)  # first and last delay class [us]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=15, help="timed repeats (default 15)")
    parser.add_argument("--delay", default="exact", help="delay model (default exact)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")

    pinning = one_core()
    bench = Bench("pvhosting sweep benchmark")
    import numpy as np

    import impedance
    from impedance.sweeps import frequency_grid

    plant = impedance.load_plant()
    inverter = plant["inverter"]
    delays = np.linspace(*DELAYS_US, N_INVERTERS) * 1e-6
    inverters = {f"Td={1e6 * td:.2f}us": inverter.with_delay(td) for td in delays}
    frequency = frequency_grid(1.0, 20e3, N_POINTS)
    grid = plant["grid"]

    def run():
        return impedance.sweep(inverters, grid, frequency, args.delay)

    ds = run()                                                       # warm-up
    t_sweep = bench.time(run, args.repeats)
    best = t_sweep.wall

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sweep.nc"
        t_write = bench.time(lambda: impedance.write_archive(ds, path, overwrite=True),
                             max(3, args.repeats // 3))
        size = path.stat().st_size
        t_read = bench.time(lambda: impedance.open_archive(path), max(3, args.repeats // 3))

    print(f"pvhosting sweep benchmark (numpy {np.__version__}, "
          f"{', '.join(f'{v}=1' for v in THREAD_VARS[:2])}, {pinning})")
    print(f"  {N_INVERTERS} inverters (Td {DELAYS_US[0]:g}-{DELAYS_US[1]:g} us) x "
          f"{N_POINTS:,} frequencies, delay model {args.delay!r}, best of {args.repeats}")
    print("  " + bench.line("sweep", t_sweep, target=TARGET))
    print("  " + bench.line(f"archive write ({size / 1e6:.1f} MB netCDF-4)", t_write))
    print("  " + bench.line("archive read", t_read))
    verdict = "PASS" if best < TARGET else "FAIL"
    print(f"{verdict}: sweep {best:.4f} s {'<' if best < TARGET else '>='} {TARGET} s")
    return 0 if best < TARGET else 1


if __name__ == "__main__":
    sys.exit(main())
