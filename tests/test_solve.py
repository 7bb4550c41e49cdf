"""The inverse reconstruction on the intersection case: round trip, intervals, crash3, CLI.

The optax solve compiles once (about 40 s on 2 cores) and is shared by the tests through a module
fixture; the other tests use the cheap parts (residuals, the closed form, the schema).
"""

import itertools
import json
import math
import os
import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from invrecon.autodiff import forward_jacobian
from invrecon.case import CaseError, SeparationSpec, load_case, parse_case
from invrecon.cli import app
from invrecon.config import THREADS_VARIABLE, solve_threads
from invrecon.data.priors import friction_prior, yaw_inertia_prior
from invrecon.inverse import build_problem, crash3, crash3_estimate, solve_problem
from invrecon.inverse.crash3 import turn_variants
from invrecon.inverse.export_cache import exported_call
from invrecon.inverse.problem import approach_energy, residual_count, residuals
from invrecon.inverse.result import _screened_starts, laplace_covariance
from invrecon.inverse.solvers import (
    _distance_to_minimum,
    difference_jacobian,
    least_squares_jit,
    objective_batch,
    start_objectives,
)
from invrecon.units import FOOT, POUND_FORCE, to_si
from invrecon.workflows.spin_out import simulate_vehicle

from .conftest import CASES, predict_jit, residuals_jit

INTERSECTION = CASES / "intersection_honda_crownvic.toml"
TRUE_SPEED = to_si("73.363 ft/s", "speed")


@pytest.fixture(scope="module")
def case():
    return load_case(INTERSECTION)


@pytest.fixture(scope="module")
def problem(case):
    return build_problem(case)


@pytest.fixture(scope="module")
def solved(problem):
    return solve_problem(problem, "optax")


def _data(case):
    return tomllib.loads(INTERSECTION.read_text(encoding="utf-8"))


def test_rest_evidence_is_invrecons_forward_simulation(problem):
    # The file's rest positions are the forward chain at the truth, rounded to 0.01 ft and 0.01 deg.
    prediction = predict_jit(problem.structure, problem.known, problem.truth())
    assert bool(np.all(np.asarray(prediction.stopped)))
    measured = np.asarray(problem.evidence.rest)
    difference = np.asarray(prediction.rest) - measured
    assert np.max(np.abs(difference[:, :2])) < 0.006 * FOOT
    assert np.max(np.abs(difference[:, 2])) < math.radians(0.006)


def test_crush_profiles_carry_the_worksheets_normal_work_to_maximum_crush(problem):
    prediction = predict_jit(problem.structure, problem.known, problem.truth())
    normal = float(prediction.impact.energy_loss_normal)
    # SEED_VALUES section 2: normal (crush) loss 59,382.3 ft*lb; the profiles (to 0.01 in) carry that
    # over 1 - e^2 (docs/inverse.md, the crush energy evidence).
    assert normal / (FOOT * POUND_FORCE) == pytest.approx(59382.3, rel=2e-4)
    work = float(approach_energy(prediction.impact, prediction.restitution))
    assert work == pytest.approx(normal / (1 - 0.1**2), rel=1e-12)
    assert float(jnp.sum(problem.evidence.crush_energy)) == pytest.approx(work, rel=2e-3)


def test_heading_residual_is_modulo_360_and_smooth(problem):
    theta = problem.truth()
    base = residuals_jit(problem.structure, problem.known, problem.evidence, theta)
    turned = jax.tree_util.tree_map(lambda a: a, problem.evidence)
    turned = type(turned)(**{**turned.__dict__, "rest": turned.rest.at[:, 2].add(2.0 * math.pi)})
    shifted = residuals_jit(problem.structure, problem.known, turned, theta)
    # A whole turn flips the sign of 2 sin(d/2) but not its square: the objective is unchanged.
    assert float(jnp.sum(shifted**2)) == pytest.approx(float(jnp.sum(base**2)), rel=1e-9, abs=1e-12)
    offset = type(turned)(
        **{**turned.__dict__, "rest": problem.evidence.rest.at[0, 2].add(math.radians(2.0))}
    )
    r = residuals_jit(problem.structure, problem.known, offset, theta)
    sd = float(problem.evidence.rest_sd[0, 2])
    # Near zero the residual is the heading difference over its sd (here 2 deg at sd 2 deg).
    assert float(r[2] - base[2]) == pytest.approx(-math.radians(2.0) / sd, rel=1e-2)


