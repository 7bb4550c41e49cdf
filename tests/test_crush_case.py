"""Crush evidence in case files and the `invrecon crush` / `invrecon fit-crush` commands."""

import itertools
import json
import math
import re
import tomllib
from pathlib import Path

import jax.numpy as jnp
import pytest
from typer.testing import CliRunner

from invrecon.case import CaseError, load_case, parse_case
from invrecon.cli import app
from invrecon.data.priors import crush_stiffness_prior
from invrecon.models import crush as crush_model
from invrecon.units import INCH, MPH
from invrecon.workflows.damage import analyse_case

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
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
        ({"pdof": "-95 deg"}, F0 + r"\.pdof = '-95 deg': the principal force comes from -95\.0 deg off the "
                              r"outward normal of the damaged front; a force from more than 90 deg off it "
                              r"would pull the front outward"),
        ({"pdof": "181 deg"}, F0 + r"\.pdof = '181 deg': the principal force comes from -179\.0 deg off"),
        ({"c1_end": "front"}, F0 + r"\.c1_end = 'front': the front has no front end; on the front, C1 lies "
                              r"at the 'left' end \(the default\) or the 'right' end"),
        ({"c1_end": "top"}, F0 + r"\.c1_end = 'top': Input should be 'left', 'right', 'front' or 'rear'"),
        ({"depths": ["1 in", "not measured", "2 in", "not measured"]},
         F0 + r"\.depths = .*depths\[1\] is 'not measured' but depths\[2\] is measured; only the last "
              r"depths may be 'not measured'"),
        ({"depths": ["1 in", "2 in", "3 in"] + ["not measured"] * 3},
         F0 + r"\.depths = .*3 depths measured and 3 'not measured'; CRASH3 profiles have 2, 4 or 6"),
        ({"depths": ["not measured"] * 6}, F0 + r"\.depths = .*0 depths measured and 6 'not measured'"),
        ({"depths": ["1 in", "n/a"]}, F0 + r"\.depths\[1\] = 'n/a': "),
        ({"moment_arm": "cg"}, F0 + r"\.moment_arm = 'cg': Input should be 'centroid' or 'impact_centre'"),
        ({"class": "crash3:12"}, F0 + r": class: stiffness class 'crash3:12' is unknown"),
        ({"stiffness": {"A": "300 lbf/in", "B": "50 lbf/in^2"}}, F0 + r": give the crush stiffness"),
        ({"colour": "red"}, F0 + r"\.colour: unknown key"),
    ],
)  # fmt: skip
def test_bad_crush_evidence_names_the_field(change, pattern):
    data = _data()
    data["vehicles"][0]["crush"].update(change)
    with pytest.raises(CaseError, match=pattern):
        parse_case(data)


@pytest.mark.parametrize(
    ("pdof", "form", "angle", "factor"),
    [
        ("-50 deg", "crash3", -50.0, 2.0),
        ("-90 deg", "crash3", -90.0, 2.0),
        ("-50 deg", "revised", -50.0, 1 + 0.55 * math.tan(math.radians(50))),
        ("-65 deg", "revised", -65.0, 1 + 0.55 * math.tan(math.radians(60))),
    ],
)
def test_any_pdof_on_the_face_is_accepted_and_only_the_correction_angle_is_capped(pdof, form, angle, factor):
    """CRASH3 caps the energy-correction angle (45 deg; the revised factor 60 deg); the full PDOF sets
    the moment arm and the direction of the delta-V, and the result says that the angle was capped."""
    data = _data()
    data["vehicles"][0]["crush"].update({"pdof": pdof, "energy_correction": form})
    case = parse_case(data)
    r1, _ = analyse_case(list(case.vehicles))
    limit = 45.0 if form == "crash3" else 60.0
    assert math.degrees(r1.correction_angle) == pytest.approx(angle)
    assert math.degrees(r1.correction_angle_used) == pytest.approx(
        math.copysign(min(abs(angle), limit), angle)
    )
    assert r1.correction_factor == pytest.approx(factor, rel=1e-12)
    if abs(angle) > limit:
        (note,) = r1.notes
        assert f"the principal force is {angle:.1f} deg from the normal of the front" in note
        assert f"factor took {-limit:.0f} deg, its cap" in note
    else:
        assert r1.notes == ()
    # The moment arm and the delta-V direction use the full PDOF.
    x, y = crush_model.damage_centroid(
        jnp.asarray(case.vehicles[0].crush.depths), 60 * INCH, 2 * INCH, 89.8 * INCH, "front"
    )
    theta = math.radians(angle)
    assert r1.moment_arm_signed == pytest.approx(float(-x * math.sin(theta) + y * math.cos(theta)), rel=1e-12)
    longitudinal, lateral = r1.delta_v_components
    assert math.degrees(math.atan2(-lateral, -longitudinal)) == pytest.approx(angle)


