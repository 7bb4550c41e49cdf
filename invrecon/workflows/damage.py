"""CRASH3 damage analysis of a case: crush energy, EES, moment arm, damage-only delta-V and yaw-rate
change per vehicle."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Any

import jax
import numpy as np

from invrecon.case.crush import CrushEvidence
from invrecon.config import enable_float64
from invrecon.models import crush
from invrecon.validation import FACE_NAMES, correction_angle_limit


@dataclass(frozen=True)
class CrushResult:
    """Damage analysis of one vehicle (SI), with what the evidence cannot support in ``warnings``
    and what the method did to it (a capped correction angle) in ``notes``.

    ``energy`` includes the energy correction factor, ``energy_uncorrected`` is eq. 5 alone;
    ``correction_angle`` is the PDOF less the face normal, ``correction_angle_used`` the angle the
    factor took (capped at its limit). ``moment_arm`` is |``moment_arm_signed``|, the arm through
    ``moment_arm_basis`` ("centroid" or "impact_centre"), positive when the force yaws the vehicle
    clockwise. With a delta-V: ``delta_v_components`` (longitudinal, lateral, vehicle axes) and
    ``delta_yaw_rate`` (clockwise positive).
    """

    vehicle_id: str
    energy: float
    energy_uncorrected: float
    ees: float
    correction_factor: float
    correction_angle: float
    correction_angle_used: float
    pdof: float
    moment_arm: float
    moment_arm_signed: float
    moment_arm_basis: str
    gamma: float
    delta_v: float | None = None
    delta_v_components: tuple[float, float] | None = None
    delta_yaw_rate: float | None = None
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()


def face_geometry(vehicle: Any, side: str) -> tuple[float, float]:
    """(distance from the CG to the face, length of the face) [m] of a case vehicle's damaged side."""
    if side == "front":
        return vehicle.cg_to_front, vehicle.width
    if side == "rear":
        return vehicle.length - vehicle.cg_to_front, vehicle.width
    return 0.5 * vehicle.width, vehicle.length


def impact_centres(impact: Any) -> dict[str, tuple[float, float]]:
    """The impact centre [m] (forward, right of the CG) of each vehicle of an ``[impact]`` section."""
    if impact is None:
        return {}
    return {entry.id: tuple(entry.impact_centre) for entry in impact.vehicles}


IMPACT_CENTRE_SLACK = 0.3
"""[m] How much farther than the deepest crush an impact centre may lie from the damaged part of the
face before :func:`analyse_vehicle` warns (:func:`impact_centre_gap`)."""


def impact_centre_gap(evidence: CrushEvidence, distance: float, centre) -> float:
    """[m] The distance from an impact centre (forward, right of the CG) to the damaged part of the
    undeformed face: the segment of the damage ``width`` about its ``offset``, ``distance`` from the
    CG. The impulse acts where the vehicles crush, so a centre within the crushed depth of that
    segment has a gap of at most the deepest crush."""
    low, high = evidence.offset - 0.5 * evidence.width, evidence.offset + 0.5 * evidence.width
    across = {"front": distance, "rear": -distance, "right": distance, "left": -distance}[evidence.side]
    along, normal = (centre[1], centre[0]) if evidence.side in ("front", "rear") else (centre[0], centre[1])
    return math.hypot(along - min(max(along, low), high), normal - across)


_DAMAGE_NUMBERS = ("angle", "factor", "plain", "energy", "arm", "gamma", "ees")


