"""Monte Carlo propagation of input uncertainty through a forward model, in bounded-memory chunks.

Inputs are drawn as a Gaussian copula: z ~ N(0, R) with R the correlation matrix (z = L u, L the
Cholesky factor of R, u standard normal), then each input is ``mean + sd z`` (normal) or
``median exp(sigma_log z)`` (log-normal). The draws are pushed through a batched model chunk by
chunk (the last chunk padded to the same shape, so the model compiles once), and each output is
summarised by its mean, standard deviation and 2.5 % and 97.5 % quantiles.

:func:`spin_out_sweep` does this for a case's spin-out, the inputs given as factors (see
:mod:`invrecon.uncertainty.factors`): each factor's low and high levels are read as its 95 % range,
mean +- 2 sd about the case's value for a normal factor, median exp(+-2 sigma_log) for a log-normal
one (sd = (high - low) / 4, sigma_log = ln(high / low) / 4).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from invrecon.case import Case

DEFAULT_CHUNK = 1024
"""Samples propagated at once: bounds the memory of a batch."""


ROUNDING = 1e-12
"""How far beyond 1 an entry of a correlation matrix may lie by rounding: one computed as
cov / (sd sd^T) from a covariance has diagonal entries of 1 + 2e-16."""


def sample_inputs(
    rng: np.random.Generator,
    samples: int,
    centre: Sequence[float],
    spread: Sequence[float],
    lognormal: Sequence[bool] | None = None,
    correlation: np.ndarray | None = None,
) -> np.ndarray:
    """Draws of correlated normal and log-normal inputs, shape (samples, inputs).

    Parameters
    ----------
    rng : the random generator.
    samples : the number of draws.
    centre : each input's mean (normal) or median (log-normal; a negative median samples the
        magnitude and keeps the sign).
    spread : each input's standard deviation (normal) or sigma of its logarithm (log-normal).
    lognormal : which inputs are log-normal; none when None.
    correlation : the correlation matrix R of the underlying normals; independent when None.

    Raises
    ------
    ValueError
        When the shapes differ, a spread is negative, or R is not a positive definite correlation
        matrix.
    """
    centre = np.asarray(centre, dtype=float)
    spread = np.asarray(spread, dtype=float)
    d = centre.size
    lognormal = np.zeros(d, bool) if lognormal is None else np.asarray(lognormal, dtype=bool)
    if spread.shape != (d,) or lognormal.shape != (d,):
        raise ValueError(f"centre, spread and lognormal must have one value per input ({d})")
    if np.any(spread < 0.0):
        raise ValueError(f"spread = {spread.tolist()}: standard deviations cannot be negative")
    correlation = np.eye(d) if correlation is None else np.asarray(correlation, dtype=float)
    if correlation.shape != (d, d) or not np.allclose(correlation, correlation.T):
        raise ValueError(f"correlation: a symmetric {d} x {d} matrix is needed")
    if not np.allclose(np.diag(correlation), 1.0) or np.any(np.abs(correlation) > 1.0 + ROUNDING):
        raise ValueError("correlation: the diagonal must be 1 and every entry within [-1, 1]")
    try:
        factor = np.linalg.cholesky(correlation)
    except np.linalg.LinAlgError:
        raise ValueError("correlation: the matrix is not positive definite") from None
    z = rng.standard_normal((samples, d)) @ factor.T
    normal = centre + spread * z
    magnitude = np.abs(centre) * np.exp(np.where(lognormal, spread, 0.0) * z)
    return np.where(lognormal, np.sign(centre) * magnitude, normal)


def propagate(
    batched: Callable[[np.ndarray], np.ndarray],
    inputs: np.ndarray,
    chunk: int = DEFAULT_CHUNK,
    progress: Callable[[int], None] | None = None,
    workers: int = 1,
) -> np.ndarray:
    """The outputs of ``batched`` for every row of ``inputs``, ``chunk`` rows at a time.

    ``batched`` maps an array (chunk, inputs) to one of (chunk, outputs), typically
    ``jax.jit(jax.vmap(model))``; every call has the same shape (the last chunk padded with
    copies of its last row, dropped afterwards; so is a sample smaller than a chunk), so it compiles
    once. ``workers`` threads share the chunks (a CPU runs a compiled call on its calling thread, so
    one thread per core uses them all). ``progress`` is called with the number of rows done after
    each chunk, in order.
    """
    inputs = np.asarray(inputs)
    n = inputs.shape[0]
    if n == 0:
        raise ValueError("propagate: no samples")
    if chunk < 1:
        raise ValueError(f"propagate: chunk = {chunk}; at least one sample a chunk")
    if workers < 1:
        raise ValueError(f"propagate: workers = {workers}; at least one")

    def run(start: int) -> np.ndarray:
        piece = inputs[start : start + chunk]
        kept = piece.shape[0]
        if kept < chunk:
            piece = np.concatenate([piece, np.repeat(piece[-1:], chunk - kept, axis=0)])
        return np.asarray(batched(piece))[:kept]

    starts = range(0, n, chunk)
    pieces = []
    with ThreadPoolExecutor(max_workers=min(workers, len(starts))) as pool:
        for start, piece in zip(starts, pool.map(run, starts), strict=True):
            pieces.append(piece)
            if progress is not None:
                progress(start + piece.shape[0])
    return np.concatenate(pieces)


def summarise(values: np.ndarray) -> dict[str, float]:
    """Mean, standard deviation (n - 1), and the 2.5 % and 97.5 % quantiles of a sample."""
    values = np.asarray(values, dtype=float)
    q025, q975 = np.quantile(values, [0.025, 0.975])
    return {
        "mean": float(values.mean()),
        "sd": float(values.std(ddof=1)),
        "q025": float(q025),
        "q975": float(q975),
    }


def correlation_matrix(names: Sequence[str], pairs: Mapping[str, float]) -> np.ndarray:
    """The correlation matrix of ``names`` from ``{"a:b": rho}`` (unnamed pairs independent)."""
    index = {name: i for i, name in enumerate(names)}
    matrix = np.eye(len(names))
    for pair, rho in pairs.items():
        parts = pair.split(":")
        if len(parts) != 2 or parts[0] == parts[1] or any(p not in index for p in parts):
            raise ValueError(f'correlations.{pair!r}: name two different factors as "a:b" (of {list(names)})')
        if not -1.0 < float(rho) < 1.0:
            raise ValueError(f"correlations.{pair} = {rho} is outside (-1, 1)")
        i, j = index[parts[0]], index[parts[1]]
        matrix[i, j] = matrix[j, i] = float(rho)
    return matrix


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A Monte Carlo sweep of a spin-out (outputs in m, m, deg).

    Attributes
    ----------
    vehicle_id : the simulated vehicle.
    factors : the sampled factors, in the order of the columns of ``inputs``.
    inputs : the draws in SI units, shape (samples, factors).
    outputs : each response at each draw, shape (samples,).
    stopped : whether each draw came to rest before the time limit.
    seed : the seed of the draws.
    """

    vehicle_id: str
    factors: tuple[str, ...]
    inputs: np.ndarray
    outputs: dict[str, np.ndarray]
    stopped: np.ndarray
    seed: int

    @property
    def samples(self) -> int:
        """The number of draws."""
        return self.inputs.shape[0]

    def summary(self) -> dict[str, dict[str, float]]:
        """:func:`summarise` of each output."""
        return {name: summarise(values) for name, values in self.outputs.items()}


