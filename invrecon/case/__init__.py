"""The case-file schema: one module per section, validated with pydantic, converted to SI.

:func:`load_case` reads and validates a TOML case file; a file that cannot be used raises
:class:`CaseError` listing every problem, each naming the file, the dotted field, the value and the
rule. The schema and its validation import no JAX. docs/case-files.md documents every field.

- :mod:`invrecon.case.vehicles`: ``[[vehicles]]`` (dimensions, inertia, tires, wheels, separation, rest);
- :mod:`invrecon.case.objects`: ``[[objects]]`` (fixed collision partners: a rigid barrier, a pole);
- :mod:`invrecon.case.scene`: ``[scene]`` and ``[simulation]``;
- :mod:`invrecon.case.crush`: ``[vehicles.crush]`` and ``[damage]``;
- :mod:`invrecon.case.impact`: ``[impact]``;
- :mod:`invrecon.case.solve`: ``[solve]`` and ``[[edr]]``;
- :mod:`invrecon.case.loader`: the whole file.
"""

from invrecon.case.crush import CrushEvidence, DamageSection, StiffnessSpec
from invrecon.case.impact import ImpactSection, ImpactVehicleSpec, PolarPointSpec
from invrecon.case.loader import SCHEMA_VERSION, Case, CaseError, load_case, parse_case
from invrecon.case.objects import ObjectSpec
from invrecon.case.scene import FrictionZoneSpec, SceneSpec, SimulationSpec
from invrecon.case.solve import EdrRecord, PriorSpec, SolveSection, SolveVehicleSpec
from invrecon.case.vehicles import (
    AerodynamicsSpec,
    PublishedRestSpec,
    RestSpec,
    SeparationSpec,
    TireSpec,
    VehicleSpec,
    WheelSpec,
    WheelsSpec,
)

__all__ = [
    "SCHEMA_VERSION",
    "AerodynamicsSpec",
    "Case",
    "CaseError",
    "CrushEvidence",
    "DamageSection",
    "EdrRecord",
    "FrictionZoneSpec",
    "ImpactSection",
    "ImpactVehicleSpec",
    "ObjectSpec",
    "PolarPointSpec",
    "PriorSpec",
    "PublishedRestSpec",
    "RestSpec",
    "SceneSpec",
    "SeparationSpec",
    "SimulationSpec",
    "SolveSection",
    "SolveVehicleSpec",
    "StiffnessSpec",
    "TireSpec",
    "VehicleSpec",
    "WheelSpec",
    "WheelsSpec",
    "load_case",
    "parse_case",
]
