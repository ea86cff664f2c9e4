"""Calibrate a scenario to bench logs: weighted least squares with honest intervals.

Each experiment is the base scenario with its own ``--set`` options, driven by the
base file's schedule, and a log of some of its signals.  For parameters ``theta``
(the ``--vary`` keys, bounded by their ranges) the residuals are

.. math::

    r_{e,s,i}(\\theta) = \\frac{y_{e,s}(t_i - d_e;\\, \\theta) - \\hat y_{e,s,i}}{\\sigma_{e,s}}

for every experiment ``e``, mapped signal ``s`` and logged sample ``i``, with
``sigma`` the signal's noise (:func:`pneumo.studies.fit_logs.noise_of`, or given) and
``d_e`` a start offset when ``--fit-delay`` asks for one.  scipy's
``least_squares`` (trust region reflective, within the bounds, on the parameters
scaled to [0, 1]) minimises ``sum r^2`` from the base file's values.

**Intervals.**  At the optimum the covariance is ``s^2 (J^T J)^{-1}`` (``J`` the
Jacobian of the residuals, ``s^2 = sum r^2 / (n - p)``), inflated by ``n / n_eff``:
samples at 1 kHz are not independent, and with lag-one autocorrelation ``rho`` of
a signal's residuals an AR(1) process carries ``n_eff = n (1 - rho)/(1 + rho)``
independent samples (G. E. P. Box, G. M. Jenkins, *Time Series Analysis*, the
variance of a mean of an AR(1) series).  The 95 % interval is
``theta +- t_{0.975, n_eff - p} sd``; a parameter whose interval is wider than its
range, or that correlates with another by more than 0.95, is named in a warning:
the data cannot tell it.

**Constraints.**  A static friction below the Coulomb one is refused by the model;
when the Coulomb friction is fitted and the static one is not, the static friction
follows it, ``F_s = F_c + (F_s0 - F_c0)`` (the base file's excess kept), so that no
trial point is invalid.  A trial point the model refuses otherwise, or where the
solver fails, gets large residuals and the search goes round it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pneumo.errors import InputError, PneumoError
from pneumo.studies.fit_logs import Log, noise_of, parse_map, read_log
from pneumo.studies.space import Value, Variable, parse_space

#: the residual of every sample at a trial point the model refuses or cannot run
PENALTY = 1e3
#: a correlation above this names the pair in a warning
CORRELATION_LIMIT = 0.95
#: the largest start offset --fit-delay searches by default [s]
DELAY_RANGE = 0.05


@dataclass
class ExperimentSpec:
    """One ``--experiment``: the log and its own ``--set`` and ``--map`` options."""

    file: str
    sets: list[str] = field(default_factory=list)
    maps: list[str] = field(default_factory=list)


@dataclass
class Experiment:
    """An experiment ready to fit: its overrides, its log in SI and its noise."""

    file: Path
    sets: list[str]
    log: Log
    sigma: dict[str, float]
    t_end: float


@dataclass
class Parameter:
    """One fitted key: its ``--vary`` range and the base file's value (SI)."""

    variable: Variable
    lo_si: float
    hi_si: float
    start_si: float

    @property
    def key(self) -> str:
        return self.variable.key

    def number(self, u: float) -> float:
        """The value at fraction ``u`` of the range, in the ``--vary`` unit."""
        lo, hi = float(self.variable.lo or 0.0), float(self.variable.hi or 0.0)
        return lo + min(max(u, 0.0), 1.0) * (hi - lo)

    def si(self, u: float) -> float:
        return self.lo_si + u * (self.hi_si - self.lo_si)

    def value(self, u: float) -> Value:
        """The value at ``u`` as it goes into the scenario document."""
        return self.variable.value_at(self.number(u))[0]


