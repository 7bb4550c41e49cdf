"""Batch throughput on synthetic cases: crash3 and the full solve, local workers and a Dask cluster.

    .venv/bin/python benchmarks/batch.py [--cases 1000] [--full-cases 200] [--folder DIR] [--seed 0]
        [--fusion on|off] [--cache off|fresh|warm]

Writes (or reuses, in ``--folder``) a synthetic set of ``max(--cases, --full-cases)`` cases
(``invrecon.batch.write_synthetic_set``), then runs ``invrecon.batch.run_batch`` on the first
``--cases`` with crash3 and the first ``--full-cases`` with the full solve (optax), each on

- 1 local worker process, 2 local worker processes (one thread each);
- a Dask ``LocalCluster`` of 2 worker processes with one thread each;

and prints, per run: the wall time, the cases per second over it, the share of the workers' time spent
compiling, and the workers' time per case after compilation (what one more case costs a warm worker:
its reciprocal is the cases per second per core that a large batch approaches). Last, the score of
the full solve's 1-worker results (errors against the truth, coverage of the 95 % intervals).
Each run writes a fresh results folder, so each worker compiles each structure once in every run;
``--cache fresh`` gives each run a new, empty compilation cache instead (what the ``invrecon batch``
command uses by default), which its workers share, as on a fresh machine; ``--cache warm`` gives each
method one new cache that an unmeasured run of its first :data:`WARM_UP_CASES` cases fills first, and
that all its runs then share, as on a machine that has solved cases of the same structure before.
The workers run with XLA's multi-output fusion, as those of ``invrecon batch`` do (``--fusion off``
without it).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from invrecon.batch import read_results, run_batch, score_results, write_synthetic_set
from invrecon.batch.worker import SINGLE_THREAD_ENVIRONMENT, limit_threads
from invrecon.config import compilation_cache_environment, enable_multi_output_fusion

WARM_UP_CASES = 16
"""The cases of the unmeasured run that fills a warm cache (``--cache warm``): one crash3 chunk (padded
to :data:`invrecon.inverse.crash3.OPTION_CASES`, so the same compiled loop) and two of the full solve's."""


def _synthetic_set(folder: Path, count: int, seed: int) -> list[Path]:
    """The first ``count`` cases of the set ``seed`` in ``folder``, written where missing."""
    paths = [folder / f"synthetic_{seed}_{index:05d}.toml" for index in range(count)]
    if not all(path.is_file() for path in paths):
        print(f"writing {count} synthetic cases to {folder} ...", flush=True)
        write_synthetic_set(count, folder, seed)
    return paths


def _listing(paths: list[Path], target: Path) -> Path:
    target.write_text("".join(f"{path}\n" for path in paths), encoding="utf-8")
    return target


def _new_cache(work: Path, fresh: bool) -> dict[str, str]:
    """The environment of a new, empty compilation cache in ``work`` (set here, so that the workers
    started next inherit it), or none."""
    if not fresh:
        return {}
    environment = compilation_cache_environment(Path(tempfile.mkdtemp(prefix="jax-cache-", dir=work)))
    os.environ.update(environment)
    return environment


