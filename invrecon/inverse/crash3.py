"""The first estimate (``--method crash3``): SPIN2 separation velocities, trajectory option, momentum.

Seed 001: SPIN2 (Marquard) gives each vehicle's separation velocity from its path from the impact
position to rest. CRASH3's trajectory simulation option (seed 001, "Trajectory Simulation Option")
then adjusts those velocities until a time-history simulation of each spin-out ends at the measured
rest: here Broyden's method on invrecon's own trajectory model, started from SPIN2 with the inverse
of SPIN2's Jacobian as its first matrix, so that each iteration costs one simulation per vehicle.
Where it does not converge, the velocities of the closest rest it reached (in its largest misfit) are
kept, SPIN2's where no step came closer, and the estimate says so.

The CRASH linear momentum solution then splits the total separation momentum along the two approach
directions. Where those are too close to parallel (condition number above
:data:`invrecon.models.impact.MAX_CONDITION_NUMBER`: rear-end and head-on collisions), each vehicle's
impact speed is instead its separation velocity less its damage-only delta-V (seed 001, eqs. 35, 36,
with restitution) along the principal direction of force, projected on its approach direction. The
damage-only delta-V is reported beside it whenever both vehicles have crush profiles.

Against a fixed object (``[[objects]]``: a rigid barrier, a pole) momentum is not conserved (the
object takes it): only the vehicle's separation velocity is found (SPIN2 and the trajectory option
for that vehicle alone), and its impact speed is the separation velocity less its rigid-barrier
delta-V (seed 001, eq. 35 with M2 -> infinity, times 1 + e) along the principal direction of force,
projected on its approach direction; that needs the vehicle's crush profile.

:func:`crash3_estimates` gives the estimates of several cases (a batch's chunk) with the trajectory
options of each structure's cases in one loop (:func:`trajectory_options`): every case's own result,
in about two thirds of the time.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from invrecon.inverse.export_cache import exported_call
from invrecon.inverse.problem import Evidence, Known, Problem, Structure, impact_at, spin_out_inputs
from invrecon.models.geometry import rotate
from invrecon.models.impact import MAX_CONDITION_NUMBER, approach_condition_number, crash_linear_momentum
from invrecon.models.spin import spin2_separation
from invrecon.models.trajectory import PlanarState, Scene, Settings, rest_states, separation_state
from invrecon.vehicle import Vehicle, WheelConditions

TRAJECTORY_ITERATIONS = 16
"""Broyden iterations at most of the trajectory option (one spin-out simulation per vehicle each)."""

TRAJECTORY_TOLERANCE = 0.1
"""The trajectory option has converged when each vehicle's simulated rest is within this many
standard deviations of its measured rest, in x, y and heading."""

OPTION_CASES = 32
"""Cases at most whose trajectory options :func:`crash3_estimates` runs in one loop (a batch's crash3
chunk: :data:`invrecon.batch.engine.CRASH3_CHUNK_CASES`); fewer are padded to it, so a structure has
one compiled loop. The loop runs until its slowest lane is done and a spin-out's step is mostly the
overhead of its kernels: on the synthetic set a case's estimate takes about 12.5 ms in loops of 32
cases, 15 ms in 16 and 20 ms in 8 (docs/batch.md)."""

FIRST_STEP = 0.5
"""The first Broyden step goes this fraction of the way SPIN2's Jacobian points. Full steps
overshoot where the rest heading is most sensitive to the yaw rate at separation (a free-rolling
car that either keeps turning or straightens up); half steps reach the oblique synthetic case's
crown_victoria in 10 iterations, where full steps do not converge."""


class TrajectoryOption(NamedTuple):
    """Result of :func:`trajectory_option` (leading axis 2: the vehicles).

    ``spin2`` and ``velocity`` are inertial (V_X [m/s], V_Y [m/s], r [rad/s]) at separation: SPIN2's
    and the adjusted one (where the option did not converge, the one of the closest rest it reached:
    the smallest largest misfit); ``misfit`` the simulated minus the measured rest (x, y, heading) in
    standard deviations of the rest evidence, at ``velocity``.
    """

    spin2: Array
    velocity: Array
    misfit: Array
    iterations: Array
    converged: Array


def spin2_velocity(rest: Array, position: Array, heading: Array, spin2: Array) -> Array:
    """SPIN2's inertial separation velocity (V_X, V_Y, r) for a rest (x, y, heading) [m, m, rad].

    ``spin2``: (a + b, k^2, mu, theta) as in :func:`invrecon.models.spin.spin2_separation`.
    """
    out = spin2_separation(position[0], position[1], heading, rest[0], rest[1], rest[2], *spin2)
    state = separation_state(
        position[0], position[1], heading, out.forward_velocity, out.lateral_velocity, out.yaw_rate
    )
    return jnp.stack([state.velocity_x, state.velocity_y, state.yaw_rate])


@partial(jax.jit, static_argnames=("structure",))
def trajectory_option(
    structure: Structure, known: Known, evidence: Evidence, theta: Array, spin2: Array
) -> TrajectoryOption:
    """CRASH3's trajectory simulation option: separation velocities whose spin-outs end at the rest.

    Parameters
    ----------
    structure, known, evidence : the problem; its vehicles, wheels and road at ``theta`` (the impact
        speeds in theta are not used).
    theta : [SI] the unknowns (the starting point of the full solve).
    spin2 : (2, 4) each vehicle's SPIN2 inputs (a + b [m], k^2 [m^2], mu, theta).

    Returns
    -------
    :class:`TrajectoryOption`.

    Notes
    -----
    Seed 001, "Trajectory Simulation Option": the USMAC routine in CRASH3 adjusts the SPIN2
    separation velocities to reduce the errors of the predicted against the actual rest positions.
    Here each vehicle solves g(w) = (rest(w) - rest_measured) / sd = 0 for w = (V_X, V_Y, r) by
    Broyden's ("bad") method on the inverse Jacobian H ~ (dg/dw)^-1: w <- w - H g, then
    H <- H + (dw - H dg) dg^T / (dg^T dg). SPIN2 maps a rest to a separation velocity, so its
    Jacobian d w_SPIN2 / d rest, times sd and :data:`FIRST_STEP`, is the first H, and w_SPIN2 the
    start. The rest heading is compared as measured (whole turns count, as in SPIN2).
    """
    lanes = _option_lanes(structure, known, evidence, theta, spin2)
    return _with_fixed_partner(structure, _adjusted(lanes, structure.settings))


@partial(jax.jit, static_argnames=("structure",))
def trajectory_options(
    structure: Structure, known: Known, evidence: Evidence, theta: Array, spin2: Array
) -> TrajectoryOption:
    """:func:`trajectory_option` of several cases of one structure (a leading axis of cases on every
    input and output), every moving vehicle of every case a lane of one Broyden loop.

    Each lane steps, and is held, exactly as it is in its case's own option, so the results are those
    of the cases one at a time; the loop ends when the last lane has converged or run out of
    iterations. One loop over all the cases' spin-outs costs much less than a loop per case: a
    spin-out's step is mostly the overhead of its kernels, which a wider batch shares.
    """
    lanes = jax.vmap(partial(_option_lanes, structure))(known, evidence, theta, spin2)
    cases, per_case = lanes.heading.shape
    flat = jax.tree_util.tree_map(lambda a: a.reshape(cases * per_case, *a.shape[2:]), lanes)
    option = _adjusted(flat, structure.settings)
    option = jax.tree_util.tree_map(lambda a: a.reshape(cases, per_case, *a.shape[1:]), option)
    return jax.vmap(partial(_with_fixed_partner, structure))(option)


class _Lanes(NamedTuple):
    """The trajectory option's inputs, one lane per moving vehicle (the leading axis)."""

    vehicles: Vehicle
    wheels: WheelConditions
    scenes: Scene
    position: Array
    heading: Array
    rest: Array
    sd: Array
    start: Array
    inverse: Array


