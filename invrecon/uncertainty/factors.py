"""The factors of a study: fields of a case file set to low and high levels.

A factors file (TOML) has one ``[factors.NAME]`` table per factor, NAME as in the design's header::

    [factors.lat_stiffness]
    field = "vehicles[0].tires.cornering_stiffness"
    low = "12350 lbf/rad"
    high = "13650 lbf/rad"

    [factors.steer_angle]               # one factor setting several fields
    fields = ["vehicles[0].wheels.lf.steer", "vehicles[0].wheels.rf.steer"]
    low = "-5 deg"
    high = "5 deg"

    [factors.aero_drag]                 # a table: absent at the low level, these values at the high
    field = "vehicles[0].aerodynamics"
    high = { frontal_drag_coefficient = 0.4, frontal_area = "25 ft^2", side_drag_coefficient = 0.8,
             side_area = "60 ft^2", side_force_arm = "0.76 ft" }

Levels take the units of case files; every trial's case is validated by the case schema, so a level
outside a field's range is refused with the field's own message. For a Monte Carlo sweep a factor may
add ``distribution = "lognormal"`` (the default is ``"normal"``), and the file a ``[correlations]``
table of ``"a:b" = rho`` (:mod:`invrecon.uncertainty.monte_carlo`).
"""

from __future__ import annotations

import copy
import dataclasses
import re
import tomllib
from pathlib import Path
from typing import Any

from invrecon.case import Case, CaseError
from invrecon.case.loader import parse_case

DISTRIBUTIONS = ("normal", "lognormal")
"""How a Monte Carlo sweep may sample a factor."""

_STEP = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?")


@dataclasses.dataclass(frozen=True, eq=False)
class Factor:
    """One factor: the dotted case fields it sets and its low and high levels (case-file values).

    A level is a value or a table; ``low`` is None for a table that is absent at the low level.
    ``distribution`` (``normal`` or ``lognormal``) is how a Monte Carlo sweep samples the factor
    (:mod:`invrecon.uncertainty.monte_carlo`); a design of experiments ignores it.
    """

    name: str
    fields: tuple[str, ...]
    low: Any
    high: Any
    distribution: str = "normal"

    @property
    def is_table(self) -> bool:
        """Whether the factor sets a table (absent or one table at its low level, another at its high)."""
        return isinstance(self.high, dict)


def _path(field: str) -> list[str | int]:
    steps: list[str | int] = []
    for part in field.split("."):
        match = _STEP.fullmatch(part)
        if match is None:
            raise ValueError(f"field {field!r}: {part!r} is not a name or name[index]")
        steps.append(match.group(1))
        if match.group(2) is not None:
            steps.append(int(match.group(2)))
    return steps


def _parent(data: Any, field: str) -> tuple[Any, str | int]:
    steps = _path(field)
    node = data
    for step in steps[:-1]:
        try:
            if isinstance(step, str) and isinstance(node, dict) and step not in node:
                node[step] = {}
            node = node[step]
        except (KeyError, IndexError, TypeError):
            raise ValueError(f"field {field!r}: the case has no {step!r} there") from None
    return node, steps[-1]


def set_field(data: dict[str, Any], field: str, value: Any) -> None:
    """Set a dotted field (``vehicles[0].tires.cornering_stiffness``) of a case dictionary; None
    removes it."""
    node, last = _parent(data, field)
    if value is None:
        if isinstance(node, dict):
            node.pop(last, None)
        return
    try:
        node[last] = value
    except (IndexError, TypeError):
        raise ValueError(f"field {field!r}: the case has no {last!r} there") from None


