"""The stability methods, named in one table, and what every method answers
before any count is searched: whether a class is unstable alone on a stiff bus.

:data:`METHODS` names the methods that :func:`criteria.is_stable`,
:func:`criteria.critical_counts`, :func:`criteria.stable_counts` and
:func:`criteria.hosting_map` take; :func:`check_method` refuses any other.
"""

from __future__ import annotations

import numpy as np

from impedance.errors import PVHostingError
from impedance.sampled import sampling_period

from .alone import alone_verdict
from .loci import merge_population
from .poles import alone_poles
from .results import AloneInstability
from .sampled import alone_eigenvalues

__all__ = ["METHODS", "SAMPLED_FEEDERS", "check_method", "alone_instability", "unstable_alone",
           "sampled_period"]

TWO_PI = 2 * np.pi

#: Why method 'sampled' refuses class feeders.
SAMPLED_FEEDERS = ("method 'sampled' cannot represent class feeders: its sampled-data model has "
                   "every class directly on the bus, and feeders with nonzero L or R were given; "
                   "use method='nyquist' or method='poles' for feeders")

#: Stability methods: name -> what it is.
METHODS = {
    "nyquist": "impedance-ratio Nyquist of Z_g * sum N_k Y_pv,k (any delay model)",
    "poles": "closed-loop poles of the state-space model (Pade delay models only)",
    "sampled": "eigenvalues of the exact sampled-data one-period transition matrix",
}


def check_method(method: str) -> str:
    if method not in METHODS:
        raise PVHostingError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    return method


def sampled_period(options):
    return sampling_period(options.get("Ts"))


def alone_instability(method, inv, delay, options, role, count=None):
    """``AloneInstability`` of ``inv`` alone on a stiff bus by the method's own model,
    or None if it is stable."""
    if method == "nyquist":
        a = alone_verdict(inv, delay)
        if a.stable:
            return None
        return AloneInstability(Td=inv.Td, frequency=a.mode_frequency,
                                criterion=f"nyquist ({delay} delay)", role=role, count=count)
    if method == "poles":
        p = alone_poles(inv, delay)[0]
        if p.real < 0:
            return None
        return AloneInstability(Td=inv.Td, frequency=float(abs(p.imag) / TWO_PI),
                                criterion=f"poles ({delay})", role=role, count=count)
    Ts = sampled_period(options)
    ev = alone_eigenvalues(inv, Ts, options.get("discretization", "tustin_prewarp"))
    z = ev[np.argmax(np.abs(ev))]
    if abs(z) < 1:
        return None
    return AloneInstability(Td=inv.Td, frequency=float(abs(np.angle(z)) / (TWO_PI * Ts)),
                            criterion=f"sampled (exact, Ts={Ts * 1e6:g} us)", role=role,
                            count=count)


def unstable_alone(method, base, added, delay, options, feeders):
    """``(records, unstable_above, present classes)`` of the classes unstable alone
    (module docstring): a base class of count above one makes every count unstable
    (``unstable_above = 0``, the added class is not judged); an added class makes
    every count above one unstable (``1 -`` the count of an identical base class,
    no feeders)."""
    present = merge_population(base) if feeders is None else \
        tuple((inv, n) for inv, n in base if n > 0)
    recs = [r for r in (alone_instability(method, inv, delay, options, "base", n)
                        for inv, n in present) if r is not None]
    if any(r.count > 1 for r in recs):                   # differential modes in the base
        return tuple(recs), 0.0, present
    above = float("inf")
    rec = alone_instability(method, added, delay, options, "added")
    if rec is not None:
        recs.append(rec)
        same = dict(present).get(added, 0.0) if feeders is None else 0.0
        above = max(0.0, 1.0 - same)                     # the added inverters' own class
    return tuple(recs), above, present
