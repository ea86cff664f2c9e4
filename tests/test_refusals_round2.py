"""One-line refusals, second round (issue 23, items 4 and 5): design counts checked before
any design is built, and bad values or outputs refused in one line instead of a traceback.

Every test runs the command in this process (``pneumo.cli.main``) and checks a one-line
refusal with exit code 2 and no output written.
"""

from __future__ import annotations

import os
import stat
import time
from pathlib import Path

import pytest

from pneumo.cli import main

ROOT = Path(__file__).resolve().parents[1]
PID = str(ROOT / "examples" / "control" / "position_pid.toml")
SERVO = str(ROOT / "examples" / "control" / "position_servo.toml")


def refused(capsys: pytest.CaptureFixture[str], args: list[str], *words: str) -> str:
    """Run ``pneumo ARGS``; assert a one-line refusal (exit 2) saying each of ``words``."""
    try:
        code = main(args)
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    _, err = capsys.readouterr()
    assert code == 2, (code, err[-2000:])
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err[-2000:]
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


def quick(capsys: pytest.CaptureFixture[str], args: list[str], *words: str) -> str:
    """:func:`refused`, and in well under the time building the designs would take."""
    started = time.perf_counter()
    line = refused(capsys, args, *words)
    assert time.perf_counter() - started < 20.0, line
    return line


# ---------------------------------------------------------------- item 4: design counts


def test_the_design_limit_is_a_million_and_documented() -> None:
    from pneumo.budget import MAX_DESIGNS

    assert MAX_DESIGNS == 1_000_000
    text = (ROOT / "docs" / "reliability.md").read_text()
    assert "--max-designs" in text and "1,000,000 designs" in text


def test_a_sweep_grid_beyond_the_limit_is_refused_before_it_is_built(capsys, tmp_path) -> None:
    from pneumo.budget import MAX_DESIGNS  # noqa: F401 - main has no limit: never run there

    out = str(tmp_path / "t.csv")
    quick(capsys, ["sweep", "S1", "--vary", "cylinder.bore=32mm:100mm:100000000", "-o", out],
          "--vary", "--max-designs = 1000000", "100000000")
    line = quick(capsys, ["sweep", "S1", "--vary", "cylinder.bore=32mm:100mm:1000", "--vary",
                          "load.mass=1:10:1001", "-o", out], "--max-designs", "1000 x 1001")
    assert "1001000" in line
    assert not os.listdir(tmp_path)


def test_sampled_sweeps_beyond_the_limit_are_refused(capsys, tmp_path) -> None:
    from pneumo.budget import MAX_DESIGNS  # noqa: F401

    out = str(tmp_path / "t.csv")
    quick(capsys, ["sweep", "S1", "--vary", "cylinder.bore=32mm:100mm", "--lhs",
                   "1000000000000", "-o", out], "--lhs = 1000000000000", "--max-designs")
    quick(capsys, ["sweep", "S1", "--vary", "cylinder.bore=32mm:100mm", "--random",
                   "100000000000", "-o", out], "--random = 100000000000", "--max-designs")
    assert not os.listdir(tmp_path)


def test_optimize_population_times_generations_is_bounded(capsys) -> None:
    from pneumo.budget import MAX_DESIGNS  # noqa: F401

    quick(capsys, ["optimize", "S1", "--vary", "cylinder.bore=32mm:100mm", "--minimize",
                   "air_nl", "--popsize", "100000000"], "--popsize = 100000000", "3100000000",
          "--max-designs")
    # 10 x 2 keys x (1 + 50000) generations
    quick(capsys, ["optimize", "S1", "--vary", "cylinder.bore=32mm:100mm", "--vary",
                   "load.mass=1:10", "--minimize", "air_nl", "--maxiter", "50000"],
          "--popsize = 10", "1000020", "--popsize or --maxiter")


