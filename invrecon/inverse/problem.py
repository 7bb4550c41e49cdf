"""The inverse problem of a case: named unknowns with bounds and priors, the forward chain, residuals.

The forward chain (DESIGN.md): unknowns theta -> planar impact mechanics (Brach; seed 002 Appendix A)
-> each vehicle's separation state -> trajectory to rest (:func:`rest_state_forward`, forward-mode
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
from invrecon.models.trajectory import PlanarState, Scene, Settings, rest_state_forward
from invrecon.units import STANDARD_GRAVITY, to_si
from invrecon.vehicle import Vehicle, WheelConditions, pytree
from invrecon.workflows.damage import analyse_case, analyse_vehicle
from invrecon.workflows.impact import planar_impact_inputs
from invrecon.workflows.inputs import scene_from_case, settings_from_case, vehicle_model, wheel_conditions
from invrecon.workflows.spin_out import spin2_parameters

SPEED_KIND = "speed"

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
    """The static part of a problem: which quantity each entry of theta sets, and the settings."""

    slots: tuple[tuple[str, int], ...]
    settings: Settings
    impulse_kind: str


@pytree
class Known:
    """The fixed inputs of the forward chain (SI); per-vehicle leaves have a leading axis of 2."""

    vehicles: Vehicle
    wheels: WheelConditions
    not_locked: Array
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
    crush_sd: Array
    crush_weight: Array
    edr_speed: Array
    edr_speed_sd: Array
    edr_speed_weight: Array
    edr_delta_v: Array
    edr_delta_v_sd: Array
    edr_delta_v_weight: Array
    edr_longitudinal: Array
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
    ``(x [m], y [m], heading [rad, continuous])`` of each vehicle (2, 3), whether each stopped, and
    the stiffness scale of each vehicle's crush profile [-] (2,), and the impact speeds [m/s] (2,).
    """
    p, impact = impact_at(structure, known, theta)
    separation = separation_states(known, impact)
    vehicles, wheels, scene = spin_out_inputs(known, p)

    def one(vehicle, wheel, initial):
        return rest_state_forward(vehicle, wheel, scene, initial, structure.settings)

    rest = jax.vmap(one)(vehicles, wheels, separation)
    rest_array = jnp.stack([rest.state.x, rest.state.y, rest.state.heading], axis=-1)
    return Prediction(impact, separation, rest_array, rest.stopped, p["stiffness"], p["speed"])


def residuals_from_prediction(
    structure: Structure, evidence: Evidence, theta: Array, prediction: Prediction
) -> Array:
    """The weighted residual vector (see :func:`residual_names` for the order)."""
    rest = prediction.rest
    difference = rest - evidence.rest
    # A scene shows the final orientation, not the number of turns: 2 sin(d/2) is smooth, ~d for
    # small d, and its square 2 (1 - cos d) has period 2 pi.
    heading = 2.0 * jnp.sin(0.5 * difference[:, 2])
    rest_r = jnp.stack([difference[:, 0], difference[:, 1], heading], -1) / evidence.rest_sd
    rest_r = rest_r * evidence.rest_weight[:, None]

    crush_model = jnp.sum(prediction.stiffness * evidence.crush_energy)
    crush_r = (prediction.impact.energy_loss_normal - crush_model) / evidence.crush_sd * evidence.crush_weight

    impact_speed = prediction.speed
    speed_r = (impact_speed - evidence.edr_speed) / evidence.edr_speed_sd * evidence.edr_speed_weight
    longitudinal = prediction.impact.delta_v_components[:, 0]
    recorded = evidence.edr_longitudinal * longitudinal + (1.0 - evidence.edr_longitudinal) * (
        prediction.impact.delta_v
    )
    dv_r = (recorded - evidence.edr_delta_v) / evidence.edr_delta_v_sd * evidence.edr_delta_v_weight

    log_theta = jnp.log(jnp.where(evidence.prior_log > 0, jnp.maximum(theta, 1e-300), 1.0))
    log_centre = jnp.log(jnp.where(evidence.prior_log > 0, evidence.prior_centre, 1.0))
    prior_r = jnp.where(
        evidence.prior_log > 0,
        (log_theta - log_centre) / evidence.prior_spread,
        (theta - evidence.prior_centre) / evidence.prior_spread,
    )
    prior_r = prior_r * evidence.prior_weight
    return jnp.concatenate([rest_r.reshape(-1), crush_r[None], speed_r, dv_r, prior_r])


