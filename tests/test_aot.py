"""The kernel compiled at install time is used by an installed pneumo and gives the same results.

The tests themselves import pneumo from the source tree (numba compiles the
kernel there); an installed copy (``pip install .``, as the README's commands
do) carries the ahead-of-time kernel.  This runs the installed copy in a fresh
process and compares it with the source tree's JIT kernel.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import pneumo

SRC = Path(__file__).resolve().parents[1] / "src"
PROBE = """
import json, sys, time
started = time.perf_counter()
import pneumo
from pneumo.solvers import fast
out = {"file": pneumo.__file__, "kind": fast.kernel_kind(), "metrics": {}}
for name in ("S1", "S4", "S8", "paper"):
    out["metrics"][name] = pneumo.load(name).run().metrics()
out["first_run_s"] = time.perf_counter() - started
out["numba_imported"] = "numba" in sys.modules
print(json.dumps(out))
"""


def _installed(tmp_path: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PNEUMO_JIT")}
    proc = subprocess.run([sys.executable, "-c", PROBE], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    if proc.returncode != 0 and "No module named 'pneumo'" in proc.stderr:
        pytest.skip("pneumo is not installed in this environment (pip install . builds the "
                    "ahead-of-time kernel); the source tree's JIT kernel is tested elsewhere")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    if Path(info["file"]).resolve().is_relative_to(SRC):
        pytest.skip("pneumo is installed in development mode (its kernel is compiled by numba)")
    return info


def test_installed_kernel_is_ahead_of_time_and_agrees(tmp_path: Path) -> None:
    info = _installed(tmp_path)
    assert info["kind"] == "ahead-of-time", (
        "the installed pneumo has no ahead-of-time kernel: the build step of setup.py failed "
        "(see the pip output)")
    # with machine code ready, the first runs need no numba at all
    assert info["numba_imported"] is False
    for name, theirs in info["metrics"].items():
        ours = pneumo.load(name).run().metrics()
        for key, value in ours.items():
            if value is None:
                assert theirs[key] is None, (name, key)
            else:
                assert theirs[key] == pytest.approx(value, rel=1e-9, abs=1e-12), (name, key)


def test_installed_pneumo_runs_the_paper_and_writes_its_figures(tmp_path: Path) -> None:
    """The README's first command, on the installed copy: ``pneumo run paper --plot DIR``."""
    _installed(tmp_path)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PNEUMO_JIT")}
    env["MPLBACKEND"] = "Agg"
    proc = subprocess.run([sys.executable, "-m", "pneumo", "run", "paper", "--plot",
                           "paper-figures"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    written = sorted(p.name for p in (tmp_path / "paper-figures").iterdir())
    assert written == ["flows.png", "force.png", "pressures_position.png", "regulator.png"]
