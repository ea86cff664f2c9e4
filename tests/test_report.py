"""``pneumo report``: the checks' numbers against closed forms, its errors, and the page in
headless Chromium (renders, no console errors, every check present, figures loaded, PDF).

Expected values are written out here from the formulas and the catalogue and
worked examples they come from (SMC theoretical output, SMC/Mead air consumption),
never read back from the code under test.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import pneumo
from helpers import RunCli
from pneumo.physics.sizing import air_per_stroke, theoretical_force
from pneumo.sizing.checks import CHECK_IDS, sizing_checks

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "components" / "pick_and_place.toml"
CHROMIUM = shutil.which("chromium")
PSI = 4.4482216152605 / 0.0254**2


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``python -m pneumo ARGS`` in a subprocess (the installed pneumo), end to end."""
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "pneumo", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, check=False)


@pytest.fixture(scope="module")
def run() -> tuple[Any, dict[str, Any]]:
    sim = pneumo.load(str(EXAMPLE))
    return sim, sim.run().metrics()


def _by_id(sim: Any, metrics: dict[str, Any], **kw: Any) -> dict[str, Any]:
    return {c.id: c for c in sizing_checks(sim.scenario, metrics, 20.0, kw or None)}


def test_every_check_in_order(run: tuple[Any, dict[str, Any]]) -> None:
    sim, metrics = run
    assert [c.id for c in sizing_checks(sim.scenario, metrics, 20.0)] == list(CHECK_IDS)


def test_theoretical_force_is_smc_s_table() -> None:
    """SMC's theoretical output: 80 mm at 0.6 MPa 3016 N, 40 mm at 0.5 MPa 628 N."""
    assert round(theoretical_force(7e5, 1e5, math.pi * 0.08**2 / 4)) == 3016
    assert round(theoretical_force(6e5, 1e5, math.pi * 0.04**2 / 4)) == 628


def test_air_consumption_worked_examples() -> None:
    """Mead: 2 in bore x 4 in stroke, 30 cycles/min at 80 psi: 2.81 SCFM (rod neglected,
    14.7 psia atmosphere, no temperature correction)."""
    a, stroke = math.pi * (2 * 0.0254) ** 2 / 4, 4 * 0.0254
    per_minute = 2 * air_per_stroke(a, stroke, 94.7 * PSI, 14.7 * PSI) * 30  # ft^3 at 14.7 psia
    assert per_minute / 0.3048**3 == pytest.approx(2.81, abs=0.005)


def test_load_ratio_force_margin_and_lowest_pressure(run: tuple[Any, dict[str, Any]]) -> None:
    sim, metrics = run
    checks = _by_id(sim, metrics)
    p_s, p0 = 1.013e5 + 87 * PSI, 1.013e5
    A_D, A_d = math.pi * 0.04**2 / 4, math.pi * (0.04**2 - 0.016**2) / 4
    F_ext, F_ret = (p_s - p0) * A_D, (p_s - p0) * A_d
    assert checks["load_ratio_extend"].value.startswith(f"{20 / F_ext:.3g} (20 N of "
                                                        f"{F_ext:.4g} N")
    assert checks["load_ratio_retract"].value.startswith(f"{20 / F_ret:.3g} ")
    assert checks["load_ratio_extend"].status == "pass"
    assert checks["force_margin_retract"].value.startswith(f"{F_ret - 20:.4g} N")
    # the retraction needs more: 30 N break-away on the annulus at load ratio 0.5
    p_min = p0 + 30 / (0.5 * A_d)
    assert checks["lowest_supply_pressure"].value.startswith(f"{p_min / 1e5:.4g} bar abs")
    assert checks["lowest_supply_pressure"].status == "pass"


def test_stroke_times_against_targets(run: tuple[Any, dict[str, Any]]) -> None:
    sim, metrics = run
    ok = _by_id(sim, metrics, t_extend=0.25, t_retract=0.25)
    assert ok["t_extend"].status == ok["t_retract"].status == "pass"
    tight = _by_id(sim, metrics, t_extend=0.05)
    assert tight["t_extend"].status == "warn" and tight["t_retract"].status == "pass"
    assert tight["t_extend"].value == f"{metrics['t_extend'] * 1e3:.4g} ms"


def test_impact_energy_against_the_allowable(run: tuple[Any, dict[str, Any]]) -> None:
    sim, metrics = run
    checks = _by_id(sim, metrics)
    for end in ("extended", "retracted"):
        v = metrics[f"v_impact_{end}"]
        energy = 0.5 * 3.0 * v * v
        assert checks[f"impact_{end}"].value == f"{v:.3g} m/s, {energy:.3g} J with 3 kg"
        assert checks[f"impact_{end}"].status == ("warn" if energy > 0.4 else "pass")


