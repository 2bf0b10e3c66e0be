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

Delay limit (eq. 11). The inverter alone has a root on the axis at ``j w``
when ``P0(j w) + D(j w Td) P1(j w) = 0`` (:func:`impedance.characteristic_parts`);
the delay model is all-pass on the axis, so ``|P0| = |P1|`` fixes ``w`` and
the phase of ``D`` fixes ``Td``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from impedance import Grid, Inverter, characteristic_parts, check_delay_model, grid_impedance
from impedance import norton, pade_coefficients, pade_order

from .nyquist import _Loop, alone_verdict, class_features, merge_population
from .population import check_count, check_population
from .winding import base_omega, phase_change

__all__ = ["Boundaries", "StableRanges", "DelayLimit", "critical_counts", "stable_counts",
           "delay_limit", "METHODS"]

TWO_PI = 2 * np.pi

#: Stability methods: name -> what it is.
METHODS = {
    "nyquist": "impedance-ratio Nyquist of Z_g * sum N_k Y_pv,k (any delay model)",
    "poles": "closed-loop poles of the state-space model (Pade delay models only)",
    "sampled": "eigenvalues of the exact sampled-data one-period transition matrix",
}


def check_method(method: str) -> str:
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    return method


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
    """
    counts: tuple
    frequencies: tuple
    stable_at_start: bool
    candidates: tuple
    method: str
    delay: str
    n_max: float
    note: str = ""

    def __iter__(self):
        return iter(self.counts)

    def __len__(self):
        return len(self.counts)

    def __getitem__(self, i):
        return self.counts[i]


def _check_common(base, added, grid, n_max, delay):
    base = check_population(base, allow_empty=True, name="base")
    if not isinstance(added, Inverter):
        raise ValueError(f"added must be an Inverter, got {type(added).__name__}")
    if not isinstance(grid, Grid):
        raise ValueError(f"grid must be a Grid, got {type(grid).__name__}")
    n_max = check_count("n_max", n_max)
    if n_max <= 0:
        raise ValueError(f"n_max must be positive, got {n_max!r}")
    check_delay_model(delay)
    return base, n_max


def _q_crossings(base, added, grid, delay, n_max):
    """All (count, frequency [Hz]) with 0 < count <= n_max where a pole is on the axis."""
    invs = [inv for inv, _ in base] + [added]
    omega0 = base_omega(class_features(invs), 1e6)[1:]   # q is undefined at w = 0 when R = 0

    def A(w):
        s = 1j * np.asarray(w, dtype=float)
        return grid_impedance(grid, s) * norton(added, s, delay).Y_pv

    def one_plus_B(w):
        s = 1j * np.asarray(w, dtype=float)
        total = sum((n * norton(inv, s, delay).Y_pv for inv, n in base), np.zeros_like(s))
        return 1.0 + grid_impedance(grid, s) * total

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


def _nyquist_stability(loop_invs, grid, delay, count_rows):
    """Nyquist verdicts (bool array) for many count vectors over ``loop_invs``."""
    return _Loop(loop_invs, grid, delay).verdicts(count_rows)[-1]


def _candidates(method, base, added, grid, delay, n_max, options):
    """(count, frequency [Hz]) where the method sees a pole pair on the axis."""
    if method == "nyquist":
        return _q_crossings(base, added, grid, delay, n_max)
    if method == "poles":
        from .poles import pole_critical_counts
        return list(pole_critical_counts(base, added, grid, delay=delay, n_max=n_max))
    from .sampled import sampled_critical_counts
    return list(sampled_critical_counts(base, added, grid, n_max=n_max, **options))


def _alone_stable(method, inv, delay, options) -> bool:
    """The inverter alone on a stiff bus, by the method's own model."""
    if method == "nyquist":
        return alone_verdict(inv, delay).stable
    if method == "poles":
        from .poles import alone_poles
        return bool(alone_poles(inv, delay).real.max() < 0)
    from .stability import is_stable
    return is_stable([(inv, 1.0)], Grid(L=0.0), method=method, delay=delay, **options).stable


def _verdicts(method, base, added, grid, delay, counts, options):
    """Stability (bool array) of ``base`` plus each of ``counts`` added inverters."""
    merged = merge_population(base)
    invs = [inv for inv, _ in merged]
    if added not in invs:
        invs.append(added)
    j = invs.index(added)
    base_vec = np.array([dict(merged).get(inv, 0.0) for inv in invs])
    rows = np.repeat(base_vec[None, :], len(counts), axis=0)
    rows[:, j] += counts
    if method == "nyquist":
        return _nyquist_stability(invs, grid, delay, rows)
    from .stability import is_stable
    return np.array([is_stable(list(zip(invs, row)), grid, method=method, delay=delay,
                               **options).stable for row in rows])


