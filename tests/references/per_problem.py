"""The per-problem Nyquist boundary search as it was before the batched solver
took over :func:`criteria.critical_counts` (issue 10), kept as an independent
reference: candidates from the zeros of ``Im q`` on a refined grid, then
full Nyquist verdicts 0.005 inverters either side of each.

Only the test suite uses it; it must not be edited to follow the library.
"""

from __future__ import annotations

import numpy as np

from criteria.results import AloneInstability, Boundaries
from criteria.alone import alone_verdict
from criteria.loci import class_features, merge_population
from criteria.nyquist import ModelLoop
from criteria.population import check_feeders, check_population
from criteria.winding import base_omega, phase_change
from impedance import Grid, norton
from impedance.norton_model import grid_impedance

TWO_PI = 2 * np.pi


def _bisect(g, a, b, iters=60):
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    ga, gb = g(a), g(b)
    side = np.zeros(a.shape, dtype=int)
    for _ in range(iters):
        with np.errstate(divide="ignore", invalid="ignore"):
            m = (a * gb - b * ga) / (gb - ga)
        bad = ~np.isfinite(m) | (m <= np.minimum(a, b)) | (m >= np.maximum(a, b))
        m = np.where(bad, 0.5 * (a + b), m)
        gm = g(m)
        left = np.sign(gm) == np.sign(ga)
        a = np.where(left, m, a)
        ga = np.where(left, gm, ga)
        b = np.where(left, b, m)
        gb = np.where(left, gb, gm)
        gb = np.where(left & (side == 1), 0.5 * gb, gb)
        ga = np.where(~left & (side == -1), 0.5 * ga, ga)
        side = np.where(left, 1, -1)
        if np.all((np.abs(b - a) <= 1e-14 * np.abs(b)) | (gm == 0)):
            break
    return np.where(np.abs(ga) < np.abs(gb), a, b)


def _q_crossings(base, added, grid, delay, n_max, feeders=None):
    invs = [inv for inv, _ in base] + [added]
    omega0 = base_omega(class_features(invs), 1e6)[1:]
    fd = feeders if feeders is not None else [Grid(L=0.0)] * len(invs)

    def bus_admittance(s):
        total = np.zeros_like(s)
        for (inv, n), f in zip(base, fd):
            Y = n * norton(inv, s, delay).Y_pv
            total = total + (Y / (1.0 + Y * grid_impedance(f, s)) if f.L or f.R else Y)
        return total

    def A(w):
        s = 1j * np.asarray(w, dtype=float)
        Zg = grid_impedance(grid, s)
        Y = norton(added, s, delay).Y_pv
        if not (fd[-1].L or fd[-1].R):
            return Zg * Y
        return Y * (grid_impedance(fd[-1], s) * (1.0 + Zg * bus_admittance(s)) + Zg)

    def one_plus_B(w):
        s = 1j * np.asarray(w, dtype=float)
        return 1.0 + grid_impedance(grid, s) * bus_admittance(s)

    def q(w):
        return -one_plus_B(w) / A(w)

    omega = phase_change(A, omega0).omega
    if base:
        omega = phase_change(one_plus_B, omega).omega
    qv = q(omega)
    im, re = qv.imag, qv.real
    idx = np.nonzero((np.sign(im[:-1]) * np.sign(im[1:]) < 0)
                     & (np.maximum(re[:-1], re[1:]) > 0)
                     & (np.minimum(re[:-1], re[1:]) <= 2 * n_max))[0]
    out = []
    if idx.size:
        w_c = _bisect(lambda w: q(w).imag, omega[idx], omega[idx + 1])
        qc = q(w_c)
        keep = (qc.real > 0) & (qc.real <= n_max) & (np.abs(qc.imag) <= 1e-6 * np.abs(qc))
        out += [(float(a), float(b / TWO_PI)) for a, b in zip(qc.real[keep], w_c[keep])]
    for i in np.nonzero(im == 0)[0]:
        if 0 < re[i] <= n_max:
            out.append((float(re[i]), float(omega[i] / TWO_PI)))
    return sorted(out)


def _alone(inv, delay, role, count=None):
    a = alone_verdict(inv, delay)
    if a.stable:
        return None
    return AloneInstability(Td=inv.Td, frequency=a.mode_frequency,
                            criterion=f"nyquist ({delay} delay)", role=role, count=count)


def _verdicts(base, added, grid, delay, counts, feeders):
    if feeders is None:
        merged = merge_population(base)
        invs = [inv for inv, _ in merged]
        if added not in invs:
            invs.append(added)
        vec = np.array([dict(merged).get(inv, 0.0) for inv in invs])
        j, fd = invs.index(added), None
    else:
        invs = [inv for inv, _ in base] + [added]
        vec = np.array([n for _, n in base] + [0.0])
        j, fd = len(invs) - 1, list(feeders)
    rows = np.repeat(vec[None, :], len(counts), axis=0)
    rows[:, j] += counts
    return ModelLoop(invs, grid, delay, fd).verdicts(rows)[-1]


def reference_critical_counts(base, added, grid, delay="exact", n_max=2000.0, feeders=None):
    """The old ``critical_counts(..., method="nyquist")``."""
    base = check_population(base, allow_empty=True, name="base")
    feeders = check_feeders(feeders, len(base) + 1)
    present = merge_population(base) if feeders is None else \
        tuple((inv, n) for inv, n in base if n > 0)
    alone = [a for a in (_alone(inv, delay, "base", n) for inv, n in present) if a is not None]
    common = dict(method="nyquist", delay=delay, n_max=float(n_max))
    if any(a.count > 1 for a in alone):
        return Boundaries(counts=(), frequencies=(), stable_at_start=False, candidates=(),
                          unstable_alone=tuple(alone), unstable_above=0.0, **common)
    added_alone = _alone(added, delay, "added")
    unstable_above = float("inf")
    if added_alone is not None:
        alone.append(added_alone)
        same = dict(present).get(added, 0.0) if feeders is None else 0.0
        unstable_above = max(0.0, 1.0 - same)
    top = min(n_max, unstable_above)
    if top <= 0:
        return Boundaries(counts=(), frequencies=(), stable_at_start=False, candidates=(),
                          unstable_alone=tuple(alone), unstable_above=unstable_above, **common)
    cands = sorted(_q_crossings(base, added, grid, delay, top, feeders))
    values = [c for c, _ in cands]
    edges = [0.0] + values + [top]
    probes = [min(1e-3, edges[1] / 2)]
    for k, c in enumerate(values):
        d = min(0.005, (c - edges[k]) / 3, (edges[k + 2] - c) / 3)
        probes += [c - d, c + d]
    stable = _verdicts(base, added, grid, delay, np.array(probes), feeders)
    keep = [k for k in range(len(cands)) if stable[1 + 2 * k] != stable[2 + 2 * k]]
    return Boundaries(counts=tuple(float(cands[k][0]) for k in keep),
                      frequencies=tuple(float(cands[k][1]) for k in keep),
                      stable_at_start=bool(stable[0]), candidates=tuple(values),
                      unstable_alone=tuple(alone), unstable_above=unstable_above, **common)