def spin_out_sweep(
    case: Case,
    factors: Sequence,
    samples: int,
    seed: int = 0,
    correlations: Mapping[str, float] | None = None,
    vehicle_id: str | None = None,
    chunk: int = DEFAULT_CHUNK,
    progress: Callable[[int], None] | None = None,
    devices: Sequence | None = None,
    workers: int | None = None,
) -> Sweep:
    """Monte Carlo of a case's spin-out over the factors' ranges, read as 95 % ranges.

    The inputs of a draw are the straight line of :func:`invrecon.uncertainty.spin_out.linear_inputs`
    at the draw's coded levels: exact for the fields that enter the model pytrees linearly (every
    factor of the seed study but the aerodynamics table, which cannot be sampled). Each chunk is
    split over ``devices`` and the chunks shared among ``workers`` threads (:func:`coded_spin_outs`).

    Raises
    ------
    ValueError
        For a table factor, a log-normal factor whose levels do not have one sign, a bad correlation,
        or a field the case lacks.
    """
    from invrecon.uncertainty.factors import case_data, si_levels
    from invrecon.uncertainty.spin_out import RESPONSES

    if samples < 2:
        raise ValueError(f"samples = {samples}: a sweep needs at least 2")
    factors = list(factors)
    for factor in factors:
        if factor.is_table:
            raise ValueError(f"factors.{factor.name}: a table (present or absent) cannot be sampled")
    base = case_data(case)
    levels = np.array([si_levels(base, f) for f in factors])
    low, high, value = levels.T
    lognormal = np.array([f.distribution == "lognormal" for f in factors])
    for factor, lo, hi, v, log in zip(factors, low, high, value, lognormal, strict=True):
        if log and not (lo * hi > 0.0 and lo * v > 0.0):
            raise ValueError(
                f"factors.{factor.name}: a log-normal factor needs low, high and the case's value of one sign"
            )
    with np.errstate(divide="ignore", invalid="ignore"):
        log_spread = np.abs(np.log(np.abs(high) / np.abs(low))) / 4.0
    spread = np.where(lognormal, log_spread, np.abs(high - low) / 4.0)
    correlation = correlation_matrix([f.name for f in factors], correlations or {})
    rng = np.random.default_rng(seed)
    draws = sample_inputs(rng, samples, value, spread, lognormal, correlation)
    coded = (2.0 * draws - low - high) / (high - low)

    index, results = coded_spin_outs(case, factors, coded, vehicle_id, chunk, progress, devices, workers)
    return Sweep(
        vehicle_id=case.vehicles[index].id,
        factors=tuple(f.name for f in factors),
        inputs=draws,
        outputs={name: results[:, j] for j, name in enumerate(RESPONSES)},
        stopped=results[:, len(RESPONSES)] > 0.5,
        seed=seed,
    )


