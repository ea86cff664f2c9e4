"""The kernel's analytic Jacobian against finite differences of the right-hand side, on every
example at states of its own run (tests/test_partials.py checks each law on its own)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo.circuit.layout import Inputs
from pneumo.solvers import kernel
from pneumo.solvers.fast import FastSolver
from pneumo.solvers.jacobian import finite_difference_jacobian, jacobian

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCENARIOS = sorted(p.relative_to(EXAMPLES).as_posix() for p in EXAMPLES.rglob("*.toml"))
#: states checked per example
STATES = 3


def _generic(y: np.ndarray, net: pneumo.circuit.network.Network, rng: np.random.Generator
             ) -> np.ndarray:
    """The state with every volume's mass and energy moved by a part in 10^4: two volumes
    at exactly one pressure (a kink: the gas would carry either side's temperature) are
    then no longer so, while pistons, poppets and spools keep their positions."""
    out = y.copy()
    P = net.plant_arrays()
    for i in range(P.node_i.shape[0]):
        s = P.node_i[i, kernel.NI.state]
        if P.node_i[i, kernel.NI.kind] != kernel.RESERVOIR:
            out[s] *= 1.0 + 1e-4 * rng.uniform(-1.0, 1.0)
            out[s + 1] *= 1.0 + 1e-4 * rng.uniform(-1.0, 1.0)
    return out


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_analytic_jacobian_matches_finite_differences(scenario: str) -> None:
    """Every entry of df/dy (scaled by the states' scales, relative to its row's largest,
    or to a billionth of the row's state scale per second) and of df/dt agrees with a
    central, forward or backward difference to 1e-3: at a kink of the equations the
    analytic slope is one of the one-sided ones."""
    net = pneumo.load(EXAMPLES / scenario).network
    u = Inputs(*net.scheduled_segments(0.0, net.t_end), net.force)
    raw = FastSolver().solve(net, u, net.y0, net.initial_mode(), 0.0, net.t_end, 1e-6, 1e-3)
    P = net.plant_arrays()
    n, n_dyn = net.n_state, net.n_dyn
    scale = np.append(net.scale[:n_dyn], 1.0)
    # a rate of a billionth of a state's scale per second is round-off, not a slope
    floor = 1e-9 * net.scale[:, None]
    rng = np.random.default_rng(1)
    checked = 0
    for r in np.linspace(1, raw.t.size - 2, STATES).astype(int):
        t, mode = float(raw.t[r]), raw.mode[r].copy()
        seg = kernel.segment_of(t, u.seg_t, 0)
        y = _generic(raw.y[r], net, rng)
        J, fx, D = np.zeros((n, n)), np.zeros(n), np.zeros((6, n))
        jacobian(seg, t, y, mode, P, u, kernel.new_work(P), J, fx, D, n_dyn)
        analytic = np.hstack([J[:, :n_dyn], fx[:, None]]) * scale
        error = np.full(analytic.shape, np.inf)
        # both a step of the state's own size (where the equations are strongly nonlinear,
        # a small chamber) and one of its scale (where a state sits near zero, a lift)
        for side, floor_scale in ((0, net.scale), (1, net.scale), (-1, net.scale),
                                  (0, 1e6 * net.scale)):
            Jf, fxf = finite_difference_jacobian(seg, t, y, mode, P, u, n_dyn, floor_scale,
                                                 side)
            numeric = np.hstack([Jf[:, :n_dyn], fxf[:, None]]) * scale
            row = np.maximum(np.abs(numeric).max(axis=1, keepdims=True), floor)
            error = np.minimum(error, np.abs(analytic - numeric) / row)
        worst = np.unravel_index(np.argmax(error), error.shape)
        # 1e-3: a state within a difference step of a law's regime boundary (the ISO
        # laminar line meets the subsonic curve with a kink) is not at the kink itself
        assert error.max() < 1e-3, (t, worst, analytic[worst])
        # the columns of the bookkeeping states are zero: nothing depends on them
        assert not J[:, n_dyn:].any()
        checked += 1
    assert checked == STATES
