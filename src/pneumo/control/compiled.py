"""The compiled closed loop, from Python: the controller's step compiled with numba, the
loop's settings packed into arrays, the results unpacked into the reference loop's.

:func:`run_compiled` runs what :meth:`pneumo.control.loop.ControlledRun.run` runs, scan
for scan, in compiled calls of a slice of the scans each (:mod:`pneumo.control.scan`),
between which a signal is handled; the slices join into exactly the one call's run.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from pneumo.circuit.layout import Inputs, PlantArrays
from pneumo.control import scan as sc
from pneumo.control.actuation import switch_count
from pneumo.control.interface import N_OUTPUTS, with_helpers
from pneumo.control.loop import ControlledRun, SampleLog, scan_count, track_full_reason
from pneumo.control.loop_core import Drivers, DriverState, log_rows, new_driver_state
from pneumo.control.noise import new_state
from pneumo.control.track import track_segments
from pneumo.errors import InputError, SolverError
from pneumo.solvers import rodas
from pneumo.solvers.base import RawSolution, failure_state

#: the scans of a first slice of the compiled loop (the examples' runs of a few seconds
#: at 1 ms take 0.2 to 0.5 s in all); later slices take about 0.2 s each
#: (:func:`pneumo.solvers.fast.next_slice`)
FIRST_SLICE_SCANS = 500

_STEPS: dict[int, tuple[Callable[..., None], Any]] = {}

_REASONS = {
    **rodas.FAILURES,
    sc.TRACK_FULL: track_full_reason(),
}


def compiled_step(step: Callable[..., None]) -> Any:
    """``step`` compiled by numba for the loop's step signature (cached on disk).

    The helpers it may call (:func:`pneumo.control.interface.step_helper`: its module's
    functions and the shared blocks) are compiled with it: the copy compiled sees them
    as numba functions.  Integer constants and named tuples of integers (the slots) are
    frozen in as literals.
    """
    # the step itself is kept with its compiled copy, so that its id is not reused by a
    # later function (a wrapper built and dropped) while the entry stands
    key = id(step)
    if key not in _STEPS or _STEPS[key][0] is not step:
        import numba

        from pneumo.solvers.fast import cache_dir
        from pneumo.solvers.signatures import STEP

        options: dict[str, Any] = {"cache": True, "error_model": "numpy"}
        config: Any = numba.config
        previous = config.CACHE_DIR
        config.CACHE_DIR = str(cache_dir() / "controllers")
        try:
            clone = with_helpers(step, numba.njit(**options))
            _STEPS[key] = (step, numba.njit(STEP, **options)(clone))
        except numba.core.errors.NumbaError as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise InputError("control.controller", step.__qualname__,
                             f"a step numba can compile ({first}); or run the Python loop "
                             "(--loop python)") from None
        finally:
            config.CACHE_DIR = previous
    return _STEPS[key][1]


@dataclass(frozen=True)
class LoopSettings:
    """The compiled loop's settings by name: its floats (times [s], the tolerance) and
    its integers (counts, switches, slots), with what one slice of the scans hands on to
    the next (see :data:`pneumo.control.scan.LoopI`), packed into the two arrays the compiled loop
    reads by :data:`pneumo.control.scan.LF` and :data:`pneumo.control.scan.LI`."""

    t_end: float
    scan: float
    rtol: float
    h_max: float
    delay: float
    min_on: float
    pwm_period: float
    pwm_resolution: float
    h_next: float
    t_record: float
    scans: int
    max_steps: int
    n_dyn: int
    pwm: int
    duty_slot: int
    outputs: int
    first_scan: int
    last_scan: int
    left: int

    def packed(self) -> tuple[np.ndarray, np.ndarray]:
        """The float and the integer settings as arrays, in the compiled loop's order."""
        cf = np.array([float(getattr(self, name)) for name in sc.LoopF._fields])
        ci = np.array([int(getattr(self, name)) for name in sc.LoopI._fields], dtype=np.int64)
        return cf, ci


