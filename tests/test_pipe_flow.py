"""Pipes that behave like pipes: the steady law against an independent library, the
segment independence of a lumped pipe, and the waves of a distributed one.

The independent library is ``fluids`` (C. Bell): its isothermal compressible pipe flow
with the acceleration term (``isothermal_gas``), its critical pressure
(``P_isothermal_critical_flow``) and its friction factor (Clamond's exact Colebrook).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fluids import friction_factor as fluids_friction
from fluids.compressible import P_isothermal_critical_flow, isothermal_gas

from helpers import energy_balance, load_text, mass_balance, relative_drift
from pneumo.components.lines import default_segments
from pneumo.physics.fanno import fanno_length, fanno_pipe_flow, mach_squared
from pneumo.physics.lines import air_viscosity
from pneumo.physics.pipeflow import (
    RE_LAMINAR,
    RE_TURBULENT,
    critical_pressure_ratio,
    friction_factor,
    isothermal_pipe_flow,
)

R_AIR = 287.05
T_AMB = 293.15
MU = air_viscosity(T_AMB)
#: speed of sound of air at T_AMB [m/s]
C_SOUND = math.sqrt(1.4 * R_AIR * T_AMB)


def fluids_flow(p1: float, p2: float, d: float, L: float, roughness: float = 0.0,
                own_friction: bool = False) -> float:
    """Mass flow [kg/s] by fluids, the friction factor iterated to the flow it gives."""
    rho = p1 / (R_AIR * T_AMB)
    m = 1e-3 * d * d * p1 / math.sqrt(R_AIR * T_AMB)
    for _ in range(200):
        Re = 4.0 * m / (math.pi * d * MU)
        fd = friction_factor(Re, roughness / d) if own_friction else fluids_friction(
            Re, roughness / d)
        # below the critical pressure fluids refuses: the flow is the choked one
        p_c = P_isothermal_critical_flow(P=p1, fd=fd, D=d, L=L)
        new = isothermal_gas(rho, fd, P1=p1, P2=max(p2, p_c * (1.0 + 1e-12)), L=L, D=d)
        if abs(new - m) < 1e-13 * m:
            break
        m = new
    return new


GRID = [(p1, p2, d, L) for p1 in (2e5, 4e5, 7e5, 10e5)
        for p2 in (1e5, 0.5 * p1, 0.95 * p1)
        for d in (2e-3, 4e-3, 10e-3, 20e-3)
        for L in (0.1, 1.0, 10.0)]


def test_steady_flow_within_2_percent_of_fluids_over_the_grid() -> None:
    worst, choked, transitional = 0.0, 0, 0
    for p1, p2, d, L in GRID:
        q = isothermal_pipe_flow(p1, p2, T_AMB, d, L, 0.0, MU, R_AIR)
        Re = 4.0 * q / (math.pi * d * MU)
        # where the two friction laws are joined fluids switches at once; there the
        # compressible solution is checked with our friction factor
        in_blend = RE_LAMINAR < Re < RE_TURBULENT
        transitional += in_blend
        ref = fluids_flow(p1, p2, d, L, own_friction=in_blend)
        fd = friction_factor(Re, 0.0)
        choked += p2 < P_isothermal_critical_flow(P=p1, fd=fd, D=d, L=L)
        worst = max(worst, abs(q / ref - 1.0))
    assert worst < 0.02
    assert choked >= 30 and transitional >= 1
    assert worst < 1e-6  # in fact the same equations solved to round-off


def test_rough_pipe_within_2_percent_of_fluids() -> None:
    for roughness in (1.5e-6, 5e-5):  # drawn tubing, commercial steel
        for p1, p2, d, L in ((7e5, 1e5, 10e-3, 2.0), (7e5, 6e5, 6e-3, 5.0)):
            q = isothermal_pipe_flow(p1, p2, T_AMB, d, L, roughness, MU, R_AIR)
            assert q == pytest.approx(fluids_flow(p1, p2, d, L, roughness), rel=0.02)
    smooth = isothermal_pipe_flow(7e5, 6e5, T_AMB, 6e-3, 5.0, 0.0, MU, R_AIR)
    assert isothermal_pipe_flow(7e5, 6e5, T_AMB, 6e-3, 5.0, 5e-5, MU, R_AIR) < 0.97 * smooth


def test_friction_factor_is_fluids_outside_the_blend_and_continuous_in_it() -> None:
    for Re in (100.0, 1000.0, 2000.0):
        assert friction_factor(Re, 0.0) == pytest.approx(64.0 / Re, rel=1e-14)
    for Re in (4000.0, 1e4, 1e5, 1e6):
        for eps in (0.0, 1e-4, 1e-2):
            assert friction_factor(Re, eps) == pytest.approx(fluids_friction(Re, eps),
                                                              rel=1e-8)
    Re = np.linspace(RE_LAMINAR - 1.0, RE_TURBULENT + 1.0, 3403)
    f = np.array([friction_factor(x, 0.0) for x in Re])
    assert np.max(np.abs(np.diff(f))) < 2e-5  # no jump on a 1-wide grid
    assert np.all(np.diff(f * Re**2) > 0.0)  # the pressure drop grows with the flow


def test_the_issue_figures_friction_choking() -> None:
    # 7 bar abs to ambient, 2 m: the issue's 83 to 86 g/s (10 mm) and 8.9 g/s (4 mm)
    q10 = isothermal_pipe_flow(7e5, 1e5, T_AMB, 10e-3, 2.0, 0.0, MU, R_AIR)
    q4 = isothermal_pipe_flow(7e5, 1e5, T_AMB, 4e-3, 2.0, 0.0, MU, R_AIR)
    assert q10 == pytest.approx(83.0e-3, rel=0.005)
    assert q4 == pytest.approx(8.88e-3, rel=0.005)
    # below the critical back pressure the flow no longer grows
    p_c = 7e5 * critical_pressure_ratio(friction_factor(4.0 * q10 / (math.pi * 0.01 * MU), 0.0)
                                        * 2.0 / 0.01)
    assert 1e5 < p_c < 7e5
    at_pc = isothermal_pipe_flow(7e5, p_c, T_AMB, 10e-3, 2.0, 0.0, MU, R_AIR)
    assert at_pc == pytest.approx(q10, rel=1e-9)
    assert isothermal_pipe_flow(7e5, 1.05 * p_c, T_AMB, 10e-3, 2.0, 0.0, MU, R_AIR) < at_pc


HEAD = """
[scenario]
name = "pipe"

