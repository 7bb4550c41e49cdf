"""``invrecon severity``: occupant impact velocity, ridedown, HIC, SI and the NCHRP 230 verdicts of a
crash pulse made from a delta-V, from the reconstruction of a case, or read from a CSV file."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from invrecon.cli._common import (
    EXIT_NOT_CONVERGED,
    JsonOption,
    UnitsOption,
    check_image,
    fail,
    print_json,
    read_case,
    read_units,
    stdout,
    warn,
    writing,
)
from invrecon.cli._quantity import positive, quantity
from invrecon.units import DEGREE, STANDARD_GRAVITY

DEFAULT_SHAPE = "half-sine"
DEFAULT_DURATION = "0.1 s"
DEFAULT_PDOF = "0 deg"

DeltaVOption = Annotated[
    str | None, typer.Option("--delta-v", help="Delta-V magnitude with a unit, e.g. '26 ft/s'.")
]
PdofOption = Annotated[
    str | None,
    typer.Option(
        "--pdof", help=f"Principal direction of force: 0 frontal, 90 deg from the right [{DEFAULT_PDOF}]."
    ),
]
DurationOption = Annotated[
    str | None, typer.Option("--duration", help=f"Pulse duration, e.g. '0.1 s' [{DEFAULT_DURATION}].")
]
PulseOption = Annotated[
    str | None,
    typer.Option(
        "--pulse", help=f"Pulse shape: half-sine, haversine, square, triangle, tipped [{DEFAULT_SHAPE}]."
    ),
]
CrushOption = Annotated[
    str | None, typer.Option("--dynamic-crush", help="Dynamic crush of the tipped pulse, e.g. '0.6 m'.")
]
PeakOption = Annotated[
    str | None, typer.Option("--peak-fraction", help="Time of the triangle's peak, a fraction of the pulse.")
]
CaseOption = Annotated[
    Path | None, typer.Option("--case", help="Solve this case and judge each vehicle's delta-V and PDOF.")
]
MethodOption = Annotated[
    str | None, typer.Option("--method", help="Solve method with --case: optax, casadi, crash3 [optax].")
]
CsvOption = Annotated[
    Path | None,
    typer.Option("--pulse-csv", help="Pulse CSV: time and acceleration columns with units in the header."),
]
CfcOption = Annotated[
    int | None,
    typer.Option("--cfc", help="Filter the CSV's channels with SAE J211 CFC 60, 180, 600 or 1000."),
]
FlailXOption = Annotated[str, typer.Option("--flail-longitudinal", help="Longitudinal flail distance.")]
FlailYOption = Annotated[str, typer.Option("--flail-lateral", help="Lateral flail distance.")]
HicWindowOption = Annotated[
    str,
    typer.Option(
        "--hic-window", help="Longest HIC window ('15 ms', '36 ms'), or 'none' for any (short records)."
    ),
]
DesignOption = Annotated[
    str,
    typer.Option(
        "--design",
        help=(
            "NCHRP 230 design values reported beside the limits: signs-and-luminaires, timber-poles, "
            "deceleration-devices, redirectional-barriers."
        ),
    ),
]
SeverityPlotOption = Annotated[
    Path | None,
    typer.Option("--plot", help="Draw the pulse and the occupant's motion relative to the vehicle."),
]


def severity(
    delta_v: DeltaVOption = None,
    pdof: PdofOption = None,
    duration: DurationOption = None,
    pulse: PulseOption = None,
    dynamic_crush: CrushOption = None,
    peak_fraction: PeakOption = None,
    case: CaseOption = None,
    method: MethodOption = None,
    pulse_csv: CsvOption = None,
    cfc: CfcOption = None,
    flail_longitudinal: FlailXOption = "2 ft",
    flail_lateral: FlailYOption = "1 ft",
    hic_window: HicWindowOption = "36 ms",
    design: DesignOption = "redirectional-barriers",
    json_output: JsonOption = False,
    plot: SeverityPlotOption = None,
    units: UnitsOption = "us",
) -> None:
    """Occupant impact velocity, ridedown, HIC, SI and NCHRP 230 verdicts of a crash pulse.

    The pulse comes from --delta-v (with --pdof, --duration, --pulse), from each vehicle of a solved
    --case, or from --pulse-csv.
    """
    system = read_units(units)
    sources = {"--delta-v": delta_v, "--case": case, "--pulse-csv": pulse_csv}
    given = [name for name, value in sources.items() if value is not None]
    if len(given) != 1:
        raise fail(
            "give the pulse as one of --delta-v, --case or --pulse-csv"
            + (f" (got {', '.join(given)})" if given else "")
        )
    if plot is not None:
        check_image(plot)
    shaping = {
        "--pdof": pdof,
        "--duration": duration,
        "--pulse": pulse,
        "--dynamic-crush": dynamic_crush,
        "--peak-fraction": peak_fraction,
    }
    if pulse_csv is not None:
        _refuse_unused(shaping, "shapes a pulse made from --delta-v or --case; --pulse-csv gives the pulse")
    else:
        _refuse_unused({"--cfc": cfc}, "filters the channels of --pulse-csv")
    if case is None:
        _refuse_unused({"--method": method}, "is the solve method of --case")
    flail = (
        positive(flail_longitudinal, "length", "--flail-longitudinal", "the flail distance"),
        positive(flail_lateral, "length", "--flail-lateral", "the flail distance"),
    )
    window = (
        None
        if hic_window.strip().lower() == "none"
        else positive(hic_window, "time", "--hic-window", "the HIC window")
    )
    from invrecon.workflows.severity import DESIGN_VALUES

    if design not in DESIGN_VALUES:
        raise fail(f"--design = {design!r}: use one of {', '.join(DESIGN_VALUES)}")
    settings = {"flail": flail, "window": window, "design": design}
    if pulse_csv is not None:
        panels = [_csv_panel(pulse_csv, cfc, settings)]
    else:
        shape = _shape(pulse, dynamic_crush, peak_fraction)
        pulse_duration = positive(
            duration or DEFAULT_DURATION, "time", "--duration", "the duration of a pulse"
        )
        direction = quantity(pdof or DEFAULT_PDOF, "angle", "--pdof")
        options = {
            "shape": shape,
            "duration": pulse_duration,
            "crush": dynamic_crush,
            "peak_fraction": peak_fraction,
        }
        if delta_v is not None:
            change = positive(delta_v, "speed", "--delta-v", "the delta-V")
            panels = [_delta_v_panel("pulse", change, direction, options, settings)]
        else:
            panels = _case_panels(case, method or "optax", options, settings)
    if plot is not None:
        from invrecon.report.severity import plot_pulses

        with writing(plot, "--plot"):
            plot_pulses([panel for panel, _ in panels], plot, system)
    if json_output:
        if case is not None:
            print_json({"vehicles": {panel.title: record for panel, record in panels}})
        else:
            print_json(panels[0][1])
        return
    for panel, record in panels:
        stdout.print(_table(panel.title, record, system))
    if plot is not None:
        stdout.print(f"pulse and occupant motion written to {plot}")


def _refuse_unused(options: dict[str, Any], reason: str) -> None:
    """Exit 2 naming the first of ``options`` that was given: it has no meaning with the source chosen."""
    for name, value in options.items():
        if value is not None:
            raise fail(f"{name} = {str(value)!r}: this option {reason}")


def _shape(pulse: str | None, dynamic_crush: str | None, peak_fraction: str | None) -> str:
    """The pulse shape, checked with the options that belong to it."""
    from invrecon.models.occupant import PULSE_SHAPES

    shape = pulse or DEFAULT_SHAPE
    if shape not in PULSE_SHAPES:
        raise fail(f"--pulse = {shape!r}: the pulse shape must be one of {', '.join(PULSE_SHAPES)}")
    if shape == "tipped" and dynamic_crush is None:
        raise fail("--pulse = 'tipped': the tipped pulse needs --dynamic-crush")
    if shape != "tipped" and dynamic_crush is not None:
        raise fail(f"--dynamic-crush = {dynamic_crush!r}: only the tipped pulse takes a dynamic crush")
    if shape != "triangle" and peak_fraction is not None:
        raise fail(f"--peak-fraction = {peak_fraction!r}: only the triangle pulse takes a peak fraction")
    return shape


def _pulse_parameters(delta_v: float, options: dict[str, Any]) -> dict[str, float | None]:
    """The tipped pulse's crush [m] and the triangle's peak fraction, checked for this delta-V."""
    from invrecon.models.occupant import validate_peak_fraction, validate_tipped_pulse

    crush, fraction = None, 0.5
    if options["crush"] is not None:
        crush = positive(options["crush"], "length", "--dynamic-crush", "the dynamic crush")
        try:
            validate_tipped_pulse(delta_v, options["duration"], crush)
        except ValueError as err:
            raise fail(f"--dynamic-crush = {options['crush']!r}: {_reason(err)}") from None
    if options["peak_fraction"] is not None:
        text = options["peak_fraction"]
        try:
            fraction = validate_peak_fraction(quantity(text, "dimensionless", "--peak-fraction"))
        except ValueError as err:
            raise fail(f"--peak-fraction = {text!r}: {_reason(err)}") from None
    return {"dynamic_crush": crush, "peak_fraction": fraction}


def _reason(err: ValueError) -> str:
    """A validator's message without the field it names (the option is named instead)."""
    return str(err).split(": ", 1)[-1]


