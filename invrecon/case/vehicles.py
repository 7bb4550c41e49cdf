"""The ``[[vehicles]]`` tables of a case file: dimensions, inertia, tires, wheels, separation and rest.

Each vehicle is what a reconstructionist measures or looks up; quantities take units or bare SI
numbers (see :mod:`invrecon.case._base`). :mod:`invrecon.workflows.inputs` turns a validated vehicle
into the model pytrees.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from annotated_types import Ge, Gt, Le
from pydantic import Field, model_validator

from invrecon.case._base import (
    Angle,
    AngularVelocity,
    Area,
    CorneringStiffness,
    Force,
    Fraction,
    Length,
    Mass,
    Speed,
    Strict,
    Time,
    YawInertia,
)
from invrecon.case.crush import CrushEvidence
from invrecon.units import STANDARD_GRAVITY

PositiveLength = Annotated[Length, Gt(0.0)]
NonNegativeLength = Annotated[Length, Ge(0.0)]
StandardDeviationLength = Annotated[Length, Gt(0.0)]
StandardDeviationAngle = Annotated[Angle, Gt(0.0)]


class TireSpec(Strict):
    """Tire properties, the same on all four wheels."""

    cornering_stiffness: Annotated[CorneringStiffness, Gt(0.0)]
    longitudinal_stiffness: Annotated[Force, Gt(0.0)]
    friction_multiplier: Annotated[float, Gt(0.0), Le(2.0)] = 1.0


class WheelSpec(Strict):
    """Post-impact condition of one wheel.

    ``rolling``: free rolling with ``drag`` (rolling, driveline or brake drag as a fraction of the
    wheel's normal load); ``braked``: a longitudinal brake ``slip`` between 0 and 1 through the tire's
    longitudinal stiffness, plus ``drag``; ``locked``: sliding opposite the wheel's velocity.
    """

    condition: Literal["rolling", "braked", "locked"] = "rolling"
    drag: Fraction = 0.0
    slip: Annotated[float, Ge(0.0), Le(0.99)] = 0.0
    steer: Angle = 0.0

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

    frontal_drag_coefficient: Annotated[float, Ge(0.0)]
    frontal_area: Annotated[Area, Ge(0.0)]
    side_drag_coefficient: Annotated[float, Ge(0.0)]
    side_area: Annotated[Area, Ge(0.0)]
    side_force_arm: Length = 0.0


class SeparationSpec(Strict):
    """The vehicle's state at separation: CG position, heading, local velocities, yaw rate."""

    x: Length = 0.0
    y: Length = 0.0
    heading: Angle = 0.0
    forward_velocity: Speed
    lateral_velocity: Speed = 0.0
    yaw_rate: AngularVelocity = 0.0


class RestSpec(Strict):
    """The measured rest position and heading of the CG, with standard deviations."""

    x: Length
    y: Length
    heading: Angle
    x_sd: StandardDeviationLength = 0.15
    y_sd: StandardDeviationLength = 0.15
    heading_sd: StandardDeviationAngle = math.radians(2.0)


class PublishedRestSpec(Strict):
    """A rest position published by another program for the same run, kept for comparison."""

    source: str
    x: Length
    y: Length
    heading: Angle | None = None
    time: Time | None = None
    note: str = ""


class VehicleSpec(Strict):
    """One vehicle: what a reconstructionist measures or looks up."""

    id: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$")]
    name: str = ""
    mass: Annotated[Mass, Gt(0.0)] | None = None
    weight: Annotated[Force, Gt(0.0)] | None = None
    yaw_inertia: Annotated[YawInertia, Gt(0.0)]
    cg_to_front_axle: PositiveLength
    cg_to_rear_axle: PositiveLength
    track: PositiveLength | None = None
    front_track: PositiveLength | None = None
    rear_track: PositiveLength | None = None
    cg_height: NonNegativeLength
    length: PositiveLength
    width: PositiveLength
    cg_to_front: PositiveLength
    roll_couple_distribution: Fraction = 0.5
    tires: TireSpec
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
        if self.track is None and (self.front_track is None or self.rear_track is None):
            problems.append("give track, or both front_track and rear_track")
        if self.cg_to_front >= self.length:
            problems.append(
                f"cg_to_front = {self.cg_to_front:.4g} m is not less than length = "
                f"{self.length:.4g} m: the CG must lie inside the body"
            )
        if self.cg_to_front_axle >= self.cg_to_front:
            problems.append(
                f"cg_to_front_axle = {self.cg_to_front_axle:.4g} m is not less than cg_to_front = "
                f"{self.cg_to_front:.4g} m: the front axle must lie inside the body"
            )
        if self.cg_to_rear_axle >= self.length - self.cg_to_front:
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
        if self.track is not None:
            return self.track, self.track
        return self.front_track, self.rear_track

    @property
    def wheel_list(self) -> tuple[WheelSpec, WheelSpec, WheelSpec, WheelSpec]:
        """The four wheels in the model's order: lf, rf, lr, rr."""
        return (self.wheels.lf, self.wheels.rf, self.wheels.lr, self.wheels.rr)
