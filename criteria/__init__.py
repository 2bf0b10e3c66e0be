"""pvhosting verdicts: impedance-ratio and generalized Nyquist, closed-loop
poles, the exact sampled-data criterion, critical counts and delay limits."""

from .boundaries import (METHODS, Boundaries, DelayLimit, StableRanges, critical_counts,
                         delay_limit, stable_counts)
from .nyquist import AloneVerdict, NyquistVerdict, alone_verdict, minor_loop_gain, nyquist_verdict
from .population import Population, check_population
from .stability import is_stable

__all__ = ["METHODS", "Boundaries", "DelayLimit", "StableRanges", "critical_counts",
           "delay_limit", "stable_counts", "AloneVerdict", "NyquistVerdict", "alone_verdict",
           "minor_loop_gain", "nyquist_verdict", "Population", "check_population", "is_stable"]
