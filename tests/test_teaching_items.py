"""The teaching page as a teacher tries it: fixed colours, control fields, schedules, lists.

Server-side (FastAPI's test client); the browser side is in test_browser.py.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

import pneumo
from pneumo.teaching.catalogue import catalogue
from pneumo.teaching.jobs import Limits
from pneumo.teaching.server import create_app

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    app = create_app(catalogue([ROOT / "examples"]), Limits(workers=1, max_time=5.0))
    with TestClient(app, base_url="http://127.0.0.1") as c:
        yield c


def _fields(form: dict) -> dict[str, dict]:
    return {f["key"]: f for g in form["groups"] for f in g["fields"]}


def test_examples_do_not_list_the_built_in_scenarios_twice() -> None:
    entries = catalogue([ROOT / "examples"])
    paths = [e.path.resolve() for e in entries.values()]
    assert len(paths) == len(set(paths))
    assert "S1" in entries and "examples/reference/S1" not in entries
    assert "paper" in entries and "examples/seed/paper" not in entries
    assert "examples/seed/paper_buffer" in entries


def test_a_link_to_a_checkouts_copy_of_a_built_in_is_listed_once(tmp_path: Path) -> None:
    """examples/reference links to the checkout's presets; an installed pneumo's are
    elsewhere: the link is still the built-in scenario, listed once."""
    from pneumo.simulation import preset_path

    copy = tmp_path / "checkout" / "S1.toml"
    copy.parent.mkdir()
    copy.write_bytes(preset_path("S1").read_bytes())
    (tmp_path / "examples" / "reference").mkdir(parents=True)
    (tmp_path / "examples" / "reference" / "S1.toml").symlink_to(copy)
    (tmp_path / "examples" / "reference" / "S1_heavy.toml").write_bytes(
        copy.read_bytes().replace(b'mass = "5 kg"', b'mass = "6 kg"'))
    entries = catalogue([tmp_path / "examples"])
    assert "S1" in entries and "examples/reference/S1" not in entries
    assert "examples/reference/S1_heavy" in entries  # a file of its own is listed


def test_the_run_carries_its_diagram_and_a_fixed_colour_scale(client: TestClient) -> None:
    runs = [client.post("/api/run", json={"scenario": "paper", "overrides": o}).json()
            for o in ([], ["components.load.mass=30"])]
    for body in runs:
        data = body["data"]
        assert data["p_range"] == [1e5, 9e5]
        sch = data["schematic"]
        root = ET.fromstring(sch["svg"])
        names = {g.get("data-name") for g in root.iter("{http://www.w3.org/2000/svg}g")
                 if g.get("class") == "component"}
        assert names == set(pneumo.load("paper").scenario.components)
        n = len(data["t"])
        assert len(sch["sliders"]["valve"]) == n and len(sch["pistons"]["cylinder"]) == n
        assert all(len(v) == n for v in sch["pressures"].values())
        assert sch["range"] == [1.0, 9.0]
    # the two runs differ, their colour scale does not
    assert runs[0]["data"]["x"] != runs[1]["data"]["x"]


def test_control_gains_set_points_and_schedules_are_fields(client: TestClient) -> None:
    form = client.get("/api/schema", params={"scenario": "examples/control/position_pid"}
                      ).json()["form"]
    fields = _fields(form)
    sp = fields["control.setpoint"]
    assert sp["kind"] == "timeline" and sp["value"] == "0 s: 100 mm; 1 s: 300 mm"
    assert fields["control.gains.kp"]["value"] == "30000.0"
    assert "control.gains.A_cap" not in fields  # a property of the cylinder, not a gain
    assert "schedule.valve.initial" not in fields  # the controller drives this valve
    # a changed gain and set-point run, and are refused as on the command line
    body = {"scenario": "examples/control/position_pid",
            "overrides": ['control.setpoint=[{ t = "0 s", value = "200 mm" }]',
                          "control.gains.kp=20000"]}
    run = client.post("/api/run", json=body).json()
    control = run["control"]
    assert control["dimension"] == "length"
    assert control["setpoint"][-1] == pytest.approx(0.2)
    assert run["data"]["x"][-1] == pytest.approx(0.2, abs=2e-3)
    assert {c["valve"] for c in run["commands"]} == {"valve"}
    assert run["positions"]["valve"] == ["extend", "centre", "retract"]
    bad = client.post("/api/run", json={"scenario": "examples/control/position_pid",
                                        "overrides": ["control.gains.kp=-1"]})
    assert bad.status_code == 400 and bad.json()["key"] == "control.gains.kp"


def test_schedules_are_editable(client: TestClient) -> None:
    fields = _fields(client.get("/api/schema", params={"scenario": "paper"}).json()["form"])
    assert fields["schedule.valve.initial"]["choices"] == ["extend", "retract"]
    assert fields["schedule.valve.switch"]["value"] == "0 s: extend; 1 s: retract"
    body = {"scenario": "paper", "overrides": [
        'schedule.valve.switch=[{ t = "0 s", position = "extend" }, '
        '{ t = "0.5 s", position = "retract" }]']}
    run = client.post("/api/run", json=body).json()
    assert [c["t"] for c in run["commands"] if c["t"] > 0] == [0.5]
    bad = client.post("/api/validate", json={"scenario": "paper", "overrides": [
        'schedule.valve.switch=[{ t = "0 s", position = "sideways" }]']}).json()
    assert not bad["ok"] and bad["key"].startswith("schedule.valve.switch")


def test_x0_may_lie_from_zero_to_the_stroke(client: TestClient) -> None:
    fields = _fields(client.get("/api/schema", params={"scenario": "paper"}).json()["form"])
    x0 = fields["components.cylinder.x0"]
    assert x0["range"] == "0 to 0.4 m" and x0["bounds"] == {"ge": 0.0, "le": 0.4}
    fields = _fields(client.get("/api/schema", params={
        "scenario": "examples/components/single_acting"}).json()["form"])
    assert fields["components.cylinder.x0"]["range"] == "0 to 0.05 m"


def test_run_plot_of_a_control_scenario_shows_set_point_and_commands(tmp_path: Path) -> None:
    sim = pneumo.load(ROOT / "examples" / "control" / "speed_pwm.toml")
    fig = sim.run().plot()
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["pressure [bar abs]", "position [mm]", "velocity [m/s]", "valve command"]
    assert "set-point" in [line.get_label() for line in fig.axes[2].lines]
    ticks = [t.get_text() for t in fig.axes[3].get_yticklabels()]
    assert "valve: extend" in ticks
    fig = pneumo.load(ROOT / "examples" / "control" / "position_pid.toml").run().plot()
    assert "set-point" in [line.get_label() for line in fig.axes[1].lines]
    assert fig.axes[-1].get_ylabel() == "valve command"
    fig = pneumo.load("paper").run().plot()  # a scheduled run keeps its two plots
    assert len(fig.axes) == 2


def test_the_diagram_downloads_as_pneumo_schematic_writes_it(client: TestClient,
                                                             tmp_path: Path) -> None:
    from pneumo.cli import main

    body = {"scenario": "paper", "overrides": ["components.cylinder.bore=63 mm"]}
    r = client.post("/api/schematic", json=body)
    assert r.status_code == 200 and r.headers["content-type"].startswith("image/svg+xml")
    assert 'filename="paper.svg"' in r.headers["content-disposition"]
    out = tmp_path / "paper.svg"
    assert main(["schematic", "paper", "-o", str(out), "-q", "--set",
                 "components.cylinder.bore=63 mm"]) == 0
    assert r.text == out.read_text()
    assert "63 mm bore" in r.text
    bad = client.post("/api/schematic", json={"scenario": "paper",
                                              "overrides": ["components.cylinder.bore=-1 mm"]})
    assert bad.status_code == 400 and bad.json()["key"] == "components.cylinder.bore"
