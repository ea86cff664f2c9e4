"""The bounded work of one run: checked before it starts where it can be, counted while it runs.

A run's work is known, or bounded, before any integration:

* the steps: ``simulation.max_steps`` (at most :data:`MAX_STEPS`) bounds the
  steps of the *whole* run, summed over every piece a reversal or a controller
  scan starts, so the records (and the memory) are bounded too; a largest step
  ``max_step`` so small that ``t_end / max_step`` exceeds it is refused at once;
* the controller scans: ``t_end / control.scan``, at most :data:`MAX_SCANS`
  (each scan keeps its piece of the solution: about 8 kB).

A study's work is known before its first run too: the designs of a sweep (the
product of the axes' counts, or the samples), the runs of an optimisation
(population times generations), of a sensitivity analysis (the samples SALib
draws) and of a tuning (its budget, and the conditions each set of gains runs
over).  :func:`check_designs` holds each to at most ``max_designs``
(:data:`MAX_DESIGNS` unless ``--max-designs`` says otherwise) before anything
is built, so that no list of a hundred million designs is ever made.

A request beyond a bound is an :class:`~pneumo.errors.InputError` before the
run; a run that reaches its step budget stops with a
:class:`~pneumo.errors.SolverError` saying when.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from pneumo.errors import InputError, SolverError

if TYPE_CHECKING:  # the study commands read the limits here without importing the solvers
    import numpy as np

    from pneumo.circuit.layout import Inputs
    from pneumo.circuit.network import Network
    from pneumo.solvers.base import RawSolution, Solver

#: the most controller scans a run may take (``t_end / control.scan``)
MAX_SCANS = 100_000
#: the most designs (runs) a study may make unless ``--max-designs`` allows more
MAX_DESIGNS = 1_000_000


def check_designs(count: int, option: str, value: object, what: str,
                  max_designs: int = MAX_DESIGNS, fewer: str = "") -> None:
    """Refuse a study of more than ``max_designs`` designs, before any is built.

    Parameters
    ----------
    count : int
        The designs (or runs) the study would make.
    option : str
        The option that asks for them (``--vary``, ``--popsize``), for the message.
    value : object
        That option's value as given.
    what : str
        How ``count`` is made, e.g. ``"the grid of the --vary values, 8 x 5"``.
    max_designs : int
        The limit (``--max-designs``).
    fewer : str
        What to lower instead, e.g. ``"--popsize or --maxiter"``.

    >>> check_designs(1000, "--lhs", 1000, "the samples")
    >>> check_designs(10**8, "--lhs", 10**8, "the samples", max_designs=10)
    Traceback (most recent call last):
    ...
    pneumo.errors.InputError: --lhs = 100000000: at most --max-designs = 10 designs per \
study, and this asks for 100000000 (the samples): ask for fewer, or raise --max-designs
    """
    if count > max_designs:
        lower = f"lower {fewer}" if fewer else "ask for fewer"
        raise InputError(option, value, f"at most --max-designs = {max_designs} designs per "
                         f"study, and this asks for {count} ({what}): {lower}, or raise "
                         "--max-designs")


def check_before(scenario: Any, scan: float | None, max_step: float) -> None:
    """Refuse a run whose known work exceeds its bounds (see the module).

    Parameters
    ----------
    scenario : Scenario
        The validated scenario (its ``simulation`` settings and sources).
    scan : float or None
        The controller's scan period [s], None without a controller.
    max_step : float
        The largest step the run uses [s].
    """
    sim = scenario.simulation
    written = scenario.document.get("simulation", {})
    if scan is not None:
        if sim.t_end < scan:  # no scan at all: nothing would be recorded
            raise InputError("simulation.t_end", written.get("t_end", sim.t_end),
                             f"at least one controller scan (control.scan = {scan:g} s)",
                             scenario.source_of("simulation.t_end"))
        scans = math.floor(sim.t_end / scan + 1e-9)
        if scans > MAX_SCANS:
            raise InputError("simulation.t_end", written.get("t_end", sim.t_end),
                             f"at most {MAX_SCANS} controller scans per run, and "
                             f"t_end / control.scan is {scans:g}: shorten simulation.t_end "
                             "or lengthen control.scan", scenario.source_of("simulation.t_end"))
        max_step = min(max_step, scan)
    least = math.ceil(sim.t_end / max_step - 1e-9)
    if least > sim.max_steps:
        raise InputError("simulation.max_step", written.get("max_step", max_step),
                         f"a largest step that lets the run finish within simulation.max_steps "
                         f"= {sim.max_steps}: t_end / max_step is {least:g} steps",
                         scenario.source_of("simulation.max_step"))


class Budgeted:
    """A solver whose pieces share one budget of steps.

    Every call of :meth:`solve` may take at most the steps left; the records it
    returns are counted against the budget.
    """

    def __init__(self, solver: Solver, max_steps: int):
        self.solver = solver
        self.name = solver.name
        self.max_steps = max_steps
        self.left = max_steps

    def solve(self, net: Network, u: Inputs, y0: np.ndarray, mode0: np.ndarray, t0: float,
              t_end: float, rtol: float, max_step: float, max_steps: int = 2_000_000,
              h0: float = 0.0, fresh: bool = True, land: bool = True) -> RawSolution:
        """Integrate with at most the steps left (and at most ``max_steps``)."""
        from pneumo.solvers.base import failure_state

        if self.left <= 0:
            raise SolverError(f"the run used its whole budget of simulation.max_steps = "
                              f"{self.max_steps} steps", float(t0), failure_state(net, u, y0))
        limit = min(max_steps, self.left)
        try:
            raw = self.solver.solve(net, u, y0, mode0, t0, t_end, rtol, max_step, limit,
                                    h0=h0, fresh=fresh, land=land)
        except SolverError as exc:
            if limit == self.left < self.max_steps and "maximum number of steps" in str(exc):
                # not this piece's fault: the pieces before it used the rest of the budget
                raise SolverError(f"the run used its whole budget of simulation.max_steps = "
                                  f"{self.max_steps} steps (over all its pieces)", exc.t,
                                  exc.state) from None
            raise
        self.left -= max(1, len(raw.t) - 1)
        return raw

    def signals(self, net: Network, u: Inputs, raw: RawSolution) -> tuple[np.ndarray, ...]:
        """Derived signals, by the wrapped solver."""
        return self.solver.signals(net, u, raw)
