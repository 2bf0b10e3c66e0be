"""Benchmark: all critical counts of Tables II-IV (23 problems, 46 boundaries).

pvhosting's Nyquist method (exact delay) against the way a python-control user
would do it (Pade-2 transfer functions, ``control.feedback`` for every integer
count 0..1000, poles), see ``bench_control_baseline.py``. Targets (issue 3):
pvhosting under 0.3 s on one core, at least 100x faster, same boundaries. Times in
seconds and machine units (``harness.py``).

    python benchmarks/bench_criteria.py            # needs the 'bench' extra: pip install -e .[bench]
    python benchmarks/bench_criteria.py --no-baseline
"""

from __future__ import annotations

import argparse
import math
import sys

from harness import Bench, one_core  # puts the repository root on sys.path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-baseline", action="store_true", help="skip the python-control baseline")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    pinning = one_core()                                 # before numpy is imported
    from criteria import critical_counts
    from criteria.alone import alone_verdict
    from impedance import Grid, Inverter
    from studies.problems import paper_problems

    grid = Grid(L=38e-6, R=0.0)

    def run_ours(problems, method="nyquist", delay="exact"):
        return [critical_counts(p.base, p.added, grid, method=method, delay=delay, n_max=1000)
                for p in problems]

    bench = Bench(f"pvhosting criteria benchmark (one thread, {pinning})")
    problems = paper_problems(Inverter.paper(), include_zero_delay=False)
    run_ours(problems)                                   # warm-up

    def cold():
        alone_verdict.cache_clear()                      # no help from an earlier repeat
        return run_ours(problems)
    t = bench.time(cold, args.repeats)
    best, res = t.wall, t.result
    n_b = sum(len(r) for r in res)
    print(bench.line(f"pvhosting nyquist/exact: {len(problems)} problems, {n_b} boundaries", t,
                     target=0.3))
    t = bench.time(lambda: run_ours(problems, "poles", "pade2"), 1)
    poles = t.result
    print(bench.line(f"pvhosting poles/pade2:   {len(problems)} problems", t))
    if args.no_baseline:
        return 0 if best < 0.3 else 1
    try:
        import control  # noqa: F401
        from bench_control_baseline import baseline
    except ImportError as exc:
        print(f"baseline skipped: {exc} (pip install -e .[bench])")
        return 0 if best < 0.3 else 1
    t = bench.time(lambda: [baseline({"base": [(inv.Td * 1e6, n) for inv, n in p.base],
                                      "added": p.added.Td * 1e6}, n_max=1000)
                            for p in problems], 1)
    t_base, base = t.wall, t.result
    same = all([math.ceil(c) for c in r.counts] == b for r, b in zip(res, base))
    print(f"python-control baseline: {len(problems)} problems x 1001 counts in "
          f"{bench.fmt(t_base)}")
    print(f"speed-up: {t_base / best:.0f}x (target >= 100x: {'PASS' if t_base / best >= 100 else 'FAIL'}); "
          f"same integer boundaries: {same}")
    for p, r, q, b in zip(problems, res, poles, base):
        print(f"  {p.label:<52} nyquist {', '.join(f'{c:8.3f}' for c in r.counts)}   "
              f"poles {', '.join(f'{c:8.3f}' for c in q.counts)}   python-control {b}")
    return 0 if (best < 0.3 and same) else 1


if __name__ == "__main__":
    sys.exit(main())
