"""Units at the edges: pint parses quantities in case files and on the command line; SI inside.

A quantity is either a string with a unit (``"3186 lbf"``, ``"42.1 mph"``, ``"-436.43 deg/s"``) or a
bare number, which is taken as SI. :func:`to_si` returns the magnitude in the SI unit of the expected
dimension (m, kg, s, N, rad and their products), or raises :class:`UnitError` naming the rule.
A string is one plain number, a space and a unit expression: the number is read as a float and pint
reads only the (checked) unit, so no arithmetic in a case file is ever evaluated.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import shutil
import threading
from functools import cache
from pathlib import Path
from tokenize import TokenError
from typing import TYPE_CHECKING

from invrecon.config import write_atomically

if TYPE_CHECKING:
    import pint


@cache
def registry() -> pint.UnitRegistry:
    """The pint registry, built on first use (importing pint and reading its definitions takes about
    a third of a second, which ``invrecon --help`` and a case without unit strings do not pay).

    Where JAX's persistent compilation cache is switched on by its environment variable (the
    ``invrecon`` command sets ``JAX_COMPILATION_CACHE_DIR``, :mod:`invrecon.config`), pint keeps its
    parsed definitions in ``pint/definitions-DIGEST/`` beside it: a later process reads them back in
    about 15 ms instead of parsing them again (about 0.2 s). The conversion factor of each unit
    expression read is kept in ``pint/`` too (:func:`_multiplier`).

    The definitions are kept per pint installation (:func:`_definitions_folder`): pint's cache records
    the absolute paths of the files it parsed, and one folder shared by two installations fails in
    the second once the first is removed (hgrecco/pint#1572). A cache that cannot be read is removed
    and written again; where the folder cannot be made, pint parses its definitions without one."""
    import pint

    folder = _definitions_folder()
    if folder is not None:
        with contextlib.suppress(OSError):
            return pint.UnitRegistry(cache_folder=folder)
        shutil.rmtree(folder, ignore_errors=True)
        with contextlib.suppress(OSError):
            return pint.UnitRegistry(cache_folder=folder)
    # No cache folder, or one that cannot be made: the definitions parsed again in every process.
    return pint.UnitRegistry()


def _definitions_folder() -> Path | None:
    """pint's cache folder for its parsed definitions, ``pint/definitions-DIGEST`` beside JAX's
    persistent compilation cache (DIGEST: the installed pint's folder and version), or None where
    that cache is off."""
    folder = os.environ.get("JAX_COMPILATION_CACHE_DIR")
    if not folder:
        return None
    import pint

    installed = f"{Path(pint.__file__).parent} {pint.__version__}"
    return Path(folder).parent / "pint" / f"definitions-{hashlib.sha256(installed.encode()).hexdigest()[:16]}"


STANDARD_GRAVITY = 9.80665
"""Standard acceleration of gravity [m/s^2] (32.174 ft/s^2, 386.1 in/s^2)."""

FOOT = 0.3048
"""One international foot [m]."""
INCH = 0.0254
"""One inch [m]."""
MPH = 0.44704
"""One mile per hour [m/s]."""
POUND_FORCE = 4.4482216152605
"""One pound-force [N]."""
DEGREE = math.pi / 180.0
"""One degree [rad]."""
CENTIMETRE = 0.01
"""One centimetre [m]."""
MILLIMETRE = 1e-3
"""One millimetre [m]."""
KILOMETRE_PER_HOUR = 1000.0 / 3600.0
"""One kilometre per hour [m/s]."""
FOOT_POUND = FOOT * POUND_FORCE
"""One foot-pound of energy or work [J]."""

# The SI unit that each dimension kind is stored in.
SI_UNITS: dict[str, str] = {
    "length": "m",
    "area": "m^2",
    "mass": "kg",
    "force": "N",
    "time": "s",
    "speed": "m/s",
    "acceleration": "m/s^2",
    "angle": "rad",
    "angular_velocity": "rad/s",
    "yaw_inertia": "kg*m^2",
    "cornering_stiffness": "N/rad",
    "stiffness_per_width": "N/m^2",
    "force_per_width": "N/m",
    "density": "kg/m^3",
    "energy": "J",
    "damping": "N*s/m",
    "soil_modulus": "N/m^4",
    "dimensionless": "",
}

LARGEST_MAGNITUDE = 1e12
"""The largest |SI magnitude| :func:`to_si` accepts by default: beyond any physical value of any kind."""

MAX_TEXT_LENGTH = 100
"""The longest quantity string [characters] :func:`to_si` reads."""

MAX_EXPONENT_DIGITS = 2
"""The most digits of an exponent inside a unit expression (``"s^2"``, ``"m^-3"``)."""

# Each kind with its article, for messages.
_NAMES: dict[str, str] = {
    "length": "a length",
    "area": "an area",
    "mass": "a mass",
    "force": "a force",
    "time": "a time",
    "speed": "a speed",
    "acceleration": "an acceleration",
    "angle": "an angle",
    "angular_velocity": "an angular velocity",
    "yaw_inertia": "a yaw inertia",
    "cornering_stiffness": "a cornering stiffness",
    "stiffness_per_width": "a stiffness per width",
    "force_per_width": "a force per width",
    "density": "a density",
    "energy": "an energy",
    "damping": "a damping coefficient",
    "soil_modulus": "a soil modulus",
    "dimensionless": "a dimensionless number",
}

# A customary unit of each kind, for the examples in messages.
_EXAMPLE_UNITS: dict[str, str] = {
    "length": "ft",
    "area": "ft^2",
    "mass": "kg",
    "force": "lbf",
    "time": "s",
    "speed": "mph",
    "acceleration": "ft/s^2",
    "angle": "deg",
    "angular_velocity": "deg/s",
    "yaw_inertia": "lbf*ft*s^2",
    "cornering_stiffness": "lbf/deg",
    "stiffness_per_width": "lbf/in^2",
    "force_per_width": "lbf/in",
    "density": "kg/m^3",
    "energy": "ft*lbf",
    "damping": "lbf*s/ft",
    "soil_modulus": "lbf/in^4",
    "dimensionless": "",
}

# What a kind whose SI unit has an angle in it is (pint counts the radian as dimensionless).
_ANGLE_RULES: dict[str, str] = {
    "angle": "an angle needs an angle unit",
    "angular_velocity": "an angular velocity is an angle per time",
    "cornering_stiffness": "a cornering stiffness is a force per angle",
}

# One optional sign and one plain decimal number (ASCII digits), at the start of a quantity string.
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")

# The tokens of a unit expression: unit names (ASCII letters, digits and underscores, and the few
# symbols pint names units by), an exponent, a product or quotient, parentheses.
_UNIT_TOKEN = re.compile(
    r"[ \t]*(?:(?P<name>[A-Za-z_µμΩÅ°][A-Za-z0-9_µμΩÅ°]*|%)"
    r"|(?P<power>(?:\^|\*\*)[ \t]*[+-]?(?P<digits>[0-9]+))"
    r"|(?P<operator>[*/])|(?P<open>\()|(?P<close>\)))[ \t]*"
)


class UnitError(ValueError):
    """A quantity whose unit or value does not fit what the field expects."""


def _check_kind(kind: str) -> None:
    if kind not in SI_UNITS:
        raise KeyError(f"unknown quantity kind {kind!r}; known: {sorted(SI_UNITS)}")


@cache
def _si_unit(kind: str) -> pint.Unit:
    _check_kind(kind)
    return registry().Unit(SI_UNITS[kind])


def to_si(value: object, kind: str, *, largest: float = LARGEST_MAGNITUDE) -> float:
    """Convert a quantity to a float in the SI unit of ``kind``.

    Parameters
    ----------
    value
        A number (already SI) or a string with a unit, such as ``"3186 lbf"``: an optional sign, one
        plain decimal number (``12``, ``-1.5``, ``1.5e3``; no arithmetic), a space, then a unit
        expression of unit names, ``*``, ``/``, parentheses and integer exponents of at most
        :data:`MAX_EXPONENT_DIGITS` digits (``"lbf*ft*s^2"``, ``"lb/in^2"``, ``"deg/s"``). A string
        without a unit is read only for ``kind`` "dimensionless".
    kind
        One of :data:`SI_UNITS`, the dimension the field expects.
    largest
        [SI unit of ``kind``] the largest magnitude accepted; the default refuses only values
        beyond any physical one, and a caller may pass its field's own bound.

    Returns
    -------
    float
        The magnitude in the SI unit, finite, with |magnitude| <= ``largest``.

    Raises
    ------
    UnitError
        When the string is longer than :data:`MAX_TEXT_LENGTH`, does not follow the form above or
        does not parse, its dimension is not ``kind``'s (an angle counted as a dimension of its own,
        so that ``"13000 lbf"`` is not a cornering stiffness), or the value is not finite or exceeds
        ``largest``.
    """
    _check_kind(kind)
    if isinstance(value, bool):
        raise UnitError(f"expected {_NAMES[kind]} (a number or a quantity string), got a boolean")
    if isinstance(value, int | float):
        try:
            magnitude = float(value)
        except OverflowError as err:
            size = round(value.bit_length() * math.log10(2.0))
            raise UnitError(
                f"an integer of about 10^{size} is beyond any physical value of {_NAMES[kind]}"
            ) from err
    elif isinstance(value, str):
        magnitude = _parse_string(value, kind)
    else:
        raise UnitError(
            f"expected {_NAMES[kind]}: a number (SI) or a string with a unit, got {type(value).__name__}"
        )
    if not math.isfinite(magnitude):
        raise UnitError(f"{value!r} is not a finite number")
    if abs(magnitude) > largest:
        raise UnitError(
            f"{value!r} is beyond any physical value of {_NAMES[kind]} "
            f"({magnitude:.6g} {_si_unit(kind):~P}, more than {largest:g} in magnitude)"
        )
    return magnitude


def _parse_string(text: str, kind: str) -> float:
    """The SI magnitude of a quantity string (see :func:`to_si` for the form it must take)."""
    if len(text) > MAX_TEXT_LENGTH:
        raise UnitError(f"{text[:20]!r}... is longer than {MAX_TEXT_LENGTH} characters; no quantity is")
    stripped = text.strip()
    number = _NUMBER.match(stripped)
    if number is None:
        if stripped[:1].isalpha():
            raise UnitError(f"{text!r} has no number; write one before the unit, such as {'1 ' + stripped!r}")
        raise UnitError(_form_message(text, kind))
    rest = stripped[number.end() :]
    if not rest:
        if kind == "dimensionless":
            return float(number.group())
        raise UnitError(
            f"{text!r} has no unit; write it with one, such as {_example(number.group(), kind)!r}, "
            f"or give a bare number for SI ({_si_unit(kind):~P})"
        )
    if rest[0] not in " \t":
        raise UnitError(_form_message(text, kind))
    expression = rest.strip()
    factor = _multiplier(expression, kind)
    if factor is not None:
        return float(number.group()) * factor
    return _converted(text, number.group(), expression, kind)


@cache
def _multiplier(expression: str, kind: str) -> float | None:
    """The SI magnitude of one ``expression`` of ``kind`` where the unit converts by a factor alone
    (pint turns 0, 1 and 2 of it into 0, f and 2 f), else None; None too where the expression is
    refused, so that reading the whole string says why.

    Kept in the process (a case file repeats a few units many times, and pint takes about half a
    millisecond to read and convert each) and, where pint's cache folder is on (:func:`registry`), in
    :func:`_factor_file` for later processes: one that finds all its units there never imports pint
    (about 0.4 s)."""
    key = f"{kind} {expression}"
    known = _known_factors()
    if key in known:
        return known[key]
    try:
        zero, one, two = (_converted(f"{n} {expression}", n, expression, kind) for n in "012")
    except UnitError:
        return None
    if not (zero == 0.0 and two == 2.0 * one):
        return None
    with _FACTORS_LOCK:
        known[key] = one
        _write_factors(known)
    return one


_FACTORS_LOCK = threading.Lock()


@cache
def _factor_file() -> Path | None:
    """The unit factors' file in pint's cache folder, named for this module's source and pint's
    version (factors of other code are never read), or None where that folder is off."""
    folder = os.environ.get("JAX_COMPILATION_CACHE_DIR")
    if not folder:
        return None
    from importlib.metadata import version

    digest = hashlib.sha256(Path(__file__).read_bytes() + version("pint").encode()).hexdigest()[:16]
    return Path(folder).parent / "pint" / f"unit_factors-{digest}.json"


@cache
def _known_factors() -> dict[str, float]:
    """The factors of earlier processes (:func:`_factor_file`), as ``{"kind expression": factor}``."""
    path = _factor_file()
    try:
        factors = json.loads(path.read_text(encoding="utf-8")) if path is not None else {}
    except (OSError, ValueError):
        return {}
    return {k: float(v) for k, v in factors.items()} if isinstance(factors, dict) else {}


def _write_factors(factors: dict[str, float]) -> None:
    """Write the factors to :func:`_factor_file` atomically; a folder that cannot be written costs
    only the time saved."""
    path = _factor_file()
    if path is None:
        return
    with contextlib.suppress(OSError):
        write_atomically(path, json.dumps(factors).encode())


def _converted(text: str, number: str, expression: str, kind: str) -> float:
    """The SI magnitude of ``number`` (a plain decimal) in the unit ``expression`` of ``kind``, the
    two parts of the quantity string ``text`` (for messages)."""
    unit = _si_unit(kind)
    units = _parse_units(text, expression)
    from pint.errors import DimensionalityError, PintError

    try:
        quantity = _pound_as_intended(registry().Quantity(float(number), units), unit)
        converted = quantity.to(unit)
        given, needed = _angle_power(quantity), _angle_power(registry().Quantity(1.0, unit))
    except DimensionalityError as err:
        expected = f"{unit:~P}" if str(unit) else "a dimensionless number"
        raise UnitError(f"{text!r} has dimension {err.dim1}, expected {kind} ({expected})") from err
    except (PintError, ArithmeticError, TypeError, ValueError) as err:
        raise UnitError(f"{text!r} cannot be converted to {unit:~P} ({err})") from err
    if given != needed:
        raise UnitError(_angle_message(text, kind, quantity, given, _example(number, kind)))
    return float(converted.magnitude)


def _example(number: str, kind: str) -> str:
    """``number`` with a customary unit of ``kind``, for messages."""
    return f"{number} {_EXAMPLE_UNITS[kind]}".strip()


def _form_message(text: str, kind: str) -> str:
    """The rule a quantity string breaks when it is not one number, a space and a unit."""
    example = _example("12.5", kind)
    return (
        f"{text!r} is not a quantity: write one plain number (such as -1.5 or 1.5e3, no arithmetic), "
        f"then a space and a unit, such as {example!r}"
    )


def _parse_units(text: str, expression: str) -> pint.Unit:
    """Check a unit expression token by token, then let pint read it.

    Only unit names, ``*``, ``/``, balanced parentheses and one exponent of at most
    :data:`MAX_EXPONENT_DIGITS` digits after a name or a closing parenthesis pass, so that pint is
    never asked for a large power, a number or any other arithmetic.
    """
    depth, position, after = 0, 0, "operator"
    while position < len(expression):
        token = _UNIT_TOKEN.match(expression, position)
        if token is None or token.end() == position:
            raise UnitError(
                f"{text!r}: {expression[position:].strip()!r} is not part of a unit expression "
                "(unit names, *, /, parentheses and small integer exponents such as ^2)"
            )
        position, kind = token.end(), token.lastgroup
        if kind == "power":
            if after not in ("name", "close"):
                raise UnitError(f"{text!r}: an exponent must follow a unit name or a closing parenthesis")
            if len(token.group("digits")) > MAX_EXPONENT_DIGITS:
                raise UnitError(
                    f"{text!r}: the exponent {token.group('digits')} has more than "
                    f"{MAX_EXPONENT_DIGITS} digits; no unit is raised to such a power"
                )
        elif kind == "operator" and after in ("operator", "open"):
            raise UnitError(f"{text!r}: {token.group().strip()!r} must stand between two units")
        elif kind == "close" and after in ("operator", "open"):
            raise UnitError(f"{text!r}: a parenthesis closes on no unit")
        depth += {"open": 1, "close": -1}.get(kind, 0)
        if depth < 0:
            raise UnitError(f"{text!r}: a parenthesis closes that was never opened")
        after = kind
    if depth != 0 or after in ("operator", "open"):
        raise UnitError(f"{text!r}: the unit expression {expression!r} is incomplete")
    from pint.errors import PintError

    try:
        return registry().parse_units(expression)
    except (
        PintError,
        AssertionError,
        TokenError,
        ArithmeticError,
        RecursionError,
        LookupError,
        AttributeError,
        TypeError,
        ValueError,
        SyntaxError,
    ) as err:
        raise UnitError(f"{text!r}: {expression!r} is not a unit pint knows ({err})") from err


def _angle_power(quantity: pint.Quantity) -> float:
    """The power of the angle in a quantity's unit, counting degrees, turns and radians alike."""
    return dict(quantity.to_root_units().unit_items()).get("radian", 0)


def _angle_message(text: str, kind: str, quantity: pint.Quantity, given: float, example: str) -> str:
    """Why ``quantity`` (angle power ``given``) is not a ``kind``, with an ``example`` of one."""
    if given:
        lead = f"{text!r} has an angle to the power {given:g} in its unit"
    else:
        names = {
            registry().Quantity(1.0, SI_UNITS[other]).dimensionality: name
            for other, name in _NAMES.items()
            if other not in _ANGLE_RULES
        }
        name = names.get(quantity.dimensionality)
        lead = f"{text!r} is {name}" if name else f"{text!r} has no angle in its unit"
    rule = _ANGLE_RULES.get(kind, f"{_NAMES[kind]} has no angle in its unit")
    return f"{lead}; {rule}, such as {example!r}"


def _pound_as_intended(quantity: pint.Quantity, unit: pint.Unit) -> pint.Quantity:
    """Read "lb" as pound-force where a force is meant, and "lbf" as a weight where a mass is.

    Reconstructionists write "3186 lb" for a weight and "2000 ft*lb*s^2" for a yaw inertia; pint's
    "lb" is a mass. A quantity one acceleration short of (or beyond) the expected dimension is
    multiplied (or divided) by standard gravity.
    """
    expected = registry().Quantity(1.0, unit).dimensionality
    gravity = registry().Quantity(STANDARD_GRAVITY, "m/s^2")
    if quantity.dimensionality == expected / gravity.dimensionality:
        return quantity * gravity
    if quantity.dimensionality == expected * gravity.dimensionality:
        return quantity / gravity
    return quantity


def from_si(value: float, unit: str, kind: str) -> float:
    """Express an SI magnitude of ``kind`` in ``unit`` (for output at the edges)."""
    return float(registry().Quantity(value, _si_unit(kind)).to(unit).magnitude)
