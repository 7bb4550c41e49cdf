"""Quantity strings: one plain number and a unit; hostile text fails fast with a UnitError."""

import contextlib
import json
import math
import os
import re
import shutil
import time
import tomllib
from pathlib import Path

import jax
import pint
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from invrecon.case import load_case
from invrecon.units import (
    _ANGLE_RULES,
    _EXAMPLE_UNITS,
    _NAMES,
    DEGREE,
    FOOT,
    INCH,
    LARGEST_MAGNITUDE,
    MPH,
    POUND_FORCE,
    SI_UNITS,
    STANDARD_GRAVITY,
    UnitError,
    _definitions_folder,
    registry,
    to_si,
)

jax.config.update("jax_enable_x64", True)

CASES = Path(__file__).resolve().parents[1] / "cases"
SLUG = POUND_FORCE / FOOT  # [kg] one lbf s^2 / ft


@pytest.mark.parametrize(
    ("text", "kind", "expected"),
    [
        ("3186 lbf", "force", 3186 * POUND_FORCE),
        ("3186 lb", "force", 3186 * POUND_FORCE),
        ("3186 lbf", "mass", 3186 * POUND_FORCE / STANDARD_GRAVITY),
        ("126.10 slug", "mass", 126.10 * SLUG),
        ("1520 kg", "mass", 1520.0),
        ("42.1 mph", "speed", 42.1 * MPH),
        ("59.04 ft/s", "speed", 59.04 * FOOT),
        ("-436.43 deg/s", "angular_velocity", -436.43 * DEGREE),
        ("30 deg/s", "angular_velocity", 30 * DEGREE),
        ("0.5 rad/s", "angular_velocity", 0.5),
        ("-90 deg", "angle", -math.pi / 2),
        ("5 deg", "angle", 5 * DEGREE),
        ("0.1 rad", "angle", 0.1),
        ("2000 ft*lb*s^2", "yaw_inertia", 2000 * POUND_FORCE * FOOT),
        ("2000 lbf*ft*s^2", "yaw_inertia", 2000 * POUND_FORCE * FOOT),
        ("27955 lbf*in*s^2", "yaw_inertia", 27955 * POUND_FORCE * INCH),
        ("3260 kg*m^2", "yaw_inertia", 3260.0),
        ("13000 lbf/rad", "cornering_stiffness", 13000 * POUND_FORCE),
        ("13000 lb/rad", "cornering_stiffness", 13000 * POUND_FORCE),
        ("13000 lbf/deg", "cornering_stiffness", 13000 * POUND_FORCE / DEGREE),
        ("57800 N/rad", "cornering_stiffness", 57800.0),
        ("849165 N/m^2", "stiffness_per_width", 849165.0),
        ("100 lb/in^2", "stiffness_per_width", 100 * POUND_FORCE / INCH**2),
        ("21.13 in", "length", 21.13 * INCH),
        ("1787 mm", "length", 1.787),
        ("-1.5 ft", "length", -1.5 * FOOT),
        ("+1.5e3 m", "length", 1500.0),
        (".5 ft", "length", 0.5 * FOOT),
        ("  12 s ", "time", 12.0),
        ("25 ft^2", "area", 25 * FOOT**2),
        ("1.204 kg/m^3", "density", 1.204),
        ("0.7", "dimensionless", 0.7),
        ("70 %", "dimensionless", 0.7),
        (57800.0, "cornering_stiffness", 57800.0),
        (-1.5, "angle", -1.5),
        (12, "length", 12.0),
    ],
)
def test_standard_forms_parse_to_si(text, kind, expected):
    assert to_si(text, kind) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    ("text", "kind", "message"),
    [
        ("10**400 ft", "length", "'10**400 ft' is not a quantity: write one plain number"),
        ("(1 ft", "length", "no arithmetic"),
        ("10**10**9 deg", "angle", "is not a quantity"),
        ("5deg", "angle", "then a space and a unit, such as '12.5 deg'"),
        ("1e300 in", "length", "'1e300 in' is beyond any physical value of a length"),
        ("1e400 m", "length", "'1e400 m' is not a finite number"),
        (
            "-90",
            "angle",
            "'-90' has no unit; write it with one, such as '-90 deg', or give a bare number for SI (rad)",
        ),
        ("5", "angle", "'5' has no unit"),
        ("42.1", "speed", "such as '42.1 mph'"),
        ("deg/s", "angular_velocity", "'deg/s' has no number; write one before the unit, such as '1 deg/s'"),
        (
            "13000 lbf",
            "cornering_stiffness",
            "'13000 lbf' is a force; a cornering stiffness is a force per angle, such as '13000 lbf/deg'",
        ),
        ("13000 ft", "cornering_stiffness", "expected cornering_stiffness (N/rad)"),
        ("30 /s", "angular_velocity", "'/' must stand between two units"),
        ("30 Hz", "angular_velocity", "an angular velocity is an angle per time, such as '30 deg/s'"),
        ("5 percent", "angle", "'5 percent' is a dimensionless number; an angle needs an angle unit"),
        ("5 deg^2", "angle", "has an angle to the power 2"),
        ("5 m*rad", "length", "a length has no angle in its unit"),
        ("3 m", "speed", "expected speed (m/s)"),
        ("5 m^999", "length", "the exponent 999 has more than 2 digits"),
        ("5 m**99**99", "length", "an exponent must follow a unit name or a closing parenthesis"),
        ("5 m 1000", "length", "'1000' is not part of a unit expression"),
        ("5 m)", "length", "never opened"),
        ("5 (m", "length", "incomplete"),
        ("5 m/", "length", "incomplete"),
        ("5 furlongz", "length", "is not a unit pint knows"),
        ("5 degC", "length", "expected length (m)"),
        ("1" * 101, "length", "is longer than 100 characters"),
        ("", "length", "is not a quantity"),
    ],
)
def test_bad_strings_raise_a_unit_error_naming_the_rule(text, kind, message):
    with pytest.raises(UnitError) as caught:
        to_si(text, kind)
    assert message in str(caught.value)


