"""CRASH3 damage analysis (invrecon.models.crush) against seeds 000 and 001."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invrecon.models import crush
from invrecon.units import DEGREE, FOOT, INCH, MPH, POUND_FORCE, STANDARD_GRAVITY

LB_PER_IN = POUND_FORCE / INCH
LB_PER_IN2 = POUND_FORCE / INCH**2
WEIGHT_LB = POUND_FORCE / STANDARD_GRAVITY  # kg of mass per lb of weight

# Seed 001, Table 1 (SEED_VALUES.md section 1):
# W lb, L in, b0 mph, b1 mph/in, A lb/in, B lb/in^2, G lb.
TABLE_1 = [
    ("71-72 Std. Full Size", 4500, 79.2, 6.85, 0.88, 274.6, 35.27, 1068.6),
    ("73-74 Std. Full Size", 4500, 79.2, 7.5, 0.90, 307.5, 36.89, 1281.1),
    ("73-74 Intermediate", 4000, 76.8, 7.5, 0.90, 281.8, 33.82, 1174.3),
    ("71-74 Compact", 3400, 71.4, 3.0, 1.35, 154.6, 69.57, 171.78),
    ("71-74 Subcompact", 2500, 62.2, 3.0, 1.35, 130.5, 58.72, 144.94),
]


@pytest.mark.parametrize("row", TABLE_1, ids=[r[0] for r in TABLE_1])
def test_campbell_table_1(row):
    """Eqs. 12-14 reproduce Table 1 to 0.5% (the table rounds b0, b1 and uses g = 386 in/s^2)."""
    _, weight, width, b0, b1, A, B, G = row
    mass = weight * WEIGHT_LB
    got = crush.coefficients_from_campbell(b0 * MPH, b1 * MPH / INCH, mass, width * INCH)
    for value, printed, unit in zip(got, (A, B, G), (LB_PER_IN, LB_PER_IN2, POUND_FORCE), strict=True):
        assert float(value) / unit == pytest.approx(printed, rel=0.005)
    back = crush.campbell_from_coefficients(got[0], got[1], mass, width * INCH)
    assert float(back[0]) == pytest.approx(b0 * MPH, rel=1e-12)
    assert float(back[1]) == pytest.approx(b1 * MPH / INCH, rel=1e-12)


def test_g_is_a_squared_over_two_b():
    A, B, G = crush.coefficients_from_campbell(2.2, 15.0, 1500.0, 1.7)
    assert float(G) == pytest.approx(float(crush.no_damage_energy(A, B)), rel=1e-12)


def test_prasad_conversion_factors():
    """Seed 001 prints A = 0.57101 d0 d1 lb/in and B = 1.45036 d1^2 lb/in^2."""
    d0, d1 = 90.0, 12.0
    A, B, G = crush.coefficients_from_prasad(d0, d1)
    assert float(A) / LB_PER_IN == pytest.approx(0.57101 * d0 * d1, rel=2e-5)
    assert float(B) / LB_PER_IN2 == pytest.approx(1.45036 * d1**2, rel=2e-5)
    assert float(G) == pytest.approx(float(crush.no_damage_energy(A, B)), rel=1e-12)
    back = crush.prasad_from_coefficients(A, B)
    np.testing.assert_allclose([float(back[0]), float(back[1])], [d0, d1], rtol=1e-12)


def test_uniform_profile_equals_closed_form():
    """Eq. 5 over a flat profile of 2, 4 or 6 points is eq. 6."""
    A, B, width, depth = 55_000.0, 900_000.0, 1.6, 0.35
    expected = crush.uniform_crush_energy(depth, width, A, B)
    for n in (2, 4, 6):
        got = crush.crush_energy(jnp.full(n, depth), width, A, B)
        assert float(got) == pytest.approx(float(expected), rel=1e-13)


def test_irregular_profile_hand_integral():
    """C = 0.1, 0.4, 0.2, 0.0 over 1.5 m (spacing 0.5 m), integrated by hand segment by segment.

    alpha = 0.5*(0.25 + 0.30 + 0.10) = 0.325 m^2
    beta  = 0.5/6*[(0.01 + 0.04 + 0.16) + (0.16 + 0.08 + 0.04) + (0.04 + 0 + 0)] = 0.5/6*0.53 m^3
    """
    depths = jnp.array([0.1, 0.4, 0.2, 0.0])
    alpha = 0.325
    beta = 0.5 / 6.0 * 0.53
    assert float(crush.profile_area(depths, 1.5)) == pytest.approx(alpha, rel=1e-13)
    assert float(crush.profile_first_moment(depths, 1.5)) == pytest.approx(beta, rel=1e-13)
    A, B, G = 40_000.0, 700_000.0, 1500.0
    energy = crush.crush_energy(depths, 1.5, A, B, G)
    assert float(energy) == pytest.approx(A * alpha + B * beta + G * 1.5, rel=1e-13)


def test_profile_integral_against_fine_quadrature():
    rng = np.random.default_rng(3)
    depths = rng.uniform(0.0, 0.6, 6)
    fine = np.linspace(0.0, 1.7, 200_001)
    profile = np.interp(fine, np.linspace(0.0, 1.7, 6), depths)
    energy = np.trapezoid(3e4 * profile + 8e5 * profile**2 / 2, fine) + 500.0 * 1.7
    assert float(crush.crush_energy(jnp.asarray(depths), 1.7, 3e4, 8e5, 500.0)) == pytest.approx(
        energy, rel=1e-8
    )


def test_energy_correction_crash3():
    assert float(crush.energy_correction_factor(0.0)) == 1.0
    assert float(crush.energy_correction_factor(30 * DEGREE)) == pytest.approx(4.0 / 3.0)
    assert float(crush.energy_correction_factor(-30 * DEGREE)) == pytest.approx(4.0 / 3.0)
    # Limited to 45 deg: the factor never exceeds 2 (seed 001).
    assert float(crush.energy_correction_factor(45 * DEGREE)) == pytest.approx(2.0)
    assert float(crush.energy_correction_factor(70 * DEGREE)) == pytest.approx(2.0)


def test_energy_correction_revised():
    f = crush.energy_correction_factor
    assert float(f(30 * DEGREE, "revised", 0.4)) == pytest.approx(1 + 0.4 * math.tan(math.pi / 6))
    assert float(f(-30 * DEGREE, "revised", 0.4)) == pytest.approx(1 + 0.4 * math.tan(math.pi / 6))
    # Seed 001: limited to 60 deg "so that the maximum value of ECF is approximately 1.95".
    assert float(f(60 * DEGREE, "revised")) == pytest.approx(1.95, abs=0.005)
    assert float(f(80 * DEGREE, "revised")) == pytest.approx(float(f(60 * DEGREE, "revised")))
    with pytest.raises(ValueError, match="not one of"):
        f(0.1, "other")


def test_crush_direction_angle():
    assert float(crush.crush_direction_angle(350 * DEGREE, "front")) == pytest.approx(-10 * DEGREE)
    assert float(crush.crush_direction_angle(100 * DEGREE, "right")) == pytest.approx(10 * DEGREE)
    assert float(crush.crush_direction_angle(-80 * DEGREE, "left")) == pytest.approx(10 * DEGREE)
    assert float(crush.crush_direction_angle(170 * DEGREE, "rear")) == pytest.approx(-10 * DEGREE)


def test_ees_and_barrier_inverts_uniform_energy():
    """A full-width barrier test: E = 1/2 M v^2, and eq. 9 is linear in the crush."""
    mass, width = 1500.0, 1.7
    A, B, _ = crush.coefficients_from_campbell(2.2, 14.0, mass, width)
    for depth in (0.1, 0.4, 0.7):
        energy = crush.uniform_crush_energy(depth, width, A, B)
        assert float(crush.energy_equivalent_speed(energy, mass)) == pytest.approx(2.2 + 14.0 * depth)
        assert float(crush.barrier_delta_v(energy, mass, restitution=0.1)) == pytest.approx(
            1.1 * (2.2 + 14.0 * depth)
        )


def test_damage_delta_v_momentum_and_energy():
    """Eqs. 35, 36: M1 dV1 = M2 dV2, and the energy is 1/2 m_e v_rel^2 at the centroids."""
    m1, m2, g1, g2, energy = 1400.0, 1900.0, 0.8, 0.6, 90_000.0
    dv1, dv2 = crush.damage_delta_v(energy, m1, m2, g1, g2)
    assert float(m1 * dv1) == pytest.approx(float(m2 * dv2), rel=1e-12)
    e1, e2 = g1 * m1, g2 * m2  # effective masses
    relative = float(dv1) / g1 + float(dv2) / g2  # centroid speed changes add to v_rel
    assert 0.5 * e1 * e2 / (e1 + e2) * relative**2 == pytest.approx(energy, rel=1e-12)
    # Swapping the vehicles swaps the results.
    s2, s1 = crush.damage_delta_v(energy, m2, m1, g2, g1)
    assert float(s1) == pytest.approx(float(dv1)) and float(s2) == pytest.approx(float(dv2))
    r1, r2 = crush.damage_delta_v_with_restitution(energy, m1, m2, 0.2, g1, g2)
    assert float(r1) == pytest.approx(1.2 * float(dv1)) and float(r2) == pytest.approx(1.2 * float(dv2))


def test_central_collinear_limit():
    """gamma = 1: seed 001's collinear dV1 = (V10 - V20)/(1 + W1/W2) with e = 0."""
    m1, m2, closing = 1200.0, 1800.0, 20.0
    energy = 0.5 * m1 * m2 / (m1 + m2) * closing**2
    dv1, _ = crush.damage_delta_v(energy, m1, m2)
    assert float(dv1) == pytest.approx(closing / (1 + m1 / m2), rel=1e-12)


