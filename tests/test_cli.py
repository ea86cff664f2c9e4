"""The ``pneumo`` command line: help, presets, run and its output options, atomic writes."""

from __future__ import annotations

import csv
import json
import math
import os
import tomllib
from pathlib import Path

import pytest

from helpers import PACKAGE, PneumoCli, RunCli
from pneumo import cli
from pneumo.io import output

PRESETS = [f"S{i}" for i in range(1, 10)] + ["paper"]
METRIC_KEYS = ("t_move", "t_stroke_end", "v_max", "x_final", "pA_final", "pB_final",
               "TA_final", "TB_final", "p_tank_final", "T_tank_final")
SUMMARY_KEYS = ("t_move", "t_stroke_end", "v_max", "x_final", "pA_final", "pB_final")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def metrics_of(args: list[str], capsys: pytest.CaptureFixture[str]) -> dict[str, float | None]:
    """Run ``pneumo run ARGS --metrics-json -`` in-process and parse its standard output."""
    capsys.readouterr()
    assert cli.main(["run", *args, "--metrics-json", "-"]) == 0
    out = capsys.readouterr().out
    return json.loads(out)


def test_help(tmp_path: Path, run_cli: RunCli) -> None:
    proc = run_cli(["--help"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage: pneumo")
    for word in ("run", "presets", "--version"):
        assert word in proc.stdout
    assert proc.stderr == ""


def test_run_help(tmp_path: Path, run_cli: RunCli) -> None:
    proc = run_cli(["run", "--help"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage: pneumo run")
    for option in ("FILE", "--set", "--metrics-json", "--csv", "--plot", "--solver"):
        assert option in proc.stdout
    assert os.listdir(tmp_path) == []


def test_presets_lists_every_builtin_with_its_description(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["presets"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == PRESETS
    for name, line in zip(PRESETS, lines, strict=True):
        doc = tomllib.loads((PACKAGE / "presets" / f"{name}.toml").read_text())
        description = doc["scenario"]["description"]
        assert description
        assert line.split(maxsplit=1)[1] == description


def test_run_s1_prints_summary(tmp_path: Path, pneumo_cli: PneumoCli) -> None:
    """End to end: ``python -m pneumo run S1`` in a subprocess, as a user's shell runs it."""
    proc = pneumo_cli(["run", "S1"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stdout.startswith("S1")
    for key in SUMMARY_KEYS:
        assert key in proc.stdout
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize(("name", "has_tank"), [("S1", False), ("S3", True)])
def test_metrics_json_to_stdout(name: str, has_tank: bool,
                                capsys: pytest.CaptureFixture[str]) -> None:
    metrics = metrics_of([name], capsys)
    assert isinstance(metrics, dict)
    for key in METRIC_KEYS:
        assert key in metrics
    tank = ("p_tank_final", "T_tank_final")
    for key in METRIC_KEYS:
        if key in tank and not has_tank:
            assert metrics[key] is None, key
        else:
            value = metrics[key]
            assert isinstance(value, float) and math.isfinite(value), (key, value)
    assert metrics["x_final"] == pytest.approx(0.4)


def test_csv_has_every_signal_with_units(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    import pneumo

    target = tmp_path / "s1.csv"
    assert cli.main(["run", "S1", "-q", "--csv", str(target)]) == 0
    assert capsys.readouterr().out == ""
    with open(target, newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    result = pneumo.load("S1").run()
    assert header[0] == "t [s]"
    assert header == ["t [s]"] + [f"{n} [{result.unit(n)}]" for n in result.names]
    for column in header:
        name, _, unit = column.partition(" [")
        assert name and unit.endswith("]") and len(unit) > 1, column
    assert len(body) == len(result.t)
    values = [[float(v) for v in row] for row in body]
    assert all(len(row) == len(header) for row in values)
    assert all(math.isfinite(v) for row in values for v in row)
    times = [row[0] for row in values]
    assert times == sorted(times) and times[0] == 0.0
    assert times[-1] == pytest.approx(1.0)
    assert sorted(os.listdir(tmp_path)) == ["s1.csv"]


def test_plot_writes_png(tmp_path: Path) -> None:
    target = tmp_path / "x.png"
    assert cli.main(["run", "S1", "-q", "--plot", str(target)]) == 0
    data = target.read_bytes()
    assert data.startswith(PNG_MAGIC)
    assert len(data) > 10_000
    assert sorted(os.listdir(tmp_path)) == ["x.png"]


def test_metrics_json_file_and_summary(tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "m.json"
    assert cli.main(["run", "S1", "--metrics-json", str(target)]) == 0
    out = capsys.readouterr().out
    assert "t_stroke_end" in out
    assert json.loads(target.read_text()) == metrics_of(["S1"], capsys)


def test_set_mass_slows_the_stroke(capsys: pytest.CaptureFixture[str]) -> None:
    base = metrics_of(["S1"], capsys)
    heavy = metrics_of(["S1", "--set", "components.load.mass=20"], capsys)
    assert base["t_stroke_end"] is not None and heavy["t_stroke_end"] is not None
    assert heavy["t_stroke_end"] > base["t_stroke_end"]
    assert heavy["v_max"] < base["v_max"]


def test_set_with_unit_string(capsys: pytest.CaptureFixture[str]) -> None:
    base = metrics_of(["S1"], capsys)
    small = metrics_of(["S1", "--set", "components.cylinder.bore=63 mm"], capsys)
    quoted = metrics_of(["S1", "--set", 'components.cylinder.bore="63 mm"'], capsys)
    assert small == quoted
    assert small["t_stroke_end"] != base["t_stroke_end"]


def test_solver_reference(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "ref.json"
    assert cli.main(["run", "S1", "--solver", "reference", "--metrics-json", str(target)]) == 0
    assert "solver reference" in capsys.readouterr().out
    ref = json.loads(target.read_text())
    fast = metrics_of(["S1"], capsys)
    for key in ("t_move", "t_stroke_end", "v_max", "x_final", "pA_final", "TA_final"):
        assert ref[key] == pytest.approx(fast[key], rel=1e-3), key


def test_plot_with_wrong_suffix_refused(tmp_path: Path, run_cli: RunCli) -> None:
    proc = run_cli(["run", "S1", "--plot", "x.txt"], tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "--plot" in lines[0] and "x.txt" in lines[0]
    assert ".png" in lines[0]
    assert proc.stdout == ""
    assert os.listdir(tmp_path) == []


class HalfwayError(Exception):
    """Raised by a writer in the middle of its output."""


def _failing_writer(exc: BaseException):  # type: ignore[no-untyped-def]
    def write(fh) -> None:  # type: ignore[no-untyped-def]
        fh.write(b"t [s],x [m]\n0.0,0.0\n")
        fh.flush()
        raise exc

    return write


@pytest.mark.parametrize("exc", [HalfwayError("disk full"), KeyboardInterrupt()],
                         ids=["error", "interrupt"])
def test_failed_write_leaves_no_file(exc: BaseException, tmp_path: Path) -> None:
    target = tmp_path / "out.csv"
    with pytest.raises(type(exc)):
        output.write_atomic(target, _failing_writer(exc))
    assert not target.exists()
    assert os.listdir(tmp_path) == []


def test_failed_write_keeps_previous_file(tmp_path: Path) -> None:
    target = tmp_path / "out.csv"
    target.write_bytes(b"old\n")
    with pytest.raises(HalfwayError):
        output.write_atomic(target, _failing_writer(HalfwayError()))
    assert target.read_bytes() == b"old\n"
    assert os.listdir(tmp_path) == ["out.csv"]


def test_write_atomic_success(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    output.write_atomic(target, lambda fh: fh.write(b"complete\n"))
    assert target.read_bytes() == b"complete\n"
    assert os.listdir(tmp_path) == ["out.txt"]


def test_circuit_without_cylinder_summarises_and_plots(tmp_path: Path,
                                                       run_cli: RunCli) -> None:
    """A tank blowdown has no piston: the summary shows the tank only, the plot one axis."""
    example = Path(__file__).parents[1] / "examples" / "basics" / "tank_blowdown.toml"
    png = tmp_path / "blowdown.png"
    proc = run_cli(["run", str(example), "--plot", str(png)], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "p_tank_final" in proc.stdout and "t_move" not in proc.stdout
    assert png.read_bytes()[:8] == PNG_MAGIC


def test_output_files_get_the_usual_permissions(tmp_path: Path) -> None:
    """Atomic writes go through a private temporary file; the result is not left private."""
    target = tmp_path / "out.bin"
    output.write_atomic(target, lambda fh: fh.write(b"data"))
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask
