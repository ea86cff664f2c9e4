"""Leakage a bench shows: across the piston seal and at a valve's closed paths.

Both are ISO 6358 paths that are always open.  While choked (the downstream pressure
below ``b`` times the upstream one) the mass flow is ``C rho0 p sqrt(T0/T)``, so an
isothermal volume ``V`` that leaks decays exponentially,

.. math::

    p(t) = p(0)\\, e^{-t/\\tau}, \\qquad \\tau = \\frac{V}{R T\\, C \\rho_0 \\sqrt{T_0/T}},

and the gas that leaves one chamber arrives in the other: the closed forms and the
conservation law the runs are held to.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo.circuit import network as nw
from pneumo.errors import InputError

#: the leak's sonic conductance [m^3/(s Pa)] as the files below give it
C_TANK = 0.5e-3 / 1e5
C_PISTON = 0.13e-3 / 1e5

TANK = """
[scenario]
name = "closed valve leaking"
[simulation]
t_end = "2 s"
[gas]
thermal = "isothermal"
[components.tank]
type = "tank"
V = "5 L"
p = "6 bar abs"
[components.out]
type = "ambient"
[components.vent]
type = "ambient"
[components.valve]
type = "valve_3_2"
flow = { C = "1 dm^3/(s bar)", b = 0.3 }
{leak}
[circuit]
connections = [["tank", "valve.P"], ["valve.A", "out"], ["valve.R", "vent"]]
[schedule.valve]
initial = "closed"
"""

CYLINDER = """
[scenario]
name = "piston seal leaking"
[simulation]
t_end = "{t_end}"
[gas]
thermal = "isothermal"
[components.supply]
type = "source"
p = "6 bar abs"
[components.exhaust]
type = "ambient"
[components.valve]
type = "valve_5_3_closed"
flow = { C = "1 dm^3/(s bar)", b = 0.3 }
[components.cylinder]
type = "cylinder"
bore = "40 mm"
rod = "16 mm"
stroke = "200 mm"
dead_volume_A = "3 cm^3"
dead_volume_B = "3 cm^3"
x0 = "100 mm"
pA0 = "6 bar abs"
pB0 = "1.013 bar abs"
piston_leak = { C = "0.13 dm^3/(s bar)", b = 0.3 }
[components.load]
type = "load"
mass = "3 kg"
coulomb = "50 N"
static = "1e5 N"
[circuit]
connections = [["supply", "valve.P"], ["valve.A", "cylinder.A"], ["valve.B", "cylinder.B"],
               ["valve.RA", "valve.RB", "exhaust"], ["cylinder.rod", "load.rod"]]
[schedule.valve]
initial = "centre"
"""


def _write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _tau(sim: pneumo.simulation.Simulation, V: float, C: float, T: float) -> float:
    """The choked isothermal leak's time constant [s], from the gas table."""
    gas = sim.network.gas
    R, rho0, T0 = float(gas[nw.G_R]), float(gas[nw.G_RHO0]), float(gas[nw.G_T0])
    return V / (R * T * C * rho0 * math.sqrt(T0 / T))


def test_a_closed_valve_leaks_a_tank_down_as_the_closed_form(tmp_path: Path) -> None:
    leaky = pneumo.load(_write(tmp_path, "leaky.toml", TANK.replace(
        "{leak}", 'leak = { C = "0.5 dm^3/(s bar)", b = 0.3 }')))
    r = leaky.run()
    T = float(r["tank.T"][0])
    tau = _tau(leaky, 5e-3, C_TANK, T)
    assert tau == pytest.approx(10.0, rel=0.01)
    for t in (0.5, 1.0, 2.0):
        p = float(np.interp(t, r.t, r["tank.p"]))
        assert p == pytest.approx(6e5 * math.exp(-t / tau), rel=1e-5)
    # choked all the way: 1.013 bar / p stays below b = 0.3
    assert 1.013e5 / r["tank.p"][-1] < 0.3
    # the leak is the valve's closed path P_A, shown as a signal of its own
    assert r["valve.P_A.leak.qm"][-1] > 0 and r["valve.P_A.qm"][-1] == 0.0
    tight = pneumo.load(_write(tmp_path, "tight.toml", TANK.replace("{leak}", ""))).run()
    assert tight["tank.p"][-1] == pytest.approx(6e5, rel=1e-9)


def test_the_piston_seal_leaks_one_chamber_into_the_other(tmp_path: Path) -> None:
    early = pneumo.load(_write(tmp_path, "early.toml", CYLINDER.replace("{t_end}", "0.05 s")))
    r = early.run()
    # the piston is held by its static friction: the chambers keep their volumes
    assert np.ptp(r["cylinder.x"]) == 0.0
    net = early.network
    A_cap = float(net.cyl_f[0, nw.CF_ACAP])
    A_ann = float(net.cyl_f[0, nw.CF_AANN])
    V_A, V_B = 3e-6 + A_cap * 0.1, 3e-6 + A_ann * 0.1
    T = float(r["cylinder.A.T"][0])
    tau = _tau(early, V_A, C_PISTON, T)
    for t in (0.01, 0.03, 0.05):
        pA = float(np.interp(t, r.t, r["cylinder.A.p"]))
        pB = float(np.interp(t, r.t, r["cylinder.B.p"]))
        assert pB / pA < 0.3  # still choked
        assert pA == pytest.approx(6e5 * math.exp(-t / tau), rel=1e-5)
        # what left A is in B
        assert pB * V_B == pytest.approx(1.013e5 * V_B + (6e5 - pA) * V_A, rel=1e-6)

    late = pneumo.load(_write(tmp_path, "late.toml", CYLINDER.replace("{t_end}", "3 s"))).run()
    m = late["cylinder.A.m"] + late["cylinder.B.m"]
    assert np.ptp(m) / m[0] < 1e-6  # no gas lost: the seal leaks between the chambers
    p_mean = (6e5 * V_A + 1.013e5 * V_B) / (V_A + V_B)
    assert late["cylinder.A.p"][-1] == pytest.approx(p_mean, rel=1e-3)
    assert late["cylinder.B.p"][-1] == pytest.approx(p_mean, rel=1e-3)


def test_a_leak_needs_its_size_and_a_proportional_valve_has_its_own(tmp_path: Path) -> None:
    bad = _write(tmp_path, "bad.toml", TANK.replace("{leak}", "leak = { b = 0.3 }"))
    with pytest.raises(InputError, match=r"components\.valve\.leak"):
        pneumo.load(bad).run()
    servo = Path(__file__).resolve().parents[1] / "examples" / "control" / "position_servo.toml"
    with pytest.raises(InputError, match="'leakage', the opening of a closed path"):
        pneumo.load(servo, ["components.valve.leak.C=0.1 dm^3/(s bar)",
                            "components.valve.leak.b=0.3"])
