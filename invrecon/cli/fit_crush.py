"""``invrecon fit-crush TESTS``: crush coefficients (b0, b1, A, B, G) fitted to rigid-barrier tests."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from invrecon.cli._common import EXIT_BAD_INPUT, EXIT_NOT_CONVERGED, fail, print_json, stderr, stdout, warn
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

    forced_b0 = _forced_intercept(intercept, b0)
    try:
        data = nhtsa.read_barrier_tests(tests)
        test_weights = _read_weights(tests, weights, data) if weights else None
    except nhtsa.BarrierTestError as err:
        raise fail(str(err)) from None
    groups = nhtsa.group_tests(data.tests)
    if vehicle is not None:
        groups = nhtsa.select_groups(groups, vehicle)
        if not groups:
            raise fail(f"--vehicle {vehicle!r}: no group of usable tests matches")
    options = {"intercept": intercept, "b0": forced_b0, "restitution": restitution}
    fits, skipped = _fit_groups(
        groups, test_weights, options, single=vehicle is not None and len(groups) == 1
    )
    for fit in fits:
        for warning in fit.warnings:
            warn(warning)
    if plot is not None and fits:
        from invrecon.report.crush_fit import plot_crush_fits

        plot_crush_fits(fits, plot)
    if json_output:
        print_json(_payload(fits, skipped, data))
        return
    stderr.print(f"{len(data.rejected)} rows rejected (see --json for the reasons)", markup=False)
    stdout.print(_table(fits, f"Crush coefficients ({intercept} intercept): {tests.name}"))
    if plot is not None and fits:
        stdout.print(f"plot written to {plot}")


def _forced_intercept(intercept: str, b0: str) -> float:
    """The ``--b0`` speed [m/s], after checking ``--intercept``."""
    from invrecon.units import UnitError, to_si

    if intercept not in ("free", "forced"):
        raise fail(f"--intercept {intercept!r}: choose free or forced")
    try:
        return to_si(b0, "speed")
    except UnitError as err:
        raise fail(f"--b0 = {b0!r}: {err}") from None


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
        "rejected_rows": [{"test_no": r.test_no, "line": r.line, "reason": r.reason} for r in data.rejected],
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


def _read_weights(path: Path, column: str, data) -> dict[int, float]:
    """The relative weight of each usable test from the CSV column ``column`` (blank: 1)."""
    from invrecon.data.nhtsa import BarrierTestError

    lines = [line for line in path.read_text(encoding="utf-8").splitlines() if line[:1] != "#"]
    reader = csv.DictReader(lines)
    if column not in (reader.fieldnames or []):
        raise BarrierTestError(f"--weights {column!r}: the file has no such column")
    weights = {}
    for row in reader:
        number = (row.get("test_no") or "").strip()
        if not number.isdigit():
            continue
        text = (row.get(column) or "").strip()
        try:
            weights[int(number)] = float(text) if text else 1.0
        except ValueError:
            raise BarrierTestError(f"--weights {column!r}: test {number} has {text!r}") from None
    missing = [t.test_no for t in data.tests if t.test_no not in weights]
    if missing:
        raise BarrierTestError(f"--weights {column!r}: needs a test_no column ({missing[0]} missing)")
    return weights
