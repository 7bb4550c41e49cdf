"""Monte Carlo propagation: the analytic answer of a linear model, chunking, and the sweep command."""

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from invrecon.cli import app
from invrecon.uncertainty.monte_carlo import correlation_matrix, propagate, sample_inputs, summarise

ROOT = Path(__file__).resolve().parents[1]
ACCORD = ROOT / "cases" / "sae_2020_0639_accord_nominal.toml"
FACTORS = ROOT / "cases" / "sae_2020_0639_doe_factors.toml"

A = np.array([[1.0, -2.0, 0.5], [0.3, 0.0, 4.0]])
B = np.array([10.0, -3.0])
MEAN = np.array([1.0, 2.0, -0.5])
SD = np.array([0.5, 1.5, 0.2])
R = np.array([[1.0, 0.6, -0.3], [0.6, 1.0, 0.2], [-0.3, 0.2, 1.0]])


def test_linear_model_mean_and_covariance_match_the_analytic_answer():
    """y = A x + b with x ~ N(m, S R S): E y = A m + b and Cov y = A S R S A^T, within the Monte Carlo
    error (4 standard errors of the mean; of a variance, sigma^2 sqrt(2 / n))."""
    n = 200_000
    x = sample_inputs(np.random.default_rng(7), n, MEAN, SD, correlation=R)
    model = jax.jit(jax.vmap(lambda row: jnp.asarray(A) @ row + jnp.asarray(B)))
    y = propagate(model, x, chunk=30_000)
    covariance = A @ (np.outer(SD, SD) * R) @ A.T
    mean = A @ MEAN + B
    assert y.shape == (n, 2)
    np.testing.assert_array_less(np.abs(y.mean(axis=0) - mean), 4.0 * np.sqrt(np.diag(covariance) / n))
    sample = np.cov(y.T)
    scale = np.sqrt(np.outer(np.diag(covariance), np.diag(covariance)))
    np.testing.assert_array_less(np.abs(sample - covariance), 4.0 * scale * np.sqrt(2.0 / n))
    np.testing.assert_allclose(np.cov(x.T), np.outer(SD, SD) * R, atol=4.0 * SD.max() ** 2 * np.sqrt(2 / n))


def test_lognormal_inputs_have_their_median_and_log_spread():
    n = 100_000
    x = sample_inputs(np.random.default_rng(1), n, [2.0, -5.0], [0.3, 0.1], lognormal=[True, True])
    assert np.all(x[:, 0] > 0.0) and np.all(x[:, 1] < 0.0)
    np.testing.assert_allclose(np.median(np.abs(x), axis=0), [2.0, 5.0], rtol=0.01)
    np.testing.assert_allclose(np.log(np.abs(x)).std(axis=0), [0.3, 0.1], rtol=0.02)


def test_chunks_give_the_same_outputs_as_one_batch():
    x = sample_inputs(np.random.default_rng(2), 1001, MEAN, SD)
    model = jax.jit(jax.vmap(lambda row: jnp.asarray(A) @ row))
    done = []
    chunked = propagate(model, x, chunk=128, progress=done.append)
    np.testing.assert_allclose(chunked, propagate(model, x, chunk=2000), rtol=0, atol=1e-12)
    assert done[-1] == 1001 and len(done) == 8


def test_summary_quantiles_of_a_standard_normal():
    values = np.random.default_rng(3).standard_normal(400_000)
    summary = summarise(values)
    assert summary["mean"] == pytest.approx(0.0, abs=0.01)
    assert summary["sd"] == pytest.approx(1.0, abs=0.01)
    assert summary["q025"] == pytest.approx(-1.959964, abs=0.02)
    assert summary["q975"] == pytest.approx(1.959964, abs=0.02)


def test_bad_correlations_are_refused():
    with pytest.raises(ValueError, match="not positive definite"):
        sample_inputs(
            np.random.default_rng(0),
            10,
            [0, 0, 0],
            [1, 1, 1],
            correlation=[[1, 0.9, -0.9], [0.9, 1, 0.9], [-0.9, 0.9, 1]],
        )
    with pytest.raises(ValueError, match="every entry within"):
        sample_inputs(np.random.default_rng(0), 10, [0, 0], [1, 1], correlation=[[1, 1.01], [1.01, 1]])
    with pytest.raises(ValueError, match="outside"):
        correlation_matrix(["a", "b"], {"a:b": 1.5})
    with pytest.raises(ValueError, match="two different factors"):
        correlation_matrix(["a", "b"], {"a:c": 0.5})


def test_a_correlation_from_a_covariance_is_accepted_with_its_rounding():
    # As cov / (sd sd^T) of the 1986 Taurus free-intercept fit (notebooks/crush_coefficients.py)
    # comes out under numpy 2.4: a diagonal entry one rounding step above 1.
    correlation = np.array([[np.nextafter(1.0, 2.0), -0.8438406], [-0.8438406, 1.0]])
    sd = np.array([1.0494, 2.3936])
    x = sample_inputs(np.random.default_rng(1), 20_000, [4.3, 23.0], sd, correlation=correlation)
    assert np.corrcoef(x.T)[0, 1] == pytest.approx(correlation[0, 1], abs=0.02)


def test_sweep_json_has_the_keys_of_the_issue(tmp_path):
    picture = tmp_path / "sweep.png"
    result = CliRunner().invoke(
        app,
        [
            "sweep",
            str(ACCORD),
            "--factors",
            str(FACTORS),
            "--samples",
            "64",
            "--seed",
            "4",
            "--json",
            "--plot",
            str(picture),
        ],
    )
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert payload["samples"] == 64
    assert set(payload["outputs"]) == {"rest_x_m", "rest_y_m", "rotation_deg"}
    for stats in payload["outputs"].values():
        assert set(stats) >= {"mean", "sd", "q025", "q975"}
        assert stats["q025"] < stats["mean"] < stats["q975"]
        assert stats["sd"] > 0.0
    assert "aero_drag" not in payload["inputs"]
    assert payload["stopped_fraction"] == 1.0
    # about the case's own rest (10.62 m, -40.38 m, -905.1 deg)
    assert (
        abs(payload["outputs"]["rotation_deg"]["mean"] + 905.0) < 3 * payload["outputs"]["rotation_deg"]["sd"]
    )
    assert picture.stat().st_size > 0
