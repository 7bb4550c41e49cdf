"""The occupant record of ``invrecon solve``: each vehicle's occupant impact velocity and ridedown for
its reconstructed delta-V and PDOF over the impact-duration prior (:mod:`invrecon.workflows.severity`)."""

from __future__ import annotations

from typing import Any

from invrecon.report.units import US, UnitSystem
from invrecon.units import STANDARD_GRAVITY


def _occupant_range(vehicle):
    from invrecon.workflows.severity import occupant_risk_range

    return occupant_risk_range(
        vehicle.delta_v.value,
        vehicle.pdof.value,
        delta_v_interval=(vehicle.delta_v.lo, vehicle.delta_v.hi),
        pdof_interval=(vehicle.pdof.lo, vehicle.pdof.hi),
    )


def occupant_record(vehicle) -> dict[str, Any]:
    """``{"oiv_mps": {"value": [x, y], "lo": [x, y], "hi": [x, y]}, "ridedown_g": {...},
    "duration_s": [0.05, 0.125], "pulse": "half-sine", "method": "..."}`` of a
    :class:`~invrecon.inverse.VehicleResult`."""
    occupant = _occupant_range(vehicle)
    return {
        "oiv_mps": occupant.impact_velocity.as_dict(),
        "ridedown_g": occupant.ridedown_acceleration.as_dict(STANDARD_GRAVITY),
        "duration_s": list(occupant.duration),
        "pulse": occupant.shape,
        "method": occupant.method,
    }


def occupant_line(vehicle_id: str, vehicle, units: UnitSystem = US) -> str:
    """One line for people: the OIV (ft/s or m/s) and ridedown (g) of each direction with their
    ranges, in ``units``."""
    occupant = _occupant_range(vehicle)
    velocity, ridedown = occupant.impact_velocity, occupant.ridedown_acceleration

    def text(pair, k, kind, decimals=None):
        value, low, high = (units.number(kind, v[k], decimals) for v in (pair.value, pair.lo, pair.hi))
        return f"{value} [{low}, {high}] {units.label(kind)}"

    shortest, longest = (1e3 * d for d in occupant.duration)
    oiv = f"OIV x {text(velocity, 0, 'occupant_velocity')}, y {text(velocity, 1, 'occupant_velocity')}"
    rides = f"ridedown x {text(ridedown, 0, 'acceleration', 1)}, y {text(ridedown, 1, 'acceleration', 1)}"
    pulse = f"{occupant.shape} pulse of {shortest:.0f} to {longest:.0f} ms"
    return f"occupant, {vehicle_id}: {oiv}; {rides} ({pulse})"
