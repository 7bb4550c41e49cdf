"""The inverse problem of a case: named unknowns with bounds and priors, the forward chain, residuals.

The forward chain (DESIGN.md): unknowns theta -> planar impact mechanics (Brach; seed 002 Appendix A)
-> each vehicle's separation state -> trajectory to rest (:func:`rest_states_following`, forward-mode
differentiable) -> rest residuals; the normal (crush) energy loss of the impact against the CRASH3
crush energy of the measured profiles (seed 001, eqs. 2 to 5, 34) -> energy residual; event-data-
recorder readings -> their residuals; priors -> prior residuals. Each residual is weighted by its
standard deviation, so the negative log posterior is ``0.5 * sum(r^2)`` (the Gaussian and log-normal
priors are residuals too; a flat prior adds a constant inside its bounds).

Everything here is a pure function of three arguments: a static :class:`Structure` (which unknowns,
the integration settings: hashable, it fixes the compiled code), the :class:`Known` pytree (the case's
fixed inputs) and the :class:`Evidence` pytree (measurements, their standard deviations and the prior
centres), so that the solvers can ``vmap`` over evidence sets and starting points.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from invrecon.case import Case
from invrecon.case.solve import parse_unknown_name
from invrecon.config import enable_float64
from invrecon.data.priors import (
    crush_stiffness_prior,
    friction_prior,
    impact_parameter_prior,
    yaw_inertia_prior,
)
from invrecon.models.geometry import unrotate
from invrecon.models.impact import ImpactVehicle, PlanarImpact, planar_impact
from invrecon.models.trajectory import (
    PlanarState,
    Scene,
    Settings,
    rest_states_following_groups,
)
from invrecon.units import STANDARD_GRAVITY, to_si
from invrecon.vehicle import Vehicle, WheelConditions, pytree
from invrecon.workflows.damage import CrushResult, analyse_vehicle, impact_centres, with_damage_delta_v
from invrecon.workflows.impact import impact_positions, planar_impact_inputs
from invrecon.workflows.inputs import scene_from_case, settings_from_case, vehicle_model, wheel_conditions
from invrecon.workflows.spin_out import spin2_parameters

SPEED_KIND = "speed"

CLOSING_SCALE = 0.1
"""[m/s] The impact centres must close (normal relative velocity v_n < 0): a separating configuration
adds the residual ``max(v_n, 0) / CLOSING_SCALE`` (zero wherever the impact is physical), so that no
start settles on speeds at which the cars could not have collided (the impulse and the crush energy
formulas keep their magnitude when v_n changes sign)."""

PENALTY_RESIDUALS = ("impact.closing",)
"""Residuals that are constraints, not measurements: zero wherever the chain is physical, they count in
the misfit only where they are not zero."""

LARGE_RESIDUAL = 4.0
"""A weighted residual beyond this many standard deviations marks evidence the model does not fit."""

_UNIT_KIND = {
    "speed": "speed",
    "direction": "angle",
    "impact_offset": "length",
    "mass": "mass",
    "yaw_inertia": "yaw_inertia",
}


@dataclasses.dataclass(frozen=True)
class Unknown:
    """One unknown: its name, bounds [SI], prior and where the prior comes from.

    ``prior`` is ``"flat"`` (uniform inside the bounds), ``"normal"`` (``centre`` = mean, ``spread``
    = sd) or ``"lognormal"`` (``centre`` = median, ``spread`` = sigma of the log). ``start`` is the
    default starting value; ``scale`` a typical size of its uncertainty, used to scale the search.
    """

    name: str
    kind: str
    vehicle: int
    start: float
    lower: float
    upper: float
    prior: str
    centre: float
    spread: float
    source: str

    @property
    def scale(self) -> float:
        """Typical size [SI] of the unknown's uncertainty: the prior's sd, or a tenth of its range."""
        if self.prior == "normal":
            return self.spread
        if self.prior == "lognormal":
            return self.centre * self.spread
        return max(abs(self.start), 0.1 * (self.upper - self.lower)) * 0.1


@dataclasses.dataclass(frozen=True)
class Structure:
    """The static part of a problem: which quantity each entry of theta sets, and the settings.

    ``trajectories`` is False where no vehicle's rest position is evidence: the chain then stops at
    separation (no spin-out is simulated, and the vehicles need no axles, tracks or tires).
    ``fixed_partner`` is the slot (0 or 1) of a fixed collision partner (``[[objects]]``: a rigid
    barrier, a pole) or None for two vehicles: that slot is inert (infinite mass and yaw inertia,
    speed 0, no unknown, no evidence) and only the other vehicle's trajectory is simulated.
    """

    slots: tuple[tuple[str, int], ...]
    settings: Settings
    impulse_kind: str
    trajectories: bool = True
    fixed_partner: int | None = None

    @property
    def moving_slots(self) -> slice:
        """The slots that move after the impact: both, or against a fixed partner the vehicle alone."""
        if self.fixed_partner is None:
            return slice(0, 2)
        vehicle = 1 - self.fixed_partner
        return slice(vehicle, vehicle + 1)


@pytree
class Known:
    """The fixed inputs of the forward chain (SI); per-vehicle leaves have a leading axis of 2.

    ``vehicles``, ``wheels`` and ``not_locked`` are None where the structure simulates no trajectory.
    A fixed partner's slot (``Structure.fixed_partner``) has ``mass`` and ``yaw_inertia`` ``inf``
    (zero inverse mass, :func:`invrecon.models.impact.fixed_body`), speed 0 and the object's
    reference point as ``position``; its ``vehicles`` and ``wheels`` entries repeat the vehicle's,
    which keeps every leaf's shape and is never simulated.
    """

    vehicles: Vehicle | None
    wheels: WheelConditions | None
    not_locked: Array | None
    scene: Scene
    impact_centre: Array
    heading: Array
    yaw_rate: Array
    position: Array
    crush_plane_angle: Array
    speed: Array
    direction: Array
    restitution: Array
    impulse: Array
    impact_offset: Array
    friction: Array
    mass: Array
    yaw_inertia: Array
    stiffness: Array
    wheel_drag: Array


@pytree
class Evidence:
    """Measurements with their standard deviations, and the prior centres (SI).

    A ``*_weight`` of 0 switches a residual off (evidence the case does not give).
    """

    rest: Array
    rest_sd: Array
    rest_weight: Array
    crush_energy: Array
    """[J] (2,) each profile's CRASH3 energy with its energy correction factor (the EES's energy)."""
    crush_correction: Array
    """[-] (2,) each profile's energy correction factor (the residual compares the energy before it)."""
    crush_sd: Array
    crush_weight: Array
    edr_speed: Array
    edr_speed_sd: Array
    edr_speed_weight: Array
    edr_speed_gain: Array
    """[m/s] (2,) the speed lost between the recorder's last sample and the impact (braking)."""
    edr_delta_v: Array
    edr_delta_v_sd: Array
    edr_delta_v_weight: Array
    edr_longitudinal: Array
    edr_position: Array
    """[m] (2, 2) each recorder's position (forward, right) relative to the CG."""
    separation_velocity: Array
    """[m/s] (2, 2) measured global CG velocity after the impact."""
    separation_velocity_sd: Array
    separation_velocity_weight: Array
    separation_yaw_rate: Array
    separation_yaw_rate_sd: Array
    separation_yaw_rate_weight: Array
    travel_direction: Array
    """[rad] (2,) measured direction of the CG velocity after the impact, clockwise from x."""
    travel_direction_sd: Array
    travel_direction_weight: Array
    prior_centre: Array
    prior_spread: Array
    prior_weight: Array
    prior_log: Array


