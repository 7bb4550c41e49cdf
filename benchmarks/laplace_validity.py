"""Where the Laplace interval holds: the solve's 95 % interval of each impact speed against the
posterior's and the re-solved sampling distribution's, case by case.

``python benchmarks/laplace_validity.py [CASE ...] [--draws 4000] [--resolves 200]``

For each case (the RICSAC staged collisions by default: no spin-out, so each takes seconds): the solve,
the posterior (:func:`invrecon.uncertainty.posterior.sample_posterior`, importance sampling falling back
to NUTS, with why) and the sampling distribution
(:func:`invrecon.uncertainty.sampling.sampling_distribution`); for each impact speed the three 95 %
intervals and the ratios of the posterior's and the re-solves' widths to the Laplace width (the issue's
goal: within 10 % where the Laplace approximation is valid).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from invrecon.case import load_case
from invrecon.config import enable_float64
from invrecon.inverse import build_problem, solve_problem
from invrecon.uncertainty.posterior import sample_posterior
from invrecon.uncertainty.sampling import sampling_distribution

ROOT = Path(__file__).resolve().parents[1]
RICSAC = [ROOT / "cases" / f"ricsac_{k:02d}.toml" for k in range(1, 7)]


def _interval(lo: float | None, hi: float | None) -> str:
    return "-" if lo is None or hi is None else f"[{lo:6.2f}, {hi:6.2f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", type=Path, nargs="*", default=RICSAC)
    parser.add_argument("--draws", type=int, default=4000, help="posterior draws")
    parser.add_argument("--resolves", type=int, default=200, help="draws of the evidence re-solved")
    parser.add_argument("--warmup", type=int, default=300, help="NUTS warm-up per chain, where it runs")
    args = parser.parse_args()
    enable_float64()
    print("impact speeds [m/s]: Laplace, posterior, re-solved 95 % intervals; widths over Laplace's")
    for path in args.cases:
        problem = build_problem(load_case(path))
        result = solve_problem(problem)
        if not result.converged or not result.fit_ok:
            print(f"{path.stem}: not drawn ({result.message}; fit ok {result.fit_ok})")
            continue
        began = time.perf_counter()
        posterior = sample_posterior(
            problem, "importance", args.draws, seed=0, result=result, warmup=args.warmup
        )
        seconds = time.perf_counter() - began
        resolved = sampling_distribution(problem, args.resolves, seed=1, result=result)
        d = posterior.draws.diagnostics
        if posterior.method == "importance":
            quality = f"k-hat {d['pareto_k']:.2f}, ESS {posterior.draws.ess:.0f}"
        else:
            quality = (
                f"R-hat {d['rhat_max']:.3f}, ESS {d['ess_bulk_min']:.0f}, {d['divergences']} divergences"
            )
        why = f" (fell back: {posterior.fallback})" if posterior.fallback else ""
        print(
            f"{path.stem}: posterior by {posterior.method}{why}, {quality}, {seconds:.1f} s; "
            f"{int(resolved.converged.sum())} of {resolved.samples} re-solves converged "
            f"in {resolved.seconds:.1f} s"
        )
        summary = resolved.summary()
        for vid, quantities in posterior.vehicles.items():
            e, s, m = (
                posterior.laplace[vid]["impact_speed"],
                quantities["impact_speed"],
                summary[vid]["impact_speed"],
            )
            width = e.hi - e.lo
            ratios = [
                "-" if s.lo is None else f"{(s.hi - s.lo) / width:.2f}",
                f"{(m['q975'] - m['q025']) / width:.2f}",
            ]
            print(
                f"  {vid}: {e.value:6.2f} {_interval(e.lo, e.hi)}  posterior {_interval(s.lo, s.hi)}  "
                f"re-solved {_interval(m['q025'], m['q975'])}  widths {ratios[0]}, {ratios[1]}"
            )


if __name__ == "__main__":
    main()
