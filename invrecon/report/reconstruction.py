"""The reconstruction report: one self-contained HTML page per case (docs/report.md).

:func:`render_report` turns a solved :class:`invrecon.inverse.Problem` into the page: the case with
the source of each value (the case file, a prior file, a class default, a schema default), the
scene, the evidence with its standard deviations; the result with its intervals and how they were
obtained, the crash3 first estimate beside it, the solve's warnings in plain words; each residual
in its own unit; the scale diagrams as inline SVG with hover values; the assumptions the solve made;
and what reproduces it (invrecon's version, the case file's SHA-256, the command line).

The page is a Jinja2 template with autoescaping on, so that no text from a case file (names,
descriptions, sources, references) can add markup or script; its Content-Security-Policy allows no
script and no request, so the page needs no network and runs nothing.
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import math
import platform
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from jinja2 import Environment, PackageLoader, StrictUndefined
from markupsafe import Markup
from pydantic import BaseModel

import invrecon
from invrecon.case import Case, VehicleSpec
from invrecon.case.crush import CrushEvidence
from invrecon.case.solve import UNKNOWN_KINDS
from invrecon.data.priors import crush_stiffness_prior
from invrecon.inverse.problem import (
    LARGE_RESIDUAL,
    RESIDUAL_KINDS,
    Problem,
    Unknown,
    residual_parts,
)
from invrecon.inverse.result import Estimate, Result, active_residuals
from invrecon.report.crush_diagram import draw_crush
from invrecon.report.fit import SolutionFit, solution_fit, solution_theta
from invrecon.report.impact_diagram import COLOURS
from invrecon.report.solve_diagram import ELLIPSE_95, draw_impact_at_solution, draw_solution
from invrecon.report.svg import Tooltips, figure_svg
from invrecon.report.units import UnitSystem
from invrecon.units import SI_UNITS
from invrecon.workflows.impact import position_sources

TEMPLATE = "reconstruction.html.j2"
"""The page's template, beside this module (installed with the package)."""

UNKNOWN_UNIT_KINDS = {
    "speed": "speed",
    "direction": "angle",
    "impact_offset": "length",
    "mass": "mass",
    "yaw_inertia": "yaw_inertia",
}
"""The display kind of each kind of unknown; the others are numbers without a unit."""

_FIELD_KINDS = {
    "x": "length",
    "y": "length",
    "x_sd": "length",
    "y_sd": "length",
    "offset": "length",
    "heading": "angle",
    "heading_sd": "angle",
    "steer": "angle",
    "yaw_rate": "angular_velocity",
    "stop_yaw_rate": "angular_velocity",
    "speed_bounds": "speed",
    "speed_sd": "speed",
    "delta_v_sd": "speed",
    "stop_speed": "speed",
    "max_time": "time",
    "dt": "time",
    "air_density": "density",
}
"""The display kind of the case-file fields that can take a schema default; others are shown as
they are."""

_WHEELS = ("lf", "rf", "lr", "rr")
_WHEEL_NAMES = {"lf": "left front", "rf": "right front", "lr": "left rear", "rr": "right rear"}


class Cell(NamedTuple):
    """A table cell: the text shown, its hover text (the SI value), and whether it is an interval."""

    text: str
    title: str = ""
    interval: bool = False


class Row(NamedTuple):
    """A table row: what it is, its cells and a note (a source, or how a value was obtained)."""

    label: str
    cells: tuple[Cell, ...]
    note: str = ""
    level: str = ""
    bar: float = 0.0
    """The width of a weighted residual's bar [px]."""


@dataclasses.dataclass(frozen=True)
class Figure:
    """A figure of the page: its id, title, caption and inline SVG."""

    id: str
    title: str
    caption: str
    svg: Markup


def _si(kind: str, value: float | None) -> str:
    """The SI text of a value for a hover title."""
    if value is None:
        return ""
    unit = SI_UNITS.get(kind, "")
    return f"{float(value):.6g} {unit}".strip()


def _cell(units: UnitSystem, kind: str, value: float | None, decimals: int | None = None) -> Cell:
    si_kind = "length" if kind == "depth" else kind
    return Cell(units.text(kind, value, decimals), _si(si_kind, value))


def _estimate_cell(units: UnitSystem, kind: str, estimate: Estimate | None) -> Cell:
    """A value with its 95 % interval, ``50.0 mph [48.2, 51.9]``."""
    if estimate is None:
        return Cell("-")
    text = units.text(kind, estimate.value)
    title = _si(kind, estimate.value)
    if estimate.lo is None:
        return Cell(text, title)
    bounds = f"[{units.number(kind, estimate.lo)}, {units.number(kind, estimate.hi)}]"
    return Cell(f"{text} {bounds}", f"{title}, 95 % interval [{estimate.lo:.6g}, {estimate.hi:.6g}]", True)


def _source(model: BaseModel, field: str, path: str) -> str:
    """``case file (path)`` where the case gives the field, else ``schema default``."""
    return f"case file ({path})" if field in model.model_fields_set else "schema default (docs/case-files.md)"


def _unknown_note(problem: Problem, kind: str, vehicle: int = -1) -> str:
    """`` ; an unknown of the solve`` where ``kind`` (of ``vehicle``) is one."""
    for unknown in problem.unknowns:
        if unknown.kind == kind and unknown.vehicle == vehicle:
            return f"; an unknown of the solve ({unknown.name}; prior: {unknown.source})"
    return ""


