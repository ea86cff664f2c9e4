"""The command line for the seed's system: the README's first command, the figure
folder, the signal list and the new figures of the summary."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pneumo import cli

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
FIGURES = {"pressures_position.png", "regulator.png", "force.png", "flows.png"}
NEW_METRICS = ("t_extend", "t_retract", "strokes", "cycles", "air_nl_per_cycle",
               "v_impact_extended", "v_impact_retracted", "pA_max", "pB_max",
               "p_regulator_min")


def test_readme_quick_start_writes_the_seeds_figures(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "paper-figures"
    assert cli.main(["run", "paper", "--plot", str(folder)]) == 0
    out = capsys.readouterr().out
    assert {p.name for p in folder.iterdir()} == FIGURES
    for png in folder.iterdir():
        assert png.read_bytes().startswith(PNG_MAGIC)
        assert str(png) in out
    assert "lowest regulator outlet" in out and "extension stroke time" in out


def test_plot_folder_needs_an_existing_parent(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "missing" / "figures"
    assert cli.main(["run", "paper", "--plot", str(target)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--plot" in err and "does not exist" in err
    assert not target.exists()


def test_signals_lists_every_signal_with_its_unit(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["signals", "paper"]) == 0
    lines = capsys.readouterr().out.splitlines()
    count = int(lines[0].split()[0])
    assert count >= 40
    rows = lines[1:]
    assert len(rows) == count + 1  # time first
    names = [row.split()[0] for row in rows]
    assert names[0] == "t" and len(set(names)) == len(names)
    units = {row.split()[0]: row.split()[1] for row in rows}
    assert units["regulator.p"] == "Pa" and units["regulator.poppet.lift"] == "m"
    assert units["valve.P_A.qn"] == "m^3/s" and units["cylinder.P_mech"] == "W"


def test_signals_rejects_a_bad_override(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["signals", "paper", "--set", "components.cylinder.bore=80"]) == 2
    err = capsys.readouterr().err
    assert "components.cylinder.bore" in err and err.count("\n") == 1


def test_metrics_json_has_the_per_run_figures(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["run", "examples/seed/paper_cycling.toml", "--metrics-json", "-"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    for key in NEW_METRICS:
        assert key in metrics
    assert metrics["cycles"] == 3 and metrics["strokes"] == 6
    assert metrics["air_nl_per_cycle"] == pytest.approx(metrics["air_nl"] / 3)
    assert 0 < metrics["t_extend"] < metrics["t_retract"]
    assert metrics["p_regulator_min"] < 7e5
    assert metrics["pB_max"] <= 7e5 * 1.01
