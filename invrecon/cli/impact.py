"""``invrecon impact CASE``: planar impact mechanics for a case's ``[impact]`` section, and its plot."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from invrecon.cli._common import CaseArgument, JsonOption, fail, finite, print_json, read_case, stdout
from invrecon.units import MPH, POUND_FORCE

ImpactPlotOption = Annotated[
    Path | None,
    typer.Option("--plot", help="Draw both vehicles at impact to this file (PNG, PDF, SVG)."),
]


def impact(case: CaseArgument, json_output: JsonOption = False, plot: ImpactPlotOption = None) -> None:
    """Planar impact mechanics (Brach): impulse, post-impact velocities, delta-V, PDOF, energy."""
    from invrecon.models.impact import check_physical_impulse, planar_impact
    from invrecon.workflows.impact import planar_impact_inputs

    spec = read_case(case)
    try:
        vehicle1, vehicle2, keywords = planar_impact_inputs(spec)
        result = planar_impact(vehicle1, vehicle2, **keywords)
        check_physical_impulse(result)
    except ValueError as err:
        raise fail(f"{case}: {err}") from None
    ids = [entry.id for entry in spec.impact.vehicles]
    payload = {
        "vehicles": {
            vehicle_id: {
                "post_velocity_mps": [finite(x) for x in result.post_velocity[i]],
                "post_yaw_rate_deg_s": finite(math.degrees(result.post_yaw_rate[i])),
                "delta_v_mps": finite(result.delta_v[i]),
                "delta_v_components_mps": [finite(x) for x in result.delta_v_components[i]],
                "pdof_deg": finite(math.degrees(result.pdof[i])),
                "clock": int(result.clock[i]),
            }
            for i, vehicle_id in enumerate(ids)
        },
        "impulse_Ns": [finite(p) for p in result.impulse],
        "energy_loss_J": {
            "total": finite(result.energy_loss),
            "normal": finite(result.energy_loss_normal),
            "tangential": finite(result.energy_loss_tangential),
        },
        "mu0": finite(result.critical_impulse_ratio),
        "mu": finite(result.impulse_ratio),
    }
    if plot is not None:
        from invrecon.report.impact_diagram import plot_impact

        plot_impact(spec, (vehicle1, vehicle2), keywords["crush_plane_angle"], result, plot)
    if json_output:
        print_json(payload)
        return
    table = Table(title=f"Planar impact: {spec.name or case.name}")
    columns = (
        "vehicle",
        "speed after (mph)",
        "yaw rate after (deg/s)",
        "delta-V (mph)",
        "long, lat (mph)",
        "PDOF (deg)",
        "clock",
    )
    for column in columns:
        table.add_column(column, justify="right")
    for i, vehicle_id in enumerate(ids):
        speed = math.hypot(*(float(v) for v in result.post_velocity[i]))
        long, lat = (float(x) / MPH for x in result.delta_v_components[i])
        table.add_row(
            vehicle_id,
            f"{speed / MPH:.1f}",
            f"{math.degrees(result.post_yaw_rate[i]):.2f}",
            f"{float(result.delta_v[i]) / MPH:.1f}",
            f"{long:.2f}, {lat:.2f}",
            f"{math.degrees(result.pdof[i]):.1f}",
            f"{int(result.clock[i])}",
        )
    stdout.print(table)
    pn, pt = (float(p) / POUND_FORCE for p in result.impulse)
    loss = float(result.energy_loss)
    before = float(result.kinetic_energy[0])
    stdout.print(
        f"impulse (n, t) {pn:.1f}, {pt:.1f} lb*s; mu {float(result.impulse_ratio):.3f} "
        f"(mu0 {float(result.critical_impulse_ratio):.3f}); energy lost {loss / 1e3:.2f} kJ "
        f"({100 * loss / before:.1f} %): normal {float(result.energy_loss_normal) / 1e3:.2f} kJ, "
        f"tangential {float(result.energy_loss_tangential) / 1e3:.2f} kJ"
    )
    if plot is not None:
        stdout.print(f"impact diagram written to {plot}")
