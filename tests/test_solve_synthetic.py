"""The inverse reconstruction on the synthetic cases: round trips, crash3, misfit, coverage.

Cases: ``cases/synthetic_offset_rear_end.toml`` and ``cases/synthetic_oblique_front_to_side.toml``
(written by ``benchmarks/make_synthetic_cases.py`` from invrecon's own forward model at the truth of
their ``[solve.truth]``). Both have the intersection case's unknowns and integration settings, so all
problems here share one static ``Structure``: the single-start solve compiles once for the module (about
40 s on 2 cores) and the coverage study's batch of replications once more.
"""

import json
import math
import time
import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from invrecon.case import parse_case
from invrecon.cli import app
from invrecon.inverse import build_problem, crash3_estimate, solve_problem
from invrecon.inverse.problem import approach_energy, impact_at
from invrecon.inverse.result import Z95, laplace_covariance
from invrecon.inverse.solvers import least_squares_batch
from invrecon.models.impact import crash_linear_momentum
from invrecon.units import FOOT

from .conftest import CASES, predict_jit

REAR_END = CASES / "synthetic_offset_rear_end.toml"
OBLIQUE = CASES / "synthetic_oblique_front_to_side.toml"
SYNTHETIC = {"rear_end": REAR_END, "oblique": OBLIQUE}

REPLICATIONS = 100
"""Noisy evidence sets of the coverage study (binomial sd of a 95 % coverage: about 2 %)."""

COVERAGE_ITERATIONS = 8
"""Levenberg-Marquardt iterations at most per replication. A vmapped batch runs until its slowest
lane stops and on 2 CPU cores a lane's evaluation costs as much as a single solve's (about 0.13 s),
so the cap sets the study's cost; from the truth the lanes need 3.9 iterations on average to meet
the EDM criterion (measured: 98 of 100 within the cap)."""

MAX_NOT_CONVERGED = 0.05
"""The fraction of replications that may end at the iteration cap without converging; their
intervals are not counted."""


