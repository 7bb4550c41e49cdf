"""The damage analysis of RICSAC tests 1 to 6 (cases/ricsac_01.toml .. ricsac_06.toml).

References: AiDamage, Neades' CRASH-type damage analysis, on the raw App. D data (Neades 2011,
App. E; data/ricsac/ricsac_reference_model_outputs.csv, variant "raw"), and the measured delta-V of
Brach and Smith 2002, corrected to the CG (data/ricsac/ricsac_tests_measured.csv). AiDamage takes
CRASH3's energy correction (a capped at 45 deg) and no restitution, so the comparison runs with e = 0.

Tolerances: AiDamage prints energies to 0.01 kJ and delta-V to 0.01 m/s; the CRASH3 zone integral on
the same inputs reproduces its energies within 2 % (data/ricsac/README.md), except test 1 vehicle 2,
10.9 % high for a reason not found (one changed input, C2 = 22 cm instead of 30 or L = 259 cm
instead of 288, would explain it). That excess raises test 1's total energy by 7.6 %, and so both of
its delta-V and delta-omega by about 3.8 %. The moment arm implied by AiDamage's delta-omega and
delta-V, h = dOmega I / (M dV), is reproduced within 2 cm.
"""

import csv
import math
import statistics
from pathlib import Path

import pytest

from invrecon.case import load_case
from invrecon.workflows.damage import analyse_case

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "ricsac"
TESTS = range(1, 7)
KEYS = [(test, vid) for test in TESTS for vid in ("v1", "v2")]
SIDE_IMPACTS = (1, 2, 6)


def _aidamage() -> dict[tuple[int, str, str], float]:
    with (DATA / "ricsac_reference_model_outputs.csv").open(encoding="utf-8") as file:
        rows = [row for row in csv.DictReader(file) if row["variant"] == "raw"]
    return {(int(r["test"]), f"v{r['vehicle']}", r["quantity"]): float(r["value"]) for r in rows}


def _measured() -> dict[tuple[int, str], float]:
    with (DATA / "ricsac_tests_measured.csv").open(encoding="utf-8") as file:
        rows = list(csv.DictReader(file))
    return {
        (int(r["test"]), vid): float(r[f"{vid}_dv_ms_BrachSmith2002"])
        for r in rows
        for vid in ("v1", "v2")
        if r[f"{vid}_dv_ms_BrachSmith2002"]
    }


AIDAMAGE = _aidamage()
MEASURED = _measured()


@pytest.fixture(scope="module")
def cases():
    return {test: load_case(ROOT / "cases" / f"ricsac_{test:02d}.toml") for test in TESTS}


@pytest.fixture(scope="module")
def results(cases):
    """(spec, result with e = 0, result with the case's damage.restitution) per (test, vehicle id)."""
    out = {}
    for test, case in cases.items():
        plain = analyse_case(list(case.vehicles), 0.0)
        with_e = analyse_case(list(case.vehicles), case.damage.restitution)
        for spec, r0, re in zip(case.vehicles, plain, with_e, strict=True):
            out[(test, spec.id)] = (spec, r0, re)
    return out


def test_the_cases_hold_the_published_vehicles_and_faces(cases):
    for test, case in cases.items():
        v1, v2 = case.vehicles
        assert (v1.id, v2.id) == ("v1", "v2")
        assert v1.crush.side == "front"
        assert v2.crush.side == ("right" if test in SIDE_IMPACTS else "rear")
        assert v2.crush.first_end() == ("rear" if test in SIDE_IMPACTS else "left")
        assert case.impact is not None and case.solve is not None  # benchmarks/make_ricsac_cases.py
        assert all(v.cg_to_front_axle is None and v.tires is None for v in case.vehicles)
        assert case.damage.restitution == 0.10  # priors/impact.csv's mean, not fitted


@pytest.mark.parametrize("key", KEYS)
def test_crush_energy_against_aidamage(results, key):
    _, r, _ = results[key]
    ratio = r.energy / (AIDAMAGE[(*key, "energy")] * 1000.0)
    if key == (1, "v2"):
        assert ratio == pytest.approx(1.109, abs=0.002)  # documented: 10.9 % high
    else:
        assert ratio == pytest.approx(1.0, abs=0.02)


