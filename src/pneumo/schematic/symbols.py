"""ISO 1219-1 symbols of every pneumo component, each with its ports where lines join it.

A :class:`Symbol` is drawn in its own frame (x right, y down, pixels) and
knows where each of its ports is and which way a line leaves it.  Directional
valves follow ISO 1219-1: one square per position, side by side, arrows for
the open paths and a T for a blocked port, solenoid and spring actuators at
the ends; the lines join the square of the position shown, and the row of
squares slides sideways when the valve switches (:class:`Slider`).  Valve
ports are labelled as ISO 5599-3 numbers them (1 supply, 2 and 4 outlets,
3 and 5 exhausts) or, with ``letters``, as ISO 1219 letters (P, A, B, R, S).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pneumo.schematic.shapes import (
    LINE,
    THIN,
    Circle,
    Group,
    Point,
    Poly,
    Shape,
    Text,
    arrow,
    rect,
    zigzag,
)

#: side of a valve square, width of an actuator, font sizes [px]
SQUARE = 36.0
ACTUATOR = 16.0
NAME_SIZE = 11.0
PORT_SIZE = 9.0

#: ISO 5599-3 numbers and ISO 1219 letters of the directional valves' ports
PORT_NUMBERS = {"P": "1", "A": "2", "B": "4", "R": "3", "RA": "3", "RB": "5"}
PORT_LETTERS = {"P": "P", "A": "A", "B": "B", "R": "R", "RA": "R", "RB": "S"}


@dataclass(frozen=True)
class Port:
    """Where a line joins a symbol: position [px], the way the line leaves it, a label."""

    x: float
    y: float
    facing: str  # "up", "down", "left" or "right"
    label: str = ""


@dataclass
class Slider:
    """The sliding row of squares of a valve (or of one half of a valve pair).

    ``positions`` are the component's position names in drawing order (left to
    right), ``paths`` the open paths of each, ``ref`` the index of the square the
    ports are drawn on; the row is shifted by ``(ref - k) * SQUARE`` to show position k.
    """

    key: str
    positions: list[str]
    paths: list[frozenset[str]]
    ref: int
    group: Group


@dataclass
class Symbol:
    """One component's drawing, its size [px], ports, and what moves in the live views."""

    group: Group
    width: float
    height: float
    ports: dict[str, Port]
    flippable: bool = False
    sliders: list[Slider] = field(default_factory=list)
    #: the piston's group and the distance [px] it travels over the full stroke
    mover: Group | None = None
    travel: float = 0.0
    #: extra width [px] kept free to the right (the rod's travel, the load beside it)
    reach: float = 0.0
    #: what the symbol shows, in words (the SVG group's ``<title>``: a tooltip, for
    #: screen readers and tests)
    title: str = ""


def _text_width(text: str, size: float) -> float:
    return 0.6 * size * len(text)


def _name(sym_group: Group, x: float, y: float, *lines: str) -> float:
    """Name lines left-aligned at (x, y); returns their width [px]."""
    width = 0.0
    for k, line in enumerate(lines):
        size = NAME_SIZE if k == 0 else PORT_SIZE
        sym_group.add(Text((x, y + k * 12.0), line, size, "start", role="name" if k == 0
                           else "detail"))
        width = max(width, _text_width(line, size))
    return width


def _bar(p: float) -> str:
    return f"{p / 1e5:.3g} bar abs"


def _mm(x: float) -> str:
    return f"{x * 1e3:.3g} mm"


def _volume(v: float) -> str:
    return f"{v * 1e3:.3g} L"


# ---------------------------------------------------------------------- directional valves
def valve_kind(type_name: str) -> str:
    """A valve's type as a catalogue names it.

    >>> valve_kind("valve_5_2"), valve_kind("valve_4_3_exhaust")
    ('5/2', '4/3 exhaust centre')
    """
    ways, _, positions_centre = type_name.removeprefix("valve_").partition("_")
    positions, _, centre = positions_centre.partition("_")
    if centre == "proportional":
        return f"{ways}/{positions} proportional"
    return f"{ways}/{positions}" + (f" {centre} centre" if centre else "")


