"""Planar 3-DOF post-impact trajectory of a four-wheeled vehicle, from separation to rest.

The state is integrated in the inertial frame (SAE axes: X, Y on the ground, Z down, heading psi and
yaw rate r positive clockwise seen from above): ``(X, Y, psi, V_X, V_Y, r)``. Tire forces act at the
four wheels (``invrecon.models.tires``) with static and quasi-static load transfer; friction zones,
aerodynamic drag and steer are included. Integration is fixed-step fourth-order Runge-Kutta inside
``jit``, to rest by EDSMAC4's stop criteria (speed and yaw rate below thresholds) or a time limit.

The loops share one step: :func:`rest_state` runs a scan over chunks of steps whose remaining chunks
are skipped once the vehicle has stopped, so that it is reverse-mode differentiable (``jax.grad``);
:func:`rest_state_forward` runs a ``while_loop`` (forward-mode only) for batches under ``vmap``;
:func:`rest_states_following` runs a batch whose runs all take the first one's steps (for
differences without the kinks of separate stops); :func:`rest_states_following_groups` runs several
such groups in one loop, and :func:`rest_states` a batch of independent runs (each a group of one).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax import Array

from invrecon.models.geometry import rotate, unrotate
from invrecon.models.tires import forces_at_load, normal_loads, slip_state
from invrecon.units import MPH, STANDARD_GRAVITY
from invrecon.vehicle import Vehicle, WheelConditions, pytree

DEFAULT_DT = 0.01
"""Default integration step [s]: on the SAE 2020-01-0639 spin-out (7.6 rad/s) its rest state is
within 0.01 ft and 0.01 deg of a 0.5 ms step (docs/trajectory.md)."""

CHUNK_STEPS = 50
"""Steps per chunk of the differentiable loop; chunks after the stop are skipped."""

INITIAL_TRANSFER_PASSES = 6
"""Fixed-point passes that find the quasi-static load transfer at separation."""

ZONE_EDGE_WIDTH = 0.05
"""Width [m] over which a friction zone's multiplier blends in across its edge."""


@pytree
class FrictionZone:
    """A polygon (vertices, shape (n, 2), inertial frame [m]) with a friction ``multiplier`` [-]."""

    vertices: Array
    multiplier: Array | float


@pytree
class Scene:
    """The road: tire-road friction, friction zones, air density and gravity.

    Attributes
    ----------
    friction : [-] tire-road friction coefficient outside any zone.
    zones : friction zones; where they overlap, the later one wins.
    air_density : [kg/m^3]
    gravity : [m/s^2]
    """

    friction: Array | float
    zones: tuple[FrictionZone, ...] = ()
    air_density: Array | float = 1.204
    gravity: Array | float = STANDARD_GRAVITY


@pytree
class PlanarState:
    """Planar state in the inertial frame: CG position [m], heading [rad], velocity [m/s], yaw rate
    [rad/s]. Heading is continuous (whole turns accumulate)."""

    x: Array
    y: Array
    heading: Array
    velocity_x: Array
    velocity_y: Array
    yaw_rate: Array

    def as_array(self) -> Array:
        """Stacked ``(x, y, heading, velocity_x, velocity_y, yaw_rate)``."""
        return jnp.stack(
            [self.x, self.y, self.heading, self.velocity_x, self.velocity_y, self.yaw_rate], axis=-1
        )

    @classmethod
    def from_array(cls, values: Array) -> PlanarState:
        """Inverse of :meth:`as_array`."""
        return cls(*(values[..., i] for i in range(6)))

    @property
    def local_velocity(self) -> Array:
        """(forward, lateral) velocity in the vehicle frame [m/s], last axis."""
        return unrotate(self.heading, jnp.stack([self.velocity_x, self.velocity_y], axis=-1))

    @property
    def forward_velocity(self) -> Array:
        """Velocity along the vehicle's x axis [m/s]."""
        return self.local_velocity[..., 0]

    @property
    def lateral_velocity(self) -> Array:
        """Velocity along the vehicle's y axis (to its right) [m/s]."""
        return self.local_velocity[..., 1]


