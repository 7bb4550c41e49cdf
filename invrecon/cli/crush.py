"""``invrecon crush CASE``: CRASH3 damage analysis, energy, EES and damage-only delta-V per vehicle."""

from __future__ import annotations

import math
from typing import Annotated

import typer
from rich.table import Table

from invrecon.cli._common import (
    CaseArgument,
    JsonOption,
    UnitsOption,
    fail,
    print_json,
    read_case,
    read_units,
    stdout,
    warn,
)

RestitutionOption = Annotated[
    float,
    typer.Option(
        "--restitution", help="Coefficient of restitution e for the delta-V, in [0, 1] (0: CRASH3)."
    ),
]


def crush(
    case: CaseArgument,
    json_output: JsonOption = False,
    restitution: RestitutionOption = 0.0,
    units: UnitsOption = "us",
) -> None:
    """Crush energy and EES of each vehicle; damage-only delta-V and PDOF (CRASH3)."""
    from invrecon.workflows.damage import analyse_case

    system = read_units(units)
    spec = read_case(case)
    if not (math.isfinite(restitution) and 0.0 <= restitution <= 1.0):
        raise fail(f"--restitution = {restitution}: must lie in [0, 1]")
    if not any(v.crush is not None for v in spec.vehicles):
        raise fail(f"{case}: vehicles[*].crush: no vehicle has crush evidence")
    try:
        results = analyse_case(list(spec.vehicles), restitution)
    except ValueError as err:
        raise fail(f"{case}: {err}") from None
    two = len(results) == 2
    payload = {"vehicles": {}}
    for r in results:
        record = {
            "energy_J": r.energy,
            "ees_mps": r.ees,
            "energy_correction_factor": r.correction_factor,
            "moment_arm_m": r.moment_arm,
            "effective_mass_factor": r.gamma,
            "warnings": list(r.warnings),
        }
        if r.delta_v is not None:
            record["delta_v_mps"] = r.delta_v
            record["pdof_deg"] = math.degrees(r.pdof)
            if not two:
                record["delta_v_basis"] = "fixed rigid barrier"
        payload["vehicles"][r.vehicle_id] = record
    payload["restitution"] = restitution
    for r in results:
        for warning in r.warnings:
            warn(f"{case}: {warning}")
    if json_output:
        print_json(payload)
        return
    table = Table(title=f"CRASH3 damage analysis: {spec.name or case.name}")
    energy, speed, angle = system.label("energy"), system.label("speed"), system.label("angle")
    columns = ("vehicle", f"energy ({energy})", f"EES ({speed})", "ECF", "gamma", f"delta-V ({speed})")
    for column in (*columns, f"PDOF ({angle})"):
        table.add_column(column, justify="right")
    for r in results:
        table.add_row(
            r.vehicle_id,
            system.number("energy", r.energy),
            system.number("speed", r.ees),
            f"{r.correction_factor:.3f}",
            f"{r.gamma:.3f}",
            "-" if r.delta_v is None else system.number("speed", r.delta_v),
            "-" if r.delta_v is None else system.number("angle", r.pdof, 0),
        )
    stdout.print(table)