def residuals(structure: Structure, known: Known, evidence: Evidence, theta: Array) -> Array:
    """The weighted residuals r(theta); the negative log posterior is 0.5 * sum(r^2) + const."""
    return residuals_from_prediction(structure, evidence, theta, predict(structure, known, theta))


def residual_names(vehicle_ids: tuple[str, str], unknown_names: tuple[str, ...]) -> list[str]:
    """Names of the entries of :func:`residuals`, in order."""
    names = [f"rest.{v}.{c}" for v in vehicle_ids for c in ("x", "y", "heading")]
    names.append("crush_energy")
    names += [f"edr.{v}.speed" for v in vehicle_ids] + [f"edr.{v}.delta_v" for v in vehicle_ids]
    names += [f"prior.{name}" for name in unknown_names]
    return names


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
    spin2: Array
    """(2, 4) each vehicle's SPIN2 inputs: a + b [m], k^2 [m^2], mu, theta (the crash3 estimate)."""
    damage_delta_v: Array | None
    """[m/s] (2,) the damage-only delta-V of each vehicle (with the case's restitution), or None
    without both crush profiles."""

    @property
    def names(self) -> tuple[str, ...]:
        """The unknowns' names, in the order of theta."""
        return tuple(u.name for u in self.unknowns)

    @property
    def lower(self) -> Array:
        return jnp.array([u.lower for u in self.unknowns])

    @property
    def upper(self) -> Array:
        return jnp.array([u.upper for u in self.unknowns])

    @property
    def scale(self) -> Array:
        return jnp.array([u.scale for u in self.unknowns])

    @property
    def start(self) -> Array:
        return jnp.array([u.start for u in self.unknowns])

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
        an unknown that does not apply, or gives no evidence that could determine the speeds (no
        rest position, no crush profile pair and no event-data-recorder speed); each message names
        the field.
    """
    enable_float64()
    impact_ids = _impacting_vehicles(case)
    vehicle1, vehicle2, keywords = planar_impact_inputs(case)
    specs = [case.vehicle(i) for i in impact_ids]
    impulse_kind = "fraction" if "impulse_ratio_fraction" in keywords else "ratio"
    crush_energy, crush_available, notes = _crush_evidence(case, specs)
    edr = _edr_evidence(case, impact_ids)
    rest, rest_sd, rest_weight = _rest_evidence(specs)
    if float(jnp.sum(rest_weight)) == 0 and not crush_available and float(jnp.sum(edr["speed_w"])) == 0:
        raise ValueError(
            "solve: the case gives no evidence that determines the impact speeds: no rest position "
            "([vehicles.rest]), no crush profiles on both vehicles ([vehicles.crush]) and no "
            "event-data-recorder speed ([[edr]]); add evidence, or the answer would be the priors alone"
        )
    known = _known_inputs(case, specs, (vehicle1, vehicle2), keywords)
    unknowns = _unknowns(case, impact_ids, specs, known, impulse_kind, crush_available)
    structure = Structure(
        slots=tuple((u.kind, u.vehicle) for u in unknowns),
        settings=settings if settings is not None else settings_from_case(case),
        impulse_kind=impulse_kind,
    )
    evidence = Evidence(
        rest=rest,
        rest_sd=rest_sd,
        rest_weight=rest_weight,
        crush_energy=crush_energy,
        crush_sd=jnp.asarray(case.solve.crush_energy_sd * jnp.maximum(jnp.sum(crush_energy), 1.0)),
        crush_weight=jnp.asarray(1.0 if crush_available else 0.0),
        edr_speed=edr["speed"],
        edr_speed_sd=edr["speed_sd"],
        edr_speed_weight=edr["speed_w"],
        edr_delta_v=edr["dv"],
        edr_delta_v_sd=edr["dv_sd"],
        edr_delta_v_weight=edr["dv_w"],
        edr_longitudinal=edr["longitudinal"],
        prior_centre=jnp.array([u.centre for u in unknowns]),
        prior_spread=jnp.array([u.spread if u.prior != "flat" else 1.0 for u in unknowns]),
        prior_weight=jnp.array([0.0 if u.prior == "flat" else 1.0 for u in unknowns]),
        prior_log=jnp.array([1.0 if u.prior == "lognormal" else 0.0 for u in unknowns]),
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
        spin2=jnp.array([spin2_parameters(case, spec) for spec in specs]),
        damage_delta_v=(
            jnp.array([r.delta_v for r in analyse_case(specs, keywords["restitution"])])
            if crush_available
            else None
        ),
    )


def _impacting_vehicles(case: Case) -> tuple[str, str]:
    """The ids of ``[impact]``'s vehicles, after checking that ``[solve]`` and ``[impact]`` exist and
    name the same two."""
    if case.solve is None:
        raise ValueError("solve: the case has no [solve] section; it names the unknowns (docs/case-files.md)")
    if case.impact is None:
        raise ValueError("impact: the case has no [impact] section; the solve needs the impact configuration")
    impact_ids = tuple(v.id for v in case.impact.vehicles)
    solve_ids = tuple(v.id for v in case.solve.vehicles)
    if set(solve_ids) != set(impact_ids):
        raise ValueError(
            f"solve.vehicles: ids {', '.join(solve_ids)} do not match impact.vehicles "
            f"({', '.join(impact_ids)}); give the impact position of each impacting vehicle"
        )
    return impact_ids


def _rest_evidence(specs) -> tuple[Array, Array, Array]:
    """Measured rest (x, y, heading) of each vehicle (2, 3), their sds, and a weight 1 where given."""
    rest = jnp.zeros((2, 3))
    rest_sd = jnp.ones((2, 3))
    rest_weight = jnp.zeros(2)
    for i, spec in enumerate(specs):
        if spec.rest is not None:
            rest = rest.at[i].set(jnp.array([spec.rest.x, spec.rest.y, spec.rest.heading]))
            rest_sd = rest_sd.at[i].set(jnp.array([spec.rest.x_sd, spec.rest.y_sd, spec.rest.heading_sd]))
            rest_weight = rest_weight.at[i].set(1.0)
    return rest, rest_sd, rest_weight


def _crush_evidence(case: Case, specs) -> tuple[Array, bool, tuple[str, ...]]:
    """Each vehicle's CRASH3 crush energy [J] (2,), whether both have profiles, and a note if one has."""
    with_crush = [spec.crush is not None for spec in specs]
    if all(with_crush):
        fields = [f"vehicles[{case.vehicles.index(spec)}]" for spec in specs]
        return jnp.array([analyse_vehicle(s, f).energy for s, f in zip(specs, fields, strict=True)]), True, ()
    notes = ()
    if any(with_crush):
        notes = (
            "crush energy not used: only one impacting vehicle has a crush profile, and the impact's "
            "normal energy loss is the two vehicles' crush together",
        )
    return jnp.zeros(2), False, notes