def separation_state(
    x: float,
    y: float,
    heading: float,
    forward_velocity: float,
    lateral_velocity: float,
    yaw_rate: float,
) -> PlanarState:
    """The inertial state from a separation state given in the vehicle frame.

    V_X = u cos(psi) - v sin(psi), V_Y = u sin(psi) + v cos(psi) (SAE axes, psi clockwise).
    """
    velocity = rotate(heading, jnp.stack(jnp.broadcast_arrays(forward_velocity, lateral_velocity), axis=-1))
    return PlanarState(
        x=jnp.asarray(x, dtype=float),
        y=jnp.asarray(y, dtype=float),
        heading=jnp.asarray(heading, dtype=float),
        velocity_x=jnp.asarray(velocity[..., 0], dtype=float),
        velocity_y=jnp.asarray(velocity[..., 1], dtype=float),
        yaw_rate=jnp.asarray(yaw_rate, dtype=float),
    )


@dataclasses.dataclass(frozen=True)
class Settings:
    """Integration settings (static: they fix the shape of the loop).

    Attributes
    ----------
    dt : [s] fixed Runge-Kutta step.
    max_time : [s] time limit (EDSMAC4's default 12 s).
    stop_speed : [m/s] the CG speed below which the vehicle may be at rest (0.25 mph).
    stop_yaw_rate : [rad/s] the yaw rate below which it may be at rest (5 deg/s).
    load_transfer_passes : extra fixed-point passes of the quasi-static load transfer in each force
        evaluation, each warm-started from the previous Runge-Kutta stage: 0 leaves a lag of one
        stage (first order in dt), 1 is converged to second order (the default).
    locate_stop : locate the stop within the step that meets the criteria (the default;
        :func:`_located`); False stops at the end of that step, as EDSMAC4's test does.
    """

    dt: float = DEFAULT_DT
    max_time: float = 12.0
    stop_speed: float = 0.25 * MPH
    stop_yaw_rate: float = math.radians(5.0)
    load_transfer_passes: int = 1
    locate_stop: bool = True

    @property
    def max_steps(self) -> int:
        """Steps to reach the time limit."""
        return math.ceil(self.max_time / self.dt - 1e-9)


def _zone_blend(points: Array, zone: FrictionZone) -> Array:
    """How far inside ``zone`` each point lies, 0 outside to 1 inside, blended over the edge.

    Signed distance to the polygon (positive inside, by the crossing rule) through a logistic of
    width ``ZONE_EDGE_WIDTH``; continuous because the sign flips only where the distance is zero.
    """
    start = zone.vertices
    end = jnp.roll(zone.vertices, -1, axis=0)
    edge = end - start
    rel = points[:, None, :] - start[None, :, :]
    t = jnp.clip(jnp.sum(rel * edge, -1) / jnp.sum(edge * edge, -1), 0.0, 1.0)
    gap = rel - t[..., None] * edge
    distance = jnp.sqrt(jnp.min(jnp.sum(gap * gap, -1), axis=1) + 1e-12)
    py = points[:, None, 1]
    crosses = (start[None, :, 1] > py) != (end[None, :, 1] > py)
    x_cross = start[None, :, 0] + (py - start[None, :, 1]) * edge[None, :, 0] / jnp.where(
        edge[None, :, 1] == 0.0, 1.0, edge[None, :, 1]
    )
    inside = jnp.sum(crosses & (points[:, None, 0] < x_cross), axis=1) % 2 == 1
    signed = jnp.where(inside, distance, -distance)
    return jax.nn.sigmoid(signed / ZONE_EDGE_WIDTH)


def friction_at(points: Array, scene: Scene) -> Array:
    """Tire-road friction at each point (shape (n, 2), inertial [m]): base times zone multipliers."""
    multiplier = jnp.ones(points.shape[0])
    for zone in scene.zones:
        blend = _zone_blend(points, zone)
        multiplier = multiplier * (1.0 - blend) + zone.multiplier * blend
    return scene.friction * multiplier


