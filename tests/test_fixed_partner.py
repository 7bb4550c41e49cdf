"""A fixed collision partner (``[[objects]]``: a rigid barrier, a pole) in impact, crush and solve.

The planar impact takes the object as a body of zero inverse mass (``models.impact.fixed_body``), so
the vehicle's result is the one-body impact exactly: checked against closed forms (a central
frontal barrier impact, delta-V = (1 + e) v; an eccentric frictionless one, P_n = -(1 + e) v_n /
(1/m + r_t^2/I)) to rounding, and against a two-body impact with a partner 1e9 times heavier to
the 1e-9 that its finite mass leaves. The solve keeps two slots and makes the object's inert: a
vehicle into a pole, its rest from the forward model and its crush carrying exactly the approach
work at a known speed, gives that speed back.
"""

from __future__ import annotations

import copy
import json
import math
import re
import tomllib
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from invrecon.batch.synthetic import crush_scale
from invrecon.case import CaseError, parse_case
from invrecon.cli import app
from invrecon.config import enable_float64
from invrecon.inverse import build_problem, solve_problem
from invrecon.inverse.crash3 import crash3_estimate
from invrecon.inverse.problem import approach_energy, residuals_from_prediction
from invrecon.models.crush import barrier_delta_v
from invrecon.models.impact import (
    ImpactVehicle,
    check_physical_impulse,
    fixed_body,
    planar_impact,
    validate_planar_impact,
)
from invrecon.units import KILOMETRE_PER_HOUR

from .conftest import predict_jit, residuals_jit

enable_float64()

ROOT = Path(__file__).resolve().parents[1]
POLE = ROOT / "cases" / "pole_impact_example.toml"
BARRIER = ROOT / "cases" / "frontal_barrier_accord_2001.toml"
runner = CliRunner()

MASS, INERTIA = 1520.0, 3260.0
"""The Accord of the example cases [kg, kg m^2]."""

ROUNDING = 1e-12
"""The closed forms and the model differ only by float64 rounding of a few operations."""


def vehicle(speed=15.0, heading=0.0, direction=0.0, centre=(2.05, 0.0), yaw_rate=0.0) -> ImpactVehicle:
    return ImpactVehicle(
        mass=MASS,
        yaw_inertia=INERTIA,
        impact_centre=jnp.array(centre),
        heading=heading,
        velocity=speed * jnp.array([math.cos(direction), math.sin(direction)]),
        yaw_rate=yaw_rate,
    )


# --------------------------------------------------------------------------------------------------
# The model: closed forms, limits, gradients


@pytest.mark.parametrize("e", [0.0, 0.3, 1.0])
def test_central_frontal_barrier_impact_is_one_plus_e_times_the_speed(e):
    v = 15.0
    # The car heads east into a wall; the normal points from the wall (2) into the car (1): west.
    r = planar_impact(vehicle(v), fixed_body(heading=math.pi), math.pi, e, impulse_ratio=0.0)
    check_physical_impulse(r)
    assert float(r.delta_v[0]) == pytest.approx((1.0 + e) * v, rel=ROUNDING)
    assert np.asarray(r.post_velocity[0]) == pytest.approx([-e * v, 0.0], abs=ROUNDING * v)
    assert float(r.post_yaw_rate[0]) == pytest.approx(0.0, abs=ROUNDING)
    assert float(r.impulse[0]) == pytest.approx((1.0 + e) * MASS * v, rel=ROUNDING)
    assert float(r.energy_loss) == pytest.approx(0.5 * MASS * v**2 * (1.0 - e**2), rel=1e-9, abs=1e-6)
    assert np.asarray(r.kinetic_energy) == pytest.approx([0.5 * MASS * v**2, 0.5 * MASS * (e * v) ** 2])
    # The wall does not move: zero, not a tiny number.
    assert float(r.delta_v[1]) == 0.0 and np.all(np.asarray(r.post_velocity[1]) == 0.0)
    assert float(r.post_yaw_rate[1]) == 0.0
    leaves = jax.tree_util.tree_leaves(r)
    assert all(bool(jnp.all(jnp.isfinite(leaf))) for leaf in leaves)


