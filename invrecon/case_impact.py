"""The ``[impact]`` section of a case file: planar impact mechanics inputs (issue 4).

The section names two vehicles of ``[[vehicles]]`` by ``id`` and gives, for each, the impact centre
relative to its CG in the vehicle frame, its heading and its velocity and yaw rate before the impact;
and, for the collision, the crush-plane angle, the restitution and the impulse ratio (or its fraction
of the critical ratio). Quantities take units (``"-6.337 ft"``, ``"50 mph"``) or bare SI numbers.
docs/case-files.md documents every field; :func:`planar_impact_inputs` turns a validated case into
the inputs of :func:`invrecon.models.impact.planar_impact`, with the checks that need the vehicles.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated

import jax.numpy as jnp
from pydantic import Field, field_validator, model_validator

from invrecon.models.impact import ImpactVehicle, validate_planar_impact
from invrecon.schema import Angle, AngularVelocity, Length, Number, Speed, Strict

if TYPE_CHECKING:
    from invrecon.case import Case


class ImpactVehicleSpec(Strict):
    """One vehicle's state at impact.

    ``impact_centre`` is (forward, right) of the CG in the vehicle frame. Give ``velocity`` (global
    SAE components, x then y) or ``speed`` (along the heading), not both.
    """

    id: str
    impact_centre: tuple[Length, Length]
    heading: Angle = 0.0
    velocity: tuple[Speed, Speed] | None = None
    speed: Speed | None = None
    yaw_rate: AngularVelocity = 0.0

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
    crush_plane_angle: Angle
    restitution: Number
    impulse_ratio: Number | None = None
    impulse_ratio_fraction: Number | None = None

    @field_validator("restitution")
    @classmethod
    def _restitution_range(cls, value: float) -> float:
        if not 0.0 <= value <= 1.0:
            raise ValueError(
                "is outside [0, 1]: above 1 the collision would create kinetic energy, below 0 "
                "the vehicles would pass through each other"
            )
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


def planar_impact_inputs(case: Case) -> tuple[ImpactVehicle, ImpactVehicle, dict[str, float]]:
    """The two :class:`ImpactVehicle` inputs and the collision keywords of a case's impact section.

    Raises
    ------
    ValueError
        When the case has no impact section, names an unknown vehicle id, or fails
        :func:`invrecon.models.impact.validate_planar_impact` (impact centre more than 1 m outside a
        vehicle's outline, vehicles separating at the impact centre); the message names the field.
    """
    section = case.impact
    if section is None:
        raise ValueError("impact: the case has no [impact] section")
    known = [v.id for v in case.vehicles]
    vehicles = []
    outlines = []
    for index, entry in enumerate(section.vehicles):
        if entry.id not in known:
            raise ValueError(
                f"impact.vehicles[{index}].id = {entry.id!r}: no vehicle has this id; the case has "
                + ", ".join(known)
            )
        spec = case.vehicle(entry.id)
        vehicles.append(
            ImpactVehicle(
                mass=spec.mass_kg,
                yaw_inertia=spec.yaw_inertia,
                impact_centre=jnp.array(entry.impact_centre),
                heading=entry.heading,
                velocity=jnp.array(entry.global_velocity()),
                yaw_rate=entry.yaw_rate,
            )
        )
        outlines.append((spec.length, spec.width, spec.cg_to_front))
    validate_planar_impact(
        vehicles[0], vehicles[1], section.crush_plane_angle, section.restitution, outlines=outlines
    )
    keywords = {"crush_plane_angle": section.crush_plane_angle, "restitution": section.restitution}
    if section.impulse_ratio is not None:
        keywords["impulse_ratio"] = section.impulse_ratio
    else:
        keywords["impulse_ratio_fraction"] = section.impulse_ratio_fraction
    return vehicles[0], vehicles[1], keywords
