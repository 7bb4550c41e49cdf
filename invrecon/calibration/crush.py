"""Crush coefficients fitted to full-width fixed rigid-barrier tests (read by :mod:`invrecon.data.nhtsa`).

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

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from invrecon.config import enable_float64
from invrecon.data.nhtsa import BarrierTest
from invrecon.models import crush
from invrecon.models.geometry import safe_sqrt
from invrecon.units import KILOMETRE_PER_HOUR, MPH
from invrecon.validation import validate_forced_intercept, validate_restitution

DEFAULT_FORCED_B0 = 5.0 * MPH
"""Seed 001: a delta-V intercept "near 5 MPH, at which no residual damage occurs" [m/s]."""


class CrushFitError(ValueError):
    """Tests or options that a crush-coefficient fit cannot use; the message names the option."""


def _line_model(theta: jnp.ndarray, mean_crush: jnp.ndarray, variance: jnp.ndarray):
    b0, b1 = theta[0], theta[1]
    return safe_sqrt((b0 + b1 * mean_crush) ** 2 + b1**2 * variance)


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
    enable_float64()
    label = vehicle or (tests[0].vehicle if tests else "(no tests)")
    free = intercept == "free"
    w = _checked_weights(tests, intercept, b0, weights, restitution, label)
    x, variance, y, test_mass, ref_width = _standardised(tests, w)
    if free and np.ptp(x[w > 0]) < 1e-3:
        raise CrushFitError(
            f"--intercept free: the tests of {label} all have the same crush "
            f"({1000 * x[0]:.0f} mm); a slope cannot be fitted. Use --intercept forced."
        )
    theta, closed, normal, rss, last_step = gauss_newton_line(
        jnp.asarray(x), jnp.asarray(variance), jnp.asarray(y), jnp.asarray(w), b0, free=free
    )
    if not float(last_step) < 1e-8:
        raise CrushFitError(f"{label}: the Gauss-Newton fit did not converge (step {last_step})")
    if float(theta[1]) <= 0:
        raise CrushFitError(
            f"{label}: the fitted slope b1 = {float(theta[1]):.3g} 1/s is not positive (speed does "
            "not grow with crush in these tests)"
        )
    cov_b = np.asarray(line_covariance(normal, rss, len(tests), free))
    A, B, G, stderr, cov_ab, corr = _coefficients_with_errors(theta, cov_b, test_mass, ref_width)
    residuals = y - np.asarray(_line_model(theta, jnp.asarray(x), jnp.asarray(variance)))
    return CrushFit(
        vehicle=label,
        test_numbers=tuple(t.test_no for t in tests),
        intercept=intercept,
        b0=float(theta[0]),
        b1=float(theta[1]),
        A=A,
        B=B,
        G=G,
        stderr=stderr,
        cov_ab=cov_ab,
        corr_ab=corr,
        covariance_b=cov_b,
        test_mass=test_mass,
        width=ref_width,
        dof=len(tests) - (2 if free else 1),
        mean_crush=x,
        corrected_speed=y,
        residuals=residuals,
        closed_form=(float(closed[0]), float(closed[1])),
        restitution=restitution,
        warnings=_data_warnings(tests, free, y, label) + _intercept_warnings(float(theta[0]), A, label),
    )


def _checked_weights(tests, intercept: str, b0: float, weights, restitution: float, label: str) -> np.ndarray:
    """The relative weights of the tests, after refusing options the fit cannot use."""
    n = len(tests)
    if intercept not in ("free", "forced"):
        raise CrushFitError(f"--intercept {intercept!r}: choose free or forced")
    if n == 0:
        raise CrushFitError(f"{label}: no usable tests")
    if intercept == "free" and n < 2:
        raise CrushFitError(
            f"--intercept free: {label} has 1 usable test (test {tests[0].test_no}); a free "
            "intercept needs tests at two or more crush levels. Use --intercept forced, which "
            "seed 001 warns is unreliable from a single test."
        )
    if intercept == "forced":
        try:
            validate_forced_intercept(b0)
        except ValueError as err:
            raise CrushFitError(f"--b0 = {b0:.4g} m/s: {err}") from None
    try:
        validate_restitution(restitution)
    except ValueError as err:
        raise CrushFitError(f"--restitution = {restitution}: {err}") from None
    if weights is None:
        return np.ones(n)
    w = np.asarray(weights, dtype=float)
    if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not np.any(w > 0):
        raise CrushFitError(
            f"weights: {w.size} values for {n} tests; they must be finite, >= 0, and not all 0"
        )
    return w


def _standardised(tests, w: np.ndarray):
    """Mean crush x [m], its variance [m^2], the speeds y [m/s] corrected to the standard test mass
    [kg] and width [m] (the weighted means), and those two."""
    mass = np.array([t.mass for t in tests])
    width = np.array([t.damage_width for t in tests])
    speed = np.array([t.energy_speed for t in tests])
    stats = np.array([profile_statistics(t.depths, t.damage_width) for t in tests])
    test_mass = float(np.average(mass, weights=w))
    ref_width = float(np.average(width, weights=w))
    y = speed * np.sqrt(mass * ref_width / (test_mass * width))
    return stats[:, 0], stats[:, 1], y, test_mass, ref_width


def _data_warnings(tests, free: bool, y: np.ndarray, label: str) -> tuple[str, ...]:
    """What the tests cannot support: one test with a forced intercept, an exact two-test line, or a
    free intercept extrapolated far below a narrow band of speeds."""
    n = len(tests)
    warnings = []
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
    return tuple(warnings)


def _intercept_warnings(b0: float, A: float, label: str) -> tuple[str, ...]:
    """A free intercept below zero: the line gives a negative A, which no CRASH3 face has."""
    if b0 >= 0:
        return ()
    return (
        f"{label}: the free intercept b0 = {b0 / MPH:.2f} mph is negative, so A = {A:.4g} N/m is "
        "negative; a crush case refuses such an A (consider --intercept forced)",
    )


def _coefficients_with_errors(theta, cov_b: np.ndarray, test_mass: float, width: float):
    """A, B, G (seed 001, eqs. 12 to 14) with their standard errors, cov(A, B) and corr(A, B) by the
    delta method; the errors are None where the fit has no residual degrees of freedom."""

    def coefficients(t):
        return jnp.stack(crush.coefficients_from_campbell(t[0], t[1], test_mass, width))

    values = np.asarray(coefficients(theta))
    jac = np.asarray(jax.jacfwd(coefficients)(theta))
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
    return float(values[0]), float(values[1]), float(values[2]), stderr, cov_ab, corr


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