def test_noise_free_round_trip_recovers_the_true_speeds(solved):
    assert solved.converged and solved.fit_ok
    for vid in ("accord", "crown_victoria"):
        speed = solved.vehicles[vid].impact_speed
        assert speed.value == pytest.approx(TRUE_SPEED, rel=0.01)
        assert speed.lo < TRUE_SPEED < speed.hi


@pytest.fixture(scope="module")
def differences(problem):
    """The search's evaluation at the scaled unknowns z: r, d r / d z, the rests and whether each stopped."""
    fixed, scale, hi = (problem.known, problem.evidence), problem.scale, problem.upper / problem.scale
    return jax.jit(lambda z: difference_jacobian(problem.structure, *fixed, z, scale, hi))


def test_the_searchs_difference_jacobian_is_forward_modes(solved, problem, differences):
    # The search differences runs that take the steps of the run at the point (forward mode holds
    # them too), and the intervals take the search's Jacobian at its optimum: it must be forward
    # mode's. Off the optimum as well: 3 % faster on both cars.
    fixed = (problem.known, problem.evidence)
    scale = problem.scale
    exact_jacobian = jax.jit(lambda t: forward_jacobian(lambda u: residuals(problem.structure, *fixed, u), t))
    for theta in (solved.theta, solved.theta * np.where(np.arange(len(solved.theta)) < 2, 1.03, 1.0)):
        theta = jnp.asarray(theta)
        r_exact, exact = exact_jacobian(theta)
        r, J, rest, stopped = differences(theta / scale)
        # The batch's first run is the point's own: its residuals and rests are the forward chain's.
        np.testing.assert_allclose(r, r_exact, atol=1e-10)
        prediction = predict_jit(problem.structure, problem.known, theta)
        np.testing.assert_allclose(rest, prediction.rest, atol=1e-10)
        assert np.array_equal(stopped, prediction.stopped)
        # The search sizes its state by the count, without tracing the chain.
        assert r.shape == (residual_count(len(theta)),) == (len(problem.residual_names()),)
        J = np.asarray(J) / np.asarray(scale)[None, :]
        largest = np.max(np.abs(exact), axis=0)
        assert np.all(largest > 0)
        assert np.max(np.abs(J - exact) / largest) < 1e-5


def test_the_search_ends_with_the_residuals_jacobian_and_rests_at_its_optimum(solved, problem, differences):
    # The intervals and the table's rests come from the search's last point (no program of their
    # own): they must be those of that very point.
    start = np.asarray(solved.theta)
    fixed = (problem.known, problem.evidence)
    run = exported_call(
        least_squares_jit,
        (problem.structure,),
        *fixed,
        start * np.where(np.arange(len(start)) < 2, 1.02, 1.0),
        problem.lower,
        problem.upper,
        problem.scale,
        np.asarray(problem.case.solve.max_iterations),
    )
    assert bool(run.converged)
    scale = problem.scale
    r, J, rest, stopped = differences(np.asarray(run.theta) / scale)
    J = np.asarray(J) / np.asarray(scale)[None, :]
    np.testing.assert_allclose(run.residuals, r, atol=1e-9)
    np.testing.assert_allclose(run.jacobian, J, rtol=1e-5, atol=1e-5 * np.max(np.abs(J)))
    np.testing.assert_allclose(run.rest, rest, atol=1e-9)
    assert np.array_equal(run.stopped, stopped)
    rests = np.asarray(predict_jit(problem.structure, problem.known, jnp.asarray(solved.theta)).rest)
    for i, vid in enumerate(("accord", "crown_victoria")):
        assert solved.vehicles[vid].rest_predicted == pytest.approx(tuple(rests[i]), abs=1e-9)


def test_the_searchs_first_pass_gives_the_objective_at_each_start(solved, problem):
    # The turn-count seeds are screened by the search stopped after its first pass (no program of
    # their own): each row's objective must be the objective at that very point.
    theta = np.asarray(solved.theta)
    off = theta.copy()
    off[:2] *= [1.03, 0.97]  # the impact speeds
    points = np.stack([theta, off])
    expected = objective_batch(problem.structure, problem.known, problem.evidence, jnp.asarray(points))
    np.testing.assert_allclose(start_objectives(problem, points), expected, rtol=1e-9)
    assert expected[1] > expected[0]


