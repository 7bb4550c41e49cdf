"""``invrecon batch (DIR | LIST_FILE) --out RESULTS [--method ...] [--workers N] [--scheduler ADDRESS]``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from invrecon.cli._common import JsonOption, fail, print_json, stderr, stdout, warn

CasesArgument = Annotated[
    Path,
    typer.Argument(
        help="A folder of case files (its *.toml files) or a list file (one case path a line).",
        show_default=False,
    ),
]
OutOption = Annotated[
    Path,
    typer.Option(
        "--out",
        help="Results folder (a Parquet dataset); run the same command again to resume into it.",
        show_default=False,
    ),
]
MethodOption = Annotated[
    str,
    typer.Option("--method", help="optax (the solve's default), casadi or crash3."),
]
WorkersOption = Annotated[
    int | None,
    typer.Option(
        "--workers",
        help="Local worker processes, one thread each (default: one per CPU core; 0: this process).",
        show_default=False,
    ),
]
SchedulerOption = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        help="Address of a Dask distributed scheduler (tcp://host:8786): its workers solve the cases.",
        show_default=False,
    ),
]


def _summary_table(summary) -> Table:
    table = Table(title=f"Batch ({summary.method}): {summary.results}")
    table.add_column("", justify="left")
    table.add_column("value", justify="right")
    share = summary.compile_share
    rows = [
        ("case files", summary.cases),
        ("solved", summary.solved),
        ("  of which the evidence does not fit", summary.misfit),
        ("not converged", summary.not_converged),
        ("failed", summary.failed),
        ("finished before (resumed)", summary.resumed),
        ("skipped (not case files)", len(summary.skipped)),
        ("structures", summary.structures),
        ("workers", summary.workers),
        ("wall time (s)", f"{summary.wall_time:.1f}"),
        ("workers' time on cases (s)", f"{summary.worker_time:.1f}"),
        ("compiling (s)", f"{summary.compile_time:.1f}"),
        ("share of the workers' time compiling", "-" if share is None else f"{100 * share:.1f} %"),
    ]
    for name, value in rows:
        table.add_row(name, str(value))
    return table


def batch(
    cases: CasesArgument,
    out: OutOption,
    method: MethodOption = "optax",
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
    json_output: JsonOption = False,
) -> None:
    """Reconstruct many case files on local processes or a Dask cluster, into a Parquet results folder.

    Each worker compiles a problem structure once; a case that cannot be read, built or solved becomes
    a failed row with its message. Exit code 0 when the batch completed, whatever its rows say.
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from invrecon.batch import BatchInputError, run_batch
    from invrecon.batch.worker import limit_threads

    limit_threads()
    if scheduler is not None and workers is not None:
        warn("--workers applies to local processes; the Dask cluster's workers solve the cases")
    columns = (TextColumn("solving"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=stderr, transient=True) as progress:
        task = progress.add_task("cases", total=None)

        def on_progress(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        try:
            summary = run_batch(cases, out, method, workers, scheduler, on_progress)
        except BatchInputError as err:
            raise fail(str(err)) from None
    if json_output:
        print_json(summary.as_dict())
        return
    stdout.print(_summary_table(summary))
    for name, reason in summary.skipped:
        stdout.print(f"skipped {name}: {reason}", highlight=False, markup=False)
