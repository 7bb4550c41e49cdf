"""Bad input: a clear error (exit 2, the file and field named), never a traceback, a hang or a wrong answer.

Two kinds of test. Regression tests feed the exact inputs of issue 10 and check the exit code and the
message. Property-based tests (Hypothesis) mutate the bundled cases and a barrier-test CSV (a value
replaced by a random TOML value, a key removed or renamed, a quantity given another unit, bytes
inserted or re-encoded, CSV rows cut, copied or edited) and check that the loader returns a Case or
raises CaseError, and that each command, run in-process through typer's CliRunner, exits 0 with
finite JSON, 1 with a message or 2 naming a field, within a time bound.

The example counts below keep CI fast (a few hundred in all, derandomized so that every run tries
the same inputs). Set ``INVRECON_HYPOTHESIS_EXAMPLES=N`` to run N examples of every property,
drawn at random, for a longer search::

    INVRECON_HYPOTHESIS_EXAMPLES=2000 .venv/bin/pytest tests/test_bad_input.py -q
"""

from __future__ import annotations

import copy
import datetime as dt
import json
import math
import os
import re
import time
import tomllib
import traceback
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from invrecon.calibration.crush import fit_crush_coefficients
from invrecon.case import Case, CaseError, load_case, parse_case
from invrecon.case.loader import MAX_FILE_SIZE, MAX_NESTING
from invrecon.cli import app
from invrecon.data.nhtsa import BarrierTest
from invrecon.units import MPH

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
ACCORD = CASES / "sae_2020_0639_accord_nominal.toml"
FRONT_TO_SIDE = CASES / "front_to_side_crash3_class3_class4.toml"
BARRIER = CASES / "frontal_barrier_accord_2001.toml"
IMPACT = CASES / "sae_2020_0639_pim_honda_crownvic.toml"
INTERSECTION = CASES / "intersection_honda_crownvic.toml"
POLE = CASES / "pole_impact_example.toml"
NHTSA = ROOT / "data" / "nhtsa_frontal_rigid_barrier_tests.csv"
runner = CliRunner()

EXAMPLES_VARIABLE = "INVRECON_HYPOTHESIS_EXAMPLES"
COMMAND_BOUND = 60.0
"""The longest [s] one command may take, its first JAX compilation included (about 6 s alone)."""


def _settings(ci_examples: int) -> settings:
    """``ci_examples`` derandomized examples, or ``$INVRECON_HYPOTHESIS_EXAMPLES`` random ones."""
    given_count = os.environ.get(EXAMPLES_VARIABLE)
    return settings(
        max_examples=int(given_count) if given_count else ci_examples,
        derandomize=not given_count,
        database=None,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
    )


def _data(path: Path) -> dict:
    return tomllib.loads(path.read_text(encoding="utf-8"))


BUNDLED = tuple(path for path in sorted(CASES.glob("*.toml")) if "schema" in _data(path))
"""The bundled case files (``cases/`` also holds other TOML, such as a design's factors)."""


# A TOML writer for the mutated tables (tomllib only reads): every table inline, on one line.

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _toml_string(text: str) -> str:
    escaped = (
        "\\" + c if c in '"\\' else f"\\u{ord(c):04x}" if ord(c) < 0x20 or c == "\x7f" else c for c in text
    )
    return '"' + "".join(escaped) + '"'


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, dt.date):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else _toml_string(key)


def _dumps(data: dict) -> str:
    return "".join(f"{_toml_key(k)} = {_toml_value(v)}\n" for k, v in data.items())


def test_the_toml_writer_round_trips_the_bundled_cases():
    for path in BUNDLED:
        assert tomllib.loads(_dumps(_data(path))) == _data(path)


# Mutations of a case.

UNITS = (
    *("", "m", "ft", "in", "mm", "km", "mph", "km/h", "ft/s", "m/s", "ft/s^2", "deg", "rad", "turn"),
    *("deg/s", "rad/s", "Hz", "s", "ms", "kg", "lb", "lbf", "slug", "N", "lbf/in", "lbf/in^2", "N/m"),
    *("lbf/rad", "lbf/deg", "N/rad", "ft^2", "kg/m^3", "%", "lbf*ft*s^2", "kg*m^2", "J", "furlong"),
)
NUMBERS = st.one_of(
    st.sampled_from([0, -0.0, 1, -1, 0.5, 2.0, 1e-300, 1e-9, 1e-4, 1e6, 1e12, 1e13, 1e300, -1e300, 10**400]),
    st.integers(-(10**6), 10**6),
    st.floats(),
)
QUANTITIES = st.builds(lambda number, unit: f"{number} {unit}".strip(), NUMBERS, st.sampled_from(UNITS))
SCALARS = st.one_of(
    st.booleans(), NUMBERS, QUANTITIES, st.text(max_size=12), st.dates(), st.sampled_from(["-90", "deg/s"])
)
TOML_VALUES = st.recursive(
    SCALARS,
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=3)
    ),
    max_leaves=8,
)
KEYS = st.sampled_from(["wheelz", "mas", "Mass", "depth", "x ", "", "schema"]) | st.text(max_size=10)
QUANTITY = re.compile(r"^(?P<number>[+-]?[0-9.][0-9.eE+-]*) +\S")