def test_delta_v_and_pdof_reproduce_the_worksheet(solved):
    # SEED_VALUES section 2: delta-V 23.1 and 18.2 ft/s, PDOF -51.7 and 38.3 deg, clocks 10 and 1.
    accord, ford = solved.vehicles["accord"], solved.vehicles["crown_victoria"]
    assert accord.delta_v.value / FOOT == pytest.approx(23.1, rel=0.02)
    assert ford.delta_v.value / FOOT == pytest.approx(18.2, rel=0.02)
    assert math.degrees(accord.pdof.value) == pytest.approx(-51.7, abs=1.0)
    assert math.degrees(ford.pdof.value) == pytest.approx(38.3, abs=1.0)
    assert (accord.clock, ford.clock) == (10, 1)
    assert accord.ees is not None and accord.ees.value > 0


def test_intervals_are_ordered_and_narrower_than_the_priors(solved, problem):
    for name, estimate in solved.unknowns.items():
        assert estimate.lo < estimate.value < estimate.hi, name
    friction = solved.unknowns["friction"]
    prior = next(u for u in problem.unknowns if u.name == "friction")
    assert (friction.hi - friction.lo) / (2 * 1.96) < prior.spread


def test_crash3_first_estimate_within_1_percent(problem):
    estimate = crash3_estimate(problem)
    assert estimate.method == "SPIN2 + trajectory option + linear momentum"
    assert estimate.trajectory_converged.all()
    # Measured: 0.03 % and 0.07 %; the remaining bar is the case's rounding and the priors.
    np.testing.assert_allclose(estimate.impact_speed, TRUE_SPEED, rtol=0.01)
    assert estimate.damage_delta_v is not None and np.all(estimate.damage_delta_v > 0)


def test_trajectory_option_separation_reaches_the_measured_rest(problem):
    """An independent check of the option's answer: simulate_vehicle from its separation velocities."""
    estimate = crash3_estimate(problem)
    for i, vid in enumerate(problem.vehicle_ids):
        spec = problem.case.vehicle(vid)
        c, s = math.cos(problem.known.heading[i]), math.sin(problem.known.heading[i])
        vx, vy = estimate.separation_velocity[i]
        separation = SeparationSpec(
            x=float(problem.known.position[i, 0]),
            y=float(problem.known.position[i, 1]),
            heading=float(problem.known.heading[i]),
            forward_velocity=float(vx * c + vy * s),
            lateral_velocity=float(-vx * s + vy * c),
            yaw_rate=float(estimate.separation_yaw_rate[i]),
        )
        run = simulate_vehicle(problem.case, spec.model_copy(update={"separation": separation}))
        assert abs(run.rest_x - spec.rest.x) < 0.1 * spec.rest.x_sd + 1e-6, vid
        assert abs(run.rest_y - spec.rest.y) < 0.1 * spec.rest.y_sd + 1e-6, vid
        assert abs(run.rest_heading - spec.rest.heading) < 0.1 * spec.rest.heading_sd + 1e-6, vid
    # SPIN2 alone is further off; the option moved the velocities.
    assert not np.allclose(estimate.spin2_velocity, estimate.separation_velocity, rtol=1e-3)


def test_an_option_that_does_not_converge_keeps_the_closest_rest_it_reached(problem, monkeypatch):
    # One Broyden step is too few for the intersection case: neither vehicle converges. Each keeps
    # the velocity of its closest rest (the step, where it came closer than SPIN2's start), and the
    # misfit there is the one recorded.
    monkeypatch.setattr(crash3, "TRAJECTORY_ITERATIONS", 1)
    lanes = jax.jit(crash3._option_lanes, static_argnums=0)(
        problem.structure, problem.known, problem.evidence, jnp.asarray(problem.start), problem.spin2
    )
    # Compiled here, after the patch (traced with the patched count).
    option = jax.jit(crash3._adjusted, static_argnums=1)(lanes, problem.structure.settings)
    assert not np.any(np.asarray(option.converged))

    # The misfit at the kept velocity, simulated again outside the loop.
    misfit = jax.jit(crash3._rest_misfit, static_argnums=2)
    settings = problem.structure.settings
    kept = np.asarray(misfit(lanes, option.velocity, settings))
    start = np.asarray(misfit(lanes, option.spin2, settings))
    np.testing.assert_allclose(kept, option.misfit, rtol=1e-9, atol=1e-9)
    largest, largest_start = np.max(np.abs(kept), axis=1), np.max(np.abs(start), axis=1)
    assert np.all(largest <= largest_start) and np.any(largest < 0.5 * largest_start)
    estimate = crash3._from_option(problem, option)
    np.testing.assert_allclose(estimate.separation_velocity, np.asarray(option.velocity)[:, :2])
    assert "the trajectory option did not converge for accord (" in estimate.method


