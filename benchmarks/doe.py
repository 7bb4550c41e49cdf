"""Speed of the seed 002 design of experiments on the SAE 2020-01-0639 Accord spin-out.

Measures, in one run on this machine:

- the compilation of the 32-trial batch and of its forward-mode gradient (first call);
- the whole study after compilation (:func:`invrecon.uncertainty.spin_out.spin_out_study`: 32 trial
  cases validated and simulated in one ``vmap``ped batch, the ANOVA of three responses), with and
  without the gradient sensitivities, median of repeated calls (goal: under 2 s);
- the batched simulation alone (the 32 rest states), median of repeated calls;
- a Monte Carlo sweep of the same case over the ten numeric factors
  (:func:`invrecon.uncertainty.monte_carlo.spin_out_sweep`), 10,000 draws after compilation, for two
  chunk sizes, on one XLA CPU device with one thread and with a thread per core, and split over one
  device per core (goal: under 10 s).

Run: ``python benchmarks/doe.py [--repeats 5] [--samples 10000]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

# One XLA CPU device per core, so a Monte Carlo chunk can be spread over all (set before JAX starts).
os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count() or 1}")

import jax

from invrecon.case import load_case
from invrecon.uncertainty import read_design, read_factors
from invrecon.uncertainty.monte_carlo import spin_out_sweep
from invrecon.uncertainty.spin_out import (
    batched_responses,
    ordered_factors,
    spin_out_study,
    trial_inputs,
    vehicle_index,
)
from invrecon.workflows.inputs import settings_from_case

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "sae_2020_0639_accord_nominal.toml"
FACTORS = ROOT / "cases" / "sae_2020_0639_doe_factors.toml"
DESIGN = ROOT / "data" / "doe" / "doe_2020-01-0639_design_corrected.csv"


def median_time(function, repeats: int) -> float:
    """Median wall time [s] of ``function()`` over ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--samples", type=int, default=10_000)
    args = parser.parse_args()
    case, factors, design = load_case(CASE), read_factors(FACTORS), read_design(DESIGN)

    start = time.perf_counter()
    study = spin_out_study(case, factors, design)
    first = time.perf_counter() - start
    print(f"first study (compiles the batch and its gradient): {first:.1f} s")

    with_gradients = median_time(lambda: spin_out_study(case, factors, design), args.repeats)
    without = median_time(lambda: spin_out_study(case, factors, design, gradients=False), args.repeats)
    print(f"32-trial study after compilation, with gradients: {with_gradients:.3f} s (goal < 2 s)")
    print(f"32-trial study after compilation, no gradients:   {without:.3f} s")

    ordered = ordered_factors(design, factors)
    inputs = trial_inputs(case, ordered, design, vehicle_index(case, None))
    settings = settings_from_case(case)
    batch = median_time(
        lambda: batched_responses(*inputs, settings=settings)[0].block_until_ready(), args.repeats
    )
    print(f"the 32 simulations alone (one vmapped batch):     {batch:.3f} s")
    for name, analysis in study.analyses.items():
        print(f"{name}: most significant {analysis.most_significant}")

    numeric = [f for f in factors if not f.is_table]
    cores = os.cpu_count() or 1
    # One device and one thread; one device, a thread per core (the command's default); a device per core.
    for devices, workers in ((jax.devices()[:1], 1), (jax.devices()[:1], cores), (jax.devices(), 1)):
        for chunk in (1024, 4096):
            spin_out_sweep(case, numeric, chunk, chunk=chunk, devices=devices, workers=workers)
            start = time.perf_counter()
            sweep = spin_out_sweep(
                case, numeric, args.samples, seed=1, chunk=chunk, devices=devices, workers=workers
            )
            elapsed = time.perf_counter() - start
            print(
                f"Monte Carlo, {sweep.samples} draws in chunks of {chunk} on {len(devices)} device(s), "
                f"{workers} thread(s): {elapsed:.2f} s (goal < 10 s)"
            )
    for name, stats in sweep.summary().items():
        print(f"  {name}: " + ", ".join(f"{k} {v:.3f}" for k, v in stats.items()))


if __name__ == "__main__":
    main()
