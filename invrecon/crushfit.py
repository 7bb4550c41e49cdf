"""Crush coefficients from full-width fixed rigid-barrier tests: reading the tests and fitting them.

The fit is Campbell's line of barrier speed against residual crush (seed 001, eqs. 9 to 14),
written on the energy basis that CRASH3 uses so that tests of different masses and damage widths can
be combined (seed 001: "crush corrections for variations in test weights are required when multiple
data points are used"). For a test of mass M_i, speed v_i and damage width L_i, the speed corrected
to the standard test mass M_s and width L_s is

.. math:: y_i = v_i \\sqrt{\\frac{M_i L_s}{M_s L_i}}

(the same energy per unit width, 1/2 M v^2 / L). With G = A^2/(2B), the exact CRASH3 energy of a
piecewise-linear profile with mean crush c_i and within-profile variance s_i^2 gives

.. math:: y_i = \\sqrt{(b_0 + b_1 c_i)^2 + b_1^2 s_i^2}

which is Campbell's line b0 + b1 c for a uniform profile. The parameters (b0, b1), or b1 alone for a
forced intercept, are fitted by Gauss-Newton in JAX, started from (and cross-checked against) the
closed-form linear least squares of y on c. Standard errors come from the residual variance and
the Gauss-Newton normal matrix; A, B, G follow by eqs. 12 to 14, their covariance by the delta
method.
"""

from __future__ import annotations

import csv
import datetime as dt
import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import invrecon  # noqa: F401  (float64)
from invrecon.models import crush
from invrecon.units import MPH

MILLIMETRE = 1e-3
"""One millimetre [m]."""
KILOMETRE_PER_HOUR = 1000.0 / 3600.0
"""One km/h [m/s]."""

DEFAULT_FORCED_B0 = 5.0 * MPH
"""Seed 001: a delta-V intercept "near 5 MPH, at which no residual damage occurs" [m/s]."""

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


class CrushFitError(ValueError):
    """Input that a crush-coefficient fit cannot use; the message names the field."""


# --------------------------------------------------------------------------------------------
# Reading the NHTSA export
# --------------------------------------------------------------------------------------------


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
    """A row not used, and why."""

    test_no: int | None
    line: int
    reason: str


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
        raise CrushFitError(f"{column} = {text!r} is not a number") from None
    if not math.isfinite(value):
        raise CrushFitError(f"{column} = {text!r} is not finite")
    return value


def _profile(row: dict[str, str]) -> tuple[float, ...]:
    """Depths [m] from c1_mm..c6_mm: trailing zeros or blanks mean fewer points (README)."""
    values = [_number(row, f"c{i}_mm") for i in range(1, 7)]
    present = [v is not None and v != 0.0 for v in values]
    if not any(present):
        raise CrushFitError("c1_mm..c6_mm: no crush recorded")
    count = max(i for i, p in enumerate(present) if p) + 1
    for i in range(count):
        value = values[i]
        if value is None:
            raise CrushFitError(f"c{i + 1}_mm is blank inside a {count}-point profile")
        if value < 0:
            raise CrushFitError(f"c{i + 1}_mm = {value:g}: negative crush (a sign-flipped record)")
        if value * MILLIMETRE > MAX_CRUSH:
            raise CrushFitError(
                f"c{i + 1}_mm = {value:g}: more than {MAX_CRUSH * 1000:.0f} mm of residual crush "
                "is not a credible barrier-test record"
            )
    if count not in crush.PROFILE_POINT_COUNTS:
        raise CrushFitError(
            f"c1_mm..c{count}_mm: {count} crush points (the rest 0 or blank); CRASH3 profiles have "
            "2, 4 or 6 equally spaced depths"
        )
    return tuple(v * MILLIMETRE for v in values[:count])


