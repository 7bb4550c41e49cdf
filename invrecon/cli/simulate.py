"""``invrecon simulate CASE``: each vehicle from separation to rest (planar 3-DOF, four tires)."""

from __future__ import annotations

import math
from typing import Annotated

import typer
from rich.table import Table

from invrecon.cli._common import (
    CaseArgument,
    JsonOption,
    PlotOption,
    fail,
    finite,
    print_json,
    read_case,
    stdout,
)
from invrecon.units import FOOT


def simulate(
    case: CaseArgument,
    json_output: JsonOption = False,
    plot: PlotOption = None,
    dt: Annotated[
        float | None,
        typer.Option("--dt", help="Integration step [s]; overrides the case and the default."),
    ] = None,
) -> None:
    """Simulate each vehicle from separation to rest (planar 3-DOF, four tires)."""
    from invrecon.workflows.spin_out import simulate_case

    spec = read_case(case)
    if dt is not None and not 0.0 < dt <= 0.05:
        raise fail(f"--dt = {dt}: the step must be in (0, 0.05] s")
    try:
        runs = simulate_case(spec, dt=dt, history=plot is not None)
    except ValueError as err:
        raise fail(str(err)) from None
    payload = {
        "vehicles": {
            run.vehicle_id: {
                "rest": {
                    "x_m": finite(run.rest_x),
                    "y_m": finite(run.rest_y),
                    "heading_deg": finite(math.degrees(run.rest_heading)),
                    "time_s": finite(run.rest_time),
                },
                "stopped": bool(run.stopped),
                "dt_s": run.dt,
                "rest_ft": {
                    "x_ft": finite(run.rest_x / FOOT),
                    "y_ft": finite(run.rest_y / FOOT),
                },
                **({"evidence_miss_m": finite(run.evidence_miss)} if run.has_evidence else {}),
            }
            for run in runs
        }
    }
    if plot is not None:
        from invrecon.report.diagram import plot_trajectories

        plot_trajectories(spec, runs, plot)
    if json_output:
        print_json(payload)
        return
    table = Table(title=f"Rest positions: {spec.name or case.name}")
    for column in ("vehicle", "x (ft)", "y (ft)", "heading (deg)", "time (s)", "to evidence (ft)"):
        table.add_column(column, justify="right")
    for run in runs:
        miss = f"{run.evidence_miss / FOOT:.2f}" if run.has_evidence else "-"
        table.add_row(
            run.vehicle_id,
            f"{run.rest_x / FOOT:.2f}",
            f"{run.rest_y / FOOT:.2f}",
            f"{math.degrees(run.rest_heading):.1f}",
            f"{run.rest_time:.3f}" + ("" if run.stopped else " (time limit)"),
            miss,
        )
    stdout.print(table)
    if plot is not None:
        stdout.print(f"scale diagram written to {plot}")
