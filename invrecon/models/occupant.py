"""Occupant severity: crash pulses, flail space (NCHRP 230), HIC, Severity Index, chest clip, CFC filters,
and Huang's restrained-occupant models.

Every function here except :func:`cfc_filter` is a pure JAX function of arrays (float64, SI units), safe
under ``jit``, ``grad`` and ``vmap``; the ``validate_*`` helpers at the end are plain Python and raise
``ValueError`` before any JAX code runs. Accelerations are in m/s^2; the criteria that the sources state
in g (HIC, SI, the chest clip in g) divide by :data:`~invrecon.units.STANDARD_GRAVITY` inside.

Conventions
-----------
SAE axes: x forward, y right. A crash pulse is returned as a *deceleration* (positive while the vehicle
slows), so that it integrates to the delta-V; in SAE axes a frontal pulse is ``a_x = -pulse``. The flail
space functions take the signed acceleration component and work with either sign: the occupant, free
until it strikes the interior, moves by ``-double integral of a`` relative to the vehicle, and strikes
when that displacement reaches the flail distance in either direction.

A time history is sampled at a fixed step ``time_step`` from ``t = 0``; between samples the acceleration
is taken as linear (the trapezoidal rule integrates it exactly), and after the last sample as zero.

References
----------
seed 000: FHWA, "Application of Mechanics to Roadside Safety", section 6 (HIC, eqs. 64 to 69; Severity
    Index, eqs. 70 and 71; chest clip; NCHRP 230 flail space, eqs. 72 to 81; Tables 9 and 10).
seed 003: C.Y. Huang, "Vehicle Crash Dynamics", sections 7.2 (two-degree-of-freedom occupant model,
    eqs. 7.1 to 7.4), 7.3 (preloaded restraint, ridedown efficiency, eqs. 7.5 to 7.11; Tables 7.3, 7.4)
    and chapter 4 (crash pulses: half-sine, haversine, square, triangular, tipped equivalent square wave).
SAE J211-1, "Instrumentation for Impact Test", channel frequency class filters.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from invrecon.models.geometry import safe_divide, safe_sqrt
from invrecon.units import FOOT, POUND_FORCE, STANDARD_GRAVITY
from invrecon.vehicle import pytree

_TINY = 1e-12

# --------------------------------------------------------------------------------------------------
# Criteria constants (seed 000, section 6)


class OccupantRiskValues(NamedTuple):
    """A pair of NCHRP 230 occupant risk values.

    Attributes
    ----------
    impact_velocity : [m/s] occupant impact velocity (the flail-space delta-V).
    ridedown_acceleration : [m/s^2] highest 10 ms average vehicle acceleration after occupant impact.
    """

    impact_velocity: float
    ridedown_acceleration: float


LONGITUDINAL_FLAIL_DISTANCE = 2.0 * FOOT
"""NCHRP 230 nominal longitudinal flail distance [m] (2 ft; seed 000, section 6b)."""
LATERAL_FLAIL_DISTANCE = 1.0 * FOOT
"""NCHRP 230 nominal lateral flail distance [m] (1 ft; seed 000, section 6b)."""
RIDEDOWN_WINDOW = 0.010
"""NCHRP 230 ridedown averaging window [s] (10 ms; seed 000, section 6b)."""

NCHRP230_LONGITUDINAL_LIMIT = OccupantRiskValues(40.0 * FOOT, 20.0 * STANDARD_GRAVITY)
"""NCHRP 230 limiting values, longitudinal: 40 ft/s and 20 g (seed 000, section 6b)."""
NCHRP230_LATERAL_LIMIT = OccupantRiskValues(30.0 * FOOT, 20.0 * STANDARD_GRAVITY)
"""NCHRP 230 limiting values, lateral: 30 ft/s and 20 g (seed 000, section 6b)."""

NCHRP230_DESIGN_SIGN_AND_LUMINAIRE_SUPPORTS = OccupantRiskValues(15.0 * FOOT, 15.0 * STANDARD_GRAVITY)
"""NCHRP 230 recommended design values, breakaway sign and luminaire supports, longitudinal:
15 ft/s and 15 g (seed 000, Table 9)."""
NCHRP230_DESIGN_TIMBER_UTILITY_POLES = OccupantRiskValues(30.0 * FOOT, 15.0 * STANDARD_GRAVITY)
"""NCHRP 230 recommended design values, breakaway timber utility poles, longitudinal: 30 ft/s and
15 g (seed 000, Table 9)."""
NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES = OccupantRiskValues(30.0 * FOOT, 15.0 * STANDARD_GRAVITY)
"""NCHRP 230 recommended design values, vehicle deceleration devices (attenuators), longitudinal:
30 ft/s and 15 g. Seed 000, Table 9 prints a ridedown of 30, above the 20 g limit; the text of section
8 ("below the NCHRP recommended level of 15 G") and every pass/fail of its Tables 12 and 16 use 15 g."""
NCHRP230_DESIGN_REDIRECTIONAL_BARRIERS = OccupantRiskValues(30.0 * FOOT, 15.0 * STANDARD_GRAVITY)
"""NCHRP 230 recommended design values, redirectional barriers, longitudinal: 30 ft/s and 15 g
(seed 000, Table 9)."""
NCHRP230_DESIGN_REDIRECTIONAL_BARRIERS_LATERAL = OccupantRiskValues(20.0 * FOOT, 15.0 * STANDARD_GRAVITY)
"""NCHRP 230 recommended design values, redirectional barriers, lateral: 20 ft/s and 15 g
(seed 000, Table 10)."""

HIC_LIMIT = 1000.0
"""FMVSS 208 head injury criterion limit [-] (seed 000, section 6a)."""
HIC15_WINDOW = 0.015
"""Longest HIC window of HIC15 [s]."""
HIC36_WINDOW = 0.036
"""Longest HIC window of HIC36 [s]."""
SEVERITY_INDEX_LIMIT = 1000.0
"""Limit of the chest Severity Index [-] (seed 000, section 6a)."""
CHEST_CLIP_DURATION = 0.003
"""Cumulative duration of the chest acceleration clip [s] (3 ms; seed 000, section 6a)."""
CHEST_ACCELERATION_LIMIT = 60.0 * STANDARD_GRAVITY
"""Limit of the 3 ms chest clip [m/s^2] (60 g; seed 000, section 6a)."""
FEMUR_FORCE_LIMIT = 2250.0 * POUND_FORCE
"""Limit of the upper-leg (femur) force [N] (2,250 lb; seed 000, section 6a)."""

CFC_CLASSES = (60, 180, 600, 1000)
"""SAE J211 channel frequency classes that :func:`cfc_filter` accepts."""
CFC_DESIGN_FACTOR = 2.0775
"""SAE J211 ratio of a CFC filter's design frequency [Hz] to its class number."""

PULSE_SHAPES = ("half-sine", "haversine", "square", "triangle", "tipped")
"""Crash pulse shapes of :func:`crash_pulse` and :func:`pulse_peak_acceleration`."""


# --------------------------------------------------------------------------------------------------
# Small helpers


def _power(value, exponent):
    """max(value, 0) ** exponent for exponent > 1, NaN-free in value and gradient."""
    positive = value > 0.0
    return jnp.where(positive, jnp.where(positive, value, 1.0) ** exponent, 0.0)


def _cumulative_trapezoid(values, time_step):
    """Running trapezoidal integral of samples at a fixed step, starting at 0."""
    values = jnp.asarray(values, dtype=float)
    increments = 0.5 * time_step * (values[1:] + values[:-1])
    return jnp.concatenate([jnp.zeros(1), jnp.cumsum(increments)])


def _bisect_increasing(function, target, lower, upper, iterations=80):
    """The t in [lower, upper] where an increasing ``function(t)`` reaches ``target`` (no gradient)."""

    def step(_, bounds):
        low, high = bounds
        middle = 0.5 * (low + high)
        below = function(middle) < target
        return jnp.where(below, middle, low), jnp.where(below, high, middle)

    low, high = jax.lax.fori_loop(0, iterations, step, (lower, upper))
    return jax.lax.stop_gradient(0.5 * (low + high))


