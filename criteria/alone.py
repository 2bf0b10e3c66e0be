"""One inverter (or one port) alone on a stiff bus: its open-loop RHP poles.

The differential modes of a class see a stiff bus, so a class unstable alone
makes the plant unstable whenever its count exceeds one (eq. 11's delay
limit); every criterion counts the open-loop RHP poles ``P`` from here.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace

import numpy as np

from impedance import Inverter
from impedance.delay import check_delay_model
from impedance.errors import PVHostingError
from impedance.norton_model import characteristic
from impedance.ports import DQPort, InverterPort
from impedance.statespace import inverter_statespace

from .loci import class_features, merge_population
from .results import AloneInstability
from .winding import base_omega, phase_change

__all__ = ["AloneVerdict", "alone_verdict", "port_alone_verdict", "alone_notes", "settled_top",
           "rightmost_zero", "nyquist_alone", "unstable_alone"]

TWO_PI = 2 * np.pi


@dataclass(frozen=True)
class AloneVerdict:
    """Stability of one inverter alone on a stiff bus, by the argument principle.

    Attributes
    ----------
    stable : bool
    rhp_zeros : int
        Right-half-plane zeros of :func:`impedance.inverter.characteristic`, i.e. RHP
        poles of ``Y_pv``.
    count_residual : float
        Distance of the raw count from a whole number (evidence of a clean count).
    frequency : ndarray
        Grid used [Hz].
    unstable_mode : complex
        When unstable, the rightmost RHP zero of the characteristic function
        [rad/s] (a Pade-6 pole polished by Newton's method on the exact
        quasi-polynomial, or the Pade model's own pole); ``nan`` otherwise or
        when it could not be located.
    """
    stable: bool
    rhp_zeros: int
    count_residual: float
    frequency: np.ndarray = field(repr=False)
    unstable_mode: complex = complex("nan")
    assumed: bool = False          # rhp_zeros not counted but assumed (a scan without P)

    @property
    def mode_frequency(self) -> float:
        """``|Im|/(2 pi)`` of :attr:`unstable_mode` [Hz] (``nan`` if none)."""
        return float(abs(self.unstable_mode.imag) / TWO_PI)


def settled_top(func, limit, f_top, tol):
    """Raise ``f_top`` by decades until ``|func - limit| < tol |limit|`` on the last decade."""
    while True:
        w = TWO_PI * np.geomspace(f_top / 10, f_top, 40)
        dev = np.abs(func(w) - limit(w)) / np.abs(limit(w))
        if np.all(dev < tol):
            return f_top
        if f_top >= 1e9:
            raise PVHostingError(f"locus not settled below 1 GHz (deviation {dev.max():.3g}); "
                             "the model is not proper")
        f_top *= 10


@functools.lru_cache(maxsize=256)
def alone_verdict(inv: Inverter, delay: str = "exact") -> AloneVerdict:
    """Stability of ``inv`` alone on a stiff bus (its transformer leakage included).

    Counts the RHP zeros of the monic degree-5 characteristic function ``Q``
    (a retarded quasi-polynomial for the exact delay): with no zeros on the
    axis, ``arg Q(j w)`` grows by ``(5 - 2 Z) pi / 2`` as ``w`` goes from 0 to
    infinity (Mikhailov); the last bit to infinity is read from
    ``Q(j w) / (j w)^5 -> 1``. Results are cached (``Inverter`` is frozen).
    """
    check_delay_model(delay)
    func = lambda w: characteristic(inv, 1j * w, delay)          # noqa: E731
    lead = lambda w: (1j * w) ** 5                               # noqa: E731
    f_top = settled_top(func, lead, 1e5, 0.5)
    pc = phase_change(func, base_omega(class_features([inv]), f_top))
    w_end = pc.omega[-1]
    tail = np.angle(lead(w_end) / pc.values[-1])      # remaining turn to the asymptote
    raw = (5 - 2 * (pc.delta + tail) / np.pi) / 2
    z = int(np.rint(raw))
    q0 = pc.values[0]
    stable = bool(pc.converged and z == 0 and q0.real > 0)
    mode = complex("nan") if stable else rightmost_zero(inv, delay)
    return AloneVerdict(stable=stable, rhp_zeros=z, count_residual=float(abs(raw - z)),
                        frequency=pc.omega / TWO_PI, unstable_mode=mode)


def rightmost_zero(inv: Inverter, delay: str) -> complex:
    """Rightmost zero of :func:`impedance.inverter.characteristic` with Re >= 0 [rad/s], or nan.

    Pade models: the eigenvalues of the state space. Exact delay: the Pade-6
    poles in the right half plane, each polished by Newton's method on the
    quasi-polynomial (the approximant is accurate to about 1e-9 for
    ``|s Td| < 2``, where the unstable modes of eq. 11 are).
    """
    p = inverter_statespace(inv, "pade6" if delay == "exact" else delay).eigenvalues()
    p = p[p.real > -1e-6 * np.abs(p)]
    if delay != "exact":
        return complex(p[np.argmax(p.real)]) if p.size else complex("nan")
    found = []
    for s in p:
        for _ in range(30):
            f = characteristic(inv, np.array([s]), delay)[0]
            h = 1e-7 * max(abs(s), 1.0)
            df = (characteristic(inv, np.array([s + h]), delay)[0]
                  - characteristic(inv, np.array([s - h]), delay)[0]) / (2 * h)
            if df == 0 or not np.isfinite(df):
                break
            step = f / df
            s = s - step
            if abs(step) <= 1e-12 * max(abs(s), 1.0):
                break
        if s.real >= 0 and abs(step) <= 1e-8 * max(abs(s), 1.0):
            found.append(complex(s.real, abs(s.imag)))
    return max(found, key=lambda z: z.real) if found else complex("nan")


def port_alone_verdict(obj, delay: str = "exact"):
    """:func:`alone_verdict` for a model inverter; for another port, an
    :class:`AloneVerdict` from its ``open_loop_rhp_poles`` (``None`` taken as 0)."""
    if isinstance(obj, Inverter):
        return alone_verdict(obj, delay)
    if isinstance(obj, InverterPort):
        return alone_verdict(obj.inverter, obj.delay)
    siso = obj.siso if isinstance(obj, DQPort) else None    # a dq view of a siso port
    if siso is not None and isinstance(siso, (Inverter, InverterPort)):
        v = port_alone_verdict(siso)
        return replace(v, rhp_zeros=2 * v.rhp_zeros)   # each pole p at p -+ j w1
    P = obj.open_loop_rhp_poles
    P = 0 if P is None else int(P)
    return AloneVerdict(stable=P == 0, rhp_zeros=P, count_residual=0.0, frequency=np.zeros(0),
                        assumed=obj.open_loop_rhp_poles is None)


def alone_notes(population, alone, delay: str) -> list[str]:
    """Plain-language notes on the classes unstable alone and what they imply."""
    notes = []
    for (inv, n), a in zip(population, alone):
        if a.stable:
            continue
        mode = (f", mode at {a.mode_frequency:.0f} Hz" if np.isfinite(a.mode_frequency) else "")
        text = (f"inverter with Td = {inv.Td * 1e6:.4g} us is unstable alone on a stiff bus "
                f"({a.rhp_zeros} RHP poles{mode}, nyquist ({delay} delay); eq. 11)")
        if n > 1:
            text += (f": with N = {n:g} > 1 its differential modes, which see a stiff bus, "
                     "are unstable, so the plant is unstable")
        else:
            text += f": with N = {n:g} <= 1 it has no differential modes; the common loop decides"
        notes.append(text)
    return notes


def nyquist_alone(inv: Inverter, delay: str, options: dict, role: str, count=None):
    """:class:`criteria.results.AloneInstability` of ``inv`` alone on a stiff bus by the
    argument principle (:func:`alone_verdict`), or None if it is stable."""
    v = alone_verdict(inv, delay)
    if v.stable:
        return None
    return AloneInstability(Td=inv.Td, frequency=v.mode_frequency,
                            criterion=f"nyquist ({delay} delay)", role=role, count=count)


def unstable_alone(check, base, added, delay, options, feeders):
    """``(records, unstable_above, present classes)`` of the classes unstable alone
    by ``check`` (a method's alone check, e.g. :func:`nyquist_alone`):
    a base class of count above one makes every count unstable (``unstable_above =
    0``, the added class is not judged); an added class makes every count above one
    unstable (``1 -`` the count of an identical base class, no feeders)."""
    present = merge_population(base) if feeders is None else \
        tuple((inv, n) for inv, n in base if n > 0)
    recs = [r for r in (check(inv, delay, options, "base", n)
                        for inv, n in present) if r is not None]
    if any(r.count > 1 for r in recs):                   # differential modes in the base
        return tuple(recs), 0.0, present
    above = float("inf")
    rec = check(added, delay, options, "added")
    if rec is not None:
        recs.append(rec)
        same = dict(present).get(added, 0.0) if feeders is None else 0.0
        above = max(0.0, 1.0 - same)                     # the added inverters' own class
    return tuple(recs), above, present
