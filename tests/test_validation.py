"""The plain-Python rules checked at the edges (invrecon.validation), which import no JAX."""

import math
import subprocess
import sys

import pytest

from invrecon import validation
from invrecon.units import DEGREE


@pytest.mark.parametrize(
    ("depths", "pattern"),
    [
        ([0.1] * 7, r"^7 values given; CRASH3 profiles have 2, 4 or 6 equally spaced depths$"),
        ([0.1] * 3, r"^3 values given"),
        ([0.1, -0.02], r"^depths\[1\] = -0\.02 m is negative; residual crush is measured inward"),
        ([0.1, math.nan], r"^depths\[1\] = nan is not a finite number$"),
        ([0.1, math.inf], r"^depths\[1\] = inf is not a finite number$"),
    ],
)
def test_crush_depths_errors(depths, pattern):
    with pytest.raises(ValueError, match=pattern):
        validation.validate_crush_depths(depths)


def test_crush_depths_accept_every_profile_length():
    for n in (2, 4, 6):
        validation.validate_crush_depths([0.0] + [0.2] * (n - 1))


@pytest.mark.parametrize("width", [0.0, -1.0, math.nan, math.inf])
def test_damage_width_must_be_positive_and_finite(width):
    with pytest.raises(ValueError, match="the damage width L must be positive and finite"):
        validation.validate_damage_width(width)


def test_correction_angle_limits():
    assert validation.correction_angle_limit("crash3") == pytest.approx(45 * DEGREE)
    assert validation.correction_angle_limit("revised") == pytest.approx(60 * DEGREE)
    with pytest.raises(ValueError, match="not one of crash3, revised"):
        validation.correction_angle_limit("other")


def test_any_pdof_that_pushes_on_the_face_is_accepted():
    for angle in (0.0, 44.9, 50.0, -60.0, 90.0, -90.0):
        validation.validate_pdof_on_face(angle * DEGREE, "front")
    with pytest.raises(
        ValueError,
        match=r"^the principal force comes from 100\.0 deg off the outward normal of the damaged right side; "
        r"a force from more than 90 deg off it would pull the right side outward, not crush it",
    ):
        validation.validate_pdof_on_face(100 * DEGREE, "right")
    with pytest.raises(ValueError, match="nan is not a finite angle"):
        validation.validate_pdof_on_face(math.nan, "rear")


def test_not_measured_depths():
    marker = validation.NOT_MEASURED
    assert validation.measured_depths([0.1, 0.2, *[marker] * 4]) == [0.1, 0.2]
    assert validation.measured_depths([0.1, 0.2, 0.0, 0.1, marker, marker]) == [0.1, 0.2, 0.0, 0.1]
    assert validation.measured_depths([0.1, 0.0, 0.0, 0.0]) == [0.1, 0.0, 0.0, 0.0]  # zeros stay
    with pytest.raises(ValueError, match=r"^depths\[2\] is 'not measured' but depths\[3\] is measured"):
        validation.measured_depths([0.1, 0.2, marker, 0.3, marker, marker])
    with pytest.raises(
        ValueError, match=r"^1 depth measured and 5 'not measured'; CRASH3 profiles have 2, 4"
    ):
        validation.measured_depths([0.1, *[marker] * 5])


def test_correction_angle_wraps_around_the_face_normal():
    assert validation.correction_angle(350 * DEGREE, "front") == pytest.approx(-10 * DEGREE)
    assert validation.correction_angle(100 * DEGREE, "right") == pytest.approx(10 * DEGREE)
    assert validation.correction_angle(-80 * DEGREE, "left") == pytest.approx(10 * DEGREE)
    assert validation.correction_angle(170 * DEGREE, "rear") == pytest.approx(-10 * DEGREE)


def test_restitution_range():
    for e in (0.0, 0.5, 1.0):
        validation.validate_restitution(e)
    for e in (-0.1, 1.2, math.nan):
        with pytest.raises(ValueError, match=r"^is outside \[0, 1\]"):
            validation.validate_restitution(e)


def test_impact_centre_outside_the_outline():
    # A 4.8 m car with its CG 2.0 m behind the front: a point 1.5 m ahead of the nose is 1.5 m out.
    assert validation.outline_excess((3.5, 0.0), 4.8, 1.8, 2.0) == pytest.approx(1.5)
    assert validation.outline_excess((1.0, 0.5), 4.8, 1.8, 2.0) == 0.0
    assert validation.outline_excess((2.3, 1.3), 4.8, 1.8, 2.0) == pytest.approx(math.hypot(0.3, 0.4))
    validation.validate_impact_centre((2.9, 0.0), 4.8, 1.8, 2.0)
    with pytest.raises(ValueError, match=r"lies 1\.50 m outside the vehicle's outline"):
        validation.validate_impact_centre((3.5, 0.0), 4.8, 1.8, 2.0)


def test_schema_and_validation_import_no_jax():
    code = (
        "import sys, invrecon, invrecon.validation, invrecon.case, invrecon.data.priors, invrecon.cli; "
        "print(sorted(m for m in sys.modules if m == 'jax' or m == 'casadi'))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
