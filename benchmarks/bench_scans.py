"""Verdict times on scans (issues 9 and 14): a 2-port dq population from 1,000-point
scans beside the model path (exact delay, adaptive grid), and critical counts of one
scanned class beside the model path. Not a timed test. Times in seconds and machine
units (``harness.py``).

    python benchmarks/bench_scans.py [--against REF]

With ``--against REF`` (a checkout of another commit, e.g. ``git worktree add /tmp/ref
3ee9fba``) the same measurements run there too, in a child process of the same run,
and each line gives the ratio. Issue 14 allows its resolution checks at most twice the
cost of the verdicts of 3ee9fba.
"""

import argparse
import json
import os
import subprocess
import sys

from harness import Bench  # puts the repository root on sys.path

LIMIT = 2.0               # issue 14: resolution checks at most twice 3ee9fba's verdict


def measure(best) -> dict:
    """Seconds of each measurement (``best(fn, repeat)`` the best wall time); only the
    public API that 3ee9fba had, so that the same code times both."""
    import numpy as np

    from criteria import critical_counts, is_stable
    from impedance import Grid, Inverter, Scan

    inv = Inverter.paper()
    a, b = inv.with_delay(67.5e-6), inv.with_delay(75e-6)
    grid = Grid(L=38e-6)
    f = np.geomspace(1, 1e4, 1000)
    sa, sb = Scan.from_model(a, f, frame="dq"), Scan.from_model(b, f, frame="dq")
    sg = Scan.from_model(grid, f, frame="dq")
    out = {}
    is_stable([(a, 8), (b, 10)], grid)                  # warm the alone-verdict cache
    out["dq verdict, the same scans again"] = best(lambda: is_stable([(sa, 8), (sb, 10)], sg), 20)
    fresh = [[Scan(s.frequency, s.values, s.kind, s.frame) for s in (sa, sb, sg)]
             for _ in range(12)]

    def cold():             # new scan objects: nothing of an earlier verdict is reused
        c = fresh.pop()
        return is_stable([(c[0], 8), (c[1], 10)], c[2])
    out["dq verdict, new scan objects"] = best(cold, 10)
    out["dq verdict, model path"] = best(lambda: is_stable([(a, 8), (b, 10)], grid), 5)
    for points in (3000, 12000):
        scan = Scan.from_model(b, np.geomspace(1, 2e4, points))
        out[f"critical counts, one scanned class, {points} points"] = best(
            lambda: critical_counts([], scan, grid), 10)
    out["critical counts, model path"] = best(lambda: critical_counts([], b, grid), 10)
    base = [(Scan.from_model(a, np.geomspace(1, 2e4, 3000)), 8)]
    scan = Scan.from_model(b, np.geomspace(1, 2e4, 3000))
    out["critical counts, scanned base class (Table III I)"] = best(
        lambda: critical_counts(base, scan, grid), 10)
    out["critical counts, base class, model path"] = best(
        lambda: critical_counts([(a, 8)], b, grid), 10)
    return out


def _child(ref: str) -> dict:
    """:func:`measure` on the checkout ``ref``, in a child process."""
    code = ("import json, sys, time; sys.path.insert(0, sys.argv[1]); sys.path.insert(1, sys.argv[2]);"
            "import bench_scans as b;"
            "best = lambda fn, n: min(b._once(fn) for _ in range(n));"
            "print(json.dumps(b.measure(best)))")
    env = dict(os.environ, PVHOSTING_BENCH_ROOT=ref)
    run = subprocess.run([sys.executable, "-c", code, ref, os.path.dirname(__file__)],
                         capture_output=True, text=True, env=env)
    if run.returncode:
        sys.exit(f"the measurements on {ref} failed: {run.stderr.strip()[-400:]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def _once(fn) -> float:
    import time
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", metavar="REF", help="a checkout to time the same way")
    args = ap.parse_args(argv)
    bench = Bench("pvhosting scans benchmark")
    here = measure(lambda fn, n: bench.time(fn, n).wall)
    ref = _child(os.path.abspath(args.against)) if args.against else {}
    for name, t in here.items():
        line = f"{name}: {bench.fmt(t)}"
        if name in ref:
            r = t / ref[name]
            line += (f"; {args.against}: {bench.fmt(ref[name])}, ratio {r:.2f}"
                     + ("" if "model path" in name else f" (allowed {LIMIT:g})"))
        print(line)


if __name__ == "__main__":
    main()
