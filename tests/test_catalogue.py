"""Catalogue flow data (Qn, Cv, Kv, S, orifice) to ISO 6358 C and b, against published pairs.

Every expected value below is a manufacturer's printed number, a unit definition
or a closed form written out here, never this package's own output:

- SMC, "5 Port Solenoid Valve SY Series", CAT.EUS11-83B-UK, "Flow Characteristics":
  C [dm^3/(s bar)], b, Cv and Q [l/min (ANR)] of SY3000 to SY9000 (Q being the flow
  from 0.6 to 0.5 MPa gauge, the standard nominal flow Qn);
- SMC, "5 Port Solenoid Valve Series 51-SY5000/7000/9000", CAT.ES11-90B, "Flow-rate
  Characteristics": C, b and Cv of 12 paths (P to A/B and A/B to EA/EB);
- CKD, M3GA/M4GA series manual SM-P00077-A: "S = 5.0 x C" (JIS B 8390);
- the definitions of Cv (US gal/min of water at 1 psi) and Kv (m^3/h at 1 bar).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import pneumo
from helpers import RunCli, load_text
from pneumo.components.valves import FlowPathParams
from pneumo.physics import catalogue
from pneumo.physics.flow import iso6358_mass_flow, nozzle_mass_flow

DM3_S_BAR = 1e-8  # m^3/(s Pa)

#: SMC CAT.EUS11-83B: series -> (C [dm^3/(s bar)], b, Cv, Q [l/min ANR])
SMC_SY = {
    "SY3000": (1.1, 0.28, 0.29, 276.0),
    "SY5000": (2.8, 0.37, 0.90, 746.0),
    "SY7000": (4.5, 0.28, 1.4, 1130.0),
    "SY9000": (10.0, 0.29, 2.5, 2527.0),
}

#: SMC CAT.ES11-90B: path -> (C [dm^3/(s bar)], b, Cv)
SMC_51_SY = {
    "51-SY520 P-A/B": (1.9, 0.35, 0.49),
    "51-SY520 A/B-E": (2.4, 0.39, 0.61),
    "51-SY720 P-A/B": (4.1, 0.23, 0.93),
    "51-SY720 A/B-E": (3.3, 0.33, 0.81),
    "51-SY920 P-A/B": (7.0, 0.33, 1.7),
    "51-SY920 A/B-E": (7.6, 0.35, 2.0),
    "51-SY540 P-A/B": (2.4, 0.41, 0.64),
    "51-SY540 A/B-E": (2.8, 0.29, 0.66),
    "51-SY740 P-A/B": (4.1, 0.41, 1.1),
    "51-SY740 A/B-E": (4.1, 0.29, 1.0),
    "51-SY940 P-A/B": (7.9, 0.34, 2.0),
    "51-SY940 A/B-E": (9.6, 0.43, 2.6),
}


@pytest.mark.parametrize("series", SMC_SY)
def test_qn_gives_smc_conductance(series: str) -> None:
    C, b, _, q = SMC_SY[series]
    got = catalogue.conductance_from_qn(q / 60e3, b)
    # the catalogue rounds Q to 3 or 4 figures and C to 2: 0.5 % covers both
    assert got / DM3_S_BAR == pytest.approx(C, rel=5e-3)
    assert catalogue.qn_from_conductance(C * DM3_S_BAR, b) * 60e3 == pytest.approx(q, rel=5e-3)


def test_qn_is_the_iso6358_flow_from_6_to_5_bar_gauge() -> None:
    """The definition, through the flow law the kernel uses (ISO 8778: 1 bar, 20 degC)."""
    C, b = 2.8e-8, 0.37
    qm = iso6358_mass_flow(7e5, 293.15, 6e5, C, b, b_lam=0.9999)
    assert catalogue.qn_from_conductance(C, b) == pytest.approx(qm / 1.185, rel=1e-12)


@pytest.mark.parametrize("path", SMC_51_SY)
def test_cv_gives_smc_conductance_within_7_percent(path: str) -> None:
    """Cv and C are measured separately (Cv at a 0.1 bar drop): they agree to 6.3 %."""
    C, b, cv = SMC_51_SY[path]
    assert catalogue.conductance_from_cv(cv, b) / DM3_S_BAR == pytest.approx(C, rel=0.07)


@pytest.mark.parametrize(("series", "tolerance"), [
    ("SY3000", 0.06), ("SY9000", 0.01),
    # these two catalogue pairs are not consistent with the T3.21.3 definition and the
    # ellipse of ISO 6358 at b = 0.37 and 0.28: their C is 20 % and 25 % below the Cv's
    ("SY5000", 0.21), ("SY7000", 0.26),
])
def test_cv_against_smc_sy_series(series: str, tolerance: float) -> None:
    C, b, cv, _ = SMC_SY[series]
    got = catalogue.conductance_from_cv(cv, b) / DM3_S_BAR
    assert abs(got / C - 1.0) < tolerance


def test_cv_conversion_is_the_t3_21_3_flow_at_its_test_point() -> None:
    """ISO 6358 with the converted C passes the flow 114.5 Cv sqrt(dp p2 / T1) there."""
    cv, b, T1 = 1.7, 0.33, 297.0
    C = catalogue.conductance_from_cv(cv, b)
    q_cv = 114.5 * cv * math.sqrt(0.1 * 6.4 / T1) * 1e-3  # m^3/s ANR, bar in the formula
    qm = iso6358_mass_flow(6.5e5, T1, 6.4e5, C, b, b_lam=0.9999)
    assert qm / 1.185 == pytest.approx(q_cv, rel=1e-9)
    assert catalogue.cv_from_conductance(C, b) == pytest.approx(cv, rel=1e-12)


def test_kv_per_cv_from_the_unit_definitions() -> None:
    gal, psi = 3.785411784e-3, 4.4482216152605 / 0.0254**2  # m^3, Pa
    ratio = gal * 60.0 / math.sqrt(psi / 1e5)
    assert catalogue.kv_from_cv(1.0) == pytest.approx(ratio, rel=1e-12)
    assert round(ratio, 3) == 0.865  # the factor catalogues print
    C_kv = FlowPathParams(Kv=0.865, b=0.3).C
    C_cv = FlowPathParams(Cv=1.0, b=0.3).C
    assert C_kv == pytest.approx(C_cv, rel=1e-3)


def test_effective_area_is_five_times_c_and_an_ideal_nozzle() -> None:
    """CKD and JIS B 8390: S [mm^2] = 5.0 C [dm^3/(s bar)]; the ideal nozzle of area S
    chokes at the flow of that C to 0.4 %."""
    S = 14e-6
    C = catalogue.conductance_from_area(S)
    assert pytest.approx(14.0 / 5.0, rel=1e-12) == C / DM3_S_BAR
    q_nozzle = nozzle_mass_flow(7e5, 293.15, 1e5, S)
    q_iso = iso6358_mass_flow(7e5, 293.15, 1e5, C, 0.528)
    assert q_iso == pytest.approx(q_nozzle, rel=5e-3)
    assert pytest.approx((2 / 2.4) ** 3.5, rel=1e-12) == catalogue.B_NOZZLE_DEFAULT


def test_orifice_diameter_and_discharge_coefficient() -> None:
    flow = FlowPathParams(diameter="3 mm", Cd=0.8)
    S = 0.8 * math.pi * 0.003**2 / 4
    assert pytest.approx(S / 5.0e-6 * DM3_S_BAR, rel=1e-12) == flow.C
    assert flow.b == pytest.approx(0.5283, abs=1e-4)


def test_us_units_in_a_flow_table() -> None:
    """0.0217 in^2 is 14.0 mm^2; 27.4 SCFM is 798 l/min ANR (1 ft^3/min at 14.696 psia
    and 60 degF is 29.13 l/min at 1 bar and 20 degC)."""
    assert pytest.approx(
        0.0217 * 25.4**2 / 5.0, rel=1e-9) == FlowPathParams(S="0.0217 in^2").C / DM3_S_BAR
    q_si = 27.4 * 0.3048**3 / 60 * 1.01325 * 293.15 / (273.15 + 28 / 1.8)
    flow = FlowPathParams(Qn="27.4 SCFM", b=0.37)
    assert pytest.approx(catalogue.conductance_from_qn(q_si, 0.37), rel=1e-12) == flow.C
    assert q_si * 60e3 == pytest.approx(798.2, abs=0.1)


def test_datasheet_b_is_used_and_the_default_is_stated() -> None:
    assert FlowPathParams(Qn="746 l/min", b=0.37).b == 0.37
    assert FlowPathParams(Qn="746 l/min").b == catalogue.B_VALVE_DEFAULT == 0.3
    assert FlowPathParams(S="14 mm^2").b == pytest.approx(0.528, abs=1e-3)


@pytest.mark.parametrize(("table", "words"), [
    ({"Qn": "746 l/min", "Cv": 0.9}, "Qn and Cv are both given"),
    ({"C": "2 dm^3/(s bar)", "b": 0.3, "S": "10 mm^2"}, "C and S are both given"),
    ({"diameter": "3 mm"}, "needs its discharge coefficient 'Cd'"),
    ({"Cd": 0.7, "C": "2 dm^3/(s bar)", "b": 0.3}, "'Cd' is the discharge coefficient"),
    ({"Cv": 0.9, "law": "nozzle", "area": "10 mm^2"}, "the nozzle law takes 'area'"),
])
def test_conflicting_or_incomplete_tables_are_refused(table: dict[str, object],
                                                      words: str) -> None:
    with pytest.raises(ValueError, match=words):
        FlowPathParams.model_validate(table)


S1_WITH = """
[scenario]
extends = "S1"
[components.valve]
flow = {{ {flow} }}
"""


def test_a_valve_given_by_qn_runs_as_the_same_valve_given_by_c(tmp_path: Path) -> None:
    """S1's valve is C = 4.0 dm^3/(s bar), b = 0.3: given as its Qn it runs the same."""
    qn = 4.0e-8 * 7e5 * math.sqrt(1 - ((6 / 7 - 0.3) / 0.7) ** 2) * 60e3  # l/min ANR
    by_qn = load_text(tmp_path, S1_WITH.format(flow=f'Qn = "{qn!r} l/min", b = 0.3'),
                      name="qn.toml").run().metrics()
    by_c = pneumo.load("S1").run().metrics()
    for key in ("t_move", "t_extend", "v_max"):
        assert by_qn[key] == pytest.approx(by_c[key], rel=1e-6), key


