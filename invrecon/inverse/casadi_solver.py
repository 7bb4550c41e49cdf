"""Solver of the inverse problem: IPOPT (CasADi) on the JAX objective, with JAX's exact gradient.

The physics exists once: a :class:`casadi.Callback` evaluates the objective
``0.5 * sum(r(theta)^2)`` of :func:`invrecon.inverse.problem.residuals` by calling the compiled JAX
function, and its Jacobian (the gradient row ``(J^T r)^T``) is a second callback that reads the same
JAX evaluation. The residuals and their forward-mode Jacobian
(:func:`invrecon.inverse.solvers.residuals_and_jacobian`) are computed together and kept for the last
point, so that the objective and the gradient at one point cost one evaluation. IPOPT's "exact"
Hessian is the Gauss-Newton ``J^T J`` from the same evaluation (a third callback, the gradient's
Jacobian): no second derivatives through the trajectory, and IPOPT's steps are then
Levenberg-Marquardt's model steps. A limited-memory (L-BFGS) Hessian needs 70 iterations on the
intersection case and stalled, from the crash3 start, in a shallow neighbouring minimum whose kinks (the
trajectories' fixed steps, with the stop at the end of a step) its line search could not pass.

As in :func:`invrecon.inverse.solvers.least_squares`, the search runs on the scaled unknowns
``z = theta / scale`` (one unit = the unknown's typical uncertainty), inside the scaled bounds.

References
----------
A. Waechter and L. T. Biegler (2006), "On the implementation of an interior-point filter line-search
algorithm for large-scale nonlinear programming", Math. Program. 106, 25-57 (IPOPT);
J. A. E. Andersson et al. (2019), "CasADi: a software framework for nonlinear optimization and
optimal control", Math. Prog. Comp. 11, 1-36.
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import casadi
import jax
import numpy as np

from invrecon.inverse.export_cache import exported_call
from invrecon.inverse.problem import Problem, residuals
from invrecon.inverse.solvers import residuals_and_jacobian

MAX_ITERATIONS = 200
"""IPOPT iterations at most."""

TOLERANCE = 1e-6
"""IPOPT's ``tol``: the scaled optimality error (largest gradient component in the scaled unknowns,
about the step in prior standard deviations, since the scaled curvature is at least of order 1)."""

ACCEPTABLE_TOLERANCE = 1e-4
"""IPOPT's ``acceptable_tol``: converged 'to an acceptable level' when reached for several iterations."""


class CasadiResult(NamedTuple):
    """Result of :func:`solve_casadi`: the fields of :class:`~invrecon.inverse.solvers.LeastSquaresResult`
    (same names and meanings), with IPOPT's return status and callback count.

    Attributes
    ----------
    theta : [SI] the unknowns at the optimum.
    objective : [-] 0.5 * sum(r^2) there.
    residuals : [-] the weighted residuals there.
    jacobian : [1/SI] d r / d theta there.
    iterations : IPOPT iterations (``stats()['iter_count']``).
    evaluations : residual-and-Jacobian evaluations of the JAX model (each a forward pass plus one
        tangent per unknown), the final one at the optimum included.
    converged : IPOPT's ``success`` (``Solve_Succeeded`` or ``Solved_To_Acceptable_Level``).
    return_status : IPOPT's return status.
    residual_evaluations : evaluations of the residuals alone (line-search trial points).
    callback_calls : calls of the objective and gradient callbacks by IPOPT (cached ones included).
    """

    theta: np.ndarray
    objective: float
    residuals: np.ndarray
    jacobian: np.ndarray
    iterations: int
    evaluations: int
    converged: bool
    return_status: str
    residual_evaluations: int
    callback_calls: int


@partial(jax.jit, static_argnums=0)
def _scaled_residuals(structure, known, evidence, z, scale):
    """r at the scaled unknowns z (compiled once per problem structure)."""
    return residuals(structure, known, evidence, z * scale)


@partial(jax.jit, static_argnums=0)
def _scaled_residuals_and_jacobian(structure, known, evidence, z, scale):
    """r and dr/dz at the scaled unknowns z (compiled once per problem structure)."""
    return residuals_and_jacobian(lambda x: residuals(structure, known, evidence, x * scale), z)


