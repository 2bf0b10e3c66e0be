"""pvhosting verdicts: impedance-ratio and generalized Nyquist, closed-loop
poles, the exact sampled-data criterion, critical counts, delay limits,
stability and hosting maps and margins.

The names a user reaches for first are here; the per-method functions and
helpers live in their submodules (``criteria.nyquist``, ``criteria.poles``,
``criteria.sampled``, ``criteria.generalized``, ``criteria.population``, ...).
"""

from .boundaries import METHODS, Boundaries, StableRanges, critical_counts, delay_limit, stable_counts
from .generalized import generalized_nyquist
from .hosting import hosting_map
from .maps import stability_map
from .margins import margins
from .minimum import minimum_count
from .stability import is_stable

# loaded so that the submodules are attributes of the package
from . import batch, nyquist, poles, population, sampled, winding  # noqa: F401

__all__ = ["is_stable", "critical_counts", "stable_counts", "delay_limit", "generalized_nyquist",
           "stability_map", "hosting_map", "margins", "minimum_count", "Boundaries", "StableRanges",
           "METHODS"]