def _integrate(derivative, initial, pulse, time_step):
    """RK4 states at every sample of ``pulse`` (linear between samples) from ``initial`` at t = 0."""
    middle = 0.5 * (pulse[1:] + pulse[:-1])

    def step(state, inputs):
        now, half, after = inputs
        k1 = derivative(state, now)
        k2 = derivative(state + 0.5 * time_step * k1, half)
        k3 = derivative(state + 0.5 * time_step * k2, half)
        k4 = derivative(state + time_step * k3, after)
        new = state + time_step / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return new, new

    _, states = jax.lax.scan(step, initial, (pulse[:-1], middle, pulse[1:]))
    return jnp.concatenate([initial[None, :], states])


def first_crossing(function, derivative, target, lower, upper):
    """Root of an increasing ``function(t) = target`` on [lower, upper], with its implicit gradient.

    Bisection (80 halvings) finds the root without a gradient; one Newton step from it restores the
    gradient of the implicit function theorem, ``dt/dp = -(df/dp) / f'(t)``.

    Parameters
    ----------
    function : callable, t -> value, increasing on [lower, upper].
    derivative : callable, t -> d function / dt, positive at the root.
    target : the value to reach.
    lower, upper : the bracket; when ``function(upper) < target`` the result is ``upper``.
    """
    root = _bisect_increasing(function, target, lower, upper)
    return root - safe_divide(function(root) - target, derivative(root))


# --------------------------------------------------------------------------------------------------
# Crash pulses (seed 003, chapter 4; seed 000, eq. 35)


def _inside(time, duration):
    return jnp.logical_and(time >= 0.0, time <= duration)


def half_sine_pulse(time, delta_v, duration):
    """Half-sine crash pulse: ``a(t) = A sin(pi t / T)`` on [0, T], ``A = pi dV / (2 T)``.

    Parameters
    ----------
    time : [s] times at which to evaluate the pulse.
    delta_v : [m/s] velocity change over the pulse, > 0.
    duration : [s] pulse duration T, > 0.

    Returns
    -------
    [m/s^2] the deceleration (positive), zero outside [0, T].

    Notes
    -----
    Seed 000, eqs. 35 and 36: ``F = F_max sin(pi t / T)``, ``F_max (2/pi) T = M dV``. Seed 000's
    "half cosine" pulse of section 6a (eq. 67) is the same shape centred on its peak.
    """
    peak = jnp.pi * delta_v / (2.0 * duration)
    return jnp.where(_inside(time, duration), peak * jnp.sin(jnp.pi * time / duration), 0.0)


def haversine_pulse(time, delta_v, duration):
    """Haversine crash pulse: ``a(t) = A sin^2(pi t / T)`` on [0, T], ``A = 2 dV / T``.

    Parameters and returns as :func:`half_sine_pulse` (seed 003, chapter 4).
    """
    peak = 2.0 * delta_v / duration
    return jnp.where(_inside(time, duration), peak * jnp.sin(jnp.pi * time / duration) ** 2, 0.0)


def square_pulse(time, delta_v, duration):
    """Square crash pulse (constant deceleration): ``a = dV / T`` on [0, T].

    Parameters and returns as :func:`half_sine_pulse` (seed 000, eqs. 1 to 5).
    """
    return jnp.where(_inside(time, duration), delta_v / duration, 0.0)


def triangular_pulse(time, delta_v, duration, peak_fraction=0.5):
    """Triangular crash pulse rising linearly to ``A = 2 dV / T`` at ``peak_fraction * T``, then falling.

    Parameters
    ----------
    time, delta_v, duration : as :func:`half_sine_pulse`.
    peak_fraction : [-] time of the peak as a fraction of T, in (0, 1); 0.5 is symmetric.

    Returns
    -------
    [m/s^2] the deceleration (positive), zero outside [0, T].
    """
    peak = 2.0 * delta_v / duration
    peak_time = peak_fraction * duration
    rising = time / jnp.maximum(peak_time, _TINY)
    falling = (duration - time) / jnp.maximum(duration - peak_time, _TINY)
    shape = jnp.where(time <= peak_time, rising, falling)
    return jnp.where(_inside(time, duration), peak * shape, 0.0)


def tipped_square_wave_levels(delta_v, duration, dynamic_crush):
    """Start and end levels ``(A0, A1)`` [m/s^2] of the tipped equivalent square wave (TESW).

    The TESW is the linear pulse with the delta-V and the dynamic crush of the actual pulse, over its
    duration (seed 003, chapter 4 and section 7.3.3). For a vehicle that ends at rest the crush is
    ``C = dV t_c`` with ``t_c`` the pulse's centroid time, and

    .. math:: A_0 + A_1 = \\frac{2 dV}{T}, \\quad \\frac{t_c}{T} = \\frac{A_0 + 2 A_1}{3 (A_0 + A_1)},

    so ``A1 = (2 dV / T)(3 t_c / T - 1)`` and ``A0 = (2 dV / T)(2 - 3 t_c / T)``; ``t_c = T/2`` (a crush
    of ``dV T / 2``) is the square wave. Both levels are non-negative for ``T/3 <= t_c <= 2T/3``.

    Parameters
    ----------
    delta_v : [m/s] velocity change, > 0.
    duration : [s] T, > 0.
    dynamic_crush : [m] the vehicle's maximum (dynamic) crush, in [dV T / 3, 2 dV T / 3].
    """
    mean = 2.0 * delta_v / duration
    centroid_fraction = dynamic_crush / (delta_v * duration)
    return mean * (2.0 - 3.0 * centroid_fraction), mean * (3.0 * centroid_fraction - 1.0)


def tipped_square_wave_pulse(time, delta_v, duration, dynamic_crush):
    """Tipped equivalent square wave: linear from ``A0`` at t = 0 to ``A1`` at t = T.

    Parameters
    ----------
    time, delta_v, duration : as :func:`half_sine_pulse`.
    dynamic_crush : [m] see :func:`tipped_square_wave_levels`.

    Returns
    -------
    [m/s^2] the deceleration, zero outside [0, T].
    """
    start, end = tipped_square_wave_levels(delta_v, duration, dynamic_crush)
    return jnp.where(_inside(time, duration), start + (end - start) * time / duration, 0.0)


def pulse_peak_acceleration(shape: str, delta_v, duration, dynamic_crush=None):
    """Peak deceleration [m/s^2] of a pulse of ``shape`` (one of :data:`PULSE_SHAPES`).

    half-sine ``pi dV / (2T)``; haversine and triangle ``2 dV / T``; square ``dV / T``; tipped
    ``max(A0, A1)`` of :func:`tipped_square_wave_levels` (needs ``dynamic_crush``).
    """
    if shape == "half-sine":
        return jnp.pi * delta_v / (2.0 * duration)
    if shape in ("haversine", "triangle"):
        return 2.0 * delta_v / duration
    if shape == "square":
        return delta_v / duration
    if shape == "tipped":
        if dynamic_crush is None:
            raise TypeError("the tipped pulse needs dynamic_crush")
        return jnp.maximum(*tipped_square_wave_levels(delta_v, duration, dynamic_crush))
    raise ValueError(f"pulse shape {shape!r} is unknown: use one of {', '.join(PULSE_SHAPES)}")


def crash_pulse(shape: str, time, delta_v, duration, dynamic_crush=None):
    """Deceleration [m/s^2] at ``time`` of a pulse of ``shape`` (one of :data:`PULSE_SHAPES`).

    ``shape`` is a Python string (static); ``dynamic_crush`` [m] is needed by the tipped pulse only.
    """
    if shape == "half-sine":
        return half_sine_pulse(time, delta_v, duration)
    if shape == "haversine":
        return haversine_pulse(time, delta_v, duration)
    if shape == "square":
        return square_pulse(time, delta_v, duration)
    if shape == "triangle":
        return triangular_pulse(time, delta_v, duration)
    if shape == "tipped":
        if dynamic_crush is None:
            raise TypeError("the tipped pulse needs dynamic_crush")
        return tipped_square_wave_pulse(time, delta_v, duration, dynamic_crush)
    raise ValueError(f"pulse shape {shape!r} is unknown: use one of {', '.join(PULSE_SHAPES)}")


