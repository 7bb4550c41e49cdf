"""``invrecon sweep CASE --samples N --factors FACTORS.toml``: Monte Carlo of the spin-out."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.progress import Progress
from rich.table import Table

from invrecon.cli._common import (
    CaseArgument,
    JsonOption,
    PlotOption,
    SpinOutVehicleOption,
    UnitsOption,
    fail,
    finite,
    print_json,
    read_case,
    read_units,
    stderr,
    stdout,
    warn,
)
from invrecon.cli._responses import plot_units, response_unit


def sweep(
    case: CaseArgument,
    factors: Annotated[
        Path,
        typer.Option(
            "--factors",
            help="Factors file (TOML, as for doe): each input's case field, its low and high levels read "
            "as a 95 % range, its distribution, and [correlations].",
            show_default=False,
        ),
    ],
    samples: Annotated[int, typer.Option("--samples", help="Number of Monte Carlo draws.", min=2)] = 1000,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the draws.")] = 0,
    json_output: JsonOption = False,
    plot: PlotOption = None,
    vehicle: SpinOutVehicleOption = None,
    units: UnitsOption = "us",
) -> None:
    """Monte Carlo of the spin-out: rest position and rotation over the inputs' uncertainty."""
    system = read_units(units)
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
