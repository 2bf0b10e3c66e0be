"""Stability boundaries found directly: critical inverter counts and delay limits.

Critical counts (Nyquist method). With a base population ``B`` and ``n``
added inverters of one class, the characteristic equation is
``1 + L_B(s) + n A(s) = 0`` with ``A = Z_g Y_pv,added`` (eq. 15). A
closed-loop pole sits on the imaginary axis at ``j w`` exactly when

    n = q(w) = -(1 + L_B(j w)) / A(j w)   is real and positive,

so the candidate counts are ``Re q`` at the zeros of ``Im q``, found by
bracketing on an adaptively refined grid and Brent's method, then each is
confirmed by a verdict on either side. Nothing tests integer counts one by
one.

With class feeders (``feeders=``, see :mod:`criteria.nyquist`) the
characteristic ``det(I + L)`` is still affine in ``n``: the added class's
count multiplies only its own column of the return-ratio matrix. Dividing by
the base's factors, ``1 + Z_g S_B + n Y_a (Z_fa (1 + Z_g S_B) + Z_g) = 0``
with ``S_B = sum_k N_k Y_k / (1 + N_k Y_k Z_fk)`` the base's bus admittance,
so the same search applies to ``q = -(1 + Z_g S_B) / A``,
``A = Y_a (Z_fa (1 + Z_g S_B) + Z_g)``.

A class unstable alone. Its differential modes (between identical inverters
of the class) see a stiff bus, so once there are two or more of them the
plant is unstable whatever the grid: a base class with count above one makes
every count unstable; an added class makes every count above one unstable.
Those are reported in ``Boundaries.unstable_alone`` (never as a boundary);
the search for boundaries runs only where the aggregated loop decides.

Delay limit (eq. 11). The inverter alone has a root on the axis at ``j w``
when ``P0(j w) + D(j w Td) P1(j w) = 0`` (:func:`impedance.inverter.characteristic_parts`);
the delay model is all-pass on the axis, so ``|P0| = |P1|`` fixes ``w`` and
the phase of ``D`` fixes ``Td``.
"""

from __future__ import annotations


import numpy as np

from impedance import Grid, Inverter
from impedance.delay import check_delay_model, pade_coefficients, pade_order
from impedance.norton_model import characteristic_parts
from impedance.checks import check_real

from .batch import BoundaryProblem, is_model_problem, solve_boundaries
from .roots import illinois
from .methods import METHODS, method_entry
from .alone import unstable_alone
from .results import AloneInstability, Boundaries, DelayLimit, StableRanges
from .alone import alone_verdict
from .loci import class_port, is_band_limited, merge_population
from .nyquist import ModelLoop
from .options import check_options
from .bandlimited import BandLoop
from .dq import dq_critical_counts
from .margins import margins
from .stability import is_stable
from .population import (ClassLike, Feeders, GridLike, N_MAX_DEFAULT, Population, check_count,
                         check_feeders, check_grid, check_population, has_pll)
from .winding import base_omega
from impedance.errors import PVHostingError

__all__ = ["Boundaries", "StableRanges", "DelayLimit", "AloneInstability", "critical_counts",
           "stable_counts", "modulus_margins", "delay_limit", "METHODS"]

TWO_PI = 2 * np.pi



def _check_common(base, added, grid, n_max, delay, feeders=None, method="nyquist"):
    base = check_population(base, allow_empty=True, name="base", ports=True)
    if is_model_problem(base, added, grid):
        base = check_population(base, allow_empty=True, name="base")
    else:
        if method_entry(method).models_only:
            what = [f"{type(c).__name__} class" for c, _ in base if not isinstance(c, Inverter)]
            what += [] if isinstance(added, Inverter) else [f"added {type(added).__name__}"]
            what += [] if isinstance(grid, Grid) else [f"grid {type(grid).__name__}"]
            raise PVHostingError(f"method {method!r} needs model inverters (Inverter) on a Grid (R + sL); "
                             f"got {', '.join(what)}: use method='nyquist' for scans and networks")
        class_port(added, delay, name="added")
        check_grid(grid, ports=True)
    n_max = check_count("n_max", n_max)
    if n_max <= 0:
        raise PVHostingError(f"n_max must be positive, got {n_max!r}")
    check_delay_model(delay)
    feeders = check_feeders(feeders, len(base) + 1)
    method_entry(method).check_feeders(feeders)
    return base, n_max, feeders