def get_field(data: Any, field: str) -> Any:
    """The value of a dotted field of a case dictionary, or None where it is absent."""
    node = data
    for step in _path(field):
        try:
            node = node[step]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def read_factors(path: str | Path) -> list[Factor]:
    """The factors of a factors file, in the file's order.

    Raises
    ------
    ValueError
        When the file cannot be read, has no ``[factors]`` tables, or a factor lacks its field or a
        level.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ValueError(f"{path}: cannot be read ({err.strerror or err})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: not valid TOML: {err}") from None
    tables = data.get("factors")
    if not isinstance(tables, dict) or not tables:
        raise ValueError(f"{path}: no [factors.NAME] tables; a factors file names at least two factors")
    factors = []
    for name, table in tables.items():
        where = f"{path}: factors.{name}"
        if not isinstance(table, dict):
            raise ValueError(f"{where}: must be a table with field, low and high")
        fields = table.get("fields", [table["field"]] if "field" in table else None)
        if not fields or not all(isinstance(f, str) for f in fields):
            raise ValueError(f'{where}: give the case field it sets as field = "..." (or fields = [...])')
        for field in fields:
            _path(field)
        if "high" not in table:
            raise ValueError(f"{where}: no high level")
        high = table["high"]
        low = table.get("low")
        if low is None and not isinstance(high, dict):
            raise ValueError(f"{where}: no low level; only a table factor may be absent at its low level")
        if low is not None and isinstance(high, dict) != isinstance(low, dict):
            raise ValueError(f"{where}: low and high must both be tables or both be values")
        distribution = table.get("distribution", "normal")
        if distribution not in DISTRIBUTIONS:
            raise ValueError(f"{where}: distribution = {distribution!r}; use one of {list(DISTRIBUTIONS)}")
        factors.append(Factor(name, tuple(fields), low, high, distribution))
    return factors


def case_data(case: Case) -> dict[str, Any]:
    """A case as the dictionary of a case file (SI numbers), ready for :func:`set_field`."""
    return case.model_dump(exclude_unset=True, by_alias=True)


def case_at(base: dict[str, Any], settings: dict[Factor, Any], source: str = "<trial>") -> Case:
    """The case ``base`` with each factor's fields set to the given level, validated.

    Raises
    ------
    ValueError
        When a field does not exist or the schema refuses a level (the schema's message).
    """
    data = copy.deepcopy(base)
    for factor, value in settings.items():
        for field in factor.fields:
            set_field(data, field, copy.deepcopy(value))
    try:
        return parse_case(data, source)
    except CaseError as err:
        raise ValueError("; ".join(err.messages)) from None


def level(factor: Factor, coded: float) -> Any:
    """The case-file value of a factor at the coded level -1 or +1."""
    return factor.high if coded > 0 else factor.low


def coded_nominal(base: dict[str, Any], factors: list[Factor]) -> list[float]:
    """Each factor's coded level in the case itself: (2 v - low - high) / (high - low) with the
    values in SI, or for a table +1 (-1) where the case's table is the high (low) level."""
    coded = []
    for factor in factors:
        field = factor.fields[0]
        if factor.is_table:
            full = parse_case(copy.deepcopy(base)).model_dump(by_alias=True)
            levels = [case_at(base, {factor: v}).model_dump(by_alias=True) for v in (factor.low, factor.high)]
            value = get_field(full, field)
            if value == get_field(levels[1], field):
                coded.append(1.0)
            elif value == get_field(levels[0], field):
                coded.append(-1.0)
            else:
                raise ValueError(
                    f"factors.{factor.name}: the case's {field} is neither the low nor the high level"
                )
            continue
        low, high, value = si_levels(base, factor)
        coded.append((2.0 * value - low - high) / (high - low))
    return coded


def si_levels(base: dict[str, Any], factor: Factor) -> tuple[float, float, float]:
    """A value factor's low level, high level and value in the case, in SI units (as validated).

    Raises
    ------
    ValueError
        For a table factor, a field the case lacks, or equal low and high levels.
    """
    if factor.is_table:
        raise ValueError(f"factors.{factor.name}: a table factor has no numeric levels")
    field = factor.fields[0]
    low = get_field(case_data(case_at(base, {factor: factor.low})), field)
    high = get_field(case_data(case_at(base, {factor: factor.high})), field)
    value = get_field(base, field)
    if value is None:
        value = get_field(parse_case(copy.deepcopy(base)).model_dump(by_alias=True), field)
    if value is None:
        raise ValueError(f"factors.{factor.name}: the case has no value at {field!r}")
    if high == low:
        raise ValueError(f"factors.{factor.name}: low and high are the same value")
    return float(low), float(high), float(value)


def read_correlations(path: str | Path) -> dict[str, float]:
    """The ``[correlations]`` table of a factors file, ``"a:b" = rho`` (empty when absent), for a
    Monte Carlo sweep."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ValueError(f"{path}: cannot be read ({err.strerror or err})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: not valid TOML: {err}") from None
    table = data.get("correlations", {})
    if not isinstance(table, dict) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in table.values()
    ):
        raise ValueError(f'{path}: [correlations] holds numbers, "a:b" = rho')
    return {pair: float(rho) for pair, rho in table.items()}
