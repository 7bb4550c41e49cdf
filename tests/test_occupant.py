"""Tests of invrecon.models.occupant: published values, invariants, HIC against brute force, gradients,
jit/vmap, input errors."""

from __future__ import annotations

import itertools
import math
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invrecon.models.occupant import (
    HALF_SINE_HIC_WINDOW_FRACTION,
    HALF_SINE_SEVERITY_INDEX_FACTOR,
    HIC36_WINDOW,
    LATERAL_FLAIL_DISTANCE,
    LONGITUDINAL_FLAIL_DISTANCE,
    NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES,
    NCHRP230_LATERAL_LIMIT,
    NCHRP230_LONGITUDINAL_LIMIT,
    PULSE_SHAPES,
    SeatedOccupant,
    cfc_filter,
    chest_clip,
    crash_pulse,
    flail_space_constant_deceleration,
    half_sine_hic,
    half_sine_hic_factor,
    half_sine_pulse,
    half_sine_severity_index,
    head_injury_criterion,
    head_injury_criterion_from_delta_v,
    moving_average_gain,
    occupant_risk,
    occupant_risk_piecewise_constant,
    preloaded_spring_mass_impact,
    pulse_peak_acceleration,
    restrained_occupant,
    resultant_acceleration,
    severity_index,
    square_pulse,
    square_pulse_occupant_risk,
    tipped_square_wave_levels,
    tipped_square_wave_pulse,
    two_dof_occupant,
    validate_cfc,
    validate_flail_distance,
    validate_peak_fraction,
    validate_pulse,
    validate_pulse_shape,
    validate_restraint,
    validate_sample_times,
    validate_seated_occupant,
    validate_time_history,
    validate_tipped_pulse,
    validate_window,
)
from invrecon.units import FOOT, INCH, MPH, POUND_FORCE, STANDARD_GRAVITY

jax.config.update("jax_enable_x64", True)

G = STANDARD_GRAVITY
FT_LB = POUND_FORCE * FOOT  # J in one ft*lbf

# One compiled function per model, shared by the tests, which keep to a few record shapes: most use
# STEP and TIMES (1250 samples), so that each compiles once.
STEP = 2e-4
TIMES = jnp.arange(1250) * STEP
RISK = jax.jit(occupant_risk)
PIECEWISE = jax.jit(occupant_risk_piecewise_constant)
HIC = jax.jit(head_injury_criterion, static_argnums=(1, 2))
SI = jax.jit(severity_index)
RESTRAINED = jax.jit(restrained_occupant)
TWO_DOF = jax.jit(two_dof_occupant)
SQUARE = jax.jit(square_pulse_occupant_risk)


def weight(pounds):
    """Mass [kg] of a weight in lb."""
    return pounds * POUND_FORCE / G


def printed_close(value, printed, decimals, units=1.0):
    """|value - printed| within ``units`` of the last printed digit.

    One unit, not half: the seed's BASIC programs truncate as often as they round (Table 12 prints
    0.9 x 25.5 = 22.95 ft as 22.9), so a value one unit off in the last digit still agrees.
    """
    return abs(float(value) - printed) <= units * 10.0**-decimals * (1.0 + 1e-9)


# --------------------------------------------------------------------------------------------------
# 1. Published values


def test_flail_space_figure_37():
    # Seed 000, section 6b (Figure 37, eqs. 79 and 80): "For a flail distance 2-ft, an impact speed
    # of 40 ft/sec is predicted for an acceleration level of 12 G's. For a 1-ft flail distance, an
    # impact speed of 30 ft/sec is predicted for 14 G's." Read off a figure, the decelerations are
    # whole g: the deceleration that gives 40 ft/s over 2 ft must round to 12 g (it is 12.43 g), the
    # one that gives 30 ft/s over 1 ft to 14 g (13.99 g).
    speed = flail_space_constant_deceleration(12.0 * G, 2.0 * FOOT).impact_velocity
    assert abs(float(speed) / FOOT - 40.0) <= 1.0  # 39.30 ft/s
    speed = flail_space_constant_deceleration(14.0 * G, 1.0 * FOOT).impact_velocity
    assert abs(float(speed) / FOOT - 30.0) <= 0.5  # 30.01 ft/s
    for target, distance, g_level in ((40.0, 2.0, 12), (30.0, 1.0, 14)):
        needed = (target * FOOT) ** 2 / (2.0 * distance * FOOT) / G
        assert round(needed) == g_level


