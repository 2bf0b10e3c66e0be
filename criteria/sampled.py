"""The exact sampled-data verdict (``method="sampled"``): spectral radius of the
one-period closed-loop transition matrix of :mod:`impedance.sampled`.

A population is stable iff

* the aggregated closed loop (one state set per class, class ``k``'s current
  entering the bus ``N_k`` times) has spectral radius < 1, and
* for every class with ``N_k > 1``, the inverter alone on a stiff bus (with
  its ``LT``) is stable: those are the differential modes inside the class
  (``N_k - 1`` copies each), which do not load the bus.

Every eigenvalue ``z`` has a continuous equivalent ``s = ln(z)/Ts``: decay or
growth rate ``ln|z|/Ts`` [1/s] and frequency ``|angle z|/(2 pi Ts)`` [Hz],
below ``f_s/2``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from impedance import Grid, Inverter
from impedance.checks import F_S_MAX, TD_MAX_PERIODS
from impedance.sampled import (alone_model, check_discretization, delay_split, sampled_model,
                               sampling_period, transition_family)

from impedance.errors import PVHostingError

from .population import N_MAX_DEFAULT, check_count, check_grid, check_population
from .results import AloneInstability, Verdict
from .roots import bounded_minimum, brentq

__all__ = ["SampledVerdict", "sampled_verdict", "sampled_critical_counts",
           "sampled_delay_limit", "alone_eigenvalues"]


@dataclass(frozen=True, eq=False)
class SampledVerdict(Verdict):
    """Stability of a population by the exact sampled-data model, with evidence.

    Attributes
    ----------
    stable : bool
        ``spectral_radius < 1``.
    spectral_radius : float
        Largest ``|z|`` over the aggregated and the differential modes [-].
    dominant : complex
        The eigenvalue of largest modulus (upper half plane of a pair) [-].
    rate : float
        Its continuous-equivalent growth rate ``ln|z|/Ts`` [1/s] (negative:
        decay).
    frequency : float
        Its frequency ``|angle z|/(2 pi Ts)`` [Hz].
    dominant_mode : str
        ``"aggregate"`` or ``"differential[k]"`` (the inverter of class ``k``
        alone).
    eigenvalues : ndarray of complex
        Eigenvalues of the aggregated transition matrix [-].
    differential_eigenvalues : tuple of ndarray
        Per class, the eigenvalues of the inverter alone if ``N_k > 1``, else
        an empty array.
    alone_stable : tuple of bool
        Per class, whether the inverter alone (stiff bus, with ``LT``) is stable.
    alone_spectral_radius : tuple of float
        Per class [-].
    counts : tuple of float
        Per class.
    Ts : float
        Sampling period [s].
    discretization : str
        PR discretization used.
    method : str
        ``"sampled"``.
    notes : tuple of str
        Plain-language remarks: classes unstable alone and what they imply.
    """
    stable: bool
    spectral_radius: float
    dominant: complex
    rate: float
    frequency: float
    dominant_mode: str
    eigenvalues: np.ndarray
    differential_eigenvalues: tuple
    alone_stable: tuple
    alone_spectral_radius: tuple
    counts: tuple
    Ts: float
    discretization: str
    method: str = "sampled"
    notes: tuple = ()
    decided: bool = True


def _period(Ts, population=()):
    """``sampling_period(Ts)`` within ``1/F_S_MAX <= Ts``, and every class's delay
    within ``TD_MAX_PERIODS`` periods (a delay of d samples costs d states)."""
    Ts = sampling_period(Ts)
    if Ts < 1.0 / F_S_MAX:
        raise PVHostingError(f"Ts must be at least 1/f_s,max = {1.0 / F_S_MAX:g} s (f_s in "
                         f"(0, {F_S_MAX:g}] Hz), got {Ts!r}")
    for inv, _ in population:
        if inv.Td > TD_MAX_PERIODS * Ts:
            raise PVHostingError(f"Td must be at most {TD_MAX_PERIODS:g} sampling periods "
                             f"({TD_MAX_PERIODS * Ts:g} s at Ts = {Ts:g} s) for the sampled "
                             f"model, got {inv.Td!r}")
    return Ts


def _mode(z: complex, Ts: float) -> tuple[complex, float, float]:
    z = complex(z.real, abs(z.imag))
    return z, math.log(abs(z)) / Ts, abs(math.atan2(z.imag, z.real)) / (2 * math.pi * Ts)


@functools.lru_cache(maxsize=512)
def _alone_cached(inv: Inverter, Ts: float, discretization: str) -> np.ndarray:
    ev = np.linalg.eigvals(alone_model(inv, Ts, discretization).Phi)
    ev.setflags(write=False)
    return ev


def alone_eigenvalues(inverter: Inverter, Ts: float | None = None,
                      discretization: str = "tustin_prewarp") -> np.ndarray:
    """Eigenvalues of the one-period map of ``inverter`` alone on a stiff bus
    (with ``LT``); cached [-]."""
    if not isinstance(inverter, Inverter):
        raise PVHostingError(f"inverter must be an Inverter, got {type(inverter).__name__}")
    return _alone_cached(inverter, _period(Ts, [(inverter, 1)]),
                         check_discretization(discretization))


def sampled_verdict(population, grid: Grid, Ts: float | None = None,
                    discretization: str = "tustin_prewarp") -> SampledVerdict:
    """Stability of a population on a common bus from the exact sampled-data model.

    Parameters
    ----------
    population : sequence of (Inverter, count)
        Counts >= 0, not all zero; classes of count 0 are left out of the
        aggregated model (their ``alone_stable`` is still reported).
    grid : Grid
        Grid behind the common bus.
    Ts : float, optional
        Sampling period [s]; default ``1/f_s`` of the plant (50 us). Each
        class's delay gives ``lambda = Td/Ts - 0.5 >= 0``.
    discretization : str, default "tustin_prewarp"
        PR discretization, see :data:`impedance.sampled.DISCRETIZATIONS`.

    Returns
    -------
    SampledVerdict
        ``stable`` iff the aggregated closed loop is stable and, for every
        class with ``N_k > 1``, the inverter alone is stable.
    """
    pop = check_population(population)
    check_grid(grid)
    Ts = _period(Ts, pop)
    check_discretization(discretization)
    active = tuple((inv, n) for inv, n in pop if n > 0)
    ev = np.linalg.eigvals(sampled_model(active, grid, Ts, discretization).Phi)
    alone = [_alone_cached(inv, Ts, discretization) for inv, _ in pop]
    alone_rho = tuple(float(np.max(np.abs(a))) for a in alone)
    diff = tuple(a if n > 1 else np.zeros(0, dtype=complex) for a, (_, n) in zip(alone, pop))
    candidates = [("aggregate", ev)] + [(f"differential[{k}]", d) for k, d in enumerate(diff)
                                        if d.size]
    best_name, best_z = None, 0.0
    for name, e in candidates:
        z = e[np.argmax(np.abs(e))]
        if best_name is None or abs(z) > abs(best_z):
            best_name, best_z = name, z
    z, rate, freq = _mode(best_z, Ts)
    rho = abs(z)
    notes = []
    for (inv, n), a in zip(pop, alone):
        if n > 0 and np.max(np.abs(a)) >= 1:
            f = _mode(a[np.argmax(np.abs(a))], Ts)[2]
            text = (f"inverter with Td = {inv.Td * 1e6:.4g} us is unstable alone on a stiff bus "
                    f"(|z| = {np.max(np.abs(a)):.4f}, mode at {f:.0f} Hz, sampled (exact, "
                    f"Ts={Ts * 1e6:g} us))")
            text += (f": with N = {n:g} > 1 its differential modes, which see a stiff bus, are "
                     "unstable, so the plant is unstable" if n > 1 else
                     f": with N = {n:g} <= 1 it has no differential modes; the common loop decides")
            notes.append(text)
    return SampledVerdict(stable=bool(rho < 1), spectral_radius=float(rho), dominant=z, rate=rate,
                          frequency=freq, dominant_mode=best_name, eigenvalues=ev,
                          differential_eigenvalues=diff,
                          alone_stable=tuple(bool(r < 1) for r in alone_rho),
                          alone_spectral_radius=alone_rho, counts=tuple(n for _, n in pop), Ts=Ts,
                          discretization=discretization, notes=tuple(notes))


def _count_grid(n_max: float) -> np.ndarray:
    """Counts to scan: geometric (steps of ~6 % from 1e-3), linear (steps of
    n_max/400), and 1 (where differential modes appear)."""
    n_min = min(1e-3, n_max / 10)
    return np.unique(np.concatenate([[0.0, 1.0], np.geomspace(n_min, n_max, 240),
                                     np.linspace(0.0, n_max, 401)[1:]]))


def sampled_critical_counts(base, added_inverter: Inverter, grid: Grid, Ts: float | None = None,
                            n_max: float = N_MAX_DEFAULT, discretization: str = "tustin_prewarp"
                            ) -> list[tuple[float, float]]:
    """Counts of the added class at which the sampled verdict changes.

    ``g(N) = rho(N) - 1``, ``rho`` the spectral radius of the aggregated
    model of ``base`` plus ``N`` added inverters, together with the
    differential modes (the base classes with ``N_k > 1`` throughout, the
    added inverter alone for ``N > 1``). ``N = 0`` is the limit ``N -> 0+``
    (the added class then does not load the bus; its states are those of the
    inverter alone).

    Search. ``g`` is evaluated (vectorized) on the union of 240 geometric
    counts from 1e-3 to ``n_max``, 400 linear steps and ``N = 1``. Each sign
    change is bracketed and solved by Brent's method to 1e-4 inverters. A
    band of instability (or stability) narrower than the grid would show as
    a local maximum of ``g`` below 0 (minimum above 0) between grid points:
    every such interior extremum within 1e-3 of the threshold is refined by
    bounded scalar maximization and, if it crosses, split into two brackets.

    Parameters
    ----------
    base : sequence of (Inverter, count)
        The plant before the addition; may be empty (Table II).
    added_inverter : Inverter
        The class whose count grows from 0 to ``n_max``.
    grid : Grid
    Ts : float, optional
        Sampling period [s]; default ``1/f_s`` of the plant (50 us).
    n_max : float, default 2000
        Largest count [-].
    discretization : str, default "tustin_prewarp"

    Returns
    -------
    list of (float, float)
        ``(count, frequency)`` at each change, sorted; the frequency [Hz] is
        that of the eigenvalue of largest modulus there (the one on the unit
        circle).
    """
    base = check_population(base, allow_empty=True, name="base")
    if not isinstance(added_inverter, Inverter):
        raise PVHostingError(f"added_inverter must be an Inverter, got {type(added_inverter).__name__}")
    check_grid(grid)
    n_max = check_count("n_max", n_max)
    if n_max <= 0:
        raise PVHostingError(f"n_max must be positive, got {n_max!r}")
    Ts = _period(Ts, list(base) + [(added_inverter, 1)])
    check_discretization(discretization)
    classes = tuple((inv, n) for inv, n in base if n > 0) + ((added_inverter, 0.0),)
    index = len(classes) - 1
    base_diff = [_alone_cached(inv, Ts, discretization) for inv, n in base if n > 1]
    base_rho = max((float(np.max(np.abs(e))) for e in base_diff), default=0.0)
    added_alone = _alone_cached(added_inverter, Ts, discretization)
    added_rho = float(np.max(np.abs(added_alone)))

    def g(n):
        n = np.atleast_1d(np.asarray(n, dtype=float))
        ev = np.linalg.eigvals(transition_family(classes, grid, index, n, Ts, discretization))
        rho = np.maximum(np.max(np.abs(ev), axis=-1), base_rho)
        rho = np.where(n > 1, np.maximum(rho, added_rho), rho)
        return rho - 1.0

    def g1(n):
        return float(g(n)[0])

    counts = _count_grid(n_max)
    vals = g(counts)
    brackets = [(counts[i], counts[i + 1]) for i in range(counts.size - 1)
                if np.sign(vals[i]) != np.sign(vals[i + 1])]
    for i in range(1, counts.size - 1):
        a, b, c = vals[i - 1], vals[i], vals[i + 1]
        if not (np.sign(a) == np.sign(b) == np.sign(c) and abs(b) < 1e-3):
            continue
        sign = np.sign(b)
        if not ((b > a and b > c and sign < 0) or (b < a and b < c and sign > 0)):
            continue
        x = bounded_minimum(lambda x: sign * g1(x), counts[i - 1], counts[i + 1],
                            xatol=1e-6 * max(1.0, counts[i]))
        if np.sign(g1(x)) != sign:
            brackets += [(counts[i - 1], x), (x, counts[i + 1])]
    out = []
    for lo, hi in sorted(brackets):
        root = brentq(g1, lo, hi, xtol=1e-4)
        out.append((float(root), _crossing_frequency(classes, grid, index, root, Ts,
                                                     discretization, base_diff, added_alone)))
    return out


def _crossing_frequency(classes, grid, index, n, Ts, discretization, base_diff, added_alone):
    ev = [np.linalg.eigvals(transition_family(classes, grid, index, [n], Ts, discretization)[0])]
    ev += base_diff + ([added_alone] if n > 1 else [])
    ev = np.concatenate(ev)
    return _mode(ev[np.argmax(np.abs(ev))], Ts)[2]


def sampled_delay_limit(inverter: Inverter, Ts: float | None = None,
                        discretization: str = "tustin_prewarp", Td_max: float | None = None
                        ) -> tuple[float, float]:
    """The largest total delay for which ``inverter`` alone stays stable (cf. eq. 11).

    The sampled model splits ``Td`` into the computation delay
    ``lambda Ts = Td - Ts/2`` and the ZOH, and needs ``lambda >= 0``: the
    search therefore begins at ``Td = Ts/2`` (25 us at 20 kHz), not at 0.
    ``Td`` is scanned in steps of ``Ts/50`` up to ``Td_max`` and the first
    loss of stability is solved by Brent's method (to 1e-12 s).

    Parameters
    ----------
    inverter : Inverter
        Its ``Td`` is ignored; ``LT`` is included (stiff bus behind it).
    Ts : float, optional
        Sampling period [s]; default ``1/f_s`` of the plant (50 us).
    discretization : str, default "tustin_prewarp"
    Td_max : float, optional
        End of the search [s]; default ``10 Ts``.

    Returns
    -------
    Td_limit : float
        [s]
    frequency : float
        Of the eigenvalue pair on the unit circle there [Hz].

    Raises
    ------
    ValueError
        If the inverter is unstable already at ``Td = Ts/2``, or stays stable
        up to ``Td_max``.
    """
    if not isinstance(inverter, Inverter):
        raise PVHostingError(f"inverter must be an Inverter, got {type(inverter).__name__}")
    Ts = _period(Ts)
    check_discretization(discretization)
    Td_max = TD_MAX_PERIODS * Ts if Td_max is None else float(Td_max)
    if not (math.isfinite(Td_max) and Ts / 2 < Td_max <= TD_MAX_PERIODS * Ts):
        raise PVHostingError(f"Td_max must be in (Ts/2, {TD_MAX_PERIODS:g} Ts] = ({Ts / 2!r}, "
                         f"{TD_MAX_PERIODS * Ts!r}] s, got {Td_max!r}")
    def g(Td):
        return float(np.max(np.abs(alone_eigenvalues(inverter.with_delay(Td), Ts,
                                                     discretization)))) - 1.0

    Td0 = Ts / 2
    delay_split(Td0, Ts)
    if g(Td0) >= 0:
        raise PVHostingError(f"the inverter alone is unstable already at Td = Ts/2 = {Td0!r} s, the "
                         "smallest delay of the sampled model; no delay limit")
    grid = np.arange(Td0, Td_max + 1e-15, Ts / 50)
    prev = Td0
    for Td in grid[1:]:
        if g(Td) >= 0:
            root = brentq(g, prev, Td, xtol=1e-12)
            ev = alone_eigenvalues(inverter.with_delay(root * (1 + 1e-9)), Ts, discretization)
            return float(root), _mode(ev[np.argmax(np.abs(ev))], Ts)[2]
        prev = Td
    raise PVHostingError(f"the inverter alone stays stable up to Td_max = {Td_max!r} s; no delay limit "
                     "found")


def sampled_alone(inv: Inverter, delay: str, options: dict, role: str, count=None):
    """:class:`criteria.results.AloneInstability` of ``inv`` alone on a stiff bus by the
    spectral radius of its one-period transition matrix (:func:`alone_eigenvalues`;
    ``options`` may give ``Ts`` [s] and ``discretization``), or None if it is stable."""
    Ts = sampling_period(options.get("Ts"))
    ev = alone_eigenvalues(inv, Ts, options.get("discretization", "tustin_prewarp"))
    z = ev[np.argmax(np.abs(ev))]
    if abs(z) < 1:
        return None
    return AloneInstability(Td=inv.Td, frequency=float(abs(np.angle(z)) / (2 * np.pi * Ts)),
                            criterion=f"sampled (exact, Ts={Ts * 1e6:g} us)", role=role,
                            count=count)
