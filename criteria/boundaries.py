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

from dataclasses import dataclass

import numpy as np

from impedance import Grid, Inverter, norton
from impedance.delay import check_delay_model, pade_coefficients, pade_order
from impedance.norton_model import characteristic_parts, grid_impedance
from impedance.checks import check_real

from .batch import is_model_problem
from .nyquist import _Loop, alone_verdict, class_features, class_port, merge_population
from .options import check_options
from .population import N_MAX_DEFAULT, check_count, check_feeders, check_grid, check_population
from .winding import base_omega, phase_change
from impedance.errors import PVHostingError

__all__ = ["Boundaries", "StableRanges", "DelayLimit", "AloneInstability", "critical_counts",
           "stable_counts", "modulus_margins", "delay_limit", "METHODS"]

TWO_PI = 2 * np.pi

#: Why method 'sampled' refuses class feeders.
SAMPLED_FEEDERS = ("method 'sampled' cannot represent class feeders: its sampled-data model has "
                   "every class directly on the bus, and feeders with nonzero L or R were given; "
                   "use method='nyquist' or method='poles' for feeders")

#: Stability methods: name -> what it is.
METHODS = {
    "nyquist": "impedance-ratio Nyquist of Z_g * sum N_k Y_pv,k (any delay model)",
    "poles": "closed-loop poles of the state-space model (Pade delay models only)",
    "sampled": "eigenvalues of the exact sampled-data one-period transition matrix",
}


def check_method(method: str) -> str:
    if method not in METHODS:
        raise PVHostingError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    return method


@dataclass(frozen=True)
class AloneInstability:
    """A class that is unstable alone on a stiff bus (beyond eq. 11's delay limit).

    Attributes
    ----------
    Td : float
        Delay of that class [s].
    frequency : float
        Frequency of its unstable mode alone on a stiff bus [Hz] (``nan``
        only if it could not be located).
    criterion : str
        How it was judged, e.g. ``"nyquist (exact delay)"``, ``"poles (pade2)"``,
        ``"sampled (exact, Ts=50 us)"``.
    role : str
        ``"base"`` or ``"added"``.
    count : float or None
        The class's count in the base (``None`` for the added class).
    label : str or None
        What names a class without a delay (a scan): a file name or a label,
        e.g. ``"inverter.csv"``; ``None`` if there is none.
    """
    Td: float
    frequency: float
    criterion: str
    role: str
    count: float | None = None
    label: str | None = None

    def describe(self) -> str:
        """E.g. ``"the added class (90 us) is unstable alone (mode at 3297 Hz, nyquist
        (exact delay))"``; a class of unknown delay (a scan) is named ``"scanned class
        LABEL"``."""
        if np.isfinite(self.Td):
            td = f"{self.Td * 1e6:.4g} us"
        else:
            td = "scanned class" + (f" {self.label}" if self.label else "")
        if self.role == "added":
            who = f"the added class ({td})"
        else:
            who = f"a base class ({td}" + ("" if self.count is None else
                                          f", {self.count:g} inverters") + ")"
        mode = f"mode at {self.frequency:.0f} Hz, " if np.isfinite(self.frequency) else \
            "mode frequency unknown, "
        return f"{who} is unstable alone ({mode}{self.criterion})"


