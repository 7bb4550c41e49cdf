"""``invrecon score RESULTS [--worst K] [--json]``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from invrecon.cli._common import JsonOption, fail, print_json, stdout

ResultsArgument = Annotated[
    Path, typer.Argument(help="Results folder written by invrecon batch.", show_default=False)
]
WorstOption = Annotated[int, typer.Option("--worst", help="How many of the worst cases to name.")]


def _percent(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f} %"


def score(results: ResultsArgument, worst: WorstOption = 5, json_output: JsonOption = False) -> None:
    """Score a synthetic set's results against its truth: impact-speed errors, 95 % interval coverage.

    The truth is each case's [solve.truth]; a case that did not converge, converged to a point that
    does not fit its evidence (a misfit, as invrecon solve exits 1 on) or failed counts as failed.
    """
    from invrecon.batch import read_results, score_results

    if worst < 0:
        raise fail(f"--worst = {worst}: give 0 or more")
    try:
        outcome = score_results(read_results(results), worst)
    except ValueError as err:
        raise fail(f"{results}: {err}" if not str(err).startswith(str(results)) else str(err)) from None
    if json_output:
        print_json(outcome.as_dict())
        return
    table = Table(title=f"Score: {results}")
    table.add_column("", justify="left")
    table.add_column("value", justify="right")
    coverage = outcome.coverage_95
    for name, value in (
        ("cases", outcome.cases),
        ("solved", outcome.solved),
        (
            "failed (not converged, misfit, errors)",
            f"{outcome.failed} ({outcome.not_converged}, {outcome.misfit}, {outcome.errors})",
        ),
        ("impact speeds scored", outcome.estimates),
        (
            "95 % intervals holding the truth",
            "-" if coverage is None else f"{100 * coverage:.1f} % of {outcome.intervals}",
        ),
        ("median |error|", _percent(outcome.median_abs_error_pct)),
        ("90th percentile |error|", _percent(outcome.p90_abs_error_pct)),
        ("mean error (bias)", _percent(outcome.mean_error_pct)),
    ):
        table.add_row(name, str(value))
    stdout.print(table)
    if outcome.worst:
        cases = Table(title="Worst cases (largest impact-speed error)")
        for column in ("case", "name", "vehicle", "error"):
            cases.add_column(column, justify="right")
        for case, name, vehicle, error in outcome.worst:
            cases.add_row(case, name, vehicle, f"{error:+.2f} %")
        stdout.print(cases)
    if outcome.misfits:
        shown = ", ".join(name or case for case, name in outcome.misfits)
        more = outcome.misfit - len(outcome.misfits)
        stdout.print(
            f"converged where the evidence does not fit (not scored): {shown}"
            + (f" and {more} more" if more else "")
        )
