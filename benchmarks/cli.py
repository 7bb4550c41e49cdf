"""Whole commands as a user runs them: fresh processes, with a cold and a warm compilation cache.

Each command runs as ``python -c "from invrecon.cli import main; ..." ...`` in a new process, from the
checkout's folder (so imports, tracing and compiling count), first with an empty cache folder
(``INVRECON_CACHE_DIR`` pointing at a new temporary folder: what a fresh machine sees) and then again
with the folder the first run filled (what a user sees on the second run). Beside them, the in-process
time of a full solve after its compilation, the baseline the whole-process times are to be read
against, measured in the same run.

    python benchmarks/cli.py [--repeats N] [--skip-casadi] [--baseline OTHER_CHECKOUT]

With ``--baseline`` (the folder of another checkout, say ``git worktree add ../base v0``) each command
also runs from that checkout, alternating with this one run by run, each with a cache folder of its
own: on a machine whose speed drifts (shared cores) the alternation keeps the two comparable, which
two benchmark runs minutes apart are not. The in-process baseline is then left out (it would import
this checkout only).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
INTERSECTION = CASES / "intersection_honda_crownvic.toml"

COMMANDS = {
    "--help": ["--help"],
    "simulate": ["simulate", str(CASES / "sae_2020_0639_accord_nominal.toml"), "--json"],
    "impact": ["impact", str(CASES / "sae_2020_0639_pim_honda_crownvic.toml"), "--json"],
    "crush": ["crush", str(CASES / "front_to_side_crash3_class3_class4.toml"), "--json"],
    "solve --method crash3": ["solve", str(INTERSECTION), "--method", "crash3", "--json"],
    "solve": ["solve", str(INTERSECTION), "--json"],
    "solve --method casadi": ["solve", str(INTERSECTION), "--method", "casadi", "--json"],
}


def run_command(arguments: list[str], cache: Path, checkout: Path = ROOT) -> float:
    """Wall time [s] of one ``invrecon`` process of ``checkout`` (its folder comes first on the
    module path) with the compilation cache in ``cache``."""
    environment = {**os.environ, "INVRECON_CACHE_DIR": str(cache)}
    code = "import sys; from invrecon.cli import main; sys.argv = ['invrecon', *sys.argv[1:]]; main()"
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", code, *arguments],
        env=environment,
        capture_output=True,
        text=True,
        cwd=checkout,
    )
    elapsed = time.perf_counter() - start
    if done.returncode not in (0, 1):
        raise RuntimeError(f"invrecon {' '.join(arguments)} exited {done.returncode}: {done.stderr[-2000:]}")
    return elapsed


def in_process_solve(repeats: int) -> float:
    """Median wall time [s] of ``solve_problem`` on the intersection case after its compilation."""
    from invrecon.case import load_case
    from invrecon.inverse import build_problem, solve_problem

    problem = build_problem(load_case(INTERSECTION))
    solve_problem(problem, "optax")
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        solve_problem(problem, "optax")
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1, help="warm runs per command (median)")
    parser.add_argument("--skip-casadi", action="store_true", help="leave out solve --method casadi")
    parser.add_argument("--baseline", type=Path, default=None, help="another checkout to alternate with")
    options = parser.parse_args()
    checkouts = {"this": ROOT} if options.baseline is None else {"this": ROOT, "baseline": options.baseline}
    rows = []
    for label, arguments in COMMANDS.items():
        if options.skip_casadi and "casadi" in label:
            continue
        with tempfile.TemporaryDirectory() as folder:
            caches = {name: Path(folder) / name for name in checkouts}
            cold = {name: run_command(arguments, caches[name], path) for name, path in checkouts.items()}
            warm = {name: [] for name in checkouts}
            for _ in range(options.repeats):
                for name, path in checkouts.items():
                    warm[name].append(run_command(arguments, caches[name], path))
        for name in checkouts:
            shown = label if name == "this" else f"{label} (baseline)"
            row = (shown, cold[name], statistics.median(warm[name]))
            rows.append(row)
            print(f"{row[0]:35s} cold {row[1]:7.2f} s   warm {row[2]:7.2f} s", flush=True)
    print()
    print("| command | cold cache [s] | warm cache [s] |\n|---|---|---|")
    for label, cold, warm in rows:
        print(f"| `invrecon {label}` | {cold:.2f} | {warm:.2f} |")
    if options.baseline is None:
        solve = in_process_solve(max(options.repeats, 2))
        print(f"| in-process full solve after compilation (baseline) | | {solve:.2f} |")


if __name__ == "__main__":
    main()
