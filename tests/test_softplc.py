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
from pneumo.budget import Budgeted
from pneumo.commissioning.regmap import RegisterMap, build
from pneumo.commissioning.runtime import PlantRuntime
from pneumo.commissioning.sensed import SensedPlant, build_sensed_map
from pneumo.commissioning.softplc import HEADER, build_softplc
from pneumo.control.closed_loop import choose_loop, run_closed_loop
from pneumo.control.interface import I_X, O_A
from pneumo.control.loop import SampleLog
from pneumo.export.commands import controller_of
from pneumo.solvers import get_solver
from test_commissioning import SCENARIO, free_port, serving

SCANS = 2000  # the scenario's 2 s at its 1 ms scan


@pytest.fixture(scope="module")
def reference() -> tuple[dict[str, float | None], SampleLog]:
    """The simulated closed loop's figures and its sample log (what it read and did at
    every scan), as ``pneumo run`` runs it."""
    sim = pneumo.load(SCENARIO)
    metrics = sim.run().metrics()
    settings = sim.scenario.simulation
    control = sim.control
    assert control is not None
    _, _, _, log = run_closed_loop(
        control, Budgeted(get_solver(settings.solver), settings.max_steps), settings.rtol,
        sim.check(), settings.max_steps, choose_loop(control, settings.solver, None))
    return metrics, log


def served(sensors: str) -> tuple[Any, RegisterMap]:
    """The plant of ``serve-plant --sensors SENSORS`` and its map."""
    sim = pneumo.load(SCENARIO)
    if sensors == "control":
        plant: Any = SensedPlant(sim)
        return plant, build_sensed_map(plant, "test")
    plant = sim.plant(follow_schedule=False)
    return plant, build(plant, "test")