@pytest.mark.parametrize(
    ("value", "kind", "message"),
    [
        (10**400, "length", "an integer of about 10^400 is beyond any physical value of a length"),
        (2e12, "force", "2000000000000.0 is beyond any physical value of a force"),
        (-1e300, "angle", "beyond any physical value of an angle"),
        (math.inf, "length", "inf is not a finite number"),
        (True, "length", "got a boolean"),
        ([1.0], "length", "got list"),
    ],
)
def test_bad_numbers_raise_a_unit_error(value, kind, message):
    with pytest.raises(UnitError, match=re.escape(message)):
        to_si(value, kind)


def test_a_caller_may_bound_the_magnitude_tighter():
    assert to_si("2 ft", "length", largest=1.0) == pytest.approx(2 * FOOT)
    with pytest.raises(UnitError, match="beyond any physical value of a length"):
        to_si("4 ft", "length", largest=1.0)
    assert to_si(LARGEST_MAGNITUDE, "force") == LARGEST_MAGNITUDE


@pytest.mark.parametrize(
    "text",
    [
        "10**10**9 deg",
        "1 " + "(" * 10 + "m" + ")^99" * 10,
        "1 " + "(" * 45 + "m" + ")" * 45,
        "9" * 97 + " m",
        "1 m" + "*m^99" * 19,
    ],
)
def test_hostile_strings_fail_in_well_under_a_second(text):
    start = time.perf_counter()
    with pytest.raises(UnitError):
        to_si(text, "angle")
    assert time.perf_counter() - start < 0.5


def test_every_kind_has_a_name_and_an_example_unit():
    assert set(_NAMES) == set(SI_UNITS) == set(_EXAMPLE_UNITS)
    assert set(_ANGLE_RULES) == {kind for kind, unit in SI_UNITS.items() if "rad" in unit}
    for kind, unit in _EXAMPLE_UNITS.items():
        if unit:
            assert math.isfinite(to_si(f"1 {unit}", kind))


