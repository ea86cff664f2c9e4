"""Joins components at named ports, checks the connections, and builds the Network.

Rules a circuit must satisfy (each broken rule is a :class:`CircuitError`):

* every endpoint names a known component and one of its ports (a component with
  a single port may be named alone);
* every port is used exactly once, and none is left unconnected;
* a gas junction holds at least one gas volume (source, ambient, tank, pipe
  end, regulator outlet or cylinder chamber) and the valve ports that open onto
  it.  Several rigid volumes at one junction are one volume (their masses and
  energies add); joined to a chamber they add to its dead volume, joined to a
  source they vanish into it.  Two sources, two chambers, or a source and a
  chamber cannot share a junction;
* a rod junction joins one cylinder's rod and one load.
"""

from __future__ import annotations

from typing import Any, Protocol

from pneumo.circuit import network as nw
from pneumo.circuit.builder import NetworkBuilder
from pneumo.circuit.network import Network
from pneumo.components import Component, PortKind
from pneumo.components.actuators import Load, Piston
from pneumo.components.base import ScenarioContext, Schedule, Switch
from pneumo.components.lines import Pipe, Tee
from pneumo.errors import CircuitError, InputError


class CircuitSpec(Protocol):
    """What assembly reads of a validated scenario (:class:`pneumo.io.scenario.Scenario`
    is one): the components, their connections and schedules, and the settings."""

    @property
    def components(self) -> dict[str, Component[Any]]: ...
    @property
    def connections(self) -> list[list[str]]: ...
    @property
    def schedule(self) -> dict[str, Schedule]: ...
    @property
    def simulation(self) -> Any: ...
    @property
    def gas(self) -> Any: ...
    @property
    def ambient(self) -> Any: ...
    @property
    def flow_reference(self) -> Any: ...

    def source_of(self, key: str) -> str:
        """Where the value at ``key`` came from (the file, ``--set``)."""
        ...


def _resolve(endpoint: str, components: dict[str, Component[Any]], key: str, source: str
             ) -> tuple[str, str]:
    name, _, port = endpoint.partition(".")
    if name not in components:
        raise CircuitError(key, endpoint,
                           f"an unknown component '{name}'; components: {', '.join(components)}",
                           source)
    comp = components[name]
    ports = list(comp.ports)
    if not port:
        if len(ports) != 1:
            choices = ", ".join(f"{name}.{p}" for p in ports)
            raise CircuitError(key, endpoint, f"name a port of '{name}': {choices}", source)
        port = ports[0]
    if port not in comp.ports:
        raise CircuitError(key, endpoint,
                           f"'{name}' ({comp.type_name}) has no port '{port}'; its ports: "
                           f"{', '.join(ports)}", source)
    return name, port