def test_no_note_within_the_cap():
    r1, r2 = analyse_case(list(load_case(FRONT_TO_SIDE).vehicles))
    assert r1.notes == r2.notes == ()
    assert r1.correction_angle == r1.correction_angle_used


def _profile_case(**crush):
    data = _data()
    data["vehicles"][0]["crush"].update(crush)
    return parse_case(data)


@pytest.mark.parametrize(
    ("side", "end", "offset"),
    [
        ("front", "right", "2 in"),
        ("rear", "right", "-5 in"),
        ("right", "rear", "0.3 m"),
        ("left", "rear", "-0.2 m"),
    ],
)
def test_c1_at_the_other_end_is_the_reversed_profile(side, end, offset):
    """c1_end at the other end of the face is the same damage as the reversed list at the default end."""
    depths = ["8 in", "13 in", "15 in", "14 in", "11 in", "6 in"]
    pdof = {"front": "-15 deg", "rear": "170 deg", "right": "75 deg", "left": "-100 deg"}[side]
    common = {"side": side, "offset": offset, "pdof": pdof}
    other = _profile_case(**common, depths=depths, c1_end=end)
    default = _profile_case(**common, depths=depths[::-1])
    assert other.vehicles[0].crush.first_end() == end
    assert default.vehicles[0].crush.first_end() == {"front": "left", "rear": "left"}.get(side, "front")
    assert other.vehicles[0].crush.depths == pytest.approx([d * INCH for d in (8, 13, 15, 14, 11, 6)])
    assert other.vehicles[0].crush.model_depths() == default.vehicles[0].crush.depths
    a, b = analyse_case(list(other.vehicles))[0], analyse_case(list(default.vehicles))[0]
    assert a.moment_arm_signed == pytest.approx(b.moment_arm_signed, rel=1e-12)
    assert a.energy == pytest.approx(b.energy, rel=1e-12) and a.delta_v == pytest.approx(b.delta_v, rel=1e-12)
    # The default end is the same as no c1_end.
    same = _profile_case(**common, depths=depths, c1_end=default.vehicles[0].crush.first_end())
    assert same.vehicles[0].crush.model_depths() == same.vehicles[0].crush.depths


@pytest.mark.parametrize("measured", [2, 4])
def test_not_measured_depths_make_a_2_or_4_point_profile(measured):
    depths = ["8 in", "13 in", "15 in", "14 in", "11 in", "6 in"][:measured]
    marked = _profile_case(depths=depths + ["not measured"] * (6 - measured))
    short = _profile_case(depths=depths)
    assert marked.vehicles[0].crush.depths == short.vehicles[0].crush.depths
    assert len(marked.vehicles[0].crush.depths) == measured
    assert analyse_case(list(marked.vehicles))[0].energy == analyse_case(list(short.vehicles))[0].energy
    # Zeros stay zeros: a six-point profile with zero crush at C3..C6.
    zeros = _profile_case(depths=depths + ["0 in"] * (6 - measured))
    assert len(zeros.vehicles[0].crush.depths) == 6
    assert analyse_case(list(zeros.vehicles))[0].energy < analyse_case(list(marked.vehicles))[0].energy


def test_bad_damage_restitution_names_the_field():
    data = _data()
    data["damage"] = {"restitution": 1.2}
    with pytest.raises(
        CaseError, match=r"damage\.restitution = 1\.2: is outside \[0, 1\]: above 1 the collision"
    ):
        parse_case(data)
    data["damage"] = {"restitution": 0.2, "e": 0.1}
    with pytest.raises(CaseError, match=r"damage\.e: unknown key"):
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
    data = FRONT_TO_SIDE.read_text().replace('pdof = "75 deg"', 'pdof = "200 deg"')
    path = tmp_path / "bad.toml"
    path.write_text(data)
    result = runner.invoke(app, ["crush", str(path), "--json"])
    assert result.exit_code == 2
    assert result.stdout == ""
    text = " ".join(result.stderr.split())
    assert "vehicles[1].crush.pdof = '200 deg': the principal force comes from 110.0 deg off" in text
    assert "would pull the right side outward" in text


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


INTERSECTION = ROOT / "cases" / "intersection_honda_crownvic.toml"


