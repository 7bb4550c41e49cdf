"""Synthetic case sets: random front-to-side collisions drawn from the priors, with their truth.

Each case (:func:`synthetic_case`) is one draw:

- two cars of CRASH3 classes 2 to 5 (drawn with equal odds), their wheelbase uniform in the class's
  range and their other dimensions and mass (two occupants) scaled from the class defaults of
  SAE 870045 Table 2 (:data:`CLASS_DEFAULTS`), each with a spread of a few per cent; the yaw inertia
  drawn from its prior (``priors/yaw_inertia.csv``: the mass times the class's k^2, log-normal); tire
  stiffnesses in proportion to the static wheel load; crush stiffness the class's (``crash3:<class>``,
  side for the struck car, front for the striking one);
- the striking car's front into the struck car's left or right side, the approach directions 50 to
  130 deg apart (never nearly parallel), the struck car heading anywhere; the contact point along the
  struck side and across the striking front uniform within the faces;
- impact speeds uniform in 10 to 30 m/s; restitution, impulse-ratio fraction and friction drawn from
  their priors (``priors/impact.csv``; ``asphalt_dry`` of ``priors/friction.csv``), truncated to
  their bounds, so that the solve's priors are the truth's distribution;
- post-impact wheels of each car: all rolling with drag, one of the four locked (damage), or all
  four locked (braking), with odds 0.4, 0.4, 0.2.

The evidence is simulated at the truth with a step of :data:`EVIDENCE_DT` (0.5 ms, against the
solve's 10 ms), so that the set does not test the model only against itself: rest positions and
headings (continuous, whole turns included) plus normal noise of the case's standard deviations
(0.15 m, 0.15 m, 2 deg), and crush profiles of a random smooth shape whose CRASH3 energies add up to
the impact's normal work to maximum crush (the normal energy loss over ``1 - e^2``, the solve's
pairing) times ``1 + 0.15 z``, ``z`` standard normal (the solve's
``crush_energy_sd``), split between the cars in shares uniform in 0.35 to 0.65. A draw in which a car
does not stop within the simulation's 12 s, or a crush depth exceeds half the struck car's width or
0.9 m on the front, is drawn again; every case is a function of ``(seed, index)`` alone.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from invrecon.units import FOOT, INCH, POUND_FORCE, STANDARD_GRAVITY

EVIDENCE_DT = 0.0005
"""[s] Time step of the simulation that makes the evidence (the solve uses 10 ms)."""

SPEED_RANGE = (10.0, 30.0)
"""[m/s] Impact speeds are drawn uniformly in this range."""

APPROACH_ANGLE_RANGE = (math.radians(50.0), math.radians(130.0))
"""[rad] Angle between the approach directions (the striking car's heading less the struck car's)."""

CRUSH_ENERGY_SD = 0.15
"""Relative error of the crush energy: the noise of the profiles and the solve's ``crush_energy_sd``."""

DRAWS = 50
"""Draws at most for one case before the generator gives up (a few are redrawn in a hundred)."""

UNKNOWNS = ("speed.vehicle_1", "speed.vehicle_2", "restitution", "impulse_ratio_fraction", "friction")
"""The unknowns of every synthetic case (one structure for the whole set)."""

SLUG_PER_INCH = POUND_FORCE / INCH
"""[kg] One lb s^2/in, the unit of SAE 870045's mass column."""


@dataclasses.dataclass(frozen=True)
class ClassDefaults:
    """Default dimensions of a CRASH3 vehicle class (SAE 870045 Table 2), in its units (in, lb s^2/in)."""

    wheelbase_in: tuple[float, float]
    track_in: float
    length_in: float
    width_in: float
    cg_to_front_axle_in: float
    cg_to_rear_axle_in: float
    cg_to_front_in: float
    mass_lb_s2_per_in: float