def _option_lanes(
    structure: Structure, known: Known, evidence: Evidence, theta: Array, spin2: Array
) -> _Lanes:
    """The moving vehicles' spin-out inputs, rests and SPIN2 starts: both vehicles, or against a
    fixed object the vehicle alone."""
    p, _ = impact_at(structure, known, theta)
    vehicles, wheels, scene = spin_out_inputs(known, p)
    vehicles, wheels, position, heading, rest, sd, inputs = jax.tree_util.tree_map(
        lambda a: a[structure.moving_slots],
        (vehicles, wheels, known.position, known.heading, evidence.rest, evidence.rest_sd, spin2),
    )
    scenes = jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (heading.shape[0], *jnp.shape(a))), scene)
    # SPIN2's velocity and its Jacobian from one trace (the value rides along as jacfwd's aux).
    jacobian, start = jax.vmap(jax.jacfwd(lambda *a: (spin2_velocity(*a),) * 2, has_aux=True))(
        rest, position, heading, inputs
    )
    inverse = FIRST_STEP * jacobian * sd[:, None, :]
    return _Lanes(vehicles, wheels, scenes, position, heading, rest, sd, start, inverse)


def _rest_misfit(lanes: _Lanes, velocity: Array, settings: Settings) -> Array:
    """Each lane's simulated minus measured rest (x, y, heading) in sds, from the inertial separation
    velocity (V_X, V_Y, r) of each lane (leading axis)."""
    initial = PlanarState(
        x=lanes.position[:, 0],
        y=lanes.position[:, 1],
        heading=lanes.heading,
        velocity_x=velocity[:, 0],
        velocity_y=velocity[:, 1],
        yaw_rate=velocity[:, 2],
    )
    out = rest_states(lanes.vehicles, lanes.wheels, lanes.scenes, initial, settings).state
    return (jnp.stack([out.x, out.y, out.heading], axis=-1) - lanes.rest) / lanes.sd


