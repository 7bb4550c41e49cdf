"""Crush evidence in case files (``[vehicles.crush]``) and the damage analysis of a case.

The table holds what a reconstructionist measures on a damaged vehicle: the face, the damage width
and its offset, 2, 4 or 6 equally spaced depths, optionally the principal direction of force, and
the crush stiffness (A, B and optionally G) or a stiffness class from ``priors/``. See
docs/case-files.md (section "Crush evidence") and docs/crush.md.

The tables are built from invrecon.schema, like every table of a case file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import jax.numpy as jnp
from annotated_types import Ge, Gt, Le
from pydantic import (
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from invrecon.models import crush
from invrecon.priors import crush_stiffness_prior
from invrecon.schema import Angle, Force, ForcePerWidth, Length, StiffnessPerWidth, Strict

_ForcePerWidth = Annotated[ForcePerWidth, Gt(0.0)]
_StiffnessPerWidth = Annotated[StiffnessPerWidth, Gt(0.0)]
_Force = Annotated[Force, Ge(0.0)]


class StiffnessSpec(Strict):
    """CRASH3 crush coefficients of the damaged face: A [N/m], B [N/m^2], G [N] (default A^2/2B)."""

    A: _ForcePerWidth
    B: _StiffnessPerWidth
    G: _Force | None = None


class CrushEvidence(Strict):
    """Measured crush of one vehicle (seed 001, eqs. 1 to 6, 33 to 36)."""

    side: Literal["front", "rear", "left", "right"]
    width: Length
    offset: Length = 0.0
    depths: list[Length]
    energy_correction: Literal["crash3", "revised"] = "crash3"
    friction: Annotated[float, Ge(0.0), Le(1.0)] = crush.REVISED_ECF_FRICTION
    pdof: Angle | None = None
    stiffness: StiffnessSpec | None = None
    stiffness_class: Annotated[str | int | None, Field(alias="class")] = None

    @field_validator("width")
    @classmethod
    def _width_positive(cls, value: float) -> float:
        if not value > 0:
            raise ValueError("the damage width L must be positive")
        return value

    @field_validator("depths")
    @classmethod
    def _profile(cls, values: list[float]) -> list[float]:
        if len(values) not in crush.PROFILE_POINT_COUNTS:
            raise ValueError(
                f"{len(values)} values given; CRASH3 profiles have 2, 4 or 6 equally spaced depths"
            )
        for i, value in enumerate(values):
            if value < 0:
                raise ValueError(
                    f"depth {i + 1} is {value:g} m; residual crush is measured inward from the "
                    "undeformed face and cannot be negative"
                )
        return values

    @field_validator("pdof")
    @classmethod
    def _within_correction_limit(cls, value: float | None, info: ValidationInfo):
        side = info.data.get("side")
        form = info.data.get("energy_correction", "crash3")
        if value is None or side is None:
            return value
        angle = float(crush.crush_direction_angle(value, side))
        limit = crush.CRASH3_ECF_LIMIT if form == "crash3" else crush.REVISED_ECF_LIMIT
        if abs(angle) > limit + 1e-12:
            raise ValueError(
                f"the principal force is {math.degrees(angle):.1f} deg from the normal of the "
                f"{side}; the {form} energy correction factor is limited to +-"
                f"{math.degrees(limit):.0f} deg"
            )
        return value

    @model_validator(mode="after")
    def _one_stiffness(self) -> CrushEvidence:
        if (self.stiffness is None) == (self.stiffness_class is None):
            raise ValueError(
                "give the crush stiffness as stiffness = {A, B} or as a class (such as "
                "class = 3 for CRASH3 category 3), exactly one of the two"
            )
        if self.stiffness_class is not None:
            try:
                crush_stiffness_prior(self.stiffness_class, self.side)
            except ValueError as err:
                raise ValueError(f"class: {err}") from None
        return self

    def coefficients(self) -> tuple[float, float, float]:
        """A [N/m], B [N/m^2], G [N] of the damaged face."""
        if self.stiffness is not None:
            A, B = self.stiffness.A, self.stiffness.B
            G = self.stiffness.G if self.stiffness.G is not None else A**2 / (2 * B)
            return A, B, G
        prior = crush_stiffness_prior(self.stiffness_class, self.side)
        return prior.A, prior.B, prior.G

    def principal_direction(self) -> float:
        """The PDOF [rad]: as given, or normal to the damaged face."""
        return self.pdof if self.pdof is not None else crush.FACE_NORMAL_DIRECTION[self.side]


@dataclass(frozen=True)
class CrushResult:
    """Damage analysis of one vehicle (SI)."""

    vehicle_id: str
    energy: float
    ees: float
    correction_factor: float
    pdof: float
    moment_arm: float
    gamma: float
    delta_v: float | None = None


def _face(vehicle: Any, side: str) -> tuple[float, float]:
    """(distance from the CG to the face, length of the face) [m]."""
    if side == "front":
        return vehicle.cg_to_front, vehicle.width
    if side == "rear":
        return vehicle.length - vehicle.cg_to_front, vehicle.width
    return 0.5 * vehicle.width, vehicle.length


def analyse_vehicle(vehicle: Any, field: str) -> CrushResult:
    """Energy, EES, correction and effective-mass factor of one vehicle with crush evidence.

    ``vehicle`` is a case vehicle (``mass_kg``, ``yaw_inertia``, ``length``, ``width``,
    ``cg_to_front``, ``crush``); ``field`` its dotted name for messages (``vehicles[1]``).

    Raises
    ------
    ValueError
        When the damage does not fit on the face of the vehicle.
    """
    evidence: CrushEvidence = vehicle.crush
    distance, face_length = _face(vehicle, evidence.side)
    centre = 0.0 if evidence.side in ("front", "rear") else vehicle.cg_to_front - 0.5 * vehicle.length
    reach = abs(evidence.offset - centre) + 0.5 * evidence.width
    if reach > 0.5 * face_length * 1.05:
        raise ValueError(
            f"{field}.crush.width = {evidence.width:.4g} m at offset = {evidence.offset:.4g} m "
            f"reaches {reach:.4g} m from the middle of the {evidence.side}, beyond its half "
            f"length {0.5 * face_length:.4g} m"
        )
    A, B, G = evidence.coefficients()
    depths = jnp.asarray(evidence.depths)
    pdof = evidence.principal_direction()
    factor = crush.energy_correction_factor(
        crush.crush_direction_angle(pdof, evidence.side),
        evidence.energy_correction,
        evidence.friction,
    )
    energy = factor * crush.crush_energy(depths, evidence.width, A, B, G)
    x, y = crush.damage_centroid(depths, evidence.width, evidence.offset, distance, evidence.side)
    arm = crush.principal_force_moment_arm(pdof, x, y)
    gamma = crush.effective_mass_factor(math.sqrt(vehicle.yaw_inertia / vehicle.mass_kg), arm)
    return CrushResult(
        vehicle_id=vehicle.id,
        energy=float(energy),
        ees=float(crush.energy_equivalent_speed(energy, vehicle.mass_kg)),
        correction_factor=float(factor),
        pdof=float(math.remainder(pdof, 2 * math.pi)),
        moment_arm=float(arm),
        gamma=float(gamma),
    )


def analyse_case(vehicles: list[Any], restitution: float = 0.0) -> list[CrushResult]:
    """Damage analysis of the vehicles with crush evidence.

    Two vehicles: the approach-period delta-V of each from the total energy and the effective
    masses (seed 001, eqs. 35, 36), times (1 + e) with restitution. One vehicle: a fixed rigid
    barrier (eq. 35 with M2 -> infinity). More than two: energies only.
    """
    indexed = [(i, v) for i, v in enumerate(vehicles) if getattr(v, "crush", None) is not None]
    results = [analyse_vehicle(v, f"vehicles[{i}]") for i, v in indexed]
    if len(results) == 2:
        (_, v1), (_, v2) = indexed
        r1, r2 = results
        dv1, dv2 = crush.damage_delta_v_with_restitution(
            r1.energy + r2.energy, v1.mass_kg, v2.mass_kg, restitution, r1.gamma, r2.gamma
        )
        results = [_with(r1, float(dv1)), _with(r2, float(dv2))]
    elif len(results) == 1:
        (_, v1), r1 = indexed[0], results[0]
        dv = crush.barrier_delta_v(r1.energy, v1.mass_kg, r1.gamma, restitution)
        results = [_with(r1, float(dv))]
    return results


def _with(result: CrushResult, delta_v: float) -> CrushResult:
    return CrushResult(**{**result.__dict__, "delta_v": delta_v})
