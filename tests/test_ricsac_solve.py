"""The full reconstruction of RICSAC tests 1 to 6 (docs/validation.md), pinned so that a regression shows.

``benchmarks/ricsac_solve.py`` solves the six cases (their ``[impact]`` and ``[solve]`` sections are
written by ``benchmarks/make_ricsac_cases.py`` from the published data; no constant is fitted to the
measured speeds or delta-V) and prints the tables of docs/validation.md; this test runs the same study
and checks its figures against those printed there, and the claims the text makes about them.
"""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from invrecon.case import load_case
from invrecon.inverse import build_problem, solve_problem
from invrecon.inverse.result import Z95, _crash3_result

ROOT = Path(__file__).resolve().parents[1]

PINNED_SPEEDS = {
    (1, "v1"): 9.34,
    (1, "v2"): 8.71,
    (2, "v1"): 23.93,
    (2, "v2"): 26.61,
    (3, "v1"): 8.95,
    (3, "v2"): 1.30,
    (4, "v1"): 15.91,
    (4, "v2"): 0.00,
    (5, "v1"): 17.05,
    (5, "v2"): 0.00,
    (6, "v1"): 9.67,
    (6, "v2"): 8.28,
}
"""[m/s] invrecon's impact speeds as docs/validation.md prints them."""

PINNED_DELTA_V = {
    (1, "v1"): 5.22,
    (1, "v2"): 7.83,
    (3, "v1"): 3.23,
    (3, "v2"): 5.12,
    (4, "v1"): 6.51,
    (4, "v2"): 10.16,
    (5, "v1"): 6.34,
    (5, "v2"): 11.54,
    (6, "v1"): 4.50,
    (6, "v2"): 7.38,
}
"""[m/s] invrecon's delta-V as docs/validation.md prints them (test 2 has no measurement)."""


@pytest.fixture(scope="module")
def figures():
    spec = importlib.util.spec_from_file_location("ricsac_solve", ROOT / "benchmarks" / "ricsac_solve.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.study()


def _rows(figures) -> dict:
    return {(r["test"], r["vehicle"]): r for r in figures["rows"]}


def test_every_solve_converges(figures):
    assert all(r["converged"] for r in figures["rows"])


def test_the_speeds_and_delta_v_are_those_printed(figures):
    rows = _rows(figures)
    for key, value in PINNED_SPEEDS.items():
        assert rows[key]["speed"].value == pytest.approx(value, abs=0.06), key
    for key, value in PINNED_DELTA_V.items():
        assert rows[key]["delta_v"].value == pytest.approx(value, abs=0.06), key


def test_the_summary_figures(figures):
    assert figures["speed_median"] == pytest.approx(6.1, abs=0.3)
    assert figures["speed_worst"] == pytest.approx(90.0, abs=1.0)  # test 2: no separation velocities
    assert figures["delta_v_median"] == pytest.approx(11.6, abs=0.5)
    assert figures["delta_v_worst"] == pytest.approx(25.5, abs=0.5)
    assert (figures["covered"], figures["vehicles"]) == (10, 12)


def test_the_intervals_miss_only_test_2(figures):
    missed = {key for key, r in _rows(figures).items() if not r["covers"]}
    assert missed == {(2, "v1"), (2, "v2")}


def test_the_standing_cars_are_found_standing_or_nearly(figures):
    for test, speed in figures["standing"]:
        assert speed.lo <= 0.0 <= speed.hi, test
        assert speed.value < (1.5 if test == 3 else 0.1), test


def test_a_standing_car_at_its_bound_has_its_interval_cut_there_and_says_so(figures):
    # Test 4's struck car: the optimum holds its speed at the lower bound 0 (speed_bounds from 0 m/s);
    # the Laplace interval, -+1.96 sd about 0, is cut at 0, and the result says the bound sets it.
    result = solve_problem(build_problem(load_case(ROOT / "cases" / "ricsac_04.toml")))
    for speed in (result.vehicles["v2"].impact_speed, result.unknowns["speed.v2"]):
        assert abs(speed.value) <= 1e-12
        assert speed.lo == 0.0
        assert speed.sd > 1.0
        assert speed.hi == pytest.approx(speed.value + Z95 * speed.sd, rel=1e-12)
    at_bound = [w for w in result.warnings if " bound, " in w]
    assert len(at_bound) == 1
    assert at_bound[0].startswith("speed.v2 is at its lower bound, 0 m/s (flat between solve.vehicles[]")
    moving = result.vehicles["v1"].impact_speed
    assert moving.hi - moving.value == pytest.approx(moving.value - moving.lo, rel=1e-9)


def _crash3(test: int):
    problem = build_problem(load_case(ROOT / "cases" / f"ricsac_0{test}.toml"))
    return problem, solve_problem(problem, method="crash3")


@pytest.mark.parametrize("test", [4, 5])
def test_a_closed_form_speed_against_the_approach_direction_is_no_answer_and_says_why(test):
    # The struck car of tests 4 and 5 stands; the closed form splits the measured separation velocities
    # into -2.10 and -2.28 m/s for it (docs/validation.md, the crash3 column).
    _, result = _crash3(test)
    assert not result.converged
    speed = result.vehicles["v2"].impact_speed.value
    assert speed < 0.0
    assert f"v2's impact speed is {speed:.3g} m/s, against its approach direction" in result.message
    assert "v1's" not in result.message


def test_a_closed_form_that_finds_a_car_standing_is_an_answer():
    problem, result = _crash3(4)
    standing = dataclasses.replace(result.crash3, impact_speed=np.array([16.69, 0.0]))
    assert _crash3_result(problem, standing).converged
    assert "admissible" not in _crash3_result(problem, standing).message
