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
# # The seed 002 design of experiments on invrecon's spin-out model
#
# SAE 2020-01-0639 (Brach et al., "Sensitivity Analysis of Various Vehicle Dynamic Simulation Software
# Packages Using Design of Experiments"; seed 002) runs one post-impact spin-out, a 1991 Honda Accord
# leaving a 50 mph intersection collision with its left rear wheel locked, through a 32-trial two-level
# design of 11 factors (its Table 1) in four simulation programs, and finds the tire-road drag the most
# significant factor for the rest position and the rotation in all four.
#
# This notebook repeats that study on invrecon's own model, with the library that `invrecon doe` runs
# (docs/sensitivity.md):
#
# 1. the case `cases/sae_2020_0639_accord_nominal.toml` and the factors
#    `cases/sae_2020_0639_doe_factors.toml` (each factor a case field at a low and a high level);
# 2. the design `data/doe/doe_2020-01-0639_design_corrected.csv` and the design as the paper prints it,
#    their defining relations, resolution and aliases, computed from the columns;
# 3. every trial simulated to rest in one `vmap`ped batch, the effects and ANOVA p-values of each response
#    (rest x and y of the CG, and the rotation), the main-effects and interaction plots;
# 4. the JAX gradient sensitivities at the case beside the effects, and where they disagree, why;
# 5. the comparison with the paper that docs/sensitivity.md states.

# %%
import dataclasses
import os
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, display

import invrecon
from invrecon.case import load_case
from invrecon.uncertainty.doe import ALPHA, alias_structure, analyse_response, read_design
from invrecon.uncertainty.factors import case_at, case_data, read_factors
from invrecon.uncertainty.plots import plot_effects
from invrecon.uncertainty.spin_out import RESPONSES, batched_responses, spin_out_study, vehicle_index
from invrecon.units import FOOT
from invrecon.workflows.inputs import (
    initial_state,
    scene_from_case,
    settings_from_case,
    vehicle_model,
    wheel_conditions,
)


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
# Friction values of the one-factor sweep, in batches of the design's 32 trials (one compiled batch).
SWEEP_BATCHES = {"small": 1, "full": 4}[SIZE]

# %%
FIGURES.mkdir(parents=True, exist_ok=True)


def show(figure, name: str) -> None:
    """Save a figure as FIGURES/name.png and show that file inline."""
    path = FIGURES / f"{name}.png"
    figure.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(figure)
    display(Image(filename=str(path)))


UNITS = {"rest_x_m": "m", "rest_y_m": "m", "rotation_deg": "deg"}
TITLES = {"rest_x_m": "rest x", "rest_y_m": "rest y", "rotation_deg": "rotation"}

# %% [markdown]
# ## 1. The case and the factors
#
# The nominal run is EDSMAC4's listing of the paper's Appendix C: the Accord separates at 59.04 ft/s
# forward, 18.17 ft/s to the right and -436.43 deg/s (clockwise), heading -90 deg, on a friction of 0.70,
# its left rear wheel locked. Each factor of Table 1 names the case field it sets and its two levels in
# case-file units; every trial's case is validated by the case schema.

# %%
case = load_case(ROOT / "cases" / "sae_2020_0639_accord_nominal.toml")
factors = read_factors(ROOT / "cases" / "sae_2020_0639_doe_factors.toml")
spec = case.vehicles[vehicle_index(case, None)]
print(f"{case.name}: vehicle {spec.id!r} ({spec.name})")
print(f"\n{'factor':15} {'low':>16} {'high':>16}  field")
for factor in factors:
    low = "absent" if factor.low is None else str(factor.low)
    high = "a table" if factor.is_table else str(factor.high)
    print(f"{factor.name:15} {low:>16} {high:>16}  {', '.join(factor.fields)}")

# %% [markdown]
# ## 2. The designs: defining relation, resolution and aliases
#
# A word of the defining relation is a set of factors whose product column is constant over the trials;
# `alias_structure` finds them all as the null space over GF(2) of the design's bit columns (docs/
# sensitivity.md, "Designs"), so a design read from a file is checked, not trusted. The resolution is
# the length of the shortest word: in a resolution IV design main effects are aliased with three-factor
# interactions and higher, and two-factor interactions with each other in alias chains.

# %%
corrected = read_design(ROOT / "data" / "doe" / "doe_2020-01-0639_design_corrected.csv")
printed = read_design(ROOT / "data" / "doe" / "doe_2020-01-0639_design_as_printed.csv")
structures = {"corrected": alias_structure(corrected), "as printed": alias_structure(printed)}
names = corrected.factors
for title, structure in structures.items():
    lengths = np.bincount([len(w.factors) for w in structure.words])
    counts = ", ".join(f"{n} of length {k}" for k, n in enumerate(lengths) if n)
    print(
        f"{title}: {corrected.runs} trials, resolution {structure.resolution}, "
        f"{'orthogonal' if structure.orthogonal else 'NOT orthogonal'}, "
        f"{len(structure.words)} words ({counts})"
    )

