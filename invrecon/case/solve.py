"""The ``[solve]`` section and ``[[edr]]`` evidence of a case file: the inverse reconstruction.

``[solve]`` says which quantities are unknown (each vehicle's impact speed and, where asked, the
approach directions, restitution, impulse ratio, impact-centre offset, friction, masses, yaw inertias,
crush stiffness scales and post-impact wheel drag), where each vehicle's CG was at impact, and the
priors that override those of ``priors/``. ``[[edr]]`` holds event-data-recorder readings (pre-crash
speed, delta-V) with their standard deviations. docs/case-files.md ("The inverse problem") documents
every field; :mod:`invrecon.inverse` builds the problem from them.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Literal

from annotated_types import Ge, Le
from pydantic import Field, field_validator, model_validator

from invrecon.case._base import (
    Direction,
    OnVehicle,
    Position,
    PositiveSpeed,
    Strict,
    Velocity,
    YawRate,
    bounded,
)
from invrecon.units import MPH
from invrecon.validation import MAX_ANGLE_SD, MAX_POSITION_SD, MAX_SPEED, MAX_YAW_RATE

_PriorNumber = Annotated[float, Field(strict=True, allow_inf_nan=False)]
_PriorValue = _PriorNumber | str | None
_SigmaLog = bounded("dimensionless", 0.0, 3.0, above=True)
_CrushEnergySd = bounded("dimensionless", 0.0, 2.0, above=True)
_Count = Annotated[int, Field(strict=True)]
_SpeedBound = bounded("speed", 0.0, MAX_SPEED)
_AngleSd = bounded("angle", 0.0, MAX_ANGLE_SD, above=True)
_YawRateSd = bounded("angular_velocity", 0.0, MAX_YAW_RATE, above=True)
_SkidLength = bounded("length", 0.0, 1000.0, above=True)
_LengthSd = bounded("length", 0.0, MAX_POSITION_SD)
_DragFactor = bounded("dimensionless", 0.0, 2.0, above=True)
_DragFactorSd = bounded("dimensionless", 0.0, 1.0)
_Duration = bounded("time", 0.0, 10.0)
_Deceleration = bounded("dimensionless", 0.0, 2.0)

UNKNOWN_KINDS = {
    "speed": "each vehicle's speed along its approach direction just before the impact [m/s]",
    "direction": "each vehicle's approach direction (of its velocity), clockwise from x [rad]",
    "restitution": "the coefficient of restitution e [-]",
    "impulse_ratio_fraction": "the impulse ratio as a fraction of the critical ratio mu / mu0 [-]",
    "impulse_ratio": "the impulse ratio mu = P_t / P_n [-]",
    "impact_offset": "a shift of the impact centre along the crush plane [m]",
    "friction": "the scene's tire-road friction [-]",
    "mass": "a vehicle's mass [kg]",
    "yaw_inertia": "a vehicle's yaw moment of inertia [kg m^2]",
    "stiffness": "a vehicle's crush stiffness scale k on A, B and G [-]",
    "wheel_drag": "drag added to each of a vehicle's wheels that is not locked [-]",
}
"""The kinds of unknown a ``[solve]`` section may name; per-vehicle kinds take ``.<vehicle id>``."""

PER_VEHICLE_KINDS = ("speed", "direction", "mass", "yaw_inertia", "stiffness", "wheel_drag")

_NAME = re.compile(r"^(?P<kind>[a-z_]+)(\.(?P<vehicle>[A-Za-z0-9_.-]+))?$")


def parse_unknown_name(name: str) -> tuple[str, str | None]:
    """Split ``"speed.accord"`` into ``("speed", "accord")``; raise ValueError naming the rule."""
    match = _NAME.match(name)
    kind = match.group("kind") if match else None
    if kind not in UNKNOWN_KINDS:
        raise ValueError(
            f"{name!r} is not an unknown invrecon knows; use one of "
            + ", ".join(f"{k}.<vehicle id>" if k in PER_VEHICLE_KINDS else k for k in UNKNOWN_KINDS)
        )
    vehicle = match.group("vehicle")
    if (kind in PER_VEHICLE_KINDS) != (vehicle is not None):
        rule = "names a vehicle: write" if kind in PER_VEHICLE_KINDS else "is one for the collision: write"
        example = f"{kind}.<vehicle id>" if kind in PER_VEHICLE_KINDS else kind
        raise ValueError(f"{name!r}: {kind} {rule} {example}")
    return kind, vehicle


class PriorSpec(Strict):
    """A prior that overrides the default of an unknown.

    Give ``mean`` and ``sd`` (normal), or ``median`` and ``sigma_log`` (log-normal), or neither
    (flat between the bounds). Values are SI (or strings with units of the unknown's kind, read by
    the problem builder). ``lower`` and ``upper`` bound the search; ``source`` says where the prior
    comes from. Numbers are finite; ``sigma_log`` is in (0, 3].
    """

    mean: _PriorValue = None
    sd: _PriorValue = None
    median: _PriorValue = None
    sigma_log: _SigmaLog | None = None
    lower: _PriorValue = None
    upper: _PriorValue = None
    source: str = "given in the case file"

    @model_validator(mode="after")
    def _one_form(self) -> PriorSpec:
        normal = self.mean is not None or self.sd is not None
        lognormal = self.median is not None or self.sigma_log is not None
        if normal and lognormal:
            raise ValueError("give mean and sd (normal) or median and sigma_log (log-normal), not both")
        if normal and (self.mean is None or self.sd is None):
            raise ValueError("a normal prior needs both mean and sd")
        if lognormal and (self.median is None or self.sigma_log is None):
            raise ValueError("a log-normal prior needs both median and sigma_log")
        return self


class SeparationEvidence(Strict):
    """A vehicle's measured motion just after the impact (a trajectory analysis, video, a test).

    ``velocity`` is the CG velocity in global axes (x, y) with one sd for each component;
    ``yaw_rate`` the yaw rate (clockwise positive); ``travel_direction`` the direction of the CG
    velocity, clockwise from x (a post-impact travel direction from the marks). Give at least one.
    """

    velocity: tuple[Velocity, Velocity] | None = None
    velocity_sd: PositiveSpeed = 1.0
    yaw_rate: YawRate | None = None
    yaw_rate_sd: _YawRateSd = math.radians(30.0)
    travel_direction: Direction | None = None
    travel_direction_sd: _AngleSd = math.radians(5.0)
    source: str = ""

    @model_validator(mode="after")
    def _something(self) -> SeparationEvidence:
        if self.velocity is None and self.yaw_rate is None and self.travel_direction is None:
            raise ValueError("give velocity, yaw_rate or travel_direction: the table holds no measurement")
        return self


class SkidEvidence(Strict):
    """Pre-impact skid marks of one vehicle: the speed at their start is reported, not fitted.

    ``v_0 = sqrt(v_impact^2 + 2 f g d)`` over the skid length ``d`` at drag factor ``f``; the
    interval adds the sds of ``d`` and ``f`` to the impact speed's (the delta method).
    """

    length: _SkidLength
    length_sd: _LengthSd = 0.0
    drag_factor: _DragFactor
    drag_factor_sd: _DragFactorSd = 0.05
    source: str = ""


class SolveVehicleSpec(Strict):
    """Where one vehicle's CG was at impact (its heading is ``[impact]``'s), its speed bounds, and
    the evidence of its motion after the impact and of its braking before it.

    ``x`` and ``y`` come together or not at all; a vehicle without them is placed by the impact
    geometry (:func:`invrecon.workflows.impact.impact_positions`). A lower speed bound of 0 lets the
    solve find a vehicle standing (the struck car of a rear-end test).
    """

    id: str
    x: Position | None = None
    y: Position | None = None
    speed_bounds: tuple[_SpeedBound, _SpeedBound] = (1.0 * MPH, 150.0 * MPH)
    separation: SeparationEvidence | None = None
    skid: SkidEvidence | None = None

    @model_validator(mode="after")
    def _both_coordinates(self) -> SolveVehicleSpec:
        if (self.x is None) != (self.y is None):
            raise ValueError(
                f"{'y' if self.y is None else 'x'}: missing; give x and y together, or neither (the "
                "impact geometry then places the vehicle against its partner)"
            )
        return self

    @property
    def position(self) -> tuple[float, float] | None:
        """[m] The CG at impact, where the case gives it."""
        return None if self.x is None else (self.x, self.y)

    @field_validator("speed_bounds")
    @classmethod
    def _ordered(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not value[0] < value[1]:
            raise ValueError(f"lower bound {value[0]:.4g} m/s is not below the upper {value[1]:.4g} m/s")
        return value


class SolveSection(Strict):
    """The ``[solve]`` table: the unknowns, the impact positions, the priors and the error models.

    ``vehicles`` lists the impacting vehicles: two, or the one against a fixed object
    (``[[objects]]``), which has no entry (it does not move; the problem builder checks the ids).

    ``truth`` (synthetic cases only) records the values the evidence was simulated from, by unknown
    name, so that tests and readers can compare; the solve never reads it.
    """

    unknowns: Annotated[list[str], Field(min_length=1)]
    vehicles: Annotated[list[SolveVehicleSpec], Field(min_length=1, max_length=2)]
    priors: dict[str, PriorSpec] = {}
    surface: str | None = None
    crush_energy_sd: _CrushEnergySd = 0.15
    starts: Annotated[_Count, Ge(1), Le(64)] = 2
    max_iterations: Annotated[_Count, Ge(5), Le(1000)] = 60
    truth: dict[str, _PriorNumber | str] = {}

    @field_validator("unknowns")
    @classmethod
    def _known_names(cls, names: list[str]) -> list[str]:
        problems = []
        for index, name in enumerate(names):
            try:
                parse_unknown_name(name)
            except ValueError as err:
                problems.append(f"[{index}] {err}")
        if len(set(names)) != len(names):
            problems.append("a name is listed twice")
        if problems:
            raise ValueError("; ".join(problems))
        return names

    @field_validator("priors", "truth")
    @classmethod
    def _prior_names(cls, priors: dict) -> dict:
        for name in priors:
            try:
                parse_unknown_name(name)
            except ValueError as err:
                raise ValueError(f"priors.{name}: {err}") from None
        return priors

    @model_validator(mode="after")
    def _two_vehicles(self) -> SolveSection:
        if len(self.vehicles) == 2 and self.vehicles[0].id == self.vehicles[1].id:
            raise ValueError(f"vehicles: both entries name {self.vehicles[0].id!r}; name two")
        return self


class EdrRecord(Strict):
    """One event-data-recorder reading: pre-crash speed and/or delta-V, each with its error.

    ``speed`` is the last pre-crash sample, ``sample_time`` seconds before the impact; where the
    vehicle braked at ``braking_deceleration`` (a fraction of g) after that sample, the impact
    speed is the sample less ``braking_deceleration * g * sample_time`` (both default 0: the
    sample is the impact speed). ``delta_v`` is the recorded change of the longitudinal velocity
    (signed, negative when the vehicle slows, as the recorders report it) or, with
    ``delta_v_component = "magnitude"``, of the whole velocity, at the module's ``position``
    (forward, right of the CG): the CG's change plus the change of yaw rate times the arm.
    """

    vehicle: str
    speed: Velocity | None = None
    speed_sd: PositiveSpeed = 1.5 * MPH
    sample_time: _Duration = 0.0
    braking_deceleration: _Deceleration = 0.0
    delta_v: Velocity | None = None
    delta_v_sd: PositiveSpeed = 2.0 * MPH
    delta_v_component: Literal["longitudinal", "magnitude"] = "longitudinal"
    position: tuple[OnVehicle, OnVehicle] = (0.0, 0.0)
    source: str = ""

    @model_validator(mode="after")
    def _something(self) -> EdrRecord:
        if self.speed is None and self.delta_v is None:
            raise ValueError("give speed, delta_v or both: the record holds no reading")
        return self