# ----------------------------------------------------------------------------------------------
# The case


def _vehicle_rows(problem: Problem, units: UnitSystem, spec: VehicleSpec) -> list[Row]:
    path = f"vehicles[{problem.case.vehicles.index(spec)}]"
    i = problem.vehicle_ids.index(spec.id) if spec.id in problem.vehicle_ids else -1
    rows = [Row("name", (Cell(spec.name or "-"),), _source(spec, "name", f"{path}.name"))]
    given = "mass" if spec.mass is not None else "weight"
    rows.append(
        Row(
            "weight" if units.name == "us" else "mass",
            (_cell(units, "mass", spec.mass_kg),),
            f"case file ({path}.{given})" + _unknown_note(problem, "mass", i),
        )
    )
    rows.append(
        Row(
            "yaw moment of inertia",
            (_cell(units, "yaw_inertia", spec.yaw_inertia),),
            f"case file ({path}.yaw_inertia)" + _unknown_note(problem, "yaw_inertia", i),
        )
    )
    for field, label in (
        ("length", "overall length"),
        ("width", "overall width"),
        ("cg_to_front", "CG to front"),
        ("cg_to_front_axle", "CG to front axle"),
        ("cg_to_rear_axle", "CG to rear axle"),
        ("cg_height", "CG height"),
    ):
        if getattr(spec, field) is not None:
            rows.append(
                Row(label, (_cell(units, "length", getattr(spec, field)),), f"case file ({path}.{field})")
            )
    if spec.track is not None or spec.front_track is not None:
        one_track = spec.track is not None
        front, rear = (spec.track, spec.track) if one_track else (spec.front_track, spec.rear_track)
        track_source = (
            f"case file ({path}.track)" if one_track else f"case file ({path}.front_track, rear_track)"
        )
        rows.append(
            Row(
                "track, front / rear",
                (Cell(f"{units.text('length', front)} / {units.text('length', rear)}"),),
                track_source,
            )
        )
    rows.append(
        Row(
            "roll-couple distribution (front)",
            (_cell(units, "dimensionless", spec.roll_couple_distribution, 2),),
            _source(spec, "roll_couple_distribution", f"{path}.roll_couple_distribution"),
        )
    )
    if spec.tires is not None:
        rows.append(
            Row(
                "tire cornering stiffness",
                (_cell(units, "cornering_stiffness", spec.tires.cornering_stiffness),),
                f"case file ({path}.tires.cornering_stiffness)",
            )
        )
        rows.append(
            Row(
                "tire longitudinal stiffness",
                (_cell(units, "force", spec.tires.longitudinal_stiffness),),
                f"case file ({path}.tires.longitudinal_stiffness)",
            )
        )
        rows.append(
            Row(
                "tire friction multiplier",
                (_cell(units, "dimensionless", spec.tires.friction_multiplier, 2),),
                _source(spec.tires, "friction_multiplier", f"{path}.tires.friction_multiplier"),
            )
        )
    for name in _WHEELS:
        wheel = getattr(spec.wheels, name)
        text = wheel.condition
        if wheel.condition != "locked":
            text += f", drag {wheel.drag:.3f} of the wheel load"
        if wheel.condition == "braked":
            text += f", slip {wheel.slip:.2f}"
        if wheel.steer:
            text += f", steer {units.text('angle', wheel.steer)}"
        source = (
            f"case file ({path}.wheels.{name})"
            if "wheels" in spec.model_fields_set and name in spec.wheels.model_fields_set
            else "schema default: free rolling, no drag"
        )
        rows.append(
            Row(
                f"{_WHEEL_NAMES[name]} wheel after the impact",
                (Cell(text),),
                source + _unknown_note(problem, "wheel_drag", i),
            )
        )
    if spec.aerodynamics is not None:
        a = spec.aerodynamics
        rows.append(
            Row(
                "aerodynamic drag (frontal, side)",
                (
                    Cell(
                        f"Cd {a.frontal_drag_coefficient:.2f} on {a.frontal_area:.2f} m², "
                        f"{a.side_drag_coefficient:.2f} on {a.side_area:.2f} m²"
                    ),
                ),
                f"case file ({path}.aerodynamics)",
            )
        )
    if spec.crush is not None:
        rows.extend(_stiffness_rows(problem, units, spec, path, i))
    return rows


def _stiffness_rows(problem: Problem, units: UnitSystem, spec: VehicleSpec, path: str, i: int) -> list[Row]:
    crush = spec.crush
    A, B, G = crush.coefficients()
    if crush.stiffness is not None:
        source = f"case file ({path}.crush.stiffness)"
        g_source = "G = A² / 2B (CRASH3, seed 001 eq. 5)" if crush.stiffness.G is None else source
    else:
        prior = crush_stiffness_prior(crush.stiffness_class, crush.side)
        source = (
            f"class default: priors/crush_stiffness.csv, class {prior.vehicle_class}, {prior.face} "
            f"({prior.source})"
        )
        g_source = source
    note = _unknown_note(problem, "stiffness", i)
    return [
        Row("crush stiffness A", (_cell(units, "force_per_width", A),), source + note),
        Row("crush stiffness B", (_cell(units, "stiffness_per_width", B),), source + note),
        Row("crush stiffness G", (_cell(units, "force", G),), g_source + note),
    ]


