"""End-of-stroke cushioning (issue 14, item 2): the trapped volume against its closed
form, the energy bookkeeping of a cushioned run, the needle valve's effect, the check
valve, the bumpers, the summary's notes and bad input."""

from __future__ import annotations

import functools
import math
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

import pneumo
from helpers import energy_balance, mass_balance, mechanical_balance, relative_drift
from pneumo.circuit.builder import NetworkBuilder
from pneumo.circuit.layout import ADIABATIC, Inputs
from pneumo.circuit.network import CF_AROD, CF_P0, CI_STATE
from pneumo.components.base import PathSpec
from pneumo.physics.catalogue import conductance_from_area
from pneumo.physics.cushion import adiabatic_stop, bumper_force, spear_opening
from pneumo.physics.flow import LAW_ISO6358
from pneumo.results.result import Result
from pneumo.simulation import Simulation
from pneumo.sizing.notes import run_notes
from pneumo.solvers.fast import FastSolver

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "components" / "cushioned.toml"


@functools.cache
def example() -> tuple[Simulation, Result]:
    sim = pneumo.load(EXAMPLE)
    return sim, sim.run()


def without_bumpers(tmp_path: Path) -> Path:
    """The example with its bumpers taken out: the cushions alone stop the piston."""
    text = "\n".join(line for line in EXAMPLE.read_text().splitlines()
                     if not line.startswith("bumper_"))
    path = tmp_path / "cushions_only.toml"
    path.write_text(text + "\n")
    return path


# ---------------------------------------------------------------------------
# the physics functions


def test_spear_opening_both_ends() -> None:
    assert spear_opening(0.10, 0.182, 0.183) == 1.0
    assert spear_opening(0.1825, 0.182, 0.183) == pytest.approx(0.5)
    assert spear_opening(0.19, 0.182, 0.183) == 0.0
    # the retracted end: open above x_open, shut below x_shut
    assert spear_opening(0.05, 0.018, 0.017) == 1.0
    assert spear_opening(0.0175, 0.018, 0.017) == pytest.approx(0.5)
    assert spear_opening(0.0, 0.018, 0.017) == 0.0


def test_bumper_pushes_never_pulls() -> None:
    L = 0.2
    assert bumper_force(0.1, 1.0, L, 1e-3, 1e6, 100.0, 1e-3, 1e6, 100.0) == 0.0
    # 0.5 mm into the extended bumper, moving in at 1 m/s: k d + c v against extension
    assert bumper_force(L - 0.5e-3, 1.0, L, 0.0, 0.0, 0.0, 1e-3, 1e6, 100.0) == pytest.approx(
        -(1e6 * 0.5e-3 + 100.0))
    # leaving fast, the damper would pull: the contact force stays at zero instead
    assert bumper_force(L - 0.9e-3, -5.0, L, 0.0, 0.0, 0.0, 1e-3, 1e6, 1000.0) == 0.0
    assert bumper_force(0.2e-3, -1.0, L, 1e-3, 1e6, 100.0, 0.0, 0.0, 0.0) == pytest.approx(
        1e6 * 0.8e-3 + 100.0)


# ---------------------------------------------------------------------------
# 1. closed form: a sealed cushion stopping a mass, adiabatically