def _one_body(car: ImpactVehicle, crush_plane_angle: float, e: float):
    """The one-body frictionless impact, written out: P_n = -(1 + e) v_n / (1/m + r_t^2/I)."""
    n = np.array([math.cos(crush_plane_angle), math.sin(crush_plane_angle)])
    t = np.array([-n[1], n[0]])
    c, s = math.cos(car.heading), math.sin(car.heading)
    r = np.array([[c, -s], [s, c]]) @ np.asarray(car.impact_centre)
    contact = np.asarray(car.velocity) + car.yaw_rate * np.array([-r[1], r[0]])
    v_n, r_t = contact @ n, r @ t
    p_n = -(1.0 + e) * v_n / (1.0 / MASS + r_t**2 / INERTIA)
    velocity = np.asarray(car.velocity) + p_n * n / MASS
    yaw_rate = car.yaw_rate + (r[0] * n[1] - r[1] * n[0]) * p_n / INERTIA
    loss = 0.5 * MASS * (np.sum(np.asarray(car.velocity) ** 2) - velocity @ velocity)
    loss += 0.5 * INERTIA * (car.yaw_rate**2 - yaw_rate**2)
    return p_n, velocity, yaw_rate, loss, v_n


@pytest.mark.parametrize("order", ["vehicle first", "object first"])
def test_eccentric_frictionless_impact_matches_the_one_body_formula(order):
    e, gamma = 0.2, math.radians(200.0)
    car = vehicle(
        14.0, heading=math.radians(30.0), direction=math.radians(25.0), centre=(1.9, 0.55), yaw_rate=0.3
    )
    p_n, velocity, yaw_rate, loss, v_n = _one_body(car, gamma, e)
    pole = fixed_body(heading=1.0)
    if order == "vehicle first":
        r, i = planar_impact(car, pole, gamma, e, impulse_ratio=0.0), 0
    else:  # the normal points from vehicle 2 into vehicle 1: turned by 180 deg
        r, i = planar_impact(pole, car, gamma + math.pi, e, impulse_ratio=0.0), 1
    assert abs(float(r.impulse[0])) == pytest.approx(p_n, rel=ROUNDING)
    assert np.asarray(r.post_velocity[i]) == pytest.approx(velocity, rel=ROUNDING, abs=ROUNDING)
    assert float(r.post_yaw_rate[i]) == pytest.approx(yaw_rate, rel=ROUNDING)
    assert float(r.energy_loss) == pytest.approx(loss, rel=1e-9)
    # Restitution at the impact centre, and the loss is the normal one (no tangential impulse).
    assert float(r.separation_velocity[0]) == pytest.approx(-e * float(r.approach_velocity[0]), rel=1e-9)
    assert abs(float(r.approach_velocity[0])) == pytest.approx(abs(v_n), rel=ROUNDING)
    assert float(r.energy_loss_normal) == pytest.approx(loss, rel=1e-9)
    assert float(r.delta_v[1 - i]) == 0.0


def test_the_fixed_body_is_the_limit_of_a_heavy_partner():
    car, gamma, e = vehicle(14.0, centre=(1.9, 0.55)), math.pi, 0.1
    fixed = planar_impact(car, fixed_body(), gamma, e, impulse_ratio_fraction=0.8)
    heavy = ImpactVehicle(
        mass=1e9 * MASS,
        yaw_inertia=1e9 * INERTIA,
        impact_centre=jnp.zeros(2),
        heading=0.0,
        velocity=jnp.zeros(2),
    )
    limit = planar_impact(car, heavy, gamma, e, impulse_ratio_fraction=0.8)
    # A partner 1e9 times heavier leaves 1e-9 of the impulse to its own motion: each quantity
    # agrees to 2e-9 of its scale (velocities: of the speed before the impact).
    for name in ("impulse", "energy_loss", "critical_impulse_ratio"):
        assert np.asarray(getattr(fixed, name)) == pytest.approx(np.asarray(getattr(limit, name)), rel=2e-9)
    assert float(fixed.delta_v[0]) == pytest.approx(float(limit.delta_v[0]), rel=2e-9)
    assert np.asarray(fixed.post_velocity) == pytest.approx(np.asarray(limit.post_velocity), abs=2e-9 * 14.0)
    rate = np.asarray(limit.post_yaw_rate)
    assert np.asarray(fixed.post_yaw_rate) == pytest.approx(rate, abs=2e-9 * float(np.max(np.abs(rate))))


