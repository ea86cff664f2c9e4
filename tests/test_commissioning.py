"""pneumo serve-plant: the plant driven by real Modbus TCP and OPC UA clients over loopback.

The lockstep tests are deterministic (one plant step per request answered) and compare
every register with the plant stepped directly; the real-time ones run for a second or
two and check that the plant moved, kept running across a reconnect and reported its
timing.
"""

from __future__ import annotations

import asyncio
import contextlib
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("pymodbus")
pytest.importorskip("asyncua")

from pymodbus.client import ModbusTcpClient

import pneumo
from pneumo.commissioning.regmap import COIL, HOLDING, INPUT, build
from pneumo.commissioning.runtime import PlantRuntime

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = str(ROOT / "examples" / "control" / "position_bang_bang.toml")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def runtime(lockstep: bool, speed: float = 1.0) -> PlantRuntime:
    plant = pneumo.load(SCENARIO).plant(follow_schedule=False)
    return PlantRuntime(plant, build(plant, "test"), step=1e-3, speed=speed, lockstep=lockstep)


@contextlib.contextmanager
def serving(rt: PlantRuntime, modbus: int | None = None, opcua: int | None = None
            ) -> Iterator[None]:
    """The servers of ``rt`` on loopback, in an event loop of their own thread."""
    from pneumo.commissioning.modbus import make_server
    from pneumo.commissioning.opcua import start_server

    loop = asyncio.new_event_loop()
    ready = threading.Event()
    closers: list[Any] = []

    async def start() -> None:
        if modbus is not None:
            server = make_server(rt, "127.0.0.1", modbus)
            assert await server.listen()
            closers.append(server.shutdown)
        if opcua is not None:
            handle, _ = await start_server(rt, "127.0.0.1", opcua)
            closers.append(handle.stop)
        ready.set()

    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    asyncio.run_coroutine_threadsafe(start(), loop).result(timeout=30)
    rt.start()
    try:
        yield
    finally:
        rt.stop()

        async def stop() -> None:
            for close in closers:
                await close()

        asyncio.run_coroutine_threadsafe(stop(), loop).result(timeout=30)
        loop.call_soon_threadsafe(loop.stop)
        thread.join(timeout=10)


def test_register_map_of_the_bang_bang_scenario() -> None:
    plant = pneumo.load(SCENARIO).plant(follow_schedule=False)
    regmap = build(plant, "position_bang_bang")
    names = {t: [r.name for r in regmap.by_table[t]] for t in regmap.by_table}
    assert names[COIL] == ["valve.solenoid_extend", "valve.solenoid_retract"]
    assert names["discrete input"] == ["cylinder.retracted", "cylinder.extended"]
    assert names[INPUT][:3] == ["cylinder.x", "cylinder.v", "cylinder.A.p"]
    assert names[HOLDING][-1] == "cylinder.F_load"
    x = regmap.find(INPUT, "cylinder.x")
    assert x.to_raw(0.4) == 65535 and x.to_raw(0.0) == 0
    assert abs(x.to_value(x.to_raw(0.1234)) - 0.1234) <= x.scale / 2
    p = regmap.find(INPUT, "cylinder.A.p")
    assert p.to_value(65535) == pytest.approx(10e5)  # a 0 to 10 bar abs transducer at 7 bar
    v = regmap.find(INPUT, "cylinder.v")
    assert v.from_word(v.word(v.to_raw(-0.5))) == v.to_raw(-0.5) < 0
    lines = regmap.csv().splitlines()
    assert lines[0].startswith("table,address,reference,name,type,unit,offset,scale")
    assert len(lines) == len(regmap.registers) + 1
    assert "40005" in regmap.table()