def test_moment_arm_and_gamma():
    # A force from 12 o'clock through a point 1 m to the right: arm 1 m.
    assert float(crush.principal_force_moment_arm(0.0, 2.0, 1.0)) == pytest.approx(1.0)
    # From 3 o'clock through a point 0.5 m ahead of the CG: arm 0.5 m.
    assert float(crush.principal_force_moment_arm(90 * DEGREE, 0.5, 0.9)) == pytest.approx(0.5)
    assert float(crush.effective_mass_factor(1.5, 0.0)) == 1.0
    assert float(crush.effective_mass_factor(1.5, 1.5)) == pytest.approx(0.5)


def test_signed_moment_arm_yaw_rate_and_components():
    # From 12 o'clock (pushing rearward) through a point 1 m to the right: turns the nose right,
    # clockwise (+); through a point 1 m to the left, anticlockwise.
    assert float(crush.signed_moment_arm(0.0, 2.0, 1.0)) == pytest.approx(1.0)
    assert float(crush.signed_moment_arm(0.0, 2.0, -1.0)) == pytest.approx(-1.0)
    # From 3 o'clock (pushing left) through a point ahead of the CG: anticlockwise.
    assert float(crush.signed_moment_arm(90 * DEGREE, 0.5, 0.9)) == pytest.approx(-0.5)
    rng = np.random.default_rng(3)
    for pdof, x, y in rng.uniform(-4.0, 4.0, (20, 3)):
        signed = float(crush.signed_moment_arm(pdof, x, y))
        assert abs(signed) == pytest.approx(float(crush.principal_force_moment_arm(pdof, x, y)), abs=1e-12)
        # The arm is the cross product of the point with the unit force: r x f.
        f = -np.array([math.cos(pdof), math.sin(pdof)])
        assert signed == pytest.approx(x * f[1] - y * f[0], abs=1e-12)
    longitudinal, lateral = crush.delta_v_components(6.2, -30 * DEGREE)
    # AiDamage, RICSAC test 1 vehicle 1 (Neades App. E): 6.2 m/s at -30 deg is (-5.37, 3.10) m/s.
    assert (float(longitudinal), float(lateral)) == pytest.approx((-5.37, 3.10), abs=0.005)
    # Angular impulse M dV h = I d omega.
    assert float(crush.yaw_rate_change(1500.0, 2500.0, 5.0, 0.4)) == pytest.approx(1500 * 5 * 0.4 / 2500)
    grad = jax.grad(lambda p: crush.signed_moment_arm(p, 2.0, 0.5))(0.3)
    assert float(grad) == pytest.approx(-2.0 * math.cos(0.3) - 0.5 * math.sin(0.3), rel=1e-12)


