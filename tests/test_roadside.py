"""Tests of invrecon.models.roadside: seed 000's published values, invariants, gradients, jit/vmap, errors."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invrecon.models.occupant import occupant_risk, pulse_peak_acceleration
from invrecon.models.roadside import (
    barrier_rollover,
    breakaway_crush_delta_v,
    breakaway_crush_delta_v_approximate,
    breakaway_support,
    constant_attenuator_force,
    constant_force_attenuator,
    damped_attenuator,
    guardrail_post,
    olson_barrier,
    pole_impulse_response,
    pole_separation_impulse,
    rigid_pole_impact,
    sand_barrel_array,
    shaped_attenuator_stiffness,
    shaped_force_attenuator,
    triangular_fracture_energy,
    validate_attenuator,
    validate_breakaway,
    validate_guardrail_post,
    validate_impact_angle,
    validate_olson_barrier,
    validate_sand_barrels,
    validate_shaped_attenuator,
    validate_stop,
    wheel_lift_acceleration,
)
from invrecon.units import DEGREE, FOOT, INCH, MPH, POUND_FORCE, STANDARD_GRAVITY

jax.config.update("jax_enable_x64", True)

G = STANDARD_GRAVITY
SLUG = POUND_FORCE / FOOT  # kg in one lbf*s^2/ft
FT_LB = POUND_FORCE * FOOT  # J in one ft*lbf
KIP = 1000.0 * POUND_FORCE

CONSTANT = jax.jit(constant_force_attenuator)
SHAPED = jax.jit(shaped_force_attenuator)
DAMPED = jax.jit(damped_attenuator)
SAND = jax.jit(sand_barrel_array)
OLSON = jax.jit(olson_barrier)
BREAKAWAY = jax.jit(breakaway_support)
POST = jax.jit(guardrail_post)
ROLLOVER = jax.jit(barrier_rollover)

# Seed 000, Table 13: the sand each row engages for a 7.5 ft wide car (lb).
TABLE_13_SAND = jnp.array([400.0, 400.0, 800.0, 1400.0, 2800.0, 2800.0, 4200.0]) * POUND_FORCE / G


def weight(pounds):
    """Mass [kg] of a weight in lb."""
    return pounds * POUND_FORCE / G


def printed_close(value, printed, decimals, units=1.0):
    """|value - printed| within ``units`` of the last printed digit.

    One unit, not half: the seed's BASIC programs truncate as often as they round (Table 12 prints
    0.9 x 25.5 = 22.95 ft as 22.9, Table 14 prints 0.0417 s as 0.041), so a value one unit off in the
    last digit still agrees.
    """
    return abs(float(value) - printed) <= units * 10.0**-decimals * (1.0 + 1e-9)


# --------------------------------------------------------------------------------------------------
# 1. Published values: sections 1 and 2


def test_stopping_from_60_mph_in_23_ft():
    # Seed 000, eqs. 6 and 7: 168.3 ft/s^2 = 5.23 g; 9,414 lb for 1800 lb, 23,535 lb for 4500 lb. The
    # seed multiplies the weight by the rounded 5.23 g, so the forces agree to 0.005 g times the weight.
    force = constant_attenuator_force(weight(1800.0), 60.0 * MPH, 23.0 * FOOT, 1.0)
    deceleration = force / weight(1800.0)
    assert printed_close(deceleration / FOOT, 168.3, 1)
    assert printed_close(deceleration / G, 5.23, 2)
    assert abs(float(force) / POUND_FORCE - 9414.0) <= 0.005 * 1800.0
    force = constant_attenuator_force(weight(4500.0), 60.0 * MPH, 23.0 * FOOT, 1.0)
    assert abs(float(force) / POUND_FORCE - 23535.0) <= 0.005 * 4500.0


def test_car_on_rigid_pole():
    # Seed 000, eqs. 10 to 12: 1800 lb, 18,000 lb/ft, 20 mph: X_max = 1.632 ft at t = 0.088 s. The model
    # gives V0 / w = 29.33 / 17.94 = 1.635 ft; the seed's intermediate frequency (eq. 11) is not
    # legible, so the printed 1.632 is matched to 0.2 % (4 units of its last digit).
    result = rigid_pole_impact(weight(1800.0), 20.0 * MPH, 18000.0 * POUND_FORCE / FOOT)
    assert printed_close(result.max_crush / FOOT, 1.632, 3, units=4.0)
    assert printed_close(result.time_to_max_crush, 0.088, 3, units=0.5)


def test_half_sine_barrier_force():
    # Seed 000, eqs. 36 and 37: 4500 lb, 60 mph, 25 deg: F_max = 8,172 / T, 27,239 lb for T = 0.3 s. The
    # seed takes g = 32.17 ft/s^2 here (8,171.9); with 32.174 it is 8,170.9, 0.013 % lower.
    mass, normal_speed = weight(4500.0), 60.0 * MPH * math.sin(25.0 * DEGREE)
    per_time = mass * pulse_peak_acceleration("half-sine", normal_speed, 1.0)
    assert float(per_time) / POUND_FORCE == pytest.approx(8172.0, rel=2e-4)
    peak = mass * pulse_peak_acceleration("half-sine", normal_speed, 0.3)
    assert float(peak) / POUND_FORCE == pytest.approx(27239.0, rel=2e-4)


def test_luminaire_pole_momentum():
    # Seed 000, eqs. 41 to 47: M = 6.37 slug, k = 7.95 ft, D = 8.5 ft, 250 lb s: V2 = 39.23 ft/s,
    # 5.28 rad/s, 84.11 ft/s; pushing it clear at 60 mph with e = 1.1 takes 287 lb s, at 20 mph 95.9.
    # 250 / 6.37 is 39.246: the printed 39.23 is 0.016 low (an arithmetic slip; eq. 43's 84.11 uses
    # 39.246). 287.7 lb s is printed truncated as 287.
    mass, radius, arm = 6.37 * SLUG, 7.95 * FOOT, 8.5 * FOOT
    motion = pole_impulse_response(mass, radius, arm, 250.0 * POUND_FORCE)
    assert printed_close(motion.speed / FOOT, 39.23, 2, units=2.0)
    assert printed_close(motion.rotation_rate, 5.28, 2)
    assert printed_close(motion.impact_point_speed / FOOT, 84.11, 2)
    assert printed_close(pole_separation_impulse(mass, radius, arm, 88.0 * FOOT, 1.1) / POUND_FORCE, 287.0, 0)
    impulse = pole_separation_impulse(mass, radius, arm, 29.33 * FOOT, 1.1)
    assert printed_close(impulse / POUND_FORCE, 95.9, 1)


# --------------------------------------------------------------------------------------------------
# 2. Published values: attenuators (section 8, Tables 12 to 16)


def test_constant_attenuator_design_force():
    # Seed 000, eqs. 115 to 118: 4500 lb at 60 mph has 541,622 ft lb (the seed's g = 32.17; 541,557 with
    # 32.174, 0.012 % less); over 90 % of 25.5 ft that is F_c = 23,600 lb (printed to 3 figures), 5.24 g.
    energy = 0.5 * weight(4500.0) * (60.0 * MPH) ** 2
    assert energy / FT_LB == pytest.approx(541622.0, rel=2e-4)
    force = constant_attenuator_force(weight(4500.0), 60.0 * MPH, 25.5 * FOOT)
    assert abs(float(force) / POUND_FORCE - 23600.0) <= 50.0
    assert printed_close(force / weight(4500.0) / G, 5.24, 2)


# Seed 000, Table 12, constant force-deflection attenuator (F_c = 23,600 lb): weight lb, speed mph,
# delta V ft/s, ridedown g, deflection ft, peak kips, TI s, T s, pass. The 1800 lb, 45 mph row prints
# T = 0.142 s; 66 ft/s at 13.1 g stops in 0.1565 s (the 60 mph row's 0.209 s is consistent with 13.1 g),
# so that entry is a misprint and 0.156 is tested instead.
TABLE_12_CONSTANT = [
    (4500, 60, 26.0, 5.2, 22.9, 23.6, 0.154, 0.522, True),
    (4500, 45, 26.0, 5.2, 12.9, 23.6, 0.154, 0.391, True),
    (1800, 60, 41.1, 13.1, 9.2, 23.6, 0.097, 0.209, False),
    (1800, 45, 41.1, 13.1, 5.2, 23.6, 0.097, 0.156, False),
]


@pytest.mark.parametrize("row", TABLE_12_CONSTANT)
def test_table_12_constant_force(row):
    pounds, mph, delta_v, ridedown, deflection, peak, ti, t, passes = row
    r = CONSTANT(weight(pounds), mph * MPH, 23600.0 * POUND_FORCE)
    assert printed_close(r.impact_velocity / FOOT, delta_v, 1)
    assert printed_close(r.ridedown_acceleration / G, ridedown, 1)
    assert printed_close(r.stopping_distance / FOOT, deflection, 1)
    assert printed_close(r.peak_force / KIP, peak, 1)
    assert printed_close(r.impact_time, ti, 3)
    assert printed_close(r.stopping_time, t, 3)
    assert bool(r.passes) is passes


# Seed 000, Table 12, shaped force-deflection attenuator: 12,600 lb (7 g on the 1800 lb car) for
# 13.75 ft, then rising so that 22.95 ft (90 % of 25.5 ft) absorbs 4500 lb at 60 mph (Figure 57). The
# seed's time-stepping program stops the 4500 lb car at 45 mph after 18.5 ft, the exact stop is at
# 18.60 ft: the deflections are matched to 0.15 ft, the rest to one unit of the last digit.
TABLE_12_SHAPED = [
    (4500, 60, 21.0, 15.0, 22.9, 67.5, 0.209, 0.383, True),
    (4500, 45, 19.0, 9.2, 18.5, 41.5, 0.210, 0.444, True),
    (1800, 60, 30.0, 14.4, 16.0, 26.0, 0.133, 0.319, True),
    (1800, 45, 30.0, 7.0, 9.6, 12.6, 0.133, 0.293, True),
]


def shaped_stiffness():
    energy = 0.5 * weight(4500.0) * (60.0 * MPH) ** 2
    return shaped_attenuator_stiffness(energy, 12600.0 * POUND_FORCE, 13.75 * FOOT, 22.95 * FOOT)


@pytest.mark.parametrize("row", TABLE_12_SHAPED)
def test_table_12_shaped_force(row):
    # The small car's 30.0 ft/s is 30.01 ft/s (7 g over 2 ft): it passes as the seed's rounded value
    # does (JUDGEMENT_MARGIN).
    pounds, mph, delta_v, ridedown, deflection, peak, ti, t, passes = row
    r = SHAPED(weight(pounds), mph * MPH, 12600.0 * POUND_FORCE, 13.75 * FOOT, shaped_stiffness())
    assert printed_close(r.impact_velocity / FOOT, delta_v, 1)
    assert printed_close(r.ridedown_acceleration / G, ridedown, 1)
    assert printed_close(r.stopping_distance / FOOT, deflection, 1, units=1.5)
    assert printed_close(r.peak_force / KIP, peak, 1)
    assert printed_close(r.impact_time, ti, 3)
    assert printed_close(r.stopping_time, t, 3)
    assert bool(r.passes) is passes


def test_shaped_attenuator_peak_is_15_g():
    # Seed 000, section 8a(2): "the peak force on the large car will be limited to 15 G's".
    peak = 12600.0 * POUND_FORCE + shaped_stiffness() * (22.95 - 13.75) * FOOT
    assert printed_close(peak / (4500.0 * POUND_FORCE), 15.0, 1, units=0.5)


# Seed 000, Table 12, constant force with damping (K = 5,000 lb, c = 375 lb/(ft/s)): peak force,
# deflection and pass/fail of the four rows, as printed. The seed's other columns came from a
# time-stepping BASIC program: its delta V and TI differ from the exact solution by up to 0.7 ft/s and
# 0.01 s, its ridedown by up to 0.8 g, its 4500 lb, 60 mph T is 0.755 s for the exact 0.756 s; the
# 1800 lb rows have the TI and T of the 60 and 45 mi/h rows interchanged (the exact stop takes 0.303 s
# at 60 mph, 0.266 s at 45), and the 4500 lb, 45 mph T of 0.655 s is the exact 0.665 s with two digits
# exchanged. Those columns are not tested.
TABLE_12_DAMPED = [
    (4500, 60, 22.7, 38.0, True),
    (4500, 45, 15.7, 29.8, True),
    (1800, 60, 9.0, 38.0, False),
    (1800, 45, 6.3, 29.8, False),
]


@pytest.mark.parametrize("row", TABLE_12_DAMPED)
def test_table_12_damped(row):
    pounds, mph, deflection, peak, passes = row
    r = DAMPED(weight(pounds), mph * MPH, 5000.0 * POUND_FORCE, 375.0 * POUND_FORCE / FOOT)
    assert printed_close(r.stopping_distance / FOOT, deflection, 1)
    assert printed_close(r.peak_force / KIP, peak, 1)
    assert bool(r.passes) is passes


# Seed 000, Table 14, 4500 lb at 60 mph: final speed mph, g, time start s, time stop s per row.
TABLE_14_60_MPH = [
    (55.1, 6.3, 0.000, 0.036),
    (50.6, 5.3, 0.041, 0.080),
    (43.0, 8.0, 0.087, 0.131),
    (32.8, 8.6, 0.139, 0.193),
    (20.2, 7.4, 0.203, 0.280),
    (12.5, 2.8, 0.297, 0.422),
    (6.4, 1.3, 0.450, 0.666),
]


def test_table_14_sand_barrels():
    # Speeds and g to one unit of 0.1, times to one unit of 1 ms (the seed truncates: 0.0417 s is
    # printed 0.041). Table 15 (1800 lb) repeats Table 14's numbers, a misprint (SEED_VALUES.md); so
    # does the 45 mph half of Table 14 from its second row on; its first row is tested.
    r = SAND(weight(4500.0), 60.0 * MPH, TABLE_13_SAND)
    for k, (final, g_level, start, stop) in enumerate(TABLE_14_60_MPH):
        assert printed_close(r.exit_speed[k] / MPH, final, 1), k
        assert printed_close(r.deceleration[k] / G, g_level, 1), k
        assert printed_close(r.start_time[k], start, 3), k
        assert printed_close(r.end_time[k], stop, 3), k
    assert printed_close(r.entry_speed[0] / MPH, 60.0, 1)
    r = SAND(weight(4500.0), 45.0 * MPH, TABLE_13_SAND)
    assert printed_close(r.exit_speed[0] / MPH, 41.3, 1)
    assert printed_close(r.deceleration[0] / G, 3.5, 1)
    assert printed_close(r.end_time[0], 0.047, 3)


# Seed 000, Table 16: weight lb, speed mph, delta V ft/s, ridedown g, TI s, pass. Its deflection, peak
# force and T columns are not tested: the peak force is the weight times the ridedown (not the first
# row's larger force on the small car), and the deflections and stop times mix counting the 1.5 ft
# clearance behind the array (25.5 ft at 60 mph) with stopping at about 5 mph inside a row.
TABLE_16 = [
    (4500, 60, 28.0, 8.6, 0.150, True),
    (4500, 45, 21.0, 4.8, 0.200, True),
    (1800, 60, 32.2, 9.4, 0.109, False),
    (1800, 45, 24.1, 5.3, 0.145, True),
]


@pytest.mark.parametrize("row", TABLE_16)
def test_table_16_sand_barrel_occupant_risk(row):
    pounds, mph, delta_v, ridedown, ti, passes = row
    r = SAND(weight(pounds), mph * MPH, TABLE_13_SAND).occupant
    assert printed_close(r.impact_velocity / FOOT, delta_v, 1)
    assert printed_close(r.ridedown_acceleration / G, ridedown, 1)
    assert printed_close(r.impact_time, ti, 3)
    assert bool(r.passes) is passes


def test_table_16_large_car_duration():
    r = SAND(weight(4500.0), 60.0 * MPH, TABLE_13_SAND).occupant
    assert printed_close(r.stopping_time, 0.666, 3)
    assert printed_close(r.peak_force / KIP, 38.7, 1)


# --------------------------------------------------------------------------------------------------
# 3. Published values: breakaway supports (section 9, Table 18)

# Seed 000, Table 18: weight lb, speed mph, breakaway force lb, delta V approximate, exact (ft/s);
# K = 18,000 lb/ft. Both to one unit of 0.1 ft/s (13.85 is printed 13.8, 2.85 as 2.8).
TABLE_18 = [
    (1800, 20, 15000, 3.8, 4.1),
    (1800, 20, 20000, 6.8, 7.8),
    (1800, 20, 25000, 10.6, 13.8),
    (1800, 20, 30000, 15.2, 29.3),
    (1800, 60, 15000, 1.3, 1.3),
    (1800, 60, 20000, 2.3, 2.3),
    (1800, 60, 25000, 3.5, 3.6),
    (1800, 60, 30000, 5.1, 5.2),
    (4500, 20, 15000, 1.5, 1.6),
    (4500, 20, 20000, 2.7, 2.8),
    (4500, 20, 25000, 4.2, 4.6),
    (4500, 20, 30000, 6.1, 6.9),
    (4500, 60, 15000, 0.5, 0.5),
    (4500, 60, 20000, 0.9, 0.9),
    (4500, 60, 25000, 1.4, 1.4),
    (4500, 60, 30000, 2.0, 2.1),
]


def test_table_18_phase_1_velocity_change():
    stiffness = 18000.0 * POUND_FORCE / FOOT
    for pounds, mph, force, approximate, exact in TABLE_18:
        args = (weight(pounds), mph * MPH, force * POUND_FORCE, stiffness)
        assert printed_close(breakaway_crush_delta_v_approximate(*args) / FOOT, approximate, 1), (
            pounds,
            mph,
            force,
        )
        assert printed_close(breakaway_crush_delta_v(*args) / FOOT, exact, 1), (pounds, mph, force)


def test_breakaway_stop_speed_and_fracture_energy():
    # Seed 000, Figure 64: with 20,000 lb the 1800 lb car is stopped below "about 14 mi/h", where the
    # delta-V peaks at "19 ft/sec" (read off the figure): F_b = sqrt(K M) V0 gives 13.6 mph, 19.9 ft/s.
    mass, stiffness = weight(1800.0), 18000.0 * POUND_FORCE / FOOT
    speed = 20000.0 * POUND_FORCE / math.sqrt(stiffness * mass)
    assert abs(speed / MPH - 14.0) <= 0.5
    assert abs(speed / FOOT - 19.0) <= 1.0
    stopped = BREAKAWAY(mass, 0.99 * speed, 20000.0 * POUND_FORCE, stiffness, 0.0, 0.5, 0.0, 1.0, 1.0, 1.1)
    assert bool(stopped.stopped) and float(stopped.delta_v) == pytest.approx(0.99 * speed, rel=1e-12)
    # Section 9b: 24,000 lb over 2 in is a BFE of 2,000 ft lb.
    assert float(triangular_fracture_energy(24000.0 * POUND_FORCE, 2.0 * INCH)) / FT_LB == pytest.approx(
        2000.0
    )


def test_breakaway_phases_add_up():
    mass, speed = weight(1800.0), 40.0 * MPH
    stiffness, force = 18000.0 * POUND_FORCE / FOOT, 15000.0 * POUND_FORCE
    bfe = triangular_fracture_energy(force, 2.0 * INCH)
    pole = (weight(417.0), 8.0 * FOOT, 18.0 * FOOT)
    r = BREAKAWAY(mass, speed, force, stiffness, bfe, 0.5, *pole, 1.3)
    dv1 = breakaway_crush_delta_v(mass, speed, force, stiffness)
    v1 = speed - dv1
    dv2 = 8.0 * bfe / (3.0 * 0.5 * v1 * mass)  # eqs. 156 to 160
    ratio = pole[1] ** 2 / (pole[1] ** 2 + pole[2] ** 2)
    dv3 = 1.3 * (v1 - dv2) * pole[0] / mass * ratio  # eq. 168
    assert float(r.crush_delta_v) == pytest.approx(float(dv1), rel=1e-12)
    assert float(r.fracture_delta_v) == pytest.approx(float(dv2), rel=1e-12)
    assert float(r.push_delta_v) == pytest.approx(float(dv3), rel=1e-12)
    assert float(r.delta_v) == pytest.approx(float(dv1 + dv2 + dv3), rel=1e-12)
    # Eq. 139: 4 ft of contact; 0.136 s at 20 mph, 0.045 s at 60 mph.
    assert printed_close(4.0 * FOOT / (20.0 * MPH), 0.136, 3)
    assert printed_close(
        BREAKAWAY(mass, 60.0 * MPH, force, stiffness, bfe, 0.5, *pole, 1.3).contact_duration, 0.045, 3
    )


# --------------------------------------------------------------------------------------------------
# 4. Published values: longitudinal barriers (section 10, Tables 19 to 22)


def test_olson_table_19_first_row_and_all_vehicles():
    # Seed 000, Table 19 (60 mph, 20 deg, mu = 0.2, no deflection), 2000 lb, A = 5.4 ft, B = 2.8 ft:
    # DS 1.76 ft, TP 0.117 s, 8.0 g, 15,962 lb, energy loss 57,973, work long 29,818, lat 28,155 ft lb,
    # 9.3 ft along the rail; 52.3 mph and 24.1 % for all vehicles. The seed's lateral force takes
    # g = 32.2 ft/s^2 (15,975 lb with 32.174: 0.08 %, so to 0.1 %); the energies are matched to 1e-4
    # (57,972 and 29,816 from the printed inputs).
    r = OLSON(weight(2000.0), 60.0 * MPH, 20.0 * DEGREE, 0.2, 5.4 * FOOT, 2.8 * FOOT, 0.0)
    assert printed_close(r.lateral_displacement / FOOT, 1.76, 2)
    assert printed_close(r.time_to_parallel, 0.117, 3)
    assert printed_close(r.lateral_acceleration / G, 8.0, 1)
    assert float(r.lateral_force) / POUND_FORCE == pytest.approx(15962.0, rel=1e-3)
    assert float(r.energy_loss) / FT_LB == pytest.approx(57973.0, rel=1e-4)
    assert float(r.longitudinal_work) / FT_LB == pytest.approx(29818.0, rel=1e-4)
    assert float(r.lateral_work) / FT_LB == pytest.approx(28155.0, rel=1e-4)
    assert printed_close(r.travel_along_rail / FOOT, 9.3, 1)
    assert printed_close(r.parallel_speed / MPH, 52.3, 1)
    assert printed_close(100.0 * r.energy_loss_fraction, 24.1, 1)
    assert float(r.longitudinal_force) == pytest.approx(0.2 * float(r.lateral_force), rel=1e-12)


def test_olson_other_rows():
    # Table 19, 3635 lb (A 7.2, B 3.3): DS 2.36, TP 0.157, 6.0 g, 21,643 lb. (Its 4500 lb row prints a
    # lateral force of 25,793 lb, which 4500 lb x 5.95 g = 26,790 lb does not give: a misread digit.)
    r = OLSON(weight(3635.0), 60.0 * MPH, 20.0 * DEGREE, 0.2, 7.2 * FOOT, 3.3 * FOOT, 0.0)
    assert printed_close(r.lateral_displacement / FOOT, 2.36, 2)
    assert printed_close(r.time_to_parallel, 0.157, 3)
    assert printed_close(r.lateral_acceleration / G, 6.0, 1)
    assert float(r.lateral_force) / POUND_FORCE == pytest.approx(21643.0, rel=1e-3)
    # Table 20 (2 ft deflection), 2000 lb: DS 3.76, TP 0.250, 3.7 g, 7,480 lb, 19.9 ft.
    r = OLSON(weight(2000.0), 60.0 * MPH, 20.0 * DEGREE, 0.2, 5.4 * FOOT, 2.8 * FOOT, 2.0 * FOOT)
    assert printed_close(r.lateral_displacement / FOOT, 3.76, 2)
    assert printed_close(r.time_to_parallel, 0.250, 3)
    assert printed_close(r.lateral_acceleration / G, 3.7, 1)
    assert float(r.lateral_force) / POUND_FORCE == pytest.approx(7480.0, rel=1e-3)
    assert printed_close(r.travel_along_rail / FOOT, 19.9, 1)
    # Table 21 (40 mph), 2000 lb: TP 0.176, 3.5 g, 7,094 lb, 25,766 ft lb; 34.9 mph for all.
    r = OLSON(weight(2000.0), 40.0 * MPH, 20.0 * DEGREE, 0.2, 5.4 * FOOT, 2.8 * FOOT, 0.0)
    assert printed_close(r.time_to_parallel, 0.176, 3)
    assert printed_close(r.lateral_acceleration / G, 3.5, 1)
    assert float(r.lateral_force) / POUND_FORCE == pytest.approx(7094.0, rel=1e-3)
    assert float(r.energy_loss) / FT_LB == pytest.approx(25766.0, rel=1e-4)
    assert printed_close(r.parallel_speed / MPH, 34.9, 1)


def test_wheel_lift_of_the_bus():
    # Seed 000, eq. 185: CG 50 in, rail 32 in, width 92 in: G = 46 / 18 = 2.556, printed 2.55
    # (truncated): one unit of the last digit.
    lift = wheel_lift_acceleration(50.0 * INCH, 32.0 * INCH, 92.0 * INCH)
    assert printed_close(lift / G, 2.55, 2)
    assert float(wheel_lift_acceleration(30.0 * INCH, 32.0 * INCH, 92.0 * INCH)) == math.inf


def test_rollover_energy_balance():
    # At the critical speed the roll kinetic energy equals the potential energy of the CG's rise
    # (eqs. 189 to 191, 194 to 197).
    cg, rail, width, angle = 1.2, 0.8, 2.4, 25.0 * DEGREE
    radius = 0.5 * math.sqrt(cg**2 + (width / 2.0) ** 2)  # eq. 193
    first = ROLLOVER(1.0, angle, cg, rail, width, radius)
    roadside = ROLLOVER(first.roadside_critical_speed, angle, cg, rail, width, radius)
    assert 0.5 * radius**2 * float(roadside.roll_rate) ** 2 == pytest.approx(
        G * float(roadside.roadside_cg_rise)
    )
    rail_speed = float(first.rail_critical_speed)
    rail_rate = (cg - rail) * rail_speed * math.sin(angle) / float(first.rail_radius_of_gyration) ** 2
    assert 0.5 * float(first.rail_radius_of_gyration) ** 2 * rail_rate**2 == pytest.approx(
        G * float(first.rail_cg_rise)
    )
    low_rail = ROLLOVER(20.0, angle, cg, cg + 0.1, width, radius)
    assert float(low_rail.roadside_critical_speed) == math.inf


# --------------------------------------------------------------------------------------------------
# 5. Published values: guardrail posts (section 7b)


@pytest.mark.parametrize(
    "ratio, centre, moment, shear",
    [
        # L/H = 2 (short post): moment 1.4 F H (Figure 54), shear 1.53 F (Figure 55).
        (2.0, 0.714, 1.4, 1.53),
        # L/H = 4 (long post): moment "1.8" F H (1.88 exactly), shear printed 1.25 F, but eq. 110's
        # largest magnitude for L/H = 4 is 1.116 F: the figure reading is not what the equation gives,
        # and the equation's value is tested.
        (4.0, 0.727, 1.8, 1.116),
    ],
)
def test_guardrail_post_distributions(ratio, centre, moment, shear):
    # Seed 000, section 7b: the post rotates about "approximately 70 per cent of the embedment"; the
    # largest moment is "around (z/L) = .3"; the toe loading is "approximately 10 (F/L)". The figure
    # readings are matched to 0.1 (moment) and 0.03 (shear).
    force, height, width, modulus = 10000.0, 0.45, 0.15, 2e7
    embedment = ratio * height
    depth = jnp.linspace(0.0, embedment, 2001)
    r = POST(force, height, embedment, width, modulus, depth)
    assert float(r.rotation_centre_depth) / embedment == pytest.approx(centre, abs=1e-3)
    assert abs(float(r.max_moment_depth) / embedment - 0.3) <= 0.06
    assert abs(float(r.max_moment) / (force * height) - moment) <= 0.1
    assert abs(float(r.max_shear) / force - shear) <= 0.03
    assert abs(float(r.bottom_pressure) * width * embedment / force - 10.0) <= 3.0
    # Equilibrium: no shear and no moment at the toe; the extremes match the sampled distributions.
    assert float(r.shear[-1]) == pytest.approx(0.0, abs=1e-9 * force)
    assert float(r.moment[-1]) == pytest.approx(0.0, abs=1e-9 * force * height)
    assert float(r.max_moment) == pytest.approx(float(jnp.max(r.moment)), rel=1e-6)
    assert float(r.max_shear) == pytest.approx(float(jnp.max(jnp.abs(r.shear))), rel=1e-6)
    assert float(r.displacement[0]) == pytest.approx(float(r.ground_displacement), rel=1e-12)
    # The soil's force along the post balances the load (eq. 99).
    total = float(jnp.sum(0.5 * (r.loading[1:] + r.loading[:-1]) * jnp.diff(depth)))
    assert total == pytest.approx(-force, rel=1e-5)  # trapezoidal over 2000 intervals


# --------------------------------------------------------------------------------------------------
# 6. Invariants and cross-checks


def test_constant_force_energy_and_momentum():
    mass, speed, force = weight(3000.0), 55.0 * MPH, 30000.0 * POUND_FORCE
    r = CONSTANT(mass, speed, force)
    assert float(force * r.stopping_distance) == pytest.approx(0.5 * mass * speed**2, rel=1e-12)
    assert float(force * r.stopping_time) == pytest.approx(mass * speed, rel=1e-12)
    # A damper with c = 0 is a constant force.
    d = DAMPED(mass, speed, force, 0.0)
    for field in (
        "impact_velocity",
        "impact_time",
        "ridedown_acceleration",
        "stopping_distance",
        "stopping_time",
    ):
        assert float(getattr(d, field)) == pytest.approx(float(getattr(r, field)), rel=1e-9), field


def simulate_stop(mass, speed, force_law, step):
    """RK4 of M x'' = -F(x, x') until the vehicle stops; the deceleration at each step [m/s^2]."""
    state = np.array([0.0, speed])
    decelerations = []
    while state[1] > 0.0:
        decelerations.append(force_law(*state) / mass)

        def rate(s):
            return np.array([s[1], -force_law(*s) / mass])

        k1 = rate(state)
        k2 = rate(state + 0.5 * step * k1)
        k3 = rate(state + 0.5 * step * k2)
        k4 = rate(state + step * k3)
        state = state + step / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array([*decelerations, 0.0, 0.0])


def test_shaped_and_damped_against_sampled_simulation():
    # Integrate the stop numerically and judge its sampled deceleration with the time-history flail
    # space: it must agree with the closed forms to the step.
    step = 1e-4
    mass, speed = weight(4500.0), 60.0 * MPH
    k = float(shaped_stiffness())
    f0, x1 = 12600.0 * POUND_FORCE, 13.75 * FOOT

    def shaped_force(x, v):
        return f0 + k * max(x - x1, 0.0)

    def damped_force(x, v):
        return 5000.0 * POUND_FORCE + 375.0 * POUND_FORCE / FOOT * v

    for law, closed in (
        (shaped_force, SHAPED(mass, speed, f0, x1, k)),
        (damped_force, DAMPED(mass, speed, 5000.0 * POUND_FORCE, 375.0 * POUND_FORCE / FOOT)),
    ):
        record = simulate_stop(mass, speed, law, step)
        sampled = jax.jit(occupant_risk)(jnp.asarray(record), step)
        assert float(sampled.impact_velocity) == pytest.approx(float(closed.impact_velocity), rel=1e-3)
        assert float(sampled.impact_time) == pytest.approx(float(closed.impact_time), abs=2 * step)
        assert float(sampled.ridedown_acceleration) == pytest.approx(
            float(closed.ridedown_acceleration), rel=2e-3
        )
        assert (len(record) - 3) * step == pytest.approx(float(closed.stopping_time), abs=2 * step)


def test_sand_barrel_momentum_per_row():
    mass = weight(3000.0)
    r = SAND(mass, 50.0 * MPH, TABLE_13_SAND)
    np.testing.assert_allclose(
        np.asarray((mass + TABLE_13_SAND) * r.exit_speed), np.asarray(mass * r.entry_speed), rtol=1e-12
    )


# --------------------------------------------------------------------------------------------------
# 7. jit, vmap, grad


def summary(result):
    return jnp.stack([result.impact_velocity, result.impact_time, result.ridedown_acceleration])


def test_jit_and_vmap_equal_eager_loop():
    # Eager against jit and vmap for the short closed forms; the attenuators and the post (longer
    # programs, some with a lax loop that eager JAX compiles anew at every call) are compared, batched
    # against one at a time, under jit.
    mass = weight(3000.0)

    def closed_forms(speed, angle):
        return jnp.stack(
            [
                olson_barrier(mass, speed, angle, 0.2, 1.6, 0.85).lateral_acceleration,
                breakaway_support(mass, speed, 6.7e4, 2.6e5, 2700.0, 0.5, 190.0, 2.4, 5.5, 1.2).delta_v,
                barrier_rollover(speed, angle, 1.3, 0.8, 2.4, 0.8).rail_critical_speed,
                rigid_pole_impact(mass, speed, 2.6e5).max_crush,
            ]
        )

    def bisected(speed, load_height):
        return jnp.concatenate(
            [
                summary(constant_force_attenuator(mass, speed, 25000.0 * POUND_FORCE)),
                summary(sand_barrel_array(mass, speed, TABLE_13_SAND).occupant),
                summary(shaped_force_attenuator(mass, speed, 12600.0 * POUND_FORCE, 13.75 * FOOT, 8.7e4)),
                summary(damped_attenuator(mass, speed, 5000.0 * POUND_FORCE, 375.0 * POUND_FORCE / FOOT)),
                jnp.atleast_1d(guardrail_post(1e4, load_height, 1.1, 0.15, 2e7, jnp.zeros(1)).max_moment),
            ]
        )

    speeds = jnp.array([40.0, 50.0, 60.0]) * MPH
    angles = jnp.array([10.0, 20.0, 30.0]) * DEGREE
    eager = np.stack([np.asarray(closed_forms(v, a)) for v, a in zip(speeds, angles, strict=True)])
    np.testing.assert_allclose(np.asarray(jax.jit(closed_forms)(speeds[2], angles[2])), eager[2], rtol=1e-10)
    np.testing.assert_allclose(np.asarray(jax.jit(jax.vmap(closed_forms))(speeds, angles)), eager, rtol=1e-10)
    heights = jnp.array([0.3, 0.45, 0.6])
    single = jax.jit(bisected)
    one_by_one = np.stack([np.asarray(single(v, h)) for v, h in zip(speeds, heights, strict=True)])
    np.testing.assert_allclose(
        np.asarray(jax.jit(jax.vmap(bisected))(speeds, heights)), one_by_one, rtol=1e-10
    )


def test_gradients_match_central_differences():
    mass = weight(3000.0)
    cases = {
        "constant force": (lambda f: constant_force_attenuator(mass, 25.0, f).impact_velocity, 1e5, 1.0),
        "shaped, impact velocity": (
            lambda k: (
                shaped_force_attenuator(mass, 26.8, 12600.0 * POUND_FORCE, 13.75 * FOOT, k).impact_velocity
            ),
            8.7e4,
            1.0,
        ),
        "shaped, ridedown": (
            lambda k: (
                shaped_force_attenuator(
                    mass, 26.8, 12600.0 * POUND_FORCE, 13.75 * FOOT, k
                ).ridedown_acceleration
            ),
            8.7e4,
            1.0,
        ),
        "damped": (
            lambda c: damped_attenuator(mass, 26.8, 5000.0 * POUND_FORCE, c).impact_velocity,
            5.5e3,
            0.1,
        ),
        "sand, impact velocity": (
            lambda v: sand_barrel_array(mass, v, TABLE_13_SAND).occupant.impact_velocity,
            25.0,
            1e-5,
        ),
        "sand, ridedown": (
            lambda v: sand_barrel_array(mass, v, TABLE_13_SAND).occupant.ridedown_acceleration,
            25.0,
            1e-5,
        ),
        "olson": (
            lambda a: olson_barrier(mass, 26.8, a, 0.2, 1.6, 0.85, 0.1).lateral_acceleration,
            0.35,
            1e-6,
        ),
        "breakaway": (
            lambda v: breakaway_support(mass, v, 6.7e4, 2.6e5, 2700.0, 0.5, 190.0, 2.4, 5.5, 1.2).delta_v,
            20.0,
            1e-5,
        ),
        "post": (lambda h: guardrail_post(1e4, h, 1.1, 0.15, 2e7, jnp.zeros(1)).max_moment, 0.45, 1e-6),
        "rollover": (lambda h: barrier_rollover(20.0, 0.4, h, 0.8, 2.4, 0.8).rail_critical_speed, 1.3, 1e-6),
    }
    for name, (function, x, h) in cases.items():
        value_and_grad = jax.jit(jax.value_and_grad(function))  # one compilation for both
        analytic = float(value_and_grad(x)[1])
        numeric = float((value_and_grad(x + h)[0] - value_and_grad(x - h)[0]) / (2.0 * h))
        assert analytic == pytest.approx(numeric, rel=1e-5, abs=1e-10), name


# --------------------------------------------------------------------------------------------------
# 8. Input errors


def test_validators_raise_clear_errors():
    with pytest.raises(ValueError, match=r"vehicle.speed = -3 m/s: the impact speed must be positive"):
        validate_stop(1000.0, -3.0)
    with pytest.raises(
        ValueError, match=r"attenuator.flail_distance = -0.1 m: the flail distance must be positive"
    ):
        validate_attenuator(1e5, 0.0, -0.1)
    with pytest.raises(ValueError, match=r"attenuator.damping = -1 N\*s/m"):
        validate_attenuator(1e5, -1.0)
    with pytest.raises(
        ValueError, match=r"attenuator.stiffness = 0 N/m: the force-deflection slope must be positive"
    ):
        validate_shaped_attenuator(5e4, 4.0, 0.0)
    with pytest.raises(ValueError, match=r"sand_barrels.sand_masses\[1\] = -5 kg"):
        validate_sand_barrels([100.0, -5.0], 0.9, 0.15, 2.2)
    with pytest.raises(
        ValueError, match=r"breakaway.base_speed_ratio = 0: the base speed ratio must be positive"
    ):
        validate_breakaway(6e4, 2.6e5, 0.0, 0.0, 190.0, 2.4, 1.2)
    with pytest.raises(ValueError, match=r"angle = 95 deg: the impact angle must lie between 0 and 90 deg"):
        validate_impact_angle(95.0 * DEGREE)
    with pytest.raises(ValueError, match=r"friction would stop the vehicle"):
        validate_olson_barrier(60.0 * DEGREE, 0.7, 1.6, 0.85)
    with pytest.raises(ValueError, match=r"lateral displacement S_lat"):
        validate_olson_barrier(1.0 * DEGREE, 0.2, 0.001, 2.0)
    with pytest.raises(ValueError, match=r"post.embedment = -1 m: the embedment length must be positive"):
        validate_guardrail_post(0.45, -1.0, 0.15, 2e7)
