"""The proof end to end: the generated C controller in a libmodbus soft PLC, run as a
separate process against serve-plant, reaches what the simulated closed loop reaches."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pymodbus")

import pneumo
from pneumo.commissioning.regmap import build
from pneumo.commissioning.runtime import PlantRuntime
from pneumo.commissioning.softplc import HEADER, build_softplc
from pneumo.export.commands import controller_of
from test_commissioning import SCENARIO, free_port, serving

SCANS = 2000  # the scenario's 2 s at its 1 ms scan


@pytest.fixture(scope="module")
def reference() -> dict[str, float | None]:
    return pneumo.load(SCENARIO).run().metrics()


@pytest.fixture(scope="module")
def softplc(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if shutil.which("gcc") is None or not HEADER.exists():
        pytest.skip("the soft PLC needs gcc and libmodbus: install the Debian packages 'gcc' "
                    "and 'libmodbus-dev'")
    sim = pneumo.load(SCENARIO)
    plant = sim.plant(follow_schedule=False)
    return build_softplc(controller_of(sim), sim, build(plant, "test"),
                         tmp_path_factory.mktemp("softplc"))


def run(exe: Path, lockstep: bool) -> np.ndarray:
    """The soft PLC's log (scan, position read [m], command) against a served plant."""
    plant = pneumo.load(SCENARIO).plant(follow_schedule=False)
    # lockstep: two requests a scan (read the sensors, write the coils), half a scan each
    rt = PlantRuntime(plant, build(plant, "test"), step=5e-4 if lockstep else 1e-3,
                      lockstep=lockstep)
    port = free_port()
    with serving(rt, modbus=port):
        done = subprocess.run([str(exe), "127.0.0.1", str(port), str(SCANS),
                               "0" if lockstep else "1"], capture_output=True, text=True,
                              timeout=120)
    assert done.returncode == 0, done.stderr
    assert rt.refusals == 0
    return np.loadtxt(done.stdout.splitlines())


def settling(log: np.ndarray, t_step: float = 1.0, target: float = 0.3) -> float:
    """From the last set-point step until the position stays within 0.5 mm [s]."""
    t, x = log[:, 0] * 1e-3, log[:, 1]
    after = t >= t_step
    outside = np.nonzero(np.abs(x[after] - target) > 0.5e-3)[0]
    return float(t[after][outside[-1] + 1] - t_step) if outside.size else 0.0


def test_lockstep_is_reproducible_and_reaches_the_simulated_figures(
        softplc: Path, reference: dict[str, float | None]) -> None:
    first, again = run(softplc, True), run(softplc, True)
    assert np.array_equal(first, again)  # scan by scan, command by command
    assert abs(first[-1, 1] - reference["x_final"]) < 0.2e-3  # type: ignore[operator]
    assert settling(first) == pytest.approx(reference["settling_s"], rel=0.10)


def test_real_time_reaches_the_simulated_figures(softplc: Path,
                                                 reference: dict[str, float | None]) -> None:
    # wall-clock timing on a shared machine: a run that another job slowed down may miss,
    # so up to three runs, each judged whole (measured: 0.01 to 0.10 mm, 0 to 3.4 %)
    seen = []
    for _ in range(3):
        log = run(softplc, False)
        error = abs(log[-1, 1] - reference["x_final"])  # type: ignore[operator]
        ratio = settling(log) / reference["settling_s"]  # type: ignore[operator]
        seen.append((error * 1e3, ratio))
        if error < 0.2e-3 and abs(ratio - 1.0) <= 0.10:
            return
    pytest.fail(f"final position error [mm] and settling-time ratio of each run: {seen}")


def test_cli_builds_it_and_refuses_what_it_cannot_drive(softplc: Path, pneumo_cli: Any,
                                                        tmp_path: Path) -> None:
    done = pneumo_cli(["soft-plc", SCENARIO, "-o", "plc"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "plc" / "softplc").is_file() and "softplc 127.0.0.1 5020 2000 1" in (
        done.stdout)
    pwm = str(Path(SCENARIO).with_name("position_pid.toml"))
    refused = pneumo_cli(["soft-plc", pwm, "-o", "plc2"], tmp_path)
    assert refused.returncode == 2 and "without PWM" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1
