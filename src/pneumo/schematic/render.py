"""A laid-out diagram drawn with matplotlib: for PNG files and the animation's frames.

:class:`MplSchematic` draws the same shapes as the SVG writer into an axes and
keeps handles on what moves: each valve's sliding squares, each piston with
what follows it, and each connection's lines, so that a frame only changes
their offsets and colours.  matplotlib is imported by the functions here only.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pneumo.schematic.layout import Diagram
from pneumo.schematic.shapes import Circle, Group, Poly, Text, flow_head
from pneumo.schematic.svg import FLOW, INK, MUTED
from pneumo.schematic.symbols import PORT_SIZE

#: resolution of a PNG schematic [dpi]; one diagram pixel is one image pixel at 1x
PNG_DPI = 100


class MplSchematic:
    """The diagram drawn into ``ax`` (whose data frame becomes the diagram's pixels).

    Parameters
    ----------
    ax : matplotlib Axes
        Where to draw; its limits are set to the diagram and its y axis turned down.
    diagram : Diagram
        The laid-out circuit.
    scale : float
        Points per diagram pixel of the text and line widths (0.72 at 100 dpi, 1:1).
    """

    def __init__(self, ax: Any, diagram: Diagram, scale: float = 0.72):
        self.ax = ax
        self.diagram = diagram
        self.scale = scale
        #: artists by what moves them: ("slider", key), ("piston", cylinder)
        self.moving: dict[tuple[str, str], list[Any]] = {}
        self.offsets: dict[tuple[str, str], tuple[float, float]] = {}
        #: artists of each connection (index), for colouring
        self.lines: dict[int, list[Any]] = {}
        #: flow arrowheads: (connection, "component.port") -> (into, out of) the component
        self.flow_heads: dict[tuple[int, str], tuple[Any, Any]] = {}
        ax.set_xlim(0, diagram.width)
        ax.set_ylim(diagram.height, 0)
        ax.set_aspect("equal")
        ax.set_axis_off()
        for r in diagram.routes:
            handle = ("piston", r.follows) if r.follows else None
            artists = []
            for line in r.lines:
                xs, ys = zip(*line, strict=True)
                (art,) = ax.plot(xs, ys, color=INK, lw=(2.4 if r.kind == "rod" else 1.6)
                                 * scale, solid_capstyle="butt", zorder=1)
                artists.append(art)
            for x, y in r.dots:
                from matplotlib.patches import Circle as MplCircle

                dot = MplCircle((x, y), 2.8, color=INK, zorder=2)
                ax.add_patch(dot)
                artists.append(dot)
            self.lines[r.index] = artists
            from matplotlib.patches import Polygon as MplPolygon

            for e, at, into in r.flows:
                heads = []
                for sign in (1.0, -1.0):
                    head = MplPolygon(flow_head(at, (into[0] * sign, into[1] * sign)),
                                      closed=True, color=FLOW, zorder=6, visible=False)
                    ax.add_patch(head)
                    heads.append(head)
                self.flow_heads[(r.index, str(e))] = (heads[0], heads[1])
            if handle:
                self._register(handle, (0.0, 0.0), artists)
        #: the connection at each port, for the pipes' own lines (coloured as it is)
        self._end_of = {(e.component, e.port): r.index for r in diagram.routes
                        for e in r.endpoints}
        for pl in diagram.components.values():
            handle = ("piston", pl.follows) if pl.follows else None
            self._draw(pl.group, handle, pl.name)
            self._ports(pl, handle)
        self._apply_all()

    def _ports(self, pl: Any, handle: tuple[str, str] | None) -> None:
        """Each port's marker and label, as the SVG writer draws them."""
        for port in pl.ports.values():
            if not port.label:
                continue  # a line's end: no marker, so that no dot suggests a junction
            dy = -6.0 if port.facing == "up" else 7.0
            arts = [self._shape(Circle((port.x, port.y), 1.8, fill=INK, width=0.0)),
                    self.ax.text(port.x + 3.0, port.y + dy, port.label, ha="left",
                                 va="center", fontsize=PORT_SIZE * self.scale, color=MUTED,
                                 zorder=5)]
            if handle is not None:
                self._register(handle, (0.0, 0.0), arts)

    def _register(self, handle: tuple[str, str], base: tuple[float, float],
                  artists: list[Any]) -> None:
        self.moving.setdefault(handle, []).extend(artists)
        self.offsets.setdefault(handle, base)

    def _draw(self, g: Group, handle: tuple[str, str] | None, name: str = "") -> None:
        cls = g.attrs.get("class", "")
        if cls == "slider":
            handle = ("slider", g.attrs["data-slider"])
            self.offsets[handle] = g.shift
        elif cls == "piston":
            handle = ("piston", g.attrs["data-cylinder"])
            self.offsets[handle] = g.shift
        artists = [self._shape(s) for s in g.shapes]
        if handle is not None:
            self._register(handle, g.shift, artists)
        if cls == "pipe-end" and (name, g.attrs.get("data-port", "")) in self._end_of:
            self.lines[self._end_of[(name, g.attrs["data-port"])]].extend(artists)
        for c in g.children:
            self._draw(c, handle, name)

    def _shape(self, s: Poly | Circle | Text) -> Any:
        from matplotlib.lines import Line2D
        from matplotlib.patches import Circle as MplCircle
        from matplotlib.patches import Polygon

        ax, k = self.ax, self.scale
        if isinstance(s, Poly):
            if s.closed:
                patch = Polygon(list(s.points), closed=True, fc=s.fill or "none", ec=INK,
                                lw=s.width * k, ls=(0, (5, 3)) if s.dash else "-", zorder=3)
                ax.add_patch(patch)
                return patch
            xs, ys = zip(*s.points, strict=True)
            line = Line2D(xs, ys, color=INK, lw=s.width * k, ls=(0, (5, 3)) if s.dash else "-",
                          zorder=3)
            ax.add_line(line)
            return line
        if isinstance(s, Circle):
            disc = MplCircle(s.centre, s.r, fc=s.fill or "none", ec=INK, lw=s.width * k,
                             zorder=4)
            ax.add_patch(disc)
            return disc
        ha = {"start": "left", "middle": "center", "end": "right"}[s.anchor]
        return ax.text(s.at[0], s.at[1], s.text, ha=ha, va="center", fontsize=s.size * k,
                       color=MUTED if s.role == "detail" else INK, zorder=5)

    def _apply(self, handle: tuple[str, str]) -> None:
        from matplotlib.transforms import Affine2D

        dx, dy = self.offsets.get(handle, (0.0, 0.0))
        transform = Affine2D().translate(dx, dy) + self.ax.transData
        for art in self.moving.get(handle, []):
            art.set_transform(transform)

    def _apply_all(self) -> None:
        for handle in self.moving:
            self._apply(handle)

    def shift(self, kind: str, key: str, dx: float) -> None:
        """Move a valve's squares (``kind`` "slider") or a piston ("piston") to ``dx`` [px]."""
        handle = (kind, key)
        if handle in self.moving:
            self.offsets[handle] = (dx, 0.0)
            self._apply(handle)

    def colour(self, index: int, rgba: Any) -> None:
        """Colour the lines and dots of connection ``index``."""
        for art in self.lines.get(index, []):
            art.set_color(rgba)
            if hasattr(art, "set_linewidth") and not hasattr(art, "get_radius"):
                art.set_linewidth(3.2 * self.scale)

    def flow(self, index: int, endpoint: str, direction: int) -> None:
        """Show the flow at a port: +1 into the component, -1 out of it, 0 none."""
        heads = self.flow_heads.get((index, endpoint))
        if heads is not None:
            heads[0].set_visible(direction > 0)
            heads[1].set_visible(direction < 0)

    def show(self, frame: dict[str, Any], colour: Any) -> None:
        """Move and colour everything as ``frame`` (:meth:`LiveSchematic.at`) says;
        ``colour`` maps an absolute pressure [Pa] to an RGBA colour."""
        for key, dx in frame["sliders"].items():
            self.shift("slider", key, dx)
        for cyl, dx in frame["pistons"].items():
            self.shift("piston", cyl, dx)
        for index, p in frame["pressures"].items():
            self.colour(index, colour(p))
        for (index, endpoint), direction in frame["flows"].items():
            self.flow(index, endpoint, direction)

    def artists(self) -> list[Any]:
        """Every artist that a frame may change."""
        out = [a for arts in self.moving.values() for a in arts]
        out += [a for arts in self.lines.values() for a in arts]
        out += [h for pair in self.flow_heads.values() for h in pair]
        return list(dict.fromkeys(out))


def write_png(diagram: Diagram, path: str | Path, scale: float = 1.0) -> None:
    """Draw ``diagram`` at ``scale`` image pixels per diagram pixel into a PNG file,
    atomically (the drawing's own size times ``scale``; 2 for print or a projector)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from pneumo.io.output import write_atomic

    dpi = PNG_DPI * scale
    fig = Figure(figsize=(diagram.width / PNG_DPI, diagram.height / PNG_DPI), dpi=dpi)
    FigureCanvasAgg(fig)
    fig.patch.set_facecolor("#ffffff")
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    MplSchematic(ax, diagram, scale=72.0 / PNG_DPI)
    write_atomic(path, lambda fh: fig.savefig(fh, format="png", dpi=dpi))