def _data(path):
    return tomllib.loads(path.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def problems():
    return {key: build_problem(parse_case(_data(path), path.name)) for key, path in SYNTHETIC.items()}


@pytest.fixture(scope="module")
def solved(problems):
    return {key: solve_problem(problem, "optax") for key, problem in problems.items()}


def _speed_slots(problem):
    return [i for i, u in enumerate(problem.unknowns) if u.kind == "speed"]


# --------------------------------------------------------------------------------------------------
# (a) noise-free round trips


@pytest.mark.parametrize("key", list(SYNTHETIC))
def test_the_files_hold_the_forward_chain_at_their_truth(problems, key):
    # What benchmarks/make_synthetic_cases.py --check verifies: the written rests are the forward
    # chain at the truth to their rounding (0.01 ft, 0.01 deg), the crush energies (no correction)
    # add up to the approach work. A change of the forward model that moves a rest shows here.
    problem = problems[key]
    prediction = predict_jit(problem.structure, problem.known, problem.truth())
    difference = np.asarray(prediction.rest) - np.asarray(problem.evidence.rest)
    assert np.max(np.abs(difference[:, :2])) < 0.006 * FOOT
    assert np.max(np.abs(difference[:, 2])) < math.radians(0.006)
    energy = np.sum(np.asarray(problem.evidence.crush_energy / problem.evidence.crush_correction))
    approach = float(approach_energy(prediction.impact, prediction.restitution))
    assert energy == pytest.approx(approach, rel=3e-3)


@pytest.mark.parametrize("key", list(SYNTHETIC))
def test_noise_free_round_trip_recovers_the_true_speeds(solved, problems, key):
    result, problem = solved[key], problems[key]
    truth = np.asarray(problem.truth())
    assert result.converged and result.fit_ok, result.message
    # The evidence is the forward model at the truth (rounded to 0.01 ft, 0.01 deg, 0.01 in): the
    # optimum fits it to far below one standard deviation per residual.
    assert result.objective < 0.05
    for i in _speed_slots(problem):
        vid = problem.vehicle_ids[problem.unknowns[i].vehicle]
        speed = result.vehicles[vid].impact_speed
        assert speed.value == pytest.approx(truth[i], rel=0.01), vid
        assert speed.lo < truth[i] < speed.hi, vid
    assert not any("not identifiable" in w for w in result.warnings)


# --------------------------------------------------------------------------------------------------
# (b) the crash3 closed form


def test_crash3_rear_end_within_15_percent(problems):
    # Parallel approach directions: the linear momentum split is singular, so the damage-only
    # delta-V branch is used (all four wheels locked: SPIN2's separation speeds are within 0.5 %).
    problem = problems["rear_end"]
    estimate = crash3_estimate(problem)
    assert estimate.method == "SPIN2 + trajectory option + damage delta-V"
    assert estimate.condition_number > 10.0
    truth = np.asarray(problem.truth())[:2]
    np.testing.assert_allclose(estimate.impact_speed, truth, rtol=0.15)


def test_crash3_oblique_within_15_percent_through_the_trajectory_option(problems):
    """SPIN2 alone misses the oblique case; CRASH3's trajectory option brings it within 15 %.

    Both cars rotate little (231 and 207 deg) and then roll out on mostly free wheels (SPIN2
    deceleration fraction 0.29 and 0.31), where SPIN2 over-estimates the separation speeds by 14 to
    18 % and the impact speeds by 13 to 19 %. The trajectory option's separation velocities are the
    forward model's, so the momentum split (condition number 1.7) recovers the true speeds.
    """
    problem = problems["oblique"]
    truth = np.asarray(problem.truth())
    estimate = crash3_estimate(problem)
    assert estimate.method == "SPIN2 + trajectory option + linear momentum"
    np.testing.assert_allclose(estimate.impact_speed, truth[:2], rtol=0.01)  # measured: 0.11 %, 0.01 %
    _, impact = impact_at(problem.structure, problem.known, jnp.asarray(truth))
    true_separation = np.asarray(impact.post_velocity)
    np.testing.assert_allclose(estimate.separation_velocity, true_separation, rtol=0.02)
    spin2_error = np.linalg.norm(estimate.spin2_velocity, axis=1) / np.linalg.norm(true_separation, axis=1)
    assert np.all(spin2_error > 1.10)  # SPIN2 alone is the part that misses
    spin2_speeds = crash_linear_momentum(
        *np.asarray(problem.known.mass), *np.asarray(problem.known.direction), *estimate.spin2_velocity
    ).impact_speed
    assert np.max(np.asarray(spin2_speeds) / truth[:2] - 1.0) > 0.15


# --------------------------------------------------------------------------------------------------
# (d) physically impossible evidence


def test_impossible_evidence_is_reported_as_not_fitting(tmp_path):
    # The Accord's rest 5000 ft (1.5 km) east of the impact: beyond reach within simulation.max_time
    # (12 s) even at the 150 mph bound with no friction at all (805 m).
    text = OBLIQUE.read_text(encoding="utf-8")
    x = _data(OBLIQUE)["vehicles"][0]["rest"]["x"]
    assert text.count(f'x = "{x}"') == 1
    path = tmp_path / "impossible.toml"
    path.write_text(text.replace(f'x = "{x}"', 'x = "5000 ft"'), encoding="utf-8")
    result = CliRunner().invoke(app, ["solve", str(path), "--json"])
    assert result.exit_code == 1, result.output
    payload = json.loads(result.stdout)
    assert payload["fit_ok"] is False
    assert "rest.accord.x" in payload["large_residuals"]
    assert abs(payload["large_residuals"]["rest.accord.x"]) > 4.0
    assert "the evidence does not fit" in result.stderr and "rest.accord.x" in result.stderr


# --------------------------------------------------------------------------------------------------
# (c) coverage of the Laplace intervals


def _noisy_evidence(problem, truth, rng, count):
    """``count`` evidence sets drawn around the noise-free evidence from the model's error model."""
    e = problem.evidence
    rest = np.asarray(e.rest)[None] + np.asarray(e.rest_sd)[None] * rng.standard_normal((count, 2, 3))
    # One relative error on the profiles' total energy, sd crush_energy_sd (the residual's sd is
    # crush_energy_sd times the noise-free total, kept fixed).
    factor = 1.0 + problem.case.solve.crush_energy_sd * rng.standard_normal((count, 1))
    crush = np.asarray(e.crush_energy)[None] * factor
    # Priors are pseudo-observations: their centres drawn from N(truth, prior sd).
    weight = np.asarray(e.prior_weight)
    centre = np.asarray(truth)[None] + weight * np.asarray(e.prior_spread) * rng.standard_normal(
        (count, truth.shape[0])
    )
    batch = jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (count, *jnp.shape(a))), e)
    return type(e)(
        **{
            **batch.__dict__,
            "rest": jnp.asarray(rest),
            "crush_energy": jnp.asarray(crush),
            "prior_centre": jnp.asarray(centre),
        }
    )


