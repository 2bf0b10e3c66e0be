"""Nyquist criterion on band-limited data: eigenloci crossings over a scanned band.

A scan (:class:`impedance.Scan`) is known only on ``[f_min, f_max]`` of the
imaginary axis, so the Nyquist contour cannot be closed from the data. As
scan tools do, the criterion counts the signed crossings of the real axis
left of -1 by each characteristic locus ``lambda_i(j w)`` of the return ratio
over the band, and mirrors them to negative frequencies (conjugate symmetry
of real systems). A crossing from ``Im < 0`` to ``Im > 0`` at ``Re < -1``
(``w > 0``) is one clockwise encirclement of -1 per half contour;
``N = 2 sum(signs)`` and the closed loop has ``Z = P + N`` right-half-plane
poles.

One evaluation for every question. The loci are those of the ports' stated
responses (a scan's own interpolation, :class:`impedance.Scan`), evaluated
on the scans' samples, the geometric midpoint of every interval, and more
points wherever ``1 + lambda`` turns by more than :data:`REFINE_STEP`
between neighbours (each such interval split in four, recursively, by the
interpolant, so a crossing's side of -1 is that of the interpolant, not of
a chord between samples). Each count refines for itself: its verdict does
not depend on the counts judged with it.
:func:`criteria.critical_counts`, :func:`criteria.stability_map`,
:func:`criteria.hosting_map` and :func:`criteria.margins` use this same
loop, so their answers cannot contradict each other.

Resolution, measured (:mod:`criteria.resolution`). Every scan is read three
ways (its stated interpolation, a cartesian interpolation of the same
samples, and the scan decimated by two); how far each locus moves between
readings, ``delta_i(f)``, taken over each point and its neighbours, is its
uncertainty (the decimated reading's move divided by
:data:`DECIMATED_SCALE`, its Richardson estimate at the scan's own spacing). Where a chord of a locus passes within ``delta_i`` of -1, -1 lies
within what the data do not say and the verdict is **undecided**
(``stable is None``), naming the band to rescan. Elsewhere no reading moves
a crossing to the other side of -1. A scan with fewer
than :data:`criteria.resolution.MIN_SAMPLES` samples cannot be measured and
never decides; nor does a scan whose samples suggest an undeclared pole on
the axis (:func:`criteria.resolution.suspected_axis_poles`).

Poles on the axis and the band's edges (:mod:`criteria.contour`): an arc round each
declared pole on the axis, counted from the data on both sides, or undecided; a
verdict that holds within the band only where a locus ends outside the unit circle
without settling.

Frames. When any port is dq (2 x 2 real-frame matrices), every port is taken
to the dq frame (model ports by :class:`impedance.ports.DQPort`, siso scans
by :meth:`impedance.Scan.to_frame`) and the criterion runs on 2 x 2 blocks:
the bus loop ``Z_g sum_k N_k Y_k`` is 2 x 2, and with class feeders the
return ratio ``L = Y M`` of :mod:`criteria.generalized` is 2K x 2K, block
``L[k, j] = Y_k (Z_g N_j + delta_kj Z_f,k N_k)``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from impedance import Grid, Inverter
from impedance.sweeps import check_frequency
from impedance.ports import (GridPort, InverterPort, axis_poles_of, band_of, f1_of, in_frame,
                             operating_point_of)

from .alone import alone_notes, port_alone_verdict
from .contour import ARC_MIN, EDGE_FRACTION, origin_arc, pole_arc, pole_reach, within_band
from .loci import class_port, mask_runs, mm2, stability_rule, track, weighted
from .results import Verdict
from .population import check_grid, check_population
from .resolution import (MIN_SAMPLES, is_data, readings, readings_at, stated_at,
                         suspected_axis_poles)
from impedance.errors import PVHostingError

__all__ = ["BandVerdict", "BandLoop", "shared_loop", "bandlimited_verdict", "REFINE_STEP", "ARC_MIN",
           "DECIMATED_SCALE", "EDGE_FRACTION"]

TWO_PI = 2 * np.pi
#: Turn of ``1 + lambda`` between neighbouring points above which the interval is split [rad].
REFINE_STEP = np.pi / 8
#: The decimated reading's spread is divided by this: an interpolant of second order
#: errs about 4 times more at twice the spacing, so its error at the scan's own spacing
#: is about (decimated - stated) / 3 (Richardson).
DECIMATED_SCALE = 3.0
_SCALE = {1: 1.0, 2: DECIMATED_SCALE}
_POLE_RTOL = 1e-9
_OP_UNITS = {"P": "W", "Q": "var", "U": "V rms", "count": "inverters"}
_MAX_ROUNDS = 6
_SPLIT = 4                  # pieces each refined interval is split into per round
_MAX_POINTS = 400_000


@dataclass(frozen=True)
class BandVerdict(Verdict):
    """Verdict of the band-limited criterion, with its evidence and assumptions.

    Attributes
    ----------
    stable : bool or None
        ``None`` when the data do not decide (see ``undecided_reasons``).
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
        of -1 at positive frequency (sign +1 from Im < 0 to Im > 0); an arc
        round an axis pole is listed at the pole with ``Re = -inf``.
    ends : tuple
        ``(lambda(f_min), lambda(f_max))`` of each locus.
    ambiguous : tuple
        ``(locus, f_a, f_b)`` [Hz]: bands where -1 lies within the loci's
        uncertainty (``locus`` is the one nearest -1), or where an axis pole
        cannot be passed; rescan there.
    closest_approach : float
        ``min |1 + lambda_i|`` over loci and band [-].
    closest_frequency : float
        Where it occurs [Hz].
    uncertainty : float
        The loci's uncertainty ``delta`` there [-] (the readings' spread).
    within_band : bool
        True when a locus ends outside the unit circle at a band edge where
        the data do not show it settling: the verdict holds within ``band``
        only (a crossing beyond it cannot be excluded).
    undecided_reasons : tuple of str
        Why the data do not decide (empty when decided).
    alone : tuple of AloneVerdict
    assumptions : tuple of str
        What the verdict takes for granted (open-loop poles, the contour).
    notes : tuple of str
    frequency : ndarray
        Points of the evaluation [Hz].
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
    uncertainty: float = 0.0
    within_band: bool = False
    undecided_reasons: tuple = ()


