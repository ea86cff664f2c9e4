"""What new users hit, second round (issue 27): generated code for every controller the
registry accepts, cushion rebound, the thermal assumption, closed-loop summaries."""

from __future__ import annotations

import re
import shutil
import subprocess
import textwrap
from pathlib import Path

import numpy as np
import pytest

from pneumo import cli
from pneumo.export.codegen import c_files, structured_text
from pneumo.export.commands import controller_of
from pneumo.export.sil import GCC_FLAGS, c_step
from pneumo.simulation import load

ROOT = Path(__file__).resolve().parents[1]
CUSTOM = ROOT / "examples" / "control" / "custom" / "pd_force.toml"

#: a P controller with a deadband: its step never touches its state
DEADBAND = '''
import numpy as np
from pneumo.control import I, O, controller, slots

P = slots("band", "gain")
S = slots("unused")


@controller(P, S, setpoint="length", defaults={"band": "0.5 mm", "gain": 1.0},
            dimensions={"band": "length", "gain": "ratio"})
def step(p, s, i, o):
    """Extend below the band, retract above it, hold inside."""
    e = p[P.gain] * (i[I.setpoint] - i[I.x])
    command = 0.0
    if e > p[P.band]:
        command = 1.0
    elif e < -p[P.band]:
        command = -1.0
    o[O.command_A] = command
    o[O.command_B] = 0.0
    o[O.duty] = 1 / 2 + 1 / 2
'''

#: a step that reads no input and no state: constant commands, an integer quotient
CONSTANT = '''
import numpy as np
from pneumo.control import O, controller, slots

P = slots("gain")
S = slots("unused")


@controller(P, S, setpoint="length", defaults={"gain": 1.0}, dimensions={"gain": "ratio"})
def step(p, s, i, o):
    """Always extend, at half duty (Python's 1 / 2 is 0.5)."""
    o[O.command_A] = 1.0
    o[O.command_B] = 0.0
    o[O.duty] = 1 / 2
'''


def _scenario(tmp_path: Path, source: str) -> Path:
    """The custom example's plant and loop, driven by ``source``'s ``step``."""
    (tmp_path / "mine.py").write_text(textwrap.dedent(source))
    text = CUSTOM.read_text().replace('controller = "pd_force.py:pd_force_step"',
                                      'controller = "mine.py:step"')
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path


def _need_gcc() -> None:
    if shutil.which("gcc") is None:
        pytest.skip("gcc not found: install the Debian package 'gcc'")


# -- item 1: sil and pil on every controller the registry accepts ----------------------

