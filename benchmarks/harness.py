"""The one timer of the benchmarks: best-of-N wall and CPU time, in seconds and machine units.

A machine unit is the time of a fixed pure-Python + numpy workload on the machine at hand,
measured once per benchmark run by ``machine_unit.py``; a time divided by it compares across
machines and loads better than seconds do. The script is ``$PVHOSTING_MACHINE_UNIT`` (a path
to it) if that is set, else ``../shared/tools/machine_unit.py`` beside the repository (or
beside a folder that holds it, as for a git worktree); where there is none the figures are
in seconds only, with a note.

    from harness import Bench
    bench = Bench("sweep")                  # prints the header and the machine unit
    t = bench.time(run, repeat=15)          # Timing: best wall, best CPU, median wall
    print(bench.line("sweep", t, target=0.1))
    print(f"... {bench.fmt(seconds)} ...")  # "12.3 ms (0.0112 u)"

Importing this module imports no numpy, so that a benchmark may first limit itself to one
core (:func:`one_core`), and puts the repository root on ``sys.path``, so that a benchmark
runs from a source tree.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ROOT", "Bench", "Timing", "machine_unit_script", "machine_unit", "one_core",
           "THREAD_VARS"]

#: The repository timed: this one, or ``$PVHOSTING_BENCH_ROOT`` (another checkout, so
#: that a benchmark can time a reference commit in a child process of the same run).
ROOT = Path(os.environ.get("PVHOSTING_BENCH_ROOT") or Path(__file__).resolve().parents[1])
ENV_VAR = "PVHOSTING_MACHINE_UNIT"
SCRIPT = Path("shared", "tools", "machine_unit.py")
#: The thread-count variables of the numerical libraries that :func:`one_core` sets to 1.
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
               "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")

if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


@dataclass(frozen=True)
class Timing:
    """Best-of-``runs`` timing of one piece of work."""
    wall: float         #: shortest wall time of the runs [s]
    cpu: float          #: shortest CPU time (user + system) of the runs [s]
    median: float       #: median wall time [s]
    runs: int
    result: object = None


def machine_unit_script() -> Path | None:
    """``machine_unit.py`` from ``$PVHOSTING_MACHINE_UNIT``, else the first
    ``shared/tools/machine_unit.py`` beside the repository or one of its parent folders;
    None if there is none."""
    given = os.environ.get(ENV_VAR)
    if given:
        return Path(given) if Path(given).is_file() else None
    return next((p / SCRIPT for p in ROOT.parents if (p / SCRIPT).is_file()), None)


def machine_unit() -> tuple[float | None, str]:
    """(machine unit [s] or None, where it came from or why there is none)."""
    script = machine_unit_script()
    if script is None:
        where = os.environ.get(ENV_VAR) or f"{ROOT.parent / SCRIPT} (or further up)"
        return None, (f"no machine unit: {where} not found (set {ENV_VAR} to the path of "
                      "machine_unit.py); figures in seconds only")
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    try:
        return float(run.stdout.split()[-1]), f"{script.name}, measured in this run"
    except (IndexError, ValueError):
        return None, f"no machine unit: {script} printed no number ({run.stderr.strip()[-200:]})"


def one_core() -> str:
    """Limit this process to one thread of the numerical libraries (:data:`THREAD_VARS`)
    and to one CPU where the OS allows it; call it before numpy is imported (a warning
    says when it was not). Returns what was done, for the benchmark's report."""
    for var in THREAD_VARS:
        os.environ[var] = "1"
    if "numpy" in sys.modules:
        print("warning: numpy was imported before the thread limits were set", file=sys.stderr)
    if hasattr(os, "sched_setaffinity"):
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}"
    return "not pinned (no sched_setaffinity)"


def _fmt_seconds(s: float) -> str:
    if s < 1e-3:
        return f"{s * 1e6:.1f} us"
    if s < 1.0:
        return f"{s * 1e3:.1f} ms"
    return f"{s:.2f} s"


class Bench:
    """A benchmark run: measures the machine unit once and formats every time with it.

    Parameters
    ----------
    name : str
        Printed in the header line.
    quiet : bool, default False
        Do not print the header.
    """

    def __init__(self, name: str, quiet: bool = False):
        self.name = name
        self.unit, self.unit_note = machine_unit()
        if not quiet:
            print(self.header(), flush=True)

    def header(self) -> str:
        if self.unit is None:
            return f"{self.name}: {self.unit_note}"
        return (f"{self.name}: machine unit {self.unit:.3f} s ({self.unit_note}); "
                "u = seconds / machine unit")

    def units(self, seconds: float) -> float | None:
        """``seconds`` in machine units, or None without a unit."""
        return None if self.unit is None else seconds / self.unit

    def fmt(self, seconds: float) -> str:
        """``"12.3 ms (0.0112 u)"``; seconds only without a unit."""
        u = self.units(seconds)
        return _fmt_seconds(seconds) + ("" if u is None else f" ({u:.3g} u)")

    def time(self, fn, repeat: int = 5, warmup: int = 0) -> Timing:
        """Run ``fn()`` ``warmup`` times untimed, then ``repeat`` times timed."""
        if repeat < 1:
            raise ValueError(f"repeat must be at least 1, got {repeat!r}")
        for _ in range(warmup):
            fn()
        walls, cpus, out = [], [], None
        for _ in range(repeat):
            c, t = time.process_time(), time.perf_counter()
            out = fn()
            walls.append(time.perf_counter() - t)
            cpus.append(time.process_time() - c)
        return Timing(min(walls), min(cpus), statistics.median(walls), repeat, out)

    def time_command(self, cmd, repeat: int = 1, **kwargs) -> Timing:
        """Run the command ``cmd`` (a list, for :func:`subprocess.run`) ``repeat`` times; CPU
        is the children's user + system time. ``result`` is the last CompletedProcess; a
        failed run raises ``RuntimeError`` with the end of its stderr."""
        kwargs.setdefault("capture_output", True)
        kwargs.setdefault("text", True)
        walls, cpus, proc = [], [], None
        for _ in range(repeat):
            c0, t = os.times(), time.perf_counter()
            proc = subprocess.run(cmd, **kwargs)
            walls.append(time.perf_counter() - t)
            c1 = os.times()
            cpus.append(c1.children_user - c0.children_user
                        + c1.children_system - c0.children_system)
            if proc.returncode != 0:
                tail = (proc.stderr or "").strip().splitlines()[-1:]
                raise RuntimeError(f"{' '.join(map(str, cmd))} failed ({proc.returncode}): {tail}")
        return Timing(min(walls), min(cpus), statistics.median(walls), repeat, proc)

    def line(self, label: str, t: Timing, target: float | None = None,
             by: str = "wall") -> str:
        """One result line: best wall and CPU in seconds and units, the median, and the
        verdict against ``target`` [s] judged by the best ``by`` time ("wall" or "cpu")."""
        text = f"{label}: {self.fmt(t.wall)}, CPU {self.fmt(t.cpu)}"
        if t.runs > 1:
            text += f" (best of {t.runs}; median {_fmt_seconds(t.median)})"
        if target is not None:
            value = t.wall if by == "wall" else t.cpu
            text += f"; target < {_fmt_seconds(target)}: {'PASS' if value < target else 'FAIL'}"
        return text
