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

A worst case found at grid points is only held there.  The tuned gains are then
run over *validation* conditions never used for tuning (a seeded Latin hypercube of
the ``--over`` ranges, at least twice as many as the tuning conditions, see
:func:`validation_conditions`), and the worst case there is reported beside the
tuning one.  Where validation fails (a run fails, a target met in tuning is missed,
or the objective's worst case exceeds the tuning one by more than
:data:`VALIDATION_SLACK`), the worst validation conditions join the tuning set,
fresh validation conditions replace them, and the search goes on from the gains
found (a cutting-plane loop over the worst cases, at most :data:`MAX_ROUNDS`
rounds; each round takes half the runs left while the rest pays for another), within
``budget`` runs in all.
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
#: a validation worst case this much above the tuning one fails the validation [-]
#: (a switching controller's figures scatter by some tens of percent from one load to
#: the next; a worst case that holds only at the grid is several times off)
VALIDATION_SLACK = 1.5
#: the validation sample's seed is this plus the tuning seed
VALIDATION_SEED = 7919
#: rounds of tuning and validation at most
MAX_ROUNDS = 4
#: worst validation conditions added to the tuning set per round
ADDED_PER_ROUND = 2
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
    #: the tuned gains over the validation conditions (never tuned on)
    validation: Evaluation | None = None
    validation_conditions: list[Point] = field(default_factory=list)
    validation_design: str = ""
    #: rounds of tuning and validation, and the conditions validation added to tuning
    rounds: int = 1
    added: list[Point] = field(default_factory=list)
    #: the coupled conditions (``--bundle``): keys set together, one bundle a condition
    bundles: list[Point] = field(default_factory=list)

    @property
    def feasible(self) -> bool:
        """Whether the tuned gains meet every target in every condition, the validation
        conditions included."""
        evs = [self.after] + ([self.validation] if self.validation is not None else [])
        return all(not ev.failed and all(c.violation(ev.worst(c.metric, c.op)[0]) == 0
                                         for c in self.targets) for ev in evs)

    @property
    def validated(self) -> bool:
        """Whether the validation conditions hold what the tuning ones promise."""
        return self.validation is None or validation_holds(
            self.after, self.validation, self.objective, self.targets)

    def validation_label(self, i: int) -> str:
        """Validation condition ``i`` written as :meth:`label` writes a condition."""
        return self._label(self.validation_conditions[i])

    def _label(self, point: Point) -> str:
        keys = [v.key for v in self.over] + list(dict.fromkeys(
            k for b in self.bundles for k in b))
        return ", ".join(f"{k.removeprefix('components.')}={point[k]}" for k in keys
                         if k in point)

    @property
    def runs_per_s(self) -> float:
        """Closed-loop runs per second of the search."""
        return self.runs / self.elapsed_s if self.elapsed_s > 0 else math.nan

    def label(self, i: int) -> str:
        """Condition ``i`` written as ``load.mass=40 kg, supply.p=5 bar abs``."""
        return self._label(self.conditions[i])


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


def validation_conditions(over: Sequence[Variable], n: int, seed: int | None,
                          avoid: Sequence[Point] = ()) -> list[Point]:
    """``n`` conditions never tuned on: a Latin hypercube of the ``--over`` ranges (a
    list's values drawn among them), seeded apart from the tuning sample, each value
    to 4 digits, none equal to a condition of ``avoid``."""
    stream = VALIDATION_SEED + (0 if seed is None else int(seed))
    points: list[Point] = []
    draw = 0
    while len(points) < n and draw < 20:
        for row in unit_samples("lhs", n, len(over), stream + 104729 * draw):
            point: Point = {}
            for v, u in zip(over, row, strict=True):
                if v.values and not v.is_range:
                    value = v.values[min(int(u * len(v.values)), len(v.values) - 1)]
                elif v.lo is not None and v.hi is not None:
                    value = v.value_at(float(f"{v.lo + u * (v.hi - v.lo):.4g}"))[0]
                else:
                    value = v.at(u)[0]
                v.assign(point, value)
            if point not in avoid and point not in points and len(points) < n:
                points.append(point)
        draw += 1
    return points


