"""``invrecon spin2 CASE``: SPIN2 (Marquard) separation velocities from separation and rest positions."""

from __future__ import annotations

import math

from rich.table import Table

from invrecon.cli._common import (
    CaseArgument,
    JsonOption,
    UnitsOption,
    fail,
    finite,
    print_json,
    read_case,
    read_units,
    stdout,
)


def spin2(case: CaseArgument, json_output: JsonOption = False, units: UnitsOption = "us") -> None:
    """SPIN2 (Marquard) separation velocities from separation and rest positions."""
    from invrecon.workflows.spin_out import spin2_case

    system = read_units(units)
    spec = read_case(case)
    try:
        results = spin2_case(spec)
    except ValueError as err:
        raise fail(str(err)) from None
    payload = {
        "vehicles": {
            r.vehicle_id: {
                "separation_speed_mps": finite(r.speed),
                "forward_velocity_mps": finite(r.forward_velocity),
                "lateral_velocity_mps": finite(r.lateral_velocity),
                "yaw_rate_deg_s": finite(math.degrees(r.yaw_rate)),
                "branch": r.branch,
                "theta": finite(r.theta),
            }
            for r in results
        }
    }
    if json_output:
        print_json(payload)
        return
    table = Table(title=f"SPIN2 separation velocities: {spec.name or case.name}")
    speed, rate = system.label("speed"), system.label("angular_velocity")
    columns = ("vehicle", f"speed ({speed})", f"u ({speed})", f"v ({speed})", f"yaw rate ({rate})")
    for column in (*columns, "branch"):
        table.add_column(column, justify="right")
    for r in results:
        table.add_row(
            r.vehicle_id,
            system.number("speed", r.speed),
            system.number("speed", r.forward_velocity, 2),
            system.number("speed", r.lateral_velocity, 2),
            system.number("angular_velocity", r.yaw_rate),
            r.branch,
        )
    stdout.print(table)
