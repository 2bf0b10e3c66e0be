"""One batched boundary solver: critical counts of many problems at once.

A problem is a base population, an added class, a grid, optional per-class
feeders and ``n_max``. With ``N`` added inverters the characteristic is
(eq. 15; matrix determinant lemma for the generalized loop with feeders)

    F(s, N) = (1 + L_B(s)) + N A(s),   A = Y_a (Z_g + (1 + L_B) Z_f,a),
    L_B = Z_g sum_k n_k Y_k / (1 + n_k Y_k Z_f,k),

so a pole sits on the axis at ``j w`` when ``q(w) = -(1 + L_B) / A`` is real in
``(0, n_max]``. For ``Z_f = 0`` this is the scalar ``q`` of
:mod:`criteria.boundaries`. Batched: every distinct class's ``Y_pv`` is
evaluated once on one frequency grid, refined wherever any class or base loop
turns fast (:func:`criteria.winding.phase_change`); ``q`` is a (problem x
frequency) array; all sign changes of ``Im q`` are polished together by one
vectorized Illinois pass. Instead of verdicts on either side of each
candidate, stability follows from the number of closed-loop RHP poles at the
start (one winding of the base loop's determinant per distinct base loop) and
the crossing direction: ``ds/dN = -A / (dF/ds)`` (implicit function theorem),
so ``Re(ds/dN) = Im(A / (dF/dw))`` on the axis and a pair enters the right
half plane when it is positive.

Classes unstable alone (:class:`criteria.boundaries.AloneInstability`), as
:func:`criteria.critical_counts` treats them: a base class of count above one
makes every count unstable (no search); an added class makes every count above
one unstable (its differential modes see a stiff bus), so the search runs on
``(0, 1]`` only (one inverter sees ``L2 + Lg`` and may be stable on a soft
grid). The open-loop RHP poles of the classes present (``Y_pv``'s, counted by
:func:`criteria.nyquist.alone_verdict`) are added to the closed-loop count at the start.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from impedance import Grid, Inverter
from impedance.delay import check_delay_model
from impedance.norton_model import NORTON_FIELDS, norton_arrays

from .axisjudge import AxisJudge
from .roots import illinois
from .bandlimited import shared_loop
from .generalized import generalized_nyquist
from .nyquist import nyquist_verdict
from .alone import alone_verdict, nyquist_alone, unstable_alone
from .loci import class_features, class_port, mask_runs, mm2, pencil2, track2, weighted
from .results import AloneInstability, Boundaries
from .population import N_MAX_DEFAULT, check_count, check_grid, check_population
from .winding import base_omega, phase_change
from impedance.errors import PVHostingError
from impedance.ports import band_of, delay_of, label_of

__all__ = ["BoundaryProblem", "BatchBoundaries", "solve_boundaries", "is_model_problem", "END_RTOL",
           "END_ATOL"]

TWO_PI = 2 * np.pi
F_TOP = 1e6          # top of the shared grid [Hz]; the loci are settled there
_NO_FEEDER = Grid(L=0.0)

def _alone_records(p: BoundaryProblem, delay: str):
    """``(records, unstable_above, open-loop RHP poles at N = 0+)`` of problem ``p``:
    the records and ``unstable_above`` as :func:`criteria.critical_counts` has them
    (:func:`criteria.alone.unstable_alone`), and the RHP poles of the classes
    present (the added class's too, unless it joins an identical base class or the
    base already makes every count unstable)."""
    recs, above, present = unstable_alone(nyquist_alone, p.base, p.added, delay, {}, p.feeders)
    P0 = sum(alone_verdict(inv, delay).rhp_zeros for inv, _ in present)
    fatal = any(r.role == "base" and r.count > 1 for r in recs)
    same = 0.0 if p.feeders is not None else dict(present).get(p.added, 0.0)
    if not fatal and not (same > 0):                  # the added class is a new class
        P0 += alone_verdict(p.added, delay).rhp_zeros
    return recs, above, P0


@dataclass(frozen=True)
class BoundaryProblem:
    """One boundary search: ``added`` inverters from 0 to ``n_max`` on top of ``base``.

    Attributes
    ----------
    base : tuple of (Inverter, float)
    added : Inverter
    grid : Grid
    feeders : tuple of Grid or None, optional
        One per base class then the added class.
    n_max : float
    """
    base: tuple
    added: Inverter
    grid: Grid
    feeders: tuple | None = None
    n_max: float = N_MAX_DEFAULT


def is_model_problem(base, added, grid) -> bool:
    """Model inverters on a Grid: the winding path. Anything else (a Scan, a Network,
    a dq port) goes to the band-limited path (:func:`_solve_band`)."""
    return isinstance(added, Inverter) and isinstance(grid, Grid) and \
        all(isinstance(c, Inverter) for c, _ in base)


def _problem(item) -> BoundaryProblem:
    p = item if isinstance(item, BoundaryProblem) else BoundaryProblem(*item)
    if is_model_problem(tuple(p.base), p.added, p.grid):
        base = check_population(p.base, allow_empty=True, name="base")
    else:                                             # ports: scans, networks, dq models
        base = check_population(tuple(p.base), allow_empty=True, name="base", ports=True)
        class_port(p.added, name="added")
        check_grid(p.grid, ports=True)
    n_max = check_count("n_max", p.n_max)
    if n_max <= 0:
        raise PVHostingError(f"n_max must be positive, got {p.n_max!r}")
    fd = p.feeders
    if fd is not None:
        fd = tuple(fd)
        if len(fd) != len(base) + 1:
            raise PVHostingError(f"feeders must give one Grid or None per base class and the added "
                             f"class ({len(base) + 1}), got {len(fd)}")
        for i, f in enumerate(fd):
            if f is not None and not isinstance(f, Grid):
                raise PVHostingError(f"feeders[{i}] must be a Grid or None, got {type(f).__name__}")
        fd = tuple(Grid(L=0.0) if f is None else f for f in fd)
    return BoundaryProblem(base=base, added=p.added, grid=p.grid, feeders=fd, n_max=n_max)


@dataclass(frozen=True)
class BatchBoundaries:
    """Result of :func:`solve_boundaries`; arrays are (problem, boundary), NaN padded.

    Attributes
    ----------
    counts : ndarray
        Critical counts of the added class, sorted per problem.
    frequencies : ndarray
        Crossing frequency of each [Hz].
    stable_at_start : ndarray of bool
        Verdict just above zero added inverters.
    candidates : ndarray
        Every count where a pole pair reaches the axis.
    directions : ndarray
        Per candidate: +1 a pair enters the right half plane as N grows, -1 it
        leaves, 0 it touches (NaN padding).
    unstable_alone : tuple of tuple of AloneInstability
        Per problem, the classes present that are unstable alone.
    unstable_above : ndarray
        Per problem, the count above which it is unstable whatever the
        aggregated loop does (``inf``, ``1 - same`` for an added class unstable
        alone, 0 for a base class of count above one unstable alone).
    margin_count : ndarray or None
        Smallest count > 0 at which ``min_w |1 + L(jw)|`` drops below the
        margin (``inf`` if never up to ``n_max``), when a margin was asked for.
    notes : tuple of str
        Per problem, why a fallback to verdicts was needed ("" normally).
    undecided, undecided_reasons, within_band, assumes_P0 : tuple
        Per problem (band-limited problems; empty for models): the count
        intervals where the data do not decide, why, whether a verdict holds
        within the band only, and whether an unknown RHP pole count was taken
        as 0 (see :class:`criteria.boundaries.Boundaries`).
    """
    counts: np.ndarray
    frequencies: np.ndarray
    stable_at_start: np.ndarray
    candidates: np.ndarray
    directions: np.ndarray
    unstable_alone: tuple
    n_max: np.ndarray
    delay: str
    method: str = "nyquist"
    margin_count: np.ndarray | None = None
    notes: tuple = ()
    frequency_points: int = field(default=0)
    unstable_above: np.ndarray | None = None
    bands: tuple = ()
    assumptions: tuple = ()
    undecided: tuple = ()
    undecided_reasons: tuple = ()
    within_band: tuple = ()
    assumes_P0: tuple = ()
    frames: tuple = ()

    def __len__(self):
        return self.counts.shape[0]

    def boundaries(self, i: int):
        """Problem ``i`` as a :class:`criteria.boundaries.Boundaries`."""
        c, f = self.counts[i], self.frequencies[i]
        ok = ~np.isnan(c)
        kw = dict(counts=tuple(float(x) for x in c[ok]), frequencies=tuple(float(x) for x in f[ok]),
                  stable_at_start=bool(self.stable_at_start[i]),
                  candidates=tuple(float(x) for x in self.candidates[i] if not np.isnan(x)),
                  method=self.method, delay=self.delay, n_max=float(self.n_max[i]),
                  note=self.notes[i] if self.notes else "",
                  unstable_alone=self.unstable_alone[i])
        if self.unstable_above is not None:
            kw["unstable_above"] = float(self.unstable_above[i])
        if self.bands and self.bands[i] is not None:
            kw["band"], kw["assumptions"] = self.bands[i], self.assumptions[i]
        if self.undecided:
            kw["undecided"] = tuple(self.undecided[i])
            kw["undecided_reasons"] = tuple(self.undecided_reasons[i])
            kw["within_band"] = bool(self.within_band[i])
            kw["assumes_P0"] = bool(self.assumes_P0[i])
        if self.frames and self.frames[i]:
            kw["frame"] = self.frames[i]
        return Boundaries(**kw)


class _Index:
    """Distinct hashable objects -> consecutive integers."""

    def __init__(self):
        self.items, self._pos, self._ids, self._alive = [], {}, {}, []

    def __call__(self, obj) -> int:
        i = self._ids.get(id(obj))                    # the same object again: no hashing
        if i is None:
            if obj not in self._pos:
                self._pos[obj] = len(self.items)
                self.items.append(obj)
            i = self._ids[id(obj)] = self._pos[obj]
            self._alive.append(obj)                   # keeps id(obj) from being reused
        return i


class _Model:
    """Class, grid and base-loop tables; evaluates ``Y``, ``Z`` and ``1 + L_B`` anywhere."""

    def __init__(self, classes, grids, loops, delay):
        self.delay = delay
        self.par = {f: np.array([getattr(c, f) for c in classes], dtype=float) for f in NORTON_FIELDS}
        self.R = np.array([g.R for g in grids])
        self.L = np.array([g.L for g in grids])
        K = max([len(b) for b, _ in loops] + [1])
        self.b_cls = np.zeros((len(loops), K), dtype=int)
        self.b_n = np.zeros((len(loops), K))
        self.b_fd = np.zeros((len(loops), K), dtype=int)
        self.b_grid = np.array([g for _, g in loops], dtype=int)
        for i, (b, _) in enumerate(loops):
            for k, (c, n, f) in enumerate(b):
                self.b_cls[i, k], self.b_n[i, k], self.b_fd[i, k] = c, n, f

    def Y(self, cls, s):
        """``Y_pv`` of classes ``cls`` (int array) at ``s`` (broadcastable) [S]."""
        p = SimpleNamespace(**{f: v[cls] for f, v in self.par.items()})
        return norton_arrays(p, np.asarray(s, dtype=complex), self.delay).Y_pv

    def Z(self, g, s):
        return self.R[g] + s * self.L[g]

    def base(self, loop, s, Y=None):
        """``(1 + L_B, det)`` of base loops ``loop`` at ``s``; ``Y`` the class table on ``s``."""
        cls, n, fd = self.b_cls[loop], self.b_n[loop], self.b_fd[loop]
        if Y is None and not n.any():                 # no base inverters: 1 + L_B = 1
            one = np.ones(np.broadcast_shapes(np.shape(loop), np.shape(s)), dtype=complex)
            return one, one.copy()
        if Y is None:
            Yk = self.Y(cls, s[..., None])
            Zf = self.Z(fd, s[..., None])
            D = 1 + n * Yk * Zf
            F = 1 + self.Z(self.b_grid[loop], s) * np.sum(n * Yk / D, axis=-1)
        else:                                         # loop rows (B,) on the whole grid s (W,)
            Yk = Y[cls]                               # (B, K, W)
            D = 1 + n[..., None] * Yk * self.Z(fd[..., None], s)
            F = 1 + self.Z(self.b_grid[loop][:, None], s) * np.sum(n[..., None] * Yk / D, axis=1)
        return F, F * np.prod(D, axis=-1 if Y is None else 1)


def _fallback_verdict(p: BoundaryProblem, count: float, delay: str) -> bool:
    """Full Nyquist verdict of ``p`` at ``count`` added (only when the fast path disagrees)."""
    pop = list(p.base) + [(p.added, count)]
    if p.feeders is not None and any(f.L or f.R for f in p.feeders):
        return generalized_nyquist(pop, p.grid, feeders=p.feeders, delay=delay).stable
    return nyquist_verdict(pop, p.grid, delay=delay).stable


def solve_boundaries(problems, delay: str = "exact", method: str = "nyquist", margin=None,
                     chunk_elements: int = 500_000) -> BatchBoundaries:
    """Critical counts of many boundary problems in one vectorized pass.

    Parameters
    ----------
    problems : sequence of BoundaryProblem or tuples
        ``(base, added, grid[, feeders[, n_max]])`` each.
    delay : str, default "exact"
        ``"exact"`` or ``"padeK"``.
    method : {"nyquist"}
        Only the Nyquist characteristic is batched.
    margin : float, optional
        Modulus margin [-]: also return, per problem, the smallest count at
        which ``min_w |1 + L(jw)|`` falls below it (one port; no feeders).
    chunk_elements : int
        Largest (problem x frequency) block held in memory at once.

    Returns
    -------
    BatchBoundaries
    """
    if method != "nyquist":
        raise PVHostingError(f"hosting maps use method='nyquist' (the batched solver is Nyquist "
                         f"only); got method={method!r}")
    check_delay_model(delay)
    probs = [_problem(x) for x in problems]
    if margin is not None:
        margin = float(margin)
        if not np.isfinite(margin) or margin <= 0:
            raise PVHostingError(f"margin must be a positive modulus margin [-], got {margin!r}")
        if any(p.feeders is not None and any(f.L or f.R for f in p.feeders) for p in probs):
            raise PVHostingError("margin= is defined for one port (no feeders)")
    model = [i for i, p in enumerate(probs) if is_model_problem(p.base, p.added, p.grid)]
    if len(model) == len(probs):
        return _solve_models(probs, delay, margin, chunk_elements)
    if margin is not None:
        raise PVHostingError("margin= here is for model problems; for scans use "
                         "criteria.stable_counts(..., margin=...)")
    band = [i for i in range(len(probs)) if i not in set(model)]
    parts = [(band, _solve_band([probs[i] for i in band], delay))]
    if model:
        parts.append((model, _solve_models([probs[i] for i in model], delay, None, chunk_elements)))
    return _merge(len(probs), parts, delay)


def _solve_models(probs, delay, margin, chunk_elements) -> BatchBoundaries:
    """The winding path: model inverters on Grids (module docstring)."""
    P = len(probs)
    alone, above, P_open = [], np.full(P, np.inf), np.zeros(P, dtype=int)
    for i, p in enumerate(probs):
        recs, above[i], P_open[i] = _alone_records(p, delay)
        alone.append(recs)
    n_max = np.array([p.n_max for p in probs])
    top = np.minimum(n_max, above)                    # the search range (0, top]
    act = np.array([i for i in range(P) if top[i] > 0], dtype=int)
    cls_ix, grid_ix, loop_ix = _Index(), _Index(), _Index()
    zero = grid_ix(_NO_FEEDER)
    a_p, g_p, fa_p, b_p = (np.zeros(act.size, dtype=int) for _ in range(4))
    for j, i in enumerate(act):
        p = probs[i]
        fd = p.feeders or (_NO_FEEDER,) * (len(p.base) + 1)
        g_p[j] = grid_ix(p.grid)
        a_p[j], fa_p[j] = cls_ix(p.added), grid_ix(fd[-1])
        key = tuple((cls_ix(inv), n, grid_ix(f)) for (inv, n), f in zip(p.base, fd) if n > 0)
        b_p[j] = loop_ix((key, g_p[j]))
    feeders = bool(np.any(fa_p != zero)) or any(f != zero for k, _ in loop_ix.items for *_, f in k)
    model = _Model(cls_ix.items, grid_ix.items, loop_ix.items, delay)
    cand = [[] for _ in range(P)]                     # (count, frequency [Hz], direction)
    margin_count = np.full(P, np.inf) if margin is not None else None
    Z0 = np.zeros(P, dtype=int)
    notes = [""] * P
    W = 0
    if act.size:
        C, NB = len(cls_ix.items), len(loop_ix.items)
        loops = np.arange(NB)

        def rows(w):
            s = 1j * np.asarray(w, dtype=float)
            Y = model.Y(np.arange(C)[:, None], s[None, :])
            F, D = model.base(loops, s, Y)
            return np.concatenate([Y, F, D])

        pc = phase_change(rows, base_omega(class_features(cls_ix.items), F_TOP, merge=True))
        omega, W = pc.omega, pc.omega.size
        s = 1j * omega
        Y, FB, DB = pc.values[:C], pc.values[C:C + NB], pc.values[C + NB:]
        # closed-loop RHP poles of each base plant: P - turns of det(I + L_B), P = 0
        h = 1.0 / (model.par["L2"] + model.par["LT"])
        Lf = model.L[model.b_fd] * model.b_n * h[model.b_cls]
        D_inf = 1 + Lf
        det_inf = (1 + model.L[model.b_grid] * np.sum(model.b_n * h[model.b_cls] / D_inf, axis=1)
                   ) * np.prod(D_inf, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            turns = (np.sum(np.angle(DB[:, 1:] / DB[:, :-1]), axis=1)
                     + np.angle(det_inf / DB[:, -1])) / np.pi
        z_loop = -np.rint(turns).astype(int)
        for k in np.nonzero((np.abs(turns + z_loop) > 0.1) | (not pc.converged))[0]:
            for j in np.nonzero(b_p == k)[0]:
                notes[act[j]] = "base loop winding not clean"
        Z0[act] = z_loop[b_p] + P_open[act]
        br_p, br_i, br_ga, br_gb = [], [], [], []
        G = len(grid_ix.items)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_Z = 1.0 / model.Z(np.arange(G)[:, None], s[None, :])      # (G, W)
            minus_inv_Y = -1.0 / Y                                          # (C, W)
        plain_base = all(not k for k, _ in loop_ix.items)
        step = max(1, int(chunk_elements // W))
        for lo in range(0, act.size, step):
            j = np.arange(lo, min(lo + step, act.size))
            F0 = FB[b_p[j]]
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                if feeders:
                    A = Y[a_p[j]] * (model.Z(g_p[j][:, None], s[None, :])
                                     + F0 * model.Z(fa_p[j][:, None], s[None, :]))
                    q = -F0 / A
                else:                                 # q = -(1 + L_B) / (Z_g Y_a)
                    q = minus_inv_Y[a_p[j]]
                    q *= inv_Z[g_p[j]]
                    if not plain_base:
                        q *= F0
            q[:, 0] = np.nan                              # q is undefined at w = 0 when R = 0
            im = q.imag
            sb = np.signbit(im)
            r, c = np.nonzero(sb[:, 1:] != sb[:, :-1])
            qa, qb = q[r, c], q[r, c + 1]
            nm = top[act[j[r]]]
            ok = (np.fmax(qa.real, qb.real) > 0) & (np.fmin(qa.real, qb.real) <= 2 * nm) \
                & np.isfinite(qa) & np.isfinite(qb)
            br_p.append(j[r[ok]])
            br_i.append(c[ok])
            br_ga.append(qa.imag[ok])
            br_gb.append(qb.imag[ok])
            if margin is not None:
                if not feeders:
                    with np.errstate(divide="ignore", invalid="ignore"):
                        A = -F0 / q
                margin_count[act[j]] = _margin_count(F0, np.nan_to_num(A), margin)
        br_p, br_i = np.concatenate(br_p), np.concatenate(br_i)
        br_ga, br_gb = np.concatenate(br_ga), np.concatenate(br_gb)

        def q_at(jj, w):
            s = 1j * w
            F0, _ = model.base(b_p[jj], s)
            A = model.Y(a_p[jj], s) * (model.Z(g_p[jj], s) + F0 * model.Z(fa_p[jj], s))
            return -F0 / A, F0, A

        if br_p.size:
            wc = illinois(lambda k, w: q_at(br_p[k], w)[0].imag, omega[br_i], omega[br_i + 1],
                           ga=br_ga, gb=br_gb)        # the ends' values from the grid above
            jj = br_p
            qc, _, A = q_at(jj, wc)
            keep = ((qc.real > 0) & (qc.real <= top[act[jj]])
                    & (np.abs(qc.imag) <= 1e-6 * np.abs(qc)))
            jj, wc, cnt, A = jj[keep], wc[keep], qc.real[keep], A[keep]
            # crossing direction: Re(ds/dN) = Im(A / dF/dw), F = (1 + L_B) + N A
            hw = 1e-6 * wc
            _, F0pm, Apm = q_at(np.concatenate([jj, jj]), np.concatenate([wc + hw, wc - hw]))
            F0p, F0m = F0pm[:jj.size], F0pm[jj.size:]
            Ap, Am = Apm[:jj.size], Apm[jj.size:]
            ratio = A / ((F0p + cnt * Ap - F0m - cnt * Am) / (2 * hw))
            d = np.where(np.abs(ratio.imag) <= 1e-9 * np.abs(ratio), 0, np.sign(ratio.imag))
            for k in range(jj.size):
                cand[act[jj[k]]].append((float(cnt[k]), float(wc[k] / TWO_PI), int(d[k])))
    return _assemble(probs, cand, Z0, alone, notes, n_max, top, above, delay, margin_count, W)


def _margin_count(F0, A, margin):
    """Smallest count ``N > 0`` with ``|F0 + N A| < margin`` at some sampled ``w``.

    For each frequency the bad counts form the interval between the roots of
    ``|A|^2 N^2 + 2 Re(F0 conj A) N + |F0|^2 - margin^2 = 0``.
    """
    a2 = np.abs(A) ** 2
    b = (F0 * np.conj(A)).real
    c = np.abs(F0) ** 2 - margin ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = b * b - a2 * c
        ok = (disc >= 0) & (a2 > 0) & np.isfinite(disc)
        root = np.sqrt(np.where(ok, disc, 0.0))
        hi = (-b + root) / a2
        lo = np.maximum((-b - root) / a2, 0.0)
    lo = np.where(ok & (hi > 0), lo, np.inf)
    return np.min(lo, axis=1)


def _assemble(probs, cand, Z0, alone, notes, n_max, top, above, delay, margin_count, W):
    P = len(probs)
    out_c, out_f, stable0 = [], [], np.zeros(P, dtype=bool)
    for i in range(P):
        if top[i] <= 0:
            out_c.append([]), out_f.append([])
            continue
        cs = sorted(cand[i])
        z, state = Z0[i], Z0[i] == 0
        stable0[i] = state
        bc, bf, k = [], [], 0
        consistent = z >= 0
        while k < len(cs):                            # a group of (nearly) equal counts
            g = k
            while g + 1 < len(cs) and cs[g + 1][0] - cs[k][0] <= 1e-9 * max(cs[k][0], 1.0):
                g += 1
            z += 2 * sum(c[2] for c in cs[k:g + 1])
            consistent &= z >= 0
            if (z == 0) != state:
                bc.append(cs[k][0]), bf.append(cs[k][1])
                state = z == 0
            k = g + 1
        if not consistent or notes[i]:
            notes[i] = notes[i] or "crossing directions inconsistent with the winding at the start"
            bc, bf, stable0[i] = _by_verdicts(probs[i], cs, delay, top[i])
        out_c.append(bc), out_f.append(bf)
    B = max([len(c) for c in out_c] + [0])
    Cn = max([len(c) for c in cand] + [0])
    counts, freqs = np.full((P, B), np.nan), np.full((P, B), np.nan)
    cands, dirs = np.full((P, Cn), np.nan), np.full((P, Cn), np.nan)
    for i in range(P):
        counts[i, :len(out_c[i])], freqs[i, :len(out_f[i])] = out_c[i], out_f[i]
        cs = sorted(cand[i])
        if cs and top[i] > 0:
            cands[i, :len(cs)] = [c[0] for c in cs]
            dirs[i, :len(cs)] = [c[2] for c in cs]
    return BatchBoundaries(counts=counts, frequencies=freqs, stable_at_start=stable0,
                           candidates=cands, directions=dirs, unstable_alone=tuple(alone),
                           n_max=n_max, delay=delay, margin_count=margin_count,
                           notes=tuple(notes), frequency_points=W, unstable_above=above)


def _by_verdicts(p, cs, delay, top):
    """The per-problem way: verdicts 0.005 (or less) either side of each candidate."""
    values = [c for c, _, _ in cs]
    edges = [0.0] + values + [top]
    probes = [min(1e-3, edges[1] / 2)]
    for k, c in enumerate(values):
        d = min(0.005, (c - edges[k]) / 3, (edges[k + 2] - c) / 3)
        probes += [c - d, c + d]
    st = [_fallback_verdict(p, x, delay) for x in probes]
    keep = [k for k in range(len(cs)) if st[1 + 2 * k] != st[2 + 2 * k]]
    return [cs[k][0] for k in keep], [cs[k][1] for k in keep], bool(st[0])


# -- band-limited problems: scans, networks, dq ports ------------------------
#
# When a class or the grid is a port known only on a band (a Scan), the same
# characteristic F = (I + L_B) + N A is solved on the band's samples: a pole
# pair is on the axis where an eigenvalue q of -A^-1 (I + L_B) is real (q =
# -(1 + L_B) / A for one port), the zeros of Im q between samples are polished
# by the ports' own responses (a Scan's stated log-magnitude / unwrapped-phase
# interpolation), and the side of each candidate is judged by the band-limited
# crossing count (criteria.bandlimited.BandLoop) just below and above it, not
# by a winding (the data do not close the contour).



def _same_class(a, b) -> bool:
    return a is b or (isinstance(a, Inverter) and isinstance(b, Inverter) and a == b)


def _band_classes(p: BoundaryProblem):
    """``(classes, base counts, index of the added class, feeders or None)``: without
    feeders identical classes merge (the added class joins an identical base class);
    with feeders each entry keeps its own feeder and the added class comes last."""
    classes, counts, fd = [], [], []
    for k, (c, n) in enumerate(p.base):
        if p.feeders is None:
            if n <= 0:
                continue
            j = next((i for i, x in enumerate(classes) if _same_class(x, c)), None)
            if j is not None:
                counts[j] += n
                continue
        else:
            fd.append(p.feeders[k])
        classes.append(c)
        counts.append(n)
    j = None if p.feeders is not None else next(
        (i for i, x in enumerate(classes) if _same_class(x, p.added)), None)
    if j is None:
        classes.append(p.added)
        counts.append(0.0)
        j = len(classes) - 1
        if p.feeders is not None:
            fd.append(p.feeders[-1])
    return classes, np.array(counts, dtype=float), j, (fd if p.feeders is not None else None)


def _port_alone(c, delay, role, count=None):
    """An :class:`AloneInstability` for a class unstable alone: a model by its own
    Nyquist count, a scan only when its ``open_loop_rhp_poles`` says so."""
    if isinstance(c, Inverter):
        return nyquist_alone(c, delay, {}, role, count)
    P = c.open_loop_rhp_poles
    if not P:
        return None
    band = band_of(c)
    label = label_of(c) or (f"{c.frame}, {band[0]:.6g}..{band[1]:.6g} Hz" if band else None)
    return AloneInstability(Td=delay_of(c), frequency=float("nan"),
                            criterion=f"{type(c).__name__} with open_loop_rhp_poles = {P} (given)",
                            role=role, count=count, label=label)


def band_frequency(classes, grid, delay):
    """None when a port has a band (the scans' samples are used); otherwise the
    model grid of :func:`criteria.margins.margins` (resonances, 1e-2 Hz .. 100 kHz)."""
    ports = [class_port(c) for c in classes] + [check_grid(grid, ports=True)]
    if any(band_of(pt) is not None for pt in ports):
        return None
    feats = [ft for pt in ports for ft in pt.features()]
    return base_omega(feats, 1e5)[1:] / TWO_PI


def _band_q(Y, Zg, Zf, counts, j):
    """Candidate counts ``q`` (S, m) of the characteristic ``(I + L_B) + N A``.

    ``Y`` (K, S, m, m) class admittances, ``Zg`` (S, m, m), ``Zf`` (K, S, m, m)
    feeders or None, ``counts`` (K,) base counts, ``j`` the added class."""
    m = Zg.shape[-1]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if m == 1:
            y, zg = Y[..., 0, 0], Zg[..., 0, 0]
            if Zf is None:
                F0 = 1 + zg * weighted(counts[None], y)[0]
                A = zg * y[j]
            else:
                zf = Zf[..., 0, 0]
                SB = np.sum(counts[:, None] * y / (1 + counts[:, None] * y * zf), axis=0)
                F0 = 1 + zg * SB
                A = y[j] * (zg + F0 * zf[j])
            return (-F0 / A)[:, None]
        if Zf is not None:
            raise PVHostingError("critical counts of dq ports with class feeders are not "
                             "implemented; give the feeders in the siso frame")
        M = np.eye(2) + mm2(Zg, weighted(counts[None], Y)[0])
        return pencil2(M, mm2(Zg, Y[j]))


def _loop_responses(loop, w):
    """The loop's port responses at angular frequencies ``w`` [rad/s] inside the band."""
    s = 1j * np.asarray(w, dtype=float)
    m = 1 if loop.frame == "siso" else 2
    shape = (s.size, m, m)
    Y = np.stack([np.asarray(pt.response(s)).reshape(shape) for pt in loop.ports])
    Zg = np.asarray(loop.grid_port.response(s)).reshape(shape)
    Zf = None if loop.Zf is None or loop.feeder_ports is None else np.stack(
        [np.asarray(pt.response(s)).reshape(shape) for pt in loop.feeder_ports])
    if loop.Zf is not None and loop.feeder_ports is None:
        Zf = np.zeros_like(Y)
    return Y, Zg, Zf


def _band_candidates(loop, b_counts, j, top):
    """``(count, frequency [Hz])`` where ``q`` is real in ``(0, top]``, on the
    loop's points and polished by the ports' stated responses."""
    f = loop.frequency
    q = _band_q(loop.Y, loop.Zg, loop.Zf, b_counts, j)            # (S, m)
    if q.shape[1] == 2:
        q = track2(q)
    qa, qb = q[:-1], q[1:]
    ok = ((np.signbit(qa.imag) != np.signbit(qb.imag)) & ~loop.gap[:, None]
          & (np.fmax(qa.real, qb.real) > 0) & (np.fmin(qa.real, qb.real) <= 2 * top)
          & np.isfinite(qa) & np.isfinite(qb))
    iv, br = np.nonzero(ok)
    if not iv.size:
        return []
    wa, wb = TWO_PI * f[iv], TWO_PI * f[iv + 1]
    va, vb = qa[iv, br], qb[iv, br]

    def q_at(k, w):
        Y, Zg, Zf = _loop_responses(loop, w)
        qq = _band_q(Y, Zg, Zf, b_counts, j)
        if qq.shape[1] == 1:
            return qq[:, 0]
        t = np.log(w / wa[k]) / np.log(wb[k] / wa[k])
        guess = va[k] + t * (vb[k] - va[k])                  # the branch nearest the chord
        pick = np.argmin(np.abs(qq - guess[:, None]), axis=1)
        return qq[np.arange(w.size), pick]

    # the ends' values are the loop's own (the same stated responses at its points)
    wc = illinois(lambda k, w: q_at(k, w).imag, wa, wb, ga=va.imag, gb=vb.imag)
    qc = q_at(np.arange(wc.size), wc)
    keep = (qc.real > 0) & (qc.real <= top) & (np.abs(qc.imag) <= 1e-6 * np.abs(qc))
    kk = np.flatnonzero(keep)
    cands = sorted(zip(qc.real[kk].tolist(), (wc[kk] / TWO_PI).tolist()))
    merged = []
    for c, fc in cands:                                    # a pair touching at once: one candidate
        if merged and c - merged[-1][0] <= 1e-9 * max(c, 1.0):
            continue
        merged.append((c, fc))
    return merged


# Every candidate is undecided on data (-1 lies on its locus there, within any spread);
# these relative offsets either side bracket the ends of its undecided interval (where
# they are undecided too, the geometric probes do).
_LADDER = (1e-3,)
_GRID_PROBES = 16                                # geometric probes of (0, top] for wide undecided bands
#: An undecided interval's end is found to within this share of the count [-] ...
END_RTOL = 1e-4
#: ... or this many inverters, the tighter (whole counts are judged themselves).
END_ATOL = 0.03
_END_ITERS = 8                                   # narrowing steps at most


def _signed_slack(r):
    """The least slack of each row from -1 (:meth:`BandLoop.judge`), signed as its
    verdict: <= 0 where undecided, > 0 where decided."""
    tiny = np.finfo(float).tiny
    return np.where(r["ambiguous"], np.minimum(r["slack"], -tiny), np.maximum(r["slack"], tiny))


def _narrow_ends(axis, out, inn, s_out, s_in):
    """Narrow brackets ``[out, inn]`` of the ends of undecided intervals (decided at
    ``out``, undecided at ``inn``; ``s_*`` the signed slack, :func:`_signed_slack`) to
    :data:`END_RTOL` or :data:`END_ATOL`, the tighter: a secant step on the slack, judged a little before and after
    the estimate so that one step closes a bracket where the slack is linear; a
    geometric bisection where the secant is not finite or gained less than a tenth."""
    out, inn = np.array(out, dtype=float), np.array(inn, dtype=float)
    s_out, s_in = np.array(s_out, dtype=float), np.array(s_in, dtype=float)
    width = np.abs(inn - out)
    secant = np.ones(out.size, dtype=bool)
    for _ in range(_END_ITERS):
        act = np.flatnonzero(np.abs(inn - out) > np.minimum(END_RTOL * np.abs(inn), END_ATOL))
        if not act.size:
            break
        o, i, so, si = out[act], inn[act], s_out[act], s_in[act]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            m = o - so * (i - o) / (si - so)
        mid = np.where(o > 0, np.sqrt(np.abs(o * i)), 0.5 * (o + i))
        lo, hi = np.minimum(o, i), np.maximum(o, i)
        m = np.where(secant[act] & np.isfinite(m) & (m > lo) & (m < hi), m, mid)
        step = np.sign(i - o) * 0.45 * np.minimum(END_RTOL * np.abs(m), END_ATOL)  # closes
        p1 = np.clip(m - step, lo, hi)                 # nearer "out"
        p2 = np.clip(m + step, lo, hi)
        sv = _signed_slack(axis.decide(np.concatenate([p1, p2])))
        s1, s2 = sv[:act.size], sv[act.size:]
        for k, e in enumerate(act):
            if s1[k] <= 0:                              # the first undecided from "out"
                inn[e], s_in[e] = p1[k], s1[k]
            else:
                out[e], s_out[e] = p1[k], s1[k]
                if s2[k] <= 0:
                    inn[e], s_in[e] = p2[k], s2[k]
                else:
                    out[e], s_out[e] = p2[k], s2[k]
        new = np.abs(inn[act] - out[act])
        secant[act] = new < 0.9 * width[act]       # a secant that did not gain: bisect next
        width[act] = new
    # a whole count inside a last bracket is judged itself, so that every whole count is
    # on the side of an end that its own verdict (is_stable's) puts it
    k = np.where(inn > out, np.floor(inn), np.ceil(inn))
    inside = (k - out) * (inn - k) > 0
    if inside.any():
        amb = axis.decide(k[inside])["ambiguous"]
        e = np.flatnonzero(inside)
        out[e[~amb]], inn[e[amb]] = k[inside][~amb], k[inside][amb]
    return out, inn


def _undecided_counts(loop, b_counts, j, top, values, probes):
    """Count intervals ``(lo, hi)`` in ``(0, top]`` where the band-limited verdict is
    undecided (the same verdicts as :meth:`BandLoop.judge`, which :func:`criteria.is_stable`
    uses, computed on windows by :class:`criteria.axisjudge.AxisJudge`), the reason of
    each, whether any count holds within the band only, and the stated reading's
    verdicts at ``probes`` (judged in the same call). Geometric probes of ``(0, top]``
    and a ladder either side of each candidate find the undecided runs; their ends are
    narrowed by :func:`_narrow_ends`."""
    axis = AxisJudge(loop, b_counts, j)
    lo_x = min(1e-3, top * 1e-6)
    xs = set(np.geomspace(lo_x, top, _GRID_PROBES).tolist())
    for c in values:
        for e in _LADDER:
            for x in (c * (1 - e), c * (1 + e)):
                if 0 < x <= top:
                    xs.add(x)
        xs.add(c)
    x = np.array(sorted(xs))
    every, back = np.unique(np.concatenate([x, probes]), return_inverse=True)
    reading = np.zeros(every.size, dtype=bool)
    reading[back[x.size:]] = True
    r = axis.decide(every, reading=reading, within=True, reasons=True)
    r = {k: r[k][back] for k in ("ambiguous", "stable_reading", "slack")} | {
        "within_band": r["within_band"]}
    stable_probes = r["stable_reading"][x.size:]
    amb = r["ambiguous"][:x.size]
    within = bool(r["within_band"].any())
    if loop.static_reasons:
        return [(0.0, float(top))], ["; ".join(axis.reasons(int(back[0])))], within, stable_probes
    runs = mask_runs(amb)
    # each end lies between a decided probe ("out") and an undecided one ("in"): narrow
    # every bracket at once by secant steps on the least slack of the loci from -1 (the
    # verdict is undecided where it is <= 0; near an end it is about linear in the count)
    pairs = [(a - 1, a) if a > 0 else None for a, _ in runs] + \
            [(b + 1, b) if b + 1 < x.size else None for _, b in runs]
    ends = np.full((len(pairs), 2), np.nan)
    live = [k for k, pr in enumerate(pairs) if pr is not None]
    if live:
        pick = np.array([pairs[k] for k in live])
        signed = _signed_slack(r)
        ends[live, 0], ends[live, 1] = _narrow_ends(
            axis, x[pick[:, 0]], x[pick[:, 1]], signed[pick[:, 0]], signed[pick[:, 1]])
    out, reasons = [], []
    n = len(runs)
    for k, (ia, ib) in enumerate(runs):
        lo_v = 0.0 if ia == 0 else float(ends[k, 0])
        hi_v = float(top) if ib + 1 >= x.size else float(ends[n + k, 0])
        if out and lo_v <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], hi_v))
        else:
            out.append((lo_v, hi_v))
            reasons.append("; ".join(axis.reasons(int(back[ia]))))   # why its first probe is undecided
    return out, reasons, within, stable_probes


