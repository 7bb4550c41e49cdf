"""The severity and roadside commands and the solve's occupant record: JSON keys as issue 15 spells
them, closed forms, seed 000's tables through the command line, clear errors, the duration range."""

from __future__ import annotations

import json
import math

import pytest
from scipy.optimize import brentq
from typer.testing import CliRunner

from invrecon.cli import app
from invrecon.inverse import Estimate
from invrecon.models.occupant import (
    LATERAL_FLAIL_DISTANCE,
    LONGITUDINAL_FLAIL_DISTANCE,
    flail_space_constant_deceleration,
    square_pulse_occupant_risk,
)
from invrecon.units import DEGREE, FOOT, MPH, POUND_FORCE, STANDARD_GRAVITY
from invrecon.workflows.severity import IMPACT_DURATION_PRIOR, occupant_risk_range

from .conftest import CASES

runner = CliRunner()
G = STANDARD_GRAVITY


def run(*args: str) -> dict:
    """The JSON of a command that must succeed."""
    result = runner.invoke(app, [*args, "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def refused(*args: str) -> str:
    """The stderr of a command that must exit 2, with nothing on stdout."""
    result = runner.invoke(app, list(args))
    assert result.exit_code == 2, result.output
    assert result.stdout == ""
    return result.stderr


def printed_close(value, printed, decimals):
    """Within one unit of the last printed digit (seed 000 truncates as often as it rounds)."""
    return abs(float(value) - printed) <= 10.0**-decimals * (1.0 + 1e-9)


def write_csv(path, header: str, rows) -> str:
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:.9g}" for v in row) for row in rows) + "\n")
    return str(path)


# --------------------------------------------------------------------------------------------------
# invrecon severity


def test_severity_json_has_the_keys_of_the_issue():
    payload = run("severity", "--delta-v", "26 ft/s", "--pdof", "0 deg", "--duration", "0.1 s",
                  "--pulse", "haversine")  # fmt: skip
    assert {"oiv_mps", "ridedown_g", "hic", "hic_window_s", "si", "verdicts", "design"} <= set(payload)
    assert len(payload["oiv_mps"]) == len(payload["ridedown_g"]) == len(payload["hic_window_s"]) == 2
    assert set(payload["verdicts"]) == {"oiv", "ridedown"}
    assert set(payload["verdicts"].values()) <= {"pass", "fail"}
    assert set(payload["design"]["verdicts"]) == {"oiv", "ridedown"}
    # A symmetric pulse has moved the free occupant dV T / 2 = 0.40 m by its end, less than 2 ft: it
    # strikes later with the whole delta-V, at T/2 + D0/dV (seed 000, section 9), and rides down nothing.
    assert payload["oiv_mps"][0] == pytest.approx(26.0 * FOOT, rel=1e-9)
    assert payload["impact_time_s"][0] == pytest.approx(0.05 + 2.0 * FOOT / (26.0 * FOOT), rel=1e-9)
    assert payload["oiv_mps"][1] == 0.0 and payload["impact_time_s"][1] is None
    assert payload["ridedown_g"] == [0.0, 0.0]
    assert payload["verdicts"] == {"oiv": "pass", "ridedown": "pass"}
    # Limits 40 and 30 ft/s, 20 g; design values of redirectional barriers beside them (Tables 9, 10).
    assert [v / FOOT for v in payload["limits"]["oiv_mps"]] == pytest.approx([40.0, 30.0])
    assert payload["limits"]["ridedown_g"] == pytest.approx([20.0, 20.0])
    assert [v / FOOT for v in payload["design"]["oiv_mps"]] == pytest.approx([30.0, 20.0])
    assert payload["pulse"]["peak_g"] == pytest.approx(16.16, abs=0.005)
    assert 0.0 <= payload["hic_window_s"][0] < payload["hic_window_s"][1] <= 0.1
    assert payload["hic"] > 0.0 and payload["si"] > payload["hic"]


def test_square_pulse_matches_the_closed_forms_frontal_and_side():
    # 15 m/s in 0.1 s is 150 m/s^2 (15.3 g): the occupant strikes within the pulse at sqrt(2 a D0)
    # (seed 000, eqs. 79, 119), longitudinally over 2 ft, laterally over 1 ft.
    deceleration = 15.0 / 0.1
    frontal = run("severity", "--delta-v", "15 m/s", "--duration", "0.1 s", "--pulse", "square")
    closed = square_pulse_occupant_risk(15.0, 0.1, LONGITUDINAL_FLAIL_DISTANCE)
    constant = flail_space_constant_deceleration(deceleration, LONGITUDINAL_FLAIL_DISTANCE)
    assert frontal["oiv_mps"][0] == pytest.approx(float(constant.impact_velocity), rel=1e-9)
    assert frontal["impact_time_s"][0] == pytest.approx(float(closed.impact_time), rel=1e-9)
    assert frontal["ridedown_g"][0] * G == pytest.approx(float(closed.ridedown_acceleration), rel=1e-6)
    assert frontal["oiv_mps"][1] == 0.0
    # From the right, 12 m/s in 0.1 s: sqrt(2 x 120 m/s^2 x 1 ft) = 8.55 m/s (28.1 ft/s), within the
    # 30 ft/s limit but not the 20 ft/s design value of redirectional barriers.
    side = run(
        "severity", "--delta-v", "12 m/s", "--pdof", "90 deg", "--duration", "0.1 s", "--pulse", "square"
    )
    lateral = flail_space_constant_deceleration(120.0, LATERAL_FLAIL_DISTANCE)
    assert side["oiv_mps"][1] == pytest.approx(float(lateral.impact_velocity), rel=1e-9)
    assert side["oiv_mps"][1] == pytest.approx(math.sqrt(2.0 * 120.0 * 1.0 * FOOT), rel=1e-9)
    assert abs(side["oiv_mps"][0]) < 1e-9
    assert side["verdicts"]["oiv"] == "pass" and side["design"]["verdicts"]["oiv"] == "fail"
    left = run(
        "severity", "--delta-v", "12 m/s", "--pdof", "-90 deg", "--duration", "0.1 s", "--pulse", "square"
    )
    assert left["oiv_mps"] == pytest.approx(side["oiv_mps"], rel=1e-12, abs=1e-12)


def test_half_sine_pulse_matches_its_closed_form():
    # a = A sin(pi t / T): the free occupant's relative speed is (A T / pi)(1 - cos(pi t / T)) and its
    # travel (A T / pi)(t - (T / pi) sin(pi t / T)); it strikes where the travel is 2 ft.
    delta_v, duration = 15.0, 0.1
    peak = math.pi * delta_v / (2.0 * duration)
    scale = peak * duration / math.pi

    def travel(t):
        return (
            scale * (t - duration / math.pi * math.sin(math.pi * t / duration)) - LONGITUDINAL_FLAIL_DISTANCE
        )

    time = brentq(travel, 1e-6, duration, xtol=1e-15)
    speed = scale * (1.0 - math.cos(math.pi * time / duration))
    payload = run("severity", "--delta-v", "15 m/s", "--duration", "0.1 s", "--pulse", "half-sine")
    # Trapezoidal integration at 10 kHz: (0.1 ms / 100 ms)^2 relative.
    assert payload["oiv_mps"][0] == pytest.approx(speed, rel=1e-5)
    assert payload["impact_time_s"][0] == pytest.approx(time, rel=1e-5)


def test_pulse_csv_with_both_header_forms(tmp_path):
    # The square pulse of 15 m/s in 0.1 s, in ms and g with two axes, then in s and g with one column.
    a = 15.0 / 0.1 / G
    rows = [(0.1 * k, -a if k <= 1000 else 0.0, 0.0) for k in range(1201)]
    both = run("severity", "--pulse-csv", write_csv(tmp_path / "ms.csv", "t [ms], ax [g], ay [g]", rows))
    expected = float(flail_space_constant_deceleration(150.0, LONGITUDINAL_FLAIL_DISTANCE).impact_velocity)
    assert both["oiv_mps"][0] == pytest.approx(expected, rel=1e-9)
    assert both["pulse"]["time_step_s"] == pytest.approx(1e-4, rel=1e-9)
    assert both["pulse"]["columns"] == {"x": "ax [g]", "y": "ay [g]"}
    # A record that starts at -20 ms: times are reported on the file's clock.
    shifted = [(1e-3 * (t - 20.0), x) for t, x, _ in rows]
    one = run("severity", "--pulse-csv", write_csv(tmp_path / "s.csv", "time_s,acceleration_g", shifted))
    assert one["oiv_mps"] == pytest.approx(both["oiv_mps"], rel=1e-9)
    assert one["impact_time_s"][0] == pytest.approx(both["impact_time_s"][0] - 0.020, rel=1e-9)
    filtered = run("severity", "--pulse-csv", str(tmp_path / "ms.csv"), "--cfc", "180")
    assert filtered["pulse"]["cfc"] == 180
    assert filtered["oiv_mps"][0] == pytest.approx(expected, rel=1e-2)


def test_plot_draws_pulse_and_occupant_motion(tmp_path):
    picture = tmp_path / "severity.png"
    result = runner.invoke(
        app, ["severity", "--delta-v", "30 mph", "--pdof", "30 deg", "--plot", str(picture)]
    )
    assert result.exit_code == 0, result.output
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and picture.stat().st_size > 20_000
    assert "OIV x" in result.stdout and "ridedown y" in result.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["--duration", "-0.1 s"], "--duration = '-0.1 s': the duration of a pulse must be positive"),
        (["--pulse", "cosine"], "--pulse = 'cosine': the pulse shape must be one of half-sine"),
        (
            ["--flail-longitudinal", "0 ft"],
            "--flail-longitudinal = '0 ft': the flail distance must be positive",
        ),
        (["--flail-lateral", "-1 ft"], "--flail-lateral = '-1 ft': the flail distance must be positive"),
        (["--pdof", "30 mph"], "--pdof = '30 mph'"),
        (["--pulse", "tipped"], "the tipped pulse needs --dynamic-crush"),
        (["--pulse", "tipped", "--dynamic-crush", "2 m"], "--dynamic-crush = '2 m': the dynamic crush"),
        (["--pulse", "triangle", "--peak-fraction", "1.5"], "--peak-fraction = '1.5': the time of the peak"),
        (["--hic-window", "0 ms"], "--hic-window = '0 ms': the HIC window must be positive"),
        (["--cfc", "180"], "--cfc = '180': this option filters the channels of --pulse-csv"),
        (["--design", "bridges"], "--design = 'bridges': use one of signs-and-luminaires"),
    ],
)
def test_bad_severity_options_exit_2_naming_the_option(args, message):
    assert message in refused("severity", "--delta-v", "26 ft/s", *args)