# --------------------------------------------------------------------------------------------------
# Flail space (NCHRP 230; seed 000, eqs. 72 to 80)


@pytree
class OccupantRisk:
    """NCHRP 230 occupant risk of one direction.

    Attributes
    ----------
    impact_velocity : [m/s] occupant impact velocity (the flail-space delta-V), >= 0.
    impact_time : [s] time at which the occupant strikes the interior (``inf`` if never).
    ridedown_acceleration : [m/s^2] highest 10 ms average of the vehicle acceleration after impact, >= 0.
    within_record : [bool] the occupant strikes before the record ends; if not, it strikes later at
        the relative velocity of the end of the record (the vehicle no longer accelerates).
    """

    impact_velocity: Array
    impact_time: Array
    ridedown_acceleration: Array
    within_record: Array


class OccupantImpact(NamedTuple):
    """Result of :func:`occupant_impact` and :func:`flail_space_constant_deceleration`.

    Attributes
    ----------
    impact_velocity : [m/s] occupant impact velocity, >= 0.
    impact_time : [s] occupant impact time (``inf`` if never).
    within_record : [bool] the occupant strikes before the record (or pulse) ends.
    """

    impact_velocity: Array
    impact_time: Array
    within_record: Array


def flail_space_constant_deceleration(
    deceleration, flail_distance=LONGITUDINAL_FLAIL_DISTANCE
) -> OccupantImpact:
    """Occupant impact velocity and time under a constant deceleration that lasts long enough.

    Parameters
    ----------
    deceleration : [m/s^2] the vehicle's constant deceleration, > 0.
    flail_distance : [m] D0, > 0.

    Returns
    -------
    OccupantImpact (``within_record`` is True: the deceleration is taken to last).

    Notes
    -----
    Seed 000, eq. 78: ``D0 = 0.5 a t^2``; eq. 79: ``T_i = sqrt(2 D0 / a)``; the impact velocity is
    ``V_i = a T_i = sqrt(2 a D0)`` (eq. 119; eq. 80 prints ``V_i = 2 g T_i``, which does not give the
    quoted 40 ft/s at 12 g; ``a T_i`` does). 12 g over 2 ft gives 39.3 ft/s and 14 g over 1 ft
    30.0 ft/s (seed 000, Figure 37).
    """
    time = safe_sqrt(2.0 * flail_distance / jnp.maximum(deceleration, _TINY))
    return OccupantImpact(deceleration * time, time, jnp.ones_like(time, dtype=bool))


def _quadratic_crossing(offset, velocity, acceleration):
    """Smallest tau >= 0 with ``velocity tau + acceleration tau^2 / 2 = offset`` (offset >= 0)."""
    discriminant = velocity**2 + 2.0 * acceleration * offset
    return safe_divide(2.0 * offset, velocity + safe_sqrt(discriminant))


def _after_record(distance, velocity, flail_distance, end_time):
    """Impact time and speed after the record: the occupant keeps the last relative velocity."""
    speed = jnp.abs(velocity)
    remaining = flail_distance - jnp.sign(velocity) * distance
    moving = speed > _TINY
    time = jnp.where(moving, end_time + remaining / jnp.where(moving, speed, 1.0), jnp.inf)
    return time, speed


def occupant_impact(acceleration, time_step, flail_distance=LONGITUDINAL_FLAIL_DISTANCE) -> OccupantImpact:
    """Flail-space occupant impact velocity and time from a sampled acceleration component.

    Parameters
    ----------
    acceleration : [m/s^2] shape (n,), the vehicle acceleration along one axis (SAE x or y), sampled
        at ``time_step`` from t = 0.
    time_step : [s] sampling step, > 0.
    flail_distance : [m] D0, > 0 (:data:`LONGITUDINAL_FLAIL_DISTANCE` or :data:`LATERAL_FLAIL_DISTANCE`).

    Returns
    -------
    OccupantImpact

    Notes
    -----
    Seed 000, eqs. 72 and 73: the occupant's velocity and displacement relative to the vehicle are

    .. math:: V_i(t) = -\\int_0^t a\\,dt^*, \\qquad D(t) = D_0 - \\int_0^t V_i\\,dt^*,

    and the occupant strikes when ``D = 0``. Both integrals are trapezoidal; inside the step of the
    crossing the relative acceleration is taken as constant, which makes the result exact for
    piecewise-constant pulses sampled on their breakpoints. If the record ends first, the occupant
    strikes later at the last relative velocity (seed 000, section 9: the delta-V then equals the
    vehicle's velocity change).
    """
    acceleration = jnp.asarray(acceleration, dtype=float)
    relative_velocity = -_cumulative_trapezoid(acceleration, time_step)
    relative_distance = _cumulative_trapezoid(relative_velocity, time_step)
    reached = jnp.abs(relative_distance) >= flail_distance
    within = jnp.any(reached)
    k = jnp.maximum(jnp.argmax(reached), 1)
    sign = jnp.sign(relative_distance[k])
    step_acceleration = (relative_velocity[k] - relative_velocity[k - 1]) / time_step
    tau = _quadratic_crossing(
        flail_distance - sign * relative_distance[k - 1],
        sign * relative_velocity[k - 1],
        sign * step_acceleration,
    )
    tau = jnp.clip(tau, 0.0, time_step)
    inside_time = (k - 1) * time_step + tau
    inside_speed = jnp.abs(relative_velocity[k - 1] + step_acceleration * tau)
    end_time = (acceleration.shape[0] - 1) * time_step
    after_time, after_speed = _after_record(
        relative_distance[-1], relative_velocity[-1], flail_distance, end_time
    )
    return OccupantImpact(
        impact_velocity=jnp.where(within, inside_speed, after_speed),
        impact_time=jnp.where(within, inside_time, after_time),
        within_record=within,
    )


def occupant_impact_velocity(acceleration, time_step, flail_distance=LONGITUDINAL_FLAIL_DISTANCE):
    """Flail-space occupant impact velocity [m/s] (the NCHRP 230 delta-V); see :func:`occupant_impact`."""
    return occupant_impact(acceleration, time_step, flail_distance).impact_velocity


def _sampled_velocity_change(acceleration, time_step, times):
    """Integral of the acceleration from 0 to ``times``, linear between samples, zero after the end."""
    n = acceleration.shape[0]
    integral = _cumulative_trapezoid(acceleration, time_step)
    clipped = jnp.clip(times, 0.0, (n - 1) * time_step)
    k = jnp.clip(jnp.floor(clipped / time_step).astype(int), 0, n - 2)
    tau = clipped - k * time_step
    slope = (acceleration[k + 1] - acceleration[k]) / time_step
    return integral[k] + acceleration[k] * tau + 0.5 * slope * tau**2


def ridedown_acceleration(acceleration, time_step, impact_time, window=RIDEDOWN_WINDOW):
    """Highest ``window`` average of the vehicle acceleration after occupant impact [m/s^2].

    Parameters
    ----------
    acceleration : [m/s^2] shape (n,), sampled at ``time_step`` from t = 0.
    time_step : [s] > 0.
    impact_time : [s] occupant impact time (``inf``: no impact, the result is 0).
    window : [s] averaging window, 10 ms in NCHRP 230.

    Returns
    -------
    [m/s^2] ``max |v(s + w) - v(s)| / w`` over window starts s at the impact time and at every later
    sample (seed 000, section 6b and eq. 81; the acceleration is zero after the record).
    """
    acceleration = jnp.asarray(acceleration, dtype=float)
    n = acceleration.shape[0]
    sample_times = jnp.arange(n) * time_step
    starts = jnp.concatenate([jnp.atleast_1d(impact_time), jnp.maximum(sample_times, impact_time)])
    change = _sampled_velocity_change(acceleration, time_step, starts + window)
    change = change - _sampled_velocity_change(acceleration, time_step, starts)
    return jnp.max(jnp.abs(change)) / window