def test_the_critical_impulse_ratio_against_a_fixed_body_ends_the_sliding():
    car = vehicle(14.0, heading=math.radians(20.0), direction=math.radians(20.0), centre=(1.9, 0.55))
    gamma = math.radians(170.0)
    for e in (0.0, 0.4):
        r = planar_impact(car, fixed_body(), gamma, e, impulse_ratio_fraction=1.0)
        check_physical_impulse(r)
        # mu = mu0: the impact centre leaves the pole with no tangential velocity.
        assert abs(float(r.separation_velocity[1])) < 1e-12 * abs(float(r.approach_velocity[0]))
        assert float(r.impulse_ratio) == pytest.approx(float(r.critical_impulse_ratio), rel=1e-15)
        assert float(r.energy_loss_tangential) > 0.0
        assert float(r.energy_loss) == pytest.approx(
            float(r.energy_loss_normal + r.energy_loss_tangential), rel=1e-12
        )
    too_much = planar_impact(car, fixed_body(), gamma, 0.1, impulse_ratio_fraction=2.0)
    with pytest.raises(ValueError, match=r"creates .* J of kinetic energy"):
        check_physical_impulse(too_much)


def test_gradients_through_a_fixed_body_are_finite_and_exact():
    e = 0.25

    def delta_v(speed, restitution):
        car = vehicle(speed)
        return planar_impact(car, fixed_body(), math.pi, restitution, impulse_ratio=0.0).delta_v[0]

    assert float(jax.grad(delta_v, 0)(15.0, e)) == pytest.approx(1.0 + e, rel=1e-12)
    assert float(jax.grad(delta_v, 1)(15.0, e)) == pytest.approx(15.0, rel=1e-12)

    def everything(speed):
        car = vehicle(speed, direction=0.2, centre=(1.9, 0.55))
        r = planar_impact(car, fixed_body(), math.pi, e, impulse_ratio_fraction=0.9)
        return jnp.concatenate([jnp.ravel(leaf).astype(float) for leaf in jax.tree_util.tree_leaves(r)])

    forward = jax.jit(jax.jacfwd(everything))(15.0)
    reverse = jax.jit(jax.jacrev(everything))(15.0)
    assert bool(jnp.all(jnp.isfinite(forward))) and bool(jnp.all(jnp.isfinite(reverse)))
    assert np.asarray(reverse) == pytest.approx(np.asarray(forward), rel=1e-12, abs=1e-12)
    h = 1e-5
    values = jax.jit(everything)
    central = (values(15.0 + h) - values(15.0 - h)) / (2 * h)
    assert np.asarray(forward) == pytest.approx(np.asarray(central), rel=1e-6, abs=1e-6)


def test_jit_and_vmap_equal_the_plain_call():
    speeds = jnp.array([5.0, 10.0, 20.0])

    def one(speed):
        return planar_impact(vehicle(speed), fixed_body(), math.pi, 0.1, impulse_ratio_fraction=0.9).delta_v[
            0
        ]

    plain = jnp.array([one(s) for s in speeds])
    assert np.asarray(jax.jit(jax.vmap(one))(speeds)) == pytest.approx(np.asarray(plain), rel=1e-14)


def test_a_fixed_body_that_moves_or_two_fixed_bodies_are_refused():
    moving = ImpactVehicle(
        mass=jnp.inf, yaw_inertia=jnp.inf, impact_centre=jnp.zeros(2), heading=0.0, velocity=jnp.ones(2)
    )
    with pytest.raises(
        ValueError, match=r"impact.vehicles\[1\]: a fixed body \(infinite mass\) has infinite"
    ):
        validate_planar_impact(vehicle(), moving, math.pi, 0.1)
    with pytest.raises(ValueError, match="impact: both bodies are fixed; two fixed bodies do not collide"):
        validate_planar_impact(fixed_body(), fixed_body(), math.pi, 0.1)


# --------------------------------------------------------------------------------------------------
# Case files and the commands


def pole_data() -> dict:
    return tomllib.loads(POLE.read_text(encoding="utf-8"))


