"""The discrete-time control layer: sampling, zero-order hold, sensors, actuators, errors.

The controllers' performance against the issue's targets is measured by
``benchmarks/bench_control.py`` (docs/control.md); here each example closes its
loop within a stated bound, and the layer does what a PLC does.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo import cli
from pneumo.control.controllers import CONTROLLERS
from pneumo.control.interface import N_INPUTS, N_OUTPUTS
from pneumo.results.control_metrics import CONTROL_KEYS

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "control"
SCAN = 1e-3


def _run(name: str, *overrides: str) -> pneumo.Result:
    return pneumo.load(EXAMPLES / f"{name}.toml", list(overrides)).run()


@pytest.fixture(scope="module")
def bang_bang() -> pneumo.Result:
    return _run("position_bang_bang", "simulation.t_end=0.6")


def test_every_controller_has_an_example() -> None:
    names = {p.stem for p in EXAMPLES.glob("*.toml")}
    assert set(CONTROLLERS) <= names


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_step_functions_use_fixed_size_arrays(name: str) -> None:
    """A step reads and writes its arrays in place and returns nothing (exportable)."""
    spec = CONTROLLERS[name]
    p = np.array([1.0 if spec.defaults[k] is None else float(spec.defaults[k] or 0.0)
                  for k in spec.params])
    s = np.zeros(len(spec.states))
    i = np.zeros(N_INPUTS)
    i[1] = SCAN
    o = np.zeros(N_OUTPUTS)
    assert spec.step(p, s, i, o) is None
    assert s.shape == (len(spec.states),) and o.shape == (N_OUTPUTS,)
    assert np.all(np.isfinite(o))


def test_runs_are_deterministic_for_a_seed() -> None:
    a = _run("position_bang_bang", "simulation.t_end=0.3")
    b = _run("position_bang_bang", "simulation.t_end=0.3")
    c = _run("position_bang_bang", "simulation.t_end=0.3", "control.seed=7")
    np.testing.assert_array_equal(a["cylinder.x"], b["cylinder.x"])
    np.testing.assert_array_equal(a["control.x_measured"], b["control.x_measured"])
    assert not np.array_equal(a["control.x_measured"], c["control.x_measured"])


def test_commands_change_only_at_sample_instants(bang_bang: pneumo.Result) -> None:
    r = bang_bang
    for name in ("control.command_A", "control.duty", "control.setpoint"):
        values = r[name]
        changed = np.nonzero(np.diff(values) != 0.0)[0] + 1
        for k in changed:
            t = r.t[k]
            assert abs(t / SCAN - round(t / SCAN)) < 1e-9, (name, t)
    valve = [c for c in r.commands if c.valve == "valve" and c.t > 0.0]
    assert valve, "the controller never switched the valve"
    for cmd in valve:
        assert abs(cmd.t / SCAN - round(cmd.t / SCAN)) < 1e-9


def test_the_spool_moves_after_the_solenoid_delay(bang_bang: pneumo.Result) -> None:
    """The first command (extend at t = 0) opens P->A from 1 ms (delay) over 5 ms."""
    r = bang_bang
    opening = r["valve.P_A.opening"]
    assert np.all(opening[r.t <= 1e-3] == 0.0)
    inside = (r.t > 1e-3) & (r.t < 6e-3)
    np.testing.assert_allclose(opening[inside], (r.t[inside] - 1e-3) / 5e-3, rtol=1e-9)


def test_position_sensor_resolution_noise_and_delay(tmp_path: Path) -> None:
    r = _run("position_bang_bang", "simulation.t_end=0.2",
             "control.sensors.position.resolution=1e-4",
             "control.sensors.position.noise=0", "control.sensors.position.delay=0.003")
    samples = np.arange(0.0, 0.2 - 1e-12, SCAN)
    x_meas = np.array([r["control.x_measured"][np.searchsorted(r.t, t, side="right") - 1]
                       for t in samples])
    # a multiple of the resolution
    np.testing.assert_allclose(x_meas / 1e-4, np.round(x_meas / 1e-4), atol=1e-9)
    # the true position three scans earlier, rounded to the resolution
    first = np.searchsorted(r.t, samples, side="left")
    x_true = r["cylinder.x"][first]
    delayed = np.concatenate((np.full(3, x_true[0]), x_true[:-3]))
    assert np.max(np.abs(x_meas - delayed)) <= 0.5e-4 + 1e-12


def test_pressure_sensor_is_an_adc() -> None:
    r = _run("force", "simulation.t_end=0.1", "control.sensors.pressure.noise=0",
             "control.sensors.pressure.bits=8")
    step = 10e5 / 255
    gauge = r["control.pA_measured"] - 1e5
    np.testing.assert_allclose(gauge / step, np.round(gauge / step), atol=1e-6)
    # at each sample instant: the true pressure rounded to the ADC's step
    samples = np.arange(0.0, 0.1 - 1e-12, SCAN)
    first = np.searchsorted(r.t, samples, side="left")
    measured = r["control.pA_measured"][first]
    true = r["cylinder.A.p"][first]
    assert np.max(np.abs(measured - true)) <= 0.5 * step * (1 + 1e-9)


def test_metrics_json_has_the_control_figures(capsys: pytest.CaptureFixture[str]) -> None:
    path = str(EXAMPLES / "force.toml")
    assert cli.main(["run", path, "--set", "simulation.t_end=0.4", "--metrics-json", "-"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    for key in (*CONTROL_KEYS, "air_nl"):
        assert key in metrics
    assert metrics["valve_switches"] > 0 and metrics["force_error_pct"] is not None
    assert metrics["sse_mm"] is None and metrics["speed_error_pct"] is None


def test_sequencer_runs_its_cycles_on_the_limit_switches() -> None:
    r = _run("sequencer", 'components.valve.flow.C="8 dm^3/(s bar)"')
    m = r.metrics()
    assert m["cycles"] == 3 and m["strokes"] == 6
    assert m["x_final"] == 0.0
    # it dwells 0.2 s at each end, timed from the reed switch closing, before it reverses
    closed = np.maximum(r["control.limit_extended_measured"],
                        r["control.limit_retracted_measured"])
    rising = r.t[1:][np.diff(closed) > 0.5]
    reversals = [c.t for c in r.commands if c.valve == "valve" and c.t > 0.0]
    assert len(reversals) == 5  # the first extension is commanded at t = 0
    for t_switch, t_reverse in zip(rising, reversals, strict=False):
        assert t_reverse == pytest.approx(t_switch + 0.2, abs=SCAN + 1e-9)


def test_force_control_holds_its_set_point() -> None:
    m = _run("force").metrics()
    # measures 1.69 %: bounded with the margin of BOUNDS below
    assert m["force_error_pct"] is not None and m["force_error_pct"] <= 1.69 * 1.25


#: each example closes its loop within these bounds: what it measures (deterministic: the
#: sensor noise is seeded) plus a 25 % margin, so a regression of more than a quarter fails
#: (docs/control.md has the issue's targets over whole grids of steps, loads and supplies)
MARGIN = 1.25
MEASURED = [
    # issue 17: the integral also runs while stuck short of e_int (i_rest), 0.0341/0.0341
    # before
    ("position_bang_bang", "sse_mm", 0.0255),
    ("position_bang_bang", "overshoot_mm", 0.0523),
    ("position_pid", "sse_mm", 0.0562),
    ("dual_pressure", "sse_mm", 0.0226),
    ("dual_pressure", "overshoot_mm", 0.182),
    ("speed_pwm", "speed_error_pct", 6.61),
]
BOUNDS = [(name, key, round(value * MARGIN, 4)) for name, key, value in MEASURED]


@pytest.mark.parametrize(("name", "key", "bound"), BOUNDS, ids=[f"{b[0]}-{b[1]}" for b in BOUNDS])
def test_each_example_closes_its_loop(name: str, key: str, bound: float) -> None:
    value = _run(name).metrics()[key]
    assert value is not None and value <= bound, (name, key, value)


BAD = [
    (["control.scan=0.0001"], "control.scan", "0.5 to 20 ms"),
    (["control.scan=0.05"], "control.scan", "0.5 to 20 ms"),
    (["control.controller=pid9"], "control.controller", "position_pid"),
    (["control.setpoint=[{t=0, value='500 mm'}]"], "control.setpoint[0].value",
     "within the stroke"),
    (["control.setpoint=[{t=0, value='0.3 m/s'}]"], "control.setpoint[0].value", "length"),
    (["control.gains.tol=-1e-4"], "control.gains.tol", ">= 0"),
    (["control.gains.a_brake=0"], "control.gains.a_brake", "> 0"),
    (["control.gains.kq=1"], "control.gains.kq", "a parameter of position_bang_bang"),
    (["control.cylinder=valve"], "control.cylinder", "the name of a cylinder"),
    (["control.valve=supply"], "control.valve", "the name of a valve"),
    (["schedule.valve.switch=[{t=0.1, position='extend'}]"], "schedule.valve.switch",
     "only an initial position"),
]


@pytest.mark.parametrize(("overrides", "key", "text"), BAD, ids=[b[1] for b in BAD])
def test_configurations_that_cannot_work_are_refused(
        overrides: list[str], key: str, text: str, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["run", str(EXAMPLES / "position_bang_bang.toml")]
    for item in overrides:
        args += ["--set", item]
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert key in err and text in err, err


def test_pwm_period_must_let_the_valve_open(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["run", str(EXAMPLES / "position_pid.toml"), "--set",
            "control.actuation.pwm_period=0.005"]
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert "control.actuation.pwm_period" in err and "twice" in err


def test_pair_controllers_need_a_valve_per_chamber(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    doc = (EXAMPLES / "force.toml").read_text().replace(
        'valves = { A = "valve_A", B = "valve_B" }', 'valve = "valve_A"')
    path = tmp_path / "force_one_valve.toml"
    path.write_text(doc)
    assert cli.main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert "control.valves" in err and "one valve per chamber" in err


def test_disturbance_steps_the_load_force() -> None:
    r = _run("dual_pressure", "simulation.t_end=1.2")
    f = r["cylinder.F_load"]
    assert np.all(f[r.t < 1.0 - 1e-9] == 0.0)
    assert np.all(f[r.t > 1.0 + SCAN] == 200.0)
    assert math.isfinite(r.metrics()["sse_mm"] or math.nan)
