"""The ``pneumo`` command line.

Exit codes: 0 success, 2 bad input (one line on standard error, no
traceback, no output file written), 3 the solver could not finish (the
message says at what time and in which state).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from pneumo import __version__
from pneumo.errors import InputError, SolverError

EXIT_INPUT = 2
EXIT_SOLVER = 3

_PLOT_FORMATS = ("png", "pdf", "svg")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="pneumo",
        description="Model, simulate and control pneumatic drives.",
        epilog="Run 'pneumo presets' for the built-in scenarios, 'pneumo run S1' for one.",
    )
    parser.add_argument("--version", action="version", version=f"pneumo {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    run = sub.add_parser(
        "run", help="simulate a scenario and print its summary",
        description="Simulate a scenario file (TOML) or a built-in scenario and print a "
        "summary. Outputs are written only when the run succeeds.",
        epilog="Exit codes: 0 success; 2 bad input (one line naming the file, key, value "
        "and what is allowed); 3 the solver could not finish (time and state given).",
    )
    run.add_argument("scenario", metavar="FILE",
                     help="scenario file, or the name of a built-in scenario (e.g. S1)")
    run.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append",
                     default=[], help="override a parameter, e.g. --set "
                     "components.load.mass=20 or --set 'components.cylinder.bore=63 mm' "
                     "(repeatable; validated like the file)")
    run.add_argument("--metrics-json", metavar="PATH",
                     help="write the figures of merit as JSON (SI units; '-' for stdout)")
    run.add_argument("--csv", metavar="PATH",
                     help="write every signal over time as CSV ('-' for stdout)")
    run.add_argument("--plot", metavar="PATH",
                     help="plot chamber pressures [bar abs] and position [mm] to a .png/.pdf/"
                     ".svg file; or, given a folder, write the seed's figures there as PNG "
                     "(pressures and position, regulator, piston force, flows)")
    run.add_argument("--solver", choices=("fast", "reference"),
                     help="override the scenario's solver (default: fast)")
    run.add_argument("--loop", choices=("compiled", "python"),
                     help="how a [control] loop runs: compiled whole (the default with the "
                     "fast solver and double precision) or scan by scan in Python (the "
                     "reference; the same commands and figures)")
    run.add_argument("-q", "--quiet", action="store_true", help="print no summary")

    sub.add_parser("presets", help="list the built-in scenarios",
                   description="List the built-in scenarios that 'pneumo run NAME' runs.")

    sig = sub.add_parser(
        "signals", help="list the signals a scenario records, with units",
        description="Run a scenario and list every signal it records: name, unit and "
        "meaning (the columns of 'pneumo run --csv').")
    sig.add_argument("scenario", metavar="FILE",
                     help="scenario file, or the name of a built-in scenario (e.g. paper)")
    sig.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append",
                     default=[], help="override a parameter, as for 'pneumo run'")
    sig.add_argument("--plant", action="store_true",
                     help="list the plant's runtime inputs and outputs instead (what "
                     "Plant.step takes and returns; see docs/plant.md), without running")
    _add_study_commands(sub)
    from pneumo.export.commands import add_commands

    add_commands(sub)
    _add_teaching_commands(sub)
    from pneumo.sizing.commands import add_sizing_commands

    add_sizing_commands(sub)
    from pneumo.commissioning.commands import add_commands as add_commissioning_commands

    add_commissioning_commands(sub)
    from pneumo.commissioning.linear_command import add_linear_command

    add_linear_command(sub)
    from pneumo.commissioning.fmu import add_fmu_command

    add_fmu_command(sub)
    return parser


def _add_study_commands(sub: argparse._SubParsersAction) -> None:
    """``sweep``, ``optimize`` and ``sensitivity`` (see :mod:`pneumo.studies.commands`)."""
    from pneumo.studies.commands import add_study_commands

    add_study_commands(sub)


def _add_teaching_commands(sub: argparse._SubParsersAction) -> None:
    """``animate`` and ``serve`` (see :mod:`pneumo.teaching.commands`)."""
    from pneumo.teaching.commands import add_teaching_commands

    add_teaching_commands(sub)
    from pneumo.schematic.commands import add_schematic_command

    add_schematic_command(sub)


def _check_output(option: str, path: str | None, suffixes: Sequence[str] = (),
                  stdout: bool = True) -> None:
    from pneumo.io.paths import check_output

    check_output(option, path, suffixes, stdout=stdout)


def _fmt(value: float | None, scale: float, unit: str, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value * scale:.{digits}g} {unit}"


def summary(sim_name: str, description: str, metrics: dict[str, float | None],
            info: dict[str, object], thermal: str | None = None) -> str:
    """Short readable summary of one run; ``thermal`` says which thermal model ran."""
    m = metrics
    lines = [f"{sim_name}: {description}" if description else sim_name]
    steps = info.get("accepted")
    elapsed = info.get("elapsed_s")
    solver = f"solver {info.get('solver')}"
    if steps is not None:
        solver += f", {steps} steps"
    if isinstance(elapsed, float):
        solver += f", {elapsed * 1e3:.1f} ms"
    lines.append(f"  {solver}")
    if thermal is not None:
        lines.append(f"  thermal model: {thermal}")
    rows = []
    # a closed loop holds a position, a speed or a force: reaching no end stop is no news
    closed = m.get("valve_switches") is not None
    if m.get("x_final") is not None:
        rows += [
            ("piston starts to move", "t_move", _fmt(m["t_move"], 1e3, "ms")),
            *([] if closed and m.get("t_stroke_end") is None else [
                ("reaches an end stop", "t_stroke_end", _fmt(m["t_stroke_end"], 1e3, "ms"))]),
            ("peak speed", "v_max", _fmt(m["v_max"], 1.0, "m/s")),
            ("final position", "x_final", _fmt(m["x_final"], 1e3, "mm")),
            ("chamber A at the end", "pA_final", _fmt(m["pA_final"], 1e-5, "bar abs")
             + ", " + _fmt(m["TA_final"], 1.0, "K")),
            ("chamber B at the end", "pB_final", _fmt(m["pB_final"], 1e-5, "bar abs")
             + ", " + _fmt(m["TB_final"], 1.0, "K")),
        ]
    if m.get("p_tank_final") is not None:
        rows.append(("tank at the end", "p_tank_final", _fmt(m["p_tank_final"], 1e-5, "bar abs")
                     + ", " + _fmt(m["T_tank_final"], 1.0, "K")))
    if m.get("air_kg") is not None:
        rows.append(("air consumed", "air_nl", _fmt(m["air_nl"], 1.0, "NL") + " ("
                     + _fmt(m["air_kg"], 1e3, "g") + ")"))
    if m.get("x_final") is not None and m.get("strokes"):
        rows += [
            ("extension stroke time", "t_extend", _fmt(m.get("t_extend"), 1e3, "ms")),
            ("retraction stroke time", "t_retract", _fmt(m.get("t_retract"), 1e3, "ms")),
            ("impact speed, extended", "v_impact_extended",
             _fmt(m.get("v_impact_extended"), 1.0, "m/s")),
            ("impact speed, retracted", "v_impact_retracted",
             _fmt(m.get("v_impact_retracted"), 1.0, "m/s")),
            ("peak pressure A / B", "pA_max", _fmt(m.get("pA_max"), 1e-5, "bar abs") + " / "
             + _fmt(m.get("pB_max"), 1e-5, "bar abs")),
        ]
        for end, word in (("extended", "extending"), ("retracted", "retracting")):
            if m.get(f"v_cushion_{end}") is not None:
                rows.append((f"cushion entry, {word}", f"v_cushion_{end}",
                             _fmt(m[f"v_cushion_{end}"], 1.0, "m/s") + ", "
                             + _fmt(m[f"E_cushion_{end}"], 1.0, "J") + "; peak "
                             + _fmt(m[f"p_cushion_{end}"], 1e-5, "bar abs") + ", absorbed "
                             + _fmt(m[f"E_absorbed_{end}"], 1.0, "J")))
            if m.get(f"rebound_{end}") is not None:
                turns = m[f"rebound_turns_{end}"] or 0.0
                rows.append((f"cushion rebound, {word}", f"rebound_{end}",
                             "none" if not turns else
                             f"turned back {turns:g} time{'s' if turns != 1 else ''}, "
                             "the farthest " + _fmt(m[f"rebound_{end}"], 1e3, "mm", 3)))
        if m.get("cycles"):
            rows.append(("cycles, air per cycle", "air_nl_per_cycle",
                         f"{m['cycles']:g}, " + _fmt(m.get("air_nl_per_cycle"), 1.0, "NL")))
    if m.get("valve_switches") is not None:
        rows += [(label, key, _fmt(m.get(key), scale, unit)) for label, key, scale, unit in (
            ("steady-state error", "sse_mm", 1.0, "mm"),
            ("overshoot", "overshoot_mm", 1.0, "mm"),
            ("settled to +-0.5 mm after", "settling_s", 1.0, "s"),
            ("rise time 10-90 %", "rise_s", 1.0, "s"),
            ("largest following error", "max_following_error_mm", 1.0, "mm"),
            ("worst speed deviation", "speed_error_pct", 1.0, "%"),
            ("worst force deviation", "force_error_pct", 1.0, "%"),
            ("valve switches", "valve_switches", 1.0, ""),
        ) if m.get(key) is not None]
    if m.get("p_regulator_min") is not None:
        rows.append(("lowest regulator outlet", "p_regulator_min",
                     _fmt(m["p_regulator_min"], 1e-5, "bar abs")))
    if not rows:
        return "\n".join(lines)
    width = max(len(r[0]) for r in rows)
    key_width = max(len(r[1]) for r in rows)
    lines += [f"  {label:<{width}}  {key:<{key_width}}  {text}" for label, key, text in rows]
    return "\n".join(lines)


def _is_folder(path: str) -> bool:
    p = Path(path)
    try:
        is_dir = p.is_dir()
    except OSError:  # a name too long to look up: the output checks say so
        is_dir = False
    return is_dir or path.endswith(("/", os.sep)) or not p.suffix


def _run(args: argparse.Namespace) -> int:
    from pneumo.io.paths import STDOUT, check_outputs

    check_outputs([("--csv", args.csv), ("--metrics-json", args.metrics_json)])
    _check_output("--csv", args.csv)
    if args.plot and _is_folder(args.plot):
        from pneumo.io.paths import check_name_length, check_output_folder

        check_name_length("--plot", args.plot, extra=0)
        folder = Path(args.plot)
        if folder.exists() and not folder.is_dir():
            raise InputError("--plot", args.plot, "a folder, or a file ending in .png, .pdf "
                             "or .svg")
        check_output_folder("--plot", args.plot)
    else:
        _check_output("--plot", args.plot, _PLOT_FORMATS, stdout=False)
    _check_output("--metrics-json", args.metrics_json)

    from pneumo.io import output
    from pneumo.simulation import load

    sim = load(args.scenario, args.overrides)
    result = sim.run(solver=args.solver, loop=args.loop)
    metrics = result.metrics()
    # standard output carries the data when an output is '-': no summary then
    talk = not args.quiet and STDOUT not in (args.csv, args.metrics_json)
    if talk:
        from pneumo.sizing.notes import run_notes
        from pneumo.sizing.thermal import thermal_model

        print(summary(sim.name, sim.scenario.info.description, metrics, result.info,
                      thermal_model(sim.scenario)[1]))
        for line in run_notes(sim.scenario, metrics):
            print(f"  {line}")
    if args.csv:
        output.write_csv(result, args.csv)
    if args.plot and _is_folder(args.plot):
        for path in output.write_figures(result, args.plot):
            if talk:
                print(f"  wrote {path}")
    elif args.plot:
        output.write_plot(result, args.plot)
    if args.metrics_json:
        output.write_metrics(metrics, args.metrics_json)
    return 0


def _signals(args: argparse.Namespace) -> int:
    from pneumo.simulation import load

    sim = load(args.scenario, args.overrides)
    if args.plant:
        plant = sim.plant()
        for title, channels in (("inputs", plant.inputs), ("outputs", plant.outputs)):
            rows = [(c.name, c.unit, c.doc) for c in channels.values()]
            w_name = max(len(r[0]) for r in rows)
            w_unit = max(len(r[1]) for r in rows)
            print(f"{len(rows)} {title} of the plant of {sim.name}")
            for name, unit, text in rows:
                print(f"  {name:<{w_name}}  {unit:<{w_unit}}  {text}")
        return 0
    result = sim.run()
    rows = [("t", "s", "time")] + [(s.name, s.unit, s.description)
                                   for s in result.signals.values()]
    w_name = max(len(r[0]) for r in rows)
    w_unit = max(len(r[1]) for r in rows)
    print(f"{len(rows) - 1} signals of {result.info.get('scenario', args.scenario)}")
    for name, unit, text in rows:
        print(f"{name:<{w_name}}  {unit:<{w_unit}}  {text}")
    return 0


def _presets() -> int:
    from pneumo.simulation import presets

    items = presets()
    width = max(len(n) for n in items)
    for name, text in items.items():
        print(f"{name:<{width}}  {text}")
    return 0


class _TerminatedError(BaseException):
    """SIGTERM arrived: unwind (temporary files are removed on the way) and exit 143."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise _TerminatedError


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pneumo`` command."""
    parser = _parser()
    args = parser.parse_args(argv)
    if threading.current_thread() is threading.main_thread() and args.command != "serve":
        # uvicorn handles SIGTERM itself for 'serve'
        signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "presets":
            return _presets()
        if args.command == "signals":
            return _signals(args)
        if getattr(args, "handler", None) is not None:
            return int(args.handler(args))
        parser.print_help()
        return EXIT_INPUT
    except InputError as exc:
        print(f"pneumo: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except SolverError as exc:
        print(f"pneumo: {exc}", file=sys.stderr)
        return EXIT_SOLVER
    except KeyboardInterrupt:
        print("pneumo: interrupted", file=sys.stderr)
        return 130
    except _TerminatedError:
        print("pneumo: terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    except MemoryError:
        print("pneumo: the run needs more memory than this computer gives it; shorten "
              "simulation.t_end or lower simulation.max_steps (a study: fewer designs, "
              "--max-designs)", file=sys.stderr)
        return EXIT_SOLVER
    except BrokenPipeError:
        # the reader (head, less) went away: stop quietly, as Unix tools do
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
