"""The forward chain at a reconstruction's solution, with the paths to rest, for diagrams and reports.

:func:`solution_fit` runs the impact at the solution, then each vehicle's whole time history to rest
(:func:`invrecon.models.trajectory.trajectory`, both vehicles in one ``vmap``) and the weighted
residuals of that prediction (:func:`invrecon.inverse.problem.residuals_from_prediction`), in one
compiled function: one compilation per problem structure (about 5 s on 2 CPU cores; JAX's
compilation cache keeps it between runs of the ``invrecon`` command), then about 10 ms a call.
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import Future, ThreadPoolExecutor
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from invrecon.inverse.problem import (
    SPEED_KIND,
    Prediction,
    Problem,
    impact_at,
    predict,
    residuals_from_prediction,
    separation_states,
    spin_out_inputs,
)
from invrecon.inverse.result import Result
from invrecon.models.impact import PlanarImpact
from invrecon.models.trajectory import trajectory


@dataclasses.dataclass(frozen=True)
class SolutionFit:
    """The forward chain at a solution (SI).

    ``theta`` the unknowns; ``prediction`` the impact, separation and rest states; ``times`` [s]
    (n,) and ``states`` (2, n, 6) each vehicle's history ``(x, y, heading, v_x, v_y, r)``, held at
    rest once stopped; ``steps`` the index of each vehicle's rest in ``states``; ``residuals`` the
    weighted residuals in the order of :meth:`invrecon.inverse.Problem.residual_names`.
    """

    theta: np.ndarray
    prediction: Prediction
    times: np.ndarray
    states: np.ndarray
    steps: tuple[int, int]
    residuals: np.ndarray

    @property
    def impact(self) -> PlanarImpact:
        """The planar impact at the solution."""
        return self.prediction.impact


def solution_theta(problem: Problem, result: Result) -> np.ndarray:
    """The unknowns of a result [SI], in theta's order.

    The crash3 estimate gives impact speeds only: its theta is the problem's start with those speeds.
    """
    if result.method != "crash3":
        return np.asarray(result.theta, dtype=float)
    theta = np.array(problem.start, dtype=float)
    for i, unknown in enumerate(problem.unknowns):
        if unknown.kind == SPEED_KIND:
            theta[i] = result.vehicles[problem.vehicle_ids[unknown.vehicle]].impact_speed.value
    return theta


@partial(jax.jit, static_argnums=0)
def _chain(structure, known, evidence, theta):
    if not structure.trajectories:
        # No rest evidence: the chain ends at separation, drawn as a path of one point.
        prediction = predict(structure, known, theta)
        s = prediction.separation
        states = jnp.stack([s.x, s.y, s.heading, s.velocity_x, s.velocity_y, s.yaw_rate], axis=-1)
        r = residuals_from_prediction(structure, evidence, theta, prediction)
        return prediction, jnp.zeros(1), states[:, None, :], jnp.zeros(2), r
    p, impact = impact_at(structure, known, theta)
    separation = separation_states(known, impact)
    vehicles, wheels, scene = spin_out_inputs(known, p)

    def one(vehicle, wheel, initial):
        return trajectory(vehicle, wheel, scene, initial, structure.settings)

    history = jax.vmap(one)(vehicles, wheels, separation)
    rest = history.rest.state
    prediction = Prediction(
        impact,
        separation,
        jnp.stack([rest.x, rest.y, rest.heading], axis=-1),
        history.rest.stopped,
        p["stiffness"],
        p["speed"],
        p["restitution"],
    )
    r = residuals_from_prediction(structure, evidence, theta, prediction)
    return prediction, history.times[0], history.states, history.rest.time, r


def solution_fit(problem: Problem, theta: np.ndarray) -> SolutionFit:
    """The forward chain of ``problem`` at ``theta`` [SI], with both paths to rest."""
    prediction, times, states, rest_time, r = _chain(
        problem.structure, problem.known, problem.evidence, jnp.asarray(theta, dtype=float)
    )
    prediction = jax.tree_util.tree_map(np.asarray, prediction)
    dt = problem.structure.settings.dt
    steps = tuple(round(float(t) / dt) for t in np.asarray(rest_time))
    return SolutionFit(
        theta=np.asarray(theta, dtype=float),
        prediction=prediction,
        times=np.asarray(times),
        states=np.asarray(states),
        steps=steps,
        residuals=np.asarray(r),
    )


def compile_in_background(problem: Problem) -> Future:
    """Start compiling :func:`solution_fit` for ``problem``'s structure in a thread of its own.

    The command line calls it before a solve whose report or diagram it will draw, so that the
    compilation runs beside the solve's; the future's result is the fit at the problem's start.
    """
    pool = ThreadPoolExecutor(max_workers=1)
    future = pool.submit(solution_fit, problem, np.asarray(problem.start, dtype=float))
    pool.shutdown(wait=False)
    return future
