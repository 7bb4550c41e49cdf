"""Stiffness priors read from priors/ (invrecon.priors)."""

import csv
import math
from pathlib import Path

import jax
import numpy as np
import pytest

from invrecon.data import priors
from invrecon.models import crush
from invrecon.units import FOOT, INCH, MPH, POUND_FORCE, STANDARD_GRAVITY

LB_PER_IN, LB_PER_IN2 = POUND_FORCE / INCH, POUND_FORCE / INCH**2
ROOT = Path(__file__).resolve().parents[1]


def _rows(name):
    lines = (ROOT / "priors" / name).read_text().splitlines()
    return list(csv.DictReader(line for line in lines if not line.startswith("#")))


def test_campbell_rows_follow_from_b0_b1():
    """Each seed 001 Table 1 row: eqs. 12-14 from its b0, b1, weight and width, to 0.5%."""
    rows = [r for r in _rows("crush_stiffness.csv") if r["class"].startswith("campbell:")]
    assert len(rows) == 5
    for row in rows:
        prior = priors.crush_stiffness_prior(row["class"], "front")
        mass = float(row["test_weight_lb"]) * POUND_FORCE / STANDARD_GRAVITY
        A, B, G = crush.coefficients_from_campbell(
            float(row["b0_mph"]) * MPH,
            float(row["b1_mph_per_in"]) * MPH / INCH,
            mass,
            float(row["width_in"]) * INCH,
        )
        assert pytest.approx(float(A), rel=0.005) == prior.A
        assert pytest.approx(float(B), rel=0.005) == prior.B
        assert pytest.approx(float(G), rel=0.005) == prior.G


def test_crash3_categories():
    four = priors.crush_stiffness_prior(4, "front")
    assert pytest.approx(356) == four.A / LB_PER_IN and pytest.approx(34) == four.B / LB_PER_IN2
    assert pytest.approx(143) == priors.crush_stiffness_prior("crash3:4", "right").A / LB_PER_IN
    assert priors.crush_stiffness_prior("CRASH3:6", "rear") == priors.crush_stiffness_prior(
        "crash3:6", "rear"
    )
    # G = A^2/2B within 2% in every row, the fix of 2 rear included. Category 4 rear is the worst
    # (4986 printed, 4902 from A, B): its B = 13 lb/in^2 has two digits, +-4% by rounding alone.
    for cls in priors.crush_stiffness_classes():
        for face in priors.FACES:
            try:
                p = priors.crush_stiffness_prior(cls, face)
            except ValueError:
                continue
            assert pytest.approx(p.A**2 / (2 * p.B), rel=0.02) == p.G, (cls, face)


def test_missing_faces_and_unknown_classes():
    with pytest.raises(ValueError, match=r"'crash3:8' has no side coefficients.*wheelbase"):
        priors.crush_stiffness_prior(8, "left")
    with pytest.raises(ValueError, match=r"'crash3:12' is unknown; known classes: campbell"):
        priors.crush_stiffness_prior(12, "front")
    with pytest.raises(ValueError, match="face 'top'"):
        priors.crush_stiffness_prior(1, "top")


def test_sampling_spread():
    prior = priors.crush_stiffness_prior(3, "front")
    A, B, _ = prior.sample(jax.random.PRNGKey(0), 20_000)
    log_k = np.log(np.asarray(A) / prior.A)
    assert np.std(log_k) == pytest.approx(prior.scale.sigma_log, rel=0.03)
    assert abs(np.mean(log_k)) < 4 * prior.scale.sigma_log / math.sqrt(20_000)
    # One scale: B and G move with A, so G = A^2/2B is kept in every draw up to the table's rounding.
    np.testing.assert_allclose(np.asarray(B) / prior.B, np.asarray(A) / prior.A, rtol=1e-12)
    # The spread is the seed 001 "25% at 95%" delta-V limit: EES scales by sqrt(k).
    lo, hi = priors.LogNormal(1.0, prior.scale.sigma_log).interval(0.95)
    assert math.sqrt(hi) == pytest.approx(1.25, rel=1e-3)
    assert math.sqrt(lo) == pytest.approx(1 / 1.25, rel=1e-3)


def test_lognormal_logpdf_normalised():
    d = priors.LogNormal(2.0, 0.3)
    x = np.linspace(1e-3, 10, 200_001)
    assert np.trapezoid(np.exp(np.asarray(d.logpdf(x))), x) == pytest.approx(1.0, rel=1e-6)


def test_pole_stiffness_seed_000():
    pole = priors.pole_stiffness_prior("frontal_rigid_pole")
    assert pole.stiffness.median * FOOT / POUND_FORCE == pytest.approx(18_000)
    side = priors.pole_stiffness_prior("side_rigid_pole")
    assert side.stiffness.median * FOOT / POUND_FORCE == pytest.approx(13_500)
    wall = priors.pole_stiffness_prior("frontal_rigid_wall").stiffness
    lo, hi = wall.interval(0.95)
    assert lo * FOOT / POUND_FORCE == pytest.approx(45_000, rel=0.01)
    assert hi * FOOT / POUND_FORCE == pytest.approx(90_000, rel=0.01)
    with pytest.raises(ValueError, match="'tree' is unknown"):
        priors.pole_stiffness_prior("tree")
