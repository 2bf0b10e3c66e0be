"""Pole-based stability verdicts: closed-loop eigenvalues of the circuit's state space.

The closed loop of a population on a common bus (eqs. 10, 13-15) has two
kinds of modes:

* the *aggregated* modes, in which every inverter of a class moves with the
  others of its class: the eigenvalues of
  :func:`impedance.statespace.population_statespace`, the zeros of the
  characteristic equation ``1 + Z_g(s) sum_k N_k Y_pv,k(s) = 0`` of eq. 13 /
  eq. 15 (times the characteristic functions of the classes);
* the *differential* modes inside a class with more than one inverter: the
  difference between two identical inverters does not reach the grid, it sees
  a stiff bus, so these are the poles of the inverter alone on a stiff bus
  (with its ``LT``), :func:`alone_poles`, with multiplicity ``N_k - 1``.

Every verdict carries its accuracy evidence: each pole is checked against the
frequency-domain model of :mod:`impedance.inverter` (the Norton admittances of
eqs. 7-9 and :func:`impedance.inverter.characteristic`, with the same Pade model),
which is built separately from the state space. The check is the relative
Newton correction ``|F(p) / F'(p)| / |p|`` of the characteristic function
``F`` at the pole ``p``: the first-order estimate of the pole's relative error,
free of any scale of ``F`` (which the Norton functions do not expose term by
term). For the aggregated modes ``F = prod_k c_k(s) (1 + Z_g(s) sum_k N_k
Y_pv,k(s))`` with ``c_k = characteristic(inverter_k, s)``, expanded as
``prod_k c_k + Z_g sum_k N_k (Y_pv,k c_k) prod_{j != k} c_j`` so that it is
finite at the poles of every ``Y_pv,k``; for the differential modes
``F = c_k``.

Class feeders (``feeders=``, one series ``R + s L`` per class shared by its
inverters, the convention of :mod:`criteria.nyquist`) enter the aggregated
modes only (:func:`impedance.statespace.population_statespace`); the
differential modes of a class still see a stiff class node, so they are the
inverter alone without its feeder. With feeders the aggregated check uses
``e_k = c_k (1 + N_k Y_pv,k Z_f,k)`` in place of ``c_k``:
``F = prod_k e_k + Z_g sum_k N_k (Y_pv,k c_k) prod_{j != k} e_j``, which is
``prod_k c_k det(I + L)`` of :mod:`criteria.generalized`.

All poles are in rad/s, all frequencies in Hz. The pole method needs a
rational delay model (``"pade1"`` ... ``"pade6"``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import lru_cache
from math import isfinite, pi

import numpy as np

from impedance import Grid, Inverter, norton
from impedance.norton_model import characteristic, grid_impedance
from impedance.statespace import (count_family, delay_scan_eigenvalues, inverter_statespace,
                                  population_statespace, rational_delay_order)
from impedance.errors import PVHostingError

from .population import N_MAX_DEFAULT, check_feeders, check_grid, check_population
from .results import AloneInstability, Verdict
from .roots import bounded_minimum, brentq

__all__ = ["PoleVerdict", "RootLocus", "alone_poles", "closed_loop_poles", "pole_residuals",
           "pole_verdict", "root_locus", "pole_critical_counts", "pole_delay_limit"]


def _check_inverter(inv, name: str) -> Inverter:
    if not isinstance(inv, Inverter):
        raise PVHostingError(f"{name} must be an Inverter, got {type(inv).__name__}")
    return inv


def _sorted(p: np.ndarray) -> np.ndarray:
    """Rightmost first; conjugates with positive imaginary part first."""
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((-p.imag, -p.real))]


def _newton_residual(fun, p: np.ndarray) -> np.ndarray:
    """``|f(p)/f'(p)| / |p|`` with a central difference for ``f'`` (``f`` analytic)."""
    p = np.asarray(p, dtype=complex)
    if p.size == 0:
        return np.zeros(0)
    scale = np.maximum(np.abs(p), 1.0)
    h = 1e-6 * scale
    f0, f_up, f_down = np.split(fun(np.concatenate([p, p + h, p - h])), 3)   # one call
    df = (f_up - f_down) / (2 * h)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.abs(f0 / df) / scale
    return np.where(np.isfinite(r), r, np.inf)


def _aggregated_function(classes, grid: Grid, delay: str, feeders=None):
    """``F(s) = prod_k c_k det(I + L)``, expanded (module docstring)."""
    fd = [None] * len(classes) if feeders is None else list(feeders)

    def F(s):
        s = np.asarray(s, dtype=complex)
        c = [characteristic(inv, s, delay) for inv, _ in classes]
        Yc = [norton(inv, s, delay).Y_pv * ck for (inv, _), ck in zip(classes, c)]
        e = [ck if f is None else ck + N * Yck * grid_impedance(f, s)
             for ck, Yck, f, (_, N) in zip(c, Yc, fd, classes)]
        Zg = grid_impedance(grid, s)
        total = np.prod(e, axis=0)
        for k, (_, N) in enumerate(classes):
            others = np.prod([e[j] for j in range(len(classes)) if j != k], axis=0) \
                if len(classes) > 1 else 1.0
            total = total + Zg * N * Yc[k] * others
        return total
    return F


def _active(population, name="population", feeders=None):
    """The classes with positive count and their feeders (None when there is none)."""
    pop = check_population(population, allow_empty=False, name=name)
    fd = check_feeders(feeders, len(pop))
    keep = [k for k, (_, N) in enumerate(pop) if N > 0]
    return tuple(pop[k] for k in keep), (None if fd is None else tuple(fd[k] for k in keep))


def alone_poles(inverter: Inverter, delay: str = "pade2") -> np.ndarray:
    """Poles of one inverter alone on a stiff bus (with its ``LT``) [rad/s].

    The zeros of :func:`impedance.inverter.characteristic`; the root locus of Fig. 4
    as ``Td`` varies.

    Parameters
    ----------
    inverter : Inverter
        Inverter parameters (its own ``Td``).
    delay : str, default "pade2"
        Rational delay model ``"pade1"`` ... ``"pade6"``.

    Returns
    -------
    ndarray of complex
        ``5 + m`` poles (``5`` when ``Td = 0``), rightmost first.
    """
    _check_inverter(inverter, "inverter")
    return _sorted(inverter_statespace(inverter, delay).eigenvalues())


def _modes(population, grid, delay, feeders=None):
    classes, fd = _active(population, feeders=feeders)
    check_grid(grid)
    rational_delay_order(delay)
    agg = population_statespace(classes, grid, delay, feeders=fd).eigenvalues()
    poles, labels = [agg], ["aggregated"] * agg.size
    for k, (inv, N) in enumerate(classes):
        if N > 1:
            p = alone_poles(inv, delay)
            poles.append(p)
            labels += [f"differential[{k}]"] * p.size
    return classes, fd, np.concatenate(poles), np.array(labels)


def closed_loop_poles(population, grid: Grid, delay: str = "pade2", feeders=None
                      ) -> np.ndarray:
    """Closed-loop poles of a population on a common bus [rad/s].

    The aggregated poles (eq. 13 / eq. 15 characteristic equation) and, for
    each class with count above one, the poles of that inverter alone on a
    stiff bus, which are the class's differential modes (listed once; their
    multiplicity in the full system is ``N_k - 1``). Classes with count 0 are
    left out.

    Parameters
    ----------
    population : sequence of (Inverter, float)
        Classes and counts, at least one positive count.
    grid : Grid
        Grid seen from the common bus.
    delay : str, default "pade2"
        Rational delay model ``"pade1"`` ... ``"pade6"``.
    feeders : sequence of (Grid or None), optional
        One per class of ``population``, in its order: a series ``R + s L``
        between the class and the bus, shared by its inverters.

    Returns
    -------
    ndarray of complex
        Poles, rightmost first [rad/s].
    """
    _, _, p, _ = _modes(population, grid, delay, feeders)
    return _sorted(p)


def pole_residuals(population, grid: Grid, poles, delay: str = "pade2",
                   modes=None, feeders=None) -> np.ndarray:
    """Accuracy of poles against the frequency-domain characteristic functions.

    Parameters
    ----------
    population : sequence of (Inverter, float)
        Classes and counts (classes with count 0 are left out).
    grid : Grid
        Grid seen from the common bus.
    poles : array_like of complex
        Poles to check [rad/s].
    delay : str, default "pade2"
        Rational delay model, the same the poles were computed with.
    modes : array_like of str, optional
        Per pole ``"aggregated"`` or ``"differential[k]"`` (``k`` counting
        the classes with positive count); default all aggregated.
    feeders : sequence of (Grid or None), optional
        One per class of ``population`` (see :func:`closed_loop_poles`).

    Returns
    -------
    ndarray
        Relative Newton correction ``|F(p)/F'(p)|/|p|`` per pole [-] (module
        docstring).
    """
    classes, fd = _active(population, feeders=feeders)
    check_grid(grid)
    rational_delay_order(delay)
    p = np.asarray(poles, dtype=complex).reshape(-1)
    modes = np.full(p.size, "aggregated") if modes is None else np.asarray(modes)
    if modes.shape != p.shape:
        raise PVHostingError(f"modes must have one entry per pole ({p.size}), got {modes.size}")
    out = np.empty(p.size)
    agg = modes == "aggregated"
    out[agg] = _newton_residual(_aggregated_function(classes, grid, delay, fd), p[agg])
    for k, (inv, _) in enumerate(classes):
        sel = modes == f"differential[{k}]"
        out[sel] = _newton_residual(lambda s, inv=inv: characteristic(inv, s, delay), p[sel])
    unknown = ~agg & ~np.isin(modes, [f"differential[{k}]" for k in range(len(classes))])
    if np.any(unknown):
        raise PVHostingError(f"modes must be 'aggregated' or 'differential[k]', got {modes[unknown][0]!r}")
    return out


@dataclass(frozen=True, eq=False)
class PoleVerdict(Verdict):
    """Stability of a population judged by its closed-loop poles.

    Attributes
    ----------
    stable : bool
        All poles strictly in the left half plane.
    spectral_abscissa : float
        Largest real part of the poles [rad/s].
    rightmost : ndarray of complex
        A few rightmost poles, one of each conjugate pair (``Im >= 0``),
        sorted by decreasing real part [rad/s].
    damping : float
        Damping ratio ``-Re p / |p|`` of the rightmost pole [-].
    frequency : float
        ``|Im p| / (2 pi)`` of the rightmost pole [Hz].
    rightmost_mode : str
        ``"aggregated"`` or ``"differential[k]"``: which modes the rightmost
        pole belongs to.
    residual : float
        Largest relative Newton correction over all poles against the
        frequency-domain characteristic functions (module docstring) [-].
    poles : ndarray of complex
        All poles, rightmost first [rad/s].
    modes : ndarray of str
        ``"aggregated"`` or ``"differential[k]"`` per pole (``k`` counts the
        classes with positive count).
    delay : str
        Delay model.
    notes : tuple of str
        Plain-language remarks: classes unstable alone and what they imply.
    """

    stable: bool
    spectral_abscissa: float
    rightmost: np.ndarray
    damping: float
    frequency: float
    rightmost_mode: str
    residual: float
    poles: np.ndarray
    modes: np.ndarray
    delay: str
    notes: tuple = ()
    method: str = "poles"
    decided: bool = True


def pole_verdict(population, grid: Grid, delay: str = "pade2", n_rightmost: int = 4,
                 feeders=None) -> PoleVerdict:
    """Pole verdict on a population on a common bus.

    Parameters
    ----------
    population : sequence of (Inverter, float)
        Classes and counts, at least one positive count.
    grid : Grid
        Grid seen from the common bus.
    delay : str, default "pade2"
        Rational delay model ``"pade1"`` ... ``"pade6"``.
    n_rightmost : int, default 4
        How many rightmost poles (one per conjugate pair) to report.
    feeders : sequence of (Grid or None), optional
        One per class of ``population``, in its order: a series ``R + s L``
        between the class and the bus, shared by its inverters (module
        docstring).

    Returns
    -------
    PoleVerdict
    """
    if isinstance(n_rightmost, bool) or not isinstance(n_rightmost, (int, np.integer)) \
            or n_rightmost < 1:
        raise PVHostingError(f"n_rightmost must be a positive integer, got {n_rightmost!r}")
    classes, fd, p, labels = _modes(population, grid, delay, feeders)
    order = np.lexsort((-p.imag, -p.real))
    p, labels = p[order], labels[order]
    res = pole_residuals(classes, grid, p, delay, labels, fd)
    upper = p[p.imag >= 0]
    top = p[0]
    notes = []
    for inv, N in classes:                         # a class unstable alone, and what it implies
        a = alone_poles(inv, delay)[0]
        if a.real >= 0:
            notes.append(f"inverter with Td = {inv.Td * 1e6:.4g} us is unstable alone on a stiff "
                         f"bus (pole {a.real:.4g} +- j{abs(a.imag):.4g} rad/s, mode at "
                         f"{abs(a.imag) / (2 * pi):.0f} Hz, poles ({delay}))"
                         + (f": with N = {N:g} > 1 its differential modes, which see a stiff "
                            "bus, are unstable, so the plant is unstable" if N > 1 else
                            f": with N = {N:g} <= 1 it has no differential modes; the "
                            "aggregated poles decide"))
    return PoleVerdict(stable=bool(top.real < 0), spectral_abscissa=float(top.real),
                       rightmost=upper[:n_rightmost], damping=float(-top.real / abs(top)),
                       frequency=float(abs(top.imag) / (2 * pi)), rightmost_mode=str(labels[0]),
                       residual=float(res.max()), poles=p, modes=labels, delay=delay,
                       notes=tuple(notes))


@dataclass(frozen=True, eq=False)
class RootLocus:
    """Aggregated closed-loop poles as the count of an added class varies.

    Attributes
    ----------
    counts : ndarray, shape (n,)
        Counts of the added class [-].
    poles : ndarray of complex, shape (n, n_poles)
        ``poles[i, j]``: pole ``j`` at ``counts[i]`` [rad/s]; column ``j``
        is one continuous trajectory (nearest-neighbour matching from one
        count to the next); the columns are sorted at ``counts[0]``.
    delay : str
        Delay model.
    """

    counts: np.ndarray
    poles: np.ndarray
    delay: str

    @property
    def spectral_abscissa(self) -> np.ndarray:
        """Largest real part per count [rad/s]."""
        return self.poles.real.max(axis=1)


def _family(base, added_inverter, grid, delay, feeders=None):
    base = check_population(base, allow_empty=True, name="base")
    fd = check_feeders(feeders, len(base) + 1)
    keep = [k for k, (_, N) in enumerate(base) if N > 0]
    _check_inverter(added_inverter, "added_inverter")
    check_grid(grid)
    rational_delay_order(delay)
    return count_family(tuple(base[k] for k in keep) + ((added_inverter, 0.0),), grid, delay,
                        index=-1, feeders=None if fd is None else [fd[k] for k in keep] + [fd[-1]])


#: Up to this many poles, :func:`match_poles` settles a contested assignment by trying all.
MATCH_EXHAUSTIVE = 8


@lru_cache(maxsize=None)
def _permutations(n: int) -> np.ndarray:
    return np.array(list(itertools.permutations(range(n))), dtype=np.intp).reshape(-1, n)


def match_poles(prev: np.ndarray, new: np.ndarray) -> np.ndarray:
    """``new`` reordered so that each pole continues the nearest of ``prev``: the one-to-one
    assignment of least total distance.

    Where each pole of ``prev`` has one strictly nearest pole of ``new``, all different,
    that is the assignment (every distance is at its least). Otherwise, up to
    :data:`MATCH_EXHAUSTIVE` poles, the least of all assignments (where several tie, as
    where a conjugate pair meets the real axis, the first in lexicographic order), and
    beyond, ``scipy.optimize.linear_sum_assignment``: loci are tracked without importing
    ``scipy.optimize`` (0.2-0.35 s) in all but the last case.
    """
    cost = np.abs(prev[:, None] - new[None, :])
    n = cost.shape[0]
    if n == cost.shape[1] and n > 0:
        rows, cols = np.arange(n), cost.argmin(axis=1)
        others = cost.copy()
        others[rows, cols] = np.inf
        if np.all(others.min(axis=1) > cost[rows, cols]) and \
                np.bincount(cols, minlength=n).max() == 1:
            return new[cols]
        if n <= MATCH_EXHAUSTIVE:
            perms = _permutations(n)
            return new[perms[np.argmin(cost[np.arange(n), perms].sum(axis=1))]]
    from scipy.optimize import linear_sum_assignment  # where needed: a quick import
    _, cols = linear_sum_assignment(cost)
    return new[cols]


def root_locus(base, added_inverter: Inverter, grid: Grid, counts, delay: str = "pade2"
               ) -> RootLocus:
    """Root locus of the aggregated loop as inverters of one class are added (Figs. 5-10).

    Parameters
    ----------
    base : sequence of (Inverter, float)
        The original plant (may be empty, Table II).
    added_inverter : Inverter
        The class being added.
    grid : Grid
        Grid seen from the common bus.
    counts : array_like
        Non-negative counts of the added class; consecutive counts should be
        close for the tracking to follow the trajectories.
    delay : str, default "pade2"
        Rational delay model.

    Returns
    -------
    RootLocus
        The aggregated poles only (the differential modes do not depend on the
        count, see :func:`alone_poles`).
    """
    fam = _family(base, added_inverter, grid, delay)
    c = np.asarray(counts, dtype=float)
    if c.ndim != 1 or c.size == 0:
        raise PVHostingError(f"counts must be a non-empty 1-D array, got shape {c.shape}")
    if not np.all(np.isfinite(c)) or np.any(c < 0):
        raise PVHostingError("counts must be finite and non-negative numbers of inverters")
    P = fam.eigenvalues_at(c)
    P[0] = _sorted(P[0])
    for i in range(1, c.size):
        P[i] = match_poles(P[i - 1], P[i])
    P.setflags(write=False)
    c.setflags(write=False)
    return RootLocus(counts=c, poles=P, delay=delay)


def _crossings(fun, grid: np.ndarray, rtol: float = 1e-9, scan=None) -> list[float]:
    """Zeros of a continuous ``fun`` where its sign changes, on a scanning grid.

    Narrow bands between grid points are caught by refining every local
    extremum of the sampled values (bounded scalar search over the two
    neighbouring intervals); every sign change is then polished by brentq.
    ``scan``, if given, computes ``fun`` on the whole sorted grid at once (an array).
    """
    x = list(np.unique(grid))
    y = [fun(v) for v in x] if scan is None else [float(v) for v in scan(np.array(x))]
    extra = []
    for i in range(1, len(x) - 1):
        a, b, c = y[i - 1], y[i], y[i + 1]
        if np.sign(a) != np.sign(b) or np.sign(b) != np.sign(c):
            continue                               # a sign change is polished below
        if b >= max(a, c) and b > min(a, c) and b < 0:
            sgn = 1.0                              # negative local maximum: band above 0?
        elif b <= min(a, c) and b < max(a, c) and b > 0:
            sgn = -1.0                             # positive local minimum: band below 0?
        else:
            continue
        r = bounded_minimum(lambda v: -sgn * fun(v), x[i - 1], x[i + 1],
                            xatol=1e-9 * max(1.0, x[i + 1]))
        if sgn * fun(r) > 0:
            extra.append(r)
    if extra:
        x = x + extra
        y = y + [fun(v) for v in extra]
        order = np.argsort(x)
        x, y = [x[i] for i in order], [y[i] for i in order]
    roots = []
    for i in range(len(x) - 1):
        if y[i] == 0:
            roots.append(x[i])
        elif y[i] * y[i + 1] < 0:
            roots.append(brentq(fun, x[i], x[i + 1], xtol=1e-12, rtol=rtol))
    return roots


def _count_grid(n_max: float) -> np.ndarray:
    """The dense scan: geometric below 10, then steps of half an inverter."""
    near0 = np.geomspace(1e-3, min(10.0, n_max), 80)
    steps = int(np.ceil(n_max / 0.5))                 # half-inverter spacing
    return np.unique(np.concatenate([[0.0], near0, np.linspace(0.0, n_max, steps + 1)]))


def _coarse_grid(n_max: float, hints) -> np.ndarray:
    """A coarse scan (geometric below 10, 40 points up to ``n_max``) plus a
    bracket of +-0.1 % (at least +-0.01 inverter) around each hinted count."""
    pts = [[0.0], np.geomspace(1e-3, min(10.0, n_max), 12), np.linspace(0.0, n_max, 41)]
    for c in hints:
        if 0 < c <= n_max:
            h = max(1e-3 * c, 1e-2)
            pts.append([max(c - h, 0.0), min(c + h, n_max)])
    return np.unique(np.concatenate(pts))


def pole_critical_counts(base, added_inverter: Inverter, grid: Grid, delay: str = "pade2",
                         n_max: float = N_MAX_DEFAULT, scan: str = "hinted", feeders=None,
                         hints=()) -> list[tuple[float, float]]:
    """Counts of an added class where the aggregated loop changes stability.

    The spectral abscissa of the aggregated closed loop (eigenvalues only) is
    scanned over the added count ``0 .. n_max``, every local extremum of the
    scan is refined so that narrow bands are not missed, and each sign change
    is located by brentq to a relative ``1e-9``. The verdict is the sign of
    the eigenvalues' real parts alone.

    With ``scan="hinted"`` (default) the scan is coarse (about 55 counts) plus a
    narrow bracket around each of ``hints``: :func:`criteria.critical_counts`
    passes the counts where the frequency-domain model (the impedance ratio of
    eq. 13 with the same Pade delay, :func:`criteria.batch.solve_boundaries`)
    has a pole on the axis. Hints only place scan points, so a crossing they
    miss is still found wherever the coarse scan or the refinement of its
    extrema sees it; a hint the eigenvalues do not confirm gives nothing.
    ``scan="dense"`` scans geometrically below 10 and then every half
    inverter (about ``2 n_max`` eigenvalue problems, no hints).

    Parameters
    ----------
    base : sequence of (Inverter, float)
        The original plant (may be empty, Table II).
    added_inverter : Inverter
        The class being added.
    grid : Grid
        Grid seen from the common bus.
    delay : str, default "pade2"
        Rational delay model.
    n_max : float, default 2000
        Largest added count scanned, positive.
    scan : {"hinted", "dense"}, default "hinted"
    feeders : sequence of (Grid or None), optional
        One per class: the base classes in the order given, then the added
        class last; each a series ``R + s L`` between the class and the bus,
        shared by its inverters (module docstring).
    hints : sequence of float, default ()
        Counts [-] near which to place scan points (``scan="hinted"``).

    Returns
    -------
    list of (float, float)
        ``(count, frequency)``: the continuous count [-] at which a pole pair
        crosses the imaginary axis and its crossing frequency [Hz], by
        increasing count. Stability alternates starting from the verdict at
        count 0 (the base with the added inverter alone on a stiff bus). The
        differential modes (inverters alone on a stiff bus) do not depend on
        the count and are not part of this scan; see :func:`alone_poles`.
    """
    try:
        n_max = float(n_max)
    except (TypeError, ValueError):
        raise PVHostingError(f"n_max must be a positive number of inverters, got {n_max!r}") from None
    if not isfinite(n_max) or n_max <= 0:
        raise PVHostingError(f"n_max must be a positive finite number of inverters, got {n_max!r}")
    if scan not in ("hinted", "dense"):
        raise PVHostingError(f"scan must be 'hinted' or 'dense', got {scan!r}")
    fam = _family(base, added_inverter, grid, delay, feeders)

    def abscissa(N):
        return float(fam.eigenvalues(N).real.max())

    if scan == "dense":
        points = _count_grid(n_max)
    else:
        points = _coarse_grid(n_max, [float(c) for c in hints])
    out = []
    def scan(N):           # the same abscissae (to round-off), in one batched call
        return fam.eigenvalues_at(N).real.max(axis=1)

    for N in _crossings(abscissa, points, scan=scan):
        p = fam.eigenvalues(N)
        out.append((float(N), float(abs(p[np.argmax(p.real)].imag) / (2 * pi))))
    return out


def pole_delay_limit(inverter: Inverter, delay: str = "pade2", Td_max: float = 1e-3
                     ) -> tuple[float, float]:
    """Largest delay from 0 up for which the inverter alone stays stable (eq. 11).

    The spectral abscissa of the inverter alone on a stiff bus (with its
    ``LT``; its own ``Td`` is ignored) is scanned over ``Td`` in steps of
    ``Td_max/2000`` and the first change to unstable is located by brentq.

    Parameters
    ----------
    inverter : Inverter
        Inverter parameters.
    delay : str, default "pade2"
        Rational delay model.
    Td_max : float, default 1e-3
        Largest delay scanned [s].

    Returns
    -------
    Td : float
        Delay limit [s]; ``inf`` if stable over the whole scan.
    frequency : float
        Frequency of the pole pair crossing the imaginary axis [Hz]; ``nan``
        if ``Td`` is ``inf``.

    Raises
    ------
    ValueError
        If the inverter is unstable already without delay.
    """
    _check_inverter(inverter, "inverter")
    rational_delay_order(delay)
    try:
        Td_max = float(Td_max)
    except (TypeError, ValueError):
        raise PVHostingError(f"Td_max must be a positive delay [s], got {Td_max!r}") from None
    if not isfinite(Td_max) or Td_max <= 0:
        raise PVHostingError(f"Td_max must be a positive finite delay [s], got {Td_max!r}")

    def abscissa(Td):
        return float(alone_poles(inverter.with_delay(Td), delay)[0].real)

    if abscissa(0.0) >= 0:
        raise PVHostingError("inverter is unstable already at Td = 0 (spectral abscissa "
                         f"{abscissa(0.0):.6g} rad/s >= 0); it has no delay limit")
    def scan(Td):          # the same abscissae (to round-off), built and solved at once
        out = np.empty(Td.size)
        out[Td == 0] = abscissa(0.0)
        if np.any(Td > 0):
            out[Td > 0] = delay_scan_eigenvalues(inverter, delay, Td[Td > 0]).real.max(axis=1)
        return out

    roots = _crossings(abscissa, np.linspace(0.0, Td_max, 2001), scan=scan)
    if not roots:
        return float("inf"), float("nan")
    Td = roots[0]
    p = alone_poles(inverter.with_delay(Td), delay)[0]
    return float(Td), float(abs(p.imag) / (2 * pi))


def pole_alone(inv: Inverter, delay: str, options: dict, role: str, count=None):
    """:class:`criteria.results.AloneInstability` of ``inv`` alone on a stiff bus by its
    rightmost state-space pole (:func:`alone_poles`), or None if it is stable."""
    p = alone_poles(inv, delay)[0]
    if p.real < 0:
        return None
    return AloneInstability(Td=inv.Td, frequency=float(abs(p.imag) / (2 * pi)),
                            criterion=f"poles ({delay})", role=role, count=count)
