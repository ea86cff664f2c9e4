"""The Python API: load a scenario, run it, get a result.

>>> import pneumo
>>> sim = pneumo.load("S1")
>>> result = sim.run()
>>> round(result.metrics()["x_final"], 3)
0.4
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import numpy as np

from pneumo.circuit.assembly import assemble
from pneumo.circuit.network import (
    CF_MASS,
    CF_STROKE,
    CHAMBER,
    CI_AUX,
    CI_STATE,
    NF_SIDE,
    NI_AUX,
    NI_CYL,
    NI_KIND,
    NI_STATE,
    RESERVOIR,
    Network,
)
from pneumo.components.sources import Source, Tank
from pneumo.errors import InputError
from pneumo.io.scenario import Scenario, load_scenario
from pneumo.params.quantities import RTOL_RANGE
from pneumo.results.result import Event, Result, Signal
from pneumo.solvers.base import RawSolution, Solver
from pneumo.solvers.kernel import (
    EV_PRIMARY,
    EV_STOP,
    EVL_CYL,
    EVL_KIND,
    EVL_LOST,
    EVL_NEW,
    EVL_OLD,
    EVL_T,
    friction_and_stop,
)

_EVENT_KINDS = {EV_PRIMARY: "motion", EV_STOP: "end_stop"}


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
    p = Path(path)
    if not p.exists() and p.suffix == "" and "/" not in str(path):
        p = preset_path(str(path))
    return Simulation(load_scenario(p, overrides, source=str(path)))


def load_preset(name: str, overrides: Iterable[str] = ()) -> Simulation:
    """Load a built-in scenario by name."""
    return load(preset_path(name), overrides)


def get_solver(name: str) -> Solver:
    """The solver called ``name``: ``fast`` (default) or ``reference``."""
    if name == "fast":
        from pneumo.solvers.fast import FastSolver

        return FastSolver()
    if name == "reference":
        from pneumo.solvers.reference import ReferenceSolver

        return ReferenceSolver()
    raise InputError("simulation.solver", name, "fast or reference")


class Simulation:
    """A scenario assembled once into a network, ready to run any number of times."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.network: Network = assemble(scenario)

    @property
    def name(self) -> str:
        """Scenario name."""
        return self.scenario.info.name

    def run(self, solver: str | None = None, rtol: float | None = None) -> Result:
        """Integrate the scenario and return its :class:`~pneumo.results.result.Result`."""
        settings = self.scenario.simulation
        solver_name = solver or settings.solver
        rtol = rtol if rtol is not None else settings.rtol
        if not RTOL_RANGE[0] <= rtol <= RTOL_RANGE[1]:
            raise InputError("rtol", rtol, f"a relative tolerance from {RTOL_RANGE[0]:g} to "
                             f"{RTOL_RANGE[1]:g}")
        max_step = settings.max_step or settings.t_end / 100.0
        started = time.perf_counter()
        chosen = get_solver(solver_name)
        raw = chosen.solve(self.network, rtol, max_step, settings.max_steps)
        elapsed = time.perf_counter() - started
        return _result(self, raw, chosen, elapsed)


