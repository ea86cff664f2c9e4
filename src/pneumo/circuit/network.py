"""The flat numeric description of a circuit that the solvers integrate.

Assembly turns components into these arrays once; the kernel functions read
them and nothing else.  Their columns are declared in :mod:`pneumo.circuit.layout`;
the short names below (``NF_P``, ``CF_MASS``, ...) are the same column indices for
code that reads a network's tables outside the kernel.

Pistons and the closing elements of pressure reducing valves (poppets) have a
table each.  A single-acting cylinder has no node B (-1): its rod side breathes to
the ambient.

State vector layout: for every moving body (pistons and poppets in the order the
components added them) ``x, v``; for every gas volume ``m, U``;
then the bookkeeping integrals (nothing depends on them): for every reservoir
the mass and enthalpy it delivered, for every volume the heat received and the
work done by the gas, for every cylinder the friction and load work.

The valve openings are not part of the network: they are runtime inputs
(:class:`pneumo.solvers.kernel.Inputs`).  The network keeps the openings its
schedules give, as breakpoints per path, for the drivers that turn them into inputs.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from pneumo.circuit.layout import (
    ADIABATIC,
    CHAMBER,
    GAS,
    ISO6358,
    ISOTHERMAL,
    NODE,
    NOZZLE,
    PATH,
    PIPE,
    PISTON,
    POPPET,
    RESERVOIR,
    SPEAR,
    SPOOL,
    VOLUME,
    WALL,
    PlantArrays,
)
from pneumo.circuit.state import gas_state
from pneumo.components.base import Breakpoints, opening_at

__all__ = ["ADIABATIC", "CHAMBER", "ISOTHERMAL", "RESERVOIR", "VOLUME", "WALL", "Breakpoints",
           "Network", "opening_at"]


# short names of the layout's columns, for readers outside the kernel
NI_KIND, NI_THERMAL, NI_STATE, NI_CYL, NI_AUX = (NODE.i.kind, NODE.i.thermal, NODE.i.state,
                                                 NODE.i.piston, NODE.i.aux)
NF_P, NF_T, NF_V0, NF_AREA = NODE.f.p, NODE.f.T, NODE.f.V0, NODE.f.area
NF_SIDE, NF_HA, NF_TWALL = NODE.f.side, NODE.f.hA, NODE.f.T_wall
EI_A, EI_B, EI_LAW, EI_ONEWAY = PATH.i.a, PATH.i.b, PATH.i.law, PATH.i.one_way
EI_DRIVER, EI_BLOCK = PATH.i.driver, PATH.i.block
IF_C, IF_B, IF_M, IF_DPC, IF_BLAM = (ISO6358.f.C, ISO6358.f.b, ISO6358.f.m, ISO6358.f.dpc,
                                    ISO6358.f.b_lam)
NZ_AREA, NZ_BLAM = NOZZLE.f.area, NOZZLE.f.b_lam
PF_LEN, PF_DIAM = PIPE.f.length, PIPE.f.diameter
CI_NODE_A, CI_NODE_B, CI_STATE, CI_AUX = (PISTON.i.node_a, PISTON.i.node_b, PISTON.i.state,
                                          PISTON.i.aux)
CF_ACAP, CF_AANN, CF_AROD = PISTON.f.A_cap, PISTON.f.A_ann, PISTON.f.A_rod
CF_STROKE, CF_MASS, CF_FC, CF_FS = PISTON.f.stroke, PISTON.f.mass, PISTON.f.F_c, PISTON.f.F_s
CF_FV, CF_P0, CF_VS = PISTON.f.f_v, PISTON.f.p0, PISTON.f.v_s
CF_K_SPRING, CF_F_SPRING = PISTON.f.k_spring, PISTON.f.F_spring
CF_K_LOAD, CF_S_LOAD, CF_REVERSE = PISTON.f.k_load, PISTON.f.s_load, PISTON.f.reverse
CF_BUMP_S_RET, CF_BUMP_K_RET, CF_BUMP_C_RET = (PISTON.f.bump_s_ret, PISTON.f.bump_k_ret,
                                               PISTON.f.bump_c_ret)
CF_BUMP_S_EXT, CF_BUMP_K_EXT, CF_BUMP_C_EXT = (PISTON.f.bump_s_ext, PISTON.f.bump_k_ext,
                                               PISTON.f.bump_c_ext)
QI_STATE, QI_AUX = POPPET.i.state, POPPET.i.aux
EI_SPEAR = PATH.i.spear
SI_PISTON, SF_X_OPEN, SF_X_SHUT = SPEAR.i.piston, SPEAR.f.x_open, SPEAR.f.x_shut
OI_STATE, OI_COMMAND = SPOOL.i.state, SPOOL.i.command
QI_SETPOINT = POPPET.i.setpoint
QF_P0, QF_A_DIAPHRAGM, QF_F_SET = POPPET.f.p0, POPPET.f.A_diaphragm, POPPET.f.F_set
EI_SPOOL, EI_SPOOL_SIDE = PATH.i.spool, PATH.i.spool_side
G_R, G_K, G_RHO0, G_T0 = GAS.f.R, GAS.f.k, GAS.f.rho0, GAS.f.T0


def segments(openings: list[Breakpoints], t0: float, t1: float,
             boundaries: tuple[float, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """Time segments of ``[t0, t1]`` in which every opening is linear, and the openings
    at their ends, shape ``(segments, paths, 2)``: the kernel's opening inputs.

    ``boundaries`` are further times [s] a segment must end at (the integrator never
    steps across a segment boundary).
    """
    times = {t0, t1, *(t for t in boundaries if t0 < t < t1)}
    for bp in openings:
        times.update(t for t, _ in bp if t0 < t < t1)
    seg_t = np.array(sorted(times))
    seg_open = np.zeros((seg_t.size - 1, len(openings), 2))
    for s in range(seg_t.size - 1):
        for e, bp in enumerate(openings):
            seg_open[s, e, 0] = opening_at(bp, float(seg_t[s]), left=False)
            seg_open[s, e, 1] = opening_at(bp, float(seg_t[s + 1]), left=True)
    return seg_t, seg_open


@dataclass(frozen=True)
class Network:
    """Arrays describing one assembled circuit, plus the names to label its signals.

    Attributes
    ----------
    gas : ndarray
        One row of the layout's ``gas`` table.
    node_i, node_f : ndarray
        Int and float columns per node (layout table ``node``).
    edge_i : ndarray
        Int columns per flow path (layout table ``path``).
    iso_f, nozzle_f, pipe_f, linear_f : ndarray
        Parameter blocks of the ISO 6358, nozzle (and seed), pipe and linear laws, one
        row per path of that law (``edge_i[e, EI_BLOCK]``).
    cyl_i, cyl_f : ndarray
        Int and float columns per piston (layout table ``piston``).
    poppet_i, poppet_f : ndarray
        Int and float columns per regulator poppet (layout table ``poppet``).
    spear_i, spear_f : ndarray
        Int and float columns per air-cushion spear (layout table ``spear``); one row
        of -1 and 0 when the plant has none.
    spool_i, spool_f : ndarray
        Int and float columns per proportional valve spool (layout table ``spool``);
        one row of -1 and 0 when the plant has none.
    openings : tuple of Breakpoints
        Openings of every path as its schedule gives them [-].
    force : ndarray
        External load force on every piston when nothing drives it [N].
    y0 : ndarray
        Initial state vector.
    scale : ndarray
        Typical magnitude of every state, for tolerances and finite differences.
    n_dyn : int
        Number of dynamic states; the rest are bookkeeping integrals.
    """

    gas: np.ndarray
    node_i: np.ndarray
    node_f: np.ndarray
    edge_i: np.ndarray
    iso_f: np.ndarray
    nozzle_f: np.ndarray
    pipe_f: np.ndarray
    linear_f: np.ndarray
    cyl_i: np.ndarray
    cyl_f: np.ndarray
    poppet_i: np.ndarray
    poppet_f: np.ndarray
    spear_i: np.ndarray
    spear_f: np.ndarray
    spool_i: np.ndarray
    spool_f: np.ndarray
    openings: tuple[Breakpoints, ...]
    force: np.ndarray
    y0: np.ndarray
    scale: np.ndarray
    n_dyn: int
    node_names: tuple[str, ...] = field(default=())
    edge_names: tuple[str, ...] = field(default=())
    cyl_names: tuple[str, ...] = field(default=())
    poppet_names: tuple[str, ...] = field(default=())
    state_names: tuple[str, ...] = field(default=())
    state_units: tuple[str, ...] = field(default=())
    t_end: float = 1.0

    def initial_mode(self) -> np.ndarray:
        """Hybrid modes at the start (0: at rest), as the solvers take them."""
        return np.zeros(self.cyl_i.shape[0], dtype=np.int64)

    @property
    def n_state(self) -> int:
        """Length of the state vector, bookkeeping included."""
        return int(self.y0.size)

    def path_indices(self, valve: str, paths: Iterable[str]) -> list[int]:
        """The rows of a valve's ``paths`` (in that order) in the path table."""
        return [self.edge_names.index(f"{valve}.{path}") for path in paths]

    def gas_state(self, i: int, y: np.ndarray) -> tuple[float, float]:
        """Pressure [Pa] and temperature [K] of node ``i`` in state ``y``, as the kernel
        computes them (a reservoir's are fixed); see :func:`pneumo.circuit.state.gas_state`."""
        p, T = gas_state(i, y, self.plant_arrays())
        return float(p), float(T)

    def plant_arrays(self) -> PlantArrays:
        """The tables as the kernel takes them: one bundle."""
        return PlantArrays(self.gas, self.node_i, self.node_f, self.edge_i, self.iso_f,
                           self.nozzle_f,
                           self.pipe_f, self.linear_f, self.cyl_i, self.cyl_f, self.poppet_i,
                           self.poppet_f, self.spear_i, self.spear_f, self.spool_i,
                           self.spool_f)

    def scheduled_segments(self, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
        """The schedules' openings over ``[t0, t1]`` as the kernel's segment inputs."""
        return segments(list(self.openings), t0, t1)
