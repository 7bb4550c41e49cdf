"""Physical rules checked at the edges, in plain Python (no JAX), before any model runs.

The case schema (:mod:`invrecon.case`), the barrier-test reader, the command line and the
workflows call these checks on concrete values; the models import their limits from here, so each
rule and each limit exists once: the range of every case-file quantity, the step count of a
spin-out, the encoding of the files read. A check raises ``ValueError`` with a message that names
the value and the rule; the caller adds the field.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from invrecon.units import DEGREE, MPH

PROFILE_POINT_COUNTS = (2, 4, 6)
"""CRASH3 crush profiles have 2, 4 or 6 equally spaced depths."""

CRASH3_ECF_LIMIT = 45.0 * DEGREE
"""CRASH3 limits the angle of its energy correction factor to +-45 deg [rad] (seed 001, eq. 34)."""

REVISED_ECF_LIMIT = 60.0 * DEGREE
"""The revised energy correction factor is limited to +-60 deg [rad] (seed 001, 'Updates')."""

REVISED_ECF_FRICTION = 0.55
"""Default tangential friction mu_v [-] of the revised factor. Seed 001 limits the revised factor to
60 deg "so that the maximum value of ECF is limited to approximately 1.95";
1 + mu tan(60 deg) = 1.95 gives mu = 0.548."""

ECF_FORMS = ("crash3", "revised")
"""The two energy correction factors: CRASH3's (1 + tan^2 a) and the revised (1 + mu tan a)."""

SIDES = ("front", "rear", "left", "right")
"""The damaged face of a vehicle."""

PROFILE_ENDS = {
    "front": ("left", "right"),
    "rear": ("left", "right"),
    "left": ("front", "rear"),
    "right": ("front", "rear"),
}
"""The ends of each face at which C1 may lie, the default first: the left end of the front and rear,
the front end of a side."""

FACE_NAMES = {"front": "front", "rear": "rear", "left": "left side", "right": "right side"}
"""Each face as messages name it."""

NOT_MEASURED = "not measured"
"""The marker of a depth that was not measured in a six-value crush profile (C3..C6 of a 2-point
profile, C5..C6 of a 4-point one)."""

MAX_PDOF_FROM_NORMAL = 90.0 * DEGREE
"""Largest angle [rad] between the principal force and the outward normal of the damaged face: beyond
it the force would pull the face outward."""

FACE_NORMAL_DIRECTION = {
    "front": 0.0,
    "right": 90.0 * DEGREE,
    "rear": 180.0 * DEGREE,
    "left": -90.0 * DEGREE,
}
"""Direction of each face's outward normal, clockwise from forward [rad]."""

OUTLINE_TOLERANCE = 1.0
"""How far [m] an impact centre may lie outside a vehicle's undeformed outline (crush moves it in,
but not further than the vehicle's own extent)."""

# The range of every quantity of a case file (and of a barrier test, where the two share a rule):
# wide enough for any road vehicle and scene, narrow enough that no model overflows, divides by
# almost nothing or integrates without end. docs/case-files.md lists them field by field.

