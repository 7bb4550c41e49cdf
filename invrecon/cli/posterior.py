"""``invrecon posterior CASE [--method importance|nuts] [--samples N] [--seed S] [--json] [--plot FILE]
[--units us|si]``: the Bayesian posterior of the solve's unknowns (docs/posterior.md).

Exit codes: 0 when the diagnostics are good; 2 bad input (the message names the field or option);
1 when the diagnostics of the sampler that gave the draws are poor (NUTS: an R-hat above 1.01, a bulk
ESS below 400 or a divergent transition; importance sampling: an ESS below 400; a k-hat above 0.7
does not exit, it hands over to NUTS) or, as ``invrecon solve``, when the evidence does not fit the
model at the optimum. The result is printed before an exit 1, the reasons on stderr.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.progress import Progress
from rich.table import Table

from invrecon.cli._common import (
    EXIT_NOT_CONVERGED,
    CaseArgument,
    JsonOption,
    UnitsOption,
    check_image,
    fail,
    finite,
    print_json,
    read_case,
    read_units,
    stderr,
    stdout,
    warn,
    writing,
)

POSTERIOR_METHODS = ("importance", "nuts")
"""The samplers (``invrecon.uncertainty.posterior.METHODS``, named here so that ``--help`` imports
no JAX; tests/test_posterior.py checks that the two agree)."""

MINIMUM_SAMPLES = 100
"""Fewer draws cannot place a 95 % interval's ends (2.5 draws beyond each)."""

_QUANTITIES = (
    ("impact_speed", "impact_speed_mps", "impact speed", "speed"),
    ("delta_v", "delta_v_mps", "delta-V", "speed"),
    ("pdof", "pdof_deg", "PDOF", "angle"),
    ("ees", "ees_mps", "EES", "speed"),
)
"""Each per-vehicle quantity: its name in the posterior, its JSON key, its title and unit kind."""

MethodOption = Annotated[
    str,
    typer.Option(
        "--method",
        help="importance (Pareto-smoothed importance sampling from the Laplace approximation, NUTS where "
        "that is poor) or nuts (NumPyro, 4 chains).",
    ),
]
SamplesOption = Annotated[
    int | None,
    typer.Option(
        "--samples",
        min=MINIMUM_SAMPLES,
        help="Posterior draws (over all chains for NUTS); default 4000 importance, 2000 NUTS.",
        show_default=False,
    ),
]
SeedOption = Annotated[int, typer.Option("--seed", min=0, help="Seed of the draws.")]
PosteriorPlotOption = Annotated[
    Path | None,
    typer.Option("--plot", help="Write the posterior histograms beside the Laplace normals (PNG, PDF, SVG)."),
]


def _scaled(value: float | None, factor: float) -> float | None:
    return None if value is None else finite(value) * factor


