"""Scale diagram of a planar impact: outlines, impact centre, crush plane, impulse and delta-V vectors."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from invrecon.case import Case
from invrecon.models.geometry import rotate
from invrecon.models.impact import ImpactVehicle, PlanarImpact
from invrecon.report.diagram import body_outline, nose, vehicle_corners
from invrecon.units import FOOT, MPH, POUND_FORCE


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
    centre = np.asarray(rotate(vehicles[0].heading, vehicles[0].impact_centre))
    cgs = [np.zeros(2), centre - np.asarray(rotate(vehicles[1].heading, vehicles[1].impact_centre))]
    fig, ax = plt.subplots(figsize=(7, 7))
    colours = ("tab:blue", "tab:orange")
    impulse = np.asarray(result.impulse_global)
    scale_impulse = 3.0 / max(float(np.hypot(*impulse)), 1e-9)  # 3 m long arrow
    dv_scale = 0.25  # m of arrow per m/s
    for i, (entry, vehicle) in enumerate(zip(spec.impact.vehicles, vehicles, strict=True)):
        corners = vehicle_corners(spec.vehicle(entry.id))
        outline = body_outline(corners, *cgs[i], vehicle.heading)
        ax.plot(outline[:, 0] / FOOT, outline[:, 1] / FOOT, color=colours[i], label=entry.id)
        ax.plot(*(nose(corners, *cgs[i], vehicle.heading) / FOOT).T, color=colours[i], linestyle=":")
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