def _nyquist_stability(loop_invs, grid, delay, count_rows, feeders=None):
    """Nyquist verdicts (bool array) for many count vectors over ``loop_invs``."""
    return ModelLoop(loop_invs, grid, delay, feeders).verdicts(count_rows)[-1]


def _classes(base, added, feeders):
    """Inverters, base counts and feeders of the loop: without feeders the base is
    merged and the added class joins an identical base class; with feeders each
    entry is its own class (its own feeder) and the added class comes last."""
    if feeders is None:
        merged = merge_population(base)
        invs = [inv for inv, _ in merged]
        if added not in invs:
            invs.append(added)
        counts = np.array([dict(merged).get(inv, 0.0) for inv in invs])
        return invs, counts, invs.index(added), None
    invs = [inv for inv, _ in base] + [added]
    counts = np.array([n for _, n in base] + [0.0])
    return invs, counts, len(invs) - 1, list(feeders)


def _verdicts(method, base, added, grid, delay, counts, options, feeders=None):
    """Stability (bool array) of ``base`` plus each of ``counts`` added inverters."""
    invs, base_vec, j, fd = _classes(base, added, feeders)
    rows = np.repeat(base_vec[None, :], len(counts), axis=0)
    rows[:, j] += counts
    if method_entry(method).batched:
        return _nyquist_stability(invs, grid, delay, rows, fd)
    return np.array([is_stable(list(zip(invs, row)), grid, method=method, delay=delay,
                               feeders=fd, **options).stable for row in rows])