def test_severity_needs_exactly_one_source(tmp_path):
    assert "give the pulse as one of --delta-v, --case or --pulse-csv" in refused("severity")
    csv = write_csv(tmp_path / "p.csv", "t [ms], ax [g]", [(0.0, 0.0), (1.0, -1.0)])
    assert "(got --delta-v, --pulse-csv)" in refused("severity", "--delta-v", "26 ft/s", "--pulse-csv", csv)
    assert "--duration = '0.1 s': this option shapes a pulse" in refused(
        "severity", "--pulse-csv", csv, "--duration", "0.1 s"
    )
    assert "--delta-v = '0 ft/s': the delta-V must be positive" in refused("severity", "--delta-v", "0 ft/s")


@pytest.mark.parametrize(
    "header, rows, message",
    [
        (
            "time_s,acceleration_g",
            [(0.0, 0.0), (0.001, -1.0), (0.001, -2.0)],
            "line 4: the time 0.001 does not",
        ),
        (
            "time_s,acceleration_g",
            [(0.0, 0.0), (0.002, -1.0), (0.001, -2.0)],
            "the time of a pulse must increase",
        ),
        ("time_s,acceleration_g", [(0.0, 0.0)], "1 sample(s): a pulse record needs at least 2"),
        ("time_s,acceleration_g", [(0.0, 0.0), (0.001, float("nan"))], "line 3, column 'acceleration_g'"),
        ("time,acceleration_g", [(0.0, 0.0), (0.001, -1.0)], "column 'time': a header names the column"),
        ("t [ms], ax [kg]", [(0.0, 0.0), (1.0, -1.0)], "column 'ax [kg]': the unit 'kg' is not acceleration"),
        ("t [ms], speed [g]", [(0.0, 0.0), (1.0, -1.0)], "'speed' is not an acceleration axis"),
        ("t [ms], ax [g]", [(0.0, 0.0), (1.0, -1.0), (3.0, -1.0)], "the samples must be evenly spaced"),
    ],
)
def test_bad_pulse_csv_exits_2_naming_the_line_or_column(tmp_path, header, rows, message):
    path = write_csv(tmp_path / "bad.csv", header, rows)
    stderr = refused("severity", "--pulse-csv", path)
    assert f"--pulse-csv = '{path}'" in stderr and message in stderr


