"""Series-compensated grid: band-limited verdicts on scans (siso, dq) and the
Network model path against closed-loop poles computed independently
(tests/references/compensated.py: state matrix from the circuit,
Pade-2 delay, N identical inverters by their common mode).

The line is L = 38 uH with R = 0 (R = 1 mOhm already damps every count up to
800 to stability; R = 0.1 mOhm is a second set with two thresholds each)."""

import functools
import re

import numpy as np
import pytest

from criteria import critical_counts, is_stable
from impedance import Inverter, Network, Scan

from tests.references import compensated as ref

L_LINE = 38e-6
DELAYS = (67.5e-6, 75e-6)
LEVELS = (0.05, 0.2, 0.4, 0.7)
CASES = [(Td, k, 0.0) for Td in DELAYS for k in LEVELS] + [(67.5e-6, 0.4, 1e-4), (75e-6, 0.05, 1e-4)]
# by default the weakest and strongest compensation of each delay and one R > 0 case; the
# other levels (about 1 s each in two tests) with the slow cases
FAST_CASES = {(67.5e-6, 0.05, 0.0), (75e-6, 0.7, 0.0), (67.5e-6, 0.4, 1e-4)}
MARKED_CASES = [c if c in FAST_CASES else pytest.param(c, marks=pytest.mark.slow) for c in CASES]
F_TOP = 2e4
F_SISO = np.geomspace(0.01, F_TOP, 3000)      # the band that decides in siso (see below)
_F = np.geomspace(1, F_TOP, 3000)
F_DQ = _F[np.abs(_F - 50.0) > 1e-3]             # the brief's dq band
# the same plus samples approaching the pole at f1 = 50 Hz on both sides
F_DQ_NEAR = np.unique(np.concatenate(
    [F_DQ, 50.0 - np.geomspace(1e-4, 0.5, 30), 50.0 + np.geomspace(1e-4, 0.5, 30)]))


def _case_id(c):
    Td, k, R = c
    return f"Td{Td * 1e6:g}us-k{k:g}-R{R:g}"


@functools.lru_cache(maxsize=None)
def _plant(Td, k, R):
    """(inverter, network, reference params, C_s, thresholds, test counts)."""
    inv = Inverter.paper().with_delay(Td)
    net = Network(f1=50.0).line(R=R, L=L_LINE, compensation=k)
    p, C = ref.params(inv), ref.series_capacitor(k, L_LINE)
    th, start = ref.thresholds(p, L_LINE, R, C, n_max=800.0, n_grid=300)
    assert start                                   # one inverter is stable on this grid
    counts = {1, 5, 100, 800}
    for t in th:
        counts |= {int(np.floor(0.99 * t)), int(np.ceil(1.01 * t))}
    counts = sorted(n for n in counts if 1 <= n <= 800 and all(abs(n - t) > 0.01 * t for t in th))
    return inv, net, p, C, th, counts


def test_reference_reproduces_table_ii_and_aggregates_exactly():
    """Uncompensated, the reference gives Table II's 19.91 (75 us, 38 uH); its common
    mode plus the stiff-terminal modes is the explicit model's spectrum (N = 3)."""
    p75 = ref.params(Inverter.paper().with_delay(75e-6))
    th, _ = ref.thresholds(p75, L_LINE, 0.0, None, n_max=30.0, n_grid=60)
    assert th[0] == pytest.approx(19.91, abs=0.01)
    for Td, k, R in ((75e-6, 0.4, 0.0), (67.5e-6, 0.05, 1e-4)):
        p, C = ref.params(Inverter.paper().with_delay(Td)), ref.series_capacitor(k, L_LINE)
        for N in (1, 3):
            full = ref.poles([(p, N)], L_LINE, R, C, explicit=True)
            parts = np.concatenate([ref.poles([(p, N)], L_LINE, R, C)]
                                   + [ref.alone_poles(p)] * (N - 1))
            assert full.size == parts.size
            full, parts = full[np.argsort(-full.real)], parts[np.argsort(-parts.real)]
            for z in full[:8]:                     # the rightmost poles, each found in both
                assert np.min(np.abs(parts - z)) <= 1e-6 * max(abs(z), 1.0), (Td, k, N, z)
            assert full.real.max() == pytest.approx(parts.real.max(), rel=1e-6, abs=1e-9)
    # the differential modes are stable below eq. 11's limit
    for Td in DELAYS:
        assert ref.alone_poles(ref.params(Inverter.paper().with_delay(Td))).real.max() < 0


@pytest.mark.parametrize("case", MARKED_CASES, ids=_case_id)
def test_verdicts_equal_the_closed_loop_poles(case):
    inv, net, p, C, th, counts = _plant(*case)
    R = case[2]
    siso = Scan.from_model(net, F_SISO, frame="siso")
    dq = Scan.from_model(net, F_DQ_NEAR, frame="dq")
    assert siso.axis_poles == (0.0,) and dq.axis_poles == (50.0,)
    truths = []
    for N in counts:
        truth = ref.stable(p, N, L_LINE, R, C)
        truths.append(truth)
        for name, grid in (("siso", siso), ("dq", dq)):
            v = is_stable([(inv, N)], grid, delay="pade2")
            assert v.decided and v.stable == truth, (name, N, truth, v.stable, v.undecided_reasons)
        assert is_stable([(inv, N)], net, delay="pade2").stable == truth, ("network", N)
    assert any(truths) and not all(truths)         # both verdicts are exercised