def critical_counts(base: Population, added: ClassLike, grid: GridLike, method: str = "nyquist",
                    delay: str = "exact", n_max: float = N_MAX_DEFAULT, feeders: Feeders = None,
                    **options) -> Boundaries:
    """Counts of ``added`` inverters at which the plant's stability changes.

    Every method proposes the counts where a closed-loop pole pair of the
    aggregated loop reaches the imaginary axis (Nyquist: zeros of ``Im q``;
    poles and sampled: sign changes of the spectral abscissa or radius over
    the count). Nyquist is a batch of one of :func:`criteria.batch.solve_boundaries`
    (which side is stable follows from the closed-loop RHP poles at the start
    and the crossing direction of each pair); poles and sampled confirm each
    candidate by two verdicts of the same method, 0.005 inverters (or less, if
    candidates are closer) on either side. Classes unstable alone are reported in ``unstable_alone``, never as
    a boundary (module docstring): with the added class unstable alone the
    search stops at one inverter (beyond, its differential modes are
    unstable); with a base class of count above one unstable alone every
    count is unstable and nothing is searched.

    Parameters
    ----------
    base : sequence of (Inverter, count)
        The plant before the addition; may be empty (Table II).
    added : Inverter
        The class whose count grows from 0 to ``n_max``.
    grid : Grid
        Grid seen from the common bus.
    method : {"nyquist", "poles", "sampled"}
        See :data:`METHODS`.
    delay : str, default "exact"
        Delay model (``"poles"`` needs a Pade model; ``"sampled"`` needs
        ``"exact"``, it represents the delay itself).
    n_max : float, default 2000
        Largest count considered (the search limit,
        :data:`criteria.population.N_MAX_DEFAULT`), at most ``COUNT_MAX`` (1e6).
    feeders : sequence of (Grid or None), optional
        One per class: the base classes in the order given, then the added
        class last (``len(base) + 1``). Each is a series ``R + s L`` between
        that class and the bus, shared by its inverters. ``method="nyquist"``
        and ``"poles"`` represent them; ``"sampled"`` refuses them
        (ValueError).
    **options
        Passed to the method: ``Ts`` [s] and ``discretization`` for
        ``"sampled"``, ``u_grid_rms`` [V], ``f1`` [Hz] and ``tol`` for classes
        with a PLL; anything else is a ``TypeError`` (:mod:`criteria.options`).

    Returns
    -------
    Boundaries
        Sorted critical counts (accurate to better than 0.01) and the
        crossing frequency of each.
    """
    entry = method_entry(method)
    check_options("critical_counts", method, options, base, added)
    base, n_max, feeders = _check_common(base, added, grid, n_max, delay, feeders, method)
    if has_pll(list(base) + [(added, 1)]):
        return dq_critical_counts(base, added, grid, method, delay, n_max, feeders, **options)
    entry.check_delay(delay)
    if entry.batched:                                    # one code path: a batch of one
        return solve_boundaries([BoundaryProblem(base, added, grid, feeders, n_max)],
                                delay=delay).boundaries(0)
    alone, unstable_above, _ = unstable_alone(entry.alone, base, added, delay, options, feeders)
    common = dict(method=method, delay=delay, n_max=float(n_max))
    top = min(n_max, unstable_above)
    if top <= 0:                    # differential modes in the base, or two added from the first
        return Boundaries(counts=(), frequencies=(), stable_at_start=False, candidates=(),
                          unstable_alone=tuple(alone), unstable_above=unstable_above, **common)
    cands = sorted(entry.candidates(base, added, grid, delay, top, options, feeders))
    values = [c for c, _ in cands]
    edges = [0.0] + values + [top]
    probes = [min(1e-3, edges[1] / 2)]
    for k, c in enumerate(values):
        d = min(0.005, (c - edges[k]) / 3, (edges[k + 2] - c) / 3)
        probes += [c - d, c + d]
    stable = _verdicts(method, base, added, grid, delay, np.array(probes), options, feeders)
    keep = [k for k in range(len(cands)) if stable[1 + 2 * k] != stable[2 + 2 * k]]
    return Boundaries(counts=tuple(float(cands[k][0]) for k in keep),
                      frequencies=tuple(float(cands[k][1]) for k in keep),
                      stable_at_start=bool(stable[0]), candidates=tuple(values),
                      unstable_alone=tuple(alone), unstable_above=unstable_above, **common)


def _first_integer_above(x: float) -> int:
    """Smallest integer count strictly above the boundary ``x`` (a count within
    1e-9 of a boundary sits on it: marginal, so unstable)."""
    return int(np.floor(x + 1e-9)) + 1


def _last_integer_below(x: float) -> int:
    """Largest integer count strictly below the boundary ``x`` (same tolerance)."""
    return int(np.ceil(x - 1e-9)) - 1


