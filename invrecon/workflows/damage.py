"""CRASH3 damage analysis of a case: crush energy, EES, moment arm and damage-only delta-V per vehicle."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import jax.numpy as jnp

from invrecon.case.crush import CrushEvidence
from invrecon.config import enable_float64
from invrecon.models import crush


@dataclass(frozen=True)
class CrushResult:
    """Damage analysis of one vehicle (SI), with what the evidence cannot support in ``warnings``."""

    vehicle_id: str
    energy: float
    ees: float
    correction_factor: float
    pdof: float
    moment_arm: float
    gamma: float
    delta_v: float | None = None
    warnings: tuple[str, ...] = ()


def face_geometry(vehicle: Any, side: str) -> tuple[float, float]:
    """(distance from the CG to the face, length of the face) [m] of a case vehicle's damaged side."""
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
    enable_float64()
    evidence: CrushEvidence = vehicle.crush
    distance, face_length = face_geometry(vehicle, evidence.side)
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
    warnings = ()
    if not any(evidence.depths):
        warnings = (
            f"{field}.crush.depths: every depth is 0, so no residual crush was measured; the energy "
            f"({float(energy):.0f} J) and the EES come from the G term alone (the energy absorbed "
            "without permanent crush), not from the damage",
        )
    return CrushResult(
        vehicle_id=vehicle.id,
        energy=float(energy),
        ees=float(crush.energy_equivalent_speed(energy, vehicle.mass_kg)),
        correction_factor=float(factor),
        pdof=float(math.remainder(pdof, 2 * math.pi)),
        moment_arm=float(arm),
        gamma=float(gamma),
        warnings=warnings,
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
