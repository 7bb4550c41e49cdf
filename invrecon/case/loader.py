"""Case files: TOML, validated with pydantic, converted to SI.

A case file starts with ``schema = 1``, holds a ``[scene]`` table, an array of tables ``[[vehicles]]``
(each with an ``id``), and optional sections that later models use (``[[objects]]``, the fixed
collision partners; ``[impact]``, crush evidence per vehicle and ``[damage]``, ``[solve]``,
``[[edr]]``). Quantities are strings with units (``"3186 lbf"``, ``"42.1 mph"``) or bare SI numbers.
Unknown keys are errors, and every error of a file is reported at once, each naming the file, the
dotted field, the value and the rule (see :class:`CaseError`). A file is UTF-8, at most
:data:`MAX_FILE_SIZE` bytes, and nests tables and arrays at most :data:`MAX_NESTING` deep.
docs/case-files.md documents every field.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field, ValidationError, model_validator

from invrecon.case._base import FIELD_ERROR, Strict, field_error
from invrecon.case.crush import DamageSection
from invrecon.case.impact import ImpactSection
from invrecon.case.objects import ObjectSpec
from invrecon.case.scene import SceneSpec, SimulationSpec
from invrecon.case.solve import EdrRecord, SolveSection
from invrecon.case.vehicles import VehicleSpec
from invrecon.validation import decode_utf8

SCHEMA_VERSION = 1

MAX_FILE_SIZE = 1 << 20
"""The largest case file read [bytes]: 1 MiB, about a hundred times the largest bundled case."""

MAX_NESTING = 10
"""The deepest nesting of tables and arrays in a case file, the file's own table counted; the
schema's deepest is 6 (a vertex ``scene.friction_zones[0].polygon[0]``)."""

MAX_SHOWN = 80
"""The most characters of a value shown in a message."""


class CaseError(ValueError):
    """A case file that cannot be used; ``messages`` lists every problem found, one per field."""

    def __init__(self, messages: list[str]):
        self.messages = messages
        super().__init__("\n".join(messages))


class Case(Strict):
    """A whole case file."""

    schema_version: Annotated[int, Field(alias="schema", strict=True)]
    name: str = ""
    description: str = ""
    references: list[str] = []
    scene: SceneSpec
    vehicles: Annotated[list[VehicleSpec], Field(min_length=1)]
    objects: list[ObjectSpec] = []
    simulation: SimulationSpec = SimulationSpec()
    damage: DamageSection | None = None
    impact: ImpactSection | None = None
    solve: SolveSection | None = None
    edr: list[EdrRecord] = []

    @model_validator(mode="before")
    @classmethod
    def _schema_first(cls, data: Any) -> Any:
        if isinstance(data, dict):
            version = data.get("schema")
            if version is None:
                raise ValueError(f"the file must start with schema = {SCHEMA_VERSION}")
            if type(version) is not int:
                raise ValueError(
                    f"schema = {_shown(version)} is not an integer; this invrecon reads "
                    f"schema = {SCHEMA_VERSION}"
                )
            if version != SCHEMA_VERSION:
                raise ValueError(
                    f"schema = {_shown(version)} is not supported; this invrecon reads "
                    f"schema = {SCHEMA_VERSION}"
                )
        return data

    @model_validator(mode="after")
    def _unique_ids(self) -> Case:
        seen: set[str] = set()
        for vehicle in self.vehicles:
            if vehicle.id in seen:
                raise ValueError(f"vehicle id {vehicle.id!r} is used twice; ids must be unique")
            seen.add(vehicle.id)
        for index, item in enumerate(self.objects):
            if item.id in seen:
                raise field_error(
                    f"objects[{index}].id",
                    "a vehicle or another object has this id; ids of vehicles and objects must be "
                    "unique together (an [[impact.vehicles]] entry names one of them)",
                    repr(item.id),
                )
            seen.add(item.id)
        return self

    @model_validator(mode="after")
    def _impact_partners(self) -> Case:
        """Each ``[[impact.vehicles]]`` entry names a vehicle or an object. A vehicle's entry gives
        its motion and impact centre; an
        entry naming an object (``[[objects]]``) gives no motion (or a zero one: it is fixed), and its
        impact centre defaults to the object's reference point [0, 0]. At most one entry names an
        object."""
        if self.impact is None:
            return self
        objects = {item.id for item in self.objects}
        named = [entry.id for entry in self.impact.vehicles if entry.id in objects]
        if len(named) == 2:
            raise field_error(
                "impact.vehicles",
                f"both entries name fixed objects ({', '.join(repr(i) for i in named)}); two fixed "
                "objects do not collide: name at least one vehicle of [[vehicles]]",
            )
        vehicles = {vehicle.id for vehicle in self.vehicles}
        for index, entry in enumerate(self.impact.vehicles):
            field = f"impact.vehicles[{index}]"
            if entry.id not in objects | vehicles:
                known = ", ".join(vehicle.id for vehicle in self.vehicles)
                rule = f"no vehicle has this id; the case has {known}"
                if objects:
                    rule = (
                        f"no vehicle or object has this id; the case has the vehicles {known} and the "
                        f"objects ([[objects]]) {', '.join(item.id for item in self.objects)}"
                    )
                raise field_error(f"{field}.id", rule, repr(entry.id))
            if entry.id in vehicles:
                if entry.velocity is None and entry.speed is None:
                    raise field_error(
                        field, "give exactly one of velocity (global x, y) and speed (along heading)"
                    )
                if entry.impact_centre is None:
                    raise field_error(
                        field,
                        "give exactly one of impact_centre = [forward, right] and impact_centre_polar = "
                        "{distance, angle} (angle from the forward axis, positive towards the left)",
                    )
                continue
            fixed = f"{entry.id!r} is a fixed object ([[objects]]): it does not move"
            if entry.speed is not None and entry.speed != 0.0:
                raise field_error(f"{field}.speed", f"{fixed}; leave speed out", f"{entry.speed:g} m/s")
            if entry.velocity is not None and any(v != 0.0 for v in entry.velocity):
                shown = ", ".join(f"{v:g}" for v in entry.velocity)
                raise field_error(f"{field}.velocity", f"{fixed}; leave velocity out", f"[{shown}] m/s")
            if entry.yaw_rate != 0.0:
                rate = f"{math.degrees(entry.yaw_rate):g} deg/s"
                raise field_error(f"{field}.yaw_rate", f"{fixed}; leave yaw_rate out", rate)
            if entry.impact_centre is None:
                # Still inside validation, before anyone holds the frozen model: the object's
                # reference point (a pole's axis, a point of the barrier face).
                object.__setattr__(entry, "impact_centre", (0.0, 0.0))
        return self

    def vehicle(self, vehicle_id: str) -> VehicleSpec:
        """The vehicle with this id."""
        for vehicle in self.vehicles:
            if vehicle.id == vehicle_id:
                return vehicle
        known = ", ".join(v.id for v in self.vehicles)
        raise KeyError(f"no vehicle with id {vehicle_id!r}; the case has {known}")

    def fixed_object(self, object_id: str) -> ObjectSpec | None:
        """The object (``[[objects]]``) with this id, or None where the id is not an object's."""
        return next((item for item in self.objects if item.id == object_id), None)