def launched_into_cushion(mass: float, v0: float, V_dead: float, L_c: float
                          ) -> dict[str, float]:
    """A 40/16 piston moving at ``v0`` 0.5 mm before the rod-end cushion entry, nothing
    driving it: chamber A is 1 m^3 of ambient air (its pressure stays put), chamber B
    vents to the ambient through the cushion bore until the spear shuts it."""
    p0, T = 1.013e5, 293.15
    bore, rod, stroke = 0.04, 0.016, 0.2
    b = NetworkBuilder(R=287.05, k=1.4, rho0=1.185, T0=293.15)
    x_entry = stroke - L_c
    cyl = b.add_cylinder("cyl", bore, rod, stroke, x_entry - 0.5e-3, p0)
    b.add_chamber("cyl.A", cyl, True, 1.0, p0, T, ADIABATIC, 0.0, 0.0)
    chamber_b = b.add_chamber("cyl.B", cyl, False, V_dead, p0, T, ADIABATIC, 0.0, 0.0)
    b.attach_load(cyl, mass, 0.0, 0.0, 0.0, 0.0)
    ambient = b.add_reservoir("ambient", p0, T)
    taper = 1e-5
    spear = b.add_spear(cyl, x_entry, x_entry + taper)
    area = math.pi * (0.022**2 - rod**2) / 4.0
    b.add_restriction(PathSpec(
        "cyl.B_bore", chamber_b, ambient, LAW_ISO6358, conductance_from_area(area), 0.528, 0.5, 0.0,
        area, 0.999, [], spear=spear))
    net = b.build(0.2)
    sx = int(net.cyl_i[0, CI_STATE])
    y0 = net.y0.copy()
    y0[sx + 1] = v0
    u = Inputs(*net.scheduled_segments(0.0, 0.2), net.force)
    raw = FastSolver().solve(net, u, y0, np.array([1], dtype=np.int64), 0.0, 0.2, 1e-9, 1e-3)
    P = FastSolver().signals(net, u, raw)[0]
    A_ann = math.pi * (bore**2 - rod**2) / 4.0
    V1 = V_dead + A_ann * (stroke - x_entry - taper)
    s, p2 = adiabatic_stop(mass, v0, p0, V1, A_ann, p0)
    x, v, pB = raw.y[:, sx], raw.y[:, sx + 1], P[:, chamber_b]
    # from the first record past the shut on, the gas is sealed: the closed form from the
    # state there (the bore's laminar drop left pB some 100 Pa above the ambient); behind
    # the piston, chamber A and the atmosphere on the rod, per unit of annulus
    r = int(np.argmax(x >= x_entry + taper))
    V_r = V_dead + A_ann * (stroke - float(x[r]))
    p_back = (float(P[r, 0]) * math.pi * bore**2 / 4.0 - p0 * math.pi * rod**2 / 4.0) / A_ann
    s_r, p2_r = adiabatic_stop(mass, float(v[r]), float(pB[r]), V_r, A_ann, p_back)
    return {"x_max": float(x.max()), "x_pred": x_entry + taper + s,
            "p_max": float(pB.max()), "p_pred": p2, "x_entry": x_entry,
            "x_pred_shut": float(x[r]) + s_r, "p_pred_shut": p2_r}


@pytest.mark.parametrize(("mass", "v0"), [(5.0, 1.0), (2.0, 2.0), (20.0, 0.5)])
def test_sealed_cushion_matches_adiabatic_closed_form(mass: float, v0: float) -> None:
    """Stopping distance and peak pressure (:func:`pneumo.physics.cushion.adiabatic_stop`):
    within 0.2 % of the closed form from the ambient pressure and the launch speed, and
    within 1e-5 (travel) and 3e-5 (peak) of it from the state the piston shuts the bore
    with."""
    f = launched_into_cushion(mass, v0, 3e-6, 0.018)
    assert f["x_max"] < 0.2, "the cushion must stop the mass before the rigid stop"
    travel, predicted = f["x_max"] - f["x_entry"], f["x_pred"] - f["x_entry"]
    assert travel == pytest.approx(predicted, rel=2e-3)
    assert f["p_max"] == pytest.approx(f["p_pred"], rel=2e-3)
    assert travel == pytest.approx(f["x_pred_shut"] - f["x_entry"], rel=1e-5)
    assert f["p_max"] == pytest.approx(f["p_pred_shut"], rel=3e-5)
    assert f["p_max"] > 2.0e5


# ---------------------------------------------------------------------------
# 2. energy bookkeeping of the cushioned example


def test_cushioned_example_conserves_mass_and_energy() -> None:
    sim, res = example()
    total, scale = mass_balance(res, sim.network)
    assert relative_drift(total, scale) < 1e-9
    total, scale = energy_balance(res, sim.network)
    assert relative_drift(total, scale) < 1e-9


def test_cushioned_example_mechanical_energy_balance() -> None:
    """1/2 M v^2 = sum W_out - W_friction - W_load - energy lost at the stops (the
    bumpers' work is part of W_load), to 1e-4 of the gas work."""
    sim, res = example()
    residual, keep, total_work = mechanical_balance(res, sim.network)
    assert total_work > 10.0
    assert np.max(np.abs(residual[keep])) < 1e-4 * total_work


def test_bumper_work_is_its_force_times_speed() -> None:
    """The bumpers did work (they were touched) and it is inside W_load: the load work
    minus the bumpers' share is the work against the external force and the atmosphere."""
    sim, res = example()
    v, F_b = res["cylinder.v"], res["cylinder.F_bumper"]
    assert np.max(np.abs(F_b)) > 50.0
    f = sim.network.cyl_f[0]
    atmosphere = f[CF_P0] * f[CF_AROD] * (res["cylinder.x"] - res["cylinder.x"][0])
    rest = res["cylinder.W_load"] - atmosphere
    bumper = np.concatenate(([0.0], np.cumsum(0.5 * np.diff(res.t) * (F_b[1:] * v[1:]
                                                                      + F_b[:-1] * v[:-1]))))
    assert np.max(np.abs(rest - bumper)) < 0.02 * np.max(np.abs(bumper)) + 1e-3


