"""The sampling distribution of the reconstruction: the case re-solved for perturbed evidence.

Each measurement of the case is drawn within its stated uncertainty, the problem is solved again
for every draw, and the spread of the answers is the sampling distribution of the estimate: what
the reconstruction would have said had the evidence been measured again (a Monte Carlo of the
inverse, beside the Laplace interval of the solve and the posterior of
:mod:`invrecon.uncertainty.posterior`). A draw of the evidence y* is

.. math:: y^*_k = y_k + \\sigma_k z_k, \\quad z_k \\sim N(0, 1),

for every measurement the case gives (rest x, y and heading; EDR speeds and delta-V; separation
velocities, yaw rates and travel directions), and for each prior that is not flat a pseudo-
observation of its centre, ``c + s z`` (normal) or ``c exp(s z)`` (log-normal), so that the priors
spread the answers as they widen the Laplace interval. The crush energy residual's sd is a
fraction of the profiles' energy, so the profiles' energies take one common relative error:
``E* = E (1 + sigma_E z / E_total)``.

For a model linear in its unknowns, with Gaussian errors, the re-solved unknowns have exactly the
Laplace covariance ``(J^T J)^{-1}`` about the estimate; where they do not, the model or the evidence
is nonlinear at the scale of its errors, and the Monte Carlo is the better account.

Every search starts at the estimate. On a CPU each draw is solved on its own
(:func:`invrecon.inverse.solvers.least_squares_jit`, the very function, compiled once, that solved
the case, so the re-solves compile nothing), the draws shared among threads, one per core (a CPU runs
each call on its calling thread). On an accelerator the draws are solved in chunks of
:data:`CHUNK` by the vmapped solver (:func:`invrecon.inverse.solvers.least_squares_batch`, compiled
once for the chunk's shape). Every draw's stop is kept: a draw whose search did not converge is left
out of the summaries and counted.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import jax
import jax.numpy as jnp
import numpy as np

from invrecon.inverse.export_cache import exported_call
from invrecon.inverse.problem import Evidence, Problem
from invrecon.inverse.result import Estimate, Result
from invrecon.inverse.solvers import least_squares_batch, least_squares_jit
from invrecon.uncertainty.monte_carlo import summarise

CHUNK = 64
"""Draws solved at once (one vmapped, compiled call) on an accelerator. The lanes of a vmapped search
run until the slowest stops and compute the Jacobian at every trial, rejected or not: on a CPU that
costs more than it saves, and a chunk of 1 (each draw on its own) is the default there
(benchmarks/sampling.py)."""

DEFAULT_SAMPLES = 200
"""Draws of the evidence when none are asked for."""

MEASUREMENTS = (
    ("rest", "rest_sd", "rest_weight"),
    ("edr_speed", "edr_speed_sd", "edr_speed_weight"),
    ("edr_delta_v", "edr_delta_v_sd", "edr_delta_v_weight"),
    ("separation_velocity", "separation_velocity_sd", "separation_velocity_weight"),
    ("separation_yaw_rate", "separation_yaw_rate_sd", "separation_yaw_rate_weight"),
    ("travel_direction", "travel_direction_sd", "travel_direction_weight"),
)
"""The measured fields of :class:`~invrecon.inverse.problem.Evidence` with their sd and weight
(each weight is per vehicle; a weight of 0 is evidence the case does not give)."""

DRAWN = (*(value for value, _, _ in MEASUREMENTS), "crush_energy", "prior_centre")
"""The fields of :class:`~invrecon.inverse.problem.Evidence` that :func:`perturbed_evidence` draws."""


def drawn_measurements(evidence: Evidence, rng: np.random.Generator, count: int) -> dict[str, np.ndarray]:
    """``count`` draws of each field of :data:`DRAWN` within the evidence's stated uncertainty, as the
    module docstring says (arrays with a leading axis of ``count``)."""
    fields = {f.name: np.asarray(getattr(evidence, f.name)) for f in dataclasses.fields(evidence)}
    drawn: dict[str, np.ndarray] = {}
    for value, sd, weight in MEASUREMENTS:
        measured = fields[value]
        spread = np.where(_per_vehicle(fields[weight], measured) > 0, _per_vehicle(fields[sd], measured), 0.0)
        drawn[value] = measured[None] + spread[None] * rng.standard_normal((count, *measured.shape))
    energy = fields["crush_energy"]
    total = float(np.sum(energy / fields["crush_correction"]))
    relative = fields["crush_sd"] / total if float(fields["crush_weight"]) > 0 and total > 0 else 0.0
    drawn["crush_energy"] = energy[None] * (1.0 + relative * rng.standard_normal((count, 1)))
    centre, spread = fields["prior_centre"], fields["prior_spread"] * (fields["prior_weight"] > 0)
    z = rng.standard_normal((count, centre.size))
    logged = fields["prior_log"] > 0
    drawn["prior_centre"] = np.where(logged, centre * np.exp(spread * z), centre + spread * z)
    return drawn


def perturbed_evidence(evidence: Evidence, rng: np.random.Generator, count: int) -> Evidence:
    """``count`` draws of the evidence within its stated uncertainty (leading axis of every leaf):
    the fields of :func:`drawn_measurements` drawn, the sds, weights and everything else the case's."""
    drawn = drawn_measurements(evidence, rng, count)
    return _batch(evidence, drawn, slice(None))


