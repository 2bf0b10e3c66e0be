"""How far the samples of a scan pin its response down: three readings of the data.

A scan (:class:`impedance.Scan`) states one interpolation between its
samples (log-frequency interpolation of log-magnitude and unwrapped phase).
Whether the samples resolve the response is not assumed; it is measured by
reading the same data three ways:

``"stated"``
    the scan's own interpolation;
``"cartesian"``
    the same samples joined linearly in log-frequency in real and imaginary
    parts (a second interpolant through the same points);
``"decimated"``
    every other sample (first and last kept) with the stated interpolation.

Where the three readings agree, the samples resolve the response; where they
differ, the difference measures what the data do not say. A band-limited
verdict (:mod:`criteria.bandlimited`) takes the largest difference of the
return ratio between readings as the uncertainty of its loci and is
undecided wherever -1 lies within it. Model ports are exact: every reading
is the port itself.

Poles on the imaginary axis. :func:`suspected_axis_poles` looks in a scan's
own samples for a response that grows toward a gap or a sample from both
sides while its phase steps by about pi there, the signature of an axis pole
that was not declared in ``axis_poles``.
"""

from __future__ import annotations

import weakref

import numpy as np

from impedance.ports import is_sampled as is_data

__all__ = ["READINGS", "MIN_SAMPLES", "is_data", "readings", "readings_at", "stated_at",
           "suspected_axis_poles"]

TWO_PI = 2 * np.pi
#: The three readings of a scan.
READINGS = ("stated", "cartesian", "decimated")
#: Fewest samples inside the band for which the resolution can be measured.
MIN_SAMPLES = 3


class CartesianReading:
    """A scan read with linear interpolation in log-frequency of the real and
    imaginary parts (the ``"cartesian"`` reading); the Port attributes are the scan's.

    Parameters
    ----------
    scan : Scan
    """

    def __init__(self, scan):
        self.scan = scan
        self.frequency, self.values, self.band = scan.frequency, scan.values, scan.band
        self.kind, self.frame, self.ports = scan.kind, scan.frame, scan.ports
        self.open_loop_rhp_poles = scan.open_loop_rhp_poles
        self.axis_poles = scan.axis_poles

    def at(self, f) -> np.ndarray:
        """Response at signed frequencies ``f`` [Hz] inside the band."""
        f = np.asarray(f, dtype=float)
        lo, hi = self.band
        out = self.scan.interpolants(np.clip(np.abs(f).ravel(), lo, hi), cartesian=True)[1]
        neg = f.ravel() < 0
        out[neg] = np.conj(out[neg])
        return out.reshape(f.shape + self.values.shape[1:])

    def response(self, s) -> np.ndarray:
        """Response at ``s = j w`` [rad/s] on the imaginary axis inside the band."""
        s = np.asarray(s, dtype=complex)
        return self.at(s.imag / TWO_PI)


def _decimated(scan):
    """Every other sample of ``scan`` (first and last kept), or ``None`` when fewer
    than :data:`MIN_SAMPLES` samples leave nothing to compare."""
    n = scan.frequency.size
    if n < MIN_SAMPLES:
        return None
    keep = np.arange(0, n, 2)
    if keep[-1] != n - 1:
        keep = np.append(keep, n - 1)
    take = getattr(scan, "take", None)
    if take is not None:
        return take(keep)
    return type(scan)(scan.frequency[keep], scan.values[keep], scan.kind, scan.frame, scan.f1,
                      scan.axis_poles, scan.open_loop_rhp_poles)


_READINGS = weakref.WeakKeyDictionary()      # a scan is immutable: its readings once


def readings(port) -> tuple:
    """``(stated, cartesian, decimated)`` views of ``port`` (module docstring).

    A model port is returned three times (it is exact); a scan with fewer than
    :data:`MIN_SAMPLES` samples has ``None`` as its decimated reading (its
    resolution cannot be measured). A scan's readings are built once.
    """
    if not is_data(port):
        return (port, port, port)
    try:
        return _READINGS[port]
    except (KeyError, TypeError):
        pass
    out = (port, CartesianReading(port), _decimated(port))
    try:
        _READINGS[port] = out
    except TypeError:                           # not weak-referenceable: not cached
        pass
    return out


_ON_GRID = weakref.WeakKeyDictionary()       # a scan's three readings on its last full grid


def stated_at(port, f) -> np.ndarray:
    """The stated reading of ``port`` at frequencies ``f`` [Hz] >= 0 inside its band: a
    scan's own interpolation, a model's response (no copy, no band check)."""
    if is_data(port):
        return port.interpolants(np.asarray(f, dtype=float))
    return np.asarray(port.response(1j * TWO_PI * np.asarray(f, dtype=float)))


