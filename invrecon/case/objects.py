"""The ``[[objects]]`` tables of a case file: fixed collision partners (a rigid barrier, a pole).

An object is immovable and rigid. The planar impact takes it as a body of infinite mass and yaw
inertia (zero inverse mass, :func:`invrecon.models.impact.fixed_body`), so it needs no mass,
inertia, dimensions or tires, and it has no crush, separation state or rest position: an
``[[impact.vehicles]]`` entry names it instead of a vehicle, without a speed, and the vehicle's
crush is the whole crush of the impact. docs/case-files.md ("Fixed objects") documents every field.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from invrecon.case._base import Strict, bounded, field_error
from invrecon.case.vehicles import VehicleSpec
from invrecon.validation import MAX_POLE_DIAMETER

_Diameter = bounded("length", 0.0, MAX_POLE_DIAMETER, above=True)

_IMMOVABLE = ("mass", "weight", "yaw_inertia")
_STILL = (
    "tires",
    "wheels",
    "aerodynamics",
    "separation",
    "rest",
    "published_rest",
    "speed",
    "velocity",
    "yaw_rate",
)
_IN_THE_IMPACT = ("heading", "impact_centre", "impact_centre_polar")


def _vehicle_field_rule(key: str) -> str:
    """Why a fixed object has no ``key`` (a field of ``[[vehicles]]``, or of a motion)."""
    if key in _IMMOVABLE:
        return (
            f"a fixed object is immovable: the impact takes it as a body of infinite mass and yaw "
            f"inertia (zero inverse mass), so it has no {key}"
        )
    if key == "crush":
        return (
            "a fixed object is rigid: it takes no crush; the vehicle's profile ([vehicles.crush]) is "
            "the whole crush of the impact"
        )
    if key in _STILL:
        return f"a fixed object does not move: it has no {key}"
    if key in _IN_THE_IMPACT:
        return f"an object's {key} is given in its [[impact.vehicles]] entry, as a vehicle's is"
    return f"a fixed object needs no {key}: only a pole's diameter is given (for the drawings)"


class ObjectSpec(Strict):
    """A fixed collision partner: a rigid barrier (a wall, a bridge abutment) or a pole (a utility
    pole, a tree, a pier) as ``kind``, with an optional pole ``diameter`` [m] for the drawings. It
    has no field of a vehicle: a vehicle's field (or a motion) given here is refused with the reason
    (:func:`_vehicle_field_rule`)."""

    id: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$")]
    kind: Literal["rigid_barrier", "pole"]
    name: str = ""
    diameter: _Diameter | None = None

    @model_validator(mode="before")
    @classmethod
    def _not_a_vehicle(cls, data: Any) -> Any:
        if isinstance(data, dict):
            fields = [*VehicleSpec.model_fields, *_STILL, *_IN_THE_IMPACT]
            given = [key for key in dict.fromkeys(fields) if key in data and key not in ("id", "name")]
            if given:
                first, others = given[0], given[1:]
                rule = _vehicle_field_rule(first)
                if others:
                    rule += f" (also given: {', '.join(others)})"
                value = data[first]
                raise field_error(first, rule, None if isinstance(value, dict | list) else repr(value))
        return data

    @model_validator(mode="after")
    def _diameter_of_a_pole(self) -> ObjectSpec:
        if self.diameter is not None and self.kind != "pole":
            raise field_error(
                "diameter", f"a {self.kind} has no diameter; only a pole has one", f"{self.diameter:g} m"
            )
        return self
