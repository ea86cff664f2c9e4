"""Nothing lost: a sweep killed midway keeps its journaled rows and --resume finishes it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import pneumo
from pneumo.errors import InputError
from pneumo.studies import store

VARY = ["cylinder.bore=50mm:100mm:40", "supply.p=3:8:25 bar gauge"]  # 1000 designs
N = 1000


def _start(out: Path, workers: int = 1) -> subprocess.Popen[str]:
    env = dict(os.environ)
    args = [sys.executable, "-m", "pneumo", "sweep", "S1", *(f"--vary={v}" for v in VARY),
            "--workers", str(workers), "-o", str(out)]
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _journal_rows(path: Path) -> int:
    try:
        return max(0, path.read_text().count("\n") - 1)
    except FileNotFoundError:
        return 0


def _wait_for_rows(proc: subprocess.Popen[str], journal: Path, rows: int) -> int:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        n = _journal_rows(journal)
        if n >= rows:
            return n
        if proc.poll() is not None:
            pytest.fail(f"sweep ended before it was interrupted: {proc.stderr.read()}")
        time.sleep(0.05)
    proc.kill()
    pytest.fail("the sweep journaled too few rows in two minutes")


@pytest.fixture(scope="module")
def fresh() -> object:
    return pneumo.sweep("S1", VARY, workers=1)


def _children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(p) for p in path.read_text().split()] if path.exists() else []


@pytest.mark.parametrize("how", ["kill", "interrupt", "worker"])
def test_killed_sweep_resumes_with_every_row_exactly_once(tmp_path: Path, fresh, how: str
                                                          ) -> None:
    if how == "worker" and not Path("/proc/self/task").exists():
        pytest.skip("needs /proc to find the worker processes")
    out = tmp_path / "sweep.parquet"
    journal = store.journal_path(out)
    proc = _start(out, workers=2 if how == "worker" else 1)
    _wait_for_rows(proc, journal, 100)
    if how == "kill":
        proc.send_signal(signal.SIGKILL)
    elif how == "interrupt":
        proc.send_signal(signal.SIGINT)
    else:  # one worker process of the sweep dies
        workers = _children(proc.pid)
        assert workers, "no worker process found"
        os.kill(workers[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    if how == "interrupt":
        assert proc.returncode == 130
        assert "--resume" in err and "rows kept in" in err
    elif how == "worker":
        assert proc.returncode == 3, err
        assert "a worker process died" in err and "--resume" in err
        assert "Traceback" not in err
    else:
        assert proc.returncode == -signal.SIGKILL
    assert not out.exists()  # no half-written table
    kept = _journal_rows(journal)
    assert 100 <= kept < N
    lines = journal.read_text().splitlines()
    kept_rows = [json.loads(line) for line in lines[1:]]
    kept_index = [r["design"] for r in kept_rows]

    ran: list[int] = []

    def recording_map(func, chunks):  # a map-like callable that notes what it runs
        for chunk in chunks:
            ran.extend(index for index, _ in chunk)
            yield func(chunk)

    df = pneumo.sweep("S1", VARY, workers=recording_map, out=out, resume=True)
    assert list(df["design"]) == list(range(N))
    assert df.equals(fresh)
    assert store.read_table(out).equals(fresh)
    assert not journal.exists()
    # only what was missing ran, and every design is in exactly once
    assert len(set(kept_index)) == len(kept_index)
    assert not set(ran) & set(kept_index)
    assert sorted(ran + kept_index) == list(range(N))


def test_a_cut_short_last_line_is_dropped_and_rerun(tmp_path: Path, fresh) -> None:
    out = tmp_path / "s.csv"
    small = ["cylinder.bore=50mm:100mm:4"]
    whole = pneumo.sweep("S1", small, workers=1, out=out)
    journal = store.journal_path(out)
    # simulate an interrupted sweep: the journal of the same study with 2 rows, one cut short
    j = store.Journal(journal, _study_id(small))
    j.open(resume=False)
    # row 0 as journaled carries a mark no run makes: the resumed table must keep it (the
    # journal is read, not rerun), and rerun row 1, whose line was cut short
    marked = next(c for c in whole.columns if c not in ("design", "components.cylinder.bore")
                  and whole[c].dtype.kind == "f")
    row = {k: whole[k][0] for k in whole.columns if k not in (
        "design", "components.cylinder.bore")}
    row[marked] = -12345.0
    j.append([{"design": 0, **row}])
    j.close()
    with open(journal, "a") as fh:
        fh.write('{"design": 1, "t_mo')
    out.unlink()
    again = pneumo.sweep("S1", small, workers=1, out=out, resume=True)
    assert again[marked][0] == -12345.0
    expected = whole.copy()
    expected.loc[0, marked] = -12345.0
    assert again.equals(expected)


def _study_id(vary: list[str]) -> str:
    from pneumo.studies.space import build_design, parse_space
    from pneumo.studies.sweep import _attrs, load_study

    study = load_study("S1")
    variables = parse_space(vary, study.document)
    points, _ = build_design(variables)
    return store.fingerprint([study.token, _attrs(study, variables, "grid", None, 0), points])


def test_a_journal_left_behind_needs_resume_and_must_be_the_same_sweep(tmp_path: Path) -> None:
    out = tmp_path / "s.parquet"
    journal = store.journal_path(out)
    journal.write_text(json.dumps({"pneumo-sweep-journal": "another"}) + "\n")
    with pytest.raises(InputError, match="--resume to continue"):
        pneumo.sweep("S1", ["cylinder.bore=50,60 mm"], workers=1, out=out)
    with pytest.raises(InputError, match="of another sweep"):
        pneumo.sweep("S1", ["cylinder.bore=50,60 mm"], workers=1, out=out, resume=True)
    assert not out.exists()
