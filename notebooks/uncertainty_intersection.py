# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # How sure is the reconstruction? Laplace, Monte Carlo and the posterior of the intersection case
#
# `cases/intersection_honda_crownvic.toml` is the 50 mph intersection collision of SAE 2020-01-0639
# (seed 002): a 1991 Honda Accord and a 1988 Ford Crown Victoria, whose impact speeds invrecon recovers
# from their rest positions and headings and their crush profiles (docs/inverse.md). `invrecon solve`
# gives each impact speed with a 95 % interval from the Laplace approximation: the Gauss-Newton
# curvature `J^T J` of the objective at the optimum, carried to delta-V, PDOF and EES by the delta
# method. That interval is exact for a model linear in its unknowns with normal errors, and an
# approximation otherwise. This notebook checks it two ways:
#
# 1. **the sampling distribution** (`invrecon sweep CASE`): the evidence drawn again within its stated
#    uncertainty (rest x, y, heading; the crush energy; the priors as pseudo-observations), the case
#    re-solved for each draw from the estimate, and the spread of the answers;
# 2. **the Bayesian posterior** (`invrecon posterior CASE`): the log posterior the solve minimises,
#    sampled by importance sampling from the Laplace approximation with Pareto-smoothed weights
#    (docs/posterior.md);
#
# then puts the three intervals side by side, and draws the rest positions that the posterior's
# draws predict on the scale diagram of the reconstruction.

# %%
import os
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, display

import invrecon
from invrecon.case import load_case
from invrecon.config import enable_float64
from invrecon.inverse import build_problem, solve_problem
from invrecon.report.fit import solution_fit, solution_theta
from invrecon.report.solve_diagram import draw_solution
from invrecon.report.units import US
from invrecon.uncertainty.plots import plot_impact_quantities
from invrecon.uncertainty.posterior import sample_posterior
from invrecon.uncertainty.sampling import sampling_distribution
from invrecon.units import MPH

enable_float64()


def repository_root() -> Path:
    """The invrecon checkout: the working directory or a folder above it (Jupyter starts a notebook in
    notebooks/), else the checkout the package is installed from (an editable install)."""
    here = Path.cwd().resolve()
    for folder in (here, *here.parents, Path(invrecon.__file__).resolve().parents[1]):
        if (folder / "cases").is_dir() and (folder / "data").is_dir():
            return folder
    raise FileNotFoundError(f"no invrecon checkout (with cases/ and data/) at or above {here}")


ROOT = repository_root()

# %% tags=["parameters"]
SIZE = os.environ.get("INVRECON_NOTEBOOK_SIZE", "full")  # "small" (the test suite) or "full"
FIGURES = Path(os.environ.get("INVRECON_NOTEBOOK_FIGURES", ROOT / "notebooks" / "figures"))
# Re-solves of the sampling distribution, posterior draws, and draws whose rest positions are drawn.
RESOLVES = {"small": 4, "full": 200}[SIZE]
POSTERIOR_DRAWS = {"small": 400, "full": 4000}[SIZE]
PREDICTED_RESTS = {"small": 32, "full": 1000}[SIZE]

# %%
FIGURES.mkdir(parents=True, exist_ok=True)


def show(figure, name: str) -> None:
    """Save a figure as FIGURES/name.png and show that file inline."""
    path = FIGURES / f"{name}.png"
    figure.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(figure)
    display(Image(filename=str(path)))


def show_file(path: Path) -> None:
    """Show a figure a library function wrote."""
    display(Image(filename=str(path)))


# %% [markdown]
# ## 1. The solve and its Laplace intervals
#
# Two Levenberg-Marquardt starts from the CRASH3 closed-form estimate, the rest positions simulated by
# the planar 3-DOF tire model; the intervals are the optimum +- 1.96 sd of `(J^T J)^-1`.

# %%
case = load_case(ROOT / "cases" / "intersection_honda_crownvic.toml")
problem = build_problem(case)
began = time.perf_counter()
result = solve_problem(problem)
print(f"{result.message}; {time.perf_counter() - began:.1f} s (the first call compiles)")
for vid, vehicle in result.vehicles.items():
    e = vehicle.impact_speed
    print(f"{vid:>15}: impact speed {e.value / MPH:.1f} mph [{e.lo / MPH:.1f}, {e.hi / MPH:.1f}]")

# %% [markdown]
# ## 2. The sampling distribution: the case re-solved for draws of its evidence
#
# Each draw perturbs every measurement by its stated sd (`rest x_sd`, `y_sd`, `heading_sd`; one
# relative error of `crush_energy_sd` on the profiles' energy) and each prior centre by its spread,
# then re-solves from the estimate. All the draws of a chunk are one `vmap`ped solve; the chunks are
# shared between the cores.

