"""``pneumo serve``: the API (schema, runs, errors, caps, downloads) and a real server, loaded."""

from __future__ import annotations

import socket
import time
import tomllib
import warnings
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

with warnings.catch_warnings():  # starlette's note on httpx versions
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

import pneumo
from pneumo.cli import main
from pneumo.teaching.catalogue import catalogue
from pneumo.teaching.jobs import Limits
from pneumo.teaching.server import create_app, static_folder
from serving import ROOT, served, tree_rss

BAD_BORE = "components.cylinder.bore=-5 mm"


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    app = create_app(catalogue([ROOT / "examples"]), Limits(workers=1, max_time=5.0))
    with TestClient(app, base_url="http://127.0.0.1") as c:
        yield c


def _field(form: dict, key: str) -> dict:
    return next(f for g in form["groups"] for f in g["fields"] if f["key"] == key)


def test_page_and_its_files_are_served_from_the_package(client: TestClient) -> None:
    page = client.get("/")
    assert page.status_code == 200 and "app.js" in page.text
    for name in ("app.js", "style.css", "uPlot.iife.min.js", "uPlot.min.css"):
        assert client.get(f"/static/{name}").status_code == 200
    assert "1.6.32" in (static_folder() / "NOTICE.md").read_text()
    # nothing from the internet: no http(s) URL is loaded by the page
    for name in ("index.html", "app.js", "style.css"):
        text = (static_folder() / name).read_text()
        assert "https://" not in text and "http://" not in text.replace(
            "http://www.w3.org/2000/svg", "")


def test_scenarios_list_presets_and_examples(client: TestClient) -> None:
    body = client.get("/api/scenarios").json()
    ids = [s["id"] for s in body["scenarios"]]
    assert body["default"] == "paper"
    assert {"paper", "S1", "S9", "examples/seed/paper_buffer"} <= set(ids)
    assert not any("tank_blowdown" in i for i in ids)  # no cylinder to animate
    controls = sorted((ROOT / "examples" / "control").glob("*.toml"))
    assert {f"examples/control/{p.stem}" for p in controls} <= set(ids)


def test_a_closed_loop_example_runs_on_the_page(client: TestClient) -> None:
    if not (ROOT / "examples" / "control" / "position_pid.toml").is_file():
        pytest.skip("no examples/control/position_pid.toml in this checkout")
    r = client.post("/api/run", json={"scenario": "examples/control/position_pid"})
    assert r.status_code == 200
    assert r.json()["data"]["valve"]["positions"] == ["extend", "centre", "retract"]


def test_schema_has_units_and_ranges(client: TestClient) -> None:
    body = client.get("/api/schema", params={"scenario": "paper"}).json()
    bore = _field(body["form"], "components.cylinder.bore")
    assert bore["value"] == "80 mm"
    assert bore["si_unit"] == "m" and bore["display_unit"] == "mm"
    assert bore["bounds"] == {"gt": 0.0} and bore["range"] == "> 0 m, at most 10 m"
    assert "mm" in bore["units"]
    mass = _field(body["form"], "components.load.mass")
    assert mass["si_unit"] == "kg" and mass["value"] == "5 kg"
    b = _field(body["form"], "components.valve.flow.b")
    assert b["range"] == ">= 0, < 1"
    mode = _field(body["form"], "components.regulator.mode")
    assert mode["kind"] == "choice" and mode["choices"] == ["dynamic", "fixed", "proportional"]
    assert client.get("/api/schema", params={"scenario": "nope"}).status_code == 404


def test_run_returns_the_cut_away_signals(client: TestClient) -> None:
    r = client.post("/api/run", json={"scenario": "paper", "overrides": []})
    assert r.status_code == 200
    body = r.json()
    d = body["data"]
    assert len(d["t"]) == len(d["x"]) == len(d["pA"]) == body["samples"]
    assert d["geometry"]["bore"] == pytest.approx(0.08)
    assert d["valve"]["positions"] == ["extend", "retract"]
    assert max(d["x"]) == pytest.approx(0.4, abs=1e-3)
    assert body["metrics"]["t_extend"] > 0


def test_invalid_value_gives_the_command_lines_message(
        client: TestClient, capsys: pytest.CaptureFixture[str]) -> None:
    r = client.post("/api/run", json={"scenario": "paper", "overrides": [BAD_BORE]})
    assert r.status_code == 400
    assert main(["run", "paper", "--set", BAD_BORE]) == 2
    cli = capsys.readouterr().err.strip().removeprefix("pneumo: error: ")
    assert r.json()["error"] == cli
    assert r.json()["key"] == "components.cylinder.bore"
    check = client.post("/api/validate", json={"scenario": "paper", "overrides": [BAD_BORE]})
    assert check.status_code == 200
    assert check.json() == {"ok": False, "error": cli, "key": "components.cylinder.bore"}
    good = client.post("/api/validate", json={"scenario": "paper",
                                              "overrides": ["components.cylinder.bore=63 mm"]})
    assert good.json() == {"ok": True}


