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
from scipy import optimize

import pneumo
from pneumo.control.interface import N_INPUTS, N_OUTPUTS, I, O
from pneumo.control.regulated import REGULATED_P, force_regulated_step
from pneumo.errors import InputError

CONTROL = Path(__file__).resolve().parents[1] / "examples" / "control"
EXAMPLE = CONTROL / "force_regulated.toml"


A_CAP, A_ANN, A_ROD, P0, STROKE, V_DEAD = 5.0e-3, 4.0e-3, 1.0e-3, 1.0e5, 0.4, 5.0e-5


def _virtual_work_force(p_a: float, p_b: float, x: float = 0.1, h: float = 1e-4) -> float:
    """The rod force [N] of chamber pressures ``p_a``, ``p_b`` [Pa abs] and the ambient,
    by virtual work: the work of the gases over a small stroke ``h`` [m] around ``x``.

    Chamber A grows by A_cap per metre of stroke, B shrinks by A_ann, and the rod pushes
    A_rod of ambient aside; at fixed pressures the work is sum p dV, its finite difference
    over the stroke the force on the rod (positive extending)."""
    def work(x_: float) -> float:
        v_a = V_DEAD + A_CAP * x_
        v_b = V_DEAD + A_ANN * (STROKE - x_)
        v_ambient = -A_ROD * x_  # the ambient's volume the rod has not taken
        return p_a * v_a + p_b * v_b + P0 * v_ambient

    return (work(x + h) - work(x - h)) / (2.0 * h)


def _pressure_b_for(force: float, p_a: float) -> float:
    """The chamber B pressure [Pa abs] at which ``p_a`` gives ``force`` [N] on the rod: the
    virtual-work force is linear in p_b, so two evaluations find it."""
    f0, f1 = _virtual_work_force(p_a, 0.0), _virtual_work_force(p_a, 1.0e5)
    return (force - f0) / (f1 - f0) * 1.0e5


def test_chamber_a_pressure_is_the_force_balance() -> None:
    """The regulators' set pressures (command x full gauge + p0) put the force wanted on
    the rod, by virtual work on the chambers' volumes (not by the step's own formula):
    on target the force set, short of it the proportional and integral terms added; B
    holds its own set pressure or, with too much force, what A as it is needs."""
    p = np.zeros(len(REGULATED_P))
    p[REGULATED_P.kp], p[REGULATED_P.ki], p[REGULATED_P.i_max] = 0.5, 5.0, 500.0
    p[REGULATED_P.pB_gauge], p[REGULATED_P.full_gauge] = 1.0e5, 6.0e5
    p[REGULATED_P.A_cap], p[REGULATED_P.A_ann] = A_CAP, A_ANN
    p[REGULATED_P.A_rod], p[REGULATED_P.p0] = A_ROD, P0
    i, o, s = np.zeros(N_INPUTS), np.zeros(N_OUTPUTS), np.zeros(1)

    def set_pressure(command: float) -> float:
        return P0 + command * 6.0e5

    # the measured pressures put exactly the force set on the rod: no error
    f_set, p_b = 1200.0, 2.5e5
    p_a = optimize.brentq(lambda pa: _virtual_work_force(pa, p_b) - f_set, 1e5, 1e6,
                          xtol=1e-6)
    i[I.dt], i[I.setpoint], i[I.pA], i[I.pB] = 1e-3, f_set, p_a, p_b
    force_regulated_step(p, s, i, o)
    # on target chamber B is held where it is (2.5 bar abs, above its 2 bar abs), A where
    # it is
    assert set_pressure(o[O.command_B]) == pytest.approx(p_b, rel=1e-9)
    assert _virtual_work_force(set_pressure(o[O.command_A]), p_b) == pytest.approx(
        f_set, rel=1e-9)
    # 500 N short: the force wanted is 250 N (kp) and 2.5 N (ki dt) more; B falls back to
    # its own set pressure, 2 bar abs
    i[I.pA] = optimize.brentq(lambda pa: _virtual_work_force(pa, p_b) - (f_set - 500.0),
                              1e5, 1e6, xtol=1e-6)
    force_regulated_step(p, s, i, o)
    f_cmd = f_set + 0.5 * 500.0 + 5.0 * 500.0 * 1e-3
    assert _virtual_work_force(set_pressure(o[O.command_A]), p_b) == pytest.approx(
        f_cmd, rel=1e-6)
    assert set_pressure(o[O.command_B]) == pytest.approx(2.0e5, rel=1e-12)
    # 200 N too much: B is charged to what the force wanted needs against A as it is
    s[:] = 0.0
    i[I.pA] = optimize.brentq(lambda pa: _virtual_work_force(pa, p_b) - (f_set + 200.0),
                              1e5, 1e6, xtol=1e-6)
    force_regulated_step(p, s, i, o)
    f_cmd = f_set - 0.5 * 200.0 - 5.0 * 200.0 * 1e-3
    assert set_pressure(o[O.command_B]) == pytest.approx(_pressure_b_for(f_cmd, i[I.pA]),
                                                         rel=1e-6)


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


#: what the example measures 0.1 s and 0.2 s after its step (deterministic), held with
#: the 25 % margin of test_control.py; the target (+-2 %, 30 N, 0.2 s after the step) is
#: benchmarks/bench_control.py's, over its grid of steps
MARGIN = 1.25
DEVIATION_AFTER_0_1_S, DEVIATION_AFTER_0_2_S = 15.1, 2.90


def test_the_example_settles_its_force_step_within_0_2_s() -> None:
    """1000 N, then 1500 N at 0.8 s: 15 N off 0.1 s after the step, 2.9 N after 0.2 s."""
    result = pneumo.load(EXAMPLE, ['simulation.t_end="1.2 s"']).run()
    t = result.t
    force = result["cylinder.F_pA"] - result["cylinder.F_pB"] - result["cylinder.F_atm"]
    assert np.max(np.abs(force[t >= 0.9] - 1500.0)) <= DEVIATION_AFTER_0_1_S * MARGIN
    assert np.max(np.abs(force[t >= 1.0] - 1500.0)) <= DEVIATION_AFTER_0_2_S * MARGIN
    assert np.any(np.abs(force[(t > 0.8) & (t < 0.9)] - 1500.0) > 400.0)  # it did step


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
