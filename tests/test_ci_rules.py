"""CI's rules for skips (tests/conftest.py): under CI=true a skip for a tool .ci/run installs
fails the run, and every run lists its skips."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SAMPLE = '''
import pytest

def test_needs_ffmpeg():
    pytest.skip("MP4 needs ffmpeg: install the Debian package 'ffmpeg' (.ci/run does)")

def test_needs_proc():
    pytest.skip("needs /proc to find the worker processes")

def test_fine():
    assert True
'''

MODULE = '''
import pytest

pytest.skip("the browser tests need headless Chromium: install the Debian package "
            "'chromium'", allow_module_level=True)
'''


def _pytest(tmp_path: Path, ci: str | None, *options: str
            ) -> subprocess.CompletedProcess[str]:
    (tmp_path / ".ci").mkdir(exist_ok=True)
    shutil.copy(ROOT / ".ci" / "run", tmp_path / ".ci" / "run")
    tests = tmp_path / "tests"
    tests.mkdir(exist_ok=True)
    shutil.copy(ROOT / "tests" / "conftest.py", tests / "conftest.py")
    (tests / "test_sample.py").write_text(SAMPLE)
    (tests / "test_module.py").write_text(MODULE)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    if ci is not None:
        env["CI"] = ci
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider",
                           "--rootdir", str(tmp_path), *options, str(tests)], cwd=tmp_path,
                          env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("options", [(), ("-n", "2")], ids=["one-process", "xdist"])
def test_under_ci_a_skip_for_a_ci_tool_fails(tmp_path: Path, options: tuple[str, ...]) -> None:
    """In one process and on pytest-xdist's workers (the tests run there, the run is
    reported by the controller)."""
    proc = _pytest(tmp_path, "true", *options)
    assert proc.returncode == 1, proc.stdout[-3000:]
    assert "skipped for want of ffmpeg" in proc.stdout
    assert "skipped for want of chromium" in proc.stdout
    # a skip for something .ci/run does not provide stays a skip, and is listed
    assert "1 skipped:" in proc.stdout and "needs /proc" in proc.stdout


def test_outside_ci_skips_stay_skips_and_are_listed(tmp_path: Path) -> None:
    proc = _pytest(tmp_path, None)
    assert proc.returncode == 0, proc.stdout[-3000:]
    summary = proc.stdout[proc.stdout.index("skips"):]
    assert "3 skipped:" in summary
    for reason in ("ffmpeg", "needs /proc", "Chromium"):
        assert reason in summary


def test_ci_run_sets_ci_and_lists_its_packages() -> None:
    text = (ROOT / ".ci" / "run").read_text()
    assert 'export CI="${CI:-true}"' in text
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        from conftest import ci_packages
    finally:
        sys.path.pop(0)
    assert {"chromium", "ffmpeg", "gcc", "gcc-avr", "avr-libc", "simavr"} <= set(ci_packages())
