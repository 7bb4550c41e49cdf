"""``invrecon synth N --out DIR [--seed S] [--json]``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from invrecon.cli._common import EXIT_NOT_CONVERGED, JsonOption, fail, print_json, stderr, stdout

CountArgument = Annotated[int, typer.Argument(help="How many case files to write.", show_default=False)]
OutOption = Annotated[
    Path, typer.Option("--out", help="Folder for the case files (created).", show_default=False)
]
SeedOption = Annotated[
    int, typer.Option("--seed", min=0, help="Seed of the set: the same seed writes the same files.")
]


def synth(
    count: CountArgument, out: OutOption, seed: SeedOption = 0, json_output: JsonOption = False
) -> None:
    """Write N synthetic front-to-side collisions drawn from the priors, each with its truth.

    The evidence (rest positions and headings with noise, crush profiles) is simulated with a 0.5 ms
    step, finer than the solve's 10 ms; [solve.truth] records the values it was made from.
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from invrecon.batch.synthetic import write_synthetic_set

    if count < 1:
        raise fail(f"N = {count}: give at least one case")
    if out.exists() and not out.is_dir():
        raise fail(f"--out {out}: a file, not a folder")
    columns = (TextColumn("writing"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=stderr, transient=True) as progress:
        task = progress.add_task("cases", total=count)
        try:
            paths = write_synthetic_set(
                count, out, seed, lambda done, total: progress.update(task, completed=done)
            )
        except ValueError as err:
            raise fail(str(err), EXIT_NOT_CONVERGED) from None
        except OSError as err:
            raise fail(f"--out {out}: cannot write the case files ({err.strerror or err})") from None
    if json_output:
        print_json({"cases": count, "seed": seed, "out": str(out), "files": [str(p) for p in paths]})
    else:
        stdout.print(f"wrote {count} synthetic case files (seed {seed}) to {out}", highlight=False)