def _delta_v_panel(title: str, delta_v: float, pdof: float, options: dict[str, Any], settings: dict):
    """The panel and JSON record of a pulse made from a delta-V, a PDOF and a duration."""
    import numpy as np

    from invrecon.models.occupant import pulse_peak_acceleration
    from invrecon.report.severity import PulsePanel
    from invrecon.workflows.severity import occupant_severity, pulse_components, pulse_samples

    shape, pulse_duration = options["shape"], options["duration"]
    parameters = _pulse_parameters(delta_v, options)
    samples, step = pulse_samples(pulse_duration)
    time = np.arange(samples) * step
    x, y = (np.asarray(a) for a in pulse_components(shape, time, delta_v, pdof, pulse_duration, **parameters))
    criteria = occupant_severity(x, y, step, None, settings["flail"], settings["window"])
    if shape == "triangle":
        peak = 2.0 * delta_v / pulse_duration
    else:
        peak = float(pulse_peak_acceleration(shape, delta_v, pulse_duration, parameters["dynamic_crush"]))
    source = {
        "shape": shape,
        "delta_v_mps": delta_v,
        "pdof_deg": pdof / DEGREE,
        "duration_s": pulse_duration,
        "peak_g": peak / STANDARD_GRAVITY,
        "time_step_s": step,
        "samples": samples,
    }
    if parameters["dynamic_crush"] is not None:
        source["dynamic_crush_m"] = parameters["dynamic_crush"]
    if shape == "triangle":
        source["peak_fraction"] = parameters["peak_fraction"]
    panel = PulsePanel(title, step, 0.0, x, y, criteria)
    return panel, _record(criteria, 0.0, source, settings["design"])