def test_flail_space_constants_and_limits():
    # Seed 000, section 6b: flail distances 2 ft and 1 ft; limits 40 ft/s longitudinal, 30 ft/s
    # lateral, 20 g ridedown; Table 9 design values for deceleration devices 30 ft/s (and 15 g, the
    # text of section 8).
    assert math.isclose(LONGITUDINAL_FLAIL_DISTANCE / FOOT, 2.0)
    assert math.isclose(LATERAL_FLAIL_DISTANCE / FOOT, 1.0)
    assert NCHRP230_LONGITUDINAL_LIMIT.impact_velocity / FOOT == pytest.approx(40.0)
    assert NCHRP230_LATERAL_LIMIT.impact_velocity / FOOT == pytest.approx(30.0)
    assert NCHRP230_LONGITUDINAL_LIMIT.ridedown_acceleration / G == pytest.approx(20.0)
    assert NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES.impact_velocity / FOOT == pytest.approx(30.0)


def test_attenuator_flail_equations_119_120():
    # Seed 000, eqs. 119 and 120: 5.24 g over 2 ft gives 25.96 ft/s at 0.154 s. The seed uses
    # g = 32.17 ft/s^2 here; with 32.174 the speed is 25.968, within one unit of the printed 0.01.
    speed, impact_time, _ = flail_space_constant_deceleration(5.24 * G, LONGITUDINAL_FLAIL_DISTANCE)
    assert printed_close(float(speed) / FOOT, 25.96, 2)
    assert printed_close(impact_time, 0.154, 3)


def test_hic_1000_is_32_2_ft_s_in_10_ms():
    # Seed 000, eq. 66 and section 6a: "A HIC of 1000 corresponds to a velocity change of 32.2 ft/sec
    # and a time duration of 10 milliseconds." 32.2 has three figures (+-0.05, 0.16 %), which is
    # +-0.4 % in HIC (the 2.5 power): 1002.0 is within it.
    hic = head_injury_criterion_from_delta_v(32.2 * FOOT, 0.010)
    assert float(hic) == pytest.approx(1000.0, rel=4e-3)
    # The same from a sampled square pulse (10 ms at 0.2 ms steps): exact on the sample grid.
    record = square_pulse(TIMES, 32.2 * FOOT, 0.010)
    result = HIC(record, STEP, HIC36_WINDOW)
    assert float(result.value) == pytest.approx(float(hic), rel=1e-9)
    assert float(result.end_time - result.start_time) == pytest.approx(0.010, abs=1e-12)


def test_half_cosine_factors():
    # Seed 000, eqs. 67 to 71 (Figure 35): F(b) peaks "at b = 0.65" with "0.41"; the window then holds
    # 0.85 of the delta-V (eq. 69); SI = 0.46 A^2.5 T (eq. 71). Printed to two decimals. The exact
    # maximum is F = 0.4146 at b = 0.670; F is flat there (F(0.65) = 0.4142), so a b read off the
    # figure as 0.65 is within 0.03 of it.
    assert printed_close(half_sine_hic_factor(HALF_SINE_HIC_WINDOW_FRACTION), 0.41, 2, units=0.5)
    assert printed_close(half_sine_hic_factor(0.65), 0.41, 2, units=0.5)
    assert abs(HALF_SINE_HIC_WINDOW_FRACTION - 0.65) < 0.03
    assert printed_close(math.sin(math.pi * 0.65 / 2.0), 0.85, 2, units=0.5)
    assert printed_close(HALF_SINE_SEVERITY_INDEX_FACTOR, 0.46, 2, units=0.5)


