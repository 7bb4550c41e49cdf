"""SPIN2 (seed 001, steps 1.0 to 14.0) against the printed equations worked in the seed's units."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invrecon.models.spin import spin2_separation
from invrecon.units import DEGREE, INCH

G_IN = 386.4  # in/s^2, the seed's g


def spin2_as_printed(xs, ys, psi_s, xr, yr, psi_r, wheelbase_in, k2_in2, mu, theta):
    """Steps 1.0-14.0 exactly as printed: feet and degrees in, inches/s and deg/s out, 57.3."""
    s = 12.0 * math.hypot(xr - xs, yr - ys)
    dpsi = (psi_r - psi_s) / 57.3
    gamma = math.degrees(math.atan2(yr - ys, xr - xs))
    if abs(dpsi) > 0.02 and theta < 1.0:
        psi_dot = (
            57.3
            * math.sqrt(mu * G_IN * dpsi**2 / (k2_in2 * (1 - theta) / wheelbase_in * abs(dpsi) + s / 1.70))
            * math.copysign(1.0, dpsi)
        )
        s_dot = 1.70 * (
            57.3 * mu * G_IN * dpsi / psi_dot - k2_in2 * (1 - theta) * abs(psi_dot) / (57.3 * wheelbase_in)
        )
    else:
        pr = abs(dpsi) * wheelbase_in / (2 * s)
        phi_psi = 0.78 * pr - 0.16 * pr**2 if pr < 1.5 else 0.80
        phi_v = 1.0 - 0.10 * pr - 0.28 * pr**2 if pr < 1.5 else 0.20
        psi_dot = (
            57.3
            * math.sqrt(phi_psi * wheelbase_in * mu * G_IN / k2_in2 * abs(dpsi))
            * math.copysign(1.0, dpsi)
        )
        s_dot = math.sqrt(2 * phi_v * theta * mu * G_IN * s)
    u = s_dot * math.cos(math.radians(gamma - psi_s))
    v = s_dot * math.sin(math.radians(gamma - psi_s))
    return u, v, psi_dot


FT = 0.3048
# separation (ft, ft, deg), rest (ft, ft, deg), wheelbase in, k^2 in^2, mu, theta
CASES = [
    pytest.param((0.0, 0.0, -90.0), (31.6, -131.4, -1004.1), 107.0, 2909.0, 0.70, 0.33, id="accord-general"),
    pytest.param((5.0, 2.0, 30.0), (60.0, 40.0, 150.0), 110.0, 2700.0, 0.75, 0.0, id="free-rolling"),
    pytest.param((0.0, 0.0, 0.0), (80.0, 6.0, 0.5), 100.0, 2500.0, 0.70, 0.2, id="small-rotation"),
    pytest.param((0.0, 0.0, 10.0), (40.0, -12.0, -80.0), 105.0, 2600.0, 0.70, 1.0, id="locked-short-path"),
    pytest.param((0.0, 0.0, 10.0), (6.0, -2.0, 300.0), 105.0, 2600.0, 0.70, 1.0, id="locked-long-rotation"),
]


@pytest.mark.parametrize(("separation", "rest", "wheelbase", "k2", "mu", "theta"), CASES)
def test_spin2_matches_the_printed_steps(separation, rest, wheelbase, k2, mu, theta):
    expected = spin2_as_printed(*separation, *rest, wheelbase, k2, mu, theta)
    got = spin2_separation(
        separation[0] * FT,
        separation[1] * FT,
        separation[2] * DEGREE,
        rest[0] * FT,
        rest[1] * FT,
        rest[2] * DEGREE,
        wheelbase * INCH,
        k2 * INCH**2,
        mu,
        theta,
        gravity=G_IN * INCH,
    )
    # The seed's 57.3 deg/rad against pi/180: 0.007% apart; 1e-3 covers it.
    np.testing.assert_allclose(float(got.forward_velocity) / INCH, expected[0], rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(float(got.lateral_velocity) / INCH, expected[1], rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(float(got.yaw_rate) / DEGREE, expected[2], rtol=1e-3)


def test_branch_selection_follows_step_4():
    common = dict(wheelbase=2.7, radius_of_gyration_squared=1.9, friction=0.7)
    general = spin2_separation(0, 0, 0, 10, 0, 0.5, deceleration_fraction=0.3, **common)
    small = spin2_separation(0, 0, 0, 10, 0, 0.01, deceleration_fraction=0.3, **common)
    locked = spin2_separation(0, 0, 0, 10, 0, 0.5, deceleration_fraction=1.0, **common)
    assert not bool(general.path_ratio_branch)
    assert bool(small.path_ratio_branch)
    assert bool(locked.path_ratio_branch)


def test_no_rotation_reduces_to_a_skid():
    # PR = 0: phi_v = 1, S_dot = sqrt(2 theta mu g S), the constant-deceleration stop.
    out = spin2_separation(0, 0, 0, 30.0, 0, 0.0, 2.7, 1.9, 0.7, 1.0, gravity=9.80665)
    assert float(out.speed) == pytest.approx(math.sqrt(2 * 0.7 * 9.80665 * 30.0), rel=1e-12)
    assert float(out.yaw_rate) == 0.0


def test_counterclockwise_spin_mirrors_clockwise():
    args = (2.7, 1.9, 0.7, 0.25)
    cw = spin2_separation(0, 0, 0, 20.0, 5.0, 3.0, *args)
    ccw = spin2_separation(0, 0, 0, 20.0, -5.0, -3.0, *args)
    assert float(ccw.yaw_rate) == pytest.approx(-float(cw.yaw_rate))
    assert float(ccw.lateral_velocity) == pytest.approx(-float(cw.lateral_velocity))
    assert float(ccw.forward_velocity) == pytest.approx(float(cw.forward_velocity))


def _speed(rest_x, rest_heading, mu, theta):
    return spin2_separation(0.0, 0.0, 0.0, rest_x, 3.0, rest_heading, 2.7, 1.9, mu, theta).speed


def test_jit_vmap_and_gradients():
    args = (25.0, 4.0, 0.7, 0.3)
    eager = _speed(*args)
    assert float(jax.jit(_speed)(*args)) == pytest.approx(float(eager), rel=1e-14)
    xs = jnp.array([10.0, 25.0, 40.0])
    batched = jax.vmap(_speed, in_axes=(0, None, None, None))(xs, 4.0, 0.7, 0.3)
    loop = [float(_speed(x, 4.0, 0.7, 0.3)) for x in xs]
    np.testing.assert_allclose(np.asarray(batched), loop, rtol=1e-14)
    grads = jax.grad(_speed, argnums=(0, 1, 2, 3))(*args)
    h = 1e-6
    for i, g in enumerate(grads):
        up = list(args)
        down = list(args)
        up[i] += h
        down[i] -= h
        fd = (float(_speed(*up)) - float(_speed(*down))) / (2 * h)
        assert float(g) == pytest.approx(fd, rel=1e-6, abs=1e-9)
