"""Nyquist criterion on band-limited data: eigenloci crossings over a scanned band.

A scan (:class:`impedance.Scan`) is known only on ``[f_min, f_max]`` of the
imaginary axis, so the Nyquist contour cannot be closed from the data. As
scan tools do, the criterion counts the signed crossings of the real axis
left of -1 by each characteristic locus ``lambda_i(j w)`` of the return ratio
over the band, and mirrors them to negative frequencies (conjugate symmetry
of real systems: the mirrored half of the locus, traversed in the opposite
direction, crosses the same points in the same sense). A crossing from
``Im < 0`` to ``Im > 0`` at ``Re < -1`` (``w > 0``) is one clockwise
encirclement of -1 per half contour; ``N = 2 sum(signs)`` and the closed
loop has ``Z = P + N`` right-half-plane poles.

What the data do not say is stated, never filled in: the verdict reports the
band, the loci's end points and the assumption that outside the band no
locus crosses the real axis left of -1 (credible when the loci end inside
the unit circle; a note says when they do not), and that a scanned port
without ``open_loop_rhp_poles`` is stable on its own (``P = 0``).

Ambiguity. Between two neighbouring samples the locus is not known; the
criterion takes the chord. Where the chord crosses the real axis while the
phase of ``1 + lambda`` (seen from -1) steps by more than pi/4, the data do
not tell on which side of -1 the locus crosses; the verdict is then
undecided (``stable is None``) and lists those intervals. The samples are the
union of the scans' own frequencies inside the common band (a model port is
evaluated exactly there, a scan at another scan's frequencies by its stated
interpolation in log-frequency of log-magnitude and unwrapped phase).

Poles on the axis. A port's ``axis_poles`` inside the band are passed on a
small semicircle into the right half plane; the locus then sweeps a large
clockwise arc from its value just below the pole to its value just above,
which is counted like any other crossing of the negative real axis.

Frames. When any port is dq (2 x 2 real-frame matrices), every port is taken
to the dq frame (model ports by :class:`impedance.ports.DQPort`, siso scans
by :meth:`impedance.Scan.to_frame`) and the criterion runs on 2 x 2 blocks:
the bus loop ``Z_g sum_k N_k Y_k`` is 2 x 2, and with class feeders the
return ratio ``L = Y M`` of :mod:`criteria.generalized` is 2K x 2K, block
``L[k, j] = Y_k (Z_g N_j + delta_kj Z_f,k N_k)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance import Grid, Inverter
from impedance.ports import DQPort, GridPort, InverterPort

from .nyquist import class_port, port_alone_verdict, stability_rule
from .population import check_grid, check_population

__all__ = ["BandVerdict", "BandLoop", "bandlimited_verdict", "AMBIGUOUS_STEP"]

TWO_PI = 2 * np.pi
#: Phase step of ``1 + lambda`` between neighbours above which a crossing is ambiguous [rad].
AMBIGUOUS_STEP = np.pi / 4
_POLE_RTOL = 1e-9


@dataclass(frozen=True)
class BandVerdict:
    """Verdict of the band-limited criterion, with its evidence and assumptions.

    Attributes
    ----------
    stable : bool or None
        ``None`` when the data leave a crossing ambiguous (see ``ambiguous``).
    decided : bool
    encirclements : int or None
        ``N``: clockwise encirclements of -1, the band's crossings mirrored.
    open_loop_rhp_poles : int
        ``P``, counted for model inverters, given or assumed 0 for scans.
    closed_loop_rhp_poles : int or None
        ``Z = P + N``.
    band : tuple of float
        ``(f_min, f_max)`` [Hz] the verdict covers.
    frame : str
        ``"siso"`` or ``"dq"``.
    crossings : tuple
        ``(locus, frequency [Hz], Re lambda, sign)``: real-axis crossings left
        of -1 at positive frequency (sign +1 from Im < 0 to Im > 0).
    ends : tuple
        ``(lambda(f_min), lambda(f_max))`` of each locus.
    ambiguous : tuple
        ``(locus, f_a, f_b)`` [Hz]: intervals where ``1 + lambda`` turns by
        more than :data:`AMBIGUOUS_STEP` between neighbouring samples.
    closest_approach : float
        ``min |1 + lambda|`` over loci and band [-].
    closest_frequency : float
        Where it occurs [Hz].
    alone : tuple of AloneVerdict
    assumptions : tuple of str
        What the verdict takes for granted (open-loop poles, the contour).
    notes : tuple of str
    frequency : ndarray
        Samples [Hz].
    eigenloci : ndarray
        ``lambda_i(j 2 pi frequency)``, shape ``(frequency.size, n_loci)``.
    """
    stable: bool | None
    decided: bool
    encirclements: int | None
    open_loop_rhp_poles: int
    closed_loop_rhp_poles: int | None
    band: tuple
    frame: str
    crossings: tuple
    ends: tuple
    ambiguous: tuple
    closest_approach: float
    closest_frequency: float
    alone: tuple
    assumptions: tuple
    notes: tuple
    population: tuple
    delay: str
    frequency: np.ndarray = field(repr=False)
    eigenloci: np.ndarray = field(repr=False)
    method: str = "nyquist (band-limited)"
    converged: bool = True


def _in_frame(port, frame, f1):
    if port.frame == frame:
        return port
    if frame == "siso":
        raise ValueError("a dq port cannot join a siso criterion here")
    if hasattr(port, "to_frame"):
        return port.to_frame("dq")
    if hasattr(port, "in_frame"):
        return port.in_frame("dq")
    return DQPort(port, f1)


class BandLoop:
    """A population on a grid, evaluated on the samples of a common band.

    Build once, judge many count vectors (:meth:`judge`): the responses are
    evaluated at construction, so a count sweep costs only the loop algebra.

    Parameters
    ----------
    classes : sequence of Inverter or Port
        The classes, in order (counts are given to :meth:`judge`).
    grid : Grid, Network or impedance Port
    delay : str, default "exact"
        Delay model of the model inverters.
    feeders : sequence of Grid, optional
        One per class (see :mod:`criteria.generalized`).
    frequency : array_like, optional
        Samples [Hz]; default the union of the scans' samples in the band.
    """

    def __init__(self, classes, grid, delay: str = "exact", feeders=None, frequency=None,
                 expand: bool = False):
        self.classes = tuple(classes)
        self.delay = delay
        ports = [class_port(c, delay, f"class {i}") for i, c in enumerate(self.classes)]
        gp = check_grid(grid, ports=True)
        allp = ports + [gp]
        self.frame = "dq" if any(p.frame == "dq" for p in allp) else "siso"
        f1s = {round(float(p.f1), 9) for p in allp if p.frame == "dq" and hasattr(p, "f1")}
        if len(f1s) > 1:
            raise ValueError(f"dq ports rotate at different frame frequencies f1: {sorted(f1s)} Hz")
        self.f1 = f1s.pop() if f1s else 50.0
        self.ports = [_in_frame(p, self.frame, self.f1) for p in ports]
        self.grid_port = _in_frame(gp, self.frame, self.f1)
        fd = [None] * len(ports) if feeders is None else list(feeders)
        if len(fd) != len(ports):
            raise ValueError(f"feeders must give one impedance per class ({len(ports)}), got {len(fd)}")
        self.feeder_ports = None if all(f is None or not (f.L or f.R) for f in fd) else [
            _in_frame(GridPort(Grid(L=0.0) if f is None else f), self.frame, self.f1) for f in fd]
        scans = [p for p in self.ports + [self.grid_port] if hasattr(p, "band")]
        if not scans and frequency is None:
            raise ValueError("the band-limited criterion needs at least one scan (a port with a "
                             "band) or a frequency grid [Hz]")
        if scans:
            lo, hi = max(p.band[0] for p in scans), min(p.band[1] for p in scans)
        else:
            lo, hi = float(np.min(frequency)), float(np.max(frequency))
        if lo >= hi:
            raise ValueError("the scans do not overlap: bands "
                             + ", ".join(f"{p.band[0]:.6g}..{p.band[1]:.6g} Hz" for p in scans)
                             + "; a verdict needs one common band")
        self.band = (float(lo), float(hi))
        poles = set()
        for p in self.ports + [self.grid_port] + (self.feeder_ports or []):
            poles |= set(getattr(p, "axis_poles", ()))
        self.axis_poles = tuple(sorted(p for p in poles if lo < p < hi))
        if frequency is None:
            f = np.unique(np.concatenate([p.frequency for p in scans]))
            f = f[(f >= lo) & (f <= hi)]
        else:
            f = np.asarray(frequency, dtype=float)
            if f.ndim != 1 or f.size < 2 or np.any(~np.isfinite(f)) or np.any(np.diff(f) <= 0):
                raise ValueError("frequency must be a strictly increasing 1-D array of finite "
                                 "values [Hz] with at least 2 points")
            if f[0] < lo * (1 - 1e-12) or f[-1] > hi * (1 + 1e-12):
                raise ValueError(f"frequency {f[0]:.6g}..{f[-1]:.6g} Hz is not covered by the scans' "
                                 f"common band {lo:.6g}..{hi:.6g} Hz")
        for fp in self.axis_poles:
            f = f[np.abs(f - fp) > _POLE_RTOL * fp]
        if f.size < 2:
            raise ValueError(f"the common band {lo:.6g}..{hi:.6g} Hz holds fewer than 2 samples")
        self.frequency = f
        s = 1j * TWO_PI * f
        m = 1 if self.frame == "siso" else 2
        shape = (f.size, m, m)
        self.Y = np.stack([np.asarray(p.response(s)).reshape(shape) for p in self.ports])
        self.Zg = np.asarray(self.grid_port.response(s)).reshape(shape)
        self.Zf = None if self.feeder_ports is None else np.stack(
            [np.asarray(p.response(s)).reshape(shape) for p in self.feeder_ports])
        if self.Zf is None and expand and len(self.ports) > 1:
            self.Zf = np.zeros((len(self.ports),) + shape, dtype=complex)
        # intervals that straddle an axis pole: the locus goes round a large arc there
        self.gap = np.zeros(f.size - 1, dtype=bool)
        for fp in self.axis_poles:
            self.gap |= (f[:-1] < fp) & (f[1:] > fp)
        self._alone = {}

    def alone(self, c):
        key = id(c)
        if key not in self._alone:
            self._alone[key] = port_alone_verdict(c, self.delay)
        return self._alone[key]

    def return_ratio(self, counts) -> np.ndarray:
        """Return ratio for rows of counts: ``(R, S, m, m)`` without feeders (the
        bus loop ``Z_g sum N_k Y_k``), ``(R, S, K m, K m)`` with them."""
        counts = np.atleast_2d(np.asarray(counts, dtype=float))
        NY = np.einsum("rk,ksij->rsij", counts, self.Y)
        if self.Zf is None:
            return self.Zg[None] @ NY
        K, S, m, _ = self.Y.shape
        R = counts.shape[0]
        out = np.zeros((R, S, K * m, K * m), dtype=complex)
        for k in range(K):
            for j in range(K):
                M = self.Zg * counts[:, j, None, None, None] + (
                    self.Zf[k] * counts[:, k, None, None, None] if j == k else 0.0)
                out[:, :, k * m:(k + 1) * m, j * m:(j + 1) * m] = self.Y[k][None] @ M
        return out

    def loci(self, counts) -> np.ndarray:
        """Characteristic loci ``(R, S, n)``, continuous in frequency."""
        L = self.return_ratio(counts)
        n = L.shape[-1]
        if n == 1:
            return L[..., 0]
        if n == 2:
            tr = L[..., 0, 0] + L[..., 1, 1]
            det = L[..., 0, 0] * L[..., 1, 1] - L[..., 0, 1] * L[..., 1, 0]
            disc = np.sqrt(tr * tr / 4 - det)
            lam = np.stack([tr / 2 + disc, tr / 2 - disc], axis=-1)
            p, c = lam[:, :-1], lam[:, 1:]
            swap = (np.abs(p[..., 0] - c[..., 1]) + np.abs(p[..., 1] - c[..., 0])
                    < np.abs(p[..., 0] - c[..., 0]) + np.abs(p[..., 1] - c[..., 1]))
            parity = np.concatenate([np.zeros((lam.shape[0], 1), bool),
                                     np.cumsum(swap, axis=1) % 2 == 1], axis=1)
            return np.where(parity[..., None], lam[..., ::-1], lam)
        from .generalized import _track
        return np.stack([_track(np.linalg.eigvals(row)) for row in L])

    def judge(self, counts):
        """Crossings and ambiguity for rows of counts.

        Returns
        -------
        dict of arrays
            ``N`` (R,) clockwise encirclements (mirrored), ``ambiguous`` (R,)
            bool, ``P`` (R,), ``stable`` (R,) bool (False where ambiguous; see
            ``ambiguous``), ``loci`` (R, S, n) and the per-interval masks
            ``cross_sign`` (R, S-1, n) and ``step_bad`` (R, S-1, n).
        """
        counts = np.atleast_2d(np.asarray(counts, dtype=float))
        lam = self.loci(counts)
        a, b = lam[:, :-1], lam[:, 1:]
        up_a, up_b = a.imag >= 0, b.imag >= 0
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(up_a != up_b, a.imag / (a.imag - b.imag), 0.0)
        re = a.real + t * (b.real - a.real)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.abs(np.angle((1 + b) / (1 + a)))
        # across an axis pole a locus either stays put (chord) or swings round a large arc
        gap = self.gap[None, :, None] & (step > AMBIGUOUS_STEP)
        sign = np.where((up_a != up_b) & (re < -1) & ~gap, np.where(up_b, 1, -1), 0)
        arc = np.zeros(sign.shape, dtype=int)
        arc_bad = np.zeros(sign.shape, dtype=bool)
        if gap.any():
            ang_a, ang_b = np.angle(a), np.angle(b)
            sweep = np.mod(ang_a - ang_b, TWO_PI)                   # clockwise, from arg a to arg b
            passes = np.mod(ang_a - np.pi, TWO_PI) < sweep          # ... through angle pi
            arc = np.where(gap & passes, 1, 0)
            arc_bad = gap & ((np.abs(a) <= 1) | (np.abs(b) <= 1))
        # a crossing of the real axis whose side of -1 rests on a large turn about -1
        step_bad = ((step > AMBIGUOUS_STEP) & (up_a != up_b) & ~gap) | arc_bad
        N = 2 * (sign.sum(axis=(1, 2)) + arc.sum(axis=(1, 2)))
        ambiguous = step_bad.any(axis=(1, 2))
        present = counts > 0
        P = np.array([sum(self.alone(c).rhp_zeros for c, on in zip(self.classes, row) if on)
                      for row in present]) + self._grid_P()
        alone_ok = [self.alone(c).stable for c in self.classes]
        stable = stability_rule(N + P, alone_ok, counts, np.zeros(len(N)), True) & ~ambiguous
        return dict(N=N, P=P, ambiguous=ambiguous, stable=stable, loci=lam,
                    cross_sign=sign + arc, cross_re=re, step_bad=step_bad)

    def _grid_P(self):
        P = getattr(self.grid_port, "open_loop_rhp_poles", None)
        return 0 if P is None else int(P)

    def assumptions(self, counts_row):
        out = []
        for i, (c, n) in enumerate(zip(self.classes, counts_row)):
            if n > 0 and not isinstance(c, (Inverter, InverterPort)):
                P = getattr(c, "open_loop_rhp_poles", None)
                out.append(f"class {i} ({type(c).__name__}) " + (
                    "is taken as stable on its own: open_loop_rhp_poles not given, P = 0 assumed"
                    if P is None else f"has P = {P} open-loop RHP poles, as given"))
        if getattr(self.grid_port, "open_loop_rhp_poles", 0) is None:
            out.append("the grid scan is taken as having no RHP poles (P = 0 assumed)")
        lo, hi = self.band
        out.append(f"contour not closed by the data: only {lo:.6g}..{hi:.6g} Hz (and its mirror) is "
                   "counted; outside it no locus is assumed to cross the real axis left of -1")
        return out


def bandlimited_verdict(population, grid, delay: str = "exact", feeders=None, frequency=None,
                        generalized: bool = False) -> BandVerdict:
    """Judge a population with band-limited ports (module docstring).

    Parameters
    ----------
    population : sequence of (Inverter or Port, count)
    grid : Grid, Network or impedance Port
    delay : str, default "exact"
    feeders : sequence of Grid or None, optional
    frequency : array_like, optional
        Samples [Hz] inside the common band.
    generalized : bool, default False
        Always build the K m x K m return ratio (else the m x m bus loop
        when there is no feeder; the nonzero eigenloci are the same).
    """
    pop = check_population(population, ports=True)
    keep = [k for k, (_, n) in enumerate(pop) if n > 0]
    merged = tuple(pop[k] for k in keep)
    fd = None if feeders is None else [feeders[k] for k in keep]
    loop = BandLoop([c for c, _ in merged], grid, delay, fd, frequency, expand=generalized)
    counts = np.array([[n for _, n in merged]])
    r = loop.judge(counts)
    lam = r["loci"][0]
    f = loop.frequency
    crossings = []
    for i, k in zip(*np.nonzero(r["cross_sign"][0])):
        a, b = lam[i, k], lam[i + 1, k]
        t = a.imag / (a.imag - b.imag) if a.imag != b.imag else 0.0
        fc = f[i] * (f[i + 1] / f[i]) ** min(max(t, 0.0), 1.0)     # log-frequency interpolation
        crossings.append((int(k), float(fc), float(r["cross_re"][0, i, k]), int(r["cross_sign"][0, i, k])))
    amb = tuple((int(k), float(f[i]), float(f[i + 1])) for i, k in zip(*np.nonzero(r["step_bad"][0])))
    ends = tuple((complex(lam[0, k]), complex(lam[-1, k])) for k in range(lam.shape[1]))
    dist = np.abs(1 + lam)
    i, k = np.unravel_index(np.argmin(dist), dist.shape)
    alone = tuple(loop.alone(c) for c, _ in merged)
    notes = []
    from .nyquist import alone_notes
    notes += alone_notes([(c, n) for c, n in merged if isinstance(c, Inverter)],
                         [a for (c, _), a in zip(merged, alone) if isinstance(c, Inverter)], delay)
    lo, hi = loop.band
    for kk, (e0, e1) in enumerate(ends):
        for where, e in ((f"{f[0]:.6g} Hz", e0), (f"{f[-1]:.6g} Hz", e1)):
            if abs(e) >= 1:
                notes.append(f"locus {kk} ends outside the unit circle at {where} (|lambda| = "
                             f"{abs(e):.3g}): a crossing left of -1 beyond the band cannot be excluded")
    if amb:
        notes.append(f"undecided: {len(amb)} interval(s) where 1 + lambda turns by more than "
                     f"{np.degrees(AMBIGUOUS_STEP):.0f} deg between neighbouring samples (first "
                     f"{amb[0][1]:.6g}..{amb[0][2]:.6g} Hz, locus {amb[0][0]}); the data do not say "
                     "on which side of -1 the locus passes: scan more densely there")
    decided = not bool(r["ambiguous"][0])
    N, P = int(r["N"][0]), int(r["P"][0])
    return BandVerdict(stable=bool(r["stable"][0]) if decided else None, decided=decided,
                       encirclements=N if decided else None, open_loop_rhp_poles=P,
                       closed_loop_rhp_poles=N + P if decided else None, band=(lo, hi),
                       frame=loop.frame, crossings=tuple(crossings), ends=ends, ambiguous=amb,
                       closest_approach=float(dist[i, k]), closest_frequency=float(f[i]),
                       alone=alone, assumptions=tuple(loop.assumptions(counts[0])),
                       notes=tuple(notes), population=merged, delay=delay, frequency=f,
                       eigenloci=lam)
