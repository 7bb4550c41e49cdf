"""Building blocks of the case-file schema: the strict base table and quantity types.

Every table of a case file derives from :class:`Strict` (unknown keys are errors, values frozen);
every quantity field uses one of the annotated types below, which read a number (SI) or a string
with a unit through :func:`invrecon.units.to_si` and store the SI magnitude.
"""

from __future__ import annotations

from typing import Annotated

from annotated_types import Ge, Le
from pydantic import BaseModel, BeforeValidator, ConfigDict

from invrecon.units import to_si


class Strict(BaseModel):
    """Base of every case-file table: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


def si(kind: str) -> BeforeValidator:
    """A validator that converts a quantity of ``kind`` (see :data:`invrecon.units.SI_UNITS`) to SI."""
    return BeforeValidator(lambda value: to_si(value, kind))


Length = Annotated[float, si("length")]
Area = Annotated[float, si("area")]
Mass = Annotated[float, si("mass")]
Force = Annotated[float, si("force")]
Time = Annotated[float, si("time")]
Speed = Annotated[float, si("speed")]
Angle = Annotated[float, si("angle")]
AngularVelocity = Annotated[float, si("angular_velocity")]
YawInertia = Annotated[float, si("yaw_inertia")]
CorneringStiffness = Annotated[float, si("cornering_stiffness")]
ForcePerWidth = Annotated[float, si("force_per_width")]
StiffnessPerWidth = Annotated[float, si("stiffness_per_width")]
Density = Annotated[float, si("density")]
Number = Annotated[float, si("dimensionless")]
Fraction = Annotated[float, si("dimensionless"), Ge(0.0), Le(1.0)]