def _adjusted(lanes: _Lanes, settings: Settings) -> TrajectoryOption:
    """Broyden's method on every lane at once (:func:`trajectory_option`'s notes); a lane that has
    converged or run out of iterations is held while the others step."""

    misfit = partial(_rest_misfit, lanes, settings=settings)

    def unfinished(k, g):
        return (k < TRAJECTORY_ITERATIONS) & (jnp.max(jnp.abs(g), axis=-1) > TRAJECTORY_TOLERANCE)

    def largest(g):
        return jnp.where(jnp.all(jnp.isfinite(g), axis=-1), jnp.max(jnp.abs(g), axis=-1), jnp.inf)

    def broyden(carry):
        k, w, g, h, started, best_w, best_g = carry
        # The first pass simulates the starts; each later one steps the lanes still unfinished. So
        # the program holds one loop of spin-outs, not one more for the starts (it compiles in less time).
        active = unfinished(k, g) | ~started
        w_next = jnp.where(started, w - jnp.einsum("lij,lj->li", h, g), w)
        # A held lane is simulated from rest (its run ends at once, so it never keeps the loop of
        # spin-outs going); what that gives is not kept.
        g_next = misfit(jnp.where(active[:, None], w_next, 0.0))
        dw, dg = w_next - w, g_next - g
        step = dw - jnp.einsum("lij,lj->li", h, dg)
        h_next = (
            h
            + step[:, :, None] * dg[:, None, :] / jnp.maximum(jnp.sum(dg * dg, axis=-1), 1e-30)[:, None, None]
        )
        stepped = active & started
        closer = active & (largest(g_next) < largest(best_g))

        def held(new, old, kept=stepped):
            return jnp.where(kept.reshape(-1, *(1,) * (new.ndim - 1)), new, old)

        return (
            k + stepped,
            held(w_next, w),
            held(g_next, g, active),
            held(h_next, h),
            jnp.asarray(True),
            held(w_next, best_w, closer),
            held(g_next, best_g, closer),
        )

    none_yet = jnp.zeros(lanes.heading.shape[0], dtype=int)
    unknown = jnp.full_like(lanes.start, jnp.inf)
    k, _, _, _, _, w, g = jax.lax.while_loop(
        lambda c: ~c[4] | jnp.any(unfinished(c[0], c[2])),
        broyden,
        (
            none_yet,
            lanes.start,
            jnp.zeros_like(lanes.start),
            lanes.inverse,
            jnp.asarray(False),
            lanes.start,
            unknown,
        ),
    )
    return TrajectoryOption(lanes.start, w, g, k, largest(g) <= TRAJECTORY_TOLERANCE)


