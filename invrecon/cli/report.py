"""``invrecon report CASE --out report.html [--method optax|casadi|crash3] [--units us|si] [--json]``.

Solves the case as ``invrecon solve`` does and writes the reconstruction report: one self-contained
HTML page (docs/report.md). :func:`write_report_file` is shared with ``invrecon solve --report``.
"""

from __future__ import annotations

import shlex
import time
from pathlib import Path
from typing import Annotated

import typer

from invrecon.cli._common import (
    EXIT_NOT_CONVERGED,
    CaseArgument,
    JsonOption,
    UnitsOption,
    check_output,
    fail,
    print_json,
    read_case,
    read_units,
    stdout,
    warn,
)
from invrecon.cli.solve import MethodOption, result_payload

OutOption = Annotated[
    Path, typer.Option("--out", help="Write the report to this HTML file.", show_default=False)
]


def write_report_file(
    problem, result, path: Path, units, case: Path, command: str, compiling=None
) -> tuple[int, float]:
    """Write the report of a solved problem to ``path``; return its size [bytes] and the seconds it
    took after the solve (after ``compiling``, the future of
    :func:`invrecon.report.fit.compile_in_background`, where given). Exit 2 naming ``path`` where it
    cannot be written."""
    from invrecon.report.fit import solution_fit, solution_theta
    from invrecon.report.reconstruction import write_report

    if compiling is not None:
        compiling.result()
    started = time.perf_counter()
    fit = solution_fit(problem, solution_theta(problem, result))
    try:
        size = write_report(path, problem, result, units, case_path=case, command=command, fit=fit)
    except OSError as err:
        raise fail(f"{path}: cannot be written ({err.strerror or err})") from None
    return size, time.perf_counter() - started


def say_written(path: Path, size: int, seconds: float) -> None:
    """Tell a person where the report went, how large it is and how long it took."""
    stdout.print(
        f"report written to {path} ({size / 1024:.0f} KiB in {seconds:.2f} s)",
        highlight=False,
        soft_wrap=True,
    )


def report(
    case: CaseArgument,
    out: OutOption,
    method: MethodOption = "optax",
    units: UnitsOption = "us",
    json_output: JsonOption = False,
) -> None:
    """Solve a case and write its reconstruction report: one self-contained HTML page."""
    system = read_units(units)
    check_output(out, "--out")
    from invrecon.inverse import METHODS, build_problem, solve_problem
    from invrecon.report.fit import compile_in_background

    if method not in METHODS:
        raise fail(f"--method = {method!r}: use one of {', '.join(METHODS)}")
    spec = read_case(case)
    try:
        problem = build_problem(spec)
        compiling = compile_in_background(problem)
        result = solve_problem(problem, method)
    except ValueError as err:
        raise fail(str(err)) from None
    command = shlex.join(
        ["invrecon", "report", str(case), "--out", str(out), "--method", method, "--units", units]
    )
    size, seconds = write_report_file(problem, result, out, system, case, command, compiling)
    if json_output:
        print_json({**result_payload(result), "report": str(out)})
    else:
        say_written(out, size, seconds)
        stdout.print(result.message, highlight=False)
    for warning in result.warnings:
        warn(warning)
    if not result.converged:
        raise fail(f"the solve did not converge: {result.message}; the report says so", EXIT_NOT_CONVERGED)
    if not result.fit_ok:
        raise fail(
            f"the evidence does not fit the model: {result.message}; the report says so", EXIT_NOT_CONVERGED
        )
