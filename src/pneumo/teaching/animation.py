"""The animation: the live circuit diagram, the cut-away of the cylinder, and two scopes.

The circuit diagram (:mod:`pneumo.schematic`) shows every valve's squares
shifting to its position, every piston moving and every line coloured by its
pressure, with arrows where air flows; the cut-away shows the cylinder, piston,
rod and load to scale with the chambers coloured by pressure, on the same fixed
colour scale; two scopes (chamber pressures [bar abs], position [mm]) carry a
cursor at the frame's time.  :class:`CutAway` draws one figure once
and moves its artists for each frame; :func:`frame_times` says which times a
clip of given speed and frame rate shows.  matplotlib is imported here only,
never by ``import pneumo``; the figure is drawn with the Agg canvas, not pyplot.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from pneumo.errors import InputError
from pneumo.teaching.data import TeachingData

#: the most frames one clip may have (a 2 s run at 0.01x and 25 fps is 5000)
MAX_FRAMES = 5000
#: colour map of the chamber pressures, shared with the web page (static/app.js)
CMAP = "viridis"
#: figure size [in] and resolution [dpi]: 960 x 600 pixels, even for H.264
FIGSIZE = (12.0, 7.5)
DPI = 80
#: where the circuit diagram (left column) and the cut-away (top right) go [figure fraction]:
#: left, bottom, width, height (the cut-away's height at most)
DIAGRAM = (0.005, 0.01, 0.43, 0.88)
CUT = (0.46, 0.63, 0.525, 0.2)
SCOPES = ((0.46, 0.33, 0.525, 0.22), (0.46, 0.07, 0.525, 0.22))
#: the same for a diagram wider than tall: cut-away top left, the diagram below it
CUT_WIDE = (0.01, 0.66, 0.58, 0.17)
DIAGRAM_WIDE = (0.005, 0.01, 0.6, 0.58)
SCOPES_WIDE = ((0.665, 0.5, 0.32, 0.38), (0.665, 0.07, 0.32, 0.38))


#: the video time the shortest stroke lasts at the default slow motion [s]
STROKE_VIDEO_S = 2.0
#: a piston moving slower than this is at rest, for the strokes [m/s]
MOVING = 1e-3


def stroke_durations(t: np.ndarray, x: np.ndarray, v: np.ndarray, stroke: float
                     ) -> list[float]:
    """How long each stroke of a run lasts [s]: each stretch of motion (``|v|`` above
    :data:`MOVING`) that travels at least a tenth of the ``stroke`` [m].

    >>> t = np.linspace(0.0, 1.0, 101)
    >>> x = np.clip((t - 0.2) * 0.5, 0.0, 0.2)   # moves from 0.2 s to 0.6 s
    >>> v = np.gradient(x, t)
    >>> [round(d, 2) for d in stroke_durations(t, x, v, 0.2)]
    [0.4]
    """
    moving = np.abs(v) > MOVING
    out = []
    k, n = 0, t.size
    while k < n:
        if not moving[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and moving[j + 1]:
            j += 1
        if abs(x[j] - x[k]) >= 0.1 * stroke and t[j] > t[k]:
            out.append(float(t[j] - t[k]))
        k = j + 1
    return out


def slow_motion(durations: list[float], t_end: float, fps: float) -> float:
    """The default playback speed: slow enough that the shortest stroke lasts
    :data:`STROKE_VIDEO_S` of video, never faster than real time, and within
    :data:`MAX_FRAMES` frames.

    >>> slow_motion([0.27, 0.35], 1.5, 20.0)
    0.135
    >>> slow_motion([], 1.0, 20.0), slow_motion([5.0], 6.0, 20.0)
    (1.0, 1.0)
    """
    speed = min([1.0, *(d / STROKE_VIDEO_S for d in durations)])
    return max(speed, t_end * fps / MAX_FRAMES)


def frame_times(t_end: float, fps: float, speed: float) -> np.ndarray:
    """Simulated times of the frames of a clip that plays ``t_end`` at ``speed`` x.

    Parameters
    ----------
    t_end : float
        Simulated duration [s].
    fps : float
        Frames per second of the clip [1/s].
    speed : float
        Simulated seconds per second of clip [-]; 0.1 is ten times slower.

    Examples
    --------
    >>> frame_times(2.0, 10, 1.0).size
    20
    >>> float(frame_times(2.0, 10, 0.5)[-1])
    2.0
    """
    if not (np.isfinite(fps) and 1 <= fps <= 120):
        raise InputError("--fps", fps, "a frame rate from 1 to 120 frames per second")
    if not (np.isfinite(speed) and 0 < speed <= 100):
        raise InputError("--speed", speed, "a playback speed > 0 and at most 100 (0.1 is "
                         "ten times slower than real time)")
    frames = t_end * fps / speed  # inf for a speed of 1e-320
    if not frames <= MAX_FRAMES:
        raise InputError("--speed", speed, f"this clip would have {frames:.4g} frames, more "
                         f"than {MAX_FRAMES}: raise --speed, lower --fps or shorten the run")
    n = max(2, round(frames))
    return np.linspace(0.0, t_end, n)


def _rect(ax: Any, xy: tuple[float, float], width: float, height: float,
          **style: Any) -> Any:
    """A rectangle added to ``ax`` (typed as a Rectangle, not the Patch add_patch returns)."""
    from matplotlib.patches import Rectangle

    rect = Rectangle(xy, width, height, **style)
    ax.add_patch(rect)
    return rect


class CutAway:
    """One figure with the cut-away and the scopes; :meth:`render` draws it at a time.

    Parameters
    ----------
    data : TeachingData
        The run to show.
    """

    def __init__(self, data: TeachingData):
        from matplotlib import colormaps
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.colors import Normalize
        from matplotlib.figure import Figure

        self.data = d = data
        lo, hi = d.p_range
        self.norm = Normalize(vmin=lo / 1e5, vmax=hi / 1e5)
        self.cmap = colormaps[CMAP]
        # fixed axes positions: a layout engine would run again at every frame
        self.fig = Figure(figsize=FIGSIZE, dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        # a tall diagram goes in a column on the left, a wide one under the cut-away
        wide = d.schematic is not None and d.schematic.diagram.width > d.schematic.diagram.height
        self._cut, box, scopes = (CUT_WIDE, DIAGRAM_WIDE, SCOPES_WIDE) if wide else (
            CUT, DIAGRAM, SCOPES)
        self.ax = self.fig.add_axes(self._cut)
        self.cax = self.fig.add_axes((0.70, 0.84, 0.24, 0.03))
        self.ax_p = self.fig.add_axes(scopes[0])
        self.ax_x = self.fig.add_axes(scopes[1], sharex=self.ax_p)
        self.ax_s = self.fig.add_axes(box)
        self.schematic: Any = None
        if d.schematic is not None:
            from pneumo.schematic.render import MplSchematic

            diagram = d.schematic.diagram
            DIAGRAM_BOX = box
            # text and lines scaled as the diagram is: diagram pixels to figure pixels
            left, bottom, width, height = DIAGRAM_BOX
            box_w, box_h = width * FIGSIZE[0] * DPI, height * FIGSIZE[1] * DPI
            fit = min(box_w / diagram.width, box_h / diagram.height, 1.0)
            used_w, used_h = fit * diagram.width / box_w, fit * diagram.height / box_h
            self.ax_s.set_position((left, bottom + height * (1 - used_h), width * used_w,
                                    height * used_h))
            self.schematic = MplSchematic(self.ax_s, diagram, scale=fit * 72.0 / DPI)
        else:
            self.ax_s.set_axis_off()
        self._draw_static()
        self._draw_scopes()
        self._background: Any = None

    # ------------------------------------------------------------------ geometry [mm]
    @property
    def _mm(self) -> dict[str, float]:
        d = self.data
        bore, stroke = d.bore * 1e3, d.stroke * 1e3
        return {"bore": bore, "stroke": stroke, "rod": d.rod * 1e3,
                "wall": max(0.08 * bore, 4.0), "piston": max(0.2 * bore, 8.0),
                "load": max(0.8 * bore, 30.0)}

    def chamber_point(self, chamber: str) -> tuple[float, float]:
        """A point [mm] inside chamber ``"A"`` at the cap end or ``"B"`` at the rod end
        that the piston never covers when it is at the other end."""
        g = self._mm
        if chamber == "A":
            return (g["stroke"] * 0.5, g["bore"] * 0.3)
        return (g["stroke"] + g["piston"] - 0.25 * g["piston"], g["bore"] * 0.3)

    def pixel_of(self, x_mm: float, y_mm: float) -> tuple[int, int]:
        """Row and column of the image pixel at cut-away coordinates [mm]."""
        self.canvas.draw()
        px, py = self.ax.transData.transform((x_mm, y_mm))
        height = self.canvas.get_width_height()[1]
        return round(height - py), round(px)

    def _draw_static(self) -> None:
        from matplotlib.cm import ScalarMappable
        from matplotlib.patches import Rectangle

        g, ax = self._mm, self.ax
        b, s, w, pt = g["bore"], g["stroke"], g["wall"], g["piston"]
        inner = s + pt
        steel = "#8a8f96"
        for y in (b / 2, -b / 2 - w):  # barrel walls
            ax.add_patch(Rectangle((-w, y), inner + 2 * w, w, color=steel))
        ax.add_patch(Rectangle((-w, -b / 2), w, b, color=steel))  # cap end
        ax.add_patch(Rectangle((inner, -b / 2), w, (b - g["rod"]) / 2, color=steel))
        ax.add_patch(Rectangle((inner, g["rod"] / 2), w, (b - g["rod"]) / 2, color=steel))
        self.chamber_a = _rect(ax, (0, -b / 2), 0, b, lw=0)
        self.chamber_b = _rect(ax, (0, -b / 2), 0, b, lw=0)
        # the air cushions: the stretch of stroke over which the spear shuts each end's
        # bore, marked along the barrel wall (the chamber's colour shows the trapped air);
        # drawn over the chambers each frame, under the piston
        self.cushion_marks: list[Any] = []
        for start, length in ((0.0, self.data.cushions[0] * 1e3),
                              (inner - self.data.cushions[1] * 1e3, self.data.cushions[1] * 1e3)):
            if length > 0.0:
                for y in (b / 2 - 0.06 * b, -b / 2):
                    self.cushion_marks.append(ax.add_patch(Rectangle(
                        (start, y), length, 0.06 * b, facecolor="#d0d4d9", edgecolor=steel,
                        hatch="////", lw=0.5)))
                ax.text(start + length / 2, b / 2 + w + 0.04 * b, "cushion", ha="center",
                        va="bottom", fontsize=7, color="#444a52")
        self.piston = _rect(ax, (0, -b / 2), pt, b, color="#444a52")
        rod_len = s + w + 0.3 * b
        self.rod_patch = _rect(ax, (pt, -g["rod"] / 2), rod_len, g["rod"], color="#b8bec6",
                               ec="#444a52", lw=0.8)
        self.load = _rect(ax, (0, -0.7 * b), g["load"], 1.4 * b, color="#c8843a",
                          ec="#6b4218", lw=1.0)
        self.load_text = ax.text(0, 0, f"{self.data.mass:g} kg", ha="center", va="center",
                                 color="white", fontsize=10, weight="bold")
        self.label_a = ax.text(0, 0, "A", ha="center", va="center", color="white",
                               fontsize=11, weight="bold")
        self.label_b = ax.text(0, 0, "B", ha="center", va="center", color="white",
                               fontsize=11, weight="bold")
        x_max = 2 * s + pt + 2 * w + 0.3 * b + g["load"] + 10
        vy = -b / 2 - w
        ax.set_xlim(-w - 0.8 * b, x_max)
        y_min, y_max = vy - 0.2 * b, 0.9 * b
        ax.set_ylim(y_min, y_max)
        ax.set_aspect("equal", anchor="SW")
        # the axes as tall as the cut-away drawn to scale, the colour bar just above it
        fig_w, fig_h = FIGSIZE
        x0, y0, width, most = self._cut
        height = min(most, (y_max - y_min) / (ax.get_xlim()[1] - ax.get_xlim()[0])
                     * width * fig_w / fig_h)
        ax.set_position((x0, y0, width, height))
        self.cax.set_position((x0 + width - 0.24, y0 + height + 0.04, 0.24, 0.025))
        # the mass's label fits inside the load block, however small the load
        ax.apply_aspect()  # the axes as drawn, shrunk to keep the cut-away to scale
        px_per_mm = float(ax.transData.transform((1.0, 0.0))[0]
                          - ax.transData.transform((0.0, 0.0))[0])
        text = self.load_text.get_text()
        fit = 0.9 * g["load"] * px_per_mm / (0.72 * max(len(text), 1)) * 72.0 / DPI
        self.load_text.set_fontsize(min(10.0, fit))
        ax.set_xlabel("position along the cylinder [mm]")
        ax.set_yticks([])
        for side in ("top", "right", "left"):
            ax.spines[side].set_visible(False)
        self.title = self.fig.text(0.01, 0.965, "", fontsize=11, va="center")
        self.readout = self.fig.text(0.01, 0.925, "", fontsize=10, va="center",
                                     family="monospace")
        bar = self.fig.colorbar(ScalarMappable(self.norm, self.cmap), cax=self.cax,
                                orientation="horizontal")
        bar.ax.tick_params(labelsize=8)
        bar.ax.set_title("pressure [bar abs]: chambers and lines", fontsize=9)

    def _draw_scopes(self) -> None:
        d = self.data
        t = d.t
        ax_p, ax_x = self.ax_p, self.ax_x
        ax_p.plot(t, d.pA / 1e5, label="chamber A", color="#1f77b4")
        ax_p.plot(t, d.pB / 1e5, label="chamber B", color="#d62728")
        if "p_regulator" in d.extra:
            ax_p.plot(t, d.extra["p_regulator"] / 1e5, label="regulator outlet",
                      color="#7f7f7f", lw=1, ls="--")
        ax_p.set_ylabel("pressure [bar abs]")
        ax_p.tick_params(labelbottom=False)
        ax_p.legend(fontsize=8, loc="best")
        ax_p.grid(alpha=0.3)
        ax_x.plot(t, d.x * 1e3, color="#2ca02c")
        ax_x.set_ylabel("position [mm]")
        ax_x.set_xlabel("time [s]")
        ax_x.set_xlim(0, d.t_end)
        ax_x.grid(alpha=0.3)
        self.cursors = [ax.axvline(0.0, color="#222222", lw=1.2) for ax in (ax_p, ax_x)]

    # ------------------------------------------------------------------ frames
    def update(self, t: float) -> None:
        """Move the piston, rod, load, colours, valve and cursors to time ``t`` [s]."""
        d, g = self.data, self._mm
        b, s, w, pt = g["bore"], g["stroke"], g["wall"], g["piston"]
        x = float(np.clip(np.interp(t, d.t, d.x) * 1e3, 0.0, s))
        pa, pb = (float(np.interp(t, d.t, p)) / 1e5 for p in (d.pA, d.pB))
        self.chamber_a.set_width(x)
        self.chamber_a.set_facecolor(self.cmap(self.norm(pa)))
        self.chamber_b.set_x(x + pt)
        self.chamber_b.set_width(s - x)
        self.chamber_b.set_facecolor(self.cmap(self.norm(pb)))
        self.piston.set_x(x)
        self.rod_patch.set_x(x + pt)
        rod_end = x + pt + self.rod_patch.get_width()
        self.load.set_x(rod_end)
        self.load_text.set_position((rod_end + g["load"] / 2, 0))
        self.label_a.set_position((max(x / 2, -w / 2), 0))
        self.label_a.set_visible(x > 0.08 * s)
        self.label_b.set_position((x + pt + (s - x) / 2, (g["rod"] + b) / 4))
        self.label_b.set_visible(s - x > 0.08 * s)
        valve_state = ""
        if d.valve is not None:
            act = [float(np.interp(t, d.t, row)) for row in d.valve.activation]
            k = int(np.argmax(act))
            valve_state = (f", {d.valve.name} {d.valve.positions[k]}" if act[k] > 0.99
                           else f", {d.valve.name} switching")
        if self.schematic is not None and d.schematic is not None:
            self.schematic.show(d.schematic.at(t), self._line_colour)
        self.title.set_text(f"{d.name}   t = {t:6.3f} s   x = {x:5.1f} mm{valve_state}")
        speed = float(np.interp(t, d.t, d.v))
        self.readout.set_text(f"A {pa:5.2f} bar abs   B {pb:5.2f} bar abs   "
                              f"speed {speed:+5.2f} m/s")
        for line in self.cursors:
            line.set_xdata([t, t])

    def _moving(self) -> list[Any]:
        """The artists that change between frames, in drawing order."""
        diagram = self.schematic.artists() if self.schematic is not None else []
        return [self.chamber_a, self.chamber_b, *self.cushion_marks, self.piston,
                self.rod_patch, self.load,
                self.load_text, self.label_a, self.label_b, *diagram, self.title,
                self.readout, *self.cursors]

    def _line_colour(self, p: float) -> Any:
        """The colour of a line at absolute pressure ``p`` [Pa]."""
        return self.cmap(self.norm(p / 1e5))

    def render(self, t: float) -> np.ndarray:
        """The figure at time ``t`` [s] as an RGB image, shape (height, width, 3).

        The still parts (barrel, scopes' curves, axes) are drawn once and kept as a
        background; each frame restores it and draws only the moving artists.
        """
        if self._background is None:
            for artist in self._moving():
                artist.set_animated(True)
            self.canvas.draw()
            self._background = self.canvas.copy_from_bbox(self.fig.bbox)
        else:
            self.canvas.restore_region(self._background)
        self.update(t)
        for artist in self._moving():
            self.fig.draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()

    def frames(self, times: np.ndarray) -> Iterator[np.ndarray]:
        """RGB images at each of ``times`` [s]."""
        for t in times:
            yield self.render(float(t))
