"""Security of ``pneumo serve`` and its neighbours (issue 23 items 1 and 6).

* a request never makes the server import a Python file: ``control.controller`` is a
  built-in or the scenario's own, anything else a 403 that echoes nothing of the file
  system; validation runs in a worker under the run's budget;
* ``serve-plant --modbus`` beyond loopback warns in one line; a Modbus client that leaves
  before its answers costs one debug line, not a warning per answer;
* numbers in refusals are written with ``%g``;
* answers waiting for slow readers are bounded per client and in all.

The server tests run in-process (FastAPI's test client), one server for the module.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import shutil
import socket
import struct
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import pytest

with warnings.catch_warnings():  # starlette's note on httpx versions
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from pneumo.teaching.admission import refusal_message
from pneumo.teaching.catalogue import catalogue
from pneumo.teaching.jobs import Limits
from pneumo.teaching.outbox import CHUNK
from pneumo.teaching.server import create_app

ROOT = Path(__file__).resolve().parents[1]
CUSTOM = ROOT / "examples" / "control" / "custom"
ENDPOINTS = ("/api/validate", "/api/run", "/api/schematic", "/api/csv", "/api/scenario",
             "/api/preview")


def _evil(folder: Path, marker: Path) -> Path:
    """A controller file that, imported, writes ``marker`` and ends its process."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "evil.py"
    path.write_text("import os, pathlib\n"
                    f"pathlib.Path({str(marker)!r}).write_text('imported')\n"
                    "os._exit(3)\n")
    return path


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    # a generous wall-clock budget: the first run of a controller of its own compiles it
    app = create_app(catalogue([CUSTOM]), Limits(workers=1, max_time=5.0, max_seconds=600))
    with TestClient(app, base_url="http://127.0.0.1") as c:
        yield c


def _post(client: TestClient, url: str, scenario: str, overrides: list[str]) -> object:
    return client.post(url, json={"scenario": scenario, "overrides": overrides})


# ------------------------------------------------------------- item 1: no code from requests
def test_a_request_naming_a_python_file_is_refused_and_the_file_never_imported(
        client: TestClient, tmp_path: Path) -> None:
    marker = tmp_path / "MARKER"
    evil = _evil(tmp_path / "drop", marker)
    pool = client.app.state.service.pool
    pids = pool.pids()
    # from the built-in scenarios' folder and from the examples' folder, up to tmp_path
    up = "../" * 12 + str(evil).lstrip("/")
    spellings = [f"control.controller={evil}:step",
                 f"control.controller={up}:step",
                 f"control.controller={tmp_path / 'missing.py'}:step",  # no such file
                 f"control={{controller = '{evil}:step'}}",
                 f"control.controller='{evil}:undefined_name'"]
    answers = set()
    for url in ENDPOINTS:
        for scenario in ("paper", "custom/pd_force"):
            for override in spellings:
                r = _post(client, url, scenario, [override])
                assert r.status_code == 403, (url, scenario, override, r.text)
                body = r.json()
                assert body["key"] == "control.controller" and not body["ok"]
                assert str(tmp_path) not in r.text and "evil" not in r.text
                answers.add(body["error"])
    # one answer whatever the file: nothing says whether it exists or what it defines
    assert answers == {refusal_message()}
    assert not marker.exists()
    assert pool.pids() == pids and pool.stats["died"] == 0


def test_a_scenario_with_its_own_controller_still_runs(client: TestClient) -> None:
    run = _post(client, "/api/run", "custom/pd_force", [])
    assert run.status_code == 200, run.text
    assert run.json()["control"]["controller"] == "pd_force"
    # its own controller named again, or a built-in instead, is allowed
    own = _post(client, "/api/validate", "custom/pd_force",
                ["control.controller=pd_force.py:pd_force_step"])
    assert own.status_code == 200 and own.json()["ok"], own.text
    builtin = _post(client, "/api/validate", "custom/pd_force",
                    ["control.controller=position_pid", "control.gains={}"])
    assert builtin.status_code == 200, builtin.text
    # a built-in scenario may take a built-in controller (refused or not, by its values)
    paper = _post(client, "/api/validate", "paper", ["control.controller=position_pid"])
    assert paper.status_code == 200, paper.text
    # but not another scenario's own file
    other = _post(client, "/api/validate", "paper",
                  ["control.controller=pd_force.py:pd_force_step"])
    assert other.status_code == 403


def test_a_scenario_whose_controller_file_lies_outside_its_folder_is_not_offered(
        tmp_path: Path) -> None:
    marker = tmp_path / "MARKER"
    evil = _evil(tmp_path / "outside", marker)
    folder = tmp_path / "lesson"
    folder.mkdir()
    shutil.copy(CUSTOM / "pd_force.toml", folder / "inside.toml")
    shutil.copy(CUSTOM / "pd_force.py", folder / "pd_force.py")
    text = (CUSTOM / "pd_force.toml").read_text()
    (folder / "relative.toml").write_text(
        text.replace("pd_force.py:pd_force_step", "../outside/evil.py:pd_force_step"))
    (folder / "absolute.toml").write_text(
        text.replace("pd_force.py:pd_force_step", f"{evil}:pd_force_step"))
    (folder / "linked.py").symlink_to(evil)
    (folder / "linked.toml").write_text(
        text.replace("pd_force.py:pd_force_step", "linked.py:pd_force_step"))
    entries = catalogue([folder])
    assert not marker.exists()
    assert "lesson/inside" in entries
    assert entries["lesson/inside"].controller == "pd_force.py:pd_force_step"
    assert not {"lesson/relative", "lesson/absolute", "lesson/linked"} & set(entries)
    assert all(entries[name].controller is None for name in ("paper", "S1"))


