"""criteria.roots.illinois: every bracket of a sign change solved at once, to its
relative tolerance, with only the unconverged ones evaluated again."""

import numpy as np

from criteria.roots import illinois


def test_each_bracket_converges_to_its_own_root():
    roots = np.array([0.3, 2.0, 1e3, 7.5e4])
    calls = []

    def g(k, x):
        calls.append(len(k))
        return np.tanh(x / roots[k] - 1.0) ** 3          # flat at the root: slow for a secant
    lo, hi = 0.1 * roots, 3.0 * roots
    lo[-1], hi[-1] = roots[-1] * (1 - 2e-15), roots[-1] * (1 + 2e-15)   # already tight
    x = illinois(g, lo, hi)
    np.testing.assert_allclose(x, roots, rtol=1e-5)     # a cubic zero: |x - r| ~ |g|^(1/3)
    assert calls[:3] == [4, 4, 4] and calls[3] == 3      # the converged bracket drops out


def test_simple_roots_to_the_tolerance():
    r = np.geomspace(1e-3, 1e6, 7)
    x = illinois(lambda k, v: np.log(v / r[k]), r / 7, r * 5)
    np.testing.assert_allclose(x, r, rtol=1e-13)