def _with_fixed_partner(structure: Structure, option: TrajectoryOption) -> TrajectoryOption:
    """The option of both slots: a fixed partner does not move, so its lane is at rest."""
    if structure.fixed_partner is None:
        return option
    still = jax.tree_util.tree_map(jnp.zeros_like, option)._replace(converged=jnp.ones(1, bool))
    pair = (option, still) if structure.fixed_partner == 1 else (still, option)
    return jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a, b]), *pair)


@dataclasses.dataclass(frozen=True)
class Crash3Estimate:
    """The first estimate (SI): impact speeds, separation velocities, delta-V, the branch used.

    ``separation_velocity`` and ``separation_yaw_rate`` are the trajectory option's: where it did not
    converge (``trajectory_converged``), those of the closest rest it reached, which may be SPIN2's
    (``spin2_velocity``, ``spin2_yaw_rate``).
    ``condition_number`` is that of the approach directions (the momentum split), None against a
    fixed partner (no momentum split). Where ``separation_measured``, the separation velocities are
    the case's measured ones (no SPIN2, no trajectory option: ``spin2_velocity`` holds them too).
    """

    impact_speed: np.ndarray
    separation_velocity: np.ndarray
    separation_yaw_rate: np.ndarray
    spin2_velocity: np.ndarray
    spin2_yaw_rate: np.ndarray
    trajectory_converged: np.ndarray
    trajectory_iterations: np.ndarray
    delta_v: np.ndarray
    damage_delta_v: np.ndarray | None
    method: str
    condition_number: float | None
    separation_measured: bool = False


def crash3_estimate(problem: Problem) -> Crash3Estimate:
    """SPIN2 + trajectory option + linear momentum (or damage delta-V) impact speeds.

    Raises
    ------
    ValueError
        When a vehicle has no rest evidence (SPIN2 needs the path to rest), or the approach
        directions are nearly parallel and the crush profiles of both vehicles are not given.
    """
    if _separation_measured(problem):
        return _from_measured_separation(problem)
    _require_rests(problem)
    return _from_option(problem, _turned_option(problem, 0))


def crash3_estimates(problems: Sequence[Problem]) -> list[Crash3Estimate | ValueError]:
    """:func:`crash3_estimate` of each of several problems, or the error it raises; the trajectory
    options of up to :data:`OPTION_CASES` problems of one structure at a time in one loop
    (:func:`trajectory_options`), which gives each its own option in a fraction of the time."""
    estimates: list[Crash3Estimate | ValueError | None] = [None] * len(problems)
    simulated: dict[Structure, list[int]] = {}
    for k, problem in enumerate(problems):
        try:
            if _separation_measured(problem):
                estimates[k] = _from_measured_separation(problem)
            else:
                _require_rests(problem)
                simulated.setdefault(problem.structure, []).append(k)
        except ValueError as err:
            estimates[k] = err
    for rows in simulated.values():
        for first in range(0, len(rows), OPTION_CASES):
            group = rows[first : first + OPTION_CASES]
            for k, option in zip(group, _options([problems[k] for k in group]), strict=True):
                try:
                    estimates[k] = _from_option(problems[k], option)
                except ValueError as err:
                    estimates[k] = err
    return estimates


def _separation_measured(problem: Problem) -> bool:
    moving = [i for i, _ in problem.moving]
    return bool(np.all(np.asarray(problem.evidence.separation_velocity_weight)[moving] > 0))


def _require_rests(problem: Problem) -> None:
    for _, vid in problem.moving:
        if problem.case.vehicle(vid).rest is None:
            raise ValueError(
                f"vehicles (id {vid!r}).rest: missing; the crash3 estimate needs each impacting "
                "vehicle's rest position (SPIN2) or each one's measured separation velocity "
                "(solve.vehicles.separation)"
            )


