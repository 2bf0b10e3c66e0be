"""Headline numbers and stable ranges pinned against references that share no
code with ``criteria``: the paper's tables (data/paper_tables.csv) and the
independent circuit solve of ``tests/references/lcl.py`` (element
equations solved numerically; Pade state-space model from scipy).

On the calibrated grid (``Grid(L=38e-6, R=0)``, the fit of Table II) the
characteristic of ``n`` added inverters on a base population is
``1 + Z_g (sum_k n_k Y_k + n Y_add) = 0`` (eq. 15); a pole is on the axis at
``j w`` when ``n = q(w) = -(1 + Z_g sum n_k Y_k) / (Z_g Y_add)`` is real.
Here ``Y`` comes from the reference circuit and the zeros of ``Im q`` are
found by a plain scan plus Brent's method written below.
"""

import numpy as np
import pytest
from scipy.optimize import brentq, fsolve

from criteria import critical_counts, stable_counts
from criteria.sampled import sampled_verdict
from impedance import Grid, Inverter
from studies.problems import paper_problems
from tests.references import lcl as ref

US = 1e-6
L_CAL = 38e-6
GRID = Grid(L=L_CAL, R=0.0)
INV = Inverter.paper()
PROBLEMS = paper_problems(INV, include_zero_delay=False)


def ref_admittance(inv, s):
    """``Y_pv`` of the reference circuit (voltage applied behind ``LT``) [S]."""
    return -ref.circuit_current(inv, s, "exact", i_ref=0.0, u=1.0, terminal=False)


def ref_crossings(base, added, f=np.geomspace(52.0, 2000.0, 800)):
    """Sorted counts ``q(w)`` at the zeros of ``Im q`` in ``f`` [Hz], 0 < q < 3000."""
    def q(w):
        s = 1j * np.atleast_1d(w)
        Zg = L_CAL * s
        total = sum((n * ref_admittance(i, s) for i, n in base), np.zeros_like(s))
        return -(1.0 + Zg * total) / (Zg * ref_admittance(added, s))

    w = 2 * np.pi * f
    im = q(w).imag
    out = []
    for i in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        wc = brentq(lambda x: q(x)[0].imag, w[i], w[i + 1], xtol=1e-14 * w[i])
        qc = q(wc)[0]
        if 0 < qc.real < 3000:
            out.append(float(qc.real))
    return sorted(out)


def ref_common_mode_stable(inv, n, delay="pade6"):
    """``n`` identical inverters on the R = 0 grid, by the reference poles.

    Their common mode is one inverter behind ``LT + n L_g``; the differential
    modes see a stiff bus (the inverter alone)."""
    common = ref.closed_loop_poles(inv.replace(LT=inv.LT + n * L_CAL), delay)
    alone = ref.closed_loop_poles(inv, delay)
    return bool(common.real.max() < 0 and alone.real.max() < 0)


@pytest.fixture(scope="module")
def crossings():
    return {p.label: ref_crossings(p.base, p.added) for p in PROBLEMS}


def test_reference_has_two_crossings_near_the_paper(crossings):
    # the reference itself against the tables: the paper prints N < lower, N > upper
    for p in PROBLEMS:
        c = crossings[p.label]
        assert len(c) == 2, (p.label, c)
        assert abs(c[0] - p.paper_lower) < 1.5 and abs(c[1] - p.paper_upper) < 1.5, (p.label, c)


@pytest.mark.parametrize("problem", PROBLEMS, ids=lambda p: p.label)
def test_stable_ranges_match_independent_crossings_and_paper(problem, crossings):
    lo, hi = crossings[problem.label]
    r = stable_counts(problem.base, problem.added, GRID).ranges
    # stable below the lower crossing, unstable between, stable above the upper one
    assert r == ((0, int(np.ceil(lo)) - 1), (int(np.floor(hi)) + 1, 2000)), (r, lo, hi)
    # and the printed table: "N < lower" and "N > upper", within one inverter
    assert abs(r[0][1] - (problem.paper_lower - 1)) <= 1
    assert abs(r[1][0] - (problem.paper_upper + 1)) <= 1