def occupant_risk(
    acceleration, time_step, flail_distance=LONGITUDINAL_FLAIL_DISTANCE, window=RIDEDOWN_WINDOW
) -> OccupantRisk:
    """NCHRP 230 occupant impact velocity and ridedown acceleration of one sampled component.

    Filter the record first (NCHRP 230: SAE J211 class 180, :func:`cfc_filter`). See
    :func:`occupant_impact` and :func:`ridedown_acceleration` for the parameters and equations.
    """
    velocity, time, within = occupant_impact(acceleration, time_step, flail_distance)
    ridedown = ridedown_acceleration(acceleration, time_step, time, window)
    return OccupantRisk(
        impact_velocity=velocity, impact_time=time, ridedown_acceleration=ridedown, within_record=within
    )


def occupant_risk_piecewise_constant(
    decelerations, durations, flail_distance=LONGITUDINAL_FLAIL_DISTANCE, window=RIDEDOWN_WINDOW
) -> OccupantRisk:
    """NCHRP 230 occupant risk, in closed form, of a piecewise-constant deceleration history.

    Parameters
    ----------
    decelerations : [m/s^2] shape (k,), the constant vehicle deceleration of each segment (0 for a
        coasting gap).
    durations : [s] shape (k,), each segment's duration, >= 0; the segments follow each other from 0.
    flail_distance : [m] D0, > 0.
    window : [s] ridedown averaging window.

    Returns
    -------
    OccupantRisk

    Notes
    -----
    Within a segment of deceleration ``a`` the occupant's relative velocity grows by ``a tau`` and
    its relative displacement by ``u tau + a tau^2 / 2`` (seed 000, eqs. 72 to 78); the crossing of
    D0 is the root of that quadratic. The window average is piecewise linear in its start, so its
    maximum after impact lies at the impact time, at a segment boundary, or a window before one.
    """
    decelerations = jnp.asarray(decelerations, dtype=float)
    durations = jnp.asarray(durations, dtype=float)
    ends = jnp.cumsum(durations)
    starts = ends - durations
    velocity_at_end = jnp.cumsum(decelerations * durations)
    velocity_at_start = velocity_at_end - decelerations * durations
    distance_at_end = jnp.cumsum(velocity_at_start * durations + 0.5 * decelerations * durations**2)
    distance_at_start = distance_at_end - velocity_at_start * durations - 0.5 * decelerations * durations**2
    reached = distance_at_end >= flail_distance
    within = jnp.any(reached)
    i = jnp.argmax(reached)
    tau = _quadratic_crossing(flail_distance - distance_at_start[i], velocity_at_start[i], decelerations[i])
    tau = jnp.clip(tau, 0.0, durations[i])
    after_time, after_speed = _after_record(
        distance_at_end[-1], velocity_at_end[-1], flail_distance, ends[-1]
    )
    impact_time = jnp.where(within, starts[i] + tau, after_time)
    impact_velocity = jnp.where(within, velocity_at_start[i] + decelerations[i] * tau, after_speed)

    def slowing(times):
        overlap = jnp.clip(times[:, None] - starts[None, :], 0.0, durations[None, :])
        return jnp.sum(decelerations[None, :] * overlap, axis=1)

    boundaries = jnp.concatenate([starts, ends[-1:]])
    candidates = jnp.concatenate([jnp.atleast_1d(impact_time), boundaries, boundaries - window])
    candidates = jnp.where(jnp.isfinite(impact_time), jnp.maximum(candidates, impact_time), ends[-1])
    average = (slowing(candidates + window) - slowing(candidates)) / window
    average = jnp.where(candidates < ends[-1], average, 0.0)
    return OccupantRisk(
        impact_velocity=impact_velocity,
        impact_time=impact_time,
        ridedown_acceleration=jnp.max(jnp.abs(average)),
        within_record=within,
    )


def square_pulse_occupant_risk(
    delta_v, duration, flail_distance=LONGITUDINAL_FLAIL_DISTANCE, window=RIDEDOWN_WINDOW
) -> OccupantRisk:
    """NCHRP 230 occupant risk of a square pulse (constant deceleration ``dV / T`` for T), closed form.

    The occupant strikes at ``sqrt(2 a D0)`` after ``sqrt(2 D0 / a)`` if that is within the pulse
    (seed 000, eqs. 79, 80, 119, 120), otherwise at the full delta-V after ``T/2 + D0/dV``; the ridedown
    is ``a`` when at least one window of the pulse remains after impact, and proportionally less
    otherwise. Parameters as :func:`occupant_risk_piecewise_constant` with one segment.
    """
    return occupant_risk_piecewise_constant(
        jnp.atleast_1d(delta_v / duration), jnp.atleast_1d(duration), flail_distance, window
    )


def moving_average_gain(frequency, window=RIDEDOWN_WINDOW):
    """Amplitude gain [-] of a moving average of length ``window`` [s] at ``frequency`` [Hz].

    Seed 000, eq. 81: ``sin(pi f T) / (pi f T)``; the 10 ms ridedown average passes 0.707 at 44 Hz.
    """
    return jnp.sinc(frequency * window)


# --------------------------------------------------------------------------------------------------
# Head Injury Criterion, Severity Index, chest clip (seed 000, eqs. 64 to 71)


@pytree
class HeadInjury:
    """Result of :func:`head_injury_criterion`.

    Attributes
    ----------
    value : [-] HIC, the maximum over the windows considered.
    start_time, end_time : [s] the window t1, t2 that gives it.
    """

    value: Array
    start_time: Array
    end_time: Array


def resultant_acceleration(components):
    """Resultant [m/s^2] of acceleration components along the last axis (seed 000, eq. 64).

    Written ``sqrt(A_x + A_y + A_z)`` in the OCR; the resultant is ``sqrt(A_x^2 + A_y^2 + A_z^2)``.
    The gradient is finite where the resultant is zero.
    """
    return safe_sqrt(jnp.sum(jnp.asarray(components, dtype=float) ** 2, axis=-1))


def _hic(velocity_change, window_time):
    """HIC of windows with the given velocity change [m/s] and duration [s]."""
    average = velocity_change / (STANDARD_GRAVITY * jnp.maximum(window_time, _TINY))
    return _power(average, 2.5) * window_time


def _window_samples(time_step: float, max_window: float | None, n: int) -> int:
    """Number of samples in the longest window (static)."""
    if max_window is None:
        return n - 1
    return max(1, min(n - 1, math.floor(float(max_window) / float(time_step) + 1e-9)))


def head_injury_criterion(acceleration, time_step: float, max_window: float | None = None) -> HeadInjury:
    """HIC: the largest ``[avg A]^2.5 (t2 - t1)`` over all sample windows up to ``max_window`` long.

    Parameters
    ----------
    acceleration : [m/s^2] shape (n,), the head's resultant acceleration (:func:`resultant_acceleration`),
        sampled at ``time_step`` from t = 0.
    time_step : [s] sampling step, a Python number (it fixes the number of windows).
    max_window : [s] longest window, a Python number (:data:`HIC15_WINDOW`, :data:`HIC36_WINDOW`), or
        None for every window of the record (``O(n^2)``: for short records).

    Returns
    -------
    HeadInjury

    Notes
    -----
    Seed 000, eq. 65, A in g:

    .. math:: HIC = \\max_{t_1, t_2} \\left[ \\frac{1}{t_2 - t_1} \\int_{t_1}^{t_2} A\\,dt \\right]^{2.5}
        (t_2 - t_1)

    with the integral trapezoidal between samples. For a window of ``L`` steps the HIC increases with
    the window's velocity change, so the best window of that length is the one of largest change:
    the maximum over all pairs is the maximum over ``L`` of the HIC of the largest change of each
    length. That takes ``O(n L_max)`` additions and only ``L_max`` powers, instead of the ``n L_max``
    powers of trying every pair, and it is exact: it considers every pair. The result is
    differentiable in the acceleration (almost everywhere: where the best window does not change).
    """
    acceleration = jnp.asarray(acceleration, dtype=float)
    n = acceleration.shape[0]
    longest = _window_samples(time_step, max_window, n)
    integral = _cumulative_trapezoid(acceleration, time_step)
    padded = jnp.concatenate([integral, jnp.full(longest, -jnp.inf)])

    def change_of(length):
        return jax.lax.dynamic_slice(padded, (length,), (n,)) - integral

    def best_of_length(_, length):
        return None, jnp.max(change_of(length))

    lengths = jnp.arange(1, longest + 1)
    _, changes = jax.lax.scan(best_of_length, None, lengths)
    values = _hic(changes, lengths * time_step)
    best = jnp.argmax(values)
    start_time = jnp.argmax(change_of(lengths[best])) * time_step
    return HeadInjury(
        value=values[best], start_time=start_time, end_time=start_time + lengths[best] * time_step
    )


