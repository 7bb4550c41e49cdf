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
# # Crush coefficients from NHTSA barrier tests
#
# CRASH3 turns a measured crush profile into absorbed energy with two coefficients per unit width of the
# damaged face: A [N/m], the force at which residual crush begins, and B [N/m^2], its slope (seed 001,
# McHenry, "The Algorithms of CRASH", eq. 1: F = A + B C). They are fitted to full-width rigid-barrier
# tests: Campbell's line of barrier speed against residual crush, V = b0 + b1 C (seed 001, eqs. 9 to 11),
# gives A = b0 b1 Ms / L, B = b1^2 Ms / L and G = A^2 / 2B = b0^2 Ms / 2L (eqs. 12 to 14), with Ms the
# standard test mass and L the damage width.
#
# This notebook fits one vehicle from the NHTSA Vehicle Crash Test Database export shipped in
# `data/nhtsa_frontal_rigid_barrier_tests.csv` (public domain; `data/README.md` gives its source and known
# problems), with the library that `invrecon fit-crush` runs (`invrecon.data.nhtsa`,
# `invrecon.calibration.crush`; docs/crush.md):
#
# 1. read the tests, see which rows are refused and why, and pick a vehicle with several tests;
# 2. fit b0, b1 and A, B, G with their standard errors, 95 % intervals and the A-B covariance;
# 3. compare a free intercept with the forced one of seed 001 ("Forced Intercepts": b0 at the speed below
#    which no residual damage occurs, 5 mph by default), in numbers and on a plot of speed against crush;
# 4. carry the correlated uncertainty of A and B into the crush energy of one profile by Monte Carlo
#    (`invrecon.uncertainty.monte_carlo.sample_inputs`), against the linearised (delta-method) spread.

# %%
import math
import os
from collections import Counter
from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, display
from scipy.stats import t as student_t

import invrecon
from invrecon.calibration.crush import DEFAULT_FORCED_B0, fit_crush_coefficients
from invrecon.config import enable_float64
from invrecon.data import nhtsa
from invrecon.models import crush
from invrecon.uncertainty.monte_carlo import sample_inputs, summarise
from invrecon.units import INCH, KILOMETRE_PER_HOUR, MILLIMETRE, MPH, POUND_FORCE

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
VEHICLE = "1986 FORD TAURUS"  # words of the group label "YEAR MAKE MODEL", as fit-crush --vehicle takes
SAMPLES = {"small": 4_000, "full": 200_000}[SIZE]  # Monte Carlo draws of the crush coefficients
SEED = 1

# %%
FIGURES.mkdir(parents=True, exist_ok=True)


def show(figure, name: str) -> None:
    """Save a figure as FIGURES/name.png and show that file inline."""
    path = FIGURES / f"{name}.png"
    figure.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(figure)
    display(Image(filename=str(path)))


# Display units: the tables of seed 001 are in US customary units.
LB_PER_IN = POUND_FORCE / INCH
LB_PER_IN2 = POUND_FORCE / INCH**2
MPH_PER_IN = MPH / INCH

# %% [markdown]
# ## 1. The tests
#
# `read_barrier_tests` returns every usable test in SI units, each refused row with its reason, and the
# repeated-impact series: consecutive tests on one vehicle, whose crush is cumulative, so each is fitted
# with the speed that carries the cumulative energy, sqrt(sum M_j v_j^2 / M) (docs/crush.md, "Repeated
# impacts").

# %%
data = nhtsa.read_barrier_tests(ROOT / "data" / "nhtsa_frontal_rigid_barrier_tests.csv")
print(
    f"{len(data.tests)} usable tests, {len(data.rejected)} rows refused, "
    f"{len(data.series)} repeated-impact series"
)
print("refused rows by the field that refused them, with the first of each:")
kinds = Counter(row.reason.split(":")[0].split(" = ")[0] for row in data.rejected)
for kind, count in kinds.most_common():
    first = next(row for row in data.rejected if row.reason.startswith(kind))
    print(f"  {count:4d}  line {first.line} (test {first.test_no}, {first.vehicle}): {first.reason}")

