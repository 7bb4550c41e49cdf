"""The ``[impact]`` section of a case file: planar impact mechanics inputs.

The section names two vehicles of ``[[vehicles]]`` by ``id`` (or one vehicle and a fixed object of
``[[objects]]``) and gives, for each, the impact centre relative to its CG in the vehicle frame (as
forward and right components, or as a distance and an angle, as worksheets print it), its heading
and its velocity and yaw rate before the impact; and, for the collision, the crush-plane angle, the
restitution and the impulse ratio (or its fraction of the critical ratio). An object's entry gives
no motion (it is fixed) and its impact centre defaults to [0, 0]; the case
(:class:`invrecon.case.Case`) checks which entries name objects. Quantities take units
(``"-6.337 ft"``, ``"50 mph"``) or bare SI numbers.
docs/case-files.md documents every field; :func:`invrecon.workflows.impact.planar_impact_inputs`
turns a validated case into the inputs of :func:`invrecon.models.impact.planar_impact`, with the
checks that need the vehicles.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field, field_validator, model_validator

from invrecon.case._base import Direction, Heading, Number, OnVehicle, Strict, Velocity, YawRate, bounded
from invrecon.validation import MAX_IMPULSE_RATIO, MAX_VEHICLE_LENGTH, validate_restitution

_ImpulseRatio = bounded("dimensionless", -MAX_IMPULSE_RATIO, MAX_IMPULSE_RATIO)
_Distance = bounded("length", 0.0, MAX_VEHICLE_LENGTH)


class PolarPointSpec(Strict):
    """A point of a vehicle as worksheets print the impact centre: its ``distance`` [m] from the CG
    and the ``angle`` [rad] of that line from the forward axis, positive towards the left
    (counter-clockwise seen from above; 90 deg is straight left, -90 deg straight right)."""

    distance: _Distance
    angle: Direction

    def forward_right(self) -> tuple[float, float]:
        """The point's (forward, right) components [m] in the vehicle frame."""
        return (self.distance * math.cos(self.angle), -self.distance * math.sin(self.angle))


class ImpactVehicleSpec(Strict):
    """One vehicle's (or a fixed object's) state at impact.

    ``impact_centre`` is (forward, right) of the CG in the vehicle frame; or give it as
    ``impact_centre_polar`` (distance and angle, :class:`PolarPointSpec`), which then fills
    ``impact_centre``. Give ``velocity`` (global SAE components, x then y) or ``speed`` (along the
    heading), not both. A vehicle's entry needs one of each pair, an object's entry neither; the
    case checks that (it knows which ids are objects) and fills an object's impact centre.
    """

    id: str
    impact_centre: tuple[OnVehicle, OnVehicle] | None = None
    impact_centre_polar: PolarPointSpec | None = None
    heading: Heading = 0.0
    velocity: tuple[Velocity, Velocity] | None = None
    speed: Velocity | None = None
    yaw_rate: YawRate = 0.0

    @model_validator(mode="after")
    def _one_velocity(self) -> ImpactVehicleSpec:
        if self.velocity is not None and self.speed is not None:
            raise ValueError("give exactly one of velocity (global x, y) and speed (along heading)")
        return self

    @model_validator(mode="after")
    def _one_impact_centre(self) -> ImpactVehicleSpec:
        if self.impact_centre is not None and self.impact_centre_polar is not None:
            raise ValueError(
                "give exactly one of impact_centre = [forward, right] and impact_centre_polar = "
                "{distance, angle} (angle from the forward axis, positive towards the left)"
            )
        if self.impact_centre_polar is not None:
            # Still inside validation, before anyone holds the frozen model: fill the Cartesian form
            # that the models read.
            object.__setattr__(self, "impact_centre", self.impact_centre_polar.forward_right())
        return self

    def global_velocity(self) -> tuple[float, float]:
        """The CG velocity before the impact, global SAE axes [m/s]; zero where none is given (a
        fixed object's entry)."""
        if self.velocity is not None:
            return self.velocity
        if self.speed is None:
            return (0.0, 0.0)
        return (self.speed * math.cos(self.heading), self.speed * math.sin(self.heading))


class ImpactSection(Strict):
    """The ``[impact]`` table: two vehicles (or a vehicle and a fixed object) and the collision
    parameters."""

    vehicles: Annotated[list[ImpactVehicleSpec], Field(min_length=2, max_length=2)]
    crush_plane_angle: Direction
    restitution: Number
    impulse_ratio: _ImpulseRatio | None = None
    impulse_ratio_fraction: _ImpulseRatio | None = None

    @field_validator("restitution")
    @classmethod
    def _restitution_range(cls, value: float) -> float:
        validate_restitution(value)
        return value

    @model_validator(mode="after")
    def _one_ratio(self) -> ImpactSection:
        if (self.impulse_ratio is None) == (self.impulse_ratio_fraction is None):
            raise ValueError(
                "give exactly one of impulse_ratio (mu) and impulse_ratio_fraction (mu / mu0; "
                "1 = common velocity at the impact centre)"
            )
        if self.vehicles[0].id == self.vehicles[1].id:
            raise ValueError(f"vehicles: both entries name {self.vehicles[0].id!r}; name two")
        return self
