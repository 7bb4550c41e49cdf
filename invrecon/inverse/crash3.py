"""The closed-form first estimate (``--method crash3``): SPIN2 separation velocities, then momentum.

Seed 001: SPIN2 (Marquard) gives each vehicle's separation velocity from its path from the impact
position to rest; the CRASH linear momentum solution splits the total separation momentum along the
two approach directions. Where those are too close to parallel (condition number above
:data:`invrecon.models.impact.MAX_CONDITION_NUMBER`: rear-end and head-on collisions), each vehicle's
impact speed is instead its separation velocity less its damage-only delta-V (seed 001, eqs. 35, 36,
with restitution) along the principal direction of force, projected on its approach direction. The
damage-only delta-V is reported beside it whenever both vehicles have crush profiles.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from invrecon.case_crush import analyse_case
from invrecon.inverse.problem import Problem
from invrecon.models.impact import MAX_CONDITION_NUMBER, approach_condition_number, crash_linear_momentum
from invrecon.simulation import spin2_to_rest


@dataclasses.dataclass(frozen=True)
class Crash3Estimate:
    """The closed-form estimate (SI): impact speeds, separation velocities, delta-V, the branch used."""

    impact_speed: np.ndarray
    separation_velocity: np.ndarray
    separation_yaw_rate: np.ndarray
    delta_v: np.ndarray
    damage_delta_v: np.ndarray | None
    method: str
    condition_number: float


def crash3_estimate(problem: Problem) -> Crash3Estimate:
    """SPIN2 + linear momentum (or damage delta-V) impact speeds of a problem's two vehicles.

    Raises
    ------
    ValueError
        When a vehicle has no rest evidence (SPIN2 needs the path to rest), or the approach
        directions are nearly parallel and the crush profiles of both vehicles are not given.
    """
    case = problem.case
    known = problem.known
    specs = [case.vehicle(i) for i in problem.vehicle_ids]
    velocities, yaw_rates = [], []
    for i, spec in enumerate(specs):
        if spec.rest is None:
            raise ValueError(
                f"vehicles (id {spec.id!r}).rest: missing; the crash3 estimate needs both vehicles' rest "
                "positions (SPIN2)"
            )
        heading = float(known.heading[i])
        out = spin2_to_rest(case, spec, float(known.position[i, 0]), float(known.position[i, 1]), heading)
        u, v = float(out.forward_velocity), float(out.lateral_velocity)
        c, s = math.cos(heading), math.sin(heading)
        velocities.append(np.array([u * c - v * s, u * s + v * c]))
        yaw_rates.append(float(out.yaw_rate))
    masses = np.asarray(known.mass)
    directions = np.asarray(known.direction)
    damage = None
    if problem.crush_available:
        restitution = float(known.restitution)
        results = analyse_case(specs, restitution)
        damage = np.array([r.delta_v for r in results])
    condition = float(approach_condition_number(directions[0], directions[1]))
    if condition <= MAX_CONDITION_NUMBER:
        solution = crash_linear_momentum(
            masses[0], masses[1], directions[0], directions[1], velocities[0], velocities[1]
        )
        speeds = np.asarray(solution.impact_speed)
        delta = np.asarray(solution.delta_v)
        method = "SPIN2 + linear momentum"
    else:
        if damage is None:
            raise ValueError(
                "impact.vehicles: the approach directions are nearly parallel (condition number "
                f"{condition:.3g} > {MAX_CONDITION_NUMBER:g}): the crash3 estimate then needs crush "
                "profiles on both vehicles ([vehicles.crush])"
            )
        speeds, delta = [], []
        for i, spec in enumerate(specs):
            pdof = spec.crush.principal_direction()
            heading = float(known.heading[i])
            force = -np.array([math.cos(heading + pdof), math.sin(heading + pdof)])
            change = damage[i] * force
            approach = np.array([math.cos(directions[i]), math.sin(directions[i])])
            speeds.append(float(approach @ (velocities[i] - change)))
            delta.append(change)
        speeds, delta = np.array(speeds), np.array(delta)
        method = "SPIN2 + damage delta-V"
    return Crash3Estimate(
        impact_speed=speeds,
        separation_velocity=np.array(velocities),
        separation_yaw_rate=np.array(yaw_rates),
        delta_v=np.linalg.norm(delta, axis=-1),
        damage_delta_v=damage,
        method=method,
        condition_number=condition,
    )
