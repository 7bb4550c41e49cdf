"""The reconstruction report in a real browser: headless Chromium through Playwright.

The system's Chromium (the Debian ``chromium`` package, which .ci/run installs) opens the report of
the full solve of the intersection case and of a crash3 case whose name holds a ``<script>``. The
tests are skipped, saying why, where Chromium or Playwright is missing. Set
``INVRECON_REPORT_SCREENSHOT=docs/report_screenshot.png`` to keep a copy of the screenshot (the
README's).
"""

import os
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from invrecon.cli import app

from .conftest import CASES

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
if CHROMIUM is None:
    pytest.skip(
        "no chromium on PATH: the browser tests need the system's Chromium (apt-get install chromium)",
        allow_module_level=True,
    )
sync_api = pytest.importorskip(
    "playwright.sync_api", reason="playwright is not installed: pip install -e '.[test]'"
)

INTERSECTION = CASES / "intersection_honda_crownvic.toml"
INJECTION = "<script>window.__injected = 1; console.error('injected')</script>"


def _report(args: list[str]) -> None:
    result = CliRunner().invoke(app, ["report", *args])
    assert result.exit_code == 0, result.output


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """The full solve's report, and a crash3 report of the case with a script in its name."""
    folder = tmp_path_factory.mktemp("reports")
    full = folder / "intersection.html"
    _report([str(INTERSECTION), "--out", str(full)])
    text = INTERSECTION.read_text(encoding="utf-8")
    case = folder / "injected.toml"
    case.write_text(
        text.replace('name = "Intersection', f'name = "{INJECTION} Intersection', 1), encoding="utf-8"
    )
    injected = folder / "injected.html"
    _report([str(case), "--out", str(injected), "--method", "crash3"])
    return full, injected


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM)
        yield browser
        browser.close()


def _open(browser, path: Path):
    """A page showing ``path``, with the console errors and page errors it raised."""
    page = browser.new_page(viewport={"width": 1200, "height": 1500})
    errors = []
    page.on("console", lambda message: errors.append(message.text) if message.type == "error" else None)
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(path.as_uri(), wait_until="load")
    return page, errors


def test_the_report_loads_without_console_errors(browser, reports):
    page, errors = _open(browser, reports[0])
    assert page.title().startswith("Reconstruction report: Intersection collision")
    assert errors == []
    page.close()


def test_the_results_table_shows_both_vehicles_with_intervals(browser, reports):
    page, _ = _open(browser, reports[0])
    headers = page.locator("#results-table th.vehicle").all_inner_texts()
    assert headers == ["accord", "crown_victoria"]
    speeds = page.locator("#results-table tbody tr").first.locator("td.interval").all_inner_texts()
    assert len(speeds) == 2
    for text in speeds:
        value, interval = text.split(" mph ")
        lo, hi = (float(v) for v in interval.strip("[]").split(", "))
        assert lo < float(value) < hi
        assert 45.0 < float(value) < 55.0
    assert page.locator("#results-table td.interval").count() == 2 * 9
    page.close()


def test_every_figure_renders_with_a_size(browser, reports):
    page, _ = _open(browser, reports[0])
    figures = page.locator("figure svg")
    assert figures.count() == 3
    for k in range(figures.count()):
        box = figures.nth(k).bounding_box()
        assert box["width"] > 300 and box["height"] > 200, box
    # Hover values: the SVG titles of the trajectories' outlines.
    assert page.locator("#figure-trajectories svg title").count() > 10
    page.close()


def test_a_script_in_the_case_name_shows_as_text(browser, reports):
    page, errors = _open(browser, reports[1])
    assert page.inner_text("#case-title").startswith(INJECTION)
    assert page.evaluate("typeof window.__injected") == "undefined"
    assert page.locator("script").count() == 0
    assert errors == []
    page.close()


def test_a_screenshot_is_written(browser, reports, tmp_path):
    page, _ = _open(browser, reports[0])
    picture = tmp_path / "report.png"
    page.screenshot(path=str(picture))
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert picture.stat().st_size > 50_000
    keep = os.environ.get("INVRECON_REPORT_SCREENSHOT")
    if keep:
        shutil.copyfile(picture, keep)
    page.close()
