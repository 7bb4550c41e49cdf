"""Scale diagram of a reconstruction: both vehicles at impact, fitted paths, rest positions, delta-V."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Ellipse

from invrecon.inverse.problem import impact_vehicles, parameters
from invrecon.models.geometry import rotate
from invrecon.report.diagram import OUTLINE_INTERVAL, body_outline, figure_title, nose, vehicle_corners
from invrecon.report.fit import SolutionFit, solution_fit, solution_theta
from invrecon.report.impact_diagram import COLOURS, draw_fixed_object, draw_impact
from invrecon.report.svg import Tooltips
from invrecon.report.units import SI, UnitSystem
from invrecon.workflows.impact import partner_position

DELTA_V_ARROW_SCALE = 0.5
"""Metres of arrow per m/s of delta-V."""

ELLIPSE_95 = math.sqrt(-2.0 * math.log(0.05))
"""Semi-axes of the 95 % region of a two-dimensional normal position, in standard deviations
(the square root of the chi-squared quantile with 2 degrees of freedom, 2.448)."""


def draw_solution(
    ax: Axes,
    problem,
    result,
    fit: SolutionFit,
    units: UnitSystem = SI,
    *,
    tooltips: Tooltips | None = None,
) -> None:
    """Draw a reconstruction onto ``ax``: both vehicles at impact, their fitted paths with outlines
    every :data:`OUTLINE_INTERVAL` s, the fitted and the measured rest with the 95 % region of the
    measured rest position (from its ``x_sd`` and ``y_sd``), and the delta-V arrows.

    SAE axes (x right, y down the page), lengths in ``units``; ``fit`` is
    :func:`invrecon.report.fit.solution_fit` at the result's solution. ``tooltips`` collects hover
    texts for an SVG page.
    """
    length = units.unit("length").size
    tip = tooltips.add if tooltips is not None else (lambda artist, text: artist)
    every = max(1, round(OUTLINE_INTERVAL / problem.structure.settings.dt))
    if problem.structure.fixed_partner is not None:
        _draw_fixed_partner(ax, problem, fit, units, tip)
    for i, vid in problem.moving:
        colour = COLOURS[i]
        spec = problem.case.vehicle(vid)
        corners = vehicle_corners(spec)
        x0, y0 = (float(v) for v in problem.known.position[i])
        heading = float(problem.known.heading[i])
        at_impact = body_outline(corners, x0, y0, heading) / length
        (patch,) = ax.fill(
            at_impact[:-1, 0], at_impact[:-1, 1], color=colour, alpha=0.25, label=f"{vid}: at impact"
        )
        tip(patch, f"{vid} at impact: x {units.text('length', x0)}, y {units.text('length', y0)}")
        ax.plot(*(nose(corners, x0, y0, heading) / length).T, color=colour, lw=1.5)
        states = fit.states[i, : fit.steps[i] + 1]
        (line,) = ax.plot(
            states[:, 0] / length, states[:, 1] / length, color=colour, lw=1.2, label=f"{vid}: fitted path"
        )
        tip(line, f"{vid}: fitted path, at rest after {units.text('time', fit.steps[i] * fit.times[1])}")
        for k in range(every, fit.steps[i], every):
            state = states[k]
            outline = body_outline(corners, *state[:3]) / length
            (line,) = ax.plot(outline[:, 0], outline[:, 1], color=colour, lw=0.5, alpha=0.6)
            speed = units.text("speed", math.hypot(state[3], state[4]))
            yaw_rate = units.text("angular_velocity", state[5])
            tip(line, f"{vid} at t = {units.text('time', fit.times[k])}: speed {speed}, yaw rate {yaw_rate}")
        rest = fit.prediction.rest[i]
        outline = body_outline(corners, *(float(v) for v in rest)) / length
        (line,) = ax.plot(outline[:, 0], outline[:, 1], color=colour, lw=1.5, label=f"{vid}: fitted rest")
        tip(line, f"{vid}: fitted rest {_place(units, *rest)}")
        if spec.rest is not None:
            measured = body_outline(corners, spec.rest.x, spec.rest.y, spec.rest.heading) / length
            (line,) = ax.plot(measured[:, 0], measured[:, 1], "k--", lw=1.0, label=f"{vid}: measured rest")
            tip(line, f"{vid}: measured rest {_place(units, spec.rest.x, spec.rest.y, spec.rest.heading)}")
            region = Ellipse(
                (spec.rest.x / length, spec.rest.y / length),
                2.0 * ELLIPSE_95 * spec.rest.x_sd / length,
                2.0 * ELLIPSE_95 * spec.rest.y_sd / length,
                facecolor="none",
                edgecolor="k",
                lw=0.8,
                label="95 % region of a measured rest" if i == 0 else None,
            )
            ax.add_patch(region)
            sds = f"sd x {units.text('length', spec.rest.x_sd)}, y {units.text('length', spec.rest.y_sd)}"
            tip(region, f"{vid}: 95 % region of the measured rest position ({sds})")
        v = result.vehicles[vid]
        dv = np.asarray(rotate(heading, np.array([v.delta_v_longitudinal.value, v.delta_v_lateral.value])))
        end = (x0 + DELTA_V_ARROW_SCALE * dv[0]) / length, (y0 + DELTA_V_ARROW_SCALE * dv[1]) / length
        ax.plot(*end, alpha=0.0)  # arrows do not autoscale
        arrow = ax.annotate(
            "",
            xy=end,
            xytext=(x0 / length, y0 / length),
            arrowprops={"arrowstyle": "->", "color": colour, "lw": 2.0},
        )
        pdof = units.text("angle", v.pdof.value)
        tip(arrow, f"{vid}: delta-V {units.text('speed', v.delta_v.value)}, PDOF {pdof}")
        ax.annotate(f"dV {units.text('speed', v.delta_v.value)}", end, fontsize=8, color=colour)
    ax.set_aspect("equal", adjustable="datalim")
    ax.invert_yaxis()
    ax.set_xlabel(f"x ({units.label('length')}, SAE)")
    ax.set_ylabel(f"y ({units.label('length')}, SAE: down the page)")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=7)


def _draw_fixed_partner(ax: Axes, problem, fit: SolutionFit, units: UnitSystem, tip) -> None:
    """The fixed object where the vehicle strikes it: its reference point is the impact centre less
    the object's own impact centre (as :func:`invrecon.report.impact_diagram.draw_impact` places it)."""
    fixed, ((moving, _),) = problem.structure.fixed_partner, problem.moving
    bodies = _impact_bodies(problem, fit)
    reference = partner_position(np.asarray(problem.known.position[moving]), bodies[moving], bodies[fixed])
    item = problem.case.fixed_object(problem.vehicle_ids[fixed])
    draw_fixed_object(ax, item, reference, float(bodies[fixed].heading), COLOURS[fixed], units, tip)


