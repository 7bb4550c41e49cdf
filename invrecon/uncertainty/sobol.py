"""Sobol' sensitivity indices: the first-order and total indices of each output, by Saltelli's scheme.

A model Y = f(X_1, ..., X_k) of independent inputs has the variance decomposition of Sobol' [1],
V(Y) = sum_i V_i + sum_{i<j} V_ij + ... + V_12...k. The **first-order index** of input i is the share
of the variance that X_i explains alone, and the **total index** the share of every term that
contains X_i (its interactions included):

    S_i = V(E(Y | X_i)) / V(Y),        S_Ti = E(V(Y | X_~i)) / V(Y) = 1 - V(E(Y | X_~i)) / V(Y),

X_~i being every input but X_i. S_i <= S_Ti; S_Ti - S_i is what the interactions of X_i add, and an
input whose S_Ti is zero can be fixed anywhere in its range without changing Y.

**Estimators** (Saltelli et al. 2010 [2], Table 2 (b) and (f); the total index is Jansen's [3]).
Two matrices A and B of N rows each hold independent draws of the k inputs; A_B^(i) is A with its
column i taken from B. With f(.) the model evaluated row by row and V the variance of f(A) and f(B)
together,

    V_i  ~ (1 / N)  sum_j f(B)_j (f(A_B^(i))_j - f(A)_j),         (Table 2 (b) in [2])
    V_Ti ~ (1 / 2N) sum_j (f(A)_j - f(A_B^(i))_j)^2,              (Table 2 (f) in [2])

and S_i = V_i / V, S_Ti = V_Ti / V: N (k + 2) model evaluations in all. A and B are the two halves of
a scrambled Sobol' sequence of dimension 2k (SALib ``SALib.sample.sobol.sample``, second-order terms
off), whose first N points are balanced when N is a power of 2 [4]; the estimates and their
confidence intervals are SALib's ``SALib.analyze.sobol.analyze``: the half-width of an interval is
z_(1+c)/2 times the standard deviation of the index over bootstrap resamples of the N rows (100
resamples, c = 0.95). The bootstrap treats the rows as independent draws, so for a smooth model the
quasi-random estimates are usually closer to the truth than their intervals say.

:func:`sobol_indices` does this for any batched model; :func:`spin_out_sobol` for a case's spin-out
over its factors' ranges (see :mod:`invrecon.uncertainty.factors`): each value factor uniform between
its low and high level, evaluated on the straight line in the coded factors of
:func:`invrecon.uncertainty.spin_out.linear_inputs`, in bounded-memory chunks by
:func:`invrecon.uncertainty.monte_carlo.propagate`, as :func:`invrecon.uncertainty.monte_carlo.spin_out_sweep`
does. A table factor (present or absent) has no continuous range: it stays as in the case and is
reported as left out.

References
----------
.. [1] I. M. Sobol', "Global sensitivity indices for nonlinear mathematical models and their Monte
   Carlo estimates", Mathematics and Computers in Simulation 55 (2001) 271-280,
   doi:10.1016/S0378-4754(00)00270-6.
.. [2] A. Saltelli, P. Annoni, I. Azzini, F. Campolongo, M. Ratto, S. Tarantola, "Variance based
   sensitivity analysis of model output. Design and estimator for the total sensitivity index",
   Computer Physics Communications 181 (2010) 259-270, doi:10.1016/j.cpc.2009.09.018.
.. [3] M. J. W. Jansen, "Analysis of variance designs for model output", Computer Physics
   Communications 117 (1999) 35-43, doi:10.1016/S0010-4655(98)00154-4.
.. [4] A. B. Owen, "On dropping the first Sobol' point", arXiv:2008.08051 (2020).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
from SALib.analyze import sobol as salib_analyze
from SALib.sample import sobol as salib_sample

from invrecon.case import Case
from invrecon.uncertainty.monte_carlo import DEFAULT_CHUNK, coded_spin_outs, propagate

MIN_BASE_SAMPLES = 16
"""The smallest base sample N: fewer rows leave the bootstrap confidence intervals meaningless."""

CONFIDENCE = 0.95
"""The level of the confidence intervals of the indices."""

RESAMPLES = 100
"""Bootstrap resamples of the N rows behind each confidence interval."""


@dataclasses.dataclass(frozen=True)
class SobolIndices:
    """First-order and total Sobol' indices of each output to each input (dimensionless).

    Attributes
    ----------
    inputs, outputs : the names of the inputs and outputs.
    first_order, total_order : S_i and S_Ti, ``[output][input]``.
    first_order_conf, total_order_conf : the half-widths of their confidence intervals at
        ``confidence``, ``[output][input]``.
    base_samples : N, the rows of each of the matrices A and B.
    evaluations : the model evaluations, N (k + 2).
    confidence : the level of the intervals.
    """

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    first_order: dict[str, dict[str, float]]
    first_order_conf: dict[str, dict[str, float]]
    total_order: dict[str, dict[str, float]]
    total_order_conf: dict[str, dict[str, float]]
    base_samples: int
    evaluations: int
    confidence: float

    def ranked(self, output: str) -> list[str]:
        """The inputs by their total index for ``output``, largest first."""
        totals = self.total_order[output]
        return sorted(self.inputs, key=lambda name: -totals[name])


def check_base_samples(base_samples: int, option: str = "base_samples") -> int:
    """``base_samples`` when it is a power of 2 of at least :data:`MIN_BASE_SAMPLES`.

    Raises
    ------
    ValueError
        Otherwise, naming ``option``, the value and the rule.
    """
    if isinstance(base_samples, bool) or not isinstance(base_samples, int | np.integer):
        raise ValueError(f"{option} = {base_samples!r}: the base sample is a whole number, a power of 2")
    n = int(base_samples)
    if n < MIN_BASE_SAMPLES or n & (n - 1):
        suggestion = max(MIN_BASE_SAMPLES, 1 << max(n - 1, 1).bit_length())
        raise ValueError(
            f"{option} = {n} is not a power of 2 of at least {MIN_BASE_SAMPLES} (try {suggestion}): "
            "Saltelli's scheme takes the first N points of a Sobol' sequence, which are balanced only "
            "when N is a power of 2"
        )
    return n


def _checked_bounds(bounds: Sequence[Sequence[float]], names: Sequence[str]) -> np.ndarray:
    bounds = np.asarray(bounds, dtype=float)
    if bounds.ndim != 2 or bounds.shape[1] != 2 or bounds.shape[0] < 1:
        raise ValueError(f"bounds: one (low, high) pair per input is needed, not shape {bounds.shape}")
    if len(names) != bounds.shape[0]:
        raise ValueError(f"inputs: {len(names)} names for {bounds.shape[0]} pairs of bounds")
    for name, (low, high) in zip(names, bounds, strict=True):
        if not (np.isfinite(low) and np.isfinite(high) and low < high):
            raise ValueError(f"bounds of {name} = ({low}, {high}): a uniform range needs finite low < high")
    return bounds


def saltelli_sample(
    bounds: Sequence[Sequence[float]],
    base_samples: int,
    seed: int = 0,
    inputs: Sequence[str] | None = None,
) -> np.ndarray:
    """The rows A, A_B^(1), ..., A_B^(k), B of each of N base points (SALib's order), uniform within
    ``bounds``, shape (N (k + 2), k).

    Raises
    ------
    ValueError
        For bad bounds or a base sample that is not a power of 2 of at least 16.
    """
    names = list(inputs) if inputs is not None else [f"x{i + 1}" for i in range(len(bounds))]
    bounds = _checked_bounds(bounds, names)
    n = check_base_samples(base_samples)
    problem = {"num_vars": len(names), "names": names, "bounds": bounds.tolist()}
    return salib_sample.sample(problem, n, calc_second_order=False, scramble=True, seed=seed)


def analyse_sobol(
    values: np.ndarray,
    inputs: Sequence[str],
    outputs: Sequence[str],
    seed: int = 0,
    confidence: float = CONFIDENCE,
    resamples: int = RESAMPLES,
) -> SobolIndices:
    """The Sobol' indices of the outputs ``values`` (shape (N (k + 2), outputs)) of the rows of
    :func:`saltelli_sample`.

    Parameters
    ----------
    values : the outputs of each row, in the rows' order (one column per output, or a vector).
    inputs, outputs : the names of the k inputs (the columns of the sample) and of the outputs.
    seed : the seed of the bootstrap resamples.
    confidence : the level of the intervals.
    resamples : the bootstrap resamples behind each interval.

    Raises
    ------
    ValueError
        When the shapes disagree, an output is not finite, or an output does not vary (its indices
        would be 0 / 0).
    """
    names = list(inputs)
    k = len(names)
    values = np.asarray(values, dtype=float)
    if values.ndim == 1:
        values = values[:, None]
    if values.ndim != 2 or values.shape[1] != len(outputs) or values.shape[0] % (k + 2):
        raise ValueError(
            f"values: shape {values.shape}; N (k + 2) = N x {k + 2} rows and {len(outputs)} outputs expected"
        )
    base_samples = values.shape[0] // (k + 2)
    check_base_samples(base_samples)
    problem = {"num_vars": k, "names": names}
    rng = np.random.default_rng(seed)
    found: dict[str, dict[str, dict[str, float]]] = {key: {} for key in ("S1", "S1_conf", "ST", "ST_conf")}
    for j, output in enumerate(outputs):
        column = values[:, j]
        if not np.all(np.isfinite(column)):
            raise ValueError(f"output {output}: {int((~np.isfinite(column)).sum())} values are not finite")
        if np.ptp(column) == 0.0:
            raise ValueError(
                f"output {output} = {column[0]} at every sample: with no variance its Sobol' indices are "
                "undefined"
            )
        result = salib_analyze.analyze(
            problem,
            column,
            calc_second_order=False,
            num_resamples=resamples,
            conf_level=confidence,
            seed=rng,
        )
        for key in found:
            found[key][output] = {name: float(v) for name, v in zip(names, result[key], strict=True)}
    return SobolIndices(
        inputs=tuple(names),
        outputs=tuple(outputs),
        first_order=found["S1"],
        first_order_conf=found["S1_conf"],
        total_order=found["ST"],
        total_order_conf=found["ST_conf"],
        base_samples=base_samples,
        evaluations=values.shape[0],
        confidence=confidence,
    )


def sobol_indices(
    batched: Callable[[np.ndarray], np.ndarray],
    bounds: Sequence[Sequence[float]],
    base_samples: int,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    seed: int = 0,
    chunk: int = DEFAULT_CHUNK,
    progress: Callable[[int], None] | None = None,
) -> SobolIndices:
    """First-order and total Sobol' indices of a batched model over independent uniform inputs.

    Parameters
    ----------
    batched : maps an array (chunk, k) of inputs to one (chunk, outputs) or (chunk,), typically
        ``jax.jit(jax.vmap(model))``; called with ``chunk`` rows at a time (see
        :func:`invrecon.uncertainty.monte_carlo.propagate`).
    bounds : each input's (low, high) [its unit].
    base_samples : N, a power of 2 of at least 16; the model is evaluated N (k + 2) times.
    inputs, outputs : names; ``x1, x2, ...`` and ``y1, y2, ...`` when None.
    seed : the seed of the scrambling of the Sobol' sequence and of the bootstrap.
    chunk : rows evaluated at once.
    progress : called with the rows done after each chunk.

    Raises
    ------
    ValueError
        For bad bounds, a base sample that is not a power of 2 of at least 16, or an output that is
        not finite or does not vary.

    Examples
    --------
    The Ishigami function, whose indices are known (S_1 = 0.314, S_T1 = 0.558):

    >>> import numpy as np
    >>> def ishigami(x):
    ...     return np.sin(x[:, 0]) + 7 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])
    >>> found = sobol_indices(ishigami, [(-np.pi, np.pi)] * 3, 4096)
    >>> print(f"{found.first_order['y1']['x1']:.3f} {found.total_order['y1']['x1']:.3f}")
    0.316 0.557
    """
    names = list(inputs) if inputs is not None else [f"x{i + 1}" for i in range(len(bounds))]
    rows = saltelli_sample(bounds, base_samples, seed, names)
    values = propagate(batched, rows, chunk, progress)
    if values.ndim == 1:
        values = values[:, None]
    labels = list(outputs) if outputs is not None else [f"y{j + 1}" for j in range(values.shape[1])]
    return analyse_sobol(values, names, labels, seed)


@dataclasses.dataclass(frozen=True)
class SpinOutSobol:
    """The Sobol' indices of a case's spin-out over its factors' ranges (coded -1 to +1).

    Attributes
    ----------
    vehicle_id : the simulated vehicle.
    indices : the indices of each response (:data:`invrecon.uncertainty.spin_out.RESPONSES`) to each
        sampled factor.
    left_out : the table factors, kept as in the case.
    stopped : whether each evaluation came to rest before the time limit, shape (evaluations,).
    seed : the seed of the Sobol' sequence and the bootstrap.
    """

    vehicle_id: str
    indices: SobolIndices
    left_out: tuple[str, ...]
    stopped: np.ndarray
    seed: int


def spin_out_sobol(
    case: Case,
    factors: Sequence,
    base_samples: int,
    seed: int = 0,
    vehicle_id: str | None = None,
    chunk: int = DEFAULT_CHUNK,
    progress: Callable[[int], None] | None = None,
    devices: Sequence | None = None,
    workers: int | None = None,
) -> SpinOutSobol:
    """Sobol' indices of a case's spin-out responses, each value factor uniform over its range.

    The coded level of each value factor is uniform on [-1, +1] (its low to its high level); the
    inputs of a draw are the straight line of :func:`invrecon.uncertainty.spin_out.linear_inputs`
    at the draw's coded levels (exact for fields that enter the model pytrees linearly, as every value
    factor of the seed study does), simulated to rest by the compiled batch
    :func:`invrecon.uncertainty.spin_out.coded_responses`, ``chunk`` draws at a time over ``devices``
    and ``workers`` threads (:func:`invrecon.uncertainty.monte_carlo.coded_spin_outs`). Table
    factors stay as in the case.

    Raises
    ------
    ValueError
        For a base sample that is not a power of 2 of at least 16, no value factor, a field the case
        lacks, or a response that does not vary.
    """
    base_samples = check_base_samples(base_samples)
    from invrecon.uncertainty.spin_out import RESPONSES

    factors = list(factors)
    sampled = [f for f in factors if not f.is_table]
    left_out = tuple(f.name for f in factors if f.is_table)
    if not sampled:
        raise ValueError(f"factors: {list(left_out)} are all tables; Sobol' indices need a value factor")
    names = [f.name for f in sampled]
    rows = saltelli_sample([(-1.0, 1.0)] * len(sampled), base_samples, seed, names)
    index, results = coded_spin_outs(case, sampled, rows, vehicle_id, chunk, progress, devices, workers)
    indices = analyse_sobol(results[:, : len(RESPONSES)], names, RESPONSES, seed)
    return SpinOutSobol(
        vehicle_id=case.vehicles[index].id,
        indices=indices,
        left_out=left_out,
        stopped=results[:, len(RESPONSES)] > 0.5,
        seed=seed,
    )