def _paths(table, skip: tuple[str, ...]) -> list[tuple[object, object]]:
    """(container, key) of every value of a parsed TOML table, outside the top-level keys ``skip``."""
    found, stack = [], [table]
    while stack:
        container = stack.pop()
        items = container.items() if isinstance(container, dict) else enumerate(container)
        for key, value in items:
            if container is table and key in skip:
                continue
            found.append((container, key))
            if isinstance(value, dict | list):
                stack.append(value)
    return found


@st.composite
def mutated_cases(draw, bases: tuple[dict, ...], skip: tuple[str, ...] = ()) -> dict:
    """One of ``bases`` with one to three of its values given another number or unit, replaced by
    any TOML value, removed or renamed; the top-level keys ``skip`` are left as they are."""
    data = copy.deepcopy(draw(st.sampled_from(bases)))
    for _ in range(draw(st.integers(1, 3))):
        places = _paths(data, skip)
        if not places:
            break
        container, key = places[draw(st.integers(0, len(places) - 1))]
        action = draw(st.sampled_from(["number", "number", "unit", "replace", "remove", "rename"]))
        value = container[key]
        quantity = QUANTITY.match(value) if isinstance(value, str) else None
        if action == "remove":
            del container[key]
        elif action == "rename" and isinstance(container, dict):
            container[draw(KEYS)] = container.pop(key)
        elif action == "number" and quantity:
            container[key] = f"{draw(NUMBERS)}{value[quantity.end('number') :]}"
        elif action == "number" and isinstance(value, int | float) and not isinstance(value, bool):
            container[key] = draw(NUMBERS)
        elif action == "unit" and quantity:
            container[key] = f"{quantity.group('number')} {draw(st.sampled_from(UNITS))}".strip()
        else:
            container[key] = draw(TOML_VALUES)
    return data


# What every command's answer must be.

FIELD = re.compile(
    r"[A-Za-z_]\w*(\[[0-9*]+\])*\.[A-Za-z_]|[A-Za-z_]\w*\[[0-9*]+\]|--[a-z]|\(top level\)"
    r"|vehicles \(id '[^']+'\)\.[A-Za-z_]|\[[a-z_.]+\] section"
)
"""A dotted field (``vehicles[0].crush``, ``scene.friction``), an indexed one, an option, a vehicle's
field named by its id (``vehicles (id 'accord').cg_height``, the spin-out data a model needs) or a
missing table (``the case has no [impact] section``)."""


def _finite(value) -> bool:
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return not isinstance(value, float) or math.isfinite(value)


def _run(args: list[str], bound: float = COMMAND_BOUND):
    """Run the command line in-process; assert it ended with a clear answer, within ``bound`` [s]."""
    start = time.perf_counter()
    result = runner.invoke(app, args)
    elapsed = time.perf_counter() - start
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise AssertionError("".join(traceback.format_exception(*result.exc_info)))
    assert elapsed < bound, f"{args[0]} took {elapsed:.1f} s"
    assert result.exit_code in (0, 1, 2), result.exit_code
    if result.exit_code == 0:
        if "--json" in args:
            assert _finite(json.loads(result.stdout))
    else:
        assert result.stdout == "", result.stdout
        assert result.stderr.strip()
        if result.exit_code == 2:
            assert args[1] in result.stderr or FIELD.search(result.stderr), result.stderr
    return result