def model_calls(problem: Problem, start) -> tuple[tuple, tuple]:
    """The two compiled functions :func:`solve_casadi` calls, as
    :func:`invrecon.inverse.export_cache.prefetch` takes them (the residuals and Jacobian first, the
    larger), at the scaled ``start``."""
    fixed = (problem.known, problem.evidence, np.asarray(start, dtype=float) / problem.scale, problem.scale)
    static = (problem.structure,)
    return (_scaled_residuals_and_jacobian, static, fixed), (_scaled_residuals, static, fixed)


class _Model:
    """The JAX residuals (and Jacobian) of a problem at the scaled unknowns, cached for the last point.

    The objective alone needs only r (a line-search trial point, about 1/20 of the cost of r and J);
    the gradient needs (r, J), computed together and kept, so a point whose objective and gradient
    are both asked for costs one residual-and-Jacobian evaluation (plus the cheap r before it). Both
    go through exported artefacts where the compilation cache is on
    (:func:`invrecon.inverse.export_cache.exported_call`), so that a warm process does not trace them.
    """

    def __init__(self, problem: Problem):
        self._static = (problem.structure,)
        self._fixed = (problem.known, problem.evidence)
        self._scale = problem.scale
        self._z_r: np.ndarray | None = None
        self._z_J: np.ndarray | None = None
        self.residual_evaluations = 0
        self.evaluations = 0
        self.callback_calls = 0

    def residuals(self, z: np.ndarray) -> np.ndarray:
        """r at z; a JAX residual evaluation unless z is the last point."""
        if self._z_r is None or not np.array_equal(z, self._z_r):
            if self._z_J is not None and np.array_equal(z, self._z_J):
                return self._r_J
            self._r = np.asarray(exported_call(_scaled_residuals, self._static, *self._fixed, z, self._scale))
            self._z_r = np.array(z, copy=True)
            self.residual_evaluations += 1
        return self._r

    def __call__(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(r, dr/dz) at z; one JAX residual-and-Jacobian evaluation unless z is the last point."""
        if self._z_J is None or not np.array_equal(z, self._z_J):
            r, J = exported_call(_scaled_residuals_and_jacobian, self._static, *self._fixed, z, self._scale)
            self._r_J, self._J = np.asarray(r), np.asarray(J)
            self._z_J = np.array(z, copy=True)
            self.evaluations += 1
        return self._r_J, self._J


class _Gradient(casadi.Callback):
    """d f / d z as a row (1, n): CasADi's Jacobian of :class:`_Objective`, inputs (z, f)."""

    def __init__(self, model: _Model, size: int):
        casadi.Callback.__init__(self)
        self._model, self._size = model, size
        self._hessians: list[_GaussNewtonHessian] = []
        self.construct("invrecon_gradient", {})

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return casadi.Sparsity.dense(self._size, 1) if i == 0 else casadi.Sparsity.dense(1, 1)

    def get_sparsity_out(self, i):
        return casadi.Sparsity.dense(1, self._size)

    def eval(self, arg):
        self._model.callback_calls += 1
        r, J = self._model(np.asarray(arg[0]).ravel())
        return [casadi.DM(J.T @ r).T]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        hessian = _GaussNewtonHessian(self._model, self._size)
        self._hessians.append(hessian)
        return hessian


class _GaussNewtonHessian(casadi.Callback):
    """The Hessian of f as IPOPT's exact Hessian: J^T J (Gauss-Newton), inputs (z, f, g).

    CasADi's Jacobian of :class:`_Gradient`: d g / d z, and d g / d f = 0.
    """

    def __init__(self, model: _Model, size: int):
        casadi.Callback.__init__(self)
        self._model, self._size = model, size
        self.construct("invrecon_gauss_newton", {})

    def get_n_in(self):
        return 3

    def get_n_out(self):
        return 2

    def get_sparsity_in(self, i):
        shapes = [(self._size, 1), (1, 1), (1, self._size)]
        return casadi.Sparsity.dense(*shapes[i])

    def get_sparsity_out(self, i):
        return casadi.Sparsity.dense(self._size, self._size) if i == 0 else casadi.Sparsity(self._size, 1)

    def eval(self, arg):
        self._model.callback_calls += 1
        _, J = self._model(np.asarray(arg[0]).ravel())
        return [casadi.DM(J.T @ J), casadi.DM(self._size, 1)]


class _Objective(casadi.Callback):
    """f(z) = 0.5 |r(z scale)|^2 from the JAX model, with an exact Jacobian (:class:`_Gradient`)."""

    def __init__(self, model: _Model, size: int):
        casadi.Callback.__init__(self)
        self._model, self._size = model, size
        self._gradients: list[_Gradient] = []
        self.construct("invrecon_objective", {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return casadi.Sparsity.dense(self._size, 1)

    def get_sparsity_out(self, i):
        return casadi.Sparsity.dense(1, 1)

    def eval(self, arg):
        self._model.callback_calls += 1
        r = self._model.residuals(np.asarray(arg[0]).ravel())
        return [casadi.DM(0.5 * float(r @ r))]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        # CasADi may ask more than once and holds only the Function, not the Python object that
        # evaluates it: keep every one alive as long as this callback.
        gradient = _Gradient(self._model, self._size)
        self._gradients.append(gradient)
        return gradient


def ipopt_options(max_iterations: int = MAX_ITERATIONS) -> dict:
    """The options :func:`solve_casadi` gives ``casadi.nlpsol(..., "ipopt", options)``."""
    return {
        "print_time": False,
        "ipopt": {
            "print_level": 0,
            "sb": "yes",
            "hessian_approximation": "exact",
            "tol": TOLERANCE,
            "acceptable_tol": ACCEPTABLE_TOLERANCE,
            "max_iter": int(max_iterations),
        },
    }


def solve_casadi(problem: Problem, start, max_iterations: int | None = None) -> CasadiResult:
    """Minimise 0.5 |r(theta)|^2 inside the problem's bounds with IPOPT (CasADi), exact JAX gradient.

    Parameters
    ----------
    problem : the inverse problem (:func:`invrecon.inverse.build_problem`).
    start : [SI] the starting unknowns (clipped to the bounds).
    max_iterations : IPOPT iterations at most (``max_iter``); default :data:`MAX_ITERATIONS`.

    Returns
    -------
    :class:`CasadiResult`: the optimum, with the residuals and Jacobian evaluated there, IPOPT's
    iteration count and return status, and the evaluation counts.

    Notes
    -----
    IPOPT solves :math:`\\min_z \\tfrac12 |r(z s)|^2` subject to :math:`l/s \\le z \\le u/s` (``s`` =
    ``problem.scale``) with the gradient :math:`J^T r`, ``J = dr/dz`` from JAX in forward mode, and an
    the Gauss-Newton Hessian :math:`J^T J` as IPOPT's exact one (``hessian_approximation = exact``).
    """
    scale = np.asarray(problem.scale, dtype=float)
    lower = np.asarray(problem.lower, dtype=float) / scale
    upper = np.asarray(problem.upper, dtype=float) / scale
    z0 = np.clip(np.asarray(start, dtype=float) / scale, lower, upper)
    size = z0.shape[0]
    model = _Model(problem)
    objective = _Objective(model, size)
    z = casadi.MX.sym("z", size)
    solver = casadi.nlpsol(
        "invrecon_ipopt",
        "ipopt",
        {"x": z, "f": objective(z)},
        ipopt_options(MAX_ITERATIONS if max_iterations is None else max_iterations),
    )
    solution = solver(x0=z0, lbx=lower, ubx=upper)
    stats = solver.stats()
    z_opt = np.clip(np.asarray(solution["x"]).ravel(), lower, upper)
    calls = model.callback_calls
    r, J = model(z_opt)
    return CasadiResult(
        theta=z_opt * scale,
        objective=0.5 * float(r @ r),
        residuals=r,
        jacobian=J / scale[None, :],
        iterations=int(stats.get("iter_count", 0)),
        evaluations=model.evaluations,
        converged=bool(stats.get("success", False)),
        return_status=str(stats.get("return_status", "unknown")),
        residual_evaluations=model.residual_evaluations,
        callback_calls=calls,
    )
