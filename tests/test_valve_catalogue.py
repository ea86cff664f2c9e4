"""The valve catalogue: every type's paths and positions, centres, monostable valves, the pair.

Each behaviour is checked on a scenario written to a temporary folder and run
through the public API: the open paths of each position from the recorded
``VALVE.PATH.opening`` signals, the centres on a double-acting cylinder, the
spring return of monostable valves, and the errors a user sees from
``pneumo run``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

import pneumo
from helpers import load_text
from pneumo.cli import main
from pneumo.components import COMPONENT_TYPES
from pneumo.components.valve_types import VALVES
from pneumo.errors import InputError

P_SUPPLY = 6.0e5
P_AMB = 1.0e5

FIVE = {"P_A": ("P", "A"), "B_RB": ("B", "RB"), "P_B": ("P", "B"), "A_RA": ("A", "RA")}
FOUR = {"P_A": ("P", "A"), "B_R": ("B", "R"), "P_B": ("P", "B"), "A_R": ("A", "R")}
FIVE_2 = {"extend": {"P_A", "B_RB"}, "retract": {"P_B", "A_RA"}}
FOUR_2 = {"extend": {"P_A", "B_R"}, "retract": {"P_B", "A_R"}}
PAIR_A = {"charge": {"P_A"}, "hold": set(), "exhaust": {"A_RA"}}
PAIR_B = {"charge": {"P_B"}, "hold": set(), "exhaust": {"B_RB"}}


def centred(two: dict[str, set[str]], centre: set[str]) -> dict[str, set[str]]:
    """The positions of a 3-position valve, in the order extend, centre, retract."""
    return {"extend": two["extend"], "centre": centre, "retract": two["retract"]}


#: type -> (paths with their ports, open paths of each position), written out by hand
CATALOGUE: dict[str, tuple[dict[str, tuple[str, str]], dict[str, set[str]]]] = {
    "valve_3_2": ({"P_A": ("P", "A"), "A_R": ("A", "R")}, {"open": {"P_A"}, "closed": {"A_R"}}),
    "valve_4_2": (FOUR, FOUR_2),
    "valve_5_2": (FIVE, FIVE_2),
    "valve_4_3_closed": (FOUR, centred(FOUR_2, set())),
    "valve_4_3_exhaust": (FOUR, centred(FOUR_2, {"A_R", "B_R"})),
    "valve_4_3_pressure": (FOUR, centred(FOUR_2, {"P_A", "P_B"})),
    "valve_5_3_closed": (FIVE, centred(FIVE_2, set())),
    "valve_5_3_exhaust": (FIVE, centred(FIVE_2, {"A_RA", "B_RB"})),
    "valve_5_3_pressure": (FIVE, centred(FIVE_2, {"P_A", "P_B"})),
    "valve_pair_5_2": (
        {"P_A": ("P", "A"), "A_RA": ("A", "RA"), "P_B": ("P", "B"), "B_RB": ("B", "RB")},
        {f"{a}-{b}": PAIR_A[a] | PAIR_B[b] for a in PAIR_A for b in PAIR_B},
    ),
}


def scenario(valve: str, initial: str, switches: Sequence[tuple[float, str]] = (),
             *, extra: str = "", x0: str = "200 mm", pA0: str = "1 bar abs",
             pB0: str = "1 bar abs", static: str = "3000 N", coulomb: str = "2500 N",
             t_end: str = "0.1 s") -> str:
    """An 80/36 x 400 mm cylinder (or, for a 3/2 valve, a 1 L tank) behind one valve.

    The default friction (static 3000 N) holds the piston against the largest
    pneumatic force of a 6 bar abs supply (about 2.5 kN).
    """
    ports = list(VALVES[valve].ports)
    if valve == "valve_3_2":
        plant = '[components.tank]\ntype = "tank"\nV = "1 L"\np = "3 bar abs"\n'
        joins = '["valve.A", "tank"], ["valve.R", "exhaust"]'
    else:
        plant = f"""
