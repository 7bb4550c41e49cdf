"""``invrecon roadside MODEL``: seed 000's roadside hardware models (attenuators, sand barrels, breakaway
supports, the rigid pole, the Olson barrier model, rollover at a barrier, the guardrail post)."""

from __future__ import annotations

import math
import re
from typing import Annotated, Any

import typer
from rich.table import Table

from invrecon.cli._common import JsonOption, UnitsOption, fail, print_json, read_units, stdout
from invrecon.cli._quantity import non_negative, positive, quantity, weight
from invrecon.units import STANDARD_GRAVITY

roadside_app = typer.Typer(
    help="Roadside hardware: attenuators, sand barrels, breakaway supports, poles, barriers, posts.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

TABLE_13_SAND = "400, 400, 800, 1400, 2800, 2800, 4200 lbf"
"""Seed 000, Table 13: the sand each row engages for a 7.5 ft wide car."""

WeightOption = Annotated[
    str, typer.Option("--weight", help="Vehicle weight or mass, e.g. '4500 lbf'.", show_default=False)
]
SpeedOption = Annotated[str, typer.Option("--speed", help="Impact speed, e.g. '60 mph'.", show_default=False)]
FlailOption = Annotated[str, typer.Option("--flail-distance", help="NCHRP 230 longitudinal flail distance.")]
LimitsOption = Annotated[
    str,
    typer.Option(
        "--limits",
        help=(
            "design: the NCHRP 230 design values that seed 000 judges Tables 12 and 16 by (30 ft/s, 15 g); "
            "limit: the limiting values (40 ft/s, 20 g)."
        ),
    ),
]
AngleOption = Annotated[
    str,
    typer.Option("--angle", help="Impact angle between the path and the barrier face.", show_default=False),
]
CrushStiffnessOption = Annotated[
    str, typer.Option("--stiffness", help="Vehicle crush stiffness (seed 000, section 5: 18,000 lb/ft).")
]


def _stop_limits(name: str, design) -> tuple[Any, str]:
    """The occupant risk values a stop is judged against, and their description."""
    from invrecon.models.occupant import NCHRP230_LONGITUDINAL_LIMIT

    if name == "design":
        return design
    if name == "limit":
        return NCHRP230_LONGITUDINAL_LIMIT, "NCHRP 230 limiting values, longitudinal (seed 000, section 6b)"
    raise fail(f"--limits = {name!r}: use design or limit")


def _deceleration_design():
    from invrecon.models.occupant import NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES

    return (
        NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES,
        "NCHRP 230 design values, vehicle deceleration devices (seed 000, Table 9), as Tables 12 and 16 "
        "judge",
    )


def _limits_payload(name: str, values, description: str) -> dict[str, Any]:
    from invrecon.models.roadside import JUDGEMENT_MARGIN

    return {
        "values": name,
        "description": description,
        "delta_v_mps": values.impact_velocity,
        "ridedown_g": values.ridedown_acceleration / STANDARD_GRAVITY,
        "margin": JUDGEMENT_MARGIN,
    }


def _number(value) -> float | None:
    """A model output as a float for JSON; None where it is infinite (no such event)."""
    number = float(value)
    if math.isinf(number):
        return None
    if math.isnan(number):
        raise fail("the model returned NaN", 1)
    return number


def _stop_payload(model: str, result, limits: tuple[str, Any, str]) -> dict[str, Any]:
    """The JSON of an :class:`~invrecon.models.roadside.AttenuatorImpact`."""
    name, values, description = limits
    return {
        "model": model,
        "delta_v_mps": _number(result.impact_velocity),
        "impact_time_s": _number(result.impact_time),
        "ridedown_g": _number(result.ridedown_acceleration) / STANDARD_GRAVITY,
        "deflection_m": _number(result.stopping_distance),
        "peak_force_n": _number(result.peak_force),
        "stopping_time_s": _number(result.stopping_time),
        "passes": bool(result.passes),
        "limits": _limits_payload(name, values, description),
    }


def _stop_rows(payload: dict[str, Any], units) -> list[tuple[str, str]]:
    limits = payload["limits"]
    judged = (
        f"{units.text('occupant_velocity', limits['delta_v_mps'], trim=True)}, "
        f"{units.text('acceleration', limits['ridedown_g'] * STANDARD_GRAVITY, trim=True)}"
    )
    return [
        ("delta-V at occupant impact", units.text("occupant_velocity", payload["delta_v_mps"])),
        ("occupant impact time", _seconds(units, payload["impact_time_s"])),
        ("ridedown", units.text("acceleration", payload["ridedown_g"] * STANDARD_GRAVITY)),
        ("deflection", units.text("length", payload["deflection_m"])),
        ("peak force", units.text("force", payload["peak_force_n"])),
        ("stopping time", _seconds(units, payload["stopping_time_s"])),
        (f"judged against ({limits['values']})", judged),
        ("passes", "pass" if payload["passes"] else "fail"),
    ]


def _seconds(units, value: float | None) -> str:
    return units.text("time", value, 4)


def _show(title: str, payload: dict[str, Any], rows: list[tuple[str, str]], json_output: bool) -> None:
    if json_output:
        print_json(payload)
        return
    table = Table(title=title)
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for label, text in rows:
        table.add_row(label, text)
    stdout.print(table)


def _stop(mass_text: str, speed_text: str) -> tuple[float, float]:
    return weight(mass_text), positive(speed_text, "speed", "--speed", "the impact speed")


@roadside_app.command("attenuator")
def attenuator(
    weight_text: WeightOption,
    speed: SpeedOption,
    force: Annotated[
        str, typer.Option("--force", help="Constant retarding force, e.g. '23600 lbf'.", show_default=False)
    ],
    damping: Annotated[
        str | None,
        typer.Option("--damping", help="Viscous damping on top of the force, e.g. '375 lbf*s/ft'."),
    ] = None,
    flail_distance: FlailOption = "2 ft",
    limits: LimitsOption = "design",
    json_output: JsonOption = False,
    units: UnitsOption = "us",
) -> None:
    """A vehicle stopped by a constant-force attenuator, with damping if given (seed 000, section 8a)."""
    system = read_units(units)
    from invrecon.config import enable_float64
    from invrecon.models.roadside import constant_force_attenuator, damped_attenuator

    mass, impact_speed = _stop(weight_text, speed)
    retarding = positive(force, "force", "--force", "the retarding force")
    flail = positive(flail_distance, "length", "--flail-distance", "the flail distance")
    values, description = _stop_limits(limits, _deceleration_design())
    enable_float64()
    if damping is None:
        result = constant_force_attenuator(mass, impact_speed, retarding, flail, limits=values)
        model = "constant-force attenuator (seed 000, eqs. 114-121)"
    else:
        coefficient = non_negative(damping, "damping", "--damping", "the damping coefficient")
        result = damped_attenuator(mass, impact_speed, retarding, coefficient, flail, limits=values)
        model = "constant force with damping (seed 000, eqs. 122-125)"
    payload = _stop_payload(model, result, (limits, values, description))
    _show(f"Attenuator: {model}", payload, _stop_rows(payload, system), json_output)


@roadside_app.command("shaped-attenuator")
def shaped_attenuator(
    weight_text: WeightOption,
    speed: SpeedOption,
    initial_force: Annotated[
        str, typer.Option("--initial-force", help="Force up to the plateau length.", show_default=False)
    ],
    plateau_length: Annotated[
        str, typer.Option("--plateau-length", help="Deflection at the initial force.", show_default=False)
    ],
    stiffness: Annotated[
        str, typer.Option("--stiffness", help="Slope of the force beyond the plateau.", show_default=False)
    ],
    flail_distance: FlailOption = "2 ft",
    limits: LimitsOption = "design",
    json_output: JsonOption = False,
    units: UnitsOption = "us",
) -> None:
    """A vehicle stopped by a constant-then-rising force (seed 000, section 8a(2), Figure 57)."""
    system = read_units(units)
    from invrecon.config import enable_float64
    from invrecon.models.roadside import shaped_force_attenuator

    mass, impact_speed = _stop(weight_text, speed)
    force = positive(initial_force, "force", "--initial-force", "the initial force")
    plateau = non_negative(plateau_length, "length", "--plateau-length", "the plateau length")
    slope = positive(stiffness, "force_per_width", "--stiffness", "the force-deflection slope")
    flail = positive(flail_distance, "length", "--flail-distance", "the flail distance")
    values, description = _stop_limits(limits, _deceleration_design())
    enable_float64()
    result = shaped_force_attenuator(mass, impact_speed, force, plateau, slope, flail, limits=values)
    model = "shaped force-deflection attenuator (seed 000, section 8a(2))"
    payload = _stop_payload(model, result, (limits, values, description))
    _show(f"Attenuator: {model}", payload, _stop_rows(payload, system), json_output)


def _sand_masses(text: str) -> list[float]:
    """The sand of each row [kg] from a comma-separated list; a unit on the last item applies to the
    items without one (``"400, 400, 800 lbf"``)."""
    items = [item.strip() for item in text.split(",")]
    if not items or not items[-1]:
        raise fail(f"--sand = {text!r}: give the sand of each row, e.g. {TABLE_13_SAND!r}")
    last = items[-1].split(maxsplit=1)
    unit = last[1] if len(last) == 2 else ""
    masses = []
    for k, item in enumerate(items):
        full = item if (" " in item or not unit) else f"{item} {unit}"
        masses.append(non_negative(full, "mass", f"--sand[{k}]", "the sand of a row"))
    return masses


@roadside_app.command("sand-barrels")
def sand_barrels(
    weight_text: WeightOption,
    speed: SpeedOption,
    sand: Annotated[
        str,
        typer.Option("--sand", help="Sand each row engages, front to back (default: seed 000, Table 13)."),
    ] = TABLE_13_SAND,
    diameter: Annotated[str, typer.Option("--diameter", help="Barrel diameter.")] = "3 ft",
    spacing: Annotated[str, typer.Option("--spacing", help="Gap between rows.")] = "0.5 ft",
    stop_speed: Annotated[
        str, typer.Option("--stop-speed", help="Speed at which the vehicle counts as stopped.")
    ] = "5 mph",
    flail_distance: FlailOption = "2 ft",
    limits: LimitsOption = "design",
    json_output: JsonOption = False,
    units: UnitsOption = "us",
) -> None:
    """A head-on impact into a sand-barrel array, row by row (seed 000, section 8b, Tables 13-16)."""
    system = read_units(units)
    import numpy as np

    from invrecon.config import enable_float64
    from invrecon.models.roadside import sand_barrel_array

    mass, impact_speed = _stop(weight_text, speed)
    masses = _sand_masses(sand)
    row_diameter = positive(diameter, "length", "--diameter", "the barrel diameter")
    gap = non_negative(spacing, "length", "--spacing", "the row spacing")
    stopped = non_negative(stop_speed, "speed", "--stop-speed", "the stop speed")
    flail = positive(flail_distance, "length", "--flail-distance", "the flail distance")
    values, description = _stop_limits(limits, _deceleration_design())
    enable_float64()
    result = sand_barrel_array(
        mass, impact_speed, np.asarray(masses), row_diameter, gap, stopped, flail, limits=values
    )
    model = "sand-barrel array (seed 000, eqs. 126-131)"
    payload = _stop_payload(model, result.occupant, (limits, values, description))
    payload["rows"] = [
        {
            "sand_kg": masses[k],
            "entry_speed_mps": float(result.entry_speed[k]),
            "exit_speed_mps": float(result.exit_speed[k]),
            "deceleration_g": float(result.deceleration[k]) / STANDARD_GRAVITY,
            "start_time_s": float(result.start_time[k]),
            "end_time_s": float(result.end_time[k]),
        }
        for k in range(len(masses))
    ]
    rows = _stop_rows(payload, system) + [
        (
            f"row {k + 1} exit speed",
            f"{system.text('speed', row['exit_speed_mps'])}, "
            f"{system.text('acceleration', row['deceleration_g'] * STANDARD_GRAVITY, 1)}",
        )
        for k, row in enumerate(payload["rows"])
    ]
    _show(f"Attenuator: {model}", payload, rows, json_output)


@roadside_app.command("breakaway")
def breakaway(
    weight_text: WeightOption,
    speed: SpeedOption,
    breakaway_force: Annotated[
        str, typer.Option("--breakaway-force", help="Force at which the base breaks.", show_default=False)
    ],
    pole_weight: Annotated[
        str, typer.Option("--pole-weight", help="Weight or mass of the support.", show_default=False)
    ],
    pole_radius_of_gyration: Annotated[
        str,
        typer.Option(
            "--pole-radius-of-gyration", help="Its radius of gyration about its CG.", show_default=False
        ),
    ],
    impact_arm: Annotated[
        str, typer.Option("--impact-arm", help="From its CG to the struck point.", show_default=False)
    ],
    stiffness: CrushStiffnessOption = "18000 lbf/ft",
    fracture_energy: Annotated[
        str | None, typer.Option("--fracture-energy", help="Breakaway fracture energy, e.g. '1250 ft*lbf'.")
    ] = None,
    base_displacement: Annotated[
        str | None,
        typer.Option(
            "--base-displacement",
            help="Base travel to fracture; BFE = 0.5 F_b D (instead of --fracture-energy).",
        ),
    ] = None,
    base_speed_ratio: Annotated[
        str, typer.Option("--base-speed-ratio", help="Base speed at breakaway over the vehicle's.")
    ] = "0.5",
    separation_ratio: Annotated[
        str, typer.Option("--separation-ratio", help="Struck point's speed at separation over the vehicle's.")
    ] = "1.1",
    json_output: JsonOption = False,
    units: UnitsOption = "us",
) -> None:
    """The three-phase delta-V of breaking a support away (seed 000, section 9, eqs. 139-168)."""
    system = read_units(units)
    from invrecon.config import enable_float64
    from invrecon.models.occupant import NCHRP230_DESIGN_SIGN_AND_LUMINAIRE_SUPPORTS
    from invrecon.models.roadside import (
        breakaway_crush_delta_v_approximate,
        breakaway_support,
        triangular_fracture_energy,
    )
    from invrecon.workflows.severity import within

    mass, impact_speed = _stop(weight_text, speed)
    force = positive(breakaway_force, "force", "--breakaway-force", "the breakaway force")
    crush = positive(stiffness, "force_per_width", "--stiffness", "the crush stiffness")
    if (fracture_energy is None) == (base_displacement is None):
        raise fail("give the breakaway fracture energy as one of --fracture-energy or --base-displacement")
    if fracture_energy is not None:
        energy = non_negative(fracture_energy, "energy", "--fracture-energy", "the fracture energy")
    else:
        travel = non_negative(base_displacement, "length", "--base-displacement", "the base displacement")
        energy = float(triangular_fracture_energy(force, travel))
    ratio = positive(base_speed_ratio, "dimensionless", "--base-speed-ratio", "the base speed ratio")
    pole_mass = non_negative(pole_weight, "mass", "--pole-weight", "the support's weight")
    radius = positive(
        pole_radius_of_gyration, "length", "--pole-radius-of-gyration", "the radius of gyration"
    )
    arm = non_negative(impact_arm, "length", "--impact-arm", "the impact arm")
    separation = non_negative(separation_ratio, "dimensionless", "--separation-ratio", "the separation ratio")
    enable_float64()
    result = breakaway_support(
        mass, impact_speed, force, crush, energy, ratio, pole_mass, radius, arm, separation
    )
    design = NCHRP230_DESIGN_SIGN_AND_LUMINAIRE_SUPPORTS
    payload = {
        "model": "breakaway support in three phases (seed 000, eqs. 166-168)",
        "delta_v_mps": float(result.delta_v),
        "crush_delta_v_mps": float(result.crush_delta_v),
        "crush_delta_v_approximate_mps": float(
            breakaway_crush_delta_v_approximate(mass, impact_speed, force, crush)
        ),
        "fracture_delta_v_mps": float(result.fracture_delta_v),
        "push_delta_v_mps": float(result.push_delta_v),
        "fracture_energy_j": energy,
        "contact_duration_s": float(result.contact_duration),
        "stopped": bool(result.stopped),
        "passes": within(float(result.delta_v), design.impact_velocity),
        "limits": {
            "values": "design",
            "description": "NCHRP 230 design value, breakaway sign and luminaire supports "
            "(seed 000, Table 9)",
            "delta_v_mps": design.impact_velocity,
        },
    }
    rows = [
        ("delta-V", system.text("occupant_velocity", payload["delta_v_mps"], 2)),
        ("  crush to the breakaway force", system.text("occupant_velocity", payload["crush_delta_v_mps"], 2)),
        ("  fracture", system.text("occupant_velocity", payload["fracture_delta_v_mps"], 2)),
        ("  pushing the support", system.text("occupant_velocity", payload["push_delta_v_mps"], 2)),
        ("fracture energy", system.text("energy", energy)),
        ("contact duration", _seconds(system, payload["contact_duration_s"])),
        ("stopped before breakaway", str(payload["stopped"])),
        (
            f"passes ({system.text('occupant_velocity', design.impact_velocity, trim=True)})",
            "pass" if payload["passes"] else "fail",
        ),
    ]
    _show("Breakaway support", payload, rows, json_output)


@roadside_app.command("pole")
def pole(
    weight_text: WeightOption,
    speed: SpeedOption,
    stiffness: CrushStiffnessOption = "18000 lbf/ft",
    json_output: JsonOption = False,
    units: UnitsOption = "us",
) -> None:
    """A central impact on a rigid pole, the vehicle's front a linear spring (seed 000, eqs. 8-12)."""
    system = read_units(units)
    from invrecon.config import enable_float64
    from invrecon.models.roadside import rigid_pole_impact

    mass, impact_speed = _stop(weight_text, speed)
    crush = positive(stiffness, "force_per_width", "--stiffness", "the crush stiffness")
    enable_float64()
    result = rigid_pole_impact(mass, impact_speed, crush)
    payload = {
        "model": "vehicle on a rigid pole as a spring (seed 000, eqs. 8-12)",
        "max_crush_m": float(result.max_crush),
        "time_to_max_crush_s": float(result.time_to_max_crush),
        "peak_force_n": float(result.peak_force),
        "natural_frequency_rad_s": float(result.natural_frequency),
    }
    rows = [
        ("largest crush", system.text("length", payload["max_crush_m"])),
        ("time to largest crush", _seconds(system, payload["time_to_max_crush_s"])),
        ("peak force", system.text("force", payload["peak_force_n"])),
        ("natural frequency", system.text("angular_frequency", payload["natural_frequency_rad_s"])),
    ]
    _show("Rigid pole", payload, rows, json_output)


@roadside_app.command("barrier")
def barrier(
    weight_text: WeightOption,
    speed: SpeedOption,
    angle: AngleOption,
    front_overhang: Annotated[
        str,
        typer.Option("--front-overhang", help="From the CG to the front of the vehicle.", show_default=False),
    ],
    half_width: Annotated[
        str,
        typer.Option(
            "--half-width", help="Half width of the vehicle (seed 000, Table 19).", show_default=False
        ),
    ],
    friction: Annotated[
        str, typer.Option("--friction", help="Vehicle-barrier friction coefficient (Tables 19-22: 0.2).")
    ] = "0.2",
    deflection: Annotated[
        str, typer.Option("--deflection", help="Dynamic deflection of the barrier.")
    ] = "0 ft",
    json_output: JsonOption = False,
    units: UnitsOption = "us",
) -> None:
    """The Olson model of a vehicle redirected by a longitudinal barrier (seed 000, eqs. 169-182)."""
    system = read_units(units)
    from invrecon.config import enable_float64
    from invrecon.models.roadside import olson_barrier, validate_olson_barrier

    mass, impact_speed = _stop(weight_text, speed)
    theta = _impact_angle(angle)
    mu = non_negative(friction, "dimensionless", "--friction", "the friction coefficient")
    overhang = positive(front_overhang, "length", "--front-overhang", "the front overhang")
    half = non_negative(half_width, "length", "--half-width", "the half width")
    give = non_negative(deflection, "length", "--deflection", "the barrier deflection")
    try:
        validate_olson_barrier(theta, mu, overhang, half, give)
    except ValueError as err:
        raise fail(_option_names(str(err), "barrier")) from None
    enable_float64()
    result = olson_barrier(mass, impact_speed, theta, mu, overhang, half, give)
    g = STANDARD_GRAVITY
    payload = {
        "model": "Olson (NCHRP 86) longitudinal barrier (seed 000, eqs. 169-182)",
        "lateral_acceleration_g": float(result.lateral_acceleration) / g,
        "time_to_parallel_s": float(result.time_to_parallel),
        "exit_speed_mps": float(result.parallel_speed),
        "energy_loss_fraction": float(result.energy_loss_fraction),
        "lateral_displacement_m": float(result.lateral_displacement),
        "lateral_force_n": float(result.lateral_force),
        "longitudinal_force_n": float(result.longitudinal_force),
        "energy_loss_j": float(result.energy_loss),
        "longitudinal_work_j": float(result.longitudinal_work),
        "lateral_work_j": float(result.lateral_work),
        "travel_along_rail_m": float(result.travel_along_rail),
    }
    rows = [
        ("lateral acceleration (average)", system.text("acceleration", float(result.lateral_acceleration))),
        ("time to parallel", _seconds(system, payload["time_to_parallel_s"])),
        ("speed when parallel", system.text("speed", payload["exit_speed_mps"])),
        ("energy lost", f"{100.0 * payload['energy_loss_fraction']:.1f} %"),
        ("lateral displacement of the CG", system.text("length", payload["lateral_displacement_m"])),
        ("lateral force", system.text("force", payload["lateral_force_n"])),
        ("travel along the rail", system.text("length", payload["travel_along_rail_m"])),
    ]
    _show("Longitudinal barrier (Olson)", payload, rows, json_output)


def _impact_angle(text: str) -> float:
    """The impact angle [rad] of ``--angle``, strictly between 0 and 90 deg."""
    theta = quantity(text, "angle", "--angle")
    if not 0.0 < theta < 0.5 * math.pi:
        raise fail(f"--angle = {text!r}: the impact angle must lie between 0 and 90 deg")
    return theta


def _option_names(message: str, field: str) -> str:
    """A validator's message about ``field`` with its field names (``barrier.front_overhang``,
    ``front_overhang``) written as the options (``--front-overhang``)."""
    message = message.replace(f"{field}: ", "").replace(f"{field}.", "")
    return re.sub(r"\b(angle|friction|front_overhang|half_width|deflection)\b(?= =| and|\))",
                  lambda m: "--" + m.group(1).replace("_", "-"), message)  # fmt: skip


@roadside_app.command("rollover")
def rollover(
    speed: SpeedOption,
    angle: AngleOption,
    cg_height: Annotated[str, typer.Option("--cg-height", help="Height of the CG.", show_default=False)],
    rail_height: Annotated[
        str, typer.Option("--rail-height", help="Height of the rail top.", show_default=False)
    ],
    width: Annotated[str, typer.Option("--width", help="Vehicle width (track).", show_default=False)],
    radius_of_gyration: Annotated[
        str | None,
        typer.Option(
            "--radius-of-gyration",
            help="Roll radius of gyration about the CG [seed 000, eq. 193: 0.5 sqrt(H^2 + (B/2)^2)].",
        ),
    ] = None,
    json_output: JsonOption = False,
    units: UnitsOption = "us",
) -> None:
    """Wheel lift and the critical speeds for rollover at a barrier (seed 000, eqs. 183-197)."""
    system = read_units(units)
    from invrecon.config import enable_float64
    from invrecon.models.roadside import barrier_rollover, wheel_lift_acceleration

    impact_speed = positive(speed, "speed", "--speed", "the impact speed")
    theta = _impact_angle(angle)
    cg = positive(cg_height, "length", "--cg-height", "the CG height")
    rail = non_negative(rail_height, "length", "--rail-height", "the rail height")
    track = positive(width, "length", "--width", "the vehicle width")
    if radius_of_gyration is None:
        radius = 0.5 * math.hypot(cg, 0.5 * track)
    else:
        radius = positive(radius_of_gyration, "length", "--radius-of-gyration", "the radius of gyration")
    enable_float64()
    result = barrier_rollover(impact_speed, theta, cg, rail, track, radius)
    lift = _number(wheel_lift_acceleration(cg, rail, track))
    roadside, over = _number(result.roadside_critical_speed), _number(result.rail_critical_speed)
    payload = {
        "model": "wheel lift and rollover at a vertical barrier (seed 000, eqs. 183-197)",
        "wheel_lift_g": None if lift is None else lift / STANDARD_GRAVITY,
        "roll_rate_rad_s": float(result.roll_rate),
        "radius_of_gyration_m": radius,
        "roadside_critical_speed_mps": roadside,
        "rail_critical_speed_mps": over,
        "rolls_to_roadside": roadside is not None and impact_speed > roadside,
        "rolls_over_rail": over is not None and impact_speed > over,
        "roadside_cg_rise_m": float(result.roadside_cg_rise),
        "rail_cg_rise_m": float(result.rail_cg_rise),
        "rail_radius_of_gyration_m": float(result.rail_radius_of_gyration),
    }
    rows = [
        ("wheel lift at", system.text("acceleration", lift)),
        ("roll rate", system.text("angular_velocity", payload["roll_rate_rad_s"])),
        ("critical speed, roll to the road side", system.text("speed", roadside)),
        ("critical speed, roll over the rail", system.text("speed", over)),
        ("rolls to the road side", str(payload["rolls_to_roadside"])),
        ("rolls over the rail", str(payload["rolls_over_rail"])),
    ]
    _show("Rollover at a barrier", payload, rows, json_output)


@roadside_app.command("post")
def post(
    force: Annotated[str, typer.Option("--force", help="Horizontal load on the post.", show_default=False)],
    embedment: Annotated[str, typer.Option("--embedment", help="Embedded length.", show_default=False)],
    width: Annotated[str, typer.Option("--width", help="Post width facing the soil.", show_default=False)],
    soil_modulus: Annotated[
        str,
        typer.Option("--soil-modulus", help="S' of P = S' z X, e.g. '10 lbf/in^4'.", show_default=False),
    ],
    load_height: Annotated[
        str, typer.Option("--load-height", help="Height of the load above ground.")
    ] = "1.5 ft",
    points: Annotated[int, typer.Option("--points", help="Depths at which to list the distributions.")] = 7,
    json_output: JsonOption = False,
    units: UnitsOption = "us",
) -> None:
    """A rigid guardrail post in soil of linearly rising stiffness (seed 000, section 7b, eqs. 94-113)."""
    system = read_units(units)
    import numpy as np

    from invrecon.config import enable_float64
    from invrecon.models.roadside import guardrail_post

    load = quantity(force, "force", "--force")
    height = non_negative(load_height, "length", "--load-height", "the load height")
    depth = positive(embedment, "length", "--embedment", "the embedment length")
    post_width = positive(width, "length", "--width", "the post width")
    modulus = positive(soil_modulus, "soil_modulus", "--soil-modulus", "the soil modulus")
    if points < 2:
        raise fail(f"--points = {points}: list the distributions at 2 depths or more")
    enable_float64()
    depths = np.linspace(0.0, depth, points)
    result = guardrail_post(load, height, depth, post_width, modulus, depths)
    payload = {
        "model": "rigid post in soil (seed 000, eqs. 94-113)",
        "ground_displacement_m": float(result.ground_displacement),
        "rotation_rad": float(result.rotation),
        "rotation_centre_depth_m": float(result.rotation_centre_depth),
        "max_moment_nm": float(result.max_moment),
        "max_moment_depth_m": float(result.max_moment_depth),
        "max_shear_n": float(result.max_shear),
        "max_shear_depth_m": float(result.max_shear_depth),
        "bottom_pressure_pa": float(result.bottom_pressure),
        "depth_m": depths.tolist(),
        "displacement_m": np.asarray(result.displacement).tolist(),
        "soil_pressure_pa": np.asarray(result.soil_pressure).tolist(),
        "moment_nm": np.asarray(result.moment).tolist(),
        "shear_n": np.asarray(result.shear).tolist(),
        "loading_n_per_m": np.asarray(result.loading).tolist(),
    }
    rows = [
        ("ground-line displacement", system.text("deflection", payload["ground_displacement_m"])),
        ("rotation", system.text("angle", payload["rotation_rad"], 3)),
        ("centre of rotation, depth", system.text("length", payload["rotation_centre_depth_m"])),
        (
            "largest moment",
            f"{system.text('moment', payload['max_moment_nm'])} at "
            f"{system.text('length', payload['max_moment_depth_m'])}",
        ),
        (
            "largest shear",
            f"{system.text('force', payload['max_shear_n'])} at "
            f"{system.text('length', payload['max_shear_depth_m'])}",
        ),
        ("soil pressure at the toe", system.text("pressure", payload["bottom_pressure_pa"])),
    ]
    _show("Guardrail post", payload, rows, json_output)
