"""What every command shares: the consoles, exit codes, case reading, JSON output, option types."""

from __future__ import annotations

import contextlib
import json
import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from invrecon.case import Case, CaseError, load_case

EXIT_BAD_INPUT = 2
EXIT_NOT_CONVERGED = 1

stdout = Console()
stderr = Console(stderr=True)

CaseArgument = Annotated[Path, typer.Argument(help="Case file (TOML).", show_default=False)]
JsonOption = Annotated[bool, typer.Option("--json", help="Print the result as JSON on stdout.")]
SpinOutVehicleOption = Annotated[
    str | None,
    typer.Option("--vehicle", help="Vehicle id to simulate; the first with a separation state."),
]
PlotOption = Annotated[
    Path | None, typer.Option("--plot", help="Write a scale diagram to this file (PNG, PDF, SVG).")
]


def fail(message: str, code: int = EXIT_BAD_INPUT) -> typer.Exit:
    """Print ``message`` on stderr and return the exit to raise."""
    stderr.print("[bold red]error:[/] ", end="", highlight=False)
    stderr.print(message, highlight=False, markup=False, soft_wrap=True)
    return typer.Exit(code)


def check_output(path: Path, option: str, example: str = "report.html") -> None:
    """Exit 2 naming ``option`` where ``path`` cannot be written: a folder (the message suggests
    ``example`` in it), or in a missing folder."""
    if path.is_dir():
        raise fail(f"{option} = {path}: is a folder; give a file name such as {path / example}")
    if not path.resolve().parent.is_dir():
        raise fail(f"{option} = {path}: the folder {path.resolve().parent} does not exist")


def check_image(path: Path, option: str = "--plot") -> None:
    """:func:`check_output`, and exit 2 naming ``option`` where matplotlib cannot write ``path``'s format
    (its suffix)."""
    check_output(path, option, "plot.png")
    from matplotlib.figure import Figure

    formats = Figure().canvas.get_supported_filetypes()
    if path.suffix.lower().lstrip(".") not in formats:
        raise fail(
            f"{option} = {path}: not an image format matplotlib writes; end the name with one of "
            + ", ".join(f".{name}" for name in sorted(formats))
        )


@contextlib.contextmanager
def writing(path: Path, option: str):
    """Exit 2 naming ``option`` and ``path`` where writing the file in the block fails (no permission,
    a full disk)."""
    try:
        yield
    except OSError as err:
        raise fail(f"{option} = {path}: {err.strerror or err}") from None


def warn(message: str) -> None:
    """Print a warning on stderr."""
    stderr.print(f"warning: {message}", highlight=False, markup=False, soft_wrap=True)


def read_case(path: Path) -> Case:
    """Load a case file or exit with code 2 and every problem on stderr."""
    try:
        return load_case(path)
    except CaseError as err:
        for message in err.messages:
            stderr.print(message, highlight=False, markup=False, soft_wrap=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None


def print_json(payload: dict[str, Any]) -> None:
    """Write ``payload`` as JSON on stdout; a non-finite number is a bug, so it is refused."""
    sys.stdout.write(json.dumps(payload, indent=2, allow_nan=False) + "\n")


def finite(value: float) -> float:
    """``value`` as a float, or exit 1 saying the model returned a non-finite value."""
    value = float(value)
    if not math.isfinite(value):
        raise fail(f"the model returned a non-finite value ({value})", EXIT_NOT_CONVERGED)
    return value


UnitsOption = Annotated[
    str,
    typer.Option(
        "--units",
        envvar="INVRECON_UNITS",
        help="Units of tables and figures: us (ft, mph, lb) or si (m, km/h, kg); JSON is SI.",
    ),
]


def read_units(name: str):
    """The :class:`invrecon.report.units.UnitSystem` that ``--units`` names, or exit 2 naming it."""
    from invrecon.report.units import unit_system

    try:
        return unit_system(name)
    except ValueError as err:
        raise fail(str(err)) from None
