"""Global sensitivity of metrics to the varied keys, with SALib (Sobol indices, Morris screening).

The samples come from SALib (Saltelli/Sobol sequences for ``sobol``, Morris
trajectories for ``morris``), are run like a sweep (same runner, same
executors: local processes or a Dask cluster) and the indices are computed by
SALib's analysers:

* ``sobol``: first-order ``S1`` (the share of the metric's variance due to the
  key alone) and total ``ST`` (including its interactions), with 95 %
  confidence half-widths; ``N * (D + 2)`` runs for D keys.
* ``morris``: ``mu_star`` (mean absolute elementary effect: the change of the metric, SI,
  over a step of the key measured as a fraction of its range), ``mu`` and ``sigma``
  (spread: non-linearity or interactions);
  ``N * (D + 1)`` runs.

Every run must succeed (the indices need every sample): a failed run stops
the analysis with its message, so the ranges can be narrowed.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pneumo.budget import MAX_DESIGNS, check_designs
from pneumo.errors import InputError
from pneumo.studies.executors import execute
from pneumo.studies.plotting import check_metric
from pneumo.studies.progress import Progress
from pneumo.studies.runner import ERROR, INDEX
from pneumo.studies.space import parse_space
from pneumo.studies.sweep import StudyError, check_keys, load_study, vary_items

if TYPE_CHECKING:
    import pandas as pd

METHODS = ("sobol", "morris")


def _salib() -> Any:
    try:
        import SALib  # noqa: F401
    except ImportError:
        raise InputError("--method", None, "SALib installed for sensitivity indices: pip "
                         "install 'pneumo[studies]' (or SALib)") from None
    from SALib.analyze import morris as morris_analyze
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import morris as morris_sample
    from SALib.sample import sobol as sobol_sample

    return sobol_sample, sobol_analyze, morris_sample, morris_analyze


def sensitivity(scenario: str | Path, vary: Sequence[str], *, method: str = "sobol",
                metrics: Sequence[str] = ("t_extend", "air_nl"), samples: int = 64,
                seed: int | None = 0, overrides: Iterable[str] = (), solver: str | None = None,
                workers: Any = None, progress: bool | None = False,
                max_designs: int = MAX_DESIGNS) -> pd.DataFrame:
    """Sensitivity indices of ``metrics`` to the ``vary`` ranges.

    Parameters
    ----------
    scenario : str or Path
        Scenario file or built-in name.
    vary : list of str
        ``KEY=LO:HI`` ranges (units allowed).
    method : {"sobol", "morris"}
        Sobol indices or Morris elementary effects.
    metrics : list of str
        Metrics to analyse.
    samples : int
        Base sample size N (a power of two for Sobol).
    seed : int, optional
        Seed of the samples and of the bootstrap confidence intervals.
    workers : optional
        Where the runs go, as for :func:`pneumo.sweep`.
    max_designs : int
        The most runs the analysis may make; more are refused before any sample is drawn.

    Returns
    -------
    pandas.DataFrame
        One row per (metric, key): ``S1``, ``S1_conf``, ``ST``, ``ST_conf``
        (Sobol) or ``mu_star``, ``mu_star_conf``, ``mu``, ``sigma`` (Morris).
    """
    import numpy as np
    import pandas as pd

    if method not in METHODS:
        raise InputError("--method", method, "sobol or morris")
    for m in metrics:
        check_metric(m, "--metric")
    if samples < 2:
        raise InputError("-n", samples, "a base sample size >= 2")
    if method == "sobol" and samples & (samples - 1):
        raise InputError("-n", samples, "a power of two for Sobol sampling (e.g. 64, 128, 256)")
    sobol_sample, sobol_analyze, morris_sample, morris_analyze = _salib()
    study = load_study(scenario, overrides, solver)
    variables = parse_space(vary_items(vary), study.document, need_n=False,
                            max_designs=max_designs)
    for v in variables:
        if not v.is_range:
            raise InputError("--vary", v.text, "a range KEY=LO:HI for a sensitivity analysis")
    d = len(variables)
    runs, rule = (samples * (d + 2), "N x (D + 2)") if method == "sobol" else \
        (samples * (d + 1), "N x (D + 1)")
    check_designs(runs, "-n", samples, f"{method} runs {rule} with N = {samples}, D = {d} "
                  "keys", max_designs, "-n")
    check_keys(study, variables)
    problem = {"num_vars": len(variables), "names": [v.key for v in variables],
               "bounds": [[v.lo, v.hi] for v in variables]}
    if method == "sobol":
        X = sobol_sample.sample(problem, samples, calc_second_order=False, seed=seed)
    else:
        X = morris_sample.sample(problem, samples, num_levels=4, seed=seed)
    tasks: list[tuple[int, dict[str, Any]]] = []
    for i, row in enumerate(X):
        point: dict[str, Any] = {}
        for v, x in zip(variables, row, strict=True):
            v.assign(point, v.value_at(float(x))[0])
        tasks.append((i, point))
    show = sys.stderr.isatty() if progress is None else progress
    bar = Progress(len(tasks), enabled=bool(show))
    rows: dict[int, dict[str, Any]] = {}
    for chunk in execute(study, tasks, workers):
        for row in chunk:
            rows[row[INDEX]] = row
        bar.update(len(chunk), sum(1 for row in chunk if row.get(ERROR)))
    bar.close()
    failed = [rows[i] for i in range(len(tasks)) if rows[i].get(ERROR)]
    if failed:
        raise StudyError(f"{len(failed)} of {len(tasks)} runs failed, and the indices need "
                         f"every one; narrow the ranges. First: {failed[0][ERROR]}")
    out = []
    for m in metrics:
        Y = np.array([np.nan if rows[i].get(m) is None else rows[i][m]
                      for i in range(len(tasks))], dtype=float)
        if np.isnan(Y).any():
            raise StudyError(f"{m} is missing for {int(np.isnan(Y).sum())} runs (e.g. the "
                             "piston never reached an end stop); narrow the ranges or pick "
                             "another metric")
        if method == "sobol":
            res = sobol_analyze.analyze(problem, Y, calc_second_order=False, seed=seed)
            cols = ("S1", "S1_conf", "ST", "ST_conf")
        else:
            res = morris_analyze.analyze(problem, X, Y, num_levels=4, seed=seed)
            cols = ("mu_star", "mu_star_conf", "mu", "sigma")
        for j, v in enumerate(variables):
            out.append({"metric": m, "parameter": v.key.removeprefix("components."),
                        **{c: float(res[c][j]) for c in cols}})
    table = pd.DataFrame(out)
    table.attrs.update(method=method, runs=len(tasks), samples=samples, seed=seed)
    return table