def test_sensitivity_runs_are_bounded(capsys) -> None:
    from pneumo.budget import MAX_DESIGNS  # noqa: F401

    quick(capsys, ["sensitivity", "S1", "--vary", "cylinder.bore=32mm:100mm", "-n",
                   str(2**30)], "-n = 1073741824", "3221225472", "--max-designs")
    quick(capsys, ["sensitivity", "S1", "--method", "morris", "--vary",
                   "cylinder.bore=32mm:100mm", "-n", "600000"], "1200000", "--max-designs")


def test_tune_conditions_and_budget_are_bounded(capsys) -> None:
    from pneumo.budget import MAX_DESIGNS  # noqa: F401

    base = ["tune", SERVO, "--vary", "control.gains.kv=500:5000", "--minimize", "sse_mm"]
    quick(capsys, [*base, "--over", "load.mass=5:40:100000000"], "--over", "--max-designs")
    quick(capsys, [*base, "--over", "load.mass=5:40", "--over", "supply.p=5:8:3 bar abs",
                   "--grid", "1000000"], "--grid = 1000000", "1000000 x 3")
    quick(capsys, [*base, "--over", "load.mass=5:40", "--samples", "100000000"],
          "--samples = 100000000", "--max-designs")
    quick(capsys, [*base, "--over", "load.mass=5:40", "--budget", "100000000"],
          "--budget = 100000000", "--max-designs")


def test_max_designs_sets_the_limit(capsys, tmp_path) -> None:
    out = str(tmp_path / "t.csv")
    vary = ["--vary", "cylinder.bore=32mm,40mm,50mm"]
    refused(capsys, ["sweep", "S1", *vary, "-o", out, "--max-designs", "2", "-q"],
            "--max-designs = 2", "asks for 3")
    assert main(["sweep", "S1", *vary, "-o", out, "--max-designs", "3", "-q",
                 "--workers", "1"]) == 0
    assert len(Path(out).read_text().splitlines()) == 4
    refused(capsys, ["sweep", "S1", *vary, "-o", out, "--max-designs", "0"], "--max-designs")


def test_the_api_takes_the_limit_too() -> None:
    import pneumo
    from pneumo.errors import InputError

    with pytest.raises(InputError, match="max-designs = 1 "):
        pneumo.sweep("S1", ["cylinder.bore=32mm,40mm"], workers=1, max_designs=1)


# ---------------------------------------------------------------- item 5: values


@pytest.mark.parametrize("value", ['["cylinder"]', "{a = 1}"])
def test_a_component_type_that_is_a_list_or_a_table_is_refused(capsys, value) -> None:
    refused(capsys, ["run", "S1", "-q", "--set", f"components.cylinder.type={value}"],
            "--set", "components.cylinder.type", "one of source,")


@pytest.mark.parametrize("key", ["diameter", "length"])
def test_a_line_too_thin_or_too_short_to_hold_air_is_refused(capsys, key) -> None:
    refused(capsys, ["run", "paper", "-q", "--set", f"components.line_pipe.{key}=1e-320"],
            f"components.line_pipe.{key}", "at least 1e-06 (1 µm)")


@pytest.mark.parametrize(("key", "value", "floor"), [
    ("components.cylinder.dead_volume_A", "1e-300", "0.001 mm^3"),
    ("components.load.mass", "1e-300", "1 µg"),
    ("simulation.t_end", "1e-300", "1 ns"),
    ("ambient.T", "1e-300", "1 K"),
])
def test_positive_quantities_have_a_physical_floor(capsys, key, value, floor) -> None:
    refused(capsys, ["run", "S1", "-q", "--set", f"{key}={value}"], key, floor)


def test_a_controlled_run_shorter_than_one_scan_is_refused(capsys) -> None:
    """Found by the fuzz: t_end = 1e-320 (or 2 ns) on a control example recorded no
    sample at all and the figures failed with an IndexError."""
    refused(capsys, ["run", PID, "-q", "--set", "simulation.t_end=2e-9"], "simulation.t_end",
            "at least one controller scan")


# ---------------------------------------------------------------- item 5: outputs

LONG = "a" * 300