def test_lockstep_gives_the_directly_stepped_plant_register_by_register() -> None:
    rt = runtime(lockstep=True)
    port = free_port()
    direct = pneumo.load(SCENARIO).plant(follow_schedule=False)
    x_reg = rt.map.find(INPUT, "cylinder.x")
    p_reg = rt.map.find(INPUT, "cylinder.A.p")
    with serving(rt, modbus=port):
        client = ModbusTcpClient("127.0.0.1", port=port)
        assert client.connect()
        # request 1: the solenoid, answered at t = 0, then one step with it energised
        assert not client.write_coil(0, True).isError()
        direct.step(1e-3, {"valve.solenoid_extend": 1.0})
        for k in range(1, 151):
            regs = client.read_input_registers(0, count=8).registers
            assert regs[6] * 65536 + regs[7] == k  # plant time [ms]: one step per request
            out = direct.read()
            assert regs[0] == x_reg.to_raw(out["cylinder.x"])
            assert regs[2] == p_reg.to_raw(out["cylinder.A.p"])
            direct.step(1e-3)
        assert x_reg.to_value(regs[0]) > 0.06  # it moved out from 50 mm
        client.close()
    assert rt.refusals == 0 and rt.requests == 151


def test_refusals_are_counted_and_the_server_goes_on(caplog: pytest.LogCaptureFixture) -> None:
    rt = runtime(lockstep=True)
    port = free_port()
    with serving(rt, modbus=port):
        client = ModbusTcpClient("127.0.0.1", port=port)
        assert client.connect()
        too_wide = client.write_register(0, 10_001)  # an opening above 1
        assert too_wide.isError() and too_wide.exception_code == 3  # ILLEGAL DATA VALUE
        beyond = client.read_input_registers(50, count=2)
        assert beyond.isError() and beyond.exception_code == 2  # ILLEGAL DATA ADDRESS
        assert client.write_coil(9, True).exception_code == 2
        # a force of -200 N is the word 65336 (two's complement), and reads back as it
        assert not client.write_register(4, (-200) & 0xFFFF).isError()
        assert client.read_holding_registers(4, count=1).registers == [65336]
        assert client.read_holding_registers(0, count=1).registers == [0]  # not written
        client.close()
    assert rt.refusals == 3
    assert "allowed 0 to 10000" in caplog.text
    assert rt.plant.held()["cylinder.F_load"] == -200.0


def test_a_client_that_reconnects_finds_the_plant_running() -> None:
    rt = runtime(lockstep=False)
    port = free_port()
    with serving(rt, modbus=port):
        client = ModbusTcpClient("127.0.0.1", port=port)
        assert client.connect()
        assert not client.write_coil(0, True).isError()
        time.sleep(0.3)
        first = client.read_input_registers(0, count=8).registers
        client.close()
        time.sleep(0.3)
        client = ModbusTcpClient("127.0.0.1", port=port)
        assert client.connect()
        again = client.read_input_registers(0, count=8).registers
        client.close()
    t_first, t_again = first[6] * 65536 + first[7], again[6] * 65536 + again[7]
    assert t_again - t_first >= 250  # ms of plant time while the client was away
    assert again[0] > first[0]  # still extending, the solenoid held
    assert rt.connections == 2
    stats = rt.stats.summary()
    assert stats["steps"] >= 500 and stats["jitter_max"] >= stats["jitter_p99"] >= 0.0


def test_opcua_nodes_units_and_writes() -> None:
    from asyncua import Client, ua

    rt = runtime(lockstep=False)
    port = free_port()

    async def drive() -> dict[str, Any]:
        async with Client(f"opc.tcp://127.0.0.1:{port}/pneumo/") as client:
            idx = await client.get_namespace_index("urn:pneumo:plant")
            outputs = await client.nodes.objects.get_child([f"{idx}:Plant", f"{idx}:Outputs"])
            names = [(await n.read_browse_name()).Name for n in await outputs.get_children()]
            x = client.get_node(ua.NodeId("cylinder.x", idx))
            props = {(await p.read_browse_name()).Name: await p.read_value()
                     for p in await x.get_properties()}
            x0 = await x.read_value()
            solenoid = client.get_node(ua.NodeId("valve.solenoid_extend", idx))
            await solenoid.write_value(ua.Variant(True, ua.VariantType.Boolean))
            opening = client.get_node(ua.NodeId("valve.P_A.opening", idx))
            with pytest.raises(ua.UaStatusCodeError, match="BadOutOfRange"):
                await opening.write_value(ua.Variant(2.0, ua.VariantType.Double))
            await asyncio.sleep(0.4)
            return {"names": names, "props": props, "x0": x0, "x1": await x.read_value(),
                    "opening": await opening.read_value()}

    with serving(rt, opcua=port):
        seen = asyncio.run(drive())
    assert {"cylinder.x", "cylinder.v", "cylinder.A.p", "cylinder.extended", "plant.t"} <= set(
        seen["names"])
    assert seen["props"]["EngineeringUnits"].DisplayName.Text == "m"
    assert (seen["props"]["EURange"].Low, seen["props"]["EURange"].High) == (0.0, 0.4)
    assert seen["x0"] == pytest.approx(0.05)
    assert seen["x1"] > 0.06  # the solenoid written over OPC UA moved the piston
    assert seen["opening"] == 0.0  # 2.0 was refused, not applied
    assert rt.refusals == 1