WALL = """
[[objects]]
id = "wall"
kind = "rigid_barrier"
name = "rigid wall"

[impact]
crush_plane_angle = "180 deg"
restitution = 0.1
impulse_ratio = 0

[[impact.vehicles]]
id = "accord"
impact_centre = ["2.05 m", "0 m"]
heading = "0 deg"
speed = "48.1 km/h"

[[impact.vehicles]]
id = "wall"
heading = "180 deg"
"""


def wall_case(tmp_path: Path) -> Path:
    """NHTSA test 3787 as written, with the wall as a fixed object of its [impact]."""
    text = BARRIER.read_text(encoding="utf-8").replace(
        'pdof = "0 deg"', 'pdof = "0 deg"\nmoment_arm = "impact_centre"'
    )
    path = tmp_path / "wall.toml"
    path.write_text(text + WALL, encoding="utf-8")
    return path


def test_impact_into_a_rigid_wall_through_the_cli(tmp_path):
    result = runner.invoke(app, ["impact", str(wall_case(tmp_path)), "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    speed = 48.1 * KILOMETRE_PER_HOUR
    assert list(out["vehicles"]) == ["accord"]
    assert out["fixed_partner"] == {"id": "wall", "kind": "rigid_barrier", "name": "rigid wall"}
    accord = out["vehicles"]["accord"]
    assert accord["delta_v_mps"] == pytest.approx(1.1 * speed, rel=ROUNDING)
    assert accord["post_velocity_mps"] == pytest.approx([-0.1 * speed, 0.0], abs=1e-9)
    assert accord["pdof_deg"] == pytest.approx(0.0, abs=1e-9) and accord["clock"] == 12
    assert out["energy_loss_J"]["total"] == pytest.approx(0.5 * 1520 * speed**2 * (1 - 0.01), rel=1e-9)
    assert out["mu0"] == pytest.approx(0.0, abs=1e-12) and out["mu"] == 0.0
    table = runner.invoke(app, ["impact", str(wall_case(tmp_path)), "--plot", str(tmp_path / "wall.png")])
    assert table.exit_code == 0, table.output
    row = next(line for line in table.stdout.splitlines() if "wall" in line)
    assert "fixed" in row and "mph" not in row
    assert (tmp_path / "wall.png").stat().st_size > 10_000


def test_a_barrier_face_turned_from_the_crush_plane_is_refused_with_the_heading_that_fits(tmp_path):
    """The wall's heading is its face's outward normal (180 deg, toward the car moving in +x): at 0 deg
    its face would look away from the car, across the crush plane."""
    path = wall_case(tmp_path)
    text = path.read_text(encoding="utf-8")
    face = 'id = "wall"\nheading = "180 deg"'
    assert text.count(face) == 1
    for heading in ("0 deg", "170 deg"):
        path.write_text(text.replace(face, f'id = "wall"\nheading = "{heading}"'), encoding="utf-8")
        for command in ("impact", "simulate"):
            result = runner.invoke(app, [command, str(path)])
            assert result.exit_code == 2, (command, result.output)
            said = " ".join(result.stderr.split())
            degrees = heading.split()[0]
            assert f"impact.vehicles[1] (wall).heading = {degrees}.0 deg: a rigid barrier's" in said
            assert 'crush_plane_angle = 180.0 deg): write heading = "180.0 deg" (within 5 deg)' in said
    path.write_text(text.replace(face, 'id = "wall"\nheading = "-177 deg"'), encoding="utf-8")
    assert runner.invoke(app, ["impact", str(path), "--json"]).exit_code == 0


def test_crush_against_a_fixed_partner_is_the_barrier_analysis(tmp_path):
    plain = json.loads(runner.invoke(app, ["crush", str(BARRIER), "--json"]).stdout)["vehicles"]["accord"]
    result = runner.invoke(app, ["crush", str(wall_case(tmp_path)), "--json"])
    assert result.exit_code == 0, result.output
    (record,) = json.loads(result.stdout)["vehicles"].values()
    assert record["delta_v_basis"] == "fixed rigid barrier"
    assert record["moment_arm_through"] == "impact_centre" and record["moment_arm_m"] == pytest.approx(0.0)
    assert record["energy_J"] == pytest.approx(plain["energy_J"], rel=1e-12)
    gamma = record["effective_mass_factor"]
    assert record["delta_v_mps"] == pytest.approx(
        float(barrier_delta_v(record["energy_J"], 1520.0, gamma, 0.0))
    )
    pole = json.loads(runner.invoke(app, ["crush", str(POLE), "--json"]).stdout)
    assert list(pole["vehicles"]) == ["accord"]


def test_the_example_runs_through_impact_and_the_crash3_estimate():
    result = runner.invoke(app, ["impact", str(POLE), "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert list(out["vehicles"]) == ["accord"] and out["fixed_partner"]["kind"] == "pole"
    solved = runner.invoke(app, ["solve", str(POLE), "--method", "crash3", "--json"])
    assert solved.exit_code == 0, solved.output
    crash3 = json.loads(solved.stdout)
    assert list(crash3["vehicles"]) == ["accord"]
    assert crash3["crash3"]["impact_speed_mps"][0] == pytest.approx(40 * KILOMETRE_PER_HOUR, rel=0.02)
    assert crash3["crash3"]["impact_speed_mps"][1] == 0.0


def _exit_2(args: list[str], message: str) -> None:
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert result.stdout == ""
    assert message in " ".join(result.stderr.split())


def _written(tmp_path: Path, edits: list[tuple[str, str]]) -> Path:
    """The pole case with each ``old`` text (found once) replaced by ``new``."""
    text = POLE.read_text(encoding="utf-8")
    for old, new in edits:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    path = tmp_path / "pole.toml"
    path.write_text(text, encoding="utf-8")
    return path


POLE_ENTRY = 'id = "pole"                         # a fixed object: no speed; impact centre [0, 0], its axis'


@pytest.mark.parametrize(
    ("edits", "command", "message"),
    [
        (
            [(POLE_ENTRY, 'id = "pol"')],
            "impact",
            "impact.vehicles[1].id = 'pol': no vehicle or object has this id; the case has the vehicles "
            "accord and the objects ([[objects]]) pole",
        ),
        (
            [(POLE_ENTRY, 'id = "pole"\nspeed = "5 mph"')],
            "impact",
            "impact.vehicles[1].speed = 2.2352 m/s: 'pole' is a fixed object ([[objects]]): it does not "
            "move; leave speed out",
        ),
        (
            [(POLE_ENTRY, 'id = "pole"\nvelocity = ["0 m/s", "1 m/s"]')],
            "impact",
            "impact.vehicles[1].velocity = [0, 1] m/s: 'pole' is a fixed object ([[objects]]): it does not "
            "move; leave velocity out",
        ),
        (
            [(POLE_ENTRY, 'id = "pole"\nyaw_rate = "10 deg/s"')],
            "impact",
            "impact.vehicles[1].yaw_rate = 10 deg/s: 'pole' is a fixed object ([[objects]]): it does not "
            "move; leave yaw_rate out",
        ),
        (
            [('diameter = "0.3 m"', 'diameter = "0.3 m"\nmass = "1e6 kg"')],
            "impact",
            "objects[0].mass = '1e6 kg': a fixed object is immovable: the impact takes it as a body of "
            "infinite mass and yaw inertia (zero inverse mass), so it has no mass",
        ),
        (
            [('diameter = "0.3 m"', 'diameter = "0.3 m"\ncrush = { side = "front" }')],
            "crush",
            "objects[0].crush: a fixed object is rigid: it takes no crush; the vehicle's profile "
            "([vehicles.crush]) is the whole crush of the impact",
        ),
        (
            [
                (
                    'diameter = "0.3 m"',
                    'diameter = "0.3 m"\nrest = { x = "1 m", y = "0 m", heading = "0 deg" }',
                )
            ],
            "solve",
            "objects[0].rest: a fixed object does not move: it has no rest",
        ),
        (
            [('kind = "pole"', 'kind = "rigid_barrier"')],
            "impact",
            "objects[0].diameter = 0.3 m: a rigid_barrier has no diameter; only a pole has one",
        ),
        (
            [('kind = "pole"', 'kind = "bollard"')],
            "impact",
            "objects[0].kind = 'bollard': Input should be 'rigid_barrier' or 'pole'",
        ),
        (
            [('id = "pole"\nkind', 'id = "accord"\nkind')],
            "impact",
            "objects[0].id = 'accord': a vehicle or another object has this id; ids of vehicles and "
            "objects must be unique together",
        ),
        (
            [('"speed.accord", "restitution"', '"speed.accord", "speed.pole", "restitution"')],
            "solve",
            "solve.unknowns[1] = 'speed.pole': 'pole' is a fixed object ([[objects]]): it does not move and "
            "has no speed, direction, mass, inertia, crush or wheels to solve; only the vehicle's unknowns "
            "apply (speed.accord)",
        ),
        (
            [('"speed.accord", "restitution"', '"speed.accord", "stiffness.pole", "restitution"')],
            "solve",
            "solve.unknowns[1] = 'stiffness.pole': 'pole' is a fixed object ([[objects]])",
        ),
        (
            [("\n[solve.truth]\n", '\n[[solve.vehicles]]\nid = "pole"\n\n[solve.truth]\n')],
            "solve",
            "solve.vehicles[1].id = 'pole': a fixed object ([[objects]]) has no impact position to solve, "
            "speed bounds or separation evidence; list only the impacting vehicles (accord)",
        ),
        (
            [("\n[solve.truth]\n", '\n[[edr]]\nvehicle = "pole"\nspeed = "20 mph"\n\n[solve.truth]\n')],
            "solve",
            "edr[0].vehicle = 'pole': a fixed object ([[objects]]) has no event data recorder; name an "
            "impacting vehicle (accord)",
        ),
        (
            [('speed = "40 km/h"                   # the solve\'s starting point only', "")],
            "impact",
            "impact.vehicles[0]: give exactly one of velocity (global x, y) and speed (along heading)",
        ),
    ],
)
def test_bad_input_about_objects_names_the_field(tmp_path, edits, command, message):
    _exit_2([command, str(_written(tmp_path, edits)), "--json"], message)


def test_the_documented_object_messages_are_the_real_ones():
    doc = (ROOT / "docs" / "case-files.md").read_text(encoding="utf-8")
    documented = re.search(r"```\n(pole\.toml: objects.*?)```", doc, re.S).group(1).splitlines()
    messages = []
    for key, value in (("crush", {"side": "front"}), ("mass", "1e6 kg")):
        data = pole_data()
        data["objects"][0][key] = value
        with pytest.raises(CaseError) as caught:
            parse_case(data, "pole.toml")
        messages += caught.value.messages
    assert documented == messages


def test_two_objects_in_the_impact_are_refused():
    data = pole_data()
    data["objects"].append({"id": "post", "kind": "pole"})
    data["impact"]["vehicles"][0] = {"id": "post"}
    with pytest.raises(
        CaseError, match=r"impact.vehicles: both entries name fixed objects \('post', 'pole'\)"
    ):
        parse_case(data)


def test_the_solve_draws_and_reports_a_case_against_a_fixed_object(tmp_path):
    plot, report = tmp_path / "pole.png", tmp_path / "pole.html"
    result = runner.invoke(
        app, ["solve", str(POLE), "--method", "crash3", "--plot", str(plot), "--report", str(report)]
    )
    assert result.exit_code == 0, result.output
    assert plot.stat().st_size > 10_000
    assert "pole: fixed object" in report.read_text(encoding="utf-8")


# --------------------------------------------------------------------------------------------------
# The solve


_residuals_from_prediction = jax.jit(residuals_from_prediction, static_argnums=0)


def at_truth(problem):
    """The prediction and the weighted residuals at the truth (one compilation for the module: every
    problem here has the same structure)."""
    prediction = predict_jit(problem.structure, problem.known, problem.truth())
    r = _residuals_from_prediction(problem.structure, problem.evidence, problem.truth(), prediction)
    return prediction, dict(zip(problem.residual_names(), np.asarray(r), strict=True))


def exact_pole_case() -> tuple[dict, np.ndarray]:
    """The example case with its evidence exact at the truth: the rest from the forward model, the
    crush scaled so that its CRASH3 energy (no correction: the PDOF normal to the front) equals the
    approach work ``approach_energy`` at the true speed."""
    data = pole_data()
    data["vehicles"][0]["crush"]["pdof"] = "0 deg"
    problem = build_problem(parse_case(copy.deepcopy(data), "pole"))
    truth, _ = at_truth(problem)
    energy = float(approach_energy(truth.impact, float(truth.restitution)))
    crush = problem.case.vehicle("accord").crush
    shape = np.array(crush.depths) / max(crush.depths)
    scale = crush_scale(shape, crush.width, *crush.coefficients(), energy)
    data["vehicles"][0]["crush"]["depths"] = [float(d) for d in scale * shape]
    x, y, heading = (float(v) for v in truth.rest[0])
    data["vehicles"][0]["rest"] = {"x": x, "y": y, "heading": heading}
    return data, np.asarray(problem.truth())


@pytest.fixture(scope="module")
def pole():
    data, truth = exact_pole_case()
    return build_problem(parse_case(data, "pole")), truth


def test_the_objects_slot_is_inert(pole):
    problem, _ = pole
    assert problem.vehicle_ids == ("accord", "pole") and problem.moving == ((0, "accord"),)
    assert problem.structure.fixed_partner == 1 and problem.structure.trajectories
    assert np.isinf(np.asarray(problem.known.mass)[1]) and float(problem.known.speed[1]) == 0.0
    e = problem.evidence
    assert float(e.rest_weight[1]) == 0.0 and float(e.crush_energy[1]) == 0.0
    assert [u.name for u in problem.unknowns if u.vehicle == 1] == []
    prediction, r = at_truth(problem)
    assert all(math.isfinite(v) for v in r.values())
    assert abs(r["crush_energy"]) < 1e-9
    assert max(abs(r[f"rest.accord.{c}"]) for c in ("x", "y", "heading")) < 1e-9
    # The pole stands where its axis meets the Accord's impact centre (1.60 m ahead, 0.45 m right),
    # and stays there.
    assert np.asarray(problem.known.position[1]) == pytest.approx([1.60, 0.45])
    assert np.asarray(prediction.rest[1]) == pytest.approx([1.60, 0.45, 0.0])
    assert np.all(np.asarray(prediction.impact.post_velocity[1]) == 0.0)


def test_the_crash3_estimate_is_the_barrier_delta_v_split(pole):
    problem, truth = pole
    estimate = crash3_estimate(problem)
    assert "barrier delta-V" in estimate.method and estimate.condition_number is None
    assert estimate.impact_speed[0] == pytest.approx(truth[0], rel=0.03)
    assert estimate.impact_speed[1] == 0.0


def test_the_solve_recovers_the_speed_into_a_pole(pole):
    problem, truth = pole
    result = solve_problem(problem)
    assert result.converged and result.fit_ok, result.message
    assert list(result.vehicles) == ["accord"]
    accord = result.vehicles["accord"]
    assert accord.impact_speed.value == pytest.approx(truth[0], rel=1e-3)
    assert accord.impact_speed.lo < truth[0] < accord.impact_speed.hi
    prediction, _ = at_truth(problem)
    assert accord.delta_v.value == pytest.approx(float(prediction.impact.delta_v[0]), rel=1e-3)
    assert accord.ees is not None and math.isfinite(accord.ees.value)


def test_the_bundled_example_fits_its_truth_to_its_rounding():
    _, r = at_truth(build_problem(parse_case(pole_data(), "pole")))
    assert abs(r["crush_energy"]) < 0.01
    assert max(abs(r[f"rest.accord.{c}"]) for c in ("x", "y", "heading")) < 0.1


def test_the_object_may_be_either_entry_of_the_impact():
    data = pole_data()
    data["impact"]["vehicles"].reverse()
    data["impact"]["crush_plane_angle"] = "0 deg"  # n still points from entry 2 into entry 1
    first = build_problem(parse_case(data, "pole first"))
    assert first.structure.fixed_partner == 0 and first.moving == ((1, "accord"),)
    # The swapped structure's residuals alone (its own program, smaller than the solve's Jacobian).
    r = residuals_jit(first.structure, first.known, first.evidence, first.truth())
    swapped = dict(zip(first.residual_names(), np.asarray(r), strict=True))
    _, plain = at_truth(build_problem(parse_case(pole_data(), "pole")))
    assert {k: swapped[k] for k in plain} == pytest.approx(plain, abs=1e-12)