def _wheel_sum(values: Array) -> Array:
    """Sum over the four wheels, written out: XLA fuses it, where a reduction ends a fusion."""
    return values[0] + values[1] + values[2] + values[3]


class _Model(NamedTuple):
    """Everything a force evaluation needs that stays constant through a run (computed once)."""

    mass: Array
    yaw_inertia: Array
    wheel_x: Array
    wheel_y: Array
    steer_cos: Array
    steer_sin: Array
    static: Array
    pitch: Array
    roll: Array
    friction_multiplier: Array
    cornering_stiffness: Array
    longitudinal_stiffness: Array
    drag: Array
    slip: Array
    locked: Array
    frontal_drag: Array
    side_drag: Array
    side_force_arm: Array
    scene: Scene


def _prepare(vehicle: Vehicle, wheels: WheelConditions, scene: Scene) -> _Model:
    """Load transfer coefficients, wheel geometry and drag factors of one run.

    Quasi-static load transfer (EDSMAC4): dF_z = -+ m a_x h / (2L) on each front / rear wheel, and
    +- RCD m a_y h / T_f on the left / right front wheel, +- (1 - RCD) m a_y h / T_r at the rear.
    """
    m, h = vehicle.mass, vehicle.cg_height
    rcd = vehicle.roll_couple_distribution
    positions = vehicle.wheel_positions
    half_rho = 0.5 * scene.air_density
    aero = vehicle.aerodynamics
    return _Model(
        mass=m,
        yaw_inertia=vehicle.yaw_inertia,
        wheel_x=positions[:, 0],
        wheel_y=positions[:, 1],
        steer_cos=jnp.cos(wheels.steer),
        steer_sin=jnp.sin(wheels.steer),
        static=vehicle.static_wheel_loads(scene.gravity),
        pitch=jnp.array([-0.5, -0.5, 0.5, 0.5]) * m * h / vehicle.wheelbase,
        roll=jnp.array([1.0, -1.0, 0.0, 0.0]) * rcd * m * h / vehicle.front_track
        + jnp.array([0.0, 0.0, 1.0, -1.0]) * (1.0 - rcd) * m * h / vehicle.rear_track,
        friction_multiplier=jnp.asarray(vehicle.tire.friction_multiplier),
        cornering_stiffness=jnp.asarray(vehicle.tire.cornering_stiffness),
        longitudinal_stiffness=jnp.asarray(vehicle.tire.longitudinal_stiffness),
        drag=wheels.drag,
        slip=wheels.slip,
        locked=wheels.locked,
        frontal_drag=half_rho * aero.frontal_drag_area,
        side_drag=half_rho * aero.side_drag_area,
        side_force_arm=jnp.asarray(aero.side_force_arm),
        scene=scene,
    )


def _derivative(state: Array, transfer: Array, model: _Model, passes: int):
    """State derivative, and the body-frame acceleration (a_x, a_y) it implies.

    ``transfer`` is the body-frame acceleration [m/s^2] that sets the quasi-static load transfer;
    ``passes`` more fixed-point passes recompute it from the tire forces. The returned acceleration
    warm-starts the next evaluation.
    """
    x, y, psi, vx, vy, r = (state[i] for i in range(6))
    c, s = jnp.cos(psi), jnp.sin(psi)
    u = vx * c + vy * s
    v = -vx * s + vy * c

    wx, wy = model.wheel_x, model.wheel_y
    if model.scene.zones:
        ground = jnp.stack([x + wx * c - wy * s, y + wx * s + wy * c], axis=-1)
        mu = friction_at(ground, model.scene) * model.friction_multiplier
    else:
        mu = model.scene.friction * model.friction_multiplier * jnp.ones(4)

    wheel_u = u - r * wy
    wheel_v = v + r * wx
    cd, sd = model.steer_cos, model.steer_sin
    slips = slip_state(
        wheel_u * cd + wheel_v * sd,
        -wheel_u * sd + wheel_v * cd,
        mu,
        model.cornering_stiffness,
        model.longitudinal_stiffness,
        model.drag,
        model.slip,
        model.locked,
    )

    aero_x = -model.frontal_drag * u * jnp.abs(u)
    aero_y = -model.side_drag * v * jnp.abs(v)
    aero_moment = -model.side_force_arm * aero_y

    def resultant(ax, ay):
        normal = normal_loads(model.static, model.pitch * ax, model.roll * ay)
        fx_w, fy_w = forces_at_load(slips, normal)
        fx = fx_w * cd - fy_w * sd
        fy = fx_w * sd + fy_w * cd
        force_x = _wheel_sum(fx) + aero_x
        force_y = _wheel_sum(fy) + aero_y
        moment = _wheel_sum(wx * fy - wy * fx) + aero_moment
        return force_x / model.mass, force_y / model.mass, moment

    ax, ay, moment = resultant(transfer[0], transfer[1])
    for _ in range(passes):
        ax, ay, moment = resultant(ax, ay)
    rate = jnp.stack([vx, vy, r, ax * c - ay * s, ax * s + ay * c, moment / model.yaw_inertia])
    return rate, jnp.stack([ax, ay])


