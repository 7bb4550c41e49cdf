"""``invrecon sweep CASE [--samples N] [--seed S] [--factors FACTORS.toml] [--json] [--plot FILE]``.

Without ``--factors``: the sampling distribution of the reconstruction, the case re-solved for draws
of its evidence within the stated uncertainties (:mod:`invrecon.uncertainty.sampling`), beside the
solve's Laplace intervals. With ``--factors``: the Monte Carlo of the spin-out over the factors'
ranges (:func:`invrecon.uncertainty.monte_carlo.spin_out_sweep`).

Exit codes: 0; 2 bad input (the message names the field or option); 1 when the solve of the case
does not converge or fit (there is no estimate to re-solve about), or no re-solve converges.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.progress import Progress
from rich.table import Table

from invrecon.cli._common import (
    EXIT_NOT_CONVERGED,
    CaseArgument,
    JsonOption,
    PlotOption,
    SpinOutVehicleOption,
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
from invrecon.cli._responses import plot_units, response_unit

SPIN_OUT_SAMPLES = 1000
"""Draws of a spin-out sweep (``--factors``) when ``--samples`` is not given."""

RECONSTRUCTION_SAMPLES = 200
"""Re-solves of the reconstruction when ``--samples`` is not given
(``invrecon.uncertainty.sampling.DEFAULT_SAMPLES``, named here so that ``--help`` imports no JAX)."""

_QUANTITIES = (
    ("impact_speed", "impact_speed_mps", "impact speed", "speed"),
    ("delta_v", "delta_v_mps", "delta-V", "speed"),
    ("pdof", "pdof_deg", "PDOF", "angle"),
    ("ees", "ees_mps", "EES", "speed"),
)
"""Each per-vehicle quantity of the reconstruction: its name, JSON key, title and unit kind."""


def sweep(
    case: CaseArgument,
    factors: Annotated[
        Path | None,
        typer.Option(
            "--factors",
            help="Factors file (TOML, as for doe): each input's case field, its low and high levels read "
            "as a 95 % range, its distribution, and [correlations]. Without it, the reconstruction is "
            "re-solved for draws of its evidence.",
            show_default=False,
        ),
    ] = None,
    samples: Annotated[
        int | None,
        typer.Option(
            "--samples",
            help=f"Number of draws: default {SPIN_OUT_SAMPLES} spin-outs (--factors), "
            f"{RECONSTRUCTION_SAMPLES} re-solves of the reconstruction.",
            min=2,
            show_default=False,
        ),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the draws.")] = 0,
    json_output: JsonOption = False,
    plot: PlotOption = None,
    vehicle: SpinOutVehicleOption = None,
    units: UnitsOption = "us",
) -> None:
    """Monte Carlo: the reconstruction re-solved for draws of its evidence (impact speeds, delta-V,
    PDOF, EES), or with --factors the spin-out over its inputs' uncertainty."""
    system = read_units(units)
    if plot is not None:
        check_image(plot)
    if factors is None:
        if vehicle is not None:
            raise fail("--vehicle chooses the vehicle of a spin-out sweep: give --factors with it")
        _reconstruction(case, samples or RECONSTRUCTION_SAMPLES, seed, json_output, plot, system)
        return
    samples = samples or SPIN_OUT_SAMPLES
    from invrecon.uncertainty.factors import read_correlations, read_factors
    from invrecon.uncertainty.monte_carlo import spin_out_sweep

    spec = read_case(case)
    try:
        factor_list = read_factors(factors)
        correlations = read_correlations(factors)
    except ValueError as err:
        raise fail(str(err)) from None
    tables = [f.name for f in factor_list if f.is_table]
    if tables:
        warn(f"factors {tables} set tables; they stay as in the case")
    sampled = [f for f in factor_list if not f.is_table]
    with Progress(console=stderr, transient=True, disable=not stderr.is_terminal) as bar:
        task = bar.add_task("spin-outs", total=samples)
        try:
            result = spin_out_sweep(
                spec,
                sampled,
                samples,
                seed=seed,
                correlations=correlations,
                vehicle_id=vehicle,
                progress=lambda done: bar.update(task, completed=done),
            )
        except ValueError as err:
            raise fail(str(err)) from None
    if not result.stopped.all():
        warn(f"{int((~result.stopped).sum())} of {samples} draws reached the time limit before rest")
    summary = result.summary()
    names = list(summary)
    correlation = _correlation(result.outputs)
    payload: dict[str, Any] = {
        "kind": "spin_out",
        "samples": result.samples,
        "seed": seed,
        "vehicle": result.vehicle_id,
        "inputs": list(result.factors),
        "outputs": {name: {k: finite(v) for k, v in stats.items()} for name, stats in summary.items()},
        "correlation": {
            a: {b: finite(correlation[i, j]) for j, b in enumerate(names)} for i, a in enumerate(names)
        },
        "stopped_fraction": float(result.stopped.mean()),
    }
    if plot is not None:
        from invrecon.uncertainty.plots import plot_sweep

        with writing(plot, "--plot"):
            plot_sweep(result.outputs, plot, display=plot_units(system, result.outputs))
    if json_output:
        print_json(payload)
        return
    table = Table(title=f"Monte Carlo, {result.samples} draws (seed {seed}): {spec.name or case.name}")
    for column in ("output", "mean", "sd", "2.5 %", "97.5 %"):
        table.add_column(column, justify="right")
    for name, stats in summary.items():
        title, label, size = response_unit(system, name)
        table.add_row(
            f"{title} ({label})", *(f"{stats[k] / size:.3f}" for k in ("mean", "sd", "q025", "q975"))
        )
    stdout.print(table)
    if plot is not None:
        stdout.print(f"histograms written to {plot}")