def _batch(evidence: Evidence, drawn: dict[str, np.ndarray], rows) -> Evidence:
    """The evidence with ``drawn[name][rows]`` in the drawn fields and every other leaf repeated along
    a new leading axis as long."""
    picked = {name: values[rows] for name, values in drawn.items()}
    count = next(iter(picked.values())).shape[0]
    return type(evidence)(
        **{
            f.name: jnp.asarray(picked[f.name])
            if f.name in picked
            else jnp.broadcast_to(getattr(evidence, f.name), (count, *np.shape(getattr(evidence, f.name))))
            for f in dataclasses.fields(evidence)
        }
    )


def _per_vehicle(values: np.ndarray, like: np.ndarray) -> np.ndarray:
    """``values`` (one per vehicle, or one per entry of ``like``) broadcast to the shape of ``like``."""
    return np.broadcast_to(values.reshape(values.shape + (1,) * (like.ndim - values.ndim)), like.shape)


def _resolve(structure, max_iterations, known, evidence, starts, lower, upper, scale):
    """:func:`least_squares_batch` with no Adam step (the starts are the estimate)."""
    return least_squares_batch(
        structure, known, evidence, starts, lower, upper, scale, max_iterations=max_iterations, adam_steps=0
    )


@dataclasses.dataclass(frozen=True)
class SamplingDistribution:
    """The case re-solved for each draw of its evidence.

    Attributes
    ----------
    result : the solve of the case as given, whose estimate starts every search.
    theta : [SI] (samples, unknowns) the unknowns re-solved for each draw.
    converged : (samples,) whether each search converged.
    iterations : (samples,) the Levenberg-Marquardt iterations of each search.
    values : per moving vehicle id, each of ``impact_speed``, ``delta_v``, ``pdof`` [rad] and (where
        both crush profiles are evidence) ``ees`` at the converged draws [SI].
    laplace : per vehicle id, the solve's Laplace :class:`~invrecon.inverse.result.Estimate` of the
        same quantities.
    seed : the seed of the draws.
    seconds : the wall time of the re-solves.
    """

    result: Result
    theta: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    values: dict[str, dict[str, np.ndarray]]
    laplace: dict[str, dict[str, Estimate]]
    seed: int
    seconds: float

    @property
    def samples(self) -> int:
        """The number of draws of the evidence."""
        return self.theta.shape[0]

    def summary(self) -> dict[str, dict[str, dict[str, float]]]:
        """Per vehicle, :func:`~invrecon.uncertainty.monte_carlo.summarise` of each quantity.

        Raises
        ------
        ValueError
            When no re-solve converged (there is nothing to summarise).
        """
        if not self.converged.any():
            raise ValueError(f"none of the {self.samples} re-solves converged: nothing to summarise")
        return {
            vid: {name: summarise(values) for name, values in quantities.items()}
            for vid, quantities in self.values.items()
        }

    def speed_correlation(self) -> float | None:
        """The correlation of the two vehicles' impact speeds over the converged draws (None with
        one moving vehicle or a speed that does not vary)."""
        speeds = [q["impact_speed"] for q in self.values.values()]
        if len(speeds) != 2 or min(np.std(s) for s in speeds) == 0.0:
            return None
        return float(np.corrcoef(speeds[0], speeds[1])[0, 1])