def _rk4_step(state, transfer, dt, model, passes):
    """One Runge-Kutta step; each stage warm-starts the load transfer from the stage before.

    Returns the new state, its load transfer, and the state derivative at the step's start.
    """
    k1, a1 = _derivative(state, transfer, model, passes)
    k2, a2 = _derivative(state + 0.5 * dt * k1, a1, model, passes)
    k3, a3 = _derivative(state + 0.5 * dt * k2, a2, model, passes)
    k4, a4 = _derivative(state + dt * k3, a3, model, passes)
    return state + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4), a4, k1


def _transfer_pass(state, transfer, model):
    """One fixed-point pass of the quasi-static load transfer: the acceleration under ``transfer``."""
    return _derivative(state, transfer, model, 0)[1]


def _initial_transfer(state, model, transfer_pass=_transfer_pass):
    """The quasi-static acceleration at the start, by fixed-point passes from static loads.

    The passes are a loop, not unrolled: traced and compiled once, they cost a spin-out's programs
    one force evaluation instead of ``INITIAL_TRANSFER_PASSES + 1``. ``transfer_pass`` may be the
    pass batched over leading axes of ``state`` and ``model`` (the loop then runs on the batch)."""

    def one_pass(_, transfer):
        return transfer_pass(state, transfer, model)

    return jax.lax.fori_loop(0, INITIAL_TRANSFER_PASSES + 1, one_pass, jnp.zeros((*state.shape[:-1], 2)))


def _rest_margin(state, settings: Settings):
    """``max(V / V_stop, |r| / r_stop) - 1``: negative where both stop criteria hold."""
    speed = jnp.sqrt(state[3] ** 2 + state[4] ** 2 + 1e-12)
    return jnp.maximum(speed / settings.stop_speed, jnp.abs(state[5]) / settings.stop_yaw_rate) - 1.0


def _at_rest(state, settings: Settings):
    """Both stop criteria hold (the margin that :func:`_located` interpolates is negative)."""
    return _rest_margin(state, settings) < 0.0


def _located(previous, previous_rate, state, rate, settings: Settings):
    """The state where the stop criteria are first met within the last step, its derivative, and the
    fraction of the step at which they are met.

    The criteria's margin g (:func:`_rest_margin`) is positive at the step's start and negative at its
    end; its zero is taken on the line between them, ``s = g_0 / (g_0 - g_1)``, and the state there on
    the cubic Hermite interpolant of the step (the states and derivatives at both ends):

        x(s) = h00 x_0 + h10 dt f_0 + h01 x_1 + h11 dt f_1,
        h00 = 2s^3 - 3s^2 + 1, h10 = s^3 - 2s^2 + s, h01 = -2s^3 + 3s^2, h11 = s^3 - s^2.

    The derivative there is the line between ``f_0`` and ``f_1``. Where the criteria move from one
    step to the next the located state is the same from both (s = 1 of one step, s = 0 of the next),
    so the rest state has no jump of a step's travel. A run that follows another's steps
    (:func:`rest_states_following`) may have g_1 slightly positive; its s then lies a little past 1,
    on the same smooth interpolant. A run at rest from the start has g_0 < 0 and keeps its state.
    """
    g0, g1 = _rest_margin(previous, settings), _rest_margin(state, settings)
    crossing = g0 > 0.0
    s = jnp.where(crossing, g0 / jnp.where(crossing, g0 - g1, 1.0), 1.0)
    s = jnp.clip(s, -1.0, 2.0)
    s2, s3 = s * s, s * s * s
    dt = settings.dt
    located = (
        (2 * s3 - 3 * s2 + 1) * previous
        + (s3 - 2 * s2 + s) * dt * previous_rate
        + (3 * s2 - 2 * s3) * state
        + (s3 - s2) * dt * rate
    )
    return located, (1.0 - s) * previous_rate + s * rate, s