def test_severity_of_a_solved_case_per_vehicle():
    payload = run("severity", "--case", str(CASES / "intersection_honda_crownvic.toml"), "--method", "crash3")
    assert set(payload) == {"vehicles"} and set(payload["vehicles"]) == {"accord", "crown_victoria"}
    for record in payload["vehicles"].values():
        assert {"oiv_mps", "ridedown_g", "hic", "hic_window_s", "si", "verdicts"} <= set(record)
        assert record["method"] == "crash3"
        delta_v, pdof = record["pulse"]["delta_v_mps"], record["pulse"]["pdof_deg"] * DEGREE
        # About 7 m/s over 0.1 s: the occupant strikes after the pulse, at each delta-V component.
        assert record["oiv_mps"] == pytest.approx(
            [abs(delta_v * math.cos(pdof)), abs(delta_v * math.sin(pdof))], rel=1e-6
        )
    assert "--method = 'crash3': this option is the solve method of --case" in refused(
        "severity", "--delta-v", "26 ft/s", "--method", "crash3"
    )


# --------------------------------------------------------------------------------------------------
# invrecon roadside


def test_attenuator_reproduces_table_12_constant_force():
    # Seed 000, Table 12 (F_c = 23,600 lb): 4500 lb, 60 mph: 26.0 ft/s, 5.2 g, 22.9 ft, pass;
    # 1800 lb: 41.1 ft/s, 13.1 g, 9.2 ft, fail (tests/test_roadside.py has every row).
    rows = [("4500 lbf", 26.0, 5.2, 22.9, True), ("1800 lbf", 41.1, 13.1, 9.2, False)]
    for weight, delta_v, ridedown, deflection, passes in rows:
        payload = run(
            "roadside", "attenuator", "--weight", weight, "--speed", "60 mph", "--force", "23600 lbf"
        )
        assert {"delta_v_mps", "ridedown_g", "deflection_m", "passes"} <= set(payload)
        assert printed_close(payload["delta_v_mps"] / FOOT, delta_v, 1)
        assert printed_close(payload["ridedown_g"], ridedown, 1)
        assert printed_close(payload["deflection_m"] / FOOT, deflection, 1)
        assert payload["passes"] is passes
        assert payload["limits"]["values"] == "design"
        assert payload["limits"]["delta_v_mps"] / FOOT == pytest.approx(30.0)
        assert payload["limits"]["ridedown_g"] == pytest.approx(15.0)