def head_injury_criterion_from_delta_v(delta_v, duration):
    """HIC of a window of velocity change ``delta_v`` [m/s] over ``duration`` [s] (seed 000, eq. 66).

    .. math:: HIC = \\frac{DV^{2.5}}{g^{2.5} DT^{1.5}}

    A HIC of 1000 is a velocity change of 32.2 ft/s in 10 ms.
    """
    return _power(delta_v / STANDARD_GRAVITY, 2.5) / duration**1.5


def half_sine_hic_factor(window_fraction):
    """F(b) of seed 000, eq. 67: the HIC of a half-cosine pulse over a centred window of b T, per A^2.5 T.

    .. math:: F(b) = \\left[\\frac{2}{\\pi} \\sin\\frac{\\pi b}{2}\\right]^{2.5} / b^{1.5}

    It peaks at 0.4146 for ``b = 0.670`` (:data:`HALF_SINE_HIC_WINDOW_FRACTION`); seed 000 reads
    ``b = 0.65`` and 0.41 off its Figure 35 (F is flat there: F(0.65) = 0.4142). The window holds
    ``sin(pi b / 2)`` of the pulse's delta-V: 0.85 at b = 0.65 (eq. 69), 0.87 at b = 0.670.
    """
    b = jnp.clip(window_fraction, _TINY, 1.0)
    return _power(2.0 / jnp.pi * jnp.sin(jnp.pi * b / 2.0), 2.5) / b**1.5


def _optimal_half_sine_window() -> float:
    """The b in (0, 1) where dF/db = 0: ``2.5 (pi/2) cot(pi b/2) = 1.5 / b`` (bisection)."""
    low, high = 0.1, 1.0
    for _ in range(100):
        b = 0.5 * (low + high)
        slope = 2.5 * (math.pi / 2.0) / math.tan(math.pi * b / 2.0) - 1.5 / b
        low, high = (b, high) if slope > 0.0 else (low, b)
    return 0.5 * (low + high)


HALF_SINE_HIC_WINDOW_FRACTION = _optimal_half_sine_window()
"""The window fraction b = 0.670 that maximises :func:`half_sine_hic_factor` (seed 000, Figure 35,
reads 0.65)."""


def half_sine_hic(peak, duration, max_window=None):
    """HIC of a half-sine (half-cosine) pulse of ``peak`` [m/s^2] and ``duration`` [s].

    ``HIC = (A/g)^2.5 T F(b)`` with b the optimal fraction 0.670 (seed 000, eq. 68: ``0.41 A^2.5 T``), or
    ``max_window / T`` when that is shorter [s].
    """
    b = HALF_SINE_HIC_WINDOW_FRACTION
    if max_window is not None:
        b = jnp.minimum(b, max_window / duration)
    return _power(peak / STANDARD_GRAVITY, 2.5) * duration * half_sine_hic_factor(b)


HALF_SINE_SEVERITY_INDEX_FACTOR = math.gamma(1.75) / (math.sqrt(math.pi) * math.gamma(2.25))
"""The integral of cos^2.5(pi s) over s in [-1/2, 1/2], 0.4577 (seed 000, eq. 71 prints 0.46)."""


def severity_index(acceleration, time_step):
    """Severity Index ``SI = integral of A^2.5 dt``, A the resultant acceleration in g (seed 000, eq. 70).

    Parameters
    ----------
    acceleration : [m/s^2] shape (n,), resultant chest (or head) acceleration, sampled at ``time_step``.
    time_step : [s] > 0.

    Returns
    -------
    [-] SI over the whole record (trapezoidal), compared with :data:`SEVERITY_INDEX_LIMIT`.
    """
    weighted = _power(jnp.abs(jnp.asarray(acceleration, dtype=float)) / STANDARD_GRAVITY, 2.5)
    return _cumulative_trapezoid(weighted, time_step)[-1]


def half_sine_severity_index(peak, duration):
    """SI of a half-sine pulse: ``(A/g)^2.5 T x 0.4577`` (seed 000, eq. 71: ``0.46 A^2.5 T``)."""
    return _power(peak / STANDARD_GRAVITY, 2.5) * duration * HALF_SINE_SEVERITY_INDEX_FACTOR


def chest_clip(acceleration, time_step: float, duration: float = CHEST_CLIP_DURATION):
    """The highest acceleration [m/s^2] exceeded for a cumulative ``duration`` (the 3 ms clip).

    Parameters
    ----------
    acceleration : [m/s^2] shape (n,), resultant chest acceleration, sampled at ``time_step``.
    time_step : [s] a Python number.
    duration : [s] cumulative duration, 3 ms (seed 000, section 6a), a Python number.

    Returns
    -------
    [m/s^2] the m-th largest sample, ``m = ceil(duration / time_step)``: each sample stands for one
    step, so the level is exceeded or reached for ``m`` steps, at least ``duration``.
    """
    acceleration = jnp.abs(jnp.asarray(acceleration, dtype=float))
    count = max(1, math.ceil(float(duration) / float(time_step) - 1e-9))
    count = min(count, acceleration.shape[0])
    return jnp.sort(acceleration)[acceleration.shape[0] - count]


def cfc_filter(signal, time_step: float, channel_class: int) -> np.ndarray:
    """SAE J211 channel frequency class filter (CFC 60, 180, 600, 1000): NumPy/SciPy, not JAX.

    This one runs in NumPy through :func:`scipy.signal.filtfilt` (it is applied to measured records
    before the criteria, not inside a differentiable model), so it does not work under ``jit`` or
    ``grad``.

    Parameters
    ----------
    signal : [any unit] shape (n,) or (..., n), sampled at ``time_step``, filtered along the last axis.
    time_step : [s] sampling step; the sampling rate must exceed ``4 x 2.0775 x CFC``.
    channel_class : one of :data:`CFC_CLASSES` (NCHRP 230 ridedown: 180; head: 1000; chest: 180).

    Returns
    -------
    numpy.ndarray, the filtered signal.

    Notes
    -----
    SAE J211: a two-pole Butterworth low-pass run forward and backward (four poles, no phase shift),
    design frequency ``w_d = 2 pi x 2.0775 x CFC``, prewarped ``w_a = tan(w_d T / 2)``:

    .. math::

        a_0 = \\frac{w_a^2}{1 + \\sqrt{2} w_a + w_a^2}, \\; a_1 = 2 a_0, \\; a_2 = a_0, \\;
        b_1 = \\frac{-2 (w_a^2 - 1)}{1 + \\sqrt{2} w_a + w_a^2}, \\;
        b_2 = \\frac{-1 + \\sqrt{2} w_a - w_a^2}{1 + \\sqrt{2} w_a + w_a^2},

        Y_t = a_0 X_t + a_1 X_{t-1} + a_2 X_{t-2} + b_1 Y_{t-1} + b_2 Y_{t-2}.

    The ends are padded by odd reflection (``filtfilt``'s default). CFC 180 passes 130 Hz almost
    unchanged and attenuates 300 Hz by about 30 % (seed 000, section 6b).
    """
    from scipy.signal import filtfilt

    validate_cfc(channel_class, time_step)
    design = 2.0 * math.pi * CFC_DESIGN_FACTOR * float(channel_class)
    wa = math.tan(design * float(time_step) / 2.0)
    denominator = 1.0 + math.sqrt(2.0) * wa + wa**2
    a0 = wa**2 / denominator
    b1 = -2.0 * (wa**2 - 1.0) / denominator
    b2 = (-1.0 + math.sqrt(2.0) * wa - wa**2) / denominator
    return filtfilt([a0, 2.0 * a0, a0], [1.0, -b1, -b2], np.asarray(signal, dtype=float), axis=-1)


# --------------------------------------------------------------------------------------------------
# Preloaded spring-mass (Kelvin) models and ridedown efficiency (seed 003, section 7.3)