def _case_files():
    """The case files of cases/ (other TOML files there, such as DOE factor files, have no schema)."""
    return [path for path in sorted(CASES.glob("*.toml")) if "schema" in tomllib.loads(path.read_text())]


def test_every_bundled_case_still_loads_and_the_accord_converts_as_before():
    for path in _case_files():
        load_case(path)
    spec = load_case(CASES / "sae_2020_0639_accord_nominal.toml").vehicles[0]
    assert spec.mass_kg == pytest.approx(3186 * POUND_FORCE / STANDARD_GRAVITY, rel=1e-12)
    assert spec.yaw_inertia == pytest.approx(2000 * POUND_FORCE * FOOT, rel=1e-12)
    assert spec.tires.cornering_stiffness == pytest.approx(13000 * POUND_FORCE, rel=1e-12)
    assert spec.separation.yaw_rate == pytest.approx(-436.43 * DEGREE, rel=1e-12)
    assert spec.separation.forward_velocity == pytest.approx(59.04 * FOOT, rel=1e-12)
    assert spec.cg_height == pytest.approx(21.13 * INCH, rel=1e-12)


def _quantity_strings(table, found):
    """Every string value of a TOML table that starts like a number, outside names and notes."""
    items = table.items() if isinstance(table, dict) else enumerate(table)
    for key, value in items:
        if isinstance(value, dict | list):
            _quantity_strings(value, found)
        elif (
            isinstance(value, str) and key not in ("name", "source", "note") and re.match(r"[-+.0-9]", value)
        ):
            found.add(value)
    return found


def test_every_quantity_string_of_the_bundled_cases_parses_for_some_kind():
    texts = set()
    for path in _case_files():
        _quantity_strings(tomllib.loads(path.read_text()), texts)
    assert len(texts) > 100
    for text in texts:
        readable = []
        for kind in SI_UNITS:
            with contextlib.suppress(UnitError):
                readable.append(to_si(text, kind))
        assert readable, text


def _check(text, kind):
    """to_si either returns a finite float within the default bound or raises a UnitError."""
    try:
        value = to_si(text, kind)
    except UnitError:
        return
    assert isinstance(value, float)
    assert math.isfinite(value) and abs(value) <= LARGEST_MAGNITUDE


KINDS = st.sampled_from(sorted(SI_UNITS))
VALID = {
    "3186 lbf": "force",
    "42.1 mph": "speed",
    "-436.43 deg/s": "angular_velocity",
    "2000 ft*lb*s^2": "yaw_inertia",
    "13000 lbf/deg": "cornering_stiffness",
    "27955 lbf*in*s^2": "yaw_inertia",
    "849165 N/m^2": "stiffness_per_width",
    "1.5e3 kg*m^2": "yaw_inertia",
    "-90 deg": "angle",
    "0.7": "dimensionless",
    "12 (lbf*ft)^2/(lbf*ft^2)": "force",
}
PIECES = st.sampled_from(
    [
        *"0123456789.eE+-*/^()% \t\n_",
        *("**", "**9", "**99", "^99", "^-2", ")^99", "e308", "e999", "10**10**9", "1/", "1e300 "),
        *("deg", "rad", "lb", "lbf", "Hz", "degC", "inf", "nan"),
    ]
)
HOSTILE = settings(
    max_examples=300, deadline=500, database=None, suppress_health_check=[HealthCheck.too_slow]
)


@st.composite
def mutated(draw):
    """A valid quantity string with a few pieces inserted, deleted or replaced, and its kind."""
    text = draw(st.sampled_from(sorted(VALID)))
    kind = VALID[text]
    for _ in range(draw(st.integers(1, 4))):
        where = draw(st.integers(0, len(text)))
        piece = draw(PIECES | st.text(max_size=3))
        action = draw(st.sampled_from(["insert", "delete", "replace"]))
        if action == "insert":
            text = text[:where] + piece + text[where:]
        elif action == "delete":
            text = text[:where] + text[where + 1 :]
        else:
            text = text[:where] + piece + text[where + len(piece) :]
    return text, kind