def test_damage_centroid():
    depths = jnp.array([0.0, 0.6])  # a wedge, deepest at the right end of the front
    x, y = crush.damage_centroid(depths, 1.2, 0.1, 2.0, "front")
    # Triangle: area centroid 2/3 of the way from C1, depth centroid beta/alpha = C/3... of 0.6.
    assert float(y) == pytest.approx(0.1 - 0.6 + 0.8)
    assert float(x) == pytest.approx(2.0 - (0.6**2 / 6 * 1.2) / (0.3 * 1.2))
    x, y = crush.damage_centroid(jnp.full(4, 0.2), 2.0, -0.3, 0.9, "left")
    assert float(x) == pytest.approx(-0.3) and float(y) == pytest.approx(-0.9 + 0.1)
    x, y = crush.damage_centroid(jnp.zeros(2), 1.0, 0.0, 0.9, "right")  # no crush: finite
    assert float(x) == 0.0 and float(y) == pytest.approx(0.9)


def test_pole_seed_000():
    """Seed 000: 1800 lb on an 18,000 lb/ft pole at 20 mph: X_max = 1.632 ft at t = 0.088 s.

    The exact spring gives 1.635 ft; the printed 1.632 is 0.2% lower (rounded w), hence 0.3%.
    """
    mass, stiffness = 1800 * WEIGHT_LB, 18_000 * POUND_FORCE / FOOT
    x_max = crush.pole_max_crush(20 * MPH, mass, stiffness)
    assert float(x_max) / FOOT == pytest.approx(1.632, rel=0.003)
    assert float(crush.pole_time_to_max_crush(mass, stiffness)) == pytest.approx(0.088, abs=5e-4)
    assert float(crush.pole_impact_speed(x_max, mass, stiffness)) == pytest.approx(20 * MPH)