def _solve_one_band(p: BoundaryProblem, delay: str):
    classes, b_counts, j, fd = _band_classes(p)
    recs = [r for r in (_port_alone(c, delay, "base", float(n))
                        for c, n in zip(classes, b_counts) if n > 0) if r is not None]
    above = float("inf")
    if any(r.count > 1 for r in recs):
        above = 0.0
    else:
        rec = _port_alone(p.added, delay, "added")
        if rec is not None:
            recs.append(rec)
            above = max(0.0, 1.0 - b_counts[j])
    top = min(p.n_max, above)
    loop = shared_loop(classes, p.grid, delay, fd, frequency=band_frequency(classes, p.grid, delay))
    f = loop.frequency
    lo, hi = loop.band
    row = b_counts.copy()
    row[j] += 1.0
    assumptions = tuple(loop.assumptions(row)) + (
        f"critical counts: where q = -(1 + L_B)/A is real on the {f.size} points of "
        f"{lo:.6g}..{hi:.6g} Hz ({loop.frame} frame), polished between samples by the ports' "
        "responses (a scan's log-magnitude / unwrapped-phase interpolation); each side judged "
        "by the band-limited crossing count, and the counts where the data do not decide "
        "found by the same verdict",)
    extra = dict(band=(lo, hi), assumptions=assumptions, undecided=(), reasons=(),
                 within_band=False, assumes_P0=loop.assumes_P0(row), frame=loop.frame)
    if top <= 0:
        return dict(counts=[], freqs=[], stable0=False, cands=[], recs=tuple(recs), above=above,
                    note="", **extra)
    merged = _band_candidates(loop, b_counts, j, top)
    values = [c for c, _ in merged]
    edges = [0.0] + values + [top]
    probes = [min(1e-3, edges[1] / 2)]
    for k, c in enumerate(values):
        d = min(_LADDER[0] * c, (c - edges[k]) / 3, (edges[k + 2] - c) / 3)   # a ladder rung
        probes += [c - d, c + d]
    undecided, reasons, within, st = _undecided_counts(loop, b_counts, j, top, values,
                                                       np.array(probes))
    keep = [k for k in range(len(merged)) if st[1 + 2 * k] != st[2 + 2 * k]]
    extra.update(undecided=tuple(undecided), reasons=tuple(reasons), within_band=within)
    note = ""
    whole = [k for k, (a, b) in enumerate(undecided)
             if np.floor(a) + 1 <= (b if b >= top else np.ceil(b) - 1)]
    if whole:                           # intervals holding a count, not only a boundary's width
        a, b = undecided[whole[0]]
        note = (f"undecided for {a:.6g} < N < {b:.6g}" + (
            f" (and {len(whole) - 1} more interval(s))" if len(whole) > 1 else "")
            + (": " + reasons[whole[0]] if reasons[whole[0]] else ""))
    return dict(counts=[merged[k][0] for k in keep], freqs=[merged[k][1] for k in keep],
                stable0=bool(st[0]), cands=values, recs=tuple(recs), above=above, note=note,
                **extra)


