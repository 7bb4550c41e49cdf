"""The objective of the intersection case along lines through its optimum, with the stop located
within the step (``Settings.locate_stop``, the default) and at the end of the step (before).

The solve's objective, 0.5 sum r^2 over the weighted residuals, is evaluated at 801 points along
each unknown's axis through the optimum, over +-3 conditional standard deviations of the unknown
(1 / sqrt((J^T J)_ii) at the optimum, the others held: the objective rises by about 4.5 at the
ends), in one ``vmap``ped batch per line and setting. Its roughness is what a smooth curve does not explain:
the deviation from a quartic fitted by least squares, its largest value and its root mean square,
and the largest jump of the finite-difference slope between neighbouring points (a kink of the
objective shows as a jump of the slope; a smooth objective's slope changes by about its curvature
times the spacing). A plot (``--plot FILE``) draws the deviations of the speed lines before and
after.

Run: ``python benchmarks/stop_smoothness.py [--points 801] [--plot stop_smoothness.png]``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from invrecon.case import load_case
from invrecon.config import enable_float64
from invrecon.inverse import build_problem, solve_problem
from invrecon.inverse.problem import residuals
from invrecon.workflows.inputs import settings_from_case

enable_float64()

CASE = Path(__file__).resolve().parents[1] / "cases" / "intersection_honda_crownvic.toml"
HALF_WIDTH = 3.0
"""Half the length of each line, in conditional standard deviations of the unknown."""


@jax.jit(static_argnums=0)
def _objectives(structure, known, evidence, points):
    def objective(point):
        r = residuals(structure, known, evidence, point)
        return 0.5 * jnp.sum(r * r)

    return jax.vmap(objective)(points)


def objective_along(problem, theta, axis: int, step: float, offsets: np.ndarray) -> np.ndarray:
    """0.5 sum r^2 at theta + offsets * step along unknown ``axis`` (one vmapped batch)."""
    direction = np.zeros_like(theta)
    direction[axis] = step
    points = jnp.asarray(theta[None, :] + offsets[:, None] * direction[None, :])
    return np.asarray(_objectives(problem.structure, problem.known, problem.evidence, points))


def roughness(offsets: np.ndarray, values: np.ndarray) -> dict[str, float]:
    """Deviation from a least-squares quartic (max, rms) and the largest jump of the slope."""
    fit = np.polynomial.Polynomial.fit(offsets, values, 4)
    deviation = values - fit(offsets)
    slope = np.diff(values) / np.diff(offsets)
    return {
        "max_deviation": float(np.max(np.abs(deviation))),
        "rms_deviation": float(np.sqrt(np.mean(deviation**2))),
        "max_slope_jump": float(np.max(np.abs(np.diff(slope)))),
        "deviation": deviation,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=801, help="points along each line")
    parser.add_argument("--plot", type=Path, help="write the speed lines' deviations to this image")
    args = parser.parse_args()

    case = load_case(CASE)
    located = build_problem(case)
    result = solve_problem(located, "optax")
    theta = np.asarray(result.theta, dtype=float)
    at_step_end = build_problem(case, dataclasses.replace(settings_from_case(case), locate_stop=False))
    offsets = np.linspace(-HALF_WIDTH, HALF_WIDTH, args.points)

    print(f"objective at the optimum {result.objective:.4f} ({result.message})")
    jacobian = jax.jacfwd(lambda t: residuals(located.structure, located.known, located.evidence, t))(
        jnp.asarray(theta)
    )
    conditional_sd = 1.0 / np.sqrt(np.diag(np.asarray(jacobian.T @ jacobian)))
    print(
        f"along each unknown, +-{HALF_WIDTH:g} conditional sd, {args.points} points; deviation from a quartic"
    )
    print(f"{'unknown':<24} {'stop':<14} {'max dev':>9} {'rms dev':>9} {'max slope jump':>15}")
    curves = {}
    for axis, name in enumerate(located.names):
        for label, problem in (("at step end", at_step_end), ("located", located)):
            values = objective_along(problem, theta, axis, conditional_sd[axis], offsets)
            rough = roughness(offsets, values)
            curves[name, label] = rough["deviation"]
            print(
                f"{name:<24} {label:<14} {rough['max_deviation']:9.2e} {rough['rms_deviation']:9.2e}"
                f" {rough['max_slope_jump']:15.2e}"
            )

    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        speeds = [name for name in located.names if name.startswith("speed.")]
        figure, axes = plt.subplots(len(speeds), 1, figsize=(7, 2.6 * len(speeds)), sharex=True)
        for ax, name in zip(np.atleast_1d(axes), speeds, strict=True):
            for label in ("at step end", "located"):
                ax.plot(offsets, curves[name, label], lw=0.8, label=f"stop {label}")
            ax.set_ylabel("objective - quartic")
            ax.set_title(f"along {name} through the optimum", fontsize=9)
            ax.legend(fontsize=8)
        np.atleast_1d(axes)[-1].set_xlabel("offset from the optimum [conditional sd of the unknown]")
        figure.tight_layout()
        figure.savefig(args.plot, dpi=120)
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
