"""Case files: schema, units, every error at once naming the field, and the documented example."""

import math
import re
import tomllib

import pytest

from invrecon.case import CaseError, load_case, parse_case
from invrecon.units import FOOT, POUND_FORCE, STANDARD_GRAVITY, UnitError, to_si
from invrecon.workflows.inputs import vehicle_model

from .conftest import ACCORD, ROOT


def _accord_data():
    return tomllib.loads(ACCORD.read_text())


def test_accord_case_converts_to_si(accord_case):
    spec = accord_case.vehicles[0]
    assert spec.mass_kg == pytest.approx(3186 * POUND_FORCE / STANDARD_GRAVITY)
    assert spec.yaw_inertia == pytest.approx(2000 * POUND_FORCE * FOOT)
    assert spec.separation.heading == pytest.approx(-math.pi / 2)
    assert spec.separation.yaw_rate == pytest.approx(math.radians(-436.43))
    assert spec.wheels.lr.condition == "locked"
    vehicle = vehicle_model(spec)
    assert float(vehicle.wheelbase) == pytest.approx(107 * 0.0254)
    assert float(vehicle.static_wheel_loads().sum()) == pytest.approx(3186 * POUND_FORCE)
    assert len(spec.published_rest) == 3


@pytest.mark.parametrize(
    ("text", "kind", "expected"),
    [
        ("3186 lb", "force", 3186 * POUND_FORCE),
        ("3186 lbf", "mass", 3186 * POUND_FORCE / STANDARD_GRAVITY),
        ("42.1 mph", "speed", 42.1 * 0.44704),
        ("13000 lb/rad", "cornering_stiffness", 13000 * POUND_FORCE),
        (12.5, "length", 12.5),
    ],
)
def test_quantities_parse_to_si(text, kind, expected):
    assert to_si(text, kind) == pytest.approx(expected)


def test_a_wrong_dimension_names_what_was_expected():
    with pytest.raises(UnitError, match=r"expected speed \(m/s\)"):
        to_si("3 m", "speed")


def test_every_error_of_a_file_is_reported_at_once_with_its_field():
    data = _accord_data()
    vehicle = data["vehicles"][0]
    vehicle["mass"] = "-5 kg"
    vehicle["tires"]["cornering_stiffness"] = "13000 ft"
    vehicle["wheelz"] = {}
    vehicle["wheels"]["lr"]["condition"] = "flat"
    data["scene"]["friction"] = 0.0
    with pytest.raises(CaseError) as caught:
        parse_case(data, "accord.toml")
    messages = caught.value.messages
    text = "\n".join(messages)
    assert all(m.startswith("accord.toml: ") for m in messages)
    assert "vehicles[0].mass = '-5 kg'" in text
    assert "vehicles[0].tires.cornering_stiffness = '13000 ft'" in text
    assert "expected cornering_stiffness" in text
    assert "vehicles[0].wheelz: unknown key" in text
    assert "vehicles[0].wheels.lr.condition = 'flat'" in text
    assert "scene.friction = 0.0" in text
    assert len(messages) >= 5


def test_mass_and_weight_are_exclusive():
    data = _accord_data()
    data["vehicles"][0]["mass"] = "1445 kg"
    with pytest.raises(CaseError, match=r"vehicles\[0\].*exactly one of mass or weight"):
        parse_case(data)


def test_schema_version_is_required_and_checked():
    data = _accord_data()
    del data["schema"]
    with pytest.raises(CaseError, match="must start with schema = 1"):
        parse_case(data)
    data["schema"] = 2
    with pytest.raises(CaseError, match="schema = 2 is not supported"):
        parse_case(data)


def test_duplicate_vehicle_ids_are_refused():
    data = _accord_data()
    data["vehicles"].append(dict(data["vehicles"][0]))
    with pytest.raises(CaseError, match="'accord' is used twice"):
        parse_case(data)


def test_geometry_must_be_consistent():
    data = _accord_data()
    data["vehicles"][0]["cg_to_front"] = "200 in"
    with pytest.raises(CaseError, match=r"cg_to_front .* is not less than length"):
        parse_case(data)


def test_slip_only_on_a_braked_wheel():
    data = _accord_data()
    data["vehicles"][0]["wheels"]["rr"]["slip"] = 0.05
    with pytest.raises(CaseError, match=r"wheels\.rr.*only to condition = 'braked'"):
        parse_case(data)


def test_missing_file_and_bad_toml_are_case_errors(tmp_path):
    with pytest.raises(CaseError, match="cannot be read"):
        load_case(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("schema = 1\n[scene\n")
    with pytest.raises(CaseError, match="not valid TOML"):
        load_case(bad)


def test_documented_complete_example_is_a_valid_case():
    doc = (ROOT / "docs" / "case-files.md").read_text()
    section = doc[doc.index("## A complete example") :]
    example = re.search(r"```toml\n(.*?)```", section, re.S).group(1)
    case = parse_case(tomllib.loads(example), "docs/case-files.md")
    spec = case.vehicles[0]
    assert spec.aerodynamics is not None
    assert case.scene.friction_zones[0].multiplier == 0.8
    assert spec.separation.forward_velocity == pytest.approx(59.04 * FOOT)
