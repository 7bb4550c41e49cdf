"""Reading full-width fixed rigid-barrier tests: the columns of NHTSA's Vehicle Crash Test Database.

:func:`read_barrier_tests` returns the usable tests in SI, each rejected row with its reason, and
the repeated-impact series (cumulative crush). The file ``data/nhtsa_frontal_rigid_barrier_tests.csv``
of the repository is such an export; its README gives the source and caveats. Plain Python (no JAX).
"""

from __future__ import annotations

import csv
import datetime as dt
import itertools
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from invrecon.units import KILOMETRE_PER_HOUR, MILLIMETRE
from invrecon.validation import (
    MAX_SPEED,
    MAX_VEHICLE_MASS,
    MAX_VEHICLE_WIDTH,
    MIN_VEHICLE_MASS,
    PROFILE_POINT_COUNTS,
    decode_utf8,
    validate_range,
)

MAX_CRUSH = 1.5
"""Largest residual crush accepted from a barrier test [m]; more is a recording error."""
MIN_DAMAGE_WIDTH = 0.3
"""Narrowest damage width accepted from a frontal barrier test [m]."""
MAX_DAMAGE_WIDTH = 3.0
"""Widest damage width accepted [m]: no road vehicle's front is wider."""
DAMAGE_WIDTH_TOLERANCE = 1.10
"""A damage width may exceed the vehicle width by at most 10% (bumper overhang, rounding)."""
SERIES_MAX_TEST_GAP = 3
"""Repeated impacts on one vehicle: test numbers at most this far apart..."""
SERIES_MAX_DAYS = 1
"""...and test dates at most this many days apart, with the same make, model, year and mass."""

REQUIRED_COLUMNS = (
    "make",
    "model",
    "model_year",
    "mass_kg",
    "speed_kmh",
    "vehicle_width_mm",
    "damage_width_mm",
    *(f"c{i}_mm" for i in range(1, 7)),
)


class BarrierTestError(ValueError):
    """A barrier-test file or row that cannot be used; the message names the column."""


@dataclass(frozen=True)
class BarrierTest:
    """One usable full-width rigid-barrier test, SI.

    ``speed`` is the impact speed of this test; ``energy_speed`` the speed that carries the
    cumulative crush energy (equal to ``speed`` except after repeated impacts on one vehicle).
    """

    test_no: int
    make: str
    model: str
    model_year: str
    mass: float
    speed: float
    energy_speed: float
    damage_width: float
    depths: tuple[float, ...]
    notes: tuple[str, ...] = ()
    series: tuple[int, ...] = ()

    @property
    def vehicle(self) -> str:
        """Group label: model year, make and model."""
        return " ".join(p for p in (self.model_year, self.make, self.model) if p)


@dataclass(frozen=True)
class RejectedRow:
    """A row not used, and why; ``vehicle`` is its model year, make and model as far as given."""

    test_no: int | None
    line: int
    reason: str
    vehicle: str = ""


@dataclass
class TestSet:
    """The tests read from a file: usable ones, rejected rows, and the repeated-impact series."""

    tests: list[BarrierTest]
    rejected: list[RejectedRow]
    series: list[tuple[int, ...]] = field(default_factory=list)


def _number(row: dict[str, str], column: str) -> float | None:
    text = (row.get(column) or "").strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise BarrierTestError(f"{column} = {text!r} is not a number") from None
    if not math.isfinite(value):
        raise BarrierTestError(f"{column} = {text!r} is not finite")
    return value


def _profile(row: dict[str, str]) -> tuple[float, ...]:
    """Depths [m] from c1_mm..c6_mm: trailing zeros or blanks mean fewer points (README)."""
    values = [_number(row, f"c{i}_mm") for i in range(1, 7)]
    present = [v is not None and v != 0.0 for v in values]
    if not any(present):
        raise BarrierTestError("c1_mm..c6_mm: no crush recorded")
    count = max(i for i, p in enumerate(present) if p) + 1
    for i in range(count):
        value = values[i]
        if value is None:
            raise BarrierTestError(f"c{i + 1}_mm is blank inside a {count}-point profile")
        if value < 0:
            raise BarrierTestError(f"c{i + 1}_mm = {value:g}: negative crush (a sign-flipped record)")
        if value * MILLIMETRE > MAX_CRUSH:
            raise BarrierTestError(
                f"c{i + 1}_mm = {value:g}: more than {MAX_CRUSH * 1000:.0f} mm of residual crush "
                "is not a credible barrier-test record"
            )
    if count not in PROFILE_POINT_COUNTS:
        raise BarrierTestError(
            f"c1_mm..c{count}_mm: {count} crush points (the rest 0 or blank); CRASH3 profiles have "
            "2, 4 or 6 equally spaced depths"
        )
    return tuple(v * MILLIMETRE for v in values[:count])


