"""The spin-out at the ends of every documented scene and tire range, and wheels that lift off."""

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invrecon.case import load_case
from invrecon.models.tires import LIFT_BAND, fiala_force, forces_at_load, normal_loads, slip_state
from invrecon.models.trajectory import Settings, rest_state, separation_state
from invrecon.units import STANDARD_GRAVITY
from invrecon.workflows.inputs import initial_state, scene_from_case, vehicle_model, wheel_conditions

jax.config.update("jax_enable_x64", True)

ACCORD = Path(__file__).resolve().parents[1] / "cases" / "sae_2020_0639_accord_nominal.toml"
SETTINGS = Settings()


@pytest.fixture(scope="module")
def accord():
    """(vehicle, wheels, scene, initial) of the SAE 2020-01-0639 nominal run, parameters as arrays."""
    case = load_case(ACCORD)
    spec = case.vehicles[0]
    scene = scene_from_case(case)
    scene = dataclasses.replace(scene, friction=jnp.asarray(scene.friction, dtype=float))
    return vehicle_model(spec), wheel_conditions(spec), scene, initial_state(spec)


def _rest_and_slope(vehicle, wheels, scene, initial):
    """The rest state (6,) and d(rest x)/d(scene friction) [m]."""

    def rest_x(friction):
        rest = rest_state(vehicle, wheels, dataclasses.replace(scene, friction=friction), initial, SETTINGS)
        return rest.state.x, rest.state.as_array()

    slope, state = jax.grad(rest_x, has_aux=True)(scene.friction)
    return state, slope


rest_and_slope = jax.jit(_rest_and_slope)


def _with(accord, friction=None, multiplier=None, rcd=None, cg_height=None):
    vehicle, wheels, scene, initial = accord
    if multiplier is not None:
        tire = dataclasses.replace(vehicle.tire, friction_multiplier=jnp.asarray(multiplier, dtype=float))
        vehicle = dataclasses.replace(vehicle, tire=tire)
    if rcd is not None:
        vehicle = dataclasses.replace(vehicle, roll_couple_distribution=jnp.asarray(rcd, dtype=float))
    if cg_height is not None:
        vehicle = dataclasses.replace(vehicle, cg_height=jnp.asarray(cg_height, dtype=float))
    if friction is not None:
        scene = dataclasses.replace(scene, friction=jnp.asarray(friction, dtype=float))
    return vehicle, wheels, scene, initial


ENDS = [
    pytest.param({"friction": 0.05}, id="friction-0.05"),
    pytest.param({"friction": 2.0}, id="friction-2.0"),
    pytest.param({"multiplier": 0.05}, id="multiplier-0.05"),
    pytest.param({"multiplier": 2.0}, id="multiplier-2.0"),
    pytest.param({"rcd": 0.0}, id="rcd-0"),
    pytest.param({"rcd": 1.0}, id="rcd-1"),
    pytest.param({"cg_height": 0.0}, id="cg-0"),
    pytest.param({"cg_height": 1.0}, id="cg-1m"),
    pytest.param({"friction": 2.0, "cg_height": 1.0, "rcd": 1.0}, id="friction-2-cg-1m-rcd-1"),
    pytest.param({"friction": 2.0, "multiplier": 2.0, "cg_height": 1.0, "rcd": 0.0}, id="all-high-rcd-0"),
]


@pytest.mark.parametrize("ends", ENDS)
def test_every_range_end_comes_to_a_finite_rest_with_a_finite_gradient(accord, ends):
    state, slope = rest_and_slope(*_with(accord, **ends))
    assert np.all(np.isfinite(np.asarray(state))), state
    assert np.isfinite(float(slope)), slope
    initial = accord[3]
    reach = float(jnp.hypot(initial.velocity_x, initial.velocity_y)) * SETTINGS.max_time
    assert float(jnp.hypot(state[0], state[1])) < reach


def test_more_friction_stops_the_spin_sooner(accord):
    distances = []
    for friction in (0.7, 1.2, 1.3, 2.0):
        state, _ = rest_and_slope(*_with(accord, friction=friction))
        distances.append(float(jnp.hypot(state[0], state[1])))
    assert distances == sorted(distances, reverse=True)