def assemble(scenario: CircuitSpec) -> Network:
    """Check the connections of ``scenario`` and build its :class:`Network`."""
    comps = scenario.components
    where = scenario.source_of
    junction_of: dict[tuple[str, str], int] = {}
    junctions: list[list[tuple[str, str]]] = []
    for j, connection in enumerate(scenario.connections):
        key = f"circuit.connections[{j}]"
        if len(connection) < 2:
            raise CircuitError(key, connection, "a connection joins at least two ports",
                               where(key))
        members = []
        for endpoint in connection:
            member = _resolve(endpoint, comps, key, where(key))
            if member in junction_of:
                first = junction_of[member]
                raise CircuitError(key, endpoint,
                                   f"port already used in circuit.connections[{first}]; a port "
                                   "joins one junction (list every port of a junction in one "
                                   "connection)", where(key))
            junction_of[member] = j
            members.append(member)
        junctions.append(members)
    for name, comp in comps.items():
        for port in comp.ports:
            if (name, port) not in junction_of:
                raise CircuitError("circuit.connections", f"{name}.{port}",
                                   "unconnected port; every port must be joined to a junction",
                                   where("circuit.connections"))
    for j, members in enumerate(junctions):
        key = f"circuit.connections[{j}]"
        kinds = [comps[n].ports[p] for n, p in members]
        text = [f"{n}.{p}" for n, p in members]
        if PortKind.ROD in kinds:
            if set(kinds) != {PortKind.ROD}:
                raise CircuitError(key, text, "a rod joins only a load's rod, not a gas port",
                                   where(key))
            cyls = [n for n, _ in members if isinstance(comps[n], Piston)]
            loads = [n for n, _ in members if isinstance(comps[n], Load)]
            if len(cyls) != 1 or len(loads) != 1 or len(members) != 2:
                raise CircuitError(key, text, "a rod junction joins one cylinder.rod and one "
                                   "load.rod", where(key))
            continue
        volumes = kinds.count(PortKind.GAS_VOLUME)
        if volumes == 0:
            raise CircuitError(key, text, "a junction of valve ports needs a gas volume (a "
                               "source, ambient, tank, pipe end, regulator outlet or "
                               "cylinder chamber); put a pipe between them", where(key))
    for name in scenario.schedule:
        takes = getattr(comps[name], "takes_commands", None)
        if not hasattr(comps[name], "positions") and not (takes is not None and takes()):
            raise CircuitError(f"schedule.{name}", None,
                               f"'{name}' is a {comps[name].type_name}, not a valve",
                               where(f"schedule.{name}"))

    flow = scenario.flow_reference
    ctx = ScenarioContext(p_ambient=scenario.ambient.p, T_ambient=scenario.ambient.T,
                          thermal=scenario.gas.thermal, b_laminar=flow.b_laminar,
                          law=flow.law)
    b = NetworkBuilder(R=scenario.gas.R, k=scenario.gas.gamma, rho0=flow.rho0, T0=flow.T0)
    nodes_of_junction: dict[int, list[int]] = {}
    owner_of: dict[int, Component[Any]] = {}
    for name, comp in comps.items():
        for port, node in comp.build_volumes(b, ctx).items():
            nodes_of_junction.setdefault(junction_of[(name, port)], []).append(node)
            owner_of[node] = comp
    # a junction's merged volume keeps the name of its main part (a tank, a bottle, a
    # regulator's chamber) rather than that of a pipe end or a tee's body
    for nodes in nodes_of_junction.values():
        nodes.sort(key=lambda n: isinstance(owner_of.get(n), Pipe | Tee))
    node_of_junction = {
        j: _join_volumes(b, nodes, f"circuit.connections[{j}]",
                         [f"{n}.{p}" for n, p in junctions[j]], where)
        for j, nodes in nodes_of_junction.items()
    }
    node_of_port: dict[tuple[str, str], int] = {}
    for (name, port), j in junction_of.items():
        if j in node_of_junction:
            node_of_port[(name, port)] = node_of_junction[j]
    for name, comp in comps.items():
        local = {port: node_of_port[(name, port)] for port in comp.ports
                 if comp.ports[port] is not PortKind.ROD}
        try:
            comp.build_paths(b, ctx, local, scenario.schedule.get(name))
        except InputError as exc:
            raise (exc if exc.source else exc.with_source(scenario.source_of(exc.key))) from None
    for members in junctions:
        cyl = next((comps[n] for n, _ in members if isinstance(comps[n], Piston)), None)
        load = next((comps[n] for n, _ in members if isinstance(comps[n], Load)), None)
        if isinstance(cyl, Piston) and isinstance(load, Load):
            load.attach(b, cyl)
    for name, schedule in scenario.schedule.items():
        if schedule.reverse is not None:
            key = f"schedule.{name}.reverse.cylinder"
            target = comps.get(schedule.reverse.cylinder)
            if not isinstance(target, Piston):
                cylinders = [n for n, c in comps.items() if isinstance(c, Piston)]
                raise CircuitError(key, schedule.reverse.cylinder,
                                   "the name of a cylinder: " + ", ".join(cylinders), where(key))
            b.reverse_at_ends(target.index)
            _check_reverse_positions(comps[name], name, schedule, where)
    return b.build(scenario.simulation.t_end)


def _join_volumes(b: NetworkBuilder, nodes: list[int], key: str, text: list[str],
                  where: Any) -> int:
    """Merge the gas volumes met at one junction; returns the node that holds them."""
    kinds = [b.nodes[n].kind for n in nodes]
    fixed = [n for n, k in zip(nodes, kinds, strict=True) if k == nw.RESERVOIR]
    chambers = [n for n, k in zip(nodes, kinds, strict=True) if k == nw.CHAMBER]
    if len(fixed) > 1:
        raise CircuitError(key, text, "two sources (or a source and the ambient) joined "
                           "directly; join them through a valve or restriction", where(key))
    if len(chambers) > 1:
        raise CircuitError(key, text, "two cylinder chambers joined directly; join them "
                           "through a valve or restriction", where(key))
    if fixed and chambers:
        raise CircuitError(key, text, "a cylinder chamber joined directly to a source; put a "
                           "valve or restriction between them", where(key))
    keep = (fixed or chambers or nodes)[0]
    for node in nodes:
        if node != keep:
            b.merge(keep, node)
    return keep


def _check_reverse_positions(valve: Any, name: str, schedule: Schedule, where: Any) -> None:
    """Both positions of a reversal must be positions of the valve."""
    rev = schedule.reverse
    assert rev is not None
    for key, position in (("at_extended", rev.at_extended), ("at_retracted", rev.at_retracted)):
        trial = schedule.model_copy(update={"switch": [Switch(t=0.0, position=position)],
                                            "reverse": None})
        try:
            valve.openings(trial)
        except InputError as exc:
            full = f"schedule.{name}.reverse.{key}"
            raise InputError(full, position, exc.allowed, where(full)) from None
