"""What :func:`pneumo.studies.tune.tune` found, in words: the summary, the report, the tuned file.

The tuned scenario is the original file, every line and comment kept, with the
tuned values in its ``[control.gains]`` table and a comment block above the
table that says how they were found: the command line (it runs again as it is),
the conditions and the worst figures before and after.  The block is written
between ``# >>> pneumo tune`` and ``# <<< pneumo tune``, so tuning the tuned file
again replaces it.  The comment holds no time or date: the same command writes
the same file.
"""

from __future__ import annotations

import json
import math
import shlex
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pneumo.errors import InputError
from pneumo.io.output import write_atomic
from pneumo.results.metric_info import METRICS
from pneumo.studies.runner import ERROR, set_values
from pneumo.studies.space import Value, Variable

if TYPE_CHECKING:
    from pneumo.studies.optimize import Constraint
    from pneumo.studies.tune import Evaluation, Gain, Tuning

MARKER = "pneumo tune"


def command_line(t: Tuning) -> str:
    """The ``pneumo tune`` command that finds these gains again (output options left out)."""
    words = ["pneumo", "tune", t.study.source]
    for g in t.gains:
        words += ["--vary", g.variable.text]
    for v in t.over:
        words += ["--over", v.text]
    for b in t.bundles:
        words += ["--bundle", "; ".join(f"{k.removeprefix('components.')}={v}"
                                        for k, v in b.items())]
    for item in t.overrides:
        words += ["--set", item]
    words += ["--minimize", t.objective]
    for c in t.targets:
        words += ["--target", c.text]
    if t.samples is not None:
        words += ["--samples", str(t.samples)]
    else:
        words += ["--grid", str(t.grid_n)]
    words += ["--budget", str(t.budget), "--popsize", str(t.popsize), "--seed", str(t.seed)]
    if t.study.solver:
        words += ["--solver", t.study.solver]
    return shlex.join(words)


def number_text(x: float) -> str:
    """``x`` to four significant digits, without an exponent from 0.001 to a million.

    >>> number_text(30000.0), number_text(20721.4), number_text(0.0229512), number_text(2e-7)
    ('30000', '20720', '0.02295', '2e-07')
    """
    if x == 0 or not math.isfinite(x) or not 1e-3 <= abs(x) < 1e6:
        return f"{x:.4g}"
    rounded = float(f"{x:.4g}")
    decimals = max(0, 3 - math.floor(math.log10(abs(rounded))))
    return f"{rounded:.{decimals}f}".rstrip("0").rstrip(".") if decimals else f"{rounded:.0f}"


def metric_text(metric: str, value: float) -> str:
    """``0.0123 mm``; ``none`` for an infinitely bad value (a failed run, or no figure).

    >>> metric_text("sse_mm", 0.012345), metric_text("settling_s", math.inf)
    ('0.01235 mm', 'none')
    """
    if not math.isfinite(value):
        return "none"
    info = METRICS.get(metric)
    factor, unit = (info.factor, info.unit) if info else (1.0, "")
    return f"{number_text(value * factor)} {unit}".strip()


def worst_text(ev: Evaluation, metric: str, op: str = "<=") -> tuple[str, int]:
    """The worst ``metric`` of ``ev`` written out, and its condition's index.

    A run that failed is ``run failed``; a run without the figure (a settling
    time never reached within the run) is ``none``.
    """
    value, i = ev.worst(metric, op)
    if not math.isfinite(value) and ev.rows[i].get(ERROR):
        return "run failed", i
    return metric_text(metric, value), i


def tuned_number(g: Gain, values: dict[str, Value]) -> float:
    """The tuned gain ``g`` in the unit of its ``--vary`` range."""
    value = values.get(g.variable.key)
    if value is None or value == g.start_value:
        return g.variable.display(g.start_si)
    if isinstance(value, str):
        return float(value.split()[0])
    return float(value)


def _met(c: Constraint, ev: Evaluation) -> bool:
    return not ev.failed and c.violation(ev.worst(c.metric, c.op)[0]) == 0


