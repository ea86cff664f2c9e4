"""The best design under constraints: scipy's differential evolution over the varied keys.

``pneumo optimize FILE --minimize air_nl --subject-to "t_stroke_end<=0.3" --vary ...``
searches the ``--vary`` ranges (continuous, in the unit they were written in)
and lists (a choice, searched as an integer index) with
:func:`scipy.optimize.differential_evolution`: global, derivative-free, and
reproducible with a seed.  Each generation's population is run as one batch
(``vectorized``) through the same runner and executors as a sweep, so it
uses local processes or a Dask cluster alike and gives the same answer on
either.  Constraints are handled by a feasibility-first penalty: a design that
breaks a constraint scores worse than every design that meets them all, and
one that fails to run scores worse still.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pneumo.budget import MAX_DESIGNS, check_designs
from pneumo.errors import InputError
from pneumo.io.output import write_atomic
from pneumo.results.metric_info import METRICS, parse_bound
from pneumo.studies.executors import execute, open_workers
from pneumo.studies.plotting import METRIC_DISPLAY, check_metric
from pneumo.studies.runner import ERROR, set_values
from pneumo.studies.space import Value, Variable, parse_space
from pneumo.studies.sweep import check_keys, load_study, vary_items
from pneumo.units import UnitError

if TYPE_CHECKING:
    import pandas as pd

#: the dimension of each metric, for a bound written with a unit (``t_extend<=500 ms``)
METRIC_DIMENSION = {k: m.dimension for k, m in METRICS.items() if m.dimension is not None}
_CONSTRAINT = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=)\s*(.+?)\s*$")
_INFEASIBLE = 1e12  # added to the violation of a design that breaks a constraint
_FAILED = 1e15  # score of a design that does not run or lacks a metric


@dataclass(frozen=True)
class Constraint:
    """``metric <= bound`` or ``metric >= bound`` (bound in SI)."""

    metric: str
    op: str
    bound: float
    text: str

    def violation(self, value: float | None) -> float:
        """How far ``value`` is outside the bound, relative to it (0 when met)."""
        if value is None or not math.isfinite(value):
            return math.inf
        excess = value - self.bound if self.op == "<=" else self.bound - value
        return max(0.0, excess) / max(abs(self.bound), 1e-12)


def parse_constraint(text: str, option: str = "--subject-to") -> Constraint:
    """Read ``METRIC<=VALUE`` or ``METRIC>=VALUE`` (SI, or with a unit: ``300 ms``).

    >>> parse_constraint("t_stroke_end<=300 ms").bound
    0.3
    """
    match = _CONSTRAINT.match(text)
    if not match:
        raise InputError(option, text, "METRIC<=VALUE or METRIC>=VALUE, e.g. "
                         "'t_stroke_end<=0.3' (SI units, or with a unit: 't_stroke_end<=300 ms')")
    metric, op, raw = match.groups()
    check_metric(metric, option)
    try:
        bound = parse_bound(metric, raw)
    except UnitError as exc:
        stored = METRICS[metric].stored if metric in METRICS else ""
        raise InputError(option, text, f"a number (in {stored or 'SI'}) or a quantity with a "
                         f"unit: {exc}") from None
    if not math.isfinite(bound):
        raise InputError(option, text, "a finite bound")
    return Constraint(metric, op, bound, text.strip())


@dataclass
class Best:
    """The outcome of :func:`optimize`.

    Attributes
    ----------
    values : dict
        Best value of every varied key, as it goes into the scenario file.
    metrics : dict
        Its metrics (SI).
    feasible : bool
        Whether it meets every constraint.
    objective : str
        The metric minimised (``-metric`` when maximised).
    document : dict
        The scenario document of the best design.
    history : pandas.DataFrame
        Every design run, in order: the varied keys (document values), the
        objective and constrained metrics, and ``error``.
    """

    values: dict[str, Value]
    metrics: dict[str, Any]
    feasible: bool
    objective: str
    constraints: list[Constraint]
    document: dict[str, Any]
    history: pd.DataFrame
    evaluations: int
    message: str = ""
    variables: list[Variable] = field(default_factory=list)

    def summary(self) -> str:
        """Readable lines: the best design, its objective and its constraints."""
        goal = self.objective.lstrip("-")
        word = "maximising" if self.objective.startswith("-") else "minimising"
        lines = [f"optimize: {word} {goal}, {self.evaluations} runs"
                 + (f" ({self.message})" if self.message else "")]
        if not self.feasible:
            lines.append("  no design met every constraint; the least bad one:")
        for key, chosen in self.values.items():
            lines.append(f"  {key} = {_short(chosen)}")
        shown = [goal, *[c.metric for c in self.constraints if c.metric != goal]]
        for metric in dict.fromkeys(shown):
            raw = self.metrics.get(metric)
            value = float(raw) if isinstance(raw, float | int) else None
            factor, unit, _ = METRIC_DISPLAY.get(metric, (1.0, "", ""))
            text = "-" if value is None else f"{value * factor:.4g} {unit}".strip()
            marks = [("met" if c.violation(value) == 0 else "NOT met") + f": {c.text}"
                     for c in self.constraints if c.metric == metric]
            lines.append(f"  {metric} = {text}" + (f"  ({'; '.join(marks)})" if marks else ""))
        return "\n".join(lines)

    def write_scenario(self, path: str | Path) -> None:
        """Write the best design's scenario file (TOML) atomically."""
        from pneumo.studies.tomlout import dumps

        goal = self.objective.lstrip("-")
        if self.constraints:
            goal += ", subject to " + ", ".join(c.text for c in self.constraints)
        header = "\n".join([f"best design found by pneumo optimize ({goal})",
                            *[f"  {k} = {v}" for k, v in self.values.items()]])
        text = dumps(self.document, header).encode()
        write_atomic(path, lambda fh: fh.write(text))