def test_laplace_intervals_cover_the_true_speeds(problems):
    """95 % Laplace intervals contain the true speeds 90 to 98 % of the time (oblique case).

    Design. ``REPLICATIONS`` evidence sets are drawn around the noise-free evidence with the model's
    own error model: rest x, y and heading of both vehicles with their stated sds (0.15 m, 0.15 m,
    2 deg); the crush energy with one relative error of sd ``crush_energy_sd`` (15 %) on the
    profiles' total. The non-speed unknowns (restitution, impulse ratio fraction, friction) have
    normal priors and their truths sit at the prior centres; for the Bayesian interval to have its
    nominal frequentist coverage the prior must be drawn consistently with the model too, so each
    replication's prior centres are drawn from N(truth, prior sd) (the priors act as pseudo-
    measurements; equivalent, in the linear limit, to drawing the truth from the prior). Without that
    the priors would pull every replication towards the truth and the speeds' intervals would
    over-cover. The speeds have flat priors. All replications are solved in one vmapped
    ``least_squares_batch`` call from the truth; each interval is the optimum +- 1.96 sd of the
    Laplace covariance (``laplace_covariance``: (J^T J)^-1 at that replication's optimum). Coverage
    is counted over both speeds of the replications that converged (at most ``MAX_NOT_CONVERGED``
    of them may not: an interval around a point where the search stopped short is no answer); the
    band 90 to 98 % allows for the binomial spread (about 1.5 % on 200 correlated intervals) and for
    the nonlinearity. The crash3 start is not used: on this case it is 13 to 19 % off (see the
    crash3 test above).
    """
    problem = problems["oblique"]
    truth = problem.truth()
    rng = np.random.default_rng(20240505)
    evidence = _noisy_evidence(problem, truth, rng, REPLICATIONS)
    starts = jnp.broadcast_to(truth, (REPLICATIONS, truth.shape[0]))
    began = time.perf_counter()
    batch = least_squares_batch(
        problem.structure,
        problem.known,
        evidence,
        starts,
        problem.lower,
        problem.upper,
        problem.scale,
        max_iterations=COVERAGE_ITERATIONS,
        adam_steps=0,
    )
    jax.block_until_ready(batch.theta)
    seconds = time.perf_counter() - began
    converged = np.asarray(batch.converged)
    not_converged = 1.0 - float(converged.mean())
    assert np.all(np.isfinite(np.asarray(batch.objective)))
    theta = np.asarray(batch.theta)
    jacobian = np.asarray(batch.jacobian)
    slots = _speed_slots(problem)
    truth = np.asarray(truth)
    inside = []
    for k in np.flatnonzero(converged):
        cov, _ = laplace_covariance(problem, jacobian[k])
        sd = np.sqrt(np.diag(cov))
        inside += [abs(theta[k, i] - truth[i]) <= Z95 * sd[i] for i in slots]
    coverage = float(np.mean(inside))
    print(
        f"\ncoverage {coverage:.3f} ({sum(inside)} of {len(inside)} intervals: {len(slots)} speeds of the "
        f"{int(converged.sum())} of {REPLICATIONS} replications that converged); not converged "
        f"{not_converged:.2f}; batch {seconds:.1f} s (with compilation); mean iterations "
        f"{np.asarray(batch.iterations).mean():.1f}"
    )
    assert not_converged <= MAX_NOT_CONVERGED
    assert 0.90 <= coverage <= 0.98


# --------------------------------------------------------------------------------------------------
# (e) insufficient evidence


def test_under_determined_problem_warns_that_it_is_not_identifiable(solved):
    # The oblique case with the Ford's rest and both crush profiles removed, restitution and the
    # impulse ratio given flat priors: three rest residuals (the Accord) and the friction prior for
    # five unknowns, so the Gauss-Newton Hessian is singular. (The full case has no such warning:
    # the round-trip test above.)
    data = _data(OBLIQUE)
    del data["vehicles"][1]["rest"]
    for vehicle in data["vehicles"]:
        del vehicle["crush"]
    data["solve"]["priors"] = {"restitution": {}, "impulse_ratio_fraction": {}}
    problem = build_problem(parse_case(data, "under-determined"))
    assert float(problem.evidence.crush_weight) == 0.0
    result = solve_problem(problem, "optax")
    warnings = [w for w in result.warnings if w.startswith("not identifiable")]
    assert warnings, result.warnings
    assert any(name in warnings[0] for name in problem.names)
    full = solved["oblique"]
    assert not any(w.startswith("not identifiable") for w in full.warnings)
    assert math.isfinite(result.objective)
