"""The sampling distribution of the reconstruction (invrecon.uncertainty.sampling, ``invrecon sweep``
without ``--factors``).

The draws of the evidence must have the stated errors; for a case whose residuals are affine in the
unknowns (``linear_case`` of conftest), the re-solved unknowns are exactly normal about the estimate
with the Laplace covariance ``(J^T J)^-1``, so their mean, sds and correlation are checked against it
within their Monte Carlo errors; and on a real staged collision (RICSAC test 1, crush and
separation velocities, no spin-out) the re-solves converge and spread as the Laplace intervals say, to within
the nonlinearity of the energy evidence.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math

import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from invrecon.case import load_case, parse_case
from invrecon.cli import app
from invrecon.cli.sweep import RECONSTRUCTION_SAMPLES
from invrecon.inverse import build_problem, solve_problem
from invrecon.inverse.result import laplace_covariance
from invrecon.uncertainty.posterior import residual_jacobian
from invrecon.uncertainty.sampling import DEFAULT_SAMPLES, perturbed_evidence, sampling_distribution

from .conftest import CASES, INTERSECTION

RICSAC_1 = CASES / "ricsac_01.toml"
runner = CliRunner()


def test_the_command_line_default_is_the_library_default():
    assert RECONSTRUCTION_SAMPLES == DEFAULT_SAMPLES


def test_the_evidence_is_drawn_with_its_stated_errors():
    problem = build_problem(load_case(INTERSECTION))
    e = problem.evidence
    n = 4000
    drawn = perturbed_evidence(e, np.random.default_rng(3), n)
    rest = np.asarray(drawn.rest)
    assert rest.shape == (n, 2, 3)
    error = rest - np.asarray(e.rest)[None]
    sd = np.asarray(e.rest_sd)
    # Each rest coordinate: mean 0 and the stated sd, within 4 Monte Carlo errors.
    assert np.all(np.abs(error.mean(axis=0)) < 4.0 * sd / math.sqrt(n))
    assert np.all(np.abs(error.std(axis=0) / sd - 1.0) < 4.0 / math.sqrt(2.0 * n))
    # The profiles' energies share one relative error whose sd is the residual's over their total.
    ratio = np.asarray(drawn.crush_energy) / np.asarray(e.crush_energy)[None]
    assert np.allclose(ratio[:, 0], ratio[:, 1])
    total = float(np.sum(np.asarray(e.crush_energy) / np.asarray(e.crush_correction)))
    assert ratio[:, 0].std() == pytest.approx(float(e.crush_sd) / total, rel=4.0 / math.sqrt(2.0 * n))
    # Evidence the case does not give, and flat priors, stay as they are.
    for name in ("edr_speed", "separation_velocity", "travel_direction"):
        assert float(np.max(np.asarray(getattr(e, f"{name}_weight")))) == 0.0
        assert np.array_equal(np.asarray(getattr(drawn, name))[0], np.asarray(getattr(e, name)))
    weight = np.asarray(e.prior_weight)
    centre = np.asarray(drawn.prior_centre)
    assert np.all(centre[:, weight == 0] == np.asarray(e.prior_centre)[weight == 0])
    # A log-normal prior's centre stays positive; the sds are the case's.
    logged = (np.asarray(e.prior_log) > 0) & (weight > 0)
    assert np.all(centre[:, logged] > 0)
    assert np.array_equal(np.asarray(drawn.rest_sd)[0], sd)


@pytest.fixture(scope="module")
def linear(linear_case):
    problem = build_problem(parse_case(copy.deepcopy(linear_case), "linear"))
    result = solve_problem(problem)
    assert result.converged, result.message
    return problem, result


def test_a_linear_case_is_re_solved_to_the_laplace_normal(linear):
    problem, result = linear
    n = 400
    found = sampling_distribution(problem, n, seed=5, result=result, chunk=64)
    assert found.converged.all() and found.samples == n
    jacobian = np.asarray(
        residual_jacobian(problem.structure, problem.known, problem.evidence, jnp.asarray(result.theta))
    )
    exact = np.linalg.inv(jacobian.T @ jacobian)
    sd = np.sqrt(np.diag(exact))
    theta = found.theta
    assert np.all(np.abs(theta.mean(axis=0) - result.theta) < 4.0 * sd / math.sqrt(n))
    assert np.all(np.abs(theta.std(axis=0, ddof=1) / sd - 1.0) < 4.0 / math.sqrt(2.0 * n))
    rho = exact[0, 1] / (sd[0] * sd[1])
    # The sampling error of a correlation coefficient: (1 - rho^2) / sqrt(n).
    assert found.speed_correlation() == pytest.approx(rho, abs=4.0 * (1.0 - rho**2) / math.sqrt(n))
    summary = found.summary()["accord"]["impact_speed"]
    laplace = found.laplace["accord"]["impact_speed"]
    assert summary["q975"] - summary["q025"] == pytest.approx(laplace.hi - laplace.lo, rel=0.15)


def test_the_draws_and_their_answers_follow_the_seed(linear):
    problem, result = linear
    a, b = (sampling_distribution(problem, 24, seed=9, result=result, chunk=8) for _ in range(2))
    c = sampling_distribution(problem, 24, seed=10, result=result, chunk=8)
    assert np.array_equal(a.theta, b.theta)
    assert not np.array_equal(a.theta, c.theta)
    # The chunking does not change an answer (each draw's search is its own).
    d = sampling_distribution(problem, 24, seed=9, result=result, chunk=5, workers=1)
    assert np.allclose(a.theta, d.theta, rtol=1e-9, atol=1e-9)


def test_bad_arguments_are_refused(linear):
    problem, result = linear
    with pytest.raises(ValueError, match="--samples = 1"):
        sampling_distribution(problem, 1, result=result)
    with pytest.raises(ValueError, match="chunk = 0"):
        sampling_distribution(problem, 10, result=result, chunk=0)
    with pytest.raises(ValueError, match="did not converge"):
        sampling_distribution(problem, 10, result=_not_converged(result))


def test_no_converged_re_solve_is_not_summarised(linear):
    problem, result = linear
    found = sampling_distribution(problem, 4, seed=1, result=result)
    none = dataclasses.replace(found, converged=np.zeros(4, bool))
    with pytest.raises(ValueError, match="none of the 4 re-solves converged"):
        none.summary()


def _not_converged(result):
    return dataclasses.replace(result, converged=False, message="Levenberg-Marquardt did not converge")


@pytest.fixture(scope="module")
def ricsac_1():
    problem = build_problem(load_case(RICSAC_1))
    result = solve_problem(problem)
    assert result.converged and result.fit_ok, result.message
    return problem, result


def test_a_staged_collision_spreads_as_its_laplace_intervals(ricsac_1):
    problem, result = ricsac_1
    n = 200
    found = sampling_distribution(problem, n, seed=1, result=result)
    assert found.converged.mean() >= 0.95
    cov, _ = laplace_covariance(problem, _jacobian(problem, result))
    names = list(problem.names)
    summaries = found.summary()
    for vid in ("v1", "v2"):
        s = summaries[vid]["impact_speed"]
        sd = math.sqrt(cov[names.index(f"speed.{vid}"), names.index(f"speed.{vid}")])
        # Within 20 % of the Laplace sd: the crush energy grows as the square of the speeds, so the
        # sampling distribution is not quite normal, and 200 draws know an sd to about 5 %.
        assert s["sd"] == pytest.approx(sd, rel=0.2)
        assert abs(s["mean"] - result.vehicles[vid].impact_speed.value) < 0.25 * sd
        assert s["q025"] < result.vehicles[vid].impact_speed.value < s["q975"]
        assert set(summaries[vid]) == {"impact_speed", "delta_v", "pdof", "ees"}
        assert all(np.all(np.isfinite(v)) for v in found.values[vid].values())


def _jacobian(problem, result):
    return np.asarray(
        residual_jacobian(problem.structure, problem.known, problem.evidence, jnp.asarray(result.theta))
    )


def test_sweep_without_factors_re_solves_the_reconstruction(tmp_path):
    picture = tmp_path / "resolved.png"
    out = runner.invoke(
        app, ["sweep", str(RICSAC_1), "--samples", "32", "--seed", "2", "--json", "--plot", str(picture)]
    )
    assert out.exit_code == 0, out.output
    payload = json.loads(out.stdout)
    assert payload["kind"] == "reconstruction" and payload["samples"] == 32 and payload["seed"] == 2
    for vid in ("v1", "v2"):
        for key in ("impact_speed_mps", "delta_v_mps", "pdof_deg", "ees_mps"):
            stats = payload["outputs"][f"{vid}.{key}"]
            assert set(stats) == {"mean", "sd", "q025", "q975"}
            assert stats["q025"] <= stats["mean"] <= stats["q975"]
            assert payload["vehicles"][vid][key]["laplace"]["lo"] is not None
    assert -1.0 < payload["impact_speed_correlation"] < 1.0
    assert payload["converged"] <= 32 and payload["solve"]["converged"]
    assert picture.stat().st_size > 10_000
    table = runner.invoke(app, ["sweep", str(RICSAC_1), "--samples", "8", "--units", "si"])
    assert table.exit_code == 0, table.output
    assert "re-solves converged" in table.stdout and "km/h" in table.stdout


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--samples", "1"], "--samples"),
        (["--vehicle", "v1"], "--factors"),
        (["--plot", "out.unknown"], "--plot"),
    ],
)
def test_bad_sweep_options_exit_2(arguments, message, tmp_path):
    options = [a if a != "out.unknown" else str(tmp_path / a) for a in arguments]
    out = runner.invoke(app, ["sweep", str(RICSAC_1), *options])
    assert out.exit_code == 2, out.output
    assert message in out.output


def test_a_case_that_does_not_fit_is_not_re_solved(tmp_path):
    # The first car's measured separation velocity 30 sd away from anything the impact can give.
    text = RICSAC_1.read_text(encoding="utf-8")
    measured = 'velocity = ["3.76 m/s", "2.41 m/s"]'
    assert measured in text
    path = tmp_path / "misfit.toml"
    path.write_text(text.replace(measured, 'velocity = ["-30 m/s", "-40 m/s"]'), encoding="utf-8")
    out = runner.invoke(app, ["sweep", str(path), "--samples", "8"])
    assert out.exit_code == 1, out.output
    assert "no estimate to re-solve about" in out.output
