"""``pneumo sweep`` on the command line: bad input, progress on a terminal or a pipe, plots."""

from __future__ import annotations

import os
import pty
import select
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import RunCli
from pneumo import cli

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
GRID = ["--vary", "cylinder.bore=50mm:100mm:5", "--vary", "supply.p=4,6 bar gauge"]


def _env() -> dict[str, str]:
    """A subprocess's environment: the installed pneumo, matplotlib without a display."""
    return dict(os.environ, MPLBACKEND="Agg")


@pytest.mark.parametrize(("args", "words"), [
    (["--vary", "cylinder.bore=50mm:100mm:0"], "--vary = 'cylinder.bore=50mm:100mm:0': N"),
    (["--vary", "cylinder.bore=a:b:3"], "START must be a number"),
    (["--vary", "cylinder.borre=1,2 mm"], "unknown key (did you mean 'bore'?); allowed keys:"),
    (["--vary", "cylinder.bore=50mm:100mm"], "give N"),
    (["--vary", "cylinder.bore=50,60 mm", "-o", "out.txt"], "-o = 'out.txt': a file name "
     "ending in .parquet or .csv"),
    (["--vary", "cylinder.bore=50,60 mm", "-o", "nowhere/out.csv"], "does not exist"),
    (["--vary", "cylinder.bore=50,60 mm", "--plot", "p.png", "--plot-metric", "speed"],
     "--plot-metric = 'speed': one of t_move"),
    (["--vary", "cylinder.bore=50,60 mm", "--plot", "p.jpg"], "ending in .png, .pdf or .svg"),
    (["--vary", "cylinder.bore=50,60 mm", "--plot", "p.png", "--plot-x", "load.mass"],
     "--plot-x = 'load.mass': one of the varied keys: cylinder.bore"),
    (["--vary", "cylinder.bore=50,60 mm", "--lhs", "0"], "--lhs: invalid count '0'"),
    (["--vary", "cylinder.bore=50,60 mm", "--set", "components.load.mass=-1"], "mass"),
])
def test_bad_input_is_one_line_exit_2_and_no_file(tmp_path: Path, args: list[str],
                                                  words: str, run_cli: RunCli) -> None:
    if "-o" not in args:
        args = [*args, "-o", "out.parquet"]
    proc = run_cli(["sweep", "S1", *args], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert words in proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert os.listdir(tmp_path) == []


def test_help_names_every_option(tmp_path: Path, run_cli: RunCli) -> None:
    proc = run_cli(["sweep", "--help"], tmp_path)
    assert proc.returncode == 0
    for option in ("--vary", "--lhs", "--random", "--seed", "--workers", "--dask", "--resume",
                   "--plot", "--set", "-o"):
        assert option in proc.stdout
    for command in ("optimize", "sensitivity"):
        assert run_cli([command, "--help"], tmp_path).returncode == 0


def test_piped_progress_is_a_few_plain_lines(tmp_path: Path, run_cli: RunCli) -> None:
    proc = run_cli(["sweep", "S1", *GRID, "--vary", "load.mass=5,10,20,40", "--workers", "1",
                    "-o", "s.csv"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "\r" not in proc.stderr and "\x1b" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert 1 <= len(lines) <= 11
    assert all(line.startswith("sweep: ") and "runs/s" in line for line in lines)
    assert lines[-1].startswith("sweep: 40/40 runs")
    assert proc.stdout.startswith("sweep: 40 designs, 0 failed")


def test_quiet_prints_nothing(tmp_path: Path, run_cli: RunCli) -> None:
    proc = run_cli(["sweep", "S1", *GRID, "--workers", "1", "-o", "s.csv", "-q"], tmp_path)
    assert proc.returncode == 0
    assert proc.stderr == "" and proc.stdout == ""


def test_terminal_progress_is_a_bar_redrawn_in_place(tmp_path: Path) -> None:
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "pneumo", "sweep", "S1", *GRID,
                             "--workers", "1", "-o", "s.parquet"], cwd=tmp_path, env=_env(),
                            stdin=slave, stdout=slave, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        ready, _, _ = select.select([master], [], [], 120)
        if not ready:
            proc.kill()
            pytest.fail("no output from the sweep on the terminal")
        try:
            data = os.read(master, 4096)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    assert proc.wait(timeout=60) == 0
    text = b"".join(chunks).decode()
    assert "\r[" in text and "#" in text
    assert "10/10 runs" in text and "runs/s" in text and "left" in text
    assert "sweep: 10 designs, 0 failed" in text
    assert (tmp_path / "s.parquet").is_file()


def test_plots_lines_and_heat_map(tmp_path: Path) -> None:
    heat = tmp_path / "heat.png"
    lines = tmp_path / "lines.svg"
    assert cli.main(["sweep", "S1", *GRID, "--workers", "1", "-o", str(tmp_path / "a.parquet"),
                     "--plot", str(heat), "-q"]) == 0
    assert heat.read_bytes().startswith(PNG_MAGIC)
    assert cli.main(["sweep", "S1", *GRID, "--workers", "1", "-o", str(tmp_path / "b.csv"),
                     "--plot", str(lines), "--plot-y", "none", "--plot-metric", "air_nl",
                     "-q"]) == 0
    svg = lines.read_text()
    assert "cylinder.bore [mm]" in svg and "l ANR" in svg and "supply.p [bar gauge]" in svg


def test_plot_axes_in_display_units() -> None:
    import pneumo
    from pneumo.studies.plotting import plot_sweep

    df = pneumo.sweep("S1", ["cylinder.bore=50mm:100mm:3", "supply.p=4,6 bar gauge"],
                      workers=1)
    fig = plot_sweep(df, "t_stroke_end")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "cylinder.bore [mm]"
    assert ax.get_ylabel() == "supply.p [bar gauge]"
    assert [t.get_text() for t in ax.get_xticklabels()] == ["50", "75", "100"]  # mm, not m
    assert [t.get_text() for t in ax.get_yticklabels()] == ["4", "6"]  # bar gauge, not Pa
    lines = plot_sweep(df, "t_stroke_end", y="none").axes[0]
    assert len(lines.get_lines()) == 2
    assert lines.get_ylabel() == "first end stop reached, either direction [ms]"
    assert max(lines.get_lines()[0].get_ydata()) > 100  # ms