def readings_at(port, f, which=(0, 1, 2), keep: bool = False) -> list:
    """The readings ``which`` of ``port`` (0 stated, 1 cartesian, 2 decimated) at
    frequencies ``f`` [Hz] >= 0 inside its band, each shaped ``f.shape + (m, m)``-like
    as :meth:`impedance.Scan.at` (NaN for a decimated reading that does not exist).

    A model port is evaluated once for all readings. For a scan the stated and
    cartesian readings share one index search; with ``keep`` the three readings on
    this grid are kept with the scan (a scan is immutable), so that the next loop on
    the same grid reuses them.
    """
    f = np.asarray(f, dtype=float)
    if not is_data(port):
        return [stated_at(port, f)] * len(which)
    if keep:
        hit = _ON_GRID.get(port) if _weakable(port) else None
        if hit is not None and hit[0].shape == f.shape and np.array_equal(hit[0], f):
            return [hit[1][k] for k in which]
    lo, hi = port.band
    fa = np.clip(f.ravel(), lo, hi)
    want = (0, 1, 2) if keep else tuple(which)
    out = [None, None, None]
    if 1 in want:
        out[0], out[1] = port.interpolants(fa, cartesian=True)
    elif 0 in want:
        out[0] = port.interpolants(fa)
    if 2 in want:
        dec = readings(port)[2]
        if dec is None:
            out[2] = np.full((fa.size, port.values[0].size), np.nan + 0j)
        else:
            dlo, dhi = dec.band
            out[2] = dec.interpolants(np.clip(fa, dlo, dhi))
    tail = port.values.shape[1:]
    out = [None if v is None else v.reshape(f.shape + tail) for v in out]
    if keep and _weakable(port):
        _ON_GRID[port] = (f.copy(), out)
    return [out[k] for k in which]


def _weakable(obj) -> bool:
    try:
        weakref.ref(obj)
        return True
    except TypeError:
        return False


_SUSPECTED = weakref.WeakKeyDictionary()


def suspected_axis_poles(scan, declared=(), phase_step: float = 0.6 * np.pi,
                         growth: float = 2.0) -> tuple:
    """Frequencies [Hz] where the samples of ``scan`` suggest an undeclared axis pole.

    An interval ``[f_i, f_i+1]`` qualifies when some entry's unwrapped phase
    steps by more than ``phase_step`` across it while its magnitude grows
    toward it from both sides (by at least ``growth`` over the neighbouring
    interval on each side), as ``1 / |f - f_p|**k`` does; so does a single
    sample at least ``growth**2`` times larger than both neighbours. Intervals
    holding a declared pole (``declared`` [Hz]) are skipped.

    Returns
    -------
    tuple of float
        Geometric centres [Hz] of the suspicious intervals (or the sample).
    """
    key = (tuple(declared), phase_step, growth)
    try:
        return _SUSPECTED[scan][key]
    except (KeyError, TypeError):
        pass
    out = _suspected(scan, declared, phase_step, growth)
    try:
        _SUSPECTED.setdefault(scan, {})[key] = out
    except TypeError:
        pass
    return out


def _suspected(scan, declared, phase_step, growth) -> tuple:
    f = scan.frequency
    n = f.size
    if n < 4:
        return ()
    flat = scan.values.reshape(n, -1)
    mag = np.abs(flat)
    phase = getattr(scan, "_phase", None)            # a Scan's own unwrapped phase
    if phase is None or phase.shape != flat.shape:
        phase = np.unwrap(np.angle(flat), axis=0)
    step = np.abs(np.diff(phase, axis=0))                       # (n-1, entries)
    with np.errstate(divide="ignore", invalid="ignore"):
        i = np.arange(1, n - 2)
        gap = np.any((step[i] > phase_step) & (mag[i] >= growth * mag[i - 1])
                     & (mag[i + 1] >= growth * mag[i + 2]), axis=1)
        j = np.arange(1, n - 1)
        spike = np.any(mag[j] >= growth ** 2 * np.maximum(mag[j - 1], mag[j + 1]), axis=1)
    out = [float(np.sqrt(f[k] * f[k + 1])) for k in i[gap]] + [float(f[k]) for k in j[spike]]
    declared = [float(p) for p in declared]

    def near_declared(fc):
        return any(abs(fc - p) <= 0.05 * max(p, 1.0) for p in declared)
    return tuple(sorted({fc for fc in out if not near_declared(fc)}))