def _write(folder: Path, data: dict) -> Path:
    path = folder / "case.toml"
    path.write_text(_dumps(data), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("bad_input")


# Properties of the loader and the commands.


@_settings(100)
@given(data=mutated_cases(tuple(_data(path) for path in BUNDLED)))
def test_a_mutated_case_loads_or_raises_a_case_error(folder, data):
    for load in (lambda: parse_case(data, "case.toml"), lambda: load_case(_write(folder, data))):
        try:
            assert isinstance(load(), Case)
        except CaseError as err:
            assert err.messages and all(m.startswith(("case.toml: ", str(folder))) for m in err.messages)


ENCODINGS = ("utf-8", "latin-1", "utf-16", "utf-32", "cp1252")


@_settings(40)
@given(
    path=st.sampled_from(BUNDLED),
    encoding=st.sampled_from(ENCODINGS),
    where=st.floats(0.0, 1.0),
    inserted=st.binary(max_size=6),
    cut=st.booleans(),
)
def test_mutated_bytes_load_or_raise_a_case_error(folder, path, encoding, where, inserted, cut):
    raw = path.read_text(encoding="utf-8").encode(encoding, errors="replace")
    at = int(where * len(raw))
    raw = raw[:at] if cut else raw[:at] + inserted + raw[at:]
    target = folder / "bytes.toml"
    target.write_bytes(raw)
    try:
        load_case(target)
    except CaseError as err:
        assert all(m.startswith(str(target)) for m in err.messages)


@_settings(60)
@given(data=mutated_cases((_data(FRONT_TO_SIDE), _data(BARRIER), _data(POLE))))
def test_crush_on_a_mutated_case(folder, data):
    _run(["crush", str(_write(folder, data)), "--json"])


@_settings(40)
@given(data=mutated_cases((_data(IMPACT), _data(POLE))))
def test_impact_on_a_mutated_case(folder, data):
    _run(["impact", str(_write(folder, data)), "--json"])


@_settings(30)
@given(data=mutated_cases((_data(ACCORD),)))
def test_spin2_on_a_mutated_case(folder, data):
    _run(["spin2", str(_write(folder, data)), "--json"])


@_settings(20)
@given(data=mutated_cases((_data(ACCORD),), skip=("simulation",)))
def test_simulate_on_a_mutated_case(folder, data):
    """Few examples: [simulation] is left alone, since each new setting compiles the spin-out anew."""
    _run(["simulate", str(_write(folder, data)), "--json"])


@_settings(15)
@given(data=mutated_cases((_data(INTERSECTION), _data(POLE)), skip=("simulation",)))
def test_simulate_from_the_impact_on_a_mutated_case(folder, data):
    """The chain from ``[impact]`` to rest (no separation state in these cases): few examples, as above."""
    _run(["simulate", str(_write(folder, data)), "--json"])


@_settings(30)
@given(data=mutated_cases((_data(INTERSECTION), _data(POLE))))
def test_the_solve_input_loads_and_builds_or_names_the_field(folder, data):
    """The solve's input handling (the loader and the problem builder), without its solver."""
    from invrecon.inverse import build_problem

    try:
        case = load_case(_write(folder, data))
        build_problem(case)
    except CaseError:
        pass
    except ValueError as err:
        assert FIELD.search(str(err)), str(err)


# Barrier-test CSVs and the fit-crush command.

SMALL_TESTS = {1201, 1202, 1203, 1204, 1205, 3787, 3807, 4319, 774, 775, 2037, 4417}
_NHTSA_LINES = NHTSA.read_text(encoding="utf-8").splitlines()
SMALL_CSV = [
    line
    for line in _NHTSA_LINES
    if line.startswith(("#", "test_no")) or int(line.split(",", 1)[0]) in SMALL_TESTS
]
HEADER = next(line for line in _NHTSA_LINES if line.startswith("test_no")).split(",")
FIELD_VALUES = st.one_of(
    st.sampled_from(["", "0", "-5", "1e-300", "1e300", "nan", "inf", "abc", "1,5", '"', "9999999"]),
    st.floats().map(repr),
    st.text(max_size=6),
)


@st.composite
def mutated_csvs(draw) -> bytes:
    """The small barrier-test CSV with rows cut, copied, edited, dropped or added, and bytes inserted."""
    lines = list(SMALL_CSV)
    for _ in range(draw(st.integers(1, 3))):
        index = draw(st.integers(0, len(lines) - 1))
        fields = lines[index].split(",")
        action = draw(st.sampled_from(["cut", "copy", "edit", "drop", "add"]))
        if action == "cut":
            lines[index] = ",".join(fields[: draw(st.integers(1, max(1, len(fields) - 1)))])
        elif action == "copy":
            lines.insert(draw(st.integers(0, len(lines))), lines[index])
        elif action == "edit":
            fields[draw(st.integers(0, len(fields) - 1))] = draw(FIELD_VALUES)
            lines[index] = ",".join(fields)
        elif action == "drop":
            del lines[index]
        else:
            lines.insert(index, draw(st.text(max_size=30)))
        if not lines:
            break
    raw = "\n".join(lines).encode("utf-8")
    if draw(st.booleans()):
        at = draw(st.integers(0, len(raw)))
        raw = raw[:at] + draw(st.binary(min_size=1, max_size=4)) + raw[at:]
    return raw


FIT_OPTIONS = st.sampled_from(
    [[], ["--vehicle", "2001 honda accord", "--intercept", "forced"], ["--vehicle", "1986 ford taurus"]]
)


@_settings(60)
@given(raw=mutated_csvs(), options=FIT_OPTIONS)
def test_fit_crush_on_a_mutated_csv(folder, raw, options):
    path = folder / "tests.csv"
    path.write_bytes(raw)
    result = _run(["fit-crush", str(path), "--json", *options])
    if result.exit_code == 0:
        payload = json.loads(result.stdout)
        assert payload["fits"]
        rejected = {r["test_no"] for r in payload["rejected_rows"] if "a duplicate of" not in r["reason"]}
        for fit in payload["fits"]:
            assert not rejected & set(fit["test_numbers"]) - {None}


@pytest.fixture(scope="module")
def small_csv(folder):
    path = folder / "small.csv"
    path.write_text("\n".join(SMALL_CSV) + "\n", encoding="utf-8")
    return path


OPTION_TEXT = st.one_of(QUANTITIES, st.text(max_size=12))


@_settings(40)
@given(
    b0=OPTION_TEXT,
    restitution=st.floats(),
    intercept=st.sampled_from(["free", "forced", "natural", ""]),
    vehicle=st.sampled_from([[], ["--vehicle", "2001 honda accord"]]),
)
def test_fit_crush_options(small_csv, b0, restitution, intercept, vehicle):
    args = ["fit-crush", str(small_csv), "--json", "--b0", b0, "--restitution", repr(restitution)]
    _run([*args, "--intercept", intercept, *vehicle])


@_settings(30)
@given(
    restitution=st.floats(),
    dt=st.floats().filter(lambda dt: not 1e-4 <= dt <= 0.05),
)
def test_crush_and_simulate_options(restitution, dt):
    _run(["crush", str(FRONT_TO_SIDE), "--json", "--restitution", repr(restitution)])
    _run(["simulate", str(ACCORD), "--json", "--dt", repr(dt)])


# The inputs of issue 10, one by one.


def _edited(folder: Path, path: Path, old: str, new: str, name: str = "edited.toml") -> Path:
    text = path.read_text(encoding="utf-8")
    assert old in text, old
    target = folder / name
    target.write_text(text.replace(old, new, 1), encoding="utf-8")
    return target


def _exit_2(args: list[str], *messages: str) -> str:
    result = _run(args)
    assert result.exit_code == 2, result.output
    text = " ".join(result.stderr.split())
    for message in messages:
        assert message in text, text
    return text


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        (
            "schema = 1\n[scene]\nfriction = 0.7 # café\n".encode("latin-1"),
            "byte 0xe9 on line 3 is not UTF-8",
        ),
        ("schema = 1\n".encode("utf-16"), "is not UTF-8 text (it starts like UTF-16): byte 0xff on line 1"),
        (bytes(range(128, 256)), "byte 0x80 on line 1 is not UTF-8"),
    ],
    ids=["latin-1", "utf-16", "random-bytes"],
)
def test_a_case_that_is_not_utf8_names_the_file_and_the_rule(folder, raw, message):
    path = folder / "encoded.toml"
    path.write_bytes(raw)
    _exit_2(["crush", str(path), "--json"], f"{path}: ", message, "TOML files are UTF-8")


