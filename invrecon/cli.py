"""The ``invrecon`` command line.

Every subcommand takes a case file and ``--json`` (the machine-readable result alone on stdout). Exit
codes: 0 success, 2 bad input (the message on stderr names the field), 1 a solver that did not converge.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from invrecon.case import Case, CaseError, load_case
from invrecon.units import FOOT, MPH

app = typer.Typer(
    name="invrecon",
    help="Reconstruct road collisions as a differentiable inverse problem.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

EXIT_BAD_INPUT = 2
EXIT_NOT_CONVERGED = 1

stdout = Console()
stderr = Console(stderr=True)

CaseArgument = Annotated[Path, typer.Argument(help="Case file (TOML).", show_default=False)]
JsonOption = Annotated[bool, typer.Option("--json", help="Print the result as JSON on stdout.")]
PlotOption = Annotated[
    Path | None, typer.Option("--plot", help="Write a scale diagram to this file (PNG, PDF, SVG).")
]


def fail(message: str, code: int = EXIT_BAD_INPUT) -> typer.Exit:
    """Print ``message`` on stderr and return the exit to raise."""
    stderr.print("[bold red]error:[/] ", end="", highlight=False)
    stderr.print(message, highlight=False, markup=False, soft_wrap=True)
    return typer.Exit(code)


def read_case(path: Path) -> Case:
    """Load a case file or exit with code 2 and every problem on stderr."""
    try:
        return load_case(path)
    except CaseError as err:
        for message in err.messages:
            stderr.print(message, highlight=False, markup=False, soft_wrap=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None


def print_json(payload: dict[str, Any]) -> None:
    """Write ``payload`` as JSON on stdout; a non-finite number is a bug, so it is refused."""
    sys.stdout.write(json.dumps(payload, indent=2, allow_nan=False) + "\n")


def _finite(value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise fail(f"the model returned a non-finite value ({value})", EXIT_NOT_CONVERGED)
    return value


@app.command()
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
    from invrecon.simulation import simulate_case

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
                    "x_m": _finite(run.rest_x),
                    "y_m": _finite(run.rest_y),
                    "heading_deg": _finite(math.degrees(run.rest_heading)),
                    "time_s": _finite(run.rest_time),
                },
                "stopped": bool(run.stopped),
                "dt_s": run.dt,
                "rest_ft": {
                    "x_ft": _finite(run.rest_x / FOOT),
                    "y_ft": _finite(run.rest_y / FOOT),
                },
                **({"evidence_miss_m": _finite(run.evidence_miss)} if run.has_evidence else {}),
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


@app.command()
def spin2(case: CaseArgument, json_output: JsonOption = False) -> None:
    """SPIN2 (Marquard) separation velocities from separation and rest positions."""
    from invrecon.simulation import spin2_case

    spec = read_case(case)
    try:
        results = spin2_case(spec)
    except ValueError as err:
        raise fail(str(err)) from None
    payload = {
        "vehicles": {
            r.vehicle_id: {
                "separation_speed_mps": _finite(r.speed),
                "forward_velocity_mps": _finite(r.forward_velocity),
                "lateral_velocity_mps": _finite(r.lateral_velocity),
                "yaw_rate_deg_s": _finite(math.degrees(r.yaw_rate)),
                "branch": r.branch,
                "theta": _finite(r.theta),
            }
            for r in results
        }
    }
    if json_output:
        print_json(payload)
        return
    table = Table(title=f"SPIN2 separation velocities: {spec.name or case.name}")
    for column in ("vehicle", "speed (mph)", "u (ft/s)", "v (ft/s)", "yaw rate (deg/s)", "branch"):
        table.add_column(column, justify="right")
    for r in results:
        table.add_row(
            r.vehicle_id,
            f"{r.speed / MPH:.1f}",
            f"{r.forward_velocity / FOOT:.2f}",
            f"{r.lateral_velocity / FOOT:.2f}",
            f"{math.degrees(r.yaw_rate):.1f}",
            r.branch,
        )
    stdout.print(table)


# commands from other modules register here
from invrecon.cli_impact import impact  # noqa: E402

app.command("impact")(impact)

from invrecon.cli_crush import crush, fit_crush  # noqa: E402

app.command("crush")(crush)
app.command("fit-crush")(fit_crush)

from invrecon.cli_solve import solve  # noqa: E402

app.command("solve")(solve)


def main() -> None:
    """Entry point of the ``invrecon`` script."""
    app()
