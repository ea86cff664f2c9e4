"""``pneumo schematic``: every example's circuit drawn, its SVG structure checked.

For every scenario in examples/ and every built-in one: one component group
per component with a port marker per port, one connection group per
connection whose lines reach every port it joins and form one net, no two
connections crossing, and each valve's squares matching its catalogue (the
square shown sits on the ports, an arrow per open path, a T per blocked port).
Then every component type of pneumo, and the command line's errors.
"""

from __future__ import annotations

import itertools
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

import pneumo
from pneumo.cli import main
from pneumo.components import COMPONENT_TYPES
from pneumo.components.valve_types import VALVES
from pneumo.schematic import diagram_of, to_svg
from pneumo.schematic.layout import resolve
from pneumo.schematic.symbols import PORT_NUMBERS, SQUARE

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted(p for p in (ROOT / "examples").rglob("*.toml"))
NS = {"s": "http://www.w3.org/2000/svg"}
Seg = tuple[tuple[float, float], tuple[float, float]]


def _cls(el: ET.Element) -> str:
    return el.get("class", "")


def _points(el: ET.Element) -> list[tuple[float, float]]:
    return [(float(a), float(b)) for a, b in
            (p.split(",") for p in (el.get("points") or "").split())]


def _translate(el: ET.Element) -> float:
    m = re.match(r"translate\(([-\d.]+),([-\d.]+)\)", el.get("transform", ""))
    return float(m.group(1)) if m else 0.0


def _segments(group: ET.Element) -> list[Seg]:
    out = []
    for line in group.iter(f"{{{NS['s']}}}polyline"):
        pts = _points(line)
        out += list(itertools.pairwise(pts))
    return out


def _on(p: tuple[float, float], seg: Seg, tol: float = 0.02) -> bool:
    (x0, y0), (x1, y1) = seg
    if abs(x0 - x1) < tol:
        return abs(p[0] - x0) < tol and min(y0, y1) - tol <= p[1] <= max(y0, y1) + tol
    if abs(y0 - y1) < tol:
        return abs(p[1] - y0) < tol and min(x0, x1) - tol <= p[0] <= max(x0, x1) + tol
    return min(abs(p[0] - x0) + abs(p[1] - y0), abs(p[0] - x1) + abs(p[1] - y1)) < tol


def _cross(a: Seg, b: Seg) -> bool:
    """A horizontal and a vertical segment crossing strictly inside both."""
    for h, v in ((a, b), (b, a)):
        (hx0, hy), (hx1, hy1) = h
        (vx, vy0), (vx1, vy1) = v
        if (abs(hy - hy1) < 1e-6 and abs(vx - vx1) < 1e-6 and abs(hx0 - hx1) > 1e-6
                and min(hx0, hx1) + 0.5 < vx < max(hx0, hx1) - 0.5
                and min(vy0, vy1) + 0.5 < hy < max(vy0, vy1) - 0.5):
            return True
    return False


def _svg(source: Any) -> tuple[Any, ET.Element]:
    diagram = diagram_of(source)
    return diagram, ET.fromstring(to_svg(diagram, standalone=False))


def _check_svg(sim: Any, root: ET.Element, diagram: Any) -> None:
    scenario = sim.scenario
    comps = scenario.components
    groups = {g.get("data-name"): g for g in root.iter(f"{{{NS['s']}}}g")
              if _cls(g) == "component"}
    assert set(groups) == set(comps)
    ports: dict[str, tuple[float, float]] = {}
    for name, comp in comps.items():
        g = groups[name]
        assert g.get("data-type") == comp.type_name
        markers = {c.get("data-port"): (float(c.get("cx", "nan")), float(c.get("cy", "nan")))
                   for c in g.iter(f"{{{NS['s']}}}circle") if _cls(c) == "port"}
        assert set(markers) == set(comp.ports), name
        ports.update({f"{name}.{p}": xy for p, xy in markers.items()})
        assert any(_cls(t) == "name" and t.text and t.text.startswith(name)
                   for t in g.iter(f"{{{NS['s']}}}text")), name
    conns = [g for g in root.iter(f"{{{NS['s']}}}g") if _cls(g) == "connection"]
    assert [int(g.get("data-connection", "-1")) for g in conns] == list(
        range(len(scenario.connections)))
    all_segments: list[tuple[int, Seg]] = []
    for k, (g, conn) in enumerate(zip(conns, scenario.connections, strict=True)):
        eps = [str(resolve(e, comps, "", "")) for e in conn]
        assert g.get("data-endpoints", "").split() == eps
        segs = _segments(g)
        assert segs, f"connection {k} has no line"
        for ep in eps:  # every port it joins is the end of one of its lines
            assert any(ports[ep] in seg for seg in segs), (k, ep, ports[ep])
        # the lines form one net: every segment reached from the first through touching ends
        reached = {0}
        grew = True
        while grew:
            grew = False
            for i, s in enumerate(segs):
                if i in reached:
                    continue
                if any(_on(end, segs[j]) or _on(e2, s) for j in reached for end in s
                       for e2 in segs[j]):
                    reached.add(i)
                    grew = True
        assert reached == set(range(len(segs))), f"connection {k} is not one net"
        all_segments += [(k, s) for s in segs]
    crossings = [(i, j) for n, (i, a) in enumerate(all_segments)
                 for j, b in all_segments[n + 1:] if i != j and _cross(a, b)]
    assert len(crossings) <= _unavoidable(scenario, comps, diagram), (
        f"lines of connections cross: {crossings}")


