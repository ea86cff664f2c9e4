"""The Python API: load, run, the result's signals, metrics, tables and plots."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo import cli
from pneumo.errors import InputError
from pneumo.simulation import preset_path


@pytest.fixture(scope="module")
def s1_result() -> pneumo.Result:
    return pneumo.load("S1").run()


def test_load_by_name_and_by_path(tmp_path: Path, s1_result: pneumo.Result) -> None:
    copy = tmp_path / "copy.toml"
    copy.write_bytes(preset_path("S1").read_bytes())
    for source in (copy, str(copy), preset_path("S1")):
        sim = pneumo.load(source)
        assert isinstance(sim, pneumo.Simulation)
        assert sim.name == "S1"
        assert sim.run().metrics() == s1_result.metrics()


def test_load_with_overrides() -> None:
    sim = pneumo.load("S1", ["components.load.mass=20"])
    assert sim.scenario.components["load"].params.mass == 20.0
    with pytest.raises(InputError) as info:
        pneumo.load("S1", ["components.load.mass=-1"])
    assert info.value.source == "--set"
    assert info.value.key == "components.load.mass"


def test_every_signal_has_a_name_and_a_unit(s1_result: pneumo.Result) -> None:
    assert isinstance(s1_result, pneumo.Result)
    assert s1_result.names
    for name, signal in s1_result.signals.items():
        assert signal.name == name
        assert isinstance(signal.unit, str) and signal.unit, name
        assert s1_result.unit(name) == signal.unit
        assert signal.values.shape == s1_result.t.shape, name
    assert s1_result.unit("t") == "s"
    units = {s1_result.unit(n) for n in s1_result.names}
    assert {"Pa", "K", "m", "m/s", "kg"} <= units


def test_metrics_equal_metrics_json(tmp_path: Path, s1_result: pneumo.Result,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "m.json"
    assert cli.main(["run", "S1", "-q", "--metrics-json", str(target)]) == 0
    assert json.loads(target.read_text()) == s1_result.metrics()


def test_to_pandas(s1_result: pneumo.Result) -> None:
    df = s1_result.to_pandas()
    assert list(df.columns) == s1_result.names
    assert len(df) == len(s1_result.t)
    assert df.attrs["units"] == {n: s1_result.unit(n) for n in s1_result.names}
    assert (df.index.to_numpy() == s1_result.t).all()
    name = s1_result.roles["x"]
    assert (df[name].to_numpy() == s1_result[name]).all()


def test_plot_returns_labelled_figure(s1_result: pneumo.Result) -> None:
    from matplotlib.figure import Figure

    fig = s1_result.plot()
    assert isinstance(fig, Figure)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert any("bar" in label for label in labels), labels
    assert any("mm" in label for label in labels), labels
    assert all(ax.lines for ax in fig.axes)


def test_repeated_runs_reuse_the_compiled_kernel() -> None:
    from pneumo.solvers import fast

    sim = pneumo.load("S1")
    network = sim.network
    first = sim.run().metrics()
    compiled = dict(fast._compiled)
    assert {"integrate", "signals"} <= set(compiled)
    # how long a run takes is benchmarks/bench_first_run.py's: here, that nothing is
    # built again
    second = sim.run()
    assert second.metrics() == first
    assert fast._compiled.keys() == compiled.keys()
    assert all(fast._compiled[k] is v for k, v in compiled.items())
    assert sim.network is network


def test_import_is_light(pneumo_env: dict[str, str]) -> None:
    code = ("import json, sys, pneumo; "
            "print(json.dumps(sorted(m for m in sys.modules "
            "if m.split('.')[0] in ('numba', 'scipy', 'matplotlib'))))")
    proc = subprocess.run([sys.executable, "-c", code], env=pneumo_env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == []


def test_presets_callable_after_load() -> None:
    pneumo.load("S1")
    assert list(pneumo.presets()) == [f"S{i}" for i in range(1, 10)] + ["paper"]


def test_friction_and_end_stop_reaction_are_told_apart() -> None:
    """Against a stop the stop carries the force; in mid-stroke static friction holds it."""
    r = pneumo.load("S1").run()
    drive, friction, stop = r["cylinder.F_drive"], r["cylinder.F_friction"], r["cylinder.F_stop"]
    # t = 0: chamber B at supply pushes the piston into the retracted stop
    assert drive[0] < -2000.0 and stop[0] == drive[0] and friction[0] == 0.0
    # the end: chamber A at supply holds it against the extended stop
    assert drive[-1] > 2000.0 and stop[-1] == drive[-1] and friction[-1] == 0.0
    # while sliding, friction is the Coulomb force (40 N) against the motion
    sliding = r["cylinder.mode"] == 1
    assert np.allclose(friction[sliding], 40.0, rtol=1e-6)
    # S4 stops in mid-stroke: static friction holds the whole (small) driving force
    s4 = pneumo.load("S4").run()
    assert s4["cylinder.F_stop"][-1] == 0.0
    assert s4["cylinder.F_friction"][-1] == s4["cylinder.F_drive"][-1]
    assert abs(s4["cylinder.F_drive"][-1]) <= 40.0