def _result(sim: Simulation, raw: RawSolution, solver: Solver, elapsed: float) -> Result:
    net = sim.network
    P, T, V, Q, F, A, OPEN = solver.signals(net, raw)
    sig: dict[str, Signal] = {}

    def add(name: str, unit: str, values: np.ndarray, text: str) -> None:
        sig[name] = Signal(name, unit, np.ascontiguousarray(values), text)

    roles: dict[str, str] = {}
    for c, cname in enumerate(net.cyl_names):
        sx = int(net.cyl_i[c, CI_STATE])
        add(f"{cname}.x", "m", raw.y[:, sx], "piston position (0 = retracted)")
        add(f"{cname}.v", "m/s", raw.y[:, sx + 1], "piston velocity")
        add(f"{cname}.a", "m/s^2", A[:, c], "piston acceleration")
        add(f"{cname}.F_drive", "N", F[:, c], "pressure and load force except friction")
        F_fr, F_stop = friction_and_stop(raw.y[:, sx], raw.mode[:, c], F[:, c], A[:, c],
                                         float(net.cyl_f[c, CF_MASS]),
                                         float(net.cyl_f[c, CF_STROKE]))
        add(f"{cname}.F_friction", "N", F_fr, "friction force, positive against extension")
        add(f"{cname}.F_stop", "N", F_stop, "end-stop reaction, positive against extension")
        add(f"{cname}.mode", "-", raw.mode[:, c].astype(float),
            "0 at rest, +1 extending, -1 retracting")
        aux = int(net.cyl_i[c, CI_AUX])
        add(f"{cname}.W_friction", "J", raw.y[:, aux], "work dissipated by friction")
        add(f"{cname}.W_load", "J", raw.y[:, aux + 1],
            "work against the external force and the atmosphere on the rod")
        if c == 0:
            roles.update(actuator=cname, x=f"{cname}.x", v=f"{cname}.v", a=f"{cname}.a",
                         mode=f"{cname}.mode")
    components = sim.scenario.components
    tank_names = [n for n, comp in components.items() if isinstance(comp, Tank)]
    source_names = {n for n, comp in components.items() if isinstance(comp, Source)}
    air = np.zeros(raw.t.size)
    has_source = False
    for i, nname in enumerate(net.node_names):
        kind = int(net.node_i[i, NI_KIND])
        aux = int(net.node_i[i, NI_AUX])
        if kind == RESERVOIR:
            add(f"{nname}.m_delivered", "kg", raw.y[:, aux], "air mass delivered into the circuit")
            add(f"{nname}.H_delivered", "J", raw.y[:, aux + 1], "enthalpy delivered")
            if nname in source_names:
                air += raw.y[:, aux]
                has_source = True
            continue
        s = int(net.node_i[i, NI_STATE])
        add(f"{nname}.p", "Pa", P[:, i], "absolute pressure")
        add(f"{nname}.T", "K", T[:, i], "gas temperature")
        add(f"{nname}.m", "kg", raw.y[:, s], "gas mass")
        add(f"{nname}.V", "m^3", V[:, i], "volume")
        add(f"{nname}.U", "J", raw.y[:, s + 1], "internal energy")
        add(f"{nname}.Q_in", "J", raw.y[:, aux], "heat received from the wall")
        add(f"{nname}.W_out", "J", raw.y[:, aux + 1], "work done by the gas (p dV)")
        if kind == CHAMBER and int(net.node_i[i, NI_CYL]) == 0:
            side = "A" if net.node_f[i, NF_SIDE] > 0 else "B"
            roles[f"p{side}"] = f"{nname}.p"
            roles[f"T{side}"] = f"{nname}.T"
        if tank_names and nname == tank_names[0]:
            roles.update(p_tank=f"{nname}.p", T_tank=f"{nname}.T")
    for e, ename in enumerate(net.edge_names):
        add(f"{ename}.qm", "kg/s", Q[:, e], "mass flow from its first to its second port")
        add(f"{ename}.opening", "-", OPEN[:, e], "opening, 0 closed to 1 open")
    if has_source:
        add("air.consumed", "kg", air, "air delivered by the sources")
        roles["air_kg"] = "air.consumed"
    events = [
        Event(float(r[EVL_T]), net.cyl_names[int(r[EVL_CYL])], _EVENT_KINDS[int(r[EVL_KIND])],
              int(r[EVL_OLD]), int(r[EVL_NEW]), float(r[EVL_LOST]))
        for r in raw.events
    ]
    info = {"scenario": sim.name, "solver": solver.name, "elapsed_s": elapsed, **raw.stats}
    return Result(t=np.ascontiguousarray(raw.t), signals=sig, events=events, roles=roles,
                  info=info)
