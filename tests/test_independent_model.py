"""An independent implementation of the reference scenarios, written from the benchmark README.

It shares nothing with pneumo but the numbers of the scenario definition: the
ISO 6358 law is written out again, the chambers use the pressure form of the
energy balance (PHYSICS.md section 2) with p and m as states instead of pneumo's
m and U, and scipy's LSODA integrates phase by phase (rest, sliding) between
events it locates itself.  pneumo's figures must agree with it within the
benchmark README's tolerances (tightened here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pneumo

R, K = 287.05, 1.4
P0, T0 = 1.0e5, 293.15
PS, TS = 7.0e5, 293.15
C, B, RHO0, B_LAM = 4.0e-8, 0.3, 1.185, 0.999
D, DR, L, V0 = 0.080, 0.036, 0.400, 5.0e-5
A_CAP = math.pi * D**2 / 4
A_ROD = math.pi * DR**2 / 4
A_ANN = A_CAP - A_ROD


@dataclass(frozen=True)
class Case:
    mass: float = 5.0
    coulomb: float = 40.0
    static: float = 40.0
    viscous: float = 0.0
    force: float = 0.0
    pB0: float = PS
    isothermal: bool = False
    t_end: float = 1.0
    retract: bool = False  # valve in 'retract': A exhausts, B from the supply, from x = L
    heat: float = 0.0  # wall heat conductance of each chamber [W/K], wall at T0
    C_exhaust: float = C  # conductance of the path the exhausting chamber vents through
    centre_at: float | None = None  # 5/3 closed centre from this time on: all paths shut
    tank: float | None = None  # supply from a closed adiabatic tank of this volume [m^3]


CASES = {
    "S1": Case(),
    "S2": Case(isothermal=True),
    "S6": Case(mass=20.0, coulomb=60.0, static=90.0, viscous=50.0, force=800.0, t_end=1.5),
    "S3": Case(tank=2.0e-3),
    "S4": Case(centre_at=0.12),
    "S5": Case(C_exhaust=0.4e-8, t_end=2.0),
    "S7": Case(retract=True),
    "S8": Case(pB0=P0),
    "S9": Case(heat=2.0, t_end=1.5),
}


def iso_flow(p1: float, T1: float, p2: float, C: float = C) -> float:
    """ISO 6358 (m = 0.5) with the laminar line above r = 0.999, from 1 to 2, p1 >= p2."""
    r = p2 / p1
    q_choked = C * RHO0 * p1 * math.sqrt(T0 / T1)
    if r <= B:
        return q_choked
    if r <= B_LAM:
        return q_choked * math.sqrt(1 - ((r - B) / (1 - B)) ** 2)
    return q_choked * math.sqrt(1 - ((B_LAM - B) / (1 - B)) ** 2) * (1 - r) / (1 - B_LAM)


def chamber_rates(p: float, m: float, V: float, dV: float, p_other: float, T_other: float,
                  case: Case, conductance: float) -> tuple[float, float, float]:
    """dp/dt, dm/dt of a chamber joined by one open path (or none) to a reservoir, and
    the temperature of the gas on that path."""
    T = p * V / (m * R)
    if conductance == 0.0:
        q_in, heat_in = 0.0, T
    elif p_other >= p:
        q_in, heat_in = iso_flow(p_other, T_other, p, conductance), T_other
    else:
        q_in, heat_in = -iso_flow(p, T, p_other, conductance), T
    if case.isothermal:
        return (R * T0 / V) * q_in - p * dV / V, q_in, heat_in
    q_wall = case.heat * (T0 - T)
    dp = (K * R / V) * q_in * heat_in - K * p * dV / V + (K - 1) * q_wall / V
    return dp, q_in, heat_in


def simulate(case: Case) -> dict[str, float | None]:
    """Extension with the valve in 'extend' from t = 0: A from the supply, B to ambient."""
    x0 = L if case.retract else 0.0
    pA0, pB0 = (PS, P0) if case.retract else (P0, case.pB0)
    mA0 = pA0 * (V0 + A_CAP * x0) / (R * T0)
    mB0 = pB0 * (V0 + A_ANN * (L - x0)) / (R * T0)
    # reservoir and path conductance each chamber is open to
    a_side = (P0, T0, case.C_exhaust) if case.retract else (PS, TS, C)
    b_side = (PS, TS, C) if case.retract else (P0, T0, case.C_exhaust)
    # the tank (if any) is two more states, p and m; without one they stay constant
    VT = case.tank or 1.0
    y = np.array([x0, 0.0, pA0, pB0, mA0, mB0, PS, PS * VT / (R * TS)])
    t, mode = 0.0, 0  # 0 at rest, +1 extending, -1 retracting
    t_move = t_stroke_end = None
    v_max = 0.0

    def force(yy: np.ndarray) -> float:
        return yy[2] * A_CAP - yy[3] * A_ANN - P0 * A_ROD - case.force

    closed = False

    def rhs(_: float, yy: np.ndarray, md: int) -> list[float]:
        x, v = yy[0], (yy[1] if md else 0.0)
        VA, VB = V0 + A_CAP * x, V0 + A_ANN * (L - x)
        p_a, T_a = a_side[0], a_side[1]
        if case.tank is not None:
            p_a, T_a = yy[6], yy[6] * VT / (yy[7] * R)
        dpA, dmA, T_flow = chamber_rates(yy[2], yy[4], VA, A_CAP * v, p_a, T_a, case,
                                         0.0 if closed else a_side[2])
        dpB, dmB, _ = chamber_rates(yy[3], yy[5], VB, -A_ANN * v, b_side[0], b_side[1], case,
                                    0.0 if closed else b_side[2])
        dpT = dmT = 0.0
        if case.tank is not None:
            dpT, dmT = -(K * R / VT) * dmA * T_flow, -dmA
        friction = md * case.coulomb + case.viscous * v
        acc = (force(yy) - friction) / case.mass if md else 0.0
        return [v, acc, dpA, dpB, dmA, dmB, dpT, dmT]

    def direction_from_rest(yy: np.ndarray) -> int:
        drive = force(yy)
        if drive > case.static and yy[0] < L:
            return 1
        if drive < -case.static and yy[0] > 0.0:
            return -1
        return 0

    while t < case.t_end:
        if mode == 0:
            x_rest = y[0]

            def breakaway(_: float, yy: np.ndarray, xr: float = x_rest) -> float:
                F = force(yy)
                if xr <= 0.0:
                    return F - case.static
                if xr >= L:
                    return -F - case.static
                return abs(F) - case.static

            events = [breakaway]
            breakaway.direction = 1.0  # type: ignore[attr-defined]
        else:

            def stops(_: float, yy: np.ndarray, md: int = mode) -> float:
                return -md * yy[1]

            def end_stop(_: float, yy: np.ndarray, md: int = mode) -> float:
                return yy[0] - L if md > 0 else -yy[0]

            events = [stops, end_stop]
            stops.direction = end_stop.direction = 1.0  # type: ignore[attr-defined]
        for ev in events:
            ev.terminal = True  # type: ignore[attr-defined]

        def fun(tt: float, yy: np.ndarray, md: int = mode) -> list[float]:
            return rhs(tt, yy, md)

        t_stop = case.t_end
        if case.centre_at is not None and not closed:
            t_stop = case.centre_at
        sol = solve_ivp(fun, (t, t_stop), y, method="LSODA", rtol=1e-10,
                        atol=[1e-10, 1e-10, 1e-3, 1e-3, 1e-13, 1e-13, 1e-3, 1e-13],
                        events=events,
                        dense_output=True, max_step=1e-3)
        if mode != 0:
            grid = np.linspace(t, sol.t[-1], 4000)
            v_max = max(v_max, float(np.max(np.abs(sol.sol(grid)[1]))))
        if sol.status != 1:
            y = sol.y[:, -1]
            if t_stop < case.t_end:
                t, closed = t_stop, True
                continue
            break
        hit = min((te[0], i) for i, te in enumerate(sol.t_events) if te.size)
        t, y = hit[0], sol.y_events[hit[1]][0].copy()
        if mode == 0:
            y[0], y[1] = x_rest, 0.0
            F = force(y)
            mode = (1 if F > 0 else -1) if 0.0 < x_rest < L else (1 if x_rest <= 0 else -1)
            t_move = t_move if t_move is not None else t
        elif hit[1] == 1:
            y[0], y[1] = (L if mode > 0 else 0.0), 0.0
            mode = direction_from_rest(y)
            t_stroke_end = t_stroke_end if t_stroke_end is not None else t
        else:
            y[1] = 0.0
            new = direction_from_rest(y)
            mode = 0 if new == mode else new
    TA = y[2] * (V0 + A_CAP * y[0]) / (y[4] * R)
    TB = y[3] * (V0 + A_ANN * (L - y[0])) / (y[5] * R)
    out = {"t_move": t_move, "t_stroke_end": t_stroke_end, "v_max": v_max,
           "x_final": float(y[0]), "pA_final": float(y[2]), "pB_final": float(y[3]),
           "TA_final": float(TA), "TB_final": float(TB)}
    if case.tank is not None:
        out["p_tank_final"] = float(y[6])
        out["T_tank_final"] = float(y[6] * VT / (y[7] * R))
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_pneumo_agrees_with_an_independent_model(name: str) -> None:
    ours = pneumo.load(name).run().metrics()
    theirs = simulate(CASES[name])
    assert ours["t_move"] == pytest.approx(theirs["t_move"], abs=2e-5)
    if theirs["t_stroke_end"] is None:
        assert ours["t_stroke_end"] is None
    else:
        assert ours["t_stroke_end"] == pytest.approx(theirs["t_stroke_end"], rel=5e-4)
    assert ours["v_max"] == pytest.approx(theirs["v_max"], rel=1e-3)
    assert ours["x_final"] == pytest.approx(theirs["x_final"], abs=1e-4)
    for key in ("pA_final", "pB_final"):
        assert ours[key] == pytest.approx(theirs[key], rel=5e-4), key
    for key in ("TA_final", "TB_final"):
        assert ours[key] == pytest.approx(theirs[key], abs=0.2), key
    if "p_tank_final" in theirs:
        assert ours["p_tank_final"] == pytest.approx(theirs["p_tank_final"], rel=5e-4)
        assert ours["T_tank_final"] == pytest.approx(theirs["T_tank_final"], abs=0.2)