def _solve_band(probs, delay: str) -> BatchBoundaries:
    """Band-limited problems, one :class:`BandLoop` each (section comment above)."""
    out = [_solve_one_band(p, delay) for p in probs]
    P = len(probs)
    B = max([len(o["counts"]) for o in out] + [0])
    Cn = max([len(o["cands"]) for o in out] + [0])
    counts, freqs = np.full((P, B), np.nan), np.full((P, B), np.nan)
    cands, dirs = np.full((P, Cn), np.nan), np.full((P, Cn), np.nan)
    for i, o in enumerate(out):
        counts[i, :len(o["counts"])], freqs[i, :len(o["freqs"])] = o["counts"], o["freqs"]
        cands[i, :len(o["cands"])] = o["cands"]
    return BatchBoundaries(counts=counts, frequencies=freqs,
                           stable_at_start=np.array([o["stable0"] for o in out], dtype=bool),
                           candidates=cands, directions=dirs,
                           unstable_alone=tuple(o["recs"] for o in out),
                           n_max=np.array([p.n_max for p in probs]), delay=delay,
                           notes=tuple(o["note"] for o in out),
                           unstable_above=np.array([o["above"] for o in out]),
                           bands=tuple(o["band"] for o in out),
                           assumptions=tuple(o["assumptions"] for o in out),
                           undecided=tuple(o["undecided"] for o in out),
                           undecided_reasons=tuple(o["reasons"] for o in out),
                           within_band=tuple(o["within_band"] for o in out),
                           assumes_P0=tuple(o["assumes_P0"] for o in out),
                           frames=tuple(o["frame"] for o in out))


