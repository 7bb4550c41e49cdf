"""Evidence that real cases have: separation velocities, travel directions, EDR position and braking,
pre-impact skid marks; and cases that give no spin-out data (no axles, tracks, CG height or tires)."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from invrecon.case import parse_case
from invrecon.case.loader import CaseError
from invrecon.inverse import build_problem, solve_problem
from invrecon.inverse.crash3 import crash3_estimate
from invrecon.inverse.result import Z95, Estimate, skid_start_speed
from invrecon.units import FOOT, MPH, STANDARD_GRAVITY

from .conftest import predict_jit, residuals_jit, without_spin_out

CASE = Path(__file__).resolve().parents[1] / "cases" / "intersection_honda_crownvic.toml"
TRUE_SPEED = 73.363 * FOOT


@pytest.fixture(scope="module")
def data() -> dict:
    return tomllib.loads(CASE.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def truth(data):
    problem = build_problem(parse_case(copy.deepcopy(data), "truth"))
    return predict_jit(problem.structure, problem.known, problem.truth())


def _without_spin_out(data: dict) -> dict:
    d = copy.deepcopy(data)
    for vehicle in d["vehicles"]:
        without_spin_out(vehicle)
    d["solve"]["unknowns"] = ["speed.accord", "speed.crown_victoria", "restitution", "impulse_ratio_fraction"]
    d["solve"]["truth"].pop("friction")
    return d


def _residual(problem, name: str, theta=None) -> float:
    theta = problem.truth() if theta is None else theta
    r = residuals_jit(problem.structure, problem.known, problem.evidence, theta)
    return float(dict(zip(problem.residual_names(), np.asarray(r), strict=True))[name])


def test_separation_velocities_alone_recover_the_speeds_without_spin_out_data(data, truth):
    d = _without_spin_out(data)
    velocity, yaw_rate = np.asarray(truth.impact.post_velocity), np.asarray(truth.impact.post_yaw_rate)
    for i, vehicle in enumerate(d["solve"]["vehicles"]):
        vehicle["separation"] = {
            "velocity": [float(velocity[i, 0]), float(velocity[i, 1])],
            "velocity_sd": "0.5 m/s",
            "yaw_rate": float(yaw_rate[i]),
            "yaw_rate_sd": "20 deg/s",
        }
    problem = build_problem(parse_case(d, "separation"))
    assert not problem.structure.trajectories
    assert problem.known.vehicles is None
    assert abs(_residual(problem, "separation.accord.velocity_x")) < 1e-9
    estimate = crash3_estimate(problem)
    assert estimate.method == "measured separation velocities + linear momentum"
    assert estimate.impact_speed == pytest.approx([TRUE_SPEED] * 2, rel=1e-6)
    result = solve_problem(problem)
    assert result.converged, result.message
    for vehicle in result.vehicles.values():
        assert vehicle.impact_speed.value == pytest.approx(TRUE_SPEED, rel=0.005)
        assert vehicle.impact_speed.lo < TRUE_SPEED < vehicle.impact_speed.hi
        assert vehicle.rest_measured is None


def test_travel_direction_residual_is_the_angle_over_its_sd(data, truth):
    d = _without_spin_out(data)
    velocity = np.asarray(truth.impact.post_velocity)
    direction = math.atan2(velocity[0, 1], velocity[0, 0])
    d["solve"]["vehicles"][0]["separation"] = {
        "travel_direction": direction + math.radians(3.0),
        "travel_direction_sd": "2 deg",
    }
    problem = build_problem(parse_case(d, "direction"))
    expected = 2.0 * math.sin(math.radians(-3.0) / 2) / math.radians(2.0)
    assert _residual(problem, "separation.accord.travel_direction") == pytest.approx(expected, rel=1e-9)


def test_edr_speed_with_braking_after_the_last_sample(data):
    d = copy.deepcopy(data)
    # Sampled 0.5 s before the impact, then braking at 0.7 g: the car was 7.6 mph faster at the sample.
    gain = 0.7 * STANDARD_GRAVITY * 0.5
    d["edr"] = [
        {"vehicle": "accord", "speed": TRUE_SPEED + gain, "sample_time": "0.5 s", "braking_deceleration": 0.7}
    ]
    problem = build_problem(parse_case(d, "edr"))
    assert abs(_residual(problem, "edr.accord.speed")) < 1e-9
    d["edr"][0].pop("sample_time")
    problem = build_problem(parse_case(d, "edr"))
    assert _residual(problem, "edr.accord.speed") == pytest.approx(-gain / (1.5 * MPH), rel=1e-9)


def test_edr_delta_v_at_the_module_position(data, truth):
    d = copy.deepcopy(data)
    r = (0.5, -0.3)
    d["edr"] = [{"vehicle": "accord", "delta_v": 0.0, "position": [f"{r[0]} m", f"{r[1]} m"]}]
    problem = build_problem(parse_case(d, "module"))
    # The module's longitudinal change: the CG's minus the change of yaw rate times its lateral arm.
    longitudinal = float(truth.impact.delta_v_components[0, 0])
    at_module = longitudinal - float(truth.impact.yaw_rate_change[0]) * r[1]
    assert _residual(problem, "edr.accord.delta_v") == pytest.approx(at_module / (2.0 * MPH), rel=1e-9)
    assert at_module != pytest.approx(longitudinal, rel=0.05)


def test_skid_start_speed_from_the_impact_speed(data):
    d = _without_spin_out(data)
    d["solve"]["vehicles"][0]["separation"] = {"velocity": [0.0, 0.0], "velocity_sd": "100 m/s"}
    d["solve"]["vehicles"][0]["skid"] = {"length": "40 ft", "drag_factor": 0.7, "drag_factor_sd": 0.05}
    problem = build_problem(parse_case(d, "skid"))

    v, sd_v = 20.0, 0.5
    estimate = skid_start_speed(problem, "accord", Estimate(v, v - Z95 * sd_v, v + Z95 * sd_v, sd_v))
    distance = 40 * FOOT
    v0 = math.sqrt(v**2 + 2 * 0.7 * STANDARD_GRAVITY * distance)
    assert estimate.value == pytest.approx(v0, rel=1e-12)
    sd = math.hypot(v * sd_v, STANDARD_GRAVITY * distance * 0.05) / v0
    assert estimate.sd == pytest.approx(sd, rel=1e-9)
    assert (estimate.hi - estimate.lo) / 2 == pytest.approx(Z95 * sd, rel=1e-9)
    assert skid_start_speed(problem, "crown_victoria", Estimate(v)) is None


def test_rest_evidence_without_spin_out_data_names_the_missing_fields(data):
    d = copy.deepcopy(data)
    for key in ("tires", "cg_height"):
        d["vehicles"][0].pop(key)
    with pytest.raises(ValueError, match=r"accord.\).cg_height, .*accord.\).tires: missing"):
        build_problem(parse_case(d, "missing"))


def test_an_empty_separation_table_is_refused(data):
    d = copy.deepcopy(data)
    d["solve"]["vehicles"][0]["separation"] = {"velocity_sd": "1 m/s"}
    with pytest.raises(CaseError, match="separation"):
        parse_case(d, "empty")