def test_table_12_judges_by_the_design_values():
    # The damped attenuator's 1800 lb car at 45 mph strikes at 37.7 ft/s: Table 12 says fail, which
    # the 30 ft/s design value gives and the 40 ft/s limiting value would not.
    args = ["roadside", "attenuator", "--weight", "1800 lbf", "--speed", "45 mph", "--force", "5000 lbf",
            "--damping", "375 lbf*s/ft"]  # fmt: skip
    design, limit = run(*args), run(*args, "--limits", "limit")
    assert printed_close(design["peak_force_n"] / (1000.0 * POUND_FORCE), 29.8, 1)
    assert design["passes"] is False and limit["passes"] is True
    assert limit["limits"]["delta_v_mps"] / FOOT == pytest.approx(40.0)


def test_barrier_reproduces_table_19():
    # Seed 000, Table 19, 2000 lb, A = 5.4 ft, B = 2.8 ft, 60 mph, 20 deg, mu = 0.2: 8.0 g, 0.117 s,
    # 52.3 mph and 24.1 % (for every vehicle).
    payload = run("roadside", "barrier", "--weight", "2000 lbf", "--speed", "60 mph", "--angle", "20 deg",
                  "--friction", "0.2", "--front-overhang", "5.4 ft", "--half-width", "2.8 ft")  # fmt: skip
    assert {"lateral_acceleration_g", "time_to_parallel_s", "exit_speed_mps", "energy_loss_fraction"} <= set(
        payload
    )
    assert printed_close(payload["lateral_acceleration_g"], 8.0, 1)
    assert printed_close(payload["time_to_parallel_s"], 0.117, 3)
    assert printed_close(payload["exit_speed_mps"] / MPH, 52.3, 1)
    assert printed_close(100.0 * payload["energy_loss_fraction"], 24.1, 1)
    assert printed_close(payload["lateral_displacement_m"] / FOOT, 1.76, 2)


