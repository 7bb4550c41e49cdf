"""The Bayesian posterior (invrecon.uncertainty.posterior, ``invrecon posterior``).

Both samplers must recover a posterior that is known exactly: a correlated normal, and a case whose
residuals are affine in its unknowns (the two impact speeds, with the restitution and the impulse
ratio fixed, against measured separation velocities: planar impact mechanics is linear in the
approach velocities), where the posterior is the Laplace approximation itself. A mean is checked
within 4 of its Monte Carlo standard errors (sd / sqrt(ESS)); an sd within 4 of its own,
sd / sqrt(2 ESS) for a normal, about 5 % at an ESS of 1,000.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from invrecon.case import parse_case
from invrecon.cli import app
from invrecon.cli.posterior import POSTERIOR_METHODS
from invrecon.inverse import build_problem, solve_problem
from invrecon.inverse.result import Z95
from invrecon.uncertainty import posterior as posterior_module
from invrecon.uncertainty.posterior import (
    METHODS,
    PARETO_K_LIMIT,
    Draws,
    constrain,
    importance_sample,
    laplace_invalid,
    log_jacobian,
    nuts_sample,
    residual_jacobian,
    sample_posterior,
    summarise,
    unconstrain,
    weighted_quantiles,
)

CASE = Path(__file__).resolve().parents[1] / "cases" / "intersection_honda_crownvic.toml"
runner = CliRunner()

MEAN = np.array([1.0, -2.0, 0.5])
_A = np.array([[1.0, 0.6, 0.0], [0.6, 2.0, 0.3], [0.0, 0.3, 0.5]])
COVARIANCE = 0.04 * _A @ _A.T
PRECISION = np.linalg.inv(COVARIANCE)


def _gaussian(theta):
    d = theta - MEAN
    return -0.5 * d @ jnp.asarray(PRECISION) @ d


_gaussian_batch = jax.jit(jax.vmap(_gaussian))


def _check_recovered(draws: Draws, mean: np.ndarray, covariance: np.ndarray) -> None:
    for i in range(len(mean)):
        s = summarise(draws.theta[:, i], draws)
        sd = math.sqrt(covariance[i, i])
        assert abs(s.mean - mean[i]) < 4.0 * s.mcse, (i, s, mean[i])
        assert abs(s.sd - sd) < 4.0 * sd / math.sqrt(2.0 * s.ess), (i, s, sd)
        # The 95 % interval of a normal, its ends within the Monte Carlo error of a 2.5 % quantile.
        assert s.lo == pytest.approx(mean[i] - Z95 * sd, abs=0.15 * sd)
        assert s.hi == pytest.approx(mean[i] + Z95 * sd, abs=0.15 * sd)


def test_importance_sampling_recovers_a_correlated_normal():
    start = MEAN + 0.05  # a slightly wrong mode: the weights correct it
    draws = importance_sample(
        lambda t: _gaussian_batch(jnp.asarray(t)), start, PRECISION, MEAN - 5, MEAN + 5, 4000, seed=1
    )
    assert draws.ok, draws.warnings
    assert draws.diagnostics["pareto_k"] < 0.5
    assert draws.ess > 2000
    assert draws.weights.sum() == pytest.approx(1.0)
    _check_recovered(draws, MEAN, COVARIANCE)


def test_nuts_recovers_a_correlated_normal():
    draws = nuts_sample(_gaussian, MEAN + 0.05, PRECISION, MEAN - 5, MEAN + 5, 1000, seed=2, warmup=200)
    d = draws.diagnostics
    assert draws.ok, draws.warnings
    assert d["divergences"] == 0 and d["rhat_max"] < 1.01 and d["ess_bulk_min"] > 400
    assert draws.theta.shape == (1000, 3) and draws.chains == 4
    _check_recovered(draws, MEAN, COVARIANCE)


def test_a_poor_proposal_is_flagged_by_k_hat():
    # A proposal ten times too narrow: the weights have the heavy tail k-hat measures.
    draws = importance_sample(
        lambda t: _gaussian_batch(jnp.asarray(t)), MEAN, 100.0 * PRECISION, MEAN - 5, MEAN + 5, 2000, seed=3
    )
    assert draws.diagnostics["pareto_k"] > PARETO_K_LIMIT
    assert not draws.ok
    assert "Pareto k-hat" in draws.warnings[0]


def test_unconstrained_coordinates_and_weighted_quantiles():
    lower, upper = jnp.array([0.5, -1.0]), jnp.array([67.0, 1.0])
    theta = jnp.array([22.0, 0.3])
    u = unconstrain(theta, lower, upper)
    assert np.allclose(constrain(u, lower, upper), theta, rtol=1e-12)
    jac = jax.jacfwd(constrain)(u, lower, upper)
    assert float(log_jacobian(u, lower, upper)) == pytest.approx(
        float(jnp.log(jnp.linalg.det(jac))), rel=1e-12
    )
    values = np.arange(1.0, 101.0)
    assert weighted_quantiles(values, np.ones(100), [0.5])[0] == pytest.approx(50.5)
    # All the weight on one draw: every quantile is that draw.
    weights = np.zeros(100)
    weights[41] = 1.0
    assert np.allclose(weighted_quantiles(values, weights, [0.025, 0.975]), 42.0)


@pytest.fixture(scope="module")
def linear(linear_case):
    problem = build_problem(parse_case(copy.deepcopy(linear_case), "linear"))
    result = solve_problem(problem)
    assert result.converged, result.message
    return problem, result


def test_the_residuals_are_affine_in_the_speeds(linear):
    problem, result = linear
    jacobian = [
        np.asarray(residual_jacobian(problem.structure, problem.known, problem.evidence, jnp.asarray(t)))
        for t in (result.theta, result.theta * 1.1)
    ]
    assert np.allclose(jacobian[0], jacobian[1], rtol=1e-9, atol=1e-12)
    assert laplace_invalid(problem, result, jacobian[0]) is None


def test_the_samplers_start_from_the_solves_own_jacobian(linear, monkeypatch):
    # The Laplace approximation the samplers start from takes the Jacobian the solve's intervals took
    # (forward mode's here: no spin-outs); they compile none of their own where the result has one,
    # and a result without one gets forward mode's.
    problem, result = linear
    exact = residual_jacobian(problem.structure, problem.known, problem.evidence, jnp.asarray(result.theta))
    np.testing.assert_allclose(result.jacobian, np.asarray(exact), rtol=1e-9, atol=1e-12)

    def refuse(*args):
        raise AssertionError("the samplers took a Jacobian of their own")

    monkeypatch.setattr(posterior_module, "residual_jacobian", refuse)
    found = sample_posterior(problem, "importance", 200, seed=0, result=result)
    assert found.method == "importance" and found.fallback is None
    without = dataclasses.replace(result, jacobian=None)
    with pytest.raises(AssertionError, match="of their own"):
        sample_posterior(problem, "importance", 200, seed=0, result=without)


def test_both_samplers_recover_the_exact_posterior_of_a_linear_case(linear):
    problem, result = linear
    jacobian = np.asarray(
        residual_jacobian(problem.structure, problem.known, problem.evidence, jnp.asarray(result.theta))
    )
    exact = np.linalg.inv(jacobian.T @ jacobian)
    importance = sample_posterior(problem, "importance", 4000, seed=0, result=result)
    nuts = sample_posterior(problem, "nuts", 1000, seed=0, result=result, warmup=200)
    assert importance.method == "importance" and importance.fallback is None and importance.ok
    assert nuts.method == "nuts" and nuts.ok, nuts.warnings
    assert importance.draws.diagnostics["coordinates"] == ["log", "log"]
    for found in (importance, nuts):
        _check_recovered(found.draws, np.asarray(result.theta), exact)
    # The two agree with each other, and with the Laplace interval, which is exact here.
    for vid in ("accord", "crown_victoria"):
        a, b = importance.vehicles[vid]["impact_speed"], nuts.vehicles[vid]["impact_speed"]
        assert abs(a.mean - b.mean) < 4.0 * math.hypot(a.mcse, b.mcse)
        laplace = importance.laplace[vid]["impact_speed"]
        assert (a.hi - a.lo) == pytest.approx(laplace.hi - laplace.lo, rel=0.05)
        assert (b.hi - b.lo) == pytest.approx(laplace.hi - laplace.lo, rel=0.07)
        assert importance.vehicles[vid]["delta_v"].lo < result.vehicles[vid].delta_v.value
    # PDOF does not move with the speeds at fixed e and mu: no interval, as the Laplace one.
    assert importance.vehicles["accord"]["pdof"].lo is None


def test_importance_falls_back_to_nuts_where_the_optimum_is_at_a_bound(linear_case):
    d = copy.deepcopy(linear_case)
    d["solve"]["vehicles"][0]["speed_bounds"] = ["10 mph", "45 mph"]  # the data want about 50 mph
    problem = build_problem(parse_case(d, "bounded"))
    result = solve_problem(problem)
    found = sample_posterior(problem, "importance", 400, seed=0, result=result, warmup=100)
    assert found.method == "nuts" and found.requested == "importance"
    assert "speed.accord at a bound" in found.fallback
    assert found.warnings[0].startswith("importance sampling fell back to NUTS")
    upper = 45 * 0.44704
    assert found.unknowns["speed.accord"].hi <= upper
    assert found.unknowns["speed.accord"].mean < upper


def test_methods_agree_and_the_command_line_imports_no_jax():
    assert POSTERIOR_METHODS == METHODS
    code = "import sys, invrecon.cli, invrecon.cli.posterior; print('jax' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=os.environ
    )
    assert out.stdout.strip() == "False"
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0 and "posterior" in result.stdout


def _inline(value) -> str:
    """A TOML inline value: JSON's strings, numbers and arrays are TOML's; tables become inline."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_inline(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_inline(v) for v in value) + "]"
    return json.dumps(value)


