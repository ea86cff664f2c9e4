"""The seed paper's scenario: its statements checked against our numbers.

Each test quotes the statement it checks; docs/seed-reproduction.md shows the
figures and discusses where our physics and the seed's differ.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo.circuit import network as nw
from pneumo.physics.flow import nozzle_mass_flow, seed_mass_flow
from pneumo.physics.mechanics import piston_areas

SEED = Path(__file__).resolve().parents[1] / "examples" / "seed"
P_SET = 7e5


def _run(name: str) -> pneumo.Result:
    path = name if name == "paper" else SEED / f"{name}.toml"
    return pneumo.load(path).run()


@pytest.fixture(scope="module")
def paper() -> pneumo.Result:
    return _run("paper")


@pytest.fixture(scope="module")
def seed_law() -> pneumo.Result:
    return _run("paper_seed_law")


def _extension(result: pneumo.Result) -> np.ndarray:
    t_extend = result.metrics()["t_extend"]
    assert t_extend is not None
    return result.t <= t_extend


def test_paper_parameters_are_the_seeds() -> None:
    sim = pneumo.load("paper")
    net = sim.network
    R, k = net.gas[nw.G_R], net.gas[nw.G_K]
    assert (R, k) == (287.05, 1.4)
    c = net.cyl_names.index("cylinder")
    a_cap, a_ann, a_rod = piston_areas(0.080, 0.036)
    f = net.cyl_f[c]
    areas = (f[nw.CF_ACAP], f[nw.CF_AANN], f[nw.CF_AROD])
    assert areas == pytest.approx((a_cap, a_ann, a_rod), rel=1e-12)
    assert f[nw.CF_STROKE] == pytest.approx(0.4, rel=1e-12)
    assert f[nw.CF_MASS] == 5.0 and f[nw.CF_P0] == 1e5
    # F_pr = 40 N piston friction plus the mechanism's mu_mech m g = 0.8 * 5 kg * g
    assert f[nw.CF_FC] == pytest.approx(40.0 + 0.8 * 5.0 * 9.80665, rel=1e-15)
    assert f[nw.CF_K_LOAD] == 0.0 and f[nw.CF_S_LOAD] == 0.0
    line = net.node_names.index("line")
    assert net.node_f[line, nw.NF_P] == 9e5
    for name in ("cylinder.A", "cylinder.B"):
        i = net.node_names.index(name)
        assert net.node_f[i, nw.NF_P] == 1e5  # both chambers start at p0
        assert net.node_f[i, nw.NF_T] == pytest.approx(293.15, rel=1e-12)


def test_the_annulus_is_not_the_seeds_equation_2() -> None:
    """Seed Eq. 2 writes A_2 = (D - d)^2 pi / 4; the annulus is (D^2 - d^2) pi / 4."""
    _, a_ann, _ = piston_areas(0.080, 0.036)
    assert a_ann == pytest.approx(math.pi / 4 * (0.080**2 - 0.036**2), rel=1e-15)
    assert a_ann * 1e4 == pytest.approx(40.09, abs=0.01)
    assert math.pi / 4 * (0.080 - 0.036) ** 2 * 1e4 == pytest.approx(15.21, abs=0.01)


def test_no_force_with_both_chambers_at_ambient(paper: pneumo.Result) -> None:
    """Seed Eq. 3/5: with both lines at p0 the corrected balance gives no force, where
    Eq. 1 would give p0 d^2 pi / 4 = 101.8 N outwards."""
    assert paper["cylinder.A.p"][0] == paper["cylinder.B.p"][0] == 1e5
    assert abs(paper["cylinder.F_drive"][0]) < 1e-9
    uncorrected = paper["cylinder.F_pA"][0] - paper["cylinder.F_pB"][0]
    assert uncorrected == pytest.approx(1e5 * math.pi / 4 * 0.036**2, rel=1e-12)
    assert uncorrected == pytest.approx(101.8, abs=0.05)


def test_chamber_b_pressure_rises_to_about_half_of_a_with_the_seeds_flow_law(
        seed_law: pneumo.Result) -> None:
    """Seed, Fig. 2: in the fast long stroke p_B 'reaches about one half' of p_A."""
    w = _extension(seed_law)
    ratio = seed_law["cylinder.B.p"][w].max() / seed_law["cylinder.A.p"][w].max()
    assert 0.45 <= ratio <= 0.75, ratio
    # and it is a real rise above the ambient it started at
    assert seed_law["cylinder.B.p"][w].max() > 1.4e5


def test_chamber_b_pressure_rises_further_through_a_catalogue_valve(
        paper: pneumo.Result, seed_law: pneumo.Result) -> None:
    """Through a real (choking) valve B exhausts more slowly than through the seed's
    unchoked Eq. 9 over the pipe's area: B's counter-pressure gets larger, not smaller."""
    w = _extension(paper)
    ratio = paper["cylinder.B.p"][w].max() / paper["cylinder.A.p"][w].max()
    w_seed = _extension(seed_law)
    ratio_seed = seed_law["cylinder.B.p"][w_seed].max() / seed_law["cylinder.A.p"][w_seed].max()
    assert ratio > ratio_seed
    assert paper["cylinder.B.p"][w].max() > 2.5e5


def test_the_regulator_is_the_bottleneck_and_recovers(paper: pneumo.Result) -> None:
    """Seed, Fig. 16: 'the reductor pressure is significantly decreasing ... the
    reductor is the bottleneck of the system'."""
    m = paper.metrics()
    w = _extension(paper)
    assert m["p_regulator_min"] < 0.75 * P_SET
    # wide open (at or beyond the lift where the curtain equals the seat) for most
    # of the stroke: it cannot deliver more
    full_lift = 0.25 * 4e-3
    wide_open = paper["regulator.poppet.lift"][w] >= full_lift
    assert wide_open.mean() > 0.5
    # back at the set pressure before the return stroke is commanded at 1 s
    before_return = (paper.t > 0.9) & (paper.t < 1.0)
    assert np.all(np.abs(paper["regulator.p"][before_return] / P_SET - 1.0) < 0.01)