def stable_counts(base: Population, added: ClassLike, grid: GridLike, method: str = "nyquist",
                  delay: str = "exact", n_max: float = N_MAX_DEFAULT, feeders: Feeders = None,
                  margin: float | None = None, **options) -> StableRanges:
    """Integer ranges of ``added`` counts that keep the plant stable, as the paper
    prints them (Tables II-IV), from :func:`critical_counts` (same parameters;
    ``feeders``: the base classes in order, then the added class; a class or the
    grid may be a scan or another port with ``method="nyquist"``).

    ``margin`` [-], optional: keep only the stable counts whose modulus margin
    ``min_f sigma_min(I + L)`` (``|1 + L|`` for one port) is at least ``margin``,
    the modulus margin of :func:`criteria.margins.margins` (a model's criterion
    grid with its minimum refined, a scan's samples), evaluated at every stable
    integer count at once. ``N = 0`` with an empty base has no loop (margin 1).

    Between consecutive boundaries ``c_i < c_{i+1}`` of a stable stretch the
    stable counts are the integers strictly inside; a count equal to a
    boundary (to 1e-9) is counted as unstable (marginal). The last stretch
    ends at ``n_max`` or at ``unstable_above`` (both included). When the
    added class is unstable alone, ``N -> 0+`` is unstable (its own RHP
    poles) but ``N = 0`` is the base alone, judged by its own verdict (an
    empty base counts as stable).
    """
    check_options("stable_counts", method, options, base, added)
    b = critical_counts(base, added, grid, method=method, delay=delay, n_max=n_max,
                        feeders=feeders, **options)
    ranges = _integer_ranges(b)
    undecided = _undecided_integers(b)
    if any(a.role == "added" for a in b.unstable_alone) and not b.stable_at_start \
            and b.unstable_above > 0:
        base = check_population(base, allow_empty=True, name="base", ports=True)
        fd = check_feeders(feeders, len(base) + 1)
        if not any(n > 0 for _, n in base):
            base_ok = True
        elif is_model_problem(base, added, grid) and not b.method.endswith("(dq)"):
            base_ok = bool(_verdicts(method, check_population(base, allow_empty=True), added,
                                     grid, delay, np.zeros(1), options, fd)[0])
        else:
            base_ok = bool(is_stable(list(base), grid, delay=delay,
                                     feeders=None if fd is None else fd[:-1]).stable)
        if base_ok:
            ranges = ([(0, ranges[0][1])] + ranges[1:] if ranges and ranges[0][0] == 1
                      else [(0, 0)] + ranges)
    if margin is not None and b.method.endswith("(dq)"):
        raise PVHostingError("margin= is not available for classes with a PLL (dq models); "
                         "use criteria.dq.dq_verdict's closest_approach per count")
    if margin is not None:
        margin = check_real("margin", margin, "-")
        if not np.isfinite(margin) or margin <= 0:
            raise PVHostingError(f"margin must be a positive modulus margin [-], got {margin!r}")
        ranges = _margin_ranges(ranges, base, added, grid, delay, feeders, margin)
    ranges = _without(ranges, undecided)
    return StableRanges(ranges=tuple(ranges), boundaries=b, margin=margin,
                        undecided=tuple(undecided))


def _undecided_integers(b: Boundaries) -> list:
    """Integer ranges of counts inside ``b.undecided`` (the last interval's top end,
    the search top, included)."""
    top = int(np.floor(min(b.n_max, b.unstable_above, b.feasible_up_to) + 1e-9))
    out = []
    for lo, hi in b.undecided:
        first = int(np.floor(lo)) + 1
        last = min(top, int(np.floor(hi)) if hi >= top else int(np.ceil(hi)) - 1)
        if first <= last:
            if out and first <= out[-1][1] + 1:
                out[-1] = (out[-1][0], max(out[-1][1], last))
            else:
                out.append((first, last))
    return out


def _without(ranges, holes) -> list:
    """Integer ``ranges`` minus the integer ranges ``holes``."""
    out = []
    for lo, hi in ranges:
        pieces = [(lo, hi)]
        for a, b in holes:
            nxt = []
            for x, y in pieces:
                if b < x or a > y:
                    nxt.append((x, y))
                    continue
                if x < a:
                    nxt.append((x, a - 1))
                if b < y:
                    nxt.append((b + 1, y))
            pieces = nxt
        out += pieces
    return out


