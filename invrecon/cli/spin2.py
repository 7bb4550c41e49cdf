"""``invrecon spin2 CASE``: SPIN2 (Marquard) separation velocities from separation and rest positions."""

from __future__ import annotations

import math

from rich.table import Table

from invrecon.cli._common import CaseArgument, JsonOption, fail, finite, print_json, read_case, stdout
from invrecon.units import FOOT, MPH


def spin2(case: CaseArgument, json_output: JsonOption = False) -> None:
    """SPIN2 (Marquard) separation velocities from separation and rest positions."""
    from invrecon.workflows.spin_out import spin2_case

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