@partial(jax.jit, static_argnames=("side", "correction", "through_centroid"))
def _damage_numbers(
    depths,
    width,
    A,
    B,
    G,
    pdof,
    offset,
    distance,
    friction,
    mass,
    radius_of_gyration,
    centre,
    *,
    side,
    correction,
    through_centroid,
) -> dict[str, jax.Array]:
    """The numbers of one vehicle's damage analysis, compiled as one function (the models one by one
    would each be an eager dispatch): the correction angle and factor (eq. 34 or the revised factor),
    the crush energy before (eq. 5) and after the factor, the signed moment arm through the damage
    centroid (or ``centre``, the impact centre, where not ``through_centroid``), the effective-mass
    factor gamma (eq. 36) and the EES."""
    angle = crush.crush_direction_angle(pdof, side)
    factor = crush.energy_correction_factor(angle, correction, friction)
    plain = crush.crush_energy(depths, width, A, B, G)
    if through_centroid:
        x, y = crush.damage_centroid(depths, width, offset, distance, side)
    else:
        x, y = centre[0], centre[1]
    arm = crush.signed_moment_arm(pdof, x, y)
    energy = factor * plain
    return {
        "angle": angle,
        "factor": factor,
        "plain": plain,
        "energy": energy,
        "arm": arm,
        "gamma": crush.effective_mass_factor(radius_of_gyration, arm),
        "ees": crush.energy_equivalent_speed(energy, mass),
    }


