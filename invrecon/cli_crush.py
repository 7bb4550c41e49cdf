"""``invrecon crush`` and ``invrecon fit-crush``: CRASH3 damage analysis and crush-coefficient fits.

Registered on the main app in invrecon/cli.py. Exit codes as there: 0 success, 2 bad input (the
message on stderr names the field), 1 a fit that did not converge.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from invrecon.cli import EXIT_NOT_CONVERGED, fail, print_json, read_case, stderr, stdout
from invrecon.units import INCH, MPH, POUND_FORCE


def crush(
    case: Annotated[Path, typer.Argument(help="Case file (TOML).", show_default=False)],
    json_output: Annotated[bool, typer.Option("--json", help="Print the result as JSON on stdout.")] = False,
    restitution: Annotated[
        float,
        typer.Option("--restitution", help="Coefficient of restitution e for the delta-V (0: CRASH3)."),
    ] = 0.0,
) -> None:
    """Crush energy and EES of each vehicle; damage-only delta-V and PDOF (CRASH3)."""
    from invrecon.case_crush import analyse_case

    spec = read_case(case)
    if not (math.isfinite(restitution) and 0.0 <= restitution <= 1.0):
        raise fail(f"--restitution = {restitution}: must lie in (0, 1)")
    if not any(v.crush is not None for v in spec.vehicles):
        raise fail(f"{case}: vehicles[*].crush: no vehicle has crush evidence")
    try:
        results = analyse_case(list(spec.vehicles), restitution)
    except ValueError as err:
        raise fail(f"{case}: {err}") from None
    two = len(results) == 2
    payload = {"vehicles": {}}
    for r in results:
        record = {
            "energy_J": r.energy,
            "ees_mps": r.ees,
            "energy_correction_factor": r.correction_factor,
            "moment_arm_m": r.moment_arm,
            "effective_mass_factor": r.gamma,
        }
        if r.delta_v is not None:
            record["delta_v_mps"] = r.delta_v
            record["pdof_deg"] = math.degrees(r.pdof)
            if not two:
                record["delta_v_basis"] = "fixed rigid barrier"
        payload["vehicles"][r.vehicle_id] = record
    payload["restitution"] = restitution
    if json_output:
        print_json(payload)
        return
    table = Table(title=f"CRASH3 damage analysis: {spec.name or case.name}")
    columns = ("vehicle", "energy (ft*lb)", "EES (mph)", "ECF", "gamma", "delta-V (mph)", "PDOF")
    for column in columns:
        table.add_column(column, justify="right")
    for r in results:
        table.add_row(
            r.vehicle_id,
            f"{r.energy / (POUND_FORCE * 0.3048):,.0f}",
            f"{r.ees / MPH:.1f}",
            f"{r.correction_factor:.3f}",
            f"{r.gamma:.3f}",
            "-" if r.delta_v is None else f"{r.delta_v / MPH:.1f}",
            "-" if r.delta_v is None else f"{math.degrees(r.pdof):.0f} deg",
        )
    stdout.print(table)


def fit_crush(
    tests: Annotated[
        Path, typer.Argument(help="Barrier tests, CSV (NHTSA export columns).", show_default=False)
    ],
    vehicle: Annotated[
        str | None,
        typer.Option("--vehicle", help="Only groups whose 'YEAR MAKE MODEL' has these words."),
    ] = None,
    intercept: Annotated[str, typer.Option("--intercept", help="free: fit b0; forced: use --b0.")] = "free",
    b0: Annotated[
        str, typer.Option("--b0", help="Forced intercept, a speed with unit (default 5 mph).")
    ] = "5 mph",
    weights: Annotated[
        str | None,
        typer.Option("--weights", help="Name of a CSV column with a relative weight per test."),
    ] = None,
    restitution: Annotated[
        float, typer.Option("--restitution", help="e of the tests; 0 ignores restitution.")
    ] = 0.0,
    json_output: Annotated[bool, typer.Option("--json", help="Print the result as JSON on stdout.")] = False,
    plot: Annotated[
        Path | None, typer.Option("--plot", help="Draw delta-V against crush with the fit.")
    ] = None,
) -> None:
    """Fit crush coefficients (b0, b1, A, B, G) to full-width rigid-barrier tests."""
    from invrecon import crushfit
    from invrecon.units import UnitError, to_si

    if intercept not in ("free", "forced"):
        raise fail(f"--intercept {intercept!r}: choose free or forced")
    try:
        forced_b0 = to_si(b0, "speed")
    except UnitError as err:
        raise fail(f"--b0 = {b0!r}: {err}") from None
    try:
        data = crushfit.read_barrier_tests(tests)
        test_weights = _read_weights(tests, weights, data) if weights else None
    except crushfit.CrushFitError as err:
        raise fail(str(err)) from None
    groups = crushfit.group_tests(data.tests)
    if vehicle is not None:
        groups = crushfit.select_groups(groups, vehicle)
        if not groups:
            raise fail(f"--vehicle {vehicle!r}: no group of usable tests matches")
    fits, skipped = [], []
    for label, group in groups.items():
        w = [test_weights[t.test_no] for t in group] if test_weights else None
        try:
            fits.append(
                crushfit.fit_crush_coefficients(
                    group,
                    intercept=intercept,
                    b0=forced_b0,
                    weights=w,
                    restitution=restitution,
                    vehicle=label,
                )
            )
        except crushfit.CrushFitError as err:
            if vehicle is not None and len(groups) == 1:
                code = EXIT_NOT_CONVERGED if "did not converge" in str(err) else 2
                raise fail(str(err), code) from None
            skipped.append({"vehicle": label, "reason": str(err)})
    for fit in fits:
        for warning in fit.warnings:
            stderr.print(f"warning: {warning}", highlight=False, markup=False, soft_wrap=True)
    if plot is not None and fits:
        crushfit.plot_crush_fits(fits, plot)
    if json_output:
        print_json(
            {
                "fits": [crushfit.fit_to_json(f) for f in fits],
                "skipped": skipped,
                "rejected_rows": [
                    {"test_no": r.test_no, "line": r.line, "reason": r.reason} for r in data.rejected
                ],
            }
        )
        return
    stderr.print(f"{len(data.rejected)} rows rejected (see --json for the reasons)", markup=False)
    table = Table(title=f"Crush coefficients ({intercept} intercept): {tests.name}")
    columns = ("vehicle", "tests", "b0 (mph)", "b1 (mph/in)", "A (lb/in)", "B (lb/in^2)", "G (lb)")
    for column in (*columns, "corr(A,B)"):
        table.add_column(column, justify="right")
    for f in fits:
        se = f.stderr

        def pm(value, error, scale, digits):
            text = f"{value / scale:.{digits}f}"
            return text if error is None else f"{text} ± {error / scale:.{digits}f}"

        table.add_row(
            f.vehicle,
            str(f.tests),
            pm(f.b0, se["b0_mps"], MPH, 2),
            pm(f.b1, se["b1_per_s"], MPH / INCH, 3),
            pm(f.A, se["A_N_per_m"], POUND_FORCE / INCH, 1),
            pm(f.B, se["B_N_per_m2"], POUND_FORCE / INCH**2, 2),
            pm(f.G, se["G_N"], POUND_FORCE, 0),
            "-" if f.corr_ab is None else f"{f.corr_ab:.3f}",
        )
    stdout.print(table)
    if plot is not None and fits:
        stdout.print(f"plot written to {plot}")


def _read_weights(path: Path, column: str, data) -> dict[int, float]:
    import csv

    from invrecon.crushfit import CrushFitError

    lines = [line for line in path.read_text(encoding="utf-8").splitlines() if line[:1] != "#"]
    reader = csv.DictReader(lines)
    if column not in (reader.fieldnames or []):
        raise CrushFitError(f"--weights {column!r}: the file has no such column")
    weights = {}
    for row in reader:
        number = (row.get("test_no") or "").strip()
        if not number.isdigit():
            continue
        text = (row.get(column) or "").strip()
        try:
            weights[int(number)] = float(text) if text else 1.0
        except ValueError:
            raise CrushFitError(f"--weights {column!r}: test {number} has {text!r}") from None
    missing = [t.test_no for t in data.tests if t.test_no not in weights]
    if missing:
        raise CrushFitError(f"--weights {column!r}: needs a test_no column ({missing[0]} missing)")
    return weights