def test_other_hardware_commands_reproduce_seed_000():
    # Table 16 and Table 14: sand barrels (Table 13's array is the default), 4500 lb at 60 mph.
    sand = run("roadside", "sand-barrels", "--weight", "4500 lbf", "--speed", "60 mph")
    assert printed_close(sand["delta_v_mps"] / FOOT, 28.0, 1) and printed_close(sand["ridedown_g"], 8.6, 1)
    assert sand["passes"] is True
    exits = [row["exit_speed_mps"] / MPH for row in sand["rows"]]
    assert all(
        printed_close(v, p, 1) for v, p in zip(exits, [55.1, 50.6, 43.0, 32.8, 20.2, 12.5, 6.4], strict=True)
    )
    # Section 9: 1800 lb at 40 mph through a 15,000 lb base (2 in), 417 lb pole: 6.75 ft/s in all.
    broken = run(
        *("roadside", "breakaway", "--weight", "1800 lbf", "--speed", "40 mph"),
        *("--breakaway-force", "15000 lbf", "--base-displacement", "2 in", "--pole-weight", "417 lbf"),
        *("--pole-radius-of-gyration", "8 ft", "--impact-arm", "18 ft", "--separation-ratio", "1.3"),
    )
    assert broken["delta_v_mps"] / FOOT == pytest.approx(6.75, abs=0.005)
    assert broken["fracture_energy_j"] / (POUND_FORCE * FOOT) == pytest.approx(1250.0)
    # Section 1: 1800 lb at 20 mph on a rigid pole: 1.632 ft (1.635 exactly) at 0.088 s.
    pole = run("roadside", "pole", "--weight", "1800 lbf", "--speed", "20 mph")
    assert abs(pole["max_crush_m"] / FOOT - 1.632) <= 0.004 and printed_close(
        pole["time_to_max_crush_s"], 0.088, 3
    )
    # Section 10b: the bus (CG 50 in, rail 32 in, 92 in wide) lifts its wheels at 2.55 g.
    roll = run("roadside", "rollover", "--speed", "60 mph", "--angle", "25 deg", "--cg-height", "50 in",
               "--rail-height", "32 in", "--width", "92 in")  # fmt: skip
    assert printed_close(roll["wheel_lift_g"], 2.55, 2)
    assert roll["rolls_to_roadside"] is True and roll["rolls_over_rail"] is False
    # Section 7b: the post turns about 72 % of its embedment, no shear at the toe.
    post = run("roadside", "post", "--force", "10000 lbf", "--embedment", "4.5 ft", "--width", "6 in",
               "--soil-modulus", "1e8 N/m^4")  # fmt: skip
    assert post["rotation_centre_depth_m"] / (4.5 * FOOT) == pytest.approx(0.722, abs=1e-3)
    assert post["shear_n"][-1] == pytest.approx(0.0, abs=1e-6 * 10000.0 * POUND_FORCE)


@pytest.mark.parametrize(
    "args, message",
    [
        (["attenuator", "--weight", "4500 lbf", "--speed", "-60 mph", "--force", "23600 lbf"],
         "--speed = '-60 mph': the impact speed must be positive"),
        (["attenuator", "--weight", "4500 lbf", "--speed", "60 mph", "--force", "23600 lbf",
          "--flail-distance", "0 ft"], "--flail-distance = '0 ft': the flail distance must be positive"),
        (["attenuator", "--weight", "4500 kph", "--speed", "60 mph", "--force", "23600 lbf"],
         "--weight = '4500 kph'"),
        (["attenuator", "--weight", "4500 lbf", "--speed", "60 mph", "--force", "23600 lbf",
          "--limits", "strict"], "--limits = 'strict': use design or limit"),
        (["barrier", "--weight", "2000 lbf", "--speed", "60 mph", "--angle", "95 deg",
          "--front-overhang", "5.4 ft", "--half-width", "2.8 ft"],
         "--angle = '95 deg': the impact angle must lie between 0 and 90 deg"),
        (["barrier", "--weight", "2000 lbf", "--speed", "60 mph", "--angle", "60 deg", "--friction", "0.7",
          "--front-overhang", "5.4 ft", "--half-width", "2.8 ft"], "--friction = 0.7: with an impact angle"),
        (["sand-barrels", "--weight", "4500 lbf", "--speed", "60 mph", "--sand", "400, -5 lbf"],
         "--sand[1] = '-5 lbf': the sand of a row must not be negative"),
        (["breakaway", "--weight", "1800 lbf", "--speed", "40 mph", "--breakaway-force", "15000 lbf",
          "--pole-weight", "417 lbf", "--pole-radius-of-gyration", "8 ft", "--impact-arm", "18 ft"],
         "one of --fracture-energy or --base-displacement"),
        (["post", "--force", "10000 lbf", "--embedment", "-4.5 ft", "--width", "6 in", "--soil-modulus",
          "1e8 N/m^4"], "--embedment = '-4.5 ft': the embedment length must be positive"),
    ],
)  # fmt: skip
def test_bad_roadside_options_exit_2_naming_the_option(args, message):
    assert message in refused("roadside", *args)