def _ranges(t: Tuning) -> str:
    parts = []
    for v in t.over:
        key = v.key.removeprefix("components.")
        if v.lo is not None and not (t.samples is None and v.values):
            parts.append(f"{key} {_range(v)} {v.unit}".rstrip())
        else:
            parts.append(f"{key} " + ", ".join(str(x) for x in v.values))
    return ", ".join(parts)


def _range(v: Variable) -> str:
    return f"{number_text(float(v.lo or 0.0))} to {number_text(float(v.hi or 0.0))}"


def _figures(t: Tuning) -> list[tuple[str, str, str, str, str]]:
    """Rows (metric, before, after, worst condition after, target note)."""
    rows = []
    for metric, op, c in [(t.objective, "<=", None), *((c.metric, c.op, c) for c in t.targets)]:
        before, _ = worst_text(t.before, metric, op)
        after, where = worst_text(t.after, metric, op)
        note = "minimised" if c is None else (
            f"{c.text}: {'met' if _met(c, t.after) else 'MISSED'} (before: "
            f"{'met' if _met(c, t.before) else 'missed'})")
        rows.append((metric, before, after, t.label(where), note))
    return rows


def _table(rows: list[list[str]], right: set[int]) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return ["  " + "  ".join(cell.rjust(w) if i in right else cell.ljust(w)
                             for i, (cell, w) in enumerate(zip(r, widths, strict=True))).rstrip()
            for r in rows]


def summary(t: Tuning) -> str:
    """The lines ``pneumo tune`` prints."""
    goal = f"the worst {t.objective}" + (
        ", targets " + ", ".join(c.text for c in t.targets) if t.targets else "")
    lines = [f"tune: {goal}, over {len(t.conditions)} conditions ({t.design}: {_ranges(t)})",
             f"  {t.runs} closed-loop runs ({t.evaluations} sets of gains) in "
             f"{t.elapsed_s:.1f} s: {t.runs_per_s:.0f} runs/s on {t.workers}; differential "
             f"evolution, seed {t.seed}"]
    gains = [["gain", "start", "", "tuned", "range"]]
    for g in t.gains:
        v = g.variable
        unit = f" [{v.unit}]" if v.unit else ""
        gains.append([g.name + unit, number_text(v.display(g.start_si)), "->",
                      number_text(tuned_number(g, t.values)),
                      f"{_range(v)}" + (" (log)" if g.log else "")])
    lines += _table(gains, {1, 3})
    figures = [["worst case", "start", "", "tuned", "worst condition (tuned)", ""]]
    figures += [[m, b, "->", a, where, note] for m, b, a, where, note in _figures(t)]
    lines += _table(figures, {1, 3})
    if t.after.failed:
        first = t.after.failed[0]
        lines.append(f"  {len(t.after.failed)} runs of the tuned gains failed; "
                     f"{t.label(first)}: {t.after.rows[first][ERROR]}")
    lines += validation_lines(t)
    if t.targets:
        lines.append("  every target met in every condition" if t.feasible else
                     "  targets missed: the gains that miss them least are the ones written")
    return "\n".join(lines)


def validation_lines(t: Tuning) -> list[str]:
    """What the validation conditions say of the tuned gains."""
    check = t.validation
    if check is None:
        return []
    worst, where = worst_text(check, t.objective)
    tuned, _ = worst_text(t.after, t.objective)
    lines = [f"  validation over {len(t.validation_conditions)} conditions never tuned on "
             f"({t.validation_design}): worst {t.objective} {worst} at "
             f"{t.validation_label(where)} (tuning: {tuned})"]
    for c in t.targets:
        value, at = worst_text(check, c.metric, c.op)
        met = not check.failed and c.violation(check.worst(c.metric, c.op)[0]) == 0
        lines.append(f"    {c.text}: worst {value} at {t.validation_label(at)}: "
                     + ("met" if met else "MISSED"))
    if check.failed:
        first = check.failed[0]
        lines.append(f"    {len(check.failed)} validation runs failed; "
                     f"{t.validation_label(first)}: {check.rows[first][ERROR]}")
    if t.added:
        lines.append(f"  {t.rounds} rounds: validation failed {t.rounds - 1} time(s) and its "
                     f"{len(t.added)} worst conditions joined the tuning ones")
    if not t.validated:
        lines.append("  VALIDATION FAILED: the worst case holds at the tuning conditions only"
                     " (raise --budget, or tune over a finer --grid)")
    return lines