def _case_panels(case: Path, method: str, options: dict[str, Any], settings: dict):
    """Solve the case; a panel and record per vehicle for its reconstructed delta-V and PDOF."""
    from invrecon.inverse import METHODS, build_problem, solve_problem

    if method not in METHODS:
        raise fail(f"--method = {method!r}: use one of {', '.join(METHODS)}")
    spec = read_case(case)
    try:
        result = solve_problem(build_problem(spec), method)
    except ValueError as err:
        raise fail(str(err)) from None
    for warning in result.warnings:
        warn(warning)
    if not result.converged:
        raise fail(f"the solve did not converge: {result.message}", EXIT_NOT_CONVERGED)
    if not result.fit_ok:
        warn(f"the evidence does not fit the model, so neither may these delta-Vs: {result.message}")
    panels = []
    for vid, vehicle in result.vehicles.items():
        panel, record = _delta_v_panel(vid, vehicle.delta_v.value, vehicle.pdof.value, options, settings)
        panels.append((panel, {"method": result.method, **record}))
    return panels


def _csv_panel(path: Path, cfc: int | None, settings: dict):
    """The panel and record of a pulse read from a CSV file (optionally CFC filtered)."""
    from invrecon.data.pulse import PulseFileError, read_pulse_csv
    from invrecon.models.occupant import cfc_filter
    from invrecon.report.severity import PulsePanel
    from invrecon.workflows.severity import occupant_severity

    try:
        record = read_pulse_csv(path)
    except PulseFileError as err:
        raise fail(f"--pulse-csv = '{path}': {err}") from None
    x, y, z = (record.component(axis) for axis in ("x", "y", "z"))
    if cfc is not None:
        try:
            x, y, z = (cfc_filter(a, record.time_step, cfc) for a in (x, y, z))
        except ValueError as err:
            raise fail(f"--cfc = {cfc}: {err}") from None
    criteria = occupant_severity(x, y, record.time_step, z, settings["flail"], settings["window"])
    source = {
        "file": str(path),
        "columns": record.columns,
        "samples": record.samples,
        "time_step_s": record.time_step,
        "start_time_s": record.start_time,
        "cfc": cfc,
    }
    panel = PulsePanel(path.name, record.time_step, record.start_time, x, y, criteria)
    return panel, _record(criteria, record.start_time, source, settings["design"])