def _number(value: Any) -> Any:
    """A JSON-safe copy of a diagnostic: non-finite numbers become None."""
    if isinstance(value, dict):
        return {k: _number(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_number(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _summary(summary, estimate, factor: float = 1.0) -> dict[str, Any]:
    """A posterior summary with the Laplace estimate beside it, times ``factor``."""
    record = {
        "mean": finite(summary.mean) * factor,
        "sd": finite(summary.sd) * abs(factor),
        "lo": _scaled(summary.lo, factor),
        "hi": _scaled(summary.hi, factor),
        "ess": finite(summary.ess),
        "mcse": finite(summary.mcse) * abs(factor),
        "rhat": None if summary.rhat is None else finite(summary.rhat),
    }
    record["laplace"] = {
        "value": finite(estimate.value) * factor,
        "lo": _scaled(estimate.lo, factor),
        "hi": _scaled(estimate.hi, factor),
    }
    return record


def posterior_payload(posterior, seed: int) -> dict[str, Any]:
    """The JSON of a :class:`invrecon.uncertainty.posterior.Posterior` (SI, angles in degrees)."""
    degrees = math.degrees(1.0)
    vehicles = {}
    for vid, summaries in posterior.vehicles.items():
        record = {}
        for name, key, _, kind in _QUANTITIES:
            factor = degrees if kind == "angle" else 1.0
            summary = summaries.get(name)
            record[key] = None if summary is None else _summary(summary, posterior.laplace[vid][name], factor)
        vehicles[vid] = record
    result = posterior.result
    draws = posterior.draws
    return {
        "method": posterior.method,
        "requested_method": posterior.requested,
        "fallback": posterior.fallback,
        "samples": draws.diagnostics.get("draws", len(draws.theta)),
        "seed": seed,
        "ok": posterior.ok,
        "diagnostics": _number(draws.diagnostics),
        "vehicles": vehicles,
        "unknowns": {
            name: _summary(summary, result.unknowns[name]) for name, summary in posterior.unknowns.items()
        },
        "solve": {
            "converged": bool(result.converged),
            "fit_ok": result.fit_ok,
            "objective": result.objective if math.isfinite(result.objective) else None,
            "message": result.message,
        },
        "warnings": list(posterior.warnings),
    }


def _with_interval(system, kind: str, value: float, lo: float | None, hi: float | None) -> str:
    """``value [lo, hi]`` in the display unit (degrees for an angle); the value alone without ends."""

    def shown(x: float) -> str:
        return f"{math.degrees(x):.1f}" if kind == "angle" else system.number(kind, x)

    if lo is None or hi is None:
        return shown(value)
    return f"{shown(value)} [{shown(lo)}, {shown(hi)}]"


def _diagnostics_line(posterior) -> str:
    from invrecon.uncertainty.posterior import ESS_LIMIT, PARETO_K_LIMIT, RHAT_LIMIT

    d = posterior.draws.diagnostics
    if posterior.method == "importance":
        return (
            f"importance sampling: Pareto k-hat {d['pareto_k']:.2f} (limit {PARETO_K_LIMIT}), "
            f"ESS {d['ess']:.0f} of {d['draws']} draws (limit {ESS_LIMIT:.0f}), {d['seconds']:.1f} s"
        )
    return (
        f"NUTS: {d['chains']} chains x {d['draws_per_chain']} draws after {d['warmup']} warm-up, "
        f"R-hat max {d['rhat_max']:.3f} (limit {RHAT_LIMIT}), bulk ESS min {d['ess_bulk_min']:.0f} "
        f"(limit {ESS_LIMIT:.0f}), {d['divergences']} divergences, {d['leapfrog_steps']} gradient steps, "
        f"{d['seconds']:.1f} s"
    )


def posterior(
    case: CaseArgument,
    method: MethodOption = "importance",
    samples: SamplesOption = None,
    seed: SeedOption = 0,
    json_output: JsonOption = False,
    plot: PosteriorPlotOption = None,
    units: UnitsOption = "us",
) -> None:
    """The Bayesian posterior of the impact speeds, delta-V, PDOF and EES beside the Laplace intervals."""

    system = read_units(units)
    if method not in POSTERIOR_METHODS:
        raise fail(f"--method = {method!r}: use one of {', '.join(POSTERIOR_METHODS)}")
    if plot is not None:
        check_image(plot)
    spec = read_case(case)
    from invrecon.inverse import build_problem, solve_problem
    from invrecon.uncertainty.posterior import sample_posterior

    with Progress(console=stderr, transient=True, disable=not stderr.is_terminal) as bar:
        solving = bar.add_task("solve (the first run compiles)", total=None)
        tasks: dict[str, Any] = {}

        def progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                bar.update(solving, visible=False)
                label = "importance draws" if stage == "importance" else "NUTS iterations"
                tasks[stage] = bar.add_task(label, total=total)
            bar.update(tasks[stage], completed=done)

        try:
            problem = build_problem(spec)
            result = solve_problem(problem)
            found = sample_posterior(problem, method, samples, seed, result=result, progress=progress)
        except ValueError as err:
            raise fail(str(err)) from None
    if plot is not None:
        with writing(plot, "--plot"):
            _plot(found, plot, system)
    if json_output:
        print_json(posterior_payload(found, seed))
    else:
        _table(found, spec.name or case.name, system)
        if plot is not None:
            stdout.print(f"posterior histograms written to {plot}")
    for warning in (*result.warnings, *found.warnings):
        warn(warning)
    if not found.ok:
        raise fail(
            "the posterior's diagnostics are poor: " + "; ".join(found.draws.warnings), EXIT_NOT_CONVERGED
        )
    if not result.fit_ok:
        raise fail(f"the evidence does not fit the model: {result.message}", EXIT_NOT_CONVERGED)


def _table(found, title: str, system) -> None:
    name = "importance sampling" if found.method == "importance" else "NUTS"
    drawn = found.draws.diagnostics.get("draws", len(found.draws.theta))
    table = Table(title=f"Posterior ({name}, {drawn} draws): {title}")
    table.add_column("vehicle")
    table.add_column("quantity")
    for column in ("posterior mean [95 %]", "Laplace [95 %]"):
        table.add_column(column, justify="right")
    for vid, summaries in found.vehicles.items():
        for key, _, label, kind in _QUANTITIES:
            if key not in summaries:
                continue
            s, e = summaries[key], found.laplace[vid][key]
            unit = "deg" if kind == "angle" else system.label(kind)
            table.add_row(
                vid,
                f"{label} ({unit})",
                _with_interval(system, kind, s.mean, s.lo, s.hi),
                _with_interval(system, kind, e.value, e.lo, e.hi),
            )
    stdout.print(table)
    stdout.print(_diagnostics_line(found), highlight=False)
    if found.fallback:
        stdout.print(f"importance sampling fell back to NUTS: {found.fallback}", highlight=False)


def _plot(found, path, system) -> None:
    from invrecon.uncertainty.plots import plot_impact_quantities

    plot_impact_quantities(found.values, found.laplace, found.draws.weights, path, system, "posterior")
