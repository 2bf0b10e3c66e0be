"""Time ``pvhosting reproduce`` (full and --quick), its stages, ``--help`` and one query.

Run: ``python benchmarks/bench_reproduce.py [--repeats 1]``. Prints wall and CPU time,
in seconds and machine units (``harness.py``), of the full and the quick reproduction
against issue 17's goals in machine units of wall time (full <= 10, quick <= 2), the
seconds of each stage of the full run, the start-up of ``pvhosting --help`` (best of 5;
goal <= 0.3 units) and one query, ``pvhosting boundaries --add 75us`` (best of 5; goal
<= 1 unit). On a shared machine the wall time includes waiting for the cores:
compare the CPU time too.

Python caches the bytecode of what it imports (``__pycache__``) unless told not to. Where
the environment tells it not to (``PYTHONDONTWRITEBYTECODE``, as some sandboxes do), every
command compiles the toolkit's modules again (about 0.3 s of a reproduction, on one core
before the second process starts): each row is then timed twice, as the environment is
set up and as Python runs by default, with the cache in a temporary folder
(``PYTHONPYCACHEPREFIX``, filled by one untimed run of each command first).
"""

import argparse
import os
import shutil
import sys
import tempfile

from harness import ROOT, Bench

GOAL_UNITS = {"full": 10.0, "quick": 2.0}
HELP_TARGET_UNITS = 0.3
BOUNDARIES_TARGET_UNITS = 1.0


def _verdict(bench, seconds, goal):
    u = bench.units(seconds)
    return "" if u is None else f"; goal <= {goal:g} u of wall time: {'PASS' if u <= goal else 'FAIL'}"


def _run(bench, quick: bool, repeat: int, env=None, warm: bool = False):
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "studies.cli", "reproduce", "--overwrite", "--output",
               os.path.join(tmp, "out")] + (["--quick"] if quick else [])
        try:
            if warm:
                bench.time_command(cmd, 1, cwd=ROOT, env=env)
            t = bench.time_command(cmd, repeat, cwd=ROOT, env=env)
        except RuntimeError as exc:
            sys.exit(f"reproduce failed: {exc}")
        report = open(os.path.join(tmp, "out", "report.md")).read()
    stages = next((ln for ln in report.splitlines() if ln.startswith("Timings [s]:")), "")
    return t, stages, t.result.stderr


def _environments(cache_dir):
    """``(label, environment, warm up first)`` to time the commands in."""
    if not os.environ.get("PYTHONDONTWRITEBYTECODE"):
        return [("", None, False)]
    cached = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    cached["PYTHONPYCACHEPREFIX"] = cache_dir
    return [(" [as set up here: PYTHONDONTWRITEBYTECODE, no bytecode cache]", None, False),
            (" [Python's default: bytecode cached]", cached, True)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1, help="runs of each reproduction (best of)")
    args = ap.parse_args(argv)
    bench = Bench("pvhosting reproduce benchmark")
    cache_dir = tempfile.mkdtemp(prefix="pvhosting-bytecode-")
    try:
        for label, env, warm in _environments(cache_dir):
            _time_all(bench, args.repeats, label, env, warm)
    finally:
        shutil.rmtree(cache_dir, ignore_errors=True)


def _time_all(bench, repeats, label, env, warm):
    for name, argv, goal in (("pvhosting --help", ["--help"], HELP_TARGET_UNITS),
                             ("pvhosting boundaries --add 75us", ["boundaries", "--add", "75us"],
                              BOUNDARIES_TARGET_UNITS)):
        cmd = [sys.executable, "-m", "studies.cli"] + argv
        if warm:
            bench.time_command(cmd, 1, cwd=ROOT, env=env)
        t = bench.time_command(cmd, 5, cwd=ROOT, env=env)
        print(bench.line(name + label, t) + _verdict(bench, t.wall, goal))
    for name, quick in (("full", False), ("quick", True)):
        t, stages, log = _run(bench, quick, repeats, env, warm)
        print(bench.line(f"{name:5s}{label}", t) + _verdict(bench, t.wall, GOAL_UNITS[name]))
        if stages:
            print("       " + stages)
        if name == "full" and env is None:            # the log once, as set up here
            print("       progress log (wall clock):")
            for ln in log.splitlines():
                print("         " + ln)


if __name__ == "__main__":
    main()
