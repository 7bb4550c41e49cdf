"""``invrecon solve CASE [--method optax|casadi|crash3] [--json] [--plot FILE] [--report FILE]
[--units us|si]``."""

from __future__ import annotations

import math
import shlex
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from invrecon.cli._common import (
    EXIT_NOT_CONVERGED,
    CaseArgument,
    JsonOption,
    PlotOption,
    UnitsOption,
    check_image,
    check_output,
    fail,
    print_json,
    read_case,
    read_units,
    stdout,
    warn,
    writing,
)
from invrecon.cli._occupant import occupant_line, occupant_record

MethodOption = Annotated[
    str,
    typer.Option(
        "--method",
        help=(
            "optax (one Adam step, then multi-start Levenberg-Marquardt), casadi (IPOPT, one start) "
            "or crash3 (SPIN2, trajectory option, momentum)."
        ),
    ),
]


def result_payload(result) -> dict:
    """The JSON of a :class:`invrecon.inverse.Result` (SI, angles in degrees)."""
    degrees = math.degrees(1.0)
    vehicles = {}
    for vid, v in result.vehicles.items():
        vehicles[vid] = {
            "impact_speed_mps": v.impact_speed.as_dict(),
            "delta_v_mps": v.delta_v.as_dict(),
            "delta_v_longitudinal_mps": v.delta_v_longitudinal.as_dict(),
            "delta_v_lateral_mps": v.delta_v_lateral.as_dict(),
            "pdof_deg": v.pdof.as_dict(degrees),
            "clock": v.clock,
            "ees_mps": v.ees.as_dict() if v.ees is not None else None,
            "separation_velocity_mps": list(v.separation_velocity),
            "separation_yaw_rate_deg_s": v.separation_yaw_rate * degrees,
            "separation_speed_mps": v.separation.speed.as_dict() if v.separation is not None else None,
            "separation_velocity_x_mps": v.separation.velocity_x.as_dict() if v.separation else None,
            "separation_velocity_y_mps": v.separation.velocity_y.as_dict() if v.separation else None,
            "separation_yaw_rate_deg_per_s": v.separation.yaw_rate.as_dict(degrees) if v.separation else None,
            "skid_start_speed_mps": v.skid_start_speed.as_dict() if v.skid_start_speed is not None else None,
            "occupant": occupant_record(v),
            "rest_fit": None
            if v.rest_predicted is None or v.rest_measured is None
            else {
                "predicted": {"x_m": v.rest_predicted[0], "y_m": v.rest_predicted[1]},
                "measured": {"x_m": v.rest_measured[0], "y_m": v.rest_measured[1]},
                "miss_m": math.hypot(
                    v.rest_predicted[0] - v.rest_measured[0], v.rest_predicted[1] - v.rest_measured[1]
                ),
                "heading_miss_deg": math.degrees(
                    math.remainder(v.rest_predicted[2] - v.rest_measured[2], 2.0 * math.pi)
                ),
            },
        }
    crash3 = None
    if result.crash3 is not None:
        crash3 = {
            "method": result.crash3.method,
            "impact_speed_mps": [float(s) for s in result.crash3.impact_speed],
            "damage_delta_v_mps": None
            if result.crash3.damage_delta_v is None
            else [float(s) for s in result.crash3.damage_delta_v],
        }
    return {
        "converged": bool(result.converged),
        "fit_ok": result.fit_ok,
        "method": result.method,
        "message": result.message,
        "objective": None if not math.isfinite(result.objective) else result.objective,
        "vehicles": vehicles,
        "unknowns": {name: e.as_dict() for name, e in result.unknowns.items()},
        "large_residuals": result.large_residuals,
        "misfit": result.misfit.as_dict() if result.misfit is not None else None,
        "warnings": list(result.warnings),
        "crash3": crash3,
        "iterations": result.iterations,
        "evaluations": result.evaluations,
        "residual_evaluations": result.residual_evaluations,
    }


ReportOption = Annotated[
    Path | None,
    typer.Option("--report", help="Write the reconstruction report to this HTML file (docs/report.md)."),
]


def _misfit_line(misfit) -> str:
    """The fit to the evidence in one line (the exit code depends only on residuals beyond 4 sd)."""
    text = f"misfit: chi-square {misfit.chi_square:.3g} of {misfit.residuals} weighted residuals"
    if misfit.p_value is not None:
        text += f" on {misfit.degrees_of_freedom} degrees of freedom (p = {misfit.p_value:.2g})"
    if misfit.largest is not None:
        text += f"; largest {misfit.largest} = {misfit.largest_value:+.2f} sd"
    return text


