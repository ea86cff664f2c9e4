"""The fast path (compiled RODAS4) agrees with the reference path (scipy Radau) on S1-S9."""

from __future__ import annotations

import math

import pytest

import pneumo

SCENARIOS = [f"S{i}" for i in range(1, 10)]

# the benchmark README's tolerances, tightened: the two paths integrate the same equations
TOLERANCE = {
    "t_move": (2e-5, 2e-3),  # absolute [s], relative
    "t_stroke_end": (0.0, 5e-4),
    "v_max": (0.0, 1e-3),
    "x_final": (5e-5, 0.0),
    "pA_final": (0.0, 5e-4),
    "pB_final": (0.0, 5e-4),
    "TA_final": (0.1, 0.0),
    "TB_final": (0.1, 0.0),
    "p_tank_final": (0.0, 5e-4),
    "T_tank_final": (0.1, 0.0),
}


@pytest.fixture(scope="module", params=SCENARIOS)
def both(request: pytest.FixtureRequest) -> tuple[str, dict, dict]:
    sim = pneumo.load(request.param)
    fast = sim.run(solver="fast").metrics()
    ref = sim.run(solver="reference", rtol=1e-8).metrics()
    return request.param, fast, ref


@pytest.mark.parametrize("key", list(TOLERANCE))
def test_fast_agrees_with_reference(both: tuple[str, dict, dict], key: str) -> None:
    name, fast, ref = both
    a, b = fast[key], ref[key]
    assert (a is None) == (b is None), f"{name} {key}: fast {a}, reference {b}"
    if a is None:
        return
    abs_tol, rel_tol = TOLERANCE[key]
    assert math.isclose(a, b, rel_tol=rel_tol, abs_tol=abs_tol), f"{name} {key}: {a} vs {b}"


def test_events_agree() -> None:
    """Both paths see the same sequence of hybrid events in S6 (stick, slip, end stop)."""
    sim = pneumo.load("S6")
    fast = sim.run(solver="fast").events
    ref = sim.run(solver="reference", rtol=1e-8).events
    assert [(e.kind, e.mode_before, e.mode_after) for e in fast] == [
        (e.kind, e.mode_before, e.mode_after) for e in ref
    ]
    for ef, er in zip(fast, ref, strict=True):
        assert ef.t == pytest.approx(er.t, abs=1e-5)


def test_tighter_tolerance_converges() -> None:
    """Results at rtol 1e-7 and 1e-9 agree far better than the benchmark needs."""
    sim = pneumo.load("S1")
    coarse = sim.run(rtol=1e-7).metrics()
    fine = sim.run(rtol=1e-9).metrics()
    assert coarse["t_stroke_end"] == pytest.approx(fine["t_stroke_end"], rel=1e-5)
    assert coarse["v_max"] == pytest.approx(fine["v_max"], rel=1e-5)
    assert coarse["TB_final"] == pytest.approx(fine["TB_final"], abs=1e-3)
