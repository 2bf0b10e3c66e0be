"""Time ``pvhosting reproduce`` (full and --quick), its stages, ``--help`` and one query.

Run: ``python benchmarks/bench_reproduce.py [--repeats 1]``. Prints wall and CPU time,
in seconds and machine units (``harness.py``), of the full and the quick reproduction
against issue 17's goals in machine units of wall time (full <= 10, quick <= 2), the
seconds of each stage of the full run, the start-up of ``pvhosting --help`` (best of 5;
goal <= 0.3 units) and one query, ``pvhosting boundaries --add 75us`` (best of 5; goal
<= 1 unit). On a shared machine the wall time includes waiting for the cores:
compare the CPU time too.
"""

import argparse
import os
import sys
import tempfile

from harness import ROOT, Bench

GOAL_UNITS = {"full": 10.0, "quick": 2.0}
HELP_TARGET_UNITS = 0.3
BOUNDARIES_TARGET_UNITS = 1.0


def _verdict(bench, seconds, goal):
    u = bench.units(seconds)
    return "" if u is None else f"; goal <= {goal:g} u of wall time: {'PASS' if u <= goal else 'FAIL'}"


def _run(bench, quick: bool, repeat: int):
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "studies.cli", "reproduce", "--overwrite", "--output",
               os.path.join(tmp, "out")] + (["--quick"] if quick else [])
        try:
            t = bench.time_command(cmd, repeat, cwd=ROOT)
        except RuntimeError as exc:
            sys.exit(f"reproduce failed: {exc}")
        report = open(os.path.join(tmp, "out", "report.md")).read()
    stages = next((ln for ln in report.splitlines() if ln.startswith("Timings [s]:")), "")
    return t, stages, t.result.stderr


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1, help="runs of each reproduction (best of)")
    args = ap.parse_args(argv)
    bench = Bench("pvhosting reproduce benchmark")
    t = bench.time_command([sys.executable, "-m", "studies.cli", "--help"], 5, cwd=ROOT)
    print(bench.line("pvhosting --help", t) + _verdict(bench, t.wall, HELP_TARGET_UNITS))
    t = bench.time_command([sys.executable, "-m", "studies.cli", "boundaries", "--add", "75us"],
                           5, cwd=ROOT)
    print(bench.line("pvhosting boundaries --add 75us", t)
          + _verdict(bench, t.wall, BOUNDARIES_TARGET_UNITS))
    for name, quick in (("full", False), ("quick", True)):
        t, stages, log = _run(bench, quick, args.repeats)
        print(bench.line(f"{name:5s}", t) + _verdict(bench, t.wall, GOAL_UNITS[name]))
        if stages:
            print("       " + stages)
        if name == "full":
            print("       progress log (wall clock):")
            for ln in log.splitlines():
                print("         " + ln)


if __name__ == "__main__":
    main()
