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


def _plant_force_rate(x_mm: float) -> float:
    """The plant's pressure-force change per kilogram of air moved from chamber B into A
    at ``x_mm`` [N/kg], by a finite difference on the ideal gas at fixed volumes and
    temperatures (p = m R T / V, so F_pA = pA A_cap scales with m_A and F_pB with m_B)."""
    r = pneumo.load(SERVO, [f'components.cylinder.x0="{x_mm:g} mm"',
                            'simulation.t_end="0.001 s"']).run()
    m_a, m_b = r["cylinder.A.m"][0], r["cylinder.B.m"][0]
    f_a, f_b = r["cylinder.F_pA"][0], r["cylinder.F_pB"][0]

    def force(dm: float) -> float:
        return f_a * (m_a + dm) / m_a - f_b * (m_b - dm) / m_b

    dm = 1e-6 * min(m_a, m_b)
    return (force(dm) - force(-dm)) / (2.0 * dm)


@pytest.mark.parametrize("x_mm", [0.0, 50.0, 350.0, 400.0])
def test_the_force_rate_gain_is_the_plants_force_rate_per_air_moved(x_mm: float) -> None:
    """The schedule's g(x)/g(L/2) against the plant's own force rate per mass of air moved
    (its chamber masses and pressure forces at x and at mid-stroke, the same temperature):
    a spool command moves air at a rate, so this ratio is how much faster the force loop
    is at x."""
    sim = pneumo.load(SERVO)
    assert sim.control is not None
    p = sim.control.params
    gain = chamber_gain(x_mm * 1e-3, p[SERVO_P.A_cap], p[SERVO_P.A_ann], p[SERVO_P.stroke],
                        p[SERVO_P.V_A0], p[SERVO_P.V_B0])
    expected = _plant_force_rate(x_mm) / _plant_force_rate(200.0)
    assert gain == pytest.approx(expected, rel=1e-6)
    if x_mm == 0.0:
        assert gain > 10.0  # why the end stop needs the schedule


#: what the two servo steps below measure (the sensor noise is seeded: deterministic),
#: held with the 25 % margin of test_control.py; the targets (0.05 mm, 0.5 mm, 0.5 s) are
#: benchmarks/bench_servo.py's, over its grid of steps, loads and seeds
MARGIN = 1.25
STEP_SSE_MM, STEP_OVERSHOOT_MM, SETTLE_200_MM_S = 0.0364, 0.0430, 0.348


def test_a_10_mm_step_from_the_retracted_end_stop_meets_the_servo_targets() -> None:
    """Chamber A at ambient, B at the supply, 25 kg: error 0.036 mm, overshoot 0.043 mm
    (the targets: 0.05 and 0.5 mm)."""
    result = _step(0.0, 10.0, 25.0, 0.8, "1 bar abs", "7 bar abs")
    metrics = result.metrics()
    assert metrics["sse_mm"] <= STEP_SSE_MM * MARGIN
    assert metrics["overshoot_mm"] <= STEP_OVERSHOOT_MM * MARGIN


def test_a_200_mm_step_settles_to_a_tenth_of_a_millimetre_in_0_35_s() -> None:
    result = _step(50.0, 250.0, 5.0, 0.8, "4 bar abs", "4.76 bar abs")
    outside = np.nonzero(np.abs(result["cylinder.x"] - 0.25) > 0.1e-3)[0]
    assert outside[-1] + 1 < result.t.size
    assert result.t[outside[-1] + 1] <= SETTLE_200_MM_S * MARGIN


def test_a_switching_controller_drives_the_proportional_valve_fully_or_centres_it() -> None:
    """position_bang_bang's +1, 0, -1 on the proportional valve: the spool command takes
    exactly those values (fully P-A, centre, fully P-B)."""
    result = pneumo.load(SERVO, ['control.controller="position_bang_bang"',
                                 'simulation.t_end="0.3 s"']).run()
    assert set(np.unique(result["valve.command"])) == {-1.0, 0.0, 1.0}
    # it stops 0.31 mm short of 100 mm (the bang-bang's band): held with the 25 % margin
    assert abs(result["cylinder.x"][-1] - 0.1) <= 0.311e-3 * MARGIN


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