def test_set_and_paths_replace_the_size_in_another_form(tmp_path: Path) -> None:
    sim = pneumo.load("S1", ['components.valve.flow.Cv=1.0'])
    flow = sim.scenario.components["valve"].params.flow
    assert flow.Cv == 1.0 and pytest.approx(catalogue.conductance_from_cv(1.0, 0.3)) == flow.C
    text = S1_WITH.format(flow='C = "4 dm^3/(s bar)", b = 0.3') + (
        '[components.valve.paths.B_RB]\nS = "5 mm^2"\n')
    valve = load_text(tmp_path, text).scenario.components["valve"]
    exhaust = valve.path_flow("B_RB")  # type: ignore[attr-defined]
    assert pytest.approx(1e-8) == exhaust.C and exhaust.Cv is None
    assert pytest.approx(4e-8) == valve.path_flow("P_A").C  # type: ignore[attr-defined]


def test_pneumo_flow_prints_c_b_and_the_other_forms(run_cli: RunCli) -> None:
    out = run_cli(["flow", "Qn=780 l/min"])
    assert out.returncode == 0, out.stderr
    C = 780 / 60 / (7 * math.sqrt(1 - ((6 / 7 - 0.3) / 0.7) ** 2))  # dm^3/(s bar), b = 0.3
    assert f"C  = {C:.4g} dm^3/(s bar)" in out.stdout
    assert "b  = 0.3  (not given" in out.stdout
    for form in ("Qn = 780 l/min ANR", "SCFM", "Cv = ", "Kv = ", "S  = "):
        assert form in out.stdout, form
    smc = run_cli(["flow", "Qn=746 l/min", "b=0.37"])
    assert "C  = 2.801 dm^3/(s bar)" in smc.stdout  # SMC SY5000: 2.8


@pytest.mark.parametrize(("args", "words"), [
    (["Qn=780"], "write the unit, e.g. '780 l/min'"),
    (["Qn=780 psi"], "unit 'psi' is for a pressure"),
    (["Q=780 l/min"], "KEY one of C, b, m, Qn"),
    (["b=0.3"], "give the size"),
])
def test_pneumo_flow_bad_input(args: list[str], words: str, run_cli: RunCli) -> None:
    out = run_cli(["flow", *args])
    assert out.returncode == 2
    assert words in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_a_sweep_over_qn_replaces_the_valve_s_c() -> None:
    df = pneumo.sweep("S1", ["valve.flow.Qn=500,746 l/min", "valve.flow.b=0.37"], workers=1)
    assert (df["error"] == "").all(), df["error"].tolist()
    # a larger valve extends faster
    assert df["t_extend"][1] < df["t_extend"][0]
