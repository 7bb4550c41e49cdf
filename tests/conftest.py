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
