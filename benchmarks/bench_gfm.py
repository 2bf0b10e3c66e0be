"""Benchmark (issue 16): the dq admittance of one grid-forming class on 1,000 frequencies,
its open-loop RHP-pole count (state space, Pade-6), and critical counts of one mixed plant
(one grid-forming and one grid-following class; target <= 100 ms), beside the same search
for a grid-following plant alone, which bounds it; then the reproduction's short
grid-forming section (``studies.paper.GFM_SECTION``), computed and drawn once, in CPU time
(target <= 1.5 s).

Run: python benchmarks/bench_gfm.py (times in seconds and machine units, ``harness.py``)
"""

import tempfile
import time
from pathlib import Path

import numpy as np

from harness import Bench  # puts the repository root on sys.path

import impedance as im
from criteria import critical_counts
from impedance.gfm_model import gfm_port
from impedance.powerflow import operating_point
from studies.figures import gfm as gfmfigures
from studies.gfm import gfm_study
from studies.paper import GFM_SECTION
from studies.render import Renderer


def main():
    bench = Bench("pvhosting grid-forming benchmark")
    fmt = bench.fmt

    def best(func, repeat=10):
        return bench.time(func, repeat, warmup=1).wall

    inv = im.Inverter.paper().replace(LT=im.load_plant()["LT"])
    gfm, gfl = inv.with_gfm("droop"), inv.with_pll(100.0)
    grid = im.Grid(L=20e-6)
    op = operating_point([(gfm, 2), (gfl, 4)], grid)
    f = np.geomspace(0.1, 1e4, 1000)
    print(f"dq admittance of a grid-forming class, 1,000 frequencies: "
          f"{fmt(best(lambda: im.dq_admittance(gfm, f, op)))}")
    print(f"its open-loop RHP poles (state space, Pade-6): "
          f"{fmt(best(lambda: gfm_port(gfm, op).open_loop_rhp_poles))}")
    for label, base, added in (("grid-following added to 2 grid-forming", [(gfm, 2)], gfl),
                               ("grid-forming added to 5 grid-following", [(gfl, 5)], gfm)):
        t = best(lambda: critical_counts(base, added, grid, n_max=40), 3)
        b = critical_counts(base, added, grid, n_max=40)
        print(f"critical counts, mixed plant ({label}, 20 uH): {fmt(t)} (target <= 100 ms); "
              f"counts {[round(c, 3) for c in b.counts]}, power flow ends at "
              f"{b.feasible_up_to:.3f}")
    ref = inv.with_pll(100.0).replace(P=400e3)
    t = best(lambda: critical_counts([(ref, 2)], gfl, grid, n_max=40), 3)
    print(f"the same search, two grid-following classes (no grid-forming): {fmt(t)}")
    reproduction_section(bench, inv)


def reproduction_section(bench, inv):
    """The reproduction's grid-forming section: its study and its two figures (drawn in
    this process, as ``--jobs 1`` does), CPU time."""
    c = time.process_time()
    res = gfm_study(inv, **GFM_SECTION)
    compute = time.process_time() - c
    with tempfile.TemporaryDirectory() as tmp, Renderer(1) as renderer:
        # matplotlib imported and its fonts loaded first, as in the reproduction, where
        # the section's figures follow two dozen others
        renderer.submit("warm-up.png", gfmfigures.plot_power_loop, res=res,
                        path=Path(tmp) / "warm-up.png")
        c = time.process_time()
        for name, plot in (("gfm_hosting.png", gfmfigures.plot_hosting_map),
                           ("gfm_power_loop.png", gfmfigures.plot_power_loop)):
            renderer.submit(name, plot, res=res, path=Path(tmp) / name)
        draw = time.process_time() - c
    total = compute + draw
    print(f"the reproduction's grid-forming section ({res.binding.size} cases): study "
          f"{bench.fmt(compute)}, figures {bench.fmt(draw)}, CPU {bench.fmt(total)} "
          f"(target <= 1.5 s: {'PASS' if total <= 1.5 else 'FAIL'})")


if __name__ == "__main__":
    main()