def modulus_margins(base, added, grid, counts, delay: str = "exact", feeders=None) -> np.ndarray:
    """Modulus margin ``min_f sigma_min(I + L)`` [-] of ``base`` plus each of ``counts``
    (> 0) added inverters, as :func:`criteria.margins.margins` computes it for each
    population, for all counts at once (model grid and local refinement of the
    minimum, or the scans' samples)."""
    base = check_population(base, allow_empty=True, name="base", ports=True)
    counts = np.asarray(counts, dtype=float)
    fd = check_feeders(feeders, len(base) + 1)
    keep = [k for k, (_, n) in enumerate(base) if n > 0]
    classes = [base[k][0] for k in keep] + [added]
    fdk = None if fd is None else [fd[k] for k in keep] + [fd[-1]]
    rows = np.zeros((counts.size, len(classes)))
    rows[:, :-1] = [base[k][1] for k in keep]
    rows[:, -1] = counts
    ports = [class_port(c, delay) for c in classes]
    gp = check_grid(grid, ports=True)
    limited = is_band_limited(gp) or any(is_band_limited(p) for p in ports)
    frequency = None
    if not limited:
        frequency = base_omega([ft for p in ports + [gp] for ft in p.features()], 1e5)[1:] / TWO_PI
    loop = BandLoop(classes, grid, delay, fdk, frequency)

    def sigma(lp, r):
        L = lp.return_ratio(r)
        if L.shape[-1] == 1:
            return np.abs(1 + L[..., 0, 0])
        return np.linalg.svd(np.eye(L.shape[-1]) + L, compute_uv=False)[..., -1]

    f = loop.frequency
    out, arg = np.empty(counts.size), np.empty(counts.size, dtype=int)
    step = max(1, 2_000_000 // f.size)
    for lo in range(0, counts.size, step):
        sg = sigma(loop, rows[lo:lo + step])
        arg[lo:lo + step] = np.argmin(sg, axis=1)
        out[lo:lo + step] = sg[np.arange(sg.shape[0]), arg[lo:lo + step]]
    if not limited:                               # refine each minimum as margins() does
        inner = (arg > 0) & (arg < f.size - 1)
        for i in np.unique(arg[inner]):
            sel = np.flatnonzero(inner & (arg == i))
            fine = BandLoop(classes, grid, delay, fdk, np.linspace(f[i - 1], f[i + 1], 401))
            out[sel] = np.minimum(out[sel], sigma(fine, rows[sel]).min(axis=1))
    return out


def _margin_ranges(ranges, base, added, grid, delay, feeders, margin) -> list:
    """The integers of ``ranges`` whose modulus margin is at least ``margin``."""
    n = np.array([k for lo, hi in ranges for k in range(lo, hi + 1)], dtype=int)
    ok = np.zeros(n.size, dtype=bool)
    pos = n > 0
    if pos.any():
        ok[pos] = modulus_margins(base, added, grid, n[pos], delay, feeders) >= margin
    if (~pos).any():                              # N = 0: the base alone
        base_pop = check_population(base, allow_empty=True, name="base", ports=True)
        if any(c > 0 for _, c in base_pop):
            fd = check_feeders(feeders, len(base_pop) + 1)
            ok[~pos] = margins(list(base_pop), grid, delay=delay,
                                feeders=None if fd is None else fd[:-1]).modulus_margin >= margin
        else:
            ok[~pos] = 1.0 >= margin              # no loop: sigma_min(I) = 1
    good = n[ok]
    out = []
    for k in good:
        if out and k == out[-1][1] + 1:
            out[-1] = (out[-1][0], int(k))
        else:
            out.append((int(k), int(k)))
    return out


def _integer_ranges(b: Boundaries) -> list:
    """Integer stable ranges from the boundaries (:func:`stable_counts`)."""
    top = min(b.n_max, b.unstable_above, b.feasible_up_to)
    edges = [0.0] + list(b.counts) + [top]
    ranges = []
    stable = b.stable_at_start                  # alternates at each boundary
    for k, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        if stable:
            first = 0 if k == 0 else _first_integer_above(lo)
            last = int(np.floor(top + 1e-9)) if k == len(edges) - 2 else _last_integer_below(hi)
            if first <= last:
                ranges.append((first, last))
        stable = not stable
    return ranges


def _delay_phase(delay: str):
    """Unwrapped phase of the delay model on the axis as a function of x = w Td (an array),
    and its limit as x grows (None: unbounded, the exact delay's ``-x``)."""
    if delay == "exact":
        return lambda x: -x, None
    m = pade_order(delay)
    _, den = pade_coefficients(m)
    roots = np.roots(den[::-1])                        # LHP roots of den(x)

    def phase(x):                                      # num(jx) = conj(den(jx))
        return (-2 * np.sum(np.angle(1j * np.asarray(x)[..., None] - roots), axis=-1)
                + 2 * np.sum(np.angle(-roots)))
    return phase, m * np.pi


def _nyquist_delay_candidates(inv: Inverter, delay: str):
    """``(Td, f)`` at which the inverter alone has a pole pair on the axis: the
    frequencies where ``|P0| = |P1|`` (all brackets of a dense scan solved at once), and
    at each the delays whose phase equals that of ``-P0/P1`` (the exact delay's in closed
    form, a Pade model's by the same root finder)."""
    w = TWO_PI * np.geomspace(1.0, 1e7, 20000)
    P0, P1 = characteristic_parts(inv, 1j * w)
    g = np.log(np.abs(P0)) - np.log(np.abs(P1))
    phase, span = _delay_phase(delay)
    i = np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]
    if not i.size:
        return []

    def gg(k, x):
        a, b = characteristic_parts(inv, 1j * x)
        return np.log(np.abs(a)) - np.log(np.abs(b))
    wc = illinois(gg, w[i], w[i + 1], ga=g[i], gb=g[i + 1])
    a, b = characteristic_parts(inv, 1j * wc)
    theta = np.angle(-a / b)                           # D(j wc Td) must equal -P0/P1
    k = np.arange(50)
    target = theta[:, None] - TWO_PI * k[None, :]      # phase(x) = target, phase decreasing
    keep = (target < 0) & ((span is None) | (target > -(span or 0.0)))
    ci, ki = np.nonzero(keep)
    t = target[ci, ki]
    if span is None:
        x = -t
    else:
        lo, hi = np.zeros(t.size), np.full(t.size, 1e6)
        x = illinois(lambda j, v: phase(v) - t[j], lo, hi, ga=-t, gb=phase(hi) - t)
    return sorted(zip((x / wc[ci]).tolist(), (wc[ci] / TWO_PI).tolist()))