@pytest.mark.parametrize("Td, n_below, n_above", [
    (67.5 * US, (47, 48), (613, 614)),
    (75.0 * US, (19, 20), (708, 709)),
    (82.5 * US, (9, 10), (794, 795)),
])
def test_table_ii_integer_verdicts_by_reference_poles(Td, n_below, n_above):
    """Table II: verdicts at the integers on either side of each boundary from
    the reference state-space model (Pade-6, within 1e-4 inverters of exact)."""
    inv = INV.with_delay(Td)
    assert [ref_common_mode_stable(inv, n) for n in n_below] == [True, False]
    assert [ref_common_mode_stable(inv, n) for n in n_above] == [False, True]
    r = stable_counts([], inv, GRID).ranges
    assert r == ((0, n_below[0]), (n_above[1], 2000))


def test_delay_limit_eq11_from_reference_circuit():
    """Eq. 11: the reference circuit's admittance has a pole on the axis,
    ``1 / Y_pv(j w; Td) = 0``, at Td = 85.916 us, 3304 Hz."""
    def residual(x):
        w, Td = x[0] * 2e3 * np.pi, x[1] * US
        v = 1.0 / ref_admittance(INV.with_delay(Td), np.array([1j * w]))[0]
        return [v.real, v.imag]

    (f_khz, td_us), _, ier, _ = fsolve(residual, [3.3, 86.0], full_output=True, xtol=1e-13)
    assert ier == 1
    assert td_us == pytest.approx(85.916, abs=0.001)
    assert f_khz == pytest.approx(3.3042, abs=1e-3)
    # it is the edge of stability: the reference poles (Pade-6) cross there
    below = ref.closed_loop_poles(INV.with_delay((td_us - 0.01) * US), "pade6")
    above = ref.closed_loop_poles(INV.with_delay((td_us + 0.01) * US), "pade6")
    assert below.real.max() < 0 < above.real.max()

    from criteria import delay_limit
    lim = delay_limit(INV)
    assert lim.Td == pytest.approx(td_us * US, abs=0.01 * US)
    assert lim.frequency == pytest.approx(f_khz * 1e3, abs=1.0)


def test_case_i_boundaries_from_reference_circuit():
    """Table III case I (67.5 us: 8, add 75 us), calibrated grid, Nyquist exact:
    18.068 and 699.744 from the reference circuit (paper: N3 < 18, N3 > 699)."""
    base = [(INV.with_delay(67.5 * US), 8)]
    lo, hi = ref_crossings(base, INV)
    assert lo == pytest.approx(18.068, abs=0.005) and hi == pytest.approx(699.744, abs=0.005)
    b = critical_counts(base, INV, GRID)
    assert len(b) == 2
    assert b[0] == pytest.approx(lo, abs=0.01)
    assert b[1] == pytest.approx(hi, abs=0.01)
    assert b.stable_at_start


def test_sampled_shift_of_the_upper_boundary_is_13():
    """The report: the exact sampled-data model moves the upper boundaries down
    by up to 13 inverters. Largest at Table II, 75 us: reference crossing
    708.76, sampled verdicts switch between 695 and 696 -> shift 12.76..13.76."""
    _, hi = ref_crossings([], INV)
    assert hi == pytest.approx(708.756, abs=0.005)
    assert not sampled_verdict([(INV, 695)], GRID).stable
    assert sampled_verdict([(INV, 696)], GRID).stable
    assert 12.5 < hi - 696 and hi - 695 < 14.0      # "up to 13", not 24
    # Case I shifts by about as much (699.74 -> 686.x)
    base = [(INV.with_delay(67.5 * US), 8)]
    assert not sampled_verdict(base + [(INV, 686)], GRID).stable
    assert sampled_verdict(base + [(INV, 687)], GRID).stable
