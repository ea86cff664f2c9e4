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