MIN_VEHICLE_MASS = 10.0
"""Lightest vehicle [kg]: below any motor vehicle."""
MAX_VEHICLE_MASS = 100_000.0
"""Heaviest vehicle [kg]: above a loaded heavy-haul combination (about 60 t)."""
MIN_YAW_INERTIA = 1.0
"""Smallest yaw moment of inertia [kg m^2]: 10 kg at a radius of gyration of 0.32 m."""
MAX_YAW_INERTIA = 1e7
"""Largest yaw moment of inertia [kg m^2]: 100 t with a 10 m radius of gyration."""
MIN_VEHICLE_DIMENSION = 0.1
"""Shortest length, width, track and CG-to-axle or CG-to-front distance [m] of a vehicle."""
MAX_VEHICLE_LENGTH = 30.0
"""Longest vehicle [m], and the largest distance measured on one (damage width, arms, offsets)."""
MAX_VEHICLE_WIDTH = 4.0
"""Widest vehicle and track [m]: above a wide load's 3.5 m."""
MAX_POLE_DIAMETER = 4.0
"""Largest diameter [m] of a pole ([[objects]]): a bridge pier; a wider object is a barrier face."""
MAX_CG_HEIGHT = 4.0
"""Highest CG [m] above the ground: the full height of a road vehicle."""
MAX_POSITION = 100_000.0
"""Largest |x| or |y| [m] of a position in the ground frame: 100 km from its origin (put the
origin near the scene)."""
MAX_POSITION_SD = 1000.0
"""Largest standard deviation of a rest position [m]."""
MAX_SPEED = 150.0
"""Largest |speed| [m/s] of a vehicle (540 km/h, above any road vehicle's top speed)."""
MAX_YAW_RATE = 6.0 * math.pi
"""Largest |yaw rate| [rad/s]: three turns a second (1080 deg/s)."""
MAX_HEADING = 40.0 * math.pi
"""Largest |heading| [rad]: 20 turns (headings are continuous, so whole turns count)."""
MAX_DIRECTION = 2.0 * math.pi
"""Largest |direction| [rad] of a PDOF or crush plane: one turn either way."""
MAX_STEER = 0.5 * math.pi
"""Largest |steer angle| [rad] of a wheel: 90 deg."""
MAX_ANGLE_SD = 2.0 * math.pi
"""Largest standard deviation of a rest heading [rad]: one turn."""
MAX_CRUSH_DEPTH = 3.0
"""Deepest residual crush [m] of a profile: more than any vehicle's crush zone."""
MAX_TIRE_STIFFNESS = 2e6
"""Largest cornering [N/rad] or longitudinal [N] stiffness of one tire (a truck tire's is about
3e5)."""
MAX_FRICTION = 2.0
"""Largest tire-road friction [-] of a scene, and the largest tire friction multiplier."""
MAX_ZONE_MULTIPLIER = 3.0
"""Largest friction multiplier [-] of a friction zone."""
AIR_DENSITY_RANGE = (0.5, 2.0)
"""Air density [kg/m^3]: from 5.5 km of altitude to -60 deg C at sea level."""
MAX_DRAG_COEFFICIENT = 3.0
"""Largest aerodynamic drag coefficient [-] (a flat plate's is about 1.2)."""
MAX_AERODYNAMIC_AREA = 150.0
"""Largest frontal or side area [m^2]: 30 m long, 5 m high."""
MAX_CRUSH_A = 2e6
"""Largest CRASH3 A [N/m] (11,400 lbf/in; heavy trucks are below 2,000 lbf/in)."""
CRUSH_B_RANGE = (1e3, 1e8)
"""CRASH3 B [N/m^2] (0.15 to 14,500 lbf/in^2); G = A^2 / 2B needs B well above 0."""
MAX_CRUSH_G = 1e7
"""Largest CRASH3 G [N]."""
MAX_IMPULSE_RATIO = 10.0
"""Largest |impulse ratio| mu [-], and |mu / mu0|."""
STEP_RANGE = (1e-4, 0.05)
"""Integration step of the spin-out [s]: 0.1 ms to 50 ms."""
MAX_SIMULATION_TIME = 120.0
"""Longest spin-out [s]."""
MAX_SIMULATION_STEPS = 200_000
"""Most integration steps (max_time / dt) of one spin-out: a few seconds of computing."""
MAX_STOP_SPEED = 2.0
"""Largest stop speed [m/s]: a vehicle faster than 2 m/s (4.5 mph) is not at rest."""
MAX_STOP_YAW_RATE = 30.0 * DEGREE
"""Largest stop yaw rate [rad/s]: 30 deg/s."""
MAX_FORCED_INTERCEPT = 20.0 * MPH
"""Largest forced intercept b0 [m/s] of a crush fit: 20 mph (seed 001: "near 5 MPH")."""


def decode_utf8(raw: bytes) -> str:
    """The text of a file's bytes, which must be UTF-8 (TOML's only encoding, and the CSV exports').

    Raises
    ------
    ValueError
        When the bytes are not UTF-8; the message says where and what the file looks like instead.
    """
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw.count(b"\n", 0, err.start) + 1
        looks = ""
        if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
            looks = " (it starts like UTF-16)"
        raise ValueError(
            f"is not UTF-8 text{looks}: byte {raw[err.start]:#04x} on line {line} is not UTF-8; "
            "save the file as UTF-8"
        ) from None


