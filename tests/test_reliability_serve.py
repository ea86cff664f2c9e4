"""Reliability of ``pneumo serve`` (issue 16 items 7-12), on loopback, bounded in time.

Each test starts a real server (tests/serving.py) and attacks it as a hostile page or a
clumsy client would: work beyond the budget, a run over its wall-clock budget, a client
that goes away, a worker killed under another user's run, bodies that break the parser,
a stop while runs are in flight, cross-site requests, slow clients.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from serving import ROOT, served, tree_rss

pytest.importorskip("fastapi")

from fastapi.testclient import TestClient

from pneumo.teaching.jobs import Limits
from pneumo.teaching.server import create_app

#: a run of about 35 s (the reference solver over 20 s of the paper's system)
HEAVY = ["simulation.solver='reference'", "simulation.t_end=20"]


def _limits(url: str) -> dict:
    return httpx.get(f"{url}/api/limits", timeout=10).json()


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _wait(condition, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


def _run(url: str, overrides: list[str], scenario: str = "paper",
         timeout: float = 120) -> httpx.Response:
    return httpx.post(f"{url}/api/run", json={"scenario": scenario, "overrides": overrides},
                      timeout=timeout)


@pytest.fixture(scope="module")
def shared() -> Iterator[str]:
    """One ``pneumo serve --workers 1`` for the tests that neither kill its workers nor
    stop it (each other test starts the server it attacks); its base URL."""
    with served("--workers", "1") as (url, _):
        yield url


# ------------------------------------------------------------------ item 7: budgets
def test_work_beyond_the_budget_is_refused_before_the_run_and_validate_agrees(
        shared: str) -> None:
    url = shared
    for overrides, key in ((["simulation.max_steps=1e12"], "simulation.max_steps"),
                           (["simulation.max_steps=5000000"], "simulation.max_steps"),
                           (["simulation.t_end=20", "simulation.max_step=1e-9"],
                            "simulation.max_step")):
        started = time.perf_counter()
        r = _run(url, overrides)
        assert r.status_code == 400, r.text
        assert r.json()["key"] == key
        v = httpx.post(f"{url}/api/validate", json={"scenario": "paper",
                                                     "overrides": overrides}).json()
        assert not v["ok"] and v["error"] == r.json()["error"]
        assert time.perf_counter() - started < 10


def test_a_run_over_its_wall_clock_budget_is_stopped_and_the_pool_recovers() -> None:
    with served("--workers", "1", "--max-seconds", "2") as (url, _):
        before = _limits(url)["worker_pids"]
        started = time.perf_counter()
        r = _run(url, HEAVY)
        took = time.perf_counter() - started
        assert r.status_code == 503 and "--max-seconds" in r.json()["error"], r.text
        assert took < 10
        assert not _wait(lambda: any(_alive(p) for p in before), 5)  # the worker was killed
        after = _limits(url)
        assert after["pool"]["killed_over_budget"] == 1 and len(after["worker_pids"]) == 1
        assert after["worker_pids"] != before
        assert _run(url, []).status_code == 200  # the replacement serves the next run


def test_a_client_that_goes_away_has_its_run_stopped() -> None:
    with served("--workers", "1") as (url, _):
        before = _limits(url)["worker_pids"]
        with pytest.raises(httpx.TimeoutException):
            _run(url, HEAVY, timeout=1.5)
        assert _wait(lambda: _limits(url)["pool"].get("killed_client_gone") == 1, 10)
        assert not any(_alive(p) for p in before)
        assert _run(url, []).status_code == 200


def test_answers_are_bounded_in_size() -> None:
    app = create_app(limits=Limits(workers=1, max_answer=50_000))  # paper: 100 kB, 2 MB
    with TestClient(app, base_url="http://127.0.0.1") as client:
        body = {"scenario": "paper", "overrides": []}
        csv = client.post("/api/csv", json=body)
        assert csv.status_code == 413 and "MiB" in csv.json()["error"]
        run = client.post("/api/run", json=body)
        assert run.status_code == 413
        small = client.post("/api/run", json={"scenario": "S1", "overrides": [
            "simulation.t_end=0.05"]})
        assert small.status_code == 200, small.text


def test_the_step_cap_keeps_a_long_run_within_memory() -> None:
    """max_steps above the cap is cut to it: the run stops at the cap, memory bounded."""
    with served("--workers", "1", "--max-steps", "20000") as (url, proc):
        # 20 s in steps of at most 1 ms needs more than 20,000 steps: the run is stopped
        # at the cap (17 s in) and answered as a failed run, not run on to its end
        r = _run(url, ["simulation.t_end=20", "simulation.max_step=1e-3"])
        assert r.status_code == 422, r.text
        assert "the maximum number of steps was reached" in r.json()["error"], r.text
        rss, _ = tree_rss(proc.pid)
        assert rss < 1.5 * 2**30


# ------------------------------------------------------------------ item 8: a worker killed
def test_a_killed_worker_costs_no_other_request_and_its_own_is_retried() -> None:
    medium = ["simulation.solver='reference'", "simulation.t_end=1.5"]  # about 3 s
    with served("--workers", "2") as (url, _):
        assert _wait(lambda: _limits(url)["idle_workers"] == 2, 60)  # both started
        pids = _limits(url)["worker_pids"]
        with ThreadPoolExecutor(2) as pool:
            futures = [pool.submit(_run, url, medium) for _ in range(2)]
            assert _wait(lambda: _limits(url)["pending"] == 2, 10)
            time.sleep(0.5)
            os.kill(pids[0], signal.SIGKILL)
            answers = [f.result() for f in futures]
        assert [a.status_code for a in answers] == [200, 200], [a.text[:300] for a in answers]
        stats = _limits(url)["pool"]
        assert stats["died"] >= 1 and stats["retried"] >= 1, stats
        assert len(_limits(url)["worker_pids"]) == 2


# ------------------------------------------------------------------ item 9: no 500s
def test_a_deeply_nested_body_is_a_400(shared: str) -> None:
    url = shared
    text = '{"scenario": "paper", "overrides": ' + "[" * 30000 + "]" * 30000 + "}"
    r = httpx.post(f"{url}/api/run", content=text,
                   headers={"content-type": "application/json"}, timeout=30)
    assert r.status_code in (400, 413), r.text


@pytest.mark.parametrize("override", [
    "control.controller=1", "control.controller='nope'", "control.valve=3",
    "control.valve='nope'", "control.seed=-1", "control.setpoint=3",
    "control.setpoint=[1]", "schedule.valve=3", "schedule.valve={initial=9}",
])
def test_validate_and_run_agree_and_refuse_with_a_4xx(override: str) -> None:
    pid = str(ROOT / "examples" / "control" / "position_pid.toml")
    from pneumo.teaching.catalogue import catalogue

    app = create_app(catalogue([ROOT / "examples"]), Limits(workers=1))
    entry = next(e.id for e in app.state.service.entries.values() if str(e.path) == pid)
    with TestClient(app, base_url="http://127.0.0.1") as client:
        for scenario in ("S1", entry):
            body = {"scenario": scenario, "overrides": [override]}
            v = client.post("/api/validate", json=body).json()
            for route in ("/api/run", "/api/csv"):
                r = client.post(route, json=body)
                assert 400 <= r.status_code < 500 or (r.status_code == 200 and v["ok"]), \
                    (route, r.status_code, r.text[:300])
                if r.status_code != 200:
                    assert not v["ok"] and r.json()["error"] == v["error"]


# ------------------------------------------------------------------ item 10: shutdown
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_during_a_run_is_prompt_and_takes_the_workers(sig: int) -> None:
    with served("--workers", "2") as (url, proc):
        pids = _limits(url)["worker_pids"]
        with ThreadPoolExecutor(1) as pool:
            pool.submit(_run, url, HEAVY, "paper", 60)
            assert _wait(lambda: _limits(url)["pending"] == 1, 10)
            started = time.perf_counter()
            proc.send_signal(sig)
            proc.wait(timeout=20)
            took = time.perf_counter() - started
        assert took < 10, took
        survived = not _wait(lambda: not any(_alive(p) for p in pids), 5)
        for pid in pids:  # a failing run of this test leaves no orphans behind
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        assert not survived, "workers outlived the server"


# ------------------------------------------------------------------ item 11: cross-site
def test_cross_site_requests_are_refused(shared: str) -> None:
    url = shared
    body = '{"scenario": "S1", "overrides": []}'
    plain = httpx.post(f"{url}/api/run", content=body,
                       headers={"content-type": "text/plain"})
    assert plain.status_code == 415
    port = url.rsplit(":", 1)[1]
    rebound = httpx.get(f"{url}/api/scenarios", headers={"host": f"evil.example:{port}"})
    assert rebound.status_code == 421
    foreign = httpx.post(f"{url}/api/run", content=body, headers={
        "content-type": "application/json", "origin": "http://evil.example"})
    assert foreign.status_code == 403
    own = httpx.post(f"{url}/api/run", content=body, headers={
        "content-type": "application/json", "origin": url})
    assert own.status_code == 200
    assert httpx.get(f"{url}/api/scenarios",
                     headers={"host": f"localhost:{port}"}).status_code == 200


def test_a_non_loopback_address_is_warned_about_in_one_line() -> None:
    proc = subprocess.Popen([sys.executable, "-m", "pneumo", "serve", "--host", "0.0.0.0",
                             "--port", "0", "--workers", "1"], env=dict(os.environ), cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and "serving on" in proc.stdout.readline()
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    warnings = [line for line in err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "0.0.0.0" in warnings[0]


# ------------------------------------------------------------------ item 12: slow clients
def test_slow_clients_are_timed_out_and_logged_in_one_line() -> None:
    with served("--workers", "1", "--client-timeout", "1.5") as (url, proc):
        host, port = url.removeprefix("http://").rsplit(":", 1)
        socks = []
        for _ in range(32):
            s = socket.create_connection((host, int(port)))
            s.sendall(b"POST /api/run HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # never finished
            socks.append(s)
        started = time.perf_counter()
        closed = 0
        for s in socks:
            s.settimeout(15)
            try:
                closed += s.recv(1) == b""
            except (ConnectionResetError, TimeoutError):
                closed += 1
            s.close()
        took = time.perf_counter() - started
        assert closed == 32 and took < 8, (closed, took)
        # a client that sends its head but never its whole body
        s = socket.create_connection((host, int(port)))
        s.sendall(b"POST /api/run HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
                  b"application/json\r\nContent-Length: 100\r\n\r\n{")
        s.settimeout(15)
        answer = s.recv(4096)
        s.close()
        assert b"408" in answer.split(b"\r\n")[0], answer[:200]
        assert _run(url, [], scenario="S1").status_code == 200
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    assert "Traceback" not in err, err[-3000:]
    assert "no whole request" in err


def test_limits_are_listed(shared: str) -> None:
    lim = _limits(shared)
    for key in ("max_seconds", "max_steps", "max_values", "max_answer", "worker_pids"):
        assert key in lim


# ------------------------------------------------------------------ under load
def test_limits_hold_under_load() -> None:
    """Two runs over budget, a client that leaves and 24 ordinary requests at once: the
    ordinary ones are all answered, the others stopped, memory and time bounded."""
    with served("--workers", "2", "--max-seconds", "3") as (url, proc):

        def one(k: int) -> tuple[str, int, float]:
            started = time.perf_counter()
            if k < 2:
                kind, r = "heavy", _run(url, HEAVY)
            elif k == 2:
                try:
                    _run(url, HEAVY, timeout=1.0)
                    kind, status = "gone", 200
                except httpx.TimeoutException:
                    kind, status = "gone", 0
                return kind, status, time.perf_counter() - started
            elif k % 4 == 0:
                kind, r = "csv", httpx.post(f"{url}/api/csv", timeout=120, json={
                    "scenario": "S1", "overrides": []})
            else:
                kind, r = "run", _run(url, [f"components.load.mass={k} kg"])
            return kind, r.status_code, time.perf_counter() - started

        started = time.perf_counter()
        peak = 0
        with ThreadPoolExecutor(27) as pool:
            futures = [pool.submit(one, k) for k in range(27)]
            while not all(f.done() for f in futures):
                peak = max(peak, tree_rss(proc.pid)[0])
                time.sleep(0.2)
            answers = [f.result() for f in futures]
        elapsed = time.perf_counter() - started
        stats = _limits(url)["pool"]
    by_kind: dict[str, list[int]] = {}
    for kind, status, _ in answers:
        by_kind.setdefault(kind, []).append(status)
    assert by_kind["heavy"] == [503, 503]
    assert by_kind["gone"] == [0]
    assert set(by_kind["run"]) == {200} and set(by_kind["csv"]) == {200}, by_kind
    assert stats["killed_over_budget"] == 2
    assert elapsed < 60 and peak < 1.5 * 2**30
    print(f"\nunder load: 27 requests in {elapsed:.1f} s, {len(by_kind['run'])} runs and "
          f"{len(by_kind['csv'])} CSV answered 200, 2 over budget stopped (503), 1 client gone; "
          f"server tree peak {peak / 2**20:.0f} MiB; pool {stats}")


def test_a_worker_that_runs_out_of_its_memory_answers_413_and_lives_on() -> None:
    import asyncio

    from pneumo.teaching.pool import WorkerPool

    async def scenario() -> tuple[dict, dict, list[int], list[int]]:
        pool = WorkerPool(1, memory=768 * 2**20)
        pool.start()
        try:
            before = pool.pids()
            big = await pool.run(bytearray, (2 * 2**30,), 60)  # 2 GiB in a 768 MiB worker
            small = await pool.run(len, ("fine",), 60)
            return big, small, before, pool.pids()
        finally:
            pool.stop()

    big, small, before, after = asyncio.run(scenario())
    assert big["ok"] is False and big["status"] == 413 and "memory" in big["error"]
    assert small == 4 and before == after  # the same worker served the next request
