"""The simulate and spin2 commands: JSON keys, plots, exit codes and messages; help texts."""

import json
import math
import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

from invrecon.case import load_case
from invrecon.cli import app
from invrecon.units import FOOT

from .conftest import ACCORD, INTERSECTION

runner = CliRunner()


def test_simulate_json_has_the_contracted_keys():
    result = runner.invoke(app, ["simulate", str(ACCORD), "--json"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    rest = payload["vehicles"]["accord"]["rest"]
    assert set(rest) == {"x_m", "y_m", "heading_deg", "time_s"}
    assert 18.3 <= rest["x_m"] / FOOT <= 36.6
    # Continuous heading: close to three turns clockwise, not wrapped into [-180, 180).
    assert -1055.0 <= rest["heading_deg"] <= -950.0


def test_simulate_dt_override_and_plot(tmp_path):
    picture = tmp_path / "accord.png"
    result = runner.invoke(app, ["simulate", str(ACCORD), "--json", "--dt", "0.005", "--plot", str(picture)])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert payload["vehicles"]["accord"]["dt_s"] == 0.005
    assert picture.stat().st_size > 20_000
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_case_file_chooses_where_the_stop_is_taken(tmp_path):
    """By default the rest is located within the step that meets the stop criteria, so the time to
    rest is not a whole number of steps; ``stop = "end_of_step"`` takes EDSMAC4's step end. A value
    outside the two is an error naming the key."""
    rests = {}
    for stop in ("located", "end_of_step"):
        path = tmp_path / f"{stop}.toml"
        path.write_text(ACCORD.read_text().replace("[simulation]\n", f'[simulation]\nstop = "{stop}"\n'))
        result = runner.invoke(app, ["simulate", str(path), "--json"])
        assert result.exit_code == 0, result.output
        rests[stop] = json.loads(result.stdout)["vehicles"]["accord"]["rest"]
    steps = round(rests["end_of_step"]["time_s"] / 0.01)
    assert rests["end_of_step"]["time_s"] / 0.01 == pytest.approx(steps, abs=1e-6)
    assert steps - 1 < rests["located"]["time_s"] / 0.01 < steps
    assert abs(rests["located"]["x_m"] - rests["end_of_step"]["x_m"]) < 1e-3
    path = tmp_path / "bad.toml"
    path.write_text(ACCORD.read_text().replace("[simulation]\n", '[simulation]\nstop = "interpolated"\n'))
    result = runner.invoke(app, ["simulate", str(path), "--json"])
    assert result.exit_code == 2
    assert "simulation.stop" in result.stderr


def test_simulate_table_for_people():
    result = runner.invoke(app, ["simulate", str(ACCORD)])
    assert result.exit_code == 0
    assert "accord" in result.stdout
    assert "heading (deg)" in result.stdout


def test_spin2_json():
    result = runner.invoke(app, ["spin2", str(ACCORD), "--json"])
    assert result.exit_code == 0, result.output
    accord = json.loads(result.stdout)["vehicles"]["accord"]
    # From EDSMAC4's rest position SPIN2 lands within 15% of the separation speed that made it.
    true_speed = math.hypot(59.04, 18.17) * FOOT
    assert abs(accord["separation_speed_mps"] - true_speed) / true_speed < 0.15
    assert accord["yaw_rate_deg_s"] < 0


def test_bad_case_exits_2_naming_the_field(tmp_path):
    text = ACCORD.read_text().replace('cg_height = "21.13 in"', 'cg_height = "-21.13 in"')
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert tomllib.loads(text)["vehicles"][0]["cg_height"] == "-21.13 in"
    result = runner.invoke(app, ["simulate", str(path), "--json"])
    assert result.exit_code == 2
    assert result.stdout == ""
    assert "vehicles[0].cg_height = '-21.13 in'" in result.stderr
    assert "greater than or equal to 0" in result.stderr


def test_bad_dt_exits_2():
    result = runner.invoke(app, ["simulate", str(ACCORD), "--dt", "0"])
    assert result.exit_code == 2
    assert "--dt" in result.stderr


def test_case_without_separation_is_a_clear_error(tmp_path):
    text = ACCORD.read_text()
    start = text.index("[vehicles.separation]")
    end = text.index("# The rest used as evidence")
    path = tmp_path / "no_separation.toml"
    path.write_text(text[:start] + text[end:])
    result = runner.invoke(app, ["simulate", str(path)])
    assert result.exit_code == 2
    assert "separation" in result.stderr


def test_simulate_from_the_impact_is_the_solves_forward_chain(tmp_path):
    """Without separation states, each vehicle starts from ``[impact]`` at its speeds, at its CG
    position at impact: the intersection case's rest evidence is that chain at its ``[impact]``
    values, rounded to 0.01 ft and 0.01 deg (the case's header)."""
    result = runner.invoke(app, ["simulate", str(INTERSECTION), "--json"])
    assert result.exit_code == 0, result.output
    runs = json.loads(result.stdout)["vehicles"]
    impact = json.loads(runner.invoke(app, ["impact", str(INTERSECTION), "--json"]).stdout)["vehicles"]
    case = load_case(INTERSECTION)
    for spec, at in zip(case.vehicles, case.solve.vehicles, strict=True):
        run = runs[spec.id]
        assert run["from_impact"] and run["stopped"]
        start = run["separation"]
        assert (start["x_m"], start["y_m"]) == pytest.approx(at.position, abs=1e-12)
        np.testing.assert_allclose(start["velocity_mps"], impact[spec.id]["post_velocity_mps"], rtol=1e-9)
        assert start["yaw_rate_deg_s"] == pytest.approx(impact[spec.id]["post_yaw_rate_deg_s"], rel=1e-9)
        assert run["evidence_miss_m"] < math.hypot(0.005, 0.005) * FOOT
        assert abs(run["rest"]["heading_deg"] - math.degrees(spec.rest.heading)) < 0.006
    # Without [solve] (no positions at impact), the first vehicle sits at the origin and the second
    # is placed by the impact geometry: here the same positions, so the same rests.
    text = INTERSECTION.read_text()
    bare = tmp_path / "no_solve.toml"
    bare.write_text(text[: text.index("[solve]")])
    result = runner.invoke(app, ["simulate", str(bare), "--json"])
    assert result.exit_code == 0, result.output
    for vehicle_id, run in json.loads(result.stdout)["vehicles"].items():
        assert run["rest"] == pytest.approx(runs[vehicle_id]["rest"], rel=1e-9, abs=1e-9)
    # The table says where the runs started.
    table = runner.invoke(app, ["simulate", str(bare)]).stdout
    assert "Separation from the impact" in table and "-10.25" in table
    # A vehicle without the spin-out's data cannot be simulated from the impact either.
    chassisless = tmp_path / "chassisless.toml"
    chassisless.write_text(bare.read_text().replace('cg_height = "21.13 in"\n', "", 1))
    result = runner.invoke(app, ["simulate", str(chassisless)])
    assert result.exit_code == 2
    assert "vehicles (id 'accord').cg_height: missing" in " ".join(result.stderr.split())


def test_a_case_with_separation_states_starts_from_them():
    result = runner.invoke(app, ["simulate", str(ACCORD), "--json"])
    run = json.loads(result.stdout)["vehicles"]["accord"]
    assert run["from_impact"] is False
    assert set(run["separation"]) == {"x_m", "y_m", "heading_deg", "velocity_mps", "yaw_rate_deg_s"}
    speed = math.hypot(*run["separation"]["velocity_mps"])
    assert speed == pytest.approx(math.hypot(59.04, 18.17) * FOOT, rel=1e-3)


@pytest.mark.parametrize(
    ("command", "text"),
    [
        (["simulate"], "Integration step [s]"),
        (["simulate"], "[vehicles.separation]"),
        (["roadside", "rollover"], "[seed 000, eq. 193"),
        (["score"], "[solve.truth]"),
        (["severity"], "triangle, tipped [half-sine]"),
    ],
)
def test_help_keeps_the_bracketed_words(command, text):
    """Help texts are not read as markup: a unit, a case-file table or a default in brackets stays."""
    result = runner.invoke(app, [*command, "--help"])
    assert result.exit_code == 0
    assert text in " ".join(result.stdout.split())
