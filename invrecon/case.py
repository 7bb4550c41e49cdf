"""Case files: TOML, validated with pydantic, converted to SI.

A case file starts with ``schema = 1``, holds a ``[scene]`` table, an array of tables ``[[vehicles]]``
(each with an ``id``), and optional sections that later models add (``[impact]``, crush evidence per
vehicle). Quantities are strings with units (``"3186 lbf"``, ``"42.1 mph"``) or bare SI numbers. Unknown
keys are errors, and every error of a file is reported at once, each naming the file, the dotted field,
the value and the rule (see :class:`CaseError`). docs/case-files.md documents every field.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from annotated_types import Ge, Gt, Le
from pydantic import (
    Field,
    ValidationError,
    model_validator,
)

from invrecon.case_crush import CrushEvidence
from invrecon.case_impact import ImpactSection
from invrecon.case_solve import EdrRecord, SolveSection
from invrecon.schema import (
    Angle,
    AngularVelocity,
    Area,
    CorneringStiffness,
    Density,
    Force,
    Fraction,
    Length,
    Mass,
    Speed,
    Strict,
    Time,
    YawInertia,
)
from invrecon.units import STANDARD_GRAVITY, to_si
from invrecon.vehicle import Aerodynamics, Tire, Vehicle, WheelConditions, build_vehicle

SCHEMA_VERSION = 1


class CaseError(ValueError):
    """A case file that cannot be used; ``messages`` lists every problem found, one per field."""

    def __init__(self, messages: list[str]):
        self.messages = messages
        super().__init__("\n".join(messages))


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

    def to_vehicle(self) -> Vehicle:
        """The vehicle as a JAX pytree (SI)."""
        front = self.track if self.track is not None else self.front_track
        rear = self.track if self.track is not None else self.rear_track
        return build_vehicle(
            mass=self.mass_kg,
            yaw_inertia=self.yaw_inertia,
            cg_to_front_axle=self.cg_to_front_axle,
            cg_to_rear_axle=self.cg_to_rear_axle,
            front_track=front,
            rear_track=rear,
            cg_height=self.cg_height,
            length=self.length,
            width=self.width,
            cg_to_front=self.cg_to_front,
            roll_couple_distribution=self.roll_couple_distribution,
            tire=Tire(
                cornering_stiffness=self.tires.cornering_stiffness,
                longitudinal_stiffness=self.tires.longitudinal_stiffness,
                friction_multiplier=self.tires.friction_multiplier,
            ),
            aerodynamics=_aerodynamics(self.aerodynamics),
        )

    def to_wheel_conditions(self) -> WheelConditions:
        """The post-impact wheel conditions as a JAX pytree, in the order lf, rf, lr, rr."""
        wheels = (self.wheels.lf, self.wheels.rf, self.wheels.lr, self.wheels.rr)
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


class FrictionZoneSpec(Strict):
    """A polygon of the road where the tire-road friction is multiplied by ``multiplier``."""

    name: str = ""
    polygon: Annotated[list[tuple[Length, Length]], Field(min_length=3)]
    multiplier: Annotated[float, Gt(0.0), Le(3.0)]


class SceneSpec(Strict):
    """The scene: tire-road friction, friction zones and air density."""

    friction: Annotated[float, Gt(0.0), Le(2.0)]
    friction_zones: list[FrictionZoneSpec] = []
    air_density: Annotated[Density, Gt(0.0)] = 1.204


class SimulationSpec(Strict):
    """Settings of the trajectory simulation; EDSMAC4's stop criteria by default."""

    dt: Annotated[Time, Gt(0.0), Le(0.05)] | None = None
    max_time: Annotated[Time, Gt(0.0), Le(120.0)] = 12.0
    stop_speed: Annotated[Speed, Gt(0.0)] = to_si("0.25 mph", "speed")
    stop_yaw_rate: Annotated[AngularVelocity, Gt(0.0)] = to_si("5 deg/s", "angular_velocity")


class Case(Strict):
    """A whole case file."""

    schema_version: Annotated[int, Field(alias="schema")]
    name: str = ""
    description: str = ""
    references: list[str] = []
    scene: SceneSpec
    vehicles: Annotated[list[VehicleSpec], Field(min_length=1)]
    simulation: SimulationSpec = SimulationSpec()
    impact: ImpactSection | None = None
    # sections of the inverse problem attach here (issue 5)
    solve: SolveSection | None = None
    edr: list[EdrRecord] = []

    @model_validator(mode="before")
    @classmethod
    def _schema_first(cls, data: Any) -> Any:
        if isinstance(data, dict):
            version = data.get("schema")
            if version is None:
                raise ValueError(f"the file must start with schema = {SCHEMA_VERSION}")
            if version != SCHEMA_VERSION:
                raise ValueError(
                    f"schema = {version!r} is not supported; this invrecon reads schema = {SCHEMA_VERSION}"
                )
        return data

    @model_validator(mode="after")
    def _unique_ids(self) -> Case:
        seen: set[str] = set()
        for vehicle in self.vehicles:
            if vehicle.id in seen:
                raise ValueError(f"vehicle id {vehicle.id!r} is used twice; ids must be unique")
            seen.add(vehicle.id)
        return self

    def vehicle(self, vehicle_id: str) -> VehicleSpec:
        """The vehicle with this id."""
        for vehicle in self.vehicles:
            if vehicle.id == vehicle_id:
                return vehicle
        known = ", ".join(v.id for v in self.vehicles)
        raise KeyError(f"no vehicle with id {vehicle_id!r}; the case has {known}")


def _dotted(location: tuple[Any, ...]) -> str:
    text = ""
    for part in location:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text or "(top level)"


def _field_message(error: dict[str, Any]) -> str:
    location = _dotted(tuple(p for p in error["loc"] if p not in ("function-after",)))
    message = error["msg"].removeprefix("Value error, ")
    if error["type"] == "extra_forbidden":
        return f"{location}: unknown key (value {error['input']!r}); check its spelling"
    if error["type"] == "missing":
        return f"{location}: required field is missing"
    value = error.get("input")
    if isinstance(value, dict):
        return f"{location}: {message}"
    return f"{location} = {value!r}: {message}"


def parse_case(data: dict[str, Any], source: str = "<case>") -> Case:
    """Validate a case already read from TOML; raise :class:`CaseError` listing every problem."""
    try:
        return Case.model_validate(data)
    except ValidationError as err:
        messages = [f"{source}: {_field_message(e)}" for e in err.errors()]
        raise CaseError(messages) from None


def load_case(path: str | Path) -> Case:
    """Read and validate a case file.

    Raises
    ------
    CaseError
        When the file is missing, is not TOML, or breaks the schema; each message names the file and
        the dotted field (``vehicles[0].tires.cornering_stiffness``), the value and the rule.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise CaseError([f"{path}: cannot be read ({err.strerror or err})"]) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError([f"{path}: not valid TOML: {err}"]) from None
    return parse_case(data, str(path))