def test_opcua_beyond_loopback_takes_only_its_user_over_basic256sha256(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from asyncua import Client, ua
    from asyncua.crypto.cert_gen import setup_self_signed_certificate
    from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256
    from cryptography.x509.oid import ExtendedKeyUsageOID

    monkeypatch.setenv("PNEUMO_OPCUA_USER", "plc")
    monkeypatch.setenv("PNEUMO_OPCUA_PASSWORD", "s3cret")
    # the server's certificate folder is made in a temporary folder of this test's own, so
    # that another test's server (a parallel run) is not taken for this one's
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    rt = runtime(lockstep=True)
    port = free_port()
    client_uri = "urn:pneumo:test:client"
    cert, key = tmp_path / "client.der", tmp_path / "client.pem"

    async def attempt(user: str | None, password: str | None,
                      mode: ua.MessageSecurityMode | None) -> float | str:
        client = Client(f"opc.tcp://127.0.0.1:{port}/pneumo/", timeout=10)
        client.application_uri = client_uri
        if mode is not None:
            await client.set_security(SecurityPolicyBasic256Sha256, str(cert), str(key),
                                      mode=mode)
        if user is not None:
            client.set_user(user)
            client.set_password(password or "")
        try:
            async with client:
                idx = await client.get_namespace_index("urn:pneumo:plant")
                return float(await client.get_node(ua.NodeId("cylinder.x", idx)).read_value())
        except ua.UaError as exc:
            return type(exc).__name__

    async def clear_login() -> str:
        """A login over a channel without security, past the client's own checks: the
        user and the password in clear, as a careless client would send them."""
        url = f"opc.tcp://127.0.0.1:{port}/pneumo/"
        client = Client(url, timeout=10)
        await client.connect_socket()
        await client.send_hello()
        await client.open_secure_channel()  # None: what discovery uses
        try:
            await client.uaclient.create_session(ua.CreateSessionParameters(
                ClientDescription=ua.ApplicationDescription(
                    ApplicationUri=client_uri, ApplicationType=ua.ApplicationType.Client),
                EndpointUrl=url, SessionName="clear", ClientNonce=b"n" * 32,
                RequestedSessionTimeout=60000, MaxResponseMessageSize=0))
            await client.uaclient.activate_session(ua.ActivateSessionParameters(
                UserIdentityToken=ua.UserNameIdentityToken(
                    PolicyId="username", UserName="plc", Password=b"s3cret")))
            return "activated"
        except ua.UaError as exc:
            return type(exc).__name__
        finally:
            await client.close_secure_channel()
            client.disconnect_socket()

    from pneumo.commissioning.opcua import start_server

    async def run() -> tuple[list[float | str], list[str], bool]:
        await setup_self_signed_certificate(key, cert, client_uri, "localhost",
                                            [ExtendedKeyUsageOID.CLIENT_AUTH], {})
        handle, _ = await start_server(rt, "0.0.0.0", port)
        made = sorted(scratch.glob("pneumo-opcua-*"))
        try:
            endpoints = await Client(f"opc.tcp://127.0.0.1:{port}/pneumo/"
                                     ).connect_and_get_server_endpoints()
            policies = sorted({e.SecurityPolicyUri.rpartition("#")[2] + ":"
                               + e.SecurityMode.name for e in endpoints})
            enc, sign = ua.MessageSecurityMode.SignAndEncrypt, ua.MessageSecurityMode.Sign
            seen = [await attempt("plc", "s3cret", None), await clear_login(),
                    await attempt(None, None, enc),
                    await attempt("plc", "wrong", enc), await attempt("plc", "s3cret", enc),
                    await attempt("plc", "s3cret", sign)]
        finally:
            await handle.stop()
        # the self-signed certificate's private folder is gone with the server
        gone = all(not p.exists() for p in made) and bool(made)
        return seen, policies, gone

    (plain, clear, anonymous, wrong, right, signed), policies, gone = asyncio.run(run())
    # no None endpoint: a client without security finds none to log in to, and a login
    # forced over a None channel is refused
    assert policies == ["Basic256Sha256:Sign", "Basic256Sha256:SignAndEncrypt"]
    assert plain == "UaError" and clear == "BadUserAccessDenied"
    assert anonymous == "BadIdentityTokenRejected"
    assert wrong == "BadUserAccessDenied"
    assert right == pytest.approx(0.05) and signed == pytest.approx(0.05)
    assert gone


def _start_cli(args: list[str], env: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "pneumo", "serve-plant", SCENARIO, *args],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_cli_serves_in_real_time_and_reports_jitter(pneumo_env: dict[str, str]) -> None:
    port = free_port()
    proc = _start_cli(["--modbus", str(port)], pneumo_env)
    try:
        assert proc.stdout is not None
        banner = proc.stdout.readline()
        assert f"modbus tcp://127.0.0.1:{port}" in banner, banner
        # a second server on the same port: one line, exit 2
        clash = subprocess.run([sys.executable, "-m", "pneumo", "serve-plant", SCENARIO,
                                "--modbus", str(port)], env=pneumo_env, capture_output=True,
                               text=True, timeout=60)
        assert clash.returncode == 2 and "in use" in clash.stderr
        assert len(clash.stderr.strip().splitlines()) == 1
        client = ModbusTcpClient("127.0.0.1", port=port)
        assert client.connect()
        assert not client.write_coil(0, True).isError()
        time.sleep(0.5)
        x = client.read_input_registers(0, count=1).registers[0]
        client.close()
        proc.send_signal(signal.SIGINT)  # Ctrl-C: stop and report
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert x * 0.4 / 65535 > 0.06
    assert "overruns" in out and "jitter p50" in out and "p99" in out and "max" in out


@pytest.mark.parametrize(("args", "message"), [
    (["--modbus", "999.1.1.1:5020"], "a host name or address"),
    (["--modbus", "70000"], "a port from 0 to 65535"),
    (["--modbus", "5020", "--speed", "20"], "a speed factor from 0.1 to 10"),
    (["--modbus", "5020", "--step", "1 kg"], "--step"),
    ([], "give --modbus"),
    (["--opcua", "0.0.0.0:0"], "PNEUMO_OPCUA_USER"),
    (["--opcua", "0", "--cert", "server.der"], "give --cert and --key together"),
    (["--opcua", "0", "--cert", "no.der", "--key", "no.pem"], "--cert = 'no.der': a readable"),
    (["--modbus", "0", "--cert", "server.der"], "nothing without --opcua"),
    (["--sensors", "control", "--opcua", "0"], "card with --opcua"),
    (["--sensors", "control", "--modbus", "0", "--step", "0.5 ms"], "the scenario's scan"),
])
def test_cli_bad_input_is_one_line(args: list[str], message: str, pneumo_cli: Any,
                                   tmp_path: Path) -> None:
    done = pneumo_cli(["serve-plant", SCENARIO, *args], tmp_path)
    assert done.returncode == 2
    assert message in done.stderr and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


def test_cli_map_table_and_csv(pneumo_cli: Any, tmp_path: Path) -> None:
    table = pneumo_cli(["serve-plant", SCENARIO, "--map"], tmp_path)
    assert table.returncode == 0 and "30001" in table.stdout and "cylinder.x" in table.stdout
    csv = pneumo_cli(["serve-plant", SCENARIO, "--map", "csv"], tmp_path)
    assert csv.returncode == 0 and csv.stdout.splitlines()[1].startswith(
        "coil,0,00001,valve.solenoid_extend,BOOL")


@pytest.mark.parametrize("more", [
    [],
    # delayed sensors, a held command, a load step: the same scan for scan
    ["control.sensors.position.delay=2 ms", "control.sensors.pressure.delay=1 ms",
     "control.actuation.min_on_time=4 ms",
     "control.disturbance=[{t = '0.1 s', value = '150 N'}]"],
])
def test_control_sensors_over_modbus_give_the_simulated_loops_readings(more: list[str]
                                                                       ) -> None:
    """--sensors control: a Python client reading the counts, computing as the loop's sensor
    models do and running the controller, reads and does what the simulated loop did."""
    import numpy as np

    from pneumo.budget import Budgeted
    from pneumo.commissioning.sensed import SensedPlant, build_sensed_map
    from pneumo.control import interface as io
    from pneumo.solvers import get_solver

    overrides = ["simulation.t_end=0.3 s", *more]
    sim = pneumo.load(SCENARIO, overrides)
    control, settings = sim.control, sim.scenario.simulation
    assert control is not None
    _, log = control.run(Budgeted(get_solver(settings.solver), settings.max_steps),
                         settings.rtol, sim.check(), settings.max_steps)
    plant = SensedPlant(pneumo.load(SCENARIO, overrides))
    rt = PlantRuntime(plant, build_sensed_map(plant, "test"), step=plant.scan, lockstep=True)
    regs = {r.name: r for r in rt.map.by_table[INPUT]}
    state = np.zeros(len(control.spec.states))
    inputs, outputs = np.zeros(io.N_INPUTS), np.zeros(io.N_OUTPUTS)
    port = free_port()
    with serving(rt, modbus=port):
        client = ModbusTcpClient("127.0.0.1", port=port)
        assert client.connect()
        for k in range(log.t.size):
            words = client.read_input_registers(0, count=len(regs)).registers
            n = (words[0] << 16 | words[1]) - ((words[0] >> 15) << 32)  # signed 32-bit
            inputs[:] = log.inputs[k]  # time, set-point: the PLC's own
            inputs[io.I_X] = regs["cylinder.x.lo"].scale * n
            for index, (name, word) in zip((io.I_PA, io.I_PB, io.I_PS),
                                           list(zip(regs, words, strict=True))[2:5], strict=True):
                inputs[index] = regs[name].offset + regs[name].scale * word
            limits = words[5]
            inputs[io.I_LIM_RET], inputs[io.I_LIM_EXT] = limits & 1, limits >> 1 & 1
            assert np.array_equal(inputs, log.inputs[k]), k
            control.spec.step(control.params, state, inputs, outputs)
            assert outputs[io.O_A] == log.outputs[k, io.O_A], k
            code = round(outputs[io.O_A])
            assert not client.write_coils(0, [code > 0, code < 0]).isError()
        client.close()
    assert rt.refusals == 0 and plant.t == pytest.approx((log.t.size - 1) * 1e-3)
    assert np.count_nonzero(np.diff(log.outputs[:, io.O_A])) > 5  # it switched


def test_cli_map_of_the_control_sensors(pneumo_cli: Any, tmp_path: Path) -> None:
    done = pneumo_cli(["serve-plant", SCENARIO, "--sensors", "control", "--map"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert "cylinder.x.hi" in done.stdout and "244.200244" in done.stdout  # 10 bar / 4095
    assert "cylinder.limits" in done.stdout and "supply.p" in done.stdout
    plain = str(ROOT / "examples" / "seed" / "paper_cycling.toml")
    bad = pneumo_cli(["serve-plant", plain, "--sensors", "control", "--map"], tmp_path)
    assert bad.returncode == 2 and "without a [control] table" in bad.stderr
