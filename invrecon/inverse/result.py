"""Solving a case: multi-start, Laplace intervals, derived quantities, diagnostics, the Result.

The 95 % intervals come from the Laplace approximation at the optimum: the posterior covariance is
the inverse of the Gauss-Newton Hessian ``J^T J`` of the weighted residuals (the priors are residuals,
so their curvature is included), and a derived quantity ``g(theta)`` (delta-V, PDOF, EES, separation
velocities) gets ``G Sigma G^T`` with ``G = dg/dtheta`` (the delta method). Directions of the scaled
Hessian with almost no curvature are unknowns the evidence does not determine: they are named in the
warnings. Weighted residuals beyond :data:`LARGE_RESIDUAL` standard deviations mark evidence the
model cannot fit; the result then says so rather than give a confident number.
"""

from __future__ import annotations

import dataclasses
import math
import re
import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from scipy.special import chdtrc

from invrecon.case.solve import UNKNOWN_KINDS
from invrecon.config import solve_threads
from invrecon.inverse.crash3 import Crash3Estimate, crash3_estimate, crash3_estimates, turn_variants
from invrecon.inverse.export_cache import exported_call, prefetch
from invrecon.inverse.problem import (
    LARGE_RESIDUAL,
    PENALTY_RESIDUALS,
    SPEED_KIND,
    Problem,
    impact_at,
    predict,
)
from invrecon.inverse.solvers import (
    STOP_REASONS,
    LeastSquaresResult,
    least_squares_jit,
    objective_batch,
    solve_starts,
    start_objectives,
)
from invrecon.models.geometry import unrotate
from invrecon.models.impact import clock_direction
from invrecon.units import STANDARD_GRAVITY

Z95 = 1.959963984540054
"""Two-sided 95 % quantile of the standard normal."""

UNDETERMINED_CURVATURE = 1e-2
"""A scaled-Hessian eigenvalue below this (information below 1 % of a prior of the unknown's typical
size) marks a combination of unknowns the evidence does not determine."""

BOUND_TOLERANCE = 1e-6
"""An unknown within this many of its typical uncertainties (``Problem.scale``) of a bound is at it
(the search projects onto the bounds; IPOPT stops a little inside them)."""

DISTINCT_BASIN = 0.05
"""Two optima are distinct basins when an impact speed differs by more than this fraction."""

METHODS = ("optax", "casadi", "crash3")

SECONDARY_ITERATIONS = 15
"""Levenberg-Marquardt iterations at most for the starts after the first (they look for a second
basin; the first start, from the crash3 estimate, runs to convergence). A secondary start that
reaches this cap at an objective below every converged start's is run on from where it stopped, up
to ``solve.max_iterations`` in all."""

SCREEN_POINTS = 64
"""Points of the speed screening that seeds the secondary starts: a Sobol sequence over the impact
speeds' bounds (their flat priors), the other unknowns at the main start; one residual evaluation
each."""

SCREEN_SEPARATION = 0.25
"""A candidate seeds a secondary start only where some impact speed differs by more than this
fraction from the main start's and from every seed chosen before it."""

RESCUE_SCREEN = 4
"""Batches of :data:`SCREEN_POINTS` in the screening of every unknown that rescues a solve whose
converged starts all miss the evidence (:func:`_rescued`)."""

RESCUE_STARTS = 3
"""Starts, the lowest of that screening, run to convergence by the rescue."""

FITTED_START_VELOCITY_SD = 0.3
"""[m/s] The sd with which the fitted start (:func:`_separation_fitted`) takes the crash3 estimate's
separation velocity components: a weight of the start's fit, not evidence of the solve."""

FITTED_START_YAW_RATE_SD = math.radians(5.0)
"""[rad/s] The same for the crash3 estimate's separation yaw rates."""

SEED_OBJECTIVE_RATIO = 10.0
"""A candidate seeds a secondary start only where its objective is at most this many times the crash3
start's (:func:`_screened_starts`): from points that fit far worse, the narrow valleys of the rest
positions are not reached in ``SECONDARY_ITERATIONS``."""


@dataclasses.dataclass(frozen=True)
class Estimate:
    """A value with its 95 % interval (SI); ``lo``/``hi`` are None where no interval exists.

    ``sd`` is the standard deviation behind the interval (the Laplace approximation's, for the solve):
    the interval is ``value -+ Z95 * sd``, cut at the bounds the quantity cannot pass (an unknown's
    search bounds; zero for a speed, a delta-V or an EES), so it is not always symmetric.
    """

    value: float
    lo: float | None = None
    hi: float | None = None
    sd: float | None = None

    def as_dict(self, factor: float = 1.0) -> dict[str, float | None]:
        scale = lambda v: None if v is None else float(v) * factor  # noqa: E731
        return {"value": scale(self.value), "lo": scale(self.lo), "hi": scale(self.hi)}


@dataclasses.dataclass(frozen=True)
class Misfit:
    """How well the optimum fits the evidence, apart from whether the search converged.

    ``residuals`` counts the weighted residuals in use (the evidence the case gives and the priors
    that are not flat), ``degrees_of_freedom`` is that less the number of unknowns, ``chi_square``
    is ``sum(r^2) = 2 * objective`` and ``p_value`` its upper tail on those degrees of freedom (None
    without a positive count): the chance of a worse fit if the model and the stated sds were right.
    ``largest`` names the weighted residual furthest from zero [sd]. Only a residual beyond
    :data:`LARGE_RESIDUAL` sd makes the result not fit (``Result.fit_ok``).
    """

    objective: float
    residuals: int
    degrees_of_freedom: int
    chi_square: float
    p_value: float | None
    largest: str | None
    largest_value: float | None

    def as_dict(self) -> dict[str, float | int | str | None]:
        return {
            "objective": self.objective,
            "residuals": self.residuals,
            "degrees_of_freedom": self.degrees_of_freedom,
            "chi_square": self.chi_square,
            "p_value": self.p_value,
            "largest_residual": self.largest,
            "largest_residual_sd": self.largest_value,
        }