def parse_bundles(study: Any, bundles: Sequence[str], tuned: set[str], over: set[str],
                  overrides: Sequence[str]) -> list[Point]:
    """``--bundle "KEY=VALUE; KEY=VALUE"`` options as condition points, each checked by
    building the scenario with it (a one-line refusal naming the bundle)."""
    from pneumo.studies.space import _scalar, resolve_key
    from pneumo.studies.sweep import load_study

    out: list[Point] = []
    for text in bundles:
        point: Point = {}
        items = [item.strip() for item in text.split(";") if item.strip()]
        if not items:
            raise InputError("--bundle", text, "KEY=VALUE pairs separated by ';', e.g. "
                             "'cylinder.x0=0 mm; cylinder.pA0=1 bar abs'")
        for item in items:
            key, sep, value = item.partition("=")
            if not sep or not value.strip():
                raise InputError("--bundle", text, f"KEY=VALUE pairs separated by ';' "
                                 f"({item!r} has no value)")
            full = resolve_key(key.strip(), study.document, "--bundle", text)
            if full in tuned or full in over:
                raise InputError("--bundle", text, f"keys neither tuned nor in --over "
                                 f"({full} is)")
            point[full] = _scalar(value.strip())
        try:
            load_study(study.source, [*overrides, *(f"{k}={v}" for k, v in point.items())],
                       study.solver)
        except InputError as exc:
            raise InputError("--bundle", text, f"values the scenario takes ({exc})") from None
        if out and set(point) != set(out[0]):
            raise InputError("--bundle", text, "the same keys in every bundle: "
                             + ", ".join(out[0]))
        out.append(point)
    return out


def _bundled(points: list[Point], bundles: list[Point], start: int = 0) -> list[Point]:
    """Validation points with the bundles taken in turn."""
    if not bundles:
        return points
    return [{**p, **bundles[(start + i) % len(bundles)]} for i, p in enumerate(points)]


def validation_holds(train: Evaluation, check: Evaluation, objective: str,
                     targets: Sequence[Constraint]) -> bool:
    """Whether the gains' figures over the validation conditions hold what the tuning
    ones say: no run failed, no target met in tuning is missed, and the objective's
    worst case is at most :data:`VALIDATION_SLACK` times the tuning one."""
    if check.failed:
        return False
    worst_train, _ = train.worst(objective)
    worst_check, _ = check.worst(objective)
    if not math.isfinite(worst_check):
        return False
    if math.isfinite(worst_train) and worst_check > VALIDATION_SLACK * abs(worst_train) \
            + 1e-12:
        return False
    for c in targets:
        met = c.violation(train.worst(c.metric, c.op)[0]) == 0
        if met and c.violation(check.worst(c.metric, c.op)[0]) > 0:
            return False
    return True


def _worst_conditions(check: Evaluation, objective: str, targets: Sequence[Constraint],
                      k: int) -> list[int]:
    """The indices of the ``k`` worst validation conditions: failed runs first, then the
    largest target violations, then the largest objective."""
    def badness(i: int) -> tuple[float, float, float]:
        row = check.rows[i]
        if row.get(ERROR):
            return (1.0, 0.0, 0.0)
        single = Evaluation(check.values, [row])
        violation = sum(c.violation(single.worst(c.metric, c.op)[0]) for c in targets)
        value = single.worst(objective)[0]
        return (0.0, violation, value if math.isfinite(value) else math.inf)

    order = sorted(range(len(check.rows)), key=badness, reverse=True)
    return order[:k]