def _completed(state, rate, model):
    """Add the small distance and rotation still to go at the stop, at the current deceleration.

    At the stop criteria the vehicle still moves at up to ``stop_speed``; under a constant
    deceleration a it travels V|V| / (2a) further (and turns r|r| / (2 alpha)). Adding this removes
    most of the threshold's bias.
    """
    speed = jnp.sqrt(state[3] ** 2 + state[4] ** 2 + 1e-12)
    decel = -(rate[3] * state[3] + rate[4] * state[4]) / speed
    decel = jnp.maximum(decel, 0.1 * model.scene.gravity)
    yaw_decel = jnp.maximum(-rate[5] * jnp.sign(state[5]), 0.5)
    go = 0.5 * speed / decel
    turn = 0.5 * state[5] * jnp.abs(state[5]) / yaw_decel
    return state.at[0].add(state[3] * go).at[1].add(state[4] * go).at[2].add(turn)


class Rest(NamedTuple):
    """The state at rest, the time it was reached [s], and whether the stop criteria were met."""

    state: PlanarState
    time: Array
    stopped: Array


def steps_taken(time: float, dt: float) -> int:
    """The Runge-Kutta steps a run took to reach ``time`` [s]: its stop lies within the last one."""
    return math.ceil(round(time / dt, 6))


class _Carry(NamedTuple):
    state: Array
    transfer: Array
    steps: Array
    stopped: Array
    previous: Array
    """The state at the start of the last step taken."""
    previous_rate: Array
    """Its derivative."""


def _carry_at(state: Array, transfer: Array, settings: Settings) -> _Carry:
    return _Carry(state, transfer, jnp.asarray(0), _at_rest(state, settings), state, jnp.zeros_like(state))


def _start(initial: PlanarState, model: _Model, settings: Settings) -> _Carry:
    state = initial.as_array()
    return _carry_at(state, _initial_transfer(state, model), settings)


def _advance(carry: _Carry, model: _Model, settings: Settings) -> _Carry:
    """One step, or none once the vehicle is at rest or the time limit is reached."""
    moving = ~carry.stopped & (carry.steps < settings.max_steps)
    state, transfer, rate = _rk4_step(
        carry.state, carry.transfer, settings.dt, model, settings.load_transfer_passes
    )
    steps = carry.steps + moving.astype(carry.steps.dtype)
    stopped = carry.stopped | (moving & _at_rest(state, settings))
    return _Carry(
        jnp.where(moving, state, carry.state),
        jnp.where(moving, transfer, carry.transfer),
        steps,
        stopped,
        jnp.where(moving, carry.state, carry.previous),
        jnp.where(moving, rate, carry.previous_rate),
    )


def _finish(carry: _Carry, model: _Model, settings: Settings) -> Rest:
    """The rest state: located within the last step (``settings.locate_stop``) and completed."""
    state = carry.state
    rate, _ = _derivative(state, carry.transfer, model, settings.load_transfer_passes)
    time = carry.steps * settings.dt
    if settings.locate_stop:
        state, rate, fraction = _located(carry.previous, carry.previous_rate, state, rate, settings)
        time = time - (1.0 - fraction) * settings.dt
    final = jnp.where(carry.stopped, _completed(state, rate, model), carry.state)
    time = jnp.where(carry.stopped, time, carry.steps * settings.dt)
    return Rest(PlanarState.from_array(final), time, carry.stopped)