def misfit_summary(residuals: dict[str, float], unknowns: int) -> Misfit:
    """The :class:`Misfit` of the weighted residuals in use (name -> value [sd]) with ``unknowns``
    unknowns; a penalty (:data:`PENALTY_RESIDUALS`) counts only where it is not zero."""
    residuals = {n: v for n, v in residuals.items() if n not in PENALTY_RESIDUALS or v != 0.0}
    chi_square = float(sum(v * v for v in residuals.values()))
    dof = len(residuals) - unknowns
    largest = max(residuals, key=lambda n: abs(residuals[n])) if residuals else None
    return Misfit(
        objective=0.5 * chi_square,
        residuals=len(residuals),
        degrees_of_freedom=dof,
        chi_square=chi_square,
        p_value=float(chdtrc(dof, chi_square)) if dof > 0 else None,
        largest=largest,
        largest_value=None if largest is None else float(residuals[largest]),
    )


@dataclasses.dataclass(frozen=True)
class SeparationEstimate:
    """A vehicle's state at separation with 95 % intervals: speed and global velocity components
    [m/s], and yaw rate [rad/s]."""

    speed: Estimate
    velocity_x: Estimate
    velocity_y: Estimate
    yaw_rate: Estimate


@dataclasses.dataclass(frozen=True)
class VehicleResult:
    """Per-vehicle reconstruction (SI; angles in rad)."""

    vehicle_id: str
    impact_speed: Estimate
    delta_v: Estimate
    delta_v_longitudinal: Estimate
    delta_v_lateral: Estimate
    pdof: Estimate
    clock: int
    ees: Estimate | None
    separation_velocity: tuple[float, float]
    separation_yaw_rate: float
    rest_predicted: tuple[float, float, float] | None
    rest_measured: tuple[float, float, float] | None
    separation: SeparationEstimate | None = None
    """The separation state with its intervals (``separation_velocity`` and ``separation_yaw_rate``
    are its values)."""
    skid_start_speed: Estimate | None = None
    """The speed at the start of the pre-impact skid marks, where the case gives them."""


@dataclasses.dataclass(frozen=True)
class Result:
    """The reconstruction of a case."""

    method: str
    converged: bool
    message: str
    objective: float
    theta: np.ndarray
    unknowns: dict[str, Estimate]
    vehicles: dict[str, VehicleResult]
    residuals: dict[str, float]
    large_residuals: dict[str, float]
    warnings: tuple[str, ...]
    basins: tuple[tuple[float, tuple[float, ...]], ...]
    crash3: Crash3Estimate | None
    iterations: int
    evaluations: int
    """Residual-and-Jacobian evaluations of the JAX model (all starts)."""
    residual_evaluations: int
    """Evaluations of the residuals alone (rejected trials, line-search points)."""
    misfit: Misfit | None = None
    """The fit to the evidence (None for the closed form, which has no residuals)."""
    jacobian: np.ndarray | None = None
    """d r / d theta [1/SI] of the weighted residuals at ``theta``, the one the intervals took (the
    solver's at its optimum; None for the closed form)."""

    @property
    def fit_ok(self) -> bool:
        """No weighted residual beyond :data:`LARGE_RESIDUAL`."""
        return not self.large_residuals


def _derived(structure, known, evidence, theta):
    """g(theta): per vehicle speed, |dv|, dv (long, lat), pdof, EES, separation (vx, vy, r, speed)."""
    p, impact = impact_at(structure, known, theta)
    ees = jnp.sqrt(2.0 * p["stiffness"] * evidence.crush_energy / p["mass"] + 1e-18)
    return jnp.concatenate(
        [
            p["speed"],
            impact.delta_v,
            impact.delta_v_components[:, 0],
            impact.delta_v_components[:, 1],
            impact.pdof,
            ees,
            impact.post_velocity[:, 0],
            impact.post_velocity[:, 1],
            impact.post_yaw_rate,
            jnp.sqrt(jnp.sum(impact.post_velocity**2, axis=1) + 1e-18),
        ]
    )


@partial(jax.jit, static_argnums=0)
def _derived_at(structure, known, evidence, theta):
    """Derived quantities and their Jacobian in forward mode (the delta method): the impact alone, no
    spin-out."""
    values = _derived(structure, known, evidence, theta)
    return values, jax.jacfwd(_derived, argnums=3)(structure, known, evidence, theta)


@partial(jax.jit, static_argnums=0)
def _rests(structure, known, theta):
    """Each vehicle's predicted rest (2, 3) and whether it stopped (2,), at theta (IPOPT's optimum)."""
    prediction = predict(structure, known, theta)
    return prediction.rest, prediction.stopped


_DERIVED = ("speed", "delta_v", "dv_long", "dv_lat", "pdof", "ees", "vx", "vy", "yaw_rate", "separation")