def test_help_lists_the_commands():
    result = runner.invoke(app, ["--help"])
    assert "severity" in result.stdout and "roadside" in result.stdout
    result = runner.invoke(app, ["roadside", "--help"])
    names = ("attenuator", "shaped-attenuator", "sand-barrels", "breakaway", "pole", "barrier", "rollover")
    for name in (*names, "post"):
        assert name in result.stdout


# --------------------------------------------------------------------------------------------------
# The solve's occupant record (invrecon.workflows.severity, invrecon.cli._occupant)


def test_duration_range_contains_the_value_and_widens_with_the_range():
    # 15 m/s frontal: in a long pulse the occupant strikes before the end, in a short one after it.
    point = occupant_risk_range(15.0, 0.0, duration_range=(0.0875, 0.0875))
    assert point.impact_velocity.lo == pytest.approx(point.impact_velocity.hi, rel=1e-12)
    wide = occupant_risk_range(15.0, 0.0)
    assert wide.duration == IMPACT_DURATION_PRIOR == (0.050, 0.125)
    assert wide.impact_velocity.value == pytest.approx(point.impact_velocity.value, rel=1e-12)
    for pair in (wide.impact_velocity, wide.ridedown_acceleration):
        assert all(lo <= v <= hi for lo, v, hi in zip(pair.lo, pair.value, pair.hi, strict=True))
    x = 0
    assert wide.impact_velocity.hi[x] - wide.impact_velocity.lo[x] > 1.0
    assert wide.impact_velocity.hi[x] == pytest.approx(15.0, rel=1e-6)  # the 50 ms pulse ends first
    wider = occupant_risk_range(15.0, 0.0, delta_v_interval=(13.0, 17.0), pdof_interval=(-0.2, 0.2))
    assert wider.impact_velocity.lo[x] < wide.impact_velocity.lo[x]
    assert wider.impact_velocity.hi[x] > wide.impact_velocity.hi[x]
    assert wider.impact_velocity.hi[1] > 0.0 == wide.impact_velocity.hi[1]
    # The value is the sampled pulse of the middle duration (the command's sampling differs: 1e-4 rel).
    middle = run("severity", "--delta-v", "15 m/s", "--duration", "0.0875 s")
    assert wide.impact_velocity.value[x] == pytest.approx(middle["oiv_mps"][0], rel=1e-4)
    assert wide.ridedown_acceleration.value[x] / G == pytest.approx(middle["ridedown_g"][0], rel=1e-3)
    with pytest.raises(ValueError, match=r"duration_range = \(0.1, 0.05\) s: the durations must be positive"):
        occupant_risk_range(15.0, 0.0, duration_range=(0.1, 0.05))


def test_solve_occupant_record_keys():
    from invrecon.cli._occupant import occupant_line, occupant_record

    class Vehicle:
        delta_v = Estimate(7.0, 6.0, 8.0)
        pdof = Estimate(-0.9, -1.0, -0.8)

    record = occupant_record(Vehicle())
    assert set(record) == {"oiv_mps", "ridedown_g", "duration_s", "pulse", "method"}
    assert set(record["oiv_mps"]) == set(record["ridedown_g"]) == {"value", "lo", "hi"}
    assert record["duration_s"] == [0.05, 0.125] and "seed 001" in record["method"]
    value, lo, hi = (record["oiv_mps"][k] for k in ("value", "lo", "hi"))
    assert lo[0] < value[0] < hi[0] and lo[1] < value[1] < hi[1]
    # About 7 m/s: the occupant strikes after the pulse, at the delta-V component.
    assert value == pytest.approx([7.0 * math.cos(0.9), 7.0 * math.sin(0.9)], rel=1e-6)
    assert occupant_line("accord", Vehicle()).startswith("occupant, accord: OIV x ")
