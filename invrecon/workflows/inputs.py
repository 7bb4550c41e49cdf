"""From a validated case to the models' inputs: vehicle, wheel, scene and separation pytrees (SI).

Each function enables JAX's float64 (:func:`invrecon.config.enable_float64`) before it builds arrays,
so the workflows, the inverse problem and a library user who starts here all run the models in
double precision.
"""

from __future__ import annotations

import jax.numpy as jnp

from invrecon.case import Case, VehicleSpec
from invrecon.case.vehicles import AerodynamicsSpec
from invrecon.config import enable_float64
from invrecon.models.trajectory import (
    DEFAULT_DT,
    FrictionZone,
    PlanarState,
    Scene,
    Settings,
    separation_state,
)
from invrecon.vehicle import Aerodynamics, Tire, Vehicle, WheelConditions, build_vehicle


def vehicle_model(spec: VehicleSpec) -> Vehicle:
    """The case vehicle as a :class:`invrecon.vehicle.Vehicle` pytree (SI).

    Raises ValueError naming the spin-out fields the case does not give.
    """
    enable_float64()
    spec.require_chassis("the spin-out model")
    front, rear = spec.tracks
    return build_vehicle(
        mass=spec.mass_kg,
        yaw_inertia=spec.yaw_inertia,
        cg_to_front_axle=spec.cg_to_front_axle,
        cg_to_rear_axle=spec.cg_to_rear_axle,
        front_track=front,
        rear_track=rear,
        cg_height=spec.cg_height,
        length=spec.length,
        width=spec.width,
        cg_to_front=spec.cg_to_front,
        roll_couple_distribution=spec.roll_couple_distribution,
        tire=Tire(
            cornering_stiffness=spec.tires.cornering_stiffness,
            longitudinal_stiffness=spec.tires.longitudinal_stiffness,
            friction_multiplier=spec.tires.friction_multiplier,
        ),
        aerodynamics=_aerodynamics(spec.aerodynamics),
    )


def wheel_conditions(spec: VehicleSpec) -> WheelConditions:
    """The post-impact wheel conditions as a pytree, in the order lf, rf, lr, rr."""
    enable_float64()
    wheels = spec.wheel_list
    return WheelConditions.from_lists(
        drag=[w.drag for w in wheels],
        slip=[w.slip for w in wheels],
        locked=[1.0 if w.condition == "locked" else 0.0 for w in wheels],
        steer=[w.steer for w in wheels],
    )


def _aerodynamics(spec: AerodynamicsSpec | None) -> Aerodynamics:
    if spec is None:
        return Aerodynamics.off()
    return Aerodynamics(
        frontal_drag_area=spec.frontal_drag_coefficient * spec.frontal_area,
        side_drag_area=spec.side_drag_coefficient * spec.side_area,
        side_force_arm=spec.side_force_arm,
    )


def scene_from_case(case: Case) -> Scene:
    """The case's scene as a :class:`Scene` pytree (SI)."""
    enable_float64()
    zones = tuple(
        FrictionZone(vertices=jnp.asarray(zone.polygon, dtype=float), multiplier=zone.multiplier)
        for zone in case.scene.friction_zones
    )
    return Scene(friction=case.scene.friction, zones=zones, air_density=case.scene.air_density)


def settings_from_case(case: Case, dt: float | None = None) -> Settings:
    """Integration settings: ``dt`` if given, else the case's, else :data:`DEFAULT_DT`."""
    step = dt if dt is not None else case.simulation.dt
    return Settings(
        dt=step if step is not None else DEFAULT_DT,
        max_time=case.simulation.max_time,
        stop_speed=case.simulation.stop_speed,
        stop_yaw_rate=case.simulation.stop_yaw_rate,
        locate_stop=case.simulation.stop == "located",
    )


def initial_state(spec: VehicleSpec) -> PlanarState:
    """The separation state of a vehicle; the case must give one."""
    enable_float64()
    sep = spec.separation
    if sep is None:
        raise ValueError(
            f"vehicles (id {spec.id!r}).separation: missing; a simulation starts from a separation state "
            "(x, y, heading, forward_velocity, lateral_velocity, yaw_rate)"
        )
    return separation_state(
        sep.x, sep.y, sep.heading, sep.forward_velocity, sep.lateral_velocity, sep.yaw_rate
    )