def _widths(row: dict[str, str]) -> tuple[float, list[str]]:
    vehicle_width = _number(row, "vehicle_width_mm")
    damage_width = _number(row, "damage_width_mm")
    if vehicle_width is not None and vehicle_width <= 0:
        vehicle_width = None
    if vehicle_width is not None and vehicle_width > MAX_VEHICLE_WIDTH / MILLIMETRE:
        raise BarrierTestError(
            f"vehicle_width_mm = {vehicle_width:g}: more than {MAX_VEHICLE_WIDTH * 1000:.0f} mm, "
            "wider than any road vehicle"
        )
    notes = []
    if damage_width is None or damage_width == 0:
        if vehicle_width is None:
            raise BarrierTestError("damage_width_mm and vehicle_width_mm: neither is recorded")
        notes.append("damage_width_mm not recorded: the vehicle width stands in")
        damage_width = vehicle_width
    if damage_width < MIN_DAMAGE_WIDTH / MILLIMETRE:
        raise BarrierTestError(
            f"damage_width_mm = {damage_width:g}: narrower than {MIN_DAMAGE_WIDTH * 1000:.0f} mm "
            "is not a full-width barrier test"
        )
    if damage_width > MAX_DAMAGE_WIDTH / MILLIMETRE:
        raise BarrierTestError(
            f"damage_width_mm = {damage_width:g}: wider than {MAX_DAMAGE_WIDTH * 1000:.0f} mm "
            "(a placeholder value)"
        )
    if vehicle_width is not None and damage_width > DAMAGE_WIDTH_TOLERANCE * vehicle_width:
        raise BarrierTestError(
            f"damage_width_mm = {damage_width:g} exceeds vehicle_width_mm = {vehicle_width:g} by "
            f"more than {100 * (DAMAGE_WIDTH_TOLERANCE - 1):.0f}%"
        )
    return damage_width * MILLIMETRE, notes


@dataclass
class _Row:
    line: int
    test_no: int | None
    raw: dict[str, str]
    date: dt.date | None
    mass: float | None
    speed: float | None
    problem: str | None = None
    repeated: bool = False

    @property
    def vehicle(self) -> str:
        """Model year, make and model, as far as the row gives them."""
        parts = (self.raw.get(c, "").strip() for c in ("model_year", "make", "model"))
        return " ".join(p.upper() for p in parts if p)


