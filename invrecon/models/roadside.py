"""Roadside hardware: impact attenuators, sand barrels, breakaway supports, longitudinal barriers, posts.

Every function here is a pure JAX function of arrays (float64, SI units), safe under ``jit``, ``grad``
and ``vmap``; the ``validate_*`` helpers at the end are plain Python and raise ``ValueError`` before any
JAX code runs. The occupant risk of a stopping vehicle is judged as in seed 000, section 8: the
NCHRP 230 flail space (2 ft) occupant impact velocity and the highest 10 ms ridedown acceleration
after it (:mod:`invrecon.models.occupant`), against the design values of vehicle deceleration
devices (:data:`~invrecon.models.occupant.NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES`, 30 ft/s and
15 g) unless other values are given.

Conventions
-----------
Speeds, forces and accelerations of a head-on stop are magnitudes along the direction of travel.
For a longitudinal barrier, "lateral" is perpendicular to the barrier face and "longitudinal" along
it; the impact angle is between the vehicle's path and the face.

References
----------
seed 000: FHWA, "Application of Mechanics to Roadside Safety": section 1 (stopping, the vehicle on a
    rigid pole as a spring, eqs. 1 to 12), section 2 (momentum of a luminaire pole, eqs. 35 to 47),
    section 7 (luminaire supports, eqs. 86 to 93; guardrail posts in soil, eqs. 94 to 113),
    section 8 (attenuators, eqs. 114 to 137, Tables 12 to 16), section 9 (breakaway hardware,
    eqs. 139 to 168, Table 18), section 10 (the Olson model, eqs. 169 to 182, Tables 19 to 22; wheel
    lift and rollover, eqs. 183 to 197).
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
from jax import Array

from invrecon.models.geometry import safe_divide, safe_sqrt
from invrecon.models.occupant import (
    LONGITUDINAL_FLAIL_DISTANCE,
    NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES,
    RIDEDOWN_WINDOW,
    OccupantRiskValues,
    first_crossing,
    occupant_risk_piecewise_constant,
    validate_flail_distance,
    validate_non_negative,
    validate_positive,
)
from invrecon.units import FOOT, MPH, STANDARD_GRAVITY
from invrecon.vehicle import pytree

_TINY = 1e-12

ATTENUATOR_USABLE_FRACTION = 0.9
"""Share of an attenuator's length over which it develops its force (seed 000, eq. 117: the crushed
slug of material takes the rest)."""

JUDGEMENT_MARGIN = 1e-3
"""Relative margin of the pass/fail judgements: a value up to 0.1 % above its limit passes. Seed 000
judges values rounded to 0.1 ft/s and 0.1 g: its shaped attenuator, whose 7 g plateau gives the small
car 30.01 ft/s over 2 ft, passes at "30.0" against 30 ft/s (Table 12)."""

SAND_BARREL_STOP_SPEED = 5.0 * MPH
"""Speed [m/s] at which a vehicle in a sand-barrel array counts as stopped (seed 000, section 8b:
momentum transfer alone never stops it; "approximately 5 mi/h")."""

BREAKAWAY_CONTACT_DISTANCE = 4.0 * FOOT
"""Distance [m] a vehicle travels in contact with a breakaway support (seed 000, eq. 139: 3 or 4 ft)."""


def _passes(impact_velocity, ridedown, limits: OccupantRiskValues):
    margin = 1.0 + JUDGEMENT_MARGIN
    return jnp.logical_and(
        impact_velocity <= limits.impact_velocity * margin,
        ridedown <= limits.ridedown_acceleration * margin,
    )


# --------------------------------------------------------------------------------------------------
# Vehicle on a rigid pole (seed 000, section 1, eqs. 8 to 12)


@pytree
class RigidPoleImpact:
    """Result of :func:`rigid_pole_impact`.

    Attributes
    ----------
    natural_frequency : [rad/s] w = sqrt(K / M).
    max_crush : [m] X_max = V0 / w.
    time_to_max_crush : [s] pi / (2 w).
    peak_force : [N] K X_max.
    """

    natural_frequency: Array
    max_crush: Array
    time_to_max_crush: Array
    peak_force: Array


def rigid_pole_impact(mass, speed, stiffness) -> RigidPoleImpact:
    """Central impact of a vehicle, its front a linear spring, on a rigid pole.

    Parameters
    ----------
    mass : [kg] vehicle mass, > 0.
    speed : [m/s] impact speed V0.
    stiffness : [N/m] crush stiffness K (seed 000, section 5: about 18,000 lb/ft on a pole), > 0.

    Returns
    -------
    RigidPoleImpact

    Notes
    -----
    Seed 000, eqs. 8 to 12: ``M X'' + K X = 0``, ``X = (V0 / w) sin wt``, ``w = sqrt(K/M)``; the crush
    is largest at ``sin wt = 1``. 1800 lb at 20 mph on 18,000 lb/ft: 1.635 ft at 0.088 s (printed
    1.632 ft).
    """
    omega = jnp.sqrt(stiffness / mass)
    crush = speed / omega
    return RigidPoleImpact(
        natural_frequency=omega,
        max_crush=crush,
        time_to_max_crush=0.5 * jnp.pi / omega,
        peak_force=stiffness * crush,
    )


# --------------------------------------------------------------------------------------------------
# Resistive attenuators (seed 000, section 8a, Table 12)


@pytree
class AttenuatorImpact:
    """A vehicle stopped by an attenuator, with its NCHRP 230 occupant risk.

    Attributes
    ----------
    impact_velocity : [m/s] flail-space occupant impact velocity (Table 12's "delta V").
    impact_time : [s] occupant impact time (Table 12's "TI").
    ridedown_acceleration : [m/s^2] highest 10 ms average deceleration after occupant impact.
    stopping_distance : [m] the attenuator's deflection (Table 12's "deflect"; the sand barrels':
        distance travelled to the stop speed).
    peak_force : [N] largest force on the vehicle.
    stopping_time : [s] duration of the stop (Table 12's "T").
    passes : [bool] both occupant risk values within the limits judged (with :data:`JUDGEMENT_MARGIN`).
    """

    impact_velocity: Array
    impact_time: Array
    ridedown_acceleration: Array
    stopping_distance: Array
    peak_force: Array
    stopping_time: Array
    passes: Array


def constant_attenuator_force(mass, speed, length, usable_fraction=ATTENUATOR_USABLE_FRACTION):
    """Force [N] that stops ``mass`` [kg] from ``speed`` [m/s] within ``usable_fraction`` of ``length`` [m].

    Seed 000, eqs. 115 to 118: ``F_c (0.9 L) = 1/2 M V0^2``; 4500 lb at 60 mph in 25.5 ft: 23,600 lb.
    With ``usable_fraction = 1`` it is the force of a uniform stop in ``length`` (eqs. 5 to 7: 60 mph in
    23 ft is 5.23 g).
    """
    return 0.5 * mass * speed**2 / (usable_fraction * length)


def constant_force_attenuator(
    mass,
    speed,
    force,
    flail_distance=LONGITUDINAL_FLAIL_DISTANCE,
    window=RIDEDOWN_WINDOW,
    limits: OccupantRiskValues = NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES,
) -> AttenuatorImpact:
    """A vehicle stopped by a constant force (seed 000, section 8a(1), Table 12).

    Parameters
    ----------
    mass : [kg] vehicle mass, > 0.
    speed : [m/s] impact speed V0, > 0.
    force : [N] the attenuator's constant retarding force F_c, > 0.
    flail_distance : [m] NCHRP 230 flail distance (2 ft).
    window : [s] ridedown averaging window (10 ms).
    limits : the occupant risk values to judge against (NCHRP 230 design values of vehicle deceleration
        devices, 30 ft/s and 15 g, as seed 000 judges Table 12).

    Returns
    -------
    AttenuatorImpact

    Notes
    -----
    Seed 000, eqs. 114 to 121: the deceleration is ``a = F_c / M``, the stop takes ``T = M V0 / F_c``
    over ``V0^2 / (2 a)``; the occupant strikes at ``T_i = sqrt(2 D0 / a)`` with ``sqrt(2 a D0)``
    (eqs. 119, 120) when that is before the stop, and the ridedown is ``a``. 4500 lb at 60 mph on
    23,600 lb: 26.0 ft/s, 5.2 g, 22.9 ft, 0.154 s, 0.522 s, pass; 1800 lb: 41.1 ft/s, 13.1 g, 9.2 ft,
    0.097 s, 0.209 s, fail.
    """
    deceleration = force / mass
    duration = speed / deceleration
    risk = occupant_risk_piecewise_constant(
        jnp.atleast_1d(deceleration), jnp.atleast_1d(duration), flail_distance, window
    )
    return AttenuatorImpact(
        impact_velocity=risk.impact_velocity,
        impact_time=risk.impact_time,
        ridedown_acceleration=risk.ridedown_acceleration,
        stopping_distance=0.5 * speed * duration,
        peak_force=jnp.asarray(force, dtype=float),
        stopping_time=duration,
        passes=_passes(risk.impact_velocity, risk.ridedown_acceleration, limits),
    )


def shaped_attenuator_stiffness(energy, initial_force, plateau_length, stroke):
    """Slope [N/m] of a shaped attenuator that absorbs ``energy`` [J] in ``stroke`` [m].

    The force is ``initial_force`` [N] up to ``plateau_length`` [m], then rises linearly (seed 000,
    Figure 57): ``F0 s + k (s - x1)^2 / 2 = E``. Seed 000: 12,600 lb for 13.75 ft, then rising so that
    22.95 ft absorbs 4500 lb at 60 mph; the peak is then 67.5 kips (15 g).
    """
    return 2.0 * (energy - initial_force * stroke) / (stroke - plateau_length) ** 2


def shaped_force_attenuator(
    mass,
    speed,
    initial_force,
    plateau_length,
    stiffness,
    flail_distance=LONGITUDINAL_FLAIL_DISTANCE,
    window=RIDEDOWN_WINDOW,
    limits: OccupantRiskValues = NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES,
) -> AttenuatorImpact:
    """A vehicle stopped by a shaped force-deflection attenuator (seed 000, section 8a(2), Table 12).

    Parameters
    ----------
    mass : [kg] vehicle mass, > 0.
    speed : [m/s] impact speed, > 0.
    initial_force : [N] F0, the force up to ``plateau_length``, > 0.
    plateau_length : [m] x1, >= 0.
    stiffness : [N/m] k, the slope of the force beyond x1, > 0 (:func:`shaped_attenuator_stiffness`).
    flail_distance, window, limits : as :func:`constant_force_attenuator`.

    Returns
    -------
    AttenuatorImpact

    Notes
    -----
    ``F(x) = F0`` for ``x <= x1`` and ``F0 + k (x - x1)`` beyond (seed 000, Figure 57). Up to x1 the
    vehicle slows uniformly; beyond, ``xi = x - x1 + F0/k`` oscillates, ``xi'' = -w^2 xi`` with
    ``w = sqrt(k/M)``, from ``xi = F0/k`` at the speed ``v1 = sqrt(V0^2 - 2 F0 x1 / M)``, and the vehicle
    stops when ``tan(w tau) = v1 / (w F0 / k)``. The seed solved this with a 25-line BASIC program; the
    closed form reproduces its Table 12 rows. The deceleration never falls before the stop, so the
    highest 10 ms average after occupant impact is the last full window (or the one from the impact).
    """
    acceleration = initial_force / mass
    stops_on_plateau = speed**2 <= 2.0 * acceleration * plateau_length
    speed1 = safe_sqrt(speed**2 - 2.0 * acceleration * plateau_length)
    time1 = jnp.where(stops_on_plateau, speed / acceleration, (speed - speed1) / acceleration)
    omega = jnp.sqrt(stiffness / mass)
    offset = initial_force / stiffness
    stop_time = jnp.where(stops_on_plateau, time1, time1 + jnp.arctan2(speed1, omega * offset) / omega)
    amplitude = jnp.hypot(offset, speed1 / omega)
    stop_distance = jnp.where(
        stops_on_plateau, 0.5 * speed**2 / acceleration, plateau_length - offset + amplitude
    )

    def motion(time):
        t = jnp.clip(time, 0.0, stop_time)
        tau = jnp.maximum(t - time1, 0.0)
        on_plateau = t <= time1
        xi = offset * jnp.cos(omega * tau) + speed1 / omega * jnp.sin(omega * tau)
        position = jnp.where(on_plateau, speed * t - 0.5 * acceleration * t**2, plateau_length - offset + xi)
        velocity = jnp.where(
            on_plateau,
            speed - acceleration * t,
            -offset * omega * jnp.sin(omega * tau) + speed1 * jnp.cos(omega * tau),
        )
        stopped = time >= stop_time
        return jnp.where(stopped, stop_distance, position), jnp.where(stopped, 0.0, velocity)

    return _resistive_stop(
        mass,
        speed,
        motion,
        stop_time,
        stop_distance,
        initial_force + stiffness * jnp.maximum(stop_distance - plateau_length, 0.0),
        rising=True,
        flail_distance=flail_distance,
        window=window,
        limits=limits,
    )


def _exp_ratio1(u):
    """(1 - exp(-u)) / u, 1 at u = 0."""
    small = jnp.abs(u) < 1e-4
    safe = jnp.where(small, 1.0, u)
    return jnp.where(small, 1.0 - u / 2.0 + u**2 / 6.0, -jnp.expm1(-safe) / safe)


def _exp_ratio2(u):
    """(1 - exp(-u) - u) / u^2, -1/2 at u = 0."""
    small = jnp.abs(u) < 1e-3
    safe = jnp.where(small, 1.0, u)
    return jnp.where(small, -0.5 + u / 6.0 - u**2 / 24.0, (-jnp.expm1(-safe) - safe) / safe**2)


def _log_ratio(y):
    """log(1 + y) / y, 1 at y = 0."""
    small = jnp.abs(y) < 1e-6
    safe = jnp.where(small, 1.0, y)
    return jnp.where(small, 1.0 - y / 2.0 + y**2 / 3.0, jnp.log1p(safe) / safe)


def damped_attenuator(
    mass,
    speed,
    force,
    damping,
    flail_distance=LONGITUDINAL_FLAIL_DISTANCE,
    window=RIDEDOWN_WINDOW,
    limits: OccupantRiskValues = NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES,
) -> AttenuatorImpact:
    """A vehicle stopped by a constant force plus viscous damping (seed 000, section 8a(3), Table 12).

    Parameters
    ----------
    mass : [kg] vehicle mass, > 0.
    speed : [m/s] impact speed, > 0.
    force : [N] the constant part K of the retarding force, > 0.
    damping : [N s/m] damping coefficient c, >= 0 (seed 000: 375 lb/(ft/s) with K = 5,000 lb).
    flail_distance, window, limits : as :func:`constant_force_attenuator`.

    Returns
    -------
    AttenuatorImpact

    Notes
    -----
    Seed 000, eqs. 122 to 125: ``M X'' = -c X' - K`` with ``X(0) = 0``, ``X'(0) = V0``:

    .. math::

        X' = (V_0 + K/c)\\,e^{-ct/M} - K/c, \\qquad
        X = \\frac{M}{c}(V_0 + K/c)(1 - e^{-ct/M}) - \\frac{K}{c} t,

    (eq. 123 prints ``+ B - (k/c) t`` with ``A = (V0 + k/c)(M/c)``, which is this with the sign of the
    exponential term taken into A), stopping at ``T = (M/c) ln(1 + c V0 / K)``; the peak force
    ``K + c V0`` is at contact and the deceleration falls from there, so the ridedown is the window
    that starts at occupant impact. The forms are evaluated stably as ``c -> 0`` (a constant force).
    The seed's damped rows of Table 12 came from a time-stepping BASIC program and differ from these
    exact values by up to 0.7 ft/s and 0.8 g; its 1800 lb rows have the columns TI and T of the 60 and
    45 mi/h rows interchanged.
    """
    ratio = damping * speed / force
    stop_time = mass * speed / force * _log_ratio(ratio)

    def motion(time):
        t = jnp.clip(time, 0.0, stop_time)
        u = damping * t / mass
        velocity = speed * jnp.exp(-u) - force * t / mass * _exp_ratio1(u)
        position = speed * t * _exp_ratio1(u) + force * t**2 / mass * _exp_ratio2(u)
        return position, jnp.where(time >= stop_time, 0.0, velocity)

    stop_distance = motion(stop_time)[0]
    return _resistive_stop(
        mass,
        speed,
        motion,
        stop_time,
        stop_distance,
        force + damping * speed,
        rising=False,
        flail_distance=flail_distance,
        window=window,
        limits=limits,
    )


def _resistive_stop(
    mass, speed, motion, stop_time, stop_distance, peak_force, *, rising, flail_distance, window, limits
):
    """Occupant risk of a stop whose deceleration only rises (``rising``) or only falls until it ends.

    ``motion(t)`` gives the vehicle's (position, velocity), at rest after ``stop_time``. The occupant,
    free, gains ``V0 t - x(t)`` on the vehicle; it strikes where that reaches the flail distance.
    """

    def gained(time):
        return speed * time - motion(time)[0]

    def closing(time):
        return speed - motion(time)[1]

    upper = stop_time + flail_distance / speed
    impact_time = first_crossing(gained, closing, flail_distance, jnp.zeros_like(upper), upper)
    impact_velocity = closing(impact_time)
    start = jnp.maximum(impact_time, stop_time - window) if rising else impact_time
    ridedown = (motion(start)[1] - motion(start + window)[1]) / window
    return AttenuatorImpact(
        impact_velocity=impact_velocity,
        impact_time=impact_time,
        ridedown_acceleration=ridedown,
        stopping_distance=stop_distance,
        peak_force=peak_force,
        stopping_time=stop_time,
        passes=_passes(impact_velocity, ridedown, limits),
    )


# --------------------------------------------------------------------------------------------------
# Sand barrels (seed 000, section 8b, Tables 13 to 16)


@pytree
class SandBarrelImpact:
    """Result of :func:`sand_barrel_array`; per-row fields have shape (rows,).

    Attributes
    ----------
    entry_speed : [m/s] the vehicle's speed on reaching each row.
    exit_speed : [m/s] its speed after taking the row's sand along, ``M / (M + M_s)`` of the entry speed.
    deceleration : [m/s^2] the constant deceleration through each row, ``(V_o^2 - V_f^2) / (2 D)``.
    start_time, end_time : [s] when the vehicle enters and leaves each row (rows beyond the stop: the
        stop time).
    occupant : AttenuatorImpact of the whole array up to the stop speed.
    """

    entry_speed: Array
    exit_speed: Array
    deceleration: Array
    start_time: Array
    end_time: Array
    occupant: AttenuatorImpact


def sand_barrel_array(
    mass,
    speed,
    sand_masses,
    diameter=3.0 * FOOT,
    spacing=0.5 * FOOT,
    stop_speed=SAND_BARREL_STOP_SPEED,
    flail_distance=LONGITUDINAL_FLAIL_DISTANCE,
    window=RIDEDOWN_WINDOW,
    limits: OccupantRiskValues = NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES,
) -> SandBarrelImpact:
    """A head-on impact into an inertial (sand-barrel) attenuator, row by row.

    Parameters
    ----------
    mass : [kg] vehicle mass, > 0.
    speed : [m/s] impact speed, > 0.
    sand_masses : [kg] shape (rows,), the sand the vehicle engages in each row (seed 000, Table 13:
        400, 400, 800, 1400, 2800, 2800, 4200 lb for a 7.5 ft wide car).
    diameter : [m] barrel diameter D, the distance over which a row's sand is accelerated (3 ft).
    spacing : [m] gap between rows, crossed at constant speed (0.5 ft).
    stop_speed : [m/s] speed at which the vehicle counts as stopped (5 mph); rows beyond are not reached.
    flail_distance, window, limits : as :func:`constant_force_attenuator`.

    Returns
    -------
    SandBarrelImpact

    Notes
    -----
    Seed 000, eqs. 126 to 131: momentum is conserved as the sand takes the vehicle's speed,
    ``V_f = M_v / (M_v + M_s) V_o`` (eq. 127), over the diameter D at the constant deceleration
    ``A_c = (V_o^2 - V_f^2) / (2 D)`` (eq. 131), taking ``T = D / V_ave`` (eq. 130). The deceleration
    history is piecewise constant, so the occupant risk is exact
    (:func:`~invrecon.models.occupant.occupant_risk_piecewise_constant`). Within the row where the
    speed falls to ``stop_speed`` the vehicle stops after the part of the row that brings it there.
    """
    sand = jnp.asarray(sand_masses, dtype=float)
    ratio = mass / (mass + sand)
    exit_speed = speed * jnp.cumprod(ratio)
    entry_speed = jnp.concatenate([jnp.atleast_1d(jnp.asarray(speed, dtype=float)), exit_speed[:-1]])
    deceleration = (entry_speed**2 - exit_speed**2) / (2.0 * diameter)
    reached = entry_speed > stop_speed
    fraction = jnp.clip(safe_divide(entry_speed**2 - stop_speed**2, entry_speed**2 - exit_speed**2), 0.0, 1.0)
    row_length = jnp.where(reached, diameter * fraction, 0.0)
    row_end_speed = jnp.where(reached, jnp.maximum(exit_speed, stop_speed), entry_speed)
    row_time = safe_divide(2.0 * row_length, entry_speed + row_end_speed)
    crosses_gap = jnp.concatenate([exit_speed[:-1] > stop_speed, jnp.zeros(1, dtype=bool)])
    gap_time = jnp.where(crosses_gap, safe_divide(spacing, exit_speed), 0.0)
    decelerations = jnp.stack([deceleration, jnp.zeros_like(deceleration)], axis=1).reshape(-1)
    durations = jnp.stack([row_time, gap_time], axis=1).reshape(-1)
    ends = jnp.cumsum(durations)
    risk = occupant_risk_piecewise_constant(decelerations, durations, flail_distance, window)
    peak = mass * jnp.max(jnp.where(reached, deceleration, 0.0))
    occupant = AttenuatorImpact(
        impact_velocity=risk.impact_velocity,
        impact_time=risk.impact_time,
        ridedown_acceleration=risk.ridedown_acceleration,
        stopping_distance=jnp.sum(row_length) + spacing * jnp.sum(crosses_gap),
        peak_force=peak,
        stopping_time=ends[-1],
        passes=_passes(risk.impact_velocity, risk.ridedown_acceleration, limits),
    )
    return SandBarrelImpact(
        entry_speed=entry_speed,
        exit_speed=exit_speed,
        deceleration=deceleration,
        start_time=ends[0::2] - durations[0::2],
        end_time=ends[0::2],
        occupant=occupant,
    )


# --------------------------------------------------------------------------------------------------
# Luminaire poles and breakaway supports (seed 000, sections 2, 7a and 9)


@pytree
class PoleMotion:
    """Result of :func:`pole_impulse_response`.

    Attributes
    ----------
    speed : [m/s] the pole's CG speed after the impulse, V2.
    rotation_rate : [rad/s] its rotation rate, theta2'.
    impact_point_speed : [m/s] the speed of the struck point, V_a = V2 + D theta2'.
    """

    speed: Array
    rotation_rate: Array
    impact_point_speed: Array


def pole_speed_ratio(radius_of_gyration, impact_arm):
    """Speed ratio ``S = R^2 / (R^2 + D^2)`` [-] of a pole (seed 000, eq. 86).

    ``radius_of_gyration`` R [m] about the CG; ``impact_arm`` D [m] from the CG to the struck point.
    It is the ratio of the CG's speed to the struck point's, typically 0.3 to 0.5.
    """
    return radius_of_gyration**2 / (radius_of_gyration**2 + impact_arm**2)


def pole_impulse_response(mass, radius_of_gyration, impact_arm, impulse) -> PoleMotion:
    """Translation and rotation of a free pole struck by an impulse (seed 000, eqs. 39 to 43).

    Parameters
    ----------
    mass : [kg] pole mass M, > 0.
    radius_of_gyration : [m] R about the CG, > 0.
    impact_arm : [m] D, from the CG to the struck point.
    impulse : [N s] the impulse, perpendicular to the pole.

    Returns
    -------
    PoleMotion

    Notes
    -----
    ``V2 = J / M`` (eq. 41), ``theta2' = J D / (M R^2)`` (eq. 42), ``V_a = V2 + D theta2'`` (eq. 43).
    6.37 slug, 7.95 ft, 8.5 ft, 250 lb s: 39.25 ft/s (printed 39.23), 5.28 rad/s, 84.11 ft/s.
    """
    speed = impulse / mass
    rate = impulse * impact_arm / (mass * radius_of_gyration**2)
    return PoleMotion(speed=speed, rotation_rate=rate, impact_point_speed=speed + impact_arm * rate)


def pole_separation_impulse(mass, radius_of_gyration, impact_arm, speed, separation_ratio):
    """Impulse [N s] that sends a pole's struck point off at ``separation_ratio`` x ``speed`` [m/s].

    Seed 000, eq. 45 (and 87): ``integral F dt = R^2 / (R^2 + D^2) e M V0``; 60 mph with e = 1.1 on
    the pole of :func:`pole_impulse_response`: 287.7 lb s (printed 287), 95.9 lb s at 20 mph.
    """
    return pole_speed_ratio(radius_of_gyration, impact_arm) * separation_ratio * mass * speed


@pytree
class BreakawayImpact:
    """Result of :func:`breakaway_support`: the vehicle's velocity changes by phase.

    Attributes
    ----------
    crush_delta_v : [m/s] DV1, crushing the vehicle up to the breakaway force (eq. 166).
    fracture_delta_v : [m/s] DV2, breaking the base (eq. 167).
    push_delta_v : [m/s] DV3, pushing the support out of the way (eq. 168).
    delta_v : [m/s] the total, at most the impact speed.
    contact_duration : [s] t3 = 4 ft / V0 (eq. 139).
    stopped : [bool] the vehicle stops before the support breaks away.
    """

    crush_delta_v: Array
    fracture_delta_v: Array
    push_delta_v: Array
    delta_v: Array
    contact_duration: Array
    stopped: Array


def breakaway_crush_delta_v(mass, speed, breakaway_force, stiffness):
    """Phase 1 velocity change [m/s]: crushing a linear front to the breakaway force (seed 000, eq. 166).

    Parameters
    ----------
    mass : [kg] vehicle mass M_v, > 0.
    speed : [m/s] impact speed V0, > 0.
    breakaway_force : [N] F_b, > 0.
    stiffness : [N/m] the vehicle's crush stiffness K, > 0.

    Returns
    -------
    [m/s] ``DV1 = V0 (1 - sqrt(1 - F_b^2 / (K M_v V0^2)))``, or V0 when ``F_b^2 >= K M_v V0^2`` (the
    vehicle stops before the force is reached). Equation 148 as printed drops the square on V0;
    eq. 166 has it, and Table 18 follows it (1800 lb, 20 mph, 30,000 lb: the vehicle stops, 29.3 ft/s).
    """
    ratio = breakaway_force**2 / (stiffness * mass * speed**2)
    return speed * (1.0 - safe_sqrt(1.0 - ratio))


def breakaway_crush_delta_v_approximate(mass, speed, breakaway_force, stiffness):
    """Small-ratio approximation of :func:`breakaway_crush_delta_v`: ``F_b^2 / (2 M_v K V0)`` (eq. 150)."""
    return breakaway_force**2 / (2.0 * mass * stiffness * speed)


def triangular_fracture_energy(breakaway_force, max_base_displacement):
    """Breakaway fracture energy [J] of a triangular base force-deflection: ``0.5 F_b D_max`` (eq. 152).

    24,000 lb over 2 in: 2,000 ft lb (seed 000, section 9b).
    """
    return 0.5 * breakaway_force * max_base_displacement


def breakaway_support(
    mass,
    speed,
    breakaway_force,
    stiffness,
    fracture_energy,
    base_speed_ratio,
    pole_mass,
    pole_radius_of_gyration,
    impact_arm,
    separation_ratio,
    contact_distance=BREAKAWAY_CONTACT_DISTANCE,
) -> BreakawayImpact:
    """The three-phase velocity change of a vehicle that breaks a support away (seed 000, section 9).

    Parameters
    ----------
    mass : [kg] vehicle mass M_v, > 0.
    speed : [m/s] impact speed V0, > 0.
    breakaway_force : [N] F_b, > 0.
    stiffness : [N/m] vehicle crush stiffness K (18,000 lb/ft), > 0.
    fracture_energy : [J] breakaway fracture energy BFE (:func:`triangular_fracture_energy`), >= 0.
    base_speed_ratio : [-] m, the base's speed at complete breakaway over the vehicle's (0.5), > 0.
    pole_mass : [kg] M_p, >= 0.
    pole_radius_of_gyration : [m] R, > 0.
    impact_arm : [m] D_o, from the pole's CG to the struck point (about half its height).
    separation_ratio : [-] e, the struck point's speed at separation over the vehicle's (1.1 to 1.3).
    contact_distance : [m] distance in contact, for the duration t3 (4 ft).

    Returns
    -------
    BreakawayImpact

    Notes
    -----
    Seed 000, eqs. 166 to 168:

    .. math::

        DV_1 = V_0 \\left(1 - \\sqrt{1 - F_b^2 / (K M_v V_0^2)}\\right), \\quad
        DV_2 = \\frac{8\\,BFE}{3\\,m\\,(V_0 - DV_1) M_v}, \\quad
        DV_3 = e (V_0 - DV_1 - DV_2) \\frac{M_p}{M_v} \\frac{R^2}{R^2 + D_o^2}.

    Eq. 167 as printed has ``8 BFE / [m (V0 - DV1) M_v]``; its derivation, eqs. 156 to 160 (a base
    speed rising linearly to ``m V1``, a triangular force-deflection) gives ``8 BFE / (3 m V1)`` for the
    phase 2 impulse, which is used here. Eq. 168 takes the speed before phase 3 for the separation
    speed. Each phase is capped at the speed left: the vehicle cannot reverse. The occupant usually
    strikes the interior after the contact ends, so the NCHRP 230 delta-V is this velocity change.
    """
    dv1 = breakaway_crush_delta_v(mass, speed, breakaway_force, stiffness)
    speed1 = speed - dv1
    moving1 = speed1 > _TINY
    dv2 = jnp.where(
        moving1,
        8.0 * fracture_energy / (3.0 * base_speed_ratio * jnp.where(moving1, speed1, 1.0) * mass),
        0.0,
    )
    dv2 = jnp.minimum(dv2, speed1)
    speed2 = speed1 - dv2
    ratio = pole_speed_ratio(pole_radius_of_gyration, impact_arm)
    dv3 = jnp.minimum(separation_ratio * speed2 * pole_mass / mass * ratio, speed2)
    return BreakawayImpact(
        crush_delta_v=dv1,
        fracture_delta_v=dv2,
        push_delta_v=dv3,
        delta_v=dv1 + dv2 + dv3,
        contact_duration=contact_distance / speed,
        stopped=jnp.logical_not(moving1),
    )


# --------------------------------------------------------------------------------------------------
# Longitudinal barriers: the Olson model, wheel lift, rollover (seed 000, section 10)


@pytree
class OlsonBarrier:
    """Result of :func:`olson_barrier`.

    Attributes
    ----------
    lateral_displacement : [m] S_lat, the CG's travel towards the barrier until parallel (Table 19 "DS").
    time_to_parallel : [s] T_p.
    lateral_acceleration : [m/s^2] the constant (average) lateral deceleration ("Glat" times g).
    lateral_force : [N] the average force normal to the barrier.
    longitudinal_force : [N] the friction force along the barrier, mu times the lateral force.
    parallel_speed : [m/s] V_p, the speed along the barrier when parallel.
    energy_loss : [J] kinetic energy lost until parallel.
    energy_loss_fraction : [-] energy_loss over the initial kinetic energy.
    longitudinal_work : [J] 1/2 M ((V0 cos)^2 - V_p^2), Table 19 "work done (long)".
    lateral_work : [J] 1/2 M (V0 sin)^2, Table 19 "work done (lat)".
    travel_along_rail : [m] D_t, distance along the barrier until parallel.
    """

    lateral_displacement: Array
    time_to_parallel: Array
    lateral_acceleration: Array
    lateral_force: Array
    longitudinal_force: Array
    parallel_speed: Array
    energy_loss: Array
    energy_loss_fraction: Array
    longitudinal_work: Array
    lateral_work: Array
    travel_along_rail: Array


def olson_barrier(mass, speed, angle, friction, front_overhang, half_width, deflection=0.0) -> OlsonBarrier:
    """The Olson model (NCHRP 86) of a vehicle redirected by a longitudinal barrier.

    Parameters
    ----------
    mass : [kg] vehicle mass, > 0.
    speed : [m/s] impact speed V0, > 0.
    angle : [rad] impact angle between the path and the barrier face, in (0, pi/2).
    friction : [-] vehicle-barrier friction coefficient mu (Tables 19 to 22: 0.2), >= 0.
    front_overhang : [m] A, from the CG to the front of the vehicle.
    half_width : [m] B of Table 19 ("half width").
    deflection : [m] D, the barrier's dynamic deflection, >= 0.

    Returns
    -------
    OlsonBarrier

    Notes
    -----
    Constant lateral and longitudinal decelerations until the vehicle is parallel to the barrier;
    vertical and rotational accelerations and tire forces neglected (seed 000, section 10a). Eqs. 169
    to 182:

    .. math::

        S_{lat} = A \\sin\\theta - 0.5 B (1 - \\cos\\theta) + D, \\quad
        T_p = \\frac{2 S_{lat}}{V_0 \\sin\\theta}, \\quad
        G = \\frac{V_0^2 \\sin^2\\theta}{2 g S_{lat}},

        V_p = V_0 (\\cos\\theta - \\mu \\sin\\theta), \\quad
        \\Delta E = \\tfrac12 M V_0^2 [1 - (\\cos\\theta - \\mu \\sin\\theta)^2], \\quad
        D_t = 2 S_{lat} (\\cot\\theta - 0.5 \\mu).

    Seed 000's Tables 19 to 22 put the tabulated half width in eq. 169 as B (2000 lb car: A = 5.4 ft,
    B = 2.8 ft gives 1.76 ft), and so does this function. (For a front corner striking the face, plane
    geometry would give ``B (1 - cos)`` with B the half width: 1.68 ft for that car, 8.4 g instead of
    8.0 g.) Speed at T_p and energy dissipated depend only on the angle and friction: 52.3 mph and
    24.1 % at 60 mph, 20 deg, mu = 0.2 for every vehicle.
    """
    sin, cos = jnp.sin(angle), jnp.cos(angle)
    lateral_speed = speed * sin
    displacement = front_overhang * sin - 0.5 * half_width * (1.0 - cos) + deflection
    lateral = lateral_speed**2 / (2.0 * displacement)
    factor = cos - friction * sin
    parallel = speed * factor
    kinetic = 0.5 * mass * speed**2
    lateral_force = mass * lateral
    return OlsonBarrier(
        lateral_displacement=displacement,
        time_to_parallel=2.0 * displacement / lateral_speed,
        lateral_acceleration=lateral,
        lateral_force=lateral_force,
        longitudinal_force=friction * lateral_force,
        parallel_speed=parallel,
        energy_loss=kinetic * (1.0 - factor**2),
        energy_loss_fraction=1.0 - factor**2,
        longitudinal_work=0.5 * mass * ((speed * cos) ** 2 - parallel**2),
        lateral_work=0.5 * mass * lateral_speed**2,
        travel_along_rail=2.0 * displacement * (cos / sin - 0.5 * friction),
    )


def wheel_lift_acceleration(cg_height, rail_height, width):
    """Lateral acceleration [m/s^2] at which the wheels away from the barrier lift (seed 000, eq. 184).

    ``G = B / (2 (H_cg - H_rail))`` g, with the barrier force at the rail height; ``inf`` when the rail
    is at or above the CG. A bus with its CG at 50 in, a 32 in rail and 92 in width: 2.56 g (printed
    2.55).
    """
    deficiency = cg_height - rail_height
    above = deficiency > _TINY
    return jnp.where(above, STANDARD_GRAVITY * width / (2.0 * jnp.where(above, deficiency, 1.0)), jnp.inf)


@pytree
class BarrierRollover:
    """Result of :func:`barrier_rollover`.

    Attributes
    ----------
    roll_rate : [rad/s] roll rate about the CG that the impact generates (eq. 188).
    roadside_cg_rise : [m] X, the CG's rise until it is over the inner tires (eq. 190).
    roadside_critical_speed : [m/s] V_cr, rollover to the road side of the barrier (eq. 191).
    rail_radius_of_gyration : [m] R_r about the top of the rail (eq. 195).
    rail_cg_rise : [m] X_r, the rise until the CG is over the rail (eq. 196).
    rail_critical_speed : [m/s] V_cr, rollover over the barrier (eq. 197).
    """

    roll_rate: Array
    roadside_cg_rise: Array
    roadside_critical_speed: Array
    rail_radius_of_gyration: Array
    rail_cg_rise: Array
    rail_critical_speed: Array


def barrier_rollover(speed, angle, cg_height, rail_height, width, radius_of_gyration) -> BarrierRollover:
    """Roll rate and critical speeds for rollover at a vertical barrier (seed 000, section 10b).

    Parameters
    ----------
    speed : [m/s] impact speed V0.
    angle : [rad] impact angle, in (0, pi/2).
    cg_height : [m] H_cg.
    rail_height : [m] H_rail.
    width : [m] vehicle width B.
    radius_of_gyration : [m] R, roll radius of gyration about the CG (seed 000, eq. 193 takes
        ``0.5 sqrt(H_cg^2 + (B/2)^2)`` for its Figures 70 to 74).

    Returns
    -------
    BarrierRollover

    Notes
    -----
    The lateral impulse ``M V0 sin(theta)`` acts at the top of the rail (eq. 186), so the angular
    impulse about the CG is ``(H_cg - H_rail) M V0 sin(theta)`` (eq. 187); the roll kinetic energy is
    compared with the potential energy of the CG's rise, neglecting the weight during the impact:

    .. math::

        \\dot\\theta = \\frac{(H_{cg} - H_{rail}) V_0 \\sin\\theta}{R^2}, \\quad
        X = \\sqrt{H_{cg}^2 + (B/2)^2} - H_{cg}, \\quad
        V_{cr} = \\frac{R \\sqrt{2 g X}}{\\sin\\theta (H_{cg} - H_{rail})},

    and over the rail, about its top, ``R_r^2 = R^2 + (H_cg - H_rail)^2 + (B/2)^2`` (eqs. 194, 195),
    ``X_r = H_rail + d - H_cg`` with ``d = sqrt((H_cg - H_rail)^2 + (B/2)^2)`` (eq. 196), and V_cr of
    eq. 197 with R_r and X_r. Critical speeds are ``inf`` when the rail is at or above the CG.
    """
    sin = jnp.sin(angle)
    deficiency = cg_height - rail_height
    above = deficiency > _TINY
    lever = jnp.where(above, deficiency, 1.0)
    half = 0.5 * width
    rise = jnp.sqrt(cg_height**2 + half**2) - cg_height
    arm = jnp.sqrt(deficiency**2 + half**2)
    rail_radius = jnp.sqrt(radius_of_gyration**2 + deficiency**2 + half**2)
    rail_rise = rail_height + arm - cg_height

    def critical(radius, height):
        return jnp.where(above, radius * jnp.sqrt(2.0 * STANDARD_GRAVITY * height) / (sin * lever), jnp.inf)

    return BarrierRollover(
        roll_rate=deficiency * speed * sin / radius_of_gyration**2,
        roadside_cg_rise=rise,
        roadside_critical_speed=critical(radius_of_gyration, rise),
        rail_radius_of_gyration=rail_radius,
        rail_cg_rise=rail_rise,
        rail_critical_speed=critical(rail_radius, rail_rise),
    )


# --------------------------------------------------------------------------------------------------
# Guardrail post in soil (seed 000, section 7b, eqs. 94 to 113)


@pytree
class GuardrailPost:
    """Result of :func:`guardrail_post`; the last six fields are at the depths asked for.

    Attributes
    ----------
    ground_displacement : [m] X_top, the post's displacement at ground level (eq. 103).
    rotation : [rad] R, its rotation (eq. 104).
    rotation_centre_depth : [m] depth of the point that does not move (eq. 106), about 0.7 L.
    max_moment, max_moment_depth : [N m], [m] the largest bending moment below ground and its depth.
    max_shear, max_shear_depth : [N], [m] the largest shear magnitude below ground (at the centre of
        rotation, where the loading changes sign) and its depth.
    bottom_pressure : [Pa] soil pressure at the toe, S' L X(L) (eq. 113: about 10 F / (w L)).
    displacement : [m] X(z) = X_top - R z (eq. 97).
    soil_pressure : [Pa] P = S' z X(z) (eq. 96).
    moment : [N m] M(z) (eqs. 107, 108).
    shear : [N] dM/dz (eqs. 109, 110).
    loading : [N/m] dShear/dz (eqs. 111, 112), the soil's force per unit length on the post.
    """

    ground_displacement: Array
    rotation: Array
    rotation_centre_depth: Array
    max_moment: Array
    max_moment_depth: Array
    max_shear: Array
    max_shear_depth: Array
    bottom_pressure: Array
    displacement: Array
    soil_pressure: Array
    moment: Array
    shear: Array
    loading: Array


def guardrail_post(force, load_height, embedment, width, soil_modulus, depth) -> GuardrailPost:
    """A rigid post in soil whose lateral stiffness grows linearly with depth (seed 000, section 7b).

    Parameters
    ----------
    force : [N] F, applied horizontally at ``load_height`` above ground.
    load_height : [m] H (typically 1.5 ft), >= 0.
    embedment : [m] L (3 to 4.5 ft), > 0.
    width : [m] w, the post's width facing the soil, > 0.
    soil_modulus : [N/m^4] S', the soil stiffness per unit depth: ``P(z) = S' z X(z)`` (eq. 96), > 0.
    depth : [m] depths z in [0, L] at which to evaluate the distributions.

    Returns
    -------
    GuardrailPost

    Notes
    -----
    Equilibrium of force and moment (eqs. 99 to 104) with ``X(z) = X_top - R z``:

    .. math::

        X_{top} = \\frac{F}{w S' L^2} (18 + 24 h), \\quad R = \\frac{F}{w S' L^3} (24 + 36 h), \\quad
        \\frac{z_0}{L} = \\frac{18 + 24 h}{24 + 36 h}, \\quad h = H / L,

        M(z) = F H [1 + s/h - 3 s^3/h - 4 s^3 + 2 s^4/h + 3 s^4], \\quad s = z / L,

        V(z) = F [1 - 9 s^2 - 12 s^2 h + 12 s^3 h + 8 s^3], \\quad
        q(z) = \\frac{F}{L} [-18 s - 24 s h + 36 s^2 h + 24 s^2].

    The largest moment is where the shear vanishes (about 0.3 L: 1.88 F H for L/H = 4 and 1.39 F H
    for L/H = 2; seed 000 reads 1.8 and 1.4 off Figure 54); the largest shear magnitude is at the
    centre of rotation (1.12 F for L/H = 4, 1.55 F for L/H = 2; the seed reads 1.25 and 1.53 off
    Figure 55).
    """
    h = load_height / embedment
    base = force / (width * soil_modulus * embedment**2)
    ground = base * (18.0 + 24.0 * h)
    rotation = base / embedment * (24.0 + 36.0 * h)
    centre = (18.0 + 24.0 * h) / (24.0 + 36.0 * h)

    def shear_fraction(s):
        return 1.0 - 9.0 * s**2 - 12.0 * s**2 * h + 12.0 * s**3 * h + 8.0 * s**3

    def moment_at(s):
        return force * (load_height + s * embedment) - force * embedment * (
            (3.0 + 4.0 * h) * s**3 - (2.0 + 3.0 * h) * s**4
        )

    def loading_at(s):
        return force / embedment * (-18.0 * s - 24.0 * s * h + 36.0 * s**2 * h + 24.0 * s**2)

    zero_shear = first_crossing(
        lambda s: -shear_fraction(s),
        lambda s: -loading_at(s) * embedment / force,
        0.0,
        jnp.zeros_like(centre),
        centre,
    )
    s = jnp.asarray(depth, dtype=float) / embedment
    displacement = ground - rotation * s * embedment
    return GuardrailPost(
        ground_displacement=ground,
        rotation=rotation,
        rotation_centre_depth=centre * embedment,
        max_moment=moment_at(zero_shear),
        max_moment_depth=zero_shear * embedment,
        max_shear=jnp.abs(force * shear_fraction(centre)),
        max_shear_depth=centre * embedment,
        bottom_pressure=jnp.abs(loading_at(1.0)) / width,
        displacement=displacement,
        soil_pressure=soil_modulus * s * embedment * displacement,
        moment=moment_at(s),
        shear=force * shear_fraction(s),
        loading=loading_at(s),
    )


# --------------------------------------------------------------------------------------------------
# Input checks (plain Python, before any JAX code)


def validate_stop(mass, speed, field: str = "vehicle") -> None:
    """Raise ValueError unless the vehicle's mass [kg] and impact speed [m/s] are positive."""
    validate_positive(mass, f"{field}.mass", "kg", "the vehicle mass")
    validate_positive(speed, f"{field}.speed", "m/s", "the impact speed")


def validate_attenuator(
    force, damping=0.0, flail_distance=LONGITUDINAL_FLAIL_DISTANCE, field: str = "attenuator"
) -> None:
    """Raise ValueError unless the retarding force [N] is positive, the damping [N s/m] not negative
    and the flail distance [m] positive."""
    validate_positive(force, f"{field}.force", "N", "the retarding force")
    validate_non_negative(damping, f"{field}.damping", "N*s/m", "the damping coefficient")
    validate_flail_distance(flail_distance, f"{field}.flail_distance")


def validate_shaped_attenuator(initial_force, plateau_length, stiffness, field: str = "attenuator") -> None:
    """Raise ValueError unless the shaped attenuator's force [N] and slope [N/m] are positive and its
    plateau [m] not negative."""
    validate_positive(initial_force, f"{field}.initial_force", "N", "the initial force")
    validate_non_negative(plateau_length, f"{field}.plateau_length", "m", "the plateau length")
    validate_positive(stiffness, f"{field}.stiffness", "N/m", "the force-deflection slope")


def validate_sand_barrels(sand_masses, diameter, spacing, stop_speed, field: str = "sand_barrels") -> None:
    """Raise ValueError unless every row's sand [kg] is non-negative, the diameter [m] positive, the
    spacing [m] and stop speed [m/s] not negative."""
    masses = [float(m) for m in np.ravel(np.asarray(sand_masses, dtype=float))]
    if not masses:
        raise ValueError(f"{field}.sand_masses: an array needs at least one row")
    for k, m in enumerate(masses):
        validate_non_negative(m, f"{field}.sand_masses[{k}]", "kg", "the sand mass of a row")
    validate_positive(diameter, f"{field}.diameter", "m", "the barrel diameter")
    validate_non_negative(spacing, f"{field}.spacing", "m", "the row spacing")
    validate_non_negative(stop_speed, f"{field}.stop_speed", "m/s", "the stop speed")


def validate_breakaway(
    breakaway_force,
    stiffness,
    fracture_energy,
    base_speed_ratio,
    pole_mass,
    pole_radius_of_gyration,
    separation_ratio,
    field: str = "breakaway",
) -> None:
    """Raise ValueError for breakaway inputs outside their ranges (see :func:`breakaway_support`)."""
    validate_positive(breakaway_force, f"{field}.breakaway_force", "N", "the breakaway force")
    validate_positive(stiffness, f"{field}.stiffness", "N/m", "the vehicle crush stiffness")
    validate_non_negative(fracture_energy, f"{field}.fracture_energy", "J", "the fracture energy")
    validate_positive(base_speed_ratio, f"{field}.base_speed_ratio", "", "the base speed ratio")
    validate_non_negative(pole_mass, f"{field}.pole_mass", "kg", "the pole mass")
    validate_positive(
        pole_radius_of_gyration, f"{field}.pole_radius_of_gyration", "m", "the radius of gyration"
    )
    validate_non_negative(separation_ratio, f"{field}.separation_ratio", "", "the separation ratio")


def validate_impact_angle(angle, field: str = "angle") -> float:
    """Raise ValueError unless the impact angle [rad] lies strictly between 0 and 90 deg."""
    value = float(angle)
    if not 0.0 < value < 0.5 * math.pi:
        raise ValueError(
            f"{field} = {math.degrees(value):g} deg: the impact angle must lie between 0 and 90 deg"
        )
    return value


def validate_olson_barrier(
    angle, friction, front_overhang, half_width, deflection=0.0, field: str = "barrier"
) -> None:
    """Raise ValueError for Olson-model inputs outside their ranges, including a non-positive S_lat."""
    theta = validate_impact_angle(angle, f"{field}.angle")
    mu = validate_non_negative(friction, f"{field}.friction", "", "the friction coefficient")
    if not math.cos(theta) - mu * math.sin(theta) > 0.0:
        raise ValueError(
            f"{field}.friction = {mu:g}: with an impact angle of {math.degrees(theta):g} deg the friction "
            "would stop the vehicle before it is parallel (cos - mu sin must be positive)"
        )
    a = validate_positive(front_overhang, f"{field}.front_overhang", "m", "the front overhang")
    b = validate_non_negative(half_width, f"{field}.half_width", "m", "the half width")
    d = validate_non_negative(deflection, f"{field}.deflection", "m", "the barrier deflection")
    lateral = a * math.sin(theta) - 0.5 * b * (1.0 - math.cos(theta)) + d
    if not lateral > 0.0:
        raise ValueError(
            f"{field}: the lateral displacement S_lat = {lateral:g} m must be positive (check "
            "front_overhang and half_width)"
        )


def validate_guardrail_post(load_height, embedment, width, soil_modulus, field: str = "post") -> None:
    """Raise ValueError unless the post's embedment, width and soil modulus are positive and the load
    height not negative."""
    validate_non_negative(load_height, f"{field}.load_height", "m", "the load height")
    validate_positive(embedment, f"{field}.embedment", "m", "the embedment length")
    validate_positive(width, f"{field}.width", "m", "the post width")
    validate_positive(soil_modulus, f"{field}.soil_modulus", "N/m^4", "the soil modulus")