@pytree
class PreloadedImpact:
    """Result of :func:`preloaded_spring_mass_impact`.

    Attributes
    ----------
    peak_acceleration : [m/s^2] the mass's peak deceleration.
    peak_time : [s] when it occurs.
    max_deflection : [m] the spring's largest deflection beyond its preloaded length.
    peak_force : [N] the largest restraint force (preload included).
    initial_acceleration : [m/s^2] the deceleration at t = 0, preload / mass.
    preload_deflection : [m] the precompression, preload / stiffness.
    """

    peak_acceleration: Array
    peak_time: Array
    max_deflection: Array
    peak_force: Array
    initial_acceleration: Array
    preload_deflection: Array


def preloaded_spring_mass_impact(mass, speed, stiffness, preload) -> PreloadedImpact:
    """A mass striking a linear spring precompressed to ``preload`` (Huang's component test).

    Parameters
    ----------
    mass : [kg] impactor (body block) mass, > 0.
    speed : [m/s] impact speed, > 0.
    stiffness : [N/m] restraint stiffness k, > 0.
    preload : [N] preload F0 >= 0 (a precompression ``delta0 = F0 / k``).

    Returns
    -------
    PreloadedImpact

    Notes
    -----
    Seed 003, eqs. 7.8 to 7.11: ``m x'' + k x = -F0`` with ``x(0) = 0``, ``x'(0) = v0`` is an impact
    (``v* = v0``) plus a constant excitation (``a* = F0/m``); with ``w = sqrt(k/m)``

    .. math::

        a(t) = \\frac{F_0}{m} \\cos wt + v_0 w \\sin wt, \\qquad
        a_{max} = \\sqrt{(F_0/m)^2 + (v_0 w)^2} \\text{ at } \\tan w t_g = \\frac{v_0 w m}{F_0},

    and the peak force and deflection follow the Pythagorean rule of eqs. 7.6 and 7.7,
    ``F'_m = sqrt(F0^2 + F_m^2)`` with ``F_m = v0 sqrt(m k)`` the peak without preload. For a 100 lb
    body block at 15 mph on 500 lb/in with 300 lb preload: 30.2 g at 33 ms (30 g without preload).
    """
    omega = jnp.sqrt(stiffness / mass)
    excitation = preload / mass
    impact = speed * omega
    peak = jnp.sqrt(excitation**2 + impact**2)
    peak_time = jnp.arctan2(impact, excitation) / omega
    peak_force = mass * peak
    return PreloadedImpact(
        peak_acceleration=peak,
        peak_time=peak_time,
        max_deflection=(peak_force - preload) / stiffness,
        peak_force=peak_force,
        initial_acceleration=excitation,
        preload_deflection=preload / stiffness,
    )


@pytree
class RestrainedOccupant:
    """Result of :func:`restrained_occupant`; arrays of shape (n,) are at the sample times.

    Attributes
    ----------
    relative_displacement : [m] (n,), occupant forward of its initial position in the vehicle.
    relative_velocity : [m/s] (n,).
    occupant_deceleration : [m/s^2] (n,), restraint force / mass.
    restraint_force : [N] (n,), >= 0.
    peak_deceleration : [m/s^2] largest occupant deceleration.
    peak_time : [s] when it occurs (at a sample).
    max_deflection : [m] largest relative displacement.
    max_deflection_time : [s] when it occurs (at a sample).
    occupant_energy : [J] E0 = 1/2 m v0^2, the occupant's initial kinetic energy (seed 003, eq. 7.5).
    restraint_energy : [J] E_rs, work of the restraint force on the relative motion up to the
        maximum deflection (the restraint's share).
    ridedown_energy : [J] E_rd, work of the restraint force on the vehicle's motion up to the maximum
        deflection (taken by riding down with the vehicle).
    ridedown_efficiency : [-] E_rd / E0 (seed 003, Table 7.4).
    """

    relative_displacement: Array
    relative_velocity: Array
    occupant_deceleration: Array
    restraint_force: Array
    peak_deceleration: Array
    peak_time: Array
    max_deflection: Array
    max_deflection_time: Array
    occupant_energy: Array
    restraint_energy: Array
    ridedown_energy: Array
    ridedown_efficiency: Array


def restraint_force(displacement, velocity, stiffness, damping=0.0, preload=0.0, slack=0.0):
    """Force [N] of a Kelvin restraint (spring and damper) with preload and slack, >= 0.

    ``F = max(F0 + k (d - s) + c d', 0)`` once the spring is engaged (``F0 + k (d - s) > 0``), else 0;
    ``d`` [m] is the occupant's forward displacement relative to the vehicle, ``d'`` [m/s] its rate,
    ``s`` [m] the slack, ``F0`` [N] the preload (seed 003, section 7.3, Figures 7.6 and 7.10).
    """
    spring = preload + stiffness * (displacement - slack)
    engaged = spring > 0.0
    return jnp.where(engaged, jnp.maximum(spring + damping * velocity, 0.0), 0.0)


def restrained_occupant(
    vehicle_deceleration,
    time_step,
    initial_speed,
    mass,
    stiffness,
    damping=0.0,
    preload=0.0,
    slack=0.0,
    initial_relative_velocity=0.0,
) -> RestrainedOccupant:
    """One-mass occupant on a Kelvin restraint in a decelerating vehicle, with ridedown efficiency.

    Parameters
    ----------
    vehicle_deceleration : [m/s^2] shape (n,), the vehicle's deceleration (positive slowing), sampled at
        ``time_step`` from t = 0 (e.g. a :func:`crash_pulse`).
    time_step : [s] > 0; the model is integrated by RK4 at this step, the pulse linear between samples.
    initial_speed : [m/s] v0 of vehicle and occupant at t = 0.
    mass : [kg] effective occupant mass (Huang: 100 lb of torso), > 0.
    stiffness : [N/m] restraint stiffness, > 0.
    damping : [N s/m] restraint damping, >= 0.
    preload : [N] pretensioner preload F0, >= 0 (acts from t = 0).
    slack : [m] restraint slack, >= 0.
    initial_relative_velocity : [m/s] occupant's speed relative to the vehicle at t = 0 (0 in a vehicle;
        the impact speed for a component test on a fixed restraint with ``vehicle_deceleration = 0``).

    Returns
    -------
    RestrainedOccupant

    Notes
    -----
    Seed 003, section 7.3.1: ``m d'' = m D(t) - F(d, d')`` with D the vehicle deceleration and F the
    restraint force of :func:`restraint_force`. The occupant's kinetic energy
    ``E0 = 1/2 m v0^2`` (eq. 7.5; 3 klb ft for 100 lb at 30 mph) is taken by the restraint,
    ``E_rs = integral F dd``, and by riding down with the vehicle, ``E_rd = integral F v_vehicle dt``;
    both are integrated up to the maximum relative displacement, and the ridedown efficiency is
    ``E_rd / E0`` (Table 7.4: 54 % with a 600 lb pretensioner, 46 % without, for Table 7.2's model).
    """
    pulse = jnp.asarray(vehicle_deceleration, dtype=float)

    def derivative(state, vehicle):
        d, v = state
        return jnp.stack([v, vehicle - restraint_force(d, v, stiffness, damping, preload, slack) / mass])

    initial = jnp.stack([jnp.zeros(()), jnp.asarray(initial_relative_velocity, dtype=float)])
    states = _integrate(derivative, initial, pulse, time_step)
    displacement, velocity = states[:, 0], states[:, 1]
    force = restraint_force(displacement, velocity, stiffness, damping, preload, slack)
    vehicle_speed = initial_speed - _cumulative_trapezoid(pulse, time_step)
    restraint_work = _cumulative_trapezoid(force * velocity, time_step)
    ridedown_work = _cumulative_trapezoid(force * vehicle_speed, time_step)
    deceleration = force / mass
    peak = jnp.argmax(deceleration)
    deepest = jnp.argmax(displacement)
    energy = 0.5 * mass * (initial_speed + initial_relative_velocity) ** 2
    return RestrainedOccupant(
        relative_displacement=displacement,
        relative_velocity=velocity,
        occupant_deceleration=deceleration,
        restraint_force=force,
        peak_deceleration=deceleration[peak],
        peak_time=peak * time_step,
        max_deflection=displacement[deepest],
        max_deflection_time=deepest * time_step,
        occupant_energy=energy,
        restraint_energy=restraint_work[deepest],
        ridedown_energy=ridedown_work[deepest],
        ridedown_efficiency=safe_divide(ridedown_work[deepest], energy),
    )


