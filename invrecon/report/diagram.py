"""Scale diagrams of spin-outs: CG paths, vehicle outlines, evidence and published rest positions."""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from invrecon.case import Case, VehicleSpec
from invrecon.models.geometry import rotate
from invrecon.report.units import US, UnitSystem
from invrecon.vehicle import body_corners

OUTLINE_INTERVAL = 0.5
"""Seconds between the outlines drawn along a path."""


def figure_title(text: str, width: int = 60) -> str:
    """``text`` wrapped into lines of at most ``width`` characters: a case's name is often longer than
    a figure is wide, and matplotlib cuts a title at the figure's edge."""
    return "\n".join(textwrap.wrap(text, width)) or text


def vehicle_corners(spec: VehicleSpec) -> np.ndarray:
    """The body corners of a case vehicle, (4, 2), vehicle frame [m] (see :func:`body_corners`)."""
    return np.asarray(body_corners(spec.length, spec.width, spec.cg_to_front))


def body_outline(corners: np.ndarray, x: float, y: float, heading: float) -> np.ndarray:
    """Body corners (vehicle frame, (n, 2)) placed at CG (x, y) with ``heading`` [rad], closed."""
    points = np.asarray(rotate(heading, corners)) + np.array([x, y])
    return np.vstack([points, points[:1]])


def nose(corners: np.ndarray, x: float, y: float, heading: float) -> np.ndarray:
    """A line from the CG to the middle of the front, to show which way the vehicle faces."""
    front = 0.5 * (corners[0] + corners[1])
    return body_outline(np.array([[0.0, 0.0], front]), x, y, heading)[:2]


def plot_trajectories(case: Case, runs, path: str | Path, units: UnitSystem = US) -> None:
    """Draw each run's CG path and outlines to ``path`` (SAE axes: x right, y down the page), lengths
    in ``units``."""
    size = units.unit("length").size
    figure, axes = plt.subplots(figsize=(8, 8))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for index, run in enumerate(runs):
        colour = colours[index % len(colours)]
        spec = case.vehicle(run.vehicle_id)
        corners = vehicle_corners(spec)
        states = run.history
        axes.plot(
            states[:, 0] / size, states[:, 1] / size, color=colour, lw=1.2, label=f"{run.vehicle_id}: CG path"
        )
        every = max(1, round(OUTLINE_INTERVAL / run.dt))
        for k, state in enumerate(states[::every]):
            outline = body_outline(corners, state[0], state[1], state[2]) / size
            axes.plot(outline[:, 0], outline[:, 1], color=colour, lw=1.0 if k == 0 else 0.5, alpha=0.8)
        rest = body_outline(corners, run.rest_x, run.rest_y, run.rest_heading) / size
        axes.fill(rest[:-1, 0], rest[:-1, 1], color=colour, alpha=0.35, label=f"{run.vehicle_id}: rest")
        axes.plot(*(nose(corners, run.rest_x, run.rest_y, run.rest_heading) / size).T, color=colour, lw=1.5)
        first = states[0]
        axes.plot(*(nose(corners, first[0], first[1], first[2]) / size).T, color=colour, lw=1.5)
        if spec.rest is not None:
            evidence = body_outline(corners, spec.rest.x, spec.rest.y, spec.rest.heading) / size
            axes.plot(evidence[:, 0], evidence[:, 1], "k--", lw=1.0, label=f"{run.vehicle_id}: evidence rest")
            axes.plot([spec.rest.x / size], [spec.rest.y / size], "kx")
        for published in spec.published_rest:
            axes.plot([published.x / size], [published.y / size], "o", mfc="none", color="0.3", ms=5)
            axes.annotate(
                published.source.split(",")[0].split(" (")[0],
                (published.x / size, published.y / size),
                textcoords="offset points",
                xytext=(4, 4),
                fontsize=7,
                color="0.3",
            )
    axes.set_aspect("equal", adjustable="datalim")
    axes.invert_yaxis()
    axes.set_xlabel(f"x ({units.label('length')}, SAE)")
    axes.set_ylabel(f"y ({units.label('length')}, SAE: down the page)")
    axes.set_title(figure_title(case.name or "Spin-out to rest"))
    axes.grid(True, lw=0.3)
    axes.legend(loc="best", fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=150)
    plt.close(figure)
