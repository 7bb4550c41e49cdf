"""The planar 3-DOF spin-out: published rest positions, a skid, convergence, jit/vmap/grad."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invrecon.models.tires import fiala_force, wheel_forces
from invrecon.models.trajectory import (
    FrictionZone,
    Scene,
    Settings,
    friction_at,
    rest_state,
    rest_state_forward,
    rest_states,
    rest_states_following,
    rest_states_following_groups,
    separation_state,
    steps_taken,
    trajectory,
)
from invrecon.units import FOOT, STANDARD_GRAVITY
from invrecon.vehicle import Aerodynamics, WheelConditions

rest_jit = jax.jit(rest_state, static_argnames="settings")
fast_jit = jax.jit(rest_state_forward, static_argnames="settings")
following_jit = jax.jit(rest_states_following, static_argnames="settings")


def test_fiala_is_linear_small_and_saturates_smoothly():
    peak = 3000.0
    small = 1.0
    assert float(fiala_force(small, peak)) == pytest.approx(small, rel=1e-3)
    assert float(fiala_force(3 * peak, peak)) == pytest.approx(peak, rel=1e-12)
    assert float(fiala_force(10 * peak, peak)) == pytest.approx(peak, rel=1e-12)
    assert float(fiala_force(-10 * peak, peak)) == pytest.approx(-peak, rel=1e-12)
    slope = jax.grad(fiala_force)
    assert float(slope(0.0, peak)) == pytest.approx(1.0)
    assert float(slope(3 * peak * (1 - 1e-9), peak)) == pytest.approx(0.0, abs=1e-6)


def test_locked_wheel_slides_against_its_velocity_at_full_friction():
    fx, fy = wheel_forces(10.0, -10.0, 4000.0, 0.7, 58000.0, 44000.0, 0.0, 0.0, 1.0)
    assert float(jnp.hypot(fx, fy)) == pytest.approx(0.7 * 4000.0, rel=1e-4)
    assert float(fx) < 0 < float(fy)
    assert float(fx) == pytest.approx(-float(fy), rel=1e-12)


def test_rolling_wheel_respects_the_friction_circle():
    for lateral in (0.1, 1.0, 5.0, 20.0):
        fx, fy = wheel_forces(20.0, lateral, 4000.0, 0.7, 58000.0, 44000.0, 0.1, 0.0, 0.0)
        assert float(jnp.hypot(fx, fy)) <= 0.7 * 4000.0 * (1 + 1e-9)
        assert float(fx) == pytest.approx(-0.1 * 4000.0, rel=1e-3)


def test_braked_wheel_uses_the_longitudinal_stiffness():
    stiffness = 44000.0
    fx, fy = wheel_forces(20.0, 0.0, 4000.0, 0.7, 58000.0, stiffness, 0.0, 0.001, 0.0)
    assert float(fy) == pytest.approx(0.0, abs=1e-9)
    assert float(fx) == pytest.approx(-stiffness * 0.001 / 0.999, rel=1e-2)


def test_nominal_accord_rest_lies_within_the_published_spread_widened_by_5_ft(accord):
    rest = rest_jit(*accord, settings=Settings())
    x, y = float(rest.state.x) / FOOT, float(rest.state.y) / FOOT
    heading = math.degrees(float(rest.state.heading))
    assert bool(rest.stopped)
    assert 18.3 <= x <= 36.6
    assert -140.4 <= y <= -105.9
    assert -1055.0 <= heading <= -950.0
    assert 3.0 < float(rest.time) < 8.0


def test_default_step_is_converged_against_half_a_millisecond(accord):
    default = rest_jit(*accord, settings=Settings())
    fine = rest_jit(*accord, settings=Settings(dt=0.0005))
    assert abs(float(default.state.x - fine.state.x)) / FOOT < 0.1
    assert abs(float(default.state.y - fine.state.y)) / FOOT < 0.1
    assert abs(math.degrees(float(default.state.heading - fine.state.heading))) < 0.5


def test_straight_locked_wheel_skid_obeys_v2_over_2_mu_g(accord):
    vehicle, _, _, _ = accord
    locked = WheelConditions.from_lists([0.0] * 4, [0.0] * 4, [1.0] * 4, [0.0] * 4)
    scene = Scene(friction=0.7)
    speed = 20.0
    initial = separation_state(0.0, 0.0, 0.3, speed, 0.0, 0.0)
    rest = rest_jit(vehicle, locked, scene, initial, settings=Settings())
    distance = math.hypot(float(rest.state.x), float(rest.state.y))
    expected = speed**2 / (2 * 0.7 * STANDARD_GRAVITY)
    assert distance == pytest.approx(expected, rel=0.005)
    assert float(rest.state.heading) == pytest.approx(0.3, abs=1e-9)


def test_the_located_stop_has_no_jump_where_the_stop_moves_a_step(accord):
    """Over +-0.5 % of the separation speed the Accord's stop moves by a step. Stopped at the end of
    the step, the rest state jumps there (a second difference far above the smooth curve's) and so
    does the time, by the step; located within the step, neither does."""
    vehicle, wheels, scene, initial = accord
    count = 201
    scale = jnp.linspace(0.995, 1.005, count)

    def batch(tree):
        return jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (count, *jnp.shape(a))), tree)

    initials = dataclasses.replace(
        batch(initial), velocity_x=initial.velocity_x * scale, velocity_y=initial.velocity_y * scale
    )
    run = jax.jit(rest_states, static_argnames="settings")
    jumps, time_jumps = {}, {}
    for locate in (False, True):
        settings = Settings(locate_stop=locate)
        rest = run(batch(vehicle), batch(wheels), batch(scene), initials, settings=settings)
        assert bool(np.all(np.asarray(rest.stopped)))
        times = np.asarray(rest.time)
        assert len({steps_taken(time, 0.01) for time in times}) >= 2  # the stop moves a step
        second = np.abs(np.diff(np.asarray(rest.state.as_array())[:, :3], 2, axis=0))
        jumps[locate] = second.max(axis=0) / np.median(second, axis=0)
        time_jumps[locate] = np.abs(np.diff(times)).max()
    assert np.max(jumps[False]) > 15.0 and time_jumps[False] == pytest.approx(0.01)
    assert np.max(jumps[True]) < 8.0 and time_jumps[True] < 0.001


def test_time_limit_is_reported(accord):
    rest = rest_jit(*accord, settings=Settings(max_time=1.0))
    assert not bool(rest.stopped)
    assert float(rest.time) == pytest.approx(1.0)


def test_history_ends_at_the_rest_state(accord):
    history = jax.jit(trajectory, static_argnames="settings")(*accord, settings=Settings())
    rest = rest_jit(*accord, settings=Settings())
    steps = steps_taken(float(history.rest.time), 0.01)
    assert float(history.rest.time) == pytest.approx(float(rest.time))
    np.testing.assert_allclose(history.states[0], accord[3].as_array())
    # The rest state adds the last few millimetres at the stop deceleration to the held state.
    assert abs(float(history.states[steps, 0] - rest.state.x)) < 0.01
    assert float(history.rest.state.heading) == pytest.approx(float(rest.state.heading), abs=1e-12)


def test_jit_equals_eager_and_fast_loop_equals_differentiable_loop(accord):
    settings = Settings(max_time=0.1)
    jitted = rest_jit(*accord, settings=settings)
    with jax.disable_jit():
        eager = rest_state(*accord, settings)
    np.testing.assert_allclose(eager.state.as_array(), jitted.state.as_array(), rtol=1e-12, atol=1e-12)
    full = Settings()
    np.testing.assert_allclose(
        fast_jit(*accord, settings=full).state.as_array(),
        rest_jit(*accord, settings=full).state.as_array(),
        rtol=1e-12,
        atol=1e-12,
    )


def test_vmap_over_parameter_sets_equals_the_loop(accord):
    vehicle, wheels, scene, initial = accord
    frictions = jnp.array([0.65, 0.70, 0.75])
    masses = jnp.array([1380.0, 1445.0, 1520.0])

    def run(mu, mass):
        return rest_state_forward(
            dataclasses.replace(vehicle, mass=mass), wheels, dataclasses.replace(scene, friction=mu), initial
        ).state.as_array()

    batched = jax.jit(jax.vmap(run))(frictions, masses)
    loop = np.stack([jax.jit(run)(mu, m) for mu, m in zip(frictions, masses, strict=True)])
    np.testing.assert_allclose(np.asarray(batched), loop, rtol=1e-12, atol=1e-12)
    # More friction, shorter slide.
    assert float(jnp.hypot(batched[0, 0], batched[0, 1])) > float(jnp.hypot(batched[2, 0], batched[2, 1]))


def test_following_runs_take_the_first_runs_steps(accord):
    vehicle, wheels, scene, initial = accord
    frictions = jnp.array([0.70, 0.60, 0.80])

    def batch(tree):
        return jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (3, *jnp.shape(a))), tree)

    scenes = dataclasses.replace(batch(scene), friction=frictions)
    following = following_jit(batch(vehicle), batch(wheels), scenes, batch(initial))
    alone = [fast_jit(vehicle, wheels, dataclasses.replace(scene, friction=mu), initial) for mu in frictions]
    # The first run is the run alone; the others stop after its last step (each locating its own
    # stop within that step or, where it would have gone on, up to a step past it).
    np.testing.assert_allclose(
        following.state.as_array()[0], alone[0].state.as_array(), rtol=1e-12, atol=1e-12
    )
    assert float(following.time[0]) == float(alone[0].time)
    last_step = steps_taken(float(alone[0].time), 0.01) * 0.01
    assert np.all(np.abs(np.asarray(following.time) - last_step) <= 0.01 + 1e-9)
    assert bool(np.all(np.asarray(following.stopped)))
    assert float(alone[1].time) > float(alone[0].time) > float(alone[2].time)
    # Lower friction, longer slide: the held run is short of its own rest, the other went on.
    distance = np.hypot(*np.asarray(following.state.as_array())[:, :2].T)
    own = [float(np.hypot(*np.asarray(a.state.as_array())[:2])) for a in alone]
    assert own[2] < distance[2] and distance[1] < own[1]


def test_the_batch_loops_equal_the_single_runs(accord):
    """rest_states_following_groups gives each group what rest_states_following gives it alone, and
    rest_states each run what rest_state_forward gives it; the groups stop at different times (the
    first one held meanwhile)."""
    vehicle, wheels, scene, initial = accord
    frictions = jnp.array([[0.90, 0.80, 1.00], [0.60, 0.50, 0.70]])

    def batch(tree, shape):
        return jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (*shape, *jnp.shape(a))), tree)

    scenes = dataclasses.replace(batch(scene, (2, 3)), friction=frictions)
    grouped = jax.jit(rest_states_following_groups)(
        batch(vehicle, (2, 3)), batch(wheels, (2, 3)), scenes, batch(initial, (2, 3))
    )
    flat = jax.tree_util.tree_map(lambda a: a.reshape(6, *a.shape[2:]), scenes)
    each = jax.jit(rest_states)(batch(vehicle, (6,)), batch(wheels, (6,)), flat, batch(initial, (6,)))

    def stacked(rests):
        return jax.tree_util.tree_map(lambda *leaves: np.stack(leaves), *rests)

    groups = stacked(
        [
            following_jit(
                batch(vehicle, (3,)),
                batch(wheels, (3,)),
                dataclasses.replace(batch(scene, (3,)), friction=mu),
                batch(initial, (3,)),
            )
            for mu in frictions
        ]
    )
    alone = stacked(
        [
            fast_jit(vehicle, wheels, dataclasses.replace(scene, friction=mu), initial)
            for mu in frictions.ravel()
        ]
    )
    for ours, reference in ((grouped, groups), (each, alone)):
        np.testing.assert_allclose(
            np.asarray(ours.state.as_array()), np.asarray(reference.state.as_array()), rtol=1e-12, atol=1e-12
        )
        np.testing.assert_array_equal(np.asarray(ours.time), np.asarray(reference.time))
        np.testing.assert_array_equal(np.asarray(ours.stopped), np.asarray(reference.stopped))
    # The high-friction group stops first and is held while the other slides on.
    times = np.asarray(grouped.time)
    assert np.all(np.abs(times - times[:, :1]) <= 0.02) and times[0, 0] + 0.02 < times[1, 0]
    assert len(set(np.asarray(each.time).tolist())) == 6


def test_friction_zone_blends_across_its_edge():
    square = FrictionZone(
        vertices=jnp.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]), multiplier=0.5
    )
    scene = Scene(friction=0.8, zones=(square,))
    points = jnp.array([[5.0, 5.0], [-5.0, 5.0], [0.0, 5.0], [5.0, 10.0]])
    mu = np.asarray(friction_at(points, scene))
    np.testing.assert_allclose(mu[:2], [0.4, 0.8], rtol=1e-9)
    np.testing.assert_allclose(mu[2:], [0.6, 0.6], rtol=1e-4)


def _all_features(accord):
    """The Accord with steer, a braked wheel, aerodynamics and a friction zone on its path."""
    vehicle, _, scene, initial = accord
    vehicle = dataclasses.replace(
        vehicle, aerodynamics=Aerodynamics(frontal_drag_area=0.93, side_drag_area=4.46, side_force_arm=0.23)
    )
    wheels = WheelConditions.from_lists(
        drag=[0.10, 0.10, 0.0, 0.007],
        slip=[0.0, 0.0, 0.0, 0.02],
        locked=[0, 0, 1, 0],
        steer=[0.05, 0.05, 0, 0],
    )
    zone = FrictionZone(
        vertices=jnp.array([[-5.0, -30.0], [20.0, -30.0], [20.0, -20.0], [-5.0, -20.0]]), multiplier=0.8
    )
    scene = dataclasses.replace(scene, zones=(zone,))
    return vehicle, wheels, scene, initial


def test_rest_state_gradients_agree_with_finite_differences(accord):
    # Every leaf a strongly typed float64 array, as the bumped copies below are: a weakly typed leaf
    # replaced by a strong one would compile the forward run again for each.
    params = jax.tree_util.tree_map(lambda a: np.asarray(a, dtype=float), _all_features(accord))
    settings = Settings()

    def rest_vector(p):
        return rest_state(*p, settings).state.as_array()[:3]

    weights = jnp.array([1.0, 0.7, 3.0])

    def objective(p):
        return jnp.dot(weights, rest_vector(p))

    gradient = jax.jit(jax.grad(objective))(params)
    forward = jax.jit(objective)
    leaves, treedef = jax.tree_util.tree_flatten(params)
    grad_leaves = jax.tree_util.tree_leaves(gradient)
    checked = 0
    for index, (leaf, grad_leaf) in enumerate(zip(leaves, grad_leaves, strict=True)):
        flat = np.asarray(leaf, dtype=float).ravel()
        for k in range(flat.size):
            scale = max(abs(flat[k]), 1e-2)
            h = 1e-5 * scale
            values = []
            for sign in (1.0, -1.0):
                bumped = flat.copy()
                bumped[k] += sign * h
                new = list(leaves)
                new[index] = jnp.asarray(bumped.reshape(np.shape(leaf)))
                values.append(float(forward(jax.tree_util.tree_unflatten(treedef, new))))
            fd = (values[0] - values[1]) / (2 * h)
            g = float(np.asarray(grad_leaf).ravel()[k])
            assert g == pytest.approx(fd, rel=2e-3, abs=2e-4 / scale), (index, k, g, fd)
            checked += 1
    assert checked >= 30