class Prediction(NamedTuple):
    """What the forward chain predicts for one theta."""

    impact: PlanarImpact
    separation: PlanarState
    rest: Array
    stopped: Array
    stiffness: Array
    speed: Array
    restitution: Array


def parameters(structure: Structure, known: Known, theta: Array) -> dict[str, Array]:
    """The collision and vehicle parameters with theta's entries put in their slots."""
    names = ("speed", "direction", "restitution", "impulse", "impact_offset", "friction")
    names += ("mass", "yaw_inertia", "stiffness", "wheel_drag")
    values = {name: jnp.asarray(getattr(known, name), dtype=float) for name in names}
    for index, (kind, vehicle) in enumerate(structure.slots):
        key = "impulse" if kind in ("impulse_ratio", "impulse_ratio_fraction") else kind
        if vehicle >= 0:
            values[key] = values[key].at[vehicle].set(theta[index])
        else:
            values[key] = theta[index]
    return values


def impact_vehicles(known: Known, p: dict[str, Array]) -> tuple[ImpactVehicle, ImpactVehicle]:
    """The two vehicles of the planar impact at the parameters ``p`` (:func:`parameters`): the impact
    centre shifted by the impact offset along the crush plane, the velocity along the approach
    direction at the impact speed."""
    tangent = jnp.stack([-jnp.sin(known.crush_plane_angle), jnp.cos(known.crush_plane_angle)])
    shift = p["impact_offset"] * tangent
    velocity = p["speed"][:, None] * jnp.stack([jnp.cos(p["direction"]), jnp.sin(p["direction"])], -1)
    return tuple(
        ImpactVehicle(
            mass=p["mass"][i],
            yaw_inertia=p["yaw_inertia"][i],
            impact_centre=known.impact_centre[i] + unrotate(known.heading[i], shift),
            heading=known.heading[i],
            velocity=velocity[i],
            yaw_rate=known.yaw_rate[i],
        )
        for i in range(2)
    )


def impact_at(structure: Structure, known: Known, theta: Array) -> tuple[dict[str, Array], PlanarImpact]:
    """The parameters at theta and the planar impact they give (the first link of the chain)."""
    p = parameters(structure, known, theta)
    vehicle1, vehicle2 = impact_vehicles(known, p)
    ratio = (
        {"impulse_ratio_fraction": p["impulse"]}
        if structure.impulse_kind == "fraction"
        else {"impulse_ratio": p["impulse"]}
    )
    impact = planar_impact(vehicle1, vehicle2, known.crush_plane_angle, p["restitution"], **ratio)
    return p, impact


def spin_out_inputs(known: Known, p: dict[str, Array]) -> tuple[Vehicle, WheelConditions, Scene]:
    """The vehicles (leading axis 2), their post-impact wheels and the scene at the parameters ``p``."""
    vehicles = dataclasses.replace(known.vehicles, mass=p["mass"], yaw_inertia=p["yaw_inertia"])
    wheels = dataclasses.replace(
        known.wheels, drag=known.wheels.drag + p["wheel_drag"][:, None] * known.not_locked
    )
    return vehicles, wheels, dataclasses.replace(known.scene, friction=p["friction"])


def separation_states(known: Known, impact: PlanarImpact) -> PlanarState:
    """Both vehicles' states at separation (leading axis 2): at their impact positions and headings,
    with the post-impact velocities and yaw rates (the impact is instantaneous)."""
    return PlanarState(
        x=known.position[:, 0],
        y=known.position[:, 1],
        heading=known.heading,
        velocity_x=impact.post_velocity[:, 0],
        velocity_y=impact.post_velocity[:, 1],
        yaw_rate=impact.post_yaw_rate,
    )


def approach_energy(impact: PlanarImpact, restitution) -> Array:
    """[J] The normal work of the approach period: the crush energy the impact implies.

    With a fixed impulse ratio the impulse grows along one direction, so at maximum crush (the end
    of the approach period, where the normal relative velocity is zero) the normal impulse is
    ``P_n / (1 + e)`` and the normal work is

    .. math::

        E_n = -\\frac{P_n v_n}{2 (1 + e)} = \\frac{\\Delta E_n}{1 - e^2},

    where ``Delta E_n = -P_n (v_n + v_n')/2`` is the normal energy loss of seed 002's split, net of
    the ``e^2`` restored in restitution. CRASH3's A, B and G come from barrier tests as the energy
    at maximum crush of a normal force on the face (seed 001: the damage analysis gives the
    approach-period energy and speed change, restitution is not included), so this, not the net
    loss, is what the profiles' zone integral measures. The tangential work is the impact model's
    own (``energy_loss_tangential``); the energy correction factor, CRASH3's estimate of it, is not
    applied to the profiles when they are compared with the model (docs/inverse.md).
    """
    return -impact.impulse[0] * impact.approach_velocity[0] / (2.0 * (1.0 + restitution))


