"""What a batch worker runs: a chunk of cases of one structure, each to one result row.

A worker is a process (a local process of the batch, or a Dask worker) that solves one case at a
time on one thread. The JAX functions of the solve are compiled once per problem structure and
cached in the process, so every case after the first of a structure reuses that code.

Compile time is measured with JAX's monitoring events: the durations of tracing to a jaxpr
(``/jax/core/compile/jaxpr_trace_duration``), lowering to MLIR
(``/jax/core/compile/jaxpr_to_mlir_module_duration``) and the XLA compilation
(``/jax/core/compile/backend_compile_duration``): the time during which at least one of them ran,
over the process (events that overlap, as the solve's compilations in background threads where the
compilation cache is on, count once); a case's compile time is what that added while it ran
(jitted functions and the eager operations compiled on their first use alike). With more than one
thread solving in one process it would mix the threads' cases.

This module imports only the standard library and :mod:`invrecon.config` (which imports no JAX) at
the top, so that a new worker process can set its thread limits (:func:`limit_threads`) before JAX
starts its backend.
"""

from __future__ import annotations

import math
import os
import platform
import threading
import time
import tomllib
from typing import Any

from invrecon.config import THREADS_VARIABLE, multi_output_fusion_environment, with_flags

SINGLE_THREAD_ENVIRONMENT = {
    "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false",
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    THREADS_VARIABLE: "1",
}
"""The environment of a single-threaded worker: XLA's CPU backend without its Eigen thread pool,
OpenMP, OpenBLAS and MKL on one thread each, and each solve's starts one after the other
(:func:`invrecon.config.solve_threads`). (The ``intra_op_parallelism_threads=1`` often written beside
the XLA flag is no XLA flag: XLA stops reading ``XLA_FLAGS`` at it, so the flags after it are lost.)"""

COMPILE_EVENTS = (
    "/jax/core/compile/jaxpr_trace_duration",
    "/jax/core/compile/jaxpr_to_mlir_module_duration",
    "/jax/core/compile/backend_compile_duration",
)
"""JAX monitoring events whose durations count as compile time."""

_compiling: list[tuple[float, float]] = []
"""The process's compile events as disjoint (start, end) intervals [s, ``time.perf_counter``], in order."""
_compile_lock = threading.Lock()
_listening = False


def limit_threads() -> None:
    """Set :data:`SINGLE_THREAD_ENVIRONMENT` where the process has not set a variable itself, and add
    its XLA flags to those the process has (each unless the process gives it a value of its own).

    XLA reads ``XLA_FLAGS`` when JAX starts its CPU backend (the first computation), so this works
    in a process that has imported JAX but not computed with it yet; OpenMP and OpenBLAS read theirs
    when NumPy loads them, so the ``invrecon batch`` command calls this before it starts any worker,
    whose processes inherit the variables.
    """
    for name, value in SINGLE_THREAD_ENVIRONMENT.items():
        if name == "XLA_FLAGS":
            os.environ[name] = with_flags(os.environ.get(name, ""), value)
        else:
            os.environ.setdefault(name, value)


def prepare_worker() -> None:
    """Set up a worker process: :func:`limit_threads`, and, where JAX's backend has not started yet,
    XLA's multi-output fusion as the ``invrecon batch`` and ``solve`` commands run with it (unless
    :data:`invrecon.config.MULTI_OUTPUT_FUSION_VARIABLE` switches it off). A local worker runs it as
    it starts (the pool's initializer), a Dask worker with each chunk (:func:`solve_chunk_in_worker`);
    where the process already has the settings (inherited from ``invrecon batch``), nothing changes."""
    limit_threads()
    from jax._src import xla_bridge

    if not xla_bridge.backends_are_initialized():
        os.environ.update(multi_output_fusion_environment())


def _on_event(event: str, duration: float, **_: Any) -> None:
    """Add a compile event that has just ended, merged with those it overlaps (each event is
    reported at its end, so the intervals end in order and only the last ones can overlap it)."""
    if event in COMPILE_EVENTS:
        end = time.perf_counter()
        start = end - duration
        with _compile_lock:
            while _compiling and _compiling[-1][1] >= start:
                earlier, later = _compiling.pop()
                start, end = min(start, earlier), max(end, later)
            _compiling.append((start, end))


def compile_seconds() -> float:
    """Compile time [s] of this process so far, from the time the first chunk started."""
    global _listening
    with _compile_lock:
        if not _listening:
            import jax.monitoring

            jax.monitoring.register_event_duration_secs_listener(_on_event)
            _listening = True
        return sum(end - start for start, end in _compiling)


def solve_chunk(chunk: list[dict[str, Any]], method: str) -> list[dict[str, Any]]:
    """Solve each case of ``chunk`` with ``method``; one result row each, in order.

    Parameters
    ----------
    chunk : cases of one structure, each ``{"key", "sha256", "text", "structure"}``.
    method : ``optax``, ``casadi`` or ``crash3`` (:func:`invrecon.inverse.solve_problem`).

    Returns
    -------
    Rows of :data:`invrecon.batch.results.COLUMNS`. A case that cannot be read, built or solved
    gives a row with status ``failed`` and the error's message; nothing a case does stops the chunk.
    """
    limit_threads()
    import invrecon.inverse  # noqa: F401  (imported before the first case is timed)

    worker = f"{platform.node()}:{os.getpid()}"
    rows = _crash3_rows(chunk) if method == "crash3" else [_solved_row(item, method) for item in chunk]
    for row in rows:
        row["worker"] = worker
    return rows


