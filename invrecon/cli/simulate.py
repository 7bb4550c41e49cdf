"""``invrecon simulate CASE``: each vehicle from separation (the case's or the impact's) to rest (planar
3-DOF, four tires)."""

from __future__ import annotations

import math
from typing import Annotated

import typer
from rich.table import Table

from invrecon.cli._common import (
    CaseArgument,
    JsonOption,
    PlotOption,
    UnitsOption,
    check_image,
    fail,
    finite,
    print_json,
    read_case,
    read_units,
    stdout,
    writing,
)
from invrecon.units import FOOT
from invrecon.validation import STEP_RANGE, validate_range, validate_step_count


def simulate(
    case: CaseArgument,
    json_output: JsonOption = False,
    plot: PlotOption = None,
    dt: Annotated[
        float | None,
        typer.Option("--dt", help="Integration step [s]; overrides the case and the default."),
    ] = None,
    units: UnitsOption = "us",
) -> None:
    """Simulate each vehicle from separation to rest (planar 3-DOF, four tires).

    Each vehicle with a [vehicles.separation] state starts from it; where none has one, each
    impacting vehicle starts from the [impact] section at its speeds (planar impact mechanics), at
    its CG position at impact ([[solve.vehicles]] x and y, or placed by the impact geometry).
    """
    from invrecon.workflows.spin_out import simulate_case

    system = read_units(units)
    if plot is not None:
        check_image(plot)
    spec = read_case(case)
    if dt is not None:
        try:
            validate_range(dt, *STEP_RANGE, unit="s")
        except ValueError as err:
            raise fail(f"--dt = {dt}: {err}") from None
        try:
            validate_step_count(dt, spec.simulation.max_time)
        except ValueError as err:
            raise fail(f"--dt and simulation.max_time: {err}") from None
    try:
        runs = simulate_case(spec, dt=dt, history=plot is not None)
    except ValueError as err:
        raise fail(f"{case}: {err}") from None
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
                "separation": _separation_payload(run),
                "from_impact": run.from_impact,
            }
            for run in runs
        }
    }
    if plot is not None:
        from invrecon.report.diagram import plot_trajectories

        with writing(plot, "--plot"):
            plot_trajectories(spec, runs, plot, system)
    if json_output:
        print_json(payload)
        return
    table = Table(title=f"Rest positions: {spec.name or case.name}")
    length, angle = system.label("length"), system.label("angle")
    for column in ("vehicle", f"x ({length})", f"y ({length})", f"heading ({angle})", "time (s)"):
        table.add_column(column, justify="right")
    table.add_column(f"to evidence ({length})", justify="right")
    for run in runs:
        table.add_row(
            run.vehicle_id,
            system.number("length", run.rest_x),
            system.number("length", run.rest_y),
            system.number("angle", run.rest_heading),
            f"{run.rest_time:.3f}" + ("" if run.stopped else " (time limit)"),
            system.number("length", run.evidence_miss) if run.has_evidence else "-",
        )
    stdout.print(table)
    if any(run.from_impact for run in runs):
        stdout.print(_separation_table(runs, system))
    if plot is not None:
        stdout.print(f"scale diagram written to {plot}")


def _separation_payload(run) -> dict:
    """The state a run starts from, SI (JSON)."""
    x, y, heading, vx, vy, r = run.separation
    return {
        "x_m": finite(x),
        "y_m": finite(y),
        "heading_deg": finite(math.degrees(heading)),
        "velocity_mps": [finite(vx), finite(vy)],
        "yaw_rate_deg_s": finite(math.degrees(r)),
    }


def _separation_table(runs, system) -> Table:
    """The separation states the impact gave (the runs' starts)."""
    table = Table(title="Separation from the impact (at the case's speeds)")
    length, angle, speed = system.label("length"), system.label("angle"), system.label("speed")
    rate = system.label("angular_velocity")
    for column in ("vehicle", f"x ({length})", f"y ({length})", f"heading ({angle})", f"speed ({speed})"):
        table.add_column(column, justify="right")
    table.add_column(f"yaw rate ({rate})", justify="right")
    for run in runs:
        x, y, heading, vx, vy, r = run.separation
        table.add_row(
            run.vehicle_id,
            system.number("length", x),
            system.number("length", y),
            system.number("angle", heading),
            system.number("speed", math.hypot(vx, vy)),
            system.number("angular_velocity", r, 2),
        )
    return table
