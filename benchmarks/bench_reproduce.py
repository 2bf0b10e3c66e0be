"""Time ``pvhosting reproduce`` (full and --quick) and its stages.

Run: ``python benchmarks/bench_reproduce.py``. Prints wall and CPU time of
the full and the quick reproduction against the targets (full < 20 s,
quick < 5 s on a 2-core machine) and the seconds of each stage of the full
run. On a shared machine judge by CPU time: wall time includes waiting for
the cores.
"""

import os
import subprocess
import sys
import tempfile
import time

TARGETS = {"full": 20.0, "quick": 5.0}


def _run(quick: bool):
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "studies.cli", "reproduce", "--output",
               os.path.join(tmp, "out")] + (["--quick"] if quick else [])
        t0, c0 = time.perf_counter(), os.times()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall, c1 = time.perf_counter() - t0, os.times()
        if proc.returncode != 0:
            sys.exit(f"reproduce failed: {proc.stderr.strip().splitlines()[-1:]}")
        cpu = (c1.children_user - c0.children_user) + (c1.children_system - c0.children_system)
        report = open(os.path.join(tmp, "out", "report.md")).read()
    stages = next((ln for ln in report.splitlines() if ln.startswith("Timings [s]:")), "")
    return wall, cpu, stages, proc.stderr


def main():
    for name, quick in (("full", False), ("quick", True)):
        wall, cpu, stages, log = _run(quick)
        ok = "met" if cpu < TARGETS[name] else "MISSED"
        print(f"{name:5s}: wall {wall:6.1f} s, CPU {cpu:6.1f} s  (target < {TARGETS[name]:g} s: "
              f"{ok} by CPU time)")
        if stages:
            print("       " + stages)
        if name == "full":
            print("       progress log (wall clock):")
            for ln in log.splitlines():
                print("         " + ln)


if __name__ == "__main__":
    main()
