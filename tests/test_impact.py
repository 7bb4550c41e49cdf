"""Tests of invrecon.models.impact: published values, invariants, gradients, jit/vmap, errors."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invrecon.models.impact import (
    ImpactVehicle,
    angular_momentum_residuals,
    approach_condition_number,
    central_collision,
    check_physical_impulse,
    clock_direction,
    collinear_impact,
    crash_linear_momentum,
    critical_impulse_ratio,
    pendulum_collision_experiment,
    planar_impact,
    validate_planar_impact,
)
from invrecon.units import DEGREE, FOOT, INCH, MPH, POUND_FORCE, STANDARD_GRAVITY

SLUG = POUND_FORCE / FOOT  # kg in one lbf*s^2/ft
FT_LB = POUND_FORCE * FOOT  # J in one ft*lbf

# Tolerance for the worksheet: its inputs are printed to 4-5 significant figures (d components to
# 0.001 ft in 6.337 and 2.704, masses to 0.01 in 99.01), so the printed outputs can be matched only
# to about 1e-4 of their value, or half the last printed digit where that is larger.
WORKSHEET_RTOL = 1e-4


def worksheet_close(value, printed, digits):
    """True when ``value`` matches the printed number to its last digit, or to WORKSHEET_RTOL."""
    return abs(float(value) - printed) <= max(0.5 * 10.0**-digits, WORKSHEET_RTOL * abs(printed))


def worksheet_vehicles():
    """SAE 2020-01-0639 Appendix A in SAE axes (x east, y south), read as SEED_VALUES section 2.

    The Honda (1) heads north at 73.363 ft/s; the Ford (2) east. The impact centre is 6.337 ft
    behind and 2.704 ft left of the Honda's CG, 7.546 ft ahead of the Ford's (the worksheet's
    intermediate column; its input cell shows 7.55; 7.546 reproduces the printed energy loss).
    """
    honda = ImpactVehicle(
        mass=99.01 * SLUG,
        yaw_inertia=2000.0 * FT_LB,
        impact_centre=jnp.array([-6.337, -2.704]) * FOOT,
        heading=-90.0 * DEGREE,
        velocity=jnp.array([0.0, -73.363]) * FOOT,
    )
    ford = ImpactVehicle(
        mass=126.10 * SLUG,
        yaw_inertia=2970.59 * FT_LB,
        impact_centre=jnp.array([7.546, 0.0]) * FOOT,
        heading=0.0,
        velocity=jnp.array([73.363, 0.0]) * FOOT,
    )
    return honda, ford


def worksheet_result():
    honda, ford = worksheet_vehicles()
    return planar_impact(honda, ford, 0.0, 0.100, impulse_ratio_fraction=1.0)


# --------------------------------------------------------------------------------------------------
# 1. Published values


def test_worksheet_impulse_and_critical_ratio():
    r = worksheet_result()
    pn, pt = (float(p) / POUND_FORCE for p in r.impulse)
    assert worksheet_close(pn, 1798.7, 1)
    # The worksheet's t axis points north (y up); ours south, so P_t and mu0 change sign.
    assert worksheet_close(pt, 1418.5, 1)
    assert worksheet_close(math.hypot(pn, pt), 2290.7, 1)
    assert worksheet_close(r.critical_impulse_ratio, 0.789, 3)
    # In global axes the impulse on the Honda points east and south.
    px, py = (float(p) / POUND_FORCE for p in r.impulse_global)
    assert worksheet_close(px, 1798.7, 1) and worksheet_close(py, 1418.5, 1)


def test_worksheet_final_velocities_and_yaw_rates():
    r = worksheet_result()
    v = np.asarray(r.post_velocity) / FOOT
    # Worksheet frame has y north; ours y south.
    assert worksheet_close(v[0, 0], 18.17, 2) and worksheet_close(-v[0, 1], 59.04, 2)
    assert worksheet_close(v[1, 0], 59.10, 2) and worksheet_close(-v[1, 1], 11.25, 2)
    yaw = np.asarray(r.post_yaw_rate) / DEGREE
    assert worksheet_close(-yaw[0], 436.43, 2)  # counterclockwise: negative in SAE
    # Printed "200.45" (OCR); the angular impulse gives 206.45, the digits the OCR kept.
    assert worksheet_close(-yaw[1], 206.45, 2)
    speeds = np.linalg.norm(np.asarray(r.post_velocity), axis=1) / MPH
    assert worksheet_close(speeds[0], 42.1, 1) and worksheet_close(speeds[1], 41.0, 1)


def test_worksheet_delta_v_components_pdof_and_clock():
    r = worksheet_result()
    dv = np.asarray(r.delta_v)
    assert worksheet_close(dv[0] / MPH, 15.8, 1) and worksheet_close(dv[0] / FOOT, 23.1, 1)
    assert worksheet_close(dv[1] / MPH, 12.4, 1) and worksheet_close(dv[1] / FOOT, 18.2, 1)
    comp = np.asarray(r.delta_v_components) / MPH  # (longitudinal, lateral)
    assert worksheet_close(-comp[0, 0], 9.77, 2) and worksheet_close(comp[0, 1], 12.39, 2)
    assert worksheet_close(-comp[1, 0], 9.73, 2) and worksheet_close(-comp[1, 1], 7.67, 2)
    pdof = np.asarray(r.pdof) / DEGREE
    assert worksheet_close(pdof[0], -51.7, 1) and worksheet_close(pdof[1], 38.3, 1)
    assert list(np.asarray(r.clock)) == [10.0, 1.0]


def test_worksheet_energies():
    r = worksheet_result()
    before, after = (float(k) / FT_LB for k in r.kinetic_energy)
    # SEED_VALUES reads the OCR as 605,700.0 and 494,285.2; half the masses times the printed speed
    # squared is 605,785.6, so the garbled digits are most likely 8 and 3: 605,800.0 and 494,385.2
    # (their difference is the printed loss, 111,414.8).
    assert worksheet_close(before, 605_800.0, 1)
    assert worksheet_close(after, 494_385.2, 1)
    assert worksheet_close(r.energy_loss / FT_LB, 111_414.8, 1)
    assert worksheet_close(r.energy_loss_normal / FT_LB, 59_382.3, 1)
    assert worksheet_close(r.energy_loss_tangential / FT_LB, 52_032.3, 1)
    assert round(100 * float(r.energy_loss) / float(r.kinetic_energy[0]), 1) == 18.4
    assert round(100 * float(r.energy_loss_normal) / float(r.kinetic_energy[0]), 1) == 9.8
    assert round(100 * float(r.energy_loss_tangential) / float(r.kinetic_energy[0]), 1) == 8.6
    assert bool(r.physical)


def test_worksheet_intermediate_coefficients():
    """m_bar, k^2 and A, B, C, D of the worksheet, from the matrix W of the model."""
    honda, ford = worksheet_vehicles()
    m_bar = honda.mass * ford.mass / (honda.mass + ford.mass) / SLUG
    assert worksheet_close(m_bar, 55.464, 3)
    assert worksheet_close(honda.yaw_inertia / honda.mass / FOOT**2, 20.199, 3)
    assert worksheet_close(ford.yaw_inertia / ford.mass / FOOT**2, 23.557, 3)
    # A, B, D from mu0 = (r A + (1 + e) B) / ((1 + e) D + r B), r = v_t / v_n = 1 here.
    a, b, c = 2.114, -0.475, 1.266  # B's sign flips with the t axis
    mu0 = (a + 1.1 * b) / (1.1 * (1 + c) + b)
    assert abs(float(critical_impulse_ratio(honda, ford, 0.0, 0.1)) - mu0) < 2e-3


def test_huang_collision_experiment():
    """Huang 7.4.1: L = 12 in, 30 deg, M/m = 3, e = 0: 8 mph and 75 % of the energy lost."""
    r = pendulum_collision_experiment(3.0, 12 * INCH, 30 * DEGREE, 0.0)
    assert round(float(r.impact_speed) / MPH) == 8
    assert abs(float(r.impact_speed) / MPH - 8.0) < 0.05
    assert float(r.energy_loss_fraction) == pytest.approx(0.75, abs=5e-3)
    # Energy conservation alone would give v = V sqrt(1 + M/m): half the true speed here.
    assert float(r.bob_speed) * math.sqrt(4.0) == pytest.approx(float(r.impact_speed) / 2)


def test_huang_experiment_agrees_with_collinear_impact():
    m, ratio, e = 0.01, 3.0, 0.4
    r = pendulum_collision_experiment(ratio, 0.3, 40 * DEGREE, e)
    c = collinear_impact(m, ratio * m, r.impact_speed, 0.0, e)
    assert float(c.post_velocity2) == pytest.approx(float(r.bob_speed), rel=1e-12)
    lost = float(c.energy_loss) / (0.5 * m * float(r.impact_speed) ** 2)
    assert lost == pytest.approx(float(r.energy_loss_fraction), rel=1e-12)


def test_seed_001_collinear_delta_v():
    """dV1 = (V10 - V20)(1 + e)/(1 + W1/W2), seed 001; checked with weights, not masses."""
    w1, w2 = 3000.0, 4500.0  # lb
    m1, m2 = (w * POUND_FORCE / STANDARD_GRAVITY for w in (w1, w2))
    r = collinear_impact(m1, m2, 40 * MPH, 10 * MPH, 0.2)
    assert -float(r.delta_v1) / MPH == pytest.approx(30.0 * 1.2 / (1 + w1 / w2), rel=1e-12)
    # momentum conserved, restitution as defined, energy balance
    assert m1 * float(r.delta_v1) + m2 * float(r.delta_v2) == pytest.approx(0.0, abs=1e-9)
    sep = float(r.post_velocity2 - r.post_velocity1)
    assert sep == pytest.approx(0.2 * 30 * MPH, rel=1e-12)
    ke = 0.5 * m1 * (40 * MPH) ** 2 + 0.5 * m2 * (10 * MPH) ** 2
    ke_after = 0.5 * m1 * float(r.post_velocity1) ** 2 + 0.5 * m2 * float(r.post_velocity2) ** 2
    assert float(r.energy_loss) == pytest.approx(ke - ke_after, rel=1e-10)


def test_seed_000_barrier_impulse():
    """Seed 000 eqs. 34-37: 4500 lb at 60 mph, 25 deg into a rigid barrier, ending parallel to it.

    The normal impulse is M V0 sin 25 deg, and a half-sine pulse of T = 0.3 s peaks at
    F_max = (pi / 2) P / T: printed 8,172/T, 27,239 lb (the last digit from 8,172 rounded).
    """
    mass = 4500 * POUND_FORCE / STANDARD_GRAVITY
    heading = 25 * DEGREE
    from invrecon.models.geometry import rotate

    # the impact centre lies on the barrier face straight across from the CG: a central impact
    centre = rotate(-heading, jnp.array([0.0, 0.9]))
    car = ImpactVehicle(
        mass, 3000.0, centre, heading, 60 * MPH * jnp.array([math.cos(heading), math.sin(heading)])
    )
    barrier = ImpactVehicle(1e15, 1e18, jnp.zeros(2), 0.0, jnp.zeros(2))
    r = planar_impact(car, barrier, -90 * DEGREE, 0.0, 0.0)
    assert float(r.impulse[0]) == pytest.approx(mass * 60 * MPH * math.sin(heading), rel=1e-9)
    assert float(r.post_velocity[0, 1]) == pytest.approx(0.0, abs=1e-9)  # parallel to the barrier
    peak = math.pi / 2 * float(r.impulse[0]) / 0.3 / POUND_FORCE
    assert peak == pytest.approx(27_239, rel=5e-4)
    assert peak * 0.3 == pytest.approx(8_172, rel=5e-4)


def test_seed_000_pole_push_away_impulse():
    """Seed 000 eqs. 45-47: impulse to push a pole (M 6.37 slug, k 7.95 ft, D 8.5 ft) clear.

    The seed's 'velocity of the pole at point a will be e V0' with e = 1.1 is planar impact
    mechanics with restitution 0.1 against a much heavier car: P = (1 + e) M k^2/(k^2 + D^2) V0.
    Printed 287 (287.7 truncated) lb*s at 60 mph and 95.9 lb*s at 20 mph.
    """
    pole_mass = 6.37 * SLUG
    pole = ImpactVehicle(
        mass=pole_mass,
        yaw_inertia=pole_mass * (7.95 * FOOT) ** 2,
        impact_centre=jnp.array([8.5, 0.0]) * FOOT,
        heading=0.0,  # the pole's axis lies across the car's path
        velocity=jnp.zeros(2),
    )
    for speed, printed, tolerance in ((88.0, 287.0, 1.0), (29.33, 95.9, 0.05)):
        car = ImpactVehicle(
            mass=1e7 * pole_mass,
            yaw_inertia=1e9 * pole_mass,
            impact_centre=jnp.array([2.0, 0.0]),
            heading=-90 * DEGREE,
            velocity=jnp.array([0.0, -speed * FOOT]),
        )
        r = planar_impact(pole, car, -90 * DEGREE, 0.1, 0.0)
        assert abs(float(r.impulse[0]) / POUND_FORCE - printed) <= tolerance
        assert float(r.separation_velocity[0]) == pytest.approx(0.1 * speed * FOOT, rel=1e-9)


def test_seed_000_luminaire_impulse_response():
    """Seed 000 eqs. 41-43: 250 lb*s on the pole: 5.28 rad/s and 84.11 ft/s at the impact point.

    (Eq. 41 prints 39.23 ft/s for 250/6.37 = 39.25; eq. 43's 84.11 uses 39.25.)
    """
    pole_mass = 6.37 * SLUG
    pole = ImpactVehicle(
        pole_mass,
        pole_mass * (7.95 * FOOT) ** 2,
        jnp.array([8.5, 0.0]) * FOOT,
        0.0,
        jnp.zeros(2),
    )
    car = ImpactVehicle(
        1e7 * pole_mass, 1e9 * pole_mass, jnp.zeros(2), -90 * DEGREE, jnp.array([0.0, -88.0 * FOOT])
    )
    r = planar_impact(pole, car, -90 * DEGREE, 0.1, 0.0)
    scale = 250 * POUND_FORCE / float(r.impulse[0])
    assert abs(float(r.delta_v[0]) * scale / FOOT - 39.25) < 0.005
    assert abs(abs(float(r.post_yaw_rate[0])) * scale - 5.28) < 0.005
    point_speed = (float(r.delta_v[0]) + abs(float(r.post_yaw_rate[0])) * 8.5 * FOOT) * scale
    assert abs(point_speed / FOOT - 84.11) < 0.01


# --------------------------------------------------------------------------------------------------
# 2. Invariants and limits


def random_impact(rng):
    """A random approaching configuration (vehicle 1's CG at the origin)."""
    while True:
        vehicles = []
        for _ in range(2):
            mass = rng.uniform(800, 2500)
            vehicles.append(
                ImpactVehicle(
                    mass=mass,
                    yaw_inertia=mass * rng.uniform(1.5, 3.0) ** 2,
                    impact_centre=jnp.array(rng.uniform(-2.5, 2.5, 2)),
                    heading=rng.uniform(-math.pi, math.pi),
                    velocity=jnp.array(rng.uniform(-25, 25, 2)),
                    yaw_rate=rng.uniform(-1.0, 1.0),
                )
            )
        angle = rng.uniform(-math.pi, math.pi)
        result = planar_impact(*vehicles, angle, 0.3, impulse_ratio_fraction=0.5)
        if float(result.approach_velocity[0]) < -1.0:
            return vehicles, angle


def cg_positions(v1, v2):
    """CG positions with vehicle 1 at the origin: both impact centres meet at one point."""
    from invrecon.models.geometry import rotate

    centre = rotate(v1.heading, v1.impact_centre)
    return jnp.zeros(2), centre - rotate(v2.heading, v2.impact_centre)


def momenta(vehicles, positions, velocities, yaw_rates, point):
    linear = sum(v.mass * vel for v, vel in zip(vehicles, velocities, strict=True))
    angular = 0.0
    for v, x, vel, w in zip(vehicles, positions, velocities, yaw_rates, strict=True):
        rel = x - point
        angular += v.yaw_inertia * w + v.mass * (rel[0] * vel[1] - rel[1] * vel[0])
    return np.asarray(linear), float(angular)


@pytest.mark.parametrize("seed", range(6))
def test_momentum_conserved_and_no_energy_created(seed):
    rng = np.random.default_rng(seed)
    (v1, v2), angle = random_impact(rng)
    positions = cg_positions(v1, v2)
    e = rng.uniform(0, 1)
    fraction = rng.uniform(0, 1)
    r = planar_impact(v1, v2, angle, e, impulse_ratio_fraction=fraction)
    point = jnp.array(rng.uniform(-20, 20, 2))
    before = momenta((v1, v2), positions, (v1.velocity, v2.velocity), (v1.yaw_rate, v2.yaw_rate), point)
    after = momenta((v1, v2), positions, tuple(r.post_velocity), tuple(r.post_yaw_rate), point)
    scale = float(v1.mass * 25)
    np.testing.assert_allclose(after[0], before[0], atol=1e-9 * scale)
    assert after[1] == pytest.approx(before[1], abs=1e-9 * scale * 20)
    assert float(r.energy_loss) >= -1e-9 * float(r.kinetic_energy[0])
    assert float(r.energy_loss_normal) >= 0.0
    assert float(r.energy_loss_normal + r.energy_loss_tangential) == pytest.approx(
        float(r.energy_loss), rel=1e-9
    )
    assert float(r.separation_velocity[0]) == pytest.approx(-e * float(r.approach_velocity[0]))
    assert bool(r.physical) and float(r.impulse[0]) > 0.0


@pytest.mark.parametrize("seed", range(4))
def test_critical_ratio_ends_tangential_sliding(seed):
    (v1, v2), angle = random_impact(np.random.default_rng(10 + seed))
    r = planar_impact(v1, v2, angle, 0.2, impulse_ratio_fraction=1.0)
    assert abs(float(r.separation_velocity[1])) < 1e-9 * abs(float(r.approach_velocity[1])) + 1e-12
    mu0 = critical_impulse_ratio(v1, v2, angle, 0.2)
    same = planar_impact(v1, v2, angle, 0.2, mu0)
    np.testing.assert_allclose(np.asarray(same.impulse), np.asarray(r.impulse), rtol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_elastic_frictionless_impact_conserves_energy(seed):
    (v1, v2), angle = random_impact(np.random.default_rng(20 + seed))
    r = planar_impact(v1, v2, angle, 1.0, 0.0)
    assert float(r.energy_loss) == pytest.approx(0.0, abs=1e-9 * float(r.kinetic_energy[0]))
    assert float(r.impulse[1]) == 0.0


def test_swapping_vehicles_gives_the_same_answer_permuted():
    (v1, v2), angle = random_impact(np.random.default_rng(30))
    r = planar_impact(v1, v2, angle, 0.4, impulse_ratio_fraction=0.7)
    s = planar_impact(v2, v1, angle + math.pi, 0.4, impulse_ratio_fraction=0.7)
    np.testing.assert_allclose(np.asarray(s.impulse), np.asarray(r.impulse), rtol=1e-10)
    np.testing.assert_allclose(np.asarray(s.impulse_global), -np.asarray(r.impulse_global), rtol=1e-10)
    for field in ("post_velocity", "post_yaw_rate", "delta_v", "delta_v_components", "pdof"):
        np.testing.assert_allclose(
            np.asarray(getattr(s, field))[::-1],
            np.asarray(getattr(r, field)),
            rtol=1e-9,
            atol=1e-12,
        )
    assert float(s.energy_loss) == pytest.approx(float(r.energy_loss), rel=1e-10)


def test_mirror_image_gives_the_mirrored_answer():
    """Reflect the collision in the global x axis: yaw rates, PDOF and lateral parts change sign."""
    honda, ford = worksheet_vehicles()
    r = planar_impact(honda, ford, 0.0, 0.1, impulse_ratio_fraction=1.0)

    def mirror(v):
        flip = jnp.array([1.0, -1.0])
        return ImpactVehicle(
            v.mass,
            v.yaw_inertia,
            v.impact_centre * flip,
            -v.heading,
            v.velocity * flip,
            -v.yaw_rate,
        )

    m = planar_impact(mirror(honda), mirror(ford), 0.0, 0.1, impulse_ratio_fraction=1.0)
    flip = np.array([1.0, -1.0])
    np.testing.assert_allclose(np.asarray(m.post_velocity), np.asarray(r.post_velocity) * flip, rtol=1e-10)
    np.testing.assert_allclose(np.asarray(m.post_yaw_rate), -np.asarray(r.post_yaw_rate), rtol=1e-10)
    np.testing.assert_allclose(np.asarray(m.pdof), -np.asarray(r.pdof), rtol=1e-10)
    np.testing.assert_allclose(np.asarray(m.clock), 12 - np.asarray(r.clock))
    assert float(m.critical_impulse_ratio) == pytest.approx(-float(r.critical_impulse_ratio))


@pytest.mark.parametrize("restitution", [0.0, 0.35, 1.0])
def test_collinear_formula_agrees_with_planar_impact(restitution):
    m1, m2 = 1400.0, 2100.0
    v1 = ImpactVehicle(m1, 2500.0, jnp.array([2.1, 0.0]), 0.0, jnp.array([20.0, 0.0]))
    v2 = ImpactVehicle(m2, 4200.0, jnp.array([-2.6, 0.0]), 0.0, jnp.array([5.0, 0.0]))
    # vehicle 1 runs into the back of vehicle 2: the normal points from 2 into 1, i.e. -x
    r = planar_impact(v1, v2, math.pi, restitution, impulse_ratio_fraction=1.0)
    c = collinear_impact(m1, m2, 20.0, 5.0, restitution)
    assert float(r.post_velocity[0, 0]) == pytest.approx(float(c.post_velocity1), rel=1e-12)
    assert float(r.post_velocity[1, 0]) == pytest.approx(float(c.post_velocity2), rel=1e-12)
    assert float(r.energy_loss) == pytest.approx(float(c.energy_loss), rel=1e-9, abs=1e-6)
    assert float(r.critical_impulse_ratio) == pytest.approx(0.0, abs=1e-15)
    assert list(np.asarray(r.clock)) == [12.0, 6.0]  # frontal for the bullet, rear for the target


def test_clock_directions():
    pdofs = jnp.array([0.0, 90.0, 180.0, -90.0, -51.7, 38.3, 14.0, 16.0]) * DEGREE
    assert list(np.asarray(clock_direction(pdofs))) == [12, 3, 6, 9, 10, 1, 12, 1]


def test_central_collision_effective_mass_energy_and_bev():
    m1, m2, v = 1200.0, 1800.0, 20.0
    r = central_collision(m1, m2, v, 0.2, 1.0e6, 1.0e6)
    me = m1 * m2 / (m1 + m2)
    assert float(r.effective_mass) == pytest.approx(me)
    # crush energy = kinetic energy lost up to the common velocity (collinear impact with e = 0)
    plastic = collinear_impact(m1, m2, v, 0.0, 0.0)
    assert float(r.crush_energy) == pytest.approx(float(plastic.energy_loss), rel=1e-12)
    assert float(r.dissipated_energy) == pytest.approx(
        float(collinear_impact(m1, m2, v, 0.0, 0.2).energy_loss), rel=1e-12
    )
    assert float(jnp.sum(r.crush_energy_split)) == pytest.approx(float(r.crush_energy), rel=1e-12)
    bev = np.asarray(r.barrier_equivalent_velocity)
    np.testing.assert_allclose(0.5 * np.array([m1, m2]) * bev**2, np.asarray(r.crush_energy_split))
    # a stiffer vehicle absorbs less energy
    stiff = central_collision(m1, m2, v, 0.2, 3.0e6, 1.0e6)
    assert float(stiff.crush_energy_split[0]) == pytest.approx(0.25 * float(stiff.crush_energy))
    # equal masses and stiffnesses: each vehicle's BEV is half the closing speed
    equal = central_collision(m1, m1, v, 0.0, 1.0, 1.0)
    np.testing.assert_allclose(np.asarray(equal.barrier_equivalent_velocity), v / 2)
    np.testing.assert_allclose(
        np.asarray(r.delta_v),
        [
            -float(collinear_impact(m1, m2, v, 0.0, 0.2).delta_v1),
            float(collinear_impact(m1, m2, v, 0.0, 0.2).delta_v2),
        ],
    )


# --------------------------------------------------------------------------------------------------
# CRASH linear momentum and the angular momentum check


def test_crash_linear_momentum_recovers_impact_speeds_of_the_worksheet():
    honda, ford = worksheet_vehicles()
    r = worksheet_result()
    s = crash_linear_momentum(
        honda.mass, ford.mass, -90 * DEGREE, 0.0, r.post_velocity[0], r.post_velocity[1]
    )
    np.testing.assert_allclose(np.asarray(s.impact_speed), 73.363 * FOOT, rtol=1e-12)
    np.testing.assert_allclose(
        np.asarray(s.delta_v),
        np.asarray(r.post_velocity) - np.stack([honda.velocity, ford.velocity]),
        atol=1e-10,
    )
    assert float(s.condition_number) == pytest.approx(1.0)
    from invrecon.models.geometry import rotate

    arms = jnp.stack([rotate(v.heading, v.impact_centre) for v in (honda, ford)])
    residual = angular_momentum_residuals(
        jnp.array([honda.mass, ford.mass]),
        jnp.array([honda.yaw_inertia, ford.yaw_inertia]),
        arms,
        s.impact_velocity,
        jnp.zeros(2),
        r.post_velocity,
        r.post_yaw_rate,
    )
    assert float(jnp.max(jnp.abs(residual))) < 1e-8 * float(honda.yaw_inertia)
    # the residual detects a wrong impact centre
    wrong = angular_momentum_residuals(
        jnp.array([honda.mass, ford.mass]),
        jnp.array([honda.yaw_inertia, ford.yaw_inertia]),
        arms * 0.5,
        s.impact_velocity,
        jnp.zeros(2),
        r.post_velocity,
        r.post_yaw_rate,
    )
    assert float(jnp.min(jnp.abs(wrong))) > 1e3


@pytest.mark.parametrize("degrees", [90.0, 45.0, 20.0, 170.0])
def test_condition_number_matches_numpy(degrees):
    a, b = 0.3, 0.3 + degrees * DEGREE
    u = np.array([[math.cos(a), math.cos(b)], [math.sin(a), math.sin(b)]])
    assert float(approach_condition_number(a, b)) == pytest.approx(np.linalg.cond(u), rel=1e-10)


# --------------------------------------------------------------------------------------------------
# 3-4. Gradients, jit, vmap


def test_gradient_matches_finite_differences():
    honda, ford = worksheet_vehicles()

    def honda_delta_v(speed, restitution, fraction):
        f = ImpactVehicle(
            ford.mass, ford.yaw_inertia, ford.impact_centre, ford.heading, jnp.stack([speed, 0.0])
        )
        r = planar_impact(honda, f, 0.0, restitution, impulse_ratio_fraction=fraction)
        return r.delta_v[0] + r.energy_loss / 1e5 + r.post_yaw_rate[0]

    x = (22.36, 0.1, 0.8)
    grads = jax.jit(jax.grad(honda_delta_v, argnums=(0, 1, 2)))(*x)
    honda_delta_v = jax.jit(honda_delta_v)
    for i, g in enumerate(grads):
        h = 1e-6
        up = list(x)
        down = list(x)
        up[i] += h
        down[i] -= h
        fd = (honda_delta_v(*up) - honda_delta_v(*down)) / (2 * h)
        assert float(g) == pytest.approx(float(fd), rel=1e-6)


def test_gradient_finite_at_zero_delta_v():
    """With zero closing speed (zero impulse) the gradient through the PDOF and |dV| is finite."""

    def f(speed):
        a = ImpactVehicle(1500.0, 2500.0, jnp.array([2.0, 0.0]), 0.0, jnp.stack([speed, 0.0]))
        b = ImpactVehicle(1500.0, 2500.0, jnp.array([-2.0, 0.0]), 0.0, jnp.zeros(2))
        r = planar_impact(a, b, math.pi, 0.5, 0.0)
        return jnp.sum(r.pdof) + jnp.sum(r.delta_v)

    assert math.isfinite(float(jax.grad(f)(0.0)))


def test_jit_and_vmap_equal_the_plain_loop():
    honda, ford = worksheet_vehicles()

    def run(restitution, fraction):
        return planar_impact(honda, ford, 0.0, restitution, impulse_ratio_fraction=fraction)

    e = jnp.array([0.0, 0.1, 0.5, 1.0])
    mu = jnp.array([1.0, 0.5, 0.0, 0.9])
    batched = jax.vmap(run)(e, mu)
    jitted = jax.jit(run)
    for i in range(4):
        compiled = jitted(e[i], mu[i])
        for field in ("impulse", "post_velocity", "post_yaw_rate", "energy_loss", "pdof"):
            np.testing.assert_allclose(
                np.asarray(getattr(batched, field))[i],
                np.asarray(getattr(compiled, field)),
                rtol=1e-12,
                atol=1e-12,
            )
    for i in (0, 3):  # eager (op by op) runs are slow: two suffice
        plain = run(float(e[i]), float(mu[i]))
        compiled = jitted(e[i], mu[i])
        for field in ("impulse", "post_velocity", "post_yaw_rate", "energy_loss", "pdof"):
            np.testing.assert_allclose(
                np.asarray(getattr(batched, field))[i],
                np.asarray(getattr(plain, field)),
                rtol=1e-12,
                atol=1e-12,
            )
            np.testing.assert_allclose(
                np.asarray(getattr(compiled, field)),
                np.asarray(getattr(plain, field)),
                rtol=1e-12,
                atol=1e-12,
            )
    speeds = jnp.linspace(10.0, 30.0, 3)
    momentum = jax.vmap(
        lambda s: (
            crash_linear_momentum(1.0, 2.0, 0.0, 1.0, jnp.array([s, 0.0]), jnp.array([0.0, s])).impact_speed
        )
    )(speeds)
    for i, s in enumerate(speeds):
        np.testing.assert_allclose(
            np.asarray(momentum[i]),
            np.asarray(
                crash_linear_momentum(
                    1.0, 2.0, 0.0, 1.0, jnp.array([s, 0.0]), jnp.array([0.0, s])
                ).impact_speed
            ),
            rtol=1e-12,
        )
    huang = jax.jit(jax.vmap(lambda r: pendulum_collision_experiment(r, 0.3, 0.5, 0.0).impact_speed))
    np.testing.assert_allclose(
        np.asarray(huang(jnp.array([1.0, 3.0]))),
        [float(pendulum_collision_experiment(r, 0.3, 0.5, 0.0).impact_speed) for r in (1.0, 3.0)],
        rtol=1e-12,
    )


# --------------------------------------------------------------------------------------------------
# 6. Bad input


def test_bad_mass_inertia_and_restitution():
    honda, ford = worksheet_vehicles()
    light = ImpactVehicle(0.0, honda.yaw_inertia, honda.impact_centre, honda.heading, honda.velocity)
    with pytest.raises(ValueError, match=r"^impact\.vehicles\[0\]\.mass = 0 kg: a mass must be positive$"):
        validate_planar_impact(light, ford, 0.0, 0.1)
    flat = ImpactVehicle(ford.mass, -1.0, ford.impact_centre, ford.heading, ford.velocity)
    with pytest.raises(ValueError, match=r"impact\.vehicles\[1\]\.yaw_inertia = -1 kg\*m\^2"):
        validate_planar_impact(honda, flat, 0.0, 0.1)
    with pytest.raises(
        ValueError,
        match=r"^impact\.restitution = 1\.2 is outside \[0, 1\]: above 1 the collision would "
        "create kinetic energy",
    ):
        validate_planar_impact(honda, ford, 0.0, 1.2)
    with pytest.raises(ValueError, match=r"impact\.restitution = -0\.1 is outside \[0, 1\]"):
        validate_planar_impact(honda, ford, 0.0, -0.1)
    validate_planar_impact(honda, ford, 0.0, 0.1)


def test_impact_centre_outside_the_outline():
    honda, ford = worksheet_vehicles()
    outline_honda = (184.8 * INCH, 67.7 * INCH, 78.0 * INCH)
    outline_ford = (212.0 * INCH, 78.2 * INCH, 94.0 * INCH)
    validate_planar_impact(honda, ford, 0.0, 0.1, outlines=(outline_honda, outline_ford))
    far = ImpactVehicle(
        ford.mass,
        ford.yaw_inertia,
        jnp.array([94.0 * INCH + 1.2, 0.0]),
        ford.heading,
        ford.velocity,
    )
    with pytest.raises(
        ValueError,
        match=r"^impact\.vehicles\[1\]\.impact_centre = \(3\.588, 0\.000\) m lies 1\.20 m outside",
    ):
        validate_planar_impact(honda, far, 0.0, 0.1, outlines=(outline_honda, outline_ford))


def test_separating_vehicles_are_refused():
    honda, ford = worksheet_vehicles()
    with pytest.raises(ValueError, match=r"separating, not approaching.*crush_plane_angle = 180\.00 deg"):
        validate_planar_impact(honda, ford, math.pi, 0.1)


def test_unphysical_impulse_ratio_is_refused():
    honda, ford = worksheet_vehicles()
    check_physical_impulse(worksheet_result())
    too_much = planar_impact(honda, ford, 0.0, 0.1, impulse_ratio_fraction=4.0)
    assert not bool(too_much.physical)
    with pytest.raises(ValueError, match=r"^impact\.impulse_ratio = 3\.155 creates .* J of kinetic"):
        check_physical_impulse(too_much)
    tensile = planar_impact(honda, ford, 0.0, 0.1, -5.0)
    assert not bool(tensile.physical)
    with pytest.raises(ValueError, match=r"^impact\.impulse_ratio = -5 gives a tensile normal impulse"):
        check_physical_impulse(tensile)
    with pytest.raises(TypeError, match="exactly one"):
        planar_impact(honda, ford, 0.0, 0.1)