groups = nhtsa.group_tests(data.tests)
print("\ngroups (model year, make, model) with four tests or more:")
for label, group in sorted(groups.items(), key=lambda item: -len(item[1])):
    if len(group) >= 4:
        speeds = ", ".join(f"{t.speed / KILOMETRE_PER_HOUR:.0f}" for t in group)
        print(f"  {label:28s} {len(group):2d} tests at {speeds} km/h")

# %% [markdown]
# The chosen vehicle (parameter `VEHICLE`) is selected as `invrecon fit-crush --vehicle` selects it. The
# 1986 Ford Taurus is one car struck five times, from 15.5 to 48.3 km/h: its cumulative crush covers 6 to
# 75 cm, a range of crush that a free intercept can be fitted to. (The damage of the 1988 Taurus series
# is only 0.7 to 0.8 m wide, half the car's width; pooled with the other Taurus tests it leaves residuals
# of 25 km/h.)

# %%
selected = nhtsa.select_groups(groups, VEHICLE)
if len(selected) != 1:
    raise ValueError(f"VEHICLE = {VEHICLE!r} matches {len(selected)} groups ({list(selected)}); name one")
label, tests = next(iter(selected.items()))
print(f"{label}: {len(tests)} tests")
print(f"{'test':>5} {'mass kg':>8} {'speed km/h':>10} {'energy speed':>12} {'width m':>8}  crush C1..Cn [mm]")
for test in tests:
    depths = " ".join(f"{d / MILLIMETRE:4.0f}" for d in test.depths)
    print(
        f"{test.test_no:>5} {test.mass:8.0f} {test.speed / KILOMETRE_PER_HOUR:10.1f} "
        f"{test.energy_speed / KILOMETRE_PER_HOUR:12.1f} {test.damage_width:8.3f}  {depths}"
    )
    for note in test.notes:
        print(f"{'':>7}{note}")

# %% [markdown]
# ## 2. The fit with a free intercept
#
# Each speed is first corrected to the group's standard mass Ms and width Ls (their means),
# y = v sqrt(M Ls / (Ms L)): the same energy per unit width (seed 001, "Forced Intercepts": "crush
# corrections for variations in test weights are required when multiple data points are used"). The
# model is the exact CRASH3 energy of each piecewise-linear profile, y = sqrt((b0 + b1 c)^2 + b1^2 s^2),
# with c the mean crush and s^2 its variance across the width (Campbell's line for a uniform profile),
# fitted by Gauss-Newton in JAX from the closed-form least squares of y on c. The standard errors are
# s^2 (J^T W J)^-1 with the residual variance on n - 2 degrees of freedom; A, B, G and cov(A, B) follow by
# the delta method. The 95 % intervals below are estimate +- t(0.975, n - 2) standard errors.

# %%
free = fit_crush_coefficients(tests, intercept="free", vehicle=label)
forced = fit_crush_coefficients(tests, intercept="forced", b0=DEFAULT_FORCED_B0, vehicle=label)

QUANTITIES = (
    # (name, attribute, key of the standard error, display unit, its size in SI, digits)
    ("b0", "b0", "b0_mps", "mph", MPH, 2),
    ("b1", "b1", "b1_per_s", "mph/in", MPH_PER_IN, 3),
    ("A", "A", "A_N_per_m", "lb/in", LB_PER_IN, 1),
    ("B", "B", "B_N_per_m2", "lb/in^2", LB_PER_IN2, 2),
    ("G", "G", "G_N", "lb", POUND_FORCE, 1),
)