[simulation]
t_end = "{t_end}"

[gas]
thermal = "{thermal}"

[ambient]
p = "1e5 Pa abs"
T = "293.15 K"
"""


def blowdown(diameter: str, model: str, segments: int | None, t_end: str = "0.3 s") -> str:
    """7 bar abs through 2 m of pipe to the ambient, the pipe starting at ambient."""
    seg = f"segments = {segments}" if segments else ""
    return HEAD.format(t_end=t_end, thermal="isothermal") + f"""
[components.src]
type = "source"
p = "7 bar abs"

[components.line]
type = "pipe"
diameter = "{diameter}"
length = "2 m"
model = "{model}"
{seg}

[components.out]
type = "ambient"

[circuit]
connections = [["src", "line.a"], ["line.b", "out"]]
"""


def steady_flow(tmp_path: Path, text: str) -> float:
    r = load_text(tmp_path, text).run()
    q = [r[n] for n in r.names if n.startswith("line.friction") and n.endswith(".qm")]
    return float(np.mean([x[-1] for x in q]))


@pytest.mark.parametrize("diameter", ["10 mm", "4 mm"])
def test_lumped_pipe_is_segment_independent(tmp_path: Path, diameter: str) -> None:
    d = float(diameter.split()[0]) * 1e-3
    law = isothermal_pipe_flow(7e5, 1e5, T_AMB, d, 2.0, 0.0, MU, R_AIR)
    flows = {n: steady_flow(tmp_path, blowdown(diameter, "lumped", n)) for n in (1, 2, 10, 30)}
    for n, q in flows.items():
        assert q == pytest.approx(law, rel=0.02), n
    # the issue's figures of the old law were 129.8, 105.8, 93.2 g/s for 1, 2, 10 segments
    assert max(flows.values()) / min(flows.values()) < 1.02


def test_distributed_pipe_reaches_the_same_steady_flow(tmp_path: Path) -> None:
    law = isothermal_pipe_flow(7e5, 1e5, T_AMB, 10e-3, 2.0, 0.0, MU, R_AIR)
    q = steady_flow(tmp_path, blowdown("10 mm", "distributed", None))
    assert q == pytest.approx(law, rel=0.02)


def closed_line(segments: int, step: str = "1.01 bar abs", t_end: str = "0.16 s") -> str:
    """10 m of 20 mm pipe at ambient, opened at t = 0 to a source, closed by 1 cm^3."""
    return HEAD.format(t_end=t_end, thermal="adiabatic") + f"""