def test_half_sine_hic_and_si_of_sampled_pulse():
    # The closed forms (eqs. 68 and 71) against the sampled criteria of the same pulse; the
    # residual is the discretisation at 0.05 ms steps.
    step = 5e-5
    duration, delta_v = 0.020, 8.0
    times = jnp.arange(600) * step
    record = half_sine_pulse(times, delta_v, duration)
    peak = pulse_peak_acceleration("half-sine", delta_v, duration)
    assert float(HIC(record, step, None).value) == pytest.approx(
        float(half_sine_hic(peak, duration)), rel=2e-3
    )
    limited = HIC(record, step, 0.010)
    assert float(limited.value) == pytest.approx(float(half_sine_hic(peak, duration, 0.010)), rel=2e-3)
    assert float(SI(record, step)) == pytest.approx(float(half_sine_severity_index(peak, duration)), rel=1e-6)


def test_preloaded_component_test():
    # Seed 003, section 7.3.3 case study: 100 lb body block at 15 mph, 500 lb/in, 300 lb preload
    # (0.6 in): "the maximum resultant acceleration of 30.2 g occurs at 33 ms"; without preload
    # "a maximum acceleration of 30 g". Printed to 0.1 g and 1 ms (half a unit each).
    mass, speed, stiffness = weight(100.0), 15.0 * MPH, 500.0 * POUND_FORCE / INCH
    with_preload = preloaded_spring_mass_impact(mass, speed, stiffness, 300.0 * POUND_FORCE)
    assert printed_close(with_preload.peak_acceleration / G, 30.2, 1, units=0.5)  # 30.19 g
    assert printed_close(with_preload.peak_time * 1e3, 33.0, 0, units=0.5)  # 33.5 ms
    assert float(with_preload.preload_deflection) / INCH == pytest.approx(0.6)
    without = preloaded_spring_mass_impact(mass, speed, stiffness, 0.0)
    assert printed_close(without.peak_acceleration / G, 30.0, 0, units=0.5)  # 30.04 g
    # Eqs. 7.6 and 7.7, the Pythagorean rule: F'_m = sqrt(F0^2 + F_m^2).
    assert float(with_preload.peak_force) == pytest.approx(
        math.hypot(300.0 * POUND_FORCE, float(without.peak_force)), rel=1e-12
    )
    # The time-domain restraint model of the same test (fixed restraint, mass arriving at 15 mph).
    step = 1e-5
    simulated = restrained_occupant(
        jnp.zeros(6000),
        step,
        0.0,
        mass,
        stiffness,
        preload=300.0 * POUND_FORCE,
        initial_relative_velocity=speed,
    )
    assert float(simulated.peak_deceleration) == pytest.approx(
        float(with_preload.peak_acceleration), rel=1e-6
    )
    assert float(simulated.peak_time) == pytest.approx(float(with_preload.peak_time), abs=step)


def test_pretensioner_system_energy_and_initial_deceleration():
    # Seed 003, section 7.3.1 and eq. 7.5: a 100 lb effective torso in a 30 mph rigid barrier test has
    # E0 = 3 klb ft (printed to one figure; 3.009 klb ft); a 600 lb preload gives "an initial
    # deceleration of 6 g at time zero".
    pulse = half_sine_pulse(TIMES, 30.0 * MPH, 0.1)
    result = RESTRAINED(
        pulse, STEP, 30.0 * MPH, weight(100.0), 1000.0 * POUND_FORCE / INCH, 0.0, 600.0 * POUND_FORCE
    )
    assert printed_close(result.occupant_energy / (1000.0 * FT_LB), 3.0, 0, units=0.5)
    assert float(result.occupant_energy) / FT_LB == pytest.approx(3008.6, abs=0.1)
    assert float(result.occupant_deceleration[0]) / G == pytest.approx(6.0, rel=1e-12)