CLASS_DEFAULTS = {
    2: ClassDefaults((94.8, 101.6), 54.6, 174.9, 67.2, 46.3, 50.1, 83.3, 7.9),
    3: ClassDefaults((101.6, 110.4), 58.9, 196.2, 72.6, 51.3, 53.5, 89.8, 9.18),
    4: ClassDefaults((110.4, 117.5), 61.8, 212.8, 77.0, 54.1, 59.2, 98.8, 10.99),
    5: ClassDefaults((117.5, 123.2), 63.1, 223.7, 79.0, 58.1, 63.0, 101.8, 12.59),
}
"""CRASH3 classes 2 to 5: Day and Hargens, SAE 870045, Table 2 (the mass M includes two occupants).
Class 2's track and width are printed as 34.6 and 61.2 in; its half width YS = 33.6 in implies 67.2 in
and the track is read as 54.6 in."""


def rest_lines(x: float, y: float, heading: float) -> str:
    """A ``[vehicles.rest]`` body: x, y [m] to 0.01 ft and the heading [rad] to 0.01 deg."""
    return f'x = "{x / FOOT:.2f} ft"\ny = "{y / FOOT:.2f} ft"\nheading = "{math.degrees(heading):.2f} deg"\n'


def depth_list(values_in: list[float]) -> str:
    """Crush depths [in] as the items of a TOML array, to 0.01 in."""
    return ", ".join(f'"{v:.2f} in"' for v in values_in)


def crush_scale(shape, width: float, A: float, B: float, G: float, energy: float) -> float:
    """The factor ``s`` on a profile's depths ``shape`` [m] that makes its CRASH3 energy ``energy`` [J].

    With the depths ``s * shape`` over the width ``L`` [m] the energy (seed 001, eqs. 2 to 5, no energy
    correction) is ``E(s) = A alpha s + B beta s^2 + G L``, ``alpha`` and ``beta`` the profile's area and
    first moment at ``s = 1`` (:func:`invrecon.models.crush.crush_energy`): the positive root.

    Raises
    ------
    ValueError
        When ``energy`` is not above ``G L``, the energy the face absorbs without residual crush.
    """
    from invrecon.models.crush import profile_area, profile_first_moment

    alpha = float(profile_area(np.asarray(shape, float), width))
    beta = float(profile_first_moment(np.asarray(shape, float), width))
    rest = energy - G * width
    if not rest > 0.0:
        raise ValueError(
            f"crush energy {energy:.4g} J is not above the no-damage energy G L = {G * width:.4g} J"
        )
    a, b = B * beta, A * alpha
    return 2.0 * rest / (b + math.sqrt(b * b + 4.0 * a * rest))


def write_synthetic_set(
    count: int,
    out: str | Path,
    seed: int = 0,
    on_progress: Callable[[int, int], None] | None = None,
) -> list[Path]:
    """Write ``count`` synthetic case files ``synthetic_<seed>_<index>.toml`` into ``out``.

    ``on_progress`` is called with (files written, ``count``) after each file.

    Raises
    ------
    ValueError
        When ``count`` is not positive, or :data:`DRAWS` draws of a case all fail.
    """
    if count < 1:
        raise ValueError(f"N = {count}: give at least one case")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for index in range(count):
        path = out / f"synthetic_{seed}_{index:05d}.toml"
        path.write_text(synthetic_case(seed, index), encoding="utf-8")
        paths.append(path)
        if on_progress is not None:
            on_progress(index + 1, count)
    return paths


def synthetic_case(seed: int, index: int) -> str:
    """The text of case ``index`` of the set ``seed`` (a function of the two alone)."""
    rng = np.random.default_rng([seed, index])
    reasons = []
    for _ in range(DRAWS):
        draw = _draw(rng)
        text, reason = _evidence(draw, rng, f"synthetic {seed}/{index}")
        if text is not None:
            return text
        reasons.append(reason)
    raise ValueError(f"synthetic {seed}/{index}: no usable draw in {DRAWS}: {reasons[-1]}")


def _truncated_normal(rng: np.random.Generator, mean: float, sd: float, lower: float, upper: float) -> float:
    """A draw of N(mean, sd) inside [lower, upper] (by rejection: the priors' bounds are wide)."""
    while True:
        value = rng.normal(mean, sd)
        if lower <= value <= upper:
            return float(value)