def test_cli_crush_json_reports_what_other_programs_print():
    """Per vehicle: the signed moment arm, the yaw-rate change, the delta-V components and the energy
    before correction, consistent with the keys that were there before."""
    case = load_case(FRONT_TO_SIDE)
    payload = json.loads(runner.invoke(app, ["crush", str(FRONT_TO_SIDE), "--json"]).stdout)
    for spec in case.vehicles:
        record = payload["vehicles"][spec.id]
        assert abs(record["moment_arm_signed_m"]) == pytest.approx(record["moment_arm_m"], rel=1e-12)
        assert record["energy_uncorrected_J"] * record["energy_correction_factor"] == pytest.approx(
            record["energy_J"], rel=1e-12
        )
        longitudinal, lateral = record["delta_v_components_mps"]
        assert math.hypot(longitudinal, lateral) == pytest.approx(record["delta_v_mps"], rel=1e-12)
        assert math.degrees(math.atan2(-lateral, -longitudinal)) == pytest.approx(record["pdof_deg"])
        yaw = spec.mass_kg * record["delta_v_mps"] * record["moment_arm_signed_m"] / spec.yaw_inertia
        assert record["delta_yaw_rate_deg_s"] == pytest.approx(math.degrees(yaw), rel=1e-12)
        assert record["energy_correction_angle_deg"] == pytest.approx(-15.0)
        assert record["energy_correction_angle_used_deg"] == pytest.approx(-15.0)
        assert record["moment_arm_through"] == "centroid" and record["notes"] == []
    # The striking car's force, from 15 deg left of ahead through a point right of the centre line
    # and ahead of the CG, yaws it clockwise; the struck car's, from the front right through a point
    # ahead of its CG on the right side, counter-clockwise.
    assert payload["vehicles"]["striking"]["delta_yaw_rate_deg_s"] > 0
    assert payload["vehicles"]["struck"]["delta_yaw_rate_deg_s"] < 0
    assert payload["restitution"] == 0.0 and payload["restitution_source"] == "default: none, as CRASH3"


def test_case_restitution_is_used_and_the_option_overrides_it(tmp_path):
    path = tmp_path / "with_e.toml"
    path.write_text(FRONT_TO_SIDE.read_text().replace("[scene]", "[damage]\nrestitution = 0.2\n\n[scene]"))
    plain = json.loads(runner.invoke(app, ["crush", str(FRONT_TO_SIDE), "--json"]).stdout)
    case = json.loads(runner.invoke(app, ["crush", str(path), "--json"]).stdout)
    option = json.loads(runner.invoke(app, ["crush", str(path), "--json", "--restitution", "0.5"]).stdout)
    assert (case["restitution"], case["restitution_source"]) == (0.2, "damage.restitution")
    assert (option["restitution"], option["restitution_source"]) == (0.5, "--restitution")
    for vid, record in plain["vehicles"].items():
        assert case["vehicles"][vid]["delta_v_mps"] == pytest.approx(1.2 * record["delta_v_mps"], rel=1e-12)
        assert option["vehicles"][vid]["delta_v_mps"] == pytest.approx(1.5 * record["delta_v_mps"], rel=1e-12)


@pytest.mark.parametrize("value", ["1.5", "-0.1", "nan"])
def test_cli_restitution_option_message_matches_its_rule(value):
    result = runner.invoke(app, ["crush", str(FRONT_TO_SIDE), "--json", "--restitution", value])
    assert result.exit_code == 2 and result.stdout == ""
    assert f"--restitution = {float(value)}: is outside [0, 1]" in " ".join(result.stderr.split())


def test_moment_arm_through_the_impact_centre():
    """moment_arm = "impact_centre" takes the arm through [impact]'s point (several published
    worksheets do); the accord's left-side force, normal to the side, has the arm -x of that point."""
    data = _data(INTERSECTION)
    data["vehicles"][0]["crush"]["moment_arm"] = "impact_centre"
    case = parse_case(data)
    centroid = analyse_case(list(load_case(INTERSECTION).vehicles))
    through = analyse_case(list(case.vehicles), impact=case.impact)
    forward, _ = case.impact.vehicles[0].impact_centre
    assert forward == pytest.approx(-6.337 * 0.3048)
    assert through[0].moment_arm_basis == "impact_centre" and centroid[0].moment_arm_basis == "centroid"
    # The force from the left (pdof -90 deg) acts to the right: h_s = -x sin(pdof) + y cos(pdof) = x.
    assert through[0].moment_arm_signed == pytest.approx(forward, rel=1e-12)
    assert through[0].gamma == pytest.approx(
        1 / (1 + forward**2 / (case.vehicles[0].yaw_inertia / case.vehicles[0].mass_kg))
    )
    assert through[0].moment_arm_signed < 0  # behind the CG: a push to the right yaws it anticlockwise
    assert through[0].energy == centroid[0].energy
    assert through[1].moment_arm_signed == centroid[1].moment_arm_signed
    assert through[0].moment_arm != pytest.approx(centroid[0].moment_arm, rel=1e-3)


