"""Generated code a PLC programmer can drop into a project: tunable gains (not constants),
BOOL switches and solenoids, units in comments, PWM done in the block exactly as the
simulated actuation does it, and an Arduino set-point that comes from the serial port."""

from __future__ import annotations

import dataclasses
import inspect
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pneumo.control.actuation import Driver
from pneumo.control.interface import I, O
from pneumo.export.arduino import sketch
from pneumo.export.codegen import c_files, structured_text
from pneumo.export.commands import controller_of
from pneumo.export.sil import c_solenoids, c_step
from pneumo.export.solenoids import STAGE_I, STAGE_O, STAGE_S, solenoid_step
from pneumo.results.result import Command
from pneumo.simulation import load

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "control"
SCENARIOS = sorted(EXAMPLES.rglob("*.toml"))
IDS = [p.stem for p in SCENARIOS]


def _need(tool: str, package: str) -> None:
    if shutil.which(tool) is None:
        pytest.skip(f"{tool} not found: install the Debian package '{package}'")


def _declarations(st: str, section: str) -> list[str]:
    """The declaration lines of every ``section`` block (VAR_INPUT, VAR_OUTPUT)."""
    blocks = re.findall(rf"^{section}\b.*?\n(.*?)^END_VAR", st, re.S | re.M)
    return [line.strip() for block in blocks for line in block.splitlines() if line.strip()]


@pytest.mark.parametrize("path", SCENARIOS, ids=IDS)
def test_structured_text_is_ready_for_a_plc_project(path: Path) -> None:
    sim = load(path)
    ctl = controller_of(sim)
    st = structured_text(ctl)
    assert "VAR CONSTANT" not in st
    inputs, outputs = _declarations(st, "VAR_INPUT"), _declarations(st, "VAR_OUTPUT")
    # every input and output says what it is; every number says its unit
    for line in inputs + outputs:
        assert re.search(r"\(\* .+ \*\)$", line), line
        if ": LREAL" in line and "command" not in line:
            assert re.search(r"\[[^\]]+\]", line), line
    assert "in_limit_retracted : BOOL;" in st and "in_limit_extended : BOOL;" in st
    coils = [line for line in outputs if ": BOOL;" in line]
    # two per switching valve; a proportional valve has none (its command is an output)
    switching = [d for d in sim.control.drivers if not d.analogue]
    assert len(coils) == len(ctl.stage.coils) == 2 * len(switching)
    # the gains are inputs with the scenario's values, read by the step by their names
    for name, value in zip(ctl.params, ctl.values, strict=True):
        assert any(line.startswith(f"par_{name} : LREAL := ") for line in inputs), name
        assert float(re.search(rf"par_{name} : LREAL := ([^;]+);", st).group(1)) == value
    assert not re.findall(r"\b(?:stage_)?[psio]\[", st)  # slots by name, no arrays
    assert re.search(r"in_setpoint : LREAL; \(\* set-point \[", st)


def test_the_pwm_is_in_the_block() -> None:
    """The PWM's settings are tunables of the block and its on-time is quantised there
    (the whole text is parsed by test_export's ST test)."""
    st = structured_text(controller_of(load(EXAMPLES / "position_pid.toml")))
    assert "pwm_period : LREAL := 0.012; (* [s] *)" in st
    assert "pwm_resolution : LREAL := 0.0001; (* [s] *)" in st
    assert "DINT_TO_LREAL(TRUNC(" in st and "out_on_time : LREAL;" in st
    assert re.search(r"^    stage_short : BOOL;$", st, re.M)  # a truth value is a BOOL


