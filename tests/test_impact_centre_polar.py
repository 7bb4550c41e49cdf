"""The impact centre given as a distance and an angle from the vehicle axis (``impact_centre_polar``)."""

import json
import math
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from invrecon.case import CaseError, parse_case
from invrecon.cli import app
from invrecon.units import FOOT

ROOT = Path(__file__).resolve().parents[1]
INTERSECTION = ROOT / "cases" / "intersection_honda_crownvic.toml"
runner = CliRunner()


def _data():
    return tomllib.loads(INTERSECTION.read_text())


def _polar(entry: dict, **polar) -> dict:
    entry = dict(entry)
    del entry["impact_centre"]
    entry["impact_centre_polar"] = polar
    return entry


def test_the_worksheet_point_reproduces_the_cartesian_centre():
    """SAE 2020-01-0639's worksheet prints the Honda's impact centre as 6.89 ft at 156.89 deg,
    towards the left: (-6.337, -2.704) ft, the case's Cartesian values, to their printed 0.001 ft."""
    data = _data()
    data["impact"]["vehicles"][0] = _polar(
        data["impact"]["vehicles"][0], distance="6.89 ft", angle="156.89 deg"
    )
    forward, right = parse_case(data).impact.vehicles[0].impact_centre
    assert forward / FOOT == pytest.approx(-6.337, abs=1e-3)
    assert right / FOOT == pytest.approx(-2.704, abs=1e-3)


@pytest.mark.parametrize(
    ("angle", "expected"),
    [("0 deg", (1.0, 0.0)), ("90 deg", (0.0, -1.0)), ("-90 deg", (0.0, 1.0)), ("180 deg", (-1.0, 0.0))],
)
def test_the_angle_is_positive_towards_the_left(angle, expected):
    data = _data()
    data["impact"]["vehicles"][1] = _polar(data["impact"]["vehicles"][1], distance="1.5 m", angle=angle)
    point = parse_case(data).impact.vehicles[1].impact_centre
    assert point == pytest.approx((1.5 * expected[0], 1.5 * expected[1]), abs=1e-12)


def test_impact_with_the_polar_centre_matches_the_cartesian_case(tmp_path):
    text = INTERSECTION.read_text().replace(
        'impact_centre = ["-6.337 ft", "-2.704 ft"]',
        f'impact_centre_polar = {{ distance = "{math.hypot(6.337, 2.704)!r} ft", '
        f'angle = "{math.degrees(math.atan2(2.704, -6.337))!r} deg" }}',
    )
    path = tmp_path / "polar.toml"
    path.write_text(text)
    polar = runner.invoke(app, ["impact", str(path), "--json"])
    cartesian = runner.invoke(app, ["impact", str(INTERSECTION), "--json"])
    assert polar.exit_code == 0, polar.output
    a, b = json.loads(polar.stdout), json.loads(cartesian.stdout)
    assert a["energy_loss_J"]["total"] == pytest.approx(b["energy_loss_J"]["total"], rel=1e-9)
    for vid in ("accord", "crown_victoria"):
        assert a["vehicles"][vid]["post_yaw_rate_deg_s"] == pytest.approx(
            b["vehicles"][vid]["post_yaw_rate_deg_s"], rel=1e-9
        )


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        (
            {"impact_centre_polar": {"distance": "6.89 ft", "angle": "156.89 deg"}},
            r"impact\.vehicles\[0\]: give exactly one of impact_centre = \[forward, right\] and "
            r"impact_centre_polar = \{distance, angle\} \(angle from the forward axis, positive towards "
            r"the left\)",
        ),
        (
            {"impact_centre": None, "impact_centre_polar": {"distance": "-1 ft", "angle": "10 deg"}},
            r"impact\.vehicles\[0\]\.impact_centre_polar\.distance = '-1 ft': -0\.3048 m is out of range; it "
            r"must be greater than or equal to 0 m and at most 30 m",
        ),
        (
            {"impact_centre": None, "impact_centre_polar": {"distance": "1 ft", "angle": "400 deg"}},
            r"impact\.vehicles\[0\]\.impact_centre_polar\.angle = '400 deg': 400 deg is out of range",
        ),
        (
            {"impact_centre": None, "impact_centre_polar": {"distance": "1 ft"}},
            r"impact\.vehicles\[0\]\.impact_centre_polar\.angle: required field is missing",
        ),
        (
            {"impact_centre": None, "impact_centre_polar": {"distance": "1 ft", "angle": "1 deg", "side": 1}},
            r"impact\.vehicles\[0\]\.impact_centre_polar\.side: unknown key",
        ),
        ({"impact_centre": None}, r"impact\.vehicles\[0\]: give exactly one of impact_centre"),
    ],
)
def test_bad_polar_centre_names_the_field(change, pattern):
    data = _data()
    entry = data["impact"]["vehicles"][0]
    entry.update(change)
    for key in [k for k, v in entry.items() if v is None]:
        del entry[key]
    with pytest.raises(CaseError, match=pattern):
        parse_case(data)
