"""Position steps from the end stops (issue 17 item 3).

At an end stop the chambers hold what the last stroke left there (the driving
chamber at the supply, the other at ambient) and the chamber at the stop has only its
dead volume, so the same valve opening changes the pressure force up to ten times
faster than in mid-stroke.  ``benchmarks/bench_control.py`` runs the whole grid
(docs/control.md); here a few short runs with the numbers they measure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo.control import controllers as ctl

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "control"
#: the seed cylinder of the examples: 80/36 x 400 mm, 50 cm^3 dead volume each side
A_CAP, A_ANN = np.pi * 0.08**2 / 4, np.pi * (0.08**2 - 0.036**2) / 4
STROKE, V0 = 0.4, 50e-6
RETRACTED = ['components.cylinder.x0="0 mm"', 'components.cylinder.pA0="1 bar abs"',
             'components.cylinder.pB0="7 bar abs"']
EXTENDED = ['components.cylinder.x0="400 mm"', 'components.cylinder.pA0="7 bar abs"',
            'components.cylinder.pB0="1 bar abs"']


def _metrics(name: str, at: list[str], target: str, t_end: float,
             *extra: str) -> dict[str, float | None]:
    ov = [*at, f'control.setpoint=[{{t=0, value="{target}"}}]', f"simulation.t_end={t_end}",
          *extra]
    return pneumo.load(EXAMPLES / f"{name}.toml", ov).run().metrics()


def test_a_10_mm_step_from_the_retracted_stop_meets_the_targets() -> None:
    # measures 0.035 mm and 0.097 mm (settled +-0.5 mm at 0.22 s)
    m = _metrics("position_bang_bang", RETRACTED, "10 mm", 0.5)
    assert m["sse_mm"] is not None and m["sse_mm"] <= 0.1
    assert m["overshoot_mm"] is not None and m["overshoot_mm"] <= 1.0


def test_a_1_mm_step_from_the_extended_stop_meets_the_targets() -> None:
    # measures 0.023 mm and 0.57 mm (settled at 0.55 s: chamber A, 2 L at the supply,
    # must empty to below 6 bar before the piston breaks away)
    m = _metrics("position_bang_bang", EXTENDED, "399 mm", 0.7)
    assert m["sse_mm"] is not None and m["sse_mm"] <= 0.1
    assert m["overshoot_mm"] is not None and m["overshoot_mm"] <= 1.0


def test_without_the_schedule_the_force_loop_limit_cycles_at_the_stop() -> None:
    """x_sched = 0 is the force loop before issue 17: 1 mm from the retracted stop it
    bounces on the stop, 1.44 mm of overshoot in 0.6 s (3.7 mm off after 1.2 s),
    against 0.28 mm and 0.004 mm off with the schedule (measured)."""
    m = _metrics("position_bang_bang", RETRACTED, "1 mm", 0.6, "control.gains.x_sched=0")
    assert m["overshoot_mm"] is not None and m["overshoot_mm"] > 1.0


def test_the_pid_from_the_retracted_stop() -> None:
    # measures 0.007 mm and 0.19 mm (its 12 ms PWM duty divided by the same schedule)
    m = _metrics("position_pid", RETRACTED, "10 mm", 0.5)
    assert m["sse_mm"] is not None and m["sse_mm"] <= 0.1
    assert m["overshoot_mm"] is not None and m["overshoot_mm"] <= 1.0


def test_stuck_short_of_the_integral_band_the_integral_still_breaks_away() -> None:
    """200 mm down from the extended stop, 40 kg, 8 bar, friction x1.5: without i_rest
    the piston comes to rest just beyond e_int = 1 mm (1.30 mm at 1.0 s, 1.03 mm at
    1.8 s: the integral is off there and the friction feed-forward is below the 90 N
    break-away); with it
    0.032 mm at 1.8 s (it arrives at 0.85 s and the integral breaks it away)."""
    heavy = ["components.load.mass=40", 'components.supply.p="8 bar abs"',
             'components.cylinder.pA0="8 bar abs"', 'components.load.coulomb="60 N"',
             'components.load.static="90 N"', 'components.load.viscous="150 N s/m"']
    m = _metrics("position_bang_bang", EXTENDED, "200 mm", 1.8, *heavy)
    assert m["sse_mm"] is not None and m["sse_mm"] <= 0.1


@pytest.mark.parametrize(("x", "direction", "pA", "pB", "low", "high"), [
    (0.0, 1.0, 1e5, 7e5, 4.5, 5.5),      # retracted, A at ambient charging: 5.09
    (0.0, 1.0, 6e5, 6e5, 2.2, 3.2),      # A near the supply charges slower: 2.69
    (0.05, 1.0, 4e5, 4.76e5, 1.0, 1.0),  # the examples' rest at 50 mm: no schedule
    (0.2, -1.0, 5e5, 5e5, 1.0, 1.0),     # mid-stroke
    (0.4, -1.0, 7e5, 1e5, 3.6, 4.6),     # extended, B at ambient charging: 4.09
    (0.4, -1.0, 7e5, 7e5, 1.0, 1.0),     # B at the supply: only A, 2 L, exhausts
])
def test_the_schedule_is_the_chambers_force_rate(x: float, direction: float, pA: float,
                                                 pB: float, low: float, high: float) -> None:
    scale = ctl._end_scale(0.05, direction, x, pA, pB, 7e5, 1e5, A_CAP, A_ANN, STROKE, V0,
                           V0)
    assert low <= scale <= high


def test_the_pulse_limit_passes_one_scan_in_scale() -> None:
    s = np.zeros(1)
    passed = [ctl._pulse_limit(s, 0, 1.0, 3.0) for _ in range(9)]
    assert passed == [0.0, 0.0, 1.0] * 3
    assert [ctl._pulse_limit(s, 0, -1.0, 1.0) for _ in range(3)] == [-1.0] * 3
