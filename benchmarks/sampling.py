"""The sampling distribution of the reconstruction: time per re-solve, by chunk size and threads.

``python benchmarks/sampling.py [--samples N] [--case CASE] [--chunks 1 4 16] [--workers 1 2]``

Re-solves the case for N draws of its evidence (:func:`invrecon.uncertainty.sampling.
sampling_distribution`) for each chunk size and number of threads, after one call that compiles
that chunk's shape, and prints the wall time per draw, the converged fraction and the mean
iterations, with the re-solved impact speeds' sds beside the Laplace ones.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from invrecon.case import load_case
from invrecon.config import enable_float64
from invrecon.inverse import build_problem, solve_problem
from invrecon.inverse.result import laplace_covariance
from invrecon.uncertainty.posterior import residual_jacobian
from invrecon.uncertainty.sampling import sampling_distribution

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", type=Path, default=ROOT / "cases" / "intersection_honda_crownvic.toml")
    parser.add_argument("--samples", type=int, default=32)
    parser.add_argument("--chunks", type=int, nargs="+", default=[1, 4, 16])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    enable_float64()
    problem = build_problem(load_case(args.case))
    began = time.perf_counter()
    result = solve_problem(problem)
    print(f"{args.case.name}: solve {time.perf_counter() - began:.1f} s (with compilation), {result.message}")
    jacobian = np.asarray(
        residual_jacobian(problem.structure, problem.known, problem.evidence, jnp.asarray(result.theta))
    )
    cov, _ = laplace_covariance(problem, jacobian)
    names = list(problem.names)
    for chunk in args.chunks:
        began = time.perf_counter()
        sampling_distribution(problem, max(chunk, 2), seed=99, result=result, chunk=chunk, workers=1)
        print(f"chunk {chunk}: first call {time.perf_counter() - began:.1f} s (compiles)")
        for workers in args.workers:
            found = sampling_distribution(
                problem, args.samples, seed=1, result=result, chunk=chunk, workers=workers
            )
            spreads = []
            for vid, quantities in found.summary().items():
                slot = names.index(f"speed.{vid}")
                sd = quantities["impact_speed"]["sd"]
                spreads.append(f"{vid} sd {sd:.3f} (Laplace {math.sqrt(cov[slot, slot]):.3f})")
            print(
                f"  {workers} thread(s): {found.seconds:.1f} s for {found.samples} draws, "
                f"{found.seconds / found.samples:.3f} s each; converged {found.converged.mean():.2f}, "
                f"mean iterations {found.iterations.mean():.1f}; " + ", ".join(spreads)
            )


if __name__ == "__main__":
    main()
