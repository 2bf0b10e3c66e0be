"""Grids as networks: a ladder of passive branches from the bus to an ideal source.

A :class:`Network` lists its elements from the common bus towards the
infinite source (a short circuit for small signals). The impedance seen at
the bus is built from the source end: a series element adds its impedance,
a shunt element is put in parallel (``Z / (1 + Z Y)``), a transformer refers
what lies behind it to the bus side (divide by ``ratio**2``) and adds its
leakage. All values are SI, referred to the voltage level where the element
sits; a transformer's leakage is referred to its bus side.

The ladder is a rational function of ``s``; its poles and zeros (from the
same ladder built on polynomials) give the resonances reported by
:meth:`Network.features` and the poles on the imaginary axis
(:attr:`Network.axis_poles`), e.g. ``f = 0`` for a series capacitor, which
the dq frame moves to ``+-f1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as P

from .checks import check_nonnegative, check_positive
from .parameters import Grid
from .ports import TWO_PI, Asymptote, DQPort
from .errors import PVHostingError

__all__ = ["Network"]


@dataclass(frozen=True)
class Network:
    """A passive grid as a ladder, bus first; build it with the methods below.

    Parameters
    ----------
    f1 : float, default 50
        Fundamental frequency [Hz] (compensation levels, tuned filters, dq).
    elements : tuple, default ()
        ``(type, values)`` pairs, bus first; prefer the builder methods.

    Examples
    --------
    >>> net = (Network(f1=50.0).shunt_capacitor(C=20e-6)
    ...        .line(R=0.01, L=1e-4, compensation=0.3).transformer(ratio=10.0, L=2e-5))
    """

    f1: float = 50.0
    elements: tuple = ()
    ports = 1
    frame = "siso"
    kind = "impedance"
    open_loop_rhp_poles = 0          # passive: poles in the closed left half-plane

    def __post_init__(self):
        object.__setattr__(self, "f1", check_positive("f1", self.f1, "Hz"))

    def _add(self, *element) -> "Network":
        return Network(self.f1, self.elements + (element,))

    # -- builder ---------------------------------------------------------------
    def series(self, R: float = 0.0, L: float = 0.0) -> "Network":
        """Series R-L branch: ``R`` [Ohm], ``L`` [H]."""
        return self._add("series", check_nonnegative("R", R, "Ohm"), check_nonnegative("L", L, "H"))

    def series_capacitor(self, C: float) -> "Network":
        """Series capacitor ``C`` [F]."""
        return self._add("capacitor", check_positive("C", C, "F"))

    def line(self, R: float = 0.0, L: float = 0.0, compensation: float = 0.0) -> "Network":
        """Series R-L line, optionally series-compensated.

        Parameters
        ----------
        R, L : float
            Line resistance [Ohm] and inductance [H].
        compensation : float, default 0
            Series capacitor's reactance as a fraction of the line reactance
            at ``f1`` [-], in [0, 1]: ``1/(w1 C) = k w1 L``.
        """
        net = self.series(R, L)
        k = check_nonnegative("compensation", compensation, "-")
        if k > 1:
            raise PVHostingError(f"compensation must be in [0, 1] [-], got {compensation!r}")
        if k == 0:
            return net
        if net.elements[-1][2] == 0:
            raise PVHostingError("compensation needs a line inductance L > 0 [H]")
        w1 = TWO_PI * self.f1
        return net.series_capacitor(1.0 / (k * w1**2 * net.elements[-1][2]))

    def shunt_capacitor(self, C: float) -> "Network":
        """Shunt capacitor (cable charging, capacitor bank) ``C`` [F]."""
        return self._add("shunt", 0.0, 0.0, check_positive("C", C, "F"))

    def tuned_filter(self, harmonic: float, C: float, quality: float = 30.0) -> "Network":
        """Shunt series R-L-C branch tuned to ``harmonic * f1``.

        ``L = 1 / ((h w1)**2 C)``, ``R = sqrt(L/C) / quality``.

        Parameters
        ----------
        harmonic : float
            Tuning order ``h`` [-], > 0.
        C : float
            Filter capacitance [F].
        quality : float, default 30
            Quality factor at the tuning frequency [-].
        """
        h = check_positive("harmonic", harmonic, "-")
        C = check_positive("C", C, "F")
        q = check_positive("quality", quality, "-")
        L = 1.0 / ((h * TWO_PI * self.f1) ** 2 * C)
        return self._add("shunt", math.sqrt(L / C) / q, L, C)

    def transformer(self, ratio: float = 1.0, L: float = 0.0, R: float = 0.0) -> "Network":
        """Transformer: leakage ``R + s L`` on the bus side [Ohm, H]; what follows
        (towards the source) is at ``ratio`` times the bus voltage [-]."""
        return self._add("transformer", check_positive("ratio", ratio, "-"),
                         check_nonnegative("R", R, "Ohm"), check_nonnegative("L", L, "H"))

    @classmethod
    def from_grid(cls, grid: Grid, f1: float = 50.0) -> "Network":
        """The network of a :class:`Grid`: one series R-L branch."""
        return cls(f1).series(grid.R, grid.L)

    # -- evaluation ------------------------------------------------------------
    def response(self, s) -> np.ndarray:
        """Impedance at the bus ``Z(s)`` [Ohm] at ``s`` [rad/s], shape of ``s``."""
        s = np.asarray(s, dtype=complex)
        Z = np.zeros(s.shape, dtype=complex)
        with np.errstate(divide="ignore", invalid="ignore"):
            for el in reversed(self.elements):
                if el[0] == "series":
                    Z = Z + (el[1] + s * el[2])
                elif el[0] == "capacitor":
                    Z = Z + 1.0 / (s * el[1])
                elif el[0] == "shunt":           # R + sL + 1/(sC), admittance sC/(s R C + s^2 L C + 1)
                    R, L, C = el[1:]
                    Y = s * C / (1.0 + s * C * (R + s * L))
                    Z = Z / (1.0 + Z * Y)
                else:
                    Z = Z / el[1] ** 2 + (el[2] + s * el[3])
        return Z

    def rational(self) -> tuple[np.ndarray, np.ndarray]:
        """``Z(s) = num(x) / den(x)`` with ``x = s / w1``: ascending coefficients."""
        w1 = TWO_PI * self.f1
        num, den = np.zeros(1), np.ones(1)
        for el in reversed(self.elements):
            if el[0] == "series":                                   # + R + L w1 x
                num = P.polyadd(num, P.polymul(den, [el[1], el[2] * w1]))
            elif el[0] == "capacitor":                              # + 1/(C w1 x)
                num = P.polyadd(P.polymul(num, [0, 1]), den / (el[1] * w1))
                den = P.polymul(den, [0, 1])
            elif el[0] == "shunt":                                  # Y = yn / yd
                R, L, C = el[1:]
                yn, yd = np.array([0, C * w1]), np.array([1, R * C * w1, L * C * w1**2])
                num, den = P.polymul(num, yd), P.polyadd(P.polymul(den, yd), P.polymul(num, yn))
            else:
                num = P.polyadd(num / el[1] ** 2, P.polymul(den, [el[2], el[3] * w1]))
        return _trim(num), _trim(den)

    def poles_zeros(self) -> tuple[np.ndarray, np.ndarray]:
        """Poles and zeros of ``Z(s)`` [rad/s] (common factors are not cancelled)."""
        num, den = self.rational()
        w1 = TWO_PI * self.f1
        return (P.polyroots(den) * w1 if den.size > 1 else np.zeros(0),
                P.polyroots(num) * w1 if num.size > 1 else np.zeros(0))

    def features(self) -> tuple:
        """Resonances ``(centre, half_width)`` [Hz]: complex or imaginary poles and
        zeros, centre ``|p| / 2 pi``, half width 30 % of it."""
        poles, zeros = self.poles_zeros()
        out = set()
        for r in np.concatenate([poles, zeros]):
            if r.imag > 1e-9 * abs(r):
                f = abs(r) / TWO_PI
                out.add((round(float(f), 9), round(0.3 * float(f), 9)))
        return tuple(sorted(out))

    @property
    def axis_poles(self) -> tuple:
        """Frequencies ``>= 0`` [Hz] of the poles of ``Z`` on the imaginary axis."""
        poles, _ = self.poles_zeros()
        scale = max(np.abs(poles).max(initial=0.0), TWO_PI * self.f1)
        on_axis = poles[np.abs(poles.real) <= 1e-9 * scale]
        return tuple(sorted({round(float(abs(p.imag)) / TWO_PI, 9) for p in on_axis}))

    def asymptote(self) -> Asymptote:
        """``Z ~ c s**k`` from the degrees and leading coefficients of :meth:`rational`."""
        num, den = self.rational()
        if not np.any(num):
            return Asymptote(0.0, 0)
        k = num.size - den.size
        return Asymptote(num[-1] / den[-1] / (TWO_PI * self.f1) ** k, k)

    def limit_at_infinity(self):
        """0, ``R`` or ``inf`` [Ohm]."""
        return self.asymptote().limit()

    def statespace(self):
        """``None``."""
        return None

    def in_frame(self, frame: str):
        """This network as a port in ``frame`` (``"dq"``: a :class:`DQPort` at ``f1``)."""
        if frame == "siso":
            return self
        if frame == "dq":
            return DQPort(self, self.f1)
        raise PVHostingError(f"frame must be siso or dq; got {frame!r}")


def _trim(c: np.ndarray) -> np.ndarray:
    c = np.atleast_1d(np.asarray(c, dtype=float))
    nz = np.flatnonzero(np.abs(c) > 1e-14 * np.abs(c).max(initial=0.0))
    return c[: nz[-1] + 1] if nz.size else np.zeros(1)
