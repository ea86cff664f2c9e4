"""The 5/3 proportional valve: static flows against its characteristic and ISO 6358, the
spool's step response against the closed form of a second-order system, the leakage at
the centre, the bookkeeping of a run, the Plant input and the refusal of bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import pneumo
from helpers import energy_balance, mass_balance, relative_drift
from pneumo.circuit.layout import Inputs
from pneumo.circuit.network import OI_STATE
from pneumo.cli import main
from pneumo.errors import InputError
from pneumo.solvers import kernel

C_FULL = 2e-8  # 2 dm^3/(s bar) [m^3/(s Pa)]
B_CRIT = 0.3
OVERLAP = 0.05
LEAK = 0.005
F_N = 100.0  # natural frequency [Hz]
ZETA = 0.5
RHO0, T0 = 1.185, 293.15  # ISO 6358 reference state (the scenario's default)

_BENCH = """
[scenario]
name = "pv_bench"

[simulation]
t_end = "{t_end}"
{extra}

[ambient]
p = "1 bar abs"
T = "20 degC"

[components.supply]
type = "source"
p = "7 bar abs"

[components.exhaust]
type = "ambient"

[components.valve]
type = "valve_5_3_proportional"
flow = {{ C = "2 dm^3/(s bar)", b = 0.3 }}
natural_frequency = "{f_n}"
damping_ratio = {zeta}
overlap = {overlap}
leakage = {leak}

[components.tank_A]
type = "tank"
V = "1 L"
p = "4 bar abs"

[components.tank_B]
type = "tank"
V = "1 L"
p = "4 bar abs"

[circuit]
connections = [
    ["supply", "valve.P"],
    ["valve.A", "tank_A.port"],
    ["valve.B", "tank_B.port"],
    ["valve.RA", "valve.RB", "exhaust"],
]

[schedule.valve]
initial = "{initial}"
switch = [{switch}]
"""


def bench(tmp_path: Path, t_end: str = "0.05 s", initial: str = "0", switch: str = "",
          extra: str = "", **params: object) -> Path:
    values = {"f_n": f"{F_N} Hz", "zeta": ZETA, "overlap": OVERLAP, "leak": LEAK, **params}
    path = tmp_path / "pv.toml"
    path.write_text(_BENCH.format(t_end=t_end, initial=initial, switch=switch, extra=extra,
                                  **values))
    return path


def characteristic(s: float, side: float) -> float:
    """The stated characteristic: leakage, then linear from the overlap to full travel."""
    return LEAK + (1.0 - LEAK) * min(1.0, max(0.0, (side * s - OVERLAP) / (1.0 - OVERLAP)))


def iso6358(p1: float, T1: float, p2: float, C: float) -> float:
    """ISO 6358 (1989 form, m = 0.5) mass flow [kg/s], written out here."""
    r = p2 / p1
    choked = C * RHO0 * p1 * math.sqrt(T0 / T1)
    if r <= B_CRIT:
        return choked
    return choked * math.sqrt(1.0 - ((r - B_CRIT) / (1.0 - B_CRIT)) ** 2)


def flows_at(path: Path, s: float) -> dict[str, float]:
    """Every path's mass flow with the spool held at ``s`` (initial gas states)."""
    sim = pneumo.load(path)
    net = sim.network
    seg_t, seg_open = net.scheduled_segments(0.0, net.t_end)
    u = Inputs(seg_t, seg_open, net.force.copy())
    y = net.y0.copy()
    y[int(net.spool_i[0, OI_STATE])] = s
    P = net.plant_arrays()
    w = kernel.new_work(P)
    dy = np.zeros_like(y)
    assert kernel.evaluate(0, 0.0, y, net.initial_mode(), P, u, dy, w)
    return {name: float(w.q[e]) for e, name in enumerate(net.edge_names)}


SIDES = {"P_A": 1.0, "B_RB": 1.0, "P_B": -1.0, "A_RA": -1.0}
# upstream, downstream [Pa]: P-A and P-B subsonic (4/7 > b), A-RA and B-RB choked (1/4 < b)
PRESSURES = {"P_A": (7e5, 4e5), "P_B": (7e5, 4e5), "A_RA": (4e5, 1e5), "B_RB": (4e5, 1e5)}