def _valve_ports(ports: tuple[str, ...]) -> dict[str, tuple[float, str]]:
    """Each port's offset along its square's side [fraction of SQUARE] and side."""
    if len(ports) == 3:
        return {"A": (0.5, "top"), "P": (0.25, "bottom"), "R": (0.75, "bottom")}
    if len(ports) == 4:
        return {"A": (0.25, "top"), "B": (0.75, "top"), "P": (0.25, "bottom"),
                "R": (0.75, "bottom")}
    return {"A": (0.25, "top"), "B": (0.75, "top"), "RA": (0.2, "bottom"),
            "P": (0.5, "bottom"), "RB": (0.8, "bottom")}


def _square(g: Group, x: float, y: float, open_paths: frozenset[str],
            paths: dict[str, tuple[str, str]], where: dict[str, tuple[float, str]]) -> None:
    """One position's square at (x, y): arrows of the open paths, T of the blocked ports."""
    g.add(rect(x, y, SQUARE, SQUARE, fill="#ffffff"))

    def point(port: str, inset: float) -> Point:
        frac, side = where[port]
        return (x + frac * SQUARE, y + inset if side == "top" else y + SQUARE - inset)

    used: set[str] = set()
    for name in sorted(open_paths):
        first, second = paths[name]
        used |= {first, second}
        g.add(*arrow(point(first, 2.0), point(second, 2.0)))
    for port in where:
        if port in used:
            continue
        stub = point(port, 0.0)
        end = point(port, SQUARE * 0.28)
        g.add(Poly((stub, end), THIN),
              Poly(((end[0] - 5.0, end[1]), (end[0] + 5.0, end[1])), THIN))


def _solenoid(g: Group, x: float, y: float, facing_left: bool) -> None:
    """A solenoid (box with a diagonal) against the square edge at x; y its top."""
    w, h = ACTUATOR - 4.0, SQUARE * 0.4
    x0 = x - w if facing_left else x
    g.add(rect(x0, y, w, h), Poly(((x0, y + h), (x0 + w, y)), THIN))


def _spring(g: Group, x: float, y: float, facing_left: bool) -> None:
    x1 = x - ACTUATOR + 2.0 if facing_left else x + ACTUATOR - 2.0
    g.add(zigzag((x, y), (x1, y), teeth=3, amplitude=4.0))


def _slider_group(positions: list[str], open_paths: list[frozenset[str]], ref: int,
                  paths: dict[str, tuple[str, str]], where: dict[str, tuple[float, str]],
                  x_ref: float, y: float, left: str, right: str, key: str) -> Slider:
    """The row of squares with the ports' square (index ``ref``) at ``x_ref``."""
    g = Group({"class": "slider", "data-slider": key})
    n = len(positions)
    x_first = x_ref - ref * SQUARE
    for k in range(n):
        sq = g.child(class_="position", data_position=positions[k])
        _square(sq, x_first + k * SQUARE, y, open_paths[k], paths, where)
    x_last = x_first + n * SQUARE
    for side, x_edge, facing_left in (("left", x_first, True), ("right", x_last, False)):
        kind = left if side == "left" else right
        if "solenoid" in kind:
            _solenoid(g, x_edge, y + SQUARE * 0.55 if "spring" in kind else y + SQUARE * 0.3,
                      facing_left)
        if "spring" in kind:
            _spring(g, x_edge, y + SQUARE * 0.25 if "solenoid" in kind else y + SQUARE * 0.5,
                    facing_left)
    return Slider(key, positions, open_paths, ref, g)


def _actuation(positions: list[str], rest: str | None) -> tuple[str, str]:
    """What sits at the left and the right end of a valve's squares."""
    if len(positions) == 3:
        return "solenoid+spring", "solenoid+spring"
    if rest is None:
        return "solenoid", "solenoid"
    return ("spring", "solenoid") if positions.index(rest) == 0 else ("solenoid", "spring")