def _mm(A, B):
    """Products of stacks of m x m matrices: elementwise for m = 1, :func:`criteria.nyquist.mm2` for 2."""
    if A.shape[-1] == 1:
        return A * B
    if A.shape[-1] == 2:
        return mm2(A, B)
    return A @ B


def _eig2(L):
    tr = L[..., 0, 0] + L[..., 1, 1]
    det = L[..., 0, 0] * L[..., 1, 1] - L[..., 0, 1] * L[..., 1, 0]
    disc = np.sqrt(tr * tr / 4 - det)
    return np.stack([tr / 2 + disc, tr / 2 - disc], axis=-1)


def _eigs(L):
    """Eigenvalues (R, S, n) of return ratios (R, S, n, n), in no particular order."""
    n = L.shape[-1]
    if n == 1:
        return L[..., 0]
    if n == 2:
        return _eig2(L)
    return np.linalg.eigvals(L)


_COS2_STEP = np.cos(REFINE_STEP) ** 2


def _big_turn(za, zb):
    """True where the angle from ``za`` to ``zb`` exceeds :data:`REFINE_STEP` (< pi/2),
    without an arctangent: ``Re(zb conj(za)) < cos(step) |zb conj(za)|``; False where
    either is 0 or NaN (as ``np.angle`` of 0 or NaN is not above the step)."""
    ar, ai, br, bi = za.real, za.imag, zb.real, zb.imag
    dot = ar * br + ai * bi                       # Re(zb conj(za))
    cross = ar * bi - ai * br                     # Im(zb conj(za))
    return (dot < 0) | (dot * dot * (1 - _COS2_STEP) < _COS2_STEP * (cross * cross))


def _turns(ea, eb):
    """(R, W) True where ``1 + lambda`` of some locus turns by more than
    :data:`REFINE_STEP` between two points' eigenvalue sets (R, W, n), each
    eigenvalue paired with its nearest on the other side (both orders for two)."""
    if ea.shape[-1] == 1:
        return _big_turn(1 + ea[..., 0], 1 + eb[..., 0])
    if ea.shape[-1] == 2:
        s1 = _big_turn(1 + ea, 1 + eb).any(axis=-1)
        s2 = _big_turn(1 + ea, 1 + eb[..., ::-1]).any(axis=-1)
        d1 = np.abs(eb - ea).sum(axis=-1)
        d2 = np.abs(eb[..., ::-1] - ea).sum(axis=-1)
        return np.where(d1 <= d2, s1, s2)
    j = np.argmin(np.abs(ea[..., :, None] - eb[..., None, :]), axis=-1)
    return _big_turn(1 + ea, 1 + np.take_along_axis(eb, j, axis=-1)).any(axis=-1)


def _paired_distance(lam, er):
    """``|lambda_i - er_j|`` (R, S, n) with each stated locus paired with its nearest
    eigenvalue of the other reading (both orders for two loci)."""
    if lam.shape[-1] == 1:
        return np.abs(er - lam)
    if lam.shape[-1] == 2:
        d1, d2 = np.abs(er - lam), np.abs(er[..., ::-1] - lam)
        return np.where((d1.sum(axis=-1) <= d2.sum(axis=-1))[..., None], d1, d2)
    return np.abs(lam[..., :, None] - er[..., None, :]).min(axis=-1)


def _track_rows(lam):
    """Order two eigenvalue branches (R, S, 2) by continuity along the points."""
    p, c = lam[:, :-1], lam[:, 1:]
    swap = (np.abs(p[..., 0] - c[..., 1]) + np.abs(p[..., 1] - c[..., 0])
            < np.abs(p[..., 0] - c[..., 0]) + np.abs(p[..., 1] - c[..., 1]))
    parity = np.concatenate([np.zeros((lam.shape[0], 1), bool),
                             np.cumsum(swap, axis=1) % 2 == 1], axis=1)
    return np.where(parity[..., None], lam[..., ::-1], lam)


