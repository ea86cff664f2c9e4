"""Every example file runs as it is; the reference examples are the built-in presets."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import pneumo
from pneumo.simulation import preset_path

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"
EXAMPLES = sorted(EXAMPLES_DIR.rglob("*.toml"))
REFERENCE = [f"S{i}" for i in range(1, 10)]


def test_examples_found() -> None:
    assert EXAMPLES, f"no *.toml under {EXAMPLES_DIR}"


@pytest.mark.parametrize("path", EXAMPLES, ids=[str(p.relative_to(EXAMPLES_DIR))
                                                for p in EXAMPLES])
def test_example_runs(path: Path) -> None:
    result = pneumo.load(path).run()
    metrics = result.metrics()
    # a circuit with a cylinder reports its figures; one without reports its tank
    keys = ("v_max", "x_final", "pA_final", "pB_final", "TA_final", "TB_final")
    if "actuator" not in result.roles:
        keys = ("p_tank_final", "T_tank_final")
    elif "pB" not in result.roles:
        keys = ("v_max", "x_final", "pA_final", "TA_final")  # single-acting: no chamber B
    for key in keys:
        assert metrics[key] is not None, key
    for key, value in metrics.items():
        assert value is None or math.isfinite(value), (key, value)
    assert result.t[-1] > result.t[0]


@pytest.mark.parametrize("name", REFERENCE)
def test_reference_example_is_the_preset(name: str) -> None:
    example = EXAMPLES_DIR / "reference" / f"{name}.toml"
    assert example.is_file(), f"{example} is missing"
    assert example.read_bytes() == preset_path(name).read_bytes()


def test_reference_examples_match_the_presets_one_to_one() -> None:
    names = sorted((p.stem for p in (EXAMPLES_DIR / "reference").glob("S*.toml")),
                   key=lambda n: int(n[1:]))
    assert names == REFERENCE
    assert [n for n in pneumo.simulation.presets() if n.startswith("S")] == REFERENCE


def test_paper_example_is_the_preset() -> None:
    example = EXAMPLES_DIR / "seed" / "paper.toml"
    assert example.read_bytes() == preset_path("paper").read_bytes()


PY_EXAMPLES = sorted(EXAMPLES_DIR.rglob("*.py"))


@pytest.mark.parametrize("path", PY_EXAMPLES, ids=[str(p.relative_to(EXAMPLES_DIR))
                                                   for p in PY_EXAMPLES])
def test_python_example_runs(path: Path, pneumo_env: dict[str, str]) -> None:
    """Every Python example runs as it is and ends with status 0."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, str(path)], env=pneumo_env, capture_output=True,
                          text=True, timeout=300, cwd=path.parent)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.strip()


def test_python_examples_found() -> None:
    assert PY_EXAMPLES, f"no *.py under {EXAMPLES_DIR}"
