"""Reliability of the command line (issue 16): one-line errors, bounded work, outputs that
never clobber, no temporary files left, workers that die with their sweep, names and paths.

The commands run in this process (the ``run_cli`` fixture, ``cli.main``); those about
processes (signals, a killed sweep) and one refusal end to end run ``python -m pneumo``
in a subprocess."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import stat
import subprocess
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

import pytest

from helpers import RunCli
from pneumo.io.output import write_atomic

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PID = str(EXAMPLES / "control" / "position_pid.toml")


def _env() -> dict[str, str]:
    """A subprocess's environment: the installed pneumo, matplotlib without a display."""
    return dict(os.environ, MPLBACKEND="Agg")


def pneumo(args: list[str], cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """``python -m pneumo ARGS`` in ``cwd``, in a subprocess (the installed pneumo)."""
    return subprocess.run([sys.executable, "-m", "pneumo", *args], cwd=cwd, env=_env(),
                          capture_output=True, text=True, timeout=timeout)


def refused(proc: Any, *words: str) -> str:
    """Assert a one-line refusal (exit 2, no traceback) that says each of ``words``."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert lines[0].startswith("pneumo"), lines[0]
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


# ------------------------------------------------------------------ item 1: tracebacks
def test_a_deeply_nested_file_is_refused_in_one_line(tmp_path: Path, run_cli: RunCli) -> None:
    """In this process, and the deepest end to end (a fresh interpreter's stack)."""
    for depth, text in ((600, "a = " + "[" * 600 + "]" * 600 + "\n"),
                        (300, "a = " + "[" * 300 + "]" * 300 + "\n"),
                        (200, "[" + ".".join(["a"] * 200) + "]\nx = 1\n")):
        (tmp_path / f"deep{depth}.toml").write_text(text)
        refused(run_cli(["run", f"deep{depth}.toml"], tmp_path), f"deep{depth}.toml", "nested")
    refused(pneumo(["run", "deep600.toml"], tmp_path), "deep600.toml", "nested")


@pytest.mark.parametrize("item", [
    "scenario.x=" + "[" * 2000 + "]" * 2000,
    "scenario.x=" + "{a=" * 2000 + "1" + "}" * 2000,
    ".".join(["scenario"] * 2000) + "=1",
])
def test_a_deeply_nested_set_is_refused_in_one_line(
        tmp_path: Path, item: str, run_cli: RunCli) -> None:
    line = refused(run_cli(["run", "S1", "--set", item], tmp_path), "--set")
    assert len(line) < 400  # the value is shortened in the message


def test_a_negative_control_seed_is_refused(tmp_path: Path, run_cli: RunCli) -> None:
    refused(run_cli(["run", PID, "--set", "control.seed=-1"], tmp_path), "control.seed", "-1")


@pytest.mark.parametrize("setting, key", [
    ("simulation.t_end=2e9", "simulation.t_end"),
    ("simulation.t_end=1e5", "simulation.t_end"),
    ("simulation.max_steps=1e12", "simulation.max_steps"),
])
def test_work_beyond_the_bound_is_refused_before_the_run(tmp_path: Path, setting: str,
                                                         key: str, run_cli: RunCli) -> None:
    started = time.perf_counter()
    refused(run_cli(["run", PID, "--set", setting], tmp_path), key)
    assert time.perf_counter() - started < 30


def test_a_step_too_small_for_the_step_budget_is_refused_at_once(
        tmp_path: Path, run_cli: RunCli) -> None:
    proc = run_cli(["run", "S1", "--set", "simulation.t_end=20", "--set",
                   "simulation.max_step=1e-9", "--set", "simulation.max_steps=1e7"], tmp_path)
    refused(proc, "simulation.max_step", "max_steps")


def test_the_step_budget_covers_the_whole_run_not_each_piece() -> None:
    """A controlled run integrates one piece per scan; the budget is their sum."""
    import pneumo
    from pneumo.errors import SolverError

    sim = pneumo.load(PID, ["simulation.max_steps=2100"])  # 2000 scans, each >= 1 step
    with pytest.raises(SolverError, match=r"max_steps|maximum number of steps"):
        sim.run()
    assert pneumo.load(PID).run().info["solver"] == "fast"


def test_the_reference_solver_keeps_to_max_steps() -> None:
    import pneumo
    from pneumo.errors import SolverError

    sim = pneumo.load("S1", ["simulation.max_steps=110"])  # t_end / max_step is 100
    with pytest.raises(SolverError, match="maximum number of steps"):
        sim.run(solver="reference")


@pytest.mark.parametrize("option", ["--csv", "--metrics-json"])
def test_an_output_that_is_a_folder_is_refused_before_the_run(tmp_path: Path,
                                                              option: str, run_cli: RunCli) -> None:
    (tmp_path / "out").mkdir()
    other = "--metrics-json" if option == "--csv" else "--csv"
    proc = run_cli(["run", "S1", other, "first.out", option, "out"], tmp_path)
    refused(proc, option, "folder")
    assert sorted(os.listdir(tmp_path)) == ["out"]  # not the other output either


def test_an_output_in_a_missing_folder_is_refused_before_the_run(
        tmp_path: Path, run_cli: RunCli) -> None:
    proc = run_cli(["run", "S1", "--csv", "a.csv", "--metrics-json", "no/such/m.json"],
                  tmp_path)
    refused(proc, "--metrics-json", "does not exist")
    assert os.listdir(tmp_path) == []


def test_a_resume_journal_that_is_not_utf8_is_refused(tmp_path: Path, run_cli: RunCli) -> None:
    (tmp_path / "s.csv.journal").write_bytes(b"\xff\xfe\x00garbage\x80\n")
    proc = run_cli(["sweep", "S1", "--vary", "components.load.mass=1:5:2", "-o", "s.csv",
                   "--resume", "--workers", "1"], tmp_path)
    refused(proc, "--resume", "UTF-8")


# ------------------------------------------------------------------ item 2: special files
def test_stdout_for_dash() -> None:
    from pneumo.io import paths

    assert paths.output_kind("-") == paths.STREAM


def test_csv_dash_writes_to_standard_output(tmp_path: Path, run_cli: RunCli) -> None:
    proc = run_cli(["run", "S1", "--csv", "-"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("t [s],")
    assert os.listdir(tmp_path) == []


def test_two_outputs_to_standard_output_are_refused(tmp_path: Path, run_cli: RunCli) -> None:
    refused(run_cli(["run", "S1", "--csv", "-", "--metrics-json", "-"], tmp_path),
            "standard output")


def test_a_fifo_is_written_through_not_replaced(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    write_atomic(fifo, lambda fh: fh.write(b'{"x": 1}\n'))
    out, _ = reader.communicate(timeout=20)
    assert out == b'{"x": 1}\n'
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert os.listdir(tmp_path) == ["pipe"]


def _null_device(tmp_path: Path) -> Path:
    """A character device to write to that a failing test cannot harm.

    As root a regression would replace the system's /dev/null by a regular file (it
    did, once, while this test ran against the code before the fix): root gets a
    private null device (major 1, minor 3) in ``tmp_path`` instead.  Anyone else
    cannot replace /dev/null (its folder is not theirs), so /dev/null is safe to use.
    """
    if os.geteuid() != 0:
        return Path("/dev/null")
    device = tmp_path / "null"
    os.mknod(device, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    return device


def test_a_character_device_is_written_through_not_replaced(
        tmp_path: Path, run_cli: RunCli) -> None:
    device = _null_device(tmp_path)
    before = os.stat(device)
    assert stat.S_ISCHR(before.st_mode)
    proc = run_cli(["run", "S1", "--metrics-json", str(device)], tmp_path)
    assert proc.returncode == 0, proc.stderr
    after = os.stat(device)
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino
    assert [n for n in os.listdir(tmp_path) if n.endswith(".tmp")] == []


def test_a_symlink_is_followed_and_stays_a_link(tmp_path: Path, run_cli: RunCli) -> None:
    real = tmp_path / "data" / "m.json"
    real.parent.mkdir()
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    proc = run_cli(["run", "S1", "--metrics-json", "link.json", "-q"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert link.is_symlink()
    assert json.loads(real.read_text())["x_final"] > 0.3


def test_a_dangling_symlink_or_a_socket_is_refused(tmp_path: Path, run_cli: RunCli) -> None:
    import socket

    (tmp_path / "dangling.json").symlink_to(tmp_path / "nowhere" / "x.json")
    refused(run_cli(["run", "S1", "--metrics-json", "dangling.json"], tmp_path),
            "symbolic link")
    sock = socket.socket(socket.AF_UNIX)
    try:
        sock.bind(str(tmp_path / "sock"))
        refused(run_cli(["run", "S1", "--csv", "sock"], tmp_path), "socket")
    finally:
        sock.close()


# ------------------------------------------------------------------ item 3: temporary files
def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_stale_temporary_files_of_a_killed_run_are_removed(tmp_path: Path, run_cli: RunCli) -> None:
    dead = _dead_pid()
    stale = tmp_path / f".m.json.{dead}.abcd1234.tmp"
    stale.write_bytes(b"x" * 1000)
    other = tmp_path / f".other.json.{dead}.abcd1234.tmp"  # another output's: kept
    other.write_bytes(b"x")
    alive = tmp_path / f".m.json.{os.getppid()}.abcd1234.tmp"  # a running process's: kept
    alive.write_bytes(b"x")
    proc = run_cli(["run", "S1", "--metrics-json", "m.json", "-q"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert sorted(os.listdir(tmp_path)) == sorted(["m.json", other.name, alive.name])


def test_sigkill_during_a_write_leaves_a_file_the_next_run_removes(
        tmp_path: Path, run_cli: RunCli) -> None:
    script = ("import os, signal\n"
              "from pneumo.io.output import write_atomic\n"
              "def write(fh):\n"
              "    fh.write(b'x' * 100000); fh.flush(); os.kill(os.getpid(), signal.SIGKILL)\n"
              "write_atomic('big.csv', write)\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=_env(),
                          timeout=60)
    assert proc.returncode == -signal.SIGKILL
    left = [n for n in os.listdir(tmp_path) if n.endswith(".tmp")]
    assert len(left) == 1 and left[0].startswith(".big.csv.")
    proc2 = run_cli(["run", "S1", "--csv", "big.csv", "-q"], tmp_path)
    assert proc2.returncode == 0, proc2.stderr
    assert os.listdir(tmp_path) == ["big.csv"]


def test_sigterm_during_a_run_leaves_no_temporary_file(tmp_path: Path) -> None:
    script = ("import sys, time\n"
              "from pneumo import cli\n"
              "from pneumo.io import output\n"
              "def slow(fh):\n"
              "    fh.write(b'partial'); fh.flush(); print('writing', flush=True); "
              "time.sleep(60)\n"
              "output.write_csv = lambda result, path: output.write_atomic(path, slow)\n"
              "sys.exit(cli.main(['run', 'S1', '--csv', 'out.csv', '-q']))\n")
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=tmp_path, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "writing"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "terminated" in err and "Traceback" not in err
    assert os.listdir(tmp_path) == []


# ------------------------------------------------------------------ item 4: sweep workers
def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True,
                         text=True).stdout
    return [int(x) for x in out.split()]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_sweep_workers_exit_when_the_main_process_is_killed(tmp_path: Path) -> None:
    workers: list[int] = []
    proc = subprocess.Popen([sys.executable, "-m", "pneumo", "sweep", "S1", "--vary",
                             "components.load.mass=1:40:400", "-o", "s.csv", "--workers", "2",
                             "--quiet"], cwd=tmp_path, env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and len(workers) < 2:
            workers = [c for c in _children(proc.pid) if _alive(c)]
            time.sleep(0.2)
        assert len(workers) >= 2, "the sweep started no workers"
        time.sleep(1.0)
        proc.kill()
        proc.wait(timeout=10)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.1)
        assert not any(_alive(w) for w in workers), "workers outlived their sweep"
    finally:
        if proc.poll() is None:
            proc.kill()
        for worker in workers:  # a failing run of this test leaves no orphans behind
            if _alive(worker):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(worker, signal.SIGKILL)


# ------------------------------------------------------------------ item 5: names and paths
def test_a_folder_named_like_a_preset_does_not_shadow_it(tmp_path: Path, run_cli: RunCli) -> None:
    (tmp_path / "paper").mkdir()
    (tmp_path / "S1").write_text("not toml [")
    for name in ("paper", "S1"):
        proc = run_cli(["run", name, "-q"], tmp_path)
        assert proc.returncode == 0, proc.stderr
    refused(run_cli(["run", "./paper"], tmp_path), "folder")


def test_a_name_that_is_no_preset_says_how_to_name_a_file(tmp_path: Path, run_cli: RunCli) -> None:
    (tmp_path / "mine").write_text("")
    refused(run_cli(["run", "mine"], tmp_path), "built-in", "./mine")


def test_names_and_paths_on_the_server_and_in_extends(tmp_path: Path) -> None:
    from pneumo.simulation import is_name, resolve
    from pneumo.teaching import jobs

    (tmp_path / "paper").mkdir()
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert jobs.schema("paper")["ok"]
        assert resolve("paper").name == "paper.toml"
    finally:
        os.chdir(cwd)
    assert not is_name("x.toml") and not is_name("dir/x") and is_name("S1")
    (tmp_path / "v.toml").write_text('[scenario]\nextends = "paper"\n')
    import pneumo

    assert pneumo.load(str(tmp_path / "v.toml")).run().metrics()["t_stroke_end"] is not None


# ------------------------------------------------------------------ item 6: the README
def test_the_readme_sweep_example_needs_only_the_readme_install() -> None:
    readme = (ROOT / "README.md").read_text()
    deps = " ".join(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
                    ["dependencies"]).lower()
    sweeps = [line for line in readme.splitlines() if line.startswith("pneumo sweep")]
    assert sweeps
    for line in sweeps:
        out = re.search(r"-o\s+(\S+)", line)
        assert out is not None, line
        if out.group(1).endswith(".parquet"):
            assert "pyarrow" in deps, f"README example needs pyarrow: {line}"
