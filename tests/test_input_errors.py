"""Bad input on the command line: exit code 2, one line on stderr, no traceback, no output.

Every bad scenario is the built-in S1 with one edit of its text, written to a
temporary folder; the command runs in this process (``cli.main``: its exit code and
its standard error as the shell sees them), and a few of each kind run end to end as
``python -m pneumo`` in a subprocess, the exit code and the exact standard error what
a user sees.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from helpers import PACKAGE, PneumoCli, RunCli

S1_TEXT = (PACKAGE / "presets" / "S1.toml").read_text()
SCENARIO = "bad.toml"


def edited_s1(edits: list[tuple[str, str]]) -> str:
    """S1's text with each ``(old, new)`` replacement applied; ``old`` must occur once."""
    text = S1_TEXT
    for old, new in edits:
        assert text.count(old) == 1, f"{old!r} does not occur exactly once in S1.toml"
        text = text.replace(old, new)
    return text


def output_args(folder: Path) -> list[str]:
    """Every output option, pointing into ``folder``."""
    return ["--csv", str(folder / "out.csv"), "--plot", str(folder / "out.png"),
            "--metrics-json", str(folder / "out.json")]


def assert_rejected(proc: Any, fragments: list[str]) -> str:
    """Exit code 2, exactly one line on stderr holding every fragment, no traceback."""
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    line = lines[0]
    for fragment in fragments:
        assert fragment in line, f"{fragment!r} not in {line!r}"
    assert proc.stdout == "", proc.stdout
    return line


@dataclass
class Case:
    """One bad scenario: the edits to S1 and what the error line must name."""

    id: str
    edits: list[tuple[str, str]]
    fragments: list[str]
    overrides: list[str] = field(default_factory=list)
    marks: tuple[pytest.MarkDecorator, ...] = ()


def _case(*args: object, **kwargs: object) -> object:
    case = Case(*args, **kwargs)  # type: ignore[arg-type]
    return pytest.param(case, id=case.id, marks=case.marks)


CYL = "components.cylinder"
SWITCH = 'switch = [{ t = "0 s", position = "extend" }]'
TANK = ('type = "source"', 'type = "tank"\nV = "{}"')