@pytest.mark.parametrize("raw", ["café".encode("latin-1"), "test_no,make\n".encode("utf-16"), bytes([0x80])])
def test_a_barrier_csv_that_is_not_utf8_names_the_file_and_the_rule(folder, raw):
    path = folder / "encoded.csv"
    path.write_bytes(b"test_no,make\n" + raw)
    _exit_2(["fit-crush", str(path), "--json"], f"{path}: is not UTF-8 text", "save the file as UTF-8")


@pytest.mark.parametrize(
    ("quantity", "message"),
    [
        ("10**400 ft", "'10**400 ft' is not a quantity: write one plain number"),
        ("(1 ft", "'(1 ft' is not a quantity"),
        ("10**10**9 ft", "'10**10**9 ft' is not a quantity"),
    ],
)
def test_arithmetic_in_a_quantity_is_refused_at_once(folder, quantity, message):
    path = _edited(folder, ACCORD, 'cg_height = "21.13 in"', f'cg_height = "{quantity}"')
    start = time.perf_counter()
    _exit_2(["simulate", str(path), "--json"], f"vehicles[0].cg_height = '{quantity}'", message)
    assert time.perf_counter() - start < 5.0


def test_toml_nested_thousands_deep_is_refused(folder):
    arrays = folder / "arrays.toml"
    arrays.write_text("schema = 1\nx = " + "[" * 5000 + "]" * 5000 + "\n", encoding="utf-8")
    _exit_2(["crush", str(arrays)], "arrays or inline tables nest too deep to read", f"at most {MAX_NESTING}")
    tables = folder / "tables.toml"
    tables.write_text("schema = 1\n" + "a." * 3000 + "b = 1\n", encoding="utf-8")
    _exit_2(["crush", str(tables)], f"{tables}: a.a.a.a.a.a.a.a.a.a: tables and arrays nest deeper than 10")


