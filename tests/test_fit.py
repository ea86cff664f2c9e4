"""``pneumo fit``: logs made by pneumo itself from a known truth plus noise are fitted back,
the truth inside the reported intervals, the intervals narrower with more data; bad
logs and options are one-line refusals."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo.cli import main
from pneumo.errors import InputError
from pneumo.studies.fit import ExperimentSpec, fit
from pneumo.studies.fit_logs import noise_of

#: the truth the logs are made from (S1's static friction follows its Coulomb one)
COULOMB, C_VALVE = 120.0, 2.5e-8
TRUTH = ["components.load.coulomb=120 N", "components.load.static=120 N",
         "components.valve.flow.C=2.5 dm^3/(s bar)"]
#: the noise of the lab card: 0.05 mm, 0.01 bar
NOISE_X, NOISE_P = 0.05, 0.01
MAPS = ["time_ms=t [ms]", "position_mm=cylinder.x [mm]", "pA_bar_g=cylinder.A.p [bar gauge]",
        "pB_bar_g=cylinder.B.p [bar gauge]"]
VARY = ["components.load.coulomb=10:200 N", "components.valve.flow.C=1:8 dm^3/(s bar)"]
FIVE = ["components.load.mass=5 kg"]
TWENTY = ["components.load.mass=20 kg", "components.load.force=300 N",
          "components.supply.p=5 bar abs", "components.cylinder.pB0=5 bar abs"]


def exit_code(argv: list[str]) -> int:
    """``pneumo ARGV`` in-process: its exit code (argparse's own errors exit)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def make_log(path: Path, sets: list[str], seed: int, delay: float = 0.0,
             t_end: float = 1.0, sep: str = ",") -> Path:
    """A 1 kHz log of S1 with the truth and ``sets``, in lab units (ms, mm, bar gauge),
    with white noise; its time zero ``delay`` [s] before the run's."""
    r = pneumo.load("S1", [*TRUTH, *sets, f"simulation.t_end={t_end} s",
                           "simulation.rtol=1e-10"]).run()
    t = np.arange(0.0, t_end + 1e-9, 1e-3)
    rng = np.random.default_rng(seed)
    x = np.interp(t - delay, r.t, r["cylinder.x"]) * 1e3 + rng.normal(0, NOISE_X, t.size)
    pa = (np.interp(t - delay, r.t, r["cylinder.A.p"]) - 1e5) / 1e5 + rng.normal(
        0, NOISE_P, t.size)
    pb = (np.interp(t - delay, r.t, r["cylinder.B.p"]) - 1e5) / 1e5 + rng.normal(
        0, NOISE_P, t.size)
    lines = [sep.join(("time_ms", "position_mm", "pA_bar_g", "pB_bar_g"))]
    lines += [sep.join(f"{v:.7g}" for v in row) for row in zip(t * 1e3, x, pa, pb,
                                                                   strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("fit")
    return {"5kg": make_log(folder / "log_5kg.csv", FIVE, 1),
            "20kg": make_log(folder / "log_20kg.csv", TWENTY, 2)}


@pytest.fixture(scope="module")
def both(logs: dict[str, Path]) -> object:
    return fit("S1", [ExperimentSpec(str(logs["5kg"]), FIVE),
                      ExperimentSpec(str(logs["20kg"]), TWENTY)], VARY, common_maps=MAPS)


def test_the_truth_is_recovered_inside_its_intervals(both: object) -> None:
    f = both
    assert f.converged and not f.warnings
    for key, truth in (("components.load.coulomb", COULOMB),
                       ("components.valve.flow.C", C_VALVE)):
        low, high = f.ci95[key]
        assert low < truth < high, (key, f.values[key], low, high)
        assert abs(f.values[key] - truth) / truth < 0.01
    # the residuals are the noise: the model fits, nothing is left over
    for rms in f.rms:
        assert rms["cylinder.x"] == pytest.approx(NOISE_X * 1e-3, rel=0.1)
        assert rms["cylinder.A.p"] == pytest.approx(NOISE_P * 1e5, rel=0.1)
    # S1's static friction equals its Coulomb one: it followed it, and the note says so
    assert any("components.load.static followed" in n for n in f.notes)
    c = f.correlation
    assert c[0][0] == pytest.approx(1.0) and c[0][1] == pytest.approx(c[1][0], abs=1e-12)
    assert -1.0 <= c[0][1] <= 1.0


def test_more_data_gives_narrower_intervals(both: object, logs: dict[str, Path]) -> None:
    one = fit("S1", [ExperimentSpec(str(logs["5kg"]), FIVE)], VARY, common_maps=MAPS)
    for key in ("components.load.coulomb", "components.valve.flow.C"):
        w1 = one.ci95[key][1] - one.ci95[key][0]
        w2 = both.ci95[key][1] - both.ci95[key][0]
        assert w2 < w1


def test_noise_is_estimated_from_the_second_differences(logs: dict[str, Path]) -> None:
    data = np.loadtxt(logs["5kg"], delimiter=",", skiprows=1)
    assert noise_of(data[:, 1]) == pytest.approx(NOISE_X, rel=0.1)
    assert noise_of(data[:, 3]) == pytest.approx(NOISE_P, rel=0.1)


def test_the_command_writes_its_report_scenario_and_plot(
        logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    report, fitted, plot = tmp_path / "fit.json", tmp_path / "fitted.toml", tmp_path / "f.png"
    argv = ["fit", "S1", *(a for m in MAPS for a in ("--map", m)),
            "--experiment", str(logs["5kg"]), "--set", FIVE[0],
            "--experiment", str(logs["20kg"]), *(a for s in TWENTY for a in ("--set", s)),
            *(a for v in VARY for a in ("--vary", v)),
            "-o", str(fitted), "--report", str(report), "--plot", str(plot)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "converged" in out and "components.load.coulomb" in out and "95 %:" in out
    data = json.loads(report.read_text())
    assert set(data) >= {"parameters", "correlation", "experiments", "warnings", "converged"}
    coulomb = data["parameters"]["components.load.coulomb"]
    assert coulomb["unit"] == "N" and coulomb["ci95_low"] < COULOMB < coulomb["ci95_high"]
    assert data["parameters"]["components.valve.flow.C"]["unit"] == "m^3/(s Pa)"
    assert data["correlation"]["keys"] == ["components.load.coulomb",
                                           "components.valve.flow.C"]
    assert [e["file"] for e in data["experiments"]] == [str(logs["5kg"]), str(logs["20kg"])]
    assert set(data["experiments"][0]["rms"]) == {"cylinder.x", "cylinder.A.p",
                                                  "cylinder.B.p"}
    text = fitted.read_text()
    assert "# fitted by" in text and "sha256" in text
    doc = tomllib.loads(text)
    c = doc["components"]["load"]["coulomb"]
    assert float(str(c).split()[0]) == pytest.approx(COULOMB, rel=0.01)
    # the fitted file runs, and its run is the fitted one
    run = pneumo.load(fitted, FIVE).run()
    assert run["cylinder.x"][-1] == pytest.approx(0.4, rel=1e-3)
    assert plot.stat().st_size > 20_000


def test_a_start_offset_is_fitted(tmp_path: Path) -> None:
    late = make_log(tmp_path / "late.csv", FIVE, 3, delay=0.012)
    f = fit("S1", [ExperimentSpec(str(late), FIVE)], VARY, common_maps=MAPS,
            fit_delay=0.05)
    assert f.delays[0] == pytest.approx(0.012, abs=0.5e-3)
    assert f.values["components.load.coulomb"] == pytest.approx(COULOMB, rel=0.02)


def test_gaps_repeats_and_a_long_log_are_handled(tmp_path: Path) -> None:
    path = make_log(tmp_path / "raw.csv", FIVE, 4, t_end=1.0)
    lines = path.read_text().splitlines()
    lines[100] = lines[100].split(",")[0] + ",,nan,"  # a gap in every signal
    lines.insert(200, lines[200])  # a repeated time stamp
    path.write_text("\n".join(lines) + "\n")
    f = fit("S1", [ExperimentSpec(str(path), [*FIVE, "simulation.t_end=0.9 s"])], VARY,
            common_maps=MAPS, max_evaluations=40)
    text = " ".join(f.warnings)
    assert "1 repeated time stamps" in text and "gaps in cylinder.x" in text
    assert "the log runs to 1 s, the run to 0.9 s" in text
    assert f.experiments[0].log.signals["cylinder.x"][0][-1] <= 0.9


@pytest.mark.parametrize(("change", "words"), [
    (lambda p: p.write_text(p.read_text().replace("position_mm", "pos")),
     "a column of "),
    (lambda p: p.write_text(p.read_text().replace(",", ";").replace(".", ",")),
     "a decimal comma"),
    (lambda p: p.write_text("time_ms,position_mm,pA_bar_g,pB_bar_g\n2,1,1,1\n1,1,1,1\n"),
     "never run backwards (row 3"),
])
def test_bad_logs_are_one_line_refusals(tmp_path: Path, change: object, words: str,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "log.csv"
    path.write_text("time_ms,position_mm,pA_bar_g,pB_bar_g\n0,0,0,6\n1,0.1,0.1,6\n2,0.2,0.2,6\n")
    change(path)
    code = exit_code(["fit", "S1", *(a for m in MAPS for a in ("--map", m)), "--experiment",
                      str(path), "--vary", VARY[0]])
    err = capsys.readouterr().err
    assert code == 2 and words in err, err
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize(("extra", "words"), [
    (["--map", "x=cylinder.x"], "a unit in brackets"),
    (["--map", "x=cylinder.xx [mm]"], "a signal a run records"),
    (["--map", "p=cylinder.A.p [bar]"], "absolute or gauge"),
    (["--set", "load.coulomb=50 N"], "an experiment may not fix it"),
    (["--vary", "components.load.mass=10:20 kg"], "holding the base file's value"),
])
def test_bad_options_are_one_line_refusals(tmp_path: Path, logs: dict[str, Path],
                                           extra: list[str], words: str,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["fit", "S1", *(a for m in MAPS for a in ("--map", m)),
            "--experiment", str(logs["5kg"]), "--vary", VARY[0], *extra]
    code = exit_code(argv)
    err = capsys.readouterr().err
    assert code == 2 and words in err, err
    assert err.count("\n") == 1


def test_a_parameter_the_logs_cannot_tell_is_named(logs: dict[str, Path]) -> None:
    # the allowable impact energy is checked against runs, never used by the physics
    f = fit("S1", [ExperimentSpec(str(logs["5kg"]), FIVE)],
            [VARY[0], "components.cylinder.allowable_kinetic_energy=0.1:10 J"],
            common_sets=["components.cylinder.allowable_kinetic_energy=1 J"],
            common_maps=MAPS, max_evaluations=30)
    assert not f.identified
    assert f.ci95["components.cylinder.allowable_kinetic_energy"] == (None, None) or any(
        "allowable_kinetic_energy is not identified" in w for w in f.warnings)
    assert any("not determine" in w or "not identified" in w for w in f.warnings)
    assert math.isfinite(f.values["components.load.coulomb"])


def test_an_experiment_is_needed() -> None:
    with pytest.raises(InputError, match="at least one log"):
        fit("S1", [], VARY, common_maps=MAPS)
