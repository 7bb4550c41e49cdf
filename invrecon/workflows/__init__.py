"""From a validated case to model inputs and runs.

- :mod:`invrecon.workflows.inputs`: vehicle, wheel, scene and separation pytrees of a case;
- :mod:`invrecon.workflows.spin_out`: each vehicle's spin-out to rest, and SPIN2;
- :mod:`invrecon.workflows.impact`: the ``[impact]`` section as planar impact mechanics inputs;
- :mod:`invrecon.workflows.damage`: the CRASH3 damage analysis of the crush evidence;
- :mod:`invrecon.workflows.severity`: a delta-V and PDOF as a crash pulse, its NCHRP 230 occupant risk,
  HIC and SI, and the occupant risk over an impact-duration range.
"""

from invrecon.workflows.damage import CrushResult, analyse_case, analyse_vehicle
from invrecon.workflows.impact import planar_impact_inputs
from invrecon.workflows.inputs import (
    initial_state,
    scene_from_case,
    settings_from_case,
    vehicle_model,
    wheel_conditions,
)
from invrecon.workflows.severity import (
    OccupantRange,
    OccupantSeverity,
    occupant_risk_range,
    occupant_severity,
    pulse_components,
)
from invrecon.workflows.spin_out import (
    Spin2Parameters,
    Spin2Result,
    VehicleRun,
    simulate_case,
    simulate_vehicle,
    spin2_case,
    spin2_parameters,
    spin2_to_rest,
)

__all__ = [
    "CrushResult",
    "OccupantRange",
    "OccupantSeverity",
    "Spin2Parameters",
    "Spin2Result",
    "VehicleRun",
    "analyse_case",
    "analyse_vehicle",
    "initial_state",
    "occupant_risk_range",
    "occupant_severity",
    "planar_impact_inputs",
    "pulse_components",
    "scene_from_case",
    "settings_from_case",
    "simulate_case",
    "simulate_vehicle",
    "spin2_case",
    "spin2_parameters",
    "spin2_to_rest",
    "vehicle_model",
    "wheel_conditions",
]
