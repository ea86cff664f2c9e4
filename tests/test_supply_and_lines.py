"""Supplies and lines: the bottle, air consumption, pipes, the seed's T-joint, check valves,
one-way flow control, volumes merged at a junction, and the scenario-wide flow law.

Every scenario is written to a temporary folder; the pipe law is also checked as
a plain function against its textbook closed forms.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import pneumo
from helpers import (
    R_AIR,
    RHO0,
    T0,
    crossing,
    energy_balance,
    load_text,
    mass_balance,
    relative_drift,
    write_scenario,
)
from pneumo.circuit import network as nw
from pneumo.cli import main
from pneumo.physics.flow import LAW_ISO6358, LAW_PIPE, LAW_SEED, iso6358_mass_flow
from pneumo.physics.lines import air_viscosity
from pneumo.physics.pipeflow import isothermal_pipe_flow
from pneumo.solvers.kernel import edge_flow

T_AMB = 293.15

HEAD = """
[scenario]
name = "lines"

[simulation]
t_end = "{t_end}"

[gas]
thermal = "adiabatic"

[ambient]
p = "1e5 Pa abs"
T = "293.15 K"
"""


def head(t_end: str = "0.2 s") -> str:
    return HEAD.format(t_end=t_end)


def sutherland(T: float) -> float:
    """Viscosity of air [Pa s], Sutherland's law written out (White, Eq. 1-36)."""
    return 1.716e-5 * (T / 273.15) ** 1.5 * (273.15 + 110.4) / (T + 110.4)


# --------------------------------------------------------------------------- bottle

def bottle_circuit(filling: str = 'p = "8 bar abs"') -> str:
    """A 0.5 L bottle charging a 1 L tank through a 3/2 valve, which then vents the tank."""
    return head("0.3 s") + f"""
[components.bottle]
type = "bottle"
V = "0.5 L"
{filling}

[components.tank]
type = "tank"
V = "1 L"
p = "1 bar abs"

[components.vent]
type = "ambient"

[components.valve]
type = "valve_3_2"
flow = {{ C = "1 dm^3/(s bar)", b = 0.3 }}

[circuit]
connections = [["bottle", "valve.P"], ["valve.A", "tank"], ["valve.R", "vent"]]

[schedule.valve]
initial = "open"
switch = [{{ t = "0.15 s", position = "closed" }}]
"""


BOTTLE_M = 8e5 * 0.5e-3 / (R_AIR * T_AMB)


@pytest.fixture(scope="module")
def bottle_run(tmp_path_factory: pytest.TempPathFactory) -> pneumo.Result:
    return load_text(tmp_path_factory.mktemp("bottle"), bottle_circuit()).run()


def test_bottle_mass_balance_is_exact(bottle_run: pneumo.Result) -> None:
    r = bottle_run
    lost = r["bottle.m"][0] - r["bottle.m"]
    np.testing.assert_array_equal(r["bottle.m_delivered"], lost)
    to_tank = r["tank.m"] - r["tank.m"][0]
    to_ambient = -r["vent.m_delivered"]
    assert lost[-1] > 0.2 * BOTTLE_M  # it really emptied into the tank
    assert to_ambient[-1] > 0.1 * lost[-1]  # and the tank vented part of it
    np.testing.assert_allclose(lost, to_tank + to_ambient, rtol=0, atol=1e-9 * BOTTLE_M)


def test_isothermal_bottle_pressure_is_mrt_over_v(bottle_run: pneumo.Result) -> None:
    r = bottle_run
    np.testing.assert_array_equal(r["bottle.T"], T_AMB)
    np.testing.assert_allclose(r["bottle.p"], r["bottle.m"] * R_AIR * T_AMB / 0.5e-3,
                               rtol=1e-12)
    assert r["bottle.p"][-1] < 0.8 * r["bottle.p"][0]
    # the tank it fills is adiabatic: its gas warms on charging
    assert r["tank.T"].max() > T_AMB + 20.0


