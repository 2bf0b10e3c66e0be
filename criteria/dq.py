"""Generalized Nyquist criterion for classes with a PLL: 2 x 2 dq models.

A class with a PLL has no frame-symmetric admittance: its dq matrix
(:func:`impedance.dq_admittance`) depends on the operating point, so every
verdict first solves the power flow (:func:`impedance.operating_point`) of
the population at its set-points, then judges

    det(I + Z_g sum_k N_k Y_k(s)) = 0          (2 x 2, no feeders)

or, with class feeders, the ``2K x 2K`` return ratio of
:mod:`criteria.generalized` with 2 x 2 blocks. The models are known on the
whole imaginary axis (the delay is exact), so the contour is closed: the
phase of ``det(I + L(j w))`` is followed from ``w = 0`` (where the real-frame
matrices are real, so ``det`` is real) to where it has settled on its limit
``det(I + L(inf))`` (``Y_k ~ I / (L2'_k s)``, ``Z ~ L s I``), on a grid
refined until no turn can hide (:func:`criteria.winding.nyquist_turns`;
real-frame matrices give ``det(I + L(-j w)) = conj det(I + L(j w))``).

Open-loop poles: the class alone on a stiff bus. Its PLL then sees ``v_q =
0`` and is the stable ``G_pll``; the current loop in the dq frame has the
poles ``p -+ j w1`` of the siso loop's poles ``p``: twice the siso count
(:func:`criteria.alone_verdict`). A dc-link loop closes through the current
loop even on a stiff bus; its class's count comes from the state space
(:func:`_alone_rhp`). ``Z = P - turns``.

The evidence names the mechanism: the characteristic locus closest to -1,
its frequency in the dq frame, and which channel its eigenvector lives in
(``"d"``, ``"q"``, or ``"symmetric"`` when ``|v_d| ~ |v_q|``, the mode of a
frame-symmetric, harmonic, instability).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance import Grid, Inverter
from impedance.delay import check_delay_model
from impedance.norton_model import grid_impedance
from impedance.dq_model import dq_population_poles, dq_port, dq_responses, pll_statespace
from impedance.statespace import rational_delay_order
from impedance.powerflow import U_GRID_RMS, OperatingPoint, has_power_flow, operating_point
from impedance.ports import siso_to_dq

from .alone import alone_verdict, nyquist_alone, settled_top
from .poles import pole_alone
from .loci import eig2, mm2, pencil2, stability_rule, track2
from .results import Boundaries, Verdict
from .population import N_MAX_DEFAULT, check_grid, has_pll
from .winding import base_omega, nyquist_turns, phase_change
from impedance.errors import PVHostingError

__all__ = ["DQVerdict", "dq_verdict", "dq_return_ratio", "has_pll", "dq_first_unstable",
           "first_unstable_count",
           "DQPoleVerdict", "dq_pole_verdict", "dq_critical_counts", "feasible_count"]

TWO_PI = 2 * np.pi


@dataclass(frozen=True)
class DQVerdict(Verdict):
    """Verdict of the dq generalized Nyquist criterion, with its evidence.

    Attributes
    ----------
    stable : bool
    encirclements : int
        Clockwise encirclements of the origin by ``det(I + L)``.
    open_loop_rhp_poles, closed_loop_rhp_poles : int
    converged : bool
    operating_point : OperatingPoint
    closest_approach : float
        ``min |1 + lambda|`` over the loci and the axis [-].
    critical_frequency : float
        Where it occurs, in the dq frame [Hz] (a dq frequency ``f`` is
        ``f1 -+ f`` in the stationary frame); when unstable, where a locus
        crosses the real axis left of -1 (the unstable mode's frequency).
    channel : str
        ``"d"``, ``"q"`` or ``"symmetric"`` (module docstring).
    frequency : ndarray
        Refined grid [Hz].
    det : ndarray
        ``det(I + L)`` on it.
    notes : tuple of str
    """
    stable: bool
    encirclements: int
    open_loop_rhp_poles: int
    closed_loop_rhp_poles: int
    converged: bool
    operating_point: OperatingPoint = field(repr=False)
    closest_approach: float = float("nan")
    critical_frequency: float = float("nan")
    channel: str = ""
    frequency: np.ndarray = field(repr=False, default=None)
    det: np.ndarray = field(repr=False, default=None)
    notes: tuple = ()
    method: str = "nyquist (dq, exact delay)"
    decided: bool = True


def dq_return_ratio(ports, counts, grid: Grid, s, feeders=None, f1: float = 50.0) -> np.ndarray:
    """Return ratio at ``s`` [rad/s]: ``(S, 2, 2)`` without feeders, ``(S, 2K, 2K)`` with."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    w1 = TWO_PI * f1
    Zg = siso_to_dq(lambda x: grid_impedance(grid, x), s, w1)
    Y = [p.response(s) for p in ports]
    if feeders is None or all(f is None for f in feeders):
        return Zg @ sum(n * y for n, y in zip(counts, Y))
    K = len(ports)
    out = np.zeros((s.size, 2 * K, 2 * K), dtype=complex)
    Zf = [None if f is None else siso_to_dq(lambda x, f=f: grid_impedance(f, x), s, w1)
          for f in feeders]
    for k in range(K):
        for j in range(K):
            M = Zg * counts[j] + (Zf[k] * counts[k] if j == k and Zf[k] is not None else 0.0)
            out[:, 2 * k:2 * k + 2, 2 * j:2 * j + 2] = Y[k] @ M
    return out


def dq_verdict(population, grid: Grid, delay: str = "exact", feeders=None,
               u_grid_rms: float = U_GRID_RMS, f1: float = 50.0,
               operating_point_: OperatingPoint | None = None) -> DQVerdict:
    """Judge a population whose classes may have PLLs (module docstring).

    Parameters
    ----------
    population : sequence of (Inverter, count)
    grid : Grid
    delay : str, default "exact"
    feeders : sequence of (Grid or None), optional
    u_grid_rms : float, default 156
        Grid source phase voltage [V rms] for the power flow.
    f1 : float, default 50
        Fundamental frequency [Hz].
    operating_point_ : OperatingPoint, optional
        A power flow already solved for this population (else solved here;
        an infeasible one raises ``ValueError``).
    """
    check_delay_model(delay)
    full = [(c, float(n)) for c, n in population]
    for i, (c, n) in enumerate(full):
        if not isinstance(c, Inverter):
            raise PVHostingError(f"population[{i}][0] must be an Inverter for the dq criterion, "
                             f"got {type(c).__name__}")
        if not np.isfinite(n) or n < 0:
            raise PVHostingError(f"population[{i}] count must be finite and >= 0, got {n!r}")
    keep = [k for k, (_, n) in enumerate(full) if n > 0]
    if not keep:
        raise PVHostingError("population is empty: at least one class needs a positive count")
    pop = [full[k] for k in keep]
    fd = None if feeders is None else [feeders[k] for k in keep]
    check_grid(grid, purpose=" (R + sL) for the dq criterion")
    op = operating_point_ if operating_point_ is not None else operating_point(
        pop, grid, fd, u_grid_rms, f1)
    return _with_evidence(pop, grid, delay, fd, op, _judge(pop, grid, delay, fd, op, keep=True))


def _with_evidence(pop, grid, delay, fd, op, j) -> DQVerdict:
    """The :class:`DQVerdict` of :func:`_judge`'s judgement ``j`` of ``pop`` at ``op``,
    with its evidence."""
    # evidence: the locus closest to -1 and its eigenvector's channel
    w = j.turns.axis.omega
    L = j.loop_values
    if L is None:                       # not kept on the refined grid: evaluate it there
        L = dq_return_ratio(j.ports, j.N, grid, 1j * w, fd, op.f1)
    lam, vec = eig2(L) if L.shape[-1] == 2 else np.linalg.eig(L)
    dist = np.abs(1.0 + lam)
    i, k = np.unravel_index(np.argmin(dist), dist.shape)
    closest = float(dist[i, k])
    if not j.stable:
        # the crossing of the negative real axis left of -1 nearest the axis: the frequency
        # of the unstable mode's encirclement (not the closest approach to -1)
        with np.errstate(divide="ignore", invalid="ignore"):
            off = np.where(lam.real < -1, np.abs(lam.imag) / np.abs(lam), np.inf)
        if np.isfinite(off).any():
            i, k = np.unravel_index(np.argmin(off), off.shape)
    v = vec[i][:, k].reshape(-1, 2)
    share_q = float(np.sum(np.abs(v[:, 1]) ** 2) / np.sum(np.abs(v) ** 2))
    channel = "q" if share_q > 0.8 else "d" if share_q < 0.2 else "symmetric"
    notes = []
    for (inv, n), r in zip(pop, j.rhp):
        if r > 0:
            notes.append(f"a class (Td = {inv.Td * 1e6:.4g} us) is unstable alone on a stiff bus")
    if j.residual > 0.1:
        notes.append(f"encirclement count not whole (off by {j.residual:.2f})")
    if not j.turns.converged:
        notes.append("refinement did not resolve the locus near 0: marginal case")
    return DQVerdict(stable=j.stable, encirclements=-j.n_ccw, open_loop_rhp_poles=int(j.P),
                     closed_loop_rhp_poles=int(j.P - j.n_ccw), converged=j.turns.converged,
                     operating_point=op, closest_approach=closest,
                     critical_frequency=float(w[i] / TWO_PI), channel=channel,
                     frequency=w / TWO_PI, det=j.turns.axis.values, notes=tuple(notes))


@dataclass(frozen=True)
class _Judgement:
    """What :func:`_judge` found (the verdict of :func:`dq_verdict` without its evidence)."""
    stable: bool
    n_ccw: int                  #: counter-clockwise turns of det(I + L) around the origin
    residual: float             #: distance of the raw turns from a whole number
    P: int                      #: open-loop RHP poles of the classes together
    rhp: list                   #: and per class
    turns: object               #: the ContourTurns (refined grid, det(I + L) on it)
    ports: list
    N: np.ndarray
    loop_values: np.ndarray | None = None   #: L on ``turns.axis.omega`` when kept


def _judge(pop, grid, delay, fd, op, keep: bool = False, rhp_of=None) -> _Judgement:
    """The dq Nyquist verdict of a checked population ``pop`` (positive counts) at its
    operating point ``op`` (:func:`dq_verdict`'s algorithm). ``keep``: also return the
    return ratio on the refined grid (for the evidence), kept from the evaluations the
    refinement made. ``rhp_of``: ``(inv, op, k) -> int``, the open-loop count of class
    ``k`` (default :func:`_alone_rhp`)."""
    ports = [dq_port(inv, op, delay, k) for k, (inv, _) in enumerate(pop)]
    N = np.array([n for _, n in pop])
    det_inf = _det_limit(pop, grid, fd)
    loop = _det_function(ports, N, grid, fd, op.f1)
    f_top = settled_top(lambda w: loop(1j * w), lambda w: np.full(np.size(w), det_inf), 1e5, 0.5)
    feats = [ft for p in ports for ft in p.features()]
    omega = base_omega(feats, f_top)
    seen = []
    m = 2 if (fd is None or all(f is None for f in fd)) else 2 * len(ports)

    def ratio(s):                       # det(I + L) - 1, keeping L where asked
        L = dq_return_ratio(ports, N, grid, s, fd, op.f1)
        if keep:
            seen.append((np.asarray(s).imag, L))
        return np.linalg.det(np.eye(m) + L) - 1.0

    turns = nyquist_turns(ratio, omega, limit=det_inf - 1.0)
    n_ccw = int(np.rint(turns.turns))
    residual = float(abs(turns.turns - n_ccw))
    rhp_of = rhp_of or (lambda inv, op_, k: _alone_rhp(inv, op_, k, delay))
    rhp = [rhp_of(inv, op, k) for k, (inv, _) in enumerate(pop)]
    P = sum(rhp)
    stable = bool(stability_rule(P - n_ccw, [r == 0 for r in rhp], N, residual,
                                 turns.converged)[0])
    L = None
    if keep and seen:
        w_all = np.concatenate([w for w, _ in seen])
        order = np.argsort(w_all, kind="stable")
        if np.array_equal(w_all[order], turns.axis.omega):     # every point of the grid once
            L = np.concatenate([x for _, x in seen])[order]
    return _Judgement(stable=stable, n_ccw=n_ccw, residual=residual, P=int(P), rhp=rhp,
                      turns=turns, ports=ports, N=N, loop_values=L)


def _det_limit(pop, grid, fd) -> complex:
    """``det(I + L(inf))`` (module docstring): ``Y_k ~ I / (L2'_k s)``, ``Z ~ L s I``."""
    N = np.array([n for _, n in pop])
    h = np.array([1.0 / (inv.L2 + inv.LT) for inv, _ in pop])
    if fd is None or all(f is None for f in fd):
        return (1.0 + grid.L * np.sum(N * h)) ** 2
    Lf = [0.0 if f is None else f.L for f in fd]
    Linf = h[:, None] * (grid.L * N[None, :] + np.diag([lf * n for lf, n in zip(Lf, N)]))
    return np.linalg.det(np.eye(len(pop)) + Linf) ** 2


def _det_function(ports, N, grid, fd, f1):
    """``s -> det(I + L(s))`` of one population."""
    m = 2 if (fd is None or all(f is None for f in fd)) else 2 * len(ports)

    def loop(s):
        return np.linalg.det(np.eye(m) + dq_return_ratio(ports, N, grid, s, fd, f1))
    return loop


def _alone_rhp(inv: Inverter, op: OperatingPoint, k: int, delay: str) -> int:
    """Open-loop RHP poles of class ``k`` alone on a stiff bus, in the dq frame.

    Without a dc link: twice the siso count of the current loop (the PLL alone
    is the stable ``G_pll``). With one, the dc loop closes through the current
    loop (the bridge's power, ``dP_b -> 1.5 U i_d`` at low frequency) and may be
    unstable by itself (a constant-current array needs ``1.5 U kp > P / V0``): the
    count is taken from the eigenvalues of :func:`impedance.pll_statespace` (Pade-6
    for the exact delay).
    """
    if inv.gfm is not None:             # grid-forming: from its own state space
        return dq_port(inv, op, delay, k).open_loop_rhp_poles
    if inv.dc_link is None:
        return 2 * alone_verdict(inv, delay).rhp_zeros
    model = "pade6" if delay == "exact" else delay
    return int(np.count_nonzero(pll_statespace(inv, op, model, index=k).eigenvalues().real > 0))


def first_unstable_count(b) -> tuple:
    """First unstable whole count ``N >= 1`` of a search's :class:`Boundaries` ``b``
    within the counts it judged, and the index in ``b.counts`` of the boundary where
    that stability was lost: ``(n, k)``; ``(1, None)`` when the plant is unstable from
    the start; ``(None, None)`` when every whole count judged is stable.

    The boundaries alternate (each is a change of verdict, from ``b.stable_at_start``)
    and lie between whole counts (:func:`dq_critical_counts` judges every whole count),
    so the count is the boundary rounded down, plus one. Counts above
    ``b.feasible_up_to`` (no power flow) and ``b.unstable_above`` are not included.
    """
    c = tuple(b.counts)
    lost, gained = (c[0::2], c[1::2]) if b.stable_at_start else ((0.0,) + c[1::2], c[0::2])
    for j, a in enumerate(lost):
        hi = gained[j] if j < len(gained) else np.inf
        n = max(1, int(np.floor(a)) + 1)
        if n < hi:
            k = (2 * j if b.stable_at_start else 2 * j - 1)
            return n, (k if k >= 0 else None)
    return None, None


def dq_first_unstable(added: Inverter, grid: Grid, n_max: float = N_MAX_DEFAULT, base=(),
                      delay: str = "exact", **options) -> int | None:
    """Smallest whole count of ``added`` (beside ``base``) that is unstable or cannot be
    supplied (infeasible power flow); ``None`` if none up to ``n_max``.

    A thin wrapper over :func:`dq_critical_counts` (method ``"nyquist"``, the search of
    :func:`criteria.critical_counts` for PLL classes; ``options`` are its ``feeders``,
    ``u_grid_rms``, ``f1``, ``tol``) and :func:`first_unstable_count`.
    """
    b = dq_critical_counts(tuple(base), added, grid, "nyquist", delay, n_max, **options)
    n, _ = first_unstable_count(b)
    if n is None:                       # stable up to the power-flow limit (or n_max)
        top = min(b.feasible_up_to, b.unstable_above)
        n = int(np.floor(top)) + 1 if np.isfinite(top) else None
    return n if n is not None and n <= n_max else None


@dataclass(frozen=True)
class DQPoleVerdict(Verdict):
    """Closed-loop poles of a population with PLLs (:func:`impedance.dq_population_poles`).

    Attributes
    ----------
    stable : bool
    poles : ndarray
        [rad/s]
    abscissa : float
        Largest real part [1/s].
    operating_point : OperatingPoint
    """
    stable: bool
    poles: np.ndarray = field(repr=False)
    abscissa: float
    operating_point: OperatingPoint = field(repr=False)
    delay: str = "pade4"
    method: str = "poles (dq)"
    notes: tuple = ()
    decided: bool = True


def dq_pole_verdict(population, grid: Grid, delay: str = "pade4", feeders=None,
                    u_grid_rms: float = U_GRID_RMS, f1: float = 50.0) -> DQPoleVerdict:
    """Verdict from the closed-loop poles of the dq state space (Pade delay)."""
    if feeders is not None and any(f is not None for f in feeders):
        raise PVHostingError("method 'poles' cannot represent class feeders for dq classes; "
                         "use method='nyquist'")
    pop = [(c, float(n)) for c, n in population if float(n) > 0]
    if not pop:
        raise PVHostingError("population is empty: at least one class needs a positive count")
    op = operating_point(pop, grid, None, u_grid_rms, f1)
    poles = dq_population_poles(pop, grid, op, delay)
    a = float(np.max(poles.real))
    return DQPoleVerdict(stable=a < 0, poles=poles, abscissa=a, operating_point=op, delay=delay)


# --- boundaries of a population with PLLs -------------------------------------
#
# The linear-in-N closed form of :mod:`criteria.boundaries` (``n = q(w)``) needs an
# admittance that does not depend on the count. With a PLL it does: the operating point
# (bus voltage, currents, angles) moves with N. So the search is direct: a verdict at
# every whole count up to the power-flow limit, then each change of verdict between two
# neighbours refined by bisection in continuous N (the operating point is continuous in N).


def _population(base, added, n, feeders):
    """``(population, feeders)`` with ``n`` added inverters, classes of zero count dropped."""
    full = list(base) + [(added, float(n))]
    keep = [k for k, (_, c) in enumerate(full) if c > 0]
    fd = None if feeders is None else [feeders[k] for k in keep]
    return [full[k] for k in keep], fd


class _SearchMemo:
    """What one search over the added count asks for more than once, computed once: the
    power flow of a population (it depends only on the frozen classes, the counts, the
    feeders and the grid, fixed for the search) and the open-loop RHP poles of a class at
    its class point (only on the class and that point). Lives as long as the search."""

    def __init__(self, grid, delay, u_grid_rms, f1):
        self.grid, self.delay, self.u_grid_rms, self.f1 = grid, delay, u_grid_rms, f1
        self._points, self._rhp = {}, {}

    def point(self, pop, fd) -> OperatingPoint:
        """:func:`impedance.operating_point` of ``pop`` with feeders ``fd`` (raises as it does)."""
        key = (tuple(pop), None if fd is None else tuple(fd))
        if key not in self._points:
            self._points[key] = operating_point(pop, self.grid, fd, self.u_grid_rms, self.f1)
        return self._points[key]

    def rhp(self, inv, op, k) -> int:
        """:func:`_alone_rhp` of class ``k`` (``inv``) of ``op``."""
        key = (inv, op[k])
        if key not in self._rhp:
            self._rhp[key] = _alone_rhp(inv, op, k, self.delay)
        return self._rhp[key]


_FEASIBLE = {}      #: feasible_count by what the power flow depends on (bounded below)


def feasible_count(base, added: Inverter, grid: Grid, n_max: float, feeders=None,
                   u_grid_rms: float = U_GRID_RMS, f1: float = 50.0) -> float:
    """Largest count of ``added`` (beside ``base``) whose power flow exists, to 1e-6
    inverters relative (:func:`impedance.operating_point`); ``inf`` when every count
    up to ``n_max`` is feasible, 0 when not even the base alone is.

    The power flow depends on the classes only through their set-points ``P``, ``Q``
    (not on the delay or the PLL), so the result is kept for the next search of the
    same set-points, counts and grid (a study over delays and PLL bandwidths)."""
    key = None
    if all(isinstance(c, Inverter) for c, _ in list(base) + [(added, 1.0)]):
        key = (tuple((c.active_power, c.Q, c.gfm, float(n)) for c, n in base),
               (added.active_power, added.Q, added.gfm), grid, float(n_max),
               None if feeders is None else tuple(feeders), float(u_grid_rms), float(f1))
        if key in _FEASIBLE:
            return _FEASIBLE[key]
    out = _feasible_count(base, added, grid, n_max, feeders, u_grid_rms, f1)
    if key is not None:
        if len(_FEASIBLE) >= 256:
            _FEASIBLE.clear()
        _FEASIBLE[key] = out
    return out


def _feasible_count(base, added, grid, n_max, feeders, u_grid_rms, f1):
    def ok(n):
        pop, fd = _population(base, added, n, feeders)
        return not pop or has_power_flow(pop, grid, fd, u_grid_rms, f1)

    if ok(n_max):
        return float("inf")
    if not ok(0.0):
        return 0.0
    lo, hi = 0.0, float(n_max)
    while hi - lo > 1e-6 * max(hi, 1.0):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _shared_verdicts(base, added, grid, counts, delay, feeders, u_grid_rms, f1, memo=None):
    """dq Nyquist verdicts (bool array) at each of ``counts``.

    All counts are judged together: ``det(I + L)`` of every count on one grid (the
    starting grid of :func:`dq_verdict` with the features and settled top of the
    smallest and largest count), refined as :func:`criteria.winding.phase_change`
    refines it for many populations (one evaluation of each class's current loop per
    grid point, :func:`impedance.dq_model.dq_responses`). Where the refined grid
    resolves a count's locus (no phase step above pi/8, no magnitude ratio above 2,
    settled on its limit over the last decade) its turns are those :func:`dq_verdict`
    finds; any other count (a locus through or near the origin, at a boundary) is
    judged by :func:`dq_verdict` itself. A count whose locus turns clockwise around the
    origin (``turns < 0``) is unstable whatever the open-loop RHP poles ``P >= 0``
    (``Z = P - turns > 0``): they are counted only where they decide. ``memo``: a
    :class:`_SearchMemo` of the search, for power flows and RHP counts asked again.
    """
    counts = np.asarray(counts, dtype=float)
    memo = memo or _SearchMemo(grid, delay, u_grid_rms, f1)
    return np.concatenate([_chunk_verdicts(base, added, grid, counts[i:i + CHUNK], delay, feeders,
                                           memo) for i in range(0, counts.size, CHUNK)])


CHUNK = 64      #: counts judged together on one refined grid (:func:`_shared_verdicts`)
SPLIT = 8      #: parts each flagged interval of the dq determinant is split into per round


def _chunk_verdicts(base, added, grid, counts, delay, feeders, memo):
    M = counts.size
    pops, ops, fds = [], [], []
    for n in counts:
        pop, fd = _population(base, added, n, feeders)
        pops.append(pop)
        fds.append(fd)
        ops.append(memo.point(pop, fd))
    lumped = feeders is None or all(f is None for f in feeders)
    same = all(len(p) == len(pops[0]) for p in pops)
    if not (lumped and same):                        # feeders: one population at a time
        return np.array([_judge(p, grid, delay, fd, op, rhp_of=memo.rhp).stable
                         for p, fd, op in zip(pops, fds, ops)], dtype=bool)
    classes = [c for c, _ in pops[0]]
    N = np.array([[c for _, c in p] for p in pops])             # (M, K)
    lim = np.array([_det_limit(p, grid, None) for p in pops])
    w1 = TWO_PI * ops[0].f1

    def det(omega, rows=slice(None)):
        s = 1j * np.asarray(omega, dtype=float)
        Zg = siso_to_dq(lambda x: grid_impedance(grid, x), s, w1)
        idx = np.arange(M)[rows]
        total = 0.0
        for k, inv in enumerate(classes):
            Y = dq_responses(inv, s, [ops[j][k] for j in idx], delay)
            total = total + N[idx, k][:, None, None, None] * Y
        L = mm2(Zg[None], total)
        return (1 + L[..., 0, 0]) * (1 + L[..., 1, 1]) - L[..., 0, 1] * L[..., 1, 0]

    f_top = 1e5
    feats = []
    for j in sorted({0, M - 1}):
        rows = slice(j, j + 1)
        f_top = max(f_top, settled_top(lambda w: det(w, rows)[0],
                                        lambda w: np.full(np.size(w), lim[j]), 1e5, 0.5))
        feats += [ft for p in (dq_port(inv, ops[j], delay, k) for k, inv in enumerate(classes))
                  for ft in p.features()]
    pc = phase_change(det, base_omega(feats, f_top), max_rounds=30, max_points=20_000, split=SPLIT)
    F = pc.values
    last = pc.omega >= pc.omega[-1] / 10
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = F[:, 1:] / F[:, :-1]
        fine = (np.all(np.isfinite(ratio), axis=1)
                & np.all(np.abs(np.angle(ratio)) <= np.pi / 8, axis=1)
                & np.all(np.abs(np.log(np.abs(ratio))) <= np.log(2.0), axis=1)
                & np.all(np.abs(F[:, last] - lim[:, None]) < 0.5 * np.abs(lim)[:, None], axis=1))
        turns = (np.sum(np.angle(ratio), axis=1) + np.angle(lim / F[:, -1])) / np.pi
    out = np.zeros(M, dtype=bool)
    for j in range(M):
        if not fine[j]:
            out[j] = _judge(pops[j], grid, delay, None, ops[j], rhp_of=memo.rhp).stable
            continue
        n_ccw = int(np.rint(turns[j]))
        if n_ccw < 0:                   # Z = P - n_ccw > 0 for any P >= 0
            continue
        rhp = [memo.rhp(inv, ops[j], k) for k, inv in enumerate(classes)]
        out[j] = bool(stability_rule(sum(rhp) - n_ccw, [r == 0 for r in rhp], N[j],
                                     abs(turns[j] - n_ccw), True)[0])
    return out


def _pencil_guess(base, added, grid, lo, hi, delay, feeders, u_grid_rms, f1, tol=1e-4,
                  evaluations=5):
    """A boundary of ``added``'s count inside ``(lo, hi)`` from the closed-loop pencil, or
    ``None``. With the admittances frozen at the operating point of a count ``n``,
    ``det(I + Z_g (sum_base N_k Y_k + N Y)) = det(M + N A)`` is a 2 x 2 pencil in ``N`` at
    each dq frequency (:func:`criteria.loci.pencil2`); a real root ``g(n)`` where its
    imaginary part changes sign along the axis is where a closed-loop pole crosses it.
    The operating point moves with ``N``, so the boundary is the fixed point
    ``g(n) = n``, found by the secant method (to ``tol`` inverters, at most
    ``evaluations`` pencils). Only a guess: :func:`dq_critical_counts` confirms it by the
    verdicts either side, and bisects when they disagree."""
    if feeders is not None and any(f is not None for f in feeders):
        return None
    w = TWO_PI * np.geomspace(0.1, 2e4, 1500)
    s = 1j * w

    def g(n):
        pop, _ = _population(base, added, n, None)
        try:
            op = operating_point(pop, grid, None, u_grid_rms, f1)
        except ValueError:
            return None
        ports = [dq_port(inv, op, delay, k) for k, (inv, _) in enumerate(pop)]
        Zg = siso_to_dq(lambda x: grid_impedance(grid, x), s, TWO_PI * op.f1)
        Yb = sum((c * p.response(s) for (_, c), p in zip(pop[:-1], ports[:-1])),
                 np.zeros((s.size, 2, 2), dtype=complex))
        q = track2(pencil2(np.eye(2) + Zg @ Yb, Zg @ ports[-1].response(s)))
        qa, qb = q[:-1], q[1:]
        with np.errstate(invalid="ignore", divide="ignore"):
            cross = ((np.signbit(qa.imag) != np.signbit(qb.imag)) & np.isfinite(qa)
                     & np.isfinite(qb))
            t = qa.imag / (qa.imag - qb.imag)
            roots = (qa.real + t * (qb.real - qa.real))[cross]
        roots = roots[(roots > lo) & (roots < hi)]
        return float(roots[np.argmin(np.abs(roots - n))]) if roots.size else None

    n0 = 0.5 * (lo + hi)
    n1 = g(n0)
    if n1 is None:
        return None
    f0 = n1 - n0
    for _ in range(evaluations - 1):
        g1 = g(n1)
        if g1 is None:
            return None
        f1_ = g1 - n1
        if abs(f1_) < tol or f1_ == f0:
            return g1
        n0, n1, f0 = n1, n1 - f1_ * (n1 - n0) / (f1_ - f0), f1_
        if not lo < n1 < hi:
            return None
    return n1


def dq_critical_counts(base, added: Inverter, grid: Grid, method: str = "nyquist",
                       delay: str = "exact", n_max: float = N_MAX_DEFAULT, feeders=None,
                       u_grid_rms: float = U_GRID_RMS, f1: float = 50.0, tol: float = 1e-3):
    """Critical counts of ``added`` beside ``base`` when a class has a PLL (or a dc link).

    Called by :func:`criteria.critical_counts` for such classes (same parameters;
    ``u_grid_rms`` [V rms] and ``f1`` [Hz] for the power flow).

    Algorithm. The admittances depend on the count through the operating point, so
    the boundaries are not the closed-form ``n = q(w)`` of :mod:`criteria.boundaries`:

    1. the power-flow limit ``feasible_up_to`` (:func:`feasible_count`): above it the
       set-points cannot be supplied; those counts are infeasible, never stable, and
       nothing is searched there;
    2. a verdict at ``N = 1e-3`` (``stable_at_start``) and at every whole count up to
       ``min(n_max, feasible_up_to)``: ``"nyquist"``, the dq generalized Nyquist
       criterion with all counts on one shared frequency grid (:func:`_shared_verdicts`);
       ``"poles"``, :func:`dq_pole_verdict` (Pade delay);
    3. each change of verdict between neighbours refined in continuous ``N`` to
       ``tol`` inverters (with the same method); the boundary is the bracket's middle.
       ``"nyquist"`` first tries the closed-loop pencil's root (:func:`_pencil_guess`)
       and confirms it by the two verdicts ``tol`` apart around it; where they do not
       confirm it, the bracket they leave is bisected.

    Two boundaries within one inverter of each other (a stable or unstable window
    narrower than one count) are not resolved. The evidence of each boundary, from the
    Nyquist verdict on the stable side of the final bracket: the frequency of the
    critical mode in the dq frame (a dq frequency ``f`` is ``f1 -+ f`` in the
    stationary frame; ``"poles"``: ``|Im p| / 2 pi`` of the rightmost pole on the
    unstable side) and its channel, ``"d"``, ``"q"`` or ``"symmetric"``.

    Returns
    -------
    Boundaries
        With ``frequencies`` in the dq frame [Hz], ``channels``, ``feasible_up_to``
        and a ``note`` that says how they were found.
    """
    if method not in ("nyquist", "poles"):
        raise PVHostingError(f"method {method!r} has no model of the PLL; classes with a PLL need "
                         "method='nyquist' or 'poles'")
    if method == "poles":
        rational_delay_order(delay)
        if feeders is not None and any(f is not None for f in feeders):
            raise PVHostingError("method 'poles' cannot represent class feeders for dq classes; "
                             "use method='nyquist'")
    tol = float(tol)
    if not (np.isfinite(tol) and 0 < tol <= 0.1):
        raise PVHostingError(f"tol must be in (0, 0.1] inverters, got {tol!r}")
    base = [(c, float(n)) for c, n in base]
    n_max = float(n_max)
    common = dict(method=f"{method} (dq)", delay=delay, n_max=n_max)
    # classes unstable alone (without a dc link the siso criterion's count, twice)
    alone_check = nyquist_alone if method == "nyquist" else pole_alone
    alone = []
    for inv, n in base:
        if n > 0 and inv.dc_link is None and inv.gfm is None:
            a = alone_check(inv.replace(pll=None), delay, {}, "base", n)
            if a is not None:
                alone.append(a)
    if any(a.count > 1 for a in alone):
        return Boundaries(counts=(), frequencies=(), stable_at_start=False, candidates=(),
                          unstable_alone=tuple(alone), unstable_above=0.0, **common,
                          note="a base class is unstable alone: every count is unstable")
    unstable_above = float("inf")
    if added.dc_link is None and added.gfm is None:
        a = alone_check(added.replace(pll=None), delay, {}, "added")
        if a is not None:
            alone.append(a)
            same = sum(n for inv, n in base if inv == added) if feeders is None else 0.0
            unstable_above = max(0.0, 1.0 - same)
    feasible = feasible_count(base, added, grid, n_max, feeders, u_grid_rms, f1)
    top = min(n_max, unstable_above, feasible)
    how = (f"dq {method}: verdicts at every whole count up to {int(np.floor(top))}, each "
           f"change bisected to {tol:g} inverters; frequencies in the dq frame")
    if np.isfinite(feasible):
        how += (f"; power flow infeasible above N = {feasible:.4g} (the set-points cannot be "
                "transferred): those counts are never stable")
    kw = dict(unstable_alone=tuple(alone), unstable_above=unstable_above,
              feasible_up_to=feasible, **common)
    if top <= 0:
        return Boundaries(counts=(), frequencies=(), stable_at_start=False, candidates=(),
                          note=how, **kw)

    memo = _SearchMemo(grid, delay, u_grid_rms, f1)

    def verdicts(counts):
        if method == "nyquist":
            return _shared_verdicts(base, added, grid, counts, delay, feeders, u_grid_rms, f1,
                                    memo)
        out = []
        for n in counts:
            pop, _ = _population(base, added, n, None)
            out.append(dq_pole_verdict(pop, grid, delay, None, u_grid_rms, f1).stable)
        return np.array(out, dtype=bool)

    start = min(1e-3, top / 2)
    grid_n = np.concatenate([[start], np.arange(1.0, np.floor(top) + 1.0)])
    ok = verdicts(grid_n)
    counts, freqs, chans = [], [], []
    for i in np.nonzero(ok[:-1] != ok[1:])[0]:
        lo, hi = float(grid_n[i]), float(grid_n[i + 1])
        s_lo = bool(ok[i])
        guess = (_pencil_guess(base, added, grid, lo, hi, delay, feeders, u_grid_rms, f1)
                 if method == "nyquist" else None)
        if guess is not None and lo + tol < guess < hi - tol:
            a, c = guess - 0.49 * tol, guess + 0.49 * tol    # a bracket of one tolerance
            va, vc = (bool(x) for x in verdicts([a, c]))
            if va == s_lo and vc != s_lo:
                lo, hi = a, c                               # confirmed either side
            elif va == s_lo:
                lo = c                                      # beyond the guess
            else:
                hi = a                                      # before it
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            if bool(verdicts([mid])[0]) == s_lo:
                lo = mid
            else:
                hi = mid
        stable_side, unstable_side = (lo, hi) if s_lo else (hi, lo)
        pop, fd = _population(base, added, stable_side, feeders)
        if method == "nyquist":         # judged already: its power flow and RHP counts
            op = memo.point(pop, fd)
            v = _with_evidence(pop, grid, delay, fd, op,
                               _judge(pop, grid, delay, fd, op, keep=True, rhp_of=memo.rhp))
        else:
            v = dq_verdict(pop, grid, "exact", fd, u_grid_rms, f1)
        f = v.critical_frequency
        if method == "poles":
            pop, _ = _population(base, added, unstable_side, None)
            pv = dq_pole_verdict(pop, grid, delay, None, u_grid_rms, f1)
            f = float(abs(pv.poles[np.argmax(pv.poles.real)].imag) / TWO_PI)
        counts.append(0.5 * (lo + hi))
        freqs.append(float(f))
        chans.append(v.channel)
    return Boundaries(counts=tuple(counts), frequencies=tuple(freqs), stable_at_start=bool(ok[0]),
                      candidates=tuple(counts), channels=tuple(chans), note=how, **kw)