def valve_symbol(comp: Any, shown: str | None, letters: bool = False) -> Symbol:
    """A directional valve: its squares, actuators, ports on the square of ``shown``.

    ``shown`` is the position drawn at the ports (the schedule's initial one); the
    ports always sit on the rest square of a monostable valve and on the centre of
    a three-position one, as ISO 1219-1 draws them.
    """
    if comp.type_name == "valve_pair_5_2":
        return _valve_pair(comp, shown, letters)
    labels = PORT_LETTERS if letters else PORT_NUMBERS
    positions = list(comp.positions)
    rest = comp.rest()
    n = len(positions)
    if rest is not None:
        ref = positions.index(rest)
    elif n == 3:
        ref = 1
    else:
        ref = positions.index(shown) if shown in positions else 0
    where = _valve_ports(tuple(comp.ports))
    x_ref = ACTUATOR + (n - 1) * SQUARE
    top = 2.0
    group = Group()
    left, right = _actuation(positions, rest)
    slider = _slider_group(positions, [comp.positions[p] for p in positions], ref, comp.paths,
                           where, x_ref, top, left, right, comp.name)
    if shown in positions:
        slider.group.shift = ((ref - positions.index(shown)) * SQUARE, 0.0)
    group.children.append(slider.group)
    ports = {}
    for port, (frac, side) in where.items():
        y = top if side == "top" else top + SQUARE
        ports[port] = Port(x_ref + frac * SQUARE, y, "up" if side == "top" else "down",
                           labels[port])
    width = 2 * ACTUATOR + (2 * n - 1) * SQUARE
    kind = "solenoid" + (", spring return" if rest is not None else "")
    text = _name(group, width + 4.0, top + 10.0, comp.name,
                 valve_kind(comp.type_name),
                 kind if n == 2 else "spring centred")
    return Symbol(group, width + 6.0 + text, top + SQUARE + 2.0, ports, sliders=[slider])


def _valve_pair(comp: Any, shown: str | None, letters: bool) -> Symbol:
    """Two monostable valves in one body, one per chamber, each charging, holding or
    exhausting its chamber; drawn as two three-position envelopes inside a dash-dotted
    assembly frame, sharing the supply port."""
    labels = PORT_LETTERS if letters else PORT_NUMBERS
    names = ["charge", "hold", "exhaust"]
    group = Group()
    sub_width = 2 * ACTUATOR + 5 * SQUARE
    top = 4.0
    sliders = []
    ports: dict[str, Port] = {}
    manifold = top + SQUARE + 10.0
    for k, (outlet, exhaust) in enumerate((("A", "RA"), ("B", "RB"))):
        x_ref = k * (sub_width + 8.0) + ACTUATOR + 2 * SQUARE
        paths = {"P_" + outlet: ("P", outlet), f"{outlet}_{exhaust}": (outlet, exhaust)}
        open_paths = [frozenset({"P_" + outlet}), frozenset(),
                      frozenset({f"{outlet}_{exhaust}"})]
        # the supply ports face each other, the exhausts are outside: no line crosses
        p_frac, ex_frac = (0.75, 0.25) if k == 0 else (0.25, 0.75)
        where = {outlet: (0.5, "top"), "P": (p_frac, "bottom"), exhaust: (ex_frac, "bottom")}
        slider = _slider_group(names, open_paths, 1, paths, where, x_ref, top,
                               "solenoid+spring", "solenoid+spring", f"{comp.name}:{outlet}")
        if shown and "-" in shown:
            state = shown.split("-")[k]
            slider.group.shift = ((1 - names.index(state)) * SQUARE, 0.0)
        group.children.append(slider.group)
        sliders.append(slider)
        ports[outlet] = Port(x_ref + 0.5 * SQUARE, top, "up", labels[outlet])
        x_ex = x_ref + ex_frac * SQUARE
        group.add(Poly(((x_ex, top + SQUARE), (x_ex, manifold + 6.0)), LINE))
        ports[exhaust] = Port(x_ex, manifold + 6.0, "down", labels[exhaust])
        x_p = x_ref + p_frac * SQUARE
        group.add(Poly(((x_p, top + SQUARE), (x_p, manifold)), LINE))
    p_left = ACTUATOR + 2.75 * SQUARE
    p_right = sub_width + 8.0 + ACTUATOR + 2.25 * SQUARE
    x_p = (p_left + p_right) / 2
    group.add(Poly(((p_left, manifold), (p_right, manifold)), LINE),
              Circle((x_p, manifold), 2.5, fill="#000"),
              Poly(((x_p, manifold), (x_p, manifold + 6.0)), LINE))
    ports["P"] = Port(x_p, manifold + 6.0, "down", labels["P"])
    width = 2 * sub_width + 8.0
    group.add(Poly(((-2.0, 0.0), (width + 2.0, 0.0), (width + 2.0, manifold + 2.0),
                    (-2.0, manifold + 2.0)), THIN, closed=True, dash=True))
    text = _name(group, width + 6.0, top + 10.0, comp.name, "valve pair 5/2",
                 "per chamber: charge, hold, exhaust")
    return Symbol(group, width + 8.0 + text, manifold + 6.0, ports, sliders=sliders)


