"""Analysis of a design space: optimize under constraints, Sobol and Morris indices, TOML out."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

import pneumo
from helpers import RunCli
from pneumo import cli
from pneumo.errors import InputError
from pneumo.io.scenario import read_document
from pneumo.simulation import preset_path
from pneumo.studies.optimize import optimize, parse_constraint
from pneumo.studies.sensitivity import sensitivity
from pneumo.studies.tomlout import dumps

# less pressure or a smaller valve uses less air but is slower: the best lies on t <= 0.3 s
SPACE = ["supply.p=2:8 bar gauge", "valve.flow.C=1:8 dm^3/(s bar)"]


@pytest.fixture(scope="module")
def best():
    return optimize("S1", SPACE, minimize="air_nl", constraints=["t_stroke_end<=0.3"],
                    maxiter=12, popsize=8, seed=1, workers=1)


def test_constraints_parse_with_units_and_refuse_bad_syntax() -> None:
    c = parse_constraint("t_stroke_end <= 300 ms")
    assert (c.metric, c.op, c.bound) == ("t_stroke_end", "<=", pytest.approx(0.3))
    assert parse_constraint("pA_final>=6 bar abs").bound == pytest.approx(6e5)
    assert c.violation(0.29) == 0 and c.violation(0.33) == pytest.approx(0.1)
    assert c.violation(None) == float("inf")
    with pytest.raises(InputError, match="METRIC<=VALUE or METRIC>=VALUE"):
        parse_constraint("t_stroke_end=0.3")
    with pytest.raises(InputError, match="one of t_move"):
        parse_constraint("speed<=3")
    with pytest.raises(InputError, match="a quantity with a unit"):
        parse_constraint("t_stroke_end<=fast")


def test_optimum_meets_the_constraint_and_beats_a_grid(best) -> None:
    assert best.feasible
    assert best.metrics["t_stroke_end"] <= 0.3
    grid = pneumo.sweep("S1", ["supply.p=2:8:13 bar gauge", "valve.flow.C=1:8:15 dm^3/(s bar)"],
                        workers=2)
    ok = grid[grid["t_stroke_end"] <= 0.3]
    assert len(ok) < len(grid)  # the constraint binds somewhere
    assert best.metrics["air_nl"] <= ok["air_nl"].min() * 1.02
    # the best is near the constraint's edge: slower designs would use less air
    assert best.metrics["t_stroke_end"] > 0.27
    assert best.evaluations == len(best.history)


def test_best_scenario_file_reproduces_the_best_run(best, tmp_path: Path) -> None:
    path = tmp_path / "best.toml"
    best.write_scenario(path)
    text = path.read_text()
    assert text.startswith("# best design found by pneumo optimize (air_nl, subject to "
                           "t_stroke_end<=0.3)")
    metrics = pneumo.load(path).run().metrics()
    assert metrics["air_nl"] == best.metrics["air_nl"]
    assert metrics["t_stroke_end"] == best.metrics["t_stroke_end"]


def test_optimize_is_the_same_on_one_or_two_workers(best) -> None:
    again = optimize("S1", SPACE, minimize="air_nl", constraints=["t_stroke_end<=0.3"],
                     maxiter=12, popsize=8, seed=1, workers=2)
    assert again.values == best.values
    assert again.history.equals(best.history)


def test_impossible_constraint_is_reported_with_exit_1(tmp_path: Path) -> None:
    out = tmp_path / "best.toml"
    code = cli.main(["optimize", "S1", "--vary", "supply.p=4:6 bar gauge", "--minimize",
                     "air_nl", "--subject-to", "t_stroke_end<=0.001", "--maxiter", "2",
                     "--popsize", "4", "--workers", "1", "-o", str(out), "-q"])
    assert code == 1
    assert out.is_file()  # the least bad design is still written


@pytest.mark.parametrize(("args", "words"), [
    (["--minimize", "speed"], "--minimize = 'speed': one of t_move"),
    (["--minimize", "air_nl", "--subject-to", "t_stroke_end<0.3"], "--subject-to"),
    (["--minimize", "air_nl", "-o", "best.txt"], "ending in .toml"),
    (["--minimize", "air_nl", "--vary", "cylinder.bore=1:2:3:4"], "START:STOP:N"),
])
def test_optimize_bad_input_exit_2_no_file(tmp_path: Path, args: list[str], words: str,
                                           run_cli: RunCli) -> None:
    if "--vary" not in args:
        args = [*args, "--vary", "supply.p=4:6 bar gauge"]
    proc = run_cli(["optimize", "S1", *args], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert words in proc.stderr and proc.stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_sobol_and_morris_rank_bore_above_friction() -> None:
    vary = ["cylinder.bore=60mm:80mm", "load.coulomb=20:40 N"]
    sobol = sensitivity("S1", vary, method="sobol", metrics=["t_stroke_end"], samples=32,
                        workers=2)
    assert sobol.attrs["runs"] == 32 * (2 + 2)
    st = dict(zip(sobol["parameter"], sobol["ST"], strict=True))
    assert st["cylinder.bore"] > 0.5 > st["load.coulomb"]
    morris = sensitivity("S1", vary, method="morris", metrics=["t_stroke_end", "air_nl"],
                         samples=10, workers=1)
    assert morris.attrs["runs"] == 10 * 3
    t = morris[morris["metric"] == "t_stroke_end"].set_index("parameter")["mu_star"]
    assert t["cylinder.bore"] > 10 * t["load.coulomb"]


def test_sensitivity_refuses_lists_and_failed_runs() -> None:
    with pytest.raises(InputError, match="a range KEY=LO:HI"):
        sensitivity("S1", ["cylinder.bore=60,80 mm"], samples=8)
    with pytest.raises(InputError, match="power of two"):
        sensitivity("S1", ["cylinder.bore=60mm:80mm"], samples=10)
    from pneumo.studies.sweep import StudyError

    with pytest.raises(StudyError, match="runs failed"):
        sensitivity("S1", ["cylinder.bore=30mm:80mm"], samples=8, workers=1)


@pytest.mark.parametrize("name", [f"S{i}" for i in range(1, 10)])
def test_toml_writer_round_trips_every_preset(name: str) -> None:
    doc = read_document(preset_path(name))
    text = dumps(doc, "a header\nof two lines")
    assert text.startswith("# a header\n# of two lines\n")
    assert tomllib.loads(text) == doc