@dataclass(frozen=True)
class Boundaries:
    """Counts of the added class at which stability changes, with evidence.

    Behaves as the sorted tuple of counts (``list(b)``, ``b[0]``, ``len(b)``).

    Attributes
    ----------
    counts : tuple of float
        Critical counts, sorted.
    frequencies : tuple of float
        Frequency of the closed-loop pole pair on the imaginary axis at each
        boundary [Hz].
    stable_at_start : bool
        Verdict just above zero added inverters.
    candidates : tuple of float
        Every count where a pole touches the axis, including ones that do not
        change stability (a pole touching and leaving).
    method, delay : str
    n_max : float
    note : str
        Why the problem could not be judged, when it could not (then
        ``counts`` is empty and ``stable_at_start`` is meaningless).
    unstable_alone : tuple of AloneInstability
        The classes present that are unstable alone (base classes with a
        positive count, and the added class).
    unstable_above : float
        Count above which the plant is unstable whatever the aggregated loop
        does (differential modes of a class unstable alone): ``inf`` if none,
        1 (or less, if the base holds the same inverter) for an added class
        unstable alone, 0 when a base class of count above one is (then every
        count is unstable and ``stable_at_start`` is False). ``counts`` lie
        at or below it.
    band : tuple of float or None
        ``(f_min, f_max)`` [Hz] of the samples that judged a band-limited
        problem (a scanned class or grid); ``None`` for models (whole axis).
    assumptions : tuple of str
        What a band-limited result takes for granted (scanned classes stable on
        their own, ``P = 0``, unless given; no crossing outside the band; how
        the counts were found).
    channels : tuple of str
        Classes with a PLL (:func:`criteria.dq.dq_critical_counts`): the channel of
        the critical mode at each boundary, ``"d"``, ``"q"`` or ``"symmetric"``
        (then ``frequencies`` are in the dq frame); empty otherwise.
    feasible_up_to : float
        Largest count whose power flow exists (classes with a PLL); above it the
        set-points cannot be supplied and no count is stable. ``inf`` when every
        count up to ``n_max`` is feasible (and for the paper's model, which has
        no operating point).
    undecided : tuple of (float, float)
        Count intervals ``(lo, hi)`` where the data do not decide (a scan that
        does not resolve the loci near -1 there, an axis pole the data cannot
        pass, too few samples); every verdict of these counts is undecided,
        whatever side of a boundary they lie on. Empty for models.
    undecided_reasons : tuple of str
        Why, one per interval of ``undecided``, with the band to rescan.
    within_band : bool
        A verdict holds within ``band`` only: a locus ends outside the unit
        circle at a band edge where the data do not show it settling.
    assumes_P0 : bool
        A scanned class or grid of unknown open-loop RHP pole count was taken
        as stable on its own (``P = 0``).
    frame : str
        ``"dq"`` when the crossing ``frequencies`` are in the dq frame (dq
        scans: a stationary-frame crossing at ``f`` appears at ``|f - f1|``).
    """
    counts: tuple
    frequencies: tuple
    stable_at_start: bool
    candidates: tuple
    method: str
    delay: str
    n_max: float
    note: str = ""
    unstable_alone: tuple = ()
    unstable_above: float = float("inf")
    band: tuple | None = None
    assumptions: tuple = ()
    channels: tuple = ()
    feasible_up_to: float = float("inf")
    undecided: tuple = ()
    undecided_reasons: tuple = ()
    within_band: bool = False
    assumes_P0: bool = False
    frame: str = "siso"

    @property
    def decided(self) -> bool:
        """True when the data decide every count in ``0 < N <= n_max``."""
        return not self.undecided

    def __iter__(self):
        return iter(self.counts)

    def __len__(self):
        return len(self.counts)

    def __getitem__(self, i):
        return self.counts[i]


def _check_common(base, added, grid, n_max, delay, feeders=None, method="nyquist"):
    base = check_population(base, allow_empty=True, name="base", ports=True)
    if is_model_problem(base, added, grid):
        base = check_population(base, allow_empty=True, name="base")
    else:
        if method != "nyquist":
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
    if feeders is not None and method == "sampled":
        raise PVHostingError(SAMPLED_FEEDERS)
    return base, n_max, feeders


def _q_crossings(base, added, grid, delay, n_max, feeders=None):
    """All (count, frequency [Hz]) with 0 < count <= n_max where a pole is on the axis."""
    invs = [inv for inv, _ in base] + [added]
    omega0 = base_omega(class_features(invs), 1e6)[1:]   # q is undefined at w = 0 when R = 0
    fd = feeders if feeders is not None else [Grid(L=0.0)] * len(invs)

    def bus_admittance(s):                               # S_B of the module docstring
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
    # a zero of Im q with Re q in (0, n_max]; sign changes through infinity (|q| huge
    # on both sides) or far outside the range are skipped before refining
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