structure = structures["corrected"]
print("\nthe shortest words of the corrected design (I = ...):")
for word in structure.words:
    if len(word.factors) == structure.resolution:
        print(f"  I = {word.name(names)}")
print("\nthe three-factor aliases of each main effect (corrected design):")
for factor in names:
    aliases = structure.aliases[factor]
    print(f"  {factor:14} {len(aliases):2d}: {', '.join(aliases[:3])}{', ...' if len(aliases) > 3 else ''}")
print(f"\n{len(structure.chains)} two-factor interaction alias chains:")
for chain, members in structure.chains.items():
    print(f"  {chain:28} = {' = '.join(members[1:])}")

# %% [markdown]
# The design as printed differs in one cell. Its `steer_angle` column no longer balances, so the columns
# are not orthogonal (the effects become correlated least-squares estimates), and no word contains the
# steering any more.

# %%
differ = np.argwhere(corrected.matrix != printed.matrix)
for trial, column in differ:
    print(
        f"trial {trial + 1}, {names[column]}: printed {printed.matrix[trial, column]:+.0f}, "
        f"corrected {corrected.matrix[trial, column]:+.0f}"
    )
sums = printed.matrix.sum(axis=0)
print("column sums of the printed design:", {n: int(s) for n, s in zip(names, sums, strict=True) if s})
gram = printed.matrix.T @ printed.matrix
pairs = np.argwhere(np.triu(gram, 1) != 0)
off = [(names[i], names[j], int(gram[i, j])) for i, j in pairs]
print("non-zero X^T X off the diagonal:", off)
words = structures["as printed"].words
steer = names.index("steer_angle")
print(f"words of the printed design that contain steer_angle: {sum(steer in w.factors for w in words)}")

figure, axes = plt.subplots(1, 2, figsize=(12, 6.5), sharey=True)
for ax, (title, design) in zip(axes, (("corrected", corrected), ("as printed", printed)), strict=True):
    ax.imshow(design.matrix, cmap="coolwarm", vmin=-1.5, vmax=1.5, aspect="auto")
    ax.set_xticks(range(len(names)), names, rotation=60, ha="right", fontsize=8)
    ax.set_title(f"{title}: red +1, blue -1", fontsize=10)
    for trial, column in differ:
        ax.add_patch(plt.Rectangle((column - 0.5, trial - 0.5), 1, 1, fill=False, ec="k", lw=2))
axes[0].set_yticks(range(0, corrected.runs, 4), range(1, corrected.runs + 1, 4))
axes[0].set_ylabel("trial")
show(figure, "doe_designs")

# %% [markdown]
# ## 3. The study: every trial to rest, effects and p-values
#
# `spin_out_study` builds the 32 trial cases, stacks their model pytrees and simulates them to rest with
# `rest_state_forward` (10 ms RK4, EDSMAC4's stop criteria) under `jax.vmap`, compiled once; then the
# forward-mode derivative of the same batch at the case (the gradient sensitivities, section 4). The
# responses are the rest x and y of the CG [m] and the rotation, rest heading less separation heading
# [deg] (the paper's Table 3).
#
# The ANOVA is an ordinary least-squares fit of the 11 main-effect columns and the 15 interaction chains:
# 27 columns for 32 trials, 5 residual degrees of freedom. The effect of a factor is the mean response
# at its high level less the mean at its low level; an effect is significant when p < 0.05 (seed 002).

# %%
start = time.perf_counter()
study = spin_out_study(case, factors, corrected)
print(f"study of {corrected.runs} trials with the gradients: {time.perf_counter() - start:.1f} s (compiling)")
print(f"trials that came to rest: {int(study.stopped.sum())} of {corrected.runs}")
rest_x, rest_y = study.nominal["rest_x_m"], study.nominal["rest_y_m"]
rotation = study.nominal["rotation_deg"]
heading = float(np.degrees(spec.separation.heading)) + rotation
print(
    f"the case itself: rest ({rest_x / FOOT:.2f}, {rest_y / FOOT:.2f}) ft = ({rest_x:.2f}, {rest_y:.2f}) m, "
    f"heading {heading:.1f} deg (rotation {rotation:.1f} deg)"
)
for published in spec.published_rest:
    shown = "" if published.heading is None else f", heading {np.degrees(published.heading):.1f} deg"
    print(f"  {published.source}: ({published.x / FOOT:.1f}, {published.y / FOOT:.1f}) ft{shown}")


