"""Occupant severity of a collision: crash pulses from a delta-V and its direction, the NCHRP 230
criteria, HIC and SI of a record, and the occupant risk over an impact-duration prior.

Sign convention (SAE vehicle axes, x forward, y right): a delta-V of magnitude ``dV`` with principal
direction of force ``PDOF`` (0 frontal, 90 deg from the right, as :mod:`invrecon.inverse` reports it)
changes the vehicle's velocity by ``(-dV cos PDOF, -dV sin PDOF)``. A pulse shape ``p(t)`` (a
deceleration that integrates to ``dV``, :func:`invrecon.models.occupant.crash_pulse`) gives the
vehicle acceleration

    a_x(t) = -p(t) cos(PDOF),    a_y(t) = -p(t) sin(PDOF),

so in a frontal impact the occupant, free, moves forward relative to the vehicle, and in an impact
from the right it moves to the right, towards the struck side. Each component is judged on its own
(NCHRP 230): the longitudinal with the 2 ft flail distance, the lateral with 1 ft.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from functools import cache

import jax
import jax.numpy as jnp
import numpy as np

from invrecon.config import enable_float64
from invrecon.models.occupant import (
    HIC36_WINDOW,
    LATERAL_FLAIL_DISTANCE,
    LONGITUDINAL_FLAIL_DISTANCE,
    NCHRP230_DESIGN_REDIRECTIONAL_BARRIERS,
    NCHRP230_DESIGN_REDIRECTIONAL_BARRIERS_LATERAL,
    NCHRP230_DESIGN_SIGN_AND_LUMINAIRE_SUPPORTS,
    NCHRP230_DESIGN_TIMBER_UTILITY_POLES,
    NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES,
    NCHRP230_LATERAL_LIMIT,
    NCHRP230_LONGITUDINAL_LIMIT,
    OccupantRiskValues,
    crash_pulse,
    head_injury_criterion,
    occupant_risk,
    resultant_acceleration,
    severity_index,
    triangular_pulse,
)
from invrecon.models.roadside import JUDGEMENT_MARGIN

IMPACT_DURATION_PRIOR = (0.050, 0.125)
"""Range of the duration of a vehicle collision [s]: "normally the exchange of momentum requires 50
to 125 milliseconds" (seed 001, section on impact duration)."""

SAMPLE_STEP = 1e-4
"""Largest sampling step [s] of a pulse made from a delta-V and a duration (10 kHz)."""

RANGE_SAMPLES = 1001
"""Samples of each pulse in :func:`occupant_risk_range` (the step is the duration / 1000)."""

RANGE_GRID = (5, 5, 7)
"""Points of the grid of :func:`occupant_risk_range` over the delta-V interval, the PDOF interval and
the duration range (odd counts: the middle point of each is the estimate, or the middle duration)."""

RANGE_SHAPES = ("half-sine", "haversine", "square", "triangle")
"""Pulse shapes :func:`occupant_risk_range` takes (the tipped pulse needs a crush for each delta-V)."""

LIMIT_VALUES = (NCHRP230_LONGITUDINAL_LIMIT, NCHRP230_LATERAL_LIMIT)
"""NCHRP 230 limiting values (longitudinal, lateral): 40 and 30 ft/s, 20 g (seed 000, section 6b)."""

DESIGN_VALUES: dict[str, tuple[OccupantRiskValues, OccupantRiskValues | None]] = {
    "signs-and-luminaires": (NCHRP230_DESIGN_SIGN_AND_LUMINAIRE_SUPPORTS, None),
    "timber-poles": (NCHRP230_DESIGN_TIMBER_UTILITY_POLES, None),
    "deceleration-devices": (NCHRP230_DESIGN_VEHICLE_DECELERATION_DEVICES, None),
    "redirectional-barriers": (
        NCHRP230_DESIGN_REDIRECTIONAL_BARRIERS,
        NCHRP230_DESIGN_REDIRECTIONAL_BARRIERS_LATERAL,
    ),
}
"""NCHRP 230 recommended design values (longitudinal, lateral) by appurtenance type (seed 000,
Tables 9 and 10; only redirectional barriers have lateral values)."""


def pulse_samples(duration: float) -> tuple[int, float]:
    """(samples, step [s]) of a pulse of ``duration`` [s]: at most :data:`SAMPLE_STEP` apart, the last
    sample at the end of the pulse."""
    intervals = max(1, math.ceil(duration / SAMPLE_STEP - 1e-9))
    return intervals + 1, duration / intervals


