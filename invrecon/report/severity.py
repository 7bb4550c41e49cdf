"""Figures of occupant severity: the crash pulse, and the occupant's motion relative to the vehicle."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy.integrate import cumulative_trapezoid

from invrecon.report.units import UnitSystem
from invrecon.units import STANDARD_GRAVITY
from invrecon.workflows.severity import OccupantSeverity

MILLISECOND = 1e-3
"""One millisecond [s]."""


@dataclass(frozen=True)
class PulsePanel:
    """One record to draw: its title, the vehicle's acceleration in SAE axes [m/s^2] sampled at
    ``time_step`` [s] from ``start_time`` [s], and its criteria."""

    title: str
    time_step: float
    start_time: float
    acceleration_x: np.ndarray
    acceleration_y: np.ndarray
    severity: OccupantSeverity


def _relative_motion(acceleration: np.ndarray, time_step: float, until: float):
    """Times [s, from the first sample], and the free occupant's displacement relative to the vehicle
    [m], ``-double integral of a`` (seed 000, eqs. 72, 73), continued at the last relative velocity
    after the record up to ``until``."""
    time = np.arange(acceleration.size) * time_step
    velocity = -cumulative_trapezoid(acceleration, dx=time_step, initial=0.0)
    displacement = cumulative_trapezoid(velocity, dx=time_step, initial=0.0)
    end = time[-1]
    if math.isfinite(until) and until > end:
        later = np.linspace(end, until, 50)[1:]
        displacement = np.concatenate([displacement, displacement[-1] + velocity[-1] * (later - end)])
        time = np.concatenate([time, later])
    return time, displacement


def plot_pulses(panels: Sequence[PulsePanel], path: str | Path, units: UnitSystem) -> None:
    """The pulse (top, in g) and the occupant's motion relative to the vehicle (bottom, in the
    ``deflection`` unit of ``units``), one column a record.

    The motion is the free occupant's displacement in each direction, ``-double integral of a``,
    drawn until it reaches the flail distance (dashed) at the occupant impact (marked with its
    velocity in the ``occupant_velocity`` unit), continued after the record at its last relative
    velocity.
    """
    travel = units.unit("deflection")
    count = len(panels)
    fig, axes = plt.subplots(2, count, figsize=(6 * count, 7), squeeze=False)
    for column, panel in enumerate(panels):
        top, bottom = axes[0, column], axes[1, column]
        severity = panel.severity
        time = panel.start_time + np.arange(panel.acceleration_x.size) * panel.time_step
        for component, label, colour in (
            (panel.acceleration_x, "x (longitudinal)", "C0"),
            (panel.acceleration_y, "y (lateral)", "C1"),
        ):
            top.plot(time / MILLISECOND, component / STANDARD_GRAVITY, color=colour, label=label)
        top.axhline(0.0, color="0.6", lw=0.8)
        top.set_ylabel("vehicle acceleration [g]")
        top.set_title(panel.title, fontsize=10)
        top.legend(fontsize=8)
        top.grid(alpha=0.3)
        for k, (component, label, colour) in enumerate(
            ((panel.acceleration_x, "x", "C0"), (panel.acceleration_y, "y", "C1"))
        ):
            impact = severity.impact_time[k]
            motion_time, displacement = _relative_motion(component, panel.time_step, impact)
            shown = motion_time <= impact + 0.5 * panel.time_step
            bottom.plot(
                (panel.start_time + motion_time[shown]) / MILLISECOND,
                displacement[shown] / travel.size,
                color=colour,
                label=f"occupant {label}",
            )
            flail = severity.flail_distance[k] / travel.size
            bottom.axhline(flail, color=colour, ls="--", lw=0.8)
            bottom.axhline(-flail, color=colour, ls="--", lw=0.8)
            if math.isfinite(impact):
                side = math.copysign(flail, displacement[shown][-1])
                bottom.plot((panel.start_time + impact) / MILLISECOND, side, "o", color=colour)
                bottom.annotate(
                    units.text("occupant_velocity", severity.impact_velocity[k]),
                    ((panel.start_time + impact) / MILLISECOND, side),
                    textcoords="offset points",
                    xytext=(4, 4),
                    fontsize=8,
                    color=colour,
                )
        bottom.axhline(0.0, color="0.6", lw=0.8)
        bottom.set_xlabel("time [ms]")
        bottom.set_ylabel(f"occupant relative to vehicle [{travel.label}]")
        bottom.legend(fontsize=8)
        bottom.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
