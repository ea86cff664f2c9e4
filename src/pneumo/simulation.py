"""The Python API: load a scenario, run it, get a result.

>>> import pneumo
>>> sim = pneumo.load("S1")
>>> result = sim.run()
>>> round(result.metrics()["x_final"], 3)
0.4
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pneumo.budget import Budgeted, check_before
from pneumo.circuit.assembly import assemble
from pneumo.circuit.network import Network
from pneumo.components.valves import Valve
from pneumo.control.actuation import valve_commands
from pneumo.control.closed_loop import choose_loop, run_closed_loop
from pneumo.control.loop import ControlledRun
from pneumo.control.signals import add_control_signals
from pneumo.errors import InputError
from pneumo.io.scenario import Scenario, load_scenario
from pneumo.params.quantities import RTOL_RANGE
from pneumo.plant.recording import record
from pneumo.plant.reversal import run_with_reversals
from pneumo.results.result import Command, Result
from pneumo.solvers import get_solver
from pneumo.solvers.base import Solver
from pneumo.solvers.pieces import joined

if TYPE_CHECKING:
    from pneumo.plant.stepping import Plant


def _preset_folder() -> Traversable:
    # a data folder of the package, not a subpackage: importing it as ``pneumo.presets``
    # would shadow the ``pneumo.presets()`` function
    return resources.files("pneumo").joinpath("presets")


def presets() -> dict[str, str]:
    """Built-in scenarios: name to description."""
    out = {}
    for entry in sorted(_preset_folder().iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            import tomllib

            doc = tomllib.loads(entry.read_text())
            out[entry.name.removesuffix(".toml")] = doc.get("scenario", {}).get("description", "")
    return dict(sorted(out.items(), key=lambda kv: _natural(kv[0])))


def _natural(name: str) -> tuple[Any, ...]:
    digits = "".join(ch for ch in name if ch.isdigit())
    return (name.rstrip("0123456789"), int(digits) if digits else 0, name)


def preset_path(name: str) -> Path:
    """File of a built-in scenario."""
    entry = _preset_folder().joinpath(f"{name}.toml")
    if not entry.is_file():
        raise InputError("scenario", name, "a scenario file or a built-in scenario: "
                         + ", ".join(presets()))
    return Path(str(entry))


def load(path: str | Path, overrides: Iterable[str] = ()) -> Simulation:
    """Load a scenario file, or a built-in scenario by name (``"S1"``), as a :class:`Simulation`.

    ``overrides`` are ``KEY=VALUE`` strings as for ``--set``.
    """
    return Simulation(load_scenario(resolve(path), overrides, source=str(path)))


def is_name(target: str | Path) -> bool:
    """Whether ``target`` names a built-in scenario rather than a file.

    A path is a path when it has a suffix or a folder part; anything else is a
    name, whatever files the current folder holds (so ``pneumo run paper`` is
    the built-in ``paper`` even beside a folder called ``paper``).

    >>> is_name("paper"), is_name("paper.toml"), is_name("./paper"), is_name("a/b")
    (True, False, False, False)
    """
    if isinstance(target, Path):
        return False
    text = str(target)
    return bool(text) and Path(text).suffix == "" and "/" not in text and os.sep not in text \
        and (os.altsep is None or os.altsep not in text)


def resolve(target: str | Path) -> Path:
    """The file of ``target``: a built-in scenario's for a name, else the path itself."""
    if is_name(target):
        name = str(target)
        if not _preset_folder().joinpath(f"{name}.toml").is_file() and Path(name).exists():
            raise InputError("scenario", name, f"the name of a built-in scenario "
                             f"({', '.join(presets())}); for the file or folder '{name}' "
                             f"here, write './{name}'")
        return preset_path(name)
    return Path(target)


def load_preset(name: str, overrides: Iterable[str] = ()) -> Simulation:
    """Load a built-in scenario by name."""
    return load(preset_path(name), overrides)


class Simulation:
    """A scenario assembled once into a network, ready to run any number of times."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.network: Network = assemble(scenario)
        self.control = (ControlledRun(scenario.components, scenario.schedule, self.network,
                                      scenario.control)
                        if scenario.control is not None else None)

    @property
    def name(self) -> str:
        """Scenario name."""
        return self.scenario.info.name

    def check(self, rtol: float | None = None) -> float:
        """Refuse a run that cannot be done within its bounds (:mod:`pneumo.budget`), before
        it starts; returns the largest step it would use [s]."""
        settings = self.scenario.simulation
        rtol = rtol if rtol is not None else settings.rtol
        if not RTOL_RANGE[0] <= rtol <= RTOL_RANGE[1]:
            raise InputError("rtol", rtol, f"a relative tolerance from {RTOL_RANGE[0]:g} to "
                             f"{RTOL_RANGE[1]:g}")
        max_step = settings.max_step or settings.t_end / 100.0
        scan = self.control.settings.scan if self.control is not None else None
        check_before(self.scenario, scan, max_step)
        return max_step

    def run(self, solver: str | None = None, rtol: float | None = None,
            loop: str | None = None) -> Result:
        """Integrate the scenario and return its :class:`~pneumo.results.result.Result`.

        ``loop`` chooses how a ``[control]`` loop runs: ``"compiled"`` (the default
        where it can: sensors, controller, actuators and plant in one compiled call) or
        ``"python"`` (scan by scan, the reference); both give the same commands.
        """
        settings = self.scenario.simulation
        solver_name = solver or settings.solver
        rtol = rtol if rtol is not None else settings.rtol
        max_step = self.check(rtol)
        started = time.perf_counter()
        chosen: Solver = Budgeted(get_solver(solver_name), settings.max_steps)
        if self.control is not None:
            kind = choose_loop(self.control, solver_name, loop)
            return self._run_controlled(chosen, rtol, max_step, started, kind)
        valves = {n: c for n, c in self.scenario.components.items() if isinstance(c, Valve)}
        pieces, schedules = run_with_reversals(self.network, self.scenario.schedule, valves,
                                               chosen, rtol, max_step, settings.max_steps)
        elapsed = time.perf_counter() - started
        raw, signals = joined([(raw, chosen.signals(self.network, u, raw))
                               for u, raw in pieces])
        return record(self.scenario, self.network, raw, signals, schedules, chosen.name,
                      elapsed)

    def plant(self, follow_schedule: bool = True, solver: str | None = None) -> Plant:
        """The scenario's plant as a system with inputs, to step from outside (see
        :class:`pneumo.plant.stepping.Plant`)."""
        from pneumo.plant.stepping import Plant

        return Plant(self.scenario, self.network, follow_schedule=follow_schedule,
                     solver=solver)

    def _run_controlled(self, solver: Solver, rtol: float, max_step: float,
                        started: float, loop: str) -> Result:
        control = self.control
        assert control is not None
        raw, signals, forces, log = run_closed_loop(
            control, solver, rtol, max_step, self.scenario.simulation.max_steps, loop)
        elapsed = time.perf_counter() - started
        controlled = {d.name for d in control.drivers}
        schedules = {n: s for n, s in self.scenario.schedule.items() if n not in controlled}
        result = record(self.scenario, self.network, raw, signals, schedules, solver.name,
                        elapsed, F_load=forces)
        # a proportional valve's commands are its command channel's input (a signal)
        commands = [Command(t, valve, position)
                    for t, valve, position in valve_commands(control.drivers, log.commands)]
        add_control_signals(result, log, control.spec.name, control.spec.setpoint, commands,
                            control.stroke)
        result.info["loop"] = loop
        return result

