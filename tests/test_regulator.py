"""The pressure reducing valve: set pressure at zero flow, droop, recovery, limits, choking.

Each scenario feeds a regulator from a source (or a bottle) and draws a steady
flow from its outlet through the P-A path of a 3/2 valve into the ambient.  A
0.5 L tank joined at the outlet junction merges with the regulator's working
chamber (a 30 cm^3 chamber alone, drawn from, makes the default poppet hum).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pytest

from helpers import K_AIR, P_AMB, R_AIR, load_text
from pneumo.results.result import Result

P_SET = 7.0e5
P_LINE = 9.0e5
#: default regulator: 40 mm diaphragm, 20 N/mm springs, 6 mm seat, Cd 0.8, full lift d/4
A_DIAPHRAGM = 0.25 * math.pi * 0.040**2
SPRING_RATE = 20e3
LIFT_MAX = 0.25 * 6e-3
SEAT_AREA = 0.8 * 0.25 * math.pi * 6e-3**2


def regulator_circuit(*, inlet: str = 'type = "source"\np = "9 bar abs"', p_set: str = "7 bar abs",
                      C: str = "1 dm^3/(s bar)", tank: str = "0.5 L", tank_p: str = "7 bar abs",
                      switch: str = '[{ t = "0.02 s", position = "open" }]',
                      t_end: str = "0.2 s", regulator_extra: str = "",
                      thermal: str = "adiabatic") -> str:
    """A regulator fed by ``supply``, its outlet (with a tank) drained by a 3/2 valve."""
    return f"""
[scenario]
name = "regulator"

[simulation]
t_end = "{t_end}"

[gas]
thermal = "{thermal}"

[ambient]
p = "1e5 Pa abs"
T = "293.15 K"

[components.supply]
{inlet}

[components.regulator]
type = "regulator"
p_set = "{p_set}"
{regulator_extra}

[components.tank]
type = "tank"
V = "{tank}"
p = "{tank_p}"

[components.valve]
type = "valve_3_2"
switching_time = "20 ms"
flow = {{ C = "{C}", b = 0.3 }}

[components.out]
type = "ambient"

[components.vent]
type = "ambient"

[circuit]
connections = [
    ["supply", "regulator.in"],
    ["regulator.out", "tank", "valve.P"],
    ["valve.A", "out"],
    ["valve.R", "vent"],
]

