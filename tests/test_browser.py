"""End-to-end: the teaching page in headless Chromium (Debian's ``chromium``) driven by Playwright.

The page is loaded from a real ``pneumo serve``; the tests run the paper
scenario, check that the animation moves and the scopes hold the run, submit an
invalid value, download the CSV and compare it with ``pneumo run --csv``, and
fail on any JavaScript console error.  A screenshot of the page after a run
goes to ``tmp_path``, or to ``docs/img/`` with ``PNEUMO_UPDATE_SCREENSHOTS=1``.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from pneumo.cli import main
from serving import ROOT, served

CHROMIUM = "/usr/bin/chromium"

if not Path(CHROMIUM).exists() and shutil.which("chromium") is None:
    pytest.skip("the browser tests need headless Chromium: install the Debian package "
                "'chromium' (.ci/run does)", allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason="the browser tests need the "
                               "Python package 'playwright' (pip install '.[test]')")


@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    with served("--workers", "2", "--examples", str(ROOT / "examples")) as (url, _):
        yield url


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    exe = CHROMIUM if Path(CHROMIUM).exists() else shutil.which("chromium")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture
def console_errors() -> list[str]:
    """Console errors of the page; a test removes those it provokes on purpose."""
    return []


@pytest.fixture
def page(browser: Any, server: str, console_errors: list[str]) -> Iterator[Any]:
    context = browser.new_context(viewport={"width": 1400, "height": 1000},
                                  accept_downloads=True)
    pg = context.new_page()
    errors = console_errors
    pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(server + "/")
    pg.wait_for_function("document.getElementById('status').textContent.startsWith('ready')")
    yield pg
    context.close()
    assert errors == [], f"JavaScript console errors: {errors}"


def _screenshot_path(name: str, tmp_path: Path) -> Path:
    """``docs/img/NAME`` with ``PNEUMO_UPDATE_SCREENSHOTS=1``, else in ``tmp_path``."""
    update = os.environ.get("PNEUMO_UPDATE_SCREENSHOTS") == "1"
    return (ROOT / "docs" / "img" if update else tmp_path) / name


def _run(page: Any) -> None:
    page.click("#run")
    page.wait_for_function("document.getElementById('status').textContent.startsWith('ran')"
                           " || document.getElementById('status').textContent === 'error'",
                           timeout=120_000)


def test_run_animate_and_scopes(page: Any, tmp_path: Path) -> None:
    assert page.input_value("#scenario") == "paper"
    _run(page)
    assert page.text_content("#status").startswith("ran paper")
    # the scopes hold the run's data: every sample, in bar abs and mm
    run = page.evaluate("window.pneumoPage.state.run.data")
    plots = page.evaluate("window.pneumoPage.state.plots.map(u => u.data)")
    assert plots[0][0] == run["t"]
    assert plots[0][1] == pytest.approx([p / 1e5 for p in run["pA"]])
    assert plots[0][2] == pytest.approx([p / 1e5 for p in run["pB"]])
    assert plots[1][1] == pytest.approx([x * 1e3 for x in run["x"]])
    # scrubbing moves the piston, the load and the colours: the frames differ
    cut = page.locator("#cutaway")
    page.evaluate("window.pneumoPage.seek(0.05)")
    first, piston_first = cut.screenshot(), page.get_attribute("#piston", "x")
    page.evaluate("window.pneumoPage.seek(0.25)")
    second, piston_second = cut.screenshot(), page.get_attribute("#piston", "x")
    assert first != second
    assert float(piston_second) > float(piston_first)
    assert "valve extend" in page.text_content("#readout")
    # drag across a scope zooms both in time; hovering shows the values in the legends
    page.locator("#scope-x").scroll_into_view_if_needed()
    box = page.locator("#scope-p .u-over").bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + box["width"] * 0.1, y)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] * 0.3, y, steps=8)
    page.mouse.up()
    scales = page.evaluate("window.pneumoPage.state.plots.map(u => [u.scales.x.min, "
                           "u.scales.x.max])")
    assert scales[0] == scales[1]
    assert 0.1 < scales[0][0] < scales[0][1] < 1.0
    page.mouse.move(box["x"] + box["width"] * 0.5, y)
    legend = page.locator("#scope-p .u-legend").text_content()
    assert "chamber A [bar abs]" in legend and "bar abs]-" not in legend
    page.dblclick("#scope-p .u-over")
    # play runs the clock forward, pause stops it
    page.select_option("#speed", "1")
    page.click("#play")
    page.wait_for_function("window.pneumoPage.state.t > 0.5")
    page.click("#play")
    assert page.text_content("#play") == "Play"
    page.evaluate("window.pneumoPage.seek(0.2)")
    shot = _screenshot_path("teaching_page.png", tmp_path)
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 10_000


def test_invalid_value_is_shown_next_to_its_field(page: Any, console_errors: list[str],
                                                  capsys: pytest.CaptureFixture[str],
                                                  tmp_path: Path) -> None:
    assert main(["run", "paper", "--set", "components.cylinder.bore=-5 mm"]) == 2
    cli = capsys.readouterr().err.strip().removeprefix("pneumo: error: ")
    # the page says it as a form does: the field's label and the value, then the rule
    label = page.text_content('.field[data-key="components.cylinder.bore"] label')
    cli = f"{label}: -5 mm: " + cli.split(": ", 2)[2]
    field = page.locator('[name="components.cylinder.bore"]')
    error = page.locator('.field[data-key="components.cylinder.bore"] .field-error')
    # checked as soon as the field is left, before any run
    field.fill("-5 mm")
    field.press("Tab")
    error.wait_for()
    assert error.text_content() == cli
    assert console_errors == []
    # and refused by Run with the same message
    _run(page)
    assert error.is_visible()
    assert error.text_content() == cli
    page.locator('.field[data-key="components.cylinder.bore"]').scroll_into_view_if_needed()
    page.locator("#form-panel").screenshot(path=str(_screenshot_path("teaching_error.png",
                                                                     tmp_path)))
    # the browser logs the refused request (HTTP 400) itself: expected, and the only one
    assert console_errors == [
        "Failed to load resource: the server responded with a status of 400 (Bad Request)"]
    console_errors.clear()
    # a good value clears it and runs
    field.fill("63 mm")
    _run(page)
    assert page.locator(".field-error").count() == 0
    assert page.evaluate("window.pneumoPage.state.run.data.geometry.bore") == pytest.approx(0.063)


def test_csv_download_is_pneumo_run_csv(page: Any, tmp_path: Path) -> None:
    page.fill('[name="components.load.mass"]', "12 kg")
    _run(page)
    with page.expect_download() as info:
        page.click("#download-csv")
    download = info.value
    assert download.suggested_filename == "paper.csv"
    got = tmp_path / "page.csv"
    download.save_as(got)
    ref = tmp_path / "ref.csv"
    assert main(["run", "paper", "-q", "--set", "components.load.mass=12 kg", "--csv",
                 str(ref)]) == 0
    assert got.read_text() == ref.read_text()
    with page.expect_download() as info:
        page.click("#download-toml")
    scenario = tmp_path / info.value.suggested_filename
    info.value.save_as(scenario)
    assert main(["run", str(scenario), "-q"]) == 0


def test_other_scenarios_load_their_forms(page: Any) -> None:
    page.select_option("#scenario", "examples/seed/paper_buffer")
    page.wait_for_selector('[name="components.buffer.V"]', state="attached")
    page.select_option("#scenario", "S4")
    page.wait_for_selector('[name="components.valve.switching_time"]', state="attached")
    _run(page)
    positions = page.evaluate("window.pneumoPage.state.run.data.valve.positions")
    assert len(positions) == 3


def _diagram_state(page: Any) -> dict:
    return page.evaluate("""() => {
      const svg = document.querySelector('#diagram svg');
      const slider = svg.querySelector('g.slider[data-slider="valve"]');
      const piston = svg.querySelector('g.piston');
      const line = svg.querySelector('g.connection[data-connection="5"] polyline.line');
      const pipe = svg.querySelector(
        'g.component[data-name="pipe_A"] g.pipe-end[data-port="b"] polyline');
      const flows = Array.from(svg.querySelectorAll('polygon.flow'))
        .filter(p => p.getAttribute('visibility') === 'visible').length;
      return {components: svg.querySelectorAll('g.component').length,
              connections: svg.querySelectorAll('g.connection').length,
              slider: slider.getAttribute('transform'),
              piston: piston.getAttribute('transform'),
              stroke: line.getAttribute('stroke'), pipe: pipe.getAttribute('stroke'), flows};
    }""")


def test_the_circuit_diagram_moves_with_the_run(page: Any, tmp_path: Path) -> None:
    _run(page)
    diagram = page.locator("#diagram svg")
    assert diagram.is_visible()
    page.evaluate("window.pneumoPage.seek(0.5)")
    extending, shot_a = _diagram_state(page), diagram.screenshot()
    page.evaluate("window.pneumoPage.seek(1.5)")
    retracting, shot_b = _diagram_state(page), diagram.screenshot()
    assert extending["components"] == 10 and extending["connections"] == 10
    assert extending["slider"] != retracting["slider"]  # the valve's squares moved
    assert extending["piston"] != retracting["piston"]
    assert extending["stroke"] != retracting["stroke"]  # cylinder.A's line recoloured
    assert extending["pipe"] == extending["stroke"]  # and pipe_A's half that ends on it
    assert shot_a != shot_b
    page.evaluate("window.pneumoPage.seek(0.1)")
    assert _diagram_state(page)["flows"] > 0  # air flows while the piston extends
    page.locator("#stage").screenshot(path=str(_screenshot_path("teaching_diagram.png",
                                                                tmp_path)))
    # the diagram downloads as the file pneumo schematic writes
    with page.expect_download() as info:
        page.click("#download-svg")
    assert info.value.suggested_filename == "paper.svg"
    got = tmp_path / "page.svg"
    info.value.save_as(got)
    ref = tmp_path / "ref.svg"
    assert main(["schematic", "paper", "-q", "-o", str(ref)]) == 0
    assert got.read_text() == ref.read_text()
    # the colour scale is the teacher's when set on the page
    page.fill("#p-hi", "7")
    page.dispatch_event("#p-hi", "change")
    assert page.evaluate("window.pneumoPage.state.norm") == [1, 7]


def test_control_example_shows_set_point_and_commands_at_1024_px(browser: Any, server: str,
                                                                  tmp_path: Path) -> None:
    context = browser.new_context(viewport={"width": 1024, "height": 900})
    page = context.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(server + "/")
    page.wait_for_function("document.getElementById('status').textContent.startsWith('ready')")
    page.select_option("#scenario", "examples/control/dual_pressure")
    page.wait_for_selector('[name="control.gains.kx"]', state="attached")
    page.fill('[name="control.setpoint"]', "0 s: 150 mm")
    _run(page)
    assert page.text_content("#status").startswith("ran dual_pressure"), page.text_content(
        "#status")
    titles = page.evaluate("window.pneumoPage.state.plots.map(u => u.root.querySelector("
                           "'.u-title').textContent)")
    assert titles[-1] == "valve commands"
    labels = page.evaluate("window.pneumoPage.state.plots[1].series.map(s => s.label)")
    assert "set-point [mm]" in labels
    setpoint = page.evaluate("window.pneumoPage.state.plots[1].data[2]")
    assert setpoint[-1] == pytest.approx(150.0)
    # both valves of the circuit move
    page.evaluate("window.pneumoPage.seek(0.02)")
    first = page.evaluate("Array.from(document.querySelectorAll('#diagram g.slider'))"
                          ".map(g => g.getAttribute('transform'))")
    moved = [False, False]
    for t in (0.1, 0.3, 0.6, 1.2, 1.8):
        page.evaluate(f"window.pneumoPage.seek({t})")
        now = page.evaluate("Array.from(document.querySelectorAll('#diagram g.slider'))"
                            ".map(g => g.getAttribute('transform'))")
        moved = [m or a != b for m, a, b in zip(moved, first, now, strict=True)]
    assert moved == [True, True]
    # the readout stays inside its box; the load's mass inside its block
    widths = page.evaluate("[document.getElementById('readout').scrollWidth, "
                           "document.getElementById('readout').clientWidth]")
    assert widths[0] <= widths[1]
    text = page.locator("#load text").bounding_box()
    block = page.locator("#load rect").bounding_box()
    assert text["x"] >= block["x"] and text["x"] + text["width"] <= block["x"] + block["width"]
    page.screenshot(path=str(_screenshot_path("teaching_control.png", tmp_path)),
                    full_page=True)
    # a small load with a long mass: its label still inside the block
    page.select_option("#scenario", "examples/components/single_acting")
    page.wait_for_selector('[name="components.cylinder.spring_rate"]', state="attached")
    page.fill('[name="components.load.mass"]', "12.345 kg")
    _run(page)
    assert page.text_content("#load text").startswith("12.3")
    text = page.locator("#load text").bounding_box()
    block = page.locator("#load rect").bounding_box()
    assert text["x"] >= block["x"] and text["x"] + text["width"] <= block["x"] + block["width"]
    context.close()
    assert errors == []


def test_cushioned_example_shows_its_cushions(page: Any) -> None:
    """The cut-away marks the stretch of stroke each air cushion covers (issue 14)."""
    page.select_option("#scenario", "examples/components/cushioned")
    page.wait_for_selector('[name="components.load.mass"]', state="attached")
    _run(page)
    assert page.locator("#cutaway rect.cushion").count() == 4
    assert page.locator('#cutaway rect.cushion[data-end="B"]').count() == 2
    assert page.text_content("#status").startswith("ran")


def test_before_a_run_the_page_shows_the_circuit_and_the_cylinder_readably(
        browser: Any, server: str, tmp_path: Path) -> None:
    context = browser.new_context(viewport={"width": 1024, "height": 800})
    page = context.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(server + "/")
    page.wait_for_function("document.getElementById('status').textContent.startsWith('ready')")
    page.wait_for_selector("#diagram svg g.component")
    assert page.evaluate("window.pneumoPage.state.preview") is True
    assert page.locator("#cutaway #piston").count() == 1
    assert page.is_disabled("#play")
    # every label of the diagram and the cut-away at least 11 px tall on a 1024 px screen
    smallest = page.evaluate("""() => {
      let least = Infinity;
      for (const svg of [document.querySelector('#diagram svg'),
                         document.getElementById('cutaway')]) {
        const scale = svg.getBoundingClientRect().width / svg.viewBox.baseVal.width;
        for (const t of svg.querySelectorAll('text')) {
          if (!t.getBBox().width) continue;
          least = Math.min(least, parseFloat(t.getAttribute('font-size')) * scale);
        }
      }
      return least;
    }""")
    assert smallest >= 10.9, smallest
    page.screenshot(path=str(_screenshot_path("teaching_preview.png", tmp_path)))
    # a bare number in a length field: said as a form says it
    field = page.locator('[name="components.cylinder.bore"]')
    label = page.text_content('.field[data-key="components.cylinder.bore"] label')
    field.fill("80")
    field.press("Tab")
    error = page.locator('.field[data-key="components.cylinder.bore"] .field-error')
    error.wait_for()
    assert error.text_content() == f"{label}: 80 needs a unit, e.g. 80 mm"
    context.close()
    assert errors == []
