"""CRASH3 damage analysis: crush energy, crush coefficients, energy correction and damage delta-V.

Every function here is a pure JAX function of arrays (float64, SI units), safe under ``jit``,
``grad`` and ``vmap``. Input checks that must raise live in :mod:`invrecon.validation` (plain
Python), which the case loader and the command line call before any JAX code runs.

The crush model is the CRASH3 linear force per unit width (seed 001, eq. 1)

.. math:: F = A + B C

with A [N/m] the force per unit width at which residual crush begins, B [N/m^2] its slope, and
G = A^2 / (2 B) [N] the energy per unit width absorbed without residual crush.

Conventions
-----------
SAE axes, as CRASH3: x forward, y right. The principal direction of force (PDOF) is the direction
the force on the vehicle comes from, clockwise from the forward axis (0 = 12 o'clock,
90 = 3 o'clock).
A profile's depths C1..Cn are equally spaced over the damage width; on the front and the rear, C1 is
at the left (-y) end; on the left and right sides, C1 is at the front (+x) end. These are invrecon's
conventions (stated in vehicle axes so that no viewing direction is needed); a case file may put C1
at the other end (``c1_end``), and :mod:`invrecon.case.crush` turns its profile into this order.

References
----------
seed 001: R.R. McHenry, B.G. McHenry, "The Algorithms of CRASH" (damage analysis, eqs. 1 to 14 and
33 to 36; Table 1; the Prasad conversions; the revised energy correction factor, eq. (1) of its
"Updates" section).
seed 000: FHWA, "Application of Mechanics to Roadside Safety", sections 2 and 5 (vehicle on a rigid
pole as a linear spring, eqs. 9 to 12 and 51, 52; pole and side stiffnesses).
seed 003: C.Y. Huang, "Vehicle Crash Dynamics", ch. 7 (absorbed energy 1/2 m_e p^2 of the
effective mass m_e and the approach velocity p).
"""

from __future__ import annotations

import jax.numpy as jnp

from invrecon.models.geometry import safe_sqrt
from invrecon.units import CENTIMETRE
from invrecon.validation import (
    CRASH3_ECF_LIMIT,
    ECF_FORMS,
    FACE_NORMAL_DIRECTION,
    REVISED_ECF_FRICTION,
    REVISED_ECF_LIMIT,
    SIDES,
)

_TINY = 1e-30


# --------------------------------------------------------------------------------------------
# Profile integrals and crush energy (seed 001, eqs. 1 to 6)
# --------------------------------------------------------------------------------------------


def _segments(depths: jnp.ndarray, width: jnp.ndarray):
    depths = jnp.asarray(depths, dtype=float)
    n = depths.shape[-1]
    spacing = jnp.asarray(width, dtype=float) / (n - 1)
    return depths[..., :-1], depths[..., 1:], spacing


def profile_area(depths: jnp.ndarray, width: jnp.ndarray) -> jnp.ndarray:
    r"""Plan-view damage area alpha of a piecewise-linear crush profile.

    .. math:: \alpha = \int_0^L C\,d\ell = \sum_i \frac{\Delta}{2}(C_i + C_{i+1}), \quad
              \Delta = \frac{L}{n - 1}

    Parameters
    ----------
    depths : array (..., n)
        Residual crush depths C1..Cn, equally spaced over the width [m].
    width : array
        Damage width L [m].

    Returns
    -------
    array
        alpha [m^2] (seed 001, eqs. 4 and 5), exact for the piecewise-linear profile.
    """
    a, b, spacing = _segments(depths, width)
    return spacing * jnp.sum(0.5 * (a + b), axis=-1)