def _vehicle(rng: np.random.Generator, vid: str) -> dict:
    """One car's dimensions (SI), class, wheels."""
    from invrecon.data.priors import yaw_inertia_prior

    category = int(rng.choice(list(CLASS_DEFAULTS)))
    c = CLASS_DEFAULTS[category]
    wheelbase = rng.uniform(*c.wheelbase_in) * INCH
    size = wheelbase / ((c.cg_to_front_axle_in + c.cg_to_rear_axle_in) * INCH)
    front_axle = wheelbase * c.cg_to_front_axle_in / (c.cg_to_front_axle_in + c.cg_to_rear_axle_in)
    front_axle *= rng.uniform(0.95, 1.05)
    mass = c.mass_lb_s2_per_in * SLUG_PER_INCH * size**2 * math.exp(rng.normal(0.0, 0.08))
    prior, _ = yaw_inertia_prior(mass * STANDARD_GRAVITY, f"crash3:{category}")
    wheel_load = mass * STANDARD_GRAVITY / 4.0
    cornering = wheel_load * rng.uniform(14.0, 18.0)
    track = c.track_in * INCH * rng.uniform(0.97, 1.03)
    return {
        "id": vid,
        "class": category,
        "mass": mass,
        "yaw_inertia": prior.median * math.exp(rng.normal(0.0, prior.sigma_log)),
        "cg_to_front_axle": front_axle,
        "cg_to_rear_axle": wheelbase - front_axle,
        "track": track,
        "cg_height": rng.uniform(20.0, 23.0) * INCH,
        "length": c.length_in * INCH * size,
        "width": c.width_in * INCH * rng.uniform(0.97, 1.03),
        "cg_to_front": c.cg_to_front_in * INCH * size,
        "cornering_stiffness": cornering,
        "longitudinal_stiffness": cornering * rng.uniform(0.7, 0.85),
        "wheels": _wheels(rng),
    }


def _wheels(rng: np.random.Generator) -> list[str]:
    """The ``lf, rf, lr, rr`` entries of ``[vehicles.wheels]``."""
    scenario = rng.choice(["rolling", "one_locked", "all_locked"], p=[0.4, 0.4, 0.2])
    if scenario == "all_locked":
        return ['{ condition = "locked" }'] * 4
    wheels = [f'{{ condition = "rolling", drag = {rng.uniform(0.02, 0.15):.3f} }}' for _ in range(4)]
    if scenario == "one_locked":
        wheels[int(rng.integers(4))] = '{ condition = "locked" }'
    return wheels


def _shape(rng: np.random.Generator) -> np.ndarray:
    """Six depths of a smooth random profile, the deepest 1."""
    x = np.linspace(0.0, 1.0, 6)
    bump = 0.15 + np.exp(-(((x - rng.uniform(0.3, 0.7)) / rng.uniform(0.3, 0.7)) ** 2))
    return bump / bump.max()


def _draw(rng: np.random.Generator) -> dict:
    """A collision configuration and its truth (SI, angles in rad)."""
    from invrecon.data.priors import friction_prior, impact_parameter_prior

    struck, striking = _vehicle(rng, "vehicle_1"), _vehicle(rng, "vehicle_2")
    side = str(rng.choice(["left", "right"]))
    sign = -1.0 if side == "left" else 1.0
    heading_1 = rng.uniform(-math.pi, math.pi)
    heading_2 = heading_1 - sign * rng.uniform(*APPROACH_ANGLE_RANGE)
    relative = abs(math.sin(heading_2 - heading_1))
    struck_width = min(rng.uniform(0.8, 1.0) * striking["width"] / relative, 0.55 * struck["length"])
    side_middle = struck["cg_to_front"] - 0.5 * struck["length"]
    room = 0.5 * struck["length"] - 0.5 * struck_width
    along = side_middle + rng.uniform(-0.9, 0.9) * room
    striking_width = rng.uniform(0.6, 0.95) * striking["width"]
    across = rng.uniform(-0.9, 0.9) * 0.5 * (striking["width"] - striking_width)
    restitution = impact_parameter_prior("restitution")
    fraction = impact_parameter_prior("impulse_ratio_fraction")
    friction = friction_prior("asphalt_dry")
    return {
        "vehicles": (struck, striking),
        "side": side,
        "headings": (heading_1, heading_2),
        "centres": ((along, sign * 0.5 * struck["width"]), (striking["cg_to_front"], across)),
        "crush": (
            {"side": side, "width": struck_width, "offset": along, "shape": _shape(rng)},
            {"side": "front", "width": striking_width, "offset": across, "shape": _shape(rng)},
        ),
        "crush_plane_angle": heading_1 - sign * 0.5 * math.pi,
        "truth": {
            "speed.vehicle_1": rng.uniform(*SPEED_RANGE),
            "speed.vehicle_2": rng.uniform(*SPEED_RANGE),
            "restitution": _truncated_normal(
                rng, restitution.mean, restitution.sd, restitution.lower, restitution.upper
            ),
            "impulse_ratio_fraction": _truncated_normal(
                rng, fraction.mean, fraction.sd, fraction.lower, fraction.upper
            ),
            "friction": _truncated_normal(rng, friction.mean, friction.sd, friction.lower, friction.upper),
        },
        "share": rng.uniform(0.35, 0.65),
        "energy_noise": rng.standard_normal(),
    }