def _shown(value: Any) -> str:
    """``repr(value)``, cut to :data:`MAX_SHOWN` characters."""
    text = repr(value)
    return text if len(text) <= MAX_SHOWN else text[: MAX_SHOWN - 3] + "..."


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
    if error["type"] == FIELD_ERROR:
        ctx = error["ctx"]
        where = ctx["field"] if location == "(top level)" else f"{location}.{ctx['field']}"
        shown = ctx["shown"]
        if shown is None:
            return f"{where}: {message}"
        return f"{where} = {shown if len(shown) <= MAX_SHOWN else shown[: MAX_SHOWN - 3] + '...'}: {message}"
    if error["type"] == "extra_forbidden":
        return f"{location}: unknown key (value {_shown(error['input'])}); check its spelling"
    if error["type"] == "missing":
        return f"{location}: required field is missing"
    value = error.get("input")
    if isinstance(value, dict):
        return f"{location}: {message}"
    return f"{location} = {_shown(value)}: {message}"


def parse_case(data: dict[str, Any], source: str = "<case>") -> Case:
    """Validate a case already read from TOML; raise :class:`CaseError` listing every problem.

    Tables and arrays nested deeper than :data:`MAX_NESTING` are refused before the schema looks.
    """
    location = _too_deep(data)
    if location is not None:
        raise CaseError(
            [
                f"{source}: {_dotted(location)}: tables and arrays nest deeper than {MAX_NESTING} "
                "levels here; a case file nests at most that deep (the schema needs 6)"
            ]
        )
    try:
        return Case.model_validate(data)
    except ValidationError as err:
        messages = [f"{source}: {_field_message(e)}" for e in err.errors()]
        raise CaseError(messages) from None


def _too_deep(data: dict[str, Any]) -> tuple[Any, ...] | None:
    """The location of a table or array nested deeper than :data:`MAX_NESTING`, or None.

    Walks the parsed file with a stack, not by recursion, so that any depth is safe to check.
    """
    stack: list[tuple[Any, tuple[Any, ...]]] = [(data, ())]
    while stack:
        value, location = stack.pop()
        if isinstance(value, dict | list):
            if len(location) == MAX_NESTING:
                return location
            items = value.items() if isinstance(value, dict) else enumerate(value)
            stack.extend((child, (*location, key)) for key, child in items)
    return None


def load_case(path: str | Path) -> Case:
    """Read and validate a case file.

    Raises
    ------
    CaseError
        When the file is missing, larger than :data:`MAX_FILE_SIZE`, not UTF-8, not TOML, nested
        deeper than :data:`MAX_NESTING`, or breaks the schema; each message names the file and the
        dotted field (``vehicles[0].tires.cornering_stiffness``), the value and the rule.
    """
    path = Path(path)
    try:
        with path.open("rb") as file:
            raw = file.read(MAX_FILE_SIZE + 1)
    except OSError as err:
        raise CaseError([f"{path}: cannot be read ({err.strerror or err})"]) from None
    if len(raw) > MAX_FILE_SIZE:
        raise CaseError([f"{path}: is larger than {MAX_FILE_SIZE >> 20} MiB, the most a case file may be"])
    try:
        text = decode_utf8(raw)
    except ValueError as err:
        raise CaseError([f"{path}: {err}; TOML files are UTF-8"]) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError([f"{path}: not valid TOML: {err}"]) from None
    except RecursionError:
        raise CaseError(
            [
                f"{path}: arrays or inline tables nest too deep to read; a case file nests at "
                f"most {MAX_NESTING} deep"
            ]
        ) from None
    except ValueError as err:
        raise CaseError([f"{path}: a value cannot be read as TOML: {err}"]) from None
    return parse_case(data, str(path))
