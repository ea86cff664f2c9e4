"""``pneumo fit``: the command line of :mod:`pneumo.studies.fit`.

``--set`` and ``--map`` options before the first ``--experiment`` apply to every
experiment; those after an ``--experiment`` to it alone, up to the next one.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from pneumo.errors import InputError


class _InOrder(argparse.Action):
    """Keep ``--experiment``, ``--set`` and ``--map`` in the order given."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        seq = getattr(namespace, "sequence", None) or []
        seq.append((self.dest, values))
        namespace.sequence = seq


def add_fit_command(sub: Any) -> None:
    """Add ``fit`` to the subparsers ``sub``."""
    cmd = sub.add_parser(
        "fit", help="calibrate a scenario to bench logs (weighted least squares, with "
        "95 %% intervals)",
        description="Fit the --vary parameters of a scenario to logs of real strokes: "
        "each --experiment is a CSV log (header row, ',' or ';' between fields) with the "
        "--set and --map options that follow it (those before the first --experiment "
        "apply to all), run with the base file's schedule. The fit is weighted least "
        "squares over every mapped signal of every experiment (weights from each signal's "
        "noise, estimated from its second differences or given with --noise), by scipy's "
        "least_squares within the --vary ranges from the base file's values. It reports "
        "each value with its 95 %% interval (from the Jacobian at the optimum, corrected "
        "for the residuals' autocorrelation), the correlations and each signal's RMS "
        "residual, and names the parameters the logs cannot tell.",
        epilog="Example: pneumo fit base.toml --map 'time_ms=t [ms]' --map "
        "'position_mm=cylinder.x [mm]' --experiment log_5kg.csv --set "
        "'components.load.mass=5 kg' --vary 'components.load.coulomb=10:200 N' -o "
        "fitted.toml --report fit.json. Exit codes: 0 converged and identified; 1 "
        "converged with warnings, or not converged (outputs written); 2 bad input; 3 the "
        "solver failed at every trial point.")
    cmd.add_argument("scenario", metavar="BASE", help="the base scenario file (or a built-in "
                     "scenario's name)")
    cmd.add_argument("--experiment", metavar="LOG.csv", action=_InOrder, dest="experiment",
                     help="a log and, after it, its own --set and --map options (repeatable)")
    cmd.add_argument("--set", metavar="KEY=VALUE", action=_InOrder, dest="set",
                     help="override a parameter, as for 'pneumo run': of every experiment "
                     "before the first --experiment, of the one it follows after it")
    cmd.add_argument("--map", metavar="'COL=SIGNAL [UNIT]'", action=_InOrder, dest="map",
                     help="a CSV column, the signal it measures ('pneumo signals' names them; "
                     "'t' the time, required) and its unit, e.g. 'pA_bar_g=cylinder.A.p "
                     "[bar gauge]' (gauge: relative to the scenario's ambient)")
    cmd.add_argument("--vary", metavar="KEY=LO:HI", action="append", default=[],
                     help="a parameter to fit and its range, units allowed, e.g. "
                     "'components.load.coulomb=10:200 N' (repeatable)")
    cmd.add_argument("--noise", metavar="SIGNAL=VALUE", action="append", default=[],
                     help="a signal's noise (its standard deviation), e.g. "
                     "'cylinder.x=0.05 mm', instead of the estimate from the log")
    cmd.add_argument("--fit-delay", metavar="MAX", nargs="?", const="50 ms", default=None,
                     help="fit a start offset per experiment within +-MAX (default 50 ms): "
                     "the log's time zero need not be the run's")
    cmd.add_argument("--max-evaluations", metavar="N", type=int, default=400,
                     help="residual evaluations at most (each runs every experiment; "
                     "default 400)")
    cmd.add_argument("-o", "--output", metavar="FITTED.toml",
                     help="write the base scenario with the fitted values")
    cmd.add_argument("--report", metavar="FIT.json",
                     help="write the values, intervals, correlations and residuals as JSON "
                     "('-' for standard output)")
    cmd.add_argument("--plot", metavar="FIT.png",
                     help="one figure: a panel per experiment and signal, measured against "
                     "fitted, with the residuals")
    cmd.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    cmd.set_defaults(handler=_run_fit)


def split_experiments(sequence: list[tuple[str, str]]) -> tuple[list[str], list[str], list[Any]]:
    """The common --set and --map options and the experiments, in order."""
    from pneumo.studies.fit import ExperimentSpec

    common_sets: list[str] = []
    common_maps: list[str] = []
    specs: list[ExperimentSpec] = []
    for kind, value in sequence:
        if kind == "experiment":
            specs.append(ExperimentSpec(value))
        elif kind == "set":
            (specs[-1].sets if specs else common_sets).append(value)
        else:
            (specs[-1].maps if specs else common_maps).append(value)
    return common_sets, common_maps, specs


def _run_fit(args: argparse.Namespace) -> int:
    from pneumo.io.paths import check_output, check_outputs
    from pneumo.studies.fit import fit
    from pneumo.studies.fit_report import summary, write_json, write_plot, write_scenario
    from pneumo.units import UnitError, parse_quantity

    check_output("-o", args.output, ("toml",), stdout=False)
    check_output("--report", args.report, ("json",))
    check_output("--plot", args.plot, ("png", "pdf", "svg"), stdout=False)
    check_outputs([("--report", args.report)])
    common_sets, common_maps, specs = split_experiments(getattr(args, "sequence", None) or [])
    if not specs:
        raise InputError("--experiment", None, "at least one log: --experiment LOG.csv")
    delay = None
    if args.fit_delay is not None:
        try:
            delay = parse_quantity(args.fit_delay, "time")
        except UnitError as exc:
            raise InputError("--fit-delay", args.fit_delay, str(exc)) from None
        if not 0 < delay <= 1.0:
            raise InputError("--fit-delay", args.fit_delay, "a time from 0 to 1 s, e.g. 50 ms")
    if args.max_evaluations < 1:
        raise InputError("--max-evaluations", args.max_evaluations, "a number >= 1")
    noise = {}
    for item in args.noise:
        name, sep, value = item.partition("=")
        if not sep or not value.strip():
            raise InputError("--noise", item, "SIGNAL=VALUE, e.g. 'cylinder.x=0.05 mm'")
        noise[name.strip()] = value.strip()
    from pneumo.studies.sweep import StudyError

    try:
        result = fit(args.scenario, specs, args.vary, common_sets=common_sets,
                     common_maps=common_maps, fit_delay=delay, noise=noise,
                     max_evaluations=args.max_evaluations)
    except StudyError as exc:
        print(f"pneumo: {exc}", file=sys.stderr)
        return 3
    out = sys.stderr if args.report == "-" else sys.stdout
    if not args.quiet:
        print(summary(result), file=out)
    command = ["pneumo", "fit", *sys.argv[2:]] if len(sys.argv) > 2 else ["pneumo", "fit"]
    if args.output:
        write_scenario(result, args.scenario, command, args.output)
        if not args.quiet:
            print(f"fitted scenario written to {args.output}", file=out)
    if args.report:
        write_json(result, args.report)
        if not args.quiet and args.report != "-":
            print(f"report written to {args.report}", file=out)
    if args.plot:
        write_plot(result, args.plot)
        if not args.quiet:
            print(f"plot written to {args.plot}", file=out)
    return 0 if result.identified else 1