def test_bottle_filled_by_mass_equals_filled_by_pressure(tmp_path: Path,
                                                         bottle_run: pneumo.Result) -> None:
    sim = load_text(tmp_path, bottle_circuit(f"m = {BOTTLE_M!r}"))
    ref = load_text(tmp_path, bottle_circuit(), name="p.toml")
    np.testing.assert_allclose(sim.network.y0, ref.network.y0, rtol=1e-12, atol=0.0)
    r = sim.run()
    assert r["bottle.p"][0] == pytest.approx(8e5, rel=1e-12)
    assert r["bottle.p"][-1] == pytest.approx(bottle_run["bottle.p"][-1], rel=1e-9)
    assert r["tank.p"][-1] == pytest.approx(bottle_run["tank.p"][-1], rel=1e-9)


@pytest.mark.parametrize("filling", ['p = "8 bar abs"\nm = "4 g"', ""])
def test_bottle_needs_exactly_one_filling(tmp_path: Path, filling: str,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, bottle_circuit(filling))
    assert main(["run", str(path), "-q"]) == 2
    err = capsys.readouterr().err
    assert "components.bottle" in err
    assert "'p'" in err and "'m'" in err
    assert "Traceback" not in err


def test_air_consumption_in_kg_and_normal_litres(bottle_run: pneumo.Result) -> None:
    r = bottle_run
    kg = r["air.consumed"]
    np.testing.assert_array_equal(kg, r["bottle.m_delivered"])
    np.testing.assert_allclose(r["air.consumed_nl"], kg / 1.185 * 1000.0, rtol=1e-12)
    metrics = r.metrics()
    assert metrics["air_kg"] == pytest.approx(kg[-1], rel=1e-12)
    assert metrics["air_nl"] == pytest.approx(kg[-1] / 1.185 * 1000.0, rel=1e-12)
    assert metrics["air_nl"] == pytest.approx(r["air.consumed_nl"][-1], rel=1e-12)


# --------------------------------------------------------------------------- pipe law

def test_pipe_laminar_is_compressible_hagen_poiseuille() -> None:
    # a small drop in a thin tube: laminar, the acceleration term 2 ln(p1/p2) next to
    # f L/d = 64 L mu/(G d^2) is what the isothermal law adds to Hagen-Poiseuille
    d, L, p1, p2, T = 4e-3, 2.0, 2.0e5, 1.999e5, 300.0
    mu = sutherland(T)
    q = isothermal_pipe_flow(p1, p2, T, d, L, 0.0, mu, R_AIR)
    A = 0.25 * math.pi * d * d
    G = q / A
    assert G * d / mu < 2300.0
    rhs = G * G * R_AIR * T * (64.0 * mu / (G * d) * L / d + 2.0 * math.log(p1 / p2))
    assert rhs == pytest.approx(p1**2 - p2**2, rel=1e-10)
    hagen = math.pi * d**4 * (p1**2 - p2**2) / (256.0 * mu * L * R_AIR * T)
    assert q == pytest.approx(hagen, rel=1e-3)
    assert q < hagen


def test_pipe_flow_is_zero_or_reverses_with_the_pressures() -> None:
    mu = sutherland(T_AMB)
    assert isothermal_pipe_flow(1e5, 7e5, T_AMB, 0.01, 2.0, 0.0, mu, R_AIR) == 0.0
    assert isothermal_pipe_flow(7e5, 7e5, T_AMB, 0.01, 2.0, 0.0, mu, R_AIR) == 0.0


# --------------------------------------------------------------------------- two tanks

def blowdown_circuit(segments: int = 3) -> str:
    return head("0.6 s") + f"""
[components.hi]
type = "tank"
V = "1 L"
p = "6 bar abs"

[components.lo]
type = "tank"
V = "1 L"
p = "1 bar abs"
T = "330 K"

[components.pipe]
type = "pipe"
diameter = "6 mm"
length = "1 m"
segments = {segments}

[circuit]
connections = [["hi", "pipe.a"], ["pipe.b", "lo"]]
"""


