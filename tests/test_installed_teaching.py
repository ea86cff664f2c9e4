"""``pneumo animate`` and ``pneumo serve`` from the installed package (``pip install .``).

The page's files must be package data: an installed copy, run outside the
source tree, serves them and runs the paper scenario.  Skipped where pneumo is
not installed, or installed in development mode; ``.ci/run`` installs it.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from PIL import Image

from serving import ROOT, served


def _installed_env(tmp_path: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PNEUMO_JIT")}
    if os.environ.get("PNEUMO_INSTALLED_PATH"):  # a copy installed with pip --target
        env["PYTHONPATH"] = os.environ["PNEUMO_INSTALLED_PATH"]
    probe = subprocess.run([sys.executable, "-c", "import pneumo; print(pneumo.__file__)"],
                           cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    if probe.returncode != 0:
        pytest.skip("pneumo is not installed in this environment (pip install . does it)")
    if Path(probe.stdout.strip()).resolve().is_relative_to(ROOT / "src"):
        pytest.skip("pneumo is installed in development mode: no package data to check")
    return env


def test_installed_pneumo_animates(tmp_path: Path) -> None:
    env = _installed_env(tmp_path)
    proc = subprocess.run([sys.executable, "-m", "pneumo", "animate", "paper", "-o", "p.gif",
                           "--fps", "10", "--speed", "1", "--set", "simulation.t_end=0.3 s"],
                          cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    with Image.open(tmp_path / "p.gif") as im:
        assert im.n_frames == 3


def test_installed_pneumo_serves_its_page(tmp_path: Path) -> None:
    env = _installed_env(tmp_path)
    with served("--workers", "1", cwd=tmp_path, env=env) as (url, _):
        page = httpx.get(url + "/")
        assert page.status_code == 200 and "/static/app.js" in page.text
        for name in ("app.js", "style.css", "uPlot.iife.min.js", "uPlot.min.css"):
            assert httpx.get(f"{url}/static/{name}").status_code == 200, name
        run = httpx.post(url + "/api/run", json={"scenario": "paper"}, timeout=300)
        assert run.status_code == 200
        assert run.json()["data"]["geometry"]["stroke"] == pytest.approx(0.4)
