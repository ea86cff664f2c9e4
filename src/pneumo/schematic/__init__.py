"""Circuit diagrams in ISO 1219-1 symbols, drawn from a scenario's components and connections.

>>> from pneumo.schematic import diagram_of, to_svg
>>> d = diagram_of("paper")
>>> sorted(d.components)[:3]
['cylinder', 'exhaust', 'line']
>>> to_svg(d).count('class="connection"') == len(d.routes) == 10
True

:func:`diagram_of` loads and checks a scenario and lays its circuit out
(:mod:`~pneumo.schematic.layout`), :func:`write_schematic` writes it as SVG
(:mod:`~pneumo.schematic.svg`) or PNG (:mod:`~pneumo.schematic.render`).  The
live views (:mod:`~pneumo.schematic.live`) move the same drawing with a run.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from pneumo.schematic.layout import Diagram, layout
from pneumo.schematic.svg import to_svg

FORMATS = ("svg", "png")

__all__ = ["FORMATS", "Diagram", "diagram_of", "layout", "to_svg", "write_schematic"]


def diagram_of(source: str | Path | Any, overrides: Iterable[str] = (),
               letters: bool = False) -> Diagram:
    """The laid-out circuit of a scenario file, a built-in scenario's name or a loaded
    :class:`~pneumo.simulation.Simulation`; the scenario is checked as ``pneumo run`` checks it.
    """
    if hasattr(source, "scenario"):
        scenario = source.scenario
    else:
        from pneumo.simulation import load

        scenario = load(source, overrides).scenario
    return layout(scenario, letters)


def write_schematic(diagram: Diagram, path: str | Path, scale: float = 1.0) -> str:
    """Write ``diagram`` to ``path`` (.svg or .png) atomically, a PNG at ``scale`` image
    pixels per diagram pixel; returns the format."""
    from pneumo.io.output import write_atomic

    fmt = Path(path).suffix.lstrip(".").lower()
    if fmt == "svg":
        data = to_svg(diagram).encode()
        write_atomic(path, lambda fh: fh.write(data))
    elif fmt == "png":
        from pneumo.schematic.render import write_png

        write_png(diagram, path, scale)
    else:
        from pneumo.errors import InputError

        raise InputError("-o", str(path), "a file name ending in .svg or .png")
    return fmt
