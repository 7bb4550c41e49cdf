"""--units on the commands' tables: US customary by default, SI on request, JSON unchanged."""

from pathlib import Path

import pytest
from typer.testing import CliRunner

from invrecon.cli import app

CASES = Path(__file__).resolve().parents[1] / "cases"
runner = CliRunner()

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
