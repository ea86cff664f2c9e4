"""``pneumo tune``: one set of gains for a range of conditions, its figures and its file.

A deliberately detuned ``position_bang_bang`` (kv 300 N s/m instead of 1500) on a
short 30 mm step, over the corners of 5 to 40 kg and 5 to 8 bar abs: the tuned
worst case must beat the scenario's own, the targets must be reported as they are,
and the file written must give the reported worst figure again, exactly.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

import pytest

from pneumo import cli
from pneumo.errors import SolverError
from pneumo.studies import runner
from pneumo.studies.runner import Worker
from pneumo.studies.sweep import load_study
from pneumo.studies.tomlout import set_in_table
from pneumo.studies.tune import Evaluation, Tuning, tune
from pneumo.studies.tune_report import summary, write_scenario

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "control" / "position_bang_bang.toml"
VARY = ["control.gains.kv=500:3000 N s/m"]
OVER = ["load.mass=5:40 kg", "supply.p=5:8 bar abs"]
TARGETS = ["overshoot_mm<=1"]
#: the start, and four generations of 5 sets of gains, over 4 conditions
BUDGET = 84


def _detuned(folder: Path) -> Path:
    text = EXAMPLE.read_text()
    text = text.replace('t_end = "2 s"', 't_end = "0.4 s"')
    text = text.replace('setpoint = [{ t = "0 s", value = "100 mm" }, { t = "1 s", value = '
                        '"300 mm" }]', 'setpoint = [{ t = "0 s", value = "80 mm" }]')
    assert 't_end = "0.4 s"' in text and '"80 mm" }]' in text
    text += "\n[control.gains]\n# deliberately detuned\nkv = 300\n"
    path = folder / "detuned.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _detuned(tmp_path_factory.mktemp("tune"))


@pytest.fixture(scope="module")
def tuned(scenario: Path) -> Tuning:
    return tune(scenario, VARY, OVER, minimize="sse_mm", targets=TARGETS, grid_n=2,
                budget=BUDGET, workers=1)


def test_tuning_improves_the_worst_case(tuned: Tuning) -> None:
    before, _ = tuned.before.worst("sse_mm")
    after, where = tuned.after.worst("sse_mm")
    assert len(tuned.conditions) == 4 and tuned.runs <= BUDGET
    assert [tuned.label(i) for i in range(4)] == [
        "load.mass=5 kg, supply.p=5 bar abs", "load.mass=5 kg, supply.p=8 bar abs",
        "load.mass=40 kg, supply.p=5 bar abs", "load.mass=40 kg, supply.p=8 bar abs"]
    assert after < before and math.isfinite(before)
    # the worst is the largest of the conditions, and the score of the best set
    figures = [row["sse_mm"] for row in tuned.after.rows]
    assert after == max(figures) == figures[where] == tuned.after.score
    assert all(ev.score >= tuned.after.score for ev in tuned.history)
    kv = tuned.values["control.gains.kv"]
    assert isinstance(kv, str) and kv.endswith(" N s/m")
    number = float(kv.split()[0])
    assert 500 <= number <= 3000 and float(f"{number:.4g}") == number


def test_targets_are_reported_as_they_are(tuned: Tuning) -> None:
    overshoot_before = max(row["overshoot_mm"] for row in tuned.before.rows)
    overshoot_after = max(row["overshoot_mm"] for row in tuned.after.rows)
    assert overshoot_before > 1 >= overshoot_after  # detuned, it overshoots
    assert tuned.feasible
    text = summary(tuned)
    assert "overshoot_mm<=1: met (before: missed)" in text
    assert "every target met in every condition" in text
    assert f"{tuned.runs} closed-loop runs" in text and "runs/s" in text


def test_a_target_out_of_reach_is_reported_missed(scenario: Path) -> None:
    t = tune(scenario, VARY, OVER[:1], minimize="sse_mm", targets=["rise_s<=1 ms"],
             grid_n=2, budget=26, workers=1)
    assert not t.feasible
    assert "rise_s<=1 ms: MISSED (before: missed)" in summary(t)
    # infeasible everywhere: the least violation wins, still a real set of gains
    rises = [row["rise_s"] for row in t.after.rows]
    assert max(rises) == min(max(r["rise_s"] for r in ev.rows) for ev in t.history)


def test_the_written_file_gives_the_reported_worst_figure(tuned: Tuning, scenario: Path,
                                                          tmp_path: Path) -> None:
    out = tmp_path / "tuned.toml"
    write_scenario(tuned, out)
    text = out.read_text()
    # the original file, comments and all, with the tuned gain and how it was found
    assert text.count("# >>> pneumo tune") == 1 and "# <<< pneumo tune" in text
    assert "# deliberately detuned" in text and "valve switching 5 ms" in text
    kv = tuned.values["control.gains.kv"]
    assert f'kv = "{kv}"' in text and "kv = 300\n" not in text
    assert "#   pneumo tune " in text and "--over 'load.mass=5:40 kg'" in text
    assert "--minimize sse_mm --target 'overshoot_mm<=1' --grid 2" in text
    assert f"sse_mm: {summary(tuned).split('sse_mm')[2].split()[0]}" in text
    doc = tomllib.loads(text)
    original = tomllib.loads(scenario.read_text())
    assert doc["control"]["gains"] == {"kv": kv}
    doc["control"].pop("gains")
    original["control"].pop("gains")
    assert doc == original
    worker = Worker(load_study(out))
    figures = [worker.metrics(point)["sse_mm"] for point in tuned.conditions]
    assert max(figures) == tuned.after.worst("sse_mm")[0]  # exactly: the runs are deterministic


def test_a_failed_run_counts_as_infinitely_bad(scenario: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    real = Worker.metrics

    def failing(self: Worker, values: dict[str, Any]) -> dict[str, float | None]:
        kv = values.get("control.gains.kv")
        if isinstance(kv, str) and float(kv.split()[0]) > 1000:
            raise SolverError("no convergence", 0.1)
        return real(self, values)

    monkeypatch.setattr(Worker, "metrics", failing)
    runner._WORKERS.clear()
    try:
        t = tune(scenario, VARY, OVER[:1], minimize="sse_mm", grid_n=2, budget=26, workers=1)
    finally:
        runner._WORKERS.clear()
    failed = [ev for ev in t.history if ev.failed]
    assert failed and all(math.isinf(ev.worst("sse_mm")[0]) for ev in failed)
    assert not t.after.failed
    kv = t.values["control.gains.kv"]
    assert isinstance(kv, int | float) or float(str(kv).split()[0]) <= 1000


def test_worst_case_of_the_rows() -> None:
    ev = Evaluation({}, [{"sse_mm": 0.1, "rise_s": 0.2, "error": ""},
                         {"sse_mm": 0.3, "rise_s": None, "error": ""},
                         {"sse_mm": 0.2, "rise_s": 0.1, "error": ""}])
    assert ev.worst("sse_mm") == (0.3, 1)
    assert ev.worst("sse_mm", ">=") == (0.1, 0)
    assert ev.worst("rise_s") == (math.inf, 1)  # never reached: infinitely bad
    assert ev.worst("rise_s", ">=") == (-math.inf, 1)
    ev.rows[2]["error"] = "solver failed"
    assert ev.failed == [2] and ev.worst("sse_mm") == (math.inf, 2)


def test_a_second_tuning_replaces_the_first_comment() -> None:
    text = "[control]\nscan = 0.001\n\n[control.sensors.position]\nnoise = 0.0\n"
    once = set_in_table(text, "control.gains", {"kv": 900.0}, "first", "pneumo tune")
    assert tomllib.loads(once)["control"]["gains"] == {"kv": 900.0}
    assert once.index("[control.gains]") < once.index("[control.sensors.position]")
    twice = set_in_table(once, "control.gains", {"kv": 1200.0, "kx": "30 1/s"}, "second",
                         "pneumo tune")
    assert "# first" not in twice and twice.count("# second") == 1
    assert tomllib.loads(twice)["control"]["gains"] == {"kv": 1200.0, "kx": "30 1/s"}


def _main(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = cli.main(args)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(("args", "words"), [
    (["--vary", "load.mass=5:40 kg"], "--vary = 'load.mass=5:40 kg': a gain of the controller"),
    (["--vary", "control.gains.kw=1:2"], "a gain of position_bang_bang: kx, a_brake, kv"),
    (["--vary", "control.gains.kv=5000:500"], "a range LO:HI with LO < HI"),
    (["--vary", "control.gains.kv=100:5000 mm"], "unit 'mm' is for a length"),
    (["--over", "load.mas=5:40"], "--over = 'load.mas=5:40': components.load.mas: unknown key"),
    (["--over", "control.gains.kv=1:2"], "control.gains.kv is tuned by --vary"),
    (["--minimize", "speed_error_pct"], "speed_error_pct is a figure of velocity set-points"),
    (["--target", "overshoot<=1"], "--target = 'overshoot': one of t_move"),
    (["--target", "overshoot_mm<1"], "METRIC<=VALUE or METRIC>=VALUE"),
    (["--budget", "10"], "--budget = 10: at least 26 runs"),
    (["--grid", "0"], "--grid: invalid count '0'"),
    (["-o", "tuned.txt"], "-o = 'tuned.txt': a file name ending in .toml"),
    (["--report", "report.txt"], "--report = 'report.txt': a file name ending in .md"),
])
def test_bad_input_is_one_line_exit_2_and_no_file(scenario: Path, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str],
                                                  monkeypatch: pytest.MonkeyPatch,
                                                  args: list[str], words: str) -> None:
    monkeypatch.chdir(tmp_path)
    base = {"--vary": VARY[0], "--over": OVER[0], "--minimize": "sse_mm", "--grid": "2",
            "--budget": "26", "-o": "tuned.toml", "--workers": "1"}
    given = dict(zip(args[::2], args[1::2], strict=True))
    argv = ["tune", str(scenario), "-q"]
    for key, value in {**base, **given}.items():
        argv += [key, value]
    try:
        code, _, err = _main(argv, capsys)
    except SystemExit as exc:  # argparse's own errors
        code, err = int(exc.code or 0), capsys.readouterr().err
    assert code == 2, err
    assert words in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_command_line_writes_the_file_and_the_report(scenario: Path, tuned: Tuning,
                                                     tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    out, report = tmp_path / "tuned.toml", tmp_path / "report.json"
    argv = ["tune", str(scenario), *(f"--vary={v}" for v in VARY),
            *(f"--over={v}" for v in OVER), "--minimize", "sse_mm", "--target", TARGETS[0],
            "--grid", "2", "--budget", str(BUDGET), "--workers", "2", "-o", str(out),
            "--report", str(report)]
    code, stdout, _ = _main(argv, capsys)
    assert code == 0
    assert "kv [N s/m]" in stdout and f"tuned scenario written to {out}" in stdout
    data = json.loads(report.read_text())
    # two worker processes find what one process found: the same runs, the same gains
    assert data["gains"][0]["value"] == tuned.values["control.gains.kv"]
    assert data["worst"]["after"] == tuned.after.worst("sse_mm")[0]
    assert data["targets"][0]["met_after"] and not data["targets"][0]["met_before"]
    assert data["conditions"][0]["condition"] == "load.mass=5 kg, supply.p=5 bar abs"
    assert data["runs"] == tuned.runs and data["command"].startswith("pneumo tune ")
    assert tomllib.loads(out.read_text())["control"]["gains"]["kv"] == data["gains"][0]["value"]


def test_ctrl_c_stops_cleanly(scenario: Path, tmp_path: Path, pneumo_env: dict[str, str]) -> None:
    out = tmp_path / "tuned.toml"
    proc = subprocess.Popen(
        [sys.executable, "-m", "pneumo", "tune", str(scenario), f"--vary={VARY[0]}",
         f"--over={OVER[0]}", "--minimize", "sse_mm", "--budget", "100000", "--workers", "1",
         "-o", str(out)], env=pneumo_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    assert proc.stderr is not None
    deadline = time.monotonic() + 120
    line = ""
    while "generation" not in line and time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line and proc.poll() is not None:
            pytest.fail("tune ended before it was interrupted")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "tune: interrupted after" in err and "nothing written" in err
    assert "Traceback" not in err
    assert not out.exists()


def test_conditions_grid_corners_lists_and_seeded_samples(scenario: Path) -> None:
    from pneumo.studies.space import parse_space
    from pneumo.studies.tune import _conditions

    doc = load_study(scenario).document
    over = parse_space(["load.mass=5:40 kg", "supply.p=5,8 bar abs"], doc, "--over",
                       need_n=False)
    points, design = _conditions(over, 3, None, 0)
    assert design == "3x2 grid"
    assert [p["components.load.mass"] for p in points[::2]] == ["5 kg", "22.5 kg", "40 kg"]
    assert {p["components.supply.p"] for p in points} == {"5 bar abs", "8 bar abs"}
    sampled, design = _conditions(over, 3, 4, 7)
    assert design == "4 Latin hypercube samples (seed 7)"
    assert sampled == _conditions(over, 3, 4, 7)[0] != _conditions(over, 3, 4, 8)[0]
    for p in sampled:  # inside the range, four digits, the list's own values
        number = float(str(p["components.load.mass"]).split()[0])
        assert 5 <= number <= 40 and float(f"{number:.4g}") == number
        assert p["components.supply.p"] in ("5 bar abs", "8 bar abs")


def test_help_names_every_option(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["tune", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for option in ("--vary", "--over", "--minimize", "--target", "--grid", "--samples",
                   "--seed", "--budget", "--popsize", "--workers", "--dask", "--set", "-o",
                   "--report", "worst"):
        assert option in text, option