# --------------------------------------------------------------------------------------------------
# Two-degree-of-freedom occupant (seed 003, section 7.2.1)

SEAT_FRICTION_SPEED = 0.01
"""Sliding speed [m/s] over which the seat friction of :func:`two_dof_occupant` reaches its Coulomb
value (``tanh(v / 0.01 m/s)`` stands for ``sign(v)``, so that the model stays smooth)."""


@pytree
class SeatedOccupant:
    """Parameters of :func:`two_dof_occupant` (Huang's TWODOF model, seed 003, Fig. 7.1, Table 7.1).

    Attributes
    ----------
    hip_mass : [kg] M1, the lower mass, which translates along the seat.
    chest_mass : [kg] M2, the upper mass, which rotates about the hip (the link pivot).
    torso_length : [m] L, from the pivot to the chest mass.
    chest_inertia : [kg m^2] the chest's own moment of inertia about its centre (0: a point mass).
    lap_belt_stiffness : [N/m] K1, on the hip.
    lap_belt_slack : [m] hip travel before the lap belt engages.
    shoulder_belt_stiffness : [N/m] K2, horizontal, on the chest.
    shoulder_belt_slack : [m] chest travel before the shoulder belt engages.
    knee_stiffness : [N/m] lower panel (knee bolster) contact stiffness, on the hip.
    knee_gap : [m] hip travel before knee contact.
    upper_panel_stiffness : [N/m] upper panel (steering wheel, air bag) contact stiffness, on the chest.
    upper_panel_gap : [m] chest travel before contact.
    seat_friction : [-] friction coefficient between hip and seat (F0 of Table 7.1 is its force).
    """

    hip_mass: Array | float
    chest_mass: Array | float
    torso_length: Array | float
    chest_inertia: Array | float = 0.0
    lap_belt_stiffness: Array | float = 0.0
    lap_belt_slack: Array | float = 0.0
    shoulder_belt_stiffness: Array | float = 0.0
    shoulder_belt_slack: Array | float = 0.0
    knee_stiffness: Array | float = 0.0
    knee_gap: Array | float = 0.0
    upper_panel_stiffness: Array | float = 0.0
    upper_panel_gap: Array | float = 0.0
    seat_friction: Array | float = 0.0


@pytree
class TwoDofResponse:
    """Result of :func:`two_dof_occupant`; every field has shape (n,), at the sample times.

    Attributes
    ----------
    hip_displacement : [m] x1, the hip's forward travel relative to the vehicle.
    torso_angle : [rad] the torso's forward rotation from upright.
    chest_displacement : [m] the chest's forward travel relative to the vehicle, x1 + L sin(angle).
    hip_deceleration : [m/s^2] the hip's deceleration relative to the ground.
    chest_deceleration : [m/s^2] the chest's horizontal deceleration relative to the ground.
    lap_belt_force, shoulder_belt_force, knee_force, upper_panel_force : [N] contact forces, >= 0.
    """

    hip_displacement: Array
    torso_angle: Array
    chest_displacement: Array
    hip_deceleration: Array
    chest_deceleration: Array
    lap_belt_force: Array
    shoulder_belt_force: Array
    knee_force: Array
    upper_panel_force: Array


def _contact(stiffness, travel, gap):
    return stiffness * jnp.maximum(travel - gap, 0.0)


def _two_dof_forces(occupant: SeatedOccupant, hip, angle):
    chest = hip + occupant.torso_length * jnp.sin(angle)
    return (
        _contact(occupant.lap_belt_stiffness, hip, occupant.lap_belt_slack),
        _contact(occupant.shoulder_belt_stiffness, chest, occupant.shoulder_belt_slack),
        _contact(occupant.knee_stiffness, hip, occupant.knee_gap),
        _contact(occupant.upper_panel_stiffness, chest, occupant.upper_panel_gap),
    )


def _two_dof_accelerations(occupant: SeatedOccupant, state, vehicle):
    """(x1'', angle'') from Lagrange's equations (seed 003, eqs. 7.1 to 7.4), in the vehicle frame."""
    hip, angle, hip_rate, angle_rate = state
    m1, m2, length = occupant.hip_mass, occupant.chest_mass, occupant.torso_length
    lap, shoulder, knee, panel = _two_dof_forces(occupant, hip, angle)
    friction = (
        occupant.seat_friction * (m1 + m2) * STANDARD_GRAVITY * jnp.tanh(hip_rate / SEAT_FRICTION_SPEED)
    )
    cos, sin = jnp.cos(angle), jnp.sin(angle)
    chest_force = -(shoulder + panel)
    q_hip = (m1 + m2) * vehicle - lap - knee - friction + chest_force + m2 * length * sin * angle_rate**2
    q_angle = length * cos * (m2 * vehicle + chest_force) + m2 * STANDARD_GRAVITY * length * sin
    a11, a12, a22 = m1 + m2, m2 * length * cos, m2 * length**2 + occupant.chest_inertia
    determinant = a11 * a22 - a12**2
    return (a22 * q_hip - a12 * q_angle) / determinant, (a11 * q_angle - a12 * q_hip) / determinant


def two_dof_occupant(vehicle_deceleration, time_step, occupant: SeatedOccupant) -> TwoDofResponse:
    """Huang's two-degree-of-freedom occupant (hip translation, torso rotation) in a frontal crash.

    Parameters
    ----------
    vehicle_deceleration : [m/s^2] shape (n,), the compartment's deceleration (positive slowing),
        sampled at ``time_step`` from t = 0, when the occupant is upright and at rest in the vehicle.
    time_step : [s] > 0; RK4 at this step, the pulse linear between samples.
    occupant : SeatedOccupant

    Returns
    -------
    TwoDofResponse

    Notes
    -----
    Seed 003, section 7.2.1 (Fig. 7.1): the hip (M1) slides at x1 along the seat, the chest (M2) turns
    by ``theta`` about the hip at the radius L. In the vehicle frame each mass feels the inertial
    force ``M D(t)`` forward. With ``T = 1/2 (M1 + M2) x1'^2 + M2 L cos(theta) x1' theta' +
    1/2 (M2 L^2 + I2) theta'^2`` Lagrange's equations (eqs. 7.1 to 7.3) are

    .. math::

        \\begin{bmatrix} M_1 + M_2 & M_2 L \\cos\\theta \\\\ M_2 L \\cos\\theta & M_2 L^2 + I_2
        \\end{bmatrix} \\begin{bmatrix} \\ddot x_1 \\\\ \\ddot\\theta \\end{bmatrix} =
        \\begin{bmatrix} (M_1 + M_2) D - F_L - F_K - F_0 - F_S - F_U + M_2 L \\sin\\theta\\,\\dot\\theta^2
        \\\\ L \\cos\\theta (M_2 D - F_S - F_U) + M_2 g L \\sin\\theta \\end{bmatrix}

    solved in closed form (eq. 7.4). F_L, F_K act on the hip (lap belt, knee), F_S, F_U horizontally on
    the chest (shoulder belt, upper panel or air bag), F_0 is the seat friction. Vertical motion of the
    hip, belt geometry (D-ring, anchor angles) and chest deflection are left out.
    """
    pulse = jnp.asarray(vehicle_deceleration, dtype=float)

    def derivative(state, vehicle):
        hip_acceleration, angle_acceleration = _two_dof_accelerations(occupant, state, vehicle)
        return jnp.stack([state[2], state[3], hip_acceleration, angle_acceleration])

    states = _integrate(derivative, jnp.zeros(4), pulse, time_step)
    hip_accel, angle_accel = jax.vmap(lambda s, d: _two_dof_accelerations(occupant, s, d))(states, pulse)
    hip, angle, _, angle_rate = states.T
    length = occupant.torso_length
    chest_accel = hip_accel + length * (jnp.cos(angle) * angle_accel - jnp.sin(angle) * angle_rate**2)
    lap, shoulder, knee, panel = _two_dof_forces(occupant, hip, angle)
    return TwoDofResponse(
        hip_displacement=hip,
        torso_angle=angle,
        chest_displacement=hip + length * jnp.sin(angle),
        hip_deceleration=pulse - hip_accel,
        chest_deceleration=pulse - chest_accel,
        lap_belt_force=lap,
        shoulder_belt_force=shoulder,
        knee_force=knee,
        upper_panel_force=panel,
    )