def profile_first_moment(depths: jnp.ndarray, width: jnp.ndarray) -> jnp.ndarray:
    r"""First moment beta of the damage area about the undeformed face.

    .. math:: \beta = \int_0^L \frac{C^2}{2}\,d\ell
              = \sum_i \frac{\Delta}{6}\left(C_i^2 + C_i C_{i+1} + C_{i+1}^2\right)

    Parameters
    ----------
    depths : array (..., n)
        Residual crush depths C1..Cn, equally spaced over the width [m].
    width : array
        Damage width L [m].

    Returns
    -------
    array
        beta [m^3] (seed 001, eqs. 4 and 5), exact for the piecewise-linear profile.
    """
    a, b, spacing = _segments(depths, width)
    return spacing * jnp.sum((a * a + a * b + b * b) / 6.0, axis=-1)


def _lateral_moment(depths: jnp.ndarray, width: jnp.ndarray) -> jnp.ndarray:
    """int_0^L l C(l) dl for the piecewise-linear profile, l measured from C1 [m^3]."""
    a, b, spacing = _segments(depths, width)
    n = jnp.asarray(depths).shape[-1]
    start = spacing * jnp.arange(n - 1)
    return spacing * jnp.sum(start * 0.5 * (a + b) + spacing * (a / 6.0 + b / 3.0), axis=-1)


def crush_energy(
    depths: jnp.ndarray,
    width: jnp.ndarray,
    A: jnp.ndarray,
    B: jnp.ndarray,
    G: jnp.ndarray | None = None,
) -> jnp.ndarray:
    r"""Energy absorbed by a measured crush profile, CRASH3 (seed 001, eqs. 2 to 5).

    .. math:: E = \int_0^L \int_0^C (A + B c)\,dc\,d\ell + G L = A\alpha + B\beta + G L

    integrated exactly over the piecewise-linear profile through the depths C1..Cn.

    Assumptions: crush resistance per unit width linear in the crush (eq. 1), uniform along the
    face and through its height; depths measured normal to the undeformed face; G = A^2/(2B) unless
    given (eq. 14, the no-damage energy when the slope B also holds below residual crush).

    Parameters
    ----------
    depths : array (..., n)
        Residual crush depths C1..Cn, n = 2, 4 or 6, equally spaced over the width [m].
    width : array
        Damage width L [m].
    A : array
        Force per unit width at the onset of residual crush [N/m].
    B : array
        Crush stiffness per unit width [N/m^2].
    G : array, optional
        No-damage energy per unit width [N]; default A^2/(2B).

    Returns
    -------
    array
        Absorbed energy E [J], before any energy correction factor.

    Notes
    -----
    For six points this is CRASH3's familiar
    E = (L/5)[A/2 (C1 + 2C2 + 2C3 + 2C4 + 2C5 + C6) + B/6 (C1^2 + 2C2^2 + ... + C1C2 + ...) + 5G].

    Examples
    --------
    >>> float(crush_energy(jnp.array([0.3, 0.3]), 1.6, 50000.0, 600000.0))  # doctest: +ELLIPSIS
    70533.3...
    """
    G = G if G is not None else no_damage_energy(A, B)
    return A * profile_area(depths, width) + B * profile_first_moment(depths, width) + G * width


def uniform_crush_energy(
    crush: jnp.ndarray,
    width: jnp.ndarray,
    A: jnp.ndarray,
    B: jnp.ndarray,
    G: jnp.ndarray | None = None,
) -> jnp.ndarray:
    r"""Energy absorbed by uniform crush C over the width L (seed 001, eq. 6).

    .. math:: E = \left(A C + \frac{B}{2} C^2 + G\right) L

    Parameters
    ----------
    crush : array
        Uniform residual crush C [m].
    width : array
        Damage width L [m].
    A, B : array
        Crush coefficients [N/m], [N/m^2].
    G : array, optional
        No-damage energy per unit width [N]; default A^2/(2B) (eq. 6 as printed).

    Returns
    -------
    array
        Absorbed energy E [J].
    """
    G = G if G is not None else no_damage_energy(A, B)
    return (A * crush + 0.5 * B * crush**2 + G) * width


def no_damage_energy(A: jnp.ndarray, B: jnp.ndarray) -> jnp.ndarray:
    r"""No-damage energy per unit width G = A^2 / (2B) [N] (seed 001, text before eq. 4, eq. 14)."""
    return A**2 / (2.0 * B)