def read_barrier_tests(path: str | Path) -> TestSet:
    """Read a full-width rigid-barrier test export (NHTSA Vehicle Crash Test Database columns).

    Lines starting with ``#`` are comments. The columns used are ``test_no`` (optional),
    ``test_date`` (optional), ``make, model, model_year, mass_kg, speed_kmh, vehicle_width_mm,
    damage_width_mm, c1_mm .. c6_mm``. Rows that cannot be used are returned with the reason
    (negative, blank-gapped, implausible or missing crush; a depth count other than 2, 4, 6; missing
    or placeholder widths; a missing mass or speed). Repeated impacts on one vehicle (consecutive
    tests of the same make, model, year and mass within a day) carry cumulative crush: each later
    test's energy is the sum of the series so far (``energy_speed`` = root of the mass-weighted sum
    of squared speeds), and a series with a missing test is cut at the gap. A row with fewer or more
    fields than the header, a second copy of a row (same test_no, same values), every row of a
    test_no given twice with different values, and a mass, speed or width outside the range of road
    vehicles (:mod:`invrecon.validation`) are rejected too.

    Raises
    ------
    BarrierTestError
        When the file cannot be read, is not UTF-8 or not CSV, or lacks a required column.
    """
    path = Path(path)
    numbered = [(i + 1, line) for i, line in enumerate(read_lines(path)) if line.strip() and line[0] != "#"]
    if not numbered:
        raise BarrierTestError(f"{path}: no header line and no data")
    reader = csv.DictReader(line for _, line in numbered)
    rows = []
    try:
        header = reader.fieldnames or []
        missing = [c for c in REQUIRED_COLUMNS if c not in header]
        if missing:
            raise BarrierTestError(f"{path}: missing column(s) {', '.join(missing)}")
        for raw in reader:
            rows.append(_parse_row(numbered[reader.line_num - 1][0], raw, header))
    except csv.Error as err:
        line = numbered[max(reader.line_num, 1) - 1][0]
        raise BarrierTestError(f"{path}: line {line} is not CSV ({err})") from None
    _mark_repeated_tests(rows)
    series = _find_series([r for r in rows if not r.repeated])
    tests, rejected = [], []
    in_series = {id(r): s for s in series for r in s}
    for row in rows:
        try:
            if row.problem:
                raise BarrierTestError(row.problem)
            tests.append(_build_test(row, in_series.get(id(row))))
        except BarrierTestError as err:
            rejected.append(RejectedRow(row.test_no, row.line, str(err), row.vehicle))
    return TestSet(tests, rejected, [tuple(r.test_no for r in s) for s in series])


def read_lines(path: Path) -> list[str]:
    """The lines of a barrier-test file, which must be UTF-8.

    Raises
    ------
    BarrierTestError
        When the file cannot be read or is not UTF-8; the message names the file.
    """
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise BarrierTestError(f"{path}: cannot be read ({err.strerror or err})") from None
    try:
        return decode_utf8(raw).splitlines()
    except ValueError as err:
        raise BarrierTestError(f"{path}: {err}") from None


def _field_count_problem(raw: dict, header: list[str]) -> str | None:
    """Why a row does not have one field per column of the header (csv puts the surplus under None
    and fills a short row with None), or None."""
    if None in raw:
        return f"{len(header) + len(raw[None])} fields, more than the header's {len(header)}"
    given = [column for column in header if raw.get(column) is not None]
    if len(given) < len(header):
        return (
            f"the row ends after {given[-1]}: {len(given)} of the header's {len(header)} fields "
            "(a truncated row; its crush profile is incomplete)"
        )
    return None


def _parse_row(line: int, raw: dict, header: list[str]) -> _Row:
    problem = _field_count_problem(raw, header)
    raw = {column: raw.get(column) or "" for column in header}
    test_no = None
    text = raw.get("test_no", "").strip()
    if text.isdigit():
        test_no = int(text)
    try:
        date = dt.date.fromisoformat(raw.get("test_date", "").strip())
    except ValueError:
        date = None
    row = _Row(line, test_no, raw, date, None, None, problem)
    try:
        mass = _number(raw, "mass_kg")
        speed = _number(raw, "speed_kmh")
        if mass is None or mass <= 0:
            raise BarrierTestError(f"mass_kg = {raw['mass_kg']!r}: a positive test mass is needed")
        if speed is None or speed <= 0:
            raise BarrierTestError(f"speed_kmh = {raw['speed_kmh']!r}: a positive impact speed is needed")
        _check_range("mass_kg", mass, MIN_VEHICLE_MASS, MAX_VEHICLE_MASS, "kg", 1.0)
        _check_range("speed_kmh", speed * KILOMETRE_PER_HOUR, 0.0, MAX_SPEED, "km/h", KILOMETRE_PER_HOUR)
        row.mass, row.speed = mass, speed * KILOMETRE_PER_HOUR
    except BarrierTestError as err:
        row.problem = row.problem or str(err)
    return row


def _check_range(column: str, value: float, low: float, high: float, unit: str, scale: float) -> None:
    """Refuse a value [SI] outside the range of road vehicles, shown in the column's ``unit``."""
    try:
        validate_range(value, low, high, unit=unit, scale=scale)
    except ValueError as err:
        raise BarrierTestError(f"{column} = {value / scale:g}: {err} (the range of road vehicles)") from None