def sampling_distribution(
    problem: Problem,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    *,
    result: Result | None = None,
    chunk: int | None = None,
    workers: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> SamplingDistribution:
    """Re-solve ``problem`` for ``samples`` draws of its evidence, warm-started at its estimate.

    Parameters
    ----------
    problem : the inverse problem (:func:`invrecon.inverse.build_problem`).
    samples : draws of the evidence (at least 2).
    seed : the seed of the draws.
    result : the solve whose estimate starts the searches; solved here (default method) when None.
    chunk : draws per vmapped call (the last chunk padded with copies of its last draw); 1 solves
        each draw on its own with the solve's compiled search. When None: 1 on a CPU, :data:`CHUNK`
        on an accelerator.
    workers : threads sharing the chunks; one per core when None.
    progress : called with the number of draws done after each chunk.

    Raises
    ------
    ValueError
        For fewer than 2 samples, a chunk below 1, a solve that did not converge (there is no
        estimate to start from) or a case solved in closed form.
    """
    from invrecon.uncertainty.posterior import impact_values

    if samples < 2:
        raise ValueError(f"--samples = {samples}: at least 2 draws are needed")
    if chunk is None:
        chunk = 1 if jax.default_backend() == "cpu" else CHUNK
    if chunk < 1:
        raise ValueError(f"chunk = {chunk}: at least one draw a chunk")
    if result is None:
        from invrecon.inverse import solve_problem

        result = solve_problem(problem)
    if result.method == "crash3":
        raise ValueError("--method crash3 gives no least-squares estimate to re-solve about")
    if not result.converged:
        raise ValueError(f"the solve did not converge ({result.message}): there is no estimate to start from")
    drawn = drawn_measurements(problem.evidence, np.random.default_rng(seed), samples)
    chunk = min(chunk, samples)
    count = -(-samples // chunk)
    # The last chunk padded with copies of the last draw, so that every call has one shape.
    rows = np.minimum(np.arange(count * chunk), samples - 1).reshape(count, chunk)
    start = jnp.broadcast_to(jnp.asarray(result.theta), (chunk, len(result.theta)))
    static = (problem.structure, int(problem.case.solve.max_iterations))
    cap = jnp.asarray(static[1])
    bounds = (problem.lower, problem.upper, problem.scale)
    done = 0

    def solve_chunk(k: int):
        if chunk == 1:
            # The case's own evidence with the drawn fields replaced: every other leaf (its dtype and
            # weak type included) is the one the solve was compiled for.
            one = dataclasses.replace(
                problem.evidence, **{name: jnp.asarray(values[rows[k, 0]]) for name, values in drawn.items()}
            )
            out = exported_call(least_squares_jit, static[:1], problem.known, one, start[0], *bounds, cap)
            out = jax.tree_util.tree_map(lambda a: a[None], out)
        else:
            part = _batch(problem.evidence, drawn, rows[k])
            out = exported_call(_resolve, static, problem.known, part, start, *bounds)
        return jax.block_until_ready((out.theta, out.converged, out.iterations))

    def report(piece):
        nonlocal done
        done = min(done + chunk, samples)
        if progress is not None:
            progress(done)
        return piece

    began = time.perf_counter()
    workers = max(1, min(count, workers or os.cpu_count() or 1))
    with ThreadPoolExecutor(max_workers=workers) as pool:
        pieces = [report(piece) for piece in pool.map(solve_chunk, range(count))]
    seconds = time.perf_counter() - began
    theta, converged, iterations = (
        np.concatenate([np.asarray(piece[i]) for piece in pieces])[:samples] for i in range(3)
    )
    values, laplace = impact_values(problem, result, theta[converged])
    return SamplingDistribution(
        result=result,
        theta=theta,
        converged=converged.astype(bool),
        iterations=iterations,
        values=values,
        laplace=laplace,
        seed=seed,
        seconds=seconds,
    )
