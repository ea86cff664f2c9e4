"""Engineer's figures of a result: pressures in bar (absolute), positions in mm.

matplotlib is imported here only, when a plot is asked for.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from pneumo.results.result import Result


def plot_result(result: Result, title: str | None = None) -> Figure:
    """Gas pressures [bar abs] over time above piston positions [mm]; returns the figure."""
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    pressures = [n for n, s in result.signals.items() if s.unit == "Pa" and n.endswith(".p")]
    positions = [n for n, s in result.signals.items() if s.unit == "m" and n.endswith(".x")]
    fig = Figure(figsize=(8.0, 6.0 if positions else 4.0), layout="constrained")
    axes = list(fig.subplots(2, 1, sharex=True)) if positions else [fig.subplots(1, 1)]
    ax_p = axes[0]
    for name in pressures:
        ax_p.plot(result.t, result[name] / 1e5, label=name.removesuffix(".p"))
    ax_p.set_ylabel("pressure [bar abs]")
    if positions:
        ax_x = axes[1]
        for name in positions:
            ax_x.plot(result.t, result[name] * 1e3, label=name.removesuffix(".x"))
        ax_x.set_ylabel("position [mm]")
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(loc="best", fontsize="small")
    name = result.info.get("scenario", "")
    fig.suptitle(title or f"{name} ({result.info.get('solver', '')} solver)")
    return fig
