"""Building blocks of the case-file schema: the strict base table and quantity types.

Every table of a case file derives from :class:`Strict` (unknown keys are errors, values frozen);
every quantity field uses one of the annotated types below, which read a number (SI) or a string
with a unit through :func:`invrecon.units.to_si` and store the SI magnitude, or a type made by
:func:`bounded`, which also checks the field's range (the limits are in :mod:`invrecon.validation`).
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict
from pydantic_core import PydanticCustomError

from invrecon.units import DEGREE, SI_UNITS, to_si
from invrecon.validation import (
    MAX_DIRECTION,
    MAX_HEADING,
    MAX_POSITION,
    MAX_SPEED,
    MAX_VEHICLE_LENGTH,
    MAX_YAW_RATE,
    validate_range,
)

# The unit a range is shown in, and its size in SI, where it is not the SI unit.
_SHOWN_UNITS: dict[str, tuple[str, float]] = {"angle": ("deg", DEGREE), "angular_velocity": ("deg/s", DEGREE)}


class Strict(BaseModel):
    """Base of every case-file table: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


def si(kind: str) -> BeforeValidator:
    """A validator that converts a quantity of ``kind`` (see :data:`invrecon.units.SI_UNITS`) to SI."""
    return BeforeValidator(lambda value: to_si(value, kind))


def bounded(kind: str, low: float, high: float, *, above: bool = False) -> Any:
    """A quantity of ``kind`` that must lie in [low, high], or (low, high] with ``above`` [SI].

    The message of a value out of range shows the range in the SI unit of ``kind`` (angles and
    angular velocities in degrees).
    """
    unit, scale = _SHOWN_UNITS.get(kind, (SI_UNITS[kind], 1.0))

    def in_range(value: float) -> float:
        validate_range(value, low, high, unit=unit, scale=scale, above=above)
        return value

    return Annotated[float, si(kind), AfterValidator(in_range)]


Length = Annotated[float, si("length")]
"""A length [m] whose range its field's validator checks (a crush profile's depths)."""
Number = Annotated[float, si("dimensionless")]
"""A number [-] whose range its field's validator checks (a restitution)."""
Fraction = bounded("dimensionless", 0.0, 1.0)
"""A share [-] in [0, 1]."""
Position = bounded("length", -MAX_POSITION, MAX_POSITION)
"""A coordinate [m] in the ground frame."""
OnVehicle = bounded("length", -MAX_VEHICLE_LENGTH, MAX_VEHICLE_LENGTH)
"""A signed distance [m] measured on a vehicle (an offset, an arm, an impact centre)."""
Heading = bounded("angle", -MAX_HEADING, MAX_HEADING)
"""A continuous heading [rad] (whole turns count)."""
Direction = bounded("angle", -MAX_DIRECTION, MAX_DIRECTION)
"""A direction [rad]: a PDOF or a crush plane."""
Velocity = bounded("speed", -MAX_SPEED, MAX_SPEED)
"""A signed speed or velocity component [m/s]."""
PositiveSpeed = bounded("speed", 0.0, MAX_SPEED, above=True)
"""A speed [m/s] above 0 (a bound or a standard deviation)."""
YawRate = bounded("angular_velocity", -MAX_YAW_RATE, MAX_YAW_RATE)
"""A yaw rate [rad/s], clockwise positive."""


FIELD_ERROR = "case_field"
"""The pydantic error type of :func:`field_error`: the loader names ``ctx["field"]`` in the message."""


def field_error(field: str, rule: str, shown: str | None = None) -> PydanticCustomError:
    """An error of a check that spans fields or tables, for the dotted ``field`` it concerns
    (relative to the table whose validator raises it), with the value found there as ``shown``
    text (None: not shown) and the ``rule``; the loader writes it as ``field = shown: rule``, as it
    writes a field's own errors."""
    return PydanticCustomError(FIELD_ERROR, "{rule}", {"field": field, "rule": rule, "shown": shown})
