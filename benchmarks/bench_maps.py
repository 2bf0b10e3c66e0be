"""Benchmark of the batched boundary solver, hosting maps and stability_map (issue 10).

Prints, with wall and CPU time (the machine is shared; CPU time is the fairer
figure): the 46 boundaries of Tables II-IV batched, against the old per-problem
search (tests/references/per_problem.py) and against ``critical_counts``
(now a batch of one) in the same run (target <= 10 ms); a 100 x 100 Td x Ssc map
(target <= 2 s on one core), 200 x 200 measured and 1000 x 1000 extrapolated;
``stability_map`` populations per second for 3 classes (target >= 50,000); and,
if dask is installed, the overhead of a 2-worker LocalCluster on the 200 x 200 map.

Run: ``python benchmarks/bench_maps.py [--no-dask]``. Times in seconds and machine units
(``harness.py``).
"""

from __future__ import annotations

import sys

import numpy as np

from harness import Bench  # puts the repository root on sys.path
from criteria import critical_counts, stability_map  # noqa: E402
from criteria.batch import solve_boundaries  # noqa: E402
from criteria.hosting import hosting_map  # noqa: E402
from impedance import Grid, Inverter, sweep  # noqa: E402
from studies.problems import paper_problems  # noqa: E402
from tests.references.per_problem import reference_critical_counts  # noqa: E402


def main(argv):
    bench = Bench("pvhosting maps benchmark")
    fmt = bench.fmt

    def best(fn, repeat=5):
        """(best wall [s], best CPU [s], result)."""
        t = bench.time(fn, repeat)
        return t.wall, t.cpu, t.result

    inv = Inverter.paper()
    grid = Grid(L=38e-6, R=0)
    probs = paper_problems(inv)
    batch = [(p.base, p.added, grid) for p in probs]
    solve_boundaries(batch)                               # warm the alone-verdict cache
    t_b, c_b, res = best(lambda: solve_boundaries(batch), 7)
    t_r, c_r, ref = best(lambda: [reference_critical_counts(p.base, p.added, grid)
                                  for p in probs], 2)
    t_1, c_1, _ = best(lambda: [critical_counts(p.base, p.added, grid) for p in probs], 2)
    n = int(np.sum(~np.isnan(res.counts)))
    worst = max(float(np.max(np.abs(res.counts[i][:len(r.counts)] - r.counts), initial=0))
                for i, r in enumerate(ref))
    print(f"Tables II-IV, {n} boundaries: batched {fmt(t_b)} (CPU {fmt(c_b)}); "
          f"old per-problem search {fmt(t_r)} (CPU {fmt(c_r)}), ratio "
          f"{t_r / t_b:.0f}x; critical_counts one by one (batches of one) {fmt(t_1)}; "
          f"target <= 10 ms; largest difference {worst:.1e} inverters")

    def td_ssc(k, **kw):
        axes = {"Td": np.linspace(50e-6, 85e-6, k), "Ssc": np.linspace(2e6, 60e6, k)}
        return hosting_map(inv, grid, axes, **kw)

    td_ssc(10)
    t100, c100, _ = best(lambda: td_ssc(100), 2)
    print(f"100 x 100 Td x Ssc map (exact delay): {fmt(t100)} (CPU {fmt(c100)}; "
          "target <= 2 s on one core)")
    t200, c200, _ = best(lambda: td_ssc(200), 1)
    print(f"200 x 200 map: {fmt(t200)} (CPU {fmt(c200)}); 1000 x 1000 extrapolated (x25): "
          f"{fmt(25 * t200)} (CPU {fmt(25 * c200)})")

    classes = {f"{t:g}us": inv.with_delay(t * 1e-6) for t in (60, 75, 82.5)}
    import xarray as xr
    for g in (grid, Grid(L=30e-6, R=2e-3)):
        sw = sweep(classes, g, np.geomspace(1, 1e5, 50))
        rows = np.random.default_rng(0).integers(0, 800, (50_000, 3)).astype(float)
        rows[rows.sum(axis=1) == 0, 0] = 1
        da = xr.DataArray(rows, dims=("population", "inverter"),
                          coords={"inverter": list(classes)})
        stability_map(sw, da[:100])
        t, c, m = best(lambda: stability_map(sw, da), 2)
        print(f"stability_map, 3 classes, 50,000 random populations (counts 0-800), grid "
              f"L = {g.L * 1e6:g} uH, R = {g.R * 1e3:g} mOhm: {len(rows) / t:,.0f} populations/s "
              f"(CPU {len(rows) / c:,.0f}/s; target >= 50,000; {fmt(t)} for all); "
              f"{float(m['stable'].mean()):.0%} stable")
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
        t_dask, c_dask, _ = best(lambda: td_ssc(200, scheduler=client, chunk_size=5000), 1)
    print(f"200 x 200 map on a 2-worker LocalCluster: {fmt(t_dask)} vs in-process {fmt(t200)} "
          f"(overhead {t_dask - t200:+.2f} s; client CPU {fmt(c_dask)}; this machine has 2 "
          "cores shared with other sessions)")


if __name__ == "__main__":
    main(sys.argv[1:])
