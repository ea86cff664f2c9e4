"""A laid-out diagram as SVG text: one group per component, one per connection.

The structure is meant to be read by programs as well as people (the teaching
page animates it, the tests check it):

- ``<g class="component" data-name=NAME data-type=TYPE>`` holds a ``<title>``
  saying what the component is and its features (a tooltip, and what a screen reader
  reads), the component's symbol, a ``<circle class="port" data-port=PORT>`` at each
  of its ports and the port's label (``<text class="port-label">``);
- ``<g class="connection" data-connection=K data-endpoints="a.P b.A">`` holds
  the polylines of connection K of ``[circuit] connections`` and its junction dots
  (where it crosses another connection without joining it, its line hops over in a
  half circle); in the live drawing (``live=True``) also two hidden flow arrows per
  port, ``polygon.flow-in`` and ``polygon.flow-out``, of which the page shows the one
  in the flow's direction and neither at zero flow (a static diagram has none);
- ``<g class="slider" data-slider=VALVE>`` is a valve's row of squares, drawn with
  ``transform="translate(dx,0)"`` to show its position; each square is a
  ``<g class="position" data-position=NAME>``;
- ``<g class="piston" data-cylinder=NAME>`` is a piston with its rod, and
  ``<g class="follower" data-cylinder=NAME>`` what moves with it (the load and the
  rod's link), both translated by the piston's travel.

Coordinates are pixels, y downwards; every number is written with at most two
decimals.
"""

from __future__ import annotations

from xml.sax.saxutils import escape, quoteattr

from pneumo.schematic.layout import Diagram, Placed, Route
from pneumo.schematic.shapes import Circle, Group, Poly, Text, flow_head
from pneumo.schematic.symbols import PORT_SIZE

INK = "#1d232a"
MUTED = "#5b6570"
FLOW = "#d0342c"
FONT = ("system-ui, -apple-system, 'Segoe UI', Roboto, 'Helvetica Neue', Arial, "
        "'Noto Sans', 'Liberation Sans', sans-serif")


def _n(v: float) -> str:
    text = f"{v:.2f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _attrs(attrs: dict[str, str]) -> str:
    return "".join(f" {k}={quoteattr(v)}" for k, v in attrs.items())


def _shape(s: Poly | Circle | Text) -> str:
    if isinstance(s, Poly):
        pts = " ".join(f"{_n(x)},{_n(y)}" for x, y in s.points)
        tag = "polygon" if s.closed else "polyline"
        style = {"points": pts, "fill": s.fill or "none", "stroke": INK,
                 "stroke-width": _n(s.width)}
        if s.dash:
            style["stroke-dasharray"] = "5 3"
        if s.role:
            style["class"] = s.role
        return f"<{tag}{_attrs(style)}/>"
    if isinstance(s, Circle):
        style = {"cx": _n(s.centre[0]), "cy": _n(s.centre[1]), "r": _n(s.r),
                 "fill": s.fill or "none", "stroke": INK, "stroke-width": _n(s.width)}
        if s.role:
            style["class"] = s.role
        return f"<circle{_attrs(style)}/>"
    style = {"x": _n(s.at[0]), "y": _n(s.at[1]), "font-size": _n(s.size),
             "text-anchor": s.anchor, "dominant-baseline": "central",
             "fill": INK if s.role != "detail" else MUTED}
    if s.role:
        style["class"] = s.role
    return f"<text{_attrs(style)}>{escape(s.text)}</text>"


def _group(g: Group, out: list[str], extra: str = "", title: str = "") -> None:
    attrs = dict(g.attrs)
    if g.shift != (0.0, 0.0):
        attrs["transform"] = f"translate({_n(g.shift[0])},{_n(g.shift[1])})"
    out.append(f"<g{_attrs(attrs)}>")
    if title:
        out.append(f"<title>{escape(title)}</title>")
    out += [_shape(s) for s in g.shapes]
    for c in g.children:
        _group(c, out)
    if extra:
        out.append(extra)
    out.append("</g>")


def _follower(cylinder: str, shift: float) -> dict[str, str]:
    attrs = {"class": "follower", "data-cylinder": cylinder}
    if shift:
        attrs["transform"] = f"translate({_n(shift)},0)"
    return attrs