def _unavoidable(scenario: Any, comps: Any, diagram: Any) -> int:
    """Crossings the circuit forces: a connection joining two ports on one side of a
    symbol with another connection's port between them (a 5/2 valve's two exhausts
    joined to one silencer, with the supply port between them), one each."""
    net_of = {str(resolve(e, comps, "", "")): k for k, conn in enumerate(scenario.connections)
              for e in conn}
    count = 0
    for name, pl in diagram.components.items():
        for facing in ("up", "down"):
            side = sorted((p.x, net_of[f"{name}.{port}"]) for port, p in pl.ports.items()
                          if p.facing == facing and f"{name}.{port}" in net_of)
            for net in {k for _, k in side}:
                xs = [x for x, k in side if k == net]
                if any(min(xs) < x < max(xs) and k != net for x, k in side):
                    count += 1
    return count


def _check_valves(sim: Any, diagram: Any, root: ET.Element) -> None:
    """Each valve: a square per position, the shown one on the ports, arrows = open paths."""
    for name, comp in sim.scenario.components.items():
        if not isinstance(getattr(comp, "positions", None), dict):
            continue
        group = next(g for g in root.iter(f"{{{NS['s']}}}g") if g.get("data-name") == name)
        sliders = [g for g in group.iter(f"{{{NS['s']}}}g") if _cls(g) == "slider"]
        placed = diagram.components[name]
        if comp.type_name == "valve_pair_5_2":
            assert len(sliders) == 2
            continue
        (slider,) = sliders
        squares = [g for g in slider if _cls(g) == "position"]
        assert [g.get("data-position") for g in squares] == list(comp.positions)
        schedule = sim.scenario.schedule.get(name)
        if schedule is not None:
            shown = comp.schedule_names().get(schedule.initial, schedule.initial)
        else:  # a valve a controller drives has none: the rest position, centre or first
            names, rest = list(comp.positions), comp.rest()
            shown = rest if rest is not None else names[1] if len(names) == 3 else names[0]
        dx = _translate(slider)
        for sq in squares:
            pos = sq.get("data-position")
            polys = list(sq.iter(f"{{{NS['s']}}}polygon"))
            outline = _points(polys[0])
            x0 = min(x for x, _ in outline) + dx
            heads = [p for p in polys[1:] if p.get("fill") == "#000"]
            assert len(heads) == len(comp.positions[pos]), (name, pos)
            used = {port for path in comp.positions[pos] for port in comp.paths[path]}
            blocked = [port for port in comp.ports if port not in used]
            lines = list(sq.iter(f"{{{NS['s']}}}polyline"))
            assert len(lines) == len(comp.positions[pos]) + 2 * len(blocked), (name, pos)
            if pos == shown:
                for port in comp.ports:
                    x, _ = placed.ports[port].x, placed.ports[port].y
                    assert x0 < x < x0 + SQUARE, (name, port)
        for port in comp.ports:
            label = next(t for t in group.iter(f"{{{NS['s']}}}text")
                         if _cls(t) == "port-label" and t.get("data-port") == port)
            assert label.text == PORT_NUMBERS[port]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_every_example_draws_every_component_and_a_line_per_connection(path: Path) -> None:
    sim = pneumo.load(path)
    diagram, root = _svg(sim)
    _check_svg(sim, root, diagram)
    _check_valves(sim, diagram, root)
    # the actuators at the top, every supply below every valve (ISO 1219-2)
    rows = {n: pl.row for n, pl in diagram.components.items()}
    types = {n: pl.type_name for n, pl in diagram.components.items()}
    valves = [rows[n] for n in rows if types[n] in VALVES]
    supplies = [rows[n] for n in rows if types[n] in ("source", "bottle")]
    actuators = [rows[n] for n in rows if types[n].startswith("cylinder")]
    if actuators:  # a circuit of regulators feeding the chambers has no valve
        assert max(actuators) == 0 and all(row > 0 for row in valves)
    if valves and supplies:
        assert min(supplies) > max(valves)


