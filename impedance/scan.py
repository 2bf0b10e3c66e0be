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

from dataclasses import dataclass, field

import numpy as np

from .inverter import rhp_poles_alone
from .parameters import Inverter, ParameterTypeError, check_array, check_positive
from .ports import FRAMES, KINDS, TWO_PI, as_port, dq_to_siso_parts, frame_shifted, siso_to_dq

__all__ = ["Scan", "to_frd"]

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
    """

    frequency: np.ndarray
    values: np.ndarray
    kind: str
    frame: str
    f1: float = 50.0
    axis_poles: tuple = ()
    open_loop_rhp_poles: int | None = None
    _logmag: np.ndarray = field(init=False, repr=False)
    _phase: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {', '.join(KINDS)}; got {self.kind!r}")
        if self.frame not in FRAMES:
            raise ValueError(f"frame must be one of {', '.join(FRAMES)}; got {self.frame!r}")
        f = check_array("frequency", self.frequency, "Hz")
        v = check_array("values", self.values, "S or Ohm", "complex")
        if f.ndim != 1 or f.size < 2:
            raise ValueError(f"frequency must be a 1-D array of at least 2 points [Hz], got shape {f.shape}")
        if not np.all(np.isfinite(f)) or np.any(f <= 0):
            bad = int(np.flatnonzero(~np.isfinite(f) | (f <= 0))[0])
            raise ValueError(f"frequency must be finite and > 0 [Hz]; frequency[{bad}] = {float(f[bad])!r}")
        if np.any(np.diff(f) <= 0):
            bad = int(np.flatnonzero(np.diff(f) <= 0)[0]) + 1
            raise ValueError(f"frequency must be strictly increasing [Hz]; frequency[{bad}] = "
                             f"{float(f[bad])!r} follows {float(f[bad - 1])!r}")
        want = (f.size,) if self.frame == "siso" else (f.size, 2, 2)
        if v.shape != want:
            raise ValueError(f"values for frame {self.frame!r} must have shape {want}, got {v.shape}")
        if not np.all(np.isfinite(v)):
            bad = np.argwhere(~np.isfinite(v))[0]
            raise ValueError(f"values must be finite; values[{', '.join(map(str, bad))}] = "
                             f"{complex(v[tuple(bad)])!r} at {float(f[bad[0]])!r} Hz")
        f1 = check_positive("f1", self.f1, "Hz")
        poles = tuple(float(p) for p in np.atleast_1d(check_array("axis_poles", self.axis_poles, "Hz")))
        if any(not np.isfinite(p) or p < 0 for p in poles):
            raise ValueError(f"axis_poles must be finite frequencies >= 0 [Hz], got {self.axis_poles!r}")
        P = self.open_loop_rhp_poles
        if P is not None and (isinstance(P, bool) or not isinstance(P, (int, np.integer))):
            raise ParameterTypeError(f"open_loop_rhp_poles must be a whole number >= 0 or None, "
                                     f"got {P!r} ({type(P).__name__})")
        if P is not None and P < 0:
            raise ValueError(f"open_loop_rhp_poles must be a whole number >= 0 or None, got {P!r}")
        flat = v.reshape(f.size, -1)
        with np.errstate(divide="ignore"):
            logmag = np.log(np.abs(flat))
        for name, value in (("frequency", _readonly(f)), ("values", _readonly(v)), ("f1", f1),
                            ("axis_poles", poles), ("open_loop_rhp_poles", None if P is None else int(P)),
                            ("_logmag", _readonly(logmag)),
                            ("_phase", _readonly(np.unwrap(np.angle(flat), axis=0)))):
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
            raise ValueError(f"scan covers {lo:.6g}..{hi:.6g} Hz, asked for {bad[0]:.6g} Hz"
                             + (f" (and {bad.size - 1} more)" if bad.size > 1 else ""))
        out = self._interp(np.clip(fa, lo, hi))
        neg = f.ravel() < 0
        out[neg] = np.conj(out[neg])
        return out.reshape(f.shape + self.values.shape[1:])

    def response(self, s) -> np.ndarray:
        """Response at ``s = j w`` [rad/s] on the imaginary axis inside the band.

        ``ValueError`` for ``s`` off the axis or outside the band.
        """
        s = np.asarray(s, dtype=complex)
        if np.any(s.real != 0):
            raise ValueError("a scan is known only on the imaginary axis; got s with a nonzero "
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

    def _interp(self, fa: np.ndarray) -> np.ndarray:
        f = self.frequency
        x, xq = np.log(f), np.log(fa)
        i = np.clip(np.searchsorted(f, fa, side="right") - 1, 0, f.size - 2)
        t = ((xq - x[i]) / (x[i + 1] - x[i]))[:, None]
        with np.errstate(invalid="ignore"):           # log 0 = -inf: replaced below
            lm = self._logmag[i] + t * (self._logmag[i + 1] - self._logmag[i])
            ph = self._phase[i] + t * (self._phase[i + 1] - self._phase[i])
            out = np.exp(lm) * np.exp(1j * ph)
        flat = self.values.reshape(f.size, -1)
        zero = (flat[i] == 0) | (flat[i + 1] == 0)
        if np.any(zero):
            lin = flat[i] + t * (flat[i + 1] - flat[i])
            out[zero] = lin[zero]
        exact = fa == f[i]
        out[exact] = flat[i[exact]]
        exact = fa == f[i + 1]
        out[exact] = flat[i[exact] + 1]
        return out

    # -- conversions -------------------------------------------------------
    @classmethod
    def from_model(cls, obj, frequency, frame: str = "siso", f1: float = 50.0,
                   delay: str = "exact", open_loop_rhp_poles: int | None = None) -> "Scan":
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
            (:func:`impedance.inverter.rhp_poles_alone`; twice that in dq),
            so that a class unstable alone never passes for a stable one.
        """
        port = as_port(obj, delay=delay, frame=frame, f1=f1)
        f = check_array("frequency", frequency, "Hz")
        P = port.open_loop_rhp_poles if open_loop_rhp_poles is None else open_loop_rhp_poles
        if P is None and isinstance(obj, Inverter):
            n = rhp_poles_alone(obj, delay)
            P = n if n is None or frame == "siso" else 2 * n
        return cls(f, port.response(1j * TWO_PI * f), port.kind, frame, f1,
                   tuple(getattr(port, "axis_poles", ())), P)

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
            raise ValueError(f"frame must be one of {', '.join(FRAMES)}; got {frame!r}")
        if frame == self.frame:
            return self
        f1, (lo, hi) = self.f1, self.band
        if frame == "dq":
            if frequency is None:
                fs = self.frequency
                frequency = fs[(fs + f1 <= hi) & (np.abs(fs - f1) >= lo)]
                if frequency.size < 2:
                    raise ValueError(f"scan covers {lo:.6g}..{hi:.6g} Hz: too narrow for a dq scan "
                                     f"with f1 = {f1:.6g} Hz (needs f +- f1 inside the band)")
            f = np.asarray(frequency, dtype=float)
            values = siso_to_dq(lambda s: self.at(s.imag / TWO_PI), 1j * TWO_PI * f, TWO_PI * f1)
            P = None if self.open_loop_rhp_poles is None else 2 * self.open_loop_rhp_poles
            return Scan(f, values, self.kind, "dq", f1, frame_shifted(self.axis_poles, f1), P)
        V = self.values
        scale = np.abs(V).reshape(V.shape[0], -1).max(axis=1)
        asym = np.maximum(np.abs(V[:, 0, 0] - V[:, 1, 1]), np.abs(V[:, 0, 1] + V[:, 1, 0]))
        if np.any(asym > rtol * scale):
            k = int(np.argmax(asym / np.where(scale > 0, scale, 1)))
            raise ValueError(f"dq scan is not frame-symmetric at {self.frequency[k]:.6g} Hz "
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
            raise ValueError(f"a frame-symmetric dq scan has an even number of RHP poles "
                             f"(twice the siso count); open_loop_rhp_poles = {P}")
        return Scan(f, values, self.kind, "siso", f1, frame_shifted(self.axis_poles, f1),
                    None if P is None else P // 2)

    def to_kind(self, kind: str) -> "Scan":
        """Impedance <-> admittance: reciprocal (siso) or matrix inverse (dq).

        The result's ``axis_poles`` and ``open_loop_rhp_poles`` are unknown
        (they are the zeros of this response): ``()`` and ``None``.
        """
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {', '.join(KINDS)}; got {kind!r}")
        if kind == self.kind:
            return self
        V = self.values
        det = V if self.frame == "siso" else V[:, 0, 0] * V[:, 1, 1] - V[:, 0, 1] * V[:, 1, 0]
        if np.any(det == 0):
            k = int(np.flatnonzero(det == 0)[0])
            raise ValueError(f"{self.kind} is singular at {self.frequency[k]:.6g} Hz; cannot invert")
        inv = 1.0 / V if self.frame == "siso" else np.linalg.inv(V)
        return Scan(self.frequency, inv, kind, self.frame, self.f1)


def to_frd(obj, frequency=None, delay: str = "exact"):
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
        raise ValueError("to_frd needs python-control: pip install 'pvhosting[bench]' "
                         "(or pip install control)") from None
    if isinstance(obj, Scan):
        f = obj.frequency if frequency is None else np.asarray(frequency, dtype=float)
        values = obj.at(f)
    else:
        if frequency is None:
            raise ValueError("frequency [Hz] is required for a model")
        port = as_port(obj, delay=delay)
        f = np.asarray(frequency, dtype=float)
        values = port.response(1j * TWO_PI * f)
    if values.ndim == 3:
        values = np.moveaxis(values, 0, -1)     # (outputs, inputs, frequencies)
    return control.FRD(values, TWO_PI * f)
