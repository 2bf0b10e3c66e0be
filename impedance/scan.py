"""Frequency scans as ports: a response sampled at positive frequencies.

A :class:`Scan` is what an EMT model or a test bench gives: an admittance or
impedance at ``frequency`` [Hz], one complex value per frequency (``"siso"``)
or a 2 x 2 real-frame matrix (``"dq"``, see :mod:`impedance.ports` for the
frame conventions). It satisfies the :class:`impedance.ports.Port` protocol
on the imaginary axis inside its band only.

Interpolation
-------------
Between samples ``response`` interpolates each matrix entry linearly in
``log f`` of ``log |Y|`` and of the unwrapped phase of ``Y`` (phase unwrapped
along the samples, so a phase step over pi between neighbours is taken as
the smaller one). At a sample it returns the sample exactly. An entry that is
zero at either end of an interval is interpolated linearly in ``log f`` in
real and imaginary parts instead. Negative frequencies follow by conjugate
symmetry ``Y(-j w) = conj(Y(j w))``; ``f = 0`` and frequencies outside
``[f_min, f_max]`` are refused.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .norton_model import rhp_poles_alone
from .checks import check_array, check_finite, check_positive
from .parameters import Grid, Inverter
from .ports import FRAMES, KINDS, TWO_PI, Port, as_port, dq_to_siso_parts, frame_shifted, siso_to_dq
from .errors import ParameterTypeError, PVHostingError

__all__ = ["Scan", "to_frd", "non_passive_bands", "passivity_margin", "OPERATING_POINT_FIELDS", "RESPONSE_UNITS",
           "FREQUENCY_UNITS"]

#: Operating-point metadata a scan may carry: key -> (unit, what it is).
OPERATING_POINT_FIELDS = {
    "P": ("W", "active power the scanned element delivers to the bus (all `count` inverters)"),
    "Q": ("var", "reactive power it delivers to the bus (> 0: supplied, over-excited)"),
    "U": ("V", "bus voltage, rms phase-to-neutral (the toolkit's u_grid_rms; line = sqrt(3) U)"),
    "count": ("1", "number of inverters the scan stands for"),
}

#: Units a scan file may give its response in: unit -> (kind, factor to S or Ohm).
RESPONSE_UNITS = {
    "S": ("admittance", 1.0), "mS": ("admittance", 1e-3), "uS": ("admittance", 1e-6),
    "\u00b5S": ("admittance", 1e-6), "kS": ("admittance", 1e3),
    "Ohm": ("impedance", 1.0), "mOhm": ("impedance", 1e-3), "uOhm": ("impedance", 1e-6),
    "\u00b5Ohm": ("impedance", 1e-6), "kOhm": ("impedance", 1e3), "MOhm": ("impedance", 1e6),
    "\u03a9": ("impedance", 1.0), "m\u03a9": ("impedance", 1e-3), "k\u03a9": ("impedance", 1e3),
}

#: Units a scan file may give its frequency in: unit -> factor to Hz.
FREQUENCY_UNITS = {"Hz": 1.0, "kHz": 1e3, "MHz": 1e6}

_RTOL_BAND = 1e-12          # a frequency this close (relative) to a band edge is inside


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a)                 # own copy
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class Scan:
    """A sampled frequency response, usable as a port.

    Parameters
    ----------
    frequency : array_like of float, shape (n,)
        Sample frequencies [Hz]: finite, > 0, strictly increasing, n >= 2.
    values : array_like of complex, shape (n,) or (n, 2, 2)
        Response at ``s = j 2 pi frequency`` [S for admittance, Ohm for
        impedance]; (n,) for ``frame="siso"``, (n, 2, 2) for ``"dq"``.
    kind : {"admittance", "impedance"}
    frame : {"siso", "dq"}
    f1 : float, default 50
        Frequency of the dq frame [Hz] (also used for siso <-> dq).
    axis_poles : sequence of float, default ()
        Frequencies [Hz] (>= 0) where the response has poles on the imaginary
        axis (at ``+-`` each) that the scan excludes.
    open_loop_rhp_poles : int or None, default None
        RHP poles of the response, when known, counted in the scan's own frame
        (a dq scan of a frame-symmetric siso response has twice the siso
        count: each pole ``p`` appears at ``p - j w1`` and ``p + j w1``);
        ``None``: unknown (criteria state their assumption, usually 0).
    operating_point : mapping, optional
        Where the element was scanned (metadata; band-limited verdicts state
        that every unit of a class is assumed at that point): any
        of ``P`` [W], ``Q`` [var], ``U`` [V rms, phase-to-neutral] and
        ``count`` [-] (:data:`OPERATING_POINT_FIELDS`); kept read-only.

    Conventions
    -----------
    * Admittance ``Y = i / v``: ``v`` the bus voltage (phase to neutral) at
      the element's terminal, ``i`` the current *into* the element from the
      bus. For an inverter this is the Norton admittance ``Y_pv`` of eq. 7
      (``i_pv = H_pv i_ref - Y_pv v``: the current it delivers to the bus
      falls by ``Y_pv v``); for an R-L grid ``Z = R + s L``, whose
      admittance ``1 / Z`` has a positive real part (passive).
    * dq matrices: rows are responses (currents ``i_d``, ``i_q`` for an
      admittance), columns are excitations (voltages ``v_d``, ``v_q``)::

          [[Y_dd, Y_dq],      Y_dq = d i_d / d v_q,
           [Y_qd, Y_qq]]      Y_qd = d i_q / d v_d

      (an impedance the other way round: rows voltages, columns currents).
      The d axis lies on the bus (PCC) voltage space vector, the q axis
      90 degrees ahead; a dq ``frequency`` is measured in the frame rotating
      at ``f1``, so a stationary-frame component at ``f`` appears at
      ``f - f1`` (and ``f + f1``). The R-L impedance in dq is
      ``[[R + s L, -w1 L], [w1 L, R + s L]]``.
    """

    frequency: np.ndarray
    values: np.ndarray
    kind: str
    frame: str
    f1: float = 50.0
    axis_poles: tuple = ()
    open_loop_rhp_poles: int | None = None
    operating_point: Mapping | None = None
    _logmag: np.ndarray = field(init=False, repr=False)
    _phase: np.ndarray = field(init=False, repr=False)
    _logf: np.ndarray = field(init=False, repr=False)
    _has_zero: bool = field(init=False, repr=False)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise PVHostingError(f"kind must be one of {', '.join(KINDS)}; got {self.kind!r}")
        if self.frame not in FRAMES:
            raise PVHostingError(f"frame must be one of {', '.join(FRAMES)}; got {self.frame!r}")
        f = check_array("frequency", self.frequency, "Hz")
        v = check_array("values", self.values, "S or Ohm", "complex")
        if f.ndim != 1 or f.size < 2:
            raise PVHostingError(f"frequency must be a 1-D array of at least 2 points [Hz], got shape {f.shape}")
        if not np.all(np.isfinite(f)) or np.any(f <= 0):
            bad = int(np.flatnonzero(~np.isfinite(f) | (f <= 0))[0])
            raise PVHostingError(f"frequency must be finite and > 0 [Hz]; frequency[{bad}] = {float(f[bad])!r}")
        if np.any(np.diff(f) <= 0):
            bad = int(np.flatnonzero(np.diff(f) <= 0)[0]) + 1
            raise PVHostingError(f"frequency must be strictly increasing [Hz]; frequency[{bad}] = "
                             f"{float(f[bad])!r} follows {float(f[bad - 1])!r}")
        want = (f.size,) if self.frame == "siso" else (f.size, 2, 2)
        if v.shape != want:
            raise PVHostingError(f"values for frame {self.frame!r} must have shape {want}, got {v.shape}")
        if not np.all(np.isfinite(v)):
            bad = np.argwhere(~np.isfinite(v))[0]
            raise PVHostingError(f"values must be finite; values[{', '.join(map(str, bad))}] = "
                             f"{complex(v[tuple(bad)])!r} at {float(f[bad[0]])!r} Hz")
        f1 = check_positive("f1", self.f1, "Hz")
        poles = tuple(float(p) for p in np.atleast_1d(check_array("axis_poles", self.axis_poles, "Hz")))
        if any(not np.isfinite(p) or p < 0 for p in poles):
            raise PVHostingError(f"axis_poles must be finite frequencies >= 0 [Hz], got {self.axis_poles!r}")
        P = self.open_loop_rhp_poles
        if P is not None and (isinstance(P, bool) or not isinstance(P, (int, np.integer))):
            raise ParameterTypeError(f"open_loop_rhp_poles must be a whole number >= 0 or None, "
                                     f"got {P!r} ({type(P).__name__})")
        if P is not None and P < 0:
            raise PVHostingError(f"open_loop_rhp_poles must be a whole number >= 0 or None, got {P!r}")
        op = _check_operating_point(self.operating_point)
        flat = v.reshape(f.size, -1)
        with np.errstate(divide="ignore"):
            logmag = np.log(np.abs(flat))
        for name, value in (("frequency", _readonly(f)), ("values", _readonly(v)), ("f1", f1),
                            ("axis_poles", poles), ("open_loop_rhp_poles", None if P is None else int(P)),
                            ("operating_point", op),
                            ("_logmag", _readonly(logmag)),
                            ("_phase", _readonly(np.unwrap(np.angle(flat), axis=0))),
                            ("_logf", _readonly(np.log(f))), ("_has_zero", bool(np.any(flat == 0)))):
            object.__setattr__(self, name, value)

    # -- the Port protocol -------------------------------------------------
    @property
    def ports(self) -> int:
        """1 (siso) or 2 (dq)."""
        return 1 if self.frame == "siso" else 2

    @property
    def band(self) -> tuple[float, float]:
        """``(f_min, f_max)`` [Hz] the scan covers."""
        return float(self.frequency[0]), float(self.frequency[-1])

    def at(self, f) -> np.ndarray:
        """Response at signed frequencies ``f`` [Hz] (negative by conjugate symmetry).

        Returns
        -------
        ndarray of complex, shape ``f.shape`` or ``f.shape + (2, 2)``
        """
        f = np.asarray(f, dtype=float)
        fa = np.abs(f).ravel()
        lo, hi = self.band
        outside = (fa < lo * (1 - _RTOL_BAND)) | (fa > hi * (1 + _RTOL_BAND)) | ~np.isfinite(fa)
        if np.any(outside):
            bad = f.ravel()[outside]
            raise PVHostingError(f"scan covers {lo:.6g}..{hi:.6g} Hz, asked for {bad[0]:.6g} Hz"
                             + (f" (and {bad.size - 1} more)" if bad.size > 1 else ""))
        out = self.interpolants(np.clip(fa, lo, hi))
        neg = f.ravel() < 0
        out[neg] = np.conj(out[neg])
        return out.reshape(f.shape + self.values.shape[1:])

    def response(self, s) -> np.ndarray:
        """Response at ``s = j w`` [rad/s] on the imaginary axis inside the band.

        ``ValueError`` for ``s`` off the axis or outside the band.
        """
        s = np.asarray(s, dtype=complex)
        if np.any(s.real != 0):
            raise PVHostingError("a scan is known only on the imaginary axis; got s with a nonzero "
                             f"real part ({s.ravel()[np.flatnonzero(s.real)[0]]!r} rad/s)")
        return self.at(s.imag / TWO_PI)

    def features(self) -> tuple:
        """``(centre, half_width)`` [Hz] of intervals where the unwrapped phase of
        some entry steps by more than pi/8 between neighbouring samples."""
        step = np.abs(np.diff(self._phase, axis=0)).max(axis=1)
        idx = np.flatnonzero(step > np.pi / 8)
        f = self.frequency
        return tuple((float(np.sqrt(f[i] * f[i + 1])), float(f[i + 1] - f[i])) for i in idx)

    def asymptote(self):
        """``None``: a band-limited scan says nothing about infinity."""
        return None

    def limit_at_infinity(self):
        """``None`` (unknown)."""
        return None

    def statespace(self):
        """``None``."""
        return None

    def interpolants(self, fa, cartesian: bool = False):
        """The scan's stated interpolation at frequencies ``fa`` [Hz] (inside the band,
        not checked): log-magnitude and unwrapped phase linear in log frequency
        (linear in real and imaginary parts where a sample is 0); a sample itself
        where ``fa`` is one. With ``cartesian``, also the linear interpolation of the
        real and imaginary parts in log frequency from the same index search.

        Returns
        -------
        ndarray, or (ndarray, ndarray) with ``cartesian``
            Shape ``(fa.size, entries)`` with ``entries`` 1 (siso) or 4 (dq).
        """
        fa = np.asarray(fa, dtype=float)
        f = self.frequency
        z, dz, dx, flat, dflat = self._coefficients()
        i = np.searchsorted(f, fa, side="right") - 1
        np.clip(i, 0, f.size - 2, out=i)
        t = ((np.log(fa) - self._logf[i]) / dx[i])[:, None]
        exact = (t[:, 0] == 0.0) | (t[:, 0] == 1.0)
        # between samples (on large grids only: there the samples' exp is worth skipping)
        sub = ~exact if fa.size >= 256 else slice(None)
        isub, tsub = i[sub], t[sub]
        with np.errstate(invalid="ignore"):
            mid = np.exp(z[isub] + tsub * dz[isub])
        if self._has_zero:                                # log 0 = -inf: linear there
            fi, fj = flat[isub], flat[isub + 1]
            zero = (fi == 0) | (fj == 0)
            mid[zero] = (fi + tsub * (fj - fi))[zero]
        out = np.empty((fa.size, flat.shape[1]), dtype=complex)
        out[sub] = mid
        if exact.any():                                   # a sample itself where fa is one
            k = np.where(t[exact, 0] == 0.0, i[exact], i[exact] + 1)
            out[exact] = flat[k]
        if cartesian:
            lin = flat[i] + t * dflat[i]
            if exact.any():
                lin[exact] = flat[k]
        return (out, lin) if cartesian else out

    def take(self, index) -> "Scan":
        """The same scan on some of its samples (``index``: increasing sample indices,
        at least two), without checking again what its samples passed once; the
        unwrapped phase is unwrapped anew over the samples kept, as a new scan of
        them would be."""
        idx = np.asarray(index, dtype=int)
        if idx.ndim != 1 or idx.size < 2 or np.any(np.diff(idx) <= 0) or idx[0] < 0 \
                or idx[-1] >= self.frequency.size:
            raise PVHostingError(f"index must be at least 2 increasing sample indices in "
                                 f"0..{self.frequency.size - 1}, got {index!r}")
        out = object.__new__(type(self))
        flat = self.values.reshape(self.frequency.size, -1)[idx]
        fields = {"frequency": self.frequency[idx], "values": self.values[idx], "kind": self.kind,
                  "frame": self.frame, "f1": self.f1, "axis_poles": self.axis_poles,
                  "open_loop_rhp_poles": self.open_loop_rhp_poles,
                  "operating_point": self.operating_point, "_logmag": self._logmag[idx],
                  "_phase": np.unwrap(self._phase[idx], axis=0), "_logf": self._logf[idx],
                  "_has_zero": bool(np.any(flat == 0))}
        for name, value in fields.items():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
            object.__setattr__(out, name, value)
        return out

    def _coefficients(self):
        """Per sample and interval, what :meth:`interpolants` needs, built once:
        ``log v`` (log-magnitude + j unwrapped phase), its steps, the steps of log
        frequency, the samples flattened and their steps."""
        got = self.__dict__.get("_coef")
        if got is None:
            flat = self.values.reshape(self.frequency.size, -1)
            with np.errstate(invalid="ignore"):          # -inf at zero samples: NaN steps
                z = self._logmag + 1j * self._phase
                got = (z, np.diff(z, axis=0), np.diff(self._logf), flat, np.diff(flat, axis=0))
            object.__setattr__(self, "_coef", got)
        return got

    # -- conversions -------------------------------------------------------
    @classmethod
    def from_model(cls, obj, frequency, frame: str = "siso", f1: float = 50.0,
                   delay: str = "exact", open_loop_rhp_poles: int | None = None,
                   operating_point: Mapping | None = None) -> "Scan":
        """Scan a model (an ``Inverter``, a ``Grid`` or any siso Port, e.g. a Network).

        Parameters
        ----------
        obj : Inverter, Grid or Port
        frequency : array_like of float
            Sample frequencies [Hz].
        frame : {"siso", "dq"}, default "siso"
        f1 : float, default 50
            dq frame frequency [Hz].
        delay : str, default "exact"
            Delay model of an inverter.
        open_loop_rhp_poles : int, optional
            Known RHP poles in ``frame``; default what the port knows, and for
            an ``Inverter`` the RHP poles of ``Y_pv`` alone on a stiff bus
            (:func:`impedance.norton_model.rhp_poles_alone`; twice that in dq),
            so that a class unstable alone never passes for a stable one.
        operating_point : mapping, optional
            Metadata, see :class:`Scan`.
        """
        port = as_port(obj, delay=delay, frame=frame, f1=f1)
        f = check_array("frequency", frequency, "Hz")
        P = port.open_loop_rhp_poles if open_loop_rhp_poles is None else open_loop_rhp_poles
        if P is None and isinstance(obj, Inverter):
            n = rhp_poles_alone(obj, delay)
            P = n if n is None or frame == "siso" else 2 * n
        return cls(f, port.response(1j * TWO_PI * f), port.kind, frame, f1,
                   tuple(getattr(port, "axis_poles", ())), P, operating_point)

    def to_frame(self, frame: str, frequency=None, rtol: float = 1e-6) -> "Scan":
        """The same element in another frame (frame-symmetric elements only).

        siso -> dq: ``Ydd = Yqq = (Y(f + f1) + Y(f - f1)) / 2``,
        ``Ydq = -Yqd = j (Y(f + f1) - Y(f - f1)) / 2``; by default at the scan's
        own frequencies ``f`` with ``f + f1 <= f_max`` and ``|f - f1| >= f_min``.
        dq -> siso: checks ``Ydd = Yqq``, ``Ydq = -Yqd`` within ``rtol`` of the
        largest entry, then ``Y(f) = Ydd(f - f1) - j Ydq(f - f1)``; by default at
        ``f1 + f`` and ``f1 - f`` (``f < f1``) for the scan's frequencies ``f``,
        so that a sample maps to a sample.

        Parameters
        ----------
        frame : {"siso", "dq"}
        frequency : array_like of float, optional
            Target frequencies [Hz]; ``ValueError`` where the scan does not
            cover what they need.
        rtol : float, default 1e-6
            Symmetry tolerance for dq -> siso.
        """
        if frame not in FRAMES:
            raise PVHostingError(f"frame must be one of {', '.join(FRAMES)}; got {frame!r}")
        if frame == self.frame:
            return self
        f1, (lo, hi) = self.f1, self.band
        if frame == "dq":
            if frequency is None:
                fs = self.frequency
                frequency = fs[(fs + f1 <= hi) & (np.abs(fs - f1) >= lo)]
                if frequency.size < 2:
                    raise PVHostingError(f"scan covers {lo:.6g}..{hi:.6g} Hz: too narrow for a dq scan "
                                     f"with f1 = {f1:.6g} Hz (needs f +- f1 inside the band)")
            f = np.asarray(frequency, dtype=float)
            values = siso_to_dq(lambda s: self.at(s.imag / TWO_PI), 1j * TWO_PI * f, TWO_PI * f1)
            P = None if self.open_loop_rhp_poles is None else 2 * self.open_loop_rhp_poles
            return Scan(f, values, self.kind, "dq", f1, frame_shifted(self.axis_poles, f1), P,
                        self.operating_point)
        V = self.values
        scale = np.abs(V).reshape(V.shape[0], -1).max(axis=1)
        asym = np.maximum(np.abs(V[:, 0, 0] - V[:, 1, 1]), np.abs(V[:, 0, 1] + V[:, 1, 0]))
        if np.any(asym > rtol * scale):
            k = int(np.argmax(asym / np.where(scale > 0, scale, 1)))
            raise PVHostingError(f"dq scan is not frame-symmetric at {self.frequency[k]:.6g} Hz "
                             f"(|Ydd - Yqq|, |Ydq + Yqd| up to {asym[k] / scale[k]:.3g} of the largest "
                             f"entry > rtol = {rtol:g}); it has no siso equivalent")
        if frequency is None:
            fd = self.frequency
            frequency = np.unique(np.concatenate([f1 + fd, f1 - fd[fd < f1]]))
        f = np.asarray(frequency, dtype=float)
        Ym = self.at(f - f1)
        values = dq_to_siso_parts(Ym)[0]
        P = self.open_loop_rhp_poles
        if P is not None and P % 2:
            raise PVHostingError(f"a frame-symmetric dq scan has an even number of RHP poles "
                             f"(twice the siso count); open_loop_rhp_poles = {P}")
        return Scan(f, values, self.kind, "siso", f1, frame_shifted(self.axis_poles, f1),
                    None if P is None else P // 2, self.operating_point)

    def non_passive_bands(self, rtol: float = 1e-9) -> tuple:
        """Frequency intervals [Hz] where this scan is not passive; see
        :func:`non_passive_bands`."""
        return non_passive_bands(self, rtol)

    def to_kind(self, kind: str) -> "Scan":
        """Impedance <-> admittance: reciprocal (siso) or matrix inverse (dq).

        The result's ``axis_poles`` and ``open_loop_rhp_poles`` are unknown
        (they are the zeros of this response): ``()`` and ``None``.
        """
        if kind not in KINDS:
            raise PVHostingError(f"kind must be one of {', '.join(KINDS)}; got {kind!r}")
        if kind == self.kind:
            return self
        V = self.values
        det = V if self.frame == "siso" else V[:, 0, 0] * V[:, 1, 1] - V[:, 0, 1] * V[:, 1, 0]
        if np.any(det == 0):
            k = int(np.flatnonzero(det == 0)[0])
            raise PVHostingError(f"{self.kind} is singular at {self.frequency[k]:.6g} Hz; cannot invert")
        inv = 1.0 / V if self.frame == "siso" else np.linalg.inv(V)
        return Scan(self.frequency, inv, kind, self.frame, self.f1,
                    operating_point=self.operating_point)


def passivity_index(values) -> np.ndarray:
    """Per frequency, the smallest eigenvalue of the Hermitian part ``(V + V^H) / 2``
    relative to the largest singular value of ``values`` [-] (``Re V / |V|`` for
    siso): shape (S,) for ``values`` of shape (S,) or (S, m, m); 0 where ``V = 0``.
    Negative where the element delivers power (not passive); the same for an
    impedance and its admittance."""
    V = np.asarray(values)
    if V.ndim == 1:
        size, low = np.abs(V), V.real
    else:
        low = np.linalg.eigvalsh(0.5 * (V + np.conj(np.swapaxes(V, -1, -2))))[..., 0]  # lambda MIN
        size = np.linalg.norm(V, ord=2, axis=(-2, -1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(size > 0, low / np.where(size > 0, size, 1.0), 0.0)


def passivity_margin(scan: Scan) -> np.ndarray:
    """:func:`passivity_index` of the samples of ``scan`` [-]."""
    if not isinstance(scan, Scan):
        raise ParameterTypeError(f"scan must be a Scan, got {type(scan).__name__}")
    return passivity_index(scan.values)


def negative_bands(f, value, below, log_f: bool = True) -> tuple:
    """``(f_low, f_high)`` [Hz] of each run of samples where ``below`` holds, its
    edges where ``value`` crosses zero between samples (interpolated linearly in
    ``log f``, or in ``f``), or the ends of ``f``."""
    f, value, below = np.asarray(f, dtype=float), np.asarray(value), np.asarray(below, bool)
    x = np.log(f) if log_f else f

    def cross(a, b):
        t = value[a] / (value[a] - value[b])
        v = x[a] + t * (x[b] - x[a])
        return float(np.exp(v) if log_f else v)

    idx = np.flatnonzero(below)
    if idx.size == 0:
        return ()
    cut = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[idx[0]], idx[cut + 1]])
    stops = np.concatenate([idx[cut], [idx[-1]]])
    return tuple((float(f[0]) if k == 0 else cross(k - 1, k),
                  float(f[-1]) if j == f.size - 1 else cross(j, j + 1))
                 for k, j in zip(starts, stops))


def non_passive_bands(scan: Scan, rtol: float = 1e-9) -> tuple:
    """Frequency intervals [Hz] where ``scan`` is not passive.

    Passive at a frequency means the element absorbs power for every
    excitation: ``Re Y >= 0`` (siso), or the Hermitian part ``(Y + Y^H) / 2``
    positive semi-definite (dq: its *smallest* eigenvalue ``>= 0``); the same
    test holds for an impedance. A sample is non-passive when that smallest
    eigenvalue is below ``-rtol`` times ``|Y|`` (:func:`passivity_margin`), so
    that round-off on a lossless element (``Re Z = 0``) does not count. A
    passive grid (R, L, C) has no such band; an inverter's admittance usually
    has one (the delay turns ``Re Y_pv`` negative above some frequency).

    Parameters
    ----------
    scan : Scan
    rtol : float, default 1e-9
        Relative tolerance [-].

    Returns
    -------
    tuple of (float, float)
        ``(f_low, f_high)`` [Hz] per band, in increasing order; the edges are
        where the margin, interpolated linearly in ``log f``, crosses
        ``-rtol``, or the band edges of the scan. ``()`` when passive.
    """
    rtol = check_positive("rtol", rtol, "-")
    m = passivity_margin(scan) + rtol              # < 0: not passive
    return negative_bands(scan.frequency, m, m < 0)


def _check_operating_point(op):
    """``op`` as a read-only dict of floats, or ``None``; errors name the key."""
    if op is None:
        return None
    if not isinstance(op, Mapping):
        raise ParameterTypeError(f"operating_point must be a mapping of {', '.join(OPERATING_POINT_FIELDS)} "
                                 f"or None, got {type(op).__name__}")
    out = {}
    for key, value in op.items():
        if key not in OPERATING_POINT_FIELDS:
            raise PVHostingError(f"operating_point has an unknown key {key!r}; known: "
                             + ", ".join(f"{k} [{u}]" for k, (u, _) in OPERATING_POINT_FIELDS.items()))
        unit = OPERATING_POINT_FIELDS[key][0]
        x = check_finite(f"operating_point[{key!r}]", value, unit)
        if key == "U" and x <= 0:
            raise PVHostingError(f"operating_point['U'] must be positive [V], got {value!r}")
        if key == "count" and (x < 0 or x != int(x)):
            raise PVHostingError(f"operating_point['count'] must be a whole number >= 0, got {value!r}")
        out[key] = x
    return MappingProxyType(out)


def to_frd(obj: "Scan | Inverter | Grid | Port", frequency=None, delay: str = "exact"):
    """A python-control ``FRD`` of a Scan, an Inverter, a Grid or a Port.

    Parameters
    ----------
    obj : Scan, Inverter, Grid or Port
    frequency : array_like of float, optional
        Frequencies [Hz]; default a scan's own (required for models).
    delay : str, default "exact"
        Delay model of an inverter.

    Returns
    -------
    control.FRD
        Response at ``omega = 2 pi frequency`` [rad/s]; dq scans as 2 x 2.
    """
    try:
        import control
    except ImportError:
        raise PVHostingError("to_frd needs python-control: pip install 'pvhosting[bench]' "
                         "(or pip install control)") from None
    if isinstance(obj, Scan):
        f = obj.frequency if frequency is None else np.asarray(frequency, dtype=float)
        values = obj.at(f)
    else:
        if frequency is None:
            raise PVHostingError("frequency [Hz] is required for a model")
        port = as_port(obj, delay=delay)
        f = np.asarray(frequency, dtype=float)
        values = port.response(1j * TWO_PI * f)
    if values.ndim == 3:
        values = np.moveaxis(values, 0, -1)     # (outputs, inputs, frequencies)
    return control.FRD(values, TWO_PI * f)
