"""What tripped a new user sizing an axis from the docs alone (issue 14), each fixed.

Direction-aware stroke times in sweeps and their plots, units on every metric's
bound, a sweep whose designs all fail, a forgotten unit in ``--vary``, the
summary's word on chambers left at ambient and on a piston that never moves,
a misspelled key, the sequencer example's cycles.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import pneumo
from helpers import PACKAGE, RunCli, write_scenario
from pneumo.errors import InputError
from pneumo.sizing.notes import run_notes
from pneumo.studies.optimize import parse_constraint
from pneumo.studies.plotting import plot_sweep

ROOT = Path(__file__).resolve().parents[1]


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """``python -m pneumo ARGS`` in a subprocess (the installed pneumo), end to end."""
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "pneumo", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, check=False)


@pytest.mark.parametrize(("text", "bound"), [
    ("t_extend<=500 ms", 0.5),
    ("t_retract <= 0.8 s", 0.8),
    ("v_impact_extended<=1 m/s", 1.0),
    ("v_impact_retracted<=800 mm/s", 0.8),
    ("air_nl_per_cycle<=2 L", 2.0),  # stored in litres ANR
    ("sse_mm<=100 um", 0.1),  # stored in mm
    ("pA_max<=6 bar abs", 6e5),
    ("p_regulator_min>=4 bar abs", 4e5),
    ("cycles>=3", 3.0),
])
def test_every_metric_bound_takes_its_unit(text: str, bound: float) -> None:
    assert parse_constraint(text).bound == pytest.approx(bound, rel=1e-12)


@pytest.mark.parametrize(("text", "words"), [
    ("t_extend<=5 bar abs", "unit 'bar abs' is for a pressure, not a time"),
    ("cycles>=3 s", "cycles is a count: write a plain number"),
])
def test_a_bound_in_the_wrong_unit_is_refused(text: str, words: str) -> None:
    with pytest.raises(InputError, match=words):
        parse_constraint(text)


def test_a_forgotten_unit_in_vary_is_refused_before_any_run() -> None:
    with pytest.raises(InputError, match=r"components.cylinder.bore = 50.0: .*write the unit"):
        pneumo.sweep("S1", ["cylinder.bore=50:100:3"], workers=1)


def test_a_sweep_whose_designs_all_fail_exits_3(tmp_path: Path) -> None:
    out = _cli("sweep", "S1", "--vary", "simulation.max_steps=10,11", "-o", "s.csv", "-q",
               cwd=tmp_path)
    assert out.returncode == 3, out.stderr
    # each design is refused by its step budget (pneumo.budget) before it runs
    assert "every design failed (2 of 2" in out.stderr and "max_steps = 10" in out.stderr
    assert "Traceback" not in out.stderr


@pytest.fixture(scope="module")
def half_never_extend() -> object:
    """S1 with 0 or 20 kN against extension: the heavy designs never leave the cap end."""
    return pneumo.sweep("S1", ["load.force=0,20000 N", "load.mass=5,10 kg"], workers=1)


def test_a_sweep_tells_extension_from_retraction(half_never_extend: object) -> None:
    df = half_never_extend
    moved = df["components.load.force"] == 0.0  # type: ignore[index]
    assert df["t_extend"][moved].notna().all()  # type: ignore[index]
    assert df["t_extend"][~moved].isna().all()  # type: ignore[index]
    assert df["t_retract"].isna().all()  # type: ignore[index]  # S1 only extends


def test_plots_say_which_designs_never_extend(half_never_extend: object) -> None:
    fig = plot_sweep(half_never_extend, "t_extend")  # type: ignore[arg-type]
    assert fig.get_suptitle() == "2 of 4 designs never extend to the end stop"
    cells = [t.get_text() for t in fig.axes[0].texts]
    assert cells.count("never") == 2
    assert fig.axes[-1].get_ylabel() == "extension stroke time [ms]"
    lines = plot_sweep(half_never_extend, "t_retract", y="none")  # type: ignore[arg-type]
    assert lines.get_suptitle() == "4 of 4 designs never retract to the end stop"


def test_sweep_plots_extension_time_by_default(run_cli: RunCli) -> None:
    out = run_cli(["sweep", "--help"])
    assert "default t_extend" in " ".join(out.stdout.split())


def test_summary_says_a_chamber_starts_at_ambient() -> None:
    sim = pneumo.load(str(ROOT / "examples" / "control" / "sequencer.toml"))
    notes = run_notes(sim.scenario, {})
    assert notes == ["note: cylinder 'cylinder' has no pA0: chamber A starts at the ambient "
                     "1 bar abs"]


def test_summary_says_the_piston_never_moved(run_cli: RunCli) -> None:
    out = run_cli(["run", "S1", "--set", "components.load.force=20000"])
    assert out.returncode == 0, out.stderr
    assert "note: the piston never moved" in out.stdout


def test_summary_warns_of_an_impact_above_the_allowable_energy(tmp_path: Path,
                                                              run_cli: RunCli) -> None:
    out = run_cli(["run", "S1", "--set", "components.cylinder.allowable_kinetic_energy=0.5 J",
                   "--metrics-json", "m.json"], tmp_path)
    assert out.returncode == 0, out.stderr
    import json

    v = json.loads((tmp_path / "m.json").read_text())["v_impact_extended"]
    energy = 0.5 * 5.0 * v**2  # S1's 5 kg load
    assert f"warning: impact at the extended end of 'cylinder': {energy:.3g} J" in out.stdout
    quiet = run_cli(["run", "S1", "--set", "components.cylinder.allowable_kinetic_energy=5 J"])
    assert "warning: impact" not in quiet.stdout


def test_a_misspelled_key_is_reported_as_unknown(tmp_path: Path, run_cli: RunCli) -> None:
    text = (PACKAGE / "presets" / "S1.toml").read_text()
    path = write_scenario(tmp_path, text.replace("dead_volume_A", "dead_volumeA"))
    out = run_cli(["run", str(path)])
    assert out.returncode == 2
    assert ("components.cylinder.dead_volumeA = '5.0e-5 m^3': unknown key (did you mean "
            "'dead_volume_A'?)") in out.stderr
    assert "missing" not in out.stderr


def test_the_sequencer_example_finishes_the_cycles_it_states() -> None:
    path = ROOT / "examples" / "control" / "sequencer.toml"
    stated = tomllib.loads(path.read_text())["control"]["gains"]["cycles"]
    metrics = pneumo.load(str(path)).run().metrics()
    assert metrics["cycles"] == stated == 3
    assert metrics["x_final"] == pytest.approx(0.0, abs=1e-6)  # done, retracted


def test_the_sweep_summary_says_which_strokes_never_happen(tmp_path: Path,
                                                          run_cli: RunCli) -> None:
    out = run_cli(["sweep", "S1", "--vary", "load.force=0,20000 N", "-o", "s.csv",
                   "--workers", "1"], tmp_path)
    assert out.returncode == 0, out.stderr
    assert ("1 of 2 designs never extend to the end stop; 2 of 2 designs never retract to "
            "the end stop") in out.stdout
