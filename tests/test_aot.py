"""The tests run the kernel compiled at install time, as a user does.

The tests import the installed pneumo (``pip install ".[test]"``, or ``pip install -e
".[test]"`` in a checkout, which builds the kernel in place): its solver kernel and
compiled closed loop come from the extension module ``pneumo.solvers._kernel_aot``
that ``setup.py`` builds.  When that build failed, or the kernel's sources changed
since it ran, numba compiles the kernel on first use instead (minutes, then cached)
and every test would measure that path: the first test here says so and fails.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import pneumo
from helpers import PACKAGE

CONTROL = Path(__file__).resolve().parents[1] / "examples" / "control"
STALE = (f"the pneumo the tests import ({PACKAGE}) runs numba's just-in-time kernel, not the "
         "one compiled at install: the install's build step failed (see pip's output of "
         "setup.py) or the kernel's sources changed since; install again (README: pip "
         "install -e \".[test]\" in a checkout)")


def test_the_ahead_of_time_kernel_is_the_one_in_use() -> None:
    from pneumo.solvers import fast

    assert not os.environ.get("PNEUMO_JIT"), "PNEUMO_JIT is set: the tests run numba's kernel"
    assert fast.kernel_kind() == "ahead-of-time", STALE
    from pneumo.solvers import _kernel_aot  # type: ignore[attr-defined]

    pneumo.load("S1").run()
    pneumo.load(CONTROL / "position_pid.toml", ['simulation.t_end="0.05 s"']).run()
    from pneumo.kernel_entries import ENTRIES

    for name in ("integrate", "signals", "closed_loop"):
        entry = ENTRIES[name]
        assert fast.compiled(name, entry.function, entry.signature) is getattr(
            _kernel_aot, name), (name, STALE)


PROBE = """
import json, sys
import pneumo
from pneumo.solvers import fast
out = {"kind": fast.kernel_kind(), "metrics": {}}
for name in ("S1", "S4", "S8", "paper"):
    out["metrics"][name] = pneumo.load(name).run().metrics()
out["numba_imported"] = "numba" in sys.modules
print(json.dumps(out))
"""


def test_a_fresh_process_runs_the_presets_without_numba(tmp_path: Path) -> None:
    """With machine code ready, a first run imports no numba at all (what makes a
    subprocess of the tests, and a user's first command, cost no compilation), and
    gives what the tests' own process gives."""
    env = {k: v for k, v in os.environ.items() if k != "PNEUMO_JIT"}
    proc = subprocess.run([sys.executable, "-c", PROBE], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    assert info["kind"] == "ahead-of-time", STALE
    assert info["numba_imported"] is False
    for name, theirs in info["metrics"].items():
        for key, value in pneumo.load(name).run().metrics().items():
            if value is None:
                assert theirs[key] is None, (name, key)
            else:
                assert theirs[key] == pytest.approx(value, rel=1e-12, abs=1e-15), (name, key)


def test_installed_pneumo_runs_the_paper_and_writes_its_figures(tmp_path: Path) -> None:
    """The README's first command, end to end: ``pneumo run paper --plot DIR``."""
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-m", "pneumo", "run", "paper", "--plot",
                           "paper-figures"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    written = sorted(p.name for p in (tmp_path / "paper-figures").iterdir())
    assert written == ["flows.png", "force.png", "pressures_position.png", "regulator.png"]
