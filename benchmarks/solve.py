"""Speed of the inverse reconstruction on the SAE 2020-01-0639 intersection case.

Measures, in one run on this machine, after compilation (reported separately, once per problem
structure):

- ``solve_problem(problem, method)`` for each method: ``optax`` (the main start, fitted to the crash3
  estimate, to convergence and, in parallel threads, the secondary start that looks for another basin;
  the case's ``solve.starts`` = 2, and again with 3), ``casadi`` (IPOPT from the fitted start) and
  ``crash3`` (SPIN2, the trajectory option and the momentum split), each with its Laplace intervals and
  diagnostics;
- the optax + Levenberg-Marquardt main start alone (one start, fitted to the crash3 estimate, no basin
  search), unbatched against the same start under ``vmap`` (with spin-outs both evaluate the residuals
  and the Jacobian together at every trial; without, the unbatched search skips the Jacobian at a
  rejected trial);
- the number of forward evaluations each used: Levenberg-Marquardt residual-and-Jacobian and
  residual-only evaluations (all starts), IPOPT callback calls with the residual-and-Jacobian and
  residual-only JAX evaluations behind them;
- the impact speeds each method reaches.

Times are medians of ``--repeats`` warm calls. Run: ``python benchmarks/solve.py [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from invrecon.case import load_case
from invrecon.config import enable_float64
from invrecon.inverse import build_problem, crash3_estimate, multi_start, solve_problem
from invrecon.inverse.casadi_solver import solve_casadi
from invrecon.inverse.problem import SPEED_KIND
from invrecon.inverse.result import _crash3_start, _separation_fitted
from invrecon.inverse.solvers import solve_starts

enable_float64()

CASE = Path(__file__).resolve().parents[1] / "cases" / "intersection_honda_crownvic.toml"

GOAL_FULL_SOLVE = 2.0
"""[s] The issue's goal for a full two-vehicle solve on 2 cores."""

GOAL_CRASH3 = 0.05
"""[s] The issue's goal for the closed-form estimate."""


def timed(function):
    """(value, wall time [s]) of ``function()`` (it must block)."""
    start = time.perf_counter()
    value = function()
    return value, time.perf_counter() - start


def median_time(function, repeats: int):
    """(last value, median wall time [s]) of ``repeats`` calls of ``function()``."""
    times = []
    for _ in range(repeats):
        value, seconds = timed(function)
        times.append(seconds)
    return value, statistics.median(times)


def main_start_point(problem) -> np.ndarray:
    """The first start of ``solve_problem``: the case's start with the crash3 impact speeds, fitted to the
    crash3 estimate's separation velocities (``invrecon.inverse.result._separation_fitted``)."""
    estimate = crash3_estimate(problem)
    return _separation_fitted(problem, estimate, _crash3_start(problem, estimate))