def laplace_covariance(problem: Problem, jacobian: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Posterior covariance (J^T J)^-1 [SI^2] and the identifiability warnings."""
    scale = np.asarray(problem.scale)
    J = np.asarray(jacobian) * scale[None, :]
    H = J.T @ J
    w, V = np.linalg.eigh(H)
    warnings = []
    safe = np.where(w > 1e-14 * max(w.max(), 1e-300), w, np.inf)
    cov = (V / safe) @ V.T * np.outer(scale, scale)
    for value, vector in zip(w, V.T, strict=True):
        if value < UNDETERMINED_CURVATURE:
            involved = [problem.names[i] for i in np.argsort(-np.abs(vector)) if abs(vector[i]) > 0.3]
            warnings.append(
                "not identifiable: the evidence does not determine "
                + " together with ".join(involved)
                + f" (scaled Hessian eigenvalue {value:.2e}); add evidence or a prior"
            )
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    for i, unknown in enumerate(problem.unknowns):
        if unknown.prior == "normal" and sd[i] > 0.9 * unknown.spread:
            warnings.append(
                f"{unknown.name}: determined by its prior ({unknown.source}), not by the evidence"
            )
    return cov, warnings


def _estimates(values, cov, lower, upper, jacobian=None):
    """Values with 95 % intervals (the delta method through ``jacobian`` for derived quantities), each
    cut at its bounds ``lower``, ``upper`` (:class:`Estimate`).

    A derived quantity that no unknown moves (an EES from a crush profile whose stiffness is not an
    unknown) gets no interval: its uncertainty lies outside the problem, not at zero.

    The Laplace approximation is a normal about the optimum; the quantity cannot lie beyond its bounds,
    so the interval is that normal's cut there. At a bound (a standing car's speed at 0) the cut
    interval ``[0, Z95 sd]`` is the 95 % interval of the normal truncated at its centre; near one it
    holds more than 95 % of the truncated normal's mass.
    """
    values = np.asarray(values)
    moved = np.ones(len(values), bool) if jacobian is None else np.any(np.asarray(jacobian) != 0.0, axis=1)
    cov = cov if jacobian is None else jacobian @ cov @ jacobian.T
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    lo = np.maximum(values - Z95 * sd, lower)
    hi = np.minimum(values + Z95 * sd, upper)
    return [
        Estimate(float(v), float(a), float(b), float(s)) if m else Estimate(float(v))
        for v, a, b, s, m in zip(values, lo, hi, sd, moved, strict=True)
    ]


def _derived_bounds(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """The bounds of :func:`_derived`'s quantities (:data:`_DERIVED`, two vehicles each): zero below a
    speed, a delta-V, an EES and a separation speed, and an unknown impact speed's search bounds."""
    lower = np.full(2 * len(_DERIVED), -np.inf)
    upper = np.full(2 * len(_DERIVED), np.inf)
    for name in ("speed", "delta_v", "ees", "separation"):
        k = 2 * _DERIVED.index(name)
        lower[k : k + 2] = 0.0
    for j, unknown in enumerate(problem.unknowns):
        if unknown.kind == SPEED_KIND:
            lower[unknown.vehicle] = max(0.0, float(problem.lower[j]))
            upper[unknown.vehicle] = float(problem.upper[j])
    return lower, upper


def _at_bound_warnings(problem: Problem, theta: np.ndarray) -> list[str]:
    """A warning for each unknown the optimum holds at one of its bounds: the estimate is then the
    bound's, not the evidence's, and its interval is cut there."""
    warnings = []
    lower, upper, scale = (np.asarray(a, float) for a in (problem.lower, problem.upper, problem.scale))
    for j, unknown in enumerate(problem.unknowns):
        for side, bound in (("lower", lower[j]), ("upper", upper[j])):
            if np.isfinite(bound) and abs(float(theta[j]) - bound) <= BOUND_TOLERANCE * scale[j]:
                warnings.append(
                    f"{unknown.name} is at its {side} bound, {bound:.4g}{_si_unit(unknown.kind)} "
                    f"({unknown.source}): the optimum lies on it, so the estimate is the bound's and "
                    "its interval is cut there"
                )
    return warnings


def _si_unit(kind: str) -> str:
    """`` m/s`` for a speed (the bracketed unit that ends its entry of
    :data:`~invrecon.case.solve.UNKNOWN_KINDS`); none for a dimensionless kind or an entry without one."""
    found = re.search(r"\[([^\]]+)\]$", UNKNOWN_KINDS.get(kind, ""))
    return "" if found is None or found.group(1) == "-" else f" {found.group(1)}"


def solve_problem(problem: Problem, method: str = "optax") -> Result:
    """Reconstruct a problem with ``method`` (``optax``, ``casadi`` or ``crash3``).

    ``optax``: multi-start least squares (:func:`invrecon.inverse.solvers.least_squares`) from the
    crash3 estimate fitted to its separation velocities (:func:`_separation_fitted`) and a spread of
    speeds; ``casadi``: IPOPT on the same objective with JAX's exact gradient
    (:func:`invrecon.inverse.casadi_solver.solve_casadi`), from the fitted start only; ``crash3``: the
    closed-form estimate alone (no intervals).

    Where the compilation cache is on (:mod:`invrecon.config`), the compiled search and interval
    functions are read back in background threads while the crash3 estimate runs
    (:func:`invrecon.inverse.export_cache.prefetch`).
    """
    if method not in METHODS:
        raise ValueError(f"--method = {method!r}: use one of {', '.join(METHODS)}")
    loading = _prefetch(problem, method) if method != "crash3" else []
    try:
        return _solve(problem, method)
    finally:
        # A solve that ends early (an error) leaves no load running into the interpreter's exit.
        for thread in loading:
            if thread is not None:
                thread.join()


