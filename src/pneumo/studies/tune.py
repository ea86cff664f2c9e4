"""One set of gains for a whole range of conditions: the worst case minimised, targets kept.

``pneumo tune FILE --vary control.gains.kv=500:5000 --over "load.mass=5:40 kg" --over
"supply.p=5:8 bar abs" --minimize sse_mm --target overshoot_mm<=1`` searches the
gains for the set whose *worst* figure over the conditions is smallest:

.. math::

    J(g) = \\max_{c \\in C} m(g, c), \\qquad
    \\text{subject to } \\max_{c \\in C} t_i(g, c) \\le b_i

(a ``>=`` target takes the smallest value instead), where ``C`` is a grid of the
``--over`` ranges (ends included, so every corner is in it) or a seeded Latin
hypercube sample of them.  The search is :func:`scipy.optimize.differential_evolution`
(global, derivative-free, the same answer for the same seed) over the unit cube,
a gain range of positive ends mapped on a logarithmic scale,
``g = lo (hi / lo)^u``, and each gain rounded to four significant digits so that
the gains written are exactly those that ran.  The population of one generation
times the conditions is one batch of closed-loop runs through the executors of
a sweep.  Targets are met feasibility first (a set of gains that misses one is
worse than every set that meets them all, and worse the further it misses); a
run that fails, or a figure a run does not give (a settling time never reached),
counts as infinitely bad.  The scenario's own gains are run first: they are the
figures "before", and the result is never worse than them.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Iterable, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pneumo.budget import MAX_DESIGNS, check_designs
from pneumo.errors import InputError
from pneumo.studies.executors import default_workers, execute, open_workers
from pneumo.studies.optimize import _FAILED, _INFEASIBLE, Constraint, parse_constraint
from pneumo.studies.plotting import check_metric
from pneumo.studies.runner import ERROR, Study
from pneumo.studies.space import Point, Value, Variable, grid, parse_space, unit_samples
from pneumo.studies.sweep import StudyError, check_keys, load_study

#: significant digits the tuned gains are rounded to (what is written is what ran)
DIGITS = 4
_GAINS = "control.gains."
#: the control figures that only runs of one kind of set-point give
_FIGURES = {"length": ("sse_mm", "overshoot_mm", "settling_s", "rise_s",
                       "max_following_error_mm"),
            "velocity": ("speed_error_pct",), "force": ("force_error_pct",)}


@dataclass(frozen=True)
class Gain:
    """One tuned gain: its ``--vary`` range and the scenario's own value."""

    variable: Variable
    #: the scenario's value (file or controller default) [SI]
    start_si: float
    #: the scenario's value as it goes into the file
    start_value: Value
    #: searched on a logarithmic scale (both ends > 0)
    log: bool

    @property
    def name(self) -> str:
        """The gain's name in the controller (``kv``)."""
        return self.variable.key.removeprefix(_GAINS)

    def number(self, u: float) -> float:
        """The gain at fraction ``u`` of its range, in the unit of ``--vary``, rounded."""
        lo, hi = float(self.variable.lo or 0.0), float(self.variable.hi or 0.0)
        u = min(max(u, 0.0), 1.0)
        x = lo * (hi / lo) ** u if self.log else lo + u * (hi - lo)
        return float(f"{x:.{DIGITS}g}")

    def fraction(self, si: float) -> float:
        """Where the SI value ``si`` lies in the range, in [0, 1] (clipped)."""
        lo, hi = float(self.variable.lo or 0.0), float(self.variable.hi or 0.0)
        x = self.variable.display(si)
        if self.log:
            u = math.log(x / lo) / math.log(hi / lo) if x > 0 else 0.0
        else:
            u = (x - lo) / (hi - lo)
        return min(max(u, 0.0), 1.0)


