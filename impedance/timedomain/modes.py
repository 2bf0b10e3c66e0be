"""The modes of a simulated deviation: rates and frequencies of the damped sinusoids
that make it up, estimated from the record alone (no model), to set beside the poles
of a small-signal model.

:func:`fit_modes` is the matrix-pencil method (Y. Hua, T. K. Sarkar, "Matrix pencil
method for estimating parameters of exponentially damped/undamped sinusoids in
noise", IEEE Trans. ASSP 38(5) 1990): the record, resampled at ``rate`` and
normalised per channel, is written as ``y_c[k] = sum_i a_ci z_i^k``; the Hankel
matrices of all channels (stacked) have rank equal to the number of modes, and the
``z_i`` are the eigenvalues of the pencil of the shifted right singular vectors.
Poles ``s_i = ln(z_i) / dt`` [1/s]; the amplitudes ``a_ci`` by least squares. A
record of real channels gives conjugate pairs; the mode with ``Im s >= 0`` stands for
its pair. Frequencies above ``rate / 2`` alias: start the window after the fast modes
have decayed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import PVHostingError

__all__ = ["ModeFit", "fit_modes"]


@dataclass(frozen=True, eq=False)
class ModeFit:
    """Modes of a record (:func:`fit_modes`), the largest at the window's end first.

    Attributes
    ----------
    poles : ndarray of complex
        ``sigma + j 2 pi f`` [1/s], ``Im >= 0`` (one of each conjugate pair).
    size : ndarray
        Each mode's amplitude at the end of the window, relative to the largest
        channel value there (summed over channels, per-channel normalised) [-].
    initial : ndarray
        Each mode's amplitude at the start of the window in the per-channel normalised
        record (summed over channels) [-].
    window : tuple of float
        ``(start, stop)`` of the fitted record [s].
    rate : float
        Resampling rate of the fit [Hz].
    residual : float
        RMS misfit of the modes over the window, relative to the RMS record [-].
    """
    poles: np.ndarray
    size: np.ndarray
    initial: np.ndarray
    window: tuple
    rate: float
    residual: float

    @property
    def dominant(self) -> complex:
        """The largest mode at the window's end [1/s]."""
        return complex(self.poles[0])

    def significant(self, share: float = 1e-3) -> np.ndarray:
        """Which modes are at least ``share`` of the largest, at the start or at the end
        of the window (a decaying mode counts by its start, a growing one by its end)."""
        big = np.maximum(self.size / self.size.max(), self.initial / self.initial.max())
        return big >= share

    def nearest(self, pole: complex, share: float = 1e-3) -> complex:
        """The fitted mode closest to ``pole`` [1/s] (taken with ``Im >= 0``) among the
        :meth:`significant` ones."""
        p = complex(pole.real, abs(pole.imag))
        cand = self.poles[self.significant(share)]
        return complex(cand[np.argmin(np.abs(cand - p))])

    def oscillatory(self, above: float = 0.0) -> complex:
        """The least-damped fitted mode above ``above`` [Hz] (the largest real part) among
        the :meth:`significant` ones [1/s]."""
        ok = self.significant() & (self.poles.imag > 2 * math.pi * above)
        if not np.any(ok):
            return complex("nan")
        cand = self.poles[ok]
        return complex(cand[np.argmax(cand.real)])