@pytest.mark.parametrize("s", [-1.0, -0.6, -0.2, -0.05, -0.02, 0.0, 0.03, 0.3, 0.75, 1.0])
def test_static_flow_follows_the_characteristic_and_iso6358(tmp_path: Path, s: float) -> None:
    """At a fixed spool position each path passes ISO 6358 flow through C o(s)."""
    q = flows_at(bench(tmp_path), s)
    assert q["valve.command"] == 0.0
    for path, side in SIDES.items():
        p1, p2 = PRESSURES[path]
        expected = iso6358(p1, T0, p2, C_FULL * characteristic(s, side))
        # positive flow goes from the path's first port to its second: downhill in all four
        assert q[f"valve.{path}"] == pytest.approx(expected, rel=1e-12), path


def test_full_opening_is_the_datasheet_conductance(tmp_path: Path) -> None:
    """At full travel P-A passes C of the datasheet: choked flow C rho0 p1 with p2 low."""
    q = flows_at(bench(tmp_path), 1.0)
    # A-RA is closed to its leakage, so its flow is LEAK times the choked flow
    choked_A = C_FULL * RHO0 * 4e5
    assert q["valve.A_RA"] == pytest.approx(LEAK * choked_A, rel=1e-12)
    assert q["valve.B_RB"] == pytest.approx(choked_A, rel=1e-12)


def test_leakage_at_centre(tmp_path: Path) -> None:
    """Centred (and anywhere within the overlap) every path is open to its leakage only."""
    for s in (0.0, 0.5 * OVERLAP, -0.5 * OVERLAP):
        q = flows_at(bench(tmp_path), s)
        assert q["valve.P_A"] == pytest.approx(LEAK * iso6358(7e5, T0, 4e5, C_FULL),
                                               rel=1e-12)
        assert q["valve.A_RA"] == pytest.approx(LEAK * C_FULL * RHO0 * 4e5, rel=1e-12)


def test_underlap_opens_both_sides_at_centre(tmp_path: Path) -> None:
    """With underlap e < 0 the centre opens every path to lambda + (1 - lambda) (-e)/(1 - e)."""
    q = flows_at(bench(tmp_path, overlap=-0.1), 0.0)
    o = LEAK + (1.0 - LEAK) * 0.1 / 1.1
    assert q["valve.P_A"] == pytest.approx(iso6358(7e5, T0, 4e5, C_FULL * o), rel=1e-12)
    assert q["valve.P_B"] == pytest.approx(iso6358(7e5, T0, 4e5, C_FULL * o), rel=1e-12)


def spool_step(tmp_path: Path, zeta: float) -> tuple[np.ndarray, np.ndarray]:
    path = bench(tmp_path, t_end="60 ms", initial="0", zeta=zeta,
                 switch='{ t = "10 ms", position = "0.8" }', extra='max_step = "0.02 ms"')
    res = pneumo.load(path).run()
    return res.t, res["valve.spool"]


@pytest.mark.parametrize("zeta", [0.3, 0.7])
def test_spool_step_response_is_the_closed_form(tmp_path: Path, zeta: float) -> None:
    """A command step of 0.8 at 10 ms: s(t) = 0.8 (1 - e^(-zeta wn t) sin(wd t + acos
    zeta) / sqrt(1 - zeta^2)); overshoot exp(-zeta pi / sqrt(1 - zeta^2)) at pi / wd."""
    t, s = spool_step(tmp_path, zeta)
    wn = 2.0 * math.pi * F_N
    root = math.sqrt(1.0 - zeta**2)
    wd = wn * root
    tau = np.maximum(t - 0.01, 0.0)
    closed = 0.8 * (1.0 - np.exp(-zeta * wn * tau) / root * np.sin(wd * tau + math.acos(zeta)))
    assert np.all(s[t <= 0.01] == 0.0)
    assert np.max(np.abs(s - closed)) < 1e-4 * 0.8
    k = int(np.argmax(s))
    overshoot = s[k] / 0.8 - 1.0
    assert overshoot == pytest.approx(math.exp(-zeta * math.pi / root), rel=1e-3)
    assert t[k] - 0.01 == pytest.approx(math.pi / wd, abs=2e-5)
    assert s[-1] == pytest.approx(0.8, abs=1e-4 if zeta > 0.5 else 2e-3)


