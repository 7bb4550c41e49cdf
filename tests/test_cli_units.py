"""--units on the commands' tables: US customary by default, SI on request, JSON unchanged."""

import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from invrecon.cli import _common, app
from invrecon.inverse import Estimate
from invrecon.report.units import SI, US

CASES = Path(__file__).resolve().parents[1] / "cases"
runner = CliRunner()


@pytest.fixture(autouse=True)
def wide_tables():
    """Tables 200 characters wide, so that no header wraps. The console's width is fixed when it is
    made if COLUMNS and LINES are set then (as in a pytest-xdist worker), so ``env={"COLUMNS": ...}``
    alone does not always reach it."""
    console = _common.stdout
    fixed = console._width, console._height  # None where the console follows the terminal
    console.size = (200, 50)
    yield
    console._width, console._height = fixed


COMMANDS = {
    "crush": (
        CASES / "front_to_side_crash3_class3_class4.toml",
        ("energy (ft·lb)", "EES (mph)"),
        ("(kJ)", "(km/h)"),
    ),
    "impact": (CASES / "sae_2020_0639_pim_honda_crownvic.toml", ("delta-V (mph)", "lb·s"), ("(km/h)", "N·s")),
    "spin2": (CASES / "sae_2020_0639_accord_nominal.toml", ("speed (mph)",), ("speed (km/h)",)),
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_tables_follow_the_unit_system(command):
    case, us_labels, si_labels = COMMANDS[command]
    us = runner.invoke(app, [command, str(case)], env={"COLUMNS": "200"})
    si = runner.invoke(app, [command, str(case), "--units", "si"], env={"COLUMNS": "200"})
    assert us.exit_code == 0 and si.exit_code == 0, us.output + si.output
    assert all(label in us.output for label in us_labels), us.output
    assert all(label in si.output for label in si_labels), si.output
    assert not any(label in si.output for label in us_labels)


def test_crush_values_convert_between_the_systems():
    case = COMMANDS["crush"][0]
    us = runner.invoke(app, ["crush", str(case)], env={"COLUMNS": "200"}).output
    si = runner.invoke(app, ["crush", str(case), "--units", "si"], env={"COLUMNS": "200"}).output
    ees_mph = float(next(line for line in us.splitlines() if "striking" in line).split("│")[3])
    ees_kmh = float(next(line for line in si.splitlines() if "striking" in line).split("│")[3])
    assert ees_kmh == pytest.approx(ees_mph * 1.609344, abs=0.1)  # one mile is 1.609344 km


def test_an_unknown_unit_system_is_refused_naming_the_option():
    result = runner.invoke(app, ["crush", str(COMMANDS["crush"][0]), "--units", "metric"])
    assert result.exit_code == 2
    assert "--units = 'metric': use one of us, si" in result.output


# --------------------------------------------------------------------------------------------------
# severity, roadside, doe and sweep: every cell in the chosen system only, the JSON the same in both

DOE_FACTORS = CASES / "sae_2020_0639_doe_factors.toml"
DOE_DESIGN = CASES.parent / "data" / "doe" / "doe_2020-01-0639_design_corrected.csv"
ACCORD = CASES / "sae_2020_0639_accord_nominal.toml"

SINGLE_SYSTEM = {
    "severity": ["severity", "--delta-v", "30 mph", "--pdof", "60 deg", "--duration", "0.08 s"],
    "attenuator": ["roadside", "attenuator", "--weight", "1800 lbf", "--speed", "60 mph", "--force",
                   "23600 lbf"],
    "shaped-attenuator": ["roadside", "shaped-attenuator", "--weight", "1800 lbf", "--speed", "60 mph",
                          "--initial-force", "12600 lbf", "--plateau-length", "13.75 ft", "--stiffness",
                          "5964 lbf/ft"],
    "sand-barrels": ["roadside", "sand-barrels", "--weight", "4500 lbf", "--speed", "60 mph"],
    "breakaway": ["roadside", "breakaway", "--weight", "1800 lbf", "--speed", "40 mph", "--breakaway-force",
                  "15000 lbf", "--base-displacement", "2 in", "--pole-weight", "417 lbf",
                  "--pole-radius-of-gyration", "8 ft", "--impact-arm", "18 ft", "--separation-ratio", "1.3"],
    "pole": ["roadside", "pole", "--weight", "1800 lbf", "--speed", "20 mph"],
    "barrier": ["roadside", "barrier", "--weight", "2000 lbf", "--speed", "60 mph", "--angle", "20 deg",
                "--front-overhang", "5.4 ft", "--half-width", "2.8 ft"],
    "rollover": ["roadside", "rollover", "--speed", "60 mph", "--angle", "25 deg", "--cg-height", "50 in",
                 "--rail-height", "32 in", "--width", "92 in"],
    "post": ["roadside", "post", "--force", "10000 lbf", "--embedment", "4.5 ft", "--width", "6 in",
             "--soil-modulus", "1e8 N/m^4"],
    "doe": ["doe", str(ACCORD), "--factors", str(DOE_FACTORS), "--design", str(DOE_DESIGN),
            "--no-gradients"],
    "sweep": ["sweep", str(ACCORD), "--factors", str(DOE_FACTORS), "--samples", "16"],
}  # fmt: skip
"""One run of each command; the unit of every quantity it prints comes from --units."""

# A unit word is the word or one factor of a compound unit ("ft" of "ft/s" and "ft·lb").
US_WORDS = {"ft", "in", "mph", "lb", "lbf", "psi"}
SI_WORDS = {"m", "cm", "mm", "km", "kg", "N", "kN", "kJ", "J", "Pa", "kPa"}


WORD = r"[A-Za-z][\w/·²³]*"


def unit_words(text: str) -> set[str]:
    """The units of ``text``: the words after a number (``26.0 ft/s``) and the words alone in
    parentheses (``rest x (ft)``, ``(ft, ft, deg)``), with the factors of compound units (``m/s``
    gives m/s, m and s)."""
    words = set(re.findall(rf"\d\s+({WORD})", text))
    for group in re.findall(rf"\(({WORD}(?:, {WORD})*)\)", text):
        words.update(group.split(", "))
    return words | {part for word in words for part in re.split(r"[/·²³]", word) if part}


@pytest.fixture(scope="module")
def single_system_runs():
    """stdout of each command with --units us and si, for its table and for --json."""
    runs = {}
    for name, args in SINGLE_SYSTEM.items():
        for units in ("us", "si"):
            for extra in ([], ["--json"]):
                result = runner.invoke(app, [*args, "--units", units, *extra], env={"COLUMNS": "200"})
                assert result.exit_code == 0, (name, units, result.output)
                runs[name, units, bool(extra)] = result.stdout
    return runs


@pytest.mark.parametrize("command", sorted(SINGLE_SYSTEM))
def test_tables_show_the_chosen_system_only(single_system_runs, command):
    us, si = (unit_words(single_system_runs[command, units, False]) for units in ("us", "si"))
    assert not us & SI_WORDS, (us & SI_WORDS, single_system_runs[command, "us", False])
    assert not si & US_WORDS, (si & US_WORDS, single_system_runs[command, "si", False])
    # and each prints a quantity of its system (the rollover and the spin-outs no force or OIV)
    assert us & US_WORDS and si & SI_WORDS, (us, si)


@pytest.mark.parametrize("command", sorted(SINGLE_SYSTEM))
def test_json_is_the_same_in_both_systems(single_system_runs, command):
    assert single_system_runs[command, "us", True] == single_system_runs[command, "si", True]


def rows(output: str) -> dict[str, list[str]]:
    """The cells of a rich table by the first cell of each row."""
    table = {}
    for line in output.splitlines():
        cells = [cell.strip() for cell in line.strip().strip("│").split("│")]
        if len(cells) > 1:
            table[cells[0]] = cells[1:]
    return table


def test_severity_limits_and_verdicts_in_each_system(single_system_runs):
    # 30 mph at 60 deg over 80 ms: the lateral OIV 10.75 m/s (35.3 ft/s) fails the 30 ft/s (9.14 m/s)
    # limit and the 20 ft/s (6.10 m/s) design value of NCHRP 230 Tables 9 and 10; the ridedown in g.
    us, si = (rows(single_system_runs["severity", units, False]) for units in ("us", "si"))
    assert us["OIV x"] == ["22.0 ft/s", "40 ft/s pass", "30 ft/s pass"]
    assert us["OIV y"] == ["35.3 ft/s", "30 ft/s fail", "20 ft/s fail"]
    assert si["OIV x"] == ["6.71 m/s", "12.19 m/s pass", "9.14 m/s pass"]
    assert si["OIV y"] == ["10.75 m/s", "9.14 m/s fail", "6.10 m/s fail"]
    assert us["ridedown y"] == si["ridedown y"] == ["8.09 g", "20 g pass", "15 g pass"]


def test_roadside_values_convert_between_the_systems(single_system_runs):
    # Seed 000, Table 12: the 1800 lb car at 60 mph strikes at 41.1 ft/s (12.52 m/s) and fails the
    # 30 ft/s design value; 9.18 ft (2.80 m) of deflection at 23,600 lb (104,978 N).
    us, si = (rows(single_system_runs["attenuator", units, False]) for units in ("us", "si"))
    assert us["delta-V at occupant impact"] == ["41.1 ft/s"] and si["delta-V at occupant impact"] == [
        "12.52 m/s"
    ]
    assert us["deflection"] == ["9.18 ft"] and si["deflection"] == ["2.80 m"]
    assert us["peak force"] == ["23,600 lb"] and si["peak force"] == ["104,978 N"]
    assert us["judged against (design)"] == ["30 ft/s, 15 g"]
    assert si["judged against (design)"] == ["9.14 m/s, 15 g"]
    assert us["passes"] == si["passes"] == ["fail"]
    breakaway = rows(single_system_runs["breakaway", "si", False])
    assert breakaway["passes (4.57 m/s)"] == ["pass"]  # the 15 ft/s of sign and luminaire supports


def test_spin_out_tables_convert_lengths_not_angles(single_system_runs):
    us, si = (rows(single_system_runs["sweep", units, False]) for units in ("us", "si"))
    for k in range(4):
        assert float(us["rest x (ft)"][k]) == pytest.approx(float(si["rest x (m)"][k]) / 0.3048, abs=2e-3)
    assert us["rotation (deg)"] == si["rotation (deg)"]
    assert "effects in the response's unit (ft, ft, deg)" in single_system_runs["doe", "us", False]


def test_solve_occupant_line_in_each_system():
    from invrecon.cli._occupant import occupant_line

    class Vehicle:
        delta_v = Estimate(7.0, 6.0, 8.0)
        pdof = Estimate(-0.9, -1.0, -0.8)

    us, si = occupant_line("accord", Vehicle(), US), occupant_line("accord", Vehicle(), SI)
    assert us == occupant_line("accord", Vehicle())  # US customary unless told
    assert "ft/s" in us and "m/s" not in us
    assert "m/s" in si and "ft/s" not in si
    assert " g, y " in us and " g, y " in si


@pytest.mark.parametrize("args", [SINGLE_SYSTEM["severity"], SINGLE_SYSTEM["pole"], SINGLE_SYSTEM["doe"]])
def test_an_unknown_unit_system_is_refused_by_every_command(args):
    result = runner.invoke(app, [*args, "--units", "metric"])
    assert result.exit_code == 2 and result.stdout == ""
    assert "--units = 'metric': use one of us, si" in result.stderr
