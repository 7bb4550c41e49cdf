"""A case's vehicles from separation to rest: the planar spin-out simulation and SPIN2."""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import numpy as np

from invrecon.case import Case, VehicleSpec
from invrecon.models.impact import check_physical_impulse, planar_impact
from invrecon.models.spin import Spin2Separation, spin2_separation
from invrecon.models.trajectory import PlanarState, Rest, rest_state, steps_taken, trajectory
from invrecon.vehicle import Vehicle
from invrecon.workflows.impact import impact_positions, planar_impact_inputs
from invrecon.workflows.inputs import (
    initial_state,
    scene_from_case,
    settings_from_case,
    vehicle_model,
    wheel_conditions,
)


@dataclasses.dataclass(frozen=True)
class VehicleRun:
    """One vehicle's simulated spin-out (SI), with its time history when asked for."""

    vehicle_id: str
    rest_x: float
    rest_y: float
    rest_heading: float
    rest_time: float
    stopped: bool
    dt: float
    evidence_miss: float
    has_evidence: bool
    separation: tuple[float, float, float, float, float, float]
    """The state the run starts from: x [m], y [m], heading [rad], V_X, V_Y [m/s], r [rad/s]."""
    from_impact: bool = False
    """Whether that state is the impact's (:func:`separation_from_impact`), not the case's."""
    history: np.ndarray | None = None


_rest = jax.jit(rest_state, static_argnames="settings")
_history = jax.jit(trajectory, static_argnames="settings")
_static_wheel_loads = jax.jit(Vehicle.static_wheel_loads)
# One compiled function: run eagerly, its operations would be a dispatch each.


def simulate_vehicle(
    case: Case,
    spec: VehicleSpec,
    dt: float | None = None,
    history: bool = False,
    separation: PlanarState | None = None,
) -> VehicleRun:
    """Simulate one vehicle of ``case`` to rest from ``separation``, by default its
    ``[vehicles.separation]`` state."""
    settings = settings_from_case(case, dt)
    from_impact = separation is not None
    if separation is None:
        separation = initial_state(spec)
    args = (vehicle_model(spec), wheel_conditions(spec), scene_from_case(case), separation)
    states = None
    if history:
        result = _history(*args, settings=settings)
        rest: Rest = result.rest
        steps = steps_taken(float(rest.time), settings.dt)
        states = np.asarray(result.states[: steps + 1])
    else:
        rest = _rest(*args, settings=settings)
    x, y, heading = float(rest.state.x), float(rest.state.y), float(rest.state.heading)
    miss = math.nan
    if spec.rest is not None:
        miss = math.hypot(x - spec.rest.x, y - spec.rest.y)
    return VehicleRun(
        vehicle_id=spec.id,
        rest_x=x,
        rest_y=y,
        rest_heading=heading,
        rest_time=float(rest.time),
        stopped=bool(rest.stopped),
        dt=settings.dt,
        evidence_miss=miss,
        has_evidence=spec.rest is not None,
        separation=tuple(
            float(value)
            for value in (
                separation.x,
                separation.y,
                separation.heading,
                separation.velocity_x,
                separation.velocity_y,
                separation.yaw_rate,
            )
        ),
        from_impact=from_impact,
        history=states,
    )


def simulate_case(case: Case, dt: float | None = None, history: bool = False) -> list[VehicleRun]:
    """Simulate every vehicle of ``case`` that has a separation state to rest; where none has, every
    impacting vehicle from the impact (:func:`separation_from_impact`)."""
    specs = [spec for spec in case.vehicles if spec.separation is not None]
    if specs:
        return [simulate_vehicle(case, spec, dt, history) for spec in specs]
    if case.impact is None:
        raise ValueError(
            "vehicles[*].separation: no vehicle has a separation state and the case has no [impact] "
            "section; simulate starts from one or the other"
        )
    return [
        simulate_vehicle(case, spec, dt, history, separation)
        for spec, separation in separation_from_impact(case)
    ]