def crash3_results(problems: Sequence[Problem]) -> list[Result | ValueError]:
    """``solve_problem(problem, "crash3")`` of each of several problems, or the error it raises, with
    the trajectory options of the problems of one structure run together
    (:func:`invrecon.inverse.crash3.crash3_estimates`): the same results in less time (a batch's chunk)."""
    return [
        estimate if isinstance(estimate, ValueError) else _crash3_result(problem, estimate)
        for problem, estimate in zip(problems, crash3_estimates(problems), strict=True)
    ]


def _solve(problem: Problem, method: str) -> Result:
    estimate = None
    crash3_note = ""
    try:
        estimate = crash3_estimate(problem)
    except ValueError as err:
        if method == "crash3":
            raise
        crash3_note = f"no crash3 first estimate ({err}); started from the case's speeds"
    if method == "crash3":
        return _crash3_result(problem, estimate)

    start = np.array(problem.start, dtype=float)
    speed_slots = [i for i, u in enumerate(problem.unknowns) if u.kind == SPEED_KIND]
    crash3_start = None
    if estimate is not None:
        crash3_start = _crash3_start(problem, estimate)
        start = _separation_fitted(problem, estimate, crash3_start)
    if method == "casadi":
        return _casadi_result(problem, start, speed_slots, estimate, crash3_note)
    batch = _solve_starts(problem, estimate, start, speed_slots, problem.case.solve.starts, crash3_start)
    batch = _rescued(problem, batch)
    objectives = np.asarray(batch.objective)
    converged = np.asarray(batch.converged)
    ranked = np.where(np.isfinite(objectives), objectives, np.inf)
    order = np.argsort(ranked)
    # The lowest of the converged starts and the main start: a secondary start that did not converge
    # (at its cap, and run on) is no answer, and is reported only where no start converged.
    eligible = converged | (np.arange(len(objectives)) == 0) if converged.any() else np.ones_like(converged)
    best = int(order[np.argmax(eligible[order])])
    optimum = _Optimum(*(np.asarray(getattr(batch, field)[best]) for field in _Optimum._fields))
    ok = bool(converged[best])
    objective = float(objectives[best])
    iterations = int(batch.iterations[best])
    evaluations = (int(np.sum(batch.evaluations)), int(np.sum(batch.residual_evaluations)))
    basins = []
    for k in order:
        speeds = tuple(float(batch.theta[k][i]) for i in speed_slots)
        if not (converged[k] and np.isfinite(objectives[k])):
            continue
        if all(
            max(abs(a - b) / max(abs(b), 1e-9) for a, b in zip(speeds, other, strict=True)) > DISTINCT_BASIN
            for _, other in basins
        ):
            basins.append((float(objectives[k]), speeds))
    message = "Levenberg-Marquardt converged" if ok else "Levenberg-Marquardt did not converge"
    message += (
        f" (best of {len(objectives)} starts, {iterations} iterations: "
        f"{STOP_REASONS[int(batch.stop[best])]}, EDM {float(batch.edm[best]):.2g})"
    )
    if crash3_note:
        message += f"; {crash3_note}"
    lower_points = [
        f"start {k + 1} stopped at objective {objectives[k]:.6g} without converging "
        f"({STOP_REASONS[int(batch.stop[k])]})"
        for k in order
        if not converged[k] and objectives[k] < objective
    ]
    result = _assemble(
        problem, method, ok, message, optimum, objective, basins, estimate, iterations, evaluations
    )
    if ok and lower_points:
        result = dataclasses.replace(
            result, warnings=(*result.warnings, "below the reported optimum: " + "; ".join(lower_points))
        )
    return result


def _prefetch(problem: Problem, method: str) -> list[threading.Thread | None]:
    """Load the compiled functions the search and the intervals will call (:func:`prefetch`) in
    background threads while the crash3 estimate runs: the Levenberg-Marquardt loop (which also fits
    the main start, :func:`_separation_fitted`, gives the objectives of the turn-count seeds,
    :func:`start_objectives`, and ends with the residuals, their Jacobian and the rest states at its
    optimum), or for IPOPT its two callbacks' functions
    (:func:`invrecon.inverse.casadi_solver.model_calls`) and the rest states at a point; and the
    derived quantities with their Jacobian."""
    theta = np.asarray(problem.start, dtype=float)
    fixed = (problem.known, problem.evidence)
    bounds = (problem.lower, problem.upper, problem.scale)
    limit = np.asarray(problem.case.solve.max_iterations)
    search = (least_squares_jit, (problem.structure,), (*fixed, theta, *bounds, limit))
    derived = prefetch((_derived_at, (problem.structure,), (*fixed, theta)))
    if method != "optax":
        from invrecon.inverse.casadi_solver import model_calls

        jacobian, plain = model_calls(problem, theta)
        return [
            prefetch(search, jacobian),
            prefetch(plain, (_rests, (problem.structure,), (problem.known, theta))),
            derived,
        ]
    return [prefetch(search), derived]


def _casadi_result(problem, start, speed_slots, estimate, crash3_note) -> Result:
    """IPOPT from the fitted start (:func:`_separation_fitted`; one start: no search for another basin)."""
    from invrecon.inverse.casadi_solver import solve_casadi

    out = solve_casadi(problem, start)
    ok = bool(out.converged) and bool(np.isfinite(out.objective))
    message = (
        f"IPOPT {'converged' if ok else 'did not converge'}: {out.return_status} "
        f"({out.iterations} iterations, {out.evaluations} residual-and-Jacobian and "
        f"{out.residual_evaluations} residual evaluations; one start)"
    )
    if crash3_note:
        message += f"; {crash3_note}"
    basins = [(float(out.objective), tuple(float(out.theta[i]) for i in speed_slots))] if ok else []
    theta = np.asarray(out.theta, dtype=float)
    rest, stopped = jax.device_get(exported_call(_rests, (problem.structure,), problem.known, theta))
    return _assemble(
        problem,
        "casadi",
        ok,
        message,
        _Optimum(theta, np.asarray(out.residuals), np.asarray(out.jacobian), rest, stopped),
        out.objective,
        basins,
        estimate,
        out.iterations,
        (out.evaluations, out.residual_evaluations),
    )