def predict(structure: Structure, known: Known, theta: Array) -> Prediction:
    """The forward chain: impact, separation states, rest states and the crush energy at theta.

    Parameters
    ----------
    structure : the static slots and settings.
    known : the fixed inputs.
    theta : [SI] the unknowns, in the order of ``structure.slots``.

    Returns
    -------
    :class:`Prediction`: the planar impact result, the separation states (leading axis 2), the rest
    ``(x [m], y [m], heading [rad, continuous])`` of each vehicle (2, 3; the separation state where
    the structure simulates no trajectory), whether each stopped, the stiffness scale of each
    vehicle's crush profile [-] (2,), the impact speeds [m/s] (2,) and the restitution [-].
    """
    return jax.tree_util.tree_map(lambda a: a[0], predict_following(structure, known, theta[None, :]))


def predict_following(structure: Structure, known: Known, thetas: Array) -> Prediction:
    """:func:`predict` at each row of ``thetas`` (m, n), each vehicle's spin-outs taking the steps of
    its spin-out at the first row (:func:`invrecon.models.trajectory.rest_states_following`); every
    field has a leading axis of m. With one row this is :func:`predict`.
    """
    return _predict_rows(structure, known, thetas, follow=True)


def predict_each(structure: Structure, known: Known, thetas: Array) -> Prediction:
    """:func:`predict` at each row of ``thetas`` (m, n) on its own: ``jax.vmap`` of :func:`predict`,
    with the spin-outs' loop written for the batch (traced once, not again under ``vmap``)."""
    return _predict_rows(structure, known, thetas, follow=False)


def _predict_rows(structure: Structure, known: Known, thetas: Array, follow: bool) -> Prediction:
    def to_separation(theta):
        p, impact = impact_at(structure, known, theta)
        # A structure without trajectories may lack the spin-out data.
        inputs = spin_out_inputs(known, p) if structure.trajectories else None
        return p, impact, separation_states(known, impact), inputs

    p, impact, separation, inputs = jax.vmap(to_separation)(thetas)
    rest = jnp.stack([separation.x, separation.y, separation.heading], axis=-1)
    stopped = jnp.ones((thetas.shape[0], 2), dtype=bool)
    if structure.trajectories:
        vehicles, wheels, scenes = inputs
        # Both vehicles in one loop, or against a fixed object the vehicle alone (the object stays).
        moving = structure.moving_slots
        vehicles, wheels, separation_moving = jax.tree_util.tree_map(
            lambda a: a[:, moving], (vehicles, wheels, separation)
        )
        lanes = separation_moving.x.shape[1]
        scenes = jax.tree_util.tree_map(
            lambda a: jnp.broadcast_to(a[:, None], (a.shape[0], lanes, *a.shape[1:])), scenes
        )
        ran = _runs_to_rest(vehicles, wheels, scenes, separation_moving, structure.settings, follow)
        rest = rest.at[:, moving].set(jnp.stack([ran.state.x, ran.state.y, ran.state.heading], axis=-1))
        stopped = stopped.at[:, moving].set(ran.stopped)
    return Prediction(impact, separation, rest, stopped, p["stiffness"], p["speed"], p["restitution"])


def _runs_to_rest(vehicles, wheels, scenes, initials, settings, follow: bool):
    """The rest of each run, leaves with leading axes (rows, vehicles): with ``follow``, each vehicle's
    runs take the steps of its run at the first row (a group of runs per vehicle); else each run is
    a group of its own."""
    rows, lanes = initials.x.shape

    def grouped(a):
        return jnp.swapaxes(a, 0, 1) if follow else a.reshape(rows * lanes, 1, *a.shape[2:])

    def ungrouped(a):
        return jnp.swapaxes(a, 0, 1) if follow else a.reshape(rows, lanes, *a.shape[2:])

    inputs = jax.tree_util.tree_map(grouped, (vehicles, wheels, scenes, initials))
    return jax.tree_util.tree_map(ungrouped, rest_states_following_groups(*inputs, settings))


def _angle_difference(predicted: Array, measured: Array) -> Array:
    """``2 sin(d/2)`` of the difference d: smooth, ~d for small d, and its square ``2 (1 - cos d)``
    does not depend on whole turns (a scene shows the final orientation, not the number of turns)."""
    return 2.0 * jnp.sin(0.5 * (predicted - measured))


def recorded_delta_v(impact: PlanarImpact, evidence: Evidence) -> Array:
    """[m/s] (2,) the delta-V each event-data recorder sees: at its position, longitudinal or whole.

    The velocity change at a point r (forward, right) of the vehicle frame is the CG's plus the
    change of yaw rate times the arm: ``dv + d_omega (-r_y, r_x)`` (SAE axes, clockwise yaw).
    """
    r = evidence.edr_position
    at_module = impact.delta_v_components + impact.yaw_rate_change[:, None] * jnp.stack(
        [-r[:, 1], r[:, 0]], axis=-1
    )
    magnitude = jnp.sqrt(jnp.sum(at_module**2, axis=-1) + 1e-18)
    return evidence.edr_longitudinal * at_module[:, 0] + (1.0 - evidence.edr_longitudinal) * magnitude


