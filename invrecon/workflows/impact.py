"""A case's ``[impact]`` section as the inputs of planar impact mechanics, checked against the vehicles."""

from __future__ import annotations

import math

import numpy as np

from invrecon.case import Case
from invrecon.config import enable_float64
from invrecon.models.impact import ImpactVehicle, fixed_body, validate_planar_impact


def planar_impact_inputs(case: Case) -> tuple[ImpactVehicle, ImpactVehicle, dict[str, float]]:
    """The two :class:`ImpactVehicle` inputs and the collision keywords of a case's impact section.

    An entry that names a fixed object (``[[objects]]``) becomes :func:`invrecon.models.impact.fixed_body`
    (infinite mass and yaw inertia, at rest) at the entry's heading and impact centre.

    Raises
    ------
    ValueError
        When the case has no impact section, or fails
        :func:`invrecon.models.impact.validate_planar_impact` (impact centre more than 1 m outside a
        vehicle's outline, vehicles separating at the impact centre), or a rigid barrier's face does
        not lie along the crush plane (:func:`_check_barrier_face`); the message names the field.
        (The case itself refuses an entry whose id is neither a vehicle's nor an object's.)
    """
    enable_float64()
    section = case.impact
    if section is None:
        raise ValueError("impact: the case has no [impact] section")
    vehicles = []
    outlines = []
    for slot, entry in enumerate(section.vehicles):
        item = case.fixed_object(entry.id)
        if item is not None and item.kind == "rigid_barrier":
            _check_barrier_face(slot, entry, section.crush_plane_angle)
        if item is not None:
            vehicles.append(fixed_body(np.array(entry.impact_centre), entry.heading))
            outlines.append(None)
            continue
        spec = case.vehicle(entry.id)
        vehicles.append(
            ImpactVehicle(
                mass=spec.mass_kg,
                yaw_inertia=spec.yaw_inertia,
                impact_centre=np.array(entry.impact_centre),
                heading=entry.heading,
                velocity=np.array(entry.global_velocity()),
                yaw_rate=entry.yaw_rate,
            )
        )
        outlines.append((spec.length, spec.width, spec.cg_to_front))
    validate_planar_impact(
        vehicles[0], vehicles[1], section.crush_plane_angle, section.restitution, outlines=outlines
    )
    keywords = {"crush_plane_angle": section.crush_plane_angle, "restitution": section.restitution}
    if section.impulse_ratio is not None:
        keywords["impulse_ratio"] = section.impulse_ratio
    else:
        keywords["impulse_ratio_fraction"] = section.impulse_ratio_fraction
    return vehicles[0], vehicles[1], keywords


BARRIER_FACE_TOLERANCE = math.radians(5.0)
"""[rad] How far a rigid barrier's heading may turn from the contact normal of ``[impact]``."""


def _check_barrier_face(slot: int, entry, crush_plane_angle: float) -> None:
    """A rigid barrier's heading is the outward normal of its struck face, and the crush plane lies
    along that face, so the heading is the contact normal from the barrier into the vehicle: the
    ``crush_plane_angle`` (from vehicle 2 into vehicle 1) with the barrier second, that plus 180 deg
    with it first (within :data:`BARRIER_FACE_TOLERANCE`)."""
    normal = crush_plane_angle + (math.pi if slot == 0 else 0.0)
    if abs(math.remainder(entry.heading - normal, 2.0 * math.pi)) > BARRIER_FACE_TOLERANCE:
        facing = math.degrees(math.remainder(normal, 2.0 * math.pi))
        rule = f"crush_plane_angle = {math.degrees(crush_plane_angle):.1f} deg" + (
            " plus 180 deg, the barrier being the first entry" if slot == 0 else ""
        )
        raise ValueError(
            f"impact.vehicles[{slot}] ({entry.id}).heading = {math.degrees(entry.heading):.1f} deg: a rigid "
            "barrier's heading is the outward normal of its struck face, along which the crush plane "
            f"lies, so it is the contact normal from the barrier into the vehicle ({rule}): write "
            f'heading = "{facing:.1f} deg" (within {math.degrees(BARRIER_FACE_TOLERANCE):.0f} deg)'
        )


IMPACT_POINT_GAP = 0.1
"""[m] The farthest apart two vehicles' impact centres may lie on the ground at their CG positions
at impact (about 4 in: the rounding of typed positions)."""