@dataclass
class Evaluation:
    """One set of gains run over every condition.

    Attributes
    ----------
    values : dict
        The gains as they go into the file (empty: the scenario's own).
    rows : list of dict
        One row of metrics per condition, in condition order (``error`` set
        where the run failed).
    score : float
        What the optimiser minimised (see the module).
    """

    values: dict[str, Value]
    rows: list[dict[str, Any]]
    score: float = math.inf

    def worst(self, metric: str, op: str = "<=") -> tuple[float, int]:
        """The worst value of ``metric`` over the conditions and its condition's index.

        The largest for ``<=`` (and the objective), the smallest for ``>=``; a
        run that failed or lacks the figure is infinitely bad (``inf`` for
        ``<=``, ``-inf`` for ``>=``).
        """
        bad = math.inf if op == "<=" else -math.inf
        best_i, best = 0, None
        for i, row in enumerate(self.rows):
            raw = row.get(metric)
            value = bad if row.get(ERROR) or raw is None or not math.isfinite(raw) \
                else float(raw)
            if best is None or (value > best if op == "<=" else value < best):
                best_i, best = i, value
        return (bad if best is None else best), best_i

    @property
    def failed(self) -> list[int]:
        """Indices of the conditions whose run failed."""
        return [i for i, row in enumerate(self.rows) if row.get(ERROR)]


def _score(ev: Evaluation, objective: str, targets: Sequence[Constraint]) -> float:
    if ev.failed:
        return _FAILED
    value, _ = ev.worst(objective)
    if not math.isfinite(value):
        return _FAILED
    violation = sum(c.violation(ev.worst(c.metric, c.op)[0]) for c in targets)
    if violation > 0:
        return _INFEASIBLE * (1.0 + min(violation, 1e3))
    return value


@dataclass
class Tuning:
    """The outcome of :func:`tune`.

    Attributes
    ----------
    gains : list of Gain
        The tuned gains, in ``--vary`` order.
    values : dict
        The tuned gains as they go into the scenario file.
    conditions : list of dict
        The conditions, each the document value of every ``--over`` key.
    over : list of Variable
        The ``--over`` ranges.
    objective : str
        The metric whose worst case was minimised.
    targets : list of Constraint
        The targets.
    before, after : Evaluation
        The scenario's own gains, and the tuned ones, over every condition.
    runs : int
        Closed-loop runs made (the conditions of every set of gains tried).
    elapsed_s : float
        Time of the search [s].
    """

    study: Study
    gains: list[Gain]
    values: dict[str, Value]
    conditions: list[Point]
    over: list[Variable]
    design: str
    objective: str
    targets: list[Constraint]
    before: Evaluation
    after: Evaluation
    runs: int
    evaluations: int
    elapsed_s: float
    #: where the runs went: ``2 workers``, ``a Dask cluster``
    workers: str
    seed: int | None
    budget: int
    popsize: int
    grid_n: int = 3
    samples: int | None = None
    overrides: list[str] = field(default_factory=list)
    message: str = ""
    history: list[Evaluation] = field(default_factory=list, repr=False)

    @property
    def feasible(self) -> bool:
        """Whether the tuned gains meet every target in every condition."""
        return not self.after.failed and all(
            c.violation(self.after.worst(c.metric, c.op)[0]) == 0 for c in self.targets)

    @property
    def runs_per_s(self) -> float:
        """Closed-loop runs per second of the search."""
        return self.runs / self.elapsed_s if self.elapsed_s > 0 else math.nan

    def label(self, i: int) -> str:
        """Condition ``i`` written as ``load.mass=40 kg, supply.p=5 bar abs``."""
        point = self.conditions[i]
        return ", ".join(f"{v.key.removeprefix('components.')}={point[v.key]}"
                         for v in self.over)