def _energy(params, depths):
    A, B, width = params
    return crush.crush_energy(depths, width, A, B)


def test_grad_against_finite_differences():
    depths = jnp.array([0.12, 0.3, 0.34, 0.28, 0.2, 0.05])
    params = jnp.array([45_000.0, 800_000.0, 1.6])
    grad = jax.grad(_energy)(params, depths)
    for i in range(3):
        step = jnp.zeros(3).at[i].set(1e-6 * params[i])
        fd = (_energy(params + step, depths) - _energy(params - step, depths)) / (2 * step[i])
        assert float(grad[i]) == pytest.approx(float(fd), rel=1e-7)
    grad_depths = jax.grad(lambda d: crush.crush_energy(d, 1.6, 45_000.0, 800_000.0))(depths)
    assert np.all(np.isfinite(np.asarray(grad_depths)))
    # Finite at the kinks: zero energy, zero angle, zero crush.
    assert math.isfinite(float(jax.grad(crush.energy_equivalent_speed)(0.0, 1500.0)))
    kink = float(jax.grad(lambda a: crush.energy_correction_factor(a, "revised"))(0.0))
    assert abs(kink) <= crush.REVISED_ECF_FRICTION  # a subgradient of mu |tan a| at 0
    gx = jax.grad(lambda d: crush.damage_centroid(d, 1.0, 0.0, 2.0, "front")[0])(jnp.zeros(2))
    assert np.all(np.isfinite(np.asarray(gx)))


def test_jit_and_vmap_match_loop():
    rng = np.random.default_rng(0)
    depths = jnp.asarray(rng.uniform(0, 0.5, (7, 6)))
    widths = jnp.asarray(rng.uniform(1.0, 1.8, 7))
    f = lambda d, w: crush.crush_energy(d, w, 40_000.0, 700_000.0)  # noqa: E731
    loop = np.array([float(f(d, w)) for d, w in zip(depths, widths, strict=True)])
    np.testing.assert_allclose(np.asarray(jax.vmap(f)(depths, widths)), loop, rtol=1e-14)
    np.testing.assert_allclose(np.asarray(jax.jit(jax.vmap(f))(depths, widths)), loop, rtol=1e-14)
    angles = jnp.linspace(-1.2, 1.2, 9)
    for form in crush.ECF_FORMS:
        g = jax.jit(lambda a, form=form: crush.energy_correction_factor(a, form))
        loop = [float(crush.energy_correction_factor(a, form)) for a in angles]
        np.testing.assert_allclose(np.asarray(jax.vmap(g)(angles)), loop, rtol=1e-14)
    dv = jax.jit(jax.vmap(crush.damage_delta_v))(
        jnp.array([5e4, 9e4]), jnp.array([1e3, 1.4e3]), jnp.array([2e3, 1.5e3]),
        jnp.array([0.9, 0.7]), jnp.array([1.0, 0.5]),
    )  # fmt: skip
    for i in range(2):
        one = crush.damage_delta_v(
            [5e4, 9e4][i], [1e3, 1.4e3][i], [2e3, 1.5e3][i], [0.9, 0.7][i], [1.0, 0.5][i]
        )
        assert float(dv[0][i]) == pytest.approx(float(one[0]), rel=1e-14)
        assert float(dv[1][i]) == pytest.approx(float(one[1]), rel=1e-14)
