"""The solve on evidence that the model cannot fit exactly: convergence, coverage, the misfit summary.

The intersection case's rest positions are made here by another configuration of the forward model
than the one the solve uses: a 0.5 ms time step (the solve keeps the case's 10 ms) and, one variant
at a time, a quantity the solve holds fixed changed: the wheel drag x0.5 and x2, the yaw inertia
x0.9 and x1.1, the tire cornering stiffness x0.85 and x1.15. Measurement noise at the case's rest
sds is added. The rest positions move by up to 12 ft, so the optimum does not fit the evidence
exactly (weighted residuals up to 3 to 5 sd), and the trajectories' fixed step makes the objective
rough there (docs/inverse.md, "Solver"). Each variant is solved as ``invrecon solve`` solves it
(``solve_problem`` with the default method: the main start, fitted to the crash3 estimate, and one
secondary start); all share one static structure, so the solve compiles once for the module.
"""

import dataclasses
import json
import math
import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

import invrecon.inverse
from invrecon.case import parse_case
from invrecon.cli import app
from invrecon.cli.solve import result_payload
from invrecon.inverse import build_problem, crash3_estimate, predict, solve_problem
from invrecon.inverse.problem import LARGE_RESIDUAL, PENALTY_RESIDUALS
from invrecon.inverse.result import _run_on, _screened_starts, active_residuals
from invrecon.inverse.solvers import STOP_REASONS, solve_starts
from invrecon.units import to_si
from invrecon.workflows.inputs import settings_from_case

from .conftest import CASES

INTERSECTION = CASES / "intersection_honda_crownvic.toml"
TRUE_SPEED = to_si("73.363 ft/s", "speed")

EVIDENCE_DT = 0.0005
"""[s] The time step of the simulation that makes the evidence (the solve uses the case's)."""

VARIANTS = (
    ("wheel_drag", 0.5),
    ("wheel_drag", 2.0),
    ("yaw_inertia", 0.9),
    ("yaw_inertia", 1.1),
    ("cornering_stiffness", 0.85),
    ("cornering_stiffness", 1.15),
)
"""The quantity of the forward model changed for the evidence, and its factor."""

SEED = 11


def _data():
    return tomllib.loads(INTERSECTION.read_text(encoding="utf-8"))


def _changed(known, quantity: str, factor: float):
    """The known inputs with one quantity that the solve holds fixed multiplied by ``factor``."""
    if quantity == "wheel_drag":
        wheels = dataclasses.replace(known.wheels, drag=known.wheels.drag * factor)
        return dataclasses.replace(known, wheels=wheels)
    if quantity == "yaw_inertia":
        # The impact and the spin-out both take the yaw inertia from Known.yaw_inertia.
        return dataclasses.replace(known, yaw_inertia=known.yaw_inertia * factor)
    tire = known.vehicles.tire
    tire = dataclasses.replace(tire, cornering_stiffness=tire.cornering_stiffness * factor)
    return dataclasses.replace(known, vehicles=dataclasses.replace(known.vehicles, tire=tire))


def _rest_fields(rest: np.ndarray) -> list[dict[str, str]]:
    """Each vehicle's ``[vehicles.rest]`` fields from rest positions [m] and headings [rad] (2, 3)."""
    return [
        {"x": f"{float(x)!r} m", "y": f"{float(y)!r} m", "heading": f"{math.degrees(float(heading))!r} deg"}
        for x, y, heading in rest
    ]


def _with_rests(data: dict, rest: np.ndarray) -> dict:
    """The case's TOML data with both vehicles' rest positions and headings replaced."""
    for vehicle, fields in zip(data["vehicles"], _rest_fields(rest), strict=True):
        vehicle["rest"] = fields
    return data


@pytest.fixture(scope="module")
def evidence_rests():
    """(variants, 2, 3) rest positions and headings from the changed forward models, with noise."""
    data = _data()
    case = parse_case(data, INTERSECTION.name)
    fine = build_problem(case, dataclasses.replace(settings_from_case(case), dt=EVIDENCE_DT))
    knowns = [_changed(fine.known, quantity, factor) for quantity, factor in VARIANTS]
    stacked = jax.tree_util.tree_map(lambda *leaves: jnp.stack(leaves), *knowns)
    run = jax.jit(jax.vmap(lambda known: predict(fine.structure, known, fine.truth())))
    prediction = run(stacked)
    assert bool(np.all(np.asarray(prediction.stopped)))
    draws = np.random.default_rng(SEED).standard_normal((len(VARIANTS), 2, 3))
    noise = np.asarray(fine.evidence.rest_sd) * draws
    return np.asarray(prediction.rest) + noise, np.asarray(fine.evidence.rest)


@pytest.fixture(scope="module")
def problems(evidence_rests):
    rests, _ = evidence_rests
    return [
        build_problem(parse_case(_with_rests(_data(), rest), f"{quantity} x{factor}"))
        for (quantity, factor), rest in zip(VARIANTS, rests, strict=True)
    ]


@pytest.fixture(scope="module")
def solved(problems):
    return [solve_problem(problem, "optax") for problem in problems]


def _speeds(result, problem):
    return [result.vehicles[vid].impact_speed for vid in problem.vehicle_ids]


