"""The study commands of the ``pneumo`` command line: sweep, optimize, sensitivity and tune.

:func:`add_study_commands` adds their parsers; each parser's ``handler``
runs it.  Importing this module is cheap (the numerical libraries are
imported when a command runs).
"""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from pneumo.budget import MAX_DESIGNS
from pneumo.errors import InputError

_VARY_HELP = ("a parameter to vary, as --set takes it (the 'components.' prefix may be left "
              "out): KEY=START:STOP:N (N values, ends included; units allowed: "
              "cylinder.bore=32mm:100mm:8, supply.p=4:8:5 bar gauge), KEY=a,b,c (a list; "
              "'32,50,63 mm' puts the unit on all) or KEY=VALUE; KEY1,KEY2=SPEC sets several "
              "keys to the same values, e.g. supply.p,cylinder.pB0=5,6,7 bar abs (repeatable)")
_SET_HELP = "override a parameter of the scenario before the study (repeatable), as for run"
_WHERE_EPILOG = ("Runs go to --workers local processes (default: every core) or to an existing "
                 "dask.distributed cluster with --dask tcp://HOST:8786; the results are the "
                 "same either way. Exit codes: 0 success; 2 bad input (one line naming the "
                 "option, the value and what is allowed); 3 the study could not finish.")


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid count {text!r}: a whole number >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"invalid count {text!r}: a whole number >= 1")
    return value


def _common(p: argparse.ArgumentParser, vary_help: str = _VARY_HELP) -> None:
    p.add_argument("scenario", metavar="FILE",
                   help="scenario file, or the name of a built-in scenario (e.g. S1)")
    p.add_argument("--vary", metavar="KEY=SPEC", action="append", default=[], required=True,
                   help=vary_help)
    p.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                   help=_SET_HELP)
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", metavar="N", type=_positive,
                       help="local worker processes (default: every core; 1 runs in this "
                       "process)")
    where.add_argument("--dask", metavar="ADDRESS",
                       help="run on the dask.distributed scheduler at ADDRESS (e.g. "
                       "tcp://10.0.0.5:8786)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the sampled designs (default 0: the same points every time)")
    p.add_argument("--solver", choices=("fast", "reference"),
                   help="override the scenario's solver (default: fast)")
    p.add_argument("-q", "--quiet", action="store_true", help="print no progress or summary")
    p.add_argument("--max-designs", metavar="N", type=_positive, default=MAX_DESIGNS,
                   help=f"the most designs (runs) the study may make (default {MAX_DESIGNS}); "
                   "a study of more is refused before it starts")


