"""The partial derivatives of every physics law against central finite differences, in every
regime (choked, subsonic, laminar, stuck, at a stop)."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from pneumo.physics import cushion, fanno, flow, gas, lines, mechanics, pipeflow, spool
from pneumo.physics.pipe_partials import (
    fanno_pipe_flow_partials,
    isothermal_pipe_flow_partials,
    segment_flow_rate_partials,
)

R_GAS, K_GAS, RHO0, T0 = 287.05, 1.4, 1.185, 293.15


def _fd(func: Callable[..., float], args: tuple[float, ...], i: int, rel: float = 1e-6
        ) -> float:
    """Central difference of ``func`` by its argument ``i``."""
    h = rel * max(abs(args[i]), 1e-12)
    up = list(args)
    down = list(args)
    up[i] += h
    down[i] -= h
    return (func(*up) - func(*down)) / (2.0 * h)


def _close(analytic: float, numeric: float, scale: float, rtol: float = 1e-5) -> None:
    assert abs(analytic - numeric) <= rtol * abs(scale) + 1e-300, (analytic, numeric)


# pressure pairs in each regime of the valve laws: choked, subsonic, laminar
ISO_REGIMES = {"choked": (7e5, 1e5), "subsonic": (7e5, 5e5), "laminar": (7e5, 6.995e5)}


@pytest.mark.parametrize("regime", sorted(ISO_REGIMES))
@pytest.mark.parametrize("m, dpc", [(0.5, 0.0), (0.62, 3e3)])
def test_iso6358_partials(regime: str, m: float, dpc: float) -> None:
    p1, p2 = ISO_REGIMES[regime]
    if regime == "laminar" and dpc > 0.0:
        p2 = p1 - dpc - 2.0  # inside the linear region ahead of the cracking limit
    args = (p1, 310.0, p2, 1e-8, 0.3, m, dpc, RHO0, T0, 0.999)
    q, dp1, dT1, dp2 = flow.iso6358_mass_flow_partials(*args)
    assert q == pytest.approx(flow.iso6358_mass_flow(*args), rel=1e-12)
    assert q > 0.0
    # near the cracking limit the line is steep: the slope itself sets the scale
    scale = q / p1 + abs(dp2)
    _close(dp1, _fd(flow.iso6358_mass_flow, args, 0), scale)
    _close(dT1, _fd(flow.iso6358_mass_flow, args, 1), q / 310.0)
    _close(dp2, _fd(flow.iso6358_mass_flow, args, 2), scale)
    if regime == "choked":
        assert dp2 == 0.0


def test_iso6358_partials_closed() -> None:
    """Below the cracking pressure and with no pressure difference there is no flow."""
    assert flow.iso6358_mass_flow_partials(7e5, 293.0, 6.99e5, 1e-8, 0.3, 0.5, 2e3) == (
        0.0, 0.0, 0.0, 0.0)
    assert flow.iso6358_mass_flow_partials(5e5, 293.0, 5.1e5, 1e-8, 0.3) == (0.0,) * 4


@pytest.mark.parametrize("p2", [1e5, 5e5, 6.998e5])
def test_nozzle_partials(p2: float) -> None:
    args = (7e5, 310.0, p2, 1e-6, K_GAS, R_GAS, 0.999)
    q, dp1, dT1, dp2 = flow.nozzle_mass_flow_partials(*args)
    assert q == pytest.approx(flow.nozzle_mass_flow(*args), rel=1e-14)
    _close(dp1, _fd(flow.nozzle_mass_flow, args, 0), q / 7e5)
    _close(dT1, _fd(flow.nozzle_mass_flow, args, 1), q / 310.0)
    _close(dp2, _fd(flow.nozzle_mass_flow, args, 2), q / 7e5)


@pytest.mark.parametrize("p2", [1e5, 6.998e5])
def test_seed_partials(p2: float) -> None:
    args = (7e5, 310.0, p2, 1e-6, R_GAS, 0.999)
    q, dp1, dT1, dp2 = flow.seed_mass_flow_partials(*args)
    assert q == pytest.approx(flow.seed_mass_flow(*args), rel=1e-14)
    _close(dp1, _fd(flow.seed_mass_flow, args, 0), q / 7e5)
    _close(dT1, _fd(flow.seed_mass_flow, args, 1), q / 310.0)
    _close(dp2, _fd(flow.seed_mass_flow, args, 2), q / 7e5)


@pytest.mark.parametrize("law", [flow.LAW_ISO6358, flow.LAW_NOZZLE, flow.LAW_SEED])
@pytest.mark.parametrize("pa, pb", [(6e5, 2e5), (2e5, 6e5), (3e5, 2.9995e5)])
def test_restriction_partials_both_directions(law: int, pa: float, pb: float) -> None:
    args = (law, pa, 300.0, pb, 340.0, 1e-8, 0.3, 0.5, 0.0, 1e-6, RHO0, T0, 0.999, K_GAS,
            R_GAS)

    def q_of(*a: float) -> float:
        return flow.restriction_flow(*a)[0]

    q, T, dpa, dTa, dpb, dTb = flow.restriction_flow_partials(*args)
    assert q == pytest.approx(flow.restriction_flow(*args)[0], rel=1e-12)
    assert flow.restriction_flow(*args)[1] == T
    scale = abs(q) / max(pa, pb)
    for index, value in ((1, dpa), (3, dpb)):
        _close(value, _fd(q_of, args, index), scale)
    for index, value in ((2, dTa), (4, dTb)):
        _close(value, _fd(q_of, args, index), abs(q) / 300.0)
    # the side the gas leaves is the only temperature that counts
    assert (dTb if pa > pb else dTa) == 0.0


def test_linear_partials() -> None:
    args = (6e5, 5e5, 1e-7, 2e4)
    q, d1, d2 = lines.linear_mass_flow_partials(*args)
    assert q == lines.linear_mass_flow(*args)
    _close(d1, _fd(lines.linear_mass_flow, args, 0), 1e-7)
    _close(d2, _fd(lines.linear_mass_flow, args, 1), 1e-7)
    # not cracked: no flow, no slope
    assert lines.linear_mass_flow_partials(6e5, 5.9e5, 1e-7, 2e4) == (0.0, 0.0, 0.0)


def test_viscosity_slope() -> None:
    T = 310.0
    numeric = _fd(lambda t: math.log(lines.air_viscosity(t)), (T,), 0)
    _close(lines.air_viscosity_log_slope(T), numeric, 1e-3)


def test_volume_partials() -> None:
    U, V, m, cv = 250.0, 1e-3, 2.5e-3, 717.6
    dp_dU, dp_dV = gas.pressure_from_energy_partials(U, V, K_GAS)
    _close(dp_dU, _fd(gas.pressure_from_energy, (U, V, K_GAS), 0), dp_dU)
    _close(dp_dV, _fd(gas.pressure_from_energy, (U, V, K_GAS), 1), dp_dV)
    dT_dU, dT_dm = gas.temperature_from_energy_partials(U, m, cv)
    _close(dT_dU, _fd(gas.temperature_from_energy, (U, m, cv), 0), dT_dU)
    _close(dT_dm, _fd(gas.temperature_from_energy, (U, m, cv), 1), dT_dm)
    _close(gas.wall_heat_flow_slope(2.0), _fd(gas.wall_heat_flow, (2.0, 293.0, 300.0), 2), 2.0)


@pytest.mark.parametrize("v, v_s", [(0.004, 0.01), (-0.02, 0.01), (0.3, 0.0)])
def test_friction_slope(v: float, v_s: float) -> None:
    direction = 1.0 if v > 0 else -1.0
    args = (v, direction, 60.0, 90.0, v_s, 50.0)
    _close(mechanics.stribeck_friction_slope(*args),
           _fd(mechanics.stribeck_friction, args, 0), 1e3)


@pytest.mark.parametrize("x", [0.1, 0.3])
def test_spring_slope(x: float) -> None:
    numeric = _fd(lambda x_: float(mechanics.spring_force(x_, 200.0, 10.0, 1000.0, 0.25)),
                  (x,), 0)
    _close(mechanics.spring_force_slope(x, 200.0, 1000.0, 0.25), numeric, 1e3)


# lift and velocity: free, on the seat (damping fading in, full), at the lift limit,
# and on the seat while leaving it so fast that the contact force clips to zero
POPPET_STATES = [(1e-3, 0.01), (-0.5e-6, -0.02), (-3e-6, -0.02), (2.003e-3, 0.05),
                 (2.0005e-3, 0.01), (-3e-6, 0.5)]


@pytest.mark.parametrize("y, w", POPPET_STATES)
def test_poppet_partials(y: float, w: float) -> None:
    def force(p_out: float, y_: float, w_: float) -> float:
        return mechanics.poppet_force(p_out, 1e5, 1e-3, 600.0, 1e4, y_, w_, 2e-3, 1e7, 1e3)

    dp, dy_, dw = mechanics.poppet_force_partials(y, w, 2e-3, 1e4, 1e-3, 1e7, 1e3)
    args = (6e5, y, w)
    _close(dp, _fd(force, args, 0), 1e-3)
    _close(dy_, _fd(force, args, 1, rel=1e-4), 1e7)
    _close(dw, _fd(force, args, 2), 1e3)


@pytest.mark.parametrize("x, v", [(0.399, 0.1), (0.3995, -2.0), (0.0005, -0.1), (0.2, 0.1)])
def test_bumper_partials(x: float, v: float) -> None:
    args = (x, v, 0.4, 0.002, 1e6, 200.0, 0.002, 2e6, 300.0)
    dx, dv = cushion.bumper_force_partials(*args)
    _close(dx, _fd(cushion.bumper_force, args, 0, rel=1e-7), 2e6)
    _close(dv, _fd(cushion.bumper_force, args, 1, rel=1e-7), 300.0)


@pytest.mark.parametrize("x", [0.2, 0.383, 0.395])
def test_spear_slope(x: float) -> None:
    args = (x, 0.38, 0.39)
    _close(cushion.spear_opening_slope(*args), _fd(cushion.spear_opening, args, 0), 100.0)


@pytest.mark.parametrize("s, side, overlap", [(0.5, 1.0, 0.1), (-0.3, -1.0, -0.05),
                                              (0.05, 1.0, 0.1), (0.99, 1.0, 0.0)])
def test_spool_opening_slope(s: float, side: float, overlap: float) -> None:
    args = (s, side, overlap, 0.01)
    _close(spool.spool_opening_slope(*args), _fd(spool.spool_opening, args, 0), 1.0)


# pipe laws: laminar, transitional, turbulent and choked
PIPE_CASES = [
    (2.0e5, 1.9999e5, 0.01, 2.0),     # laminar
    (2.0e5, 1.9995e5, 0.006, 2.0),    # between laminar and turbulent
    (3.0e5, 2.7e5, 0.008, 2.0),       # turbulent, subsonic
    (7.0e5, 1.0e5, 0.01, 2.0),        # choked
]


@pytest.mark.parametrize("p1, p2, d, L", PIPE_CASES)
def test_isothermal_pipe_partials(p1: float, p2: float, d: float, L: float) -> None:
    def q_of(p1_: float, p2_: float, T: float, mu: float) -> float:
        return pipeflow.isothermal_pipe_flow(p1_, p2_, T, d, L, 1.5e-6, mu, R_GAS)

    args = (p1, p2, 300.0, 1.85e-5)
    q = q_of(*args)
    partials = isothermal_pipe_flow_partials(q, p1, p2, 300.0, d, L, 1.5e-6, 1.85e-5, R_GAS)
    scales = (q / (p1 - p2), q / (p1 - p2), q / 300.0, q / 1.85e-5)
    for i in range(4):
        _close(partials[i], _fd(q_of, args, i, rel=1e-7), scales[i], rtol=1e-4)


@pytest.mark.parametrize("p1, p2, d, L", PIPE_CASES)
def test_fanno_pipe_partials(p1: float, p2: float, d: float, L: float) -> None:
    def q_of(p1_: float, p2_: float, T: float, mu: float) -> float:
        return fanno.fanno_pipe_flow(p1_, p2_, T, d, L, 1.5e-6, mu, K_GAS, R_GAS)

    args = (p1, p2, 300.0, 1.85e-5)
    q = q_of(*args)
    partials = fanno_pipe_flow_partials(q, p1, p2, 300.0, d, L, 1.5e-6, 1.85e-5, K_GAS,
                                        R_GAS)
    scales = (q / (p1 - p2), q / (p1 - p2), q / 300.0, q / 1.85e-5)
    # the root is found to about 1e-12 in ln G: steps well above that noise
    steps = (1e-7, 1e-7, 3e-3, 1e-3)
    for i in range(4):
        _close(partials[i], _fd(q_of, args, i, rel=steps[i]), scales[i], rtol=1e-3)


# segment flows: at rest, laminar, turbulent both ways, choked both ways
SEGMENT_CASES = [(0.0, 3e5, 2.9e5), (2e-5, 3e5, 2.99e5), (0.02, 5e5, 4e5), (-0.02, 4e5, 5e5),
                 (0.05, 7e5, 1e5), (-0.05, 1e5, 7e5)]


@pytest.mark.parametrize("q, pa, pb", SEGMENT_CASES)
def test_segment_flow_rate_partials(q: float, pa: float, pb: float) -> None:
    def rate(q_: float, pa_: float, pb_: float, T: float, mu: float) -> float:
        return pipeflow.segment_flow_rate(q_, pa_, pb_, T, 0.008, 0.5, 1.5e-6, mu, R_GAS)

    args = (q, pa, pb, 300.0, 1.85e-5)
    out = segment_flow_rate_partials(q, pa, pb, 300.0, 0.008, 0.5, 1.5e-6, 1.85e-5, R_GAS)
    assert out[0] == pytest.approx(rate(*args), rel=1e-12, abs=1e-12)
    area = 0.25 * math.pi * 0.008**2
    scales = (abs(out[1]) + 1.0, area / 0.5, area / 0.5, abs(out[4]) + 1e-9,
              abs(out[5]) + 1e-9)
    for i in range(5):
        step = 1e-7 if args[i] != 0.0 else 1.0
        if args[i] == 0.0:
            # at zero flow: a small absolute step, laminar on both sides
            up = list(args)
            down = list(args)
            up[i], down[i] = 1e-9, -1e-9
            numeric = (rate(*up) - rate(*down)) / 2e-9
        else:
            numeric = _fd(rate, args, i, rel=step)
        _close(out[i + 1], numeric, scales[i], rtol=1e-4)


@pytest.mark.parametrize("law", [flow.LAW_ISO6358, flow.LAW_NOZZLE, flow.LAW_SEED])
def test_restriction_slopes_at_equal_pressures(law: int) -> None:
    """No flow at equal pressures, but the slope of the laminar line (a one-sided one: the
    gas carries the temperature of the side it would leave)."""
    args = (law, 3e5, 300.0, 3e5, 340.0, 1e-8, 0.3, 0.5, 0.0, 1e-6, RHO0, T0, 0.999, K_GAS,
            R_GAS)
    q, _, dpa, _, dpb, _ = flow.restriction_flow_partials(*args)
    h = 1e-3
    up = list(args)
    up[1] += h
    forward = flow.restriction_flow(*up)[0] / h
    assert q == 0.0
    assert dpa == pytest.approx(forward, rel=1e-5)
    assert dpb == pytest.approx(-dpa, rel=1e-12)


@pytest.mark.parametrize("adiabatic", [False, True])
def test_pipe_slopes_at_equal_pressures(adiabatic: bool) -> None:
    """At equal pressures the pipe laws' slope is the Hagen-Poiseuille one, the isothermal
    law's (at low Mach number the adiabatic law is isothermal; fanno_pipe_flow itself
    fails at a pressure difference this small)."""
    p, d, L, mu = 3e5, 0.01, 1.0, 1.85e-5
    h = 0.01
    forward = pipeflow.isothermal_pipe_flow(p + h, p, 300.0, d, L, 0.0, mu, R_GAS) / h
    if adiabatic:
        slope = fanno_pipe_flow_partials(0.0, p, p, 300.0, d, L, 0.0, mu, K_GAS, R_GAS)[0]
    else:
        slope = isothermal_pipe_flow_partials(0.0, p, p, 300.0, d, L, 0.0, mu, R_GAS)[0]
    assert slope == pytest.approx(forward, rel=1e-4)