def tune(scenario: str | Path, vary: Sequence[str], over: Sequence[str], *, minimize: str,
         targets: Iterable[Constraint | str] = (), grid_n: int = 3,
         samples: int | None = None, seed: int | None = 0, budget: int = 3000,
         popsize: int = 5, overrides: Sequence[str] = (), solver: str | None = None,
         workers: Any = None, progress: bool = False, validate: int | None = None,
         bundles: Sequence[str] = (), max_designs: int = MAX_DESIGNS) -> Tuning:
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
    validate : int, optional
        Validation conditions (default, and at least, twice the tuning conditions).
    bundles : list of str
        Coupled conditions, each ``"KEY=VALUE; KEY=VALUE"``: keys that only make sense
        together (a start: ``cylinder.x0`` with ``pA0`` and ``pB0``).  Every ``--over``
        condition is run with each bundle; validation conditions take the bundles in
        turn.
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
    bundle_points = parse_bundles(study, bundles, tuned_keys,
                                  {k for v in over_vars for k in v.keys}, overrides)
    if bundle_points:
        conditions = [{**point, **b} for point in conditions for b in bundle_points]
        design += f" x {len(bundle_points)} bundles"
    n_cond = len(conditions)
    n_val = 2 * n_cond if validate is None else validate
    if n_val < 2 * n_cond:
        raise InputError("--validate", validate, f"at least {2 * n_cond} conditions: twice "
                         f"the {n_cond} tuning conditions")
    members = max(5, popsize * len(gains))

    def least(n_train: int) -> int:
        return (1 + 2 * members) * n_train

    if budget < least(n_cond) + n_val:
        raise InputError("--budget", budget, f"at least {least(n_cond) + n_val} runs: the "
                         f"scenario's gains and two generations of {members} sets of gains "
                         f"over {n_cond} conditions, and the tuned gains over {n_val} "
                         "validation conditions (or fewer conditions, or a smaller "
                         "--popsize)")
    validation = _bundled(validation_conditions(over_vars, n_val, seed, conditions),
                          bundle_points)
    if workers is None or isinstance(workers, int):
        n = default_workers() if workers is None else workers
        where = f"{n} worker{'s' if n != 1 else ''}"
    else:
        where = "a Dask cluster" if isinstance(workers, str) or hasattr(workers, "gather") \
            else "the executor given"
    history: list[Evaluation] = []
    runs = [0]
    generation = [0]
    maxiter = [0]

    def run_sets(sets_values: list[dict[str, Value]], pool: Any, conds: list[Point],
                 seen: dict[tuple[Any, ...], Evaluation], record: bool = True
                 ) -> list[Evaluation]:
        n_c = len(conds)
        keys = [tuple(s.items()) for s in sets_values]  # in --vary order, as decoded
        todo = [s for s in dict.fromkeys(keys) if s not in seen]
        tasks = [(k * n_c + i, {**dict(s), **cond})
                 for k, s in enumerate(todo) for i, cond in enumerate(conds)]
        rows: dict[int, dict[str, Any]] = {}
        for chunk in execute(study, tasks, pool):
            for row in chunk:
                rows[row["design"]] = row
        runs[0] += len(tasks)
        for k, s in enumerate(todo):
            ev = Evaluation(dict(s), [rows[k * n_c + i] for i in range(n_c)])
            ev.score = _score(ev, objective, cons)
            seen[s] = ev
            if record:
                history.append(ev)
        return [seen[key] for key in keys]

    def decode(u: Any) -> dict[str, Value]:
        out: dict[str, Value] = {}
        for g, ui in zip(gains, u, strict=True):
            g.variable.assign(out, g.variable.value_at(g.number(float(ui)))[0])
        return out

    def report(*_: Any) -> None:
        generation[0] += 1
        if progress:
            best = min(history, key=lambda ev: ev.score)
            worst = best.worst(objective)[0]
            state = "" if best.score < _INFEASIBLE else " (targets missed)"
            print(f"tune: generation {generation[0]}/{maxiter[0]}, {runs[0]} runs, best "
                  f"worst {objective} {worst:.4g}{state}", file=sys.stderr)

    def search(pool: Any, conds: list[Point], runs_allowed: int, x0: list[float]
               ) -> tuple[Evaluation, Evaluation, str]:
        """Differential evolution over ``conds`` within ``runs_allowed`` runs: the
        scenario's gains over them, the best gains, the optimiser's message."""
        history.clear()
        generation[0] = 0
        seen: dict[tuple[Any, ...], Evaluation] = {}
        sets = runs_allowed // len(conds)
        maxiter[0] = (sets - 1 - members) // members
        [start] = run_sets([{}], pool, conds, seen)

        def batch(x: Any) -> Any:
            x = np.atleast_2d(x.T).T if x.ndim == 1 else x
            evs = run_sets([decode(x[:, j]) for j in range(x.shape[1])], pool, conds, seen)
            return np.array([ev.score for ev in evs])

        result = differential_evolution(
            batch, [(0.0, 1.0)] * len(gains), seed=seed, maxiter=maxiter[0],
            popsize=popsize, tol=0.0, atol=0.0, polish=False, vectorized=True,
            updating="deferred", init="latinhypercube", x0=x0, callback=report)
        best = min(history, key=lambda ev: ev.score)  # the first of equals: the start
        return start, best, str(result.message)

    started = time.perf_counter()
    train = list(conditions)
    added: list[Point] = []
    rounds = 0
    x0 = [g.fraction(g.start_si) for g in gains]
    try:
        with open_workers(study, workers) as pool:
            while True:
                rounds += 1
                left = budget - runs[0] - n_val
                # half of what is left, if the other half still pays for another round
                # (which starts from the gains found, so it needs fewer generations)
                half = max(least(len(train)), left // 2)
                grown = least(len(train) + ADDED_PER_ROUND) + n_val
                allowed = half if rounds < MAX_ROUNDS and left - half >= grown else left
                before, best, result_message = search(pool, train, allowed, x0)
                [check] = run_sets([best.values], pool, validation, {}, record=False)
                if validation_holds(best, check, objective, cons) or rounds >= MAX_ROUNDS:
                    break
                worst = _worst_conditions(check, objective, cons, ADDED_PER_ROUND)
                if budget - runs[0] < least(len(train) + len(worst)) + n_val:
                    break  # no budget for another round: the validation is reported failed
                if progress:
                    print(f"tune: validation failed (worst {objective} "
                          f"{check.worst(objective)[0]:.4g} against "
                          f"{best.worst(objective)[0]:.4g} in tuning); {len(worst)} worst "
                          "validation conditions join the tuning ones", file=sys.stderr)
                for i in worst:
                    train.append(validation[i])
                    added.append(validation[i])
                kept = [c for i, c in enumerate(validation) if i not in worst]
                validation = kept + _bundled(validation_conditions(
                    over_vars, n_val - len(kept), (seed or 0) + 31 * rounds, train + kept),
                    bundle_points, start=len(kept))
                x0 = [_fraction_of(g, best.values) for g in gains]
    except KeyboardInterrupt:
        print(f"tune: interrupted after {runs[0]} runs; nothing written", file=sys.stderr)
        raise
    except (BrokenProcessPool, OSError) as exc:  # a worker killed, a cluster gone
        what = "a worker process died" if isinstance(exc, BrokenProcessPool) else \
            f"the runs stopped ({type(exc).__name__}: {exc})"
        raise StudyError(f"{what} after {runs[0]} runs; nothing written") from None
    elapsed = time.perf_counter() - started
    values = best.values or {g.variable.key: g.start_value for g in gains}
    return Tuning(study=study, gains=gains, values=values, conditions=train,
                  over=over_vars, design=design + (f" and {len(added)} validation "
                                                   "conditions added" if added else ""),
                  objective=objective, targets=cons,
                  before=before, after=best, runs=runs[0], evaluations=len(history),
                  elapsed_s=elapsed, workers=where, seed=seed, budget=budget,
                  popsize=popsize, grid_n=grid_n, samples=samples, overrides=list(overrides),
                  message=result_message, history=list(history), validation=check,
                  validation_conditions=validation,
                  validation_design=f"{n_val} Latin hypercube samples of the ranges, never "
                  f"tuned on (seed {VALIDATION_SEED + (seed or 0)})", rounds=rounds, added=added,
                  bundles=bundle_points)


def _fraction_of(g: Gain, values: dict[str, Value]) -> float:
    """Where gain ``g`` of a set of tuned ``values`` lies in its range, in [0, 1]."""
    value = values.get(g.variable.key)
    if value is None:
        return g.fraction(g.start_si)
    number = float(value.split()[0]) if isinstance(value, str) else float(value)
    lo, hi = float(g.variable.lo or 0.0), float(g.variable.hi or 0.0)
    if g.log:
        u = math.log(number / lo) / math.log(hi / lo) if number > 0 else 0.0
    else:
        u = (number - lo) / (hi - lo)
    return min(max(u, 0.0), 1.0)