def _ports(pl: Placed, out: list[str], diagram: Diagram) -> None:
    for name, port in pl.ports.items():
        # an unlabelled port (a pipe's end) is marked but not shown: no dot where no
        # junction is
        shown = f'fill="{INK}"' if port.label else 'fill="none"'
        marker = (f"<circle class=\"port\" data-port={quoteattr(name)} cx=\"{_n(port.x)}\" "
                  f"cy=\"{_n(port.y)}\" r=\"1.8\" {shown}/>")
        label = ""
        if port.label:
            dy = -6.0 if port.facing == "up" else 7.0
            label = (f"<text class=\"port-label\" data-port={quoteattr(name)} "
                     f"x=\"{_n(port.x + 3.0)}\" y=\"{_n(port.y + dy)}\" font-size=\""
                     f"{_n(PORT_SIZE)}\" dominant-baseline=\"central\" fill=\"{MUTED}\">"
                     f"{escape(port.label)}</text>")
        if pl.symbol.mover is not None and name == "rod":
            out.append(f"<g{_attrs(_follower(pl.name, pl.symbol.mover.shift[0]))}>"
                       f"{marker}</g>")
        else:
            out.append(marker + label)


def _route(r: Route, diagram: Diagram, out: list[str], live: bool) -> None:
    attrs = {"class": "connection", "data-connection": str(r.index), "data-kind": r.kind,
             "data-endpoints": " ".join(str(e) for e in r.endpoints)}
    out.append(f"<g{_attrs(attrs)}>")
    if r.follows:
        shift = diagram.components[r.follows].symbol.mover
        out.append(f"<g{_attrs(_follower(r.follows, shift.shift[0] if shift else 0.0))}>")
    for line in r.lines:
        pts = " ".join(f"{_n(x)},{_n(y)}" for x, y in line)
        out.append(f"<polyline class=\"line\" points=\"{pts}\" fill=\"none\" stroke=\"{INK}\" "
                   f"stroke-width=\"{'2.4' if r.kind == 'rod' else '1.6'}\"/>")
    for e, at, into in (r.flows if live else []):
        for kind, sign in (("in", 1.0), ("out", -1.0)):
            head = flow_head(at, (into[0] * sign, into[1] * sign))
            out.append(f"<polygon class=\"flow flow-{kind}\" data-endpoint=\"{e}\" points=\""
                       + " ".join(f"{_n(x)},{_n(y)}" for x, y in head)
                       + f"\" fill=\"{FLOW}\" visibility=\"hidden\"/>")
    for x, y in r.dots:
        out.append(f"<circle class=\"dot\" cx=\"{_n(x)}\" cy=\"{_n(y)}\" r=\"2.8\" "
                   f"fill=\"{INK}\"/>")
    if r.follows:
        out.append("</g>")
    out.append("</g>")


def to_svg(diagram: Diagram, standalone: bool = True, live: bool = False) -> str:
    """The SVG document of ``diagram`` (without the XML declaration when not
    ``standalone``; with the flow arrows a live view shows when ``live``)."""
    w, h = diagram.width, diagram.height
    out = []
    if standalone:
        out.append('<?xml version="1.0" encoding="UTF-8"?>')
    out.append(f"<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"pneumo-schematic\" "
               f"data-scenario={quoteattr(diagram.name)} viewBox=\"0 0 {_n(w)} {_n(h)}\" "
               f"width=\"{_n(w)}\" height=\"{_n(h)}\" font-family={quoteattr(FONT)}>")
    out.append(f"<title>{escape(diagram.name)}: circuit diagram (ISO 1219-1 symbols)</title>")
    out.append(f"<rect class=\"background\" x=\"0\" y=\"0\" width=\"{_n(w)}\" "
               f"height=\"{_n(h)}\" fill=\"#ffffff\"/>")
    out.append('<g class="connections">')
    for r in diagram.routes:
        _route(r, diagram, out, live)
    out.append("</g>")
    out.append('<g class="components">')
    for pl in diagram.components.values():
        body: list[str] = []
        _ports(pl, body, diagram)
        if pl.follows:
            mover = diagram.components[pl.follows].symbol.mover
            out.append(f"<g{_attrs(_follower(pl.follows, mover.shift[0] if mover else 0.0))}>")
        _group(pl.group, out, "".join(body), pl.symbol.title)
        if pl.follows:
            out.append("</g>")
    out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"
