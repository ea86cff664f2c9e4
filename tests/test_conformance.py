"""One conformance harness for every flow path of every built-in scenario.

At every recorded instant each restriction's flow goes from the higher to the
lower pressure, never exceeds its choked limit, is antisymmetric in its two
sides, and carries the temperature of the side it leaves.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import pneumo
from pneumo.circuit import network as nw
from pneumo.physics.flow import restriction_flow

SCENARIOS = [f"S{i}" for i in range(1, 10)]


def _node_series(result: pneumo.Result, net: nw.Network, i: int) -> tuple[np.ndarray, np.ndarray]:
    if net.node_i[i, nw.NI_KIND] == nw.RESERVOIR:
        ones = np.ones_like(result.t)
        return net.node_f[i, nw.NF_P] * ones, net.node_f[i, nw.NF_T] * ones
    name = net.node_names[i]
    return result[f"{name}.p"], result[f"{name}.T"]


@pytest.fixture(scope="module", params=SCENARIOS)
def run(request: pytest.FixtureRequest) -> tuple[pneumo.Simulation, pneumo.Result]:
    sim = pneumo.load(request.param)
    return sim, sim.run()


def test_every_path_conforms(run: tuple[pneumo.Simulation, pneumo.Result]) -> None:
    sim, result = run
    net = sim.network
    R, k, rho0, T0 = net.gas
    checked = 0
    for e, name in enumerate(net.edge_names):
        a, b, law = (int(v) for v in net.edge_i[e, :3])
        C, b_crit, m, dpc, area, b_lam = net.edge_f[e, :6]
        pa, Ta = _node_series(result, net, a)
        pb, Tb = _node_series(result, net, b)
        q = result[f"{name}.qm"]
        opening = result[f"{name}.opening"]
        for r in range(0, result.t.size, max(1, result.t.size // 200)):
            # from high to low pressure
            assert q[r] * (pa[r] - pb[r]) >= 0.0
            p_up, T_up = (pa[r], Ta[r]) if pa[r] >= pb[r] else (pb[r], Tb[r])
            limit = opening[r] * C * rho0 * p_up * math.sqrt(T0 / T_up)
            assert abs(q[r]) <= limit * (1 + 1e-12)
            args = (C * opening[r], b_crit, m, dpc, area * opening[r], rho0, T0, b_lam, k, R)
            q_ab, T_ab = restriction_flow(law, pa[r], Ta[r], pb[r], Tb[r], *args)
            q_ba, T_ba = restriction_flow(law, pb[r], Tb[r], pa[r], Ta[r], *args)
            assert q_ab == -q_ba
            if pa[r] != pb[r]:
                assert T_ab == T_ba == (Ta[r] if pa[r] > pb[r] else Tb[r])
            assert q_ab == pytest.approx(q[r], rel=1e-12, abs=1e-18)
            checked += 1
    assert checked > 0


def test_choked_limit_is_reached(run: tuple[pneumo.Simulation, pneumo.Result]) -> None:
    """Filling from the supply starts choked: the flow equals the choked limit exactly."""
    sim, result = run
    net = sim.network
    _, _, rho0, T0 = net.gas
    reached = False
    for e, name in enumerate(net.edge_names):
        a, b, _ = (int(v) for v in net.edge_i[e, :3])
        C, b_crit = net.edge_f[e, 0], net.edge_f[e, 1]
        pa, Ta = _node_series(result, net, a)
        pb, Tb = _node_series(result, net, b)
        q = result[f"{name}.qm"]
        o = result[f"{name}.opening"]
        for r in range(result.t.size):
            hi, lo, T_up = (pa[r], pb[r], Ta[r]) if pa[r] >= pb[r] else (pb[r], pa[r], Tb[r])
            if o[r] == 1.0 and lo / hi <= b_crit:
                assert abs(q[r]) == pytest.approx(C * rho0 * hi * math.sqrt(T0 / T_up), rel=1e-12)
                reached = True
    assert reached


@pytest.mark.parametrize("name, node, reservoir",
                         [("S1", "cylinder.A", "supply"), ("S1", "cylinder.B", "exhaust"),
                          ("S2", "cylinder.A", "supply"), ("S6", "cylinder.B", "exhaust"),
                          ("S7", "cylinder.B", "supply"), ("S7", "cylinder.A", "exhaust"),
                          ("S8", "cylinder.A", "supply")])
def test_steady_state_reaches_the_reservoir(name: str, node: str, reservoir: str) -> None:
    sim = pneumo.load(name, ["simulation.t_end='3 s'"])
    result = sim.run()
    index = sim.network.node_names.index(reservoir)
    p_res = sim.network.node_f[index, nw.NF_P]
    assert result[f"{node}.p"][-1] == pytest.approx(p_res, rel=1e-6)
    assert result["cylinder.v"][-1] == 0.0
