"""The compiled closed loop, from Python: the controller's step compiled with numba, the
loop's settings packed into arrays, the results unpacked into the reference loop's.

:func:`run_compiled` runs what :meth:`pneumo.control.loop.ControlledRun.run` runs, scan
for scan, inside one compiled call (:mod:`pneumo.control.scan`).
"""

from __future__ import annotations

import time
import types
from collections.abc import Callable
from typing import Any

import numpy as np

from pneumo._jit import rebound
from pneumo.circuit import network as nw
from pneumo.circuit.layout import Inputs
from pneumo.circuit.openings import OpeningTrack
from pneumo.control import scan as sc
from pneumo.control.actuation import SpoolDriver, ValveDriver
from pneumo.control.interface import N_OUTPUTS
from pneumo.control.loop import ControlledRun, SampleLog, scan_count
from pneumo.control.noise import new_state
from pneumo.errors import InputError, SolverError
from pneumo.solvers import rodas
from pneumo.solvers.base import RawSolution, failure_state

#: room for breakpoints planned ahead on every path, beyond its schedule's own
_TRACK_ROOM = 256

#: the scans of a first slice of the compiled loop (the examples' 2 s at 1 ms take 0.2 to
#: 0.5 s in all; later slices take about SLICE_SECONDS each)
FIRST_SLICE_SCANS = 500

_STEPS: dict[int, tuple[Callable[..., None], Any]] = {}

_REASONS = {
    **rodas.FAILURES,
    sc.TRACK_FULL: f"more than {_TRACK_ROOM} valve switches planned ahead on one path",
}


def compiled_step(step: Callable[..., None]) -> Any:
    """``step`` compiled by numba for the loop's step signature (cached on disk).

    The module-level functions it calls are compiled with it: the copy compiled
    sees them, in its globals, as numba functions.  Integer constants and named
    tuples of integers (the slots) are frozen in as literals.
    """
    # the step itself is kept with its compiled copy, so that its id is not reused by a
    # later function (a wrapper built and dropped) while the entry stands
    key = id(step)
    if key not in _STEPS or _STEPS[key][0] is not step:
        import numba

        from pneumo.solvers.fast import cache_dir
        from pneumo.solvers.signatures import STEP

        namespace = dict(step.__globals__)
        options: dict[str, Any] = {"cache": True, "error_model": "numpy"}
        config: Any = numba.config
        previous = config.CACHE_DIR
        config.CACHE_DIR = str(cache_dir() / "controllers")
        try:
            for name in _called_names(step):
                helper = step.__globals__.get(name)
                if isinstance(helper, types.FunctionType) and helper is not step \
                        and helper.__module__ == step.__module__:
                    namespace[name] = numba.njit(**options)(rebound(helper, namespace))
            assert isinstance(step, types.FunctionType), "a step is a plain function"
            _STEPS[key] = (step, numba.njit(STEP, **options)(rebound(step, namespace)))
        except numba.core.errors.NumbaError as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise InputError("control.controller", step.__qualname__,
                             f"a step numba can compile ({first}); or run the Python loop "
                             "(--loop python)") from None
        finally:
            config.CACHE_DIR = previous
    return _STEPS[key][1]


def _called_names(step: Callable[..., None]) -> set[str]:
    """The global names ``step`` and the module's functions it calls read, recursively."""
    seen: set[str] = set()
    todo = [step]
    while todo:
        func = todo.pop()
        for name in func.__code__.co_names:
            if name in seen:
                continue
            seen.add(name)
            helper = func.__globals__.get(name)
            if isinstance(helper, types.FunctionType) and helper.__module__ == step.__module__:
                todo.append(helper)
    return seen