def _solve_starts(
    problem: Problem,
    estimate: Crash3Estimate | None,
    start: np.ndarray,
    speed_slots: list[int],
    count: int,
    crash3_start: np.ndarray | None = None,
) -> LeastSquaresResult:
    """The main start (fitted to the crash3 estimate, :func:`_separation_fitted`) to convergence, and
    up to ``count - 1`` secondary starts (:func:`_screened_starts` about ``crash3_start``, the crash3
    speeds with the other unknowns at their priors' centres, or where there is none about ``start``)
    for at most ``SECONDARY_ITERATIONS`` iterations each.

    The main start runs in a thread of its own while the seeds are found; then the secondary starts
    run in threads of their own (:func:`solve_starts`), beside it. Where
    :func:`invrecon.config.solve_threads` is 1 (a batch's worker) they run one after the other on the
    calling thread, the same results.
    """
    limit = problem.case.solve.max_iterations
    cap = min(SECONDARY_ITERATIONS, limit)
    reference = start if crash3_start is None else crash3_start

    def secondary():
        seeds = (
            _screened_starts(problem, estimate, reference, speed_slots, count - 1) if count > 1 else start[:0]
        )
        return solve_starts(problem, seeds, [cap] * len(seeds)) if len(seeds) else None

    if solve_threads() <= 1:
        first, others = solve_starts(problem, start[None, :], [limit]), secondary()
    else:
        with ThreadPoolExecutor(max_workers=1) as pool:
            main = pool.submit(solve_starts, problem, start[None, :], [limit])
            others = secondary()
            first = main.result()
    if others is None:
        return first
    batch = jax.tree_util.tree_map(lambda a, b: np.concatenate([a, b]), first, others)
    return _run_on(problem, batch, limit - cap)


def _run_on(problem: Problem, batch: LeastSquaresResult, iterations: int) -> LeastSquaresResult:
    """The secondary starts that stopped at their cap below every converged start's objective, run
    on from where they stopped for up to ``iterations`` more iterations (``batch`` with their rows
    replaced; iterations and evaluations add up)."""
    objectives = np.asarray(batch.objective)
    converged = np.asarray(batch.converged)
    best = float(np.min(objectives[converged], initial=np.inf))
    rows = [k for k in range(1, len(objectives)) if int(batch.stop[k]) == 0 and objectives[k] < best]
    if not rows or iterations <= 0:
        return batch
    more = solve_starts(problem, np.asarray(batch.theta)[rows], [iterations] * len(rows))
    added = {"iterations", "evaluations", "residual_evaluations"}

    def merged(field: str) -> np.ndarray:
        value = np.array(getattr(batch, field))
        value[rows] = getattr(more, field) + (value[rows] if field in added else 0)
        return value

    return LeastSquaresResult(*(merged(field) for field in LeastSquaresResult._fields))


def _active_residual_map(problem: Problem, residuals) -> dict[str, float]:
    """The weighted residuals in use (:func:`active_residuals`) by name."""
    names, active = problem.residual_names(), active_residuals(problem)
    return {n: float(v) for n, v, a in zip(names, np.asarray(residuals), active, strict=True) if a}


def _large(residual_map: dict[str, float]) -> dict[str, float]:
    """The residuals beyond :data:`LARGE_RESIDUAL` sd: the evidence the optimum does not fit."""
    return {n: v for n, v in residual_map.items() if abs(v) > LARGE_RESIDUAL}


def _fits(problem: Problem, residuals: np.ndarray) -> bool:
    """No active weighted residual beyond :data:`LARGE_RESIDUAL` (as ``Result.fit_ok``)."""
    return not _large(_active_residual_map(problem, residuals))


def _rescued(problem: Problem, batch: LeastSquaresResult) -> LeastSquaresResult:
    """``batch`` with :data:`RESCUE_STARTS` more starts where none of its converged ones fits the
    evidence: the lowest of a Sobol screening of every unknown at once (the impact speeds over their
    bounds, each other unknown over its prior's 95 % range or its bounds), run to convergence.

    The crash3 speeds are the main start, and the other unknowns start at their priors' centres; where
    the crash3 estimate is far off, or the rest positions hang on an unknown far from its centre (the
    impulse ratio, above all), the searches from there end in another basin, at a point that misses
    the evidence by many sd. A case that fits is not touched.
    """
    converged = np.flatnonzero(np.asarray(batch.converged))
    residuals = np.asarray(batch.residuals)
    if any(_fits(problem, residuals[k]) for k in converged):
        return batch
    lower, upper = np.asarray(problem.lower), np.asarray(problem.upper)
    centre, spread = np.asarray(problem.evidence.prior_centre), np.asarray(problem.evidence.prior_spread)
    weighted = np.asarray(problem.evidence.prior_weight) > 0
    logged = np.asarray(problem.evidence.prior_log) > 0
    with np.errstate(over="ignore", invalid="ignore"):
        low = np.where(logged, centre * np.exp(-2.0 * spread), centre - 2.0 * spread)
        high = np.where(logged, centre * np.exp(2.0 * spread), centre + 2.0 * spread)
    low = np.clip(np.where(weighted, low, lower), lower, upper)
    high = np.clip(np.where(weighted, high, upper), lower, upper)
    for i, unknown in enumerate(problem.unknowns):
        if unknown.kind == SPEED_KIND:
            low[i], high[i] = lower[i], upper[i]
    unit = _sobol(len(lower), RESCUE_SCREEN * SCREEN_POINTS)
    points = low + unit * (high - low)
    objectives = np.concatenate([_objectives(problem, part) for part in np.split(points, RESCUE_SCREEN)])
    seeds = points[np.argsort(np.where(np.isfinite(objectives), objectives, np.inf))[:RESCUE_STARTS]]
    limit = problem.case.solve.max_iterations
    more = solve_starts(problem, seeds, [limit] * len(seeds))
    return jax.tree_util.tree_map(lambda a, b: np.concatenate([a, b]), batch, more)


