"""The ``[scene]`` and ``[simulation]`` tables of a case file: friction, friction zones, air density,
and the integration settings of the spin-out."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from invrecon.case._base import Position, Strict, bounded
from invrecon.units import DEGREE, MPH
from invrecon.validation import (
    AIR_DENSITY_RANGE,
    MAX_FRICTION,
    MAX_SIMULATION_TIME,
    MAX_STOP_SPEED,
    MAX_STOP_YAW_RATE,
    MAX_ZONE_MULTIPLIER,
    STEP_RANGE,
    validate_step_count,
)

_Friction = bounded("dimensionless", 0.0, MAX_FRICTION, above=True)
_Multiplier = bounded("dimensionless", 0.0, MAX_ZONE_MULTIPLIER, above=True)
_AirDensity = bounded("density", *AIR_DENSITY_RANGE)
_Step = bounded("time", *STEP_RANGE)
_MaxTime = bounded("time", 0.0, MAX_SIMULATION_TIME, above=True)
_StopSpeed = bounded("speed", 0.0, MAX_STOP_SPEED, above=True)
_StopYawRate = bounded("angular_velocity", 0.0, MAX_STOP_YAW_RATE, above=True)


class FrictionZoneSpec(Strict):
    """A polygon of the road where the tire-road friction is multiplied by ``multiplier``."""

    name: str = ""
    polygon: Annotated[list[tuple[Position, Position]], Field(min_length=3)]
    multiplier: _Multiplier


class SceneSpec(Strict):
    """The scene: tire-road friction, friction zones and air density."""

    friction: _Friction
    friction_zones: list[FrictionZoneSpec] = []
    air_density: _AirDensity = 1.204


class SimulationSpec(Strict):
    """Settings of the trajectory simulation; EDSMAC4's stop criteria by default.

    With ``dt`` given, ``max_time / dt`` is at most :data:`invrecon.validation.MAX_SIMULATION_STEPS`
    (the default step, 10 ms, makes at most 12,000).
    """

    dt: _Step | None = None
    max_time: _MaxTime = 12.0
    stop_speed: _StopSpeed = 0.25 * MPH
    stop_yaw_rate: _StopYawRate = 5.0 * DEGREE
    stop: Literal["located", "end_of_step"] = "located"
    """Where the rest is taken: located within the step that meets the stop criteria, or at its end
    (EDSMAC4's test); docs/trajectory.md."""

    @model_validator(mode="after")
    def _bounded_steps(self) -> SimulationSpec:
        if self.dt is not None:
            validate_step_count(self.dt, self.max_time)
        return self
