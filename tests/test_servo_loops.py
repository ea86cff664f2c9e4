"""Speed and force control with the 5/3 proportional valve (``control/servo.py``):
the targets the on/off valves miss, met on short runs of the examples, and the compiled
loop identical to the Python loop where the examples do not go (retracting, a falling
force step).  The whole grids are ``benchmarks/bench_control.py``'s (docs/control.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pneumo

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "control"


def _force(r: pneumo.Result) -> np.ndarray:
    return r["cylinder.F_pA"] - r["cylinder.F_pB"] - r["cylinder.F_atm"]


@pytest.mark.parametrize(("speed", "mass", "measured"), [(0.3, 25, 1.42), (0.8, 5, 2.25)])
def test_speed_servo_holds_the_set_speed(speed: float, mass: int, measured: float) -> None:
    """Within +-5 % over the middle 80 % of the stroke from the retracted end (measured
    values, deterministic for the seed, with a 25 % margin)."""
    r = pneumo.load(EXAMPLES / "speed_servo.toml",
                    [f'control.setpoint=[{{t=0, value="{speed} m/s"}}]',
                     f"components.load.mass={mass}",
                     f'simulation.t_end="{0.4 / speed + 0.05:g} s"']).run()
    error = r.metrics()["speed_error_pct"]
    assert error is not None and error <= min(5.0, measured * 1.25), error


def test_force_servo_settles_a_step_within_0_2_s() -> None:
    """The example: 600 N, then 2000 N at 0.5 s; settled to +-2 % in 0.095 s."""
    r = pneumo.load(EXAMPLES / "force_servo.toml").run()
    t, f = r.t, _force(r)
    outside = np.nonzero((np.abs(f - 2000.0) > 40.0) & (t >= 0.5))[0]
    assert outside.size and outside[-1] + 1 < t.size
    settled = float(t[outside[-1] + 1]) - 0.5
    assert settled <= min(0.2, 0.095 * 1.25), settled
    late = t >= 0.7
    assert np.max(np.abs(f[late] - 2000.0)) <= 0.02 * 2000.0


@pytest.mark.parametrize(("name", "overrides"), [
    ("speed_servo", ['components.cylinder.x0="400 mm"', 'components.cylinder.pA0="4.76 bar abs"',
                     'components.cylinder.pB0="4 bar abs"',
                     'control.setpoint=[{t=0, value="-0.5 m/s"}, {t=0.5, value="0 m/s"}]',
                     'simulation.t_end="0.6 s"']),
    ("force_servo", ['control.setpoint=[{t=0, value="1500 N"}, {t=0.3, value="300 N"}]',
                     'simulation.t_end="0.5 s"']),
], ids=["speed_servo-retracting", "force_servo-falling"])
def test_compiled_and_python_loops_agree(name: str, overrides: list[str]) -> None:
    sim = pneumo.load(EXAMPLES / f"{name}.toml", overrides)
    compiled, python = sim.run(), sim.run(loop="python")
    assert compiled.info["loop"] == "compiled" and python.info["loop"] == "python"
    for signal in ("control.command_A", "control.x_measured", "control.pA_measured"):
        assert np.array_equal(compiled[signal], python[signal]), signal
    np.testing.assert_allclose(compiled["cylinder.x"], python["cylinder.x"], rtol=1e-9,
                               atol=1e-12)
    # the spool command is continuous: it takes many values between -1 and 1
    u = compiled["control.command_A"]
    assert np.all(np.abs(u) <= 1.0) and np.unique(u).size > 50