def test_a_file_over_the_size_limit_is_refused(folder):
    path = folder / "large.toml"
    path.write_bytes(b"schema = 1\n#" + b"x" * MAX_FILE_SIZE)
    _exit_2(["crush", str(path)], f"{path}: is larger than 1 MiB, the most a case file may be")


@pytest.mark.parametrize(
    ("depth", "messages"),
    [
        ("1e300 in", ["vehicles[0].crush.depths[2] = '1e300 in': '1e300 in' is beyond any physical value"]),
        (
            "300 in",
            [
                "vehicles[0].crush.depths = ",
                "depths[2] = 7.62 m is out of range; residual crush is at most 3 m",
            ],
        ),
    ],
)
def test_an_absurd_crush_depth_names_the_field(folder, depth, messages):
    path = _edited(folder, FRONT_TO_SIDE, '"15 in"', f'"{depth}"')
    _exit_2(["crush", str(path), "--json"], *messages)


@pytest.mark.parametrize(
    ("old", "new", "messages"),
    [
        (
            'stop_speed = "0.25 mph"',
            'stop_speed = "1e300 mph"',
            ["simulation.stop_speed = '1e300 mph'", "beyond any physical value of a speed"],
        ),
        (
            'stop_speed = "0.25 mph"',
            'stop_speed = "10 mph"',
            ["simulation.stop_speed = '10 mph': 4.4704 m/s is out of range", "at most 2 m/s"],
        ),
        (
            'max_time = "12 s"',
            'max_time = "12 s"\ndt = "1e-9 s"',
            ["simulation.dt = '1e-9 s': 1e-09 s is out of range", "greater than or equal to 0.0001 s"],
        ),
        (
            'max_time = "12 s"',
            'max_time = "100 s"\ndt = "0.1 ms"',
            ["simulation: max_time / dt = 100 s / 0.0001 s = 1000000 steps; at most 200000"],
        ),
        (
            'cornering_stiffness = "13000 lbf/rad"',
            'cornering_stiffness = "13000 lbf"',
            [
                "vehicles[0].tires.cornering_stiffness = '13000 lbf': '13000 lbf' is a force; a cornering "
                "stiffness is a force per angle, such as '13000 lbf/deg'"
            ],
        ),
        (
            'heading = "-90 deg"',
            'heading = "-90"',
            ["vehicles[0].separation.heading = '-90': '-90' has no unit"],
        ),
        (
            'yaw_rate = "-436.43 deg/s"',
            'yaw_rate = "deg/s"',
            ["vehicles[0].separation.yaw_rate = 'deg/s': 'deg/s' has no number"],
        ),
        ("schema = 1", "schema = 1.0", ["(top level): schema = 1.0 is not an integer"]),
        (
            'weight = "3186 lbf"',
            'weight = "1e-300 lbf"',
            ["vehicles[0].weight = '1e-300 lbf'", "greater than or equal to 98.0665 N"],
        ),
    ],
)
def test_the_examples_of_the_issue_exit_2_naming_the_field(folder, old, new, messages):
    _exit_2(["simulate", str(_edited(folder, ACCORD, old, new)), "--json"], *messages)


def test_simulate_dt_option_bounds_the_step_count():
    _exit_2(["simulate", str(ACCORD), "--dt", "1e-9"], "--dt = 1e-09: 1e-09 s is out of range")


