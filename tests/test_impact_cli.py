"""The [impact] case section and ``invrecon impact``: the worksheet case end to end, and bad input."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from invrecon.case import CaseError, load_case, parse_case
from invrecon.cli import app
from invrecon.units import FOOT, MPH, POUND_FORCE
from invrecon.workflows.impact import planar_impact_inputs

CASE = Path(__file__).resolve().parents[1] / "cases" / "sae_2020_0639_pim_honda_crownvic.toml"
FT_LB = POUND_FORCE * FOOT
runner = CliRunner()


def case_data() -> dict:
    return tomllib.loads(CASE.read_text(encoding="utf-8"))


def run(*args: str):
    return runner.invoke(app, ["impact", *args])


def test_case_file_reproduces_the_worksheet_through_the_cli():
    result = run(str(CASE), "--json")
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    accord, ford = out["vehicles"]["accord"], out["vehicles"]["crown_victoria"]
    # printed values of SAE 2020-01-0639 Appendix A (y flips: the worksheet draws y north)
    assert accord["post_velocity_mps"][0] / FOOT == pytest.approx(18.17, abs=0.005)
    assert -accord["post_velocity_mps"][1] / FOOT == pytest.approx(59.04, abs=0.005)
    assert ford["post_velocity_mps"][0] / FOOT == pytest.approx(59.10, abs=0.005)
    assert -accord["post_yaw_rate_deg_s"] == pytest.approx(436.43, rel=1e-4)
    assert -ford["post_yaw_rate_deg_s"] == pytest.approx(206.45, abs=0.01)
    assert accord["delta_v_mps"] / MPH == pytest.approx(15.8, abs=0.05)
    assert ford["delta_v_mps"] / MPH == pytest.approx(12.4, abs=0.05)
    long, lat = (x / MPH for x in accord["delta_v_components_mps"])
    assert (abs(long), abs(lat)) == (pytest.approx(9.77, abs=0.005), pytest.approx(12.39, abs=0.005))
    assert accord["pdof_deg"] == pytest.approx(-51.7, abs=0.05) and accord["clock"] == 10
    assert ford["pdof_deg"] == pytest.approx(38.3, abs=0.05) and ford["clock"] == 1
    assert [p / POUND_FORCE for p in out["impulse_Ns"]] == [
        pytest.approx(1798.7, abs=0.05),
        pytest.approx(1418.5, abs=0.05),
    ]
    energy = out["energy_loss_J"]
    assert energy["total"] / FT_LB == pytest.approx(111_414.8, rel=1e-4)
    assert energy["normal"] / FT_LB == pytest.approx(59_382.3, rel=1e-4)
    assert energy["tangential"] / FT_LB == pytest.approx(52_032.3, rel=1e-4)
    assert out["mu0"] == pytest.approx(0.789, abs=5e-4)


def test_human_output_and_plot(tmp_path):
    plot = tmp_path / "impact.png"
    result = run(str(CASE), "--plot", str(plot))
    assert result.exit_code == 0, result.output
    assert "1798.7" in result.stdout and "-51.7" in result.stdout
    assert plot.stat().st_size > 10_000


def test_speed_or_velocity_and_ratio_forms_agree():
    data = case_data()
    base = planar_impact_inputs(parse_case(data))
    data["impact"]["vehicles"][0].pop("speed")
    data["impact"]["vehicles"][0]["velocity"] = ["0 ft/s", "-73.363 ft/s"]
    data["impact"].pop("impulse_ratio_fraction")
    data["impact"]["impulse_ratio"] = 0.5
    vehicle1, _, keywords = planar_impact_inputs(parse_case(data))
    assert [float(v) for v in vehicle1.velocity] == pytest.approx([float(v) for v in base[0].velocity])
    assert keywords["impulse_ratio"] == 0.5 and "impulse_ratio_fraction" not in keywords


def edited_case(tmp_path, old: str, new: str) -> Path:
    """The worksheet case with one unique piece of text replaced."""
    text = CASE.read_text(encoding="utf-8")
    assert text.count(old) == 1
    path = tmp_path / "case.toml"
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


FORD_CENTRE = 'impact_centre = ["7.546 ft", "0 ft"]'


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "restitution = 0.100",
            "restitution = 1.2",
            "impact.restitution = 1.2: is outside [0, 1]: above 1 the collision would create kinetic energy",
        ),
        (
            FORD_CENTRE,
            'impact_centre = ["12 ft", "0 ft"]',
            "impact.vehicles[1].impact_centre = (3.658, 0.000) m lies 1.33 m outside",
        ),
        (
            'crush_plane_angle = "0 deg"',
            'crush_plane_angle = "180 deg"',
            "impact: the impact centres are separating, not approaching",
        ),
        (
            'id = "crown_victoria"\n# The worksheet',
            'id = "ford"\n# The worksheet',
            "impact.vehicles[1].id = 'ford': no vehicle has this id; the case has accord, crown_victoria",
        ),
        ('mass = "99.01 slug"', 'mass = "-3 slug"', "vehicles[0].mass"),
        (
            "impulse_ratio_fraction = 1.0",
            "impulse_ratio_fraction = 1.0\nimpulse_ratio = 0.3",
            "give exactly one of impulse_ratio (mu) and impulse_ratio_fraction",
        ),
        (
            "impulse_ratio_fraction = 1.0",
            "impulse_ratio_fraction = 4.0",
            "impact.impulse_ratio = 3.155 creates",
        ),
        (
            "restitution = 0.100",
            "restitution = 0.100\nrestitutoin = 0.1",
            "impact.restitutoin: unknown key",
        ),
    ],
)
def test_bad_input_exits_2_naming_the_field(tmp_path, old, new, message):
    result = run(str(edited_case(tmp_path, old, new)), "--json")
    assert result.exit_code == 2
    assert result.stdout == ""
    assert message in " ".join(result.stderr.split())


def test_case_without_impact_section_is_a_clear_error(tmp_path):
    text = CASE.read_text(encoding="utf-8")
    path = tmp_path / "case.toml"
    path.write_text(text[: text.index("[impact]")], encoding="utf-8")
    assert load_case(path).impact is None
    result = run(str(path))
    assert result.exit_code == 2
    assert "impact: the case has no [impact] section" in result.stderr


def test_restitution_error_from_the_loader():
    data = case_data()
    data["impact"]["restitution"] = -0.5
    with pytest.raises(CaseError, match=r"impact\.restitution = -0\.5: is outside \[0, 1\]"):
        parse_case(data)
    assert math.isclose(parse_case(case_data()).impact.restitution, 0.1)


def _entry_point(*args: str):
    """``invrecon ARGS`` as the installed script runs it (:func:`invrecon.cli.main`), in a fresh
    process whose exit handlers print "teardown" on stderr if the interpreter's exit runs them."""
    script = "\n".join(
        [
            "import atexit, sys",
            "from invrecon.cli import main",
            "atexit.register(lambda: print('teardown', file=sys.stderr))",
            f"sys.argv = ['invrecon', *{list(args)!r}]",
            "main()",
        ]
    )
    environment = os.environ | {"INVRECON_CACHE_DIR": "off"}
    return subprocess.run([sys.executable, "-c", script], env=environment, capture_output=True, text=True)


def test_the_script_ends_a_command_that_ran_jax_at_once_with_its_output_and_exit_code(tmp_path):
    done = _entry_point("impact", str(CASE), "--json")
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout) == json.loads(run(str(CASE), "--json").stdout)
    assert "teardown" not in done.stderr

    separating = edited_case(tmp_path, 'crush_plane_angle = "0 deg"', 'crush_plane_angle = "180 deg"')
    refused = _entry_point("impact", str(separating), "--json")
    assert refused.returncode == 2
    assert refused.stdout == ""
    assert "impact: the impact centres are separating, not approaching" in " ".join(refused.stderr.split())
    assert "teardown" not in refused.stderr

    # --help imports no JAX: the process ends the usual way.
    helped = _entry_point("impact", "--help")
    assert helped.returncode == 0
    assert "teardown" in helped.stderr
