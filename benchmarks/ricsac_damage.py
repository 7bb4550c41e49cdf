"""Damage-only delta-V (CRASH3) of RICSAC tests 1 to 6 against the measured delta-V and AiDamage's.

Runs the damage analysis behind ``invrecon crush`` (:func:`invrecon.workflows.damage.analyse_case`) on
``cases/ricsac_01.toml`` .. ``cases/ricsac_06.toml`` with no restitution (as CRASH3 and AiDamage) and
with each case's ``damage.restitution`` (the prior mean of priors/impact.csv), and prints, as the
Markdown tables of docs/validation.md:

- per test and vehicle: invrecon's delta-V, the measured delta-V (Brach and Smith 2002, corrected to
  the CG; ``data/ricsac/ricsac_tests_measured.csv``) and AiDamage's (Neades 2011, App. E, raw data;
  ``data/ricsac/ricsac_reference_model_outputs.csv``), with the errors against the measurement;
- the median and the worst absolute error over the vehicles with a measurement (test 2 has none);
- per vehicle: invrecon's crush energy and delta-omega against AiDamage's.

Run: ``python benchmarks/ricsac_damage.py``.
"""

from __future__ import annotations

import csv
import math
import statistics
from pathlib import Path

from invrecon.case import load_case
from invrecon.workflows.damage import analyse_case

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "ricsac"
TESTS = range(1, 7)
VEHICLES = ("v1", "v2")


def measured_delta_v() -> dict[tuple[int, str], float]:
    """Brach and Smith 2002's CG-corrected measured delta-V [m/s] by (test, vehicle id)."""
    with (DATA / "ricsac_tests_measured.csv").open(encoding="utf-8") as file:
        rows = list(csv.DictReader(file))
    values = {}
    for row in rows:
        for vid in VEHICLES:
            text = row[f"{vid}_dv_ms_BrachSmith2002"]
            if text:
                values[(int(row["test"]), vid)] = float(text)
    return values


def aidamage() -> dict[tuple[int, str, str], float]:
    """AiDamage's App. E outputs on the raw data by (test, vehicle id, quantity), in the file's units."""
    with (DATA / "ricsac_reference_model_outputs.csv").open(encoding="utf-8") as file:
        rows = [row for row in csv.DictReader(file) if row["variant"] == "raw"]
    return {(int(r["test"]), f"v{r['vehicle']}", r["quantity"]): float(r["value"]) for r in rows}


def damage_results() -> dict[tuple[int, str], dict[str, object]]:
    """invrecon's damage analysis of each case, with no restitution and with the case's."""
    results = {}
    for test in TESTS:
        case = load_case(ROOT / "cases" / f"ricsac_{test:02d}.toml")
        restitution = case.damage.restitution
        plain = analyse_case(list(case.vehicles), 0.0)
        with_e = analyse_case(list(case.vehicles), restitution)
        for spec, r0, re in zip(case.vehicles, plain, with_e, strict=True):
            results[(test, spec.id)] = {
                "spec": spec,
                "side": spec.crush.side,
                "result": r0,
                "delta_v_e": re.delta_v,
                "restitution": restitution,
            }
    return results


def _error(value: float, reference: float | None) -> float | None:
    return None if reference is None else 100.0 * (value / reference - 1.0)


def _cell(value: float | None, form: str = ".2f") -> str:
    return "-" if value is None else format(value, form)


def _pct(value: float | None) -> str:
    if value is None:
        return "-"
    return "0.0 %" if round(value, 1) == 0 else f"{value:+.1f} %"


def main() -> None:
    measured, reference, results = measured_delta_v(), aidamage(), damage_results()
    restitution = {entry["restitution"] for entry in results.values()}
    (e,) = restitution
    print(
        f"| test | vehicle | damaged face | measured dV (m/s) | invrecon e = 0 (m/s) | error | "
        f"invrecon e = {e:g} (m/s) | error | AiDamage (m/s) | error |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    errors: dict[str, list[float]] = {"e0": [], "e": [], "aidamage": []}
    for (test, vid), entry in results.items():
        r = entry["result"]
        truth = measured.get((test, vid))
        theirs = reference[(test, vid, "dv_total")]
        row = {"e0": r.delta_v, "e": entry["delta_v_e"], "aidamage": theirs}
        err = {k: _error(v, truth) for k, v in row.items()}
        if truth is not None:
            for k, v in err.items():
                errors[k].append(abs(v))
        print(
            f"| {test} | {vid} | {entry['side']} | {_cell(truth)} | {r.delta_v:.2f} | {_pct(err['e0'])} | "
            f"{entry['delta_v_e']:.2f} | {_pct(err['e'])} | {theirs:.2f} | {_pct(err['aidamage'])} |"
        )
    count = len(errors["e0"])
    print()
    print(
        f"| absolute error, {count} vehicles with a measured delta-V | invrecon e = 0 | "
        f"invrecon e = {e:g} | AiDamage |"
    )
    print("|---|---|---|---|")
    for name, pick in (("median", statistics.median), ("worst", max)):
        cells = " | ".join(f"{pick(errors[k]):.1f} %" for k in ("e0", "e", "aidamage"))
        print(f"| {name} | {cells} |")
    print()
    print(
        "| test | vehicle | energy (kJ) | AiDamage (kJ) | difference | delta-omega (deg/s) | "
        "AiDamage (deg/s) | difference | moment arm (m) | AiDamage's, from its dOmega and dV (m) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (test, vid), entry in results.items():
        r = entry["result"]
        spec = entry["spec"]
        energy = r.energy / 1000.0
        their_energy = reference[(test, vid, "energy")]
        omega = math.degrees(r.delta_yaw_rate)
        their_omega = reference[(test, vid, "dOmega")]
        their_arm = (
            math.radians(their_omega) * spec.yaw_inertia / (spec.mass_kg * reference[(test, vid, "dv_total")])
        )
        print(
            f"| {test} | {vid} | {energy:.2f} | {their_energy:.2f} | {_pct(_error(energy, their_energy))} | "
            f"{omega:+.1f} | {their_omega:+.1f} | {_pct(_error(omega, their_omega))} | "
            f"{r.moment_arm_signed:+.3f} | {their_arm:+.3f} |"
        )


if __name__ == "__main__":
    main()