def test_a_bare_number_stays_si_and_a_friction_of_2_simulates(folder):
    path = _edited(folder, ACCORD, 'heading = "-90 deg"', "heading = -1.5707963267948966")
    assert load_case(path).vehicles[0].separation.heading == pytest.approx(-math.pi / 2)
    path = _edited(folder, ACCORD, "friction = 0.70", "friction = 2.0")
    result = _run(["simulate", str(path), "--json"])
    assert result.exit_code == 0, result.output


def test_the_documented_error_messages_are_the_real_ones():
    doc = (ROOT / "docs" / "case-files.md").read_text(encoding="utf-8")
    documented = re.search(r"```\n(case\.toml: .*?)```", doc, re.S).group(1).splitlines()
    data = _data(ACCORD)
    data["vehicles"][0]["tires"]["cornering_stiffness"] = "13000 lbf"
    data["vehicles"][0]["wheelz"] = {"lr": {"condition": "locked"}}
    data["vehicles"][0]["cg_height"] = "-21.13 in"
    with pytest.raises(CaseError) as caught:
        parse_case(data, "case.toml")
    assert documented and set(documented) <= set(caught.value.messages)


def _csv(folder: Path, lines: list[str], name: str = "tests.csv") -> Path:
    path = folder / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _accord_fit(path: Path) -> dict:
    result = _run(
        ["fit-crush", str(path), "--vehicle", "2001 honda accord", "--intercept", "forced", "--json"]
    )
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_a_truncated_row_is_rejected_not_fitted_as_a_two_point_profile(folder):
    cut = HEADER.index("c2_mm") + 1
    lines = [",".join(line.split(",")[:cut]) if line.startswith("4319,") else line for line in SMALL_CSV]
    payload = _accord_fit(_csv(folder, lines))
    (fit,) = payload["fits"]
    assert fit["test_numbers"] == [3787, 3807]
    (row,) = [r for r in payload["rejected_rows"] if r["test_no"] == 4319]
    assert row["reason"].startswith(f"the row ends after c2_mm: {cut} of the header's {len(HEADER)} fields")
    assert row["vehicle"] == "2001 HONDA ACCORD"


def test_a_duplicated_row_is_rejected_as_a_duplicate(folder):
    copy_of = next(line for line in SMALL_CSV if line.startswith("3787,"))
    payload = _accord_fit(_csv(folder, [*SMALL_CSV, copy_of]))
    assert payload["fits"][0]["test_numbers"] == [3787, 3807, 4319]
    (row,) = [r for r in payload["rejected_rows"] if r["test_no"] == 3787]
    original = SMALL_CSV.index(copy_of) + 1
    assert row["reason"] == f"a duplicate of line {original} (test 3787); a test is fitted once"


def test_a_test_given_twice_with_other_values_is_rejected_both_times(folder):
    row = next(line for line in SMALL_CSV if line.startswith("3807,"))
    payload = _accord_fit(_csv(folder, [*SMALL_CSV, row.replace(",1556,", ",1557,")]))
    assert payload["fits"][0]["test_numbers"] == [3787, 4319]
    reasons = [r["reason"] for r in payload["rejected_rows"] if r["test_no"] == 3807]
    assert len(reasons) == 2 and all("with other values" in r for r in reasons)


RANGE = "is out of range; it must be greater than or equal to"


@pytest.mark.parametrize(
    ("column", "value", "message"),
    [
        ("mass_kg", "1e-300", f"mass_kg = 1e-300: 1e-300 kg {RANGE} 10 kg and at most 100000 kg"),
        ("speed_kmh", "5000", f"speed_kmh = 5000: 5000 km/h {RANGE} 0 km/h and at most 540 km/h"),
        ("vehicle_width_mm", "50000", "vehicle_width_mm = 50000: more than 4000 mm, wider than any road"),
    ],
)
def test_a_mass_speed_or_width_outside_a_road_vehicle_is_rejected(folder, column, value, message):
    index = HEADER.index(column)

    def edit(line):
        if not line.startswith("4319,"):
            return line
        fields = line.split(",")
        fields[index] = value
        return ",".join(fields)

    payload = _accord_fit(_csv(folder, [edit(line) for line in SMALL_CSV]))
    assert payload["fits"][0]["test_numbers"] == [3787, 3807]
    (row,) = [r for r in payload["rejected_rows"] if r["test_no"] == 4319]
    assert row["reason"].startswith(message), row["reason"]