[schedule.valve]
initial = "closed"
switch = {switch}
"""


def run(tmp_path: Path, text: str, overrides: Iterable[str] = (), name: str = "reg.toml",
        solver: str | None = None) -> Result:
    sim = load_text(tmp_path, text, overrides, name)
    return sim.run() if solver is None else sim.run(solver=solver)


def test_zero_flow_settles_at_the_set_pressure_and_closes(tmp_path: Path) -> None:
    """Outlet starts at 6 bar abs with no draw: the regulator fills it to p_set and shuts.

    The poppet closes from full lift, so the outlet overshoots; the relieving
    regulator vents the excess through its relief until the outlet is back at p_set.
    """
    r = run(tmp_path, regulator_circuit(tank_p="6 bar abs", switch="[]", t_end="0.3 s",
                                        regulator_extra='p_initial = "6 bar abs"',
                                        thermal="isothermal"))
    p = r["regulator.p"]
    lift = r["regulator.poppet.lift"]
    assert p[0] == pytest.approx(6e5, rel=1e-12)
    assert lift.max() > 1e-4  # it did open to fill the outlet
    late = r.t > 0.2
    assert np.all(np.abs(p[late] - P_SET) <= 0.01 * P_SET)
    assert abs(p[-1] - P_SET) <= 1e-3 * P_SET
    assert r["regulator.relief.qm"].max() > 0.0  # the overshoot was vented
    # closed on its seat (within the contact's penetration) and no flow through it
    assert -1e-5 < lift[-1] <= 0.0
    assert r["regulator.seat.qm"][-1] == 0.0
    assert np.all(r["valve.P_A.qm"] == 0.0)


def test_a_non_relieving_regulator_keeps_its_overshoot(tmp_path: Path) -> None:
    """Without relief the overshoot stays; the outlet pressure above p_set is exactly
    what the seat contact holds: (p - p_set) A_diaphragm = (k_contact + k) * penetration."""
    r = run(tmp_path, regulator_circuit(tank_p="6 bar abs", switch="[]", t_end="0.3 s",
                                        regulator_extra='p_initial = "6 bar abs"\n'
                                                        "relieving = false",
                                        thermal="isothermal"))
    p = r["regulator.p"]
    lift = r["regulator.poppet.lift"]
    assert "regulator.relief.qm" not in r.signals
    assert p[-1] > 1.002 * P_SET
    assert abs(r["regulator.poppet.lift_velocity"][-1]) < 1e-9
    contact = (1e7 + SPRING_RATE) * -lift[-1]
    assert (p[-1] - P_SET) * A_DIAPHRAGM == pytest.approx(contact, rel=1e-6)


def test_zero_flow_at_the_set_pressure_stays_there(tmp_path: Path) -> None:
    r = run(tmp_path, regulator_circuit(switch="[]", t_end="0.1 s"))
    np.testing.assert_allclose(r["regulator.p"], P_SET, rtol=1e-9)
    assert np.all(r["regulator.poppet.lift"] <= 1e-9)


def _steady(r: Result) -> tuple[float, float, float, float]:
    """Outlet pressure, lift, seat flow and drawn flow at the end of a run."""
    return (float(r["regulator.p"][-1]), float(r["regulator.poppet.lift"][-1]),
            float(r["regulator.seat.qm"][-1]), float(r["valve.P_A.qm"][-1]))


def test_droop_grows_with_flow_and_matches_the_spring_over_diaphragm_law(
        tmp_path: Path) -> None:
    pressures, flows = [], []
    for i, C in enumerate(("0.3", "0.6", "1.0", "1.5")):
        r = run(tmp_path, regulator_circuit(t_end="0.25 s"),
                [f"components.valve.flow.C='{C} dm^3/(s bar)'"], name=f"droop{i}.toml")
        p, lift, q_seat, q_out = _steady(r)
        # steady: what the seat passes is what the valve draws
        assert q_seat == pytest.approx(q_out, rel=5e-3)
        assert 0.0 < lift < LIFT_MAX, f"C = {C}: poppet on a stop (lift {lift})"
        # force balance of the poppet at rest: (p_set - p) A_diaphragm = k lift
        droop = P_SET - p
        # (1e-3: the outlet still drifts slowly as the adiabatic tank's gas cools, and the
        # overdamped poppet follows it with a lag)
        assert droop == pytest.approx(SPRING_RATE * lift / A_DIAPHRAGM, rel=1e-3)
        pressures.append(p)
        flows.append(q_out)
    assert np.all(np.diff(flows) > 0.0)
    assert np.all(np.diff(pressures) < 0.0), (flows, pressures)
    # everything stays under the set pressure while flowing
    assert max(pressures) < P_SET


def test_outlet_recovers_after_the_flow_stops(tmp_path: Path) -> None:
    switch = '[{ t = "0.02 s", position = "open" }, { t = "0.15 s", position = "closed" }]'
    r = run(tmp_path, regulator_circuit(switch=switch, t_end="0.35 s"))
    t, p = r.t, r["regulator.p"]
    flowing = (t > 0.1) & (t < 0.15)
    assert np.all(P_SET - p[flowing] > 2e3)  # a visible droop while drawing
    after = t > 0.3
    assert np.all(np.abs(p[after] - P_SET) <= 0.01 * P_SET)
    assert r["valve.P_A.qm"][-1] == 0.0
    assert r["regulator.poppet.lift"][-1] <= 1e-6
    assert r.metrics()["p_regulator_min"] == float(p.min())
    assert p.min() < P_SET - 2e3


def test_outlet_never_exceeds_the_inlet_of_a_draining_bottle(tmp_path: Path) -> None:
    bottle = 'type = "bottle"\nV = "0.3 L"\np = "9 bar abs"'
    r = run(tmp_path, regulator_circuit(inlet=bottle, C="1 dm^3/(s bar)", tank="0.1 L",
                                        switch='[{ t = "0 s", position = "open" }]',
                                        t_end="0.6 s"))
    p_in = r["supply.p"]
    p_out = r["regulator.p"]
    # the bottle drains well below the set pressure
    assert p_in[-1] < 0.6 * P_SET
    tol = 1e-6 * P_LINE
    assert np.all(p_out <= p_in + tol), float(np.max(p_out - p_in))
    high = p_in > P_SET
    assert high.sum() > 10
    assert np.all(p_out[high] <= P_SET * 1.01), float(np.max(p_out[high]))


def _fixed(**kw: str) -> str:
    """The regulator circuit with a fixed (ideal) regulator and a pipe from its outlet to the
    tank, so that the circuit keeps gas volumes (a tank joined to the fixed outlet would
    vanish into it)."""
    text = regulator_circuit(regulator_extra='mode = "fixed"', **kw)
    text = text.replace('["regulator.out", "tank", "valve.P"]',
                        '["regulator.out", "pipe.a"], ["pipe.b", "tank", "valve.P"]')
    return text + '\n[components.pipe]\ntype = "pipe"\ndiameter = "8 mm"\nlength = "0.5 m"\n'


def test_fixed_mode_holds_the_set_pressure_and_counts_the_air(tmp_path: Path) -> None:
    r = run(tmp_path, _fixed(t_end="0.2 s"))
    p = r["regulator.p"]
    assert np.all(p == P_SET)
    assert "regulator.poppet.lift" not in r.signals
    consumed = r["air.consumed"]
    assert consumed[0] == 0.0
    # never decreasing (beyond the solver's tolerance: the outlet may overshoot p_set by
    # rtol while it charges, and a wisp flows back)
    assert np.all(np.diff(consumed) >= -1e-6 * r["tank.m"].max())
    assert consumed[-1] > 1e-4
    # what the regulator delivered went out through the valve or stayed in the volumes
    delivered = r["regulator.m_delivered"]
    assert consumed[-1] == pytest.approx(delivered[-1], rel=1e-12)
    # the fixed outlet swallows pipe.a; pipe.b merges into the tank
    stored = r["tank.m"][-1] - r["tank.m"][0]
    assert delivered[-1] == pytest.approx(-r["out.m_delivered"][-1] + stored, rel=1e-9)
    # the supply behind a fixed regulator delivers nothing
    assert r["supply.m_delivered"][-1] == 0.0
    assert r.metrics()["air_kg"] == pytest.approx(consumed[-1], rel=1e-12)


@pytest.mark.parametrize("solver", ["reference", "fast"])
def test_fixed_regulator_straight_into_a_valve(tmp_path: Path, solver: str) -> None:
    """No gas volume left (the tank merges into the fixed outlet): the flow is the valve's
    choked flow from p_set, C rho0 p_set, ramped open over 20 ms from t = 0.02 s."""
    r = run(tmp_path, regulator_circuit(regulator_extra='mode = "fixed"', t_end="0.2 s"),
            solver=solver)
    q = 1e-8 * 1.185 * P_SET
    assert r["valve.P_A.qm"][-1] == pytest.approx(q, rel=1e-12)
    assert r["air.consumed"][-1] == pytest.approx(q * (0.2 - 0.04 + 0.01), rel=1e-6)


def test_seat_flow_is_the_choked_nozzle_when_the_ratio_is_below_critical(
        tmp_path: Path) -> None:
    r = run(tmp_path, regulator_circuit(p_set="3 bar abs", tank_p="3 bar abs", t_end="0.15 s",
                                        C="2 dm^3/(s bar)"))
    p_in, T_in = r["supply.p"], r["supply.T"]
    p_out = r["regulator.p"]
    opening = r["regulator.seat.opening"]
    q = r["regulator.seat.qm"]
    critical = (2.0 / (K_AIR + 1.0)) ** (K_AIR / (K_AIR - 1.0))
    psi = (2.0 / (K_AIR + 1.0)) ** ((K_AIR + 1.0) / (2.0 * (K_AIR - 1.0)))
    rows = np.nonzero((opening > 1e-3) & (p_out / p_in < critical))[0]
    assert rows.size > 20
    expected = SEAT_AREA * opening[rows] * p_in[rows] * np.sqrt(K_AIR / (R_AIR * T_in[rows])) * psi
    np.testing.assert_allclose(q[rows], expected, rtol=1e-9)
    # opening is the lift over the full lift d/4, clipped to [0, 1]
    lift = r["regulator.poppet.lift"]
    np.testing.assert_allclose(opening, np.clip(lift / LIFT_MAX, 0.0, 1.0), rtol=1e-12,
                               atol=1e-15)
    assert p_out.min() > P_AMB