def _bisect(g, a, b, iters: int = 60):
    """Vectorized Illinois (modified regula falsi) for sign changes of ``g`` on
    the brackets ``[a, b]``; the bracket always shrinks, so it cannot diverge."""
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    ga, gb = g(a), g(b)
    side = np.zeros(a.shape, dtype=int)
    for _ in range(iters):
        with np.errstate(divide="ignore", invalid="ignore"):
            m = (a * gb - b * ga) / (gb - ga)
        bad = ~np.isfinite(m) | (m <= np.minimum(a, b)) | (m >= np.maximum(a, b))
        m = np.where(bad, 0.5 * (a + b), m)
        gm = g(m)
        left = np.sign(gm) == np.sign(ga)          # root in [m, b]
        a = np.where(left, m, a)
        ga = np.where(left, gm, ga)
        b = np.where(left, b, m)
        gb = np.where(left, gb, gm)
        # Illinois: halve the function value at an end that stays twice in a row
        gb = np.where(left & (side == 1), 0.5 * gb, gb)
        ga = np.where(~left & (side == -1), 0.5 * ga, ga)
        side = np.where(left, 1, -1)
        if np.all((np.abs(b - a) <= 1e-14 * np.abs(b)) | (gm == 0)):
            break
    return np.where(np.abs(ga) < np.abs(gb), a, b)


def _nyquist_stability(loop_invs, grid, delay, count_rows, feeders=None):
    """Nyquist verdicts (bool array) for many count vectors over ``loop_invs``."""
    return _Loop(loop_invs, grid, delay, feeders).verdicts(count_rows)[-1]


def _candidates(method, base, added, grid, delay, n_max, options, feeders=None):
    """(count, frequency [Hz]) where the method sees a pole pair on the axis."""
    if method == "nyquist":
        return _q_crossings(base, added, grid, delay, n_max, feeders)
    if method == "poles":
        from .poles import pole_critical_counts
        return list(pole_critical_counts(base, added, grid, delay=delay, n_max=n_max,
                                         feeders=feeders))
    from .sampled import sampled_critical_counts
    return list(sampled_critical_counts(base, added, grid, n_max=n_max, **options))


def _sampled_period(options):
    from impedance.sampled import sampling_period
    return sampling_period(options.get("Ts"))


def _alone_instability(method, inv, delay, options, role, count=None):
    """``AloneInstability`` of ``inv`` alone on a stiff bus by the method's own model,
    or None if it is stable."""
    if method == "nyquist":
        a = alone_verdict(inv, delay)
        if a.stable:
            return None
        return AloneInstability(Td=inv.Td, frequency=a.mode_frequency,
                                criterion=f"nyquist ({delay} delay)", role=role, count=count)
    if method == "poles":
        from .poles import alone_poles
        p = alone_poles(inv, delay)[0]
        if p.real < 0:
            return None
        return AloneInstability(Td=inv.Td, frequency=float(abs(p.imag) / TWO_PI),
                                criterion=f"poles ({delay})", role=role, count=count)
    from .sampled import alone_eigenvalues
    Ts = _sampled_period(options)
    ev = alone_eigenvalues(inv, Ts, options.get("discretization", "tustin_prewarp"))
    z = ev[np.argmax(np.abs(ev))]
    if abs(z) < 1:
        return None
    return AloneInstability(Td=inv.Td, frequency=float(abs(np.angle(z)) / (TWO_PI * Ts)),
                            criterion=f"sampled (exact, Ts={Ts * 1e6:g} us)", role=role,
                            count=count)


