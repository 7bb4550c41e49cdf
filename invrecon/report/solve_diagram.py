"""Scale diagram of a reconstruction: both vehicles at impact, fitted paths, rest positions, delta-V."""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from invrecon.models.geometry import rotate
from invrecon.models.trajectory import trajectory
from invrecon.report.diagram import body_outline, nose, vehicle_corners
from invrecon.workflows.inputs import vehicle_model

DELTA_V_ARROW_SCALE = 0.5
"""Metres of arrow per m/s of delta-V."""


def plot_solution(problem, result, path: str | Path) -> None:
    """Draw the reconstruction to ``path`` (SAE axes: x right, y down the page)."""
    from invrecon.inverse.problem import predict

    theta = jnp.asarray(result.theta) if result.method != "crash3" else jnp.asarray(problem.start)
    if result.method == "crash3":
        for i, u in enumerate(problem.unknowns):
            if u.kind == "speed":
                theta = theta.at[i].set(result.vehicles[problem.vehicle_ids[u.vehicle]].impact_speed.value)
    prediction = predict(problem.structure, problem.known, theta)
    figure, axes = plt.subplots(figsize=(8, 8))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, vid in enumerate(problem.vehicle_ids):
        colour = colours[i % len(colours)]
        spec = problem.case.vehicle(vid)
        vehicle = vehicle_model(spec)
        corners = vehicle_corners(spec)
        x0, y0 = (float(v) for v in problem.known.position[i])
        heading = float(problem.known.heading[i])
        at_impact = body_outline(corners, x0, y0, heading)
        axes.fill(at_impact[:-1, 0], at_impact[:-1, 1], color=colour, alpha=0.25, label=f"{vid}: at impact")
        axes.plot(*nose(corners, x0, y0, heading).T, color=colour, lw=1.5)
        separation = jax.tree_util.tree_map(lambda leaf, i=i: leaf[i], prediction.separation)
        wheels = jax.tree_util.tree_map(lambda leaf, i=i: leaf[i], problem.known.wheels)
        history = trajectory(vehicle, wheels, problem.known.scene, separation, problem.structure.settings)
        steps = round(float(history.rest.time) / problem.structure.settings.dt)
        states = np.asarray(history.states[: steps + 1])
        axes.plot(states[:, 0], states[:, 1], color=colour, lw=1.2, label=f"{vid}: fitted path")
        rest = body_outline(corners, *(float(v) for v in prediction.rest[i]))
        axes.plot(rest[:, 0], rest[:, 1], color=colour, lw=1.5, label=f"{vid}: fitted rest")
        if spec.rest is not None:
            measured = body_outline(corners, spec.rest.x, spec.rest.y, spec.rest.heading)
            axes.plot(measured[:, 0], measured[:, 1], "k--", lw=1.0, label=f"{vid}: measured rest")
        v = result.vehicles[vid]
        dv = np.asarray(rotate(heading, np.array([v.delta_v_longitudinal.value, v.delta_v_lateral.value])))
        axes.annotate(
            "",
            xy=(x0 + DELTA_V_ARROW_SCALE * dv[0], y0 + DELTA_V_ARROW_SCALE * dv[1]),
            xytext=(x0, y0),
            arrowprops={"arrowstyle": "->", "color": colour, "lw": 2.0},
        )
        axes.annotate(
            f"dV {v.delta_v.value:.1f} m/s",
            (x0 + DELTA_V_ARROW_SCALE * dv[0], y0 + DELTA_V_ARROW_SCALE * dv[1]),
            fontsize=8,
            color=colour,
        )
    axes.set_aspect("equal", adjustable="datalim")
    axes.invert_yaxis()
    axes.set_xlabel("x (m, SAE)")
    axes.set_ylabel("y (m, SAE: down the page)")
    axes.set_title(f"{problem.case.name or 'Reconstruction'} ({result.method})", fontsize=9)
    axes.grid(True, lw=0.3)
    axes.legend(loc="best", fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=150)
    plt.close(figure)