def test_tunables_change_at_run_time_in_the_c_api() -> None:
    """The C computes with the parameters in its state, changed between two scans."""
    _need("gcc", "gcc")
    ctl = controller_of(load(EXAMPLES / "position_pid.toml"))
    step, scratch = c_step(ctl)
    kp = ctl.params.index("kp")
    try:
        i = np.array([0.0, 1e-3, 0.10, 4e5, 4.76e5, 7e5, 0.1002, 0.0, 0.0])
        duties = []
        for gain in (1.0, 3.0):
            p = ctl.values.copy()
            p[kp] *= gain
            s_c, s_py = np.zeros(len(ctl.states)), np.zeros(len(ctl.states))
            for k in range(3):
                i[0] = k * 1e-3
                o_c, o_py = np.zeros(3), np.zeros(3)
                step(p, s_c, i, o_c)
                ctl.step(p, s_py, i, o_py)
                assert np.array_equal(o_c, o_py) and np.array_equal(s_c, s_py)
            duties.append(o_c[O.duty])
        assert duties[1] > duties[0]  # a stiffer gain asks for a longer pulse
    finally:
        scratch.cleanup()
    header = c_files(ctl)["pn_position_pid.h"]
    assert "#define PN_POSITION_PID_P_KP 0  /* [N/m] 30000.0 */" in header
    assert "static const" not in c_files(ctl)["pn_position_pid.c"]


def _coils_simulated(driver: Driver, commands: list[Command], times: np.ndarray
                     ) -> np.ndarray:
    """The valve position the simulated loop had commanded ``driver`` at each scan instant
    (a switch at that very instant counted), as (plus, minus) solenoids energised."""
    log = [(c.t, c.position) for c in commands if c.valve == driver.name]
    codes = driver.codes
    position = driver.initial
    out = np.zeros((len(times), 2), dtype=bool)
    k = 0
    for row, t in enumerate(times):
        while k < len(log) and log[k][0] <= t + 1e-9:
            position = log[k][1]
            k += 1
        out[row] = (position == codes[1], position == codes[-1])
    return out