@dataclass
class Fit:
    """The outcome of :func:`fit` (SI throughout)."""

    parameters: list[Parameter]
    experiments: list[Experiment]
    values: dict[str, float]
    document_values: dict[str, Value]
    ci95: dict[str, tuple[float | None, float | None]]
    correlation: list[list[float | None]]
    rms: list[dict[str, float]]
    delays: list[float]
    warnings: list[str]
    converged: bool
    message: str
    evaluations: int
    failed_evaluations: int
    elapsed_s: float
    n_samples: int
    n_effective: float
    units: dict[str, str]
    #: what the fit did that a reader should know, that is no doubt about the answer
    notes: list[str] = field(default_factory=list)
    #: per experiment and signal: (times, measured, fitted) for the plot
    curves: list[dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]] = field(
        default_factory=list, repr=False)

    @property
    def identified(self) -> bool:
        """Converged, and no warning that a parameter is not identified."""
        return self.converged and not self.warnings


def _overrides(params: Sequence[Parameter], u: np.ndarray,
               linked: Mapping[str, tuple[str, float]]) -> list[str]:
    out = []
    for p, ui in zip(params, u, strict=True):
        value = p.value(float(ui))
        out.append(f"{p.key}={value!r}" if not isinstance(value, str) else f"{p.key}={value}")
        if p.key in linked:
            static_key, excess = linked[p.key]
            out.append(f"{static_key}={p.si(float(ui)) + excess!r} N")
    return out


def _link_static_friction(scenario: Any, params: Sequence[Parameter]
                          ) -> dict[str, tuple[str, float]]:
    """Coulomb keys fitted without their static key: static follows (see the module)."""
    keys = {p.key for p in params}
    linked = {}
    for p in params:
        if not p.key.endswith(".coulomb"):
            continue
        static_key = p.key.removesuffix(".coulomb") + ".static"
        if static_key in keys:
            continue
        name = p.key.split(".")[1]
        comp = scenario.components.get(name)
        if comp is None or not hasattr(comp.params, "static"):
            continue
        excess = float(comp.params.static or 0.0) - float(comp.params.coulomb or 0.0)
        linked[p.key] = (static_key, max(excess, 0.0))
    return linked


def _signal_units(base: str, overrides: Sequence[str]) -> tuple[dict[str, str], float, Any]:
    """The signals a run of the base records (name -> SI unit), the ambient pressure and
    the scenario."""
    from pneumo.simulation import load

    sim = load(base, overrides)
    t_short = min(float(sim.scenario.simulation.t_end), 1e-3)
    short = load(base, [*overrides, f"simulation.t_end={t_short!r} s"])
    result = short.run()
    return ({n: s.unit for n, s in result.signals.items()}, float(sim.scenario.ambient.p),
            sim.scenario)