def test_pipe_edge_flow_is_antisymmetric(tmp_path: Path) -> None:
    net = load_text(tmp_path, blowdown_circuit()).network
    edges = [e for e in range(net.edge_i.shape[0]) if net.edge_i[e, nw.EI_LAW] == LAW_PIPE]
    assert len(edges) == 3
    args = (net.plant_arrays(),)
    for e in edges:
        for pa, pb in ((5e5, 4.99e5), (6e5, 2e5), (3e5, 3.5e5)):
            q_ab, T_ab = edge_flow(e, 1.0, pa, 300.0, pb, 280.0, *args)
            q_ba, T_ba = edge_flow(e, 1.0, pb, 280.0, pa, 300.0, *args)
            assert q_ab == -q_ba
            assert T_ab == T_ba == (300.0 if pa > pb else 280.0)
            p_up, p_dn = max(pa, pb), min(pa, pb)
            T_up = 300.0 if pa > pb else 280.0
            assert abs(q_ab) == isothermal_pipe_flow(p_up, p_dn, T_up, 6e-3, 1.0 / 3.0, 0.0,
                                                     air_viscosity(T_up), R_AIR)
            half, _ = edge_flow(e, 0.5, pa, 300.0, pb, 280.0, *args)
            assert half == pytest.approx(0.5 * q_ab, rel=1e-15)


def test_two_tank_blowdown_conserves_mass_and_energy(tmp_path: Path) -> None:
    sim = load_text(tmp_path, blowdown_circuit())
    r = sim.run()
    net = sim.network
    total, scale = mass_balance(r, net)
    assert relative_drift(total, scale) <= 1e-9
    energy, e_scale = energy_balance(r, net)
    assert relative_drift(energy, e_scale) <= 1e-9
    # rigid adiabatic volumes, no reservoirs: the sum of U alone is constant
    names = [n for i, n in enumerate(net.node_names) if net.node_i[i, nw.NI_KIND] != nw.RESERVOIR]
    U = np.sum([r[f"{n}.U"] for n in names], axis=0)
    assert np.max(np.abs(U - U[0])) <= 1e-9 * U[0]
    assert np.all([np.all(r[f"{n}.W_out"] == 0.0) for n in names])
    # it did blow down: the pressures meet at sum(p V) / sum(V) (U = p V / (k - 1))
    pV = sum(r[f"{n}.p"][0] * r[f"{n}.V"][0] for n in names)
    V = sum(r[f"{n}.V"][0] for n in names)
    assert r["hi.p"][-1] == pytest.approx(pV / V, rel=1e-3)
    assert r["lo.p"][-1] == pytest.approx(pV / V, rel=1e-3)


# --------------------------------------------------------------------------- tee

def tee_circuit(check: bool, cracking: str = "0.1 bar") -> str:
    """A source feeds a T-joint through a 3/2 valve (venting the body while closed); its
    branches lead to a tank above and a tank below the source pressure."""
    return head("0.25 s") + f"""
[components.supply]
type = "source"
p = "4 bar abs"

[components.vent]
type = "ambient"

[components.valve]
type = "valve_3_2"
flow = {{ C = "1 dm^3/(s bar)", b = 0.3 }}

[components.tee]
type = "tee"
gain = "1 g/(s bar)"
check = {str(check).lower()}
cracking = "{cracking}"

[components.hi]
type = "tank"
V = "0.5 L"
p = "6 bar abs"

[components.lo]
type = "tank"
V = "0.5 L"
p = "2 bar abs"

[circuit]
connections = [
    ["supply", "valve.P"],
    ["valve.A", "tee.in"],
    ["valve.R", "vent"],
    ["tee.a", "hi"],
    ["tee.b", "lo"],
]

[schedule.valve]
initial = "closed"
switch = [{{ t = "0.05 s", position = "open" }}]
"""


