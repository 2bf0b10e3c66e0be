"""Unit tests of the adaptive phase-change refinement (criteria/winding.py) on
functions whose answer is known in closed form, with sparse grids that give a
wrong winding number unless the refinement works as documented: a split when
the phase step exceeds pi/8 and a split when the magnitude changes by more
than a factor 2."""

import numpy as np
import pytest

from criteria.winding import nyquist_turns, phase_change


def test_phase_step_refinement_follows_a_fast_delay():
    # exp(-j w Td) has |F| = 1: only the phase test can split. Samples 1.5 pi
    # apart look like steps of +0.5 pi; the true change is -w_end Td.
    Td = 1.0
    grid = np.arange(11) * 1.5 * np.pi
    pc = phase_change(lambda w: np.exp(-1j * np.asarray(w) * Td), grid)
    assert pc.converged
    assert pc.delta == pytest.approx(-grid[-1] * Td, abs=1e-9)
    steps = np.abs(np.diff(np.unwrap(np.angle(pc.values))))
    assert steps.max() <= np.pi / 8 + 1e-12


@pytest.mark.parametrize("split", [3, 4, 8])
def test_splitting_into_more_parts_refines_in_fewer_rounds_to_the_same_change(split):
    """split > 2 splits each flagged interval into that many parts per round: the same
    net phase, the same criteria met on the refined grid, fewer calls of the function."""
    roots = np.array([-1e-4 + 10j, -1e-4 + 11j, -0.3 + 40j])
    calls = {2: 0, split: 0}

    def F(w, k):
        calls[k] += 1
        s = 1j * np.asarray(w)
        return np.exp(-1e-2 * s) * np.prod([s - r for r in roots], axis=0)
    grid = np.array([0.0, 9.95, 11.2, 20.0, 100.0])
    ref = phase_change(lambda w: F(w, 2), grid)
    pc = phase_change(lambda w: F(w, split), grid, split=split)
    assert pc.converged and ref.converged
    assert pc.delta == pytest.approx(ref.delta, abs=1e-9)
    ratio = pc.values[1:] / pc.values[:-1]
    assert np.abs(np.angle(ratio)).max() <= np.pi / 8 and np.abs(np.log(np.abs(ratio))).max() <= np.log(2)
    assert np.all(np.diff(pc.omega) > 0) and set(grid) <= set(pc.omega)
    assert calls[split] < calls[2]


def test_magnitude_refinement_sees_two_roots_between_samples():
    # (jw - p1)(jw - p2), roots just left of the axis at 10j and 11j: between
    # the samples 9.95 and 11.2 the phase turns by almost 2 pi, so it looks
    # unchanged, but |F| grows by a factor 4; each linear factor turns by
    # less than pi along the axis, so the exact change is a sum of angles.
    roots = np.array([-1e-4 + 10j, -1e-4 + 11j])
    F = lambda w: (1j * np.asarray(w) - roots[0]) * (1j * np.asarray(w) - roots[1])  # noqa: E731
    grid = np.array([0.0, 9.95, 11.2, 20.0])
    exact = sum(np.angle(20j - r) - np.angle(-r) for r in roots)
    assert exact == pytest.approx(2 * np.pi, abs=1e-3)
    pc = phase_change(F, grid)
    assert pc.converged
    assert pc.delta == pytest.approx(exact, abs=1e-9)


def _closed_loop_rhp(k, zeta, w0):
    """RHP roots of (s - 1)(s^2 + 2 zeta w0 s + w0^2) + k."""
    poly = np.polyadd(np.polymul([1.0, -1.0], [1.0, 2 * zeta * w0, w0**2]), [k])
    return int((np.roots(poly).real > 0).sum())


@pytest.mark.parametrize("k, grid", [
    (90.0, [0.0, 20.0, 1e3]),          # |1 + L| goes 0.1 -> 1: needs the magnitude split
    (150.0, [0.0, 5.0, 15.0, 1e3]),    # resonance at 10 between two samples: phase split
])
def test_sparse_grid_around_a_sharp_resonance_gives_the_right_winding(k, grid):
    # L = k / ((s - 1)(s^2 + 2 zeta w0 s + w0^2)): one RHP pole (P = 1) and a
    # lightly damped resonance at w0 = 10; Z = P - turns from the roots.
    zeta, w0 = 0.01, 10.0
    t = nyquist_turns(lambda s: k / ((s - 1) * (s**2 + 2 * zeta * w0 * s + w0**2)),
                      np.array(grid), limit=0.0)
    Z = _closed_loop_rhp(k, zeta, w0)
    assert Z in (2, 3)                 # an unstable closed loop: a wrong count shows
    assert t.converged
    assert 1 - round(float(t.turns)) == Z
    assert abs(float(t.turns) - round(float(t.turns))) < 1e-6


def test_a_locus_through_the_origin_is_not_resolved():
    # F(j w) = j (w - 5) vanishes at a sample: no winding number exists
    pc = phase_change(lambda w: 1j * (np.asarray(w) - 5.0), np.array([0.0, 5.0, 10.0]))
    assert not pc.converged


def test_closing_arc_to_the_limit_at_infinity_counts():
    # L = 2 / (s - 1): P = 1, closed loop s + 1 is stable, so turns = P - Z = 1.
    # The grid stops at w = 1 where 1 + L = -j: the last quarter turn to
    # 1 + L(inf) = 1 comes from the limit alone.
    t = nyquist_turns(lambda s: 2.0 / (s - 1.0), np.linspace(0.0, 1.0, 50), limit=0.0)
    assert float(t.turns) == pytest.approx(1.0, abs=1e-9)
