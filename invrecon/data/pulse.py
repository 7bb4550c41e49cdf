"""Reading a crash pulse from a CSV file: a time column and acceleration columns, units in the header.

The file is plain CSV. Blank lines and lines that start with ``#`` are skipped; the first other line
is the header, every later one a sample. Each header names its column and its unit, in one of two
forms:

- ``NAME [UNIT]``, with any unit pint reads: ``t [ms]``, ``ax [g]``, ``a_x [ft/s^2]``;
- ``NAME_UNIT``, the unit after the last underscore, for units without ``/`` or ``^``: ``time_s``,
  ``acceleration_g``, ``ay_g``.

The first column is the time, in any time unit; it must increase at a constant step (the criteria
of :mod:`invrecon.models.occupant` take evenly sampled records). The other columns are the vehicle's
acceleration in SAE axes (x forward, y right, z down), named ``ax``, ``a_x``, ``x``, ``acceleration_x``
or ``longitudinal`` (and the same with y / ``lateral``, z / ``vertical``); one column named ``a`` or
``acceleration`` is the longitudinal one. In an acceleration unit, ``g`` (or ``G``) is standard
gravity, as crash-test channels use it, not the gram. No JAX at import (the step is checked by
:func:`invrecon.models.occupant.validate_sample_times`, imported when a file is read).
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from invrecon.units import UnitError, to_si

MIN_SAMPLES = 2
"""Fewest samples a pulse record may have."""

AXIS_NAMES = {
    "x": ("ax", "a_x", "x", "acceleration_x", "longitudinal"),
    "y": ("ay", "a_y", "y", "acceleration_y", "lateral"),
    "z": ("az", "a_z", "z", "acceleration_z", "vertical"),
}
"""Column names of each acceleration axis (compared in lower case)."""

SINGLE_NAMES = ("a", "acceleration")
"""Names of a single acceleration column, taken as the longitudinal (x) one."""

GRAVITY_UNITS = ("g", "G")
"""Acceleration units read as standard gravity (pint's ``g0``)."""

_BRACKETED = re.compile(r"^(?P<name>[^\[\]]*?)\s*\[(?P<unit>[^\[\]]+)\]$")
_SUFFIXED = re.compile(r"^(?P<name>.+)_(?P<unit>[A-Za-z][A-Za-z0-9]*)$")


class PulseFileError(ValueError):
    """A pulse CSV that cannot be read; the message names the line or the column."""


@dataclass(frozen=True)
class PulseRecord:
    """An evenly sampled acceleration record, SI.

    Attributes
    ----------
    time_step : [s] the sampling step.
    start_time : [s] the time of the first sample on the file's clock (the criteria count from it).
    acceleration : [m/s^2] the components read, by axis (``"x"``, ``"y"``, ``"z"``), each of shape (n,).
    columns : the header of each axis's column, by axis.
    """

    time_step: float
    start_time: float
    acceleration: dict[str, np.ndarray]
    columns: dict[str, str]

    @property
    def samples(self) -> int:
        """Number of samples."""
        return len(next(iter(self.acceleration.values())))

    def component(self, axis: str) -> np.ndarray:
        """The component along ``axis`` [m/s^2]; zeros when the file has no such column."""
        return self.acceleration.get(axis, np.zeros(self.samples))


def split_header(header: str) -> tuple[str, str]:
    """The (name, unit) of a column header, ``NAME [UNIT]`` or ``NAME_UNIT``.

    Raises
    ------
    PulseFileError
        When the header has neither form.
    """
    text = header.strip()
    match = _BRACKETED.match(text) or _SUFFIXED.match(text)
    if match is None or not match.group("name").strip():
        raise PulseFileError(
            f"column {header!r}: a header names the column and its unit, as 'NAME [UNIT]' "
            "('t [ms]', 'ax [g]') or 'NAME_UNIT' ('time_s', 'acceleration_g')"
        )
    return match.group("name").strip(), match.group("unit").strip()


def _unit_factor(header: str, unit: str, kind: str) -> float:
    """The SI size of one ``unit`` of ``kind`` ("time" or "acceleration")."""
    if kind == "acceleration" and unit in GRAVITY_UNITS:
        unit = "g0"
    try:
        return to_si(f"1 {unit}", kind)
    except UnitError as err:
        raise PulseFileError(f"column {header!r}: the unit {unit!r} is not {kind} ({err})") from None


def _axis(header: str, name: str, single: bool) -> str:
    """The axis a column's name stands for."""
    key = name.lower()
    for axis, names in AXIS_NAMES.items():
        if key in names:
            return axis
    if key in SINGLE_NAMES and single:
        return "x"
    allowed = ", ".join(name for names in AXIS_NAMES.values() for name in names)
    raise PulseFileError(
        f"column {header!r}: {name!r} is not an acceleration axis; name it one of {allowed} "
        f"(or {' or '.join(SINGLE_NAMES)} for a single longitudinal column)"
    )


def _rows(path: Path) -> list[tuple[int, list[str]]]:
    """The (line number, fields) of the lines that are not blank or comments."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as err:
        raise PulseFileError(f"cannot read the file ({err})") from None
    rows = []
    for number, fields in enumerate(csv.reader(text.splitlines()), start=1):
        if not fields or all(not f.strip() for f in fields) or fields[0].lstrip().startswith("#"):
            continue
        rows.append((number, [f.strip() for f in fields]))
    return rows


def read_pulse_csv(path: str | Path) -> PulseRecord:
    """Read a pulse CSV (see the module docstring for the header convention).

    Parameters
    ----------
    path : the CSV file.

    Returns
    -------
    PulseRecord

    Raises
    ------
    PulseFileError
        When a header has no unit or an unknown name, a value is not a finite number, a row has the
        wrong number of fields, the time does not increase at a constant step, or there are fewer
        than :data:`MIN_SAMPLES` samples. The message names the line or the column.
    """
    from invrecon.models.occupant import validate_sample_times

    rows = _rows(Path(path))
    if not rows:
        raise PulseFileError("the file has no header line")
    header_line, headers = rows[0]
    if len(headers) < 2:
        raise PulseFileError(
            f"line {header_line}: a pulse needs a time column and at least one acceleration column"
        )
    parts = [split_header(h) for h in headers]
    time_factor = _unit_factor(headers[0], parts[0][1], "time")
    axes, columns = [], {}
    for header, (name, _) in zip(headers[1:], parts[1:], strict=True):
        axis = _axis(header, name, single=len(headers) == 2)
        if axis in columns:
            raise PulseFileError(f"columns {columns[axis]!r} and {header!r} are both the {axis} axis")
        axes.append(axis)
        columns[axis] = header
    factors = [
        _unit_factor(h, unit, "acceleration") for h, (_, unit) in zip(headers[1:], parts[1:], strict=True)
    ]
    values = []
    for line, fields in rows[1:]:
        if len(fields) != len(headers):
            raise PulseFileError(f"line {line}: {len(fields)} fields, the header has {len(headers)}")
        row = []
        for header, field in zip(headers, fields, strict=True):
            try:
                number = float(field)
            except ValueError:
                raise PulseFileError(f"line {line}, column {header!r}: {field!r} is not a number") from None
            if not math.isfinite(number):
                raise PulseFileError(f"line {line}, column {header!r}: {field!r} is not finite")
            row.append(number)
        values.append((line, row))
    if len(values) < MIN_SAMPLES:
        raise PulseFileError(f"{len(values)} sample(s): a pulse record needs at least {MIN_SAMPLES}")
    times = np.array([row[0] for _, row in values]) * time_factor
    for k in range(1, len(values)):
        if not times[k] > times[k - 1]:
            raise PulseFileError(
                f"line {values[k][0]}: the time {values[k][1][0]:g} does not come after "
                f"{values[k - 1][1][0]:g} on line {values[k - 1][0]}: the time of a pulse must increase"
            )
    try:
        step = validate_sample_times(times - times[0], f"column {headers[0]!r}")
    except ValueError as err:
        raise PulseFileError(str(err)) from None
    acceleration = {
        axis: np.array([row[1 + k] for _, row in values]) * factors[k] for k, axis in enumerate(axes)
    }
    return PulseRecord(time_step=step, start_time=float(times[0]), acceleration=acceleration, columns=columns)