def _cg_positions(draw: dict) -> tuple[tuple[float, float], tuple[float, float]]:
    """Each car's CG at impact [m]: the struck car's at the origin, the striking car's so that the two
    impact centres meet."""
    (h1, h2), ((x1, y1), (x2, y2)) = draw["headings"], draw["centres"]
    contact = (x1 * math.cos(h1) - y1 * math.sin(h1), x1 * math.sin(h1) + y1 * math.cos(h1))
    striking = (
        contact[0] - (x2 * math.cos(h2) - y2 * math.sin(h2)),
        contact[1] - (x2 * math.sin(h2) + y2 * math.cos(h2)),
    )
    return (0.0, 0.0), striking


def _vehicle_text(v: dict, rest: str, crush: dict, depths: list[float]) -> str:
    wheels = "\n".join(f"{name} = {w}" for name, w in zip(("lf", "rf", "lr", "rr"), v["wheels"], strict=True))
    return (
        f'[[vehicles]]\nid = "{v["id"]}"\nname = "synthetic car, CRASH3 class {v["class"]}"\n'
        f'mass = "{v["mass"]:.1f} kg"\nyaw_inertia = "{v["yaw_inertia"]:.1f} kg*m^2"\n'
        f'cg_to_front_axle = "{v["cg_to_front_axle"]:.4f} m"\n'
        f'cg_to_rear_axle = "{v["cg_to_rear_axle"]:.4f} m"\n'
        f'front_track = "{v["track"]:.4f} m"\nrear_track = "{v["track"]:.4f} m"\n'
        f'cg_height = "{v["cg_height"]:.4f} m"\nlength = "{v["length"]:.4f} m"\n'
        f'width = "{v["width"]:.4f} m"\n'
        f'cg_to_front = "{v["cg_to_front"]:.4f} m"\n'
        f'tires = {{ cornering_stiffness = "{v["cornering_stiffness"]:.0f} N/rad", '
        f'longitudinal_stiffness = "{v["longitudinal_stiffness"]:.0f} N" }}\n\n'
        f"[vehicles.wheels]\n{wheels}\n\n[vehicles.rest]\n{rest}\n"
        f'[vehicles.crush]\nside = "{crush["side"]}"\nwidth = "{crush["width"]:.4f} m"\n'
        f'offset = "{crush["offset"]:.4f} m"\ndepths = [{depth_list(depths)}]\n'
        f'class = "crash3:{v["class"]}"\n'
    )