def residual_parts(evidence: Evidence, theta: Array, prediction: Prediction):
    """Predicted, measured, sd and weight of each evidence residual (SI), and whether it is an
    angle; in the order of :func:`residual_names` up to the priors."""
    impact = prediction.impact
    velocity = impact.post_velocity
    moving = jnp.sum(velocity**2, axis=-1) > 1e-12
    travel = jnp.arctan2(jnp.where(moving, velocity[:, 1], 0.0), jnp.where(moving, velocity[:, 0], 1.0))
    blocks = [
        (prediction.rest, evidence.rest, evidence.rest_sd, jnp.repeat(evidence.rest_weight, 3).reshape(2, 3)),
        (
            approach_energy(impact, prediction.restitution)[None],
            jnp.sum(prediction.stiffness * evidence.crush_energy / evidence.crush_correction)[None],
            evidence.crush_sd[None],
            evidence.crush_weight[None],
        ),
        (
            prediction.speed + evidence.edr_speed_gain,
            evidence.edr_speed,
            evidence.edr_speed_sd,
            evidence.edr_speed_weight,
        ),
        (
            recorded_delta_v(impact, evidence),
            evidence.edr_delta_v,
            evidence.edr_delta_v_sd,
            evidence.edr_delta_v_weight,
        ),
        (
            impact.post_velocity,
            evidence.separation_velocity,
            jnp.repeat(evidence.separation_velocity_sd, 2).reshape(2, 2),
            jnp.repeat(evidence.separation_velocity_weight, 2).reshape(2, 2),
        ),
        (
            impact.post_yaw_rate,
            evidence.separation_yaw_rate,
            evidence.separation_yaw_rate_sd,
            evidence.separation_yaw_rate_weight,
        ),
        (travel, evidence.travel_direction, evidence.travel_direction_sd, evidence.travel_direction_weight),
        (
            jnp.maximum(impact.approach_velocity[0], 0.0)[None],
            jnp.zeros(1),
            jnp.full(1, CLOSING_SCALE),
            jnp.ones(1),
        ),
    ]
    predicted, measured, sd, weight = (jnp.concatenate([jnp.ravel(b[k]) for b in blocks]) for k in range(4))
    angular = jnp.array([False, False, True] * 2 + [False] * 11 + [True] * 2 + [False])
    return predicted, measured, sd, weight, angular


def residuals_from_prediction(
    structure: Structure, evidence: Evidence, theta: Array, prediction: Prediction
) -> Array:
    """The weighted residual vector (see :func:`residual_names` for the order)."""
    predicted, measured, sd, weight, angular = residual_parts(evidence, theta, prediction)
    difference = jnp.where(angular, _angle_difference(predicted, measured), predicted - measured)
    evidence_r = difference / sd * weight

    log_theta = jnp.log(jnp.where(evidence.prior_log > 0, jnp.maximum(theta, 1e-300), 1.0))
    log_centre = jnp.log(jnp.where(evidence.prior_log > 0, evidence.prior_centre, 1.0))
    prior_r = jnp.where(
        evidence.prior_log > 0,
        (log_theta - log_centre) / evidence.prior_spread,
        (theta - evidence.prior_centre) / evidence.prior_spread,
    )
    prior_r = prior_r * evidence.prior_weight
    return jnp.concatenate([evidence_r, prior_r])


def residuals(structure: Structure, known: Known, evidence: Evidence, theta: Array) -> Array:
    """The weighted residuals r(theta); the negative log posterior is 0.5 * sum(r^2) + const."""
    return residuals_from_prediction(structure, evidence, theta, predict(structure, known, theta))


def residuals_following(
    structure: Structure, known: Known, evidence: Evidence, thetas: Array
) -> tuple[Array, Prediction]:
    """:func:`residuals` at each row of ``thetas`` (m, n), the spin-outs taking the steps of those at
    the first row (:func:`predict_following`), shape (m, number of residuals), and the prediction at
    each row."""
    prediction = predict_following(structure, known, thetas)
    return _residual_rows(structure, evidence, thetas, prediction), prediction


def residuals_each(structure: Structure, known: Known, evidence: Evidence, thetas: Array) -> Array:
    """:func:`residuals` at each row of ``thetas`` (m, n) on its own (:func:`predict_each`); shape
    (m, number of residuals)."""
    return _residual_rows(structure, evidence, thetas, predict_each(structure, known, thetas))


def _residual_rows(structure: Structure, evidence: Evidence, thetas: Array, prediction: Prediction) -> Array:
    return jax.vmap(lambda theta, one: residuals_from_prediction(structure, evidence, theta, one))(
        thetas, prediction
    )


def residual_names(vehicle_ids: tuple[str, str], unknown_names: tuple[str, ...]) -> list[str]:
    """Names of the entries of :func:`residuals`, in order."""
    names = [f"rest.{v}.{c}" for v in vehicle_ids for c in ("x", "y", "heading")]
    names.append("crush_energy")
    names += [f"edr.{v}.speed" for v in vehicle_ids] + [f"edr.{v}.delta_v" for v in vehicle_ids]
    names += [f"separation.{v}.velocity_{c}" for v in vehicle_ids for c in ("x", "y")]
    names += [f"separation.{v}.yaw_rate" for v in vehicle_ids]
    names += [f"separation.{v}.travel_direction" for v in vehicle_ids]
    names.append("impact.closing")
    names += [f"prior.{name}" for name in unknown_names]
    return names


RESIDUAL_KINDS = ("length", "length", "angle") * 2 + ("energy",) + ("speed",) * 8 + ("angular_velocity",) * 2
RESIDUAL_KINDS += ("angle",) * 2 + ("speed",)
"""The unit kind of each evidence residual (the entries of :func:`residual_parts`)."""


def residual_count(unknowns: int) -> int:
    """The length of :func:`residuals` for ``unknowns`` unknowns: the evidence residuals, then a prior
    residual per unknown (known without tracing the forward chain, which takes seconds)."""
    return len(RESIDUAL_KINDS) + unknowns


# --------------------------------------------------------------------------------------------------
# Building a problem from a case


@dataclasses.dataclass(frozen=True)
class Problem:
    """A case's inverse problem: unknowns, the static structure, the known inputs and the evidence."""

    case: Case
    vehicle_ids: tuple[str, str]
    unknowns: tuple[Unknown, ...]
    structure: Structure
    known: Known
    evidence: Evidence
    crush_available: bool
    notes: tuple[str, ...]
    """Warnings found while building the problem (the damage analysis's, crush energy left out);
    every result of the problem repeats them."""
    spin2: np.ndarray
    """(2, 4) each vehicle's SPIN2 inputs: a + b [m], k^2 [m^2], mu, theta (the crash3 estimate)."""
    damage_delta_v: np.ndarray | None
    """[m/s] (2,) the damage-only delta-V of each vehicle (with the case's restitution), or None
    without both crush profiles."""

    @property
    def names(self) -> tuple[str, ...]:
        """The unknowns' names, in the order of theta."""
        return tuple(u.name for u in self.unknowns)

    @property
    def moving(self) -> tuple[tuple[int, str], ...]:
        """(slot, id) of each impacting vehicle: both slots, or the one beside a fixed partner."""
        return tuple((i, vid) for i, vid in enumerate(self.vehicle_ids) if i != self.structure.fixed_partner)

    @property
    def lower(self) -> np.ndarray:
        return np.array([u.lower for u in self.unknowns], dtype=float)

    @property
    def upper(self) -> np.ndarray:
        return np.array([u.upper for u in self.unknowns], dtype=float)

    @property
    def scale(self) -> np.ndarray:
        return np.array([u.scale for u in self.unknowns], dtype=float)

    @property
    def start(self) -> np.ndarray:
        return np.array([u.start for u in self.unknowns], dtype=float)

    def residual_names(self) -> list[str]:
        """Names of the residual entries."""
        return residual_names(self.vehicle_ids, self.names)

    def index(self, name: str) -> int:
        """Position of an unknown in theta."""
        return self.names.index(name)

    def truth(self) -> Array:
        """The unknowns' true values [SI] from a synthetic case's ``[solve.truth]``, in theta's order.

        A string is a speed with its unit ("50 mph"); a number is SI.
        """
        recorded = self.case.solve.truth
        missing = [name for name in self.names if name not in recorded]
        if missing:
            raise ValueError(f"solve.truth: no value for {', '.join(missing)}")
        return jnp.array(
            [to_si(v, "speed") if isinstance(v, str) else float(v) for v in (recorded[n] for n in self.names)]
        )


