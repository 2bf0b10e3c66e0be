"""Benchmarks of the exact sampled-data model (issue 5).

1. ``simulate``: 0.5 s of a three-class population at 20 kHz (target < 2 s).
2. ``sampled_critical_counts`` for every problem of Tables II-IV of the paper
   (23 problems, Grid(L = 38 uH, R = 0), LT = 0; target < 5 s in total).

Run from the repository root (times in seconds and machine units, ``harness.py``)::

    python benchmarks/bench_sampled.py
"""

from __future__ import annotations

from harness import Bench  # puts the repository root on sys.path

from criteria.sampled import sampled_critical_counts, sampled_delay_limit  # noqa: E402
from impedance import Grid, Inverter  # noqa: E402
from impedance.timedomain.sampled import simulate  # noqa: E402
from studies.problems import paper_problems  # noqa: E402

US = 1e-6
GRID = Grid(L=38e-6, R=0.0)


def main() -> None:
    bench = Bench("pvhosting sampled-data benchmark")
    inv = Inverter.paper()
    pop = [(inv.with_delay(67.5 * US), 2), (inv.with_delay(75 * US), 6),
           (inv.with_delay(82.5 * US), 3)]
    simulate(pop, GRID, 0.01)                                      # warm-up
    t = bench.time(lambda: simulate(pop, GRID, 0.5), 1)
    ds = t.result
    print(bench.line(f"simulate: 0.5 s at 20 kHz ({ds.attrs['steps']} steps), three classes "
                     f"{[(round(i.Td / US, 1), n) for i, n in pop]}", t, target=2.0))
    print(f"  {ds.attrs['status']}; growth rate estimate {ds.attrs['growth_rate_estimate']:.3f} "
          f"1/s, predicted {ds.attrs['growth_rate_predicted']:.3f} 1/s")

    problems = paper_problems(inv, include_zero_delay=False)

    def all_problems():
        return [(p, sampled_critical_counts(p.base, p.added, GRID)) for p in problems]
    t = bench.time(all_problems, 1)
    rows = t.result
    print(bench.line(f"sampled critical counts, {len(rows)} problems of Tables II-IV", t,
                     target=5.0))
    for p, found in rows:
        counts = "; ".join(f"{c:.4f} @ {f:.1f} Hz" for c, f in found) or "none"
        print(f"  {p.label:48s}: {counts}")

    t = bench.time(lambda: sampled_delay_limit(inv), 1)
    Td, f = t.result
    print(f"sampled delay limit of the paper inverter alone: Td = {Td / US:.3f} us at "
          f"{f:.1f} Hz ({bench.fmt(t.wall)})")


if __name__ == "__main__":
    main()