def _correlation(outputs):
    """The correlation matrix of the outputs, in their order."""
    import numpy as np

    return np.corrcoef(np.stack([np.asarray(v) for v in outputs.values()]))


def _reconstruction(
    case: Path, samples: int, seed: int, json_output: bool, plot: Path | None, system
) -> None:
    """The sampling distribution of the reconstruction: its table or JSON, and its plot."""
    import numpy as np

    spec = read_case(case)
    from invrecon.inverse import build_problem, solve_problem
    from invrecon.uncertainty.sampling import sampling_distribution

    with Progress(console=stderr, transient=True, disable=not stderr.is_terminal) as bar:
        solving = bar.add_task("solve (the first run compiles)", total=None)
        task = bar.add_task("re-solves", total=samples, visible=False)

        def progress(done: int) -> None:
            bar.update(solving, visible=False)
            bar.update(task, completed=done, visible=True)

        try:
            problem = build_problem(spec)
            result = solve_problem(problem)
            if not result.converged or not result.fit_ok:
                reason = result.message if not result.converged else "the evidence does not fit the model"
                raise fail(f"no estimate to re-solve about: {reason}", EXIT_NOT_CONVERGED)
            found = sampling_distribution(problem, samples, seed, result=result, progress=progress)
        except ValueError as err:
            raise fail(str(err)) from None
    kept = int(found.converged.sum())
    if kept == 0:
        raise fail(f"none of the {samples} re-solves converged", EXIT_NOT_CONVERGED)
    if plot is not None:
        from invrecon.uncertainty.plots import plot_impact_quantities

        with writing(plot, "--plot"):
            weights = np.full(kept, 1.0 / kept)
            plot_impact_quantities(found.values, found.laplace, weights, plot, system, "re-solved")
    summary = found.summary()
    if json_output:
        print_json(_reconstruction_payload(found, summary, seed))
    else:
        _reconstruction_table(found, summary, spec.name or case.name, system)
        if plot is not None:
            stdout.print(f"histograms written to {plot}")
    for warning in result.warnings:
        warn(warning)
    if kept < samples:
        warn(f"{samples - kept} of {samples} re-solves did not converge; the summaries leave them out")


def _scaled(stats: dict[str, float], factor: float) -> dict[str, float]:
    return {k: finite(v) * (abs(factor) if k == "sd" else factor) for k, v in stats.items()}


def _reconstruction_payload(found, summary, seed: int) -> dict[str, Any]:
    """The JSON of a sampling distribution (SI, angles in degrees)."""
    import numpy as np

    degrees = np.degrees(1.0)
    outputs: dict[str, Any] = {}
    vehicles: dict[str, Any] = {}
    for vid, quantities in summary.items():
        record = {}
        for name, key, _, kind in _QUANTITIES:
            if name not in quantities:
                continue
            factor = degrees if kind == "angle" else 1.0
            stats = _scaled(quantities[name], factor)
            outputs[f"{vid}.{key}"] = stats
            e = found.laplace[vid][name]
            laplace = {k: None if v is None else finite(v) * factor for k, v in vars(e).items()}
            record[key] = {**stats, "laplace": laplace}
        vehicles[vid] = record
    result = found.result
    correlation = found.speed_correlation()
    return {
        "kind": "reconstruction",
        "samples": found.samples,
        "seed": seed,
        "converged": int(found.converged.sum()),
        "not_converged_fraction": float(1.0 - found.converged.mean()),
        "outputs": outputs,
        "vehicles": vehicles,
        "impact_speed_correlation": None if correlation is None else finite(correlation),
        "mean_iterations": float(np.mean(found.iterations)),
        "seconds": found.seconds,
        "solve": {
            "converged": bool(result.converged),
            "fit_ok": result.fit_ok,
            "objective": finite(result.objective),
            "message": result.message,
        },
        "warnings": list(result.warnings),
    }


def _reconstruction_table(found, summary, title: str, system) -> None:
    import numpy as np

    kept = int(found.converged.sum())
    table = Table(title=f"Re-solved for {found.samples} draws of the evidence (seed {found.seed}): {title}")
    for column in ("vehicle", "quantity", "mean", "sd", "2.5 %", "97.5 %", "Laplace [95 %]"):
        table.add_column(column, justify="left" if column in ("vehicle", "quantity") else "right")
    for vid, quantities in summary.items():
        for name, _, label, kind in _QUANTITIES:
            if name not in quantities:
                continue
            stats, e = quantities[name], found.laplace[vid][name]

            def shown(x: float | None, kind: str = kind) -> str:
                if x is None:
                    return "-"
                return f"{np.degrees(x):.1f}" if kind == "angle" else system.number(kind, x)

            unit = "deg" if kind == "angle" else system.label(kind)
            interval = shown(e.value) if e.lo is None else f"{shown(e.value)} [{shown(e.lo)}, {shown(e.hi)}]"
            table.add_row(
                vid,
                f"{label} ({unit})",
                *(shown(stats[k]) for k in ("mean", "sd", "q025", "q975")),
                interval,
            )
    stdout.print(table)
    correlation = found.speed_correlation()
    line = f"{kept} of {found.samples} re-solves converged in {found.seconds:.1f} s"
    if correlation is not None:
        line += f"; correlation of the impact speeds {correlation:.3f}"
    stdout.print(line, highlight=False)