def add_study_commands(sub: Any) -> None:
    """Add ``sweep``, ``optimize``, ``sensitivity`` and ``tune`` to the subparsers ``sub``."""
    sweep = sub.add_parser(
        "sweep", help="run a scenario over a design space into a table",
        description="Run a scenario over a design space: a full grid of the --vary values, "
        "a Latin hypercube (--lhs N) or random points (--random N). Each row holds the "
        "design's index, the varied values (SI units) and every figure of "
        "'pneumo run --metrics-json'; a run that fails is a row with its error. Rows are "
        "journaled beside the output as they finish (OUT.journal), so an interrupted sweep "
        "keeps them and --resume runs only what is missing.",
        epilog=_WHERE_EPILOG)
    _common(sweep)
    design = sweep.add_mutually_exclusive_group()
    design.add_argument("--lhs", metavar="N", type=_positive,
                        help="N points of a Latin hypercube over the ranges (START:STOP)")
    design.add_argument("--random", metavar="N", type=_positive,
                        help="N uniform random points over the ranges")
    sweep.add_argument("-o", "--output", metavar="OUT", required=True,
                       help="table to write: OUT.parquet or OUT.csv")
    sweep.add_argument("--resume", action="store_true",
                       help="continue an interrupted sweep from OUT.journal")
    sweep.add_argument("--plot", metavar="PATH",
                       help="plot a metric against one varied key (lines) or two (heat map) "
                       "(.png/.pdf/.svg)")
    sweep.add_argument("--plot-metric", metavar="METRIC", default="t_extend",
                       help="metric of --plot (default t_extend, the extension stroke time; "
                       "t_retract for the return stroke)")
    sweep.add_argument("--plot-x", metavar="KEY", help="varied key on the x axis (default: the "
                       "first --vary)")
    sweep.add_argument("--plot-y", metavar="KEY", help="varied key of the heat map's y axis "
                       "(default: the second --vary; 'none' draws lines)")
    sweep.set_defaults(handler=_finishing(_run_sweep))

    opt = sub.add_parser(
        "optimize", help="find the design that minimises a metric under constraints",
        description="Minimise (or maximise) a metric over the --vary ranges subject to "
        "constraints on other metrics, with scipy's differential evolution (global, "
        "derivative-free, reproducible with --seed). Prints the best design and writes "
        "its scenario file.",
        epilog=_WHERE_EPILOG.replace("0 success;", "0 success; 1 no design met every "
                                     "constraint (the least bad one is printed and written);"))
    _common(opt, "a parameter to optimise over: KEY=LO:HI (a continuous range, units allowed: "
            "cylinder.bore=32mm:100mm) or KEY=a,b,c (a choice) (repeatable)")
    goal = opt.add_mutually_exclusive_group(required=True)
    goal.add_argument("--minimize", metavar="METRIC", help="metric to minimise, e.g. air_nl")
    goal.add_argument("--maximize", metavar="METRIC", help="metric to maximise")
    opt.add_argument("--subject-to", metavar="CONSTRAINT", action="append", default=[],
                     help="a constraint METRIC<=VALUE or METRIC>=VALUE in SI units, e.g. "
                     "'t_stroke_end<=0.3' (repeatable)")
    opt.add_argument("--maxiter", type=_positive, default=30,
                     help="generations of differential evolution (default 30)")
    opt.add_argument("--popsize", type=_positive, default=10,
                     help="population per varied key (default 10)")
    opt.add_argument("-o", "--output", metavar="BEST.toml",
                     help="write the best design's scenario file here")
    opt.set_defaults(handler=_finishing(_run_optimize))

    sens = sub.add_parser(
        "sensitivity", help="global sensitivity indices (Sobol or Morris) of metrics",
        description="Global sensitivity of metrics to the --vary ranges: Sobol indices "
        "(first order S1 and total ST, Saltelli sampling) or Morris elementary effects "
        "(mu*, sigma), computed with SALib.",
        epilog=_WHERE_EPILOG)
    _common(sens, "a parameter and its range: KEY=LO:HI (units allowed) (repeatable)")
    sens.add_argument("--method", choices=("sobol", "morris"), default="sobol",
                      help="Sobol indices (default) or Morris screening")
    sens.add_argument("--metric", metavar="METRIC", action="append", default=[],
                      help="metric to analyse (repeatable; default t_extend and air_nl)")
    sens.add_argument("-n", "--samples", metavar="N", type=_positive, default=64,
                      help="base samples: Sobol runs N*(2D+2), Morris N*(D+1) "
                      "(default 64; a power of two for Sobol)")
    sens.add_argument("-o", "--output", metavar="OUT.csv",
                      help="write the indices as CSV")
    sens.set_defaults(handler=_finishing(_run_sensitivity))
    _add_tune(sub)
    from pneumo.studies.fit_command import add_fit_command

    add_fit_command(sub)


