"""The unit systems of tables and figures: US customary or SI, chosen by the user.

Inside invrecon every quantity is SI; a :class:`UnitSystem` turns an SI magnitude into the number and
label a reader of that system expects, from the named constants of :mod:`invrecon.units`. JSON output
stays SI with the unit in its keys.

US customary: ft, in, mph, lb (weight and force), lb*s, ft*lb, lb*ft*s^2, deg. SI: m, cm, km/h, kg,
N, N*s, kJ, kg*m^2, deg (the kilometre per hour and the degree are the units accepted for use with
the SI that reconstruction reports in SI countries use). An occupant impact velocity is shown in ft/s
or m/s (NCHRP 230 states its limits in ft/s), an acceleration in g in both systems.
"""

from __future__ import annotations

import dataclasses
import math

from invrecon.units import (
    CENTIMETRE,
    DEGREE,
    FOOT,
    FOOT_POUND,
    INCH,
    KILOMETRE_PER_HOUR,
    MILLIMETRE,
    MPH,
    POUND_FORCE,
    STANDARD_GRAVITY,
)

POUND = POUND_FORCE / STANDARD_GRAVITY
"""One pound of mass [kg] (0.45359237 kg): the mass that weighs one pound-force."""


@dataclasses.dataclass(frozen=True)
class Unit:
    """A display unit: its label, its size in SI and the decimals it is shown with."""

    label: str
    size: float
    decimals: int


@dataclasses.dataclass(frozen=True)
class UnitSystem:
    """The display unit of each quantity kind (the kinds of :data:`invrecon.units.SI_UNITS`, and
    ``depth`` for crush depths, ``impulse`` for momentum and impulse, ``occupant_velocity`` for the
    NCHRP 230 occupant impact velocity, ``deflection`` for small displacements (a post at the ground
    line, the occupant's flail), ``moment`` for bending moments, ``pressure``, and
    ``angular_frequency`` for a natural frequency)."""

    name: str
    title: str
    units: dict[str, Unit]

    def unit(self, kind: str) -> Unit:
        """The display unit of ``kind``; KeyError naming the kinds for an unknown one."""
        try:
            return self.units[kind]
        except KeyError:
            raise KeyError(f"no display unit for {kind!r}; known kinds: {', '.join(self.units)}") from None

    def label(self, kind: str) -> str:
        """The unit's label (empty for a dimensionless number)."""
        return self.unit(kind).label

    def value(self, kind: str, si_value: float) -> float:
        """An SI magnitude of ``kind`` in the display unit."""
        return float(si_value) / self.unit(kind).size

    def number(
        self, kind: str, si_value: float | None, decimals: int | None = None, *, trim: bool = False
    ) -> str:
        """The display number without its unit; ``-`` for None or a non-finite value. ``trim`` drops
        decimals that are all zero (a published limit: ``40 ft/s``, and ``12.19 m/s`` as it is)."""
        if si_value is None or not math.isfinite(float(si_value)):
            return "-"
        places = self.unit(kind).decimals if decimals is None else decimals
        text = f"{self.value(kind, si_value):,.{places}f}"
        if trim and "." in text and not text.split(".")[1].strip("0"):
            text = text.split(".")[0]
        return text[1:] if text.startswith("-") and not text.strip("-0.,") else text

    def text(
        self, kind: str, si_value: float | None, decimals: int | None = None, *, trim: bool = False
    ) -> str:
        """The display number with its unit (``"50.0 mph"``)."""
        number = self.number(kind, si_value, decimals, trim=trim)
        label = self.label(kind)
        return number if number == "-" or not label else f"{number} {label}"


_COMMON = {
    "dimensionless": Unit("", 1.0, 3),
    "time": Unit("s", 1.0, 2),
    "angle": Unit("deg", DEGREE, 1),
    "angular_velocity": Unit("deg/s", DEGREE, 1),
    "angular_frequency": Unit("rad/s", 1.0, 2),
    "acceleration": Unit("g", STANDARD_GRAVITY, 2),
}

US = UnitSystem(
    "us",
    "US customary",
    {
        **_COMMON,
        "length": Unit("ft", FOOT, 2),
        "depth": Unit("in", INCH, 2),
        "speed": Unit("mph", MPH, 1),
        "occupant_velocity": Unit("ft/s", FOOT, 1),
        "deflection": Unit("in", INCH, 3),
        "mass": Unit("lb", POUND, 0),
        "force": Unit("lb", POUND_FORCE, 0),
        "impulse": Unit("lb·s", POUND_FORCE, 0),
        "energy": Unit("ft·lb", FOOT_POUND, 0),
        "moment": Unit("ft·lb", FOOT_POUND, 0),
        "pressure": Unit("psi", POUND_FORCE / INCH**2, 1),
        "yaw_inertia": Unit("lb·ft·s²", POUND_FORCE * FOOT, 0),
        "cornering_stiffness": Unit("lb/rad", POUND_FORCE, 0),
        "force_per_width": Unit("lb/in", POUND_FORCE / INCH, 1),
        "stiffness_per_width": Unit("lb/in²", POUND_FORCE / INCH**2, 1),
        "density": Unit("lb/ft³", POUND / FOOT**3, 4),
    },
)
"""US customary units: ft, in, mph, ft/s (occupant impact velocity), lb, ft·lb, psi, deg, g."""

SI = UnitSystem(
    "si",
    "SI",
    {
        **_COMMON,
        "length": Unit("m", 1.0, 2),
        "depth": Unit("cm", CENTIMETRE, 1),
        "speed": Unit("km/h", KILOMETRE_PER_HOUR, 1),
        "occupant_velocity": Unit("m/s", 1.0, 2),
        "deflection": Unit("mm", MILLIMETRE, 2),
        "mass": Unit("kg", 1.0, 0),
        "force": Unit("N", 1.0, 0),
        "impulse": Unit("N·s", 1.0, 0),
        "energy": Unit("kJ", 1000.0, 2),
        "moment": Unit("N·m", 1.0, 0),
        "pressure": Unit("kPa", 1000.0, 1),
        "yaw_inertia": Unit("kg·m²", 1.0, 0),
        "cornering_stiffness": Unit("N/rad", 1.0, 0),
        "force_per_width": Unit("N/m", 1.0, 0),
        "stiffness_per_width": Unit("N/m²", 1.0, 0),
        "density": Unit("kg/m³", 1.0, 3),
    },
)
"""SI units (with km/h for speeds and degrees for angles): m, cm, mm, km/h, m/s (occupant impact
velocity), kg, N, kJ, N·m, kPa, deg, g."""

UNIT_SYSTEMS = {"us": US, "si": SI}
"""The unit systems by the name ``--units`` takes."""


def unit_system(name: str) -> UnitSystem:
    """The unit system called ``name`` (``us`` or ``si``).

    Raises
    ------
    ValueError
        For another name; the message lists those there are.
    """
    try:
        return UNIT_SYSTEMS[name]
    except KeyError:
        raise ValueError(f"--units = {name!r}: use one of {', '.join(UNIT_SYSTEMS)}") from None
