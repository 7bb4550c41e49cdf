"""Scale diagram of a planar impact: outlines, impact centre, crush plane, impulse and delta-V vectors."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from invrecon.case import Case
from invrecon.models.impact import ImpactVehicle, PlanarImpact
from invrecon.report.diagram import body_outline, figure_title, nose, vehicle_corners
from invrecon.report.svg import Tooltips
from invrecon.report.units import US, UnitSystem
from invrecon.workflows.impact import ground_point, partner_position

IMPULSE_ARROW = 3.0
"""Length [m] of the impulse arrow, or of the longest arrow where the momenta are drawn too."""

DELTA_V_ARROW_SCALE = 0.25
"""Metres of arrow per m/s of delta-V."""

COLOURS = ("tab:blue", "tab:orange")
"""The colours of the first and second vehicle in every diagram."""

BARRIER_FACE = 4.0
"""Length [m] of the face drawn for a rigid barrier ([[objects]]), centred on its reference point."""

POLE_DIAMETER = 0.3
"""Diameter [m] drawn for a pole whose case gives none (a wooden utility pole)."""


def draw_impact(
    ax: Axes,
    spec: Case,
    vehicles: tuple[ImpactVehicle, ImpactVehicle],
    crush_plane_angle: float,
    result: PlanarImpact,
    units: UnitSystem = US,
    *,
    momentum: bool = False,
    tooltips: Tooltips | None = None,
) -> None:
    """Draw both vehicles at impact onto ``ax``: outlines, impact centre, crush plane, impulse and
    delta-V vectors, and with ``momentum`` each vehicle's momentum before the impact.

    Vehicle 1's CG is at the origin; SAE axes (x right, y down the page), lengths in ``units``. With
    ``momentum`` the momenta and the impulse share one scale, so that the impulse is seen as the
    change of momentum it is. ``tooltips`` collects hover texts for an SVG page.
    """
    length = units.unit("length").size
    centre = ground_point((0.0, 0.0), vehicles[0])
    cgs = [np.zeros(2), partner_position((0.0, 0.0), vehicles[0], vehicles[1])]
    impulse = np.asarray(result.impulse_global)
    # A fixed body (infinite mass) stands still: its momentum is 0, not inf * 0.
    momenta = [
        np.zeros(2) if math.isinf(float(v.mass)) else float(v.mass) * np.asarray(v.velocity) for v in vehicles
    ]
    largest = max([float(np.hypot(*impulse))] + ([float(np.hypot(*p)) for p in momenta] if momentum else []))
    arrow_scale = IMPULSE_ARROW / max(largest, 1e-9)  # m of arrow per N*s
    tip = tooltips.add if tooltips is not None else (lambda artist, text: artist)
    for i, (entry, vehicle) in enumerate(zip(spec.impact.vehicles, vehicles, strict=True)):
        colour = COLOURS[i]
        item = spec.fixed_object(entry.id)
        if item is not None:
            draw_fixed_object(ax, item, cgs[i], float(vehicle.heading), colour, units, tip)
            continue
        corners = vehicle_corners(spec.vehicle(entry.id))
        outline = body_outline(corners, *cgs[i], vehicle.heading) / length
        (line,) = ax.plot(outline[:, 0], outline[:, 1], color=colour, label=entry.id)
        tip(line, f"{entry.id}: heading {units.text('angle', float(vehicle.heading))} at impact")
        ax.plot(*(nose(corners, *cgs[i], vehicle.heading) / length).T, color=colour, linestyle=":")
        (cg,) = ax.plot(*(cgs[i] / length), marker="+", color=colour, markersize=12)
        tip(cg, f"{entry.id}: centre of mass")
        dv = np.asarray(result.post_velocity[i]) - np.asarray(vehicle.velocity)
        end = (cgs[i] + DELTA_V_ARROW_SCALE * dv) / length
        ax.plot(*end, alpha=0.0)  # arrows do not autoscale
        arrow = ax.annotate(
            "",
            xy=tuple(end),
            xytext=tuple(cgs[i] / length),
            arrowprops={"arrowstyle": "->", "color": colour, "lw": 2},
        )
        delta_v = float(result.delta_v[i])
        pdof = units.text("angle", float(result.pdof[i]))
        tip(arrow, f"{entry.id}: delta-V {units.text('speed', delta_v)}, PDOF {pdof}")
        ax.text(*end, f" dV {units.text('speed', delta_v)}", color=colour)
        if momentum:
            end = (cgs[i] + arrow_scale * momenta[i]) / length
            ax.plot(*end, alpha=0.0)
            arrow = ax.annotate(
                "",
                xy=tuple(end),
                xytext=tuple(cgs[i] / length),
                arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 1.2, "linestyle": "--", "alpha": 0.8},
            )
            size = float(np.hypot(*momenta[i]))
            speed = units.text("speed", float(np.hypot(*vehicle.velocity)))
            tip(arrow, f"{entry.id}: momentum before the impact {units.text('impulse', size)} at {speed}")
            ax.text(*end, f" p {units.text('impulse', size)}", color=colour, fontsize="small")
    tangent = np.array([-math.sin(crush_plane_angle), math.cos(crush_plane_angle)])
    plane = np.stack([centre - 2.0 * tangent, centre + 2.0 * tangent]) / length
    (line,) = ax.plot(plane[:, 0], plane[:, 1], color="k", linestyle="--", label="crush plane")
    tip(line, f"crush plane at {units.text('angle', crush_plane_angle)}")
    (point,) = ax.plot(*(centre / length), marker="o", color="k", label="impact centre")
    tip(point, f"impact centre: x {units.text('length', centre[0])}, y {units.text('length', centre[1])}")
    end = (centre + arrow_scale * impulse) / length
    ax.plot(*end, alpha=0.0)
    arrow = ax.annotate(
        "",
        xy=tuple(end),
        xytext=tuple(centre / length),
        arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 2},
    )
    normal, tangential = (float(p) for p in result.impulse)
    components = f"normal {units.text('impulse', normal)}, tangential {units.text('impulse', tangential)}"
    tip(arrow, f"impulse on {spec.impact.vehicles[0].id}: {components}")
    ax.text(
        *end,
        f" P on {spec.impact.vehicles[0].id}: {units.text('impulse', float(np.hypot(*impulse)))}",
        color="tab:red",
    )
    ax.set_aspect("equal")
    ax.invert_yaxis()
    ax.set_xlabel(f"x ({units.label('length')}, SAE)")
    ax.set_ylabel(f"y ({units.label('length')}, SAE: down the page)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")


def draw_fixed_object(ax: Axes, item, reference: np.ndarray, heading: float, colour, units, tip) -> None:
    """A fixed object at its reference point: a pole as a circle of its diameter, a rigid barrier as
    its face (normal to ``heading``, the face's outward normal) hatched on the side away from it."""
    length = units.unit("length").size
    if item.kind == "pole":
        diameter = item.diameter if item.diameter is not None else POLE_DIAMETER
        circle = plt.Circle(tuple(reference / length), 0.5 * diameter / length, color=colour, alpha=0.6)
        ax.add_patch(circle)
        ax.plot(*(reference / length), alpha=0.0)  # patches do not autoscale
        given = units.text("length", diameter) if item.diameter is not None else "not given"
        tip(circle, f"{item.id}: fixed pole, diameter {given}")
        ax.plot([], [], color=colour, marker="o", linestyle="", label=f"{item.id} (fixed pole)")
        return
    normal = np.array([math.cos(heading), math.sin(heading)])
    along = np.array([-normal[1], normal[0]])
    ends = np.stack([reference - 0.5 * BARRIER_FACE * along, reference + 0.5 * BARRIER_FACE * along])
    (face,) = ax.plot(*(ends / length).T, color=colour, lw=3, label=f"{item.id} (fixed barrier)")
    tip(face, f"{item.id}: fixed rigid barrier, face normal {units.text('angle', heading)}")
    for step in np.linspace(-0.5, 0.5, 9) * BARRIER_FACE:
        start = reference + step * along
        hatch = np.stack([start, start - 0.25 * (normal + along)]) / length
        ax.plot(*hatch.T, color=colour, lw=0.8)


def plot_impact(
    spec: Case,
    vehicles: tuple[ImpactVehicle, ImpactVehicle],
    crush_plane_angle: float,
    result: PlanarImpact,
    path: Path,
    units: UnitSystem = US,
) -> None:
    """Draw both vehicles at impact (:func:`draw_impact`) to ``path``, lengths in ``units``."""
    fig, ax = plt.subplots(figsize=(7, 7))
    draw_impact(ax, spec, vehicles, crush_plane_angle, result, units)
    ax.set_title(figure_title(spec.name or "planar impact"))
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
