"""Automatic layout of a circuit diagram: rows as ISO 1219-2 stacks them, lines routed square.

The actuators go in the top row, each with its load beside its rod; every other
component goes as many rows below as it is connections away from an actuator
(breadth first), so the valves sit under the cylinders and the supply at the
bottom.  Exhausts that only serve ports facing up are drawn above them.
Two-port line components (pipes, check and flow-control valves, the regulator)
and the supplies turn over so that their ports face the rows they join.  Within
a row, components are ordered and moved sideways to sit under the ports they
join (so that most lines run straight down).  Each connection is one polyline
net: a vertical stub from every port to a horizontal trunk in the gap between
rows; the trunks of a gap are put on separate tracks, ordered to cross as
little as possible; a connection between ports that face different gaps runs
down a vertical bus beside the components.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from pneumo.errors import CircuitError
from pneumo.schematic.shapes import Group, Point
from pneumo.schematic.symbols import Port, Slider, Symbol, symbol_of

MARGIN = 24.0
H_GAP = 28.0
ROW_GAP = 26.0
TRACK = 9.0
ROD_LINK = 12.0

ACTUATORS = ("cylinder", "cylinder_single")


@dataclass(frozen=True)
class Endpoint:
    """One port of a connection: component and port names."""

    component: str
    port: str

    def __str__(self) -> str:
        return f"{self.component}.{self.port}"


@dataclass
class Placed:
    """A component's symbol placed in the diagram: its origin, flip and ports [px]."""

    name: str
    type_name: str
    symbol: Symbol
    x: float = 0.0
    y: float = 0.0
    flipped: bool = False
    row: int = 0
    group: Group = field(default_factory=Group)
    ports: dict[str, Port] = field(default_factory=dict)
    #: the cylinder whose piston this component moves with (a load), else ""
    follows: str = ""

    def port_at(self, port: str) -> Port:
        """A port in the diagram's frame, facing as drawn."""
        p = self.symbol.ports[port]
        y = self.symbol.height - p.y if self.flipped else p.y
        facing = p.facing
        x = self.x + p.x
        if self.flipped and facing in ("up", "down"):
            facing = "down" if facing == "up" else "up"
        return Port(x, self.y + y, facing, p.label)


@dataclass
class Route:
    """The drawn lines of one connection: polylines [px] and junction dots."""

    index: int
    endpoints: list[Endpoint]
    kind: str  # "gas" or "rod"
    follows: str = ""
    lines: list[list[Point]] = field(default_factory=list)
    dots: list[Point] = field(default_factory=list)
    #: where a line of another connection crosses this one's without joining it: the
    #: crossing point and whether this route's line there runs horizontally [px]
    hops: list[Point] = field(default_factory=list)
    #: where a flow arrow goes on each port's line: endpoint, point, unit vector into
    #: the component [px]
    flows: list[tuple[Endpoint, Point, Point]] = field(default_factory=list)


@dataclass
class Diagram:
    """A laid-out circuit: placed components, routed connections, size [px]."""

    name: str
    width: float
    height: float
    components: dict[str, Placed]
    routes: list[Route]

    def sliders(self) -> list[tuple[str, Slider]]:
        """Every valve's sliding rows: component name and slider."""
        return [(name, s) for name, pl in self.components.items() for s in pl.symbol.sliders]


def resolve(endpoint: str, components: dict[str, Any], key: str, source: str) -> Endpoint:
    """``name.port`` (or ``name`` of a one-port component) as an :class:`Endpoint`."""
    name, _, port = endpoint.partition(".")
    if name not in components:
        raise CircuitError(key, endpoint, f"an unknown component '{name}'; components: "
                           f"{', '.join(components)}", source)
    ports = list(components[name].ports)
    if not port:
        if len(ports) != 1:
            raise CircuitError(key, endpoint, f"name a port of '{name}': "
                               + ", ".join(f"{name}.{p}" for p in ports), source)
        port = ports[0]
    if port not in ports:
        raise CircuitError(key, endpoint, f"'{name}' has no port '{port}'; its ports: "
                           f"{', '.join(ports)}", source)
    return Endpoint(name, port)