[components.src]
type = "source"
p = "{step}"

[components.line]
type = "pipe"
diameter = "20 mm"
length = "10 m"
model = "distributed"
segments = {segments}

[components.end]
type = "tank"
V = "1 cm^3"
p = "1 bar abs"

[circuit]
connections = [["src", "line.a"], ["line.b", "end"]]
"""


def wave(tmp_path: Path, segments: int) -> tuple[float, float]:
    """Arrival time at the closed end (half of the reflected rise) and the first mode's
    period (between the rises through the source pressure) [s]."""
    r = load_text(tmp_path, closed_line(segments)).run()
    t, p = r["t"], r["end.p"]
    ps = 1.01e5  # the source; the line starts at 1e5
    arrival = t[np.argmax(p > ps)]  # the reflection doubles the step: half of it is ps
    up = [t[j] for j in range(1, t.size) if p[j - 1] < ps <= p[j]]
    return float(arrival), float(up[1] - up[0]) if len(up) > 1 else math.nan


def test_wave_arrives_after_l_over_c_and_rings_at_4l_over_c(
        tmp_path: Path) -> None:
    L_c = 10.0 / C_SOUND
    errors = []
    for n in (10, 20, 40):
        arrival, period = wave(tmp_path, n)
        errors.append(abs(arrival / L_c - 1.0))
        # a line closed at one end and fed at the other: the quarter-wave mode
        assert period == pytest.approx(4.0 * L_c, rel=0.01)
    # convergence with the number of segments, and within 5 % from 20 segments
    assert errors[0] > errors[1] > errors[2]
    assert errors[1] < 0.05 and errors[2] < 0.03


def test_lumped_line_has_no_wave_delay(tmp_path: Path) -> None:
    text = closed_line(10).replace('model = "distributed"', 'model = "lumped"')
    r = load_text(tmp_path, text).run()
    # without gas inertia the far end starts to rise (+5 % of the step) long before L/c
    arrival = r["t"][np.argmax(r["end.p"] > 1e5 + 0.05 * 1e3)]
    assert arrival < 0.5 * 10.0 / C_SOUND


def test_distributed_line_conserves_mass_and_energy(tmp_path: Path) -> None:
    sim = load_text(tmp_path, closed_line(20, step="3 bar abs", t_end="0.1 s"))
    r = sim.run()
    total, scale = mass_balance(r, sim.network)
    assert relative_drift(total, scale) <= 1e-9
    energy, e_scale = energy_balance(r, sim.network)
    assert relative_drift(energy, e_scale) <= 1e-9


def test_default_segments() -> None:
    assert default_segments("lumped", 10.0) == 1
    assert default_segments("distributed", 0.3) == 1
    assert default_segments("distributed", 2.0) == 2
    assert default_segments("distributed", 2.5) == 3
    assert default_segments("distributed", 500.0) == 50


def test_bad_pipe_model_names_key_value_and_choices(tmp_path: Path) -> None:
    from pneumo.errors import InputError
    with pytest.raises(InputError, match=r"components\.line\.model.*'wavy'.*lumped"):
        load_text(tmp_path, blowdown("10 mm", "wavy", None))


# --------------------------------------------------------------------------- Fanno

def test_fanno_length_is_shapiros_table() -> None:
    # Shapiro (1953), Table B.3, k = 1.4: 4 f L*/D (Darcy f L*/D) at M = 0.2, 0.5, 0.8
    for M, table in ((0.2, 14.533), (0.5, 1.0691), (0.8, 0.07229)):
        assert fanno_length(M * M, 1.4)[0] == pytest.approx(table, rel=2e-4)
    assert fanno_length(1.0, 1.4)[0] == pytest.approx(0.0, abs=1e-15)


def test_fanno_flow_solves_its_equation_and_chokes() -> None:
    k, d, L = 1.4, 10e-3, 2.0
    A = 0.25 * math.pi * d * d
    q = fanno_pipe_flow(7e5, 5e5, T_AMB, d, L, 0.0, MU, k, R_AIR)
    G = q / A
    F1 = fanno_length(mach_squared(G, 7e5, T_AMB, k, R_AIR)[0], k)[0]
    F2 = fanno_length(mach_squared(G, 5e5, T_AMB, k, R_AIR)[0], k)[0]
    friction_length = F1 - F2
    assert friction_length == pytest.approx(friction_factor(G * d / MU, 0.0) * L / d, rel=1e-10)
    # choked: the outlet is sonic, and a lower back pressure passes no more
    choked = fanno_pipe_flow(7e5, 1e5, T_AMB, d, L, 0.0, MU, k, R_AIR)
    G = choked / A
    assert fanno_length(mach_squared(G, 7e5, T_AMB, k, R_AIR)[0], k)[0] == pytest.approx(
        friction_factor(G * d / MU, 0.0) * L / d, rel=1e-10)
    assert fanno_pipe_flow(7e5, 0.5e5, T_AMB, d, L, 0.0, MU, k, R_AIR) == pytest.approx(
        choked, rel=1e-10)
    # 2 m of 10 mm from 7 bar abs: 6 % above the isothermal choking (sonic at M = 1, not
    # at 1/sqrt(k))
    iso = isothermal_pipe_flow(7e5, 1e5, T_AMB, d, L, 0.0, MU, R_AIR)
    assert 1.03 < choked / iso < 1.08


@pytest.mark.parametrize("p2", [6.9e5, 6e5])
def test_fanno_meets_isothermal_at_low_mach(p2: float) -> None:
    # at low Mach numbers the static temperature barely falls: the two laws agree
    fanno = fanno_pipe_flow(7e5, p2, T_AMB, 6e-3, 10.0, 0.0, MU, 1.4, R_AIR)
    iso = isothermal_pipe_flow(7e5, p2, T_AMB, 6e-3, 10.0, 0.0, MU, R_AIR)
    assert fanno == pytest.approx(iso, rel=0.003)


def test_adiabatic_lumped_pipe_is_segment_independent(tmp_path: Path) -> None:
    law = fanno_pipe_flow(7e5, 1e5, T_AMB, 10e-3, 2.0, 0.0, MU, 1.4, R_AIR)
    for n in (1, 3, 10):
        text = blowdown("10 mm", "lumped", n).replace('model = "lumped"',
                                                     'model = "lumped"\nflow = "adiabatic"')
        assert steady_flow(tmp_path, text) == pytest.approx(law, rel=1e-9)


def test_adiabatic_distributed_pipe_is_refused(tmp_path: Path) -> None:
    from pneumo.errors import InputError
    text = blowdown("10 mm", "distributed", None).replace(
        'model = "distributed"', 'model = "distributed"\nflow = "adiabatic"')
    with pytest.raises(InputError, match=r"components\.line.*adiabatic"):
        load_text(tmp_path, text)


# --------------------------------------------------------------------------- by regime

def balance_residual(q: float, p1: float, p2: float, d: float, L: float,
                     roughness: float) -> float:
    """Relative residual of the isothermal balance (7.2a), or of the choked flux, at q."""
    G = q / (0.25 * math.pi * d * d)
    K = friction_factor(G * d / MU, roughness / d) * L / d
    A = 2.0 * math.log(p1 / p2)
    if (p1 / p2) ** 2 - 1.0 - A > K:  # choked: G = p1 / sqrt(z R T)
        return G * math.sqrt(R_AIR * T_AMB * critical_pressure_ratio(K) ** -2) / p1 - 1.0
    return G * G * R_AIR * T_AMB * (K + A) / ((p1 - p2) * (p1 + p2)) - 1.0


@pytest.mark.parametrize(("p1", "p2", "d", "L", "roughness", "regime"), [
    (2e5, 1.9999e5, 4e-3, 2.0, 0.0, "laminar"),
    (2e5, 1.998e5, 2e-3, 0.1, 0.0, "blend"),
    # a rough tube: the former iteration stopped at Re = 5051, its residual 3.6
    (1.679e5, 1.6739e5, 2.91e-3, 0.47, 7.19e-5, "blend"),
    (7e5, 6e5, 10e-3, 2.0, 1.5e-6, "turbulent"),
    (7e5, 1e5, 4e-3, 2.0, 5e-5, "choked"),
    (1.2e5, 5e3, 0.5e-3, 2.0, 0.0, "laminar choked"),
])
def test_the_law_solves_its_balance_in_every_regime(p1: float, p2: float, d: float, L: float,
                                                    roughness: float, regime: str) -> None:
    q = isothermal_pipe_flow(p1, p2, T_AMB, d, L, roughness, MU, R_AIR)
    Re = 4.0 * q / (math.pi * d * MU)
    # choked, the outlet sits at the critical pressure G sqrt(R T), above p2
    G = q / (0.25 * math.pi * d * d)
    assert (G * math.sqrt(R_AIR * T_AMB) > p2) == ("choked" in regime)
    if regime.startswith("laminar"):
        assert Re <= RE_LAMINAR
    elif regime == "blend":
        assert RE_LAMINAR < Re < RE_TURBULENT
    else:
        assert Re >= RE_TURBULENT
    assert abs(balance_residual(q, p1, p2, d, L, roughness)) < 1e-10


def test_tiny_drops_keep_their_digits() -> None:
    # p1^2 - p2^2 and ln(p1/p2) at a drop of 1.2e-9 p1: laminar, so the law is the closed
    # form A G^2 + B G = N, which for so small an A is Hagen-Poiseuille's B G = N
    p1, d, L = 523456.789, 4e-3, 2.0
    p2 = p1 * (1.0 - 1.234e-9)  # the former law: 1.9e-8 off
    q = isothermal_pipe_flow(p1, p2, T_AMB, d, L, 0.0, MU, R_AIR)
    N = (p1 - p2) * (p1 + p2) / (R_AIR * T_AMB)
    G = N / (64.0 * MU * L / (d * d))
    assert q == pytest.approx(G * 0.25 * math.pi * d * d, rel=1e-12, abs=0.0)


def test_fanno_at_tiny_drops_solves_its_equation() -> None:
    # the Mach number's square from its quadratic without cancellation, written here
    k, d, L, p1 = 1.4, 10e-3, 2.0, 7e5
    A = 0.25 * math.pi * d * d

    def mach2(G: float, p: float) -> float:
        Y = (G / p) ** 2 * R_AIR * T_AMB / k
        return 2.0 * Y / (1.0 + math.sqrt(1.0 + 2.0 * (k - 1.0) * Y))

    for drop in (1e-4, 1e-6):
        p2 = p1 * (1.0 - drop)
        G = fanno_pipe_flow(p1, p2, T_AMB, d, L, 0.0, MU, k, R_AIR) / A
        length = fanno_length(mach2(G, p1), k)[0] - fanno_length(mach2(G, p2), k)[0]
        assert length == pytest.approx(friction_factor(G * d / MU, 0.0) * L / d, rel=1e-8)
        q = G * A
        assert q == pytest.approx(isothermal_pipe_flow(p1, p2, T_AMB, d, L, 0.0, MU, R_AIR),
                                  rel=1e-3)
    # a drop of 1e-12: a flow, no division by a vanished Mach number
    q = fanno_pipe_flow(p1, p1 * (1.0 - 1e-12), T_AMB, d, L, 0.0, MU, k, R_AIR)
    assert 0.0 < q < 1e-9
