"""Solver of the inverse problem: optax + Levenberg-Marquardt (pure, vmappable).

It minimises the negative log posterior ``0.5 * sum(r(theta)^2)`` of
:func:`invrecon.inverse.problem.residuals`, inside the unknowns' bounds. The search's Jacobian is
forward differences along the spin-outs' steps (:func:`difference_jacobian`: the runs at the
perturbed unknowns take the steps of the run at the point, as forward mode holds them), where the
problem simulates spin-outs, and JAX's forward mode otherwise (one ``jvp`` per unknown, batched with
``vmap``). The search ends with the residuals, their Jacobian and the rest states at its optimum,
which the intervals use (:mod:`invrecon.inverse.result`).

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

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from typing import TYPE_CHECKING, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from invrecon.autodiff import forward_jacobian
from invrecon.config import solve_threads
from invrecon.inverse.export_cache import exported_call
from invrecon.inverse.problem import (
    Evidence,
    Known,
    Problem,
    Structure,
    predict,
    residual_count,
    residuals,
    residuals_each,
    residuals_following,
    residuals_from_prediction,
)

if TYPE_CHECKING:
    import optax

ADAM_STEPS = 1
"""Adam steps before Levenberg-Marquardt (each costs one residual-and-Jacobian evaluation; more
than one moves a good start about and costs Levenberg-Marquardt iterations afterwards)."""

DIFFERENCE_STEP = 1e-8
"""Forward-difference step of the search's Jacobian (:func:`difference_jacobian`), relative to
``1 + |z|`` on the unknowns scaled by their typical uncertainty. The differences' error falls in
proportion to it down to this step on the intersection case (1e-3 of the largest entry of each
column at 1e-5, 1e-6 at 1e-8), where the rounding of the residuals (about 1e-13) is still far
below."""

ADAM_LEARNING_RATE = 0.05
"""Adam step size on the scaled unknowns (one unit = the unknown's typical uncertainty)."""

COST_TOLERANCE = 1e-6
"""The cost has stalled when :data:`STALL_STEPS` accepted steps in a row each lower the objective by
less than this fraction of it (plus 1e-12); converged where that happens near a stationary point
(:data:`STATIONARY_EDM`)."""

STALL_STEPS = 2
"""Accepted steps in a row with a decrease below :data:`COST_TOLERANCE` that make a stalled cost."""

STEP_TOLERANCE = 1e-5
"""Converged near a stationary point (:data:`STATIONARY_EDM`) when the next scaled step is below
this size relative to ``1 + max |z|`` (the unknowns are scaled by their prior uncertainty, so about
1e-5 of a standard deviation times the largest scaled unknown)."""

GRADIENT_TOLERANCE = 1e-5
"""Converged when the largest projected, scaled gradient component is below this times
``1 + objective``."""

STATIONARY_EDM = 1e-2
"""A point is near a stationary point when its EDM (:data:`EDM_TOLERANCE`) is below this times
``1 + objective``: a full Gauss-Newton step would lower the objective by less than that. The
objective has bumps at small scales (smooth waves of about a tenth of an sd, docs/trajectory.md), and
they grow with the residuals (a jump ``d`` of each weighted residual moves the objective by about
``|r| d``): about 1e-3 where the model fits the evidence, up to 0.08 where the residuals are 3 to 4
sd (docs/inverse.md). There the smooth model of the objective that the Jacobian gives does not hold
beyond that scale, and a search that follows it stalls on a bump of the objective. Only near a
stationary point do a stalled cost, a vanishing step or a streak of rejected steps count as
convergence; the unknowns are then within about sqrt(2 EDM) standard deviations (0.14 for an
objective near 0) of the optimum of the local quadratic model."""

MAX_DAMPING = 1e12
"""Damping beyond which the search stops (a streak of rejected trials): converged where the point
is near a stationary point (:data:`STATIONARY_EDM`), else not converged."""

STOP_REASONS = (
    "iteration limit reached",
    "projected gradient below its tolerance",
    "distance to the minimum (EDM) below its tolerance",
    "step below its tolerance near a stationary point",
    "cost stalled near a stationary point",
    "no step lowers the objective near a stationary point",
    "no step lowers the objective away from a stationary point",
    "the residuals are not finite at the start",
)
"""Why :func:`least_squares` stopped (``LeastSquaresResult.stop`` indexes this): 1 to 5 are
convergence; 0 (the iteration limit), 6 and 7 are not."""

EDM_TOLERANCE = 1e-4
"""Converged when the estimated distance to the minimum, EDM = g^T (J^T J)^-1 g / 2 (the decrease of
the objective a full Gauss-Newton step predicts), is below this times ``1 + objective``. MINUIT's
MIGRAD criterion EDM < 0.002 * tolerance * UP with its default tolerance 0.1 and UP = 0.5 for a
negative log posterior: the unknowns are then within about sqrt(2 EDM) = 0.014 standard deviations
of the optimum. The objective is slightly rough at that scale, where the other criteria would go on
chasing improvements of 1e-3 in the objective; the roughness grows with the residuals
(:data:`STATIONARY_EDM`), hence the factor: at an objective of 3, jumps of 3e-4 (with the stop at the
end of a step) stopped searches at an EDM of 1.5e-4 to 3.5e-4 (the coverage study, docs/inverse.md)."""


class LeastSquaresResult(NamedTuple):
    """Result of :func:`least_squares` (arrays; batched under ``vmap``).

    Attributes
    ----------
    theta : [SI] the unknowns at the optimum.
    objective : [-] 0.5 * sum(r^2) there.
    residuals : [-] the weighted residuals there.
    jacobian : [1/SI] d r / d theta there, as the search used it (:func:`difference_jacobian`
        where the problem simulates spin-outs, else forward mode's).
    iterations : Levenberg-Marquardt iterations.
    evaluations : residual-and-Jacobian evaluations (one batch of n + 1 runs, or one forward pass
        plus one tangent per unknown): at every trial where the problem simulates spin-outs, else
        at the start and at each accepted point (under ``vmap``, at every trial).
    converged : whether a stopping rule of convergence was met before the iteration limit (gradient,
        EDM, or near a stationary point a small step or a stalled cost; :data:`STOP_REASONS`).
    residual_evaluations : evaluations of the residuals alone (the rejected trials of a problem
        without spin-outs).
    edm : [-] the estimated distance to the minimum, g^T (J^T J)^-1 g / 2, at the last point (on
        the unknowns not held at a bound).
    stop : index into :data:`STOP_REASONS`: why the search stopped.
    rest : [m, m, rad] each vehicle's predicted rest (x, y, heading) there, (2, 3) (its separation
        state where the problem simulates no spin-out).
    stopped : whether each vehicle came to rest within the simulation's time limit there, (2,).
    """

    theta: Array
    objective: Array
    residuals: Array
    jacobian: Array
    iterations: Array
    evaluations: Array
    converged: Array
    residual_evaluations: Array
    edm: Array
    stop: Array
    rest: Array
    stopped: Array


def residuals_and_jacobian(fun, x: Array) -> tuple[Array, Array]:
    """r(x) and its Jacobian, in forward mode: one ``jvp`` per column
    (:func:`invrecon.autodiff.forward_jacobian`)."""
    return forward_jacobian(fun, x)


def difference_jacobian(
    structure: Structure, known: Known, evidence: Evidence, z: Array, scale: Array, hi: Array
) -> tuple[Array, Array, Array, Array]:
    """r and d r / d z at the scaled unknowns ``z`` (theta = z * scale), the derivative by forward
    differences along the spin-outs' steps at z: one batch of n + 1 runs in one loop, where the runs
    at ``z + h_k e_k`` take the steps of the run at z
    (:func:`invrecon.inverse.problem.residuals_following`); then the rest states at z, (2, 3), and
    whether each vehicle stopped, (2,).

    Holding the steps is what forward mode does too, so the differences converge to the forward-mode
    Jacobian (relative error about :data:`DIFFERENCE_STEP` times the curvature: 1e-6 on the
    intersection case, ``tests/test_solve.py``), without the kinks that a separate stop of each run
    would put in them, at a quarter to a seventh of its cost (``benchmarks/jacobian.py``). The
    batch's first run is the point itself, whose residuals are the first result: in a batch whose
    cost is mostly the loop's steps, the residuals and the Jacobian together cost little more than
    the residuals alone (the search evaluates both at every trial). The step
    ``h_k = DIFFERENCE_STEP (1 + |z_k|)`` goes down where it would pass the upper bound ``hi``.
    """
    h = DIFFERENCE_STEP * (1.0 + jnp.abs(z))
    h = jnp.where(z + h > hi, -h, h)
    runs = jnp.concatenate([z[None, :], z[None, :] + jnp.diag(h)]) * scale[None, :]
    r, prediction = residuals_following(structure, known, evidence, runs)
    return r[0], ((r[1:] - r[0]) / h[:, None]).T, prediction.rest[0], prediction.stopped[0]


def search_point(
    structure: Structure, known: Known, evidence: Evidence, z: Array, scale: Array, hi: Array
) -> tuple[Array, Array | None, Array, Array]:
    """What one trial of the search evaluates at the scaled unknowns ``z``: r(z), d r / d z where the
    problem simulates spin-outs (else None), and the rest states and whether each vehicle stopped.

    Spin-outs make the forward-mode Jacobian about 15 residual evaluations; differences along their
    steps cost about 2 and give the residuals too (:func:`difference_jacobian`), so each trial gets
    both from one loop of spin-outs, the only one in the compiled search. Without spin-outs the
    Jacobian is cheap, and taken in forward mode where it is needed."""
    if structure.trajectories:
        return difference_jacobian(structure, known, evidence, z, scale, hi)
    theta = z * scale
    prediction = predict(structure, known, theta)
    r = residuals_from_prediction(structure, evidence, theta, prediction)
    return r, None, prediction.rest, prediction.stopped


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
    max_iterations : Levenberg-Marquardt iterations at most (``-adam_steps`` stops the search after
        its first pass, which evaluates the start: :func:`start_objectives`).
    adam_steps : Adam steps first (0 for none).

    Returns
    -------
    :class:`LeastSquaresResult`.

    Notes
    -----
    With ``z = theta / scale`` and the Jacobian ``J`` of r in z, each iteration solves

    .. math:: (J^T J + \\lambda\\,\\mathrm{diag}(J^T J))\\,\\delta = -J^T r

    (Marquardt's scaling) for the free unknowns: one at a bound that the gradient ``g = J^T r``
    pushes outwards is held there (the active set; solving for it too and clipping afterwards can
    turn the step uphill, and the search would zig-zag along the bound). It projects ``z + delta``
    onto the bounds and accepts it when the gain ratio ``rho`` = actual / predicted reduction is
    positive; then ``lambda *= max(1/3, 1 - (2 rho - 1)^3)``, else ``lambda *= nu``, ``nu *= 2``
    (Nielsen). Non-finite residuals reject the step. Where the problem simulates spin-outs, a trial
    costs one batch of n + 1 runs, which gives the residuals and the Jacobian
    (:func:`difference_jacobian`); most trials are accepted, and one loop of spin-outs in the program
    compiles in less time than two. Otherwise a trial costs one residual evaluation, and the
    Jacobian is evaluated only where a trial is accepted (``lax.cond``; under ``vmap`` both branches
    run, so a batch evaluates it at every trial).

    It stops, converged, on stationarity alone, never on the size of the residuals (evidence that
    the model cannot fit exactly leaves them large at the optimum): the largest free, scaled gradient
    component below :data:`GRADIENT_TOLERANCE` ``(1 + cost)``; the EDM ``g^T (J^T J)^-1 g / 2`` on
    the free unknowns below :data:`EDM_TOLERANCE` ``(1 + cost)``; or, near a stationary point (EDM below
    :data:`STATIONARY_EDM` ``(1 + cost)``), a next step below :data:`STEP_TOLERANCE`, a cost that
    stalled (:data:`STALL_STEPS` accepted steps in a row each below :data:`COST_TOLERANCE`) or the
    damping beyond :data:`MAX_DAMPING` (no step lowers the objective: a step of the time-stepped
    objective). It stops without converging at ``max_iterations``, or where the damping passes
    :data:`MAX_DAMPING` away from a stationary point. ``stop`` says which (:data:`STOP_REASONS`).
    """
    # Imported where the search is traced: a warm process reads the compiled search back and never
    # needs optax (its import takes 0.1 to 0.16 s).
    import optax

    lo, hi = lower / scale, upper / scale
    optimiser = optax.adam(ADAM_LEARNING_RATE)

    def fun(z):
        return residuals(structure, known, evidence, z * scale)

    def jacobian_at(z, accept, J_z, J):
        if J_z is not None:
            return jnp.where(accept, J_z, J)
        return jax.lax.cond(accept, lambda: residuals_and_jacobian(fun, z)[1], lambda: J)

    z0 = jnp.clip(start / scale, lo, hi)
    n_r = residual_count(z0.shape[0])
    state = _LMState(
        z=z0,
        r=jnp.zeros(n_r),
        J=jnp.zeros((n_r, z0.shape[0])),
        rest=jnp.zeros((2, 3)),
        stopped=jnp.zeros(2, dtype=bool),
        cost=jnp.asarray(jnp.inf),
        trial=z0,
        predicted=jnp.asarray(0.0),
        opt_state=optimiser.init(z0),
        damping=jnp.asarray(1e-3),
        nu=jnp.asarray(2.0),
        passes=jnp.asarray(0),
        jacobians=jnp.asarray(0),
        edm=jnp.asarray(jnp.inf),
        stalls=jnp.asarray(0),
        stop=jnp.asarray(0),
        done=jnp.asarray(False),
    )
    limit = 1 + adam_steps + max_iterations

    def cond(s: _LMState):
        return ~s.done & (s.passes < limit)

    def body(s: _LMState):
        # One evaluation per pass: the start, then the Adam steps (optax; keep the best point), then
        # Levenberg-Marquardt trials (accepted by the gain ratio). The Jacobian comes with the
        # residuals where the problem simulates spin-outs; otherwise it is taken only where the
        # point is accepted.
        r_t, J_t, rest_t, stopped_t = search_point(structure, known, evidence, s.trial, scale, hi)
        c_t = _finite_cost(r_t)
        in_lm = s.passes > adam_steps
        rho = (s.cost - c_t) / jnp.maximum(s.predicted, 1e-300)
        lm_accept = jnp.isfinite(c_t) & (c_t < s.cost) & (rho > 0)
        accept = jnp.where(in_lm, lm_accept, c_t < s.cost)
        J = jacobian_at(s.trial, accept, J_t, s.J)
        z, r, cost, rest, stopped = (
            jnp.where(accept, new, old)
            for new, old in (
                (s.trial, s.z),
                (r_t, s.r),
                (c_t, s.cost),
                (rest_t, s.rest),
                (stopped_t, s.stopped),
            )
        )
        damping, nu = _nielsen_damping(s.damping, s.nu, rho, in_lm, lm_accept)

        gradient = J.T @ r
        # Unknowns at a bound that the gradient pushes outwards are held there (the active set).
        free = ~(((z <= lo) & (gradient > 0)) | ((z >= hi) & (gradient < 0)))
        free_gradient = jnp.where(free, gradient, 0.0)
        updates, opt_state = optimiser.update(gradient, s.opt_state, z)
        adam_next = jnp.clip(optax.apply_updates(z, updates), lo, hi)
        lm_next, predicted = _marquardt_step(z, gradient, J, damping, free, lo, hi)
        next_is_adam = s.passes + 1 <= adam_steps
        trial = jnp.where(next_is_adam, adam_next, lm_next)

        edm = _distance_to_minimum(free_gradient, jnp.where(free[None, :], J, 0.0))
        stationary = in_lm & (edm <= STATIONARY_EDM * (1.0 + cost))
        flat = jnp.max(jnp.abs(free_gradient)) <= GRADIENT_TOLERANCE * (1.0 + cost)
        near = in_lm & (edm <= EDM_TOLERANCE * (1.0 + cost))
        small_step = jnp.max(jnp.abs(trial - z)) <= STEP_TOLERANCE * (1.0 + jnp.max(jnp.abs(z)))
        small_decrease = s.cost - c_t <= COST_TOLERANCE * s.cost + 1e-12
        stalls = jnp.where(in_lm & lm_accept, jnp.where(small_decrease, s.stalls + 1, 0), s.stalls)
        stalled = stalls >= STALL_STEPS
        stuck = damping > MAX_DAMPING
        finite = jnp.isfinite(cost)
        stop = jnp.select(
            [
                ~finite,
                flat,
                near,
                stationary & small_step,
                stationary & stalled,
                stuck & stationary,
                stuck,
            ],
            [7, 1, 2, 3, 4, 5, 6],
            0,
        )
        return _LMState(
            z,
            r,
            J,
            rest,
            stopped,
            cost,
            trial,
            predicted,
            opt_state,
            damping,
            nu,
            s.passes + 1,
            s.jacobians + (accept | (J_t is not None)).astype(s.jacobians.dtype),
            edm,
            stalls,
            stop,
            ~next_is_adam & (stop > 0),
        )

    state = jax.lax.while_loop(cond, body, state)
    return LeastSquaresResult(
        theta=state.z * scale,
        objective=state.cost,
        residuals=state.r,
        jacobian=state.J / scale[None, :],
        iterations=jnp.maximum(state.passes - 1 - adam_steps, 0),
        evaluations=state.jacobians,
        converged=state.done & (state.stop >= 1) & (state.stop <= 5),
        residual_evaluations=state.passes - state.jacobians,
        edm=state.edm,
        stop=jnp.where(state.done, state.stop, 0),
        rest=state.rest,
        stopped=state.stopped,
    )


class _LMState(NamedTuple):
    """The loop state of :func:`least_squares` (scaled unknowns z)."""

    z: Array
    r: Array
    J: Array
    rest: Array
    stopped: Array
    cost: Array
    trial: Array
    predicted: Array
    opt_state: optax.OptState
    damping: Array
    nu: Array
    passes: Array
    jacobians: Array
    edm: Array
    stalls: Array
    stop: Array
    done: Array


def _marquardt_step(z, g, J, damping, free, lo, hi):
    """The projected Levenberg-Marquardt trial point and the reduction of the cost it predicts:
    (J^T J + lambda diag(J^T J)) delta = -J^T r on the free unknowns (``free``; the others, held at
    their bounds, do not move), z + delta clipped to [lo, hi]."""
    pair = free[:, None] & free[None, :]
    A = J.T @ J
    diagonal = jnp.maximum(jnp.diag(A), 1e-12 * jnp.max(jnp.diag(A)) + 1e-30)
    reduced = jnp.where(pair, A + damping * jnp.diag(diagonal), 0.0) + jnp.diag(jnp.where(free, 0.0, 1.0))
    delta = jnp.where(free, jnp.linalg.solve(reduced, jnp.where(free, -g, 0.0)), 0.0)
    step = jnp.clip(z + delta, lo, hi) - z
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
    """Solve from each row of ``starts`` on its own, in parallel threads (at most
    :func:`invrecon.config.solve_threads`); the results stacked.

    Unbatched, a rejected trial costs one residual evaluation (under ``vmap`` the Jacobian would be
    evaluated at every trial), and on a CPU each call runs on its calling thread, so that one thread
    per core solves that many starts at once. ``max_iterations[k]`` caps start ``k``. The results
    come back to the host: NumPy leaves, with a leading axis of starts.
    """

    def run(k: int) -> LeastSquaresResult:
        return exported_call(
            least_squares_jit,
            (problem.structure,),
            problem.known,
            problem.evidence,
            np.asarray(starts[k], dtype=float),
            problem.lower,
            problem.upper,
            problem.scale,
            np.asarray(max_iterations[k]),
        )

    threads = min(len(starts), solve_threads())
    if threads <= 1:
        results = [jax.device_get(run(k)) for k in range(len(starts))]
    else:
        with ThreadPoolExecutor(max_workers=threads) as pool:
            results = list(pool.map(lambda k: jax.device_get(run(k)), range(len(starts))))
    return jax.tree_util.tree_map(lambda *leaves: np.stack(leaves), *results)


def start_objectives(problem: Problem, points: Array) -> np.ndarray:
    """0.5 |r|^2 at each row of ``points`` [SI] (inside the bounds), from the search's own compiled
    loop (:func:`least_squares_jit`, the rows in parallel threads as :func:`solve_starts` runs them)
    stopped after its first pass, which evaluates the start: a few points need no program of their
    own, which a new process would have to compile or read back (for many, :func:`objective_batch`
    runs them in one loop)."""
    # The loop makes 1 + ADAM_STEPS + max_iterations passes at most.
    return np.asarray(solve_starts(problem, points, [-ADAM_STEPS] * len(points)).objective)


@partial(jax.jit, static_argnames=("structure",))
def objective_batch(structure: Structure, known: Known, evidence: Evidence, thetas: Array) -> Array:
    """0.5 |r|^2 at each row of ``thetas`` (residuals only; inf where they are not finite)."""
    return jax.vmap(_finite_cost)(residuals_each(structure, known, evidence, thetas))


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