def test_an_earlier_impact_out_of_range_cuts_its_series(folder):
    index = HEADER.index("speed_kmh")

    def edit(line):
        fields = line.split(",")
        if line.startswith("1201,"):
            fields[index] = "1e300"
        return ",".join(fields)

    _exit_2(
        ["fit-crush", str(_csv(folder, [edit(line) for line in SMALL_CSV])), "--vehicle", "1986 ford taurus"],
        "(test 1201): speed_kmh = 1e+300: 1e+300 km/h is out of range",
        "(test 1205): cumulative crush: the earlier impact 1201 on this vehicle has no usable speed or mass",
    )


def test_fit_crush_without_vehicle_exits_2_when_nothing_can_be_fitted(folder, small_csv):
    header_only = _csv(folder, [",".join(HEADER)], "header.csv")
    _exit_2(["fit-crush", str(header_only), "--json"], "no usable test: the file has no data rows")
    bad = [line if line.startswith(("#", "test_no")) else line.replace(",", ",-", 9) for line in SMALL_CSV]
    _exit_2(
        ["fit-crush", str(_csv(folder, bad, "bad.csv")), "--json"],
        "no usable test: all 12 rows were rejected",
    )
    _exit_2(["fit-crush", str(small_csv), "--b0", "-5 mph"], "--b0 = '-5 mph': -5 mph is out of range")
    _exit_2(["fit-crush", str(small_csv), "--restitution", "2"], "--restitution = 2.0: is outside [0, 1]")
    one = [line for line in SMALL_CSV if line.startswith(("#", "test_no", "3787,"))]
    single = ["fit-crush", str(_csv(folder, one, "one.csv")), "--json"]
    _exit_2(single, "no group of tests could be fitted", "a free intercept needs tests at two or more")


def test_every_row_of_the_asked_vehicle_rejected_is_said_with_the_reasons(small_csv):
    _exit_2(
        ["fit-crush", str(small_csv), "--vehicle", "1978 dodge diplomat"],
        "--vehicle '1978 dodge diplomat': 2 row(s) of 1978 DODGE DIPLOMAT match, but every one was rejected",
        "(test 774): c1_mm..c6_mm: no crush recorded",
    )
    _exit_2(["fit-crush", str(small_csv), "--vehicle", "no such car"], "no group of usable tests matches")


def test_a_negative_free_intercept_warns_that_a_is_negative():
    tests = [
        BarrierTest(n, "M", "X", "1999", 1500.0, v, v, 1.7, (c,) * 6)
        for n, v, c in ((1, 5.0, 0.3), (2, 14.0, 0.6))
    ]
    fit = fit_crush_coefficients(tests)
    assert fit.b0 < 0 and fit.A < 0
    assert any(f"b0 = {fit.b0 / MPH:.2f} mph is negative" in w for w in fit.warnings)


def test_an_all_zero_crush_profile_warns_that_no_crush_was_measured(folder):
    path = _edited(
        folder,
        BARRIER,
        'depths = ["250 mm", "437 mm", "456 mm", "439 mm", "377 mm", "273 mm"]',
        'depths = ["0 mm", "0 mm"]',
    )
    result = _run(["crush", str(path), "--json"])
    assert result.exit_code == 0, result.output
    (record,) = json.loads(result.stdout)["vehicles"].values()
    (warning,) = record["warnings"]
    assert "every depth is 0, so no residual crush was measured" in warning and "G term alone" in warning
    assert warning in " ".join(result.stderr.split())
    plain = json.loads(_run(["crush", str(BARRIER), "--json"]).stdout)
    assert [v["warnings"] for v in plain["vehicles"].values()] == [[]]


RICSAC_1 = CASES / "ricsac_01.toml"
IMPACT_AND_SOLVE = "# --- [impact] and [solve]"
"""Where the generated sections of a RICSAC case begin (benchmarks/make_ricsac_cases.py)."""