[components.cylinder]
type = "cylinder"
bore = "80 mm"
rod = "36 mm"
stroke = "400 mm"
dead_volume_A = "5.0e-5 m^3"
dead_volume_B = "5.0e-5 m^3"
x0 = "{x0}"
pA0 = "{pA0}"
pB0 = "{pB0}"

[components.load]
type = "load"
mass = "5 kg"
coulomb = "{coulomb}"
static = "{static}"
"""
        exhausts = ", ".join(f'"valve.{p}"' for p in ports if p.startswith("R"))
        joins = (f'["valve.A", "cylinder.A"], ["valve.B", "cylinder.B"], '
                 f'[{exhausts}, "exhaust"], ["cylinder.rod", "load.rod"]')
    switch = ", ".join(f'{{ t = {t!r}, position = "{pos}" }}' for t, pos in switches)
    return f"""
[scenario]
name = "catalogue"

[simulation]
t_end = "{t_end}"

[gas]
thermal = "adiabatic"

[ambient]
p = "1.0e5 Pa abs"
T = "293.15 K"

[components.supply]
type = "source"
p = "{P_SUPPLY} Pa abs"

[components.exhaust]
type = "ambient"

[components.valve]
type = "{valve}"
flow = {{ C = "4.0 dm^3/(s bar)", b = 0.3 }}
{extra}
{plant}
[circuit]
connections = [["supply", "valve.P"], {joins}]