def _screened_starts(
    problem: Problem, estimate: Crash3Estimate | None, start: np.ndarray, speed_slots: list[int], count: int
) -> np.ndarray:
    """Up to ``count`` seeds for the secondary starts, lowest objective first, about ``start`` (the
    crash3 speeds, the other unknowns at their priors' centres).

    First the crash3 estimates with one more or one less turn of either vehicle's rest heading
    (:func:`invrecon.inverse.crash3.turn_variants`, inside the bounds: other basins by construction);
    where those are too few, a Sobol screening of the impact speeds over their bounds (kept where some
    speed differs by more than ``SCREEN_SEPARATION`` from ``start``'s and the seeds' before it).
    Either is kept only where its objective is at most ``SEED_OBJECTIVE_RATIO`` times ``start``'s.
    """
    lower, upper = np.asarray(problem.lower), np.asarray(problem.upper)
    turned = [start]
    for _, speeds in turn_variants(problem, estimate) if estimate is not None else []:
        row = start.copy()
        for i in speed_slots:
            row[i] = speeds[problem.unknowns[i].vehicle]
        if np.all((row >= lower) & (row <= upper)):
            turned.append(row)
    objectives = start_objectives(problem, np.array(turned))
    threshold = SEED_OBJECTIVE_RATIO * objectives[0]
    chosen = [turned[k] for k in 1 + np.argsort(objectives[1:]) if objectives[k] <= threshold][:count]
    if len(chosen) == count:
        return np.array(chosen)
    unit = _sobol(len(speed_slots), SCREEN_POINTS)
    screened = np.repeat(start[None, :], SCREEN_POINTS, axis=0)
    screened[:, speed_slots] = lower[speed_slots] + unit * (upper[speed_slots] - lower[speed_slots])
    objectives = _objectives(problem, screened)
    for k in np.argsort(objectives):
        if len(chosen) >= count or not objectives[k] <= threshold:
            break
        ratios = [screened[k, speed_slots] / np.maximum(c[speed_slots], 0.1) for c in [start, *chosen]]
        if all(np.max(np.abs(ratio - 1.0)) > SCREEN_SEPARATION for ratio in ratios):
            chosen.append(screened[k])
    return np.array(chosen).reshape(-1, len(start))


def _crash3_start(problem: Problem, estimate: Crash3Estimate) -> np.ndarray:
    """The case's start with the crash3 impact speeds (each inside its bounds)."""
    start = np.array(problem.start, dtype=float)
    lower, upper = np.asarray(problem.lower), np.asarray(problem.upper)
    for i, unknown in enumerate(problem.unknowns):
        if unknown.kind == SPEED_KIND:
            start[i] = float(np.clip(estimate.impact_speed[unknown.vehicle], lower[i], upper[i]))
    return start


def _separation_fitted(problem: Problem, estimate: Crash3Estimate, start: np.ndarray) -> np.ndarray:
    """The main start of the search: ``start`` (the crash3 speeds, the other unknowns at their priors'
    centres) with every unknown fitted so that the impact gives the crash3 estimate's separation
    velocities and yaw rates, where those come from its trajectory option and the problem simulates
    spin-outs; else ``start``.

    The trajectory option finds the separation velocities whose spin-outs end at the rests (with the
    start's friction and wheels), and the linear momentum the speeds that give them; but with the
    restitution, the impulse ratio and the other unknowns at their priors' centres the impact model
    separates the vehicles otherwise, and the spin-outs from ``start`` end far from the rests
    (objectives of thousands where the optimum's is a few), from where the search can end in another
    basin. The fit is the search itself (the same compiled loop: nothing more to compile) on the
    case's evidence with the estimate's separation velocities (sd :data:`FITTED_START_VELOCITY_SD` per
    component) and yaw rates (:data:`FITTED_START_YAW_RATE_SD`) in place of the rests (a measured
    separation is kept); the spin-outs still run, but their residuals are switched off. On the first
    60 synthetic cases of seed 0 its objective is below ``start``'s in every case, and a search from
    it misses the optimum in 3 where one from ``start`` misses it in 8 (docs/inverse.md).
    """
    if estimate.separation_measured or not problem.structure.trajectories:
        return start
    evidence = problem.evidence
    moving = np.zeros(2)
    moving[[slot for slot, _ in problem.moving]] = 1.0
    replaced = {"rest_weight": np.zeros_like(np.asarray(evidence.rest_weight))}
    for name, value, default_sd in (
        ("separation_velocity", estimate.separation_velocity, FITTED_START_VELOCITY_SD),
        ("separation_yaw_rate", estimate.separation_yaw_rate, FITTED_START_YAW_RATE_SD),
    ):
        measured, weight = getattr(evidence, name), np.asarray(getattr(evidence, f"{name}_weight"), float)
        kept = weight > 0
        replaced[name] = np.where(kept.reshape(-1, *(1,) * (np.ndim(measured) - 1)), measured, value)
        replaced[f"{name}_sd"] = np.where(kept, getattr(evidence, f"{name}_sd"), default_sd)
        replaced[f"{name}_weight"] = np.where(kept, weight, moving)
    separation = dataclasses.replace(problem, evidence=dataclasses.replace(evidence, **replaced))
    fitted = np.asarray(
        solve_starts(separation, start[None, :], [problem.case.solve.max_iterations]).theta[0]
    )
    return fitted if np.all(np.isfinite(fitted)) else start


