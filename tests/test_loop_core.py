"""The sampled loop's core, once for every loop: sensing and actuation over tables sized
by the scenario, commands back as data, and no driver read by its type."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from pneumo.circuit.layout import PlantArrays
from pneumo.control import loop_core as lc
from pneumo.control.actuation import switch_count, valve_commands
from pneumo.control.noise import new_state
from pneumo.control.sensing import measured_position
from pneumo.simulation import load

SRC = Path(__file__).resolve().parents[1] / "src" / "pneumo"
EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "control"


def _plant_without_nodes() -> PlantArrays:
    """Plant tables with no gas node: the sensors here read positions only."""
    empty_i, empty_f = np.zeros((0, 1), dtype=np.int64), np.zeros((0, 1))
    return PlantArrays(np.zeros(4), empty_i, empty_f, empty_i, empty_f, empty_f, empty_f,
                       empty_f, empty_i, empty_f, empty_i, empty_f, empty_i, empty_f, empty_i,
                       empty_f)


def test_sensing_delays_by_scans_and_reads_the_switches_now() -> None:
    """A position read 2 scans late (the first scan's value before that), a second one on
    another state undelayed with noise, and a limit switch on the first, undelayed."""
    sensor_i = np.array([[lc.POSITION, 0, 2, 0], [lc.POSITION, 1, 0, 0],
                         [lc.AT_OR_ABOVE, 0, 0, 0]], dtype=np.int64)
    sensor_f = np.array([[0.0, 0.0, 0.0, 1e5, 0.0], [1e-6, 1e-4, 0.0, 1e5, 0.0],
                         [0.0, 0.0, 0.0, 1e5, 0.25]])
    history = np.zeros((3, 3))  # the longest delay plus one
    noise, twin = new_state(7), new_state(7)
    readings = np.zeros(3)
    P = _plant_without_nodes()
    seen = []
    for k in range(6):
        y = np.array([0.1 * k, 2.0 + k])
        lc.sense(k, y, P, sensor_i, sensor_f, history, noise, readings)
        seen.append(readings.copy())
        # the second sensor: its noise, then its resolution, as measured_position has it
        assert readings[1] == measured_position(2.0 + k, 1e-6, 1e-4, twin)
    assert [r[0] for r in seen] == [0.0, 0.0, 0.0, 0.1, 0.2, pytest.approx(0.3)]
    # the switch closes at 0.3 m true position (k = 3), not 2 scans later
    assert [r[2] for r in seen] == [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]


def _one_valve() -> lc.Drivers:
    """A 5/3 valve with two paths: centre closed, +1 opens path 0, -1 opens path 1."""
    return lc.Drivers(np.array([[0, 1]]), np.array([2]),
                      np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]]),
                      np.array([[2e-3, 2e-3, 2e-3]]), np.array([[2, 0, 1]]), np.array([0]),
                      np.array([lc.SWITCHING]), np.array([0]))


def test_pwm_holds_the_command_for_the_quantised_duty() -> None:
    """Duty 0.42 of a 10 ms period at 1 ms resolution: on for 4 ms, then the centre; the
    spool starts after the 5 ms solenoid delay and travels for the position's 2 ms; every
    switch is a row of the command log."""
    D = _one_valve()
    st = lc.new_driver_state(D, lc.log_rows(20, 1))
    A = lc.Actuation(5e-3, 0.0, 1, 10e-3, 1e-3, 2)
    bp_t, bp_v = np.zeros((2, 16)), np.zeros((2, 16))
    bp_n = np.array([1, 1])
    outputs = np.array([1.0, 0.0, 0.42])
    assert lc.actuate(0.0, 1e-3, outputs, D, st, A, bp_t, bp_v, bp_n)
    assert lc.actuate(1e-3, 1e-3, outputs, D, st, A, bp_t, bp_v, bp_n)  # not a period start
    log = st.log[:st.n_log[0]]
    assert log[:, lc.LOG_T].tolist() == [0.0, 4e-3]
    assert log[:, lc.LOG_POSITION].tolist() == [1, 0]
    # path 0 opens from 5 ms to 7 ms, closes from 9 ms to 11 ms
    assert bp_t[0, :bp_n[0]].tolist() == pytest.approx([0.0, 5e-3, 7e-3, 9e-3, 11e-3])
    assert bp_v[0, :bp_n[0]].tolist() == [0.0, 0.0, 1.0, 1.0, 0.0]
    assert switch_count(log) == 2
    # a duty below the resolution centres the valve and gives no pulse
    outputs[2] = 0.04
    assert lc.actuate(10e-3, 1e-3, outputs, D, st, A, bp_t, bp_v, bp_n)
    assert st.n_log[0] == 2


def test_an_analogue_command_is_logged_once_per_change() -> None:
    """A proportional valve's -1..1 steps its command channel to (u + 1)/2 after the
    delay; the same command again changes nothing."""
    D = lc.Drivers(np.array([[0]]), np.array([1]), np.zeros((1, 1, 1)), np.zeros((1, 1)),
                   np.full((1, 3), -1), np.array([0]), np.array([lc.SPOOL]), np.array([0]))
    st = lc.new_driver_state(D, 8)
    A = lc.Actuation(2e-3, 0.0, 0, 10e-3, 1e-3, 2)
    bp_t, bp_v, bp_n = np.zeros((1, 8)), np.full((1, 8), 0.5), np.array([1])
    for t in (0.0, 1e-3):
        assert lc.actuate(t, 1e-3, np.array([-0.5, 0.0, 1.0]), D, st, A, bp_t, bp_v, bp_n)
    assert st.n_log[0] == 1 and st.log[0].tolist() == [0.0, 0.0, -1.0, 0.25]
    assert bp_v[0, bp_n[0] - 1] == 0.25 and bp_t[0, bp_n[0] - 1] == 2e-3


def test_the_tables_are_sized_by_the_scenario() -> None:
    """The sensor table holds the cylinder's sensors by name; each controller input has
    its source; a valve per chamber gives two drivers, commanded by output 0 and 1."""
    sim = load(EXAMPLES / "dual_pressure.toml")
    run = sim.control
    assert run is not None
    assert run.sensors.names == ("x", "pA", "pB", "p_supply", "limit_retracted",
                                 "limit_extended")
    assert run.sources.tolist() == [lc.FROM_TIME, lc.FROM_SCAN, 0, 1, 2, 3,
                                    lc.FROM_SETPOINT, 4, 5]
    assert [d.kind for d in run.drivers] == ["switching", "switching"]
    assert run.table.slot.tolist() == [0, 1]
    assert run.sensors.depth == 1 + max(run.sensors.i[:, lc.SENSOR_I.delay])


def test_commands_come_back_as_data() -> None:
    """The loop's commands are rows of its log, turned into named commands: the result's
    commands of the controlled valve are exactly those."""
    sim = load(EXAMPLES / "position_bang_bang.toml", ["simulation.t_end=0.3"])
    result = sim.run(loop="python")
    run = sim.control
    assert run is not None
    controlled = {d.name for d in run.drivers}
    mine = [(c.t, c.valve, c.position) for c in result.commands if c.valve in controlled]
    assert len(mine) > 3 and mine[0][0] == 0.0
    assert result.info["valve_switches"] == len(mine) - len(controlled)
    # the log alone gives them again
    log = np.array([[t, 0.0, run.drivers[0].positions.index(p), 0.0] for t, _, p in mine[1:]])
    assert valve_commands(run.drivers, log) == mine


def test_no_driver_is_read_by_its_type_outside_control() -> None:
    """Commands are data and drivers share one protocol (kind, channels, table row):
    nothing outside control/ asks a driver's class."""
    offenders = []
    for path in SRC.rglob("*.py"):
        if path.parent.name == "control":
            continue
        text = path.read_text()
        if re.search(r"isinstance\([^)]*Driver", text) or re.search(
                r"\b(ValveDriver|SpoolDriver)\b", text):
            offenders.append(str(path.relative_to(SRC)))
    assert offenders == []


def test_the_compiled_loop_takes_its_arguments_by_name() -> None:
    """One declaration of the compiled entry's arguments: its parameters, its signature
    and the Python side's packing (by name, none missing) follow it."""
    import inspect

    from pneumo.control import scan
    from pneumo.control.compiled import LoopSettings

    names = [name for name, _ in scan.ARGUMENTS]
    assert list(inspect.signature(scan.closed_loop_flat).parameters)[1:] == names
    assert scan.SIGNATURE.count("[") >= len(names)
    assert [f for f in LoopSettings.__dataclass_fields__] == [*scan.LoopF._fields,
                                                             *scan.LoopI._fields]
    with pytest.raises(TypeError, match="missing"):
        scan.flat_arguments({"y0": np.zeros(1)})
    settings = LoopSettings(1.0, 1e-3, 1e-6, 1e-3, 5e-3, 0.0, 10e-3, 1e-4, 0.0, 0.0, 1000,
                            99, 4, 1, 2, 3, 0, 0, 99)
    cf, ci = settings.packed()
    assert cf[scan.LF.delay] == 5e-3 and ci[scan.LI.duty_slot] == 2 and ci.dtype == np.int64