# ---------------------------------------------------------------------- actuators and load
CYL_W, CYL_H, ROD_OUT = 150.0, 34.0, 18.0
PISTON = 5.0


def cylinder_symbol(comp: Any, single: bool = False) -> Symbol:
    """A double-acting cylinder (single-acting with spring return when ``single``): barrel,
    piston and rod at ``x0``, ports A at the cap end and B at the rod end; a cushioned
    end has its cushion on the piston and the adjustment arrow (ISO 1219-1)."""
    p = comp.params
    top = 16.0
    group = Group()
    group.add(rect(0.0, top, CYL_W, CYL_H, fill="#ffffff"))
    cap = CUSHION_W if getattr(p, "cushion_A", None) is not None else 0.0
    rod_end = CUSHION_W if getattr(p, "cushion_B", None) is not None else 0.0
    travel = CYL_W - 2 * 3.0 - PISTON - cap - rod_end
    mover = group.child(class_="piston", data_cylinder=comp.name)
    frac = float(p.x0) / float(p.stroke) if float(p.stroke) > 0 else 0.0
    mover.shift = (frac * travel, 0.0)
    rod_half = max(2.0, CYL_H * 0.5 * float(p.rod) / float(p.bore))
    x_piston = 3.0 + cap
    mover.add(rect(x_piston, top + 1.5, PISTON, CYL_H - 3.0, fill="#333333", width=THIN),
              rect(x_piston + PISTON, top + CYL_H / 2 - rod_half,
                   CYL_W - x_piston - PISTON + ROD_OUT, 2 * rod_half, fill="#dddddd",
                   width=THIN))
    half = max(rod_half + 4.0, CYL_H * 0.25)
    ends = []
    if cap:
        # the spear on the cap side of the piston, the arrow across the cap end
        mover.add(rect(3.0, top + CYL_H / 2 - half, cap, 2 * half, fill="#ffffff",
                       width=THIN))
        group.add(*arrow((2.0, top + CYL_H - 3.0), (16.0, top + 3.0)))
        ends.append("cap end")
    if rod_end:
        # the cushion sleeve on the rod beside the piston, the arrow across the rod end
        mover.add(rect(x_piston + PISTON, top + CYL_H / 2 - half, rod_end, 2 * half,
                       fill="#ffffff", width=THIN))
        group.add(*arrow((CYL_W - 16.0, top + CYL_H - 3.0), (CYL_W - 2.0, top + 3.0)))
        ends.append("rod end")
    ports = {"A": Port(14.0, top + CYL_H, "down", "A")}
    if single:
        group.add(zigzag((CYL_W * 0.6, top + 7.0), (CYL_W - 2.0, top + 7.0), teeth=5,
                         amplitude=4.0))
        group.add(Poly(((CYL_W - 14.0, top + CYL_H), (CYL_W - 14.0, top + CYL_H + 5.0)),
                       THIN))
    else:
        ports["B"] = Port(CYL_W - 14.0, top + CYL_H, "down", "B")
    ports["rod"] = Port(CYL_W + ROD_OUT, top + CYL_H / 2, "right", "")
    kind = "single-acting, spring return" if single else "double-acting"
    bore = f"{_mm(float(p.bore))} bore x {_mm(float(p.stroke))}"
    group.add(Text((0.0, 5.0), f"{comp.name}: {kind}, {bore}", NAME_SIZE, "start",
                   role="name"))
    sym = Symbol(group, CYL_W + ROD_OUT, top + CYL_H, ports, mover=mover, travel=travel)
    sym.reach = travel
    cushions = ("" if not ends else "adjustable cushioning at "
                + ("both ends" if len(ends) == 2 else f"the {ends[0]}"))
    sym.title = f"cylinder {comp.name}: {kind}, {bore}" + (f", {cushions}" if cushions else "")
    return sym