def test_the_regulator_never_exceeds_its_inlet(paper: pneumo.Result) -> None:
    assert np.all(paper["regulator.p"] <= paper["line_pipe.b.p"] * (1 + 1e-9))


def test_fixed_regulator_output_changes_the_curves(paper: pneumo.Result) -> None:
    """Seed, Fig. 17: with the source switched to p_set_fix the same simulation changes."""
    fixed = _run("paper_fixed")
    assert np.all(fixed["regulator.p"] == P_SET)
    assert fixed.metrics()["t_extend"] < 0.9 * paper.metrics()["t_extend"]
    w = _extension(fixed)
    assert fixed["cylinder.A.p"][w].mean() > paper["cylinder.A.p"][_extension(paper)].mean()


def test_a_buffer_tank_helps(paper: pneumo.Result) -> None:
    """Seed: 'In such cases using of a puffer tank is recommended.'"""
    buffered = _run("paper_buffer")
    assert buffered.metrics()["p_regulator_min"] > paper.metrics()["p_regulator_min"] + 0.5e5
    assert buffered.metrics()["t_extend"] < paper.metrics()["t_extend"]


def test_the_seeds_equation_9_does_not_choke() -> None:
    """Seed Eq. 9 grows without bound as the downstream pressure falls; a nozzle chokes."""
    area, T = 78.5e-6, 293.15
    choked = nozzle_mass_flow(7e5, T, 3e5, area, 1.4, 287.05, 0.999)
    assert nozzle_mass_flow(7e5, T, 1e5, area, 1.4, 287.05, 0.999) == pytest.approx(choked)
    assert seed_mass_flow(7e5, T, 1e5, area, 287.05, 0.999) > 1.3 * choked


def test_air_consumed_balances_the_mass_in_the_circuit(paper: pneumo.Result) -> None:
    """Air taken from the line = mass gained by the volumes + mass sent to the exhaust."""
    sim = pneumo.load("paper")
    gained = sum(paper[f"{n}.m"][-1] - paper[f"{n}.m"][0] for i, n in enumerate(
        sim.network.node_names) if sim.network.node_i[i, nw.NI_KIND] != nw.RESERVOIR)
    # to the exhaust, and to the regulator's relief vent
    exhausted = -paper["exhaust.m_delivered"][-1] - paper["regulator.vent.m_delivered"][-1]
    assert paper["air.consumed"][-1] == pytest.approx(gained + exhausted, rel=1e-9)
    assert paper.metrics()["air_nl"] == pytest.approx(paper["air.consumed"][-1] / 1.185e-3)


def test_one_cycle_uses_the_air_of_the_swept_and_dead_volumes(paper: pneumo.Result) -> None:
    """Free-air consumption of one cycle is about sum(V) (p_set - p0) / (R T) (SMC's
    formula, PHYSICS.md section 7); adiabatic filling leaves the gas warm, so less."""
    a_cap, a_ann, _ = piston_areas(0.080, 0.036)
    pipe = math.pi / 4 * 0.010**2 * 1.0
    volumes = a_cap * 0.4 + a_ann * 0.4 + 2 * 50e-6 + 2 * pipe
    ideal = volumes * (P_SET - 1e5) / (287.05 * 293.15)
    used = paper.metrics()["air_kg"]
    assert 0.85 * ideal < used < 1.02 * ideal, (used, ideal)


def test_every_important_signal_is_recorded(paper: pneumo.Result) -> None:
    """The seed has 40+ scopes; a run of the paper scenario records more signals."""
    assert len(paper.signals) >= 40
    for name in ("regulator.p", "regulator.T", "regulator.poppet.lift", "regulator.seat.qm",
                 "regulator.seat.u", "line_pipe.b.c", "cylinder.A.rho", "valve.P_A.qv",
                 "cylinder.F_atm", "cylinder.F_friction", "cylinder.F_spring",
                 "cylinder.P_mech", "air.consumed", "air.consumed_nl"):
        assert name in paper.signals, name
        assert paper.signals[name].unit
