"""The ``invrecon`` command line: the typer app, one module per subcommand.

Every subcommand takes ``--json`` (the machine-readable result alone on stdout). Exit codes: 0
success, 2 bad input (the message on stderr names the field), 1 a solver that did not converge.
The command modules import the models only inside the commands that run them.
"""

from __future__ import annotations

import typer

from invrecon.cli.crush import crush
from invrecon.cli.fit_crush import fit_crush
from invrecon.cli.impact import impact
from invrecon.cli.simulate import simulate
from invrecon.cli.solve import solve
from invrecon.cli.spin2 import spin2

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


def main() -> None:
    """Entry point of the ``invrecon`` script."""
    app()