#: width of a cushion's rectangle on the piston [px] (ISO 1219-1: a quarter of l)
CUSHION_W = 6.0


def load_symbol(comp: Any) -> Symbol:
    """The load on the rod: a mass block with its mass, the rod joining on its left."""
    p = comp.params
    group = Group()
    w, h = 40.0, 30.0
    group.add(rect(0.0, 0.0, w, h, fill="#f0d9b5"))
    for k in range(4):  # the ground hatching under a guided mass
        x = 4.0 + k * 10.0
        group.add(Poly(((x, h + 6.0), (x + 5.0, h + 1.0)), THIN))
    group.add(Poly(((0.0, h + 1.0), (w, h + 1.0)), THIN))
    mass = f"{float(p.mass):g} kg"
    group.add(Text((w / 2, h / 2), mass, PORT_SIZE, "middle", role="detail"),
              Text((0.0, h + 14.0), comp.name, NAME_SIZE, "start", role="name"))
    return Symbol(group, max(w, _text_width(comp.name, NAME_SIZE)), h + 20.0,
                  {"rod": Port(0.0, h / 2, "left", "")})


# ---------------------------------------------------------------------- supply
def source_symbol(comp: Any, entered: str | None = None) -> Symbol:
    """A pneumatic pressure source: a circle with a dot, its pressure beside it (as the
    scenario file wrote it, ``entered``, else in bar abs)."""
    g = Group()
    r = 12.0
    g.add(Circle((r, 6.0 + r), r, fill="#ffffff"), Circle((r, 6.0 + r), 2.5, fill="#000"),
          Poly(((r, 0.0), (r, 6.0)), LINE))
    pressure = entered or _bar(float(comp.params.p))
    text = _name(g, 2 * r + 6.0, 6.0 + r - 5.0, comp.name, pressure)
    return Symbol(g, 2 * r + 6.0 + text, 6.0 + 2 * r, {"port": Port(r, 0.0, "up")},
                  flippable=True, title=f"pressure source {comp.name}: {pressure}")


def ambient_symbol(comp: Any) -> Symbol:
    """An exhaust to the atmosphere: the open triangle pointing away from the port."""
    g = Group()
    g.add(Poly(((8.0, 0.0), (8.0, 6.0)), LINE),
          Poly(((0.0, 6.0), (16.0, 6.0), (8.0, 16.0)), closed=True, fill="#ffffff"))
    text = _name(g, 20.0, 9.0, comp.name)
    return Symbol(g, 20.0 + text, 16.0, {"port": Port(8.0, 0.0, "up")}, flippable=True,
                  title=f"exhaust {comp.name} to the atmosphere")


def silencer_symbol(comp: Any) -> Symbol:
    """A valve's exhaust through a silencer (ISO 1219-1): the working line into a
    rectangle standing on its short side, hatched across, open to the atmosphere."""
    g = Group()
    w, h = 12.0, 18.0
    g.add(Poly(((w / 2, 0.0), (w / 2, 5.0)), LINE),
          rect(0.0, 5.0, w, h, fill="#ffffff"))
    for k in range(3):  # the hatching of the silencing element
        y = 5.0 + h * (k + 1) / 4
        g.add(Poly(((2.0, y + 2.0), (w - 2.0, y - 2.0)), THIN))
    text = _name(g, w + 6.0, 11.0, comp.name, "silencer")
    return Symbol(g, w + 6.0 + text, 5.0 + h, {"port": Port(w / 2, 0.0, "up")},
                  flippable=True, title=f"silencer {comp.name}: the valve exhausts to the "
                  "atmosphere through it")


