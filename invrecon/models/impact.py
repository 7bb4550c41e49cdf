"""Impact momentum models: collinear, CRASH momentum, planar impact mechanics, central collisions.

Axes are SAE: x forward (or east), y right (or south), z down; headings and yaw rates are positive
clockwise seen from above. A vehicle's frame has x forward and y right. Every model here treats the
impact as instantaneous: the vehicles do not move during contact, and tire forces during the contact
are ignored (seed 001 lists what this costs).

Planar impact mechanics (Brach) works in the impact frame (n, t): the contact normal ``n`` points
at ``crush_plane_angle`` from the global x axis (clockwise seen from above), from vehicle 2 into
vehicle 1, so the impulse on vehicle 1 along ``+n`` is compressive; the crush plane holds ``t``,
which is ``n`` turned 90 deg clockwise seen from above (in SAE axes (n, t, z) is right-handed). The impulse
ratio ``mu = P_t / P_n`` is signed in this frame. Brach's worksheet draws y up, so its ``t`` points
the other way and its ``mu`` has the opposite sign for the same collision; giving ``mu`` as a
fraction of the critical ratio ``mu0`` (``impulse_ratio_fraction``) is the same in both.

References
----------
seed 001: McHenry, "The Algorithms of CRASH" (collinear delta-V, trajectory momentum solution).
seed 002: Brach, Capser et al., SAE 2020-01-0639, Appendix A (planar impact mechanics worksheet);
    R. M. Brach and R. M. Brach, "Vehicle Accident Analysis and Reconstruction Methods", SAE, ch. 4.
seed 003: Huang, "Vehicle Crash Dynamics", section 7.4 (central collisions, effective mass).
seed 000: FHWA, "Application of Mechanics to Roadside Safety", section 2 (momentum).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from invrecon.models.geometry import TINY, cross, rotate, safe_divide, safe_norm, unrotate
from invrecon.units import STANDARD_GRAVITY
from invrecon.validation import validate_impact_centre, validate_restitution
from invrecon.vehicle import pytree

MAX_CONDITION_NUMBER = 10.0
"""Largest 2-norm condition number of the approach-direction matrix [u1 u2] that the CRASH linear
momentum solution accepts: 10 means approach directions at least 11.4 deg from parallel, and that a
1 % error in the separation momentum changes the impact momenta by at most 10 %."""

# --------------------------------------------------------------------------------------------------
# Collinear impact (seed 001)


@pytree
class CollinearImpact:
    """Result of :func:`collinear_impact`.

    Attributes
    ----------
    post_velocity1, post_velocity2 : [m/s] velocities along the line of impact after the impact.
    delta_v1, delta_v2 : [m/s] signed velocity changes (post minus pre).
    energy_loss : [J] kinetic energy dissipated.
    """

    post_velocity1: Array
    post_velocity2: Array
    delta_v1: Array
    delta_v2: Array
    energy_loss: Array


def collinear_impact(mass1, mass2, velocity1, velocity2, restitution) -> CollinearImpact:
    """Central, collinear impact of two bodies with a coefficient of restitution.

    Assumes a central impact (the impulse passes through both centres of gravity) along one line,
    no external forces during contact, and restitution defined by the separation speed
    ``v2' - v1' = e (v1 - v2)``.

    Parameters
    ----------
    mass1, mass2 : [kg] masses, > 0.
    velocity1, velocity2 : [m/s] velocities along the line before the impact; vehicle 1 closes on
        vehicle 2 when ``velocity1 > velocity2``.
    restitution : [-] coefficient of restitution e, in [0, 1].

    Returns
    -------
    CollinearImpact

    Notes
    -----
    Seed 001, first equation (collinear delta-V):

    .. math:: \\Delta V_1 = \\frac{V_{10} - V_{20}}{1 + W_1/W_2} (1 + \\epsilon)

    here with masses for weights; ``delta_v1 = -Delta V_1`` (vehicle 1 slows) and
    ``delta_v2 = (m1/m2) Delta V_1``. The energy loss is
    ``1/2 m1 m2/(m1 + m2) (V10 - V20)^2 (1 - e^2)`` (seed 003, section 7.4).

    Examples
    --------
    A 1800 lb car at 30 mph into a stopped 3600 lb car, e = 0: delta-V 20 mph.

    >>> from invrecon.units import MPH, POUND_FORCE, STANDARD_GRAVITY
    >>> m = 1800 * POUND_FORCE / STANDARD_GRAVITY
    >>> r = collinear_impact(m, 2 * m, 30 * MPH, 0.0, 0.0)
    >>> round(float(-r.delta_v1 / MPH), 3)
    20.0
    """
    closing = velocity1 - velocity2
    delta_v1 = -closing * (1.0 + restitution) / (1.0 + mass1 / mass2)
    delta_v2 = -delta_v1 * mass1 / mass2
    effective = mass1 * mass2 / (mass1 + mass2)
    return CollinearImpact(
        post_velocity1=velocity1 + delta_v1,
        post_velocity2=velocity2 + delta_v2,
        delta_v1=delta_v1,
        delta_v2=delta_v2,
        energy_loss=0.5 * effective * closing**2 * (1.0 - restitution**2),
    )


# --------------------------------------------------------------------------------------------------
# CRASH trajectory (momentum) solution (seed 001)


@pytree
class LinearMomentumSolution:
    """Result of :func:`crash_linear_momentum`.

    Attributes
    ----------
    impact_speed : [m/s] shape (2,), each vehicle's speed along its approach direction at impact
        (negative if the solution runs the vehicle backwards: a sign of bad evidence).
    impact_velocity : [m/s] shape (2, 2), global velocity vectors at impact.
    delta_v : [m/s] shape (2, 2), global velocity changes (separation minus impact).
    condition_number : [-] 2-norm condition number of [u1 u2] (see :data:`MAX_CONDITION_NUMBER`).
    """

    impact_speed: Array
    impact_velocity: Array
    delta_v: Array
    condition_number: Array


def approach_condition_number(approach_angle1, approach_angle2):
    """2-norm condition number of the matrix [u1 u2] of unit approach directions.

    Parameters
    ----------
    approach_angle1, approach_angle2 : [rad] directions of the impact velocities, clockwise from
        the global x axis.

    Returns
    -------
    [-] ``sqrt((1 + |cos phi|) / (1 - |cos phi|))`` with ``phi`` the angle between the directions:
    1 for perpendicular approaches, infinite for parallel (or opposite) ones.

    Notes
    -----
    The singular values of [u1 u2] are ``sqrt(1 +- cos phi)``. The condition number bounds how much
    a relative error in the total separation momentum is amplified in the two impact momenta; it is
    a property of the geometry alone (the masses only rescale the unknowns).
    """
    cosine = jnp.abs(jnp.cos(approach_angle1 - approach_angle2))
    cosine = jnp.minimum(cosine, 1.0 - 1e-15)
    return jnp.sqrt((1.0 + cosine) / (1.0 - cosine))


def crash_linear_momentum(
    mass1, mass2, approach_angle1, approach_angle2, separation_velocity1, separation_velocity2
) -> LinearMomentumSolution:
    """Impact speeds from the separation velocities and the approach directions (CRASH).

    Assumes an isolated system during the impact (tire and other external forces ignored) and known
    directions of travel at impact; the speeds along them are the unknowns.

    Parameters
    ----------
    mass1, mass2 : [kg] masses, > 0.
    approach_angle1, approach_angle2 : [rad] directions of the impact velocities, clockwise from the
        global x axis (the headings, when the vehicles were not sliding sideways).
    separation_velocity1, separation_velocity2 : [m/s] shape (2,), global velocities at separation
        (from a trajectory analysis, e.g. SPIN2).

    Returns
    -------
    LinearMomentumSolution

    Notes
    -----
    Conservation of linear momentum (seed 001, "CRASH Trajectory Algorithms"):

    .. math::

        m_1 V_1 \\mathbf{u}_1 + m_2 V_2 \\mathbf{u}_2 = m_1 \\mathbf{v}_1' + m_2 \\mathbf{v}_2'

    two equations in the impact speeds V1, V2, solved by Cramer's rule:
    ``V1 = (P x u2) / (m1 u1 x u2)``, ``V2 = (u1 x P) / (m2 u1 x u2)``, ``P`` the total momentum.
    The determinant ``u1 x u2 = sin(phi)`` vanishes for parallel approach directions; check
    ``condition_number``.
    """
    u1 = jnp.stack([jnp.cos(approach_angle1), jnp.sin(approach_angle1)])
    u2 = jnp.stack([jnp.cos(approach_angle2), jnp.sin(approach_angle2)])
    momentum = mass1 * jnp.asarray(separation_velocity1) + mass2 * jnp.asarray(separation_velocity2)
    determinant = cross(u1, u2)
    speed1 = safe_divide(cross(momentum, u2), mass1 * determinant)
    speed2 = safe_divide(cross(u1, momentum), mass2 * determinant)
    impact_velocity = jnp.stack([speed1 * u1, speed2 * u2])
    separation = jnp.stack([jnp.asarray(separation_velocity1), jnp.asarray(separation_velocity2)])
    return LinearMomentumSolution(
        impact_speed=jnp.stack([speed1, speed2]),
        impact_velocity=impact_velocity,
        delta_v=separation - impact_velocity,
        condition_number=approach_condition_number(approach_angle1, approach_angle2),
    )


def angular_momentum_residuals(
    mass,
    yaw_inertia,
    impact_centre,
    impact_velocity,
    impact_yaw_rate,
    separation_velocity,
    separation_yaw_rate,
):
    """Each vehicle's change of angular momentum about the impact centre (zero if consistent).

    A single impulse through the impact centre exerts no moment about it, so each vehicle's angular
    momentum about that point is conserved (and so is the system's about any point). CRASH2's
    assumption is used: positions and headings do not change between impact and separation.

    Parameters
    ----------
    mass : [kg] shape (2,).
    yaw_inertia : [kg m^2] shape (2,).
    impact_centre : [m] shape (2, 2), the impact centre relative to each CG, global components.
    impact_velocity, separation_velocity : [m/s] shape (2, 2), global velocities.
    impact_yaw_rate, separation_yaw_rate : [rad/s] shape (2,).

    Returns
    -------
    [N m s] shape (2,): ``I_i (w_i' - w_i) - r_i x m_i (v_i' - v_i)`` for each vehicle.

    Notes
    -----
    Seed 001 ("a reactivation and refinement of the angular momentum solution") and seed 000,
    eqs. 39-40 (combined linear and angular momentum of one body).
    """
    mass = jnp.asarray(mass)
    linear_change = mass[:, None] * (jnp.asarray(separation_velocity) - jnp.asarray(impact_velocity))
    angular_change = jnp.asarray(yaw_inertia) * (
        jnp.asarray(separation_yaw_rate) - jnp.asarray(impact_yaw_rate)
    )
    return angular_change - cross(jnp.asarray(impact_centre), linear_change)


# --------------------------------------------------------------------------------------------------
# Planar impact mechanics (Brach; seed 002 Appendix A)


@pytree
class ImpactVehicle:
    """One vehicle's inputs to :func:`planar_impact`, or a fixed body's (:func:`fixed_body`).

    Attributes
    ----------
    mass : [kg] > 0; ``inf`` for a fixed body.
    yaw_inertia : [kg m^2] > 0; ``inf`` for a fixed body.
    impact_centre : [m] shape (2,), the impact centre relative to the CG in the vehicle frame
        (x forward, y right).
    heading : [rad] clockwise from the global x axis.
    velocity : [m/s] shape (2,), global velocity of the CG before the impact.
    yaw_rate : [rad/s] before the impact, clockwise positive.
    """

    mass: Array | float
    yaw_inertia: Array | float
    impact_centre: Array
    heading: Array | float
    velocity: Array
    yaw_rate: Array | float = 0.0


@pytree
class PlanarImpact:
    """Result of :func:`planar_impact`; per-vehicle fields have a leading axis of 2.

    Attributes
    ----------
    impulse : [N s] shape (2,), (P_n, P_t) on vehicle 1 in the impact frame.
    impulse_global : [N s] shape (2,), the impulse on vehicle 1 in global axes (minus on vehicle 2).
    impulse_ratio : [-] mu = P_t / P_n used.
    critical_impulse_ratio : [-] mu0, the ratio that ends tangential sliding at the impact centre.
    post_velocity : [m/s] shape (2, 2), global CG velocities after the impact.
    post_yaw_rate : [rad/s] shape (2,).
    yaw_rate_change : [rad/s] shape (2,), post minus pre yaw rate.
    delta_v : [m/s] shape (2,), magnitudes of the CG velocity changes.
    delta_v_components : [m/s] shape (2, 2), (longitudinal, lateral) changes in each vehicle frame.
    pdof : [rad] shape (2,), principal direction of force: where the force on the vehicle comes
        from, clockwise from its forward axis, in (-pi, pi].
    clock : [-] shape (2,), the PDOF as a clock direction 1..12 (12 straight ahead, 3 the right).
    approach_velocity : [m/s] shape (2,), (v_n, v_t) of vehicle 1's impact centre relative to
        vehicle 2's before the impact (v_n < 0: approaching).
    separation_velocity : [m/s] shape (2,), the same after the impact.
    kinetic_energy : [J] shape (2,), system kinetic energy before and after.
    energy_loss : [J] total kinetic energy lost.
    energy_loss_normal : [J] loss by the normal impulse (crush).
    energy_loss_tangential : [J] loss by the tangential impulse (sliding, friction).
    physical : [bool] normal impulse compressive and no energy created.
    """

    impulse: Array
    impulse_global: Array
    impulse_ratio: Array
    critical_impulse_ratio: Array
    post_velocity: Array
    post_yaw_rate: Array
    yaw_rate_change: Array
    delta_v: Array
    delta_v_components: Array
    pdof: Array
    clock: Array
    approach_velocity: Array
    separation_velocity: Array
    kinetic_energy: Array
    energy_loss: Array
    energy_loss_normal: Array
    energy_loss_tangential: Array
    physical: Array


def fixed_body(impact_centre=(0.0, 0.0), heading=0.0) -> ImpactVehicle:
    """An immovable collision partner (a rigid barrier, a pole) as an input of :func:`planar_impact`.

    The body has infinite mass and yaw inertia and stands still. :func:`planar_impact` takes each
    body's ``1/m`` and ``1/I``, which are exactly 0 here: the matrix ``W`` is the vehicle's alone, so
    the result is the one-body (barrier) limit exactly, not approximately; the body's post-impact
    velocity, yaw rate and delta-V are 0 and its kinetic energy is 0 (never ``inf * 0``).

    Parameters
    ----------
    impact_centre : [m] shape (2,), the impact centre relative to the body's reference point in its
        frame (a pole's axis, a point of a barrier face); it does not enter the impulse.
    heading : [rad] the body's orientation (a barrier face's outward normal), for drawing.

    Returns
    -------
    ImpactVehicle

    Notes
    -----
    With ``1/m_2 = 0`` and ``1/I_2 = 0``, ``W_nn = 1/m_1 + r_{1t}^2 / I_1`` and, for a frictionless
    contact (``mu = 0``), ``P_n = -(1 + e) v_n / (1/m_1 + r_{1t}^2/I_1)``: a central frontal impact
    at ``v`` into a rigid barrier gives ``delta_v = (1 + e) v`` (Brach and Brach, ch. 4).
    """
    return ImpactVehicle(
        mass=jnp.inf,
        yaw_inertia=jnp.inf,
        impact_centre=jnp.asarray(impact_centre, dtype=float),
        heading=heading,
        velocity=jnp.zeros(2),
        yaw_rate=0.0,
    )


def _impact_geometry(vehicle1: ImpactVehicle, vehicle2: ImpactVehicle, crush_plane_angle):
    """Lever arms (global), the impact frame, the approach velocity and the matrix W (n, t)."""
    normal = jnp.stack([jnp.cos(crush_plane_angle), jnp.sin(crush_plane_angle)])
    tangent = jnp.stack([-jnp.sin(crush_plane_angle), jnp.cos(crush_plane_angle)])
    arms = []
    contact_velocity = []
    inverse = jnp.zeros((2, 2))
    for vehicle in (vehicle1, vehicle2):
        r = rotate(vehicle.heading, jnp.asarray(vehicle.impact_centre))
        arms.append(r)
        contact_velocity.append(jnp.asarray(vehicle.velocity) + vehicle.yaw_rate * jnp.stack([-r[1], r[0]]))
        rn, rt = jnp.dot(r, normal), jnp.dot(r, tangent)
        inverse = (
            inverse
            + jnp.array([[rt**2, -rn * rt], [-rn * rt, rn**2]]) / vehicle.yaw_inertia
            + jnp.eye(2) / vehicle.mass
        )
    relative = contact_velocity[0] - contact_velocity[1]
    approach = jnp.stack([jnp.dot(relative, normal), jnp.dot(relative, tangent)])
    return arms, normal, tangent, approach, inverse


_impact_geometry_compiled = jax.jit(_impact_geometry)
""":func:`_impact_geometry` compiled as one function, for the checks outside ``jit``: evaluated operation
by operation, it would compile each of them (about 30, a few ms each)."""


def critical_impulse_ratio(vehicle1: ImpactVehicle, vehicle2: ImpactVehicle, crush_plane_angle, restitution):
    """The impulse ratio mu0 at which the impact centres reach a common tangential velocity.

    Parameters
    ----------
    vehicle1, vehicle2 : ImpactVehicle
    crush_plane_angle : [rad] angle of the contact normal n from the global x axis (module notes).
    restitution : [-] e, in [0, 1].

    Returns
    -------
    [-] mu0, signed in the (n, t) frame.

    Notes
    -----
    With ``W`` the 2x2 matrix that maps the impulse on vehicle 1 to the change of the relative
    velocity of the impact centres, ``P_n = -(1 + e) v_n / (W_nn + mu W_nt)`` (the normal relative
    velocity ends at ``-e v_n``), and ``v_t' = 0`` gives

    .. math:: \\mu_0 = \\frac{r A + (1 + e) B}{(1 + e) D + r B}, \\quad r = v_t / v_n,

    with ``A = m_bar W_nn``, ``B = -m_bar W_nt``, ``D = m_bar W_tt`` as in the worksheet of
    SAE 2020-01-0639, Appendix A (``m_bar = m1 m2 / (m1 + m2)``).
    """
    _, _, _, approach, W = _impact_geometry(vehicle1, vehicle2, crush_plane_angle)
    return _critical_ratio(approach, W, 1.0 + restitution)


def _critical_ratio(approach, W, one_e):
    """mu0 from the approach velocity (v_n, v_t), the matrix W and 1 + e (see above)."""
    vn, vt = approach
    return safe_divide(vt * W[0, 0] - one_e * vn * W[0, 1], one_e * vn * W[1, 1] - vt * W[0, 1])


def principal_direction_of_force(delta_v_components):
    """PDOF [rad]: where the force comes from, clockwise from forward, from the local delta-V.

    The force on the vehicle points along its delta-V, so it comes from the opposite direction:
    ``pdof = atan2(-dv_lateral, -dv_longitudinal)``; 0 is a frontal impact, +pi/2 the right side.
    """
    longitudinal = delta_v_components[..., 0]
    lateral = delta_v_components[..., 1]
    nonzero = longitudinal**2 + lateral**2 > TINY**2
    return jnp.arctan2(jnp.where(nonzero, -lateral, 0.0), jnp.where(nonzero, -longitudinal, 1.0))


def clock_direction(pdof):
    """Clock direction 1..12 of a PDOF [rad]: 12 straight ahead, 3 the right side, 9 the left."""
    hours = jnp.round(pdof / (math.pi / 6.0))
    return jnp.mod(hours - 1.0, 12.0) + 1.0


def _kinetic_energy(mass, yaw_inertia, velocity, yaw_rate):
    # A fixed body (infinite mass and inertia, :func:`fixed_body`) never moves: its energy is 0.
    mass = jnp.where(jnp.isinf(mass), 0.0, mass)
    yaw_inertia = jnp.where(jnp.isinf(yaw_inertia), 0.0, yaw_inertia)
    return 0.5 * mass * jnp.sum(velocity**2, axis=-1) + 0.5 * yaw_inertia * yaw_rate**2


def planar_impact(
    vehicle1: ImpactVehicle,
    vehicle2: ImpactVehicle,
    crush_plane_angle,
    restitution,
    impulse_ratio=None,
    *,
    impulse_ratio_fraction=None,
) -> PlanarImpact:
    """Planar impact mechanics (Brach): impulse, post-impact motion, energy loss, delta-V and PDOF.

    Assumes rigid bodies in plane motion, an instantaneous impact (no motion, no tire forces during
    contact), a single impulse at the impact centre, Newton-like restitution of the normal relative
    velocity there (``v_n' = -e v_n``) and a fixed ratio ``mu = P_t / P_n`` of the tangential to the
    normal impulse. Either body (not both) may be a fixed one (:func:`fixed_body`): a vehicle into a
    rigid barrier or a pole.

    Parameters
    ----------
    vehicle1, vehicle2 : ImpactVehicle
        Masses [kg], yaw inertias [kg m^2], impact centres relative to the CGs in the vehicle frames
        [m], headings [rad], velocities [m/s] and yaw rates [rad/s] before the impact.
    crush_plane_angle : [rad]
        Angle Gamma of the contact normal ``n`` from the global x axis, clockwise seen from above;
        ``n`` points from vehicle 2 into vehicle 1 and lies normal to the crush plane.
    restitution : [-]
        Coefficient of restitution e, in [0, 1].
    impulse_ratio : [-], optional
        mu = P_t / P_n, signed in the (n, t) frame. Give this or ``impulse_ratio_fraction``.
    impulse_ratio_fraction : [-], optional
        mu as a fraction of the critical ratio mu0 (1 = the impact centres end with a common
        velocity, as the worksheet's "mu (% mu0) = 100").

    Returns
    -------
    PlanarImpact

    Raises
    ------
    TypeError
        When neither or both of ``impulse_ratio`` and ``impulse_ratio_fraction`` are given.

    Notes
    -----
    SAE 2020-01-0639, Appendix A (the PIM worksheet); Brach and Brach, ch. 4. With ``W`` as in
    :func:`critical_impulse_ratio`:

    .. math::

        P_n = -\\frac{(1 + e) v_n}{W_{nn} + \\mu W_{nt}}, \\quad P_t = \\mu P_n,

        \\mathbf{v}_1' = \\mathbf{v}_1 + \\mathbf{P}/m_1, \\quad
        \\mathbf{v}_2' = \\mathbf{v}_2 - \\mathbf{P}/m_2, \\quad
        \\omega_i' = \\omega_i \\pm (\\mathbf{r}_i \\times \\mathbf{P}) / I_i,

    and the energy loss splits into ``-P_n (v_n + v_n')/2`` (normal, crush) and
    ``-P_t (v_t + v_t')/2`` (tangential), which add up to the loss of kinetic energy.
    The result is physical when ``P_n > 0`` and no energy is created (check ``physical``, or call
    :func:`check_physical_impulse` at the edge).

    Examples
    --------
    The worksheet of SAE 2020-01-0639 gives a normal impulse of 1798.7 lb s; see
    ``cases/sae_2020_0639_pim_honda_crownvic.toml`` and the tests.
    """
    if (impulse_ratio is None) == (impulse_ratio_fraction is None):
        raise TypeError("give exactly one of impulse_ratio and impulse_ratio_fraction")
    arms, normal, tangent, approach, W = _impact_geometry(vehicle1, vehicle2, crush_plane_angle)
    one_e = 1.0 + restitution
    mu0 = _critical_ratio(approach, W, one_e)
    mu = mu0 * impulse_ratio_fraction if impulse_ratio is None else jnp.asarray(impulse_ratio)
    pn = safe_divide(-one_e * approach[0], W[0, 0] + mu * W[0, 1])
    impulse = jnp.stack([pn, mu * pn])
    impulse_global = impulse[0] * normal + impulse[1] * tangent
    separation = approach + W @ impulse

    vehicles = (vehicle1, vehicle2)
    signs = (1.0, -1.0)
    post_velocity = jnp.stack(
        [jnp.asarray(v.velocity) + s * impulse_global / v.mass for v, s in zip(vehicles, signs, strict=True)]
    )
    post_yaw_rate = jnp.stack(
        [
            v.yaw_rate + s * cross(r, impulse_global) / v.yaw_inertia
            for v, s, r in zip(vehicles, signs, arms, strict=True)
        ]
    )
    delta_global = jnp.stack([s * impulse_global / v.mass for v, s in zip(vehicles, signs, strict=True)])
    delta_local = jnp.stack([unrotate(v.heading, d) for v, d in zip(vehicles, delta_global, strict=True)])
    pdof = principal_direction_of_force(delta_local)

    mass = jnp.stack([jnp.asarray(v.mass, dtype=float) for v in vehicles])
    inertia = jnp.stack([jnp.asarray(v.yaw_inertia, dtype=float) for v in vehicles])
    pre_velocity = jnp.stack([jnp.asarray(v.velocity, dtype=float) for v in vehicles])
    pre_yaw_rate = jnp.stack([jnp.asarray(v.yaw_rate, dtype=float) for v in vehicles])
    energy_before = jnp.sum(_kinetic_energy(mass, inertia, pre_velocity, pre_yaw_rate))
    energy_after = jnp.sum(_kinetic_energy(mass, inertia, post_velocity, post_yaw_rate))
    loss_normal = -impulse[0] * (approach[0] + separation[0]) / 2.0
    loss_tangential = -impulse[1] * (approach[1] + separation[1]) / 2.0
    loss = energy_before - energy_after
    physical = jnp.logical_and(pn > 0.0, loss >= -1e-9 * energy_before)
    return PlanarImpact(
        impulse=impulse,
        impulse_global=impulse_global,
        impulse_ratio=mu,
        critical_impulse_ratio=mu0,
        post_velocity=post_velocity,
        post_yaw_rate=post_yaw_rate,
        yaw_rate_change=post_yaw_rate - pre_yaw_rate,
        delta_v=safe_norm(delta_global),
        delta_v_components=delta_local,
        pdof=pdof,
        clock=clock_direction(pdof),
        approach_velocity=approach,
        separation_velocity=separation,
        kinetic_energy=jnp.stack([energy_before, energy_after]),
        energy_loss=loss,
        energy_loss_normal=loss_normal,
        energy_loss_tangential=loss_tangential,
        physical=physical,
    )


def validate_planar_impact(
    vehicle1: ImpactVehicle,
    vehicle2: ImpactVehicle,
    crush_plane_angle: float,
    restitution: float,
    outlines: Sequence[tuple[float, float, float] | None] = (None, None),
    fields: Sequence[str] = ("impact.vehicles[0]", "impact.vehicles[1]"),
    prefix: str = "impact",
) -> None:
    """Check the inputs of :func:`planar_impact` before any JAX code runs; raise ValueError.

    Parameters
    ----------
    vehicle1, vehicle2 : ImpactVehicle, with concrete (not traced) values.
    crush_plane_angle : [rad]
    restitution : [-]
    outlines : per vehicle ``(length, width, cg_to_front)`` [m], or None to skip the outline check.
    fields : the dotted names of the two vehicles in the messages.
    prefix : the dotted name of the impact section in the messages.
    """
    for vehicle, field in zip((vehicle1, vehicle2), fields, strict=True):
        mass = float(vehicle.mass)
        if not mass > 0.0:
            raise ValueError(f"{field}.mass = {mass:g} kg: a mass must be positive")
        inertia = float(vehicle.yaw_inertia)
        if not inertia > 0.0:
            raise ValueError(f"{field}.yaw_inertia = {inertia:g} kg*m^2: a yaw inertia must be positive")
        values = [*np.ravel(vehicle.impact_centre), vehicle.heading]
        values += [*np.ravel(vehicle.velocity), vehicle.yaw_rate]
        if not all(math.isfinite(float(x)) for x in values):
            raise ValueError(f"{field}: impact centre, heading, velocity and yaw rate must be finite")
        if math.isinf(mass) or math.isinf(inertia):
            moving = any(float(x) != 0.0 for x in [*np.ravel(vehicle.velocity), vehicle.yaw_rate])
            if not (math.isinf(mass) and math.isinf(inertia)) or moving:
                raise ValueError(
                    f"{field}: a fixed body (infinite mass) has infinite yaw inertia and stands still "
                    "(zero velocity and yaw rate): use models.impact.fixed_body"
                )
    if all(math.isinf(float(v.mass)) for v in (vehicle1, vehicle2)):
        raise ValueError(f"{prefix}: both bodies are fixed; two fixed bodies do not collide")
    try:
        validate_restitution(float(restitution))
    except ValueError as err:
        raise ValueError(f"{prefix}.restitution = {float(restitution):g} {err}") from None
    for vehicle, outline, field in zip((vehicle1, vehicle2), outlines, fields, strict=True):
        if outline is not None:
            try:
                validate_impact_centre(vehicle.impact_centre, *outline)
            except ValueError as err:
                raise ValueError(f"{field}.{err}") from None
    _, _, _, approach, _ = _impact_geometry_compiled(vehicle1, vehicle2, crush_plane_angle)
    vn = float(np.asarray(approach)[0])
    if not vn < 0.0:
        raise ValueError(
            f"{prefix}: the impact centres are separating, not approaching, along the normal "
            f"(v_n = {vn:.4g} m/s, must be negative): check the pre-impact velocities, or turn "
            f"{prefix}.crush_plane_angle = {math.degrees(float(crush_plane_angle)):.2f} deg by 180 "
            "deg (the normal points from vehicle 2 into vehicle 1)"
        )


def check_physical_impulse(result: PlanarImpact, prefix: str = "impact") -> None:
    """Raise ValueError when a concrete :class:`PlanarImpact` is not physical.

    The normal impulse must be compressive (``P_n > 0``) and the impact must not create kinetic
    energy; either failure means the impulse ratio is too large for this geometry.
    """
    pn = float(result.impulse[0])
    mu = float(result.impulse_ratio)
    mu0 = float(result.critical_impulse_ratio)
    if not pn > 0.0:
        raise ValueError(
            f"{prefix}.impulse_ratio = {mu:.4g} gives a tensile normal impulse P_n = {pn:.4g} N*s: "
            f"the normal impulse must be compressive (the critical ratio is {mu0:.4g})"
        )
    before = float(result.kinetic_energy[0])
    loss = float(result.energy_loss)
    if loss < -1e-9 * before:
        raise ValueError(
            f"{prefix}.impulse_ratio = {mu:.4g} creates {-loss:.4g} J of kinetic energy: an impact "
            f"cannot; keep |mu| near or below the critical ratio {mu0:.4g}"
        )


# --------------------------------------------------------------------------------------------------
# Central collisions and the collision experiment (Huang, seed 003 section 7.4)


@pytree
class CentralCollision:
    """Result of :func:`central_collision`.

    Attributes
    ----------
    effective_mass : [kg] m_e = m1 m2 / (m1 + m2).
    crush_energy : [J] energy absorbed up to the common velocity, 1/2 m_e v_rel^2.
    crush_energy_split : [J] shape (2,), the crush energy absorbed by each vehicle.
    dissipated_energy : [J] energy lost after restitution, crush_energy (1 - e^2).
    barrier_equivalent_velocity : [m/s] shape (2,), sqrt(2 E_i / m_i).
    delta_v : [m/s] shape (2,), magnitudes of the velocity changes, (1 + e) v_rel m_e / m_i.
    """

    effective_mass: Array
    crush_energy: Array
    crush_energy_split: Array
    dissipated_energy: Array
    barrier_equivalent_velocity: Array
    delta_v: Array


def central_collision(mass1, mass2, closing_speed, restitution, stiffness1, stiffness2) -> CentralCollision:
    """Huang's central collision: effective mass, crush energy and its split, BEVs.

    Assumes a central (collinear) collision; the two front structures act as linear springs in
    series, so they carry the same force and each absorbs energy in inverse proportion to its
    stiffness.

    Parameters
    ----------
    mass1, mass2 : [kg] masses, > 0.
    closing_speed : [m/s] relative approach velocity.
    restitution : [-] e, in [0, 1].
    stiffness1, stiffness2 : [N/m] structural stiffnesses, > 0 (only their ratio matters).

    Returns
    -------
    CentralCollision

    Notes
    -----
    Huang, section 7.4 (seed 003): in a two-vehicle impact the energy absorbed by the combined
    structure is ``1/2 m_e v_rel^2``, ``m_e = m1 m2 / (m1 + m2)``. For springs in series,
    ``E_i = F^2 / (2 k_i)`` gives ``E_1 = E k2 / (k1 + k2)``; the barrier-equivalent velocity is
    the rigid-barrier speed at which vehicle i absorbs E_i, ``BEV_i = sqrt(2 E_i / m_i)``.
    """
    effective = mass1 * mass2 / (mass1 + mass2)
    energy = 0.5 * effective * closing_speed**2
    split = energy * jnp.stack([stiffness2, stiffness1]) / (stiffness1 + stiffness2)
    masses = jnp.stack([jnp.asarray(mass1, dtype=float), jnp.asarray(mass2, dtype=float)])
    return CentralCollision(
        effective_mass=effective,
        crush_energy=energy,
        crush_energy_split=split,
        dissipated_energy=energy * (1.0 - restitution**2),
        barrier_equivalent_velocity=jnp.sqrt(2.0 * split / masses),
        delta_v=(1.0 + restitution) * jnp.abs(closing_speed) * effective / masses,
    )


@pytree
class PendulumExperiment:
    """Result of :func:`pendulum_collision_experiment`.

    Attributes
    ----------
    impact_speed : [m/s] the ball's speed at impact.
    energy_loss_fraction : [-] kinetic energy lost in the impact over the ball's initial energy.
    bob_speed : [m/s] the bob's speed just after the impact.
    """

    impact_speed: Array
    energy_loss_fraction: Array
    bob_speed: Array


def pendulum_collision_experiment(
    mass_ratio, pendulum_length, swing_angle, restitution, gravity=STANDARD_GRAVITY
) -> PendulumExperiment:
    """Huang's collision experiment: a ball strikes a pendulum bob at rest, which swings up.

    Parameters
    ----------
    mass_ratio : [-] M / m, bob mass over ball mass, > 0.
    pendulum_length : [m] from the pivot to the bob's centre.
    swing_angle : [rad] the largest angle the bob reaches.
    restitution : [-] e between ball and bob, in [0, 1].
    gravity : [m/s^2]

    Returns
    -------
    PendulumExperiment

    Notes
    -----
    Huang, section 7.4.1 (seed 003): energy after the impact lifts the bob by
    ``h = L (1 - cos theta)``, so ``V = sqrt(2 g h)``; momentum and restitution across the impact
    give ``V = (1 + e) v m / (m + M)``, so ``v = V (1 + M/m) / (1 + e)``; the impact loses
    ``1/2 m_e v^2 (1 - e^2)``, a fraction ``(1 - e^2) (M/m) / (1 + M/m)`` of the ball's energy.
    Energy alone (ignoring the impact loss) would give the much lower ``v = V sqrt(1 + M/m)``.
    """
    height = pendulum_length * (1.0 - jnp.cos(swing_angle))
    bob = jnp.sqrt(2.0 * gravity * height)
    return PendulumExperiment(
        impact_speed=bob * (1.0 + mass_ratio) / (1.0 + restitution),
        energy_loss_fraction=(1.0 - restitution**2) * mass_ratio / (1.0 + mass_ratio),
        bob_speed=bob,
    )