class BandLoop:
    """A population on a grid, evaluated on the points of a common band.

    Build once, judge many count vectors (:meth:`judge`): the responses (all
    three readings of every scan) are evaluated at construction; a count
    sweep costs the loop algebra and the refinement near -1.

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
    expand : bool, default False
        Always build the K m x K m return ratio.
    """

    def __init__(self, classes, grid, delay: str = "exact", feeders=None, frequency=None,
                 expand: bool = False):
        self.classes = tuple(classes)
        self.delay = delay
        ports = [class_port(c, delay, f"class {i}") for i, c in enumerate(self.classes)]
        gp = check_grid(grid, ports=True)
        allp = ports + [gp]
        self.frame = "dq" if any(p.frame == "dq" for p in allp) else "siso"
        f1s = {round(f1_of(p), 9) for p in allp if p.frame == "dq"}
        if len(f1s) > 1:
            raise PVHostingError(f"dq ports rotate at different frame frequencies f1: {sorted(f1s)} Hz")
        self.f1 = f1s.pop() if f1s else 50.0
        self.ports = [in_frame(p, self.frame, self.f1) for p in ports]
        self.grid_port = in_frame(gp, self.frame, self.f1)
        fd = [None] * len(ports) if feeders is None else list(feeders)
        if len(fd) != len(ports):
            raise PVHostingError(f"feeders must give one impedance per class ({len(ports)}), got {len(fd)}")
        self.feeder_ports = None if all(f is None or not (f.L or f.R) for f in fd) else [
            in_frame(GridPort(Grid(L=0.0) if f is None else f), self.frame, self.f1) for f in fd]
        scans = [p for p in self.ports + [self.grid_port] if band_of(p) is not None]
        if not scans and frequency is None:
            raise PVHostingError("the band-limited criterion needs at least one scan (a port with a "
                             "band) or a frequency grid [Hz]")
        if scans:
            lo, hi = max(p.band[0] for p in scans), min(p.band[1] for p in scans)
        else:
            lo, hi = float(np.min(frequency)), float(np.max(frequency))
        if lo >= hi:
            raise PVHostingError("the scans do not overlap: bands "
                             + ", ".join(f"{p.band[0]:.6g}..{p.band[1]:.6g} Hz" for p in scans)
                             + "; a verdict needs one common band")
        self.band = (float(lo), float(hi))
        poles = set()
        for p in self.ports + [self.grid_port] + (self.feeder_ports or []):
            poles |= set(axis_poles_of(p))
        self.axis_poles = tuple(sorted(p for p in poles if lo < p < hi))
        self.origin_pole = self.frame == "siso" and 0.0 in poles
        if frequency is None:
            f = np.unique(np.concatenate([p.frequency for p in scans]))
            f = f[(f >= lo) & (f <= hi)]
        else:
            f = check_frequency(frequency)
            if f.size < 2:
                raise PVHostingError(f"frequency must have at least 2 points [Hz], got {f.size}")
            if f[0] < lo * (1 - 1e-12) or f[-1] > hi * (1 + 1e-12):
                raise PVHostingError(f"frequency {f[0]:.6g}..{f[-1]:.6g} Hz is not covered by the scans' "
                                 f"common band {lo:.6g}..{hi:.6g} Hz")
        for fp in self.axis_poles:
            f = f[np.abs(f - fp) > _POLE_RTOL * fp]
        if f.size < 2:
            raise PVHostingError(f"the common band {lo:.6g}..{hi:.6g} Hz holds fewer than 2 samples")
        self.samples = f
        gap = self._gap(f)
        f = np.unique(np.concatenate([f, np.sqrt(f[:-1] * f[1:])[~gap]]))
        # what the data cannot say whatever the counts
        self.static_reasons = []
        for name, p in self._named_ports():
            r = readings(p)
            if is_data(p):
                n_in = int(np.count_nonzero((p.frequency >= lo) & (p.frequency <= hi)))
                if r[2] is None or n_in < MIN_SAMPLES:
                    self.static_reasons.append(
                        f"{name} has {n_in} sample(s) in the band {lo:.6g}..{hi:.6g} Hz: too few "
                        f"to measure its resolution (at least {MIN_SAMPLES}); rescan densely")
                for fp in suspected_axis_poles(p, axis_poles_of(p)):
                    self.static_reasons.append(
                        f"the data suggest a pole on the imaginary axis near {fp:.6g} Hz ({name}: "
                        "the response grows toward it from both sides); declare it with "
                        "axis_poles=(...) or rescan densely there")
        self.frequency = f
        self._expand = expand
        self._set_responses(f, self._evaluate(f, keep=True))
        self.cut = np.zeros(f.size - 1, dtype=bool)     # joins of a view (:meth:`windows`)
        self.intervals = np.arange(f.size - 1)
        self._alone = {}

    # -- evaluation ------------------------------------------------------------
    def _named_ports(self):
        out = [(f"class {i} ({type(c).__name__})", p)
               for i, (c, p) in enumerate(zip(self.classes, self.ports))]
        return out + [("the grid", self.grid_port)]

    def _gap(self, f):
        gap = np.zeros(f.size - 1, dtype=bool)
        for fp in self.axis_poles:
            gap |= (f[:-1] < fp) & (f[1:] > fp)
        return gap

    def _evaluate(self, f, which=(0, 1, 2), keep: bool = False):
        """Responses at ``f`` [Hz]: ``Y`` (R, K, S, m, m), ``Zg`` (R, S, m, m), ``Zf``
        (K, S, m, m) or None; one entry per reading in ``which`` (models evaluated
        once; :func:`criteria.resolution.readings_at`, which keeps a scan's readings
        on the loop's own grid when ``keep``)."""
        f = np.asarray(f, dtype=float)
        m = 1 if self.frame == "siso" else 2
        shape = (f.size, m, m)
        if which == (0,) and not keep and self.feeder_ports is None:
            # the refinement's points, inside the band: the stated readings directly
            Y = np.stack([stated_at(p, f).reshape(shape) for p in self.ports])[None]
            return Y, stated_at(self.grid_port, f).reshape(shape)[None], None

        def ev(p):
            return [np.asarray(v).reshape(shape) for v in readings_at(p, f, which, keep)]

        per = [ev(p) for p in self.ports]
        Y = np.stack([np.stack([v[k] for v in per]) for k in range(len(which))])
        Zg = np.stack(ev(self.grid_port))
        Zf = None if self.feeder_ports is None else np.stack(
            [np.asarray(p.response(1j * TWO_PI * f)).reshape(shape) for p in self.feeder_ports])
        return Y, Zg, Zf

    def _set_responses(self, f, resp):
        Y, Zg, Zf = resp
        self._Yr, self._Zgr = Y, Zg
        self.Y, self.Zg, self.Zf = Y[0], Zg[0], Zf
        if self.Zf is None and self._expand and len(self.ports) > 1:
            self.Zf = np.zeros_like(self.Y)
        self.gap = self._gap(f)
        # the bus loop without feeders is sum_k N_k (Z_g Y_k): its per-class products
        # once per reading, so that a count vector costs a weighted sum
        self._P = None if self.Zf is not None else np.stack(
            [_mm(Zg[r][None], Y[r]) for r in range(Y.shape[0])])          # (3, K, S, m, m)
        self._d = self._spread(Y, Zg, self._P)                           # (K, S)

    @property
    def products(self):
        """``Z_g,r Y_k,r`` per reading, class and point, (3, K, S, m, m); None with
        feeders (the loop is then not a weighted sum of per-class products)."""
        return self._P

    @property
    def spread(self) -> np.ndarray:
        """Per class and point, the readings' largest spread of ``Z_g Y_k`` (K, S) [-]."""
        return self._d

    def windows(self, ranges) -> "BandLoop":
        """The same loop on some of its points: ``ranges`` of ``(first, last)`` point
        indices (inclusive, increasing), joined into one view sharing the
        responses, so that :meth:`judge` there costs what those points cost.

        A join between two ranges is a cut, not a chord: never refined, no
        crossing, no uncertainty carried across. Refinement is per interval,
        so a view's refined points, loci and crossings are the whole loop's on
        its intervals; at a range's two ends a point misses its outer
        neighbour's uncertainty (the dilation), so a view never finds a chord
        unresolved that the whole loop finds resolved.
        """
        if self.axis_poles or self.origin_pole:
            raise PVHostingError("windows of a loop with poles on the axis are not defined")
        merged = []
        for a, b in ranges:
            if merged and a <= merged[-1][1] + 1:
                merged[-1][1] = max(merged[-1][1], int(b))
            else:
                merged.append([int(a), int(b)])
        idx = np.concatenate([np.arange(a, b + 1) for a, b in merged])
        v = copy.copy(self)
        v.frequency = self.frequency[idx]
        v._Yr, v._Zgr = self._Yr[:, :, idx], self._Zgr[:, idx]
        v.Y, v.Zg = v._Yr[0], v._Zgr[0]
        v.Zf = None if self.Zf is None else self.Zf[:, idx]
        v.cut = idx[1:] != idx[:-1] + 1
        v.gap = np.zeros(idx.size - 1, dtype=bool)
        v._P = None if self._P is None else self._P[:, :, idx]
        v._d = self._d[:, idx]
        v.intervals = idx[:-1][~v.cut]          # the loop's intervals the view holds
        return v

    def _base_ratio(self, r: int, counts):
        """Return ratio of reading ``r`` on the loop's own points for rows of counts."""
        if self._P is not None:
            return weighted(counts, self._P[r])
        return self._ratio(self._Yr[r], self._Zgr[r], self.Zf, counts)

    def alone(self, c):
        key = id(c)
        if key not in self._alone:
            self._alone[key] = port_alone_verdict(c, self.delay)
        return self._alone[key]

    # -- loop algebra ------------------------------------------------------------
    @staticmethod
    def _ratio(Y, Zg, Zf, counts):
        if Zf is None:
            K, S, m, _ = Y.shape
            NY = weighted(counts, Y)
            if m == 1:
                return Zg[None] * NY
            return mm2(Zg[None], NY)
        K, S, m, _ = Y.shape
        R = counts.shape[0]
        out = np.zeros((R, S, K * m, K * m), dtype=complex)
        for k in range(K):
            for j in range(K):
                M = Zg * counts[:, j, None, None, None] + (
                    Zf[k] * counts[:, k, None, None, None] if j == k else 0.0)
                out[:, :, k * m:(k + 1) * m, j * m:(j + 1) * m] = Y[k][None] @ M
        return out

    def return_ratio(self, counts) -> np.ndarray:
        """Return ratio for rows of counts: ``(R, S, m, m)`` without feeders (the
        bus loop ``Z_g sum N_k Y_k``), ``(R, S, K m, K m)`` with them."""
        counts = np.atleast_2d(np.asarray(counts, dtype=float))
        return self._ratio(self.Y, self.Zg, self.Zf, counts)

    def loci(self, counts) -> np.ndarray:
        """Characteristic loci ``(R, S, n)``, continuous in frequency."""
        return self._track(_eigs(self.return_ratio(counts)))

    def _uncertainty(self, ref, counts, lam, gap):
        """``delta`` (R, S, n): how far each locus moves between readings, dilated by
        one point on each side (never across an axis-pole gap). One port without
        feeders: ``sum_k N_k max_r |Z_g,r Y_k,r - Z_g,0 Y_k,0|`` (the locus is linear in
        the counts); otherwise each reading's eigenvalues paired with the stated ones."""
        own = ref["own"]
        if ref["readings"] is None:
            delta = (counts @ ref["d"])[..., None]
        else:
            delta = np.zeros(lam.shape)
            for r, er in zip((1, 2), ref["readings"]):
                with np.errstate(invalid="ignore"):
                    dr = _paired_distance(lam, er) / _SCALE[r]
                delta = np.maximum(delta, np.where(np.isnan(dr), np.inf, dr))
        nb = ref.get("neighbours")
        delta = self._own_spread(delta, own, nb)
        left, right = delta[:, :-1], delta[:, 1:]             # each point's neighbours
        if gap.any():
            g = gap[None, :, None]
            left, right = np.where(g, 0.0, left), np.where(g, 0.0, right)
        out = delta.copy()
        np.maximum(out[:, 1:], left, out=out[:, 1:])
        np.maximum(out[:, :-1], right, out=out[:, :-1])
        return self._own_spread(out, own, nb)

    def _zf_like(self, resp):
        """Feeder responses of an evaluation, zeros when the loop is only expanded."""
        Y, _, Zf = resp
        if Zf is None and self.Zf is not None:
            return np.zeros_like(Y[0])
        return Zf

    @staticmethod
    def _spread(Y, Zg, products=None):
        """Per class and point, the largest ``|Z_g,r Y_k,r - Z_g,0 Y_k,0|`` over readings
        (Frobenius; the decimated reading's divided by :data:`DECIMATED_SCALE`);
        ``products`` the ``Z_g,r Y_k,r`` when already formed."""
        K, S = Y.shape[1], Y.shape[2]
        P = products if products is not None else [_mm(Zg[r][None], Y[r]) for r in range(3)]
        out = np.zeros((K, S))
        with np.errstate(invalid="ignore"):
            for r in (1, 2):
                dz = (P[r] - P[0]).reshape(K, S, -1)
                dn = np.sqrt((dz.real * dz.real + dz.imag * dz.imag).sum(axis=-1)) / _SCALE[r]
                out = np.maximum(out, np.where(np.isnan(dn), np.inf, dn))
        return out

    def _refined(self, counts, ratio: bool = False) -> dict:
        """The loop's points plus the points that split every interval where
        ``1 + lambda`` turns by more than :data:`REFINE_STEP` (in :data:`_SPLIT`
        pieces, recursively, up to ``_MAX_ROUNDS``), with all readings evaluated there.

        Each row refines for itself: a point belongs to the rows that asked for it
        (``own``, (R, S)), and a sub-interval is judged again only for them, so a
        row's points are those it would have alone, whatever else is judged with it.

        Returns a dict: ``frequency`` (S,) [Hz], ``own`` (R, S), ``eig`` (R, S, n) the
        stated reading's eigenvalues, ``readings`` the other two readings'
        eigenvalues (each (R, S, n); None for one port without feeders, whose
        uncertainty is ``counts @ d``), ``d`` (K, S) the per-class spread, and with
        ``ratio`` the stated return ratio ``L`` (R, S, n, n).
        """
        f, Zf, d = self.frequency, self.Zf, self._d
        R = counts.shape[0]
        e = _eigs(self._base_ratio(0, counts))
        if e.shape[-1] == 1:                                 # one locus: neighbours of 1 + lambda
            u = 1 + e[..., 0]
            flag = _big_turn(u[:, :-1], u[:, 1:])
        else:
            flag = _turns(e[:, :-1], e[:, 1:])
        flag &= ~(self.gap | self.cut)[None]
        idx = np.flatnonzero(flag.any(axis=0))
        fa, fb, ea, eb = f[idx], f[idx + 1], e[:, idx], e[:, idx + 1]
        who = flag[:, idx]                                            # (R, W) rows asking
        new = []
        total = 0
        K = _SPLIT
        for _ in range(_MAX_ROUNDS):
            ok = fb - fa > 1e-12 * fb
            fa, fb, ea, eb, who = fa[ok], fb[ok], ea[:, ok], eb[:, ok], who[:, ok]
            W = fa.size
            if not W or total + (K - 1) * W > _MAX_POINTS:
                break
            # K - 1 points splitting each interval geometrically into K pieces
            m = (fa[:, None] * (fb / fa)[:, None] ** (np.arange(1, K) / K)[None, :]).ravel()
            resp = self._evaluate(m, which=(0,))            # the other readings at the end
            em = _eigs(self._ratio(resp[0][0], resp[1][0], self._zf_like(resp), counts))
            new.append((m, resp, np.repeat(who, K - 1, axis=1), em))
            total += m.size
            em = em.reshape(R, W, K - 1, -1)
            ends_a = np.concatenate([ea[:, :, None], em], axis=2)          # (R, W, K, n)
            ends_b = np.concatenate([em, eb[:, :, None]], axis=2)
            fm = m.reshape(W, K - 1)
            fa_k = np.concatenate([fa[:, None], fm], axis=1)                 # (W, K)
            fb_k = np.concatenate([fm, fb[:, None]], axis=1)
            flag = _turns(ends_a, ends_b) & who[:, :, None]
            keep = flag.any(axis=0)                                          # (W, K)
            fa, fb = fa_k[keep], fb_k[keep]
            ea, eb = ends_a[:, keep], ends_b[:, keep]
            who = flag[:, keep]
        one_locus = Zf is None and e.shape[-1] == 1
        er = None if one_locus else [_eigs(self._base_ratio(r, counts)) for r in (1, 2)]
        L = self._base_ratio(0, counts) if ratio else None
        out = dict(frequency=f, own=np.ones((R, f.size), dtype=bool), eig=e, readings=er, d=d,
                   ratio=L)
        if not new:
            return out
        fm = np.concatenate([m for m, _, _, _ in new])
        rest = self._evaluate(fm, which=(1, 2))
        Y0 = np.concatenate([r[0][0] for _, r, _, _ in new], axis=1)
        Zg0 = np.concatenate([r[1][0] for _, r, _, _ in new], axis=0)
        Ym = np.concatenate([Y0[None], rest[0]])
        Zgm = np.concatenate([Zg0[None], rest[1]])
        Zfm = self._zf_like(rest)
        order = np.argsort(np.concatenate([f, fm]), kind="stable")

        def merged(base, more, axis=1):
            return np.concatenate([base, more], axis=axis).take(order, axis=axis)

        out["frequency"] = np.concatenate([f, fm])[order]
        out["own"] = merged(out["own"], np.concatenate([w for _, _, w, _ in new], axis=1))
        out["eig"] = merged(e, np.concatenate([x for _, _, _, x in new], axis=1))
        out["d"] = merged(d, self._spread(Ym, Zgm))
        if er is not None:
            out["readings"] = [merged(er[k], _eigs(self._ratio(rest[0][k], rest[1][k], Zfm, counts)))
                               for k in (0, 1)]
        if ratio:
            out["ratio"] = merged(L, self._ratio(Y0, Zg0, Zfm, counts))
        return out

    def _own_loci(self, e, f, own, nb=None):
        """Tracked loci (R, S, n) from eigenvalues ``e``; at a point another row asked
        for, a row's locus is its own chord there (linear in log f), so its polyline,
        crossings and distances are those of its own points."""
        if own.all():
            return self._track(e)
        if e.shape[2] == 1:                      # one locus: no tracking, chords only
            cols, left, right = _own_neighbours(own) if nb is None else nb
            x = np.log(f)
            rows = np.arange(own.shape[0])[:, None]
            xl, xr = x[left], x[right]
            t = np.where(xr > xl, (x[cols][None, :] - xl) / np.where(xr > xl, xr - xl, 1.0), 0.0)
            chord = e[rows, left, 0] + t * (e[rows, right, 0] - e[rows, left, 0])
            out = e.copy()
            out[:, cols, 0] = np.where(own[:, cols], e[:, cols, 0], chord)
            return out
        x = np.log(f)
        out = np.empty_like(e)
        for r in range(e.shape[0]):
            idx = np.flatnonzero(own[r])
            lr = self._track(e[r:r + 1, idx])[0]
            for k in range(e.shape[2]):
                out[r, :, k] = np.interp(x, x[idx], lr[:, k].real) + \
                    1j * np.interp(x, x[idx], lr[:, k].imag)
        return out

    @staticmethod
    def _track(e):
        if e.shape[-1] == 1:
            return e
        if e.shape[-1] == 2:
            return _track_rows(e)
        return np.stack([track(row) for row in e])

    @staticmethod
    def _own_spread(delta, own, nb=None):
        """At a point another row asked for, a row's uncertainty is the larger of its
        own neighbours' (that of the chord it lies on; ``nb`` those neighbours when
        known, :func:`_own_neighbours`)."""
        if own.all():
            return delta
        cols, left, right = _own_neighbours(own) if nb is None else nb
        rows = np.arange(own.shape[0])[:, None]
        spread = np.maximum(delta[rows, left], delta[rows, right])
        mine = own[:, cols]
        out = delta.copy()
        out[:, cols] = np.where(mine[..., None] if delta.ndim == 3 else mine, delta[:, cols], spread)
        return out

    # -- the verdict ---------------------------------------------------------------
    def judge(self, counts, ratio: bool = False, edges: bool = True):
        """Crossings, uncertainty and decision for rows of counts (with the return
        ratio at the points when ``ratio``; without the band-edge check when not
        ``edges``, for a window inside the band).

        Returns
        -------
        dict of arrays
            ``N`` (R,) clockwise encirclements (mirrored), ``ambiguous`` (R,) bool
            (the data do not decide), ``P`` (R,), ``stable`` (R,) bool (False where
            undecided), ``within_band`` (R,) bool, ``loci`` (R, S, n),
            ``frequency`` (S,) [Hz] the refined points, ``sigma`` (R, S) the
            smallest ``|1 + lambda_i|``, ``delta`` (R, S, n) each locus's
            uncertainty, ``slack`` (R, S) the least distance from -1 of a chord
            at the point less its uncertainty,
            ``unresolved`` (R, S) bool (``slack <= 0``), ``return_ratio`` (R, S, n, n)
            (None unless ``ratio``),
            ``cross_sign`` and ``cross_re`` (R, S-1, n), ``arcs`` (list of
            ``(row, locus, f_p, count)``), ``arc_bad`` (list of ``(row, f_p, why)``).
        """
        counts = np.atleast_2d(np.asarray(counts, dtype=float))
        ref = self._refined(counts, ratio)
        f, own = ref["frequency"], ref["own"]
        gap = self._gap(f)
        sep = gap.copy()                                  # no chord: a pole's gap or a cut
        if self.cut.any():
            sep[np.searchsorted(f, self.frequency[:-1][self.cut])] = True
        if not own.all():
            ref["neighbours"] = _own_neighbours(own)
        lam = self._own_loci(ref["eig"], f, own, ref.get("neighbours"))
        R = counts.shape[0]
        dist = np.abs(1 + lam)                                           # (R, S, n)
        delta = self._uncertainty(ref, counts, lam, sep)
        # -1 within a locus's uncertainty anywhere on its chords (the refined polyline)
        d_int = np.maximum(delta[:, :-1], delta[:, 1:])
        seg = _chord_distance(lam, dist, d_int)                           # (R, S-1, n)
        reach = pole_reach(lam, gap)
        skip = sep[None, :] | (reach[:, :-1] & reach[:, 1:])
        slack_int = np.where(skip, np.inf, (seg - d_int).min(axis=-1))   # (R, S-1)
        slack = np.minimum(np.concatenate([slack_int, np.full((R, 1), np.inf)], axis=1),
                           np.concatenate([np.full((R, 1), np.inf), slack_int], axis=1))
        unresolved = slack <= 0
        sigma = dist.min(axis=-1)

        a, b = lam[:, :-1], lam[:, 1:]
        up_a, up_b = a.imag >= 0, b.imag >= 0
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(up_a != up_b, a.imag / (a.imag - b.imag), 0.0)
        re = a.real + t * (b.real - a.real)
        sign = np.where((up_a != up_b) & (re < -1) & ~sep[None, :, None], np.where(up_b, 1, -1), 0)
        arcs, arc_bad = [], []
        arc_total = np.zeros(counts.shape[0], dtype=int)
        base = np.searchsorted(f, self.frequency)            # the loop's own points in f
        for g in np.flatnonzero(gap):
            fp = next(p for p in self.axis_poles if f[g] < p < f[g + 1])
            b = int(np.searchsorted(self.frequency, f[g]))
            # the pole order from the loop's own points, never from a refinement that
            # other rows asked for (a row's verdict does not depend on its batch)
            gm = int(base[b - 1]) if b >= 1 else -1
            gp = int(base[b + 2]) if b + 2 < base.size else -1
            pole_arc(lam, f, g, gm, gp, fp, arcs, arc_bad, arc_total, sign)
        N = 2 * sign.sum(axis=(1, 2)) + 2 * arc_total
        if self.origin_pole:
            origin = np.zeros(counts.shape[0], dtype=int)
            origin_arc(lam, f, arcs, arc_bad, origin)
            N = N + origin
        within = self.within_band(lam, f) if edges else np.zeros(R, dtype=bool)
        bad_rows = np.zeros(counts.shape[0], dtype=bool)
        for r, _, _ in arc_bad:
            bad_rows[r] = True
        ambiguous = unresolved.any(axis=1) | bad_rows | bool(self.static_reasons)
        P, reading = self.reading(counts, N)
        stable = reading & ~ambiguous
        return dict(N=N, P=P, ambiguous=ambiguous, stable=stable, stable_reading=reading,
                    within_band=within, loci=lam,
                    frequency=f, sigma=sigma, delta=delta, slack=slack, unresolved=unresolved,
                    return_ratio=ref["ratio"],
                    cross_sign=sign, cross_re=re, arcs=arcs, arc_bad=arc_bad)

    def reading(self, counts, N):
        """``(P, stable)`` of rows of counts with ``N`` encirclements: the open-loop
        RHP poles of the classes present and the grid, and the ``Z = N + P`` rule
        with the classes' alone verdicts (the data's resolution not considered)."""
        present = np.asarray(counts) > 0
        P = np.array([sum(self.alone(c).rhp_zeros for c, on in zip(self.classes, row) if on)
                      for row in present], dtype=int).reshape(len(N)) + self._grid_P()
        alone_ok = [self.alone(c).stable for c in self.classes]
        return P, stability_rule(N + P, alone_ok, counts, np.zeros(len(N)), True)

    def within_band(self, lam, f):
        """:func:`criteria.contour.within_band` of loci ``lam`` on this loop's points ``f``."""
        return within_band(lam, f, self.origin_pole)

    def _grid_P(self):
        P = self.grid_port.open_loop_rhp_poles
        return 0 if P is None else int(P)

    # -- words -------------------------------------------------------------------
    def reasons(self, r: dict, row: int) -> list:
        """Why row ``row`` of a :meth:`judge` result is undecided (empty if decided)."""
        out = list(self.static_reasons)
        f = r["frequency"]
        bad = r["unresolved"][row]
        if bad.any() and not self.static_reasons:
            lo, hi = _runs(f, bad)[0]
            i = int(np.argmin(np.where(bad, r["slack"][row], np.inf)))
            k = int(np.argmin(np.abs(1 + r["loci"][row, i]) - r["delta"][row, i]))
            with np.errstate(invalid="ignore"):
                seg = r["slack"][row, i] + r["delta"][row, i, k]
            seg = seg if np.isfinite(seg) else 0.0
            nb = len(_runs(f, bad))
            out.append(f"-1 lies within the data's uncertainty between {lo:.6g} and {hi:.6g} Hz"
                       + (f" (and {nb - 1} more band(s))" if nb > 1 else "")
                       + f": the loci pass {max(seg, 0.0):.3g} from -1 against a spread "
                       f"of {r['delta'][row, i, k]:.3g} between readings of the scans at "
                       f"{f[i]:.6g} Hz; rescan densely there")
        out += [f"axis pole at {fp:.6g} Hz: {why}" for rr, fp, why in r["arc_bad"] if rr == row]
        return out

    def assumptions(self, counts_row):
        out = []
        for i, (c, n) in enumerate(zip(self.classes, counts_row)):
            if n > 0 and not isinstance(c, (Inverter, InverterPort)):
                P = c.open_loop_rhp_poles
                out.append(f"class {i} ({type(c).__name__}) " + (
                    "is taken as stable on its own: open_loop_rhp_poles not given, P = 0 assumed"
                    if P is None else f"has P = {P} open-loop RHP poles, as given"))
        for i, (c, n) in enumerate(zip(self.classes, counts_row)):
            op = operating_point_of(c)
            if n > 0 and op:
                at = ", ".join(f"{k} = {v:g} {_OP_UNITS.get(k, '')}".rstrip() for k, v in op.items())
                out.append(f"class {i} was scanned at one operating point ({at}): every one of "
                           f"its {n:g} units is assumed at that point")
        if self.grid_port.open_loop_rhp_poles is None:
            out.append("the grid scan is taken as having no RHP poles (P = 0 assumed)")
        lo, hi = self.band
        out.append(f"contour not closed by the data: only {lo:.6g}..{hi:.6g} Hz (and its mirror) is "
                   "counted; outside it no locus is assumed to cross the real axis left of -1")
        return out

    def assumes_P0(self, counts_row) -> bool:
        """True when a scanned class present or the grid has an unknown RHP pole count."""
        for c, n in zip(self.classes, counts_row):
            if n > 0 and not isinstance(c, (Inverter, InverterPort)) and \
                    c.open_loop_rhp_poles is None:
                return True
        return self.grid_port.open_loop_rhp_poles is None


