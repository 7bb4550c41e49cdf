"""Units at the edges: pint parses quantities in case files and on the command line; SI inside.

A quantity is either a string with a unit (``"3186 lbf"``, ``"42.1 mph"``, ``"-436.43 deg/s"``) or a
bare number, which is taken as SI. :func:`to_si` returns the magnitude in the SI unit of the expected
dimension (m, kg, s, N, rad and their products), or raises :class:`UnitError` naming the rule.
"""

from __future__ import annotations

import math

import pint

ureg = pint.UnitRegistry()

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
    "dimensionless": "",
}


class UnitError(ValueError):
    """A quantity whose unit or value does not fit what the field expects."""


def _si_unit(kind: str) -> pint.Unit:
    try:
        return ureg.Unit(SI_UNITS[kind])
    except KeyError as err:
        raise KeyError(f"unknown quantity kind {kind!r}; known: {sorted(SI_UNITS)}") from err


def to_si(value: object, kind: str) -> float:
    """Convert a quantity to a float in the SI unit of ``kind``.

    Parameters
    ----------
    value
        A number (already SI) or a string with a unit, such as ``"3186 lbf"``.
    kind
        One of :data:`SI_UNITS`, the dimension the field expects.

    Returns
    -------
    float
        The magnitude in the SI unit, finite.

    Raises
    ------
    UnitError
        When the string does not parse, its dimension is not ``kind``'s, or the value is not finite.
    """
    unit = _si_unit(kind)
    if isinstance(value, bool):
        raise UnitError(f"expected a number or a quantity string in {unit:~P}, got a boolean")
    if isinstance(value, int | float):
        magnitude = float(value)
    elif isinstance(value, str):
        magnitude = _parse_string(value, kind, unit)
    else:
        raise UnitError(
            f"expected a number (SI, {unit:~P}) or a string with a unit, got {type(value).__name__}"
        )
    if not math.isfinite(magnitude):
        raise UnitError(f"{value!r} is not a finite number")
    return magnitude


def _parse_string(text: str, kind: str, unit: pint.Unit) -> float:
    try:
        quantity = ureg.Quantity(text.strip())
    except (pint.errors.PintError, ValueError, TypeError, AttributeError, SyntaxError) as err:
        raise UnitError(f"{text!r} is not a quantity pint can read ({err})") from err
    if not isinstance(quantity, pint.Quantity):
        quantity = ureg.Quantity(float(quantity), "")
    quantity = _pound_as_intended(quantity, unit)
    try:
        return float(quantity.to(unit).magnitude)
    except pint.errors.DimensionalityError as err:
        expected = f"{unit:~P}" if str(unit) else "a dimensionless number"
        raise UnitError(
            f"{text!r} has dimension {quantity.dimensionality}, expected {kind} ({expected})"
        ) from err


def _pound_as_intended(quantity: pint.Quantity, unit: pint.Unit) -> pint.Quantity:
    """Read "lb" as pound-force where a force is meant, and "lbf" as a weight where a mass is.

    Reconstructionists write "3186 lb" for a weight and "2000 ft*lb*s^2" for a yaw inertia; pint's
    "lb" is a mass. A quantity one acceleration short of (or beyond) the expected dimension is
    multiplied (or divided) by standard gravity.
    """
    expected = ureg.Quantity(1.0, unit).dimensionality
    gravity = ureg.Quantity(STANDARD_GRAVITY, "m/s^2")
    if quantity.dimensionality == expected / gravity.dimensionality:
        return quantity * gravity
    if quantity.dimensionality == expected * gravity.dimensionality:
        return quantity / gravity
    return quantity


def from_si(value: float, unit: str, kind: str) -> float:
    """Express an SI magnitude of ``kind`` in ``unit`` (for output at the edges)."""
    return float(ureg.Quantity(value, _si_unit(kind)).to(unit).magnitude)
