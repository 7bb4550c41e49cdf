"""The inverse reconstruction (issue 5) on the intersection case: round trip, intervals, crash3, CLI.

The optax solve compiles once (about 40 s on 2 cores) and is shared by the tests through a module
fixture; the other tests use the cheap parts (residuals, the closed form, the schema).
"""

import json
import math
import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from invrecon.case import CaseError, load_case, parse_case
from invrecon.cli import app
from invrecon.inverse import build_problem, crash3_estimate, predict, residuals, solve_problem
from invrecon.inverse.result import laplace_covariance
from invrecon.priors import friction_prior, yaw_inertia_prior
from invrecon.units import FOOT, POUND_FORCE, to_si

from .conftest import CASES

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
    prediction = predict(problem.structure, problem.known, problem.truth())
    assert bool(np.all(np.asarray(prediction.stopped)))
    measured = np.asarray(problem.evidence.rest)
    difference = np.asarray(prediction.rest) - measured
    assert np.max(np.abs(difference[:, :2])) < 0.006 * FOOT
    assert np.max(np.abs(difference[:, 2])) < math.radians(0.006)


def test_crush_profiles_match_the_worksheets_normal_energy_loss(problem):
    prediction = predict(problem.structure, problem.known, problem.truth())
    normal = float(prediction.impact.energy_loss_normal)
    # SEED_VALUES section 2: normal (crush) loss 59,382.3 ft*lb; profiles to 0.01 in.
    assert normal / (FOOT * POUND_FORCE) == pytest.approx(59382.3, rel=2e-4)
    assert float(jnp.sum(problem.evidence.crush_energy)) == pytest.approx(normal, rel=2e-3)


def test_heading_residual_is_modulo_360_and_smooth(problem):
    theta = problem.truth()
    base = residuals(problem.structure, problem.known, problem.evidence, theta)
    turned = jax.tree_util.tree_map(lambda a: a, problem.evidence)
    turned = type(turned)(**{**turned.__dict__, "rest": turned.rest.at[:, 2].add(2.0 * math.pi)})
    shifted = residuals(problem.structure, problem.known, turned, theta)
    # A whole turn flips the sign of 2 sin(d/2) but not its square: the objective is unchanged.
    assert float(jnp.sum(shifted**2)) == pytest.approx(float(jnp.sum(base**2)), rel=1e-9, abs=1e-12)
    offset = type(turned)(
        **{**turned.__dict__, "rest": problem.evidence.rest.at[0, 2].add(math.radians(2.0))}
    )
    r = residuals(problem.structure, problem.known, offset, theta)
    sd = float(problem.evidence.rest_sd[0, 2])
    # Near zero the residual is the heading difference over its sd (here 2 deg at sd 2 deg).
    assert float(r[2] - base[2]) == pytest.approx(-math.radians(2.0) / sd, rel=1e-2)


def test_noise_free_round_trip_recovers_the_true_speeds(solved):
    assert solved.converged and solved.fit_ok
    for vid in ("accord", "crown_victoria"):
        speed = solved.vehicles[vid].impact_speed
        assert speed.value == pytest.approx(TRUE_SPEED, rel=0.01)
        assert speed.lo < TRUE_SPEED < speed.hi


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


def test_crash3_first_estimate_within_15_percent(problem):
    estimate = crash3_estimate(problem)
    assert estimate.method == "SPIN2 + linear momentum"
    np.testing.assert_allclose(estimate.impact_speed, TRUE_SPEED, rtol=0.15)
    assert estimate.damage_delta_v is not None and np.all(estimate.damage_delta_v > 0)


def test_payload_has_the_documented_keys(solved):
    from invrecon.cli_solve import result_payload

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