def run_compiled(run: ControlledRun, rtol: float, max_step: float, max_steps: int
                 ) -> tuple[RawSolution, tuple[np.ndarray, ...], np.ndarray, SampleLog]:
    """Run ``run``'s closed loop compiled whole: the joined solution, its signals, the load
    force at every record and the sample log, as the reference loop gives them."""
    from pneumo.solvers.fast import call_compiled, compiled, next_slice

    net, s = run.net, run.settings
    scans = scan_count(net.t_end, s.scan)
    act = run.actuation()
    settings = LoopSettings(
        t_end=net.t_end, scan=s.scan, rtol=rtol, h_max=max_step, delay=act.delay,
        min_on=act.min_on, pwm_period=act.pwm_period, pwm_resolution=act.pwm_resolution,
        scans=scans, max_steps=max_steps, n_dyn=net.n_dyn, pwm=act.pwm,
        duty_slot=act.duty_slot, outputs=N_OUTPUTS, h_next=0.0, t_record=0.0, first_scan=0,
        last_scan=0, left=max_steps)
    cf, ci = settings.packed()
    sp_t, sp_v = run.setpoint_arrays()
    dist_t, dist_v, dist_body = run.disturbance_arrays()
    track = run.track()
    bp_t, bp_v, bp_n = (a.copy() for a in track)
    sensors, D = run.sensors, run.table
    st = new_driver_state(D, log_rows(scans, len(run.drivers)))
    plant = dict(zip(PlantArrays._fields, net.plant_arrays(), strict=True))
    arguments = sc.flat_arguments({
        "y": net.y0.copy(), "atol": rtol * net.scale, "cf": cf, "ci": ci,
        "noise": new_state(s.seed), "params": run.params.astype(float),
        "mode": np.zeros(plant["piston_i"].shape[0], dtype=np.int64),
        "state": np.zeros(len(run.spec.states)), "outputs": np.zeros(N_OUTPUTS),
        "sensor_i": sensors.i, "sensor_f": sensors.f,
        "history": np.zeros((sensors.depth, sensors.i.shape[0])), "sources": run.sources,
        "sp_t": sp_t, "sp_v": sp_v, "dist_t": dist_t, "dist_v": dist_v,
        "dist_body": dist_body, "force0": net.force,
        **dict(zip(Drivers._fields, D, strict=True)),
        **{f"state_{name}": value for name, value in zip(DriverState._fields, st,
                                                          strict=True)},
        "bp_t": bp_t, "bp_v": bp_v, "bp_n": bp_n, **plant})
    loop = compiled("closed_loop", sc.closed_loop_flat, sc.SIGNATURE)
    step = compiled_step(run.spec.step)
    pieces = []
    started = time.perf_counter()
    k = 0
    while True:
        # a slice of the scans at a time, so that a signal is handled between slices
        # (call_compiled); what the arguments carry over makes them one run
        ci[sc.LI.first_scan] = k
        ci[sc.LI.last_scan] = k = min(scans, k + (FIRST_SLICE_SCANS if k == 0 else next_slice(
            k, time.perf_counter() - started)))
        pieces.append(call_compiled(loop, step, *arguments))
        if pieces[-1][0] != rodas.OK or k >= scans:
            break
    out = pieces[0] if len(pieces) == 1 else _joined(pieces)
    status, t_stop, y_stop, t, y, mode, events = out[:7]
    signals, forces, (log_t, log_in, log_out, commands, stats) = out[7:16], out[16], out[17:]
    if status != rodas.OK:
        u = Inputs(*track_segments(*track, 0.0, net.t_end), net.force)
        # every scan may take the steps its predecessors left: running out is the budget's
        budget = (f"the run used its whole budget of simulation.max_steps = {max_steps} "
                  "steps (over all its scans)")
        reason = budget if status in (sc.BUDGET, rodas.MAX_STEPS) else _REASONS.get(
            int(status), f"status {status}")
        raise SolverError(reason, float(t_stop), failure_state(net, u, y_stop))
    raw = RawSolution(t=t, y=y, mode=mode, events=events, stats={
        "accepted": int(stats[rodas.ST_ACCEPTED]), "rejected": int(stats[rodas.ST_REJECTED]),
        "rhs_evaluations": int(stats[rodas.ST_RHS]),
        "jacobians": int(stats[rodas.ST_JACOBIANS])})
    log = SampleLog(log_t, log_in, log_out, switch_count(commands), commands)
    return raw, tuple(signals), forces, log


def _joined(pieces: list[tuple[Any, ...]]) -> tuple[Any, ...]:
    """The outputs of the slices of one closed loop as one call's: where the last stopped,
    the records and sample logs of all joined, the command log of the last (the driver
    state's log is the run's so far), the counters summed.

    A slice after the first starts with the last record of the one before (see
    :func:`pneumo.control.scan.closed_loop`): that row of its records is dropped.
    """
    last = pieces[-1]
    joined = []
    for j in range(3, 20):
        lead = 0 if j == 6 or j >= 17 else 1  # events and sample logs are not records
        joined.append(np.concatenate([pieces[0][j]] + [piece[j][lead:] for piece in pieces[1:]]))
    return (*last[:3], *joined, last[20], sum(piece[21] for piece in pieces))