def _check_figures(setpoint: str, objective: str, targets: Sequence[Constraint]) -> None:
    """An InputError for a control figure that this controller's runs never give."""
    asked = [("--minimize", objective, objective), *(("--target", c.text, c.metric)
                                                     for c in targets)]
    for option, text, metric in asked:
        for kind, figures in _FIGURES.items():
            if metric in figures and kind != setpoint:
                mine = ", ".join(_FIGURES.get(setpoint, ()))
                raise InputError(option, text, f"a figure this controller's runs give ({mine}"
                                 f"{', ' if mine else ''}valve_switches or a plant metric): "
                                 f"{metric} is a figure of {kind} set-points, these are "
                                 f"{setpoint} set-points")


def _gains(study: Study, variables: Sequence[Variable], objective: str,
           targets: Sequence[Constraint]) -> list[Gain]:
    from pneumo.io.scenario import build_scenario

    scenario = build_scenario(study.document, study.source, set(study.set_keys))
    control = scenario.control
    if control is None:
        raise InputError(study.source, None, "a scenario with a [control] table: pneumo tune "
                         "tunes a controller's gains")
    spec = control.spec
    _check_figures(spec.setpoint, objective, targets)
    given = study.document.get("control", {}).get("gains", {})
    out = []
    for v in variables:
        if not v.key.startswith(_GAINS) or v.also:
            raise InputError("--vary", v.text, "a gain of the controller, "
                             "control.gains.NAME=LO:HI (units allowed); conditions go to --over")
        name = v.key.removeprefix(_GAINS)
        if name not in spec.params or spec.defaults.get(name) is None:
            tunable = [p for p in spec.params if spec.defaults.get(p) is not None]
            raise InputError("--vary", v.text, f"a gain of {spec.name}: " + ", ".join(tunable))
        if not v.is_range or v.lo is None or v.hi is None or len(v.values) > 1 \
                or not v.lo < v.hi:
            raise InputError("--vary", v.text, "a range LO:HI with LO < HI (units allowed, "
                             "e.g. control.gains.kv=500:5000 or control.gains.t_lag=2:12 ms)")
        si = float(control.gains.get(name, spec.defaults[name] or 0.0))
        start: Value = given[name] if isinstance(given, dict) and name in given else si
        out.append(Gain(v, si, start, log=v.lo > 0.0))
    return out


def _conditions(over: Sequence[Variable], n_grid: int, samples: int | None,
                seed: int | None) -> tuple[list[Point], str]:
    """The conditions and a description of the design (``3x3 grid``, ``20 samples``)."""
    if samples is not None:
        points = []
        for row in unit_samples("lhs", samples, len(over), seed):
            point: Point = {}
            for v, u in zip(over, row, strict=True):
                if v.lo is not None and v.hi is not None:  # 4 digits: readable, and exact
                    value = v.value_at(float(f"{v.lo + u * (v.hi - v.lo):.4g}"))[0]
                else:
                    value = v.at(u)[0]
                v.assign(point, value)
            points.append(point)
        return points, f"{samples} Latin hypercube samples (seed {seed})"
    axes = []
    for v in over:
        if v.values:  # a list, or START:STOP:N
            axes.append(v)
            continue
        lo, hi = float(v.lo or 0.0), float(v.hi or 0.0)
        numbers = [lo + (hi - lo) * i / (n_grid - 1) for i in range(n_grid - 1)] + [hi]
        values = tuple(v.value_at(float(f"{x:.12g}"))[0] for x in numbers)
        axes.append(dataclasses.replace(v, values=values))
    shape = "x".join(str(len(v.values)) for v in axes)
    return grid(axes), f"{shape} grid"