def test_turn_variants_are_the_neighbouring_turn_counts(problem):
    estimate = crash3_estimate(problem)
    variants = dict(turn_variants(problem, estimate))
    assert (0, 0) not in variants and set(variants) <= set(itertools.product((-1, 0, 1), repeat=2))
    assert len(variants) >= 4
    for turns, speeds in variants.items():
        assert np.all(np.isfinite(speeds)) and not np.allclose(speeds, estimate.impact_speed), turns


def test_payload_has_the_documented_keys(solved):
    from invrecon.cli.solve import result_payload

    payload = json.loads(json.dumps(result_payload(solved), allow_nan=False))
    assert payload["converged"] is True and payload["method"] == "optax"
    accord = payload["vehicles"]["accord"]
    for key in ("impact_speed_mps", "delta_v_mps", "pdof_deg", "ees_mps"):
        assert set(accord[key]) == {"value", "lo", "hi"}
    assert accord["clock"] == 10
    speed = accord["impact_speed_mps"]
    assert speed["lo"] < speed["value"] < speed["hi"]
    # No unknown moves the EES here (the crush stiffness is known), so it has no interval, not a zero one.
    assert accord["ees_mps"]["lo"] is None and accord["ees_mps"]["value"] > 0
    assert set(payload["unknowns"]) == set(solved.unknowns)
    assert payload["vehicles"]["accord"]["rest_fit"]["miss_m"] < 0.05
    # A case with spin-outs evaluates the residuals and their Jacobian together at every trial.
    assert payload["evaluations"] >= payload["iterations"] >= 2 and payload["residual_evaluations"] == 0


def test_the_secondary_start_is_seeded_by_another_turn_count(solved, problem):
    # The default solve.starts = 2: the fitted main start and one seed about the crash3 start, the
    # best-fitting neighbouring turn count (its objective within SEED_OBJECTIVE_RATIO of the crash3 start's).
    assert "best of 2 starts" in solved.message
    estimate = crash3_estimate(problem)
    start = np.array(problem.start, dtype=float)
    start[:2] = estimate.impact_speed
    seeds = _screened_starts(problem, estimate, start, [0, 1], 3)
    variants = [speeds for _, speeds in turn_variants(problem, estimate)]
    assert 1 <= len(seeds) <= 3
    for seed in seeds:
        assert any(np.allclose(seed[:2], speeds) for speeds in variants)
        np.testing.assert_array_equal(seed[2:], start[2:])


def test_a_solve_on_one_thread_is_the_solve_on_several(solved, problem, monkeypatch):
    # A batch worker solves on its own thread only (INVRECON_THREADS=1): its starts one after the
    # other, not in threads of their own; the same programs, so the same numbers to the last digit.
    monkeypatch.setenv(THREADS_VARIABLE, "1")
    assert solve_threads() == 1
    alone = solve_problem(problem, "optax")
    np.testing.assert_array_equal(alone.theta, solved.theta)
    assert (alone.objective, alone.iterations, alone.evaluations, alone.residual_evaluations) == (
        solved.objective,
        solved.iterations,
        solved.evaluations,
        solved.residual_evaluations,
    )
    assert alone.message == solved.message


@pytest.mark.parametrize(("value", "threads"), [("1", 1), ("3", 3), ("0", None), ("two", None), ("", None)])
def test_solve_threads_reads_a_positive_count_else_the_cores(value, threads, monkeypatch):
    monkeypatch.setenv(THREADS_VARIABLE, value)
    assert solve_threads() == (threads or os.cpu_count() or 1)


def test_distance_to_minimum_is_the_gauss_newton_decrease():
    # Linear least squares r = A z - b: the EDM is exactly cost(z) - cost(z*).
    rng = np.random.default_rng(0)
    A, b, z = rng.normal(size=(7, 3)), rng.normal(size=7), rng.normal(size=3)
    optimum = np.linalg.lstsq(A, b, rcond=None)[0]

    def cost(x):
        return 0.5 * np.sum((A @ x - b) ** 2)

    edm = _distance_to_minimum(jnp.asarray(A.T @ (A @ z - b)), jnp.asarray(A))
    assert float(edm) == pytest.approx(cost(z) - cost(optimum), rel=1e-9)
    # A singular J^T J (two equal columns) gives a finite EDM, not NaN.
    singular = np.concatenate([A[:, :2], A[:, :1]], axis=1)
    assert np.isfinite(float(_distance_to_minimum(jnp.asarray(singular.T @ b), jnp.asarray(singular))))