def test_tee_check_branches_block_reverse_flow(tmp_path: Path) -> None:
    r = load_text(tmp_path, tee_circuit(True)).run()
    assert np.all(r["tee.a.qm"] >= 0.0)
    assert np.all(r["tee.b.qm"] >= 0.0)
    # the 6 bar tank never feeds the others, the 2 bar one fills once the valve opens
    assert np.all(r["hi.m"] >= r["hi.m"][0] * (1 - 1e-12))
    assert r["lo.p"][-1] > 2.4e5
    assert np.all(r["tee.b.qm"][r.t < 0.05] == 0.0)


def test_tee_without_checks_lets_a_branch_flow_back(tmp_path: Path) -> None:
    r = load_text(tmp_path, tee_circuit(False)).run()
    assert r["tee.a.qm"].min() < -1e-4
    assert r["hi.p"][-1] < 5.5e5


@pytest.mark.parametrize("check", [True, False])
def test_tee_branch_follows_the_linear_law(tmp_path: Path, check: bool) -> None:
    r = load_text(tmp_path, tee_circuit(check)).run()
    G, dpc = 1e-8, 0.1e5 if check else 0.0
    for branch, tank in (("a", "hi"), ("b", "lo")):
        dp = r["tee.p"] - r[f"{tank}.p"]
        q = r[f"tee.{branch}.qm"]
        if check:
            expected = G * np.maximum(0.0, dp - dpc)
        else:
            expected = G * np.sign(dp) * np.maximum(0.0, np.abs(dp))
        np.testing.assert_allclose(q, expected, rtol=1e-12, atol=1e-20)
    flowing = (r["tee.p"] - r["lo.p"]) > dpc + 1e4
    assert flowing.sum() > 10


# --------------------------------------------------------------------------- check valve

CHECK_C, CHECK_B, CHECK_DPC = 0.5e-8, 0.3, 0.5e5


def check_circuit() -> str:
    """Two tanks joined by a check valve each way round: hi -> lo passes, lo -> hi blocks."""
    return head("0.5 s") + """
[components.hi]
type = "tank"
V = "0.5 L"
p = "6 bar abs"

[components.lo]
type = "tank"
V = "0.5 L"
p = "1 bar abs"

[components.cv]
type = "check_valve"
flow = { C = "0.5 dm^3/(s bar)", b = 0.3, cracking = "0.5 bar" }

[components.cv_rev]
type = "check_valve"
flow = { C = "0.5 dm^3/(s bar)", b = 0.3 }

[circuit]
connections = [["hi", "cv.in", "cv_rev.out"], ["lo", "cv.out", "cv_rev.in"]]
"""


def test_check_valve_passes_above_cracking_only(tmp_path: Path) -> None:
    sim = load_text(tmp_path, check_circuit())
    r = sim.run()
    q, q_rev = r["cv.check.qm"], r["cv_rev.check.qm"]
    assert np.all(q_rev == 0.0)
    assert np.all(q >= 0.0)
    p_hi, T_hi, p_lo = r["hi.p"], r["hi.T"], r["lo.p"]
    dp = p_hi - p_lo
    closed = dp <= CHECK_DPC
    assert np.all(q[closed] == 0.0)
    b_lam = float(sim.network.iso_f[int(sim.network.edge_i[0, nw.EI_BLOCK]), nw.IF_BLAM])
    expected = np.array([iso6358_mass_flow(p_hi[i], T_hi[i], p_lo[i], CHECK_C, CHECK_B, 0.5,
                                           CHECK_DPC, RHO0, T0, b_lam)
                         for i in range(r.t.size)])
    np.testing.assert_allclose(q, expected, rtol=1e-12, atol=1e-20)
    assert q.max() == pytest.approx(CHECK_C * RHO0 * 6e5, rel=1e-12)  # choked at the start
    # it stops with the cracking pressure left across it
    assert CHECK_DPC <= dp[-1] < 1.05 * CHECK_DPC


# --------------------------------------------------------------------------- flow control