# %%
def stars(p: float) -> str:
    return " *" if p < ALPHA else "  "


for name in RESPONSES:
    analysis = study.analyses[name]
    unit = UNITS[name]
    model = "interactions pooled" if analysis.pooled else "with the interaction chains"
    print(
        f"{TITLES[name]} [{unit}]: mean {analysis.mean:.2f}, {analysis.residual_dof} residual dof ({model}); "
        f"most significant: {analysis.most_significant}"
    )
    print(f"  {'factor':15} {'effect':>9}   {'p':>8} {'gradient':>9}")
    for factor in names:
        p = analysis.p_values[factor]
        print(
            f"  {factor:15} {analysis.effects[factor]:9.3f}{stars(p)} {p:8.2g} "
            f"{study.gradient_effects[name][factor]:9.3f}"
        )
    largest = sorted(analysis.interactions, key=lambda c: -abs(analysis.interactions[c]))[:3]
    print("  largest interaction chains:")
    for chain in largest:
        p = analysis.interaction_p_values.get(chain, float("nan"))
        print(f"  {chain:28} {analysis.interactions[chain]:9.3f}{stars(p)} {p:8.2g}")
    print()
print(f"* p < {ALPHA}; gradient: 2 dR/dx at the case, the change from low to high of the linearised model")

# %% [markdown]
# The main-effects plot (`invrecon.uncertainty.plots.plot_effects`, as `invrecon doe --plot` draws it):
# each factor's mean response at its low and high level, red where p < 0.05, the gradient sensitivity
# dashed through the grand mean with the same slope; on the right the interaction plot of the largest
# interaction chain of each response.

# %%
path = plot_effects(
    corrected,
    study.trials,
    study.analyses,
    FIGURES / "doe_effects.png",
    study.gradient_effects,
    {name: (f"{TITLES[name]} [{UNITS[name]}]", 1.0) for name in RESPONSES},
)
display(Image(filename=str(path)))

# %% [markdown]
# ## 4. Effects against gradients
#
# `jax.jacfwd` of the responses with respect to the coded factors, at the case, gives dR/dx_j; 2 dR/dx_j
# is the change from low to high that the model, linearised at the case, predicts. Where the effect (the
# end points of the range, averaged over the other factors) and the gradient (the slope at the centre)
# differ, the response is not linear over the factor's range.

# %%
figure, axes = plt.subplots(1, len(RESPONSES), figsize=(15, 4.8), sharey=True)
position = np.arange(len(names))
for ax, name in zip(axes, RESPONSES, strict=True):
    effects = [study.analyses[name].effects[f] for f in names]
    gradients = [study.gradient_effects[name][f] for f in names]
    ax.barh(position - 0.2, effects, height=0.4, label="DOE effect")
    ax.barh(position + 0.2, gradients, height=0.4, label="gradient 2 dR/dx")
    ax.axvline(0.0, color="0.4", lw=0.8)
    ax.set_xlabel(f"{TITLES[name]}, low to high [{UNITS[name]}]")
    ax.grid(axis="x", alpha=0.3)
axes[0].set_yticks(position, names)
axes[0].invert_yaxis()
axes[0].legend(fontsize=8)
figure.suptitle("effects of the corrected design and gradient sensitivities at the case", fontsize=11)
show(figure, "doe_effects_gradients")

# %% [markdown]
# The tire-road drag shows the difference best. The sweep below sets the friction alone over its range,
# the other factors at the case, in batches of 32 friction values through the batch already compiled for
# the 32 trials; the dashed line is the tangent that the gradient gives at 0.70. Rest x, the small
# coordinate of a spiral, goes back and forth as the last turn of the spin stops at another heading: its
# end-to-end contrast and its local slope have opposite signs, and both are right. Rest y and the
# rotation bend less, and the tangent predicts their change over the range better. The DOE effect is
# another number again: it averages the contrast over the levels of the other ten factors, so the
# interactions of the friction (the chain `road_drag:angular_speed`, for one) enter it.

# %%
road_drag = next(f for f in factors if f.name == "road_drag")
index = vehicle_index(case, None)
settings = settings_from_case(case)
base = case_data(case)
frictions = np.linspace(road_drag.low, road_drag.high, 32 * SWEEP_BATCHES)


def inputs_at_friction(values: np.ndarray):
    """The model pytrees of the case at each friction, stacked on a leading axis."""
    trials = []
    for value in values:
        trial = case_at(base, {road_drag: float(value)})
        vehicle = trial.vehicles[index]
        trials.append(
            (
                vehicle_model(vehicle),
                wheel_conditions(vehicle),
                scene_from_case(trial),
                initial_state(vehicle),
            )
        )
    return jax.tree_util.tree_map(lambda *leaves: jnp.stack(leaves), *trials)


