"""Crush evidence in case files and the `invrecon crush` / `invrecon fit-crush` commands."""

import itertools
import json
import math
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from invrecon.case import CaseError, load_case, parse_case
from invrecon.cli import app
from invrecon.data.priors import crush_stiffness_prior
from invrecon.units import INCH, MPH
from invrecon.workflows.damage import analyse_case

ROOT = Path(__file__).resolve().parents[1]
BARRIER = ROOT / "cases" / "frontal_barrier_accord_2001.toml"
FRONT_TO_SIDE = ROOT / "cases" / "front_to_side_crash3_class3_class4.toml"
NHTSA = ROOT / "data" / "nhtsa_frontal_rigid_barrier_tests.csv"
runner = CliRunner()


def _data(path=FRONT_TO_SIDE):
    return tomllib.loads(path.read_text())


def _hand_energy(depths, width, A, B, G=None):
    """Seed 001 eq. 5 by hand: the energy density A c + B c^2 / 2 + G integrated across the width of
    a piecewise-linear profile, segment by segment: h [A (c1 + c2)/2 + B (c1^2 + c1 c2 + c2^2)/6 + G]."""
    G = A**2 / (2 * B) if G is None else G
    h = width / (len(depths) - 1)
    return sum(
        h * (A * (c1 + c2) / 2 + B * (c1 * c1 + c1 * c2 + c2 * c2) / 6 + G)
        for c1, c2 in itertools.pairwise(depths)
    )


def test_barrier_case_energy_matches_the_hand_integral():
    case = load_case(BARRIER)
    evidence = case.vehicles[0].crush
    assert evidence.depths == pytest.approx([0.25, 0.437, 0.456, 0.439, 0.377, 0.273])
    expected = _hand_energy(evidence.depths, 1.787, 63353.0, 849165.0)
    (result,) = analyse_case(list(case.vehicles))
    assert result.energy == pytest.approx(expected, rel=1e-12)
    assert result.ees == pytest.approx(math.sqrt(2 * expected / 1520.0), rel=1e-12)
    # Within 15% of the tested 48.1 km/h (the fit's largest residual is this test's).
    assert result.ees == pytest.approx(48.1 / 3.6, rel=0.15)


def test_front_to_side_case():
    case = load_case(FRONT_TO_SIDE)
    r1, r2 = analyse_case(list(case.vehicles))
    v1, v2 = case.vehicles
    # Momentum: M1 dV1 = M2 dV2 (eqs. 35, 36); energy with the 15 deg CRASH3 correction.
    assert v1.mass_kg * r1.delta_v == pytest.approx(v2.mass_kg * r2.delta_v, rel=1e-12)
    assert r1.correction_factor == pytest.approx(1 + math.tan(math.radians(15)) ** 2)
    prior = crush_stiffness_prior(3, "front")
    plain = _hand_energy([d * INCH for d in (8, 13, 15, 14, 11, 6)], 60 * INCH, prior.A, prior.B, prior.G)
    assert r1.energy == pytest.approx(r1.correction_factor * plain, rel=1e-12)
    assert math.degrees(r2.pdof) == pytest.approx(75.0)
    assert 0 < r1.gamma < 1 and 0 < r2.gamma <= 1
    # Restitution scales both delta-V by (1 + e).
    e1, e2 = analyse_case(list(case.vehicles), restitution=0.2)
    assert e1.delta_v == pytest.approx(1.2 * r1.delta_v) and e2.energy == r2.energy


F0 = r"vehicles\[0\]\.crush"


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        ({"depths": ["1 in"] * 7}, F0 + r"\.depths = .*7 values given; CRASH3 profiles have 2, 4 or 6"),
        ({"depths": ["1 in", "-2 in"]}, F0 + r"\.depths = .*depths\[1\] = -0\.0508 m is negative"),
        ({"width": "0 in"}, F0 + r"\.width = '0 in': the damage width L must be positive"),
        ({"pdof": "-50 deg"}, F0 + r"\.pdof = '-50 deg': the principal force is -50\.0 deg.*45 deg"),
        ({"pdof": "-50 deg", "energy_correction": "revised"}, None),
        ({"pdof": "-65 deg", "energy_correction": "revised"}, F0 + r"\.pdof.*60 deg"),
        ({"class": "crash3:12"}, F0 + r": class: stiffness class 'crash3:12' is unknown"),
        ({"stiffness": {"A": "300 lbf/in", "B": "50 lbf/in^2"}}, F0 + r": give the crush stiffness"),
        ({"colour": "red"}, F0 + r"\.colour: unknown key"),
    ],
)  # fmt: skip
def test_bad_crush_evidence_names_the_field(change, pattern):
    data = _data()
    data["vehicles"][0]["crush"].update(change)
    if pattern is None:
        assert parse_case(data).vehicles[0].crush.energy_correction == "revised"
        return
    with pytest.raises(CaseError, match=pattern):
        parse_case(data)


