"""The cost of a Jacobian of the solve's residuals, against the residuals alone, on the intersection case.

Measured in one run, each compiled once and timed as the median of ``--repeats`` calls at the crash3
start (and 3 % off it):

- the residuals alone (two spin-outs to rest): the unit of the ratios;
- the search's Jacobian (:func:`invrecon.inverse.solvers.difference_jacobian`): forward differences of
  a batch of n + 1 runs in one loop, the perturbed runs taking the steps of the run at the point;
- the baseline, forward mode (:func:`invrecon.inverse.solvers.residuals_and_jacobian`: one ``jvp``
  per unknown under ``vmap``), which the search used before and the intervals use at the optimum;
- how far the differences are from forward mode: the largest difference of an entry relative to the
  largest entry of its column.

Run: ``python benchmarks/jacobian.py [--repeats 20]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from invrecon.case import load_case
from invrecon.inverse import build_problem, residuals
from invrecon.inverse.solvers import difference_jacobian, residuals_and_jacobian

CASE = Path(__file__).resolve().parents[1] / "cases" / "intersection_honda_crownvic.toml"

GOAL_RATIO = 5.0
"""The issue's goal for (residual-and-Jacobian evaluation) / (residual evaluation)."""


def median_ms(function, argument, repeats: int) -> tuple[float, float]:
    """(compile + first call [s], median of ``repeats`` later calls [ms])."""
    start = time.perf_counter()
    jax.block_until_ready(function(argument))
    first = time.perf_counter() - start
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(function(argument))
        times.append(time.perf_counter() - start)
    return first, 1e3 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20, help="timed calls of each (median)")
    options = parser.parse_args()
    problem = build_problem(load_case(CASE))
    structure, known, evidence, scale = problem.structure, problem.known, problem.evidence, problem.scale
    hi = problem.upper / scale

    def fun(z):
        return residuals(structure, known, evidence, z * scale)

    residual = jax.jit(fun)
    # Its first run is the point's: it gives r too.
    differences = jax.jit(lambda z: difference_jacobian(structure, known, evidence, z, scale, hi))
    forward = jax.jit(lambda z: residuals_and_jacobian(fun, z))
    header = ("point", "r [ms]", "r + J differences", "r + J forward mode", "error")
    print(f"{header[0]:>10s} {header[1]:>8s} {header[2]:>24s} {header[3]:>24s} {header[4]:>9s}")
    for label, factor in (("start", 1.0), ("start+3%", 1.03)):
        z = jnp.asarray(problem.start) * factor / scale
        _, t_r = median_ms(residual, z, options.repeats)
        _, t_d = median_ms(differences, z, options.repeats)
        _, t_f = median_ms(forward, z, options.repeats)
        J_d = np.asarray(differences(z)[1])
        J_f = np.asarray(forward(z)[1])
        error = np.max(np.abs(J_d - J_f) / (np.max(np.abs(J_f), axis=0, keepdims=True) + 1e-300))
        print(
            f"{label:>10s} {t_r:8.1f} {t_d:9.1f} ms ({t_d / t_r:4.1f} x r) "
            f"{t_f:9.1f} ms ({t_f / t_r:4.1f} x r) {error:9.1e}"
        )
    print(f"goal: r + J / r < {GOAL_RATIO:g}; forward mode / differences = {t_f / t_d:.1f} at the last point")


if __name__ == "__main__":
    main()