# %%
began = time.perf_counter()
resolved = sampling_distribution(problem, RESOLVES, seed=1, result=result)
print(
    f"{int(resolved.converged.sum())} of {resolved.samples} re-solves converged in "
    f"{time.perf_counter() - began:.1f} s; correlation of the impact speeds "
    f"{resolved.speed_correlation():.3f}"
)

# %% [markdown]
# ## 3. The posterior
#
# Importance sampling from a Student-t about the Laplace approximation, in log coordinates for the
# positive unknowns; the Pareto k-hat says whether the weights can be trusted (below 0.7), and a poor
# one hands over to NUTS.

# %%
began = time.perf_counter()
posterior = sample_posterior(problem, "importance", POSTERIOR_DRAWS, seed=2, result=result)
d = posterior.draws.diagnostics
print(
    f"{posterior.method}: k-hat {d['pareto_k']:.2f}, ESS {posterior.draws.ess:.0f} of {POSTERIOR_DRAWS} "
    f"draws, {time.perf_counter() - began:.1f} s"
)
for warning in posterior.warnings:
    print("warning:", warning)

# %% [markdown]
# ## 4. Side by side
#
# The 95 % intervals of each vehicle's impact speed, delta-V and PDOF: Laplace (delta method), the
# 2.5 and 97.5 % quantiles of the re-solves, and the posterior's. Where the model is close to linear at
# the scale of the errors the three agree; the ratio of widths says by how much they do not.

# %%
QUANTITIES = (("impact_speed", "impact speed", "mph"), ("delta_v", "delta-V", "mph"), ("pdof", "PDOF", "deg"))


def display_value(value: float, unit: str) -> float:
    return np.degrees(value) if unit == "deg" else value / MPH


header = f"{'vehicle':>15} {'quantity':>19} {'Laplace':>17} {'re-solved':>17} {'posterior':>17}  widths"
print(header)
resolved_summary = resolved.summary()
for vid in result.vehicles:
    for key, title, unit in QUANTITIES:
        laplace = posterior.laplace[vid][key]
        mc = resolved_summary[vid][key]
        post = posterior.vehicles[vid][key]
        intervals = [(laplace.lo, laplace.hi), (mc["q025"], mc["q975"]), (post.lo, post.hi)]
        if any(lo is None for lo, _ in intervals):
            continue
        shown = [f"[{display_value(lo, unit):6.1f}, {display_value(hi, unit):6.1f}]" for lo, hi in intervals]
        width = laplace.hi - laplace.lo
        ratios = ", ".join(f"{(hi - lo) / width:.2f}" for lo, hi in intervals[1:])
        label = f"{title} ({unit})"
        print(f"{vid:>15} {label:>19} {shown[0]:>17} {shown[1]:>17} {shown[2]:>17}  {ratios}")

# %% [markdown]
# The histograms: the re-solves (first figure) and the weighted posterior draws (second), each with the
# Laplace normal and its interval (black) and the sample's own 2.5 and 97.5 % quantiles (red).

# %%
kept = int(resolved.converged.sum())
equal = np.full(kept, 1.0 / kept)
show_file(
    plot_impact_quantities(
        resolved.values, resolved.laplace, equal, FIGURES / "resolved.png", US, "re-solved"
    )
)
weights = posterior.draws.weights
show_file(
    plot_impact_quantities(
        posterior.values, posterior.laplace, weights, FIGURES / "posterior.png", US, "posterior"
    )
)

# %% [markdown]
# ## 5. The rest positions the posterior predicts, on the scale diagram
#
# Draws resampled by their weights and simulated to rest by the forward chain that draws the
# diagram (`invrecon.report.fit.solution_fit`, compiled once): the cloud of predicted rest positions
# of each car beside the measured one and its 95 % ellipse.

# %%
rng = np.random.default_rng(3)
weights = posterior.draws.weights
picked = rng.choice(len(weights), size=PREDICTED_RESTS, p=weights)
fit = solution_fit(problem, solution_theta(problem, result))
rests = np.stack([solution_fit(problem, theta).prediction.rest for theta in posterior.draws.theta[picked]])
figure, axes = plt.subplots(figsize=(8, 8))
draw_solution(axes, problem, result, fit, US)
foot = US.unit("length").size
for i, vid in enumerate(problem.vehicle_ids):
    axes.scatter(
        rests[:, i, 0] / foot, rests[:, i, 1] / foot, s=3, alpha=0.3, label=f"{vid}: posterior rests"
    )
    spread = rests[:, i, :2].std(axis=0)
    print(f"{vid:>15}: predicted rest x, y sd {spread[0] / foot:.2f}, {spread[1] / foot:.2f} ft")
axes.legend(fontsize=7, loc="best")
axes.set_title("the reconstruction, with the rest positions of the posterior draws", fontsize=9)
show(figure, "posterior_rests")