def _options(problems: list[Problem]) -> list[TrajectoryOption]:
    """The trajectory options of up to :data:`OPTION_CASES` problems of one structure, in one call
    of :func:`trajectory_options` with the last problem repeated to fill its rows (one compiled
    function per structure, whatever the count)."""
    rows = problems + [problems[-1]] * (OPTION_CASES - len(problems))
    stacked = [
        jax.tree_util.tree_map(lambda *leaves: np.stack([np.asarray(leaf) for leaf in leaves]), *parts)
        for parts in ([getattr(p, name) for p in rows] for name in ("known", "evidence", "start", "spin2"))
    ]
    options = jax.device_get(exported_call(trajectory_options, (problems[0].structure,), *stacked))
    return [jax.tree_util.tree_map(lambda a, k=k: a[k], options) for k in range(len(problems))]


def _from_option(problem: Problem, option: TrajectoryOption) -> Crash3Estimate:
    """The estimate from the trajectory option's velocities: where it did not converge, those of the
    closest rest it reached (SPIN2's where no step came closer)."""
    converged = np.asarray(option.converged)
    refined = np.asarray(option.velocity)
    velocities, yaw_rates = refined[:, :2], refined[:, 2]
    speeds, delta, split = _momentum_split(problem, velocities)
    if converged.all():
        method = f"SPIN2 + trajectory option + {split}"
    else:
        misfit = np.max(np.abs(np.asarray(option.misfit)), axis=-1)
        missed = ", ".join(f"{vid} ({misfit[i]:.3g} sd)" for i, vid in problem.moving if not converged[i])
        method = (
            f"SPIN2 + trajectory option + {split} (the trajectory option did not converge for {missed}: "
            "the closest rest it reached)"
        )
    spin2, iterations = np.asarray(option.spin2), np.asarray(option.iterations)
    return _estimate(problem, speeds, velocities, yaw_rates, spin2, converged, iterations, delta, method)


def _from_measured_separation(problem: Problem) -> Crash3Estimate:
    """The momentum split of the measured separation velocities (no SPIN2, no trajectory option)."""
    evidence = problem.evidence
    velocities = np.asarray(evidence.separation_velocity)
    yaw_rates = np.asarray(evidence.separation_yaw_rate) * np.asarray(evidence.separation_yaw_rate_weight)
    speeds, delta, split = _momentum_split(problem, velocities)
    measured = np.concatenate([velocities, yaw_rates[:, None]], axis=1)
    method = f"measured separation velocities + {split}"
    none = np.zeros(2, int)
    estimate = _estimate(problem, speeds, velocities, yaw_rates, measured, none > 0, none, delta, method)
    return dataclasses.replace(estimate, separation_measured=True)


def _estimate(
    problem, speeds, velocities, yaw_rates, spin2, converged, iterations, delta, method
) -> Crash3Estimate:
    """The estimate's record; ``spin2`` (2, 3) SPIN2's inertial velocities (or the measured ones)."""
    directions = np.asarray(problem.known.direction)
    condition = None
    if problem.structure.fixed_partner is None:
        condition = float(_condition_number(directions[0], directions[1]))
    return Crash3Estimate(
        impact_speed=speeds,
        separation_velocity=velocities,
        separation_yaw_rate=yaw_rates,
        spin2_velocity=spin2[:, :2],
        spin2_yaw_rate=spin2[:, 2],
        trajectory_converged=converged,
        trajectory_iterations=iterations,
        delta_v=np.linalg.norm(delta, axis=-1),
        damage_delta_v=None if problem.damage_delta_v is None else np.asarray(problem.damage_delta_v),
        method=method,
        condition_number=condition,
    )


