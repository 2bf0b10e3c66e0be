"""Phase change of a complex function along the positive imaginary axis, on a
frequency grid refined until no turn of the locus can hide between samples.

Both Nyquist criteria and the open-loop pole count reduce to this: the net
change of ``arg F(j omega)`` for ``omega`` from 0 to the end of the grid.
A sample interval is bisected while the phase step across it exceeds
``max_step`` or the magnitude changes by more than a factor ``max_ratio``
(a locus passing close to the origin does both). ``F`` may be evaluated for
many populations at once (leading axes); an interval is refined when any of
them needs it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from impedance.errors import PVHostingError

__all__ = ["PhaseChange", "phase_change", "base_omega", "ContourTurns", "nyquist_turns"]

#: Most complex samples (populations x frequency points) a refinement may hold (320 MB).
MAX_VALUES = 20_000_000


@dataclass(frozen=True)
class PhaseChange:
    """Result of :func:`phase_change`.

    Attributes
    ----------
    delta : ndarray
        Net phase change of ``F`` over the grid, per population [rad].
    omega : ndarray
        The refined grid [rad/s].
    values : ndarray
        ``F(j omega)``, shape ``(..., omega.size)``.
    converged : bool
        False when refinement stopped at its limits with steps still too
        large (a locus passing through or extremely close to the origin).
    """
    delta: np.ndarray
    omega: np.ndarray
    values: np.ndarray
    converged: bool


def base_omega(features_hz=(), f_top: float = 1e5, points: int = 600, per_feature: int = 121,
               floor: float = 1e-3, merge: bool = False) -> np.ndarray:
    """Starting grid [rad/s] of every frequency search here (the one grid policy):
    0, a log grid of ``points`` from 0.01 Hz to ``f_top`` [Hz] and clusters of
    points around each feature frequency (PR and LCL resonances).

    ``features_hz`` is a sequence of ``(f_center, half_width)`` pairs [Hz]; each
    cluster spans ``max(f_center - half_width, floor) .. f_center + half_width``
    with ``per_feature`` points. With ``merge`` (many classes at once: the batched
    solver), duplicate features count once and overlapping clusters merge into one
    at the finer spacing (at most 4000 points each).
    """
    parts = [np.zeros(1), np.geomspace(1e-2, f_top, points)]
    if not merge:
        for fc, hw in features_hz:
            if fc > 0 and hw > 0:
                parts.append(np.linspace(max(fc - hw, floor), fc + hw, per_feature))
        return 2 * np.pi * np.unique(np.concatenate(parts))
    feats = sorted({(round(fc, 9), round(hw, 9)) for fc, hw in features_hz})
    iv = sorted((max(fc - hw, floor), fc + hw, 2 * hw / (per_feature - 1))
                for fc, hw in feats if fc > 0 < hw)
    merged = []
    for lo, hi, d in iv:
        if merged and lo <= merged[-1][1]:
            merged[-1] = [merged[-1][0], max(hi, merged[-1][1]), min(d, merged[-1][2])]
        else:
            merged.append([lo, hi, d])
    for lo, hi, d in merged:
        parts.append(np.linspace(lo, hi, int(min(4000, np.ceil((hi - lo) / d))) + 1))
    return 2 * np.pi * np.unique(np.concatenate(parts))


def phase_change(func, omega, max_step: float = np.pi / 8, max_ratio: float = 2.0,
                 max_rounds: int = 60, max_points: int = 200_000, split: int = 2) -> PhaseChange:
    """Net phase change of ``func(omega)`` over an adaptively refined grid.

    Parameters
    ----------
    func : callable
        ``func(omega) -> complex ndarray`` of shape ``(..., omega.size)``,
        the function evaluated at ``s = j omega``.
    omega : array_like
        Initial grid [rad/s], non-negative and strictly increasing.
    max_step : float, default pi/8
        Largest phase step allowed between neighbouring samples [rad].
    max_ratio : float, default 2
        Largest magnitude ratio allowed between neighbouring samples.
    max_rounds, max_points : int
        Limits of the refinement (reaching them leaves ``converged`` False).
    split : int, default 2
        Parts each flagged interval is split into per round: more than 2 refines in
        fewer rounds (fewer calls of ``func``, each with more points).
        Memory is bounded too: refining past ``MAX_VALUES`` complex samples in
        all (populations x points) raises ``ValueError``.

    Returns
    -------
    PhaseChange
    """
    omega = np.asarray(omega, dtype=float)
    values = np.asarray(func(omega))
    log_ratio = np.log(max_ratio)

    def needs_split(i):
        """Intervals ``[i, i+1]`` whose locus turns or grows too much."""
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = values[..., i + 1] / values[..., i]
            bad = (np.abs(np.angle(ratio)) > max_step) | (np.abs(np.log(np.abs(ratio))) > log_ratio)
            bad |= ~np.isfinite(ratio)
        bad = bad.reshape(-1, i.size).any(axis=0)
        # an interval narrower than double precision can resolve cannot be split
        return bad & (omega[i + 1] - omega[i] > 1e-12 * np.maximum(omega[i + 1], 1.0))

    bad = needs_split(np.arange(omega.size - 1))
    converged = False
    for _ in range(max_rounds):
        if not bad.any():
            converged = True
            break
        idx = np.nonzero(bad)[0]
        k = split - 1                              # new points per split interval
        if omega.size + k * idx.size > max_points:
            break
        if (values.size // omega.size) * (omega.size + k * idx.size) > MAX_VALUES:
            raise PVHostingError(f"refining the frequency grid would hold more than {MAX_VALUES:g} "
                             f"samples ({values.size // omega.size} populations x "
                             f"{omega.size + k * idx.size} points); judge fewer populations at once")
        if k == 1:                                 # halving: the midpoints as always
            new = 0.5 * (omega[idx] + omega[idx + 1])
            at = idx + 1
        else:
            t = np.arange(1, split) / split
            new = (omega[idx, None] + t * (omega[idx + 1] - omega[idx])[:, None]).reshape(-1)
            at = np.repeat(idx + 1, k)
        new_values = np.asarray(func(new))
        omega = np.insert(omega, at, new)
        values = np.insert(values, at, new_values, axis=-1)
        # only the parts of each split interval need checking again
        pos = idx + k * np.arange(idx.size)        # first part's index after insertion
        bad = np.insert(bad, at, False)
        parts = (pos[:, None] + np.arange(split)).reshape(-1)
        bad[parts] = needs_split(parts)
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.nansum(np.angle(values[..., 1:] / values[..., :-1]), axis=-1)
    if np.any(values == 0):
        converged = False
    return PhaseChange(delta=np.asarray(delta), omega=omega, values=values, converged=converged)


@dataclass(frozen=True)
class ContourTurns:
    """Result of :func:`nyquist_turns`.

    Attributes
    ----------
    turns : ndarray
        Counter-clockwise turns of ``1 + L`` around the origin over the whole
        Nyquist contour (raw, should be whole numbers).
    axis : PhaseChange
        The refined positive-imaginary-axis part (``values`` are ``1 + L``).
    converged : bool
    """
    turns: np.ndarray
    axis: PhaseChange
    converged: bool


def nyquist_turns(loop, omega, limit=None, axis_poles=(), radius: float = 1e-6) -> ContourTurns:
    """Turns of ``1 + loop(s)`` around the origin along the Nyquist contour.

    The contour runs up the imaginary axis and closes through the right half
    plane. Only ``omega >= 0`` is traversed; the negative half follows by
    conjugate symmetry (``loop`` must be real-rational or a real
    quasi-rational function). Poles of ``loop`` on the axis at ``j w_p``
    (``w_p >= 0`` in ``axis_poles``) are passed on small semicircles into
    the right half plane (a quarter circle at the origin), so they count as
    left-half-plane poles. ``limit`` is ``loop`` at infinity (default: its
    value at the top of the grid, which must then be settled).

    With ``P`` open-loop poles in the open right half plane the closed loop
    has ``Z = P - turns`` right-half-plane poles (``N = -turns`` clockwise
    encirclements of -1).

    Parameters
    ----------
    loop : callable
        ``loop(s) -> complex ndarray`` of shape ``(..., s.size)``.
    omega : array_like
        Starting grid on the axis [rad/s], increasing, first point >= 0.
    limit : complex or ndarray, optional
    axis_poles : sequence of float
        ``w_p`` [rad/s] of poles on the imaginary axis.
    radius : float
        Indentation radius relative to ``max(w_p, 1)``.
    """
    F = lambda s: 1.0 + np.asarray(loop(s))                     # noqa: E731
    omega = np.asarray(omega, dtype=float)
    poles = sorted(float(p) for p in axis_poles)
    total = 0.0
    converged = True
    start = 0.0
    pieces = []
    for wp in poles:
        rho = radius * max(wp, 1.0)
        theta = np.linspace(0.0 if wp == 0 else -np.pi / 2, np.pi / 2, 65)
        arc = phase_change(lambda t: F(1j * wp + rho * np.exp(1j * t)), theta)
        if wp > 0:
            seg = np.concatenate([[start], omega[(omega > start) & (omega < wp - rho)], [wp - rho]])
            pc = phase_change(lambda w: F(1j * w), seg)
            total = total + pc.delta + np.angle(arc.values[..., 0] / pc.values[..., -1])
            converged &= pc.converged
            pieces.append(pc)
        total = total + arc.delta
        converged &= arc.converged
        start = wp + rho
        last_arc = arc
    seg = omega[omega > start] if poles else omega[omega >= start]
    if poles:
        seg = np.concatenate([[start], seg])
    pc = phase_change(lambda w: F(1j * w), seg)
    if poles:
        total = total + np.angle(pc.values[..., 0] / last_arc.values[..., -1])
    total = total + pc.delta
    converged &= pc.converged
    if limit is not None:
        total = total + np.angle((1.0 + np.asarray(limit)) / pc.values[..., -1])
    return ContourTurns(turns=np.asarray(total / np.pi), axis=pc, converged=bool(converged))
