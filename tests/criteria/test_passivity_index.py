"""The dq passivity index against closed forms (issue 14, item 10).

``nu = lambda_min((Y + Y^H) / 2) / sigma_max(Y)`` (:mod:`criteria.margins`). For a
2 x 2 matrix both have closed forms: the Hermitian part ``[[a, b], [conj b, d]]`` has
``lambda = (a + d) / 2 -+ sqrt(((a - d) / 2)^2 + |b|^2)``, and ``sigma_max^2`` is the
larger root of ``x^2 - ||Y||_F^2 x + |det Y|^2``. A grid-following inverter with a PLL
has, below its PLL bandwidth, a Hermitian part with one negative and one positive
eigenvalue (the q-axis negative conductance ``-P / (1.5 U^2)`` beside a passive d
axis), so taking the wrong eigenvalue changes the sign of the index there.
"""

import numpy as np
import pytest

from criteria.margins import margins
from impedance import Grid, Inverter
from impedance.dq_model import dq_admittance, dq_port
from impedance.powerflow import operating_point


def _index_by_hand(Y):
    a, d = Y[:, 0, 0].real, Y[:, 1, 1].real
    b = 0.5 * (Y[:, 0, 1] + np.conj(Y[:, 1, 0]))
    mid, rad = 0.5 * (a + d), np.sqrt((0.5 * (a - d)) ** 2 + np.abs(b) ** 2)
    fro2 = np.sum(np.abs(Y) ** 2, axis=(1, 2))
    det2 = np.abs(Y[:, 0, 0] * Y[:, 1, 1] - Y[:, 0, 1] * Y[:, 1, 0]) ** 2
    smax = np.sqrt(0.5 * (fro2 + np.sqrt(fro2 ** 2 - 4 * det2)))
    return (mid - rad) / smax, (mid + rad) / smax


def test_dq_passivity_index_is_the_smallest_eigenvalue_of_the_hermitian_part():
    inv = Inverter.paper().with_pll(20.0)
    grid = Grid(L=10e-6)
    op = operating_point([(inv, 10)], grid)
    f = np.geomspace(0.5, 2000.0, 60)
    m = margins([(dq_port(inv, op), 10)], grid, frequency=f)
    assert m.frame == "dq"
    cls = m.passivity[0]
    np.testing.assert_allclose(cls.frequency, f, rtol=1e-12)
    lo, hi = _index_by_hand(dq_admittance(inv, f, op))
    mixed = (lo < 0) & (hi > 0)
    assert mixed.sum() >= 20                          # eigenvalues of both signs: it matters
    np.testing.assert_allclose(cls.index, lo, rtol=1e-9, atol=1e-12)
    assert cls.minimum == pytest.approx(lo.min(), rel=1e-9)
    assert cls.minimum_frequency == f[np.argmin(lo)]
    # not passive from the lowest sample up to where lambda_min crosses zero
    assert cls.bands and cls.bands[0][0] == f[0]
    k = int(np.flatnonzero(lo >= 0)[0])
    assert f[k - 1] <= cls.bands[0][1] <= f[k]


def test_lossless_grid_index_is_zero_and_resistive_grid_positive():
    """The grid's impedance in dq, ``[[R + jwL, -w1 L], [w1 L, R + jwL]]``: Hermitian
    part ``R I``, so ``nu = R / sigma_max`` (0 for R = 0, a lossless port)."""
    inv = Inverter.paper().with_pll(20.0)
    f = np.geomspace(1.0, 1000.0, 30)
    for R in (0.0, 2e-3):
        grid = Grid(L=10e-6, R=R)
        op = operating_point([(inv, 5)], grid)
        m = margins([(dq_port(inv, op), 5)], grid, frequency=f)
        g = m.passivity[-1]
        assert g.name == "grid"
        w, w1 = 2 * np.pi * f, 2 * np.pi * 50.0
        # sigma_max of [[R + j w L, -w1 L], [w1 L, R + j w L]]: |R + j (w +- w1) L| largest
        smax = np.abs(R + 1j * (w + w1) * 10e-6)
        np.testing.assert_allclose(g.index, R / smax, rtol=1e-9, atol=1e-12)
        assert g.bands == ()