def _short(value: Value) -> str:
    """A value with 4 significant digits for display (the scenario file keeps every digit).

    >>> _short("50.001923007880606 mm"), _short(2), _short("adiabatic")
    ('50 mm', '2', 'adiabatic')
    """
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, str):
        number, _, unit = value.partition(" ")
        try:
            return f"{float(number):.4g} {unit}".strip()
        except ValueError:
            return value
    return str(value)


def _decode(variables: Sequence[Variable], x: Any) -> dict[str, Value]:
    out: dict[str, Value] = {}
    for v, xi in zip(variables, x, strict=True):
        if v.is_range:
            v.assign(out, v.value_at(float(xi))[0])
        else:
            v.assign(out, v.values[min(max(round(float(xi)), 0), len(v.values) - 1)])
    return out


def _score(row: dict[str, Any], objective: str, constraints: Sequence[Constraint]) -> float:
    if row.get(ERROR):
        return _FAILED
    sign = -1.0 if objective.startswith("-") else 1.0
    value = row.get(objective.lstrip("-"))
    if value is None or not math.isfinite(value):
        return _FAILED
    violation = sum(c.violation(row.get(c.metric)) for c in constraints)
    if violation > 0:
        return _INFEASIBLE * (1.0 + min(violation, 1e3))
    return sign * float(value)