def _shown(value: float, unit: str, scale: float) -> str:
    return f"{value / scale:.6g} {unit}".strip()


def validate_range(
    value: float, low: float, high: float, *, unit: str = "", scale: float = 1.0, above: bool = False
) -> None:
    """Refuse a value outside [low, high], or (low, high] with ``above``.

    ``value``, ``low`` and ``high`` are in one unit (SI); the message shows them divided by
    ``scale`` and followed by ``unit`` (degrees for an angle in radians: ``scale = DEGREE``).

    Raises
    ------
    ValueError
        When the value is not finite or out of the range; the message follows the value.
    """
    if not math.isfinite(value):
        raise ValueError(f"{value} is not a finite number")
    if (value > low if above else value >= low) and value <= high:
        return
    lower = "greater than" if above else "greater than or equal to"
    raise ValueError(
        f"{_shown(value, unit, scale)} is out of range; it must be {lower} {_shown(low, unit, scale)} "
        f"and at most {_shown(high, unit, scale)}"
    )


def validate_step_count(dt: float, max_time: float) -> None:
    """Refuse a spin-out of more than :data:`MAX_SIMULATION_STEPS` integration steps.

    Raises
    ------
    ValueError
        When ``max_time / dt`` (both [s]) exceeds :data:`MAX_SIMULATION_STEPS`; the message names
        both.
    """
    steps = math.ceil(max_time / dt - 1e-9)
    if steps > MAX_SIMULATION_STEPS:
        raise ValueError(
            f"max_time / dt = {max_time:g} s / {dt:g} s = {steps} steps; at most "
            f"{MAX_SIMULATION_STEPS} are integrated: make dt at least "
            f"{max_time / MAX_SIMULATION_STEPS:.3g} s or max_time shorter"
        )


def validate_crush_depths(depths: Sequence[float]) -> None:
    """Refuse a crush profile that CRASH3 cannot integrate.

    Raises
    ------
    ValueError
        For a count other than 2, 4 or 6, or a depth [m] that is negative, deeper than
        :data:`MAX_CRUSH_DEPTH` or not finite.
    """
    values = list(depths)
    if len(values) not in PROFILE_POINT_COUNTS:
        raise ValueError(f"{len(values)} values given; CRASH3 profiles have 2, 4 or 6 equally spaced depths")
    for i, value in enumerate(values):
        if not math.isfinite(value):
            raise ValueError(f"depths[{i}] = {value} is not a finite number")
        if value < 0:
            raise ValueError(
                f"depths[{i}] = {value:.4g} m is negative; residual crush is measured inward from "
                "the undeformed face and cannot be below 0"
            )
        if value > MAX_CRUSH_DEPTH:
            raise ValueError(
                f"depths[{i}] = {value:.4g} m is out of range; residual crush is at most "
                f"{MAX_CRUSH_DEPTH:g} m, deeper than any vehicle's crush zone"
            )


def measured_depths(values: Sequence[object]) -> list[object]:
    """The depths of a profile less its trailing :data:`NOT_MEASURED` markers (a 2- or 4-point
    profile written as six values), for :func:`validate_crush_depths` to check.

    Raises
    ------
    ValueError
        When a marker is followed by a measured depth, or when the depths left are not 2, 4 or 6.
    """
    values = list(values)
    marked = [i for i, value in enumerate(values) if value == NOT_MEASURED]
    if not marked:
        return values
    first = marked[0]
    if marked != list(range(first, len(values))):
        after = next(i for i in range(first, len(values)) if i not in marked)
        raise ValueError(
            f"depths[{first}] is {NOT_MEASURED!r} but depths[{after}] is measured; only the last depths "
            f"may be {NOT_MEASURED!r} (C3..C6 of a 2-point profile, C5..C6 of a 4-point one)"
        )
    if first not in PROFILE_POINT_COUNTS:
        raise ValueError(
            f"{first} {'depth' if first == 1 else 'depths'} measured and {len(values) - first} "
            f"{NOT_MEASURED!r}; CRASH3 profiles have 2, 4 or 6 equally spaced depths"
        )
    return values[:first]


