"""Priors read from the data files of ``priors/`` (installed as ``invrecon.priors``), in SI units.

``priors/crush_stiffness.csv``: CRASH3 A, B, G by vehicle class and face (seed 001 Table 1; the CRASH3
categories 1 to 9 of SAE 870045 Table 1), each with a log-normal spread of a common scale factor.
``priors/pole_stiffness.csv``: linear crush stiffness against rigid poles and walls (seed 000,
section 5). ``priors/crush_stiffness.md`` gives the sources and the reasoning behind each spread.
``priors/friction.csv``, ``priors/impact.csv``, ``priors/yaw_inertia.csv``: the priors of the inverse
problem (tire-road friction by surface, restitution and impulse ratio, yaw inertia from weight and
class); ``priors/inverse.md`` gives their sources. The files are read through
:mod:`importlib.resources`, so an installed wheel reads its own copy. Plain Python: the sampling
methods import JAX when they are called.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import cache
from importlib import resources

from invrecon.units import FOOT, INCH, POUND_FORCE, STANDARD_GRAVITY

PRIORS_PACKAGE = "invrecon.priors"
"""The package that holds the prior data files (the repository's ``priors/`` folder)."""

FACES = ("front", "rear", "side")
"""Faces in the stiffness tables; a case's left and right sides both use ``side``."""


@dataclass(frozen=True)
class LogNormal:
    """A log-normal distribution: log X ~ N(log median, sigma_log^2)."""

    median: float
    sigma_log: float

    def sample(self, key, shape: tuple[int, ...] = ()):
        """Draws [unit of the median] from a JAX random ``key``."""
        import jax

        return self.median * jax.numpy.exp(self.sigma_log * jax.random.normal(key, shape))

    def logpdf(self, x):
        """Log density at x > 0 (a JAX array)."""
        import jax.numpy as jnp

        z = (jnp.log(x) - math.log(self.median)) / self.sigma_log
        return -0.5 * z**2 - jnp.log(x * self.sigma_log * math.sqrt(2.0 * math.pi))

    def interval(self, probability: float = 0.95) -> tuple[float, float]:
        """The central interval holding ``probability``."""
        from scipy.stats import norm

        half = norm.ppf(0.5 + probability / 2.0) * self.sigma_log
        return self.median * math.exp(-half), self.median * math.exp(half)


@dataclass(frozen=True)
class CrushStiffnessPrior:
    """CRASH3 coefficients of one class and face, with the spread of their common scale.

    Attributes: A [N/m], B [N/m^2], G [N] (the tabulated values, the medians); ``scale`` the
    log-normal factor k [-] that multiplies all three (so the crush energy scales by k).
    """

    vehicle_class: str
    face: str
    A: float
    B: float
    G: float
    scale: LogNormal
    source: str
    note: str = ""

    def sample(self, key, n: int):
        """n draws of (A, B, G) [N/m, N/m^2, N], perfectly correlated through the scale."""
        k = self.scale.sample(key, (n,))
        return self.A * k, self.B * k, self.G * k


@dataclass(frozen=True)
class PoleStiffnessPrior:
    """Linear crush stiffness K [N/m] of a vehicle face against a rigid object."""

    name: str
    face: str
    stiffness: LogNormal
    source: str
    note: str = ""


def _rows(name: str) -> list[dict[str, str]]:
    text = resources.files(PRIORS_PACKAGE).joinpath(name).read_text(encoding="utf-8")
    lines = [line for line in text.splitlines() if line[:1] != "#"]
    return list(csv.DictReader(lines))


@cache
def _crush_table() -> dict[tuple[str, str], CrushStiffnessPrior]:
    table = {}
    for row in _rows("crush_stiffness.csv"):
        key = (row["class"].strip().lower(), row["face"].strip())
        table[key] = CrushStiffnessPrior(
            vehicle_class=key[0],
            face=key[1],
            A=float(row["A_lb_per_in"]) * POUND_FORCE / INCH,
            B=float(row["B_lb_per_in2"]) * POUND_FORCE / INCH**2,
            G=float(row["G_lb"]) * POUND_FORCE,
            scale=LogNormal(1.0, float(row["sigma_log"])),
            source=row["source"],
            note=row["note"],
        )
    return table


def crush_stiffness_classes() -> list[str]:
    """The class keys, such as ``crash3:3`` or ``campbell:71-74 compact``."""
    return sorted({cls for cls, _ in _crush_table()})


def crush_stiffness_prior(vehicle_class: str | int, face: str) -> CrushStiffnessPrior:
    """The stiffness prior of a class and face.

    Parameters
    ----------
    vehicle_class
        ``"crash3:1"`` .. ``"crash3:9"`` (or the integer 1 .. 9), or a ``"campbell:..."`` class
        of seed 001 Table 1 (case-insensitive).
    face
        ``"front"``, ``"rear"``, ``"side"``; ``"left"`` and ``"right"`` mean ``"side"``.

    Raises
    ------
    ValueError
        For an unknown class or face, or a face the source table does not give.
    """
    key = f"crash3:{vehicle_class}" if isinstance(vehicle_class, int) else vehicle_class
    key = key.strip().lower()
    face = "side" if face in ("left", "right") else face
    if face not in FACES:
        raise ValueError(f"face {face!r} is not one of front, rear, side, left, right")
    classes = crush_stiffness_classes()
    if key not in classes:
        raise ValueError(f"stiffness class {key!r} is unknown; known classes: {', '.join(classes)}")
    try:
        return _crush_table()[(key, face)]
    except KeyError:
        raise ValueError(
            f"stiffness class {key!r} has no {face} coefficients in SAE 870045 Table 1, whose "
            "footnote says to pick a category 1 to 6 by wheelbase for it"
        ) from None


@cache
def _pole_table() -> dict[str, PoleStiffnessPrior]:
    table = {}
    for row in _rows("pole_stiffness.csv"):
        table[row["name"]] = PoleStiffnessPrior(
            name=row["name"],
            face=row["face"],
            stiffness=LogNormal(float(row["K_lb_per_ft"]) * POUND_FORCE / FOOT, float(row["sigma_log"])),
            source=row["source"],
            note=row["note"],
        )
    return table


def pole_stiffness_prior(name: str) -> PoleStiffnessPrior:
    """``frontal_rigid_pole``, ``side_rigid_pole`` or ``frontal_rigid_wall`` (seed 000, sec. 5)."""
    table = _pole_table()
    if name not in table:
        raise ValueError(f"pole stiffness {name!r} is unknown; known: {', '.join(sorted(table))}")
    return table[name]


@dataclass(frozen=True)
class BoundedNormal:
    """A normal prior N(mean, sd^2) on a quantity that the search keeps inside [lower, upper] (SI)."""

    mean: float
    sd: float
    lower: float
    upper: float
    source: str


@cache
def _bounded_table(name: str, key: str) -> dict[str, BoundedNormal]:
    return {
        row[key].strip(): BoundedNormal(
            float(row["mean"]), float(row["sd"]), float(row["lower"]), float(row["upper"]), row["source"]
        )
        for row in _rows(name)
    }


def friction_prior(surface: str) -> BoundedNormal:
    """Tire-road friction prior [-] of a surface in ``priors/friction.csv`` (``asphalt_dry``, ...).

    Raises
    ------
    ValueError
        For a surface the file does not list; the message lists those it does.
    """
    table = _bounded_table("friction.csv", "surface")
    if surface not in table:
        raise ValueError(f"surface {surface!r} is unknown; known surfaces: {', '.join(sorted(table))}")
    return table[surface]


def impact_parameter_prior(parameter: str) -> BoundedNormal:
    """Prior of a collision parameter in ``priors/impact.csv`` (``restitution``, ``impulse_ratio_fraction``,
    ``impulse_ratio``, ``impact_offset`` [m], ``wheel_drag``)."""
    table = _bounded_table("impact.csv", "parameter")
    if parameter not in table:
        raise ValueError(f"no prior for {parameter!r}; priors/impact.csv has {', '.join(sorted(table))}")
    return table[parameter]


def yaw_inertia_prior(weight: float, vehicle_class: str | None = None) -> tuple[LogNormal, str]:
    """Yaw inertia prior [kg m^2] from the weight [N] and, optionally, the CRASH3 class.

    With a class (``"crash3:1"`` .. ``"crash3:7"``), I = m k^2 with the class default k^2 (SAE 870045
    Table 2); otherwise k from seed 000's Figure 20 regression on weight (3 ft at 1800 lb to 4.8 ft at
    4500 lb, linear, clamped). Returns the log-normal prior and its source.

    Raises
    ------
    ValueError
        For an unknown class, or a weight that is not positive.
    """
    if not weight > 0.0:
        raise ValueError(f"weight = {weight:g} N: a weight must be positive")
    rows = _rows("yaw_inertia.csv")
    mass = weight / STANDARD_GRAVITY
    if vehicle_class is not None:
        for row in rows:
            if row["kind"] == "class" and row["key"] == vehicle_class.strip().lower():
                k2 = float(row["rsq_in2"]) * INCH**2
                return LogNormal(mass * k2, float(row["sigma_log"])), row["source"]
        known = [row["key"] for row in rows if row["kind"] == "class"]
        raise ValueError(f"class {vehicle_class!r} has no default RSQ; known: {', '.join(known)}")
    low, high = (row for row in rows if row["kind"] == "weight")
    w_lb = weight / POUND_FORCE
    w0, w1 = float(low["weight_lb"]), float(high["weight_lb"])
    t = min(1.0, max(0.0, (w_lb - w0) / (w1 - w0)))
    k = (float(low["k_ft"]) + t * (float(high["k_ft"]) - float(low["k_ft"]))) * FOOT
    return LogNormal(mass * k**2, float(low["sigma_log"])), low["source"]