def separation_from_impact(case: Case) -> list[tuple[VehicleSpec, PlanarState]]:
    """Each impacting vehicle's state at separation: planar impact mechanics at the case's
    ``[impact]`` (speeds, restitution, impulse ratio), the impact being instantaneous.

    The forward chain of the solve (impact -> separation -> rest, docs/inverse.md) at the case's
    values: each vehicle separates at its CG position at impact
    (:func:`invrecon.workflows.impact.impact_positions`: ``[[solve.vehicles]]``'s, or placed by the
    impact geometry), its ``[impact]`` heading, and the impact's post-impact velocity and yaw rate.
    A fixed object does not move and is not simulated.

    Raises
    ------
    ValueError
        Naming the field: an impact that :func:`planar_impact_inputs` or
        :func:`check_physical_impulse` refuses, CG positions that part the impact centres
        (:func:`impact_positions`).
    """
    *vehicles, keywords = planar_impact_inputs(case)
    result = planar_impact(*vehicles, **keywords)
    check_physical_impulse(result)
    ids = [entry.id for entry in case.impact.vehicles]
    positions = impact_positions(case, tuple(vehicles))
    moving = [i for i, vid in enumerate(ids) if case.fixed_object(vid) is None]
    return [
        (
            case.vehicle(ids[i]),
            PlanarState(
                x=positions[i][0],
                y=positions[i][1],
                heading=float(vehicles[i].heading),
                velocity_x=float(result.post_velocity[i][0]),
                velocity_y=float(result.post_velocity[i][1]),
                yaw_rate=float(result.post_yaw_rate[i]),
            ),
        )
        for i in moving
    ]


def deceleration_fraction(spec: VehicleSpec, friction: float) -> float:
    """SPIN2's theta: the load-weighted share of full braking over the four wheels.

    A locked wheel counts 1; a rolling or braked wheel its drag over the friction, plus for a brake
    slip s the brush force C_s s / (1 - s) over the friction force, at most 1.
    """
    vehicle = vehicle_model(spec)
    loads = np.asarray(_static_wheel_loads(vehicle))
    wheels = spec.wheel_list
    shares = []
    for wheel, load in zip(wheels, loads, strict=True):
        if wheel.condition == "locked":
            shares.append(1.0)
            continue
        brake = spec.tires.longitudinal_stiffness * wheel.slip / (1.0 - wheel.slip)
        shares.append(min(1.0, wheel.drag / friction + brake / (friction * load)))
    return float(np.dot(shares, loads) / loads.sum())


class Spin2Parameters(NamedTuple):
    """SPIN2's vehicle and road inputs [SI]: a + b, k^2, mu and theta."""

    wheelbase: float
    radius_of_gyration_squared: float
    friction: float
    deceleration_fraction: float


def spin2_parameters(case: Case, spec: VehicleSpec) -> Spin2Parameters:
    """The wheelbase and k^2 of the vehicle, mu from the scene and tire, theta from
    :func:`deceleration_fraction`."""
    vehicle = vehicle_model(spec)
    return Spin2Parameters(
        float(vehicle.wheelbase),
        float(vehicle.radius_of_gyration_squared),
        case.scene.friction * spec.tires.friction_multiplier,
        deceleration_fraction(spec, case.scene.friction),
    )


def spin2_to_rest(case: Case, spec: VehicleSpec, x: float, y: float, heading: float) -> Spin2Separation:
    """SPIN2 separation velocities of ``spec`` from (x [m], y [m], heading [rad]) to its rest evidence,
    with :func:`spin2_parameters`."""
    return spin2_separation(
        x, y, heading, spec.rest.x, spec.rest.y, spec.rest.heading, *spin2_parameters(case, spec)
    )


@dataclasses.dataclass(frozen=True)
class Spin2Result:
    """SPIN2 separation velocities of one vehicle (SI)."""

    vehicle_id: str
    speed: float
    forward_velocity: float
    lateral_velocity: float
    yaw_rate: float
    branch: str
    theta: float


def spin2_case(case: Case) -> list[Spin2Result]:
    """SPIN2 for every vehicle with both a separation state and rest evidence."""
    results = []
    for spec in case.vehicles:
        if spec.separation is None or spec.rest is None:
            continue
        theta = deceleration_fraction(spec, case.scene.friction)
        out = spin2_to_rest(case, spec, spec.separation.x, spec.separation.y, spec.separation.heading)
        results.append(
            Spin2Result(
                vehicle_id=spec.id,
                speed=float(out.speed),
                forward_velocity=float(out.forward_velocity),
                lateral_velocity=float(out.lateral_velocity),
                yaw_rate=float(out.yaw_rate),
                branch="path ratio (5.0-9.0)" if bool(out.path_ratio_branch) else "general (10.0-11.0)",
                theta=theta,
            )
        )
    if not results:
        raise ValueError(
            "vehicles[*]: SPIN2 needs a vehicle with both a separation state and rest evidence "
            "([vehicles.separation] and [vehicles.rest])"
        )
    return results
