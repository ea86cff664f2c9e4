"""A node's gas state read from the state vector by the plant layout.

One function for every reader outside the integration (the control loops' sensors,
the plant's outputs), in the subset numba compiles, so that the compiled control
loop and Python read the same pressure from the same state.
"""

from __future__ import annotations

import numpy as np

from pneumo._jit import jitable
from pneumo.circuit.layout import CHAMBER, GAS, ISOTHERMAL, NODE, PISTON, RESERVOIR, PlantArrays
from pneumo.physics.gas import pressure_from_energy, temperature_from_energy

_NI, _NF, _BI, _BF, _GF = NODE.i, NODE.f, PISTON.i, PISTON.f, GAS.f


@jitable
def gas_state(i: int, y: np.ndarray, P: PlantArrays) -> tuple[float, float]:
    """Pressure [Pa] and temperature [K] of node ``i`` in state ``y`` (a reservoir's are
    fixed; a chamber's volume follows its piston; an isothermal volume is at its wall
    temperature)."""
    if P.node_i[i, _NI.kind] == RESERVOIR:
        return P.node_f[i, _NF.p], P.node_f[i, _NF.T]
    V = P.node_f[i, _NF.V0]
    if P.node_i[i, _NI.kind] == CHAMBER:
        c = P.node_i[i, _NI.piston]
        x = y[P.piston_i[c, _BI.state]]
        travel = x if P.node_f[i, _NF.side] > 0 else P.piston_f[c, _BF.stroke] - x
        V += P.node_f[i, _NF.area] * travel
    s = P.node_i[i, _NI.state]
    m, U = y[s], y[s + 1]
    R, k = P.gas[_GF.R], P.gas[_GF.k]
    if P.node_i[i, _NI.thermal] == ISOTHERMAL:
        T = P.node_f[i, _NF.T_wall]
        return m * R * T / V, T
    return pressure_from_energy(U, V, k), temperature_from_energy(U, m, R / (k - 1.0))