@pytest.mark.parametrize(("body", "status", "words"), [
    ({"scenario": "paper", "overrides": ["simulation.t_end=10 s"]}, 400, "at most 5 s"),
    ({"scenario": "../../etc/passwd"}, 404, "not one of this server's scenarios"),
    ({"scenario": "paper", "overrides": "x=1"}, 400, "list of KEY=VALUE"),
    ({"scenario": "paper", "overrides": ["a=1"] * 201}, 413, "at most 200"),
    ({"scenario": "paper", "overrides": ["scenario.name=" + "x" * 70_000]}, 413, "body"),
])
def test_caps_and_bad_requests_are_refused_clearly(client: TestClient, body: dict, status: int,
                                                   words: str) -> None:
    r = client.post("/api/run", json=body)
    assert r.status_code == status
    assert words in r.json()["error"]


def test_output_size_cap() -> None:
    with TestClient(create_app(limits=Limits(workers=1, max_points=100)),
                    base_url="http://127.0.0.1") as small:
        r = small.post("/api/run", json={"scenario": "paper"})
    assert r.status_code == 413
    assert "more than this server's 100" in r.json()["error"]


def test_csv_is_what_pneumo_run_writes(client: TestClient, tmp_path: Path) -> None:
    r = client.post("/api/csv", json={"scenario": "paper", "overrides": ["components.load.mass=8"]})
    assert r.status_code == 200
    assert r.headers["content-disposition"] == 'attachment; filename="paper.csv"'
    ref = tmp_path / "ref.csv"
    assert main(["run", "paper", "-q", "--set", "components.load.mass=8", "--csv", str(ref)]) == 0
    assert r.text == ref.read_text()


def test_scenario_download_runs_with_pneumo_run(client: TestClient, tmp_path: Path) -> None:
    r = client.post("/api/scenario", json={"scenario": "examples/seed/paper_buffer",
                                           "overrides": ["components.load.mass=20 kg"]})
    assert r.status_code == 200
    path = tmp_path / "paper_buffer.toml"
    path.write_text(r.text)
    assert tomllib.loads(r.text)["components"]["load"]["mass"] == "20 kg"
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["run", str(path), "-q", "--csv", str(a)]) == 0
    assert main(["run", str(ROOT / "examples/seed/paper_buffer.toml"), "-q", "--set",
                 "components.load.mass=20 kg", "--csv", str(b)]) == 0
    assert a.read_text() == b.read_text()


def test_port_in_use_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["serve", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "already in use" in err


#: the memory of the server tree after twenty runs, as docs/teaching.md states it [MiB]
DOCUMENTED_MIB = 440


def test_the_documented_memory_figure_is_the_one_tested() -> None:
    text = (ROOT / "docs" / "teaching.md").read_text()
    assert f"{DOCUMENTED_MIB} MiB" in text


def test_twenty_simultaneous_runs_on_a_real_server() -> None:
    """20 runs at once against ``pneumo serve`` on loopback: all answered, each its own."""
    with served("--workers", "2") as (url, proc):
        rss_idle, _ = tree_rss(proc.pid)

        def one(k: int) -> tuple[int, dict]:
            r = httpx.post(f"{url}/api/run", timeout=300, json={
                "scenario": "paper", "overrides": [f"components.load.mass={5 + k} kg"]})
            return r.status_code, r.json()

        started = time.perf_counter()
        with ThreadPoolExecutor(20) as pool:
            answers = list(pool.map(one, range(20)))
        elapsed = time.perf_counter() - started
        rss_busy, processes = tree_rss(proc.pid)
        limits = httpx.get(f"{url}/api/limits").json()
    assert [status for status, _ in answers] == [200] * 20
    assert [body["data"]["geometry"]["mass"] for _, body in answers] == [5.0 + k
                                                                         for k in range(20)]
    # each answer is its own run: the same figures as that run made here
    for k, (_, body) in enumerate(answers):
        expected = pneumo.load("paper", [f"components.load.mass={5 + k} kg"]).run()
        assert body["metrics"]["t_extend"] == expected.metrics()["t_extend"]
        assert body["data"]["x"] == expected["cylinder.x"].tolist()
    assert limits["pending"] == 0
    # memory bounded: the server and its 2 workers (plus multiprocessing's resource
    # tracker); docs/teaching.md gives 440 MiB as measured, bounded here with a 25 % margin
    assert processes <= 4
    assert rss_busy < 1.25 * DOCUMENTED_MIB * 2**20
    print(f"\n20 runs answered in {elapsed:.2f} s; server tree {rss_idle / 2**20:.0f} MiB "
          f"idle, {rss_busy / 2**20:.0f} MiB after, {processes} processes")
