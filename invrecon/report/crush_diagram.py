"""Crush profiles drawn to scale on the vehicle outlines, in plan view, front up.

The measured depths C1..Cn stand at equally spaced stations across the damage width (C1 at the left
end of the front or rear, at the front end of a side, unless the case's ``c1_end`` says the other
end; seed 001, eqs. 2 to 5), inward from the
undeformed face; the damage centroid (CRASH3's common-velocity point) carries the principal direction
of force.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import numpy as np
from matplotlib.axes import Axes

from invrecon.case import VehicleSpec
from invrecon.models.crush import damage_centroid
from invrecon.report.diagram import vehicle_corners
from invrecon.report.svg import Tooltips
from invrecon.report.units import UnitSystem
from invrecon.validation import PROFILE_ENDS
from invrecon.workflows.damage import face_geometry

FORCE_ARROW = 0.35
"""Length of the principal-force arrow as a fraction of the vehicle's length."""


def profile_points(spec: VehicleSpec, depths: list[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The crush stations in the vehicle frame (x forward, y right) [m]: on the undeformed face and
    at the measured depths, each (n, 2).

    ``depths`` [m] replaces the profile's own (all zeros give the face).
    """
    crush = spec.crush
    depths = np.asarray(crush.depths if depths is None else depths, dtype=float)
    along = np.linspace(0.0, crush.width, len(depths))
    if crush.first_end() != PROFILE_ENDS[crush.side][0]:
        along = crush.width - along
    if crush.side == "front":
        return np.stack([spec.cg_to_front - depths, crush.offset - 0.5 * crush.width + along], -1)
    if crush.side == "rear":
        rear = spec.length - spec.cg_to_front
        return np.stack([-rear + depths, crush.offset - 0.5 * crush.width + along], -1)
    station = crush.offset + 0.5 * crush.width - along
    half = 0.5 * spec.width
    if crush.side == "right":
        return np.stack([station, half - depths], -1)
    return np.stack([station, -half + depths], -1)


def draw_crush(
    ax: Axes,
    spec: VehicleSpec,
    units: UnitSystem,
    colour: str,
    *,
    pdof: float | None = None,
    energy: float | None = None,
    tooltips: Tooltips | None = None,
) -> None:
    """Draw a vehicle's outline with its crush profile onto ``ax``, front up, lengths in ``units``.

    Parameters
    ----------
    ax : the axes.
    spec : a case vehicle with ``crush``.
    units : the display units.
    colour : the vehicle's colour.
    pdof : [rad] the principal direction of force to draw at the damage centroid (clockwise from
        forward: the direction the force comes from), if known.
    energy : [J] the profile's crush energy, for its tooltip.
    tooltips : collects hover texts for an SVG page.
    """
    tip = tooltips.add if tooltips is not None else (lambda artist, text: artist)
    length = units.unit("length").size
    crush = spec.crush
    corners = vehicle_corners(spec)
    outline = np.vstack([corners, corners[:1]])
    ax.plot(outline[:, 1] / length, outline[:, 0] / length, color=colour, lw=1.2)
    front = 0.5 * (corners[0] + corners[1])
    ax.plot([0.0, front[1] / length], [0.0, front[0] / length], color=colour, lw=0.8, linestyle=":")
    ax.plot([0.0], [0.0], marker="+", color=colour, markersize=10)
    face = profile_points(spec, [0.0] * len(crush.depths))
    crushed = profile_points(spec)
    region = np.vstack([face[:1], face[-1:], crushed[::-1]])
    (patch,) = ax.fill(region[:, 1] / length, region[:, 0] / length, color="tab:red", alpha=0.35, lw=0)
    summary = (
        f"{spec.id}: {crush.side}, width {units.text('length', crush.width)}, "
        f"offset {units.text('length', crush.offset)}"
    )
    if energy is not None:
        summary += f", CRASH3 energy {units.text('energy', energy)}"
    tip(patch, summary)
    ax.plot(crushed[:, 1] / length, crushed[:, 0] / length, color="tab:red", lw=1.2)
    for k, (point, depth) in enumerate(zip(crushed, crush.depths, strict=True)):
        (marker,) = ax.plot(point[1] / length, point[0] / length, "o", color="tab:red", markersize=3.5)
        tip(marker, f"{spec.id}: C{k + 1} = {units.text('depth', depth)}")
    if pdof is not None:
        distance, _ = face_geometry(spec, crush.side)
        x, y = (
            float(v)
            for v in damage_centroid(
                jnp.asarray(crush.model_depths()), crush.width, crush.offset, distance, crush.side
            )
        )
        reach = FORCE_ARROW * spec.length
        start = (x + reach * math.cos(pdof), y + reach * math.sin(pdof))
        ax.plot(start[1] / length, start[0] / length, alpha=0.0)  # arrows do not autoscale
        arrow = ax.annotate(
            "",
            xy=(y / length, x / length),
            xytext=(start[1] / length, start[0] / length),
            arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5},
        )
        tip(arrow, f"{spec.id}: principal direction of force {units.text('angle', pdof)}")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"right ({units.label('length')})")
    ax.set_ylabel(f"forward ({units.label('length')})")
    ax.grid(True, lw=0.3)