def meter_out_circuit(throttle_C: str) -> str:
    """50/20 x 100 mm cylinder; the B line exhausts through a one-way flow control."""
    return head("1.0 s") + f"""
[components.supply]
type = "source"
p = "6 bar abs"

[components.exhaust]
type = "ambient"

[components.valve]
type = "valve_5_2"
flow = {{ C = "2 dm^3/(s bar)", b = 0.3 }}

[components.b_line]
type = "pipe"
diameter = "6 mm"
length = "0.3 m"

[components.fc]
type = "flow_control"
throttle = {{ C = "{throttle_C}", b = 0.3 }}
check = {{ C = "1 dm^3/(s bar)", b = 0.3, cracking = "0.1 bar" }}

[components.cylinder]
type = "cylinder"
bore = "50 mm"
rod = "20 mm"
stroke = "100 mm"
dead_volume_A = "10 cm^3"
dead_volume_B = "10 cm^3"
# retracted with B charged, as after a return stroke
pB0 = "6 bar abs"

[components.load]
type = "load"
mass = "10 kg"
coulomb = "50 N"

[circuit]
connections = [
    ["supply", "valve.P"],
    ["valve.A", "cylinder.A"],
    ["valve.B", "b_line.a"],
    ["b_line.b", "fc.in"],
    ["fc.out", "cylinder.B"],
    ["valve.RA", "valve.RB", "exhaust"],
    ["cylinder.rod", "load.rod"],
]

[schedule.valve]
initial = "extend"
switch = [{{ t = "0.6 s", position = "retract" }}]
"""


def test_meter_out_slows_the_extension(tmp_path: Path) -> None:
    slow = load_text(tmp_path, meter_out_circuit("0.4 dm^3/(s bar)"), name="slow.toml").run()
    free = load_text(tmp_path, meter_out_circuit("10 dm^3/(s bar)"), name="free.toml").run()
    t_slow, t_free = slow.metrics()["t_extend"], free.metrics()["t_extend"]
    assert t_slow is not None and t_free is not None
    assert t_slow < 0.6
    assert t_slow > 2.0 * t_free
    # extending, chamber B exhausts through the throttle: the check is shut
    extending = (slow.t < 0.6) & (slow["cylinder.v"] > 0.0)
    assert np.all(slow["fc.check.qm"][slow.t < 0.6] == 0.0)
    assert np.all(slow["fc.throttle.qm"][extending] <= 0.0)
    # retracting, B fills through the check (free direction) and the throttle alike
    filling = slow.t > 0.6
    assert slow["fc.check.qm"][filling].max() > 1e-3
    assert np.all(slow["fc.check.qm"] >= 0.0)
    # meter-out speed with the throttle choked: v = C rho0 R sqrt(T0 T_B) / A_B
    A_B = 0.25 * math.pi * (0.05**2 - 0.02**2)
    x = slow["cylinder.x"]
    mid = extending & (x > 0.04) & (x < 0.08)
    assert mid.sum() > 5
    # (the 10 kg rides on the air springs and oscillates about that speed: compare the
    # mean speed over the middle of the stroke)
    v_expected = 0.4e-8 * RHO0 * R_AIR * np.sqrt(T0 * slow["cylinder.B.T"][mid].mean()) / A_B
    t_in, t_out = (crossing(x[slow.t < 0.6], slow.t[slow.t < 0.6], level) for level in
                   (0.04, 0.08))
    assert 0.04 / (t_out - t_in) == pytest.approx(v_expected, rel=0.05)


# --------------------------------------------------------------------------- merging

def test_tank_at_a_pipe_end_adds_its_volume_and_mass(tmp_path: Path) -> None:
    net = load_text(tmp_path, blowdown_circuit(segments=2)).network
    piece = 0.25 * math.pi * 6e-3**2 * 1.0 / 2
    i = net.node_names.index("hi")
    assert net.node_f[i, nw.NF_V0] == pytest.approx(1e-3 + 0.5 * piece, rel=1e-14)
    m = net.y0[net.node_i[i, nw.NI_STATE]]
    expected = (6e5 * 1e-3 + 1e5 * 0.5 * piece) / (R_AIR * T_AMB)
    assert m == pytest.approx(expected, rel=1e-12)
    # three nodes remain: hi (with pipe.a), the middle of the pipe, lo (with pipe.b)
    assert len(net.node_names) == 3