FILE_CASES = [
    # dimensions: negative and zero
    _case("bore-negative", [('bore = "80 mm"', 'bore = "-80 mm"')],
          [f"{CYL}.bore", "-80 mm"]),
    _case("bore-zero", [('bore = "80 mm"', 'bore = "0 mm"')], [f"{CYL}.bore", "0 mm"]),
    _case("stroke-negative", [('stroke = "400 mm"', 'stroke = "-400 mm"')],
          [f"{CYL}.stroke", "-400 mm"]),
    _case("stroke-zero", [('stroke = "400 mm"', 'stroke = "0 m"')], [f"{CYL}.stroke", "0 m"]),
    _case("dead-volume-negative",
          [('dead_volume_A = "5.0e-5 m^3"', 'dead_volume_A = "-5.0e-5 m^3"')],
          [f"{CYL}.dead_volume_A", "-5.0e-5 m^3"]),
    _case("dead-volume-zero", [('dead_volume_B = "5.0e-5 m^3"', 'dead_volume_B = "0 L"')],
          [f"{CYL}.dead_volume_B", "0 L"]),
    # rod not smaller than bore
    _case("rod-equal-bore", [('rod = "36 mm"', 'rod = "80 mm"')],
          [CYL, "rod", "80 mm", "bore"]),
    _case("rod-above-bore", [('rod = "36 mm"', 'rod = "100 mm"')],
          [CYL, "rod", "100 mm", "bore"]),
    # critical pressure ratio outside 0..1
    _case("b-above-one", [("b = 0.3", "b = 1.2")], ["components.valve.flow.b", "1.2"]),
    _case("b-negative", [("b = 0.3", "b = -0.1")], ["components.valve.flow.b", "-0.1"]),
    # non-positive pressures
    _case("supply-pressure-negative", [('p = "7.0e5 Pa abs"', 'p = "-7 bar abs"')],
          ["components.supply.p", "-7 bar abs"]),
    _case("supply-pressure-zero", [('p = "7.0e5 Pa abs"', 'p = "0 bar abs"')],
          ["components.supply.p", "0 bar abs"]),
    _case("chamber-pressure-zero", [('pA0 = "1.0e5 Pa abs"', 'pA0 = "0 Pa abs"')],
          [f"{CYL}.pA0", "0 Pa abs"]),
    _case("gauge-pressure-below-vacuum", [('pB0 = "7.0e5 Pa abs"', 'pB0 = "-2 bar gauge"')],
          [f"{CYL}.pB0", "-2 bar gauge"]),
    _case("ambient-pressure-zero", [('\np = "1.0e5 Pa abs"', '\np = "0 Pa abs"')],
          ["ambient.p", "0 Pa abs"]),
    # non-positive volumes (a tank instead of the source)
    _case("tank-volume-zero", [(TANK[0], TANK[1].format("0 L"))],
          ["components.supply.V", "0 L"]),
    _case("tank-volume-negative", [(TANK[0], TANK[1].format("-2 L"))],
          ["components.supply.V", "-2 L"]),
    _case("mass-zero", [('mass = "5 kg"', 'mass = "0 kg"')],
          ["components.load.mass", "0 kg"]),
    # a pressure that does not say absolute or gauge
    _case("pressure-without-abs-or-gauge", [('p = "7.0e5 Pa abs"', 'p = "7 bar"')],
          ["components.supply.p", "7 bar", "abs", "gauge"]),
    # unknown keys
    _case("unknown-key-in-component", [('mass = "5 kg"', 'mass = "5 kg"\nmas = "5 kg"')],
          ["components.load.mas", "mass"]),
    _case("unknown-key-in-simulation", [('t_end = "1.0 s"', 't_end = "1.0 s"\nt_ned = "2 s"')],
          ["simulation.t_ned", "t_end"]),
    _case("unknown-section", [("[scenario]", "[scenery]\nname = 'x'\n\n[scenario]")],
          ["scenery", "components"]),
    # units
    _case("unknown-unit", [('bore = "80 mm"', 'bore = "80 mmm"')],
          [f"{CYL}.bore", "80 mmm"]),
    _case("unit-of-wrong-dimension", [('bore = "80 mm"', 'bore = "80 kg"')],
          [f"{CYL}.bore", "80 kg", "length"]),
    # component type
    _case("unknown-component-type", [('type = "valve_5_2"', 'type = "valve_9_9"')],
          ["components.valve.type", "valve_9_9", "valve_5_2"]),
    # circuit errors
    _case("unconnected-port",
          [('["valve.RA", "valve.RB", "exhaust"]', '["valve.RA", "exhaust"]')],
          ["circuit.connections", "valve.RB"]),
    _case("port-used-twice",
          [('["valve.B", "cylinder.B"]', '["valve.B", "cylinder.B", "valve.A"]')],
          ["circuit.connections", "valve.A"]),
    _case("unknown-component-in-connection",
          [('["supply", "valve.P"]', '["suply", "valve.P"]')],
          ["circuit.connections", "suply", "supply"]),
    _case("unknown-port", [('["valve.A", "cylinder.A"]', '["valve.A", "cylinder.C"]')],
          ["circuit.connections", "cylinder.C", "rod"]),
    _case("two-gas-volumes-joined",
          [('["supply", "valve.P"]', '["supply", "valve.P", "vent"]'),
           ("[components.exhaust]", '[components.vent]\ntype = "ambient"\n\n[components.exhaust]')],
          ["circuit.connections", "supply", "vent"]),
    _case("valve-ports-without-volume",
          [('["valve.RA", "valve.RB", "exhaust"]', '["valve.RA", "valve.RB"]'),
           ('[components.exhaust]\ntype = "ambient"\n', "")],
          ["circuit.connections", "valve.RA", "valve.RB"]),
    # schedules
    _case("schedule-unknown-position",
          [(SWITCH, 'switch = [{ t = "0 s", position = "extnd" }]')],
          ["schedule.valve", "extnd", "extend"]),
    _case("schedule-unknown-initial-position", [('initial = "retract"', 'initial = "middle"')],
          ["schedule.valve.initial", "middle", "retract"]),
    _case("switch-times-out-of-order",
          [(SWITCH, 'switch = [{ t = "0.5 s", position = "extend" }, '
                    '{ t = "0.2 s", position = "retract" }]')],
          ["schedule.valve.switch", "0.5", "0.2"]),
    # friction
    _case("static-below-coulomb", [('static = "40 N"', 'static = "30 N"')],
          ["components.load", "static", "30 N", "40 N"]),
    # the file itself
    _case("toml-syntax-error", [('bore = "80 mm"', 'bore = "80 mm')], ["TOML", "line"]),
]