def run_compiled(run: ControlledRun, rtol: float, max_step: float, max_steps: int
                 ) -> tuple[RawSolution, tuple[np.ndarray, ...], np.ndarray, SampleLog]:
    """Run ``run``'s closed loop compiled whole: the joined solution, its signals, the load
    force at every record and the sample log, as the reference loop gives them."""
    from pneumo.solvers.fast import call_compiled, compiled, next_slice

    net, s = run.net, run.settings
    run.drivers = run._drivers()  # fresh valves for every run
    track = OpeningTrack(net.openings)
    for driver in run.drivers:
        driver.bind(track)
    scans = scan_count(net.t_end, s.scan)
    c = run.body
    sensors, actuation = s.sensors, s.actuation
    cf = np.zeros(len(sc.LoopF._fields))
    ci = np.zeros(len(sc.LoopI._fields), dtype=np.int64)
    LF, LI = sc.LF, sc.LI
    cf[LF.t_end], cf[LF.scan], cf[LF.rtol], cf[LF.h_max] = net.t_end, s.scan, rtol, max_step
    cf[LF.x_resolution], cf[LF.x_noise] = sensors.position.resolution, sensors.position.noise
    cf[LF.p_full_scale], cf[LF.p_noise] = sensors.pressure.full_scale, sensors.pressure.noise
    cf[LF.limit_band], cf[LF.stroke] = sensors.limits.band, run.stroke
    cf[LF.p0] = net.cyl_f[c, nw.CF_P0]
    cf[LF.pwm_period], cf[LF.pwm_resolution] = actuation.pwm_period, actuation.pwm_resolution
    cf[LF.delay], cf[LF.min_on] = actuation.switching_delay, actuation.min_on_time
    ci[LI.scans], ci[LI.max_steps], ci[LI.n_dyn] = scans, max_steps, net.n_dyn
    ci[LI.x_delay] = round(sensors.position.delay / s.scan)
    ci[LI.p_delay] = round(sensors.pressure.delay / s.scan)
    ci[LI.x_state] = net.cyl_i[c, nw.CI_STATE]
    ci[LI.node_a], ci[LI.node_b] = net.cyl_i[c, nw.CI_NODE_A], net.cyl_i[c, nw.CI_NODE_B]
    ci[LI.node_supply], ci[LI.body] = run.supply_node, c
    ci[LI.pwm], ci[LI.drivers], ci[LI.p_bits] = run.spec.pwm, len(run.drivers), \
        sensors.pressure.bits
    sp_t, sp_v = (np.array(column, dtype=float) for column in zip(*run.setpoints, strict=True))
    dist = np.array(run.disturbance, dtype=float).reshape(-1, 2)
    drivers = _driver_tables(run)
    bp_t, bp_v, bp_n = _track_tables(track)
    ci[LI.left] = max_steps
    y = net.y0.copy()
    arrays = net.plant_arrays()
    n_drv = len(run.drivers)
    # every driver from its initial position, never switched, no analogue level yet
    carry = sc.Carry(np.zeros(arrays.piston_i.shape[0], dtype=np.int64),
                     np.zeros(len(run.spec.states)), np.zeros(N_OUTPUTS), drivers[5].copy(),
                     np.full(n_drv, -np.inf), np.full(n_drv, -1.0), np.empty((scans, 4)))
    loop = compiled("closed_loop")
    step = compiled_step(run.spec.step)
    noise = new_state(s.seed)
    params = run.params.astype(float)
    dist_t, dist_v = np.ascontiguousarray(dist[:, 0]), np.ascontiguousarray(dist[:, 1])
    pieces = []
    started = time.perf_counter()
    k = 0
    while True:
        # a slice of the scans at a time, so that a signal is handled between slices
        # (:func:`pneumo.solvers.fast.next_slice`); the carry makes them one run
        ci[LI.first_scan] = k
        ci[LI.last_scan] = k = min(scans, k + (FIRST_SLICE_SCANS if k == 0 else next_slice(
            k, time.perf_counter() - started)))
        pieces.append(call_compiled(
            loop, step, y, rtol * net.scale, cf, ci, noise, params, sp_t, sp_v, dist_t, dist_v,
            net.force, *drivers, bp_t, bp_v, bp_n, *arrays, *carry))
        if pieces[-1][0] != rodas.OK or k >= scans:
            break
    out = pieces[0] if len(pieces) == 1 else _joined(pieces)
    status, t_stop, y_stop, t, y, mode, events = out[:7]
    signals, forces, (log_t, log_in, log_out, commands, stats) = out[7:16], out[16], out[17:]
    if status != rodas.OK:
        u = Inputs(*track.segments(0.0, net.t_end), net.force)
        # every scan may take the steps its predecessors left: running out is the budget's
        budget = (f"the run used its whole budget of simulation.max_steps = {max_steps} "
                  "steps (over all its scans)")
        reason = budget if status in (sc.BUDGET, rodas.MAX_STEPS) else _REASONS.get(
            int(status), f"status {status}")
        raise SolverError(reason, float(t_stop), failure_state(net, u, y_stop))
    _replay_commands(run, commands)
    raw = RawSolution(t=t, y=y, mode=mode, events=events, stats={
        "accepted": int(stats[rodas.ST_ACCEPTED]), "rejected": int(stats[rodas.ST_REJECTED]),
        "rhs_evaluations": int(stats[rodas.ST_RHS]),
        "jacobians": int(stats[rodas.ST_JACOBIANS])})
    log = SampleLog(log_t, log_in, log_out, int(commands.shape[0]))
    return raw, tuple(signals), forces, log