def pulse_components(shape: str, time, delta_v, pdof, duration, dynamic_crush=None, peak_fraction=0.5):
    """The vehicle's acceleration (a_x, a_y) [m/s^2] in SAE axes during a pulse of ``shape``.

    Parameters
    ----------
    shape : one of :data:`~invrecon.models.occupant.PULSE_SHAPES` (static).
    time : [s] sample times.
    delta_v : [m/s] the delta-V magnitude, >= 0.
    pdof : [rad] principal direction of force (0 frontal, pi/2 from the right).
    duration : [s] the pulse duration, > 0.
    dynamic_crush : [m] the tipped pulse's dynamic crush (only for ``"tipped"``).
    peak_fraction : [-] time of the triangle's peak as a fraction of the duration.

    Returns
    -------
    (a_x, a_y) : [m/s^2] ``-p(t) cos(PDOF)``, ``-p(t) sin(PDOF)``, p the pulse's deceleration.
    """
    if shape == "triangle":
        deceleration = triangular_pulse(time, delta_v, duration, peak_fraction)
    else:
        deceleration = crash_pulse(shape, time, delta_v, duration, dynamic_crush)
    return -deceleration * jnp.cos(pdof), -deceleration * jnp.sin(pdof)


@dataclasses.dataclass(frozen=True)
class OccupantSeverity:
    """The criteria of one record (SI; pairs are (longitudinal, lateral)).

    Attributes
    ----------
    impact_velocity : [m/s] flail-space occupant impact velocities, magnitudes.
    impact_time : [s] occupant impact times (``inf`` where the occupant never reaches the interior).
    ridedown_acceleration : [m/s^2] highest 10 ms averages after occupant impact, magnitudes.
    hic : [-] HIC of the resultant acceleration.
    hic_window : [s] (t1, t2) of the HIC, from the first sample.
    hic_max_window : [s] longest HIC window considered (None: any).
    severity_index : [-] SI of the resultant acceleration.
    flail_distance : [m] the flail distances used.
    """

    impact_velocity: tuple[float, float]
    impact_time: tuple[float, float]
    ridedown_acceleration: tuple[float, float]
    hic: float
    hic_window: tuple[float, float]
    hic_max_window: float | None
    severity_index: float
    flail_distance: tuple[float, float]


@cache
def _criteria(time_step: float, hic_window: float | None):
    """The jitted criteria of records sampled at ``time_step`` (HIC needs it static)."""

    def criteria(x, y, z, longitudinal, lateral):
        along, across = occupant_risk(x, time_step, longitudinal), occupant_risk(y, time_step, lateral)
        resultant = resultant_acceleration(jnp.stack([x, y, z], axis=-1))
        head = head_injury_criterion(resultant, time_step, hic_window)
        return (
            jnp.stack([along.impact_velocity, across.impact_velocity]),
            jnp.stack([along.impact_time, across.impact_time]),
            jnp.stack([along.ridedown_acceleration, across.ridedown_acceleration]),
            jnp.stack([head.value, head.start_time, head.end_time, severity_index(resultant, time_step)]),
        )

    return jax.jit(criteria)


def occupant_severity(
    acceleration_x,
    acceleration_y,
    time_step: float,
    acceleration_z=None,
    flail_distance: tuple[float, float] = (LONGITUDINAL_FLAIL_DISTANCE, LATERAL_FLAIL_DISTANCE),
    hic_window: float | None = HIC36_WINDOW,
) -> OccupantSeverity:
    """NCHRP 230 occupant impact velocity and ridedown of each direction, HIC and SI of one record.

    Parameters
    ----------
    acceleration_x, acceleration_y : [m/s^2] shape (n,), the vehicle's acceleration in SAE axes,
        sampled at ``time_step`` from t = 0 (either sign: the criteria are magnitudes).
    time_step : [s] the sampling step, > 0.
    acceleration_z : [m/s^2] shape (n,) or None (zero); it enters the resultant only.
    flail_distance : [m] (longitudinal, lateral), each > 0 (NCHRP 230: 2 ft and 1 ft).
    hic_window : [s] the longest HIC window (36 ms), or None for any.

    Returns
    -------
    OccupantSeverity

    Notes
    -----
    The occupant risk is :func:`invrecon.models.occupant.occupant_risk` of each component (seed 000,
    eqs. 72, 73, section 6b); HIC and SI (seed 000, eqs. 65, 70) are of the resultant of the record
    given: of a vehicle pulse they are the severity of an occupant that moves with the compartment,
    of a head or chest record the dummy's.
    """
    enable_float64()
    x = jnp.asarray(acceleration_x, dtype=float)
    y = jnp.asarray(acceleration_y, dtype=float)
    z = jnp.zeros_like(x) if acceleration_z is None else jnp.asarray(acceleration_z, dtype=float)
    velocity, time, ridedown, head = _criteria(float(time_step), hic_window)(x, y, z, *flail_distance)
    velocity, time, ridedown, head = (np.asarray(a, dtype=float) for a in (velocity, time, ridedown, head))
    return OccupantSeverity(
        impact_velocity=(float(velocity[0]), float(velocity[1])),
        impact_time=(float(time[0]), float(time[1])),
        ridedown_acceleration=(float(ridedown[0]), float(ridedown[1])),
        hic=float(head[0]),
        hic_window=(float(head[1]), float(head[2])),
        hic_max_window=hic_window,
        severity_index=float(head[3]),
        flail_distance=(float(flail_distance[0]), float(flail_distance[1])),
    )


