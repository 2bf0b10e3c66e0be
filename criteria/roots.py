"""A vectorized root finder for brackets of sign changes (Illinois, modified regula
falsi): the batched solver's crossing frequencies and eq. 11's candidates use it, so
neither needs ``scipy.optimize``."""

from __future__ import annotations

import numpy as np

__all__ = ["illinois"]


def illinois(g, a, b, rtol=1e-14, iters=80, ga=None, gb=None):
    """Vectorized Illinois (modified regula falsi) on brackets ``[a, b]`` of sign
    changes of ``g(idx, w)``; only unconverged brackets are evaluated (``ga``, ``gb``:
    the values at the ends when already known)."""
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    idx = np.arange(a.size)
    ga = g(idx, a) if ga is None else np.array(ga, dtype=float)
    gb = g(idx, b) if gb is None else np.array(gb, dtype=float)
    side = np.zeros(a.size, dtype=int)
    act = idx.copy()
    for _ in range(iters):
        if act.size == 0:
            break
        A, B, GA, GB = a[act], b[act], ga[act], gb[act]
        with np.errstate(divide="ignore", invalid="ignore"):
            m = (A * GB - B * GA) / (GB - GA)
        bad = ~np.isfinite(m) | (m <= np.minimum(A, B)) | (m >= np.maximum(A, B))
        m = np.where(bad, 0.5 * (A + B), m)
        gm = g(act, m)
        left = np.sign(gm) == np.sign(GA)
        sd = side[act]
        a[act] = np.where(left, m, A)
        ga[act] = np.where(left, gm, GA)
        b[act] = np.where(left, B, m)
        gb[act] = np.where(left, GB, gm)
        gb[act] = np.where(left & (sd == 1), 0.5 * gb[act], gb[act])
        ga[act] = np.where(~left & (sd == -1), 0.5 * ga[act], ga[act])
        side[act] = np.where(left, 1, -1)
        done = (np.abs(b[act] - a[act]) <= rtol * np.abs(b[act])) | (gm == 0)
        act = act[~done]
    return np.where(np.abs(ga) < np.abs(gb), a, b)