def test_cushion_metrics_of_the_example() -> None:
    _, res = example()
    m = res.metrics()
    for end in ("extended", "retracted"):
        v_in, E_in = m[f"v_cushion_{end}"], m[f"E_cushion_{end}"]
        assert v_in is not None and E_in is not None
        assert E_in == pytest.approx(0.5 * 3.0 * v_in**2, rel=1e-9)
        assert m[f"v_impact_{end}"] < 0.5 * v_in  # the cushion took most of the speed
        assert m[f"p_cushion_{end}"] > 5e5
        assert m[f"E_absorbed_{end}"] > E_in
    assert m["p_cushion_extended"] <= m["pB_max"]
    assert m["p_cushion_retracted"] <= m["pA_max"]


# ---------------------------------------------------------------------------
# 3. the needle valve's effect


def test_needle_valve_opened_brakes_less(tmp_path: Path) -> None:
    """A wider needle lets the trapped air out faster: lower peak pressure, a faster
    arrival, a harder impact, and a shorter stroke."""
    path = without_bumpers(tmp_path)
    figures = []
    for C in ("0.06", "0.12", "0.25", "0.5", "1.0"):
        m = pneumo.load(path, [f"components.cylinder.cushion_B.needle.C={C} dm^3/(s bar)"]
                        ).run().metrics()
        figures.append((m["p_cushion_extended"], m["v_impact_extended"], m["t_extend"]))
    peaks, impacts, times = zip(*figures, strict=True)
    assert all(a > b for a, b in pairwise(peaks)), peaks
    assert all(a < b for a, b in pairwise(impacts)), impacts
    assert all(a > b for a, b in pairwise(times)), times


def test_check_valve_fills_the_cushion_at_the_start(tmp_path: Path) -> None:
    """The stroke starts inside the cap-end cushion: air enters chamber A through the check
    valve (never out through it), and a stiff check slows the start."""
    path = without_bumpers(tmp_path)
    res = pneumo.load(path).run()
    q = res["cylinder.A_check.qm"]
    assert q.max() > 1e-4 and q.min() >= 0.0
    slow = pneumo.load(path, ["components.cylinder.cushion_A.check.C=0.01 dm^3/(s bar)",
                              "components.cylinder.cushion_A.check.b=0.3"]).run().metrics()
    assert slow["t_extend"] > res.metrics()["t_extend"] + 0.01


# ---------------------------------------------------------------------------
# 4. the allowable kinetic energy in the summary


def test_summary_notes_use_the_cushioned_impact(tmp_path: Path) -> None:
    sim, res = example()
    notes = run_notes(sim.scenario, res.metrics())
    assert any("cushion at the extended end" in n and "within the allowable" in n
               for n in notes), notes
    wide = pneumo.load(without_bumpers(tmp_path),
                       ["components.cylinder.cushion_B.needle.C=3 dm^3/(s bar)",
                        "components.cylinder.allowable_kinetic_energy=0.05 J"])
    notes = run_notes(wide.scenario, wide.run().metrics())
    assert any(n.startswith("warning: impact at the extended end") and "after its cushion"
               in n for n in notes), notes


# ---------------------------------------------------------------------------
# 5. bad input


@pytest.mark.parametrize(("key", "value", "words"), [
    ("cushion_B.diameter", "12 mm", "between the rod and the bore"),
    ("cushion_A.diameter", "45 mm", "below the bore"),
    ("cushion_B.length", "250 mm", "shorter than the stroke"),
    ("cushion_A.taper", "30 mm", "must not exceed the cushion length"),
    ("bumper_B.thickness", "300 mm", "smaller than the stroke"),
])
def test_bad_cushion_input_is_refused(key: str, value: str, words: str) -> None:
    with pytest.raises(Exception, match=words):
        pneumo.load(EXAMPLE, [f"components.cylinder.{key}={value}"])


def test_reference_solver_agrees_on_the_cushioned_example() -> None:
    """scipy's Radau on the same equations: stroke times to 1e-4, cushion figures to 0.2 %
    (the peak pressures are the records' highest), impact speeds to 1 %."""
    sim, res = example()
    fast, ref = res.metrics(), sim.run(solver="reference").metrics()
    for end, stroke in (("extended", "t_extend"), ("retracted", "t_retract")):
        assert ref[stroke] == pytest.approx(fast[stroke], rel=1e-4)
        for key in ("v_cushion", "E_cushion", "p_cushion", "E_absorbed"):
            assert ref[f"{key}_{end}"] == pytest.approx(fast[f"{key}_{end}"], rel=2e-3), key
        assert ref[f"v_impact_{end}"] == pytest.approx(fast[f"v_impact_{end}"], rel=1e-2)
