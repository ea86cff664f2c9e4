"""What the animation and the page show of a run: cylinder geometry, motion, pressures, valve.

:func:`teaching_data` picks, from a result and the scenario it came from, the
cylinder that the result's roles name, its chamber pressures and the valve
commanded by the schedule; :meth:`TeachingData.to_json` is what the web page
receives.  Pressures stay absolute [Pa] here; the views show bar abs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pneumo.errors import InputError
from pneumo.results.result import Result
from pneumo.schematic.live import LiveSchematic
from pneumo.simulation import Simulation


@dataclass(frozen=True)
class ValveView:
    """One directional valve: its positions and how far it is in each over time.

    Attributes
    ----------
    name : str
        Component name, e.g. ``valve``.
    type_name : str
        Component type, e.g. ``valve_5_2``.
    positions : list of str
        Position names in the catalogue's order.
    activation : ndarray
        Shape ``(len(positions), len(t))``: 1 where every path of the valve is as
        that position wants it, 0 where every one is the opposite [-].
    """

    name: str
    type_name: str
    positions: list[str]
    activation: np.ndarray


@dataclass(frozen=True)
class TeachingData:
    """The signals of one run that the cut-away and the scopes show (SI units).

    Attributes
    ----------
    t : ndarray
        Time [s].
    x : ndarray
        Piston position, 0 = retracted [m].
    pA, pB : ndarray
        Absolute pressure of the cap-end and rod-end chambers [Pa]; ``pB`` is the
        ambient pressure for a single-acting cylinder.
    stroke, bore, rod : float
        Cylinder geometry [m].
    cushions : tuple of float
        Length of the air cushion at the cap end and at the rod end, 0 for none [m].
    valve : ValveView or None
        The valve the schedule commands, if any.
    extra : dict
        Other scope signals by name (regulator outlet pressure [Pa], ...).
    """

    name: str
    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    pA: np.ndarray
    pB: np.ndarray
    stroke: float
    bore: float
    rod: float
    mass: float
    valve: ValveView | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    #: the circuit diagram moving with the run (valves, pistons, line pressures, flows)
    schematic: LiveSchematic | None = None
    #: the pressure colour scale [Pa abs], the same for every run of the scenario
    p_range: tuple[float, float] = (1e5, 8e5)
    #: cushion lengths at the cap end (A) and the rod end (B), 0 for none [m]
    cushions: tuple[float, float] = (0.0, 0.0)

    @property
    def t_end(self) -> float:
        """Last time of the run [s]."""
        return float(self.t[-1])

    def to_json(self) -> dict[str, Any]:
        """Plain lists and floats for the web page (pressures in Pa, lengths in m)."""
        out: dict[str, Any] = {
            "name": self.name,
            "t": self.t.tolist(), "x": self.x.tolist(), "v": self.v.tolist(),
            "pA": self.pA.tolist(), "pB": self.pB.tolist(),
            "geometry": {"stroke": self.stroke, "bore": self.bore, "rod": self.rod,
                         "mass": self.mass, "cushion_A": self.cushions[0],
                         "cushion_B": self.cushions[1]},
            "extra": {k: v.tolist() for k, v in self.extra.items()},
            "valve": None,
            "p_range": [self.p_range[0], self.p_range[1]],
            "schematic": None,
        }
        if self.schematic is not None:
            from pneumo.schematic import to_svg

            out["schematic"] = {"svg": to_svg(self.schematic.diagram, standalone=False, live=True),
                                **self.schematic.to_json()}
        if self.valve is not None:
            out["valve"] = {"name": self.valve.name, "type": self.valve.type_name,
                            "positions": self.valve.positions,
                            "activation": np.round(self.valve.activation, 4).tolist()}
        return out


def _valve_view(sim: Simulation, result: Result) -> ValveView | None:
    names = [c.valve for c in result.commands]
    for name in dict.fromkeys(names):
        comp = sim.scenario.components.get(name)
        positions = getattr(comp, "positions", None)
        if comp is None or not isinstance(positions, dict):
            continue
        paths = sorted({p for open_paths in positions.values() for p in open_paths})
        openings = {p: result[f"{name}.{p}.opening"] for p in paths
                    if f"{name}.{p}.opening" in result.signals}
        if not openings:
            continue
        rows = []
        for open_paths in positions.values():
            score = [o if p in open_paths else 1.0 - o for p, o in openings.items()]
            rows.append(np.mean(score, axis=0))
        return ValveView(name, comp.type_name, list(positions), np.asarray(rows))
    return None


def teaching_data(sim: Simulation, result: Result,
                  p_range: tuple[float, float] | None = None) -> TeachingData:
    """The cut-away's and the scopes' signals of ``result`` (a run of ``sim``), with the
    live circuit diagram; ``p_range`` [Pa abs] overrides the scenario's colour scale
    (:func:`pneumo.schematic.live.pressure_range`).

    Raises
    ------
    InputError
        When the scenario has no cylinder to animate (a tank blow-down, say).
    """
    actuator = result.roles.get("actuator")
    if actuator is None or "x" not in result.roles:
        raise InputError("", None, "this scenario has no cylinder to animate",
                         sim.scenario.source)
    params = sim.scenario.components[actuator].params
    bore = float(params.bore)
    stroke = float(params.stroke)
    rod = float(getattr(params, "rod", 0.45 * bore))
    cushions = tuple(float(c.length) if c is not None else 0.0
                     for c in (getattr(params, f"cushion_{side}", None) for side in "AB"))
    mass = 0.0
    comps = sim.scenario.components
    for conn in sim.scenario.connections:  # the load on this cylinder's rod
        if f"{actuator}.rod" in conn:
            for end in conn:
                comp = comps.get(end.partition(".")[0])
                if comp is not None and comp.type_name == "load":
                    mass = float(comp.params.mass)
    p_amb = np.full_like(result.t, sim.scenario.ambient.p)
    pA = result.role("pA")
    pB = result.role("pB")
    from pneumo.schematic import diagram_of
    from pneumo.schematic.live import live_schematic, pressure_range

    p_range = p_range or pressure_range(sim.scenario)
    live = live_schematic(sim.scenario, result, diagram_of(sim), p_range)
    extra = {}
    if "p_regulator" in result.roles:
        extra["p_regulator"] = result[result.roles["p_regulator"]]
    return TeachingData(
        name=sim.name, t=np.asarray(result.t), x=np.asarray(result[result.roles["x"]]),
        v=np.asarray(result[result.roles["v"]]) if "v" in result.roles else np.gradient(
            result[result.roles["x"]], result.t),
        pA=pA if pA is not None else p_amb, pB=pB if pB is not None else p_amb,
        stroke=stroke, bore=bore, rod=rod, mass=mass, valve=_valve_view(sim, result),
        extra=extra, schematic=live, p_range=p_range, cushions=(cushions[0], cushions[1]))