def _quantity(value, kind: str, field: str) -> float:
    if isinstance(value, str):
        try:
            return to_si(value, _UNIT_KIND.get(kind, "dimensionless"))
        except ValueError as err:
            raise ValueError(f"{field} = {value!r}: {err}") from None
    return float(value)


def build_problem(case: Case, settings: Settings | None = None) -> Problem:
    """The inverse problem of a case with ``[solve]`` and ``[impact]`` sections.

    Enables JAX's float64 (:func:`invrecon.config.enable_float64`).

    Raises
    ------
    ValueError
        When the case lacks ``[solve]`` or ``[impact]``, names vehicles that do not match, asks for
        an unknown or evidence that does not apply (one of a fixed object, ``[[objects]]``), or
        gives no evidence that could determine the speeds (no rest position, no crush profile pair
        and no event-data-recorder speed); each message names the field.

    Notes
    -----
    Against a fixed object (a rigid barrier, a pole) the problem keeps its two slots, and the
    object's is inert: infinite mass and yaw inertia, speed 0, no unknown, no evidence and no
    trajectory (``Structure.fixed_partner``); the vehicle's crush profile alone is the impact's crush
    energy (the whole of it: the object takes none), compared with :func:`approach_energy` as for
    two vehicles. A two-vehicle case builds the same structure, and compiles the same code, as
    before.

    The evidence and the fixed inputs are assembled in NumPy and moved to JAX arrays in one transfer
    each, and the damage analysis runs once per vehicle as one compiled function: run eagerly, each
    JAX operation would be a dispatch of its own (and, in a new process, a compilation of its own).
    """
    enable_float64()
    impact_ids = _impacting_vehicles(case)
    vehicle1, vehicle2, keywords = planar_impact_inputs(case)
    fixed = next((i for i, vid in enumerate(impact_ids) if case.fixed_object(vid) is not None), None)
    # None in the fixed partner's slot: an object has none of a vehicle's data.
    specs = [None if i == fixed else case.vehicle(vid) for i, vid in enumerate(impact_ids)]
    impulse_kind = "fraction" if "impulse_ratio_fraction" in keywords else "ratio"
    damage, notes = _damage_analysis(case, specs)
    crush_available = damage is not None
    crush_energy, crush_correction = _crush_evidence(specs, damage)
    edr = _edr_evidence(case, impact_ids)
    rest, rest_sd, rest_weight = _rest_evidence(specs)
    separation = _separation_evidence(case, impact_ids)
    measured_motion = separation["velocity_w"].sum() + separation["direction_w"].sum()
    if rest_weight.sum() == 0 and not crush_available and edr["speed_w"].sum() == 0 and measured_motion == 0:
        raise ValueError(
            "solve: the case gives no evidence that determines the impact speeds: no rest position "
            "([vehicles.rest]), no crush profile on each impacting vehicle ([vehicles.crush]), no "
            "event-data-recorder speed ([[edr]]) and no separation velocity or travel direction "
            "([solve.vehicles.separation]); add evidence, or the answer would be the priors alone"
        )
    trajectories = bool(rest_weight.sum() > 0)
    known = _known_inputs(case, specs, (vehicle1, vehicle2), keywords, trajectories)
    unknowns = _unknowns(case, impact_ids, specs, known, impulse_kind, crush_available)
    structure = Structure(
        slots=tuple((u.kind, u.vehicle) for u in unknowns),
        settings=settings if settings is not None else settings_from_case(case),
        impulse_kind=impulse_kind,
        trajectories=trajectories,
        fixed_partner=fixed,
    )
    uncorrected = np.sum(crush_energy / crush_correction)
    # Assembled in NumPy on the host, moved to JAX arrays in one transfer.
    evidence = jax.device_put(
        Evidence(
            rest=rest,
            rest_sd=rest_sd,
            rest_weight=rest_weight,
            crush_energy=crush_energy,
            crush_correction=crush_correction,
            crush_sd=np.asarray(case.solve.crush_energy_sd * max(uncorrected, 1.0)),
            crush_weight=1.0 if crush_available else 0.0,
            edr_speed=edr["speed"],
            edr_speed_sd=edr["speed_sd"],
            edr_speed_weight=edr["speed_w"],
            edr_speed_gain=edr["speed_gain"],
            edr_delta_v=edr["dv"],
            edr_delta_v_sd=edr["dv_sd"],
            edr_delta_v_weight=edr["dv_w"],
            edr_longitudinal=edr["longitudinal"],
            edr_position=edr["position"],
            separation_velocity=separation["velocity"],
            separation_velocity_sd=separation["velocity_sd"],
            separation_velocity_weight=separation["velocity_w"],
            separation_yaw_rate=separation["yaw_rate"],
            separation_yaw_rate_sd=separation["yaw_rate_sd"],
            separation_yaw_rate_weight=separation["yaw_rate_w"],
            travel_direction=separation["direction"],
            travel_direction_sd=separation["direction_sd"],
            travel_direction_weight=separation["direction_w"],
            prior_centre=np.array([u.centre for u in unknowns]),
            prior_spread=np.array([u.spread if u.prior != "flat" else 1.0 for u in unknowns]),
            prior_weight=np.array([0.0 if u.prior == "flat" else 1.0 for u in unknowns]),
            prior_log=np.array([1.0 if u.prior == "lognormal" else 0.0 for u in unknowns]),
        )
    )
    return Problem(
        case=case,
        vehicle_ids=impact_ids,
        unknowns=unknowns,
        structure=structure,
        known=known,
        evidence=evidence,
        crush_available=crush_available,
        notes=notes,
        spin2=np.asarray(
            [spin2_parameters(case, spec) for spec in _in_both_slots(specs)]
            if trajectories
            else np.full((2, 4), np.nan),
            dtype=float,
        ),
        damage_delta_v=_damage_delta_v(specs, damage, keywords["restitution"]) if crush_available else None,
    )


