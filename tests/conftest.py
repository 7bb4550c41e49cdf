"""Shared fixtures: the bundled cases and the Accord spin-out as model pytrees."""

from pathlib import Path

import pytest

from invrecon.case import load_case
from invrecon.config import enable_float64
from invrecon.workflows.inputs import initial_state, scene_from_case, vehicle_model, wheel_conditions

enable_float64()

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
ACCORD = CASES / "sae_2020_0639_accord_nominal.toml"

SPIN_OUT_KEYS = (
    "rest",
    "wheels",
    "tires",
    "cg_to_front_axle",
    "cg_to_rear_axle",
    "front_track",
    "rear_track",
    "cg_height",
)
"""The keys of a case's ``[[vehicles]]`` table that only a spin-out uses (with the rest evidence)."""


def without_spin_out(vehicle: dict) -> None:
    """Remove a case dictionary's vehicle table's spin-out keys (:data:`SPIN_OUT_KEYS`) in place."""
    for key in SPIN_OUT_KEYS:
        vehicle.pop(key, None)


@pytest.fixture(scope="session")
def accord_case():
    return load_case(ACCORD)


@pytest.fixture(scope="session")
def accord(accord_case):
    """(vehicle, wheels, scene, initial) of the SAE 2020-01-0639 nominal run."""
    spec = accord_case.vehicles[0]
    return (
        vehicle_model(spec),
        wheel_conditions(spec),
        scene_from_case(accord_case),
        initial_state(spec),
    )
