"""A class unstable alone (Td = 90 us, past eq. 11's 85.9 us) is reported as such by
every method, never as a boundary at 1 with a nan frequency nor as "stable for N >= 1".
Expected values come from the independent circuit model (tests/references/feeder.py)."""

import math

import numpy as np
import pytest

from tests.references import feeder as ref
from criteria import critical_counts, is_stable, stable_counts
from criteria.results import AloneInstability
from impedance import Grid, Inverter

GRID = Grid(L=38e-6)
METHODS = [("nyquist", "exact"), ("nyquist", "pade2"), ("poles", "pade2"), ("sampled", "exact")]


def _us(x):
    return Inverter.paper().with_delay(x * 1e-6)


def _alone_mode_hz(inv):
    p = ref.poles([(ref.params(inv), 1, 0.0, 0.0)], 1e-12)       # stiff bus
    top = p[np.argmax(p.real)]
    assert top.real > 0
    return abs(top.imag) / (2 * math.pi)


@pytest.mark.parametrize("method, delay", METHODS)
def test_added_class_unstable_alone(method, delay):
    bad = _us(90)
    r = stable_counts([], bad, GRID, method=method, delay=delay, n_max=2000)
    b = r.boundaries
    (a,) = b.unstable_alone
    assert isinstance(a, AloneInstability) and a.role == "added" and a.Td == pytest.approx(90e-6)
    assert a.criterion.startswith(method)
    assert a.frequency == pytest.approx(_alone_mode_hz(bad), rel=0.02)      # about 3.3 kHz
    assert all(math.isfinite(f) for f in b.frequencies)
    assert all(c < 1 for c in b.counts) and b.unstable_above == 1.0
    # the circuit: one such inverter on this grid is stable, two are not (differential mode)
    assert ref.stable([(ref.params(bad), 1, 0.0, 0.0)], GRID.L)
    assert not ref.stable([(ref.params(bad), 2, 0.0, 0.0)], GRID.L)
    assert r.ranges == ((0, 1),)
    text = r.describe()
    assert "unstable at every N >= 2" in text and "unstable alone" in text and "90 us" in text
    assert "nan" not in text


@pytest.mark.parametrize("method, delay", METHODS)
def test_added_class_unstable_alone_with_a_base(method, delay):
    base = [(_us(75), 5)]
    r = stable_counts(base, _us(90), GRID, method=method, delay=delay, n_max=2000)
    # the circuit: the base alone is stable, one 90-us inverter added is not
    assert ref.stable([(ref.params(_us(75)), 5, 0.0, 0.0)], GRID.L)
    assert not ref.stable([(ref.params(_us(75)), 5, 0.0, 0.0),
                           (ref.params(_us(90)), 1, 0.0, 0.0)], GRID.L)
    assert r.ranges == ((0, 0),)
    assert "unstable at every N >= 1" in r.describe()


@pytest.mark.parametrize("method, delay", METHODS)
def test_base_class_unstable_alone(method, delay):
    r = stable_counts([(_us(90), 3), (_us(67.5), 2)], _us(75), GRID, method=method, delay=delay,
                      n_max=500)
    assert r.ranges == () and len(r.boundaries) == 0 and not r.boundaries.stable_at_start
    (a,) = r.boundaries.unstable_alone
    assert a.role == "base" and a.count == 3 and a.frequency == pytest.approx(
        _alone_mode_hz(_us(90)), rel=0.02)
    assert r.describe().startswith("unstable at every N in 0..500: a base class (90 us, 3 inverters)")
    assert not ref.stable([(ref.params(_us(90)), 3, 0.0, 0.0)], GRID.L)


@pytest.mark.parametrize("method, delay", METHODS)
def test_verdicts_say_why(method, delay):
    v = is_stable([(_us(90), 3), (_us(75), 4)], GRID, method=method, delay=delay)
    assert not v.stable
    assert any("90 us" in n and "differential modes" in n and "unstable" in n for n in v.notes)
    one = is_stable([(_us(90), 1)], GRID, method=method, delay=delay)
    assert one.stable and any("no differential modes" in n for n in one.notes)


def test_methods_agree_on_the_alone_mode():
    freqs = [critical_counts([], _us(90), GRID, method=m, delay=d).unstable_alone[0].frequency
             for m, d in METHODS]
    assert max(freqs) / min(freqs) < 1.02