def fit_modes(time, deviation, start: float = 0.0, stop: float | None = None,
              rate: float = 2000.0, order: int = 16, tol: float = 1e-8) -> ModeFit:
    """Rates and frequencies of the modes of a deviation (module docstring).

    Parameters
    ----------
    time : array_like, shape (n,)
        Uniformly spaced times [s].
    deviation : array_like, shape (n,) or (channels, n)
        Real or complex (a complex channel counts as its real and imaginary parts);
        deviations from a steady state [any unit].
    start, stop : float
        The window fitted [s] (default: from 0 to the end).
    rate : float, default 2000
        Resampling rate [Hz] (the record is decimated to the nearest whole step).
    order : int, default 16
        Most modes fitted (a conjugate pair counts two); fewer when the record's
        singular values fall below ``tol`` of the largest.
    tol : float, default 1e-8

    Returns
    -------
    ModeFit
    """
    t = np.asarray(time, dtype=float)
    y = np.atleast_2d(np.asarray(deviation))
    if t.ndim != 1 or t.size < 2 or y.ndim != 2 or y.shape[1] != t.size:
        raise PVHostingError(f"time (shape {t.shape}) and deviation (shape {y.shape}) must "
                             "share their last dimension, at least 2 points")
    if np.iscomplexobj(y):
        y = np.vstack([y.real, y.imag])
    y = y.astype(float)
    if not np.all(np.isfinite(y)):
        raise PVHostingError("deviation must be finite")
    dt0 = float(t[1] - t[0])
    if not dt0 > 0:
        raise PVHostingError(f"time must increase, got step {dt0!r} s")
    if not (math.isfinite(rate) and rate > 0):
        raise PVHostingError(f"rate must be a positive resampling rate [Hz], got {rate!r}")
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise PVHostingError(f"order must be a whole number >= 1, got {order!r}")
    stop = float(t[-1]) if stop is None else float(stop)
    step = max(1, int(round(1.0 / (rate * dt0))))
    idx = np.nonzero((t >= start - 1e-12) & (t <= stop + 1e-12))[0][::step]
    if idx.size < 3 * order:
        raise PVHostingError(f"the window [{start:g}, {stop:g}] s at {1 / (step * dt0):g} Hz "
                             f"holds {idx.size} points; need at least 3 order = {3 * order}")
    dt = step * dt0
    scale = np.abs(y[:, idx]).max(axis=1)
    keep = scale > 0
    if not np.any(keep):
        raise PVHostingError("deviation is zero over the window: no mode to fit")
    Y = y[keep][:, idx] / scale[keep, None]
    ns = Y.shape[1]
    Lp = ns // 2                                   # pencil parameter
    H = np.vstack([np.lib.stride_tricks.sliding_window_view(c, Lp + 1) for c in Y])
    _, S, Vh = np.linalg.svd(H, full_matrices=False)
    r = int(min(order, np.count_nonzero(S > tol * S[0])))
    V = Vh[:r].T
    z = np.linalg.eigvals(np.linalg.pinv(V[:-1]) @ V[1:])
    z = z[np.abs(z) > 0]
    k = np.arange(ns)
    Z = z[None, :] ** k[:, None]
    a, *_ = np.linalg.lstsq(Z, Y.T.astype(complex), rcond=None)
    fit = (Z @ a).real
    residual = float(np.sqrt(np.mean((fit - Y.T) ** 2) / np.mean(Y ** 2)))
    s = np.log(z.astype(complex)) / dt
    start_size = np.linalg.norm(a, axis=1)
    end = start_size * np.abs(z) ** (ns - 1)
    end = end / max(np.abs(Y[:, -1]).max(), 1e-300)
    # one of each conjugate pair (real channels): the one with Im >= 0, sizes added
    up = s.imag >= -1e-9 * np.abs(s).max()
    poles, size, first = [], [], []
    for i in np.nonzero(up)[0]:
        twin = np.abs(s - np.conj(s[i]))
        twin[i] = np.inf
        j = int(np.argmin(twin))
        pair = abs(s[i].imag) > 1e-9 * abs(s[i]) and not up[j]
        poles.append(complex(s[i].real, abs(s[i].imag)))
        size.append(end[i] + (end[j] if pair else 0.0))
        first.append(start_size[i] + (start_size[j] if pair else 0.0))
    poles, size, first = np.array(poles), np.array(size), np.array(first)
    o = np.argsort(-size)
    return ModeFit(poles=poles[o], size=size[o], initial=first[o],
                   window=(float(t[idx[0]]), float(t[idx[-1]])), rate=1.0 / dt,
                   residual=residual)