def _shown_positions(scenario: Any) -> dict[str, str]:
    """The position each valve starts in (its schedule's ``initial``), by valve name."""
    out = {}
    for name, comp in scenario.components.items():
        sched = scenario.schedule.get(name)
        if sched is None or not hasattr(comp, "schedule_names"):
            continue
        out[name] = comp.schedule_names().get(sched.initial, sched.initial)
    return out


def _rows(names: list[str], types: dict[str, str], junctions: list[list[Endpoint]],
          symbols: dict[str, Symbol]) -> dict[str, int]:
    """Row of each component: connections away from an actuator (loads: their cylinder's)."""
    neighbours: dict[str, set[str]] = {n: set() for n in names}
    for eps in junctions:
        comps = {e.component for e in eps}
        for a in comps:
            neighbours[a] |= comps - {a}
    gas = [n for n in names if types[n] != "load"]
    roots = [n for n in gas if types[n] in ACTUATORS]
    if not roots:
        roots = [n for n in gas if symbols[n].sliders] or gas[:1]
    row: dict[str, int] = {}
    # breadth first from every actuator at once; a part not reached starts a row below
    for starts in [roots, *[[n] for n in gas]]:
        starts = [n for n in starts if n not in row]
        if not starts:
            continue
        first = max(row.values()) + 1 if row else 0
        for n in starts:
            row[n] = first
        queue = deque(starts)
        while queue:
            n = queue.popleft()
            for m in sorted(neighbours[n], key=names.index):
                if m not in row and types[m] != "load":
                    row[m] = row[n] + 1
                    queue.append(m)
    # an exhaust serving only ports that face up goes above them
    for n in gas:
        if types[n] != "ambient":
            continue
        faces = [symbols[e.component].ports[e.port].facing for eps in junctions
                 if any(e.component == n for e in eps) for e in eps if e.component != n]
        partners = [row[e.component] for eps in junctions if any(e.component == n for e in eps)
                    for e in eps if e.component != n]
        if faces and partners and all(f == "up" for f in faces):
            row[n] = min(partners) - 1
    low = min(row.values(), default=0)
    row = {n: r - low for n, r in row.items()}
    for n in names:
        if types[n] == "load":
            cyl = next((e.component for eps in junctions if Endpoint(n, "rod") in eps
                        for e in eps if e.component != n), None)
            row[n] = row.get(cyl, 0) if cyl is not None else 0
    return row


def layout(scenario: Any, letters: bool = False) -> Diagram:
    """Lay out the circuit of a validated scenario (a :class:`~pneumo.io.scenario.Scenario`)."""
    comps = scenario.components
    names = list(comps)
    types = {n: comps[n].type_name for n in names}
    junctions = [[resolve(e, comps, f"circuit.connections[{k}]", scenario.source) for e in conn]
                 for k, conn in enumerate(scenario.connections)]
    shown = _shown_positions(scenario)
    silenced = _silenced(comps, junctions)
    symbols = {n: symbol_of(comps[n], shown.get(n), letters, _entered(scenario, n),
                            n in silenced) for n in names}
    rows = _rows(names, types, junctions, symbols)
    placed = {n: Placed(n, types[n], symbols[n], row=rows[n]) for n in names}
    rod_of: dict[str, tuple[str, str]] = {}  # load -> (cylinder, connection index)
    for k, eps in enumerate(junctions):
        if any(e.port == "rod" for e in eps):
            cyl = next((e.component for e in eps if types[e.component] in ACTUATORS), None)
            for e in eps:
                if types[e.component] == "load" and cyl is not None:
                    rod_of[e.component] = (cyl, str(k))
    _orient(placed, junctions)
    _place(placed, junctions, rod_of)
    routes = _route(placed, junctions)
    _hops(routes)
    for pl in placed.values():
        pl.group = pl.symbol.group.placed(
            pl.x, pl.y, pl.symbol.height if pl.flipped else None)
        pl.group.attrs.update({"class": "component", "id": f"c-{pl.name}",
                               "data-name": pl.name, "data-type": pl.type_name})
        pl.ports = {p: pl.port_at(p) for p in pl.symbol.ports}
    width = max((pl.x + _extent(pl) + (placed[pl.follows].symbol.reach if pl.follows else 0.0)
                 for pl in placed.values()), default=0.0)
    for r in routes:
        for line in r.lines:
            width = max(width, *(p[0] for p in line))
    height = max((pl.y + pl.symbol.height for pl in placed.values()), default=0.0)
    return Diagram(scenario.info.name, width + MARGIN, height + MARGIN, placed, routes)