def rest_state(
    vehicle: Vehicle,
    wheels: WheelConditions,
    scene: Scene,
    initial: PlanarState,
    settings: Settings = Settings(),
) -> Rest:
    """Simulate from ``initial`` to rest; reverse-mode differentiable.

    Parameters
    ----------
    vehicle, wheels, scene : the vehicle, its post-impact wheel conditions, and the road.
    initial : state at separation (inertial frame).
    settings : step, time limit and stop criteria (static).

    Returns
    -------
    :class:`Rest`: the rest state (position [m], continuous heading [rad]), the time [s] and whether
    the stop criteria were met before the time limit (if not, the state at the limit).

    Notes
    -----
    Fourth-order Runge-Kutta at a fixed step ``settings.dt``; the stop test follows EDSMAC4 (SAE
    2020-01-0639, Appendix C: linear 0.25 mph, angular 5 deg/s). Chunks of ``CHUNK_STEPS`` steps
    after the stop are skipped by ``lax.cond``, so one run costs what its motion needs. Each step is
    recomputed in the reverse pass (``jax.checkpoint``), which then keeps only the carry of each step:
    the program of ``jax.grad`` is half as large, compiles in a third less time and runs faster.
    """
    model = _prepare(vehicle, wheels, scene)
    chunks = -(-settings.max_steps // CHUNK_STEPS)

    @jax.checkpoint
    def step(carry, _):
        return _advance(carry, model, settings), None

    def run_chunk(carry):
        return jax.lax.scan(step, carry, None, length=CHUNK_STEPS)[0]

    def chunk(carry, _):
        finished = carry.stopped | (carry.steps >= settings.max_steps)
        return jax.lax.cond(finished, lambda c: c, run_chunk, carry), None

    start = _start(initial, model, settings)
    carry, _ = jax.lax.scan(chunk, start, None, length=chunks)
    return _finish(carry, model, settings)


def rest_state_forward(
    vehicle: Vehicle,
    wheels: WheelConditions,
    scene: Scene,
    initial: PlanarState,
    settings: Settings = Settings(),
) -> Rest:
    """As :func:`rest_state`, with a ``while_loop``: the fastest under ``vmap`` (forward-mode only).

    A ``vmap``ped batch runs until its last member stops, with the stopped ones held.
    """
    model = _prepare(vehicle, wheels, scene)

    def moving(carry):
        return ~carry.stopped & (carry.steps < settings.max_steps)

    def advance(carry):
        return _advance(carry, model, settings)

    start = _start(initial, model, settings)
    carry = jax.lax.while_loop(moving, advance, start)
    return _finish(carry, model, settings)


def rest_states(
    vehicles: Vehicle,
    wheels: WheelConditions,
    scenes: Scene,
    initials: PlanarState,
    settings: Settings = Settings(),
) -> Rest:
    """Each run to rest on its own (leading axis: the runs): ``jax.vmap`` of :func:`rest_state_forward`,
    with the loop written for the batch (:func:`rest_states_following_groups`, a group per run), so
    that JAX traces its body once."""
    return _grouped_along(1, (vehicles, wheels, scenes, initials), settings)


def rest_states_following(
    vehicles: Vehicle,
    wheels: WheelConditions,
    scenes: Scene,
    initials: PlanarState,
    settings: Settings = Settings(),
) -> Rest:
    """Runs to rest that all take the steps of the first one (leading axis: the runs).

    Every run steps while the first one moves and stops when it stops (its stop criteria, or the
    time limit); each then locates its own stop within that last step (:func:`_located`, where
    ``settings.locate_stop``) and adds its own remaining distance (:func:`_completed`). With a single run
    this is :func:`rest_state_forward`. Runs whose inputs differ from the first one's by ``h``
    differ in their rest states by ``h`` times the derivative that forward mode gives (which also
    holds the number of steps), so differences of such runs are a Jacobian without the kinks of
    separate stops (the solve's, docs/inverse.md).

    Parameters
    ----------
    vehicles, wheels, scenes, initials : the inputs of each run, each leaf with a leading axis of runs.
    settings : step, time limit and stop criteria (static), the same for all runs.

    Returns
    -------
    :class:`Rest` of each run (leading axis of runs); every run's ``stopped`` is the first run's, and
    its ``time`` the first run's last step with its own located fraction of it.
    """
    return _grouped_along(0, (vehicles, wheels, scenes, initials), settings)


def rest_states_following_groups(
    vehicles: Vehicle,
    wheels: WheelConditions,
    scenes: Scene,
    initials: PlanarState,
    settings: Settings = Settings(),
) -> Rest:
    """:func:`rest_states_following` for several groups of runs at once, in one loop: each group's
    runs take the steps of that group's first run, and the loop ends when every group has stopped.

    The same as ``jax.vmap`` of :func:`rest_states_following` over the groups, but the loop is
    written for the whole batch, so that JAX traces its body once (a ``vmap`` of a ``while_loop``
    traces it again to find which of its values are batched, and once more to batch them).

    Parameters
    ----------
    vehicles, wheels, scenes, initials : each leaf with leading axes (groups, runs).
    settings : as for :func:`rest_states_following`.

    Returns
    -------
    :class:`Rest` with leading axes (groups, runs).
    """
    models = _per_run(_prepare, 0)(vehicles, wheels, scenes)
    states = _per_run(PlanarState.as_array, 0)(initials)
    # The initial passes as one loop over the whole batch: a loop under vmap would be traced again.
    transfer = _initial_transfer(states, models, _per_run(_transfer_pass, 0))
    advance = _per_run(_advance, (0, 0, None))

    def followed(carry: _Carry) -> _Carry:
        return carry._replace(stopped=jnp.broadcast_to(carry.stopped[:, :1], carry.stopped.shape))

    def moving(carry):
        return jnp.any(~carry.stopped[:, 0] & (carry.steps[:, 0] < settings.max_steps))

    start = followed(_per_run(_carry_at, (0, 0, None))(states, transfer, settings))
    carry = jax.lax.while_loop(moving, lambda c: followed(advance(c, models, settings)), start)
    return _per_run(_finish, (0, 0, None))(carry, models, settings)


def _grouped_along(axis: int, inputs: tuple, settings: Settings) -> Rest:
    """:func:`rest_states_following_groups` with an axis of size one inserted at ``axis`` of every input
    leaf (0: one group of runs; 1: a group per run) and taken out of the result again."""
    grouped = jax.tree_util.tree_map(lambda a: jnp.expand_dims(a, axis), inputs)
    return jax.tree_util.tree_map(
        lambda a: jnp.squeeze(a, axis), rest_states_following_groups(*grouped, settings)
    )


def _per_run(fun, in_axes):
    """``fun`` over the leading axes (groups, runs) of its arguments (``in_axes`` as for ``jax.vmap``)."""
    return jax.vmap(jax.vmap(fun, in_axes=in_axes), in_axes=in_axes)


class History(NamedTuple):
    """Time history: ``times`` [s] (n,), ``states`` (n, 6) inertial, held at rest once stopped."""

    times: Array
    states: Array
    rest: Rest


def trajectory(
    vehicle: Vehicle,
    wheels: WheelConditions,
    scene: Scene,
    initial: PlanarState,
    settings: Settings = Settings(),
) -> History:
    """The whole time history to rest (held at rest once stopped), for diagrams and checks."""
    model = _prepare(vehicle, wheels, scene)

    def step(carry, _):
        carry = _advance(carry, model, settings)
        return carry, carry.state

    start = _start(initial, model, settings)
    carry, states = jax.lax.scan(step, start, None, length=settings.max_steps)
    states = jnp.concatenate([start.state[None, :], states], axis=0)
    times = jnp.arange(settings.max_steps + 1) * settings.dt
    return History(times, states, _finish(carry, model, settings))
