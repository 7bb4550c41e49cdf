"""The ``[impact]`` section of a case file: planar impact mechanics inputs.

The section names two vehicles of ``[[vehicles]]`` by ``id`` and gives, for each, the impact centre
relative to its CG in the vehicle frame, its heading and its velocity and yaw rate before the impact;
and, for the collision, the crush-plane angle, the restitution and the impulse ratio (or its fraction
of the critical ratio). Quantities take units (``"-6.337 ft"``, ``"50 mph"``) or bare SI numbers.
docs/case-files.md documents every field; :func:`invrecon.workflows.impact.planar_impact_inputs`
turns a validated case into the inputs of :func:`invrecon.models.impact.planar_impact`, with the
checks that need the vehicles.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field, field_validator, model_validator

from invrecon.case._base import Direction, Heading, Number, OnVehicle, Strict, Velocity, YawRate, bounded
from invrecon.validation import MAX_IMPULSE_RATIO, validate_restitution

_ImpulseRatio = bounded("dimensionless", -MAX_IMPULSE_RATIO, MAX_IMPULSE_RATIO)


class ImpactVehicleSpec(Strict):
    """One vehicle's state at impact.

    ``impact_centre`` is (forward, right) of the CG in the vehicle frame. Give ``velocity`` (global
    SAE components, x then y) or ``speed`` (along the heading), not both.
    """

    id: str
    impact_centre: tuple[OnVehicle, OnVehicle]
    heading: Heading = 0.0
    velocity: tuple[Velocity, Velocity] | None = None
    speed: Velocity | None = None
    yaw_rate: YawRate = 0.0

    @model_validator(mode="after")
    def _one_velocity(self) -> ImpactVehicleSpec:
        if (self.velocity is None) == (self.speed is None):
            raise ValueError("give exactly one of velocity (global x, y) and speed (along heading)")
        return self

    def global_velocity(self) -> tuple[float, float]:
        """The CG velocity before the impact, global SAE axes [m/s]."""
        if self.velocity is not None:
            return self.velocity
        return (self.speed * math.cos(self.heading), self.speed * math.sin(self.heading))


class ImpactSection(Strict):
    """The ``[impact]`` table: two vehicles and the collision parameters."""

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