def comment(t: Tuning) -> str:
    """The comment block above the tuned ``[control.gains]`` (no time: the same every run)."""
    lines = [f"[control.gains] tuned: the worst {t.objective} over {len(t.conditions)} "
             f"conditions minimised ({t.design}: {_ranges(t)}), by",
             f"  {command_line(t)}",
             "worst case, the scenario's gains -> these:"]
    for metric, before, after, where, note in _figures(t):
        text = f"  {metric}: {before} -> {after} (at {where})"
        lines.append(text + ("" if note == "minimised" else f"; {note}"))
    before = ", ".join(f"{g.name} = {number_text(g.variable.display(g.start_si))} "
                       f"{g.variable.unit}".rstrip() for g in t.gains)
    lines.append(f"{t.runs} runs, differential evolution (seed {t.seed}); before: {before}")
    lines += [line.strip() for line in validation_lines(t)]
    return "\n".join(lines)


def write_scenario(t: Tuning, path: str | Path) -> None:
    """Write the original file with the tuned gains and :func:`comment` (atomically)."""
    from pneumo.io.scenario import read_document
    from pneumo.studies.sweep import scenario_path
    from pneumo.studies.tomlout import dumps, set_in_table

    source, _ = scenario_path(t.study.source)
    names = {g.variable.key: g.name for g in t.gains}
    meant, _ = set_values(read_document(source), t.values)
    text = set_in_table(source.read_text(encoding="utf-8"), "control.gains",
                        {names[k]: v for k, v in t.values.items()}, comment(t), MARKER)
    try:
        same = tomllib.loads(text) == meant
    except tomllib.TOMLDecodeError:
        same = False
    if not same:  # gains written inline or as dotted keys: the whole document, rewritten
        text = dumps(meant, comment(t))
    data = text.encode("utf-8")
    write_atomic(path, lambda fh: fh.write(data))


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def report_data(t: Tuning) -> dict[str, Any]:
    """Everything the report says, as plain data (SI and the ``--vary`` units; None = failed)."""
    metrics = list(dict.fromkeys([t.objective, *(c.metric for c in t.targets)]))

    def figures(ev: Evaluation, i: int) -> dict[str, Any]:
        row = ev.rows[i]
        return {"error": row.get(ERROR) or "", **{m: row.get(m) for m in metrics}}

    worst_after, where_after = t.after.worst(t.objective)
    worst_before, where_before = t.before.worst(t.objective)
    return {
        "scenario": t.study.source,
        "command": command_line(t),
        "objective": t.objective,
        "worst": {"before": _finite(worst_before), "after": _finite(worst_after),
                  "where_before": t.label(where_before), "where_after": t.label(where_after)},
        "targets": [{"target": c.text, "metric": c.metric, "op": c.op, "bound": c.bound,
                     "before": _finite(t.before.worst(c.metric, c.op)[0]),
                     "after": _finite(t.after.worst(c.metric, c.op)[0]),
                     "where_after": t.label(t.after.worst(c.metric, c.op)[1]),
                     "met_before": _met(c, t.before), "met_after": _met(c, t.after)}
                    for c in t.targets],
        "feasible": t.feasible,
        "gains": [{"key": g.variable.key, "unit": g.variable.unit, "lo": g.variable.lo,
                   "hi": g.variable.hi, "log": g.log,
                   "start": g.variable.display(g.start_si),
                   "tuned": tuned_number(g, t.values), "value": t.values[g.variable.key]}
                  for g in t.gains],
        "design": t.design,
        "conditions": [{"condition": t.label(i), "values": dict(point),
                        "before": figures(t.before, i), "after": figures(t.after, i)}
                       for i, point in enumerate(t.conditions)],
        "runs": t.runs, "sets_of_gains": t.evaluations, "elapsed_s": t.elapsed_s,
        "runs_per_s": t.runs_per_s, "workers": t.workers, "seed": t.seed,
        "budget": t.budget, "popsize": t.popsize, "optimizer": "differential evolution",
        "message": t.message,
        "validation": None if t.validation is None else {
            "design": t.validation_design, "holds": t.validated, "rounds": t.rounds,
            "added_to_tuning": [dict(p) for p in t.added],
            "worst": _finite(t.validation.worst(t.objective)[0]),
            "where": t.validation_label(t.validation.worst(t.objective)[1]),
            "targets": [{"target": c.text,
                         "worst": _finite(t.validation.worst(c.metric, c.op)[0]),
                         "met": _met(c, t.validation)} for c in t.targets],
            "conditions": [{"condition": t.validation_label(i), "values": dict(point),
                            "after": figures(t.validation, i)}
                           for i, point in enumerate(t.validation_conditions)]},
    }