@pytest.mark.parametrize("name", list(pneumo.presets()))
def test_every_built_in_scenario_draws(name: str) -> None:
    sim = pneumo.load(name)
    diagram, root = _svg(sim)
    _check_svg(sim, root, diagram)
    _check_valves(sim, diagram, root)


def _valve_circuit(kind: str) -> str:
    """A scenario with one valve of ``kind`` driving a cylinder, every port connected."""
    valve = VALVES[kind]
    ports = set(valve.ports)
    double = "B" in ports
    extra = ""
    if kind in ("valve_4_2", "valve_5_2"):
        extra = 'actuation = "monostable"\n'
    initial = next(iter(valve.positions))
    if kind == "valve_5_3_proportional":
        extra = 'natural_frequency = "100 Hz"\n'
        initial = "0"  # a proportional valve's schedule gives commands
    lines = ['["supply", "valve.P"]', '["valve.A", "cylinder.A"]', '["cylinder.rod", "load.rod"]']
    if double:
        lines.append('["valve.B", "cylinder.B"]')
    exhausts = sorted(ports & {"R", "RA", "RB"})
    for k, port in enumerate(exhausts):
        lines.append(f'["valve.{port}", "ex{k}"]')
    comps = "\n".join(f'[components.ex{k}]\ntype = "ambient"\n' for k in range(len(exhausts)))
    cyl = ('type = "cylinder"\nrod = "20 mm"\ndead_volume_B = "5 cm^3"\n' if double else
           'type = "cylinder_single"\nrod = "20 mm"\nspring_rate = "500 N/m"\n')
    return f"""
[scenario]
name = "{kind}"
[components.supply]
type = "source"
p = "6 bar abs"
[components.valve]
type = "{kind}"
flow = {{ C = "1 dm^3/(s bar)", b = 0.3 }}
{extra}
[components.cylinder]
{cyl}bore = "50 mm"
stroke = "100 mm"
dead_volume_A = "5 cm^3"
[components.load]
type = "load"
mass = "2 kg"
{comps}
[circuit]
connections = [{", ".join(lines)}]
[schedule.valve]
initial = "{initial}"
"""


@pytest.mark.parametrize("kind", list(VALVES))
def test_every_directional_valve_is_drawn_with_its_squares(kind: str, tmp_path: Path) -> None:
    path = tmp_path / f"{kind}.toml"
    path.write_text(_valve_circuit(kind))
    sim = pneumo.load(path)
    diagram, root = _svg(sim)
    _check_svg(sim, root, diagram)
    _check_valves(sim, diagram, root)
    placed = diagram.components["valve"]
    n_sliders = 2 if kind == "valve_pair_5_2" else 1
    assert len(placed.symbol.sliders) == n_sliders


def test_every_component_type_has_its_own_symbol() -> None:
    """No component type falls back to the generic box: each is in the examples or the
    valve circuits above, and the symbol table names it."""
    from pneumo.schematic.symbols import SYMBOLS

    drawn = set(SYMBOLS) | set(VALVES) | {"cylinder_single"}
    assert set(COMPONENT_TYPES) <= drawn


def test_check_valve_and_bottle_circuit(tmp_path: Path) -> None:
    path = tmp_path / "check.toml"
    path.write_text(_valve_circuit("valve_3_2").replace(
        '[components.supply]\ntype = "source"\np = "6 bar abs"',
        '[components.supply]\ntype = "bottle"\nV = "1 L"\np = "6 bar abs"\n'
        '[components.cv]\ntype = "check_valve"\nflow = { C = "1 dm^3/(s bar)", b = 0.3 }\n'
        '[components.tank]\ntype = "tank"\nV = "0.5 L"\np = "6 bar abs"'
    ).replace('["supply", "valve.P"]', '["supply", "cv.in"], ["cv.out", "tank", "valve.P"]'))
    sim = pneumo.load(path)
    diagram, root = _svg(sim)
    _check_svg(sim, root, diagram)
    rows = {n: pl.row for n, pl in diagram.components.items()}
    assert rows["cylinder"] < rows["valve"] < rows["cv"] < rows["supply"]