def optimize(scenario: str | Path, vary: Sequence[str], *, minimize: str | None = None,
             maximize: str | None = None, constraints: Iterable[Constraint | str] = (),
             overrides: Iterable[str] = (), solver: str | None = None, seed: int | None = 0,
             maxiter: int = 30, popsize: int = 10, workers: Any = None,
             progress: bool = False, max_designs: int = MAX_DESIGNS) -> Best:
    """Find the design that minimises (or maximises) a metric subject to constraints.

    Parameters
    ----------
    scenario : str or Path
        Scenario file or built-in name.
    vary : list of str
        ``KEY=LO:HI`` ranges (units allowed) and ``KEY=a,b,c`` choices.
    minimize, maximize : str
        The metric to minimise, or to maximise (give one).
    constraints : list of Constraint or str
        ``"t_stroke_end<=0.3"`` and such.
    seed : int, optional
        Seed of differential evolution (the same seed, the same answer).
    maxiter, popsize : int
        Generations, and population per varied key.
    workers : int, str, executor or callable, optional
        Where the runs go, as for :func:`pneumo.sweep`.
    max_designs : int
        The most runs the search may make: ``popsize`` x the varied keys x
        (``maxiter`` + 1) is refused before any run when larger.

    Returns
    -------
    Best
    """
    import numpy as np
    import pandas as pd
    from scipy.optimize import differential_evolution

    if (minimize is None) == (maximize is None):
        raise InputError("--minimize", None, "give one metric to --minimize or --maximize")
    goal = check_metric(minimize or maximize or "", "--minimize" if minimize else "--maximize")
    objective = goal if minimize else f"-{goal}"
    cons = [c if isinstance(c, Constraint) else parse_constraint(c) for c in constraints]
    study = load_study(scenario, overrides, solver)
    variables = parse_space(vary_items(vary), study.document, need_n=False,
                            max_designs=max_designs)
    members = popsize * len(variables)  # scipy's population: popsize per varied key
    check_designs(members * (maxiter + 1), "--popsize", popsize,
                  f"{maxiter + 1} populations of {members} designs: --popsize x "
                  f"{len(variables)} varied keys, the first and --maxiter = {maxiter} "
                  "generations", max_designs, "--popsize or --maxiter")
    check_keys(study, variables)
    bounds = [(v.lo, v.hi) if v.is_range else (0, len(v.values) - 1) for v in variables]
    integrality = [not v.is_range for v in variables]
    history: list[dict[str, Any]] = []
    generation = [0]

    def batch(x: np.ndarray, pool: Any) -> np.ndarray:
        points = [_decode(variables, x[:, j]) for j in range(x.shape[1])]
        start = len(history)
        tasks = [(start + j, p) for j, p in enumerate(points)]
        rows: dict[int, dict[str, Any]] = {}
        for chunk in execute(study, tasks, pool):
            for row in chunk:
                rows[row["design"]] = row
        scores = np.empty(len(points))
        for j, point in enumerate(points):
            row = rows[start + j]
            scores[j] = _score(row, objective, cons)
            history.append({**point, **{k: v for k, v in row.items() if k != "design"},
                            "score": scores[j]})
        return scores

    def report(*_: Any) -> None:
        generation[0] += 1
        if progress:
            best = min(h["score"] for h in history)
            print(f"optimize: generation {generation[0]}/{maxiter}, {len(history)} runs, "
                  f"best score {best:.6g}", file=sys.stderr)

    with open_workers(study, workers) as pool:
        result = differential_evolution(
            lambda x: batch(np.atleast_2d(x.T).T if x.ndim == 1 else x, pool), bounds,
            seed=seed, maxiter=maxiter, popsize=popsize, tol=1e-6, polish=False,
            vectorized=True, updating="deferred", integrality=integrality,
            init="latinhypercube", callback=report)
    scores = [h["score"] for h in history]
    i_best = int(np.argmin(scores))
    best_row = history[i_best]
    values = {k: best_row[k] for v in variables for k in v.keys}
    doc, _ = set_values(study.document, values)
    metrics = {k: (None if isinstance(best_row.get(k), float) and math.isnan(best_row[k])
                   else best_row.get(k)) for k in best_row
               if k not in (*values, ERROR, "score")}
    feasible = not best_row.get(ERROR) and best_row["score"] < _INFEASIBLE
    return Best(values=values, metrics=metrics, feasible=bool(feasible), objective=objective,
                constraints=cons, document=doc, history=pd.DataFrame(history),
                evaluations=len(history), message=str(result.message), variables=variables)