def test_filters_of_section_6b():
    # Seed 000, section 6b: "A class 180 filter produces little or no attenuation of frequencies up to
    # 130 hertz ... At a frequency of 300 hertz, the attenuation is only 30 percent" (SAE J211: -3 dB
    # at 5/3 CFC); the 10 ms average is "a 44-hertz filter", the 50 ms one "a 8 hertz filter"
    # (0.707 points at 44.3 Hz and 8.86 Hz: the seed truncates the second).
    step = 1e-5
    times = np.arange(0.0, 0.4, step)
    middle = slice(len(times) // 4, 3 * len(times) // 4)

    def gain(channel_class, frequency):
        wave = np.sin(2.0 * np.pi * frequency * times)
        out = cfc_filter(wave, step, channel_class)
        return math.sqrt(np.mean(out[middle] ** 2) / np.mean(wave[middle] ** 2))

    assert gain(180, 130.0) > 0.98
    assert printed_close(1.0 - gain(180, 300.0), 0.30, 2, units=1.0)
    assert gain(60, 100.0) == pytest.approx(math.sqrt(0.5), abs=2e-3)
    assert gain(600, 1000.0) == pytest.approx(math.sqrt(0.5), abs=2e-3)
    assert float(moving_average_gain(44.3, 0.010)) == pytest.approx(math.sqrt(0.5), abs=2e-3)
    assert float(moving_average_gain(8.86, 0.050)) == pytest.approx(math.sqrt(0.5), abs=2e-3)


# --------------------------------------------------------------------------------------------------
# 2. HIC: the fast algorithm against brute force, and on a long record


def brute_force_hic(acceleration, step, max_window=None):
    a = np.asarray(acceleration) / G
    integral = np.concatenate([[0.0], np.cumsum(0.5 * step * (a[1:] + a[:-1]))])
    n = len(a)
    longest = n - 1 if max_window is None else math.floor(max_window / step + 1e-9)
    best = (0.0, 0, 0)
    for i, j in itertools.combinations(range(n), 2):
        if j - i > longest:
            continue
        duration = (j - i) * step
        average = (integral[j] - integral[i]) / duration
        value = max(average, 0.0) ** 2.5 * duration
        if value > best[0]:
            best = (value, i, j)
    return best


@pytest.mark.parametrize("seed, window", [(0, None), (1, None), (2, 0.015), (3, 0.004)])
def test_hic_equals_brute_force(seed, window):
    rng = np.random.default_rng(seed)
    step = 5e-4
    base = half_sine_pulse(np.arange(60) * step, 15.0, 0.02)
    record = np.abs(np.asarray(base) + rng.normal(scale=30.0, size=60))
    value, i, j = brute_force_hic(record, step, window)
    result = HIC(jnp.asarray(record), step, window)
    assert float(result.value) == pytest.approx(value, rel=1e-12)
    assert float(result.start_time) == pytest.approx(i * step, abs=1e-12)
    assert float(result.end_time) == pytest.approx(j * step, abs=1e-12)


def test_hic_long_record_is_fast():
    # 100,000 samples at 10 kHz (10 s) with a 36 ms window (360 window lengths), after compilation.
    step = 1e-4
    rng = np.random.default_rng(7)
    record = np.abs(rng.normal(scale=20.0 * G, size=100_000))
    pulse_start = 50_000
    record[pulse_start : pulse_start + 201] += np.asarray(half_sine_pulse(np.arange(201) * step, 15.0, 0.02))
    HIC(jnp.asarray(record), step, HIC36_WINDOW).value.block_until_ready()
    begin = time.perf_counter()
    result = HIC(jnp.asarray(record), step, HIC36_WINDOW)
    result.value.block_until_ready()
    elapsed = time.perf_counter() - begin
    assert elapsed < 1.0
    assert float(result.end_time - result.start_time) <= HIC36_WINDOW + 1e-12


# --------------------------------------------------------------------------------------------------
# 3. Invariants


@pytest.mark.parametrize("shape", PULSE_SHAPES)
def test_pulse_integrates_to_delta_v_and_peaks(shape):
    delta_v, duration = 11.0, 0.08
    crush = 0.55 * delta_v * duration  # a TESW rising towards its end
    step = 1e-5
    times = jnp.arange(0.0, duration + 10 * step, step)
    values = crash_pulse(shape, times, delta_v, duration, dynamic_crush=crush)
    integral = float(jnp.sum(0.5 * step * (values[1:] + values[:-1])))
    peak = float(pulse_peak_acceleration(shape, delta_v, duration, dynamic_crush=crush))
    # The square and tipped pulses jump at their ends: the trapezoid there is off by up to a step's
    # worth of the peak; the others are continuous.
    tolerance = peak * step if shape in ("square", "tipped") else 1e-6 * delta_v
    assert abs(integral - delta_v) <= tolerance
    assert float(jnp.max(values)) == pytest.approx(peak, rel=1e-6)


def test_tipped_square_wave_crush_and_square_limit():
    # A vehicle that ends at rest after a TESW has moved exactly the dynamic crush.
    delta_v, duration, crush = 12.0, 0.09, 0.6
    step = 1e-5
    times = jnp.arange(0.0, duration + step / 2, step)
    values = tipped_square_wave_pulse(times, delta_v, duration, crush)
    velocity = delta_v - jnp.concatenate([jnp.zeros(1), jnp.cumsum(0.5 * step * (values[1:] + values[:-1]))])
    travel = float(jnp.sum(0.5 * step * (velocity[1:] + velocity[:-1])))
    assert travel == pytest.approx(crush, rel=1e-6)
    start, end = tipped_square_wave_levels(delta_v, duration, 0.5 * delta_v * duration)
    assert float(start) == pytest.approx(delta_v / duration) and float(end) == pytest.approx(
        delta_v / duration
    )


def test_sampled_flail_space_equals_closed_form():
    # A piecewise-constant history with coasting gaps, sampled finely, against the closed form: the
    # sampled record ramps over one step at each jump, so they agree to O(step).
    step = 5e-5
    levels = np.array([60.0, 0.0, 120.0, 80.0, 0.0, 150.0])
    durations = np.array([0.03, 0.01, 0.04, 0.05, 0.02, 0.08])
    boundaries = np.cumsum(durations)
    times = np.arange(5000) * step
    segment = np.searchsorted(boundaries, times + 0.5 * step)
    record = np.where(segment < len(levels), levels[np.minimum(segment, len(levels) - 1)], 0.0)
    sampled = RISK(jnp.asarray(record), step)
    closed = PIECEWISE(levels, durations)
    assert float(sampled.impact_velocity) == pytest.approx(float(closed.impact_velocity), rel=1e-3)
    assert float(sampled.impact_time) == pytest.approx(float(closed.impact_time), abs=2 * step)
    assert float(sampled.ridedown_acceleration) == pytest.approx(
        float(closed.ridedown_acceleration), rel=1e-3
    )


def test_square_pulse_risk_matches_sampled_record():
    step = STEP
    for delta_v, duration in ((8.0, 0.1), (12.0, 0.12), (4.0, 0.03)):
        record = square_pulse(TIMES, delta_v, duration)
        sampled = RISK(record, step)
        closed = SQUARE(delta_v, duration)
        # The sampled square pulse ramps down over one step at its end, where a sample may fall on
        # either side of T: the sampled delta-V is off by up to a step's worth of the pulse.
        assert float(sampled.impact_velocity) == pytest.approx(
            float(closed.impact_velocity), rel=step / duration
        )
        assert float(sampled.impact_time) == pytest.approx(float(closed.impact_time), rel=step / duration)
        assert float(sampled.ridedown_acceleration) == pytest.approx(
            float(closed.ridedown_acceleration), abs=0.02 * delta_v / duration
        )


def test_short_pulse_occupant_strikes_after_it():
    # Seed 000, section 9: when the vehicle's contact ends before the occupant strikes, the delta-V is
    # the vehicle's velocity change and the ridedown is zero.
    record = half_sine_pulse(TIMES[:100], 3.0, 0.015)
    risk = RISK(record, STEP)
    assert not bool(risk.within_record)
    assert float(risk.impact_velocity) == pytest.approx(3.0, rel=1e-3)  # trapezoid at 0.2 ms steps
    assert float(risk.ridedown_acceleration) == 0.0
    closed = SQUARE(3.0, 0.015)
    assert float(closed.impact_velocity) == pytest.approx(3.0, rel=1e-12)
    assert float(closed.impact_time) == pytest.approx(
        0.015 / 2.0 + LONGITUDINAL_FLAIL_DISTANCE / 3.0, rel=1e-12
    )
    assert float(closed.ridedown_acceleration) == pytest.approx(0.0, abs=1e-9)


def test_sign_of_acceleration_does_not_matter():
    record = half_sine_pulse(TIMES, 10.0, 0.1)
    forward, backward = RISK(record, STEP), RISK(-record, STEP)
    assert float(forward.impact_velocity) == pytest.approx(float(backward.impact_velocity), rel=1e-12)
    assert float(forward.ridedown_acceleration) == pytest.approx(
        float(backward.ridedown_acceleration), rel=1e-12
    )


def test_chest_clip_and_resultant():
    step = 1e-4
    record = np.full(200, 10.0 * G)
    record[50:100] = 50.0 * G  # 5 ms at 50 g
    record[70:80] = 80.0 * G  # of which 1 ms at 80 g
    assert float(chest_clip(jnp.asarray(record), step)) == pytest.approx(50.0 * G)
    assert float(chest_clip(jnp.asarray(record), step, 0.001)) == pytest.approx(80.0 * G)
    assert float(resultant_acceleration(jnp.array([3.0, -4.0, 12.0]))) == pytest.approx(13.0)
    assert np.all(np.isfinite(jax.grad(resultant_acceleration)(jnp.zeros(3))))


def test_ridedown_energy_balance_and_pretensioner_effect():
    # Up to the largest deflection the occupant's kinetic energy went to the restraint, to riding down,
    # or remains with the common speed; a preload raises the ridedown efficiency (seed 003, Table 7.4).
    step = STEP
    pulse = half_sine_pulse(TIMES, 30.0 * MPH, 0.1)
    mass, stiffness = weight(100.0), 1000.0 * POUND_FORCE / INCH
    efficiencies = []
    for preload in (0.0, 600.0 * POUND_FORCE):
        r = RESTRAINED(pulse, step, 30.0 * MPH, mass, stiffness, 0.0, preload)
        k = round(float(r.max_deflection_time) / step)
        vehicle_speed = 30.0 * MPH - float(jnp.sum(0.5 * step * (pulse[1 : k + 1] + pulse[:k])))
        remaining = 0.5 * mass * (vehicle_speed + float(r.relative_velocity[k])) ** 2
        total = float(r.restraint_energy + r.ridedown_energy) + remaining
        assert total == pytest.approx(float(r.occupant_energy), rel=2e-3)
        efficiencies.append(float(r.ridedown_efficiency))
    assert efficiencies[1] > efficiencies[0]


def test_two_dof_free_flight_and_belted():
    step = STEP
    pulse = half_sine_pulse(TIMES, 30.0 * MPH, 0.1)
    free = TWO_DOF(pulse, step, SeatedOccupant(hip_mass=30.0, chest_mass=40.0, torso_length=0.6))
    # Unrestrained and without friction both masses fly free: the torso stays upright and the hip
    # moves by the double integral of the pulse.
    integral = np.cumsum(np.concatenate([[0.0], 0.5 * step * (pulse[1:] + pulse[:-1])]))
    travel = np.cumsum(np.concatenate([[0.0], 0.5 * step * (integral[1:] + integral[:-1])]))
    assert np.max(np.abs(np.asarray(free.hip_displacement) - travel)) < 1e-6
    assert np.max(np.abs(np.asarray(free.torso_angle))) < 1e-12
    assert np.max(np.abs(np.asarray(free.chest_deceleration))) < 1e-6
    belted = SeatedOccupant(
        hip_mass=30.0,
        chest_mass=40.0,
        torso_length=0.6,
        lap_belt_stiffness=1e5,
        shoulder_belt_stiffness=8e4,
        seat_friction=0.3,
    )
    response = TWO_DOF(pulse, step, belted)
    assert 0.0 < float(jnp.max(response.hip_displacement)) < float(travel[-1])
    assert float(jnp.max(response.torso_angle)) > 0.0  # the chest pitches forward over the lap belt
    assert float(jnp.max(response.shoulder_belt_force)) > 0.0


# --------------------------------------------------------------------------------------------------
# 4. jit, vmap, grad


def test_jit_and_vmap_equal_eager():
    # Eager against jit and vmap for the closed forms (eager JAX compiles op by op, so the long
    # time-history models are compared, batched against one at a time, under jit).
    delta_vs = jnp.array([6.0, 9.0, 13.0])
    durations = jnp.array([0.08, 0.1, 0.12])

    def closed_forms(delta_v, duration):
        square = square_pulse_occupant_risk(delta_v, duration)
        preloaded = preloaded_spring_mass_impact(45.0, delta_v, 8.8e4, 1000.0 * duration)
        return jnp.stack(
            [
                square.impact_velocity,
                square.impact_time,
                square.ridedown_acceleration,
                preloaded.peak_acceleration,
                preloaded.peak_time,
                crash_pulse("triangle", 0.3 * duration, delta_v, duration),
                half_sine_hic(pulse_peak_acceleration("half-sine", delta_v, duration), duration, 0.015),
            ]
        )

    eager = np.stack([np.asarray(closed_forms(d, t)) for d, t in zip(delta_vs, durations, strict=True)])
    np.testing.assert_allclose(
        np.asarray(jax.jit(closed_forms)(delta_vs[1], durations[1])), eager[1], rtol=1e-12
    )
    np.testing.assert_allclose(
        np.asarray(jax.jit(jax.vmap(closed_forms))(delta_vs, durations)), eager, rtol=1e-12
    )

    def histories(delta_v, duration):
        pulse = crash_pulse("haversine", TIMES, delta_v, duration)
        risk = occupant_risk(pulse, STEP)
        return jnp.stack(
            [
                risk.impact_velocity,
                risk.impact_time,
                risk.ridedown_acceleration,
                head_injury_criterion(pulse, STEP, 0.015).value,
            ]
        )

    single = jax.jit(histories)
    one_by_one = np.stack([np.asarray(single(d, t)) for d, t in zip(delta_vs, durations, strict=True)])
    np.testing.assert_allclose(
        np.asarray(jax.jit(jax.vmap(histories))(delta_vs, durations)), one_by_one, rtol=1e-10
    )


def test_gradients_match_central_differences():
    pulse = half_sine_pulse(TIMES, 13.4, 0.1)

    def torso(stiffness):
        seated = SeatedOccupant(
            hip_mass=30.0,
            chest_mass=40.0,
            torso_length=0.6,
            lap_belt_stiffness=1e5,
            shoulder_belt_stiffness=stiffness,
        )
        return jnp.max(two_dof_occupant(pulse[:400], STEP, seated).torso_angle)

    cases = {
        "impact velocity": (
            lambda v: occupant_risk(half_sine_pulse(TIMES, v, 0.1), STEP).impact_velocity,
            10.0,
            1e-5,
        ),
        "ridedown": (
            lambda v: occupant_risk(half_sine_pulse(TIMES, v, 0.1), STEP).ridedown_acceleration,
            10.0,
            1e-5,
        ),
        "HIC": (
            lambda v: head_injury_criterion(half_sine_pulse(TIMES, v, 0.015), STEP, HIC36_WINDOW).value,
            8.0,
            1e-5,
        ),
        "SI": (lambda v: severity_index(half_sine_pulse(TIMES, v, 0.015), STEP), 8.0, 1e-5),
        "square pulse": (lambda t: square_pulse_occupant_risk(9.0, t).impact_velocity, 0.12, 1e-7),
        "preload": (lambda f: preloaded_spring_mass_impact(45.0, 6.7, 8.8e4, f).peak_time, 800.0, 1e-3),
        "ridedown efficiency": (
            lambda k: restrained_occupant(pulse, STEP, 13.4, 45.0, k, 0.0, 2000.0).ridedown_efficiency,
            1.5e5,
            1.0,
        ),
        "torso angle": (torso, 8e4, 1.0),
    }
    for name, (function, x, h) in cases.items():
        value_and_grad = jax.jit(jax.value_and_grad(function))  # one compilation for both
        analytic = float(value_and_grad(x)[1])
        numeric = float((value_and_grad(x + h)[0] - value_and_grad(x - h)[0]) / (2.0 * h))
        assert analytic == pytest.approx(numeric, rel=1e-5, abs=1e-10), name


def test_no_nan_gradients_at_edges():
    # A record that never brings the occupant to the interior, a zero pulse, a zero resultant.
    zeros = jnp.zeros(TIMES.shape)

    @jax.jit
    def gradients(record):
        return (
            jax.grad(lambda s: occupant_risk(s * record + s * 1e-3, STEP).impact_velocity)(1.0),
            jax.grad(lambda a: head_injury_criterion(a, STEP, HIC36_WINDOW).value)(record),
            jax.grad(lambda a: severity_index(a, STEP))(record),
        )

    for gradient in gradients(zeros):
        assert np.all(np.isfinite(np.asarray(gradient)))


# --------------------------------------------------------------------------------------------------
# 5. Input errors


def test_validators_raise_clear_errors():
    with pytest.raises(ValueError, match=r"flail_distance = -0.1 m: the flail distance must be positive"):
        validate_flail_distance(-0.1)
    with pytest.raises(ValueError, match=r"flail_distance = 0 m"):
        validate_flail_distance(0.0)
    with pytest.raises(
        ValueError, match=r"pulse.duration = -0.1 s: the duration of a pulse must be positive"
    ):
        validate_pulse(10.0, -0.1)
    with pytest.raises(ValueError, match=r"pulse.delta_v = nan m/s: the value must be finite"):
        validate_pulse(float("nan"), 0.1)
    with pytest.raises(
        ValueError, match=r"time\[2\] = 0.001 s after 0.002 s: the time of a pulse must increase"
    ):
        validate_sample_times([0.0, 0.002, 0.001])
    with pytest.raises(ValueError, match=r"must be evenly spaced"):
        validate_sample_times([0.0, 0.001, 0.003])
    assert validate_sample_times(np.arange(5) * 1e-4) == pytest.approx(1e-4)
    with pytest.raises(ValueError, match=r"window = 1e-05 s: a window must be at least one sampling step"):
        validate_window(1e-5, 1e-4)
    with pytest.raises(ValueError, match=r"channel_class = 200"):
        validate_cfc(200, 1e-4)
    with pytest.raises(ValueError, match=r"CFC 1000 filter needs a sampling rate above 8310 Hz"):
        validate_cfc(1000, 1e-3)
    with pytest.raises(ValueError, match=r"pulse.shape = 'sine'"):
        validate_pulse_shape("sine")
    with pytest.raises(ValueError, match=r"dynamic crush of a tipped pulse must lie between"):
        validate_tipped_pulse(10.0, 0.1, 0.9)
    with pytest.raises(ValueError, match=r"restraint.stiffness = -5 N/m"):
        validate_restraint(40.0, -5.0)
    with pytest.raises(
        ValueError, match=r"occupant.seat_friction = -0.2: the seat friction must not be negative"
    ):
        validate_seated_occupant(
            SeatedOccupant(hip_mass=30.0, chest_mass=40.0, torso_length=0.6, seat_friction=-0.2)
        )
    with pytest.raises(ValueError, match=r"time_step = -0.001 s: the sampling step must be positive"):
        validate_time_history([0.0, 1.0], -1e-3)
    with pytest.raises(ValueError, match=r"acceleration: every sample must be finite"):
        validate_time_history([0.0, float("inf")], 1e-3)
    with pytest.raises(ValueError, match=r"pulse.peak_fraction = 1: the time of the peak must lie inside"):
        validate_peak_fraction(1.0)
    with pytest.raises(ValueError, match=r"unknown"):
        crash_pulse("sine", 0.0, 1.0, 1.0)
