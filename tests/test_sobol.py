"""Sobol' indices: the analytic indices of the Ishigami function and of an additive model, and
``invrecon doe --sobol`` on the seed 002 study."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from invrecon.cli import app
from invrecon.uncertainty.sobol import check_base_samples, saltelli_sample, sobol_indices

ROOT = Path(__file__).resolve().parents[1]
ACCORD = ROOT / "cases" / "sae_2020_0639_accord_nominal.toml"
FACTORS = ROOT / "cases" / "sae_2020_0639_doe_factors.toml"
RESPONSES = ("rest_x_m", "rest_y_m", "rotation_deg")
KEYS = {"S1", "S1_conf", "ST", "ST_conf"}


def _ishigami_indices(a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """The analytic S_i and S_Ti of sin x1 + a sin^2 x2 + b x3^4 sin x1, x ~ U(-pi, pi)^3 (Ishigami
    and Homma 1990; Saltelli et al., Global Sensitivity Analysis: The Primer, 2008, sec. 4.7)."""
    v1 = 0.5 * (1.0 + b * np.pi**4 / 5.0) ** 2
    v2 = a**2 / 8.0
    v13 = b**2 * np.pi**8 * (1.0 / 18.0 - 1.0 / 50.0)
    total = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / total, np.array([v1 + v13, v2, v13]) / total


def _ishigami(x, a=7.0, b=0.1):
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def test_analytic_ishigami_indices_are_the_published_ones():
    first, total = _ishigami_indices(7.0, 0.1)
    np.testing.assert_allclose(first, [0.314, 0.442, 0.0], atol=5e-4)
    np.testing.assert_allclose(total, [0.558, 0.442, 0.244], atol=5e-4)


def test_ishigami_indices_are_recovered_within_their_confidence_intervals():
    """N = 4096 (20,480 evaluations): each estimate within its 95 % interval of the analytic index,
    and within 0.01 of it (at this N and seed the estimates err by at most 0.0022; the bootstrap
    half-widths, 0.013 to 0.043, treat the quasi-random rows as independent and are conservative)."""
    first, total = _ishigami_indices(7.0, 0.1)
    found = sobol_indices(_ishigami, [(-np.pi, np.pi)] * 3, 4096, inputs=["x1", "x2", "x3"], outputs=["y"])
    assert found.evaluations == 4096 * 5
    for i, name in enumerate(found.inputs):
        s1, st = found.first_order["y"][name], found.total_order["y"][name]
        assert abs(s1 - first[i]) < min(found.first_order_conf["y"][name], 0.01)
        assert abs(st - total[i]) < min(found.total_order_conf["y"][name], 0.01)
    assert found.ranked("y") == ["x1", "x2", "x3"]


def test_additive_model_has_equal_first_order_and_total_indices():
    """y = sum a_i x_i, x_i ~ U(low_i, high_i): no interactions, so S_i = S_Ti = a_i^2 var_i / sum,
    var_i = (high_i - low_i)^2 / 12. The estimators of a linear model are low-degree polynomials of
    the points, which the scrambled Sobol' sequence integrates almost exactly: at N = 4096 the errors
    are below 1e-4 for seeds 0 to 3 (the bootstrap half-widths are 0.006 to 0.03), so 1e-3 is
    allowed."""
    slopes = np.array([2.0, -1.0, 0.5, 0.0])
    bounds = np.array([[0.0, 1.0], [10.0, 14.0], [-3.0, 3.0], [5.0, 6.0]])
    variances = slopes**2 * (bounds[:, 1] - bounds[:, 0]) ** 2 / 12.0
    expected = variances / variances.sum()
    found = sobol_indices(lambda x: x @ slopes + 3.0, bounds, 4096, seed=3)
    first = np.array([found.first_order["y1"][n] for n in found.inputs])
    total = np.array([found.total_order["y1"][n] for n in found.inputs])
    first_conf = np.array([found.first_order_conf["y1"][n] for n in found.inputs])
    total_conf = np.array([found.total_order_conf["y1"][n] for n in found.inputs])
    np.testing.assert_allclose(total, expected, atol=1e-3)
    np.testing.assert_allclose(first, expected, atol=1e-3)
    np.testing.assert_allclose(first, total, atol=1e-3)
    np.testing.assert_array_less(np.abs(first - expected), first_conf + 1e-12)
    np.testing.assert_array_less(np.abs(total - expected), total_conf + 1e-12)
    assert total[3] == 0.0


def test_samples_are_uniform_in_the_bounds_in_saltelli_order():
    rows = saltelli_sample([(0.0, 1.0), (-2.0, 2.0)], 16, seed=1)
    assert rows.shape == (16 * 4, 2)
    a, ab1, ab2, b = (rows[i::4] for i in range(4))
    np.testing.assert_array_equal(ab1[:, 0], b[:, 0])
    np.testing.assert_array_equal(ab1[:, 1], a[:, 1])
    np.testing.assert_array_equal(ab2[:, 1], b[:, 1])
    np.testing.assert_array_equal(ab2[:, 0], a[:, 0])
    assert rows[:, 0].min() >= 0.0 and rows[:, 0].max() <= 1.0
    assert rows[:, 1].min() >= -2.0 and rows[:, 1].max() <= 2.0


@pytest.mark.parametrize("value", [0, 8, 100, 1000])
def test_a_base_sample_not_a_power_of_two_of_at_least_16_is_refused(value):
    with pytest.raises(ValueError, match=f"base_samples = {value} is not a power of 2 of at least 16"):
        check_base_samples(value)


def test_an_output_that_does_not_vary_is_refused():
    with pytest.raises(ValueError, match=r"output y1 = 2\.0 at every sample"):
        sobol_indices(lambda x: np.full(x.shape[0], 2.0), [(0.0, 1.0), (0.0, 1.0)], 16)


def test_doe_sobol_ranks_tire_road_drag_first():
    """Seed 002: tire-road drag is the dominant factor. N = 32 (384 spin-outs) is the smallest base
    sample at which its total index is first in rest y and rotation for each of 20 seeds of the
    sequence (at N = 16, 19 of 20 in rest y); N = 1024 gives the figures of docs/sensitivity.md."""
    result = CliRunner().invoke(
        app, ["doe", str(ACCORD), "--factors", str(FACTORS), "--no-gradients", "--sobol", "32", "--json"]
    )
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert payload["sobol"] == {"base_samples": 32, "evaluations": 32 * 12, "left_out": ["aero_drag"]}
    sampled = set(payload["design"]["factors"]) - {"aero_drag"}
    for name in RESPONSES:
        sobol = payload["responses"][name]["sobol"]
        assert set(sobol) == KEYS
        assert all(set(sobol[key]) == sampled for key in KEYS)
        assert all(v >= 0.0 for v in sobol["S1_conf"].values())
    for name in ("rest_y_m", "rotation_deg"):
        totals = payload["responses"][name]["sobol"]["ST"]
        assert max(totals, key=totals.get) == "road_drag"


@pytest.mark.parametrize("value", ["100", "8", "0", "-16"])
def test_doe_with_a_bad_sobol_base_sample_exits_2(value):
    result = CliRunner().invoke(app, ["doe", str(ACCORD), "--factors", str(FACTORS), "--sobol", value])
    assert result.exit_code == 2
    assert f"--sobol = {value} is not a power of 2 of at least 16" in result.output
    assert "Traceback" not in result.output
