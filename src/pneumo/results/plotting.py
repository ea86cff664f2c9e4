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

    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    ax_p, ax_x = fig.subplots(2, 1, sharex=True)
    for name, sig in result.signals.items():
        if sig.unit == "Pa" and name.endswith(".p"):
            ax_p.plot(result.t, sig.values / 1e5, label=name.removesuffix(".p"))
    for name, sig in result.signals.items():
        if sig.unit == "m" and name.endswith(".x"):
            ax_x.plot(result.t, sig.values * 1e3, label=name.removesuffix(".x"))
    ax_p.set_ylabel("pressure [bar abs]")
    ax_x.set_ylabel("position [mm]")
    ax_x.set_xlabel("time [s]")
    for ax in (ax_p, ax_x):
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(loc="best", fontsize="small")
    name = result.info.get("scenario", "")
    fig.suptitle(title or f"{name} ({result.info.get('solver', '')} solver)")
    return fig