def coded_spin_outs(
    case: Case,
    factors: Sequence,
    coded: np.ndarray,
    vehicle_id: str | None = None,
    chunk: int = DEFAULT_CHUNK,
    progress: Callable[[int], None] | None = None,
    devices: Sequence | None = None,
    workers: int | None = None,
) -> tuple[int, np.ndarray]:
    """The spin-out responses at each row of coded factor levels (the straight line of
    :func:`invrecon.uncertainty.spin_out.linear_inputs`), with whether each stopped.

    Each chunk is split over ``devices`` (all of JAX's devices when None; on a CPU host, one device
    per core with ``XLA_FLAGS=--xla_force_host_platform_device_count=N`` set before JAX starts), and
    the chunks are shared among ``workers`` threads (when None: one per core where there is one
    device, else one). Returns the vehicle's index in the case and an array (rows, responses + 1),
    the last column 1 where the spin-out stopped.
    """
    import jax
    import jax.numpy as jnp
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    from invrecon.config import enable_float64
    from invrecon.uncertainty.spin_out import coded_responses, linear_inputs, vehicle_index
    from invrecon.workflows.inputs import settings_from_case

    enable_float64()
    index = vehicle_index(case, vehicle_id)
    settings = settings_from_case(case)
    nominal_inputs, slopes, coded0 = linear_inputs(case, factors, index)

    devices = list(jax.devices() if devices is None else devices)
    sharding = NamedSharding(Mesh(np.array(devices), ("samples",)), PartitionSpec("samples"))
    chunk = -(-min(chunk, coded.shape[0]) // len(devices)) * len(devices)

    def batched(x):
        x = jax.device_put(jnp.asarray(x), sharding)
        values, stopped = coded_responses(x, coded0, nominal_inputs, slopes, settings=settings)
        return jnp.concatenate([values, stopped[:, None].astype(values.dtype)], axis=1)

    if workers is None:
        workers = (os.cpu_count() or 1) if len(devices) == 1 else 1
    return index, propagate(batched, coded, chunk, progress, workers)
