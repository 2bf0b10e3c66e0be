"""The stability methods in one table: what each judges with, what it needs, and
what it answers alone.

:func:`criteria.is_stable`, :func:`criteria.critical_counts`,
:func:`criteria.stable_counts`, :func:`criteria.delay_limit` and
:func:`criteria.hosting_map` look a method up here (:func:`method_entry`) and
never branch on its name themselves:

========  ==================================  ===============  ================  =========
method    verdict (dq classes)                delay models     feeders, scans    batched
========  ==================================  ===============  ================  =========
nyquist   impedance ratio (dq generalized)    any              yes, yes          yes
poles     closed-loop poles (dq state space)  Pade only        yes, no           no
sampled   exact transition matrix (none)      exact only       no, no            no
========  ==================================  ===============  ================  =========
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from impedance.errors import PVHostingError
from impedance.statespace import rational_delay_order

from .alone import nyquist_alone
from .batch import BoundaryProblem, solve_boundaries
from .dq import dq_pole_verdict, dq_verdict
from .nyquist import nyquist_verdict
from .poles import pole_alone, pole_critical_counts, pole_delay_limit, pole_verdict
from .sampled import sampled_alone, sampled_critical_counts, sampled_delay_limit, sampled_verdict

__all__ = ["Method", "METHODS", "TABLE", "SAMPLED_FEEDERS", "method_entry", "check_method"]

#: Why method 'sampled' refuses class feeders.
SAMPLED_FEEDERS = ("method 'sampled' cannot represent class feeders: its sampled-data model has "
                   "every class directly on the bus, and feeders with nonzero L or R were given; "
                   "use method='nyquist' or method='poles' for feeders")


@dataclass(frozen=True)
class Method:
    """One stability method.

    Attributes
    ----------
    name, description : str
    verdict : callable
        ``verdict(population, grid, delay=..., feeders=..., **options)`` for
        classes without a dq model.
    dq_verdict : callable or None
        The same for populations with a class that needs the dq model (a PLL,
        a dc link, a grid-forming control); None: the method has no such model.
    alone : callable
        ``alone(inverter, delay, options, role, count)``: an
        :class:`criteria.results.AloneInstability` or None.
    candidates : callable or None
        ``candidates(base, added, grid, delay, n_max, options, feeders)``: the
        ``(count, frequency [Hz])`` where the method sees a pole pair on the axis;
        None for the batched solver's own (``batched``).
    delay_limit : callable or None
        ``delay_limit(inverter, delay=..., **options) -> (Td [s], f [Hz])``; None
        for the Nyquist criterion's own search (:func:`criteria.delay_limit`).
    delays : {"any", "rational", "exact"}
        The delay models it takes.
    models_only : bool
        Model inverters (``Inverter``) on a ``Grid`` only: no scans or networks.
    feeders : bool
        Represents class feeders.
    batched : bool
        Served by the batched boundary solver (:mod:`criteria.batch`); the
        others confirm their own candidates by their own verdicts.
    """
    name: str
    description: str
    verdict: Callable
    dq_verdict: Callable | None
    alone: Callable
    candidates: Callable | None
    delay_limit: Callable | None
    delays: str
    models_only: bool
    feeders: bool
    batched: bool

    def check_delay(self, delay: str) -> None:
        """Refuse a delay model this method cannot take (PVHostingError)."""
        if self.delays == "rational":
            rational_delay_order(delay)
        elif self.delays == "exact" and delay != "exact":
            raise PVHostingError(f"method {self.name!r} represents the delay exactly; delay must "
                                 f"be 'exact', got {delay!r}")

    def check_feeders(self, feeders) -> None:
        """Refuse class feeders this method cannot represent (PVHostingError)."""
        if feeders is not None and not self.feeders:
            raise PVHostingError(SAMPLED_FEEDERS)

    def check_dq(self):
        """The dq verdict, or PVHostingError when the method has no dq model."""
        if self.dq_verdict is None:
            raise PVHostingError(f"method {self.name!r} has no model of the PLL; classes with a "
                                 "PLL need method='nyquist' or 'poles'")
        return self.dq_verdict


def _pole_candidates(base, added, grid, delay, n_max, options, feeders=None):
    """The pole scan's crossings, its points placed by the batched solver's counts."""
    hints = solve_boundaries([BoundaryProblem(base, added, grid, feeders, n_max)],
                             delay=delay).candidates[0]
    return list(pole_critical_counts(base, added, grid, delay=delay, n_max=n_max,
                                     feeders=feeders, hints=hints[np.isfinite(hints)]))


def _sampled_candidates(base, added, grid, delay, n_max, options, feeders=None):
    """The sampled-data scan's crossings (the delay is exact; no feeders)."""
    return list(sampled_critical_counts(base, added, grid, n_max=n_max, **options))


#: The methods, by name.
TABLE = {m.name: m for m in (
    Method("nyquist", "impedance-ratio Nyquist of Z_g * sum N_k Y_pv,k (any delay model)",
           nyquist_verdict, dq_verdict, nyquist_alone, None, None, "any", False, True, True),
    Method("poles", "closed-loop poles of the state-space model (Pade delay models only)",
           pole_verdict, dq_pole_verdict, pole_alone, _pole_candidates, pole_delay_limit,
           "rational", True, True, False),
    Method("sampled", "eigenvalues of the exact sampled-data one-period transition matrix",
           sampled_verdict, None, sampled_alone, _sampled_candidates, sampled_delay_limit,
           "exact", True, False, False),
)}

#: Stability methods: name -> what it is.
METHODS = {name: m.description for name, m in TABLE.items()}


def method_entry(method: str) -> Method:
    """The table's entry for ``method``; PVHostingError naming the known ones."""
    if not isinstance(method, str) or method not in TABLE:
        raise PVHostingError(f"method must be one of {', '.join(TABLE)}; got {method!r}")
    return TABLE[method]


def check_method(method: str) -> str:
    """``method`` if the table has it, else PVHostingError."""
    return method_entry(method).name