[schedule.valve]
initial = "{initial}"
switch = [{switch}]
"""


def at(result: pneumo.Result, name: str, t: float) -> float:
    """``name`` interpolated at time ``t`` [s]."""
    return float(np.interp(t, result.t, result[name]))


def after(result: pneumo.Result, t: float) -> int:
    """Index of the first record later than ``t`` [s]."""
    return int(np.searchsorted(result.t, t, side="right"))


@pytest.mark.parametrize("kind", CATALOGUE)
def test_each_type_has_its_ports_paths_and_positions(kind: str) -> None:
    paths, positions = CATALOGUE[kind]
    cls = VALVES[kind]
    assert COMPONENT_TYPES[kind] is cls
    assert cls.paths == paths
    assert {pos: set(open_) for pos, open_ in cls.positions.items()} == positions
    assert set(cls.ports) == {port for pair in paths.values() for port in pair}


@pytest.mark.parametrize("kind", CATALOGUE)
def test_each_position_opens_its_paths_in_a_run(kind: str, tmp_path: Path) -> None:
    """Stepping through every position: the recorded openings are 1 on its paths, 0 elsewhere."""
    paths, positions = CATALOGUE[kind]
    names = list(positions)
    dt = 0.002
    switches = [(dt * (i + 1), pos) for i, pos in enumerate(names[1:])]
    r = load_text(tmp_path, scenario(kind, names[0], switches,
                                     t_end=f"{dt * len(names)} s")).run()
    for i, pos in enumerate(names):
        t_mid = dt * (i + 0.5)
        for path in paths:
            expected = 1.0 if path in positions[pos] else 0.0
            assert at(r, f"valve.{path}.opening", t_mid) == expected, (pos, path)


def test_closed_centre_holds_both_chambers(tmp_path: Path) -> None:
    # extend for 10 ms with the piston held by friction, then close the centre mid-fill
    r = load_text(tmp_path, scenario("valve_4_3_closed", "extend", [(0.01, "centre")],
                                     pB0="4 bar abs", t_end="0.2 s")).run()
    start = after(r, 0.01)
    pA, pB = r["cylinder.A.p"], r["cylinder.B.p"]
    assert 1.2 * P_AMB < pA[start] < 0.9 * P_SUPPLY  # caught mid-fill, not trivially at a limit
    assert pB[start] < 0.97 * pB[0]
    assert pA[-1] == pytest.approx(pA[start], rel=1e-9)
    assert pB[-1] == pytest.approx(pB[start], rel=1e-9)
    assert np.ptp(r["cylinder.x"]) == 0.0


@pytest.mark.parametrize("kind", ["valve_4_3_exhaust", "valve_5_3_exhaust"])
def test_exhaust_centre_vents_both_chambers(kind: str, tmp_path: Path) -> None:
    r = load_text(tmp_path, scenario(kind, "extend", [(0.3, "centre")], t_end="2.0 s",
                                     pB0="4 bar abs")).run()
    assert at(r, "cylinder.A.p", 0.3) == pytest.approx(P_SUPPLY, rel=0.01)
    for chamber in ("A", "B"):
        assert r[f"cylinder.{chamber}.p"][-1] == pytest.approx(P_AMB, rel=0.01)


@pytest.mark.parametrize("kind", ["valve_4_3_pressure", "valve_5_3_pressure"])
def test_pressure_centre_pressurises_both_chambers_and_extends(kind: str,
                                                               tmp_path: Path) -> None:
    r = load_text(tmp_path, scenario(kind, "centre", x0="100 mm", pA0="1 bar abs",
                                     pB0="6 bar abs", static="40 N", coulomb="40 N",
                                     t_end="2.0 s")).run()
    for chamber in ("A", "B"):
        assert r[f"cylinder.{chamber}.p"][-1] == pytest.approx(P_SUPPLY, rel=0.01)
    x = r["cylinder.x"]
    # the cap side is larger than the annulus: the piston extends, here to its end stop
    assert x[-1] > x[0] + 0.1
    assert x[-1] == pytest.approx(0.4, abs=1e-6)


@pytest.mark.parametrize(("kind", "rest", "on"), [
    ("valve_5_2", None, "extend"),          # default rest: retract
    ("valve_4_2", "extend", "retract"),
    ("valve_5_2", "extend", "retract"),
])
def test_monostable_off_is_the_rest_position(kind: str, rest: str | None, on: str,
                                             tmp_path: Path) -> None:
    extra = 'actuation = "monostable"\nswitching_time = "5 ms"\n'
    extra += f'rest = "{rest}"\n' if rest else ""
    rest = rest or "retract"
    words = load_text(tmp_path, scenario(kind, "off", [(0.01, "on"), (0.05, "off")],
                                         extra=extra, static="40 N", coulomb="40 N"),
                      name="words.toml").run()
    names = load_text(tmp_path, scenario(kind, rest, [(0.01, on), (0.05, rest)],
                                         extra=extra, static="40 N", coulomb="40 N"),
                      name="names.toml").run()
    assert words.names == names.names
    for name in names.names:
        np.testing.assert_array_equal(words[name], names[name], err_msg=name)
    open_in_rest = sorted(CATALOGUE[kind][1][rest])[0]
    assert at(words, f"valve.{open_in_rest}.opening", 0.005) == 1.0
    assert at(words, f"valve.{open_in_rest}.opening", 0.03) == 0.0


def test_spring_return_ramps_over_switching_time_off(tmp_path: Path) -> None:
    extra = ('actuation = "monostable"\nswitching_time = "5 ms"\n'
             'switching_time_off = "20 ms"\n')
    r = load_text(tmp_path, scenario("valve_5_2", "off", [(0.01, "on"), (0.05, "off")],
                                     extra=extra)).run()
    opening = "valve.P_A.opening"
    # on: the solenoid opens P-A over switching_time
    assert at(r, opening, 0.01) == 0.0
    assert at(r, opening, 0.0125) == pytest.approx(0.5, abs=1e-12)
    assert at(r, opening, 0.015) == pytest.approx(1.0, abs=1e-12)
    # off: the spring closes it over switching_time_off, linearly, from 1 to 0
    for k in range(6):
        tk = 0.05 + 0.004 * k
        assert at(r, opening, tk) == pytest.approx(1.0 - k / 5.0, abs=1e-12), tk
    assert at(r, opening, 0.0699) > 0.0
    o, t = r[opening], r.t
    assert np.all(o[t >= 0.07] == 0.0)
    assert np.all(o[(t > 0.015) & (t <= 0.05)] == 1.0)
    # the paths it opens instead ramp the same way
    assert at(r, "valve.P_B.opening", 0.06) == pytest.approx(0.5, abs=1e-12)


@pytest.mark.parametrize(("normally", "p_end"), [("closed", P_AMB), ("open", P_SUPPLY)])
def test_3_2_rest_position_follows_normally(normally: str, p_end: float,
                                            tmp_path: Path) -> None:
    """At rest a normally closed 3/2 vents its outlet, a normally open one feeds it."""
    extra = f'normally = "{normally}"\n' if normally == "open" else ""
    rest = load_text(tmp_path, scenario("valve_3_2", "off", extra=extra, t_end="2 s"),
                     name="rest.toml").run()
    assert rest["tank.p"][-1] == pytest.approx(p_end, rel=0.01)
    on = load_text(tmp_path, scenario("valve_3_2", "on", extra=extra, t_end="2 s"),
                   name="on.toml").run()
    other = P_SUPPLY if p_end == P_AMB else P_AMB
    assert on["tank.p"][-1] == pytest.approx(other, rel=0.01)
    named = load_text(tmp_path, scenario("valve_3_2", normally, extra=extra, t_end="2 s"),
                      name="named.toml").run()
    np.testing.assert_array_equal(named["tank.p"], rest["tank.p"])


def test_pair_charge_hold_fills_a_and_locks_b(tmp_path: Path) -> None:
    r = load_text(tmp_path, scenario("valve_pair_5_2", "charge-hold", pB0="3 bar abs",
                                     t_end="1 s")).run()
    assert r["cylinder.A.p"][-1] == pytest.approx(P_SUPPLY, rel=0.01)
    mB = r["cylinder.B.m"]
    assert np.ptp(mB) <= 1e-12 * mB.max()
    assert r["cylinder.B.p"][-1] == pytest.approx(3e5, rel=1e-9)


def test_pair_hold_hold_locks_both(tmp_path: Path) -> None:
    r = load_text(tmp_path, scenario("valve_pair_5_2", "charge-exhaust",
                                     [(0.01, "hold-hold")], pB0="3 bar abs",
                                     t_end="0.3 s")).run()
    start = after(r, 0.01)
    for chamber in ("A", "B"):
        m = r[f"cylinder.{chamber}.m"]
        assert m[start] != pytest.approx(m[0], rel=1e-3)  # it did change before the hold
        assert m[-1] == pytest.approx(m[start], rel=1e-12)
        assert np.ptp(m[start:]) <= 1e-12 * m.max()


def test_pair_exhaust_charge_retracts(tmp_path: Path) -> None:
    # 3 bar on the cap side against 4 bar on the annulus: retracting from the start
    r = load_text(tmp_path, scenario("valve_pair_5_2", "exhaust-charge", pA0="3 bar abs",
                                     pB0="4 bar abs", static="40 N", coulomb="40 N",
                                     t_end="1 s")).run()
    x = r["cylinder.x"]
    # retracting from the start; the air trapped in A may bounce it back a little on the way
    assert x.max() == x[0]
    assert np.all(r["cylinder.v"] <= 0.01)
    assert x[-1] == pytest.approx(0.0, abs=1e-6)  # all the way back to its end stop
    assert r["cylinder.B.p"][-1] == pytest.approx(P_SUPPLY, rel=0.01)


# errors


def run_cli(path: Path, capsys: pytest.CaptureFixture[str]) -> str:
    """``pneumo run PATH``: assert exit code 2 and return the one line on stderr."""
    code = main(["run", str(path), "-q"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.splitlines()) == 1, err
    return err


@pytest.mark.parametrize(("kind", "allowed"), [
    ("valve_4_3_exhaust", "extend, centre, retract"),
    ("valve_3_2", "open, closed, on (= open), off (= closed)"),
    ("valve_pair_5_2", "charge-charge, charge-hold, charge-exhaust, hold-charge"),
])
def test_unknown_position_names_the_key_and_the_positions(
        kind: str, allowed: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    first = next(iter(CATALOGUE[kind][1]))
    path = tmp_path / "bad.toml"
    path.write_text(scenario(kind, first, [(0.01, first), (0.02, "middle")]))
    err = run_cli(path, capsys)
    for fragment in (str(path), "schedule.valve.switch[1].position", "'middle'", allowed, kind):
        assert fragment in err, (fragment, err)


@pytest.mark.parametrize("word", ["on", "off"])
@pytest.mark.parametrize("kind", ["valve_5_2", "valve_4_2", "valve_5_3_closed"])
def test_on_off_rejected_without_a_spring(kind: str, word: str, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(scenario(kind, word))
    err = run_cli(path, capsys)
    positions = ", ".join(CATALOGUE[kind][1])
    for fragment in ("schedule.valve.initial", f"'{word}'", f"a position of a {kind}: "
                     f"{positions}"):
        assert fragment in err, (fragment, err)
    if kind != "valve_5_3_closed":
        assert 'actuation = "monostable"' in err


@pytest.mark.parametrize(("kind", "extra", "fragments"), [
    ("valve_5_2", 'rest = "extend"', ["components.valve", "'rest'", "monostable"]),
    ("valve_4_2", 'switching_time_off = "5 ms"',
     ["components.valve", "'switching_time_off'", "monostable"]),
    ("valve_4_2", 'actuation = "monostable"\nrest = "centre"',
     ["components.valve", "'centre'", "extend, retract"]),
    ("valve_3_2", 'normally = "shut"', ["components.valve.normally", "shut", "closed"]),
    ("valve_3_2", 'actuation = "bistable"', ["components.valve.actuation", "monostable"]),
    ("valve_5_3_closed", 'actuation = "monostable"',
     ["components.valve.actuation", "unknown key"]),
    ("valve_pair_5_2", 'switching_time_off = "5 ms"',
     ["components.valve.switching_time_off", "unknown key"]),
])
def test_bad_actuation_parameters(kind: str, extra: str, fragments: list[str], tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(scenario(kind, next(iter(CATALOGUE[kind][1])), extra=extra))
    err = run_cli(path, capsys)
    for fragment in fragments:
        assert fragment in err, (fragment, err)


@pytest.mark.parametrize("kind", CATALOGUE)
def test_path_overrides_are_checked_for_every_type(kind: str, tmp_path: Path) -> None:
    paths, positions = CATALOGUE[kind]
    first = next(iter(paths))
    initial = next(iter(positions))
    good = scenario(kind, initial, extra=f'paths.{first} = {{ C = "1.0 dm^3/(s bar)" }}')
    valve = load_text(tmp_path, good, name="good.toml").scenario.components["valve"]
    assert isinstance(valve, VALVES[kind])
    conductance = valve.path_flow(first).C
    assert conductance == pytest.approx(1e-8)
    bad = scenario(kind, initial, extra='paths.X_Y = { C = "1.0 dm^3/(s bar)" }')
    with pytest.raises(InputError) as info:
        load_text(tmp_path, bad, name="bad.toml")
    assert info.value.key == "components.valve"
    assert f"unknown path 'X_Y' in 'paths'; a {kind} has {', '.join(paths)}" in str(info.value)
    incomplete = scenario(kind, initial, extra=f'paths.{first} = {{ law = "nozzle" }}')
    with pytest.raises(InputError, match=f"path {first}: a nozzle path needs 'area'"):
        load_text(tmp_path, incomplete, name="incomplete.toml")