@pytest.mark.parametrize(
    ("old", "new", "messages"),
    [
        (
            'c1_end = "rear"\npdof',
            'c1_end = "left"\npdof',
            [
                "vehicles[1].crush.c1_end = 'left': the right side has no left end",
                "'front' end (the default)",
            ],
        ),
        (
            '"23 cm", "10 cm"]',
            '"not measured", "10 cm"]',
            ["vehicles[1].crush.depths = ", "depths[4] is 'not measured' but depths[5] is measured"],
        ),
        (
            '"27 cm", "30 cm", "23 cm", "10 cm"]',
            '"27 cm", "not measured", "not measured", "not measured"]',
            [
                "vehicles[1].crush.depths = ",
                "3 depths measured and 3 'not measured'; CRASH3 profiles have 2, 4",
            ],
        ),
        (
            'pdof = "30 deg"',
            'pdof = "-30 deg"',
            [
                "vehicles[1].crush.pdof = '-30 deg': the principal force comes from -120.0 deg off the "
                "outward normal of the damaged right side",
                "would pull the right side outward",
            ],
        ),
        (
            'c1_end = "rear"\npdof',
            'moment_arm = "cg"\npdof',
            ["vehicles[1].crush.moment_arm = 'cg': Input should be 'centroid' or 'impact_centre'"],
        ),
        (
            'c1_end = "rear"\npdof',
            'moment_arm = "impact_centre"\npdof',
            ["vehicles[1].crush.moment_arm = 'impact_centre': the case gives no impact centre for vehicle"],
        ),
        (
            "restitution = 0.10",
            "restitution = 1.5",
            ["damage.restitution = 1.5: is outside [0, 1]: above 1 the collision would create"],
        ),
    ],
)
def test_a_bad_new_crush_field_names_the_field(folder, old, new, messages):
    # The vehicles and crush of RICSAC test 1 without its [impact] and [solve] sections.
    crush_only = folder / "ricsac_01_crush.toml"
    crush_only.write_text(RICSAC_1.read_text(encoding="utf-8").split(IMPACT_AND_SOLVE)[0], encoding="utf-8")
    _exit_2(["crush", str(_edited(folder, crush_only, old, new)), "--json"], *messages)


def test_a_bad_polar_impact_centre_names_the_field(folder):
    old = 'impact_centre = ["-6.337 ft", "-2.704 ft"]'
    polar = 'impact_centre_polar = { distance = "-6.89 ft", angle = "156.89 deg" }'
    _exit_2(
        ["impact", str(_edited(folder, IMPACT, old, polar)), "--json"],
        "impact.vehicles[0].impact_centre_polar.distance = '-6.89 ft': -2.10007 m is out of range",
    )
    both = old + '\nimpact_centre_polar = { distance = "6.89 ft", angle = "156.89 deg" }'
    _exit_2(
        ["impact", str(_edited(folder, IMPACT, old, both)), "--json"],
        "impact.vehicles[0]: give exactly one of impact_centre = [forward, right] and impact_centre_polar",
    )


_PLOTTING = [
    ["solve", str(INTERSECTION), "--method", "crash3"],
    ["impact", str(IMPACT)],
    ["simulate", str(ACCORD)],
    ["doe", str(ACCORD), "--factors", str(CASES / "sae_2020_0639_doe_factors.toml")],
    ["sweep", str(INTERSECTION)],
    ["posterior", str(INTERSECTION)],
    ["severity", "--delta-v", "20 mph"],
    ["fit-crush", str(NHTSA)],
]


@pytest.mark.parametrize("command", _PLOTTING, ids=[c[0] for c in _PLOTTING])
def test_a_plot_that_cannot_be_written_is_refused_before_the_model_runs(command, tmp_path):
    # Checked before the model runs: nothing is computed for a file that cannot be written.
    missing = tmp_path / "no such folder" / "plot.png"
    _exit_2([*command, "--plot", str(missing)], "--plot", "does not exist")
    _exit_2([*command, "--plot", str(tmp_path / "plot.xyz")], "--plot", "not an image format", ".png")
    _exit_2([*command, "--plot", str(tmp_path)], "--plot", "is a folder", "plot.png")


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full (a device that is always full)")
@pytest.mark.parametrize(
    "command", [_PLOTTING[1], _PLOTTING[6], _PLOTTING[7]], ids=["impact", "severity", "fit-crush"]
)
def test_a_plot_the_disk_refuses_exits_2_naming_it(command, tmp_path):
    # Passes the checks made before the model runs; the write itself fails (no space left).
    full = tmp_path / "plot.png"
    full.symlink_to("/dev/full")
    _exit_2([*command, "--plot", str(full)], f"--plot = {full}", "No space left on device")


def test_output_folders_that_cannot_be_made_exit_2_naming_them(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    _exit_2(["synth", "2", "--out", str(blocker / "cases")], "--out", "cannot write the case files")
    _exit_2(
        ["batch", str(CASES), "--out", str(blocker / "results"), "--method", "crash3"],
        "--out",
        "cannot make the results folder",
    )


@pytest.mark.parametrize(
    "command",
    [["sweep", str(INTERSECTION)], ["posterior", str(INTERSECTION)], ["synth", "1", "--out", "unused"]],
    ids=["sweep", "posterior", "synth"],
)
def test_a_negative_seed_exits_2_naming_the_option(command):
    _exit_2([*command, "--seed", "-1"], "--seed", "greater than or equal to 0")