def turn_variants(problem: Problem, estimate: Crash3Estimate) -> list[tuple[tuple[int, int], np.ndarray]]:
    """The crash3 impact speeds [m/s] with one turn more or less of either vehicle's rest heading.

    The scene shows each car's final orientation, not how many turns it made: each neighbouring
    count is a candidate of its own, a start for the search for another basin. Returns
    ``((turns_1, turns_2), impact_speeds)`` for the eight neighbours of the case's count whose
    trajectory options converged for both vehicles (two vectorised runs of the option: the
    vehicles' spin-outs are independent).
    """
    if not estimate.trajectory_converged.all():
        return []
    base = np.concatenate([estimate.separation_velocity, estimate.separation_yaw_rate[:, None]], axis=1)
    options = {0: (base, np.ones(2, bool))}
    for turns in (-1, 1):
        option = _turned_option(problem, turns)
        options[turns] = (np.asarray(option.velocity), np.asarray(option.converged))
    variants = []
    # A fixed partner has no rest heading: only the vehicle's turns vary.
    counts = [(0,) if i == problem.structure.fixed_partner else (-1, 0, 1) for i in range(2)]
    for turns in itertools.product(*counts):
        if turns == (0, 0) or not all(options[t][1][i] for i, t in enumerate(turns)):
            continue
        velocities = np.array([options[t][0][i, :2] for i, t in enumerate(turns)])
        variants.append((turns, _momentum_split(problem, velocities)[0]))
    return variants


def _turned_option(problem: Problem, turns: int) -> TrajectoryOption:
    """The trajectory option with ``turns`` whole turns added to both measured rest headings."""
    evidence = problem.evidence
    rest = np.array(evidence.rest)
    rest[:, 2] += 2.0 * math.pi * turns
    turned = dataclasses.replace(evidence, rest=rest)
    return exported_call(
        trajectory_option, (problem.structure,), problem.known, turned, problem.start, problem.spin2
    )


_linear_momentum = jax.jit(crash_linear_momentum)
_condition_number = jax.jit(approach_condition_number)
# Each model compiled as one function: run eagerly, each of its operations would be a dispatch of its
# own (and, in a new process, a compilation of its own).


def _momentum_split(problem: Problem, velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    """Impact speeds [m/s] and delta-V vectors [m/s] from the separation velocities (2, 2), and the
    name of the branch: linear momentum, or the damage-only delta-V for near-parallel approaches."""
    known = problem.known
    masses = np.asarray(known.mass)
    directions = np.asarray(known.direction)
    if problem.structure.fixed_partner is not None:
        if problem.damage_delta_v is None:
            raise ValueError(
                "impact.vehicles: against a fixed object momentum is not conserved (the object takes "
                "it), so the crash3 estimate needs the vehicle's crush profile ([vehicles.crush]) for "
                "its rigid-barrier delta-V"
            )
        return (*_damage_split(problem, velocities), "barrier delta-V")
    solution = jax.device_get(
        _linear_momentum(masses[0], masses[1], directions[0], directions[1], velocities[0], velocities[1])
    )
    condition = float(solution.condition_number)
    if condition <= MAX_CONDITION_NUMBER:
        return solution.impact_speed, solution.delta_v, "linear momentum"
    if problem.damage_delta_v is None:
        raise ValueError(
            "impact.vehicles: the approach directions are nearly parallel (condition number "
            f"{condition:.3g} > {MAX_CONDITION_NUMBER:g}): the crash3 estimate then needs crush "
            "profiles on both vehicles ([vehicles.crush])"
        )
    return (*_damage_split(problem, velocities), "damage delta-V")


def _damage_split(problem: Problem, velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Impact speeds [m/s] (2,) and delta-V vectors [m/s] (2, 2): each vehicle's separation velocity
    less its damage-only delta-V along the PDOF, projected on its approach direction (0 in a fixed
    partner's slot)."""
    known = problem.known
    directions = np.asarray(known.direction)
    damage = np.asarray(problem.damage_delta_v)
    speeds, delta = np.zeros(2), np.zeros((2, 2))
    for i, vid in problem.moving:
        pdof = problem.case.vehicle(vid).crush.principal_direction()
        heading = float(np.asarray(known.heading)[i])
        force = -np.asarray(rotate(heading, np.array([math.cos(pdof), math.sin(pdof)])))
        delta[i] = damage[i] * force
        approach = np.array([math.cos(directions[i]), math.sin(directions[i])])
        speeds[i] = float(approach @ (velocities[i] - delta[i]))
    return speeds, delta