def test_a_high_cg_slide_decelerates_at_mu_g_not_more(accord):
    """A sideways slide lifts the inner wheels; the loads still add up to the weight."""
    friction, speed = 2.0, 15.0
    vehicle, wheels, scene, _ = _with(accord, friction=friction, cg_height=1.0)
    slide = separation_state(0.0, 0.0, 0.0, 0.0, speed, 0.0)
    state, slope = rest_and_slope(vehicle, wheels, scene, slide)
    assert float(state[1]) == pytest.approx(speed**2 / (2.0 * friction * STANDARD_GRAVITY), rel=0.02)
    assert np.isfinite(float(slope))


def test_normal_loads_are_the_transfer_until_a_wheel_lifts():
    static = jnp.array([4300.0, 4300.0, 2800.0, 2800.0])
    pitch = jnp.array([-300.0, -300.0, 300.0, 300.0])
    roll = jnp.array([1500.0, -1500.0, 1000.0, -1000.0])
    assert np.array_equal(np.asarray(normal_loads(static, pitch, roll)), np.asarray(static + pitch + roll))


@pytest.mark.parametrize(
    ("pitch_share", "roll_share"),
    [(0.0, 1.5), (0.0, -3.0), (0.7, 0.0), (-1.5, 0.0), (-2.0, 5.0), (0.0, 1.0 - LIFT_BAND / 2)],
)
def test_lifted_wheels_carry_nothing_and_the_weight_is_kept(pitch_share, roll_share):
    static = jnp.array([4300.0, 4300.0, 2800.0, 2800.0])

    def loads(shares):
        pitch = shares[0] * jnp.array([-1.0, -1.0, 1.0, 1.0]) * 2800.0
        roll = shares[1] * jnp.array([1.0, -1.0, 1.0, -1.0]) * static
        return normal_loads(static, pitch, roll)

    shares = jnp.array([pitch_share, roll_share])
    result = np.asarray(loads(shares))
    assert np.all(result >= 0.0)
    assert result.sum() == pytest.approx(float(static.sum()), rel=1e-12)
    if abs(roll_share) > 1.0 + LIFT_BAND:
        assert np.count_nonzero(result == 0.0) >= 2
    assert np.all(np.isfinite(np.asarray(jax.jacobian(loads)(shares))))


def test_load_goes_smoothly_to_zero_as_a_wheel_lifts():
    static = jnp.full(4, 3000.0)
    pitch = jnp.zeros(4)

    def inner_load(transfer):
        return normal_loads(static, pitch, transfer * jnp.array([1.0, -1.0, 0.0, 0.0]))[1]

    transfers = jnp.linspace(2900.0, 3100.0, 401)
    values = np.asarray(jax.vmap(inner_load)(transfers))
    slopes = np.asarray(jax.vmap(jax.grad(inner_load))(transfers))
    assert values[0] == pytest.approx(100.0) and values[-1] == 0.0
    assert np.all(np.diff(values) <= 1e-12) and np.all(values >= 0.0)
    assert np.max(np.abs(np.diff(slopes))) < 0.05
    assert slopes[0] == pytest.approx(-1.0) and slopes[-1] == 0.0


def test_fiala_at_zero_load_is_zero_with_finite_gradients():
    for slip in (-5000.0, 0.0, 1e-3, 5000.0):
        assert float(fiala_force(slip, 0.0)) == 0.0
        for argnum in (0, 1):
            assert np.isfinite(float(jax.grad(fiala_force, argnums=argnum)(slip, 0.0)))
    tiny = 1e-200
    assert float(fiala_force(1.0, tiny)) == pytest.approx(tiny, rel=1e-12)
    assert np.isfinite(float(jax.grad(fiala_force, argnums=1)(1.0, tiny)))


@pytest.mark.parametrize("locked", [0.0, 1.0])
def test_a_wheel_without_load_carries_no_force_and_its_gradient_is_finite(locked):
    def forces(load, lateral):
        state = slip_state(12.0, lateral, 0.7, 58000.0, 44000.0, 0.1, 0.02, locked)
        return jnp.stack(forces_at_load(state, load))

    assert np.array_equal(np.asarray(forces(0.0, 3.0)), np.zeros(2))
    for argnum in (0, 1):
        assert np.all(np.isfinite(np.asarray(jax.jacobian(forces, argnums=argnum)(0.0, 3.0))))
    assert float(jnp.hypot(*forces(1e-3, 3.0))) <= 0.7 * 1e-3 * (1 + 1e-9) + 0.1 * 1e-3