def _scene_rows(problem: Problem, units: UnitSystem) -> list[Row]:
    case = problem.case
    rows = [
        Row(
            "tire-road friction",
            (_cell(units, "dimensionless", case.scene.friction, 2),),
            "case file (scene.friction)" + _unknown_note(problem, "friction"),
        ),
        Row(
            "air density",
            (_cell(units, "density", case.scene.air_density),),
            _source(case.scene, "air_density", "scene.air_density"),
        ),
    ]
    for k, zone in enumerate(case.scene.friction_zones):
        rows.append(
            Row(
                f"friction zone {zone.name or k + 1}",
                (Cell(f"friction x {zone.multiplier:.2f} inside a polygon of {len(zone.polygon)} vertices"),),
                f"case file (scene.friction_zones[{k}])",
            )
        )
    return rows


def _impact_rows(problem: Problem, units: UnitSystem) -> list[Row]:
    impact = problem.case.impact
    rows = [
        Row(
            "crush plane angle",
            (_cell(units, "angle", impact.crush_plane_angle),),
            "case file (impact.crush_plane_angle)",
        ),
        Row(
            "restitution",
            (_cell(units, "dimensionless", impact.restitution),),
            "case file (impact.restitution)" + _unknown_note(problem, "restitution"),
        ),
    ]
    if impact.impulse_ratio_fraction is not None:
        rows.append(
            Row(
                "impulse ratio, fraction of the critical (mu / mu0)",
                (_cell(units, "dimensionless", impact.impulse_ratio_fraction),),
                "case file (impact.impulse_ratio_fraction)"
                + _unknown_note(problem, "impulse_ratio_fraction"),
            )
        )
    else:
        rows.append(
            Row(
                "impulse ratio mu",
                (_cell(units, "dimensionless", impact.impulse_ratio),),
                "case file (impact.impulse_ratio)" + _unknown_note(problem, "impulse_ratio"),
            )
        )
    positions = {v.id: v for v in problem.case.solve.vehicles}
    sources = position_sources(problem.case)
    for k, entry in enumerate(impact.vehicles):
        i = problem.vehicle_ids.index(entry.id)
        if i == problem.structure.fixed_partner:
            rows.extend(_fixed_partner_rows(problem, units, k, entry))
            continue
        at = positions[entry.id]
        rows.append(
            Row(
                f"{entry.id}: heading at impact",
                (_cell(units, "angle", entry.heading),),
                f"case file (impact.vehicles[{k}].heading)",
            )
        )
        rows.append(
            Row(
                f"{entry.id}: approach direction",
                (_cell(units, "angle", float(problem.known.direction[i])),),
                f"case file (impact.vehicles[{k}].{'velocity' if entry.velocity is not None else 'heading'})"
                + _unknown_note(problem, "direction", i),
            )
        )
        forward, right = entry.impact_centre
        rows.append(
            Row(
                f"{entry.id}: impact centre (forward, right of the CG)",
                (Cell(f"{units.text('length', forward)}, {units.text('length', right)}"),),
                f"case file (impact.vehicles[{k}].impact_centre)",
            )
        )
        x, y = (float(c) for c in problem.known.position[i])
        rows.append(
            Row(
                f"{entry.id}: CG at impact (x, y)",
                (Cell(f"{units.text('length', x)}, {units.text('length', y)}"),),
                {
                    "given": f"case file (solve.vehicles[{problem.case.solve.vehicles.index(at)}])",
                    "origin": "the origin: the case file gives neither vehicle's position",
                    "placed": "placed by the impact geometry: its impact centre on its partner's",
                }[sources[k]],
            )
        )
        low, high = at.speed_bounds
        rows.append(
            Row(
                f"{entry.id}: impact speed searched in",
                (
                    Cell(
                        f"[{units.number('speed', low)}, {units.number('speed', high)}] "
                        + units.label("speed")
                    ),
                ),
                _source(
                    at,
                    "speed_bounds",
                    f"solve.vehicles[{problem.case.solve.vehicles.index(at)}].speed_bounds",
                ),
            )
        )
    return rows


def _fixed_partner_rows(problem: Problem, units: UnitSystem, k: int, entry) -> list[Row]:
    """The fixed object of ``impact.vehicles[k]``: what it is, and where it is struck."""
    spec = problem.case.fixed_object(entry.id)
    path = f"objects[{problem.case.objects.index(spec)}]"
    forward, right = entry.impact_centre
    return [
        Row(
            f"{entry.id}: fixed object",
            (Cell(f"{_object_kind(spec)}, immovable (infinite mass and yaw inertia)"),),
            f"case file ({path})",
        ),
        Row(
            f"{entry.id}: heading",
            (_cell(units, "angle", entry.heading),),
            f"case file (impact.vehicles[{k}].heading)",
        ),
        Row(
            f"{entry.id}: impact centre (forward, right of its reference point)",
            (Cell(f"{units.text('length', forward)}, {units.text('length', right)}"),),
            f"case file (impact.vehicles[{k}].impact_centre)",
        ),
    ]