def _in_both_slots(specs) -> list:
    """The specs with a fixed partner's slot (None) given the vehicle's: the inputs that an inert slot
    carries only to keep the leaves' shapes (they are never simulated)."""
    vehicle = next(spec for spec in specs if spec is not None)
    return [vehicle if spec is None else spec for spec in specs]


def _damage_delta_v(specs, damage: list[CrushResult], restitution: float) -> np.ndarray:
    """[m/s] (2,) each slot's damage-only delta-V (seed 001, eqs. 35, 36, times 1 + e): of both
    vehicles, or against a fixed partner the vehicle's rigid-barrier delta-V and 0 in the object's."""
    moving = [spec for spec in specs if spec is not None]
    results = iter(with_damage_delta_v(moving, damage, restitution))
    return np.array([0.0 if spec is None else float(next(results).delta_v) for spec in specs])


def _impacting_vehicles(case: Case) -> tuple[str, str]:
    """The ids of ``[impact]``'s two entries, after checking that ``[solve]`` and ``[impact]`` exist
    and that ``[[solve.vehicles]]`` names the impacting vehicles (not a fixed object)."""
    if case.solve is None:
        raise ValueError("solve: the case has no [solve] section; it names the unknowns (docs/case-files.md)")
    if case.impact is None:
        raise ValueError("impact: the case has no [impact] section; the solve needs the impact configuration")
    impact_ids = tuple(v.id for v in case.impact.vehicles)
    moving = tuple(vid for vid in impact_ids if case.fixed_object(vid) is None)
    solve_ids = tuple(v.id for v in case.solve.vehicles)
    for index, vid in enumerate(solve_ids):
        if case.fixed_object(vid) is not None:
            raise ValueError(
                f"solve.vehicles[{index}].id = {vid!r}: a fixed object ([[objects]]) has no impact "
                "position to solve, speed bounds or separation evidence; list only the impacting "
                f"vehicles ({', '.join(moving)})"
            )
    if sorted(solve_ids) != sorted(moving):
        raise ValueError(
            f"solve.vehicles: ids {', '.join(solve_ids)} do not match impact.vehicles "
            f"({', '.join(moving)}); give the impact position of each impacting vehicle"
        )
    return impact_ids