@pytest.mark.parametrize(("name", "overrides"), [
    ("position_pid", []),  # PWM: the duty timed in the block
    ("position_pid", ["control.actuation.pwm_period=15 ms", "control.actuation.min_on_time=3 ms"]),
    ("position_bang_bang", ["control.actuation.min_on_time=4 ms"]),  # no PWM, held 4 ms
    ("dual_pressure", []),  # a valve per chamber: four solenoids
])
def test_solenoid_stage_is_the_simulated_actuation(name: str, overrides: list[str]) -> None:
    """The block's coils, scan by scan, are the positions the simulated drivers commanded;
    the compiled C stage gives the same coils and on-times as the Python stage."""
    _need("gcc", "gcc")
    sim = load(EXAMPLES / f"{name}.toml", ["simulation.t_end=0.6", *overrides])
    control = sim.control
    assert control is not None
    ins: list[np.ndarray] = []
    outs: list[np.ndarray] = []
    step = control.spec.step

    def recorded(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
        step(p, s, i, o)
        ins.append(i.copy())
        outs.append(o.copy())

    ctl = controller_of(sim)
    control.spec = dataclasses.replace(control.spec, step=recorded)
    # the reference (Python) loop's commands, as the result has them (the compiled loop's
    # tests prove its commands the same)
    reference = {"loop": "python"} if "loop" in inspect.signature(sim.run).parameters else {}
    result = sim.run(**reference)
    times = np.array([i[I.t] for i in ins])
    expected = np.hstack([_coils_simulated(d, result.commands, times)
                          for d in control.drivers])
    stage, scratch = c_solenoids(ctl)
    p, s = np.array(ctl.stage.values), np.zeros(len(STAGE_S))
    got = np.zeros_like(expected)
    pulses = 0
    try:
        for row, (i, o) in enumerate(zip(ins, outs, strict=True)):
            si = np.array([i[I.t], i[I.dt], o[O.command_A], o[O.command_B], o[O.duty]])
            so = np.zeros(len(STAGE_O))
            solenoid_step(p, s, si, so)
            got[row] = so[:expected.shape[1]] > 0.5
            coils, on_time = stage(i, o)
            assert np.array_equal(coils, got[row]) and on_time == so[STAGE_O.on_time], row
            pulses += int(ctl.stage.pwm and si[STAGE_I.t] == s[STAGE_S.t_start]
                          and so[STAGE_O.on_time] > 0.0)
    finally:
        scratch.cleanup()
    assert expected.any()  # the valves moved
    mismatch = np.flatnonzero(np.any(got != expected, axis=1))
    assert mismatch.size == 0, f"first difference at t = {times[mismatch[0]]:.4f} s"
    if ctl.stage.pwm:
        assert pulses > 3  # pulses of several on-times were timed


def test_arduino_sketch_reads_the_setpoint_from_the_serial_port() -> None:
    sim = load(EXAMPLES / "position_pid.toml")
    files = sketch(controller_of(sim), sim)
    ino = files["position_pid.ino"]
    assert "i[6] = 0.0" not in ino and "i[6] = setpoint;" in ino
    assert "Serial.begin(115200);" in ino and "setpoint = atof(line);" in ino
    assert "static pn_real setpoint = 0.1;" in ino  # the scenario's first set-point
    assert "pn_position_pid_solenoids(&state, i, o, coil);" in ino
    assert "pwm_phase" not in ino  # the PWM is the block's


ARDUINO_STUB = """/* just enough of Arduino.h for avr-g++ to compile a sketch */
#include <avr/io.h>
#include <avr/interrupt.h>
#define HIGH 1
#define LOW 0
#define OUTPUT 1
#define INPUT_PULLUP 2
#define A0 14
#define A1 15
#define A2 16
#define A3 17
void pinMode(int pin, int mode);
void digitalWrite(int pin, int value);
int digitalRead(int pin);
int analogRead(int pin);
void analogWrite(int pin, int value);
#define noInterrupts() cli()
#define interrupts() sei()
struct SerialPort { void begin(long baud); int available(); int read(); };
extern SerialPort Serial;
"""


@pytest.mark.parametrize("name", ["dual_pressure", "position_servo", "force_regulated"])
def test_arduino_sketch_compiles_for_the_uno(name: str, tmp_path: Path) -> None:
    """The sketch and its C compile for the ATmega328P (the sketch as C++ against a
    stub of the Arduino API, the controller as C), with every warning an error: four
    coils, a proportional valve's spool command as PWM on D6, or two regulators' set
    pressures on D6 and D5."""
    _need("avr-gcc", "gcc-avr")
    _need("avr-g++", "gcc-avr")
    sim = load(EXAMPLES / f"{name}.toml")
    files = sketch(controller_of(sim), sim)
    for file, text in files.items():
        (tmp_path / file).write_text(text)
    (tmp_path / "Arduino.h").write_text(ARDUINO_STUB)
    if name == "position_servo":
        assert "analogWrite(6, (int)(127.5 * (1.0 + " in files["position_servo.ino"]
    if name == "force_regulated":  # two regulators: D6 for chamber A, D5 for B, 0..1
        ino_text = files["force_regulated.ino"]
        assert "analogWrite(6, (int)(255.0 * (o[0]" in ino_text
        assert "analogWrite(5, (int)(255.0 * (o[1]" in ino_text
    ino = tmp_path / f"{name}.ino"
    flags = ["-Wall", "-Wextra", "-Werror", "-Os", "-mmcu=atmega328p", "-c"]
    cxx = subprocess.run(["avr-g++", *flags, "-x", "c++", "-include", "Arduino.h",
                          "-I", str(tmp_path), str(ino), "-o", str(tmp_path / "ino.o")],
                         capture_output=True, text=True, cwd=tmp_path)
    assert cxx.returncode == 0, cxx.stderr
    c = subprocess.run(["avr-gcc", "-std=c99", *flags, str(tmp_path / f"pn_{name}.c"),
                        "-o", str(tmp_path / "c.o")], capture_output=True, text=True)
    assert c.returncode == 0, c.stderr