def critical_counts(base, added: Inverter, grid: Grid, method: str = "nyquist",
                    delay: str = "exact", n_max: float = 2000, **options) -> Boundaries:
    """Counts of ``added`` inverters at which the plant's stability changes.

    Every method proposes the counts where a closed-loop pole pair of the
    aggregated loop reaches the imaginary axis (Nyquist: zeros of ``Im q``;
    poles and sampled: sign changes of the spectral abscissa or radius over
    the count), plus ``N = 1`` when the added inverter is unstable alone (its
    differential modes exist from two inverters on); each candidate is then
    confirmed by two verdicts of the same method, 0.005 inverters (or less, if
    candidates are closer) on either side.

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
        Largest count considered.
    **options
        Passed to the method (``Ts`` for ``"sampled"``).

    Returns
    -------
    Boundaries
        Sorted critical counts (accurate to better than 0.01) and the
        crossing frequency of each.
    """
    check_method(method)
    base, n_max = _check_common(base, added, grid, n_max, delay)
    if method == "poles":
        from impedance.statespace import rational_delay_order
        rational_delay_order(delay)
    if method == "sampled" and delay != "exact":
        raise ValueError(f"method 'sampled' represents the delay exactly; delay must be "
                         f"'exact', got {delay!r}")
    cands = _candidates(method, base, added, grid, delay, n_max, options)
    if n_max > 1 and not _alone_stable(method, added, delay, options):
        cands.append((1.0, float("nan")))      # differential modes appear above one inverter
    cands.sort()
    values = [c for c, _ in cands]
    edges = [0.0] + values + [n_max]
    probes = [min(1e-3, edges[1] / 2)]
    for k, c in enumerate(values):
        d = min(0.005, (c - edges[k]) / 3, (edges[k + 2] - c) / 3)
        probes += [c - d, c + d]
    stable = _verdicts(method, base, added, grid, delay, np.array(probes), options)
    keep = [k for k in range(len(cands)) if stable[1 + 2 * k] != stable[2 + 2 * k]]
    return Boundaries(counts=tuple(float(cands[k][0]) for k in keep),
                      frequencies=tuple(float(cands[k][1]) for k in keep),
                      stable_at_start=bool(stable[0]), candidates=tuple(values),
                      method=method, delay=delay, n_max=float(n_max))


@dataclass(frozen=True)
class StableRanges:
    """Integer counts of the added class for which the plant is stable.

    Attributes
    ----------
    ranges : tuple of (int, int)
        Inclusive integer ranges of stable counts, within 0..n_max.
    boundaries : Boundaries
        The critical counts they come from.
    """
    ranges: tuple
    boundaries: Boundaries

    def describe(self, symbol: str = "N") -> str:
        """Plain text, e.g. ``"N <= 18 or N >= 699 (boundaries 18.04 @ 209 Hz, ...)"``."""
        n_max = int(np.floor(self.boundaries.n_max))
        parts = []
        for lo, hi in self.ranges:
            if lo == 0 and hi == n_max:
                parts.append(f"all {symbol} <= {n_max}")
            elif lo == 0:
                parts.append(f"{symbol} <= {hi}")
            elif hi == n_max:
                parts.append(f"{symbol} >= {lo}")
            else:
                parts.append(f"{lo} <= {symbol} <= {hi}")
        text = " or ".join(parts) if parts else f"no stable {symbol} in 0..{n_max}"
        b = self.boundaries
        if b.counts:
            text += " (boundaries " + ", ".join(
                f"{c:.2f} @ {f:.1f} Hz" for c, f in zip(b.counts, b.frequencies)) + ")"
        return text


def stable_counts(base, added: Inverter, grid: Grid, method: str = "nyquist",
                  delay: str = "exact", n_max: float = 2000, **options) -> StableRanges:
    """Integer ranges of ``added`` counts that keep the plant stable, as the paper
    prints them (Tables II-IV), from :func:`critical_counts`.

    A count equal to a boundary (to 1e-9) is counted as unstable (marginal).
    """
    b = critical_counts(base, added, grid, method=method, delay=delay, n_max=n_max, **options)
    n_top = int(np.floor(b.n_max))
    edges = [0.0] + list(b.counts) + [b.n_max]
    ranges = []
    stable = b.stable_at_start
    for lo, hi in zip(edges[:-1], edges[1:]):
        if stable:
            first = 0 if lo == 0 else int(np.floor(lo + 1e-9)) + 1
            last = n_top if hi == b.n_max else int(np.ceil(hi - 1e-9)) - 1
            if first <= last:
                ranges.append((first, last))
        stable = not stable
    return StableRanges(ranges=tuple(ranges), boundaries=b)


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
        raise ValueError(f"inverter must be an Inverter, got {type(inverter).__name__}")
    check_delay_model(delay)
    if method == "poles":
        from .poles import pole_delay_limit
        Td, f = pole_delay_limit(inverter, delay=delay)
        return DelayLimit(Td=float(Td), frequency=float(f), method=method, delay=delay)
    if method == "sampled":
        if delay != "exact":
            raise ValueError(f"method 'sampled' represents the delay exactly; delay must be "
                             f"'exact', got {delay!r}")
        from .sampled import sampled_delay_limit
        Td, f = sampled_delay_limit(inverter, **options)
        return DelayLimit(Td=float(Td), frequency=float(f), method=method, delay=delay)
    if not alone_verdict(inverter.with_delay(0.0), delay).stable:
        raise ValueError("the inverter is unstable alone already at Td = 0; no delay limit")
    for Td, f in _nyquist_delay_candidates(inverter, delay):
        before = alone_verdict(inverter.with_delay(Td * (1 - 1e-6)), delay).stable
        after = alone_verdict(inverter.with_delay(Td * (1 + 1e-6)), delay).stable
        if before and not after:
            return DelayLimit(Td=float(Td), frequency=float(f), method=method, delay=delay)
    raise ValueError("no delay limit found below the searched range (the inverter stays stable)")