def within(value: float, limit: float) -> bool:
    """``value`` at most ``limit``, with the 0.1 % margin of rounded judgements
    (:data:`invrecon.models.roadside.JUDGEMENT_MARGIN`)."""
    return value <= limit * (1.0 + JUDGEMENT_MARGIN)


def verdicts(
    severity: OccupantSeverity, values: tuple[OccupantRiskValues | None, OccupantRiskValues | None]
) -> dict[str, str]:
    """``{"oiv": "pass"|"fail", "ridedown": "pass"|"fail"}`` against (longitudinal, lateral) values.

    A direction whose values are None is not judged (NCHRP 230 gives lateral design values for
    redirectional barriers only); a criterion passes when every direction judged passes.
    """
    oiv = ridedown = True
    for k, value in enumerate(values):
        if value is not None:
            oiv &= within(severity.impact_velocity[k], value.impact_velocity)
            ridedown &= within(severity.ridedown_acceleration[k], value.ridedown_acceleration)
    return {"oiv": "pass" if oiv else "fail", "ridedown": "pass" if ridedown else "fail"}


@dataclasses.dataclass(frozen=True)
class DirectionalRange:
    """A (longitudinal, lateral) pair with its range (SI)."""

    value: tuple[float, float]
    lo: tuple[float, float]
    hi: tuple[float, float]

    def as_dict(self, factor: float = 1.0) -> dict[str, list[float]]:
        """``{"value": [x, y], "lo": [x, y], "hi": [x, y]}``, each divided by ``factor``."""
        return {name: [float(v) / factor for v in getattr(self, name)] for name in ("value", "lo", "hi")}


@dataclasses.dataclass(frozen=True)
class OccupantRange:
    """Result of :func:`occupant_risk_range`.

    Attributes
    ----------
    impact_velocity : [m/s] occupant impact velocities (longitudinal, lateral) with their range.
    ridedown_acceleration : [m/s^2] ridedown accelerations with their range.
    duration : [s] the duration range.
    nominal_duration : [s] the duration of the point value (the middle of the range).
    shape : the pulse shape.
    method : how the range was found, in words.
    """

    impact_velocity: DirectionalRange
    ridedown_acceleration: DirectionalRange
    duration: tuple[float, float]
    nominal_duration: float
    shape: str
    method: str


@cache
def _range_function(shape: str):
    """Occupant risk of a batch of (delta-V, PDOF, duration), jitted once per shape."""

    def one(delta_v, pdof, duration):
        time = jnp.linspace(0.0, duration, RANGE_SAMPLES)
        step = duration / (RANGE_SAMPLES - 1)
        x, y = pulse_components(shape, time, delta_v, pdof, duration)
        along = occupant_risk(x, step, LONGITUDINAL_FLAIL_DISTANCE)
        across = occupant_risk(y, step, LATERAL_FLAIL_DISTANCE)
        return (
            jnp.stack([along.impact_velocity, across.impact_velocity]),
            jnp.stack([along.ridedown_acceleration, across.ridedown_acceleration]),
        )

    return jax.jit(jax.vmap(one))


def occupant_range_in_background(shape: str = "half-sine") -> threading.Thread:
    """Compile :func:`occupant_risk_range`'s function of ``shape`` in a thread of its own, by one call.

    A command that reports the occupant risk after a solve starts it first (join the thread before
    the report): the compilation, about a second in a new process, then runs while the case is read
    and the problem built, on the core they leave free, instead of at the end of the command.
    """
    thread = threading.Thread(
        target=occupant_risk_range, args=(1.0, 0.0), kwargs={"shape": shape}, daemon=True
    )
    thread.start()
    return thread