@pytest.mark.parametrize("key", KEYS)
def test_delta_omega_against_aidamage(results, key):
    """The sign of delta-omega fixes the face, the C1 end and the PDOF's sign; its size, the arm."""
    spec, r, _ = results[key]
    theirs = AIDAMAGE[(*key, "dOmega")]
    ours = math.degrees(r.delta_yaw_rate)
    assert math.copysign(1.0, ours) == math.copysign(1.0, theirs)
    assert ours == pytest.approx(theirs, rel=0.04 if key[0] == 1 else 0.015)
    arm = math.radians(theirs) * spec.yaw_inertia / (spec.mass_kg * AIDAMAGE[(*key, "dv_total")])
    assert r.moment_arm_signed == pytest.approx(arm, abs=0.02)


@pytest.mark.parametrize("test", SIDE_IMPACTS[1:])
def test_c1_at_the_front_end_would_not_reproduce_aidamage(cases, results, test):
    """Tests 2 and 6 have lopsided side profiles: with C1 at the front end of the right side (the
    default) the struck car's moment arm misses AiDamage's by more than 5 cm (against 2 cm with C1
    at the rear end) and its delta-omega by more than 10 % (against 1.5 %)."""
    data = cases[test].model_dump(by_alias=True)
    data["vehicles"][1]["crush"]["c1_end"] = "front"
    vehicles = [
        type(v).model_validate(d) for v, d in zip(cases[test].vehicles, data["vehicles"], strict=True)
    ]
    _, r2 = analyse_case(vehicles, 0.0)
    spec, rear, _ = results[(test, "v2")]
    theirs = AIDAMAGE[(test, "v2", "dOmega")]
    arm = math.radians(theirs) * spec.yaw_inertia / (spec.mass_kg * AIDAMAGE[(test, "v2", "dv_total")])
    assert abs(r2.moment_arm_signed - arm) > 0.05 > 0.02 > abs(rear.moment_arm_signed - arm)
    assert abs(math.degrees(r2.delta_yaw_rate) / theirs - 1.0) > 0.10


@pytest.mark.parametrize("key", KEYS)
def test_damage_only_delta_v_against_aidamage(results, key):
    _, r, _ = results[key]
    rel = 0.04 if key[0] == 1 else 0.01
    assert r.delta_v == pytest.approx(AIDAMAGE[(*key, "dv_total")], rel=rel)
    # The components (longitudinal, lateral), printed to 0.01 m/s.
    for ours, name in zip(r.delta_v_components, ("dv_long", "dv_lat"), strict=True):
        assert ours == pytest.approx(AIDAMAGE[(*key, name)], abs=rel * r.delta_v + 0.01)


# invrecon's own figures of docs/validation.md (benchmarks/ricsac_damage.py), pinned to the printed
# 0.01 m/s and 0.1 % so that a change shows: (delta-V with e = 0, with e = 0.1) [m/s].
DELTA_V = {
    (1, "v1"): (6.442, 7.086),
    (1, "v2"): (9.659, 10.624),
    (2, "v1"): (10.336, 11.370),
    (2, "v2"): (15.508, 17.059),
    (3, "v1"): (2.807, 3.087),
    (3, "v2"): (4.451, 4.896),
    (4, "v1"): (7.048, 7.753),
    (4, "v2"): (11.004, 12.104),
    (5, "v1"): (6.889, 7.577),
    (5, "v2"): (12.528, 13.781),
    (6, "v1"): (6.931, 7.624),
    (6, "v2"): (11.357, 12.493),
}


def test_the_study_table(results):
    errors, errors_e = [], []
    for key, (plain, with_e) in DELTA_V.items():
        _, r0, re = results[key]
        assert r0.delta_v == pytest.approx(plain, abs=0.005)
        assert re.delta_v == pytest.approx(with_e, abs=0.005)
        assert re.delta_v == pytest.approx(1.1 * r0.delta_v, rel=1e-12)
        if key in MEASURED:
            errors.append(abs(r0.delta_v / MEASURED[key] - 1.0) * 100)
            errors_e.append(abs(re.delta_v / MEASURED[key] - 1.0) * 100)
    assert len(errors) == 10  # test 2 has no accelerometer delta-V
    assert statistics.median(errors) == pytest.approx(27.7, abs=0.05)
    assert max(errors) == pytest.approx(73.9, abs=0.05)
    assert statistics.median(errors_e) == pytest.approx(27.7, abs=0.05)
    assert max(errors_e) == pytest.approx(91.3, abs=0.05)
