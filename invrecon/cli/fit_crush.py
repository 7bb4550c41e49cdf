"""``invrecon fit-crush TESTS``: crush coefficients (b0, b1, A, B, G) fitted to rigid-barrier tests."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from invrecon.cli._common import (
    EXIT_BAD_INPUT,
    EXIT_NOT_CONVERGED,
    check_image,
    fail,
    print_json,
    stderr,
    stdout,
    warn,
    writing,
)
from invrecon.units import INCH, MPH, POUND_FORCE

TestsArgument = Annotated[
    Path, typer.Argument(help="Barrier tests, CSV (NHTSA export columns).", show_default=False)
]
VehicleOption = Annotated[
    str | None, typer.Option("--vehicle", help="Only groups whose 'YEAR MAKE MODEL' has these words.")
]
InterceptOption = Annotated[str, typer.Option("--intercept", help="free: fit b0; forced: use --b0.")]
B0Option = Annotated[str, typer.Option("--b0", help="Forced intercept, a speed with unit (default 5 mph).")]
WeightsOption = Annotated[
    str | None, typer.Option("--weights", help="Name of a CSV column with a relative weight per test.")
]
RestitutionOption = Annotated[
    float, typer.Option("--restitution", help="e of the tests; 0 ignores restitution.")
]
JsonOption = Annotated[bool, typer.Option("--json", help="Print the result as JSON on stdout.")]
FitPlotOption = Annotated[
    Path | None, typer.Option("--plot", help="Draw delta-V against crush with the fit.")
]


def fit_crush(
    tests: TestsArgument,
    vehicle: VehicleOption = None,
    intercept: InterceptOption = "free",
    b0: B0Option = "5 mph",
    weights: WeightsOption = None,
    restitution: RestitutionOption = 0.0,
    json_output: JsonOption = False,
    plot: FitPlotOption = None,
) -> None:
    """Fit crush coefficients (b0, b1, A, B, G) to full-width rigid-barrier tests."""
    from invrecon.data import nhtsa

    forced_b0 = _checked_options(intercept, b0, restitution)
    if plot is not None:
        check_image(plot)
    try:
        data = nhtsa.read_barrier_tests(tests)
        test_weights = _read_weights(tests, weights, data) if weights else None
    except nhtsa.BarrierTestError as err:
        raise fail(str(err)) from None
    if not data.tests:
        raise fail(f"{tests}: no usable test: {_rejections(data.rejected) or 'the file has no data rows'}")
    groups = nhtsa.group_tests(data.tests)
    if vehicle is not None:
        groups = nhtsa.select_groups(groups, vehicle)
        if not groups:
            raise fail(_no_group_message(vehicle, data.rejected))
    options = {"intercept": intercept, "b0": forced_b0, "restitution": restitution}
    fits, skipped = _fit_groups(
        groups, test_weights, options, single=vehicle is not None and len(groups) == 1
    )
    if not fits:
        reasons = "; ".join(s["reason"] for s in skipped[:SHOWN_REASONS])
        more = f"; and {len(skipped) - SHOWN_REASONS} more" if len(skipped) > SHOWN_REASONS else ""
        raise fail(f"{tests}: no group of tests could be fitted: {reasons}{more}")
    for fit in fits:
        for warning in fit.warnings:
            warn(warning)
    if plot is not None:
        from invrecon.report.crush_fit import plot_crush_fits

        with writing(plot, "--plot"):
            plot_crush_fits(fits, plot)
    if json_output:
        print_json(_payload(fits, skipped, data))
        return
    stderr.print(f"{len(data.rejected)} rows rejected (see --json for the reasons)", markup=False)
    stdout.print(_table(fits, f"Crush coefficients ({intercept} intercept): {tests.name}"))
    if plot is not None:
        stdout.print(f"plot written to {plot}")


SHOWN_REASONS = 5
"""The most rejected rows or skipped groups whose reasons an error message lists."""


def _checked_options(intercept: str, b0: str, restitution: float) -> float:
    """The ``--b0`` speed [m/s], after checking it, ``--intercept`` and ``--restitution`` (before
    any file is read, so that a bad option is an error whatever the file holds)."""
    from invrecon.units import UnitError, to_si
    from invrecon.validation import validate_forced_intercept, validate_restitution

    if intercept not in ("free", "forced"):
        raise fail(f"--intercept {intercept!r}: choose free or forced")
    try:
        speed = to_si(b0, "speed")
        validate_forced_intercept(speed)
    except (UnitError, ValueError) as err:
        raise fail(f"--b0 = {b0!r}: {err}") from None
    try:
        validate_restitution(restitution)
    except ValueError as err:
        raise fail(f"--restitution = {restitution}: {err}") from None
    return speed


def _reason(row) -> str:
    """Where a rejected row is and why it was rejected."""
    test = "" if row.test_no is None else f" (test {row.test_no})"
    return f"line {row.line}{test}: {row.reason}"


def _rejections(rejected) -> str:
    """The reasons of the first rejected rows ("" when none was rejected)."""
    if not rejected:
        return ""
    more = f"; and {len(rejected) - SHOWN_REASONS} more" if len(rejected) > SHOWN_REASONS else ""
    reasons = "; ".join(_reason(r) for r in rejected[:SHOWN_REASONS])
    return f"all {len(rejected)} rows were rejected: {reasons}{more}"


def _no_group_message(vehicle: str, rejected) -> str:
    """Why ``--vehicle`` matches no group: no row names it, or every row that does was rejected."""
    words = vehicle.upper().split()
    matching = [r for r in rejected if all(w in r.vehicle.split() for w in words)]
    if not matching:
        return f"--vehicle {vehicle!r}: no group of usable tests matches, and no row names it"
    names = ", ".join(sorted({r.vehicle for r in matching}))
    reasons = "; ".join(_reason(r) for r in matching)
    count = f"{len(matching)} row(s) of {names}"
    return f"--vehicle {vehicle!r}: {count} match, but every one was rejected: {reasons}"


def _fit_groups(groups, test_weights, options: dict, single: bool):
    """Fit each group; a group that cannot be fitted is skipped with its reason, or, when it is the
    one group asked for, ends the command (exit 1 for a fit that did not converge, else 2)."""
    from invrecon.calibration.crush import CrushFitError, fit_crush_coefficients

    fits, skipped = [], []
    for label, group in groups.items():
        w = [test_weights[t.test_no] for t in group] if test_weights else None
        try:
            fits.append(fit_crush_coefficients(group, weights=w, vehicle=label, **options))
        except CrushFitError as err:
            if single:
                code = EXIT_NOT_CONVERGED if "did not converge" in str(err) else EXIT_BAD_INPUT
                raise fail(str(err), code) from None
            skipped.append({"vehicle": label, "reason": str(err)})
    return fits, skipped


def _payload(fits, skipped, data) -> dict:
    from invrecon.calibration.crush import fit_to_json

    return {
        "fits": [fit_to_json(f) for f in fits],
        "skipped": skipped,
        "rejected_rows": [
            {"test_no": r.test_no, "line": r.line, "vehicle": r.vehicle, "reason": r.reason}
            for r in data.rejected
        ],
    }


def _plus_minus(value: float, error: float | None, scale: float, digits: int) -> str:
    text = f"{value / scale:.{digits}f}"
    return text if error is None else f"{text} ± {error / scale:.{digits}f}"


def _table(fits, title: str) -> Table:
    table = Table(title=title)
    columns = ("vehicle", "tests", "b0 (mph)", "b1 (mph/in)", "A (lb/in)", "B (lb/in^2)", "G (lb)")
    for column in (*columns, "corr(A,B)"):
        table.add_column(column, justify="right")
    for f in fits:
        se = f.stderr
        table.add_row(
            f.vehicle,
            str(f.tests),
            _plus_minus(f.b0, se["b0_mps"], MPH, 2),
            _plus_minus(f.b1, se["b1_per_s"], MPH / INCH, 3),
            _plus_minus(f.A, se["A_N_per_m"], POUND_FORCE / INCH, 1),
            _plus_minus(f.B, se["B_N_per_m2"], POUND_FORCE / INCH**2, 2),
            _plus_minus(f.G, se["G_N"], POUND_FORCE, 0),
            "-" if f.corr_ab is None else f"{f.corr_ab:.3f}",
        )
    return table


def _weight(column: str, number: str, text: str) -> float:
    """One test's relative weight: blank is 1; else a finite number >= 0."""
    from invrecon.data.nhtsa import BarrierTestError

    try:
        value = float(text) if text else 1.0
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise BarrierTestError(
            f"--weights {column!r}: test {number} has {text!r}; a weight is a finite number >= 0"
        )
    return value


def _read_weights(path: Path, column: str, data) -> dict[int, float]:
    """The relative weight of each usable test from the CSV column ``column`` (blank: 1)."""
    from invrecon.data.nhtsa import BarrierTestError, read_lines

    lines = [line for line in read_lines(path) if line[:1] != "#"]
    reader = csv.DictReader(lines)
    weights = {}
    try:
        if column not in (reader.fieldnames or []):
            raise BarrierTestError(f"--weights {column!r}: the file has no such column")
        for row in reader:
            number = (row.get("test_no") or "").strip()
            if not number.isdigit():
                continue
            text = (row.get(column) or "").strip()
            weights[int(number)] = _weight(column, number, text)
    except csv.Error as err:
        raise BarrierTestError(f"--weights {column!r}: {path} is not CSV ({err})") from None
    missing = [t.test_no for t in data.tests if t.test_no not in weights]
    if missing:
        raise BarrierTestError(f"--weights {column!r}: needs a test_no column ({missing[0]} missing)")
    return weights
