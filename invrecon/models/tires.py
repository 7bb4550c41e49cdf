"""Tire force models: the Fiala side-force curve, combined with braking, drag and locked wheels.

All functions act elementwise on arrays (one entry per wheel) and are smooth enough for gradients:
the Fiala curve has a continuous slope at saturation, and the signs of low velocities are smoothed
over a small speed (``SIGN_SPEED``) so that a wheel passing through zero speed does not jolt.
:func:`normal_loads` keeps the normal loads under load transfer non-negative: a wheel that lifts
off carries no load, and so no force.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
from jax import Array

ROLLING_SPEED_FLOOR = 0.5
"""Speed [m/s] added in quadrature to a wheel's rolling speed in its slip angle, tan(a) = v / |u|.

Below about this speed the side force of a rolling wheel grows linearly with its lateral velocity
instead of jumping to saturation, which keeps the equations non-stiff near rest (a vehicle at the
EDSMAC4 stop speed of 0.11 m/s is still saturated, so the rest state is not moved by it)."""

SIGN_SPEED = 0.05
"""Speed [m/s] over which the direction of a drag or sliding force is smoothed near zero velocity."""

LIFT_BAND = 0.01
"""Fraction [-] of a wheel's static load over which its load blends into zero as the wheel lifts off."""


def smooth_sign(value: Array, scale: float) -> Array:
    """x / sqrt(x^2 + scale^2): the sign of ``value``, smoothed over ``scale`` (same unit)."""
    return value / jnp.sqrt(value * value + scale * scale)


def fiala_force(stiffness_slip: Array, peak_force: Array) -> Array:
    """Fiala's saturating tire force for a stiffness-weighted slip.

    Parameters
    ----------
    stiffness_slip : [N] slip times its stiffness, kappa = C * tan(alpha) (or C_s * sigma_x).
    peak_force : [N] the friction limit mu * F_z, >= 0 (zero for a wheel off the ground).

    Returns
    -------
    [N] F = kappa - kappa |kappa| / (3 F_p) + kappa^3 / (27 F_p^2) for |kappa| <= 3 F_p, and
    F_p sign(kappa) beyond; the slope falls from 1 to 0 at saturation, so F is C^1. Zero where
    F_p = 0, with finite gradients.

    Notes
    -----
    Fiala (1954), the side-force function used by EDSMAC4 (SAE 2020-01-0639, "HVE EDSMAC4"); the
    friction circle bounds the resultant by mu F_z (seed 001, "USMAC trajectory simulation").
    The curve is evaluated as kappa (1 - t + t^2 / 3) with t = |kappa| / (3 F_p) < 1 only where it
    is not saturated; elsewhere (F_p = 0 included) its inputs are replaced by harmless ones, so that
    neither branch divides by zero, in the value or in its gradient.
    """
    limit = 3.0 * peak_force
    saturated = jnp.abs(stiffness_slip) >= limit
    kappa = jnp.where(saturated, 0.0, stiffness_slip)
    ratio = jnp.abs(kappa) / jnp.where(saturated, 1.0, limit)
    curve = kappa * (1.0 - ratio + ratio * ratio / 3.0)
    return jnp.where(saturated, jnp.sign(stiffness_slip) * peak_force, curve)


def _floor_at_zero(load: Array, band: Array) -> Array:
    """max(load, 0) [N], rounded over +-``band`` [N] by a parabola: C^1, never below max(load, 0)."""
    rounded = (load + band) ** 2 / (4.0 * band)
    return jnp.where(load >= band, load, jnp.where(load <= -band, 0.0, rounded))


def _total(loads: Array) -> Array:
    """The sum [N] of the four wheels' loads, written out (XLA fuses it, where a reduction ends a fusion)."""
    return loads[0] + loads[1] + loads[2] + loads[3]


def _axle_totals(loads: Array) -> Array:
    """The load [N] of each wheel's axle, per wheel (wheels LF, RF, LR, RR)."""
    front = loads[0] + loads[1]
    rear = loads[2] + loads[3]
    return jnp.stack([front, front, rear, rear])


def normal_loads(static: Array, pitch: Array, roll: Array) -> Array:
    """Normal loads of the four wheels under quasi-static load transfer, none below zero.

    Parameters
    ----------
    static : [N] static loads of the wheels LF, RF, LR, RR, positive.
    pitch : [N] longitudinal load transfer to each wheel: equal on the two wheels of an axle, the
        front's opposite to the rear's.
    roll : [N] lateral load transfer to each wheel: opposite on the two wheels of an axle.

    Returns
    -------
    [N] the loads static + pitch + roll, exactly, while every wheel keeps more than ``LIFT_BAND``
    of its static load. A wheel that the transfer would take below zero is off the ground: its load
    blends into zero over that band (so its tire force, at most mu F_z, goes smoothly to zero), and
    the load it cannot give up stays with the other wheel of its axle (under roll) or with the other
    axle (under pitch).

    Notes
    -----
    The loads always add up to the weight, so the tire forces stay within mu m g and the
    quasi-static fixed point (acceleration, load transfer, tire forces, acceleration) stays bounded
    however high the friction or the CG. A hard clamp at zero instead adds the missing load to the
    vehicle's weight: the outer wheel of a lifted axle gains load with the lateral acceleration,
    which raises the acceleration further, and the passes diverge where mu h / T exceeds about 1
    (a sideways slide at mu = 2 with a 1 m CG on a 1.48 m track reaches 67 g within ten passes).
    Where both inner wheels are off the ground the vehicle would tip; the planar model has no roll
    degree of freedom, so it keeps sliding on its outer wheels. The roll moment a lifted axle cannot
    take is not passed to the other axle.
    """
    band = LIFT_BAND * static
    pitched = static + pitch
    kept = _floor_at_zero(pitched, band)
    pitched = kept * (_total(pitched) / _total(kept))
    loads = pitched + roll
    kept = _floor_at_zero(loads, band)
    return kept * (_axle_totals(loads) / _axle_totals(kept))