def tank_symbol(comp: Any) -> Symbol:
    """An air receiver: a capsule lying down, its volume and pressure beside it."""
    g = Group()
    w, h = 50.0, 22.0
    pts: list[Point] = []
    import math
    for k in range(13):
        a = math.pi / 2 + math.pi * k / 12
        pts.append((h / 2 + h / 2 * math.cos(a), 6.0 + h / 2 - h / 2 * math.sin(a)))
    for k in range(13):
        a = -math.pi / 2 + math.pi * k / 12
        pts.append((w - h / 2 + h / 2 * math.cos(a), 6.0 + h / 2 - h / 2 * math.sin(a)))
    g.add(Poly(tuple(pts), closed=True, fill="#ffffff"), Poly(((w / 2, 0.0), (w / 2, 6.0)),
                                                             LINE))
    p = comp.params
    text = _name(g, w + 6.0, 10.0, comp.name, f"{_volume(float(p.V))}, {_bar(float(p.p))}")
    return Symbol(g, w + 6.0 + text, 6.0 + h, {"port": Port(w / 2, 0.0, "up")},
                  flippable=True)


def bottle_symbol(comp: Any) -> Symbol:
    """A gas bottle: an upright capsule with its neck at the port."""
    import math

    g = Group()
    w, h = 22.0, 46.0
    pts: list[Point] = []
    for k in range(13):
        a = math.pi * k / 12
        pts.append((w / 2 + w / 2 * math.cos(a), 10.0 + w / 2 - w / 2 * math.sin(a)))
    for k in range(13):
        a = math.pi + math.pi * k / 12
        pts.append((w / 2 + w / 2 * math.cos(a), 10.0 + h - w / 2 - w / 2 * math.sin(a)))
    g.add(Poly(tuple(pts), closed=True, fill="#ffffff"),
          rect(w / 2 - 3.0, 4.0, 6.0, 6.0), Poly(((w / 2, 0.0), (w / 2, 4.0)), LINE))
    p = comp.params
    fill = _bar(float(p.p)) if p.p is not None else f"{float(p.m) * 1e3:.3g} g of air"
    text = _name(g, w + 6.0, 18.0, comp.name, f"{_volume(float(p.V))}, {fill}")
    return Symbol(g, w + 6.0 + text, 10.0 + h, {"port": Port(w / 2, 0.0, "up")},
                  flippable=True)


def regulator_symbol(comp: Any, letters: bool = False) -> Symbol:
    """A pressure-reducing valve (relieving when it is): normally open, the outlet
    pressure piloted against an adjustable spring; inlet 1 below, outlet 2 above."""
    g = Group()
    s = SQUARE
    x0, y0 = 18.0, 6.0
    g.add(rect(x0, y0, s, s, fill="#ffffff"))
    xc = x0 + s / 2
    g.add(Poly(((xc, 0.0), (xc, y0)), LINE), Poly(((xc, y0 + s), (xc, y0 + s + 6.0)), LINE))
    g.add(*arrow((xc + 6.0, y0 + s - 3.0), (xc + 6.0, y0 + 3.0)))
    g.add(Poly(((xc, y0 + s), (xc + 6.0, y0 + s - 6.0)), THIN),
          Poly(((xc, y0), (xc + 6.0, y0 + 6.0)), THIN))
    # adjustable spring on the left, pilot from the outlet (dashed) on the right
    g.add(zigzag((x0, y0 + s / 2), (x0 - 16.0, y0 + s / 2), teeth=3, amplitude=4.0))
    g.add(*arrow((x0 - 16.0, y0 + s / 2 + 9.0), (x0 - 2.0, y0 + s / 2 - 9.0)))
    g.add(Poly(((xc, y0 - 3.0), (x0 + s + 8.0, y0 - 3.0), (x0 + s + 8.0, y0 + s / 2),
                (x0 + s, y0 + s / 2)), THIN, dash=True))
    p = comp.params
    if p.relieving:
        ex = x0 + s * 0.8
        g.add(Poly(((ex, y0 + s), (ex, y0 + s + 4.0)), THIN),
              Poly(((ex - 4.0, y0 + s + 4.0), (ex + 4.0, y0 + s + 4.0), (ex, y0 + s + 10.0)),
                   THIN, closed=True, fill="#ffffff"))
    labels = ("P", "A") if letters else ("1", "2")
    text = _name(g, x0 + s + 14.0, y0 + 10.0, comp.name, f"set {_bar(float(p.p_set))}",
                 "relieving" if p.relieving else "non-relieving")
    return Symbol(g, x0 + s + 14.0 + text, y0 + s + 6.0,
                  {"in": Port(xc, y0 + s + 6.0, "down", labels[0]),
                   "out": Port(xc, 0.0, "up", labels[1])}, flippable=True)