def _entered(scenario: Any, name: str) -> dict[str, str]:
    """A component's parameters as the scenario file wrote them, where it wrote text
    (``"6 bar gauge"``): the diagram labels them in the file's own units."""
    table = scenario.document.get("components", {}).get(name, {})
    if not isinstance(table, dict):
        return {}
    return {k: v.strip() for k, v in table.items() if isinstance(v, str)}


#: a valve's exhaust ports
EXHAUST_PORTS = ("R", "RA", "RB")


def _silenced(comps: dict[str, Any], junctions: list[list[Endpoint]]) -> set[str]:
    """The exhausts joined to a directional valve's exhaust port: drawn as silencers."""
    out = set()
    for eps in junctions:
        valves = any(e.port in EXHAUST_PORTS
                     and isinstance(getattr(comps[e.component], "positions", None), dict)
                     for e in eps)
        if valves:
            out |= {e.component for e in eps if comps[e.component].type_name == "ambient"}
    return out


#: radius of a hop where a line crosses another without joining it [px]
HOP = 4.0


def _vertical_segments(route: Route) -> list[tuple[float, float, float]]:
    """``(x, top, bottom)`` of every vertical piece of a route's lines [px]."""
    out = []
    for line in route.lines:
        for a, b in itertools.pairwise(line):
            if a == a and b == b and abs(a[0] - b[0]) < 1e-6:
                out.append((a[0], min(a[1], b[1]), max(a[1], b[1])))
    return out


def _hops(routes: list[Route]) -> None:
    """Where a horizontal line of one connection crosses a vertical line of another,
    the horizontal one hops over it in a half circle: ISO 1219-1 draws crossing lines
    without a dot, and the hop makes it plain to every reader that they do not join.
    ``Route.hops`` keeps the crossing points."""
    gas = [r for r in routes if r.kind == "gas"]
    verticals = {r.index: _vertical_segments(r) for r in gas}
    for r in gas:
        others = [v for o in gas if o is not r for v in verticals[o.index]]
        for k, line in enumerate(r.lines):
            new: list[Point] = [line[0]]
            for a, b in itertools.pairwise(line):
                if not (a == a and b == b) or abs(a[1] - b[1]) > 1e-6:
                    new.append(b)
                    continue
                y, step = a[1], 1.0 if b[0] >= a[0] else -1.0
                lo, hi = min(a[0], b[0]), max(a[0], b[0])
                xs = sorted({x for x, top, bottom in others
                             if lo + 2 * HOP < x < hi - 2 * HOP and top + 1.0 < y < bottom - 1.0},
                            reverse=step < 0)
                for x in xs:
                    r.hops.append((x, y))
                    for j in range(9):  # the half circle, from its near side to its far one
                        angle = math.pi * j / 8
                        new.append((x - step * HOP * math.cos(angle),
                                    y - HOP * math.sin(angle)))
                new.append(b)
            r.lines[k] = new


def _extent(pl: Placed) -> float:
    return pl.symbol.width + pl.symbol.reach


def _orient(placed: dict[str, Placed], junctions: list[list[Endpoint]]) -> None:
    """Turn flippable symbols over where more of their ports then face the rows they join."""
    for pl in placed.values():
        if not pl.symbol.flippable:
            continue
        score = 0
        for eps in junctions:
            for e in eps:
                if e.component != pl.name:
                    continue
                facing = pl.symbol.ports[e.port].facing
                for other in eps:
                    if other.component == pl.name:
                        continue
                    d = placed[other.component].row - pl.row
                    if d != 0:
                        want = "up" if d < 0 else "down"
                        score += 1 if want != facing else -1
        pl.flipped = score > 0