def test_voltage_and_command_signals(tmp_path: Path) -> None:
    """"7.5 V" is the command 0.5; the signals give command, voltage and spool."""
    path = bench(tmp_path, t_end="80 ms", initial="5 V", zeta=0.7,
                 switch='{ t = "10 ms", position = "7.5 V" }')
    res = pneumo.load(path).run()
    assert res["valve.command"][0] == 0.0 and res["valve.command"][-1] == 0.5
    assert res["valve.voltage"][-1] == pytest.approx(7.5)
    assert res["valve.spool"][-1] == pytest.approx(0.5, abs=1e-4)
    assert res["valve.P_A.opening"][-1] == pytest.approx(characteristic(
        res["valve.spool"][-1], 1.0), rel=1e-12)
    assert res["valve.P_B.opening"][-1] == pytest.approx(LEAK, rel=1e-12)


EXAMPLE = Path(__file__).parents[1] / "examples" / "components" / "proportional_valve.toml"


def test_example_bookkeeping_closes() -> None:
    """The open-loop example: mass and energy bookkeeping close to 1e-9 relative, and the
    piston moves out on a positive command and back on a negative one."""
    sim = pneumo.load(EXAMPLE)
    res = sim.run()
    total, scale = mass_balance(res, sim.network)
    assert relative_drift(total, scale) < 1e-9
    total, scale = energy_balance(res, sim.network)
    assert relative_drift(total, scale) < 1e-9
    x = res["cylinder.x"]
    assert x.max() > 0.05
    assert x[-1] < x.max() - 0.05


def test_plant_command_input(tmp_path: Path) -> None:
    """``valve.command`` through the stepping API moves the spool as the schedule would."""
    plant = pneumo.load(bench(tmp_path, t_end="1 s", zeta=0.7)).plant(follow_schedule=False)
    assert "valve.command" in plant.inputs
    out = plant.step(0.05, {"valve.command": -0.4})
    assert out["valve.spool"] == pytest.approx(-0.4, abs=1e-4)
    with pytest.raises(InputError, match="from -1 to 1"):
        plant.step(0.01, {"valve.command": 1.5})


@pytest.mark.parametrize("key, value, allowed", [
    ("natural_frequency", '"-5 Hz"', "greater than 0"),
    ("damping_ratio", "0", "greater than 0"),
    ("overlap", "0.9", "less than or equal to 0.5"),
    ("leakage", "1.0", "less than 1"),
])
def test_bad_parameters_are_refused(tmp_path: Path, key: str, value: str, allowed: str,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    """One line naming the file, the key, the value and what is allowed; exit code 2."""
    template = {"natural_frequency": "f_n", "damping_ratio": "zeta", "overlap": "overlap",
                "leakage": "leak"}[key]
    path = bench(tmp_path, **{template: value.strip('"') if template == "f_n" else value})
    assert main(["run", str(path), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1
    assert str(path) in err and f"components.valve.{key}" in err and allowed in err


@pytest.mark.parametrize("text", ["1.5", "11 V", "open"])
def test_bad_command_is_refused(tmp_path: Path, text: str,
                                capsys: pytest.CaptureFixture[str]) -> None:
    path = bench(tmp_path, switch=f'{{ t = "10 ms", position = "{text}" }}')
    assert main(["run", str(path), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "schedule.valve.switch[0].position" in err and text in err and "10 V" in err


def test_reference_solver_agrees(tmp_path: Path) -> None:
    """The reference solver (scipy) integrates the same spool: final position and the
    tank pressures agree with the fast solver."""
    path = bench(tmp_path, t_end="40 ms", zeta=0.7, switch='{ t = "5 ms", position = "-0.6" }')
    fast = pneumo.load(path).run(solver="fast")
    ref = pneumo.load(path).run(solver="reference")
    assert ref["valve.spool"][-1] == pytest.approx(fast["valve.spool"][-1], abs=1e-5)
    assert ref["tank_A.p"][-1] == pytest.approx(fast["tank_A.p"][-1], rel=1e-4)
    assert ref["tank_B.p"][-1] == pytest.approx(fast["tank_B.p"][-1], rel=1e-4)