def analyse_vehicle(
    vehicle: Any, field: str, impact_centre: tuple[float, float] | None = None
) -> CrushResult:
    """Energy, EES, correction and effective-mass factor of one vehicle with crush evidence.

    ``vehicle`` is a case vehicle (``mass_kg``, ``yaw_inertia``, ``length``, ``width``,
    ``cg_to_front``, ``crush``); ``field`` its dotted name for messages (``vehicles[1]``);
    ``impact_centre`` [m] (forward, right of the CG) the point of ``[impact]`` that
    ``crush.moment_arm = "impact_centre"`` takes the moment arm through; one farther than the deepest
    crush plus :data:`IMPACT_CENTRE_SLACK` from the damaged part of the face
    (:func:`impact_centre_gap`) is named in a warning (a crush side, offset or centre mistyped).

    Raises
    ------
    ValueError
        When the damage does not fit on the face of the vehicle, or when the moment arm is to pass
        through the impact centre and none is given.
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
    if evidence.moment_arm == "impact_centre" and impact_centre is None:
        raise ValueError(
            f"{field}.crush.moment_arm = 'impact_centre': the case gives no impact centre for vehicle "
            f"{vehicle.id!r}; add [impact] with an [[impact.vehicles]] entry id = {vehicle.id!r} and its "
            "impact_centre, or use moment_arm = 'centroid' (the damage centroid, CRASH3)"
        )
    A, B, G = evidence.coefficients()
    pdof = evidence.principal_direction()
    through_centroid = evidence.moment_arm != "impact_centre"
    numbers = jax.device_get(
        _damage_numbers(
            np.asarray(evidence.model_depths(), dtype=float),
            *(float(v) for v in (evidence.width, A, B, G, pdof, evidence.offset, distance)),
            evidence.friction,
            vehicle.mass_kg,
            math.sqrt(vehicle.yaw_inertia / vehicle.mass_kg),
            np.asarray((0.0, 0.0) if through_centroid else impact_centre, dtype=float),
            side=evidence.side,
            correction=evidence.energy_correction,
            through_centroid=through_centroid,
        )
    )
    angle, factor, plain, energy, arm, gamma, ees = (float(numbers[k]) for k in _DAMAGE_NUMBERS)
    limit = correction_angle_limit(evidence.energy_correction)
    used = max(-limit, min(limit, angle))
    warnings = ()
    if not any(evidence.depths):
        warnings = (
            f"{field}.crush.depths: every depth is 0, so no residual crush was measured; the energy "
            f"({energy:.0f} J) and the EES come from the G term alone (the energy absorbed "
            "without permanent crush), not from the damage",
        )
    if impact_centre is not None:
        gap = impact_centre_gap(evidence, distance, impact_centre)
        deepest = max(evidence.model_depths())
        if gap > deepest + IMPACT_CENTRE_SLACK:
            warnings += (
                f"{field}.crush: the impact centre of its [impact] entry, ({impact_centre[0]:.3f}, "
                f"{impact_centre[1]:.3f}) m from the CG, lies {gap:.2f} m from the damaged part of "
                f"the {FACE_NAMES[evidence.side]} ({evidence.width:.3f} m wide at offset "
                f"{evidence.offset:.3f} m, {deepest:.3f} m deep at most): the impulse acts where the "
                "vehicles crushed; check the impact centre and the crush side and offset",
            )
    notes = ()
    if abs(angle) > limit + 1e-12:
        notes = (
            f"{field}.crush: the principal force is {math.degrees(angle):.1f} deg from the normal of "
            f"the {FACE_NAMES[evidence.side]}; the {evidence.energy_correction} energy correction "
            f"factor took {math.degrees(used):.0f} deg, its cap (factor {factor:.3f}), while the "
            "moment arm and the delta-V direction use the full PDOF",
        )
    return CrushResult(
        vehicle_id=vehicle.id,
        energy=energy,
        ees=ees,
        correction_factor=factor,
        pdof=float(math.remainder(pdof, 2 * math.pi)),
        moment_arm=abs(arm),
        gamma=gamma,
        warnings=warnings,
        energy_uncorrected=plain,
        correction_angle=angle,
        correction_angle_used=used,
        moment_arm_signed=arm,
        moment_arm_basis=evidence.moment_arm,
        notes=notes,
    )


def analyse_case(vehicles: list[Any], restitution: float = 0.0, impact: Any = None) -> list[CrushResult]:
    """Damage analysis of the vehicles with crush evidence.

    Each vehicle by :func:`analyse_vehicle`, then the delta-V by :func:`with_damage_delta_v`.
    ``impact`` is the case's ``[impact]`` section, whose impact centres
    ``crush.moment_arm = "impact_centre"`` uses.
    """
    centres = impact_centres(impact)
    indexed = [(i, v) for i, v in enumerate(vehicles) if getattr(v, "crush", None) is not None]
    results = [analyse_vehicle(v, f"vehicles[{i}]", centres.get(v.id)) for i, v in indexed]
    return with_damage_delta_v([v for _, v in indexed], results, restitution)


def with_damage_delta_v(
    vehicles: list[Any], results: list[CrushResult], restitution: float
) -> list[CrushResult]:
    """The results of :func:`analyse_vehicle` with each vehicle's damage-only delta-V.

    Two vehicles: the approach-period delta-V of each from the total energy and the effective
    masses (seed 001, eqs. 35, 36), times (1 + e) with restitution. One vehicle: a fixed rigid
    barrier (eq. 35 with M2 -> infinity). More than two: energies only (the results unchanged).
    With a delta-V, its components along the principal force and the change of yaw rate
    M dV h / I.
    """
    if len(results) == 2:
        (v1, v2), (r1, r2) = vehicles, results
        dv1, dv2 = _pair_delta_v(
            r1.energy + r2.energy, v1.mass_kg, v2.mass_kg, restitution, r1.gamma, r2.gamma
        )
        return [_with(r1, v1, float(dv1)), _with(r2, v2, float(dv2))]
    if len(results) == 1:
        (v1,), (r1,) = vehicles, results
        return [_with(r1, v1, float(_barrier_delta_v(r1.energy, v1.mass_kg, r1.gamma, restitution)))]
    return results


_pair_delta_v = jax.jit(crush.damage_delta_v_with_restitution)
_barrier_delta_v = jax.jit(crush.barrier_delta_v)


@jax.jit
def _delta_v_numbers(delta_v, pdof, mass, yaw_inertia, arm) -> tuple[jax.Array, jax.Array, jax.Array]:
    """(longitudinal, lateral) delta-V components and the change of yaw rate, as one function."""
    longitudinal, lateral = crush.delta_v_components(delta_v, pdof)
    return longitudinal, lateral, crush.yaw_rate_change(mass, yaw_inertia, delta_v, arm)


def _with(result: CrushResult, vehicle: Any, delta_v: float) -> CrushResult:
    longitudinal, lateral, yaw = (
        float(v)
        for v in jax.device_get(
            _delta_v_numbers(
                delta_v, result.pdof, vehicle.mass_kg, vehicle.yaw_inertia, result.moment_arm_signed
            )
        )
    )
    return CrushResult(
        **{
            **result.__dict__,
            "delta_v": delta_v,
            "delta_v_components": (longitudinal, lateral),
            "delta_yaw_rate": yaw,
        }
    )