# ---------------------------------------------------------------------- lines
def pipe_symbol(comp: Any) -> Symbol:
    """A pipe: a working line from port a (below) to b (above), its size beside it."""
    g = Group()
    h = 40.0
    g.child(class_="pipe-end", data_port="b").add(Poly(((4.0, 0.0), (4.0, h / 2)), LINE))
    g.child(class_="pipe-end", data_port="a").add(Poly(((4.0, h / 2), (4.0, h)), LINE))
    g.add(Poly(((1.0, h / 2 - 3.0), (7.0, h / 2 - 3.0)), THIN),
          Poly(((1.0, h / 2 + 3.0), (7.0, h / 2 + 3.0)), THIN))
    p = comp.params
    text = _name(g, 12.0, h / 2 - 6.0, comp.name,
                 f"{_mm(float(p.diameter))} x {float(p.length):.3g} m")
    return Symbol(g, 12.0 + text, h, {"a": Port(4.0, h, "down"), "b": Port(4.0, 0.0, "up")},
                  flippable=True)


def _check_glyph(g: Group, x: float, y: float, up: bool = True) -> None:
    """A check valve at (x, y): the ball in its seat, passing upwards when ``up``."""
    r = 4.0
    sign = 1.0 if up else -1.0
    g.add(Circle((x, y - sign * 1.0), r, fill="#ffffff"),
          Poly(((x - 7.0, y - sign * 5.0), (x, y + sign * 5.0), (x + 7.0, y - sign * 5.0)),
               THIN))


def tee_symbol(comp: Any) -> Symbol:
    """A T-joint: the inlet below feeding two branches, each with its check valve."""
    g = Group()
    w, h = 56.0, 44.0
    xc = w / 2
    jy = h * 0.62
    g.add(Poly(((xc, h), (xc, jy)), LINE), Circle((xc, jy), 2.5, fill="#000"),
          Poly(((8.0, 0.0), (8.0, jy), (w - 8.0, jy), (w - 8.0, 0.0)), LINE))
    if comp.params.check:
        _check_glyph(g, 8.0, jy / 2)
        _check_glyph(g, w - 8.0, jy / 2)
    text = _name(g, w + 4.0, jy - 4.0, comp.name, "T-joint")
    return Symbol(g, w + 4.0 + text, h,
                  {"in": Port(xc, h, "down"), "a": Port(8.0, 0.0, "up"),
                   "b": Port(w - 8.0, 0.0, "up")}, flippable=True)


def check_symbol(comp: Any) -> Symbol:
    """A check valve passing from ``in`` (below) to ``out`` (above)."""
    g = Group()
    h = 36.0
    g.add(Poly(((10.0, 0.0), (10.0, h / 2 - 4.0)), LINE),
          Poly(((10.0, h / 2 + 5.0), (10.0, h)), LINE))
    _check_glyph(g, 10.0, h / 2)
    text = _name(g, 24.0, h / 2 - 6.0, comp.name, "check valve")
    return Symbol(g, 24.0 + text, h, {"in": Port(10.0, h, "down"), "out": Port(10.0, 0.0, "up")},
                  flippable=True)


