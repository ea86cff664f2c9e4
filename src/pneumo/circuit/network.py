"""The flat numeric description of a circuit that the solvers integrate.

Assembly turns components into these arrays once; the kernel functions read
them and nothing else.  Column positions are module constants so that the
compiled kernel sees them as literals.

The cylinder table holds every moving body: pistons (kind PISTON) and the
closing elements of pressure reducing valves (kind POPPET, whose "stroke" is
the lift limit, "cap area" the diaphragm, node A the working chamber and node
B the inlet).  A single-acting cylinder has no node B (-1): its rod side
breathes to the ambient.

State vector layout: for every moving body ``x, v``; for every gas volume ``m, U``;
then the bookkeeping integrals (nothing depends on them): for every reservoir
the mass and enthalpy it delivered, for every volume the heat received and the
work done by the gas, for every cylinder the friction and load work.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# node kinds
RESERVOIR = 0
VOLUME = 1
CHAMBER = 2

# thermal models of a volume
ADIABATIC = 0
ISOTHERMAL = 1
WALL = 2

# node_i columns
NI_KIND = 0
NI_THERMAL = 1
NI_STATE = 2  # index of m (U follows); -1 for a reservoir
NI_CYL = 3  # cylinder index of a chamber, -1 otherwise
NI_AUX = 4  # first bookkeeping index
NI_COLS = 5

# node_f columns
NF_P = 0  # reservoir pressure [Pa]
NF_T = 1  # reservoir temperature, or initial temperature of a volume [K]
NF_V0 = 2  # fixed volume, or dead volume of a chamber [m^3]
NF_AREA = 3  # piston area acting on a chamber [m^2]
NF_SIDE = 4  # +1: V grows with x (cap side); -1: V shrinks with x (rod side)
NF_HA = 5  # wall heat conductance [W/K]
NF_TWALL = 6  # wall temperature [K]
NF_COLS = 7

# edge_i columns
EI_A = 0
EI_B = 1
EI_LAW = 2
EI_ONEWAY = 3  # 1: flow only from a to b (check valve), 0: both ways
EI_DRIVER = 4  # moving body whose lift scales the opening (regulator poppet), -1 none
EI_COLS = 5

# edge_f columns
EF_C = 0
EF_B = 1
EF_M = 2
EF_DPC = 3
EF_AREA = 4
EF_BLAM = 5
EF_LEN = 6  # pipe length [m]
EF_DIAM = 7  # pipe inner diameter [m]
EF_G = 8  # gain of a linearised resistance [kg/(s Pa)]
EF_LIFT = 9  # lift of the driving body at full opening [m]
EF_COLS = 10

# cyl_i columns
CI_NODE_A = 0
CI_NODE_B = 1
CI_STATE = 2  # index of x (v follows)
CI_AUX = 3  # friction work, then load work
CI_KIND = 4  # PISTON or POPPET
CI_COLS = 5

# kinds of moving body
PISTON = 0  # a cylinder's piston: hybrid stick/slip, end-stop events
POPPET = 1  # a regulator's closing element: smooth, stops are stiff contacts

# cyl_f columns
CF_ACAP = 0
CF_AANN = 1
CF_AROD = 2
CF_STROKE = 3
CF_MASS = 4
CF_FC = 5
CF_FS = 6
CF_FV = 7
CF_FEXT = 8
CF_P0 = 9
CF_VS = 10  # Stribeck velocity [m/s], 0 for none
CF_K_SPRING = 11  # return spring rate (piston) or poppet spring rate [N/m]
CF_F_SPRING = 12  # return spring preload at x = 0 (piston) or set force (poppet) [N]
CF_K_LOAD = 13  # load spring stiffness Cs [N/m]
CF_S_LOAD = 14  # load spring engagement position s_Cs [m]
CF_K_STOP = 15  # poppet contact stiffness [N/m]
CF_C_STOP = 16  # poppet contact damping [N s/m]
CF_REVERSE = 17  # 1: the solver hands back control when this piston reaches an end stop
CF_COLS = 18

# gas array
G_R = 0
G_K = 1
G_RHO0 = 2
G_T0 = 3
G_COLS = 4


def scheduled_openings(seg_t: np.ndarray, seg_open: np.ndarray, t: float,
                       left: bool = False) -> np.ndarray:
    """Opening of every restriction at ``t`` from the segment tables [-].

    Right-continuous at a segment boundary; ``left`` takes the limit from before ``t``.
    """
    idx = int(np.searchsorted(seg_t, t, side="left" if left else "right")) - 1
    idx = min(max(idx, 0), seg_open.shape[0] - 1)
    ta, tb = seg_t[idx], seg_t[idx + 1]
    o0, o1 = seg_open[idx, :, 0], seg_open[idx, :, 1]
    if tb <= ta:
        return o0.copy()
    return o0 + (o1 - o0) * (min(max(t, ta), tb) - ta) / (tb - ta)


@dataclass(frozen=True)
class Network:
    """Arrays describing one assembled circuit, plus the names to label its signals.

    Attributes
    ----------
    gas : ndarray
        ``[R, k, rho0, T0]``: gas constant [J/(kg K)], cp/cv [-], reference density
        [kg/m^3] and temperature [K] of the flow laws.
    node_i, node_f : ndarray
        Integer and float columns per node (see the ``NI_*`` and ``NF_*`` constants).
    edge_i, edge_f : ndarray
        Integer and float columns per restriction (``EI_*``, ``EF_*``).
    cyl_i, cyl_f : ndarray
        Integer and float columns per cylinder (``CI_*``, ``CF_*``).
    seg_t : ndarray
        Boundaries of the time segments between which every opening is linear [s].
    seg_open : ndarray
        Opening of every restriction at the start and end of every segment,
        shape ``(segments, edges, 2)`` [-].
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
    edge_f: np.ndarray
    cyl_i: np.ndarray
    cyl_f: np.ndarray
    seg_t: np.ndarray
    seg_open: np.ndarray
    y0: np.ndarray
    scale: np.ndarray
    n_dyn: int
    node_names: tuple[str, ...] = field(default=())
    edge_names: tuple[str, ...] = field(default=())
    cyl_names: tuple[str, ...] = field(default=())
    state_names: tuple[str, ...] = field(default=())
    t_end: float = 1.0
    #: hybrid mode of every moving body at ``seg_t[0]`` (None: all at rest)
    mode0: np.ndarray | None = None

    def initial_mode(self) -> np.ndarray:
        """Hybrid modes at the start (0 at rest), as the solvers take them."""
        if self.mode0 is not None:
            return self.mode0.astype(np.int64).copy()
        return np.zeros(self.cyl_i.shape[0], dtype=np.int64)

    @property
    def n_state(self) -> int:
        """Length of the state vector, bookkeeping included."""
        return int(self.y0.size)

    def kernel_args(
        self,
    ) -> tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
        np.ndarray, np.ndarray,
    ]:
        """The arrays in the order every kernel function takes them."""
        return (
            self.gas,
            self.node_i,
            self.node_f,
            self.edge_i,
            self.edge_f,
            self.cyl_i,
            self.cyl_f,
            self.seg_t,
            self.seg_open,
        )
