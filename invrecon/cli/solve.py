"""``invrecon solve CASE [--method optax|casadi|crash3] [--json] [--plot FILE]``."""

from __future__ import annotations

import math
from typing import Annotated

import typer
from rich.table import Table

from invrecon.cli._common import (
    EXIT_NOT_CONVERGED,
    CaseArgument,
    JsonOption,
    PlotOption,
    fail,
    print_json,
    read_case,
    stdout,
    warn,
)
from invrecon.units import MPH

MethodOption = Annotated[
    str,
    typer.Option(
        "--method",
        help="optax (multi-start Levenberg-Marquardt), casadi (IPOPT, one start) or crash3 (closed form).",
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
        "warnings": list(result.warnings),
        "crash3": crash3,
        "iterations": result.iterations,
        "evaluations": result.evaluations,
        "residual_evaluations": result.residual_evaluations,
    }


def _mph(estimate) -> str:
    if estimate is None:
        return "-"
    text = f"{estimate.value / MPH:.1f}"
    if estimate.lo is not None:
        text += f" [{estimate.lo / MPH:.1f}, {estimate.hi / MPH:.1f}]"
    return text


def solve(
    case: CaseArgument,
    method: MethodOption = "optax",
    json_output: JsonOption = False,
    plot: PlotOption = None,
) -> None:
    """Reconstruct the impact speeds, delta-V and EES from the scene evidence, with 95 % intervals."""
    from invrecon.inverse import METHODS, build_problem, solve_problem

    if method not in METHODS:
        raise fail(f"--method = {method!r}: use one of {', '.join(METHODS)}")
    spec = read_case(case)
    try:
        problem = build_problem(spec)
        result = solve_problem(problem, method)
    except ValueError as err:
        raise fail(str(err)) from None
    if plot is not None:
        from invrecon.report.solve_diagram import plot_solution

        plot_solution(problem, result, plot)
    if json_output:
        print_json(result_payload(result))
    else:
        table = Table(title=f"Reconstruction ({result.method}): {spec.name or case.name}")
        for column in ("vehicle", "impact speed (mph)", "delta-V (mph)", "PDOF (deg)", "clock", "EES (mph)"):
            table.add_column(column, justify="right")
        for vid, v in result.vehicles.items():
            pdof = f"{math.degrees(v.pdof.value):.1f}"
            table.add_row(vid, _mph(v.impact_speed), _mph(v.delta_v), pdof, str(v.clock), _mph(v.ees))
        stdout.print(table)
        unknowns = Table(title="Unknowns (SI, 95 % interval)")
        for column in ("unknown", "value", "95 % interval"):
            unknowns.add_column(column, justify="right")
        for name, e in result.unknowns.items():
            interval = "-" if e.lo is None else f"[{e.lo:.4g}, {e.hi:.4g}]"
            unknowns.add_row(name, f"{e.value:.4g}", interval)
        stdout.print(unknowns)
        if result.crash3 is not None and method != "crash3":
            speeds = ", ".join(f"{s / MPH:.1f}" for s in result.crash3.impact_speed)
            stdout.print(f"crash3 first estimate ({result.crash3.method}): {speeds} mph")
        stdout.print(result.message, highlight=False)
        if plot is not None:
            stdout.print(f"scale diagram written to {plot}")
    for warning in result.warnings:
        warn(warning)
    if not result.converged:
        raise fail(f"the solve did not converge: {result.message}", EXIT_NOT_CONVERGED)
    if not result.fit_ok:
        raise fail(f"the evidence does not fit the model: {result.message}", EXIT_NOT_CONVERGED)
