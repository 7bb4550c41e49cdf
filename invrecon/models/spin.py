"""SPIN2: separation velocities from the separation and rest positions (Marquard; CRASH3).

Seed 001, "SPIN2: Combined Rotation and Translation Subsequent to Collision", steps 1.0 to 14.0, with
the simplification of its equations (7) to (9). All quantities SI here; the seed's inches, feet and
degrees (and its 57.3 deg/rad) are only units.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
from jax import Array

from invrecon.models.geometry import safe_sqrt
from invrecon.units import STANDARD_GRAVITY

SMALL_ROTATION = 0.02
"""[rad] At or below this rotation (or with theta = 1) SPIN2 uses Marquard's path-ratio branch."""

PATH_RATIO_LIMIT = 1.50
"""Path ratio beyond which Marquard's deceleration factors are constant (steps 6.0 and 7.0)."""


class Spin2Separation(NamedTuple):
    """SPIN2's separation velocities.

    Attributes
    ----------
    forward_velocity : [m/s] u_S, along the vehicle's x axis at separation.
    lateral_velocity : [m/s] v_S, to its right.
    yaw_rate : [rad/s] psi_dot_S, clockwise positive.
    speed : [m/s] S_dot, the CG speed.
    path_ratio_branch : True where steps 5.0 to 9.0 (path ratio) were used, False for 10.0 to 11.0.
    """

    forward_velocity: Array
    lateral_velocity: Array
    yaw_rate: Array
    speed: Array
    path_ratio_branch: Array


def spin2_separation(
    separation_x: Array | float,
    separation_y: Array | float,
    separation_heading: Array | float,
    rest_x: Array | float,
    rest_y: Array | float,
    rest_heading: Array | float,
    wheelbase: Array | float,
    radius_of_gyration_squared: Array | float,
    friction: Array | float,
    deceleration_fraction: Array | float,
    gravity: float = STANDARD_GRAVITY,
) -> Spin2Separation:
    """Separation velocities from the spin-out path, SPIN2 steps 1.0 to 14.0 (seed 001).

    Assumptions: one friction surface, constant wheel resistances (theta), no steer; a first
    approximation (seed 001: better than V^2 = 2as, errors of tens of percent remain).

    Parameters
    ----------
    separation_x, separation_y : [m] CG at separation (inertial, SAE axes).
    separation_heading : [rad] heading at separation (clockwise positive).
    rest_x, rest_y : [m] CG at rest.
    rest_heading : [rad] heading at rest, continuous (whole turns counted).
    wheelbase : [m] a + b.
    radius_of_gyration_squared : [m^2] k^2 = I_z / m.
    friction : [-] nominal tire-ground friction mu.
    deceleration_fraction : [-] theta, the decimal portion of full deceleration, 0 to 1.
    gravity : [m/s^2]

    Returns
    -------
    :class:`Spin2Separation`.

    Notes
    -----
    1.0 S = |rest - separation|; 2.0 d_psi = psi_R - psi_S; 3.0 gamma_S = atan2(dY, dX) (the seed's
    arctan, taken in its quadrant). 4.0 If |d_psi| > 0.02 and theta < 1 go to 10.0. 5.0 path ratio
    PR = |d_psi| (a+b) / (2S); 6.0 phi_psi = 0.78 PR - 0.16 PR^2 (PR < 1.5), else 0.80;
    7.0 phi_v = 1 - 0.10 PR - 0.28 PR^2 (PR < 1.5), else 0.20;
    8.0 psi_dot_S = sqrt(phi_psi (a+b) mu g |d_psi| / k^2) sgn(d_psi); 9.0 S_dot = sqrt(2 phi_v theta mu g S).
    10.0-11.0 as (7)-(9): Q = sqrt(mu g / (k^2 (1-theta) |d_psi| / (a+b) + S / 1.7)),
    psi_dot_S = d_psi Q, S_dot = S Q. 12.0 u_S = S_dot cos(gamma_S - psi_S);
    13.0 v_S = S_dot sin(gamma_S - psi_S).

    Examples
    --------
    >>> import math
    >>> r = spin2_separation(0.0, 0.0, 0.0, 10.0, 0.0, math.radians(90.0), 2.7, 1.9, 0.7, 0.2)
    >>> round(float(r.speed), 2), round(math.degrees(float(r.yaw_rate)), 1)
    (10.07, 90.6)
    """
    dx = jnp.asarray(rest_x) - separation_x
    dy = jnp.asarray(rest_y) - separation_y
    distance = jnp.sqrt(dx * dx + dy * dy)
    rotation = jnp.asarray(rest_heading) - separation_heading
    course = jnp.arctan2(dy, jnp.where(distance > 0.0, dx, 1.0))
    theta = jnp.asarray(deceleration_fraction)
    mu_g = friction * gravity
    k2 = radius_of_gyration_squared

    path_ratio_branch = (jnp.abs(rotation) <= SMALL_ROTATION) | (theta >= 1.0)

    safe_distance = jnp.where(distance > 0.0, distance, 1.0)
    path_ratio = jnp.abs(rotation) * wheelbase / (2.0 * safe_distance)
    short = path_ratio < PATH_RATIO_LIMIT
    phi_psi = jnp.where(short, 0.78 * path_ratio - 0.16 * path_ratio**2, 0.80)
    phi_v = jnp.where(short, 1.0 - 0.10 * path_ratio - 0.28 * path_ratio**2, 0.20)
    yaw_marquard = safe_sqrt(phi_psi * wheelbase * mu_g / k2 * jnp.abs(rotation)) * jnp.sign(rotation)
    speed_marquard = safe_sqrt(2.0 * phi_v * theta * mu_g * distance)

    resistance = k2 * (1.0 - theta) * jnp.abs(rotation) / wheelbase + distance / 1.7
    q = safe_sqrt(mu_g / jnp.where(resistance > 0.0, resistance, 1.0))
    yaw_general = rotation * q
    speed_general = distance * q

    yaw_rate = jnp.where(path_ratio_branch, yaw_marquard, yaw_general)
    speed = jnp.where(path_ratio_branch, speed_marquard, speed_general)
    return Spin2Separation(
        forward_velocity=speed * jnp.cos(course - separation_heading),
        lateral_velocity=speed * jnp.sin(course - separation_heading),
        yaw_rate=yaw_rate,
        speed=speed,
        path_ratio_branch=path_ratio_branch,
    )
