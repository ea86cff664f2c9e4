"""The ``[control]`` table read once, at load, with its units (issue 11, item 4).

Gains, set-points, disturbances and times are read into SI by the io layer with
the rest of the scenario, each gain by the dimension its controller declares; a
unit of another dimension is refused in one line with exit code 2; the control
loop gets floats.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo import cli
from pneumo.control.controllers import CONTROLLERS
from pneumo.errors import InputError
from pneumo.io.scenario import load_scenario
from pneumo.studies.sweep import load_study
from pneumo.units import DIMENSIONS, parse_quantity

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "control"
PID = EXAMPLES / "position_pid.toml"


def _gain(sim: pneumo.Simulation, name: str) -> float:
    control = sim.control
    assert control is not None
    return float(control.params[control.spec.params.index(name)])


def test_a_gain_with_a_unit_is_read_into_si() -> None:
    """``t_lag = "3 ms"`` is 0.003 s (it used to be 3 s: the unit was dropped)."""
    with_unit = pneumo.load(PID, ["control.gains.t_lag=3 ms"])
    assert _gain(with_unit, "t_lag") == pytest.approx(0.003, rel=1e-15)
    assert with_unit.scenario.control is not None
    assert with_unit.scenario.control.gains["t_lag"] == pytest.approx(0.003, rel=1e-15)
    bare = pneumo.load(PID, ["control.gains.t_lag=0.003"])
    assert _gain(bare, "t_lag") == pytest.approx(0.003, rel=1e-15)
    assert _gain(pneumo.load(PID, ["control.gains.kp=30 N/mm"]), "kp") == pytest.approx(3e4)
    assert _gain(pneumo.load(PID, ["control.gains.ki=500 N/(mm s)"]), "ki") == pytest.approx(5e5)


def test_a_gain_in_ms_runs_as_the_same_gain_in_s() -> None:
    a = pneumo.load(PID, ["control.gains.t_lag=3 ms", "simulation.t_end=0.2"]).run()
    b = pneumo.load(PID, ["control.gains.t_lag=0.003", "simulation.t_end=0.2"]).run()
    c = pneumo.load(PID, ["simulation.t_end=0.2"]).run()  # t_lag 7 ms
    np.testing.assert_array_equal(a["cylinder.x"], b["cylinder.x"])
    assert not np.array_equal(a["control.command_A"], c["control.command_A"])


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_every_parameter_has_a_dimension_and_reads_its_si_unit(name: str) -> None:
    """Each default written with the SI unit of its declared dimension gives the defaults."""
    spec = CONTROLLERS[name]
    assert set(spec.dimensions) == set(spec.params)
    assert set(spec.dimensions.values()) <= set(DIMENSIONS)
    overrides = []
    for param in spec.params:
        default = spec.defaults[param]
        if default is None:
            continue  # from the plant
        units = list(DIMENSIONS[spec.dimensions[param]])
        text = f"{default!r} {units[0]}" if units and units[0] != "%" else repr(default)
        overrides.append(f"control.gains.{param}={text}")
    plain = pneumo.load(EXAMPLES / f"{name}.toml")
    written = pneumo.load(EXAMPLES / f"{name}.toml", overrides)
    assert plain.control is not None and written.control is not None
    given = [k for k, p in enumerate(spec.params) if spec.defaults[p] is not None]
    np.testing.assert_array_equal(written.control.params[given],
                                  np.array([spec.defaults[spec.params[k]] for k in given]))
    if name != "sequencer":  # its example sets its gains, the same as the defaults
        np.testing.assert_array_equal(written.control.params, plain.control.params)


def test_a_spec_without_a_dimension_is_a_programming_error() -> None:
    spec = CONTROLLERS["force"]
    dims = {k: v for k, v in spec.dimensions.items() if k != "t_lag"}
    with pytest.raises(ValueError, match="dimension"):
        dataclasses.replace(spec, dimensions=dims)
    with pytest.raises(ValueError, match="unknown dimension 'speed'"):
        dataclasses.replace(spec, dimensions={**spec.dimensions, "t_lag": "speed"})


def test_set_points_and_disturbances_take_their_units() -> None:
    sim = pneumo.load(PID, ["control.setpoint=[{t='0 s', value='0.1 m'}, "
                            "{t='1000 ms', value='30 cm'}]"])
    assert sim.control is not None
    assert sim.control.setpoints == [(0.0, pytest.approx(0.1)), (1.0, pytest.approx(0.3))]
    dual = pneumo.load(EXAMPLES / "dual_pressure.toml",
                       ["control.disturbance=[{t='1 s', value='0.2 kN'}]"])
    assert dual.control is not None
    assert dual.control.disturbance == [(1.0, pytest.approx(200.0))]


WRONG = [
    ("control.gains.t_lag=3 N", "control.gains.t_lag", "is for a force, not a time"),
    ("control.gains.kp=3 ms", "control.gains.kp", "is for a time, not a stiffness"),
    ("control.gains.band=3 bar", "control.gains.band", "is for a pressure, not a length"),
    ("control.gains.d_min=3 mm", "control.gains.d_min", "is for a length, not a ratio"),
    ("control.gains.kp=true", "control.gains.kp", "expected a number"),
    ("control.gains.t_lag=-3 ms", "control.gains.t_lag", ">= 0"),
    ("control.gains.tau=0 ms", "control.gains.tau", "> 0"),
    ("control.gains.p0=1e5", "control.gains.p0", "absolute or gauge"),
    ("control.setpoint=[{t=0, value='100 N'}]", "control.setpoint[0].value",
     "is for a force, not a length"),
    ("control.setpoint=[{t='1 mm', value='100 mm'}]", "control.setpoint[0].t",
     "is for a length, not a time"),
    ("control.setpoint=[{t=0, value=true}]", "control.setpoint[0].value", "expected a number"),
    ("control.disturbance=[{t=0, value='3 mm'}]", "control.disturbance[0].value",
     "is for a length, not a force"),
    ("control.scan=1 mm", "control.scan", "is for a length, not a time"),
    ("control.actuation.switching_delay=1 N", "control.actuation.switching_delay",
     "is for a force, not a time"),
    ("control.seed=-1", "control.seed", "greater than or equal to 0"),
]


@pytest.mark.parametrize(("override", "key", "text"), WRONG, ids=[w[0] for w in WRONG])
def test_a_unit_of_the_wrong_dimension_is_refused_in_one_line(
        override: str, key: str, text: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["run", str(PID), "--set", override]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith("pneumo: error: --set: ") and key in err and text in err, err


def test_the_user_sees_one_line_and_exit_2(tmp_path: Path, pneumo_env: dict[str, str]) -> None:
    """From a shell: no traceback, the key, the value and the units allowed."""
    for override in ("control.gains.t_lag=3 N", "control.seed=-1"):
        proc = subprocess.run([sys.executable, "-m", "pneumo", "run", str(PID), "--set",
                               override], cwd=tmp_path, env=pneumo_env, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
        assert proc.stdout == ""
    assert "control.seed = -1" in proc.stderr


REFUSED_AT_LOAD = [
    ("control.controller=pid9", "control.controller", "one of sequencer"),
    ("control.controller=sequencer", "control.setpoint", "takes no set-point"),
    ("control.controller=force", "control.setpoint[0].value", "is for a length"),
    ("control.valve=supply", "control.valve", "the name of a valve"),
    ("control.valve=nothing", "control.valve", "the name of a valve"),
    ("control.cylinder=load", "control.cylinder", "the name of a cylinder"),
    ("control.setpoint=[]", "control.setpoint", "needs set-points"),
    ("control.setpoint=[{t=0, value='500 mm'}]", "control.setpoint[0].value",
     "within the stroke"),
    ("control.gains.kq=1", "control.gains.kq", "a parameter of position_pid"),
    ("schedule.valve.switch=[{t=0.1, position='extend'}]", "schedule.valve.switch",
     "only an initial position"),
    ("control.actuation.pwm_period=0.005", "control.actuation.pwm_period",
     "at least twice the valve's switching delay and time (12 ms)"),
]


@pytest.mark.parametrize(("override", "key", "text"), REFUSED_AT_LOAD,
                         ids=[r[0] for r in REFUSED_AT_LOAD])
def test_control_overrides_are_refused_when_the_scenario_is_validated(
        override: str, key: str, text: str) -> None:
    """Refused by the io layer (so by a sweep's check too), before any network exists."""
    with pytest.raises(InputError) as info:
        load_scenario(PID, [override])
    assert info.value.key == key and text in info.value.allowed, info.value
    # the value at fault came from --set, or from the file (a set-point the override
    # of the controller no longer fits)
    assert info.value.source in ("--set", str(PID)), info.value
    with pytest.raises(InputError) as again:
        load_study(PID, [override])
    assert again.value.key == key


def test_a_pair_controller_on_one_valve_is_refused_at_load(tmp_path: Path) -> None:
    doc = (EXAMPLES / "force.toml").read_text().replace(
        'valves = { A = "valve_A", B = "valve_B" }', 'valve = "valve_A"')
    path = tmp_path / "force_one_valve.toml"
    path.write_text(doc)
    with pytest.raises(InputError) as info:
        load_scenario(path)
    assert info.value.key == "control.valves" and "one valve per chamber" in info.value.allowed
    assert info.value.source == str(path)


def test_a_pwm_controller_needs_a_closed_centre_at_load() -> None:
    with pytest.raises(InputError) as info:
        load_scenario(PID, ["components.valve.type=valve_5_2", "schedule.valve.initial=retract"])
    assert info.value.key == "control.valve" and "closed centre" in info.value.allowed


def test_the_loop_gets_floats() -> None:
    """What reaches the control layer is validated SI: no strings left to parse."""
    sim = pneumo.load(EXAMPLES / "dual_pressure.toml")
    settings = sim.scenario.control
    assert settings is not None and sim.control is not None
    assert sim.control.settings is settings
    assert all(isinstance(sp.value, float) for sp in settings.setpoint)
    assert all(isinstance(d.value, float) for d in settings.disturbance)
    assert all(isinstance(v, float) for v in settings.gains.values())
    assert sim.control.params.dtype == np.float64
    assert pneumo.load("S1").scenario.control is None


def test_the_documented_defaults_read_as_the_declared_dimensions() -> None:
    """docs/control.md's parameter table gives each default with a unit of its dimension."""
    text = (Path(__file__).resolve().parents[1] / "docs" / "control.md").read_text()
    section = text.split("### `position_bang_bang`", 1)[1].split("\n### ", 1)[0]
    spec = CONTROLLERS["position_bang_bang"]
    checked = []
    for row in section.splitlines():
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        if len(cells) < 3 or not cells[0].startswith("`"):
            continue
        names = [n.strip(" `") for n in cells[0].split(",")]
        values = [v.strip() for v in cells[1].split(",")]
        if len(names) != len(values) or not all(n in spec.dimensions for n in names):
            continue
        for name, value in zip(names, values, strict=True):
            if spec.defaults[name] is None:
                continue
            si = parse_quantity(value, spec.dimensions[name])
            assert si == pytest.approx(spec.defaults[name], rel=1e-12), (name, value)
            checked.append(name)
    assert len(checked) == 16, checked  # every parameter but the plant's