def _add_tune(sub: Any) -> None:
    tune = sub.add_parser(
        "tune", help="one set of controller gains for a whole range of conditions",
        description="Find the controller gains whose worst case over a range of conditions "
        "(a grid of the --over ranges, corners included, or a seeded sample) is best: the "
        "largest --minimize metric over the conditions is minimised, with every --target met "
        "in every condition, by differential evolution over the --vary ranges (log scale "
        "where both ends are > 0). Every run is the compiled closed loop; a run that fails "
        "counts as infinitely bad. Prints the gains and the worst figures before and after, "
        "and writes the scenario file with the tuned gains and how they were found.",
        epilog=_WHERE_EPILOG.replace("0 success;", "0 success; 1 a target is missed by the "
                                     "best gains found, or the validation conditions do not "
                                     "hold the worst case (they are printed and written);"))
    _common(tune, "a gain to tune and its range: control.gains.NAME=LO:HI (units allowed: "
            "control.gains.t_lag=2:12 ms, control.gains.kv=500:5000) (repeatable)")
    tune.add_argument("--over", metavar="KEY=SPEC", action="append", default=[], required=True,
                      help="a condition range the gains must hold over, as --vary takes keys: "
                      "KEY=LO:HI (--grid values from end to end, or sampled), KEY=LO:HI:N or "
                      "KEY=a,b,c, e.g. 'load.mass=5:40 kg', 'supply.p=5:8 bar abs' "
                      "(repeatable)")
    tune.add_argument("--bundle", metavar="'KEY=VALUE; KEY=VALUE'", action="append",
                      default=[], dest="bundles",
                      help="coupled conditions set together, e.g. a start: 'cylinder.x0=0 mm; "
                      "cylinder.pA0=1 bar abs; cylinder.pB0=7 bar abs' (repeatable: every "
                      "--over condition runs with each bundle)")
    tune.add_argument("--minimize", metavar="METRIC", required=True,
                      help="metric whose worst case is minimised, e.g. sse_mm, overshoot_mm, "
                      "settling_s, speed_error_pct")
    tune.add_argument("--target", metavar="CONSTRAINT", action="append", default=[],
                      help="a target met in every condition: METRIC<=VALUE or METRIC>=VALUE "
                      "in the metric's unit or with a unit, e.g. 'overshoot_mm<=1', "
                      "'settling_s<=600 ms' (repeatable)")
    design = tune.add_mutually_exclusive_group()
    design.add_argument("--grid", metavar="N", type=_positive, default=3,
                        help="values of each --over range, ends included (default 3: ends "
                        "and middle)")
    design.add_argument("--samples", metavar="N", type=_positive,
                        help="N Latin hypercube samples of the --over ranges (seeded by "
                        "--seed) instead of a grid")
    tune.add_argument("--budget", metavar="RUNS", type=_positive, default=3000,
                      help="closed-loop runs the search may make, validation included "
                      "(default 3000)")
    tune.add_argument("--validate", metavar="N", type=_positive,
                      help="validation conditions, never tuned on: a seeded Latin hypercube "
                      "of the --over ranges the tuned gains are checked over (default and "
                      "least: twice the tuning conditions); where they miss what the tuning "
                      "ones promise, their worst join the tuning set and the search goes on")
    tune.add_argument("--popsize", metavar="N", type=_positive, default=5,
                      help="differential evolution's population per gain (default 5)")
    tune.add_argument("-o", "--output", metavar="TUNED.toml",
                      help="write the scenario with the tuned gains here")
    tune.add_argument("--report", metavar="PATH",
                      help="write the report: PATH.md (Markdown) or PATH.json")
    tune.set_defaults(handler=_finishing(_run_tune))


@contextmanager
def _workers(args: argparse.Namespace) -> Iterator[Any]:
    """The --workers or --dask of ``args``, closed (a Dask client) at the end."""
    if args.dask:
        from pneumo.studies.executors import connect

        workers = connect(args.dask)
    else:
        workers = args.workers
    try:
        yield workers
    finally:
        close = getattr(workers, "close", None)
        if callable(close):
            close()


def _finishing(handler: Callable[[argparse.Namespace], int]
               ) -> Callable[[argparse.Namespace], int]:
    """``handler``, with a study that could not finish reported in one line, exit code 3."""

    @functools.wraps(handler)
    def run(args: argparse.Namespace) -> int:
        from pneumo.studies.sweep import StudyError

        try:
            return handler(args)
        except StudyError as exc:
            print(f"pneumo: {exc}", file=sys.stderr)
            return 3

    return run


def _output(path: str | None, suffix: str = ".toml") -> None:
    """An InputError unless ``path`` (if given) is a writable file name ending in ``suffix``."""
    if path:
        from pneumo.studies import store

        store.check_writable(path, "-o")
        if not path.endswith(suffix):
            raise InputError("-o", path, f"a file name ending in {suffix}")


def _check_plot(args: argparse.Namespace) -> None:
    """Refuse bad --plot options before any run."""
    from pneumo.studies.plotting import check_metric, check_plot_path, pick_key
    from pneumo.studies.space import parse_space
    from pneumo.studies.sweep import load_study

    check_plot_path(args.plot)
    check_metric(args.plot_metric)
    study = load_study(args.scenario, args.overrides)
    keys = [v.key for v in parse_space(args.vary, study.document, need_n=False,
                                       max_designs=args.max_designs)]
    pick_key(args.plot_x, keys, "--plot-x")
    if args.plot_y is not None and args.plot_y.lower() != "none":
        pick_key(args.plot_y, keys, "--plot-y")