@pytest.fixture(scope="module")
def softplc(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The soft PLC built for each map."""
    if shutil.which("gcc") is None or not HEADER.exists():
        pytest.skip("the soft PLC needs gcc and libmodbus: install the Debian packages 'gcc' "
                    "and 'libmodbus-dev'")
    sim = pneumo.load(SCENARIO)
    return {sensors: build_softplc(controller_of(sim), sim, served(sensors)[1],
                                   tmp_path_factory.mktemp(sensors))
            for sensors in ("card", "control")}


def run(exe: Path, lockstep: bool, sensors: str = "control"
        ) -> tuple[np.ndarray, PlantRuntime]:
    """The soft PLC's log (scan, position read [m], command) against the served plant,
    and the runtime."""
    plant, regmap = served(sensors)
    # --sensors control: the scan as the step, and in lockstep one scan per read of the
    # input registers; card: 1 ms, one step per request (two a scan) in lockstep
    step = plant.scan if sensors == "control" else (5e-4 if lockstep else 1e-3)
    rt = PlantRuntime(plant, regmap, step=step, lockstep=lockstep)
    port = free_port()
    with serving(rt, modbus=port):
        done = subprocess.run([str(exe), "127.0.0.1", str(port), str(SCANS),
                               "0" if lockstep else "1"], capture_output=True, text=True,
                              timeout=120)
    assert done.returncode == 0, done.stderr
    assert rt.refusals == 0
    return np.loadtxt(done.stdout.splitlines()), rt


def settling(log: np.ndarray, t_step: float = 1.0, target: float = 0.3) -> float:
    """From the last set-point step until the position stays within 0.5 mm [s]."""
    t, x = log[:, 0] * 1e-3, log[:, 1]
    after = t >= t_step
    outside = np.nonzero(np.abs(x[after] - target) > 0.5e-3)[0]
    if outside.size and outside[-1] + 1 >= x[after].size:
        return float("inf")  # not settled by the end of the run
    return float(t[after][outside[-1] + 1] - t_step) if outside.size else 0.0


def test_lockstep_commands_are_the_simulated_loops_scan_by_scan(
        softplc: dict[str, Path], reference: tuple[dict[str, float | None], SampleLog]
) -> None:
    metrics, log = reference
    plc, rt = run(softplc["control"], True)
    # 2000 reads of the sensors, each after the first a scan on
    assert plc.shape == (SCANS, 3) and rt.plant.t == pytest.approx((SCANS - 1) * 1e-3)
    # what the PLC read: the simulated loop's position to the last bit, every scan
    assert np.array_equal(plc[:, 1], log.inputs[:, I_X])
    # what it commanded: the simulated loop's command, every scan
    codes = np.round(log.outputs[:, O_A])
    assert int(np.count_nonzero(plc[:, 2] != codes)) == 0
    assert np.count_nonzero(np.diff(codes)) > 20  # a loop that switches, not one at rest
    assert abs(plc[-1, 1] - metrics["x_final"]) < 0.05e-3  # type: ignore[operator]


def test_card_lockstep_is_reproducible_and_reaches_the_simulated_figures(
        softplc: dict[str, Path], reference: tuple[dict[str, float | None], SampleLog]
) -> None:
    metrics = reference[0]
    first, again = run(softplc["card"], True, "card")[0], run(softplc["card"], True, "card")[0]
    assert np.array_equal(first, again)  # scan by scan, command by command
    assert abs(first[-1, 1] - metrics["x_final"]) < 0.2e-3  # type: ignore[operator]
    assert settling(first) == pytest.approx(metrics["settling_s"], rel=0.10)


def test_real_time_reaches_the_simulated_figures(
        softplc: dict[str, Path], reference: tuple[dict[str, float | None], SampleLog]
) -> None:
    metrics = reference[0]
    # wall-clock timing on a shared machine: a run that another job slowed down may miss,
    # so up to five runs, each judged whole; one within the figures passes.  A run with
    # more than 10 % overruns had no real time to give: when every run was such, the
    # machine is too busy to judge and the test is skipped, saying so.  Against the
    # 16-bit card (no sensor noise, no solenoid delay): the control sensors' real-time
    # figures are in docs/virtual-commissioning.md, measured, not tested (a scan that
    # straddles a late plant step acts a scan late, which unsettles that loop sooner)
    seen = []
    for _ in range(5):
        log, rt = run(softplc["card"], False, "card")
        error = abs(log[-1, 1] - metrics["x_final"])  # type: ignore[operator]
        ratio = settling(log) / metrics["settling_s"]  # type: ignore[operator]
        stats = rt.stats.summary()
        busy = stats["overruns"] > 0.1 * stats["steps"]
        seen.append((round(error * 1e3, 3), round(ratio, 3), int(stats["overruns"]),
                     int(stats["steps"]), round(stats["jitter_p99"] * 1e6), busy))
        if error < 0.2e-3 and abs(ratio - 1.0) <= 0.10:
            return
    report = ("final position error [mm], settling-time ratio, overruns, steps, jitter p99 "
              f"[us] and too busy, of each run: {seen}")
    if all(run_seen[-1] for run_seen in seen):
        pytest.skip(f"no real time on this machine (over 10 % overruns in every run): {report}")
    pytest.fail(report)


def test_cli_builds_it_and_refuses_what_it_cannot_drive(
        softplc: dict[str, Path], pneumo_cli: Any, tmp_path: Path) -> None:
    done = pneumo_cli(["soft-plc", SCENARIO, "-o", "plc", "--sensors", "control"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "plc" / "softplc").is_file() and "softplc 127.0.0.1 5020 2000 1" in (
        done.stdout) and "--sensors control --modbus 5020" in done.stdout
    # built for the control sensors' counts: the 32-bit position count and the ADC's step
    source = (tmp_path / "plc" / "softplc.c").read_text()
    assert "(int32_t)" in source and "(100000.0 + 244.2002442002442 * (double)r[2])" in source
    pwm = str(Path(SCENARIO).with_name("position_pid.toml"))
    refused = pneumo_cli(["soft-plc", pwm, "-o", "plc2"], tmp_path)
    assert refused.returncode == 2 and "without PWM" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1