def _evidence_rows(problem: Problem, units: UnitSystem) -> list[Row]:
    rows = []
    case = problem.case
    for spec in case.vehicles:
        path = f"vehicles[{case.vehicles.index(spec)}]"
        if spec.rest is not None:
            rest = spec.rest
            for field, kind, sd in (
                ("x", "length", "x_sd"),
                ("y", "length", "y_sd"),
                ("heading", "angle", "heading_sd"),
            ):
                sd_source = "" if sd in rest.model_fields_set else "; sd: schema default"
                rows.append(
                    Row(
                        f"{spec.id}: rest {field}",
                        (_cell(units, kind, getattr(rest, field)), _cell(units, kind, getattr(rest, sd))),
                        f"case file ({path}.rest.{field}){sd_source}",
                    )
                )
        if spec.crush is not None:
            crush = spec.crush
            depths = ", ".join(units.number("depth", d) for d in crush.depths)
            rows.append(
                Row(
                    f"{spec.id}: crush profile ({crush.side})",
                    (
                        Cell(
                            f"C1..C{len(crush.depths)} = {depths} {units.label('depth')} over "
                            f"{units.text('length', crush.width)}, "
                            f"offset {units.text('length', crush.offset)}"
                        ),
                        Cell("-"),
                    ),
                    f"case file ({path}.crush)",
                )
            )
    if problem.crush_available:
        energies = np.asarray(problem.evidence.crush_energy)
        for i, vid in problem.moving:
            rows.append(
                Row(
                    f"{vid}: CRASH3 crush energy of the profile",
                    (_cell(units, "energy", energies[i]), Cell("-")),
                    f"CRASH3 (seed 001, eqs. 2 to 5), {case.vehicle(vid).crush.energy_correction} "
                    "energy correction",
                )
            )
        rows.append(
            Row(
                "crush energy of both profiles"
                if len(problem.moving) == 2
                else "crush energy of the profile",
                (
                    _cell(units, "energy", float(np.sum(energies))),
                    _cell(units, "energy", float(problem.evidence.crush_sd)),
                ),
                f"sd {case.solve.crush_energy_sd:.0%} of the total ("
                + _source(case.solve, "crush_energy_sd", "solve.crush_energy_sd")
                + ")",
            )
        )
    for k, record in enumerate(case.edr):
        if record.speed is not None:
            rows.append(
                Row(
                    f"{record.vehicle}: recorded speed before the impact",
                    (_cell(units, "speed", record.speed), _cell(units, "speed", record.speed_sd)),
                    f"case file (edr[{k}]){'; ' + record.source if record.source else ''}",
                )
            )
        if record.delta_v is not None:
            rows.append(
                Row(
                    f"{record.vehicle}: recorded delta-V ({record.delta_v_component})",
                    (_cell(units, "speed", record.delta_v), _cell(units, "speed", record.delta_v_sd)),
                    f"case file (edr[{k}]){'; ' + record.source if record.source else ''}",
                )
            )
    return rows


# ----------------------------------------------------------------------------------------------
# The result


def _how(result: Result, estimate: Estimate | None, derived: bool) -> str:
    if result.method == "crash3":
        return "closed form (crash3): no interval"
    if estimate is None:
        return "-"
    if estimate.lo is None:
        return "no interval: no unknown of the solve moves it (make stiffness.<id> an unknown to carry one)"
    if derived:
        return "Laplace approximation, delta method"
    return "Laplace approximation"


def _result_rows(problem: Problem, result: Result, units: UnitSystem) -> list[Row]:
    vehicles = [result.vehicles[vid] for _, vid in problem.moving]

    def row(label: str, kind: str, pick, derived: bool = True) -> Row:
        estimates = [pick(v) for v in vehicles]
        cells = tuple(_estimate_cell(units, kind, e) for e in estimates)
        return Row(label, cells, _how(result, estimates[0], derived))

    rows = [
        row("impact speed", "speed", lambda v: v.impact_speed, derived=False),
        row("delta-V", "speed", lambda v: v.delta_v),
        row("delta-V, longitudinal", "speed", lambda v: v.delta_v_longitudinal),
        row("delta-V, lateral", "speed", lambda v: v.delta_v_lateral),
        row("principal direction of force (PDOF)", "angle", lambda v: v.pdof),
        Row("clock direction", tuple(Cell(f"{v.clock} o'clock") for v in vehicles), "from the PDOF"),
        row("energy-equivalent speed (EES)", "speed", lambda v: v.ees),
    ]
    if all(v.separation is not None for v in vehicles):
        rows += [
            row("separation speed", "speed", lambda v: v.separation.speed),
            row("separation velocity, x", "speed", lambda v: v.separation.velocity_x),
            row("separation velocity, y", "speed", lambda v: v.separation.velocity_y),
            row("separation yaw rate", "angular_velocity", lambda v: v.separation.yaw_rate),
        ]
    return rows


def _unknown_rows(problem: Problem, result: Result, units: UnitSystem, theta: np.ndarray) -> list[Row]:
    rows = []
    for j, unknown in enumerate(problem.unknowns):
        kind = UNKNOWN_UNIT_KINDS.get(unknown.kind, "dimensionless")
        estimate = result.unknowns.get(unknown.name, Estimate(float(theta[j])))
        rows.append(
            Row(
                unknown.name,
                (
                    Cell(
                        UNKNOWN_KINDS[unknown.kind].split(" [")[0].replace("each vehicle's", "the vehicle's")
                    ),
                    _estimate_cell(units, kind, estimate),
                    Cell(_prior_text(units, unknown)),
                ),
                unknown.source,
            )
        )
    return rows


