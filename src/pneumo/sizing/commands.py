"""The designer's commands: ``flow`` (catalogue flow data) and ``report`` (sizing report)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from pneumo.errors import InputError


def add_sizing_commands(sub: Any) -> None:
    """Add ``flow`` and ``report`` to the subparsers ``sub``."""
    from pneumo.sizing.flow_command import add_flow_command

    add_flow_command(sub)
    rep = sub.add_parser(
        "report", help="write a sizing report (one self-contained HTML file, or PDF)",
        description="Run a scenario and write a sizing report to hand to a colleague: the "
        "circuit, every parameter, the figures of the run and a table of checks with pass or "
        "warn (load ratio against the 0.5 rule of thumb for moving loads, force margin, "
        "stroke time in each direction, impact speed and energy against the cylinder's "
        "allowable_kinetic_energy, air per cycle and per minute at the cycle rate, the free "
        "air a compressor must deliver, the lowest supply pressure, cushion rebound, the thermal "
        "model and how much the impacts change in the other one: the scenario is run twice, "
        "adiabatic and isothermal).",
        epilog="Example: pneumo report examples/studies/sizing.toml -o report.html "
        "--cycles-per-minute 20 --t-extend '300 ms'. Exit codes: 0 success; 2 bad input; "
        "3 the solver could not finish.")
    rep.add_argument("scenario", metavar="FILE",
                     help="scenario file, or the name of a built-in scenario (e.g. S1)")
    rep.add_argument("-o", "--output", metavar="OUT", required=True,
                     help="the report to write: a .html file")
    rep.add_argument("--pdf", action="store_true",
                     help="also print it to a PDF beside it (same name, .pdf) with headless "
                     "Chromium (Debian package 'chromium')")
    rep.add_argument("--paper", choices=("a4", "letter"), default=None,
                     help="the paper the report prints on (default: letter where the "
                     "locale is a US-letter country's, such as en_US; A4 elsewhere)")
    rep.add_argument("--cycles-per-minute", metavar="N", type=float, default=10.0,
                     help="cycle rate for the air figures (default 10)")
    rep.add_argument("--t-extend", metavar="TIME",
                     help="extension stroke time the design must meet, e.g. '300 ms'")
    rep.add_argument("--t-retract", metavar="TIME",
                     help="retraction stroke time the design must meet, e.g. '0.4 s'")
    rep.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append",
                     default=[], help="override a parameter, as for 'pneumo run'")
    rep.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    rep.set_defaults(handler=_report)


def _time(option: str, text: str | None) -> float | None:
    from pneumo.units import UnitError, parse_quantity

    if text is None:
        return None
    try:
        value = parse_quantity(text, "time")
    except UnitError as exc:
        raise InputError(option, text, str(exc)) from None
    if not value > 0:
        raise InputError(option, text, "a time > 0, e.g. '300 ms'")
    return value


def _report(args: argparse.Namespace) -> int:
    from pneumo.io.paths import check_output

    check_output("-o", args.output, ("html",))
    pdf_path = Path(args.output).with_suffix(".pdf")
    if args.pdf:
        check_output("-o", str(pdf_path), ("pdf",))
    rate = args.cycles_per_minute
    if not (math.isfinite(rate) and rate > 0):
        raise InputError("--cycles-per-minute", rate, "a number of cycles per minute > 0")
    targets = {k: v for k, v in (("t_extend", _time("--t-extend", args.t_extend)),
                                 ("t_retract", _time("--t-retract", args.t_retract)))
               if v is not None}
    from pneumo.sizing import report

    if args.pdf and report.chromium() is None:
        raise InputError("--pdf", None, "headless Chromium is needed for a PDF: install the "
                         "Debian package 'chromium'")
    from pneumo.results.plotting import figure_set
    from pneumo.simulation import load
    from pneumo.sizing.checks import design_of

    sim = load(args.scenario, args.overrides)
    try:
        design_of(sim.scenario)
    except ValueError as exc:
        raise InputError("scenario", args.scenario, str(exc)) from None
    result = sim.run()
    metrics = result.metrics()
    # the same scenario in the other thermal model: does the result depend on it?
    from pneumo.sizing.thermal import model_overrides, other_model, thermal_model

    compared = other_model(thermal_model(sim.scenario)[0])
    other = load(args.scenario, [*args.overrides, *model_overrides(sim.scenario, compared)]
                 ).run().metrics()
    figures = {k: v for k, v in figure_set(result).items() if k != "flows"}
    paper = args.paper or report.default_paper()
    text = report.render(sim.scenario, result, metrics, rate, targets, figures, other, paper)
    # the PDF first: a Chromium that cannot print leaves no report half written
    pdf = report.pdf_bytes(text, pdf_path.parent if str(pdf_path.parent) else ".") \
        if args.pdf else None
    report.write_report(args.output, text)
    if pdf is not None:
        from pneumo.io.output import write_atomic

        data: bytes = pdf
        write_atomic(pdf_path, lambda fh: fh.write(data))
    if not args.quiet:
        from pneumo.sizing.checks import sizing_checks

        checks = sizing_checks(sim.scenario, metrics, rate, targets, other)
        warned = [c.name for c in checks if c.status == "warn"]
        print(f"report: {len(checks)} checks, {len(warned)} warn"
              + (f" ({', '.join(warned)})" if warned else "") + f"; written to {args.output}"
              + (f" and {pdf_path}" if args.pdf else ""))
    return 0
