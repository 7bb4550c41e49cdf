"""Speed and quality of the Bayesian posterior on the SAE 2020-01-0639 intersection case (the
expensive one: every evaluation runs both spin-outs to rest).

Measures, in one run on this machine:

- the solve (the optimum and its Laplace intervals), and the residuals' Jacobian there;
- importance sampling (``sample_posterior(..., "importance")``): the first call (compiling the batch
  of ``CHUNK`` residual evaluations) and a second with another seed, each with its time, Pareto k-hat
  and effective sample size; the same proposal drawn in theta instead of log theta (the choice of
  coordinates, docs/posterior.md);
- the 95 % interval of each vehicle's impact speed, delta-V, PDOF and EES, posterior against Laplace,
  and the ratio of their widths (the issue's goal: within 10 % where Laplace is valid);
- NUTS: the time of one gradient of the log density (forward mode), alone and for 4 chains at once,
  and a reduced run (``--nuts-warmup``, ``--nuts-draws`` per chain, 4 chains) with its diagnostics,
  from which the time of the default 500 + 500 iterations is extrapolated; ``--nuts-warmup 0`` skips it.

Run: ``python benchmarks/posterior.py [--draws 4000] [--nuts-warmup 20] [--nuts-draws 20]``.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from invrecon.case import load_case
from invrecon.config import enable_float64
from invrecon.inverse import build_problem, solve_problem
from invrecon.inverse.export_cache import exported_call
from invrecon.inverse.solvers import objective_batch
from invrecon.uncertainty.posterior import (
    CHAINS,
    NUTS_DRAWS,
    WARMUP,
    constrain,
    importance_sample,
    laplace_unconstrained,
    log_jacobian,
    log_posterior,
    residual_jacobian,
    sample_posterior,
)

enable_float64()

CASE = Path(__file__).resolve().parents[1] / "cases" / "intersection_honda_crownvic.toml"

GOAL_SECONDS = 120.0
"""[s] The issue's goal: an ESS of at least 1,000 for each impact speed within this time."""

GOAL_ESS = 1000.0


def timed(function):
    """(value, wall time [s]) of ``function()`` (it must block)."""
    start = time.perf_counter()
    value = function()
    return value, time.perf_counter() - start


