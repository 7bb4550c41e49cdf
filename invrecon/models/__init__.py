"""The physical models: pure JAX functions, one module per phenomenon.

- :mod:`invrecon.models.tires`: Fiala side force, combined slip, locked wheels.
- :mod:`invrecon.models.trajectory`: planar 3-DOF spin-out to rest.
- :mod:`invrecon.models.spin`: SPIN2 separation velocities.
- :mod:`invrecon.models.impact`: collinear, CRASH momentum, planar impact mechanics, central collisions.
- :mod:`invrecon.models.crush`: CRASH3 crush energy, coefficients, EES, damage-only delta-V.

The time history of a spin-out is ``invrecon.models.trajectory.trajectory`` (not re-exported here,
where its name would hide its module).
"""

from invrecon.models.crush import (
    barrier_delta_v,
    coefficients_from_campbell,
    coefficients_from_prasad,
    crush_energy,
    damage_delta_v,
    damage_delta_v_with_restitution,
    energy_correction_factor,
    energy_equivalent_speed,
    uniform_crush_energy,
)
from invrecon.models.impact import (
    ImpactVehicle,
    central_collision,
    collinear_impact,
    crash_linear_momentum,
    critical_impulse_ratio,
    fixed_body,
    planar_impact,
)
from invrecon.models.spin import spin2_separation
from invrecon.models.tires import fiala_force, wheel_forces
from invrecon.models.trajectory import (
    PlanarState,
    Scene,
    Settings,
    rest_state,
    rest_state_forward,
    rest_states,
    rest_states_following,
    rest_states_following_groups,
    separation_state,
)

__all__ = [
    "ImpactVehicle",
    "PlanarState",
    "Scene",
    "Settings",
    "barrier_delta_v",
    "central_collision",
    "coefficients_from_campbell",
    "coefficients_from_prasad",
    "collinear_impact",
    "crash_linear_momentum",
    "critical_impulse_ratio",
    "crush_energy",
    "damage_delta_v",
    "damage_delta_v_with_restitution",
    "energy_correction_factor",
    "energy_equivalent_speed",
    "fiala_force",
    "fixed_body",
    "planar_impact",
    "rest_state",
    "rest_state_forward",
    "rest_states",
    "rest_states_following",
    "rest_states_following_groups",
    "separation_state",
    "spin2_separation",
    "uniform_crush_energy",
    "wheel_forces",
]
