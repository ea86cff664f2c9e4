"""A scenario run over a design space: :func:`sweep`, the function behind ``pneumo sweep``.

Examples
--------
>>> import pneumo
>>> df = pneumo.sweep("S1", ["cylinder.bore=63mm,80mm"], workers=1)
>>> list(df["components.cylinder.bore"]), bool((df["error"] == "").all())
([0.063, 0.08], True)
>>> bool(df["t_stroke_end"].iloc[0] < df["t_stroke_end"].iloc[1])
True
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pneumo.budget import MAX_DESIGNS
from pneumo.errors import InputError, PneumoError
from pneumo.io.scenario import apply_overrides, build_scenario, read_document
from pneumo.studies import store
from pneumo.studies.executors import execute
from pneumo.studies.progress import Progress
from pneumo.studies.runner import ERROR, INDEX, Study, metric_names, set_values
from pneumo.studies.space import Variable, build_design, parse_space

if TYPE_CHECKING:
    import pandas as pd


class StudyError(PneumoError, RuntimeError):
    """A study could not finish (a worker process died); the rows done so far are kept."""


def scenario_path(scenario: str | Path) -> tuple[Path, str]:
    """The file of a scenario given as a path or a built-in name, and how to name it."""
    from pneumo.simulation import resolve

    return resolve(scenario), str(scenario)


def load_study(scenario: str | Path, overrides: Iterable[str] = (),
               solver: str | None = None) -> Study:
    """Read a scenario with its ``--set`` overrides and check it, as ``pneumo run`` would."""
    from pneumo.io import scenario as scenario_io

    path, source = scenario_path(scenario)
    # a scenario that extends another is read with its base where the loader supports it
    reader = getattr(scenario_io, "read_with_base", read_document)
    doc, keys = apply_overrides(reader(path), overrides)
    try:
        build_scenario(doc, source, keys)
    except InputError as exc:
        raise (exc.with_source(source) if exc.source is None else exc) from None
    if solver is not None and solver not in ("fast", "reference"):
        raise InputError("--solver", solver, "fast or reference")
    return Study(document=doc, source=source, set_keys=frozenset(keys), solver=solver)


def vary_items(vary: Sequence[str] | Mapping[str, Any]) -> list[str]:
    """``--vary`` strings from a list of them or a mapping ``{key: spec or list of values}``."""
    if isinstance(vary, str):
        return [vary]
    if isinstance(vary, Mapping):
        out = []
        for key, spec in vary.items():
            if isinstance(spec, str):
                out.append(f"{key}={spec}")
            else:
                out.append(f"{key}=" + ",".join(str(x) for x in spec))
        return out
    return list(vary)


def check_keys(study: Study, variables: Sequence[Variable], option: str = "--vary") -> None:
    """An InputError, before any run, for a key the scenario does not have or a value
    at either end of a range that the key refuses (a forgotten unit: ``bore=50:100:11``)."""
    for v in variables:
        for end in (0.0, 1.0):
            value, _ = v.at(end)
            point: dict[str, Any] = {}
            v.assign(point, value)
            doc, keys = set_values(study.document, point)
            try:
                build_scenario(doc, study.source, keys | set(study.set_keys))
            except InputError as exc:
                unknown = exc.allowed.startswith("unknown")
                related = any(exc.key == k or k.startswith(exc.key + ".")
                              or exc.key.startswith(k + ".") for k in v.keys)
                if unknown and related:
                    raise InputError(option, v.text, f"{exc.key}: {exc.allowed}") from None
                if not exc.key and "table" in exc.allowed:
                    raise InputError(option, v.text, exc.allowed) from None
                if exc.key in v.keys:
                    raise InputError(option, v.text, f"{exc.key} = {value!r}: {exc.allowed}"
                                     ) from None


def _frame(rows: Mapping[int, Mapping[str, Any]], columns: Sequence[Mapping[str, Any]],
           variables: Sequence[Variable]) -> pd.DataFrame:
    import numpy as np
    import pandas as pd

    extra = [k for row in rows.values() for k in row if k not in (INDEX, ERROR)]
    names = metric_names(list(dict.fromkeys(extra)))
    data: dict[str, Any] = {INDEX: np.arange(len(columns), dtype=np.int64)}
    for v in variables:
        values = [c[v.key] for c in columns]
        if all(isinstance(x, float) for x in values):
            data[v.key] = np.array(values, dtype=np.float64)
        else:
            data[v.key] = pd.array([str(x) for x in values], dtype=object)
    order = range(len(columns))
    for name in names:
        data[name] = np.array([_num(rows[i].get(name)) for i in order], dtype=np.float64)
    data[ERROR] = pd.array([str(rows[i].get(ERROR) or "") for i in order], dtype=object)
    return pd.DataFrame(data)


def _num(value: Any) -> float:
    if value is None:
        return math.nan
    return float(value)


def column_units(names: Sequence[str], variables: Sequence[Variable]) -> dict[str, str]:
    """The SI unit of every column of a sweep's table that has one: a varied key's (from
    the unit its values were written in), a metric's (:mod:`pneumo.results.metric_info`,
    ``-`` for a count or a ratio); none for ``design``, ``error`` and words."""
    from pneumo.results.metric_info import METRICS
    from pneumo.units import si_unit_of

    out: dict[str, str] = {}
    written = {v.key: v.display.unit or v.unit for v in variables}
    for name in names:
        unit: str | None = None
        if name in written:
            unit = si_unit_of(written[name])
        elif name in METRICS:
            info = METRICS[name]
            unit = ("Pa abs" if info.dimension == "pressure" else info.stored) or "-"
        if unit:
            out[name] = unit
    return out


def _attrs(study: Study, variables: Sequence[Variable], design: str, n: int | None,
           seed: int | None) -> dict[str, Any]:
    return {
        "scenario": study.source,
        "design": design,
        "n": n,
        "seed": seed,
        "varied": [v.key for v in variables],
        "vary": [v.text for v in variables],
        "display": {v.key: [v.display.unit, v.display.factor, v.display.offset]
                    for v in variables},
    }


def sweep(scenario: str | Path, vary: Sequence[str] | Mapping[str, Any], *,
          design: str = "grid", n: int | None = None, seed: int | None = 0,
          workers: Any = None, out: str | Path | None = None, resume: bool = False,
          overrides: Iterable[str] = (), solver: str | None = None,
          progress: bool | None = False, max_designs: int = MAX_DESIGNS) -> pd.DataFrame:
    """Run a scenario over a design space; one row per design.

    Parameters
    ----------
    scenario : str or Path
        Scenario file, or a built-in scenario's name (``"S1"``).
    vary : list of str or dict
        ``--vary`` options (``"cylinder.bore=32mm:100mm:8"``, ``"load.mass=5,10,20"``),
        or a mapping from key to such a spec or to a list of values.
    design : {"grid", "lhs", "random"}
        Full grid of the values, a Latin hypercube or uniform random points.
    n : int, optional
        Number of points of an ``lhs`` or ``random`` design.
    seed : int, optional
        Seed of the sampled designs (the same seed gives the same points).
    workers : int, str, executor or callable, optional
        Where the runs go (see :mod:`pneumo.studies.executors`): a number of
        local processes (default every core), a dask ``Client`` or scheduler
        address, a ``concurrent.futures.Executor`` or a map-like callable.
    out : str or Path, optional
        Table to write (``.parquet`` or ``.csv``); its journal
        (``OUT.journal``) keeps finished rows while the sweep runs.
    resume : bool
        Continue the journal of an interrupted sweep: run only what it lacks.
    overrides : iterable of str
        ``--set`` overrides applied to the scenario before the design.
    solver : str, optional
        ``fast`` or ``reference``; default the scenario's own.
    progress : bool or None
        Report progress on standard error (None: only on a terminal).
    max_designs : int
        The most designs the sweep may have (:data:`pneumo.budget.MAX_DESIGNS`); a
        larger one is refused before any design is built.

    Returns
    -------
    pandas.DataFrame
        ``design`` (index of the point), the varied keys (SI values), every
        metric of ``pneumo run --metrics-json`` (SI, NaN where it does not
        apply or the run failed) and ``error`` (empty when the run succeeded),
        in design order.  ``df.attrs`` says how the design was made.
    """
    study = load_study(scenario, overrides, solver)
    variables = parse_space(vary_items(vary), study.document, need_n=design == "grid",
                            max_designs=max_designs)
    check_keys(study, variables)
    points, columns = build_design(variables, design, n, seed, max_designs)
    tasks = list(enumerate(points))
    attrs = _attrs(study, variables, design, n, seed)
    journal = None
    done: dict[int, dict[str, Any]] = {}
    if out is not None:
        store.table_format(out)
        store.check_writable(out, journal=True)
        jpath = store.journal_path(out)
        if jpath.exists() and not resume:
            raise InputError("-o", str(out), f"'{jpath}' holds the rows of an interrupted sweep: "
                             "add --resume to continue it, or delete it to start again")
        study_id = store.fingerprint([study.token, attrs, points])
        journal = store.Journal(jpath, study_id)
        done = journal.open(resume)
        done = {i: row for i, row in done.items() if 0 <= i < len(tasks)}
    todo = [t for t in tasks if t[0] not in done]
    show = sys.stderr.isatty() if progress is None else progress
    bar = Progress(len(tasks), len(done), enabled=bool(show) and bool(todo))
    rows = dict(done)
    started = time.perf_counter()
    chunks = execute(study, todo, workers)
    try:
        for chunk in chunks:
            if journal is not None:
                journal.append(chunk)
            for row in chunk:
                rows[row[INDEX]] = row
            bar.update(len(chunk), sum(1 for row in chunk if row.get(ERROR)))
    except InputError:
        raise
    except (KeyboardInterrupt, Exception) as exc:
        # Ctrl-C, a dead worker process, a cluster that went away: keep what finished
        bar.close()
        if journal is not None:
            journal.close()
            note = (f"{len(rows)} of {len(tasks)} rows kept in {journal.path}; run the same "
                    "command with --resume to finish")
        else:
            note = "no output file was given, so nothing was kept"
        if isinstance(exc, KeyboardInterrupt):
            print(f"sweep: interrupted; {note}", file=sys.stderr)
            raise
        if isinstance(exc, BrokenProcessPool):
            raise StudyError(f"a worker process died; {note}") from None
        raise StudyError(f"the runs stopped ({type(exc).__name__}: {exc}); {note}") from exc
    bar.close()
    df = _frame(rows, columns, variables)
    df.attrs.update(attrs)
    df.attrs["units"] = column_units(list(df.columns), variables)
    df.attrs["elapsed_s"] = time.perf_counter() - started
    if out is not None and journal is not None:
        store.write_table(df, out, {**attrs, "units": df.attrs["units"]})
        journal.remove()
    return df
