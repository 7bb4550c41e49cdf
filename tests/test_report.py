"""The reconstruction report without a browser: sections, sizes, escaping, units, exit codes.

One crash3 solve of the intersection case (about 15 s with the compilation of the report's paths)
serves the module; the browser checks of the full solve are in tests/test_report_browser.py.
"""

import dataclasses
import hashlib
import math
import re

import pytest
from typer.testing import CliRunner

from invrecon import __version__
from invrecon.case import load_case
from invrecon.cli import app
from invrecon.inverse import build_problem, solve_problem
from invrecon.inverse.result import active_residuals
from invrecon.report.diagram import figure_title
from invrecon.report.fit import solution_fit, solution_theta
from invrecon.report.reconstruction import render_report
from invrecon.report.units import SI, US, unit_system
from invrecon.units import FOOT, MPH, POUND_FORCE

from .conftest import CASES

INTERSECTION = CASES / "intersection_honda_crownvic.toml"
INJECTION = "<script>window.__injected = 1; console.error('injected')</script>"
SECTIONS = ("results", "figures", "fit", "case", "evidence", "assumptions", "reproduce")

runner = CliRunner()


@pytest.fixture(scope="module")
def solved():
    problem = build_problem(load_case(INTERSECTION))
    result = solve_problem(problem, "crash3")
    return problem, result, solution_fit(problem, solution_theta(problem, result))


@pytest.fixture(scope="module")
def page(solved):
    problem, result, fit = solved
    return render_report(problem, result, US, case_path=INTERSECTION, command="invrecon report", fit=fit)


def _table(html: str, table_id: str) -> str:
    return re.search(rf'<table id="{table_id}">(.*?)</table>', html, flags=re.S).group(1)


def test_unit_systems_use_the_named_constants():
    assert US.value("speed", 50 * MPH) == pytest.approx(50.0)
    assert US.value("length", FOOT) == pytest.approx(1.0)
    assert US.value("mass", 3186 * POUND_FORCE / 9.80665) == pytest.approx(3186.0)
    assert US.value("energy", 1000 * FOOT * POUND_FORCE) == pytest.approx(1000.0)
    assert SI.value("speed", 10.0) == pytest.approx(36.0)
    assert SI.value("energy", 2500.0) == pytest.approx(2.5)
    assert US.text("angle", math.radians(-90.0)) == "-90.0 deg"
    assert US.text("angle", -1e-6) == "0.0 deg"
    assert US.text("speed", None) == "-"
    with pytest.raises(ValueError, match="--units = 'metric': use one of us, si"):
        unit_system("metric")


def test_page_has_every_section_and_figure(page):
    for section in SECTIONS:
        assert f'<section id="{section}"' in page
    assert len(re.findall(r"<svg [^>]*class=\"figure\"", page)) == 3
    assert "<script" not in page
    assert "Content-Security-Policy" in page


def test_page_is_small_and_self_contained(page):
    assert len(page.encode("utf-8")) < 2_000_000
    # No request leaves the page: no external resource of any kind.
    assert not re.search(r"""(src|href)=["'](https?:)?//""", page)
    ids = re.findall(r'\bid="([^"]+)"', page)
    assert len(ids) == len(set(ids))


def test_page_names_what_reproduces_it(page):
    digest = hashlib.sha256(INTERSECTION.read_bytes()).hexdigest()
    assert f'<td class="mono" id="case-sha256">{digest}</td>' in page
    assert f"invrecon {__version__}" in page
    assert "invrecon report" in page


def test_results_show_both_vehicles_and_the_crash3_estimate(page, solved):
    problem, result, _ = solved
    results = _table(page, "results-table")
    for vid in problem.vehicle_ids:
        assert f'<th class="vehicle">{vid}</th>' in results
        speed = result.vehicles[vid].impact_speed.value / MPH
        assert f"{speed:.1f} mph" in results
    assert "closed form (crash3): no interval" in results
    assert "crash3 first estimate" in page


def test_sources_of_the_values_are_named(page):
    assert "case file (vehicles[0].mass)" in page
    assert "class default: priors/crush_stiffness.csv, class crash3:3, side" in page
    assert "schema default" in page
    assert "priors/friction.csv (asphalt_dry)" in page
    # The rest sds are defaults of the schema, and are listed among the defaults taken.
    assert "vehicles[0].rest.x_sd = 0.4921 ft" in page


