"""pvhosting verdicts: impedance-ratio and generalized Nyquist, closed-loop
poles, the exact sampled-data criterion, critical counts and delay limits."""

from .boundaries import (METHODS, AloneInstability, Boundaries, DelayLimit, StableRanges, critical_counts,
                         delay_limit, stable_counts)
from .nyquist import AloneVerdict, NyquistVerdict, alone_verdict, minor_loop_gain, nyquist_verdict
from .generalized import GeneralizedVerdict, generalized_nyquist, return_ratio
from .maps import stability_map
from .batch import BatchBoundaries, BoundaryProblem, solve_boundaries
from .hosting import grid_from_ssc, hosting_map, short_circuit_power
from .poles import (PoleVerdict, RootLocus, alone_poles, closed_loop_poles, pole_critical_counts,
                    pole_delay_limit, pole_residuals, pole_verdict, root_locus)
from .population import Population, check_count, check_population
from .sampled import (SampledVerdict, alone_eigenvalues, sampled_critical_counts,
                      sampled_delay_limit, sampled_verdict)
from .stability import is_stable

__all__ = ["METHODS", "AloneInstability", "Boundaries", "DelayLimit", "StableRanges", "critical_counts",
           "delay_limit", "stable_counts", "AloneVerdict", "NyquistVerdict", "alone_verdict",
           "minor_loop_gain", "nyquist_verdict", "Population", "check_count", "check_population",
           "is_stable", "GeneralizedVerdict", "generalized_nyquist", "return_ratio", "stability_map",
           "PoleVerdict", "RootLocus", "alone_poles", "closed_loop_poles", "pole_critical_counts",
           "pole_delay_limit", "pole_residuals", "pole_verdict", "root_locus", "SampledVerdict",
           "alone_eigenvalues", "sampled_critical_counts", "sampled_delay_limit", "sampled_verdict",
           "BatchBoundaries", "BoundaryProblem", "solve_boundaries", "grid_from_ssc", "hosting_map",
           "short_circuit_power"]