def solve_chunk_in_worker(chunk: list[dict[str, Any]], method: str) -> list[dict[str, Any]]:
    """:func:`solve_chunk` in a worker process set up first (:func:`prepare_worker`): the task a Dask
    worker runs."""
    prepare_worker()
    return solve_chunk(chunk, method)


def _solved_row(item: dict[str, Any], method: str) -> dict[str, Any]:
    """One case read, built and solved, or its error row; with its wall and compile time."""
    from invrecon.inverse import solve_problem

    start, compiled = time.perf_counter(), compile_seconds()
    try:
        case, problem = _built(item)
        row = _row(item, case, problem, solve_problem(problem, method))
    except Exception as err:  # a bad case is a row, whatever went wrong in it
        row = error_row(item, method, _message(err))
    row["wall_time_s"] = time.perf_counter() - start
    row["compile_time_s"] = compile_seconds() - compiled
    return row


def _crash3_rows(chunk: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The chunk's cases read and built one by one, then their crash3 estimates together
    (:func:`invrecon.inverse.crash3_results`: the trajectory options of all of them in one loop,
    which gives each case's own estimate in less time). A row's time is its own reading and building
    plus an equal share of the estimates' time after compilation; the compilation, if any, counts for
    the first case, as it would one case at a time. Should the estimates together raise, each case is
    solved alone, so that only a case that fails by itself is a failed row."""
    from invrecon.inverse import crash3_results

    rows: list[dict[str, Any] | None] = [None] * len(chunk)
    built, times = [], []
    for k, item in enumerate(chunk):
        start, compiled = time.perf_counter(), compile_seconds()
        try:
            built.append((k, *_built(item)))
        except Exception as err:  # a bad case is a row, whatever went wrong in it
            rows[k] = error_row(item, "crash3", _message(err))
        times.append((time.perf_counter() - start, compile_seconds() - compiled))
    start, compiled = time.perf_counter(), compile_seconds()
    try:
        results = crash3_results([problem for _, _, problem in built])
    except Exception:
        return [_solved_row(item, "crash3") for item in chunk]
    compiling = compile_seconds() - compiled
    share = (time.perf_counter() - start - compiling) / max(len(built), 1)
    for n, ((k, case, problem), result) in enumerate(zip(built, results, strict=True)):
        try:
            if isinstance(result, Exception):
                raise result
            rows[k] = _row(chunk[k], case, problem, result)
        except Exception as err:  # a bad case is a row, whatever went wrong in it
            rows[k] = error_row(chunk[k], "crash3", _message(err))
        first = compiling if n == 0 else 0.0
        times[k] = (times[k][0] + share + first, times[k][1] + first)
    for row, (wall, compiled) in zip(rows, times, strict=True):
        row["wall_time_s"], row["compile_time_s"] = wall, compiled
    return rows


def error_row(item: dict[str, Any], method: str, message: str) -> dict[str, Any]:
    """The row of a case that failed: its file, hash, the message; no estimate."""
    return {
        "case": item["key"],
        "sha256": item["sha256"],
        "status": "failed",
        "message": message,
        "method": method,
        "structure": item.get("structure", ""),
        "wall_time_s": 0.0,
        "compile_time_s": 0.0,
    }


def _message(err: Exception) -> str:
    from invrecon.case import CaseError

    if isinstance(err, CaseError):
        return "; ".join(err.messages)
    if isinstance(err, ValueError):
        return str(err)
    return f"{type(err).__name__}: {err}"


def _built(item: dict[str, Any]):
    """The case and its problem (the heavy imports happen here, in the worker)."""
    from invrecon.case import parse_case
    from invrecon.inverse import build_problem

    case = parse_case(tomllib.loads(item["text"]), item["key"])
    return case, build_problem(case)


def _row(item: dict[str, Any], case, problem, result) -> dict[str, Any]:
    """The result row of a solved case: its estimate, and the truth where the case records it."""
    try:
        truth = [float(v) for v in problem.truth()]
    except ValueError:
        truth = None
    true_speed = {}
    if truth is not None:
        for index, unknown in enumerate(problem.unknowns):
            if unknown.kind == "speed":
                true_speed[problem.vehicle_ids[unknown.vehicle]] = truth[index]
    row = {
        "case": item["key"],
        "sha256": item["sha256"],
        "status": "solved" if result.converged else "not_converged",
        "message": result.message,
        "method": result.method,
        "name": case.name,
        "objective": result.objective if math.isfinite(result.objective) else None,
        "fit_ok": result.fit_ok,
        "iterations": result.iterations,
        "warnings": "; ".join(result.warnings),
        "structure": item.get("structure", ""),
    }
    for number, vid in enumerate(problem.vehicle_ids, start=1):
        prefix = f"vehicle_{number}"
        row[f"{prefix}_id"] = vid
        # A fixed partner ([[objects]]: a barrier, a pole) has no estimate.
        speed = result.vehicles[vid].impact_speed if vid in result.vehicles else None
        value, lo, hi = (None, None, None) if speed is None else (speed.value, speed.lo, speed.hi)
        row[f"{prefix}_impact_speed_mps"] = _finite(value)
        row[f"{prefix}_impact_speed_lo_mps"] = _finite(lo)
        row[f"{prefix}_impact_speed_hi_mps"] = _finite(hi)
        row[f"{prefix}_true_impact_speed_mps"] = true_speed.get(vid)
    return row


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)