def test_fit_table_has_each_residual_in_its_unit(page, solved):
    problem, _, fit = solved
    table = _table(page, "fit-table")
    rows = {
        re.search(r'<td class="mono">([^<]+)</td>', row).group(1): row
        for row in re.findall(r"<tr[^>]*>(.*?)</tr>", table, flags=re.S)
        if '<td class="mono">' in row
    }
    used = [n for n, a in zip(problem.residual_names(), active_residuals(problem), strict=True) if a]
    assert list(rows) == used
    assert "prior.speed.accord" not in rows  # a flat prior adds no residual
    assert ">34.85 ft</td>" in rows["rest.accord.x"]
    assert " deg</td>" in rows["rest.crown_victoria.heading"]
    assert " ft·lb</td>" in rows["crush_energy"]
    weighted = fit.residuals[problem.residual_names().index("crush_energy")]
    assert f">{weighted:+.2f}<span" in rows["crush_energy"]


def test_units_si_are_used_throughout_the_tables(solved):
    problem, result, fit = solved
    html = render_report(problem, result, SI, case_path=INTERSECTION, command="x", fit=fit)
    for table_id in ("results-table", "fit-table", "evidence-table", "crash3-table"):
        table = _table(html, table_id)
        assert " mph" not in table and " ft" not in table, table_id
    assert " km/h" in _table(html, "results-table")
    assert "34.85 ft" not in html and "10.62 m" in html
    assert "Lengths in m.</figcaption>" in html and "x (m, SAE)" in html


def _injected_case(tmp_path):
    text = INTERSECTION.read_text(encoding="utf-8")
    text = text.replace('name = "Intersection collision', f'name = "{INJECTION} Intersection collision', 1)
    text = text.replace(
        'name = "1991 Honda Accord EX-R sedan"', 'name = "<img src=x onerror=alert(1)> Accord"', 1
    )
    text = text.replace(
        'source = "priors/impact.csv, narrowed', 'source = "</td><b>bold</b> priors/impact.csv, narrowed', 1
    )
    path = tmp_path / "injected.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_case_text_cannot_inject_markup(solved, tmp_path):
    path = _injected_case(tmp_path)
    problem = build_problem(load_case(path))
    result = solve_problem(problem, "crash3")
    html = render_report(problem, result, US, case_path=path, command="x")
    assert "<script" not in html and "<img" not in html and "<b>bold" not in html
    assert "&lt;script&gt;window.__injected = 1;" in html
    assert "&lt;img src=x onerror=alert(1)&gt; Accord" in html
    assert "&lt;/td&gt;&lt;b&gt;bold&lt;/b&gt;" in html


def test_report_command_writes_the_page(tmp_path, solved):
    out = tmp_path / "report.html"
    result = runner.invoke(
        app, ["report", str(INTERSECTION), "--out", str(out), "--method", "crash3", "--units", "si"]
    )
    assert result.exit_code == 0, result.output
    assert f"report written to {out}" in result.stdout
    html = out.read_text(encoding="utf-8")
    assert "units: SI" in html
    assert f"invrecon report {INTERSECTION} --out {out} --method crash3 --units si" in html


def test_solve_writes_a_report_and_a_table_in_si(tmp_path, solved):
    out = tmp_path / "solve.html"
    result = runner.invoke(
        app, ["solve", str(INTERSECTION), "--method", "crash3", "--report", str(out), "--units", "si"]
    )
    assert result.exit_code == 0, result.output
    assert "(km/h)" in result.stdout and "mph" not in result.stdout
    assert out.stat().st_size > 50_000


def test_bad_units_and_output_exit_2_naming_the_option(tmp_path):
    result = runner.invoke(
        app, ["report", str(INTERSECTION), "--out", str(tmp_path / "r.html"), "--units", "metric"]
    )
    assert result.exit_code == 2
    assert "--units = 'metric': use one of us, si" in result.stderr
    missing = tmp_path / "no such folder" / "r.html"
    result = runner.invoke(app, ["report", str(INTERSECTION), "--out", str(missing)])
    assert result.exit_code == 2
    assert f"--out = {missing}: the folder" in result.stderr
    result = runner.invoke(app, ["solve", str(INTERSECTION), "--report", str(tmp_path)])
    assert result.exit_code == 2
    assert "--report" in result.stderr and "is a folder" in result.stderr