# --------------------------------------------------------------------------------------------
# Coefficient conversions (seed 001, eqs. 10 to 14; Prasad)
# --------------------------------------------------------------------------------------------


def coefficients_from_campbell(
    b0: jnp.ndarray, b1: jnp.ndarray, test_mass: jnp.ndarray, width: jnp.ndarray
) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    r"""CRASH3 A, B, G from Campbell's intercept b0 and slope b1 (seed 001, eqs. 12 to 14).

    .. math:: A = \frac{b_0 b_1 M_s}{L}, \quad B = \frac{b_1^2 M_s}{L}, \quad
              G = \frac{A^2}{2B} = \frac{b_0^2 M_s}{2L}

    Parameters
    ----------
    b0 : array
        Barrier speed at which residual crush begins [m/s].
    b1 : array
        Slope of barrier speed against residual crush [1/s] ((m/s)/m).
    test_mass : array
        Standard test mass M_s [kg].
    width : array
        Damage (vehicle) width L of the barrier tests [m].

    Returns
    -------
    A : array
        [N/m]
    B : array
        [N/m^2]
    G : array
        [N]

    Examples
    --------
    Seed 001 Table 1, 71-74 Compact (3400 lb, 71.4 in, 3.0 mph, 1.35 mph/in) gives A = 154.6 lb/in.
    """
    A = b0 * b1 * test_mass / width
    B = b1**2 * test_mass / width
    G = b0**2 * test_mass / (2.0 * width)
    return A, B, G


def campbell_from_coefficients(
    A: jnp.ndarray, B: jnp.ndarray, test_mass: jnp.ndarray, width: jnp.ndarray
) -> tuple[jnp.ndarray, jnp.ndarray]:
    r"""Campbell's b0, b1 from CRASH3 A and B (seed 001, eqs. 10 and 11).

    .. math:: b_0 = A\sqrt{\frac{L}{B M_s}}, \quad b_1 = \sqrt{\frac{B L}{M_s}}

    Parameters
    ----------
    A : array
        [N/m]
    B : array
        [N/m^2], positive.
    test_mass : array
        Standard test mass M_s [kg].
    width : array
        Damage (vehicle) width L [m].

    Returns
    -------
    b0 : array
        [m/s]
    b1 : array
        [1/s]
    """
    b1 = jnp.sqrt(B * width / test_mass)
    b0 = A / (b1 * test_mass / width)
    return b0, b1


def coefficients_from_prasad(
    d0: jnp.ndarray, d1: jnp.ndarray
) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    r"""CRASH3 A, B, G from Prasad's d0 [sqrt(N)] and d1 [sqrt(N)/cm] (seed 001, 'Conversions').

    Prasad writes the energy per unit width as (d0 + d1 C)^2 / 2 with C in cm, so A = d0 d1 [N/cm],
    B = d1^2 [N/cm^2] and G = d0^2/2 [N]; the seed prints the same in US units,
    A = 0.57101 d0 d1 lb/in and B = 1.45036 d1^2 lb/in^2.

    Parameters
    ----------
    d0 : array
        [sqrt(N)]
    d1 : array
        [sqrt(N)/cm]

    Returns
    -------
    A : array
        [N/m]
    B : array
        [N/m^2]
    G : array
        [N]
    """
    A = d0 * d1 / CENTIMETRE
    B = d1**2 / CENTIMETRE**2
    G = 0.5 * d0**2
    return A, B, G


