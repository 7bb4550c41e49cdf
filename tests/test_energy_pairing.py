"""The crush-energy evidence of the solve: which energy of the impact the CRASH3 profiles measure.

The pairing (docs/inverse.md, "The crush energy evidence"): the profiles' CRASH3 energy *before* the
energy correction against the impact's normal work of the approach period, ``Delta E_n / (1 - e^2)``.
The case here has the principal directions of force of the impact (so the energy correction factor
is 1.37, not 1) and a restitution of 0.3 (so ``1 / (1 - e^2) = 1.10``); its profiles are scaled so
that they carry exactly the derived pairing's energy at the true speeds. The old pairing (the net
normal loss against the corrected energy) is then 3 standard deviations off (its speeds about 20 %
high), and the solve from the crush energy and the travel directions alone must recover the true
speeds.
"""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from invrecon.batch.synthetic import crush_scale
from invrecon.case import parse_case
from invrecon.inverse import build_problem, solve_problem
from invrecon.inverse.problem import approach_energy
from invrecon.units import FOOT

from .conftest import predict_jit, residuals_jit, without_spin_out

CASE = Path(__file__).resolve().parents[1] / "cases" / "intersection_honda_crownvic.toml"
RESTITUTION = 0.3
SHARES = (0.45, 0.55)


def _case_data() -> dict:
    """The intersection case at e = 0.3, with the impact's PDOFs, no rest and no spin-out data."""
    data = tomllib.loads(CASE.read_text(encoding="utf-8"))
    data["impact"]["restitution"] = RESTITUTION
    data["solve"]["unknowns"] = ["speed.accord", "speed.crown_victoria"]
    data["solve"]["priors"] = {}
    data["solve"]["truth"] = {k: data["solve"]["truth"][k] for k in data["solve"]["unknowns"]}
    for vehicle in data["vehicles"]:
        without_spin_out(vehicle)
    return data


def _pairing_case() -> tuple[dict, object]:
    """The case with its PDOFs, travel directions and profiles from the model at the truth."""
    data = _case_data()
    shapes = []
    for vehicle in data["vehicles"]:
        depths = [float(d.split()[0]) for d in vehicle["crush"]["depths"]]
        shapes.append(np.array(depths) / max(depths))
    # The truth's impact: travel directions (the evidence) and PDOFs (set on the profiles).
    for solve_vehicle in data["solve"]["vehicles"]:
        solve_vehicle["separation"] = {"travel_direction": 0.0}
    problem = build_problem(parse_case(copy.deepcopy(data), "pairing"))
    truth = predict_jit(problem.structure, problem.known, problem.truth())
    energy = float(approach_energy(truth.impact, RESTITUTION))
    velocity = np.asarray(truth.impact.post_velocity)
    for i, (vehicle, solve_vehicle) in enumerate(
        zip(data["vehicles"], data["solve"]["vehicles"], strict=True)
    ):
        solve_vehicle["separation"] = {
            "travel_direction": math.atan2(velocity[i, 1], velocity[i, 0]),
            "travel_direction_sd": "2 deg",
        }
        crush = vehicle["crush"]
        crush["pdof"] = float(truth.impact.pdof[i])
        spec = problem.case.vehicle(vehicle["id"]).crush
        scale = crush_scale(shapes[i] * 0.1, spec.width, *spec.coefficients(), SHARES[i] * energy)
        crush["depths"] = [float(d) for d in scale * shapes[i] * 0.1]
    return data, truth


@pytest.fixture(scope="module")
def pairing():
    data, truth = _pairing_case()
    return build_problem(parse_case(data, "pairing")), truth


def test_the_profiles_carry_the_approach_periods_normal_work(pairing):
    problem, truth = pairing
    e = problem.evidence
    factors = np.asarray(e.crush_correction)
    # The PDOFs lie 31.2 deg from the faces' normals (left side -90 deg, front 0 deg): CRASH3's
    # factor 1 + tan^2 a = 1.37 on both, where the old pairing took it as crush.
    angles = np.asarray(truth.impact.pdof) - np.radians([-90.0, 0.0])
    assert np.degrees(np.abs(angles)) == pytest.approx(31.2, abs=0.1)
    assert factors == pytest.approx(1.0 + np.tan(angles) ** 2, rel=1e-9)
    # The derived pairing: the energy residual is zero at the truth ...
    r = dict(
        zip(
            problem.residual_names(),
            np.asarray(residuals_jit(problem.structure, problem.known, e, problem.truth())),
            strict=True,
        )
    )
    assert abs(r["crush_energy"]) < 0.01
    # ... and the pairing it replaces (net normal loss against the corrected energy) is far off.
    old = (float(truth.impact.energy_loss_normal) - float(np.sum(e.crush_energy))) / float(e.crush_sd)
    assert old < -2.5
    # The approach work is the net normal loss over 1 - e^2.
    loss = float(truth.impact.energy_loss_normal)
    assert float(approach_energy(truth.impact, RESTITUTION)) == pytest.approx(loss / (1 - RESTITUTION**2))


def test_crush_and_travel_directions_recover_the_speeds(pairing):
    problem, _ = pairing
    assert not problem.structure.trajectories
    result = solve_problem(problem)
    assert result.converged, result.message
    true_speed = 73.363 * FOOT
    for vehicle in result.vehicles.values():
        estimate = vehicle.impact_speed
        assert estimate.value == pytest.approx(true_speed, rel=0.01)
        assert estimate.lo < true_speed < estimate.hi