def _edr_evidence(case: Case, impact_ids: tuple[str, str]) -> dict[str, Array]:
    """The ``[[edr]]`` readings per impacting vehicle: speed and delta-V with sds and weights."""
    edr = {name: jnp.zeros(2) for name in ("speed", "speed_w", "dv", "dv_w", "longitudinal")}
    edr["speed_sd"] = jnp.ones(2)
    edr["dv_sd"] = jnp.ones(2)
    for index, record in enumerate(case.edr):
        if record.vehicle not in impact_ids:
            raise ValueError(
                f"edr[{index}].vehicle = {record.vehicle!r}: not one of the impacting vehicles "
                f"({', '.join(impact_ids)})"
            )
        i = impact_ids.index(record.vehicle)
        if record.speed is not None:
            edr["speed"] = edr["speed"].at[i].set(abs(record.speed))
            edr["speed_sd"] = edr["speed_sd"].at[i].set(record.speed_sd)
            edr["speed_w"] = edr["speed_w"].at[i].set(1.0)
        if record.delta_v is not None:
            longitudinal = 1.0 if record.delta_v_component == "longitudinal" else 0.0
            edr["dv"] = edr["dv"].at[i].set(record.delta_v)
            edr["dv_sd"] = edr["dv_sd"].at[i].set(record.delta_v_sd)
            edr["dv_w"] = edr["dv_w"].at[i].set(1.0)
            edr["longitudinal"] = edr["longitudinal"].at[i].set(longitudinal)
    return edr


