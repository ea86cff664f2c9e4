"""Collects nodes, restrictions and cylinders as components declare them, then packs a Network."""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

from pneumo.circuit import network as nw
from pneumo.physics.gas import gas_mass
from pneumo.physics.mechanics import piston_areas

#: Opening breakpoints of a restriction: (time [s], opening [-]); equal times make a jump.
Breakpoints = list[tuple[float, float]]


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


@dataclass
class _Edge:
    name: str
    a: int
    b: int
    law: int
    C: float
    b_crit: float
    m: float
    dpc: float
    area: float
    b_lam: float
    opening: Breakpoints


@dataclass
class _Cylinder:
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


@dataclass
class NetworkBuilder:
    """Accumulates the flat circuit; components call its ``add_*`` methods."""

    R: float
    k: float
    rho0: float
    T0: float
    nodes: list[_Node] = field(default_factory=list)
    edges: list[_Edge] = field(default_factory=list)
    cylinders: list[_Cylinder] = field(default_factory=list)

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
        self.cylinders.append(_Cylinder(name, bore, rod, stroke, x0, p_ambient))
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
        self, cyl: int, mass: float, coulomb: float, static: float, viscous: float, force: float
    ) -> None:
        """Moving mass [kg], friction [N, N, N s/m] and external force [N] on a cylinder's rod."""
        c = self.cylinders[cyl]
        c.mass, c.coulomb, c.static, c.viscous, c.force = mass, coulomb, static, viscous, force

    def add_restriction(
        self, name: str, a: int, b: int, law: int, C: float, b_crit: float, m: float,
        dpc: float, area: float, b_lam: float, opening: Breakpoints,
    ) -> int:
        """A flow path between nodes ``a`` and ``b`` whose opening follows ``opening``."""
        self.edges.append(_Edge(name, a, b, law, C, b_crit, m, dpc, area, b_lam, opening))
        return len(self.edges) - 1

    def build(self, t_end: float) -> nw.Network:
        """Pack everything into the arrays of a :class:`~pneumo.circuit.network.Network`."""
        cv = self.R / (self.k - 1.0)
        n_cyl = len(self.cylinders)
        volumes = [i for i, n in enumerate(self.nodes) if n.kind != nw.RESERVOIR]
        reservoirs = [i for i, n in enumerate(self.nodes) if n.kind == nw.RESERVOIR]
        n_dyn = 2 * n_cyl + 2 * len(volumes)
        n_state = n_dyn + 2 * len(reservoirs) + 2 * len(volumes) + 2 * n_cyl
        y0 = np.zeros(n_state)
        scale = np.ones(n_state)
        names: list[str] = [""] * n_state
        node_i = np.full((len(self.nodes), nw.NI_COLS), -1, dtype=np.int64)
        node_f = np.zeros((len(self.nodes), nw.NF_COLS))
        cyl_i = np.full((n_cyl, nw.CI_COLS), -1, dtype=np.int64)
        cyl_f = np.zeros((n_cyl, nw.CF_COLS))
        p_ref = max([n.p for n in self.nodes] + [1e5])
        aux = n_dyn
        for c, cyl in enumerate(self.cylinders):
            a_cap, a_ann, a_rod = piston_areas(cyl.bore, cyl.rod)
            cyl_i[c] = (cyl.node_a, cyl.node_b, 2 * c, aux)
            cyl_f[c] = (a_cap, a_ann, a_rod, cyl.stroke, cyl.mass, cyl.coulomb, cyl.static,
                        cyl.viscous, cyl.force, cyl.p_ambient)
            y0[2 * c] = cyl.x0
            scale[2 * c] = cyl.stroke
            scale[2 * c + 1] = max(1.0, 10.0 * cyl.stroke)
            scale[aux] = scale[aux + 1] = p_ref * a_cap * cyl.stroke
            names[2 * c : 2 * c + 2] = [f"{cyl.name}.x", f"{cyl.name}.v"]
            names[aux : aux + 2] = [f"{cyl.name}.W_friction", f"{cyl.name}.W_load"]
            aux += 2
        state = 2 * n_cyl
        for i, node in enumerate(self.nodes):
            node_i[i, nw.NI_KIND] = node.kind
            node_i[i, nw.NI_THERMAL] = node.thermal
            node_i[i, nw.NI_CYL] = node.cyl
            node_f[i] = (node.p, node.T, node.V0, node.area, node.side, node.hA, node.T_wall)
            if node.kind == nw.RESERVOIR:
                node_i[i, nw.NI_AUX] = aux
                names[aux : aux + 2] = [f"{node.name}.m_delivered", f"{node.name}.H_delivered"]
                scale[aux] = 1e-3
                scale[aux + 1] = 1e3
                aux += 2
                continue
            V = node.V0
            V_max = node.V0
            if node.kind == nw.CHAMBER:
                cyl = self.cylinders[node.cyl]
                travel = cyl.x0 if node.side > 0 else cyl.stroke - cyl.x0
                V = node.V0 + node.area * travel
                V_max = node.V0 + node.area * cyl.stroke
            m0 = gas_mass(node.p, V, node.T, self.R)
            node_i[i, nw.NI_STATE] = state
            y0[state] = m0
            y0[state + 1] = m0 * cv * node.T
            scale[state] = gas_mass(p_ref, V_max, node.T, self.R)
            scale[state + 1] = scale[state] * cv * node.T
            names[state : state + 2] = [f"{node.name}.m", f"{node.name}.U"]
            state += 2
            node_i[i, nw.NI_AUX] = aux
            names[aux : aux + 2] = [f"{node.name}.Q_in", f"{node.name}.W_out"]
            scale[aux] = scale[aux + 1] = p_ref * V_max
            aux += 2
        edge_i = np.zeros((len(self.edges), nw.EI_COLS), dtype=np.int64)
        edge_f = np.zeros((len(self.edges), nw.EF_COLS))
        for e, edge in enumerate(self.edges):
            edge_i[e] = (edge.a, edge.b, edge.law)
            edge_f[e] = (edge.C, edge.b_crit, edge.m, edge.dpc, edge.area, edge.b_lam)
        seg_t, seg_open = _segments([edge.opening for edge in self.edges], t_end)
        return nw.Network(
            gas=np.array([self.R, self.k, self.rho0, self.T0]),
            node_i=node_i, node_f=node_f, edge_i=edge_i, edge_f=edge_f, cyl_i=cyl_i,
            cyl_f=cyl_f, seg_t=seg_t, seg_open=seg_open, y0=y0, scale=scale, n_dyn=n_dyn,
            node_names=tuple(n.name for n in self.nodes),
            edge_names=tuple(e.name for e in self.edges),
            cyl_names=tuple(c.name for c in self.cylinders),
            state_names=tuple(names), t_end=t_end,
        )


def opening_at(bp: Breakpoints, t: float, left: bool) -> float:
    """Opening at ``t`` from breakpoints; ``left`` takes the limit from before ``t``."""
    if not bp:
        return 1.0
    if t < bp[0][0] or (left and t == bp[0][0]):
        return bp[0][1]
    for (ta, oa), (tb, ob) in pairwise(bp):
        inside = ta <= t < tb if not left else ta < t <= tb
        if inside:
            return oa if tb == ta else oa + (ob - oa) * (t - ta) / (tb - ta)
    return bp[-1][1]


def _segments(openings: list[Breakpoints], t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """Time segments in which every opening is linear, and the openings at their ends."""
    times = {0.0, t_end}
    for bp in openings:
        times.update(t for t, _ in bp if 0.0 < t < t_end)
    seg_t = np.array(sorted(times))
    seg_open = np.zeros((seg_t.size - 1, len(openings), 2))
    for s in range(seg_t.size - 1):
        for e, bp in enumerate(openings):
            seg_open[s, e, 0] = opening_at(bp, float(seg_t[s]), left=False)
            seg_open[s, e, 1] = opening_at(bp, float(seg_t[s + 1]), left=True)
    return seg_t, seg_open
