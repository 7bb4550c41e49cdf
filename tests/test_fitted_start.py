"""The search's main start: the crash3 speeds with every unknown fitted so that the impact gives the
crash3 estimate's separation velocities (``invrecon.inverse.result._separation_fitted``)."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from invrecon.batch.synthetic import synthetic_case
from invrecon.case import load_case, parse_case
from invrecon.inverse import build_problem, crash3_estimate, solve_problem
from invrecon.inverse.problem import SPEED_KIND, impact_at
from invrecon.inverse.result import (
    FITTED_START_VELOCITY_SD,
    FITTED_START_YAW_RATE_SD,
    _crash3_start,
    _separation_fitted,
)
from invrecon.inverse.solvers import start_objectives

CASES = Path(__file__).resolve().parents[1] / "cases"

SEED, INDEX = 0, 101
"""A synthetic case (``invrecon synth``) whose trajectory option converges for both vehicles and
whose crash3 speeds are within 2 % and 19 % of the truth, but from whose crash3 start (the other
unknowns at their priors' centres) the search ended at a point missing the rests by up to 20 sd."""


@pytest.fixture(scope="module")
def problem():
    text = synthetic_case(SEED, INDEX)
    return build_problem(parse_case(tomllib.loads(text), f"synthetic_{SEED}_{INDEX:05d}.toml"))


def test_the_fitted_start_gives_the_crash3_separation_velocities_and_fits_the_rests_better(problem):
    estimate = crash3_estimate(problem)
    assert np.all(estimate.trajectory_converged)
    crash3 = _crash3_start(problem, estimate)
    fitted = _separation_fitted(problem, estimate, crash3)
    assert not np.allclose(fitted, crash3)
    assert np.all((fitted >= problem.lower) & (fitted <= problem.upper))

    def misses(theta):
        """How far the impact's separation velocity and yaw rate at ``theta`` are from the estimate's."""
        _, impact = impact_at(problem.structure, problem.known, theta)
        velocity = np.abs(np.asarray(impact.post_velocity) - estimate.separation_velocity)
        yaw_rate = np.abs(np.asarray(impact.post_yaw_rate) - estimate.separation_yaw_rate)
        return np.max(velocity), np.max(yaw_rate)

    velocity, yaw_rate = misses(fitted)
    assert velocity < FITTED_START_VELOCITY_SD
    assert yaw_rate < FITTED_START_YAW_RATE_SD
    # From the crash3 start the impact separates the vehicles otherwise: 0.56 m/s and 29 deg/s off.
    crash3_velocity, crash3_yaw_rate = misses(crash3)
    assert velocity < crash3_velocity / 3.0
    assert yaw_rate < crash3_yaw_rate / 10.0

    # Its spin-outs end far closer to the rests: the whole objective drops by orders of magnitude.
    objectives = start_objectives(problem, np.stack([crash3, fitted]))
    assert objectives[1] < objectives[0] / 100.0


def test_the_solve_from_the_fitted_start_fits_the_evidence_and_covers_the_truth(problem):
    result = solve_problem(problem)
    assert result.converged and result.fit_ok, result.message
    truth = problem.truth()
    for i, unknown in enumerate(problem.unknowns):
        if unknown.kind == SPEED_KIND:
            speed = result.vehicles[problem.vehicle_ids[unknown.vehicle]].impact_speed
            assert speed.lo <= truth[i] <= speed.hi, (unknown.name, speed, truth[i])


def test_without_spin_outs_the_start_is_the_crash3_start():
    # The RICSAC cases have no rest positions (the chain stops at separation).
    problem = build_problem(load_case(CASES / "ricsac_01.toml"))
    estimate = crash3_estimate(problem)
    crash3 = _crash3_start(problem, estimate)
    np.testing.assert_array_equal(_separation_fitted(problem, estimate, crash3), crash3)