def ground_point(position, vehicle: ImpactVehicle) -> np.ndarray:
    """[m] Where ``vehicle``'s impact centre lies on the ground with its CG at ``position``:
    P = x_CG + R(psi) c (:func:`invrecon.models.geometry.rotate`, in NumPy)."""
    c, s = math.cos(float(vehicle.heading)), math.sin(float(vehicle.heading))
    cx, cy = (float(v) for v in vehicle.impact_centre)
    return np.asarray(position, dtype=float) + np.array([c * cx - s * cy, s * cx + c * cy])


def partner_position(position, vehicle: ImpactVehicle, partner: ImpactVehicle) -> np.ndarray:
    """[m] The CG position of ``partner`` that puts its impact centre on ``vehicle``'s, with
    ``vehicle``'s CG at ``position``: x_2 = x_1 + R(psi_1) c_1 - R(psi_2) c_2."""
    return ground_point(position, vehicle) - ground_point((0.0, 0.0), partner)


def impact_positions(case: Case, vehicles: tuple[ImpactVehicle, ImpactVehicle]) -> np.ndarray:
    """[m] (2, 2) Each ``[impact]`` entry's CG position at impact (a fixed object's: its reference
    point), with ``vehicles`` the entries' :func:`planar_impact_inputs`.

    The impact centre is the point of both bodies where the impulse acts (seed 002), so at impact
    x_1 + R(psi_1) c_1 = x_2 + R(psi_2) c_2. A vehicle's position is its ``[[solve.vehicles]]`` x and
    y where the case gives them; a body without one is placed by that equation against its partner
    (:func:`partner_position`; a fixed object always is), and where neither vehicle has one the first
    sits at the origin. Where both vehicles have one, they must put the two impact centres within
    :data:`IMPACT_POINT_GAP` of each other: a gap is an error of the positions (a sign, a swapped x
    and y), and the message gives the position that closes it.

    Raises
    ------
    ValueError
        Naming the ``[[solve.vehicles]]`` entry, the gap and the partner's position that closes it.
    """
    entries = _solve_entries(case)
    sources = position_sources(case)
    if sources == ["given", "given"]:
        _check_gap([entries[entry.id] for entry in case.impact.vehicles], vehicles)
    positions = np.zeros((2, 2))  # "origin" stays there
    for i, entry in enumerate(case.impact.vehicles):
        if sources[i] == "given":
            positions[i] = entries[entry.id][1].position
    if "placed" in sources:
        placed = sources.index("placed")
        positions[placed] = partner_position(positions[1 - placed], vehicles[1 - placed], vehicles[placed])
    return positions


def position_sources(case: Case) -> list[str]:
    """Where :func:`impact_positions` takes each ``[impact]`` entry's position from: ``"given"`` (its
    ``[[solve.vehicles]]`` x and y), ``"origin"`` (the first vehicle, where neither has them) or
    ``"placed"`` (against its partner by the impact geometry; a fixed object always is)."""
    entries = _solve_entries(case)
    ids = [entry.id for entry in case.impact.vehicles]
    given = [vid in entries and entries[vid][1].position is not None for vid in ids]
    if any(given):
        return ["given" if g else "placed" for g in given]
    first = next(i for i, entry in enumerate(case.impact.vehicles) if case.fixed_object(entry.id) is None)
    return ["origin" if i == first else "placed" for i in (0, 1)]


def _solve_entries(case: Case) -> dict:
    """Each ``[[solve.vehicles]]`` entry by id, with its index: ``{id: (index, entry)}``."""
    return {v.id: (i, v) for i, v in enumerate(case.solve.vehicles)} if case.solve is not None else {}


def _check_gap(entries, vehicles: tuple[ImpactVehicle, ImpactVehicle]) -> None:
    """Both ``[[solve.vehicles]]`` positions put the impact centres within :data:`IMPACT_POINT_GAP`."""
    (i1, first), (i2, second) = entries
    points = [ground_point(v.position, vehicle) for v, vehicle in zip((first, second), vehicles, strict=True)]
    gap = float(np.linalg.norm(points[0] - points[1]))
    if gap > IMPACT_POINT_GAP:
        closing = partner_position(first.position, vehicles[0], vehicles[1])
        raise ValueError(
            f"solve.vehicles[{i2}] ({second.id}) at ({second.x:.3f}, {second.y:.3f}) m puts its impact "
            f"centre {gap:.3f} m from {first.id}'s (solve.vehicles[{i1}] at ({first.x:.3f}, "
            f"{first.y:.3f}) m): at impact the two impact centres are one point, within "
            f"{IMPACT_POINT_GAP} m; with {first.id} there and the headings and impact centres of "
            f"[impact], {second.id}'s CG is at ({closing[0]:.3f}, {closing[1]:.3f}) m (or leave its x "
            "and y out, and the impact geometry places it)"
        )