def _sobol(dimensions: int, count: int) -> np.ndarray:
    """The first ``count`` points of the unscrambled Sobol sequence in the unit cube, (count, dimensions).

    ``scipy.stats`` is imported here, on first use: importing it costs most of a second, which a
    solve whose first start fits does not pay."""
    from scipy.stats import qmc

    return qmc.Sobol(dimensions, scramble=False).random(count)


def _objectives(problem: Problem, points: np.ndarray) -> np.ndarray:
    values = exported_call(
        objective_batch,
        (problem.structure,),
        problem.known,
        problem.evidence,
        np.asarray(points, dtype=float),
    )
    return np.asarray(values)


class _Optimum(NamedTuple):
    """A solver's optimum and what the intervals and tables take there (the names of
    :class:`invrecon.inverse.solvers.LeastSquaresResult`'s fields).

    Attributes
    ----------
    theta : [SI] the unknowns.
    residuals : [-] the weighted residuals.
    jacobian : [1/SI] d r / d theta, as the solver took it: for the Levenberg-Marquardt search,
        forward differences along the spin-outs' steps where the problem simulates spin-outs
        (:func:`invrecon.inverse.solvers.difference_jacobian`, within 1e-5 of forward mode's on the
        intersection case, ``tests/test_solve.py``), else forward mode's; IPOPT's is forward mode's.
    rest : [m, m, rad] each vehicle's predicted rest (2, 3).
    stopped : whether each came to rest within the time limit (2,).
    """

    theta: np.ndarray
    residuals: np.ndarray
    jacobian: np.ndarray
    rest: np.ndarray
    stopped: np.ndarray


def _assemble(problem, method, ok, message, optimum, objective, basins, estimate, iterations, evaluations):
    theta, r, jacobian = optimum.theta, optimum.residuals, optimum.jacobian
    values, G = jax.device_get(
        exported_call(_derived_at, (problem.structure,), problem.known, problem.evidence, theta)
    )
    cov, warnings = laplace_covariance(problem, jacobian)
    derived = _estimates(np.asarray(values), cov, *_derived_bounds(problem), np.asarray(G))
    per = {name: derived[2 * k : 2 * k + 2] for k, name in enumerate(_DERIVED)}
    residual_map = _active_residual_map(problem, r)
    large = _large(residual_map)
    if large:
        message += "; the evidence does not fit: " + ", ".join(f"{n} = {v:+.1f} sd" for n, v in large.items())
    if len(basins) > 1:
        warnings.append(
            "another basin: "
            + "; ".join(
                "speeds " + ", ".join(f"{s:.2f}" for s in speeds) + f" m/s at objective {obj:.4g}"
                for obj, speeds in basins[1:]
            )
        )
    if not bool(np.all(optimum.stopped)):
        warnings.append("a vehicle did not come to rest within simulation.max_time")
    warnings.extend(_at_bound_warnings(problem, np.asarray(theta)))
    unknowns = dict(zip(problem.names, _estimates(theta, cov, problem.lower, problem.upper), strict=True))
    vehicles = {}
    for i, vid in problem.moving:
        spec = problem.case.vehicle(vid)
        measured = (spec.rest.x, spec.rest.y, spec.rest.heading) if spec.rest is not None else None
        vehicles[vid] = VehicleResult(
            vehicle_id=vid,
            impact_speed=per["speed"][i],
            delta_v=per["delta_v"][i],
            delta_v_longitudinal=per["dv_long"][i],
            delta_v_lateral=per["dv_lat"][i],
            pdof=per["pdof"][i],
            clock=int(_clock_direction(per["pdof"][i].value)),
            ees=per["ees"][i] if problem.crush_available else None,
            separation_velocity=(per["vx"][i].value, per["vy"][i].value),
            separation_yaw_rate=per["yaw_rate"][i].value,
            rest_predicted=tuple(float(v) for v in optimum.rest[i]),
            rest_measured=measured,
            separation=SeparationEstimate(
                per["separation"][i], per["vx"][i], per["vy"][i], per["yaw_rate"][i]
            ),
            skid_start_speed=skid_start_speed(problem, vid, per["speed"][i]),
        )
    return Result(
        method=method,
        converged=bool(ok),
        message=message,
        objective=float(objective),
        theta=np.asarray(theta),
        unknowns=unknowns,
        vehicles=vehicles,
        residuals=residual_map,
        large_residuals=large,
        warnings=tuple(list(problem.notes) + warnings),
        basins=tuple(basins),
        crash3=estimate,
        iterations=int(iterations),
        evaluations=evaluations[0],
        residual_evaluations=evaluations[1],
        misfit=misfit_summary(residual_map, len(problem.unknowns)),
        jacobian=np.asarray(jacobian),
    )


