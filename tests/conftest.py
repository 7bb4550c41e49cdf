"""Shared fixtures: the bundled cases and the Accord spin-out as model pytrees; one compilation cache
for the test session."""

import copy
import os
import shutil
import tempfile
import tomllib
from pathlib import Path

import jax
import numpy as np
import pytest

from invrecon.case import load_case, parse_case
from invrecon.config import compilation_cache_environment, enable_compilation_cache, enable_float64
from invrecon.inverse import build_problem
from invrecon.inverse.problem import predict, residuals
from invrecon.workflows.inputs import initial_state, scene_from_case, vehicle_model, wheel_conditions

enable_float64()

predict_jit = jax.jit(predict, static_argnums=0)
residuals_jit = jax.jit(residuals, static_argnums=0)
"""``predict`` and ``residuals`` compiled once per structure: run eagerly, every operation outside the
spin-outs' loop is compiled on its own, which costs seconds at each first call."""

SESSION_CACHE_VARIABLE = "INVRECON_TEST_SESSION_CACHE"
"""Where the session's compilation cache is: made empty by the first process of the session (the
controller of ``pytest -n``, or the only one), and inherited by the test workers, the notebooks'
kernels and the commands the tests start."""


def pytest_configure(config):
    """Keep every compiled function of the session in one cache folder, empty at the session's start.

    The same programs (the bundled cases' solves above all) are compiled by each test worker, each
    notebook's kernel and each command a test runs as a process; with the cache, the first to compile
    one writes it and the others load it. A test of a cache of its own sets its own folder."""
    folder = os.environ.get(SESSION_CACHE_VARIABLE)
    if folder is None:
        folder = tempfile.mkdtemp(prefix="invrecon-test-cache-")
        os.environ[SESSION_CACHE_VARIABLE] = folder
        config.add_cleanup(lambda: shutil.rmtree(folder, ignore_errors=True))
    os.environ.update(compilation_cache_environment(Path(folder)))
    os.environ["INVRECON_CACHE_DIR"] = folder
    enable_compilation_cache(folder)


ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
ACCORD = CASES / "sae_2020_0639_accord_nominal.toml"
INTERSECTION = CASES / "intersection_honda_crownvic.toml"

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


@pytest.fixture(scope="session")
def linear_case() -> dict:
    """The intersection case with no spin-out and no crush: two unknown speeds against measured
    separation velocities (sd 1 m/s), mu = 0.2 and e = 0.1 fixed, the evidence off the truth by a few
    tenths of a m/s. Planar impact mechanics is linear in the approach velocities, so the residuals
    are affine in the unknowns. A fresh copy of the case dictionary for each use is the caller's."""
    d = tomllib.loads(INTERSECTION.read_text(encoding="utf-8"))
    for vehicle in d["vehicles"]:
        for key in (*SPIN_OUT_KEYS, "crush"):
            vehicle.pop(key, None)
    d["impact"].pop("impulse_ratio_fraction")
    d["impact"]["impulse_ratio"] = 0.2
    solve = d["solve"]
    solve["unknowns"] = ["speed.accord", "speed.crown_victoria"]
    for key in ("priors", "surface", "crush_energy_sd"):
        solve.pop(key, None)
    solve["truth"] = {"speed.accord": "73.363 ft/s", "speed.crown_victoria": "73.363 ft/s"}
    for vehicle in solve["vehicles"]:
        vehicle["separation"] = {"velocity": [0.0, 0.0], "velocity_sd": "1 m/s"}
    problem = build_problem(parse_case(copy.deepcopy(d), "linear"))
    velocity = np.asarray(predict_jit(problem.structure, problem.known, problem.truth()).impact.post_velocity)
    for i, vehicle in enumerate(solve["vehicles"]):
        vehicle["separation"]["velocity"] = [
            float(velocity[i, 0]) + 0.3 * (-1) ** i,
            float(velocity[i, 1]) - 0.2,
        ]
    return d