def prepare(base: str, specs: Sequence[ExperimentSpec], vary: Sequence[str],
            common_sets: Sequence[str] = (), common_maps: Sequence[str] = (),
            noise: Mapping[str, str] | None = None) -> tuple[list[Experiment], list[Parameter],
                                                              dict[str, tuple[str, float]]]:
    """Read and check everything before any fitting run (one-line errors)."""
    from pneumo.simulation import load
    from pneumo.studies.space import resolve_key
    from pneumo.studies.sweep import check_keys, load_study

    if not specs:
        raise InputError("--experiment", None, "at least one log: --experiment LOG.csv")
    if not vary:
        raise InputError("--vary", None, "at least one parameter to fit: --vary "
                         "'KEY=LO:HI UNIT', e.g. 'components.load.coulomb=10:200 N'")
    study = load_study(base, list(common_sets))
    variables = parse_space(list(vary), study.document, need_n=False)
    for v in variables:
        if not v.is_range or v.lo is None or v.hi is None or not v.lo < v.hi or v.also:
            raise InputError("--vary", v.text, "a range KEY=LO:HI with LO < HI (units "
                             "allowed), e.g. 'components.load.coulomb=10:200 N'")
    check_keys(study, variables)
    base_sim = load(base, list(common_sets))
    params = []
    for v in variables:
        lo_si = float(v.value_at(float(v.lo or 0.0))[1])
        hi_si = float(v.value_at(float(v.hi or 0.0))[1])
        start = _base_value(base_sim.scenario, v.key)
        if start is None:
            raise InputError("--vary", v.text, f"a key with a number in the base file "
                             f"({v.key} has none: give it there first)")
        if not lo_si <= start <= hi_si:
            raise InputError("--vary", v.text, f"a range holding the base file's value, "
                             f"{start:g} (SI): the fit starts there")
        params.append(Parameter(v, lo_si, hi_si, start))
    keys = {p.key for p in params}
    units, p_amb, scenario = _signal_units(base, list(common_sets))
    linked = _link_static_friction(scenario, params)
    experiments = []
    for spec in specs:
        for s in spec.sets:
            full = resolve_key(s.partition("=")[0].strip(), study.document, "--set", s)
            if full in keys:
                raise InputError("--set", s, f"a key no --vary fits ({full} is fitted; an "
                                 "experiment may not fix it)")
        sets = [*common_sets, *spec.sets]
        maps_text = [*common_maps, *spec.maps]
        maps = [parse_map(m, units, p_amb) for m in maps_text]
        log = read_log(spec.file, maps)
        sim = load(base, sets)
        t_end = float(sim.scenario.simulation.t_end)
        log.cut(t_end)
        sigma = {}
        for name, (_, y) in log.signals.items():
            given = (noise or {}).get(name)
            if given is not None:
                sigma[name] = _noise_value(given, units[name], p_amb, name)
                continue
            estimate = noise_of(y)
            span = float(np.ptp(y)) if y.size else 0.0
            # a log without noise (a model's own output): 0.1 % of the signal's span
            sigma[name] = estimate if estimate > 1e-9 * max(span, 1e-300) else max(
                1e-3 * span, 1e-12)
        experiments.append(Experiment(Path(spec.file), sets, log, sigma, t_end))
    return experiments, params, linked


def _noise_value(text: str, unit: str, p_amb: float, name: str) -> float:
    from pneumo.studies.fit_logs import DIMENSION_OF_UNIT
    from pneumo.units import UnitError, parse_quantity

    dimension = DIMENSION_OF_UNIT.get(unit, "ratio")
    if dimension == "pressure":
        dimension = "pressure_difference"
    try:
        value = parse_quantity(text, dimension, p_ambient=p_amb)
    except UnitError as exc:
        raise InputError("--noise", f"{name}={text}", str(exc)) from None
    if not (math.isfinite(value) and value > 0):
        raise InputError("--noise", f"{name}={text}", "a noise level > 0")
    return value


def _base_value(scenario: Any, key: str) -> float | None:
    """The base scenario's validated value of ``key`` [SI], or None."""
    parts = key.split(".")
    if parts[0] != "components" or len(parts) < 3:
        return None
    node: Any = scenario.components.get(parts[1])
    node = getattr(node, "params", None)
    for name in parts[2:]:
        if node is None:
            return None
        node = getattr(node, name, None)
    return float(node) if isinstance(node, (int, float)) else None