@pytest.mark.parametrize("args", [
    ["run", "S1", "-q", "--csv", LONG + ".csv"],
    ["run", "S1", "-q", "--metrics-json", LONG + ".json"],
    ["run", "S1", "-q", "--plot", LONG + ".png"],
    ["run", "S1", "-q", "--plot", LONG],
    ["run", "S1", "-q", "--csv", LONG + "/x.csv"],
    ["sweep", "S1", "--vary", "cylinder.bore=32mm,40mm", "-o", LONG + ".csv"],
    ["animate", "S1", "-o", LONG + ".gif"],
    ["export-controller", PID, "--target", "c", "-o", LONG],
    ["export-fmu", PID, "-o", LONG + ".fmu"],
    ["schematic", "S1", "-o", LONG + ".svg"],
], ids=["csv", "metrics-json", "plot", "plot-folder", "folder-in-path", "sweep", "animate",
        "export-controller", "export-fmu", "schematic"])
def test_an_output_name_too_long_is_refused_before_the_run(capsys, tmp_path, monkeypatch,
                                                           args) -> None:
    monkeypatch.chdir(tmp_path)
    refused(capsys, args, "at most", "bytes")
    assert not os.listdir(tmp_path)


def test_a_name_that_fits_only_without_its_temporary_file_is_refused(capsys, tmp_path,
                                                                     monkeypatch) -> None:
    """240 bytes is a valid name, but its temporary file ``.NAME.PID.XXXXXXXX.tmp`` is not:
    the run would have been lost at the rename; a sweep's journal needs 8 bytes more."""
    monkeypatch.chdir(tmp_path)
    refused(capsys, ["run", "S1", "-q", "--csv", "b" * 236 + ".csv"], "at most 233 bytes")
    refused(capsys, ["sweep", "S1", "--vary", "cylinder.bore=32mm,40mm", "-o",
                     "b" * 224 + ".csv"], "at most 225 bytes")
    assert not os.listdir(tmp_path)


@pytest.fixture
def places(tmp_path: Path) -> dict[str, str]:
    """Outputs no one can write: a folder under a regular file, one under /proc (root
    writes anywhere by the permission bits, but not there), a dangling link."""
    (tmp_path / "afile").write_text("")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    return {"under a file": str(tmp_path / "afile" / "sub"), "in /proc": "/proc/pneumo-sub",
            "dangling": str(tmp_path / "dangling"), "a file": str(tmp_path / "afile")}


FOLDER_COMMANDS = {"export-controller": ["export-controller", PID, "--target", "c", "-o"],
                   "soft-plc": ["soft-plc", PID, "-o"]}


@pytest.mark.parametrize("command", FOLDER_COMMANDS)
@pytest.mark.parametrize("where", ["under a file", "in /proc", "dangling", "a file"])
def test_a_folder_output_that_cannot_be_made_is_refused(capsys, places, command,
                                                        where) -> None:
    before = sorted(os.listdir(Path(places["a file"]).parent))
    line = refused(capsys, [*FOLDER_COMMANDS[command], places[where]], "-o")
    assert {"under a file": "is not a folder", "in /proc": "nothing can be created",
            "dangling": "symbolic link", "a file": "this is a file"}[where] in line
    assert sorted(os.listdir(Path(places["a file"]).parent)) == before


@pytest.mark.parametrize("command", FOLDER_COMMANDS)
def test_a_folder_output_this_user_may_not_write_is_refused(capsys, tmp_path, monkeypatch,
                                                            command) -> None:
    """The permission path (root passes every permission check, so the refusal of
    access(2) is simulated): an existing folder, and a new one in a read-only parent."""
    import pneumo.io.paths

    real = os.access

    def access(path: object, mode: int, **kw: object) -> bool:
        return False if mode & os.W_OK else real(path, mode, **kw)  # type: ignore[arg-type]

    (tmp_path / "out").mkdir()
    monkeypatch.setattr(pneumo.io.paths.os, "access", access)
    refused(capsys, [*FOLDER_COMMANDS[command], str(tmp_path / "out")], "-o",
            "a folder this user may write")
    refused(capsys, [*FOLDER_COMMANDS[command], str(tmp_path / "new")], "-o",
            "is not writable")
    assert sorted(os.listdir(tmp_path)) == ["out"] and not os.listdir(tmp_path / "out")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes through the permission bits")