def _pair(values, factor: float = 1.0) -> list[float | None]:
    """A (longitudinal, lateral) pair for JSON, divided by ``factor``; None for a value that is not."""
    return [None if v is None else float(v) / factor for v in values]


def _record(criteria, start_time: float, source: dict[str, Any], design: str) -> dict[str, Any]:
    """The JSON record of one pulse (times on the record's clock, from ``start_time``)."""
    from invrecon.workflows.severity import DESIGN_VALUES, LIMIT_VALUES, verdicts

    g = STANDARD_GRAVITY
    design_values = DESIGN_VALUES[design]
    times = [t + start_time if math.isfinite(t) else None for t in criteria.impact_time]
    return {
        "oiv_mps": _pair(criteria.impact_velocity),
        "ridedown_g": _pair(criteria.ridedown_acceleration, g),
        "impact_time_s": times,
        "flail_distance_m": _pair(criteria.flail_distance),
        "hic": criteria.hic,
        "hic_window_s": [t + start_time for t in criteria.hic_window],
        "hic_max_window_s": criteria.hic_max_window,
        "si": criteria.severity_index,
        "verdicts": verdicts(criteria, LIMIT_VALUES),
        "limits": {
            "oiv_mps": _pair(v.impact_velocity for v in LIMIT_VALUES),
            "ridedown_g": _pair((v.ridedown_acceleration for v in LIMIT_VALUES), g),
        },
        "design": {
            "appurtenance": design,
            "oiv_mps": _pair(None if v is None else v.impact_velocity for v in design_values),
            "ridedown_g": _pair((None if v is None else v.ridedown_acceleration for v in design_values), g),
            "verdicts": verdicts(criteria, design_values),
        },
        "pulse": source,
    }


def _table(title: str, record: dict[str, Any], units) -> Table:
    """The criteria of one record for people, in ``units``: value, limit and design value, each
    verdict beside it."""
    table = Table(title=f"Occupant severity (NCHRP 230): {title}")
    for column in ("criterion", "value", "limit", "design"):
        table.add_column(column, justify="right")
    limits, design = record["limits"], record["design"]
    rows = (
        ("OIV", "occupant_velocity", "oiv_mps", 1.0),
        ("ridedown", "acceleration", "ridedown_g", STANDARD_GRAVITY),
    )
    for name, kind, key, size in rows:
        for k, direction in enumerate(("x", "y")):
            value, limit, design_value = record[key][k], limits[key][k], design[key][k]
            table.add_row(
                f"{name} {direction}",
                units.text(kind, value * size),
                _judged(units, kind, size, value, limit),
                _judged(units, kind, size, value, design_value),
            )
    t1, t2 = record["hic_window_s"]
    table.add_row("HIC", f"{record['hic']:.1f} ({1e3 * t1:.1f}-{1e3 * t2:.1f} ms)", "", "")
    table.add_row("SI", f"{record['si']:.1f}", "", "")
    return table


def _judged(units, kind: str, size: float, value: float, limit: float | None) -> str:
    """``limit`` in ``units`` and the verdict on ``value`` (``"40 ft/s pass"``; both in the record's
    unit, ``size`` in SI); ``-`` for no limit."""
    if limit is None:
        return "-"
    return f"{units.text(kind, limit * size, trim=True)} {_verdict(value, limit)}"


def _verdict(value: float, limit: float) -> str:
    from invrecon.workflows.severity import within

    return "pass" if within(value, limit) else "fail"