_RECENT = {}                # key -> (what the loop was built from, the loop)
_RECENT_MAX = 4


def shared_loop(classes, grid, delay: str = "exact", feeders=None, frequency=None,
                expand: bool = False) -> BandLoop:
    """A :class:`BandLoop`, the same one for the same objects as one of the last few
    built: :func:`criteria.is_stable`, :func:`criteria.critical_counts`,
    :func:`criteria.stability_map` and :func:`criteria.margins` asked again of the
    same scans reuse its responses (ports are immutable; a hit is checked by
    identity, and the entry holds its objects so that their ids stay theirs)."""
    classes = tuple(classes)
    fd = None if feeders is None else tuple(feeders)
    fk = None if frequency is None else np.asarray(frequency, dtype=float).tobytes()
    key = (tuple(map(id, classes)), id(grid), delay, None if fd is None else tuple(map(id, fd)),
           fk, expand)
    hit = _RECENT.get(key)
    if hit is not None:
        objs, loop = hit
        if all(a is b for a, b in zip(objs, classes + (grid,) + (fd or ()))):
            return loop
    loop = BandLoop(classes, grid, delay, None if fd is None else list(fd), frequency, expand)
    if len(_RECENT) >= _RECENT_MAX:
        _RECENT.pop(next(iter(_RECENT)))
    _RECENT[key] = (classes + (grid,) + (fd or ()), loop)
    return loop