def _merge(n: int, parts, delay: str) -> BatchBoundaries:
    """Results of index subsets back in problem order (NaN padded)."""
    def wide(name):
        return max(getattr(r, name).shape[1] for _, r in parts)
    arrays = {}
    for name in ("counts", "frequencies", "candidates", "directions"):
        a = np.full((n, wide(name)), np.nan)
        for idx, r in parts:
            v = getattr(r, name)
            a[np.asarray(idx), :v.shape[1]] = v
        arrays[name] = a
    stable0, n_max, above = np.zeros(n, dtype=bool), np.zeros(n), np.full(n, np.inf)
    alone, notes, bands, assum = [()] * n, [""] * n, [None] * n, [()] * n
    und, why, within, p0, frames = [()] * n, [()] * n, [False] * n, [False] * n, [""] * n
    for idx, r in parts:
        for k, i in enumerate(idx):
            stable0[i], n_max[i] = r.stable_at_start[k], r.n_max[k]
            above[i] = r.unstable_above[k]
            alone[i] = r.unstable_alone[k]
            notes[i] = r.notes[k] if r.notes else ""
            if r.bands:
                bands[i], assum[i] = r.bands[k], r.assumptions[k]
            if r.undecided:
                und[i], why[i] = r.undecided[k], r.undecided_reasons[k]
                within[i], p0[i] = r.within_band[k], r.assumes_P0[k]
            if r.frames:
                frames[i] = r.frames[k]
    return BatchBoundaries(stable_at_start=stable0, unstable_alone=tuple(alone), n_max=n_max,
                           delay=delay, method="nyquist", notes=tuple(notes),
                           unstable_above=above, bands=tuple(bands), assumptions=tuple(assum),
                           undecided=tuple(und), undecided_reasons=tuple(why),
                           within_band=tuple(within), assumes_P0=tuple(p0), frames=tuple(frames),
                           **arrays)
