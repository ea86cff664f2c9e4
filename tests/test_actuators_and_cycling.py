"""Actuators and cycling: the single-acting cylinder, the seed's load spring, mechanism and
Stribeck friction, and continuous cycling by reversal at the stroke ends.

Small 40/16 x 100 mm cylinders on short runs; every check is a closed form or an
exact identity between recorded signals.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from helpers import P_AMB, load_text, write_scenario
from pneumo.circuit import network as nw
from pneumo.cli import main
from pneumo.results.result import Result

G_N = 9.80665
A_CAP = 0.25 * math.pi * 0.040**2


def head(t_end: str, p_supply: str) -> str:
    return f"""
[scenario]
name = "actuator"

[simulation]
t_end = "{t_end}"

[gas]
thermal = "adiabatic"

[ambient]
p = "1e5 Pa abs"
T = "293.15 K"

[components.supply]
type = "source"
p = "{p_supply}"

[components.exhaust]
type = "ambient"
"""


CYLINDER = """
[components.cylinder]
type = "cylinder"
bore = "40 mm"
rod = "16 mm"
stroke = "100 mm"
dead_volume_A = "5 cm^3"
dead_volume_B = "5 cm^3"
"""


def double_acting(load: str, *, p_supply: str = "3 bar abs", t_end: str = "0.3 s",
                  schedule: str = 'initial = "extend"', C: str = "1 dm^3/(s bar)") -> str:
    """A 40/16 x 100 mm cylinder behind a 5/2 valve; ``load`` is the body of its load table."""
    return head(t_end, p_supply) + CYLINDER + f"""
[components.valve]
type = "valve_5_2"
flow = {{ C = "{C}", b = 0.3 }}

[components.load]
type = "load"
{load}

[circuit]
connections = [
    ["supply", "valve.P"],
    ["valve.A", "cylinder.A"],
    ["valve.B", "cylinder.B"],
    ["valve.RA", "valve.RB", "exhaust"],
    ["cylinder.rod", "load.rod"],
]

[schedule.valve]
{schedule}
"""


# --------------------------------------------------------------------------- single-acting

SPRING_RATE, PRELOAD = 5000.0, 50.0


def single_acting() -> str:
    return head("0.6 s", "3 bar abs") + """
[components.cylinder]
type = "cylinder_single"
bore = "40 mm"
rod = "16 mm"
stroke = "100 mm"
dead_volume_A = "5 cm^3"
spring_rate = "5000 N/m"
spring_preload = "50 N"

[components.load]
type = "load"
mass = "1 kg"
viscous = "150 N s/m"

[components.valve]
type = "valve_3_2"
flow = { C = "1 dm^3/(s bar)", b = 0.3 }

[circuit]
connections = [
    ["supply", "valve.P"],
    ["valve.A", "cylinder.A"],
    ["valve.R", "exhaust"],
    ["cylinder.rod", "load.rod"],
]

