"""Generated controller code: C that compiles warning-free and behaves bit for bit as
Python (software in the loop), Structured Text that parses, an Arduino build that fits
the Uno and gives the same commands on simavr (processor in the loop)."""

from __future__ import annotations

import dataclasses
import re
import shutil
import subprocess
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pneumo import cli
from pneumo.control.controllers import CONTROLLERS
from pneumo.control.flatten import ExportError, flatten
from pneumo.export.codegen import Controller, c_files, structured_text
from pneumo.export.commands import controller_of, record_trace
from pneumo.export.emit import number
from pneumo.export.sil import GCC_FLAGS, c_step
from pneumo.simulation import load

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "control"
SCENARIOS = sorted(EXAMPLES.rglob("*.toml"))
IDS = [p.stem for p in SCENARIOS]


def _one_per_controller(paths: list[Path]) -> list[Path]:
    """The first example of each controller: the text a parse reads differs between two
    examples of one controller only in the tunables' starting values."""
    seen: dict[str, Path] = {}
    for path in paths:
        with path.open("rb") as f:
            seen.setdefault(tomllib.load(f)["control"]["controller"], path)
    return sorted(seen.values())


#: one example per controller, for the slow structured-text parse
ST_SCENARIOS = _one_per_controller(SCENARIOS)


def _controller(path: Path) -> Controller:
    return controller_of(load(path))


def _need(tool: str, package: str) -> None:
    if shutil.which(tool) is None:
        pytest.skip(f"{tool} not found: install the Debian package '{package}'")


def test_literals_read_back_exactly() -> None:
    for value in (0.1, 1e-3, 2.0 / 3.0, 1e-300, 6.02e23, 5.0, -0.0):
        assert float(number(value)) == value