def _prior_text(units: UnitSystem, unknown: Unknown) -> str:
    kind = UNKNOWN_UNIT_KINDS.get(unknown.kind, "dimensionless")
    bounds = f"within [{units.number(kind, unknown.lower)}, {units.number(kind, unknown.upper)}]"
    if unknown.prior == "normal":
        spread = f"sd {units.text(kind, unknown.spread)}"
        return f"normal, mean {units.text(kind, unknown.centre)}, {spread}, {bounds}"
    if unknown.prior == "lognormal":
        spread = f"sigma of the log {unknown.spread:.3f}"
        return f"log-normal, median {units.text(kind, unknown.centre)}, {spread}, {bounds}"
    return f"flat {bounds} {units.label(kind)}".rstrip()


def _crash3_rows(problem: Problem, result: Result, units: UnitSystem) -> list[Row]:
    """The crash3 first estimate beside the reported result: impact speed, separation speed and, with
    both crush profiles, the damage-only delta-V against the full delta-V."""
    estimate = result.crash3
    if estimate is None:
        return []
    compared = result.method != "crash3"

    def row(label: str, first: float, reported: float | None, note: str) -> Row:
        difference = "-"
        if compared and reported:
            difference = f"{100.0 * (first - reported) / reported:+.1f} %"
        cells = (_cell(units, "speed", first), _cell(units, "speed", reported), Cell(difference))
        return Row(label, cells, note)

    rows = []
    for i, vid in problem.moving:
        full = result.vehicles[vid]
        rows.append(
            row(
                f"{vid}: impact speed",
                float(estimate.impact_speed[i]),
                full.impact_speed.value,
                estimate.method,
            )
        )
        rows.append(
            row(
                f"{vid}: separation speed",
                float(np.hypot(*estimate.separation_velocity[i])),
                full.separation.speed.value if full.separation is not None else None,
                _separation_note(estimate, i, units),
            )
        )
        if estimate.damage_delta_v is not None:
            note = "damage-only delta-V (seed 001, eqs. 35, 36, times 1 + e)"
            rows.append(row(f"{vid}: delta-V", float(estimate.damage_delta_v[i]), full.delta_v.value, note))
    return rows


def _separation_note(estimate, i: int, units: UnitSystem) -> str:
    """Where the crash3 estimate's separation velocity of vehicle ``i`` came from."""
    if estimate.separation_measured:
        return "measured (solve.vehicles[].separation), no SPIN2 or trajectory option"
    spin2 = units.text("speed", float(np.hypot(*estimate.spin2_velocity[i])))
    iterations = int(estimate.trajectory_iterations[i])
    if bool(estimate.trajectory_converged[i]):
        return f"SPIN2 {spin2}; trajectory option converged in {iterations} iterations"
    return (
        f"SPIN2 {spin2}; trajectory option did not converge in {iterations} iterations: its closest rest kept"
    )


def _fit_rows(problem: Problem, fit: SolutionFit, units: UnitSystem) -> list[Row]:
    """Each residual in its own unit: predicted, measured, difference, sd, weighted."""
    e = problem.evidence
    rows = []
    names = problem.residual_names()
    active = active_residuals(problem)
    parts = [np.asarray(a) for a in residual_parts(e, jnp.asarray(fit.theta), fit.prediction)]
    count = len(RESIDUAL_KINDS)
    for k, (name, used) in enumerate(zip(names, active, strict=True)):
        if not used:
            continue
        weighted = float(fit.residuals[k])
        if k < count:
            kind = RESIDUAL_KINDS[k]
            predicted, measured, sd = (float(part[k]) for part in parts[:3])
            difference = predicted - measured
            if parts[4][k]:
                difference = math.remainder(difference, 2.0 * math.pi)
        else:
            j = k - count
            unknown = problem.unknowns[j]
            kind = UNKNOWN_UNIT_KINDS.get(unknown.kind, "dimensionless")
            predicted, measured = float(fit.theta[j]), unknown.centre
            difference = predicted - measured
            sd = unknown.spread if unknown.prior == "normal" else None
        level = "misfit" if abs(weighted) > LARGE_RESIDUAL else ("notable" if abs(weighted) > 2.0 else "")
        sd_cell = _cell(units, kind, sd) if sd is not None else Cell(f"sigma of the log {unknown.spread:.3f}")
        rows.append(
            Row(
                name,
                (
                    _cell(units, kind, predicted),
                    _cell(units, kind, measured),
                    _cell(units, kind, difference),
                    sd_cell,
                    Cell(f"{weighted:+.2f}", f"{weighted:.6g} standard deviations"),
                ),
                _residual_note(name),
                level,
                min(12.0 * abs(weighted), 60.0),
            )
        )
    return rows


