"""Generalized Nyquist criterion: inverter classes as ports of a return-ratio matrix.

Class ``k`` (``N_k`` identical inverters) reaches the common bus through a
feeder impedance ``Z_f,k`` that its inverters share (its collector cable or
transformer; zero by default), and the bus reaches the grid through ``Z_g``.
With the port voltage ``u_k`` at the class's terminal and the Norton model
``i_k = H_pv,k i* - Y_pv,k u_k`` (eq. 7),

    u = M i,   M[k, j] = Z_g N_j + delta_kj Z_f,k N_k,

so the closed loop is ``det(I + Y M) = 0`` with the return-ratio matrix
``L = Y M``, ``Y = diag(Y_pv,k)``. Its eigenvalues are the characteristic
loci; their encirclements of -1 add up to the winding of ``det(I + L)``.
For ``Z_f = 0``, ``M`` has rank one and ``det(I + L) = 1 + Z_g sum N_k Y_pv,k``:
the scalar impedance-ratio criterion (eq. 15).

A feeder is one element per class: the ``N_k`` inverters of class ``k`` share
it (their currents add up in it). The differential currents between them sum
to zero in the feeder, so those modes see a stiff terminal: a class unstable
alone (judged without its feeder) with ``N_k > 1`` makes the plant unstable,
whatever the feeders and the grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance import Grid
from impedance.delay import check_delay_model
from impedance.norton_model import grid_impedance
from impedance.ports import GridPort, axis_poles_of

from .alone import alone_notes, port_alone_verdict, settled_top
from .bandlimited import bandlimited_verdict
from .loci import (asymptote_coefficient, class_features, class_port, is_band_limited,
                   stability_rule, track)
from .results import Verdict
from .population import Feeders, GridLike, Population, check_feeders, check_grid, check_population
from .winding import base_omega, nyquist_turns

__all__ = ["GeneralizedVerdict", "return_ratio", "generalized_nyquist"]

TWO_PI = 2 * np.pi


def _feeders(feeders, n):
    fd = check_feeders(feeders, n)
    return [Grid(L=0.0)] * n if fd is None else list(fd)


def return_ratio(population, grid: Grid, s, feeders=None, delay: str = "exact") -> np.ndarray:
    """Return-ratio matrix ``L(s) = diag(Y_pv,k) M(s)``, shape ``(s.size, K, K)``.

    Parameters
    ----------
    population : sequence of (Inverter or Port, count)
        The ``K`` classes (ports), in order.
    grid : Grid, Network or impedance Port
    s : array_like of complex
        [rad/s]
    feeders : sequence of Grid, optional
        Series impedance between each class and the bus, shared by the class.
    delay : str
    """
    pop = check_population(population, ports=True)
    check_delay_model(delay)
    fd = _feeders(feeders, len(pop))
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    N = np.array([n for _, n in pop])
    Y = np.stack([class_port(c, delay).response(s) for c, _ in pop], axis=-1)  # (S, K)
    Zg = check_grid(grid, ports=True).response(s)[:, None, None]
    Zf = np.stack([grid_impedance(f, s) for f in fd], axis=-1)                 # (S, K)
    M = Zg * N[None, None, :] + np.einsum("sk,kj->skj", Zf * N, np.eye(len(pop)))
    return Y[:, :, None] * M


@dataclass(frozen=True)
class GeneralizedVerdict(Verdict):
    """Verdict of the generalized Nyquist criterion, with its evidence.

    Attributes
    ----------
    stable : bool
    encirclements : int
        Clockwise encirclements of the origin by ``det(I + L)`` (whole contour).
    eigenlocus_encirclements : tuple of float
        Clockwise encirclements of -1 by each tracked characteristic locus;
        they add up to ``encirclements``.
    open_loop_rhp_poles : int
    closed_loop_rhp_poles : int
    frequency : ndarray
        Grid used [Hz].
    eigenloci : ndarray
        Characteristic loci, shape ``(frequency.size, K)``, continuous in frequency.
    det : ndarray
        ``det(I + L)`` on the grid.
    alone : tuple of AloneVerdict
        Each port's inverter alone on a stiff bus (without its feeder).
    notes : tuple of str
        Plain-language remarks: a class unstable alone (with ``N > 1`` its
        differential modes, which see a stiff terminal, make the plant
        unstable), a count that is not whole, an unresolved locus.
    """
    stable: bool
    encirclements: int
    eigenlocus_encirclements: tuple
    open_loop_rhp_poles: int
    closed_loop_rhp_poles: int
    converged: bool
    frequency: np.ndarray = field(repr=False)
    eigenloci: np.ndarray = field(repr=False)
    det: np.ndarray = field(repr=False)
    delay: str = "exact"
    method: str = "generalized"
    alone: tuple = ()
    notes: tuple = ()
    decided: bool = True


def generalized_nyquist(population: Population, grid: GridLike, feeders: Feeders = None,
                        delay: str = "exact") -> GeneralizedVerdict:
    """Judge a multi-port population by the generalized Nyquist criterion.

    Parameters
    ----------
    population : sequence of (Inverter or Port, count)
        Each class is a port; counts > 0 (a class with count 0 is no port).
        With a band-limited port (a Scan, or any dq port) the band-limited
        criterion of :mod:`criteria.bandlimited` judges (2K x 2K for dq).
    grid : Grid, Network or impedance Port (e.g. a Scan)
    feeders : sequence of (Grid or None), optional
        Per-class series impedance to the bus, shared by the class's
        inverters, one per class in population order (default none).
    delay : str, default "exact"

    Returns
    -------
    GeneralizedVerdict
    """
    full = check_population(population, ports=True)
    check_delay_model(delay)
    gp = check_grid(grid, ports=True)
    if is_band_limited(gp) or any(is_band_limited(class_port(c, delay)) for c, _ in full):
        return bandlimited_verdict(full, grid, delay=delay, feeders=check_feeders(feeders, len(full)),
                                   generalized=True)
    pop = tuple((inv, n) for inv, n in full if n > 0)
    fd = _feeders(feeders, len(full))
    fd = [f for f, (_, n) in zip(fd, full) if n > 0]
    K = len(pop)
    invs = [inv for inv, _ in pop]
    ports = [class_port(c, delay) for c in invs]
    N = np.array([n for _, n in pop])
    # limit at infinity from the asymptotes: Y_k ~ h_k / s, Z ~ L s
    h = np.array([asymptote_coefficient(p.asymptote(), -1, "class") for p in ports])
    Lg = asymptote_coefficient(gp.asymptote(), 1, "grid")
    Lf = [asymptote_coefficient(GridPort(f).asymptote(), 1, "feeder") for f in fd]
    L_inf = h[:, None] * (Lg * N[None, :] + np.diag([lf * n for lf, n in zip(Lf, N)]))
    det_inf = np.linalg.det(np.eye(K) + L_inf)

    def det_minus_one(s):
        return np.linalg.det(np.eye(K) + return_ratio(pop, grid, s, fd, delay)) - 1.0

    f_top = settled_top(lambda w: det_minus_one(1j * w) + 1.0,
                         lambda w: np.full(np.size(w), det_inf), 1e5, 0.5)
    omega = base_omega(class_features(ports) + list(gp.features()), f_top)
    turns = nyquist_turns(det_minus_one, omega, limit=det_inf - 1.0,
                          axis_poles=tuple(TWO_PI * p for p in axis_poles_of(gp)))
    n_ccw = int(np.rint(turns.turns))
    w = turns.axis.omega
    loci = track(np.linalg.eigvals(return_ratio(pop, grid, 1j * w, fd, delay)))
    lam_inf = np.linalg.eigvals(L_inf)
    per_locus = []
    for k in range(K):
        col = 1.0 + loci[:, k]
        delta = np.sum(np.angle(col[1:] / col[:-1]))
        tail = np.angle((1.0 + lam_inf[np.argmin(np.abs(lam_inf - loci[-1, k]))]) / col[-1])
        per_locus.append(-(delta + tail) / np.pi)
    alone = [port_alone_verdict(inv, delay) for inv in invs]
    P = sum(a.rhp_zeros for a in alone)
    Z = P - n_ccw
    residual = float(abs(turns.turns - n_ccw))
    stable = bool(stability_rule([Z], [a.stable for a in alone], N[None, :],
                                 [residual], turns.converged)[0])
    notes = alone_notes(pop, alone, delay)
    if residual > 0.1:
        notes.append(f"encirclement count not whole (off by {residual:.2f}); det(I + L) may pass "
                     "through 0")
    if not turns.converged:
        notes.append("refinement did not resolve the locus near 0: marginal case")
    return GeneralizedVerdict(stable=stable, encirclements=-n_ccw,
                              eigenlocus_encirclements=tuple(float(x) for x in per_locus),
                              open_loop_rhp_poles=int(P), closed_loop_rhp_poles=int(Z),
                              converged=turns.converged, frequency=w / TWO_PI, eigenloci=loci,
                              det=turns.axis.values, delay=delay, alone=tuple(alone),
                              notes=tuple(notes))
