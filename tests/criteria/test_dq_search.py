"""Issue 16 (speed): the dq count search computes each power flow and each open-loop
RHP count once, counts them only where they decide, and builds the evidence of a
verdict from the evaluations its refinement made. Each shortcut is checked here
against the plain computation it replaces."""

import numpy as np
import pytest

import criteria
import impedance as im
from criteria.dq import _SearchMemo, _alone_rhp, dq_return_ratio, dq_verdict
from criteria.loci import eig2
from impedance.dq_model import dq_port
from impedance.powerflow import operating_point


@pytest.fixture
def inv():
    return im.Inverter.paper().replace(LT=im.load_plant()["LT"])


def test_eig2_is_numpys_eig_in_closed_form():
    rng = np.random.default_rng(16)
    M = rng.normal(size=(400, 2, 2)) + 1j * rng.normal(size=(400, 2, 2))
    M[:3] = 2.5 * np.eye(2)                              # a multiple of the identity
    M[3] = [[1.0, 1e-9], [0.0, 1.0]]                     # defective
    M[4] = [[1e3, 1.0], [1.0, 1e-3]]                     # eigenvalues six decades apart
    M[5] = [[0.3, 0.7], [-0.7, 0.3]]                     # frame-symmetric: e_d +- j e_q
    lam, vec = eig2(M)
    ref = np.linalg.eig(M)[0]
    pairs = np.minimum(np.abs(lam - ref).max(axis=1), np.abs(lam - ref[:, ::-1]).max(axis=1))
    assert pairs.max() < 1e-12 * np.abs(ref).max()
    assert abs(min(abs(lam[4])) - min(abs(ref[4]))) < 1e-15       # the small one, exactly
    assert np.allclose(M @ vec, vec * lam[:, None, :], rtol=0, atol=1e-12)
    assert np.allclose(np.linalg.norm(vec, axis=-2), 1.0)
    assert np.allclose(np.abs(vec[5]) ** 2, 0.5)


def test_memo_keys_power_flows_by_population_and_rhp_counts_by_class_point(inv):
    gfm, gfl = inv.with_gfm("droop", Rv=0.01), inv.with_pll(100.0)
    grid = im.Grid(L=20e-6)
    memo = _SearchMemo(grid, "exact", 156.0, 50.0)
    a, b = [(gfm, 1.0), (gfl, 2.0)], [(gfm, 1.0), (gfl, 7.0)]
    pa, pb = memo.point(a, None), memo.point(b, None)
    assert memo.point(list(a), None) is pa                # asked again: not solved again
    assert pa == operating_point(a, grid) and pb == operating_point(b, grid) and pa != pb
    # this unit's open-loop poles depend on its point: two RHP poles at one, none at another
    for op in (pa, pb):
        assert memo.rhp(gfm, op, 0) == _alone_rhp(gfm, op, 0, "exact")
    assert {memo.rhp(gfm, pa, 0), memo.rhp(gfm, pb, 0)} == {0, 2}
    # one point, two classes: each its own count (the key holds the class)
    other = inv.with_gfm("droop")
    op = operating_point([(other, 1.0), (gfl, 2.0)], grid)
    assert memo.rhp(other, op, 0) == 0
    assert memo.rhp(gfm, op, 0) == _alone_rhp(gfm, op, 0, "exact") == 2


def test_evidence_from_the_refinement_equals_a_fresh_evaluation(inv):
    gfm, gfl = inv.with_gfm("droop"), inv.with_pll(100.0)
    grid = im.Grid(L=20e-6)
    for pop in ([(gfm, 2), (gfl, 2)], [(gfm, 2), (gfl, 6)]):       # stable, unstable
        v = dq_verdict(pop, grid)
        op = v.operating_point
        ports = [dq_port(c, op, "exact", k) for k, (c, _) in enumerate(pop)]
        w = 2 * np.pi * v.frequency
        L = dq_return_ratio(ports, np.array([n for _, n in pop], float), grid, 1j * w)
        assert np.allclose(np.linalg.det(np.eye(2) + L), v.det, rtol=1e-12, atol=0)
        lam, vec = np.linalg.eig(L)
        dist = np.abs(1 + lam)
        assert v.closest_approach == pytest.approx(dist.min(), rel=1e-9)
        if v.stable:
            i, k = np.unravel_index(np.argmin(dist), dist.shape)
            share_q = abs(vec[i][1, k]) ** 2
            assert v.critical_frequency == w[i] / (2 * np.pi)
            assert v.channel == ("q" if share_q > 0.8 else "d" if share_q < 0.2 else "symmetric")


def _implied(b, n):
    """The verdict at the whole count ``n`` that the Boundaries ``b`` state."""
    if n > min(b.feasible_up_to, b.unstable_above):
        return False
    return b.stable_at_start ^ (sum(c < n for c in b.counts) % 2 == 1)


@pytest.mark.parametrize("control, base_gfl", [("droop", False), ("droop", True),
                                               ("vsm", False)])
def test_counts_equal_dq_verdicts_where_the_open_loop_count_moves_with_the_count(
        inv, control, base_gfl):
    # a unit with little virtual resistance: two open-loop RHP poles at some of its
    # operating points, none at others, and counts whose locus turns clockwise (unstable
    # whatever P): every shortcut of the search is taken, and each whole count's verdict
    # must still be dq_verdict's
    gfm, gfl = inv.with_gfm(control, Rv=0.01), inv.with_pll(100.0)
    grid = im.Grid(L=20e-6)
    base, added = ([(gfl, 5)], gfm) if base_gfl else ([(gfm, 1)], gfl)
    b = criteria.critical_counts(base, added, grid, n_max=12)
    seen = set()
    for n in range(1, int(min(12, b.feasible_up_to)) + 1):
        v = dq_verdict([(c, k) for c, k in base + [(added, n)]], grid)
        assert v.stable == _implied(b, n), (n, v.open_loop_rhp_poles, v.encirclements)
        seen.add((v.open_loop_rhp_poles, v.encirclements))
    assert any(e > 0 for _, e in seen)                  # clockwise: P not needed there
    if control == "droop":
        assert {p for p, _ in seen} == {0, 2}           # P moves with the count