def test_a_solve_that_did_not_converge_exits_1_and_the_report_says_so(tmp_path, solved, monkeypatch):
    _, result, _ = solved
    failed = dataclasses.replace(result, converged=False, message="closed form: no finite speed")
    monkeypatch.setattr("invrecon.inverse.solve_problem", lambda problem, method: failed)
    out = tmp_path / "failed.html"
    outcome = runner.invoke(app, ["report", str(INTERSECTION), "--out", str(out), "--method", "crash3"])
    assert outcome.exit_code == 1
    assert "the solve did not converge" in outcome.stderr
    html = out.read_text(encoding="utf-8")
    assert '<div class="status misfit" id="status">' in html
    assert "gave no usable impact speed" in html


def test_a_case_without_rest_evidence_has_its_report_and_plot(tmp_path):
    # RICSAC test 3: measured separation velocities and crush, no rest positions; the chain ends at
    # separation, so there is no path to draw (the diagram indexed one that does not exist); the plot
    # is the impact configuration.
    case = CASES / "ricsac_03.toml"
    out, plot = tmp_path / "ricsac.html", tmp_path / "ricsac.png"
    result = runner.invoke(app, ["solve", str(case), "--report", str(out), "--plot", str(plot)])
    assert result.exit_code == 0, result.output
    assert plot.stat().st_size > 10_000
    html = out.read_text(encoding="utf-8")
    assert "The impact configuration" in html and "The trajectories to rest" not in html
    assert "from the crash3 first estimate and 1 further start(s) (a Sobol screening of the speeds)" in html
    # The arrows carry their hover texts (an annotation's arrow is drawn apart from its empty text).
    titles = re.findall(r"<title>([^<]*)</title>", html)
    assert any(t.startswith("v1: delta-V") for t in titles) and any(
        t.startswith("impulse on v1") for t in titles
    )
    crash3 = _table(html, "crash3-table")
    assert crash3.count("measured (solve.vehicles[].separation), no SPIN2 or trajectory option") == 2
    assert "trajectory option" not in crash3.replace("no SPIN2 or trajectory option", "")
    # A warning that starts with an unknown's name keeps its spelling (it was "Restitution: ...").
    assert "restitution: determined by its prior" in html and "Restitution: determined" not in html
    # The file gives no positions at impact: v1 sits at the origin and v2 is placed by the geometry.
    assert html.count("the origin: the case file gives neither vehicle&#39;s position") == 1
    assert html.count("placed by the impact geometry: its impact centre on its partner&#39;s") == 1


def test_a_case_against_a_fixed_pole_has_its_report(tmp_path):
    # The fixed partner has no solve.vehicles entry, no result and no path: the report names it in the
    # impact configuration and gives the one vehicle's results.
    case = CASES / "pole_impact_example.toml"
    out = tmp_path / "pole.html"
    result = runner.invoke(app, ["report", str(case), "--out", str(out), "--method", "crash3"])
    assert result.exit_code == 0, result.output
    html = out.read_text(encoding="utf-8")
    assert "pole: fixed object" in html and "pole, immovable" in html
    assert "The vehicle at impact and the fixed pole it strikes, to scale" in html
    header = re.search(r'<table id="results-table">\s*<thead>(.*?)</thead>', html, flags=re.S).group(1)
    assert re.findall(r'<th class="vehicle">(.*?)</th>', header) == ["accord"]
    assert "First estimate: SPIN2 + trajectory option + barrier delta-V." in html
    svg = re.search(r'<svg[^>]*aria-label="Scale diagram of the trajectories to rest".*?</svg>', html, re.S)
    assert "<title>pole: fixed pole, diameter" in svg.group(0)  # drawn where the vehicle strikes it


def test_a_long_case_name_is_wrapped_in_the_figure_titles():
    """matplotlib cuts a title at the figure's edge: the intersection case's name (86 characters) lost
    its end in the spin-out diagram."""
    name = "Intersection collision: Honda Accord vs Ford Crown Victoria (SAE 2020-01-0639 worksheet)"
    lines = figure_title(name).split("\n")
    assert len(lines) == 2 and max(len(line) for line in lines) <= 60 and " ".join(lines) == name
    assert figure_title("Spin-out to rest") == "Spin-out to rest"
