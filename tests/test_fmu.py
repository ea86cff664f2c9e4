"""pneumo export-fmu: the plant as an FMI 2.0 co-simulation FMU, checked with FMPy."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pythonfmu")
fmpy = pytest.importorskip("fmpy")

import pneumo  # noqa: E402
from pneumo.commissioning.fmu import build  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = str(ROOT / "examples" / "seed" / "paper_cycling.toml")


def test_fmu_validates_and_gives_the_run_figures(tmp_path: Path) -> None:
    from fmpy.validation import validate_fmu

    fmu = str(build(SCENARIO, tmp_path / "plant.fmu"))
    assert validate_fmu(fmu) == []
    md = fmpy.read_model_description(fmu)
    causes = {v.name: v.causality for v in md.modelVariables}
    assert causes["valve.solenoid_extend"] == "input" and causes["cylinder.F_load"] == "input"
    assert causes["cylinder.x"] == "output" and causes["follow_schedule"] == "parameter"
    sim = pneumo.load(SCENARIO)
    t_end = sim.scenario.simulation.t_end
    names = ["cylinder.x", "cylinder.v", "cylinder.A.p", "cylinder.B.p", "cylinder.A.T"]
    res = fmpy.simulate_fmu(fmu, stop_time=t_end, step_size=1e-3, output=names)
    # the scenario's own schedule (with its stroke-end reversals): each communication point
    # is the plant stepped at 1 ms, and the last one the run's final figures
    plant = sim.plant()
    for row in res[1::97]:
        out = plant.advance_to(float(row["time"]))
        for name in names:
            assert row[name] == pytest.approx(out[name], rel=1e-9, abs=1e-12), (row["time"], name)
    metrics = pneumo.load(SCENARIO).run().metrics()
    last = res[-1]
    for key, name in (("x_final", "cylinder.x"), ("pA_final", "cylinder.A.p"),
                      ("pB_final", "cylinder.B.p"), ("TA_final", "cylinder.A.T")):
        assert last[name] == pytest.approx(metrics[key], rel=1e-6, abs=1e-9), key
    assert np.ptp(res["cylinder.x"]) > 0.3  # it cycled


def test_cli_export_fmu(pneumo_cli: Any, tmp_path: Path) -> None:
    done = pneumo_cli(["export-fmu", SCENARIO, "-o", "plant.fmu"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "plant.fmu").stat().st_size > 1000
    bad = pneumo_cli(["export-fmu", SCENARIO, "-o", "plant.zip"], tmp_path)
    assert bad.returncode == 2 and "ending in .fmu" in bad.stderr


def test_fmu_inputs_drive_the_valve(tmp_path: Path) -> None:
    fmu = str(build(SCENARIO, tmp_path / "plant.fmu"))
    # at rest retracted (the retract solenoid on) until 0.1 s, then extend: a step input
    signals = np.array([(0.0, 0.0, 1.0), (0.1, 0.0, 1.0), (0.1, 1.0, 0.0), (1.0, 1.0, 0.0)],
                       dtype=[("time", np.float64), ("valve.solenoid_extend", np.float64),
                              ("valve.solenoid_retract", np.float64)])
    res = fmpy.simulate_fmu(fmu, stop_time=0.6, step_size=1e-3, input=signals,
                            start_values={"follow_schedule": False}, output=["cylinder.x"])
    x = res["cylinder.x"]
    before = x[res["time"] <= 0.1]
    assert np.ptp(before) < 1e-6 and x[-1] > before[-1] + 0.05  # still, then extends


def stroke_time(res: np.ndarray) -> float:
    """When the piston first reaches 99 % of the stroke [s]."""
    x = res["cylinder.x"]
    return float(res["time"][np.argmax(x >= 0.99 * 0.4)])


@pytest.mark.parametrize("fmi", [2, 3])
def test_scenario_values_as_parameters(tmp_path: Path, fmi: int) -> None:
    from fmpy.validation import validate_fmu

    if fmi == 3:
        pytest.importorskip("pythonfmu3")
    fmu = str(build(SCENARIO, tmp_path / "plant.fmu",
                    parameters=["components.load.mass", "components.line.p"], fmi=fmi))
    assert validate_fmu(fmu) == []
    md = fmpy.read_model_description(fmu)
    assert md.fmiVersion == f"{fmi}.0"
    var = {v.name: v for v in md.modelVariables}
    mass, supply = var["components.load.mass"], var["components.line.p"]
    assert (mass.causality, mass.variability, mass.unit, float(mass.start)) == (
        "parameter", "fixed", "kg", 5.0)
    assert (supply.unit, float(supply.start)) == ("Pa", 9e5)
    assert var["cylinder.x"].unit == "m" and var["cylinder.A.p"].unit == "Pa"

    def run(**start: float) -> np.ndarray:
        return fmpy.simulate_fmu(fmu, stop_time=0.5, step_size=1e-3, start_values=start,
                                 output=["cylinder.x"])

    base, heavy, weak = run(), run(**{"components.load.mass": 40.0}), run(
        **{"components.line.p": 5e5})
    # a heavier load, a lower supply: a slower stroke (measured: 5 kg at 9 bar 0.265 s,
    # 40 kg 0.277 s, 5 bar 0.350 s; the stroke is mostly flow-limited)
    assert stroke_time(base) == pytest.approx(0.265, abs=2e-3)
    assert stroke_time(heavy) == pytest.approx(0.277, abs=2e-3)
    assert stroke_time(weak) == pytest.approx(0.350, abs=2e-3)
    # the value applied is the scenario's own, as --set gives it
    plant = pneumo.load(SCENARIO, ["components.load.mass=40"]).plant()
    for row in heavy[1::53]:
        out = plant.advance_to(float(row["time"]))
        assert row["cylinder.x"] == pytest.approx(out["cylinder.x"], rel=1e-9, abs=1e-12)


def test_cli_refuses_a_parameter_that_is_not_a_number(pneumo_cli: Any, tmp_path: Path) -> None:
    for key, message in (("components.load.colour", "a number of load: mass"),
                         ("components.nothing.mass", "a component of the scenario"),
                         ("simulation.t_end", "components.NAME.FIELD")):
        bad = pneumo_cli(["export-fmu", SCENARIO, "-o", "p.fmu", "--parameter", key], tmp_path)
        assert bad.returncode == 2 and message in bad.stderr, bad.stderr
        assert len(bad.stderr.strip().splitlines()) == 1
