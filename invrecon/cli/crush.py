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
    float | None,
    typer.Option(
        "--restitution",
        help=(
            "Coefficient of restitution e for the delta-V, in [0, 1]; overrides the case's "
            "damage.restitution (default 0: CRASH3)."
        ),
        show_default=False,
    ),
]


def crush(
    case: CaseArgument,
    json_output: JsonOption = False,
    restitution: RestitutionOption = None,
    units: UnitsOption = "us",
) -> None:
    """Crush energy and EES of each vehicle; damage-only delta-V, PDOF and yaw-rate change (CRASH3)."""
    from invrecon.validation import validate_restitution
    from invrecon.workflows.damage import analyse_case

    system = read_units(units)
    if restitution is not None:
        try:
            validate_restitution(restitution)
        except ValueError as err:
            raise fail(f"--restitution = {restitution}: {err}") from None
    spec = read_case(case)
    if not any(v.crush is not None for v in spec.vehicles):
        raise fail(f"{case}: vehicles[*].crush: no vehicle has crush evidence")
    if restitution is not None:
        source = "--restitution"
    elif spec.damage is not None:
        restitution, source = spec.damage.restitution, "damage.restitution"
    else:
        restitution, source = 0.0, "default: none, as CRASH3"
    try:
        results = analyse_case(list(spec.vehicles), restitution, spec.impact)
    except ValueError as err:
        raise fail(f"{case}: {err}") from None
    two = len(results) == 2
    payload = {"vehicles": {}}
    for r in results:
        record = {
            "energy_J": r.energy,
            "energy_uncorrected_J": r.energy_uncorrected,
            "ees_mps": r.ees,
            "energy_correction_factor": r.correction_factor,
            "energy_correction_angle_deg": math.degrees(r.correction_angle),
            "energy_correction_angle_used_deg": math.degrees(r.correction_angle_used),
            "moment_arm_m": r.moment_arm,
            "moment_arm_signed_m": r.moment_arm_signed,
            "moment_arm_through": r.moment_arm_basis,
            "effective_mass_factor": r.gamma,
            "warnings": list(r.warnings),
            "notes": list(r.notes),
        }
        if r.delta_v is not None:
            record["delta_v_mps"] = r.delta_v
            record["delta_v_components_mps"] = list(r.delta_v_components)
            record["delta_yaw_rate_deg_s"] = math.degrees(r.delta_yaw_rate)
            record["pdof_deg"] = math.degrees(r.pdof)
            if not two:
                record["delta_v_basis"] = "fixed rigid barrier"
        payload["vehicles"][r.vehicle_id] = record
    payload["restitution"] = restitution
    payload["restitution_source"] = source
    for r in results:
        for warning in r.warnings:
            warn(f"{case}: {warning}")
    if json_output:
        print_json(payload)
        return
    table = Table(title=f"CRASH3 damage analysis: {spec.name or case.name}")
    energy, speed, angle = system.label("energy"), system.label("speed"), system.label("angle")
    yaw = system.label("angular_velocity")
    columns = ("vehicle", f"energy ({energy})", f"EES ({speed})", "ECF", "gamma", f"delta-V ({speed})")
    for column in (*columns, f"PDOF ({angle})", f"Δω ({yaw})"):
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
            system.number("angular_velocity", r.delta_yaw_rate),
        )
    stdout.print(table)
    stdout.print(f"restitution e = {restitution:g} ({source})", highlight=False)
    for r in results:
        for note in r.notes:
            stdout.print(f"note: {note}", highlight=False, soft_wrap=True)