def skid_start_speed(problem: Problem, vehicle_id: str, impact_speed: Estimate) -> Estimate | None:
    """The speed at the start of a vehicle's pre-impact skid marks, with its 95 % interval.

    ``v_0 = sqrt(v^2 + 2 f g d)`` (work-energy over the skid length d at drag factor f); the
    interval adds, by the delta method, the impact speed's uncertainty (its ``sd``) and the
    sds of d and f given with the marks. None where the case gives no skid marks.
    """
    skid = next(v.skid for v in problem.case.solve.vehicles if v.id == vehicle_id)
    if skid is None:
        return None
    v, f, d = impact_speed.value, skid.drag_factor, skid.length
    v0 = math.sqrt(v**2 + 2.0 * f * STANDARD_GRAVITY * d)
    if impact_speed.sd is None:
        return Estimate(v0)
    sd = math.hypot(
        v * impact_speed.sd, STANDARD_GRAVITY * d * skid.drag_factor_sd, STANDARD_GRAVITY * f * skid.length_sd
    )
    sd /= v0
    return Estimate(v0, max(v0 - Z95 * sd, 0.0), v0 + Z95 * sd, sd)


def active_residuals(problem: Problem) -> list[bool]:
    """Whether each residual (in the order of :meth:`Problem.residual_names`) is used: the evidence
    the case gives and the priors that are not flat."""
    e = problem.evidence
    active = [bool(w) for w in np.repeat(np.asarray(e.rest_weight), 3)]
    active.append(bool(e.crush_weight))
    active += [bool(w) for w in np.asarray(e.edr_speed_weight)]
    active += [bool(w) for w in np.asarray(e.edr_delta_v_weight)]
    active += [bool(w) for w in np.repeat(np.asarray(e.separation_velocity_weight), 2)]
    active += [bool(w) for w in np.asarray(e.separation_yaw_rate_weight)]
    active += [bool(w) for w in np.asarray(e.travel_direction_weight)]
    active.append(True)
    active += [bool(w) for w in np.asarray(e.prior_weight)]
    return active


_clock_direction = jax.jit(clock_direction)
_unrotate = jax.jit(unrotate)
# Compiled as one function each: run eagerly, each operation would be a dispatch of its own (and, in a
# new process, a compilation of its own).


def _inadmissible_speeds(problem: Problem, estimate: Crash3Estimate) -> list[str]:
    """Why the closed form's impact speeds are no answer, one line per moving vehicle whose speed is
    negative (against its approach direction; 0 is a standing vehicle) or not a number. The closed
    form knows no bounds; the full solve keeps each speed within ``solve.speed_bounds``."""
    lines = []
    for i, vid in problem.moving:
        speed = float(estimate.impact_speed[i])
        if not speed >= 0.0:
            lines.append(
                f"{vid}'s impact speed is {speed:.3g} m/s, against its approach direction (a speed is "
                "at least 0; the full solve, the default method, keeps it within solve.speed_bounds)"
            )
    return lines


def _crash3_result(problem: Problem, estimate: Crash3Estimate) -> Result:
    vehicles = {}
    headings, directions = np.asarray(problem.known.heading), np.asarray(problem.known.direction)
    energies = np.asarray(problem.evidence.crush_energy)
    for i, vid in problem.moving:
        heading, direction = float(headings[i]), float(directions[i])
        impact_velocity = estimate.impact_speed[i] * np.array([math.cos(direction), math.sin(direction)])
        change = estimate.separation_velocity[i] - impact_velocity
        longitudinal, lateral = (float(x) for x in _unrotate(heading, change))
        pdof = math.atan2(-lateral, -longitudinal)
        spec = problem.case.vehicle(vid)
        ees = None
        if problem.crush_available:
            energy = float(energies[i])
            ees = Estimate(math.sqrt(2.0 * energy / spec.mass_kg))
        vehicles[vid] = VehicleResult(
            vehicle_id=vid,
            impact_speed=Estimate(float(estimate.impact_speed[i])),
            delta_v=Estimate(float(math.hypot(longitudinal, lateral))),
            delta_v_longitudinal=Estimate(float(longitudinal)),
            delta_v_lateral=Estimate(float(lateral)),
            pdof=Estimate(pdof),
            clock=int(_clock_direction(pdof)),
            ees=ees,
            separation_velocity=tuple(float(v) for v in estimate.separation_velocity[i]),
            separation_yaw_rate=float(estimate.separation_yaw_rate[i]),
            rest_predicted=None,
            rest_measured=(spec.rest.x, spec.rest.y, spec.rest.heading) if spec.rest is not None else None,
            separation=SeparationEstimate(
                Estimate(float(np.hypot(*estimate.separation_velocity[i]))),
                Estimate(float(estimate.separation_velocity[i][0])),
                Estimate(float(estimate.separation_velocity[i][1])),
                Estimate(float(estimate.separation_yaw_rate[i])),
            ),
        )
    unknowns = {
        u.name: Estimate(float(estimate.impact_speed[u.vehicle]))
        for u in problem.unknowns
        if u.kind == SPEED_KIND
    }
    message = f"closed form: {estimate.method}"
    if estimate.condition_number is not None:
        message += f" (condition number {estimate.condition_number:.3g})"
    inadmissible = _inadmissible_speeds(problem, estimate)
    if inadmissible:
        message += "; no admissible estimate: " + "; ".join(inadmissible)
    return Result(
        method="crash3",
        converged=not inadmissible,
        message=message,
        objective=float("nan"),
        theta=np.asarray(estimate.impact_speed),
        unknowns=unknowns,
        vehicles=vehicles,
        residuals={},
        large_residuals={},
        warnings=tuple(problem.notes),
        basins=(),
        crash3=estimate,
        iterations=0,
        evaluations=0,
        residual_evaluations=0,
    )