def _known_inputs(case: Case, specs, impact_vehicles, keywords: dict) -> Known:
    """The fixed inputs of the forward chain at the case's values (the unknowns' defaults)."""
    positions = {v.id: (v.x, v.y) for v in case.solve.vehicles}
    velocities = [v.velocity for v in impact_vehicles]
    stacked_vehicles = _stack([vehicle_model(spec) for spec in specs])
    stacked_wheels = _stack([wheel_conditions(spec) for spec in specs])
    return Known(
        vehicles=stacked_vehicles,
        wheels=stacked_wheels,
        not_locked=1.0 - stacked_wheels.locked,
        scene=scene_from_case(case),
        impact_centre=jnp.stack([v.impact_centre for v in impact_vehicles]),
        heading=jnp.array([float(v.heading) for v in impact_vehicles]),
        yaw_rate=jnp.array([float(v.yaw_rate) for v in impact_vehicles]),
        position=jnp.array([positions[spec.id] for spec in specs]),
        crush_plane_angle=jnp.asarray(keywords["crush_plane_angle"]),
        speed=jnp.array([float(jnp.linalg.norm(v)) for v in velocities]),
        direction=jnp.array([math.atan2(float(v[1]), float(v[0])) for v in velocities]),
        restitution=jnp.asarray(keywords["restitution"]),
        impulse=jnp.asarray(keywords.get("impulse_ratio_fraction", keywords.get("impulse_ratio"))),
        impact_offset=jnp.asarray(0.0),
        friction=jnp.asarray(case.scene.friction),
        mass=jnp.array([spec.mass_kg for spec in specs]),
        yaw_inertia=jnp.array([spec.yaw_inertia for spec in specs]),
        stiffness=jnp.ones(2),
        wheel_drag=jnp.zeros(2),
    )


def _stack(trees):
    """Two pytrees of the same structure stacked leaf by leaf (leading axis 2)."""
    return jax.tree_util.tree_map(lambda a, b: jnp.stack([a, b]), *trees)


def _unknowns(case: Case, impact_ids, specs, known: Known, impulse_kind: str, crush_available: bool):
    """The ``[solve]`` unknowns with their bounds and priors, after checking that each applies."""
    unknowns = []
    for index, name in enumerate(case.solve.unknowns):
        kind, vehicle_id = parse_unknown_name(name)
        field = f"solve.unknowns[{index}]"
        vehicle = -1
        if vehicle_id is not None:
            if vehicle_id not in impact_ids:
                raise ValueError(
                    f"{field} = {name!r}: {vehicle_id!r} is not an impacting vehicle "
                    f"({', '.join(impact_ids)})"
                )
            vehicle = impact_ids.index(vehicle_id)
        if kind in ("impulse_ratio", "impulse_ratio_fraction") and (
            (kind == "impulse_ratio_fraction") != (impulse_kind == "fraction")
        ):
            given = "impulse_ratio_fraction" if impulse_kind == "fraction" else "impulse_ratio"
            raise ValueError(f"{field} = {name!r}: the [impact] section gives {given}; make that the unknown")
        if kind == "stiffness" and not crush_available:
            raise ValueError(
                f"{field} = {name!r}: a crush stiffness is unknown only where both impacting vehicles "
                "have crush profiles"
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
    start = float(known.speed[vehicle])
    return _Default("flat", start, 1.0, lower, upper, "flat between solve.vehicles[].speed_bounds")


def _direction_default(case, kind, spec, vehicle, known) -> _Default:
    d = float(known.direction[vehicle])
    return _Default(
        "normal", d, math.radians(5.0), d - math.radians(30), d + math.radians(30), "assumed: 5 deg"
    )


def _impact_parameter_default(case, kind, spec, vehicle, known) -> _Default:
    p = impact_parameter_prior(kind)
    lower = p.lower
    if kind == "wheel_drag":
        lowest = -float(jnp.min(jnp.where(known.not_locked[vehicle] > 0, known.wheels.drag[vehicle], 1.0)))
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
    m = float(known.mass[vehicle])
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
