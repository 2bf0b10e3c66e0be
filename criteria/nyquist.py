"""Impedance-ratio Nyquist criterion for inverters on one common bus.

The grid-side currents of eqs. 13 and 15 share the characteristic equation
``1 + L(s) = 0`` with the minor-loop gain

    L(s) = Z_g(s) * sum_k N_k Y_pv,k(s)                         (eqs. 12, 15)

``Z_g`` has no right-half-plane poles, so the open-loop RHP poles ``P`` are
those of the inverters alone on a stiff bus: the RHP zeros of each class's
characteristic function, counted here by the argument principle along the
imaginary axis (exact for the retarded quasi-polynomial of ``exp(-s Td)``).
The closed loop has ``Z = P + N`` RHP poles, ``N`` the clockwise
encirclements of -1 by ``L(j w)`` over the whole contour (negative
frequencies by conjugate symmetry; the large arc maps to the real limit
``L(inf) = L_g sum N_k / (L2_k + LT_k)``).

The aggregated loop tells about the common mode of each class; the
differential modes between identical inverters of a class (count > 1) see a
stiff bus, so a class that is unstable alone makes the plant unstable
whenever its count exceeds one.

Feeders. Class ``k`` may reach the bus through a feeder ``Z_f,k`` (a Grid,
``R + s L``) that its ``N_k`` inverters share (a collector cable, one per
class). The class then loads the bus with ``N_k Y_k / d_k``, ``d_k = 1 +
N_k Y_k Z_f,k``, and the characteristic function is the determinant of the
generalized criterion (:mod:`criteria.generalized`),

    det(I + L) = prod_k d_k + Z_g sum_k N_k Y_k prod_{j != k} d_j,

with the same open-loop RHP poles ``P`` (those of the ``Y_k``). The
differential currents inside a class sum to zero in its feeder, so they
still see a stiff terminal: the class alone is judged without its feeder.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance import Grid, norton
from impedance.delay import check_delay_model
from impedance.norton_model import grid_impedance
from impedance.sweeps import check_frequency
from impedance.ports import GridPort, axis_poles_of, product_limit

from .alone import alone_notes, port_alone_verdict, settled_top
from .bandlimited import bandlimited_verdict
from .loci import (asymptote_coefficient, class_features, class_port, is_band_limited,
                   merge_population, stability_rule, weighted)
from .results import Verdict
from .population import check_feeders, check_grid, check_population
from .winding import base_omega, nyquist_turns
from impedance.errors import PVHostingError

__all__ = ["NyquistVerdict", "ModelLoop", "nyquist_verdict", "minor_loop_gain"]

TWO_PI = 2 * np.pi


def minor_loop_gain(population, grid: Grid, s, delay: str = "exact") -> np.ndarray:
    """Minor-loop gain ``L(s) = Z_g(s) sum_k N_k Y_pv,k(s)`` [-] at ``s`` [rad/s]."""
    pop = check_population(population)
    check_delay_model(delay)
    s = np.asarray(s, dtype=complex)
    total = sum(n * norton(inv, s, delay).Y_pv for inv, n in pop)
    return grid_impedance(grid, s) * total


@dataclass(frozen=True)
class NyquistVerdict(Verdict):
    """Verdict of the impedance-ratio Nyquist criterion, with its evidence.

    Attributes
    ----------
    stable : bool
        No closed-loop RHP pole (``Z = P + N = 0``) and no class with
        count > 1 unstable alone.
    encirclements : int
        ``N``: clockwise encirclements of -1 by ``L(j w)``, whole contour.
    open_loop_rhp_poles : int
        ``P``: RHP poles of ``L``, the sum over classes present.
    closed_loop_rhp_poles : int
        ``Z = P + N`` of the aggregated loop.
    alone : tuple of AloneVerdict
        Each class alone on a stiff bus, in the order of ``population``.
    closest_approach : float
        ``min |1 + L(j w)|`` [-].
    closest_frequency : float
        Where it occurs [Hz].
    crossings : tuple of (float, float)
        ``(frequency [Hz], Re L)`` where ``L`` crosses the negative real axis.
    count_residual : float
        Distance of the raw encirclement count from a whole number.
    converged : bool
        The refinement resolved every turn of the locus.
    population : tuple
        The population judged (merged, zero counts dropped).
    delay : str
        Delay model.
    frequency : ndarray
        Grid used, after refinement [Hz].
    L : ndarray
        ``L(j 2 pi frequency)``.
    notes : tuple of str
        Plain-language remarks (an inverter unstable alone, a count that is
        not whole, an unresolved locus).
    """
    stable: bool
    encirclements: int
    open_loop_rhp_poles: int
    closed_loop_rhp_poles: int
    alone: tuple
    closest_approach: float
    closest_frequency: float
    crossings: tuple
    count_residual: float
    converged: bool
    population: tuple
    delay: str
    frequency: np.ndarray = field(repr=False)
    L: np.ndarray = field(repr=False)
    notes: tuple = ()
    method: str = "nyquist"
    decided: bool = True


def _negative_crossings(f, L):
    im = L.imag
    idx = np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (im[:-1] != 0))[0]
    out = []
    for i in idx:
        t = im[i] / (im[i] - im[i + 1])
        re = L.real[i] + t * (L.real[i + 1] - L.real[i])
        if re < 0:
            out.append((float(f[i] + t * (f[i + 1] - f[i])), float(re)))
    return tuple(out)


class ModelLoop:
    """The classes of a population, evaluated together for many count vectors.

    ``classes`` are Inverters or model ports (with an ``asymptote``), ``grid`` a
    Grid or an impedance port (e.g. a Network). ``feeders`` (one Grid per class,
    or None) are the class feeders of the module docstring; without any,
    ``F = 1 + Z_g sum_k N_k Y_k`` (eq. 15). Responses, resonances (for the
    grid), the limit at infinity and the axis poles come from the ports.
    """

    def __init__(self, inverters, grid, delay, feeders=None):
        self.inverters = tuple(inverters)
        self.grid = grid
        self.delay = delay
        self.ports = tuple(class_port(c, delay) for c in self.inverters)
        self.grid_port = check_grid(grid, ports=True)
        fd = None if feeders is None else tuple(feeders)
        self.feeders = fd if fd is not None and any(f.L or f.R for f in fd) else None
        self._alone = {}

    def features(self):
        """Resonances of the classes and of the grid [Hz]."""
        return class_features(self.ports) + list(self.grid_port.features())

    @property
    def axis_poles(self):
        """Poles of the grid on the imaginary axis [rad/s] (e.g. a series capacitor)."""
        return tuple(TWO_PI * p for p in axis_poles_of(self.grid_port))

    def F(self, counts, w):
        """``det(I + L)`` for a (n_pop, n_class) array of counts at ``w`` [rad/s]."""
        return 1.0 + self.L(counts, 1j * np.asarray(w, dtype=float))

    def alone(self, inv):
        if inv not in self._alone:
            self._alone[inv] = port_alone_verdict(inv, self.delay)
        return self._alone[inv]

    def F_inf(self, counts):
        """``det(I + L)`` at infinity from the ports' asymptotes: with classes
        ``Y_k ~ h_k / s`` and a grid ``Z_g ~ L_g s`` it is ``1 + L_g sum N_k h_k``."""
        h = np.array([asymptote_coefficient(p.asymptote(), -1, "class") for p in self.ports])
        ga = self.grid_port.asymptote()
        if ga.power <= 1 and all(p.asymptote().power <= -1 for p in self.ports):
            Lg = asymptote_coefficient(ga, 1, "grid")
            g = None
        else:       # other shapes: the product of the asymptotes, class by class
            g = np.array([complex(product_limit(ga, p.asymptote())) for p in self.ports])
            g = g.real if not np.any(g.imag) else g
        if self.feeders is None:
            return 1.0 + (Lg * (counts @ h) if g is None else counts @ g)
        if g is not None:
            raise PVHostingError("feeders need classes that decay like 1/s and a grid that grows at "
                             "most like s at infinity")
        Lf = np.array([asymptote_coefficient(GridPort(f).asymptote(), 1, "feeder") for f in self.feeders])
        return _feeder_det(counts, h, Lf, Lg)

    def judge(self, counts, omega=None):
        """Verdict pieces for each row of ``counts``; ``omega`` a user grid or None."""
        counts = np.atleast_2d(np.asarray(counts, dtype=float))
        F_inf = self.F_inf(counts)
        func = lambda w: self.F(counts, w)                      # noqa: E731
        if omega is None:
            lim = lambda w: np.broadcast_to(F_inf[:, None], (counts.shape[0], np.size(w)))  # noqa: E731
            f_top = settled_top(func, lim, 1e5, 0.5)
            omega = base_omega(self.features(), f_top)
        else:
            end = func(omega[-max(len(omega) // 20, 1):])
            dev = np.abs(end - F_inf[:, None]) / np.abs(F_inf[:, None])
            if np.any(dev >= 0.5):
                raise PVHostingError(
                    f"frequency range too narrow to decide: at f_max = {omega[-1] / TWO_PI:.4g} Hz "
                    f"the locus 1 + L is still {dev.max():.2g} (relative) away from its limit "
                    f"at infinity; extend the grid to higher frequencies")
            if omega[0] > 0:
                omega = np.concatenate([[0.0], omega])
        turns = nyquist_turns(lambda s: self.L(counts, s), omega, limit=F_inf - 1.0,
                              axis_poles=self.axis_poles)
        raw = turns.turns                  # counter-clockwise turns over the whole contour
        n_ccw = np.rint(raw).astype(int)
        P = np.array([sum(self.alone(inv).rhp_zeros for inv, n in zip(self.inverters, row) if n > 0)
                      for row in counts])
        return turns.axis, -n_ccw, P, np.abs(raw - n_ccw)

    def verdicts(self, counts, omega=None):
        """:meth:`judge` plus :func:`stability_rule`: ``(pc, N, P, residual, stable)``."""
        counts = np.atleast_2d(np.asarray(counts, dtype=float))
        pc, N, P, residual = self.judge(counts, omega)
        alone = [self.alone(inv).stable for inv in self.inverters]
        return pc, N, P, residual, stability_rule(N + P, alone, counts, residual, pc.converged)

    def L(self, counts, s):
        """``F - 1`` for a (n_pop, n_class) array of counts at complex ``s``: the
        minor-loop gain without feeders, ``det(I + L) - 1`` with them."""
        s = np.asarray(s, dtype=complex)
        Y = np.stack([p.response(s) for p in self.ports])
        Zg = self.grid_port.response(s)
        if self.feeders is None:
            return Zg * weighted(counts, Y)
        Zf = np.stack([grid_impedance(f, s) for f in self.feeders])
        return _feeder_det(counts, Y, Zf, Zg) - 1.0


def _feeder_det(counts, Y, Zf, Zg):
    """``prod_k d_k + Z_g sum_k N_k Y_k prod_{j != k} d_j``, ``d_k = 1 + N_k Y_k Z_f,k``
    (module docstring); ``counts`` (n_pop, K), ``Y`` and ``Zf`` (K, ...) broadcast
    against the frequency axis, no division (finite where a ``d_k`` vanishes)."""
    counts = np.asarray(counts, dtype=float)
    extra = (slice(None),) * 2 + (None,) * (np.ndim(Y) - 1)
    NY = counts[extra] * np.asarray(Y)[None]               # (n_pop, K, ...)
    d = 1.0 + NY * np.asarray(Zf)[None]
    K = counts.shape[1]
    out = np.prod(d, axis=1)
    for k in range(K):
        others = np.prod(np.delete(d, k, axis=1), axis=1) if K > 1 else 1.0
        out = out + Zg * NY[:, k] * others
    return out


def nyquist_verdict(population, grid: Grid, delay: str = "exact", frequency=None,
                    feeders=None) -> NyquistVerdict:
    """Judge a population by the impedance-ratio Nyquist criterion.

    Parameters
    ----------
    population : sequence of (Inverter or Port, count)
        Classes on the common bus; counts >= 0, not all zero. A class may be
        an admittance port such as an :class:`impedance.Scan`; when any port
        is band-limited (a Scan) the band-limited criterion of
        :mod:`criteria.bandlimited` judges (its verdict states its assumptions).
    grid : Grid, Network or Port
        Grid seen from the bus: a Grid, an :class:`impedance.Network`, or an
        impedance port such as an :class:`impedance.Scan` (an admittance scan
        is inverted).
    delay : str, default "exact"
        Delay model of the model inverters.
    frequency : array_like, optional
        Starting grid [Hz]; refined adaptively. By default one is built
        around the model's resonances and extended until the locus settles.
        A user grid whose top end the locus has not settled at is an error.
    feeders : sequence of (Grid or None), optional
        One per class of ``population``, in its order: a series ``R + s L``
        between the class and the bus, shared by the class's inverters (module
        docstring). With feeders, classes are not merged (each has its own).

    Returns
    -------
    NyquistVerdict
        With feeders, ``L`` holds ``det(I + L) - 1`` of the generalized
        criterion, whose winding decides.
    """
    pop = check_population(population, ports=True)
    check_delay_model(delay)
    gp = check_grid(grid, ports=True)
    fd = check_feeders(feeders, len(pop))
    if is_band_limited(gp) or any(is_band_limited(class_port(c, delay)) for c, _ in pop):
        return bandlimited_verdict(pop, grid, delay=delay, feeders=fd, frequency=frequency)
    omega = None
    if frequency is not None:
        omega = TWO_PI * check_frequency(frequency)
    if fd is None:
        merged = merge_population(pop)
        loop = ModelLoop([inv for inv, _ in merged], grid, delay)
    else:
        keep = [k for k, (_, n) in enumerate(pop) if n > 0]
        merged = tuple(pop[k] for k in keep)
        loop = ModelLoop([inv for inv, _ in merged], grid, delay, [fd[k] for k in keep])
    counts = np.array([[n for _, n in merged]])
    pc, N, P, residual, stable = loop.verdicts(counts, omega)
    return _verdict(loop, merged, pc, N[0], P[0], residual[0], bool(stable[0]), pc.values[0])


def _verdict(loop, merged, pc, N, P, residual, stable, F):
    alone = tuple(loop.alone(inv) for inv in loop.inverters)
    notes = []
    notes += alone_notes(merged, alone, loop.delay)
    if residual > 0.1:
        notes.append(f"encirclement count not whole (off by {residual:.2f}); locus may pass through -1")
    if not pc.converged:
        notes.append("refinement did not resolve the locus near -1: marginal case")
    Z = int(P + N)
    f = pc.omega / TWO_PI
    L = F - 1.0
    i = int(np.argmin(np.abs(F)))
    return NyquistVerdict(stable=stable, encirclements=int(N), open_loop_rhp_poles=int(P),
                          closed_loop_rhp_poles=Z, alone=alone,
                          closest_approach=float(np.abs(F[i])), closest_frequency=float(f[i]),
                          crossings=_negative_crossings(f, L), count_residual=float(residual),
                          converged=bool(pc.converged), population=merged, delay=loop.delay,
                          frequency=f, L=L, notes=tuple(notes))