start = time.perf_counter()
sweep = np.concatenate(
    [
        np.asarray(batched_responses(*inputs_at_friction(batch), settings=settings)[0])
        for batch in np.split(frictions, SWEEP_BATCHES)
    ]
)
print(f"{frictions.size} spin-outs over the friction range: {time.perf_counter() - start:.1f} s")

half_range = (road_drag.high - road_drag.low) / 2.0
centre = (road_drag.high + road_drag.low) / 2.0
figure, axes = plt.subplots(1, len(RESPONSES), figsize=(15, 4))
for j, (ax, name) in enumerate(zip(axes, RESPONSES, strict=True)):
    slope = study.gradient_effects[name]["road_drag"] / 2.0 / half_range
    nominal = study.nominal[name]
    ax.plot(frictions, sweep[:, j], ".-", ms=3, label="the case at each friction")
    ax.plot(frictions, nominal + slope * (frictions - centre), "--", color="0.3", label="gradient at 0.70")
    ax.plot([road_drag.low, road_drag.high], sweep[[0, -1], j], "s", color="tab:red", label="end points")
    ax.set_xlabel("tire-road friction")
    ax.set_ylabel(f"{TITLES[name]} [{UNITS[name]}]")
    contrast = sweep[-1, j] - sweep[0, j]
    ax.set_title(
        f"end to end {contrast:+.2f}, gradient {2 * slope * half_range:+.2f}, "
        f"DOE effect {study.analyses[name].effects['road_drag']:+.2f}",
        fontsize=9,
    )
    ax.grid(alpha=0.3)
axes[0].legend(fontsize=8)
show(figure, "doe_friction_sweep")

# %% [markdown]
# ## 5. Against the paper
#
# docs/sensitivity.md states the comparison: the paper finds the tire-road drag the most significant
# factor for rest x, rest y and rotation in all four programs, and rest y and rotation insensitive to
# the tire stiffnesses. The significance is relative to the residual: with 5 residual degrees of freedom
# the p-values rank the factors more than they test them, so the main effects are also fitted alone,
# the interaction chains pooled into the residual (20 degrees of freedom), and the design as printed is
# analysed the same way (its unaliased interaction chains fill the runs, so they are pooled there anyway).

# %%
main_only = dataclasses.replace(structure, chains={})
study_printed = spin_out_study(case, factors, printed, gradients=False)
print(
    f"{'response':10} {'most significant':>17} {'p':>8} {'p, main effects alone':>22} {'p, as printed':>14}"
)
agree = []
for name in RESPONSES:
    analysis = study.analyses[name]
    alone = analyse_response(corrected, study.trials[name], main_only)
    as_printed = study_printed.analyses[name]
    agree.append(
        analysis.most_significant == alone.most_significant == as_printed.most_significant == "road_drag"
    )
    print(
        f"{TITLES[name]:10} {analysis.most_significant:>17} {analysis.p_values['road_drag']:8.2g} "
        f"{alone.p_values['road_drag']:22.2g} {as_printed.p_values['road_drag']:14.2g}"
        f"   ({alone.most_significant}, {as_printed.most_significant})"
    )
print(f"tire-road drag first in every response, by every analysis: {all(agree)}")
print("\ntire stiffnesses in rest y and rotation (the paper: insensitive):")
for name in ("rest_y_m", "rotation_deg"):
    analysis = study.analyses[name]
    for factor in ("lat_stiffness", "long_stiffness"):
        p = analysis.p_values[factor]
        verdict = "significant" if p < ALPHA else "not significant"
        print(
            f"  {TITLES[name]:9} {factor:15} effect {analysis.effects[factor]:8.3f}, p = {p:.2g}: {verdict}"
        )
print(
    f"\nthe printed design: {'orthogonal' if study_printed.structure.orthogonal else 'not orthogonal'}, "
    f"{study_printed.analyses['rest_y_m'].residual_dof} residual dof; its steering effects against the "
    "corrected design's:"
)
for name in RESPONSES:
    print(
        f"  {TITLES[name]:9} {study_printed.analyses[name].effects['steer_angle']:8.3f} against "
        f"{study.analyses[name].effects['steer_angle']:8.3f} {UNITS[name]}"
    )

# %% [markdown]
# In short, as docs/sensitivity.md says: the tire-road drag is first by every measure (p-value, effect
# and gradient) in all three responses, as in the paper, and the tire stiffnesses do not matter to rest y
# and rotation. The longitudinal stiffness does not enter this case in invrecon's model at all (no wheel
# has a brake slip; the locked wheel slides), so its gradient is exactly zero. Where invrecon differs from
# the paper, the moving of the rest when the left rear wheel is freed (about twice VCRware's 15 ft), is
# measured in docs/sensitivity.md and not repeated here.