def _speed(units, estimate) -> str:
    if estimate is None:
        return "-"
    text = units.number("speed", estimate.value)
    if estimate.lo is not None:
        text += f" [{units.number('speed', estimate.lo)}, {units.number('speed', estimate.hi)}]"
    return text


def solve(
    case: CaseArgument,
    method: MethodOption = "optax",
    json_output: JsonOption = False,
    plot: PlotOption = None,
    report: ReportOption = None,
    units: UnitsOption = "us",
) -> None:
    """Reconstruct the impact speeds, delta-V and EES from the scene evidence, with 95 % intervals."""
    from invrecon.cli.report import say_written, write_report_file

    system = read_units(units)
    if report is not None:
        check_output(report, "--report")
    if plot is not None:
        check_image(plot)
    from invrecon.inverse import METHODS, build_problem, solve_problem
    from invrecon.workflows.severity import occupant_range_in_background

    if method not in METHODS:
        raise fail(f"--method = {method!r}: use one of {', '.join(METHODS)}")
    spec = read_case(case)
    compiling = None
    occupant = occupant_range_in_background()
    try:
        problem = build_problem(spec)
        if report is not None or plot is not None:
            from invrecon.report.fit import compile_in_background

            compiling = compile_in_background(problem)
        result = solve_problem(problem, method)
    except ValueError as err:
        raise fail(str(err)) from None
    finally:
        occupant.join()
    if plot is not None:
        from invrecon.report.solve_diagram import plot_solution

        compiling.result()
        with writing(plot, "--plot"):
            plot_solution(problem, result, plot, system)
    written = None
    if report is not None:
        command = [
            "invrecon",
            "solve",
            str(case),
            "--method",
            method,
            "--report",
            str(report),
            "--units",
            units,
        ]
        written = write_report_file(problem, result, report, system, case, shlex.join(command), compiling)
    if json_output:
        print_json(result_payload(result))
    else:
        table = Table(title=f"Reconstruction ({result.method}): {spec.name or case.name}")
        speed = system.label("speed")
        columns = (
            "vehicle",
            f"impact speed ({speed})",
            f"delta-V ({speed})",
            "PDOF (deg)",
            "clock",
            f"EES ({speed})",
        )
        for column in columns:
            table.add_column(column, justify="right")
        for vid, v in result.vehicles.items():
            pdof = f"{math.degrees(v.pdof.value):.1f}"
            row = (_speed(system, v.impact_speed), _speed(system, v.delta_v), pdof, str(v.clock))
            table.add_row(vid, *row, _speed(system, v.ees))
        stdout.print(table)
        for vid, v in result.vehicles.items():
            stdout.print(occupant_line(vid, v, system), highlight=False)
            if v.skid_start_speed is not None:
                stdout.print(
                    f"{vid}: speed at the start of the pre-impact skid marks "
                    f"{_speed(system, v.skid_start_speed)} {speed}",
                    highlight=False,
                )
        unknowns = Table(title="Unknowns (SI, 95 % interval)")
        for column in ("unknown", "value", "95 % interval"):
            unknowns.add_column(column, justify="right")
        for name, e in result.unknowns.items():
            interval = "-" if e.lo is None else f"[{e.lo:.4g}, {e.hi:.4g}]"
            unknowns.add_row(name, f"{e.value:.4g}", interval)
        stdout.print(unknowns)
        if result.crash3 is not None and method != "crash3":
            first = result.crash3.impact_speed
            speeds = ", ".join(system.number("speed", first[i]) for i, _ in problem.moving)
            stdout.print(f"crash3 first estimate ({result.crash3.method}): {speeds} {system.label('speed')}")
        stdout.print(result.message, highlight=False)
        if result.misfit is not None:
            stdout.print(_misfit_line(result.misfit), highlight=False)
        if plot is not None:
            stdout.print(f"scale diagram written to {plot}")
        if written is not None:
            say_written(report, *written)
    for warning in result.warnings:
        warn(warning)
    if not result.converged:
        raise fail(f"the solve did not converge: {result.message}", EXIT_NOT_CONVERGED)
    if not result.fit_ok:
        raise fail(f"the evidence does not fit the model: {result.message}", EXIT_NOT_CONVERGED)
