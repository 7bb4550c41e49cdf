"""The inverse reconstruction: from scene evidence to impact speeds with uncertainty.

:func:`build_problem` turns a case with ``[solve]`` and ``[impact]`` sections into a :class:`Problem`
(named unknowns with bounds and priors, the forward chain, weighted residuals); :func:`solve_problem`
reconstructs it with optax + Levenberg-Marquardt, IPOPT (CasADi, :mod:`invrecon.inverse.casadi_solver`,
imported on first use) or the crash3 estimate (SPIN2, its trajectory option, momentum) and returns a
:class:`Result` with 95 % Laplace intervals and diagnostics. See docs/inverse.md.
"""

from invrecon.inverse.crash3 import Crash3Estimate, crash3_estimate, crash3_estimates, turn_variants
from invrecon.inverse.problem import Problem, Unknown, build_problem, predict, residuals
from invrecon.inverse.result import (
    METHODS,
    Estimate,
    Result,
    SeparationEstimate,
    VehicleResult,
    crash3_results,
    solve_problem,
)
from invrecon.inverse.solvers import least_squares, least_squares_batch, multi_start, solve_starts

__all__ = [
    "METHODS",
    "Crash3Estimate",
    "Estimate",
    "Problem",
    "Result",
    "SeparationEstimate",
    "Unknown",
    "VehicleResult",
    "build_problem",
    "crash3_estimate",
    "crash3_estimates",
    "crash3_results",
    "least_squares",
    "least_squares_batch",
    "multi_start",
    "predict",
    "residuals",
    "solve_problem",
    "solve_starts",
    "turn_variants",
]