def validate_damage_width(width: float) -> None:
    """Refuse a damage width L [m] that is not positive and finite, or longer than a vehicle."""
    if not (math.isfinite(width) and width > 0):
        raise ValueError("the damage width L must be positive and finite")
    if width > MAX_VEHICLE_LENGTH:
        raise ValueError(
            f"the damage width L = {width:.4g} m is out of range; it is at most "
            f"{MAX_VEHICLE_LENGTH:g} m, the length of the longest vehicle"
        )


def correction_angle(pdof: float, side: str) -> float:
    """Angle between the principal force and the normal of the damaged face [rad], in [-pi, pi]."""
    return math.remainder(pdof - FACE_NORMAL_DIRECTION[side], 2.0 * math.pi)


def correction_angle_limit(form: str = "crash3") -> float:
    """The largest |angle| [rad] the energy correction factor ``form`` takes: 45 deg for
    ``"crash3"`` (seed 001, eq. 34), 60 deg for ``"revised"``; a larger angle is capped there.

    Raises
    ------
    ValueError
        When the form is not one of :data:`ECF_FORMS`.
    """
    if form not in ECF_FORMS:
        raise ValueError(f"energy correction {form!r} is not one of {', '.join(ECF_FORMS)}")
    return CRASH3_ECF_LIMIT if form == "crash3" else REVISED_ECF_LIMIT


def validate_pdof_on_face(angle: float, side: str) -> None:
    """Refuse a principal force that comes from more than 90 deg off the damaged face's normal.

    ``angle`` [rad] is :func:`correction_angle`. Any angle up to 90 deg is accepted: the energy
    correction caps its own angle (:func:`correction_angle_limit`), while the full PDOF sets the
    moment arm and the direction of the delta-V. Beyond 90 deg the force would pull the face outward.

    Raises
    ------
    ValueError
        When the angle is not finite or ``|angle|`` exceeds 90 deg.
    """
    if not math.isfinite(angle):
        raise ValueError(f"{angle} is not a finite angle")
    if abs(angle) > MAX_PDOF_FROM_NORMAL + 1e-12:
        raise ValueError(
            f"the principal force comes from {math.degrees(angle):.1f} deg off the outward normal of "
            f"the damaged {FACE_NAMES[side]}; a force from more than "
            f"{math.degrees(MAX_PDOF_FROM_NORMAL):.0f} deg off it would pull the {FACE_NAMES[side]} "
            "outward, not crush it: check the side and the PDOF's sign (clockwise from ahead, the "
            "direction the force comes from)"
        )


def validate_restitution(restitution: float) -> None:
    """Refuse a coefficient of restitution outside [0, 1]; the message follows the value."""
    if not 0.0 <= restitution <= 1.0:
        raise ValueError(
            "is outside [0, 1]: above 1 the collision would create kinetic energy, below 0 the "
            "vehicles would pass through each other"
        )


def validate_forced_intercept(b0: float) -> None:
    """Refuse a forced intercept b0 [m/s] outside [0, 20 mph]; the message follows the value."""
    validate_range(b0, 0.0, MAX_FORCED_INTERCEPT, unit="mph", scale=MPH)


def outline_excess(point: Sequence[float], length: float, width: float, cg_to_front: float) -> float:
    """How far [m] a point (vehicle frame, relative to the CG) lies outside the vehicle's rectangle.

    The outline runs from ``cg_to_front`` ahead of the CG to ``length - cg_to_front`` behind it and
    ``width / 2`` to each side; 0 for a point on or inside it.
    """
    x, y = float(point[0]), float(point[1])
    dx = max(x - cg_to_front, -(length - cg_to_front) - x, 0.0)
    dy = max(abs(y) - width / 2.0, 0.0)
    return math.hypot(dx, dy)


def validate_impact_centre(point: Sequence[float], length: float, width: float, cg_to_front: float) -> None:
    """Refuse an impact centre more than :data:`OUTLINE_TOLERANCE` outside the vehicle's outline."""
    excess = outline_excess(point, length, width, cg_to_front)
    if excess > OUTLINE_TOLERANCE:
        x, y = (float(c) for c in point)
        raise ValueError(
            f"impact_centre = ({x:.3f}, {y:.3f}) m lies {excess:.2f} m outside the vehicle's outline "
            f"(length {length:.3f} m, width {width:.3f} m, cg_to_front {cg_to_front:.3f} m); at most "
            f"{OUTLINE_TOLERANCE:g} m is allowed"
        )