def test_damage_wider_than_the_face_is_refused():
    data = _data()
    data["vehicles"][0]["crush"]["width"] = "100 in"
    case = parse_case(data)
    with pytest.raises(ValueError, match=r"vehicles\[0\]\.crush\.width = 2\.54 m.*beyond"):
        analyse_case(list(case.vehicles))


def test_cli_crush_json():
    result = runner.invoke(app, ["crush", str(FRONT_TO_SIDE), "--json"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    striking = payload["vehicles"]["striking"]
    assert set(striking) >= {"energy_J", "ees_mps", "delta_v_mps", "pdof_deg"}
    assert striking["pdof_deg"] == pytest.approx(-15.0)
    assert 10 * MPH < striking["delta_v_mps"] < 25 * MPH


def test_cli_crush_bad_case(tmp_path):
    data = FRONT_TO_SIDE.read_text().replace('pdof = "75 deg"', 'pdof = "150 deg"')
    path = tmp_path / "bad.toml"
    path.write_text(data)
    result = runner.invoke(app, ["crush", str(path), "--json"])
    assert result.exit_code == 2
    assert result.stdout == ""
    assert "vehicles[1].crush.pdof" in result.stderr and "45 deg" in result.stderr


def test_cli_fit_crush_json_and_plot(tmp_path):
    plot = tmp_path / "fit.png"
    args = ["fit-crush", str(NHTSA), "--vehicle", "1986 ford taurus", "--json", "--plot", str(plot)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    (fit,) = payload["fits"]
    assert fit["vehicle"] == "1986 FORD TAURUS" and fit["tests"] == 5
    for key in ("b0_mps", "b1_per_s", "A_N_per_m", "B_N_per_m2", "G_N", "cov_AB"):
        assert math.isfinite(fit[key])
    assert set(fit["stderr"]) == {"b0_mps", "b1_per_s", "A_N_per_m", "B_N_per_m2", "G_N"}
    assert len(fit["residuals_mps"]) == 5
    assert fit["closed_form"]["b1_per_s"] == pytest.approx(fit["b1_per_s"], rel=0.01)
    assert any(r["test_no"] == 4417 for r in payload["rejected_rows"])
    assert plot.stat().st_size > 10_000


def test_cli_fit_crush_single_test():
    one = ["fit-crush", str(NHTSA), "--vehicle", "1979 volkswagen rabbit"]
    free = runner.invoke(app, [*one, "--json"])
    assert free.exit_code == 2 and free.stdout == ""
    assert "--intercept free" in free.stderr and "1 usable test" in free.stderr
    forced = runner.invoke(app, [*one, "--intercept", "forced", "--b0", "8 km/h", "--json"])
    assert forced.exit_code == 0
    assert "highly unreliable" in forced.stderr
    (fit,) = json.loads(forced.stdout)["fits"]
    assert fit["b0_mps"] == pytest.approx(8 / 3.6) and fit["stderr"]["b1_per_s"] is None


def test_cli_fit_crush_bad_options():
    bad = runner.invoke(app, ["fit-crush", str(NHTSA), "--intercept", "natural"])
    assert bad.exit_code == 2 and "--intercept 'natural'" in bad.stderr
    bad = runner.invoke(app, ["fit-crush", str(NHTSA), "--vehicle", "no such car"])
    assert bad.exit_code == 2 and "--vehicle 'no such car'" in bad.stderr
    bad = runner.invoke(app, ["fit-crush", str(NHTSA), "--b0", "5 kg", "--intercept", "forced"])
    assert bad.exit_code == 2 and "--b0 = '5 kg'" in bad.stderr