@pytest.mark.parametrize("case", [(75e-6, 0.05, 0.0), (67.5e-6, 0.2, 0.0)], ids=_case_id)
def test_coarse_bands_are_undecided_near_the_poles_never_wrong(case):
    """From 1 Hz the data do not reach the poles (f = 0 in siso, f1 in dq, 0.06 Hz
    away) with |lambda| >= ARC_MIN for small counts: undecided, saying to scan lower
    (siso) or closer to the pole (dq); decided verdicts equal the reference's."""
    inv, net, p, C, th, counts = _plant(*case)
    siso1 = Scan.from_model(net, _F, frame="siso")
    dq = Scan.from_model(net, F_DQ, frame="dq")
    v = is_stable([(inv, 1)], siso1, delay="pade2")
    assert not v.decided and any("scan lower" in r for r in v.undecided_reasons)
    v = is_stable([(inv, 1)], dq, delay="pade2")
    assert not v.decided and any("50 Hz" in r for r in v.undecided_reasons)
    decided = 0
    for N in counts:
        truth = ref.stable(p, N, L_LINE, 0.0, C)
        for grid in (siso1, dq):
            v = is_stable([(inv, N)], grid, delay="pade2")
            if v.decided:
                decided += 1
                assert v.stable == truth, (N, truth, v.undecided_reasons)
    assert decided >= len(counts)                  # the large counts decide


@pytest.mark.parametrize("case", MARKED_CASES, ids=_case_id)
def test_critical_counts_equal_the_reference_thresholds(case):
    inv, net, p, C, th, counts = _plant(*case)
    for grid in (Scan.from_model(net, F_SISO, frame="siso"), net):
        b = critical_counts([], inv, grid, delay="pade2", n_max=800)
        assert b.stable_at_start
        assert len(b) == len(th), (list(b), th)
        np.testing.assert_allclose(list(b), th, rtol=1e-3)
        # every count the data do not decide lies within 1 % of a threshold, or below 1
        for lo, hi in b.undecided:
            assert hi < 1 or any(lo >= 0.99 * t and hi <= 1.01 * t for t in th), (lo, hi, th)


def test_critical_counts_on_a_dq_scan_equal_the_reference_thresholds():
    inv, net, p, C, th, counts = _plant(75e-6, 0.2, 0.0)
    b = critical_counts([], inv, Scan.from_model(net, F_DQ_NEAR, frame="dq"), delay="pade2",
                        n_max=800)
    np.testing.assert_allclose(list(b), th, rtol=1e-3)
    for lo, hi in b.undecided:
        assert hi < 1 or any(lo >= 0.99 * t and hi <= 1.01 * t for t in th), (lo, hi, th)


@pytest.mark.parametrize("N", [5, 30])
def test_an_undeclared_pole_never_gives_a_confident_verdict(N):
    inv, net, *_ = _plant(75e-6, 0.4, 0.0)
    for f in (F_DQ, F_DQ_NEAR):
        s = Scan.from_model(net, f, frame="dq")
        bare = Scan(s.frequency, s.values, s.kind, s.frame, s.f1, axis_poles=(),
                    open_loop_rhp_poles=s.open_loop_rhp_poles)
        v = is_stable([(inv, N)], bare, delay="pade2")
        assert not v.decided and v.stable is None
        # the brief's samples show the signature of a pole (growth from both sides, a
        # phase step of pi) and the reasons say so; samples that approach the pole
        # geometrically grow too slowly between neighbours for that signature, and the
        # reasons name the band round 50 Hz to rescan instead
        pat = (r"pole on the imaginary axis near ([0-9.]+) Hz" if f is F_DQ
               else r"uncertainty between ([0-9.]+) and")
        near = [float(x) for r in v.undecided_reasons for x in re.findall(pat, r)]
        assert near and min(abs(x - 50.0) for x in near) < 0.5, v.undecided_reasons


def test_a_counts_decidedness_does_not_depend_on_the_counts_judged_with_it():
    from criteria.bandlimited import BandLoop
    inv, net, p, C, th, counts = _plant(75e-6, 0.2, 0.0)
    loop = BandLoop([inv], Scan.from_model(net, F_DQ, frame="dq"), "pade2")
    x = np.geomspace(1e-3, 800, 40)                # critical_counts' probes of (0, 800]
    alone = np.array([loop.judge(np.array([[n]]))["ambiguous"][0] for n in x])
    assert not alone[x > 10].all()                  # decided alone: e.g. 12.2, 98.8, 800
    batch = loop.judge(x[:, None])
    np.testing.assert_array_equal(batch["ambiguous"], alone)
    for i, n in enumerate(x):                      # and the same count of encirclements
        assert batch["N"][i] == loop.judge(np.array([[n]]))["N"][0], n