def _markdown(t: Tuning) -> str:
    data = report_data(t)
    metrics = list(dict.fromkeys([t.objective, *(c.metric for c in t.targets)]))
    out = [f"# Tuning of {t.study.source}", "",
           f"The gains whose worst {t.objective} over {len(t.conditions)} conditions "
           f"({t.design}: {_ranges(t)}) is smallest"
           + (", meeting " + ", ".join(f"`{c.text}`" for c in t.targets) if t.targets else "")
           + f", found by differential evolution (seed {t.seed}) in {t.runs} closed-loop "
           f"runs ({t.evaluations} sets of gains), {t.elapsed_s:.1f} s, "
           f"{t.runs_per_s:.0f} runs/s on {t.workers}:", "",
           "```sh", data["command"], "```", "",
           "| gain | start | tuned | range |", "|---|---|---|---|"]
    for g in data["gains"]:
        unit = f" [{g['unit']}]" if g["unit"] else ""
        out.append(f"| {g['key']}{unit} | {number_text(g['start'])} | "
                   f"{number_text(g['tuned'])} | {number_text(g['lo'])} to "
                   f"{number_text(g['hi'])}{' (log)' if g['log'] else ''} |")
    out += ["", "| worst case | start | tuned | worst condition (tuned) | target |",
            "|---|---|---|---|---|"]
    for metric, before, after, where, note in _figures(t):
        out.append(f"| {metric} | {before} | {after} | {where} | {note} |")
    out += ["", "Every condition, start -> tuned:", "",
            "| condition | " + " | ".join(metrics) + " |",
            "|---|" + "---|" * len(metrics)]
    for i, cond in enumerate(data["conditions"]):
        cells = []
        for m in metrics:
            cells.append(f"{_cell(t.before.rows[i], m)} -> {_cell(t.after.rows[i], m)}")
        out.append(f"| {cond['condition']} | " + " | ".join(cells) + " |")
    if t.validation is not None:
        out += ["", "Validation:", ""] + [line.strip() for line in validation_lines(t)]
        out += ["", "| validation condition (never tuned on) | " + " | ".join(metrics) + " |",
                "|---|" + "---|" * len(metrics)]
        for i in range(len(t.validation_conditions)):
            out.append(f"| {t.validation_label(i)} | "
                       + " | ".join(_cell(t.validation.rows[i], m) for m in metrics) + " |")
    return "\n".join(out) + "\n"


def _cell(row: dict[str, Any], metric: str) -> str:
    if row.get(ERROR):
        return "run failed"
    raw = row.get(metric)
    return metric_text(metric, math.inf if raw is None else float(raw))


def check_report_path(path: str, option: str = "--report") -> None:
    """An InputError unless ``path`` ends in .md or .json."""
    if not path.endswith((".md", ".json")):
        raise InputError(option, path, "a file name ending in .md (Markdown) or .json")


def write_report(t: Tuning, path: str | Path) -> None:
    """Write the report as Markdown (``.md``) or JSON (``.json``), atomically."""
    check_report_path(str(path))
    if str(path).endswith(".json"):
        text = json.dumps(report_data(t), indent=2, default=str) + "\n"
    else:
        text = _markdown(t)
    data = text.encode("utf-8")
    write_atomic(path, lambda fh: fh.write(data))