def tune(scenario: str | Path, vary: Sequence[str], over: Sequence[str], *, minimize: str,
         targets: Iterable[Constraint | str] = (), grid_n: int = 3,
         samples: int | None = None, seed: int | None = 0, budget: int = 3000,
         popsize: int = 5, overrides: Sequence[str] = (), solver: str | None = None,
         workers: Any = None, progress: bool = False,
         max_designs: int = MAX_DESIGNS) -> Tuning:
    """Find the gains whose worst case over the conditions is best, meeting the targets.

    Parameters
    ----------
    scenario : str or Path
        A scenario with a ``[control]`` table.
    vary : list of str
        The gains and their ranges, ``control.gains.NAME=LO:HI`` (units allowed).
    over : list of str
        The conditions, as ``--vary`` takes them: ``load.mass=5:40 kg`` (a range,
        ``grid_n`` values from end to end, or sampled), ``5:40:4 kg`` (its own
        number of values) or ``5,20,40 kg`` (a list).
    minimize : str
        The metric whose worst case (largest value) is minimised, e.g. ``sse_mm``.
    targets : list of Constraint or str
        ``"overshoot_mm<=1"``, ``"settling_s<=600 ms"``: met in every condition.
    grid_n : int
        Values of each ``--over`` range in the grid (>= 2: both ends).
    samples : int, optional
        Use this many Latin hypercube samples of the ranges instead of a grid.
    seed : int, optional
        Seed of the samples and of differential evolution.
    budget : int
        Closed-loop runs the search may make, the scenario's own gains included.
    popsize : int
        Differential evolution's population per gain (at least 5 in all).
    overrides : list of str
        ``--set`` overrides applied to the scenario first.
    workers : int, str, executor or callable, optional
        Where the runs go, as for :func:`pneumo.sweep`.
    progress : bool
        Print a line per generation on standard error.
    max_designs : int
        The most runs (``budget``) and conditions the tuning may have; more are
        refused before any condition is built.

    Returns
    -------
    Tuning
    """
    import numpy as np
    from scipy.optimize import differential_evolution

    objective = check_metric(minimize, "--minimize")
    cons = [c if isinstance(c, Constraint) else parse_constraint(c, "--target")
            for c in targets]
    if grid_n < 2:
        raise InputError("--grid", grid_n, "a number of values per --over range >= 2 (both "
                         "ends, so the corners are conditions)")
    if samples is not None and samples < 1:
        raise InputError("--samples", samples, "a number of conditions >= 1")
    check_designs(budget, "--budget", budget, "the runs --budget allows", max_designs,
                  "--budget")
    study = load_study(scenario, overrides, solver)
    gain_vars = parse_space(list(vary), study.document, need_n=False, max_designs=max_designs)
    gains = _gains(study, gain_vars, objective, cons)
    over_vars = parse_space(list(over), study.document, option="--over", need_n=False,
                            max_designs=max_designs)
    if samples is not None:
        check_designs(samples, "--samples", samples, "the conditions --samples asks for",
                      max_designs, "--samples")
    else:
        counts = [len(v.values) or grid_n for v in over_vars]
        by_grid = any(not v.values for v in over_vars)
        check_designs(math.prod(counts), "--grid" if by_grid else "--over",
                      grid_n if by_grid else " ".join(v.text for v in over_vars),
                      "the conditions of the grid, " + " x ".join(map(str, counts)),
                      max_designs, "--grid or the --over counts")
    tuned_keys = {v.key for v in gain_vars}
    for v in over_vars:
        if tuned_keys & set(v.keys):
            raise InputError("--over", v.text, f"{v.key} is tuned by --vary; a condition is "
                             "another key (load.mass, supply.p, ...)")
    check_keys(study, gain_vars)
    check_keys(study, over_vars, "--over")
    conditions, design = _conditions(over_vars, grid_n, samples, seed)
    n_cond = len(conditions)
    members = max(5, popsize * len(gains))
    sets = budget // n_cond
    if sets < 1 + 2 * members:
        raise InputError("--budget", budget, f"at least {(1 + 2 * members) * n_cond} runs: "
                         f"the scenario's gains and two generations of {members} sets of gains "
                         f"over {n_cond} conditions (or fewer conditions, or a smaller "
                         "--popsize)")
    maxiter = (sets - 1 - members) // members
    if workers is None or isinstance(workers, int):
        n = default_workers() if workers is None else workers
        where = f"{n} worker{'s' if n != 1 else ''}"
    else:
        where = "a Dask cluster" if isinstance(workers, str) or hasattr(workers, "gather") \
            else "the executor given"
    history: list[Evaluation] = []
    seen: dict[tuple[Any, ...], Evaluation] = {}
    runs = [0]
    generation = [0]

    def run_sets(sets_values: list[dict[str, Value]], pool: Any) -> list[Evaluation]:
        keys = [tuple(s.items()) for s in sets_values]  # in --vary order, as decoded
        todo = [s for s in dict.fromkeys(keys) if s not in seen]
        tasks = [(k * n_cond + i, {**dict(s), **cond})
                 for k, s in enumerate(todo) for i, cond in enumerate(conditions)]
        rows: dict[int, dict[str, Any]] = {}
        for chunk in execute(study, tasks, pool):
            for row in chunk:
                rows[row["design"]] = row
        runs[0] += len(tasks)
        for k, s in enumerate(todo):
            ev = Evaluation(dict(s), [rows[k * n_cond + i] for i in range(n_cond)])
            ev.score = _score(ev, objective, cons)
            seen[s] = ev
            history.append(ev)
        return [seen[key] for key in keys]

    def decode(u: Any) -> dict[str, Value]:
        out: dict[str, Value] = {}
        for g, ui in zip(gains, u, strict=True):
            g.variable.assign(out, g.variable.value_at(g.number(float(ui)))[0])
        return out

    def batch(x: Any, pool: Any) -> Any:
        x = np.atleast_2d(x.T).T if x.ndim == 1 else x
        evs = run_sets([decode(x[:, j]) for j in range(x.shape[1])], pool)
        return np.array([ev.score for ev in evs])

    def report(*_: Any) -> None:
        generation[0] += 1
        if progress:
            best = min(history, key=lambda ev: ev.score)
            worst = best.worst(objective)[0]
            state = "" if best.score < _INFEASIBLE else " (targets missed)"
            print(f"tune: generation {generation[0]}/{maxiter}, {runs[0]} runs, best worst "
                  f"{objective} {worst:.4g}{state}", file=sys.stderr)

    started = time.perf_counter()
    result_message = ""
    try:
        with open_workers(study, workers) as pool:
            [before] = run_sets([{}], pool)
            x0 = [g.fraction(g.start_si) for g in gains]
            result = differential_evolution(
                lambda x: batch(x, pool), [(0.0, 1.0)] * len(gains), seed=seed,
                maxiter=maxiter, popsize=popsize,
                tol=0.0, atol=0.0, polish=False, vectorized=True, updating="deferred",
                init="latinhypercube", x0=x0, callback=report)
            result_message = str(result.message)
    except KeyboardInterrupt:
        print(f"tune: interrupted after {runs[0]} runs; nothing written", file=sys.stderr)
        raise
    except (BrokenProcessPool, OSError) as exc:  # a worker killed, a cluster gone
        what = "a worker process died" if isinstance(exc, BrokenProcessPool) else \
            f"the runs stopped ({type(exc).__name__}: {exc})"
        raise StudyError(f"{what} after {runs[0]} runs; nothing written") from None
    elapsed = time.perf_counter() - started
    best = min(history, key=lambda ev: ev.score)  # the first of equals: the scenario's own
    values = best.values or {g.variable.key: g.start_value for g in gains}
    return Tuning(study=study, gains=gains, values=values, conditions=conditions,
                  over=over_vars, design=design, objective=objective, targets=cons,
                  before=before, after=best, runs=runs[0], evaluations=len(history),
                  elapsed_s=elapsed, workers=where, seed=seed, budget=budget,
                  popsize=popsize, grid_n=grid_n, samples=samples, overrides=list(overrides),
                  message=result_message, history=history)