def flow_control_symbol(comp: Any) -> Symbol:
    """A one-way flow control: an adjustable throttle with a check valve in parallel
    passing freely from ``in`` (below) to ``out`` (above), in one body."""
    g = Group()
    w, h = 44.0, 52.0
    x_main, x_by = 14.0, 34.0
    y_top, y_bot = 10.0, h - 10.0
    g.add(Poly(((x_main, 0.0), (x_main, h)), LINE),
          Poly(((x_main, y_top), (x_by, y_top), (x_by, y_bot), (x_main, y_bot)), THIN))
    import math
    for side in (-1.0, 1.0):  # the throttle: two arcs narrowing the line
        pts = [(x_main + side * (4.5 - 3.0 * math.sin(math.pi * k / 8)),
                h / 2 - 8.0 + 16.0 * k / 8) for k in range(9)]
        g.add(Poly(tuple(pts), THIN))
    g.add(*arrow((x_main - 9.0, h / 2 + 9.0), (x_main + 9.0, h / 2 - 9.0)))
    g.add(Poly(((x_by, y_top), (x_by, y_bot)), THIN))
    _check_glyph(g, x_by, h / 2)
    g.add(rect(2.0, 4.0, w - 4.0, h - 8.0, dash=True, width=THIN))
    text = _name(g, w + 4.0, h / 2 - 6.0, comp.name, "one-way flow control")
    return Symbol(g, w + 4.0 + text, h,
                  {"in": Port(x_main, h, "down"), "out": Port(x_main, 0.0, "up")},
                  flippable=True)


def generic_symbol(comp: Any) -> Symbol:
    """A component pneumo has no ISO symbol for yet: a box with its ports in a row."""
    g = Group()
    names = list(comp.ports)
    w = max(40.0, 20.0 * len(names))
    g.add(rect(0.0, 0.0, w, 30.0, fill="#ffffff"),
          Text((w / 2, 15.0), comp.type_name, PORT_SIZE, role="detail"))
    ports = {n: Port(10.0 + 20.0 * k, 0.0, "up", n) for k, n in enumerate(names)}
    text = _name(g, w + 4.0, 8.0, comp.name)
    return Symbol(g, w + 4.0 + text, 30.0, ports)


SYMBOLS: dict[str, Callable[..., Symbol]] = {
    "source": source_symbol, "ambient": ambient_symbol, "tank": tank_symbol,
    "bottle": bottle_symbol, "regulator": regulator_symbol, "pipe": pipe_symbol,
    "tee": tee_symbol, "check_valve": check_symbol, "flow_control": flow_control_symbol,
    "cylinder": cylinder_symbol, "load": load_symbol,
}


def symbol_of(comp: Any, shown: str | None = None, letters: bool = False,
              entered: dict[str, str] | None = None, silenced: bool = False) -> Symbol:
    """The symbol of one component (``shown``: the valve position drawn at its ports;
    ``entered``: its parameters as the scenario file wrote them; ``silenced``: an
    exhaust serving a valve's exhaust ports, drawn as a silencer)."""
    kind = comp.type_name
    entered = entered or {}
    if isinstance(getattr(comp, "positions", None), dict):
        sym = valve_symbol(comp, shown, letters)
        if not sym.title:
            sym.title = (f"directional valve {comp.name}: {valve_kind(kind)}"
                         + (f", drawn in position {shown}" if shown else ""))
    elif kind == "cylinder_single":
        sym = cylinder_symbol(comp, single=True)
    elif kind == "regulator":
        sym = regulator_symbol(comp, letters)
    elif kind == "source":
        sym = source_symbol(comp, entered.get("p"))
    elif kind == "ambient" and silenced:
        sym = silencer_symbol(comp)
    else:
        sym = SYMBOLS.get(kind, generic_symbol)(comp)
    if not sym.title:
        sym.title = f"{kind.replace('_', ' ')} {comp.name}"
    return sym


def shapes_of(group: Group) -> list[Shape]:
    """Every shape of a group and its sub-groups."""
    return [s for g in group.walk() for s in g.shapes]
