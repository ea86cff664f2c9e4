"""Runs that signals stop, and a plant server that one write cannot stop.

* SIGINT and SIGTERM stop a run within seconds, whatever it is doing: the compiled
  integrator, the compiled closed loop and the signals pass run in slices that return
  to Python (:mod:`pneumo.solvers.fast`, :func:`pneumo.control.compiled.run_compiled`),
  and the slices join into exactly the unsliced run.
* Every input of a served plant has one range, its register's, over Modbus and OPC UA
  alike; a write outside it is refused and not applied; a step the solver cannot take
  sends the plant back to its last good snapshot, is reported to the clients
  (``plant.faults``, ``plant.fault``) and the log, and the serving goes on.
"""

from __future__ import annotations

import asyncio
import logging
import math
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pneumo
from pneumo.commissioning.regmap import COIL, FAULTS, HOLDING, INPUT, build
from pneumo.commissioning.runtime import PlantRuntime
from pneumo.control import compiled
from pneumo.solvers import fast, rodas

ROOT = Path(__file__).resolve().parents[1]
CUSHIONED = str(ROOT / "examples" / "components" / "cushioned.toml")
SERVO = str(ROOT / "examples" / "control" / "position_servo.toml")
SCENARIO = str(ROOT / "examples" / "control" / "position_bang_bang.toml")


# ------------------------------------------------------------------ slices = one run
def _same(a: Any, b: Any) -> bool:
    return bool(np.array_equal(a.t, b.t)) and all(
        np.array_equal(a.signals[k].values, b.signals[k].values, equal_nan=True)
        for k in a.signals)


def _sliced(monkeypatch: pytest.MonkeyPatch, steps: int) -> None:
    """Every slice ``steps`` long (steps of the integrator, scans of the closed loop,
    records of the signals pass)."""
    monkeypatch.setattr(fast, "FIRST_SLICE_STEPS", steps)
    monkeypatch.setattr(fast, "SIGNAL_ROWS", steps)
    monkeypatch.setattr(compiled, "FIRST_SLICE_SCANS", steps)
    monkeypatch.setattr(fast, "next_slice", lambda done, elapsed: steps)


@pytest.mark.parametrize("name", ["paper", CUSHIONED, SERVO])
def test_a_run_in_short_slices_is_the_run_in_one(monkeypatch: pytest.MonkeyPatch,
                                                 name: str) -> None:
    whole = pneumo.load(name).run()
    calls = []
    integrate = fast.compiled("integrate", rodas.integrate_flat)
    monkeypatch.setitem(fast._compiled, "integrate",
                        lambda *args: calls.append(args[10]) or integrate(*args))
    _sliced(monkeypatch, 7)
    sliced = pneumo.load(name).run()
    assert _same(whole, sliced)
    assert sliced.metrics() == whole.metrics()
    assert sliced.info["accepted"] == whole.info["accepted"]
    assert sliced.commands == whole.commands
    assert sliced.info.get("valve_switches") == whole.info.get("valve_switches")
    if name != SERVO:  # the closed loop calls the integrator inside its own compiled call
        assert len(calls) > 50 and set(calls) == {7}


@pytest.mark.parametrize(("name", "steps", "message"), [
    (CUSHIONED, 100, "maximum number of steps"),
    # the closed loop's budget runs out at 0.713 s, in its 102nd slice of 7 scans
    (SERVO, 2100, "whole budget of simulation.max_steps = 2100")])
def test_the_step_budget_counts_over_the_slices(monkeypatch: pytest.MonkeyPatch, name: str,
                                                steps: int, message: str) -> None:
    with pytest.raises(pneumo.errors.SolverError, match=message) as whole:
        pneumo.load(name, [f"simulation.max_steps={steps}"]).run()
    _sliced(monkeypatch, 7)
    with pytest.raises(pneumo.errors.SolverError) as sliced:
        pneumo.load(name, [f"simulation.max_steps={steps}"]).run()
    assert str(sliced.value) == str(whole.value)  # the same time and state