def _chord_distance(lam, dist, d_int):
    """Distance (R, S-1, n) from -1 of each chord of the loci ``lam`` (R, S, n), given
    ``dist = |1 + lam|``. Exact wherever it can come within ``d_int + |chord|`` of
    the chord's uncertainty ``d_int``; elsewhere the lower bound ``min(|1 + a|,
    |1 + b|) - |b - a| / 2`` (every point of a chord lies within half its length of
    an end), which already exceeds the uncertainty there."""
    u = 1 + lam[:, :-1]
    w = lam[:, 1:] - lam[:, :-1]
    absw = np.abs(w)
    with np.errstate(invalid="ignore"):
        out = np.minimum(dist[:, :-1], dist[:, 1:]) - 0.5 * absw
        near = ~(out > d_int + absw)                                     # NaN: exact too
    if near.any():
        un, wn = u[near], w[near]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.clip(-np.real(np.conj(un) * wn) / absw[near] ** 2, 0.0, 1.0)
        out[near] = np.abs(un + np.nan_to_num(t) * wn)
    return out


def _own_neighbours(own):
    """For the points not every row owns (``cols``), each row's nearest own point on
    the left and on the right, (R, C) indices. Points every row owns bracket them,
    so the search runs over those columns and their brackets only."""
    every = own.all(axis=0)
    cols = np.flatnonzero(~every)
    S = own.shape[1]
    ar = np.arange(S)
    lb = np.maximum.accumulate(np.where(every, ar, 0))
    rb = np.minimum.accumulate(np.where(every, ar, S - 1)[::-1])[::-1]
    U = np.unique(np.concatenate([cols, lb[cols], rb[cols]]))
    sub = own[:, U]
    au = np.arange(U.size)
    left = np.maximum.accumulate(np.where(sub, au, 0), axis=1)
    right = np.minimum.accumulate(np.where(sub, au, U.size - 1)[:, ::-1], axis=1)[:, ::-1]
    at = np.searchsorted(U, cols)
    return cols, U[left[:, at]], U[right[:, at]]