def coefficient_rows(fit) -> list[tuple[str, str, str, str]]:
    """(name, value, standard error, 95 % interval) of each coefficient, in display units."""
    quantile = student_t.ppf(0.975, fit.dof) if fit.dof > 0 else math.nan
    rows = []
    for name, attribute, key, unit, size, digits in QUANTITIES:
        value, error = getattr(fit, attribute) / size, fit.stderr[key]
        if error is None:
            rows.append((f"{name} [{unit}]", f"{value:.{digits}f}", "-", "-"))
            continue
        error /= size
        interval = f"{value - quantile * error:.{digits}f} to {value + quantile * error:.{digits}f}"
        rows.append((f"{name} [{unit}]", f"{value:.{digits}f}", f"{error:.{digits}f}", interval))
    return rows


print(f"{free.vehicle}, free intercept: {free.tests} tests, {free.dof} residual degrees of freedom")
print(f"standard test mass {free.test_mass:.0f} kg, width {free.width:.3f} m\n")
print(f"{'':16} {'estimate':>10} {'std error':>10}   95 % interval")
for name, value, error, interval in coefficient_rows(free):
    print(f"{name:16} {value:>10} {error:>10}   {interval}")
print(f"\ncov(A, B) = {free.cov_ab:.4g} N^2/m^3, corr(A, B) = {free.corr_ab:.3f}")
print(
    f"closed-form start (uniform-crush line): b0 = {free.closed_form[0] / MPH:.2f} mph, "
    f"b1 = {free.closed_form[1] / MPH_PER_IN:.3f} mph/in"
)
print(f"residuals [km/h]: {np.round(free.residuals / KILOMETRE_PER_HOUR, 2)}")
for warning in free.warnings:
    print("warning:", warning)

# %% [markdown]
# A and B are not independent: both are products of the same fitted b0 and b1, so their errors are
# strongly correlated. That correlation is what section 4 carries into an energy. With the five tests of
# the 1986 Taurus, three residual degrees of freedom make the t quantile 3.2, so the intervals are wide;
# the delta-method interval of G, symmetric about the estimate, may even reach below zero, which no G can.
#
# ## 3. Free against forced intercept
#
# With few tests, or tests clustered in speed, the free intercept is an extrapolation far below the data
# (seed 001, Figure 18). Seed 001 therefore forces b0 to the speed "at which no residual damage occurs",
# near 5 mph, and fits the slope alone. With b0 fixed, A and B are both functions of b1: their correlation
# is exactly 1, and G = b0^2 Ms / 2L has no uncertainty.

# %%
rows_free, rows_forced = coefficient_rows(free), coefficient_rows(forced)
print(f"{'':16} {'free':>10} {'+-':>8} {'forced':>10} {'+-':>8}")
for (name, value, error, _), (_, value_f, error_f, _) in zip(rows_free, rows_forced, strict=True):
    print(f"{name:16} {value:>10} {error:>8} {value_f:>10} {error_f:>8}")
for fit in (free, forced):
    rms = math.sqrt(float(np.mean(fit.residuals**2))) / KILOMETRE_PER_HOUR
    print(f"{fit.intercept:>6}: corr(A, B) = {fit.corr_ab:.4f}, rms residual {rms:.2f} km/h, {fit.dof} dof")


# %% [markdown]
# The plot shows the corrected speeds against the mean crush with both lines and their 95 % confidence
# bands (from the covariance of (b0, b1), Student t quantile), the same band that `invrecon fit-crush
# --plot` draws; the right panel shows the residuals of each fit. A point of a profile with uneven crush
# may lie slightly above the line b0 + b1 c: the fitted model is the exact energy of the profile, not the
# line. The residuals of a series of repeated impacts on one car are not independent scatter: they follow
# a curve (the car stiffens or softens as it crushes), which the standard errors, computed as if they were,
# do not know about.


