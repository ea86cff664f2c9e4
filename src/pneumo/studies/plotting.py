"""Plots of a sweep's table: a metric against one varied key (lines) or two (heat map).

Axes are in the units people read: each varied key in the unit it was given
in (mm, bar abs or gauge, dm^3/(s bar), ...), times in ms, positions in mm,
pressures in bar abs, air in litres ANR (normal litres).  A grid sweep with
more keys than the axes draws one line (or one heat-map panel) per
combination of the others; a sampled design (LHS, random) is drawn as points.
matplotlib is imported only when a plot is made.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pneumo.errors import InputError
from pneumo.io.output import write_atomic
from pneumo.results.metric_info import METRICS
from pneumo.studies.runner import metric_names

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

PLOT_FORMATS = ("png", "pdf", "svg")

#: display of each metric: (factor to multiply the stored value by, unit, what it is)
METRIC_DISPLAY: dict[str, tuple[float, str, str]] = {
    k: (m.factor, m.unit or "-", m.text) for k, m in METRICS.items()}

_MAX_LINES = 12
_MAX_PANELS = 6


def check_plot_path(path: str, option: str = "--plot") -> None:
    """An InputError unless ``path`` is a writable .png, .pdf or .svg file name."""
    from pneumo.studies.store import check_writable

    check_writable(path, option)
    if Path(path).suffix.lstrip(".").lower() not in PLOT_FORMATS:
        raise InputError(option, path, "a file name ending in .png, .pdf or .svg")


def check_metric(metric: str, option: str = "--plot-metric") -> str:
    """``metric`` if it is a metric column, else an InputError listing them."""
    names = metric_names()
    if metric not in names:
        raise InputError(option, metric, "one of " + ", ".join(names))
    return metric


def pick_key(key: str | None, varied: Sequence[str], option: str) -> str | None:
    """The varied key named by ``key`` (full, or without ``components.``)."""
    if key is None:
        return None
    for full in varied:
        if key in (full, full.removeprefix("components.")):
            return full
    raise InputError(option, key, "one of the varied keys: " + ", ".join(
        k.removeprefix("components.") for k in varied))


def metric_label(metric: str) -> str:
    """Axis label of a metric, e.g. ``stroke time (end stop reached) [ms]``."""
    _, unit, text = METRIC_DISPLAY.get(metric, (1.0, "SI", metric))
    return f"{text} [{unit}]"


def _key_display(df: pd.DataFrame, key: str) -> tuple[Any, str]:
    """The column ``key`` in its display unit, and its axis label."""
    unit, factor, offset = df.attrs.get("display", {}).get(key, ["", 1.0, 0.0])
    column = df[key]
    short = key.removeprefix("components.")
    if column.dtype.kind != "f":
        return column, short
    return (column - offset) / factor, f"{short} [{unit}]" if unit else f"{short} [SI]"


def _metric_values(df: pd.DataFrame, metric: str) -> Any:
    factor = METRIC_DISPLAY.get(metric, (1.0, "", ""))[0]
    return df[metric] * factor


def _fmt(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


#: metrics that have no value when a stroke never happens, and what to say then
STROKE_METRICS = {
    "t_extend": "never extend to the end stop", "v_impact_extended": "never extend to the end stop",
    "t_retract": "never retract to the end stop",
    "v_impact_retracted": "never retract to the end stop",
    "t_stroke_end": "never reach an end stop", "t_move": "never move",
}


def stroke_notes(df: pd.DataFrame) -> list[str]:
    """The sweep's notes on strokes that never happened, for the designs that ran; none for
    a closed loop (a controller holds a position, a speed or a force: reaching no end
    stop is what it is for)."""
    ran = df[df["error"] == ""] if "error" in df.columns else df
    if "valve_switches" in ran and bool(ran["valve_switches"].notna().any()):
        return []
    return [missing_note(ran, key) for key in ("t_extend", "t_retract")
            if key in ran and len(ran) and bool(ran[key].isna().any())]


def missing_note(df: pd.DataFrame, metric: str) -> str:
    """What the designs without a value of ``metric`` are: failed runs, and strokes that
    never happened (``""`` when every design has a value)."""
    values = df[metric]
    failed = int((df["error"] != "").sum()) if "error" in df.columns else 0
    absent = int(values.isna().sum()) - failed
    parts = []
    if absent > 0:
        what = STROKE_METRICS.get(metric, f"have no {metric}")
        parts.append(f"{absent} of {len(df)} designs {what}")
    if failed:
        parts.append(f"{failed} failed to run")
    return "; ".join(parts)


def plot_sweep(df: pd.DataFrame, metric: str = "t_extend", x: str | None = None,
               y: str | None = None) -> Figure:
    """A figure of ``metric`` over the sweep ``df`` (as :func:`pneumo.sweep` returns it).

    Parameters
    ----------
    df : pandas.DataFrame
        The sweep's table (its ``attrs`` say which keys were varied).
    metric : str
        Metric to show, e.g. ``t_extend`` (the extension stroke time; ``t_retract``
        for the return stroke).  Designs without a value are named on the figure:
        strokes that never happen ("never" in a heat map's cell) and failed runs.
    x, y : str, optional
        Varied keys on the x axis (default the first) and on the heat map's y
        axis (default the second; ``"none"`` draws lines against ``x``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    check_metric(metric)
    varied = list(df.attrs.get("varied", []))
    if not varied:
        raise InputError("--plot", None, "a sweep table with its varied keys in df.attrs")
    xk = pick_key(x, varied, "--plot-x") or varied[0]
    if y is not None and y.lower() == "none":
        yk = None
    else:
        yk = pick_key(y, varied, "--plot-y")
        if yk is None and y is None:
            yk = next((k for k in varied if k != xk), None)
    if yk == xk:
        raise InputError("--plot-y", y, "a varied key other than the x axis's")
    others = [k for k in varied if k not in (xk, yk)]
    grid = df.attrs.get("design", "grid") == "grid"
    xs, xlabel = _key_display(df, xk)
    values = _metric_values(df, metric)
    fig = Figure(figsize=(7.0, 4.8) if yk is None else (4.2 * _panels(df, others, grid), 4.2),
                 layout="constrained")
    note = missing_note(df, metric)
    if note:
        fig.suptitle(note, fontsize="small", color="0.3")
    empty = "never" if metric in STROKE_METRICS else "none"
    labels = (df["error"].map(lambda e: "failed" if e else empty) if "error" in df.columns
              else values.map(lambda _: empty))
    if yk is None:
        ax = fig.add_subplot()
        if grid:
            groups = list(df.groupby(others, sort=False)) if others else [((), df)]
            if len(groups) > _MAX_LINES:
                raise InputError("--plot-x", x or xk, f"at most {_MAX_LINES} lines; the other "
                                 f"varied keys make {len(groups)}: plot two keys as a heat map")
            for _, part in groups:
                part = part.sort_values(xk)
                ax.plot(xs[part.index], values[part.index], marker="o",
                        label=_title(df, part, others) if others else None)
            if others:
                ax.legend(fontsize="small")
        else:
            ax.plot(xs, values, "o", markersize=3)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(metric_label(metric))
        ax.grid(True, alpha=0.3)
        return fig
    ys, ylabel = _key_display(df, yk)
    if not grid:
        ax = fig.add_subplot()
        points = ax.scatter(xs, ys, c=values, s=14, cmap="viridis")
        fig.colorbar(points, ax=ax, label=metric_label(metric))
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        return fig
    groups = list(df.groupby(others, sort=False)) if others else [((), df)]
    axes = fig.subplots(1, len(groups), squeeze=False)[0]
    finite = values[values.notna()]
    vmin, vmax = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
    mesh = None
    for ax, (_, part) in zip(axes, groups, strict=True):
        mesh = _heat(ax, xs[part.index], ys[part.index], values[part.index], vmin, vmax,
                     labels[part.index])
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        if others:
            ax.set_title(_title(df, part, others), fontsize="small")
    if mesh is not None:
        fig.colorbar(mesh, ax=list(axes), label=metric_label(metric))
    return fig


def _title(df: pd.DataFrame, part: pd.DataFrame, keys: Sequence[str]) -> str:
    """``key [unit] = value`` of the keys constant over ``part``."""
    out = []
    for k in keys:
        shown, label = _key_display(df, k)
        out.append(f"{label} = {_fmt(shown[part.index[0]])}")
    return ", ".join(out)


def _panels(df: pd.DataFrame, others: Sequence[str], grid: bool) -> int:
    if not others or not grid:
        return 1
    n = len(list(itertools.islice(df.groupby(list(others), sort=False), _MAX_PANELS + 1)))
    if n > _MAX_PANELS:
        raise InputError("--plot", None, f"at most {_MAX_PANELS} heat-map panels; the varied "
                         f"keys other than the axes ({', '.join(others)}) make more: choose "
                         "the axes with --plot-x/--plot-y or vary fewer keys")
    return n


def _heat(ax: Any, xs: Any, ys: Any, values: Any, vmin: float, vmax: float,
          labels: Any) -> Any:
    """Cells of equal size, one per grid value, ticks labelled with the values themselves;
    a cell without a value shows its label (``never``, ``failed``)."""
    import numpy as np

    ux = np.unique(np.asarray(xs, dtype=float))
    uy = np.unique(np.asarray(ys, dtype=float))
    table = np.full((uy.size, ux.size), np.nan)
    names = np.full((uy.size, ux.size), "", dtype=object)
    for xv, yv, val, label in zip(xs, ys, values, labels, strict=True):
        table[np.searchsorted(uy, yv), np.searchsorted(ux, xv)] = val
        names[np.searchsorted(uy, yv), np.searchsorted(ux, xv)] = label
    mesh = ax.pcolormesh(np.arange(ux.size + 1) - 0.5, np.arange(uy.size + 1) - 0.5,
                         np.ma.masked_invalid(table), cmap="viridis", vmin=vmin, vmax=vmax,
                         shading="flat")
    ax.set_xticks(range(ux.size), [f"{v:.4g}" for v in ux])
    ax.set_yticks(range(uy.size), [f"{v:.4g}" for v in uy])
    if table.size <= 150:
        for i in range(uy.size):
            for j in range(ux.size):
                value = table[i, j]
                if np.isfinite(value):
                    dark = value < (vmin + vmax) / 2
                    ax.text(j, i, f"{value:.3g}", ha="center", va="center", fontsize=7,
                            color="white" if dark else "black")
                else:
                    ax.text(j, i, names[i, j] or "none", ha="center", va="center",
                            fontsize=6, color="0.5")
    return mesh


def write_plot(df: pd.DataFrame, path: str, metric: str = "t_extend", x: str | None = None,
               y: str | None = None) -> None:
    """Render :func:`plot_sweep` to ``path`` (.png, .pdf or .svg) atomically."""
    check_plot_path(path)
    fig = plot_sweep(df, metric, x, y)
    fmt = Path(path).suffix.lstrip(".").lower()
    write_atomic(path, lambda fh: fig.savefig(fh, format=fmt, dpi=130))