@pytest.mark.parametrize("case", FILE_CASES)
def test_bad_scenario_file(case: Case, tmp_path: Path, run_cli: RunCli) -> None:
    path = tmp_path / SCENARIO
    path.write_text(edited_s1(case.edits))
    proc = run_cli(["run", str(path), *output_args(tmp_path)], tmp_path)
    assert_rejected(proc, [str(path), *case.fragments])
    assert sorted(os.listdir(tmp_path)) == [SCENARIO]


SET_CASES = [
    _case("set-without-equals", [], ["--set", "components.load.mass"],
          ["components.load.mass"]),
    _case("set-empty-key", [], ["--set", "=20"], ["=20"]),
    _case("set-empty-key-part", [], ["--set", "components..mass"], ["components..mass=20"]),
    _case("set-key-through-a-value", [], ["--set", "components.load.mass"],
          ["components.load.mass.kg=3"]),
    _case("set-negative-mass", [], ["--set", "components.load.mass", "-3"],
          ["components.load.mass=-3"]),
    _case("set-zero-bore", [], ["--set", f"{CYL}.bore", "0 mm"], [f"{CYL}.bore=0 mm"]),
    _case("set-unknown-unit", [], ["--set", f"{CYL}.bore", "80 mmm"], [f"{CYL}.bore=80 mmm"]),
    _case("set-pressure-without-abs-or-gauge", [], ["--set", "components.supply.p", "7 bar"],
          ["components.supply.p=7 bar"]),
    _case("set-b-above-one", [], ["--set", "components.valve.flow.b", "1.2"],
          ["components.valve.flow.b=1.2"]),
    _case("set-unknown-key", [], ["--set", "components.load.mas"], ["components.load.mas=3"]),
    _case("set-rod-above-bore", [], ["--set", CYL, "rod", "90 mm"], [f"{CYL}.rod=90 mm"]),
    _case("set-unknown-section", [], ["--set", "scenery"], ["scenery.name=x"]),
    _case("set-second-override-bad", [], ["--set", "components.load.mass", "-1"],
          ["components.load.force=10", "components.load.mass=-1"]),
    _case("set-bare-conductance-in-si", [], ["--set", "components.valve.flow.C", "dm^3/(s bar)"],
          ["components.valve.flow.C=4"]),
    _case("set-bare-bore-in-si", [], ["--set", f"{CYL}.bore", "'80 mm'"], [f"{CYL}.bore=80"]),
    _case("set-schedule-position", [], ["--set", "schedule.valve.initial", "centre", "extend"],
          ["schedule.valve.initial=centre"]),
]


@pytest.mark.parametrize("case", SET_CASES)
def test_bad_set_option(case: Case, tmp_path: Path, run_cli: RunCli) -> None:
    path = tmp_path / SCENARIO
    path.write_text(S1_TEXT)
    sets = [arg for item in case.overrides for arg in ("--set", item)]
    proc = run_cli(["run", str(path), *sets, *output_args(tmp_path)], tmp_path)
    line = assert_rejected(proc, case.fragments)
    if case.id == "set-rod-above-bore":
        # the file's bore and the --set rod clash: both are named
        assert f"{path} with --set {CYL}.rod" in line
    else:
        # the value came from --set, so the error is attributed to it and not to the file
        assert str(path) not in line
    assert sorted(os.listdir(tmp_path)) == [SCENARIO]


def test_missing_file(tmp_path: Path, run_cli: RunCli) -> None:
    missing = tmp_path / "nowhere.toml"
    proc = run_cli(["run", str(missing), *output_args(tmp_path)], tmp_path)
    assert_rejected(proc, [str(missing)])
    assert os.listdir(tmp_path) == []