def _residual_note(name: str) -> str:
    if name.endswith(".heading"):
        return "weighted as 2 sin(d/2) / sd: whole turns are not counted"
    if name == "crush_energy":
        return (
            "the impact's normal work to maximum crush, loss / (1 - e^2), against the profiles' "
            "CRASH3 energy before the energy correction"
        )
    if name.startswith("separation."):
        return "measured motion just after the impact"
    if name == "impact.closing":
        return "zero where the impact centres close; positive speeds at which the cars could not collide"
    if name.startswith("prior."):
        return "the unknown against its prior centre"
    if name.startswith("edr."):
        return "event-data-recorder reading"
    return "rest position"


def _status(result: Result) -> dict[str, Any]:
    """The solve's state in plain words: a headline, its level, and the warnings."""
    if result.method == "crash3":
        headline = (
            "The closed-form first estimate (crash3) alone: SPIN2, its trajectory option and linear "
            "momentum. It gives no intervals and is not fitted to all the evidence at once; run the "
            "full solve (--method optax) for the reconstruction."
        )
        level = "notable" if result.converged else "misfit"
        if not result.converged:
            headline = "The closed-form estimate gave no usable impact speed: " + result.message
    elif not result.converged:
        headline = (
            "The solve did not converge. The numbers below are where the search stopped, not a "
            "reconstruction: do not rely on them."
        )
        level = "misfit"
    elif not result.fit_ok:
        misfits = ", ".join(f"{name} ({value:+.1f} sd)" for name, value in result.large_residuals.items())
        headline = (
            f"The solve converged, but the evidence does not fit the model: {misfits} lie beyond "
            f"{LARGE_RESIDUAL:g} standard deviations. Check that evidence and the case's inputs before "
            "relying on the result."
        )
        level = "misfit"
    else:
        headline = (
            "The solve converged and the evidence fits the model: no weighted residual lies beyond "
            f"{LARGE_RESIDUAL:g} standard deviations."
        )
        level = "ok"
    warnings = [_plain_warning(w, result.unknowns) for w in result.warnings]
    return {"headline": headline, "level": level, "detail": result.message, "warnings": warnings}


def _plain_warning(text: str, unknowns: Mapping[str, Any]) -> str:
    """A warning as a sentence: capitalised, unless it starts with an unknown's name (``speed.v2``,
    ``friction``), which keeps its spelling."""
    if text.split(" ", 1)[0].rstrip(":") in unknowns:
        return text
    if text.startswith("not identifiable:"):
        return "Not identifiable: " + text.removeprefix("not identifiable: ")
    if text.startswith("another basin:"):
        return (
            "Another set of impact speeds also fits (another basin of the objective): "
            + text.removeprefix("another basin: ")
            + ". The one reported fits best."
        )
    return text[:1].upper() + text[1:]


# ----------------------------------------------------------------------------------------------
# Assumptions and defaults


def _defaults(model: BaseModel, path: str, units: UnitSystem) -> list[str]:
    """The fields of ``model`` (recursively) that took a schema default, as ``path = value``."""
    taken = []
    for name in type(model).model_fields:
        value = getattr(model, name)
        dotted = f"{path}.{name}" if path else name
        if name in model.model_fields_set:
            if isinstance(value, BaseModel):
                taken += _defaults(value, dotted, units)
            elif isinstance(value, list):
                for k, item in enumerate(value):
                    if isinstance(item, BaseModel):
                        taken += _defaults(item, f"{dotted}[{k}]", units)
            elif isinstance(value, dict):
                for key, item in value.items():
                    if isinstance(item, BaseModel):
                        taken += _defaults(item, f"{dotted}.{key}", units)
            continue
        if isinstance(value, BaseModel):
            taken += [f"{dotted}: the default table" + _default_fields(value, units)]
            continue
        if value is None or value == 0 or isinstance(value, str | list | dict) or _unused(model, name):
            continue
        taken.append(f"{dotted} = {_shown(units, name, value)}")
    return taken


def _unused(model: BaseModel, name: str) -> bool:
    """Whether a field has no effect on the solve (the friction of the revised energy correction,
    where the CRASH3 correction is used)."""
    return isinstance(model, CrushEvidence) and name == "friction" and model.energy_correction != "revised"


def _default_fields(model: BaseModel, units: UnitSystem) -> str:
    shown = [
        f"{name} = {_shown(units, name, getattr(model, name))}"
        for name in type(model).model_fields
        if getattr(model, name) not in (None, 0, "")
        and not isinstance(getattr(model, name), BaseModel | list)
    ]
    return f" ({', '.join(shown)})" if shown else ""