def _place(placed: dict[str, Placed], junctions: list[list[Endpoint]],
           rod_of: dict[str, tuple[str, str]]) -> None:
    """Rows top to bottom; in each row components sit under the ports they join."""
    n_rows = max((pl.row for pl in placed.values()), default=0) + 1
    members = {r: [pl for pl in placed.values() if pl.row == r and pl.name not in rod_of]
               for r in range(n_rows)}
    done: set[str] = set()
    for r in range(n_rows):
        wants: list[tuple[float, int, Placed]] = []
        for order, pl in enumerate(members[r]):
            targets = []
            for eps in junctions:
                mine = [e for e in eps if e.component == pl.name]
                others = [e for e in eps if e.component in done and e.component != pl.name]
                for e in mine:
                    own = pl.symbol.ports[e.port].x
                    for o in others:
                        targets.append(placed[o.component].port_at(o.port).x - own)
            want = sum(targets) / len(targets) if targets else float("nan")
            wants.append((want, order, pl))
        known = [w for w, _, _ in wants if w == w]
        fallback = max(known) if known else MARGIN
        x = MARGIN
        for want, _, pl in sorted(wants, key=lambda t: (t[0] if t[0] == t[0] else fallback,
                                                        t[1])):
            pl.x = max(x, want) if want == want else x
            x = pl.x + _width(pl, placed, rod_of) + H_GAP
            done.add(pl.name)
    # rows stacked, each as tall as its tallest symbol plus the tracks of the gap above
    y = MARGIN
    for r in range(n_rows):
        row = [pl for pl in placed.values() if pl.row == r]
        height = max((pl.symbol.height for pl in row), default=0.0)
        y += _tracks_above(r, placed, junctions) * TRACK
        for pl in row:
            pl.y = y + (height - pl.symbol.height) / 2
        y += height + ROW_GAP
    for load, (cyl, _) in rod_of.items():
        c, pl = placed[cyl], placed[load]
        rod = c.port_at("rod")
        pl.x = rod.x + ROD_LINK
        pl.y = rod.y - pl.symbol.ports["rod"].y
        pl.follows = cyl


def _width(pl: Placed, placed: dict[str, Placed], rod_of: dict[str, tuple[str, str]]) -> float:
    extra = sum(ROD_LINK + _extent(placed[load]) for load, (cyl, _) in rod_of.items()
                if cyl == pl.name)
    return _extent(pl) + extra


def _rods(placed: dict[str, Placed]) -> dict[str, tuple[str, str]]:
    """Each load and the cylinder it follows (as :func:`_place` attached them)."""
    return {pl.name: (pl.follows, "") for pl in placed.values() if pl.follows}


def _tracks_above(r: int, placed: dict[str, Placed], junctions: list[list[Endpoint]]) -> int:
    """How many connections may run in the gap above row ``r`` (an estimate for spacing)."""
    count = 0
    for eps in junctions:
        rows = {placed[e.component].row for e in eps}
        if (r - 1 in rows and r in rows) or (len(eps) > 2 and (r in rows or r - 1 in rows)):
            count += 1
    return min(count, 6)


# ---------------------------------------------------------------------- routing
def _gap_of(pl: Placed, port: Port) -> int:
    """The gap a port's line goes into: gap r lies above row r."""
    return pl.row if port.facing == "up" else pl.row + 1


