"""Benchmark (issue 11): the dq admittance of one class with a PLL on 1,000
frequencies (target < 2 ms), one dq verdict (exact delay), critical counts of one dq
class (target < 100 ms), and the weak-grid study (target < 30 s; its PLL limits come
from the same critical-count search).

Run: python benchmarks/bench_pll.py (times in seconds and machine units, ``harness.py``)
"""

import numpy as np

from harness import Bench  # puts the repository root on sys.path

import impedance as im
from criteria.dq import dq_first_unstable, dq_verdict
from impedance.dq_model import dq_admittance
from impedance.powerflow import operating_point


def main():
    bench = Bench("pvhosting PLL benchmark")
    fmt = bench.fmt

    def best(func, repeat=20):
        return bench.time(func, repeat).wall

    plant = im.load_plant()
    inv = im.Inverter.paper().replace(LT=plant["LT"]).with_pll(20.0)
    grid = im.Grid(L=10e-6)
    op = operating_point([(inv, 10)], grid)
    f = np.geomspace(0.1, 1e4, 1000)
    t_adm = best(lambda: dq_admittance(inv, f, op))
    t_ver = best(lambda: dq_verdict([(inv, 10)], grid), 5)
    t_lim = best(lambda: dq_first_unstable(inv, grid, 100), 3)
    print(f"dq admittance, 1,000 frequencies: {fmt(t_adm)} (target < 2 ms)")
    print(f"dq verdict (exact delay, one population): {fmt(t_ver)}")
    print(f"first unstable count, one class, 1..100 (dq_first_unstable: the critical-count "
          f"search): {fmt(t_lim)}")
    from criteria import critical_counts
    from criteria.hosting import grid_from_ssc
    for label, g in (("10 uH grid", grid), ("calibrated 38 uH grid", im.Grid(L=38e-6)),
                     ("Ssc = 20 MVA", grid_from_ssc(20e6))):
        t_cc = best(lambda: critical_counts([], inv, g, n_max=1000), 3)
        b = critical_counts([], inv, g, n_max=1000)
        print(f"critical counts of one dq class (PLL 20 Hz), {label}: {fmt(t_cc)} "
              f"(target < 100 ms); counts {[round(c, 3) for c in b]}, power flow ends at "
              f"{b.feasible_up_to:.3f}")
    from studies.weakgrid import weakgrid_study
    t = bench.time(weakgrid_study, 1)
    print(bench.line(f"weak-grid study ({t.result.binding.size} cases, with examples)", t,
                     target=30.0))


if __name__ == "__main__":
    main()