@HOSTILE
@given(text=st.text(max_size=120), kind=KINDS)
def test_arbitrary_text_gives_a_float_or_a_unit_error(text, kind):
    _check(text, kind)


@HOSTILE
@given(text=st.text(alphabet="0123456789.eE+-*/^()% \tdegradlbfts", max_size=40), kind=KINDS)
def test_text_made_of_quantity_characters_gives_a_float_or_a_unit_error(text, kind):
    _check(text, kind)


@HOSTILE
@given(case=mutated())
def test_mutated_quantities_give_a_float_or_a_unit_error(case):
    _check(*case)


@HOSTILE
@given(value=st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12))
def test_any_number_written_with_a_unit_reads_back(value):
    assert to_si(f"{value!r} m", "length") == value
    assert to_si(f"{value!r} ft", "length") == pytest.approx(value * FOOT, rel=1e-15, abs=1e-300)


_READ_FACTORS = """
import sys
from invrecon.units import to_si
print(repr(to_si("3186 lbf", "force")), repr(to_si("42.1 mph", "speed")), "pint" in sys.modules)
"""


def _read_in_new_process(cache: Path) -> list[str]:
    import subprocess
    import sys

    environment = {**os.environ, "JAX_COMPILATION_CACHE_DIR": str(cache / "jax")}
    done = subprocess.run(
        [sys.executable, "-c", _READ_FACTORS], env=environment, capture_output=True, text=True, check=True
    )
    return done.stdout.split()


def test_a_later_process_reads_the_unit_factors_without_pint(tmp_path):
    first = _read_in_new_process(tmp_path)
    assert first[2] == "True"  # the first process asked pint
    assert float(first[0]) == pytest.approx(3186 * POUND_FORCE, rel=1e-12)
    assert float(first[1]) == pytest.approx(42.1 * MPH, rel=1e-12)
    (written,) = (tmp_path / "pint").glob("unit_factors-*.json")
    assert set(json.loads(written.read_text())) == {"force lbf", "speed mph"}
    second = _read_in_new_process(tmp_path)
    assert second == [*first[:2], "False"]  # the same floats, and pint never imported


def test_a_damaged_unit_factor_file_is_ignored(tmp_path):
    _read_in_new_process(tmp_path)
    (written,) = (tmp_path / "pint").glob("unit_factors-*.json")
    written.write_text("{not json")
    again = _read_in_new_process(tmp_path)
    assert again[2] == "True" and float(again[0]) == pytest.approx(3186 * POUND_FORCE, rel=1e-12)
    assert set(json.loads(written.read_text())) == {"force lbf", "speed mph"}


def test_a_cache_of_pint_definitions_from_a_removed_installation_is_replaced(tmp_path, monkeypatch):
    # pint's cache records the absolute paths of the files it parsed: a cache written by a copy of pint
    # that is then removed (another virtual environment, deleted) makes pint itself fail to load.
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "jax"))
    folder = _definitions_folder()
    removed = tmp_path / "removed" / "pint"
    shutil.copytree(Path(pint.__file__).parent, removed, ignore=shutil.ignore_patterns("*.py", "__pycache__"))
    pint.UnitRegistry(filename=str(removed / "default_en.txt"), cache_folder=folder)
    shutil.rmtree(removed)
    with pytest.raises(OSError):
        pint.UnitRegistry(cache_folder=folder)
    units = registry.__wrapped__()
    assert units.Quantity(3, "ft").to("m").magnitude == pytest.approx(3 * FOOT, rel=1e-15)
    assert pint.UnitRegistry(cache_folder=folder).Quantity(1, "mph").to("m/s").magnitude == pytest.approx(MPH)


def test_a_cache_folder_that_cannot_be_made_costs_only_time(tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(blocker / "jax"))
    assert registry.__wrapped__().Quantity(2, "ft").to("m").magnitude == pytest.approx(2 * FOOT, rel=1e-15)
