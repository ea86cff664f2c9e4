"""How a scenario's closed loop runs: compiled whole (:mod:`pneumo.control.compiled`) or
scan by scan in Python (:meth:`pneumo.control.loop.ControlledRun.run`, the reference),
with the same result either way."""

from __future__ import annotations

import numpy as np

from pneumo.control.compiled import run_compiled
from pneumo.control.loop import ControlledRun, SampleLog
from pneumo.errors import InputError
from pneumo.solvers.base import RawSolution, Solver
from pneumo.solvers.pieces import joined, joined_forces

#: the two ways the closed loop runs
LOOPS = ("compiled", "python")


def choose_loop(run: ControlledRun, solver: str, loop: str | None) -> str:
    """The loop that runs: ``"compiled"`` (the default where it can) or ``"python"`` (the
    reference; also the only one for single precision and the reference solver)."""
    can_compile = solver == "fast" and run.settings.precision == "double"
    if loop is None:
        return "compiled" if can_compile else "python"
    if loop not in LOOPS:
        raise InputError("loop", loop, "compiled or python")
    if loop == "compiled" and not can_compile:
        why = ("single precision runs in Python (as float32, like the Arduino)"
               if run.settings.precision == "single" else
               f"the {solver} solver runs scan by scan in Python")
        raise InputError("loop", loop, f"python here: {why}")
    return loop


def run_closed_loop(run: ControlledRun, solver: Solver, rtol: float, max_step: float,
                    max_steps: int, loop: str
                    ) -> tuple[RawSolution, tuple[np.ndarray, ...], np.ndarray, SampleLog]:
    """Run the closed loop, compiled or in Python: the joined solution, its signals, the
    load force on every piston at every record [N] and the sample log."""
    if loop == "compiled":
        return run_compiled(run, rtol, max_step, max_steps)
    pieces, log = run.run(solver, rtol, max_step, max_steps)
    raw, signals = joined([(raw, solver.signals(run.net, u, raw)) for u, raw in pieces])
    return raw, signals, joined_forces(pieces), log
