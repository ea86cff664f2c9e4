"""Force control with proportional pressure regulators (issue 17 item 1: the regulator as a
controller's actuator).

The step's pressure from the force balance against its closed form, the command
reaching the regulator one output delay later, the example's force step, and the
refusals of a regulator where a valve is wanted and the other way round.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo.control.interface import N_INPUTS, N_OUTPUTS, I, O
from pneumo.control.regulated import REGULATED_P, force_regulated_step
from pneumo.errors import InputError

CONTROL = Path(__file__).resolve().parents[1] / "examples" / "control"
EXAMPLE = CONTROL / "force_regulated.toml"


def test_chamber_a_pressure_is_the_force_balance() -> None:
    """With the measured force on target (no error, no integral), regulator A is set
    to pA* = (F + pB A_ann + p0 A_rod)/A_cap: the command (pA* - p0)/full_gauge; B to
    the larger of its own set pressure and (pA A_cap - p0 A_rod - F*)/A_ann."""
    a_cap, a_ann, a_rod, p0 = 5.0e-3, 4.0e-3, 1.0e-3, 1.0e5
    p = np.zeros(len(REGULATED_P))
    p[REGULATED_P.kp], p[REGULATED_P.ki], p[REGULATED_P.i_max] = 0.5, 5.0, 500.0
    p[REGULATED_P.pB_gauge], p[REGULATED_P.full_gauge] = 1.0e5, 6.0e5
    p[REGULATED_P.A_cap], p[REGULATED_P.A_ann] = a_cap, a_ann
    p[REGULATED_P.A_rod], p[REGULATED_P.p0] = a_rod, p0
    i, o, s = np.zeros(N_INPUTS), np.zeros(N_OUTPUTS), np.zeros(1)
    f_set, p_b = 1200.0, 2.5e5
    p_a = (f_set + p_b * a_ann + p0 * a_rod) / a_cap  # 4.6 bar abs
    i[I.dt], i[I.setpoint], i[I.pA], i[I.pB] = 1e-3, f_set, p_a, p_b
    force_regulated_step(p, s, i, o)
    assert o[O.command_A] == pytest.approx((p_a - p0) / 6.0e5, rel=1e-12)
    # on target chamber B is held where it is (2.5 bar abs, above its 2 bar abs)
    assert o[O.command_B] == pytest.approx(1.5e5 / 6.0e5, rel=1e-12)
    # 500 N short: the proportional term adds half of it to the force wanted, and B
    # falls back to its own set pressure (what A as it is needs, 0.62 bar abs, is below)
    i[I.pA] = p_a - 500.0 / a_cap
    force_regulated_step(p, s, i, o)
    f_cmd = f_set + 0.5 * 500.0 + 5.0 * 500.0 * 1e-3
    wanted = (f_cmd + p_b * a_ann + p0 * a_rod) / a_cap
    assert o[O.command_A] == pytest.approx((wanted - p0) / 6.0e5, rel=1e-12)
    assert o[O.command_B] == pytest.approx(1.0 / 6.0, rel=1e-12)
    # 200 N too much: B is charged to what the force wanted needs against A as it is
    s[:] = 0.0
    i[I.pA] = p_a + 200.0 / a_cap
    force_regulated_step(p, s, i, o)
    f_cmd = f_set - 0.5 * 200.0 - 5.0 * 200.0 * 1e-3
    p_b_wanted = (i[I.pA] * a_cap - p0 * a_rod - f_cmd) / a_ann
    assert o[O.command_B] == pytest.approx((p_b_wanted - p0) / 6.0e5, rel=1e-12)


def test_the_regulators_take_the_command_one_output_delay_later() -> None:
    """Each regulator's input is its command of the scan 1 ms before.  The set point
    falls to 0 N at 10 ms, so that chamber B's command moves too (B pushes back)."""
    result = pneumo.load(EXAMPLE, ['simulation.t_end="0.03 s"', 'control.setpoint=['
                                   '{t=0, value="1000 N"}, {t=0.01, value="0 N"}]']).run()
    t = result.t
    # both commands vary, so that a wrong delay shows on either
    assert np.ptp(result["control.command_A"]) > 0.1
    assert np.ptp(result["control.command_B"]) > 0.01
    for tk in np.arange(0.0, 0.028, 1e-3):
        k = np.searchsorted(t, tk + 1.5e-3, side="right") - 1
        j = np.searchsorted(t, tk, side="right") - 1
        assert result["regulator_A.voltage"][k] == pytest.approx(
            10.0 * result["control.command_A"][j], abs=1e-9)
        assert result["regulator_B.voltage"][k] == pytest.approx(
            10.0 * result["control.command_B"][j], abs=1e-9)


def test_the_example_settles_its_force_step_within_0_2_s() -> None:
    """1000 N, then 1500 N at 0.8 s: within +-2 % 0.2 s after the step and to the end."""
    result = pneumo.load(EXAMPLE, ['simulation.t_end="1.2 s"']).run()
    t = result.t
    force = result["cylinder.F_pA"] - result["cylinder.F_pB"] - result["cylinder.F_atm"]
    after = t >= 1.0
    assert np.all(np.abs(force[after] - 1500.0) <= 30.0)
    assert np.any(np.abs(force[(t > 0.8) & (t < 0.9)] - 1500.0) > 30.0)  # it did step


@pytest.mark.parametrize(("example", "controller", "allowed"), [
    ("force.toml", "force_regulated", "a proportional pressure regulator"),
    ("force_regulated.toml", "force", "a valve: a proportional regulator is commanded"),
])
def test_a_regulator_and_a_valve_are_not_interchangeable(example: str, controller: str,
                                                         allowed: str) -> None:
    with pytest.raises(InputError) as info:
        pneumo.load(CONTROL / example, [f'control.controller="{controller}"'])
    message = str(info.value)
    assert "control.valves.A = " in message and allowed in message and "\n" not in message
