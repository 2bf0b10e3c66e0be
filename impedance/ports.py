"""One port protocol: what a criterion may ask of an inverter class or a grid.

A *port* is a linear element seen at the common bus: its frequency response on
any complex ``s``, what is known of its open-loop right-half-plane poles, the
frequencies where its response turns fast (for grid refinement), its
behaviour at infinite frequency and, optionally, a state space. Criteria
consume ports and never read model internals (``L2 + LT``, ``Cf``, ...).

Frames
------
``"siso"``: one complex value per ``s``, the stationary-frame (positive
sequence) response of a symmetric three-phase element. ``"dq"``: 2 x 2
real-frame matrices ``[[dd, dq], [qd, qq]]`` in a frame rotating at ``f1``.
For a symmetric element with a real-coefficient response ``Y(s)`` the space
vector in the rotating frame sees ``Y(s + j w1)``; splitting into real d and q
parts gives (:func:`siso_to_dq`)::

    Ydd = Yqq = (Y(s + j w1) + Y(s - j w1)) / 2
    Ydq = -Yqd = j (Y(s + j w1) - Y(s - j w1)) / 2

The sign is fixed by the R-L impedance ``R + s L``, whose dq matrix is
``[[R + s L, -w1 L], [w1 L, R + s L]]``. Conversely ``Y(s + j w1) =
Ydd(s) - j Ydq(s)`` and ``Y(s - j w1) = Ydd(s) + j Ydq(s)``.

Behaviour at infinity
---------------------
:class:`Asymptote` ``(coefficient, power)`` says ``response(s) ~
coefficient * s**power`` as ``|s| -> inf``; the loop ``Z_g * Y`` then tends to
the product of coefficients when the powers add to zero
(:func:`product_limit`). For the paper's inverter ``Y_pv ~ 1 / ((L2 + LT) s)``
and for an R-L grid ``Z_g ~ L s``: the real limit ``L / (L2 + LT)`` that
``criteria.nyquist`` uses for the large arc.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .delay import check_delay_model
from .norton_model import grid_impedance, norton
from .checks import check_positive
from .parameters import Grid, Inverter, check_inverter, check_rl_grid, lcl_resonance
from .powerflow import ClassPoint
from .statespace import inverter_statespace
from .errors import PVHostingError

__all__ = ["DQClassPort", "Port", "Asymptote", "InverterPort", "GridPort", "DQPort", "as_port", "siso_to_dq",
           "dq_from_parts", "dq_to_siso_parts", "frame_shifted", "product_limit", "as_kind",
           "check_grid", "FRAMES", "KINDS"]

TWO_PI = 2 * np.pi
#: Most points x frequencies that the dq models' written-out 2 x 2 algebra forms at once
#: (a block of frequencies at a time: the temporaries stay in cache)
BLOCK = 4096
FRAMES = ("siso", "dq")
KINDS = ("admittance", "impedance")


@runtime_checkable
class Port(Protocol):
    """What criteria consume: a linear element at the common bus.

    Attributes
    ----------
    ports : int
        1 for ``frame="siso"``, 2 for ``frame="dq"``.
    frame : str
        ``"siso"`` or ``"dq"``.
    kind : str
        ``"admittance"`` [S] or ``"impedance"`` [Ohm].
    open_loop_rhp_poles : int or None
        Right-half-plane poles of the response, ``None`` when unknown.

    Optional members, read through the accessors below (which state what their
    absence means), so that no criterion probes a port:

    ``band`` : (float, float)
        ``(f_min, f_max)`` [Hz] where the response is known, for a port known by
        samples (a scan, with ``frequency`` and ``values``); absent: the whole
        axis (:func:`band_of`, :func:`is_sampled`).
    ``axis_poles`` : tuple of float
        Declared poles on the imaginary axis [Hz]; absent: none (:func:`axis_poles_of`).
    ``asymptote()`` : Asymptote or None
        Behaviour at infinity; absent: unknown (:func:`asymptote_of`).
    ``f1`` : float
        Frame frequency of a dq port [Hz]; absent: 50 (:func:`f1_of`).
    ``to_frame(frame)`` or ``in_frame(frame)``
        The same element in another frame; absent: a frame-symmetric siso port
        is viewed in dq by :class:`DQPort` (:func:`in_frame`).
    ``label``, ``operating_point``, ``Td``
        Descriptions for reports (:func:`label_of`, :func:`operating_point_of`).
    """

    ports: int
    frame: str
    kind: str
    open_loop_rhp_poles: int | None

    def response(self, s) -> np.ndarray:
        """Response at complex frequencies ``s`` [rad/s]: shape ``s.shape``
        (siso) or ``s.shape + (2, 2)`` (dq); [S] or [Ohm]."""

    def features(self) -> tuple:
        """``(centre, half_width)`` pairs [Hz] where the response turns fast."""

    def limit_at_infinity(self):
        """Limit of the response as ``|s| -> inf`` (complex or (2, 2)), ``inf`` if it
        grows, ``None`` if unknown."""

    def statespace(self):
        """A state-space model, or ``None``."""


_PORT_MEMBERS = ("ports", "frame", "kind", "open_loop_rhp_poles", "response", "features",
                 "limit_at_infinity", "statespace")


def is_port(obj) -> bool:
    """True when ``obj`` has every member of :class:`Port` (what
    ``isinstance(obj, Port)`` checks, without the protocol machinery's cost)."""
    return all(hasattr(obj, name) for name in _PORT_MEMBERS)


def band_of(port):
    """``(f_min, f_max)`` [Hz] of a port known by samples, None for a model (whole axis)."""
    return getattr(port, "band", None)


def is_sampled(port) -> bool:
    """A port known by samples (a Scan or a reading of one): ``frequency``, ``values``
    and ``band``."""
    return all(hasattr(port, a) for a in ("frequency", "values", "band"))


def axis_poles_of(port) -> tuple:
    """Declared poles on the imaginary axis [Hz] (none if the port declares none)."""
    return tuple(getattr(port, "axis_poles", ()))


def asymptote_of(port):
    """The port's :class:`Asymptote`, or None when it says nothing about infinity."""
    fn = getattr(port, "asymptote", None)
    return None if fn is None else fn()


def f1_of(port) -> float:
    """Frame frequency [Hz] of a dq port (50 if it does not say)."""
    return float(getattr(port, "f1", 50.0))


def label_of(port):
    """What names a port in a report (a file name, ...), or None."""
    return getattr(port, "label", None)


def operating_point_of(port):
    """The operating point a port was scanned at (a mapping), or None."""
    return getattr(port, "operating_point", None)


def delay_of(port) -> float:
    """Total digital delay ``Td`` [s] of an inverter port, NaN when it has none (a scan)."""
    return float(getattr(port, "Td", float("nan")))


def in_frame(port, frame: str, f1: float = 50.0):
    """``port`` in ``frame``: itself, its own conversion (``to_frame`` of a scan,
    ``in_frame`` of a network), or a siso port viewed in dq by :class:`DQPort`."""
    if port.frame == frame:
        return port
    if frame == "siso":
        raise PVHostingError("a dq port cannot join a siso criterion here")
    if hasattr(port, "to_frame"):
        return port.to_frame("dq")
    if hasattr(port, "in_frame"):
        return port.in_frame("dq")
    return DQPort(port, f1)


@dataclass(frozen=True)
class Asymptote:
    """``response(s) ~ coefficient * s**power`` as ``|s| -> inf``.

    Attributes
    ----------
    coefficient : complex or ndarray (2, 2)
        Leading coefficient [S s**-power or Ohm s**-power].
    power : int
        Exponent of ``s``.
    """
    coefficient: complex | np.ndarray
    power: int

    def limit(self):
        """The limit at infinity: 0, the coefficient, or ``inf``."""
        c = np.asarray(self.coefficient, dtype=complex)
        if self.power < 0 or not np.any(c):
            return np.zeros_like(c)[()]
        if self.power == 0:
            return c[()]
        return np.where(c != 0, complex(np.inf), 0)[()] if c.ndim else complex(np.inf)


def product_limit(*asymptotes: Asymptote):
    """Limit at infinity of the product of responses with these asymptotes.

    Scalars multiply; (2, 2) coefficients are matrix products in the order
    given. ``ValueError`` when the product grows without bound.
    """
    if any(a is None for a in asymptotes):
        raise PVHostingError("limit at infinity unknown: a factor has no asymptote (e.g. a scan)")
    coef = asymptotes[0].coefficient
    power = asymptotes[0].power
    for a in asymptotes[1:]:
        coef = np.matmul(coef, a.coefficient) if np.ndim(coef) else coef * a.coefficient
        power += a.power
    return Asymptote(coef, power).limit() if power <= 0 or not np.any(coef) else _improper(power)


def as_kind(port, kind: str, name: str, role: str):
    """``port`` as a port of ``kind``: as is, or, if it is of the other kind,
    inverted by its ``to_kind`` (e.g. a Scan); ``ValueError`` naming ``name``
    (the parameter) and ``role`` (e.g. "the grid") when it cannot be."""
    other, = (k for k in KINDS if k != kind)
    if port.kind == other:
        if not hasattr(port, "to_kind"):
            raise PVHostingError(f"{name} is an {other} port; {role} must be an {kind}")
        port = port.to_kind(kind)
    return port


def check_grid(grid, ports: bool = False, name: str = "grid", purpose: str = ""):
    """The one grid check: the grid argument of a model or a criterion.

    Parameters
    ----------
    grid : Grid, Network or impedance Port
        The grid seen from the common bus.
    ports : bool, default False
        ``False``: a :class:`Grid` (R + sL) is required (state-space, sampled-data,
        time-domain and dq models) and returned as is
        (:func:`impedance.parameters.check_rl_grid`). ``True``: the grid is
        returned as an impedance port: a :class:`Grid` as a ``GridPort``, a
        Network or any impedance :class:`Port` as is, a port of kind admittance
        (e.g. a Scan) inverted.
    name : str, default "grid"
        The parameter's name in error messages.
    purpose : str, default ""
        Appended to "must be a Grid" in the message (e.g. " for the power flow").
    """
    if not ports:
        return check_rl_grid(grid, name, purpose)
    if isinstance(grid, Grid):
        return GridPort(grid)
    if not is_port(grid):
        raise PVHostingError(f"{name} must be a Grid, a Network or a Port (e.g. an impedance.Scan "
                         f"of kind impedance), got {type(grid).__name__}")
    return as_kind(grid, "impedance", name, "the grid")


def _improper(power):
    raise PVHostingError(f"the product grows like s**{power} at infinity; the loop is not proper")


def siso_to_dq(response, s, w1: float) -> np.ndarray:
    """dq matrices of a symmetric real-coefficient SISO response (module docstring).

    Parameters
    ----------
    response : callable
        ``response(s) -> complex ndarray`` of the shape of ``s``.
    s : array_like of complex
        Laplace variable in the rotating frame [rad/s].
    w1 : float
        Angular frequency of the frame [rad/s].

    Returns
    -------
    ndarray of complex, shape ``s.shape + (2, 2)``
    """
    s = np.asarray(s, dtype=complex)
    return dq_from_parts(response(s + 1j * w1), response(s - 1j * w1), s.shape)


def dq_from_parts(yp, ym, shape: tuple | None = None) -> np.ndarray:
    """dq matrices from ``(Y(s + j w1), Y(s - j w1))`` (the module docstring's
    ``Ydd = Yqq``, ``Ydq = -Yqd``; inverse of :func:`dq_to_siso_parts`): shape
    ``shape + (2, 2)``, by default the broadcast shape of ``yp`` and ``ym``."""
    yp, ym = np.asarray(yp), np.asarray(ym)
    if shape is None:
        shape = np.broadcast_shapes(yp.shape, ym.shape)
    out = np.empty(tuple(shape) + (2, 2), dtype=complex)
    out[..., 0, 0] = out[..., 1, 1] = 0.5 * (yp + ym)
    out[..., 0, 1] = 0.5j * (yp - ym)
    out[..., 1, 0] = -out[..., 0, 1]
    return out


def frame_shifted(frequencies, f1: float) -> tuple:
    """``|f - f1|`` and ``f + f1`` for each ``f`` [Hz], sorted and unique: where a
    siso axis pole appears in the frame rotating at ``f1`` (and back)."""
    return tuple(sorted({abs(f - f1) for f in frequencies} | {f + f1 for f in frequencies}))


def dq_to_siso_parts(Y) -> tuple[np.ndarray, np.ndarray]:
    """``(Y(s + j w1), Y(s - j w1))`` from dq matrices ``Y`` at ``s``:
    ``Ydd - j Ydq`` and ``Ydd + j Ydq`` (inverse of :func:`siso_to_dq`)."""
    Y = np.asarray(Y)
    return Y[..., 0, 0] - 1j * Y[..., 0, 1], Y[..., 0, 0] + 1j * Y[..., 0, 1]


class DQClassPort:
    """What the dq ports of one inverter class at its operating point share (the PLL's,
    :class:`impedance.dq_model.PLLPort`, and the grid-forming one's,
    :class:`impedance.gfm_model.GFMPort`): the LCL output ``I / ((L2 + LT) s)`` at
    infinity (the control terms decay faster) and a state space from ``_statespace``
    for a rational delay model. Needs ``inverter``, ``point`` (a ClassPoint) and
    ``delay``."""

    __slots__ = ()
    ports = 2
    frame = "dq"
    kind = "admittance"
    axis_poles = ()

    @property
    def f1(self) -> float:
        """Frame frequency [Hz]: the operating point's fundamental."""
        return self.point.f1

    def _check_point(self) -> None:
        """The delay model and the operating point (PVHostingError)."""
        check_delay_model(self.delay)
        if not isinstance(self.point, ClassPoint):
            raise PVHostingError(f"point must be a ClassPoint, got {type(self.point).__name__}")

    def asymptote(self) -> "Asymptote":
        """``I / ((L2 + LT) s)``."""
        return Asymptote(np.eye(2) / (self.inverter.L2 + self.inverter.LT), -1)

    def limit_at_infinity(self):
        return self.asymptote().limit()

    def statespace(self):
        if self.delay == "exact":
            return None
        return self._statespace(self.inverter, self.point, self.delay)


@dataclass(frozen=True)
class InverterPort:
    """An :class:`Inverter` as a siso admittance port: ``Y_pv`` of eq. 7.

    Parameters
    ----------
    inverter : Inverter
    delay : str, default "exact"
        Delay model (:data:`impedance.delay.DELAY_MODELS`).
    open_loop_rhp_poles : int or None, default None
        RHP poles of ``Y_pv`` (the inverter alone on a stiff bus) when the
        caller knows them; the port does not count them itself (criteria do,
        from the model, e.g. ``criteria.nyquist.alone_verdict``).
    """
    inverter: Inverter
    delay: str = "exact"
    open_loop_rhp_poles: int | None = None
    ports = 1
    frame = "siso"
    kind = "admittance"

    def __post_init__(self):
        check_inverter(self.inverter)
        check_delay_model(self.delay)

    def response(self, s) -> np.ndarray:
        """``Y_pv(s)`` [S], shape of ``s`` [rad/s]."""
        return norton(self.inverter, s, self.delay).Y_pv

    def features(self) -> tuple:
        """PR resonance and LCL resonances (eqs. 8-9) as ``(centre, half_width)`` [Hz]:
        ``omega_0`` with ``40 omega_i + 0.5 Hz``; ``w_res = sqrt((L1 + L2')/(L1 L2' Cf))``
        and ``1/sqrt(L1 Cf)`` with 30 % (``L2' = L2 + LT``)."""
        inv = self.inverter
        feats = [(inv.omega_0 / TWO_PI, 40 * inv.omega_i / TWO_PI + 0.5)]
        for w in (lcl_resonance(inv), 1 / np.sqrt(inv.L1 * inv.Cf)):
            feats.append((w / TWO_PI, 0.3 * w / TWO_PI))
        return tuple(feats)

    def asymptote(self) -> Asymptote:
        """``Y_pv ~ 1 / ((L2 + LT) s)``: the series inductance ``L2 + LT`` dominates."""
        return Asymptote(1.0 / (self.inverter.L2 + self.inverter.LT), -1)

    def limit_at_infinity(self):
        """0 [S]."""
        return self.asymptote().limit()

    def statespace(self):
        """:func:`impedance.statespace.inverter_statespace` for a Pade delay, else ``None``."""
        if self.delay == "exact":
            return None
        return inverter_statespace(self.inverter, self.delay)


@dataclass(frozen=True)
class GridPort:
    """A :class:`Grid` as a siso impedance port ``Z_g(s) = R + s L`` [Ohm]."""
    grid: Grid
    ports = 1
    frame = "siso"
    kind = "impedance"
    open_loop_rhp_poles = 0

    def __post_init__(self):
        if not isinstance(self.grid, Grid):
            raise PVHostingError(f"grid must be a Grid, got {type(self.grid).__name__}")

    def response(self, s) -> np.ndarray:
        """``R + s L`` [Ohm] at ``s`` [rad/s]."""
        return grid_impedance(self.grid, s)

    def features(self) -> tuple:
        """None: ``R + s L`` turns at ``R / L`` only, slowly."""
        return ()

    def asymptote(self) -> Asymptote:
        """``L s``, or ``R`` when ``L = 0``."""
        if self.grid.L > 0:
            return Asymptote(self.grid.L, 1)
        return Asymptote(self.grid.R, 0)

    def limit_at_infinity(self):
        """``inf`` when ``L > 0``, else ``R`` [Ohm]."""
        return self.asymptote().limit()

    def statespace(self):
        return None


@dataclass(frozen=True)
class DQPort:
    """A symmetric siso port seen in the dq frame rotating at ``f1`` [Hz].

    Parameters
    ----------
    siso : Port
        A port with ``frame="siso"`` and a real-coefficient response.
    f1 : float, default 50
        Frame frequency [Hz].
    """
    siso: object
    f1: float = 50.0
    ports = 2
    frame = "dq"

    def __post_init__(self):
        if getattr(self.siso, "frame", None) != "siso":
            raise PVHostingError(f"DQPort needs a siso port, got frame {getattr(self.siso, 'frame', None)!r}")
        object.__setattr__(self, "f1", check_positive("f1", self.f1, "Hz"))

    @property
    def kind(self) -> str:
        return self.siso.kind

    @property
    def open_loop_rhp_poles(self):
        # a pole p of Y gives the dq poles p - j w1 and p + j w1 (the real 2x2 frame
        # holds Y(s + j w1) and Y(s - j w1)): twice the siso count in the RHP
        P = self.siso.open_loop_rhp_poles
        return None if P is None else 2 * int(P)

    @property
    def axis_poles(self) -> tuple:
        """A siso axis pole at ``f0`` [Hz] appears at ``|f0 - f1|`` and ``f0 + f1``."""
        return frame_shifted(getattr(self.siso, "axis_poles", ()), self.f1)

    def response(self, s) -> np.ndarray:
        """dq matrices [S or Ohm], shape ``s.shape + (2, 2)``."""
        return siso_to_dq(self.siso.response, s, TWO_PI * self.f1)

    def features(self) -> tuple:
        """Each siso feature ``f`` moves to ``|f - f1|`` and ``f + f1``."""
        out = []
        for fc, hw in self.siso.features():
            out += [(abs(fc - self.f1), hw), (fc + self.f1, hw)]
        return tuple(out)

    def asymptote(self):
        """``c s**k I``: the off-diagonal terms decay one power faster."""
        a = getattr(self.siso, "asymptote", lambda: None)()
        if a is None:
            return None
        return Asymptote(np.eye(2) * complex(a.coefficient), a.power)

    def limit_at_infinity(self):
        a = self.asymptote()
        return None if a is None else a.limit()

    def statespace(self):
        return None


def as_port(obj: Inverter | Grid | Port, delay: str = "exact", frame: str = "siso",
            f1: float = 50.0, open_loop_rhp_poles: int | None = None) -> Port:
    """``obj`` as a :class:`Port`, without changing the dataclasses.

    Parameters
    ----------
    obj : Inverter, Grid or Port
        A port is returned as is (``frame`` must match).
    delay : str, default "exact"
        Delay model for an :class:`Inverter`.
    frame : {"siso", "dq"}, default "siso"
    f1 : float, default 50
        dq frame frequency [Hz].
    open_loop_rhp_poles : int, optional
        Known RHP poles of an inverter (see :class:`InverterPort`).
    """
    if frame not in FRAMES:
        raise PVHostingError(f"frame must be one of {', '.join(FRAMES)}; got {frame!r}")
    if isinstance(obj, Inverter):
        port = InverterPort(obj, delay, open_loop_rhp_poles)
    elif isinstance(obj, Grid):
        port = GridPort(obj)
    elif is_port(obj):
        port = obj
    else:
        raise PVHostingError(f"expected an Inverter, a Grid or a Port, got {type(obj).__name__}")
    if port.frame == frame:
        return port
    if port.frame == "siso" and frame == "dq":
        return DQPort(port, f1)
    raise PVHostingError(f"cannot view a {port.frame} port in the {frame} frame here; "
                     "use Scan.to_frame for scans")
