"""``invrecon impact CASE``: planar impact mechanics for a case's ``[impact]`` section, and its plot."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import numpy as np
import typer
from rich.table import Table

from invrecon.units import FOOT, MPH, POUND_FORCE

if TYPE_CHECKING:
    from invrecon.case import Case
    from invrecon.models.impact import ImpactVehicle, PlanarImpact

CaseArgument = Annotated[Path, typer.Argument(help="Case file (TOML).", show_default=False)]
JsonOption = Annotated[bool, typer.Option("--json", help="Print the result as JSON on stdout.")]
PlotOption = Annotated[
    Path | None,
    typer.Option("--plot", help="Draw both vehicles at impact to this file (PNG, PDF, SVG)."),
]


def impact(case: CaseArgument, json_output: JsonOption = False, plot: PlotOption = None) -> None:
    """Planar impact mechanics (Brach): impulse, post-impact velocities, delta-V, PDOF, energy."""
    from invrecon.case_impact import planar_impact_inputs
    from invrecon.cli import _finite, fail, print_json, read_case, stdout
    from invrecon.models.impact import check_physical_impulse, planar_impact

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
                "post_velocity_mps": [_finite(x) for x in result.post_velocity[i]],
                "post_yaw_rate_deg_s": _finite(math.degrees(result.post_yaw_rate[i])),
                "delta_v_mps": _finite(result.delta_v[i]),
                "delta_v_components_mps": [_finite(x) for x in result.delta_v_components[i]],
                "pdof_deg": _finite(math.degrees(result.pdof[i])),
                "clock": int(result.clock[i]),
            }
            for i, vehicle_id in enumerate(ids)
        },
        "impulse_Ns": [_finite(p) for p in result.impulse],
        "energy_loss_J": {
            "total": _finite(result.energy_loss),
            "normal": _finite(result.energy_loss_normal),
            "tangential": _finite(result.energy_loss_tangential),
        },
        "mu0": _finite(result.critical_impulse_ratio),
        "mu": _finite(result.impulse_ratio),
    }
    if plot is not None:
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
        speed = float(np.hypot(*np.asarray(result.post_velocity[i])))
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


def plot_impact(
    spec: Case,
    vehicles: tuple[ImpactVehicle, ImpactVehicle],
    crush_plane_angle: float,
    result: PlanarImpact,
    path: Path,
) -> None:
    """Draw both vehicles at impact: outlines, impact centre, crush plane, impulse, delta-V vectors.

    Vehicle 1's CG is at the origin; the plot is in feet with north up (SAE y, south, points down).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from invrecon.models.impact import _rotate

    centre = np.asarray(_rotate(vehicles[0].heading, vehicles[0].impact_centre))
    cgs = [np.zeros(2), centre - np.asarray(_rotate(vehicles[1].heading, vehicles[1].impact_centre))]
    fig, ax = plt.subplots(figsize=(7, 7))
    colours = ("tab:blue", "tab:orange")
    impulse = np.asarray(result.impulse_global)
    scale_impulse = 3.0 / max(float(np.hypot(*impulse)), 1e-9)  # 3 m long arrow
    dv_scale = 0.25  # m of arrow per m/s
    for i, (entry, vehicle) in enumerate(zip(spec.impact.vehicles, vehicles, strict=True)):
        body = spec.vehicle(entry.id)
        front, rear, half = body.cg_to_front, body.cg_to_front - body.length, body.width / 2
        corners = np.array([[front, -half], [front, half], [rear, half], [rear, -half], [front, -half]])
        outline = np.asarray(_rotate(vehicle.heading, corners)) + cgs[i]
        ax.plot(outline[:, 0] / FOOT, outline[:, 1] / FOOT, color=colours[i], label=entry.id)
        nose = cgs[i] + np.asarray(_rotate(vehicle.heading, np.array([front, 0.0])))
        ax.plot(*(np.stack([cgs[i], nose]) / FOOT).T, color=colours[i], linestyle=":")
        ax.plot(*(cgs[i] / FOOT), marker="+", color=colours[i], markersize=12)
        dv = np.asarray(result.post_velocity[i]) - np.asarray(vehicle.velocity)
        ax.plot(*((cgs[i] + dv_scale * dv) / FOOT), alpha=0.0)  # arrows do not autoscale
        ax.annotate(
            "",
            xy=tuple((cgs[i] + dv_scale * dv) / FOOT),
            xytext=tuple(cgs[i] / FOOT),
            arrowprops={"arrowstyle": "->", "color": colours[i], "lw": 2},
        )
        ax.text(
            *((cgs[i] + dv_scale * dv) / FOOT),
            f" dV {float(result.delta_v[i]) / MPH:.1f} mph",
            color=colours[i],
        )
    tangent = np.array([-math.sin(crush_plane_angle), math.cos(crush_plane_angle)])
    plane = np.stack([centre - 2.0 * tangent, centre + 2.0 * tangent]) / FOOT
    ax.plot(plane[:, 0], plane[:, 1], color="k", linestyle="--", label="crush plane")
    ax.plot(*(centre / FOOT), marker="o", color="k", label="impact centre")
    ax.plot(*((centre + scale_impulse * impulse) / FOOT), alpha=0.0)
    ax.annotate(
        "",
        xy=tuple((centre + scale_impulse * impulse) / FOOT),
        xytext=tuple(centre / FOOT),
        arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 2},
    )
    ax.text(
        *((centre + scale_impulse * impulse) / FOOT),
        f" P on {spec.impact.vehicles[0].id}: {float(np.hypot(*impulse)) / POUND_FORCE:.0f} lb*s",
        color="tab:red",
    )
    ax.set_aspect("equal")
    ax.invert_yaxis()
    ax.set_xlabel("x, east (ft)")
    ax.set_ylabel("y, south (ft)")
    ax.set_title(spec.name or "planar impact")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