def test_moment_arm_through_the_impact_centre_needs_an_impact_section(tmp_path):
    data = _data(INTERSECTION)
    data["vehicles"][0]["crush"]["moment_arm"] = "impact_centre"
    del data["impact"], data["solve"]
    case = parse_case(data)
    message = (
        "vehicles[0].crush.moment_arm = 'impact_centre': the case gives no impact centre for vehicle "
        "'accord'; add [impact] with an [[impact.vehicles]] entry id = 'accord' and its impact_centre"
    )
    with pytest.raises(ValueError, match=re.escape(message)):
        analyse_case(list(case.vehicles))
    text = INTERSECTION.read_text()
    text = text[: text.index("[impact]")].replace(
        'side = "left"', 'side = "left"\nmoment_arm = "impact_centre"'
    )
    path = tmp_path / "no_impact.toml"
    path.write_text(text)
    result = runner.invoke(app, ["crush", str(path), "--json"])
    assert result.exit_code == 2 and result.stdout == ""
    assert message in " ".join(result.stderr.split())


@pytest.mark.parametrize(
    ("doc", "heading"),
    [("case-files.md", "## Crush evidence"), ("crush.md", "## Crush evidence in a case file")],
)
def test_the_documented_crush_tables_are_valid(doc, heading):
    text = (ROOT / "docs" / doc).read_text(encoding="utf-8")
    block = re.search(r"```toml\n(.*?)```", text[text.index(heading) :], re.S).group(1)
    example = tomllib.loads(block)
    data = _data()
    data["damage"] = example["damage"]
    side = example["vehicles"]["crush"]["side"]
    target = 0 if side == "front" else 1
    data["vehicles"][target]["crush"] = example["vehicles"]["crush"]
    case = parse_case(data, doc)
    assert case.damage.restitution == 0.1
    assert analyse_case(list(case.vehicles), case.damage.restitution)[target].energy > 0


def test_an_impact_centre_away_from_the_damage_is_named_in_a_warning_that_reaches_the_solve(tmp_path):
    """The impulse acts where the vehicles crushed: every bundled case's impact centre lies within
    its deepest crush of the damaged part of the face (no warning); the intersection case with the
    Accord's crush moved to the right side puts its centre 1.68 m from it, which the crush analysis
    and the solve say."""
    for path in sorted(CASES.glob("*.toml")):
        try:
            case = load_case(path)
        except CaseError:
            continue  # not a case file (the DOE factors)
        for result in analyse_case(list(case.vehicles), 0.0, case.impact):
            assert not [w for w in result.warnings if "impact centre" in w], path.name
    intersection = CASES / "intersection_honda_crownvic.toml"
    moved = tmp_path / "moved.toml"
    text = intersection.read_text(encoding="utf-8")
    assert text.count('side = "left"') == 1
    moved.write_text(text.replace('side = "left"', 'side = "right"'), encoding="utf-8")
    case = load_case(moved)
    accord = analyse_case(list(case.vehicles), 0.0, case.impact)[0]
    warning = (
        "vehicles[0].crush: the impact centre of its [impact] entry, (-1.932, -0.824) m from the CG, "
        "lies 1.68 m from the damaged part of the right side (1.219 m wide at offset -1.829 m, 0.420 m "
        "deep at most)"
    )
    assert len(accord.warnings) == 1 and accord.warnings[0].startswith(warning)
    solved = runner.invoke(app, ["solve", str(moved), "--method", "crash3", "--json"])
    assert solved.exit_code == 0, solved.output
    assert json.loads(solved.stdout)["warnings"] == list(accord.warnings)
    # A profile of zeros (its energy the G term alone) is said by the solve too, as by the crush.
    zeros = tmp_path / "zeros.toml"
    depths = 'depths = ["3.31 in", "9.93 in", "14.89 in", "16.55 in", "13.24 in", "6.62 in"]'
    assert depths in text
    zeros.write_text(text.replace(depths, 'depths = ["0 in", "0 in", "0 in", "0 in", "0 in", "0 in"]'))
    solved = runner.invoke(app, ["solve", str(zeros), "--method", "crash3", "--json"])
    assert solved.exit_code == 0, solved.output
    (said,) = json.loads(solved.stdout)["warnings"]
    assert said.startswith("vehicles[0].crush.depths: every depth is 0, so no residual crush was measured")
