"""The closed loop compiled whole against the Python loop: the same commands at every scan,
the same figures; the pieces both share (noise, rounding, the opening track)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import stats

import pneumo
from pneumo import cli
from pneumo._jit import compile_graph
from pneumo.circuit.openings import OpeningTrack
from pneumo.control import noise, sensing, track
from pneumo.control.actuation import track_arrays
from pneumo.errors import InputError, SolverError

CONTROL = Path(__file__).resolve().parents[1] / "examples" / "control"
#: every control example, one's own controller included
EXAMPLES = sorted(CONTROL.rglob("*.toml"))
POSITION = CONTROL / "position_bang_bang.toml"


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_both_loops_give_the_same_commands_and_figures(path: Path, python_loop: Any) -> None:
    sim = pneumo.load(path)
    compiled = sim.run()
    python = python_loop(path)
    assert compiled.info["loop"] == "compiled" and python.info["loop"] == "python"
    # every scan: what the controller read and what it commanded
    for name in ("control.command_A", "control.command_B", "control.duty",
                 "control.x_measured", "control.pA_measured"):
        assert np.array_equal(compiled[name], python[name]), name
    assert [(c.t, c.valve, c.position) for c in compiled.commands] == \
        [(c.t, c.valve, c.position) for c in python.commands]
    assert compiled.t.size == python.t.size
    for name, signal in python.signals.items():
        np.testing.assert_allclose(compiled[name], signal.values, rtol=1e-9, atol=1e-12,
                                   err_msg=name)
    assert compiled.info["valve_switches"] == python.info["valve_switches"]
    if sim.control is not None and sim.control.spec.arrangement not in ("proportional",
                                                                         "regulators"):
        # a proportional valve or regulator does not switch
        assert compiled.info["valve_switches"] > 0
    assert compiled.events == python.events


def test_noise_is_the_same_compiled_and_in_python() -> None:
    gaussian = compile_graph(noise.next_gaussian)
    a, b = noise.new_state(7), noise.new_state(7)
    draws_python = [noise.next_gaussian(a) for _ in range(3000)]
    draws_compiled = [gaussian(b) for _ in range(3000)]
    assert draws_python == draws_compiled
    assert a[0] == b[0]


def test_noise_is_standard_normal_and_seeded() -> None:
    state = noise.new_state(1)
    z = np.array([noise.next_gaussian(state) for _ in range(100_000)])
    # mean and standard deviation within 4 standard errors, and the shape of a normal
    assert abs(z.mean()) < 4.0 / math.sqrt(z.size)
    assert abs(z.std() - 1.0) < 4.0 / math.sqrt(2.0 * z.size)
    assert stats.kstest(z, "norm").pvalue > 1e-3
    other = noise.new_state(2)
    assert noise.next_gaussian(noise.new_state(1)) != noise.next_gaussian(other)
    # seed 0 is a valid seed (the xorshift state itself is never 0)
    assert noise.new_state(0)[0] != 0


@pytest.mark.parametrize("x", [0.5, 1.5, 2.5, -0.5, -1.5, -2.5, 2.4999999999999996,
                               0.49999999999999994, 1e15 + 0.5, 123.456, -7.5, 0.0, 3.0])
def test_rounding_is_pythons(x: float) -> None:
    assert sensing.round_half_even(x) == float(round(x))


def test_the_track_arrays_are_the_opening_track() -> None:
    rng = np.random.default_rng(5)
    reference = OpeningTrack([[(0.0, 0.0)], [(0.0, 1.0), (0.3, 0.0), (0.35, 1.0)], []])
    bp_t, bp_v, bp_n = track_arrays(reference.bp, 256)
    t = 0.0
    for _ in range(300):
        t += float(rng.uniform(0.0, 0.01))
        e = int(rng.integers(0, 3))
        start = t + float(rng.choice([0.0, 0.001, 0.002]))
        duration = float(rng.choice([0.0, 0.005]))
        target = float(rng.integers(0, 2))
        reference.ramp(e, start, duration, target)
        assert track.track_ramp(bp_t, bp_v, bp_n, e, start, duration, target)
        reference.forget_before(t)
        track.track_forget_before(bp_t, bp_v, bp_n, t)
        seg_t, seg_open = reference.segments(t, t + 0.004)
        got_t, got_open = track.track_segments(bp_t, bp_v, bp_n, t, t + 0.004)
        assert np.array_equal(seg_t, got_t) and np.array_equal(seg_open, got_open)


def test_the_loop_is_chosen_and_refused_with_reasons() -> None:
    path = POSITION
    sim = pneumo.load(path)
    with pytest.raises(InputError, match="compiled or python"):
        sim.run(loop="fast")
    with pytest.raises(InputError, match="reference solver runs scan by scan"):
        sim.run(solver="reference", loop="compiled")
    single = pneumo.load(path, ['control.precision="single"'])
    with pytest.raises(InputError, match="single precision"):
        single.run(loop="compiled")
    assert single.run().info["loop"] == "python"


def test_both_loops_stop_on_the_step_budget_alike() -> None:
    # 2 s at a 1 ms scan needs at least 2000 steps and takes about 2600
    sim = pneumo.load(POSITION, ["simulation.max_steps=2100"])
    messages = []
    for loop in ("compiled", "python"):
        with pytest.raises(SolverError, match=r"whole budget of simulation\.max_steps = 2100") \
                as caught:
            sim.run(loop=loop)
        messages.append(caught.value.t)
    assert messages[0] == messages[1]


def test_a_step_numba_cannot_compile_is_a_one_line_error() -> None:
    from pneumo.control.compiled import compiled_step

    table = {"gain": 1.0}

    def step(p: np.ndarray, s: np.ndarray, i: np.ndarray, o: np.ndarray) -> None:
        o[0] = table["gain"] * i[0]

    with pytest.raises(InputError, match="a step numba can compile"):
        compiled_step(step)


def test_the_command_line_runs_either_loop(capsys: pytest.CaptureFixture[str]) -> None:
    path = str(POSITION)
    assert cli.main(["run", path, "--set", "simulation.t_end=0.1", "--loop", "python",
                     "-q"]) == 0
    with pytest.raises(SystemExit) as stop:
        cli.main(["run", path, "--loop", "numba"])
    assert stop.value.code == 2
    assert "compiled" in capsys.readouterr().err