def prasad_from_coefficients(A: jnp.ndarray, B: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    r"""Prasad's d0 [sqrt(N)] and d1 [sqrt(N)/cm] from CRASH3 A [N/m] and B [N/m^2].

    The inverse of :func:`coefficients_from_prasad`: d1 = sqrt(B) cm, d0 = A / sqrt(B), so that
    d0^2/2 = A^2/(2B) = G.
    """
    d1 = jnp.sqrt(B) * CENTIMETRE
    d0 = A / jnp.sqrt(B)
    return d0, d1


# --------------------------------------------------------------------------------------------
# Energy correction factor (seed 001, eqs. 33, 34 and the revised factor)
# --------------------------------------------------------------------------------------------


def energy_correction_factor(
    angle: jnp.ndarray, form: str = "crash3", friction: jnp.ndarray = REVISED_ECF_FRICTION
) -> jnp.ndarray:
    r"""Energy correction factor for an oblique principal force (seed 001).

    ``form="crash3"``: :math:`1 + \tan^2\alpha` (eq. 34, from F_R = F_N/cos a and C_R = C_N/cos a,
    eq. 33), with :math:`|\alpha|` limited to 45 deg so that the factor is at most 2.

    ``form="revised"``: :math:`1 + \mu_v \tan|\alpha|` (seed 001, 'Energy Correction Factor',
    eq. (1) of that section), with :math:`|\alpha|` limited to 60 deg (about 1.95 at mu_v = 0.55).

    The angle is capped at the limit, as CRASH3 does (the limit is
    :func:`invrecon.validation.correction_angle_limit`): only the correction is capped, while the
    full PDOF still sets the moment arm (:func:`signed_moment_arm`) and the direction of the delta-V
    (:func:`delta_v_components`).

    Parameters
    ----------
    angle : array
        Angle alpha between the principal force and the normal of the damaged face [rad].
    form : {"crash3", "revised"}
        Which factor (a static choice, not traced).
    friction : array
        Tangential friction mu_v of the revised factor [-]; ignored by ``"crash3"``.

    Returns
    -------
    array
        The factor [-] that multiplies the crush energy of eq. 5.
    """
    if form == "crash3":
        a = jnp.clip(angle, -CRASH3_ECF_LIMIT, CRASH3_ECF_LIMIT)
        return 1.0 + jnp.tan(a) ** 2
    if form == "revised":
        a = jnp.clip(angle, -REVISED_ECF_LIMIT, REVISED_ECF_LIMIT)
        return 1.0 + friction * jnp.abs(jnp.tan(a))
    raise ValueError(f"energy correction form {form!r} is not one of {ECF_FORMS}")


def crush_direction_angle(pdof: jnp.ndarray, side: str) -> jnp.ndarray:
    """Angle between the principal force and the normal of the damaged face [rad], in (-pi, pi].

    Parameters
    ----------
    pdof : array
        Principal direction of force, clockwise from the forward axis [rad].
    side : {"front", "rear", "left", "right"}
        The damaged face (static). Its outward normal points at 0, 180, -90 and 90 deg.
    """
    delta = pdof - FACE_NORMAL_DIRECTION[side]
    return jnp.arctan2(jnp.sin(delta), jnp.cos(delta))


# --------------------------------------------------------------------------------------------
# Speeds and delta-V (seed 001, eqs. 7, 9, 35, 36; seed 003)
# --------------------------------------------------------------------------------------------


def energy_equivalent_speed(energy: jnp.ndarray, mass: jnp.ndarray) -> jnp.ndarray:
    r"""Energy-equivalent (barrier-equivalent) speed (seed 001, eq. 7).

    .. math:: EES = \sqrt{2E/M}

    Parameters
    ----------
    energy : array
        Crush energy of the vehicle [J].
    mass : array
        Vehicle mass [kg].

    Returns
    -------
    array
        The speed of a full-width rigid-barrier impact that absorbs the same energy [m/s].
    """
    return safe_sqrt(2.0 * energy / mass)


def effective_mass_factor(yaw_radius_of_gyration: jnp.ndarray, moment_arm: jnp.ndarray):
    r"""Effective-mass factor gamma = k^2 / (k^2 + h^2) (seed 001, after eq. 36).

    Parameters
    ----------
    yaw_radius_of_gyration : array
        k, with k^2 = I_z / M [m].
    moment_arm : array
        h, perpendicular distance from the centre of mass to the line of the principal force [m].

    Returns
    -------
    array
        gamma [-], in (0, 1]; the effective mass at the damage centroid is gamma M.
    """
    k2 = yaw_radius_of_gyration**2
    return k2 / (k2 + moment_arm**2)


def principal_force_moment_arm(pdof: jnp.ndarray, point_x: jnp.ndarray, point_y: jnp.ndarray) -> jnp.ndarray:
    """Moment arm h of a principal force through a point (seed 001, Figure 17).

    The force comes from the direction ``pdof`` (clockwise from forward), so it acts along
    u = -(cos pdof, sin pdof) through the point (x, y); h = |x u_y - y u_x|.

    Parameters
    ----------
    pdof : array
        Principal direction of force [rad].
    point_x, point_y : array
        The point of application (the damage centroid) in vehicle axes, x forward, y right [m].

    Returns
    -------
    array
        h [m], non-negative.
    """
    return jnp.abs(point_x * jnp.sin(pdof) - point_y * jnp.cos(pdof))


def signed_moment_arm(pdof: jnp.ndarray, point_x: jnp.ndarray, point_y: jnp.ndarray) -> jnp.ndarray:
    r"""Signed moment arm of a principal force through a point: positive when it yaws the vehicle
    clockwise seen from above (SAE, z down).

    .. math:: h_s = x f_y - y f_x, \quad f = -(\cos\theta, \sin\theta)

    with theta the PDOF (the force comes from theta, so it acts along f); |h_s| is
    :func:`principal_force_moment_arm`.

    Parameters
    ----------
    pdof : array
        Principal direction of force, clockwise from forward [rad].
    point_x, point_y : array
        The point of application (the damage centroid or the impact centre) in vehicle axes [m].

    Returns
    -------
    array
        h_s [m].
    """
    return -point_x * jnp.sin(pdof) + point_y * jnp.cos(pdof)


def delta_v_components(delta_v: jnp.ndarray, pdof: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    r"""Longitudinal and lateral components of a delta-V along the principal force, vehicle axes.

    .. math:: (\Delta V_x, \Delta V_y) = -\Delta V (\cos\theta, \sin\theta)

    Parameters
    ----------
    delta_v : array
        Magnitude of the CG's speed change [m/s].
    pdof : array
        Principal direction of force, clockwise from forward [rad].

    Returns
    -------
    longitudinal, lateral : array
        [m/s], x forward, y right (a frontal impact gives a negative longitudinal delta-V).
    """
    return -delta_v * jnp.cos(pdof), -delta_v * jnp.sin(pdof)


def yaw_rate_change(
    mass: jnp.ndarray, yaw_inertia: jnp.ndarray, delta_v: jnp.ndarray, arm: jnp.ndarray
) -> jnp.ndarray:
    r"""Change of yaw rate from the impulse of a principal force (angular impulse about the CG).

    .. math:: \Delta\omega = \frac{M \Delta V h_s}{I_z}

    The impulse M dV acts along the principal force at the signed arm h_s
    (:func:`signed_moment_arm`).

    Parameters
    ----------
    mass : array
        [kg]
    yaw_inertia : array
        I_z [kg m^2].
    delta_v : array
        Magnitude of the CG's speed change [m/s].
    arm : array
        Signed moment arm h_s [m].

    Returns
    -------
    array
        Delta-omega [rad/s], clockwise positive.
    """
    return mass * delta_v * arm / yaw_inertia


def damage_centroid(
    depths: jnp.ndarray,
    width: jnp.ndarray,
    offset: jnp.ndarray,
    face_distance: jnp.ndarray,
    side: str,
) -> tuple[jnp.ndarray, jnp.ndarray]:
    r"""Centroid of the plan-view damage area in vehicle axes (CRASH3's common-velocity point).

    Seed 001 (text before eq. 35): "the common velocity is reached at the centroid of the damaged
    area". Depthwise the centroid lies beta/alpha inside the undeformed face; along the face it is
    int l C dl / alpha from C1, both exact for the piecewise-linear profile.

    Parameters
    ----------
    depths : array (n,)
        Crush depths C1..Cn [m] (C1 at the left end of the front or rear, the front end of a side).
    width : array
        Damage width L [m].
    offset : array
        Position of the centre of the damage width along the face: from the vehicle centre line,
        positive to the right, for the front and rear; from the centre of mass, positive forward,
        for the sides [m].
    face_distance : array
        Distance from the centre of mass to the undeformed face: to the front, to the rear, or to
        the side (half the width) [m], positive.
    side : {"front", "rear", "left", "right"}
        The damaged face (static).

    Returns
    -------
    x, y : array
        The centroid [m], x forward, y right. With no crush, the centre of the damage width on the
        face.
    """
    alpha = profile_area(depths, width)
    has_area = alpha > _TINY
    safe_alpha = jnp.where(has_area, alpha, 1.0)
    depth = jnp.where(has_area, profile_first_moment(depths, width) / safe_alpha, 0.0)
    along = jnp.where(has_area, _lateral_moment(depths, width) / safe_alpha, 0.5 * width)
    if side == "front":
        return face_distance - depth, offset - 0.5 * width + along
    if side == "rear":
        return -face_distance + depth, offset - 0.5 * width + along
    if side == "right":
        return offset + 0.5 * width - along, face_distance - depth
    if side == "left":
        return offset + 0.5 * width - along, -face_distance + depth
    raise ValueError(f"side {side!r} is not one of {SIDES}")


def damage_delta_v(
    total_energy: jnp.ndarray,
    mass1: jnp.ndarray,
    mass2: jnp.ndarray,
    gamma1: jnp.ndarray = 1.0,
    gamma2: jnp.ndarray = 1.0,
) -> tuple[jnp.ndarray, jnp.ndarray]:
    r"""Approach-period delta-V of two vehicles from their crush energy (seed 001, eqs. 35, 36).

    .. math:: \Delta V_1 = \sqrt{\frac{2\gamma_1(E_1 + E_2)}{M_1(1 + \gamma_1 M_1/\gamma_2 M_2)}},
              \quad
              \Delta V_2 = \sqrt{\frac{2\gamma_2(E_1 + E_2)}{M_2(1 + \gamma_2 M_2/\gamma_1 M_1)}}

    Assumptions: the damage centroids reach a common velocity; restitution is neglected (CRASH3);
    the energies already include any energy correction factor. M1 dV1 = M2 dV2.

    Parameters
    ----------
    total_energy : array
        E1 + E2 [J].
    mass1, mass2 : array
        Vehicle masses [kg].
    gamma1, gamma2 : array
        Effective-mass factors k^2/(k^2 + h^2) [-] (:func:`effective_mass_factor`); 1 for central
        impacts.

    Returns
    -------
    dv1, dv2 : array
        Speed changes of the centres of mass up to the common velocity [m/s].
    """
    dv1 = safe_sqrt(2.0 * gamma1 * total_energy / (mass1 * (1.0 + gamma1 * mass1 / (gamma2 * mass2))))
    dv2 = safe_sqrt(2.0 * gamma2 * total_energy / (mass2 * (1.0 + gamma2 * mass2 / (gamma1 * mass1))))
    return dv1, dv2


def damage_delta_v_with_restitution(
    total_energy: jnp.ndarray,
    mass1: jnp.ndarray,
    mass2: jnp.ndarray,
    restitution: jnp.ndarray,
    gamma1: jnp.ndarray = 1.0,
    gamma2: jnp.ndarray = 1.0,
) -> tuple[jnp.ndarray, jnp.ndarray]:
    r"""Total delta-V of two vehicles, approach and restitution, from the crush energy.

    .. math:: \Delta V_i = (1 + e)\,\Delta V_{i,c}

    with :math:`\Delta V_{i,c}` from eqs. 35 and 36 (:func:`damage_delta_v`).

    Source: the crush energy from barrier-fitted coefficients is the energy absorbed up to the
    common velocity, 1/2 m_e p^2 with the effective mass m_e and the approach velocity p (seed 003,
    section 7.4); the restitution phase then adds e times the approach impulse, as in seed 001's
    collinear relation dV1 = (V10 - V20)(1 + e)/(1 + W1/W2). Seed 001 reports that neglecting this
    underestimates the total delta-V by 3.9-15.5% at 30 in of crush and 8.9-58.2% at 10 in.

    Parameters
    ----------
    total_energy : array
        E1 + E2 [J].
    mass1, mass2 : array
        [kg]
    restitution : array
        Coefficient of restitution e [-], in [0, 1].
    gamma1, gamma2 : array
        Effective-mass factors [-].

    Returns
    -------
    dv1, dv2 : array
        [m/s]
    """
    dv1, dv2 = damage_delta_v(total_energy, mass1, mass2, gamma1, gamma2)
    return (1.0 + restitution) * dv1, (1.0 + restitution) * dv2


def barrier_delta_v(
    energy: jnp.ndarray,
    mass: jnp.ndarray,
    gamma: jnp.ndarray = 1.0,
    restitution: jnp.ndarray = 0.0,
) -> jnp.ndarray:
    r"""Delta-V of a single vehicle against a fixed rigid barrier from its crush energy.

    .. math:: \Delta V = (1 + e)\sqrt{2\gamma E / M}

    eqs. 35 with M2 -> infinity (gamma = 1: full-width central impact, eq. 7, the EES);
    restitution as in :func:`damage_delta_v_with_restitution`.

    Parameters
    ----------
    energy : array
        Crush energy [J].
    mass : array
        [kg]
    gamma : array
        Effective-mass factor of an eccentric impact [-].
    restitution : array
        e [-].

    Returns
    -------
    array
        [m/s]
    """
    return (1.0 + restitution) * safe_sqrt(2.0 * gamma * energy / mass)


def pole_impact_speed(max_crush: jnp.ndarray, mass: jnp.ndarray, stiffness: jnp.ndarray):
    r"""Impact speed of a vehicle stopped by a narrow rigid pole, linear crush (seed 000, eq. 52).

    .. math:: \tfrac12 K X_{max}^2 = \tfrac12 M V_0^2 \;\Rightarrow\; V_0 = X_{max}\sqrt{K/M}

    Assumptions: the vehicle is a particle (force through the centre of mass), the front is a
    linear spring of stiffness K (seed 000 section 5: about 18,000 lb/ft in 20 mph pole tests), and
    the vehicle stops at the maximum (dynamic) crush.

    Parameters
    ----------
    max_crush : array
        Maximum dynamic crush X_max [m].
    mass : array
        [kg]
    stiffness : array
        K [N/m].

    Returns
    -------
    array
        V0 [m/s].
    """
    return max_crush * jnp.sqrt(stiffness / mass)


def pole_max_crush(speed: jnp.ndarray, mass: jnp.ndarray, stiffness: jnp.ndarray):
    r"""Maximum crush X_max = V0 sqrt(M/K) of a vehicle on a rigid pole (seed 000, eqs. 10 to 12).

    Parameters
    ----------
    speed : array
        Impact speed V0 [m/s].
    mass : array
        [kg]
    stiffness : array
        K [N/m].

    Returns
    -------
    array
        X_max [m]; seed 000: 1800 lb, 18,000 lb/ft, 20 mph gives 1.632 ft (printed).
    """
    return speed * jnp.sqrt(mass / stiffness)


def pole_time_to_max_crush(mass: jnp.ndarray, stiffness: jnp.ndarray) -> jnp.ndarray:
    r"""Time to maximum crush on a rigid pole, t = (pi/2) sqrt(M/K) [s] (seed 000, eq. 10).

    X = (V0/w) sin(w t) with w = sqrt(K/M) peaks at w t = pi/2; seed 000 prints t = 0.088 s for
    1800 lb and 18,000 lb/ft.
    """
    return 0.5 * jnp.pi * jnp.sqrt(mass / stiffness)