def _case_text(draw: dict, rests: list[str], depths: list[list[float]], label: str) -> str:
    """The case file of a draw with the given rest lines and crush depths [in]."""
    positions = _cg_positions(draw)
    impact = "".join(
        f'\n[[impact.vehicles]]\nid = "{v["id"]}"\nimpact_centre = ["{c[0]:.4f} m", "{c[1]:.4f} m"]\n'
        f'heading = "{math.degrees(h):.4f} deg"\nspeed = "20 m/s"                    # a starting value\n'
        for v, c, h in zip(draw["vehicles"], draw["centres"], draw["headings"], strict=True)
    )
    solve_vehicles = "".join(
        f'\n[[solve.vehicles]]\nid = "{v["id"]}"\nx = "{p[0]:.4f} m"\ny = "{p[1]:.4f} m"\n'
        for v, p in zip(draw["vehicles"], positions, strict=True)
    )
    truth = "".join(f'"{name}" = {draw["truth"][name]!r}\n' for name in UNKNOWNS)
    vehicles = "\n".join(
        _vehicle_text(v, r, c, d)
        for v, r, c, d in zip(draw["vehicles"], rests, draw["crush"], depths, strict=True)
    )
    return (
        f"# Synthetic front-to-side collision ({label}), written by invrecon synth\n"
        f"# (invrecon.batch.synthetic): vehicle_2's front into vehicle_1's {draw['side']} side.\n"
        f"# The rest positions and headings are invrecon's simulation at [solve.truth] with a\n"
        f"# {EVIDENCE_DT * 1e3:g} ms step, plus noise of their sds; the crush profiles' CRASH3 energies\n"
        "# add up to the impact's normal energy loss with a 15 % error. [impact]'s speeds, restitution\n"
        "# and impulse ratio are starting values, not the truth.\n"
        f'schema = 1\nname = "{label}"\n\n[scene]\nfriction = 0.70\n\n{vehicles}\n'
        f'[impact]\ncrush_plane_angle = "{math.degrees(draw["crush_plane_angle"]):.4f} deg"\n'
        f"restitution = 0.10\nimpulse_ratio_fraction = 0.90\n{impact}\n"
        "[solve]\n"
        f"unknowns = {json.dumps(list(UNKNOWNS))}\n"
        'surface = "asphalt_dry"\n'
        f"crush_energy_sd = {CRUSH_ENERGY_SD}\n"
        "starts = 1                           # the main start only: the headings keep their whole turns\n"
        f"{solve_vehicles}\n[solve.truth]\n{truth}"
    )


def _evidence(draw: dict, rng: np.random.Generator, label: str) -> tuple[str | None, str | None]:
    """The case text of a draw with its simulated evidence, or None and why the draw is refused."""
    import tomllib

    from invrecon.case import parse_case
    from invrecon.case.vehicles import RestSpec
    from invrecon.inverse import build_problem
    from invrecon.inverse.problem import approach_energy
    from invrecon.workflows.inputs import settings_from_case

    placeholder_rest = [rest_lines(0.0, 0.0, 0.0)] * 2
    placeholder_depths = [list(10.0 * c["shape"]) for c in draw["crush"]]
    case = parse_case(tomllib.loads(_case_text(draw, placeholder_rest, placeholder_depths, label)), label)
    problem = build_problem(case, dataclasses.replace(settings_from_case(case), dt=EVIDENCE_DT))
    prediction = _forward()(problem.structure, problem.known, problem.truth())
    if not bool(np.all(np.asarray(prediction.stopped))):
        return None, "a car does not stop within the simulation's time limit"
    sd = [RestSpec.model_fields[name].default for name in ("x_sd", "y_sd", "heading_sd")]
    rests = []
    for rest in np.asarray(prediction.rest):
        x, y, heading = (float(value + rng.normal(0.0, s)) for value, s in zip(rest, sd, strict=True))
        rests.append(rest_lines(x, y, heading))
    normal = float(approach_energy(prediction.impact, prediction.restitution))
    total = normal * max(0.5, 1.0 + CRUSH_ENERGY_SD * draw["energy_noise"])
    depths = []
    for i, (crush, share) in enumerate(zip(draw["crush"], (draw["share"], 1.0 - draw["share"]), strict=True)):
        A, B, G = case.vehicles[i].crush.coefficients()
        try:
            scale = crush_scale(crush["shape"], crush["width"], A, B, G, share * total)
        except ValueError as err:
            return None, str(err)
        deepest = scale * float(np.max(crush["shape"]))
        limit = 0.5 * draw["vehicles"][0]["width"] if i == 0 else 0.9
        if deepest > limit:
            return None, f"a crush depth of {deepest:.2f} m is beyond {limit:.2f} m"
        depths.append([scale * s / INCH for s in crush["shape"]])
    return _case_text(draw, rests, depths, label), None


@functools.cache
def _forward():
    """The forward chain, compiled once per structure (the evidence's settings)."""
    import jax

    from invrecon.inverse import predict

    return jax.jit(predict, static_argnums=0)