def _shown(units: UnitSystem, name: str, value: Any) -> str:
    kind = _FIELD_KINDS.get(name)
    if kind is None or isinstance(value, bool | str):
        return f"{value:.4g}" if isinstance(value, float) else str(value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(f"{units.value(kind, v):.4g}" for v in value) + f"] {units.label(kind)}"
    return f"{units.value(kind, value):.4g} {units.label(kind)}"


def _models(problem: Problem, result: Result, units: UnitSystem) -> list[str]:
    settings = problem.structure.settings
    models = [
        "Planar impact mechanics (Brach; SAE 2020-01-0639, Appendix A): impulse at the impact centre, "
        + (
            "impulse ratio as a fraction of the critical ratio mu0"
            if problem.structure.impulse_kind == "fraction"
            else "impulse ratio mu = P_t / P_n"
        )
        + ", restitution along the normal of the crush plane.",
        "Post-impact trajectories: planar 3-DOF vehicle with four tires (Fiala side force inside the "
        "friction circle, brake slip and locked wheels, quasi-static load transfer), fourth-order "
        f"Runge-Kutta with dt = {settings.dt:g} s, at rest when the speed is below "
        f"{_shown(units, 'stop_speed', settings.stop_speed)} and the yaw rate below "
        f"{_shown(units, 'stop_yaw_rate', settings.stop_yaw_rate)}, at most {settings.max_time:g} s "
        "(docs/trajectory.md).",
        "Rest headings compared as 2 sin(d/2) / sd: the scene shows the final orientation, not the "
        "number of turns.",
    ]
    if problem.crush_available:
        models.append(
            "Crush energy: CRASH3 (seed 001, eqs. 2 to 5) of each measured profile times its stiffness "
            "scale, against the impact's normal energy loss, with an sd of "
            f"{problem.case.solve.crush_energy_sd:.0%} of the profiles' energy."
        )
    start = "the crash3 first estimate" if result.crash3 is not None else "the case's speeds ([impact])"
    seeds = "a Sobol screening of the speeds"
    if problem.structure.trajectories:
        seeds = "other turn counts of the rest headings, " + seeds
    methods = {
        "optax": (
            f"Solver: optax Adam steps then Levenberg-Marquardt, from {start} and "
            f"{problem.case.solve.starts - 1} further start(s) ({seeds}); the best optimum is reported."
        ),
        "casadi": f"Solver: IPOPT (CasADi) on the same objective with JAX's derivatives, from {start}.",
        "crash3": "Method: the closed-form crash3 estimate alone.",
    }
    models.append(methods[result.method])
    if result.method != "crash3":
        models.append(
            "Intervals: 95 %, the Laplace approximation at the optimum (covariance (J^T J)^-1 of the "
            "weighted residuals, priors included) and the delta method for derived quantities."
        )
    if result.crash3 is not None:
        condition = result.crash3.condition_number
        split = "" if condition is None else f" (condition number {condition:.3g})"
        models.append(f"First estimate: {result.crash3.method}{split}.")
    return models


def _fixed(problem: Problem, units: UnitSystem) -> list[str]:
    """The inputs of the forward chain that are not unknowns, held at the case's values."""
    kinds = {(u.kind, u.vehicle) for u in problem.unknowns}
    fixed = []
    for i, vid in problem.moving:
        for kind, label, value, unit_kind in (
            ("mass", "mass", float(problem.known.mass[i]), "mass"),
            ("yaw_inertia", "yaw inertia", float(problem.known.yaw_inertia[i]), "yaw_inertia"),
            ("direction", "approach direction", float(problem.known.direction[i]), "angle"),
        ):
            if (kind, i) not in kinds:
                fixed.append(f"{vid}: {label} {units.text(unit_kind, value)}")
        if problem.crush_available and ("stiffness", i) not in kinds:
            fixed.append(f"{vid}: crush stiffness as given (scale 1)")
        if ("wheel_drag", i) not in kinds:
            fixed.append(f"{vid}: wheel drag as given")
    for kind, label in (
        ("restitution", "restitution"),
        ("impulse_ratio_fraction", "impulse ratio fraction"),
        ("impulse_ratio", "impulse ratio"),
        ("friction", "tire-road friction"),
    ):
        if (
            (kind, -1) not in kinds
            and (kind != "impulse_ratio_fraction" or problem.structure.impulse_kind == "fraction")
            and (kind != "impulse_ratio" or problem.structure.impulse_kind == "ratio")
        ):
            value = {
                "restitution": problem.known.restitution,
                "impulse_ratio_fraction": problem.known.impulse,
                "impulse_ratio": problem.known.impulse,
                "friction": problem.known.friction,
            }[kind]
            fixed.append(f"{label} {float(value):.3g}")
    if ("impact_offset", -1) not in kinds:
        fixed.append("impact centre as given (no shift along the crush plane)")
    return fixed


# ----------------------------------------------------------------------------------------------
# Figures


def _trajectories_figure(problem: Problem, result: Result, fit: SolutionFit, units: UnitSystem) -> Figure:
    """Each moving vehicle from impact along its fitted path to rest (:func:`draw_solution`)."""
    tips = Tooltips()
    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    draw_solution(ax, problem, result, fit, units, tooltips=tips)
    return Figure(
        "trajectories",
        "The trajectories to rest",
        "Each vehicle from its position at impact (filled) along its fitted path, with its outline "
        "every 0.5 s, to its fitted rest (solid outline) beside the measured rest (dashed) and the "
        f"95 % region of the measured rest position (ellipse, {ELLIPSE_95:.2f} sd); SAE axes, x to "
        "the right and y down the page. Hover over an outline for the time, speed and yaw rate.",
        Markup(figure_svg(fig, "trajectories", tips, "Scale diagram of the trajectories to rest")),
    )


def _at_impact(problem: Problem) -> str:
    """What the impact figure shows: both vehicles, or the vehicle and the fixed object it strikes."""
    if problem.structure.fixed_partner is None:
        return "Both vehicles at impact"
    item = problem.case.fixed_object(problem.vehicle_ids[problem.structure.fixed_partner])
    return f"The vehicle at impact and the fixed {_object_kind(item)} it strikes"


def _object_kind(item) -> str:
    """A fixed object's kind in words: ``rigid barrier``, ``pole``."""
    return item.kind.replace("_", " ")


def _figures(problem: Problem, result: Result, fit: SolutionFit, units: UnitSystem) -> list[Figure]:
    figures = []
    tips = Tooltips()
    fig, ax = plt.subplots(figsize=(7.0, 6.0))
    draw_impact_at_solution(ax, problem, fit, units, tooltips=tips)
    at = (
        "the solution"
        if result.method != "crash3"
        else "the crash3 impact speeds with the case's other inputs"
    )
    figures.append(
        Figure(
            "impact",
            "The impact configuration",
            f"{_at_impact(problem)}, to scale, at {at}: outlines (dotted: the forward axis), centres of "
            "mass (+), the impact centre and the crush plane, each vehicle's momentum before the impact "
            "(dashed) and the impulse on the first vehicle on one scale, and the delta-V vectors; SAE "
            "axes, x to the right and y down the page. Hover over an element for its value.",
            Markup(figure_svg(fig, "impact", tips, "Scale diagram of the impact configuration")),
        )
    )
    if problem.structure.trajectories:  # without rest evidence the chain ends at separation
        figures.append(_trajectories_figure(problem, result, fit, units))
    crushed = [(i, vid) for i, vid in problem.moving if problem.case.vehicle(vid).crush is not None]
    if crushed:
        tips = Tooltips()
        fig, axes = plt.subplots(1, len(crushed), figsize=(3.6 * len(crushed), 5.0), squeeze=False)
        for ax, (i, vid) in zip(axes.flat, crushed, strict=True):
            spec = problem.case.vehicle(vid)
            energy = float(problem.evidence.crush_energy[i]) if problem.crush_available else None
            draw_crush(
                ax,
                spec,
                units,
                COLOURS[i],
                pdof=result.vehicles[vid].pdof.value,
                energy=energy,
                tooltips=tips,
            )
            ax.set_title(vid, fontsize=10)
        fig.tight_layout()
        figures.append(
            Figure(
                "crush",
                "The crush profiles",
                "Each measured profile drawn to scale on its vehicle's outline (front up): the crushed "
                "area in red with the depths C1..Cn, and the reconstructed principal direction of force "
                "at the damage centroid. Hover over a depth for its value.",
                Markup(figure_svg(fig, "crush", tips, "Crush profiles on the vehicle outlines")),
            )
        )
    return figures


# ----------------------------------------------------------------------------------------------
# The page


def _environment() -> Environment:
    return Environment(
        loader=PackageLoader("invrecon.report", ""),
        autoescape=True,
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def file_sha256(path: str | Path) -> str:
    """The SHA-256 of a file's bytes, in hex."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def render_report(
    problem: Problem,
    result: Result,
    units: UnitSystem,
    *,
    case_path: str | Path,
    command: str,
    fit: SolutionFit | None = None,
) -> str:
    """The HTML page of a solved problem.

    Parameters
    ----------
    problem : the problem that was solved.
    result : its result (any method).
    units : the unit system of every table and figure.
    case_path : the case file (its SHA-256 goes in the page).
    command : the command line that reproduces the report.
    fit : :func:`invrecon.report.fit.solution_fit` at the result's solution, where already run.
    """
    theta = solution_theta(problem, result)
    if fit is None:
        fit = solution_fit(problem, theta)
    case: Case = problem.case
    vehicles = [
        {"id": spec.id, "name": spec.name, "rows": _vehicle_rows(problem, units, spec)}
        for spec in case.vehicles
    ]
    priors = [f"{u.name}: {_prior_text(units, u)}; source: {u.source}" for u in problem.unknowns]
    context = {
        "title": case.name or Path(case_path).name,
        "case": case,
        "units": units,
        "generated": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "status": _status(result),
        "result": result,
        "vehicle_ids": [vid for _, vid in problem.moving],
        "vehicles": vehicles,
        "scene": _scene_rows(problem, units),
        "impact": _impact_rows(problem, units),
        "evidence": _evidence_rows(problem, units),
        "results": _result_rows(problem, result, units),
        "unknowns": _unknown_rows(problem, result, units, theta),
        "crash3": _crash3_rows(problem, result, units),
        "fit": _fit_rows(problem, fit, units),
        "large_residual": LARGE_RESIDUAL,
        "figures": _figures(problem, result, fit, units),
        "priors": priors,
        "fixed": _fixed(problem, units),
        "defaults": _defaults(case, "", units),
        "models": _models(problem, result, units),
        "reproduce": {
            "version": invrecon.__version__,
            "sha256": file_sha256(case_path),
            "case_path": str(case_path),
            "command": command,
            "python": platform.python_version(),
            "jax": jax.__version__,
        },
    }
    return _environment().get_template(TEMPLATE).render(context)


def write_report(
    path: str | Path,
    problem: Problem,
    result: Result,
    units: UnitSystem,
    *,
    case_path: str | Path,
    command: str,
    fit: SolutionFit | None = None,
) -> int:
    """Write the page of :func:`render_report` to ``path`` (UTF-8); return its size [bytes]."""
    data = render_report(problem, result, units, case_path=case_path, command=command, fit=fit).encode(
        "utf-8"
    )
    Path(path).write_bytes(data)
    return len(data)