[schedule.valve]
initial = "open"
switch = [{ t = "0.3 s", position = "closed" }]
"""


def test_single_acting_cylinder_balances_its_spring_and_returns(tmp_path: Path) -> None:
    r = load_text(tmp_path, single_acting()).run()
    t, x = r.t, r["cylinder.x"]
    held = np.searchsorted(t, 0.3) - 1
    pA = r["cylinder.A.p"][held]
    assert pA == pytest.approx(3e5, rel=1e-4)
    # (pA - p0) A_D = F_0 + k x: the rod side breathes, so p0 acts on the whole piston
    x_eq = ((pA - P_AMB) * A_CAP - PRELOAD) / SPRING_RATE
    assert 0.02 < x_eq < 0.08
    assert x[held] == pytest.approx(x_eq, rel=1e-4)
    assert abs(r["cylinder.v"][held]) < 1e-4
    np.testing.assert_allclose(r["cylinder.F_spring"], PRELOAD + SPRING_RATE * x, rtol=1e-12)
    # exhausted, the spring pushes it home onto the retracted stop and it stays there
    home = [ev for ev in r.events if ev.kind == "end_stop" and ev.t > 0.3]
    assert home and home[0].mode_before == -1
    assert x[-1] == 0.0
    assert r["cylinder.mode"][-1] == 0.0
    assert "cylinder.B.p" not in r.signals


# --------------------------------------------------------------------------- load spring

def test_load_spring_engages_beyond_s_cs(tmp_path: Path) -> None:
    Cs, s_cs = 5000.0, 0.02
    r = load_text(tmp_path, double_acting(
        'mass = "1 kg"\nviscous = "150 N s/m"\nspring_stiffness = "5000 N/m"\n'
        'spring_engage = "20 mm"', t_end="0.4 s")).run()
    x = r["cylinder.x"]
    np.testing.assert_allclose(r["cylinder.F_spring"], Cs * np.maximum(0.0, x - s_cs),
                               rtol=1e-12, atol=1e-12)
    assert np.any(x < s_cs) and np.any(x > s_cs)
    # at rest: (pA - p0) A_D = Cs (x - s_Cs) with chamber B vented to p0
    pA, pB = r["cylinder.A.p"][-1], r["cylinder.B.p"][-1]
    assert pA == pytest.approx(3e5, rel=1e-4)
    assert pB == pytest.approx(P_AMB, rel=1e-4)
    A_rod = 0.25 * math.pi * 0.016**2
    drive = pA * A_CAP - pB * (A_CAP - A_rod) - P_AMB * A_rod
    assert x[-1] == pytest.approx(s_cs + drive / Cs, rel=1e-4)
    assert x[-1] < 0.1  # short of the end stop


# --------------------------------------------------------------------------- friction

def _sliding(r: Result) -> np.ndarray:
    return r["cylinder.mode"] != 0.0


def test_mechanism_friction_adds_mu_m_g(tmp_path: Path) -> None:
    mass, coulomb, mu = 5.0, 20.0, 0.8
    sim = load_text(tmp_path, double_acting(
        f'mass = "{mass} kg"\ncoulomb = "{coulomb} N"\nmechanism_friction = {mu}',
        p_supply="4 bar abs"))
    expected = coulomb + mu * mass * G_N
    assert sim.network.cyl_f[0, nw.CF_FC] == pytest.approx(expected, rel=1e-15)
    assert sim.network.cyl_f[0, nw.CF_FS] == pytest.approx(expected, rel=1e-15)
    r = sim.run()
    sliding = _sliding(r)
    assert sliding.sum() > 10
    np.testing.assert_allclose(r["cylinder.F_friction"][sliding],
                               r["cylinder.mode"][sliding] * expected, rtol=1e-9)
    # break-away when the driving force reaches coulomb + mu m g
    start = next(ev for ev in r.events if ev.mode_before == 0 and ev.mode_after == 1)
    row = int(np.searchsorted(r.t, start.t))
    assert r.t[row] == pytest.approx(start.t, abs=1e-12)
    assert r["cylinder.F_drive"][row] == pytest.approx(expected, rel=1e-6)
    before = r.t < start.t
    assert np.all(r["cylinder.F_drive"][before] <= expected * (1 + 1e-9))
    assert np.all(r["cylinder.x"][before] == 0.0)


def test_stribeck_friction_while_sliding(tmp_path: Path) -> None:
    Fc, Fs, vs, c = 40.0, 80.0, 0.02, 100.0
    r = load_text(tmp_path, double_acting(
        f'mass = "2 kg"\ncoulomb = "{Fc} N"\nstatic = "{Fs} N"\nviscous = "{c} N s/m"\n'
        f'stribeck_velocity = "{vs} m/s"', p_supply="4 bar abs",
        schedule='initial = "extend"\nswitch = [{ t = "0.15 s", position = "retract" }]')).run()
    sliding = _sliding(r)
    s = r["cylinder.mode"][sliding]
    v = r["cylinder.v"][sliding]
    expected = s * (Fc + (Fs - Fc) * np.exp(-((v / vs) ** 2))) + c * v
    np.testing.assert_allclose(r["cylinder.F_friction"][sliding], expected, rtol=1e-9,
                               atol=1e-9 * Fs)
    # both directions, and speeds where the Stribeck term matters
    assert np.any(s > 0) and np.any(s < 0)
    assert np.sum(np.abs(v) < vs) > 3
    assert np.any(np.abs(v) > 10 * vs)


# --------------------------------------------------------------------------- cycling

def cycling(count: int = 3, cylinder: str = "cylinder", at_extended: str = "retract") -> str:
    reverse = (f'reverse = {{ cylinder = "{cylinder}", at_extended = "{at_extended}", '
               f'count = {count} }}')
    return double_acting('mass = "2 kg"\ncoulomb = "20 N"', p_supply="6 bar abs",
                         t_end="1.2 s", schedule=f'initial = "extend"\n{reverse}')


@pytest.fixture(scope="module")
def cycled(tmp_path_factory: pytest.TempPathFactory) -> tuple[Result, Result]:
    sim = load_text(tmp_path_factory.mktemp("cycling"), cycling())
    return sim.run(), sim.run(solver="reference")


def _arrivals(r: Result) -> list[tuple[float, int]]:
    return [(ev.t, ev.mode_before) for ev in r.events
            if ev.kind == "end_stop" and ev.mode_before != 0]


def test_reversal_count_and_alternation(cycled: tuple[Result, Result]) -> None:
    r, _ = cycled
    N = 3
    arrivals = _arrivals(r)
    assert [d for _, d in arrivals] == [1, -1, 1, -1]
    assert len(arrivals) == N + 1
    assert [c.position for c in r.commands] == ["extend", "retract", "extend", "retract"]
    assert len(r.commands) == N + 1
    assert r.commands[0].t == 0.0
    # each reversal at the instant of the arrival that triggered it
    for cmd, (t_arr, _) in zip(r.commands[1:], arrivals[:N], strict=True):
        assert cmd.t == t_arr
    # after the last reversal the piston stays home
    x = r["cylinder.x"]
    assert x[-1] == 0.0
    assert np.all(x[r.t > arrivals[-1][0]] == 0.0)
    assert r.t[-1] == pytest.approx(1.2)


def test_reversal_times_agree_between_solvers(cycled: tuple[Result, Result]) -> None:
    fast, ref = cycled
    a, b = _arrivals(fast), _arrivals(ref)
    assert [d for _, d in a] == [d for _, d in b]
    np.testing.assert_allclose([t for t, _ in a], [t for t, _ in b], rtol=1e-4)


def test_cycling_metrics_follow_the_events(cycled: tuple[Result, Result]) -> None:
    r, _ = cycled
    m = r.metrics()
    arrivals = [t for t, _ in _arrivals(r)]
    assert m["strokes"] == 4.0
    assert m["cycles"] == 2.0
    assert m["t_extend"] == pytest.approx(arrivals[0], rel=1e-12)
    assert m["t_retract"] == pytest.approx(arrivals[1] - arrivals[0], rel=1e-12)
    assert m["air_nl"] is not None and m["air_nl"] > 0.0
    assert m["air_nl_per_cycle"] == pytest.approx(m["air_nl"] / 2.0, rel=1e-12)
    assert m["air_nl"] == pytest.approx(r["air.consumed"][-1] / 1.185 * 1e3, rel=1e-12)
    # each stroke's impact speed is the speed just before its arrival
    v = r["cylinder.v"]
    ext = [abs(v[np.searchsorted(r.t, t)]) for t, d in _arrivals(r) if d > 0]
    assert m["v_impact_extended"] == pytest.approx(max(ext), rel=1e-12)
    # a cycle can take at most the air that charges both chambers (dead volumes included)
    # to the supply pressure at ambient temperature; the strokes reverse on arrival,
    # before the chambers are full, and adiabatic charging admits less
    A_ann = A_CAP - 0.25 * math.pi * 0.016**2
    full = ((A_CAP + A_ann) * 0.1 + 10e-6) * (6e5 - 1e5) / (287.05 * 293.15) / 1.185 * 1e3
    assert 0.5 * full < m["air_nl_per_cycle"] < full


@pytest.mark.parametrize("kwargs, key", [
    ({"cylinder": "valve"}, "schedule.valve.reverse.cylinder"),
    ({"cylinder": "nothere"}, "schedule.valve.reverse.cylinder"),
    ({"at_extended": "sideways"}, "schedule.valve.reverse.at_extended"),
])
def test_bad_reversal_is_refused(tmp_path: Path, kwargs: dict[str, str], key: str,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, cycling(**kwargs))  # type: ignore[arg-type]
    assert main(["run", str(path), "-q"]) == 2
    err = capsys.readouterr().err
    assert key in err
    assert "Traceback" not in err
