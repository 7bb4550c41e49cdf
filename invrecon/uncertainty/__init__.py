"""Uncertainty and sensitivity: two-level designs of experiments (seed 002), Monte Carlo sweeps and
the Bayesian posterior.

- :mod:`invrecon.uncertainty.doe`: designs (full, fractional, from a CSV), their alias structure,
  effects in coded units and the ANOVA;
- :mod:`invrecon.uncertainty.factors`: the factors file, fields of a case at low and high levels;
- :mod:`invrecon.uncertainty.spin_out`: every trial of a design simulated to rest in one batch, with
  the gradient sensitivities at the case;
- :mod:`invrecon.uncertainty.monte_carlo`: correlated normal and log-normal draws, propagated in
  chunks, and their summaries; the Monte Carlo of a spin-out;
- :mod:`invrecon.uncertainty.sobol`: first-order and total Sobol' indices (SALib's Saltelli sampling
  and estimators) of a batched model, and of a spin-out over its factors' ranges;
- :mod:`invrecon.uncertainty.posterior`: the Bayesian posterior of a case's unknowns, by importance
  sampling from the Laplace approximation (PSIS) or NUTS, with their diagnostics (docs/posterior.md);
- :mod:`invrecon.uncertainty.sampling`: the sampling distribution of the reconstruction, the case
  re-solved for draws of its evidence within the stated uncertainties (docs/sensitivity.md);
- :mod:`invrecon.uncertainty.plots`: main-effects, interaction, sweep and posterior plots.

The design, factor, Monte Carlo and Sobol' modules import no JAX at import time;
:mod:`invrecon.uncertainty.spin_out`, :mod:`invrecon.uncertainty.posterior` and
:mod:`invrecon.uncertainty.sampling` do (import them directly).
"""

from invrecon.uncertainty.doe import (
    ALPHA,
    AliasStructure,
    Design,
    ResponseAnalysis,
    Word,
    alias_structure,
    analyse_design,
    analyse_response,
    fractional_factorial,
    full_factorial,
    generated_design,
    read_design,
)
from invrecon.uncertainty.factors import Factor, case_at, read_factors

__all__ = [
    "ALPHA",
    "AliasStructure",
    "Design",
    "Factor",
    "ResponseAnalysis",
    "Word",
    "alias_structure",
    "analyse_design",
    "analyse_response",
    "case_at",
    "fractional_factorial",
    "full_factorial",
    "generated_design",
    "read_design",
    "read_factors",
]
