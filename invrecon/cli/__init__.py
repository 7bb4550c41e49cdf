"""The ``invrecon`` command line: the typer app, one module per subcommand.

Every subcommand takes ``--json`` (the machine-readable result alone on stdout). Exit codes: 0
success, 2 bad input (the message on stderr names the field), 1 a solver that did not converge.
The command modules import the models only inside the commands that run them. The ``invrecon``
script keeps JAX's compiled code between runs in ``$INVRECON_CACHE_DIR`` (default
``~/.cache/invrecon/jax``; ``INVRECON_CACHE_DIR=off`` switches it off).
"""

from __future__ import annotations

import os
import sys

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


def main() -> None:
    """Entry point of the ``invrecon`` script: the compilation cache on, and multi-output fusion for
    the commands that simulate spin-outs (see :mod:`invrecon.config`), then the command."""
    for name, value in compilation_cache_environment(compilation_cache_dir()).items():
        os.environ.setdefault(name, value)
    command = next((word for word in sys.argv[1:] if not word.startswith("-")), None)
    if command in MULTI_OUTPUT_FUSION_COMMANDS:
        os.environ.update(multi_output_fusion_environment())
    app()