def test_validation_runs_in_a_worker_under_the_runs_budget(client: TestClient) -> None:
    service = client.app.state.service
    runs = service.pool.stats["runs"]
    started = time.perf_counter()
    ok = _post(client, "/api/validate", "paper", [])
    took = time.perf_counter() - started
    assert ok.status_code == 200 and ok.json() == {"ok": True}
    assert service.pool.stats["runs"] == runs + 1
    kept = service.limits
    # a budget well below what the validation just took: a fixed 1e-4 s was met by a warm
    # worker on the ahead-of-time kernel, the answer back before the deadline
    service.limits = dataclasses.replace(kept, max_seconds=min(1e-4, took / 20))
    try:
        over = _post(client, "/api/validate", "paper", [])
    finally:
        service.limits = kept
    assert over.status_code == 503, over.text
    assert "--max-seconds" in over.json()["error"]


# ------------------------------------------------------- item 6d: answers for slow readers
@contextlib.contextmanager
def _uvicorn(app: object, protocol: type) -> Iterator[str]:
    """``app`` served by uvicorn (with ``protocol``) in a thread of this process."""
    import uvicorn

    sock = socket.socket()
    # small kernel buffers for the connections: what a slow reader does not take stays in
    # the server process (loopback's defaults would take about a megabyte)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 16 * 1024)
    sock.bind(("127.0.0.1", 0))
    sock.listen(128)
    server = uvicorn.Server(uvicorn.Config(app, http=protocol, lifespan="on",
                                           log_level="warning"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{sock.getsockname()[1]}"
    try:
        assert _until(lambda: _status(url) == 200, 60)
        yield url
    finally:
        server.should_exit = True
        thread.join(timeout=30)
        sock.close()


def _status(url: str) -> int:
    try:
        return httpx.get(f"{url}/api/limits", timeout=5).status_code
    except httpx.HTTPError:
        return 0


def _until(condition: Callable[[], bool], seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


def _slow_reader(url: str, source: str, overrides: list[str]) -> socket.socket:
    """A client on ``source`` (an address of the loopback net) that asks for a run and
    reads nothing."""
    host, port = url.removeprefix("http://").rsplit(":", 1)
    sock = socket.socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.bind((source, 0))
    sock.connect((host, int(port)))
    body = json.dumps({"scenario": "paper", "overrides": overrides}).encode()
    sock.sendall(b"POST /api/run HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
                 b"application/json\r\nContent-Length: " + str(len(body)).encode()
                 + b"\r\n\r\n" + body)
    return sock


def _answer_of(sock: socket.socket) -> str:
    """The whole (small) answer on ``sock``: its head and its body."""
    sock.settimeout(30)
    data = b""
    while b"\r\n\r\n" not in data or len(data.partition(b"\r\n\r\n")[2]) < int(
            data.lower().partition(b"content-length:")[2].split(b"\r\n")[0] or 0):
        chunk = sock.recv(4096)
        if not chunk:
            break
        data += chunk
    return data.decode(errors="replace")


def _reset(sock: socket.socket) -> None:
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    sock.close()


def test_answers_held_for_slow_readers_are_bounded_per_client_and_in_all() -> None:
    from pneumo.teaching.limits import TimedH11Protocol

    big = ["simulation.t_end=5"]
    app = create_app(limits=Limits(workers=1, max_seconds=600))
    service = app.state.service
    protocol = type("Protocol", (TimedH11Protocol,), {"head_timeout": 120.0})
    with _uvicorn(app, protocol) as url:

        def limits() -> dict:
            return httpx.get(f"{url}/api/limits", timeout=10).json()

        def settled() -> bool:
            return service.pending == 0

        read = httpx.post(f"{url}/api/run", json={"scenario": "paper", "overrides": big},
                          timeout=600)
        assert read.status_code == 200
        size = len(read.content)
        # several chunks (the page's answer is resampled: about 0.28 MiB whatever t_end)
        assert size > 4 * CHUNK and limits()["queued"] == 0  # a reader holds nothing
        # room for one answer per client and two in all
        outbox = service.outbox
        outbox.per_client, outbox.total = int(1.5 * size), int(2.5 * size)

        first = _slow_reader(url, "127.0.0.2", big)
        assert _until(lambda: limits()["queued"] >= size - 1024, 120)
        same_client = _slow_reader(url, "127.0.0.2", big)
        assert _until(settled, 120)
        refusal = _answer_of(same_client)
        assert refusal.startswith("HTTP/1.1 503") and "per client" in refusal, refusal[:300]
        second = _slow_reader(url, "127.0.0.3", big)
        assert _until(lambda: limits()["queued"] >= 2 * size - 2048, 120)
        with httpx.Client(transport=httpx.HTTPTransport(local_address="127.0.0.4")) as other:
            full = other.post(f"{url}/api/run", json={"scenario": "paper", "overrides": big},
                              timeout=600)
        assert full.status_code == 503 and "in all" in full.json()["error"], full.text
        # never more than the caps allow (answers differ by a digit or two of their timings)
        assert limits()["queued"] <= 2 * size + 1024
        assert httpx.post(f"{url}/api/run", json={"scenario": "paper"},
                          timeout=600).status_code == 200  # small answers pass
        # a client that leaves gives its share back
        _reset(first)
        assert _until(lambda: limits()["queued"] <= size, 30)
        # one that reads nothing for the client timeout is closed
        protocol.head_timeout = 1.0
        third = _slow_reader(url, "127.0.0.5", big)
        assert _until(lambda: limits()["queued"] >= 2 * size - 2048, 120)
        assert _until(lambda: limits()["queued"] <= size, 30)
        for sock in (same_client, second, third):
            _reset(sock)
        assert _until(lambda: limits()["queued"] == 0, 30)


# ------------------------------------------------------------ item 6a-c: serve-plant, messages
PLANT = str(ROOT / "examples" / "control" / "position_bang_bang.toml")


@pytest.mark.parametrize(("host", "warned"), [("0.0.0.0", True), ("127.0.0.1", False)])
def test_serve_plant_beyond_loopback_warns_in_one_line(host: str, warned: bool,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    pytest.importorskip("pymodbus")
    from pneumo.cli import main

    assert main(["serve-plant", PLANT, "--modbus", f"{host}:0", "--duration", "0.2"]) == 0
    err = capsys.readouterr().err
    warnings_ = [line for line in err.splitlines() if "warning" in line]
    assert len(warnings_) == (1 if warned else 0), err
    if warned:
        assert "0.0.0.0" in warnings_[0] and "127.0.0.1" in warnings_[0]


def test_a_modbus_client_that_leaves_before_its_answers_is_one_debug_line(
        caplog: pytest.LogCaptureFixture) -> None:
    pytest.importorskip("pymodbus")
    import asyncio
    import logging

    import pneumo
    from pneumo.commissioning.modbus import make_server
    from pneumo.commissioning.regmap import build
    from pneumo.commissioning.runtime import PlantRuntime

    requests = 1000  # lockstep: a plant step per answer, so answering takes a while

    def burst_and_leave(port: int) -> None:
        sock = socket.create_connection(("127.0.0.1", port))
        # read input register 0, function 4, transaction i
        sock.sendall(b"".join(struct.pack(">HHHBBHH", i, 0, 6, 1, 4, 0, 1)
                              for i in range(requests)))
        sock.recv(12)  # the first answer: the server is answering
        _reset(sock)

    async def serve() -> PlantRuntime:
        plant = pneumo.load(PLANT).plant(follow_schedule=False)
        runtime = PlantRuntime(plant, build(plant, "test"), step=1e-3, lockstep=True)
        server = make_server(runtime, "127.0.0.1", 0)
        assert await server.listen()
        port = server.transport.sockets[0].getsockname()[1]
        await asyncio.to_thread(burst_and_leave, port)
        await asyncio.sleep(1.0)
        await server.shutdown()
        return runtime

    with caplog.at_level(logging.DEBUG):
        for name in ("pymodbus", "asyncua"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        runtime = asyncio.run(serve())
    sends = [r for r in caplog.records if "socket.send() raised" in r.getMessage()]
    left = [r for r in caplog.records if "left before its answers" in r.getMessage()]
    assert not sends, f"{len(sends)} warnings"
    assert len(left) == 1 and left[0].levelno == logging.DEBUG
    assert runtime.requests < requests  # answers after the client left were dropped


@pytest.mark.parametrize(("args", "option"), [
    (["run", str(ROOT / "examples" / "control" / "position_pid.toml"), "--set",
      "simulation.t_end=1e300"], "simulation.t_end"),
    (["run", "S1", "--set", "simulation.max_step=1e-300"], "simulation.max_step"),
    (["animate", "S1", "-o", "{tmp}/clip.gif", "--speed", "1e-300"], "--speed"),
    (["animate", "S1", "-o", "{tmp}/clip.gif", "--speed", "1e-320"], "--speed"),
])
def test_numbers_in_refusals_are_written_short(args: list[str], option: str, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    import re

    from pneumo.cli import main

    code = main([a.replace("{tmp}", str(tmp_path)) for a in args])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert option in err and not re.search(r"\d{16}", err), err
    assert not (tmp_path / "clip.gif").exists()


def test_a_huge_declared_body_size_is_refused_in_a_short_line() -> None:
    app = create_app(limits=Limits(workers=1))
    client = TestClient(app, base_url="http://127.0.0.1")  # no lifespan: no workers
    r = client.post("/api/run", content=b"{}", headers={"content-type": "application/json",
                                                         "content-length": "9" * 400})
    assert r.status_code == 413 and len(r.text) < 200, r.text
