"""The solve's objective along lines through its optimum: the stop at the end of a step against the
stop located within it.

On the intersection case (SAE 2020-01-0639), with the case's own evidence and with the rest
positions moved by 2 sd (x of the first vehicle, y of the second: evidence the model cannot fit
exactly, residuals of several sd), the optimum is found with the default settings and the objective
0.5 |r|^2 evaluated at ``--points`` points along two lines through it, over +-``--span`` of each
unknown's Laplace sd (the first unknown's axis and a random direction), once with the stop at the end
of the step that meets the stop criteria (``Settings(locate_stop=False)``, EDSMAC4's test) and once
with the stop located within it (the default). For each it prints the roughness: the objective less
a degree-6 polynomial fitted along the line (its standard deviation) and the largest and median second
difference of the objective between neighbouring points (a smooth objective's second differences are
its curvature times the spacing squared; a jump or a kink stands out of them). ``--plot PATH`` draws
the objective less the fit.

Run: ``python benchmarks/objective_line.py [--points 2001] [--span 0.3] [--plot objective_line.png]``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from invrecon.case import load_case
from invrecon.inverse import build_problem, solve_problem
from invrecon.inverse.solvers import objective_batch

CASE = Path(__file__).resolve().parents[1] / "cases" / "intersection_honda_crownvic.toml"
DEGREE = 6


def moved_rests(problem):
    """The problem with the first vehicle's rest x and the second's rest y moved by 2 sd."""
    evidence = problem.evidence
    shift = jnp.zeros_like(evidence.rest).at[0, 0].set(2.0).at[1, 1].set(-2.0) * evidence.rest_sd
    return dataclasses.replace(problem, evidence=dataclasses.replace(evidence, rest=evidence.rest + shift))


def with_stop(structure, locate: bool):
    settings = dataclasses.replace(structure.settings, locate_stop=locate)
    return dataclasses.replace(structure, settings=settings)


def roughness(t: np.ndarray, objective: np.ndarray) -> tuple[np.ndarray, float, float, float]:
    """The objective less its degree-6 fit along the line, that difference's sd, and the largest and
    median absolute second difference of the objective."""
    fit = np.polynomial.Polynomial.fit(t, objective, DEGREE)
    less_fit = objective - fit(t)
    second = np.abs(np.diff(objective, 2))
    return less_fit, float(np.std(less_fit)), float(second.max()), float(np.median(second))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=2001, help="points along each line")
    parser.add_argument("--span", type=float, default=0.3, help="half-length of the lines [Laplace sd]")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random direction")
    parser.add_argument("--plot", type=Path, default=None, help="PNG of the objective less its fit")
    options = parser.parse_args()

    base = build_problem(load_case(CASE))
    t = np.linspace(-options.span, options.span, options.points)
    rows, curves = [], []
    for label, problem in (("own evidence", base), ("rests moved 2 sd", moved_rests(base))):
        result = solve_problem(problem)
        sd = np.array([(e.hi - e.lo) / (2 * 1.959964) for e in result.unknowns.values()])
        axis = np.zeros(len(sd))
        axis[0] = 1.0
        random = np.random.default_rng(options.seed).normal(size=len(sd))
        directions = {f"along {problem.names[0]}": axis, "random direction": random / np.linalg.norm(random)}
        print(
            f"{label}: objective {result.objective:.6f} at the optimum ({result.message}); "
            f"unknowns {', '.join(problem.names)}"
        )
        for direction, unit in directions.items():
            thetas = jnp.asarray(result.theta[None, :] + t[:, None] * (sd * unit)[None, :])
            for locate in (False, True):
                structure = with_stop(problem.structure, locate)
                objective = np.asarray(objective_batch(structure, problem.known, problem.evidence, thetas))
                rest, spread, largest, median = roughness(t, objective)
                stop = "located" if locate else "end of step"
                rows.append((label, direction, stop, spread, largest, median))
                curves.append((label, direction, stop, rest))

    print(f"\nalong +-{options.span} sd ({options.points} points)")
    print(f"{'':<60} {'less fit':>10} {'|second difference|':>22}")
    print(f"{'evidence':<18} {'line':<28} {'stop':<12} {'sd':>10} {'largest':>10} {'median':>11}")
    for label, direction, stop, spread, largest, median in rows:
        print(f"{label:<18} {direction:<28} {stop:<12} {spread:>10.2e} {largest:>10.2e} {median:>11.2e}")
    pairs = [(rows[i], rows[i + 1]) for i in range(0, len(rows), 2)]
    ratios = [before[4] / after[4] for before, after in pairs]
    print(f"\nlargest second difference, end of step / located: {', '.join(f'{r:.1f}' for r in ratios)}")

    if options.plot is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        figure, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
        for index, (label, direction, stop, rest) in enumerate(curves):
            ax = axes[index // 4, (index // 2) % 2]
            ax.plot(t, rest, lw=0.8, label=f"stop: {stop}")
            ax.set_title(f"{label}, {direction}", fontsize=9)
            ax.set_ylabel(f"objective less degree-{DEGREE} fit")
            ax.legend(fontsize=8)
        for ax in axes[1]:
            ax.set_xlabel("distance from the optimum [Laplace sd]")
        figure.tight_layout()
        figure.savefig(options.plot, dpi=100)
        print(f"plot: {options.plot}")


if __name__ == "__main__":
    main()
