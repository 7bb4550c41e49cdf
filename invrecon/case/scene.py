"""The ``[scene]`` and ``[simulation]`` tables of a case file: friction, friction zones, air density,
and the integration settings of the spin-out."""

from __future__ import annotations

from typing import Annotated

from annotated_types import Gt, Le
from pydantic import Field

from invrecon.case._base import AngularVelocity, Density, Length, Speed, Strict, Time
from invrecon.units import to_si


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
