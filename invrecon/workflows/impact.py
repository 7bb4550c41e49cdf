"""A case's ``[impact]`` section as the inputs of planar impact mechanics, checked against the vehicles."""

from __future__ import annotations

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
        vehicle's outline, vehicles separating at the impact centre); the message names the field.
        (The case itself refuses an entry whose id is neither a vehicle's nor an object's.)
    """
    enable_float64()
    section = case.impact
    if section is None:
        raise ValueError("impact: the case has no [impact] section")
    vehicles = []
    outlines = []
    for entry in section.vehicles:
        if case.fixed_object(entry.id) is not None:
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
