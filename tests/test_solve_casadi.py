"""The CasADi/IPOPT path of the inverse reconstruction against optax + Levenberg-Marquardt.

Both solvers minimise the same JAX objective on the intersection case; the module fixtures solve it
once with each (compiling the problem's functions once, about a minute on 2 cores) and the tests
share them. The iteration-cap tests reuse the compiled functions.
"""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import invrecon.inverse.casadi_solver as casadi_solver
from invrecon.case import load_case
from invrecon.cli import app
from invrecon.cli._common import EXIT_NOT_CONVERGED
from invrecon.inverse import METHODS, build_problem, solve_problem
from invrecon.inverse.casadi_solver import ipopt_options, solve_casadi
from invrecon.inverse.problem import SPEED_KIND

from .conftest import CASES

INTERSECTION = CASES / "intersection_honda_crownvic.toml"


@pytest.fixture(scope="module")
def problem():
    return build_problem(load_case(INTERSECTION))


@pytest.fixture(scope="module")
def optax_result(problem):
    return solve_problem(problem, "optax")


@pytest.fixture(scope="module")
def casadi_result(problem):
    return solve_problem(problem, "casadi")


def test_casadi_is_a_method():
    assert "casadi" in METHODS
    options = ipopt_options()
    assert options["ipopt"]["hessian_approximation"] == "exact"  # the Gauss-Newton J^T J
    assert options["ipopt"]["print_level"] == 0 and options["print_time"] is False


def test_casadi_reports_its_method_and_convergence(casadi_result):
    assert casadi_result.method == "casadi"
    assert casadi_result.converged and casadi_result.fit_ok
    # IPOPT's two success statuses (the second: acceptable_tol met for 15 iterations in a row).
    assert casadi_result.message.startswith(
        ("IPOPT converged: Solve_Succeeded", "IPOPT converged: Solved_To_Acceptable_Level")
    )
    # Gauss-Newton Hessian from the same evaluations, not finite differences: one Jacobian per iteration.
    assert 0 < casadi_result.iterations < casadi_solver.MAX_ITERATIONS
    assert casadi_result.evaluations <= casadi_result.iterations + 2


def test_optax_and_casadi_reach_the_same_optimum(problem, optax_result, casadi_result):
    assert optax_result.converged and casadi_result.converged
    for vid in problem.vehicle_ids:
        optax_speed = optax_result.vehicles[vid].impact_speed.value
        casadi_speed = casadi_result.vehicles[vid].impact_speed.value
        # 0.5 % (the agreement); measured 0.001 %. Near the optimum the objective has a
        # shallow second minimum about 0.4 % faster (objective 0.479 against 0.469, from the rest
        # positions' 0.01 ft rounding and the time step): 0.5 % would not tell them apart, so the
        # objective is compared too.
        assert casadi_speed == pytest.approx(optax_speed, rel=5e-3), vid
    # 0.5 sum(r^2) in units of the evidence's variances; the two minima differ by 1e-2.
    assert casadi_result.objective == pytest.approx(optax_result.objective, abs=1e-4)
    speeds = [i for i, u in enumerate(problem.unknowns) if u.kind == SPEED_KIND]
    assert np.all(np.isfinite(casadi_result.theta[speeds]))


def test_one_iteration_cap_does_not_converge(problem, casadi_result):
    start = np.array(problem.start, dtype=float)
    for i, unknown in enumerate(problem.unknowns):
        if unknown.kind == SPEED_KIND:
            start[i] = casadi_result.crash3.impact_speed[unknown.vehicle]
    out = solve_casadi(problem, start, max_iterations=1)
    assert not out.converged
    assert out.return_status == "Maximum_Iterations_Exceeded"
    assert out.iterations == 1
    assert out.jacobian.shape == (out.residuals.shape[0], start.shape[0])


def test_cli_casadi_exit_code_when_not_converged(monkeypatch, casadi_result):
    runner = CliRunner()
    monkeypatch.setattr(casadi_solver, "MAX_ITERATIONS", 1)
    result = runner.invoke(app, ["solve", str(INTERSECTION), "--method", "casadi", "--json"])
    assert result.exit_code == EXIT_NOT_CONVERGED, result.output
    payload = json.loads(result.stdout)
    assert payload["method"] == "casadi" and payload["converged"] is False
    assert "Maximum_Iterations_Exceeded" in payload["message"]
    assert "the solve did not converge" in result.stderr
