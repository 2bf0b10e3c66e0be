"""Verdict times on scans (issue 9): a 2-port dq population from 1,000-point scans
beside the model path (exact delay, adaptive grid), and critical counts of one
scanned class beside the model path. Not a timed test. Times in seconds and machine
units (``harness.py``).

    python benchmarks/bench_scans.py
"""

import numpy as np

from harness import Bench  # puts the repository root on sys.path

from criteria import critical_counts, is_stable
from criteria.bandlimited import BandLoop
from impedance import Grid, Inverter, Scan


def main():
    bench = Bench("pvhosting scans benchmark")
    fmt = bench.fmt

    def best(fn, repeat=20):
        return bench.time(fn, repeat).wall

    inv = Inverter.paper()
    a, b = inv.with_delay(67.5e-6), inv.with_delay(75e-6)
    grid = Grid(L=38e-6)
    f = np.geomspace(1, 1e4, 1000)
    sa, sb = Scan.from_model(a, f, frame="dq"), Scan.from_model(b, f, frame="dq")
    sg = Scan.from_model(grid, f, frame="dq")
    pop_scan, pop_model = [(sa, 8), (sb, 10)], [(a, 8), (b, 10)]
    is_stable(pop_model, grid)                    # warm the alone-verdict cache
    t_scan = best(lambda: is_stable(pop_scan, sg))
    t_model = best(lambda: is_stable(pop_model, grid), repeat=5)
    loop = BandLoop([sa, sb], sg)
    counts = np.column_stack([np.full(100, 8.0), np.arange(100.0)])
    t_batch = best(lambda: loop.judge(counts), repeat=10)
    fresh = [[Scan(s.frequency, s.values, s.kind, s.frame) for s in (sa, sb, sg)]
             for _ in range(12)]

    def cold():             # new scan objects: nothing of an earlier verdict is reused
        c = fresh.pop()
        return is_stable([(c[0], 8), (c[1], 10)], c[2])
    t_cold = best(cold, repeat=10)
    print(f"2-port dq population, scans of {f.size} points: {fmt(t_scan)} per verdict "
          f"(the same scans again), {fmt(t_cold)} on new scan objects (target < 5 ms)")
    print(f"same population, model path (exact delay, adaptive grid): {fmt(t_model)}")
    print(f"BandLoop.judge, 100 count vectors at once: {fmt(t_batch)} "
          f"({fmt(t_batch / 100)} per verdict)")
    for points in (3000, 12000):
        fs = np.geomspace(1, 2e4, points)
        scan = Scan.from_model(b, fs)
        t_cc = best(lambda: critical_counts([], scan, grid), repeat=10)
        print(f"critical counts of one scanned class (75 us, {points} points, 1 Hz-20 kHz): "
              f"{fmt(t_cc)} (target < 50 ms)")
    t_cm = best(lambda: critical_counts([], b, grid), repeat=10)
    print(f"critical counts of the same class, model path (batched winding): {fmt(t_cm)}")
    base = [(Scan.from_model(a, np.geomspace(1, 2e4, 3000)), 8)]
    scan = Scan.from_model(b, np.geomspace(1, 2e4, 3000))
    t_b = best(lambda: critical_counts(base, scan, grid), repeat=10)
    t_bm = best(lambda: critical_counts([(a, 8)], b, grid), repeat=10)
    print(f"with a scanned base class (Table III I): {fmt(t_b)}; model path "
          f"{fmt(t_bm)}")


if __name__ == "__main__":
    main()