def delay_limit(inverter: Inverter, method: str = "nyquist", delay: str = "exact",
                **options) -> DelayLimit:
    """The largest total delay ``Td`` for which ``inverter`` alone stays stable (eq. 11).

    Parameters
    ----------
    inverter : Inverter
        Its ``Td`` is ignored; ``LT`` is included (stiff bus behind it).
    method : {"nyquist", "poles", "sampled"}
    delay : str, default "exact"

    Returns
    -------
    DelayLimit
    """
    entry = method_entry(method)
    if not isinstance(inverter, Inverter):
        raise PVHostingError(f"inverter must be an Inverter, got {type(inverter).__name__}")
    check_delay_model(delay)
    if entry.delay_limit is not None:
        entry.check_delay(delay)
        kw = options if entry.delays == "exact" else dict(delay=delay, **options)
        Td, f = entry.delay_limit(inverter, **kw)
        return DelayLimit(Td=float(Td), frequency=float(f), method=method, delay=delay)
    if not alone_verdict(inverter.with_delay(0.0), delay).stable:
        raise PVHostingError("the inverter is unstable alone already at Td = 0; no delay limit")
    for Td, f in _nyquist_delay_candidates(inverter, delay):
        before = alone_verdict(inverter.with_delay(Td * (1 - 1e-6)), delay).stable
        after = alone_verdict(inverter.with_delay(Td * (1 + 1e-6)), delay).stable
        if before and not after:
            return DelayLimit(Td=float(Td), frequency=float(f), method=method, delay=delay)
    raise PVHostingError("no delay limit found below the searched range (the inverter stays stable)")