def _unstable_alone(method, base, added, delay, options, feeders):
    """``(records, unstable_above, present classes)`` of the classes unstable alone
    (module docstring): a base class of count above one makes every count unstable
    (``unstable_above = 0``, the added class is not judged); an added class makes
    every count above one unstable (``1 -`` the count of an identical base class,
    no feeders)."""
    present = merge_population(base) if feeders is None else \
        tuple((inv, n) for inv, n in base if n > 0)
    recs = [r for r in (_alone_instability(method, inv, delay, options, "base", n)
                        for inv, n in present) if r is not None]
    if any(r.count > 1 for r in recs):                   # differential modes in the base
        return tuple(recs), 0.0, present
    above = float("inf")
    rec = _alone_instability(method, added, delay, options, "added")
    if rec is not None:
        recs.append(rec)
        same = dict(present).get(added, 0.0) if feeders is None else 0.0
        above = max(0.0, 1.0 - same)                     # the added inverters' own class
    return tuple(recs), above, present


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
    if method == "nyquist":
        return _nyquist_stability(invs, grid, delay, rows, fd)
    from .stability import is_stable
    return np.array([is_stable(list(zip(invs, row)), grid, method=method, delay=delay,
                               feeders=fd, **options).stable for row in rows])


def critical_counts(base, added: Inverter, grid: Grid, method: str = "nyquist",
                    delay: str = "exact", n_max: float = N_MAX_DEFAULT, feeders=None,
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
    check_method(method)
    check_options("critical_counts", method, options, base, added)
    base, n_max, feeders = _check_common(base, added, grid, n_max, delay, feeders, method)
    from .dq import dq_critical_counts, has_pll
    if has_pll(list(base) + [(added, 1)]):
        return dq_critical_counts(base, added, grid, method, delay, n_max, feeders, **options)
    if method == "poles":
        from impedance.statespace import rational_delay_order
        rational_delay_order(delay)
    if method == "sampled" and delay != "exact":
        raise PVHostingError(f"method 'sampled' represents the delay exactly; delay must be "
                         f"'exact', got {delay!r}")
    if method == "nyquist":                              # one code path: a batch of one
        from .batch import BoundaryProblem, solve_boundaries
        return solve_boundaries([BoundaryProblem(base, added, grid, feeders, n_max)],
                                delay=delay).boundaries(0)
    alone, unstable_above, _ = _unstable_alone(method, base, added, delay, options, feeders)
    common = dict(method=method, delay=delay, n_max=float(n_max))
    top = min(n_max, unstable_above)
    if top <= 0:                    # differential modes in the base, or two added from the first
        return Boundaries(counts=(), frequencies=(), stable_at_start=False, candidates=(),
                          unstable_alone=tuple(alone), unstable_above=unstable_above, **common)
    cands = sorted(_candidates(method, base, added, grid, delay, top, options, feeders))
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


@dataclass(frozen=True)
class StableRanges:
    """Integer counts of the added class for which the plant is stable.

    Attributes
    ----------
    ranges : tuple of (int, int)
        Inclusive integer ranges of stable counts, within 0..n_max (never
        above ``boundaries.unstable_above``); with ``margin``, only those that
        also hold the modulus margin.
    boundaries : Boundaries
        The critical counts they come from.
    """
    ranges: tuple
    boundaries: Boundaries
    margin: float | None = None
    undecided: tuple = ()

    @property
    def decided(self) -> bool:
        """True when no integer count in ``0..n_max`` is undecided."""
        return not self.undecided

    def headline(self, symbol: str = "N") -> str:
        """One line for a report or the command line: ``"stable for N <= 18 or ..."``,
        ``"undecided for 19 <= N <= 700: ..."``, ``"stable within 300-20000 Hz for ..."``,
        with ``"(P = 0 assumed for a scan of unknown open-loop RHP poles)"`` when so."""
        b = self.boundaries
        trivial = all(r == (0, 0) for r in self.ranges) and self.undecided
        if trivial:                      # nothing decided but the plant without the class
            why = _reason_for(b, self.undecided[0])
            text = "undecided for " + " or ".join(
                f"{symbol} = {lo}" if lo == hi else f"{lo} <= {symbol} <= {hi}"
                for lo, hi in self.undecided) + f": {why}"
        else:
            text = self.describe(symbol)
        if self.ranges and not trivial:
            lead = "stable"
            if b.within_band and b.band:
                lead += f" within {b.band[0]:.6g}-{b.band[1]:.6g} Hz"
            text = f"{lead} for {text}"
        elif b.within_band and b.band and not trivial:
            text += f" (within {b.band[0]:.6g}-{b.band[1]:.6g} Hz)"
        if b.assumes_P0:
            text += " (P = 0 assumed: a scan of unknown open-loop RHP poles is taken as stable alone)"
        return text

    def describe(self, symbol: str = "N") -> str:
        """Plain text, e.g. ``"N <= 18 or N >= 700 (boundaries 18.04 @ 209 Hz, ...)"``, or
        ``"N = 1; unstable at every N >= 2: the added class (90 us) is unstable alone
        (mode at 3297 Hz, nyquist (exact delay))"``."""
        b = self.boundaries
        n_max = int(np.floor(b.n_max))
        parts = []
        for lo, hi in self.ranges:
            if lo == hi:
                parts.append(f"{symbol} = {lo}")
            elif lo == 0 and hi == n_max:
                parts.append(f"all {symbol} <= {n_max}")
            elif lo == 0:
                parts.append(f"{symbol} <= {hi}")
            elif hi == n_max:
                parts.append(f"{symbol} >= {lo}")
            else:
                parts.append(f"{lo} <= {symbol} <= {hi}")
        fatal_base = [a for a in b.unstable_alone if a.role == "base" and a.count > 1]
        added = [a for a in b.unstable_alone if a.role == "added"]
        if fatal_base:
            why = "; ".join(a.describe() for a in fatal_base)
            return (f"unstable at every {symbol} in 0..{n_max}: {why}, and its differential "
                    "modes see a stiff bus")
        text = " or ".join(parts) if parts else None
        if added:
            first = max((hi for _, hi in self.ranges), default=-1) + 1
            if first <= n_max:
                text = (text + "; " if text else "") + \
                    f"unstable at every {symbol} >= {first}: {added[0].describe()}"
        if text is None:
            text = f"no stable {symbol} in 0..{n_max}"
        if b.feasible_up_to < b.n_max:
            text += (f"; infeasible above {symbol} = {b.feasible_up_to:.4g} (no power-flow "
                     "solution at the set-points)")
        if self.margin is not None:
            text += f" holding modulus margin >= {self.margin:g}"
        if self.undecided:
            why = _reason_for(b, self.undecided[0])
            und = " or ".join(f"{symbol} = {lo}" if lo == hi else f"{lo} <= {symbol} <= {hi}"
                              for lo, hi in self.undecided)
            text = (f"undecided for {und}: {why}" if text.startswith("no stable")
                    else f"{text}; undecided for {und}: {why}")
        if b.counts and b.channels:                  # dq classes: dq-frame mode, channel
            text += " (boundaries " + ", ".join(
                f"{c:.2f} @ {f:.1f} Hz dq, {ch}" for c, f, ch in
                zip(b.counts, b.frequencies, b.channels)) + ")"
        elif b.counts:
            dq = " dq" if b.frame == "dq" else ""
            text += " (boundaries " + ", ".join(
                f"{c:.2f} @ {f:.1f} Hz{dq}" for c, f in zip(b.counts, b.frequencies)) + ")"
        return text


def _reason_for(b: Boundaries, integers) -> str:
    """The reason of the undecided interval of ``b`` that holds the integer range."""
    lo, hi = integers
    for (a, c), why in zip(b.undecided, b.undecided_reasons):
        if a < hi and lo <= c:
            return why or "the data do not decide"
    return b.undecided_reasons[0] if b.undecided_reasons else "the data do not decide"


def _first_integer_above(x: float) -> int:
    """Smallest integer count strictly above the boundary ``x`` (a count within
    1e-9 of a boundary sits on it: marginal, so unstable)."""
    return int(np.floor(x + 1e-9)) + 1


def _last_integer_below(x: float) -> int:
    """Largest integer count strictly below the boundary ``x`` (same tolerance)."""
    return int(np.ceil(x - 1e-9)) - 1


def stable_counts(base, added: Inverter, grid: Grid, method: str = "nyquist",
                  delay: str = "exact", n_max: float = N_MAX_DEFAULT, feeders=None,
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
            from .stability import is_stable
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
    from .bandlimited import BandLoop
    from .nyquist import is_band_limited
    from .winding import base_omega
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
            from .margins import margins as _margins
            fd = check_feeders(feeders, len(base_pop) + 1)
            ok[~pos] = _margins(list(base_pop), grid, delay=delay,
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


@dataclass(frozen=True)
class DelayLimit:
    """Largest total delay for which an inverter alone on a stiff bus stays stable.

    Attributes
    ----------
    Td : float
        The limit [s] (eq. 11 of the paper: 85.5 us).
    frequency : float
        Frequency of the pole pair crossing the axis there [Hz].
    method, delay : str
    """
    Td: float
    frequency: float
    method: str
    delay: str


def _delay_phase(delay: str):
    """Unwrapped phase of the delay model on the axis as a function of x = w Td."""
    if delay == "exact":
        return lambda x: -x, np.inf
    m = pade_order(delay)
    _, den = pade_coefficients(m)
    roots = np.roots(den[::-1])                        # LHP roots of den(x)

    def phase(x):                                      # num(jx) = conj(den(jx))
        return -2 * np.sum(np.angle(1j * x - roots)) + 2 * np.sum(np.angle(-roots))
    return phase, m * np.pi


def _nyquist_delay_candidates(inv: Inverter, delay: str):
    from scipy.optimize import brentq  # scipy where it is used: ``import criteria`` stays quick
    w = TWO_PI * np.geomspace(1.0, 1e7, 20000)
    P0, P1 = characteristic_parts(inv, 1j * w)
    g = np.log(np.abs(P0)) - np.log(np.abs(P1))
    phase, span = _delay_phase(delay)
    out = []
    for i in np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]:
        def gg(x):
            a, b = characteristic_parts(inv, np.array([1j * x]))
            return float(np.log(abs(a[0])) - np.log(abs(b[0])))
        wc = brentq(gg, w[i], w[i + 1], xtol=1e-12 * w[i + 1])
        a, b = characteristic_parts(inv, np.array([1j * wc]))
        theta = float(np.angle(-a[0] / b[0]))          # D(j wc Td) must equal -P0/P1
        for k in range(0, 50):
            target = theta - TWO_PI * k                # phase(x) = target, phase decreasing
            if target >= 0:
                continue
            if target <= -span:
                break
            x = brentq(lambda x: phase(x) - target, 0.0, 1e3 if np.isinf(span) else 1e6)
            out.append((x / wc, wc / TWO_PI))
    return sorted(out)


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
    check_method(method)
    if not isinstance(inverter, Inverter):
        raise PVHostingError(f"inverter must be an Inverter, got {type(inverter).__name__}")
    check_delay_model(delay)
    if method == "poles":
        from .poles import pole_delay_limit
        Td, f = pole_delay_limit(inverter, delay=delay)
        return DelayLimit(Td=float(Td), frequency=float(f), method=method, delay=delay)
    if method == "sampled":
        if delay != "exact":
            raise PVHostingError(f"method 'sampled' represents the delay exactly; delay must be "
                             f"'exact', got {delay!r}")
        from .sampled import sampled_delay_limit
        Td, f = sampled_delay_limit(inverter, **options)
        return DelayLimit(Td=float(Td), frequency=float(f), method=method, delay=delay)
    if not alone_verdict(inverter.with_delay(0.0), delay).stable:
        raise PVHostingError("the inverter is unstable alone already at Td = 0; no delay limit")
    for Td, f in _nyquist_delay_candidates(inverter, delay):
        before = alone_verdict(inverter.with_delay(Td * (1 - 1e-6)), delay).stable
        after = alone_verdict(inverter.with_delay(Td * (1 + 1e-6)), delay).stable
        if before and not after:
            return DelayLimit(Td=float(Td), frequency=float(f), method=method, delay=delay)
    raise PVHostingError("no delay limit found below the searched range (the inverter stays stable)")
