"""The full reconstruction of RICSAC tests 1 to 6 against the measured impact speeds and delta-V.

    .venv/bin/python benchmarks/ricsac_solve.py [--method optax|casadi]

Solves ``cases/ricsac_01.toml`` .. ``ricsac_06.toml`` (impact speeds, restitution, impulse ratio and
both crush stiffness scales unknown; evidence: both crush profiles and the separation velocities, or
for test 2 the post-impact travel directions; ``benchmarks/make_ricsac_cases.py`` writes those
sections) and prints, as the Markdown tables of docs/validation.md:

- per test and vehicle: the measured impact speed (Neades 2011, Table 7.1), invrecon's with its 95 %
  interval, the error and whether the interval covers the measurement; the crash3 first estimate;
  Neades' closing-speed method (Table 7.1, standard energy adjustment) beside it;
- per test and vehicle: the delta-V against the Brach and Smith 2002 CG-corrected measurement, beside
  Brach and Smith's planar impact mechanics (Neades Table 5.5) and AiDamage's damage-only analysis of
  the raw data (Neades App. E);
- the goals' figures: median and worst errors, coverage, the standing cars of tests 3 to 5.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "ricsac"
TESTS = range(1, 7)
VEHICLES = ("v1", "v2")
STANDING = {(3, "v2"), (4, "v2"), (5, "v2")}


def _table(name: str) -> list[dict[str, str]]:
    with (DATA / name).open(encoding="utf-8") as file:
        return list(csv.DictReader(file))


def measurements() -> dict[tuple[int, str], dict[str, float | None]]:
    """Measured impact speed and delta-V [m/s] by (test, vehicle id)."""
    out = {}
    for row in _table("ricsac_tests_measured.csv"):
        for k, vid in enumerate(VEHICLES, start=1):
            dv = row[f"v{k}_dv_ms_BrachSmith2002"]
            out[(int(row["test"]), vid)] = {
                "speed": float(row[f"v{k}_impact_speed_ms_neades_T7_1"]),
                "delta_v": float(dv) if dv else None,
            }
    return out


def published() -> dict[tuple[int, str, str], float]:
    """Other methods' results by (test, vehicle id, method)."""
    out = {}
    for row in _table("ricsac_reference_model_outputs.csv"):
        if not row["vehicle"]:
            continue
        key = (int(row["test"]), f"v{row['vehicle']}")
        if row["variant"] == "Brach & Smith 2002 PIM" and row["quantity"] == "dv_total":
            out[(*key, "pim_delta_v")] = float(row["value"])
        elif row["variant"] == "raw" and row["quantity"] == "dv_total":
            out[(*key, "aidamage_delta_v")] = float(row["value"])
        elif (
            row["variant"] == "standard energy adjustment" and row["quantity"] == "calculated_preimpact_speed"
        ):
            out[(*key, "neades_speed")] = float(row["value"])
    return out


def reconstruct(test: int, method: str = "optax") -> dict:
    """The solve of one test: its result and the wall time [s]."""
    from invrecon.case import load_case
    from invrecon.inverse import build_problem, solve_problem

    problem = build_problem(load_case(ROOT / "cases" / f"ricsac_{test:02d}.toml"))
    start = time.perf_counter()
    result = solve_problem(problem, method)
    return {"result": result, "seconds": time.perf_counter() - start}


def error(value: float, truth: float) -> float:
    """Relative error [%]."""
    return 100.0 * (value - truth) / truth


