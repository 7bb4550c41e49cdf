"""Shared fixtures: the bundled cases and the Accord spin-out as model pytrees."""

from pathlib import Path

import pytest

import invrecon  # noqa: F401  (float64 on)
from invrecon.case import load_case
from invrecon.simulation import initial_state, scene_from_case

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
        spec.to_vehicle(),
        spec.to_wheel_conditions(),
        scene_from_case(accord_case),
        initial_state(spec),
    )
