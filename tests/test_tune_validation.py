"""``pneumo tune`` checks its worst case off the grid: validation conditions never tuned on,
and the worst of them added to the tuning set where the grid promised too much.

The loop is driven by a plant whose figures are known in closed form (a map-like
``workers`` that answers every run at once): the steady-state error is
``|kv - kv*(m)| / 1000 + 0.01`` mm, with ``kv*(m)`` the gain a mass wants, a bump of
3000 N s/m at 22 kg that a grid of 5 and 40 kg cannot see.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from pneumo.studies import tune as tune_module
from pneumo.studies.runner import ERROR
from pneumo.studies.tune import (
    Evaluation,
    tune,
    validation_conditions,
    validation_holds,
)
from pneumo.studies.tune_report import report_data, summary

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "control" / "position_bang_bang.toml"
VARY = ["control.gains.kv=500:5000 N s/m"]
OVER = ["load.mass=5:40 kg"]


def _number(value: Any) -> float:
    return float(str(value).split()[0])


def wanted_kv(mass: float) -> float:
    """The gain [N s/m] that gives mass ``mass`` [kg] no error: a bump at 22 kg."""
    return 1000.0 + 3000.0 * math.exp(-(((mass - 22.0) / 5.0) ** 2))


def sse_mm(kv: float, mass: float) -> float:
    return abs(kv - wanted_kv(mass)) / 1000.0 + 0.01


def closed_form_runs(_fn: Any, chunks: Any) -> list[list[dict[str, Any]]]:
    """A map-like ``workers``: every run's figures from :func:`sse_mm`, no simulation."""
    out = []
    for chunk in chunks:
        rows = []
        for design, point in chunk:
            kv = _number(point.get("control.gains.kv", 1500.0))
            rows.append({"design": design,
                         "sse_mm": sse_mm(kv, _number(point["components.load.mass"]))})
        out.append(rows)
    return out


def test_validation_conditions_are_seeded_inside_the_ranges_and_off_the_grid() -> None:
    from pneumo.studies.space import parse_space
    from pneumo.studies.sweep import load_study

    study = load_study(EXAMPLE)
    over = parse_space(["load.mass=5:40 kg", "supply.p=5:8 bar abs"], study.document,
                       option="--over", need_n=False)
    grid = [{"components.load.mass": f"{m} kg", "components.supply.p": f"{p} bar abs"}
            for m in (5.0, 40.0) for p in (5.0, 8.0)]
    a = validation_conditions(over, 8, 0, grid)
    assert a == validation_conditions(over, 8, 0, grid)  # the same draw for the same seed
    assert a != validation_conditions(over, 8, 1, grid)
    assert len(a) == 8 and not any(p in grid for p in a)
    masses = sorted(_number(p["components.load.mass"]) for p in a)
    supplies = [_number(p["components.supply.p"]) for p in a]
    assert all(5.0 <= m <= 40.0 for m in masses) and all(5.0 <= p <= 8.0 for p in supplies)
    # a Latin hypercube: one sample in each eighth of the range
    assert [int((m - 5.0) / 35.0 * 8) for m in masses] == list(range(8))


def _ev(*rows: dict[str, Any]) -> Evaluation:
    return Evaluation({}, list(rows))


def test_what_fails_a_validation() -> None:
    from pneumo.studies.optimize import parse_constraint

    train = _ev({"sse_mm": 0.2, "overshoot_mm": 0.5}, {"sse_mm": 0.1, "overshoot_mm": 0.2})
    target = [parse_constraint("overshoot_mm<=1", "--target")]
    assert validation_holds(train, _ev({"sse_mm": 0.29, "overshoot_mm": 0.9}), "sse_mm", target)
    # the worst case 1.5 times the tuning one and more
    assert not validation_holds(train, _ev({"sse_mm": 0.31, "overshoot_mm": 0.1}), "sse_mm",
                                target)
    # a target met in tuning, missed off the grid
    assert not validation_holds(train, _ev({"sse_mm": 0.1, "overshoot_mm": 1.2}), "sse_mm",
                                target)
    # a run that failed
    assert not validation_holds(train, _ev({ERROR: "solver"}), "sse_mm", target)


