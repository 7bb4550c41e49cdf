"""The ``[[vehicles]]`` tables of a case file: dimensions, inertia, tires, wheels, separation and rest.

Each vehicle is what a reconstructionist measures or looks up; quantities take units or bare SI
numbers (see :mod:`invrecon.case._base`). :mod:`invrecon.workflows.inputs` turns a validated vehicle
into the model pytrees.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, model_validator

from invrecon.case._base import (
    Fraction,
    Heading,
    OnVehicle,
    Position,
    Strict,
    Velocity,
    YawRate,
    bounded,
)
from invrecon.case.crush import CrushEvidence
from invrecon.units import STANDARD_GRAVITY
from invrecon.validation import (
    MAX_AERODYNAMIC_AREA,
    MAX_ANGLE_SD,
    MAX_CG_HEIGHT,
    MAX_DRAG_COEFFICIENT,
    MAX_FRICTION,
    MAX_POSITION_SD,
    MAX_SIMULATION_TIME,
    MAX_STEER,
    MAX_TIRE_STIFFNESS,
    MAX_VEHICLE_LENGTH,
    MAX_VEHICLE_MASS,
    MAX_VEHICLE_WIDTH,
    MAX_YAW_INERTIA,
    MIN_VEHICLE_DIMENSION,
    MIN_VEHICLE_MASS,
    MIN_YAW_INERTIA,
)

_Mass = bounded("mass", MIN_VEHICLE_MASS, MAX_VEHICLE_MASS)
_Weight = bounded("force", MIN_VEHICLE_MASS * STANDARD_GRAVITY, MAX_VEHICLE_MASS * STANDARD_GRAVITY)
_YawInertia = bounded("yaw_inertia", MIN_YAW_INERTIA, MAX_YAW_INERTIA)
_Dimension = bounded("length", MIN_VEHICLE_DIMENSION, MAX_VEHICLE_LENGTH)
_Across = bounded("length", MIN_VEHICLE_DIMENSION, MAX_VEHICLE_WIDTH)
_CgHeight = bounded("length", 0.0, MAX_CG_HEIGHT)
_CorneringStiffness = bounded("cornering_stiffness", 0.0, MAX_TIRE_STIFFNESS, above=True)
_LongitudinalStiffness = bounded("force", 0.0, MAX_TIRE_STIFFNESS, above=True)
_FrictionMultiplier = bounded("dimensionless", 0.0, MAX_FRICTION, above=True)
_Slip = bounded("dimensionless", 0.0, 0.99)
_Steer = bounded("angle", -MAX_STEER, MAX_STEER)
_DragCoefficient = bounded("dimensionless", 0.0, MAX_DRAG_COEFFICIENT)
_AerodynamicArea = bounded("area", 0.0, MAX_AERODYNAMIC_AREA)
_PositionSd = bounded("length", 0.0, MAX_POSITION_SD, above=True)
_HeadingSd = bounded("angle", 0.0, MAX_ANGLE_SD, above=True)
_Time = bounded("time", 0.0, MAX_SIMULATION_TIME)


class TireSpec(Strict):
    """Tire properties, the same on all four wheels."""

    cornering_stiffness: _CorneringStiffness
    longitudinal_stiffness: _LongitudinalStiffness
    friction_multiplier: _FrictionMultiplier = 1.0


class WheelSpec(Strict):
    """Post-impact condition of one wheel.

    ``rolling``: free rolling with ``drag`` (rolling, driveline or brake drag as a fraction of the
    wheel's normal load); ``braked``: a longitudinal brake ``slip`` between 0 and 1 through the tire's
    longitudinal stiffness, plus ``drag``; ``locked``: sliding opposite the wheel's velocity.
    """

    condition: Literal["rolling", "braked", "locked"] = "rolling"
    drag: Fraction = 0.0
    slip: _Slip = 0.0
    steer: _Steer = 0.0

    @model_validator(mode="after")
    def _slip_only_when_braked(self) -> WheelSpec:
        if self.slip > 0.0 and self.condition != "braked":
            raise ValueError(
                f"slip = {self.slip} is given for a {self.condition!r} wheel; "
                "a brake slip applies only to condition = 'braked'"
            )
        return self


class WheelsSpec(Strict):
    """The four wheels: left front, right front, left rear, right rear."""

    lf: WheelSpec = WheelSpec()
    rf: WheelSpec = WheelSpec()
    lr: WheelSpec = WheelSpec()
    rr: WheelSpec = WheelSpec()


class AerodynamicsSpec(Strict):
    """Aerodynamic drag as in SAE 2020-01-0639: frontal and side drag, side force behind the CG."""

    frontal_drag_coefficient: _DragCoefficient
    frontal_area: _AerodynamicArea
    side_drag_coefficient: _DragCoefficient
    side_area: _AerodynamicArea
    side_force_arm: OnVehicle = 0.0


class SeparationSpec(Strict):
    """The vehicle's state at separation: CG position, heading, local velocities, yaw rate."""

    x: Position = 0.0
    y: Position = 0.0
    heading: Heading = 0.0
    forward_velocity: Velocity
    lateral_velocity: Velocity = 0.0
    yaw_rate: YawRate = 0.0


class RestSpec(Strict):
    """The measured rest position and heading of the CG, with standard deviations."""

    x: Position
    y: Position
    heading: Heading
    x_sd: _PositionSd = 0.15
    y_sd: _PositionSd = 0.15
    heading_sd: _HeadingSd = math.radians(2.0)


class PublishedRestSpec(Strict):
    """A rest position published by another program for the same run, kept for comparison."""

    source: str
    x: Position
    y: Position
    heading: Heading | None = None
    time: _Time | None = None
    note: str = ""


SPIN_OUT_FIELDS = ("cg_to_front_axle", "cg_to_rear_axle", "cg_height", "tires")
"""Vehicle fields that only the spin-out models use (with the tracks): optional in a case that
runs only crush or impact analyses, required when a trajectory, SPIN2 or a solve to rest runs."""


class VehicleSpec(Strict):
    """One vehicle: what a reconstructionist measures or looks up.

    The axle distances, tracks, CG height and tires are needed only by the models that run the
    vehicle to rest (:data:`SPIN_OUT_FIELDS`); :meth:`require_chassis` names those missing.
    """

    id: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$")]
    name: str = ""
    mass: _Mass | None = None
    weight: _Weight | None = None
    yaw_inertia: _YawInertia
    cg_to_front_axle: _Dimension | None = None
    cg_to_rear_axle: _Dimension | None = None
    track: _Across | None = None
    front_track: _Across | None = None
    rear_track: _Across | None = None
    cg_height: _CgHeight | None = None
    length: _Dimension
    width: _Across
    cg_to_front: _Dimension
    roll_couple_distribution: Fraction = 0.5
    tires: TireSpec | None = None
    wheels: WheelsSpec = WheelsSpec()
    aerodynamics: AerodynamicsSpec | None = None
    separation: SeparationSpec | None = None
    rest: RestSpec | None = None
    published_rest: list[PublishedRestSpec] = []
    crush: CrushEvidence | None = None

    @model_validator(mode="after")
    def _consistent(self) -> VehicleSpec:
        problems = []
        if (self.mass is None) == (self.weight is None):
            problems.append("give exactly one of mass or weight")
        if self.track is not None and (self.front_track or self.rear_track):
            problems.append("give track, or front_track and rear_track, not both")
        if self.track is None and (self.front_track is None) != (self.rear_track is None):
            problems.append("give track, or both front_track and rear_track")
        if self.cg_to_front >= self.length:
            problems.append(
                f"cg_to_front = {self.cg_to_front:.4g} m is not less than length = "
                f"{self.length:.4g} m: the CG must lie inside the body"
            )
        if self.cg_to_front_axle is not None and self.cg_to_front_axle >= self.cg_to_front:
            problems.append(
                f"cg_to_front_axle = {self.cg_to_front_axle:.4g} m is not less than cg_to_front = "
                f"{self.cg_to_front:.4g} m: the front axle must lie inside the body"
            )
        if self.cg_to_rear_axle is not None and self.cg_to_rear_axle >= self.length - self.cg_to_front:
            problems.append(
                f"cg_to_rear_axle = {self.cg_to_rear_axle:.4g} m is not less than the CG-to-rear "
                f"distance {self.length - self.cg_to_front:.4g} m: the rear axle must lie inside"
            )
        if problems:
            raise ValueError("; ".join(problems))
        return self

    @property
    def mass_kg(self) -> float:
        """Mass [kg], from ``mass`` or ``weight``."""
        return self.mass if self.mass is not None else self.weight / STANDARD_GRAVITY

    @property
    def tracks(self) -> tuple[float, float]:
        """(front, rear) track widths [m], from ``track`` or ``front_track`` and ``rear_track``."""
        self.require_chassis("the track widths")
        if self.track is not None:
            return self.track, self.track
        return self.front_track, self.rear_track

    def missing_chassis(self) -> list[str]:
        """The fields a spin-out (tire forces, load transfer, SPIN2) needs that this vehicle lacks."""
        missing = [name for name in SPIN_OUT_FIELDS if getattr(self, name) is None]
        if self.track is None and self.front_track is None:
            missing.append("track (or front_track and rear_track)")
        return missing

    def require_chassis(self, purpose: str) -> None:
        """Raise ValueError naming the missing spin-out fields, if any, for ``purpose``."""
        missing = self.missing_chassis()
        if missing:
            fields = ", ".join(f"vehicles (id {self.id!r}).{name}" for name in missing)
            raise ValueError(
                f"{fields}: missing; {purpose} needs them (a crush or impact analysis runs without "
                "them, a spin-out does not)"
            )

    @property
    def wheel_list(self) -> tuple[WheelSpec, WheelSpec, WheelSpec, WheelSpec]:
        """The four wheels in the model's order: lf, rf, lr, rr."""
        return (self.wheels.lf, self.wheels.rf, self.wheels.lr, self.wheels.rr)
