"""Running a batch: cases grouped by structure, chunks to workers, parts written as chunks finish.

The process that runs the batch reads every case file (its hash and :func:`structure_key`), groups
the cases by structure key, splits each group into chunks and hands the chunks to the workers:

- local processes (:class:`concurrent.futures.ProcessPoolExecutor`, spawned, each on one thread with
  XLA's multi-output fusion: :func:`invrecon.batch.worker.prepare_worker`), by default one per CPU core;
- a Dask distributed cluster, when a scheduler address is given (``distributed.Client``; each worker
  set up the same way with its first chunk, :func:`invrecon.batch.worker.solve_chunk_in_worker`);
- this process itself, with ``workers = 0`` (no pool: for debugging and profiling).

A worker compiles the solve once per structure and keeps the code for every later case of that
structure. A group is split into chunks of ``ceil(cases / workers)`` cases, at most
:data:`CHUNK_CASES` (:data:`CRASH3_CHUNK_CASES` for crash3), largest groups first: a structure
with few cases goes whole to one worker (one compilation), one with many cases to all of them (one
compilation on each). Each finished chunk is written at once as a part of the results
(:mod:`invrecon.batch.results`).
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from invrecon.batch.cases import BatchInputError, CaseFile, find_case_files
from invrecon.batch.results import part_files, read_results, remove_temporary_files, write_part
from invrecon.batch.worker import error_row, prepare_worker, solve_chunk, solve_chunk_in_worker

CHUNK_CASES = 8
"""Cases at most in one chunk (one task of a worker, one part of the results): small enough that
the parts follow the progress and an interrupted batch loses little work, large enough that a
task's overhead (a few milliseconds) stays below 1 % of its cases' cost."""

CRASH3_CHUNK_CASES = 32
"""Cases at most in one chunk of ``--method crash3``: the trajectory options of a chunk's cases run
as one loop (:data:`invrecon.inverse.crash3.OPTION_CASES`, the same number), which costs a case less
the more cases it holds; a chunk of 32 crash3 cases is still under a second of work."""

POOL_RESTARTS = 2
"""Times the local pool is started again after a worker process died (a crash in compiled code, the
memory exhausted); the chunks still pending then are tried again, and after the last restart become
error rows."""

METHODS = ("optax", "casadi", "crash3")
"""The solve methods of :func:`invrecon.inverse.solve_problem` (listed here so that checking the
option imports no JAX)."""


@dataclasses.dataclass(frozen=True)
class BatchSummary:
    """What a batch did (times in s).

    ``cases`` counts the case files of the batch; ``solved``, ``not_converged``, ``failed`` and
    ``misfit`` (solved, but some evidence beyond 4 sd) their latest rows, those of earlier runs
    included; ``resumed`` the cases an earlier run had finished; ``skipped`` the TOML files that are
    not case files, with the reason. The times are this run's: its wall time, the time the workers
    spent on cases and the part of it spent compiling.
    """

    results: Path
    method: str
    cases: int
    solved: int
    not_converged: int
    failed: int
    misfit: int
    resumed: int
    skipped: tuple[tuple[str, str], ...]
    structures: int
    workers: int
    wall_time: float
    worker_time: float
    compile_time: float

    @property
    def compile_share(self) -> float | None:
        """Compile time over the workers' time on cases, or None where they spent none."""
        return self.compile_time / self.worker_time if self.worker_time > 0 else None

    def as_dict(self) -> dict[str, Any]:
        """The summary as JSON-ready values (times in s, the share as a fraction)."""
        return {
            "results": str(self.results),
            "method": self.method,
            "cases": self.cases,
            "solved": self.solved,
            "not_converged": self.not_converged,
            "failed": self.failed,
            "misfit": self.misfit,
            "resumed": self.resumed,
            "skipped": [{"file": name, "reason": reason} for name, reason in self.skipped],
            "structures": self.structures,
            "workers": self.workers,
            "wall_time_s": self.wall_time,
            "worker_time_s": self.worker_time,
            "compile_time_s": self.compile_time,
            "compile_share": self.compile_share,
            "cases_per_second": (self.cases - self.resumed) / self.wall_time if self.wall_time > 0 else None,
        }


