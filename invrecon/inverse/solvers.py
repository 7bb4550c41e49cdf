"""Solver of the inverse problem: optax + Levenberg-Marquardt (pure, vmappable).

It minimises the negative log posterior ``0.5 * sum(r(theta)^2)`` of
:func:`invrecon.inverse.problem.residuals`, inside the unknowns' bounds. Derivatives are JAX's, in
forward mode: the Jacobian of the residual vector is one ``jvp`` per unknown, batched with ``vmap``
(the trajectory's ``while_loop`` is forward-mode differentiable; the unknowns and residuals are few).

:func:`least_squares` is a pure function of (evidence, start): :data:`ADAM_STEPS` Adam step (optax) on
the scaled unknowns, then a projected Levenberg-Marquardt loop (``lax.while_loop``) with Nielsen's
damping update. It can be ``vmap``ped over starting points (multi-start) and over evidence sets
(Monte Carlo, the coverage test) and runs unchanged on a GPU.
:func:`invrecon.inverse.casadi_solver.solve_casadi` hands the same objective and its exact gradient to
IPOPT through a ``casadi.Callback`` (with the Gauss-Newton Hessian ``J^T J``); the physics exists once.

References
----------
K. Levenberg (1944), D. W. Marquardt (1963); H. B. Nielsen, "Damping parameter in Marquardt's method",
IMM-REP-1999-05 (the gain-ratio update); Nocedal and Wright, "Numerical Optimization", ch. 10.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax
from jax import Array

from invrecon.inverse.export_cache import exported_call
from invrecon.inverse.problem import Evidence, Known, Problem, Structure, residuals

ADAM_STEPS = 1
"""Adam steps before Levenberg-Marquardt (each costs one residual-and-Jacobian evaluation; more
than one moves a good start about and costs Levenberg-Marquardt iterations afterwards)."""

ADAM_LEARNING_RATE = 0.05
"""Adam step size on the scaled unknowns (one unit = the unknown's typical uncertainty)."""

COST_TOLERANCE = 1e-6
"""Converged when an accepted step lowers the objective by less than this fraction (plus 1e-12)."""

STEP_TOLERANCE = 1e-5
"""Converged when the scaled step is below this size (the unknowns are scaled by their prior
uncertainty, so 1e-5 of a standard deviation)."""

GRADIENT_TOLERANCE = 1e-5
"""Converged when the largest projected, scaled gradient component is below this."""

EDM_TOLERANCE = 1e-4
"""Converged when the estimated distance to the minimum, EDM = g^T (J^T J)^-1 g / 2 (the decrease of
the objective a full Gauss-Newton step predicts), is below this. MINUIT's MIGRAD criterion
EDM < 0.002 * tolerance * UP with its default tolerance 0.1 and UP = 0.5 for a negative log
posterior: the unknowns are then within about sqrt(2 EDM) = 0.014 standard deviations of the
optimum. The trajectories' fixed steps make the objective slightly rough at that scale, where the
other criteria would go on chasing improvements of 1e-3 in the objective."""


class LeastSquaresResult(NamedTuple):
    """Result of :func:`least_squares` (arrays; batched under ``vmap``).

    Attributes
    ----------
    theta : [SI] the unknowns at the optimum.
    objective : [-] 0.5 * sum(r^2) there.
    residuals : [-] the weighted residuals there.
    jacobian : [1/SI] d r / d theta there.
    iterations : Levenberg-Marquardt iterations.
    evaluations : residual-and-Jacobian evaluations (each one forward pass plus one tangent per
        unknown): at the start and at each accepted point (under ``vmap``, at every trial).
    converged : whether a tolerance (cost, step, gradient or EDM) was met before the iteration limit.
    residual_evaluations : evaluations of the residuals alone (the rejected trials).
    """

    theta: Array
    objective: Array
    residuals: Array
    jacobian: Array
    iterations: Array
    evaluations: Array
    converged: Array
    residual_evaluations: Array


def residuals_and_jacobian(fun, x: Array) -> tuple[Array, Array]:
    """r(x) and its Jacobian, in forward mode: one ``jvp`` per column, batched by ``vmap``."""
    basis = jnp.eye(x.shape[0], dtype=x.dtype)
    values, columns = jax.vmap(lambda v: jax.jvp(fun, (x,), (v,)))(basis)
    return values[0], columns.T


def _distance_to_minimum(gradient: Array, J: Array) -> Array:
    """EDM = g^T (J^T J)^-1 g / 2 (see :data:`EDM_TOLERANCE`); large where J^T J is singular."""
    A = J.T @ J
    ridge = 1e-12 * jnp.max(jnp.diag(A)) + 1e-30
    edm = 0.5 * gradient @ jnp.linalg.solve(A + ridge * jnp.eye(A.shape[0]), gradient)
    return jnp.where(jnp.isfinite(edm), edm, jnp.inf)


def _finite_cost(r: Array) -> Array:
    cost = 0.5 * jnp.sum(r**2)
    return jnp.where(jnp.isfinite(cost), cost, jnp.inf)


def least_squares(
    structure: Structure,
    known: Known,
    evidence: Evidence,
    start: Array,
    lower: Array,
    upper: Array,
    scale: Array,
    max_iterations: int | Array = 60,
    adam_steps: int = ADAM_STEPS,
) -> LeastSquaresResult:
    """Minimise 0.5 |r(theta)|^2 inside [lower, upper]: Adam (optax), then Levenberg-Marquardt.

    A pure function of the evidence, the start and ``max_iterations`` (``structure`` and
    ``adam_steps`` are static): ``jit`` it with those static and ``vmap`` it over ``evidence`` and/or
    ``start``.

    Parameters
    ----------
    structure, known, evidence : the problem (:mod:`invrecon.inverse.problem`).
    start : [SI] the starting unknowns.
    lower, upper : [SI] bounds.
    scale : [SI] typical size of each unknown's uncertainty; the search runs on theta / scale.
    max_iterations : Levenberg-Marquardt iterations at most.
    adam_steps : Adam steps first (0 for none).

    Returns
    -------
    :class:`LeastSquaresResult`.

    Notes
    -----
    With ``z = theta / scale`` and the Jacobian ``J`` of r in z, each iteration solves

    .. math:: (J^T J + \\lambda\\,\\mathrm{diag}(J^T J))\\,\\delta = -J^T r

    (Marquardt's scaling), projects ``z + delta`` onto the bounds and accepts it when the gain ratio
    ``rho`` = actual / predicted reduction is positive; then ``lambda *= max(1/3, 1 - (2 rho - 1)^3)``,
    else ``lambda *= nu``, ``nu *= 2`` (Nielsen). Non-finite residuals reject the step. A trial costs
    one residual evaluation; the Jacobian is evaluated only where a trial is accepted (``lax.cond``;
    under ``vmap`` both branches run, so a batch evaluates it at every trial).
    """
    lo, hi = lower / scale, upper / scale
    optimiser = optax.adam(ADAM_LEARNING_RATE)

    def fun(z):
        return residuals(structure, known, evidence, z * scale)

    z0 = jnp.clip(start / scale, lo, hi)
    n_r = jax.eval_shape(fun, z0).shape[0]
    state = _LMState(
        z=z0,
        r=jnp.zeros(n_r),
        J=jnp.zeros((n_r, z0.shape[0])),
        cost=jnp.asarray(jnp.inf),
        trial=z0,
        predicted=jnp.asarray(0.0),
        opt_state=optimiser.init(z0),
        damping=jnp.asarray(1e-3),
        nu=jnp.asarray(2.0),
        passes=jnp.asarray(0),
        jacobians=jnp.asarray(0),
        done=jnp.asarray(False),
        converged=jnp.asarray(False),
    )
    limit = 1 + adam_steps + max_iterations

    def cond(s: _LMState):
        return ~s.done & (s.passes < limit)

    def body(s: _LMState):
        # One residual evaluation per pass: the start, then the Adam steps (optax; keep the best
        # point), then Levenberg-Marquardt trials (accepted by the gain ratio). The Jacobian only
        # where the point is accepted.
        r_t = fun(s.trial)
        c_t = _finite_cost(r_t)
        in_lm = s.passes > adam_steps
        rho = (s.cost - c_t) / jnp.maximum(s.predicted, 1e-300)
        lm_accept = jnp.isfinite(c_t) & (c_t < s.cost) & (rho > 0)
        accept = jnp.where(in_lm, lm_accept, c_t < s.cost)
        J = jax.lax.cond(accept, lambda: residuals_and_jacobian(fun, s.trial)[1], lambda: s.J)
        z, r, cost = (jnp.where(accept, new, old) for new, old in ((s.trial, s.z), (r_t, s.r), (c_t, s.cost)))
        damping, nu = _nielsen_damping(s.damping, s.nu, rho, in_lm, lm_accept)

        gradient = J.T @ r
        updates, opt_state = optimiser.update(gradient, s.opt_state, z)
        adam_next = jnp.clip(optax.apply_updates(z, updates), lo, hi)
        lm_next, predicted = _marquardt_step(z, r, J, damping, lo, hi)
        next_is_adam = s.passes + 1 <= adam_steps
        trial = jnp.where(next_is_adam, adam_next, lm_next)

        free_gradient = jnp.where(((z <= lo) & (gradient > 0)) | ((z >= hi) & (gradient < 0)), 0.0, gradient)
        flat = jnp.max(jnp.abs(free_gradient)) <= GRADIENT_TOLERANCE * (1.0 + cost)
        near = in_lm & (_distance_to_minimum(free_gradient, J) <= EDM_TOLERANCE)
        small_cost = in_lm & lm_accept & (s.cost - c_t <= COST_TOLERANCE * s.cost + 1e-12)
        small_step = jnp.max(jnp.abs(trial - z)) <= STEP_TOLERANCE * (1.0 + jnp.max(jnp.abs(z)))
        converged = ~next_is_adam & (flat | small_cost | small_step | near)
        stuck = damping > 1e12
        return _LMState(
            z,
            r,
            J,
            cost,
            trial,
            predicted,
            opt_state,
            damping,
            nu,
            s.passes + 1,
            s.jacobians + accept.astype(s.jacobians.dtype),
            converged | stuck,
            converged & ~stuck,
        )

    state = jax.lax.while_loop(cond, body, state)
    return LeastSquaresResult(
        theta=state.z * scale,
        objective=state.cost,
        residuals=state.r,
        jacobian=state.J / scale[None, :],
        iterations=jnp.maximum(state.passes - 1 - adam_steps, 0),
        evaluations=state.jacobians,
        converged=state.converged,
        residual_evaluations=state.passes - state.jacobians,
    )


class _LMState(NamedTuple):
    """The loop state of :func:`least_squares` (scaled unknowns z)."""

    z: Array
    r: Array
    J: Array
    cost: Array
    trial: Array
    predicted: Array
    opt_state: optax.OptState
    damping: Array
    nu: Array
    passes: Array
    jacobians: Array
    done: Array
    converged: Array


def _marquardt_step(z, r, J, damping, lo, hi):
    """The projected Levenberg-Marquardt trial point and the reduction of the cost it predicts:
    (J^T J + lambda diag(J^T J)) delta = -J^T r, z + delta clipped to [lo, hi]."""
    g = J.T @ r
    A = J.T @ J
    diagonal = jnp.maximum(jnp.diag(A), 1e-12 * jnp.max(jnp.diag(A)) + 1e-30)
    step = jnp.clip(z + jnp.linalg.solve(A + damping * jnp.diag(diagonal), -g), lo, hi) - z
    return z + step, -(g @ step + 0.5 * step @ A @ step)


def _nielsen_damping(damping, nu, rho, in_lm, accepted):
    """Nielsen's update: lambda *= max(1/3, 1 - (2 rho - 1)^3) on an accepted step, else lambda *= nu
    and nu doubles; unchanged during the Adam steps."""
    updated = jnp.where(
        accepted, damping * jnp.maximum(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), damping * nu
    )
    return jnp.where(in_lm, updated, damping), jnp.where(in_lm & ~accepted, 2.0 * nu, 2.0)


@partial(jax.jit, static_argnames=("structure", "max_iterations", "adam_steps"))
def least_squares_batch(
    structure, known, evidence, starts, lower, upper, scale, max_iterations=60, adam_steps=ADAM_STEPS
):
    """:func:`least_squares` vmapped over a batch of evidence sets and starts (leading axis of both)."""
    run = partial(least_squares, structure, max_iterations=max_iterations, adam_steps=adam_steps)
    return jax.vmap(lambda e, s: run(known, e, s, lower, upper, scale))(evidence, starts)


@partial(jax.jit, static_argnames=("structure", "adam_steps"))
def least_squares_jit(
    structure, known, evidence, start, lower, upper, scale, max_iterations, adam_steps=ADAM_STEPS
):
    """:func:`least_squares` compiled for one start (``max_iterations`` is traced: one compilation)."""
    return least_squares(structure, known, evidence, start, lower, upper, scale, max_iterations, adam_steps)


def solve_starts(problem: Problem, starts: Array, max_iterations: Sequence[int]) -> LeastSquaresResult:
    """Solve from each row of ``starts`` on its own, in parallel threads; the results stacked.

    Unbatched, a rejected trial costs one residual evaluation (under ``vmap`` the Jacobian would be
    evaluated at every trial), and on a CPU each call runs on its calling thread, so that one thread
    per core solves that many starts at once. ``max_iterations[k]`` caps start ``k``.
    """

    def run(k: int) -> LeastSquaresResult:
        return exported_call(
            least_squares_jit,
            (problem.structure,),
            problem.known,
            problem.evidence,
            jnp.asarray(starts[k]),
            problem.lower,
            problem.upper,
            problem.scale,
            jnp.asarray(max_iterations[k]),
        )

    with ThreadPoolExecutor(max_workers=max(1, min(len(starts), os.cpu_count() or 1))) as pool:
        results = list(pool.map(lambda k: jax.block_until_ready(run(k)), range(len(starts))))
    return jax.tree_util.tree_map(lambda *leaves: jnp.stack(leaves), *results)


@partial(jax.jit, static_argnames=("structure",))
def objective_batch(structure: Structure, known: Known, evidence: Evidence, thetas: Array) -> Array:
    """0.5 |r|^2 at each row of ``thetas`` (residuals only; inf where they are not finite)."""
    return jax.vmap(lambda theta: _finite_cost(residuals(structure, known, evidence, theta)))(thetas)


def broadcast_evidence(evidence: Evidence, count: int) -> Evidence:
    """The same evidence repeated ``count`` times along a new leading axis."""
    return jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (count, *jnp.shape(a))), evidence)


def multi_start(
    problem: Problem,
    starts: Array,
    evidence: Evidence | None = None,
    max_iterations: int | None = None,
) -> LeastSquaresResult:
    """Solve from each row of ``starts`` (one compiled, vmapped call); the batch of results.

    ``max_iterations`` defaults to the case's ``solve.max_iterations``.
    """
    evidence = problem.evidence if evidence is None else evidence
    batch = broadcast_evidence(evidence, starts.shape[0])
    return least_squares_batch(
        problem.structure,
        problem.known,
        batch,
        starts,
        problem.lower,
        problem.upper,
        problem.scale,
        max_iterations=problem.case.solve.max_iterations if max_iterations is None else max_iterations,
    )