def test_sil_runs_a_controller_that_never_writes_its_state(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """On main: 'gcc refused the generated C: unused variable 's'', a traceback."""
    _need_gcc()
    path = _scenario(tmp_path, DEADBAND)
    assert cli.main(["sil", str(path), "--set", "simulation.t_end=0.3"]) == 0
    out = capsys.readouterr().out
    assert "300 samples compared, 0 with a different command" in out and "identical" in out


def test_pil_runs_a_controller_that_never_writes_its_state(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for tool, package in (("avr-gcc", "gcc-avr"), ("simavr", "simavr")):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not found: install the Debian package '{package}'")
    path = _scenario(tmp_path, DEADBAND)
    assert cli.main(["pil", str(path), "--samples", "100"]) == 0
    assert "commands different from Python: 0" in capsys.readouterr().out


@pytest.mark.parametrize("source", [DEADBAND, CONSTANT], ids=["deadband", "constant"])
def test_c_of_a_lean_step_compiles_warning_free_and_divides_as_python(
        tmp_path: Path, source: str) -> None:
    """No state, no input read: gcc -Wall -Wextra -Werror says nothing; ``1 / 2`` is 0.5 in
    the C as in Python (an integer quotient in C would be 0)."""
    _need_gcc()
    ctl = controller_of(load(_scenario(tmp_path, source)))
    for name, text in c_files(ctl).items():
        (tmp_path / name).write_text(text)
    source_c = next(tmp_path.glob("pn_*.c"))
    proc = subprocess.run(["gcc", *GCC_FLAGS, str(source_c), "-o", str(tmp_path / "lib.so"),
                           "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    step, scratch = c_step(ctl)
    try:
        i = np.array([0.0, 1e-3, 0.10, 4e5, 4e5, 7e5, 0.2, 0.0, 0.0])
        o_c, o_py = np.zeros(3), np.zeros(3)
        step(ctl.values, np.zeros(1), i, o_c)
        ctl.step(ctl.values, np.zeros(1), i, o_py)
    finally:
        scratch.cleanup()
    assert np.array_equal(o_c, o_py) and o_c[2] in (0.5, 1.0)


def test_a_slot_past_the_end_is_refused_at_load(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    """``s[P.gain]`` (index 1 of a one-state controller) would make C read past its state."""
    path = _scenario(tmp_path, DEADBAND.replace('o[O.command_B] = 0.0',
                                                'o[O.command_B] = s[P.gain]'))
    assert cli.main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "s[1] is past the end" in err and "mine.py" in err, err


def test_structured_text_names_every_slot(tmp_path: Path) -> None:
    """The block reads ``par_band``, ``in_x``, writes ``out_command_A`` and
    ``state_...``: no ``p[1]``, ``o[2]``, ``stage_s[3]`` (and it parses, once)."""
    ctl = controller_of(load(ROOT / "examples" / "control" / "position_pid.toml"))
    st = structured_text(ctl)
    body = st[st.rindex("END_VAR"):]
    assert not re.findall(r"\b(?:stage_)?[psio]\[", st)
    assert "ARRAY" not in st
    assert "kp := par_kp;" in body and "ki := par_ki;" in body
    assert re.search(r"^\s*state_integral := ", body, re.M)
    assert re.search(r"^\s*out_command_A := ", body, re.M)
    assert "speed_estimate1_x := in_x;" in body
    lean = structured_text(controller_of(load(_scenario(tmp_path, DEADBAND))))
    assert "(par_gain * (in_setpoint - in_x))" in lean and "out_duty := " in lean
    assert "state_unused : LREAL;" in lean and not re.findall(r"\b[psio]\[", lean)
    blark = pytest.importorskip("blark.parse", reason="blark (a test dependency) parses ST")
    result = blark.parse_source_code(st)
    assert result.exception is None, result.exception


# -- item 2: a piston that rebounds in its cushion -------------------------------------

CUSHIONED = ROOT / "examples" / "components" / "cushioned.toml"


def _axis(needle: str) -> list[str]:
    """The user's axis: 32/12 x 100 mm, 2 kg, 6 bar gauge, the example's cushions (18 mm)
    with both needles at ``needle``."""
    return ["components.cylinder.bore=32 mm", "components.cylinder.rod=12 mm",
            "components.cylinder.stroke=100 mm", "components.load.mass=2 kg",
            "components.supply.p=6 bar gauge", "components.cylinder.pB0=7.013 bar abs",
            f"components.cylinder.cushion_A.needle.C={needle}",
            f"components.cylinder.cushion_B.needle.C={needle}"]


HARD = _axis("0.1 dm^3/(s bar)")  # the needle nearly shut: the piston bounces
WELL_SET = _axis("0.5 dm^3/(s bar)")


@pytest.fixture(scope="module")
def hard_run() -> tuple[object, object, dict[str, float | None]]:
    sim = load(CUSHIONED, HARD)
    result = sim.run()
    return sim, result, result.metrics()


def _turns_from_speed(result: object, end: str) -> list[float]:
    """The turns back in the first pass into the cushion, found another way: the
    positions where the speed changes sign, from the entry to the first bumper contact."""
    sign = 1.0 if end == "extended" else -1.0
    x, v = result.role("x"), result.role("v")  # type: ignore[attr-defined]
    entry = float(result.role(f"cushion_{end}_entry")[0])  # type: ignore[attr-defined]
    bumper = result.signals["cylinder.F_bumper"].values  # type: ignore[attr-defined]
    depth = sign * (x - entry)
    start = int(np.nonzero((depth[:-1] < 0) & (depth[1:] >= 0) & (sign * v[1:] > 0))[0][0])
    stop = start + int(np.nonzero(bumper[start:] != 0.0)[0][0])
    # runs of records moving one way: the deepest of each forward run, the shallowest
    # of each backward run
    turns, peak, trough, forward = [], -np.inf, np.inf, True
    for k in range(start, stop):
        # a record where the speed has just changed sign is the extreme of both runs
        if sign * v[k] < -1e-6 and forward:
            peak = max(peak, float(depth[k]))
            forward, trough = False, float(depth[k])
        elif sign * v[k] > 1e-6 and not forward:
            trough = min(trough, float(depth[k]))
            turns.append(peak - trough)
            forward, peak = True, float(depth[k])
        if forward:
            peak = max(peak, float(depth[k]))
        else:
            trough = min(trough, float(depth[k]))
    if not forward:
        turns.append(peak - trough)
    return [t for t in turns if t > 1e-5]


def test_a_rebound_in_the_cushion_is_measured(hard_run: tuple) -> None:
    """The needle at 0.1 dm^3/(s bar): the piston stops at 91.9 mm, is pushed back to
    88.8, creeps to 96.1, back to 95.7, then reaches the bumper (the user's report: 94.8,
    88.7, 98.5, 95.5).  On main the metrics have no rebound and the run says nothing."""
    _, result, m = hard_run
    for end in ("extended", "retracted"):
        independent = _turns_from_speed(result, end)
        assert m[f"rebound_turns_{end}"] == len(independent) == 2
        assert m[f"rebound_{end}"] == pytest.approx(max(independent), abs=2e-6)
    assert m["rebound_extended"] == pytest.approx(3.05e-3, abs=0.05e-3)
    assert m["rebound_retracted"] == pytest.approx(2.76e-3, abs=0.05e-3)


def test_the_rebound_is_a_warning_in_the_summary_and_the_report(
        hard_run: tuple, capsys: pytest.CaptureFixture[str]) -> None:
    from pneumo.cli import summary
    from pneumo.sizing.checks import sizing_checks
    from pneumo.sizing.notes import run_notes

    sim, result, m = hard_run
    text = summary(sim.name, "", m, result.info)
    assert re.search(r"cushion rebound, extending +rebound_extended +turned back 2 times, "
                     r"the farthest 3\.0\d mm", text), text
    warnings = [n for n in run_notes(sim.scenario, m) if "rebounds" in n]
    assert len(warnings) == 2 and warnings[0].startswith("warning: ")
    assert "3.05 mm" in warnings[0] and "open the needle" in warnings[0]
    assert "lower the supply pressure" in warnings[0] and "longer cushion" in warnings[0]
    checks = {c.id: c for c in sizing_checks(sim.scenario, m, 10.0)}
    assert checks["rebound_extended"].status == checks["rebound_retracted"].status == "warn"
    assert "2.76 mm" in checks["rebound_retracted"].value


def test_a_well_set_cushion_shows_no_rebound() -> None:
    """The needle opened to 0.5 dm^3/(s bar): the piston runs through the cushion onto
    the bumper without turning (impact 0.14 m/s extended, 0.22 m/s retracted)."""
    from pneumo.sizing.checks import sizing_checks
    from pneumo.sizing.notes import run_notes

    sim = load(CUSHIONED, WELL_SET)
    m = sim.run().metrics()
    assert m["rebound_extended"] == m["rebound_retracted"] == 0.0
    assert m["rebound_turns_extended"] == m["rebound_turns_retracted"] == 0.0
    assert not [n for n in run_notes(sim.scenario, m) if "rebound" in n]
    checks = {c.id: c for c in sizing_checks(sim.scenario, m, 10.0)}
    assert checks["rebound_extended"].status == checks["rebound_retracted"].status == "pass"
    assert checks["rebound_extended"].value == "none"


# -- item 6: the thermal assumption ----------------------------------------------------

@pytest.fixture(scope="module")
def both_models() -> tuple[object, dict[str, float | None], object, dict[str, float | None]]:
    """The cushioned example run adiabatic (its default) and isothermal."""
    adiabatic = load(CUSHIONED)
    result = adiabatic.run()
    isothermal = load(CUSHIONED, ["gas.thermal=isothermal"])
    return adiabatic, result.metrics(), result, isothermal.run().metrics()


def test_the_summary_says_which_thermal_model_ran() -> None:
    from pneumo.cli import summary
    from pneumo.sizing.thermal import thermal_model

    default = load(CUSHIONED)
    assert thermal_model(default.scenario) == (
        "adiabatic", "adiabatic chambers (gas.thermal, the default: no heat from the walls)")
    chosen = load(CUSHIONED, ["components.cylinder.thermal=isothermal"])
    name, text = thermal_model(chosen.scenario)
    assert name == "isothermal" and "components.cylinder.thermal" in text
    lines = summary("x", "", {}, {"solver": "fast"}, text).splitlines()
    assert lines[2] == f"  thermal model: {text}"


def test_a_cold_chamber_is_the_isentropic_expansion_and_a_warning(both_models: tuple) -> None:
    """Chamber A exhausts from its charge at the 0.6 s switch without heat from the walls:
    the gas left in it expands isentropically, T = T0 (p/p0)^((k-1)/k), down to 181 K."""
    from pneumo.sizing.notes import run_notes

    sim, m, result, m_iso = both_models
    t, p, T = result.t, result["cylinder.A.p"], result["cylinder.A.T"]
    k0 = int(np.searchsorted(t, 0.6, side="right"))
    k = int(np.argmin(T))
    expected = T[k0] * (p[k] / p[k0]) ** (0.4 / 1.4)
    assert m["TA_min"] == pytest.approx(expected, rel=1e-4)
    assert m["TA_min"] == pytest.approx(181.15, abs=0.1) and m["TB_min"] < 240.0
    warning = [n for n in run_notes(sim.scenario, m) if "thermal assumption" in n]
    assert len(warning) == 1 and warning[0].startswith("warning: in the adiabatic model")
    assert "chambers A and B of 'cylinder' fell to 181.2 K (-92 °C) and 168.7 K" in warning[0]
    assert "--set gas.thermal=isothermal" in warning[0]
    assert m_iso["TA_min"] == pytest.approx(293.15, abs=1e-6)
    assert not [n for n in run_notes(sim.scenario, m_iso) if "thermal assumption" in n]


def test_the_report_compares_the_impacts_of_both_models(both_models: tuple) -> None:
    """Extended impact 0.0295 m/s adiabatic, 0.110 m/s isothermal: 3.7 times, a warning;
    within 30 % it passes."""
    from pneumo.sizing.checks import sizing_checks
    from pneumo.sizing.thermal import depends_on_model, impact_spread

    sim, m, _, m_iso = both_models
    ratio = m_iso["v_impact_extended"] / m["v_impact_extended"]
    assert ratio == pytest.approx(3.71, abs=0.02)
    checks = {c.id: c for c in sizing_checks(sim.scenario, m, 10.0, other=m_iso)}
    row = checks["thermal_sensitivity"]
    assert row.status == "warn" and f"({ratio - 1:+.0%})" in row.value, row.value
    assert checks["thermal_model"].status == "warn" and "181.2 K" in checks["thermal_model"].value
    alone = {c.id: c for c in sizing_checks(sim.scenario, m, 10.0)}
    assert alone["thermal_sensitivity"].status == "info"
    # the pick-and-place axis: 2.44 against 2.66 m/s (+9 %) and 2.02 against 2.13 m/s
    close = impact_spread({"v_impact_extended": 2.44, "v_impact_retracted": 2.02},
                          {"v_impact_extended": 2.66, "v_impact_retracted": 2.13})
    assert not depends_on_model(close)
    assert depends_on_model(impact_spread({"v_impact_extended": 2.0}, {}))  # one model only


def test_the_report_command_runs_both_models(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r.html"
    assert cli.main(["report", str(CUSHIONED), "-o", str(out)]) == 0
    assert "impact speed, adiabatic against isothermal" in capsys.readouterr().out
    text = out.read_text()
    assert "thermal model: adiabatic chambers" in text
    assert "compared with a run in the isothermal model" in text
    assert re.search(r'<tr class="warn" data-check="thermal_sensitivity">', text)


# -- item 8: tables, summaries, units, the FMU, the docs --------------------------------

def test_export_fmu_takes_a_built_in_scenario_s_name(tmp_path: Path) -> None:
    """On main: "FILE = 'S1': a scenario file (a built-in scenario: copy it ...)"."""
    pytest.importorskip("pythonfmu")
    import zipfile

    from pneumo.simulation import preset_path

    out = tmp_path / "s1.fmu"
    assert cli.main(["export-fmu", "S1", "-o", str(out)]) == 0
    with zipfile.ZipFile(out) as fmu:
        packed = [n for n in fmu.namelist() if n.endswith("scenario.toml")]
        assert len(packed) == 1
        assert fmu.read(packed[0]).decode() == preset_path("S1").read_text()
        assert b'name="cylinder.x"' in fmu.read("modelDescription.xml")


#: a proportional duty on the position error: its gain is per metre
PER_METRE = DEADBAND.replace(
    'defaults={"band": "0.5 mm", "gain": 1.0},\n            dimensions={"band": "length", '
    '"gain": "ratio"})',
    'defaults={"band": "0.5 mm", "gain": "0.1 1/mm"},\n            dimensions={"band": '
    '"length", "gain": "1/m"})')


def test_a_gain_per_metre_is_accepted(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                      ) -> None:
    """On main: "unknown dimension '1/m'" when the module is loaded."""
    from pneumo.units import dimension_named, parse_quantity

    assert PER_METRE != DEADBAND
    assert parse_quantity("2 1/mm", "per_length") == 2000.0
    assert parse_quantity("0.5 s/m", "time_per_length") == 0.5
    assert parse_quantity("50 1/(mm s)", "per_length_time") == 50_000.0
    assert dimension_named("1/m") == "per_length" and dimension_named("N/m") == "stiffness"
    path = _scenario(tmp_path, PER_METRE)
    sim = load(path, ["control.gains.gain=2 1/mm"])
    spec = sim.control.spec
    assert spec.dimensions["gain"] == "per_length" and spec.defaults["gain"] == 100.0
    assert sim.control.params[spec.params.index("gain")] == 2000.0
    st = structured_text(controller_of(sim))
    assert "par_gain : LREAL := 2000.0; (* [1/m] *)" in st
    assert cli.main(["run", str(path), "--set", "control.gains.gain=2 N"]) == 2
    err = capsys.readouterr().err
    assert "control.gains.gain" in err and "per length" in err and err.count("\n") == 1, err


def _position_run(t: np.ndarray, x: np.ndarray, sp: np.ndarray) -> object:
    from pneumo.results.result import Result, Signal

    signals = {"c.x": Signal("c.x", "m", x), "sp": Signal("sp", "m", sp)}
    return Result(t, signals, roles={"x": "c.x", "setpoint": "sp"},
                  info={"setpoint_dimension": "length", "valve_switches": 10})


def test_a_profile_has_no_rise_time_and_a_step_has_its_own() -> None:
    """A set-point moved every 1 ms scan (a profile): on main its last scan's increment
    was taken for a step, 'rise time 0.001 s'.  A first-order answer to a real step rises
    10-90 % in tau ln 9."""
    from pneumo.results.control_metrics import control_metrics

    t = np.arange(0.0, 1.0, 1e-3)
    moving = control_metrics(_position_run(t, np.roll(t * 0.2, 1), t * 0.2))
    assert moving["rise_s"] is None and moving["overshoot_mm"] is None
    assert moving["sse_mm"] == pytest.approx(0.2e-3 * 1e3)  # one scan behind
    tau = 0.05
    # from rest at 0 to a set-point of 100 mm held from the start, and a step at 0.2 s
    first = control_metrics(_position_run(t, 0.1 * (1 - np.exp(-t / tau)),
                                          np.full_like(t, 0.1)))
    sp_step = np.where(t < 0.2, 0.0, 0.1)
    x = np.where(t < 0.2, 0.0, 0.1 * (1 - np.exp(-(t - 0.2) / tau)))
    later = control_metrics(_position_run(t, x, sp_step))
    for figures in (first, later):
        assert figures["rise_s"] == pytest.approx(tau * np.log(9.0), abs=1.5e-3)
        assert figures["overshoot_mm"] == 0.0
    # a step inside the +-0.5 mm settling band has no rise time either
    small = control_metrics(_position_run(t, x * 3e-3, sp_step * 3e-3))
    assert small["rise_s"] is None and small["overshoot_mm"] is None


def test_closed_loop_summaries_leave_out_the_stroke_figures(
        capsys: pytest.CaptureFixture[str]) -> None:
    import pandas as pd

    from pneumo.cli import summary
    from pneumo.sizing.notes import run_notes
    from pneumo.studies.plotting import stroke_notes

    sim = load(ROOT / "examples" / "control" / "position_pid.toml")
    from pneumo.results.metrics import METRIC_KEYS

    m = {**dict.fromkeys(METRIC_KEYS), "t_move": 0.005, "x_final": 0.3, "v_max": 0.9,
         "valve_switches": 128.0, "sse_mm": 0.06}
    text = summary(sim.name, "", m, {"solver": "fast"})
    assert "reaches an end stop" not in text and "steady-state error" in text
    assert not [n for n in run_notes(sim.scenario, m) if "no stroke" in n]
    open_loop = load(CUSHIONED)
    assert [n for n in run_notes(open_loop.scenario, {"t_move": 0.01, "x_final": 0.1})
            if "no stroke reached" in n]
    designs = pd.DataFrame({"error": [""] * 200, "t_extend": [None] * 200,
                            "t_retract": [None] * 200, "valve_switches": [40.0] * 200})
    assert stroke_notes(designs) == []
    strokes = stroke_notes(designs.assign(valve_switches=None))
    assert strokes[0] == "200 of 200 designs never extend to the end stop"


def _python_block(doc: Path, containing: str) -> str:
    blocks = re.findall(r"```python\n(.*?)```", doc.read_text(), re.S)
    return next(b for b in blocks if containing in b)


def test_the_linearize_snippet_runs_as_written(monkeypatch: pytest.MonkeyPatch) -> None:
    """On main it used pneumo without importing it: NameError."""
    pytest.importorskip("control")
    code = _python_block(ROOT / "docs" / "virtual-commissioning.md", "linearize(plant)")
    monkeypatch.chdir(ROOT)
    namespace: dict[str, object] = {}
    exec(compile(code, "virtual-commissioning.md", "exec"), namespace)
    assert len(namespace["model"].natural_frequencies()) > 0  # type: ignore[attr-defined]


def test_the_modbus_client_example_scales_as_the_map_says(
        capsys: pytest.CaptureFixture[str]) -> None:
    code = _python_block(ROOT / "docs" / "virtual-commissioning.md", "ModbusTcpClient")
    compile(code, "virtual-commissioning.md", "exec")
    assert cli.main(["serve-plant", str(ROOT / "examples" / "control" /
                                         "position_bang_bang.toml"), "--map"]) == 0
    table = capsys.readouterr().out
    for name in ("cylinder.x", "cylinder.A.p"):
        scale = re.search(rf"\b{re.escape(name)}\s+\w+\s+\S+\s+(\S+)", table).group(1)
        assert f"{scale} * raw[" in code, (name, scale)
    assert "read_input_registers(0, count=8)" in code and "write_coil(0, True)" in code


def test_the_docs_say_a_pipe_s_diameter_is_the_inner_one() -> None:
    text = (ROOT / "docs" / "scenario-format.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| `diameter` | length")
               and "required" in line and "inner" in line)
    assert "6x4" in row and 'diameter = "4 mm"' in row


def test_a_sweep_table_carries_its_units(tmp_path: Path) -> None:
    """CSV headers say their unit as a run's CSV does (``t_extend [s]``); reading the table
    back gives the names, the units in ``attrs``; Parquet keeps them in its metadata."""
    from pneumo.studies import store

    vary = ["--vary", "cylinder.bore=50,63 mm", "--vary", "supply.p=5,6 bar gauge"]
    csv, pq = tmp_path / "s.csv", tmp_path / "s.parquet"
    for out in (csv, pq):
        assert cli.main(["sweep", "S1", *vary, "--workers", "1", "-o", str(out), "-q"]) == 0
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:3] == ["design", "components.cylinder.bore [m]", "components.supply.p [Pa abs]"]
    for column in ("t_extend [s]", "x_final [m]", "pA_final [Pa abs]", "TA_min [K]",
                   "air_nl [l]", "strokes [-]", "error"):
        assert column in header, column
    back, parquet = store.read_table(csv), store.read_table(pq)
    assert back.columns.tolist() == parquet.columns.tolist()
    assert back.columns[1] == "components.cylinder.bore" and "t_extend" in back.columns
    for table in (back, parquet):
        assert table.attrs["units"]["t_extend"] == "s"
        assert table.attrs["units"]["components.supply.p"] == "Pa abs"
    # S1's ambient is 1 bar abs: 5 and 6 bar gauge are 6 and 7 bar abs
    assert back["components.supply.p"].tolist() == pytest.approx([6e5, 7e5, 6e5, 7e5])