def test_every_variant_converges_and_the_intervals_cover_the_true_speeds(solved, problems, evidence_rests):
    rests, case_rests = evidence_rests
    moved = np.hypot(*(rests[..., :2] - case_rests[None, :, :2]).transpose(2, 0, 1))
    assert 3.0 < np.max(moved) / to_si("1 ft", "length") < 15.0  # measured: 12.1 ft (drag x2)
    covered = np.zeros((len(VARIANTS), 2), bool)
    lines = []
    for k, ((quantity, factor), result, problem) in enumerate(zip(VARIANTS, solved, problems, strict=True)):
        assert result.converged, f"{quantity} x{factor}: {result.message}"
        assert "Levenberg-Marquardt converged" in result.message
        speeds = _speeds(result, problem)
        covered[k] = [s.lo <= TRUE_SPEED <= s.hi for s in speeds]
        feet = to_si("1 ft/s", "speed")
        lines.append(
            f"{quantity} x{factor}: {result.message}; objective {result.objective:.3f}, "
            f"p = {result.misfit.p_value:.2g}, largest residual {result.misfit.largest} = "
            f"{result.misfit.largest_value:+.2f} sd; "
            + ", ".join(f"{s.value / feet:.2f} [{s.lo / feet:.2f}, {s.hi / feet:.2f}] ft/s" for s in speeds)
        )
    print("\n" + "\n".join(lines))
    # 95 % intervals: with six variants, each speed is covered in at least five (measured: six of six each).
    assert np.all(covered.sum(axis=0) >= len(VARIANTS) - 1), covered


def test_the_misfit_is_reported_apart_from_convergence(solved, problems):
    for result, problem in zip(solved, problems, strict=True):
        misfit = result.misfit
        used = sum(active_residuals(problem))
        assert used == len(result.residuals)
        # A penalty (impact.closing) is a constraint, not a measurement: counted only where it is not 0.
        inactive = sum(1 for name in PENALTY_RESIDUALS if result.residuals.get(name) == 0.0)
        assert inactive == 1
        assert misfit.residuals == used - inactive
        assert misfit.degrees_of_freedom == used - inactive - len(problem.unknowns)
        assert misfit.chi_square == pytest.approx(2.0 * result.objective, rel=1e-9)
        assert misfit.objective == pytest.approx(result.objective, rel=1e-9)
        assert 0.0 <= misfit.p_value <= 1.0
        largest = max(result.residuals.values(), key=abs)
        assert result.residuals[misfit.largest] == misfit.largest_value == largest
        # Only a residual beyond LARGE_RESIDUAL sd makes the result not fit; a poor p-value does not.
        assert result.fit_ok == (abs(largest) <= LARGE_RESIDUAL)
    # The evidence does not fit exactly: some variant's chi-square is improbable at its sds ...
    assert min(r.misfit.p_value for r in solved) < 0.01
    # ... and the model's own evidence (the case file) would fit far better.
    assert max(r.objective for r in solved) > 5.0


def test_cli_exits_0_when_converged_and_within_4_sd(solved, evidence_rests, monkeypatch, tmp_path):
    """The exit code: 1 for a solve that did not converge or a residual beyond 4 sd, else 0, however
    improbable the chi-square. The command reads the variant's case file; its solve is the one above
    (the same evidence), handed back to spare a second solve."""
    rests, _ = evidence_rests
    # The imperfect fit with the smallest p-value among those with every residual within 4 sd.
    k = min((k for k, r in enumerate(solved) if r.fit_ok), key=lambda k: solved[k].misfit.p_value)
    assert solved[k].misfit.p_value < 0.05
    text = INTERSECTION.read_text(encoding="utf-8")
    for vehicle, fields in zip(_data()["vehicles"], _rest_fields(rests[k]), strict=True):
        for field, value in fields.items():
            line = f'{field} = "{vehicle["rest"][field]}"'
            assert text.count(line) == 1, line
            text = text.replace(line, f'{field} = "{value}"')
    path = tmp_path / "variant.toml"
    path.write_text(text, encoding="utf-8")
    monkeypatch.setattr(invrecon.inverse, "solve_problem", lambda problem, method: solved[k])
    outcome = CliRunner().invoke(app, ["solve", str(path), "--json"])
    assert outcome.exit_code == 0, outcome.output
    payload = json.loads(outcome.stdout)
    assert payload["converged"] is True and payload["fit_ok"] is True and payload["large_residuals"] == {}
    misfit = payload["misfit"]
    assert set(misfit) == {
        "objective",
        "residuals",
        "degrees_of_freedom",
        "chi_square",
        "p_value",
        "largest_residual",
        "largest_residual_sd",
    }
    assert misfit["p_value"] < 0.05 and abs(misfit["largest_residual_sd"]) <= LARGE_RESIDUAL
    assert misfit == json.loads(json.dumps(result_payload(solved[k])["misfit"]))
    assert misfit["chi_square"] == pytest.approx(2.0 * payload["objective"], rel=1e-9)


def test_a_capped_search_says_that_it_did_not_converge(problems):
    problem = problems[0]
    estimate = crash3_estimate(problem)
    start = np.array(problem.start, dtype=float)
    start[:2] = estimate.impact_speed
    seeds = _screened_starts(problem, estimate, start, [0, 1], 1)
    capped = solve_starts(problem, np.concatenate([start[None], seeds]), [1, 3])
    assert not np.any(np.asarray(capped.converged))
    assert [STOP_REASONS[int(s)] for s in capped.stop] == ["iteration limit reached"] * 2
    # With no start converged, the capped secondary start runs on from where it stopped (the main
    # start's cap is its own): its iterations and evaluations add up.
    resumed = _run_on(problem, capped, 4)
    assert int(resumed.iterations[0]) == 1 and float(resumed.objective[0]) == float(capped.objective[0])
    assert 3 < int(resumed.iterations[1]) <= 3 + 4
    assert float(resumed.objective[1]) <= float(capped.objective[1])
    assert int(resumed.evaluations[1]) > int(capped.evaluations[1])