def test_svg_and_png_from_the_command_line(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    svg, png = tmp_path / "paper.svg", tmp_path / "paper.png"
    assert main(["schematic", "paper", "-o", str(svg)]) == 0
    assert "10 components, 10 connections" in capsys.readouterr().out
    root = ET.parse(svg).getroot()
    width, height = float(root.get("width", "0")), float(root.get("height", "0"))
    assert main(["schematic", "paper", "-o", str(png), "-q", "--letters"]) == 0
    assert capsys.readouterr().out == ""
    with Image.open(png) as im:
        assert im.format == "PNG"
        assert abs(im.width - width) <= 1 and abs(im.height - height) <= 1
        # lines and symbols are drawn: a good share of the pixels is dark
        grey = im.convert("L")
        dark = int((np.asarray(grey) < 128).sum())
        assert dark > 0.01 * im.width * im.height
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper.png", "paper.svg"]


def test_letters_label_the_valve_ports_p_a_b_r_s() -> None:
    text = to_svg(diagram_of("paper", letters=True))
    labels = re.findall(r'class="port-label" data-port="(\w+)"[^>]*>(\w+)<', text)
    assert ("RA", "R") in labels and ("RB", "S") in labels and ("P", "P") in labels


@pytest.mark.parametrize("args, key", [
    (["paper", "-o", "x.pdf"], "-o = "),
    (["paper", "-o", "no/such/folder/x.svg"], "does not exist"),
    (["no_such_scenario", "-o", "x.svg"], "no_such_scenario"),
    (["paper", "-o", "x.svg", "--set", "components.valve.type=valve_9_9"],
     "components.valve.type"),
])
def test_bad_input_is_one_line_and_exit_2(args: list[str], key: str, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str],
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["schematic", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and key in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_bad_connection_names_the_key(tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(_valve_circuit("valve_3_2").replace('"valve.A", "cylinder.A"',
                                                        '"valve.A", "cylinder.Q"'))
    assert main(["schematic", str(path), "-o", str(tmp_path / "x.svg")]) == 2
    err = capsys.readouterr().err
    assert "circuit.connections[1]" in err and "cylinder.Q" in err
    assert not (tmp_path / "x.svg").exists()


def _symbol_segments(group: Any, dx: float = 0.0) -> list[Seg]:
    """Every straight piece of every outline and line of a placed symbol, with the
    shifts its groups are drawn with (a valve's squares, a piston)."""
    from pneumo.schematic.shapes import Poly

    dx += group.shift[0]
    out: list[Seg] = []
    for s in group.shapes:
        if isinstance(s, Poly):
            pts = [(x + dx, y) for x, y in s.points]
            if s.closed:
                pts.append(pts[0])
            out += list(itertools.pairwise(pts))
    for child in group.children:
        out += _symbol_segments(child, dx)
    return out


def _near(p: tuple[float, float], seg: Seg, tol: float = 0.05) -> bool:
    (x0, y0), (x1, y1) = seg
    vx, vy = x1 - x0, y1 - y0
    n2 = vx * vx + vy * vy
    u = 0.0 if n2 == 0 else max(0.0, min(1.0, ((p[0] - x0) * vx + (p[1] - y0) * vy) / n2))
    return math.hypot(x0 + u * vx - p[0], y0 + u * vy - p[1]) < tol


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_every_port_sits_on_its_symbol(path: Path) -> None:
    """A line meets a symbol where the symbol has a line or an outline (on a valve, the
    square of the position shown), never in empty space."""
    diagram = diagram_of(pneumo.load(path))
    for name, pl in diagram.components.items():
        segs = _symbol_segments(pl.group)
        for port, at in pl.ports.items():
            x = at.x
            if port == "rod" and pl.symbol.mover is not None:
                x += pl.symbol.mover.shift[0]  # the rod's end moves with the piston
            assert any(_near((x, at.y), s) for s in segs), (name, port, at)