def _case_file(tmp_path: Path, data: dict) -> Path:
    """``data`` written as a case file, every table inline."""
    path = tmp_path / "case.toml"
    path.write_text("".join(f"{json.dumps(k)} = {_inline(v)}\n" for k, v in data.items()), encoding="utf-8")
    assert tomllib.loads(path.read_text(encoding="utf-8")) == data
    return path


@pytest.fixture(scope="module")
def crush_case_file(tmp_path_factory, linear_case) -> Path:
    """The linear case with the intersection case's crush profiles back (EES and its intervals)."""
    original = tomllib.loads(CASE.read_text(encoding="utf-8"))
    d = copy.deepcopy(linear_case)
    for vehicle, source in zip(d["vehicles"], original["vehicles"], strict=True):
        vehicle["crush"] = source["crush"]
    d["solve"]["unknowns"] += ["stiffness.accord"]
    d["solve"]["crush_energy_sd"] = 0.15
    return _case_file(tmp_path_factory.mktemp("posterior"), d)


def test_cli_json_has_the_contracted_keys(crush_case_file, tmp_path):
    picture = tmp_path / "posterior.png"
    result = runner.invoke(
        app,
        [
            "posterior",
            str(crush_case_file),
            "--samples",
            "2000",
            "--seed",
            "3",
            "--json",
            "--plot",
            str(picture),
        ],
    )
    assert result.exit_code in (0, 1), result.output
    payload = json.loads(result.stdout)
    assert {"method", "samples", "diagnostics", "vehicles", "seed", "fallback", "unknowns"} <= set(payload)
    assert payload["samples"] == 2000 and payload["seed"] == 3
    assert payload["method"] in METHODS
    if payload["method"] == "importance":
        assert {"pareto_k", "ess"} <= set(payload["diagnostics"])
    for vehicle in payload["vehicles"].values():
        for key in ("impact_speed_mps", "delta_v_mps", "pdof_deg", "ees_mps"):
            record = vehicle[key]
            assert {"mean", "lo", "hi", "sd", "ess", "laplace"} <= set(record), key
            assert {"value", "lo", "hi"} <= set(record["laplace"])
        speed = vehicle["impact_speed_mps"]
        assert speed["lo"] < speed["mean"] < speed["hi"]
        assert speed["laplace"]["lo"] < speed["laplace"]["value"] < speed["laplace"]["hi"]
        assert abs(vehicle["pdof_deg"]["mean"]) <= 180.0
    # The stiffness of the Accord's profile is unknown: its EES has an interval; the Ford's does not.
    assert payload["vehicles"]["accord"]["ees_mps"]["lo"] is not None
    assert payload["vehicles"]["crown_victoria"]["ees_mps"]["lo"] is None
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = runner.invoke(app, ["posterior", str(crush_case_file), "--samples", "500", "--units", "si"])
    assert table.exit_code in (0, 1), table.output
    assert "Laplace [95 %]" in table.stdout and "impact speed" in table.stdout and "km/h" in table.stdout
    assert "Pareto k-hat" in table.stdout or "R-hat" in table.stdout


@pytest.mark.parametrize(
    ("arguments", "option"),
    [
        (["--method", "mcmc"], "--method"),
        (["--samples", "10"], "--samples"),
        (["--samples", "many"], "--samples"),
    ],
)
def test_bad_options_exit_2_naming_the_option(crush_case_file, arguments, option):
    result = runner.invoke(app, ["posterior", str(crush_case_file), *arguments])
    assert result.exit_code == 2
    assert option in result.stderr
    assert result.stdout == ""
    assert "Traceback" not in result.output


def test_a_case_without_solve_exits_2_naming_the_section(tmp_path):
    d = tomllib.loads(CASE.read_text(encoding="utf-8"))
    d.pop("solve")
    result = runner.invoke(app, ["posterior", str(_case_file(tmp_path, d)), "--json"])
    assert result.exit_code == 2
    assert "solve" in result.stderr and result.stdout == ""