def test_air_figures(run: tuple[Any, dict[str, Any]]) -> None:
    sim, metrics = run
    checks = _by_id(sim, metrics)
    p_s = 1.013e5 + 87 * PSI
    A_D, A_d = math.pi * 0.04**2 / 4, math.pi * (0.04**2 - 0.016**2) / 4
    catalogue = (A_D + A_d) * 0.2 * p_s / 1e5 * 1e3  # l ANR per cycle
    assert checks["air_per_cycle"].value.startswith(f"{catalogue:.4g} l ANR")
    per_min = metrics["air_nl_per_cycle"] * 20.0  # l/min ANR at 20 cycles/min
    assert checks["air_per_minute"].value.startswith(f"{per_min:.4g} l/min ANR")
    free = per_min * 1e5 / 1.013e5  # at the 1.013 bar, 20 degC inlet
    assert checks["free_air"].value.startswith(f"{free:.4g} l/min at 1.013 bar abs")


@pytest.mark.parametrize(("args", "words"), [
    (["-o", "r.txt"], "a file name ending in .html"),
    (["-o", "r.html", "--cycles-per-minute", "0"], "cycles per minute > 0"),
    (["-o", "r.html", "--t-extend", "3 bar abs"], "is for a pressure, not a time"),
])
def test_bad_options_exit_2(tmp_path: Path, args: list[str], words: str,
                            run_cli: RunCli) -> None:
    out = run_cli(["report", str(EXAMPLE), *args], tmp_path)
    assert out.returncode == 2 and words in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and not list(tmp_path.iterdir())


def test_a_scenario_without_a_cylinder_is_refused(tmp_path: Path, run_cli: RunCli) -> None:
    out = run_cli(["report", str(ROOT / "examples" / "basics" / "tank_blowdown.toml"), "-o",
                   "r.html"], tmp_path)
    assert out.returncode == 2 and "a sizing report needs a cylinder" in out.stderr
    assert not (tmp_path / "r.html").exists()


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("report")
    args = ["report", str(EXAMPLE), "-o", "report.html", "--cycles-per-minute", "20",
            "--t-extend", "250 ms", "--t-retract", "250 ms"]
    if CHROMIUM:
        args.append("--pdf")
    out = _cli(*args, cwd=folder)
    assert out.returncode == 0, out.stderr
    # the adiabatic chamber A falls to 183 K: the thermal model's check warns too
    assert "16 checks, 3 warn (impact at the extended end, impact at the retracted end, " \
        "thermal model)" in out.stdout
    return folder


def test_the_report_is_one_file(written: Path) -> None:
    text = (written / "report.html").read_text()
    assert "<script" not in text and 'src="http' not in text and "href=" not in text
    assert text.count('src="data:image/png;base64,') == 2  # pressures and position, force


@pytest.mark.skipif(CHROMIUM is None, reason="needs headless Chromium (Debian package "
                    "'chromium')")
def test_the_pdf_is_printed(written: Path) -> None:
    assert (written / "report.pdf").read_bytes()[:5] == b"%PDF-"


@pytest.mark.skipif(CHROMIUM is None, reason="needs headless Chromium (Debian package "
                    "'chromium')")
def test_the_report_renders_in_chromium(written: Path) -> None:
    sync_api = pytest.importorskip("playwright.sync_api", reason="needs the Python package "
                                   "'playwright' (pip install '.[test]')")
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page()
        errors: list[str] = []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto((written / "report.html").as_uri())
        rows = page.evaluate("""[...document.querySelectorAll('tr[data-check]')].map(
            r => [r.dataset.check, r.querySelector('td.status').innerText.toLowerCase(),
                  r.getBoundingClientRect().height])""")
        images = page.evaluate("[...document.images].map(i => i.complete && i.naturalWidth)")
        title = page.title()
        browser.close()
    assert errors == []
    assert [r[0] for r in rows] == list(CHECK_IDS)
    assert all(r[1] in ("pass", "warn", "info") and r[2] > 0 for r in rows)
    status = {r[0]: r[1] for r in rows}
    assert status["impact_extended"] == status["impact_retracted"] == "warn"
    assert status["t_extend"] == status["t_retract"] == "pass"
    assert images and all(w and w > 100 for w in images)
    assert title == "Sizing report: pick_and_place"
    json.dumps(rows)  # plain data came back from the page
