"""Keyword options of the public verdict functions: which each method takes.

:func:`criteria.is_stable`, :func:`criteria.critical_counts` and
:func:`criteria.stable_counts` pass ``**options`` on to the method that
answers. An option the method does not take is an error, never dropped:
:func:`check_options` raises ``TypeError`` as Python does for an unexpected
keyword argument, and lists what the method knows.

==========================  =========================  ===========================
method                      is_stable                  critical_counts, stable_counts
==========================  =========================  ===========================
nyquist                     frequency [Hz]             (none)
poles                       n_rightmost                (none)
sampled                     Ts [s], discretization     Ts [s], discretization
a class with a PLL (dq)     u_grid_rms [V], f1 [Hz]    u_grid_rms [V], f1 [Hz], tol
==========================  =========================  ===========================
"""

from __future__ import annotations

from .population import has_pll

__all__ = ["VERDICT_OPTIONS", "COUNT_OPTIONS", "check_options"]

_SAMPLED = ("Ts", "discretization")

#: is_stable: (dq classes?, method) -> the options it takes
VERDICT_OPTIONS = {
    (False, "nyquist"): ("frequency",), (False, "poles"): ("n_rightmost",),
    (False, "sampled"): _SAMPLED,
    (True, "nyquist"): ("u_grid_rms", "f1"), (True, "poles"): ("u_grid_rms", "f1"),
    (True, "sampled"): _SAMPLED,            # refused for a PLL with its own message
}

#: critical_counts and stable_counts: (dq classes?, method) -> the options they take
COUNT_OPTIONS = {
    (False, "nyquist"): (), (False, "poles"): (), (False, "sampled"): _SAMPLED,
    **{(True, m): ("u_grid_rms", "f1", "tol") for m in ("nyquist", "poles", "sampled")},
}

_TABLES = {"is_stable": VERDICT_OPTIONS, "critical_counts": COUNT_OPTIONS,
           "stable_counts": COUNT_OPTIONS}


def check_options(function: str, method: str, options: dict, classes, added=None) -> None:
    """Raise ``TypeError`` for an option that ``function`` with ``method`` does not take.

    Parameters
    ----------
    function : {"is_stable", "critical_counts", "stable_counts"}
        The public function, named in the message.
    method : str
        Its ``method`` argument (an unknown method is left to ``check_method``).
    options : dict
        Its ``**options``.
    classes : sequence of (class, count)
        The population (or the base), to tell whether a class needs the dq
        model (:func:`criteria.population.has_pll`); a malformed one is left to the
        population check.
    added : class, optional
        The added class of ``critical_counts`` and ``stable_counts``.
    """
    if not options:
        return
    try:
        dq = has_pll(list(classes) + ([] if added is None else [(added, 1)]))
    except (TypeError, ValueError):
        return
    known = _TABLES[function].get((dq, method))
    if known is None:
        return
    unknown = [name for name in options if name not in known]
    if unknown:
        what = f"method {method!r}" + (" with a PLL class (dq)" if dq else "")
        takes = f"known for {what}: {', '.join(known) or 'none'}"
        raise TypeError(f"{function}() got an unexpected keyword argument {unknown[0]!r} ({takes})")
