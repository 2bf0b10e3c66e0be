"""Hand mutation check: which core lines of impedance/ and criteria/ no test guards.

Each mutation replaces one exact snippet of one file by a wrong variant (an
off-by-one, a dropped term, a flipped sign, a loosened tolerance). It is
applied to a temporary COPY of the repository (never to the working tree),
a chosen set of fast tests is run there, and the mutation is

* ``caught``            -- the tests fail (or time out) with it,
* ``SURVIVED``          -- the tests still pass: no test guards that line,
* ``snippet-not-found`` -- the file no longer has the snippet (the code moved
  on; update the list), or has it more than once (ambiguous, not applied).

Usage::

    python tools/mutations.py --list
    python tools/mutations.py                   # all, default fast tests
    python tools/mutations.py --only rule_count_gt2 --jobs 2
    python tools/mutations.py --tests "tests/criteria/test_pins.py tests/criteria/test_rule.py"

The default tests are the fast files in :data:`FAST_TESTS` (about 30 s per
mutation on a 2-core machine); ``--tests all`` runs the whole suite.
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Test files run by default: the fast unit tests and the pins (each well under a minute).
FAST_TESTS = (
    "tests/criteria/test_pins.py",
    "tests/criteria/test_winding.py",
    "tests/criteria/test_rule.py",
    "tests/criteria/test_nyquist.py",
    "tests/criteria/test_poles.py",
    "tests/criteria/test_generalized.py",
    "tests/criteria/test_sampled.py",
    "tests/impedance/test_norton_model.py",
    "tests/impedance/test_delay.py",
    "tests/impedance/test_parameters.py",
    "tests/impedance/test_statespace.py",
    "tests/impedance/test_sampled.py",
    "tests/impedance/test_sweeps.py",
    "tests/impedance/test_ports.py",
    "tests/criteria/test_unstable_alone.py",
    "tests/criteria/test_feeders.py",
    "tests/criteria/test_batch.py",
    # independent checks beyond the paper (issue 14, item 10)
    "tests/criteria/test_hosting_by_hand.py",
    "tests/impedance/test_powerflow.py",
    "tests/criteria/test_dq_independent.py",
    "tests/criteria/test_scan_feeders.py",
    "tests/criteria/test_passivity_index.py",
    "tests/criteria/test_ranges_top.py",
)


@dataclass(frozen=True)
class Mutation:
    name: str
    file: str
    old: str
    new: str
    description: str


M = Mutation
MUTATIONS = (
    # --- criteria/boundaries.py ------------------------------------------------------
    M("ranges_first_plus0", "criteria/boundaries.py",
      "    return int(np.floor(x + 1e-9)) + 1",
      "    return int(np.floor(x + 1e-9)) + 0",
      "stable_counts: upper stable range starts one count too low"),
    M("ranges_last_minus0", "criteria/boundaries.py",
      "    return int(np.ceil(x - 1e-9)) - 1",
      "    return int(np.ceil(x - 1e-9)) - 0",
      "stable_counts: lower stable range ends one count too high"),
    M("ranges_start_unstable", "criteria/boundaries.py",
      "    stable = b.stable_at_start                  # alternates",
      "    stable = not b.stable_at_start              # alternates",
      "stable_counts: ranges alternate from the wrong verdict"),
    # the Nyquist critical counts run on the batched solver (criteria/batch.py)
    M("crossings_keep_any_imag", "criteria/batch.py",
      "            keep = ((qc.real > 0) & (qc.real <= top[act[jj]])\n"
      "                    & (np.abs(qc.imag) <= 1e-6 * np.abs(qc)))",
      "            keep = ((qc.real > 0) & (qc.real <= top[act[jj]])\n"
      "                    & (np.abs(qc.imag) <= 1e6 * np.abs(qc)))",
      "batched critical counts: keep q values that are not real"),
    M("bisect_few_iters", "criteria/batch.py",
      "def _illinois(g, a, b, rtol=1e-14, iters=80):",
      "def _illinois(g, a, b, rtol=1e-14, iters=2):",
      "batched critical counts: crossing located with 2 regula-falsi steps"),
    M("batch_direction_sign", "criteria/batch.py",
      "d = np.where(np.abs(ratio.imag) <= 1e-9 * np.abs(ratio), 0, np.sign(ratio.imag))",
      "d = np.where(np.abs(ratio.imag) <= 1e-9 * np.abs(ratio), 0, -np.sign(ratio.imag))",
      "batched critical counts: crossing directions reversed"),
    M("batch_pair_count", "criteria/batch.py",
      "z += 2 * sum(c[2] for c in cs[k:g + 1])",
      "z += sum(c[2] for c in cs[k:g + 1])",
      "batched critical counts: a crossing moves one pole, not a conjugate pair"),
    M("confirm_keep_all", "criteria/boundaries.py",
      "keep = [k for k in range(len(cands)) if stable[1 + 2 * k] != stable[2 + 2 * k]]",
      "keep = [k for k in range(len(cands))]",
      "critical counts: keep candidates that do not change stability"),
    M("delay_phase_sign", "criteria/boundaries.py",
      "return lambda x: -x, np.inf",
      "return lambda x: x, np.inf",
      "delay limit: wrong sign of the exact delay's phase"),
    M("delay_limit_before_after", "criteria/boundaries.py",
      "if before and not after:",
      "if after and not before:",
      "delay limit: accept a crossing back to stability"),
    # --- criteria/winding.py ---------------------------------------------------------
    M("winding_no_ratio", "criteria/winding.py",
      "bad = (np.abs(np.angle(ratio)) > max_step) | (np.abs(np.log(np.abs(ratio))) > log_ratio)",
      "bad = (np.abs(np.angle(ratio)) > max_step)",
      "phase_change: magnitude-ratio refinement dropped"),
    M("winding_step_09pi", "criteria/winding.py",
      "def phase_change(func, omega, max_step: float = np.pi / 8,",
      "def phase_change(func, omega, max_step: float = 0.9 * np.pi,",
      "phase_change: phase step loosened from pi/8 to 0.9 pi"),
    M("winding_ratio_10", "criteria/winding.py",
      "max_ratio: float = 2.0,",
      "max_ratio: float = 10.0,",
      "phase_change: magnitude ratio loosened from 2 to 10"),
    M("winding_converged_always", "criteria/winding.py",
      "    if np.any(values == 0):\n        converged = False",
      "    if np.any(values == 0):\n        converged = True",
      "phase_change: a locus through the origin counts as resolved"),
    M("turns_no_limit", "criteria/winding.py",
      "        total = total + np.angle((1.0 + np.asarray(limit)) / pc.values[..., -1])",
      "        total = total + 0.0",
      "nyquist_turns: the closing arc to L(inf) is ignored"),
    # --- criteria/nyquist.py ---------------------------------------------------------
    M("rule_count_gt2", "criteria/nyquist.py",
      "(counts > 1), axis=1)",
      "(counts > 2), axis=1)",
      "stability_rule: two inverters unstable alone pass"),
    M("rule_residual_loose", "criteria/nyquist.py",
      "(np.asarray(residual) <= 0.1)",
      "(np.asarray(residual) <= 0.6)",
      "stability_rule: a count far from whole is accepted"),
    M("rule_ignore_converged", "criteria/nyquist.py",
      "& (np.asarray(residual) <= 0.1) & bool(converged)",
      "& (np.asarray(residual) <= 0.1)",
      "stability_rule: an unresolved locus is accepted"),
    M("nyquist_Z_minus", "criteria/nyquist.py",
      "stability_rule(N + P, alone, counts, residual, pc.converged)",
      "stability_rule(N - P, alone, counts, residual, pc.converged)",
      "Nyquist: Z = N - P instead of P + N"),
    M("nyquist_F_inf_LT", "impedance/ports.py",
      "return Asymptote(1.0 / (self.inverter.L2 + self.inverter.LT), -1)",
      "return Asymptote(1.0 / self.inverter.L2, -1)",
      "Nyquist: L(inf) without the transformer leakage"),
    M("alone_needs_q0", "criteria/nyquist.py",
      "stable = bool(pc.converged and z == 0 and q0.real > 0)",
      "stable = bool(pc.converged and z == 0)",
      "alone verdict: a real root at the origin side ignored"),
    M("alone_degree", "criteria/nyquist.py",
      "raw = (5 - 2 * (pc.delta + tail) / np.pi) / 2",
      "raw = (4 - 2 * (pc.delta + tail) / np.pi) / 2",
      "alone verdict: wrong degree in Mikhailov's count"),
    # --- impedance/norton_model.py -------------------------------------------------------
    M("pr_resonant_2", "impedance/norton_model.py",
      "Gc = p.kp + (2.0 * p.kr * p.omega_i) * s / (s2 + (2.0 * p.omega_i) * s + p.omega_0**2)",
      "Gc = p.kp + (1.0 * p.kr * p.omega_i) * s / (s2 + (2.0 * p.omega_i) * s + p.omega_0**2)",
      "eq. 1: resonant gain halved in the Norton model"),
    M("kpwm_full", "impedance/norton_model.py",
      "kpwm = 0.5 * p.Vdc ",
      "kpwm = 1.0 * p.Vdc ",
      "PWM gain Vdc instead of Vdc/2"),
    M("kd_3pct", "impedance/norton_model.py",
      "a = (kpwm * p.kd) * s2 + b ",
      "a = (kpwm * p.kd * 1.03) * s2 + b ",
      "active damping gain 3 % high in the denominator"),
    M("lt_dropped", "impedance/norton_model.py",
      "inv_series = Y_eq * (p.LT * s) ",
      "inv_series = Y_eq * (0.0 * s) ",
      "eqs. 6-7: transformer leakage ignored"),
    M("grid_R_dropped", "impedance/norton_model.py",
      "return grid.R + s * grid.L",
      "return s * grid.L",
      "grid impedance without R"),
    M("char_parts_kp", "impedance/norton_model.py",
      "ctrl = inv.kd * L2 * inv.Cf * s**2 * r + inv.kp * r + 2 * inv.kr * inv.omega_i * s",
      "ctrl = inv.kd * L2 * inv.Cf * s**2 * r + inv.kp * r + 1 * inv.kr * inv.omega_i * s",
      "characteristic: resonant term halved"),
    # --- impedance/delay.py ----------------------------------------------------------
    M("exact_delay_sign", "impedance/delay.py",
      "x = s * np.negative(Td)",
      "x = s * Td",
      "exact delay exp(+s Td)"),
    M("pade_num_sign", "impedance/delay.py",
      "num = den * (-1.0) ** np.arange(m + 1)",
      "num = den * (-1.0) ** np.arange(1, m + 2)",
      "Pade numerator of the wrong sign"),
    # --- impedance/parameters.py -----------------------------------------------------
    M("network_refer_back", "impedance/parameters.py",
      "Z_ref = Z_lo * (U_ref / U_lo)**2",
      "Z_ref = Z_lo * (U_ref / U_lo)",
      "Grid.from_network: referred with the ratio, not its square"),
    # --- impedance/sampled.py --------------------------------------------------------
    M("delay_split_half", "impedance/sampled.py",
      "lam = Td / Ts - 0.5",
      "lam = Td / Ts - 0.4",
      "sampled model: computation delay off by 0.1 Ts"),
    # --- criteria/sampled.py, poles.py ----------------------------------------------
    M("sampled_rho_le", "criteria/sampled.py",
      "stable=bool(rho < 1)",
      "stable=bool(rho < 1.01)",
      "sampled verdict: spectral radius tolerance 1 %"),
    M("poles_abscissa", "criteria/poles.py",
      "stable=bool(top.real < 0)",
      "stable=bool(top.real < 50.0)",
      "pole verdict: poles up to 50 1/s in the RHP accepted"),
    # --- beyond the paper (issue 14, item 10) ------------------------------------------
    M("hosting_xr_no_omega", "criteria/hosting.py",
      '    R = L * w / vals["XR"] if "XR" in vals else vals.get("R", grid.R)',
      '    R = L / vals["XR"] if "XR" in vals else vals.get("R", grid.R)',
      "hosting map: XR axis gives R = L / XR (no omega)"),
    M("hosting_ssc_xr_inherit", "criteria/hosting.py",
      'XR = vals.get("XR", math.inf if grid.R == 0 else w * grid.L / grid.R)',
      'XR = vals.get("XR", math.inf if grid.R == 0 else grid.L / grid.R)',
      "hosting map: Ssc axis inherits X/R = L / R (no omega) from a resistive grid"),
    M("hosting_scr_sqrt3", "criteria/hosting.py",
      'Ssc = vals["SCR"] * rating if "SCR" in vals else vals["Ssc"]',
      'Ssc = vals["SCR"] * rating * math.sqrt(3) if "SCR" in vals else vals["Ssc"]',
      "hosting map: SCR axis with a stray sqrt(3)"),
    M("mc_relative_half", "criteria/hosting.py",
      "out[name] = 1 + rng.uniform(-w, w, (samples, n_class))",
      "out[name] = 1 + rng.uniform(-w / 2, w / 2, (samples, n_class))",
      "Monte-Carlo: relative tolerance drawn over half its width (optimistic confidence)"),
    M("op_reactive_sign", "impedance/powerflow.py",
      "            i = np.conj(t * S_k / (1.5 * U))\n            return U, i,",
      "            i = t * S_k / (1.5 * U)\n            return U, i,",
      "operating point: reactive current of the wrong sign (delivers P - jQ)"),
    M("dq_alone_rhp_once", "criteria/dq.py",
      "return 2 * alone_verdict(inv, delay).rhp_zeros",
      "return alone_verdict(inv, delay).rhp_zeros",
      "dq Nyquist: open-loop RHP poles of a class unstable alone counted once, not twice"),
    M("band_feeder_A", "criteria/batch.py",
      "A = y[j] * (zg + F0 * zf[j])",
      "A = y[j] * (zg + zf[j])",
      "scan critical counts with feeders: the added feeder's term without (1 + Z_g S_B)"),
    M("dq_poles_grid_R_half", "impedance/dq_model.py",
      "Zr = grid.R * np.eye(2) + w1 * grid.L * J",
      "Zr = 0.5 * grid.R * np.eye(2) + w1 * grid.L * J",
      "dq closed-loop poles: grid resistance halved (poles move, verdicts mostly not)"),
    M("passivity_lambda_max", "impedance/scan.py",
      "low = np.linalg.eigvalsh(0.5 * (V + np.conj(np.swapaxes(V, -1, -2))))[..., 0]",
      "low = np.linalg.eigvalsh(0.5 * (V + np.conj(np.swapaxes(V, -1, -2))))[..., -1]",
      "passivity index: largest eigenvalue of the Hermitian part used"),
    M("ranges_top_minus1", "criteria/boundaries.py",
      "last = int(np.floor(top + 1e-9)) if k == len(edges) - 2 else _last_integer_below(hi)",
      "last = int(np.floor(top + 1e-9)) - 1 if k == len(edges) - 2 else _last_integer_below(hi)",
      "stable_counts: the top range ends at n_max - 1"),
    M("bands_top_minus1", "criteria/hosting.py",
      "    top = np.floor(n_max + 1e-9)",
      "    top = np.floor(n_max + 1e-9) - 1",
      "hosting map: the top band ends at n_max - 1"),
)


def _ignore(_dir, names):
    return [n for n in names if n in {".git", ".venv", "__pycache__", ".pytest_cache", "results",
                                      "build"} or n.endswith(".egg-info")]


def _status_of_snippet(m: Mutation) -> str | None:
    path = ROOT / m.file
    if not path.is_file():
        return f"snippet-not-found (no file {m.file})"
    n = path.read_text().count(m.old)
    if n == 0:
        return "snippet-not-found"
    if n > 1:
        return f"snippet-not-found (ambiguous: {n} occurrences)"
    return None


def _run_tests(copy: Path, tests: list[str], timeout: float) -> tuple[str, float, str]:
    env = dict(os.environ, PYTHONPATH=str(copy), PYTHONDONTWRITEBYTECODE="1",
               MPLBACKEND="Agg")
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
           f"--rootdir={copy}", *tests]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(cmd, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - t0, ""
    tail = (r.stdout.strip().splitlines() or [""])[-1]
    return ("pass" if r.returncode == 0 else f"fail (rc {r.returncode})"), \
        time.perf_counter() - t0, tail


def _fresh_copy() -> Path:
    tmp = Path(tempfile.mkdtemp(prefix="pvhosting-mut-"))
    copy = tmp / "repo"
    shutil.copytree(ROOT, copy, ignore=_ignore)
    return copy


def _check_import_path(copy: Path) -> None:
    """The copy, not the (editable) install of the working tree, must be imported."""
    env = dict(os.environ, PYTHONPATH=str(copy))
    out = subprocess.run([sys.executable, "-c", "import criteria, impedance; "
                          "print(criteria.__file__); print(impedance.__file__)"],
                         cwd=copy, env=env, capture_output=True, text=True, check=True).stdout
    for line in out.split():
        if not Path(line).resolve().is_relative_to(copy.resolve()):
            raise SystemExit(f"mutations: the copy is not what gets imported ({line}); aborting")


def run_one(m: Mutation, tests: list[str], timeout: float) -> tuple[str, float, str]:
    missing = _status_of_snippet(m)
    if missing:
        return missing, 0.0, ""
    copy = _fresh_copy()
    try:
        target = copy / m.file
        target.write_text(target.read_text().replace(m.old, m.new, 1))
        status, dt, tail = _run_tests(copy, tests, timeout)
    finally:
        shutil.rmtree(copy.parent, ignore_errors=True)
    if status == "pass":
        return "SURVIVED", dt, tail
    return ("caught" if status != "timeout" else "caught (timeout)"), dt, tail


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    ap.add_argument("--only", action="append", metavar="NAME",
                    help="run only this mutation (repeatable)")
    ap.add_argument("--tests", default=None,
                    help="test paths or pytest arguments, space separated; 'all' for the "
                         "whole suite (default: FAST_TESTS)")
    ap.add_argument("--jobs", type=int, default=1, help="parallel mutations (default 1)")
    ap.add_argument("--timeout", type=float, default=300.0,
                    help="per-mutation test timeout [s] (default 300)")
    args = ap.parse_args(argv)

    if args.list:
        for m in MUTATIONS:
            note = _status_of_snippet(m)
            print(f"{m.name:26s} {m.file:26s} {m.description}" + (f"  [{note}]" if note else ""))
        return 0
    chosen = list(MUTATIONS)
    if args.only:
        names = {m.name for m in MUTATIONS}
        unknown = [n for n in args.only if n not in names]
        if unknown:
            print(f"mutations: unknown mutation(s) {', '.join(unknown)}; see --list",
                  file=sys.stderr)
            return 2
        chosen = [m for m in MUTATIONS if m.name in args.only]
    if args.jobs < 1:
        print(f"mutations: --jobs must be >= 1, got {args.jobs}", file=sys.stderr)
        return 2
    if args.tests is None:
        tests = [t for t in FAST_TESTS if (ROOT / t).exists()]
    elif args.tests == "all":
        tests = ["tests"]
    else:
        tests = shlex.split(args.tests)

    copy = _fresh_copy()
    try:
        _check_import_path(copy)
        status, dt, tail = _run_tests(copy, tests, args.timeout)
    finally:
        shutil.rmtree(copy.parent, ignore_errors=True)
    print(f"baseline (no mutation): {status} in {dt:.1f} s  {tail}", flush=True)
    if status != "pass":
        print("mutations: the chosen tests fail without any mutation; fix that first",
              file=sys.stderr)
        return 1

    results = {}

    def work(m):
        res = run_one(m, tests, args.timeout)
        results[m.name] = res
        print(f"{res[0]:18s} {m.name:26s} {res[1]:6.1f} s  {m.description}", flush=True)
        return res

    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        list(pool.map(work, chosen))

    caught = [n for n, r in results.items() if r[0].startswith("caught")]
    survived = [n for n, r in results.items() if r[0] == "SURVIVED"]
    missing = [n for n, r in results.items() if r[0].startswith("snippet-not-found")]
    applied = len(caught) + len(survived)
    print(f"\nsummary: caught {len(caught)}/{applied} applied "
          f"({len(survived)} survived, {len(missing)} snippet-not-found, {len(chosen)} listed)")
    if survived:
        print("survived: " + ", ".join(survived))
    if missing:
        print("snippet-not-found: " + ", ".join(missing))
    return 0


if __name__ == "__main__":
    sys.exit(main())