def test_tank_at_a_chamber_adds_to_its_dead_volume(tmp_path: Path) -> None:
    text = meter_out_circuit("1 dm^3/(s bar)").replace(
        '["valve.A", "cylinder.A"]', '["valve.A", "cylinder.A", "buffer"]'
    ) + '\n[components.buffer]\ntype = "tank"\nV = "0.2 L"\np = "3 bar abs"\n'
    net = load_text(tmp_path, text).network
    i = net.node_names.index("cylinder.A")
    assert net.node_i[i, nw.NI_KIND] == nw.CHAMBER
    assert net.node_f[i, nw.NF_V0] == pytest.approx(10e-6 + 0.2e-3, rel=1e-14)
    m = net.y0[net.node_i[i, nw.NI_STATE]]
    assert m == pytest.approx((1e5 * 10e-6 + 3e5 * 0.2e-3) / (R_AIR * T_AMB), rel=1e-12)
    assert "buffer" not in net.node_names


def test_two_sources_at_one_junction_are_refused(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    text = bottle_circuit().replace('["bottle", "valve.P"]', '["bottle", "valve.P", "line"]')
    text = text.replace('[components.bottle]\ntype = "bottle"\nV = "0.5 L"\np = "8 bar abs"',
                        '[components.bottle]\ntype = "source"\np = "8 bar abs"')
    text += '\n[components.line]\ntype = "source"\np = "6 bar abs"\n'
    path = write_scenario(tmp_path, text)
    assert main(["run", str(path), "-q"]) == 2
    err = capsys.readouterr().err
    assert "circuit.connections[0]" in err and "two sources" in err


# --------------------------------------------------------------------------- flow law

def seed_law_circuit(flow: str, paths: str = "") -> str:
    return head("0.05 s") + f"""
[flow_reference]
law = "seed"

[components.supply]
type = "source"
p = "6 bar abs"

[components.exhaust]
type = "ambient"

[components.tank_a]
type = "tank"
V = "0.5 L"
p = "1 bar abs"

[components.tank_b]
type = "tank"
V = "0.5 L"
p = "3 bar abs"

[components.valve]
type = "valve_5_2"
flow = {flow}
{paths}

[circuit]
connections = [
    ["supply", "valve.P"],
    ["valve.A", "tank_a"],
    ["valve.B", "tank_b"],
    ["valve.RA", "valve.RB", "exhaust"],
]

[schedule.valve]
initial = "extend"
"""


def test_scenario_law_applies_to_paths_that_name_none(tmp_path: Path) -> None:
    sim = load_text(tmp_path, seed_law_circuit(
        '{ area = "5 mm^2" }',
        'paths = { B_RB = { law = "iso6358", C = "1 dm^3/(s bar)", b = 0.4 } }'))
    net = sim.network
    law = {name: int(net.edge_i[e, nw.EI_LAW]) for e, name in enumerate(net.edge_names)}
    assert law["valve.P_A"] == LAW_SEED
    assert law["valve.A_RA"] == LAW_SEED
    assert law["valve.B_RB"] == LAW_ISO6358
    r = sim.run()
    # the seed's Eq. 9 at the start: A sqrt(2 rho_avg dp), rho_avg = (p1 + p2) / (2 R T)
    p1, p2 = 6e5, 1e5
    q = 5e-6 * math.sqrt((p1 + p2) / (R_AIR * T_AMB) * (p1 - p2))
    assert r["valve.P_A.qm"][0] == pytest.approx(q, rel=1e-12)
    # and ISO 6358 on B_RB (3 bar to 1 bar, choked)
    assert r["valve.B_RB.qm"][0] == pytest.approx(1e-8 * RHO0 * 3e5, rel=1e-12)


def test_seed_law_without_an_area_is_refused(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, seed_law_circuit('{ C = "1 dm^3/(s bar)", b = 0.3 }'))
    assert main(["run", str(path), "-q"]) == 2
    err = capsys.readouterr().err
    assert "components.valve.flow" in err
    assert "'area'" in err
    assert "Traceback" not in err
