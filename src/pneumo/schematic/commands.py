"""``pneumo schematic``: the circuit of a scenario as an ISO 1219 diagram (SVG or PNG)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pneumo.errors import InputError


def add_schematic_command(sub: Any) -> None:
    """Add ``schematic`` to the subparsers ``sub``."""
    cmd = sub.add_parser(
        "schematic", help="draw a scenario's circuit in ISO 1219 symbols (SVG or PNG)",
        description="Draw the circuit of a scenario from its components and connections, "
        "in ISO 1219-1 symbols: supplies at the bottom, valves in the middle, cylinders and "
        "their loads at the top (as ISO 1219-2 lays circuits out). Valves are drawn in the "
        "position their schedule starts in; ports carry ISO 5599 numbers (1 supply, 2 and 4 "
        "outlets, 3 and 5 exhausts) or, with --letters, P, A, B, R, S.",
        epilog="Example: pneumo schematic paper -o paper.svg. Exit codes: 0 success; 2 bad "
        "input (the scenario is checked as 'pneumo run' checks it).")
    cmd.add_argument("scenario", metavar="FILE",
                     help="scenario file, or the name of a built-in scenario (e.g. paper)")
    cmd.add_argument("-o", "--output", metavar="OUT", required=True,
                     help="the diagram to write: a .svg or .png file")
    cmd.add_argument("--scale", type=_scale, default=1.0, metavar="N",
                     help="a PNG's size as N times the drawing's own (1 to 8, default 1: "
                     "about 400 px wide; 2 or 3 for print or a projector); an SVG scales "
                     "by itself")
    cmd.add_argument("--letters", action="store_true",
                     help="label valve ports P, A, B, R, S instead of 1, 2, 4, 3, 5")
    cmd.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append",
                     default=[], help="override a parameter, as for 'pneumo run'")
    cmd.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    cmd.set_defaults(handler=_schematic)


#: the largest PNG scale: 8 x a 600 px drawing is a 4800 px image
MAX_SCALE = 8.0


def _scale(text: str) -> float:
    """``--scale``: a finite number from 1 to 8."""
    import math

    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 1.0 <= value <= MAX_SCALE):
        raise argparse.ArgumentTypeError(f"{text!r}: a number from 1 to {MAX_SCALE:g}")
    return value


def check_target(path: str) -> None:
    """A writable .svg or .png path, else an :class:`InputError` naming ``-o``."""
    from pneumo.io.paths import check_output

    p = Path(path)
    if p.suffix.lstrip(".").lower() not in ("svg", "png"):
        raise InputError("-o", path, "a file name ending in .svg or .png")
    check_output("-o", path, ("svg", "png"), stdout=False)


def _schematic(args: argparse.Namespace) -> int:
    from pneumo.schematic import diagram_of, write_schematic

    check_target(args.output)
    diagram = diagram_of(args.scenario, args.overrides, letters=args.letters)
    fmt = write_schematic(diagram, args.output, args.scale)
    if not args.quiet:
        k = args.scale if fmt == "png" else 1.0
        print(f"wrote {args.output}: {len(diagram.components)} components, "
              f"{len(diagram.routes)} connections, {diagram.width * k:.0f} x "
              f"{diagram.height * k:.0f} px")
    return 0