def fit(base: str, specs: Sequence[ExperimentSpec], vary: Sequence[str], *,
        common_sets: Sequence[str] = (), common_maps: Sequence[str] = (),
        fit_delay: float | None = None, noise: Mapping[str, str] | None = None,
        max_evaluations: int = 400, rtol: float = 1e-9) -> Fit:
    """Fit the ``vary`` parameters of ``base`` to the experiments' logs (see the module).

    Parameters
    ----------
    base : str
        The base scenario file (or a built-in scenario's name).
    specs : list of ExperimentSpec
        The experiments: each a log with its ``--set`` and ``--map`` options.
    vary : list of str
        The fitted keys and their ranges, ``KEY=LO:HI UNIT``.
    common_sets, common_maps : list of str
        ``--set`` and ``--map`` options of every experiment.
    fit_delay : float, optional
        Fit a start offset per experiment within ``+-fit_delay`` [s].
    noise : dict, optional
        A signal's noise, ``{"cylinder.x": "0.05 mm"}``, instead of the estimate.
    max_evaluations : int
        Residual evaluations at most (each runs every experiment once).
    rtol : float
        Relative tolerance of every run [-], far tighter than a run's default: the
        Jacobian is taken by differences, and at 1e-7 the solver's own error moved a
        fitted friction by 0.15 % where its interval was 0.05 % wide (at 1e-9 the
        runs cost some 10 % more).
    """
    from scipy.optimize import least_squares

    from pneumo.simulation import load

    started = time.perf_counter()
    experiments, params, linked = prepare(base, specs, vary, common_sets, common_maps, noise)
    n_p = len(params)
    n_d = len(experiments) if fit_delay else 0
    width = [float(params[k].hi_si - params[k].lo_si) for k in range(n_p)]
    u0 = np.array([(p.start_si - p.lo_si) / (p.hi_si - p.lo_si) for p in params]
                  + [0.5] * n_d)
    sizes = [sum(y.size for _, y in e.log.signals.values()) for e in experiments]
    n = int(sum(sizes))
    counters = {"evaluations": 0, "failed": 0}
    last_error: list[str] = []
    units: dict[str, str] = {}

    def delay_of(x: np.ndarray, e: int) -> float:
        return float((x[n_p + e] - 0.5) * 2.0 * fit_delay) if n_d else 0.0

    def simulate(x: np.ndarray, e: int) -> Any:
        exp = experiments[e]
        over = [*exp.sets, *_overrides(params, x[:n_p], linked),
                f"simulation.rtol={rtol!r}"]
        return load(base, over).run()

    def residuals(x: np.ndarray) -> np.ndarray:
        counters["evaluations"] += 1
        out = []
        for e, exp in enumerate(experiments):
            try:
                result = simulate(x, e)
            except PneumoError as exc:  # an invalid trial point or a solver failure
                counters["failed"] += 1
                last_error[:] = [str(exc).splitlines()[0]]
                return np.full(n, PENALTY)
            d = delay_of(x, e)
            for name, (t, y) in exp.log.signals.items():
                model = np.interp(t - d, result.t, result[name])
                out.append((model - y) / exp.sigma[name])
        return np.concatenate(out)

    residuals(u0)  # the start, counted as an evaluation (least_squares runs it again)
    lower = np.zeros(n_p + n_d)
    upper = np.ones(n_p + n_d)
    solution = least_squares(residuals, u0, bounds=(lower, upper), method="trf",
                             diff_step=1e-3, x_scale=1.0, max_nfev=max_evaluations)
    if counters["failed"] == counters["evaluations"]:
        from pneumo.studies.sweep import StudyError

        raise StudyError(f"the solver failed at every trial point ({counters['failed']} "
                         f"runs); the last: {last_error[0] if last_error else 'unknown'}")
    x = solution.x
    r = solution.fun
    J = solution.jac
    warnings: list[str] = []
    for exp in experiments:
        warnings += exp.log.warnings
    notes: list[str] = []
    if linked:
        for key, (static_key, excess) in linked.items():
            notes.append(f"{static_key} followed {key} (static = Coulomb + "
                            f"{excess:g} N, the base file's excess): it was not fitted")
    # the effective number of samples, signal by signal
    n_eff = 0.0
    start = 0
    per_signal = []
    for exp in experiments:
        for _, (_, y) in exp.log.signals.items():
            seg = r[start:start + y.size]
            start += y.size
            rho = 0.0
            if seg.size > 3 and np.std(seg) > 0:
                rho = float(np.corrcoef(seg[:-1], seg[1:])[0, 1])
            rho = min(max(rho, 0.0), 0.99)
            per_signal.append(rho)
            n_eff += seg.size * (1.0 - rho) / (1.0 + rho)
    dof = max(n_eff - (n_p + n_d), 1.0)
    s2 = float(r @ r) / max(n - (n_p + n_d), 1)
    inflation = n / max(n_eff, 1.0)
    ci: dict[str, tuple[float | None, float | None]] = {}
    corr: list[list[float | None]] = [[None] * n_p for _ in range(n_p)]
    values = {p.key: p.si(float(x[k])) for k, p in enumerate(params)}
    try:
        from scipy.stats import t as student

        JtJ = J.T @ J
        cond = np.linalg.cond(JtJ)
        if not np.isfinite(cond) or cond > 1e14:
            raise np.linalg.LinAlgError("singular")
        cov_u = np.linalg.inv(JtJ) * s2 * inflation
        scale = np.array(width + [2.0 * float(fit_delay or 0.0)] * n_d)
        cov = cov_u * np.outer(scale, scale)
        sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        q = float(student.ppf(0.975, dof))
        for k, p in enumerate(params):
            if not np.isfinite(sd[k]):
                ci[p.key] = (None, None)
                continue
            ci[p.key] = (values[p.key] - q * sd[k], values[p.key] + q * sd[k])
            if 2.0 * q * sd[k] > width[k]:
                warnings.append(f"{p.key} is not identified by these logs: its 95 % interval "
                                f"({2 * q * sd[k]:.3g} wide) is wider than its --vary range "
                                f"({width[k]:.3g})")
        for i in range(n_p):
            for j in range(n_p):
                if sd[i] > 0 and sd[j] > 0:
                    corr[i][j] = float(cov[i, j] / (sd[i] * sd[j]))
        for i in range(n_p):
            for j in range(i + 1, n_p):
                c = corr[i][j]
                if c is not None and abs(c) > CORRELATION_LIMIT:
                    warnings.append(f"{params[i].key} and {params[j].key} correlate "
                                    f"({c:+.3f}): the logs tell their combination, not each")
    except np.linalg.LinAlgError:
        for p in params:
            ci[p.key] = (None, None)
        warnings.append("the logs do not determine every parameter (the Jacobian of the "
                        "residuals is singular): intervals not computed")
    if counters["failed"]:
        warnings.append(f"{counters['failed']} of {counters['evaluations']} trial points "
                        f"could not run ({last_error[0] if last_error else ''}): the search "
                        "went round them")
    converged = bool(solution.success) and solution.status > 0
    if not converged:
        warnings.append(f"not converged: {solution.message}")
    # the fitted curves and the RMS residual per experiment and signal (in SI)
    rms: list[dict[str, float]] = []
    curves: list[dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]] = []
    delays = [delay_of(x, e) for e in range(len(experiments))]
    for e, exp in enumerate(experiments):
        result = simulate(x, e)
        units.update({n: s.unit for n, s in result.signals.items()})
        rms_e, curves_e = {}, {}
        for name, (t, y) in exp.log.signals.items():
            model = np.interp(t - delays[e], result.t, result[name])
            rms_e[name] = float(np.sqrt(np.mean((model - y) ** 2)))
            curves_e[name] = (t, y, model)
        rms.append(rms_e)
        curves.append(curves_e)
    written: dict[str, Value] = {p.key: p.value(float(x[k])) for k, p in enumerate(params)}
    for k, p in enumerate(params):
        if p.key in linked:  # the static friction that followed, written beside it
            static_key, excess = linked[p.key]
            written[static_key] = f"{p.si(float(x[k])) + excess:.6g} N"
    return Fit(params, experiments, values, written, ci, corr, rms,
               delays, warnings, converged, str(solution.message), counters["evaluations"],
               counters["failed"], time.perf_counter() - started, n, n_eff, units, notes,
               curves)