def _run_sweep(args: argparse.Namespace) -> int:
    from pneumo.studies import store
    from pneumo.studies.sweep import sweep

    store.table_format(args.output, "-o")
    store.check_writable(args.output, "-o", journal=True)
    if args.plot:
        _check_plot(args)
    design = "lhs" if args.lhs else "random" if args.random else "grid"
    with _workers(args) as workers:
        df = sweep(args.scenario, args.vary, design=design, n=args.lhs or args.random,
                   seed=args.seed, workers=workers, out=args.output, resume=args.resume,
                   overrides=args.overrides, solver=args.solver,
                   progress=not args.quiet, max_designs=args.max_designs)
    failed = int((df["error"] != "").sum())
    if len(df) and failed == len(df):
        first = str(df["error"][df["error"] != ""].iloc[0])
        print(f"pneumo: every design failed ({failed} of {len(df)}; table written to "
              f"{args.output}); the first: {first}", file=sys.stderr)
        return 3
    if args.plot:
        from pneumo.studies.plotting import write_plot

        write_plot(df, args.plot, args.plot_metric, args.plot_x, args.plot_y)
    if not args.quiet:
        elapsed = df.attrs.get("elapsed_s", 0.0)
        print(f"sweep: {len(df)} designs, {failed} failed, {elapsed:.1f} s; table written to "
              f"{args.output}" + (f", plot to {args.plot}" if args.plot else ""))
        from pneumo.studies.plotting import stroke_notes

        strokes = stroke_notes(df)
        if strokes:
            print("  " + "; ".join(strokes))
    return 0


def _run_optimize(args: argparse.Namespace) -> int:
    from pneumo.studies.optimize import optimize, parse_constraint

    constraints = [parse_constraint(c) for c in args.subject_to]
    _output(args.output)
    with _workers(args) as workers:
        best = optimize(args.scenario, args.vary, minimize=args.minimize,
                        maximize=args.maximize, constraints=constraints,
                        overrides=args.overrides, solver=args.solver, seed=args.seed,
                        maxiter=args.maxiter, popsize=args.popsize, workers=workers,
                        progress=not args.quiet, max_designs=args.max_designs)
    print(best.summary())
    if args.output:
        best.write_scenario(args.output)
        print(f"scenario of the best design written to {args.output}")
    return 0 if best.feasible else 1


def _run_sensitivity(args: argparse.Namespace) -> int:
    from pneumo.studies.sensitivity import sensitivity

    _output(args.output, ".csv")
    with _workers(args) as workers:
        table = sensitivity(args.scenario, args.vary, method=args.method,
                            metrics=args.metric or ["t_extend", "air_nl"],
                            samples=args.samples, seed=args.seed, overrides=args.overrides,
                            solver=args.solver, workers=workers,
                            progress=not args.quiet, max_designs=args.max_designs)
    print(table.to_string(index=False, float_format=lambda x: f"{x:.3f}"))
    if args.output:
        from pneumo.io.output import write_atomic

        data = table.to_csv(index=False, float_format="%.6g").encode()
        write_atomic(args.output, lambda fh: fh.write(data))
    return 0


def _run_tune(args: argparse.Namespace) -> int:
    from pneumo.studies import store
    from pneumo.studies.tune import tune
    from pneumo.studies.tune_report import check_report_path, summary, write_report, write_scenario

    _output(args.output)
    if args.report:
        check_report_path(args.report)
        store.check_writable(args.report, "--report")
    with _workers(args) as workers:
        tuned = tune(args.scenario, args.vary, args.over, minimize=args.minimize,
                     targets=args.target, grid_n=args.grid, samples=args.samples,
                     seed=args.seed, budget=args.budget, popsize=args.popsize,
                     overrides=args.overrides, solver=args.solver, workers=workers,
                     progress=not args.quiet, validate=args.validate,
                     bundles=args.bundles, max_designs=args.max_designs)
    if not args.quiet:
        print(summary(tuned))
    if args.output:
        write_scenario(tuned, args.output)
        if not args.quiet:
            print(f"tuned scenario written to {args.output}")
    if args.report:
        write_report(tuned, args.report)
        if not args.quiet:
            print(f"report written to {args.report}")
    return 0 if tuned.feasible and tuned.validated else 1