def _rest_evidence(specs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Measured rest (x, y, heading) of each vehicle (2, 3), their sds, and a weight 1 where given
    (0 in a fixed partner's slot: an object has no rest position)."""
    rest, rest_sd, rest_weight = np.zeros((2, 3)), np.ones((2, 3)), np.zeros(2)
    for i, spec in enumerate(specs):
        if spec is not None and spec.rest is not None:
            rest[i] = spec.rest.x, spec.rest.y, spec.rest.heading
            rest_sd[i] = spec.rest.x_sd, spec.rest.y_sd, spec.rest.heading_sd
            rest_weight[i] = 1.0
    return rest, rest_sd, rest_weight


def _damage_analysis(case: Case, specs) -> tuple[list[CrushResult] | None, tuple[str, ...]]:
    """The damage analysis (:func:`invrecon.workflows.damage.analyse_vehicle`) of each impacting
    vehicle where every one has a profile (both, or the one against a fixed object, whose slot
    carries no energy: it takes no crush), with the analysis's warnings as notes (what the evidence
    cannot support reaches the solve's warnings); else None and a note if only one of two has."""
    with_crush = [spec.crush is not None for spec in specs if spec is not None]
    if all(with_crush):
        centres = impact_centres(case.impact)
        results = [
            analyse_vehicle(spec, f"vehicles[{case.vehicles.index(spec)}]", centres.get(spec.id))
            for spec in specs
            if spec is not None
        ]
        return results, tuple(warning for result in results for warning in result.warnings)
    notes = ()
    if any(with_crush):
        notes = (
            "crush energy not used: only one impacting vehicle has a crush profile, and the impact's "
            "normal energy loss is the two vehicles' crush together",
        )
    return None, notes


def _crush_evidence(specs, damage: list[CrushResult] | None) -> tuple[np.ndarray, np.ndarray]:
    """Each slot's CRASH3 crush energy [J] (2,) and energy correction factor (2,): the damage
    analysis's, 0 and 1 where there is none (a fixed partner's slot, or no usable profiles)."""
    energies, factors = np.zeros(2), np.ones(2)
    if damage is not None:
        results = iter(damage)
        for i, spec in enumerate(specs):
            if spec is not None:
                result = next(results)
                energies[i], factors[i] = result.energy, result.correction_factor
    return energies, factors


def _edr_evidence(case: Case, impact_ids: tuple[str, str]) -> dict[str, np.ndarray]:
    """The ``[[edr]]`` readings per impacting vehicle: speed and delta-V with sds and weights."""
    edr = {name: np.zeros(2) for name in ("speed", "speed_w", "speed_gain", "dv", "dv_w", "longitudinal")}
    edr["speed_sd"] = np.ones(2)
    edr["dv_sd"] = np.ones(2)
    edr["position"] = np.zeros((2, 2))
    moving = [vid for vid in impact_ids if case.fixed_object(vid) is None]
    for index, record in enumerate(case.edr):
        if case.fixed_object(record.vehicle) is not None:
            raise ValueError(
                f"edr[{index}].vehicle = {record.vehicle!r}: a fixed object ([[objects]]) has no event "
                f"data recorder; name an impacting vehicle ({', '.join(moving)})"
            )
        if record.vehicle not in impact_ids:
            raise ValueError(
                f"edr[{index}].vehicle = {record.vehicle!r}: not one of the impacting vehicles "
                f"({', '.join(moving)})"
            )
        i = impact_ids.index(record.vehicle)
        if record.speed is not None:
            edr["speed"][i] = abs(record.speed)
            edr["speed_sd"][i] = record.speed_sd
            edr["speed_w"][i] = 1.0
            edr["speed_gain"][i] = record.braking_deceleration * STANDARD_GRAVITY * record.sample_time
        if record.delta_v is not None:
            edr["dv"][i] = record.delta_v
            edr["dv_sd"][i] = record.delta_v_sd
            edr["dv_w"][i] = 1.0
            edr["longitudinal"][i] = 1.0 if record.delta_v_component == "longitudinal" else 0.0
            edr["position"][i] = record.position
    return edr


def _separation_evidence(case: Case, impact_ids: tuple[str, str]) -> dict[str, np.ndarray]:
    """The ``[solve.vehicles.separation]`` measurements per impacting vehicle, with sds and weights."""
    out = {name: np.zeros(2) for name in ("velocity_w", "yaw_rate", "yaw_rate_w", "direction", "direction_w")}
    out["velocity"] = np.zeros((2, 2))
    out.update({name: np.ones(2) for name in ("velocity_sd", "yaw_rate_sd", "direction_sd")})
    for spec in case.solve.vehicles:
        evidence, i = spec.separation, impact_ids.index(spec.id)
        if evidence is None:
            continue
        if evidence.velocity is not None:
            out["velocity"][i] = evidence.velocity
            out["velocity_sd"][i] = evidence.velocity_sd
            out["velocity_w"][i] = 1.0
        if evidence.yaw_rate is not None:
            out["yaw_rate"][i] = evidence.yaw_rate
            out["yaw_rate_sd"][i] = evidence.yaw_rate_sd
            out["yaw_rate_w"][i] = 1.0
        if evidence.travel_direction is not None:
            out["direction"][i] = evidence.travel_direction
            out["direction_sd"][i] = evidence.travel_direction_sd
            out["direction_w"][i] = 1.0
    return out


def _known_inputs(case: Case, specs, impact_vehicles, keywords: dict, trajectories: bool) -> Known:
    """The fixed inputs of the forward chain at the case's values (the unknowns' defaults); the
    vehicle and wheel models only where the chain runs the vehicles to rest. The positions at impact
    are :func:`invrecon.workflows.impact.impact_positions` (a fixed partner's is its reference point,
    where its impact centre meets the vehicle's)."""
    velocities = [v.velocity for v in impact_vehicles]
    stacked_vehicles = stacked_wheels = None
    if trajectories:
        for spec in specs:
            if spec is not None:
                spec.require_chassis("the solve to the rest positions")
        stacked_vehicles = _stack([vehicle_model(spec) for spec in _in_both_slots(specs)])
        stacked_wheels = _stack([wheel_conditions(spec) for spec in _in_both_slots(specs)])
    # Assembled in NumPy on the host, moved to JAX arrays in one transfer.
    return jax.device_put(
        Known(
            vehicles=stacked_vehicles,
            wheels=stacked_wheels,
            not_locked=None if stacked_wheels is None else 1.0 - stacked_wheels.locked,
            scene=scene_from_case(case),
            impact_centre=np.stack([np.asarray(v.impact_centre) for v in impact_vehicles]),
            heading=np.array([float(v.heading) for v in impact_vehicles]),
            yaw_rate=np.array([float(v.yaw_rate) for v in impact_vehicles]),
            position=impact_positions(case, impact_vehicles),
            crush_plane_angle=float(keywords["crush_plane_angle"]),
            speed=np.array([float(np.linalg.norm(np.asarray(v))) for v in velocities]),
            direction=np.array([_approach_direction(v) for v in impact_vehicles]),
            restitution=float(keywords["restitution"]),
            impulse=float(keywords.get("impulse_ratio_fraction", keywords.get("impulse_ratio"))),
            impact_offset=0.0,
            friction=float(case.scene.friction),
            mass=np.array([float(v.mass) for v in impact_vehicles]),
            yaw_inertia=np.array([float(v.yaw_inertia) for v in impact_vehicles]),
            stiffness=np.ones(2),
            wheel_drag=np.zeros(2),
        )
    )


def _approach_direction(vehicle: ImpactVehicle) -> float:
    """The direction of the velocity before the impact [rad]; the heading for a standing vehicle."""
    vx, vy = (float(c) for c in vehicle.velocity)
    return math.atan2(vy, vx) if math.hypot(vx, vy) > 0 else float(vehicle.heading)


def _stack(trees):
    """Two pytrees of the same structure stacked leaf by leaf (leading axis 2), in NumPy."""
    return jax.tree_util.tree_map(lambda a, b: np.stack([a, b]), *trees)


def _unknowns(case: Case, impact_ids, specs, known: Known, impulse_kind: str, crush_available: bool):
    """The ``[solve]`` unknowns with their bounds and priors, after checking that each applies."""
    unknowns = []
    for index, name in enumerate(case.solve.unknowns):
        kind, vehicle_id = parse_unknown_name(name)
        field = f"solve.unknowns[{index}]"
        vehicle = -1
        if vehicle_id is not None:
            if case.fixed_object(vehicle_id) is not None:
                moving = ", ".join(f"{kind}.{s.id}" for s in specs if s is not None)
                raise ValueError(
                    f"{field} = {name!r}: {vehicle_id!r} is a fixed object ([[objects]]): it does not "
                    f"move and has no speed, direction, mass, inertia, crush or wheels to solve; only "
                    f"the vehicle's unknowns apply ({moving})"
                )
            if vehicle_id not in impact_ids:
                raise ValueError(
                    f"{field} = {name!r}: {vehicle_id!r} is not an impacting vehicle "
                    f"({', '.join(s.id for s in specs if s is not None)})"
                )
            vehicle = impact_ids.index(vehicle_id)
        if kind in ("impulse_ratio", "impulse_ratio_fraction") and (
            (kind == "impulse_ratio_fraction") != (impulse_kind == "fraction")
        ):
            given = "impulse_ratio_fraction" if impulse_kind == "fraction" else "impulse_ratio"
            raise ValueError(f"{field} = {name!r}: the [impact] section gives {given}; make that the unknown")
        if kind == "stiffness" and not crush_available:
            raise ValueError(
                f"{field} = {name!r}: a crush stiffness is unknown only where every impacting vehicle "
                "has a crush profile (both, or the one against a fixed object)"
            )
        default = _DEFAULT_PRIORS[kind](case, kind, specs[vehicle] if vehicle >= 0 else None, vehicle, known)
        unknowns.append(_with_override(name, kind, vehicle, default, case.solve.priors.get(name)))
    if not any(u.kind == SPEED_KIND for u in unknowns):
        raise ValueError("solve.unknowns: name at least one impact speed (speed.<vehicle id>)")
    return tuple(unknowns)


class _Default(NamedTuple):
    """An unknown's default prior: its form, centre, spread, bounds [SI] and source."""

    prior: str
    centre: float
    spread: float
    lower: float
    upper: float
    source: str


def _speed_default(case, kind, spec, vehicle, known) -> _Default:
    lower, upper = next(v.speed_bounds for v in case.solve.vehicles if v.id == spec.id)
    start = float(np.asarray(known.speed)[vehicle])
    return _Default("flat", start, 1.0, lower, upper, "flat between solve.vehicles[].speed_bounds")


def _direction_default(case, kind, spec, vehicle, known) -> _Default:
    d = float(np.asarray(known.direction)[vehicle])
    return _Default(
        "normal", d, math.radians(5.0), d - math.radians(30), d + math.radians(30), "assumed: 5 deg"
    )


def _impact_parameter_default(case, kind, spec, vehicle, known) -> _Default:
    p = impact_parameter_prior(kind)
    lower = p.lower
    if kind == "wheel_drag":
        not_locked, drag = np.asarray(known.not_locked)[vehicle], np.asarray(known.wheels.drag)[vehicle]
        lowest = -float(np.min(np.where(not_locked > 0, drag, 1.0)))
        lower = max(p.lower, lowest)
    return _Default("normal", p.mean, p.sd, lower, p.upper, f"priors/impact.csv: {p.source}")


def _friction_default(case, kind, spec, vehicle, known) -> _Default:
    surface = case.solve.surface
    if surface is None:
        mu = case.scene.friction
        return _Default(
            "normal", mu, 0.07, 0.3 * mu, min(2.0, 1.7 * mu), "scene.friction with sd 0.07 (assumed)"
        )
    try:
        p = friction_prior(surface)
    except ValueError as err:
        raise ValueError(f"solve.surface = {surface!r}: {err}") from None
    return _Default("normal", p.mean, p.sd, p.lower, p.upper, f"priors/friction.csv ({surface}): {p.source}")


def _mass_default(case, kind, spec, vehicle, known) -> _Default:
    m = float(np.asarray(known.mass)[vehicle])
    return _Default(
        "normal", m, 0.05 * m, 0.6 * m, 1.6 * m, "case mass with sd 5 % (occupants, cargo; assumed)"
    )


def _yaw_inertia_default(case, kind, spec, vehicle, known) -> _Default:
    stiffness_class = spec.crush.stiffness_class if spec.crush is not None else None
    vehicle_class = f"crash3:{stiffness_class}" if isinstance(stiffness_class, int) else stiffness_class
    try:
        prior, source = yaw_inertia_prior(spec.mass_kg * STANDARD_GRAVITY, vehicle_class)
    except ValueError:
        prior, source = yaw_inertia_prior(spec.mass_kg * STANDARD_GRAVITY)
    m = prior.median
    return _Default("lognormal", m, prior.sigma_log, 0.4 * m, 2.5 * m, f"priors/yaw_inertia.csv: {source}")


STIFFNESS_SIGMA_LOG = 0.228
"""Spread of the common crush-stiffness scale for coefficients given in the case (as the CRASH3
classes' in priors/crush_stiffness.csv)."""


def _stiffness_default(case, kind, spec, vehicle, known) -> _Default:
    sigma = STIFFNESS_SIGMA_LOG
    if spec.crush.stiffness_class is not None:
        sigma = crush_stiffness_prior(spec.crush.stiffness_class, spec.crush.side).scale.sigma_log
    return _Default("lognormal", 1.0, sigma, 0.3, 3.0, "priors/crush_stiffness.csv: common scale of A, B, G")


_DEFAULT_PRIORS = {
    "speed": _speed_default,
    "direction": _direction_default,
    "restitution": _impact_parameter_default,
    "impulse_ratio_fraction": _impact_parameter_default,
    "impulse_ratio": _impact_parameter_default,
    "impact_offset": _impact_parameter_default,
    "wheel_drag": _impact_parameter_default,
    "friction": _friction_default,
    "mass": _mass_default,
    "yaw_inertia": _yaw_inertia_default,
    "stiffness": _stiffness_default,
}
"""The default prior of each kind of unknown (:data:`invrecon.case.solve.UNKNOWN_KINDS`)."""


def _with_override(name: str, kind: str, vehicle: int, default: _Default, override) -> Unknown:
    """The unknown with its default prior, or the case's ``[solve.priors]`` override of it."""
    field = f"solve.priors.{name}"
    prior, centre, spread, lower, upper, source = default
    if override is not None:

        def q(value, part):
            return _quantity(value, kind, f"{field}.{part}")

        if override.mean is not None:
            prior, centre, spread = "normal", q(override.mean, "mean"), q(override.sd, "sd")
        elif override.median is not None:
            prior, centre, spread = "lognormal", q(override.median, "median"), override.sigma_log
        else:
            prior = "flat"
        lower = q(override.lower, "lower") if override.lower is not None else lower
        upper = q(override.upper, "upper") if override.upper is not None else upper
        source = override.source
        if prior == "normal" and not spread > 0:
            raise ValueError(f"{field}.sd = {spread:g}: a standard deviation must be positive")
        if prior == "lognormal" and not centre > 0:
            raise ValueError(f"{field}.median = {centre:g}: a log-normal median must be positive")
    if not lower < upper:
        raise ValueError(f"{field}: lower bound {lower:g} is not below the upper bound {upper:g}")
    start = centre if prior != "flat" else default.centre
    start = min(max(start, lower), upper)
    return Unknown(name, kind, vehicle, start, lower, upper, prior, centre, spread, source)