def draw_impact_at_solution(
    ax: Axes, problem, fit: SolutionFit, units: UnitSystem, tooltips: Tooltips | None = None
) -> None:
    """Both vehicles at impact at the solution ``fit``: outlines, impact centre, crush plane, each
    vehicle's momentum before the impact, the impulse and the delta-V vectors."""
    angle = float(problem.known.crush_plane_angle)
    bodies = _impact_bodies(problem, fit)
    draw_impact(ax, problem.case, bodies, angle, fit.impact, units, momentum=True, tooltips=tooltips)


def _impact_bodies(problem, fit: SolutionFit):
    """The two bodies of the planar impact at the solution ``fit`` (the unknowns set in them)."""
    return impact_vehicles(problem.known, parameters(problem.structure, problem.known, fit.theta))


def _place(units: UnitSystem, x: float, y: float, heading: float) -> str:
    """A position and heading as text: ``x 34.85 ft, y -132.47 ft, heading -995.1 deg``."""
    return f"x {units.text('length', x)}, y {units.text('length', y)}, heading {units.text('angle', heading)}"


def plot_solution(problem, result, path: str | Path, units: UnitSystem = SI) -> None:
    """Draw the reconstruction (:func:`draw_solution`) to ``path``, lengths in ``units``; a case
    without rest evidence has no paths to rest, and its drawing is the impact configuration at the
    solution (:func:`invrecon.report.impact_diagram.draw_impact`)."""
    fit = solution_fit(problem, solution_theta(problem, result))
    figure, axes = plt.subplots(figsize=(8, 8))
    if problem.structure.trajectories:
        draw_solution(axes, problem, result, fit, units)
    else:
        draw_impact_at_solution(axes, problem, fit, units)
    axes.set_title(figure_title(f"{problem.case.name or 'Reconstruction'} ({result.method})", 80), fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=150)
    plt.close(figure)
