"""Time-domain validation (Section V): simulate populations one inverter inside
and outside each boundary with an integrator independent of the sampled
verdict (:mod:`impedance.circuit_sim`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from criteria import is_stable
from impedance.timedomain.circuit import circuit_run
from impedance.timedomain.sampled import growth_rate

__all__ = ["ValidationRow", "boundary_neighbours", "validation_study", "MAP_TOLERANCE"]

#: Largest accepted ``|rate_map - rate_predicted|``: relative part and absolute
#: part [1/s]. Two exact discretizations of one circuit agree to round-off
#: (about 1e-10 1/s here); a 3 % error in kd moves the rate by 1e-1 .. 1 1/s.
MAP_TOLERANCE = (1e-7, 1e-6)


@dataclass(frozen=True)
class ValidationRow:
    """One simulated population next to a boundary.

    Attributes
    ----------
    label : str
        The problem.
    bound : str
        ``"lower"`` or ``"upper"``.
    count : int
        Count of the added class simulated.
    boundary : float
        The sampled-data boundary it is next to.
    offset : str
        ``"±1"`` (one inverter from the boundary) or ``"±8%"``.
    sampled_stable, nyquist_stable : bool
        Predictions: exact sampled-data eigenvalues, Nyquist with the
        continuous exact delay.
    rate_predicted : float
        ``ln |z| / Ts`` of the sampled verdict's dominant eigenvalue [1/s].
    rate_simulated : float
        Fitted to the envelope of the independent circuit simulation [1/s].
    rate_map : float
        ``ln rho / Ts`` of the independent simulation's own one-period map [1/s].
    frequency : float
        Frequency of the sampled verdict's dominant mode [Hz].
    frequency_map : float
        Frequency of the dominant eigenvalue of the independent map [Hz].
    duration : float
        Simulated time [s].
    """
    label: str
    bound: str
    count: int
    boundary: float
    offset: str
    sampled_stable: bool
    nyquist_stable: bool
    rate_predicted: float
    rate_simulated: float
    rate_map: float
    frequency: float
    frequency_map: float
    duration: float

    @property
    def rate_error(self) -> float:
        """``|simulated - predicted| / |predicted|`` [-]."""
        return abs(self.rate_simulated - self.rate_predicted) / abs(self.rate_predicted)

    @property
    def map_difference(self) -> float:
        """``|rate_map - rate_predicted|`` [1/s]."""
        return abs(self.rate_map - self.rate_predicted)

    @property
    def map_agrees(self) -> bool:
        """The independent map's rate equals the verdict's within :data:`MAP_TOLERANCE`."""
        rel, ab = MAP_TOLERANCE
        return bool(self.map_difference <= rel * abs(self.rate_predicted) + ab)

    @property
    def simulated_stable(self) -> bool:
        """Sign of the fitted rate."""
        return bool(self.rate_simulated < 0)


def boundary_neighbours(boundaries, n_max=2000, spread=0.08):
    """Integer counts just inside and just outside each boundary, and, for the
    upper boundary (where one inverter changes the growth rate by only about
    1e-3 1/s), also ``spread`` (relative) inside and outside it.

    Returns a list of ``(bound_name, boundary, count, offset)`` with offset
    ``"±1"`` or ``"±8%"``."""
    out = []
    for j, c in enumerate(boundaries.counts[:2]):
        name = ("lower", "upper")[j]
        lo, hi = math.floor(c), math.ceil(c) if math.ceil(c) != c else c + 1
        pairs = [(lo, hi, "±1")]
        if name == "upper":
            pairs.append((round(c * (1 - spread)), round(c * (1 + spread)), f"±{spread:.0%}"))
        for a, b, tag in pairs:
            for n in (a, b):
                if 1 <= n <= n_max:
                    out.append((name, c, int(n), tag))
    return out


def _stable_by_boundaries(b, n: float):
    """The verdict at ``n`` added read from Boundaries ``b`` (stability alternates at each
    boundary from ``b.stable_at_start``), or None where ``b`` does not decide it (a note,
    undecided counts, ``n`` within 1e-6 of a boundary or outside the search)."""
    top = min(b.n_max, b.unstable_above, b.feasible_up_to)
    if b.note or b.undecided or not 0 < n <= top or any(abs(n - c) <= 1e-6 for c in b.counts):
        return None
    return bool(b.stable_at_start) != (sum(c < n for c in b.counts) % 2 == 1)


def validation_study(problems, sampled_boundaries, grid, Ts, duration=2.0, progress=None,
                     keep=(), nyquist_boundaries=None):
    """Simulate each problem one inverter inside and outside each sampled boundary.

    The simulation is :func:`impedance.circuit_sim.circuit_run` (circuit ODEs
    integrated between samples, the controller as difference equations),
    which shares no code with the sampled verdict it is compared with.

    Parameters
    ----------
    problems : list of studies.problems.Problem
    sampled_boundaries : list of criteria.Boundaries
        ``method="sampled"`` boundaries of the same problems.
    grid : Grid
    Ts : float
        Sampling period [s].
    duration : float
        Simulated time per run [s].
    keep : collection of int
        Indices of problems whose runs are returned too.
    nyquist_boundaries : list of criteria.Boundaries, optional
        ``method="nyquist"``, exact-delay boundaries of the same problems on ``grid``:
        the Nyquist verdicts are read from them instead of judged again (a count
        they do not decide is judged).

    Returns
    -------
    rows : list of ValidationRow
    runs : dict
        ``(problem index, count) -> circuit_run result`` for ``keep``.
    """
    rows, runs = [], {}
    for i, (p, b) in enumerate(zip(problems, sampled_boundaries)):
        if not b.counts:
            continue
        if progress:
            progress(f"simulating {p.label}")
        for name, c, n, offset in boundary_neighbours(b):
            pop = list(p.base) + [(p.added, float(n))]
            run = circuit_run(pop, grid, Ts, duration)
            ny = None if nyquist_boundaries is None else \
                _stable_by_boundaries(nyquist_boundaries[i], float(n))
            if ny is None:
                ny = is_stable(pop, grid).stable
            sv = is_stable(pop, grid, method="sampled", Ts=Ts)
            rows.append(ValidationRow(
                label=p.label, bound=name, count=n, boundary=c, offset=offset,
                sampled_stable=sv.stable, nyquist_stable=ny,
                rate_predicted=float(sv.rate), rate_simulated=growth_rate(run["time"], run["i2"]),
                rate_map=float(run["rate_map"]), frequency=float(sv.frequency),
                frequency_map=float(run["frequency_map"]), duration=duration))
            if i in keep:
                runs[(i, n)] = run
    return rows, runs
