"""Benchmark of the batched boundary solver and hosting maps (issue 10).

Prints: the 46 boundaries of Tables II-IV (batched vs today's per-problem
``critical_counts`` in the same run, and the ratio; target <= 10 ms), a
100 x 100 Td x Ssc map (target <= 2 s on one core), 200 x 200 measured and
1000 x 1000 extrapolated from it, and, if dask is installed, the overhead of
a 2-worker LocalCluster over in-process on the 200 x 200 map.

Run: ``python benchmarks/bench_maps.py [--no-dask]``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from criteria import critical_counts
from criteria.batch import solve_boundaries
from criteria.hosting import hosting_map
from impedance import Grid, Inverter
from studies.problems import paper_problems


def best(fn, repeat=5):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main(argv):
    inv = Inverter.paper()
    grid = Grid(L=38e-6, R=0)
    probs = paper_problems(inv)
    batch = [(p.base, p.added, grid) for p in probs]
    solve_boundaries(batch)                               # warm the alone-verdict cache
    t_batch, res = best(lambda: solve_boundaries(batch), 7)
    t_one, ref = best(lambda: [critical_counts(p.base, p.added, grid) for p in probs], 2)
    n = int(np.sum(~np.isnan(res.counts)))
    worst = max(float(np.max(np.abs(res.counts[i][:len(r.counts)] - r.counts), initial=0))
                for i, r in enumerate(ref))
    print(f"Tables II-IV, {n} boundaries: batched {t_batch * 1e3:.1f} ms, per-problem "
          f"{t_one * 1e3:.0f} ms, ratio {t_one / t_batch:.0f}x (target <= 10 ms); "
          f"largest difference {worst:.1e} inverters")

    def td_ssc(k, **kw):
        axes = {"Td": np.linspace(50e-6, 85e-6, k), "Ssc": np.linspace(2e6, 60e6, k)}
        return hosting_map(inv, grid, axes, **kw)

    td_ssc(10)
    t100, _ = best(lambda: td_ssc(100), 2)
    print(f"100 x 100 Td x Ssc map (exact delay): {t100:.2f} s (target <= 2 s on one core)")
    t200, _ = best(lambda: td_ssc(200), 1)
    print(f"200 x 200 map: {t200:.2f} s; 1000 x 1000 extrapolated (x25): "
          f"{25 * t200 / 60:.1f} min")
    if "--no-dask" in argv:
        return
    try:
        import distributed
    except ImportError:
        print("dask not installed: no LocalCluster figure (pip install -e .[dask])")
        return
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        td_ssc(10, scheduler=client)
        t = time.perf_counter()
        td_ssc(200, scheduler=client, chunk_size=5000)
        t_dask = time.perf_counter() - t
    print(f"200 x 200 map on a 2-worker LocalCluster: {t_dask:.2f} s vs in-process {t200:.2f} s "
          f"(overhead {t_dask - t200:+.2f} s; this machine has 2 cores shared with other work)")


if __name__ == "__main__":
    main(sys.argv[1:])