# --------------------------------------------------------------------------------------------------
# Input checks (plain Python, before any JAX code)


def _quantity(number: float, unit: str) -> str:
    return f"{number:g} {unit}" if unit else f"{number:g}"


def _finite(value, name: str, unit: str) -> float:
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name} = {_quantity(number, unit)}: the value must be finite")
    return number


def validate_positive(value, name: str, unit: str, what: str) -> float:
    """Raise ValueError unless ``value`` is finite and > 0; return it as a float.

    ``what`` names the quantity in the message: ``"flail_distance = -0.1 m: the flail distance must
    be positive"``.
    """
    number = _finite(value, name, unit)
    if not number > 0.0:
        raise ValueError(f"{name} = {_quantity(number, unit)}: {what} must be positive")
    return number


def validate_non_negative(value, name: str, unit: str, what: str) -> float:
    """Raise ValueError unless ``value`` is finite and >= 0; return it as a float."""
    number = _finite(value, name, unit)
    if not number >= 0.0:
        raise ValueError(f"{name} = {_quantity(number, unit)}: {what} must not be negative")
    return number


def validate_flail_distance(flail_distance, field: str = "flail_distance") -> float:
    """Raise ValueError unless the flail distance [m] is positive."""
    return validate_positive(flail_distance, field, "m", "the flail distance")


def validate_pulse(delta_v, duration, field: str = "pulse") -> None:
    """Raise ValueError unless the pulse's delta-V [m/s] and duration [s] are positive."""
    validate_positive(delta_v, f"{field}.delta_v", "m/s", "the delta-V of a pulse")
    validate_positive(duration, f"{field}.duration", "s", "the duration of a pulse")


def validate_pulse_shape(shape: str, field: str = "pulse.shape") -> str:
    """Raise ValueError unless ``shape`` is one of :data:`PULSE_SHAPES`."""
    if shape not in PULSE_SHAPES:
        raise ValueError(f"{field} = {shape!r}: the pulse shape must be one of {', '.join(PULSE_SHAPES)}")
    return shape


def validate_tipped_pulse(delta_v, duration, dynamic_crush, field: str = "pulse") -> None:
    """Raise ValueError unless the TESW levels of :func:`tipped_square_wave_levels` are non-negative."""
    validate_pulse(delta_v, duration, field)
    crush = validate_positive(dynamic_crush, f"{field}.dynamic_crush", "m", "the dynamic crush")
    low, high = float(delta_v) * float(duration) / 3.0, 2.0 * float(delta_v) * float(duration) / 3.0
    if not low <= crush <= high:
        raise ValueError(
            f"{field}.dynamic_crush = {crush:g} m: the dynamic crush of a tipped pulse must lie between "
            f"dV T / 3 = {low:g} m and 2 dV T / 3 = {high:g} m (otherwise one end is negative)"
        )


def validate_peak_fraction(peak_fraction, field: str = "pulse.peak_fraction") -> float:
    """Raise ValueError unless the triangular pulse's peak fraction lies in (0, 1)."""
    number = _finite(peak_fraction, field, "")
    if not 0.0 < number < 1.0:
        raise ValueError(f"{field} = {number:g}: the time of the peak must lie inside the pulse, in (0, 1)")
    return number


def validate_sample_times(time, field: str = "time") -> float:
    """Raise ValueError unless ``time`` [s] increases at a constant step; return the step [s].

    The time-history functions take samples at a fixed step; a record with a time that does not
    increase, or with an uneven step (more than 1e-6 of the step), is refused.
    """
    times = np.asarray(time, dtype=float)
    if times.ndim != 1 or times.shape[0] < 2:
        raise ValueError(f"{field}: a time history needs at least two samples in a 1-D array")
    if not np.all(np.isfinite(times)):
        raise ValueError(f"{field}: every time must be finite")
    steps = np.diff(times)
    if not np.all(steps > 0.0):
        k = int(np.argmax(~(steps > 0.0)))
        raise ValueError(
            f"{field}[{k + 1}] = {times[k + 1]:g} s after {times[k]:g} s: the time of a pulse must increase"
        )
    step = float(np.mean(steps))
    if np.max(np.abs(steps - step)) > 1e-6 * step:
        raise ValueError(
            f"{field}: steps from {steps.min():g} s to {steps.max():g} s: the samples must be evenly spaced"
        )
    return step


def validate_time_history(acceleration, time_step, field: str = "acceleration") -> None:
    """Raise ValueError unless the record has >= 2 finite samples and the step [s] is positive."""
    validate_positive(time_step, "time_step", "s", "the sampling step")
    values = np.asarray(acceleration, dtype=float)
    if values.ndim != 1 or values.shape[0] < 2:
        raise ValueError(f"{field}: a time history needs at least two samples in a 1-D array")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{field}: every sample must be finite")


def validate_window(window, time_step, field: str = "window") -> float:
    """Raise ValueError unless an averaging or HIC window [s] is at least one sampling step."""
    length = validate_positive(window, field, "s", "a window")
    if length < float(time_step) * (1.0 - 1e-9):
        raise ValueError(
            f"{field} = {length:g} s: a window must be at least one sampling step ({float(time_step):g} s)"
        )
    return length


def validate_cfc(channel_class, time_step, field: str = "channel_class") -> None:
    """Raise ValueError unless ``channel_class`` is in :data:`CFC_CLASSES` and the sampling is fast enough."""
    if channel_class not in CFC_CLASSES:
        raise ValueError(
            f"{field} = {channel_class!r}: the channel frequency class must be one of "
            f"{', '.join(str(c) for c in CFC_CLASSES)}"
        )
    step = validate_positive(time_step, "time_step", "s", "the sampling step")
    slowest = 4.0 * CFC_DESIGN_FACTOR * channel_class
    if 1.0 / step <= slowest:
        raise ValueError(
            f"time_step = {step:g} s: a CFC {channel_class} filter needs a sampling rate above "
            f"{slowest:g} Hz (4 x 2.0775 x CFC)"
        )


def validate_restraint(
    mass, stiffness, damping=0.0, preload=0.0, slack=0.0, field: str = "restraint"
) -> None:
    """Raise ValueError unless the mass [kg] and stiffness [N/m] are positive and the rest non-negative."""
    validate_positive(mass, f"{field}.mass", "kg", "the occupant mass")
    validate_positive(stiffness, f"{field}.stiffness", "N/m", "the restraint stiffness")
    validate_non_negative(damping, f"{field}.damping", "N*s/m", "the restraint damping")
    validate_non_negative(preload, f"{field}.preload", "N", "the preload")
    validate_non_negative(slack, f"{field}.slack", "m", "the slack")


def validate_seated_occupant(occupant: SeatedOccupant, field: str = "occupant") -> None:
    """Raise ValueError unless the masses and torso length are positive and the rest non-negative."""
    validate_positive(occupant.hip_mass, f"{field}.hip_mass", "kg", "the hip mass")
    validate_positive(occupant.chest_mass, f"{field}.chest_mass", "kg", "the chest mass")
    validate_positive(occupant.torso_length, f"{field}.torso_length", "m", "the torso length")
    for name, unit in (
        ("chest_inertia", "kg*m^2"),
        ("lap_belt_stiffness", "N/m"),
        ("lap_belt_slack", "m"),
        ("shoulder_belt_stiffness", "N/m"),
        ("shoulder_belt_slack", "m"),
        ("knee_stiffness", "N/m"),
        ("knee_gap", "m"),
        ("upper_panel_stiffness", "N/m"),
        ("upper_panel_gap", "m"),
        ("seat_friction", ""),
    ):
        validate_non_negative(
            getattr(occupant, name), f"{field}.{name}", unit, f"the {name.replace('_', ' ')}"
        )
