"""Baseline: the paper's stability boundaries the way a python-control user would get them.

For each of the 23 problems of Tables II-IV (Grid(L=38e-6, R=0), LT = 0,
second-order Pade delay) the Norton admittance of each inverter class is built
as a transfer function from eqs. 1, 5, 8, 9 with ``control.pade``,
``control.tf`` and ``control.minreal``; the grid impedance is
``Z_g = tf([L, R], [1])``. For every integer added count ``N = 0 .. 1000``
the loop ``feedback(sum_k N_k Y_pv,k, Z_g)`` (closed-loop characteristic
``1 + Z_g sum_k N_k Y_pv,k``, eq. 13 / eq. 15) is closed and its poles taken;
the integer counts at which stability changes are recorded. The same
problems are then solved by :func:`criteria.poles.pole_critical_counts`
(continuous counts, eigenvalues of the circuit state space) and both are
timed.

Run from the repository root (needs the 'bench' extra; times in seconds and machine
units, ``harness.py``)::

    python benchmarks/bench_control_baseline.py [--n-max 1000] [--problems 0 3 5]
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from harness import Bench  # puts the repository root on sys.path

from criteria.poles import pole_critical_counts
from impedance import Grid, Inverter

GRID = Grid(L=38e-6, R=0.0)


def paper_problems() -> list[dict]:
    """The 23 problems of Tables II-IV.

    Returns
    -------
    list of dict
        ``table``, ``case`` (labels), ``base``: list of ``(Td [us], count)``,
        ``added``: delay of the added class [us].
    """
    problems = [{"table": "II", "case": "-", "base": [], "added": td}
                for td in (67.5, 75.0, 82.5)]

    def add(table, case, bases, addeds):
        for base in bases:
            for td in addeds:
                problems.append({"table": table, "case": case, "base": base, "added": td})

    add("III", "I", [[(67.5, 8)], [(67.5, 32)]], (75.0, 82.5))
    add("III", "II", [[(82.5, 2)], [(82.5, 8)]], (67.5, 75.0))
    add("IV", "III", [[(67.5, 2), (75.0, 6)], [(67.5, 6), (75.0, 2)]], (79.5, 82.5))
    add("IV", "IV", [[(67.5, 2), (82.5, 6)], [(67.5, 6), (82.5, 2)]], (75.0, 79.5))
    add("IV", "V", [[(75.0, 2), (82.5, 6)], [(75.0, 6), (82.5, 2)]], (67.5, 72.0))
    return problems


def _inverter(td_us: float) -> Inverter:
    return Inverter.paper().with_delay(td_us * 1e-6)


def norton_admittance_tf(inv: Inverter):
    """Y_pv(s) of eqs. 7 and 9 as a python-control transfer function (Pade-2 delay)."""
    import control as ct

    s = ct.tf("s")
    Gd = ct.tf(*ct.pade(inv.Td, 2))                      # eq. 5
    Gs = inv.kpwm * Gd
    Gc = inv.kp + ct.tf([2 * inv.kr * inv.omega_i, 0],
                        [1, 2 * inv.omega_i, inv.omega_0**2])   # eq. 1
    wr2 = 1 / (inv.L2 * inv.Cf)
    wres2 = (inv.L1 + inv.L2) / (inv.L1 * inv.L2 * inv.Cf)
    den = inv.L1 * s**3 + inv.kd * Gs * s**2 + inv.L1 * wres2 * s + Gs * Gc * wr2
    Yeq = ((inv.L1 / inv.L2) * s**2 + (inv.kd * Gs / inv.L2) * s + wr2) / den   # eq. 9
    Y = Yeq / (Yeq * inv.LT * s + 1) if inv.LT else Yeq                          # eq. 7
    return ct.minreal(Y, verbose=False)


def baseline(problem: dict, n_max: int = 1000) -> list[int]:
    """Integer added counts at which the python-control closed loop changes stability."""
    import control as ct

    Zg = ct.tf([GRID.L, GRID.R], [1])
    Y_base = None
    for td, n in problem["base"]:
        term = n * norton_admittance_tf(_inverter(td))
        Y_base = term if Y_base is None else Y_base + term
    Y_add = norton_admittance_tf(_inverter(problem["added"]))
    stable = np.empty(n_max + 1, dtype=bool)
    for N in range(n_max + 1):
        Y = N * Y_add if Y_base is None else Y_base + N * Y_add
        p = ct.feedback(Y, Zg).poles()
        stable[N] = p.size == 0 or bool(np.all(p.real < 0))
    return [int(N) for N in np.nonzero(stable[1:] != stable[:-1])[0] + 1]


def ours(problem: dict, n_max: float = 1000) -> list[tuple[float, float]]:
    """Continuous critical counts and crossing frequencies by pole_critical_counts."""
    base = [(_inverter(td), n) for td, n in problem["base"]]
    return pole_critical_counts(base, _inverter(problem["added"]), GRID, "pade2", n_max=n_max)


def _label(p: dict) -> str:
    base = " + ".join(f"{n}x{td:g}" for td, n in p["base"]) or "empty"
    return f"{p['table']:>3} {p['case']:>3}  {base:<18} add {p['added']:>5g} us"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-max", type=int, default=1000, help="largest added count (default 1000)")
    ap.add_argument("--problems", type=int, nargs="*", help="indices of a subset (default all 23)")
    args = ap.parse_args(argv)
    bench = Bench("python-control baseline benchmark")
    problems = paper_problems()
    chosen = range(len(problems)) if not args.problems else args.problems
    print(f"{'#':>2} {'problem':<42} {'python-control changes':<24} {'t [s]':>6}   "
          f"{'pole_critical_counts (count @ Hz)':<40} {'t [s]':>6}  agree")
    t_base = t_ours = 0.0
    all_agree = True
    for i in chosen:
        p = problems[i]
        tb = bench.time(lambda: baseline(p, args.n_max), 1)
        to = bench.time(lambda: ours(p, args.n_max), 1)
        b, o = tb.result, to.result
        t_base += tb.wall
        t_ours += to.wall
        agree = [math.floor(n) + 1 for n, _ in o] == b    # first integer past each crossing
        all_agree &= agree
        o_txt = ", ".join(f"{n:.3f}@{f:.1f}" for n, f in o)
        print(f"{i:>2} {_label(p):<42} {str(b):<24} {tb.wall:>6.2f}   {o_txt:<40} {to.wall:>6.2f}"
              f"  {'yes' if agree else 'NO'}")
    n = len(list(chosen))
    print(f"\n{n} problems, counts 0..{args.n_max}: python-control {bench.fmt(t_base)} "
          f"({bench.fmt(t_base / n)} per problem, {bench.fmt(t_base / n / (args.n_max + 1))} "
          f"per count); pole_critical_counts {bench.fmt(t_ours)} ({bench.fmt(t_ours / n)} per "
          "problem)")
    print("integer boundaries agree" if all_agree else "integer boundaries DIFFER")
    return 0


if __name__ == "__main__":
    sys.exit(main())