def _mark_repeated_tests(rows: list[_Row]) -> None:
    """Reject the second copy of a row, and every row of a test_no given twice with other values.

    A copy would be fitted twice; of two different rows for one test, which is right is unknown.
    Marked rows take no part in the repeated-impact series.
    """
    first: dict[int, _Row] = {}
    for row in rows:
        if row.test_no is None:
            continue
        earlier = first.setdefault(row.test_no, row)
        if earlier is row:
            continue
        row.repeated = True
        if row.raw == earlier.raw:
            row.problem = f"a duplicate of line {earlier.line} (test {row.test_no}); a test is fitted once"
            continue
        earlier.repeated = True
        for one, other in ((earlier, row), (row, earlier)):
            one.problem = (
                f"test {row.test_no} is also on line {other.line} with other values; which row is "
                "the test is unknown"
            )


def _identity(row: _Row) -> tuple[str, ...]:
    names = tuple(row.raw[c].strip().upper() for c in ("make", "model", "model_year"))
    return (*names, row.raw["mass_kg"].strip())


def _find_series(rows: list[_Row]) -> list[list[_Row]]:
    ordered = sorted((r for r in rows if r.test_no is not None), key=lambda r: r.test_no)
    series, current = [], []
    for previous, row in itertools.pairwise(ordered):
        linked = (
            _identity(row) == _identity(previous)
            and row.test_no - previous.test_no <= SERIES_MAX_TEST_GAP
            and row.date is not None
            and previous.date is not None
            and abs((row.date - previous.date).days) <= SERIES_MAX_DAYS
        )
        if linked:
            current = current or [previous]
            current.append(row)
        elif current:
            series.append(current)
            current = []
    if current:
        series.append(current)
    return series


def _build_test(row: _Row, series: list[_Row] | None) -> BarrierTest:
    depths = _profile(row.raw)
    width, notes = _widths(row.raw)
    energy_speed = row.speed
    numbers: tuple[int, ...] = ()
    if series is not None:
        numbers = tuple(r.test_no for r in series)
        earlier = [r for r in series if r.test_no < row.test_no]
        chain = [*earlier, row]
        for a, b in itertools.pairwise(chain):
            if b.test_no - a.test_no > 1:
                gap = ", ".join(str(n) for n in range(a.test_no + 1, b.test_no))
                raise BarrierTestError(
                    f"cumulative crush: test(s) {gap} of the repeated impacts "
                    f"{numbers[0]}-{numbers[-1]} on this vehicle are not in the file, so the "
                    "cumulative energy is unknown"
                )
        for r in earlier:
            if r.speed is None or r.mass is None:
                raise BarrierTestError(
                    f"cumulative crush: the earlier impact {r.test_no} on this vehicle has no "
                    "usable speed or mass"
                )
        if earlier:
            energy = sum(r.mass * r.speed**2 for r in chain)
            energy_speed = math.sqrt(energy / row.mass)
            notes.append(
                f"repeated impact {len(chain)} of {numbers[0]}-{numbers[-1]}: cumulative crush, "
                f"energy speed {energy_speed / KILOMETRE_PER_HOUR:.1f} km/h"
            )
    raw = row.raw
    return BarrierTest(
        test_no=row.test_no if row.test_no is not None else row.line,
        make=raw["make"].strip().upper(),
        model=raw["model"].strip().upper(),
        model_year=raw["model_year"].strip(),
        mass=row.mass,
        speed=row.speed,
        energy_speed=energy_speed,
        damage_width=width,
        depths=depths,
        notes=tuple(notes),
        series=numbers,
    )


def group_tests(tests: Iterable[BarrierTest]) -> dict[str, list[BarrierTest]]:
    """Tests grouped by model year, make and model, in file order."""
    groups: dict[str, list[BarrierTest]] = {}
    for test in tests:
        groups.setdefault(test.vehicle, []).append(test)
    return groups


def select_groups(groups: dict[str, list[BarrierTest]], text: str) -> dict[str, list[BarrierTest]]:
    """Groups whose label contains every word of ``text`` (case-insensitive), e.g. "accord 2001"."""
    words = text.upper().split()
    return {k: v for k, v in groups.items() if all(w in k.upper().split() for w in words)}