def test_a_worst_case_the_grid_misses_is_found_and_tuned_for(
        monkeypatch: pytest.MonkeyPatch) -> None:
    kwargs = dict(minimize="sse_mm", grid_n=2, budget=400, workers=closed_form_runs)
    # one round only: the grid's promise, and what validation finds of it
    monkeypatch.setattr(tune_module, "MAX_ROUNDS", 1)
    grid_only = tune(EXAMPLE, VARY, OVER, **kwargs)
    assert grid_only.rounds == 1 and not grid_only.validated
    promised = grid_only.after.worst("sse_mm")[0]
    found = grid_only.validation.worst("sse_mm")[0]
    kv = _number(grid_only.values["control.gains.kv"])
    # both grid masses want 1000 N s/m: tuned there, the bump at 22 kg is missed
    assert kv == pytest.approx(1000.0, rel=0.05) and promised < 0.1
    assert found == pytest.approx(max(sse_mm(kv, _number(p["components.load.mass"]))
                                      for p in grid_only.validation_conditions), rel=1e-12)
    assert found > 1.5 * promised and "VALIDATION FAILED" in summary(grid_only)

    monkeypatch.setattr(tune_module, "MAX_ROUNDS", 4)
    looped = tune(EXAMPLE, VARY, OVER, **kwargs)
    assert looped.rounds >= 2 and looped.added
    assert looped.runs <= 400
    # the conditions added were validation conditions, and are now tuning conditions
    masses = [_number(p["components.load.mass"]) for p in looped.added]
    assert all(5.0 < m < 40.0 for m in masses)
    assert all(p in looped.conditions for p in looped.added)
    assert not any(p in looped.conditions for p in looped.validation_conditions)
    assert len(looped.validation_conditions) == 2 * 2
    # the gain is now the minimax of 1000 N s/m (40 kg) and the bump near 22 kg, and the
    # worst case off the grid is what the tuning set says, not 2.6 mm
    kv = _number(looped.values["control.gains.kv"])
    assert 2000.0 < kv < 3000.0 and looped.validated
    assert looped.validation.worst("sse_mm")[0] <= looped.after.worst("sse_mm")[0] + 1e-9
    assert looped.validation.worst("sse_mm")[0] < 0.55 * found
    assert "validation failed 1 time(s)" in summary(looped)
    data = report_data(looped)
    assert data["validation"]["rounds"] == looped.rounds
    assert len(data["validation"]["conditions"]) == 4
    assert data["validation"]["worst"] == looped.validation.worst("sse_mm")[0]


def test_the_validation_count_is_at_least_twice_the_conditions() -> None:
    from pneumo.errors import InputError

    with pytest.raises(InputError, match="--validate = 3: at least 4 conditions"):
        tune(EXAMPLE, VARY, OVER, minimize="sse_mm", grid_n=2, budget=400, validate=3,
             workers=closed_form_runs)


def test_coupled_conditions_come_as_bundles() -> None:
    from pneumo.errors import InputError
    from pneumo.studies.tune_report import command_line

    starts = ["cylinder.x0=0 mm; cylinder.pA0=1 bar abs; cylinder.pB0=7 bar abs",
              "cylinder.x0=100 mm; cylinder.pA0=3 bar abs; cylinder.pB0=4 bar abs"]
    t = tune(EXAMPLE, VARY, OVER, minimize="sse_mm", grid_n=2, budget=400,
             workers=closed_form_runs, bundles=starts)
    # every --over condition with each bundle: 2 masses x 2 starts
    assert len(t.conditions) - len(t.added) == 4
    starts_seen = {(c["components.cylinder.x0"], c["components.cylinder.pA0"])
                   for c in t.conditions}
    assert starts_seen == {("0 mm", "1 bar abs"), ("100 mm", "3 bar abs")}
    assert "cylinder.x0=100 mm, cylinder.pA0=3 bar abs" in t.label(1)
    # the validation conditions take the bundles in turn, and are still never tuned on
    xs = [c["components.cylinder.x0"] for c in t.validation_conditions]
    assert set(xs) == {"0 mm", "100 mm"}
    assert not any(c in t.conditions for c in t.validation_conditions)
    assert "--bundle 'cylinder.x0=0 mm; cylinder.pA0=1 bar abs; cylinder.pB0=7 bar abs'" \
        in command_line(t)
    for bad, words in ((["load.mass=5 kg"], "neither tuned nor in --over"),
                       (["cylinder.x0=900 mm"], "values the scenario takes"),
                       (["cylinder.x0"], "has no value")):
        with pytest.raises(InputError, match=words):
            tune(EXAMPLE, VARY, OVER, minimize="sse_mm", grid_n=2, budget=400,
                 workers=closed_form_runs, bundles=bad)