class SlipState(NamedTuple):
    """The parts of the tire forces that do not depend on the normal load (per wheel).

    ``kappa_x``, ``kappa_y`` [N] are the stiffness-weighted slips, ``kappa`` their magnitude,
    ``direction`` the smoothed sign of the rolling velocity, ``drag`` and ``friction`` as given,
    ``peak_share`` sqrt(mu^2 - (drag sign u)^2), ``sliding_x``, ``sliding_y`` the unit vector
    against the sliding velocity, ``locked`` the blend to the sliding law.
    """

    kappa_x: Array
    kappa_y: Array
    kappa: Array
    direction: Array
    drag: Array
    friction: Array
    peak_share: Array
    sliding_x: Array
    sliding_y: Array
    locked: Array


def slip_state(
    forward_velocity: Array,
    lateral_velocity: Array,
    friction: Array,
    cornering_stiffness: Array,
    longitudinal_stiffness: Array,
    drag: Array,
    slip: Array,
    locked: Array,
) -> SlipState:
    """The load-independent part of :func:`wheel_forces` (same arguments, less the normal force)."""
    direction = smooth_sign(forward_velocity, SIGN_SPEED)
    drag_share = drag * direction
    peak_share = jnp.sqrt(jnp.maximum(friction * friction - drag_share * drag_share, 1e-12))
    rolling_speed = jnp.sqrt(forward_velocity**2 + ROLLING_SPEED_FLOOR**2)
    kappa_x = longitudinal_stiffness * slip / (1.0 - slip)
    kappa_y = cornering_stiffness * lateral_velocity / (rolling_speed * (1.0 - slip))
    kappa = jnp.sqrt(kappa_x**2 + kappa_y**2 + 1e-18)
    speed = jnp.sqrt(forward_velocity**2 + lateral_velocity**2 + SIGN_SPEED**2)
    return SlipState(
        kappa_x=kappa_x,
        kappa_y=kappa_y,
        kappa=kappa,
        direction=direction,
        drag=drag,
        friction=friction,
        peak_share=peak_share,
        sliding_x=-forward_velocity / speed,
        sliding_y=-lateral_velocity / speed,
        locked=locked,
    )


def forces_at_load(state: SlipState, normal_force: Array) -> tuple[Array, Array]:
    """Wheel-frame forces (F_x, F_y) [N] for a :class:`SlipState` under ``normal_force`` [N]."""
    brush = fiala_force(state.kappa, state.peak_share * normal_force) / state.kappa
    rolling_x = -(state.drag * normal_force + brush * state.kappa_x) * state.direction
    rolling_y = -brush * state.kappa_y
    peak = state.friction * normal_force
    force_x = state.locked * peak * state.sliding_x + (1.0 - state.locked) * rolling_x
    force_y = state.locked * peak * state.sliding_y + (1.0 - state.locked) * rolling_y
    return force_x, force_y


def wheel_forces(
    forward_velocity: Array,
    lateral_velocity: Array,
    normal_force: Array,
    friction: Array,
    cornering_stiffness: Array,
    longitudinal_stiffness: Array,
    drag: Array,
    slip: Array,
    locked: Array,
) -> tuple[Array, Array]:
    """Longitudinal and lateral force of each wheel in its own frame.

    Parameters
    ----------
    forward_velocity, lateral_velocity : [m/s] velocity of the wheel centre along and across the
        wheel plane.
    normal_force : [N] vertical load, >= 0 (a wheel with none carries no force).
    friction : [-] tire-road friction at the wheel.
    cornering_stiffness : [N/rad] side force per radian of slip angle.
    longitudinal_stiffness : [N] brake force per unit of brake slip.
    drag : [-] rolling, driveline or brake drag as a fraction of the normal force.
    slip : [-] longitudinal brake slip s in [0, 1).
    locked : [-] 1 for a locked wheel, 0 for a rolling one.

    Returns
    -------
    (F_x, F_y) [N] in the wheel frame (x along the wheel plane, y to the right).

    Notes
    -----
    A rolling wheel has a drag force F_d = -drag F_z sign(u) and a brush (Fiala) force on the
    combined theoretical slip sigma_x = s / (1 - s), sigma_y = tan(alpha) / (1 - s), with
    kappa = sqrt((C_s sigma_x)^2 + (C_a sigma_y)^2), its magnitude ``fiala_force(kappa, F_p)`` with
    F_p = sqrt((mu F_z)^2 - F_d^2) (the friction circle, less the drag), directed against the
    stiffness-weighted slip. A locked wheel slides: F = -mu F_z (u, v) / |(u, v)| (seed 001; SAE
    2020-01-0639, left rear wheel locked). tan(alpha) = v / sqrt(u^2 + u_0^2) with
    u_0 = ``ROLLING_SPEED_FLOOR``.
    """
    state = slip_state(
        forward_velocity,
        lateral_velocity,
        friction,
        cornering_stiffness,
        longitudinal_stiffness,
        drag,
        slip,
        locked,
    )
    return forces_at_load(state, normal_force)