def _joined(pieces: list[tuple[Any, ...]]) -> tuple[Any, ...]:
    """The outputs of the slices of one closed loop as one call's: where the last stopped,
    the records and logs of all joined, the counters summed.

    A slice after the first starts with the last record of the one before (see
    :func:`pneumo.control.scan.closed_loop`): that row of its records is dropped.
    """
    last = pieces[-1]
    joined = []
    for j in range(3, 21):
        lead = 0 if j == 6 or j >= 17 else 1  # events and logs are not records
        joined.append(np.concatenate([pieces[0][j]] + [piece[j][lead:] for piece in pieces[1:]]))
    return (*last[:3], *joined, sum(piece[21] for piece in pieces))


def _driver_tables(run: ControlledRun) -> tuple[np.ndarray, ...]:
    """The drivers as the compiled loop takes them (see :data:`pneumo.control.scan.Drivers`)."""
    n_drv = len(run.drivers)
    most_paths = max(len(d.paths) for d in run.drivers)
    most_positions = max(len(d.valve.positions) if isinstance(d, ValveDriver) else 1
                         for d in run.drivers)
    edges = np.full((n_drv, most_paths), -1, dtype=np.int64)
    n_paths = np.zeros(n_drv, dtype=np.int64)
    pos_open = np.zeros((n_drv, most_positions, most_paths))
    pos_tau = np.zeros((n_drv, most_positions))
    code_pos = np.full((n_drv, 3), -1, dtype=np.int64)
    initial = np.zeros(n_drv, dtype=np.int64)
    analog = np.zeros(n_drv, dtype=np.int64)
    for d, driver in enumerate(run.drivers):
        if isinstance(driver, SpoolDriver):
            analog[d], n_paths[d], edges[d, 0] = 1 if driver.centred else 2, 1, driver.edges[0]
            continue
        positions = list(driver.valve.positions)
        n_paths[d] = len(driver.paths)
        edges[d, :len(driver.edges)] = driver.edges
        for j, position in enumerate(positions):
            pos_tau[d, j] = driver.valve.switching_time_to(position)
            for k, path in enumerate(driver.paths):
                pos_open[d, j, k] = 1.0 if path in driver.valve.positions[position] else 0.0
        for code, position in driver.codes.items():
            code_pos[d, code + 1] = positions.index(position)
        initial[d] = positions.index(driver.initial)
    return edges, n_paths, pos_open, pos_tau, code_pos, initial, analog


def _track_tables(track: OpeningTrack) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The track's breakpoints as fixed-size rows, with room for the switches to come."""
    width = max(len(bp) for bp in track.bp) + _TRACK_ROOM
    bp_t = np.zeros((len(track.bp), width))
    bp_v = np.zeros((len(track.bp), width))
    bp_n = np.array([len(bp) for bp in track.bp], dtype=np.int64)
    for e, bp in enumerate(track.bp):
        for k, (t, value) in enumerate(bp):
            bp_t[e, k], bp_v[e, k] = t, value
    return bp_t, bp_v, bp_n


def _replay_commands(run: ControlledRun, commands: np.ndarray) -> None:
    """Write the compiled loop's valve switches into the drivers' logs, as the reference
    loop leaves them."""
    names = [list(driver.valve.positions) if isinstance(driver, ValveDriver) else []
             for driver in run.drivers]
    for t, d, position in commands.tolist():
        driver = run.drivers[int(d)]
        assert isinstance(driver, ValveDriver), "a proportional valve logs no switches"
        name = names[int(d)][int(position)]
        driver.log.append((t, name))
        driver.switches += 1
        driver.position = name