def _widths(row: dict[str, str]) -> tuple[float, list[str]]:
    vehicle_width = _number(row, "vehicle_width_mm")
    damage_width = _number(row, "damage_width_mm")
    if vehicle_width is not None and vehicle_width <= 0:
        vehicle_width = None
    notes = []
    if damage_width is None or damage_width == 0:
        if vehicle_width is None:
            raise CrushFitError("damage_width_mm and vehicle_width_mm: neither is recorded")
        notes.append("damage_width_mm not recorded: the vehicle width stands in")
        damage_width = vehicle_width
    if damage_width < MIN_DAMAGE_WIDTH / MILLIMETRE:
        raise CrushFitError(
            f"damage_width_mm = {damage_width:g}: narrower than {MIN_DAMAGE_WIDTH * 1000:.0f} mm "
            "is not a full-width barrier test"
        )
    if damage_width > MAX_DAMAGE_WIDTH / MILLIMETRE:
        raise CrushFitError(
            f"damage_width_mm = {damage_width:g}: wider than {MAX_DAMAGE_WIDTH * 1000:.0f} mm "
            "(a placeholder value)"
        )
    if vehicle_width is not None and damage_width > DAMAGE_WIDTH_TOLERANCE * vehicle_width:
        raise CrushFitError(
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


def read_barrier_tests(path: str | Path) -> TestSet:
    """Read a full-width rigid-barrier test export (NHTSA Vehicle Crash Test Database columns).

    Lines starting with ``#`` are comments. The columns used are ``test_no`` (optional),
    ``test_date`` (optional), ``make, model, model_year, mass_kg, speed_kmh, vehicle_width_mm,
    damage_width_mm, c1_mm .. c6_mm``. Rows that cannot be used are returned with the reason
    (negative, blank-gapped, implausible or missing crush; a depth count other than 2, 4, 6; missing
    or placeholder widths; a missing mass or speed). Repeated impacts on one vehicle (consecutive
    tests of the same make, model, year and mass within a day) carry cumulative crush: each later
    test's energy is the sum of the series so far (``energy_speed`` = root of the mass-weighted sum
    of squared speeds), and a series with a missing test is cut at the gap.

    Raises
    ------
    CrushFitError
        When the file cannot be read or lacks a required column.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as err:
        raise CrushFitError(f"{path}: cannot be read ({err.strerror or err})") from None
    numbered = [(i + 1, line) for i, line in enumerate(lines) if line.strip() and line[0] != "#"]
    if not numbered:
        raise CrushFitError(f"{path}: no header line and no data")
    reader = csv.DictReader([line for _, line in numbered])
    missing = [c for c in REQUIRED_COLUMNS if c not in (reader.fieldnames or [])]
    if missing:
        raise CrushFitError(f"{path}: missing column(s) {', '.join(missing)}")
    rows = [_parse_row(line, raw) for (line, _), raw in zip(numbered[1:], reader, strict=True)]
    series = _find_series(rows)
    tests, rejected = [], []
    in_series = {id(r): s for s in series for r in s}
    for row in rows:
        try:
            if row.problem:
                raise CrushFitError(row.problem)
            tests.append(_build_test(row, in_series.get(id(row))))
        except CrushFitError as err:
            rejected.append(RejectedRow(row.test_no, row.line, str(err)))
    return TestSet(tests, rejected, [tuple(r.test_no for r in s) for s in series])


def _parse_row(line: int, raw: dict[str, str]) -> _Row:
    test_no = None
    text = (raw.get("test_no") or "").strip()
    if text.isdigit():
        test_no = int(text)
    try:
        date = dt.date.fromisoformat((raw.get("test_date") or "").strip())
    except ValueError:
        date = None
    row = _Row(line, test_no, raw, date, None, None)
    try:
        row.mass = _number(raw, "mass_kg")
        row.speed = _number(raw, "speed_kmh")
        if row.mass is None or row.mass <= 0:
            raise CrushFitError(f"mass_kg = {raw.get('mass_kg')!r}: a positive test mass is needed")
        if row.speed is None or row.speed <= 0:
            raise CrushFitError(f"speed_kmh = {raw.get('speed_kmh')!r}: a positive impact speed is needed")
        row.speed *= KILOMETRE_PER_HOUR
    except CrushFitError as err:
        row.problem = str(err)
    return row


def _identity(row: _Row) -> tuple[str, ...]:
    names = tuple(row.raw.get(c, "").strip().upper() for c in ("make", "model", "model_year"))
    return (*names, (row.raw.get("mass_kg") or "").strip())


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
                raise CrushFitError(
                    f"cumulative crush: test(s) {gap} of the repeated impacts "
                    f"{numbers[0]}-{numbers[-1]} on this vehicle are not in the file, so the "
                    "cumulative energy is unknown"
                )
        for r in earlier:
            if r.speed is None or r.mass is None:
                raise CrushFitError(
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


# --------------------------------------------------------------------------------------------
# The fit
# --------------------------------------------------------------------------------------------


def _line_model(theta: jnp.ndarray, mean_crush: jnp.ndarray, variance: jnp.ndarray):
    b0, b1 = theta[0], theta[1]
    squared = (b0 + b1 * mean_crush) ** 2 + b1**2 * variance
    positive = squared > 1e-300
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, squared, 1.0)), 0.0)


def _closed_form(x, y, w, free: bool, b0):
    """Weighted linear least squares of y on x: (b0, b1) free, or b1 with b0 given."""
    if free:
        sw = jnp.sum(w)
        xm, ym = jnp.sum(w * x) / sw, jnp.sum(w * y) / sw
        b1 = jnp.sum(w * (x - xm) * (y - ym)) / jnp.sum(w * (x - xm) ** 2)
        return jnp.stack([ym - b1 * xm, b1])
    b1 = jnp.sum(w * x * (y - b0)) / jnp.sum(w * x**2)
    return jnp.stack([jnp.asarray(b0, dtype=float), b1])


@partial(jax.jit, static_argnames=("free", "iterations"))
def gauss_newton_line(x, variance, y, w, b0_forced, free: bool = True, iterations: int = 12):
    """Fit y = sqrt((b0 + b1 x)^2 + b1^2 s^2) by weighted Gauss-Newton (JAX; jit and vmap).

    Parameters
    ----------
    x : array (n,)
        Mean residual crush of each test [m].
    variance : array (n,)
        Within-profile variance of the crush s^2 [m^2] (0 for a uniform profile).
    y : array (n,)
        Speed corrected to the standard mass and width [m/s].
    w : array (n,)
        Relative weights [-].
    b0_forced : array
        The intercept used when ``free`` is False [m/s].
    free : bool
        Fit the intercept (static).
    iterations : int
        Gauss-Newton steps (static); the model is nearly linear, so a few suffice.

    Returns
    -------
    theta : array (2,)
        (b0, b1) [m/s, 1/s].
    closed : array (2,)
        The closed-form linear least squares of y on x (the uniform-crush model).
    normal : array (2, 2)
        J^T W J at the solution.
    rss : array
        Weighted residual sum of squares [m^2/s^2].
    last_step : array
        Size of the last Gauss-Newton step, relative to |theta| [-].
    """
    closed = _closed_form(x, y, w, free, b0_forced)

    def jacobian(theta):
        return jax.jacfwd(_line_model)(theta, x, variance)

    def step(theta, _):
        r = y - _line_model(theta, x, variance)
        J = jacobian(theta)
        if free:
            normal = J.T @ (w[:, None] * J)
            delta = jnp.linalg.solve(normal, J.T @ (w * r))
        else:
            delta = jnp.stack([0.0, jnp.sum(w * J[:, 1] * r) / jnp.sum(w * J[:, 1] ** 2)])
        return theta + delta, jnp.linalg.norm(delta) / jnp.maximum(jnp.linalg.norm(theta), 1e-12)

    theta, steps = jax.lax.scan(step, closed, None, length=iterations)
    J = jacobian(theta)
    if not free:
        J = J.at[:, 0].set(0.0)
    normal = J.T @ (w[:, None] * J)
    r = y - _line_model(theta, x, variance)
    return theta, closed, normal, jnp.sum(w * r**2), steps[-1]


def line_covariance(normal, rss, n: int, free: bool):
    """Covariance of (b0, b1): s^2 (J^T W J)^-1 with s^2 = RSS / (n - p); NaN without dof."""
    p = 2 if free else 1
    dof = n - p
    sigma2 = rss / dof if dof > 0 else jnp.nan
    if free:
        return sigma2 * jnp.linalg.inv(normal)
    return jnp.zeros((2, 2)).at[1, 1].set(sigma2 / normal[1, 1])


@dataclass(frozen=True)
class CrushFit:
    """Fitted crush coefficients of one vehicle group (SI)."""

    vehicle: str
    test_numbers: tuple[int, ...]
    intercept: str
    b0: float
    b1: float
    A: float
    B: float
    G: float
    stderr: dict[str, float | None]
    cov_ab: float | None
    corr_ab: float | None
    covariance_b: np.ndarray
    test_mass: float
    width: float
    dof: int
    mean_crush: np.ndarray
    corrected_speed: np.ndarray
    residuals: np.ndarray
    closed_form: tuple[float, float]
    restitution: float = 0.0
    warnings: tuple[str, ...] = ()

    @property
    def tests(self) -> int:
        """Number of tests fitted."""
        return len(self.test_numbers)


def profile_statistics(depths: Sequence[float], width: float) -> tuple[float, float]:
    """Mean crush alpha/L [m] and within-profile variance 2 beta/L - (alpha/L)^2 [m^2], exact."""
    d = jnp.asarray(depths, dtype=float)
    mean = float(crush.profile_area(d, width)) / width
    mean_square = 2.0 * float(crush.profile_first_moment(d, width)) / width
    return mean, max(mean_square - mean**2, 0.0)


def fit_crush_coefficients(
    tests: Sequence[BarrierTest],
    *,
    intercept: str = "free",
    b0: float = DEFAULT_FORCED_B0,
    weights: Sequence[float] | None = None,
    restitution: float = 0.0,
    vehicle: str | None = None,
) -> CrushFit:
    """Fit Campbell's b0, b1 and CRASH3's A, B, G to full-width rigid-barrier tests.

    Parameters
    ----------
    tests
        The tests of one vehicle (:class:`BarrierTest`); ``energy_speed`` is the fitted speed.
    intercept : {"free", "forced"}
        Fit b0, or force it to ``b0`` (seed 001 recommends a forced intercept when no low-speed
        tests exist, "Forced Intercepts").
    b0
        The forced intercept [m/s]; default 5 mph.
    weights
        Relative weights, one per test (default equal).
    restitution
        Coefficient of restitution of the tests, e [-]: the fit is on the energy basis (the
        approach-period delta-V, i.e. the EES); the total delta-V line is (1 + e) times it.
    vehicle
        Label for messages; default that of the first test.

    Returns
    -------
    CrushFit

    Raises
    ------
    CrushFitError
        A free intercept from one test, tests all at one crush, bad weights or restitution.
    """
    label = vehicle or (tests[0].vehicle if tests else "(no tests)")
    n = len(tests)
    if intercept not in ("free", "forced"):
        raise CrushFitError(f"--intercept {intercept!r}: choose free or forced")
    if n == 0:
        raise CrushFitError(f"{label}: no usable tests")
    free = intercept == "free"
    warnings: list[str] = []
    if free and n < 2:
        raise CrushFitError(
            f"--intercept free: {label} has 1 usable test (test {tests[0].test_no}); a free "
            "intercept needs tests at two or more crush levels. Use --intercept forced, which "
            "seed 001 warns is unreliable from a single test."
        )
    if not free and not (math.isfinite(b0) and b0 >= 0):
        raise CrushFitError(f"--b0 = {b0} m/s: the forced intercept must be finite and >= 0")
    if not (math.isfinite(restitution) and 0.0 <= restitution <= 1.0):
        raise CrushFitError(f"--restitution = {restitution}: must lie in [0, 1]")
    if weights is None:
        w = np.ones(n)
    else:
        w = np.asarray(weights, dtype=float)
        if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not np.any(w > 0):
            raise CrushFitError(
                f"weights: {w.size} values for {n} tests; they must be finite, >= 0, and not all 0"
            )
    mass = np.array([t.mass for t in tests])
    width = np.array([t.damage_width for t in tests])
    speed = np.array([t.energy_speed for t in tests])
    stats = np.array([profile_statistics(t.depths, t.damage_width) for t in tests])
    x, variance = stats[:, 0], stats[:, 1]
    test_mass = float(np.average(mass, weights=w))
    ref_width = float(np.average(width, weights=w))
    y = speed * np.sqrt(mass * ref_width / (test_mass * width))
    if free and np.ptp(x[w > 0]) < 1e-3:
        raise CrushFitError(
            f"--intercept free: the tests of {label} all have the same crush "
            f"({1000 * x[0]:.0f} mm); a slope cannot be fitted. Use --intercept forced."
        )
    if not free and n == 1:
        warnings.append(
            f"{label}: a forced intercept with one test (test {tests[0].test_no}); seed 001 calls "
            "a single test with a forced intercept 'a highly unreliable basis for a linear fit', "
            "and no standard error can be estimated"
        )
    if free and n == 2:
        warnings.append(f"{label}: two tests fix the line exactly; no standard errors")
    if free and n > 2 and np.max(y) < 1.25 * np.min(y):
        warnings.append(
            f"{label}: all tests lie between {np.min(y) / KILOMETRE_PER_HOUR:.0f} and "
            f"{np.max(y) / KILOMETRE_PER_HOUR:.0f} km/h; a free intercept extrapolates far below "
            "the data (seed 001, Figure 18); consider --intercept forced"
        )
    theta, closed, normal, rss, last_step = gauss_newton_line(
        jnp.asarray(x), jnp.asarray(variance), jnp.asarray(y), jnp.asarray(w), b0, free=free
    )
    if not float(last_step) < 1e-8:
        raise CrushFitError(f"{label}: the Gauss-Newton fit did not converge (step {last_step})")
    cov_b = np.asarray(line_covariance(normal, rss, n, free))
    fitted_b0, fitted_b1 = float(theta[0]), float(theta[1])
    if fitted_b1 <= 0:
        raise CrushFitError(
            f"{label}: the fitted slope b1 = {fitted_b1:.3g} 1/s is not positive (speed does not "
            "grow with crush in these tests)"
        )
    coefficients = jnp.stack(crush.coefficients_from_campbell(theta[0], theta[1], test_mass, ref_width))
    jac = np.asarray(
        jax.jacfwd(lambda t: jnp.stack(crush.coefficients_from_campbell(t[0], t[1], test_mass, ref_width)))(
            theta
        )
    )
    cov_abg = jac @ cov_b @ jac.T
    has_dof = bool(np.all(np.isfinite(cov_b)))

    def se(value: float) -> float | None:
        return float(math.sqrt(max(value, 0.0))) if has_dof else None

    stderr = {
        "b0_mps": se(cov_b[0, 0]),
        "b1_per_s": se(cov_b[1, 1]),
        "A_N_per_m": se(cov_abg[0, 0]),
        "B_N_per_m2": se(cov_abg[1, 1]),
        "G_N": se(cov_abg[2, 2]),
    }
    cov_ab = float(cov_abg[0, 1]) if has_dof else None
    corr = None
    if has_dof and cov_abg[0, 0] > 0 and cov_abg[1, 1] > 0:
        corr = float(cov_abg[0, 1] / math.sqrt(cov_abg[0, 0] * cov_abg[1, 1]))
    residuals = y - np.asarray(_line_model(theta, jnp.asarray(x), jnp.asarray(variance)))
    return CrushFit(
        vehicle=label,
        test_numbers=tuple(t.test_no for t in tests),
        intercept=intercept,
        b0=fitted_b0,
        b1=fitted_b1,
        A=float(coefficients[0]),
        B=float(coefficients[1]),
        G=float(coefficients[2]),
        stderr=stderr,
        cov_ab=cov_ab,
        corr_ab=corr,
        covariance_b=cov_b,
        test_mass=test_mass,
        width=ref_width,
        dof=n - (2 if free else 1),
        mean_crush=x,
        corrected_speed=y,
        residuals=residuals,
        closed_form=(float(closed[0]), float(closed[1])),
        restitution=restitution,
        warnings=tuple(warnings),
    )


def fit_to_json(fit: CrushFit) -> dict:
    """The ``--json`` record of one fit (keys carry their units)."""
    record = {
        "vehicle": fit.vehicle,
        "tests": fit.tests,
        "test_numbers": list(fit.test_numbers),
        "intercept": fit.intercept,
        "b0_mps": fit.b0,
        "b1_per_s": fit.b1,
        "A_N_per_m": fit.A,
        "B_N_per_m2": fit.B,
        "G_N": fit.G,
        "stderr": fit.stderr,
        "cov_AB": fit.cov_ab,
        "corr_AB": fit.corr_ab,
        "test_mass_kg": fit.test_mass,
        "width_m": fit.width,
        "dof": fit.dof,
        "residuals_mps": [float(r) for r in fit.residuals],
        "mean_crush_m": [float(c) for c in fit.mean_crush],
        "corrected_speed_mps": [float(v) for v in fit.corrected_speed],
        "closed_form": {"b0_mps": fit.closed_form[0], "b1_per_s": fit.closed_form[1]},
        "warnings": list(fit.warnings),
    }
    if fit.restitution > 0:
        scale = 1.0 + fit.restitution
        record["restitution"] = fit.restitution
        record["delta_v_line"] = {"b0_mps": scale * fit.b0, "b1_per_s": scale * fit.b1}
    return record


def plot_crush_fits(fits: Sequence[CrushFit], path: str | Path) -> None:
    """Delta-V against mean residual crush with the fitted line and its 95% band (seed 001, Fig. 18).

    One panel per fit: the tests' speeds corrected to the standard mass and width, the line
    b0 + b1 C, and the 95% confidence band of the line from the covariance of (b0, b1) with a
    Student-t quantile (none when the fit has no residual degrees of freedom).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy.stats import t as student_t

    count = len(fits)
    cols = min(count, 3)
    rows = math.ceil(count / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 4 * rows), squeeze=False)
    for ax, fit in zip(axes.flat, fits, strict=False):
        top = 1.15 * max(float(np.max(fit.mean_crush)), 0.05)
        c = np.linspace(0.0, top, 200)
        line = fit.b0 + fit.b1 * c
        kmh, mm = KILOMETRE_PER_HOUR, MILLIMETRE
        ax.plot(fit.mean_crush / mm, fit.corrected_speed / kmh, "o", label="tests")
        ax.plot(c / mm, line / kmh, "-", label=f"{fit.intercept} intercept")
        if fit.dof > 0 and np.all(np.isfinite(fit.covariance_b)):
            design = np.stack([np.ones_like(c), c], axis=1)
            half = student_t.ppf(0.975, fit.dof) * np.sqrt(
                np.einsum("ij,jk,ik->i", design, fit.covariance_b, design)
            )
            ax.fill_between(c / mm, (line - half) / kmh, (line + half) / kmh, alpha=0.25,
                            label="95% band")  # fmt: skip
        ax.set_xlim(0.0, top / mm)
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel("mean residual crush [mm]")
        ax.set_ylabel(f"barrier speed at {fit.test_mass:.0f} kg [km/h]")
        ax.set_title(fit.vehicle, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[count:]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