def test_identifiability_warning_names_the_undetermined_unknown(problem):
    jacobian = np.eye(len(problem.unknowns)) / np.asarray(problem.scale)
    jacobian[:, problem.index("speed.crown_victoria")] = 0.0
    _, warnings = laplace_covariance(problem, jacobian)
    assert any("not identifiable" in w and "speed.crown_victoria" in w for w in warnings)
    assert not any("speed.accord" in w and "not identifiable" in w for w in warnings)


def test_no_rest_and_no_crush_is_an_error(case):
    data = _data(case)
    for vehicle in data["vehicles"]:
        del vehicle["rest"], vehicle["crush"]
    with pytest.raises(ValueError, match="no evidence that determines the impact speeds"):
        build_problem(parse_case(data))


def test_positions_that_part_the_impact_centres_are_an_error_and_a_missing_one_is_placed(case):
    data = _data(case)
    ford = data["solve"]["vehicles"][1]
    assert ford["x"] == "-10.250 ft"
    ford["x"] = "10.250 ft"  # a sign lost in typing
    with pytest.raises(ValueError) as error:
        build_problem(parse_case(data))
    message = str(error.value)
    assert message.startswith("solve.vehicles[1] (crown_victoria) at (3.124, 1.932) m")
    assert "6.248 m from accord's" in message and "within 0.1 m" in message
    assert "crown_victoria's CG is at (-3.124, 1.932) m" in message
    # The position the message gives is the file's own (-10.250 ft, 6.337 ft), which builds.
    ford["x"], ford["y"] = "-3.124 m", "1.932 m"
    build_problem(parse_case(data))
    # Left out, the impact geometry places the Ford there; x without y is refused.
    del ford["x"], ford["y"]
    placed = np.asarray(build_problem(parse_case(data)).known.position)
    np.testing.assert_allclose(placed, [(0.0, 0.0), (-10.250 * FOOT, 6.337 * FOOT)], atol=1e-9)
    ford["x"] = "-10.250 ft"
    with pytest.raises(CaseError, match=r"solve\.vehicles\[1\]: y: missing; give x and y together"):
        parse_case(data, "case.toml")


def test_bad_unknown_name_names_the_field(case):
    data = _data(case)
    data["solve"]["unknowns"] = ["speed.accord", "sped.crown_victoria"]
    with pytest.raises(CaseError, match=r"solve\.unknowns.*'sped.crown_victoria' is not an unknown"):
        parse_case(data, "case.toml")
    data["solve"]["unknowns"] = ["speed.accord", "speed.bus"]
    with pytest.raises(ValueError, match=r"solve\.unknowns\[1\] = 'speed.bus'.*not an impacting vehicle"):
        build_problem(parse_case(data))


def test_priors_from_the_data_files():
    assert friction_prior("asphalt_dry").mean == pytest.approx(0.70)
    with pytest.raises(ValueError, match="surface 'moon' is unknown"):
        friction_prior("moon")
    prior, source = yaw_inertia_prior(1800 * POUND_FORCE)
    # seed 000 section 4.c: k = 3 ft at 1800 lb.
    k = math.sqrt(prior.median / (1800 * POUND_FORCE / 9.80665))
    assert k / FOOT == pytest.approx(3.0, rel=1e-9) and "seed 000" in source


def test_cli_crash3_json_and_plot(tmp_path):
    picture = tmp_path / "solve.png"
    result = CliRunner().invoke(
        app, ["solve", str(INTERSECTION), "--method", "crash3", "--json", "--plot", str(picture)]
    )
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert payload["method"] == "crash3"
    speed = payload["vehicles"]["crown_victoria"]["impact_speed_mps"]["value"]
    assert speed == pytest.approx(TRUE_SPEED, rel=0.15)
    assert picture.stat().st_size > 10_000


def test_cli_rejects_a_bad_method_and_a_case_without_solve():
    runner = CliRunner()
    result = runner.invoke(app, ["solve", str(INTERSECTION), "--method", "newton"])
    assert result.exit_code == 2 and "--method = 'newton'" in result.stderr
    result = runner.invoke(app, ["solve", str(CASES / "sae_2020_0639_pim_honda_crownvic.toml")])
    assert result.exit_code == 2 and "solve: the case has no [solve] section" in result.stderr