def test_unknown_preset_name(tmp_path: Path, run_cli: RunCli) -> None:
    proc = run_cli(["run", "S99", *output_args(tmp_path)], tmp_path)
    assert_rejected(proc, ["S99", "S1"])
    assert os.listdir(tmp_path) == []


def test_folder_as_scenario_file(tmp_path: Path, run_cli: RunCli) -> None:
    folder = tmp_path / "scenarios"
    folder.mkdir()
    proc = run_cli(["run", str(folder)], tmp_path)
    assert_rejected(proc, [str(folder)])


def test_scenario_file_not_utf8(tmp_path: Path, run_cli: RunCli) -> None:
    path = tmp_path / SCENARIO
    path.write_bytes(S1_TEXT.encode().replace(b"80 mm", b"80 \xff\xfe"))
    proc = run_cli(["run", str(path)], tmp_path)
    assert_rejected(proc, [str(path)])


def test_file_error_not_blamed_on_unrelated_set(tmp_path: Path, run_cli: RunCli) -> None:
    path = tmp_path / SCENARIO
    path.write_text(edited_s1([('static = "40 N"', 'static = "30 N"')]))
    proc = run_cli(["run", str(path), "--set", "components.load.mass=6"], tmp_path)
    line = assert_rejected(proc, ["components.load", "static", "30 N"])
    # the file is named; the --set inside the same component is mentioned, not blamed
    assert f"{path} with --set components.load.mass:" in line
    assert not line.startswith("pneumo: error: --set:")


OUTPUT_NAMES = {"--csv": "out.csv", "--plot": "out.png", "--metrics-json": "out.json"}


@pytest.mark.parametrize("option", list(OUTPUT_NAMES))
def test_output_folder_missing(option: str, tmp_path: Path, run_cli: RunCli) -> None:
    path = tmp_path / SCENARIO
    path.write_text(S1_TEXT)
    target = tmp_path / "no-such-folder" / OUTPUT_NAMES[option]
    others = [arg for opt, name in OUTPUT_NAMES.items() if opt != option
              for arg in (opt, str(tmp_path / name))]
    proc = run_cli(["run", str(path), *others, option, str(target)], tmp_path)
    assert_rejected(proc, [option, str(target)])
    assert sorted(os.listdir(tmp_path)) == [SCENARIO]


def test_output_folder_checked_before_simulation(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    from pneumo import cli, simulation

    def no_run(*args: object, **kwargs: object) -> None:
        raise AssertionError("the simulation ran although an output folder is missing")

    monkeypatch.setattr(simulation.Simulation, "run", no_run)
    target = tmp_path / "missing" / "out.csv"
    code = cli.main(["run", "S1", "--csv", str(target), "--plot", str(tmp_path / "out.png")])
    assert code == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "--csv" in err and str(target) in err
    assert os.listdir(tmp_path) == []


#: the refusals run end to end as well: ``python -m pneumo`` in a subprocess, as a user's
#: shell runs it (the exit code and the one line a user sees, no traceback)
END_TO_END = [
    ("file", "bore-negative"), ("file", "toml-syntax-error"), ("set", "set-negative-mass"),
]


@pytest.mark.parametrize(("kind", "case_id"), END_TO_END, ids=[c for _, c in END_TO_END])
def test_refused_end_to_end(kind: str, case_id: str, tmp_path: Path,
                            pneumo_cli: PneumoCli) -> None:
    cases = FILE_CASES if kind == "file" else SET_CASES
    case = next(c.values[0] for c in cases if c.id == case_id)  # type: ignore[attr-defined]
    path = tmp_path / SCENARIO
    path.write_text(edited_s1(case.edits))
    sets = [arg for item in case.overrides for arg in ("--set", item)]
    proc = pneumo_cli(["run", str(path), *sets, *output_args(tmp_path)], tmp_path)
    assert_rejected(proc, ([str(path)] if kind == "file" else []) + case.fragments)
    assert sorted(os.listdir(tmp_path)) == [SCENARIO]


def test_a_missing_file_is_refused_end_to_end(tmp_path: Path, pneumo_cli: PneumoCli) -> None:
    missing = tmp_path / "nowhere.toml"
    proc = pneumo_cli(["run", str(missing), *output_args(tmp_path)], tmp_path)
    assert_rejected(proc, [str(missing)])
    assert os.listdir(tmp_path) == []
