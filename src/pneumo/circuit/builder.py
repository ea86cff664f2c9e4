"""Collects nodes, restrictions and cylinders as components declare them, then packs a Network."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pneumo.circuit import network as nw
from pneumo.circuit.layout import (
    GAS,
    ISO6358,
    LINEAR,
    NODE,
    NOZZLE,
    PATH,
    PIPE,
    PISTON,
    POPPET,
    SPEAR,
    SPOOL,
    Table,
)
from pneumo.circuit.network import Breakpoints, opening_at
from pneumo.components.base import PathSpec
from pneumo.physics.flow import LAW_ISO6358, LAW_LINEAR, LAW_NOZZLE, LAW_PIPE, LAW_SEED
from pneumo.physics.gas import gas_mass
from pneumo.physics.mechanics import piston_areas

__all__ = ["Breakpoints", "NetworkBuilder", "opening_at"]


@dataclass
class _Node:
    name: str
    kind: int
    p: float
    T: float
    V0: float = 0.0
    area: float = 0.0
    side: float = 0.0
    cyl: int = -1
    thermal: int = nw.ADIABATIC
    hA: float = 0.0
    T_wall: float = 0.0
    merged_into: int = -1


@dataclass
class _Spool:
    name: str
    command: int
    omega: float
    zeta: float
    overlap: float
    leak: float
    s0: float = 0.0


@dataclass
class _Spear:
    cyl: int
    x_open: float
    x_shut: float


@dataclass
class _Piston:
    name: str
    bore: float
    rod: float
    stroke: float
    x0: float
    p_ambient: float
    node_a: int = -1
    node_b: int = -1
    mass: float = 0.0
    coulomb: float = 0.0
    static: float = 0.0
    viscous: float = 0.0
    force: float = 0.0
    v_stribeck: float = 0.0
    k_spring: float = 0.0
    F_spring: float = 0.0
    k_load: float = 0.0
    s_load: float = 0.0
    reverse: bool = False
    #: elastic bumpers by end (``ret``, ``ext``): thickness [m], stiffness [N/m],
    #: damping [N s/m]
    bumpers: dict[str, tuple[float, float, float]] = field(default_factory=dict)


@dataclass
class _Poppet:
    name: str
    outlet: int
    inlet: int
    mass: float
    damping: float
    diaphragm: float
    F_set: float
    rate: float
    lift_max: float
    k_stop: float
    c_stop: float
    p_ambient: float
    setpoint: int = -1


@dataclass
class NetworkBuilder:
    """Accumulates the flat circuit; components call its ``add_*`` methods."""

    R: float
    k: float
    rho0: float
    T0: float
    nodes: list[_Node] = field(default_factory=list)
    edges: list[PathSpec] = field(default_factory=list)
    cylinders: list[_Piston] = field(default_factory=list)
    poppets: list[_Poppet] = field(default_factory=list)
    spears: list[_Spear] = field(default_factory=list)
    spools: list[_Spool] = field(default_factory=list)
    #: the moving bodies in the order they were added: their x, v come in this order
    bodies: list[tuple[bool, int]] = field(default_factory=list)

    def add_reservoir(self, name: str, p: float, T: float) -> int:
        """A node of fixed pressure [Pa] and temperature [K] (supply or ambient)."""
        self.nodes.append(_Node(name, nw.RESERVOIR, p, T))
        return len(self.nodes) - 1

    def add_volume(
        self, name: str, V: float, p: float, T: float, thermal: int, hA: float, T_wall: float
    ) -> int:
        """A rigid gas volume [m^3] starting at ``p`` [Pa] and ``T`` [K]."""
        self.nodes.append(_Node(name, nw.VOLUME, p, T, V0=V, thermal=thermal, hA=hA,
                                T_wall=T_wall))
        return len(self.nodes) - 1

    def add_cylinder(
        self, name: str, bore: float, rod: float, stroke: float, x0: float, p_ambient: float
    ) -> int:
        """A double-acting cylinder [m]; its chambers are added with :meth:`add_chamber`."""
        self.cylinders.append(_Piston(name, bore, rod, stroke, x0, p_ambient))
        self.bodies.append((True, len(self.cylinders) - 1))
        return len(self.cylinders) - 1

    def add_chamber(
        self, name: str, cyl: int, cap_side: bool, V_dead: float, p: float, T: float,
        thermal: int, hA: float, T_wall: float,
    ) -> int:
        """A cylinder chamber: dead volume [m^3] plus the swept volume of its piston side."""
        c = self.cylinders[cyl]
        a_cap, a_ann, _ = piston_areas(c.bore, c.rod)
        node = _Node(name, nw.CHAMBER, p, T, V0=V_dead, area=a_cap if cap_side else a_ann,
                     side=1.0 if cap_side else -1.0, cyl=cyl, thermal=thermal, hA=hA,
                     T_wall=T_wall)
        self.nodes.append(node)
        index = len(self.nodes) - 1
        if cap_side:
            c.node_a = index
        else:
            c.node_b = index
        return index

    def attach_load(
        self, cyl: int, mass: float, coulomb: float, static: float, viscous: float, force: float,
        v_stribeck: float = 0.0, k_load: float = 0.0, s_load: float = 0.0,
    ) -> None:
        """Moving mass [kg], friction [N, N, m/s, N s/m], external force [N] and load
        spring [N/m, m] on a cylinder's rod."""
        c = self.cylinders[cyl]
        c.mass, c.coulomb, c.static, c.viscous, c.force = mass, coulomb, static, viscous, force
        c.v_stribeck, c.k_load, c.s_load = v_stribeck, k_load, s_load

    def add_return_spring(self, cyl: int, rate: float, preload: float) -> None:
        """A spring [N/m] pushing the piston back, with ``preload`` [N] at x = 0."""
        c = self.cylinders[cyl]
        c.k_spring, c.F_spring = rate, preload

    def add_spear(self, cyl: int, x_open: float, x_shut: float) -> int:
        """An air cushion's spear on piston ``cyl``: a path given it (``spear=``) is open
        up to ``x_open`` [m] and shut beyond ``x_shut`` [m]; returns its row."""
        self.spears.append(_Spear(cyl, x_open, x_shut))
        return len(self.spears) - 1

    def add_bumper(self, cyl: int, extended: bool, thickness: float, stiffness: float,
                   damping: float) -> None:
        """An elastic bumper of ``thickness`` [m], ``stiffness`` [N/m] and ``damping``
        [N s/m] in front of the extended (or the retracted) end stop of ``cyl``."""
        self.cylinders[cyl].bumpers["ext" if extended else "ret"] = (thickness, stiffness,
                                                                     damping)

    def reverse_at_ends(self, cyl: int) -> None:
        """Have the solver hand back control whenever this piston reaches an end stop."""
        self.cylinders[cyl].reverse = True

    def add_poppet(
        self, name: str, outlet: int, inlet: int, mass: float, damping: float,
        diaphragm: float, F_set: float, rate: float, lift_max: float, k_stop: float,
        c_stop: float, p_ambient: float, setpoint: int = -1,
    ) -> int:
        """The closing element of a pressure reducing valve, as a moving body.

        It starts closed, at rest on its seat; see
        :func:`pneumo.physics.mechanics.poppet_force` for its parameters.  ``setpoint`` is
        a row of :meth:`add_spool` whose position s scales ``F_set`` [N] by (s + 1)/2 (a
        proportional regulator), -1 none.
        """
        self.poppets.append(_Poppet(name, outlet, inlet, mass, damping, diaphragm, F_set, rate,
                                    lift_max, k_stop, c_stop, p_ambient, setpoint))
        self.bodies.append((False, len(self.poppets) - 1))
        return len(self.poppets) - 1

    def add_spool(self, name: str, command: int, omega: float, zeta: float, overlap: float,
                  leak: float, s0: float = 0.0) -> int:
        """The spool of a proportional valve (or a regulator's set point), at rest at ``s0``
        [-] at the start (a valve's is centred); returns its row.

        ``command`` is the path whose input opening carries the command (see
        :func:`pneumo.physics.spool.command_of_opening`); ``omega`` [rad/s] and ``zeta``
        [-] its response; ``overlap`` [-] (negative: underlap) and ``leak`` [-] the
        characteristic of the paths given it (``spool=`` of :meth:`add_restriction`).
        Its position and velocity are dynamic states after the moving bodies'.
        """
        self.spools.append(_Spool(name, command, omega, zeta, overlap, leak, s0))
        return len(self.spools) - 1

    def merge(self, keep: int, drop: int) -> None:
        """Join node ``drop`` into node ``keep``: one gas volume, mass and energy added.

        A rigid volume joined to a chamber adds to its dead volume; one joined to
        a reservoir vanishes (the reservoir fixes the pressure there).
        """
        self.nodes[drop].merged_into = keep

    def add_restriction(self, path: PathSpec) -> int:
        """A flow path between nodes ``path.a`` and ``path.b`` (see :class:`PathSpec`);
        returns its index."""
        if path.inertia and path.law != LAW_PIPE:
            raise ValueError(f"path {path.name}: only a pipe segment has gas inertia")
        self.edges.append(path)
        return len(self.edges) - 1

    def node_index(self, i: int) -> int:
        """The node that node ``i`` was merged into (itself if it was not)."""
        while self.nodes[i].merged_into >= 0:
            i = self.nodes[i].merged_into
        return i

    def build(self, t_end: float) -> nw.Network:
        """Pack everything into the tables of a :class:`~pneumo.circuit.network.Network`."""
        cv = self.R / (self.k - 1.0)
        kept = [i for i, n in enumerate(self.nodes) if n.merged_into < 0]
        index = {old: new for new, old in enumerate(kept)}
        for i in range(len(self.nodes)):
            index[i] = index[self.node_index(i)]
        nodes = [self.nodes[i] for i in kept]
        n_body = len(self.bodies)
        volumes = [i for i, n in enumerate(nodes) if n.kind != nw.RESERVOIR]
        reservoirs = [i for i, n in enumerate(nodes) if n.kind == nw.RESERVOIR]
        inertial = [e for e, edge in enumerate(self.edges) if edge.inertia]
        n_spool = len(self.spools)
        n_dyn = 2 * n_body + 2 * n_spool + 2 * len(volumes) + len(inertial)
        n_state = n_dyn + 2 * len(reservoirs) + 2 * len(volumes) + 2 * n_body
        y0 = np.zeros(n_state)
        scale = np.ones(n_state)
        names: list[str] = [""] * n_state
        units: list[str] = [""] * n_state
        node_i, node_f = NODE.empty(len(nodes))
        cyl_i, cyl_f = PISTON.empty(len(self.cylinders))
        pop_i, pop_f = POPPET.empty(len(self.poppets))
        p_ref = max([n.p for n in nodes] + [1e5])
        aux = n_dyn
        for b, (is_piston, c) in enumerate(self.bodies):
            sx = 2 * b
            if not is_piston:
                pop = self.poppets[c]
                POPPET.pack_int(pop_i[c], outlet=index[pop.outlet], inlet=index[pop.inlet],
                                state=sx, aux=aux, setpoint=pop.setpoint)
                POPPET.pack_float(pop_f[c], A_diaphragm=pop.diaphragm, lift_max=pop.lift_max,
                                  mass=pop.mass, damping=pop.damping, p0=pop.p_ambient,
                                  rate=pop.rate, F_set=pop.F_set, k_stop=pop.k_stop,
                                  c_stop=pop.c_stop)
                scale[sx] = pop.lift_max
                scale[sx + 1] = 0.1
                scale[aux] = scale[aux + 1] = p_ref * max(pop.diaphragm, 1e-6) * pop.lift_max
                names[sx : sx + 2] = [f"{pop.name}.lift", f"{pop.name}.lift_velocity"]
                names[aux : aux + 2] = [f"{pop.name}.W_damping", f"{pop.name}.W_none"]
                units[sx : sx + 2] = ["m", "m/s"]
                units[aux : aux + 2] = ["J", "J"]
                aux += 2
                continue
            cyl = self.cylinders[c]
            node_a = index[cyl.node_a] if cyl.node_a >= 0 else -1
            node_b = index[cyl.node_b] if cyl.node_b >= 0 else -1
            PISTON.pack_int(cyl_i[c], node_a=node_a, node_b=node_b, state=sx, aux=aux)
            a_cap, a_ann, a_rod = piston_areas(cyl.bore, cyl.rod)
            s_ret, k_ret, c_ret = cyl.bumpers.get("ret", (0.0, 0.0, 0.0))
            s_ext, k_ext, c_ext = cyl.bumpers.get("ext", (0.0, 0.0, 0.0))
            PISTON.pack_float(
                cyl_f[c], A_cap=a_cap, A_ann=a_ann, A_rod=a_rod, stroke=cyl.stroke,
                mass=cyl.mass, F_c=cyl.coulomb, F_s=cyl.static, f_v=cyl.viscous,
                p0=cyl.p_ambient, v_s=cyl.v_stribeck, k_spring=cyl.k_spring,
                F_spring=cyl.F_spring, k_load=cyl.k_load, s_load=cyl.s_load,
                reverse=1.0 if cyl.reverse else 0.0, bump_s_ret=s_ret, bump_k_ret=k_ret,
                bump_c_ret=c_ret, bump_s_ext=s_ext, bump_k_ext=k_ext, bump_c_ext=c_ext)
            y0[sx] = cyl.x0
            scale[sx] = cyl.stroke
            scale[sx + 1] = max(1.0, 10.0 * cyl.stroke)
            scale[aux] = scale[aux + 1] = p_ref * max(a_cap, 1e-6) * cyl.stroke
            names[sx : sx + 2] = [f"{cyl.name}.x", f"{cyl.name}.v"]
            names[aux : aux + 2] = [f"{cyl.name}.W_friction", f"{cyl.name}.W_load"]
            units[sx : sx + 2] = ["m", "m/s"]
            units[aux : aux + 2] = ["J", "J"]
            aux += 2
        # the spools' positions and velocities follow the moving bodies'
        spool_i, spool_f = SPOOL.empty(max(1, n_spool))
        for r, spool in enumerate(self.spools):
            sx = 2 * n_body + 2 * r
            SPOOL.pack_int(spool_i[r], state=sx, command=spool.command)
            SPOOL.pack_float(spool_f[r], omega=spool.omega, zeta=spool.zeta, overlap=spool.overlap,
                             leak=spool.leak)
            y0[sx] = spool.s0
            scale[sx] = 1.0
            scale[sx + 1] = max(1.0, spool.omega)
            names[sx : sx + 2] = [spool.name, f"{spool.name}_velocity"]
            units[sx : sx + 2] = ["-", "1/s"]
        state = 2 * n_body + 2 * n_spool
        for i, node in enumerate(nodes):
            if node.kind == nw.RESERVOIR:
                NODE.pack_int(node_i[i], kind=node.kind, thermal=node.thermal, state=-1,
                              piston=node.cyl, aux=aux)
                NODE.pack_float(node_f[i], p=node.p, T=node.T, V0=0.0, area=0.0, side=0.0,
                                hA=0.0, T_wall=node.T_wall)
                names[aux : aux + 2] = [f"{node.name}.m_delivered", f"{node.name}.H_delivered"]
                units[aux : aux + 2] = ["kg", "J"]
                scale[aux] = 1e-3
                scale[aux + 1] = 1e3
                aux += 2
                continue
            V, V_max = node.V0, node.V0
            if node.kind == nw.CHAMBER:
                cyl = self.cylinders[node.cyl]
                travel = cyl.x0 if node.side > 0 else cyl.stroke - cyl.x0
                V = node.V0 + node.area * travel
                V_max = node.V0 + node.area * cyl.stroke
            m0 = gas_mass(node.p, V, node.T, self.R)
            U0 = m0 * cv * node.T
            V_dead, hA = node.V0, node.hA
            for j, other in enumerate(self.nodes):
                if other.merged_into >= 0 and self.node_index(j) == kept[i]:
                    m_j = gas_mass(other.p, other.V0, other.T, self.R)
                    m0 += m_j
                    U0 += m_j * cv * other.T
                    V_dead += other.V0
                    V_max += other.V0
                    hA += other.hA if node.thermal == nw.WALL else 0.0
            T0 = U0 / (m0 * cv)
            # an isothermal volume holds the temperature its gas starts at, mixed
            T_wall = T0 if node.thermal == nw.ISOTHERMAL else node.T_wall
            NODE.pack_int(node_i[i], kind=node.kind, thermal=node.thermal, state=state,
                          piston=node.cyl, aux=aux)
            NODE.pack_float(node_f[i], p=node.p, T=T0, V0=V_dead, area=node.area,
                            side=node.side, hA=hA, T_wall=T_wall)
            y0[state] = m0
            y0[state + 1] = U0
            scale[state] = gas_mass(p_ref, V_max, T0, self.R)
            scale[state + 1] = scale[state] * cv * T0
            names[state : state + 2] = [f"{node.name}.m", f"{node.name}.U"]
            units[state : state + 2] = ["kg", "J"]
            state += 2
            names[aux : aux + 2] = [f"{node.name}.Q_in", f"{node.name}.W_out"]
            units[aux : aux + 2] = ["J", "J"]
            scale[aux] = scale[aux + 1] = p_ref * V_max
            aux += 2
        # the mass flows of the segments with gas inertia follow the volumes' states
        flow_state = {e: state + j for j, e in enumerate(inertial)}
        T_ref = min([n.T for n in nodes] + [self.T0])
        for e, s in flow_state.items():
            edge = self.edges[e]
            area = 0.25 * np.pi * edge.diameter**2
            # a flow scale: a tenth of the bore's flow at p_ref and the speed of sound
            scale[s] = 0.1 * area * p_ref / np.sqrt(self.R * T_ref)
            names[s] = f"{edge.name}.q"
            units[s] = "kg/s"
        path_i, _ = PATH.empty(len(self.edges))
        # every law family keeps its parameters in a block of its own
        tables: dict[int, Table] = {LAW_ISO6358: ISO6358, LAW_NOZZLE: NOZZLE,
                                    LAW_PIPE: PIPE, LAW_LINEAR: LINEAR}
        blocks: dict[int, list[list[float]]] = {family: [] for family in tables}
        for e, edge in enumerate(self.edges):
            # both ends at one junction is allowed (a plugged valve path): no pressure
            # difference, no flow
            family = LAW_NOZZLE if edge.law == LAW_SEED else edge.law
            if edge.driver >= 0 and family != LAW_NOZZLE:
                raise ValueError(f"path {edge.name}: a poppet drives only a nozzle-law path")
            rows = blocks[family]
            PATH.pack_int(path_i[e], a=index[edge.a], b=index[edge.b], law=edge.law,
                          one_way=1 if edge.one_way else 0, driver=edge.driver,
                          spear=edge.spear, block=len(rows), state=flow_state.get(e, -1),
                          spool=edge.spool, spool_side=edge.spool_side)
            row = np.zeros(tables[family].n_float)
            if family == LAW_PIPE:
                PIPE.pack_float(row, length=edge.length, diameter=edge.diameter,
                                roughness=edge.roughness,
                                adiabatic=1.0 if edge.adiabatic else 0.0)
            elif family == LAW_LINEAR:
                LINEAR.pack_float(row, gain=edge.gain, dpc=edge.dpc)
            elif family == LAW_ISO6358:
                ISO6358.pack_float(row, C=edge.C, b=edge.b_crit, m=edge.m, dpc=edge.dpc,
                                   b_lam=edge.b_lam)
            else:
                NOZZLE.pack_float(row, area=edge.area, b_lam=edge.b_lam,
                                  full_lift=edge.full_lift)
            rows.append(list(row))

        def block(family: int, table: Table) -> np.ndarray:
            # a law no path uses keeps one row of zeros: numba wants a 2-D array
            return np.array(blocks[family] or [[0.0] * table.n_float], dtype=float)

        spear_i, spear_f = SPEAR.empty(max(1, len(self.spears)))
        for r, sp in enumerate(self.spears):
            SPEAR.pack_int(spear_i[r], piston=sp.cyl)
            SPEAR.pack_float(spear_f[r], x_open=sp.x_open, x_shut=sp.x_shut)
        gas = np.zeros(GAS.n_float)
        GAS.pack_float(gas, R=self.R, k=self.k, rho0=self.rho0, T0=self.T0)
        force = np.array([c.force for c in self.cylinders], dtype=float)
        return nw.Network(
            gas=gas, node_i=node_i, node_f=node_f, edge_i=path_i,
            iso_f=block(LAW_ISO6358, ISO6358), nozzle_f=block(LAW_NOZZLE, NOZZLE),
            pipe_f=block(LAW_PIPE, PIPE),
            linear_f=block(LAW_LINEAR, LINEAR), cyl_i=cyl_i, cyl_f=cyl_f,
            poppet_i=pop_i, poppet_f=pop_f, spear_i=spear_i, spear_f=spear_f,
            spool_i=spool_i, spool_f=spool_f,
            openings=tuple(edge.opening for edge in self.edges), force=force, y0=y0,
            scale=scale, n_dyn=n_dyn, node_names=tuple(n.name for n in nodes),
            edge_names=tuple(e.name for e in self.edges),
            cyl_names=tuple(c.name for c in self.cylinders),
            poppet_names=tuple(p.name for p in self.poppets),
            state_names=tuple(names), state_units=tuple(units), t_end=t_end,
        )

