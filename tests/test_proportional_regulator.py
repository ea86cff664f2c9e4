"""The proportional pressure regulator: a set pressure following a 0-10 V command through
its own second-order response, the outlet following the set pressure, and the refusal of
bad commands and keys."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo.cli import main

F_N, ZETA = 20.0, 0.7  # the set point's natural frequency [Hz] and damping ratio

_CIRCUIT = """
[scenario]
name = "proportional_regulator"

[simulation]
t_end = "1.2 s"
max_step = "0.5 ms"

[ambient]
p = "1 bar abs"
T = "20 degC"

[components.supply]
type = "source"
p = "9 bar abs"

[components.regulator]
type = "regulator"
mode = "proportional"
p_set = "7 bar abs"
{extra}

[components.tank]
type = "tank"
V = "50 cm^3"
p = "1 bar abs"

[circuit]
connections = [["supply", "regulator.in"], ["regulator.out", "tank"]]

[schedule.regulator]
initial = "5 V"
switch = [{{ t = "0.4 s", position = "8 V" }}, {{ t = "0.8 s", position = "{third}" }}]
"""


def circuit(tmp_path: Path, extra: str = f'bandwidth = "{F_N} Hz"\nsetpoint_damping = {ZETA}',
            third: str = "2 bar gauge") -> Path:
    path = tmp_path / "preg.toml"
    path.write_text(_CIRCUIT.format(extra=extra, third=third))
    return path


def test_set_pressure_follows_the_command_as_a_second_order_system(tmp_path: Path) -> None:
    """5 V sets 4 bar abs (ambient + half of 6 bar); the step to 8 V (5.8 bar abs) at 0.4 s
    follows p(t) = 4 + 1.8 (1 - e^(-zeta wn t) sin(wd t + acos zeta)/sqrt(1 - zeta^2)) bar."""
    res = pneumo.load(circuit(tmp_path)).run()
    t, p_set = res.t, res["regulator.p_set"]
    assert np.all(p_set[t <= 0.4] == pytest.approx(4e5, rel=1e-12))
    wn = 2.0 * math.pi * F_N
    root = math.sqrt(1.0 - ZETA**2)
    window = (t >= 0.4) & (t <= 0.8)
    tau = t[window] - 0.4
    closed = 4e5 + 1.8e5 * (1.0 - np.exp(-ZETA * wn * tau) / root
                            * np.sin(wn * root * tau + math.acos(ZETA)))
    assert np.max(np.abs(p_set[window] - closed)) < 1e-4 * 1.8e5
    assert res["regulator.p_set_command"][-1] == pytest.approx(3e5, rel=1e-12)
    assert res["regulator.voltage"][-1] == pytest.approx(10.0 * 2.0 / 6.0, rel=1e-12)


def test_outlet_follows_the_set_pressure(tmp_path: Path) -> None:
    """The dead-ended outlet fills to each set pressure and, the regulator relieving, is
    vented down to the lower one."""
    res = pneumo.load(circuit(tmp_path)).run()
    t, p = res.t, res["regulator.p"]  # the tank is joined to the working chamber
    for t_read, p_set in ((0.39, 4e5), (0.79, 5.8e5), (1.2, 3e5)):
        value = p[np.searchsorted(t, t_read) - 1]
        assert value == pytest.approx(p_set, abs=0.01e5), t_read


@pytest.mark.parametrize("extra, third, key", [
    ("", "2 bar gauge", "components.regulator"),
    ('bandwidth = "20 Hz"', "11 V", "schedule.regulator.switch[1].position"),
    ('bandwidth = "20 Hz"', "8 bar gauge", "schedule.regulator.switch[1].position"),
    ('bandwidth = "-2 Hz"', "2 bar gauge", "components.regulator.bandwidth"),
])
def test_bad_input_is_refused(tmp_path: Path, extra: str, third: str, key: str,
                              capsys: pytest.CaptureFixture[str]) -> None:
    path = circuit(tmp_path, extra=extra, third=third)
    assert main(["run", str(path), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert str(path) in err and key in err


def test_plant_voltage_input(tmp_path: Path) -> None:
    """``regulator.voltage`` through the stepping API sets the pressure: 6 V is 4.6 bar abs."""
    plant = pneumo.load(circuit(tmp_path)).plant(follow_schedule=False)
    assert plant.held()["regulator.voltage"] == pytest.approx(5.0)
    out = plant.step(0.4, {"regulator.voltage": 6.0})
    assert out["regulator.p"] == pytest.approx(4.6e5, abs=0.01e5)
    assert out["regulator.setpoint"] == pytest.approx(0.2, abs=1e-4)