# %%
def band(fit, crush_grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The line b0 + b1 c on the grid [m/s] and the half-width of its 95 % confidence band [m/s]."""
    line = fit.b0 + fit.b1 * crush_grid
    design = np.stack([np.ones_like(crush_grid), crush_grid], axis=1)
    spread = np.sqrt(np.einsum("ij,jk,ik->i", design, fit.covariance_b, design))
    return line, student_t.ppf(0.975, fit.dof) * spread


grid = np.linspace(0.0, 1.1 * float(np.max(free.mean_crush)), 200)
figure, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5), gridspec_kw={"width_ratios": [1.6, 1]})
left.plot(free.mean_crush / MILLIMETRE, free.corrected_speed / KILOMETRE_PER_HOUR, "ko", label="tests")
for fit, colour in ((free, "tab:blue"), (forced, "tab:red")):
    line, half = band(fit, grid)
    text = f"{fit.intercept}: b0 = {fit.b0 / MPH:.1f} mph, b1 = {fit.b1 / MPH_PER_IN:.2f} mph/in"
    left.plot(grid / MILLIMETRE, line / KILOMETRE_PER_HOUR, color=colour, label=text)
    left.fill_between(
        grid / MILLIMETRE, (line - half) / KILOMETRE_PER_HOUR, (line + half) / KILOMETRE_PER_HOUR,
        color=colour, alpha=0.15,
    )  # fmt: skip
    residuals = fit.residuals / KILOMETRE_PER_HOUR
    right.plot(fit.mean_crush / MILLIMETRE, residuals, "o-", color=colour, label=fit.intercept)
left.set_xlim(0.0, grid[-1] / MILLIMETRE)
left.set_ylim(bottom=0.0)
left.set_xlabel("mean residual crush [mm]")
left.set_ylabel(f"barrier speed at {free.test_mass:.0f} kg, {free.width:.2f} m [km/h]")
left.set_title(f"{label}: Campbell's line, free and forced intercept (95 % bands)", fontsize=10)
left.legend(fontsize=8)
left.grid(alpha=0.3)
right.axhline(0.0, color="0.5", lw=0.8)
right.set_xlabel("mean residual crush [mm]")
right.set_ylabel("residual [km/h]")
right.set_title("residuals", fontsize=10)
right.legend(fontsize=8)
right.grid(alpha=0.3)
show(figure, "crush_fit_free_forced")

# %% [markdown]
# ## 4. The uncertainty of A and B in a crush energy
#
# The profile is that of the test with the median crush. Its CRASH3 energy is
# E = A alpha + B beta + G L with G = A^2 / 2B (seed 001, eqs. 2 to 5; `invrecon.models.crush.crush_energy`),
# and its energy-equivalent speed EES = sqrt(2 E / M) (eq. 7). The test itself says what the energy should
# be: the kinetic energy 1/2 M v^2 of the (cumulative) energy speed.
#
# The Monte Carlo draws (A, B) as a bivariate normal with the fitted standard errors and correlation
# (`sample_inputs`, a Gaussian copula z = L u with L L^T = R), and, to see what the correlation does, once
# more with the correlation left out. Beside them: the linearised spread g^T Sigma g with g = dE/d(A, B)
# from `jax.grad`, and draws of (b0, b1) from their own covariance mapped through eqs. 12 to 14 (which
# checks the normal approximation of A and B).

# %%
profile_test = sorted(tests, key=lambda t: float(np.mean(t.depths)))[len(tests) // 2]
depths = jnp.asarray(profile_test.depths)
width = profile_test.damage_width
absorbed = 0.5 * profile_test.mass * profile_test.energy_speed**2


def energy(A, B):
    """CRASH3 energy of the profile [J] with G = A^2 / 2B."""
    return crush.crush_energy(depths, width, A, B)


energies = jax.jit(jax.vmap(energy))
gradient = jax.grad(energy, argnums=(0, 1))
print(
    f"profile: test {profile_test.test_no}, width {width:.3f} m, mean crush "
    f"{float(np.mean(profile_test.depths)) / MILLIMETRE:.0f} mm; it absorbed {absorbed / 1e3:.1f} kJ "
    f"(energy speed {profile_test.energy_speed / KILOMETRE_PER_HOUR:.1f} km/h)"
)

rng = np.random.default_rng(SEED)
se = np.array([free.stderr["A_N_per_m"], free.stderr["B_N_per_m2"]])
rho = free.corr_ab
draws = {
    "correlated A, B": sample_inputs(
        rng, SAMPLES, [free.A, free.B], se, correlation=np.array([[1.0, rho], [rho, 1.0]])
    ),
    "independent A, B": sample_inputs(rng, SAMPLES, [free.A, free.B], se),
}
se_b = np.sqrt(np.diag(free.covariance_b))
b_draws = sample_inputs(
    rng, SAMPLES, [free.b0, free.b1], se_b, correlation=free.covariance_b / np.outer(se_b, se_b)
)
A_b, B_b, _ = crush.coefficients_from_campbell(b_draws[:, 0], b_draws[:, 1], free.test_mass, free.width)
draws["(b0, b1) through eqs. 12-14"] = np.stack([np.asarray(A_b), np.asarray(B_b)], axis=1)

nominal = float(energy(free.A, free.B))
g = np.array([float(v) for v in gradient(free.A, free.B)])
covariance_ab = np.array([[se[0] ** 2, free.cov_ab], [free.cov_ab, se[1] ** 2]])
linear_sd = math.sqrt(g @ covariance_ab @ g)
linear_sd_independent = math.sqrt(g @ np.diag(se**2) @ g)

results = {
    name: np.asarray(energies(jnp.asarray(x[:, 0]), jnp.asarray(x[:, 1]))) for name, x in draws.items()
}
ees = crush.energy_equivalent_speed(nominal, profile_test.mass) / KILOMETRE_PER_HOUR
print(f"\n{SAMPLES} draws; free-intercept fit: E = {nominal / 1e3:.1f} kJ, EES {ees:.1f} km/h")
print(f"{'':30} {'mean kJ':>8} {'sd kJ':>7} {'2.5 %':>7} {'97.5 %':>7}")
for name, values in results.items():
    s = summarise(values / 1e3)
    print(f"{name:30} {s['mean']:8.1f} {s['sd']:7.1f} {s['q025']:7.1f} {s['q975']:7.1f}")
print(f"{'linearised, correlated':30} {nominal / 1e3:8.1f} {linear_sd / 1e3:7.1f}")
print(f"{'linearised, independent':30} {nominal / 1e3:8.1f} {linear_sd_independent / 1e3:7.1f}")

# %% [markdown]
# With the forced intercept the correlation of A and B is 1: the 2 x 2 correlation matrix has rank one,
# which `sample_inputs` refuses (a singular matrix has no Cholesky factor). The forced fit has one
# uncertain parameter, b1, so it is drawn alone and A, B, G follow from eqs. 12 to 14.

# %%
b1_draws = sample_inputs(rng, SAMPLES, [forced.b1], [forced.stderr["b1_per_s"]])[:, 0]
A_f, B_f, _ = crush.coefficients_from_campbell(forced.b0, b1_draws, forced.test_mass, forced.width)
results["forced: b1 alone"] = np.asarray(energies(jnp.asarray(A_f), jnp.asarray(B_f)))
forced_nominal = float(energy(forced.A, forced.B))
s = summarise(results["forced: b1 alone"] / 1e3)
print(
    f"forced intercept: E = {forced_nominal / 1e3:.1f} kJ; draws: mean {s['mean']:.1f} kJ, "
    f"sd {s['sd']:.1f} kJ, 95 % {s['q025']:.1f} to {s['q975']:.1f} kJ"
)

# %%
figure, (left, right) = plt.subplots(1, 2, figsize=(12, 4.2))
shown = np.random.default_rng(0).choice(SAMPLES, size=min(SAMPLES, 3000), replace=False)
for name, colour in (("independent A, B", "tab:orange"), ("correlated A, B", "tab:blue")):
    x = draws[name][shown]
    left.scatter(x[:, 0] / LB_PER_IN, x[:, 1] / LB_PER_IN2, s=3, alpha=0.3, color=colour, label=name)
left.plot(free.A / LB_PER_IN, free.B / LB_PER_IN2, "k+", ms=10, label="fit")
left.set_xlabel("A [lb/in]")
left.set_ylabel("B [lb/in^2]")
left.set_title(f"draws of the free-intercept coefficients (corr {rho:.2f})", fontsize=10)
legend = left.legend(fontsize=8)
for handle in legend.legend_handles[:2]:
    handle.set_sizes([20.0])
bins = np.linspace(
    min(np.quantile(v, 0.001) for v in results.values()) / 1e3,
    max(np.quantile(v, 0.999) for v in results.values()) / 1e3,
    80,
)
for name, values in results.items():
    right.hist(values / 1e3, bins=bins, histtype="step", density=True, lw=1.4, label=name)
right.axvline(absorbed / 1e3, color="k", ls="--", lw=1, label=f"test {profile_test.test_no}: 1/2 M v^2")
right.set_xlabel(f"crush energy of test {profile_test.test_no}'s profile [kJ]")
right.set_ylabel("density")
right.set_title("the energy under each reading of the uncertainty", fontsize=10)
right.legend(fontsize=7)
show(figure, "crush_energy_monte_carlo")

# %% [markdown]
# How to read these numbers:
#
# - The linearised variance of the energy is g^T Sigma g = g_A^2 var A + g_B^2 var B + 2 g_A g_B cov(A, B).
#   Both derivatives are positive (more stiffness, more energy), so a negative correlation of A and B
#   narrows the energy's spread and a positive one widens it; leaving the correlation out gets it wrong in
#   the other direction.
# - Drawing A and B as a bivariate normal is itself the delta method's approximation; drawing (b0, b1),
#   the fitted parameters, and mapping them through eqs. 12 to 14 is the reference. With G = A^2 / 2B
#   nonlinear in A and B, the two differ most when B is uncertain by tens of percent.
# - The free and forced lines cross at one crush: there the two fits give the same energy for a uniform
#   profile; below it the forced line (smaller b0, steeper slope) gives less, and the free intercept is an
#   extrapolation wherever the crush is below the tests'.

# %%
spread = {name: summarise(values)["sd"] for name, values in results.items()}
change = spread["independent A, B"] / spread["correlated A, B"] - 1.0
cross = 2.0 * g[0] * g[1] * free.cov_ab
print(f"dE/dA = {g[0]:.4f} m^2, dE/dB = {g[1]:.5f} m^3; 2 g_A g_B cov(A, B) = {cross / 1e6:.1f} kJ^2")
print(
    f"leaving the correlation out {'widens' if change > 0 else 'narrows'} the energy's spread by "
    f"{abs(change):.0%} (Monte Carlo sd {spread['independent A, B'] / 1e3:.1f} against "
    f"{spread['correlated A, B'] / 1e3:.1f} kJ)"
)
reference = spread["(b0, b1) through eqs. 12-14"]
print(
    f"normal (A, B) against (b0, b1) draws: sd {spread['correlated A, B'] / 1e3:.1f} against "
    f"{reference / 1e3:.1f} kJ ({spread['correlated A, B'] / reference - 1.0:+.0%}); linearised "
    f"{linear_sd / 1e3:.1f} kJ"
)
crossing = (free.b0 - forced.b0) / (forced.b1 - free.b1)
print(
    f"the free and forced lines cross at {crossing / MILLIMETRE:.0f} mm of uniform crush; at test "
    f"{profile_test.test_no}'s profile the free fit gives {nominal / 1e3:.1f} kJ, the forced "
    f"{forced_nominal / 1e3:.1f} kJ, and the test absorbed {absorbed / 1e3:.1f} kJ"
)