def test_a_read_only_folder_is_refused_for_a_real_user(capsys, tmp_path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        refused(capsys, ["export-controller", PID, "--target", "c", "-o", str(ro)], "-o")
        refused(capsys, ["export-fmu", PID, "-o", str(ro / "x.fmu")], "-o")
    finally:
        ro.chmod(stat.S_IRWXU)


@pytest.mark.parametrize("where", ["in /proc", "dangling"])
def test_an_fmu_that_cannot_be_written_is_refused_before_it_is_built(capsys, places,
                                                                     where) -> None:
    pytest.importorskip("pythonfmu")
    folder = Path(places["a file"]).parent
    (folder / "dangling.fmu").symlink_to(folder / "nowhere.fmu")
    before = sorted(os.listdir(folder))
    refused(capsys, ["export-fmu", PID, "-o", places[where] + ".fmu"], "-o")
    assert sorted(os.listdir(folder)) == before


@pytest.mark.parametrize("command", FOLDER_COMMANDS)
def test_a_folder_output_cannot_be_standard_output(capsys, tmp_path, monkeypatch,
                                                   command) -> None:
    monkeypatch.chdir(tmp_path)
    refused(capsys, [*FOLDER_COMMANDS[command], "-"], "-o = '-'", "standard output")
    assert not os.listdir(tmp_path)


# ---------------------------------------------------------------- item 5: animate, report


def test_animate_takes_1_to_120_frames_per_second(capsys, tmp_path) -> None:
    for fps in ("1e-300", "0.5", "0", "121"):
        refused(capsys, ["animate", "S1", "--fps", fps, "-o", str(tmp_path / "a.gif")],
                "--fps", "from 1 to 120")
    assert not os.listdir(tmp_path)


def test_animate_help_and_its_check_say_1_to_120(capsys) -> None:
    from pneumo.cli import _parser
    from pneumo.teaching.animation import frame_times

    with pytest.raises(SystemExit):
        _parser().parse_args(["animate", "--help"])
    assert "1 to 120" in " ".join(capsys.readouterr().out.split())
    args = _parser().parse_args(["animate", "S1", "-o", "a.gif", "--fps", "1"])
    assert args.fps == 1.0
    assert frame_times(2.0, 1.0, 1.0).size == 2
    from pneumo.errors import InputError

    with pytest.raises(InputError, match="from 1 to 120"):
        frame_times(2.0, 0.5, 1.0)
    with pytest.raises(InputError, match="inf frames"):
        frame_times(2.0, 20.0, 1e-320)


def test_a_pdf_chromium_cannot_print_is_one_line_naming_what_to_install(
        capsys, tmp_path, monkeypatch) -> None:
    import pneumo.sizing.report as report

    fake = tmp_path / "bin" / "chromium"
    fake.parent.mkdir()
    fake.write_text("#!/bin/sh\necho 'ERROR: no usable sandbox! printing failed' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setattr(report, "chromium", lambda: str(fake))
    out = tmp_path / "out"
    out.mkdir()
    line = refused(capsys, ["report", "S1", "-o", str(out / "r.html"), "--pdf", "-q"],
                   "--pdf", "could not print", "install the Debian package 'chromium'")
    assert "printing failed" in line
    assert not os.listdir(out)  # neither the report nor half a PDF
    # a Chromium that cannot even be started
    fake.chmod(0o644)  # exec(2) refuses a file with no execute bit, root's too
    refused(capsys, ["report", "S1", "-o", str(out / "r.html"), "--pdf", "-q"],
            "--pdf", "could not be started")
    assert not os.listdir(out)
