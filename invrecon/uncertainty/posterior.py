"""The Bayesian posterior of a case's unknowns: the log posterior the solve minimises, sampled.

The log density of the unknowns theta is the solve's objective with its sign turned,

.. math:: \\log p(\\theta) = -\\tfrac12 \\sum_k r_k(\\theta)^2 + \\mathrm{const}
          \\quad (\\text{lower} \\le \\theta \\le \\text{upper}),

with r the weighted residuals of :func:`invrecon.inverse.problem.residuals` (the evidence over its sds,
and the normal and log-normal priors; a flat prior adds nothing inside its bounds), and zero density
outside the bounds. Both samplers start from the Laplace approximation at the solve's optimum theta*:
precision ``J^T J``, the Gauss-Newton Hessian of :func:`invrecon.inverse.result.laplace_covariance`.

- :func:`importance_sample`: draws from a multivariate Student-t with the Laplace centre and
  covariance in ``y = log theta`` for the unknowns that cannot be negative (``theta`` for the others),
  weights ``p / q``, Pareto-smoothed (PSIS; ArviZ's ``psislw``). The Pareto shape estimate k-hat says
  whether the weights can be trusted: above :data:`PARETO_K_LIMIT` they cannot (Vehtari et al. 2024).
  In log coordinates the curved ridges of the power laws (a rest distance grows as ``v^2 / mu``) are
  straight; docs/posterior.md gives the measured k-hat of each choice.
- :func:`nuts_sample`: NumPyro's NUTS in unconstrained coordinates
  ``theta = l + (h - l) sigmoid(u)`` (with the log-Jacobian
  ``sum log(h - l) + log sigmoid(u) + log sigmoid(-u)``), whitened by the Laplace approximation carried
  to u (:func:`laplace_unconstrained`), several chains in one vectorised run, forward-mode gradients
  (the spin-outs are ``while_loop`` s), with the rank-normalised split R-hat, the bulk and tail
  effective sample sizes (ArviZ) and the divergences.
- :func:`sample_posterior`: either for a :class:`invrecon.inverse.Problem`, importance sampling falling
  back to NUTS where the Laplace approximation does not hold or k-hat says the proposal is poor, and
  the posterior summaries of the unknowns and of each vehicle's impact speed, delta-V, PDOF and EES
  beside the solve's Laplace intervals.

References
----------
Vehtari, Simpson, Gelman, Yao and Gabry (2024), Pareto smoothed importance sampling, JMLR 25(72).
Vehtari, Gelman, Simpson, Carpenter and Buerkner (2021), Rank-normalization, folding, and
localization: an improved R-hat for assessing convergence of MCMC, Bayesian Analysis 16(2).
Hoffman and Gelman (2014), The No-U-Turn sampler, JMLR 15.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from invrecon.autodiff import forward_jacobian
from invrecon.inverse.export_cache import exported_call
from invrecon.inverse.problem import Problem, impact_at, residuals
from invrecon.inverse.result import UNDETERMINED_CURVATURE, Estimate, Result, laplace_covariance
from invrecon.inverse.solvers import objective_batch

METHODS = ("importance", "nuts")
"""The samplers of :func:`sample_posterior`."""

PARETO_K_LIMIT = 0.7
"""Above this Pareto k-hat the importance weights' estimates are unreliable (Vehtari et al. 2024:
their sample-size dependent limit ``min(1 - 1 / log10(S), 0.7)`` is 0.7 from S = 2,154 draws on)."""

RHAT_LIMIT = 1.01
"""Largest rank-normalised split R-hat of chains taken as converged (Vehtari et al. 2021)."""

ESS_LIMIT = 400.0
"""Smallest effective sample size for a 95 % interval and its Monte Carlo error (Vehtari et al. 2021:
100 per chain with 4 chains); applied to importance sampling too."""

CHAINS = 4
"""NUTS chains, run together (vectorised)."""

WARMUP = 500
"""NUTS warm-up iterations per chain (step size and diagonal mass matrix adaptation)."""

IMPORTANCE_DRAWS = 4000
"""Default number of importance draws."""

NUTS_DRAWS = 2000
"""Default number of NUTS draws kept, over all chains (500 per chain)."""

STUDENT_DF = 7.0
"""Degrees of freedom of the Student-t proposal: heavier tails than a normal (a normal proposal has
unbounded weights where the target's tails are heavier), at little loss of efficiency where the
target is close to normal."""

MAX_TREE_DEPTH = 8
"""NUTS tree depth at most (255 leapfrog steps an iteration): a bound on the cost of one iteration
of the expensive trajectory model; iterations that reach it are reported."""

CHUNK = 64
"""Draws evaluated at once by :func:`sample_posterior`'s importance sampling (the memory bound; the
solve's speed screening evaluates the same shape, so the compiled code is shared)."""

BLOCK = 10
"""NUTS iterations per compiled block (the progress bar moves once a block)."""

BOUND_MARGIN = 1e-6
"""An optimum within this fraction of its range from a bound is at the bound: the Laplace
approximation (a normal about an interior mode) does not hold there."""


# --------------------------------------------------------------------------------------------------
# Unconstrained coordinates


def constrain(u: Array, lower: Array, upper: Array) -> Array:
    """theta = lower + (upper - lower) sigmoid(u), inside the bounds for every u."""
    return lower + (upper - lower) * jax.nn.sigmoid(u)


def unconstrain(theta: Array, lower: Array, upper: Array) -> Array:
    """u = logit((theta - lower) / (upper - lower)), the inverse of :func:`constrain`."""
    fraction = (theta - lower) / (upper - lower)
    return jnp.log(fraction) - jnp.log1p(-fraction)


def log_jacobian(u: Array, lower: Array, upper: Array) -> Array:
    """log |d theta / d u| of :func:`constrain`, summed over the unknowns."""
    return jnp.sum(jnp.log(upper - lower) + jax.nn.log_sigmoid(u) + jax.nn.log_sigmoid(-u), axis=-1)


def laplace_unconstrained(
    mode: np.ndarray, precision: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The Laplace approximation at ``mode`` carried to the unconstrained coordinates of
    :func:`constrain`: a normal with centre ``u* = logit((theta* - l) / (h - l))`` and precision

    .. math:: P_u = D\\,J^T J\\,D + \\mathrm{diag}(2 s (1 - s)), \\qquad
              D = \\mathrm{diag}((h - l)\\,s (1 - s)), \\quad s = \\sigma(u^*),

    the second term the curvature of the log-Jacobian, which keeps P_u positive definite where the
    evidence leaves a direction free (there the approximation spreads over the bounds).

    Parameters
    ----------
    mode : [SI] the optimum theta*, inside the bounds.
    precision : [1/SI^2] the Hessian of the negative log density at the optimum (``J^T J``).
    lower, upper : [SI] the bounds.

    Returns
    -------
    The centre u* and the lower Cholesky factor L of the covariance ``P_u^{-1}``, so that
    ``u = u* + L w`` with w standard normal is the approximation.
    """
    mode, precision = np.asarray(mode, float), np.asarray(precision, float)
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    span = upper - lower
    fraction = np.clip((mode - lower) / span, BOUND_MARGIN, 1.0 - BOUND_MARGIN)
    centre = np.log(fraction) - np.log1p(-fraction)
    slope = fraction * (1.0 - fraction)
    scaled = (span * slope)[:, None] * precision * (span * slope)[None, :] + np.diag(2.0 * slope)
    # Solve through the eigen decomposition: P_u is symmetric positive definite by its second term.
    values, vectors = np.linalg.eigh(0.5 * (scaled + scaled.T))
    covariance = (vectors / values) @ vectors.T
    return centre, np.linalg.cholesky(0.5 * (covariance + covariance.T))


# --------------------------------------------------------------------------------------------------
# Draws, their weights and diagnostics


@dataclasses.dataclass(frozen=True)
class Draws:
    """Posterior draws of the unknowns with their weights and the sampler's diagnostics.

    Attributes
    ----------
    method : ``importance`` or ``nuts``.
    theta : [SI] (n, d) the draws.
    weights : (n,) normalised weights (summing to 1; equal for NUTS).
    ess : the effective sample size: of the weights (importance), the smallest bulk ESS of the
        unknowns (NUTS).
    chains : NUTS chains the draws come in, in order (1 for importance sampling).
    diagnostics : the sampler's diagnostics (JSON-ready numbers, lists and dicts).
    warnings : poor diagnostics, in words.
    ok : no diagnostic is poor.
    """

    method: str
    theta: np.ndarray
    weights: np.ndarray
    ess: float
    chains: int
    diagnostics: dict[str, Any]
    warnings: tuple[str, ...]
    ok: bool

    def quantity_ess(self, values: np.ndarray) -> tuple[float, float | None]:
        """The effective sample size of ``values`` (one per draw) and, for NUTS, its R-hat."""
        if self.method == "importance":
            return self.ess, None
        by_chain = np.asarray(values, float).reshape(self.chains, -1)
        if np.ptp(by_chain) == 0.0:
            return float(by_chain.size), None
        return _ess(by_chain, "bulk"), _rhat(by_chain)


@dataclasses.dataclass(frozen=True)
class Summary:
    """A posterior summary: mean, sd, the 2.5 % and 97.5 % quantiles (``lo``, ``hi``), the effective
    sample size, the Monte Carlo standard error of the mean (``sd / sqrt(ess)``) and, for NUTS, R-hat.
    ``lo``/``hi`` are None for a quantity that does not vary (no unknown moves it)."""

    mean: float
    sd: float
    lo: float | None
    hi: float | None
    ess: float
    mcse: float
    rhat: float | None = None


def weighted_quantiles(values: np.ndarray, weights: np.ndarray, probabilities: Sequence[float]) -> np.ndarray:
    """Quantiles of weighted draws: the weighted empirical distribution, each draw's mass centred on
    it (``(cumsum(w) - w / 2)``, which is the Hazen plotting position for equal weights), interpolated
    linearly; draws of zero weight take no part."""
    values, weights = np.asarray(values, float), np.asarray(weights, float)
    carried = weights > 0.0
    order = np.argsort(values[carried])
    v, w = values[carried][order], weights[carried][order]
    w = w / w.sum()
    position = np.cumsum(w) - 0.5 * w
    return np.interp(np.asarray(probabilities, float), position, v)


def summarise(values: np.ndarray, draws: Draws) -> Summary:
    """The :class:`Summary` of one quantity evaluated at every draw."""
    values = np.asarray(values, float)
    weights = draws.weights
    mean = float(np.sum(weights * values))
    sd = float(math.sqrt(max(float(np.sum(weights * (values - mean) ** 2)), 0.0)))
    ess, rhat = draws.quantity_ess(values)
    if sd <= 1e-12 * max(abs(mean), 1e-300):
        return Summary(mean, 0.0, None, None, ess, 0.0, None)
    lo, hi = weighted_quantiles(values, weights, (0.025, 0.975))
    return Summary(mean, sd, float(lo), float(hi), ess, sd / math.sqrt(max(ess, 1.0)), rhat)


def _arviz():
    """ArviZ, imported without its notice about the coming 1.0 refactor (pyproject pins below it)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        import arviz

    return arviz


def _ess(by_chain: np.ndarray, method: str) -> float:
    return float(np.asarray(_arviz().ess(np.asarray(by_chain, float), method=method)))


def _rhat(by_chain: np.ndarray) -> float:
    return float(np.asarray(_arviz().rhat(np.asarray(by_chain, float), method="rank")))


def _student_t(rng: np.random.Generator, count: int, dimension: int, df: float):
    """Standard multivariate Student-t draws z (count, d) and their log density."""
    normal = rng.standard_normal((count, dimension))
    chi2 = rng.chisquare(df, count)
    z = normal / np.sqrt(chi2 / df)[:, None]
    log_density = (
        math.lgamma(0.5 * (df + dimension))
        - math.lgamma(0.5 * df)
        - 0.5 * dimension * math.log(df * math.pi)
        - 0.5 * (df + dimension) * np.log1p(np.sum(z**2, axis=1) / df)
    )
    return z, log_density


def log_coordinates(lower: np.ndarray) -> np.ndarray:
    """Which unknowns :func:`importance_sample` draws in ``log theta``: those that cannot be negative
    (lower bound 0 or above: speeds, friction, restitution, masses, stiffness scales)."""
    return np.asarray(lower, float) >= 0.0


def importance_sample(
    log_density_batch: Callable[[np.ndarray], np.ndarray],
    mode: np.ndarray,
    precision: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    samples: int = IMPORTANCE_DRAWS,
    seed: int = 0,
    *,
    logarithmic: np.ndarray | None = None,
    df: float = STUDENT_DF,
    chunk: int = CHUNK,
    progress: Callable[[int, int], None] | None = None,
) -> Draws:
    """Pareto-smoothed importance sampling from the Laplace approximation.

    Parameters
    ----------
    log_density_batch : the log density log p(theta) of each row of a (chunk, d) array (non-finite
        where the model is; -inf counts as zero density). It is always called with ``chunk`` rows
        (the last chunk padded), so a compiled function compiles once.
    mode : [SI] (d,) the optimum theta*, inside the bounds (and positive where ``logarithmic``).
    precision : [1/SI^2] (d, d) the Hessian of -log p there (``J^T J``), positive definite.
    lower, upper : [SI] (d,) the bounds.
    samples : the number of draws.
    seed : the seed of the draws.
    logarithmic : (d,) which unknowns are drawn in ``log theta``; default :func:`log_coordinates`.
    df : degrees of freedom of the Student-t proposal.
    chunk : draws evaluated at once.
    progress : called as ``progress(done, samples)`` after each chunk.

    Returns
    -------
    :class:`Draws` with the smoothed, normalised weights, and the diagnostics ``pareto_k``, ``ess``
    (``1 / sum(w^2)`` of those weights), ``draws`` (all of them), ``zero_density`` (draws outside the
    bounds or where the model was not finite: left out of ``theta``, their weight is zero),
    ``proposal``, ``coordinates`` and ``seconds``.

    Notes
    -----
    The proposal is the Laplace approximation in the coordinates ``y = log theta`` (where
    ``logarithmic``) or ``y = theta``: a Student-t with centre ``y* = y(theta*)`` and scale matrix
    ``(D J^T J D)^{-1}``, ``D = diag(d theta / d y) = diag(theta*)`` or 1. A draw ``y = y* + L z`` (z
    standard Student-t, ``L L^T`` the scale matrix) has the log weight

    .. math:: \\log w = \\log p(\\theta(y)) + \\sum_{\\log} y_i - \\log t_\\nu(z) + \\log |L|,

    and zero weight outside the bounds. Reconstruction's power laws (a rest distance grows as
    ``v^2 / mu``) bend the posterior along curved ridges in theta that are straight in log theta, where
    the normal fits far better (docs/posterior.md). PSIS replaces the largest 20 % of the weights (at
    most ``3 sqrt(n)``) by the order statistics of a generalised Pareto distribution fitted to them,
    and its shape k-hat is the diagnostic (Vehtari et al. 2024, algorithm 1).
    """
    started = time.perf_counter()
    mode, precision = np.asarray(mode, float), np.asarray(precision, float)
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    logarithmic = log_coordinates(lower) if logarithmic is None else np.asarray(logarithmic, bool)
    slope = np.where(logarithmic, mode, 1.0)
    values, vectors = np.linalg.eigh(slope[:, None] * precision * slope[None, :])
    if not values.min() > 0.0:
        raise ValueError("precision: the Laplace approximation needs a positive definite Hessian")
    factor = np.linalg.cholesky((vectors / values) @ vectors.T)
    centre = np.where(logarithmic, np.log(np.where(logarithmic, mode, 1.0)), mode)
    rng = np.random.default_rng(seed)
    z, log_proposal = _student_t(rng, samples, centre.size, df)
    y = centre + z @ factor.T
    theta = np.where(logarithmic, np.exp(np.where(logarithmic, y, 0.0)), y)
    inside = np.all((theta >= lower) & (theta <= upper), axis=1)
    evaluated = np.where(inside[:, None], theta, mode)
    log_target = np.empty(samples)
    for first in range(0, samples, chunk):
        rows = evaluated[first : first + chunk]
        padded = np.concatenate([rows, np.repeat(mode[None, :], chunk - len(rows), axis=0)])
        log_target[first : first + len(rows)] = np.asarray(log_density_batch(padded))[: len(rows)]
        if progress is not None:
            progress(min(first + chunk, samples), samples)
    usable = inside & np.isfinite(log_target)
    log_jacobian_y = np.sum(np.where(logarithmic, y, 0.0), axis=1)
    log_weights = np.where(usable, log_target + log_jacobian_y - log_proposal, -np.inf)
    log_weights += np.sum(np.log(np.diag(factor)))
    zero = int(np.sum(~usable))
    if zero == samples:
        smoothed, k_hat = np.full(samples, -math.log(samples)), math.inf
    else:
        smoothed, k_hat = _arviz().psislw(log_weights - np.max(log_weights[usable]))
    # Draws of zero density (outside the bounds, or a non-finite model) carry no weight: left out.
    weights = np.exp(smoothed[usable] - np.max(smoothed[usable])) if zero < samples else np.ones(samples)
    weights /= weights.sum()
    theta = theta[usable] if zero < samples else theta
    k_hat = float(k_hat)
    ess = float(1.0 / np.sum(weights**2)) if math.isfinite(k_hat) else 0.0
    problems = []
    if not k_hat <= PARETO_K_LIMIT:
        problems.append(
            f"Pareto k-hat = {k_hat:.2f} > {PARETO_K_LIMIT}: the Laplace proposal is poor and the "
            "importance weights' estimates are unreliable"
        )
    if ess < ESS_LIMIT:
        problems.append(f"importance sampling ESS = {ess:.0f} < {ESS_LIMIT:.0f}: draw more (--samples)")
    diagnostics = {
        "pareto_k": k_hat if math.isfinite(k_hat) else None,
        "ess": ess,
        "draws": samples,
        "zero_density": zero,
        "proposal": f"Student-t (df {df:g}) at the optimum with the Laplace covariance",
        "coordinates": ["log" if flag else "linear" for flag in logarithmic],
        "seconds": time.perf_counter() - started,
    }
    return Draws("importance", theta, weights, ess, 1, diagnostics, tuple(problems), not problems)


def nuts_sample(
    log_density: Callable[[Array], Array],
    mode: np.ndarray,
    precision: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    samples: int = NUTS_DRAWS,
    seed: int = 0,
    *,
    chains: int = CHAINS,
    warmup: int = WARMUP,
    max_tree_depth: int = MAX_TREE_DEPTH,
    names: Sequence[str] | None = None,
    block: int = BLOCK,
    progress: Callable[[int, int], None] | None = None,
) -> Draws:
    """NUTS (NumPyro) on the log density, whitened by the Laplace approximation.

    Parameters
    ----------
    log_density : log p(theta) [-] of one theta (d,), traceable by JAX and forward-mode
        differentiable (the gradient is taken by ``jvp`` s).
    mode, precision, lower, upper : as for :func:`importance_sample`.
    samples : the number of draws kept, over all chains (``ceil(samples / chains)`` each).
    seed : the seed of the chains.
    chains : chains, run together in one vectorised computation.
    warmup : warm-up iterations per chain (step size and diagonal mass matrix adaptation).
    max_tree_depth : NUTS tree depth at most.
    names : the unknowns' names, for the per-unknown diagnostics (default ``theta[i]``).
    block : iterations per compiled block; ``progress(done, total)`` is called after each.

    Returns
    -------
    :class:`Draws` with equal weights, the draws chain after chain, and the diagnostics ``chains``,
    ``warmup``, ``draws_per_chain``, ``draws`` (kept, all chains), ``divergences``, ``rhat``,
    ``ess_bulk`` and ``ess_tail`` (per unknown), ``rhat_max``, ``ess_bulk_min``, ``ess_tail_min``,
    ``step_size`` (per chain, after warm-up), ``leapfrog_steps`` (all chains, warm-up included),
    ``max_tree_depth_hits`` and ``seconds``.

    Notes
    -----
    Each chain starts at ``w`` drawn from a standard normal: a draw of the Laplace approximation
    about the optimum, dispersed as the posterior is (R-hat compares chains that started apart).
    """
    from numpyro.infer import NUTS

    started = time.perf_counter()
    lower_j, upper_j = jnp.asarray(lower, float), jnp.asarray(upper, float)
    centre, factor = laplace_unconstrained(mode, precision, lower, upper)
    centre_j, factor_j = jnp.asarray(centre), jnp.asarray(factor)
    dimension = centre.size
    names = list(names) if names is not None else [f"theta[{i}]" for i in range(dimension)]
    per_chain = -(-samples // chains)
    if per_chain < 4:
        raise ValueError(
            f"--samples = {samples}: NUTS needs at least 4 draws per chain ({chains} chains): split "
            "R-hat compares the halves of each chain"
        )

    def potential(w):
        u = centre_j + factor_j @ w
        value = log_density(constrain(u, lower_j, upper_j)) + log_jacobian(u, lower_j, upper_j)
        return -jnp.where(jnp.isnan(value), -jnp.inf, value)

    kernel = NUTS(
        potential_fn=potential,
        forward_mode_differentiation=True,
        max_tree_depth=max_tree_depth,
        dense_mass=False,
    )
    key_init, key_chains = jax.random.split(jax.random.PRNGKey(seed))
    start = jax.random.normal(key_init, (chains, dimension))
    state = kernel.init(jax.random.split(key_chains, chains), warmup, init_params=start)

    @jax.jit
    def run_block(state):
        def step(s, _):
            s = kernel.sample(s, (), {})
            return s, (s.z, s.diverging, s.num_steps)

        return jax.lax.scan(step, state, None, length=block)

    total = warmup + per_chain
    collected = []
    done = 0
    while done < total:
        state, out = run_block(state)
        collected.append(jax.device_get(out))
        done += block
        if progress is not None:
            progress(min(done, total), total)
    w, diverging, steps = (np.concatenate([c[k] for c in collected])[:total] for k in range(3))
    # (iterations, chains, ...) -> (chains, kept draws, ...)
    w_kept = np.swapaxes(w[warmup:], 0, 1)
    u = centre + w_kept @ factor.T
    theta = np.asarray(constrain(jnp.asarray(u), lower_j, upper_j))
    divergences = int(np.sum(diverging[warmup:]))
    depth_hits = int(np.sum(steps[warmup:] >= 2**max_tree_depth - 1))
    rhat = {name: _rhat(theta[:, :, i]) for i, name in enumerate(names)}
    ess_bulk = {name: _ess(theta[:, :, i], "bulk") for i, name in enumerate(names)}
    ess_tail = {name: _ess(theta[:, :, i], "tail") for i, name in enumerate(names)}
    problems = []
    high = [f"{n} {v:.3f}" for n, v in rhat.items() if not v <= RHAT_LIMIT]
    if high:
        problems.append(f"R-hat above {RHAT_LIMIT}: {', '.join(high)}; the chains have not mixed")
    low = [f"{n} {v:.0f}" for n, v in ess_bulk.items() if not v >= ESS_LIMIT]
    if low:
        problems.append(f"bulk ESS below {ESS_LIMIT:.0f}: {', '.join(low)}; draw more (--samples)")
    if divergences:
        problems.append(
            f"{divergences} divergent transitions after warm-up: the sampler met curvature it cannot "
            "follow, and the draws may miss part of the posterior"
        )
    warned = list(problems)
    if depth_hits:
        warned.append(f"{depth_hits} iterations reached the maximum tree depth {max_tree_depth} (efficiency)")
    step_size = np.asarray(state.adapt_state.step_size).reshape(-1)
    diagnostics = {
        "chains": chains,
        "warmup": warmup,
        "draws_per_chain": per_chain,
        "draws": chains * per_chain,
        "divergences": divergences,
        "rhat": rhat,
        "ess_bulk": ess_bulk,
        "ess_tail": ess_tail,
        "rhat_max": max(rhat.values()),
        "ess_bulk_min": min(ess_bulk.values()),
        "ess_tail_min": min(ess_tail.values()),
        "step_size": [float(s) for s in step_size],
        "leapfrog_steps": int(np.sum(steps)),
        "max_tree_depth_hits": depth_hits,
        "seconds": time.perf_counter() - started,
    }
    return Draws(
        "nuts",
        theta.reshape(-1, dimension),
        np.full(chains * per_chain, 1.0 / (chains * per_chain)),
        float(min(ess_bulk.values())),
        chains,
        diagnostics,
        tuple(warned),
        not problems,
    )


# --------------------------------------------------------------------------------------------------
# The posterior of a case


QUANTITIES = ("impact_speed", "delta_v", "pdof", "ees")
"""The per-vehicle quantities of :attr:`Posterior.vehicles` (SI; PDOF in rad)."""


@dataclasses.dataclass(frozen=True)
class Posterior:
    """The posterior of a case's unknowns and of each vehicle's impact quantities.

    Attributes
    ----------
    method : the sampler that gave the draws (``importance`` or ``nuts``).
    requested : the sampler asked for.
    fallback : why importance sampling gave way to NUTS, or None.
    draws : the draws (:class:`Draws`).
    unknowns : each unknown's :class:`Summary` [SI].
    vehicles : per vehicle id, a :class:`Summary` of each of :data:`QUANTITIES` (``ees`` only where
        both crush profiles are evidence) [SI; PDOF in rad].
    laplace : per vehicle id, the solve's Laplace :class:`~invrecon.inverse.result.Estimate` of the
        same quantities.
    values : per vehicle id, each quantity at every draw (in the order of ``draws.theta``).
    result : the solve (:func:`invrecon.inverse.solve_problem`) at whose optimum the samplers start.
    laplace_warnings : the Laplace approximation's identifiability warnings.
    """

    method: str
    requested: str
    fallback: str | None
    draws: Draws
    unknowns: dict[str, Summary]
    vehicles: dict[str, dict[str, Summary]]
    laplace: dict[str, dict[str, Estimate]]
    values: dict[str, dict[str, np.ndarray]]
    result: Result
    laplace_warnings: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """The final sampler's diagnostics are all good."""
        return self.draws.ok

    @property
    def warnings(self) -> tuple[str, ...]:
        """The fallback and the poor diagnostics, in words."""
        fallback = (f"importance sampling fell back to NUTS: {self.fallback}",) if self.fallback else ()
        return fallback + self.draws.warnings


def log_posterior(structure, known, evidence, theta: Array) -> Array:
    """``-0.5 * sum(r(theta)^2)``: the log posterior density of theta inside the bounds (+ const)."""
    r = residuals(structure, known, evidence, theta)
    return -0.5 * jnp.sum(r**2)


@partial(jax.jit, static_argnums=0)
def residual_jacobian(structure, known, evidence, theta: Array) -> Array:
    """d r / d theta [1/SI] of the weighted residuals at theta, in forward mode."""
    return forward_jacobian(lambda t: residuals(structure, known, evidence, t), theta)[1]


@partial(jax.jit, static_argnums=0)
def _impact_quantities(structure, known, evidence, thetas: Array):
    """Per row of ``thetas``: each slot's impact speed, delta-V [m/s], PDOF [rad] and EES [m/s]
    (EES as the solve computes it: ``sqrt(2 k E / m)``, k the stiffness scale, E the corrected
    crush energy of the profile; shapes (n, 2))."""

    def one(theta):
        p, impact = impact_at(structure, known, theta)
        ees = jnp.sqrt(2.0 * p["stiffness"] * evidence.crush_energy / p["mass"] + 1e-18)
        return p["speed"], impact.delta_v, impact.pdof, ees

    return jax.vmap(one)(thetas)


def laplace_invalid(problem: Problem, result: Result, jacobian: np.ndarray) -> str | None:
    """Why the Laplace approximation at the solve's optimum cannot be the importance proposal, or
    None where it can: the solve did not converge (no mode), an unknown is at a bound (the mode is
    not interior), or the evidence leaves a direction undetermined (a flat direction the normal
    would not cover)."""
    if not result.converged:
        return f"the solve did not converge ({result.message}): there is no optimum to approximate about"
    lower, upper = np.asarray(problem.lower), np.asarray(problem.upper)
    fraction = (np.asarray(result.theta) - lower) / (upper - lower)
    at_bound = [
        n for n, f in zip(problem.names, fraction, strict=True) if not BOUND_MARGIN < f < 1 - BOUND_MARGIN
    ]
    if at_bound:
        return f"{', '.join(at_bound)} at a bound: the Laplace approximation needs an interior optimum"
    scale = np.asarray(problem.scale)
    scaled = np.asarray(jacobian) * scale[None, :]
    smallest = float(np.linalg.eigvalsh(scaled.T @ scaled).min())
    if smallest < UNDETERMINED_CURVATURE:
        return (
            f"the evidence does not determine every unknown (scaled Hessian eigenvalue {smallest:.2e}): "
            "the Laplace approximation is flat there"
        )
    return None


def sample_posterior(
    problem: Problem,
    method: str = "importance",
    samples: int | None = None,
    seed: int = 0,
    *,
    result: Result | None = None,
    chains: int = CHAINS,
    warmup: int = WARMUP,
    progress: Callable[[str, int, int], None] | None = None,
) -> Posterior:
    """The posterior of a case's unknowns, by importance sampling (falling back to NUTS) or NUTS.

    Parameters
    ----------
    problem : the inverse problem (:func:`invrecon.inverse.build_problem`).
    method : ``importance`` (the default: PSIS from the Laplace approximation, NUTS where that is not
        valid or k-hat > :data:`PARETO_K_LIMIT`) or ``nuts``.
    samples : draws (over all chains for NUTS); default :data:`IMPORTANCE_DRAWS` or
        :data:`NUTS_DRAWS`.
    seed : the seed of the draws.
    result : the solve at whose optimum the samplers start; solved here when None.
    chains, warmup : NUTS chains and warm-up iterations per chain.
    progress : called as ``progress(stage, done, total)``, stage ``importance`` or ``nuts``.

    Raises
    ------
    ValueError
        For an unknown method or fewer than 2 draws.
    """
    if method not in METHODS:
        raise ValueError(f"--method = {method!r}: use one of {', '.join(METHODS)}")
    if samples is not None and samples < 2:
        raise ValueError(f"--samples = {samples}: at least 2 draws are needed")
    if result is None:
        from invrecon.inverse import solve_problem

        result = solve_problem(problem)
    structure, known, evidence = problem.structure, problem.known, problem.evidence
    mode = np.asarray(result.theta, float)
    # The solve's own Jacobian at its optimum (its intervals' one) where it has one, so that no other
    # program runs the spin-outs there.
    jacobian = result.jacobian
    if jacobian is None:
        jacobian = exported_call(residual_jacobian, (structure,), known, evidence, jnp.asarray(mode))
    jacobian = np.asarray(jacobian)
    _, laplace_warnings = laplace_covariance(problem, jacobian)
    precision = jacobian.T @ jacobian
    lower, upper = np.asarray(problem.lower), np.asarray(problem.upper)

    def stage(name):
        return None if progress is None else partial(progress, name)

    fallback = None
    draws = None
    if method == "importance":
        fallback = laplace_invalid(problem, result, jacobian)
        if fallback is None:
            draws = importance_sample(
                lambda thetas: (
                    -np.asarray(
                        exported_call(objective_batch, (structure,), known, evidence, jnp.asarray(thetas))
                    )
                ),
                mode,
                precision,
                lower,
                upper,
                IMPORTANCE_DRAWS if samples is None else samples,
                seed,
                progress=stage("importance"),
            )
            k_hat = draws.diagnostics["pareto_k"]
            if k_hat is None or k_hat > PARETO_K_LIMIT:
                fallback = draws.warnings[0]
    if draws is None or fallback is not None:
        draws = nuts_sample(
            partial(log_posterior, structure, known, evidence),
            mode,
            precision,
            lower,
            upper,
            NUTS_DRAWS if samples is None else samples,
            seed,
            chains=chains,
            warmup=warmup,
            names=problem.names,
            progress=stage("nuts"),
        )
    unknowns = {name: summarise(draws.theta[:, i], draws) for i, name in enumerate(problem.names)}
    vehicles, laplace, values = _vehicle_summaries(problem, result, draws)
    return Posterior(
        method=draws.method,
        requested=method,
        fallback=fallback,
        draws=draws,
        unknowns=unknowns,
        vehicles=vehicles,
        laplace=laplace,
        values=values,
        result=result,
        laplace_warnings=tuple(laplace_warnings),
    )


def _vehicle_summaries(problem: Problem, result: Result, draws: Draws):
    """Each moving vehicle's posterior summaries of :data:`QUANTITIES`, their Laplace estimates and
    their values at the draws."""
    values, laplace = impact_values(problem, result, draws.theta)
    vehicles = {vid: {name: summarise(v, draws) for name, v in q.items()} for vid, q in values.items()}
    return vehicles, laplace, values


def impact_values(problem: Problem, result: Result, thetas: np.ndarray):
    """Each moving vehicle's :data:`QUANTITIES` at every row of ``thetas`` (PDOF unwrapped about the
    solve's value, so that values on either side of +-180 deg do not split), and the solve's Laplace
    estimates of the same quantities: two dicts keyed by vehicle id, then by quantity."""
    size = 1024
    thetas = np.asarray(thetas, float).reshape(-1, len(problem.names))
    parts = []
    for first in range(0, len(thetas), size):
        rows = thetas[first : first + size]
        padded = np.concatenate([rows, np.repeat(rows[:1], size - len(rows), axis=0)])
        out = _impact_quantities(problem.structure, problem.known, problem.evidence, jnp.asarray(padded))
        parts.append([np.asarray(a)[: len(rows)] for a in out])
    empty = np.zeros((0, 2))
    speed, delta_v, pdof, ees = (np.concatenate([p[k] for p in parts]) if parts else empty for k in range(4))
    values, laplace = {}, {}
    for slot, vid in problem.moving:
        solved = result.vehicles[vid]
        centre = solved.pdof.value
        unwrapped = centre + np.remainder(pdof[:, slot] - centre + math.pi, 2.0 * math.pi) - math.pi
        quantities = {"impact_speed": speed[:, slot], "delta_v": delta_v[:, slot], "pdof": unwrapped}
        estimates = {"impact_speed": solved.impact_speed, "delta_v": solved.delta_v, "pdof": solved.pdof}
        if problem.crush_available and solved.ees is not None:
            quantities["ees"] = ees[:, slot]
            estimates["ees"] = solved.ees
        values[vid] = quantities
        laplace[vid] = estimates
    return values, laplace
