"""Servo-pneumatic position control with a proportional valve (issue 17 items 2 and 3).

The proportional valve in the closed loop (its command after the output delay, the
loads it refuses), the force-loop gain schedule against its closed form, and the
servo targets on short runs: from an end stop and the 200 mm settling time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo.control.blocks import chamber_gain
from pneumo.control.servo import SERVO_P
from pneumo.errors import InputError

CONTROL = Path(__file__).resolve().parents[1] / "examples" / "control"
SERVO = CONTROL / "position_servo.toml"


def _step(x0_mm: float, target_mm: float, mass: float, t_end: float, pA: str, pB: str
          ) -> pneumo.Result:
    return pneumo.load(SERVO, [
        f'components.cylinder.x0="{x0_mm:g} mm"', f'components.cylinder.pA0="{pA}"',
        f'components.cylinder.pB0="{pB}"', f'components.load.mass="{mass:g} kg"',
        f'control.setpoint=[{{t=0, value="{target_mm:g} mm"}}]',
        f'simulation.t_end="{t_end:g} s"']).run()


def test_the_spool_command_reaches_the_valve_one_output_delay_later() -> None:
    """The valve's command input is the controller's output of the scan 1 ms before
    (the example's analogue output delay), clipped to -1..1, held between scans."""
    result = pneumo.load(SERVO, ['simulation.t_end="0.03 s"']).run()
    t, applied = result.t, result["valve.command"]
    scans = np.arange(0.0, 0.029, 1e-3)
    commanded = np.clip(result["control.command_A"], -1.0, 1.0)
    for tk in scans:
        # just inside the scan interval that starts one delay after the sample
        k = np.searchsorted(t, tk + 1.5e-3, side="right") - 1
        j = np.searchsorted(t, tk, side="right") - 1
        assert applied[k] == pytest.approx(commanded[j], abs=1e-12), tk
    assert np.ptp(commanded) > 0.1  # the command does vary: the check can fail


def test_the_force_rate_gain_is_the_chambers_a_over_v() -> None:
    """g(x)/g(L/2) with g = A_cap/V_A + A_ann/V_B: 1 at mid-stroke, the closed form at
    the end stop (the seed cylinder, 50 cm^3 dead volume on each side)."""
    sim = pneumo.load(SERVO)
    assert sim.control is not None
    p = sim.control.params
    a_cap, a_ann = np.pi / 4 * 0.08**2, np.pi / 4 * (0.08**2 - 0.036**2)
    assert p[SERVO_P.A_cap] == pytest.approx(a_cap)
    assert p[SERVO_P.V_A0] == pytest.approx(50e-6) and p[SERVO_P.stroke] == 0.4
    def _force_rate_gain(p: np.ndarray, x: float) -> float:
        return chamber_gain(x, p[SERVO_P.A_cap], p[SERVO_P.A_ann], p[SERVO_P.stroke],
                             p[SERVO_P.V_A0], p[SERVO_P.V_B0])

    assert _force_rate_gain(p, 0.2) == pytest.approx(1.0)
    g0 = a_cap / 50e-6 + a_ann / (50e-6 + a_ann * 0.4)
    g_mid = a_cap / (50e-6 + a_cap * 0.2) + a_ann / (50e-6 + a_ann * 0.2)
    assert _force_rate_gain(p, 0.0) == pytest.approx(g0 / g_mid, rel=1e-9)
    assert _force_rate_gain(p, 0.0) > 10.0  # why the end stop needs the schedule


def test_a_10_mm_step_from_the_retracted_end_stop_meets_the_servo_targets() -> None:
    """Chamber A at ambient, B at the supply, 25 kg: error <= 0.05 mm, overshoot <= 0.5 mm."""
    result = _step(0.0, 10.0, 25.0, 0.8, "1 bar abs", "7 bar abs")
    metrics = result.metrics()
    assert metrics["sse_mm"] <= 0.05
    assert metrics["overshoot_mm"] <= 0.5


def test_a_200_mm_step_settles_to_a_tenth_of_a_millimetre_within_half_a_second() -> None:
    result = _step(50.0, 250.0, 5.0, 0.8, "4 bar abs", "4.76 bar abs")
    outside = np.nonzero(np.abs(result["cylinder.x"] - 0.25) > 0.1e-3)[0]
    assert outside[-1] + 1 < result.t.size
    assert result.t[outside[-1] + 1] <= 0.5


def test_a_switching_controller_drives_the_proportional_valve_fully_or_centres_it() -> None:
    """position_bang_bang's +1, 0, -1 on the proportional valve: the spool command takes
    exactly those values (fully P-A, centre, fully P-B)."""
    result = pneumo.load(SERVO, ['control.controller="position_bang_bang"',
                                 'simulation.t_end="0.3 s"']).run()
    assert set(np.unique(result["valve.command"])) <= {-1.0, 0.0, 1.0}
    assert abs(result["cylinder.x"][-1] - 0.1) < 2e-3


@pytest.mark.parametrize(("example", "controller", "allowed"), [
    ("position_pid.toml", "position_servo", "a valve_5_3_proportional"),
    ("position_servo.toml", "position_pid", "a switching 5/3 or 4/3 closed-centre valve"),
])
def test_a_valve_the_controller_cannot_drive_is_refused_in_one_line(
        example: str, controller: str, allowed: str) -> None:
    with pytest.raises(InputError) as info:
        pneumo.load(CONTROL / example, [f'control.controller="{controller}"'])
    message = str(info.value)
    assert "control.valve = 'valve'" in message and allowed in message
    assert "\n" not in message