def _runs(f, mask):
    """Contiguous runs of ``mask`` as ``(f_first, f_last)`` [Hz]."""
    return [(float(f[max(a - 1, 0)]), float(f[min(b + 1, f.size - 1)])) for a, b in mask_runs(mask)]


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
    loop = shared_loop([c for c, _ in merged], grid, delay, fd, frequency, expand=generalized)
    counts = np.array([[n for _, n in merged]])
    r = loop.judge(counts)
    lam = r["loci"][0]
    f = r["frequency"]
    crossings = []
    for i, k in zip(*np.nonzero(r["cross_sign"][0])):
        a, b = lam[i, k], lam[i + 1, k]
        t = a.imag / (a.imag - b.imag) if a.imag != b.imag else 0.0
        fc = f[i] * (f[i + 1] / f[i]) ** min(max(t, 0.0), 1.0)     # log-frequency interpolation
        crossings.append((int(k), float(fc), float(r["cross_re"][0, i, k]), int(r["cross_sign"][0, i, k])))
    crossings += [(int(k), float(fp), float("-inf"), int(c)) for _, k, fp, c in r["arcs"]]
    reasons = loop.reasons(r, 0) if r["ambiguous"][0] else []
    amb = []
    dist = np.abs(1 + lam)
    for lo_, hi_ in _runs(f, r["unresolved"][0]):
        sel = (f >= lo_) & (f <= hi_)
        kk = int(np.argmin(dist[sel].min(axis=0)))
        amb.append((kk, lo_, hi_))
    amb += [(0, float(fp), float(fp)) for _, fp, _ in r["arc_bad"]]
    ends = tuple((complex(lam[0, k]), complex(lam[-1, k])) for k in range(lam.shape[1]))
    sig = r["sigma"][0]
    i = int(np.argmin(sig))
    k_near = int(np.argmin(dist[i]))
    alone = tuple(loop.alone(c) for c, _ in merged)
    notes = alone_notes([(c, n) for c, n in merged if isinstance(c, Inverter)],
                        [a for (c, _), a in zip(merged, alone) if isinstance(c, Inverter)], delay)
    lo, hi = loop.band
    within = bool(r["within_band"][0])
    if within:
        notes.append(f"a locus ends outside the unit circle at a band edge where the data do not "
                     f"show it settling: a crossing left of -1 beyond {lo:.6g}..{hi:.6g} Hz cannot "
                     "be excluded, so the verdict holds within the band only")
    if reasons:
        notes += ["undecided: " + x for x in reasons]
    decided = not bool(r["ambiguous"][0])
    N, P = int(r["N"][0]), int(r["P"][0])
    return BandVerdict(stable=bool(r["stable"][0]) if decided else None, decided=decided,
                       encirclements=N if decided else None, open_loop_rhp_poles=P,
                       closed_loop_rhp_poles=N + P if decided else None, band=(lo, hi),
                       frame=loop.frame, crossings=tuple(crossings), ends=ends, ambiguous=tuple(amb),
                       closest_approach=float(sig[i]), closest_frequency=float(f[i]),
                       alone=alone, assumptions=tuple(loop.assumptions(counts[0])),
                       notes=tuple(notes), population=merged, delay=delay, frequency=f,
                       eigenloci=lam, uncertainty=float(r["delta"][0, i, k_near]), within_band=within,
                       undecided_reasons=tuple(reasons))