def _route(placed: dict[str, Placed], junctions: list[list[Endpoint]]) -> list[Route]:
    routes: list[Route] = []
    # per gap, the trunks waiting for a track: (route, xmin, xmax, ports)
    trunks: dict[int, list[tuple[Route, float, float, list[Port]]]] = {}
    row_top: dict[int, float] = {}
    row_bottom: dict[int, float] = {}
    for pl in placed.values():
        row_top[pl.row] = min(row_top.get(pl.row, pl.y), pl.y)
        row_bottom[pl.row] = max(row_bottom.get(pl.row, 0.0), pl.y + pl.symbol.height)
    n_rows = max(row_top) + 1 if row_top else 0
    gap_top = {g: row_bottom.get(g - 1, MARGIN - 10.0) for g in range(n_rows + 1)}
    gap_bottom = {g: row_top.get(g, row_bottom.get(g - 1, 0.0) + ROW_GAP)
                  for g in range(n_rows + 1)}
    right_edge = max((pl.x + _width(pl, placed, _rods(placed))
                      for pl in placed.values()), default=0.0)
    bus = 0
    for k, eps in enumerate(junctions):
        kind = "rod" if any(e.port == "rod" for e in eps) else "gas"
        route = Route(k, eps, kind)
        routes.append(route)
        ports = [(placed[e.component], placed[e.component].port_at(e.port)) for e in eps]
        if kind == "rod":
            (_, a), (_, b) = ports[0], ports[-1]
            route.follows = next((pl.name for pl, _ in ports if pl.symbol.mover is not None), "")
            route.lines.append([(a.x, a.y), (b.x, b.y)])
            continue
        by_gap: dict[int, list[Port]] = {}
        for e, (_, port) in zip(eps, ports, strict=True):
            into = {"up": (0.0, 1.0), "down": (0.0, -1.0), "left": (1.0, 0.0),
                    "right": (-1.0, 0.0)}[port.facing]
            route.flows.append((e, (port.x - 11.0 * into[0], port.y - 11.0 * into[1]), into))
        for pl, port in ports:
            by_gap.setdefault(_gap_of(pl, port), []).append(port)
        gaps = sorted(by_gap)
        if len(gaps) > 1:
            # a vertical bus to the right of everything joins the trunks of every gap
            bus += 1
            xb = right_edge + 8.0 + bus * TRACK
            for g in gaps:
                by_gap[g].append(Port(xb, 0.0, "bus"))
            route.lines.append([(xb, float("nan")), (xb, float("nan"))])
        for g in gaps:
            xs = [p.x for p in by_gap[g]]
            trunks.setdefault(g, []).append((route, min(xs), max(xs), by_gap[g]))
    for g, items in trunks.items():
        ys = _tracks(items, gap_top[g], gap_bottom[g])
        for (route, lo, hi, members), y in zip(items, ys, strict=True):
            straight = (len(members) == 2 and abs(hi - lo) < 0.5
                        and {p.facing for p in members} == {"up", "down"})
            for p in members:
                if p.facing == "bus":
                    _extend_bus(route, p.x, y)
                elif not straight:
                    route.lines.append([(p.x, p.y), (p.x, y)])
            if straight:
                route.lines.append([(members[0].x, members[0].y), (members[1].x, members[1].y)])
            elif hi - lo > 0.5:
                route.lines.append([(lo, y), (hi, y)])
            if not straight and len(members) > 2:
                for x in sorted({round(p.x, 3) for p in members}):
                    at_x = sum(1 for p in members if abs(p.x - x) < 0.5)
                    inside = lo + 0.5 < x < hi - 0.5
                    if inside or at_x > 1:
                        route.dots.append((x, y))
    return routes


def _extend_bus(route: Route, x: float, y: float) -> None:
    """Stretch the route's vertical bus at ``x`` to reach ``y``."""
    for line in route.lines:
        if len(line) == 2 and line[0][0] == x and line[1][0] == x:
            y0, y1 = line[0][1], line[1][1]
            if y0 != y0:
                line[0], line[1] = (x, y), (x, y)
            else:
                line[0], line[1] = (x, min(y0, y)), (x, max(y1, y))
            return


def _crossings(assign: list[float], items: list[tuple[Route, float, float, list[Port]]]
               ) -> int:
    """Crossings of stubs with other trunks in one gap for a choice of track heights."""
    count = 0
    for (i, (_, lo, hi, _)), yi in zip(enumerate(items), assign, strict=True):
        for (j, (_, _, _, ports)), yj in zip(enumerate(items), assign, strict=True):
            if i == j:
                continue
            for p in ports:
                if lo < p.x < hi:
                    top, bottom = (min(p.y, yj), max(p.y, yj)) if p.facing != "bus" else (
                        yj, yj)
                    if top < yi < bottom:
                        count += 1
    return count


def _tracks(items: list[tuple[Route, float, float, list[Port]]], top: float, bottom: float
            ) -> list[float]:
    """A height for each trunk of a gap: overlapping trunks on separate tracks, in the
    order that crosses the fewest stubs."""
    n = len(items)
    if n == 0:
        return []
    height = bottom - top
    levels = [top + height * (k + 1) / (n + 1) for k in range(n)]
    if n == 1:
        return [top + height / 2]
    best: list[float] | None = None
    best_count = -1
    orders = itertools.permutations(range(n)) if n <= 6 else [tuple(range(n))]
    for order in orders:
        assign = [levels[order[i]] for i in range(n)]
        count = _crossings(assign, items)
        if best is None or count < best_count:
            best, best_count = assign, count
            if count == 0:
                break
    assert best is not None
    return best