def plan_chunks(cases: list[CaseFile], workers: int, most: int = CHUNK_CASES) -> list[list[CaseFile]]:
    """Group ``cases`` by structure key and split each group into chunks, largest groups first.

    A group of ``n`` cases is cut into chunks of ``ceil(n / workers)`` cases, at most ``most``
    (:data:`CHUNK_CASES`; :data:`CRASH3_CHUNK_CASES` for crash3): a large group keeps every worker
    busy (each compiles its structure once), a group of a few cases goes to a few workers.
    """
    groups: dict[str, list[CaseFile]] = {}
    for case in cases:
        groups.setdefault(case.structure, []).append(case)
    chunks = []
    for group in sorted(groups.values(), key=len, reverse=True):
        size = max(1, min(most, math.ceil(len(group) / max(workers, 1))))
        chunks += [group[i : i + size] for i in range(0, len(group), size)]
    return chunks


def default_workers() -> int:
    """The CPU cores this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def run_batch(
    source: str | Path,
    out: str | Path,
    method: str = "optax",
    workers: int | None = None,
    scheduler: str | None = None,
    on_progress: Callable[[int, int], None] | None = None,
) -> BatchSummary:
    """Reconstruct every case file of ``source`` into the results folder ``out``.

    Parameters
    ----------
    source : a folder of case files or a list file (:func:`invrecon.batch.cases.find_case_files`).
    out : the results folder (created; a resumed batch adds to it).
    method : ``optax``, ``casadi`` or ``crash3``.
    workers : local worker processes (default: one per CPU core; 0: solve in this process);
        not used with ``scheduler``.
    scheduler : the address of a Dask distributed scheduler (``tcp://host:8786``); its workers
        solve the cases.
    on_progress : called with (cases done, cases to do) at the start and after each chunk.

    Returns
    -------
    :class:`BatchSummary`.

    Raises
    ------
    BatchInputError
        When the source, the results folder, the method, the worker count or the scheduler cannot be
        used; the message names which.
    """
    started = time.perf_counter()
    source, out = Path(source), Path(out)
    if method not in METHODS:
        raise BatchInputError(f"--method = {method!r}: use one of {', '.join(METHODS)}")
    if workers is not None and workers < 0:
        raise BatchInputError(f"--workers = {workers}: give 0 (this process) or more worker processes")
    cases, skipped = find_case_files(source)
    earlier = _earlier_rows(out, method)
    finished = {c.key for c in cases if c.key in earlier and earlier[c.key]["sha256"] == c.sha256}
    todo = [c for c in cases if c.key not in finished]
    unreadable = [c for c in todo if c.error is not None]
    solvable = [c for c in todo if c.error is None]
    sequence = max((n for n, _ in part_files(out)), default=0)
    rows_now: list[dict[str, Any]] = []

    def store(rows: list[dict[str, Any]]) -> None:
        nonlocal sequence
        sequence += 1
        write_part(out, sequence, rows)
        rows_now.extend(rows)
        if on_progress is not None:
            on_progress(len(rows_now), len(todo))

    if on_progress is not None:
        on_progress(0, len(todo))
    if unreadable:
        store([error_row(_payload(c), method, c.error) for c in unreadable])
    backend = _backend(workers, scheduler, len(solvable))
    try:
        most = CRASH3_CHUNK_CASES if method == "crash3" else CHUNK_CASES
        chunks = plan_chunks(solvable, backend.workers, most)
        for rows in backend.run(chunks, method):
            store(rows)
    finally:
        backend.close()
    latest = {key: row for key, row in earlier.items() if key in finished}
    latest.update({row["case"]: row for row in rows_now})
    statuses = [latest[c.key]["status"] for c in cases]
    return BatchSummary(
        results=out,
        method=method,
        cases=len(cases),
        solved=statuses.count("solved"),
        not_converged=statuses.count("not_converged"),
        failed=statuses.count("failed"),
        misfit=sum(1 for c in cases if latest[c.key]["status"] == "solved" and not latest[c.key]["fit_ok"]),
        resumed=len(finished),
        skipped=tuple(skipped),
        structures=len({c.structure for c in solvable}),
        workers=backend.workers,
        wall_time=time.perf_counter() - started,
        worker_time=sum(row["wall_time_s"] for row in rows_now),
        compile_time=sum(row["compile_time_s"] for row in rows_now),
    )


def _earlier_rows(out: Path, method: str) -> dict[str, dict[str, Any]]:
    """The latest row of each case already in ``out`` (none for a new folder), after checking that
    ``out`` can hold this batch's results."""
    if out.exists() and not out.is_dir():
        raise BatchInputError(f"--out {out}: a file, not a results folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        message = f"--out {out}: cannot make the results folder ({err.strerror or err})"
        raise BatchInputError(message) from None
    remove_temporary_files(out)
    if not part_files(out):
        return {}
    try:
        rows = read_results(out)
    except ValueError as err:
        raise BatchInputError(f"--out {err}") from None
    methods = sorted({row["method"] for row in rows} - {method})
    if methods:
        raise BatchInputError(
            f"--out {out}: holds results of --method {', '.join(methods)}; resume with the same method "
            "or write to another folder"
        )
    return {row["case"]: row for row in rows}


def _payload(case: CaseFile) -> dict[str, Any]:
    return {"key": case.key, "sha256": case.sha256, "text": case.text, "structure": case.structure}


def _failed(chunk: list[CaseFile], method: str, message: str) -> list[dict[str, Any]]:
    return [error_row(_payload(c), method, message) for c in chunk]


Results = Iterator[list[dict[str, Any]]]
"""The rows of each chunk, as the chunks finish."""


class _InProcess:
    """Solve in this process, chunk by chunk."""

    workers = 1

    def run(self, chunks: list[list[CaseFile]], method: str) -> Results:
        for chunk in chunks:
            yield solve_chunk([_payload(c) for c in chunk], method)

    def close(self) -> None:
        pass


class _LocalProcesses:
    """Spawned worker processes on this machine, one thread each."""

    def __init__(self, workers: int):
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def _start(self) -> ProcessPoolExecutor:
        context = multiprocessing.get_context("spawn")
        self._pool = ProcessPoolExecutor(self.workers, mp_context=context, initializer=prepare_worker)
        return self._pool

    def run(self, chunks: list[list[CaseFile]], method: str) -> Results:
        pending, restarts = chunks, 0
        while pending:
            pool = self._start()
            futures = {
                pool.submit(solve_chunk, [_payload(c) for c in chunk], method): chunk for chunk in pending
            }
            pending = []
            for future in as_completed(futures):
                chunk = futures[future]
                try:
                    rows = future.result()
                except BrokenProcessPool as err:
                    if restarts < POOL_RESTARTS:
                        pending.append(chunk)
                        continue
                    rows = _failed(chunk, method, f"a worker process died while solving this chunk ({err})")
                except Exception as err:
                    rows = _failed(chunk, method, f"the worker could not run this chunk: {err!r}")
                yield rows
            self.close()
            restarts += 1

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class _Dask:
    """The workers of a Dask distributed cluster."""

    def __init__(self, address: str):
        try:
            from distributed import Client
        except ImportError:
            raise BatchInputError(
                "--scheduler: Dask distributed is not installed; pip install 'invrecon[distributed]'"
            ) from None
        try:
            self._client = Client(address, timeout="20s")
        except (OSError, TimeoutError, ValueError) as err:
            raise BatchInputError(f"--scheduler {address}: cannot connect ({err})") from None
        self.workers = max(1, sum(self._client.nthreads().values()))

    def run(self, chunks: list[list[CaseFile]], method: str) -> Results:
        from distributed import as_completed as dask_completed

        futures = {}
        for chunk in chunks:
            future = self._client.submit(
                solve_chunk_in_worker, [_payload(c) for c in chunk], method, pure=False
            )
            futures[future.key] = (future, chunk)
        for future in dask_completed([f for f, _ in futures.values()]):
            chunk = futures[future.key][1]
            try:
                rows = future.result()
            except Exception as err:
                rows = _failed(chunk, method, f"the Dask worker could not solve this chunk: {err!r}")
            yield rows

    def close(self) -> None:
        self._client.close()


def _backend(workers: int | None, scheduler: str | None, cases: int):
    """The workers that solve the batch: a Dask cluster, local processes or this process."""
    if scheduler is not None:
        return _Dask(scheduler)
    count = default_workers() if workers is None else workers
    if count == 0:
        return _InProcess()
    return _LocalProcesses(max(1, min(count, cases)))