def study(method: str = "optax") -> dict:
    """Every figure of the study: per-vehicle rows and the summary."""
    measured, others = measurements(), published()
    rows, speed_errors, dv_errors, covered, standing = [], [], [], [], []
    for test in TESTS:
        run = reconstruct(test, method)
        result = run["result"]
        for vid in VEHICLES:
            v, m = result.vehicles[vid], measured[(test, vid)]
            speed = v.impact_speed
            covers = speed.lo <= m["speed"] <= speed.hi
            row = {
                "test": test,
                "vehicle": vid,
                "converged": result.converged,
                "speed": speed,
                "measured_speed": m["speed"],
                "covers": covers,
                "crash3": None
                if result.crash3 is None
                else float(result.crash3.impact_speed[VEHICLES.index(vid)]),
                "delta_v": v.delta_v,
                "measured_delta_v": m["delta_v"],
                "seconds": run["seconds"],
                **{
                    k: others.get((test, vid, k)) for k in ("pim_delta_v", "aidamage_delta_v", "neades_speed")
                },
            }
            rows.append(row)
            covered.append(covers)
            if (test, vid) in STANDING:
                standing.append((test, speed))
            else:
                speed_errors.append(abs(error(speed.value, m["speed"])))
            if m["delta_v"] is not None:
                dv_errors.append(abs(error(v.delta_v.value, m["delta_v"])))
    return {
        "rows": rows,
        "speed_median": statistics.median(speed_errors),
        "speed_worst": max(speed_errors),
        "delta_v_median": statistics.median(dv_errors),
        "delta_v_worst": max(dv_errors),
        "covered": sum(covered),
        "vehicles": len(covered),
        "standing": standing,
    }


def _pct(value: float | None, truth: float | None) -> str:
    """The error in % of a value against its truth; the difference in m/s against a standing car."""
    if value is None or truth is None:
        return "-"
    return f"{value - truth:+.2f} m/s" if truth == 0 else f"{error(value, truth):+.1f} %"


def print_tables(figures: dict) -> None:
    header = "| test | vehicle | measured speed (m/s) | invrecon (m/s) [95 %] | error | covers | crash3 "
    print(header + "| Neades closing speed |")
    print("|---|---|---|---|---|---|---|---|")
    for r in figures["rows"]:
        s = r["speed"]
        neades = "-"
        if r["neades_speed"] is not None:
            neades = f"{r['neades_speed']:.1f} ({_pct(r['neades_speed'], r['measured_speed'])})"
        crash3 = "-" if r["crash3"] is None else f"{r['crash3']:.2f}"
        err = "standing" if r["measured_speed"] == 0 else _pct(s.value, r["measured_speed"])
        flag = "" if r["converged"] else " (not converged)"
        interval = f"{s.value:.2f} [{s.lo:.2f}, {s.hi:.2f}]{flag}"
        covers = "yes" if r["covers"] else "no"
        print(
            f"| {r['test']} | {r['vehicle']} | {r['measured_speed']:.1f} | {interval} | {err} | {covers} "
            f"| {crash3} | {neades} |"
        )
    print()
    header = "| test | vehicle | measured delta-V (m/s) | invrecon (m/s) [95 %] | error | Brach-Smith PIM "
    print(header + "| AiDamage (raw) |")
    print("|---|---|---|---|---|---|---|")
    for r in figures["rows"]:
        d, m = r["delta_v"], r["measured_delta_v"]
        pim = "-" if r["pim_delta_v"] is None else f"{r['pim_delta_v']:.2f} ({_pct(r['pim_delta_v'], m)})"
        ai = "-"
        if r["aidamage_delta_v"] is not None:
            ai = f"{r['aidamage_delta_v']:.2f} ({_pct(r['aidamage_delta_v'], m)})"
        measured = "-" if m is None else f"{m:.2f}"
        interval = f"{d.value:.2f} [{d.lo:.2f}, {d.hi:.2f}]"
        print(
            f"| {r['test']} | {r['vehicle']} | {measured} | {interval} | {_pct(d.value, m)} | {pim} | {ai} |"
        )
    print()
    print(
        f"impact speeds of the moving cars: median error {figures['speed_median']:.1f} %, worst "
        f"{figures['speed_worst']:.1f} %; 95 % intervals cover {figures['covered']} of "
        f"{figures['vehicles']} vehicles"
    )
    for test, s in figures["standing"]:
        print(f"test {test} standing car: {s.value:.2f} m/s [{s.lo:.2f}, {s.hi:.2f}]")
    print(f"delta-V: median error {figures['delta_v_median']:.1f} %, worst {figures['delta_v_worst']:.1f} %")
    times = ", ".join(f"{r['seconds']:.1f}" for r in figures["rows"][::2])
    print(f"solve times: {times} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="optax", choices=("optax", "casadi"))
    print_tables(study(parser.parse_args().method))


if __name__ == "__main__":
    main()