def _speeds(theta, problem) -> str:
    return ", ".join(f"{float(theta[i]):.4f}" for i, u in enumerate(problem.unknowns) if u.kind == SPEED_KIND)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="warm repeats of each timing (median)")
    args = parser.parse_args()

    case = load_case(CASE)
    problem = build_problem(case)
    three = build_problem(case.model_copy(update={"solve": case.solve.model_copy(update={"starts": 3})}))
    start = main_start_point(problem)
    limit = problem.case.solve.max_iterations
    rows = []

    def main_start():
        return jax.block_until_ready(solve_starts(problem, start[None, :], [limit]))

    def main_start_vmapped():
        return jax.block_until_ready(multi_start(problem, jnp.asarray(start[None, :])))

    # Compilation (first calls), once per problem structure.
    _, compile_crash3 = timed(lambda: crash3_estimate(problem))
    _, compile_lm = timed(main_start)
    _, compile_vmapped = timed(main_start_vmapped)
    _, compile_optax = timed(lambda: solve_problem(problem, "optax"))
    _, compile_casadi = timed(lambda: solve_casadi(problem, start))
    rows.append(("compile + first run: Levenberg-Marquardt (one start)", f"{compile_lm:.1f} s"))
    rows.append(("compile + first run: Levenberg-Marquardt under vmap", f"{compile_vmapped:.1f} s"))
    rows.append(
        ("compile + first run: solve_problem optax (secondary starts, intervals)", f"{compile_optax:.1f} s")
    )
    rows.append(("compile + first run: IPOPT callbacks (r and r + J)", f"{compile_casadi:.1f} s"))
    rows.append(("first run: crash3 (no compilation)", f"{compile_crash3 * 1e3:.1f} ms"))

    lm, t_lm = median_time(main_start, args.repeats)
    vmapped, t_vmapped = median_time(main_start_vmapped, args.repeats)
    optax_result, t_optax = median_time(lambda: solve_problem(problem, "optax"), args.repeats)
    optax_three, t_three = median_time(lambda: solve_problem(three, "optax"), args.repeats)
    ipopt, t_ipopt = median_time(lambda: solve_casadi(problem, start), args.repeats)
    casadi_result, t_casadi = median_time(lambda: solve_problem(problem, "casadi"), args.repeats)
    _, t_crash3 = median_time(lambda: solve_problem(problem, "crash3"), max(args.repeats, 10))
    estimate, t_estimate = median_time(lambda: crash3_estimate(problem), max(args.repeats, 10))

    goal = f"goal < {GOAL_FULL_SOLVE:g} s"

    def lm_counts(result, k=0):
        jacobians, alone = int(result.evaluations[k]), int(result.residual_evaluations[k])
        return f"{jacobians} r+J and {alone} r-only evaluations"

    rows.append(
        (
            "optax + LM main start alone (fitted start, no basin search)",
            f"{t_lm:.2f} s ({goal}: {'met' if t_lm < GOAL_FULL_SOLVE else 'not met'}); "
            f"{lm_counts(lm)}, {int(lm.iterations[0])} LM iterations",
        )
    )
    rows.append(
        (
            "the same start under vmap",
            f"{t_vmapped:.2f} s ({t_vmapped / t_lm:.2f}x the unbatched time); {lm_counts(vmapped)}",
        )
    )
    for label, result, seconds, starts in (
        ("solve_problem optax (main + secondary start, intervals)", optax_result, t_optax, problem),
        ("solve_problem optax with solve.starts = 3", optax_three, t_three, three),
    ):
        rows.append(
            (
                label,
                f"{seconds:.2f} s ({goal}: {'met' if seconds < GOAL_FULL_SOLVE else 'not met'}); "
                f"{result.evaluations} r+J and {result.residual_evaluations} r-only evaluations over "
                f"{starts.case.solve.starts} starts",
            )
        )
    rows.append(
        (
            "IPOPT alone (solve_casadi, fitted start)",
            f"{t_ipopt:.2f} s; {ipopt.callback_calls} callback calls -> {ipopt.evaluations} r+J and "
            f"{ipopt.residual_evaluations} r-only evaluations, {ipopt.iterations} iterations, "
            f"{ipopt.return_status}",
        )
    )
    rows.append(
        (
            "solve_problem casadi (intervals)",
            f"{t_casadi:.2f} s ({goal}: {'met' if t_casadi < GOAL_FULL_SOLVE else 'not met'})",
        )
    )
    rows.append(
        (
            "crash3_estimate (SPIN2, trajectory option, momentum)",
            f"{t_estimate * 1e3:.1f} ms (goal < {GOAL_CRASH3 * 1e3:g} ms: "
            f"{'met' if t_estimate < GOAL_CRASH3 else 'not met'}); "
            f"solve_problem crash3 {t_crash3 * 1e3:.1f} ms",
        )
    )
    speed_slots = [i for i, u in enumerate(problem.unknowns) if u.kind == SPEED_KIND]
    difference = max(
        abs(optax_result.theta[i] - casadi_result.theta[i]) / abs(optax_result.theta[i]) for i in speed_slots
    )
    rows.append(("impact speeds (m/s): optax", _speeds(optax_result.theta, problem)))
    rows.append(("impact speeds (m/s): casadi", _speeds(casadi_result.theta, problem)))
    rows.append(
        (
            "impact speeds (m/s): crash3",
            ", ".join(f"{s:.4f}" for s in estimate.impact_speed)
            + f" ({estimate.method}; trajectory option iterations "
            + ", ".join(str(int(k)) for k in estimate.trajectory_iterations)
            + ")",
        )
    )
    rows.append(("largest optax-casadi speed difference", f"{difference * 100:.3f} %"))
    rows.append(
        (
            "objective: optax / casadi",
            f"{optax_result.objective:.6f} / {casadi_result.objective:.6f} "
            f"(converged {optax_result.converged} / {casadi_result.converged})",
        )
    )

    width = max(len(name) for name, _ in rows)
    print(f"invrecon solve benchmark (JAX {jax.__version__}, {os.cpu_count()} CPUs, float64): {CASE.name}")
    for name, value in rows:
        print(f"  {name:<{width}}  {value}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