def _run(listing: Path, out: Path, method: str, workers: int | None = None, scheduler: str | None = None):
    summary = run_batch(listing, out, method, workers=workers, scheduler=scheduler)
    rows = read_results(out)
    warm = sum(row["wall_time_s"] - row["compile_time_s"] for row in rows) / max(len(rows), 1)
    return summary, rows, warm


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=1000, help="synthetic cases solved with crash3")
    parser.add_argument("--full-cases", type=int, default=200, help="synthetic cases solved in full (optax)")
    parser.add_argument("--folder", type=Path, default=None, help="folder of the synthetic set (kept)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fusion", choices=("on", "off"), default="on", help="XLA's multi-output fusion")
    parser.add_argument(
        "--cache",
        choices=("off", "fresh", "warm"),
        default="off",
        help="no compilation cache, a new one per run, or one per method filled by an unmeasured run",
    )
    args = parser.parse_args(argv)
    if args.fusion == "on":
        enable_multi_output_fusion()
    limit_threads()
    from distributed import LocalCluster

    work = Path(tempfile.mkdtemp(prefix="invrecon-batch-bench-"))
    folder = args.folder if args.folder is not None else work / "cases"
    paths = _synthetic_set(folder, max(args.cases, args.full_cases), args.seed)
    plans = [
        ("crash3", _listing(paths[: args.cases], work / "crash3.txt"), args.cases),
        ("optax", _listing(paths[: args.full_cases], work / "full.txt"), args.full_cases),
    ]
    lines = []
    full_rows = None
    for method, listing, count in plans:
        if count < 1:
            continue
        if args.cache == "warm":
            print(f"{method}: filling a compilation cache with {WARM_UP_CASES} cases ...", flush=True)
            warm_cache = _new_cache(work, True)
            warm_up = _listing(paths[:WARM_UP_CASES], work / f"{method}-warm-up.txt")
            _run(warm_up, work / f"{method}-warm-up", method, workers=1)
        for label, workers in (("local, 1 worker", 1), ("local, 2 workers", 2)):
            print(f"{method}: {count} cases, {label} ...", flush=True)
            _new_cache(work, args.cache == "fresh")
            summary, rows, warm = _run(listing, work / f"{method}-{workers}", method, workers=workers)
            lines.append((method, count, label, summary, warm))
            if method == "optax" and workers == 1:
                full_rows = rows
        print(f"{method}: {count} cases, Dask LocalCluster, 2 workers ...", flush=True)
        cache = warm_cache if args.cache == "warm" else _new_cache(work, args.cache == "fresh")
        with LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            env={**SINGLE_THREAD_ENVIRONMENT, "XLA_FLAGS": os.environ["XLA_FLAGS"], **cache},
        ) as cluster:
            summary, _, warm = _run(
                listing, work / f"{method}-dask", method, scheduler=cluster.scheduler_address
            )
        lines.append((method, count, "Dask LocalCluster, 2 workers", summary, warm))

    print()
    header = (
        f"{'method':<7} {'cases':>6} {'workers':<29} {'wall (s)':>9} {'cases/s':>8} {'compiling':>10} "
        f"{'s/case warm':>12} {'cases/s/core warm':>18} {'solved':>7}"
    )
    print(header)
    print("-" * len(header))
    for method, count, label, summary, warm in lines:
        share = summary.compile_share or 0.0
        print(
            f"{method:<7} {count:>6} {label:<29} {summary.wall_time:>9.1f} {count / summary.wall_time:>8.2f} "
            f"{100 * share:>9.1f}% {warm:>12.3f} {1.0 / warm if warm > 0 else float('nan'):>18.2f} "
            f"{summary.solved:>7}"
        )
    for method, _, _ in plans:
        one = next((line for line in lines if line[0] == method and line[2] == "local, 1 worker"), None)
        two = next((line for line in lines if line[0] == method and line[2] == "local, 2 workers"), None)
        if one and two:
            print(
                f"{method}: 2 local workers / 1, cases per second over the wall time: "
                f"{one[3].wall_time / two[3].wall_time:.2f}"
            )
    if full_rows and any(row["status"] == "solved" for row in full_rows):
        score = score_results(full_rows)
        coverage = "-" if score.coverage_95 is None else f"{100 * score.coverage_95:.1f} %"
        print(
            f"full solve, 1 worker: {score.solved} of {score.cases} solved ({score.not_converged} not "
            f"converged, {score.misfit} converged where the evidence does not fit); "
            f"95 % intervals holding the "
            f"truth: {coverage} of {score.intervals}; |error| median {score.median_abs_error_pct:.2f} %, "
            f"90th percentile {score.p90_abs_error_pct:.2f} %"
        )
    print(f"results in {work}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