# ------------------------------------------------------------------ signals, for real
def _stopped(args: list[str], sig: int, env: dict[str, str], cwd: Path, wait: float
             ) -> tuple[int, float, str]:
    """Start ``pneumo ARGS``, send ``sig`` after ``wait`` s; exit code, seconds it took to
    stop, standard error."""
    proc = subprocess.Popen([sys.executable, "-m", "pneumo", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(wait)
        assert proc.poll() is None, proc.communicate()
        sent = time.perf_counter()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        return proc.returncode, time.perf_counter() - sent, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


@pytest.fixture(scope="module")
def warm() -> None:
    """The kernels compiled and cached on disk, so that the processes start in seconds."""
    pneumo.load("S1").run()
    pneumo.load(SERVO).run()


@pytest.mark.parametrize(("sig", "code", "word"), [(signal.SIGINT, 130, "interrupted"),
                                                   (signal.SIGTERM, 143, "terminated")])
def test_a_long_open_loop_run_stops_at_once(warm: None, src_env: dict[str, str],
                                            tmp_path: Path, sig: int, code: int,
                                            word: str) -> None:
    # 1000 s of the cushioned cylinder: minutes in the compiled integrator
    rc, took, err = _stopped(["run", CUSHIONED, "--set", "simulation.t_end=1000", "--csv",
                              "out.csv"], sig, src_env, tmp_path, 6.0)
    assert rc == code, err
    assert took < 5.0, took
    assert err.strip() == f"pneumo: {word}"
    assert list(tmp_path.iterdir()) == []


def test_a_long_closed_loop_run_stops_at_once(warm: None, src_env: dict[str, str],
                                              tmp_path: Path) -> None:
    # 1000 s at 10 ms scans (100,000, the most scans a run may take): over a minute in the
    # compiled loop (100 s at 1 ms take only about 4 s, as long as the process's start)
    rc, took, err = _stopped(["run", SERVO, "--set", "simulation.t_end=1000", "--set",
                              "control.scan=0.01", "--csv", "out.csv"], signal.SIGTERM,
                             src_env, tmp_path, 5.0)
    assert rc == 143, err
    assert took < 5.0, took
    assert err.strip() == "pneumo: terminated"
    assert list(tmp_path.iterdir()) == []


def test_a_sweep_in_this_process_stops_at_once(warm: None, src_env: dict[str, str],
                                               tmp_path: Path) -> None:
    rc, took, err = _stopped(["sweep", CUSHIONED, "--set", "simulation.t_end=1000", "--vary",
                              "load.mass=10,20", "--workers", "1", "-q", "-o", "out.csv"],
                             signal.SIGINT, src_env, tmp_path, 6.0)
    assert rc == 130, err
    assert took < 5.0, took
    assert "Traceback" not in err and err.strip().endswith("pneumo: interrupted")
    assert not (tmp_path / "out.csv").exists()  # only the journal, to --resume from


def test_a_served_plant_stops_at_once_and_reports(warm: None, src_env: dict[str, str],
                                                 tmp_path: Path) -> None:
    pytest.importorskip("pymodbus")
    from test_commissioning import free_port

    proc = subprocess.Popen([sys.executable, "-m", "pneumo", "serve-plant", SCENARIO,
                             "--modbus", str(free_port())], cwd=tmp_path, env=src_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        assert "serving the plant" in proc.stdout.readline()
        time.sleep(1.0)
        sent = time.perf_counter()
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
        took = time.perf_counter() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    # the documented way to stop a server: exit 0 with the report
    assert proc.returncode == 0, err
    assert took < 5.0, took
    assert "0 solver failures" in out and "jitter p50" in out


# ------------------------------------------------------------------ served plant: ranges
def _runtime(overrides: list[str] | None = None, lockstep: bool = False) -> PlantRuntime:
    plant = pneumo.load(SCENARIO, overrides or []).plant(follow_schedule=False)
    return PlantRuntime(plant, build(plant, "test"), step=1e-3, lockstep=lockstep)


@pytest.fixture(scope="module")
def served() -> Any:
    """One plant served over Modbus TCP and OPC UA on loopback for this module."""
    pytest.importorskip("pymodbus")
    pytest.importorskip("asyncua")
    from test_commissioning import free_port, serving

    rt = _runtime()
    ports = free_port(), free_port()
    with serving(rt, modbus=ports[0], opcua=ports[1]):
        yield rt, ports


def _opcua(port: int, job: Any) -> Any:
    from asyncua import Client

    async def run() -> Any:
        async with Client(f"opc.tcp://127.0.0.1:{port}/pneumo/") as client:
            idx = await client.get_namespace_index("urn:pneumo:plant")
            return await job(client, idx)

    return asyncio.run(run())


def test_every_input_has_one_range_over_modbus_and_opcua(served: Any) -> None:
    from asyncua import ua

    rt, (_, port) = served

    async def ranges(client: Any, idx: int) -> dict[str, tuple[float, float]]:
        out = {}
        for name in rt.plant.inputs:
            node = client.get_node(ua.NodeId(name, idx))
            prop = await node.get_child("0:EURange")
            value = await prop.read_value()
            out[name] = (value.Low, value.High)
        return out

    seen = _opcua(port, ranges)
    assert set(seen) == set(rt.plant.inputs)
    for name, limits in seen.items():
        reg = rt.map.input(name)
        assert reg is not None and limits == reg.limits, name
    force = rt.map.input("cylinder.F_load")
    assert force is not None and force.limits == (-32767 * force.scale, 32767 * force.scale)


def test_an_opcua_write_out_of_range_is_refused_and_not_applied(served: Any) -> None:
    from asyncua import ua
    from pymodbus.client import ModbusTcpClient

    rt, (modbus, port) = served
    force = rt.map.input("cylinder.F_load")
    assert force is not None
    beyond = force.limits[1] + force.scale

    async def writes(client: Any, idx: int) -> list[str]:
        node = client.get_node(ua.NodeId("cylinder.F_load", idx))
        before = await node.read_value()
        codes = []
        for value in (1e300, -1e300, beyond, math.nan):
            try:
                await node.write_value(ua.Variant(value, ua.VariantType.Double))
                codes.append("Good")
            except ua.UaStatusCodeError as exc:
                codes.append(type(exc).__name__)
        opening = client.get_node(ua.NodeId("valve.P_A.opening", idx))
        try:
            await opening.write_value(ua.Variant(1.5, ua.VariantType.Double))
        except ua.UaStatusCodeError as exc:
            codes.append(type(exc).__name__)
        await node.write_value(ua.Variant(123.0, ua.VariantType.Double))  # in range: taken
        await asyncio.sleep(0.1)
        codes.append(str(before))
        return codes

    t0, refused = rt.plant.t, rt.refusals
    codes = _opcua(port, writes)
    assert codes[:5] == ["BadOutOfRange"] * 5, codes
    assert rt.refusals == refused + 5
    assert rt.plant.held()["cylinder.F_load"] == 123.0
    # the same value is refused over Modbus: one count beyond the register's raw range
    client = ModbusTcpClient("127.0.0.1", port=modbus)
    assert client.connect()
    try:
        k = rt.map.by_table[HOLDING].index(force)
        answer = client.write_register(k, (force.raw_max + 1) & 0xFFFF)
        assert answer.isError()
    finally:
        client.close()
    assert rt.plant.held()["cylinder.F_load"] == 123.0
    assert rt.plant.t > t0 and not rt.stopped  # serving went on


# ------------------------------------------------------------------ served plant: failures
def test_a_solver_failure_sends_the_plant_back_and_serving_goes_on(
        caplog: pytest.LogCaptureFixture) -> None:
    # a budget of 60 solver steps: the plant runs out of it after some 30 ms, every time
    rt = _runtime(["simulation.max_steps=60"], lockstep=True)
    faults_at = rt.map.by_table[INPUT].index(rt.map.find(INPUT, FAULTS))
    coil = rt.map.by_table[COIL].index(rt.map.find(COIL, "valve.solenoid_extend"))
    assert rt.write(COIL, coil, [1]) is None
    times = []
    with caplog.at_level(logging.ERROR, logger="pneumo.commissioning"):
        while not rt.faults:
            rt.step_once()
            times.append(rt.plant.t)
        # back to the snapshot taken before the step that applied the coil: t = 0, coil off
        assert times[-2] > 0.01 and times[-1] == 0.0
        assert rt.plant.held()["valve.solenoid_extend"] == 0.0
        assert rt.words[COIL][coil] == 0 and rt.words[INPUT][faults_at] == 1
        assert rt.plant.read() == rt.outputs
        assert "the solver failed at t = " in rt.last_fault
        for _ in range(300):
            rt.step_once()
            times.append(rt.plant.t)
    assert rt.faults >= 2 and not rt.stopped
    assert rt.words[INPUT][faults_at] == rt.faults
    went_back = [k for k in range(1, len(times)) if times[k] < times[k - 1]]
    assert len(went_back) == rt.faults
    assert sum("serving goes on" in r.getMessage() for r in caplog.records) == rt.faults


def test_clients_see_the_failures(caplog: pytest.LogCaptureFixture) -> None:
    pytest.importorskip("pymodbus")
    pytest.importorskip("asyncua")
    from asyncua import ua
    from pymodbus.client import ModbusTcpClient

    from test_commissioning import free_port, serving

    rt = _runtime(["simulation.max_steps=60"])
    ports = free_port(), free_port()
    faults_at = rt.map.find(INPUT, FAULTS).address

    async def read(client: Any, idx: int) -> tuple[int, str]:
        await asyncio.sleep(0.6)
        count = await client.get_node(ua.NodeId(FAULTS, idx)).read_value()
        text = await client.get_node(ua.NodeId("plant.fault", idx)).read_value()
        return count, text

    with caplog.at_level(logging.ERROR, logger="pneumo.commissioning"), \
            serving(rt, modbus=ports[0], opcua=ports[1]):
        count, text = _opcua(ports[1], read)
        client = ModbusTcpClient("127.0.0.1", port=ports[0])
        assert client.connect()
        try:
            words = client.read_input_registers(faults_at, count=1).registers
        finally:
            client.close()
    assert count >= 1 and "the solver failed at t = " in text
    assert words[0] >= count
    assert not rt.stopped or rt.faults >= 1
    assert any("serving goes on" in r.getMessage() for r in caplog.records)