def interval_table(posterior) -> None:
    """Posterior and Laplace 95 % intervals of each vehicle's quantities, and their width ratio."""
    print(f"  {'quantity':32s} {'posterior 95 %':>22s} {'Laplace 95 %':>22s} {'width ratio':>11s}")
    for vid, summaries in posterior.vehicles.items():
        for name, s in summaries.items():
            e = posterior.laplace[vid][name]
            factor = math.degrees(1.0) if name == "pdof" else 1.0
            unit = "deg" if name == "pdof" else "m/s"
            if s.lo is None or e.lo is None:
                print(f"  {vid + ' ' + name + ' [' + unit + ']':32s} {'(no interval)':>22s}")
                continue
            ratio = (s.hi - s.lo) / (e.hi - e.lo)
            posterior_text = f"[{s.lo * factor:.3f}, {s.hi * factor:.3f}]"
            laplace_text = f"[{e.lo * factor:.3f}, {e.hi * factor:.3f}]"
            label = f"{vid} {name} [{unit}]"
            print(f"  {label:32s} {posterior_text:>22s} {laplace_text:>22s} {ratio:11.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--draws", type=int, default=4000, help="importance draws")
    parser.add_argument("--nuts-warmup", type=int, default=20, help="NUTS warm-up per chain (0: skip NUTS)")
    parser.add_argument("--nuts-draws", type=int, default=20, help="NUTS draws per chain")
    args = parser.parse_args()

    problem = build_problem(load_case(CASE))
    result, seconds = timed(lambda: solve_problem(problem))
    print(f"solve (with compilation): {seconds:.1f} s, converged {result.converged}, {problem.names}")
    structure, known, evidence = problem.structure, problem.known, problem.evidence
    theta = jnp.asarray(result.theta)
    jacobian, seconds = timed(lambda: np.asarray(residual_jacobian(structure, known, evidence, theta)))
    _, warm = timed(lambda: np.asarray(residual_jacobian(structure, known, evidence, theta)))
    print(f"Jacobian at the optimum: {seconds:.1f} s with compilation, {warm:.3f} s after")

    print(f"\nimportance sampling, {args.draws} draws (Student-t from the Laplace approximation, log theta):")
    for seed in (0, 1):
        posterior, seconds = timed(
            lambda seed=seed: sample_posterior(problem, "importance", args.draws, seed, result=result)
        )
        d = posterior.draws.diagnostics
        within = "yes" if d["ess"] >= GOAL_ESS and seconds < GOAL_SECONDS else "no"
        print(
            f"  seed {seed}: {seconds:.1f} s ({d['seconds']:.1f} s drawing, "
            f"{1e3 * d['seconds'] / args.draws:.1f} ms a draw), k-hat {d['pareto_k']:.2f}, "
            f"ESS {d['ess']:.0f}, method {posterior.method}; "
            f"ESS >= {GOAL_ESS:.0f} in < {GOAL_SECONDS:.0f} s: {within}"
        )
    interval_table(posterior)

    precision = jacobian.T @ jacobian
    lower, upper = np.asarray(problem.lower), np.asarray(problem.upper)

    def batch(thetas):
        return -np.asarray(exported_call(objective_batch, (structure,), known, evidence, jnp.asarray(thetas)))

    print("\nthe same proposal drawn in theta (no log coordinates):")
    for seed in (0, 1):
        linear = importance_sample(
            batch,
            result.theta,
            precision,
            lower,
            upper,
            args.draws,
            seed,
            logarithmic=np.zeros(len(lower), bool),
        )
        d = linear.diagnostics
        print(f"  seed {seed}: k-hat {d['pareto_k']:.2f}, ESS {d['ess']:.0f}, {d['seconds']:.1f} s")

    print("\nNUTS gradients (forward mode through both spin-outs):")
    centre, factor = laplace_unconstrained(result.theta, precision, lower, upper)
    centre_j, factor_j, lower_j, upper_j = (jnp.asarray(a) for a in (centre, factor, lower, upper))

    def potential(w):
        u = centre_j + factor_j @ w
        return -(
            log_posterior(structure, known, evidence, constrain(u, lower_j, upper_j))
            + log_jacobian(u, lower_j, upper_j)
        )

    one = jax.jit(jax.jacfwd(potential))
    many = jax.jit(jax.vmap(jax.jacfwd(potential)))
    # Points a Laplace draw apart, as arrays of one dtype (a weakly typed argument would recompile).
    points = jnp.asarray(np.random.default_rng(0).standard_normal((5, CHAINS, len(centre))))
    _, compile_one = timed(lambda: one(points[0, 0]).block_until_ready())
    _, compile_many = timed(lambda: many(points[0]).block_until_ready())
    _, seconds_one = timed(lambda: [one(points[k, 0]).block_until_ready() for k in range(5)])
    _, seconds_many = timed(lambda: [many(points[k]).block_until_ready() for k in range(5)])
    print(
        f"  one chain: {seconds_one / 5:.3f} s a gradient (compiling {compile_one:.0f} s); "
        f"{CHAINS} chains vectorised: {seconds_many / 5:.3f} s a gradient of all {CHAINS} "
        f"(compiling {compile_many:.0f} s)"
    )
    if args.nuts_warmup <= 0:
        return
    samples = CHAINS * args.nuts_draws
    ticks: list[tuple[float, int]] = []
    nuts, seconds = timed(
        lambda: sample_posterior(
            problem,
            "nuts",
            samples,
            0,
            result=result,
            warmup=args.nuts_warmup,
            chains=CHAINS,
            progress=lambda stage, done, total: ticks.append((time.perf_counter(), done)),
        )
    )
    d = nuts.draws.diagnostics
    iterations = args.nuts_warmup + args.nuts_draws
    steps = d["leapfrog_steps"] / (CHAINS * iterations)
    print(
        f"\nNUTS, {CHAINS} chains x ({args.nuts_warmup} warm-up + {args.nuts_draws} draws): {seconds:.0f} s "
        f"with compilation, {steps:.1f} gradient steps an iteration and chain, "
        f"R-hat max {d['rhat_max']:.3f}, bulk ESS min {d['ess_bulk_min']:.0f}, {d['divergences']} divergences"
    )
    if len(ticks) > 1:
        # The blocks after the first (which compiles): the wall time of an iteration of all chains.
        per_iteration = (ticks[-1][0] - ticks[0][0]) / (ticks[-1][1] - ticks[0][1])
        full = (WARMUP + NUTS_DRAWS // CHAINS) * per_iteration
        print(
            f"  {per_iteration:.1f} s an iteration of the {CHAINS} chains after the first block "
            f"({per_iteration / (steps * seconds_many / 5):.1f} times its gradient steps at "
            f"{seconds_many / 5:.3f} s); the default {WARMUP} + {NUTS_DRAWS // CHAINS} iterations would "
            f"take about {full / 60:.0f} min"
        )
    for warning in nuts.warnings:
        print(f"  warning: {warning}")


if __name__ == "__main__":
    main()