def _interval(value: float, interval: tuple[float | None, float | None] | None) -> tuple[float, float]:
    """(lo, hi) of an interval, or (value, value) where there is none."""
    if interval is None or interval[0] is None or interval[1] is None:
        return value, value
    return float(interval[0]), float(interval[1])


def occupant_risk_range(
    delta_v: float,
    pdof: float,
    duration_range: tuple[float, float] = IMPACT_DURATION_PRIOR,
    delta_v_interval: tuple[float | None, float | None] | None = None,
    pdof_interval: tuple[float | None, float | None] | None = None,
    shape: str = "half-sine",
) -> OccupantRange:
    """Occupant impact velocity and ridedown of a reconstructed delta-V, over an impact-duration range.

    Parameters
    ----------
    delta_v : [m/s] the delta-V magnitude, >= 0.
    pdof : [rad] its principal direction of force (see the module docstring for the axes).
    duration_range : [s] (shortest, longest) impact duration, 0 < shortest <= longest (seed 001:
        50 to 125 ms, :data:`IMPACT_DURATION_PRIOR`).
    delta_v_interval : [m/s] (lo, hi) of the delta-V (its 95 % interval), or None; a negative lo is
        taken as 0.
    pdof_interval : [rad] (lo, hi) of the PDOF, or None.
    shape : the pulse shape, one of :data:`RANGE_SHAPES`.

    Returns
    -------
    OccupantRange
        The value at (delta_v, pdof, the middle duration); lo and hi the least and greatest over a
        grid of :data:`RANGE_GRID` points spanning the delta-V interval, the PDOF interval and the
        duration range, and the value itself.

    Raises
    ------
    ValueError
        For a negative or non-finite delta-V, a duration range that is not positive and ordered, or a
        shape outside :data:`RANGE_SHAPES`.

    Notes
    -----
    Each grid point is a pulse of ``RANGE_SAMPLES`` samples judged by
    :func:`invrecon.models.occupant.occupant_risk` (seed 000, eqs. 72, 73) in each direction. The
    range is that of the model over the box of inputs, not a probability interval: the occupant
    impact velocity grows with the delta-V and falls with the duration, while the ridedown is not
    monotone in the duration (a short pulse ends before the occupant strikes, leaving no ridedown),
    so the extremes are searched on the grid rather than taken at the corners.
    """
    if not math.isfinite(delta_v) or delta_v < 0.0:
        raise ValueError(f"delta_v = {delta_v:g} m/s: the delta-V must be finite and not negative")
    shortest, longest = (float(d) for d in duration_range)
    if not (math.isfinite(shortest) and math.isfinite(longest) and 0.0 < shortest <= longest):
        raise ValueError(
            f"duration_range = ({shortest:g}, {longest:g}) s: the durations must be positive, "
            "the shortest first"
        )
    if shape not in RANGE_SHAPES:
        raise ValueError(f"shape = {shape!r}: the pulse shape must be one of {', '.join(RANGE_SHAPES)}")
    enable_float64()
    dv_lo, dv_hi = _interval(delta_v, delta_v_interval)
    pdof_lo, pdof_hi = _interval(pdof, pdof_interval)
    nominal = 0.5 * (shortest + longest)
    counts = RANGE_GRID
    grid = np.meshgrid(
        np.linspace(max(dv_lo, 0.0), max(dv_hi, 0.0), counts[0]),
        np.linspace(pdof_lo, pdof_hi, counts[1]),
        np.linspace(shortest, longest, counts[2]),
        indexing="ij",
    )
    points = [
        np.concatenate([[point], g.ravel()]) for point, g in zip((delta_v, pdof, nominal), grid, strict=True)
    ]
    velocity, ridedown = (np.asarray(a) for a in _range_function(shape)(*(jnp.asarray(p) for p in points)))

    def summary(values):
        return DirectionalRange(
            value=tuple(float(v) for v in values[0]),
            lo=tuple(float(v) for v in values.min(axis=0)),
            hi=tuple(float(v) for v in values.max(axis=0)),
        )

    method = (
        f"{shape} pulse; value at the estimate and {nominal:g} s; lo and hi the extremes over a grid of "
        f"{counts[0]} delta-V x {counts[1]} PDOF points across their 95 % intervals x {counts[2]} "
        f"durations from {shortest:g} to {longest:g} s (seed 001)"
    )
    return OccupantRange(
        impact_velocity=summary(velocity),
        ridedown_acceleration=summary(ridedown),
        duration=(shortest, longest),
        nominal_duration=nominal,
        shape=shape,
        method=method,
    )