@pytest.mark.parametrize("path", SCENARIOS, ids=IDS)
def test_c_compiles_without_a_warning(path: Path, tmp_path: Path) -> None:
    _need("gcc", "gcc")
    files = c_files(_controller(path))
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    source = next(tmp_path.glob("*.c"))
    proc = subprocess.run(["gcc", *GCC_FLAGS, str(source), "-o", str(tmp_path / "lib.so"),
                           "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_c_step_is_the_python_step_bit_for_bit(name: str) -> None:
    """Random inputs for 2000 scans: every output and every state identical."""
    _need("gcc", "gcc")
    spec = CONTROLLERS[name]
    values = np.array([1.0 if spec.defaults[k] is None else float(spec.defaults[k] or 0.0)
                       for k in spec.params])
    ctl = Controller(name, spec.step, spec.params, values, spec.states, 1e-3)
    step, scratch = c_step(ctl)
    rng = np.random.default_rng(3)
    n = max(1, len(spec.states))
    s_py, s_c = np.zeros(n), np.zeros(n)
    try:
        for k in range(2000):
            i = rng.normal(size=9) * [1, 0, 0.1, 3e5, 3e5, 3e5, 0.1, 1, 1]
            i += [0, 0, 0.2, 4e5, 4e5, 6e5, 0.2, 0, 0]
            i[0], i[1] = k * 1e-3, 1e-3
            i[7], i[8] = float(i[7] > 0.5), float(i[8] > 0.5)
            o_py, o_c = np.zeros(3), np.zeros(3)
            spec.step(values, s_py, i, o_py)
            step(values, s_c, i, o_c)
            assert np.array_equal(o_py, o_c) and np.array_equal(s_py, s_c), k
    finally:
        scratch.cleanup()


@pytest.mark.parametrize("path", SCENARIOS, ids=IDS)
def test_software_in_the_loop_is_identical(path: Path, python_loop: Any) -> None:
    """The generated C in the Python loop, against the Python step's run of the same loop
    (the session's, which the compiled loop is checked against too): the same command
    at every scan, the same figures.  ``pneumo sil`` compares the two its own way, below."""
    _need("gcc", "gcc")
    python = python_loop(path)
    sim = load(path)
    ctl = controller_of(sim)
    step, scratch = c_step(ctl)
    scans = []

    def counted(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
        scans.append(i[0])
        step(p, s, i, o)

    try:
        assert sim.control is not None
        sim.control.spec = dataclasses.replace(sim.control.spec, step=counted)
        c = sim.run(loop="python")
    finally:
        scratch.cleanup()
    assert len(scans) >= 1000
    for name in ("control.command_A", "control.command_B", "control.duty"):
        assert np.array_equal(c[name], python[name]), name
    ours, theirs = c.metrics(), python.metrics()
    assert ours.keys() == theirs.keys()
    for key, value in theirs.items():
        assert ours[key] == (None if value is None else pytest.approx(value, rel=1e-9,
                                                                      nan_ok=True)), key


def test_sil_command_prints_the_samples_compared(capsys: pytest.CaptureFixture[str]) -> None:
    _need("gcc", "gcc")
    path = str(EXAMPLES / "force.toml")
    assert cli.main(["sil", path, "--set", "simulation.t_end=0.3"]) == 0
    out = capsys.readouterr().out
    assert "300 samples compared, 0 with a different command" in out and "identical" in out


@pytest.mark.parametrize("path", ST_SCENARIOS, ids=[p.stem for p in ST_SCENARIOS])
def test_structured_text_parses(path: Path) -> None:
    blark = pytest.importorskip("blark.parse", reason="blark (a test dependency) parses ST")
    text = structured_text(_controller(path))
    result = blark.parse_source_code(text)
    assert result.exception is None, result.exception


def test_the_st_parser_refuses_broken_text() -> None:
    """The parse above can fail: a misspelt keyword and a declaration without its ';'
    are refused (once: a parse takes seconds)."""
    blark = pytest.importorskip("blark.parse", reason="blark (a test dependency) parses ST")
    text = structured_text(_controller(EXAMPLES / "position_pid.toml"))
    broken = text.replace("END_IF;", "END_IFF;", 1).replace(
        "in_limit_extended : BOOL;", "in_limit_extended : BOOL", 1)
    assert broken != text and blark.parse_source_code(broken).exception is not None


@pytest.mark.parametrize("path", SCENARIOS, ids=IDS)
def test_st_and_c_carry_the_same_tunables_and_states(path: Path) -> None:
    ctl = _controller(path)
    c = "".join(c_files(ctl).values())
    st = structured_text(ctl)
    c_values = {int(k): float(v) for k, v in
                re.findall(r"state->p\[(\d+)\] = ([-+0-9.e]+);", c)}
    st_values = dict(re.findall(r"\bpar_(\w+) : LREAL := ([-+0-9.e]+);", st))
    assert [c_values[k] for k in range(len(ctl.params))] == [float(v) for v in ctl.values]
    assert list(st_values) == list(ctl.params)
    assert [float(v) for v in st_values.values()] == [float(v) for v in ctl.values]
    n_state = max(1, len(ctl.states))
    assert f"pn_real s[{n_state}]" in c
    assert all(f"    state_{n} : LREAL;" in st for n in ctl.states)
    # every state the step writes, both sides write
    assert sorted({ctl.states[int(k)] for k in re.findall(r"\bs\[(\d+)\] =", c)}) == sorted(
        set(re.findall(r"\bstate_(\w+) :=", st)))


def test_export_writes_every_target(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = str(EXAMPLES / "position_pid.toml")
    for target, expected in (("c", {"pn_position_pid.h", "pn_position_pid.c"}),
                             ("st", {"FB_position_pid.st"}),
                             ("arduino", {"position_pid.ino", "pn_position_pid.h",
                                          "pn_position_pid.c"})):
        out = tmp_path / target
        assert cli.main(["export-controller", path, "--target", target, "-o", str(out)]) == 0
        assert {p.name for p in out.iterdir()} == expected
    ino = (tmp_path / "arduino" / "position_pid.ino").read_text()
    assert "Pin map" in ino and "ISR(TIMER1_COMPA_vect)" in ino and "OCR1A = 1999;" in ino
    assert "analogRead(A0)" in ino and "flyback diode" in ino


def test_export_needs_a_controller(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["export-controller", "S1", "--target", "c", "-o", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "[control]" in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_steps_outside_the_subset_are_refused() -> None:
    def loops(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
        for k in range(3):
            o[k] = 0.0

    def calls(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
        o[0] = float(np.sin(i[0]))

    for bad in (loops, calls):
        with pytest.raises(ExportError):
            flatten(bad)


#: scans of the recorded trace the simulated ATmega328P replays
PIL_SCANS = 300


@pytest.mark.parametrize("path", SCENARIOS, ids=IDS)
def test_processor_in_the_loop_on_simavr(path: Path) -> None:
    """The ATmega328P build fits the Uno and gives Python's commands on a recorded trace."""
    _need("avr-gcc", "gcc-avr")
    _need("simavr", "simavr")
    from pneumo.export.avr import FLASH_BYTES, RAM_BYTES, controller_size, run_trace

    # the trace's 300 scans and no more of the run (the sequencer's is 8,000 scans long)
    scan = _controller(path).scan
    ctl, inputs, outputs = record_trace(str(path), ["control.precision=single",
                                                    f"simulation.t_end={PIL_SCANS * scan!r}"],
                                        PIL_SCANS)
    assert len(inputs) == len(outputs) == PIL_SCANS
    flash, _ = controller_size(ctl)
    run = run_trace(ctl, inputs)
    assert flash < FLASH_BYTES // 4 and run.ram < RAM_BYTES
    expected = np.sign(np.round(outputs[:, :2]))
    np.testing.assert_array_equal(run.outputs[:, :2], expected)
    assert np.max(np.abs(run.outputs[:, 2] - np.floor(outputs[:, 2] * 1e4 + 0.5) / 1e4)) <= 1e-4
    assert 100 < run.cycles.max() < 16_000  # under 1 ms at 16 MHz
