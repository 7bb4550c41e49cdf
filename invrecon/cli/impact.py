"""``invrecon impact CASE``: planar impact mechanics for a case's ``[impact]`` section, and its plot."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from invrecon.cli._common import (
    CaseArgument,
    JsonOption,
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

ImpactPlotOption = Annotated[
    Path | None,
    typer.Option("--plot", help="Draw both vehicles at impact to this file (PNG, PDF, SVG)."),
]


def impact(
    case: CaseArgument,
    json_output: JsonOption = False,
    plot: ImpactPlotOption = None,
    units: UnitsOption = "us",
) -> None:
    """Planar impact mechanics (Brach): impulse, post-impact velocities, delta-V, PDOF, energy."""
    from invrecon.models.impact import check_physical_impulse, planar_impact
    from invrecon.workflows.impact import planar_impact_inputs

    system = read_units(units)
    if plot is not None:
        check_image(plot)
    spec = read_case(case)
    try:
        vehicle1, vehicle2, keywords = planar_impact_inputs(spec)
        result = planar_impact(vehicle1, vehicle2, **keywords)
        check_physical_impulse(result)
    except ValueError as err:
        raise fail(f"{case}: {err}") from None
    ids = [entry.id for entry in spec.impact.vehicles]
    # A fixed object ([[objects]]) does not move: no velocity, delta-V or PDOF of its own is reported.
    fixed = {vehicle_id: spec.fixed_object(vehicle_id) for vehicle_id in ids if spec.fixed_object(vehicle_id)}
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
            if vehicle_id not in fixed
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
    for vehicle_id, item in fixed.items():
        payload["fixed_partner"] = {"id": vehicle_id, "kind": item.kind, "name": item.name}
    if plot is not None:
        from invrecon.report.impact_diagram import plot_impact

        with writing(plot, "--plot"):
            plot_impact(spec, (vehicle1, vehicle2), keywords["crush_plane_angle"], result, plot, system)
    if json_output:
        print_json(payload)
        return
    table = Table(title=f"Planar impact: {spec.name or case.name}")
    speed, rate, angle = system.label("speed"), system.label("angular_velocity"), system.label("angle")
    columns = (
        "vehicle",
        f"speed after ({speed})",
        f"yaw rate after ({rate})",
        f"delta-V ({speed})",
        f"long, lat ({speed})",
        f"PDOF ({angle})",
        "clock",
    )
    for column in columns:
        table.add_column(column, justify="right")
    for i, vehicle_id in enumerate(ids):
        if vehicle_id in fixed:
            table.add_row(vehicle_id, "fixed", *["-"] * (len(columns) - 2))
            continue
        long, lat = (system.number("speed", float(x), 2) for x in result.delta_v_components[i])
        table.add_row(
            vehicle_id,
            system.number("speed", math.hypot(*(float(v) for v in result.post_velocity[i]))),
            system.number("angular_velocity", float(result.post_yaw_rate[i]), 2),
            system.number("speed", float(result.delta_v[i])),
            f"{long}, {lat}",
            system.number("angle", float(result.pdof[i])),
            f"{int(result.clock[i])}",
        )
    stdout.print(table)
    pn, pt = (f"{system.value('impulse', float(p)):.1f} {system.label('impulse')}" for p in result.impulse)
    loss = float(result.energy_loss)
    before = float(result.kinetic_energy[0])
    stdout.print(
        f"impulse (n, t) {pn}, {pt}; mu {float(result.impulse_ratio):.3f} "
        f"(mu0 {float(result.critical_impulse_ratio):.3f}); energy lost {system.text('energy', loss)} "
        f"({100 * loss / before:.1f} %): normal {system.text('energy', float(result.energy_loss_normal))}, "
        f"tangential {system.text('energy', float(result.energy_loss_tangential))}"
    )
    if plot is not None:
        stdout.print(f"impact diagram written to {plot}")
