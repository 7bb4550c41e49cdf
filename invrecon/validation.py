"""Physical rules checked at the edges, in plain Python (no JAX), before any model runs.

The case schema (:mod:`invrecon.case`) and the workflows call these checks on concrete values; the
models import their limits from here, so each rule and each limit exists once. A check raises
``ValueError`` with a message that names the value and the rule; the caller adds the field.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from invrecon.units import DEGREE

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


def validate_crush_depths(depths: Sequence[float]) -> None:
    """Refuse a crush profile that CRASH3 cannot integrate.

    Raises
    ------
    ValueError
        For a count other than 2, 4 or 6, or a depth [m] that is negative or not finite.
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


def validate_damage_width(width: float) -> None:
    """Refuse a damage width L [m] that is not positive and finite."""
    if not (math.isfinite(width) and width > 0):
        raise ValueError("the damage width L must be positive and finite")


def correction_angle(pdof: float, side: str) -> float:
    """Angle between the principal force and the normal of the damaged face [rad], in [-pi, pi]."""
    return math.remainder(pdof - FACE_NORMAL_DIRECTION[side], 2.0 * math.pi)


def validate_correction_angle(angle: float, form: str = "crash3") -> None:
    """Refuse an angle [rad] beyond the chosen energy correction factor's limit.

    Raises
    ------
    ValueError
        When the form is not one of :data:`ECF_FORMS`, the angle is not finite, or ``|angle|``
        exceeds 45 deg (``"crash3"``) or 60 deg (``"revised"``).
    """
    if form not in ECF_FORMS:
        raise ValueError(f"energy correction {form!r} is not one of {', '.join(ECF_FORMS)}")
    if not math.isfinite(angle):
        raise ValueError(f"{angle} is not a finite angle")
    limit = CRASH3_ECF_LIMIT if form == "crash3" else REVISED_ECF_LIMIT
    if abs(angle) > limit + 1e-12:
        raise ValueError(
            f"the principal force is {math.degrees(angle):.1f} deg from the normal of the damaged "
            f"face; the {form} energy correction factor is limited to +-{math.degrees(limit):.0f} deg"
        )


def validate_restitution(restitution: float) -> None:
    """Refuse a coefficient of restitution outside [0, 1]; the message follows the value."""
    if not 0.0 <= restitution <= 1.0:
        raise ValueError(
            "is outside [0, 1]: above 1 the collision would create kinetic energy, below 0 the "
            "vehicles would pass through each other"
        )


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
