"""The ``invrecon`` command line: the typer app, one module per subcommand.

Every subcommand takes ``--json`` (the machine-readable result alone on stdout). Exit codes: 0
success, 2 bad input (the message on stderr names the field), 1 a solver that did not converge.
The command modules import the models only inside the commands that run them. The ``invrecon``
script keeps JAX's compiled code between runs in ``$INVRECON_CACHE_DIR`` (default
``~/.cache/invrecon/jax``; ``INVRECON_CACHE_DIR=off`` switches it off).
"""

from __future__ import annotations

import contextlib
import os
import sys
from typing import NoReturn

import typer

from invrecon.cli.batch import batch
from invrecon.cli.crush import crush
from invrecon.cli.doe import doe
from invrecon.cli.fit_crush import fit_crush
from invrecon.cli.impact import impact
from invrecon.cli.posterior import posterior
from invrecon.cli.report import report
from invrecon.cli.roadside import roadside_app
from invrecon.cli.score import score
from invrecon.cli.severity import severity
from invrecon.cli.simulate import simulate
from invrecon.cli.solve import solve
from invrecon.cli.spin2 import spin2
from invrecon.cli.sweep import sweep
from invrecon.cli.synth import synth
from invrecon.config import (
    MULTI_OUTPUT_FUSION_COMMANDS,
    compilation_cache_dir,
    compilation_cache_environment,
    multi_output_fusion_environment,
)

app = typer.Typer(
    name="invrecon",
    help="Reconstruct road collisions as a differentiable inverse problem.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)
app.command("simulate")(simulate)
app.command("spin2")(spin2)
app.command("impact")(impact)
app.command("crush")(crush)
app.command("fit-crush")(fit_crush)
app.command("solve")(solve)
app.command("report")(report)
app.command("batch")(batch)
app.command("synth")(synth)
app.command("score")(score)
app.command("doe")(doe)
app.command("sweep")(sweep)
app.command("posterior")(posterior)
app.command("severity")(severity)
app.add_typer(roadside_app, name="roadside")


QUICK_EXIT_COMMANDS = ("simulate", "spin2", "impact", "crush", "fit-crush", "solve", "severity", "roadside")
"""The commands of one case that end the process as soon as their output is written, where they ran
JAX: the interpreter's teardown of JAX's backend and of the compiled functions would take another
0.1 to 0.4 s. They leave no thread or process running, and every cache file is written atomically
before the command returns."""


def main() -> None:
    """Entry point of the ``invrecon`` script: the compilation cache on, and multi-output fusion for
    the commands that simulate spin-outs (see :mod:`invrecon.config`), then the command; a command of
    :data:`QUICK_EXIT_COMMANDS` that ran JAX then ends the process at once (:func:`_exit_now`)."""
    for name, value in compilation_cache_environment(compilation_cache_dir()).items():
        os.environ.setdefault(name, value)
    command = next((word for word in sys.argv[1:] if not word.startswith("-")), None)
    if command in MULTI_OUTPUT_FUSION_COMMANDS:
        os.environ.update(multi_output_fusion_environment())
    try:
        app()
    except SystemExit as done:
        if command in QUICK_EXIT_COMMANDS and "jax" in sys.modules:
            _exit_now(done.code)
        raise


def _exit_now(code: int | str | None) -> NoReturn:
    """End the process with ``code`` as ``sys.exit`` would (a text is printed and gives 1), after
    flushing the standard streams, without the interpreter's teardown (``os._exit``)."""
    if isinstance(code, str):
        print(code, file=sys.stderr)
        code = 1
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed pipe: nothing more can reach it
            stream.flush()
    os._exit(code or 0)
